//! The URDF's collision shapes of a chain's simulated links, for tasks with contact (a
//! `hit`): boxes, cylinders and spheres as they are, STL, OBJ and COLLADA (`.dae`) meshes
//! (`stl_io`, `tobj`, `dae-parser`) as their convex hulls (rapier's, robust for a ball and
//! cheap). A COLLADA file gives the vertices of every geometry its visual scene instances,
//! placed by the scene's node transforms and scaled by its `<unit meter>` (its `<up_axis>`
//! is not applied, as in ROS's own loaders: see `read_dae`). Every shape that cannot be
//! used — a `package://` path, a missing or malformed file — is named with the reason
//! ([`Unused`]), never dropped silently and never a reason to refuse the robot.

use std::collections::HashMap;
use std::path::Path;

use nalgebra::{Isometry3, Matrix4, Point3, Rotation3, Unit, Vector3};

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
        Some("dae") => read_dae(path)?,
        _ => return Err("not an STL, OBJ or COLLADA (.dae) file".into()),
    };
    if points.len() < 4 || !points.iter().flatten().all(|v| v.is_finite()) {
        return Err("fewer than 4 vertices, or a non-finite one".into());
    }
    let stride = points.len().div_ceil(MAX_HULL_POINTS);
    Ok(points.into_iter().step_by(stride).collect())
}

/// Most vertices the instances of one COLLADA file may place (a geometry instanced by
/// many nodes could otherwise ask for far more memory than the file's size).
const MAX_DAE_POINTS: usize = 4_000_000;

/// Deepest nesting of a COLLADA scene's nodes (`<node>` in `<node>`, `<instance_node>`);
/// deeper is taken for an `<instance_node>` cycle.
const MAX_DAE_DEPTH: usize = 64;

/// A dae-parser error on one line.
fn dae_error(e: &dae_parser::Error) -> String {
    let text = match e {
        dae_parser::Error::Minidom(e) => e.to_string(),
        dae_parser::Error::Other(s) => (*s).to_string(),
        dae_parser::Error::Str(s) => s.clone(),
    };
    text.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// The vertices of a COLLADA file, metres, in the frame the URDF's `<mesh>` means: every
/// geometry that the file's visual scene instances (its triangles, polylists, polygons,
/// trifans and tristrips; lines are not surfaces), placed by the transforms of the
/// nodes down to the instance, scaled by the `<unit meter="…">`. A file without a
/// visual scene gives every geometry's vertices untransformed (but scaled).
///
/// `<up_axis>` is not applied, on purpose: ROS's own loaders take a mesh's coordinates
/// as written, Z up being the URDF convention. urdfdom reads no meshes; rviz
/// (`mesh_loader.cpp`, `buildMesh`: "Don't convert to y-up orientation, which is what the
/// root node in Assimp does"), MoveIt's geometric_shapes (`createMeshFromResource`,
/// which resets assimp's root transformation: "Assimp enforces Y_UP convention by rotating
/// models ... doesn't match the ROS convention where the Z axis is pointing up") both
/// skip the root node where assimp puts its up-axis rotation, so a `Y_UP` file is drawn
/// and collides there exactly as a `Z_UP` one. rviz does apply
/// `<unit meter>` (`getMeshUnitRescale`), as here. Rotating `Y_UP` files (+90° about x)
/// would put this contact hull where rviz does not draw the link.
fn read_dae(path: &Path) -> Result<Vec<[f64; 3]>, String> {
    // dae-parser has an `unimplemented!()` (cube-map images), and the reader must not
    // bring down a run over a mesh it can name as unused.
    let doc = std::panic::catch_unwind(|| dae_parser::Document::from_file(path))
        .map_err(|_| "not a COLLADA file this reader understands".to_string())?
        .map_err(|e| format!("not a COLLADA file: {}", dae_error(&e)))?;
    let meter = decimal(doc.asset.unit.meter);
    if !(meter.is_finite() && meter > 0.0) {
        return Err(format!("<unit meter=\"{meter}\"> is not a positive length"));
    }
    let root = Matrix4::new_scaling(meter);
    let geometries = doc
        .local_map::<dae_parser::Geometry>()
        .map_err(|e| format!("not a COLLADA file: {}", dae_error(&e)))?;
    let points = match doc
        .get_visual_scene()
        .or_else(|| doc.iter::<dae_parser::VisualScene>().next())
    {
        Some(scene) => {
            let nodes = doc
                .local_map::<dae_parser::Node>()
                .map_err(|e| format!("not a COLLADA file: {}", dae_error(&e)))?;
            let mut walk = DaeScene {
                geometries: &geometries,
                nodes: &nodes,
                positions: HashMap::new(),
                points: Vec::new(),
            };
            for node in &scene.nodes {
                walk.node(node, &root, 0)?;
            }
            walk.points
        }
        None => {
            let mut points = Vec::new();
            for g in doc.iter::<dae_parser::Geometry>() {
                let p = geometry_positions(g, &geometries, 0)?;
                if points.len() + p.len() > MAX_DAE_POINTS {
                    return Err(format!("more than {MAX_DAE_POINTS} vertices"));
                }
                points.extend(p.iter().map(|p| root.transform_point(p)));
            }
            points
        }
    };
    Ok(points.into_iter().map(|p| [p.x, p.y, p.z]).collect())
}

/// A walk down a COLLADA visual scene, gathering the placed vertices of its instances.
struct DaeScene<'a> {
    geometries: &'a dae_parser::LocalMap<'a, dae_parser::Geometry>,
    nodes: &'a dae_parser::LocalMap<'a, dae_parser::Node>,
    /// Each instanced geometry's vertices (by id), read once.
    positions: HashMap<&'a str, Vec<Point3<f64>>>,
    points: Vec<Point3<f64>>,
}

