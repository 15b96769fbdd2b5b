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
//! ```
//! use motorskill_cli::log::{IterationRecord, RunLog, TrajectoryRecord, read_log};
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

pub mod channels;
pub mod error;
pub mod foxglove;
pub mod observer;
pub mod reader;
pub mod records;
pub mod writer;

#[cfg(test)]
mod tests;

pub use channels::{
    ChannelId, ITERATION_TOPIC, JOINT_STATES_TOPIC, LogMessage, MESSAGE_ENCODING,
    METADATA_CONFIG_KEY, METADATA_NAME, METADATA_VERSION_KEY, ROLLOUT_TOPIC, SCHEMA_ENCODING,
    TRAJECTORY_TOPIC, seconds_to_ns,
};
pub use error::LogError;
pub use observer::LogObserver;
pub use reader::{LogContents, RunContents, read_log};
pub use records::{
    IterationRecord, JointStateRecord, RolloutRecord, TrajectoryPoint, TrajectoryRecord,
};
pub use writer::RunLog;
