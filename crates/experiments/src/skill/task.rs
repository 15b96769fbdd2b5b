//! The task file (docs/skill.md): a TOML file naming the robot (a URDF and its
//! tool link), the demonstration (a CSV of joint samples or keyframes), the
//! objectives, and the learning and simulation settings.
//!
//! [`TaskFile::load`] reads and checks it; every problem is one
//! [`TaskFileError`] line `FILE: line L: `key.path`: message`. The parser
//! does not open the URDF or the CSV: checks that need the chain (a missing
//! tool link, a target out of reach) belong to the runner, which reports them
//! in the same format through [`TaskFile::error_at`].

use std::fmt;
use std::io::Read;
use std::path::{Path, PathBuf};

use motorskill_estimators::learn::MethodKind;
use serde::Deserialize;

/// Largest task file read, in bytes (16 MiB).
pub const MAX_TASK_BYTES: u64 = 16 << 20;

/// Largest `learn.rollouts`.
pub const MAX_ROLLOUTS: u64 = 10_000_000;

/// Largest `learn.seeds`.
pub const MAX_SEEDS: u64 = 1000;

/// Longest simulated motion, `sim.duration` (and the demonstration), in seconds.
pub const MAX_DURATION: f64 = 3600.0;

/// Smallest `sim.physics_dt`, in seconds.
pub const MIN_DT: f64 = 1e-6;

/// A problem with a task file (or a demonstration CSV): its [`Display`](fmt::Display)
/// is one line, `FILE: line L: `key`: message`, the line and key left out where
/// unknown.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
#[error("{}", render(self))]
pub struct TaskFileError {
    /// The file, as the caller named it.
    pub file: PathBuf,
    /// The 1-based line, when known.
    pub line: Option<usize>,
    /// The key path (`robot.tool`, `objective[0].weight`), when the problem is a key's.
    pub key: Option<String>,
    /// What is wrong (one line).
    pub message: String,
}

fn render(e: &TaskFileError) -> String {
    let mut out = String::new();
    if !e.file.as_os_str().is_empty() {
        out.push_str(&format!("{}: ", e.file.display()));
    }
    if let Some(line) = e.line {
        out.push_str(&format!("line {line}: "));
    }
    if let Some(key) = &e.key {
        out.push_str(&format!("`{key}`: "));
    }
    out.push_str(&e.message);
    out
}

impl TaskFileError {
    /// A problem in `file` at `line` (1-based) with `key`; newlines in
    /// `message` become spaces and very long words are cut, so that the
    /// error stays one line.
    pub fn new(
        file: &Path,
        line: Option<usize>,
        key: Option<&str>,
        message: impl Into<String>,
    ) -> Self {
        Self {
            file: file.to_path_buf(),
            line,
            key: key.map(one_line),
            message: one_line(&message.into()),
        }
    }
}

/// `text` on one line: line breaks and tabs as spaces, runs of spaces
/// collapsed, very long words cut.
fn one_line(text: &str) -> String {
    let joined = text.split_whitespace().collect::<Vec<_>>().join(" ");
    // Control characters from a bad input (NUL bytes of a zeroed file) shown escaped.
    let shown: String = joined
        .chars()
        .flat_map(|c| {
            let escaped: Vec<char> = if c.is_control() {
                c.escape_default().collect()
            } else {
                vec![c]
            };
            escaped
        })
        .collect();
    motorskill_io::util::cut_long(&shown)
}

