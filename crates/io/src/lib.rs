//! Files and process I/O for motorskill, written so that a good file is never
//! lost and no input can make a command panic, hang or allocate without
//! bound:
//!
//! * [`output`]: output files (atomic replace, devices and FIFOs written
//!   directly, symlinks followed, modes kept, locks, partial files beside);
//! * [`install`]: output folders, locked while a run writes them and filled
//!   in one step from a staging folder;
//! * [`limits`]: bounds of counts and of input files, read with a limit;
//! * [`signals`]: SIGINT, SIGTERM and SIGHUP, received on a thread, with the
//!   cleanup of temporary files on a second signal;
//! * [`stdio`]: printing to stdout and stderr that never panics (a closed
//!   stdout ends the process quietly with exit code 141);
//! * [`urdf_guard`]: the URDF pre-scan (size, nesting and counts) before any
//!   XML parser sees a file;
//! * [`util`]: rayon's thread count, long values cut in messages;
//! * [`error_line`]: an error and its causes as the one line a command prints.
//!
//! The command line (`motorskill-cli`), the run log (`motorskill-log`) and
//! the figures (`motorskill-plot`) share them.

#![warn(missing_docs)]

pub mod install;
pub mod limits;
pub mod output;
pub mod signals;
pub mod stdio;
pub mod urdf_guard;
pub mod util;

/// An error and its causes as one line, `outer: cause: …`. A cause whose
/// text is already part of the line (library errors often print their source
/// in their own message) is not repeated, and line breaks become spaces.
pub fn error_line(err: &anyhow::Error) -> String {
    let mut line = String::new();
    for cause in err.chain() {
        let text = user_facing(&cause.to_string());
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

/// `text` with the program's hidden working names taken out, so an error
/// names only what the user gave: a staging folder component
/// (`D/.motorskill-compare-XYZ/results.csv` → `D/results.csv`) and a
/// temporary file's ` at path "…"` (as tempfile words its errors).
pub fn user_facing(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(i) = rest.find(" at path \"") {
        out.push_str(&rest[..i]);
        let after = &rest[i + 10..];
        rest = match after.find('"') {
            Some(j) => &after[j + 1..],
            None => "",
        };
    }
    out.push_str(rest);
    let mut clean = String::with_capacity(out.len());
    let mut rest = out.as_str();
    while let Some(i) = rest.find("/.motorskill-") {
        let after = &rest[i + 1..];
        match after.find('/') {
            // A hidden folder inside a path: drop the component.
            Some(j) if !after[..j].contains(char::is_whitespace) => {
                clean.push_str(&rest[..i]);
                rest = &after[j..];
            }
            _ => {
                clean.push_str(&rest[..i + 1]);
                rest = after;
            }
        }
    }
    clean.push_str(rest);
    clean
}

#[cfg(test)]
mod tests {
    use super::error_line;

    #[test]
    fn hidden_working_names_are_taken_out() {
        use super::user_facing;
        assert_eq!(
            user_facing("cannot write /d/cmp/.motorskill-compare-Ab1/results.csv: full"),
            "cannot write /d/cmp/results.csv: full"
        );
        assert_eq!(
            user_facing(
                "cannot write figure f.svg: No space left on device (os error 28) at path \"/d/.f.svg.x1.svg\""
            ),
            "cannot write figure f.svg: No space left on device (os error 28)"
        );
        assert_eq!(user_facing("plain text"), "plain text");
    }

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
