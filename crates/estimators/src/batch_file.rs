//! The rollout batch file of docs/definition.md §3.1 (input of `motorskill estimate`).
//!
//! JSON, either
//! `{"rollouts": [{"scores": [[ψ_0…], …, [ψ_H…]], "rewards": [r_0, …, r_H], "weights": [a_0, …]?}, …]}`
//! for the likelihood-ratio estimators, or
//! `{"perturbations": [[Δθ…], …], "returns": [Ĵ…]}` for `fd`.
//! Unknown or missing keys, ragged arrays and non-finite numbers are errors
//! that name the problem.

use std::path::Path;

use serde::Deserialize;

use crate::{EstimatorError, RolloutBatch};

/// Why a batch file could not be read.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BatchFileError {
    /// The file could not be read.
    #[error("cannot read batch file {path}: {source}")]
    Io {
        /// The path.
        path: String,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// Not JSON, or JSON not in the docs/definition.md §3.1 shape (unknown/missing key,
    /// wrong type, number out of range).
    #[error("batch file is not in the docs/definition.md §3.1 format: {message}")]
    Format {
        /// What is wrong.
        message: String,
    },
    /// The arrays do not fit together (ragged rows, length mismatch, empty).
    #[error("batch file: {message}")]
    Shape {
        /// What is wrong, naming the rollout/row.
        message: String,
    },
    /// A value was rejected by the batch (e.g. not finite).
    #[error("batch file: {source}")]
    Invalid {
        /// The batch's error.
        #[from]
        source: EstimatorError,
    },
}

/// Finite-difference data: l perturbations Δθ_i and their returns Ĵ_i.
#[derive(Debug, Clone, PartialEq)]
pub struct PerturbationSet {
    /// Number of parameters K.
    pub num_params: usize,
    /// l×K row-major perturbations.
    pub perturbations: Vec<f64>,
    /// Ĵ_i, l entries.
    pub returns: Vec<f64>,
}

