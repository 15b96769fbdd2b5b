//! The 1-DOF benchmark tasks of Section 5.1 (docs/definition.md §2): reach (Eq. 51) and via
//! point (Eq. 52), for either representation, with the exact optimum θ*
//! (docs/definition.md §2.4) and the paper's analytic optimal movements.

use std::fmt;
use std::str::FromStr;

use faer::{Mat, MatRef, Side, linalg::solvers::Solve};
use motorskill_primitives::dmp::{Dmp, DmpConfig, DmpState};
use motorskill_primitives::exploration::Exploration;
use motorskill_primitives::rollout::{Rollout, rollout};
use motorskill_primitives::spline::{SplineConfig, SplinePolicy, SplineState};
use motorskill_primitives::{LinearPolicy, PrimitiveError};
use rand::Rng;
use thiserror::Error;

/// Errors of the benchmark tasks.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum TaskError {
    /// An error of the motor primitive (bad θ, bad σ, …).
    #[error(transparent)]
    Primitive(#[from] PrimitiveError),
    /// A name that is not a known task or policy.
    #[error("unknown {what} '{name}' (expected one of: {expected})")]
    UnknownName {
        /// "task" or "policy".
        what: &'static str,
        /// The name given.
        name: String,
        /// The valid names.
        expected: &'static str,
    },
    /// The physics simulation failed (T-ball).
    #[error("simulation: {message}")]
    Simulation {
        /// The simulator's error message.
        message: String,
    },
    /// The quadratic of the return is not strictly concave.
    #[error("the return is not strictly concave in θ; no unique optimum")]
    NoOptimum,
    /// The exploration metric G = Σ_k B_kᵀB_k is singular: some direction of
    /// θ does not change the mean action, so there is no natural gradient.
    #[error("the exploration metric G = Σ_k B_kᵀB_k is singular; no natural gradient")]
    SingularMetric,
}

/// The movement representation (Section 1.2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PolicyKind {
    /// Dynamic movement primitive (docs/definition.md §2.1).
    Dmp,
    /// Cubic splines with PD tracking (docs/definition.md §2.2).
    Spline,
}

/// The task (Section 5.1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TaskKind {
    /// Reach the goal with minimum squared acceleration (Eq. 51).
    Reach,
    /// Pass through a via point, then reach the goal (Eq. 52).
    Via,
}

impl PolicyKind {
    /// Both representations.
    pub const ALL: [PolicyKind; 2] = [PolicyKind::Spline, PolicyKind::Dmp];
    /// Command-line name.
    pub fn name(self) -> &'static str {
        match self {
            PolicyKind::Dmp => "dmp",
            PolicyKind::Spline => "spline",
        }
    }
}

impl TaskKind {
    /// Both tasks.
    pub const ALL: [TaskKind; 2] = [TaskKind::Reach, TaskKind::Via];
    /// Command-line name.
    pub fn name(self) -> &'static str {
        match self {
            TaskKind::Reach => "reach",
            TaskKind::Via => "via",
        }
    }
}

impl fmt::Display for PolicyKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl fmt::Display for TaskKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for PolicyKind {
    type Err = TaskError;
    fn from_str(s: &str) -> Result<Self, TaskError> {
        match s {
            "dmp" => Ok(PolicyKind::Dmp),
            "spline" => Ok(PolicyKind::Spline),
            _ => Err(TaskError::UnknownName {
                what: "policy",
                name: s.into(),
                expected: "dmp, spline",
            }),
        }
    }
}

impl FromStr for TaskKind {
    type Err = TaskError;
    fn from_str(s: &str) -> Result<Self, TaskError> {
        match s {
            "reach" => Ok(TaskKind::Reach),
            "via" => Ok(TaskKind::Via),
            _ => Err(TaskError::UnknownName {
                what: "task",
                name: s.into(),
                expected: "reach, via",
            }),
        }
    }
}

