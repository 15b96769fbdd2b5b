//! [`PlotError`], the errors of writing a figure.

use std::path::PathBuf;

/// Errors of writing a figure.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PlotError {
    /// The bundled font could not be registered.
    #[error("cannot load the bundled font: {reason}")]
    Font {
        /// Why it failed.
        reason: String,
    },
    /// A file could not be created or renamed.
    #[error("cannot write figure {}: {reason}", path.display())]
    Io {
        /// The figure path.
        path: PathBuf,
        /// Why it failed.
        reason: String,
    },
    /// Drawing failed.
    #[error("cannot draw figure {}: {reason}", path.display())]
    Draw {
        /// The figure path.
        path: PathBuf,
        /// Why it failed.
        reason: String,
    },
}
