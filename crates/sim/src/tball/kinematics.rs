//! Our own forward kinematics of the URDF chain (f64, nalgebra), used to design the
//! demonstration swing, to locate the bat's sweet spot, by the controller (the mass matrix)
//! and by our arm dynamics ([`super::dynamics`]).

use nalgebra::{Isometry3, Matrix3, SMatrix, Translation3, Unit, UnitQuaternion, Vector3};
use rapier3d_urdf::urdf_rs;

use super::{NUM_JOINTS, TballError};

/// One joint of the chain from the root link to the bat.
#[derive(Clone, Debug)]
pub(crate) struct ChainJoint {
    /// Pose of the joint frame in the parent link frame (URDF `<origin>`).
    pub origin: Isometry3<f64>,
    /// Mass (kg), centre of mass and rotational inertia about it (child link frame) of the
    /// child link.
    pub child_inertial: (f64, Vector3<f64>, Matrix3<f64>),
    /// `Some((axis, index))` for a revolute joint (axis in the joint frame, index 0..7 among
    /// the revolute joints), `None` for a fixed joint.
    pub revolute: Option<(Unit<Vector3<f64>>, usize)>,
}

/// Kinematic model of the arm read from the URDF: the chain root -> bat.
#[derive(Clone, Debug)]
pub(crate) struct ArmModel {
    /// Joints from the root to the bat link (revolute and fixed).
    pub chain: Vec<ChainJoint>,
    /// Names of the chain's links: the root, then each joint's child (the poses of
    /// [`ArmModel::link_poses`]).
    pub link_names: Vec<String>,
    /// Names of the 7 revolute joints, root to tip.
    pub joint_names: Vec<String>,
    /// (lower, upper) limits of the 7 revolute joints (rad).
    pub limits: Vec<(f64, f64)>,
    /// Effort limits (N m) of the 7 revolute joints.
    pub efforts: Vec<f64>,
    /// Velocity limits (rad/s) of the 7 revolute joints (infinite where the URDF gives none
    /// or a non-positive one): enforced by the episodes' speed clamp (`stepper.rs`).
    pub velocities: Vec<f64>,
    /// Name of the bat link.
    pub bat_link: String,
    /// Centre of the bat cylinder in the bat link frame.
    pub bat_center: Vector3<f64>,
    /// Unit axis of the bat cylinder in the bat link frame, pointing from grip to tip.
    pub bat_axis: Unit<Vector3<f64>>,
    /// Half length of the bat cylinder (m).
    pub bat_half_length: f64,
}

/// A 7 x 7 joint-space matrix.
pub(crate) type Mat7 = SMatrix<f64, NUM_JOINTS, NUM_JOINTS>;

/// World-frame quantities of one chain link for a configuration.
#[derive(Clone, Copy, Debug)]
pub(crate) struct LinkFrame {
    /// Pose of the joint frame (after the joint's rotation; the joint's axis passes
    /// through its origin): the link's pose of [`ArmModel::link_poses`].
    pub pose: Isometry3<f64>,
    /// World joint axis, zero for a fixed joint.
    pub axis: Vector3<f64>,
    /// Mass (kg).
    pub mass: f64,
    /// World centre of mass.
    pub com: Vector3<f64>,
    /// World inertia about the centre of mass.
    pub inertia: Matrix3<f64>,
}

/// The chain's frames at one configuration and its joint-space inertia matrix there, with
/// the scratch space of the latter: kept between physics steps, so that a step allocates
/// nothing, and computed once per configuration for everyone who needs them (the
/// controller, the contact window, our dynamics).
#[derive(Clone, Debug, Default)]
pub(crate) struct ChainKinematics {
    /// The frames of [`ArmModel::frames`].
    pub frames: Vec<LinkFrame>,
    /// The joint-space inertia matrix M(q) (kg m^2).
    pub mass: Mat7,
    lever: Vec<Vector3<f64>>,
    spin: Vec<Vector3<f64>>,
}

impl ChainKinematics {
    /// Sets the frames and the mass matrix to those of `model` at joint angles `q`.
    pub fn update(&mut self, model: &ArmModel, q: &[f64; NUM_JOINTS]) {
        model.frames(q, &mut self.frames);
        self.update_mass(model);
    }