/// Reward constants of a task (docs/definition.md §2.3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RewardSpec {
    /// Weight c1 of the squared acceleration for k ≤ H/2.
    pub c1: f64,
    /// Weight c2 of the squared goal error and velocity for k > H/2.
    pub c2: f64,
    /// Weight c3 of the squared via-point error at k = F (0 for reach).
    pub c3: f64,
    /// Via point p_F.
    pub via_point: f64,
    /// Via step F.
    pub via_step: usize,
    /// Goal g.
    pub goal: f64,
    /// Horizon H (steps 0..=H).
    pub horizon: usize,
}

impl RewardSpec {
    /// The constants of docs/definition.md §2.3 for a task.
    pub fn of(task: TaskKind) -> Self {
        let horizon = 200;
        match task {
            TaskKind::Reach => Self {
                c1: 1.0 / 100.0,
                c2: 1000.0,
                c3: 0.0,
                via_point: 0.0,
                via_step: 0,
                goal: 1.0,
                horizon,
            },
            TaskKind::Via => Self {
                c1: 1.0,
                c2: 20.0,
                c3: 20000.0,
                via_point: 0.5,
                via_step: 7 * horizon / 20,
                goal: 1.0,
                horizon,
            },
        }
    }

    /// Reward r_k at step k with the state (q_k, q̇_k) before applying u_k (docs/definition.md §2.3).
    #[inline]
    pub fn reward(&self, k: usize, q: f64, qd: f64, u: f64) -> f64 {
        let mut r = if k <= self.horizon / 2 {
            -self.c1 * u * u
        } else {
            let e = q - self.goal;
            -self.c2 * (e * e + qd * qd)
        };
        if self.c3 != 0.0 && k == self.via_step {
            let e = q - self.via_point;
            r -= self.c3 * e * e;
        }
        r
    }
}

/// Either representation, dispatched at run time.
#[derive(Debug, Clone)]
pub enum Representation {
    /// A DMP.
    Dmp(Dmp),
    /// A spline policy.
    Spline(SplinePolicy),
}

/// State of either representation.
#[derive(Debug, Clone, Copy)]
pub enum ReprState {
    /// DMP state.
    Dmp(DmpState),
    /// Spline state.
    Spline(SplineState),
}

impl LinearPolicy for Representation {
    type State = ReprState;

    fn num_params(&self) -> usize {
        match self {
            Representation::Dmp(p) => p.num_params(),
            Representation::Spline(p) => p.num_params(),
        }
    }
    fn num_steps(&self) -> usize {
        match self {
            Representation::Dmp(p) => p.num_steps(),
            Representation::Spline(p) => p.num_steps(),
        }
    }
    fn dt(&self) -> f64 {
        match self {
            Representation::Dmp(p) => p.dt(),
            Representation::Spline(p) => p.dt(),
        }
    }
    fn initial_state(&self) -> ReprState {
        match self {
            Representation::Dmp(p) => ReprState::Dmp(p.initial_state()),
            Representation::Spline(p) => ReprState::Spline(p.initial_state()),
        }
    }
    #[inline]
    fn offset(&self, k: usize, st: &ReprState) -> f64 {
        match (self, st) {
            (Representation::Dmp(p), ReprState::Dmp(s)) => p.offset(k, s),
            (Representation::Spline(p), ReprState::Spline(s)) => p.offset(k, s),
            _ => unreachable!("state of another representation"),
        }
    }
    #[inline]
    fn jacobian(&self, k: usize) -> &[f64] {
        match self {
            Representation::Dmp(p) => p.jacobian(k),
            Representation::Spline(p) => p.jacobian(k),
        }
    }
    #[inline]
    fn advance(&self, st: &mut ReprState, u: f64) {
        match (self, st) {
            (Representation::Dmp(p), ReprState::Dmp(s)) => p.advance(s, u),
            (Representation::Spline(p), ReprState::Spline(s)) => p.advance(s, u),
            _ => unreachable!("state of another representation"),
        }
    }
    #[inline]
    fn kinematics(&self, st: &ReprState) -> (f64, f64) {
        match (self, st) {
            (Representation::Dmp(p), ReprState::Dmp(s)) => p.kinematics(s),
            (Representation::Spline(p), ReprState::Spline(s)) => p.kinematics(s),
            _ => unreachable!("state of another representation"),
        }
    }
}

