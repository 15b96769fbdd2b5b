//! Dense linear algebra through faer, always sequential (`Par::Seq`) so that
//! results are bit-identical whatever the thread count.
//!
//! Matrices are column-major `Vec<f64>`s viewed with
//! [`MatRef::from_column_major_slice`].

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::llt;
use faer::linalg::lu::partial_pivoting as plu;
use faer::linalg::{evd, svd};
use faer::perm::PermRef;
use faer::{Accum, MatMut, MatRef, Par};

use crate::EstimatorError;

/// How a Fisher (or regression) matrix is inverted.
///
/// The paper inverts the Fisher matrix directly (Tables 5 and 6). With few
/// rollouts, nearly collinear scores or a parameter that no rollout excites,
/// that matrix is singular or ill-conditioned; the caller chooses the remedy.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Regularization {
    /// The literal tables. A singular matrix is `EstimatorError::SingularMatrix`,
    /// one whose condition number exceeds the estimator's limit is
    /// `EstimatorError::IllConditioned`; the regression estimators (`fd`,
    /// `enac`, `enac-tv`) need at least K + 1 rollouts.
    #[default]
    None,
    /// Tikhonov (ridge) regularisation: `lambda` is added to the diagonal of
    /// the **averaged** Fisher matrix ⟨·⟩, i.e. M·λ to the summed F of
    /// Tables 5–6, everywhere F appears. For Table 5 this is exactly ridge
    /// regression of Eq. (45) with penalty M·λ‖w‖² on w (not on J0). Works
    /// for any M ≥ 1 when λ > 0.
    Tikhonov {
        /// λ ≥ 0, in the units of the averaged Fisher matrix.
        lambda: f64,
    },
    /// Minimum-norm least squares: the regression is reduced to its Schur
    /// complement in the offset(s) (the baseline is never penalised) and
    /// solved with the Moore–Penrose pseudo-inverse, dropping singular values
    /// below `rcond`·σ_max.
    PseudoInverse {
        /// Relative cut-off in (0, 1).
        rcond: f64,
    },
}

impl Regularization {
    /// Checks the parameter's domain.
    pub fn validate(&self) -> Result<(), EstimatorError> {
        match *self {
            Regularization::None => Ok(()),
            Regularization::Tikhonov { lambda } => {
                if lambda.is_finite() && lambda >= 0.0 {
                    Ok(())
                } else {
                    Err(EstimatorError::InvalidParameter {
                        name: "Tikhonov lambda",
                        value: lambda,
                        reason: "must be finite and >= 0",
                    })
                }
            }
            Regularization::PseudoInverse { rcond } => {
                if rcond.is_finite() && rcond > 0.0 && rcond < 1.0 {
                    Ok(())
                } else {
                    Err(EstimatorError::InvalidParameter {
                        name: "pseudo-inverse rcond",
                        value: rcond,
                        reason: "must lie in (0, 1)",
                    })
                }
            }
        }
    }

    /// True for [`Regularization::None`].
    #[must_use]
    pub fn is_none(&self) -> bool {
        matches!(self, Regularization::None)
    }
}

fn view(a: &[f64], n: usize) -> MatRef<'_, f64> {
    MatRef::from_column_major_slice(a, n, n)
}

fn col_mut(b: &mut [f64]) -> MatMut<'_, f64> {
    let n = b.len();
    MatMut::from_column_major_slice_mut(b, n, 1)
}

pub(crate) fn check_finite_matrix(a: &[f64], matrix: &'static str) -> Result<(), EstimatorError> {
    if a.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(EstimatorError::NonFiniteMatrix { matrix })
    }
}

/// Cholesky factor L (lower triangle, column-major) of a symmetric positive
/// definite matrix.
pub(crate) struct Cholesky {
    n: usize,
    l: Vec<f64>,
}

