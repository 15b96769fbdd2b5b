//! The demonstration (docs/skill.md): joint positions over time, from a CSV
//! of samples ([`read_csv`]) or from keyframes ([`from_keyframes`]), put in
//! the chain's joint order ([`DemoCsv::select`]) and resampled at the
//! policy's step with velocities and accelerations ([`DemoCsv::resample`]).

use std::path::{Path, PathBuf};

use super::check::{check_keyframes, check_names};
use super::task::{DemoSource, TaskFile};
use super::task::{MAX_DURATION, TaskFileError, read_text};

/// Largest demonstration CSV read, in bytes (64 MiB).
pub const MAX_CSV_BYTES: u64 = 64 << 20;

/// How a demonstration is interpolated between its rows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DemoKind {
    /// Samples of a motion (a CSV): a natural cubic spline through them.
    Samples,
    /// Keyframes: a minimum-jerk (quintic) segment from each to the next, at
    /// rest (zero velocity and acceleration) at every keyframe.
    Keyframes,
}

/// A demonstration: joint positions (rad, or m for prismatic joints) at
/// strictly increasing times (s), at least two rows, all values finite.
#[derive(Debug, Clone, PartialEq)]
pub struct DemoCsv {
    /// Where it came from (the CSV, or the task file for keyframes; empty
    /// when unknown), for messages.
    pub source: PathBuf,
    /// The columns' joint names, unique.
    pub names: Vec<String>,
    /// The times, seconds, strictly increasing.
    pub t: Vec<f64>,
    /// The positions, row-major: `q[row][column]`, one row per time.
    pub q: Vec<Vec<f64>>,
    /// How to interpolate between rows.
    pub kind: DemoKind,
}

/// A demonstration sampled at a fixed step: `q[k]`, `qd[k]`, `qdd[k]` at
/// time `k·dt` (from the demonstration's first time), one entry per joint.
#[derive(Debug, Clone, PartialEq)]
pub struct Resampled {
    /// The step, seconds.
    pub dt: f64,
    /// Positions (rad or m).
    pub q: Vec<Vec<f64>>,
    /// Velocities (rad/s or m/s).
    pub qd: Vec<Vec<f64>>,
    /// Accelerations (rad/s² or m/s²).
    pub qdd: Vec<Vec<f64>>,
}

fn err(file: &Path, line: Option<usize>, message: impl Into<String>) -> TaskFileError {
    TaskFileError::new(file, line, None, message)
}

/// Reads a demonstration CSV: a header `t,NAME,NAME,...` (unique joint
/// names), then one row per sample of as many numbers, finite, times strictly
/// increasing, at least two rows. Cells are separated by commas, spaces
/// around them ignored; a UTF-8 byte order mark, `\r\n` line ends and blank
/// lines at the end are accepted. At most [`MAX_CSV_BYTES`], a regular file.
///
/// Written by hand rather than with a CSV crate: the format is a header and
/// rows of plain numbers (no quoting, no escapes), and a hand-written reader
/// names the line and column of every bad value in our one-line error format.
pub fn read_csv(path: &Path) -> Result<DemoCsv, TaskFileError> {
    let text = read_text(path, MAX_CSV_BYTES)?;
    parse_csv(&text, path)
}

