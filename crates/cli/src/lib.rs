//! The motorskill command line as a library.
//!
//! * [`commands`]: one module per command (clap arguments, wiring, printing);
//!   the `motorskill` binary (`src/main.rs`) only parses and dispatches;
//! * [`experiment`]: the compare experiment of Section 5.1 with its tuning
//!   grid search and results tables, and the T-ball experiment of Section 5.2;
//! * [`log`]: the MCAP run log (writer, reader, the observer that logs a
//!   learning loop, Foxglove schemas and scene);
//! * [`plot`]: the paper-style figures and the figures of a run log;
//! * [`settings`]: the settings of a learning run (one type for flags and
//!   TOML) resolved against the tuned defaults; [`observers`]: progress bar
//!   and the signal stop; [`output`]: output files that never lose a good
//!   file (atomic replace, devices, symlinks, locks); [`install`]: output
//!   folders (locked, filled in one step); [`signals`]: SIGINT,
//!   SIGTERM, SIGHUP; [`limits`]: bounds of counts and input files;
//!   [`urdf_guard`]: the URDF pre-scan; [`stdio`]: printing that never
//!   panics; [`constants`] and [`util`]: what several modules share.
//!
//! Commands use the library modules; the library modules never use
//! commands.

#![warn(missing_docs)]

pub mod commands;
pub mod constants;
pub mod experiment;
pub mod install;
pub mod limits;
pub mod log;
pub mod observers;
pub mod output;
pub mod plot;
pub mod settings;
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
    use super::{error_line, user_facing};

    #[test]
    fn hidden_working_names_are_taken_out() {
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