/// The exact optimum of a benchmark (docs/definition.md §2.4).
///
/// The noise-free return is the exact quadratic
/// `J(θ) = J(0) + 2bᵀθ − θᵀAθ` with `A = Σ_t c_t β_t β_tᵀ` over the reward's
/// squared terms `c_t(α_t + β_tᵀθ)²`, so `θ* = A⁻¹b`.
#[derive(Debug, Clone, PartialEq)]
pub struct Optimum {
    /// θ*.
    pub theta_star: Vec<f64>,
    /// J(θ*).
    pub j_star: f64,
    /// J(θ0) of the initial parameters.
    pub j0: f64,
    /// The initial parameters θ0.
    pub theta0: Vec<f64>,
}

/// The noise-free return as an exact quadratic, `J(θ) = J(0) + 2bᵀθ − θᵀAθ`
/// (docs/definition.md §2.4): `A = Σ_t c_t β_t β_tᵀ` over the reward's squared terms
/// `c_t(α_t + β_tᵀθ)²` and `b = −Σ_t c_t α_t β_t`, so that `θ* = A⁻¹b` and the
/// Hessian of J is `−2A`.
#[derive(Debug, Clone, PartialEq)]
pub struct ReturnQuadratic {
    /// Number of parameters K.
    pub k: usize,
    /// A, column-major K × K, symmetric positive semi-definite.
    pub a: Vec<f64>,
    /// b, length K.
    pub b: Vec<f64>,
}

/// A sampled movement: time, position, velocity, acceleration.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Movement {
    /// Times.
    pub t: Vec<f64>,
    /// Positions.
    pub q: Vec<f64>,
    /// Velocities.
    pub qd: Vec<f64>,
    /// Accelerations.
    pub qdd: Vec<f64>,
}

/// A representation on a task, with the benchmark defaults of docs/definition.md.
#[derive(Debug, Clone)]
pub struct Benchmark {
    policy_kind: PolicyKind,
    task_kind: TaskKind,
    policy: Representation,
    reward: RewardSpec,
    theta0: Vec<f64>,
}

impl Benchmark {
    /// The benchmark with docs/definition.md §2 defaults.
    pub fn new(policy: PolicyKind, task: TaskKind) -> Result<Self, TaskError> {
        let reward = RewardSpec::of(task);
        let steps = reward.horizon + 1;
        let (repr, theta0) = match policy {
            PolicyKind::Dmp => {
                let cfg = DmpConfig::default()
                    .goal(reward.goal)
                    .steps(steps, reward.horizon / 2);
                let d = cfg.build()?;
                let k = cfg.num_basis;
                (Representation::Dmp(d), vec![0.0; k])
            }
            PolicyKind::Spline => {
                let cfg = SplineConfig {
                    goal: reward.goal,
                    num_steps: steps,
                    ..SplineConfig::default()
                };
                let s = cfg.build()?;
                (Representation::Spline(s), cfg.straight_line())
            }
        };
        Ok(Self {
            policy_kind: policy,
            task_kind: task,
            policy: repr,
            reward,
            theta0,
        })
    }

    /// The representation.
    pub fn policy_kind(&self) -> PolicyKind {
        self.policy_kind
    }

    /// The task.
    pub fn task_kind(&self) -> TaskKind {
        self.task_kind
    }

    /// The policy.
    pub fn policy(&self) -> &Representation {
        &self.policy
    }

    /// The reward constants.
    pub fn reward_spec(&self) -> &RewardSpec {
        &self.reward
    }

    /// Number of parameters K.
    pub fn num_params(&self) -> usize {
        self.policy.num_params()
    }

    /// Number of steps H + 1.
    pub fn num_steps(&self) -> usize {
        self.reward.horizon + 1
    }

    /// Initial parameters θ0 (docs/definition.md §2.1, 2.2).
    pub fn theta0(&self) -> &[f64] {
        &self.theta0
    }

    /// Runs one rollout; with `noise` exploratory (scores recorded), without it
    /// noise-free.
    pub fn rollout<R: Rng + ?Sized>(
        &self,
        theta: &[f64],
        noise: Option<(&Exploration, &mut R)>,
        out: &mut Rollout,
    ) -> Result<(), TaskError> {
        let spec = self.reward;
        rollout(
            &self.policy,
            theta,
            noise,
            self.num_steps(),
            |k, q, qd, u| spec.reward(k, q, qd, u),
            out,
        )?;
        Ok(())
    }

