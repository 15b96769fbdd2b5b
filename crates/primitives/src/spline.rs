//! Cubic-spline trajectories tracked by a PD controller (Eq. 8 and Section 5.1;
//! docs/definition.md §2.2).
//!
//! The desired trajectory on `[0, T]` consists of `S` cubic Hermite segments of
//! equal length; node `j` sits at `t_j = jT/S`. Node 0 is `(start, v_start)` and
//! node S is `(goal, 0)`; the free parameters are the inner nodes'
//! positions and velocities, `θ = (q_1, q̇_1, …, q_{S−1}, q̇_{S−1})`, so
//! `K = 2(S − 1)` (10 for the paper's six segments). Adjacent segments share
//! position and velocity at their node (the boundary conditions below Eq. 8),
//! which makes the trajectory C¹. For `t ≥ T` the desired state is `(g, 0, 0)`.
//!
//! A PD tracking controller realises it (docs/definition.md §2.2):
//! `μ_k = q̈_d(t_k) + K_p(q_d(t_k) − q_k) + K_d(q̇_d(t_k) − q̇_k)`, and the plant is
//! the double integrator `q ← q + dt·q̇; q̇ ← q̇ + dt·u_k`. Since `q_d, q̇_d, q̈_d` are
//! linear in θ, so is μ: `B_k = ∂q̈_d/∂θ + K_p ∂q_d/∂θ + K_d ∂q̇_d/∂θ`.

use crate::error::{PrimitiveError, finite, positive};
use crate::policy::LinearPolicy;

/// Hyperparameters of the spline policy. [`Default`] is docs/definition.md §2.2.
#[derive(Debug, Clone, PartialEq)]
pub struct SplineConfig {
    /// Number of segments S. Benchmark: 6.
    pub segments: usize,
    /// Movement duration T in seconds. Benchmark: 1.0.
    pub duration: f64,
    /// Start position. Benchmark: 0.
    pub start: f64,
    /// Start velocity. Benchmark: 0.
    pub start_velocity: f64,
    /// Goal position (reached at rest). Benchmark: 1.
    pub goal: f64,
    /// Proportional gain K_p. Benchmark: 400.
    pub kp: f64,
    /// Derivative gain K_d. Benchmark: 40.
    pub kd: f64,
    /// Time step. Benchmark: 0.01.
    pub dt: f64,
    /// Number of steps H + 1. Benchmark: 201.
    pub num_steps: usize,
}

impl Default for SplineConfig {
    fn default() -> Self {
        Self {
            segments: 6,
            duration: 1.0,
            start: 0.0,
            start_velocity: 0.0,
            goal: 1.0,
            kp: 400.0,
            kd: 40.0,
            dt: 0.01,
            num_steps: 201,
        }
    }
}

impl SplineConfig {
    /// Sets the number of segments.
    #[must_use]
    pub fn segments(mut self, segments: usize) -> Self {
        self.segments = segments;
        self
    }

    /// Sets the PD gains.
    #[must_use]
    pub fn gains(mut self, kp: f64, kd: f64) -> Self {
        self.kp = kp;
        self.kd = kd;
        self
    }

    /// Sets the goal.
    #[must_use]
    pub fn goal(mut self, goal: f64) -> Self {
        self.goal = goal;
        self
    }

    /// Validates the configuration.
    pub fn validate(&self) -> Result<(), PrimitiveError> {
        if self.segments < 2 {
            return Err(PrimitiveError::InvalidCount {
                name: "segments",
                value: self.segments,
                reason: "at least 2 segments are needed",
            });
        }
        if self.num_steps < 2 {
            return Err(PrimitiveError::InvalidCount {
                name: "num_steps",
                value: self.num_steps,
                reason: "at least 2 steps are needed",
            });
        }
        positive("duration", self.duration)?;
        positive("dt", self.dt)?;
        finite("kp", self.kp)?;
        finite("kd", self.kd)?;
        finite("start", self.start)?;
        finite("start_velocity", self.start_velocity)?;
        finite("goal", self.goal)?;
        Ok(())
    }

    /// Number of parameters K = 2(S − 1).
    pub fn num_params(&self) -> usize {
        2 * (self.segments - 1)
    }

    /// The straight-line initial parameters of docs/definition.md §2.2: `q_j = start + (g − start)·j/S`,
    /// `q̇_j = (g − start)/T`.
    pub fn straight_line(&self) -> Vec<f64> {
        let s = self.segments as f64;
        let span = self.goal - self.start;
        (1..self.segments)
            .flat_map(|j| [self.start + span * j as f64 / s, span / self.duration])
            .collect()
    }

    /// Builds the policy.
    pub fn build(&self) -> Result<SplinePolicy, PrimitiveError> {
        self.validate()?;
        let k = self.num_params();
        let steps = self.num_steps;
        let mut offset = vec![0.0; steps];
        let mut jac = vec![0.0; steps * k];
        let (mut fixed, mut row) = ([0.0; 3], vec![[0.0; 3]; k]);
        for step in 0..steps {
            let t = step as f64 * self.dt;
            basis(self, t, &mut fixed, &mut row);
            offset[step] = fixed[2] + self.kp * fixed[0] + self.kd * fixed[1];
            for (j, r) in row.iter().enumerate() {
                jac[step * k + j] = r[2] + self.kp * r[0] + self.kd * r[1];
            }
        }
        Ok(SplinePolicy {
            config: self.clone(),
            offset,
            jac,
        })
    }
}

