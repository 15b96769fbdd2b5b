//! The task file and the demonstration of `motorskill skill` (docs/skill.md):
//! good files round-trip, every bad input is one line naming the file, the
//! line and the key.

use std::path::{Path, PathBuf};

use motorskill_estimators::learn::MethodKind;
use motorskill_experiments::skill::demo::{self, DemoKind};
use motorskill_experiments::skill::task::{
    DemoSource, Geometry, ObjectiveKind, ObjectiveSpec, TaskFile,
};
use tempfile::TempDir;

/// The example of docs/skill.md, as written there.
const EXAMPLE: &str = r#"[robot]
urdf = "robots/some_arm.urdf"   # any URDF; the chain base -> tool is controlled
tool = "tool0"                   # the link whose point the objectives use
tool_point = [0.0, 0.0, 0.05]    # in the tool link's frame (default: its origin)
# base = "base_link"             # default: the URDF's root

[demo]
csv = "demo.csv"                 # header t then joint names; or `keyframes` + `times`

[[objective]]
kind = "reach"                   # the tool point at target at time `at` (default: the end)
target = [0.45, 0.20, 0.40]      # metres, in the base frame
weight = 1000.0

[learn]
method = "pibb"
rollouts = 500
seed = 0
"#;

/// A minimal good file, the line numbers of which the tests below rely on.
const MINIMAL: &str = r#"[robot]
urdf = "arm.urdf"
tool = "tool0"

[demo]
csv = "demo.csv"

[[objective]]
kind = "reach"
target = [0.4, 0.0, 0.3]
weight = 10.0
"#;

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    if let Some(parent) = path.parent() {
        std::fs::create_dir_all(parent).unwrap();
    }
    std::fs::write(&path, text).unwrap();
    path
}

/// Loads `text` as `task.toml` in a fresh folder: the error line and the path.
fn load_err(text: &str) -> (String, PathBuf) {
    let dir = TempDir::new().unwrap();
    let path = write(dir.path(), "task.toml", text);
    let e = TaskFile::load(&path).expect_err("the file should be rejected");
    let line = e.to_string();
    assert!(!line.contains('\n'), "not one line: {line:?}");
    (line, path)
}

fn assert_err(text: &str, expected_after_file: &str) {
    let (line, path) = load_err(text);
    assert_eq!(line, format!("{}: {expected_after_file}", path.display()));
}

fn assert_err_starts(text: &str, expected_after_file: &str) {
    let (line, path) = load_err(text);
    let want = format!("{}: {expected_after_file}", path.display());
    assert!(
        line.starts_with(&want),
        "{line}\n  does not start with\n{want}"
    );
}

/// Loads `text` as `task.toml` in a fresh folder (kept alive by the returned dir).
fn load_ok(text: &str) -> (TaskFile, TempDir) {
    let dir = TempDir::new().unwrap();
    let path = write(dir.path(), "task.toml", text);
    let task = TaskFile::load(&path).unwrap_or_else(|e| panic!("{e}"));
    (task, dir)
}

// --- good files ---------------------------------------------------------

#[test]
fn the_example_parses_as_written() {
    let (task, dir) = load_ok(EXAMPLE);
    assert_eq!(task.robot.urdf, dir.path().join("robots/some_arm.urdf"));
    assert_eq!(task.robot.tool, "tool0");
    assert_eq!(task.robot.tool_point, [0.0, 0.0, 0.05]);
    assert_eq!(task.robot.base, None);
    assert_eq!(task.robot.tool_shape, None);
    assert_eq!(task.demo, DemoSource::Csv(dir.path().join("demo.csv")));
    assert_eq!(
        task.objectives,
        vec![ObjectiveSpec::Reach {
            target: [0.45, 0.20, 0.40],
            at: None,
            tolerance: 0.0,
            weight: 1000.0
        }]
    );
    assert_eq!(task.learn.method, MethodKind::Pibb);
    assert_eq!(task.learn.rollouts, 500);
    assert_eq!(task.learn.seed, 0);
    assert_eq!(task.learn.seeds, 1);
    assert_eq!(task.learn.basis, 10);
    assert_eq!(task.learn.sigma, None);
    assert!(task.learn_goals(), "a reach learns the goals by default");
    assert_eq!(task.sim.policy_dt, 0.01);
    assert_eq!(task.sim.physics_dt, 0.0025);
    assert_eq!(task.sim.substeps(), 4);
    assert_eq!(task.sim.gravity, 9.81);
    assert_eq!(task.sim.duration, None);
    assert_eq!(task.sim.omega, 20.0);
    assert_eq!(task.sim.zeta, 1.0);
    assert_eq!(task.sim.damping, 0.0);
    // Parse from text gives the same.
    let again = TaskFile::parse(EXAMPLE, &dir.path().join("task.toml")).unwrap();
    assert_eq!(again, task);
}

