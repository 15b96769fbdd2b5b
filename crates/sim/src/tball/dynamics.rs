//! Our own f64 dynamics of the arm's serial chain, used for the free motion of an episode
//! (everything but contacts and joint limits, which rapier's multibody handles).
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

use nalgebra::{Cholesky, Isometry3, Matrix3, SMatrix, SVector, Vector3};

use super::NUM_JOINTS;
use super::kinematics::ArmModel;

type Vec7 = SVector<f64, NUM_JOINTS>;
type Mat7 = SMatrix<f64, NUM_JOINTS, NUM_JOINTS>;

/// World-frame quantities of one chain link for a configuration.
#[derive(Clone, Copy)]
struct LinkFrame {
    /// Origin of the joint frame (after the joint's rotation; the joint's axis passes here).
    origin: Vector3<f64>,
    /// World joint axis, zero for a fixed joint.
    axis: Vector3<f64>,
    /// Mass, world centre of mass, world inertia about the centre of mass.
    mass: f64,
    com: Vector3<f64>,
    inertia: Matrix3<f64>,
}

/// Dynamics of the arm's chain: mass matrix, bias torques and the time step.
#[derive(Clone, Debug)]
pub(crate) struct ArmDynamics {
    model: ArmModel,
    damping: f64,
}

impl ArmDynamics {
    /// The dynamics of `model` with viscous damping `damping` (N m s / rad) on every joint.
    pub fn new(model: ArmModel, damping: f64) -> Self {
        Self { model, damping }
    }

    fn frames(&self, q: &[f64; NUM_JOINTS], out: &mut Vec<LinkFrame>) {
        out.clear();
        let mut pose = Isometry3::identity();
        for j in &self.model.chain {
            pose *= j.origin;
            let mut axis = Vector3::zeros();
            if let Some((a, i)) = j.revolute {
                pose *= nalgebra::UnitQuaternion::from_axis_angle(&a, q[i]);
                axis = pose.rotation * a.into_inner();
            }
            let (m, com, inertia) = &j.child_inertial;
            let r = pose.rotation.to_rotation_matrix();
            out.push(LinkFrame {
                origin: pose.translation.vector,
                axis,
                mass: *m,
                com: (pose * nalgebra::Point3::from(*com)).coords,
                inertia: r * inertia * r.transpose(),
            });
        }
    }

    /// The joint index of chain link `k`, if its joint is revolute.
    fn joint(&self, k: usize) -> Option<usize> {
        self.model.chain[k].revolute.map(|(_, i)| i)
    }

    /// Joint-space inertia matrix (composite rigid bodies; the same sum as
    /// [`ArmModel::mass_matrix`]).
    fn mass_matrix(&self, frames: &[LinkFrame]) -> Mat7 {
        let mut m = Mat7::zeros();
        for (ki, fi) in frames.iter().enumerate() {
            let Some(i) = self.joint(ki) else { continue };
            for (kj, fj) in frames.iter().enumerate().skip(ki) {
                let Some(j) = self.joint(kj) else { continue };
                let mut v = 0.0;
                for b in &frames[kj..] {
                    v += b.mass
                        * fi.axis
                            .cross(&(b.com - fi.origin))
                            .dot(&fj.axis.cross(&(b.com - fj.origin)))
                        + fi.axis.dot(&(b.inertia * fj.axis));
                }
                m[(i, j)] = v;
                m[(j, i)] = v;
            }
        }
        m
    }

    /// Bias torques `c(q, qd) + g(q)` by the recursive Newton–Euler algorithm (world frame,
    /// zero joint acceleration, the fixed root accelerating at `-gravity` to include it).
    fn bias(&self, frames: &[LinkFrame], qd: &[f64; NUM_JOINTS], gravity: Vector3<f64>) -> Vec7 {
        let n = frames.len();
        // Per link: angular velocity and acceleration, linear acceleration of the frame
        // origin; then the force and the moment about the origin transmitted by the joint.
        let mut w = Vector3::zeros();
        let mut dw = Vector3::zeros();
        let mut acc = -gravity;
        let mut prev_origin = Vector3::zeros();
        let mut forces = [(Vector3::zeros(), Vector3::zeros()); 16];
        let mut big = Vec::new();
        let store: &mut [(Vector3<f64>, Vector3<f64>)] = if n <= forces.len() {
            &mut forces[..n]
        } else {
            big.resize(n, (Vector3::zeros(), Vector3::zeros()));
            &mut big
        };
        for (k, f) in frames.iter().enumerate() {
            let r = f.origin - prev_origin;
            acc += dw.cross(&r) + w.cross(&w.cross(&r));
            let rate = match self.joint(k) {
                Some(i) => f.axis * qd[i],
                None => Vector3::zeros(),
            };
            dw += w.cross(&rate);
            w += rate;
            let c = f.com - f.origin;
            let acc_com = acc + dw.cross(&c) + w.cross(&w.cross(&c));
            let force = acc_com * f.mass;
            let moment = f.inertia * dw + w.cross(&(f.inertia * w)) + c.cross(&force);
            store[k] = (force, moment);
            prev_origin = f.origin;
        }
        let mut tau = Vec7::zeros();
        let mut f_next = Vector3::zeros();
        let mut n_next = Vector3::zeros();
        let mut next_origin = Vector3::zeros();
        for k in (0..n).rev() {
            let (force, moment) = store[k];
            let o = frames[k].origin;
            let n_k = moment + n_next + (next_origin - o).cross(&f_next);
            let f_k = force + f_next;
            if let Some(i) = self.joint(k) {
                tau[i] = frames[k].axis.dot(&n_k);
            }
            f_next = f_k;
            n_next = n_k;
            next_origin = o;
        }
        tau
    }

