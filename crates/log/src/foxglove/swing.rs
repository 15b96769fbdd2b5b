//! A recorded T-ball swing ([`motorskill_sim::tball::Recording`]) written as
//! a Foxglove 3-D scene with its joint states.
//!
//! # Channels
//!
//! [`write_swing_scene`] writes one swing on the plain topics
//!
//! * `/tf` (`foxglove.FrameTransforms`): per recorded frame (every policy step
//!   of the whole episode: wind-up, hit, follow-through), the URDF tree:
//!   `world → <root link>` and, for every other link,
//!   `<parent link> → <link>` with the parent and child of the URDF joint, the transform of
//!   the child relative to its parent (`T_parent⁻¹ · T_child` of the recorded
//!   world poses); and `world → ball`. After the release the ball follows
//!   the ballistic flight from which the task computes the distance p_x
//!   ([`Recording::flight`]), at the same rate, until it lands
//!   (`z = ground_z`). Every message carries the whole tree (the links at
//!   their last recorded pose while the ball flies on, the ball at its last
//!   pose after it landed), so a viewer that seeks (and keeps only the
//!   latest message of a topic) still draws the arm, the bat and the ball;
//! * `/scene` (`foxglove.SceneUpdate`): at the swing's start, a deletion of
//!   all earlier entities, the collision shapes as entities frame-locked to
//!   their links (the ball to `ball`, the tee to `world`) and a text label;
//!   at the release, the same entities again with the flight path as a
//!   `foxglove.LinePrimitive` line strip in `world` and the distance written
//!   at the landing point (every update holds the whole entity set);
//! * `/robot_description` (`std_msgs/msg/String`, JSON `{"data": URDF}`):
//!   the URDF at the swing's start, the topic and schema that Foxglove's and
//!   Lichtblick's 3-D panel reads for its URDF layer (`Urdfs.ts`: topic
//!   `/robot_description`, schemas `std_msgs/String` or
//!   `std_msgs/msg/String`, the text in the field `data`); its links are
//!   the frames of `/tf`, so the user's URDF renders from the log alone;
//! * `/joint_states` (`foxglove.JointStates`): per frame, the measured
//!   positions and velocities of the URDF's actuated joints (by their URDF
//!   names);
//! * `/joint_states/desired` (`foxglove.JointStates`): the desired positions
//!   and velocities the controller tracked.
//!
//! Every entity carries the metadata `swing = <label>`.
//!
//! # Several swings: time ranges
//!
//! Several swings go on the same topics, one after the other in time: a swing
//! is logged at `start + t` on the log's movement clock
//! ([`SwingScene::start`], [`RunLog::movement_time_ns`]; the movement clock
//! starts after the learning records) and [`write_swing_scene`] returns the
//! movement-clock time of its last message, so the next swing can start
//! after it. `motorskill tball` logs the imitated swing
//! from 0 s and the learned (best) swing from the next whole second at least
//! 1 s after the imitated ball has landed (see
//! the `tball` experiment). One set of frame names and topics keeps
//! Foxglove's 3D panel (and a URDF layer fed from `/joint_states`) working
//! for both swings; each swing's scene update deletes the previous one's
//! entities.

use std::collections::BTreeMap;

use motorskill_sim::tball::{Recording, ShapeKind};

use super::channels::{
    RobotDescription, add_frame_transforms_channel, add_joint_states_channel,
    add_robot_description_channel, add_scene_update_channel, write_frame_transforms,
    write_joint_states, write_scene_update,
};
use super::geometry::{
    Color, FrameTransform, FrameTransforms, Pose, Quaternion, Timestamp, Vector3,
};
use super::joints::JointStates;
use super::scene::{
    CubePrimitive, CylinderPrimitive, DeletionType, KeyValuePair, LinePrimitive, LineType,
    SceneEntity, SceneEntityDeletion, SceneUpdate, SpherePrimitive, TextPrimitive,
};
use crate::channels::{ChannelId, seconds_to_ns};
use crate::error::LogError;
use crate::writer::RunLog;