#[test]
fn a_full_file_round_trips_every_key() {
    let text = r#"
[robot]
urdf = "/abs/arm.urdf"
tool = "bat_link"
tool_point = [0.0, 0.0, 0.5]
base = "base_link"
[robot.tool_shape]
kind = "cylinder"
radius = 0.03
length = 0.5
origin = [0.0, 0.0, 0.25]
rpy = [0.0, 0.1, 0.0]

[demo]
keyframes = [[0.0, 0.1], [0.5, 0.4], [1.0, 0.0]]
times = [0.0, 1.2, 2.0]
joints = ["shoulder", "elbow"]

[[objective]]
kind = "via"
target = [0.3, 0.1, 0.4]
at = 0.8
tolerance = 0.02

[[objective]]
kind = "hit"
ball = [0.6, 0.0, 0.3]
ball_radius = 0.04
ball_mass = 0.2
direction = [2.0, 0.0, 0.0]
target = [5.0, 0.0, 0.0]
weight = 3

[[objective]]
kind = "acceleration"
weight = 1e-3

[[objective]]
kind = "effort"

[[objective]]
kind = "jerk"
weight = 0.0

[learn]
method = "enac"
rollouts = 2000
seed = 7
seeds = 5
goals = false
sigma = 2.0
basis = 12

[sim]
policy_dt = 0.02
physics_dt = 0.001
gravity = 0.0
duration = 2.5
omega = 30.0
zeta = 0.7
damping = 0.1
"#;
    let (task, _dir) = load_ok(text);
    assert_eq!(task.robot.urdf, PathBuf::from("/abs/arm.urdf"));
    assert_eq!(task.robot.base.as_deref(), Some("base_link"));
    let shape = task.robot.tool_shape.as_ref().unwrap();
    assert_eq!(
        shape.geometry,
        Geometry::Cylinder {
            radius: 0.03,
            length: 0.5
        }
    );
    assert_eq!(shape.origin, [0.0, 0.0, 0.25]);
    assert_eq!(shape.rpy, [0.0, 0.1, 0.0]);
    assert_eq!(
        task.demo,
        DemoSource::Keyframes {
            times: vec![0.0, 1.2, 2.0],
            keyframes: vec![vec![0.0, 0.1], vec![0.5, 0.4], vec![1.0, 0.0]],
            joints: Some(vec!["shoulder".into(), "elbow".into()]),
        }
    );
    let kinds: Vec<_> = task.objectives.iter().map(ObjectiveSpec::kind).collect();
    assert_eq!(
        kinds,
        [
            ObjectiveKind::Via,
            ObjectiveKind::Hit,
            ObjectiveKind::Acceleration,
            ObjectiveKind::Effort,
            ObjectiveKind::Jerk
        ]
    );
    assert_eq!(
        task.objectives[0],
        ObjectiveSpec::Via {
            target: [0.3, 0.1, 0.4],
            at: 0.8,
            tolerance: 0.02,
            weight: 1.0
        }
    );
    assert_eq!(
        task.objectives[1],
        ObjectiveSpec::Hit {
            ball: [0.6, 0.0, 0.3],
            ball_radius: 0.04,
            ball_mass: 0.2,
            direction: [1.0, 0.0, 0.0],
            target: Some([5.0, 0.0, 0.0]),
            weight: 3.0
        }
    );
    assert_eq!(task.objectives[2].weight(), 1e-3);
    assert_eq!(task.objectives[3].weight(), 1.0);
    assert_eq!(task.learn.method, "enac".parse::<MethodKind>().unwrap());
    assert_eq!(
        (task.learn.rollouts, task.learn.seed, task.learn.seeds),
        (2000, 7, 5)
    );
    assert_eq!(task.learn.goals, Some(false));
    assert!(!task.learn_goals());
    assert_eq!(task.learn.sigma, Some(2.0));
    assert_eq!(task.learn.basis, 12);
    assert_eq!(task.sim.substeps(), 20);
    assert_eq!(task.sim.duration, Some(2.5));
    assert_eq!(
        (
            task.sim.gravity,
            task.sim.omega,
            task.sim.zeta,
            task.sim.damping
        ),
        (0.0, 30.0, 0.7, 0.1)
    );
}

#[test]
fn goals_default_to_off_without_reach_or_via() {
    let text = MINIMAL.replace(
        "kind = \"reach\"\ntarget = [0.4, 0.0, 0.3]\n",
        "kind = \"jerk\"\n",
    );
    let (task, _dir) = load_ok(&text);
    assert!(!task.learn_goals());
}

