//! [`RunLog`], the MCAP run-log writer: a hidden temporary file renamed into
//! place when finished, lazily created standard channels per run, and
//! custom channels (see the [`log`](super) module for the layout).

use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use serde::Serialize;
use serde_json::Value;
use tempfile::TempPath;

use super::channels::{
    ChannelId, ITERATION_TOPIC, JOINT_STATES_TOPIC, LogMessage, MESSAGE_ENCODING,
    METADATA_CONFIG_KEY, METADATA_NAME, METADATA_VERSION_KEY, NS_PER_S, ROLLOUT_TOPIC,
    SCHEMA_ENCODING, TRAJECTORY_TOPIC, seconds_to_ns,
};
use super::error::LogError;
use super::records::{
    IterationRecord, JointStateRecord, RolloutRecord, TrajectoryPoint, TrajectoryRecord,
};

type McapWriter = mcap::Writer<BufWriter<File>>;

/// An open run log. See the [`log`](super) module for the layout.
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
