//! Our own f64 dynamics of the arm's serial chain, used for the free motion of an episode
//! (everything but contacts, which rapier's multibody handles), and the gravity torques the
//! episodes' controller compensates.
//!
//! Written here rather than taken from rapier because rapier's multibody (0.36) rebuilds its
//! generalized mass matrix with dynamically sized nalgebra matrices and two LU
//! factorisations at every substep, about 45 % of an episode's time (BENCHMARKS §3.3); for a
//! 7-joint chain the composite-rigid-body mass matrix, the recursive Newton–Euler bias and a
//! fixed-size Cholesky solve cost a small fraction of that. No maintained Rust crate offers
//! articulated-body dynamics from a URDF (the robotics crates `k` and `urdf-rs` stop at
//! kinematics).
//!
//! # The integrator
//! The same time stepping as rapier's multibody, so that the hand-over between the two
//! (see [`super::TballSim`]) keeps the motion: `substeps` semi-implicit Euler substeps of
//! `h = dt / substeps` per physics step, with the joint torque held over the step and the
//! viscous joint damping implicit:
//!
//! `(M(q) + h D) qd⁺ = M(q) qd + h (tau - c(q, qd) - g(q))`, `q⁺ = q + h qd⁺`,
//!
//! `M` the joint-space inertia (composite rigid bodies), `c` the Coriolis and centrifugal
//! torques and `g` the gravity torques (recursive Newton–Euler), `D` the damping. rapier also
//! linearises the Coriolis term implicitly; the difference is second order in `h`.
//! `tests/mujoco_crosscheck.py` checks the result against MuJoCo.

use nalgebra::{Cholesky, SVector, Vector3};

use super::NUM_JOINTS;
use super::kinematics::{ArmModel, ChainKinematics, LinkFrame};

type Vec7 = SVector<f64, NUM_JOINTS>;

/// Dynamics of the arm's chain: bias torques and the time step (the mass matrix is
/// [`ChainKinematics`]'s).
#[derive(Clone, Debug)]
pub(crate) struct ArmDynamics {
    model: ArmModel,
    damping: f64,
    dt: f64,
    substeps: usize,
}

/// What one physics step of [`ArmDynamics::step`] works in: the chain's kinematics at the
/// current state and the per-link wrenches of the Newton–Euler pass. Kept by the caller
/// between steps, so that stepping allocates nothing.
#[derive(Clone, Debug, Default)]
pub(crate) struct StepScratch {
    /// The frames and mass matrix at the current joint angles.
    pub kin: ChainKinematics,
    wrenches: Vec<(Vector3<f64>, Vector3<f64>)>,
}

impl ArmDynamics {
    /// The dynamics of `model` with viscous damping `damping` (N m s / rad) on every joint,
    /// stepped by physics steps of `dt` (s) in `substeps` substeps.
    pub fn new(model: ArmModel, damping: f64, dt: f64, substeps: usize) -> Self {
        Self {
            model,
            damping,
            dt,
            substeps: substeps.max(1),
        }
    }

    /// Bias torques `c(q, qd) + g(q)` by the recursive Newton–Euler algorithm (world frame,
    /// zero joint acceleration, the fixed root accelerating at `-gravity` to include it).
    fn bias(
        &self,
        frames: &[LinkFrame],
        qd: &[f64; NUM_JOINTS],
        gravity: Vector3<f64>,
        store: &mut Vec<(Vector3<f64>, Vector3<f64>)>,
    ) -> Vec7 {
        let n = frames.len();
        // Per link: angular velocity and acceleration, linear acceleration of the frame
        // origin; then the force and the moment about the origin transmitted by the joint.
        let mut w = Vector3::zeros();
        let mut dw = Vector3::zeros();
        let mut acc = -gravity;
        let mut prev_origin = Vector3::zeros();
        store.clear();
        store.resize(n, (Vector3::zeros(), Vector3::zeros()));
        for (k, f) in frames.iter().enumerate() {
            let origin = f.pose.translation.vector;
            let r = origin - prev_origin;
            acc += dw.cross(&r) + w.cross(&w.cross(&r));
            let rate = match self.model.joint(k) {
                Some(i) => f.axis * qd[i],
                None => Vector3::zeros(),
            };
            dw += w.cross(&rate);
            w += rate;
            let c = f.com - origin;
            let acc_com = acc + dw.cross(&c) + w.cross(&w.cross(&c));
            let force = acc_com * f.mass;
            let moment = f.inertia * dw + w.cross(&(f.inertia * w)) + c.cross(&force);
            store[k] = (force, moment);
            prev_origin = origin;
        }
        let mut tau = Vec7::zeros();
        let mut f_next = Vector3::zeros();
        let mut n_next = Vector3::zeros();
        let mut next_origin = Vector3::zeros();
        for k in (0..n).rev() {
            let (force, moment) = store[k];
            let o = frames[k].pose.translation.vector;
            let n_k = moment + n_next + (next_origin - o).cross(&f_next);
            let f_k = force + f_next;
            if let Some(i) = self.model.joint(k) {
                tau[i] = frames[k].axis.dot(&n_k);
            }
            f_next = f_k;
            n_next = n_k;
            next_origin = o;
        }
        tau
    }

