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
mod contact;
mod controller;
mod demo;
mod dynamics;
mod episode;
mod error;
mod kinematics;
mod mass;
mod motion;
mod recording;
mod sim;
mod stepper;
mod trajectory;
mod validate;
mod world;

pub use ballistics::{FlightPoint, ballistic_flight, ballistic_landing_time, ballistic_landing_x};
pub use config::{
    ArmDynamicsKind, BallParams, ControllerGains, MAX_PHYSICS_DT, MAX_POLICY_DT, MIN_PHYSICS_DT,
    TballConfig,
};
pub use contact::ContactInfo;
pub use demo::{DemoParams, SwingDesign};
pub use episode::{Episode, EpisodeOptions};
pub use error::TballError;
pub use motion::{ArmMotion, ArmTrajectory};
pub use recording::{Pose, Recording, ShapeInfo, ShapeKind};
pub use sim::{TballSim, demonstration_swing};
pub use trajectory::JointTrajectory;
pub use validate::{MAX_JOINT_LIMIT, MAX_LENGTH};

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
    fn recording_covers_the_episode_the_tree_and_the_flight() {
        let sim = TballSim::from_urdf_str(ARM7_URDF, TballConfig::default()).unwrap();
        let demo = demonstration_swing(&sim);
        let options = EpisodeOptions {
            record: true,
            ..Default::default()
        };
        let ep = sim.episode_with(&demo, &options).unwrap();
        let rec = ep.recording.as_ref().unwrap();
        let cfg = sim.config();
        let end = *rec.times.last().unwrap();
        assert!(
            (end - cfg.episode_duration).abs() < 1e-9,
            "frames end at {end}"
        );
        assert_eq!(rec.joint_names, sim.joint_names());
        assert_eq!(rec.joint_velocities.len(), rec.times.len());
        assert_eq!(rec.desired_velocities.len(), rec.times.len());
        let parent = |link: &str| {
            let k = rec.link_names.iter().position(|n| n == link).unwrap();
            rec.link_parents[k].clone()
        };
        assert_eq!(parent("base_link"), None);
        assert_eq!(parent("shoulder_yaw_link").as_deref(), Some("base_link"));
        assert_eq!(parent("bat_link").as_deref(), Some("hand_link"));
        assert!(ep.hit);
        let first = rec.flight.first().unwrap();
        let last = rec.flight.last().unwrap();
        assert_eq!(Some(first.t), ep.release_time);
        assert_eq!(Some(first.position), ep.release_position);
        assert_eq!(last.position[2], cfg.ground_z);
        assert!((last.position[0] - cfg.tee_position[0] - ep.distance).abs() < 1e-12);
        // Same distance as an episode that stops at the release.
        let short = sim.episode(&demo, false).unwrap();
        assert_eq!(short.distance, ep.distance);
        assert_eq!(sim.urdf(), ARM7_URDF);
        assert!(sim.urdf_path().is_none());
    }

    #[test]
    fn sim_is_send_and_sync() {
        fn check<T: Send + Sync>() {}
        check::<TballSim>();
    }
}
