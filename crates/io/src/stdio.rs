//! Printing that never panics: [`out`] writes to standard output and
//! returns an error when it cannot (a closed pipe: [`StdoutError::Closed`],
//! which `main` ends quietly with exit code 141 like a shell pipeline; a full
//! disk or any other error: one line on stderr and exit code 2); [`err`]
//! writes a line to standard error and ignores failures (there is nowhere
//! left to report them).

use std::io::Write;

/// Standard output could not be written.
#[derive(Debug, thiserror::Error)]
pub enum StdoutError {
    /// The reader went away (EPIPE): the conventional quiet exit.
    #[error("standard output is closed")]
    Closed,
    /// Any other failure, e.g. "No space left on device".
    #[error("cannot write to standard output: {0}")]
    Failed(String),
}

/// The exit code of a closed standard output, 128 + SIGPIPE, as a shell
/// reports a pipeline member killed by SIGPIPE.
pub const CLOSED_STDOUT_EXIT: u8 = 141;

/// Writes `text` to standard output and flushes it.
pub fn out(text: &str) -> Result<(), StdoutError> {
    let mut stdout = std::io::stdout().lock();
    let result = stdout
        .write_all(text.as_bytes())
        .and_then(|()| stdout.flush());
    result.map_err(|e| {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            StdoutError::Closed
        } else {
            StdoutError::Failed(crate::output::io_reason(&e))
        }
    })
}

/// Writes `line` and a line break to standard output ([`out`]).
pub fn outln(line: &str) -> Result<(), StdoutError> {
    let mut text = String::with_capacity(line.len() + 1);
    text.push_str(line);
    text.push('\n');
    out(&text)
}

/// Writes `line` and a line break to standard error; failures are ignored.
pub fn err(line: &str) {
    let mut stderr = std::io::stderr().lock();
    let _ = stderr.write_all(line.as_bytes());
    let _ = stderr.write_all(b"\n");
    let _ = stderr.flush();
}
