//! The Foxglove scene of `motorskill skill --log`, replayed from the MCAP file: the URDF
//! attached and on `/robot_description`, `/tf` following the URDF tree (every message the
//! whole tree), `/scene` with the tool shape, the targets, the tool path, the ball and its
//! flight (every update the whole entity set), `/joint_states` and
//! `/joint_states/desired` with the URDF joint names; every channel follows the rules of
//! Foxglove's JSON-schema parser and every message validates against its schema.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use motorskill_log::foxglove::schemas::official_schema;
use serde_json::Value;

mod common;

use common::json_out;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn task(name: &str) -> String {
    repo()
        .join("tasks")
        .join(name)
        .to_str()
        .unwrap()
        .to_string()
}

fn panda_urdf() -> String {
    std::fs::read_to_string(repo().join("robots/panda/panda.urdf")).unwrap()
}

const BASE: &str = "panda_link0";
const TOOL: &str = "panda_hand";
/// The link at the tasks' tool point (`tool_point = [0, 0, 0.1034]` of `panda_hand`).
const TCP: &str = "panda_hand_tcp";
/// Policy steps of the panda tasks' motions (1.5 s at 0.01 s, both ends).
const STEPS: usize = 151;

// ---------------------------------------------------------------- small maths

type V3 = [f64; 3];
type Q = [f64; 4]; // x, y, z, w

fn qmul(a: Q, b: Q) -> Q {
    let [ax, ay, az, aw] = a;
    let [bx, by, bz, bw] = b;
    [
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    ]
}

fn rotate(q: Q, v: V3) -> V3 {
    let p = qmul(
        qmul(q, [v[0], v[1], v[2], 0.0]),
        [-q[0], -q[1], -q[2], q[3]],
    );
    [p[0], p[1], p[2]]
}

fn add(a: V3, b: V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

fn dist(a: V3, b: V3) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// URDF rpy: R = Rz(yaw) Ry(pitch) Rx(roll).
fn rpy_quat([r, p, y]: V3) -> Q {
    let half = |a: f64| ((a / 2.0).sin(), (a / 2.0).cos());
    let (sr, cr) = half(r);
    let (sp, cp) = half(p);
    let (sy, cy) = half(y);
    qmul(
        qmul([0.0, 0.0, sy, cy], [0.0, sp, 0.0, cp]),
        [sr, 0.0, 0.0, cr],
    )
}

/// The same rotation (q and −q).
fn same_rotation(a: Q, b: Q, tol: f64) -> bool {
    let dot: f64 = (0..4).map(|i| a[i] * b[i]).sum();
    (dot.abs() - 1.0).abs() < tol
}

fn xyz(v: &Value) -> V3 {
    [
        v["x"].as_f64().unwrap(),
        v["y"].as_f64().unwrap(),
        v["z"].as_f64().unwrap(),
    ]
}

fn xyzw(v: &Value) -> Q {
    [
        v["x"].as_f64().unwrap(),
        v["y"].as_f64().unwrap(),
        v["z"].as_f64().unwrap(),
        v["w"].as_f64().unwrap(),
    ]
}

fn point(v: &Value) -> V3 {
    let a = v.as_array().unwrap();
    [
        a[0].as_f64().unwrap(),
        a[1].as_f64().unwrap(),
        a[2].as_f64().unwrap(),
    ]
}

fn toml_point(v: &toml::Value) -> V3 {
    let a = v.as_array().unwrap();
    let f = |x: &toml::Value| x.as_float().or(x.as_integer().map(|i| i as f64)).unwrap();
    [f(&a[0]), f(&a[1]), f(&a[2])]
}

fn close(a: V3, b: V3, tol: f64) -> bool {
    dist(a, b) < tol
}

fn stamp_ns(v: &Value) -> u64 {
    v["sec"].as_u64().unwrap() * 1_000_000_000 + v["nsec"].as_u64().unwrap()
}

// ---------------------------------------------------------------- the URDF

/// One URDF joint: name, type, parent and child link, origin.
struct UrdfJoint {
    name: String,
    kind: String,
    parent: String,
    child: String,
    xyz: V3,
    rpy: V3,
}

fn attr<'a>(tag: &'a str, attr: &str) -> Option<&'a str> {
    let key = format!(" {attr}=\"");
    let start = tag.find(&key)? + key.len();
    let len = tag[start..].find('"')?;
    Some(&tag[start..start + len])
}

