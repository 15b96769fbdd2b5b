//! The Foxglove scene of `motorskill tball --log`, replayed from the MCAP file:
//! the URDF attached, `/tf` following the URDF tree, `/joint_states` with the
//! URDF joints, and the ball flying until it lands where the summary says.

use std::collections::BTreeMap;

use serde_json::Value;

mod common;

use common::json_out;

const URDF: &str = include_str!("../../../robots/arm7.urdf");

/// One URDF joint: name, type, parent link, child link, origin xyz.
struct UrdfJoint {
    name: String,
    kind: String,
    parent: String,
    child: String,
    xyz: [f64; 3],
}

/// The value of `attr="…"` in `tag` (the first occurrence).
fn attr<'a>(tag: &'a str, attr: &str) -> Option<&'a str> {
    let key = format!("{attr}=\"");
    let start = tag.find(&key)? + key.len();
    let len = tag[start..].find('"')?;
    Some(&tag[start..start + len])
}

/// The joints of the URDF, in file order (a small text scan: the file is ours).
fn urdf_joints() -> Vec<UrdfJoint> {
    URDF.split("<joint ")
        .skip(1)
        .map(|block| {
            let block = &block[..block.find("</joint>").expect("closed joint")];
            let sub = |tag: &str| {
                let at = block.find(&format!("<{tag} ")).expect(tag);
                &block[at..]
            };
            let xyz: Vec<f64> = attr(sub("origin"), "xyz")
                .expect("origin xyz")
                .split_whitespace()
                .map(|v| v.parse().unwrap())
                .collect();
            UrdfJoint {
                name: attr(block, "name").unwrap().to_string(),
                kind: attr(block, "type").unwrap().to_string(),
                parent: attr(sub("parent"), "link").unwrap().to_string(),
                child: attr(sub("child"), "link").unwrap().to_string(),
                xyz: [xyz[0], xyz[1], xyz[2]],
            }
        })
        .collect()
}

/// A message of the log.
struct Msg {
    topic: String,
    schema: String,
    log_time: u64,
    json: Value,
}

/// `value` is valid under the JSON schema `schema` for what the official
/// Foxglove schemas use: types, properties, required, items, oneOf consts.
fn validate(value: &Value, schema: &Value, path: &str) {
    if let Some(options) = schema.get("oneOf").and_then(Value::as_array) {
        assert!(
            options.iter().any(|o| o.get("const") == Some(value)),
            "{path}: {value} is none of {options:?}"
        );
        return;
    }
    let ty = schema["type"]
        .as_str()
        .unwrap_or_else(|| panic!("{path}: no type"));
    match value {
        Value::Object(map) => {
            assert_eq!(ty, "object", "{path}");
            let props = schema["properties"].as_object().expect("properties");
            for (k, v) in map {
                let sub = props
                    .get(k)
                    .unwrap_or_else(|| panic!("{path}.{k} is not in the schema"));
                validate(v, sub, &format!("{path}.{k}"));
            }
            for r in schema["required"].as_array().into_iter().flatten() {
                let r = r.as_str().unwrap();
                assert!(map.contains_key(r), "{path}: required {r} missing");
            }
        }
        Value::Array(items) => {
            assert_eq!(ty, "array", "{path}");
            for (i, item) in items.iter().enumerate() {
                validate(item, &schema["items"], &format!("{path}[{i}]"));
            }
        }
        Value::Number(n) => {
            if ty == "integer" {
                let v = n
                    .as_i64()
                    .unwrap_or_else(|| panic!("{path}: {n} not an integer"));
                if let Some(min) = schema["minimum"].as_i64() {
                    assert!(v >= min, "{path}: {v} < {min}");
                }
                if let Some(max) = schema["maximum"].as_i64() {
                    assert!(v <= max, "{path}: {v} > {max}");
                }
            } else {
                assert_eq!(ty, "number", "{path}");
            }
        }
        Value::String(_) => assert_eq!(ty, "string", "{path}"),
        Value::Bool(_) => assert_eq!(ty, "boolean", "{path}"),
        Value::Null => panic!("{path}: null"),
    }
}

/// Every non-integer number in `value` is written in the shortest form of
/// an `f32`.
fn all_f32_shortest(value: &Value, path: &str) {
    match value {
        Value::Object(map) => map
            .iter()
            .for_each(|(k, v)| all_f32_shortest(v, &format!("{path}.{k}"))),
        Value::Array(items) => items
            .iter()
            .enumerate()
            .for_each(|(i, v)| all_f32_shortest(v, &format!("{path}[{i}]"))),
        Value::Number(n) if n.is_f64() => {
            let x = n.as_f64().unwrap();
            let short: f64 = (x as f32).to_string().parse().unwrap();
            assert_eq!(short, x, "{path}: {n} is not a shortest f32");
        }
        _ => {}
    }
}

