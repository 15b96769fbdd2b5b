//! Dynamic movement primitives (Ijspeert et al. 2002, 2003; the paper's
//! Appendix, Eqs. A.1–A.7) in the discrete form of docs/definition.md §2.1.
//!
//! Per step, with applied acceleration `u_k` and explicit Euler (all right-hand
//! sides use the old values):
//!
//! ```text
//! v ← v + dt·τ·α_v(β_v(g − x) − v)        (A.1)
//! x ← x + dt·τ·v                          (A.2)
//! z ← z + dt·u_k/τ                        (A.3: u_k = τż is the acceleration q̈)
//! y ← y + dt·τ·z                          (A.4)
//! s ← s + dt·τ·α_s(g − s)                 (A.5)
//! ```
//!
//! Position `q = y`, velocity `q̇ = τz`, acceleration `q̈ = u`. The mean
//! acceleration (A.3 and A.6 in the standard form; the paper's A.3 has a typo) is
//!
//! ```text
//! μ_k = τ²( α_z(β_z(s − y) − z) + Σ_i ψ_i(x) θ_i v / Σ_i ψ_i(x) ),
//! ψ_i(x) = exp(−h_i ((x − x0)/(g − x0) − c_i)²)                       (A.7)
//! ```
//!
//! so `B_k = τ² ψ(x_k) v_k / Σψ(x_k)` depends on the canonical system only and is
//! precomputed once ([`CanonicalSystem`]).
//!
//! # Scaling
//! * **Spatial**: with [`ForcingScale::Amplitude`] (the benchmark form) the canonical
//!   velocity `v` is proportional to `g − x0`, so for the same θ the whole movement
//!   scales with the goal: `y_{g'}(t) − y0 = (g' − y0)/(g − y0)·(y_g(t) − y0)`.
//! * **Temporal**: the discrete trajectory depends on `dt·τ` only (positions), so
//!   a DMP with `(2τ, dt/2)` visits the same positions step by step as `(τ, dt)`,
//!   twice as fast in time, with velocities `q̇ = τz` doubled.
//!
//! Multi-DOF primitives ([`MultiDmp`]) share one canonical system with unit
//! amplitude (x from 0 to 1) and give each DOF its own start, goal and weights.

use std::sync::Arc;

use crate::error::{PrimitiveError, positive};
use crate::policy::LinearPolicy;

/// How the forcing term is scaled.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ForcingScale {
    /// The benchmark form: the canonical system runs from `x0 = start` to the goal, so
    /// `v` and with it the forcing term scale with the amplitude `g − start`.
    #[default]
    Amplitude,
    /// The canonical system runs from 0 to 1 whatever the goal (used by shared
    /// multi-DOF systems, where a joint may start at its goal).
    Unit,
}

/// Hyperparameters of a 1-DOF DMP. [`Default`] is docs/definition.md §2.1 exactly.
#[derive(Debug, Clone, PartialEq)]
pub struct DmpConfig {
    /// α_z of the transformed system (A.3). Benchmark: 25.
    pub alpha_z: f64,
    /// β_z of the transformed system (A.3). Benchmark: 6.25.
    pub beta_z: f64,
    /// α_v of the canonical system (A.1). Benchmark: 25.
    pub alpha_v: f64,
    /// β_v of the canonical system (A.1). Benchmark: 6.25.
    pub beta_v: f64,
    /// α_s of the goal system (A.5). Benchmark: 8.
    pub alpha_s: f64,
    /// Time constant τ. Benchmark: 0.5.
    pub tau: f64,
    /// Number of basis functions N (= K). Benchmark: 10.
    pub num_basis: usize,
    /// Time step in seconds. Benchmark: 0.01.
    pub dt: f64,
    /// Number of steps H + 1 for which the primitive is tabulated. Benchmark: 201.
    pub num_steps: usize,
    /// Steps of the movement phase over which the centres are spread (H/2). Benchmark: 100.
    pub movement_steps: usize,
    /// Start position y0 (and x0). Benchmark: 0.
    pub start: f64,
    /// Goal g. Benchmark: 1.
    pub goal: f64,
    /// Scaling of the forcing term.
    pub forcing: ForcingScale,
}

impl Default for DmpConfig {
    fn default() -> Self {
        Self {
            alpha_z: 25.0,
            beta_z: 6.25,
            alpha_v: 25.0,
            beta_v: 6.25,
            alpha_s: 8.0,
            tau: 0.5,
            num_basis: 10,
            dt: 0.01,
            num_steps: 201,
            movement_steps: 100,
            start: 0.0,
            goal: 1.0,
            forcing: ForcingScale::Amplitude,
        }
    }
}