#[test]
fn relative_paths_resolve_against_the_task_files_folder_not_the_cwd() {
    let dir = TempDir::new().unwrap();
    let path = write(&dir.path().join("tasks/sub"), "t.toml", EXAMPLE);
    let task = TaskFile::load(&path).unwrap();
    let folder = dir.path().join("tasks/sub");
    assert_eq!(task.robot.urdf, folder.join("robots/some_arm.urdf"));
    assert_eq!(task.demo, DemoSource::Csv(folder.join("demo.csv")));
    // A bare file name resolves against an empty folder: stays relative.
    let bare = TaskFile::parse(EXAMPLE, Path::new("t.toml")).unwrap();
    assert_eq!(bare.robot.urdf, PathBuf::from("robots/some_arm.urdf"));
    let rel = TaskFile::parse(EXAMPLE, Path::new("tasks/t.toml")).unwrap();
    assert_eq!(rel.robot.urdf, PathBuf::from("tasks/robots/some_arm.urdf"));
}

// --- bad task files -------------------------------------------------------

#[test]
fn unknown_nested_key_names_line_and_key() {
    let text = MINIMAL.replace("tool = \"tool0\"\n", "tool = \"tool0\"\ntol = 1\n");
    assert_err_starts(
        &text,
        "line 4: `robot.tol`: unknown field `tol`, expected one of `urdf`, `tool`, ",
    );
}

#[test]
fn unknown_top_level_key_names_line_and_key() {
    let text = format!("rolouts = 5\n{MINIMAL}");
    assert_err_starts(
        &text,
        "line 1: `rolouts`: unknown field `rolouts`, expected one of ",
    );
    let text = format!("{MINIMAL}\n[learning]\nseed = 1\n");
    assert_err_starts(&text, "line 13: `learning`: unknown field `learning`");
}

#[test]
fn wrong_type_names_line_and_key() {
    let text = format!("{MINIMAL}\n[learn]\nrollouts = \"many\"\n");
    assert_err(
        &text,
        "line 14: `learn.rollouts`: invalid type: string \"many\", expected u64",
    );
    let text = MINIMAL.replace("weight = 10.0", "weight = \"x\"");
    assert_err(
        &text,
        "line 11: `objective[0].weight`: invalid type: string \"x\", expected f64",
    );
}

#[test]
fn missing_required_key_names_the_key() {
    let text = MINIMAL.replace("tool = \"tool0\"\n", "");
    assert_err(&text, "line 1: `robot.tool`: missing field `tool`");
    let text = MINIMAL.replace("[[objective]]\nkind = \"reach\"\n", "[[objective]]\n");
    assert_err(&text, "line 8: `objective[0].kind`: missing field `kind`");
    let text = MINIMAL.replace("[robot]\nurdf = \"arm.urdf\"\ntool = \"tool0\"\n", "");
    assert_err(&text, "`robot`: missing field `robot`");
}

#[test]
fn a_key_of_another_kind_is_named() {
    let text = MINIMAL.replace("weight = 10.0", "weight = 10.0\nball = [1.0, 0.0, 0.0]");
    assert_err(
        &text,
        "line 12: `objective[0].ball`: a reach objective has no `ball` (it takes `target`, `at`, `tolerance`, `weight`)",
    );
    let text = MINIMAL.replace("kind = \"reach\"", "kind = \"acceleration\"");
    assert_err(
        &text,
        "line 10: `objective[0].target`: a acceleration objective has no `target` (it takes `weight`)",
    );
}

#[test]
fn a_missing_key_of_a_kind_is_named() {
    let text = MINIMAL.replace("kind = \"reach\"", "kind = \"via\"");
    assert_err(
        &text,
        "line 8: `objective[0].at`: missing field `at` (a via needs it)",
    );
    let text = MINIMAL.replace(
        "kind = \"reach\"\ntarget = [0.4, 0.0, 0.3]",
        "kind = \"hit\"",
    );
    assert_err(
        &text,
        "line 8: `objective[0].ball`: missing field `ball` (a hit needs it)",
    );
}

