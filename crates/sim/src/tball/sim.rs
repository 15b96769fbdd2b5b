//! The rapier world: the arm as a multibody, the ball, the tee; one episode per call.

use std::path::{Path, PathBuf};

use rapier3d::prelude::*;
use rapier3d_urdf::{UrdfLoaderOptions, UrdfMultibodyOptions, UrdfRobot, urdf_rs};
use serde::{Deserialize, Serialize};

use super::demo::{DemoParams, SwingDesign};
use super::dynamics::ArmDynamics;
use super::kinematics::ArmModel;
use super::recording::{Pose as RecPose, Recording, ShapeInfo, ShapeKind};
use super::{
    ArmDynamicsKind, JointTrajectory, NUM_JOINTS, TballConfig, TballError, ballistic_flight,
    ballistic_landing_x,
};

const GROUP_ARM: Group = Group::GROUP_1;
const GROUP_BALL: Group = Group::GROUP_2;
const GROUP_TEE: Group = Group::GROUP_3;

/// Options of [`TballSim::episode_with`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeOptions {
    /// Record poses at every policy step. A recorded episode always runs the whole swing
    /// (`stop_after_release` is ignored) and records the ball's ballistic flight until it
    /// lands ([`Recording::flight`]).
    pub record: bool,
    /// Stop as soon as the ball's velocity has been measured (after the hit), unless
    /// `record`. Default true. The result (hit, velocity, distance) is the same either way;
    /// only the tracking statistics cover less of the swing.
    pub stop_after_release: bool,
    /// Keep simulating after the swing until the ball reaches the ground (or
    /// `max_flight_time` passes) and report the simulated landing point. Default false.
    pub simulate_flight: bool,
    /// Limit (s) of the extra flight simulation. Default 5.
    pub max_flight_time: f64,
}

impl Default for EpisodeOptions {
    fn default() -> Self {
        Self {
            record: false,
            stop_after_release: true,
            simulate_flight: false,
            max_flight_time: 5.0,
        }
    }
}

/// Initial state of [`TballSim::arm_motion`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ArmMotion {
    /// Initial joint angles (rad), within the joint limits if they are enforced.
    pub q0: [f64; NUM_JOINTS],
    /// Initial joint velocities (rad/s).
    pub qd0: [f64; NUM_JOINTS],
    /// Number of physics steps to simulate.
    pub steps: usize,
    /// Whether the links feel gravity (false: ideal gravity compensation, as in episodes).
    pub gravity: bool,
    /// Whether the URDF joint limits are enforced (as in episodes). With false the joints
    /// move freely, which isolates the unconstrained dynamics.
    pub joint_limits: bool,
}

/// Joint trajectory of [`TballSim::arm_motion`]: `steps + 1` samples, the first the
/// initial state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ArmTrajectory {
    /// Sample times (s): `k * physics_dt`.
    pub times: Vec<f64>,
    /// Joint angles (rad).
    pub q: Vec<[f64; NUM_JOINTS]>,
    /// Joint velocities (rad/s).
    pub qd: Vec<[f64; NUM_JOINTS]>,
}

const JOINT_OUTSIDE_LIMITS: [&str; NUM_JOINTS] = [
    "joint 0 outside its limits (or not finite)",
    "joint 1 outside its limits (or not finite)",
    "joint 2 outside its limits (or not finite)",
    "joint 3 outside its limits (or not finite)",
    "joint 4 outside its limits (or not finite)",
    "joint 5 outside its limits (or not finite)",
    "joint 6 outside its limits (or not finite)",
];

/// What happened at the first contact between the arm and the ball.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ContactInfo {
    /// Time of the first contact (s).
    pub time: f64,
    /// Name of the link that touched the ball.
    pub link: String,
    /// Only for the bat: speed (m/s) of the bat axis point nearest the ball centre.
    pub bat_speed: Option<f64>,
    /// Only for the bat: distance (m) of that point from the bat tip.
    pub from_tip: Option<f64>,
    /// Only for the bat: ball centre height minus that point's height (m); positive means the
    /// bat met the ball below its centre (upward launch).
    pub height_offset: Option<f64>,
}

/// Result of one episode.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Episode {
    /// True if an arm collider (normally the bat) touched the ball.
    pub hit: bool,
    /// Time of the first contact (s).
    pub hit_time: Option<f64>,
    /// Details of the first contact.
    pub contact: Option<ContactInfo>,
    /// Ball velocity (m/s) measured `release_delay` after the last contact ended (or at the
    /// end of the swing if it never ended).
    pub ball_velocity: Option<[f64; 3]>,
    /// Ball position (m) at that instant.
    pub release_position: Option<[f64; 3]>,
    /// Time (s) of that instant.
    pub release_time: Option<f64>,
    /// p_x of Eq. 53: ballistic landing x minus the tee's x (m); 0 when not hit. Signed.
    pub distance: f64,
    /// Landing x minus the tee's x from the simulated flight (only with
    /// [`EpisodeOptions::simulate_flight`]).
    pub simulated_distance: Option<f64>,
    /// RMS over joints and physics steps of the tracking error q_d - q (rad), over the
    /// simulated part of the swing.
    pub tracking_rms: f64,
    /// Largest absolute tracking error (rad).
    pub tracking_max: f64,
    /// Per joint RMS tracking error (rad).
    pub tracking_rms_per_joint: [f64; NUM_JOINTS],
    /// Number of (physics step, joint) pairs at which the torque hit the effort limit.
    pub saturated: usize,
    /// Largest joint speed over the simulated swing relative to the joint's URDF velocity
    /// limit (`max |qd_j| / velocity_j`; the limits are not enforced, so above 1 the swing
    /// asks more of the arm than its URDF allows).
    pub speed_ratio: f64,
    /// Physics steps simulated.
    pub physics_steps: usize,
    /// Of those, the steps rapier's multibody moved the arm (the others: our dynamics,
    /// [`TballConfig::arm_dynamics`]).
    pub rapier_steps: usize,
    /// Recorded poses (if asked for).
    pub recording: Option<Recording>,
}

