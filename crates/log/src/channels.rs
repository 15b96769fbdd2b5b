//! The layout of a run log: the metadata record's name and keys, the
//! encodings, the standard topics, the simulated clocks (learning and
//! movement, see "Time layout" in the [`log`](super) module), channel handles and
//! the [`LogMessage`] trait of typed channels.

use serde::Serialize;
use serde_json::Value;

/// Name of the metadata record describing the run: configuration, version,
/// revision, command line, start time and threads.
pub const METADATA_NAME: &str = "config";
/// Metadata key of the resolved configuration (a JSON string).
pub const METADATA_CONFIG_KEY: &str = "config";
/// Metadata key of the program version.
pub const METADATA_VERSION_KEY: &str = "version";
/// Metadata key of the git revision the program was built from
/// ([`PROGRAM_REVISION`]).
pub const METADATA_REVISION_KEY: &str = "revision";
/// Metadata key of the command line (the process's arguments as a JSON array
/// of strings, program name first).
pub const METADATA_COMMAND_LINE_KEY: &str = "command_line";
/// Metadata key of the wall-clock time the log was created, UTC, RFC 3339
/// (e.g. `2026-05-01T12:34:56Z`).
pub const METADATA_START_TIME_KEY: &str = "start_time";
/// Metadata key of the number of worker threads (rayon's global pool).
pub const METADATA_THREADS_KEY: &str = "threads";
/// Name of the metadata record holding the run's results, written when the
/// log is finished (also after an interruption) if the command set them.
pub const RESULTS_METADATA_NAME: &str = "results";
/// Metadata key of the results (a JSON string: the command's JSON summary).
pub const METADATA_RESULTS_KEY: &str = "results";
/// Metadata key of the wall-clock time the log was finished, UTC, RFC 3339.
pub const METADATA_END_TIME_KEY: &str = "end_time";
/// The git revision of the build: `git rev-parse --short=12 HEAD`, with
/// `-dirty` for a tree with changes, `unknown` without git (set by the
/// crate's build script).
pub const PROGRAM_REVISION: &str = env!("MOTORSKILL_REVISION");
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

/// Period of the learning clock: iteration `m` is logged at `m × 1 s`
/// (`/learning/iteration`, `/learning/rollout`, and the medians of a compare
/// log).
pub const ITERATION_PERIOD_NS: u64 = NS_PER_S;
/// Gap between the last learning record and the start of the movement
/// clock: the movements of a log start 2 s after its last iteration, so one
/// empty second separates the two on Foxglove's timeline.
pub const MOVEMENT_GAP_NS: u64 = 2 * NS_PER_S;

/// Log time of iteration `iteration` on the learning clock.
pub fn iteration_time_ns(iteration: u64) -> u64 {
    iteration.saturating_mul(ITERATION_PERIOD_NS)
}

/// Start of the movement clock of a log whose last learning record is at
/// `last_learning_ns` (`None`: a log without learning records, whose
/// movements start at 0).
pub fn movement_start_ns(last_learning_ns: Option<u64>) -> u64 {
    last_learning_ns.map_or(0, |t| t.saturating_add(MOVEMENT_GAP_NS))
}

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
