//! MCAP run logs (`--log FILE`): writer and typed reader.
//!
//! A run log is an [MCAP](https://mcap.dev) file that Foxglove opens directly.
//! It holds
//!
//! * one metadata record named [`METADATA_NAME`] (`"config"`) with the keys
//!   `"config"` (the resolved configuration as a JSON string) and `"version"`
//!   (the program version);
//! * JSON channels (schema encoding `jsonschema`, message encoding `json`):
//!   `/learning/iteration` ([`IterationRecord`]), `/learning/rollout`
//!   ([`RolloutRecord`]), `/trajectory` (one [`TrajectoryPoint`] per time step
//!   of a [`TrajectoryRecord`]) and `/joint_states` ([`JointStateRecord`]),
//!   plus any channel added with [`RunLog::add_channel`] (for example the
//!   Foxglove scene of [`foxglove`]).
//!
//! # Runs
//!
//! One log can hold several learning runs (say, one per estimator and seed).
//! Every `*_in` method takes a run name; the run's topics are the standard
//! topics prefixed with `/<run>`, e.g. run `spline/reach/enac` logs its
//! iterations on `/spline/reach/enac/learning/iteration`. The empty run name
//! `""` (used by the methods without `_in`) means the plain topics.
//! [`read_log`] groups the records back by run name.
//!
//! # Simulated clock
//!
//! Log times are not wall-clock times, so that Foxglove's plot panel draws the
//! learning curves directly against its time axis:
//!
//! * `/learning/iteration` and `/learning/rollout`: `log_time = iteration × 1 s`
//!   (uniform, always increasing). The rollouts used so far are the field
//!   `rollouts`; plot against it with Foxglove's "message path" x axis.
//! * `/trajectory` and `/joint_states`: the movement's own time `t`
//!   (seconds from the start of the movement).
//!
//! Both clocks start at 0, so the movement overlaps the first iterations on
//! Foxglove's timeline; the channels are separate, so the plots do not mix.
//!
//! # Robustness
//!
//! [`RunLog::create`] writes into a hidden temporary file in the target's
//! directory and [`RunLog::finish`] renames it into place, so the target is
//! always either absent or a complete MCAP file. Dropping a [`RunLog`] without
//! calling `finish` (an error return, a panic, Ctrl-C handled by a flag) still
//! finishes and renames the file on a best-effort basis, keeping what was
//! logged. A path that cannot be written fails at creation, before any
//! learning, and leaves no file behind.
//!
//! Non-finite numbers are written as JSON `null` (serde_json's behaviour) and
//! read back as NaN.
//!
//! # Example
//!
//! ```ignore
//! let mut log = RunLog::create(path, &config_json, env!("CARGO_PKG_VERSION"))?;
//! log.log_iteration(&record)?;
//! log.log_rollout_returns(record.iteration, &returns)?;
//! log.log_trajectory(&trajectory)?;
//! log.finish()?;
//! let contents = read_log(path)?;
//! ```
//!
//! # Layout
//!
//! * [`records`]: the message types of the standard channels and their JSON
//!   schemas;
//! * [`writer`]: [`RunLog`], the writer;
//! * [`reader`]: [`read_log`] and what it returns;
//! * [`observer`]: [`LogObserver`], which logs every update of a learning
//!   loop;
//! * [`foxglove`]: Foxglove schemas and the 3-D scene of the T-ball swing.

use std::path::PathBuf;

use serde::Serialize;
use serde_json::Value;

pub mod foxglove;
pub mod observer;
pub mod reader;
pub mod records;
pub mod writer;

#[cfg(test)]
mod tests;

pub use observer::LogObserver;
pub use reader::{LogContents, RunContents, read_log};
pub use records::{
    IterationRecord, JointStateRecord, RolloutRecord, TrajectoryPoint, TrajectoryRecord,
};
pub use writer::RunLog;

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
const NS_PER_S: u64 = 1_000_000_000;

/// Errors of writing or reading a run log.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LogError {
    /// The log file cannot be created (directory missing or not writable, or
    /// the path is a directory).
    #[error("cannot create log file {}: {reason}", path.display())]
    Create {
        /// The requested log path.
        path: PathBuf,
        /// Why it failed.
        reason: String,
    },
    /// Writing to the log failed.
    #[error("cannot write log file {}: {reason}", path.display())]
    Write {
        /// The log path.
        path: PathBuf,
        /// Why it failed.
        reason: String,
    },
    /// A message could not be encoded as JSON.
    #[error("cannot encode a message for topic {topic}: {reason}")]
    Encode {
        /// The channel's topic.
        topic: String,
        /// The serde_json error.
        reason: String,
    },
    /// The log was already finished (or failed) and accepts no more writes.
    #[error("log file {} is already finished", path.display())]
    Finished {
        /// The log path.
        path: PathBuf,
    },
    /// A channel id that this log did not hand out.
    #[error("unknown channel id {id}")]
    UnknownChannel {
        /// The raw id.
        id: u16,
    },
    /// The log file cannot be read or is not a valid MCAP file.
    #[error("cannot read log file {}: {reason}", path.display())]
    Read {
        /// The log path.
        path: PathBuf,
        /// Why it failed.
        reason: String,
    },
    /// A record in the log does not have the expected shape.
    #[error("bad record in log file {} (topic {topic}): {reason}", path.display())]
    BadRecord {
        /// The log path.
        path: PathBuf,
        /// The topic (or metadata name) of the record.
        topic: String,
        /// Why it failed.
        reason: String,
    },
}

/// Handle of a channel in a [`RunLog`] (a small `Copy` newtype of the MCAP
/// channel id).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct ChannelId(u16);

/// A message type with a JSON schema, for [`RunLog::add_channel_for`].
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