fn triple(s: Option<&str>) -> V3 {
    let v: Vec<f64> = s
        .unwrap_or("0 0 0")
        .split_whitespace()
        .map(|x| x.parse().unwrap())
        .collect();
    [v[0], v[1], v[2]]
}

/// The joints of the URDF in file order (a small text scan: the file is ours).
fn urdf_joints(urdf: &str) -> Vec<UrdfJoint> {
    urdf.split("<joint ")
        .skip(1)
        .map(|block| {
            let block = &block[..block.find("</joint>").expect("closed joint")];
            let head = format!(" {}", &block[..block.find('>').unwrap()]);
            let sub = |tag: &str| {
                let at = block.find(&format!("<{tag} ")).expect(tag);
                let tag = &block[at..];
                format!(" {}", &tag[..tag.find('>').unwrap()])
            };
            let origin = block.find("<origin ").map(|_| sub("origin"));
            UrdfJoint {
                name: attr(&head, "name").unwrap().to_string(),
                kind: attr(&head, "type").unwrap().to_string(),
                parent: attr(&sub("parent"), "link").unwrap().to_string(),
                child: attr(&sub("child"), "link").unwrap().to_string(),
                xyz: triple(origin.as_deref().and_then(|o| attr(o, "xyz"))),
                rpy: triple(origin.as_deref().and_then(|o| attr(o, "rpy"))),
            }
        })
        .collect()
}

// ---------------------------------------------------------------- schema checks

/// Checks `node`, a schema at `path`, against the rules of Foxglove's JSON-schema parser
/// (as tests/log_schemas.rs): one `type` string per field (or an enum, a `oneOf` of
/// `const`s), `properties` on every object, `items` on every array, no maps.
fn check_foxglove_rules(node: &Value, path: &str, errors: &mut Vec<String>) {
    let Some(obj) = node.as_object() else {
        errors.push(format!("{path}: a schema that is not an object"));
        return;
    };
    let is_enum = obj
        .get("oneOf")
        .and_then(Value::as_array)
        .is_some_and(|alts| !alts.is_empty() && alts.iter().all(|a| a.get("const").is_some()));
    match obj.get("type") {
        Some(Value::String(t)) if t == "object" => match obj.get("properties") {
            Some(Value::Object(props)) => {
                for (name, sub) in props {
                    check_foxglove_rules(sub, &format!("{path}.{name}"), errors);
                }
            }
            _ => errors.push(format!("{path}: an object without `properties`")),
        },
        Some(Value::String(t)) if t == "array" => match obj.get("items") {
            Some(items) => check_foxglove_rules(items, &format!("{path}[]"), errors),
            None => errors.push(format!("{path}: an array without `items`")),
        },
        Some(Value::String(_)) => {}
        Some(other) => errors.push(format!("{path}: `type` is {other}, not one string")),
        None if is_enum => {}
        None => errors.push(format!("{path}: no `type`")),
    }
    for key in ["additionalProperties", "patternProperties"] {
        if obj.get(key).is_some_and(|v| !v.is_boolean()) {
            errors.push(format!("{path}: `{key}` is a map schema"));
        }
    }
    for key in ["anyOf", "allOf"] {
        if obj.contains_key(key) {
            errors.push(format!("{path}: `{key}` is not supported"));
        }
    }
}

/// `schema` with `"additionalProperties": false` on every object with `properties`
/// (the skill's extras, `speed_ratio`, `effort_ratio`, `diverged` and `objective0`,
/// are declared in motorskill_log's `EXTRAS_FIELDS`).
fn strict(schema: &Value) -> Value {
    match schema {
        Value::Object(obj) => {
            let mut out: serde_json::Map<String, Value> = obj
                .iter()
                .map(|(k, v)| {
                    let v = match k.as_str() {
                        "properties" => Value::Object(
                            v.as_object()
                                .unwrap()
                                .iter()
                                .map(|(n, s)| (n.clone(), strict(s)))
                                .collect(),
                        ),
                        "items" => strict(v),
                        _ => v.clone(),
                    };
                    (k.clone(), v)
                })
                .collect();
            if obj.contains_key("properties") && !obj.contains_key("additionalProperties") {
                out.insert("additionalProperties".into(), Value::Bool(false));
            }
            Value::Object(out)
        }
        other => other.clone(),
    }
}

// ---------------------------------------------------------------- the log

