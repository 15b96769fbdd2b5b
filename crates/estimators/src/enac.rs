//! Episodic natural actor-critic with a constant baseline (Table 5,
//! Eqs. 44–47), with an optional block-diagonal Fisher matrix (Section 5.2),
//! and the options both eNACs share; the time-variant baseline (Table 6) is
//! in `enac_tv`.
//!
//! As docs/definition.md §3 fixes, F, g, φ (Φ) and r̄ in both tables are **sums** over the M
//! rollouts (the M in Q only makes sense that way). The Fisher matrix
//! reported in [`Estimate::fisher`] is the averaged one, F/M.

use crate::linalg::{
    Cholesky, Cond1, axpy, check_finite_matrix, condition_symmetric, dot, norm1,
    pinv_solve_symmetric,
};
use crate::{
    Estimate, EstimatorError, EstimatorKind, Fisher, GradientEstimator, Regularization,
    RolloutBatch,
};

/// Default limit on the condition number of the Fisher matrix when no
/// regularisation is chosen.
pub const DEFAULT_MAX_CONDITION: f64 = 1e12;

/// How a solving estimator (fd, eNAC, eNAC-tv) treats its linear system: the
/// regularisation and, without one, the largest condition number accepted.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolveOptions {
    /// Regularisation of the solve.
    pub regularization: Regularization,
    /// Limit on the condition number without regularisation
    /// (`f64::INFINITY` switches the check off).
    pub max_condition: f64,
}

impl Default for SolveOptions {
    /// No regularisation, condition limit [`DEFAULT_MAX_CONDITION`].
    fn default() -> Self {
        Self {
            regularization: Regularization::None,
            max_condition: DEFAULT_MAX_CONDITION,
        }
    }
}

pub(crate) fn check_options(
    reg: &Regularization,
    max_condition: f64,
) -> Result<(), EstimatorError> {
    reg.validate()?;
    if max_condition.is_nan() || max_condition < 1.0 {
        return Err(EstimatorError::InvalidParameter {
            name: "max_condition",
            value: max_condition,
            reason: "must be >= 1 (use f64::INFINITY to switch the check off)",
        });
    }
    Ok(())
}

/// The fewest rollouts an eNAC solve needs: without regularisation one more
/// than the largest Fisher block (the regression of Eq. 45 has K + 1
/// unknowns per block), else one.
pub(crate) fn natural_min_rollouts(
    solve: &SolveOptions,
    blocks: Option<&[usize]>,
    num_params: usize,
) -> usize {
    if solve.regularization.is_none() {
        blocks
            .and_then(|b| b.iter().copied().max())
            .unwrap_or(num_params)
            + 1
    } else {
        1
    }
}

pub(crate) fn resolve_blocks(
    blocks: &Option<Vec<usize>>,
    k: usize,
) -> Result<Vec<usize>, EstimatorError> {
    match blocks {
        None => Ok(vec![k]),
        Some(sizes) => {
            if sizes.is_empty() || sizes.contains(&0) || sizes.iter().sum::<usize>() != k {
                Err(EstimatorError::InvalidBlocks {
                    sizes: sizes.clone(),
                    num_params: k,
                })
            } else {
                Ok(sizes.clone())
            }
        }
    }
}

pub(crate) fn check_rollouts(
    estimator: &'static str,
    reg: &Regularization,
    m: usize,
    n: usize,
) -> Result<(), EstimatorError> {
    if m == 0 {
        return Err(EstimatorError::EmptyBatch);
    }
    if reg.is_none() && m < n + 1 {
        return Err(EstimatorError::NotEnoughRollouts {
            estimator,
            needed: n + 1,
            found: m,
            num_params: n,
        });
    }
    Ok(())
}

pub(crate) fn tikhonov_shift(reg: &Regularization, m: usize) -> f64 {
    match *reg {
        Regularization::Tikhonov { lambda } => m as f64 * lambda,
        _ => 0.0,
    }
}

/// One eNAC (Table 5) problem: natural gradient w, J0, averaged Fisher and
/// its condition number.
struct Table5 {
    w: Vec<f64>,
    j0: f64,
    fisher: Vec<f64>,
    cond: Cond1,
}

