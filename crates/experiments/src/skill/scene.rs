//! The user's robot in the log as a Foxglove 3-D scene: the URDF, the imitated and the
//! first seed's final motion, one after the other on the log's movement clock.
//!
//! # Channels
//!
//! [`log_motions`] attaches the URDF (under its file name, `application/xml`) and writes
//!
//! * `/robot_description` (`std_msgs/msg/String`, the URDF in `data`): once, at the
//!   imitated motion's start, for Foxglove's and Lichtblick's URDF layer (its links are
//!   the frames of `/tf`);
//! * `/tf` (`foxglove.FrameTransforms`): per policy step, the URDF tree of the links the
//!   chain simulates ([`Chain::links`]): `world → <base>` (the base frame is the world
//!   frame) and, for every other link, `<URDF parent link> → <link>` with the child's pose
//!   relative to its parent (`T_parent⁻¹ · T_child`); a link whose URDF parent is not
//!   simulated hangs from `world`. With a `hit` also `world → ball`, the ball's centre of
//!   that step (it rests at its last pose after the episode's end). Every message holds
//!   the whole tree (a viewer that seeks keeps only the latest message of a topic);
//! * `/scene` (`foxglove.SceneUpdate`): at each motion's start, a deletion of every
//!   earlier entity and the motion's entity set; with a hit, at the first step at or
//!   after the contact, the same set again with the ball's flight. Every update holds
//!   the whole entity set. The entities (ids):
//!   - `tool_shape`: the task's `[robot.tool_shape]` (cylinder along its z, box or sphere),
//!     frame-locked to the tool link at its `origin`/`rpy`;
//!   - `target-<i>`: the `i`-th objective's reach or via target, a small sphere in the
//!     base frame with its tolerance as a translucent sphere (if > 0) and the objective's
//!     kind and time as text;
//!   - `tool_path`: the tool point's path over the motion, a line strip in the base
//!     frame, with a dot where the tool point was at each reach/via objective's time;
//!   - `ball`: the ball, a sphere frame-locked to `ball`; `ball_target`: where the ball
//!     should land, if the hit has a target;
//!   - `flight` (from the contact on): the ball's path from the tee through its release
//!     point, ballistic to its landing point, a line strip in the base frame, with the
//!     distance (or the miss) written at the landing point;
//!   - `label`: the motion's name and return as text above the robot.
//!
//!   Every entity carries the metadata `motion = <label>`: `imitation`, `final` or, with
//!   several seeds, `final, seed S`;
//! * `/joint_states` (`foxglove.JointStates`): per policy step the simulated positions and
//!   velocities of the controlled joints, by their URDF names;
//! * `/joint_states/desired` (`foxglove.JointStates`): the desired motion the DMPs
//!   produced (what the controller tracked), by the same names.
//!
//! The imitated motion plays from 0 s of the movement clock
//! ([`RunLog::movement_time_ns`]), the final one from 1 s after the imitated motion's
//! end.

use std::collections::BTreeMap;

use anyhow::{Context, Result};
use motorskill_log::RunLog;
use motorskill_log::foxglove::swing::{
    BALL_FRAME, DESIRED_JOINT_STATES_TOPIC, JOINT_STATES_TOPIC, SCENE_TOPIC, TF_TOPIC, WORLD_FRAME,
};
use motorskill_log::foxglove::{
    self, Color, CubePrimitive, CylinderPrimitive, DeletionType, FrameTransform, FrameTransforms,
    JointStates, KeyValuePair, LinePrimitive, LineType, Pose, Quaternion, RobotDescription,
    SceneEntity, SceneEntityDeletion, SceneUpdate, SpherePrimitive, TextPrimitive, Timestamp,
    Vector3,
};
use motorskill_sim::chain::{BallTrack, BodyFrame, Chain, HitSpec};
use motorskill_sim::skill_task::{Objective, SkillOutcome};
use nalgebra::{Isometry3, Point3, UnitQuaternion};

use super::run::Skill;
use super::task::{Geometry, ToolShape};

/// Seconds between the end of the imitated motion and the start of the final one.
const GAP_S: f64 = 1.0;
/// Diameter (m) of a target's sphere.
const TARGET_DIAMETER: f64 = 0.025;
/// Diameter (m) of the tool point's dots on its path.
const DOT_DIAMETER: f64 = 0.015;
/// Points of the ballistic part of the flight line.
const FLIGHT_POINTS: usize = 40;