/// The messages on `topic`.
fn on<'a>(msgs: &'a [Msg], topic: &'a str) -> impl Iterator<Item = &'a Msg> {
    msgs.iter().filter(move |m| m.topic == topic)
}

fn xyz(v: &Value) -> [f64; 3] {
    [
        v["x"].as_f64().unwrap(),
        v["y"].as_f64().unwrap(),
        v["z"].as_f64().unwrap(),
    ]
}

fn stamp_ns(v: &Value) -> u64 {
    v["sec"].as_u64().unwrap() * 1_000_000_000 + v["nsec"].as_u64().unwrap()
}

#[test]
fn tball_log_replays_the_urdf_tree_the_joints_and_the_flight() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("tball.mcap");
    let summary = json_out(&[
        "tball",
        "--rollouts",
        "15",
        "--batch",
        "15",
        "--seed",
        "0",
        "--json",
        "--log",
        path.to_str().unwrap(),
    ]);
    let bytes = std::fs::read(&path).unwrap();

    // The URDF is attached.
    let index = mcap::Summary::read(&bytes)
        .unwrap()
        .expect("summary section");
    let attachments: Vec<_> = index
        .attachment_indexes
        .iter()
        .map(|i| mcap::read::attachment(&bytes, i).unwrap())
        .collect();
    assert_eq!(attachments.len(), 1);
    assert_eq!(attachments[0].name, "robots/arm7.urdf");
    assert_eq!(attachments[0].media_type, "application/xml");
    assert_eq!(&attachments[0].data[..], URDF.as_bytes());

    // Every message, checked against the schema it was logged with.
    let mut msgs = Vec::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let schema = m.channel.schema.as_ref().expect("schema");
        let json: Value = serde_json::from_slice(&m.data).unwrap();
        if schema.name.starts_with("foxglove.") {
            let s: Value = serde_json::from_slice(&schema.data).unwrap();
            validate(&json, &s, &m.channel.topic);
        }
        msgs.push(Msg {
            topic: m.channel.topic.clone(),
            schema: schema.name.clone(),
            log_time: m.log_time,
            json,
        });
    }

    // The two swings are two time ranges, told apart by the `swing`
    // metadata of the scene's entities.
    let mut swing_start: BTreeMap<String, u64> = BTreeMap::new();
    for m in on(&msgs, "/scene") {
        assert_eq!(m.schema, "foxglove.SceneUpdate");
        all_f32_shortest(&m.json, "/scene");
        for e in m.json["entities"].as_array().unwrap() {
            for kv in e["metadata"].as_array().unwrap() {
                if kv["key"] == "swing" {
                    let label = kv["value"].as_str().unwrap().to_string();
                    let t = swing_start.entry(label).or_insert(m.log_time);
                    *t = (*t).min(m.log_time);
                }
            }
        }
    }
    let imitated_start = swing_start["imitated"];
    let learned_start = swing_start["final"];
    assert!(learned_start > imitated_start, "{swing_start:?}");
    let swing_of = |t: u64| {
        if t >= learned_start {
            "final"
        } else {
            "imitated"
        }
    };

    // /tf follows the URDF tree: world → root, parent → child of every
    // joint, world → ball; each link's transform relative to its parent
    // link puts the child at the joint's origin.
    let joints = urdf_joints();
    let mut parent_of: BTreeMap<&str, &str> = joints
        .iter()
        .map(|j| (j.child.as_str(), j.parent.as_str()))
        .collect();
    let root = joints
        .iter()
        .map(|j| j.parent.as_str())
        .find(|p| !parent_of.contains_key(p))
        .unwrap();
    assert_eq!(root, "base_link");
    parent_of.insert(root, "world");
    parent_of.insert("ball", "world");
    let origin_of: BTreeMap<&str, [f64; 3]> =
        joints.iter().map(|j| (j.child.as_str(), j.xyz)).collect();
    let mut children_seen = BTreeMap::new();
    // Per swing: (log time, ball position), and the last link frame time.
    let mut ball: BTreeMap<&str, Vec<(u64, [f64; 3])>> = BTreeMap::new();
    let mut last_link_frame: BTreeMap<&str, u64> = BTreeMap::new();
    let mut tf_count = 0;
    for m in on(&msgs, "/tf") {
        assert_eq!(m.schema, "foxglove.FrameTransforms");
        all_f32_shortest(&m.json, "/tf");
        tf_count += 1;
        for t in m.json["transforms"].as_array().unwrap() {
            assert_eq!(stamp_ns(&t["timestamp"]), m.log_time);
            let child = t["child_frame_id"].as_str().unwrap();
            let parent = t["parent_frame_id"].as_str().unwrap();
            assert_eq!(
                Some(&parent),
                parent_of.get(child),
                "parent of {child} in /tf at {}",
                m.log_time
            );
            *children_seen.entry(child.to_string()).or_insert(0) += 1;
            let p = xyz(&t["translation"]);
            if let Some(o) = origin_of.get(child) {
                for k in 0..3 {
                    assert!(
                        (p[k] - o[k]).abs() < 1e-4,
                        "{parent} → {child}: {p:?} vs the joint origin {o:?}"
                    );
                }
            }
            let swing = swing_of(m.log_time);
            if child == "ball" {
                ball.entry(swing).or_default().push((m.log_time, p));
            } else {
                let last = last_link_frame.entry(swing).or_insert(0);
                *last = (*last).max(m.log_time);
            }
        }
    }
    assert!(tf_count > 100, "{tf_count} /tf messages");
    for link in parent_of.keys() {
        assert!(children_seen.contains_key(*link), "no transform of {link}");
    }

    // The arm is logged for the whole episode (1.2 s), not only until the
    // release.
    assert!(last_link_frame["imitated"] - imitated_start >= 1_199_000_000);
    assert!(last_link_frame["final"] - learned_start >= 1_199_000_000);

    // The ball flies until it lands, at the distance of the summary: the
    // learned swing is the final one (`final_distance`).
    for (swing, distance, hit) in [
        ("imitated", "imitation_distance", "imitation_hit"),
        ("final", "final_distance", "final_hit"),
    ] {
        let path = &ball[swing];
        let tee_x = path.first().unwrap().1[0];
        let &(t_land, landing) = path.last().unwrap();
        let d = summary[distance].as_f64().unwrap();
        assert!(
            (landing[0] - tee_x - d).abs() < 0.01,
            "{swing}: the ball lands at x = {} (tee {tee_x}), summary {distance} {d}",
            landing[0]
        );
        if summary[hit] == true && d.abs() > 0.1 {
            assert!(
                landing[2].abs() < 1e-6,
                "{swing}: lands at z = {}",
                landing[2]
            );
            // The flight continues after the swing's end where needed.
            assert!(t_land >= last_link_frame[swing] || landing[2] == 0.0);
            // The flight path is drawn as a line strip ending at the landing point.
            let line = on(&msgs, "/scene")
                .filter(|m| swing_of(m.log_time) == swing)
                .flat_map(|m| m.json["entities"].as_array().unwrap().clone())
                .flat_map(|e| e["lines"].as_array().unwrap().clone())
                .last()
                .unwrap_or_else(|| panic!("{swing}: no flight line"));
            assert_eq!(line["type"], 0, "a line strip");
            let points = line["points"].as_array().unwrap();
            assert!(points.len() > 10);
            let end = xyz(points.last().unwrap());
            assert!((end[0] - landing[0]).abs() < 1e-6 && end[2] == landing[2]);
        }
    }
    assert_eq!(summary["final_hit"], true, "the learned swing hits");

    // The robot's model for Foxglove's URDF layer: /robot_description as
    // std_msgs/msg/String with the URDF in `data`, once, before the frames.
    let descriptions: Vec<&Msg> = on(&msgs, "/robot_description").collect();
    assert_eq!(descriptions.len(), 1);
    assert_eq!(descriptions[0].schema, "std_msgs/msg/String");
    assert_eq!(descriptions[0].json["data"], URDF);
    assert!(descriptions[0].log_time <= imitated_start);

    // Must show: the log cut at five times of the final swing (start,
    // contact, mid-flight, landing, end of the log): the latest /scene and
    // the latest /tf at each time draw the arm, the bat and the ball (a
    // viewer that seeks keeps only the latest message of each topic).
    let release = on(&msgs, "/scene")
        .filter(|m| m.log_time >= learned_start)
        .find(|m| {
            m.json["entities"]
                .as_array()
                .unwrap()
                .iter()
                .any(|e| e["id"] == "flight")
        })
        .map(|m| m.log_time)
        .expect("a flight update");
    let landing = ball["final"].last().unwrap().0;
    let landing = ball["final"]
        .iter()
        .find(|(_, p)| p == &ball["final"].last().unwrap().1)
        .map_or(landing, |(t, _)| *t);
    let end = msgs.iter().map(|m| m.log_time).max().unwrap();
    let shape_links: std::collections::BTreeSet<&str> = joints
        .iter()
        .map(|j| j.child.as_str())
        .chain([root])
        .filter(|l| URDF.contains(&format!("<link name=\"{l}\">")))
        .collect();
    for (what, t) in [
        ("start", learned_start),
        ("contact", release),
        ("mid-flight", (release + landing) / 2),
        ("landing", landing),
        ("end", end),
    ] {
        let latest = |topic: &'static str| -> &Msg {
            on(&msgs, topic)
                .filter(|m| m.log_time <= t)
                .last()
                .unwrap_or_else(|| panic!("{what}: no {topic} before {t}"))
        };
        let scene = latest("/scene");
        let frames: std::collections::BTreeSet<&str> = scene.json["entities"]
            .as_array()
            .unwrap()
            .iter()
            .map(|e| e["frame_id"].as_str().unwrap())
            .collect();
        for link in shape_links.iter().copied().chain(["ball"]) {
            assert!(
                frames.contains(link),
                "{what}: /scene lacks {link}: {frames:?}"
            );
        }
        assert!(frames.contains("bat_link"), "{what}: no bat");
        let tf = latest("/tf");
        let children: std::collections::BTreeSet<&str> = tf.json["transforms"]
            .as_array()
            .unwrap()
            .iter()
            .map(|t| t["child_frame_id"].as_str().unwrap())
            .collect();
        for frame in parent_of.keys() {
            assert!(children.contains(frame), "{what}: /tf lacks {frame}");
        }
    }

    // /joint_states (measured) and /joint_states/desired: the 7 URDF joints
    // with positions and velocities, one message per frame.
    let revolute: Vec<&str> = joints
        .iter()
        .filter(|j| j.kind == "revolute")
        .map(|j| j.name.as_str())
        .collect();
    assert_eq!(revolute.len(), 7);
    for topic in ["/joint_states", "/joint_states/desired"] {
        let mut n = 0;
        for m in on(&msgs, topic) {
            assert_eq!(m.schema, "foxglove.JointStates", "{topic}");
            assert_eq!(stamp_ns(&m.json["timestamp"]), m.log_time);
            let js = m.json["joints"].as_array().unwrap();
            let names: Vec<&str> = js.iter().map(|j| j["name"].as_str().unwrap()).collect();
            assert_eq!(names, revolute, "{topic}");
            for j in js {
                assert!(j["position"].as_f64().unwrap().is_finite(), "{topic}: {j}");
                assert!(j["velocity"].as_f64().unwrap().is_finite(), "{topic}: {j}");
            }
            n += 1;
        }
        assert!(n >= 2 * 120, "{topic}: {n} messages for two 1.2 s swings");
    }
}