impl Cholesky {
    /// Factors `a` (n×n, only the lower triangle is read). `None` if `a` is
    /// not numerically positive definite.
    pub(crate) fn new(a: &[f64], n: usize) -> Option<Self> {
        let mut l = a.to_vec();
        let mut buf = MemBuffer::new(llt::factor::cholesky_in_place_scratch::<f64>(
            n,
            Par::Seq,
            Default::default(),
        ));
        let res = llt::factor::cholesky_in_place(
            MatMut::from_column_major_slice_mut(&mut l, n, n),
            Default::default(),
            Par::Seq,
            MemStack::new(&mut buf),
            Default::default(),
        );
        if res.is_err() {
            return None;
        }
        let ok = (0..n).all(|i| {
            let d = l[i + i * n];
            d.is_finite() && d > 0.0
        });
        ok.then_some(Self { n, l })
    }

    /// The factor L, column-major; only its lower triangle is meaningful.
    pub(crate) fn factor(&self) -> &[f64] {
        &self.l
    }

    /// Solves A x = b in place.
    pub(crate) fn solve_in_place(&self, b: &mut [f64]) {
        debug_assert_eq!(b.len(), self.n);
        let mut buf = MemBuffer::new(StackReq::EMPTY);
        llt::solve::solve_in_place(
            view(&self.l, self.n),
            col_mut(b),
            Par::Seq,
            MemStack::new(&mut buf),
        );
    }

    /// ‖A⁻¹‖₁, from n solves against the identity.
    pub(crate) fn inverse_norm1(&self) -> f64 {
        let n = self.n;
        let mut inv = identity(n);
        let mut buf = MemBuffer::new(StackReq::EMPTY);
        llt::solve::solve_in_place(
            view(&self.l, n),
            MatMut::from_column_major_slice_mut(&mut inv, n, n),
            Par::Seq,
            MemStack::new(&mut buf),
        );
        norm1(&inv, n)
    }
}

/// LU factorisation with partial (row) pivoting of a general square matrix.
pub(crate) struct Lu {
    n: usize,
    lu: Vec<f64>,
    fwd: Vec<usize>,
    bwd: Vec<usize>,
}

impl Lu {
    /// Factors `a` (n×n). `None` if a pivot is zero or not finite.
    pub(crate) fn new(a: &[f64], n: usize) -> Option<Self> {
        let mut lu = a.to_vec();
        let mut fwd = vec![0usize; n];
        let mut bwd = vec![0usize; n];
        let mut buf = MemBuffer::new(plu::factor::lu_in_place_scratch::<usize, f64>(
            n,
            n,
            Par::Seq,
            Default::default(),
        ));
        let _ = plu::factor::lu_in_place(
            MatMut::from_column_major_slice_mut(&mut lu, n, n),
            &mut fwd,
            &mut bwd,
            Par::Seq,
            MemStack::new(&mut buf),
            Default::default(),
        );
        let ok = (0..n).all(|i| {
            let d = lu[i + i * n];
            d.is_finite() && d != 0.0
        });
        ok.then_some(Self { n, lu, fwd, bwd })
    }

    /// Solves A x = b in place.
    pub(crate) fn solve_in_place(&self, b: &mut [f64]) {
        debug_assert_eq!(b.len(), self.n);
        let perm = PermRef::new_checked(&self.fwd, &self.bwd, self.n);
        let mut buf = MemBuffer::new(plu::solve::solve_in_place_scratch::<usize, f64>(
            self.n,
            1,
            Par::Seq,
        ));
        let lu = view(&self.lu, self.n);
        plu::solve::solve_in_place(lu, lu, perm, col_mut(b), Par::Seq, MemStack::new(&mut buf));
    }