    /// The joint-space inertia matrix of the frames (composite rigid bodies):
    /// `M_ij = sum_b m_b (a_i x (c_b - o_i)) . (a_j x (c_b - o_j)) + a_i^T I_b a_j` over the
    /// links b beyond both joints. The cross products `a_i x (c_b - o_i)` and the products
    /// `I_b a_j` are formed once per (joint, link) here; the sums are the same, term by term
    /// and in the same order, as forming them anew for every pair.
    fn update_mass(&mut self, model: &ArmModel) {
        let frames = &self.frames;
        let n = frames.len();
        // Per revolute joint i (chain position k_i) and link b >= k_i, at i * n + b.
        self.lever.clear();
        self.lever.resize(NUM_JOINTS * n, Vector3::zeros());
        self.spin.clear();
        self.spin.resize(NUM_JOINTS * n, Vector3::zeros());
        let mut at = [0usize; NUM_JOINTS];
        for (k, f) in frames.iter().enumerate() {
            let Some(i) = model.joint(k) else { continue };
            at[i] = k;
            for (b, link) in frames.iter().enumerate().skip(k) {
                self.lever[i * n + b] = f.axis.cross(&(link.com - f.pose.translation.vector));
                self.spin[i * n + b] = link.inertia * f.axis;
            }
        }
        let m = &mut self.mass;
        for i in 0..NUM_JOINTS {
            let axis = frames[at[i]].axis;
            for j in i..NUM_JOINTS {
                let mut v = 0.0;
                for (b, link) in frames.iter().enumerate().skip(at[j]) {
                    v += link.mass * self.lever[i * n + b].dot(&self.lever[j * n + b])
                        + axis.dot(&self.spin[j * n + b]);
                }
                m[(i, j)] = v;
                m[(j, i)] = v;
            }
        }
    }
}

pub(crate) fn urdf_pose(p: &urdf_rs::Pose) -> Isometry3<f64> {
    let t = Translation3::new(p.xyz[0], p.xyz[1], p.xyz[2]);
    // URDF rpy: R = Rz(yaw) Ry(pitch) Rx(roll), which is nalgebra's from_euler_angles.
    let r = UnitQuaternion::from_euler_angles(p.rpy[0], p.rpy[1], p.rpy[2]);
    Isometry3::from_parts(t, r)
}

impl ArmModel {
    /// Extracts the chain root -> bat from a parsed URDF and checks it.
    pub fn from_robot(robot: &urdf_rs::Robot) -> Result<Self, TballError> {
        let bat = robot
            .links
            .iter()
            .find(|l| l.name.contains("bat"))
            .ok_or_else(|| TballError::NoBat {
                message: "no link whose name contains \"bat\"".into(),
            })?;
        // Walk from the bat to the root through parent joints.
        let mut path = Vec::new();
        let mut current = bat.name.clone();
        while let Some(j) = robot.joints.iter().find(|j| j.child.link == current) {
            if path.len() > robot.joints.len() {
                return Err(TballError::UrdfUnsupported {
                    message: "the joint graph has a cycle".into(),
                });
            }
            path.push(j);
            current = j.parent.link.clone();
        }
        path.reverse();
        let detail = chain_detail(&path, &current, &bat.name);
        let mut chain = Vec::with_capacity(path.len());
        let mut link_names = vec![current.clone()];
        let mut joint_names = Vec::new();
        let mut limits = Vec::new();
        let mut efforts = Vec::new();
        let mut velocities = Vec::new();
        for j in path {
            let revolute = match j.joint_type {
                urdf_rs::JointType::Revolute => {
                    let axis = revolute_axis(j)?;
                    let index = joint_names.len();
                    joint_names.push(j.name.clone());
                    limits.push((j.limit.lower, j.limit.upper));
                    efforts.push(j.limit.effort);
                    velocities.push(if j.limit.velocity > 0.0 {
                        j.limit.velocity
                    } else {
                        f64::INFINITY
                    });
                    Some((axis, index))
                }
                urdf_rs::JointType::Fixed => None,
                ref other => {
                    return Err(TballError::UrdfUnsupported {
                        message: format!(
                            "joint {} has type {other:?}; only revolute and fixed joints are supported",
                            j.name
                        ),
                    });
                }
            };
            let child_inertial = child_inertial(robot, j)?;
            link_names.push(j.child.link.clone());
            chain.push(ChainJoint {
                child_inertial,
                origin: urdf_pose(&j.origin),
                revolute,
            });
        }
        if joint_names.len() != NUM_JOINTS {
            return Err(TballError::RevoluteJointCount {
                expected: NUM_JOINTS,
                found: joint_names.len(),
                detail,
            });
        }
        let (center, axis, length) = bat_cylinder(bat)?;
        Ok(Self {
            chain,
            link_names,
            joint_names,
            limits,
            efforts,
            velocities,
            bat_link: bat.name.clone(),
            bat_center: center,
            bat_axis: axis,
            bat_half_length: 0.5 * length,
        })
    }

