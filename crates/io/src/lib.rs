//! Files and process I/O for motorskill, written so that a good file is never
//! lost and no input can make a command panic, hang or allocate without
//! bound:
//!
//! * [`output`]: output files (atomic replace, devices and FIFOs written
//!   directly, symlinks followed, modes kept, locks, partial files beside);
//! * [`limits`]: bounds of counts and of input files, read with a limit;
//! * [`signals`]: SIGINT, SIGTERM and SIGHUP, received on a thread, with the
//!   cleanup of temporary files on a second signal;
//! * [`stdio`]: printing to stdout and stderr that never panics (a closed
//!   stdout ends the process quietly with exit code 141);
//! * [`util`]: rayon's thread count, long values cut in messages;
//! * [`error_line`]: an error and its causes as the one line a command prints.
//!
//! The command line (`motorskill-cli`), the run log (`motorskill-log`) and
//! the figures (`motorskill-plot`) share them.

#![warn(missing_docs)]

pub mod limits;
pub mod output;
pub mod signals;
pub mod stdio;
pub mod util;

/// An error and its causes as one line, `outer: cause: …`. A cause whose
/// text is already part of the line (library errors often print their source
/// in their own message) is not repeated, and line breaks become spaces.
pub fn error_line(err: &anyhow::Error) -> String {
    let mut line = String::new();
    for cause in err.chain() {
        let text = cause.to_string();
        let text = text.split_whitespace().collect::<Vec<_>>().join(" ");
        if text.is_empty() || line.contains(&text) {
            continue;
        }
        if !line.is_empty() {
            line.push_str(": ");
        }
        line.push_str(&text);
    }
    line
}

#[cfg(test)]
mod tests {
    use super::error_line;

    #[test]
    fn error_line_does_not_repeat_causes() {
        let io = std::io::Error::new(std::io::ErrorKind::NotFound, "no such file");
        #[derive(Debug, thiserror::Error)]
        #[error("cannot read f: {source}")]
        struct E {
            source: std::io::Error,
        }
        let err = anyhow::Error::new(E { source: io }).context("reading f");
        assert_eq!(error_line(&err), "reading f: cannot read f: no such file");
        let two = anyhow::anyhow!("first\nsecond").context("outer");
        assert_eq!(error_line(&two), "outer: first second");
    }
}
