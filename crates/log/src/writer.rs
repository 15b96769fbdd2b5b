//! [`RunLog`], the MCAP run-log writer: an [`OutputFile`] (a hidden
//! temporary file renamed into place when finished; a device, FIFO or `-`
//! written directly), lazily created standard channels per run, and custom
//! channels (see the [`log`](super) module for the layout).

use std::collections::{BTreeMap, HashMap};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::SystemTime;

use serde::Serialize;
use serde_json::Value;

use motorskill_io::output::OutputFile;

use super::channels::{
    ChannelId, ITERATION_TOPIC, JOINT_STATES_TOPIC, LogMessage, MESSAGE_ENCODING,
    METADATA_END_TIME_KEY, METADATA_NAME, METADATA_RESULTS_KEY, RESULTS_METADATA_NAME,
    ROLLOUT_TOPIC, SCHEMA_ENCODING, TRAJECTORY_TOPIC, iteration_time_ns, movement_start_ns,
    seconds_to_ns,
};
use super::error::LogError;
use super::foxglove::schemas::official_schema;
use super::metadata::run_metadata;
pub use super::metadata::utc_rfc3339;
use super::records::{
    IterationRecord, JointStateRecord, RolloutRecord, TrajectoryPoint, TrajectoryRecord,
};

type McapWriter = mcap::Writer<BufWriter<OutputFile>>;

/// An open run log. See the [`log`](super) module for the layout.
///
/// Created by [`RunLog::create`]; finished by [`RunLog::finish`] (a
/// complete run), [`RunLog::finish_partial`] (an interrupted or failed run
/// that keeps what it did) or, best effort and as a partial log, when
/// dropped. A partial log never replaces an existing file: it goes beside
/// it ([`motorskill_io::output::partial_path`], `NAME.partial.mcap`).
pub struct RunLog {
    /// `None` once finished (or after a failed finish).
    writer: Option<McapWriter>,
    /// The final path, as given.
    path: PathBuf,
    /// Where the finished log went.
    written: Option<PathBuf>,
    /// Topic → channel, for the built-in channels created lazily.
    topics: HashMap<String, ChannelId>,
    /// Topic of every channel handed out (for error messages).
    channel_topics: HashMap<u16, String>,
    /// Next sequence number per channel.
    sequences: HashMap<u16, u32>,
    /// The learning and movement clocks.
    clock: Clock,
    /// The results set by [`RunLog::set_results`], written when finishing.
    results: Option<Value>,
}

/// The two clocks of a log (see "Time layout" in the [`log`](super) module).
#[derive(Debug, Clone, Copy, Default)]
struct Clock {
    /// Latest log time of a learning record written so far.
    last_learning_ns: Option<u64>,
    /// Start of the movement clock, fixed by
    /// [`RunLog::set_movement_start_after`] or by the first movement message.
    movement_start_ns: Option<u64>,
    /// Iterations added to every learning record's iteration for its log
    /// time ([`RunLog::continue_learning_clock`]).
    learning_offset: u64,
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
    /// [`METADATA_NAME`] (`"config"`) describing the run: the configuration
    /// `config_json` (as a JSON string), the program version
    /// `program_version`, the git revision of the build
    /// ([`PROGRAM_REVISION`](super::channels::PROGRAM_REVISION)), the command line (`std::env::args`, as a JSON
    /// array), the start time (UTC, RFC 3339) and the number of worker
    /// threads (`rayon::current_num_threads`: size rayon's pool, if at all,
    /// before creating the log, as only the first sizing of a process takes
    /// effect). The results follow at the end ([`RunLog::set_results`]).
    ///
    /// The data go to an [`OutputFile`]: for a regular `path` a hidden
    /// temporary file in its directory, locked against a second run, so that
    /// `path` itself appears only when the log is finished; `-`, a device or a
    /// FIFO are written directly (an MCAP file without seeking). Fails with
    /// [`LogError::Create`] (leaving no file) if the directory does not exist
    /// or is not writable, if `path` is a directory, or if another run is
    /// writing `path`.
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
        let out = OutputFile::create(&path).map_err(|e| {
            let line = motorskill_io::error_line(&e);
            // The output's messages name the path; the error names it too.
            let shown = path.display().to_string();
            let reason = line
                .strip_prefix(&format!("cannot write {shown}: "))
                .or_else(|| line.strip_prefix(&format!("{shown} ")))
                .unwrap_or(&line)
                .to_string();
            create_err(reason)
        })?;
        let seek = out.can_seek();
        let options = mcap::WriteOptions::new()
            .library(format!("motorskill {program_version}"))
            .compression_threads(0)
            .disable_seeking(!seek);
        let writer = options
            .create(BufWriter::new(out))
            .map_err(|e| create_err(with_causes(&e)))?;
        let mut log = RunLog {
            writer: Some(writer),
            path: path.clone(),
            written: None,
            topics: HashMap::new(),
            channel_topics: HashMap::new(),
            sequences: HashMap::new(),
            clock: Clock::default(),
            results: None,
        };
        let metadata = mcap::records::Metadata {
            name: METADATA_NAME.to_string(),
            metadata: run_metadata(config_json, program_version),
        };
        let result = log.writer_mut()?.write_metadata(&metadata);
        if let Err(e) = result {
            // Dropping the output removes its temporary file.
            log.writer = None;
            return Err(create_err(with_causes(&e)));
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
        let id = ids.map_err(|e| self.write_err(with_causes(&e)))?;
        self.channel_topics.insert(id, topic.to_string());
        Ok(ChannelId(id))
    }

