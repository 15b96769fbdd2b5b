//! Episodic natural actor-critic with a time-variant baseline (Table 6,
//! Eqs. 48–50), optionally with fewer piecewise-constant baselines
//! (Section 4.3.2) and a block-diagonal Fisher matrix (Section 5.2). As
//! docs/definition.md §3 fixes, F, g, Φ and r̄ are **sums** over the M
//! rollouts.

use crate::enac::{
    SolveOptions, check_options, check_rollouts, natural_min_rollouts, resolve_blocks,
    tikhonov_shift,
};
use crate::linalg::{
    Cond1, Lu, axpy, check_finite_matrix, condition_general, dot, norm1, pinv_solve_general,
};
use crate::{
    Estimate, EstimatorError, EstimatorKind, Fisher, GradientEstimator, Regularization,
    RolloutBatch,
};

/// One Table 6 problem.
struct Table6 {
    w: Vec<f64>,
    b: Vec<f64>,
    fisher: Vec<f64>,
    cond: Cond1,
}

/// Steps `(first, count)` of each of `n` equal segments of `s` steps.
fn segments(s: usize, n: usize) -> Vec<(usize, usize)> {
    (0..n)
        .map(|j| (j * s / n, (j + 1) * s / n - j * s / n))
        .collect()
}

/// Table 6 for one block, with one baseline per step or, with `segments`,
/// the orthonormal piecewise-constant baselines of [`EnacTv::time_segments`]
/// (the returned `b` is then expanded to one value per step).
fn table6(
    batch: &RolloutBatch,
    full: &[f64],
    off: usize,
    n: usize,
    reg: &Regularization,
    max_condition: f64,
    segments: Option<&[(usize, usize)]>,
) -> Result<Table6, EstimatorError> {
    let Some(segs) = segments else {
        return table6_solve(
            batch,
            full,
            (off, n),
            (batch.cumulative_sum(), batch.weighted_reward_sum()),
            reg,
            max_condition,
        );
    };
    let k = batch.num_params();
    let (phi, rbar) = (batch.cumulative_sum(), batch.weighted_reward_sum());
    let mut phi_x = vec![0.0; segs.len() * k];
    let mut rbar_x = vec![0.0; segs.len()];
    for (j, &(first, len)) in segs.iter().enumerate() {
        let chi = 1.0 / (len as f64).sqrt();
        for h in first..first + len {
            axpy(
                &mut phi_x[j * k..(j + 1) * k],
                chi,
                &phi[h * k..(h + 1) * k],
            );
            rbar_x[j] += chi * rbar[h];
        }
    }
    let mut sol = table6_solve(batch, full, (off, n), (&phi_x, &rbar_x), reg, max_condition)?;
    // b_h = χ_j(h) β_j on the steps of segment j.
    let mut b = Vec::with_capacity(batch.num_steps());
    for (&(_, len), beta) in segs.iter().zip(&sol.b) {
        b.extend(std::iter::repeat_n(beta / (len as f64).sqrt(), len));
    }
    sol.b = b;
    Ok(sol)
}

/// The `(off, n)` diagonal block (n×n, column-major) of the K×K
/// column-major matrix `full`.
fn block_of(full: &[f64], k: usize, (off, n): (usize, usize)) -> Vec<f64> {
    let mut f = vec![0.0; n * n];
    for (j, col) in f.chunks_exact_mut(n).enumerate() {
        let src = (off + j) * k + off;
        col.copy_from_slice(&full[src..src + n]);
    }
    f
}

/// Table 6 line 5 for the block `(off, n)`: g = Σ_m Σ_k c_k a_k r_k, from
/// the batch's per-step sums (rows of K).
fn gradient_block(batch: &RolloutBatch, (off, n): (usize, usize)) -> Vec<f64> {
    let mut g = vec![0.0; n];
    for row in batch
        .cumulative_reward_sum()
        .chunks_exact(batch.num_params())
    {
        for (gi, v) in g.iter_mut().zip(&row[off..off + n]) {
            *gi += v;
        }
    }
    g
}

