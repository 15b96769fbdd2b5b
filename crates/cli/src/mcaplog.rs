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
//!   Foxglove scene of [`crate::foxglove`]).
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

use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;
use serde::{Deserialize, Deserializer, Serialize};
use serde_json::{Value, json};
use tempfile::TempPath;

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

/// One learning iteration (one update of θ, Table 1), logged on
/// `/learning/iteration` at `log_time = iteration × 1 s`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IterationRecord {
    /// Iteration index m (0 = before the first update).
    pub iteration: u64,
    /// Rollouts used so far (cumulative, including this iteration's batch).
    pub rollouts: u64,
    /// Simulation steps used so far (cumulative).
    pub steps: u64,
    /// Noise-free return J(θ_m).
    #[serde(deserialize_with = "f64_or_nan")]
    pub noise_free_return: f64,
    /// Normalised gap (J(θ*) − J(θ_m)) / (J(θ*) − J(θ_0)) (SPEC 2.4); NaN when
    /// the optimum is unknown (T-ball).
    #[serde(deserialize_with = "f64_or_nan")]
    pub gap: f64,
    /// Euclidean norm of the estimated gradient.
    #[serde(deserialize_with = "f64_or_nan")]
    pub gradient_norm: f64,
    /// Step size used for the update (α or α_n of Eq. 35).
    #[serde(deserialize_with = "f64_or_nan")]
    pub step_size: f64,
    /// Parameters θ_m after this iteration's update.
    #[serde(deserialize_with = "vec_f64_or_nan")]
    pub theta: Vec<f64>,
    /// Further named scalars (e.g. `"distance"` for T-ball); may be empty.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub extras: BTreeMap<String, f64>,
}

/// Returns of one iteration's rollouts, logged on `/learning/rollout` at
/// `log_time = iteration × 1 s`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RolloutRecord {
    /// Iteration index m.
    pub iteration: u64,
    /// Return Σ_k a_k r_k of each rollout of the batch.
    #[serde(deserialize_with = "vec_f64_or_nan")]
    pub returns: Vec<f64>,
}

/// One time step of a movement, the message of `/trajectory`, logged at its
/// own time `t`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TrajectoryPoint {
    /// Time from the start of the movement, s.
    #[serde(deserialize_with = "f64_or_nan")]
    pub t: f64,
    /// Position q.
    #[serde(deserialize_with = "f64_or_nan")]
    pub q: f64,
    /// Velocity q̇.
    #[serde(deserialize_with = "f64_or_nan")]
    pub qd: f64,
    /// Acceleration q̈.
    #[serde(deserialize_with = "f64_or_nan")]
    pub qdd: f64,
}

/// A whole 1-DOF movement as parallel arrays (one entry per time step). It is
/// logged as one [`TrajectoryPoint`] message per step.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TrajectoryRecord {
    /// Times, s.
    pub t: Vec<f64>,
    /// Positions q.
    pub q: Vec<f64>,
    /// Velocities q̇.
    pub qd: Vec<f64>,
    /// Accelerations q̈.
    pub qdd: Vec<f64>,
}

/// Joint positions of a multi-joint arm at one time, the message of
/// `/joint_states`, logged at its own time `t`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JointStateRecord {
    /// Time from the start of the movement, s.
    #[serde(deserialize_with = "f64_or_nan")]
    pub t: f64,
    /// Joint angles, rad, in joint order.
    #[serde(deserialize_with = "vec_f64_or_nan")]
    pub positions: Vec<f64>,
}

fn nullable_number() -> Value {
    json!({ "type": ["number", "null"] })
}

fn nullable_number_array() -> Value {
    json!({ "type": "array", "items": { "type": ["number", "null"] } })
}

impl LogMessage for IterationRecord {
    const SCHEMA_NAME: &'static str = "motorskill.IterationRecord";
    fn json_schema() -> Value {
        json!({
            "title": Self::SCHEMA_NAME,
            "description": "One learning iteration (one update of theta)",
            "type": "object",
            "properties": {
                "iteration": { "type": "integer", "minimum": 0, "description": "Iteration index" },
                "rollouts": { "type": "integer", "minimum": 0, "description": "Rollouts used so far" },
                "steps": { "type": "integer", "minimum": 0, "description": "Simulation steps used so far" },
                "noise_free_return": nullable_number(),
                "gap": nullable_number(),
                "gradient_norm": nullable_number(),
                "step_size": nullable_number(),
                "theta": nullable_number_array(),
                "extras": { "type": "object", "additionalProperties": { "type": ["number", "null"] } }
            },
            "required": ["iteration", "rollouts", "steps", "noise_free_return", "gap",
                         "gradient_norm", "step_size", "theta"]
        })
    }
}