/// The simulated T-ball task of paper Section 5.2 (docs/definition.md §5).
///
/// Built once from a URDF; every episode clones a prebuilt template world, so episodes are
/// independent, deterministic and can run in parallel (`TballSim` is `Send + Sync`).
///
/// # Model
/// * The arm is a rapier multibody (reduced coordinates) with a fixed root; contacts between
///   its own links are disabled. With [`ArmDynamicsKind::Native`] (the default) our own f64
///   dynamics of the chain (`src/tball/dynamics.rs`, rapier's time stepping) move it until the
///   bat enters the contact window around the ball or a joint comes near its limit; from
///   that physics step on rapier's multibody does, started from our state. Outside the
///   window nothing can touch the arm, so the hand-over changes only the integrator's
///   rounding and its linearised Coriolis term (BENCHMARKS §3.3 measures the difference). Arm links have `gravity_scale = 0`: this is exactly the
///   gravity term of an inverse-dynamics controller (ideal gravity compensation).
/// * Tracking controller (explicit, recomputed every physics step from the measured state):
///   `tau = clamp(M(q) (ff qdd_d + Kp (q_d - q) + Kd (qd_d - qd)), ±effort)` with `M(q)` the
///   joint-space inertia matrix of the URDF model (our composite-rigid-body computation),
///   `Kp = omega^2`, `Kd = 2 zeta omega` ([`super::ControllerGains`]) and `ff` the fraction of
///   the desired acceleration fed forward. Coriolis and centrifugal terms are not
///   compensated. Applied as equal and opposite torques on the joint's two links.
/// * Desired values between policy samples are linearly interpolated (q, qd and qdd).
/// * Ball: sphere with CCD, resting on a static tee post that collides with the ball only
///   (settled there once when the simulation is built, then kept out of the physics until
///   the bat enters the contact window).
/// * The episode runs `episode_duration`; the ball's velocity is measured `release_delay`
///   after the last contact with the arm, and p_x follows from [`ballistic_landing_x`].
pub struct TballSim {
    config: TballConfig,
    model: ArmModel,
    design: SwingDesign,
    initial_q: [f64; NUM_JOINTS],
    nominal_inertia: [f64; NUM_JOINTS],
    bodies: RigidBodySet,
    colliders: ColliderSet,
    impulse_joints: ImpulseJointSet,
    multibodies: MultibodyJointSet,
    multibody: MultibodyIndex,
    joint_links: [usize; NUM_JOINTS],
    joint_dofs: [usize; NUM_JOINTS],
    child_bodies: [RigidBodyHandle; NUM_JOINTS],
    parent_bodies: [RigidBodyHandle; NUM_JOINTS],
    local_axes: [Vector; NUM_JOINTS],
    link_names: Vec<String>,
    link_parents: Vec<Option<String>>,
    urdf: String,
    urdf_path: Option<PathBuf>,
    link_bodies: Vec<RigidBodyHandle>,
    arm_colliders: Vec<(ColliderHandle, usize)>,
    bat_link_index: usize,
    ball_body: RigidBodyHandle,
    ball_collider: ColliderHandle,
    shapes: Vec<ShapeInfo>,
    integration: IntegrationParameters,
    /// Our dynamics of the chain, if every link of the multibody is on it.
    dynamics: Option<ArmDynamics>,
    /// Per link (order of `link_bodies`): its index among [`ArmModel::link_poses`].
    chain_index: Vec<usize>,
}

/// Mass properties of a URDF link as rapier needs them: mass, centre of mass and the
/// principal moments of inertia with their frame, all in the link frame, computed in f64.
///
/// This replaces rapier3d-urdf 0.36's conversion, which has two faults: it ignores the
/// rotation (`rpy`) of the `<inertial><origin>` frame (the tensor is given in that frame, so
/// in the link frame it is `R I Rᵀ`), and its principal-axis decomposition (parry's
/// `MassProperties::with_inertia_matrix`, glamx's 3x3 symmetric eigensolver) assigns the
/// moments to the wrong axes when the *smallest* moment is a double one: for the hand of
/// `robots/arm7.urdf`, diag(5.17e-4, 3.23e-4, 3.23e-4) kg m², it put 3.23e-4 about x and
/// 5.17e-4 about y (measured against MuJoCo by `tests/mujoco_crosscheck.py`).
fn link_mass_properties(inertial: &urdf_rs::Inertial) -> MassProperties {
    let origin = super::kinematics::urdf_pose(&inertial.origin);
    let i = &inertial.inertia;
    let local = nalgebra::Matrix3::new(
        i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz,
    );
    let r = origin.rotation.to_rotation_matrix().into_inner();
    let tensor = r * local * r.transpose();
    let eigen = nalgebra::SymmetricEigen::new(tensor);
    let mut frame = eigen.eigenvectors;
    if frame.determinant() < 0.0 {
        // Flipping one eigenvector keeps it an eigenvector and makes the frame a rotation.
        frame.set_column(2, &(-frame.column(2)));
    }
    let q = nalgebra::UnitQuaternion::from_rotation_matrix(
        &nalgebra::Rotation3::from_matrix_unchecked(frame),
    );
    let c = origin.translation.vector;
    let moments = eigen.eigenvalues.map(|e| e.max(0.0));
    MassProperties::with_principal_inertia_frame(
        Vector::new(c.x as Real, c.y as Real, c.z as Real),
        inertial.mass.value as Real,
        Vector::new(moments.x as Real, moments.y as Real, moments.z as Real),
        Rotation::from_xyzw(q.i as Real, q.j as Real, q.k as Real, q.w as Real).normalize(),
    )
}

/// Gives `link` the mass properties `mprops` (link frame) in a way rapier keeps exactly.
///
/// rapier sums a body's mass properties from its colliders' and the body's additional ones,
/// and every sum of two non-zero terms goes through parry's faulty eigensolver again (see
/// [`link_mass_properties`]); a collider of density 0 still counts as non-zero, because its
/// zero-mass properties sit at the collider's centre. So the link's whole mass is carried by
/// its first collider (expressed in that collider's frame, which rapier maps back into the
/// link frame without any decomposition) and the body's additional mass properties are left
/// zero. A link without colliders keeps them as additional mass properties instead (one
/// term, no sum). Links with several colliders are summed by rapier, which is why
/// [`check_mass_properties`] verifies the result.
fn attach_mass_properties(link: &mut rapier3d_urdf::UrdfLink, mprops: MassProperties) {
    match link.colliders.first_mut() {
        Some(first) => {
            let in_collider = mprops.transform_by(&first.collider.position().inverse());
            first.collider.set_mass_properties(in_collider);
            link.body
                .set_additional_mass_properties(MassProperties::default(), false);
        }
        None => link.body.set_additional_mass_properties(mprops, false),
    }
}

/// Checks that rapier's mass properties of a link body (after insertion) are `expected`: the
/// same mass, centre of mass and inertia tensor about it, to f32 precision.
fn check_mass_properties(
    name: &str,
    body: &RigidBody,
    expected: &MassProperties,
) -> Result<(), TballError> {
    if !body.is_dynamic() {
        return Ok(());
    }
    let got = &body.mass_properties().local_mprops;
    let (i_got, i_exp) = (
        got.reconstruct_inertia_matrix(),
        expected.reconstruct_inertia_matrix(),
    );
    let max_abs = |m: Matrix| {
        m.to_cols_array()
            .iter()
            .fold(Real::default(), |a, v| a.max(v.abs()))
    };
    let scale = max_abs(i_exp).max(Real::MIN_POSITIVE);
    let inertia_err = max_abs(i_got - i_exp) / scale;
    let com_err = (got.local_com - expected.local_com).length();
    let mass_err = (got.mass() - expected.mass()).abs() / expected.mass().max(Real::MIN_POSITIVE);
    if inertia_err > 1e-5 || com_err > 1e-6 || mass_err > 1e-6 {
        return Err(TballError::UrdfUnsupported {
            message: format!(
                "rapier changed the mass properties of link {name} (inertia off by {inertia_err:.1e} \
                 relative, centre of mass by {com_err:.1e} m, mass by {mass_err:.1e} relative); \
                 give it a single collider"
            ),
        });
    }
    Ok(())
}