/// Φ Φᵀ = Σ_h φ_h φ_hᵀ (n×n, column-major) over the rows φ_h of Φ:
/// the lower triangle accumulated, then mirrored (it is symmetric).
fn phi_phi_t<'a>(rows: impl Iterator<Item = &'a [f64]>, n: usize) -> Vec<f64> {
    let mut ppt = vec![0.0; n * n];
    for p in rows {
        for c in 0..n {
            let pc = p[c];
            let col = &mut ppt[c * n + c..(c + 1) * n];
            for (d, v) in col.iter_mut().zip(&p[c..]) {
                *d += pc * v;
            }
        }
    }
    for c in 0..n {
        for row in c + 1..n {
            ppt[c + row * n] = ppt[row + c * n];
        }
    }
    ppt
}

/// The lines of Table 6 for the block `(off, n)` of the parameters, with
/// `(Φ, r̄)` given: Φ as S' rows of K (stride K), r̄ of length S'.
fn table6_solve(
    batch: &RolloutBatch,
    full: &[f64],
    (off, n): (usize, usize),
    (phi_all, rbar): (&[f64], &[f64]),
    reg: &Regularization,
    max_condition: f64,
) -> Result<Table6, EstimatorError> {
    const F_NAME: &str = "Fisher matrix F (Table 6 line 4)";
    const G_NAME: &str = "M·F − ΦΦᵀ (Table 6 line 7)";
    let (k, m) = (batch.num_params(), batch.len());
    let s = rbar.len();
    let mf = m as f64;
    // The other sums are kept by the batch, accumulated at push time.
    // Line 4: F = Σ_m Σ_k c_k ψ_kᵀ (this block of the K×K sum `full`).
    let f = block_of(full, k, (off, n));
    // Line 6: Φ = [φ_0 … φ_H], φ_h = Σ_m c_h: rows of the S×K sum, stride K.
    let phi_row = |step: usize| &phi_all[step * k + off..step * k + off + n];
    // Line 5: g = Σ_m Σ_k c_k a_k r_k.  Line 7: r̄_h = Σ_m a_h r_h.
    let g = gradient_block(batch, (off, n));
    check_finite_matrix(&f, F_NAME)?;
    let fisher: Vec<f64> = f.iter().map(|v| v / mf).collect();
    let phi_t = |x: &[f64], out: &mut [f64]| {
        // out (S) = Φᵀ x
        for (step, o) in out.iter_mut().enumerate() {
            *o = dot(phi_row(step), x);
        }
    };
    let phi_mul = |y: &[f64], out: &mut [f64]| {
        // out (n) = Φ y
        out.iter_mut().for_each(|v| *v = 0.0);
        for (step, &yk) in y.iter().enumerate() {
            axpy(out, yk, phi_row(step));
        }
    };
    // G = M F − Φ Φᵀ (n×n).
    let ppt = phi_phi_t((0..s).map(phi_row), n);
    if let Regularization::PseudoInverse { rcond } = *reg {
        let cond = condition_general(&f, n);
        // Schur complement in the baselines: G w = M g − Φ r̄, b = (r̄ − Φᵀw)/M.
        let gm: Vec<f64> = f.iter().zip(&ppt).map(|(fi, pi)| mf * fi - pi).collect();
        let mut pr = vec![0.0; n];
        phi_mul(rbar, &mut pr);
        let rhs: Vec<f64> = g.iter().zip(&pr).map(|(gi, p)| mf * gi - p).collect();
        let w = pinv_solve_general(&gm, n, &rhs, rcond)?;
        let mut b = vec![0.0; s];
        phi_t(&w, &mut b);
        for (bk, rk) in b.iter_mut().zip(rbar) {
            *bk = (rk - *bk) / mf;
        }
        return Ok(Table6 { w, b, fisher, cond });
    }
    // κ₁(F) from its LU, which is reused for the solves when F is not shifted.
    let lu_plain = Lu::new(&f, n);
    let cond = Cond1 {
        norm: norm1(&f, n),
        inv_norm: lu_plain.as_ref().map_or(f64::INFINITY, Lu::inverse_norm1),
    };
    if reg.is_none() && cond.value() > max_condition {
        return Err(EstimatorError::IllConditioned {
            matrix: F_NAME,
            condition_number: cond.value(),
            limit: max_condition,
        });
    }
    let shift = tikhonov_shift(reg, m);
    let mut freg = f;
    let lu_f = if shift == 0.0 {
        lu_plain
    } else {
        for i in 0..n {
            freg[i + i * n] += shift;
        }
        Lu::new(&freg, n)
    }
    .ok_or(EstimatorError::SingularMatrix { matrix: F_NAME })?;
    let gm: Vec<f64> = freg.iter().zip(&ppt).map(|(fi, pi)| mf * fi - pi).collect();
    let lu_g = Lu::new(&gm, n).ok_or(EstimatorError::SingularMatrix { matrix: G_NAME })?;
    if reg.is_none() {
        let bound = norm1(&gm, n) * lu_g.inverse_norm1();
        if bound > max_condition {
            return Err(EstimatorError::IllConditioned {
                matrix: G_NAME,
                condition_number: bound,
                limit: max_condition,
            });
        }
    }
    // u = F⁻¹ g; v = r̄ − Φᵀ u.
    let mut u = g.clone();
    lu_f.solve_in_place(&mut u);
    let mut v = vec![0.0; s];
    phi_t(&u, &mut v);
    for (vk, rk) in v.iter_mut().zip(rbar) {
        *vk = rk - *vk;
    }
    // b = Q v = M⁻¹ (v + Φᵀ G⁻¹ Φ v)   (Q applied, never formed)
    let mut z = vec![0.0; n];
    phi_mul(&v, &mut z);
    lu_g.solve_in_place(&mut z);
    let mut b = vec![0.0; s];
    phi_t(&z, &mut b);
    for (bk, vk) in b.iter_mut().zip(&v) {
        *bk = (*bk + vk) / mf;
    }
    // w = F⁻¹ (g − Φ b)   (line 8)
    let mut pb = vec![0.0; n];
    phi_mul(&b, &mut pb);
    let mut w: Vec<f64> = g.iter().zip(&pb).map(|(gi, p)| gi - p).collect();
    lu_f.solve_in_place(&mut w);
    Ok(Table6 { w, b, fisher, cond })
}