    /// Adds a JSON channel on `topic` for the message type `T`, with `T`'s
    /// schema name and JSON schema. The schema of an official Foxglove
    /// message (`foxglove.*`) is written as the vendored official text
    /// ([`official_schema`]), byte for byte.
    pub fn add_channel_for<T: LogMessage>(&mut self, topic: &str) -> Result<ChannelId, LogError> {
        match official_schema(T::SCHEMA_NAME) {
            Some(text) => self.add_channel(topic, T::SCHEMA_NAME, text),
            None => {
                let schema = T::json_schema().to_string();
                self.add_channel(topic, T::SCHEMA_NAME, &schema)
            }
        }
    }

    /// Sets the results of the run (e.g. the command's JSON summary), written
    /// as the metadata record [`RESULTS_METADATA_NAME`] (`"results"`: the
    /// JSON text and the end time) when the log is finished, also by
    /// [`Drop`]. A later call replaces the earlier results; a command that is
    /// interrupted sets what it has before finishing.
    pub fn set_results(&mut self, results: &Value) {
        self.results = Some(results.clone());
    }

    /// Writes a metadata record `name` with `entries` now (Foxglove lists the
    /// metadata records of a file in its metadata panel).
    pub fn write_metadata(
        &mut self,
        name: &str,
        entries: BTreeMap<String, String>,
    ) -> Result<(), LogError> {
        let metadata = mcap::records::Metadata {
            name: name.to_string(),
            metadata: entries,
        };
        let result = self.writer_mut()?.write_metadata(&metadata);
        result.map_err(|e| self.write_err(with_causes(&e)))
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
        result.map_err(|e| self.write_err(with_causes(&e)))
    }

    /// Writes `message` on `channel` at log time `seconds` as given (neither
    /// clock's start added; see [`RunLog::write_learning`] and
    /// [`RunLog::write_movement_at`]).
    pub fn write_at<T: Serialize + ?Sized>(
        &mut self,
        channel: ChannelId,
        seconds: f64,
        message: &T,
    ) -> Result<(), LogError> {
        self.write(channel, seconds_to_ns(seconds), message)
    }

    /// Writes `message` on `channel` at the learning-clock time of
    /// iteration `iteration` (`iteration × 1 s`), like the iteration records
    /// (for example the medians of a compare log).
    pub fn write_learning<T: Serialize + ?Sized>(
        &mut self,
        channel: ChannelId,
        iteration: u64,
        message: &T,
    ) -> Result<(), LogError> {
        let time = iteration_time_ns(iteration.saturating_add(self.clock.learning_offset));
        self.write(channel, time, message)?;
        let last = &mut self.clock.last_learning_ns;
        *last = Some(last.map_or(time, |l| l.max(time)));
        Ok(())
    }

    /// Continues the learning clock after the records written so far: the
    /// next learning record of iteration `i` is logged one period after the
    /// latest one plus `i` periods, so runs logged one after the other (the
    /// seeds of `tball`) stay in time order instead of starting again at 0.
    pub fn continue_learning_clock(&mut self) {
        if let Some(last) = self.clock.last_learning_ns {
            self.clock.learning_offset = last / super::channels::ITERATION_PERIOD_NS + 1;
        }
    }

