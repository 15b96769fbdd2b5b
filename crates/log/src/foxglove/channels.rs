//! Foxglove channels of a run log: adding a `foxglove.FrameTransforms`,
//! `foxglove.SceneUpdate` or `foxglove.JointStates` channel and writing its
//! messages at their time stamps.

use super::geometry::FrameTransforms;
use super::joints::JointStates;
use super::scene::SceneUpdate;
use crate::channels::ChannelId;
use crate::error::LogError;
use crate::writer::RunLog;

/// Adds a `foxglove.FrameTransforms` channel on `topic` (e.g. `"/tf"`).
pub fn add_frame_transforms_channel(log: &mut RunLog, topic: &str) -> Result<ChannelId, LogError> {
    log.add_channel_for::<FrameTransforms>(topic)
}

/// Adds a `foxglove.SceneUpdate` channel on `topic` (e.g. `"/scene"`).
pub fn add_scene_update_channel(log: &mut RunLog, topic: &str) -> Result<ChannelId, LogError> {
    log.add_channel_for::<SceneUpdate>(topic)
}

/// Adds a `foxglove.JointStates` channel on `topic` (e.g. `"/joint_states"`).
pub fn add_joint_states_channel(log: &mut RunLog, topic: &str) -> Result<ChannelId, LogError> {
    log.add_channel_for::<JointStates>(topic)
}

/// Writes `states` on `channel`, logged at its timestamp.
pub fn write_joint_states(
    log: &mut RunLog,
    channel: ChannelId,
    states: &JointStates,
) -> Result<(), LogError> {
    log.write(channel, states.timestamp.as_nanos(), states)
}

/// Writes `transforms` on `channel`, logged at the earliest transform's
/// timestamp (0 if empty).
pub fn write_frame_transforms(
    log: &mut RunLog,
    channel: ChannelId,
    transforms: &FrameTransforms,
) -> Result<(), LogError> {
    let time = transforms
        .transforms
        .iter()
        .map(|t| t.timestamp.as_nanos())
        .min()
        .unwrap_or(0);
    log.write(channel, time, transforms)
}

/// Writes `update` on `channel`, logged at the earliest entity or deletion
/// timestamp (0 if empty).
pub fn write_scene_update(
    log: &mut RunLog,
    channel: ChannelId,
    update: &SceneUpdate,
) -> Result<(), LogError> {
    let time = update
        .entities
        .iter()
        .map(|e| e.timestamp.as_nanos())
        .chain(update.deletions.iter().map(|d| d.timestamp.as_nanos()))
        .min()
        .unwrap_or(0);
    log.write(channel, time, update)
}