impl LogMessage for RolloutRecord {
    const SCHEMA_NAME: &'static str = "motorskill.RolloutRecord";
    fn json_schema() -> Value {
        json!({
            "title": Self::SCHEMA_NAME,
            "description": "Returns of one iteration's rollouts",
            "type": "object",
            "properties": {
                "iteration": { "type": "integer", "minimum": 0 },
                "returns": nullable_number_array()
            },
            "required": ["iteration", "returns"]
        })
    }
}

impl LogMessage for TrajectoryPoint {
    const SCHEMA_NAME: &'static str = "motorskill.TrajectoryPoint";
    fn json_schema() -> Value {
        json!({
            "title": Self::SCHEMA_NAME,
            "description": "One time step of a noise-free 1-DOF movement",
            "type": "object",
            "properties": {
                "t": nullable_number(),
                "q": nullable_number(),
                "qd": nullable_number(),
                "qdd": nullable_number()
            },
            "required": ["t", "q", "qd", "qdd"]
        })
    }
}

impl LogMessage for JointStateRecord {
    const SCHEMA_NAME: &'static str = "motorskill.JointStateRecord";
    fn json_schema() -> Value {
        json!({
            "title": Self::SCHEMA_NAME,
            "description": "Joint positions of the arm at one time",
            "type": "object",
            "properties": {
                "t": nullable_number(),
                "positions": nullable_number_array()
            },
            "required": ["t", "positions"]
        })
    }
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

/// Deserializes a number, reading `null` (a non-finite value on writing) as NaN.
fn f64_or_nan<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// Deserializes an array of numbers, reading `null` entries as NaN.
fn vec_f64_or_nan<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
    let v = Vec::<Option<f64>>::deserialize(d)?;
    Ok(v.into_iter().map(|x| x.unwrap_or(f64::NAN)).collect())
}

type McapWriter = mcap::Writer<BufWriter<File>>;

/// An open run log. See the [module documentation](self) for the layout.
///
/// Created by [`RunLog::create`]; finished by [`RunLog::finish`] or, best
/// effort, when dropped.
pub struct RunLog {
    /// `None` once finished (or after a failed finish).
    writer: Option<McapWriter>,
    /// The temporary file; removed on drop unless persisted.
    temp: Option<TempPath>,
    /// The final path.
    path: PathBuf,
    /// Topic → channel, for the built-in channels created lazily.
    topics: HashMap<String, ChannelId>,
    /// Topic of every channel handed out (for error messages).
    channel_topics: HashMap<u16, String>,
    /// Next sequence number per channel.
    sequences: HashMap<u16, u32>,
}

impl std::fmt::Debug for RunLog {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RunLog")
            .field("path", &self.path)
            .field("finished", &self.writer.is_none())
            .finish_non_exhaustive()
    }
}