impl DmpConfig {
    /// Sets the goal g.
    #[must_use]
    pub fn goal(mut self, goal: f64) -> Self {
        self.goal = goal;
        self
    }

    /// Sets the start position.
    #[must_use]
    pub fn start(mut self, start: f64) -> Self {
        self.start = start;
        self
    }

    /// Sets the time constant τ.
    #[must_use]
    pub fn tau(mut self, tau: f64) -> Self {
        self.tau = tau;
        self
    }

    /// Sets the time step.
    #[must_use]
    pub fn dt(mut self, dt: f64) -> Self {
        self.dt = dt;
        self
    }

    /// Sets the number of tabulated steps and the movement steps.
    #[must_use]
    pub fn steps(mut self, num_steps: usize, movement_steps: usize) -> Self {
        self.num_steps = num_steps;
        self.movement_steps = movement_steps;
        self
    }

    /// Sets the number of basis functions.
    #[must_use]
    pub fn num_basis(mut self, n: usize) -> Self {
        self.num_basis = n;
        self
    }

    /// Sets the forcing scale.
    #[must_use]
    pub fn forcing(mut self, forcing: ForcingScale) -> Self {
        self.forcing = forcing;
        self
    }

    /// Validates the configuration.
    pub fn validate(&self) -> Result<(), PrimitiveError> {
        for (name, v) in [
            ("alpha_z", self.alpha_z),
            ("beta_z", self.beta_z),
            ("alpha_v", self.alpha_v),
            ("beta_v", self.beta_v),
            ("alpha_s", self.alpha_s),
            ("tau", self.tau),
            ("dt", self.dt),
        ] {
            positive(name, v)?;
        }
        crate::error::finite("start", self.start)?;
        crate::error::finite("goal", self.goal)?;
        if self.num_basis < 2 {
            return Err(PrimitiveError::InvalidCount {
                name: "num_basis",
                value: self.num_basis,
                reason: "at least 2 basis functions are needed",
            });
        }
        if self.movement_steps < 1 || self.movement_steps >= self.num_steps {
            return Err(PrimitiveError::InvalidCount {
                name: "movement_steps",
                value: self.movement_steps,
                reason: "must be at least 1 and below num_steps",
            });
        }
        if self.forcing == ForcingScale::Amplitude && self.goal == self.start {
            return Err(PrimitiveError::InvalidParameter {
                name: "goal",
                value: self.goal,
                reason: "must differ from start when the forcing term scales with the amplitude",
            });
        }
        Ok(())
    }

    /// Builds the primitive (precomputes the canonical system).
    pub fn build(&self) -> Result<Dmp, PrimitiveError> {
        self.validate()?;
        let canonical = Arc::new(CanonicalSystem::new(self));
        Ok(Dmp::with_canonical(self.clone(), canonical))
    }
}

/// The canonical system (A.1–A.2) with unit amplitude (x0 = 0, g = 1), its
/// basis functions (A.7), and their centres and widths (docs/definition.md §2.1), tabulated
/// for every step.
#[derive(Debug, Clone, PartialEq)]
pub struct CanonicalSystem {
    num_basis: usize,
    /// Normalised phase `(x_k − x0)/(g − x0)`.
    phase: Vec<f64>,
    /// Canonical velocity `v_k` for unit amplitude.
    velocity: Vec<f64>,
    /// Centres c_i.
    centres: Vec<f64>,
    /// Widths h_i.
    widths: Vec<f64>,
    /// Activations ψ_i(x_k), step-major.
    activations: Vec<f64>,
    /// Normalised forcing features ψ_i(x_k) v_k / Σ_j ψ_j(x_k), step-major.
    features: Vec<f64>,
}

