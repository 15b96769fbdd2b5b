//! `motorskill rollout`: one rollout of a benchmark, written as CSV.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;
use motorskill_estimators::learn::rollout_rng;
use motorskill_primitives::exploration::Exploration;
use motorskill_primitives::rollout::Rollout;
use motorskill_sim::benchmark::{Benchmark, PolicyKind, TaskKind};

use crate::output::{check_writable, write_atomic};
use crate::settings::{parse_policy, parse_task};

/// Arguments of `motorskill rollout`.
#[derive(Debug, Args)]
pub struct RolloutArgs {
    /// Movement representation: dmp or spline.
    #[arg(long, value_parser = parse_policy)]
    pub policy: PolicyKind,
    /// Task: reach or via.
    #[arg(long, value_parser = parse_task)]
    pub task: TaskKind,
    /// θ as a JSON array (or an object with "theta" or "theta_star", such as
    /// `optimum --json` prints). Default: the initial θ0 of docs/definition.md §2.
    #[arg(long)]
    pub theta: Option<PathBuf>,
    /// Exploration σ on the accelerations; without it the rollout is noise-free.
    #[arg(long, allow_negative_numbers = true)]
    pub sigma: Option<f64>,
    /// Exploration correlation ρ ∈ [0, 1) (with --sigma).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub rho: f64,
    /// Seed of the exploration noise.
    #[arg(long, default_value_t = 0, allow_negative_numbers = true)]
    pub seed: u64,
    /// Output CSV file (columns k, t, q, qd, qdd, reward).
    #[arg(long)]
    pub out: PathBuf,
}

/// Reads θ from a JSON file: an array, or an object with `theta` / `theta_star`.
pub fn read_theta(path: &std::path::Path) -> Result<Vec<f64>> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read θ file {}", path.display()))?;
    let v: serde_json::Value = serde_json::from_str(&text)
        .with_context(|| format!("θ file {} is not valid JSON", path.display()))?;
    let arr = match &v {
        serde_json::Value::Array(_) => &v,
        serde_json::Value::Object(o) => o
            .get("theta")
            .or_else(|| o.get("theta_star"))
            .with_context(|| format!("θ file {} has no \"theta\" array", path.display()))?,
        _ => bail!(
            "θ file {} must hold a JSON array of numbers",
            path.display()
        ),
    };
    let arr = arr
        .as_array()
        .with_context(|| format!("θ in {} is not an array", path.display()))?;
    arr.iter()
        .enumerate()
        .map(|(i, x)| {
            x.as_f64()
                .with_context(|| format!("θ[{i}] in {} is not a number", path.display()))
        })
        .collect()
}

/// Runs `motorskill rollout`.
pub fn run(args: &RolloutArgs) -> Result<()> {
    let bench = Benchmark::new(args.policy, args.task)?;
    let theta = match &args.theta {
        Some(p) => read_theta(p)?,
        None => bench.theta0().to_vec(),
    };
    if args.sigma.is_none() && args.rho != 0.0 {
        bail!(
            "--rho {} needs --sigma: without exploration the rollout is noise-free",
            args.rho
        );
    }
    let noise = args
        .sigma
        .map(|s| Exploration::ar1(s, args.rho))
        .transpose()?;
    check_writable(&args.out)?;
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
    let mut csv = String::from("k,t,q,qd,qdd,reward\n");
    for k in 0..out.len() {
        writeln!(
            csv,
            "{k},{},{},{},{},{}",
            out.t[k], out.q[k], out.qd[k], out.qdd[k], out.rewards[k]
        )?;
    }
    write_atomic(&args.out, csv.as_bytes())?;
    eprintln!(
        "wrote {} steps to {} (return {:.6})",
        out.len(),
        args.out.display(),
        out.total_reward()
    );
    Ok(())
}