impl RunLog {
    /// Creates a log at `path` and writes the metadata record
    /// ([`METADATA_NAME`]) with the configuration (as a JSON string) and the
    /// program version.
    ///
    /// The data go to a hidden temporary file in `path`'s directory; `path`
    /// itself appears only when the log is finished. Fails with
    /// [`LogError::Create`] (leaving no file) if the directory does not exist
    /// or is not writable, or if `path` is a directory.
    pub fn create(
        path: impl AsRef<Path>,
        config_json: &Value,
        program_version: &str,
    ) -> Result<Self, LogError> {
        let path = path.as_ref().to_path_buf();
        let create_err = |reason: String| LogError::Create {
            path: path.clone(),
            reason,
        };
        if path.is_dir() {
            return Err(create_err("the path is a directory".into()));
        }
        let file_name = path
            .file_name()
            .ok_or_else(|| create_err("the path has no file name".into()))?;
        let dir = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let mut builder = tempfile::Builder::new();
        let prefix = format!(".{}.", file_name.to_string_lossy());
        builder.prefix(&prefix).suffix(".tmp");
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            builder.permissions(std::fs::Permissions::from_mode(0o644));
        }
        let temp = builder
            .tempfile_in(&dir)
            .map_err(|e| create_err(e.to_string()))?;
        let (file, temp_path) = temp.into_parts();
        let options = mcap::WriteOptions::new()
            .library(format!("motorskill {program_version}"))
            .compression_threads(0);
        let writer = options
            .create(BufWriter::new(file))
            .map_err(|e| create_err(e.to_string()))?;
        let mut log = RunLog {
            writer: Some(writer),
            temp: Some(temp_path),
            path: path.clone(),
            topics: HashMap::new(),
            channel_topics: HashMap::new(),
            sequences: HashMap::new(),
        };
        let metadata = mcap::records::Metadata {
            name: METADATA_NAME.to_string(),
            metadata: BTreeMap::from([
                (METADATA_CONFIG_KEY.to_string(), config_json.to_string()),
                (
                    METADATA_VERSION_KEY.to_string(),
                    program_version.to_string(),
                ),
            ]),
        };
        let result = log.writer_mut()?.write_metadata(&metadata);
        if let Err(e) = result {
            // Dropping the TempPath removes the temporary file.
            log.writer = None;
            return Err(create_err(e.to_string()));
        }
        Ok(log)
    }

    /// The final path of the log.
    pub fn path(&self) -> &Path {
        &self.path
    }

    fn writer_mut(&mut self) -> Result<&mut McapWriter, LogError> {
        match self.writer.as_mut() {
            Some(w) => Ok(w),
            None => Err(LogError::Finished {
                path: self.path.clone(),
            }),
        }
    }

    fn write_err(&self, e: impl std::fmt::Display) -> LogError {
        LogError::Write {
            path: self.path.clone(),
            reason: e.to_string(),
        }
    }

    /// Adds a JSON channel on `topic` with a JSON schema (`schema_json` is the
    /// schema text). Adding the same topic and schema twice returns the same
    /// channel.
    pub fn add_channel(
        &mut self,
        topic: &str,
        schema_name: &str,
        schema_json: &str,
    ) -> Result<ChannelId, LogError> {
        let writer = self.writer_mut()?;
        let ids = writer
            .add_schema(schema_name, SCHEMA_ENCODING, schema_json.as_bytes())
            .and_then(|schema| {
                writer.add_channel(schema, topic, MESSAGE_ENCODING, &BTreeMap::new())
            });
        let id = ids.map_err(|e| self.write_err(e))?;
        self.channel_topics.insert(id, topic.to_string());
        Ok(ChannelId(id))
    }

    /// Adds a JSON channel on `topic` for the message type `T`, with `T`'s
    /// schema name and JSON schema.
    pub fn add_channel_for<T: LogMessage>(&mut self, topic: &str) -> Result<ChannelId, LogError> {
        let schema = T::json_schema().to_string();
        self.add_channel(topic, T::SCHEMA_NAME, &schema)
    }

    /// The channel of type `T` on `topic`, created on first use.
    fn cached_channel<T: LogMessage>(&mut self, topic: String) -> Result<ChannelId, LogError> {
        if let Some(&id) = self.topics.get(&topic) {
            return Ok(id);
        }
        let id = self.add_channel_for::<T>(&topic)?;
        self.topics.insert(topic, id);
        Ok(id)
    }

    /// Writes `message` as JSON on `channel` at `log_time_ns` (also used as
    /// the publish time).
    pub fn write<T: Serialize + ?Sized>(
        &mut self,
        channel: ChannelId,
        log_time_ns: u64,
        message: &T,
    ) -> Result<(), LogError> {
        let Some(topic) = self.channel_topics.get(&channel.0) else {
            return Err(LogError::UnknownChannel { id: channel.0 });
        };
        let data = serde_json::to_vec(message).map_err(|e| LogError::Encode {
            topic: topic.clone(),
            reason: e.to_string(),
        })?;
        let sequence = self.sequences.entry(channel.0).or_insert(0);
        let header = mcap::records::MessageHeader {
            channel_id: channel.0,
            sequence: *sequence,
            log_time: log_time_ns,
            publish_time: log_time_ns,
        };
        *sequence = sequence.wrapping_add(1);
        let result = self.writer_mut()?.write_to_known_channel(&header, &data);
        result.map_err(|e| self.write_err(e))
    }

    /// Writes `message` on `channel` at `seconds` of the simulated clock.
    pub fn write_at<T: Serialize + ?Sized>(
        &mut self,
        channel: ChannelId,
        seconds: f64,
        message: &T,
    ) -> Result<(), LogError> {
        self.write(channel, seconds_to_ns(seconds), message)
    }

    /// Logs an iteration on `/learning/iteration` at `iteration × 1 s`.
    pub fn log_iteration(&mut self, record: &IterationRecord) -> Result<(), LogError> {
        self.log_iteration_in("", record)
    }

    /// Logs an iteration of run `run` on `/<run>/learning/iteration`.
    pub fn log_iteration_in(
        &mut self,
        run: &str,
        record: &IterationRecord,
    ) -> Result<(), LogError> {
        let ch = self.cached_channel::<IterationRecord>(run_topic(run, ITERATION_TOPIC))?;
        self.write(ch, record.iteration.saturating_mul(NS_PER_S), record)
    }

    /// Logs the returns of one iteration's rollouts on `/learning/rollout` at
    /// `iteration × 1 s`.
    pub fn log_rollout_returns(&mut self, iteration: u64, returns: &[f64]) -> Result<(), LogError> {
        self.log_rollout_returns_in("", iteration, returns)
    }

    /// Logs rollout returns of run `run` on `/<run>/learning/rollout`.
    pub fn log_rollout_returns_in(
        &mut self,
        run: &str,
        iteration: u64,
        returns: &[f64],
    ) -> Result<(), LogError> {
        let ch = self.cached_channel::<RolloutRecord>(run_topic(run, ROLLOUT_TOPIC))?;
        let record = RolloutRecord {
            iteration,
            returns: returns.to_vec(),
        };
        self.write(ch, iteration.saturating_mul(NS_PER_S), &record)
    }

    /// Logs a movement on `/trajectory`, one [`TrajectoryPoint`] per step at
    /// its time `t`. The four arrays should have equal lengths; extra entries
    /// of longer arrays are ignored.
    pub fn log_trajectory(&mut self, trajectory: &TrajectoryRecord) -> Result<(), LogError> {
        self.log_trajectory_in("", trajectory)
    }

    /// Logs a movement of run `run` on `/<run>/trajectory`.
    pub fn log_trajectory_in(
        &mut self,
        run: &str,
        trajectory: &TrajectoryRecord,
    ) -> Result<(), LogError> {
        let ch = self.cached_channel::<TrajectoryPoint>(run_topic(run, TRAJECTORY_TOPIC))?;
        let n = trajectory
            .t
            .len()
            .min(trajectory.q.len())
            .min(trajectory.qd.len())
            .min(trajectory.qdd.len());
        for k in 0..n {
            let point = TrajectoryPoint {
                t: trajectory.t[k],
                q: trajectory.q[k],
                qd: trajectory.qd[k],
                qdd: trajectory.qdd[k],
            };
            self.write_at(ch, point.t, &point)?;
        }
        Ok(())
    }

    /// Logs joint positions on `/joint_states` at their time `t`.
    pub fn log_joint_state(&mut self, record: &JointStateRecord) -> Result<(), LogError> {
        self.log_joint_state_in("", record)
    }

    /// Logs joint positions of run `run` on `/<run>/joint_states`.
    pub fn log_joint_state_in(
        &mut self,
        run: &str,
        record: &JointStateRecord,
    ) -> Result<(), LogError> {
        let ch = self.cached_channel::<JointStateRecord>(run_topic(run, JOINT_STATES_TOPIC))?;
        self.write_at(ch, record.t, record)
    }

    /// Finishes the log: writes the MCAP summary and footer, syncs the file
    /// and renames it to its final path. Afterwards the log accepts no writes.
    pub fn finish(mut self) -> Result<(), LogError> {
        self.finish_in_place()
    }

    /// Like [`RunLog::finish`] but through `&mut self` (for a log held in a
    /// struct). A second call returns [`LogError::Finished`].
    pub fn finish_in_place(&mut self) -> Result<(), LogError> {
        let Some(mut writer) = self.writer.take() else {
            return Err(LogError::Finished {
                path: self.path.clone(),
            });
        };
        let temp = self.temp.take();
        if let Err(e) = writer.finish() {
            return Err(self.write_err(e));
        }
        let mut buffered = writer.into_inner();
        if let Err(e) = buffered.flush() {
            return Err(self.write_err(e));
        }
        let file = match buffered.into_inner() {
            Ok(f) => f,
            Err(e) => return Err(self.write_err(e.error())),
        };
        if let Err(e) = file.sync_all() {
            return Err(self.write_err(e));
        }
        drop(file);
        match temp {
            Some(temp) => temp
                .persist(&self.path)
                .map_err(|e| self.write_err(e.error)),
            None => Err(self.write_err("temporary file missing")),
        }
    }
}

