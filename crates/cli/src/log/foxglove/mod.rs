//! Foxglove scene messages (JSON encoding) for the T-ball swing (Section 5.2).
//!
//! Serde structs whose JSON matches the official Foxglove schemas
//! (<https://github.com/foxglove/foxglove-sdk/tree/main/schemas/jsonschema>)
//! `foxglove.FrameTransform`, `foxglove.FrameTransforms` and
//! `foxglove.SceneUpdate`, with JSON schemas under those exact names (Foxglove's
//! 3D panel recognises the messages by schema name). The schemas are written
//! here from the official field lists; optional fields we never send
//! (`message_id`, `lineage`, models' data) are left out.
//!
//! A typical scene: one [`FrameTransforms`] per time step with the chain
//! `world → link1 → … → link7` (and `world → ball`), and a [`SceneUpdate`]
//! logged once at time 0 with one `frame_locked` [`SceneEntity`] per link
//! (a cylinder or cube in the link's frame) and the ball (a sphere), so the
//! primitives follow their frames as the transforms play back.
//!
//! # Example
//!
//! ```
//! use motorskill_cli::log::RunLog;
//! use motorskill_cli::log::foxglove::{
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
//! * [`schemas`]: the JSON schemas of the messages, under the official
//!   names;
//! * [`swing`]: a recorded T-ball swing written as such a scene;
//! * [`channels`]: adding the channels of these messages to a run log and
//!   writing them.

pub mod channels;
pub mod geometry;
pub mod scene;
pub mod schemas;
pub mod swing;

#[cfg(test)]
mod tests;

pub use channels::{
    add_frame_transforms_channel, add_scene_update_channel, write_frame_transforms,
    write_scene_update,
};
pub use geometry::{
    Color, Duration, FrameTransform, FrameTransforms, Point3, Pose, Quaternion, Timestamp, Vector3,
};
pub use scene::{
    ArrowPrimitive, CubePrimitive, CylinderPrimitive, DeletionType, KeyValuePair, LinePrimitive,
    LineType, SceneEntity, SceneEntityDeletion, SceneUpdate, SpherePrimitive, TextPrimitive,
};
pub use swing::write_swing_scene;