/// A message of the log.
struct Msg {
    topic: String,
    schema: String,
    log_time: u64,
    json: Value,
}

struct Log {
    msgs: Vec<Msg>,
    attachments: Vec<(String, String, Vec<u8>)>,
}

impl Log {
    fn on(&self, topic: &str) -> impl Iterator<Item = &Msg> + '_ {
        let topic = topic.to_string();
        self.msgs.iter().filter(move |m| m.topic == topic)
    }

    /// The latest message on `topic` at or before `t`.
    fn latest(&self, topic: &str, t: u64) -> &Msg {
        self.on(topic)
            .filter(|m| m.log_time <= t)
            .last()
            .unwrap_or_else(|| panic!("no {topic} at or before {t}"))
    }
}

/// Reads the log, checks every channel's schema against Foxglove's rules (the
/// `foxglove.*` ones the vendored official texts) and every message against its schema
/// (also strictly: no undeclared fields), and that the messages are in time order.
fn read(path: &Path) -> Log {
    let bytes = std::fs::read(path).unwrap();
    let index = mcap::Summary::read(&bytes)
        .unwrap()
        .expect("summary section");
    let attachments = index
        .attachment_indexes
        .iter()
        .map(|i| {
            let a = mcap::read::attachment(&bytes, i).unwrap();
            (a.name.clone(), a.media_type.clone(), a.data.to_vec())
        })
        .collect();
    let mut validators: BTreeMap<String, (jsonschema::Validator, jsonschema::Validator)> =
        BTreeMap::new();
    let mut errors = Vec::new();
    let mut msgs = Vec::new();
    let mut last = 0;
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let topic = m.channel.topic.clone();
        assert_eq!(m.channel.message_encoding, "json", "{topic}");
        assert!(
            m.log_time >= last,
            "{topic} at {}: back in time",
            m.log_time
        );
        last = m.log_time;
        let schema = m
            .channel
            .schema
            .as_ref()
            .expect("every channel has a schema");
        assert_eq!(schema.encoding, "jsonschema", "{}", schema.name);
        let (plain, strict_v) = validators.entry(schema.name.clone()).or_insert_with(|| {
            let text = std::str::from_utf8(&schema.data).unwrap();
            if schema.name.starts_with("foxglove.") {
                assert_eq!(
                    Some(text),
                    official_schema(&schema.name),
                    "{}: not the vendored official schema",
                    schema.name
                );
            }
            let value: Value = serde_json::from_str(text).unwrap();
            check_foxglove_rules(&value, &schema.name, &mut errors);
            (
                jsonschema::validator_for(&value).unwrap(),
                jsonschema::validator_for(&strict(&value)).unwrap(),
            )
        });
        let json: Value = serde_json::from_slice(&m.data).unwrap();
        let problems: Vec<String> = plain
            .iter_errors(&json)
            .chain(strict_v.iter_errors(&json))
            .map(|e| format!("{e} at {}", e.instance_path()))
            .collect();
        assert!(problems.is_empty(), "{topic}: {}", problems.join("; "));
        msgs.push(Msg {
            topic,
            schema: schema.name.clone(),
            log_time: m.log_time,
            json,
        });
    }
    assert!(errors.is_empty(), "{}", errors.join("\n"));
    Log { msgs, attachments }
}

/// What every skill log of the panda shows; returns per motion label its time range
/// (first, last message of its frames).
struct Checked {
    log: Log,
    /// Label → (start, end) of the motion's `/tf` messages.
    motions: BTreeMap<String, (u64, u64)>,
    /// Label → the tool point at every step from `/tf` (world → … → panda_hand_tcp).
    tcp: BTreeMap<String, Vec<V3>>,
    /// Label → the ball's position at every step from `/tf`.
    ball: BTreeMap<String, Vec<V3>>,
    /// Label → the tool link's pose at every step from `/tf`.
    tool: BTreeMap<String, Vec<(V3, Q)>>,
}

impl Checked {
    /// The label of the motion whose range holds `t` (the latest that began by then).
    fn motion_at(&self, t: u64) -> &str {
        self.motions
            .iter()
            .filter(|(_, (s, _))| *s <= t)
            .max_by_key(|(_, (s, _))| *s)
            .map(|(l, _)| l.as_str())
            .expect("a motion")
    }

