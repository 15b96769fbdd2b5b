//! The linear-quadratic regulator of Example 2 / Fig. 1 (docs/definition.md §4): a test bed
//! with an exactly known expected return, gradient and Fisher matrix.
//!
//! # Model
//! Scalar state and action, steps t = 0..H (S = H + 1 actions and rewards):
//!
//! ```text
//! x_0 ~ N(μ0, s0²)
//! u_t = θ1 x_t + e_t,            e_t ~ N(0, θ2)      (θ2 is the exploration VARIANCE)
//! x_{t+1} = A x_t + B u_t + w_t,  w_t ~ N(0, σx²)
//! r_t = −Q x_t² − R u_t²
//! ```
//!
//! # Closed form (exact recursion)
//! Let a = A + Bθ1 and P_t = E\[x_t²\]. Because e_t and w_t are independent
//! of x_t and of each other,
//!
//! ```text
//! P_0 = μ0² + s0²,    P_{t+1} = a² P_t + B² θ2 + σx²
//! E[u_t²] = θ1² P_t + θ2
//! J(θ) = Σ_{t=0}^{H} E[r_t] = −Σ_t [ (Q + Rθ1²) P_t + R θ2 ]
//! ```
//!
//! Differentiating the recursion (P_0 does not depend on θ):
//!
//! ```text
//! ∂P_{t+1}/∂θ1 = 2aB P_t + a² ∂P_t/∂θ1
//! ∂P_{t+1}/∂θ2 = a² ∂P_t/∂θ2 + B²
//! ∂J/∂θ1 = −Σ_t [ 2Rθ1 P_t + (Q + Rθ1²) ∂P_t/∂θ1 ]
//! ∂J/∂θ2 = −Σ_t [ (Q + Rθ1²) ∂P_t/∂θ2 + R ]
//! ```
//!
//! Scores: log π(u|x) = −(u − θ1x)²/(2θ2) − ½ log(2πθ2), so with
//! e = u − θ1 x,
//! ψ = [ e x / θ2,  (e² − θ2) / (2θ2²) ].
//! The path Fisher matrix (Eq. 33, 38) is F = Σ_t E[ψ_t ψ_tᵀ] (cross-time
//! terms vanish because E[ψ_t | past] = 0). With e ~ N(0, θ2) independent
//! of x: E\[ψ_1²\] = P_t/θ2, E\[ψ_2²\] = Var(e²)/(4θ2⁴) = 1/(2θ2²),
//! E\[ψ_1ψ_2\] = 0 (odd moment of e), hence
//!
//! ```text
//! F = diag( Σ_t P_t / θ2 ,  (H + 1) / (2 θ2²) ).
//! ```
//!
//! ∂J/∂θ2 < 0 everywhere: exploration only costs, so the optimum is θ2 → 0
//! with θ1 the best linear gain of the noise-free finite-horizon problem
//! ([`Lqr::optimal_gain`]). As θ2 → 0 the Fisher entry F_22 grows like
//! θ2⁻²: a vanilla step of fixed KL size then moves θ1 by O(θ2) and stalls,
//! while the natural step moves θ1 by a constant amount per e-fold of θ2
//! and reaches the optimum (Fig. 1).

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

use crate::{EstimatorError, Fisher, RolloutBatch, StepRule};

/// The LQR of Example 2.
///
/// Defaults (chosen so that the Fig. 1 behaviour shows within a few hundred
/// steps, and the optimum is a stable closed loop):
/// A = 1 (an integrator, marginally stable in open loop), B = 1, Q = 1,
/// R = 1, σx = 0.1, x_0 = 1 exactly (μ0 = 1, s0 = 0), H = 10. The optimal
/// gain is then θ1* ≈ −0.62 (closed loop a ≈ 0.38, stable), close to the
/// infinite-horizon gain −(√5 − 1)/2.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lqr {
    /// System matrix A.
    pub a: f64,
    /// Input gain B.
    pub b: f64,
    /// State cost Q ≥ 0.
    pub q: f64,
    /// Action cost R ≥ 0.
    pub r: f64,
    /// Transition noise standard deviation σx ≥ 0.
    pub sigma_x: f64,
    /// Mean of the start state μ0.
    pub x0_mean: f64,
    /// Standard deviation of the start state s0 ≥ 0 (0: x_0 given).
    pub x0_std: f64,
    /// Horizon H (steps 0..=H).
    pub horizon: usize,
}

