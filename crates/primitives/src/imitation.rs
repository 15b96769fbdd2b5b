//! One-shot imitation of a demonstrated movement (Section 5.2, footnote 12;
//! Ijspeert et al. 2002, 2003).
//!
//! A [`Demonstration`] holds positions, velocities and accelerations sampled at a
//! fixed rate. It is first resampled (linear interpolation) onto the primitive's
//! time grid `t_k = k·dt`; samples beyond the demonstration's end hold its last
//! position at rest.
//!
//! * [`fit_policy`] fits θ of any [`LinearPolicy`] so that its mean acceleration
//!   at the demonstrated states matches the demonstrated acceleration:
//!   `B_k θ ≈ q̈_demo,k − a_k(q_demo,k, q̇_demo,k)`. For a DMP this is the classic
//!   one-shot target of Ijspeert et al.: `f_target = q̈/τ² − α_z(β_z(s − y) − z)`
//!   regressed on the normalised basis features. Solved either as one global
//!   ridge regression (default, [`FitMethod::Ridge`]: exact for movements the
//!   primitive can represent) or by locally weighted regression per basis
//!   function ([`FitMethod::Lwr`], the original per-kernel fit; approximate
//!   because the kernels overlap).
//! * [`fit_spline_nodes`] fits the spline's node positions and velocities by
//!   least squares on the demonstrated positions and velocities.

use crate::dmp::Dmp;
use crate::error::{PrimitiveError, all_finite, positive};
use crate::linalg::NormalEquations;
use crate::policy::LinearPolicy;
use crate::spline::SplinePolicy;

/// A demonstrated 1-DOF movement sampled every `dt` seconds.
#[derive(Debug, Clone, PartialEq)]
pub struct Demonstration {
    dt: f64,
    q: Vec<f64>,
    qd: Vec<f64>,
    qdd: Vec<f64>,
}

impl Demonstration {
    /// Validates and wraps samples of position, velocity and acceleration.
    pub fn new(dt: f64, q: Vec<f64>, qd: Vec<f64>, qdd: Vec<f64>) -> Result<Self, PrimitiveError> {
        positive("demonstration dt", dt)?;
        if q.len() < 2 {
            return Err(PrimitiveError::InvalidCount {
                name: "demonstration samples",
                value: q.len(),
                reason: "at least 2 are needed",
            });
        }
        crate::error::length("demonstration velocities", q.len(), qd.len())?;
        crate::error::length("demonstration accelerations", q.len(), qdd.len())?;
        all_finite("demonstration positions", &q)?;
        all_finite("demonstration velocities", &qd)?;
        all_finite("demonstration accelerations", &qdd)?;
        Ok(Self { dt, q, qd, qdd })
    }

    /// Sample interval.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Duration in seconds.
    pub fn duration(&self) -> f64 {
        (self.q.len() - 1) as f64 * self.dt
    }

    /// Positions.
    pub fn q(&self) -> &[f64] {
        &self.q
    }

    /// Interpolated `(q, q̇, q̈)` at time `t` (held at rest after the end).
    pub fn at(&self, t: f64) -> (f64, f64, f64) {
        let n = self.q.len();
        let last = n - 1;
        if t >= self.duration() {
            return (self.q[last], 0.0, 0.0);
        }
        let x = (t / self.dt).max(0.0);
        let i = (x.floor() as usize).min(last - 1);
        let w = x - i as f64;
        let lerp = |v: &[f64]| v[i] + w * (v[i + 1] - v[i]);
        (lerp(&self.q), lerp(&self.qd), lerp(&self.qdd))
    }
}

/// Regression used by [`fit_policy`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FitMethod {
    /// Global least squares with ridge term `λ = lambda · trace(BᵀB)/K`.
    Ridge {
        /// Relative ridge weight (e.g. 1e-10).
        lambda: f64,
    },
    /// Locally weighted regression per DMP basis function (Ijspeert et al.).
    Lwr,
}

impl Default for FitMethod {
    fn default() -> Self {
        FitMethod::Ridge { lambda: 1e-10 }
    }
}

