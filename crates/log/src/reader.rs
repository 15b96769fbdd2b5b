//! Reading a run log back: [`read_log`] returns the metadata (configuration,
//! version, results and every other metadata record) and the typed records
//! of every run ([`LogContents`], [`RunContents`]).

use std::collections::BTreeMap;
use std::path::Path;

use serde::de::DeserializeOwned;
use serde_json::Value;

use super::channels::{
    ITERATION_TOPIC, JOINT_STATES_TOPIC, MESSAGE_ENCODING, METADATA_CONFIG_KEY, METADATA_NAME,
    METADATA_RESULTS_KEY, METADATA_VERSION_KEY, RESULTS_METADATA_NAME, ROLLOUT_TOPIC,
    TRAJECTORY_TOPIC,
};
use super::error::LogError;
use super::records::{
    IterationRecord, JointStateRecord, RolloutRecord, TrajectoryPoint, TrajectoryRecord,
};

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
    /// The results from the metadata record
    /// [`RESULTS_METADATA_NAME`]
    /// (`Value::Null` if the log has none, e.g. a log of an older version).
    pub results: Value,
    /// Every metadata record, by name: its entries as written (e.g.
    /// `metadata["config"]["revision"]`, `metadata["config"]["start_time"]`,
    /// `metadata["results"]["end_time"]`). Of two records of one name the
    /// later wins.
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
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

/// The bytes of `path`, at most `max` of them (any kind of file).
fn read_bounded(path: &Path, max: u64) -> Result<Vec<u8>, String> {
    use std::io::Read;
    let reason = |e: std::io::Error| motorskill_io::output::io_reason(&e);
    if path.is_dir() {
        return Err("it is a directory".into());
    }
    let file = std::fs::File::open(path).map_err(reason)?;
    let mut capacity = 0;
    if let Ok(m) = file.metadata()
        && m.is_file()
    {
        if m.len() > max {
            return Err(format!("too large: {} bytes, the limit is {max}", m.len()));
        }
        capacity = m.len() as usize;
    }
    let mut bytes = Vec::with_capacity(capacity);
    file.take(max + 1).read_to_end(&mut bytes).map_err(reason)?;
    if bytes.len() as u64 > max {
        return Err(format!("too large: more than {max} bytes"));
    }
    Ok(bytes)
}

/// Reads a run log (at most [`motorskill_io::limits::MAX_LOG_BYTES`]): the metadata record (configuration and version) and the
/// records of every run, typed back. Messages are decoded only on the
/// standard topics; channels of other schemas are counted but skipped.
pub fn read_log(path: impl AsRef<Path>) -> Result<LogContents, LogError> {
    let path = path.as_ref();
    let read_err = |reason: String| LogError::Read {
        path: path.to_path_buf(),
        reason,
    };
    let bytes = read_bounded(path, motorskill_io::limits::MAX_LOG_BYTES).map_err(read_err)?;

    let mut metadata: BTreeMap<String, BTreeMap<String, String>> = BTreeMap::new();
    let reader = mcap::read::LinearReader::new(&bytes).map_err(|e| read_err(e.to_string()))?;
    for record in reader {
        let record = record.map_err(|e| read_err(e.to_string()))?;
        if let mcap::records::Record::Metadata(meta) = record {
            metadata.insert(meta.name, meta.metadata);
        }
    }
    let json_entry = |name: &str, key: &str| -> Result<Value, LogError> {
        match metadata.get(name).and_then(|m| m.get(key)) {
            Some(text) => serde_json::from_str(text).map_err(|e| LogError::BadRecord {
                path: path.to_path_buf(),
                topic: format!("metadata {name}"),
                reason: e.to_string(),
            }),
            None => Ok(Value::Null),
        }
    };
    let config = json_entry(METADATA_NAME, METADATA_CONFIG_KEY)?;
    let results = json_entry(RESULTS_METADATA_NAME, METADATA_RESULTS_KEY)?;
    let version = metadata
        .get(METADATA_NAME)
        .and_then(|m| m.get(METADATA_VERSION_KEY))
        .cloned()
        .unwrap_or_default();

    let mut runs: BTreeMap<String, RunContents> = BTreeMap::new();
    let mut points: BTreeMap<String, Vec<TrajectoryPoint>> = BTreeMap::new();
    let mut message_counts: BTreeMap<String, u64> = BTreeMap::new();
    for message in BoundedMessages::new(&bytes) {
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
        results,
        metadata,
        runs,
        message_counts,
    })
}

/// The messages of an MCAP file in memory, with every record and every
/// decompressed chunk bounded in length.
///
/// Written here because `mcap::MessageStream` (mcap 0.26) reads chunks
/// without a record-length limit: a chunk header or an in-chunk record that
/// claims 2⁶² bytes makes it allocate that much and abort the process. The
/// crate's sans-io [`mcap::sans_io::MessageReader`] takes a limit; this
/// feeds it from the slice.
struct BoundedMessages<'a> {
    bytes: &'a [u8],
    at: usize,
    reader: mcap::sans_io::MessageReader,
}

impl<'a> BoundedMessages<'a> {
    fn new(bytes: &'a [u8]) -> Self {
        let options = mcap::sans_io::LinearReaderOptions::default()
            .with_record_length_limit(record_length_limit(bytes.len()));
        Self {
            bytes,
            at: 0,
            reader: mcap::sans_io::MessageReader::new_with_options(options),
        }
    }
}

/// The longest record or decompressed chunk a log of `file_len` bytes may
/// hold: 64 times the file (zstd rarely packs our JSON tighter than 10×),
/// at least 64 MiB, at most [`motorskill_io::limits::MAX_LOG_BYTES`].
fn record_length_limit(file_len: usize) -> usize {
    let max = usize::try_from(motorskill_io::limits::MAX_LOG_BYTES).unwrap_or(usize::MAX);
    file_len.saturating_mul(64).clamp(64 << 20, max)
}

impl Iterator for BoundedMessages<'_> {
    type Item = mcap::McapResult<mcap::Message<'static>>;

    fn next(&mut self) -> Option<Self::Item> {
        use mcap::sans_io::MessageReadEvent;
        loop {
            match self.reader.next_event()? {
                Ok(MessageReadEvent::ReadRequest(want)) => {
                    let n = want.min(self.bytes.len() - self.at);
                    self.reader
                        .insert(n)
                        .copy_from_slice(&self.bytes[self.at..self.at + n]);
                    self.reader.notify_read(n);
                    self.at += n;
                }
                Ok(MessageReadEvent::Message(message)) => return Some(Ok(message)),
                Err(e) => return Some(Err(e)),
            }
        }
    }
}

fn decode<T: DeserializeOwned>(data: &[u8]) -> Result<T, serde_json::Error> {
    serde_json::from_slice(data)
}