/// Reads `path` as UTF-8 text of at most `max` bytes. A directory, a device or a FIFO is `not a regular file`.
pub(crate) fn read_text(path: &Path, max: u64) -> Result<String, TaskFileError> {
    let err = |m: String| TaskFileError::new(path, None, None, m);
    let meta = std::fs::metadata(path).map_err(|e| err(format!("cannot read: {e}")))?;
    if !meta.is_file() {
        return Err(err("not a regular file".into()));
    }
    if meta.len() > max {
        return Err(err(format!(
            "too large ({} bytes, at most {max})",
            meta.len()
        )));
    }
    let file = std::fs::File::open(path).map_err(|e| err(format!("cannot read: {e}")))?;
    let mut bytes = Vec::new();
    file.take(max + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| err(format!("cannot read: {e}")))?;
    if bytes.len() as u64 > max {
        return Err(err(format!("too large (more than {max} bytes)")));
    }
    String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        let bytes = e.as_bytes();
        let line = bytes[..at].iter().filter(|&&b| b == b'\n').count() + 1;
        TaskFileError::new(
            path,
            Some(line),
            None,
            format!("not UTF-8 text (byte {at})"),
        )
    })
}

/// The 1-based line of byte `offset` in `text`.
pub(crate) fn line_of(text: &str, offset: usize) -> usize {
    let offset = offset.min(text.len());
    text.as_bytes()[..offset]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

// ---------------------------------------------------------------------------
// The public, checked form.

/// A checked task file: paths resolved against the task file's folder,
/// objectives typed, defaults filled in (except those that depend on the
/// chain or the demonstration, kept as `Option`).
#[derive(Debug, Clone, PartialEq)]
pub struct TaskFile {
    /// The task file, as the caller named it (for messages).
    pub path: PathBuf,
    /// `[robot]`: the URDF and its tool.
    pub robot: Robot,
    /// `[demo]`: the demonstration.
    pub demo: DemoSource,
    /// `[[objective]]`: at least one, in file order (`objective[i]` in messages).
    pub objectives: Vec<ObjectiveSpec>,
    /// `[learn]`: the learning run.
    pub learn: Learn,
    /// `[sim]`: the simulation.
    pub sim: Sim,
    /// The file's text, to find the line of a key in [`TaskFile::error_at`].
    pub(super) source: String,
}

/// `[robot]`: the arm and the point of it that the objectives use.
#[derive(Debug, Clone, PartialEq)]
pub struct Robot {
    /// `urdf`: the URDF file, resolved against the task file's folder.
    pub urdf: PathBuf,
    /// `tool`: the link whose point the objectives use.
    pub tool: String,
    /// `tool_point`: the point in the tool link's frame, metres (default the origin).
    pub tool_point: [f64; 3],
    /// `base`: the chain's base link (`None`: the URDF's root).
    pub base: Option<String>,
    /// `[robot.tool_shape]`: the tool's contact shape (needed by `hit`).
    pub tool_shape: Option<ToolShape>,
}

/// `[robot.tool_shape]`: the tool's contact shape, fixed in the tool link.
#[derive(Debug, Clone, PartialEq)]
pub struct ToolShape {
    /// `kind` with its sizes.
    pub geometry: Geometry,
    /// `origin`: the shape's centre in the tool link's frame, metres (default zeros).
    pub origin: [f64; 3],
    /// `rpy`: the shape's orientation in the tool link's frame, roll-pitch-yaw
    /// radians as in URDF (default zeros).
    pub rpy: [f64; 3],
}

/// The shape of [`ToolShape`], sizes in metres, all finite and > 0.
#[derive(Debug, Clone, PartialEq)]
pub enum Geometry {
    /// `kind = "cylinder"`: `radius` and `length`, the axis the shape's z.
    Cylinder {
        /// `radius`.
        radius: f64,
        /// `length`, along the axis, centred on `origin`.
        length: f64,
    },
    /// `kind = "box"`: `size`, the full side lengths along x, y, z.
    Box {
        /// `size`.
        size: [f64; 3],
    },
    /// `kind = "sphere"`: `radius`.
    Sphere {
        /// `radius`.
        radius: f64,
    },
}

/// `[demo]`: where the demonstration comes from (exactly one of the two).
#[derive(Debug, Clone, PartialEq)]
pub enum DemoSource {
    /// `csv`: a CSV of samples (header `t` then joint names; see
    /// [`demo::read_csv`](super::demo::read_csv)), resolved against the task
    /// file's folder; interpolated with a natural cubic spline.
    Csv(PathBuf),
    /// `keyframes` + `times` (+ `joints`): postures joined by minimum-jerk
    /// segments (see [`demo::from_keyframes`](super::demo::from_keyframes)).
    Keyframes {
        /// `times`: seconds, one per keyframe, the first 0, strictly increasing.
        times: Vec<f64>,
        /// `keyframes`: one row of joint positions (rad or m) per time, all
        /// the same length, finite.
        keyframes: Vec<Vec<f64>>,
        /// `joints`: the columns' joint names (`None`: the chain's controlled
        /// joints, base to tool).
        joints: Option<Vec<String>>,
    },
}

/// `kind` of an `[[objective]]`.
#[derive(Deserialize, Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[serde(rename_all = "lowercase")]
pub enum ObjectiveKind {
    /// `reach`: the tool point at `target` at time `at`.
    Reach,
    /// `via`: the tool point passes within `tolerance` of `target` at time `at`.
    Via,
    /// `hit`: the tool shape hits the ball off its tee, as far as possible
    /// along `direction` (or to land at `target`).
    Hit,
    /// `acceleration`: the squared joint accelerations.
    Acceleration,
    /// `effort`: the squared joint torques.
    Effort,
    /// `jerk`: the squared joint jerks.
    Jerk,
}

impl ObjectiveKind {
    /// The name in the task file.
    pub fn name(self) -> &'static str {
        match self {
            ObjectiveKind::Reach => "reach",
            ObjectiveKind::Via => "via",
            ObjectiveKind::Hit => "hit",
            ObjectiveKind::Acceleration => "acceleration",
            ObjectiveKind::Effort => "effort",
            ObjectiveKind::Jerk => "jerk",
        }
    }

    /// The keys an objective of this kind takes besides `kind`.
    pub fn keys(self) -> &'static [&'static str] {
        match self {
            ObjectiveKind::Reach => &["target", "at", "tolerance", "weight"],
            ObjectiveKind::Via => &["target", "at", "tolerance", "weight"],
            ObjectiveKind::Hit => &[
                "ball",
                "ball_radius",
                "ball_mass",
                "direction",
                "target",
                "weight",
            ],
            ObjectiveKind::Acceleration | ObjectiveKind::Effort | ObjectiveKind::Jerk => {
                &["weight"]
            }
        }
    }
}