/// [`read_csv`] of `text`, named `path` in messages.
pub fn parse_csv(text: &str, path: &Path) -> Result<DemoCsv, TaskFileError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut lines = text
        .split('\n')
        .map(|l| l.strip_suffix('\r').unwrap_or(l))
        .enumerate()
        .map(|(i, l)| (i + 1, l));
    // The data ends at the last non-blank line.
    let last = text
        .split('\n')
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, _)| i + 1)
        .last();
    let Some(last) = last else {
        return Err(err(
            path,
            None,
            "empty: expected a header `t,JOINT,...` and at least 2 rows",
        ));
    };
    let (_, header) = lines.next().unwrap_or((1, ""));
    let cells: Vec<&str> = header.split(',').map(str::trim).collect();
    if cells.first() != Some(&"t") {
        return Err(err(
            path,
            Some(1),
            format!(
                "the header must start with `t` then joint names, found `{}`",
                cells.first().unwrap_or(&"")
            ),
        ));
    }
    let names: Vec<String> = cells[1..].iter().map(|s| s.to_string()).collect();
    if names.is_empty() {
        return Err(err(path, Some(1), "the header names no joints after `t`"));
    }
    check_names(&names).map_err(|m| err(path, Some(1), m))?;
    let width = cells.len();
    let mut t = Vec::new();
    let mut q = Vec::new();
    for (n, line) in lines {
        if n > last {
            break;
        }
        if line.trim().is_empty() {
            return Err(err(path, Some(n), "blank line inside the data"));
        }
        let cells: Vec<&str> = line.split(',').map(str::trim).collect();
        if cells.len() != width {
            return Err(err(
                path,
                Some(n),
                format!(
                    "{} values, the header has {width} columns (t and {} joints)",
                    cells.len(),
                    width - 1
                ),
            ));
        }
        let mut row = Vec::with_capacity(width - 1);
        for (c, cell) in cells.iter().enumerate() {
            let name = if c == 0 { "t" } else { names[c - 1].as_str() };
            let at = format!("column {} (`{name}`)", c + 1);
            let v: f64 = cell
                .parse()
                .map_err(|_| err(path, Some(n), format!("{at}: `{cell}` is not a number")))?;
            if !v.is_finite() {
                return Err(err(
                    path,
                    Some(n),
                    format!("{at}: `{cell}` is not a finite number"),
                ));
            }
            if c == 0 {
                if let Some(&prev) = t.last()
                    && v <= prev
                {
                    return Err(err(
                        path,
                        Some(n),
                        format!(
                            "time {v} is not after the previous row's {prev} (times must increase strictly)"
                        ),
                    ));
                }
                t.push(v);
            } else {
                row.push(v);
            }
        }
        q.push(row);
    }
    if t.len() < 2 {
        return Err(err(
            path,
            None,
            format!("{} rows: at least 2 are needed", t.len()),
        ));
    }
    let span = t[t.len() - 1] - t[0];
    if span > MAX_DURATION {
        return Err(err(
            path,
            Some(last),
            format!("the demonstration lasts {span} s, at most {MAX_DURATION} s"),
        ));
    }
    Ok(DemoCsv {
        source: path.to_path_buf(),
        names,
        t,
        q,
        kind: DemoKind::Samples,
    })
}

/// A demonstration from keyframes: `keyframes[i]` (one position per name of
/// `names`) at `times[i]` (the first 0, strictly increasing), joined by
/// minimum-jerk segments ([`DemoKind::Keyframes`]). The error names the key
/// within `[demo]` (`times[2]`, ...) and no file; [`TaskFile::demonstration`]
/// reports it against the task file.
pub fn from_keyframes(
    times: &[f64],
    keyframes: &[Vec<f64>],
    names: Vec<String>,
) -> Result<DemoCsv, TaskFileError> {
    check_keyframes(times, keyframes)
        .map_err(|(key, m)| TaskFileError::new(Path::new(""), None, Some(&key), m))?;
    check_names(&names).map_err(|m| TaskFileError::new(Path::new(""), None, Some("joints"), m))?;
    if names.len() != keyframes[0].len() {
        return Err(TaskFileError::new(
            Path::new(""),
            None,
            Some("keyframes"),
            format!(
                "keyframes of {} positions for {} joints ({})",
                keyframes[0].len(),
                names.len(),
                names.join(", ")
            ),
        ));
    }
    Ok(DemoCsv {
        source: PathBuf::new(),
        names,
        t: times.to_vec(),
        q: keyframes.to_vec(),
        kind: DemoKind::Keyframes,
    })
}

