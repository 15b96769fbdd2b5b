//! The URDF's collision shapes of a chain's simulated links, for tasks with contact (a
//! `hit`): boxes, cylinders and spheres as they are, STL and OBJ meshes (`stl_io`,
//! `tobj`) as their convex hulls (rapier's, robust for a ball and cheap). Every shape that
//! cannot be used — a COLLADA (`.dae`) mesh, a `package://` path, a missing or malformed
//! file — is named with the reason ([`Unused`]), never dropped silently and never a reason
//! to refuse the robot.

use std::path::Path;

use nalgebra::{Isometry3, Vector3};

use super::model::{Chain, urdf_pose};

/// Largest mesh file read (bytes).
pub const MAX_MESH_BYTES: u64 = 64 << 20;

/// Most vertices kept of one mesh (more are subsampled before the hull: a hull of a
/// collision mesh needs far fewer).
pub const MAX_HULL_POINTS: usize = 20_000;

/// A collision shape's geometry, metres.
#[derive(Clone, Debug, PartialEq)]
pub enum LinkGeometry {
    /// Full side lengths.
    Box([f64; 3]),
    /// About the shape's z axis.
    Cylinder {
        /// Radius.
        radius: f64,
        /// Length.
        length: f64,
    },
    /// A sphere.
    Sphere(f64),
    /// The points of a mesh (scaled), whose convex hull collides.
    Hull(Vec<[f64; 3]>),
}

/// One collision shape of a link, placed in its body's frame.
#[derive(Clone, Debug, PartialEq)]
pub struct LinkShape {
    /// The link.
    pub link: String,
    /// Its body (0 the base, k + 1 joint k's).
    pub body: usize,
    /// The shape's pose in the body's frame.
    pub pose: Isometry3<f64>,
    /// The geometry.
    pub geometry: LinkGeometry,
    /// What the URDF names: the mesh file, or the element (`box`, ...).
    pub source: String,
}

/// A collision shape of the URDF not used, and why.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Unused {
    /// The link.
    pub link: String,
    /// What the URDF names (a mesh file, or the element).
    pub shape: String,
    /// Why it is not used.
    pub reason: String,
}

fn read_mesh(path: &Path) -> Result<Vec<[f64; 3]>, String> {
    let meta = std::fs::metadata(path).map_err(|e| e.to_string())?;
    if !meta.is_file() {
        return Err("not a regular file".into());
    }
    if meta.len() > MAX_MESH_BYTES {
        return Err(format!(
            "{} bytes, above the limit of {MAX_MESH_BYTES}",
            meta.len()
        ));
    }
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let points: Vec<[f64; 3]> = match ext.as_deref() {
        Some("stl") => {
            let mut file = std::fs::File::open(path).map_err(|e| e.to_string())?;
            let mesh = stl_io::read_stl(&mut file).map_err(|e| format!("not an STL file: {e}"))?;
            mesh.vertices
                .iter()
                .map(|v| [f64::from(v[0]), f64::from(v[1]), f64::from(v[2])])
                .collect()
        }
        Some("obj") => {
            let options = tobj::LoadOptions {
                triangulate: true,
                single_index: true,
                ..Default::default()
            };
            let (models, _) =
                tobj::load_obj(path, &options).map_err(|e| format!("not an OBJ file: {e}"))?;
            models
                .iter()
                .flat_map(|m| m.mesh.positions.chunks_exact(3))
                .map(|p| [f64::from(p[0]), f64::from(p[1]), f64::from(p[2])])
                .collect()
        }
        Some("dae") => {
            return Err(
                "COLLADA (.dae) meshes are not read: give the link an STL or OBJ collision mesh"
                    .into(),
            );
        }
        _ => return Err("not an STL or OBJ file".into()),
    };
    if points.len() < 4 || !points.iter().flatten().all(|v| v.is_finite()) {
        return Err("fewer than 4 vertices, or a non-finite one".into());
    }
    let stride = points.len().div_ceil(MAX_HULL_POINTS);
    Ok(points.into_iter().step_by(stride).collect())
}

