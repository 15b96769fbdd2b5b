//! Property-based fuzzing of every parser of outside input (issue 13,
//! item 7): the TOML settings, the batch JSON of `estimate`, the URDF
//! pre-scan and the MCAP input of `plot`. Each target runs a fixed number
//! of cases on small inputs, so the whole file takes seconds in CI;
//! `MOTORSKILL_FUZZ_CASES=N` runs N cases per target for a longer session.
//! The property is always the same: no panic, and an error is one line of
//! bounded length. The cases are drawn from a fixed seed, so CI sees the same
//! inputs on every run; `MOTORSKILL_FUZZ_SEED=N` draws another set.

use std::io::Write as _;

use motorskill_cli::settings::LearnSettings;
use motorskill_cli::urdf_guard::nesting_depth;
use motorskill_estimators::batch_file::{BatchFile, parse_batch_file};
use motorskill_estimators::{EstimatorKind, GradientEstimator, Regularization};
use motorskill_log::{IterationRecord, RunLog, TrajectoryRecord, read_log};
use proptest::prelude::*;

fn cases(default: u32) -> ProptestConfig {
    let n = std::env::var("MOTORSKILL_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default);
    let seed = std::env::var("MOTORSKILL_FUZZ_SEED")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(2008);
    ProptestConfig {
        cases: n,
        failure_persistence: None,
        rng_seed: proptest::test_runner::RngSeed::Fixed(seed),
        ..ProptestConfig::default()
    }
}

#[track_caller]
fn one_bounded_line(err: &anyhow::Error) {
    let line = motorskill_io::error_line(err);
    assert!(!line.contains('\n'), "{line:?}");
    assert!(line.len() < 4000, "{} bytes", line.len());
}

const KEYS: &[&str] = &[
    "policy",
    "task",
    "estimator",
    "batch",
    "rollouts",
    "sigma",
    "rho",
    "step",
    "step_size",
    "seed",
    "pegasus",
    "fd_delta",
    "ridge",
    "tv_segments",
    "threads",
    "bogus",
];

fn toml_value() -> impl Strategy<Value = String> {
    prop_oneof![
        any::<i64>().prop_map(|v| v.to_string()),
        any::<u64>().prop_map(|v| v.to_string()),
        any::<f64>().prop_map(|v| format!("{v:?}")),
        Just("nan".to_string()),
        Just("inf".to_string()),
        Just("-inf".to_string()),
        "[a-z-]{0,12}".prop_map(|s| format!("\"{s}\"")),
        Just("true".to_string()),
        Just("[1, 2]".to_string()),
        Just("{ a = 1 }".to_string()),
        "\\PC{0,20}",
    ]
}

fn toml_text() -> impl Strategy<Value = String> {
    prop_oneof![
        // Lines of known (and unknown) keys with any kind of value.
        proptest::collection::vec((proptest::sample::select(KEYS), toml_value()), 0..8).prop_map(
            |lines| {
                lines
                    .iter()
                    .map(|(k, v)| format!("{k} = {v}\n"))
                    .collect::<String>()
            }
        ),
        // Anything at all.
        "\\PC{0,200}",
        proptest::collection::vec(any::<u8>(), 0..200)
            .prop_map(|b| String::from_utf8_lossy(&b).into_owned()),
    ]
}

proptest! {
    #![proptest_config(cases(256))]

    #[test]
    fn toml_settings_never_panic(text in toml_text()) {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("c.toml");
        std::fs::File::create(&path).unwrap().write_all(text.as_bytes()).unwrap();
        match LearnSettings::from_toml_file(&path) {
            Ok(s) => {
                // What parses must resolve or fail in one line too.
                if let Err(e) = s.resolve() {
                    one_bounded_line(&e);
                }
            }
            Err(e) => one_bounded_line(&e),
        }
    }
}

fn number() -> impl Strategy<Value = String> {
    prop_oneof![
        (-10.0f64..10.0).prop_map(|v| format!("{v}")),
        Just("1e308".to_string()),
        Just("-1e308".to_string()),
        Just("1e-320".to_string()),
        Just("0".to_string()),
        Just("null".to_string()),
        Just("\"x\"".to_string()),
    ]
}

fn rollout_json() -> impl Strategy<Value = String> {
    (1usize..4, 1usize..5).prop_flat_map(|(k, s)| {
        (
            proptest::collection::vec(proptest::collection::vec(number(), k..=k), s..=s),
            proptest::collection::vec(number(), s..=s + 1),
        )
            .prop_map(|(scores, rewards)| {
                let rows: Vec<String> = scores
                    .iter()
                    .map(|r| format!("[{}]", r.join(",")))
                    .collect();
                format!(
                    "{{\"scores\": [{}], \"rewards\": [{}]}}",
                    rows.join(","),
                    rewards.join(",")
                )
            })
    })
}

fn batch_json() -> impl Strategy<Value = String> {
    prop_oneof![
        proptest::collection::vec(rollout_json(), 0..6)
            .prop_map(|r| format!("{{\"rollouts\": [{}]}}", r.join(","))),
        (
            proptest::collection::vec(proptest::collection::vec(number(), 2..=2), 0..5),
            proptest::collection::vec(number(), 0..5)
        )
            .prop_map(|(p, r)| {
                let rows: Vec<String> = p.iter().map(|x| format!("[{}]", x.join(","))).collect();
                format!(
                    "{{\"perturbations\": [{}], \"returns\": [{}]}}",
                    rows.join(","),
                    r.join(",")
                )
            }),
        "\\PC{0,100}",
        Just("{\"rollouts\": [".repeat(50)),
    ]
}

proptest! {
    #![proptest_config(cases(256))]

    #[test]
    fn batch_json_never_panics(json in batch_json()) {
        match parse_batch_file(&json) {
            Ok(BatchFile::Rollouts(batch)) => {
                for kind in [
                    EstimatorKind::Reinforce,
                    EstimatorKind::Gpomdp,
                    EstimatorKind::Enac,
                    EstimatorKind::EnacTv,
                ] {
                    for reg in [Regularization::None, Regularization::Tikhonov { lambda: 1e-3 }] {
                        let _ = kind.build_with(reg).estimate(&batch);
                    }
                }
            }
            Ok(BatchFile::Perturbations(p)) => {
                let _ = motorskill_estimators::FiniteDifference::new()
                    .estimate_fd(&p.perturbations, &p.returns);
            }
            Err(e) => one_bounded_line(&anyhow::Error::new(e)),
        }
    }
}

/// Well-formed element trees of known depth, with the XML constructs the
/// scan skips.
fn tree(depth: usize) -> BoxedStrategy<String> {
    let leaf = prop_oneof![
        Just(String::new()),
        Just("<e/>".to_string()),
        Just("<!-- <x><y> -->".to_string()),
        Just("<![CDATA[<a><b>]]>".to_string()),
        Just("<?pi <a> ?>".to_string()),
        Just("text &amp; more".to_string()),
    ];
    if depth == 0 {
        return leaf.boxed();
    }
    (
        leaf,
        tree(depth - 1),
        "[a-z]{1,3}",
        prop_oneof![Just(""), Just(" a=\"x>y\""), Just(" b='<'")],
    )
        .prop_map(|(l, inner, name, attr)| format!("<{name}{attr}>{l}{inner}</{name}>"))
        .boxed()
}

proptest! {
    #![proptest_config(cases(256))]

    #[test]
    fn urdf_pre_scan_counts_well_formed_depth(d in 0usize..12) {
        let strat = tree(d);
        let mut runner = proptest::test_runner::TestRunner::deterministic();
        let text = strat.new_tree(&mut runner).unwrap().current();
        prop_assert_eq!(nesting_depth(&text, 100), d);
    }

    #[test]
    fn urdf_pre_scan_never_panics(bytes in proptest::collection::vec(
        proptest::sample::select(b"<>/!-?[]\"'a= \n".to_vec()), 0..400)) {
        let text = String::from_utf8(bytes).unwrap();
        let depth = nesting_depth(&text, 64);
        prop_assert!(depth <= text.matches('<').count());
        let _ = motorskill_cli::urdf_guard::check_urdf_text(&text, "fuzz.urdf");
    }
}

/// A small valid log to mutate.
fn sample_log() -> Vec<u8> {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("s.mcap");
    let mut log = RunLog::create(&path, &serde_json::json!({"command": "learn"}), "fuzz").unwrap();
    for i in 0..3u64 {
        log.log_iteration(&IterationRecord {
            iteration: i,
            rollouts: 15 * i,
            steps: 201,
            noise_free_return: -1.0,
            gap: 0.5,
            gradient_norm: 0.1,
            step_size: 0.1,
            theta: vec![0.0; 3],
            extras: Default::default(),
        })
        .unwrap();
        log.log_rollout_returns(i, &[-1.0, -2.0]).unwrap();
    }
    log.log_trajectory(&TrajectoryRecord {
        t: vec![0.0, 0.01],
        q: vec![0.0; 2],
        qd: vec![0.0; 2],
        qdd: vec![0.0; 2],
    })
    .unwrap();
    log.finish().unwrap();
    std::fs::read(&path).unwrap()
}

#[derive(Debug, Clone)]
enum Mutation {
    Flip(usize, u8),
    Truncate(usize),
    Splice(usize, Vec<u8>),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Mutation::Flip(i, b)),
        any::<usize>().prop_map(Mutation::Truncate),
        (
            any::<usize>(),
            proptest::collection::vec(any::<u8>(), 1..16)
        )
            .prop_map(|(i, b)| Mutation::Splice(i, b)),
    ]
}

