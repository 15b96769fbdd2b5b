//! The T-ball simulation: built once from a URDF (the arm's model, the demonstration
//! design and the rapier world), then run episode by episode (`episode.rs`, `motion.rs`).

use std::path::{Path, PathBuf};

use rapier3d_urdf::urdf_rs;

use super::demo::{DemoParams, SwingDesign};
use super::dynamics::ArmDynamics;
use super::kinematics::ArmModel;
use super::recording::ShapeInfo;
use super::world::ArmWorld;
use super::{ArmDynamicsKind, JointTrajectory, NUM_JOINTS, TballConfig, TballError};

/// The simulated T-ball task of paper Section 5.2 (docs/definition.md §5).
///
/// Built once from a URDF; every episode clones a prebuilt template world, so episodes are
/// independent, deterministic and can run in parallel (`TballSim` is `Send + Sync`).
///
/// # Model
/// * The arm is a rapier multibody (reduced coordinates) with a fixed root; contacts between
///   its own links are disabled. With [`ArmDynamicsKind::Native`] (the default) our own f64
///   dynamics of the chain (`src/tball/dynamics.rs`, rapier's time stepping) move it until the
///   bat enters the contact window around the ball; from that physics step on rapier's
///   multibody does, started from our state, until the ball's velocity has been measured;
///   then our dynamics again (the ball out of the physics) to the end of the swing. Outside
///   the window nothing can touch the arm, so the hand-over changes only the integrator's
///   rounding and its linearised Coriolis term (BENCHMARKS §3.3 measures the difference).
///   The links feel gravity in both.
/// * Limits (`src/tball/stepper.rs`), the URDF's as physics: the controller's whole torque,
///   gravity compensation included, is clamped to `<limit effort>`; after each physics step
///   a joint faster than `<limit velocity>` is slowed to it (a velocity-limited drive) and a
///   joint past `<limit lower/upper>` is put back on it, its velocity into the stop removed
///   (a hard stop; rapier's limit constraints also act within its steps). The same model
///   as the skill runner's (`crate::chain`).
/// * Tracking controller (explicit, recomputed every physics step from the measured state):
///   `tau = clamp(M(q) (ff qdd_d + Kp (q_d - q) + Kd (qd_d - qd)) + g(q), ±effort)` with
///   `M(q)` the joint-space inertia matrix and `g(q)` the gravity torques of the URDF model
///   (our composite-rigid-body and Newton–Euler computations),
///   `Kp = omega^2`, `Kd = 2 zeta omega` ([`super::ControllerGains`]) and `ff` the fraction of
///   the desired acceleration fed forward. Coriolis and centrifugal terms are not
///   compensated. Applied as equal and opposite torques on the joint's two links.
/// * Desired values between policy samples are linearly interpolated (q, qd and qdd).
/// * Ball: sphere with CCD, resting on a static tee post that collides with the ball only
///   (settled there once when the simulation is built, then kept out of the physics until
///   the bat enters the contact window).
/// * The episode runs `episode_duration`; the ball's velocity is measured `release_delay`
///   after the last contact with the arm, and p_x follows from [`super::ballistic_landing_x`].
///   A swing whose simulation diverges (a non-finite state) anywhere in it is a miss
///   ([`super::Episode::diverged_at`]).
pub struct TballSim {
    pub(super) config: TballConfig,
    pub(super) model: ArmModel,
    design: SwingDesign,
    pub(super) initial_q: [f64; NUM_JOINTS],
    nominal_inertia: [f64; NUM_JOINTS],
    /// The rapier template world every episode clones.
    pub(super) world: ArmWorld,
    urdf: String,
    urdf_path: Option<PathBuf>,
    /// Our dynamics of the chain (its gravity torques feed the controller).
    dynamics: ArmDynamics,
    /// Whether every link of the multibody is on the chain (then our dynamics can move
    /// the arm).
    chain_complete: bool,
    /// Per link (order of [`TballSim::link_names`]): its index among
    /// [`ArmModel::link_poses`].
    pub(super) chain_index: Vec<usize>,
}