/// Episodic natural actor-critic with a time-variant baseline (Table 6),
/// literally: one baseline term b_k per time step (S = H + 1 of them; the
/// "K" of Table 6 is the number of time steps).
///
/// With c_k = Σ_{l≤k} ψ_l and sums over the rollouts:
/// F = Σ Σ_k c_k ψ_kᵀ (not symmetric: LU with partial pivoting),
/// g = Σ Σ_k c_k a_k r_k, Φ = [φ_0 … φ_H], φ_h = Σ c_h, r̄_h = Σ a_h r_h;
/// b = Q(r̄ − ΦᵀF⁻¹g), Q = M⁻¹(I + Φᵀ(M F − ΦΦᵀ)⁻¹Φ), w = F⁻¹(g − Φ b).
/// The S×S matrix Q is never formed; it is applied to vectors. Φ, g and r̄
/// are sums the [`RolloutBatch`] accumulates at push time; F is summed when
/// the estimate asks for it (only this estimator needs it), so an estimate
/// costs O(M·S·K² + K³).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct EnacTv {
    solve: SolveOptions,
    blocks: Option<Vec<usize>>,
    segments: Option<usize>,
}

impl EnacTv {
    /// No regularisation, condition limit [`DEFAULT_MAX_CONDITION`](crate::DEFAULT_MAX_CONDITION), full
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