impl Drop for RunLog {
    /// Best-effort finish: errors are ignored (a failed finish removes the
    /// temporary file). Never panics.
    fn drop(&mut self) {
        if self.writer.is_some() {
            let _ = self.finish_in_place();
        }
    }
}

/// The topic `suffix` of run `run` (`""` → `suffix` itself).
fn run_topic(run: &str, suffix: &str) -> String {
    let run = run.trim_matches('/');
    if run.is_empty() {
        suffix.to_string()
    } else {
        format!("/{run}{suffix}")
    }
}

/// The records of one run read back from a log.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RunContents {
    /// Iteration records in log order.
    pub iterations: Vec<IterationRecord>,
    /// Rollout-return records in log order.
    pub rollouts: Vec<RolloutRecord>,
    /// The movement, if one was logged.
    pub trajectory: Option<TrajectoryRecord>,
    /// Joint states in log order (empty if none were logged).
    pub joint_states: Vec<JointStateRecord>,
}

/// Everything [`read_log`] returns.
#[derive(Debug, Clone, PartialEq)]
pub struct LogContents {
    /// The resolved configuration from the metadata record (`Value::Null` if
    /// the log has no metadata record).
    pub config: Value,
    /// The program version from the metadata record (empty if absent).
    pub version: String,
    /// Runs by name (`""` for the plain topics), in name order.
    pub runs: BTreeMap<String, RunContents>,
    /// Number of messages per topic, all channels included (also scene and
    /// other custom channels, which are not decoded).
    pub message_counts: BTreeMap<String, u64>,
}

