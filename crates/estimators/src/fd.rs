//! Finite-difference gradient estimation (Table 2, Eq. 13) and the
//! Kiefer–Wolfowitz and SPSA perturbation designs.

use rand::{Rng, RngExt};

use crate::linalg::{Cholesky, condition_symmetric, pinv_solve_symmetric};
use crate::{
    Estimate, EstimatorError, EstimatorKind, GradientEstimator, Regularization, RolloutBatch,
    SolveOptions,
};

/// Reference value J_ref of a finite-difference design (Section 2.1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FdReference {
    /// Forward differences: the design includes the unperturbed θ (Δθ = 0),
    /// J_ref = J(θ).
    #[default]
    Forward,
    /// Central differences: every perturbation comes with its negative,
    /// J_ref = J(θ − Δθ_i).
    Central,
}

/// Kiefer–Wolfowitz design: one parameter perturbed at a time by ±`delta`.
///
/// Returns l×K row-major perturbations: forward, l = K + 1 (the zero row
/// first, then δe_h); central, l = 2K (δe_h, −δe_h for each h). With these
/// designs Eq. (13) reproduces the classic one-sided and central differences.
pub fn kiefer_wolfowitz(
    num_params: usize,
    delta: f64,
    reference: FdReference,
) -> Result<Vec<f64>, EstimatorError> {
    check_delta(delta)?;
    let k = num_params;
    let mut out = Vec::new();
    match reference {
        FdReference::Forward => {
            out.resize(k, 0.0);
            for h in 0..k {
                let mut row = vec![0.0; k];
                row[h] = delta;
                out.extend_from_slice(&row);
            }
        }
        FdReference::Central => {
            for h in 0..k {
                for sign in [1.0, -1.0] {
                    let mut row = vec![0.0; k];
                    row[h] = sign * delta;
                    out.extend_from_slice(&row);
                }
            }
        }
    }
    Ok(out)
}

/// SPSA design: all parameters perturbed at once by ±`delta` with
/// independent fair signs drawn from `rng` (Sadegh & Spall 1997).
///
/// Returns l×K row-major perturbations: forward, l = `num_samples` + 1 (the
/// zero row first); central, l = 2·`num_samples` (each sign vector s as +δs
/// and −δs).
pub fn spsa<R: Rng + ?Sized>(
    num_params: usize,
    delta: f64,
    num_samples: usize,
    reference: FdReference,
    rng: &mut R,
) -> Result<Vec<f64>, EstimatorError> {
    check_delta(delta)?;
    let k = num_params;
    let mut out = Vec::new();
    if reference == FdReference::Forward {
        out.resize(k, 0.0);
    }
    for _ in 0..num_samples {
        let row: Vec<f64> = (0..k)
            .map(|_| if rng.random_bool(0.5) { delta } else { -delta })
            .collect();
        out.extend_from_slice(&row);
        if reference == FdReference::Central {
            out.extend(row.iter().map(|v| -v));
        }
    }
    Ok(out)
}

fn check_delta(delta: f64) -> Result<(), EstimatorError> {
    if delta.is_finite() && delta > 0.0 {
        Ok(())
    } else {
        Err(EstimatorError::InvalidParameter {
            name: "perturbation delta",
            value: delta,
            reason: "must be finite and > 0",
        })
    }
}

/// The finite-difference regression of Table 2 / Eq. (13):
/// [g_FDᵀ, J_ref]ᵀ = (ΔΘᵀΔΘ)⁻¹ΔΘᵀĴ with rows [Δθ_iᵀ, 1].
///
/// It is solved through the Schur complement of the constant column (the
/// same least-squares solution, better conditioned when δ ≪ 1):
/// g = (D̃ᵀD̃)⁻¹D̃ᵀ(Ĵ − J̄) with centred perturbations D̃, J_ref = J̄ − Δθ̄ᵀg.
/// [`Regularization::Tikhonov`] adds l·λ to D̃ᵀD̃ (λ per perturbation);
/// [`Regularization::PseudoInverse`] returns the minimum-norm solution.
///
/// # Example
/// ```
/// use motorskill_estimators::{FdReference, FiniteDifference, kiefer_wolfowitz};
/// let d = kiefer_wolfowitz(2, 0.1, FdReference::Central)?;
/// // J(θ + Δθ) = 3 Δθ_0 − Δθ_1 + 7.
/// let j: Vec<f64> = d.chunks(2).map(|p| 3.0 * p[0] - p[1] + 7.0).collect();
/// let est = FiniteDifference::new().estimate_fd(&d, &j)?;
/// assert!((est.gradient[0] - 3.0).abs() < 1e-12 && (est.gradient[1] + 1.0).abs() < 1e-12);
/// # Ok::<(), motorskill_estimators::EstimatorError>(())
/// ```
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FiniteDifference {
    solve: SolveOptions,
}

impl FiniteDifference {
    /// No regularisation.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// Chooses the regularisation of the perturbation solve.
    #[must_use]
    pub fn regularization(mut self, reg: Regularization) -> Self {
        self.solve.regularization = reg;
        self
    }