/// The demonstration swing of `sim` at its policy step (see [`SwingDesign`] for how it is
/// made). Starts and ends at rest; the contact happens at `t_rest + t_down` = 0.7 s.
pub fn demonstration_swing(sim: &TballSim) -> JointTrajectory {
    sim.demo_design().trajectory(sim.config().policy_dt)
}

impl TballSim {
    /// Builds the simulation from a URDF file.
    pub fn from_urdf_file(path: &Path, config: TballConfig) -> Result<Self, TballError> {
        let text = std::fs::read_to_string(path).map_err(|source| TballError::UrdfIo {
            path: path.display().to_string(),
            source,
        })?;
        let mut sim = Self::from_urdf_str(&text, config)?;
        sim.urdf_path = Some(path.to_path_buf());
        Ok(sim)
    }

    /// Builds the simulation from URDF text.
    pub fn from_urdf_str(urdf: &str, config: TballConfig) -> Result<Self, TballError> {
        Self::with_demo_params(urdf, config, &DemoParams::default())
    }

    /// Builds the simulation from URDF text, with a custom demonstration design: reads the
    /// arm's model, designs the demonstration, builds the rapier world
    /// (`ArmWorld::build`) and our dynamics of the chain.
    pub fn with_demo_params(
        urdf: &str,
        config: TballConfig,
        demo: &DemoParams,
    ) -> Result<Self, TballError> {
        config.validate()?;
        let robot = urdf_rs::read_from_string(urdf).map_err(|e| TballError::UrdfMalformed {
            message: e.to_string(),
        })?;
        super::validate::check_urdf_values(&robot)?;
        let model = ArmModel::from_robot(&robot)?;
        let design = SwingDesign::design(&model, &config, demo)?;
        let initial_q = config.initial_configuration.unwrap_or(design.start);
        check_initial_configuration(&model, &initial_q)?;
        let world = ArmWorld::build(&robot, &model, &config, &initial_q)?;
        let m0 = model.mass_matrix(&initial_q);
        let nominal_inertia: [f64; NUM_JOINTS] = std::array::from_fn(|j| m0[(j, j)]);
        // Our dynamics cover the multibody only if every one of its links is on the chain
        // from the root to the bat (the chain is all the model knows).
        let chain_index: Vec<usize> = world
            .link_names
            .iter()
            .filter_map(|n| model.link_names.iter().position(|c| c == n))
            .collect();
        let chain_complete = chain_index.len() == world.link_names.len();
        let dynamics = ArmDynamics::new(
            model.clone(),
            config.joint_damping,
            config.physics_dt,
            config.solver_iterations,
        );
        Ok(Self {
            config,
            model,
            design,
            initial_q,
            nominal_inertia,
            world,
            urdf: urdf.to_string(),
            urdf_path: None,
            dynamics,
            chain_complete,
            chain_index,
        })
    }

    /// Our dynamics, if they move the arm in this configuration.
    pub(super) fn native_dynamics(&self) -> Option<&ArmDynamics> {
        match self.config.arm_dynamics {
            ArmDynamicsKind::Native if self.chain_complete => Some(&self.dynamics),
            _ => None,
        }
    }

    /// Our dynamics of the chain, whoever moves the arm (for the controller's gravity
    /// compensation).
    pub(super) fn chain_dynamics(&self) -> &ArmDynamics {
        &self.dynamics
    }

    /// The configuration (validated).
    pub fn config(&self) -> &TballConfig {
        &self.config
    }

    /// The bat link (the URDF link whose name holds `bat`).
    pub fn bat_link(&self) -> &str {
        &self.model.bat_link
    }

    /// Names of the 7 revolute joints, shoulder to wrist.
    pub fn joint_names(&self) -> &[String] {
        &self.model.joint_names
    }

    /// (lower, upper) limits of the 7 joints (rad).
    pub fn joint_limits(&self) -> &[(f64, f64)] {
        &self.model.limits
    }

    /// Effort limits of the 7 joints (N m).
    pub fn effort_limits(&self) -> &[f64] {
        &self.model.efforts
    }

    /// Diagonal of the joint-space inertia matrix at the initial configuration (kg m^2).
    pub fn nominal_inertia(&self) -> [f64; NUM_JOINTS] {
        self.nominal_inertia
    }