    /// The gravity torques `g(q)` of the chain at `frames` under the acceleration of
    /// gravity `gravity` (Newton–Euler at rest; `store` is scratch space): what a joint must
    /// exert to hold the arm still.
    pub fn gravity_torques(
        &self,
        frames: &[LinkFrame],
        gravity: Vector3<f64>,
        store: &mut Vec<(Vector3<f64>, Vector3<f64>)>,
    ) -> [f64; NUM_JOINTS] {
        let g = self.bias(frames, &[0.0; NUM_JOINTS], gravity, store);
        std::array::from_fn(|j| g[j])
    }

    /// One physics step (see the module documentation),
    /// torques `tau` held; `gravity` is the acceleration of gravity felt by the links. `scratch.kin` must hold the
    /// kinematics at `q` on entry (so the first substep reuses the mass matrix the
    /// controller used); on return it holds those of the last substep's start. Returns
    /// false if the mass matrix stopped being positive definite (a diverged state).
    pub fn step(
        &self,
        q: &mut [f64; NUM_JOINTS],
        qd: &mut [f64; NUM_JOINTS],
        tau: &[f64; NUM_JOINTS],
        gravity: Vector3<f64>,
        scratch: &mut StepScratch,
    ) -> bool {
        let h = self.dt / self.substeps as f64;
        for s in 0..self.substeps {
            if s > 0 {
                scratch.kin.update(&self.model, q);
            }
            let kin = &scratch.kin;
            let bias = self.bias(&kin.frames, qd, gravity, &mut scratch.wrenches);
            let mut m = kin.mass;
            let v = Vec7::from_column_slice(qd);
            let rhs = m * v + (Vec7::from_column_slice(tau) - bias) * h;
            for j in 0..NUM_JOINTS {
                m[(j, j)] += h * self.damping;
            }
            let Some(chol) = Cholesky::new(m) else {
                return false;
            };
            let v = chol.solve(&rhs);
            for j in 0..NUM_JOINTS {
                qd[j] = v[j];
                q[j] += h * v[j];
            }
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tball::ARM7_URDF;
    use crate::tball::kinematics::Mat7;
    use rapier3d_urdf::urdf_rs;

    fn dynamics_with(substeps: usize) -> ArmDynamics {
        let robot = urdf_rs::read_from_string(ARM7_URDF).unwrap();
        ArmDynamics::new(ArmModel::from_robot(&robot).unwrap(), 0.0, 0.0025, substeps)
    }

    fn dynamics() -> ArmDynamics {
        dynamics_with(1)
    }

    fn frames(d: &ArmDynamics, q: &[f64; NUM_JOINTS]) -> Vec<LinkFrame> {
        let mut frames = Vec::new();
        d.model.frames(q, &mut frames);
        frames
    }

    const Q: [f64; NUM_JOINTS] = [0.3, 0.6, 0.2, 0.9, 0.1, -0.3, 0.05];
    const QD: [f64; NUM_JOINTS] = [1.0, 0.5, -0.8, -0.5, 1.0, -0.5, 0.3];

    /// The mass matrix with its factors formed once per (joint, link) is, bit for bit,
    /// the sum formed pair by pair (as the controller and our dynamics each formed it
    /// before they shared one).
    #[test]
    fn mass_matrix_is_the_pairwise_sum() {
        let d = dynamics();
        let frames = frames(&d, &Q);
        let mut pairwise = Mat7::zeros();
        for (ki, fi) in frames.iter().enumerate() {
            let Some(i) = d.model.joint(ki) else { continue };
            for (kj, fj) in frames.iter().enumerate().skip(ki) {
                let Some(j) = d.model.joint(kj) else { continue };
                let (oi, oj) = (fi.pose.translation.vector, fj.pose.translation.vector);
                let mut v = 0.0;
                for b in &frames[kj..] {
                    v += b.mass
                        * fi.axis
                            .cross(&(b.com - oi))
                            .dot(&fj.axis.cross(&(b.com - oj)))
                        + fi.axis.dot(&(b.inertia * fj.axis));
                }
                pairwise[(i, j)] = v;
                pairwise[(j, i)] = v;
            }
        }
        assert_eq!(d.model.mass_matrix(&Q), pairwise);
    }

    /// Kinetic energy T = ½ qdᵀ M(q) qd; the Coriolis torques satisfy
    /// qdᵀ c(q, qd) = qdᵀ (Ṁ qd − ½ Ṁ qd) = ½ qdᵀ Ṁ qd (skew symmetry of Ṁ − 2C),
    /// with Ṁ by central differences along qd.
    #[test]
    fn coriolis_power_is_half_the_inertia_rate() {
        let d = dynamics();
        let c = d.bias(&frames(&d, &Q), &QD, Vector3::zeros(), &mut Vec::new());
        let eps = 1e-6;
        let shifted = |s: f64| -> Mat7 {
            let q: [f64; NUM_JOINTS] = std::array::from_fn(|j| Q[j] + s * QD[j]);
            d.model.mass_matrix(&q)
        };
        let mdot = (shifted(eps) - shifted(-eps)) / (2.0 * eps);
        let v = Vec7::from_column_slice(&QD);
        let lhs = v.dot(&c);
        let rhs = 0.5 * (v.transpose() * mdot * v)[0];
        assert!((lhs - rhs).abs() < 1e-6 * rhs.abs().max(1.0), "{lhs} {rhs}");
    }

    /// Gravity torques are the gradient of the potential energy Σ m g z_com.
    #[test]
    fn gravity_torques_are_the_potential_gradient() {
        let d = dynamics();
        let g = Vector3::new(0.0, 0.0, -9.81);
        let tau = d.bias(&frames(&d, &Q), &[0.0; NUM_JOINTS], g, &mut Vec::new());
        let potential = |q: &[f64; NUM_JOINTS]| -> f64 {
            frames(&d, q).iter().map(|l| -l.mass * g.dot(&l.com)).sum()
        };
        for j in 0..NUM_JOINTS {
            let eps = 1e-6;
            let mut a = Q;
            let mut b = Q;
            a[j] += eps;
            b[j] -= eps;
            let grad = (potential(&a) - potential(&b)) / (2.0 * eps);
            assert!((tau[j] - grad).abs() < 1e-6, "joint {j}: {} {grad}", tau[j]);
        }
    }

    /// Free motion without damping or gravity conserves the kinetic energy (to the
    /// integrator's first-order error, which shrinks with the step).
    #[test]
    fn free_motion_conserves_energy() {
        let energy = |q: &[f64; NUM_JOINTS], qd: &[f64; NUM_JOINTS]| {
            let v = Vec7::from_column_slice(qd);
            0.5 * (v.transpose() * dynamics().model.mass_matrix(q) * v)[0]
        };
        let e0 = energy(&Q, &QD);
        let drift = |substeps: usize| {
            let d = dynamics_with(substeps);
            let (mut q, mut qd) = (Q, QD);
            let mut scratch = StepScratch::default();
            for _ in 0..200 {
                scratch.kin.update(&d.model, &q);
                let zero = [0.0; NUM_JOINTS];
                assert!(d.step(&mut q, &mut qd, &zero, Vector3::zeros(), &mut scratch));
            }
            (energy(&q, &qd) - e0).abs() / e0
        };
        let (coarse, fine) = (drift(1), drift(8));
        assert!(fine < 1e-3, "{fine}");
        assert!(fine < coarse, "{fine} {coarse}");
    }
}
