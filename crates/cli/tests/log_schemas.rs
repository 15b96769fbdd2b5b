//! The run logs of every command as Foxglove reads them: each channel's JSON
//! schema follows the rules of Foxglove's JSON-schema parser, every message
//! validates against its schema, the `foxglove.*` schemas are the vendored
//! official ones byte for byte, and the metadata records describe the run
//! (configuration, version, revision, command line, start time, threads)
//! and its results.

use std::collections::BTreeMap;
use std::path::Path;

use motorskill_log::foxglove::schemas::{official_schema, official_schema_names};
use motorskill_log::read_log;
use serde_json::Value;

mod common;

use common::{SMALL_COMPARE, interrupted_after, succeeds};

/// A schema, its messages and its channels' topics, as read from a log.
struct SchemaUse {
    encoding: String,
    text: Vec<u8>,
    topics: Vec<String>,
    messages: Vec<(String, Vec<u8>)>,
}

/// Everything the checks need from one MCAP file.
struct Mcap {
    /// Schema name → its use (one schema per name in our logs).
    schemas: BTreeMap<String, SchemaUse>,
    /// Metadata record name → entries.
    metadata: BTreeMap<String, BTreeMap<String, String>>,
}

fn read_mcap(path: &Path) -> Mcap {
    let bytes = std::fs::read(path).unwrap();
    let mut schemas: BTreeMap<String, SchemaUse> = BTreeMap::new();
    let mut metadata = BTreeMap::new();
    for record in mcap::read::LinearReader::new(&bytes).unwrap() {
        match record.unwrap() {
            mcap::records::Record::Schema { header, data } => {
                let entry = schemas.entry(header.name.clone()).or_insert(SchemaUse {
                    encoding: header.encoding.clone(),
                    text: data.to_vec(),
                    topics: vec![],
                    messages: vec![],
                });
                assert_eq!(
                    entry.text,
                    data.as_ref(),
                    "{}: two schemas of one name differ",
                    header.name
                );
            }
            mcap::records::Record::Metadata(m) => {
                assert!(
                    metadata.insert(m.name.clone(), m.metadata).is_none(),
                    "two metadata records named {}",
                    m.name
                );
            }
            _ => {}
        }
    }
    for message in mcap::MessageStream::new(&bytes).unwrap() {
        let message = message.unwrap();
        let channel = &message.channel;
        assert_eq!(channel.message_encoding, "json", "{}", channel.topic);
        let schema = channel.schema.as_ref().expect("every channel has a schema");
        let entry = schemas
            .get_mut(&schema.name)
            .expect("the schema of a channel is in the file");
        if !entry.topics.contains(&channel.topic) {
            entry.topics.push(channel.topic.clone());
        }
        entry
            .messages
            .push((channel.topic.clone(), message.data.to_vec()));
    }
    Mcap { schemas, metadata }
}

/// Checks `node`, a schema at `path`, against the rules of Foxglove's
/// JSON-schema parser: every field has exactly one `type`, a string (or is a
/// Foxglove enum: a `oneOf` of `const`s); every object declares its
/// `properties`; no maps (`additionalProperties` or `patternProperties`
/// schemas). Violations go to `errors`.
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
        Some(Value::String(t)) => {
            if t == "object" {
                match obj.get("properties") {
                    Some(Value::Object(props)) => {
                        for (name, sub) in props {
                            check_foxglove_rules(sub, &format!("{path}.{name}"), errors);
                        }
                    }
                    _ => errors.push(format!("{path}: an object without `properties`")),
                }
            }
            if t == "array" {
                match obj.get("items") {
                    Some(items) => check_foxglove_rules(items, &format!("{path}[]"), errors),
                    None => errors.push(format!("{path}: an array without `items`")),
                }
            }
        }
        Some(other) => errors.push(format!("{path}: `type` is {other}, not one string")),
        None if is_enum => {}
        None => errors.push(format!("{path}: no `type`")),
    }
    for key in ["additionalProperties", "patternProperties"] {
        if let Some(v) = obj.get(key)
            && !v.is_boolean()
        {
            errors.push(format!("{path}: `{key}` is a map schema"));
        }
    }
    for key in ["anyOf", "allOf"] {
        if obj.contains_key(key) {
            errors.push(format!("{path}: `{key}` is not supported"));
        }
    }
    if !is_enum && let Some(alts) = obj.get("oneOf") {
        errors.push(format!("{path}: `oneOf` that is not an enum: {alts}"));
    }
}