impl<'a> DaeScene<'a> {
    fn node(
        &mut self,
        node: &'a dae_parser::Node,
        parent: &Matrix4<f64>,
        depth: usize,
    ) -> Result<(), String> {
        if depth > MAX_DAE_DEPTH {
            return Err(format!(
                "nodes nested deeper than {MAX_DAE_DEPTH} (an <instance_node> cycle?)"
            ));
        }
        // A node's transforms compose in document order, each post-multiplied.
        let mut m = *parent;
        for t in &node.transforms {
            m *= dae_transform(t)?;
        }
        for inst in &node.instance_geometry {
            let geometry = self.geometries.get(&inst.url).ok_or_else(|| {
                format!(
                    "<instance_geometry url=\"{}\"> names no geometry of the file",
                    inst.url
                )
            })?;
            let id = geometry.id.as_deref().unwrap_or_default();
            if !self.positions.contains_key(id) {
                let p = geometry_positions(geometry, self.geometries, 0)?;
                self.positions.insert(id, p);
            }
            let p = &self.positions[id];
            if self.points.len() + p.len() > MAX_DAE_POINTS {
                return Err(format!("more than {MAX_DAE_POINTS} vertices instanced"));
            }
            self.points.extend(p.iter().map(|p| m.transform_point(p)));
        }
        for inst in &node.instance_node {
            let child = self.nodes.get(&inst.url).ok_or_else(|| {
                format!(
                    "<instance_node url=\"{}\"> names no node of the file",
                    inst.url
                )
            })?;
            self.node(child, &m, depth + 1)?;
        }
        for child in &node.children {
            self.node(child, &m, depth + 1)?;
        }
        Ok(())
    }
}

/// The f64 of the shortest decimal that reads back as `v`: the number as the file wrote
/// it (dae-parser keeps f32), where it had at most 7 significant digits. For the unit and
/// the node transforms, a few numbers whose f32 error (2e-8 of `<unit meter="0.01">`)
/// would otherwise scale every vertex; the vertices themselves stay f32, as STL's are.
fn decimal(v: f32) -> f64 {
    v.to_string().parse().unwrap_or(f64::NAN)
}

/// A COLLADA node transform as a matrix.
fn dae_transform(t: &dae_parser::Transform) -> Result<Matrix4<f64>, String> {
    let v3 = |v: &[f32]| Vector3::new(decimal(v[0]), decimal(v[1]), decimal(v[2]));
    match t {
        // Row-major in the file.
        dae_parser::Transform::Matrix(m) => Ok(Matrix4::from_row_slice(&m.0.map(decimal))),
        dae_parser::Transform::Translate(v) => Ok(Matrix4::new_translation(&v3(&v.0[..]))),
        dae_parser::Transform::Scale(v) => Ok(Matrix4::new_nonuniform_scaling(&v3(&v.0[..]))),
        // Axis, then the angle in degrees.
        dae_parser::Transform::Rotate(r) => {
            let axis = Unit::try_new(v3(&r.0[..3]), 0.0)
                .ok_or_else(|| "a <rotate> about a zero axis".to_string())?;
            Ok(Rotation3::from_axis_angle(&axis, decimal(r.0[3]).to_radians()).to_homogeneous())
        }
        dae_parser::Transform::LookAt(_) => Err("a <lookat> node transform is not read".into()),
        dae_parser::Transform::Skew(_) => Err("a <skew> node transform is not read".into()),
    }
}