#[test]
fn hit_needs_a_tool_shape_and_a_horizontal_direction() {
    let text = MINIMAL.replace(
        "kind = \"reach\"\ntarget = [0.4, 0.0, 0.3]",
        "kind = \"hit\"\nball = [0.6, 0.0, 0.3]",
    );
    assert_err(
        &text,
        "line 9: `objective[0].kind`: a `hit` objective needs the tool's contact shape `[robot.tool_shape]`",
    );
    let text = text.replace(
        "tool = \"tool0\"\n",
        "tool = \"tool0\"\ntool_shape = { kind = \"sphere\", radius = 0.05 }\n",
    ) + "direction = [0.0, 0.0, 1.0]\n";
    assert_err_starts(
        &text,
        "line 13: `objective[0].direction`: [0.0, 0.0, 1.0] is (nearly) vertical",
    );
    let text = text.replace("direction = [0.0, 0.0, 1.0]", "direction = [0.0, 0.0, 0.0]");
    assert_err(
        &text,
        "line 13: `objective[0].direction`: the direction is zero",
    );
}

#[test]
fn tool_shape_keys_follow_its_kind() {
    let text = MINIMAL.replace(
        "tool = \"tool0\"\n",
        "tool = \"tool0\"\n[robot.tool_shape]\nkind = \"box\"\nradius = 0.1\n",
    );
    assert_err(
        &text,
        "line 6: `robot.tool_shape.radius`: a box has no `radius` (a box takes `size`, `origin`, `rpy`)",
    );
    let text = text.replace("radius = 0.1", "size = [0.1, -1.0, 0.1]");
    assert_err(
        &text,
        "line 6: `robot.tool_shape.size`: -1 is not a finite number > 0",
    );
    let text = text.replace("size = [0.1, -1.0, 0.1]", "");
    assert_err(
        &text,
        "line 4: `robot.tool_shape.size`: missing field `size` (a box needs it)",
    );
}

#[test]
fn unknown_kind_lists_the_kinds() {
    let text = MINIMAL.replace("kind = \"reach\"", "kind = \"hop\"");
    assert_err(
        &text,
        "line 9: `objective[0].kind`: unknown variant `hop`, expected one of `reach`, `via`, `hit`, `acceleration`, `effort`, `jerk`",
    );
}

#[test]
fn bad_method_name_lists_the_methods() {
    let text = format!("{MINIMAL}\n[learn]\nmethod = \"pibbb\"\n");
    assert_err(
        &text,
        &format!(
            "line 14: `learn.method`: unknown method `pibbb` (expected one of {})",
            motorskill_estimators::learn::method_names()
        ),
    );
}

#[test]
fn both_csv_and_keyframes_is_an_error() {
    let text = MINIMAL.replace(
        "csv = \"demo.csv\"",
        "csv = \"demo.csv\"\nkeyframes = [[0.0], [1.0]]\ntimes = [0.0, 1.0]",
    );
    assert_err(
        &text,
        "line 7: `demo.keyframes`: give either `csv` or `keyframes` with `times`, not both",
    );
}

#[test]
fn neither_csv_nor_keyframes_is_an_error() {
    let text = MINIMAL.replace("csv = \"demo.csv\"", "");
    assert_err(
        &text,
        "line 5: `demo`: give the demonstration: `csv = \"FILE.csv\"`, or `keyframes` with `times`",
    );
    let text = MINIMAL.replace("csv = \"demo.csv\"", "keyframes = [[0.0], [1.0]]");
    assert_err(
        &text,
        "line 5: `demo.times`: missing field `times` (one time per keyframe)",
    );
}

#[test]
fn unsorted_keyframe_times_name_the_element() {
    let text = MINIMAL.replace(
        "csv = \"demo.csv\"",
        "keyframes = [[0.0], [1.0], [2.0]]\ntimes = [0.0,\n  1.0,\n  0.5]",
    );
    assert_err(
        &text,
        "line 9: `demo.times[2]`: 0.5 is not after the previous time 1 (times must increase strictly)",
    );
    let text = MINIMAL.replace(
        "csv = \"demo.csv\"",
        "keyframes = [[0.0], [1.0]]\ntimes = [0.5, 1.0]",
    );
    assert_err(
        &text,
        "line 7: `demo.times[0]`: the first time is 0.5, not 0",
    );
    let text = MINIMAL.replace(
        "csv = \"demo.csv\"",
        "keyframes = [[0.0, 1.0], [1.0]]\ntimes = [0.0, 1.0]",
    );
    assert_err(
        &text,
        "line 6: `demo.keyframes[1]`: 1 positions, the first keyframe has 2",
    );
}

