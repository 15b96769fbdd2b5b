//! Recorded episodes for 3-D drawing.

use serde::{Deserialize, Serialize};

use super::NUM_JOINTS;
use super::ballistics::FlightPoint;

/// A rigid pose in the world frame: translation (m) and unit quaternion (x, y, z, w).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// Translation (m).
    pub translation: [f64; 3],
    /// Rotation as a unit quaternion (x, y, z, w).
    pub rotation: [f64; 4],
}

impl Pose {
    /// The identity pose.
    pub const IDENTITY: Pose = Pose {
        translation: [0.0; 3],
        rotation: [0.0, 0.0, 0.0, 1.0],
    };

    pub(crate) fn from_rapier(p: &rapier3d::math::Pose) -> Self {
        let t = p.translation;
        let r = p.rotation;
        Self {
            translation: [t.x as f64, t.y as f64, t.z as f64],
            rotation: [r.x as f64, r.y as f64, r.z as f64, r.w as f64],
        }
    }

    pub(crate) fn from_isometry(p: &nalgebra::Isometry3<f64>) -> Self {
        let t = p.translation.vector;
        let r = p.rotation.into_inner().coords;
        Self {
            translation: [t.x, t.y, t.z],
            rotation: [r.x, r.y, r.z, r.w],
        }
    }
}

/// Primitive shape of a collider, in its own frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum ShapeKind {
    /// Box with the given half extents (m) along the shape frame's x, y, z.
    Box {
        /// Half extents (m).
        half_extents: [f64; 3],
    },
    /// Cylinder whose axis is the shape frame's **y** axis (rapier's convention).
    Cylinder {
        /// Radius (m).
        radius: f64,
        /// Half of the length (m).
        half_height: f64,
    },
    /// Sphere.
    Sphere {
        /// Radius (m).
        radius: f64,
    },
}

/// One drawable primitive: which body carries it, its shape, and its pose in the body frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ShapeInfo {
    /// Owner: a link name of the URDF (pose in [`Recording::link_poses`]), `"ball"` (pose in
    /// [`Recording::ball`]) or `"tee"` (static; `local_pose` is its world pose).
    pub owner: String,
    /// Primitive type and size.
    pub kind: ShapeKind,
    /// Pose of the shape in the owner's frame.
    pub local_pose: Pose,
}

/// Poses of everything at every policy step (every `policy_dt`) of an episode, and the
/// ball's ballistic flight after the hit.
///
/// A recorded episode runs the whole swing (wind-up, hit, follow-through: `episode_duration`),
/// whatever [`super::EpisodeOptions::stop_after_release`] says, so the frames cover
/// `0..=episode_duration`. [`Recording::flight`] continues the ball from the instant its
/// velocity was measured until it lands, along the parabola from which the episode's
/// distance p_x is computed.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Recording {
    /// Time of each frame (s).
    pub times: Vec<f64>,
    /// Names of the links, in the order of the inner vectors of `link_poses`.
    pub link_names: Vec<String>,
    /// Per link (order of `link_names`): the parent link of the URDF joint whose child it is,
    /// `None` for the root link (fixed in the world).
    pub link_parents: Vec<Option<String>>,
    /// Names of the actuated joints (URDF joint names), in the order of the joint arrays.
    pub joint_names: Vec<String>,
    /// Per frame, per link: world pose of the link frame.
    pub link_poses: Vec<Vec<Pose>>,
    /// Per frame: world pose of the ball (simulated, also after the release).
    pub ball: Vec<Pose>,
    /// Per frame: measured joint positions (rad).
    pub joint_positions: Vec<[f64; NUM_JOINTS]>,
    /// Per frame: measured joint velocities (rad/s).
    pub joint_velocities: Vec<[f64; NUM_JOINTS]>,
    /// Per frame: desired joint positions (rad).
    pub desired_positions: Vec<[f64; NUM_JOINTS]>,
    /// Per frame: desired joint velocities (rad/s).
    pub desired_velocities: Vec<[f64; NUM_JOINTS]>,
    /// The ball's ballistic flight ([`super::ballistic_flight`]): from the release (the
    /// instant of [`super::Episode::release_time`], where the velocity was measured) at every
    /// multiple of `policy_dt` until the landing point (`z = ground_z`,
    /// `x = tee x + ` [`super::Episode::distance`]). Empty if the ball was not hit.
    pub flight: Vec<FlightPoint>,
    /// Every drawable primitive of the scene.
    pub shapes: Vec<ShapeInfo>,
}