impl fmt::Display for ObjectiveKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Default `ball_radius` of `hit`, metres (a baseball).
pub const DEFAULT_BALL_RADIUS: f64 = 0.037;
/// Default `ball_mass` of `hit`, kilograms (a baseball).
pub const DEFAULT_BALL_MASS: f64 = 0.145;

/// A checked `[[objective]]`, defaults filled in. Every `weight` is finite
/// and ≥ 0 (default 1); points are metres in the base frame, times seconds
/// from the start of the motion.
#[derive(Debug, Clone, PartialEq)]
pub enum ObjectiveSpec {
    /// `kind = "reach"`.
    Reach {
        /// `target` (required), finite.
        target: [f64; 3],
        /// `at`: when, finite and ≥ 0 (`None`: the end of the motion).
        at: Option<f64>,
        /// `tolerance`: the radius within which the error counts as 0 (default 0).
        tolerance: f64,
        /// `weight`.
        weight: f64,
    },
    /// `kind = "via"`.
    Via {
        /// `target` (required), finite.
        target: [f64; 3],
        /// `at` (required): when, finite and ≥ 0.
        at: f64,
        /// `tolerance`: the radius within which passing counts as 0 error (default 0).
        tolerance: f64,
        /// `weight`.
        weight: f64,
    },
    /// `kind = "hit"` (needs `[robot.tool_shape]`).
    Hit {
        /// `ball` (required): the ball's centre on the tee, finite.
        ball: [f64; 3],
        /// `ball_radius`, metres, finite > 0 (default [`DEFAULT_BALL_RADIUS`]).
        ball_radius: f64,
        /// `ball_mass`, kilograms, finite > 0 (default [`DEFAULT_BALL_MASS`]).
        ball_mass: f64,
        /// `direction`, normalised (default `[1, 0, 0]`); its z component is
        /// below 0.99 in size.
        direction: [f64; 3],
        /// `target`: where the ball should land (`None`: as far as possible
        /// along `direction`).
        target: Option<[f64; 3]>,
        /// `weight`.
        weight: f64,
    },
    /// `kind = "acceleration"`.
    Acceleration {
        /// `weight`.
        weight: f64,
    },
    /// `kind = "effort"`.
    Effort {
        /// `weight`.
        weight: f64,
    },
    /// `kind = "jerk"`.
    Jerk {
        /// `weight`.
        weight: f64,
    },
}