#[test]
fn semantic_checks_name_key_and_line() {
    let text = MINIMAL.replace("weight = 10.0", "weight = -1.0");
    assert_err(
        &text,
        "line 11: `objective[0].weight`: -1 is not a finite number >= 0",
    );
    let text = MINIMAL.replace("target = [0.4, 0.0, 0.3]", "target = [0.4, nan, 0.3]");
    assert_err(
        &text,
        "line 10: `objective[0].target`: [0.4, NaN, 0.3] is not finite",
    );
    let text = format!("{MINIMAL}\n[sim]\npolicy_dt = 0.01\nphysics_dt = 0.003\n");
    assert_err(
        &text,
        "line 14: `sim.policy_dt`: 0.01 is not an integer multiple of physics_dt = 0.003",
    );
    let text = format!("{MINIMAL}\n[learn]\nrollouts = 0\n");
    assert_err(&text, "line 14: `learn.rollouts`: 0 is not in 1..=10000000");
    let text = format!("{MINIMAL}\n[learn]\nbasis = 1\n");
    assert_err(&text, "line 14: `learn.basis`: 1 is not in 2..=100");
    let text = MINIMAL.replace(
        "[[objective]]\nkind = \"reach\"\ntarget = [0.4, 0.0, 0.3]\nweight = 10.0\n",
        "",
    );
    let text = format!("objective = []\n{text}");
    assert_err(
        &text,
        "line 1: `objective`: at least one `[[objective]]` is needed",
    );
}

#[test]
fn syntax_errors_are_one_line_with_the_line() {
    let text = MINIMAL.replace("tool = \"tool0\"", "tool = \"tool0");
    let (line, path) = load_err(&text);
    assert_err(&text, "line 3: invalid basic string, expected `\"`");
    assert_err("[robot\n", "line 1: unclosed table, expected `]`");
    assert_err("a = 1\na = 2\n", "line 2: duplicate key");
    assert_err(
        "[robot]\nurdf = 1\n",
        "line 2: `robot.urdf`: invalid type: integer `1`, expected path string",
    );
    assert_err(
        "[robot]\ntool_point = [0.0]\n",
        "line 2: `robot.tool_point`: invalid length 1, expected an array of length 3",
    );
    assert!(
        line.starts_with(&format!("{}: line 3: ", path.display())),
        "{line}"
    );
}

#[test]
fn error_at_names_the_key_and_its_line() {
    let (task, _dir) = load_ok(MINIMAL);
    let e = task.error_at("robot.tool", "no link `tool0` in the URDF\n(links: a, b)");
    assert_eq!(
        e.to_string(),
        format!(
            "{}: line 3: `robot.tool`: no link `tool0` in the URDF (links: a, b)",
            task.path.display()
        )
    );
    let e = task.error_at("objective[0].target", "out of reach");
    assert_eq!(e.line, Some(10));
    // A key the file does not have: the line of its table.
    assert_eq!(task.error_at("robot.base", "x").line, Some(1));
    assert_eq!(task.error_at("sim.duration", "x").line, None);
}

#[test]
fn not_a_regular_file_is_one_line() {
    let dir = TempDir::new().unwrap();
    let e = TaskFile::load(dir.path()).unwrap_err();
    assert_eq!(
        e.to_string(),
        format!("{}: not a regular file", dir.path().display())
    );
    #[cfg(unix)]
    {
        let e = TaskFile::load(Path::new("/dev/zero")).unwrap_err();
        assert_eq!(e.to_string(), "/dev/zero: not a regular file");
        let e = demo::read_csv(Path::new("/dev/zero")).unwrap_err();
        assert_eq!(e.to_string(), "/dev/zero: not a regular file");
    }
    let e = demo::read_csv(dir.path()).unwrap_err();
    assert_eq!(
        e.to_string(),
        format!("{}: not a regular file", dir.path().display())
    );
    let missing = dir.path().join("nope.toml");
    let e = TaskFile::load(&missing).unwrap_err().to_string();
    assert!(
        e.starts_with(&format!("{}: cannot read: ", missing.display())),
        "{e}"
    );
}

#[test]
fn non_utf8_and_huge_files_are_rejected() {
    let dir = TempDir::new().unwrap();
    let path = dir.path().join("bad.toml");
    std::fs::write(&path, b"[robot]\nurdf = \"\xff\"\n").unwrap();
    let e = TaskFile::load(&path).unwrap_err();
    assert_eq!(
        e.to_string(),
        format!("{}: line 2: not UTF-8 text (byte 16)", path.display())
    );
    let big = dir.path().join("big.toml");
    let f = std::fs::File::create(&big).unwrap();
    f.set_len((16 << 20) + 1).unwrap();
    let e = TaskFile::load(&big).unwrap_err().to_string();
    assert!(
        e.starts_with(&format!("{}: too large", big.display())),
        "{e}"
    );
}

// --- the demonstration CSV --------------------------------------------------

fn csv_err(text: &str) -> (String, PathBuf) {
    let dir = TempDir::new().unwrap();
    let path = write(dir.path(), "demo.csv", text);
    let e = demo::read_csv(&path).expect_err("the CSV should be rejected");
    let line = e.to_string();
    assert!(!line.contains('\n'), "not one line: {line:?}");
    (line, path)
}

