//! A serial chain read from any URDF tree: the path base → tool, its joints and the
//! rigid bodies they move (docs/skill.md, "The robot").
//!
//! Fixed joints are merged: a link fixed to another moves with it, and its mass joins
//! that body. Links off the path (a gripper's fingers, a camera mount) are held fixed at
//! their zero position (clamped into their limits) and their mass joins the path link
//! they hang from, as does everything below the tool. Links above the base are not
//! simulated: the base is fixed in the world.

use std::collections::HashMap;

use nalgebra::{Isometry3, Matrix3, Translation3, Unit, UnitQuaternion, Vector3};

use super::ChainError;

/// Largest number of links or joints a chain's URDF may hold.
pub const MAX_ELEMENTS: usize = 10_000;

/// Largest magnitude of a length, mass or limit read from the URDF.
const MAX_VALUE: f64 = 1e6;

/// How a controlled joint moves.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointKind {
    /// A hinge about its axis with position limits (rad).
    Revolute,
    /// A hinge without position limits.
    Continuous,
    /// A slider along its axis with position limits (m).
    Prismatic,
}

/// Mass properties of a rigid body: mass (kg), centre of mass and rotational inertia
/// about it, both in the body's frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inertial {
    /// Mass (kg).
    pub mass: f64,
    /// Centre of mass in the body frame (m).
    pub com: Vector3<f64>,
    /// Inertia about the centre of mass, body frame axes (kg m²).
    pub inertia: Matrix3<f64>,
}

impl Inertial {
    /// No mass.
    pub fn zero() -> Self {
        Self {
            mass: 0.0,
            com: Vector3::zeros(),
            inertia: Matrix3::zeros(),
        }
    }

    /// This body with `other` (given in a frame at `pose` in this body's frame) rigidly
    /// attached: masses add, the centre of mass is their mean, the inertias move to it by
    /// the parallel-axis theorem.
    pub fn join(&self, other: &Inertial, pose: &Isometry3<f64>) -> Inertial {
        let m = self.mass + other.mass;
        if m <= 0.0 {
            return Inertial::zero();
        }
        let r = pose.rotation.to_rotation_matrix();
        let oc = pose * nalgebra::Point3::from(other.com);
        let com = (self.com * self.mass + oc.coords * other.mass) / m;
        let shift = |mass: f64, d: Vector3<f64>| {
            mass * (Matrix3::identity() * d.dot(&d) - d * d.transpose())
        };
        let inertia = self.inertia
            + shift(self.mass, self.com - com)
            + r.matrix() * other.inertia * r.matrix().transpose()
            + shift(other.mass, oc.coords - com);
        Inertial {
            mass: m,
            com,
            inertia,
        }
    }
}

/// One controlled joint of the chain and the body it moves.
#[derive(Clone, Debug, PartialEq)]
pub struct ChainJoint {
    /// The URDF name of the joint.
    pub name: String,
    /// The URDF name of its child link (the body's first link).
    pub link: String,
    /// How it moves.
    pub kind: JointKind,
    /// Pose of the joint frame in the previous body's frame (the base's for the first
    /// joint), fixed joints between them folded in.
    pub origin: Isometry3<f64>,
    /// Unit axis in the joint frame.
    pub axis: Unit<Vector3<f64>>,
    /// Lower position limit (rad or m; −∞ for a continuous joint).
    pub lower: f64,
    /// Upper position limit (rad or m; +∞ for a continuous joint).
    pub upper: f64,
    /// Velocity limit (rad/s or m/s).
    pub velocity: f64,
    /// Effort limit (N m or N).
    pub effort: f64,
    /// The body the joint moves, in its frame (the joint frame after the joint's motion):
    /// its child link with every link fixed to it or held fixed below it, up to the next
    /// controlled joint.
    pub body: Inertial,
}

