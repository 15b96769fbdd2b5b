//! Reading and checking a task file: the TOML as written (`Raw*`, every table
//! `deny_unknown_fields`), then the checks that give the typed [`TaskFile`] of
//! [`super::task`], each problem one line naming the file, the line and the key.

use std::path::{Path, PathBuf};

use serde::Deserialize;

use super::task::*;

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
                check_keyframes(&times, &keyframes)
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

/// Checks keyframes: at least two, times one per keyframe, the first 0,
/// strictly increasing, finite, at most [`MAX_DURATION`]; rows all the same
/// non-zero length, finite. The error names the key relative to `[demo]`
/// (`times[2]`, `keyframes[1]`).
pub(crate) fn check_keyframes(
    times: &[f64],
    keyframes: &[Vec<f64>],
) -> Result<(), (String, String)> {
    if keyframes.len() < 2 {
        return Err((
            "keyframes".into(),
            format!("{} keyframes: at least 2 are needed", keyframes.len()),
        ));
    }
    if times.len() != keyframes.len() {
        return Err((
            "times".into(),
            format!(
                "{} times for {} keyframes (one time per keyframe)",
                times.len(),
                keyframes.len()
            ),
        ));
    }
    let width = keyframes[0].len();
    if width == 0 {
        return Err(("keyframes[0]".into(), "an empty keyframe".into()));
    }
    for (i, row) in keyframes.iter().enumerate() {
        if row.len() != width {
            return Err((
                format!("keyframes[{i}]"),
                format!("{} positions, the first keyframe has {width}", row.len()),
            ));
        }
        if let Some(v) = row.iter().find(|v| !v.is_finite()) {
            return Err((format!("keyframes[{i}]"), format!("{v} is not finite")));
        }
    }
    for (i, &ti) in times.iter().enumerate() {
        if !ti.is_finite() {
            return Err((format!("times[{i}]"), format!("{ti} is not finite")));
        }
        if i == 0 && ti != 0.0 {
            return Err(("times[0]".into(), format!("the first time is {ti}, not 0")));
        }
        if i > 0 && ti <= times[i - 1] {
            return Err((
                format!("times[{i}]"),
                format!(
                    "{ti} is not after the previous time {} (times must increase strictly)",
                    times[i - 1]
                ),
            ));
        }
    }
    if times[times.len() - 1] > MAX_DURATION {
        return Err((
            format!("times[{}]", times.len() - 1),
            format!("{} s is above {MAX_DURATION} s", times[times.len() - 1]),
        ));
    }
    Ok(())
}