/// Writes the desired `(q, q̇, q̈)` at time `t` as `fixed + Σ_j θ_j row[j]`.
fn basis(c: &SplineConfig, t: f64, fixed: &mut [f64; 3], row: &mut [[f64; 3]]) {
    row.iter_mut().for_each(|r| *r = [0.0; 3]);
    if t >= c.duration {
        *fixed = [c.goal, 0.0, 0.0];
        return;
    }
    let d = c.duration / c.segments as f64;
    let seg = ((t / d).floor() as usize).min(c.segments - 1);
    let s = (t - seg as f64 * d) / d;
    let (s2, s3) = (s * s, s * s * s);
    // Hermite basis and its derivatives with respect to s.
    let h = [
        [
            2.0 * s3 - 3.0 * s2 + 1.0,
            6.0 * s2 - 6.0 * s,
            12.0 * s - 6.0,
        ],
        [s3 - 2.0 * s2 + s, 3.0 * s2 - 4.0 * s + 1.0, 6.0 * s - 4.0],
        [-2.0 * s3 + 3.0 * s2, -6.0 * s2 + 6.0 * s, -12.0 * s + 6.0],
        [s3 - s2, 3.0 * s2 - 2.0 * s, 6.0 * s - 2.0],
    ];
    // Derivative order r of (p0, D·m0, p1, D·m1) coefficients, in time units.
    let scale = [1.0, 1.0 / d, 1.0 / (d * d)];
    let coeff = |basis: usize, r: usize| h[basis][r] * scale[r];
    *fixed = [0.0; 3];
    let last = c.segments;
    for (end, node) in [(0usize, seg), (1usize, seg + 1)] {
        let (bp, bm) = if end == 0 { (0, 1) } else { (2, 3) };
        for r in 0..3 {
            let cp = coeff(bp, r);
            let cm = coeff(bm, r) * d;
            if node == 0 {
                fixed[r] += cp * c.start + cm * c.start_velocity;
            } else if node == last {
                fixed[r] += cp * c.goal;
            } else {
                row[2 * (node - 1)][r] += cp;
                row[2 * (node - 1) + 1][r] += cm;
            }
        }
    }
}

/// The state of the tracked double integrator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SplineState {
    /// Position q.
    pub q: f64,
    /// Velocity q̇.
    pub qd: f64,
}

/// A cubic-spline desired trajectory with PD tracking, as a linear-Gaussian policy.
#[derive(Debug, Clone)]
pub struct SplinePolicy {
    config: SplineConfig,
    /// `q̈_d + K_p q_d + K_d q̇_d` of the fixed nodes, per step.
    offset: Vec<f64>,
    jac: Vec<f64>,
}

impl SplinePolicy {
    /// The configuration.
    pub fn config(&self) -> &SplineConfig {
        &self.config
    }

    /// Desired `(q_d, q̇_d, q̈_d)` at time `t` for parameters θ.
    pub fn desired(&self, t: f64, theta: &[f64]) -> [f64; 3] {
        let k = self.config.num_params();
        let mut fixed = [0.0; 3];
        let mut row = vec![[0.0; 3]; k];
        basis(&self.config, t, &mut fixed, &mut row);
        let mut out = fixed;
        for (r, th) in row.iter().zip(theta) {
            for i in 0..3 {
                out[i] += th * r[i];
            }
        }
        out
    }

    /// Rows `∂(q_d, q̇_d, q̈_d)/∂θ_j` at time `t` and the θ-independent part.
    pub fn desired_basis(&self, t: f64) -> ([f64; 3], Vec<[f64; 3]>) {
        let mut fixed = [0.0; 3];
        let mut row = vec![[0.0; 3]; self.config.num_params()];
        basis(&self.config, t, &mut fixed, &mut row);
        (fixed, row)
    }
}

impl LinearPolicy for SplinePolicy {
    type State = SplineState;

    fn num_params(&self) -> usize {
        self.config.num_params()
    }

    fn num_steps(&self) -> usize {
        self.config.num_steps
    }

    fn dt(&self) -> f64 {
        self.config.dt
    }

    fn initial_state(&self) -> SplineState {
        SplineState {
            q: self.config.start,
            qd: self.config.start_velocity,
        }
    }

    #[inline]
    fn offset(&self, k: usize, st: &SplineState) -> f64 {
        self.offset[k] - self.config.kp * st.q - self.config.kd * st.qd
    }

    #[inline]
    fn jacobian(&self, k: usize) -> &[f64] {
        let n = self.config.num_params();
        &self.jac[k * n..(k + 1) * n]
    }

    #[inline]
    fn advance(&self, st: &mut SplineState, u: f64) {
        st.q += self.config.dt * st.qd;
        st.qd += self.config.dt * u;
    }

    #[inline]
    fn kinematics(&self, st: &SplineState) -> (f64, f64) {
        (st.q, st.qd)
    }
}