fn vec3(v: &nalgebra::Vector3<f64>) -> Vector3 {
    Vector3::new(v.x, v.y, v.z)
}

fn quat(r: &UnitQuaternion<f64>) -> Quaternion {
    Quaternion {
        x: r.i,
        y: r.j,
        z: r.k,
        w: r.w,
    }
}

fn pose(p: &Isometry3<f64>) -> Pose {
    Pose::new(vec3(&p.translation.vector), quat(&p.rotation))
}

fn at(p: [f64; 3]) -> Pose {
    Pose::new(Vector3::new(p[0], p[1], p[2]), Quaternion::IDENTITY)
}

fn ball_diameter(d: f64) -> Vector3 {
    Vector3::new(d, d, d)
}

/// The transform tree of the simulated links: per link of [`Chain::links`], the index of
/// its URDF parent in that list (`None`: it hangs from `world`).
struct Tree {
    parents: Vec<Option<usize>>,
}

impl Tree {
    fn of(chain: &Chain, urdf: &str) -> Result<Tree> {
        let robot = urdf_rs::read_from_string(urdf).context("reading the URDF for the log")?;
        let parent_of: BTreeMap<&str, &str> = robot
            .joints
            .iter()
            .map(|j| (j.child.link.as_str(), j.parent.link.as_str()))
            .collect();
        let index: BTreeMap<&str, usize> = chain
            .links
            .iter()
            .enumerate()
            .map(|(i, (name, _, _))| (name.as_str(), i))
            .collect();
        let parents = chain
            .links
            .iter()
            .map(|(name, _, _)| {
                if *name == chain.base {
                    return None;
                }
                parent_of
                    .get(name.as_str())
                    .and_then(|p| index.get(p).copied())
            })
            .collect();
        Ok(Tree { parents })
    }

    /// The whole tree at one step: every link in its parent's frame, and the ball.
    fn transforms(
        &self,
        chain: &Chain,
        world_poses: &[Isometry3<f64>],
        ball: Option<[f64; 3]>,
        stamp: Timestamp,
    ) -> Vec<FrameTransform> {
        let transform = |parent: &str, child: &str, p: Pose| FrameTransform {
            timestamp: stamp,
            parent_frame_id: parent.to_string(),
            child_frame_id: child.to_string(),
            translation: p.position,
            rotation: p.orientation,
        };
        let mut out: Vec<FrameTransform> = chain
            .links
            .iter()
            .zip(&self.parents)
            .zip(world_poses)
            .map(|(((name, _, _), parent), world)| match parent {
                Some(p) => transform(
                    &chain.links[*p].0,
                    name,
                    pose(&(world_poses[*p].inverse() * world)),
                ),
                None => transform(WORLD_FRAME, name, pose(world)),
            })
            .collect();
        if let Some(b) = ball {
            out.push(transform(WORLD_FRAME, BALL_FRAME, at(b)));
        }
        out
    }
}

/// What the scene of one motion shows.
struct Motion<'a> {
    label: String,
    outcome: &'a SkillOutcome,
    /// The tool point at every policy step (base frame).
    path: Vec<nalgebra::Vector3<f64>>,
    color: Color,
}

fn metadata(label: &str) -> Vec<KeyValuePair> {
    vec![KeyValuePair {
        key: "motion".into(),
        value: label.to_string(),
    }]
}

fn text(position: Vector3, size: f64, color: Color, text: String) -> TextPrimitive {
    TextPrimitive {
        pose: Pose::new(position, Quaternion::IDENTITY),
        billboard: true,
        font_size: size,
        scale_invariant: false,
        color,
        text,
    }
}

fn line(points: Vec<Vector3>, thickness: f64, color: Color) -> LinePrimitive {
    LinePrimitive {
        line_type: LineType::Strip,
        pose: Pose::IDENTITY,
        thickness,
        scale_invariant: false,
        points,
        color,
        colors: Vec::new(),
        indices: Vec::new(),
    }
}