impl Chain {
    /// The collision shapes of the simulated links (`urdf` the chain's URDF, `dir` its
    /// folder, against which mesh paths resolve), and those that cannot be used.
    pub fn collision_shapes(&self, urdf: &str, dir: &Path) -> (Vec<LinkShape>, Vec<Unused>) {
        let mut shapes = Vec::new();
        let mut unused = Vec::new();
        let Ok(robot) = urdf_rs::read_from_string(urdf) else {
            return (shapes, unused);
        };
        for link in &robot.links {
            let Some((body, link_pose)) = self.link(&link.name) else {
                continue;
            };
            for c in &link.collision {
                let pose = link_pose * urdf_pose(&c.origin);
                let (geometry, name) = match &c.geometry {
                    urdf_rs::Geometry::Box { size } => (
                        Ok(LinkGeometry::Box([size[0], size[1], size[2]])),
                        "box".to_string(),
                    ),
                    urdf_rs::Geometry::Cylinder { radius, length } => (
                        Ok(LinkGeometry::Cylinder {
                            radius: *radius,
                            length: *length,
                        }),
                        "cylinder".into(),
                    ),
                    urdf_rs::Geometry::Capsule { radius, length } => (
                        Ok(LinkGeometry::Cylinder {
                            radius: *radius,
                            length: length + 2.0 * radius,
                        }),
                        "capsule".into(),
                    ),
                    urdf_rs::Geometry::Sphere { radius } => {
                        (Ok(LinkGeometry::Sphere(*radius)), "sphere".into())
                    }
                    urdf_rs::Geometry::Mesh { filename, scale } => {
                        let s = scale.map_or([1.0; 3], |s| [s[0], s[1], s[2]]);
                        let points = if filename.contains("://") {
                            Err(
                                "a URI, not a path relative to the URDF (rewrite package:// paths)"
                                    .to_string(),
                            )
                        } else {
                            read_mesh(&dir.join(filename))
                        };
                        (
                            points.map(|p| {
                                LinkGeometry::Hull(
                                    p.into_iter()
                                        .map(|v| [v[0] * s[0], v[1] * s[1], v[2] * s[2]])
                                        .collect(),
                                )
                            }),
                            filename.clone(),
                        )
                    }
                };
                let sane = |g: &LinkGeometry| match g {
                    LinkGeometry::Box(s) => s.iter().all(|v| v.is_finite() && *v > 0.0),
                    LinkGeometry::Cylinder { radius, length } => {
                        radius.is_finite() && *radius > 0.0 && length.is_finite() && *length > 0.0
                    }
                    LinkGeometry::Sphere(r) => r.is_finite() && *r > 0.0,
                    LinkGeometry::Hull(p) => p.iter().flatten().all(|v| v.is_finite()),
                };
                match geometry {
                    Ok(g) if sane(&g) && pose.translation.vector.iter().all(|v| v.is_finite()) => {
                        shapes.push(LinkShape {
                            link: link.name.clone(),
                            body,
                            pose,
                            geometry: g,
                            source: name,
                        })
                    }
                    Ok(_) => unused.push(Unused {
                        link: link.name.clone(),
                        shape: name,
                        reason: "sizes must be finite and positive".into(),
                    }),
                    Err(reason) => unused.push(Unused {
                        link: link.name.clone(),
                        shape: name,
                        reason,
                    }),
                }
            }
        }
        (shapes, unused)
    }
}

/// The bounding radius of a shape about its origin.
pub(crate) fn bounding_radius(g: &LinkGeometry) -> f64 {
    match g {
        LinkGeometry::Box(s) => 0.5 * Vector3::from(*s).norm(),
        LinkGeometry::Cylinder { radius, length } => {
            (radius * radius + 0.25 * length * length).sqrt()
        }
        LinkGeometry::Sphere(r) => *r,
        LinkGeometry::Hull(p) => p
            .iter()
            .map(|v| Vector3::from(*v).norm())
            .fold(0.0, f64::max),
    }
}