impl ObjectiveSpec {
    /// The kind.
    pub fn kind(&self) -> ObjectiveKind {
        match self {
            ObjectiveSpec::Reach { .. } => ObjectiveKind::Reach,
            ObjectiveSpec::Via { .. } => ObjectiveKind::Via,
            ObjectiveSpec::Hit { .. } => ObjectiveKind::Hit,
            ObjectiveSpec::Acceleration { .. } => ObjectiveKind::Acceleration,
            ObjectiveSpec::Effort { .. } => ObjectiveKind::Effort,
            ObjectiveSpec::Jerk { .. } => ObjectiveKind::Jerk,
        }
    }

    /// The weight.
    pub fn weight(&self) -> f64 {
        match *self {
            ObjectiveSpec::Reach { weight, .. }
            | ObjectiveSpec::Via { weight, .. }
            | ObjectiveSpec::Hit { weight, .. }
            | ObjectiveSpec::Acceleration { weight }
            | ObjectiveSpec::Effort { weight }
            | ObjectiveSpec::Jerk { weight } => weight,
        }
    }
}

/// `[learn]`: the learning run; every key optional.
#[derive(Deserialize, Debug, Clone, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Learn {
    /// `method`: a name of [`motorskill_estimators::learn::method_names`]
    /// (default `pibb`).
    pub method: MethodKind,
    /// `rollouts`: the budget per seed, 1..=[`MAX_ROLLOUTS`] (default 500).
    pub rollouts: u64,
    /// `seed`: the first seed (default 0).
    pub seed: u64,
    /// `seeds`: how many seeds, `seed`, `seed + 1`, ..., 1..=[`MAX_SEEDS`] (default 1).
    pub seeds: u64,
    /// `goals`: learn the DMP goals too (`None`: [`TaskFile::learn_goals`]
    /// decides: yes when there is a reach or via objective).
    pub goals: Option<bool>,
    /// `sigma`: the exploration σ, finite > 0 (`None`: the method's own).
    pub sigma: Option<f64>,
    /// `basis`: DMP basis functions per joint, 2..=100 (default 10).
    pub basis: usize,
}

impl Default for Learn {
    fn default() -> Self {
        Self {
            method: MethodKind::Pibb,
            rollouts: 500,
            seed: 0,
            seeds: 1,
            goals: None,
            sigma: None,
            basis: 10,
        }
    }
}