/// The tool shape, frame-locked to the tool link.
fn tool_entity(shape: &ToolShape, tool: &str, stamp: Timestamp) -> SceneEntity {
    let [x, y, z] = shape.origin;
    let [roll, pitch, yaw] = shape.rpy;
    let p = Pose::new(
        Vector3::new(x, y, z),
        quat(&UnitQuaternion::from_euler_angles(roll, pitch, yaw)),
    );
    let color = Color::rgba(0.6, 0.4, 0.2, 1.0);
    let mut e = SceneEntity::new(stamp, tool, "tool_shape");
    match shape.geometry {
        Geometry::Cylinder { radius, length } => e.cylinders.push(CylinderPrimitive {
            pose: p,
            size: Vector3::new(2.0 * radius, 2.0 * radius, length),
            bottom_scale: 1.0,
            top_scale: 1.0,
            color,
        }),
        Geometry::Box { size } => e.cubes.push(CubePrimitive {
            pose: p,
            size: Vector3::new(size[0], size[1], size[2]),
            color,
        }),
        Geometry::Sphere { radius } => e.spheres.push(SpherePrimitive {
            pose: p,
            size: ball_diameter(2.0 * radius),
            color,
        }),
    }
    e
}

/// The ball's path after the contact: the tee, the release point, then ballistic to the
/// landing point (base frame).
fn flight_points(track: &BallTrack, spec: &HitSpec, gravity: f64) -> Option<Vec<Vector3>> {
    let (p, v) = track.release?;
    let landing = track.landing?;
    let (p, v) = (nalgebra::Vector3::from(p), nalgebra::Vector3::from(v));
    let drop = (p.z - spec.ground_z).max(0.0);
    let time = if gravity > 0.0 {
        (v.z + (v.z * v.z + 2.0 * gravity * drop).sqrt()) / gravity
    } else {
        0.0
    };
    let mut points = vec![vec3(&spec.ball)];
    for k in 0..FLIGHT_POINTS {
        let t = time * k as f64 / FLIGHT_POINTS as f64;
        let q = p + v * t - nalgebra::Vector3::new(0.0, 0.0, 0.5 * gravity * t * t);
        points.push(vec3(&q));
    }
    points.push(Vector3::new(landing[0], landing[1], landing[2]));
    Some(points)
}

/// The flight entity of a hit motion (the flight line, the distance at the landing).
fn flight_entity(
    m: &Motion<'_>,
    spec: &HitSpec,
    gravity: f64,
    base: &str,
    stamp: Timestamp,
) -> Option<SceneEntity> {
    let track = m.outcome.ball.as_ref()?;
    let points = flight_points(track, spec, gravity)?;
    let landing = *points.last()?;
    let color = Color::rgba(1.0, 0.85, 0.2, 1.0);
    let mut e = SceneEntity::new(stamp, base, "flight");
    e.metadata = metadata(&m.label);
    e.lines.push(line(points, 0.01, color));
    e.spheres.push(SpherePrimitive {
        pose: Pose::new(landing, Quaternion::IDENTITY),
        size: Vector3::new(0.05, 0.05, 0.005),
        color,
    });
    let what = match track.miss {
        Some(miss) => format!("{}: {:.2} m, miss {miss:.2} m", m.label, track.distance),
        None => format!("{}: {:.2} m", m.label, track.distance),
    };
    let above = Vector3::new(landing.x, landing.y, landing.z + 0.15);
    e.texts.push(text(above, 0.06, color, what));
    Some(e)
}

