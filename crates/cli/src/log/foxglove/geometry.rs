//! Foxglove geometry messages: time stamps and durations, vectors,
//! quaternions, poses, colours, and the frame transforms
//! (`foxglove.FrameTransform`, `foxglove.FrameTransforms`).

use serde::{Deserialize, Serialize};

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
        Self::from_nanos(crate::log::channels::seconds_to_ns(seconds))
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