    /// Limit on the condition number of D̃ᵀD̃ without regularisation
    /// (`f64::INFINITY` switches the check off).
    #[must_use]
    pub fn max_condition(mut self, limit: f64) -> Self {
        self.solve.max_condition = limit;
        self
    }

    /// Eq. (13) from l×K row-major `perturbations` and their `returns` Ĵ_i.
    pub fn estimate_fd(
        &self,
        perturbations: &[f64],
        returns: &[f64],
    ) -> Result<Estimate, EstimatorError> {
        const NAME: &str = "perturbation scatter ΔΘᵀΔΘ (Eq. 13)";
        self.solve.regularization.validate()?;
        let l = returns.len();
        if l == 0 {
            return Err(EstimatorError::EmptyBatch);
        }
        if !perturbations.len().is_multiple_of(l) || perturbations.is_empty() {
            return Err(EstimatorError::LengthMismatch {
                what: "perturbations (l rows of K)",
                expected: l * (perturbations.len() / l).max(1),
                found: perturbations.len(),
            });
        }
        let k = perturbations.len() / l;
        for (i, row) in perturbations.chunks_exact(k).enumerate() {
            if let Some(index) = row.iter().position(|v| !v.is_finite()) {
                return Err(EstimatorError::NonFinite {
                    what: "perturbation",
                    rollout: i,
                    index,
                });
            }
        }
        if let Some(i) = returns.iter().position(|v| !v.is_finite()) {
            return Err(EstimatorError::NonFinite {
                what: "returns",
                rollout: i,
                index: 0,
            });
        }
        if self.solve.regularization.is_none() && l < k + 1 {
            return Err(EstimatorError::NotEnoughRollouts {
                estimator: "fd",
                needed: k + 1,
                found: l,
                num_params: k,
            });
        }
        let lf = l as f64;
        let jbar = returns.iter().sum::<f64>() / lf;
        let mut dbar = vec![0.0; k];
        for row in perturbations.chunks_exact(k) {
            crate::linalg::axpy(&mut dbar, 1.0 / lf, row);
        }
        let mut a = vec![0.0; k * k];
        let mut rhs = vec![0.0; k];
        let mut centred = vec![0.0; k];
        for (row, &j) in perturbations.chunks_exact(k).zip(returns) {
            for h in 0..k {
                centred[h] = row[h] - dbar[h];
            }
            crate::linalg::axpy(&mut rhs, j - jbar, &centred);
            for c in 0..k {
                for r in c..k {
                    a[r + c * k] += centred[r] * centred[c];
                }
            }
        }
        for c in 0..k {
            for r in c + 1..k {
                a[c + r * k] = a[r + c * k];
            }
        }
        crate::linalg::check_finite_matrix(&a, NAME)?;
        let cond = condition_symmetric(&a, k).value();
        let g = match self.solve.regularization {
            Regularization::PseudoInverse { rcond } => pinv_solve_symmetric(&a, k, &rhs, rcond)?,
            reg => {
                if reg.is_none() && cond > self.solve.max_condition {
                    return Err(EstimatorError::IllConditioned {
                        matrix: NAME,
                        condition_number: cond,
                        limit: self.solve.max_condition,
                    });
                }
                if let Regularization::Tikhonov { lambda } = reg {
                    for i in 0..k {
                        a[i + i * k] += lf * lambda;
                    }
                }
                let chol =
                    Cholesky::new(&a, k).ok_or(EstimatorError::SingularMatrix { matrix: NAME })?;
                let mut g = rhs;
                chol.solve_in_place(&mut g);
                g
            }
        };
        let j_ref = jbar - crate::linalg::dot(&dbar, &g);
        let mut est = Estimate::new(g, false);
        est.condition_number = Some(cond);
        est.j0 = Some(j_ref);
        est.baselines = vec![j_ref];
        est.num_rollouts = l;
        est.mean_return = jbar;
        Ok(est)
    }
}

impl GradientEstimator for FiniteDifference {
    fn kind(&self) -> EstimatorKind {
        EstimatorKind::Fd
    }

    fn min_rollouts(&self, num_params: usize) -> usize {
        if self.solve.regularization.is_none() {
            num_params + 1
        } else {
            2
        }
    }

    fn check_options(&self, _num_steps: usize) -> Result<(), EstimatorError> {
        crate::enac::check_options(&self.solve.regularization, self.solve.max_condition)
    }

    /// Uses the perturbations stored with
    /// [`RolloutBatch::push_perturbed`] and the returns Ĵ_i = Σ_k a_k r_k.
    fn estimate(&self, batch: &RolloutBatch) -> Result<Estimate, EstimatorError> {
        if batch.is_empty() {
            return Err(EstimatorError::EmptyBatch);
        }
        if !batch.is_perturbed() {
            return Err(EstimatorError::MissingPerturbations);
        }
        self.estimate_fd(batch.perturbations(), batch.returns())
    }
}
