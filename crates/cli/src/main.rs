//! `motorskill`: learn robot motor skills with episodic policy gradients
//! (Peters & Schaal, *Neural Networks* 21, 2008).
//!
//! Every error is printed as one line (`error: ...`, with its cause chain) and
//! ends the program with exit code 2; clap's usage errors use the same code.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

use motorskill_cli::commands::{accuracy, compare, estimate, learn, optimum, plot, rollout, tball};

/// Reinforcement learning of motor primitives with policy gradients
/// (Peters & Schaal 2008).
#[derive(Debug, Parser)]
#[command(name = "motorskill", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Learn a 1-DOF motor primitive with one estimator (Table 1).
    Learn(learn::LearnArgs),
    /// Compare all five estimators on both representations and tasks (Figs. 2-4).
    Compare(compare::CompareArgs),
    /// Draw the Fig. 2-4 plots from an MCAP log written by learn or compare.
    Plot(plot::PlotArgs),
    /// Imitate a swing, then learn to hit a ball off a tee with the 7-DOF arm (Section 5.2).
    Tball(tball::TballArgs),
    /// Print the exact optimum θ* of a benchmark (docs/definition.md §2.4).
    Optimum(optimum::OptimumArgs),
    /// Run one rollout and write its trajectory as CSV.
    Rollout(rollout::RolloutArgs),
    /// Estimate a policy gradient from a rollout batch file (docs/definition.md §3.1).
    Estimate(estimate::EstimateArgs),
    /// Measure each estimator's error against the exact gradient, by rollouts per estimate.
    Accuracy(accuracy::AccuracyArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Learn(args) => learn::run(&args),
        Command::Compare(args) => compare::run(&args),
        Command::Plot(args) => plot::run(&args),
        Command::Tball(args) => tball::run(&args),
        Command::Optimum(args) => optimum::run(&args),
        Command::Rollout(args) => rollout::run(&args),
        Command::Estimate(args) => estimate::run(&args),
        Command::Accuracy(args) => accuracy::run(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {}", motorskill_cli::error_line(&err));
            ExitCode::from(2)
        }
    }
}
