//! Configuration of the T-ball simulation, with documented defaults.

use serde::{Deserialize, Serialize};

use super::{NUM_JOINTS, TballError};

/// Largest allowed physics step (s): a fast bat needs at least 240 Hz to meet the ball.
pub const MAX_PHYSICS_DT: f64 = 1.0 / 240.0;

/// Smallest allowed physics step (s): 10 kHz. Finer steps bring nothing but cost (and
/// rapier's f32 state would then round each increment of a joint angle noticeably).
pub const MIN_PHYSICS_DT: f64 = 1.0 / 10000.0;

/// Largest allowed policy step (s).
pub const MAX_POLICY_DT: f64 = 0.1;

/// The baseball (docs/definition.md §5): a soft T-ball ball.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct BallParams {
    /// Radius (m). Default 0.037 (regulation baseball, 2.9 in diameter).
    pub radius: f64,
    /// Mass (kg). Default 0.145.
    pub mass: f64,
    /// Coefficient of restitution used for every contact of the ball (rapier combines the two
    /// colliders' values by their average; the bat uses the same value). Default 0.55, the
    /// low end of a baseball's COR on a wooden bat (0.5-0.55), as the paper's ball is soft.
    pub restitution: f64,
    /// Coulomb friction coefficient of the ball (averaged with the bat's). Default 0.5
    /// (leather on wood/aluminium).
    pub friction: f64,
}

impl Default for BallParams {
    fn default() -> Self {
        Self {
            radius: 0.037,
            mass: 0.145,
            restitution: 0.55,
            friction: 0.5,
        }
    }
}

/// Gains of the joint-space tracking controller (see [`super::TballSim`] for the law).
///
/// The joint torques are
/// `tau = M(q) (feedforward * qdd_d + Kp (q_d - q) + Kd (qd_d - qd))`, `Kp = diag(omega^2)`,
/// `Kd = diag(2 zeta omega)`, each clamped to the URDF effort limit, with `M(q)` the
/// joint-space inertia matrix of the URDF model; gravity is compensated exactly, Coriolis and
/// centrifugal terms are not.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ControllerGains {
    /// Closed-loop natural frequency per joint (rad/s). Default 10 for every joint (moderate
    /// gains: the tracked swing lags the desired one by up to ~0.3 rad).
    pub omega: [f64; NUM_JOINTS],
    /// Damping ratio per joint. Default 1 (critically damped).
    pub zeta: [f64; NUM_JOINTS],
    /// Fraction of the desired acceleration fed forward through the nominal inertia
    /// (0 = pure PD, 1 = full nominal feedforward). Default 0.5: the robot's inverse-dynamics
    /// model is poor, which is what makes imitation alone fail (paper Section 5.2).
    pub feedforward: f64,
}

impl Default for ControllerGains {
    fn default() -> Self {
        Self {
            omega: [10.0; NUM_JOINTS],
            zeta: [1.0; NUM_JOINTS],
            feedforward: 0.5,
        }
    }
}