impl Default for Lqr {
    fn default() -> Self {
        Self {
            a: 1.0,
            b: 1.0,
            q: 1.0,
            r: 1.0,
            sigma_x: 0.1,
            x0_mean: 1.0,
            x0_std: 0.0,
            horizon: 10,
        }
    }
}

/// Expected return, gradient and Fisher matrix at one θ.
#[derive(Debug, Clone, PartialEq)]
pub struct LqrAnalytic {
    /// J(θ).
    pub expected_return: f64,
    /// ∇J(θ) = [∂J/∂θ1, ∂J/∂θ2].
    pub gradient: [f64; 2],
    /// Diagonal of the path Fisher matrix F(θ) (its off-diagonal is zero).
    pub fisher_diag: [f64; 2],
}

impl LqrAnalytic {
    /// The natural gradient F⁻¹∇J.
    #[must_use]
    pub fn natural_gradient(&self) -> [f64; 2] {
        [
            self.gradient[0] / self.fisher_diag[0],
            self.gradient[1] / self.fisher_diag[1],
        ]
    }

    /// F as a [`Fisher`].
    #[must_use]
    pub fn fisher(&self) -> Fisher {
        Fisher::diagonal(&self.fisher_diag)
    }
}

impl Lqr {
    /// Number of steps S = H + 1.
    #[must_use]
    pub fn num_steps(&self) -> usize {
        self.horizon + 1
    }

    /// Checks the constants.
    pub fn validate(&self) -> Result<(), EstimatorError> {
        let fields = [
            ("A", self.a, false),
            ("B", self.b, false),
            ("Q", self.q, true),
            ("R", self.r, true),
            ("sigma_x", self.sigma_x, true),
            ("x0_mean", self.x0_mean, false),
            ("x0_std", self.x0_std, true),
        ];
        for (name, v, nonneg) in fields {
            if !v.is_finite() || (nonneg && v < 0.0) {
                return Err(EstimatorError::InvalidParameter {
                    name,
                    value: v,
                    reason: if nonneg {
                        "must be finite and >= 0"
                    } else {
                        "must be finite"
                    },
                });
            }
        }
        Ok(())
    }

    fn check_theta(theta: [f64; 2], allow_zero_variance: bool) -> Result<(), EstimatorError> {
        if !theta[0].is_finite() {
            return Err(EstimatorError::InvalidParameter {
                name: "theta1",
                value: theta[0],
                reason: "must be finite",
            });
        }
        let ok =
            theta[1].is_finite() && (theta[1] > 0.0 || (allow_zero_variance && theta[1] == 0.0));
        if !ok {
            return Err(EstimatorError::InvalidParameter {
                name: "theta2 (exploration variance)",
                value: theta[1],
                reason: "must be finite and > 0",
            });
        }
        Ok(())
    }

    /// J(θ) and ∇J(θ) by the exact recursion; θ2 = 0 is allowed here.
    fn return_and_gradient(&self, theta: [f64; 2]) -> (f64, [f64; 2], f64) {
        let [t1, t2] = theta;
        let a = self.a + self.b * t1;
        let cx = self.q + self.r * t1 * t1;
        let mut p = self.x0_mean * self.x0_mean + self.x0_std * self.x0_std;
        let (mut dp1, mut dp2) = (0.0, 0.0);
        let (mut j, mut g1, mut g2, mut sum_p) = (0.0, 0.0, 0.0, 0.0);
        for _ in 0..=self.horizon {
            j -= cx * p + self.r * t2;
            g1 -= 2.0 * self.r * t1 * p + cx * dp1;
            g2 -= cx * dp2 + self.r;
            sum_p += p;
            let next_dp1 = 2.0 * a * self.b * p + a * a * dp1;
            let next_dp2 = a * a * dp2 + self.b * self.b;
            p = a * a * p + self.b * self.b * t2 + self.sigma_x * self.sigma_x;
            dp1 = next_dp1;
            dp2 = next_dp2;
        }
        (j, [g1, g2], sum_p)
    }

    /// Expected return, gradient and Fisher matrix at θ = (θ1, θ2), θ2 > 0.
    pub fn analytic(&self, theta: [f64; 2]) -> Result<LqrAnalytic, EstimatorError> {
        self.validate()?;
        Self::check_theta(theta, false)?;
        let (j, g, sum_p) = self.return_and_gradient(theta);
        let s = self.num_steps() as f64;
        Ok(LqrAnalytic {
            expected_return: j,
            gradient: g,
            fisher_diag: [sum_p / theta[1], s / (2.0 * theta[1] * theta[1])],
        })
    }

