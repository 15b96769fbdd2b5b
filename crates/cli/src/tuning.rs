//! Step sizes chosen by `motorskill compare`'s grid search at the defaults
//! (policy, task, estimator, step size). Regenerate with
//! `motorskill compare --out DIR` and copy `DIR/tuning.rs` here.

/// (policy, task, estimator, step size): α for fixed steps, ε for KL steps.
pub const TUNED: &[(&str, &str, &str, f64)] = &[
    ("dmp", "reach", "enac", 2.0),
    ("dmp", "reach", "enac-tv", 2.0),
];