    /// Fixes the start of the movement clock for learning records up to
    /// iteration `last_iteration` (2 s after it), for a log that writes
    /// movements before (or between) its learning records, e.g. several
    /// seeds each followed by its movement. Call it before the first
    /// movement; without it the movement clock starts 2 s after the latest
    /// learning record written before the first movement (at 0 if there is
    /// none).
    pub fn set_movement_start_after(&mut self, last_iteration: u64) {
        self.clock.movement_start_ns =
            Some(movement_start_ns(Some(iteration_time_ns(last_iteration))));
    }

    /// The start of the movement clock, ns (fixed on the first call, see
    /// [`RunLog::set_movement_start_after`]).
    pub fn movement_start_ns(&mut self) -> u64 {
        *self
            .clock
            .movement_start_ns
            .get_or_insert_with(|| movement_start_ns(self.clock.last_learning_ns))
    }

    /// The log time of time `t` (seconds from the start of a movement) on the
    /// movement clock, ns. Channels of movements (e.g. a Foxglove scene) use
    /// it for their log times and the time stamps inside their messages.
    pub fn movement_time_ns(&mut self, t: f64) -> u64 {
        self.movement_start_ns().saturating_add(seconds_to_ns(t))
    }

    /// Writes `message` on `channel` at time `t` of a movement (seconds from
    /// its start) on the movement clock.
    pub fn write_movement_at<T: Serialize + ?Sized>(
        &mut self,
        channel: ChannelId,
        t: f64,
        message: &T,
    ) -> Result<(), LogError> {
        let time = self.movement_time_ns(t);
        self.write(channel, time, message)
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
        let topic = run_topic(run, ITERATION_TOPIC);
        let ch = match self.topics.get(&topic) {
            Some(&id) => id,
            None => {
                // The schema declares only what this log's records fill: no
                // `extras` in a learn or compare log, no `gap` where the
                // optimum is unknown (T-ball), as the first record shows.
                let mut schema = <IterationRecord as LogMessage>::json_schema();
                if let Some(props) = schema["properties"].as_object_mut() {
                    if record.extras.is_empty() {
                        props.remove("extras");
                    }
                    if !record.gap.is_finite() {
                        props.remove("gap");
                    }
                }
                let id = self.add_channel(
                    &topic,
                    <IterationRecord as LogMessage>::SCHEMA_NAME,
                    &schema.to_string(),
                )?;
                self.topics.insert(topic, id);
                id
            }
        };
        self.write_learning(ch, record.iteration, record)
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
        self.write_learning(ch, iteration, &record)
    }

    /// Logs a movement on `/trajectory`, one [`TrajectoryPoint`] per step at
    /// its time `t` on the movement clock. The four arrays should have equal
    /// lengths; extra entries of longer arrays are ignored.
    pub fn log_trajectory(&mut self, trajectory: &TrajectoryRecord) -> Result<(), LogError> {
        self.log_trajectory_in("", trajectory)
    }

    /// Logs a movement of run `run` on `/<run>/trajectory`.
    pub fn log_trajectory_in(
        &mut self,
        run: &str,
        trajectory: &TrajectoryRecord,
    ) -> Result<(), LogError> {
        self.log_trajectories_in(&[(run, trajectory)])
    }

    /// Logs several movements, each of its run (`(run, movement)`) on
    /// `/<run>/trajectory`, all on the movement clock from its start and
    /// interleaved in time order (step by step; the earliest `t` first, ties
    /// in the order given), so the log stays sorted by log time.
    pub fn log_trajectories_in(
        &mut self,
        movements: &[(&str, &TrajectoryRecord)],
    ) -> Result<(), LogError> {
        // (channel, movement, steps, next step) per movement.
        let mut cursors = Vec::with_capacity(movements.len());
        for &(run, tr) in movements {
            let ch = self.cached_channel::<TrajectoryPoint>(run_topic(run, TRAJECTORY_TOPIC))?;
            let n =
                tr.t.len()
                    .min(tr.q.len())
                    .min(tr.qd.len())
                    .min(tr.qdd.len());
            cursors.push((ch, tr, n, 0usize));
        }
        let start = self.movement_start_ns();
        // A k-way merge by log time (movements are short; a linear scan of
        // the heads is enough).
        loop {
            let mut next: Option<(usize, u64)> = None;
            for (i, &(_, tr, n, k)) in cursors.iter().enumerate() {
                if k < n {
                    let time = start.saturating_add(seconds_to_ns(tr.t[k]));
                    if next.is_none_or(|(_, best)| time < best) {
                        next = Some((i, time));
                    }
                }
            }
            let Some((i, time)) = next else {
                return Ok(());
            };
            let (ch, tr, _, k) = cursors[i];
            let point = TrajectoryPoint {
                t: tr.t[k],
                q: tr.q[k],
                qd: tr.qd[k],
                qdd: tr.qdd[k],
            };
            self.write(ch, time, &point)?;
            cursors[i].3 += 1;
        }
    }