    /// ‖A⁻¹‖₁, from n solves against the identity.
    pub(crate) fn inverse_norm1(&self) -> f64 {
        let n = self.n;
        let mut inv = identity(n);
        let perm = PermRef::new_checked(&self.fwd, &self.bwd, n);
        let mut buf = MemBuffer::new(plu::solve::solve_in_place_scratch::<usize, f64>(
            n,
            n,
            Par::Seq,
        ));
        let lu = view(&self.lu, n);
        plu::solve::solve_in_place(
            lu,
            lu,
            perm,
            MatMut::from_column_major_slice_mut(&mut inv, n, n),
            Par::Seq,
            MemStack::new(&mut buf),
        );
        norm1(&inv, n)
    }
}

fn identity(n: usize) -> Vec<f64> {
    let mut a = vec![0.0; n * n];
    for i in 0..n {
        a[i + i * n] = 1.0;
    }
    a
}

/// Euclidean norm ‖v‖₂.
pub(crate) fn norm2(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// ‖A‖₁ = max column absolute sum.
pub(crate) fn norm1(a: &[f64], n: usize) -> f64 {
    a.chunks_exact(n.max(1))
        .map(|c| c.iter().map(|v| v.abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

/// The 1-norm condition number κ₁ = ‖A‖₁‖A⁻¹‖₁ in parts, so that blocks of
/// a block-diagonal matrix combine: κ₁ = max‖A_b‖₁ · max‖A_b⁻¹‖₁.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Cond1 {
    pub(crate) norm: f64,
    pub(crate) inv_norm: f64,
}

impl Cond1 {
    /// κ₁ (∞ if singular).
    pub(crate) fn value(self) -> f64 {
        if self.inv_norm.is_finite() {
            self.norm * self.inv_norm
        } else {
            f64::INFINITY
        }
    }

    /// The parts of the block-diagonal matrix with blocks `self` and `other`.
    pub(crate) fn combine(self, other: Cond1) -> Cond1 {
        Cond1 {
            norm: self.norm.max(other.norm),
            inv_norm: self.inv_norm.max(other.inv_norm),
        }
    }
}

/// Eigenvalues (ascending) and, if asked, eigenvectors (column-major) of a
/// symmetric matrix.
pub(crate) fn sym_eigen(
    a: &[f64],
    n: usize,
    vectors: bool,
) -> Result<(Vec<f64>, Option<Vec<f64>>), EstimatorError> {
    let compute = if vectors {
        evd::ComputeEigenvectors::Yes
    } else {
        evd::ComputeEigenvectors::No
    };
    let mut s = faer::diag::Diag::<f64>::zeros(n);
    let mut u = vectors.then(|| vec![0.0; n * n]);
    let mut buf = MemBuffer::new(evd::self_adjoint_evd_scratch::<f64>(
        n,
        compute,
        Par::Seq,
        Default::default(),
    ));
    evd::self_adjoint_evd(
        view(a, n),
        s.as_mut(),
        u.as_deref_mut()
            .map(|u| MatMut::from_column_major_slice_mut(u, n, n)),
        Par::Seq,
        MemStack::new(&mut buf),
        Default::default(),
    )
    .map_err(|_| EstimatorError::NoConvergence {
        what: "symmetric eigenvalue",
    })?;
    let vals = s.column_vector().iter().copied().collect();
    Ok((vals, u))
}

/// Singular values (descending) and, if asked, U and V (column-major).
#[allow(clippy::type_complexity)]
pub(crate) fn svd_square(
    a: &[f64],
    n: usize,
    vectors: bool,
) -> Result<(Vec<f64>, Option<(Vec<f64>, Vec<f64>)>), EstimatorError> {
    let compute = if vectors {
        svd::ComputeSvdVectors::Full
    } else {
        svd::ComputeSvdVectors::No
    };
    let mut s = faer::diag::Diag::<f64>::zeros(n);
    let mut u = vectors.then(|| vec![0.0; n * n]);
    let mut v = vectors.then(|| vec![0.0; n * n]);
    let mut buf = MemBuffer::new(svd::svd_scratch::<f64>(
        n,
        n,
        compute,
        compute,
        Par::Seq,
        Default::default(),
    ));
    svd::svd(
        view(a, n),
        s.as_mut(),
        u.as_deref_mut()
            .map(|u| MatMut::from_column_major_slice_mut(u, n, n)),
        v.as_deref_mut()
            .map(|v| MatMut::from_column_major_slice_mut(v, n, n)),
        Par::Seq,
        MemStack::new(&mut buf),
        Default::default(),
    )
    .map_err(|_| EstimatorError::NoConvergence {
        what: "singular value",
    })?;
    let vals = s.column_vector().iter().copied().collect();
    Ok((vals, u.zip(v)))
}

/// κ₁ of a symmetric positive semi-definite matrix, through its Cholesky
/// factor (∞ if it is not numerically positive definite).
pub(crate) fn condition_symmetric(a: &[f64], n: usize) -> Cond1 {
    Cond1 {
        norm: norm1(a, n),
        inv_norm: Cholesky::new(a, n).map_or(f64::INFINITY, |c| c.inverse_norm1()),
    }
}

/// κ₁ of a general square matrix, through its partial-pivoting LU (∞ if a
/// pivot vanishes).
pub(crate) fn condition_general(a: &[f64], n: usize) -> Cond1 {
    Cond1 {
        norm: norm1(a, n),
        inv_norm: Lu::new(a, n).map_or(f64::INFINITY, |c| c.inverse_norm1()),
    }
}

/// x = A⁺ b for symmetric A, dropping eigenvalues with |λ| ≤ rcond·max|λ|.
pub(crate) fn pinv_solve_symmetric(
    a: &[f64],
    n: usize,
    b: &[f64],
    rcond: f64,
) -> Result<Vec<f64>, EstimatorError> {
    let (vals, vecs) = sym_eigen(a, n, true)?;
    let u = vecs.unwrap_or_default();
    let max = vals.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let mut x = vec![0.0; n];
    for (j, &lam) in vals.iter().enumerate() {
        if max == 0.0 || lam.abs() <= rcond * max {
            continue;
        }
        let uj = &u[j * n..(j + 1) * n];
        let coef = dot(uj, b) / lam;
        axpy(&mut x, coef, uj);
    }
    Ok(x)
}

/// x = A⁺ b for general square A, dropping σ ≤ rcond·σ_max.
pub(crate) fn pinv_solve_general(
    a: &[f64],
    n: usize,
    b: &[f64],
    rcond: f64,
) -> Result<Vec<f64>, EstimatorError> {
    let (vals, vecs) = svd_square(a, n, true)?;
    let (u, v) = vecs.unwrap_or_default();
    let max = vals.first().copied().unwrap_or(0.0);
    let mut x = vec![0.0; n];
    for (j, &sig) in vals.iter().enumerate() {
        if max == 0.0 || sig <= rcond * max {
            continue;
        }
        let coef = dot(&u[j * n..(j + 1) * n], b) / sig;
        axpy(&mut x, coef, &v[j * n..(j + 1) * n]);
    }
    Ok(x)
}

/// dst (rows×cols, column-major, leading dimension `rows`) += lhs · rhsᵀ,
/// where lhs is rows×inner and rhs is cols×inner, both column-major views
/// with column stride `stride` starting at `lhs[0]`, `rhs[0]`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn gemm_abt(
    dst: &mut [f64],
    rows: usize,
    cols: usize,
    inner: usize,
    lhs: &[f64],
    rhs: &[f64],
    stride: usize,
    accumulate: bool,
) {
    let a = MatRef::from_column_major_slice_with_stride(lhs, rows, inner, stride);
    let b = MatRef::from_column_major_slice_with_stride(rhs, cols, inner, stride);
    let c = MatMut::from_column_major_slice_mut(dst, rows, cols);
    let beta = if accumulate {
        Accum::Add
    } else {
        Accum::Replace
    };
    faer::linalg::matmul::matmul(c, beta, a, b.transpose(), 1.0, Par::Seq);
}

/// Σ x_i y_i.
pub(crate) fn dot(x: &[f64], y: &[f64]) -> f64 {
    x.iter().zip(y).map(|(a, b)| a * b).sum()
}

/// y += a x.
pub(crate) fn axpy(y: &mut [f64], a: f64, x: &[f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += a * xi;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solvers_agree_on_a_small_system() {
        // A = [[4, 1], [1, 3]] (column-major), b = [1, 2].
        let a = [4.0, 1.0, 1.0, 3.0];
        let exact = [1.0 / 11.0, 7.0 / 11.0];
        let mut x = [1.0, 2.0];
        Cholesky::new(&a, 2).unwrap().solve_in_place(&mut x);
        assert!((x[0] - exact[0]).abs() < 1e-14 && (x[1] - exact[1]).abs() < 1e-14);
        let mut y = [1.0, 2.0];
        Lu::new(&a, 2).unwrap().solve_in_place(&mut y);
        assert!((y[0] - exact[0]).abs() < 1e-14 && (y[1] - exact[1]).abs() < 1e-14);
        let z = pinv_solve_symmetric(&a, 2, &[1.0, 2.0], 1e-12).unwrap();
        assert!((z[0] - exact[0]).abs() < 1e-14 && (z[1] - exact[1]).abs() < 1e-14);
        let w = pinv_solve_general(&a, 2, &[1.0, 2.0], 1e-12).unwrap();
        assert!((w[0] - exact[0]).abs() < 1e-14 && (w[1] - exact[1]).abs() < 1e-14);
        // ‖A‖₁ = 5, A⁻¹ = [[3, −1], [−1, 4]]/11, ‖A⁻¹‖₁ = 5/11.
        let c = condition_symmetric(&a, 2).value();
        assert!((c - 25.0 / 11.0).abs() < 1e-12);
        assert!((condition_general(&a, 2).value() - c).abs() < 1e-12);
    }

    #[test]
    fn nonsymmetric_lu_and_singular_detection() {
        // A = [[1, 2], [3, 4]] row-major -> column-major [1, 3, 2, 4].
        let a = [1.0, 3.0, 2.0, 4.0];
        let mut x = [5.0, 6.0];
        Lu::new(&a, 2).unwrap().solve_in_place(&mut x);
        assert!((x[0] + 4.0).abs() < 1e-13 && (x[1] - 4.5).abs() < 1e-13);
        let singular = [1.0, 2.0, 2.0, 4.0];
        assert!(Cholesky::new(&singular, 2).is_none());
        assert!(Lu::new(&singular, 2).is_none());
        assert!(condition_symmetric(&singular, 2).value() > 1e15);
        assert!(condition_general(&singular, 2).value() > 1e15);
        // Minimum-norm solution of the rank-one system.
        let p = pinv_solve_symmetric(&singular, 2, &[1.0, 2.0], 1e-10).unwrap();
        assert!((p[0] - 0.2).abs() < 1e-12 && (p[1] - 0.4).abs() < 1e-12);
    }

    #[test]
    fn gemm_matches_loops() {
        // lhs 2×3, rhs 2×3 (column-major, stride 2): dst = lhs rhsᵀ.
        let lhs = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
        let rhs = [1.0, 0.0, 0.0, 1.0, 1.0, 1.0];
        let mut dst = [0.0; 4];
        gemm_abt(&mut dst, 2, 2, 3, &lhs, &rhs, 2, false);
        // dst[i,j] = Σ_k lhs[i,k] rhs[j,k]
        let expect =
            |i: usize, j: usize| (0..3).map(|k| lhs[i + 2 * k] * rhs[j + 2 * k]).sum::<f64>();
        for i in 0..2 {
            for j in 0..2 {
                assert_eq!(dst[i + 2 * j], expect(i, j));
            }
        }
    }
}
