//! `motorskill`: learn robot motor skills with episodic policy gradients
//! (Peters & Schaal, *Neural Networks* 21, 2008).
//!
//! Every error is printed as one line (`error: ...`, with its cause chain) and
//! ends the program with exit code 2; clap's usage errors use the same code.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod estimate;
// Temporary until the lead wires the module into the commands.
#[cfg_attr(not(test), allow(dead_code))]
mod foxglove;
// Temporary until the lead wires the module into the commands.
#[cfg_attr(not(test), allow(dead_code))]
mod mcaplog;
// Temporary until the lead wires the module into the commands.
#[cfg_attr(not(test), allow(dead_code))]
mod plots;

/// Reinforcement learning of motor primitives with policy gradients.
#[derive(Debug, Parser)]
#[command(name = "motorskill", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Estimate a policy gradient from a rollout batch file (SPEC 3.1).
    Estimate(estimate::EstimateArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Estimate(args) => estimate::run(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {err:#}");
            ExitCode::from(2)
        }
    }
}
