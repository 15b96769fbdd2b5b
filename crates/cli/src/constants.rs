//! Constants shared across modules: the divergence limit of a learning run
//! and the gap thresholds of the results (used by `compare`, `plot` and
//! `optimum`).

/// A run whose normalised gap exceeds this has diverged (it is stopped and
/// counted like [`LearnError::Diverged`](motorskill_estimators::learn::LearnError::Diverged)).
pub const DIVERGED_GAP: f64 = 1e6;
/// Gap thresholds of the results table.
pub const THRESHOLDS: [f64; 2] = [1e-2, 1e-3];