/// A serial chain of controlled joints from a base link to a tool link.
#[derive(Clone, Debug, PartialEq)]
pub struct Chain {
    /// The base link (fixed in the world).
    pub base: String,
    /// The tool link.
    pub tool: String,
    /// The controlled joints, base to tool.
    pub joints: Vec<ChainJoint>,
    /// Pose of the tool link frame in the last body's frame.
    pub tool_offset: Isometry3<f64>,
    /// The links whose poses the chain knows, with the body they belong to (0 the base,
    /// k + 1 the body of joint k) and their pose in that body's frame: every link of the
    /// path and every link held fixed (for logs and contact shapes).
    pub links: Vec<(String, usize, Isometry3<f64>)>,
    /// Links of the URDF not simulated (above the base, or below joints that could not be
    /// held: none today), for the summary.
    pub unused_links: Vec<String>,
    /// The collision meshes (`<mesh filename>`) of the simulated links, as the URDF names
    /// them: the dynamics need none (inertials are enough), a contact task would.
    pub collision_meshes: Vec<String>,
}

/// The pose of a URDF `<origin>`: URDF rpy is R = Rz(yaw) Ry(pitch) Rx(roll), which is
/// nalgebra's `from_euler_angles(roll, pitch, yaw)`.
pub fn urdf_pose(p: &urdf_rs::Pose) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(p.xyz[0], p.xyz[1], p.xyz[2]),
        UnitQuaternion::from_euler_angles(p.rpy[0], p.rpy[1], p.rpy[2]),
    )
}

fn bad(message: String) -> ChainError {
    ChainError::Urdf { message }
}

fn finite(what: impl Fn() -> String, v: f64, max: f64) -> Result<f64, ChainError> {
    if v.is_finite() && v.abs() <= max {
        Ok(v)
    } else {
        Err(bad(format!(
            "{} is {v}: must be finite and at most {max:e}",
            what()
        )))
    }
}

fn check_pose(what: &str, p: &urdf_rs::Pose) -> Result<(), ChainError> {
    for k in 0..3 {
        finite(|| format!("{what} <origin xyz>[{k}]"), p.xyz[k], MAX_VALUE)?;
        finite(|| format!("{what} <origin rpy>[{k}]"), p.rpy[k], 1e4)?;
    }
    Ok(())
}

/// The inertial of a link in its own frame; `None` if it has none (mass 0 and zero
/// inertia, how urdf-rs reads a missing `<inertial>`).
fn link_inertial(link: &urdf_rs::Link) -> Result<Option<Inertial>, ChainError> {
    let what = |e: &str| format!("link `{}`: <inertial> {e}", link.name);
    let i = &link.inertial;
    check_pose(&format!("link `{}` <inertial>", link.name), &i.origin)?;
    let m = finite(|| what("mass"), i.mass.value, MAX_VALUE)?;
    let t = &i.inertia;
    let vals = [t.ixx, t.ixy, t.ixz, t.iyy, t.iyz, t.izz];
    for (v, n) in vals.iter().zip(["ixx", "ixy", "ixz", "iyy", "iyz", "izz"]) {
        finite(|| what(n), *v, MAX_VALUE)?;
    }
    if m == 0.0 && vals.iter().all(|v| *v == 0.0) {
        return Ok(None);
    }
    if m <= 0.0 {
        return Err(bad(format!(
            "{}: must be positive",
            what(&format!("mass {m}"))
        )));
    }
    let inertia = Matrix3::new(
        t.ixx, t.ixy, t.ixz, t.ixy, t.iyy, t.iyz, t.ixz, t.iyz, t.izz,
    );
    // Positive semi-definite with the triangle inequalities of the principal moments,
    // with a relative slack for the rounding of URDF numbers.
    let eig = inertia.symmetric_eigenvalues();
    let scale = eig.amax().max(f64::MIN_POSITIVE);
    let (a, b, c) = (eig[0], eig[1], eig[2]);
    let slack = 1e-6 * scale;
    if eig.min() < -slack || a + b < c - slack || a + c < b - slack || b + c < a - slack {
        return Err(bad(format!(
            "{}: not a physical inertia (principal moments {a:.3e}, {b:.3e}, {c:.3e})",
            what("inertia")
        )));
    }
    let o = urdf_pose(&i.origin);
    let r = o.rotation.to_rotation_matrix();
    Ok(Some(Inertial {
        mass: m,
        com: o.translation.vector,
        inertia: r.matrix() * inertia * r.matrix().transpose(),
    }))
}