fn v3(v: Vector) -> [f64; 3] {
    [v.x as f64, v.y as f64, v.z as f64]
}

fn shape_info(owner: &str, collider: &Collider, pose: &Pose) -> Option<ShapeInfo> {
    let shape = collider.shape();
    let kind = if let Some(b) = shape.as_cuboid() {
        ShapeKind::Box {
            half_extents: v3(b.half_extents),
        }
    } else if let Some(c) = shape.as_cylinder() {
        ShapeKind::Cylinder {
            radius: c.radius as f64,
            half_height: c.half_height as f64,
        }
    } else if let Some(s) = shape.as_ball() {
        ShapeKind::Sphere {
            radius: s.radius as f64,
        }
    } else {
        return None;
    };
    Some(ShapeInfo {
        owner: owner.to_string(),
        kind,
        local_pose: RecPose::from_rapier(pose),
    })
}

impl TballSim {
    /// Builds the simulation from a URDF file.
    pub fn from_urdf_file(path: &Path, config: TballConfig) -> Result<Self, TballError> {
        let text = std::fs::read_to_string(path).map_err(|source| TballError::UrdfIo {
            path: path.display().to_string(),
            source,
        })?;
        let mut sim = Self::from_urdf_str(&text, config)?;
        sim.urdf_path = Some(path.to_path_buf());
        Ok(sim)
    }

    /// Builds the simulation from URDF text.
    pub fn from_urdf_str(urdf: &str, config: TballConfig) -> Result<Self, TballError> {
        Self::with_demo_params(urdf, config, &DemoParams::default())
    }

    /// Builds the simulation from URDF text, with a custom demonstration design.
    pub fn with_demo_params(
        urdf: &str,
        config: TballConfig,
        demo: &DemoParams,
    ) -> Result<Self, TballError> {
        config.validate()?;
        let robot = urdf_rs::read_from_string(urdf).map_err(|e| TballError::UrdfMalformed {
            message: e.to_string(),
        })?;
        super::validate::check_urdf_values(&robot)?;
        let model = ArmModel::from_robot(&robot)?;
        let design = SwingDesign::design(&model, &config, demo)?;
        let initial_q = config.initial_configuration.unwrap_or(design.start);
        for (j, (&q, &(lo, hi))) in initial_q.iter().zip(&model.limits).enumerate() {
            if q < lo || q > hi {
                return Err(TballError::InvalidConfig {
                    name: "initial_configuration",
                    value: q,
                    reason: if j == 0 {
                        "joint 0 outside its limits"
                    } else {
                        "a joint is outside its limits"
                    },
                });
            }
        }

        // --- the arm ---
        let options = UrdfLoaderOptions {
            make_roots_fixed: true,
            enable_joint_collisions: false,
            collider_blueprint: ColliderBuilder::default()
                .density(0.0)
                .friction(config.bat_friction as Real)
                .restitution(config.bat_restitution as Real)
                .collision_groups(InteractionGroups::new(
                    GROUP_ARM,
                    GROUP_BALL,
                    InteractionTestMode::And,
                )),
            rigid_body_blueprint: RigidBodyBuilder::dynamic()
                .can_sleep(false)
                .gravity_scale(0.0),
            ..Default::default()
        };
        let mut urdf_robot = UrdfRobot::from_robot(&robot, options, Path::new("."));
        // rapier3d-urdf 0.36 and parry 0.31 get the inertia of some links wrong (see
        // `link_mass_properties`); set it ourselves and check it after insertion.
        let link_mprops: Vec<MassProperties> = urdf_robot
            .links
            .iter()
            .map(|l| link_mass_properties(&robot.links[l.urdf_link_index].inertial))
            .collect();
        for (link, mprops) in urdf_robot.links.iter_mut().zip(&link_mprops) {
            attach_mass_properties(link, *mprops);
        }
        let link_names: Vec<String> = urdf_robot
            .links
            .iter()
            .map(|l| robot.links[l.urdf_link_index].name.clone())
            .collect();
        let link_parents: Vec<Option<String>> = link_names
            .iter()
            .map(|name| {
                robot
                    .joints
                    .iter()
                    .find(|j| j.child.link == *name)
                    .map(|j| j.parent.link.clone())
            })
            .collect();
        let joint_names: Vec<String> = urdf_robot
            .joints
            .iter()
            .map(|j| robot.joints[j.source_urdf_joint_index()].name.clone())
            .collect();
        let mut bodies = RigidBodySet::new();
        let mut colliders = ColliderSet::new();
        let impulse_joints = ImpulseJointSet::new();
        let mut multibodies = MultibodyJointSet::new();
        let handles = urdf_robot.insert_using_multibody_joints(
            &mut bodies,
            &mut colliders,
            &mut multibodies,
            UrdfMultibodyOptions::DISABLE_SELF_CONTACTS,
        );
        let link_bodies: Vec<RigidBodyHandle> = handles.links.iter().map(|l| l.body).collect();
        let mut arm_colliders = Vec::new();
        let mut shapes = Vec::new();
        for (i, l) in handles.links.iter().enumerate() {
            for c in &l.colliders {
                arm_colliders.push((c.handle, i));
                let col = &colliders[c.handle];
                let pose = col.position_wrt_parent().copied().unwrap_or(Pose::IDENTITY);
                shapes.extend(shape_info(&link_names[i], col, &pose));
            }
        }
        let bat_link_index = link_names
            .iter()
            .position(|n| *n == model.bat_link)
            .ok_or_else(|| TballError::NoBat {
                message: format!("bat link {} was dropped by the loader", model.bat_link),
            })?;

        let mut joint_links = [0usize; NUM_JOINTS];
        let mut joint_dofs = [0usize; NUM_JOINTS];
        let mut child_bodies = [RigidBodyHandle::invalid(); NUM_JOINTS];
        let mut parent_bodies = [RigidBodyHandle::invalid(); NUM_JOINTS];
        let mut local_axes = [Vector::X; NUM_JOINTS];
        let mut multibody = None;
        for (j, name) in model.joint_names.iter().enumerate() {
            let k = joint_names.iter().position(|n| n == name).ok_or_else(|| {
                TballError::UrdfUnsupported {
                    message: format!("joint {name} was dropped by the loader"),
                }
            })?;
            let h = &handles.joints[k];
            let link_id = multibodies
                .rigid_body_link(h.link2)
                .copied()
                .ok_or_else(|| TballError::UrdfUnsupported {
                    message: format!("joint {name} is not part of the multibody"),
                })?;
            if *multibody.get_or_insert(link_id.multibody) != link_id.multibody {
                return Err(TballError::UrdfUnsupported {
                    message: "the arm is not a single multibody".into(),
                });
            }
            child_bodies[j] = h.link2;
            parent_bodies[j] = h.link1;
            joint_links[j] = link_id.id;
        }
        let multibody = multibody.ok_or_else(|| TballError::UrdfUnsupported {
            message: "no multibody was created".into(),
        })?;
        let m0 = model.mass_matrix(&initial_q);
        let nominal_inertia: [f64; NUM_JOINTS] = std::array::from_fn(|j| m0[(j, j)]);
        {
            let mb = multibodies.get_multibody_mut(multibody).ok_or_else(|| {
                TballError::UrdfUnsupported {
                    message: "multibody missing".into(),
                }
            })?;
            // The fixed root is a free joint until the first forward kinematics.
            mb.forward_kinematics(&bodies, true);
            mb.damping_mut().fill(config.joint_damping as Real);
            let ndofs = mb.ndofs();
            let mut disp: Vec<Real> = vec![0.0; ndofs];
            for j in 0..NUM_JOINTS {
                let link = mb
                    .link(joint_links[j])
                    .ok_or_else(|| TballError::UrdfUnsupported {
                        message: "multibody link missing".into(),
                    })?;
                if link.joint.ndofs() != 1 {
                    return Err(TballError::UrdfUnsupported {
                        message: format!(
                            "joint {} has {} dofs",
                            model.joint_names[j],
                            link.joint.ndofs()
                        ),
                    });
                }
                joint_dofs[j] = link.assembly_id();
                local_axes[j] = link.joint.data.local_axis2();
                disp[joint_dofs[j]] = initial_q[j] as Real;
            }
            mb.apply_displacements(&disp);
            mb.forward_kinematics(&bodies, false);
            mb.update_rigid_bodies(&mut bodies, true);
            // Mass properties are otherwise only computed at the first physics step.
            for &h in &link_bodies {
                if let Some(rb) = bodies.get_mut(h) {
                    rb.recompute_mass_properties_from_colliders(&colliders);
                }
            }
            for ((&h, expected), name) in link_bodies.iter().zip(&link_mprops).zip(&link_names) {
                check_mass_properties(name, &bodies[h], expected)?;
            }
        }

        // --- ball and tee ---
        let b = &config.ball;
        let [tx, ty, tz] = config.tee_position;
        let ball_body = bodies.insert(
            RigidBodyBuilder::dynamic()
                .translation(Vector::new(tx as Real, ty as Real, tz as Real))
                .ccd_enabled(config.ball_ccd)
                .can_sleep(false),
        );
        let ball_col = ColliderBuilder::ball(b.radius as Real)
            .mass(b.mass as Real)
            .friction(b.friction as Real)
            .restitution(b.restitution as Real)
            .collision_groups(InteractionGroups::new(
                GROUP_BALL,
                GROUP_ARM | GROUP_TEE,
                InteractionTestMode::And,
            ))
            .build();
        shapes.extend(shape_info("ball", &ball_col, &Pose::IDENTITY));
        let ball_collider = colliders.insert_with_parent(ball_col, ball_body, &mut bodies);
        let rho = config.tee_radius;
        let top = tz - (b.radius * b.radius - rho * rho).sqrt();
        let height = top - config.ground_z;
        let tee_pose = Pose::from_parts(
            Vector::new(
                tx as Real,
                ty as Real,
                (config.ground_z + 0.5 * height) as Real,
            ),
            Rotation::from_rotation_x(std::f32::consts::FRAC_PI_2),
        );
        let tee_col = ColliderBuilder::cylinder((0.5 * height) as Real, rho as Real)
            .position(tee_pose)
            .friction(b.friction as Real)
            .collision_groups(InteractionGroups::new(
                GROUP_TEE,
                GROUP_BALL,
                InteractionTestMode::And,
            ))
            .build();
        shapes.extend(shape_info("tee", &tee_col, &tee_pose));
        colliders.insert(tee_col);

        let integration = IntegrationParameters {
            dt: config.physics_dt as Real,
            num_solver_iterations: config.solver_iterations,
            ..Default::default()
        };
        // Our dynamics cover the multibody only if every one of its links is on the chain
        // from the root to the bat (the chain is all the model knows).
        let chain_index: Vec<usize> = link_names
            .iter()
            .filter_map(|n| model.link_names.iter().position(|c| c == n))
            .collect();
        let dynamics = (chain_index.len() == link_names.len())
            .then(|| ArmDynamics::new(model.clone(), config.joint_damping));
        let mut sim = Self {
            config,
            model,
            design,
            initial_q,
            nominal_inertia,
            bodies,
            colliders,
            impulse_joints,
            multibodies,
            multibody,
            joint_links,
            joint_dofs,
            child_bodies,
            parent_bodies,
            local_axes,
            link_names,
            link_parents,
            urdf: urdf.to_string(),
            urdf_path: None,
            link_bodies,
            arm_colliders,
            bat_link_index,
            ball_body,
            ball_collider,
            shapes,
            integration,
            dynamics,
            chain_index,
        };
        sim.settle_ball();
        Ok(sim)
    }

