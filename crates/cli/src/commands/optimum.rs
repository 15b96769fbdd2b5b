//! `motorskill optimum`: the exact optimum θ* of a benchmark (docs/definition.md §2.4), and
//! how hard it is for exact vanilla and natural gradient ascent
//! ([`motorskill_sim::conditioning`]).

use std::fmt::Write as _;

use anyhow::Result;
use clap::Args;
use motorskill_sim::benchmark::{Benchmark, PolicyKind, TaskKind};
use motorskill_sim::conditioning::{ExactAscent, conditioning};
use serde_json::{Value, json};

use crate::settings::{parse_policy, parse_task};
use motorskill_io::stdio::out;
use motorskill_sim::results::THRESHOLDS;

/// Arguments of `motorskill optimum`.
#[derive(Debug, Args)]
pub struct OptimumArgs {
    /// Movement representation: dmp or spline.
    #[arg(long, value_parser = parse_policy)]
    pub policy: PolicyKind,
    /// Task: reach (Eq. 51) or via (Eq. 52).
    #[arg(long, value_parser = parse_task)]
    pub task: TaskKind,
    /// Print one JSON object {"j0", "j_star", "theta_star", "conditioning"}.
    #[arg(long)]
    pub json: bool,
}

/// Runs `motorskill optimum`.
pub fn run(args: &OptimumArgs) -> Result<()> {
    let bench = Benchmark::new(args.policy, args.task)?;
    let opt = bench.optimum()?;
    let cond = conditioning(&bench, &THRESHOLDS)?;
    let mut text = String::new();
    if args.json {
        let v = json!({
            "policy": args.policy.name(),
            "task": args.task.name(),
            "j0": opt.j0,
            "j_star": opt.j_star,
            "theta_star": opt.theta_star,
            "conditioning": {
                "thresholds": cond.thresholds,
                "vanilla": ascent_json(&cond.vanilla),
                "natural": ascent_json(&cond.natural),
            },
        });
        writeln!(text, "{v}")?;
    } else {
        writeln!(
            text,
            "{} on {}: J(θ0) = {:.12e}",
            args.policy, args.task, opt.j0
        )?;
        writeln!(
            text,
            "{} on {}: J(θ*) = {:.12e}",
            args.policy, args.task, opt.j_star
        )?;
        let th: Vec<String> = opt.theta_star.iter().map(|v| format!("{v:.12e}")).collect();
        writeln!(text, "θ* = [{}]", th.join(", "))?;
        writeln!(
            text,
            "exact ascent, fewest updates with the best constant step:"
        )?;
        for (name, a) in [
            ("vanilla (A)", &cond.vanilla),
            ("natural (G⁻¹A)", &cond.natural),
        ] {
            let to: Vec<String> = cond
                .thresholds
                .iter()
                .zip(&a.to_gap)
                .map(|(thr, n)| match n {
                    Some((n, _)) => format!("{n} to gap {thr:e}"),
                    None => format!("never to gap {thr:e}"),
                })
                .collect();
            writeln!(
                text,
                "  {name:<15} condition {:.3e}, {}",
                a.condition,
                to.join(", ")
            )?;
        }
    }
    out(&text)?;
    Ok(())
}

/// JSON of one exact ascent: condition number, eigenvalues, the initial
/// gap's share along each eigenvector, and per
/// threshold the fewest updates (null if never) and the step used (as a
/// fraction of the stability limit 2/λ_max).
fn ascent_json(a: &ExactAscent) -> Value {
    json!({
        "condition": a.condition,
        "eigenvalues": a.eigenvalues,
        "gap_share": a.gap_share,
        "updates_to_gap": a.to_gap.iter().map(|t| t.map(|(n, _)| n)).collect::<Vec<_>>(),
        "step_fraction": a.to_gap.iter().map(|t| t.map(|(_, f)| f)).collect::<Vec<_>>(),
    })
}