fn assert_csv_err(text: &str, expected_after_file: &str) {
    let (line, path) = csv_err(text);
    assert_eq!(line, format!("{}: {expected_after_file}", path.display()));
}

fn names(v: &[&str]) -> Vec<String> {
    v.iter().map(|s| s.to_string()).collect()
}

#[test]
fn a_good_csv_reads_and_selects() {
    let dir = TempDir::new().unwrap();
    let path = write(
        dir.path(),
        "demo.csv",
        "\u{feff}t, j2 ,j1,finger\r\n0,0.2,0.1,9\r\n0.5, 0.3, 0.15, 9\r\n1.0,0.4,0.2,9\r\n\r\n\n",
    );
    let d = demo::read_csv(&path).unwrap();
    assert_eq!(d.names, names(&["j2", "j1", "finger"]));
    assert_eq!(d.t, vec![0.0, 0.5, 1.0]);
    assert_eq!(d.q[1], vec![0.3, 0.15, 9.0]);
    assert_eq!(d.kind, DemoKind::Samples);
    let s = d.select(&names(&["j1", "j2"])).unwrap();
    assert_eq!(s.names, names(&["j1", "j2"]));
    assert_eq!(s.q, vec![vec![0.1, 0.2], vec![0.15, 0.3], vec![0.2, 0.4]]);
    assert_eq!(s.t, d.t);
}

#[test]
fn csv_missing_joint_is_named_by_select() {
    let dir = TempDir::new().unwrap();
    let path = write(dir.path(), "demo.csv", "t,j1,j2\n0,0,0\n1,1,1\n");
    let d = demo::read_csv(&path).unwrap();
    let e = d.select(&names(&["j1", "j2", "j3"])).unwrap_err();
    assert_eq!(
        e.to_string(),
        format!(
            "{}: missing column for joint `j3` (the chain's joints are j1, j2, j3)",
            path.display()
        )
    );
}

#[test]
fn csv_unsorted_times_name_the_line() {
    assert_csv_err(
        "t,j1\n0,0\n0.5,1\n0.4,2\n",
        "line 4: time 0.4 is not after the previous row's 0.5 (times must increase strictly)",
    );
    assert_csv_err(
        "t,j1\n0,0\n0,1\n",
        "line 3: time 0 is not after the previous row's 0 (times must increase strictly)",
    );
}

#[test]
fn csv_non_finite_values_name_line_and_column() {
    assert_csv_err(
        "t,j1,j2\n0,0,0\n1,NaN,0\n",
        "line 3: column 2 (`j1`): `NaN` is not a finite number",
    );
    assert_csv_err(
        "t,j1,j2\n0,0,0\n1,0,inf\n",
        "line 3: column 3 (`j2`): `inf` is not a finite number",
    );
    assert_csv_err(
        "t,j1,j2\n0,0,0\n1,0,x\n",
        "line 3: column 3 (`j2`): `x` is not a number",
    );
    assert_csv_err(
        "t,j1,j2\n0,0,0\n1,0,\n",
        "line 3: column 3 (`j2`): `` is not a number",
    );
}

#[test]
fn csv_short_row_names_the_line() {
    assert_csv_err(
        "t,j1,j2\n0,0,0\n1,0\n2,0,0\n",
        "line 3: 2 values, the header has 3 columns (t and 2 joints)",
    );
}

#[test]
fn csv_empty_or_too_short_is_an_error() {
    assert_csv_err(
        "",
        "empty: expected a header `t,JOINT,...` and at least 2 rows",
    );
    assert_csv_err(
        "\n \n",
        "empty: expected a header `t,JOINT,...` and at least 2 rows",
    );
    assert_csv_err("t,j1\n", "0 rows: at least 2 are needed");
    assert_csv_err("t,j1\n0,1\n", "1 rows: at least 2 are needed");
}

#[test]
fn csv_bad_header_is_an_error() {
    assert_csv_err(
        "time,j1\n0,0\n1,1\n",
        "line 1: the header must start with `t` then joint names, found `time`",
    );
    assert_csv_err("t\n0\n1\n", "line 1: the header names no joints after `t`");
    assert_csv_err(
        "t,j1,j1\n0,0,0\n1,1,1\n",
        "line 1: joint `j1` appears twice",
    );
    assert_csv_err("t,j1\n0,0\n\n1,1\n", "line 3: blank line inside the data");
}

// --- keyframes and the task's demonstration ---------------------------------

