//! JSON schemas of the Foxglove messages, built from the same blocks as the
//! official ones, and their [`LogMessage`] implementations (the schema
//! names Foxglove recognises).

use serde_json::{Value, json};

use super::geometry::{FrameTransform, FrameTransforms};
use super::scene::SceneUpdate;
use crate::log::channels::LogMessage;

fn time_schema(title: &str, description: &str) -> Value {
    let sec = if title == "time" {
        json!({ "type": "integer", "minimum": 0 })
    } else {
        json!({ "type": "integer" })
    };
    json!({
        "type": "object",
        "title": title,
        "properties": {
            "sec": sec,
            "nsec": { "type": "integer", "minimum": 0, "maximum": 999_999_999 }
        },
        "description": description
    })
}

fn xyz_schema(title: &str, description: &str) -> Value {
    json!({
        "title": title,
        "description": description,
        "type": "object",
        "properties": {
            "x": { "type": "number", "description": "x coordinate" },
            "y": { "type": "number", "description": "y coordinate" },
            "z": { "type": "number", "description": "z coordinate" }
        },
        "required": ["x", "y", "z"]
    })
}

fn quaternion_schema(description: &str) -> Value {
    json!({
        "title": "foxglove.Quaternion",
        "description": description,
        "type": "object",
        "properties": {
            "x": { "type": "number", "description": "x value" },
            "y": { "type": "number", "description": "y value" },
            "z": { "type": "number", "description": "z value" },
            "w": { "type": "number", "description": "w value" }
        },
        "required": ["x", "y", "z", "w"]
    })
}

fn pose_schema(description: &str) -> Value {
    json!({
        "title": "foxglove.Pose",
        "description": description,
        "type": "object",
        "properties": {
            "position": xyz_schema("foxglove.Vector3", "Point denoting position in 3D space"),
            "orientation": quaternion_schema("Quaternion denoting orientation in 3D space")
        },
        "required": ["position", "orientation"]
    })
}

fn color_schema(description: &str) -> Value {
    json!({
        "title": "foxglove.Color",
        "description": description,
        "type": "object",
        "properties": {
            "r": { "type": "number", "description": "Red value between 0 and 1" },
            "g": { "type": "number", "description": "Green value between 0 and 1" },
            "b": { "type": "number", "description": "Blue value between 0 and 1" },
            "a": { "type": "number", "description": "Alpha value between 0 and 1" }
        },
        "required": ["r", "g", "b", "a"]
    })
}

fn array_of(items: Value, description: &str) -> Value {
    json!({ "type": "array", "items": items, "description": description })
}

fn frame_transform_schema() -> Value {
    json!({
        "title": "foxglove.FrameTransform",
        "description": "A transform between two reference frames in 3D space",
        "type": "object",
        "properties": {
            "timestamp": time_schema("time", "Timestamp of transform"),
            "parent_frame_id": { "type": "string", "description": "Name of the parent frame" },
            "child_frame_id": { "type": "string", "description": "Name of the child frame" },
            "translation": xyz_schema("foxglove.Vector3", "Translation component of the transform"),
            "rotation": quaternion_schema("Rotation component of the transform")
        },
        "required": ["timestamp", "parent_frame_id", "child_frame_id", "translation", "rotation"]
    })
}

fn posed_primitive(title: &str, description: &str, extra: Value, required: &[&str]) -> Value {
    let mut properties = json!({
        "pose": pose_schema("Position and orientation of the primitive"),
        "color": color_schema("Color of the primitive")
    });
    if let (Some(p), Value::Object(extra)) = (properties.as_object_mut(), extra) {
        p.extend(extra);
    }
    json!({
        "title": title,
        "description": description,
        "type": "object",
        "properties": properties,
        "required": required
    })
}