    /// Block-diagonal Fisher matrix: each block is its own Table 6 problem with
    /// its own S baselines.
    #[must_use]
    pub fn block_diagonal(mut self, sizes: Vec<usize>) -> Self {
        self.blocks = Some(sizes);
        self
    }
}

impl EnacTv {
    /// Fewer time-variant basis functions (Section 4.3.2): instead of one
    /// baseline per step, `n` piecewise-constant ones on equal segments of
    /// the S steps (segment j covers steps ⌊jS/n⌋ … ⌊(j+1)S/n⌋ − 1). They
    /// enter Table 6 orthonormalised, as χ_j = 1/√L_j on a segment of L_j
    /// steps: Φ becomes ΦX and r̄ becomes Xᵀr̄ with X = [χ_0 … χ_{n−1}], so
    /// Q is n×n and the lines of Table 6 stay as they are. `n` = S is the
    /// literal table (bit for bit); `n` must lie in 1..=S.
    #[must_use]
    pub fn time_segments(mut self, n: usize) -> Self {
        self.segments = Some(n);
        self
    }
}

impl GradientEstimator for EnacTv {
    fn kind(&self) -> EstimatorKind {
        EstimatorKind::EnacTv
    }

    fn min_rollouts(&self, num_params: usize) -> usize {
        natural_min_rollouts(&self.solve, self.blocks.as_deref(), num_params)
    }

    fn check_options(&self, num_steps: usize) -> Result<(), EstimatorError> {
        check_options(&self.solve.regularization, self.solve.max_condition)?;
        match self.segments {
            Some(n) if !(1..=num_steps).contains(&n) => Err(EstimatorError::InvalidParameter {
                name: "time segments",
                value: n as f64,
                reason: "must lie in 1..=S, the number of steps",
            }),
            _ => Ok(()),
        }
    }

    fn estimate(&self, batch: &RolloutBatch) -> Result<Estimate, EstimatorError> {
        if batch.is_empty() {
            return Err(EstimatorError::EmptyBatch);
        }
        check_options(&self.solve.regularization, self.solve.max_condition)?;
        let k = batch.num_params();
        let m = batch.len();
        let blocks = resolve_blocks(&self.blocks, k)?;
        let mut gradient = Vec::with_capacity(k);
        let mut baselines = Vec::with_capacity(blocks.len() * batch.num_steps());
        let mut fishers = Vec::with_capacity(blocks.len());
        let mut j0 = 0.0;
        let mut cond: Option<Cond1> = None;
        let mut off = 0;
        let segs = match self.segments {
            None => None,
            Some(n) if (1..=batch.num_steps()).contains(&n) => Some(segments(batch.num_steps(), n)),
            Some(n) => {
                return Err(EstimatorError::InvalidParameter {
                    name: "time segments",
                    value: n as f64,
                    reason: "must lie in 1..=S, the number of steps",
                });
            }
        };
        let full = batch.tv_fisher_sum();
        for &n in &blocks {
            check_rollouts("enac-tv", &self.solve.regularization, m, n)?;
            let sol = table6(
                batch,
                &full,
                off,
                n,
                &self.solve.regularization,
                self.solve.max_condition,
                segs.as_deref(),
            )?;
            gradient.extend_from_slice(&sol.w);
            j0 += sol.b.iter().sum::<f64>();
            baselines.extend_from_slice(&sol.b);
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
        let mut est = Estimate::new(gradient, true);
        est.j0 = Some(j0 / blocks.len() as f64);
        est.baselines = baselines;
        est.fisher = Some(fisher);
        est.condition_number = Some(cond.map_or(f64::INFINITY, Cond1::value));
        est.num_rollouts = m;
        est.mean_return = batch.mean_return();
        Ok(est)
    }
}