#[test]
fn keyframes_are_checked() {
    let e =
        demo::from_keyframes(&[0.0, 1.0], &[vec![0.0], vec![1.0]], names(&["a", "b"])).unwrap_err();
    assert_eq!(
        e.to_string(),
        "`keyframes`: keyframes of 1 positions for 2 joints (a, b)"
    );
    let e = demo::from_keyframes(&[0.0, 0.0], &[vec![0.0], vec![1.0]], names(&["a"])).unwrap_err();
    assert_eq!(
        e.to_string(),
        "`times[1]`: 0 is not after the previous time 0 (times must increase strictly)"
    );
    let e =
        demo::from_keyframes(&[0.0, 1.0], &[vec![0.0], vec![f64::NAN]], names(&["a"])).unwrap_err();
    assert_eq!(e.to_string(), "`keyframes[1]`: NaN is not finite");
    let e = demo::from_keyframes(&[0.0], &[vec![0.0]], names(&["a"])).unwrap_err();
    assert_eq!(
        e.to_string(),
        "`keyframes`: 1 keyframes: at least 2 are needed"
    );
    let d = demo::from_keyframes(&[0.0, 1.0], &[vec![0.0], vec![1.0]], names(&["a"])).unwrap();
    assert_eq!(d.kind, DemoKind::Keyframes);
}

#[test]
fn the_tasks_demonstration_follows_the_chain() {
    let text = MINIMAL.replace(
        "csv = \"demo.csv\"",
        "keyframes = [[0.0, 0.1], [0.5, 0.4]]\ntimes = [0.0, 1.2]\njoints = [\"j2\", \"j1\"]",
    );
    let (task, _dir) = load_ok(&text);
    let d = task.demonstration(&names(&["j1", "j2"])).unwrap();
    assert_eq!(d.names, names(&["j1", "j2"]));
    assert_eq!(d.q, vec![vec![0.1, 0.0], vec![0.4, 0.5]]);
    let e = task.demonstration(&names(&["j1", "j2", "j3"])).unwrap_err();
    assert_eq!(
        e.to_string(),
        format!(
            "{}: missing column for joint `j3` (the chain's joints are j1, j2, j3)",
            task.path.display()
        )
    );
    // Without `joints`, the keyframes must have one column per chain joint.
    let text = text.replace("joints = [\"j2\", \"j1\"]", "");
    let (task, _dir) = load_ok(&text);
    let e = task.demonstration(&names(&["j1", "j2", "j3"])).unwrap_err();
    assert_eq!(
        e.to_string(),
        format!(
            "{}: line 6: `demo.keyframes`: keyframes of 2 positions for 3 joints (j1, j2, j3) (the chain's controlled joints; name the columns with `joints`)",
            task.path.display()
        )
    );
    // A CSV demonstration is read from the task file's folder.
    let (task, dir) = load_ok(MINIMAL);
    write(dir.path(), "demo.csv", "t,j1,j2\n0,1,2\n1,3,4\n");
    let d = task.demonstration(&names(&["j2"])).unwrap();
    assert_eq!(d.q, vec![vec![2.0], vec![4.0]]);
}

// --- resampling ---------------------------------------------------------------

fn f(t: f64) -> [f64; 2] {
    use std::f64::consts::PI;
    [(2.0 * PI * t).sin(), 0.5 * (PI * t).sin() + t]
}

fn fd(t: f64) -> [f64; 2] {
    use std::f64::consts::PI;
    [
        2.0 * PI * (2.0 * PI * t).cos(),
        0.5 * PI * (PI * t).cos() + 1.0,
    ]
}

/// Samples of a smooth function (second derivative 0 at both ends, as a
/// natural spline assumes) every 10 ms over [0, 1], shifted to start at 3 s.
fn smooth_demo() -> demo::DemoCsv {
    let mut text = String::from("t,a,b\n");
    for k in 0..=100 {
        let t = k as f64 * 0.01;
        let q = f(t);
        text.push_str(&format!("{},{:e},{:e}\n", 3.0 + t, q[0], q[1]));
    }
    demo::parse_csv(&text, Path::new("smooth.csv")).unwrap()
}

#[test]
fn a_spline_through_samples_reproduces_a_smooth_function() {
    let d = smooth_demo();
    let dt = 0.0025;
    let r = d.resample(dt, None);
    assert_eq!(r.dt, dt);
    assert_eq!(r.q.len(), 401);
    let mut worst = 0.0f64;
    let mut worst_d = 0.0f64;
    for (k, (q, qd)) in r.q.iter().zip(&r.qd).enumerate() {
        let t = k as f64 * dt;
        for j in 0..2 {
            worst = worst.max((q[j] - f(t)[j]).abs());
            worst_d = worst_d.max((qd[j] - fd(t)[j]).abs());
        }
    }
    assert!(worst < 1e-6, "position error {worst}");
    assert!(worst_d < 1e-3, "velocity error {worst_d}");
}