/// Configuration of [`super::TballSim`]. `Default` gives the documented defaults.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TballConfig {
    /// Physics step (s). Default 0.0025 (400 Hz, 4 physics steps per policy step); in
    /// [`MIN_PHYSICS_DT`, `MAX_PHYSICS_DT`] = [1/10000, 1/240].
    pub physics_dt: f64,
    /// Policy step (s) of the desired trajectories. Default 0.01 (docs/definition.md §2, §5). Must be an
    /// integer multiple of `physics_dt`.
    pub policy_dt: f64,
    /// Tracking controller gains.
    pub gains: ControllerGains,
    /// The ball.
    pub ball: BallParams,
    /// Restitution of the bat (and of every arm collider). Default 0.55.
    pub bat_restitution: f64,
    /// Friction of the bat (and of every arm collider). Default 0.4.
    pub bat_friction: f64,
    /// Centre of the ball resting on the tee (m, world frame: z up, robot faces +y, the ball
    /// is to be hit along +x). Default (0, 1.05, 0.78).
    pub tee_position: [f64; 3],
    /// Radius of the tee post (m). Default 0.012. The ball rests on its rim. The tee is
    /// flexible rubber in T-ball: it collides with the ball only, never with the bat.
    pub tee_radius: f64,
    /// Simulated duration of an episode (s). Default 1.2, the length of the demonstration.
    pub episode_duration: f64,
    /// Gravity (m/s^2, along -z). Default 9.81.
    pub gravity: f64,
    /// Height of the ground (m) for the ballistic landing point. Default 0.
    pub ground_z: f64,
    /// Viscous joint damping (N m s / rad) applied to every joint. Default 0.02 (rapier's own
    /// default of 0.1 is replaced).
    pub joint_damping: f64,
    /// Time (s) the ball must be free of contact before its velocity is measured.
    /// Default 0.005 (two physics steps).
    pub release_delay: f64,
    /// Distance (m) of the bat's sweet spot from the tip, used by the demonstration.
    /// Default 0.15.
    pub sweet_spot_from_tip: f64,
    /// Starting configuration of the arm (rad, at rest). `None` (default): the start pose of
    /// the demonstration swing.
    pub initial_configuration: Option<[f64; NUM_JOINTS]>,
    /// Substeps per physics step: rapier's velocity solver iterations (each one a substep
    /// of its multibody) and the substeps of our arm dynamics alike. Default 4.
    pub solver_iterations: usize,
    /// Continuous collision detection on the ball. Default true.
    pub ball_ccd: bool,
    /// Contact window (m): the ball and the arm's colliders take part in the physics only
    /// once the segment from the hand to the bat tip (our forward kinematics of the measured
    /// joint angles) comes within this distance of the ball's centre, and from then on until
    /// the ball's velocity has been measured (only the hand and bat can reach the ball: the tee is more than 0.8 m
    /// from the shoulder and the forearm ends 0.58 m from it). With
    /// [`ArmDynamicsKind::Native`] this is also where the arm is handed to rapier. Default
    /// 0.3 (more than 8 physics steps of the fastest bat tip before it can touch the ball);
    /// `f64::INFINITY` (rapier arm only) keeps the ball in the world throughout.
    #[serde(default = "default_contact_window")]
    pub contact_window: f64,
    /// Which dynamics move the arm outside the contact window. Default
    /// [`ArmDynamicsKind::Native`].
    #[serde(default)]
    pub arm_dynamics: ArmDynamicsKind,
}

/// The dynamics that move the arm (see [`TballConfig::arm_dynamics`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ArmDynamicsKind {
    /// Our f64 dynamics of the serial chain (composite-rigid-body mass matrix, recursive
    /// Newton–Euler bias, rapier's time stepping, hard stops at the position limits) while
    /// the bat is outside the contact window; rapier's multibody from the first step it is
    /// inside (contacts and joint limits are then rapier's) until the ball's velocity has
    /// been measured, our dynamics again from there to the end of the swing. About four
    /// times faster than [`ArmDynamicsKind::Rapier`] per physics step.
    #[default]
    Native,
    /// rapier's multibody throughout.
    Rapier,
}

fn default_contact_window() -> f64 {
    0.3
}

impl Default for TballConfig {
    fn default() -> Self {
        Self {
            physics_dt: 0.0025,
            policy_dt: 0.01,
            gains: ControllerGains::default(),
            ball: BallParams::default(),
            bat_restitution: 0.55,
            bat_friction: 0.4,
            tee_position: [0.0, 1.05, 0.78],
            tee_radius: 0.012,
            episode_duration: 1.2,
            gravity: 9.81,
            ground_z: 0.0,
            joint_damping: 0.02,
            release_delay: 0.005,
            sweet_spot_from_tip: 0.15,
            initial_configuration: None,
            solver_iterations: 4,
            ball_ccd: true,
            contact_window: default_contact_window(),
            arm_dynamics: ArmDynamicsKind::Native,
        }
    }
}

fn check(name: &'static str, value: f64, ok: bool, reason: &'static str) -> Result<(), TballError> {
    if ok && value.is_finite() {
        Ok(())
    } else {
        Err(TballError::InvalidConfig {
            name,
            value,
            reason,
        })
    }
}

impl TballConfig {
    /// Number of physics substeps per policy step.
    pub fn substeps(&self) -> usize {
        (self.policy_dt / self.physics_dt).round() as usize
    }

    /// Checks every field; returns the first problem found.
    pub fn validate(&self) -> Result<(), TballError> {
        self.validate_time_steps()?;
        self.validate_gains()?;
        self.validate_scene()?;
        self.validate_episode()
    }

    /// The physics and policy steps.
    fn validate_time_steps(&self) -> Result<(), TballError> {
        // A relative slack so that 1.0 / 240.0 and 1e-4 written in other ways pass.
        let slack = 1.0 + 1e-9;
        if !(self.physics_dt.is_finite()
            && self.physics_dt * slack >= MIN_PHYSICS_DT
            && self.physics_dt <= MAX_PHYSICS_DT * slack)
        {
            return Err(TballError::InvalidTimeStep {
                name: "physics_dt",
                value: self.physics_dt,
                max: MAX_PHYSICS_DT,
                range: "[1/10000 s, 1/240 s] = [0.0001 s, 0.0041667 s]",
            });
        }
        if !(self.policy_dt.is_finite()
            && self.policy_dt * slack >= MIN_PHYSICS_DT
            && self.policy_dt <= MAX_POLICY_DT * slack)
        {
            return Err(TballError::InvalidTimeStep {
                name: "policy_dt",
                value: self.policy_dt,
                max: MAX_POLICY_DT,
                range: "[0.0001 s, 0.1 s]",
            });
        }
        let ratio = self.policy_dt / self.physics_dt;
        if (ratio - ratio.round()).abs() > 1e-6 * ratio || ratio.round() < 1.0 {
            return Err(TballError::IncommensurateTimeSteps {
                policy_dt: self.policy_dt,
                physics_dt: self.physics_dt,
            });
        }
        Ok(())
    }