    /// The noise-free movement for θ.
    pub fn movement(&self, theta: &[f64]) -> Result<Movement, TaskError> {
        let mut out = Rollout::default();
        self.rollout(
            theta,
            None::<(&Exploration, &mut rand::rngs::SmallRng)>,
            &mut out,
        )?;
        Ok(Movement {
            t: out.t,
            q: out.q,
            qd: out.qd,
            qdd: out.qdd,
        })
    }

    /// Noise-free return J(θ) = Σ_k r_k.
    pub fn noise_free_return(&self, theta: &[f64]) -> Result<f64, TaskError> {
        let mut out = Rollout::default();
        self.rollout(
            theta,
            None::<(&Exploration, &mut rand::rngs::SmallRng)>,
            &mut out,
        )?;
        Ok(out.total_reward())
    }

    /// The exact quadratic of the noise-free return (docs/definition.md §2.4):
    /// `J(θ) = J(0) + 2bᵀθ − θᵀAθ`.
    ///
    /// The trajectory (q_k, q̇_k, u_k) is affine in θ; its coefficients are read
    /// off noise-free rollouts at θ = 0 and at the unit vectors (exact up to
    /// rounding because the map is affine), and the quadratic of the return is
    /// assembled from the reward's squared terms (docs/definition.md §2.3).
    pub fn quadratic(&self) -> Result<ReturnQuadratic, TaskError> {
        let k = self.num_params();
        let base = self.movement(&vec![0.0; k])?;
        let mut cols = Vec::with_capacity(k);
        for i in 0..k {
            let mut e = vec![0.0; k];
            e[i] = 1.0;
            let m = self.movement(&e)?;
            cols.push(m);
        }
        let spec = self.reward;
        let mut a = vec![0.0; k * k];
        let mut b = vec![0.0; k];
        let mut beta = vec![0.0; k];
        let mut add = |c: f64, alpha: f64, beta: &[f64]| {
            // term −c(α + βᵀθ)²: A += cββᵀ, b −= cαβ.
            for j in 0..k {
                b[j] -= c * alpha * beta[j];
                for i in 0..k {
                    a[j * k + i] += c * beta[i] * beta[j];
                }
            }
        };
        for step in 0..self.num_steps() {
            let select = |m: &Movement, which: usize| match which {
                0 => m.q[step],
                1 => m.qd[step],
                _ => m.qdd[step],
            };
            let mut term = |which: usize, c: f64, target: f64, beta: &mut [f64]| {
                let v0 = select(&base, which);
                for (bj, col) in beta.iter_mut().zip(&cols) {
                    *bj = select(col, which) - v0;
                }
                add(c, v0 - target, beta);
            };
            if step <= spec.horizon / 2 {
                term(2, spec.c1, 0.0, &mut beta);
            } else {
                term(0, spec.c2, spec.goal, &mut beta);
                term(1, spec.c2, 0.0, &mut beta);
            }
            if spec.c3 != 0.0 && step == spec.via_step {
                term(0, spec.c3, spec.via_point, &mut beta);
            }
        }
        Ok(ReturnQuadratic { k, a, b })
    }

    /// The exploration metric `G = Σ_k B_kᵀB_k` (docs/definition.md §1): for white
    /// exploration the Fisher information of the episode (Eq. 29) is `G/σ²`,
    /// whatever θ. Column-major K × K.
    pub fn exploration_metric(&self) -> Vec<f64> {
        let k = self.num_params();
        let mut g = vec![0.0; k * k];
        for step in 0..self.num_steps() {
            let row = self.policy.jacobian(step);
            for j in 0..k {
                for i in 0..k {
                    g[j * k + i] += row[i] * row[j];
                }
            }
        }
        g
    }