/// The whole entity set of motion `m` at `stamp` (with the flight if `flight`).
fn entities(skill: &Skill, m: &Motion<'_>, stamp: Timestamp, flight: bool) -> Vec<SceneEntity> {
    let chain = skill.task.sim().chain();
    let base = chain.base.as_str();
    let dt = skill.task.sim().config().policy_dt;
    let mut out = Vec::new();
    if let Some(shape) = &skill.file.robot.tool_shape {
        out.push(tool_entity(shape, &chain.tool, stamp));
    }
    let mut path = SceneEntity::new(stamp, base, "tool_path");
    path.lines
        .push(line(m.path.iter().map(vec3).collect(), 0.005, m.color));
    let last = m.path.len().saturating_sub(1);
    for (i, o) in skill.task.objectives().iter().enumerate() {
        match o {
            Objective::Reach {
                target,
                step,
                tolerance,
                ..
            }
            | Objective::Via {
                target,
                step,
                tolerance,
                ..
            } => {
                let color = if matches!(o, Objective::Reach { .. }) {
                    Color::rgba(0.2, 0.85, 0.3, 1.0)
                } else {
                    Color::rgba(0.2, 0.75, 0.95, 1.0)
                };
                let centre = Pose::new(vec3(target), Quaternion::IDENTITY);
                let mut e = SceneEntity::new(stamp, base, format!("target-{i}"));
                e.spheres.push(SpherePrimitive {
                    pose: centre,
                    size: ball_diameter(TARGET_DIAMETER),
                    color,
                });
                if *tolerance > 0.0 {
                    e.spheres.push(SpherePrimitive {
                        pose: centre,
                        size: ball_diameter(2.0 * tolerance),
                        color: Color::rgba(color.r, color.g, color.b, 0.25),
                    });
                }
                let above = Vector3::new(target.x, target.y, target.z + 0.06);
                e.texts.push(text(
                    above,
                    0.04,
                    color,
                    format!("{} at {:.2} s", o.kind(), *step as f64 * dt),
                ));
                out.push(e);
                if let Some(p) = m.path.get((*step).min(last)) {
                    path.spheres.push(SpherePrimitive {
                        pose: Pose::new(vec3(p), Quaternion::IDENTITY),
                        size: ball_diameter(DOT_DIAMETER),
                        color: m.color,
                    });
                }
            }
            Objective::Hit { spec, .. } => {
                let mut e = SceneEntity::new(stamp, BALL_FRAME, "ball");
                e.spheres.push(SpherePrimitive {
                    pose: Pose::IDENTITY,
                    size: ball_diameter(2.0 * spec.radius),
                    color: Color::rgba(0.95, 0.95, 0.9, 1.0),
                });
                out.push(e);
                if let Some(t) = &spec.target {
                    let mut e = SceneEntity::new(stamp, base, "ball_target");
                    e.spheres.push(SpherePrimitive {
                        pose: Pose::new(vec3(t), Quaternion::IDENTITY),
                        size: Vector3::new(0.1, 0.1, 0.005),
                        color: Color::rgba(0.9, 0.2, 0.2, 0.8),
                    });
                    out.push(e);
                }
                if flight {
                    let gravity = skill.task.sim().config().gravity;
                    out.extend(flight_entity(m, spec, gravity, base, stamp));
                }
            }
            _ => {}
        }
    }
    out.push(path);
    let top = m.path.iter().map(|p| p.z).fold(0.5_f64, f64::max) + 0.3;
    let mut label = SceneEntity::new(stamp, base, "label");
    label.texts.push(text(
        Vector3::new(0.0, 0.0, top),
        0.08,
        Color::rgba(1.0, 1.0, 1.0, 1.0),
        format!("{}: return {:.4}", m.label, m.outcome.ret),
    ));
    out.push(label);
    for e in &mut out {
        e.metadata = metadata(&m.label);
    }
    out
}

/// The ball's centre at every policy step: as simulated until its release (the track
/// holds it at the release point from then on, as the task flies it analytically), then
/// on its ballistic flight ([`flight_points`]'s), at the landing point once it landed.
fn ball_positions(track: &BallTrack, spec: &HitSpec, gravity: f64, dt: f64) -> Vec<[f64; 3]> {
    let mut out = track.positions.clone();
    let (Some((p, v)), Some(landing)) = (track.release, track.landing) else {
        return out;
    };
    // The first step recorded after the release holds exactly the release point.
    let Some(k0) = out.iter().position(|x| *x == p) else {
        return out;
    };
    let (p, v) = (nalgebra::Vector3::from(p), nalgebra::Vector3::from(v));
    for (j, x) in out.iter_mut().enumerate().skip(k0 + 1) {
        let t = (j - k0) as f64 * dt;
        let q = p + v * t - nalgebra::Vector3::new(0.0, 0.0, 0.5 * gravity * t * t);
        *x = if gravity <= 0.0 || q.z <= spec.ground_z {
            landing
        } else {
            q.into()
        };
    }
    out
}

/// The first policy step at or after the ball's first touch, if it was touched.
fn contact_step(o: &SkillOutcome, dt: f64) -> Option<usize> {
    let track = o.ball.as_ref().filter(|b| b.hit)?;
    let t = track.contact_time?;
    Some(((t / dt) - 1e-9).ceil().max(0.0) as usize)
}

