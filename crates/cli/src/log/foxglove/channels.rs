//! Foxglove channels of a run log: adding a `foxglove.FrameTransforms` or
//! `foxglove.SceneUpdate` channel and writing its messages at their time
//! stamps.

use super::geometry::FrameTransforms;
use super::scene::SceneUpdate;
use crate::log::channels::ChannelId;
use crate::log::error::LogError;
use crate::log::writer::RunLog;

/// Adds a `foxglove.FrameTransforms` channel on `topic` (e.g. `"/tf"`).
pub fn add_frame_transforms_channel(log: &mut RunLog, topic: &str) -> Result<ChannelId, LogError> {
    log.add_channel_for::<FrameTransforms>(topic)
}

/// Adds a `foxglove.SceneUpdate` channel on `topic` (e.g. `"/scene"`).
pub fn add_scene_update_channel(log: &mut RunLog, topic: &str) -> Result<ChannelId, LogError> {
    log.add_channel_for::<SceneUpdate>(topic)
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
