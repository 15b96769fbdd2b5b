//! `motorskill optimum`: the exact optimum θ* of a benchmark (SPEC 2.4).

use anyhow::Result;
use clap::Args;
use motorskill_sim::benchmark::{Benchmark, PolicyKind, TaskKind};

/// Arguments of `motorskill optimum`.
#[derive(Debug, Args)]
pub struct OptimumArgs {
    /// Movement representation: dmp or spline.
    #[arg(long, value_parser = parse_policy)]
    pub policy: PolicyKind,
    /// Task: reach (Eq. 51) or via (Eq. 52).
    #[arg(long, value_parser = parse_task)]
    pub task: TaskKind,
    /// Print one JSON object {"j0", "j_star", "theta_star"}.
    #[arg(long)]
    pub json: bool,
}

/// Parses a policy name for clap.
pub fn parse_policy(s: &str) -> Result<PolicyKind, String> {
    s.parse()
        .map_err(|e: motorskill_sim::benchmark::TaskError| e.to_string())
}

/// Parses a task name for clap.
pub fn parse_task(s: &str) -> Result<TaskKind, String> {
    s.parse()
        .map_err(|e: motorskill_sim::benchmark::TaskError| e.to_string())
}

/// Runs `motorskill optimum`.
pub fn run(args: &OptimumArgs) -> Result<()> {
    let bench = Benchmark::new(args.policy, args.task)?;
    let opt = bench.optimum()?;
    if args.json {
        let v = serde_json::json!({
            "policy": args.policy.name(),
            "task": args.task.name(),
            "j0": opt.j0,
            "j_star": opt.j_star,
            "theta_star": opt.theta_star,
        });
        println!("{v}");
    } else {
        println!("{} on {}: J(θ0) = {:.12e}", args.policy, args.task, opt.j0);
        println!(
            "{} on {}: J(θ*) = {:.12e}",
            args.policy, args.task, opt.j_star
        );
        let th: Vec<String> = opt.theta_star.iter().map(|v| format!("{v:.12e}")).collect();
        println!("θ* = [{}]", th.join(", "));
    }
    Ok(())
}