/// The vertices of a geometry that its surface primitives use, in its own units and frame.
fn geometry_positions(
    g: &dae_parser::Geometry,
    geometries: &dae_parser::LocalMap<'_, dae_parser::Geometry>,
    depth: usize,
) -> Result<Vec<Point3<f64>>, String> {
    match &g.element {
        dae_parser::GeometryElement::Mesh(mesh) => mesh_positions(mesh),
        // A convex mesh given as the hull of another geometry: that geometry's vertices.
        dae_parser::GeometryElement::ConvexHullOf(url) if depth == 0 => {
            let other = geometries.get_raw(url).ok_or_else(|| {
                format!("<convex_mesh convex_hull_of=\"{url}\"> names no geometry")
            })?;
            geometry_positions(other, geometries, 1)
        }
        dae_parser::GeometryElement::ConvexHullOf(_) => {
            Err("a <convex_mesh> the hull of another <convex_mesh>".into())
        }
        dae_parser::GeometryElement::Spline(_) => Ok(Vec::new()),
    }
}

fn mesh_positions(mesh: &dae_parser::Mesh) -> Result<Vec<Point3<f64>>, String> {
    let Some(vertices) = &mesh.vertices else {
        return Ok(Vec::new());
    };
    let input = vertices
        .inputs
        .get(vertices.position)
        .ok_or_else(|| format!("<vertices id=\"{}\"> has no POSITION input", vertices.id))?;
    let source = mesh
        .sources
        .iter()
        .find(|s| matches!(&input.source, dae_parser::Url::Fragment(id) if s.id.as_deref() == Some(id.as_str())))
        .ok_or_else(|| format!("the positions {} are not a <source> of the mesh", input.source))?;
    let positions = source_xyz(source)?;
    let mut used = vec![false; positions.len()];
    for prim in &mesh.elements {
        use dae_parser::Primitive as P;
        let (inputs, arrays): (&dae_parser::InputList, Vec<&[u32]>) = match prim {
            P::Triangles(g) => (&g.inputs, g.data.prim.as_deref().into_iter().collect()),
            P::PolyList(g) => (&g.inputs, vec![&g.data.prim[..]]),
            P::Polygons(g) => (
                &g.inputs,
                g.data
                    .0
                    .iter()
                    .flat_map(|p| {
                        std::iter::once(&p.verts[..]).chain(p.hole.iter().map(|h| &h[..]))
                    })
                    .collect(),
            ),
            P::TriFans(g) => (&g.inputs, g.data.prim.iter().map(|p| &p[..]).collect()),
            P::TriStrips(g) => (&g.inputs, g.data.prim.iter().map(|p| &p[..]).collect()),
            P::Lines(_) | P::LineStrips(_) => continue,
        };
        let Some(vertex) = inputs
            .iter()
            .find(|i| i.semantic == dae_parser::Semantic::Vertex)
        else {
            continue;
        };
        let (offset, stride) = (vertex.offset as usize, inputs.stride.max(1));
        for index in arrays
            .into_iter()
            .flat_map(|a| a.chunks(stride))
            .filter_map(|c| c.get(offset))
        {
            let slot = used.get_mut(*index as usize).ok_or_else(|| {
                format!("a primitive names vertex {index} of {}", positions.len())
            })?;
            *slot = true;
        }
    }
    Ok(positions
        .into_iter()
        .zip(used)
        .filter_map(|(p, u)| u.then_some(p))
        .collect())
}

/// The X, Y, Z values of a `<source>` (its accessor over its own `<float_array>`).
fn source_xyz(source: &dae_parser::Source) -> Result<Vec<Point3<f64>>, String> {
    let Some(dae_parser::ArrayElement::Float(array)) = &source.array else {
        return Err("the positions are not a <float_array>".into());
    };
    let acc = &source.accessor;
    let param = |name: &str| {
        acc.param
            .iter()
            .position(|p| p.name.as_deref() == Some(name))
            .and_then(|i| acc.offset.checked_add(i))
    };
    let (Some(x), Some(y), Some(z)) = (param("X"), param("Y"), param("Z")) else {
        return Err("the positions' accessor has no X, Y and Z".into());
    };
    let value = |i: usize, offset: usize| {
        i.checked_mul(acc.stride)
            .and_then(|b| b.checked_add(offset))
            .and_then(|k| array.get(k))
            .map(|v| f64::from(*v))
            .ok_or_else(|| "the positions' accessor reads past its array".to_string())
    };
    (0..acc.count)
        .map(|i| Ok(Point3::new(value(i, x)?, value(i, y)?, value(i, z)?)))
        .collect()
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
