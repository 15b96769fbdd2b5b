//! Foxglove scene messages (JSON encoding) for the T-ball swing (Section 5.2).
//!
//! Serde structs whose JSON matches the official Foxglove schemas
//! (<https://github.com/foxglove/foxglove-sdk/tree/main/schemas/jsonschema>)
//! `foxglove.FrameTransform`, `foxglove.FrameTransforms` and
//! `foxglove.SceneUpdate`, with JSON schemas under those exact names (Foxglove's
//! 3D panel recognises the messages by schema name). The schemas are written
//! here from the official field lists; optional fields we never send
//! (`message_id`, `lineage`, models' data) are left out.
//!
//! A typical scene: one [`FrameTransforms`] per time step with the chain
//! `world → link1 → … → link7` (and `world → ball`), and a [`SceneUpdate`]
//! logged once at time 0 with one `frame_locked` [`SceneEntity`] per link
//! (a cylinder or cube in the link's frame) and the ball (a sphere), so the
//! primitives follow their frames as the transforms play back.
//!
//! # Example
//!
//! ```ignore
//! let tf = add_frame_transforms_channel(&mut log, "/tf")?;
//! let scene = add_scene_update_channel(&mut log, "/scene")?;
//! write_frame_transforms(&mut log, tf, &FrameTransforms { transforms })?;
//! write_scene_update(&mut log, scene, &update)?;
//! ```

use serde::{Deserialize, Serialize};
use serde_json::{Value, json};

use crate::mcaplog::{ChannelId, LogError, LogMessage, RunLog};

/// A time stamp `{sec, nsec}` (Foxglove `time`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
pub struct Timestamp {
    /// Whole seconds.
    pub sec: u32,
    /// Nanoseconds, 0..=999 999 999.
    pub nsec: u32,
}

impl Timestamp {
    /// From seconds of the simulated clock (negative and NaN → 0; saturates at
    /// `u32::MAX` seconds).
    pub fn from_secs_f64(seconds: f64) -> Self {
        Self::from_nanos(crate::mcaplog::seconds_to_ns(seconds))
    }

    /// From nanoseconds.
    pub fn from_nanos(ns: u64) -> Self {
        let sec = ns / 1_000_000_000;
        match u32::try_from(sec) {
            Ok(sec) => Timestamp {
                sec,
                nsec: (ns % 1_000_000_000) as u32,
            },
            Err(_) => Timestamp {
                sec: u32::MAX,
                nsec: 999_999_999,
            },
        }
    }

    /// Nanoseconds since 0 (the MCAP log time of this stamp).
    pub fn as_nanos(self) -> u64 {
        u64::from(self.sec) * 1_000_000_000 + u64::from(self.nsec)
    }
}

/// A signed duration `{sec, nsec}` (Foxglove `duration`); zero means "forever"
/// as an entity lifetime.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Duration {
    /// Whole seconds.
    pub sec: i32,
    /// Nanoseconds, 0..=999 999 999.
    pub nsec: u32,
}

/// A 3-vector (`foxglove.Vector3`, also the shape of `foxglove.Point3`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Vector3 {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
}

impl Vector3 {
    /// `(x, y, z)`.
    pub const fn new(x: f64, y: f64, z: f64) -> Self {
        Vector3 { x, y, z }
    }
}

/// A point in 3D space (`foxglove.Point3`; same JSON as [`Vector3`]).
pub type Point3 = Vector3;

/// A rotation quaternion (`foxglove.Quaternion`), `w` the scalar part.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
    /// w (scalar part).
    pub w: f64,
}

impl Quaternion {
    /// The identity rotation.
    pub const IDENTITY: Quaternion = Quaternion {
        x: 0.0,
        y: 0.0,
        z: 0.0,
        w: 1.0,
    };

    /// Rotation by `angle` (rad) about `axis` (need not be normalised; a zero
    /// axis gives the identity).
    pub fn from_axis_angle(axis: Vector3, angle: f64) -> Self {
        let n = (axis.x * axis.x + axis.y * axis.y + axis.z * axis.z).sqrt();
        if n == 0.0 || !n.is_finite() {
            return Self::IDENTITY;
        }
        let (s, c) = (0.5 * angle).sin_cos();
        Quaternion {
            x: axis.x / n * s,
            y: axis.y / n * s,
            z: axis.z / n * s,
            w: c,
        }
    }
}

