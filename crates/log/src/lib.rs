//! MCAP run logs (`--log FILE`): writer and typed reader.
//!
//! A run log is an [MCAP](https://mcap.dev) file that Foxglove opens directly.
//! It holds
//!
//! * one metadata record named [`METADATA_NAME`] (`"config"`), written at
//!   creation, with the keys `"config"` (the resolved configuration as a
//!   JSON string), `"version"` (the program version), `"revision"` (the git
//!   commit of the build, [`PROGRAM_REVISION`]), `"command_line"` (the
//!   process's arguments as a JSON array), `"start_time"` (UTC, RFC 3339)
//!   and `"threads"` (worker threads);
//! * one metadata record named [`RESULTS_METADATA_NAME`] (`"results"`),
//!   written when the log is finished if the command set results
//!   ([`RunLog::set_results`]; also after Ctrl-C), with the keys
//!   `"results"` (the command's JSON summary) and `"end_time"`;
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
//! # Time layout
//!
//! Log times are not wall-clock times but two simulated clocks, one after the
//! other, so that Foxglove's plot panel draws the learning curves directly
//! against its time axis and the movements play after them:
//!
//! * the learning clock, from 0: `/learning/iteration` and
//!   `/learning/rollout` (and the medians of a compare log) at
//!   `log_time = iteration × 1 s` ([`channels::iteration_time_ns`]; uniform,
//!   always increasing). The rollouts used so far are the field `rollouts`;
//!   plot against it with Foxglove's "message path" x axis.
//! * the movement clock, from 2 s after the last iteration
//!   ([`channels::MOVEMENT_GAP_NS`]): `/trajectory`, `/joint_states` and the
//!   3-D scene at `start + t`, `t` the movement's own time (seconds from the
//!   start of the movement; the field `t` of the messages keeps it). A run
//!   of M iterations (0 … M) thus spans 0 … M s of learning, then its 2 s
//!   movement at M + 2 … M + 4 s.
//!
//! The movement clock's start is fixed when the first movement is written:
//! 2 s after the latest learning record so far (0 in a log without any), or
//! earlier with [`RunLog::set_movement_start_after`] by a writer that knows
//! its last iteration up front. [`RunLog::movement_time_ns`] gives a log
//! time on it (also for the time stamps inside Foxglove messages),
//! [`RunLog::log_trajectories_in`] writes several movements interleaved.
//! Writers keep the file in log-time order (every learning record, then the
//! movements), so Foxglove seeks by reading only the chunks of the time it
//! shows.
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
//! The JSON schemas follow the rules of Foxglove's parser (one `type` string
//! per field, `properties` on every object, no maps; see [`records`]), and
//! the `foxglove.*` schemas are the official ones, vendored
//! ([`foxglove::schemas`]). A number that is not finite is left out of its
//! message (an array with one, the whole array) and read back as NaN (an
//! empty array); `null`s of older logs read back as NaN too.
//!
//! # Example
//!
//! ```
//! use motorskill_log::{IterationRecord, RunLog, TrajectoryRecord, read_log};
//! let dir = tempfile::tempdir()?;
//! let path = dir.path().join("run.mcap");
//! let mut log = RunLog::create(&path, &serde_json::json!({ "command": "example" }), "0.1.0")?;
//! let record = IterationRecord { iteration: 0, rollouts: 0, steps: 201, noise_free_return: -1.5,
//!     gap: 1.0, gradient_norm: 0.0, step_size: 0.0, theta: vec![0.0; 10], extras: Default::default() };
//! log.log_iteration(&record)?;
//! log.log_rollout_returns(record.iteration, &[-1.6, -1.4])?;
//! log.log_trajectory(&TrajectoryRecord { t: vec![0.0, 0.01], q: vec![0.0; 2], qd: vec![0.0; 2], qdd: vec![0.0; 2] })?;
//! log.finish()?;
//! let contents = read_log(&path)?;
//! assert_eq!(contents.runs[""].iterations.len(), 1);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! # Layout
//!
//! * [`channels`]: metadata names, encodings, topics, the simulated clock,
//!   channel handles and the [`LogMessage`] trait;
//! * [`error`]: the errors of a run log, [`LogError`];
//! * [`records`]: the message types of the standard channels and their JSON
//!   schemas;
//! * [`writer`]: [`RunLog`], the writer;
//! * [`reader`]: [`read_log`] and what it returns;
//! * [`observer`]: [`LogObserver`], which logs every update of a learning
//!   loop;
//! * [`foxglove`]: Foxglove schemas and the 3-D scene of the T-ball swing.

#![warn(missing_docs)]

pub mod channels;
pub mod error;
pub mod foxglove;
mod metadata;
pub mod observer;
pub mod reader;
pub mod records;
pub mod writer;

#[cfg(test)]
mod tests;

pub use channels::{
    ChannelId, ITERATION_TOPIC, JOINT_STATES_TOPIC, LogMessage, MESSAGE_ENCODING,
    METADATA_COMMAND_LINE_KEY, METADATA_CONFIG_KEY, METADATA_END_TIME_KEY, METADATA_NAME,
    METADATA_RESULTS_KEY, METADATA_REVISION_KEY, METADATA_START_TIME_KEY, METADATA_THREADS_KEY,
    METADATA_VERSION_KEY, PROGRAM_REVISION, RESULTS_METADATA_NAME, ROLLOUT_TOPIC, SCHEMA_ENCODING,
    TRAJECTORY_TOPIC, seconds_to_ns,
};
pub use error::LogError;
pub use observer::LogObserver;
pub use reader::{LogContents, RunContents, read_log};
pub use records::{
    IterationRecord, JointStateRecord, RolloutRecord, TrajectoryPoint, TrajectoryRecord,
};
pub use writer::RunLog;