    /// Lets the ball come to rest on the tee (the arm's colliders out of the physics) and
    /// keeps that state as the start of every episode, so that an episode may leave the ball
    /// out of the physics until the bat comes near and still meet a ball at rest.
    fn settle_ball(&mut self) {
        let mut world = self.template_world();
        self.set_arm_collisions(&mut world, false);
        let steps = (1.0 / self.config.physics_dt).round() as usize;
        for _ in 0..steps {
            world.step();
        }
        let pose = *world.bodies[self.ball_body].position();
        let ball = &mut self.bodies[self.ball_body];
        ball.set_position(pose, true);
        ball.set_linvel(Vector::ZERO, true);
        ball.set_angvel(Vector::ZERO, true);
    }

    /// A fresh world holding the template: the arm at rest in its initial configuration,
    /// the ball at rest on the tee.
    fn template_world(&self) -> PhysicsWorld {
        PhysicsWorld {
            gravity: Vector::new(0.0, 0.0, -(self.config.gravity as Real)),
            integration_parameters: self.integration,
            bodies: self.bodies.clone(),
            colliders: self.colliders.clone(),
            impulse_joints: self.impulse_joints.clone(),
            multibody_joints: self.multibodies.clone(),
            ..Default::default()
        }
    }

    /// Whether our dynamics move the arm in this configuration.
    fn native_dynamics(&self) -> Option<&ArmDynamics> {
        match self.config.arm_dynamics {
            ArmDynamicsKind::Native => self.dynamics.as_ref(),
            ArmDynamicsKind::Rapier => None,
        }
    }

    /// Whether a joint of state (q, qd) is within two physics steps (plus a milliradian)
    /// of a limit, where rapier's limit constraints must take over.
    fn near_limit(&self, q: &[f64; NUM_JOINTS], qd: &[f64; NUM_JOINTS]) -> bool {
        let dt = self.config.physics_dt;
        q.iter()
            .zip(qd)
            .zip(&self.model.limits)
            .any(|((&q, &v), &(lo, hi))| {
                let margin = 2.0 * v.abs() * dt + 1e-3;
                q - lo < margin || hi - q < margin
            })
    }

