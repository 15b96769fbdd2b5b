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
    motorskill_io::util::cut_long(&joined)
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
// The file as written (serde), then checked and resolved into the public types.

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTaskFile {
    robot: RawRobot,
    demo: RawDemo,
    objective: Vec<RawObjective>,
    #[serde(default)]
    learn: Learn,
    #[serde(default)]
    sim: Sim,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRobot {
    urdf: PathBuf,
    tool: String,
    #[serde(default)]
    tool_point: [f64; 3],
    base: Option<String>,
    tool_shape: Option<RawShape>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawShape {
    kind: ShapeKind,
    radius: Option<f64>,
    length: Option<f64>,
    size: Option<[f64; 3]>,
    #[serde(default)]
    origin: [f64; 3],
    #[serde(default)]
    rpy: [f64; 3],
}

#[derive(Deserialize, Debug, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
enum ShapeKind {
    Cylinder,
    Box,
    Sphere,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawDemo {
    csv: Option<PathBuf>,
    keyframes: Option<Vec<Vec<f64>>>,
    times: Option<Vec<f64>>,
    joints: Option<Vec<String>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawObjective {
    kind: ObjectiveKind,
    target: Option<[f64; 3]>,
    at: Option<f64>,
    tolerance: Option<f64>,
    weight: Option<f64>,
    ball: Option<[f64; 3]>,
    ball_radius: Option<f64>,
    ball_mass: Option<f64>,
    direction: Option<[f64; 3]>,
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
    source: String,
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

// ---------------------------------------------------------------------------
// Reading and checking.

impl TaskFile {
    /// Reads and checks the task file at `path` (a regular file of at most
    /// [`MAX_TASK_BYTES`] of UTF-8 TOML).
    pub fn load(path: &Path) -> Result<TaskFile, TaskFileError> {
        let text = read_text(path, MAX_TASK_BYTES)?;
        Self::parse(&text, path)
    }

    /// Parses and checks `text` as the task file `path` (named in messages;
    /// relative paths in the file resolve against its folder).
    pub fn parse(text: &str, path: &Path) -> Result<TaskFile, TaskFileError> {
        let de = toml::Deserializer::parse(text).map_err(|e| toml_error(text, path, &e, None))?;
        let raw: RawTaskFile = serde_path_to_error::deserialize(de).map_err(|e| {
            let key = e.path().to_string();
            toml_error(text, path, e.inner(), Some(key))
        })?;
        let folder = path.parent().unwrap_or(Path::new(""));
        let cx = Checker { text, path };
        let robot = cx.robot(raw.robot, folder)?;
        let demo = cx.demo(raw.demo, folder)?;
        if raw.objective.is_empty() {
            return Err(cx.err("objective", "at least one `[[objective]]` is needed"));
        }
        let objectives = raw
            .objective
            .into_iter()
            .enumerate()
            .map(|(i, o)| cx.objective(i, o))
            .collect::<Result<Vec<_>, _>>()?;
        if let Some(i) = objectives
            .iter()
            .position(|o| o.kind() == ObjectiveKind::Hit)
            && robot.tool_shape.is_none()
        {
            return Err(cx.err(
                &format!("objective[{i}].kind"),
                "a `hit` objective needs the tool's contact shape `[robot.tool_shape]`",
            ));
        }
        cx.learn(&raw.learn)?;
        cx.sim(&raw.sim)?;
        Ok(TaskFile {
            path: path.to_path_buf(),
            robot,
            demo,
            objectives,
            learn: raw.learn,
            sim: raw.sim,
            source: text.to_string(),
        })
    }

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

/// A toml (syntax or serde) error as a [`TaskFileError`]: the key from
/// serde_path_to_error (extended by the field of a missing-field message),
/// the line from the error's span.
fn toml_error(text: &str, path: &Path, e: &toml::de::Error, key: Option<String>) -> TaskFileError {
    let message = e.message().trim().to_string();
    let mut key = key.filter(|k| k != ".");
    let mut line = e.span().map(|s| line_of(text, s.start));
    if let Some(field) = message
        .strip_prefix("missing field `")
        .and_then(|m| m.strip_suffix('`'))
    {
        key = Some(match key {
            Some(k) => format!("{k}.{field}"),
            None => field.to_string(),
        });
        // The span of a missing field is its table's (or none): name the
        // table's line only if the file has the table.
        line = key.as_deref().and_then(|k| key_line(text, k));
    }
    TaskFileError::new(path, line, key.as_deref(), message)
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
fn key_line(text: &str, key: &str) -> Option<usize> {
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

/// The checks after deserialising, naming the key and its line.
struct Checker<'a> {
    text: &'a str,
    path: &'a Path,
}

impl Checker<'_> {
    fn err(&self, key: &str, message: impl Into<String>) -> TaskFileError {
        TaskFileError::new(self.path, key_line(self.text, key), Some(key), message)
    }

    fn finite3(&self, key: &str, v: [f64; 3]) -> Result<[f64; 3], TaskFileError> {
        if v.iter().all(|x| x.is_finite()) {
            Ok(v)
        } else {
            Err(self.err(key, format!("{v:?} is not finite")))
        }
    }

    fn positive(&self, key: &str, v: f64) -> Result<f64, TaskFileError> {
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(self.err(key, format!("{v} is not a finite number > 0")))
        }
    }

    fn non_negative(&self, key: &str, v: f64) -> Result<f64, TaskFileError> {
        if v.is_finite() && v >= 0.0 {
            Ok(v)
        } else {
            Err(self.err(key, format!("{v} is not a finite number >= 0")))
        }
    }

    fn robot(&self, r: RawRobot, folder: &Path) -> Result<Robot, TaskFileError> {
        if r.urdf.as_os_str().is_empty() {
            return Err(self.err("robot.urdf", "the URDF path is empty"));
        }
        if r.tool.trim().is_empty() {
            return Err(self.err("robot.tool", "the tool link name is empty"));
        }
        if r.base.as_deref().is_some_and(|b| b.trim().is_empty()) {
            return Err(self.err("robot.base", "the base link name is empty"));
        }
        let tool_point = self.finite3("robot.tool_point", r.tool_point)?;
        let tool_shape = r.tool_shape.map(|s| self.shape(s)).transpose()?;
        Ok(Robot {
            urdf: folder.join(r.urdf),
            tool: r.tool,
            tool_point,
            base: r.base,
            tool_shape,
        })
    }

    fn shape(&self, s: RawShape) -> Result<ToolShape, TaskFileError> {
        let key = |k: &str| format!("robot.tool_shape.{k}");
        let name = match s.kind {
            ShapeKind::Cylinder => "cylinder",
            ShapeKind::Box => "box",
            ShapeKind::Sphere => "sphere",
        };
        let takes: &[&str] = match s.kind {
            ShapeKind::Cylinder => &["radius", "length"],
            ShapeKind::Box => &["size"],
            ShapeKind::Sphere => &["radius"],
        };
        for (k, given) in [
            ("radius", s.radius.is_some()),
            ("length", s.length.is_some()),
            ("size", s.size.is_some()),
        ] {
            if given && !takes.contains(&k) {
                return Err(self.err(
                    &key(k),
                    format!(
                        "a {name} has no `{k}` (a {name} takes {})",
                        list(takes.iter().chain(&["origin", "rpy"]))
                    ),
                ));
            }
        }
        let need = |k: &str, v: Option<f64>| match v {
            Some(v) => self.positive(&key(k), v),
            None => Err(self.err(&key(k), format!("missing field `{k}` (a {name} needs it)"))),
        };
        let geometry = match s.kind {
            ShapeKind::Cylinder => Geometry::Cylinder {
                radius: need("radius", s.radius)?,
                length: need("length", s.length)?,
            },
            ShapeKind::Sphere => Geometry::Sphere {
                radius: need("radius", s.radius)?,
            },
            ShapeKind::Box => {
                let Some(size) = s.size else {
                    return Err(self.err(&key("size"), "missing field `size` (a box needs it)"));
                };
                for v in size {
                    self.positive(&key("size"), v)?;
                }
                Geometry::Box { size }
            }
        };
        Ok(ToolShape {
            geometry,
            origin: self.finite3(&key("origin"), s.origin)?,
            rpy: self.finite3(&key("rpy"), s.rpy)?,
        })
    }

    fn demo(&self, d: RawDemo, folder: &Path) -> Result<DemoSource, TaskFileError> {
        match (d.csv, d.keyframes, d.times) {
            (Some(_), Some(_), _) => Err(self.err(
                "demo.keyframes",
                "give either `csv` or `keyframes` with `times`, not both",
            )),
            (Some(_), None, Some(_)) => Err(self.err(
                "demo.times",
                "`times` goes with `keyframes`; a `csv` has its own `t` column",
            )),
            (Some(csv), None, None) => {
                if d.joints.is_some() {
                    return Err(self.err(
                        "demo.joints",
                        "`joints` goes with `keyframes`; a `csv` names its columns in its header",
                    ));
                }
                if csv.as_os_str().is_empty() {
                    return Err(self.err("demo.csv", "the CSV path is empty"));
                }
                Ok(DemoSource::Csv(folder.join(csv)))
            }
            (None, Some(_), None) => Err(self.err(
                "demo.times",
                "missing field `times` (one time per keyframe)",
            )),
            (None, None, Some(_)) => Err(self.err(
                "demo.keyframes",
                "missing field `keyframes` (the postures at `times`)",
            )),
            (None, None, None) => Err(self.err(
                "demo",
                "give the demonstration: `csv = \"FILE.csv\"`, or `keyframes` with `times`",
            )),
            (None, Some(keyframes), Some(times)) => {
                let width = keyframes.first().map_or(0, Vec::len);
                if let Some(j) = &d.joints {
                    if j.len() != width {
                        return Err(self.err(
                            "demo.joints",
                            format!("{} joint names for keyframes of {width} positions", j.len()),
                        ));
                    }
                    check_names(j).map_err(|m| self.err("demo.joints", m))?;
                }
                super::demo::check_keyframes(&times, &keyframes)
                    .map_err(|(key, m)| self.err(&format!("demo.{key}"), m))?;
                Ok(DemoSource::Keyframes {
                    times,
                    keyframes,
                    joints: d.joints,
                })
            }
        }
    }

    fn objective(&self, i: usize, o: RawObjective) -> Result<ObjectiveSpec, TaskFileError> {
        let key = |k: &str| format!("objective[{i}].{k}");
        let kind = o.kind;
        let given = [
            ("target", o.target.is_some()),
            ("at", o.at.is_some()),
            ("tolerance", o.tolerance.is_some()),
            ("weight", o.weight.is_some()),
            ("ball", o.ball.is_some()),
            ("ball_radius", o.ball_radius.is_some()),
            ("ball_mass", o.ball_mass.is_some()),
            ("direction", o.direction.is_some()),
        ];
        for (k, given) in given {
            if given && !kind.keys().contains(&k) {
                return Err(self.err(
                    &key(k),
                    format!(
                        "a {kind} objective has no `{k}` (it takes {})",
                        list(kind.keys().iter())
                    ),
                ));
            }
        }
        let missing =
            |k: &str| self.err(&key(k), format!("missing field `{k}` (a {kind} needs it)"));
        let weight = self.non_negative(&key("weight"), o.weight.unwrap_or(1.0))?;
        let tolerance = self.non_negative(&key("tolerance"), o.tolerance.unwrap_or(0.0))?;
        let at = o.at.map(|a| self.non_negative(&key("at"), a)).transpose()?;
        let target = o
            .target
            .map(|t| self.finite3(&key("target"), t))
            .transpose()?;
        Ok(match kind {
            ObjectiveKind::Reach => ObjectiveSpec::Reach {
                target: target.ok_or_else(|| missing("target"))?,
                at,
                tolerance,
                weight,
            },
            ObjectiveKind::Via => ObjectiveSpec::Via {
                target: target.ok_or_else(|| missing("target"))?,
                at: at.ok_or_else(|| missing("at"))?,
                tolerance,
                weight,
            },
            ObjectiveKind::Hit => {
                let ball = self.finite3(&key("ball"), o.ball.ok_or_else(|| missing("ball"))?)?;
                let ball_radius = self.positive(
                    &key("ball_radius"),
                    o.ball_radius.unwrap_or(DEFAULT_BALL_RADIUS),
                )?;
                let ball_mass =
                    self.positive(&key("ball_mass"), o.ball_mass.unwrap_or(DEFAULT_BALL_MASS))?;
                let d = self.finite3(&key("direction"), o.direction.unwrap_or([1.0, 0.0, 0.0]))?;
                let norm = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                if !(norm.is_finite() && norm > 0.0) {
                    return Err(self.err(&key("direction"), "the direction is zero"));
                }
                let direction = [d[0] / norm, d[1] / norm, d[2] / norm];
                if direction[2].abs() >= 0.99 {
                    return Err(self.err(
                        &key("direction"),
                        format!(
                            "{d:?} is (nearly) vertical: the distance is measured along a horizontal-ish direction (|z| < 0.99 of its length)"
                        ),
                    ));
                }
                ObjectiveSpec::Hit {
                    ball,
                    ball_radius,
                    ball_mass,
                    direction,
                    target,
                    weight,
                }
            }
            ObjectiveKind::Acceleration => ObjectiveSpec::Acceleration { weight },
            ObjectiveKind::Effort => ObjectiveSpec::Effort { weight },
            ObjectiveKind::Jerk => ObjectiveSpec::Jerk { weight },
        })
    }

    fn learn(&self, l: &Learn) -> Result<(), TaskFileError> {
        if !(1..=MAX_ROLLOUTS).contains(&l.rollouts) {
            return Err(self.err(
                "learn.rollouts",
                format!("{} is not in 1..={MAX_ROLLOUTS}", l.rollouts),
            ));
        }
        if !(1..=MAX_SEEDS).contains(&l.seeds) {
            return Err(self.err(
                "learn.seeds",
                format!("{} is not in 1..={MAX_SEEDS}", l.seeds),
            ));
        }
        if l.seed.checked_add(l.seeds - 1).is_none() {
            return Err(self.err("learn.seed", "seed + seeds - 1 overflows a u64"));
        }
        if let Some(s) = l.sigma {
            self.positive("learn.sigma", s)?;
            if s > motorskill_io::limits::MAX_SIGMA {
                return Err(self.err(
                    "learn.sigma",
                    format!("{s} is above {}", motorskill_io::limits::MAX_SIGMA),
                ));
            }
        }
        if !(2..=100).contains(&l.basis) {
            return Err(self.err("learn.basis", format!("{} is not in 2..=100", l.basis)));
        }
        Ok(())
    }

    fn sim(&self, s: &Sim) -> Result<(), TaskFileError> {
        self.positive("sim.policy_dt", s.policy_dt)?;
        self.positive("sim.physics_dt", s.physics_dt)?;
        if s.physics_dt < MIN_DT {
            return Err(self.err(
                "sim.physics_dt",
                format!("{} is below {MIN_DT} s", s.physics_dt),
            ));
        }
        if s.policy_dt > 1.0 {
            return Err(self.err("sim.policy_dt", format!("{} is above 1 s", s.policy_dt)));
        }
        let ratio = s.policy_dt / s.physics_dt;
        if ratio.round() < 1.0 || (ratio - ratio.round()).abs() > 1e-9 * ratio {
            return Err(self.err(
                "sim.policy_dt",
                format!(
                    "{} is not an integer multiple of physics_dt = {}",
                    s.policy_dt, s.physics_dt
                ),
            ));
        }
        self.non_negative("sim.gravity", s.gravity)?;
        if let Some(d) = s.duration {
            self.positive("sim.duration", d)?;
            if d > MAX_DURATION {
                return Err(self.err("sim.duration", format!("{d} is above {MAX_DURATION} s")));
            }
        }
        self.positive("sim.omega", s.omega)?;
        self.positive("sim.zeta", s.zeta)?;
        self.non_negative("sim.damping", s.damping)?;
        Ok(())
    }
}

/// Joint names: none empty, no two the same.
pub(crate) fn check_names(names: &[String]) -> Result<(), String> {
    for (i, n) in names.iter().enumerate() {
        if n.trim().is_empty() {
            return Err(format!("joint name {} is empty", i + 1));
        }
        if names[..i].contains(n) {
            return Err(format!("joint `{n}` appears twice"));
        }
    }
    Ok(())
}

/// `a`, `b`, `c` for messages.
fn list<S: AsRef<str>>(items: impl IntoIterator<Item = S>) -> String {
    items
        .into_iter()
        .map(|k| format!("`{}`", k.as_ref()))
        .collect::<Vec<_>>()
        .join(", ")
}