    /// Per joint, the viscous damping (N m s / rad) and armature (kg m^2) of rapier's
    /// multibody as the simulation set them (read back from the multibody itself).
    pub fn joint_damping_and_armature(&self) -> ([f64; NUM_JOINTS], [f64; NUM_JOINTS]) {
        self.world.damping_and_armature()
    }

    /// Joint angles at the start of every episode (at rest).
    pub fn initial_configuration(&self) -> [f64; NUM_JOINTS] {
        self.initial_q
    }

    /// The design of the demonstration swing (key poses and timing).
    pub fn demo_design(&self) -> &SwingDesign {
        &self.design
    }

    /// Names of all links (as in [`super::Recording::link_names`]).
    pub fn link_names(&self) -> &[String] {
        &self.world.link_names
    }

    /// Per link (order of [`TballSim::link_names`]): the parent link in the URDF tree
    /// (`None` for the root).
    pub fn link_parents(&self) -> &[Option<String>] {
        &self.world.link_parents
    }

    /// The URDF text the simulation was built from.
    pub fn urdf(&self) -> &str {
        &self.urdf
    }

    /// The URDF file, if built by [`TballSim::from_urdf_file`].
    pub fn urdf_path(&self) -> Option<&Path> {
        self.urdf_path.as_deref()
    }

    /// Records `path` as where the URDF text came from (for a simulation built with
    /// [`TballSim::from_urdf_str`] from text the caller read itself, e.g. from a pipe).
    pub fn with_urdf_path(mut self, path: &Path) -> Self {
        self.urdf_path = Some(path.to_path_buf());
        self
    }

    /// Drawable primitives of the scene.
    pub fn shapes(&self) -> &[ShapeInfo] {
        &self.world.shapes
    }

    /// World position of the bat's sweet spot and the bat axis for joint angles `q`
    /// (our forward kinematics).
    pub fn sweet_spot(&self, q: &[f64; NUM_JOINTS]) -> ([f64; 3], [f64; 3]) {
        let (p, a) = self.model.bat_point(q, self.config.sweet_spot_from_tip);
        ([p.x, p.y, p.z], [a.x, a.y, a.z])
    }
}

/// Checks that the episodes' initial configuration is within the joint limits.
fn check_initial_configuration(
    model: &ArmModel,
    initial_q: &[f64; NUM_JOINTS],
) -> Result<(), TballError> {
    for (j, (&q, &(lo, hi))) in initial_q.iter().zip(&model.limits).enumerate() {
        if q < lo || q > hi {
            return Err(TballError::InvalidConfig {
                name: "initial_configuration",
                value: q,
                reason: if j == 0 {
                    "joint 0 outside its limits"
                } else {
                    "a joint is outside its limits"
                },
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tball::ARM7_URDF;
    use crate::tball::recording::Pose as RecPose;

    /// The recording of a native step draws the links where rapier's bodies would be: our
    /// forward kinematics and rapier's poses of the template agree (f32 rounding).
    #[test]
    fn native_link_poses_are_rapiers() {
        let sim = TballSim::from_urdf_str(ARM7_URDF, TballConfig::default()).unwrap();
        let chain = sim.model.link_poses(&sim.initial_q);
        for (i, &h) in sim.world.link_bodies.iter().enumerate() {
            let ours = RecPose::from_isometry(&chain[sim.chain_index[i]]);
            let theirs = RecPose::from_rapier(sim.world.bodies[h].position());
            for k in 0..3 {
                assert!((ours.translation[k] - theirs.translation[k]).abs() < 1e-5);
            }
            let dot: f64 = (0..4).map(|k| ours.rotation[k] * theirs.rotation[k]).sum();
            assert!(dot.abs() > 1.0 - 1e-6, "link {i}: {ours:?} {theirs:?}");
        }
    }

    #[test]
    fn the_native_arm_needs_a_finite_contact_window() {
        let config = TballConfig {
            contact_window: f64::INFINITY,
            ..TballConfig::default()
        };
        assert!(matches!(
            TballSim::from_urdf_str(ARM7_URDF, config),
            Err(TballError::InvalidConfig {
                name: "contact_window",
                ..
            })
        ));
    }
}