/// `schema` with `"additionalProperties": false` on every object with
/// `properties`, so that validation also rejects fields the schema does not
/// declare (Foxglove would not know them).
fn strict(schema: &Value) -> Value {
    match schema {
        Value::Object(obj) => {
            let mut out = serde_json::Map::new();
            for (k, v) in obj {
                let v = match k.as_str() {
                    "properties" => Value::Object(
                        v.as_object()
                            .unwrap()
                            .iter()
                            .map(|(name, sub)| (name.clone(), strict(sub)))
                            .collect(),
                    ),
                    "items" => strict(v),
                    _ => v.clone(),
                };
                out.insert(k.clone(), v);
            }
            if obj.contains_key("properties") && !obj.contains_key("additionalProperties") {
                out.insert("additionalProperties".into(), Value::Bool(false));
            }
            Value::Object(out)
        }
        other => other.clone(),
    }
}

/// Checks every schema and message of the log at `path`; returns the file's
/// contents for further checks.
fn check_log(path: &Path) -> Mcap {
    let file = read_mcap(path);
    assert!(!file.schemas.is_empty(), "{}: no schemas", path.display());
    let mut errors = Vec::new();
    for (name, schema) in &file.schemas {
        assert_eq!(schema.encoding, "jsonschema", "{name}");
        let text = std::str::from_utf8(&schema.text).unwrap();
        let value: Value = serde_json::from_str(text)
            .unwrap_or_else(|e| panic!("{name}: schema is not JSON: {e}"));
        check_foxglove_rules(&value, name, &mut errors);
        if name.starts_with("foxglove.") {
            let official = official_schema(name)
                .unwrap_or_else(|| panic!("{name}: not a vendored official schema"));
            assert!(
                text == official,
                "{name}: the schema in {} is not the vendored official text",
                path.display()
            );
        } else {
            assert!(name.starts_with("motorskill."), "unexpected schema {name}");
            assert_eq!(value["title"], name.as_str(), "{name}: title");
        }
        assert!(
            !schema.messages.is_empty(),
            "{name}: a schema without messages"
        );
        let validator = jsonschema::validator_for(&value)
            .unwrap_or_else(|e| panic!("{name}: not a valid JSON schema: {e}"));
        let strict_validator = jsonschema::validator_for(&strict(&value)).unwrap();
        for (topic, data) in &schema.messages {
            let message: Value = serde_json::from_slice(data)
                .unwrap_or_else(|e| panic!("{topic}: message is not JSON: {e}"));
            let problems: Vec<String> = validator
                .iter_errors(&message)
                .chain(strict_validator.iter_errors(&message))
                .map(|e| format!("{} at {}", e, e.instance_path()))
                .collect();
            if !problems.is_empty() {
                errors.push(format!(
                    "{topic} ({name}): message {message} does not validate: {}",
                    problems.join("; ")
                ));
                break;
            }
        }
    }
    assert!(
        errors.is_empty(),
        "{}:\n{}",
        path.display(),
        errors.join("\n")
    );
    file
}

