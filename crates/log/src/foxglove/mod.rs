//! Foxglove scene messages (JSON encoding) for the T-ball swing (Section 5.2).
//!
//! Serde structs whose JSON matches the official Foxglove schemas
//! (<https://github.com/foxglove/foxglove-sdk/tree/main/schemas/jsonschema>)
//! `foxglove.FrameTransform`, `foxglove.FrameTransforms`,
//! `foxglove.SceneUpdate`, `foxglove.JointState` and `foxglove.JointStates`,
//! logged under those exact names with the official schemas ([`schemas`];
//! Foxglove's panels recognise the messages by schema name). Optional fields
//! we never send (`message_id`, `lineage`, models' data) are left out.
//! Geometry from the single-precision physics is written as shortest `f32`
//! decimals (see [`geometry`]).
//!
//! A typical scene ([`swing`]): one [`FrameTransforms`] per time step with the
//! URDF tree `world → base_link → shoulder_yaw_link → … → bat_link` (each link
//! relative to its parent link, and `world → ball`), a [`SceneUpdate`] at the
//! start with one `frame_locked` [`SceneEntity`] per collision shape (in its
//! link's frame) and the ball (a sphere), so the primitives follow their
//! frames as the transforms play back, and [`JointStates`] per time step.
//!
//! # Example
//!
//! ```
//! use motorskill_log::RunLog;
//! use motorskill_log::foxglove::{
//!     FrameTransforms, SceneUpdate, add_frame_transforms_channel, add_scene_update_channel,
//!     write_frame_transforms, write_scene_update,
//! };
//! let dir = tempfile::tempdir()?;
//! let mut log = RunLog::create(dir.path().join("scene.mcap"), &serde_json::json!({}), "0.1.0")?;
//! let tf = add_frame_transforms_channel(&mut log, "/tf")?;
//! let scene = add_scene_update_channel(&mut log, "/scene")?;
//! write_frame_transforms(&mut log, tf, &FrameTransforms { transforms: vec![] })?;
//! write_scene_update(&mut log, scene, &SceneUpdate { deletions: vec![], entities: vec![] })?;
//! log.finish()?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! # Layout
//!
//! * [`geometry`]: time stamps, vectors, quaternions, poses, colours and
//!   frame transforms;
//! * [`scene`]: scene entities and their primitives, scene updates;
//! * [`joints`]: joint states;
//! * [`schemas`]: the JSON schemas of the messages, under the official
//!   names;
//! * [`swing`]: a recorded T-ball swing written as such a scene (several
//!   swings as consecutive time ranges on the same topics);
//! * [`channels`]: adding the channels of these messages to a run log and
//!   writing them.

pub mod channels;
pub mod geometry;
pub mod joints;
pub mod scene;
pub mod schemas;
#[cfg(feature = "tball")]
pub mod swing;

#[cfg(test)]
mod tests;

pub use channels::{
    ROBOT_DESCRIPTION_SCHEMA, ROBOT_DESCRIPTION_TOPIC, RobotDescription,
    add_frame_transforms_channel, add_joint_states_channel, add_robot_description_channel,
    add_scene_update_channel, write_frame_transforms, write_joint_states, write_scene_update,
};
pub use geometry::{
    Color, Duration, FrameTransform, FrameTransforms, Point3, Pose, Quaternion, Timestamp, Vector3,
};
pub use joints::{JointState, JointStates};
pub use scene::{
    ArrowPrimitive, CubePrimitive, CylinderPrimitive, DeletionType, KeyValuePair, LinePrimitive,
    LineType, SceneEntity, SceneEntityDeletion, SceneUpdate, SpherePrimitive, TextPrimitive,
};
#[cfg(feature = "tball")]
pub use swing::{SwingScene, write_swing_scene};
