//! The arm alone under given joint torques: the episodes' dynamics without the ball or the
//! controller, to cross-check them against another simulator.

use rapier3d::prelude::JointAxesMask;
use serde::{Deserialize, Serialize};

use super::sim::TballSim;
use super::stepper::Stepper;
use super::{NUM_JOINTS, TballError};

/// Initial state of [`TballSim::arm_motion`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ArmMotion {
    /// Initial joint angles (rad), within the joint limits if they are enforced.
    pub q0: [f64; NUM_JOINTS],
    /// Initial joint velocities (rad/s).
    pub qd0: [f64; NUM_JOINTS],
    /// Number of physics steps to simulate.
    pub steps: usize,
    /// Whether the links feel gravity (as in episodes; false: weightless links).
    pub gravity: bool,
    /// Whether the URDF's position and velocity limits are enforced (as in episodes: speed
    /// clamped and hard stops after each physics step; rapier's limit constraints within
    /// it). With false the joints move freely, which isolates the
    /// unconstrained dynamics.
    pub joint_limits: bool,
}

/// Joint trajectory of [`TballSim::arm_motion`]: `steps + 1` samples, the first the
/// initial state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ArmTrajectory {
    /// Sample times (s): `k * physics_dt`.
    pub times: Vec<f64>,
    /// Joint angles (rad).
    pub q: Vec<[f64; NUM_JOINTS]>,
    /// Joint velocities (rad/s).
    pub qd: Vec<[f64; NUM_JOINTS]>,
}

const JOINT_OUTSIDE_LIMITS: [&str; NUM_JOINTS] = [
    "joint 0 outside its limits (or not finite)",
    "joint 1 outside its limits (or not finite)",
    "joint 2 outside its limits (or not finite)",
    "joint 3 outside its limits (or not finite)",
    "joint 4 outside its limits (or not finite)",
    "joint 5 outside its limits (or not finite)",
    "joint 6 outside its limits (or not finite)",
];

