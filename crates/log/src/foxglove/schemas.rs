//! The official Foxglove JSON schemas, vendored, and the [`LogMessage`]
//! implementations of the Foxglove messages (under the schema names
//! Foxglove recognises).
//!
//! The `official/*.json` files next to this module are the JSON schemas of
//! the npm package `@foxglove/schemas` 2.1.0, copied verbatim (see
//! `official/README.md` for the extraction command and the MIT licence).
//! [`RunLog::add_channel_for`](crate::RunLog::add_channel_for) writes a
//! `foxglove.*` channel's schema as this exact text ([`official_schema`]),
//! so a log carries the official schema byte for byte.
//!
//! # Why vendored JSON schemas and not the `foxglove` crate
//!
//! The `foxglove` crate's message types are encoded as protobuf. Our logs
//! are JSON-encoded throughout (schema encoding `jsonschema`, message
//! encoding `json`): one encoding for every channel, our own
//! `motorskill.*` records included, readable with any JSON tool, and read
//! by Foxglove as it reads any `jsonschema` channel (its 3D panel matches
//! the `foxglove.*` schema names). Vendoring the official JSON text keeps
//! that single encoding, needs no protobuf toolchain or code generation,
//! and pins the schemas to a known release.

use serde_json::Value;

use super::geometry::{FrameTransform, FrameTransforms};
use super::scene::SceneUpdate;
use crate::channels::LogMessage;

/// The version of the npm package `@foxglove/schemas` the vendored schemas
/// were copied from.
pub const OFFICIAL_SCHEMAS_VERSION: &str = "2.1.0";

/// (schema name, vendored text) of every vendored official schema.
const OFFICIAL: &[(&str, &str)] = &[
    (
        "foxglove.ArrowPrimitive",
        include_str!("official/ArrowPrimitive.json"),
    ),
    (
        "foxglove.CubePrimitive",
        include_str!("official/CubePrimitive.json"),
    ),
    (
        "foxglove.CylinderPrimitive",
        include_str!("official/CylinderPrimitive.json"),
    ),
    (
        "foxglove.FrameTransform",
        include_str!("official/FrameTransform.json"),
    ),
    (
        "foxglove.FrameTransforms",
        include_str!("official/FrameTransforms.json"),
    ),
    (
        "foxglove.JointState",
        include_str!("official/JointState.json"),
    ),
    (
        "foxglove.JointStates",
        include_str!("official/JointStates.json"),
    ),
    (
        "foxglove.LinePrimitive",
        include_str!("official/LinePrimitive.json"),
    ),
    (
        "foxglove.SceneEntity",
        include_str!("official/SceneEntity.json"),
    ),
    (
        "foxglove.SceneEntityDeletion",
        include_str!("official/SceneEntityDeletion.json"),
    ),
    (
        "foxglove.SceneUpdate",
        include_str!("official/SceneUpdate.json"),
    ),
    (
        "foxglove.SpherePrimitive",
        include_str!("official/SpherePrimitive.json"),
    ),
    (
        "foxglove.TextPrimitive",
        include_str!("official/TextPrimitive.json"),
    ),
];

/// The vendored official JSON schema text of the Foxglove schema `name`
/// (e.g. `"foxglove.SceneUpdate"`), as in `@foxglove/schemas` 2.1.0; `None`
/// for a name that is not vendored.
pub fn official_schema(name: &str) -> Option<&'static str> {
    OFFICIAL
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, text)| *text)
}

/// The names of every vendored official schema, in name order.
pub fn official_schema_names() -> impl Iterator<Item = &'static str> {
    OFFICIAL.iter().map(|(n, _)| *n)
}

/// The vendored schema `name` parsed. Panics if it is not vendored or not
/// JSON, which the unit tests rule out for every vendored name.
pub fn official_schema_value(name: &str) -> Value {
    let text =
        official_schema(name).unwrap_or_else(|| panic!("no vendored Foxglove schema {name}"));
    serde_json::from_str(text)
        .unwrap_or_else(|e| panic!("vendored Foxglove schema {name} is not JSON: {e}"))
}

impl LogMessage for FrameTransform {
    const SCHEMA_NAME: &'static str = "foxglove.FrameTransform";
    fn json_schema() -> Value {
        official_schema_value(Self::SCHEMA_NAME)
    }
}

impl LogMessage for FrameTransforms {
    const SCHEMA_NAME: &'static str = "foxglove.FrameTransforms";
    fn json_schema() -> Value {
        official_schema_value(Self::SCHEMA_NAME)
    }
}

impl LogMessage for SceneUpdate {
    const SCHEMA_NAME: &'static str = "foxglove.SceneUpdate";
    fn json_schema() -> Value {
        official_schema_value(Self::SCHEMA_NAME)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_vendored_schema_parses_and_carries_its_name() {
        let names: Vec<&str> = official_schema_names().collect();
        let mut sorted = names.clone();
        sorted.sort_unstable();
        assert_eq!(names, sorted, "keep OFFICIAL in name order");
        for name in names {
            let text = official_schema(name).unwrap();
            assert!(
                text.ends_with("}\n"),
                "{name}: not as JSON.stringify(_, null, 2) + newline"
            );
            let v = official_schema_value(name);
            assert_eq!(v["title"], name);
            assert_eq!(v["type"], "object");
        }
        assert!(official_schema("foxglove.Nothing").is_none());
        assert!(official_schema("motorskill.IterationRecord").is_none());
    }

    #[test]
    fn message_types_use_the_vendored_schemas() {
        for (name, schema) in [
            (FrameTransform::SCHEMA_NAME, FrameTransform::json_schema()),
            (FrameTransforms::SCHEMA_NAME, FrameTransforms::json_schema()),
            (SceneUpdate::SCHEMA_NAME, SceneUpdate::json_schema()),
        ] {
            assert_eq!(schema, official_schema_value(name));
        }
    }
}
