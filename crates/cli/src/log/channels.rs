//! The layout of a run log: the metadata record's name and keys, the
//! encodings, the standard topics, the simulated clock, channel handles and
//! the [`LogMessage`] trait of typed channels.

use serde::Serialize;
use serde_json::Value;

/// Name of the metadata record holding the configuration and version.
pub const METADATA_NAME: &str = "config";
/// Metadata key of the resolved configuration (a JSON string).
pub const METADATA_CONFIG_KEY: &str = "config";
/// Metadata key of the program version.
pub const METADATA_VERSION_KEY: &str = "version";
/// Schema encoding of every channel.
pub const SCHEMA_ENCODING: &str = "jsonschema";
/// Message encoding of every channel.
pub const MESSAGE_ENCODING: &str = "json";
/// Topic suffix of the per-iteration records.
pub const ITERATION_TOPIC: &str = "/learning/iteration";
/// Topic suffix of the per-rollout returns.
pub const ROLLOUT_TOPIC: &str = "/learning/rollout";
/// Topic suffix of the noise-free movement, one message per time step.
pub const TRAJECTORY_TOPIC: &str = "/trajectory";
/// Topic suffix of the multi-joint positions, one message per time step.
pub const JOINT_STATES_TOPIC: &str = "/joint_states";

/// Nanoseconds per second of the simulated clock.
pub(super) const NS_PER_S: u64 = 1_000_000_000;

/// Handle of a channel in a [`RunLog`](super::RunLog) (a small `Copy` newtype of the MCAP
/// channel id).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct ChannelId(pub(super) u16);

/// A message type with a JSON schema, for [`RunLog::add_channel_for`](super::RunLog::add_channel_for).
pub trait LogMessage: Serialize {
    /// Schema name (e.g. `"motorskill.IterationRecord"`,
    /// `"foxglove.FrameTransforms"`; Foxglove recognises its own by name).
    const SCHEMA_NAME: &'static str;
    /// The JSON schema (draft 2020-12 style) of the serialized message.
    fn json_schema() -> Value;
}

/// Converts seconds of the simulated clock to MCAP nanoseconds (negative and
/// NaN become 0, values beyond u64 saturate).
pub fn seconds_to_ns(seconds: f64) -> u64 {
    if seconds.is_nan() || seconds <= 0.0 {
        0
    } else {
        // `as` saturates for large finite values and +inf.
        (seconds * NS_PER_S as f64).round() as u64
    }
}