    /// Logs joint positions on `/joint_states` at their time `t` on the
    /// movement clock.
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
        self.write_movement_at(ch, record.t, record)
    }

    /// Finishes the log of a complete run: writes the MCAP summary and
    /// footer, syncs the file and renames it to its final path (replacing an
    /// existing file, whose mode it keeps). If a signal was received
    /// ([`motorskill_io::signals::received`]) the run is not complete and the log is
    /// finished as by [`RunLog::finish_partial`]. Afterwards the log accepts
    /// no writes.
    pub fn finish(mut self) -> Result<(), LogError> {
        self.finish_in_place()
    }

    /// Like [`RunLog::finish`] but through `&mut self` (for a log held in a
    /// struct). A second call returns [`LogError::Finished`].
    pub fn finish_in_place(&mut self) -> Result<(), LogError> {
        let partial = motorskill_io::signals::received().is_some();
        self.finish_as(partial).map(|_| ())
    }

    /// Finishes the log of an interrupted or failed run that keeps what it
    /// did: as [`RunLog::finish`], but an existing file at the path is kept
    /// and the log goes beside it ([`motorskill_io::output::partial_path`]). Returns
    /// the path written.
    pub fn finish_partial(mut self) -> Result<PathBuf, LogError> {
        self.finish_as(true)
    }

    /// Finishes the log, as a partial one (kept beside an existing file) or
    /// a complete one; returns the path written (also [`RunLog::written`]).
    /// A second call returns [`LogError::Finished`].
    pub fn finish_as(&mut self, partial: bool) -> Result<PathBuf, LogError> {
        let Some(mut writer) = self.writer.take() else {
            return Err(LogError::Finished {
                path: self.path.clone(),
            });
        };
        if let Some(results) = self.results.take() {
            let metadata = mcap::records::Metadata {
                name: RESULTS_METADATA_NAME.to_string(),
                metadata: BTreeMap::from([
                    (METADATA_RESULTS_KEY.to_string(), results.to_string()),
                    (
                        METADATA_END_TIME_KEY.to_string(),
                        utc_rfc3339(SystemTime::now()),
                    ),
                ]),
            };
            if let Err(e) = writer.write_metadata(&metadata) {
                return Err(self.write_err(with_causes(&e)));
            }
        }
        if let Err(e) = writer.finish() {
            return Err(self.write_err(with_causes(&e)));
        }
        let mut buffered = writer.into_inner();
        if let Err(e) = buffered.flush() {
            return Err(self.write_err(motorskill_io::output::io_reason(&e)));
        }
        let out = match buffered.into_inner() {
            Ok(f) => f,
            Err(e) => return Err(self.write_err(motorskill_io::output::io_reason(e.error()))),
        };
        let done = if partial {
            out.commit_partial()
        } else {
            out.commit()
        };
        match done {
            Ok(p) => {
                self.written = Some(p.clone());
                Ok(p)
            }
            Err(e) => {
                let line = motorskill_io::error_line(&e);
                let shown = format!("cannot write {}: ", self.path.display());
                Err(self.write_err(line.strip_prefix(&shown).unwrap_or(&line)))
            }
        }
    }

    /// Where the finished log went: the path, or the partial file beside an
    /// existing one (`None` before it is finished).
    pub fn written(&self) -> Option<&Path> {
        self.written.as_deref()
    }

    /// Attaches a file to the log (an MCAP attachment record, listed by
    /// Foxglove's attachments panel): `name` (e.g. `"robots/arm7.urdf"`),
    /// `media_type` (e.g. `"application/xml"`) and the file's bytes, with
    /// log and creation time 0.
    pub fn attach(&mut self, name: &str, media_type: &str, bytes: &[u8]) -> Result<(), LogError> {
        let attachment = mcap::Attachment {
            log_time: 0,
            create_time: 0,
            name: name.to_string(),
            media_type: media_type.to_string(),
            data: std::borrow::Cow::Borrowed(bytes),
        };
        let result = self.writer_mut()?.attach(&attachment);
        result.map_err(|e| self.write_err(with_causes(&e)))
    }
}

