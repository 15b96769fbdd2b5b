//! Desired joint trajectories at the policy rate.

use serde::{Deserialize, Serialize};

use super::{NUM_JOINTS, TballError};

/// A desired joint trajectory sampled at the policy rate: sample k holds the desired joint
/// positions (rad), velocities (rad/s) and accelerations (rad/s^2) at time `k * dt`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct JointTrajectory {
    /// Sample spacing (s); must equal the simulation's policy step.
    pub dt: f64,
    /// Desired joint positions.
    pub q: Vec<[f64; NUM_JOINTS]>,
    /// Desired joint velocities.
    pub qd: Vec<[f64; NUM_JOINTS]>,
    /// Desired joint accelerations.
    pub qdd: Vec<[f64; NUM_JOINTS]>,
}

/// Desired joint state at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Desired {
    pub q: [f64; NUM_JOINTS],
    pub qd: [f64; NUM_JOINTS],
    pub qdd: [f64; NUM_JOINTS],
}

impl JointTrajectory {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.q.len()
    }

    /// True if there is no sample.
    pub fn is_empty(&self) -> bool {
        self.q.is_empty()
    }

    /// Time of the last sample (s).
    pub fn duration(&self) -> f64 {
        self.dt * self.len().saturating_sub(1) as f64
    }

    /// Acceleration cost of docs/definition.md §5 per joint: `sum_i qdd_{k,i}^2 * dt` over the samples.
    pub fn acceleration_cost(&self) -> [f64; NUM_JOINTS] {
        let mut c = [0.0; NUM_JOINTS];
        for a in &self.qdd {
            for (ck, ak) in c.iter_mut().zip(a) {
                *ck += ak * ak * self.dt;
            }
        }
        c
    }

    /// Checks the shape (non-empty, equal lengths, `dt` equal to `policy_dt`) and that every
    /// value is finite.
    pub fn validate(&self, policy_dt: f64) -> Result<(), TballError> {
        if self.q.is_empty() {
            return Err(TballError::TrajectoryShape {
                message: "no samples".into(),
            });
        }
        if self.qd.len() != self.q.len() || self.qdd.len() != self.q.len() {
            return Err(TballError::TrajectoryShape {
                message: format!(
                    "q, qd, qdd have {}, {}, {} samples; they must be equal",
                    self.q.len(),
                    self.qd.len(),
                    self.qdd.len()
                ),
            });
        }
        if !self.dt.is_finite() || (self.dt - policy_dt).abs() > 1e-9 * policy_dt.max(1.0) {
            return Err(TballError::TrajectoryShape {
                message: format!("dt = {} s, but the policy step is {policy_dt} s", self.dt),
            });
        }
        for (field, data) in [("q", &self.q), ("qd", &self.qd), ("qdd", &self.qdd)] {
            for (step, row) in data.iter().enumerate() {
                if let Some(joint) = row.iter().position(|v| !v.is_finite()) {
                    return Err(TballError::TrajectoryNotFinite { field, step, joint });
                }
            }
        }
        Ok(())
    }

    /// Desired state at time `t` (s): q, qd and qdd linearly interpolated between the two
    /// neighbouring samples; before the first sample the first sample is used; after the
    /// last, the last position is held at zero velocity and acceleration.
    pub(crate) fn sample(&self, t: f64) -> Desired {
        let n = self.q.len();
        let s = (t / self.dt).max(0.0);
        let k = s.floor() as usize;
        if k + 1 >= n {
            let last = n - 1;
            if k == last && s - k as f64 <= 1e-9 {
                return Desired {
                    q: self.q[last],
                    qd: self.qd[last],
                    qdd: self.qdd[last],
                };
            }
            return Desired {
                q: self.q[last],
                qd: [0.0; NUM_JOINTS],
                qdd: [0.0; NUM_JOINTS],
            };
        }
        let a = s - k as f64;
        let lerp = |x: &[[f64; NUM_JOINTS]]| {
            let mut out = [0.0; NUM_JOINTS];
            for (j, o) in out.iter_mut().enumerate() {
                *o = x[k][j] + a * (x[k + 1][j] - x[k][j]);
            }
            out
        };
        Desired {
            q: lerp(&self.q),
            qd: lerp(&self.qd),
            qdd: lerp(&self.qdd),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn traj() -> JointTrajectory {
        JointTrajectory {
            dt: 0.01,
            q: vec![[0.0; NUM_JOINTS], [1.0; NUM_JOINTS]],
            qd: vec![[2.0; NUM_JOINTS], [4.0; NUM_JOINTS]],
            qdd: vec![[0.0; NUM_JOINTS]; 2],
        }
    }

    #[test]
    fn interpolates_and_holds() {
        let t = traj();
        let d = t.sample(0.0025);
        assert!((d.q[3] - 0.25).abs() < 1e-12);
        assert!((d.qd[3] - 2.5).abs() < 1e-12);
        let d = t.sample(0.5);
        assert_eq!(d.q[0], 1.0);
        assert_eq!(d.qd[0], 0.0);
    }

    #[test]
    fn rejects_bad_shapes() {
        let mut t = traj();
        t.qd.pop();
        assert!(matches!(
            t.validate(0.01),
            Err(TballError::TrajectoryShape { .. })
        ));
        let mut t = traj();
        t.qdd[1][4] = f64::NAN;
        assert!(matches!(
            t.validate(0.01),
            Err(TballError::TrajectoryNotFinite {
                field: "qdd",
                step: 1,
                joint: 4
            })
        ));
        assert!(matches!(
            traj().validate(0.02),
            Err(TballError::TrajectoryShape { .. })
        ));
    }
}