impl CanonicalSystem {
    /// Tabulates the canonical system of `config` (its τ, dt, α_v, β_v, N and steps).
    pub fn new(config: &DmpConfig) -> Self {
        let (dt, tau) = (config.dt, config.tau);
        let (av, bv) = (config.alpha_v, config.beta_v);
        let n = config.num_basis;
        let steps = config.num_steps;
        let mut phase = Vec::with_capacity(steps);
        let mut velocity = Vec::with_capacity(steps);
        let (mut x, mut v) = (0.0_f64, 0.0_f64);
        for _ in 0..steps {
            phase.push(x);
            velocity.push(v);
            let v_new = v + dt * tau * av * (bv * (1.0 - x) - v);
            x += dt * tau * v;
            v = v_new;
        }
        // Centres evenly spaced in time over the movement phase (docs/definition.md §2.1).
        let half = config.movement_steps;
        let centres: Vec<f64> = (0..n)
            .map(|i| {
                let k = ((i * half) as f64 / (n - 1) as f64).round() as usize;
                phase[k]
            })
            .collect();
        let widths: Vec<f64> = (0..n)
            .map(|i| {
                let d = if i + 1 < n {
                    centres[i + 1] - centres[i]
                } else {
                    centres[n - 1] - centres[n - 2]
                };
                1.0 / (2.0 * (0.75 * d) * (0.75 * d))
            })
            .collect();
        let mut activations = vec![0.0; steps * n];
        let mut features = vec![0.0; steps * n];
        for k in 0..steps {
            let act = &mut activations[k * n..(k + 1) * n];
            for i in 0..n {
                let d = phase[k] - centres[i];
                act[i] = (-widths[i] * d * d).exp();
            }
            let sum: f64 = act.iter().sum();
            let feat = &mut features[k * n..(k + 1) * n];
            for i in 0..n {
                feat[i] = act[i] * velocity[k] / sum;
            }
        }
        Self {
            num_basis: n,
            phase,
            velocity,
            centres,
            widths,
            activations,
            features,
        }
    }

    /// Number of tabulated steps.
    pub fn num_steps(&self) -> usize {
        self.phase.len()
    }

    /// Number of basis functions N.
    pub fn num_basis(&self) -> usize {
        self.num_basis
    }

    /// Normalised phase at every step.
    pub fn phase(&self) -> &[f64] {
        &self.phase
    }

    /// Canonical velocity (unit amplitude) at every step.
    pub fn velocity(&self) -> &[f64] {
        &self.velocity
    }

    /// Centres c_i.
    pub fn centres(&self) -> &[f64] {
        &self.centres
    }

    /// Widths h_i.
    pub fn widths(&self) -> &[f64] {
        &self.widths
    }

    /// Activations ψ_i(x_k) at step k.
    pub fn activations(&self, k: usize) -> &[f64] {
        &self.activations[k * self.num_basis..(k + 1) * self.num_basis]
    }

    /// Normalised features ψ_i v / Σψ at step k (unit amplitude).
    pub fn features(&self, k: usize) -> &[f64] {
        &self.features[k * self.num_basis..(k + 1) * self.num_basis]
    }
}

/// State of a DMP's transformed system: position `y` and scaled velocity `z`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DmpState {
    /// Position y = q.
    pub y: f64,
    /// Scaled velocity z = q̇/τ.
    pub z: f64,
}

/// A 1-DOF dynamic movement primitive as a linear-Gaussian policy.
#[derive(Debug, Clone)]
pub struct Dmp {
    config: DmpConfig,
    canonical: Arc<CanonicalSystem>,
    /// Goal system s_k (A.5), tabulated.
    s: Vec<f64>,
    /// B_k rows, step-major.
    jac: Vec<f64>,
    c_pos: f64,
    c_vel: f64,
}

impl Dmp {
    fn with_canonical(config: DmpConfig, canonical: Arc<CanonicalSystem>) -> Self {
        let steps = canonical.num_steps();
        let n = canonical.num_basis();
        let (dt, tau) = (config.dt, config.tau);
        let mut s = Vec::with_capacity(steps);
        let mut sk = config.start;
        for _ in 0..steps {
            s.push(sk);
            sk += dt * tau * config.alpha_s * (config.goal - sk);
        }
        let amplitude = match config.forcing {
            ForcingScale::Amplitude => config.goal - config.start,
            ForcingScale::Unit => 1.0,
        };
        let t2 = tau * tau;
        let mut jac = vec![0.0; steps * n];
        for k in 0..steps {
            for (j, f) in jac[k * n..(k + 1) * n]
                .iter_mut()
                .zip(canonical.features(k))
            {
                *j = t2 * amplitude * f;
            }
        }
        Self {
            c_pos: t2 * config.alpha_z * config.beta_z,
            c_vel: t2 * config.alpha_z,
            config,
            canonical,
            s,
            jac,
        }
    }

    /// The configuration the primitive was built from.
    pub fn config(&self) -> &DmpConfig {
        &self.config
    }

    /// The tabulated canonical system.
    pub fn canonical(&self) -> &CanonicalSystem {
        &self.canonical
    }

    /// The goal system s_k at every step.
    pub fn goal_system(&self) -> &[f64] {
        &self.s
    }