    /// J(θ); θ2 = 0 (no exploration) is allowed.
    pub fn expected_return(&self, theta: [f64; 2]) -> Result<f64, EstimatorError> {
        self.validate()?;
        Self::check_theta(theta, true)?;
        Ok(self.return_and_gradient(theta).0)
    }

    /// ∇J(θ); θ2 = 0 is allowed.
    pub fn gradient(&self, theta: [f64; 2]) -> Result<[f64; 2], EstimatorError> {
        self.validate()?;
        Self::check_theta(theta, true)?;
        Ok(self.return_and_gradient(theta).1)
    }

    /// The optimal linear gain θ1* (maximiser of J(θ1, 0)): a grid scan over
    /// the closed loops |A + Bθ1| ≤ 2 followed by golden-section refinement.
    pub fn optimal_gain(&self) -> Result<f64, EstimatorError> {
        self.validate()?;
        if self.b == 0.0 {
            return Err(EstimatorError::InvalidParameter {
                name: "B",
                value: 0.0,
                reason: "the gain is not identifiable when B = 0",
            });
        }
        let (lo, hi) = {
            let x = (-2.0 - self.a) / self.b;
            let y = (2.0 - self.a) / self.b;
            (x.min(y), x.max(y))
        };
        let j = |t: f64| self.return_and_gradient([t, 0.0]).0;
        let n = 2000;
        let h = (hi - lo) / n as f64;
        let best = (0..=n)
            .map(|i| lo + h * i as f64)
            .fold((lo, f64::NEG_INFINITY), |(bt, bj), t| {
                let v = j(t);
                if v > bj { (t, v) } else { (bt, bj) }
            })
            .0;
        let (mut a, mut b) = (best - h, best + h);
        let phi = (5f64.sqrt() - 1.0) / 2.0;
        for _ in 0..100 {
            let c = b - phi * (b - a);
            let d = a + phi * (b - a);
            if j(c) > j(d) {
                b = d;
            } else {
                a = c;
            }
        }
        Ok(0.5 * (a + b))
    }

    /// M seeded rollouts at θ (θ2 > 0): rollout m draws from
    /// `ChaCha8Rng::seed_from_u64(seed)` on stream m, so a batch does not
    /// depend on how rollouts are distributed over threads. Scores are
    /// w.r.t. (θ1, θ2).
    pub fn sample_batch(
        &self,
        theta: [f64; 2],
        num_rollouts: usize,
        seed: u64,
    ) -> Result<RolloutBatch, EstimatorError> {
        let mut batch = RolloutBatch::with_capacity(2, self.num_steps(), num_rollouts);
        self.sample_into(theta, num_rollouts, seed, &mut batch)?;
        Ok(batch)
    }

    /// Like [`sample_batch`](Self::sample_batch), refilling `batch` (cleared
    /// first, capacity kept). `batch` must have K = 2 and S = H + 1.
    pub fn sample_into(
        &self,
        theta: [f64; 2],
        num_rollouts: usize,
        seed: u64,
        batch: &mut RolloutBatch,
    ) -> Result<(), EstimatorError> {
        self.validate()?;
        Self::check_theta(theta, false)?;
        if batch.num_params() != 2 || batch.num_steps() != self.num_steps() {
            return Err(EstimatorError::LengthMismatch {
                what: "LQR batch steps (needs K = 2, S = H + 1)",
                expected: self.num_steps(),
                found: batch.num_steps(),
            });
        }
        batch.clear();
        let s = self.num_steps();
        let mut scores = vec![0.0; 2 * s];
        let mut rewards = vec![0.0; s];
        let [t1, t2] = theta;
        let sd = t2.sqrt();
        for m in 0..num_rollouts {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            rng.set_stream(m as u64);
            let n0: f64 = rng.sample(StandardNormal);
            let mut x = self.x0_mean + self.x0_std * n0;
            for t in 0..s {
                let eps: f64 = rng.sample(StandardNormal);
                let e = sd * eps;
                let u = t1 * x + e;
                rewards[t] = -self.q * x * x - self.r * u * u;
                scores[2 * t] = e * x / t2;
                scores[2 * t + 1] = (e * e - t2) / (2.0 * t2 * t2);
                let w: f64 = rng.sample(StandardNormal);
                x = self.a * x + self.b * u + self.sigma_x * w;
            }
            batch.push(&scores, &rewards, None)?;
        }
        Ok(())
    }
}

/// One point of a learning path on the LQR.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LqrPathPoint {
    /// Iteration (0 = start).
    pub iteration: usize,
    /// θ = (θ1, θ2).
    pub theta: [f64; 2],
    /// J(θ).
    pub expected_return: f64,
}

