//! Foxglove 3-D scene messages: the primitives (cube, sphere, cylinder,
//! arrow, line, text), [`SceneEntity`], deletions and [`SceneUpdate`].

use serde::{Deserialize, Serialize};
use serde_json::Value;

use super::geometry::{Color, Duration, Point3, Pose, Timestamp, Vector3, ser_f32};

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
    #[serde(serialize_with = "ser_f32")]
    pub bottom_scale: f64,
    /// 0..=1, top face diameter relative to the box.
    #[serde(serialize_with = "ser_f32")]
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
    #[serde(serialize_with = "ser_f32")]
    pub shaft_length: f64,
    /// Shaft diameter, m.
    #[serde(serialize_with = "ser_f32")]
    pub shaft_diameter: f64,
    /// Head length, m.
    #[serde(serialize_with = "ser_f32")]
    pub head_length: f64,
    /// Head diameter, m.
    #[serde(serialize_with = "ser_f32")]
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
    #[serde(serialize_with = "ser_f32")]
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
    #[serde(serialize_with = "ser_f32")]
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