fn scene_entity_schema() -> Value {
    let size = || xyz_schema("foxglove.Vector3", "Size along each axis");
    let cube = posed_primitive(
        "foxglove.CubePrimitive",
        "A primitive representing a cube or rectangular prism",
        json!({ "size": size() }),
        &["pose", "size", "color"],
    );
    let sphere = posed_primitive(
        "foxglove.SpherePrimitive",
        "A primitive representing a sphere or ellipsoid",
        json!({ "size": size() }),
        &["pose", "size", "color"],
    );
    let cylinder = posed_primitive(
        "foxglove.CylinderPrimitive",
        "A primitive representing a cylinder, elliptic cylinder, or truncated cone",
        json!({
            "size": size(),
            "bottom_scale": { "type": "number", "description": "0-1, ratio of the bottom face diameter" },
            "top_scale": { "type": "number", "description": "0-1, ratio of the top face diameter" }
        }),
        &["pose", "size", "bottom_scale", "top_scale", "color"],
    );
    let arrow = posed_primitive(
        "foxglove.ArrowPrimitive",
        "A primitive representing an arrow",
        json!({
            "shaft_length": { "type": "number" },
            "shaft_diameter": { "type": "number" },
            "head_length": { "type": "number" },
            "head_diameter": { "type": "number" }
        }),
        &[
            "pose",
            "shaft_length",
            "shaft_diameter",
            "head_length",
            "head_diameter",
            "color",
        ],
    );
    let line = posed_primitive(
        "foxglove.LinePrimitive",
        "A primitive representing a series of points connected by lines",
        json!({
            "type": {
                "title": "foxglove.LineType",
                "description": "Drawing primitive to use for lines",
                "oneOf": [
                    { "title": "LINE_STRIP", "const": 0 },
                    { "title": "LINE_LOOP", "const": 1 },
                    { "title": "LINE_LIST", "const": 2 }
                ]
            },
            "thickness": { "type": "number" },
            "scale_invariant": { "type": "boolean" },
            "points": array_of(xyz_schema("foxglove.Point3", "A point in 3D space"), "Points along the line"),
            "colors": array_of(color_schema("A color in RGBA format"), "Per-point colors"),
            "indices": array_of(json!({ "type": "integer", "minimum": 0 }), "Indices into points")
        }),
        &[
            "type",
            "pose",
            "thickness",
            "scale_invariant",
            "points",
            "color",
            "colors",
            "indices",
        ],
    );
    let text = posed_primitive(
        "foxglove.TextPrimitive",
        "A primitive representing a text label",
        json!({
            "billboard": { "type": "boolean" },
            "font_size": { "type": "number" },
            "scale_invariant": { "type": "boolean" },
            "text": { "type": "string" }
        }),
        &[
            "pose",
            "billboard",
            "font_size",
            "scale_invariant",
            "color",
            "text",
        ],
    );
    json!({
        "title": "foxglove.SceneEntity",
        "description": "A visual element in a 3D scene",
        "type": "object",
        "properties": {
            "timestamp": time_schema("time", "Timestamp of the entity"),
            "frame_id": { "type": "string", "description": "Frame of reference" },
            "id": { "type": "string", "description": "Identifier for the entity" },
            "lifetime": time_schema("duration", "Lifetime relative to timestamp; zero is forever"),
            "frame_locked": { "type": "boolean" },
            "metadata": array_of(json!({
                "title": "foxglove.KeyValuePair",
                "type": "object",
                "properties": { "key": { "type": "string" }, "value": { "type": "string" } },
                "required": ["key", "value"]
            }), "Additional user-provided metadata"),
            "arrows": array_of(arrow, "Arrow primitives"),
            "cubes": array_of(cube, "Cube primitives"),
            "spheres": array_of(sphere, "Sphere primitives"),
            "cylinders": array_of(cylinder, "Cylinder primitives"),
            "lines": array_of(line, "Line primitives"),
            "triangles": array_of(json!({ "title": "foxglove.TriangleListPrimitive", "type": "object" }), "Triangle list primitives"),
            "texts": array_of(text, "Text primitives"),
            "models": array_of(json!({ "title": "foxglove.ModelPrimitive", "type": "object" }), "Model primitives")
        },
        "required": ["timestamp", "frame_id", "id", "lifetime", "frame_locked", "metadata",
                     "arrows", "cubes", "spheres", "cylinders", "lines", "triangles", "texts", "models"]
    })
}

impl LogMessage for FrameTransform {
    const SCHEMA_NAME: &'static str = "foxglove.FrameTransform";
    fn json_schema() -> Value {
        frame_transform_schema()
    }
}

impl LogMessage for FrameTransforms {
    const SCHEMA_NAME: &'static str = "foxglove.FrameTransforms";
    fn json_schema() -> Value {
        json!({
            "title": Self::SCHEMA_NAME,
            "description": "An array of FrameTransform messages",
            "type": "object",
            "properties": {
                "transforms": array_of(frame_transform_schema(), "Array of transforms")
            },
            "required": ["transforms"]
        })
    }
}

impl LogMessage for SceneUpdate {
    const SCHEMA_NAME: &'static str = "foxglove.SceneUpdate";
    fn json_schema() -> Value {
        let deletion = json!({
            "title": "foxglove.SceneEntityDeletion",
            "description": "Command to remove previously published entities",
            "type": "object",
            "properties": {
                "timestamp": time_schema("time", "Only matching entities earlier than this are deleted"),
                "type": {
                    "title": "foxglove.SceneEntityDeletionType",
                    "oneOf": [
                        { "title": "MATCHING_ID", "const": 0 },
                        { "title": "ALL", "const": 1 }
                    ]
                },
                "id": { "type": "string" }
            },
            "required": ["timestamp", "type", "id"]
        });
        json!({
            "title": Self::SCHEMA_NAME,
            "description": "An update to the entities displayed in a 3D scene",
            "type": "object",
            "properties": {
                "deletions": array_of(deletion, "Scene entities to delete"),
                "entities": array_of(scene_entity_schema(), "Scene entities to add or replace")
            },
            "required": ["deletions", "entities"]
        })
    }
}