impl std::ops::Mul for Quaternion {
    type Output = Quaternion;

    /// Hamilton product `self ⊗ o` (rotate by `o` first, then by `self`).
    fn mul(self, o: Quaternion) -> Quaternion {
        Quaternion {
            w: self.w * o.w - self.x * o.x - self.y * o.y - self.z * o.z,
            x: self.w * o.x + self.x * o.w + self.y * o.z - self.z * o.y,
            y: self.w * o.y - self.x * o.z + self.y * o.w + self.z * o.x,
            z: self.w * o.z + self.x * o.y - self.y * o.x + self.z * o.w,
        }
    }
}

impl Default for Quaternion {
    fn default() -> Self {
        Self::IDENTITY
    }
}

/// A position and orientation (`foxglove.Pose`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// Position.
    pub position: Vector3,
    /// Orientation.
    pub orientation: Quaternion,
}

impl Pose {
    /// A pose from position and orientation.
    pub const fn new(position: Vector3, orientation: Quaternion) -> Self {
        Pose {
            position,
            orientation,
        }
    }

    /// The identity pose (origin, no rotation).
    pub const IDENTITY: Pose = Pose {
        position: Vector3::new(0.0, 0.0, 0.0),
        orientation: Quaternion::IDENTITY,
    };
}

/// An RGBA colour, components in 0..=1 (`foxglove.Color`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Color {
    /// Red.
    pub r: f64,
    /// Green.
    pub g: f64,
    /// Blue.
    pub b: f64,
    /// Alpha (1 = opaque).
    pub a: f64,
}

impl Color {
    /// A colour from its components.
    pub const fn rgba(r: f64, g: f64, b: f64, a: f64) -> Self {
        Color { r, g, b, a }
    }
}

/// Pose of a child frame in its parent frame (`foxglove.FrameTransform`):
/// a point p in the child frame is `translation + rotation · p` in the parent.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrameTransform {
    /// Time of the transform.
    pub timestamp: Timestamp,
    /// Parent frame name (e.g. `"world"`).
    pub parent_frame_id: String,
    /// Child frame name (e.g. `"link3"`).
    pub child_frame_id: String,
    /// Child origin in the parent frame.
    pub translation: Vector3,
    /// Child orientation in the parent frame.
    pub rotation: Quaternion,
}

/// Several transforms in one message (`foxglove.FrameTransforms`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct FrameTransforms {
    /// The transforms.
    pub transforms: Vec<FrameTransform>,
}

/// A box (`foxglove.CubePrimitive`), `pose` at its centre.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CubePrimitive {
    /// Centre and orientation.
    pub pose: Pose,
    /// Edge lengths along the box's axes, m.
    pub size: Vector3,
    /// Colour.
    pub color: Color,
}

/// A sphere or ellipsoid (`foxglove.SpherePrimitive`), `pose` at its centre.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SpherePrimitive {
    /// Centre and orientation.
    pub pose: Pose,
    /// Diameters along the axes, m.
    pub size: Vector3,
    /// Colour.
    pub color: Color,
}

/// A cylinder or truncated cone along its z axis (`foxglove.CylinderPrimitive`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CylinderPrimitive {
    /// Centre and orientation (flat faces perpendicular to z).
    pub pose: Pose,
    /// Size of the bounding box (x, y diameters, z length), m.
    pub size: Vector3,
    /// 0..=1, bottom face diameter relative to the box.
    pub bottom_scale: f64,
    /// 0..=1, top face diameter relative to the box.
    pub top_scale: f64,
    /// Colour.
    pub color: Color,
}

/// An arrow along its +x axis (`foxglove.ArrowPrimitive`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ArrowPrimitive {
    /// Tail position and orientation.
    pub pose: Pose,
    /// Shaft length, m.
    pub shaft_length: f64,
    /// Shaft diameter, m.
    pub shaft_diameter: f64,
    /// Head length, m.
    pub head_length: f64,
    /// Head diameter, m.
    pub head_diameter: f64,
    /// Colour.
    pub color: Color,
}