/// The content of a batch file.
#[derive(Debug, Clone, PartialEq)]
pub enum BatchFile {
    /// Exploring rollouts (reinforce, gpomdp, enac, enac-tv).
    Rollouts(RolloutBatch),
    /// Parameter perturbations (fd).
    Perturbations(PerturbationSet),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RolloutsDoc {
    rollouts: Vec<RolloutDoc>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RolloutDoc {
    scores: Vec<Vec<f64>>,
    rewards: Vec<f64>,
    #[serde(default)]
    weights: Option<Vec<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PerturbationsDoc {
    perturbations: Vec<Vec<f64>>,
    returns: Vec<f64>,
}

fn format_err(e: impl std::fmt::Display) -> BatchFileError {
    BatchFileError::Format {
        message: e.to_string(),
    }
}

fn shape(message: String) -> BatchFileError {
    BatchFileError::Shape { message }
}

/// Parses a batch file from its JSON text.
///
/// # Example
/// ```
/// use motorskill_estimators::batch_file::{BatchFile, parse_batch_file};
/// let json = r#"{"rollouts": [{"scores": [[1.0, 0.0], [0.5, 2.0]], "rewards": [-1.0, -2.0]}]}"#;
/// let BatchFile::Rollouts(batch) = parse_batch_file(json)? else { unreachable!() };
/// assert_eq!((batch.len(), batch.num_params(), batch.num_steps()), (1, 2, 2));
/// # Ok::<(), motorskill_estimators::batch_file::BatchFileError>(())
/// ```
pub fn parse_batch_file(json: &str) -> Result<BatchFile, BatchFileError> {
    let value: serde_json::Value = serde_json::from_str(json).map_err(format_err)?;
    let Some(obj) = value.as_object() else {
        return Err(format_err("the top level must be a JSON object"));
    };
    if obj.contains_key("rollouts") {
        let doc = RolloutsDoc::deserialize(value).map_err(format_err)?;
        rollouts(doc).map(BatchFile::Rollouts)
    } else if obj.contains_key("perturbations") || obj.contains_key("returns") {
        let doc = PerturbationsDoc::deserialize(value).map_err(format_err)?;
        perturbations(doc).map(BatchFile::Perturbations)
    } else {
        let keys: Vec<&str> = obj.keys().map(String::as_str).collect();
        Err(format_err(format!(
            "expected key `rollouts`, or `perturbations` and `returns`; found keys {keys:?}"
        )))
    }
}

/// Reads and parses a batch file.
pub fn read_batch_file(path: &Path) -> Result<BatchFile, BatchFileError> {
    let text = std::fs::read_to_string(path).map_err(|source| BatchFileError::Io {
        path: path.display().to_string(),
        source,
    })?;
    parse_batch_file(&text)
}

fn rollouts(doc: RolloutsDoc) -> Result<RolloutBatch, BatchFileError> {
    let first = doc
        .rollouts
        .first()
        .ok_or_else(|| shape("`rollouts` is empty".into()))?;
    let s = first.rewards.len();
    let k = first.scores.first().map_or(0, Vec::len);
    if s == 0 {
        return Err(shape("rollout 0 has no steps (`rewards` is empty)".into()));
    }
    if k == 0 {
        return Err(shape(
            "rollout 0: `scores` rows must have at least one parameter".into(),
        ));
    }
    let mut batch = RolloutBatch::with_capacity(k, s, doc.rollouts.len());
    let mut flat = Vec::with_capacity(s * k);
    for (m, r) in doc.rollouts.iter().enumerate() {
        if r.rewards.len() != s {
            return Err(shape(format!(
                "rollout {m} has {} rewards, rollout 0 has {s}",
                r.rewards.len()
            )));
        }
        if r.scores.len() != s {
            return Err(shape(format!(
                "rollout {m} has {} score rows but {s} rewards",
                r.scores.len()
            )));
        }
        if let Some(w) = &r.weights
            && w.len() != s
        {
            return Err(shape(format!(
                "rollout {m} has {} weights but {s} rewards",
                w.len()
            )));
        }
        flat.clear();
        for (step, row) in r.scores.iter().enumerate() {
            if row.len() != k {
                return Err(shape(format!(
                    "rollout {m}, step {step}: score row has {} entries, expected {k}",
                    row.len()
                )));
            }
            flat.extend_from_slice(row);
        }
        batch.push(&flat, &r.rewards, r.weights.as_deref())?;
    }
    Ok(batch)
}

fn perturbations(doc: PerturbationsDoc) -> Result<PerturbationSet, BatchFileError> {
    let l = doc.perturbations.len();
    if l == 0 {
        return Err(shape("`perturbations` is empty".into()));
    }
    if doc.returns.len() != l {
        return Err(shape(format!(
            "{l} perturbations but {} returns",
            doc.returns.len()
        )));
    }
    let k = doc.perturbations[0].len();
    if k == 0 {
        return Err(shape("perturbation 0 is empty".into()));
    }
    let mut flat = Vec::with_capacity(l * k);
    for (i, row) in doc.perturbations.iter().enumerate() {
        if row.len() != k {
            return Err(shape(format!(
                "perturbation {i} has {} entries, perturbation 0 has {k}",
                row.len()
            )));
        }
        flat.extend_from_slice(row);
    }
    Ok(PerturbationSet {
        num_params: k,
        perturbations: flat,
        returns: doc.returns,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn err(json: &str) -> String {
        parse_batch_file(json).unwrap_err().to_string()
    }

    #[test]
    fn good_files_parse() {
        let json = r#"{"rollouts": [
            {"scores": [[1, 2], [3, 4]], "rewards": [1, 2], "weights": [1, 0.5]},
            {"scores": [[0, 0], [1, 1]], "rewards": [0, 0]}]}"#;
        let BatchFile::Rollouts(b) = parse_batch_file(json).unwrap() else {
            panic!("expected rollouts")
        };
        assert_eq!(b.len(), 2);
        assert_eq!(b.scores(0), &[1.0, 2.0, 3.0, 4.0]);
        assert_eq!(b.returns(), &[2.0, 0.0]);
        let json = r#"{"perturbations": [[0.1, 0], [0, 0.1]], "returns": [1, 2]}"#;
        let BatchFile::Perturbations(p) = parse_batch_file(json).unwrap() else {
            panic!("expected perturbations")
        };
        assert_eq!(p.num_params, 2);
        assert_eq!(p.perturbations, vec![0.1, 0.0, 0.0, 0.1]);
    }

    #[test]
    fn bad_files_name_the_problem() {
        assert!(err("[1, 2]").contains("object"));
        assert!(err("{}").contains("expected key `rollouts`"));
        assert!(err(r#"{"rollouts": [], "extra": 1}"#).contains("unknown field `extra`"));
        assert!(err(r#"{"rollouts": [{"scores": [[1]]}]}"#).contains("missing field `rewards`"));
        assert!(
            err(r#"{"rollouts": [{"scores": [[1]], "rewards": [1], "reward": 2}]}"#)
                .contains("unknown field `reward`")
        );
        assert!(err(r#"{"rollouts": []}"#).contains("empty"));
        assert!(
            err(r#"{"rollouts": [{"scores": [[1, 2], [3]], "rewards": [1, 2]}]}"#)
                .contains("rollout 0, step 1")
        );
        assert!(
            err(r#"{"rollouts": [{"scores": [[1]], "rewards": [1]}, {"scores": [[1], [2]], "rewards": [1, 2]}]}"#)
                .contains("rollout 1 has 2 rewards")
        );
        assert!(
            err(r#"{"rollouts": [{"scores": [[1]], "rewards": [NaN]}]}"#)
                .contains("docs/definition.md §3.1")
        );
        assert!(
            err(r#"{"rollouts": [{"scores": [[1e999]], "rewards": [1]}]}"#)
                .contains("docs/definition.md §3.1")
        );
        assert!(
            err(r#"{"rollouts": [{"scores": [["NaN"]], "rewards": [1]}]}"#)
                .contains("invalid type")
        );
        assert!(
            err(r#"{"perturbations": [[1]], "returns": [1, 2]}"#)
                .contains("1 perturbations but 2 returns")
        );
        assert!(
            err(r#"{"perturbations": [[1], [1, 2]], "returns": [1, 2]}"#)
                .contains("perturbation 1")
        );
    }
}