/// Central differences of `x` (rows of joints) at step `dt`, interior rows.
fn central(x: &[Vec<f64>], dt: f64) -> Vec<Vec<f64>> {
    (1..x.len() - 1)
        .map(|k| {
            (0..x[k].len())
                .map(|j| (x[k + 1][j] - x[k - 1][j]) / (2.0 * dt))
                .collect()
        })
        .collect()
}

fn assert_close(a: &[Vec<f64>], b: &[Vec<f64>], tol: f64, what: &str) {
    for (k, (ra, rb)) in a.iter().zip(b).enumerate() {
        for (j, (x, y)) in ra.iter().zip(rb).enumerate() {
            let scale = 1.0f64.max(x.abs()).max(y.abs());
            assert!(
                (x - y).abs() <= tol * scale,
                "{what}: row {k} joint {j}: {x} vs {y}"
            );
        }
    }
}

#[test]
fn spline_derivatives_match_finite_differences() {
    let d = smooth_demo();
    let dt = 1e-4;
    let r = d.resample(dt, None);
    assert_close(&central(&r.q, dt), &r.qd[1..r.qd.len() - 1], 1e-5, "qd");
    assert_close(&central(&r.qd, dt), &r.qdd[1..r.qdd.len() - 1], 1e-4, "qdd");
}

#[test]
fn keyframes_are_joined_at_rest_by_minimum_jerk() {
    let d = demo::from_keyframes(
        &[0.0, 1.0, 1.5],
        &[vec![0.0, 1.0], vec![1.0, 1.0], vec![-1.0, 0.0]],
        names(&["a", "b"]),
    )
    .unwrap();
    let dt = 1e-4;
    let r = d.resample(dt, None);
    assert_eq!(r.q.len(), 15001);
    // Through every keyframe at rest.
    for (k, key) in [(0, 0), (10_000, 1), (15_000, 2)] {
        assert_close(
            &[r.q[k].clone()],
            &[d.q[key].clone()],
            1e-12,
            "q at keyframe",
        );
        assert_close(
            &[r.qd[k].clone()],
            &[vec![0.0, 0.0]],
            1e-9,
            "qd at keyframe",
        );
        assert_close(
            &[r.qdd[k].clone()],
            &[vec![0.0, 0.0]],
            1e-9,
            "qdd at keyframe",
        );
    }
    // Half way through the first segment: half way, at the peak speed 15/8.
    assert!((r.q[5000][0] - 0.5).abs() < 1e-12);
    assert!((r.qd[5000][0] - 1.875).abs() < 1e-9);
    // The jerk jumps at a keyframe: compare away from them.
    let away = |x: &[Vec<f64>]| -> Vec<Vec<f64>> {
        x.iter()
            .enumerate()
            .filter(|(k, _)| ![9999, 10_000, 10_001].contains(k))
            .map(|(_, v)| v.clone())
            .collect()
    };
    let n = r.q.len();
    assert_close(
        &away(&central(&r.q, dt)),
        &away(&r.qd[1..n - 1]),
        1e-3,
        "qd",
    );
    assert_close(
        &away(&central(&r.qd, dt)),
        &away(&r.qdd[1..n - 1]),
        1e-3,
        "qdd",
    );
}

#[test]
fn a_longer_duration_holds_the_last_posture() {
    let d = demo::from_keyframes(&[0.0, 1.0], &[vec![0.0], vec![2.0]], names(&["a"])).unwrap();
    let r = d.resample(0.01, Some(1.5));
    assert_eq!(r.q.len(), 151);
    for k in 100..=150 {
        assert_eq!(r.q[k], vec![2.0]);
        assert_eq!(r.qd[k], vec![0.0]);
        assert_eq!(r.qdd[k], vec![0.0]);
    }
    let s = smooth_demo().resample(0.01, Some(2.0));
    assert_eq!(s.q.len(), 201);
    assert_eq!(s.q[200], s.q[150]);
    assert_eq!(s.qd[150], vec![0.0, 0.0]);
    // Two samples: a straight line.
    let two = demo::parse_csv("t,a\n1,0\n2,1\n", Path::new("two.csv")).unwrap();
    let r = two.resample(0.25, None);
    assert_eq!(
        r.q,
        vec![vec![0.0], vec![0.25], vec![0.5], vec![0.75], vec![1.0]]
    );
    assert!(r.qd.iter().all(|v| (v[0] - 1.0).abs() < 1e-12));
}