/// How the points of a [`LinePrimitive`] are joined (`foxglove.LineType`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LineType {
    /// 0-1, 1-2, …
    #[default]
    Strip,
    /// A closed polygon.
    Loop,
    /// Separate segments 0-1, 2-3, …
    List,
}

impl Serialize for LineType {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_u8(match self {
            LineType::Strip => 0,
            LineType::Loop => 1,
            LineType::List => 2,
        })
    }
}

impl<'de> Deserialize<'de> for LineType {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        match u8::deserialize(d)? {
            0 => Ok(LineType::Strip),
            1 => Ok(LineType::Loop),
            2 => Ok(LineType::List),
            n => Err(serde::de::Error::custom(format!("invalid line type {n}"))),
        }
    }
}

/// A polyline (`foxglove.LinePrimitive`), e.g. the ball's flight path.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LinePrimitive {
    /// How the points are joined.
    #[serde(rename = "type")]
    pub line_type: LineType,
    /// Origin of the points.
    pub pose: Pose,
    /// Line thickness (m, or pixels if `scale_invariant`).
    pub thickness: f64,
    /// Thickness in screen pixels rather than metres.
    pub scale_invariant: bool,
    /// The points.
    pub points: Vec<Point3>,
    /// Colour of the whole line (ignored if `colors` is non-empty).
    pub color: Color,
    /// Per-point colours (empty or one per point).
    pub colors: Vec<Color>,
    /// Indices into `points` (empty: all points in order).
    pub indices: Vec<u32>,
}

/// A text label (`foxglove.TextPrimitive`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TextPrimitive {
    /// Position and orientation.
    pub pose: Pose,
    /// Always face the camera.
    pub billboard: bool,
    /// Font size (m, or pixels if `scale_invariant`).
    pub font_size: f64,
    /// Size in screen pixels rather than metres.
    pub scale_invariant: bool,
    /// Colour.
    pub color: Color,
    /// The text.
    pub text: String,
}

/// A key-value pair (`foxglove.KeyValuePair`).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct KeyValuePair {
    /// Key.
    pub key: String,
    /// Value.
    pub value: String,
}

/// A visual element made of primitives sharing one frame
/// (`foxglove.SceneEntity`). Triangle lists and models are not supported and
/// always written as empty arrays.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SceneEntity {
    /// Time of the entity.
    pub timestamp: Timestamp,
    /// Frame of reference of the primitives' poses.
    pub frame_id: String,
    /// Identifier; a new entity with the same id replaces the old one.
    pub id: String,
    /// Lifetime after `timestamp`; zero = until replaced or deleted.
    pub lifetime: Duration,
    /// Follow `frame_id` as it moves (true) or stay fixed in the fixed frame.
    pub frame_locked: bool,
    /// User metadata (unique keys).
    pub metadata: Vec<KeyValuePair>,
    /// Arrows.
    pub arrows: Vec<ArrowPrimitive>,
    /// Boxes.
    pub cubes: Vec<CubePrimitive>,
    /// Spheres.
    pub spheres: Vec<SpherePrimitive>,
    /// Cylinders.
    pub cylinders: Vec<CylinderPrimitive>,
    /// Lines.
    pub lines: Vec<LinePrimitive>,
    /// Triangle lists (unsupported, always empty).
    pub triangles: Vec<Value>,
    /// Texts.
    pub texts: Vec<TextPrimitive>,
    /// Models (unsupported, always empty).
    pub models: Vec<Value>,
}

impl SceneEntity {
    /// An empty, permanent, frame-locked entity `id` in `frame_id` at `timestamp`;
    /// push primitives onto its public fields.
    pub fn new(timestamp: Timestamp, frame_id: impl Into<String>, id: impl Into<String>) -> Self {
        SceneEntity {
            timestamp,
            frame_id: frame_id.into(),
            id: id.into(),
            lifetime: Duration::default(),
            frame_locked: true,
            metadata: Vec::new(),
            arrows: Vec::new(),
            cubes: Vec::new(),
            spheres: Vec::new(),
            cylinders: Vec::new(),
            lines: Vec::new(),
            triangles: Vec::new(),
            texts: Vec::new(),
            models: Vec::new(),
        }
    }
}

