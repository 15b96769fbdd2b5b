//! How hard a benchmark is for 'vanilla' and for natural gradient ascent in
//! the noise-free limit (Section 3 against Section 4).
//!
//! The noise-free return of every benchmark is the exact quadratic
//! `J(θ) = J(0) + 2bᵀθ − θᵀAθ` ([`crate::benchmark::ReturnQuadratic`]), and for white
//! exploration the Fisher information of an episode is `F = G/σ²` with the
//! constant metric `G = Σ_k B_kᵀB_k` ([`Benchmark::exploration_metric`]).
//! Exact vanilla ascent `θ ← θ + h(b − Aθ) = θ + (h/2)∇J` (Eq. 11 with a
//! constant rate) therefore converges at the rates set by the eigenvalues of
//! `A`, exact natural ascent `θ ← θ + hG⁻¹(b − Aθ)`, a constant-rate step
//! along `F⁻¹∇J` (Eq. 35), at those of `G⁻¹A`. Both are linear iterations
//! `e ← (I − hA)e` on the error `e = θ − θ*` (whitened by G for the natural
//! one), whose normalised gap (docs/definition.md §2.4) after n steps is, in the eigenbasis
//! `(λ_i, v_i)` of the (metric-whitened) `A`,
//!
//! ```text
//! gap_n = Σ_i λ_i c_i² (1 − hλ_i)^{2n} / Σ_i λ_i c_i²,   c_i = v_iᵀ e_0.
//! ```
//!
//! [`conditioning`] reports both condition numbers and the fewest updates
//! either exact ascent needs to reach a gap, with its best constant step.
//! These are lower bounds for the estimators: with M rollouts per update,
//! an estimator following that metric with a constant step needs at least
//! that many updates, and what it needs beyond them is the price of its
//! gradient estimate's variance.

use nalgebra::{DMatrix, DVector};

use crate::benchmark::{Benchmark, TaskError};

/// Exact ascent in one metric.
#[derive(Debug, Clone, PartialEq)]
pub struct ExactAscent {
    /// Condition number λ_max/λ_min of `A` in this metric.
    pub condition: f64,
    /// Eigenvalues λ_i of `A` (vanilla) or of `G⁻¹A` (natural), ascending.
    pub eigenvalues: Vec<f64>,
    /// Share `λ_i c_i² / Σ_j λ_j c_j²` of the initial gap along each
    /// eigenvector (same order): the gap left once the directions with
    /// large λ_i have converged.
    pub gap_share: Vec<f64>,
    /// Per requested threshold: the fewest updates to reach it with the best
    /// constant step `h`, and that step as a fraction of the stability limit
    /// `2/λ_max` (searched in steps of 1/200); `None` if not reached within
    /// 2⁴⁰ updates.
    pub to_gap: Vec<Option<(u64, f64)>>,
}

/// Vanilla against natural exact ascent on a benchmark.
#[derive(Debug, Clone, PartialEq)]
pub struct Conditioning {
    /// The thresholds of [`ExactAscent::to_gap`].
    pub thresholds: Vec<f64>,
    /// Euclidean metric: `θ ← θ + h(b − Aθ)` ('vanilla', Eq. 11).
    pub vanilla: ExactAscent,
    /// Fisher metric: `θ ← θ + hG⁻¹(b − Aθ)` (natural, Eq. 35).
    pub natural: ExactAscent,
}

/// Fractions of the stability limit `2/λ_max` that the step search tries.
const STEP_FRACTIONS: usize = 200;
/// Most updates considered.
const MAX_UPDATES: u64 = 1 << 40;

/// The noise-free analysis of `bench` for the gap `thresholds`.
pub fn conditioning(bench: &Benchmark, thresholds: &[f64]) -> Result<Conditioning, TaskError> {
    let q = bench.quadratic()?;
    let k = q.k;
    let a = DMatrix::from_column_slice(k, k, &q.a);
    let theta_star = bench.optimum()?.theta_star;
    let e0 = DVector::from_column_slice(bench.theta0()) - DVector::from_column_slice(&theta_star);
    let vanilla = ascent(&a, &e0, thresholds);
    let g = DMatrix::from_column_slice(k, k, &bench.exploration_metric());
    // Whitened by G = LLᵀ: φ = Lᵀθ turns natural ascent into plain ascent on
    // L⁻¹AL⁻ᵀ with error Lᵀe.
    let l = g.cholesky().ok_or(TaskError::SingularMetric)?.l();
    let li = l.clone().try_inverse().ok_or(TaskError::SingularMetric)?;
    let a_nat = &li * &a * li.transpose();
    let a_nat = (&a_nat + a_nat.transpose()) * 0.5;
    let natural = ascent(&a_nat, &(l.transpose() * e0), thresholds);
    Ok(Conditioning {
        thresholds: thresholds.to_vec(),
        vanilla,
        natural,
    })
}

fn ascent(a: &DMatrix<f64>, e0: &DVector<f64>, thresholds: &[f64]) -> ExactAscent {
    let eig = a.clone().symmetric_eigen();
    let mut pairs: Vec<(f64, f64)> = (0..a.nrows())
        .map(|i| {
            let c = eig.eigenvectors.column(i).dot(e0);
            (eig.eigenvalues[i], eig.eigenvalues[i] * c * c)
        })
        .collect();
    pairs.sort_by(|x, y| x.0.total_cmp(&y.0));
    let eigenvalues: Vec<f64> = pairs.iter().map(|p| p.0).collect();
    let lmax = eigenvalues[eigenvalues.len() - 1];
    let lmin = eigenvalues[0];
    let total: f64 = pairs.iter().map(|p| p.1).sum();
    let to_gap = thresholds
        .iter()
        .map(|&thr| {
            let mut best: Option<(u64, f64)> = None;
            for f in 1..STEP_FRACTIONS {
                let frac = f as f64 / STEP_FRACTIONS as f64;
                let h = 2.0 * frac / lmax;
                if let Some(n) = updates_to(&pairs, total, h, thr)
                    && best.is_none_or(|b| n < b.0)
                {
                    best = Some((n, frac));
                }
            }
            best
        })
        .collect();
    ExactAscent {
        condition: lmax / lmin,
        eigenvalues,
        gap_share: pairs.iter().map(|p| p.1 / total).collect(),
        to_gap,
    }
}

/// Gap after `n` updates of step `h`.
fn gap_after(pairs: &[(f64, f64)], total: f64, h: f64, n: u64) -> f64 {
    pairs
        .iter()
        .map(|&(l, w)| w * (1.0 - h * l).abs().powf(2.0 * n as f64))
        .sum::<f64>()
        / total
}

/// Fewest updates of step `h` to reach `thr` (the gap falls monotonically for
/// a stable step, so a bisection finds it).
fn updates_to(pairs: &[(f64, f64)], total: f64, h: f64, thr: f64) -> Option<u64> {
    if gap_after(pairs, total, h, MAX_UPDATES) > thr {
        return None;
    }
    let (mut lo, mut hi) = (0u64, MAX_UPDATES);
    while hi - lo > 1 {
        let mid = lo + (hi - lo) / 2;
        if gap_after(pairs, total, h, mid) <= thr {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    Some(if gap_after(pairs, total, h, lo) <= thr {
        lo
    } else {
        hi
    })
}
