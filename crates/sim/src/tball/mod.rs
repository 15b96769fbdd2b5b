//! The simulated T-ball task of paper Section 5.2 (docs/definition.md §5): a 7-DOF anthropomorphic arm
//! (`robots/arm7.urdf`) holding a bat, simulated with rapier, hits a ball off a tee.
//!
//! The motor primitives produce desired joint positions, velocities and accelerations at the
//! policy rate ([`JointTrajectory`]); [`TballSim::episode`] tracks them with a joint-space
//! controller in several physics substeps, detects the hit, measures the ball's velocity just
//! after it and returns p_x of Eq. 53, the ballistic landing distance along +x from the tee.
//!
//! # Example
//! ```no_run
//! use motorskill_sim::tball::{TballConfig, TballSim, demonstration_swing};
//! let sim = TballSim::from_urdf_file("robots/arm7.urdf".as_ref(), TballConfig::default())?;
//! let demo = demonstration_swing(&sim);
//! let ep = sim.episode(&demo, false)?;
//! println!("hit {} distance {:.2} m", ep.hit, ep.distance);
//! # Ok::<(), motorskill_sim::tball::TballError>(())
//! ```

mod ballistics;
mod config;
mod demo;
mod error;
mod kinematics;
mod recording;
mod sim;
mod trajectory;

pub use ballistics::ballistic_landing_x;
pub use config::{BallParams, ControllerGains, MAX_PHYSICS_DT, TballConfig};
pub use demo::{DemoParams, SwingDesign, demonstration_swing};
pub use error::TballError;
pub use recording::{Pose, Recording, ShapeInfo, ShapeKind};
pub use sim::{ContactInfo, Episode, EpisodeOptions, TballSim};
pub use trajectory::JointTrajectory;

/// Number of actuated joints of the arm (and of motor primitives).
pub const NUM_JOINTS: usize = 7;

/// Path of the arm's URDF relative to the workspace root.
pub const DEFAULT_URDF: &str = "robots/arm7.urdf";

/// The arm's URDF, embedded at compile time (same file as [`DEFAULT_URDF`]).
pub const ARM7_URDF: &str = include_str!("../../../../robots/arm7.urdf");

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sim_is_send_and_sync() {
        fn check<T: Send + Sync>() {}
        check::<TballSim>();
    }
}