impl Lqr {
    /// Follows the closed-form gradient for `iterations` steps of KL size
    /// `epsilon` (Eq. 35, [`StepRule::NaturalKl`]): the natural direction
    /// F⁻¹∇J if `natural`, else the vanilla ∇J scaled to the same KL bound.
    /// This is the deterministic version of Fig. 1. The path stops early if
    /// a step would make the exploration variance θ2 non-positive.
    pub fn closed_form_path(
        &self,
        theta0: [f64; 2],
        epsilon: f64,
        natural: bool,
        iterations: usize,
    ) -> Result<Vec<LqrPathPoint>, EstimatorError> {
        let rule = StepRule::NaturalKl { epsilon };
        let mut theta = theta0;
        let mut an = self.analytic(theta)?;
        let mut path = vec![LqrPathPoint {
            iteration: 0,
            theta,
            expected_return: an.expected_return,
        }];
        for iteration in 1..=iterations {
            let dir = if natural {
                an.natural_gradient()
            } else {
                an.gradient
            };
            let step = rule.step_direction(&dir, Some(&an.fisher()))?;
            let next = [theta[0] + step[0], theta[1] + step[1]];
            if next[1].is_nan() || next[1] <= 0.0 {
                break;
            }
            theta = next;
            an = self.analytic(theta)?;
            path.push(LqrPathPoint {
                iteration,
                theta,
                expected_return: an.expected_return,
            });
        }
        Ok(path)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closed_form_gradient_matches_central_differences() {
        let lqr = Lqr {
            x0_std: 0.3,
            ..Lqr::default()
        };
        for theta in [[-0.3, 0.5], [0.2, 0.05], [-1.2, 2.0]] {
            let an = lqr.analytic(theta).unwrap();
            for i in 0..2 {
                let h = 1e-5;
                let mut p = theta;
                let mut q = theta;
                p[i] += h;
                q[i] -= h;
                let fd =
                    (lqr.expected_return(p).unwrap() - lqr.expected_return(q).unwrap()) / (2.0 * h);
                let tol = 1e-6 * (1.0 + an.gradient[i].abs());
                assert!(
                    (fd - an.gradient[i]).abs() < tol,
                    "θ={theta:?} i={i}: {fd} vs {}",
                    an.gradient[i]
                );
            }
        }
    }

    #[test]
    fn sampled_returns_and_fisher_match_closed_form() {
        let lqr = Lqr::default();
        let theta = [-0.4, 0.3];
        let an = lqr.analytic(theta).unwrap();
        let batch = lqr.sample_batch(theta, 20_000, 7).unwrap();
        let m = batch.len() as f64;
        let rets = batch.returns();
        let mean = rets.iter().sum::<f64>() / m;
        let var = rets.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / (m - 1.0);
        let sem = (var / m).sqrt();
        assert!(
            (mean - an.expected_return).abs() < 4.5 * sem,
            "{mean} vs {}",
            an.expected_return
        );
        // Fisher diagonal: mean of T_h² with its standard error.
        for h in 0..2 {
            let t2: Vec<f64> = (0..batch.len())
                .map(|i| batch.score_sum(i)[h].powi(2))
                .collect();
            let mu = t2.iter().sum::<f64>() / m;
            let v = t2.iter().map(|x| (x - mu).powi(2)).sum::<f64>() / (m - 1.0);
            assert!(
                (mu - an.fisher_diag[h]).abs() < 4.5 * (v / m).sqrt(),
                "F_{h}{h}: {mu} vs {}",
                an.fisher_diag[h]
            );
        }
    }

    #[test]
    fn optimal_gain_is_a_stationary_point() {
        let lqr = Lqr::default();
        let t = lqr.optimal_gain().unwrap();
        let g = lqr.gradient([t, 0.0]).unwrap();
        assert!(g[0].abs() < 1e-6, "gradient at θ1* = {}", g[0]);
        assert!((lqr.a + lqr.b * t).abs() < 1.0);
        assert!(lqr.analytic([t, 0.0]).is_err());
        assert!(lqr.sample_batch([0.0, -1.0], 1, 0).is_err());
    }

    #[test]
    fn sampling_is_reproducible() {
        let lqr = Lqr::default();
        let a = lqr.sample_batch([-0.2, 0.4], 5, 11).unwrap();
        let b = lqr.sample_batch([-0.2, 0.4], 5, 11).unwrap();
        assert_eq!(a, b);
        let c = lqr.sample_batch([-0.2, 0.4], 5, 12).unwrap();
        assert_ne!(a, c);
    }
}
