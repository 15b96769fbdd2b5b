//! Update rules of Table 1 and a convergence test.

use std::collections::VecDeque;

use crate::{Estimate, EstimatorError, Fisher};

/// How an estimate becomes a parameter change Δθ (Table 1 line 3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StepRule {
    /// Fixed learning rate: Δθ = α g (Eq. 11).
    Fixed {
        /// Learning rate α > 0.
        alpha: f64,
    },
    /// KL-bounded step (Eq. 32–35): Δθ = α_n d with α_n chosen so that
    /// ½ΔθᵀFΔθ = ε, F the Fisher estimate of the batch, i.e.
    /// α_n = √(2ε / dᵀFd). For a natural direction d = F⁻¹∇J this is
    /// Eq. (35) (the paper prints α_n = [ε ∇JᵀF⁻¹∇J]^{-1/2}, which does not
    /// satisfy its own constraint; we keep the constraint). A vanilla
    /// direction gets the same KL normalisation.
    NaturalKl {
        /// KL bound ε > 0.
        epsilon: f64,
    },
}

impl StepRule {
    /// Δθ for an estimate. The KL rule needs `est.fisher`.
    pub fn step(&self, est: &Estimate) -> Result<Vec<f64>, EstimatorError> {
        self.step_direction(&est.gradient, est.fisher.as_ref())
    }

    /// Δθ for a direction `d` and an optional Fisher matrix.
    ///
    /// A zero direction gives a zero step under both rules.
    pub fn step_direction(
        &self,
        d: &[f64],
        fisher: Option<&Fisher>,
    ) -> Result<Vec<f64>, EstimatorError> {
        if let Some(index) = d.iter().position(|v| !v.is_finite()) {
            return Err(EstimatorError::NonFinite {
                what: "step direction",
                rollout: 0,
                index,
            });
        }
        match *self {
            StepRule::Fixed { alpha } => {
                if !(alpha.is_finite() && alpha > 0.0) {
                    return Err(EstimatorError::InvalidParameter {
                        name: "learning rate alpha",
                        value: alpha,
                        reason: "must be finite and > 0",
                    });
                }
                Ok(d.iter().map(|v| alpha * v).collect())
            }
            StepRule::NaturalKl { epsilon } => {
                if !(epsilon.is_finite() && epsilon > 0.0) {
                    return Err(EstimatorError::InvalidParameter {
                        name: "KL bound epsilon",
                        value: epsilon,
                        reason: "must be finite and > 0",
                    });
                }
                let f = fisher.ok_or(EstimatorError::MissingFisher)?;
                if d.iter().all(|v| *v == 0.0) {
                    return Ok(vec![0.0; d.len()]);
                }
                let q = f.quadratic_form(d)?;
                if !(q.is_finite() && q > 0.0) {
                    return Err(EstimatorError::NonPositiveCurvature { value: q });
                }
                let alpha = (2.0 * epsilon / q).sqrt();
                Ok(d.iter().map(|v| alpha * v).collect())
            }
        }
    }
}

/// Convergence test of Table 1 line 4 ("until θ_m ≈ θ_{m+1}").
///
/// Converged once the last `window` observations all have a step norm
/// ‖Δθ‖ ≤ `step_tol` and their mean returns span at most `return_tol`
/// (max − min). Either tolerance may be `f64::INFINITY` to ignore it.
///
/// # Example
/// ```
/// use motorskill_estimators::Convergence;
/// let mut c = Convergence::new(2, 1e-3, 1e-2)?;
/// assert!(!c.observe(&[0.5], -10.0));
/// assert!(!c.observe(&[1e-4], -9.0));
/// assert!(c.observe(&[1e-4], -9.001));
/// # Ok::<(), motorskill_estimators::EstimatorError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Convergence {
    window: usize,
    step_tol: f64,
    return_tol: f64,
    history: VecDeque<(f64, f64)>,
}