/// Fits θ of `policy` to a demonstration by regression of the demonstrated
/// accelerations at the demonstrated states (see the module documentation).
///
/// `state_of(q, q̇)` maps a demonstrated state to the policy's state. Only the
/// first `policy.num_steps()` grid points are used. `lambda` is the relative
/// ridge weight (`λ = lambda · trace(BᵀB)/K`; 1e-10 is the default).
pub fn fit_policy<P, S>(
    policy: &P,
    demo: &Demonstration,
    state_of: S,
    lambda: f64,
) -> Result<Vec<f64>, PrimitiveError>
where
    P: LinearPolicy + ?Sized,
    S: Fn(f64, f64) -> P::State,
{
    let k = policy.num_params();
    let mut ne = NormalEquations::new(k);
    for step in 0..policy.num_steps() {
        let t = step as f64 * policy.dt();
        let (q, qd, qdd) = demo.at(t);
        let st = state_of(q, qd);
        let target = qdd - policy.offset(step, &st);
        ne.add(policy.jacobian(step), target, 1.0);
    }
    let lambda = crate::error::finite("lambda", lambda)?.max(0.0) * ne.trace() / k as f64;
    ne.solve(lambda).ok_or_else(|| PrimitiveError::Singular {
        what: "imitation",
        reason: "the demonstration does not excite every parameter".into(),
    })
}

/// Fits a DMP's weights to a demonstration (one-shot imitation).
pub fn fit_dmp(
    dmp: &Dmp,
    demo: &Demonstration,
    method: FitMethod,
) -> Result<Vec<f64>, PrimitiveError> {
    let tau = dmp.tau();
    let state_of = |q: f64, qd: f64| crate::dmp::DmpState { y: q, z: qd / tau };
    match method {
        FitMethod::Ridge { lambda } => fit_policy(dmp, demo, state_of, lambda),
        FitMethod::Lwr => {
            // Per kernel i: minimise Σ_k ψ_i(x_k) (f_k − θ_i ξ_k)² with
            // ξ_k = τ² A v_k the feature scale and f_k the target acceleration.
            let n = dmp.num_params();
            let can = dmp.canonical();
            let mut num = vec![0.0; n];
            let mut den = vec![0.0; n];
            for step in 0..dmp.num_steps() {
                let (q, qd, qdd) = demo.at(step as f64 * dmp.dt());
                let target = qdd - dmp.offset(step, &state_of(q, qd));
                let b = dmp.jacobian(step);
                let act = can.activations(step);
                let sum: f64 = act.iter().sum();
                for i in 0..n {
                    // b_i = ξ ψ_i / Σψ, so ξ = b_i Σψ / ψ_i (ψ_i > 0 always).
                    let xi = if act[i] > 0.0 {
                        b[i] * sum / act[i]
                    } else {
                        0.0
                    };
                    num[i] += act[i] * xi * target;
                    den[i] += act[i] * xi * xi;
                }
            }
            Ok(num
                .iter()
                .zip(&den)
                .map(|(a, b)| if *b > 0.0 { a / b } else { 0.0 })
                .collect())
        }
    }
}

/// Least-squares fit of a spline's inner nodes to demonstrated positions and
/// velocities (velocity residuals weighted by `velocity_weight`, e.g. `dt²`-ish
/// scaling; 1e-2 is a good default for unit movements).
pub fn fit_spline_nodes(
    spline: &SplinePolicy,
    demo: &Demonstration,
    velocity_weight: f64,
) -> Result<Vec<f64>, PrimitiveError> {
    crate::error::finite("velocity_weight", velocity_weight)?;
    let k = spline.num_params();
    let mut ne = NormalEquations::new(k);
    let mut pos = vec![0.0; k];
    let mut vel = vec![0.0; k];
    for step in 0..spline.num_steps() {
        let t = step as f64 * spline.dt();
        if t >= spline.config().duration {
            break;
        }
        let (q, qd, _) = demo.at(t);
        let (fixed, rows) = spline.desired_basis(t);
        for j in 0..k {
            pos[j] = rows[j][0];
            vel[j] = rows[j][1];
        }
        ne.add(&pos, q - fixed[0], 1.0);
        ne.add(&vel, qd - fixed[1], velocity_weight.max(0.0));
    }
    let lambda = 1e-12 * ne.trace() / k as f64;
    ne.solve(lambda).ok_or_else(|| PrimitiveError::Singular {
        what: "spline imitation",
        reason: "the demonstration does not cover every segment".into(),
    })
}
