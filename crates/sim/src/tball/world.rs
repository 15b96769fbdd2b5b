//! The rapier world of the T-ball scene, built once from the URDF: the arm as a multibody
//! (with its links' mass properties set by us), the ball resting on the tee; and what an
//! episode does to a copy of it (take the ball out of the physics and back, apply joint
//! torques, load an arm state, read the joint state back).

use std::path::Path;

use rapier3d::prelude::*;
use rapier3d_urdf::{UrdfLoaderOptions, UrdfMultibodyOptions, UrdfRobot, urdf_rs};

use super::kinematics::ArmModel;
use super::mass::{attach_mass_properties, check_mass_properties, link_mass_properties};
use super::recording::{Pose as RecPose, ShapeInfo, ShapeKind};
use super::{NUM_JOINTS, TballConfig, TballError};

const GROUP_ARM: Group = Group::GROUP_1;
const GROUP_BALL: Group = Group::GROUP_2;
const GROUP_TEE: Group = Group::GROUP_3;

/// The template world and the handles into it: every episode steps a clone of it.
pub(super) struct ArmWorld {
    pub bodies: RigidBodySet,
    pub colliders: ColliderSet,
    pub impulse_joints: ImpulseJointSet,
    pub multibodies: MultibodyJointSet,
    pub multibody: MultibodyIndex,
    /// Per joint: its link in the multibody, its degree of freedom, its child and parent
    /// bodies and its axis in the child's frame.
    pub joint_links: [usize; NUM_JOINTS],
    pub joint_dofs: [usize; NUM_JOINTS],
    pub child_bodies: [RigidBodyHandle; NUM_JOINTS],
    pub parent_bodies: [RigidBodyHandle; NUM_JOINTS],
    pub local_axes: [Vector; NUM_JOINTS],
    /// Per link (the loader's order): name, parent link, body.
    pub link_names: Vec<String>,
    pub link_parents: Vec<Option<String>>,
    pub link_bodies: Vec<RigidBodyHandle>,
    /// The arm's colliders with the index of their link.
    pub arm_colliders: Vec<(ColliderHandle, usize)>,
    pub bat_link_index: usize,
    pub ball_body: RigidBodyHandle,
    pub ball_collider: ColliderHandle,
    /// Drawable primitives of the scene.
    pub shapes: Vec<ShapeInfo>,
    pub integration: IntegrationParameters,
    pub gravity: Real,
    /// The joint angles the template's arm rests in.
    pub initial_q: [f64; NUM_JOINTS],
}

/// The URDF arm as the loader gives it, with what we read off it before insertion.
struct LoadedArm {
    robot: UrdfRobot,
    link_mprops: Vec<MassProperties>,
    link_names: Vec<String>,
    link_parents: Vec<Option<String>>,
    joint_names: Vec<String>,
}

/// Where the model's joints are in the multibody.
struct JointMap {
    multibody: MultibodyIndex,
    joint_links: [usize; NUM_JOINTS],
    child_bodies: [RigidBodyHandle; NUM_JOINTS],
    parent_bodies: [RigidBodyHandle; NUM_JOINTS],
}

