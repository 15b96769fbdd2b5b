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
    /// or a non-positive one). Not enforced; [`super::Episode::speed_ratio`] reports them.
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
        let detail = path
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
        let detail = format!(
            "it runs from {current} (the link without a parent joint) to {}: {detail}",
            bat.name
        );
        let mut chain = Vec::with_capacity(path.len());
        let mut link_names = vec![current.clone()];
        let mut joint_names = Vec::new();
        let mut limits = Vec::new();
        let mut efforts = Vec::new();
        let mut velocities = Vec::new();
        for j in path {
            let revolute = match j.joint_type {
                urdf_rs::JointType::Revolute => {
                    let axis = Vector3::new(j.axis.xyz[0], j.axis.xyz[1], j.axis.xyz[2]);
                    let axis =
                        Unit::try_new(axis, 1e-9).ok_or_else(|| TballError::UrdfUnsupported {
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
            let child_inertial = robot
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
                })?;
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
        let cyl = bat
            .collision
            .iter()
            .find_map(|c| match c.geometry {
                urdf_rs::Geometry::Cylinder { radius, length } => {
                    Some((urdf_pose(&c.origin), radius, length))
                }
                _ => None,
            })
            .ok_or_else(|| TballError::NoBat {
                message: format!("bat link {} has no cylinder collision shape", bat.name),
            })?;
        let (pose, _radius, length) = cyl;
        let center = pose.translation.vector;
        let mut axis = pose.rotation * Vector3::z();
        // Point the axis from the grip (the link origin) towards the tip.
        if (center + axis * 0.5 * length).norm() < (center - axis * 0.5 * length).norm() {
            axis = -axis;
        }
        Ok(Self {
            chain,
            link_names,
            joint_names,
            limits,
            efforts,
            velocities,
            bat_link: bat.name.clone(),
            bat_center: center,
            bat_axis: Unit::new_normalize(axis),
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

    /// Joint-space inertia matrix M(q) (kg m^2) of the chain (composite rigid bodies):
    /// `M_ij = sum_b m_b (a_i x (c_b - o_i)) . (a_j x (c_b - o_j)) + a_i^T I_b a_j` over the
    /// links b beyond both joints.
    pub fn mass_matrix(&self, q: &[f64; NUM_JOINTS]) -> SMatrix<f64, NUM_JOINTS, NUM_JOINTS> {
        let poses = self.link_poses(q);
        // Per revolute joint: chain position, world axis, world origin.
        let mut axes = [(0usize, Vector3::zeros(), Vector3::zeros()); NUM_JOINTS];
        for (k, joint) in self.chain.iter().enumerate() {
            if let Some((axis, i)) = joint.revolute {
                let frame = &poses[k + 1];
                axes[i] = (
                    k,
                    frame.rotation * axis.into_inner(),
                    frame.translation.vector,
                );
            }
        }
        // Per link: mass, world centre of mass, world inertia.
        let links: Vec<(f64, Vector3<f64>, Matrix3<f64>)> = self
            .chain
            .iter()
            .enumerate()
            .map(|(b, link)| {
                let pose = &poses[b + 1];
                let (m, com, inertia) = &link.child_inertial;
                let c = (pose * nalgebra::Point3::from(*com)).coords;
                let r = pose.rotation.to_rotation_matrix();
                (*m, c, r * inertia * r.transpose())
            })
            .collect();
        let mut mm = SMatrix::<f64, NUM_JOINTS, NUM_JOINTS>::zeros();
        for i in 0..NUM_JOINTS {
            for j in i..NUM_JOINTS {
                let (ki, ai, oi) = &axes[i];
                let (kj, aj, oj) = &axes[j];
                let start = (*ki).max(*kj);
                let mut v = 0.0;
                for (m, c, inertia) in &links[start..] {
                    v +=
                        m * ai.cross(&(c - oi)).dot(&aj.cross(&(c - oj))) + ai.dot(&(inertia * aj));
                }
                mm[(i, j)] = v;
                mm[(j, i)] = v;
            }
        }
        mm
    }

    /// Distance (m) from `point` to the segment from the origin of the bat's parent link
    /// (the hand) to the bat tip, for joint angles `q`.
    pub fn hand_bat_distance(&self, q: &[f64; NUM_JOINTS], point: &[f64; 3]) -> f64 {
        let poses = self.link_poses(q);
        let n = poses.len();
        let bat = poses[n - 1];
        let hand = if n >= 2 { poses[n - 2] } else { bat };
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