/// The URDF tree: each link's parent joint, checked to be a tree with one root.
struct Tree<'a> {
    robot: &'a urdf_rs::Robot,
    links: HashMap<&'a str, &'a urdf_rs::Link>,
    parent: HashMap<&'a str, &'a urdf_rs::Joint>,
    children: HashMap<&'a str, Vec<&'a urdf_rs::Joint>>,
    root: &'a str,
}

impl<'a> Tree<'a> {
    fn new(robot: &'a urdf_rs::Robot) -> Result<Self, ChainError> {
        if robot.links.len() > MAX_ELEMENTS || robot.joints.len() > MAX_ELEMENTS {
            return Err(bad(format!(
                "{} links and {} joints: at most {MAX_ELEMENTS} of each",
                robot.links.len(),
                robot.joints.len()
            )));
        }
        let mut links = HashMap::new();
        for l in &robot.links {
            if links.insert(l.name.as_str(), l).is_some() {
                return Err(bad(format!("link `{}` is defined twice", l.name)));
            }
        }
        let mut parent: HashMap<&str, &urdf_rs::Joint> = HashMap::new();
        let mut children: HashMap<&str, Vec<&urdf_rs::Joint>> = HashMap::new();
        for j in &robot.joints {
            for l in [&j.parent.link, &j.child.link] {
                if !links.contains_key(l.as_str()) {
                    return Err(bad(format!(
                        "joint `{}` names link `{l}`, which is not defined",
                        j.name
                    )));
                }
            }
            if let Some(other) = parent.insert(j.child.link.as_str(), j) {
                return Err(bad(format!(
                    "link `{}` is the child of joints `{}` and `{}`: a loop, not a tree",
                    j.child.link, other.name, j.name
                )));
            }
            children.entry(j.parent.link.as_str()).or_default().push(j);
        }
        let roots: Vec<&str> = robot
            .links
            .iter()
            .map(|l| l.name.as_str())
            .filter(|l| !parent.contains_key(l))
            .collect();
        let root = match roots.as_slice() {
            [r] => *r,
            [] => {
                return Err(bad(
                    "every link has a parent joint: a loop, not a tree".into()
                ));
            }
            many => {
                return Err(bad(format!(
                    "{} root links ({}): a URDF tree has one",
                    many.len(),
                    many.iter()
                        .take(4)
                        .map(|r| format!("`{r}`"))
                        .collect::<Vec<_>>()
                        .join(", ")
                )));
            }
        };
        Ok(Self {
            robot,
            links,
            parent,
            children,
            root,
        })
    }

    /// The joints from `base` down to `tool`.
    fn path(&self, base: &str, tool: &str) -> Result<Vec<&'a urdf_rs::Joint>, ChainError> {
        for (role, l) in [("base", base), ("tool", tool)] {
            if !self.links.contains_key(l) {
                return Err(ChainError::UnknownLink {
                    role,
                    link: l.to_string(),
                });
            }
        }
        let mut path = Vec::new();
        let mut at = tool;
        while at != base {
            let Some(j) = self.parent.get(at) else {
                return Err(ChainError::NotBelow {
                    tool: tool.into(),
                    base: base.into(),
                });
            };
            path.push(*j);
            at = j.parent.link.as_str();
            if path.len() > self.robot.joints.len() {
                return Err(bad(
                    "the parent joints run in a circle: a loop, not a tree".into()
                ));
            }
        }
        path.reverse();
        Ok(path)
    }

    /// The mass of the subtree below `link` not on the path (held fixed), in `link`'s
    /// frame, with the links it holds and their poses in `link`'s frame.
    fn held(
        &self,
        link: &str,
        on_path: &dyn Fn(&str) -> bool,
        pose: Isometry3<f64>,
        out: &mut (Inertial, Vec<(String, Isometry3<f64>)>),
        depth: usize,
    ) -> Result<(), ChainError> {
        if depth > MAX_ELEMENTS {
            return Err(bad("the URDF tree is deeper than its element count".into()));
        }
        for j in self.children.get(link).map(Vec::as_slice).unwrap_or(&[]) {
            let child = j.child.link.as_str();
            if on_path(child) {
                continue;
            }
            check_pose(&format!("joint `{}`", j.name), &j.origin)?;
            let at = pose * urdf_pose(&j.origin) * held_motion(j)?;
            if let Some(i) = link_inertial(self.links[child])? {
                out.0 = out.0.join(&i, &at);
            }
            out.1.push((child.to_string(), at));
            self.held(child, on_path, at, out, depth + 1)?;
        }
        Ok(())
    }
}