    /// One physics step of `dt` in `substeps` substeps (see the module documentation),
    /// torques `tau` held; `gravity` is the acceleration of gravity felt by the links
    /// (zero in episodes: ideal gravity compensation). Returns false if the mass matrix
    /// stopped being positive definite (a diverged state).
    pub fn step(
        &self,
        q: &mut [f64; NUM_JOINTS],
        qd: &mut [f64; NUM_JOINTS],
        tau: &[f64; NUM_JOINTS],
        dt: f64,
        substeps: usize,
        gravity: Vector3<f64>,
    ) -> bool {
        let h = dt / substeps.max(1) as f64;
        let mut frames = Vec::with_capacity(self.model.chain.len());
        for _ in 0..substeps.max(1) {
            self.frames(q, &mut frames);
            let mut m = self.mass_matrix(&frames);
            let bias = self.bias(&frames, qd, gravity);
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
    use rapier3d_urdf::urdf_rs;

    fn dynamics() -> ArmDynamics {
        let robot = urdf_rs::read_from_string(ARM7_URDF).unwrap();
        ArmDynamics::new(ArmModel::from_robot(&robot).unwrap(), 0.0)
    }

    const Q: [f64; NUM_JOINTS] = [0.3, 0.6, 0.2, 0.9, 0.1, -0.3, 0.05];
    const QD: [f64; NUM_JOINTS] = [1.0, 0.5, -0.8, -0.5, 1.0, -0.5, 0.3];

    #[test]
    fn mass_matrix_is_the_kinematic_models() {
        let d = dynamics();
        let mut frames = Vec::new();
        d.frames(&Q, &mut frames);
        let a = d.mass_matrix(&frames);
        let b = d.model.mass_matrix(&Q);
        assert!((a - b).abs().max() < 1e-12, "{a} {b}");
    }

    /// Kinetic energy T = ½ qdᵀ M(q) qd; the Coriolis torques satisfy
    /// qdᵀ c(q, qd) = qdᵀ (Ṁ qd − ½ Ṁ qd) = ½ qdᵀ Ṁ qd (skew symmetry of Ṁ − 2C),
    /// with Ṁ by central differences along qd.
    #[test]
    fn coriolis_power_is_half_the_inertia_rate() {
        let d = dynamics();
        let mut frames = Vec::new();
        d.frames(&Q, &mut frames);
        let c = d.bias(&frames, &QD, Vector3::zeros());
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
        let mut frames = Vec::new();
        d.frames(&Q, &mut frames);
        let tau = d.bias(&frames, &[0.0; NUM_JOINTS], g);
        let potential = |q: &[f64; NUM_JOINTS]| -> f64 {
            let mut f = Vec::new();
            d.frames(q, &mut f);
            f.iter().map(|l| -l.mass * g.dot(&l.com)).sum()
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
        let d = dynamics();
        let energy = |q: &[f64; NUM_JOINTS], qd: &[f64; NUM_JOINTS]| {
            let v = Vec7::from_column_slice(qd);
            0.5 * (v.transpose() * d.model.mass_matrix(q) * v)[0]
        };
        let e0 = energy(&Q, &QD);
        let drift = |substeps: usize| {
            let (mut q, mut qd) = (Q, QD);
            for _ in 0..200 {
                assert!(d.step(
                    &mut q,
                    &mut qd,
                    &[0.0; NUM_JOINTS],
                    0.0025,
                    substeps,
                    Vector3::zeros()
                ));
            }
            (energy(&q, &qd) - e0).abs() / e0
        };
        let (coarse, fine) = (drift(1), drift(8));
        assert!(fine < 1e-3, "{fine}");
        assert!(fine < coarse, "{fine} {coarse}");
    }
}