    /// The controller's gains.
    fn validate_gains(&self) -> Result<(), TballError> {
        for (&w, &z) in self.gains.omega.iter().zip(&self.gains.zeta) {
            check(
                "gains.omega",
                w,
                w > 0.0 && w * self.physics_dt < 0.5,
                "must be > 0 and below 0.5 / physics_dt",
            )?;
            check("gains.zeta", z, z > 0.0 && z <= 5.0, "must be in (0, 5]")?;
        }
        let ff = self.gains.feedforward;
        check(
            "gains.feedforward",
            ff,
            (0.0..=2.0).contains(&ff),
            "must be in [0, 2]",
        )
    }

    /// The ball, the bat's contact parameters and the tee.
    fn validate_scene(&self) -> Result<(), TballError> {
        let b = &self.ball;
        check(
            "ball.radius",
            b.radius,
            b.radius > 0.0 && b.radius < 0.5,
            "must be in (0, 0.5) m",
        )?;
        check("ball.mass", b.mass, b.mass > 0.0, "must be > 0")?;
        check(
            "ball.restitution",
            b.restitution,
            (0.0..=1.0).contains(&b.restitution),
            "must be in [0, 1]",
        )?;
        check(
            "ball.friction",
            b.friction,
            b.friction >= 0.0,
            "must be >= 0",
        )?;
        check(
            "bat_restitution",
            self.bat_restitution,
            (0.0..=1.0).contains(&self.bat_restitution),
            "must be in [0, 1]",
        )?;
        check(
            "bat_friction",
            self.bat_friction,
            self.bat_friction >= 0.0,
            "must be >= 0",
        )?;
        for &c in &self.tee_position {
            check(
                "tee_position",
                c,
                c.abs() < 100.0,
                "must be finite and within 100 m",
            )?;
        }
        check(
            "tee_radius",
            self.tee_radius,
            self.tee_radius > 0.0 && self.tee_radius < b.radius,
            "must be in (0, ball radius)",
        )?;
        check(
            "tee_position[2]",
            self.tee_position[2],
            self.tee_position[2] - b.radius > self.ground_z,
            "the ball must rest above the ground",
        )
    }

    /// The episode, the arm and the solver.
    fn validate_episode(&self) -> Result<(), TballError> {
        check(
            "episode_duration",
            self.episode_duration,
            self.episode_duration > 0.0 && self.episode_duration <= 20.0,
            "must be in (0, 20] s",
        )?;
        check("gravity", self.gravity, self.gravity > 0.0, "must be > 0")?;
        check("ground_z", self.ground_z, true, "must be finite")?;
        check(
            "joint_damping",
            self.joint_damping,
            self.joint_damping >= 0.0,
            "must be >= 0",
        )?;
        check(
            "release_delay",
            self.release_delay,
            self.release_delay >= 0.0 && self.release_delay < 1.0,
            "must be in [0, 1) s",
        )?;
        check(
            "sweet_spot_from_tip",
            self.sweet_spot_from_tip,
            self.sweet_spot_from_tip >= 0.0,
            "must be >= 0",
        )?;
        if let Some(q) = &self.initial_configuration {
            for &v in q {
                check("initial_configuration", v, true, "must be finite")?;
            }
        }
        check(
            "contact_window",
            self.contact_window,
            self.contact_window > 0.0,
            "must be > 0 m (or infinite)",
        )
        .or_else(|e| {
            if self.contact_window == f64::INFINITY {
                Ok(())
            } else {
                Err(e)
            }
        })?;
        if self.arm_dynamics == ArmDynamicsKind::Native {
            check(
                "contact_window",
                self.contact_window,
                self.contact_window > self.ball.radius,
                "must be finite and larger than the ball's radius with the native arm dynamics",
            )?;
        }
        let it = self.solver_iterations as f64;
        check(
            "solver_iterations",
            it,
            (1.0..=100.0).contains(&it),
            "must be in 1..=100",
        )?;
        Ok(())
    }
}