/// What a [`SceneEntityDeletion`] removes (`foxglove.SceneEntityDeletionType`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DeletionType {
    /// The entity with the given id.
    MatchingId,
    /// All entities on the topic.
    All,
}

impl Serialize for DeletionType {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_u8(match self {
            DeletionType::MatchingId => 0,
            DeletionType::All => 1,
        })
    }
}

impl<'de> Deserialize<'de> for DeletionType {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        match u8::deserialize(d)? {
            0 => Ok(DeletionType::MatchingId),
            1 => Ok(DeletionType::All),
            n => Err(serde::de::Error::custom(format!(
                "invalid deletion type {n}"
            ))),
        }
    }
}

/// Removes earlier entities (`foxglove.SceneEntityDeletion`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SceneEntityDeletion {
    /// Only matching entities earlier than this are deleted.
    pub timestamp: Timestamp,
    /// Which entities.
    #[serde(rename = "type")]
    pub deletion_type: DeletionType,
    /// Entity id for [`DeletionType::MatchingId`].
    pub id: String,
}

/// An update of a 3D scene (`foxglove.SceneUpdate`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SceneUpdate {
    /// Deletions, applied before the entities are added.
    pub deletions: Vec<SceneEntityDeletion>,
    /// Entities to add or replace.
    pub entities: Vec<SceneEntity>,
}

// ---- JSON schemas, built from the same blocks as the official ones ----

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

/// Adds a `foxglove.FrameTransforms` channel on `topic` (e.g. `"/tf"`).
pub fn add_frame_transforms_channel(log: &mut RunLog, topic: &str) -> Result<ChannelId, LogError> {
    log.add_channel_for::<FrameTransforms>(topic)
}

/// Adds a `foxglove.SceneUpdate` channel on `topic` (e.g. `"/scene"`).
pub fn add_scene_update_channel(log: &mut RunLog, topic: &str) -> Result<ChannelId, LogError> {
    log.add_channel_for::<SceneUpdate>(topic)
}

/// Writes `transforms` on `channel`, logged at the earliest transform's
/// timestamp (0 if empty).
pub fn write_frame_transforms(
    log: &mut RunLog,
    channel: ChannelId,
    transforms: &FrameTransforms,
) -> Result<(), LogError> {
    let time = transforms
        .transforms
        .iter()
        .map(|t| t.timestamp.as_nanos())
        .min()
        .unwrap_or(0);
    log.write(channel, time, transforms)
}

