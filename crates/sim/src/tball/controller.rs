//! The joint-space tracking controller of the episodes (see [`super::TballSim`]):
//! `tau = clamp(M(q) (ff qdd_d + Kp (q_d - q) + Kd (qd_d - qd)), ±effort)`, recomputed every
//! physics step from the measured state, with `Kp = omega^2` and `Kd = 2 zeta omega`.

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
    /// (of q), and the number of joints whose torque was clamped to its effort limit.
    pub fn torque(
        &self,
        mass: &Mat7,
        d: &Desired,
        q: &[f64; NUM_JOINTS],
        qd: &[f64; NUM_JOINTS],
    ) -> ([f64; NUM_JOINTS], usize) {
        let mut acc = SVector::<f64, NUM_JOINTS>::zeros();
        for j in 0..NUM_JOINTS {
            acc[j] = self.feedforward * d.qdd[j]
                + self.kp[j] * (d.q[j] - q[j])
                + self.kd[j] * (d.qd[j] - qd[j]);
        }
        let tau_cmd = mass * acc;
        let mut tau = [0.0; NUM_JOINTS];
        let mut saturated = 0;
        for j in 0..NUM_JOINTS {
            tau[j] = tau_cmd[j];
            let limit = self.efforts[j];
            if tau[j].abs() > limit {
                tau[j] = tau[j].clamp(-limit, limit);
                saturated += 1;
            }
        }
        (tau, saturated)
    }
}
