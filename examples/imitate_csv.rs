//! Imitate a demonstrated movement read from a CSV file, then refine it by
//! reinforcement learning (the recipe of Section 5.2: one-shot imitation
//! first, eNAC after).
//!
//! 1. Read a demonstration `t,q,qd,qdd` (one header line, then one row per
//!    sample at a fixed interval, the first row being the start of the
//!    movement) with plain std.
//! 2. Fit the DMP of the 1-DOF reach benchmark to it by one-shot imitation
//!    ([`fit_dmp`], ridge regression of the demonstrated accelerations).
//! 3. Wrap the benchmark in a small [`Task`] whose initial θ is the fitted θ
//!    instead of θ0 = 0, and refine it with eNAC (tuned σ and α) on the
//!    learning loop.
//!
//! The bundled `examples/data/reach_demo.csv` is a minimum-jerk reach from 0
//! to 1 over 1 s (`q = 10s³ − 15s⁴ + 6s⁵`, `s = t/1 s`, with its exact first
//! and second derivatives), sampled at dt = 0.01 s for the H/2 = 100 steps of
//! the movement and held at rest at 1 up to t = 2 s (201 rows). It was written
//! by a ten-line Python script that prints these formulas with 9 decimals at
//! t = 0, 0.01, …, 2 s (the script is not shipped). A
//! minimum-jerk reach is close to, but not, the reach benchmark's optimum
//! (minimum squared acceleration, Eq. 51), so the imitation starts with a
//! small gap that learning reduces.
//!
//! The program prints the normalised gap of the benchmark (relative to θ0 = 0)
//! after imitation and after learning, and fails unless learning halved it.
//!
//! Run: `cargo run -p motorskill-examples --example imitate_csv [-- FILE.csv]`

use std::error::Error;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use motorskill_estimators::learn::{LearnConfig, Sample, Task, TaskError, learn};
use motorskill_estimators::{EstimatorKind, StepRule};
use motorskill_primitives::exploration::Exploration;
use motorskill_primitives::imitation::{Demonstration, FitMethod, fit_dmp};
use motorskill_sim::BenchmarkTask;
use motorskill_sim::benchmark::{Benchmark, PolicyKind, Representation, TaskKind};
use motorskill_sim::tuned::lookup;
use rand_chacha::ChaCha8Rng;

/// The bundled demonstration.
const DEFAULT_CSV: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/data/reach_demo.csv");

/// Reads a demonstration from a CSV file with the header `t,q,qd,qdd` and
/// equally spaced times.
fn read_demonstration(path: &Path) -> Result<Demonstration, Box<dyn Error>> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let (header_index, header) = lines
        .next()
        .ok_or_else(|| format!("{}: the file is empty", path.display()))?;
    let columns: Vec<&str> = header.split(',').map(str::trim).collect();
    if columns != ["t", "q", "qd", "qdd"] {
        return Err(format!(
            "{}:{}: expected the header `t,q,qd,qdd`, found `{header}`",
            path.display(),
            header_index + 1
        )
        .into());
    }
    let (mut t, mut q, mut qd, mut qdd) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut line_numbers = Vec::new();
    for (i, line) in lines {
        line_numbers.push(i + 1);
        let at = format!("{}:{}", path.display(), i + 1);
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if fields.len() != 4 {
            return Err(format!("{at}: expected 4 fields, found {}", fields.len()).into());
        }
        let mut values = [0.0; 4];
        for (v, (name, field)) in values.iter_mut().zip(columns.iter().zip(&fields)) {
            *v = field
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| format!("{at}: {name} = `{field}` is not a finite number"))?;
        }
        t.push(values[0]);
        q.push(values[1]);
        qd.push(values[2]);
        qdd.push(values[3]);
    }
    if t.len() < 2 {
        return Err(format!("{}: at least 2 samples are needed", path.display()).into());
    }
    let dt = t[1] - t[0];
    if let Some(k) = (1..t.len()).find(|&k| ((t[k] - t[k - 1]) - dt).abs() > 1e-6 * dt.abs()) {
        return Err(format!(
            "{}:{}: the times are not equally spaced (step {:.6} s, the first step is {dt:.6} s)",
            path.display(),
            line_numbers[k],
            t[k] - t[k - 1]
        )
        .into());
    }
    Ok(Demonstration::new(dt, q, qd, qdd).map_err(|e| format!("{}: {e}", path.display()))?)
}

/// The reach benchmark started from the imitated θ: everything but the
/// initial parameters is the benchmark's.
struct ImitatedReach {
    benchmark: BenchmarkTask,
    theta: Vec<f64>,
}

impl Task for ImitatedReach {
    fn num_params(&self) -> usize {
        self.benchmark.num_params()
    }
    fn num_steps(&self) -> usize {
        self.benchmark.num_steps()
    }
    fn initial_theta(&self) -> Vec<f64> {
        self.theta.clone()
    }
    fn explore(
        &self,
        theta: &[f64],
        exploration: &Exploration,
        rng: &mut ChaCha8Rng,
    ) -> Result<Sample, TaskError> {
        self.benchmark.explore(theta, exploration, rng)
    }
    fn evaluate(&self, theta: &[f64]) -> Result<(f64, u64), TaskError> {
        self.benchmark.evaluate(theta)
    }
    fn gap(&self, noise_free_return: f64) -> Option<f64> {
        self.benchmark.gap(noise_free_return)
    }
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("imitate_csv: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run() -> Result<(), Box<dyn Error>> {
    let path = std::env::args_os()
        .nth(1)
        .map_or_else(|| PathBuf::from(DEFAULT_CSV), PathBuf::from);
    let demo = read_demonstration(&path)?;
    println!(
        "demonstration: {} ({} samples, dt = {} s, {:.2} s)",
        path.display(),
        demo.q().len(),
        demo.dt(),
        demo.duration()
    );

    let (policy, kind) = (PolicyKind::Dmp, TaskKind::Reach);
    let benchmark = BenchmarkTask::new(Benchmark::new(policy, kind)?)?;
    let Representation::Dmp(dmp) = benchmark.benchmark().policy() else {
        return Err("the DMP benchmark has no DMP".into());
    };
    let theta = fit_dmp(dmp, &demo, FitMethod::default())?;
    let task = ImitatedReach { benchmark, theta };

    let row = lookup(policy, kind, EstimatorKind::Enac).ok_or("no tuned eNAC row")?;
    let mut enac = row.params().build()?;
    let config = LearnConfig::default().budget(600).seed(3);
    let result = learn(&task, &mut enac, &config, &mut [])?;
    // The loop evaluates the initial θ (the imitation) before the first update.
    let imitated = result.history[0].gap.ok_or("no optimum")?;
    let learned = result.final_gap.ok_or("no optimum")?;
    println!("after imitation: gap {imitated:.3e} (θ0 = 0 has gap 1)");
    let step = match row.params.step {
        Some(StepRule::Fixed { alpha }) => format!("α = {alpha}"),
        Some(StepRule::NaturalKl { epsilon }) => format!("KL bound ε = {epsilon}"),
        None => "no step rule".into(),
    };
    println!(
        "after learning:  gap {learned:.3e} ({} rollouts of eNAC, σ = {}, {step})",
        result.rollouts, row.params.sigma
    );

    if learned >= 0.5 * imitated {
        return Err(format!(
            "learning did not halve the gap of the imitation ({imitated:.3e} → {learned:.3e})"
        )
        .into());
    }
    Ok(())
}