    /// Puts the arm of `world` (still in the template's initial configuration, at rest) in
    /// the state (q, qd).
    fn load_arm_state(
        &self,
        world: &mut PhysicsWorld,
        q: &[f64; NUM_JOINTS],
        qd: &[f64; NUM_JOINTS],
    ) {
        if let Some(mb) = world.multibody_joints.get_multibody_mut(self.multibody) {
            let mut disp: Vec<Real> = vec![0.0; mb.ndofs()];
            for j in 0..NUM_JOINTS {
                disp[self.joint_dofs[j]] = (q[j] - self.initial_q[j]) as Real;
            }
            mb.apply_displacements(&disp);
            let mut v = mb.generalized_velocity_mut();
            for j in 0..NUM_JOINTS {
                v[self.joint_dofs[j]] = qd[j] as Real;
            }
            mb.forward_kinematics(&world.bodies, false);
            mb.update_rigid_bodies(&mut world.bodies, true);
        }
    }

    /// The configuration (validated).
    pub fn config(&self) -> &TballConfig {
        &self.config
    }

    /// Names of the 7 revolute joints, shoulder to wrist.
    pub fn joint_names(&self) -> &[String] {
        &self.model.joint_names
    }

    /// (lower, upper) limits of the 7 joints (rad).
    pub fn joint_limits(&self) -> &[(f64, f64)] {
        &self.model.limits
    }

    /// Effort limits of the 7 joints (N m).
    pub fn effort_limits(&self) -> &[f64] {
        &self.model.efforts
    }

    /// Diagonal of the joint-space inertia matrix at the initial configuration (kg m^2).
    pub fn nominal_inertia(&self) -> [f64; NUM_JOINTS] {
        self.nominal_inertia
    }

    /// Per joint, the viscous damping (N m s / rad) and armature (kg m^2) of rapier's
    /// multibody as the simulation set them (read back from the multibody itself).
    pub fn joint_damping_and_armature(&self) -> ([f64; NUM_JOINTS], [f64; NUM_JOINTS]) {
        let mut damping = [f64::NAN; NUM_JOINTS];
        let mut armature = [f64::NAN; NUM_JOINTS];
        if let Some(mb) = self.multibodies.get_multibody(self.multibody) {
            for j in 0..NUM_JOINTS {
                let dof = self.joint_dofs[j];
                damping[j] = mb.damping().get(dof).map_or(f64::NAN, |v| *v as f64);
                armature[j] = mb.armature().get(dof).map_or(f64::NAN, |v| *v as f64);
            }
        }
        (damping, armature)
    }

    /// Joint angles at the start of every episode (at rest).
    pub fn initial_configuration(&self) -> [f64; NUM_JOINTS] {
        self.initial_q
    }

    /// The design of the demonstration swing (key poses and timing).
    pub fn demo_design(&self) -> &SwingDesign {
        &self.design
    }

    /// Names of all links (as in [`Recording::link_names`]).
    pub fn link_names(&self) -> &[String] {
        &self.link_names
    }

    /// Per link (order of [`TballSim::link_names`]): the parent link in the URDF tree
    /// (`None` for the root).
    pub fn link_parents(&self) -> &[Option<String>] {
        &self.link_parents
    }

    /// The URDF text the simulation was built from.
    pub fn urdf(&self) -> &str {
        &self.urdf
    }

    /// The URDF file, if built by [`TballSim::from_urdf_file`].
    pub fn urdf_path(&self) -> Option<&Path> {
        self.urdf_path.as_deref()
    }

    /// Records `path` as where the URDF text came from (for a simulation built with
    /// [`TballSim::from_urdf_str`] from text the caller read itself, e.g. from a pipe).
    pub fn with_urdf_path(mut self, path: &Path) -> Self {
        self.urdf_path = Some(path.to_path_buf());
        self
    }

    /// Drawable primitives of the scene.
    pub fn shapes(&self) -> &[ShapeInfo] {
        &self.shapes
    }

    /// World position of the bat's sweet spot and the bat axis for joint angles `q`
    /// (our forward kinematics).
    pub fn sweet_spot(&self, q: &[f64; NUM_JOINTS]) -> ([f64; 3], [f64; 3]) {
        let (p, a) = self.model.bat_point(q, self.config.sweet_spot_from_tip);
        ([p.x, p.y, p.z], [a.x, a.y, a.z])
    }

    /// Runs one episode: the arm tracks `desired` from the initial configuration; stops soon
    /// after the ball leaves the arm unless `record` is set (then the whole swing is run).
    pub fn episode(&self, desired: &JointTrajectory, record: bool) -> Result<Episode, TballError> {
        self.episode_with(
            desired,
            &EpisodeOptions {
                record,
                stop_after_release: !record,
                ..Default::default()
            },
        )
    }