impl LogContents {
    /// The run named `name` (`""` for the plain topics).
    pub fn run(&self, name: &str) -> Option<&RunContents> {
        self.runs.get(name.trim_matches('/'))
    }

    /// The run of the plain topics, or, if there is none and exactly one run
    /// was logged, that run.
    pub fn main_run(&self) -> Option<&RunContents> {
        self.runs.get("").or_else(|| {
            if self.runs.len() == 1 {
                self.runs.values().next()
            } else {
                None
            }
        })
    }
}

/// Splits a topic into (run name, standard suffix) if it is a standard topic.
fn split_topic(topic: &str) -> Option<(String, &'static str)> {
    for suffix in [
        ITERATION_TOPIC,
        ROLLOUT_TOPIC,
        TRAJECTORY_TOPIC,
        JOINT_STATES_TOPIC,
    ] {
        if let Some(prefix) = topic.strip_suffix(suffix) {
            return Some((prefix.trim_matches('/').to_string(), suffix));
        }
    }
    None
}

/// Reads a run log: the metadata record (configuration and version) and the
/// records of every run, typed back. Messages are decoded only on the
/// standard topics; channels of other schemas are counted but skipped.
pub fn read_log(path: impl AsRef<Path>) -> Result<LogContents, LogError> {
    let path = path.as_ref();
    let read_err = |reason: String| LogError::Read {
        path: path.to_path_buf(),
        reason,
    };
    let bytes = std::fs::read(path).map_err(|e| read_err(e.to_string()))?;

    let mut config = Value::Null;
    let mut version = String::new();
    let reader = mcap::read::LinearReader::new(&bytes).map_err(|e| read_err(e.to_string()))?;
    for record in reader {
        let record = record.map_err(|e| read_err(e.to_string()))?;
        if let mcap::records::Record::Metadata(meta) = record {
            if meta.name != METADATA_NAME {
                continue;
            }
            if let Some(text) = meta.metadata.get(METADATA_CONFIG_KEY) {
                config = serde_json::from_str(text).map_err(|e| LogError::BadRecord {
                    path: path.to_path_buf(),
                    topic: format!("metadata {METADATA_NAME}"),
                    reason: e.to_string(),
                })?;
            }
            if let Some(v) = meta.metadata.get(METADATA_VERSION_KEY) {
                version = v.clone();
            }
        }
    }

    let mut runs: BTreeMap<String, RunContents> = BTreeMap::new();
    let mut points: BTreeMap<String, Vec<TrajectoryPoint>> = BTreeMap::new();
    let mut message_counts: BTreeMap<String, u64> = BTreeMap::new();
    let stream = mcap::MessageStream::new(&bytes).map_err(|e| read_err(e.to_string()))?;
    for message in stream {
        let message = message.map_err(|e| read_err(e.to_string()))?;
        let topic = message.channel.topic.as_str();
        *message_counts.entry(topic.to_string()).or_insert(0) += 1;
        let Some((run, suffix)) = split_topic(topic) else {
            continue;
        };
        let is_ours = message
            .channel
            .schema
            .as_ref()
            .is_some_and(|s| s.name.starts_with("motorskill."));
        if !is_ours || message.channel.message_encoding != MESSAGE_ENCODING {
            continue;
        }
        let data: &[u8] = &message.data;
        let decode_err = |e: serde_json::Error| LogError::BadRecord {
            path: path.to_path_buf(),
            topic: topic.to_string(),
            reason: e.to_string(),
        };
        match suffix {
            ITERATION_TOPIC => {
                let rec = decode::<IterationRecord>(data).map_err(decode_err)?;
                runs.entry(run).or_default().iterations.push(rec);
            }
            ROLLOUT_TOPIC => {
                let rec = decode::<RolloutRecord>(data).map_err(decode_err)?;
                runs.entry(run).or_default().rollouts.push(rec);
            }
            TRAJECTORY_TOPIC => {
                let point = decode::<TrajectoryPoint>(data).map_err(decode_err)?;
                runs.entry(run.clone()).or_default();
                points.entry(run).or_default().push(point);
            }
            _ => {
                let rec = decode::<JointStateRecord>(data).map_err(decode_err)?;
                runs.entry(run).or_default().joint_states.push(rec);
            }
        }
    }
    for (run, pts) in points {
        let trajectory = TrajectoryRecord {
            t: pts.iter().map(|p| p.t).collect(),
            q: pts.iter().map(|p| p.q).collect(),
            qd: pts.iter().map(|p| p.qd).collect(),
            qdd: pts.iter().map(|p| p.qdd).collect(),
        };
        runs.entry(run).or_default().trajectory = Some(trajectory);
    }
    Ok(LogContents {
        config,
        version,
        runs,
        message_counts,
    })
}