/// The fixed pose of a joint off the path: its zero position clamped into its limits.
fn held_motion(j: &urdf_rs::Joint) -> Result<Isometry3<f64>, ChainError> {
    let q = match j.joint_type {
        urdf_rs::JointType::Revolute | urdf_rs::JointType::Prismatic => {
            let (lo, hi) = (j.limit.lower, j.limit.upper);
            if lo.is_finite() && hi.is_finite() && lo <= hi {
                0.0_f64.clamp(lo, hi)
            } else {
                0.0
            }
        }
        _ => 0.0,
    };
    if q == 0.0 {
        return Ok(Isometry3::identity());
    }
    let axis = joint_axis(j)?;
    Ok(match j.joint_type {
        urdf_rs::JointType::Prismatic => Isometry3::translation(axis.x * q, axis.y * q, axis.z * q),
        _ => Isometry3::from_parts(
            Translation3::identity(),
            UnitQuaternion::from_axis_angle(&axis, q),
        ),
    })
}

fn joint_axis(j: &urdf_rs::Joint) -> Result<Unit<Vector3<f64>>, ChainError> {
    let a = Vector3::new(j.axis.xyz[0], j.axis.xyz[1], j.axis.xyz[2]);
    if !a.iter().all(|v| v.is_finite()) || a.norm() < 1e-9 {
        return Err(bad(format!(
            "joint `{}`: <axis xyz> must be finite and non-zero",
            j.name
        )));
    }
    Ok(Unit::new_normalize(a))
}

fn controlled(j: &urdf_rs::Joint) -> Result<ChainJoint, ChainError> {
    let name = &j.name;
    if j.mimic.is_some() {
        return Err(bad(format!(
            "joint `{name}` on the chain mimics another joint: mimic joints on the chain are not supported"
        )));
    }
    let kind = match &j.joint_type {
        urdf_rs::JointType::Revolute => JointKind::Revolute,
        urdf_rs::JointType::Continuous => JointKind::Continuous,
        urdf_rs::JointType::Prismatic => JointKind::Prismatic,
        other => {
            return Err(bad(format!(
                "joint `{name}` on the chain is {other:?}: only revolute, continuous, prismatic and fixed joints are supported"
            )));
        }
    };
    let l = &j.limit;
    let (lower, upper) = if kind == JointKind::Continuous {
        (f64::NEG_INFINITY, f64::INFINITY)
    } else {
        let lo = finite(|| format!("joint `{name}` <limit lower>"), l.lower, 1e4)?;
        let hi = finite(|| format!("joint `{name}` <limit upper>"), l.upper, 1e4)?;
        if lo >= hi {
            return Err(bad(format!(
                "joint `{name}` <limit>: lower {lo} is not below upper {hi}"
            )));
        }
        (lo, hi)
    };
    let velocity = finite(
        || format!("joint `{name}` <limit velocity>"),
        l.velocity,
        MAX_VALUE,
    )?;
    let effort = finite(
        || format!("joint `{name}` <limit effort>"),
        l.effort,
        MAX_VALUE,
    )?;
    if velocity <= 0.0 || effort <= 0.0 {
        return Err(bad(format!(
            "joint `{name}` <limit>: velocity {velocity} and effort {effort} must be positive (they are enforced)"
        )));
    }
    Ok(ChainJoint {
        name: name.clone(),
        link: j.child.link.clone(),
        kind,
        origin: urdf_pose(&j.origin),
        axis: joint_axis(j)?,
        lower,
        upper,
        velocity,
        effort,
        body: Inertial::zero(),
    })
}

impl Chain {
    /// The chain `base` (default: the URDF's root) → `tool` of a URDF document.
    pub fn from_urdf_str(urdf: &str, base: Option<&str>, tool: &str) -> Result<Self, ChainError> {
        let robot = urdf_rs::read_from_string(urdf)
            .map_err(|e| bad(format!("not a URDF: {e}").replace('\n', " ")))?;
        Self::from_robot(&robot, base, tool)
    }