proptest! {
    #![proptest_config(cases(128))]

    #[test]
    fn mcap_input_of_plot_never_panics(muts in proptest::collection::vec(mutation(), 0..4)) {
        let mut bytes = sample_log();
        for m in muts {
            let n = bytes.len().max(1);
            match m {
                Mutation::Flip(i, b) => {
                    if !bytes.is_empty() {
                        bytes[i % n] ^= b;
                    }
                }
                Mutation::Truncate(i) => bytes.truncate(i % n),
                Mutation::Splice(i, b) => {
                    let at = i % n;
                    bytes.splice(at..at, b);
                }
            }
        }
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("m.mcap");
        std::fs::write(&path, &bytes).unwrap();
        match read_log(&path) {
            Ok(contents) => {
                let out = dir.path().join("figs");
                std::fs::create_dir(&out).unwrap();
                if let Err(e) = motorskill_plot::figures_from_log(&contents, &out) {
                    one_bounded_line(&e);
                }
            }
            Err(e) => one_bounded_line(&anyhow::Error::new(e)),
        }
    }
}

/// The byte offsets of the top-level records of an MCAP file: (opcode,
/// start of the record's content, content length).
fn records(bytes: &[u8]) -> Vec<(u8, usize, usize)> {
    let mut out = Vec::new();
    let mut at = 8;
    while at + 9 <= bytes.len() {
        let op = bytes[at];
        let len = u64::from_le_bytes(bytes[at + 1..at + 9].try_into().unwrap()) as usize;
        out.push((op, at + 9, len));
        at += 9 + len;
    }
    out
}

