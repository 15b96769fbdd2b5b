//! The result of an estimator: a gradient and its diagnostics.

use faer::MatRef;

use crate::EstimatorError;

/// A K×K Fisher information estimate, column-major.
///
/// This is the **averaged** Fisher matrix ⟨·⟩ of the paper (Eq. 33/38, the
/// matrix of the KL bound Eq. 32), not the sum used inside Tables 5 and 6.
/// The Table 6 estimate ⟨Σ_k (Σ_{l≤k} ψ_l) ψ_kᵀ⟩ is not symmetric in
/// samples; it is stored as is (only its symmetric part enters dᵀFd).
#[derive(Debug, Clone, PartialEq)]
pub struct Fisher {
    dim: usize,
    data: Vec<f64>,
}

impl Fisher {
    /// Wraps a column-major `dim`×`dim` matrix.
    pub fn new(dim: usize, data: Vec<f64>) -> Result<Self, EstimatorError> {
        if data.len() != dim * dim {
            return Err(EstimatorError::LengthMismatch {
                what: "Fisher matrix",
                expected: dim * dim,
                found: data.len(),
            });
        }
        Ok(Self { dim, data })
    }

    /// A diagonal Fisher matrix.
    #[must_use]
    pub fn diagonal(diag: &[f64]) -> Self {
        let dim = diag.len();
        let mut data = vec![0.0; dim * dim];
        for (i, d) in diag.iter().enumerate() {
            data[i + i * dim] = *d;
        }
        Self { dim, data }
    }

    /// Dimension K.
    #[must_use]
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Entry (i, j). Panics if out of range.
    #[must_use]
    pub fn get(&self, i: usize, j: usize) -> f64 {
        assert!(i < self.dim && j < self.dim, "Fisher index out of range");
        self.data[i + j * self.dim]
    }

    /// Column-major entries.
    #[must_use]
    pub fn as_slice(&self) -> &[f64] {
        &self.data
    }

    /// A faer view.
    #[must_use]
    pub fn as_mat_ref(&self) -> MatRef<'_, f64> {
        MatRef::from_column_major_slice(&self.data, self.dim, self.dim)
    }

    /// dᵀ F d.
    pub fn quadratic_form(&self, d: &[f64]) -> Result<f64, EstimatorError> {
        if d.len() != self.dim {
            return Err(EstimatorError::LengthMismatch {
                what: "direction",
                expected: self.dim,
                found: d.len(),
            });
        }
        let n = self.dim;
        let mut q = 0.0;
        for j in 0..n {
            let col = &self.data[j * n..(j + 1) * n];
            q += d[j] * crate::linalg::dot(col, d);
        }
        Ok(q)
    }

    /// Block-diagonal assembly of square blocks (column-major each).
    pub(crate) fn block_diagonal(blocks: &[(usize, Vec<f64>)]) -> Self {
        let dim: usize = blocks.iter().map(|b| b.0).sum();
        let mut data = vec![0.0; dim * dim];
        let mut off = 0;
        for (n, b) in blocks {
            for j in 0..*n {
                for i in 0..*n {
                    data[(off + i) + (off + j) * dim] = b[i + j * n];
                }
            }
            off += n;
        }
        Self { dim, data }
    }
}

/// A gradient estimate with diagnostics.
///
/// `baselines` depends on the estimator:
/// - `fd`: `[J_ref]` (Eq. 13);
/// - `reinforce`: b^h, K entries (Table 3 line 4);
/// - `gpomdp`: b_k^h, S×K row-major, `[k*K + h]` (Table 4 line 4);
/// - `enac`: `[J0]`, or one J0 per block for a block-diagonal Fisher;
/// - `enac-tv`: b_k, S entries (Table 6 line 7), block after block.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Estimate {
    /// The gradient: vanilla ∇J (fd, reinforce, gpomdp) or natural F⁻¹∇J
    /// (enac, enac-tv).
    pub gradient: Vec<f64>,
    /// True if `gradient` is a natural gradient.
    pub natural: bool,
    /// The averaged Fisher estimate of the batch (`None` for `fd`, or when
    /// switched off on a vanilla estimator).
    pub fisher: Option<Fisher>,
    /// 1-norm condition number κ₁ = ‖F‖₁‖F⁻¹‖₁ of the Fisher estimate before
    /// regularisation (of the regression matrix for `fd`), from its Cholesky
    /// (LU for Table 6) factor; ∞ if singular. Block-diagonal:
    /// max‖F_b‖₁ · max‖F_b⁻¹‖₁, the κ₁ of the block-diagonal matrix.
    pub condition_number: Option<f64>,
    /// The fitted value of the start state J0 (Eq. 44) where the estimator
    /// fits one: `enac` (the baseline b of Table 5), `enac-tv` (Σ_k b_k),
    /// `fd` (J_ref of Eq. 13). Block-diagonal: the mean over blocks.
    pub j0: Option<f64>,
    /// Baselines (see the type's documentation for the layout).
    pub baselines: Vec<f64>,
    /// Number of rollouts (or perturbations) used.
    pub num_rollouts: usize,
    /// Mean return ⟨Σ_k a_k r_k⟩ of the batch (for `fd`: mean of Ĵ_i).
    pub mean_return: f64,
}

impl Estimate {
    /// A bare estimate: `gradient`, no diagnostics. Use with
    /// [`with_fisher`](Self::with_fisher) to feed a closed-form gradient to a
    /// [`StepRule`](crate::StepRule).
    #[must_use]
    pub fn new(gradient: Vec<f64>, natural: bool) -> Self {
        Self {
            gradient,
            natural,
            fisher: None,
            condition_number: None,
            j0: None,
            baselines: Vec::new(),
            num_rollouts: 0,
            mean_return: 0.0,
        }
    }

    /// Attaches a Fisher matrix.
    #[must_use]
    pub fn with_fisher(mut self, fisher: Fisher) -> Self {
        self.fisher = Some(fisher);
        self
    }
}
