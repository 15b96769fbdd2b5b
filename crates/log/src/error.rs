//! [`LogError`], the errors of writing or reading a run log.

use std::path::PathBuf;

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