    /// Runs one episode with explicit options.
    pub fn episode_with(
        &self,
        desired: &JointTrajectory,
        options: &EpisodeOptions,
    ) -> Result<Episode, TballError> {
        let cfg = &self.config;
        desired.validate(cfg.policy_dt)?;
        let mut world = self.template_world();
        let dt = cfg.physics_dt;
        let substeps = cfg.substeps();
        let swing_steps = (cfg.episode_duration / dt).round() as usize;
        let flight_steps = if options.simulate_flight {
            (options.max_flight_time.max(0.0) / dt).round() as usize
        } else {
            0
        };
        let release_steps = (cfg.release_delay / dt).round() as usize;
        let gains = &cfg.gains;
        let kp: [f64; NUM_JOINTS] = std::array::from_fn(|j| gains.omega[j] * gains.omega[j]);
        let kd: [f64; NUM_JOINTS] = std::array::from_fn(|j| 2.0 * gains.zeta[j] * gains.omega[j]);

        let mut recording = options.record.then(|| Recording {
            times: Vec::new(),
            link_names: self.link_names.clone(),
            link_parents: self.link_parents.clone(),
            joint_names: self.model.joint_names.clone(),
            link_poses: Vec::new(),
            ball: Vec::new(),
            joint_positions: Vec::new(),
            joint_velocities: Vec::new(),
            desired_positions: Vec::new(),
            desired_velocities: Vec::new(),
            flight: Vec::new(),
            shapes: self.shapes.clone(),
        });

        let mut sq_err = [0.0f64; NUM_JOINTS];
        let mut max_err = 0.0f64;
        let mut err_count = 0usize;
        let mut saturated = 0usize;
        let mut speed_ratio = 0.0f64;
        let mut contact: Option<ContactInfo> = None;
        let mut last_touch: Option<usize> = None;
        let mut release: Option<(f64, [f64; 3], [f64; 3])> = None;
        let mut simulated_distance = None;
        let mut steps_done = 0usize;
        let tee_x = cfg.tee_position[0];
        // The ball and the arm colliders wait outside the physics until the hand or bat
        // comes within `contact_window` of the ball (see `TballConfig::contact_window`).
        let mut ball_in = !cfg.contact_window.is_finite();
        if !ball_in {
            self.set_ball_in_world(&mut world, false);
        }
        // The arm's state while our dynamics move it (`None`: rapier's multibody does).
        let native = self.native_dynamics();
        let mut own_state = native.map(|_| (self.initial_q, [0.0; NUM_JOINTS]));
        let mut rapier_steps = 0usize;

        for step in 0..swing_steps + flight_steps {
            let t = step as f64 * dt;
            let in_swing = step < swing_steps;
            let d = desired.sample(t);
            let (q, qd) = own_state.unwrap_or_else(|| self.joint_state(&world));
            if q.iter().chain(qd.iter()).any(|v| !v.is_finite()) {
                return Err(TballError::Diverged { step });
            }
            let near_ball = !ball_in
                && self.model.hand_bat_distance(&q, &cfg.tee_position) < cfg.contact_window;
            if own_state.is_some() && (near_ball || self.near_limit(&q, &qd)) {
                self.load_arm_state(&mut world, &q, &qd);
                own_state = None;
            }
            if near_ball {
                ball_in = true;
                self.set_ball_in_world(&mut world, true);
            }
            if in_swing {
                for j in 0..NUM_JOINTS {
                    speed_ratio = speed_ratio.max(qd[j].abs() / self.model.velocities[j]);
                    let e = d.q[j] - q[j];
                    sq_err[j] += e * e;
                    max_err = max_err.max(e.abs());
                }
                err_count += 1;
            }
            if let Some(rec) = recording.as_mut()
                && step % substeps == 0
                && in_swing
            {
                self.record_frame(&world, own_state.is_some(), rec, t, (q, qd), (d.q, d.qd));
            }

            // Controller.
            let mass = self.model.mass_matrix(&q);
            let mut acc = nalgebra::SVector::<f64, NUM_JOINTS>::zeros();
            for j in 0..NUM_JOINTS {
                acc[j] = gains.feedforward * d.qdd[j]
                    + kp[j] * (d.q[j] - q[j])
                    + kd[j] * (d.qd[j] - qd[j]);
            }
            let tau_cmd = mass * acc;
            let mut tau = [0.0; NUM_JOINTS];
            for j in 0..NUM_JOINTS {
                tau[j] = tau_cmd[j];
                let limit = self.model.efforts[j];
                if tau[j].abs() > limit {
                    tau[j] = tau[j].clamp(-limit, limit);
                    if in_swing {
                        saturated += 1;
                    }
                }
            }
            steps_done = step + 1;
            if let (Some(dynamics), Some((q, qd))) = (native, own_state.as_mut()) {
                // Nothing else moves: the ball rests out of the physics.
                if !dynamics.step(q, qd, &tau, dt, cfg.solver_iterations, Default::default()) {
                    return Err(TballError::Diverged { step });
                }
                // Nothing touched the ball yet, so the episode ends with the swing.
                if steps_done >= swing_steps {
                    break;
                }
                continue;
            }
            self.apply_joint_torques(&mut world, &tau);

            world.step();
            rapier_steps += 1;
            let now = steps_done as f64 * dt;

            // Contacts between the arm and the ball.
            let touching = self.arm_colliders.iter().find(|(c, _)| {
                world
                    .narrow_phase
                    .contact_pair(*c, self.ball_collider)
                    .is_some_and(|p| {
                        p.manifolds()
                            .iter()
                            .any(|m| m.points.iter().any(|c| c.data.impulse > 0.0))
                    })
            });
            if let Some(&(_, link)) = touching {
                last_touch = Some(step);
                if contact.is_none() {
                    contact = Some(self.contact_info(&world, link, now));
                }
            } else if let Some(lt) = last_touch
                && release.is_none()
                && step - lt >= release_steps
            {
                release = Some(self.ball_state(&world, now));
            }
            let ball = world.bodies[self.ball_body].translation();
            if !ball.is_finite() {
                return Err(TballError::Diverged { step });
            }
            if step + 1 == swing_steps && contact.is_some() && release.is_none() {
                release = Some(self.ball_state(&world, now));
            }
            if options.simulate_flight && release.is_some() && simulated_distance.is_none() {
                let z = ball.z as f64;
                if z <= cfg.ground_z {
                    // Interpolate the crossing linearly within the last step.
                    let v = world.bodies[self.ball_body].linvel();
                    let z_prev = z - v.z as f64 * dt;
                    let a = if z_prev > z {
                        ((z_prev - cfg.ground_z) / (z_prev - z)).clamp(0.0, 1.0)
                    } else {
                        1.0
                    };
                    let x = ball.x as f64 - (1.0 - a) * v.x as f64 * dt;
                    simulated_distance = Some(x - tee_x);
                }
            }
            let done_swing = step + 1 >= swing_steps;
            if options.simulate_flight {
                if simulated_distance.is_some() && done_swing {
                    break;
                }
                if done_swing && contact.is_none() {
                    break;
                }
            } else if (options.stop_after_release && !options.record && release.is_some())
                || done_swing
            {
                break;
            }
        }
        if let Some(rec) = recording.as_mut() {
            let state = own_state.unwrap_or_else(|| self.joint_state(&world));
            let d = desired.sample(steps_done as f64 * dt);
            let native = own_state.is_some();
            self.record_frame(
                &world,
                native,
                rec,
                steps_done as f64 * dt,
                state,
                (d.q, d.qd),
            );
            if let Some((t, p, v)) = &release {
                rec.flight = ballistic_flight(*p, *v, cfg.gravity, cfg.ground_z, *t, cfg.policy_dt);
            }
        }

        let n = err_count.max(1) as f64;
        let per_joint: [f64; NUM_JOINTS] = std::array::from_fn(|j| (sq_err[j] / n).sqrt());
        let rms = (sq_err.iter().sum::<f64>() / (n * NUM_JOINTS as f64)).sqrt();
        let distance = match &release {
            Some((_, p, v)) => ballistic_landing_x(*p, *v, cfg.gravity, cfg.ground_z) - tee_x,
            None => 0.0,
        };
        Ok(Episode {
            hit: contact.is_some(),
            hit_time: contact.as_ref().map(|c| c.time),
            contact,
            ball_velocity: release.map(|r| r.2),
            release_position: release.map(|r| r.1),
            release_time: release.map(|r| r.0),
            distance: if distance.is_finite() { distance } else { 0.0 },
            simulated_distance,
            tracking_rms: rms,
            tracking_max: max_err,
            tracking_rms_per_joint: per_joint,
            saturated,
            speed_ratio,
            physics_steps: steps_done,
            rapier_steps,
            recording,
        })
    }

    /// Takes the ball and the arm's colliders out of the physics (`inside = false`: the
    /// ball body is disabled at rest on the tee, the arm's colliders collide with nothing)
    /// or puts them back. The arm's colliders stay enabled: they carry the links' mass
    /// ([`attach_mass_properties`]), and a disabled collider's mass leaves its body (a
    /// massless multibody whose state rapier soon turns to NaN).
    fn set_ball_in_world(&self, world: &mut PhysicsWorld, inside: bool) {
        world.bodies[self.ball_body].set_enabled(inside);
        self.set_arm_collisions(world, inside);
    }

    fn set_arm_collisions(&self, world: &mut PhysicsWorld, on: bool) {
        let filter = if on { GROUP_BALL } else { Group::NONE };
        for &(c, _) in &self.arm_colliders {
            if let Some(col) = world.colliders.get_mut(c) {
                col.set_collision_groups(InteractionGroups::new(
                    GROUP_ARM,
                    filter,
                    InteractionTestMode::And,
                ));
            }
        }
    }

