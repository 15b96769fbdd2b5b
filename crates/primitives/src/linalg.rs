//! Small dense solves through faer.

use faer::{Mat, MatRef, Side, linalg::solvers::Solve};

/// Solves the symmetric positive definite system `A x = b` by Cholesky
/// (`a` column-major n×n). Returns `None` when `A` is not positive definite.
pub(crate) fn solve_spd(a: &[f64], b: &[f64]) -> Option<Vec<f64>> {
    let n = b.len();
    let a = MatRef::from_column_major_slice(a, n, n);
    let llt = a.llt(Side::Lower).ok()?;
    let rhs = MatRef::from_column_major_slice(b, n, 1);
    let x: Mat<f64> = llt.solve(rhs);
    let out: Vec<f64> = (0..n).map(|i| x[(i, 0)]).collect();
    out.iter().all(|v| v.is_finite()).then_some(out)
}

/// Accumulates the normal equations `AᵀA x = Aᵀ t` of a least-squares problem
/// row by row.
pub(crate) struct NormalEquations {
    n: usize,
    ata: Vec<f64>,
    atb: Vec<f64>,
}

impl NormalEquations {
    pub(crate) fn new(n: usize) -> Self {
        Self {
            n,
            ata: vec![0.0; n * n],
            atb: vec![0.0; n],
        }
    }

    /// Adds the row `row · x ≈ target` with weight `w`.
    pub(crate) fn add(&mut self, row: &[f64], target: f64, w: f64) {
        for (j, &r) in row.iter().enumerate().take(self.n) {
            let rj = w * r;
            if rj == 0.0 {
                continue;
            }
            self.atb[j] += rj * target;
            let col = &mut self.ata[j * self.n..(j + 1) * self.n];
            for (a, &ri) in col.iter_mut().zip(row) {
                *a += rj * ri;
            }
        }
    }

    /// Trace of `AᵀA`.
    pub(crate) fn trace(&self) -> f64 {
        (0..self.n).map(|i| self.ata[i * self.n + i]).sum()
    }

    /// Solves with ridge term `lambda·I`.
    pub(crate) fn solve(mut self, lambda: f64) -> Option<Vec<f64>> {
        for i in 0..self.n {
            self.ata[i * self.n + i] += lambda;
        }
        solve_spd(&self.ata, &self.atb)
    }
}