/// Solves Table 5 for the parameters `off..off + n` of score sums stored
/// M×`stride` row-major, with per-rollout returns `returns`.
fn table5(
    sums: &[f64],
    stride: usize,
    off: usize,
    n: usize,
    returns: &[f64],
    reg: &Regularization,
    max_condition: f64,
) -> Result<Table5, EstimatorError> {
    const F_NAME: &str = "Fisher matrix F (Table 5 line 4)";
    const S_NAME: &str = "M·F − φφᵀ (Table 5 line 7)";
    let m = returns.len();
    let mf = m as f64;
    // Sufficient statistics, lines 4-7 (sums).
    let mut f = vec![0.0; n * n];
    let mut g = vec![0.0; n];
    let mut phi = vec![0.0; n];
    let mut rbar = 0.0;
    for (i, &r) in returns.iter().enumerate() {
        let t = &sums[i * stride + off..i * stride + off + n];
        for c in 0..n {
            let tc = t[c];
            g[c] += tc * r;
            phi[c] += tc;
            for row in c..n {
                f[row + c * n] += t[row] * tc;
            }
        }
        rbar += r;
    }
    for c in 0..n {
        for row in c + 1..n {
            f[c + row * n] = f[row + c * n];
        }
    }
    check_finite_matrix(&f, F_NAME)?;
    let cond = condition_symmetric(&f, n);
    let fisher: Vec<f64> = f.iter().map(|v| v / mf).collect();
    if let Regularization::PseudoInverse { rcond } = *reg {
        // Schur complement in J0: (M F − φφᵀ) w = M g − φ r̄, J0 = (r̄ − φᵀw)/M.
        let mut s = f.clone();
        for c in 0..n {
            for row in 0..n {
                s[row + c * n] = mf * f[row + c * n] - phi[row] * phi[c];
            }
        }
        let rhs: Vec<f64> = g
            .iter()
            .zip(&phi)
            .map(|(gi, pi)| mf * gi - pi * rbar)
            .collect();
        let w = pinv_solve_symmetric(&s, n, &rhs, rcond)?;
        let j0 = (rbar - dot(&phi, &w)) / mf;
        return Ok(Table5 {
            w,
            j0,
            fisher,
            cond,
        });
    }
    if reg.is_none() && cond.value() > max_condition {
        return Err(EstimatorError::IllConditioned {
            matrix: F_NAME,
            condition_number: cond.value(),
            limit: max_condition,
        });
    }
    let shift = tikhonov_shift(reg, m);
    let mut freg = f;
    for i in 0..n {
        freg[i + i * n] += shift;
    }
    let chol_f =
        Cholesky::new(&freg, n).ok_or(EstimatorError::SingularMatrix { matrix: F_NAME })?;
    // S = M F − φφᵀ.
    let mut s = vec![0.0; n * n];
    for c in 0..n {
        for row in 0..n {
            s[row + c * n] = mf * freg[row + c * n] - phi[row] * phi[c];
        }
    }
    let chol_s = Cholesky::new(&s, n).ok_or(EstimatorError::SingularMatrix { matrix: S_NAME })?;
    if reg.is_none() {
        let bound = norm1(&s, n) * chol_s.inverse_norm1();
        if bound > max_condition {
            return Err(EstimatorError::IllConditioned {
                matrix: S_NAME,
                condition_number: bound,
                limit: max_condition,
            });
        }
    }
    // u = F⁻¹g, v = F⁻¹φ, z = S⁻¹φ.
    let mut u = g;
    chol_f.solve_in_place(&mut u);
    let mut v = phi.clone();
    chol_f.solve_in_place(&mut v);
    let mut z = phi.clone();
    chol_s.solve_in_place(&mut z);
    // Q = M⁻¹(1 + φᵀ S⁻¹ φ); b = Q (r̄ − φᵀ F⁻¹ g)   (line 7)
    let q = (1.0 + dot(&phi, &z)) / mf;
    let b = q * (rbar - dot(&phi, &u));
    // w = F⁻¹(g − φ b) = u − b v                      (line 8)
    let mut w = u;
    axpy(&mut w, -b, &v);
    Ok(Table5 {
        w,
        j0: b,
        fisher,
        cond,
    })
}

/// Episodic natural actor-critic with a constant baseline (Table 5).
///
/// With T = Σ_k ψ_k and R = Σ_l a_l r_l per rollout, and sums over the
/// rollouts: F = Σ T Tᵀ, g = Σ T R, φ = Σ T, r̄ = Σ R;
/// Q = M⁻¹(1 + φᵀ(M F − φφᵀ)⁻¹φ), b = Q(r̄ − φᵀF⁻¹g), w = F⁻¹(g − φ b).
/// This equals the least-squares regression of R on [Tᵀ, 1] (Eq. 45); b is
/// the fitted J0 (Eq. 44).
///
/// With [`block_diagonal`](Self::block_diagonal), the Fisher matrix is taken
/// as block-diagonal (one block per DOF, Section 5.2) and each block is
/// solved as its own Table 5 problem with its own J0.
///
/// # Example
/// ```
/// use motorskill_estimators::{Enac, GradientEstimator, RolloutBatch};
/// // Returns exactly linear in the score sums: R = 2 T + 5.
/// let mut batch = RolloutBatch::new(1, 1);
/// for t in [-1.0, 0.5, 2.0] {
///     batch.push(&[t], &[2.0 * t + 5.0], None)?;
/// }
/// let est = Enac::new().estimate(&batch)?;
/// assert!((est.gradient[0] - 2.0).abs() < 1e-12);
/// assert!((est.j0.unwrap() - 5.0).abs() < 1e-12);
/// # Ok::<(), motorskill_estimators::EstimatorError>(())
/// ```
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Enac {
    solve: SolveOptions,
    blocks: Option<Vec<usize>>,
}