    /// The exact optimum by one linear solve (docs/definition.md §2.4).
    pub fn optimum(&self) -> Result<Optimum, TaskError> {
        let q = self.quadratic()?;
        let k = q.k;
        let am = MatRef::from_column_major_slice(&q.a, k, k);
        let llt = am.llt(Side::Lower).map_err(|_| TaskError::NoOptimum)?;
        let x: Mat<f64> = llt.solve(MatRef::from_column_major_slice(&q.b, k, 1));
        let theta_star: Vec<f64> = (0..k).map(|i| x[(i, 0)]).collect();
        if theta_star.iter().any(|v| !v.is_finite()) {
            return Err(TaskError::NoOptimum);
        }
        Ok(Optimum {
            j_star: self.noise_free_return(&theta_star)?,
            j0: self.noise_free_return(&self.theta0)?,
            theta0: self.theta0.clone(),
            theta_star,
        })
    }

    /// Normalised gap `(J(θ*) − J)/(J(θ*) − J(θ0))` of a noise-free return (docs/definition.md §2.4).
    pub fn gap(&self, j: f64, opt: &Optimum) -> f64 {
        (opt.j_star - j) / (opt.j_star - opt.j0)
    }

    /// The paper's analytic optimal movement (Figs. 2, 3): the minimum squared
    /// acceleration cubic from rest at 0 to rest at g over T = H/2·dt (reach),
    /// or two cubics through the via point at t_F with the via-point velocity
    /// chosen to minimise ∫q̈² (via). Held at the goal afterwards.
    pub fn analytic_movement(&self) -> Movement {
        let spec = self.reward;
        let dt = self.policy.dt();
        let t_end = (spec.horizon / 2) as f64 * dt;
        let (g, start) = (spec.goal, 0.0);
        // Segments: (t0, q0, v0, t1, q1, v1).
        let segments: Vec<(f64, f64, f64, f64, f64, f64)> = match self.task_kind {
            TaskKind::Reach => vec![(0.0, start, 0.0, t_end, g, 0.0)],
            TaskKind::Via => {
                let tf = spec.via_step as f64 * dt;
                let (d1, d2) = (tf, t_end - tf);
                let (a1, a2) = (spec.via_point - start, g - spec.via_point);
                // d/dv of the two cubics' ∫q̈² = 0 (cost of a cubic over D from
                // (0, v0) to (Δ, v1): 4/D³ (3Δ² − 3ΔD(v0+v1) + D²(v0²+v0v1+v1²))).
                let v = (3.0 * a1 / (d1 * d1) + 3.0 * a2 / (d2 * d2)) / (2.0 / d1 + 2.0 / d2);
                vec![
                    (0.0, start, 0.0, tf, spec.via_point, v),
                    (tf, spec.via_point, v, t_end, g, 0.0),
                ]
            }
        };
        let mut m = Movement::default();
        for step in 0..self.num_steps() {
            let t = step as f64 * dt;
            let (q, qd, qdd) = match segments.iter().find(|s| t < s.3) {
                Some(&(t0, q0, v0, t1, q1, v1)) => hermite(t - t0, t1 - t0, q0, v0, q1, v1),
                None => (g, 0.0, 0.0),
            };
            m.t.push(t);
            m.q.push(q);
            m.qd.push(qd);
            m.qdd.push(qdd);
        }
        m
    }
}

/// Cubic Hermite interpolation on `[0, d]` at time `t`: (q, q̇, q̈).
fn hermite(t: f64, d: f64, q0: f64, v0: f64, q1: f64, v1: f64) -> (f64, f64, f64) {
    let s = t / d;
    let (s2, s3) = (s * s, s * s * s);
    let q = (2.0 * s3 - 3.0 * s2 + 1.0) * q0
        + (s3 - 2.0 * s2 + s) * d * v0
        + (-2.0 * s3 + 3.0 * s2) * q1
        + (s3 - s2) * d * v1;
    let qd = ((6.0 * s2 - 6.0 * s) * q0
        + (3.0 * s2 - 4.0 * s + 1.0) * d * v0
        + (-6.0 * s2 + 6.0 * s) * q1
        + (3.0 * s2 - 2.0 * s) * d * v1)
        / d;
    let qdd = ((12.0 * s - 6.0) * q0
        + (6.0 * s - 4.0) * d * v0
        + (-12.0 * s + 6.0) * q1
        + (6.0 * s - 2.0) * d * v1)
        / (d * d);
    (q, qd, qdd)
}