/// Topic of the transforms.
pub const TF_TOPIC: &str = "/tf";
/// Topic of the scene updates.
pub const SCENE_TOPIC: &str = "/scene";
/// Topic of the measured joint states.
pub const JOINT_STATES_TOPIC: &str = "/joint_states";
/// Topic of the desired joint states.
pub const DESIRED_JOINT_STATES_TOPIC: &str = "/joint_states/desired";
/// Frame of the world (the fixed frame).
pub const WORLD_FRAME: &str = "world";
/// Frame of the ball.
pub const BALL_FRAME: &str = "ball";

/// How [`write_swing_scene`] writes one swing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwingScene<'a> {
    /// Name of the swing (e.g. `"imitated"`, `"final"`): the `swing`
    /// metadata of its entities and its label.
    pub label: &'a str,
    /// Time (s) of the swing's `t = 0` on the log's movement clock
    /// ([`RunLog::movement_time_ns`]).
    pub start: f64,
    /// The robot's URDF, written on `/robot_description` at the swing's
    /// start (see the module docs), if given.
    pub urdf: Option<&'a str>,
}

fn vec3(v: [f64; 3]) -> Vector3 {
    Vector3::new(v[0], v[1], v[2])
}

fn quat(q: [f64; 4]) -> Quaternion {
    Quaternion {
        x: q[0],
        y: q[1],
        z: q[2],
        w: q[3],
    }
}

fn pose(p: &motorskill_sim::tball::Pose) -> Pose {
    Pose::new(vec3(p.translation), quat(p.rotation))
}

fn transform(ts: Timestamp, parent: &str, child: &str, p: Pose) -> FrameTransform {
    FrameTransform {
        timestamp: ts,
        parent_frame_id: parent.to_string(),
        child_frame_id: child.to_string(),
        translation: p.position,
        rotation: p.orientation,
    }
}

/// The link transforms of frame `i`: `world → root`, `parent → link`.
fn link_transforms(rec: &Recording, i: usize, ts: Timestamp) -> Vec<FrameTransform> {
    let poses = &rec.link_poses[i];
    let world_pose = |name: &str| {
        rec.link_names
            .iter()
            .position(|n| n == name)
            .map(|k| pose(&poses[k]))
    };
    rec.link_names
        .iter()
        .zip(poses)
        .enumerate()
        .map(|(k, (name, p))| {
            let child = pose(p);
            let parent = rec.link_parents.get(k).and_then(|p| p.as_deref());
            match parent.and_then(|p| world_pose(p).map(|w| (p, w))) {
                Some((parent, parent_pose)) => {
                    transform(ts, parent, name, parent_pose.inverse() * child)
                }
                None => transform(ts, WORLD_FRAME, name, child),
            }
        })
        .collect()
}

fn metadata(label: &str) -> Vec<KeyValuePair> {
    vec![KeyValuePair {
        key: "swing".into(),
        value: label.to_string(),
    }]
}

/// The shapes as entities, frame-locked to their owners, and the label.
fn shape_entities(rec: &Recording, ts: Timestamp, label: &str) -> Vec<SceneEntity> {
    let mut entities = Vec::new();
    // Rapier's cylinders lie along y, Foxglove's along z.
    let y_from_z =
        Quaternion::from_axis_angle(Vector3::new(1.0, 0.0, 0.0), -std::f64::consts::FRAC_PI_2);
    let mut label_at = Vector3::new(0.0, 0.0, 1.6);
    for (i, shape) in rec.shapes.iter().enumerate() {
        let frame = if shape.owner == "tee" {
            WORLD_FRAME
        } else {
            shape.owner.as_str()
        };
        let mut e = SceneEntity::new(ts, frame, format!("{}-{i}", shape.owner));
        e.metadata = metadata(label);
        let pose = pose(&shape.local_pose);
        if shape.owner == "tee" {
            label_at = Vector3::new(pose.position.x, pose.position.y, 1.4);
        }
        let color = match shape.owner.as_str() {
            "ball" => Color::rgba(0.95, 0.95, 0.9, 1.0),
            "tee" => Color::rgba(0.9, 0.5, 0.1, 1.0),
            o if o.contains("bat") => Color::rgba(0.6, 0.4, 0.2, 1.0),
            _ => Color::rgba(0.3, 0.5, 0.8, 1.0),
        };
        match shape.kind {
            ShapeKind::Box { half_extents: h } => e.cubes.push(CubePrimitive {
                pose,
                size: Vector3::new(2.0 * h[0], 2.0 * h[1], 2.0 * h[2]),
                color,
            }),
            ShapeKind::Sphere { radius } => e.spheres.push(SpherePrimitive {
                pose,
                size: Vector3::new(2.0 * radius, 2.0 * radius, 2.0 * radius),
                color,
            }),
            ShapeKind::Cylinder {
                radius,
                half_height,
            } => e.cylinders.push(CylinderPrimitive {
                pose: Pose::new(pose.position, pose.orientation * y_from_z),
                size: Vector3::new(2.0 * radius, 2.0 * radius, 2.0 * half_height),
                bottom_scale: 1.0,
                top_scale: 1.0,
                color,
            }),
            _ => continue,
        }
        entities.push(e);
    }
    let mut e = SceneEntity::new(ts, WORLD_FRAME, "label");
    e.metadata = metadata(label);
    e.frame_locked = false;
    e.texts.push(TextPrimitive {
        pose: Pose::new(label_at, Quaternion::IDENTITY),
        billboard: true,
        font_size: 0.08,
        scale_invariant: false,
        color: Color::rgba(1.0, 1.0, 1.0, 1.0),
        text: format!("{label} swing"),
    });
    entities.push(e);
    entities
}