/// Writes the user's robot into the log (see the module doc): the URDF (attached and on
/// `/robot_description`), then the imitated motion and the first seed's final motion
/// (`last`, of seed `seed`) one after the other on `/tf`, `/scene`, `/joint_states` and
/// `/joint_states/desired`.
pub fn log_motions(
    log: &mut RunLog,
    skill: &Skill,
    imitation: &SkillOutcome,
    last: &SkillOutcome,
    seed: u64,
) -> Result<()> {
    let name = skill
        .file
        .robot
        .urdf
        .file_name()
        .map_or("robot.urdf".into(), |n| n.to_string_lossy().into_owned());
    log.attach(&name, "application/xml", skill.urdf.as_bytes())?;
    let rd = foxglove::add_robot_description_channel(log)?;
    let tf = foxglove::add_frame_transforms_channel(log, TF_TOPIC)?;
    let scene = foxglove::add_scene_update_channel(log, SCENE_TOPIC)?;
    let js = foxglove::add_joint_states_channel(log, JOINT_STATES_TOPIC)?;
    let desired = foxglove::add_joint_states_channel(log, DESIRED_JOINT_STATES_TOPIC)?;
    let chain = skill.task.sim().chain();
    let tree = Tree::of(chain, &skill.urdf)?;
    let names = chain.joint_names();
    let dt = skill.task.sim().config().policy_dt;
    let point = skill.task.tool_point();
    let gravity = skill.task.sim().config().gravity;
    let hit = skill.task.objectives().iter().find_map(|o| match o {
        Objective::Hit { spec, .. } => Some(spec),
        _ => None,
    });
    let start = log.movement_start_ns();
    log.write(
        rd,
        start,
        &RobotDescription {
            data: skill.urdf.clone(),
        },
    )?;
    let final_label = if skill.seeds.len() > 1 {
        format!("final, seed {seed}")
    } else {
        "final".to_string()
    };
    let motions = [
        (
            "imitation".to_string(),
            imitation,
            Color::rgba(0.5, 0.7, 1.0, 1.0),
        ),
        (final_label, last, Color::rgba(1.0, 0.5, 0.2, 1.0)),
    ];
    let mut frames: Vec<BodyFrame> = Vec::new();
    let mut t0 = 0.0;
    for (label, o, color) in motions {
        let path = o
            .episode
            .q
            .iter()
            .map(|q| (chain.tool_pose(q) * Point3::from(point)).coords)
            .collect();
        let m = Motion {
            label,
            outcome: o,
            path,
            color,
        };
        let stamp_at = |log: &mut RunLog, k: usize| {
            Timestamp::from_nanos(log.movement_time_ns(t0 + k as f64 * dt))
        };
        let first = stamp_at(log, 0);
        let update = SceneUpdate {
            deletions: vec![SceneEntityDeletion {
                timestamp: first,
                deletion_type: DeletionType::All,
                id: String::new(),
            }],
            entities: entities(skill, &m, first, false),
        };
        foxglove::write_scene_update(log, scene, &update)?;
        let steps = o.episode.q.len();
        let contact = contact_step(o, dt).map(|c| c.min(steps.saturating_sub(1)));
        let balls = o
            .ball
            .as_ref()
            .zip(hit)
            .map(|(b, spec)| ball_positions(b, spec, gravity, dt));
        let desired_states = o.desired.q.iter().zip(&o.desired.qd);
        let mut desired_states = desired_states.fuse();
        for (k, (q, qd)) in o.episode.q.iter().zip(&o.episode.qd).enumerate() {
            let stamp = stamp_at(log, k);
            if contact == Some(k) {
                let update = SceneUpdate {
                    deletions: Vec::new(),
                    entities: entities(skill, &m, stamp, true),
                };
                foxglove::write_scene_update(log, scene, &update)?;
            }
            chain.frames(q, &mut frames);
            let poses = chain.link_poses(&frames);
            let ball = balls.as_ref().and_then(|b| b.get(k).or(b.last()).copied());
            let transforms = tree.transforms(chain, &poses, ball, stamp);
            foxglove::write_frame_transforms(log, tf, &FrameTransforms { transforms })?;
            foxglove::write_joint_states(log, js, &JointStates::from_slices(stamp, &names, q, qd))?;
            if let Some((dq, dqd)) = desired_states.next() {
                let states = JointStates::from_slices(stamp, &names, dq, dqd);
                foxglove::write_joint_states(log, desired, &states)?;
            }
        }
        t0 += steps as f64 * dt + GAP_S;
    }
    Ok(())
}