impl TballSim {
    /// Simulates the arm alone (the ball is taken out of the world) from the state of
    /// `motion` for `motion.steps` physics steps of [`super::TballConfig::physics_dt`], with the
    /// joint torques `torque(k, t_k, q_k, qd_k)` held constant over step k (zero-order hold;
    /// no effort clamp, no controller). The dynamics are the episodes' own
    /// ([`super::TballConfig::arm_dynamics`]): the same chain, joint damping
    /// ([`super::TballConfig::joint_damping`]) and integrator (semi-implicit Euler over
    /// `solver_iterations` substeps with implicit damping; rapier's multibody also linearises
    /// the Coriolis term implicitly), and the same limits (`motion.joint_limits`). With
    /// `motion.gravity` false the links feel no gravity (the episodes' links do, and their
    /// controller compensates it within the effort limits);
    /// with true they fall under [`super::TballConfig::gravity`]. Used to cross-check the
    /// dynamics against another simulator (`tests/mujoco_crosscheck.py`).
    pub fn arm_motion(
        &self,
        motion: &ArmMotion,
        mut torque: impl FnMut(usize, f64, &[f64; NUM_JOINTS], &[f64; NUM_JOINTS]) -> [f64; NUM_JOINTS],
    ) -> Result<ArmTrajectory, TballError> {
        for (j, (&q, &(lo, hi))) in motion.q0.iter().zip(&self.model.limits).enumerate() {
            if !(q.is_finite() && (!motion.joint_limits || (q >= lo && q <= hi))) {
                return Err(TballError::InvalidConfig {
                    name: "ArmMotion::q0",
                    value: q,
                    reason: JOINT_OUTSIDE_LIMITS[j],
                });
            }
        }
        if let Some(&v) = motion.qd0.iter().find(|v| !v.is_finite()) {
            return Err(TballError::InvalidConfig {
                name: "ArmMotion::qd0",
                value: v,
                reason: "must be finite",
            });
        }
        let cfg = &self.config;
        let arm = &self.world;
        let mut world = arm.template();
        world.bodies[arm.ball_body].set_enabled(false);
        let scale = if motion.gravity { 1.0 } else { 0.0 };
        for &h in &arm.link_bodies {
            world.bodies[h].set_gravity_scale(scale, false);
        }
        if !motion.joint_limits
            && let Some(mb) = world.multibody_joints.get_multibody_mut(arm.multibody)
        {
            for link in mb.links_mut() {
                link.joint.data.limit_axes = JointAxesMask::empty();
            }
        }
        let gravity = nalgebra::Vector3::new(0.0, 0.0, -cfg.gravity * scale as f64);
        let mut stepper = Stepper::new(self, world, gravity, motion.joint_limits);
        stepper.set_state(&motion.q0, &motion.qd0);
        let dt = cfg.physics_dt;
        let mut out = ArmTrajectory {
            times: Vec::with_capacity(motion.steps + 1),
            q: Vec::with_capacity(motion.steps + 1),
            qd: Vec::with_capacity(motion.steps + 1),
        };
        for k in 0..=motion.steps {
            let t = k as f64 * dt;
            let (q, qd) = stepper.measure(k)?;
            out.times.push(t);
            out.q.push(q);
            out.qd.push(qd);
            if k == motion.steps {
                break;
            }
            stepper.step(&torque(k, t, &q, &qd), k)?;
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tball::{ARM7_URDF, ArmDynamicsKind, TballConfig};

    /// Native and rapier arm dynamics integrate the same motion: free motion with gravity
    /// from a moving state for 0.5 s, each extrapolated to zero step from 1e-4 and 2e-4 s
    /// (Richardson; both are first order, and at 1e-4 s each is still about 2e-3 rad from
    /// the exact motion, tests/mujoco_crosscheck.py), agree to 1e-3 rad.
    #[test]
    fn native_and_rapier_arms_agree() {
        let run = |kind, dt: f64| {
            let config = TballConfig {
                physics_dt: dt,
                policy_dt: 0.01,
                arm_dynamics: kind,
                ..TballConfig::default()
            };
            let sim = TballSim::from_urdf_str(ARM7_URDF, config).unwrap();
            let motion = ArmMotion {
                q0: [-0.8, -0.4, -0.5, 1.6, -0.6, 0.4, -0.2],
                qd0: [1.0, 0.5, -0.8, -0.5, 1.0, -0.5, 0.3],
                steps: (0.5 / dt).round() as usize,
                gravity: true,
                joint_limits: false,
            };
            sim.arm_motion(&motion, |_, _, _, _| [0.0; NUM_JOINTS])
                .unwrap()
                .q
        };
        let extrapolated = |kind| {
            let (fine, coarse) = (run(kind, 1e-4), run(kind, 2e-4));
            coarse
                .iter()
                .enumerate()
                .map(|(k, c)| -> [f64; NUM_JOINTS] {
                    std::array::from_fn(|j| 2.0 * fine[2 * k][j] - c[j])
                })
                .collect::<Vec<_>>()
        };
        let (a, b) = (
            extrapolated(ArmDynamicsKind::Native),
            extrapolated(ArmDynamicsKind::Rapier),
        );
        let worst = a
            .iter()
            .zip(&b)
            .flat_map(|(x, y)| x.iter().zip(y).map(|(u, v)| (u - v).abs()))
            .fold(0.0, f64::max);
        assert!(worst < 1e-3, "{worst} rad");
    }

    /// A joint driven into its limit stops at it (a hard stop) and a joint driven past its
    /// velocity limit is slowed to it, in our dynamics and in rapier's multibody.
    #[test]
    fn the_limits_hold_in_both_arm_dynamics() {
        for kind in [ArmDynamicsKind::Native, ArmDynamicsKind::Rapier] {
            let config = TballConfig {
                arm_dynamics: kind,
                ..TballConfig::default()
            };
            let sim = TballSim::from_urdf_str(ARM7_URDF, config).unwrap();
            let (lo, hi) = sim.model.limits[3];
            let mut q0 = sim.initial_q;
            q0[3] = hi - 0.05;
            let mut qd0 = [0.0; NUM_JOINTS];
            qd0[3] = 5.0;
            let motion = ArmMotion {
                q0,
                qd0,
                steps: 200,
                gravity: false,
                joint_limits: true,
            };
            let traj = sim
                .arm_motion(&motion, |_, _, _, _| [0.0; NUM_JOINTS])
                .unwrap();
            let top = traj.q.iter().map(|q| q[3]).fold(f64::MIN, f64::max);
            let tol = if kind == ArmDynamicsKind::Native {
                0.0
            } else {
                0.02
            };
            assert!(
                top <= hi + tol && top > hi - 0.01,
                "{kind:?} {lo} {hi} {top}"
            );
            // 15 N m on the light wrist (20 rad/s limit) from rest: far past the limit
            // without the clamp.
            let mut push = [0.0; NUM_JOINTS];
            push[4] = 15.0;
            let fast = ArmMotion {
                q0: sim.initial_q,
                qd0: [0.0; NUM_JOINTS],
                steps: 40,
                gravity: false,
                joint_limits: true,
            };
            let traj = sim.arm_motion(&fast, |_, _, _, _| push).unwrap();
            let v = sim.model.velocities[4];
            let top = traj.qd.iter().map(|qd| qd[4].abs()).fold(0.0, f64::max);
            assert!(top <= v && top > 0.99 * v, "{kind:?} {top} {v}");
        }
    }
}