/// A rapier vector in f64.
pub(super) fn v3(v: Vector) -> [f64; 3] {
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

impl ArmWorld {
    /// Builds the world: the arm of `robot` (whose chain is `model`) at rest in `initial_q`,
    /// the ball of `config` settled on its tee.
    pub fn build(
        robot: &urdf_rs::Robot,
        model: &ArmModel,
        config: &TballConfig,
        initial_q: &[f64; NUM_JOINTS],
    ) -> Result<Self, TballError> {
        let loaded = load_arm(robot, config);
        let mut bodies = RigidBodySet::new();
        let mut colliders = ColliderSet::new();
        let mut multibodies = MultibodyJointSet::new();
        let handles = loaded.robot.insert_using_multibody_joints(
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
                shapes.extend(shape_info(&loaded.link_names[i], col, &pose));
            }
        }
        let bat_link_index = loaded
            .link_names
            .iter()
            .position(|n| *n == model.bat_link)
            .ok_or_else(|| TballError::NoBat {
                message: format!("bat link {} was dropped by the loader", model.bat_link),
            })?;
        let map = map_joints(model, &loaded.joint_names, &handles.joints, &multibodies)?;
        let (joint_dofs, local_axes) = {
            let mb = multibodies
                .get_multibody_mut(map.multibody)
                .ok_or_else(|| TballError::UrdfUnsupported {
                    message: "multibody missing".into(),
                })?;
            pose_arm(mb, &mut bodies, model, config, &map, initial_q)?
        };
        // Mass properties are otherwise only computed at the first physics step.
        for &h in &link_bodies {
            if let Some(rb) = bodies.get_mut(h) {
                rb.recompute_mass_properties_from_colliders(&colliders);
            }
        }
        for ((&h, expected), name) in link_bodies
            .iter()
            .zip(&loaded.link_mprops)
            .zip(&loaded.link_names)
        {
            check_mass_properties(name, &bodies[h], expected)?;
        }
        let (ball_body, ball_collider) =
            add_ball_and_tee(&mut bodies, &mut colliders, &mut shapes, config);
        let mut world = Self {
            bodies,
            colliders,
            impulse_joints: ImpulseJointSet::new(),
            multibodies,
            multibody: map.multibody,
            joint_links: map.joint_links,
            joint_dofs,
            child_bodies: map.child_bodies,
            parent_bodies: map.parent_bodies,
            local_axes,
            link_names: loaded.link_names,
            link_parents: loaded.link_parents,
            link_bodies,
            arm_colliders,
            bat_link_index,
            ball_body,
            ball_collider,
            shapes,
            integration: IntegrationParameters {
                dt: config.physics_dt as Real,
                num_solver_iterations: config.solver_iterations,
                ..Default::default()
            },
            gravity: config.gravity as Real,
            initial_q: *initial_q,
        };
        world.settle_ball(config.physics_dt);
        Ok(world)
    }

    /// Lets the ball come to rest on the tee (the arm's colliders out of the physics) and
    /// keeps that state as the start of every episode, so that an episode may leave the ball
    /// out of the physics until the bat comes near and still meet a ball at rest.
    fn settle_ball(&mut self, physics_dt: f64) {
        let mut world = self.template();
        self.set_arm_collisions(&mut world, false);
        let steps = (1.0 / physics_dt).round() as usize;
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
    pub fn template(&self) -> PhysicsWorld {
        PhysicsWorld {
            gravity: Vector::new(0.0, 0.0, -self.gravity),
            integration_parameters: self.integration,
            bodies: self.bodies.clone(),
            colliders: self.colliders.clone(),
            impulse_joints: self.impulse_joints.clone(),
            multibody_joints: self.multibodies.clone(),
            ..Default::default()
        }
    }

    /// Takes the ball and the arm's colliders out of the physics (`inside = false`: the
    /// ball body is disabled at rest on the tee, the arm's colliders collide with nothing)
    /// or puts them back. The arm's colliders stay enabled: they carry the links' mass
    /// ([`super::mass`]), and a disabled collider's mass leaves its body (a
    /// massless multibody whose state rapier soon turns to NaN).
    pub fn set_ball_in_world(&self, world: &mut PhysicsWorld, inside: bool) {
        world.bodies[self.ball_body].set_enabled(inside);
        self.set_arm_collisions(world, inside);
    }

    /// Lets the arm's colliders collide with the ball (`on`) or with nothing.
    pub fn set_arm_collisions(&self, world: &mut PhysicsWorld, on: bool) {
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
    pub fn apply_joint_torques(&self, world: &mut PhysicsWorld, tau: &[f64; NUM_JOINTS]) {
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

    /// Puts the arm of `world` (still in the template's initial configuration, at rest) in
    /// the state (q, qd).
    pub fn load_arm_state(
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

    /// The limits of the episodes on the arm of `world`, after a physics step: every joint
    /// faster than its velocity limit (`velocities`, rad/s) is slowed to it (the
    /// velocity-limited drive; rapier computes the links' velocities from these at the
    /// start of the next step), and every joint rapier's limit constraint let past its
    /// position limit (`limits`, rad) is put back on it, its velocity into the stop removed
    /// (the hard stop of our dynamics). In f32 the limits are rounded inwards, so the
    /// clamped values never exceed them. Returns whether a joint was slowed and whether one
    /// was stopped.
    pub fn enforce_limits(
        &self,
        world: &mut PhysicsWorld,
        velocities: &[f64],
        limits: &[(f64, f64)],
    ) -> (bool, bool) {
        let (mut clamped, mut stopped) = (false, false);
        let Some(mb) = world.multibody_joints.get_multibody_mut(self.multibody) else {
            return (false, false);
        };
        let inward = |x: f64, up: bool| -> Real {
            let r = x as Real;
            match (up, f64::from(r) > x, f64::from(r) < x) {
                (true, true, _) => r.next_down(),
                (false, _, true) => r.next_up(),
                _ => r,
            }
        };
        let mut disp: Vec<Real> = Vec::new();
        for j in 0..NUM_JOINTS {
            let dof = self.joint_dofs[j];
            let Some(q) = mb.link(self.joint_links[j]).map(|l| l.joint.coords()[3]) else {
                continue;
            };
            let mut v = mb.generalized_velocity_mut();
            let Some(x) = v.get_mut(dof) else { continue };
            let limit = inward(velocities[j], true);
            if x.abs() > limit {
                *x = limit.copysign(*x);
                clamped = true;
            }
            let (lo, hi) = (inward(limits[j].0, false), inward(limits[j].1, true));
            let stop = if q < lo {
                *x = x.max(0.0);
                lo
            } else if q > hi {
                *x = x.min(0.0);
                hi
            } else {
                continue;
            };
            if disp.is_empty() {
                disp = vec![0.0; mb.ndofs()];
            }
            disp[dof] = stop - q;
            stopped = true;
        }
        if stopped {
            mb.apply_displacements(&disp);
            mb.forward_kinematics(&world.bodies, false);
            mb.update_rigid_bodies(&mut world.bodies, true);
        }
        (clamped, stopped)
    }

    /// The joint angles and velocities of the arm of `world` (NaN where rapier has none).
    pub fn joint_state(&self, world: &PhysicsWorld) -> ([f64; NUM_JOINTS], [f64; NUM_JOINTS]) {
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

    /// Per joint, the viscous damping (N m s / rad) and armature (kg m^2) of the template's
    /// multibody.
    pub fn damping_and_armature(&self) -> ([f64; NUM_JOINTS], [f64; NUM_JOINTS]) {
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
}

/// Reads the arm of `robot` with rapier's URDF loader (fixed root, no self contacts, no
/// gravity on the links), with our mass properties of its links.
fn load_arm(robot: &urdf_rs::Robot, config: &TballConfig) -> LoadedArm {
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
    let mut urdf_robot = UrdfRobot::from_robot(robot, options, Path::new("."));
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
    LoadedArm {
        robot: urdf_robot,
        link_mprops,
        link_names,
        link_parents,
        joint_names,
    }
}

/// Finds the model's joints among the inserted ones (`loaded` names them) and checks that
/// they form one multibody.
fn map_joints(
    model: &ArmModel,
    loaded: &[String],
    joints: &[rapier3d_urdf::UrdfJointHandle<Option<MultibodyJointHandle>>],
    multibodies: &MultibodyJointSet,
) -> Result<JointMap, TballError> {
    let mut joint_links = [0usize; NUM_JOINTS];
    let mut child_bodies = [RigidBodyHandle::invalid(); NUM_JOINTS];
    let mut parent_bodies = [RigidBodyHandle::invalid(); NUM_JOINTS];
    let mut multibody = None;
    for (j, name) in model.joint_names.iter().enumerate() {
        let k =
            loaded
                .iter()
                .position(|n| n == name)
                .ok_or_else(|| TballError::UrdfUnsupported {
                    message: format!("joint {name} was dropped by the loader"),
                })?;
        let h = &joints[k];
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
    Ok(JointMap {
        multibody,
        joint_links,
        child_bodies,
        parent_bodies,
    })
}

/// Sets the multibody's joint damping and moves it to `initial_q`; returns each joint's
/// degree of freedom and its axis in the child's frame.
fn pose_arm(
    mb: &mut Multibody,
    bodies: &mut RigidBodySet,
    model: &ArmModel,
    config: &TballConfig,
    map: &JointMap,
    initial_q: &[f64; NUM_JOINTS],
) -> Result<([usize; NUM_JOINTS], [Vector; NUM_JOINTS]), TballError> {
    let mut joint_dofs = [0usize; NUM_JOINTS];
    let mut local_axes = [Vector::X; NUM_JOINTS];
    // The fixed root is a free joint until the first forward kinematics.
    mb.forward_kinematics(bodies, true);
    mb.damping_mut().fill(config.joint_damping as Real);
    let mut disp: Vec<Real> = vec![0.0; mb.ndofs()];
    for j in 0..NUM_JOINTS {
        let link = mb
            .link(map.joint_links[j])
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
    mb.forward_kinematics(bodies, false);
    mb.update_rigid_bodies(bodies, true);
    Ok((joint_dofs, local_axes))
}

/// Adds the ball (a sphere with CCD, at the tee position) and the tee post (a static
/// cylinder that collides with the ball only, its top where the ball rests).
fn add_ball_and_tee(
    bodies: &mut RigidBodySet,
    colliders: &mut ColliderSet,
    shapes: &mut Vec<ShapeInfo>,
    config: &TballConfig,
) -> (RigidBodyHandle, ColliderHandle) {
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
    let ball_collider = colliders.insert_with_parent(ball_col, ball_body, bodies);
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
    (ball_body, ball_collider)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tball::{ARM7_URDF, TballSim};

    /// The hand's smallest principal moment is a double one, which parry's eigensolver got
    /// wrong (moments about x and y swapped); rapier must now hold the URDF tensor.
    #[test]
    fn link_inertia_is_the_urdf_tensor() {
        let sim = TballSim::from_urdf_str(ARM7_URDF, TballConfig::default()).unwrap();
        let world = &sim.world;
        let hand = world
            .link_names
            .iter()
            .position(|n| n == "hand_link")
            .unwrap();
        let mp = &world.bodies[world.link_bodies[hand]]
            .mass_properties()
            .local_mprops;
        let i = mp.reconstruct_inertia_matrix();
        let diag = [i.x_axis.x, i.y_axis.y, i.z_axis.z];
        for (got, want) in diag.iter().zip([0.000516679, 0.000322924, 0.000322924]) {
            assert!((got - want).abs() < 1e-9, "{diag:?}");
        }
        assert!((mp.local_com.z + 0.045).abs() < 1e-7);
    }

    /// The settled ball stays where it is: a second of rapier moves it by less than a
    /// micrometre, so keeping it out of the physics until the bat comes near changes nothing.
    #[test]
    fn the_settled_ball_rests_on_the_tee() {
        let sim = TballSim::from_urdf_str(ARM7_URDF, TballConfig::default()).unwrap();
        let arm = &sim.world;
        let mut world = arm.template();
        arm.set_arm_collisions(&mut world, false);
        let start = world.bodies[arm.ball_body].translation();
        for _ in 0..400 {
            world.step();
        }
        let moved = (world.bodies[arm.ball_body].translation() - start).length();
        assert!(moved < 1e-6, "{moved} m");
    }
}