impl Enac {
    /// No regularisation, condition limit [`DEFAULT_MAX_CONDITION`], full
    /// Fisher matrix.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// Chooses the regularisation of the Fisher solve.
    #[must_use]
    pub fn regularization(mut self, reg: Regularization) -> Self {
        self.solve.regularization = reg;
        self
    }

    /// Limit on the Fisher condition number without regularisation
    /// (`f64::INFINITY` switches the check off).
    #[must_use]
    pub fn max_condition(mut self, limit: f64) -> Self {
        self.solve.max_condition = limit;
        self
    }

    /// Block-diagonal Fisher matrix with consecutive blocks of these sizes
    /// (e.g. `vec![10; 7]` for a 7-DOF arm with 10 weights per DOF).
    #[must_use]
    pub fn block_diagonal(mut self, sizes: Vec<usize>) -> Self {
        self.blocks = Some(sizes);
        self
    }
}

impl Enac {
    /// Block-diagonal eNAC where each block b has its own returns (as the
    /// per-DOF rewards of Eq. 53): `block_returns[m * B + b]` is the return
    /// of rollout m for block b. Without block sizes set, the whole parameter
    /// vector is one block.
    pub fn estimate_block_returns(
        &self,
        batch: &RolloutBatch,
        block_returns: &[f64],
    ) -> Result<Estimate, EstimatorError> {
        let blocks = resolve_blocks(&self.blocks, batch.num_params())?;
        let nb = blocks.len();
        let m = batch.len();
        if block_returns.len() != m * nb {
            return Err(EstimatorError::LengthMismatch {
                what: "block returns",
                expected: m * nb,
                found: block_returns.len(),
            });
        }
        if let Some(index) = block_returns.iter().position(|v| !v.is_finite()) {
            return Err(EstimatorError::NonFinite {
                what: "block returns",
                rollout: index / nb.max(1),
                index: index % nb.max(1),
            });
        }
        let cols: Vec<Vec<f64>> = (0..nb)
            .map(|b| (0..m).map(|i| block_returns[i * nb + b]).collect())
            .collect();
        self.solve_blocks(batch, &blocks, |b| &cols[b])
    }

    fn solve_blocks<'a>(
        &self,
        batch: &RolloutBatch,
        blocks: &[usize],
        returns: impl Fn(usize) -> &'a [f64],
    ) -> Result<Estimate, EstimatorError> {
        check_options(&self.solve.regularization, self.solve.max_condition)?;
        let k = batch.num_params();
        let m = batch.len();
        let mut gradient = Vec::with_capacity(k);
        let mut j0s = Vec::with_capacity(blocks.len());
        let mut fishers = Vec::with_capacity(blocks.len());
        let mut cond: Option<Cond1> = None;
        let mut off = 0;
        for (bi, &n) in blocks.iter().enumerate() {
            check_rollouts("enac", &self.solve.regularization, m, n)?;
            let sol = table5(
                batch.score_sums(),
                k,
                off,
                n,
                returns(bi),
                &self.solve.regularization,
                self.solve.max_condition,
            )?;
            gradient.extend_from_slice(&sol.w);
            j0s.push(sol.j0);
            cond = Some(cond.map_or(sol.cond, |c| c.combine(sol.cond)));
            fishers.push((n, sol.fisher));
            off += n;
        }
        let fisher = if blocks.len() == 1 {
            let (n, f) = fishers.pop().unwrap_or_default();
            Fisher::new(n, f)?
        } else {
            Fisher::block_diagonal(&fishers)
        };
        let condition_number = cond.map_or(f64::INFINITY, Cond1::value);
        let mut est = Estimate::new(gradient, true);
        est.j0 = Some(j0s.iter().sum::<f64>() / j0s.len() as f64);
        est.baselines = j0s;
        est.fisher = Some(fisher);
        est.condition_number = Some(condition_number);
        est.num_rollouts = m;
        est.mean_return = batch.mean_return();
        Ok(est)
    }
}

impl GradientEstimator for Enac {
    fn kind(&self) -> EstimatorKind {
        EstimatorKind::Enac
    }

    fn min_rollouts(&self, num_params: usize) -> usize {
        natural_min_rollouts(&self.solve, self.blocks.as_deref(), num_params)
    }

    fn check_options(&self, _num_steps: usize) -> Result<(), EstimatorError> {
        check_options(&self.solve.regularization, self.solve.max_condition)
    }

    fn estimate(&self, batch: &RolloutBatch) -> Result<Estimate, EstimatorError> {
        if batch.is_empty() {
            return Err(EstimatorError::EmptyBatch);
        }
        if self.blocks.is_some() && !batch.block_returns().is_empty() {
            return self.estimate_block_returns(batch, batch.block_returns());
        }
        let blocks = resolve_blocks(&self.blocks, batch.num_params())?;
        let returns = batch.returns();
        self.solve_blocks(batch, &blocks, |_| returns)
    }
}