#[test]
fn the_urdf_of_urdf_is_attached_under_its_file_name() {
    let dir = tempfile::tempdir().unwrap();
    let urdf = dir.path().join("my_arm.urdf");
    std::fs::write(&urdf, URDF).unwrap();
    let path = dir.path().join("tball.mcap");
    json_out(&[
        "tball",
        "--rollouts",
        "15",
        "--batch",
        "15",
        "--json",
        "--urdf",
        urdf.to_str().unwrap(),
        "--log",
        path.to_str().unwrap(),
    ]);
    let bytes = std::fs::read(&path).unwrap();
    let index = mcap::Summary::read(&bytes)
        .unwrap()
        .expect("summary section");
    let names: Vec<String> = index
        .attachment_indexes
        .iter()
        .map(|i| mcap::read::attachment(&bytes, i).unwrap().name)
        .collect();
    assert_eq!(names, ["my_arm.urdf"]);
}

#[test]
fn a_multi_seed_log_is_in_time_order_and_names_its_seed() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("tball.mcap");
    json_out(&[
        "tball",
        "--rollouts",
        "15",
        "--batch",
        "15",
        "--seeds",
        "2",
        "--seed",
        "3",
        "--json",
        "--log",
        path.to_str().unwrap(),
    ]);
    let bytes = std::fs::read(&path).unwrap();
    let mut last = 0;
    let mut labels = std::collections::BTreeSet::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        assert!(
            m.log_time >= last,
            "{} at {} after {last}: the log jumps back",
            m.channel.topic,
            m.log_time
        );
        last = m.log_time;
        if m.channel.topic == "/scene" {
            let json: Value = serde_json::from_slice(&m.data).unwrap();
            for e in json["entities"].as_array().unwrap() {
                for kv in e["metadata"].as_array().unwrap() {
                    labels.insert(kv["value"].as_str().unwrap().to_string());
                }
            }
        }
    }
    assert!(labels.contains("final, seed 3"), "{labels:?}");
}
