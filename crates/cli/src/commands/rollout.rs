//! `motorskill rollout`: one rollout of a benchmark, written as CSV.

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;
use motorskill_estimators::learn::rollout_rng;
use motorskill_primitives::exploration::Exploration;
use motorskill_primitives::rollout::Rollout;
use motorskill_sim::benchmark::{Benchmark, PolicyKind, TaskKind};

use crate::settings::{parse_policy, parse_task};
use motorskill_io::limits::{
    MAX_SIGMA, MAX_THETA, MAX_THETA_BYTES, MIN_POSITIVE, check_range, read_text_limited,
};
use motorskill_io::output::{OutputFile, write_error};
use motorskill_io::stdio;

/// Arguments of `motorskill rollout`.
#[derive(Debug, Args)]
pub struct RolloutArgs {
    /// Movement representation: dmp or spline.
    #[arg(long, value_parser = parse_policy)]
    pub policy: PolicyKind,
    /// Task: reach or via.
    #[arg(long, value_parser = parse_task)]
    pub task: TaskKind,
    /// θ: a JSON array given inline (`--theta '[1, 2, …]'`) or a file holding
    /// one (or an object with "theta" or "theta_star", such as `optimum
    /// --json` prints); |θ_i| ≤ 1e12. Default: the initial θ0 of
    /// docs/definition.md §2.
    #[arg(long, value_name = "JSON|FILE", allow_hyphen_values = true)]
    pub theta: Option<String>,
    /// Exploration σ on the accelerations, in (0, 1e6]; without it the
    /// rollout is noise-free.
    #[arg(long, allow_negative_numbers = true)]
    pub sigma: Option<f64>,
    /// Exploration correlation ρ ∈ [0, 1) (with --sigma).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub rho: f64,
    /// Seed of the exploration noise.
    #[arg(long, default_value_t = 0, allow_negative_numbers = true)]
    pub seed: u64,
    /// Output CSV file (columns k, t, q, qd, qdd, reward): `-` for stdout, a
    /// device or FIFO written directly, a regular file replaced atomically
    /// (its mode kept) only once the whole rollout is finite and written.
    #[arg(long)]
    pub out: PathBuf,
}

/// Reads θ from a JSON file: an array, or an object with `theta` / `theta_star`.
pub fn read_theta(path: &std::path::Path) -> Result<Vec<f64>> {
    let text = read_text_limited(path, MAX_THETA_BYTES, "θ file")?;
    parse_theta(&text, &format!("θ file {}", path.display()))
}

/// θ from `--theta`: inline JSON (starting with `[` or `{`) or a file.
pub fn theta_arg(arg: &str) -> Result<Vec<f64>> {
    let t = arg.trim_start();
    if t.starts_with('[') || t.starts_with('{') {
        parse_theta(t, "--theta")
    } else {
        read_theta(std::path::Path::new(arg))
    }
}

/// Parses θ from JSON text (an array, or an object with `theta` /
/// `theta_star`); `what` names the source in messages. Every entry must be
/// a number with |θ_i| ≤ [`MAX_THETA`].
pub fn parse_theta(text: &str, what: &str) -> Result<Vec<f64>> {
    let v: serde_json::Value =
        serde_json::from_str(text).map_err(|e| anyhow::anyhow!("{what} is not valid JSON: {e}"))?;
    let arr = match &v {
        serde_json::Value::Array(_) => &v,
        serde_json::Value::Object(o) => o
            .get("theta")
            .or_else(|| o.get("theta_star"))
            .with_context(|| format!("{what} has no \"theta\" array"))?,
        _ => bail!("{what} must hold a JSON array of numbers"),
    };
    let arr = arr
        .as_array()
        .with_context(|| format!("θ in {what} is not an array"))?;
    arr.iter()
        .enumerate()
        .map(|(i, x)| {
            let v = x
                .as_f64()
                .with_context(|| format!("θ[{i}] in {what} is not a number"))?;
            if v.is_nan() || v.abs() > MAX_THETA {
                bail!("θ[{i}] in {what} is {v:e}: |θ_i| must be at most {MAX_THETA:e}");
            }
            Ok(v)
        })
        .collect()
}

/// Runs `motorskill rollout`.
pub fn run(args: &RolloutArgs) -> Result<()> {
    let bench = Benchmark::new(args.policy, args.task)?;
    let theta = match &args.theta {
        Some(p) => theta_arg(p)?,
        None => bench.theta0().to_vec(),
    };
    if args.sigma.is_none() && args.rho != 0.0 {
        bail!(
            "--rho {} needs --sigma: without exploration the rollout is noise-free",
            args.rho
        );
    }
    if let Some(s) = args.sigma {
        check_range("sigma", s, MIN_POSITIVE, MAX_SIGMA)?;
    }
    let noise = args
        .sigma
        .map(|s| Exploration::ar1(s, args.rho))
        .transpose()?;
    // Opened (and locked) before the work; the target is replaced only by
    // the commit below.
    let mut file = OutputFile::create(&args.out)?;
    let mut out = Rollout::default();
    match &noise {
        Some(ex) => {
            let mut rng = rollout_rng(args.seed, 0, 0);
            bench.rollout(&theta, Some((ex, &mut rng)), &mut out)?;
        }
        None => bench.rollout(
            &theta,
            None::<(&Exploration, &mut rand_chacha::ChaCha8Rng)>,
            &mut out,
        )?,
    }
    let total = out.total_reward();
    let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
    if !(total.is_finite()
        && finite(&out.q)
        && finite(&out.qd)
        && finite(&out.qdd)
        && finite(&out.rewards))
    {
        bail!(
            "the rollout diverged (return {total}, non-finite states or rewards): θ or sigma is too large; {} not written",
            args.out.display()
        );
    }
    let mut csv = String::from("k,t,q,qd,qdd,reward\n");
    for k in 0..out.len() {
        writeln!(
            csv,
            "{k},{},{},{},{},{}",
            out.t[k], out.q[k], out.qd[k], out.qdd[k], out.rewards[k]
        )?;
    }
    file.write_all(csv.as_bytes())
        .map_err(|e| write_error(&args.out, &e))?;
    let written = file.commit()?;
    stdio::err(&format!(
        "wrote {} steps to {} (return {total:.6})",
        out.len(),
        written.display(),
    ));
    Ok(())
}