/// The flight path (a line strip in `world`) with the distance at its end.
fn flight_entity(rec: &Recording, ts: Timestamp, label: &str) -> Option<SceneEntity> {
    let last = rec.flight.last()?;
    let tee_x = rec.ball.first().map(|b| b.translation[0]).unwrap_or(0.0);
    let mut e = SceneEntity::new(ts, WORLD_FRAME, "flight");
    e.metadata = metadata(label);
    e.frame_locked = false;
    e.lines.push(LinePrimitive {
        line_type: LineType::Strip,
        pose: Pose::IDENTITY,
        thickness: 0.01,
        scale_invariant: false,
        points: rec.flight.iter().map(|f| vec3(f.position)).collect(),
        color: Color::rgba(1.0, 0.85, 0.2, 1.0),
        colors: Vec::new(),
        indices: Vec::new(),
    });
    let [x, y, z] = last.position;
    e.texts.push(TextPrimitive {
        pose: Pose::new(Vector3::new(x, y, z + 0.15), Quaternion::IDENTITY),
        billboard: true,
        font_size: 0.08,
        scale_invariant: false,
        color: Color::rgba(1.0, 0.85, 0.2, 1.0),
        text: format!("{label}: {:.2} m", x - tee_x),
    });
    Some(e)
}

/// The transforms to write, keyed by log time (ns): the recorded frames
/// (their index and the links' transforms, with the ball's until its
/// release), then the ball's flight after the release, each at `at(t)`.
fn frames_by_time(
    rec: &Recording,
    at: impl Fn(f64) -> u64,
    release: Option<u64>,
) -> BTreeMap<u64, (Option<usize>, Vec<FrameTransform>)> {
    let mut frames: BTreeMap<u64, (Option<usize>, Vec<FrameTransform>)> = BTreeMap::new();
    let mut ball_rotation = Quaternion::IDENTITY;
    for (i, &t) in rec.times.iter().enumerate() {
        let ns = at(t);
        let ts = Timestamp::from_nanos(ns);
        let mut transforms = link_transforms(rec, i, ts);
        if release.is_none_or(|r| ns < r) {
            let ball = pose(&rec.ball[i]);
            ball_rotation = ball.orientation;
            transforms.push(transform(ts, WORLD_FRAME, BALL_FRAME, ball));
        }
        frames.insert(ns, (Some(i), transforms));
    }
    for f in &rec.flight {
        let ns = at(f.t);
        let ts = Timestamp::from_nanos(ns);
        let ball = Pose::new(vec3(f.position), ball_rotation);
        frames
            .entry(ns)
            .or_default()
            .1
            .push(transform(ts, WORLD_FRAME, BALL_FRAME, ball));
    }
    frames
}

/// Frame `i`'s measured and desired joint states, on `channels`
/// (measured, desired).
fn write_joint_frame(
    log: &mut RunLog,
    channels: [ChannelId; 2],
    rec: &Recording,
    i: usize,
    ts: Timestamp,
) -> Result<(), LogError> {
    let measured = JointStates::from_slices(
        ts,
        &rec.joint_names,
        &rec.joint_positions[i],
        &rec.joint_velocities[i],
    );
    write_joint_states(log, channels[0], &measured)?;
    let wanted = JointStates::from_slices(
        ts,
        &rec.joint_names,
        &rec.desired_positions[i],
        &rec.desired_velocities[i],
    );
    write_joint_states(log, channels[1], &wanted)
}

