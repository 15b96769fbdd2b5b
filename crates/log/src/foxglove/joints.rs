//! Foxglove joint states (`foxglove.JointState`, `foxglove.JointStates`): the
//! positions and velocities of named joints at one time, as the official
//! schemas of `@foxglove/schemas` 2.1.0 define them (only `name` is required
//! per joint; absent values are left out, never written as `null`).
//!
//! Numbers are written in their shortest exact form: a value that is exactly
//! an `f32` (say, a joint angle read from rapier's single-precision state) as
//! the shortest `f32` decimal (`0.3`, not `0.30000001192092896`), any other
//! value as the shortest `f64` decimal.

use serde::{Deserialize, Serialize, Serializer};
use serde_json::Value;

use super::geometry::Timestamp;
use super::schemas::official_schema_value;
use crate::channels::LogMessage;

/// `Some(v)` in its shortest exact form (see the module doc).
fn ser_shortest<S: Serializer>(v: &Option<f64>, s: S) -> Result<S::Ok, S::Error> {
    match *v {
        Some(x) if x.is_finite() && f64::from(x as f32) == x => s.serialize_f32(x as f32),
        Some(x) => s.serialize_f64(x),
        None => s.serialize_none(),
    }
}

/// The state of one revolute or prismatic joint (`foxglove.JointState`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct JointState {
    /// Joint name (the URDF joint's name).
    pub name: String,
    /// Position: rad (revolute) or m (prismatic).
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        serialize_with = "ser_shortest"
    )]
    pub position: Option<f64>,
    /// Velocity: rad/s or m/s.
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        serialize_with = "ser_shortest"
    )]
    pub velocity: Option<f64>,
    /// Acceleration: rad/s² or m/s².
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        serialize_with = "ser_shortest"
    )]
    pub acceleration: Option<f64>,
    /// Effort: N m (revolute) or N (prismatic).
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        serialize_with = "ser_shortest"
    )]
    pub effort: Option<f64>,
}

impl JointState {
    /// Joint `name` at `position` moving at `velocity`.
    pub fn new(name: impl Into<String>, position: f64, velocity: f64) -> Self {
        JointState {
            name: name.into(),
            position: Some(position),
            velocity: Some(velocity),
            acceleration: None,
            effort: None,
        }
    }
}

/// The states of a set of joints at one time (`foxglove.JointStates`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct JointStates {
    /// Time of the states.
    pub timestamp: Timestamp,
    /// One state per joint.
    pub joints: Vec<JointState>,
}

impl JointStates {
    /// The joints `names` at `positions` with `velocities` (zipped; extra
    /// entries of the longer slices are ignored), at `timestamp`.
    pub fn from_slices(
        timestamp: Timestamp,
        names: &[String],
        positions: &[f64],
        velocities: &[f64],
    ) -> Self {
        JointStates {
            timestamp,
            joints: names
                .iter()
                .zip(positions)
                .zip(velocities)
                .map(|((n, &q), &qd)| JointState::new(n.clone(), q, qd))
                .collect(),
        }
    }
}

impl LogMessage for JointState {
    const SCHEMA_NAME: &'static str = "foxglove.JointState";
    fn json_schema() -> Value {
        official_schema_value(Self::SCHEMA_NAME)
    }
}

impl LogMessage for JointStates {
    const SCHEMA_NAME: &'static str = "foxglove.JointStates";
    fn json_schema() -> Value {
        official_schema_value(Self::SCHEMA_NAME)
    }
}