    /// World pose of every link of the chain (root first, then each joint's child), for
    /// joint angles `q`, with the root at the identity.
    pub fn link_poses(&self, q: &[f64; NUM_JOINTS]) -> Vec<Isometry3<f64>> {
        let mut poses = Vec::with_capacity(self.chain.len() + 1);
        let mut pose = Isometry3::identity();
        poses.push(pose);
        for j in &self.chain {
            pose *= j.origin;
            if let Some((axis, i)) = j.revolute {
                pose *= UnitQuaternion::from_axis_angle(&axis, q[i]);
            }
            poses.push(pose);
        }
        poses
    }

    /// Joint-space inertia matrix M(q) (kg m^2) of the chain at joint angles `q`
    /// ([`ChainKinematics::update`]).
    pub fn mass_matrix(&self, q: &[f64; NUM_JOINTS]) -> Mat7 {
        let mut kin = ChainKinematics::default();
        kin.update(self, q);
        kin.mass
    }

    /// World-frame quantities of every chain link for joint angles `q` (the poses of
    /// [`ArmModel::link_poses`] without the root), written into `out`.
    pub fn frames(&self, q: &[f64; NUM_JOINTS], out: &mut Vec<LinkFrame>) {
        out.clear();
        let mut pose = Isometry3::identity();
        for j in &self.chain {
            pose *= j.origin;
            let mut axis = Vector3::zeros();
            if let Some((a, i)) = j.revolute {
                pose *= UnitQuaternion::from_axis_angle(&a, q[i]);
                axis = pose.rotation * a.into_inner();
            }
            let (m, com, inertia) = &j.child_inertial;
            let r = pose.rotation.to_rotation_matrix();
            out.push(LinkFrame {
                pose,
                axis,
                mass: *m,
                com: (pose * nalgebra::Point3::from(*com)).coords,
                inertia: r * inertia * r.transpose(),
            });
        }
    }

    /// The joint index of chain link `k`, if its joint is revolute.
    pub fn joint(&self, k: usize) -> Option<usize> {
        self.chain[k].revolute.map(|(_, i)| i)
    }

    /// Distance (m) from `point` to the segment from the origin of the bat's parent link
    /// (the hand) to the bat tip, for the frames of [`ArmModel::frames`].
    pub fn hand_bat_distance(&self, frames: &[LinkFrame], point: &[f64; 3]) -> f64 {
        let n = frames.len();
        let root = Isometry3::identity();
        let bat = frames.last().map_or(root, |f| f.pose);
        let hand = if n >= 2 { frames[n - 2].pose } else { root };
        let a = hand.translation.vector;
        let tip_local = self.bat_center + self.bat_axis.into_inner() * self.bat_half_length;
        let b = (bat * nalgebra::Point3::from(tip_local)).coords;
        let p = Vector3::new(point[0], point[1], point[2]);
        let ab = b - a;
        let s = ((p - a).dot(&ab) / ab.norm_squared().max(1e-12)).clamp(0.0, 1.0);
        (a + ab * s - p).norm()
    }

    /// World pose of the bat link for joint angles `q`.
    pub fn bat_pose(&self, q: &[f64; NUM_JOINTS]) -> Isometry3<f64> {
        *self.link_poses(q).last().unwrap_or(&Isometry3::identity())
    }

