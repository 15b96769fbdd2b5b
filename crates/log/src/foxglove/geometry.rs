//! Foxglove geometry messages: time stamps and durations, vectors,
//! quaternions, poses, colours, and the frame transforms
//! (`foxglove.FrameTransform`, `foxglove.FrameTransforms`).
//!
//! # Numbers on the wire
//!
//! The geometry of the scene comes from single-precision physics (rapier's `f32`), so the
//! coordinates, quaternions, colours and primitive sizes are held as `f64` but written as
//! the nearest `f32` in its shortest decimal form (serde_json's `ryu` for `f32`): a height
//! of `1.1f32` is written `1.1`, not `1.100000023841858`. They are still JSON numbers, as the
//! official schemas require; read back as `f64` they give the short decimal (`1.1`).

use serde::{Deserialize, Serialize, Serializer};

/// Serializes `v` as the nearest `f32`, in its shortest decimal form (non-finite → `null`,
/// serde_json's behaviour). For the `f64` fields of the scene messages.
pub(crate) fn ser_f32<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_f32(*v as f32)
}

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
        Self::from_nanos(crate::channels::seconds_to_ns(seconds))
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
    #[serde(serialize_with = "ser_f32")]
    pub x: f64,
    /// y.
    #[serde(serialize_with = "ser_f32")]
    pub y: f64,
    /// z.
    #[serde(serialize_with = "ser_f32")]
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
    #[serde(serialize_with = "ser_f32")]
    pub x: f64,
    /// y.
    #[serde(serialize_with = "ser_f32")]
    pub y: f64,
    /// z.
    #[serde(serialize_with = "ser_f32")]
    pub z: f64,
    /// w (scalar part).
    #[serde(serialize_with = "ser_f32")]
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

impl Quaternion {
    /// The conjugate (the inverse of a unit quaternion).
    pub const fn conjugate(self) -> Self {
        Quaternion {
            x: -self.x,
            y: -self.y,
            z: -self.z,
            w: self.w,
        }
    }

    /// `v` rotated by this (unit) quaternion, `q v q*`.
    pub fn rotate(self, v: Vector3) -> Vector3 {
        // t = 2 (q_v × v); v' = v + w t + q_v × t.
        let cross = |a: Vector3, b: Vector3| {
            Vector3::new(
                a.y * b.z - a.z * b.y,
                a.z * b.x - a.x * b.z,
                a.x * b.y - a.y * b.x,
            )
        };
        let qv = Vector3::new(self.x, self.y, self.z);
        let c = cross(qv, v);
        let t = Vector3::new(2.0 * c.x, 2.0 * c.y, 2.0 * c.z);
        let u = cross(qv, t);
        Vector3::new(
            v.x + self.w * t.x + u.x,
            v.y + self.w * t.y + u.y,
            v.z + self.w * t.z + u.z,
        )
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

    /// The inverse transform (orientation a unit quaternion): `T⁻¹` with `T⁻¹ · T = I`.
    pub fn inverse(self) -> Pose {
        let r = self.orientation.conjugate();
        let p = r.rotate(self.position);
        Pose::new(Vector3::new(-p.x, -p.y, -p.z), r)
    }
}

impl std::ops::Mul for Pose {
    type Output = Pose;

    /// Composition `self · o`: the pose `o`, given in the frame `self`, expressed in
    /// `self`'s parent frame. E.g. `parent.inverse() * child` is the child's pose relative to
    /// its parent when both are world poses.
    fn mul(self, o: Pose) -> Pose {
        let p = self.orientation.rotate(o.position);
        Pose::new(
            Vector3::new(
                self.position.x + p.x,
                self.position.y + p.y,
                self.position.z + p.z,
            ),
            self.orientation * o.orientation,
        )
    }
}

/// An RGBA colour, components in 0..=1 (`foxglove.Color`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Color {
    /// Red.
    #[serde(serialize_with = "ser_f32")]
    pub r: f64,
    /// Green.
    #[serde(serialize_with = "ser_f32")]
    pub g: f64,
    /// Blue.
    #[serde(serialize_with = "ser_f32")]
    pub b: f64,
    /// Alpha (1 = opaque).
    #[serde(serialize_with = "ser_f32")]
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