/// Writes the recorded swing as a Foxglove 3-D scene with its joint states,
/// logged at `how.start + t` on the log's movement clock (see the module doc
/// for the channels). Returns the movement-clock time (s) of its last
/// message: the landing of the ball, or the last frame if that is later.
pub fn write_swing_scene(
    log: &mut RunLog,
    rec: &Recording,
    how: &SwingScene<'_>,
) -> Result<f64, LogError> {
    let tf = add_frame_transforms_channel(log, TF_TOPIC)?;
    let scene = add_scene_update_channel(log, SCENE_TOPIC)?;
    let joints = add_joint_states_channel(log, JOINT_STATES_TOPIC)?;
    let desired = add_joint_states_channel(log, DESIRED_JOINT_STATES_TOPIC)?;
    let base = log.movement_start_ns();
    let at = |t: f64| base.saturating_add(seconds_to_ns(how.start + t));
    let stamp = |t: f64| Timestamp::from_nanos(at(t));
    let start = stamp(rec.times.first().copied().unwrap_or(0.0));
    let release = rec.flight.first().map(|f| at(f.t));

    // The robot's model for Foxglove's URDF layer, before its frames.
    if let Some(urdf) = how.urdf {
        let description = add_robot_description_channel(log)?;
        let message = RobotDescription {
            data: urdf.to_string(),
        };
        log.write(description, start.as_nanos(), &message)?;
    }

    // The scene first, so the entities exist when the frames play.
    let mut entities = shape_entities(rec, start, how.label);
    let flight = rec
        .flight
        .first()
        .and_then(|f| flight_entity(rec, stamp(f.t), how.label));
    if let Some(f) = flight.as_ref().filter(|f| f.timestamp == start) {
        entities.push(f.clone());
    }
    // Every update carries the whole entity set (a viewer that seeks shows
    // the latest update only): the one at the release repeats the shapes.
    let shapes_at_release = flight
        .as_ref()
        .map(|f| shape_entities(rec, f.timestamp, how.label));
    let update = SceneUpdate {
        deletions: vec![SceneEntityDeletion {
            timestamp: start,
            deletion_type: DeletionType::All,
            id: String::new(),
        }],
        entities,
    };
    write_scene_update(log, scene, &update)?;

    let frames = frames_by_time(rec, at, release);
    let mut flight = flight.filter(|f| f.timestamp != start);
    let mut shapes_at_release = shapes_at_release;
    let mut last = 0;
    // Every transforms message carries the whole tree (the latest one is all
    // a viewer keeps after a seek): the links at their last recorded pose
    // during the flight, the ball at its last pose after the landing.
    let mut last_frame: Option<usize> = None;
    let mut last_ball: Option<Pose> = None;
    for (ns, (frame, mut transforms)) in frames {
        if let Some(f) = flight.take_if(|f| f.timestamp.as_nanos() <= ns) {
            let mut entities = shapes_at_release.take().unwrap_or_default();
            entities.push(f);
            let update = SceneUpdate {
                deletions: Vec::new(),
                entities,
            };
            write_scene_update(log, scene, &update)?;
        }
        let ts = Timestamp::from_nanos(ns);
        if frame.is_some() {
            last_frame = frame;
        } else if let Some(i) = last_frame {
            let mut links = link_transforms(rec, i, ts);
            links.append(&mut transforms);
            transforms = links;
        }
        match transforms.iter().find(|t| t.child_frame_id == BALL_FRAME) {
            Some(b) => last_ball = Some(Pose::new(b.translation, b.rotation)),
            None => {
                if let Some(b) = last_ball {
                    transforms.push(transform(ts, WORLD_FRAME, BALL_FRAME, b));
                }
            }
        }
        write_frame_transforms(log, tf, &FrameTransforms { transforms })?;
        if let Some(i) = frame {
            write_joint_frame(log, [joints, desired], rec, i, ts)?;
        }
        last = ns;
    }
    Ok(last.saturating_sub(base) as f64 / 1e9)
}