    /// Time constant τ.
    pub fn tau(&self) -> f64 {
        self.config.tau
    }
}

impl LinearPolicy for Dmp {
    type State = DmpState;

    fn num_params(&self) -> usize {
        self.canonical.num_basis()
    }

    fn num_steps(&self) -> usize {
        self.s.len()
    }

    fn dt(&self) -> f64 {
        self.config.dt
    }

    fn initial_state(&self) -> DmpState {
        DmpState {
            y: self.config.start,
            z: 0.0,
        }
    }

    /// `a_k = τ²α_z(β_z(s_k − y) − z)`.
    #[inline]
    fn offset(&self, k: usize, st: &DmpState) -> f64 {
        self.c_pos * (self.s[k] - st.y) - self.c_vel * st.z
    }

    #[inline]
    fn jacobian(&self, k: usize) -> &[f64] {
        let n = self.canonical.num_basis();
        &self.jac[k * n..(k + 1) * n]
    }

    #[inline]
    fn advance(&self, st: &mut DmpState, u: f64) {
        let (dt, tau) = (self.config.dt, self.config.tau);
        let z_old = st.z;
        st.z += dt * u / tau;
        st.y += dt * tau * z_old;
    }

    #[inline]
    fn kinematics(&self, st: &DmpState) -> (f64, f64) {
        (st.y, self.config.tau * st.z)
    }
}

/// Several DMPs, one per DOF, sharing one canonical system (Section 5.2: "each
/// degree of freedom has a single motor primitive"; the phase is common).
///
/// The shared canonical system has unit amplitude ([`ForcingScale::Unit`]), so a
/// joint may start at its goal. θ is the concatenation of the DOFs' weights.
#[derive(Debug, Clone)]
pub struct MultiDmp {
    dofs: Vec<Dmp>,
}

impl MultiDmp {
    /// Builds one DMP per `(start, goal)` pair from `config` (whose start, goal
    /// and forcing are overridden).
    pub fn new(config: &DmpConfig, starts_goals: &[(f64, f64)]) -> Result<Self, PrimitiveError> {
        if starts_goals.is_empty() {
            return Err(PrimitiveError::InvalidCount {
                name: "degrees of freedom",
                value: 0,
                reason: "at least one is needed",
            });
        }
        let base = config.clone().forcing(ForcingScale::Unit);
        base.validate()?;
        let canonical = Arc::new(CanonicalSystem::new(&base));
        let mut dofs = Vec::with_capacity(starts_goals.len());
        for &(start, goal) in starts_goals {
            let c = base.clone().start(start).goal(goal);
            c.validate()?;
            dofs.push(Dmp::with_canonical(c, Arc::clone(&canonical)));
        }
        Ok(Self { dofs })
    }

    /// Number of DOFs.
    pub fn num_dofs(&self) -> usize {
        self.dofs.len()
    }

    /// The DMP of one DOF.
    pub fn dof(&self, j: usize) -> &Dmp {
        &self.dofs[j]
    }

    /// All DOFs.
    pub fn dofs(&self) -> &[Dmp] {
        &self.dofs
    }

    /// Parameters per DOF.
    pub fn params_per_dof(&self) -> usize {
        self.dofs[0].num_params()
    }

    /// Total number of parameters.
    pub fn num_params(&self) -> usize {
        self.dofs.len() * self.params_per_dof()
    }

    /// Number of tabulated steps.
    pub fn num_steps(&self) -> usize {
        self.dofs[0].num_steps()
    }

    /// Per-parameter scales s of θ (DOF after DOF): every weight of DOF j gets
    /// 1 / RMS_k ‖B_{j,k}‖, B_{j,k} = ∂q̈_j(k)/∂θ_j the DMP's Jacobian row at step k
    /// (A.3), so that θ = s ⊙ θ' with θ' ~ N(0, I) moves each DOF's acceleration by 1
    /// (rad/s²) RMS over the episode; 1 where a DOF's Jacobian vanishes.
    pub fn acceleration_scales(&self) -> Vec<f64> {
        let mut out = Vec::with_capacity(self.num_params());
        for dmp in &self.dofs {
            let steps = dmp.num_steps().max(1);
            let ms = (0..dmp.num_steps())
                .map(|k| dmp.jacobian(k).iter().map(|b| b * b).sum::<f64>())
                .sum::<f64>()
                / steps as f64;
            let s = if ms.is_finite() && ms > 0.0 {
                1.0 / ms.sqrt()
            } else {
                1.0
            };
            out.extend(std::iter::repeat_n(s, dmp.num_params()));
        }
        out
    }
}