impl Drop for RunLog {
    /// Best-effort finish of a partial log (an error return or a panic
    /// before [`RunLog::finish`]): kept, but never over an existing file.
    /// Errors are ignored (a failed finish removes the temporary file).
    /// Never panics.
    fn drop(&mut self) {
        if self.writer.is_some() {
            let _ = self.finish_as(true);
        }
    }
}

/// An error and its causes on one line (an MCAP I/O error says "I/O error
/// from writing", its cause e.g. "No space left on device").
fn with_causes(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        text.push_str(": ");
        text.push_str(&c.to_string());
        cause = c.source();
    }
    text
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

#[cfg(test)]
mod clock_tests {
    use super::super::channels::NS_PER_S;
    use super::*;

    fn movement(n: usize, dt: f64) -> TrajectoryRecord {
        let t: Vec<f64> = (0..n).map(|k| k as f64 * dt).collect();
        TrajectoryRecord {
            q: t.clone(),
            qd: vec![0.0; n],
            qdd: vec![0.0; n],
            t,
        }
    }

    /// (topic, log time) of every message in file order.
    fn times(path: &Path) -> Vec<(String, u64)> {
        let bytes = std::fs::read(path).unwrap();
        mcap::MessageStream::new(&bytes)
            .unwrap()
            .map(|m| {
                let m = m.unwrap();
                (m.channel.topic.clone(), m.log_time)
            })
            .collect()
    }

    #[test]
    fn movements_follow_the_learning_records_in_time_order() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("clocks.mcap");
        let mut log = RunLog::create(&path, &serde_json::json!({}), "v").unwrap();
        log.log_rollout_returns_in("a", 0, &[1.0]).unwrap();
        log.log_rollout_returns_in("a", 3, &[1.0]).unwrap();
        let (slow, fast) = (movement(3, 0.5), movement(4, 0.25));
        log.log_trajectories_in(&[("a", &slow), ("b", &fast)])
            .unwrap();
        log.log_joint_state(&JointStateRecord {
            t: 1.5,
            positions: vec![0.0],
        })
        .unwrap();
        assert_eq!(log.movement_start_ns(), 5 * NS_PER_S);
        log.finish().unwrap();
        let t = times(&path);
        let s = NS_PER_S;
        let ms = s / 1000;
        assert_eq!(
            t.iter().map(|m| m.1).collect::<Vec<_>>(),
            [
                0,
                3 * s,
                5 * s,
                5 * s,
                5 * s + 250 * ms,
                5 * s + 500 * ms,
                5 * s + 500 * ms,
                5 * s + 750 * ms,
                6 * s,
                6 * s + 500 * ms,
            ]
        );
        assert_eq!(t[2].0, "/a/trajectory", "ties in the order given");
        assert_eq!(t[9].0, "/joint_states");
        let contents = super::super::read_log(&path).unwrap();
        assert_eq!(contents.run("a").unwrap().trajectory.as_ref(), Some(&slow));
        assert_eq!(contents.run("b").unwrap().trajectory.as_ref(), Some(&fast));
    }

    #[test]
    fn the_movement_clock_can_be_fixed_up_front() {
        let dir = tempfile::tempdir().unwrap();
        let mut log =
            RunLog::create(dir.path().join("x.mcap"), &serde_json::json!({}), "v").unwrap();
        log.set_movement_start_after(9);
        log.log_rollout_returns(0, &[1.0]).unwrap();
        assert_eq!(log.movement_time_ns(0.5), 11 * NS_PER_S + NS_PER_S / 2);
        let mut empty =
            RunLog::create(dir.path().join("y.mcap"), &serde_json::json!({}), "v").unwrap();
        assert_eq!(empty.movement_start_ns(), 0, "no learning: from 0");
    }
}
