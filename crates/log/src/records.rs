//! The records of the standard channels of a run log (iterations, rollout
//! returns, movements, joint states), their JSON schemas, and the serde
//! helpers of non-finite numbers.
//!
//! The schemas follow the rules of Foxglove's JSON-schema parser: every field
//! has exactly one `type` (a string), every object declares its
//! `properties`, and there are no maps (`additionalProperties`). JSON has no
//! NaN or ±∞, so a number that is not finite is left out of the message (its
//! field is typed `"number"` and not required) and read back as NaN; an
//! array with such an entry is left out as a whole and read back empty. The
//! named scalars of [`IterationRecord::extras`] form an object whose known
//! names ([`EXTRAS_FIELDS`]) are declared. Logs of older versions, which
//! wrote non-finite numbers as `null`, still read (`null` → NaN).
//!
//! The helpers are public for other records of a log (e.g. the medians of
//! a compare log): an `f64` field takes
//! `#[serde(default = "nan", deserialize_with = "f64_or_nan",
//! skip_serializing_if = "non_finite")]` (paths under
//! `crate::records::`) and [`number_schema`] in the schema.

use std::collections::BTreeMap;

use motorskill_estimators::learn::IterationInfo;
use motorskill_sim::benchmark::Movement;
use serde::{Deserialize, Deserializer, Serialize, Serializer};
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
    #[serde(
        default = "nan",
        deserialize_with = "f64_or_nan",
        skip_serializing_if = "non_finite"
    )]
    pub noise_free_return: f64,
    /// Normalised gap (J(θ*) − J(θ_m)) / (J(θ*) − J(θ_0)) (docs/definition.md §2.4); NaN when
    /// the optimum is unknown (T-ball).
    #[serde(
        default = "nan",
        deserialize_with = "f64_or_nan",
        skip_serializing_if = "non_finite"
    )]
    pub gap: f64,
    /// Euclidean norm of the estimated gradient.
    #[serde(
        default = "nan",
        deserialize_with = "f64_or_nan",
        skip_serializing_if = "non_finite"
    )]
    pub gradient_norm: f64,
    /// Step size used for the update (α or α_n of Eq. 35).
    #[serde(
        default = "nan",
        deserialize_with = "f64_or_nan",
        skip_serializing_if = "non_finite"
    )]
    pub step_size: f64,
    /// Parameters θ_m after this iteration's update.
    #[serde(
        default,
        deserialize_with = "vec_f64_or_nan",
        skip_serializing_if = "any_non_finite"
    )]
    pub theta: Vec<f64>,
    /// Further named scalars (e.g. `"distance"` for T-ball); may be empty.
    /// The names of [`EXTRAS_FIELDS`] are declared in the schema; entries
    /// that are not finite are left out of the message.
    #[serde(
        default,
        deserialize_with = "extras_or_nan",
        serialize_with = "finite_extras",
        skip_serializing_if = "no_finite_extras"
    )]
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
    #[serde(
        default,
        deserialize_with = "vec_f64_or_nan",
        skip_serializing_if = "any_non_finite"
    )]
    pub returns: Vec<f64>,
}

/// One time step of a movement, the message of `/trajectory`, logged at its
/// own time `t`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TrajectoryPoint {
    /// Time from the start of the movement, s.
    #[serde(
        default = "nan",
        deserialize_with = "f64_or_nan",
        skip_serializing_if = "non_finite"
    )]
    pub t: f64,
    /// Position q.
    #[serde(
        default = "nan",
        deserialize_with = "f64_or_nan",
        skip_serializing_if = "non_finite"
    )]
    pub q: f64,
    /// Velocity q̇.
    #[serde(
        default = "nan",
        deserialize_with = "f64_or_nan",
        skip_serializing_if = "non_finite"
    )]
    pub qd: f64,
    /// Acceleration q̈.
    #[serde(
        default = "nan",
        deserialize_with = "f64_or_nan",
        skip_serializing_if = "non_finite"
    )]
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
    #[serde(
        default = "nan",
        deserialize_with = "f64_or_nan",
        skip_serializing_if = "non_finite"
    )]
    pub t: f64,
    /// Joint angles, rad, in joint order.
    #[serde(
        default,
        deserialize_with = "vec_f64_or_nan",
        skip_serializing_if = "any_non_finite"
    )]
    pub positions: Vec<f64>,
}

/// The schema of an optional number (left out of the message when not finite).
pub fn number_schema(description: &str) -> Value {
    json!({ "type": "number", "description": description })
}

/// The schema of an array of numbers (left out of the message when an entry
/// is not finite).
pub fn number_array_schema(description: &str) -> Value {
    json!({ "type": "array", "items": { "type": "number" }, "description": description })
}

/// The schema of a count (always written).
pub fn count_schema(description: &str) -> Value {
    json!({ "type": "integer", "minimum": 0, "description": description })
}