    /// Replaces the torques of the arm's links by the joint torques `tau` (N m): each is
    /// applied about the joint's world axis (taken at the start of the physics step) as equal
    /// and opposite torques on the joint's child and parent links.
    fn apply_joint_torques(&self, world: &mut PhysicsWorld, tau: &[f64; NUM_JOINTS]) {
        for &h in &self.link_bodies {
            if let Some(rb) = world.bodies.get_mut(h) {
                rb.reset_torques(false);
            }
        }
        for (j, &t) in tau.iter().enumerate() {
            let axis = *world.bodies[self.child_bodies[j]].rotation() * self.local_axes[j];
            let torque = axis * t as Real;
            world.bodies[self.child_bodies[j]].add_torque(torque, false);
            world.bodies[self.parent_bodies[j]].add_torque(-torque, false);
        }
    }

    /// Simulates the arm alone (the ball is taken out of the world) from the state of
    /// `motion` for `motion.steps` physics steps of [`TballConfig::physics_dt`], with the
    /// joint torques `torque(k, t_k, q_k, qd_k)` held constant over step k (zero-order hold;
    /// no effort clamp, no controller). The dynamics are the episodes' own
    /// ([`TballConfig::arm_dynamics`]): the same chain, joint damping
    /// ([`TballConfig::joint_damping`]) and integrator (semi-implicit Euler over
    /// `solver_iterations` substeps with implicit damping; rapier's multibody also linearises
    /// the Coriolis term implicitly), and the same hand-over to rapier near a joint limit. With `motion.gravity`
    /// false the links feel no gravity, as in the episodes (ideal gravity compensation);
    /// with true they fall under [`TballConfig::gravity`]. Used to cross-check the
    /// dynamics against another simulator (`tests/mujoco_crosscheck.py`).
    pub fn arm_motion(
        &self,
        motion: &ArmMotion,
        mut torque: impl FnMut(usize, f64, &[f64; NUM_JOINTS], &[f64; NUM_JOINTS]) -> [f64; NUM_JOINTS],
    ) -> Result<ArmTrajectory, TballError> {
        for (j, (&q, &(lo, hi))) in motion.q0.iter().zip(&self.model.limits).enumerate() {
            if !(q.is_finite() && (!motion.joint_limits || (q >= lo && q <= hi))) {
                return Err(TballError::InvalidConfig {
                    name: "ArmMotion::q0",
                    value: q,
                    reason: JOINT_OUTSIDE_LIMITS[j],
                });
            }
        }
        if let Some(&v) = motion.qd0.iter().find(|v| !v.is_finite()) {
            return Err(TballError::InvalidConfig {
                name: "ArmMotion::qd0",
                value: v,
                reason: "must be finite",
            });
        }
        let cfg = &self.config;
        let mut world = self.template_world();
        world.bodies[self.ball_body].set_enabled(false);
        let scale = if motion.gravity { 1.0 } else { 0.0 };
        for &h in &self.link_bodies {
            world.bodies[h].set_gravity_scale(scale, false);
        }
        if !motion.joint_limits
            && let Some(mb) = world.multibody_joints.get_multibody_mut(self.multibody)
        {
            for link in mb.links_mut() {
                link.joint.data.limit_axes = JointAxesMask::empty();
            }
        }
        let gravity = nalgebra::Vector3::new(0.0, 0.0, -cfg.gravity * scale as f64);
        let native = self.native_dynamics();
        let mut own_state = native.map(|_| (motion.q0, motion.qd0));
        if own_state.is_none() {
            self.load_arm_state(&mut world, &motion.q0, &motion.qd0);
        }
        let dt = cfg.physics_dt;
        let mut out = ArmTrajectory {
            times: Vec::with_capacity(motion.steps + 1),
            q: Vec::with_capacity(motion.steps + 1),
            qd: Vec::with_capacity(motion.steps + 1),
        };
        for k in 0..=motion.steps {
            let t = k as f64 * dt;
            let (q, qd) = own_state.unwrap_or_else(|| self.joint_state(&world));
            if q.iter().chain(qd.iter()).any(|v| !v.is_finite()) {
                return Err(TballError::Diverged { step: k });
            }
            out.times.push(t);
            out.q.push(q);
            out.qd.push(qd);
            if k == motion.steps {
                break;
            }
            if own_state.is_some() && motion.joint_limits && self.near_limit(&q, &qd) {
                self.load_arm_state(&mut world, &q, &qd);
                own_state = None;
            }
            let tau = torque(k, t, &q, &qd);
            if let (Some(dynamics), Some((q, qd))) = (native, own_state.as_mut()) {
                if !dynamics.step(q, qd, &tau, dt, cfg.solver_iterations, gravity) {
                    return Err(TballError::Diverged { step: k });
                }
                continue;
            }
            self.apply_joint_torques(&mut world, &tau);
            world.step();
        }
        Ok(out)
    }

    fn joint_state(&self, world: &PhysicsWorld) -> ([f64; NUM_JOINTS], [f64; NUM_JOINTS]) {
        let mut q = [f64::NAN; NUM_JOINTS];
        let mut qd = [f64::NAN; NUM_JOINTS];
        if let Some(mb) = world.multibody_joints.get_multibody(self.multibody) {
            let v = mb.generalized_velocity();
            for j in 0..NUM_JOINTS {
                if let Some(link) = mb.link(self.joint_links[j]) {
                    q[j] = link.joint.coords()[3] as f64;
                }
                if let Some(x) = v.get(self.joint_dofs[j]) {
                    qd[j] = *x as f64;
                }
            }
        }
        (q, qd)
    }

    fn ball_state(&self, world: &PhysicsWorld, now: f64) -> (f64, [f64; 3], [f64; 3]) {
        let rb = &world.bodies[self.ball_body];
        (now, v3(rb.translation()), v3(rb.linvel()))
    }

    fn contact_info(&self, world: &PhysicsWorld, link: usize, now: f64) -> ContactInfo {
        let mut info = ContactInfo {
            time: now,
            link: self.link_names[link].clone(),
            bat_speed: None,
            from_tip: None,
            height_offset: None,
        };
        if link == self.bat_link_index {
            let rb = &world.bodies[self.link_bodies[link]];
            let pose = rb.position();
            let c = self.model.bat_center;
            let a = self.model.bat_axis.into_inner();
            let center = pose.transform_point(Vector::new(c.x as Real, c.y as Real, c.z as Real));
            let axis = pose.transform_vector(Vector::new(a.x as Real, a.y as Real, a.z as Real));
            let ball = world.bodies[self.ball_body].translation();
            let h = self.model.bat_half_length as Real;
            let s = (ball - center).dot(axis).clamp(-h, h);
            let p = center + axis * s;
            info.bat_speed = Some(rb.velocity_at_point(p).length() as f64);
            info.from_tip = Some((h - s) as f64);
            info.height_offset = Some((ball.z - p.z) as f64);
        }
        info
    }