/// Writes `update` on `channel`, logged at the earliest entity or deletion
/// timestamp (0 if empty).
pub fn write_scene_update(
    log: &mut RunLog,
    channel: ChannelId,
    update: &SceneUpdate,
) -> Result<(), LogError> {
    let time = update
        .entities
        .iter()
        .map(|e| e.timestamp.as_nanos())
        .chain(update.deletions.iter().map(|d| d.timestamp.as_nanos()))
        .min()
        .unwrap_or(0);
    log.write(channel, time, update)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn approx(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12
    }

    #[test]
    fn frame_transform_json_has_the_official_fields() {
        let tf = FrameTransform {
            timestamp: Timestamp::from_secs_f64(1.25),
            parent_frame_id: "world".into(),
            child_frame_id: "link1".into(),
            translation: Vector3::new(1.0, 2.0, 3.0),
            rotation: Quaternion::IDENTITY,
        };
        let v = serde_json::to_value(&tf).unwrap();
        assert_eq!(v["timestamp"], json!({ "sec": 1, "nsec": 250_000_000 }));
        assert_eq!(v["parent_frame_id"], "world");
        assert_eq!(v["translation"], json!({ "x": 1.0, "y": 2.0, "z": 3.0 }));
        assert_eq!(
            v["rotation"],
            json!({ "x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0 })
        );
    }

    /// Every property that a message serializes is declared in its schema and
    /// every required schema property is present (recursively).
    fn check_against_schema(value: &Value, schema: &Value, path: &str) {
        match value {
            Value::Object(map) => {
                let props = schema["properties"]
                    .as_object()
                    .unwrap_or_else(|| panic!("{path}: schema has no properties"));
                for (k, v) in map {
                    let sub = props
                        .get(k)
                        .unwrap_or_else(|| panic!("{path}.{k} not in schema"));
                    check_against_schema(v, sub, &format!("{path}.{k}"));
                }
                if let Some(req) = schema["required"].as_array() {
                    for r in req {
                        let r = r.as_str().unwrap();
                        assert!(map.contains_key(r), "{path}: required {r} missing");
                    }
                }
            }
            Value::Array(items) => {
                assert_eq!(schema["type"], "array", "{path}");
                for (i, item) in items.iter().enumerate() {
                    check_against_schema(item, &schema["items"], &format!("{path}[{i}]"));
                }
            }
            Value::Number(_) => {
                let ok = schema["type"] == "number"
                    || schema["type"] == "integer"
                    || schema.get("oneOf").is_some();
                assert!(ok, "{path}: number against {schema}");
            }
            Value::String(_) => assert_eq!(schema["type"], "string", "{path}"),
            Value::Bool(_) => assert_eq!(schema["type"], "boolean", "{path}"),
            Value::Null => panic!("{path}: null"),
        }
    }

    fn sample_scene() -> SceneUpdate {
        let t = Timestamp::from_secs_f64(0.5);
        let mut link = SceneEntity::new(t, "link1", "link1");
        link.cylinders.push(CylinderPrimitive {
            pose: Pose::new(Vector3::new(0.0, 0.0, 0.15), Quaternion::IDENTITY),
            size: Vector3::new(0.1, 0.1, 0.3),
            bottom_scale: 1.0,
            top_scale: 1.0,
            color: Color::rgba(0.6, 0.6, 0.7, 1.0),
        });
        link.cubes.push(CubePrimitive {
            pose: Pose::IDENTITY,
            size: Vector3::new(0.05, 0.05, 0.05),
            color: Color::rgba(1.0, 0.0, 0.0, 1.0),
        });
        link.metadata.push(KeyValuePair {
            key: "joint".into(),
            value: "1".into(),
        });
        let mut ball = SceneEntity::new(Timestamp::from_secs_f64(0.25), "ball", "ball");
        ball.spheres.push(SpherePrimitive {
            pose: Pose::IDENTITY,
            size: Vector3::new(0.07, 0.07, 0.07),
            color: Color::rgba(1.0, 1.0, 1.0, 1.0),
        });
        ball.lines.push(LinePrimitive {
            line_type: LineType::Strip,
            pose: Pose::IDENTITY,
            thickness: 2.0,
            scale_invariant: true,
            points: vec![Vector3::new(0.0, 0.0, 0.0), Vector3::new(1.0, 0.0, 0.5)],
            color: Color::rgba(0.0, 0.0, 1.0, 1.0),
            colors: vec![],
            indices: vec![],
        });
        ball.arrows.push(ArrowPrimitive {
            pose: Pose::IDENTITY,
            shaft_length: 0.3,
            shaft_diameter: 0.01,
            head_length: 0.05,
            head_diameter: 0.03,
            color: Color::rgba(0.0, 1.0, 0.0, 1.0),
        });
        ball.texts.push(TextPrimitive {
            pose: Pose::IDENTITY,
            billboard: true,
            font_size: 12.0,
            scale_invariant: true,
            color: Color::rgba(0.0, 0.0, 0.0, 1.0),
            text: "4.8 m".into(),
        });
        SceneUpdate {
            deletions: vec![SceneEntityDeletion {
                timestamp: t,
                deletion_type: DeletionType::All,
                id: String::new(),
            }],
            entities: vec![link, ball],
        }
    }

    #[test]
    fn messages_match_their_schemas() {
        let scene = serde_json::to_value(sample_scene()).unwrap();
        check_against_schema(&scene, &SceneUpdate::json_schema(), "SceneUpdate");
        assert_eq!(scene["entities"][1]["lines"][0]["type"], 0);
        assert_eq!(scene["deletions"][0]["type"], 1);
        let tfs = FrameTransforms {
            transforms: vec![FrameTransform {
                timestamp: Timestamp::default(),
                parent_frame_id: "world".into(),
                child_frame_id: "ball".into(),
                translation: Vector3::default(),
                rotation: Quaternion::default(),
            }],
        };
        let v = serde_json::to_value(&tfs).unwrap();
        check_against_schema(&v, &FrameTransforms::json_schema(), "FrameTransforms");
        assert_eq!(
            FrameTransforms::json_schema()["title"],
            "foxglove.FrameTransforms"
        );
        assert_eq!(SceneUpdate::json_schema()["title"], "foxglove.SceneUpdate");
    }

    #[test]
    fn scene_round_trips_through_json() {
        let scene = sample_scene();
        let text = serde_json::to_string(&scene).unwrap();
        let back: SceneUpdate = serde_json::from_str(&text).unwrap();
        assert_eq!(back, scene);
    }

    #[test]
    fn quaternion_helpers() {
        let q = Quaternion::from_axis_angle(Vector3::new(0.0, 0.0, 2.0), std::f64::consts::PI);
        assert!(approx(q.z, 1.0) && approx(q.w, 0.0));
        let half = Quaternion::from_axis_angle(Vector3::new(0.0, 0.0, 1.0), 0.5);
        let full = half * half;
        let direct = Quaternion::from_axis_angle(Vector3::new(0.0, 0.0, 1.0), 1.0);
        assert!(approx(full.z, direct.z) && approx(full.w, direct.w));
        assert_eq!(
            Quaternion::from_axis_angle(Vector3::default(), 1.0),
            Quaternion::IDENTITY
        );
    }

    #[test]
    fn timestamps_convert() {
        assert_eq!(
            Timestamp::from_secs_f64(2.000_000_001),
            Timestamp { sec: 2, nsec: 1 }
        );
        assert_eq!(Timestamp { sec: 3, nsec: 5 }.as_nanos(), 3_000_000_005);
        assert_eq!(Timestamp::from_secs_f64(-1.0), Timestamp::default());
        assert_eq!(Timestamp::from_nanos(u64::MAX).sec, u32::MAX);
    }

    #[test]
    fn scene_and_transforms_are_logged_with_foxglove_schemas() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("tball.mcap");
        let mut log = RunLog::create(&path, &json!({}), "v").unwrap();
        let tf = add_frame_transforms_channel(&mut log, "/tf").unwrap();
        let scene = add_scene_update_channel(&mut log, "/scene").unwrap();
        for k in 0..4 {
            let transforms = FrameTransforms {
                transforms: vec![FrameTransform {
                    timestamp: Timestamp::from_secs_f64(k as f64 * 0.01),
                    parent_frame_id: "world".into(),
                    child_frame_id: "ball".into(),
                    translation: Vector3::new(k as f64, 0.0, 0.0),
                    rotation: Quaternion::IDENTITY,
                }],
            };
            write_frame_transforms(&mut log, tf, &transforms).unwrap();
        }
        write_scene_update(&mut log, scene, &sample_scene()).unwrap();
        log.finish().unwrap();

        let bytes = std::fs::read(&path).unwrap();
        let mut seen = Vec::new();
        for msg in mcap::MessageStream::new(&bytes).unwrap() {
            let msg = msg.unwrap();
            let schema = msg.channel.schema.as_ref().unwrap();
            assert_eq!(schema.encoding, "jsonschema");
            assert_eq!(msg.channel.message_encoding, "json");
            let parsed: Value = serde_json::from_slice(&schema.data).unwrap();
            assert_eq!(parsed["title"], Value::String(schema.name.clone()));
            seen.push((schema.name.clone(), msg.log_time));
        }
        assert_eq!(seen.len(), 5);
        assert_eq!(
            seen[2],
            ("foxglove.FrameTransforms".to_string(), 20_000_000)
        );
        // The scene is logged at its earliest timestamp (the ball, 0.25 s).
        assert_eq!(seen[4], ("foxglove.SceneUpdate".to_string(), 250_000_000));
    }
}