/// `[sim]`: the simulation; every key optional.
#[derive(Deserialize, Debug, Clone, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Sim {
    /// `policy_dt`: the policy's (and the demonstration's resampling) step,
    /// seconds, an integer multiple of `physics_dt` (default 0.01).
    pub policy_dt: f64,
    /// `physics_dt`: the integration step, seconds, ≥ [`MIN_DT`] (default 0.0025).
    pub physics_dt: f64,
    /// `gravity`: m/s², along −z of the base frame, finite ≥ 0 (default 9.81).
    pub gravity: f64,
    /// `duration`: seconds, finite > 0, at most [`MAX_DURATION`] (`None`: the
    /// demonstration's length; the runner checks it is not shorter).
    pub duration: Option<f64>,
    /// `omega`: the PD tracking's natural frequency, rad/s, finite > 0 (default 20).
    pub omega: f64,
    /// `zeta`: the PD tracking's damping ratio, finite > 0 (default 1).
    pub zeta: f64,
    /// `damping`: viscous joint damping, N·m·s/rad (N·s/m for prismatic
    /// joints), finite ≥ 0 (default 0).
    pub damping: f64,
}

impl Default for Sim {
    fn default() -> Self {
        Self {
            policy_dt: 0.01,
            physics_dt: 0.0025,
            gravity: 9.81,
            duration: None,
            omega: 20.0,
            zeta: 1.0,
            damping: 0.0,
        }
    }
}

impl Sim {
    /// Physics steps per policy step, `policy_dt / physics_dt` (≥ 1).
    pub fn substeps(&self) -> usize {
        (self.policy_dt / self.physics_dt).round().max(1.0) as usize
    }
}

impl TaskFile {
    /// Whether the DMP goals are learned too: `learn.goals` if given, else
    /// whether any objective is a reach or a via.
    pub fn learn_goals(&self) -> bool {
        self.learn.goals.unwrap_or_else(|| {
            self.objectives
                .iter()
                .any(|o| matches!(o.kind(), ObjectiveKind::Reach | ObjectiveKind::Via))
        })
    }

    /// An error about `key` (a path such as `robot.tool`, `objective[1].target`
    /// or `demo.keyframes[2]`) in this file, with the key's line when the file
    /// has it (else the line of the nearest enclosing table or array that it
    /// has, else none), in the format of every [`TaskFileError`].
    pub fn error_at(&self, key: &str, message: impl Into<String>) -> TaskFileError {
        TaskFileError::new(&self.path, key_line(&self.source, key), Some(key), message)
    }
}

/// One step of a key path.
enum Step<'a> {
    Key(&'a str),
    Index(usize),
}

/// `objective[1].target` as `objective`, `[1]`, `target`.
fn steps(key: &str) -> Vec<Step<'_>> {
    let mut out = Vec::new();
    for part in key.split('.') {
        let (name, mut rest) = match part.find('[') {
            Some(i) => (&part[..i], &part[i..]),
            None => (part, ""),
        };
        if !name.is_empty() {
            out.push(Step::Key(name));
        }
        while let Some(r) = rest.strip_prefix('[') {
            let Some(end) = r.find(']') else { break };
            if let Ok(i) = r[..end].parse() {
                out.push(Step::Index(i));
            }
            rest = &r[end + 1..];
        }
    }
    out
}

/// The line of `key` in the TOML `text`: of the key itself where the file
/// has it, else of the deepest part of the path that it has (a table's
/// header, an array's element), else `None`.
pub(crate) fn key_line(text: &str, key: &str) -> Option<usize> {
    let root = toml::de::DeTable::parse(text).ok()?;
    let mut line = None;
    let mut table = Some(root.get_ref());
    let mut array: Option<&toml::de::DeArray<'_>> = None;
    for step in steps(key) {
        let value = match (step, table, array) {
            (Step::Key(k), Some(t), _) => {
                let Some((name, value)) = t.get_key_value(k) else {
                    return line;
                };
                line = Some(line_of(text, name.span().start));
                value
            }
            (Step::Index(i), _, Some(a)) => {
                let Some(value) = a.get(i) else {
                    return line;
                };
                line = Some(line_of(text, value.span().start));
                value
            }
            _ => return line,
        };
        table = value.get_ref().as_table();
        array = value.get_ref().as_array();
        if table.is_none() && array.is_none() {
            break;
        }
    }
    line
}
