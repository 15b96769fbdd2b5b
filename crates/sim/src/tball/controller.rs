//! The joint-space tracking controller of the episodes (see [`super::TballSim`]):
//! `tau = clamp(M(q) (ff qdd_d + Kp (q_d - q) + Kd (qd_d - qd)) + g(q), ±effort)`, recomputed
//! every physics step from the measured state, with `Kp = omega^2`, `Kd = 2 zeta omega` and
//! `g(q)` the gravity torques of our model of the arm: the whole torque, gravity
//! compensation included, is bounded by the URDF's `<limit effort>`.

use nalgebra::SVector;

use super::kinematics::Mat7;
use super::trajectory::Desired;
use super::{ControllerGains, NUM_JOINTS};

/// The controller's gains and the joints' effort limits.
#[derive(Clone, Copy, Debug)]
pub(super) struct Controller {
    kp: [f64; NUM_JOINTS],
    kd: [f64; NUM_JOINTS],
    feedforward: f64,
    efforts: [f64; NUM_JOINTS],
}

/// The torques of one physics step and how they compare with the effort limits.
#[derive(Clone, Copy, Debug)]
pub(super) struct Command {
    /// The applied joint torques (N m), within the effort limits.
    pub tau: [f64; NUM_JOINTS],
    /// Joints whose demanded torque was clamped to the limit.
    pub saturated: usize,
    /// Largest |tau_j| / effort_j demanded before the clamp.
    pub demand_ratio: f64,
    /// Largest |tau_j| / effort_j applied (≤ 1).
    pub effort_ratio: f64,
}

impl Controller {
    /// The controller of `gains` for joints with effort limits `efforts` (N m).
    pub fn new(gains: &ControllerGains, efforts: &[f64]) -> Self {
        Self {
            kp: std::array::from_fn(|j| gains.omega[j] * gains.omega[j]),
            kd: std::array::from_fn(|j| 2.0 * gains.zeta[j] * gains.omega[j]),
            feedforward: gains.feedforward,
            efforts: std::array::from_fn(|j| efforts[j]),
        }
    }

    /// The joint torques (N m) tracking `d` from the state (q, qd) with mass matrix `mass`
    /// and gravity torques `gravity` (both of q), clamped to the effort limits.
    pub fn torque(
        &self,
        mass: &Mat7,
        gravity: &[f64; NUM_JOINTS],
        d: &Desired,
        q: &[f64; NUM_JOINTS],
        qd: &[f64; NUM_JOINTS],
    ) -> Command {
        let mut acc = SVector::<f64, NUM_JOINTS>::zeros();
        for j in 0..NUM_JOINTS {
            acc[j] = self.feedforward * d.qdd[j]
                + self.kp[j] * (d.q[j] - q[j])
                + self.kd[j] * (d.qd[j] - qd[j]);
        }
        let tau_cmd = mass * acc;
        let mut out = Command {
            tau: [0.0; NUM_JOINTS],
            saturated: 0,
            demand_ratio: 0.0,
            effort_ratio: 0.0,
        };
        for j in 0..NUM_JOINTS {
            let limit = self.efforts[j];
            let demand = tau_cmd[j] + gravity[j];
            out.demand_ratio = out.demand_ratio.max(demand.abs() / limit);
            out.tau[j] = demand;
            if demand.abs() > limit {
                out.tau[j] = demand.clamp(-limit, limit);
                out.saturated += 1;
            }
            out.effort_ratio = out.effort_ratio.max(out.tau[j].abs() / limit);
        }
        out
    }
}