/// The named scalars declared in the schema of [`IterationRecord::extras`]
/// (name, description): the measurements the T-ball task and the skill runner
/// (`motorskill skill`) report for the noise-free θ. Other names are still written but not declared, so
/// Foxglove does not offer them in its message-path completion.
pub const EXTRAS_FIELDS: &[(&str, &str)] = &[
    (
        "distance",
        "T-ball: landing x of the ball minus the tee's x (Eq. 53), m; 0 when not hit",
    ),
    ("hit", "T-ball: 1 if the arm touched the ball, 0 otherwise"),
    (
        "tracking_rms",
        "T-ball: RMS joint tracking error of the swing, rad",
    ),
    (
        "speed_ratio",
        "skill: largest joint speed over its URDF velocity limit (<= 1, the limit is enforced)",
    ),
    (
        "effort_ratio",
        "skill: largest applied joint torque over its URDF effort limit (<= 1, the limit is enforced)",
    ),
    (
        "diverged",
        "skill and T-ball: 1 if the simulation diverged (a miss), 0 otherwise",
    ),
    (
        "objective0",
        "skill: the first objective's value in its own unit (error_m, distance_m, ...)",
    ),
];

impl LogMessage for IterationRecord {
    const SCHEMA_NAME: &'static str = "motorskill.IterationRecord";
    fn json_schema() -> Value {
        let extras: serde_json::Map<String, Value> = EXTRAS_FIELDS
            .iter()
            .map(|(name, description)| (name.to_string(), number_schema(description)))
            .collect();
        json!({
            "title": Self::SCHEMA_NAME,
            "description": "One learning iteration (one update of theta). A number that is not finite is left out.",
            "type": "object",
            "properties": {
                "iteration": count_schema("Iteration index (0 = before the first update)"),
                "rollouts": count_schema("Rollouts used so far"),
                "steps": count_schema("Simulation steps used so far"),
                "noise_free_return": number_schema("Noise-free return J(theta)"),
                "gap": number_schema("Normalised gap (J* - J(theta)) / (J* - J(theta_0)); absent when the optimum is unknown"),
                "gradient_norm": number_schema("Euclidean norm of the estimated gradient"),
                "step_size": number_schema("Step size of the update"),
                "theta": number_array_schema("Parameters theta after the update"),
                "extras": {
                    "type": "object",
                    "description": "Further named measurements of the noise-free theta",
                    "properties": extras
                }
            },
            "required": ["iteration", "rollouts", "steps"]
        })
    }
}

impl LogMessage for RolloutRecord {
    const SCHEMA_NAME: &'static str = "motorskill.RolloutRecord";
    fn json_schema() -> Value {
        json!({
            "title": Self::SCHEMA_NAME,
            "description": "Returns of one iteration's rollouts. Left out when one is not finite.",
            "type": "object",
            "properties": {
                "iteration": count_schema("Iteration index"),
                "returns": number_array_schema("Return of each rollout of the batch")
            },
            "required": ["iteration"]
        })
    }
}

impl LogMessage for TrajectoryPoint {
    const SCHEMA_NAME: &'static str = "motorskill.TrajectoryPoint";
    fn json_schema() -> Value {
        json!({
            "title": Self::SCHEMA_NAME,
            "description": "One time step of a noise-free 1-DOF movement. A number that is not finite is left out.",
            "type": "object",
            "properties": {
                "t": number_schema("Time from the start of the movement, s"),
                "q": number_schema("Position"),
                "qd": number_schema("Velocity"),
                "qdd": number_schema("Acceleration")
            }
        })
    }
}

impl LogMessage for JointStateRecord {
    const SCHEMA_NAME: &'static str = "motorskill.JointStateRecord";
    fn json_schema() -> Value {
        json!({
            "title": Self::SCHEMA_NAME,
            "description": "Joint positions of the arm at one time. A number that is not finite is left out.",
            "type": "object",
            "properties": {
                "t": number_schema("Time from the start of the movement, s"),
                "positions": number_array_schema("Joint angles in joint order, rad")
            }
        })
    }
}

/// NaN, the value of a number left out of a message.
pub fn nan() -> f64 {
    f64::NAN
}

/// Whether a number is left out of a message (NaN or ±∞).
pub fn non_finite(x: &f64) -> bool {
    !x.is_finite()
}

/// Whether an array is left out of a message (an entry is NaN or ±∞).
pub fn any_non_finite(v: &[f64]) -> bool {
    v.iter().any(|x| !x.is_finite())
}

/// Whether the extras are left out of a message (no finite entry).
fn no_finite_extras(map: &BTreeMap<String, f64>) -> bool {
    map.values().all(|x| !x.is_finite())
}

/// Serializes the finite entries of the extras (the others are left out).
fn finite_extras<S: Serializer>(map: &BTreeMap<String, f64>, s: S) -> Result<S::Ok, S::Error> {
    s.collect_map(map.iter().filter(|(_, v)| v.is_finite()))
}

/// Deserializes the extras, reading `null` values (older logs) as NaN.
fn extras_or_nan<'de, D: Deserializer<'de>>(d: D) -> Result<BTreeMap<String, f64>, D::Error> {
    let m = BTreeMap::<String, Option<f64>>::deserialize(d)?;
    Ok(m.into_iter()
        .map(|(k, v)| (k, v.unwrap_or(f64::NAN)))
        .collect())
}

/// Deserializes a number, reading `null` (how older logs wrote a non-finite
/// value) as NaN.
pub fn f64_or_nan<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// Deserializes an array of numbers, reading `null` entries as NaN.
pub fn vec_f64_or_nan<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
    let v = Vec::<Option<f64>>::deserialize(d)?;
    Ok(v.into_iter().map(|x| x.unwrap_or(f64::NAN)).collect())
}