impl Convergence {
    /// A test over `window` ≥ 1 iterations.
    pub fn new(window: usize, step_tol: f64, return_tol: f64) -> Result<Self, EstimatorError> {
        if window == 0 {
            return Err(EstimatorError::InvalidParameter {
                name: "convergence window",
                value: 0.0,
                reason: "must be at least 1",
            });
        }
        for (name, v) in [
            ("step tolerance", step_tol),
            ("return tolerance", return_tol),
        ] {
            if v.is_nan() || v < 0.0 {
                return Err(EstimatorError::InvalidParameter {
                    name,
                    value: v,
                    reason: "must be >= 0",
                });
            }
        }
        Ok(Self {
            window,
            step_tol,
            return_tol,
            history: VecDeque::with_capacity(window + 1),
        })
    }

    /// Records one iteration (its Δθ and the batch's mean return) and tells
    /// whether the test is now met.
    pub fn observe(&mut self, step: &[f64], mean_return: f64) -> bool {
        let norm = step.iter().map(|v| v * v).sum::<f64>().sqrt();
        self.observe_norm(norm, mean_return)
    }

    /// Records one iteration by its step norm ‖Δθ‖ and the batch's mean
    /// return, and tells whether the test is now met. As an
    /// [`Observer`](crate::learn::Observer) of the loop, the test stops a run.
    pub fn observe_norm(&mut self, norm: f64, mean_return: f64) -> bool {
        self.history.push_back((norm, mean_return));
        if self.history.len() > self.window {
            self.history.pop_front();
        }
        self.is_converged()
    }

    /// Whether the last `window` observations meet the test.
    #[must_use]
    pub fn is_converged(&self) -> bool {
        if self.history.len() < self.window {
            return false;
        }
        let steps_ok = self.history.iter().all(|(n, _)| *n <= self.step_tol);
        let (lo, hi) = self
            .history
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), (_, r)| {
                (lo.min(*r), hi.max(*r))
            });
        steps_ok && (hi - lo) <= self.return_tol
    }

    /// Forgets the history.
    pub fn reset(&mut self) {
        self.history.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kl_step_meets_its_bound() {
        let f = Fisher::new(2, vec![4.0, 1.0, 1.0, 3.0]).unwrap();
        let d = [1.0, -2.0];
        let step = StepRule::NaturalKl { epsilon: 0.01 }
            .step_direction(&d, Some(&f))
            .unwrap();
        let kl = 0.5 * f.quadratic_form(&step).unwrap();
        assert!((kl - 0.01).abs() < 1e-15);
        // Same direction.
        assert!((step[0] / step[1] - d[0] / d[1]).abs() < 1e-14);
        assert_eq!(
            StepRule::NaturalKl { epsilon: 0.01 }.step_direction(&d, None),
            Err(EstimatorError::MissingFisher)
        );
        let neg = Fisher::diagonal(&[-1.0, -1.0]);
        assert!(matches!(
            StepRule::NaturalKl { epsilon: 0.01 }.step_direction(&d, Some(&neg)),
            Err(EstimatorError::NonPositiveCurvature { .. })
        ));
        assert_eq!(
            StepRule::Fixed { alpha: 0.5 }
                .step_direction(&d, None)
                .unwrap(),
            vec![0.5, -1.0]
        );
        assert!(
            StepRule::Fixed { alpha: -1.0 }
                .step_direction(&d, None)
                .is_err()
        );
    }

    #[test]
    fn convergence_needs_a_full_quiet_window() {
        let mut c = Convergence::new(3, 0.1, 1.0).unwrap();
        assert!(!c.observe(&[0.01], 0.0));
        assert!(!c.observe(&[0.01], 0.5));
        assert!(c.observe(&[0.01], 0.9));
        assert!(!c.observe(&[0.01], 2.0)); // return jumped
        assert!(!c.observe(&[1.0], 2.0)); // big step
        c.reset();
        assert!(!c.is_converged());
        assert!(Convergence::new(0, 1.0, 1.0).is_err());
    }
}
