//! Tests of the Foxglove messages: official fields, schemas, JSON round
//! trips, helpers, and logging with the Foxglove schema names.

use serde_json::{Value, json};

use super::*;
use crate::LogMessage;
use crate::RunLog;

fn approx(a: f64, b: f64) -> bool {
    (a - b).abs() < 1e-12
}

#[test]
fn frame_transform_json_has_the_official_fields() {
    let tf = FrameTransform {
        timestamp: Timestamp::from_secs_f64(1.25),
        parent_frame_id: "world".into(),
        child_frame_id: "link1".into(),
        translation: Vector3::new(1.0, 2.0, 3.0),
        rotation: Quaternion::IDENTITY,
    };
    let v = serde_json::to_value(&tf).unwrap();
    assert_eq!(v["timestamp"], json!({ "sec": 1, "nsec": 250_000_000 }));
    assert_eq!(v["parent_frame_id"], "world");
    assert_eq!(v["translation"], json!({ "x": 1.0, "y": 2.0, "z": 3.0 }));
    assert_eq!(
        v["rotation"],
        json!({ "x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0 })
    );
}

/// Every property that a message serializes is declared in its schema and
/// every required schema property is present (recursively).
fn check_against_schema(value: &Value, schema: &Value, path: &str) {
    match value {
        Value::Object(map) => {
            let props = schema["properties"]
                .as_object()
                .unwrap_or_else(|| panic!("{path}: schema has no properties"));
            for (k, v) in map {
                let sub = props
                    .get(k)
                    .unwrap_or_else(|| panic!("{path}.{k} not in schema"));
                check_against_schema(v, sub, &format!("{path}.{k}"));
            }
            if let Some(req) = schema["required"].as_array() {
                for r in req {
                    let r = r.as_str().unwrap();
                    assert!(map.contains_key(r), "{path}: required {r} missing");
                }
            }
        }
        Value::Array(items) => {
            assert_eq!(schema["type"], "array", "{path}");
            for (i, item) in items.iter().enumerate() {
                check_against_schema(item, &schema["items"], &format!("{path}[{i}]"));
            }
        }
        Value::Number(_) => {
            let ok = schema["type"] == "number"
                || schema["type"] == "integer"
                || schema.get("oneOf").is_some();
            assert!(ok, "{path}: number against {schema}");
        }
        Value::String(_) => assert_eq!(schema["type"], "string", "{path}"),
        Value::Bool(_) => assert_eq!(schema["type"], "boolean", "{path}"),
        Value::Null => panic!("{path}: null"),
    }
}

fn sample_scene() -> SceneUpdate {
    let t = Timestamp::from_secs_f64(0.5);
    let mut link = SceneEntity::new(t, "link1", "link1");
    link.cylinders.push(CylinderPrimitive {
        pose: Pose::new(Vector3::new(0.0, 0.0, 0.15), Quaternion::IDENTITY),
        size: Vector3::new(0.1, 0.1, 0.3),
        bottom_scale: 1.0,
        top_scale: 1.0,
        color: Color::rgba(0.6, 0.6, 0.7, 1.0),
    });
    link.cubes.push(CubePrimitive {
        pose: Pose::IDENTITY,
        size: Vector3::new(0.05, 0.05, 0.05),
        color: Color::rgba(1.0, 0.0, 0.0, 1.0),
    });
    link.metadata.push(KeyValuePair {
        key: "joint".into(),
        value: "1".into(),
    });
    let mut ball = SceneEntity::new(Timestamp::from_secs_f64(0.25), "ball", "ball");
    ball.spheres.push(SpherePrimitive {
        pose: Pose::IDENTITY,
        size: Vector3::new(0.07, 0.07, 0.07),
        color: Color::rgba(1.0, 1.0, 1.0, 1.0),
    });
    ball.lines.push(LinePrimitive {
        line_type: LineType::Strip,
        pose: Pose::IDENTITY,
        thickness: 2.0,
        scale_invariant: true,
        points: vec![Vector3::new(0.0, 0.0, 0.0), Vector3::new(1.0, 0.0, 0.5)],
        color: Color::rgba(0.0, 0.0, 1.0, 1.0),
        colors: vec![],
        indices: vec![],
    });
    ball.arrows.push(ArrowPrimitive {
        pose: Pose::IDENTITY,
        shaft_length: 0.3,
        shaft_diameter: 0.01,
        head_length: 0.05,
        head_diameter: 0.03,
        color: Color::rgba(0.0, 1.0, 0.0, 1.0),
    });
    ball.texts.push(TextPrimitive {
        pose: Pose::IDENTITY,
        billboard: true,
        font_size: 12.0,
        scale_invariant: true,
        color: Color::rgba(0.0, 0.0, 0.0, 1.0),
        text: "4.8 m".into(),
    });
    SceneUpdate {
        deletions: vec![SceneEntityDeletion {
            timestamp: t,
            deletion_type: DeletionType::All,
            id: String::new(),
        }],
        entities: vec![link, ball],
    }
}

#[test]
fn messages_match_their_schemas() {
    let scene = serde_json::to_value(sample_scene()).unwrap();
    check_against_schema(&scene, &SceneUpdate::json_schema(), "SceneUpdate");
    assert_eq!(scene["entities"][1]["lines"][0]["type"], 0);
    assert_eq!(scene["deletions"][0]["type"], 1);
    let tfs = FrameTransforms {
        transforms: vec![FrameTransform {
            timestamp: Timestamp::default(),
            parent_frame_id: "world".into(),
            child_frame_id: "ball".into(),
            translation: Vector3::default(),
            rotation: Quaternion::default(),
        }],
    };
    let v = serde_json::to_value(&tfs).unwrap();
    check_against_schema(&v, &FrameTransforms::json_schema(), "FrameTransforms");
    assert_eq!(
        FrameTransforms::json_schema()["title"],
        "foxglove.FrameTransforms"
    );
    assert_eq!(SceneUpdate::json_schema()["title"], "foxglove.SceneUpdate");
}

#[test]
fn scene_round_trips_through_json() {
    let scene = sample_scene();
    let text = serde_json::to_string(&scene).unwrap();
    let back: SceneUpdate = serde_json::from_str(&text).unwrap();
    assert_eq!(back, scene);
}

#[test]
fn quaternion_helpers() {
    let q = Quaternion::from_axis_angle(Vector3::new(0.0, 0.0, 2.0), std::f64::consts::PI);
    assert!(approx(q.z, 1.0) && approx(q.w, 0.0));
    let half = Quaternion::from_axis_angle(Vector3::new(0.0, 0.0, 1.0), 0.5);
    let full = half * half;
    let direct = Quaternion::from_axis_angle(Vector3::new(0.0, 0.0, 1.0), 1.0);
    assert!(approx(full.z, direct.z) && approx(full.w, direct.w));
    assert_eq!(
        Quaternion::from_axis_angle(Vector3::default(), 1.0),
        Quaternion::IDENTITY
    );
}

#[test]
fn timestamps_convert() {
    assert_eq!(
        Timestamp::from_secs_f64(2.000_000_001),
        Timestamp { sec: 2, nsec: 1 }
    );
    assert_eq!(Timestamp { sec: 3, nsec: 5 }.as_nanos(), 3_000_000_005);
    assert_eq!(Timestamp::from_secs_f64(-1.0), Timestamp::default());
    assert_eq!(Timestamp::from_nanos(u64::MAX).sec, u32::MAX);
}

#[test]
fn scene_and_transforms_are_logged_with_foxglove_schemas() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("tball.mcap");
    let mut log = RunLog::create(&path, &json!({}), "v").unwrap();
    let tf = add_frame_transforms_channel(&mut log, "/tf").unwrap();
    let scene = add_scene_update_channel(&mut log, "/scene").unwrap();
    for k in 0..4 {
        let transforms = FrameTransforms {
            transforms: vec![FrameTransform {
                timestamp: Timestamp::from_secs_f64(k as f64 * 0.01),
                parent_frame_id: "world".into(),
                child_frame_id: "ball".into(),
                translation: Vector3::new(k as f64, 0.0, 0.0),
                rotation: Quaternion::IDENTITY,
            }],
        };
        write_frame_transforms(&mut log, tf, &transforms).unwrap();
    }
    write_scene_update(&mut log, scene, &sample_scene()).unwrap();
    log.finish().unwrap();

    let bytes = std::fs::read(&path).unwrap();
    let mut seen = Vec::new();
    for msg in mcap::MessageStream::new(&bytes).unwrap() {
        let msg = msg.unwrap();
        let schema = msg.channel.schema.as_ref().unwrap();
        assert_eq!(schema.encoding, "jsonschema");
        assert_eq!(msg.channel.message_encoding, "json");
        let parsed: Value = serde_json::from_slice(&schema.data).unwrap();
        assert_eq!(parsed["title"], Value::String(schema.name.clone()));
        seen.push((schema.name.clone(), msg.log_time));
    }
    assert_eq!(seen.len(), 5);
    assert_eq!(
        seen[2],
        ("foxglove.FrameTransforms".to_string(), 20_000_000)
    );
    // The scene is logged at its earliest timestamp (the ball, 0.25 s).
    assert_eq!(seen[4], ("foxglove.SceneUpdate".to_string(), 250_000_000));
}

#[test]
fn geometry_is_written_as_shortest_f32() {
    let v = Vector3::new(0.0, f64::from(1.1f32), 0.3);
    assert_eq!(
        serde_json::to_string(&v).unwrap(),
        r#"{"x":0.0,"y":1.1,"z":0.3}"#
    );
    let q = Quaternion::from_axis_angle(Vector3::new(0.0, 0.0, 1.0), 1.0);
    let text = serde_json::to_string(&q).unwrap();
    let back: Quaternion = serde_json::from_str(&text).unwrap();
    // Read back: the short decimal of the f32.
    assert_eq!(back.z, (q.z as f32).to_string().parse::<f64>().unwrap());
    assert!(text.len() < 70, "{text}");
}

#[test]
fn joint_states_match_the_official_schema() {
    let names = vec!["shoulder_yaw".to_string(), "elbow_flexion".to_string()];
    let js = JointStates::from_slices(
        Timestamp::from_secs_f64(3.25),
        &names,
        &[f64::from(0.3f32), 0.1],
        &[-1.5, 0.123_456_789_012_345],
    );
    let text = serde_json::to_string(&js).unwrap();
    assert_eq!(
        text,
        r#"{"timestamp":{"sec":3,"nsec":250000000},"joints":[{"name":"shoulder_yaw","position":0.3,"velocity":-1.5},{"name":"elbow_flexion","position":0.1,"velocity":0.123456789012345}]}"#
    );
    let v: Value = serde_json::from_str(&text).unwrap();
    check_against_schema(&v, &JointStates::json_schema(), "JointStates");
    assert_eq!(JointStates::json_schema()["title"], "foxglove.JointStates");
    assert_eq!(JointState::json_schema()["title"], "foxglove.JointState");
    let back: JointStates = serde_json::from_str(&text).unwrap();
    assert_eq!(back.joints[1].velocity, Some(0.123_456_789_012_345));
    let bare: JointState = serde_json::from_str(r#"{"name":"j"}"#).unwrap();
    assert_eq!(bare.position, None);
    assert_eq!(serde_json::to_string(&bare).unwrap(), r#"{"name":"j"}"#);
}

#[test]
fn relative_poses_compose_back_to_world_poses() {
    let parent = Pose::new(
        Vector3::new(0.1, -0.2, 1.1),
        Quaternion::from_axis_angle(Vector3::new(0.3, 1.0, -0.2), 0.7),
    );
    let child = Pose::new(
        Vector3::new(0.4, 0.5, 0.6),
        Quaternion::from_axis_angle(Vector3::new(1.0, 0.0, 0.5), -1.2),
    );
    let rel = parent.inverse() * child;
    let again = parent * rel;
    for (a, b) in [
        (again.position.x, child.position.x),
        (again.position.y, child.position.y),
        (again.position.z, child.position.z),
        (again.orientation.x, child.orientation.x),
        (again.orientation.w, child.orientation.w),
    ] {
        assert!(approx(a, b), "{a} vs {b}");
    }
    let id = parent.inverse() * parent;
    assert!(approx(id.position.x, 0.0) && approx(id.orientation.w.abs(), 1.0));
    // A rotation by π/2 about z takes x to y.
    let r = Quaternion::from_axis_angle(Vector3::new(0.0, 0.0, 1.0), std::f64::consts::FRAC_PI_2);
    let y = r.rotate(Vector3::new(1.0, 0.0, 0.0));
    assert!(approx(y.x, 0.0) && approx(y.y, 1.0) && approx(y.z, 0.0));
}

#[test]
fn joint_states_are_logged_on_their_channel() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("joints.mcap");
    let mut log = RunLog::create(&path, &json!({}), "v").unwrap();
    let ch = add_joint_states_channel(&mut log, "/joint_states").unwrap();
    let names = vec!["a".to_string()];
    let js = JointStates::from_slices(Timestamp::from_secs_f64(0.5), &names, &[1.0], &[2.0]);
    write_joint_states(&mut log, ch, &js).unwrap();
    log.attach("robots/x.urdf", "application/xml", b"<robot/>")
        .unwrap();
    log.finish().unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let msgs: Vec<_> = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .collect();
    assert_eq!(msgs.len(), 1);
    assert_eq!(msgs[0].log_time, 500_000_000);
    let schema = msgs[0].channel.schema.as_ref().unwrap();
    assert_eq!(schema.name, "foxglove.JointStates");
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    assert_eq!(summary.attachment_indexes.len(), 1);
    let a = mcap::read::attachment(&bytes, &summary.attachment_indexes[0]).unwrap();
    assert_eq!(
        (a.name.as_str(), a.media_type.as_str(), &a.data[..]),
        ("robots/x.urdf", "application/xml", &b"<robot/>"[..])
    );
}
