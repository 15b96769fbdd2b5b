//! Errors of the primitives crate.

use thiserror::Error;

/// Everything that can go wrong when building or running a motor primitive.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum PrimitiveError {
    /// A parameter is outside its valid range (not finite, or not positive where it must be).
    #[error("invalid {name}: {value} ({reason})")]
    InvalidParameter {
        /// Name of the parameter, as in docs/definition.md.
        name: &'static str,
        /// The offending value.
        value: f64,
        /// What the value must satisfy.
        reason: &'static str,
    },
    /// A count (basis functions, segments, steps) is out of range.
    #[error("invalid {name}: {value} ({reason})")]
    InvalidCount {
        /// Name of the count.
        name: &'static str,
        /// The offending value.
        value: usize,
        /// What the value must satisfy.
        reason: &'static str,
    },
    /// A vector has the wrong length.
    #[error("{what} has length {found}, expected {expected}")]
    SizeMismatch {
        /// What was measured.
        what: &'static str,
        /// The required length.
        expected: usize,
        /// The length given.
        found: usize,
    },
    /// A vector holds NaN or an infinite value.
    #[error("{what} holds a non-finite value at index {index}")]
    NonFinite {
        /// What was checked.
        what: &'static str,
        /// First offending index.
        index: usize,
    },
    /// A regression problem had no unique solution.
    #[error("the {what} regression is singular: {reason}")]
    Singular {
        /// Which fit.
        what: &'static str,
        /// Why.
        reason: String,
    },
}

/// Checks that `value` is finite and strictly positive.
pub(crate) fn positive(name: &'static str, value: f64) -> Result<f64, PrimitiveError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(PrimitiveError::InvalidParameter {
            name,
            value,
            reason: "must be finite and > 0",
        })
    }
}

/// Checks that `value` is finite.
pub(crate) fn finite(name: &'static str, value: f64) -> Result<f64, PrimitiveError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(PrimitiveError::InvalidParameter {
            name,
            value,
            reason: "must be finite",
        })
    }
}

/// Checks that every entry of `values` is finite.
pub(crate) fn all_finite(what: &'static str, values: &[f64]) -> Result<(), PrimitiveError> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(PrimitiveError::NonFinite { what, index }),
        None => Ok(()),
    }
}

/// Checks a length.
pub(crate) fn length(
    what: &'static str,
    expected: usize,
    found: usize,
) -> Result<(), PrimitiveError> {
    if expected == found {
        Ok(())
    } else {
        Err(PrimitiveError::SizeMismatch {
            what,
            expected,
            found,
        })
    }
}