/// Checks the metadata record `config` of a log written by `command`.
fn check_run_metadata(file: &Mcap, command: &str) {
    let meta = &file.metadata["config"];
    for key in [
        "config",
        "version",
        "revision",
        "command_line",
        "start_time",
        "threads",
    ] {
        assert!(meta.contains_key(key), "metadata config lacks {key}");
    }
    let config: Value = serde_json::from_str(&meta["config"]).unwrap();
    assert_eq!(config["command"], command);
    assert_eq!(meta["version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(meta["revision"], motorskill_log::PROGRAM_REVISION);
    assert!(!meta["revision"].is_empty());
    let args: Vec<String> = serde_json::from_str(&meta["command_line"]).unwrap();
    assert!(args.len() >= 2, "{args:?}");
    assert_eq!(args[1], command, "{args:?}");
    assert!(
        args.iter().any(|a| a == "--log" || a == "--out"),
        "{args:?}"
    );
    assert!(
        is_rfc3339_utc(&meta["start_time"]),
        "{}",
        meta["start_time"]
    );
    assert!(meta["threads"].parse::<usize>().unwrap() >= 1);
}

/// Checks the metadata record `results` and returns the results.
fn check_results(file: &Mcap) -> Value {
    let results = file
        .metadata
        .get("results")
        .expect("a metadata record `results`");
    assert!(is_rfc3339_utc(&results["end_time"]), "{results:?}");
    serde_json::from_str(&results["results"]).unwrap()
}

/// `YYYY-MM-DDTHH:MM:SSZ`, plausibly dated.
fn is_rfc3339_utc(s: &str) -> bool {
    let b = s.as_bytes();
    let digits = |r: std::ops::Range<usize>| r.clone().all(|i| b[i].is_ascii_digit());
    b.len() == 20
        && digits(0..4)
        && b[4] == b'-'
        && digits(5..7)
        && b[7] == b'-'
        && digits(8..10)
        && b[10] == b'T'
        && digits(11..13)
        && b[13] == b':'
        && digits(14..16)
        && b[16] == b':'
        && digits(17..19)
        && b[19] == b'Z'
        && s[..4] >= *"2024"
}

fn topics_of(file: &Mcap, schema: &str) -> Vec<String> {
    file.schemas
        .get(schema)
        .map(|s| s.topics.clone())
        .unwrap_or_default()
}

#[test]
fn vendored_schemas_are_the_files_and_follow_foxglove_rules() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("src/log/foxglove/official");
    let names: Vec<&str> = official_schema_names().collect();
    for name in [
        "foxglove.FrameTransform",
        "foxglove.FrameTransforms",
        "foxglove.SceneUpdate",
        "foxglove.SceneEntity",
        "foxglove.JointState",
        "foxglove.JointStates",
        "foxglove.LinePrimitive",
    ] {
        assert!(names.contains(&name), "{name} not vendored");
    }
    let mut errors = Vec::new();
    for name in names {
        let file = dir.join(format!("{}.json", name.trim_start_matches("foxglove.")));
        let text = std::fs::read_to_string(&file).unwrap();
        assert_eq!(official_schema(name), Some(text.as_str()), "{name}");
        // As written by JSON.stringify(schema, null, 2) + "\n".
        let value: Value = serde_json::from_str(&text).unwrap();
        assert!(text.ends_with("}\n") && text.starts_with("{\n  \"title\": "));
        assert_eq!(
            value["$comment"],
            "Generated by https://github.com/foxglove/foxglove-sdk"
        );
        check_foxglove_rules(&value, name, &mut errors);
    }
    assert!(errors.is_empty(), "{}", errors.join("\n"));
    let readme = std::fs::read_to_string(dir.join("README.md")).unwrap();
    for needle in [
        "@foxglove/schemas",
        "2.1.0",
        "MIT License",
        "JSON.stringify",
    ] {
        assert!(readme.contains(needle), "README lacks {needle}");
    }
}

#[test]
fn checker_rejects_what_foxglove_rejects() {
    let mut errors = Vec::new();
    let bad = serde_json::json!({
        "type": "object",
        "properties": {
            "a": { "type": ["number", "null"] },
            "b": { "type": "object" },
            "c": { "type": "object", "properties": {}, "additionalProperties": { "type": "number" } },
            "d": { "type": "array", "items": { "description": "untyped" } }
        }
    });
    check_foxglove_rules(&bad, "bad", &mut errors);
    assert_eq!(errors.len(), 4, "{errors:?}");
}

#[test]
fn learn_log_follows_foxglove_rules() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("learn.mcap");
    let out = succeeds([
        "learn",
        "--rollouts",
        "60",
        "--log",
        log.to_str().unwrap(),
        "--json",
    ]);
    let file = check_log(&log);
    check_run_metadata(&file, "learn");
    let results = check_results(&file);
    let summary: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(results, summary, "results are the JSON summary");
    assert_eq!(results["interrupted"], false);
    assert!(topics_of(&file, "motorskill.IterationRecord").contains(&"/learning/iteration".into()));
    assert!(topics_of(&file, "motorskill.TrajectoryPoint").contains(&"/trajectory".into()));
    let contents = read_log(&log).unwrap();
    assert_eq!(contents.results, summary);
    assert_eq!(contents.config["command"], "learn");
    assert_eq!(
        contents.metadata["config"]["revision"],
        motorskill_log::PROGRAM_REVISION
    );
}