    /// The `/scene` updates of motion `label`.
    fn scenes<'a>(&'a self, label: &'a str) -> impl Iterator<Item = &'a Msg> + 'a {
        self.log
            .on("/scene")
            .filter(move |m| self.motion_at(m.log_time) == label)
    }

    /// The entity `id` of the last `/scene` update of motion `label` that has it.
    fn entity(&self, label: &str, id: &str) -> Value {
        self.scenes(label)
            .filter_map(|m| {
                m.json["entities"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .find(|e| e["id"] == id)
                    .cloned()
            })
            .last()
            .unwrap_or_else(|| panic!("{label}: no entity {id}"))
    }
}

/// Checks what every panda skill log shows: `labels` the motions, `ids` the entity set of
/// every update (`late` further ids that join from some update on), `ball` whether the
/// tree has a ball.
fn check_panda_log(
    path: &Path,
    labels: &[&str],
    ids: &[&str],
    late: &[&str],
    ball: bool,
) -> Checked {
    let log = read(path);
    let urdf = panda_urdf();

    // The URDF is attached, once, under its file name, and on /robot_description.
    assert_eq!(log.attachments.len(), 1);
    let (name, media, data) = &log.attachments[0];
    assert_eq!(name, "panda.urdf");
    assert_eq!(media, "application/xml");
    assert_eq!(data, urdf.as_bytes());
    let descriptions: Vec<&Msg> = log.on("/robot_description").collect();
    assert_eq!(descriptions.len(), 1);
    assert_eq!(descriptions[0].schema, "std_msgs/msg/String");
    assert_eq!(descriptions[0].json["data"], urdf.as_str());

    // The schemas of the scene's topics.
    for (topic, schema) in [
        ("/tf", "foxglove.FrameTransforms"),
        ("/scene", "foxglove.SceneUpdate"),
        ("/joint_states", "foxglove.JointStates"),
        ("/joint_states/desired", "foxglove.JointStates"),
    ] {
        let mut n = 0;
        for m in log.on(topic) {
            assert_eq!(m.schema, schema, "{topic}");
            n += 1;
        }
        assert!(n > 0, "no {topic}");
    }

    // The motions: each begins with a scene update that deletes everything before it;
    // their entities carry the metadata `motion`.
    let mut starts: BTreeMap<String, u64> = BTreeMap::new();
    for m in log.on("/scene") {
        let e = m.json["entities"].as_array().unwrap();
        let label: BTreeSet<&str> = e
            .iter()
            .map(|e| {
                let kv = e["metadata"].as_array().unwrap();
                assert_eq!(kv.len(), 1, "{e}");
                assert_eq!(kv[0]["key"], "motion");
                kv[0]["value"].as_str().unwrap()
            })
            .collect();
        assert_eq!(label.len(), 1, "one motion per update: {label:?}");
        let label = label.into_iter().next().unwrap().to_string();
        if let std::collections::btree_map::Entry::Vacant(e) = starts.entry(label) {
            let deletions = m.json["deletions"].as_array().unwrap();
            assert_eq!(
                deletions.len(),
                1,
                "{}: the first update deletes all",
                e.key()
            );
            assert_eq!(deletions[0]["type"], 1, "{}: deletion of all", e.key());
            e.insert(m.log_time);
        }
    }
    let names: BTreeSet<&str> = starts.keys().map(String::as_str).collect();
    assert_eq!(names, labels.iter().copied().collect(), "the motions");
    let mut order: Vec<(&String, &u64)> = starts.iter().collect();
    order.sort_by_key(|(_, t)| **t);
    assert_eq!(order[0].0, labels[0], "the imitation plays first");
    assert!(descriptions[0].log_time <= *order[0].1);

    // /tf: the URDF tree, every message the whole tree: world → panda_link0, the URDF
    // parent → child of every joint (world → ball with a hit); a child's pose relative
    // to its parent is the joint's origin (rotated about the joint's axis for a
    // revolute joint, so the translation stays the origin's).
    let joints = urdf_joints(&urdf);
    assert_eq!(joints.len(), 12, "the panda's joints");
    let mut parent_of: BTreeMap<&str, &str> = joints
        .iter()
        .map(|j| (j.child.as_str(), j.parent.as_str()))
        .collect();
    parent_of.insert(BASE, "world");
    if ball {
        parent_of.insert("ball", "world");
    }
    let joint_of: BTreeMap<&str, &UrdfJoint> =
        joints.iter().map(|j| (j.child.as_str(), j)).collect();
    let mut motions: BTreeMap<String, (u64, u64)> = BTreeMap::new();
    let mut tcp: BTreeMap<String, Vec<V3>> = BTreeMap::new();
    let mut balls: BTreeMap<String, Vec<V3>> = BTreeMap::new();
    let mut tool: BTreeMap<String, Vec<(V3, Q)>> = BTreeMap::new();
    let motion_at = |t: u64| -> String {
        order
            .iter()
            .rfind(|(_, s)| **s <= t)
            .map(|(l, _)| (*l).clone())
            .unwrap_or_else(|| panic!("/tf at {t} before the first motion"))
    };
    for m in log.on("/tf") {
        let transforms = m.json["transforms"].as_array().unwrap();
        let mut local: BTreeMap<&str, (&str, V3, Q)> = BTreeMap::new();
        let mut seen = BTreeSet::new();
        for t in transforms {
            assert_eq!(stamp_ns(&t["timestamp"]), m.log_time);
            let child = t["child_frame_id"].as_str().unwrap();
            let parent = t["parent_frame_id"].as_str().unwrap();
            assert_eq!(
                Some(&parent),
                parent_of.get(child),
                "parent of {child} at {}",
                m.log_time
            );
            assert!(seen.insert(child), "{child} twice in one message");
            let (p, q) = (xyz(&t["translation"]), xyzw(&t["rotation"]));
            if let Some(j) = joint_of.get(child)
                && j.kind != "prismatic"
            {
                assert!(
                    close(p, j.xyz, 1e-5),
                    "{parent} → {child}: {p:?}, the joint {} has its origin at {:?}",
                    j.name,
                    j.xyz
                );
                if j.kind == "fixed" {
                    assert!(
                        same_rotation(q, rpy_quat(j.rpy), 1e-6),
                        "{parent} → {child}: {q:?} vs rpy {:?}",
                        j.rpy
                    );
                }
            }
            local.insert(child, (parent, p, q));
        }
        // A frame's pose in `world`: its transforms composed up the tree.
        let world = |frame: &str| -> (V3, Q) {
            let mut pose = ([0.0; 3], [0.0, 0.0, 0.0, 1.0]);
            let mut f = frame;
            while f != "world" {
                let (parent, p, q) = local[f];
                pose = (add(p, rotate(q, pose.0)), qmul(q, pose.1));
                f = parent;
            }
            pose
        };
        let all: BTreeSet<&str> = parent_of.keys().copied().collect();
        assert_eq!(seen, all, "/tf at {}: the whole tree", m.log_time);
        assert!(
            close(world(BASE).0, [0.0; 3], 1e-12),
            "the base is the world frame"
        );
        let label = motion_at(m.log_time);
        let range = motions.entry(label.clone()).or_insert((m.log_time, 0));
        range.1 = m.log_time;
        tcp.entry(label.clone()).or_default().push(world(TCP).0);
        tool.entry(label.clone()).or_default().push(world(TOOL));
        if ball {
            balls.entry(label).or_default().push(world("ball").0);
        }
    }
    for label in labels {
        assert_eq!(tcp[*label].len(), STEPS, "{label}: one /tf per policy step");
        assert_eq!(
            motions[*label].0, starts[*label],
            "{label}: scene and frames start together"
        );
    }

    // /joint_states and /joint_states/desired: the 7 joints by their URDF names, one
    // message per step and motion, positions and velocities finite.
    let revolute: Vec<&str> = joints
        .iter()
        .filter(|j| j.kind == "revolute")
        .map(|j| j.name.as_str())
        .collect();
    assert_eq!(revolute.len(), 7);
    for topic in ["/joint_states", "/joint_states/desired"] {
        let mut n = 0;
        for m in log.on(topic) {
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
        assert_eq!(n, labels.len() * STEPS, "{topic}");
    }
    // The desired motion is not the simulated one (the controller lags it).
    let differ = log
        .on("/joint_states")
        .zip(log.on("/joint_states/desired"))
        .any(|(a, b)| a.json["joints"] != b.json["joints"]);
    assert!(differ, "/joint_states/desired is the measured motion");

    let checked = Checked {
        log,
        motions,
        tcp,
        ball: balls,
        tool,
    };

    // /scene: every update holds the whole entity set (the late ones from their first
    // update on); the label names its motion; the tool path is the tool point's path.
    for label in labels {
        let mut late_seen = false;
        let mut n = 0;
        for m in checked.scenes(label) {
            n += 1;
            let got: BTreeSet<&str> = m.json["entities"]
                .as_array()
                .unwrap()
                .iter()
                .map(|e| e["id"].as_str().unwrap())
                .collect();
            let mut want: BTreeSet<&str> = ids.iter().copied().collect();
            if late_seen || late.iter().any(|l| got.contains(l)) {
                late_seen = true;
                want.extend(late);
            }
            assert_eq!(got, want, "{label}: /scene at {}", m.log_time);
            for e in m.json["entities"].as_array().unwrap() {
                assert_eq!(stamp_ns(&e["timestamp"]), m.log_time);
            }
        }
        assert!(n >= 1);
        assert_eq!(
            late_seen,
            !late.is_empty(),
            "{label}: the late entities {late:?}"
        );
        let text = checked.entity(label, "label")["texts"][0]["text"]
            .as_str()
            .unwrap()
            .to_string();
        assert!(text.starts_with(&format!("{label}: return ")), "{text}");
        let path = checked.entity(label, "tool_path");
        assert_eq!(path["frame_id"], BASE);
        let line = &path["lines"][0];
        assert_eq!(line["type"], 0, "a line strip");
        let points: Vec<V3> = line["points"].as_array().unwrap().iter().map(xyz).collect();
        assert_eq!(points.len(), STEPS);
        for (k, (p, q)) in points.iter().zip(&checked.tcp[*label]).enumerate() {
            assert!(
                close(*p, *q, 1e-5),
                "{label}: the tool path at step {k} {p:?}, /tf's tool point {q:?}"
            );
        }
    }

    // Must show: cut at the start, middle and end of each motion, and at the end of the
    // log, the latest /scene and /tf hold every entity and every frame (a viewer that
    // seeks keeps only the latest message of each topic).
    let end = checked.log.msgs.iter().map(|m| m.log_time).max().unwrap();
    let mut cuts: Vec<u64> = checked
        .motions
        .values()
        .flat_map(|&(s, e)| [s, (s + e) / 2, e])
        .collect();
    cuts.push(end);
    for t in cuts {
        let scene = checked.log.latest("/scene", t);
        let got: BTreeSet<&str> = scene.json["entities"]
            .as_array()
            .unwrap()
            .iter()
            .map(|e| e["id"].as_str().unwrap())
            .collect();
        for id in ids {
            assert!(got.contains(id), "at {t}: /scene lacks {id}: {got:?}");
        }
        let tf = checked.log.latest("/tf", t);
        assert_eq!(
            tf.json["transforms"].as_array().unwrap().len(),
            parent_of.len(),
            "at {t}: /tf lacks frames"
        );
    }
    checked
}

/// The layout `foxglove/skill.json` reads what the log holds: every plotted message path
/// names a topic of the log and a field of its first message, the 3-D panel's topics are
/// in the log.
fn check_layout(log: &Log) {
    let text = std::fs::read_to_string(repo().join("foxglove/skill.json")).unwrap();
    let layout: Value = serde_json::from_str(&text).unwrap();
    let panels = layout["configById"].as_object().unwrap();
    let mut paths = Vec::new();
    for (id, panel) in panels {
        if id.starts_with("Plot!") {
            for p in panel["paths"].as_array().unwrap() {
                paths.push(p["value"].as_str().unwrap().to_string());
            }
            if let Some(x) = panel["xAxisPath"]["value"].as_str() {
                paths.push(x.to_string());
            }
        }
        if id.starts_with("3D!") {
            for topic in panel["topics"].as_object().unwrap().keys() {
                assert!(
                    log.on(topic).next().is_some(),
                    "{id}: no {topic} in the log"
                );
            }
        }
    }
    assert!(paths.iter().any(|p| p.contains("noise_free_return")));
    for path in paths {
        let (topic, field) = path.split_once('.').unwrap();
        let first = log
            .on(topic)
            .next()
            .unwrap_or_else(|| panic!("{path}: no {topic} in the log"));
        let mut v = &first.json;
        for part in field.split('.') {
            let (name, index) = match part.split_once('[') {
                Some((n, i)) => (n, Some(i.trim_end_matches(']').parse::<usize>().unwrap())),
                None => (part, None),
            };
            v = &v[name];
            if let Some(i) = index {
                v = &v[i];
            }
        }
        assert!(v.is_number(), "{path}: {v} in the first {topic}");
    }
}

fn run(task_file: &str, log: &Path, rollouts: &str, extra: &[&str]) -> Value {
    let mut args = vec![
        "skill",
        "--task",
        task_file,
        "--rollouts",
        rollouts,
        "--json",
        "--log",
        log.to_str().unwrap(),
    ];
    args.extend(extra);
    json_out(&args)
}

#[test]
fn panda_reach_log_shows_the_robot_the_target_and_the_tool_path() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("reach.mcap");
    let summary = run(&task("panda_reach.toml"), &log, "50", &[]);
    let c = check_panda_log(
        &log,
        &["imitation", "final"],
        &["target-0", "tool_path", "label"],
        &[],
        false,
    );
    let toml: toml::Value =
        toml::from_str(&std::fs::read_to_string(task("panda_reach.toml")).unwrap()).unwrap();
    let target = toml_point(&toml["objective"][0]["target"]);
    for (label, key) in [("imitation", "imitation"), ("final", "final")] {
        // The target: a small sphere at the task's target in the base frame, no
        // tolerance sphere (tolerance 0), its kind written next to it.
        let e = c.entity(label, "target-0");
        assert_eq!(e["frame_id"], BASE);
        assert_eq!(e["frame_locked"], true);
        let spheres = e["spheres"].as_array().unwrap();
        assert_eq!(spheres.len(), 1, "no tolerance sphere: {e}");
        assert!(close(xyz(&spheres[0]["pose"]["position"]), target, 1e-6));
        let d = spheres[0]["size"]["x"].as_f64().unwrap();
        assert!(d > 0.0 && d < 0.05, "a small sphere: {d}");
        assert!(
            e["texts"][0]["text"]
                .as_str()
                .unwrap()
                .starts_with("reach at 1.50 s")
        );
        // The tool point's dot at the reach time is the path's end, and its distance
        // from the target is the summary's error.
        let path = c.entity(label, "tool_path");
        let dot = xyz(&path["spheres"][0]["pose"]["position"]);
        let end = *c.tcp[label].last().unwrap();
        assert!(close(dot, end, 1e-5));
        let error = summary[key]["objectives"][0]["error_m"].as_f64().unwrap();
        assert!(
            (dist(end, target) - error).abs() < 1e-5,
            "{label}: the tool ends {} from the target, the summary says {error}",
            dist(end, target)
        );
    }
    check_layout(&c.log);
    // The final motion plays after the imitated one.
    assert!(c.motions["final"].0 > c.motions["imitation"].1);
}