fn read_error_of(bytes: &[u8]) -> String {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("m.mcap");
    std::fs::write(&path, bytes).unwrap();
    let err = read_log(&path).expect_err("a corrupt log must not read");
    let err = anyhow::Error::new(err);
    one_bounded_line(&err);
    motorskill_io::error_line(&err)
}

/// Found by the fuzzer in CI: a chunk header claiming 7·10¹⁸ uncompressed
/// bytes made mcap's reader allocate them and abort.
#[test]
fn a_chunk_claiming_a_huge_uncompressed_size_is_an_error() {
    let mut bytes = sample_log();
    let (_, content, _) = *records(&bytes)
        .iter()
        .find(|r| r.0 == 0x06)
        .expect("the sample log has a chunk");
    // Chunk: message start time, end time (u64 each), uncompressed size.
    bytes[content + 16..content + 24].copy_from_slice(&7_795_449_688_072_650_780u64.to_le_bytes());
    let line = read_error_of(&bytes);
    assert!(line.contains("m.mcap"), "{line}");
}

/// A record inside a chunk claiming 2⁶² bytes, the chunk stored plain and
/// zstd-compressed (found by the fuzzer in CI: a flipped byte shifted the
/// records of a compressed chunk, a length was read from text, and mcap's
/// reader allocated 7·10¹⁸ bytes and aborted).
#[test]
fn a_record_in_a_chunk_claiming_a_huge_length_is_an_error() {
    let mut buf = std::io::Cursor::new(Vec::new());
    let mut writer = mcap::WriteOptions::new()
        .compression(None)
        .create(&mut buf)
        .unwrap();
    let channel = writer
        .add_channel(0, "/a", "json", &Default::default())
        .unwrap();
    writer
        .write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: channel,
                sequence: 0,
                log_time: 0,
                publish_time: 0,
            },
            b"{}",
        )
        .unwrap();
    writer.finish().unwrap();
    drop(writer);
    let mut bytes = buf.into_inner();
    let (_, content, len) = *records(&bytes)
        .iter()
        .find(|r| r.0 == 0x06)
        .expect("a chunk");
    // After the three u64s, the CRC (u32), the compression string (u32
    // length 0) and the records' length (u64): the first record, its opcode
    // and then its length.
    let first = content + 24 + 4 + 4 + 8;
    bytes[first + 1..first + 9].copy_from_slice(&(1u64 << 62).to_le_bytes());
    read_error_of(&bytes);

    // The same records in a zstd chunk (CRC 0: not checked).
    let plain = &bytes[first..content + len];
    let packed = zstd::encode_all(plain, 3).unwrap();
    let mut chunk = bytes[content..content + 16].to_vec();
    chunk.extend_from_slice(&(plain.len() as u64).to_le_bytes());
    chunk.extend_from_slice(&0u32.to_le_bytes());
    chunk.extend_from_slice(&4u32.to_le_bytes());
    chunk.extend_from_slice(b"zstd");
    chunk.extend_from_slice(&(packed.len() as u64).to_le_bytes());
    chunk.extend_from_slice(&packed);
    let mut zipped = bytes[..content - 9].to_vec();
    zipped.push(0x06);
    zipped.extend_from_slice(&(chunk.len() as u64).to_le_bytes());
    zipped.extend_from_slice(&chunk);
    zipped.extend_from_slice(&bytes[content + len..]);
    read_error_of(&zipped);
}