impl DemoCsv {
    /// The columns of `joints`, in that order (columns of other joints, such
    /// as fingers, dropped); a joint without a column is an error naming it.
    pub fn select(&self, joints: &[String]) -> Result<DemoCsv, TaskFileError> {
        let columns = joints
            .iter()
            .map(|j| {
                self.names.iter().position(|n| n == j).ok_or_else(|| {
                    err(
                        &self.source,
                        None,
                        format!(
                            "missing column for joint `{j}` (the chain's joints are {})",
                            joints.join(", ")
                        ),
                    )
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(DemoCsv {
            source: self.source.clone(),
            names: joints.to_vec(),
            t: self.t.clone(),
            q: self
                .q
                .iter()
                .map(|row| columns.iter().map(|&c| row[c]).collect())
                .collect(),
            kind: self.kind,
        })
    }

    /// The length, last time − first time, seconds.
    pub fn length(&self) -> f64 {
        self.t[self.t.len() - 1] - self.t[0]
    }

    /// Samples at `k·dt`, k = 0..=round(D/dt), with D = `duration` if given
    /// (the runner checks it is not shorter than the demonstration), else the
    /// demonstration's [`length`](Self::length) T; times from the
    /// demonstration's first. Within T: a natural cubic spline through
    /// samples ([`DemoKind::Samples`]), minimum-jerk segments between
    /// keyframes ([`DemoKind::Keyframes`]), each with its analytic first and
    /// second derivatives. After T: the last posture held, at rest.
    ///
    /// # Panics
    ///
    /// If `dt` is not finite and > 0.
    pub fn resample(&self, dt: f64, duration: Option<f64>) -> Resampled {
        assert!(dt.is_finite() && dt > 0.0, "resample step {dt}");
        let t0 = self.t[0];
        let x: Vec<f64> = self.t.iter().map(|t| t - t0).collect();
        let end = x[x.len() - 1];
        let steps = (duration.unwrap_or(end) / dt).round().max(0.0) as usize;
        let joints = self.names.len();
        let columns: Vec<Vec<f64>> = (0..joints)
            .map(|j| self.q.iter().map(|row| row[j]).collect())
            .collect();
        let second: Vec<Vec<f64>> = match self.kind {
            DemoKind::Samples => columns.iter().map(|y| spline_second(&x, y)).collect(),
            DemoKind::Keyframes => Vec::new(),
        };
        let mut out = Resampled {
            dt,
            q: Vec::with_capacity(steps + 1),
            qd: Vec::with_capacity(steps + 1),
            qdd: Vec::with_capacity(steps + 1),
        };
        let mut seg = 0;
        for k in 0..=steps {
            let t = k as f64 * dt;
            let (mut q, mut qd, mut qdd) =
                (vec![0.0; joints], vec![0.0; joints], vec![0.0; joints]);
            // Beyond the end by more than rounding: hold the last posture.
            if t > end * (1.0 + 1e-12) + 1e-12 {
                for j in 0..joints {
                    q[j] = columns[j][x.len() - 1];
                }
            } else {
                let t = t.min(end);
                while seg + 2 < x.len() && t > x[seg + 1] {
                    seg += 1;
                }
                let (x0, x1) = (x[seg], x[seg + 1]);
                let h = x1 - x0;
                for j in 0..joints {
                    let (y0, y1) = (columns[j][seg], columns[j][seg + 1]);
                    let v = match self.kind {
                        DemoKind::Samples => {
                            spline_at(t, x0, h, y0, y1, second[j][seg], second[j][seg + 1])
                        }
                        DemoKind::Keyframes => min_jerk_at(t, x0, h, y0, y1),
                    };
                    (q[j], qd[j], qdd[j]) = v;
                }
            }
            out.q.push(q);
            out.qd.push(qd);
            out.qdd.push(qdd);
        }
        out
    }
}

/// The second derivatives M of the natural cubic spline through (x, y)
/// (M = 0 at both ends), by the tridiagonal (Thomas) solve.
fn spline_second(x: &[f64], y: &[f64]) -> Vec<f64> {
    let n = x.len();
    let mut m = vec![0.0; n];
    if n < 3 {
        return m;
    }
    // Unknowns M[1..n-1]: h[i-1] M[i-1] + 2(h[i-1]+h[i]) M[i] + h[i] M[i+1] = r[i].
    let inner = n - 2;
    let mut diag = vec![0.0; inner];
    let mut upper = vec![0.0; inner];
    let mut rhs = vec![0.0; inner];
    for i in 1..n - 1 {
        let h0 = x[i] - x[i - 1];
        let h1 = x[i + 1] - x[i];
        let r = 6.0 * ((y[i + 1] - y[i]) / h1 - (y[i] - y[i - 1]) / h0);
        let (mut d, mut rr) = (2.0 * (h0 + h1), r);
        if i > 1 {
            // Eliminate the lower entry h0 with the previous row.
            let f = h0 / diag[i - 2];
            d -= f * upper[i - 2];
            rr -= f * rhs[i - 2];
        }
        diag[i - 1] = d;
        upper[i - 1] = h1;
        rhs[i - 1] = rr;
    }
    for i in (0..inner).rev() {
        let next = if i + 1 < inner { m[i + 2] } else { 0.0 };
        m[i + 1] = (rhs[i] - upper[i] * next) / diag[i];
    }
    m
}

/// The cubic spline on [x0, x0 + h] through y0, y1 with second derivatives
/// m0, m1 at the ends: position, velocity and acceleration at t.
fn spline_at(t: f64, x0: f64, h: f64, y0: f64, y1: f64, m0: f64, m1: f64) -> (f64, f64, f64) {
    let b = (t - x0) / h;
    let a = 1.0 - b;
    let q = a * y0 + b * y1 + ((a * a * a - a) * m0 + (b * b * b - b) * m1) * h * h / 6.0;
    let qd =
        (y1 - y0) / h - (3.0 * a * a - 1.0) / 6.0 * h * m0 + (3.0 * b * b - 1.0) / 6.0 * h * m1;
    let qdd = a * m0 + b * m1;
    (q, qd, qdd)
}

/// The minimum-jerk (quintic) segment from y0 at x0 to y1 at x0 + h, at rest
/// at both ends: position, velocity and acceleration at t.
fn min_jerk_at(t: f64, x0: f64, h: f64, y0: f64, y1: f64) -> (f64, f64, f64) {
    let s = ((t - x0) / h).clamp(0.0, 1.0);
    let d = y1 - y0;
    let (s2, s3) = (s * s, s * s * s);
    let q = y0 + d * (10.0 * s3 - 15.0 * s3 * s + 6.0 * s3 * s2);
    let qd = d / h * (30.0 * s2 - 60.0 * s3 + 30.0 * s2 * s2);
    let qdd = d / (h * h) * (60.0 * s - 180.0 * s2 + 120.0 * s3);
    (q, qd, qdd)
}

impl TaskFile {
    /// The task's demonstration in the order of `chain_joints` (the chain's
    /// controlled joints, base to tool): the CSV read and its columns
    /// selected, or the keyframes named by `joints` (default `chain_joints`).
    /// Keyframe problems are reported against the task file's `[demo]` keys.
    pub fn demonstration(&self, chain_joints: &[String]) -> Result<DemoCsv, TaskFileError> {
        match &self.demo {
            DemoSource::Csv(path) => read_csv(path)?.select(chain_joints),
            DemoSource::Keyframes {
                times,
                keyframes,
                joints,
            } => {
                let names = joints.clone().unwrap_or_else(|| chain_joints.to_vec());
                let mut demo = from_keyframes(times, keyframes, names).map_err(|e| {
                    let key = format!("demo.{}", e.key.as_deref().unwrap_or("keyframes"));
                    let message = if joints.is_none() && key == "demo.keyframes" {
                        format!(
                            "{} (the chain's controlled joints; name the columns with `joints`)",
                            e.message
                        )
                    } else {
                        e.message
                    };
                    self.error_at(&key, message)
                })?;
                demo.source = self.path.clone();
                demo.select(chain_joints)
            }
        }
    }
}