#[test]
fn panda_hit_log_shows_the_bat_the_ball_and_its_flight() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("hit.mcap");
    let summary = run(&task("panda_hit.toml"), &log, "50", &[]);
    let c = check_panda_log(
        &log,
        &["imitation", "final"],
        &["tool_shape", "ball", "tool_path", "label"],
        &["flight"],
        true,
    );
    let toml: toml::Value =
        toml::from_str(&std::fs::read_to_string(task("panda_hit.toml")).unwrap()).unwrap();
    let tee = toml_point(&toml["objective"][0]["ball"]);
    let radius = toml["objective"][0]["ball_radius"].as_float().unwrap();
    let shape = &toml["robot"]["tool_shape"];
    for label in ["imitation", "final"] {
        let outcome = &summary[label]["ball"];
        assert_eq!(outcome["hit"], true, "{label}: {outcome}");

        // The bat: a cylinder frame-locked to the tool link at the shape's origin, its
        // axis the hand's z (rpy 0).
        let e = c.entity(label, "tool_shape");
        assert_eq!(e["frame_id"], TOOL);
        assert_eq!(e["frame_locked"], true);
        let cyl = &e["cylinders"].as_array().unwrap()[0];
        assert!(close(
            xyz(&cyl["pose"]["position"]),
            toml_point(&shape["origin"]),
            1e-6
        ));
        assert!(same_rotation(
            xyzw(&cyl["pose"]["orientation"]),
            rpy_quat(toml_point(&shape["rpy"])),
            1e-9
        ));
        let r = shape["radius"].as_float().unwrap();
        let len = shape["length"].as_float().unwrap();
        assert!(close(xyz(&cyl["size"]), [2.0 * r, 2.0 * r, len], 1e-6));

        // The ball: a sphere of the ball's size frame-locked to `ball`, which starts on
        // the tee and leaves it.
        let e = c.entity(label, "ball");
        assert_eq!(e["frame_id"], "ball");
        assert_eq!(e["frame_locked"], true);
        let s = &e["spheres"][0];
        assert!(close(xyz(&s["pose"]["position"]), [0.0; 3], 1e-12));
        assert!(close(xyz(&s["size"]), [2.0 * radius; 3], 1e-6));
        let ball = &c.ball[label];
        assert!(
            close(ball[0], tee, 1e-6),
            "{label}: the ball starts on the tee"
        );
        let contact = outcome["contact_time_s"].as_f64().unwrap();
        let (start, end) = c.motions[label];
        let contact_ns = start + (contact * 1e9) as u64;
        let contact_step = ball.iter().position(|p| !close(*p, tee, 1e-6)).unwrap();
        assert!(
            (contact_step as f64 * 0.01 - contact).abs() < 0.025,
            "{label}: the ball leaves the tee at step {contact_step}, the contact is at {contact} s"
        );
        assert!(
            dist(*ball.last().unwrap(), tee) > 0.05,
            "{label}: the ball flies"
        );
        // Where /tf puts the bat (the tool link's pose and the shape's origin), it
        // touches the ball at the contact: the ball's centre within the bat's radius and
        // the ball's of the bat's axis.
        let [ox, oy, oz] = toml_point(&shape["origin"]);
        let gap = (contact_step.saturating_sub(1)..=contact_step)
            .map(|k| {
                let (p, q) = c.tool[label][k];
                let a = add(p, rotate(q, [ox, oy, oz - len / 2.0]));
                let b = add(p, rotate(q, [ox, oy, oz + len / 2.0]));
                let ab = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
                let ac = [ball[k][0] - a[0], ball[k][1] - a[1], ball[k][2] - a[2]];
                let s = ((0..3).map(|i| ab[i] * ac[i]).sum::<f64>() / (len * len)).clamp(0.0, 1.0);
                dist(
                    ball[k],
                    [a[0] + s * ab[0], a[1] + s * ab[1], a[2] + s * ab[2]],
                ) - r
                    - radius
            })
            .fold(f64::INFINITY, f64::min);
        assert!(
            gap < 0.03,
            "{label}: the bat passes {gap} m from the ball at the contact"
        );

        // The flight: from the contact on, a line strip from the tee to the landing
        // point of the summary, with the distance written there.
        let first_flight = c
            .scenes(label)
            .find(|m| {
                m.json["entities"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .any(|e| e["id"] == "flight")
            })
            .unwrap();
        assert!(
            first_flight.log_time >= contact_ns && first_flight.log_time < contact_ns + 20_000_000,
            "{label}: the flight shows at {} ns, the contact is at {contact_ns}",
            first_flight.log_time
        );
        assert!(first_flight.log_time <= end);
        let f = c.entity(label, "flight");
        assert_eq!(f["frame_id"], BASE);
        let line = &f["lines"][0];
        assert_eq!(line["type"], 0, "a line strip");
        let points: Vec<V3> = line["points"].as_array().unwrap().iter().map(xyz).collect();
        assert!(points.len() > 10);
        assert!(close(points[0], tee, 1e-6), "{label}: from the tee");
        let landing = point(&outcome["landing"]);
        assert!(
            close(*points.last().unwrap(), landing, 1e-5),
            "{label}: the flight ends at {:?}, the summary's landing {landing:?}",
            points.last()
        );
        // Ballistic: above the ground until the landing.
        assert!(points.iter().all(|p| p[2] >= landing[2] - 1e-6));
        // On /tf the ball flies the same flight, and lands within the episode.
        assert!(
            close(*ball.last().unwrap(), landing, 1e-5),
            "{label}: the ball's last /tf position {:?}, the landing {landing:?}",
            ball.last()
        );
        assert!(ball.iter().all(|p| p[2] >= landing[2] - 1e-6));
        let distance = outcome["distance_m"].as_f64().unwrap();
        let text = f["texts"][0]["text"].as_str().unwrap();
        assert_eq!(text, format!("{label}: {distance:.2} m"));
    }
}

#[test]
fn a_multi_seed_log_names_the_seed_of_its_final_motion() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("seeds.mcap");
    run(
        &task("panda_reach.toml"),
        &log,
        "20",
        &["--seeds", "2", "--seed", "3"],
    );
    check_panda_log(
        &log,
        &["imitation", "final, seed 3"],
        &["target-0", "tool_path", "label"],
        &[],
        false,
    );
}
