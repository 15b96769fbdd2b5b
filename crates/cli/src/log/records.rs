//! The records of the standard channels of a run log (iterations, rollout
//! returns, movements, joint states), their JSON schemas, and the serde
//! helpers that read non-finite numbers (written as `null`) back as NaN.

use std::collections::BTreeMap;

use motorskill_estimators::learn::IterationInfo;
use motorskill_sim::benchmark::Movement;
use serde::{Deserialize, Deserializer, Serialize};
use serde_json::{Value, json};

use super::channels::LogMessage;

/// One learning iteration (one update of θ, Table 1), logged on
/// `/learning/iteration` at `log_time = iteration × 1 s`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IterationRecord {
    /// Iteration index m (0 = before the first update).
    pub iteration: u64,
    /// Rollouts used so far (cumulative, including this iteration's batch).
    pub rollouts: u64,
    /// Simulation steps used so far (cumulative).
    pub steps: u64,
    /// Noise-free return J(θ_m).
    #[serde(deserialize_with = "f64_or_nan")]
    pub noise_free_return: f64,
    /// Normalised gap (J(θ*) − J(θ_m)) / (J(θ*) − J(θ_0)) (docs/definition.md §2.4); NaN when
    /// the optimum is unknown (T-ball).
    #[serde(deserialize_with = "f64_or_nan")]
    pub gap: f64,
    /// Euclidean norm of the estimated gradient.
    #[serde(deserialize_with = "f64_or_nan")]
    pub gradient_norm: f64,
    /// Step size used for the update (α or α_n of Eq. 35).
    #[serde(deserialize_with = "f64_or_nan")]
    pub step_size: f64,
    /// Parameters θ_m after this iteration's update.
    #[serde(deserialize_with = "vec_f64_or_nan")]
    pub theta: Vec<f64>,
    /// Further named scalars (e.g. `"distance"` for T-ball); may be empty.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub extras: BTreeMap<String, f64>,
}

impl IterationRecord {
    /// The record of one update of the learning loop, without extras.
    pub fn from_info(info: &IterationInfo<'_>) -> Self {
        IterationRecord {
            iteration: info.iteration,
            rollouts: info.rollouts,
            steps: info.steps,
            noise_free_return: info.noise_free_return,
            gap: info.gap.unwrap_or(f64::NAN),
            gradient_norm: info.gradient_norm,
            step_size: info.step_size,
            theta: info.theta.to_vec(),
            extras: BTreeMap::new(),
        }
    }
}

/// Returns of one iteration's rollouts, logged on `/learning/rollout` at
/// `log_time = iteration × 1 s`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RolloutRecord {
    /// Iteration index m.
    pub iteration: u64,
    /// Return Σ_k a_k r_k of each rollout of the batch.
    #[serde(deserialize_with = "vec_f64_or_nan")]
    pub returns: Vec<f64>,
}

/// One time step of a movement, the message of `/trajectory`, logged at its
/// own time `t`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TrajectoryPoint {
    /// Time from the start of the movement, s.
    #[serde(deserialize_with = "f64_or_nan")]
    pub t: f64,
    /// Position q.
    #[serde(deserialize_with = "f64_or_nan")]
    pub q: f64,
    /// Velocity q̇.
    #[serde(deserialize_with = "f64_or_nan")]
    pub qd: f64,
    /// Acceleration q̈.
    #[serde(deserialize_with = "f64_or_nan")]
    pub qdd: f64,
}

/// A whole 1-DOF movement as parallel arrays (one entry per time step). It is
/// logged as one [`TrajectoryPoint`] message per step.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TrajectoryRecord {
    /// Times, s.
    pub t: Vec<f64>,
    /// Positions q.
    pub q: Vec<f64>,
    /// Velocities q̇.
    pub qd: Vec<f64>,
    /// Accelerations q̈.
    pub qdd: Vec<f64>,
}

impl TrajectoryRecord {
    /// The record of a benchmark movement.
    pub fn from_movement(m: &Movement) -> Self {
        TrajectoryRecord {
            t: m.t.clone(),
            q: m.q.clone(),
            qd: m.qd.clone(),
            qdd: m.qdd.clone(),
        }
    }
}
/// Joint positions of a multi-joint arm at one time, the message of
/// `/joint_states`, logged at its own time `t`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JointStateRecord {
    /// Time from the start of the movement, s.
    #[serde(deserialize_with = "f64_or_nan")]
    pub t: f64,
    /// Joint angles, rad, in joint order.
    #[serde(deserialize_with = "vec_f64_or_nan")]
    pub positions: Vec<f64>,
}

fn nullable_number() -> Value {
    json!({ "type": ["number", "null"] })
}

fn nullable_number_array() -> Value {
    json!({ "type": "array", "items": { "type": ["number", "null"] } })
}

impl LogMessage for IterationRecord {
    const SCHEMA_NAME: &'static str = "motorskill.IterationRecord";
    fn json_schema() -> Value {
        json!({
            "title": Self::SCHEMA_NAME,
            "description": "One learning iteration (one update of theta)",
            "type": "object",
            "properties": {
                "iteration": { "type": "integer", "minimum": 0, "description": "Iteration index" },
                "rollouts": { "type": "integer", "minimum": 0, "description": "Rollouts used so far" },
                "steps": { "type": "integer", "minimum": 0, "description": "Simulation steps used so far" },
                "noise_free_return": nullable_number(),
                "gap": nullable_number(),
                "gradient_norm": nullable_number(),
                "step_size": nullable_number(),
                "theta": nullable_number_array(),
                "extras": { "type": "object", "additionalProperties": { "type": ["number", "null"] } }
            },
            "required": ["iteration", "rollouts", "steps", "noise_free_return", "gap",
                         "gradient_norm", "step_size", "theta"]
        })
    }
}

impl LogMessage for RolloutRecord {
    const SCHEMA_NAME: &'static str = "motorskill.RolloutRecord";
    fn json_schema() -> Value {
        json!({
            "title": Self::SCHEMA_NAME,
            "description": "Returns of one iteration's rollouts",
            "type": "object",
            "properties": {
                "iteration": { "type": "integer", "minimum": 0 },
                "returns": nullable_number_array()
            },
            "required": ["iteration", "returns"]
        })
    }
}

impl LogMessage for TrajectoryPoint {
    const SCHEMA_NAME: &'static str = "motorskill.TrajectoryPoint";
    fn json_schema() -> Value {
        json!({
            "title": Self::SCHEMA_NAME,
            "description": "One time step of a noise-free 1-DOF movement",
            "type": "object",
            "properties": {
                "t": nullable_number(),
                "q": nullable_number(),
                "qd": nullable_number(),
                "qdd": nullable_number()
            },
            "required": ["t", "q", "qd", "qdd"]
        })
    }
}

impl LogMessage for JointStateRecord {
    const SCHEMA_NAME: &'static str = "motorskill.JointStateRecord";
    fn json_schema() -> Value {
        json!({
            "title": Self::SCHEMA_NAME,
            "description": "Joint positions of the arm at one time",
            "type": "object",
            "properties": {
                "t": nullable_number(),
                "positions": nullable_number_array()
            },
            "required": ["t", "positions"]
        })
    }
}

/// Deserializes a number, reading `null` (a non-finite value on writing) as NaN.
fn f64_or_nan<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// Deserializes an array of numbers, reading `null` entries as NaN.
fn vec_f64_or_nan<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
    let v = Vec::<Option<f64>>::deserialize(d)?;
    Ok(v.into_iter().map(|x| x.unwrap_or(f64::NAN)).collect())
}