    /// Records one frame; `native`: the arm's poses follow from our forward kinematics of
    /// `measured` (rapier's bodies then still hold the initial configuration).
    fn record_frame(
        &self,
        world: &PhysicsWorld,
        native: bool,
        rec: &mut Recording,
        t: f64,
        measured: ([f64; NUM_JOINTS], [f64; NUM_JOINTS]),
        desired: ([f64; NUM_JOINTS], [f64; NUM_JOINTS]),
    ) {
        rec.times.push(t);
        let poses = if native {
            let chain = self.model.link_poses(&measured.0);
            self.chain_index
                .iter()
                .map(|&k| RecPose::from_isometry(&chain[k]))
                .collect()
        } else {
            self.link_bodies
                .iter()
                .map(|h| RecPose::from_rapier(world.bodies[*h].position()))
                .collect()
        };
        rec.link_poses.push(poses);
        rec.ball.push(RecPose::from_rapier(
            world.bodies[self.ball_body].position(),
        ));
        rec.joint_positions.push(measured.0);
        rec.joint_velocities.push(measured.1);
        rec.desired_positions.push(desired.0);
        rec.desired_velocities.push(desired.1);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tball::ARM7_URDF;

    /// The hand's smallest principal moment is a double one, which parry's eigensolver got
    /// wrong (moments about x and y swapped); rapier must now hold the URDF tensor.
    #[test]
    fn link_inertia_is_the_urdf_tensor() {
        let sim = TballSim::from_urdf_str(ARM7_URDF, TballConfig::default()).unwrap();
        let hand = sim
            .link_names
            .iter()
            .position(|n| n == "hand_link")
            .unwrap();
        let mp = &sim.bodies[sim.link_bodies[hand]]
            .mass_properties()
            .local_mprops;
        let i = mp.reconstruct_inertia_matrix();
        let diag = [i.x_axis.x, i.y_axis.y, i.z_axis.z];
        for (got, want) in diag.iter().zip([0.000516679, 0.000322924, 0.000322924]) {
            assert!((got - want).abs() < 1e-9, "{diag:?}");
        }
        assert!((mp.local_com.z + 0.045).abs() < 1e-7);
    }

    /// The recording of a native step draws the links where rapier's bodies would be: our
    /// forward kinematics and rapier's poses of the template agree (f32 rounding).
    #[test]
    fn native_link_poses_are_rapiers() {
        let sim = TballSim::from_urdf_str(ARM7_URDF, TballConfig::default()).unwrap();
        let chain = sim.model.link_poses(&sim.initial_q);
        for (i, &h) in sim.link_bodies.iter().enumerate() {
            let ours = RecPose::from_isometry(&chain[sim.chain_index[i]]);
            let theirs = RecPose::from_rapier(sim.bodies[h].position());
            for k in 0..3 {
                assert!((ours.translation[k] - theirs.translation[k]).abs() < 1e-5);
            }
            let dot: f64 = (0..4).map(|k| ours.rotation[k] * theirs.rotation[k]).sum();
            assert!(dot.abs() > 1.0 - 1e-6, "link {i}: {ours:?} {theirs:?}");
        }
    }

    /// The settled ball stays where it is: a second of rapier moves it by less than a
    /// micrometre, so keeping it out of the physics until the bat comes near changes nothing.
    #[test]
    fn the_settled_ball_rests_on_the_tee() {
        let sim = TballSim::from_urdf_str(ARM7_URDF, TballConfig::default()).unwrap();
        let mut world = sim.template_world();
        sim.set_arm_collisions(&mut world, false);
        let start = world.bodies[sim.ball_body].translation();
        for _ in 0..400 {
            world.step();
        }
        let moved = (world.bodies[sim.ball_body].translation() - start).length();
        assert!(moved < 1e-6, "{moved} m");
    }

    /// Native and rapier arm dynamics integrate the same motion: free motion with gravity
    /// from a moving state for 0.5 s, each extrapolated to zero step from 1e-4 and 2e-4 s
    /// (Richardson; both are first order, and at 1e-4 s each is still about 2e-3 rad from
    /// the exact motion, tests/mujoco_crosscheck.py), agree to 1e-3 rad.
    #[test]
    fn native_and_rapier_arms_agree() {
        let run = |kind, dt: f64| {
            let config = TballConfig {
                physics_dt: dt,
                policy_dt: 0.01,
                arm_dynamics: kind,
                ..TballConfig::default()
            };
            let sim = TballSim::from_urdf_str(ARM7_URDF, config).unwrap();
            let motion = ArmMotion {
                q0: [-0.8, -0.4, -0.5, 1.6, -0.6, 0.4, -0.2],
                qd0: [1.0, 0.5, -0.8, -0.5, 1.0, -0.5, 0.3],
                steps: (0.5 / dt).round() as usize,
                gravity: true,
                joint_limits: false,
            };
            sim.arm_motion(&motion, |_, _, _, _| [0.0; NUM_JOINTS])
                .unwrap()
                .q
        };
        let extrapolated = |kind| {
            let (fine, coarse) = (run(kind, 1e-4), run(kind, 2e-4));
            coarse
                .iter()
                .enumerate()
                .map(|(k, c)| -> [f64; NUM_JOINTS] {
                    std::array::from_fn(|j| 2.0 * fine[2 * k][j] - c[j])
                })
                .collect::<Vec<_>>()
        };
        let (a, b) = (
            extrapolated(ArmDynamicsKind::Native),
            extrapolated(ArmDynamicsKind::Rapier),
        );
        let worst = a
            .iter()
            .zip(&b)
            .flat_map(|(x, y)| x.iter().zip(y).map(|(u, v)| (u - v).abs()))
            .fold(0.0, f64::max);
        assert!(worst < 1e-3, "{worst} rad");
    }

    /// A joint driven into its limit is handed to rapier, whose limit holds it.
    #[test]
    fn a_joint_limit_hands_the_arm_to_rapier() {
        let sim = TballSim::from_urdf_str(ARM7_URDF, TballConfig::default()).unwrap();
        let (lo, hi) = sim.model.limits[3];
        let mut q0 = sim.initial_q;
        q0[3] = hi - 0.05;
        let mut qd0 = [0.0; NUM_JOINTS];
        qd0[3] = 5.0;
        let motion = ArmMotion {
            q0,
            qd0,
            steps: 200,
            gravity: false,
            joint_limits: true,
        };
        let traj = sim
            .arm_motion(&motion, |_, _, _, _| [0.0; NUM_JOINTS])
            .unwrap();
        let top = traj.q.iter().map(|q| q[3]).fold(f64::MIN, f64::max);
        assert!(top <= hi + 0.02 && top > hi - 0.01, "{lo} {hi} {top}");
    }

    #[test]
    fn the_native_arm_needs_a_finite_contact_window() {
        let config = TballConfig {
            contact_window: f64::INFINITY,
            ..TballConfig::default()
        };
        assert!(matches!(
            TballSim::from_urdf_str(ARM7_URDF, config),
            Err(TballError::InvalidConfig {
                name: "contact_window",
                ..
            })
        ));
    }
}