    /// The point on the bat axis at `from_tip` metres from the tip, and the bat axis
    /// (grip to tip), both in the world frame.
    pub fn bat_point(&self, q: &[f64; NUM_JOINTS], from_tip: f64) -> (Vector3<f64>, Vector3<f64>) {
        let pose = self.bat_pose(q);
        let local =
            self.bat_center + self.bat_axis.into_inner() * (self.bat_half_length - from_tip);
        let p = pose * nalgebra::Point3::from(local);
        (p.coords, pose.rotation * self.bat_axis.into_inner())
    }
}

/// The joints of the chain `path` (root to bat) with their types, for error messages.
fn chain_detail(path: &[&urdf_rs::Joint], root: &str, bat: &str) -> String {
    let joints = path
        .iter()
        .map(|j| {
            let kind = match j.joint_type {
                urdf_rs::JointType::Revolute => "revolute",
                urdf_rs::JointType::Fixed => "fixed",
                urdf_rs::JointType::Continuous => "continuous",
                urdf_rs::JointType::Prismatic => "prismatic",
                _ => "other",
            };
            format!("{} ({kind})", j.name)
        })
        .collect::<Vec<_>>()
        .join(", ");
    format!("it runs from {root} (the link without a parent joint) to {bat}: {joints}")
}

/// The unit axis of revolute joint `j`, checking its axis and limits.
fn revolute_axis(j: &urdf_rs::Joint) -> Result<Unit<Vector3<f64>>, TballError> {
    let axis = Vector3::new(j.axis.xyz[0], j.axis.xyz[1], j.axis.xyz[2]);
    let axis = Unit::try_new(axis, 1e-9).ok_or_else(|| TballError::UrdfUnsupported {
        message: format!("joint {} has a zero axis", j.name),
    })?;
    let ordered = j.limit.lower < j.limit.upper;
    if !ordered {
        return Err(TballError::UrdfUnsupported {
            message: format!(
                "joint {} has lower limit {} >= upper limit {}",
                j.name, j.limit.lower, j.limit.upper
            ),
        });
    }
    let positive = j.limit.effort > 0.0;
    if !positive {
        return Err(TballError::UrdfUnsupported {
            message: format!("joint {} has a non-positive effort limit", j.name),
        });
    }
    Ok(axis)
}

/// Mass, centre of mass and inertia about it (child link frame) of joint `j`'s child link.
fn child_inertial(
    robot: &urdf_rs::Robot,
    j: &urdf_rs::Joint,
) -> Result<(f64, Vector3<f64>, Matrix3<f64>), TballError> {
    robot
        .links
        .iter()
        .find(|l| l.name == j.child.link)
        .map(|l| {
            let o = urdf_pose(&l.inertial.origin);
            let i = &l.inertial.inertia;
            let local = Matrix3::new(
                i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz,
            );
            let r = o.rotation.to_rotation_matrix();
            (
                l.inertial.mass.value,
                o.translation.vector,
                r * local * r.transpose(),
            )
        })
        .ok_or_else(|| TballError::UrdfUnsupported {
            message: format!(
                "joint {} has an unknown child link {}",
                j.name, j.child.link
            ),
        })
}

/// Centre, unit axis and length of the bat's cylinder ([`bat_cylinder`]).
type BatCylinder = (Vector3<f64>, Unit<Vector3<f64>>, f64);

/// The bat link's cylinder: its centre and unit axis (grip to tip) in the link frame and
/// its length (m).
fn bat_cylinder(bat: &urdf_rs::Link) -> Result<BatCylinder, TballError> {
    let (pose, length) = bat
        .collision
        .iter()
        .find_map(|c| match c.geometry {
            urdf_rs::Geometry::Cylinder { length, .. } => Some((urdf_pose(&c.origin), length)),
            _ => None,
        })
        .ok_or_else(|| TballError::NoBat {
            message: format!("bat link {} has no cylinder collision shape", bat.name),
        })?;
    let center = pose.translation.vector;
    let mut axis = pose.rotation * Vector3::z();
    // Point the axis from the grip (the link origin) towards the tip.
    if (center + axis * 0.5 * length).norm() < (center - axis * 0.5 * length).norm() {
        axis = -axis;
    }
    Ok((center, Unit::new_normalize(axis), length))
}