    /// The chain `base` (default: the URDF's root) → `tool` of a parsed URDF.
    pub fn from_robot(
        robot: &urdf_rs::Robot,
        base: Option<&str>,
        tool: &str,
    ) -> Result<Self, ChainError> {
        let tree = Tree::new(robot)?;
        let base = base.unwrap_or(tree.root);
        let path = tree.path(base, tool)?;
        let on_path_links: Vec<&str> = std::iter::once(base)
            .chain(path.iter().map(|j| j.child.link.as_str()))
            .collect();
        let on_path = |l: &str| on_path_links.contains(&l);

        // Walk the path: each body starts at a controlled joint; fixed joints fold into
        // the next controlled joint's origin (before it) or into the body (after it).
        let mut joints: Vec<ChainJoint> = Vec::new();
        let mut links = vec![(base.to_string(), 0usize, Isometry3::identity())];
        // Pose of the current path link in the current body's frame.
        let mut pose = Isometry3::identity();
        let mut body = Inertial::zero();
        let mut held = (Inertial::zero(), Vec::new());
        tree.held(base, &on_path, Isometry3::identity(), &mut held, 0)?;
        for (l, p) in held.1.drain(..) {
            links.push((l, 0, p));
        }
        for j in &path {
            check_pose(&format!("joint `{}`", j.name), &j.origin)?;
            let child = tree.links[j.child.link.as_str()];
            if j.joint_type == urdf_rs::JointType::Fixed {
                pose *= urdf_pose(&j.origin);
            } else {
                if let Some(last) = joints.last_mut() {
                    last.body = body;
                }
                let mut cj = controlled(j)?;
                cj.origin = pose * cj.origin;
                joints.push(cj);
                pose = Isometry3::identity();
                body = Inertial::zero();
            }
            let k = joints.len();
            links.push((child.name.clone(), k, pose));
            if k > 0
                && let Some(i) = link_inertial(child)?
            {
                body = body.join(&i, &pose);
            }
            let mut held = (Inertial::zero(), Vec::new());
            tree.held(&child.name, &on_path, pose, &mut held, 0)?;
            if k > 0 {
                body = body.join(&held.0, &Isometry3::identity());
            }
            for (l, p) in held.1.drain(..) {
                links.push((l, k, p));
            }
        }
        let Some(last) = joints.last_mut() else {
            return Err(bad(format!(
                "no revolute, continuous or prismatic joint between `{base}` and `{tool}`: nothing to control"
            )));
        };
        last.body = body;
        // Every body needs mass and an inertia that can turn it about its axis.
        for j in &joints {
            if j.body.mass <= 0.0 {
                return Err(bad(format!(
                    "link `{}` (moved by joint `{}`) has no <inertial>, nor anything fixed to it: the dynamics need its mass",
                    j.link, j.name
                )));
            }
        }
        let known: Vec<&str> = links.iter().map(|(l, _, _)| l.as_str()).collect();
        let unused_links = robot
            .links
            .iter()
            .map(|l| l.name.clone())
            .filter(|l| !known.contains(&l.as_str()))
            .collect();
        let collision_meshes = robot
            .links
            .iter()
            .filter(|l| known.contains(&l.name.as_str()))
            .flat_map(|l| l.collision.iter())
            .filter_map(|c| match &c.geometry {
                urdf_rs::Geometry::Mesh { filename, .. } => Some(filename.clone()),
                _ => None,
            })
            .collect();
        Ok(Chain {
            collision_meshes,
            base: base.to_string(),
            tool: tool.to_string(),
            joints,
            tool_offset: pose,
            links,
            unused_links,
        })
    }

    /// Number of controlled joints.
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// The controlled joints' URDF names, base to tool.
    pub fn joint_names(&self) -> Vec<String> {
        self.joints.iter().map(|j| j.name.clone()).collect()
    }

    /// Where `link` sits: its body (0 the base, k + 1 joint k's) and its pose there.
    pub fn link(&self, link: &str) -> Option<(usize, Isometry3<f64>)> {
        self.links
            .iter()
            .find(|(l, _, _)| l == link)
            .map(|(_, b, p)| (*b, *p))
    }
}