#[test]
fn compare_log_follows_foxglove_rules() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("out");
    let mut args = SMALL_COMPARE.to_vec();
    args.extend(["--out", out_dir.to_str().unwrap()]);
    succeeds(args);
    let log = out_dir.join("compare.mcap");
    let file = check_log(&log);
    check_run_metadata(&file, "compare");
    assert!(file.schemas.contains_key("motorskill.IterationRecord"));
    assert!(file.schemas.contains_key("motorskill.TrajectoryPoint"));
    let contents = read_log(&log).unwrap();
    assert_eq!(contents.config["command"], "compare");
    let results = check_results(&file);
    assert_eq!(contents.results, results);
    assert!(results["eval_rollouts"].as_u64().unwrap() > 0);
    let csv = std::fs::read_to_string(out_dir.join("results.csv")).unwrap();
    assert_eq!(results["results_csv"], csv.as_str());
}

#[test]
fn tball_log_follows_foxglove_rules() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("tball.mcap");
    let out = succeeds([
        "tball",
        "--rollouts",
        "15",
        "--batch",
        "15",
        "--log",
        log.to_str().unwrap(),
        "--json",
    ]);
    let file = check_log(&log);
    check_run_metadata(&file, "tball");
    let results = check_results(&file);
    let summary: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(results, summary, "results are the JSON summary");
    for schema in ["foxglove.FrameTransforms", "foxglove.SceneUpdate"] {
        assert!(file.schemas.contains_key(schema), "no {schema} channel");
    }
    // The T-ball measurements travel as declared extras.
    let iterations = &file.schemas["motorskill.IterationRecord"];
    let (_, first) = &iterations.messages[0];
    let first: Value = serde_json::from_slice(first).unwrap();
    for name in ["distance", "hit", "tracking_rms"] {
        assert!(
            first["extras"][name].is_number(),
            "extras lack {name}: {first}"
        );
    }
    let contents = read_log(&log).unwrap();
    let run = contents.main_run().unwrap();
    assert!(run.iterations[0].extras["distance"].is_finite());
    assert!(run.iterations[0].gap.is_nan(), "no optimum: gap left out");
}

#[cfg(unix)]
#[test]
fn interrupted_learn_log_follows_foxglove_rules() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("interrupted.mcap");
    let out = interrupted_after(
        &[
            "learn",
            "--rollouts",
            "100000000",
            "--log",
            log.to_str().unwrap(),
            "--json",
        ],
        1000,
    );
    assert_eq!(
        out.status.code(),
        Some(130),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let file = check_log(&log);
    check_run_metadata(&file, "learn");
    let results = check_results(&file);
    assert_eq!(results["interrupted"], true);
    let summary: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(results, summary);
    let contents = read_log(&log).unwrap();
    assert_eq!(
        contents.main_run().unwrap().iterations.len() as u64,
        summary["iterations"].as_u64().unwrap() + 1
    );
}
