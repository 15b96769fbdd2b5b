//! A recorded T-ball swing ([`motorskill_sim::tball::Recording`]) written as
//! a Foxglove 3-D scene with its joint states.

use motorskill_sim::tball::{Recording, ShapeKind};

use super::channels::{
    add_frame_transforms_channel, add_scene_update_channel, write_frame_transforms,
    write_scene_update,
};
use super::geometry::{
    Color, FrameTransform, FrameTransforms, Pose, Quaternion, Timestamp, Vector3,
};
use super::scene::{CubePrimitive, CylinderPrimitive, SceneEntity, SceneUpdate, SpherePrimitive};
use crate::log::error::LogError;
use crate::log::records::JointStateRecord;
use crate::log::writer::RunLog;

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

/// Writes the recorded swing as a Foxglove 3-D scene: one `foxglove.FrameTransforms`
/// message per frame (world → each link, world → ball), the primitives once as a
/// `foxglove.SceneUpdate` (frame-locked to their links), and the joint positions.
pub fn write_swing_scene(log: &mut RunLog, rec: &Recording) -> Result<(), LogError> {
    let tf = add_frame_transforms_channel(log, "/tf")?;
    let scene = add_scene_update_channel(log, "/scene")?;
    for (i, &t) in rec.times.iter().enumerate() {
        let ts = Timestamp::from_secs_f64(t);
        let mut transforms: Vec<FrameTransform> = rec
            .link_names
            .iter()
            .zip(&rec.link_poses[i])
            .map(|(name, p)| FrameTransform {
                timestamp: ts,
                parent_frame_id: "world".into(),
                child_frame_id: name.clone(),
                translation: vec3(p.translation),
                rotation: quat(p.rotation),
            })
            .collect();
        transforms.push(FrameTransform {
            timestamp: ts,
            parent_frame_id: "world".into(),
            child_frame_id: "ball".into(),
            translation: vec3(rec.ball[i].translation),
            rotation: quat(rec.ball[i].rotation),
        });
        write_frame_transforms(log, tf, &FrameTransforms { transforms })?;
        log.log_joint_state(&JointStateRecord {
            t,
            positions: rec.joint_positions[i].to_vec(),
        })?;
    }
    let ts = Timestamp::from_secs_f64(rec.times.first().copied().unwrap_or(0.0));
    let mut entities = Vec::new();
    // Rapier's cylinders lie along y, Foxglove's along z.
    let y_from_z =
        Quaternion::from_axis_angle(Vector3::new(1.0, 0.0, 0.0), -std::f64::consts::FRAC_PI_2);
    for (i, shape) in rec.shapes.iter().enumerate() {
        let frame = if shape.owner == "tee" {
            "world"
        } else {
            shape.owner.as_str()
        };
        let mut e = SceneEntity::new(ts, frame, format!("{}-{i}", shape.owner));
        let pose = Pose::new(
            vec3(shape.local_pose.translation),
            quat(shape.local_pose.rotation),
        );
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
    write_scene_update(
        log,
        scene,
        &SceneUpdate {
            deletions: Vec::new(),
            entities,
        },
    )?;
    Ok(())
}
