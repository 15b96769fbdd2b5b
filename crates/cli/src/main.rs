//! `motorskill`: learn robot motor skills with episodic policy gradients
//! (Peters & Schaal, *Neural Networks* 21, 2008).
//!
//! Every error is printed as one line (`error: ...`, with its cause chain,
//! long values cut) and ends the program with exit code 2; a usage error is
//! the first paragraph of clap's message and a pointer to `--help`, also
//! exit code 2. A command stopped by SIGINT, SIGTERM or SIGHUP prints one
//! line and exits with 130, 143 or 129 ([`motorskill_io::signals`]); a
//! closed standard output ends quietly with 141
//! ([`motorskill_io::stdio`]).

use std::process::ExitCode;

use clap::{CommandFactory, Parser, Subcommand};
use motorskill_io::signals::{self, Interrupted};
use motorskill_io::stdio::{self, CLOSED_STDOUT_EXIT, StdoutError};
use motorskill_io::util::cut_long;

use motorskill_cli::commands::{
    accuracy, compare, estimate, learn, merge, optimum, plot, rollout, skill, slurm, tball,
};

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
    /// Learn a 1-DOF motor primitive with one method (Table 1).
    Learn(learn::LearnArgs),
    /// Compare the paper's five estimators and five parameter-space methods on both representations and tasks (Figs. 2-4).
    Compare(compare::CompareArgs),
    /// Join the shards of a sharded compare, tball or skill (--shard K/N) into the unsharded outputs.
    Merge(merge::MergeArgs),
    /// Print a Slurm job-array script that runs a compare, tball or skill as shards, then merges them.
    Slurm(slurm::SlurmArgs),
    /// Draw the Fig. 2-4 plots from an MCAP log written by learn or compare.
    Plot(plot::PlotArgs),
    /// Imitate a swing, then learn to hit a ball off a tee with the 7-DOF arm (Section 5.2).
    Tball(tball::TballArgs),
    /// Learn a skill on your own robot from a task file: any URDF chain, a demonstration, objectives (docs/skill.md).
    Skill(skill::SkillArgs),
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
    signals::install();
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => return usage_error(&e),
    };
    let result = match cli.command {
        Command::Learn(args) => learn::run(&args),
        Command::Compare(args) => compare::run(&args),
        Command::Merge(args) => merge::run(&args),
        Command::Slurm(args) => slurm::run(&args),
        Command::Plot(args) => plot::run(&args),
        Command::Tball(args) => tball::run(&args),
        Command::Skill(args) => skill::run(&args),
        Command::Optimum(args) => optimum::run(&args),
        Command::Rollout(args) => rollout::run(&args),
        Command::Estimate(args) => estimate::run(&args),
        Command::Accuracy(args) => accuracy::run(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => failure(&err),
    }
}

/// The exit of a failed command: quiet 141 for a closed stdout, one line
/// and the signal's code for an interruption, one line and 2 otherwise.
fn failure(err: &anyhow::Error) -> ExitCode {
    if err
        .chain()
        .any(|c| matches!(c.downcast_ref::<StdoutError>(), Some(StdoutError::Closed)))
        || broken_pipe(err)
    {
        return ExitCode::from(CLOSED_STDOUT_EXIT);
    }
    let line = cut_long(&motorskill_io::error_line(err));
    if let Some(i) = err.chain().find_map(|c| c.downcast_ref::<Interrupted>()) {
        stdio::err(&line);
        return ExitCode::from(i.signal.exit_code());
    }
    stdio::err(&format!("error: {line}"));
    ExitCode::from(2)
}

/// Whether `err` comes from writing into a pipe (or FIFO) whose reader went
/// away, e.g. `learn --log - | head -c 10`: the quiet exit 141 a shell
/// expects of a pipeline member, as for a closed stdout. The log and file
/// errors carry the OS's reason as text ([`motorskill_io::output::io_reason`]).
fn broken_pipe(err: &anyhow::Error) -> bool {
    let epipe = std::io::Error::from_raw_os_error(32).to_string();
    err.chain().any(|c| {
        c.downcast_ref::<std::io::Error>()
            .is_some_and(|e| e.kind() == std::io::ErrorKind::BrokenPipe)
            || (cfg!(unix) && c.to_string().contains(&epipe))
    })
}

/// One line for a usage error (exit 2); help and version go to stdout
/// (exit 0, or 2 if stdout cannot be written).
fn usage_error(e: &clap::Error) -> ExitCode {
    use clap::error::ErrorKind;
    let args: Vec<String> = std::env::args_os()
        .skip(1)
        .map(|a| a.to_string_lossy().into_owned())
        .collect();
    let sub = args
        .first()
        .filter(|a| Cli::command().find_subcommand(a.as_str()).is_some())
        .map(|a| format!("motorskill {a}"))
        .unwrap_or_else(|| "motorskill".to_string());
    match e.kind() {
        ErrorKind::DisplayHelp | ErrorKind::DisplayVersion => {
            return match stdio::out(&e.render().to_string()) {
                Ok(()) => ExitCode::SUCCESS,
                Err(StdoutError::Closed) => ExitCode::from(CLOSED_STDOUT_EXIT),
                Err(err) => {
                    stdio::err(&format!("error: {err}"));
                    ExitCode::from(2)
                }
            };
        }
        ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand | ErrorKind::MissingSubcommand => {
            let names: Vec<String> = Cli::command()
                .get_subcommands()
                .map(|c| c.get_name().to_string())
                .filter(|n| n != "help")
                .collect();
            stdio::err(&format!(
                "error: {sub} needs a command ({}); see '{sub} --help'",
                names.join(", ")
            ));
            return ExitCode::from(2);
        }
        _ => {}
    }
    let text = e.render().to_string();
    let first: Vec<&str> = text
        .lines()
        .take_while(|l| !l.trim().is_empty())
        .map(str::trim)
        .collect();
    let line = first.join(" ");
    let line = line.strip_prefix("error: ").unwrap_or(&line);
    stdio::err(&format!(
        "error: {}; see '{sub} --help'",
        cut_long(line.trim_end_matches(':'))
    ));
    ExitCode::from(2)
}