fn decode<T: DeserializeOwned>(data: &[u8]) -> Result<T, serde_json::Error> {
    serde_json::from_slice(data)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample_iteration(m: u64) -> IterationRecord {
        IterationRecord {
            iteration: m,
            rollouts: 10 * m,
            steps: 2010 * m,
            noise_free_return: -100.0 / (m as f64 + 1.0),
            gap: 1.0 / (m as f64 + 1.0),
            gradient_norm: 3.5,
            step_size: 0.1,
            theta: vec![0.5 * m as f64, -1.0],
            extras: BTreeMap::new(),
        }
    }

    fn sample_trajectory(n: usize) -> TrajectoryRecord {
        let t: Vec<f64> = (0..n).map(|k| k as f64 * 0.01).collect();
        TrajectoryRecord {
            q: t.iter().map(|t| t * t).collect(),
            qd: t.iter().map(|t| 2.0 * t).collect(),
            qdd: vec![2.0; n],
            t,
        }
    }

    fn config() -> Value {
        json!({ "estimator": "enac", "seed": 7, "rollouts": 10 })
    }

    fn write_sample(path: &Path) {
        let mut log = RunLog::create(path, &config(), "0.1.0-test").unwrap();
        for m in 0..5 {
            log.log_iteration(&sample_iteration(m)).unwrap();
            log.log_rollout_returns(m, &[1.0, 2.0, m as f64]).unwrap();
        }
        log.log_trajectory(&sample_trajectory(7)).unwrap();
        assert_eq!(log.path(), path);
        log.finish().unwrap();
    }

    #[test]
    fn log_is_valid_mcap_with_json_schemas_and_metadata() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.mcap");
        write_sample(&path);
        let bytes = std::fs::read(&path).unwrap();

        let summary = mcap::Summary::read(&bytes).unwrap().expect("summary");
        assert_eq!(summary.channels.len(), 3);
        for channel in summary.channels.values() {
            let schema = channel.schema.as_ref().expect("schema");
            assert_eq!(schema.encoding, "jsonschema");
            assert_eq!(channel.message_encoding, "json");
            let parsed: Value = serde_json::from_slice(&schema.data).unwrap();
            assert_eq!(parsed["title"], Value::String(schema.name.clone()));
        }
        let stats = summary.stats.expect("statistics");
        assert_eq!(stats.message_count, 5 + 5 + 7);
        assert_eq!(stats.metadata_count, 1);
        let mut counts = BTreeMap::new();
        for (id, count) in &stats.channel_message_counts {
            counts.insert(summary.channels[id].topic.clone(), *count);
        }
        assert_eq!(counts["/learning/iteration"], 5);
        assert_eq!(counts["/learning/rollout"], 5);
        assert_eq!(counts["/trajectory"], 7);
        assert_eq!(summary.metadata_indexes.len(), 1);
        let meta = mcap::read::metadata(&bytes, &summary.metadata_indexes[0]).unwrap();
        assert_eq!(meta.name, "config");
        assert_eq!(meta.metadata["version"], "0.1.0-test");
        let cfg: Value = serde_json::from_str(&meta.metadata["config"]).unwrap();
        assert_eq!(cfg, config());

        // Simulated clock: iterations at m seconds, trajectory at t.
        let mut iteration_times = Vec::new();
        let mut trajectory_times = Vec::new();
        for msg in mcap::MessageStream::new(&bytes).unwrap() {
            let msg = msg.unwrap();
            match msg.channel.topic.as_str() {
                "/learning/iteration" => iteration_times.push(msg.log_time),
                "/trajectory" => trajectory_times.push(msg.log_time),
                _ => {}
            }
        }
        assert_eq!(
            iteration_times,
            (0..5).map(|m| m * NS_PER_S).collect::<Vec<_>>()
        );
        assert_eq!(trajectory_times[3], 30_000_000);

        // No temporary file left behind.
        let names: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, vec![std::ffi::OsString::from("run.mcap")]);
    }

    #[test]
    fn read_log_returns_typed_records() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.mcap");
        write_sample(&path);
        let contents = read_log(&path).unwrap();
        assert_eq!(contents.config, config());
        assert_eq!(contents.version, "0.1.0-test");
        let run = contents.main_run().unwrap();
        assert_eq!(
            run.iterations,
            (0..5).map(sample_iteration).collect::<Vec<_>>()
        );
        assert_eq!(run.rollouts.len(), 5);
        assert_eq!(run.rollouts[4].returns, vec![1.0, 2.0, 4.0]);
        assert_eq!(run.trajectory.as_ref(), Some(&sample_trajectory(7)));
        assert_eq!(contents.message_counts["/trajectory"], 7);
    }

    #[test]
    fn runs_are_separated_by_topic_prefix() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("multi.mcap");
        let mut log = RunLog::create(&path, &config(), "v").unwrap();
        log.log_iteration_in("spline/reach/fd", &sample_iteration(0))
            .unwrap();
        log.log_iteration_in("spline/reach/enac", &sample_iteration(0))
            .unwrap();
        log.log_iteration_in("spline/reach/enac", &sample_iteration(1))
            .unwrap();
        log.log_joint_state(&JointStateRecord {
            t: 0.0,
            positions: vec![0.0, 0.0],
        })
        .unwrap();
        log.log_joint_state_in(
            "tball",
            &JointStateRecord {
                t: 0.5,
                positions: vec![0.1, 0.2],
            },
        )
        .unwrap();
        log.finish().unwrap();
        let contents = read_log(&path).unwrap();
        assert_eq!(contents.runs.len(), 4);
        assert_eq!(contents.run("").unwrap().joint_states.len(), 1);
        assert_eq!(contents.run("spline/reach/fd").unwrap().iterations.len(), 1);
        assert_eq!(
            contents.run("/spline/reach/enac").unwrap().iterations.len(),
            2
        );
        assert_eq!(
            contents.run("tball").unwrap().joint_states[0].positions,
            vec![0.1, 0.2]
        );
        assert!(contents.main_run().unwrap().iterations.is_empty());
        assert_eq!(
            contents.message_counts["/spline/reach/enac/learning/iteration"],
            2
        );
    }

    #[test]
    fn non_finite_values_round_trip_as_nan() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("nan.mcap");
        let mut log = RunLog::create(&path, &config(), "v").unwrap();
        let mut rec = sample_iteration(2);
        rec.gap = f64::NAN;
        rec.theta = vec![f64::INFINITY, 1.0];
        rec.extras.insert("distance".into(), 4.5);
        log.log_iteration(&rec).unwrap();
        log.finish().unwrap();
        let contents = read_log(&path).unwrap();
        let back = &contents.main_run().unwrap().iterations[0];
        assert!(back.gap.is_nan());
        assert!(back.theta[0].is_nan());
        assert_eq!(back.theta[1], 1.0);
        assert_eq!(back.extras["distance"], 4.5);
    }

    #[test]
    fn dropped_log_is_finished_and_readable() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("dropped.mcap");
        {
            let mut log = RunLog::create(&path, &config(), "v").unwrap();
            for m in 0..3 {
                log.log_iteration(&sample_iteration(m)).unwrap();
            }
            assert!(!path.exists(), "final file appears only when finished");
        }
        let bytes = std::fs::read(&path).unwrap();
        let summary = mcap::Summary::read(&bytes).unwrap().expect("summary");
        assert_eq!(summary.stats.unwrap().message_count, 3);
        // Chunk CRCs are valid too.
        let strict = mcap::read::Options::ValidateChunkCrcs.into();
        let stream = mcap::MessageStream::new_with_options(&bytes, strict).unwrap();
        assert_eq!(stream.collect::<Result<Vec<_>, _>>().unwrap().len(), 3);
        let contents = read_log(&path).unwrap();
        assert_eq!(contents.main_run().unwrap().iterations.len(), 3);
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn log_survives_a_panic_in_the_learning_loop() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("panic.mcap");
        let p = path.clone();
        let result = std::panic::catch_unwind(move || {
            let mut log = RunLog::create(&p, &config(), "v").unwrap();
            log.log_iteration(&sample_iteration(0)).unwrap();
            panic!("learning failed");
        });
        assert!(result.is_err());
        let contents = read_log(&path).unwrap();
        assert_eq!(contents.main_run().unwrap().iterations.len(), 1);
    }

    #[test]
    fn unwritable_path_fails_at_creation_without_files() {
        let dir = tempfile::tempdir().unwrap();
        let missing = dir.path().join("no/such/dir/run.mcap");
        let err = RunLog::create(&missing, &config(), "v").unwrap_err();
        assert!(matches!(err, LogError::Create { .. }), "{err}");
        assert!(err.to_string().contains("run.mcap"), "{err}");

        let err = RunLog::create(dir.path(), &config(), "v").unwrap_err();
        assert!(matches!(err, LogError::Create { .. }), "{err}");

        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let ro = dir.path().join("ro");
            std::fs::create_dir(&ro).unwrap();
            std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o555)).unwrap();
            // Root ignores directory permissions; only check when they apply.
            let probe = ro.join("probe");
            if std::fs::write(&probe, b"x").is_err() {
                let err = RunLog::create(ro.join("run.mcap"), &config(), "v").unwrap_err();
                assert!(matches!(err, LogError::Create { .. }), "{err}");
                assert_eq!(std::fs::read_dir(&ro).unwrap().count(), 0);
            } else {
                std::fs::remove_file(&probe).unwrap();
            }
            std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o755)).unwrap();
        }
        // Nothing was created anywhere in the test directory.
        let entries: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .filter(|n| n != "ro")
            .collect();
        assert!(entries.is_empty(), "{entries:?}");
    }

    #[test]
    fn writes_after_finish_and_foreign_channels_are_errors() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("f.mcap");
        let mut log = RunLog::create(&path, &config(), "v").unwrap();
        let err = log.write(ChannelId(999), 0, &1.0).unwrap_err();
        assert!(matches!(err, LogError::UnknownChannel { id: 999 }));
        let ch = log
            .add_channel("/custom", "custom.Number", r#"{"type":"number"}"#)
            .unwrap();
        log.write_at(ch, 1.5, &2.0).unwrap();
        log.finish_in_place().unwrap();
        let err = log.write(ch, 0, &1.0).unwrap_err();
        assert!(matches!(err, LogError::Finished { .. }));
        assert!(matches!(
            log.finish_in_place(),
            Err(LogError::Finished { .. })
        ));
        drop(log);
        let contents = read_log(&path).unwrap();
        assert_eq!(contents.message_counts["/custom"], 1);
        assert!(contents.runs.is_empty());
    }

    #[test]
    fn seconds_to_ns_clamps() {
        assert_eq!(seconds_to_ns(1.25), 1_250_000_000);
        assert_eq!(seconds_to_ns(-3.0), 0);
        assert_eq!(seconds_to_ns(f64::NAN), 0);
        assert_eq!(seconds_to_ns(f64::INFINITY), u64::MAX);
    }
}
