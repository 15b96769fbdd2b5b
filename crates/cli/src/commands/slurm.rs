//! `motorskill slurm --shards N --out DIR -- compare|tball|skill [OPTIONS]`:
//! prints the Slurm job-array script of a sharded run and its merge
//! ([`motorskill_experiments::slurm`]), after checking the command's options
//! and the shard count as the shards will.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::{Args, FromArgMatches};

use motorskill_experiments::compare::{self, CompareOptions};
use motorskill_experiments::shard::{MAX_SHARDS, Shard};
use motorskill_experiments::slurm::SlurmScript;
use motorskill_experiments::tball_shard::seeds_of;
use motorskill_io::limits::check_count;

use super::skill::SkillArgs;
use super::tball::TballArgs;

/// Arguments of `motorskill slurm`.
#[derive(Debug, Args)]
pub struct SlurmArgs {
    /// Shards N: the array's tasks, one `--shard K/N` each.
    #[arg(long, allow_negative_numbers = true)]
    pub shards: u64,
    /// The sweep's folder: shard K writes DIR/shard-K, the merge
    /// DIR/merged (on a file system every node sees).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// CPUs of each array task; the shard's --threads.
    #[arg(long, default_value_t = 2, allow_negative_numbers = true)]
    pub cpus_per_task: u64,
    /// Time limit of each task (sbatch --time, e.g. 02:00:00).
    #[arg(long)]
    pub time: Option<String>,
    /// Partition (sbatch --partition).
    #[arg(long)]
    pub partition: Option<String>,
    /// Account (sbatch --account).
    #[arg(long)]
    pub account: Option<String>,
    /// A further sbatch option for every job, as one word (repeatable):
    /// --sbatch-option=--mem=4G --sbatch-option=--qos=long.
    #[arg(long, value_name = "OPTION", allow_hyphen_values = true)]
    pub sbatch_option: Vec<String>,
    /// Job name [default: motorskill-COMMAND].
    #[arg(long)]
    pub job_name: Option<String>,
    /// The motorskill executable the jobs run [default: this one].
    #[arg(long, value_name = "PATH")]
    pub motorskill: Option<PathBuf>,
    /// The sharded command and its options, after `--`: `compare [OPTIONS]`
    /// or `tball [OPTIONS]` (without --out, --shard and --threads, which the
    /// script sets, and without --log).
    #[arg(last = true, required = true, value_name = "COMMAND")]
    pub command: Vec<String>,
}

fn absolute_path(p: &str) -> Result<String> {
    Ok(std::path::absolute(p)
        .with_context(|| format!("invalid --task {p}"))?
        .display()
        .to_string())
}

/// Runs `motorskill slurm`: checks, then the script on stdout.
pub fn run(args: &SlurmArgs) -> Result<()> {
    check_count("shards", args.shards, 1, MAX_SHARDS as u64)?;
    check_count("cpus-per-task", args.cpus_per_task, 1, 4096)?;
    let (name, options) = args
        .command
        .split_first()
        .context("missing command after --")?;
    if name != "compare" && name != "tball" && name != "skill" {
        bail!("cannot shard `{name}`: motorskill slurm runs shards of compare, tball and skill");
    }
    // A shard's own options: the script sets them, or (a log) every task
    // would write the same file.
    for own in ["--out", "--shard", "--threads", "--log"] {
        if options
            .iter()
            .any(|o| o == own || o.starts_with(&format!("{own}=")))
        {
            bail!("invalid option {own} after --: the script sets it for every shard");
        }
    }
    for (flag, value) in [
        ("time", &args.time),
        ("partition", &args.partition),
        ("account", &args.account),
        ("job-name", &args.job_name),
    ] {
        if let Some(v) = value
            && (v.is_empty() || v.chars().any(char::is_control))
        {
            bail!("invalid --{flag} {v:?}: must be non-empty, on one line");
        }
    }
    for o in &args.sbatch_option {
        if !o.starts_with("--") || o.len() < 3 || o.chars().any(|c| c.is_control() || c == ' ') {
            bail!(
                "invalid --sbatch-option {o:?}: one sbatch option such as --mem=4G, without spaces"
            );
        }
    }
    let out = std::path::absolute(&args.out)
        .with_context(|| format!("invalid --out {}", args.out.display()))?;
    // The options parsed and checked as a shard will parse and check them.
    let mut words: Vec<String> = options.to_vec();
    words.extend([
        "--out".to_string(),
        out.join("shard-0").display().to_string(),
    ]);
    let invalid =
        |e: clap::Error| anyhow::anyhow!("invalid {name} options after --: {}", first_line(&e));
    if name == "compare" {
        let cmd = CompareOptions::augment_args(clap::Command::new("compare").no_binary_name(true));
        let matches = cmd.try_get_matches_from(&words).map_err(invalid)?;
        let opts = CompareOptions::from_arg_matches(&matches).map_err(invalid)?;
        compare::check_shards(&opts, args.shards as usize)?;
    } else if name == "skill" {
        let cmd = SkillArgs::augment_args(clap::Command::new("skill").no_binary_name(true));
        let matches = cmd.try_get_matches_from(&words).map_err(invalid)?;
        let opts = SkillArgs::from_arg_matches(&matches).map_err(invalid)?;
        let skill = motorskill_experiments::skill::run::Skill::load(
            &opts.task,
            &motorskill_experiments::skill::run::Overrides {
                method: opts.method,
                rollouts: opts.rollouts,
                seed: opts.seed,
                seeds: opts.seeds,
            },
        )?;
        let shard = Shard {
            index: 0,
            count: args.shards as usize,
        };
        motorskill_experiments::skill::output::seeds_of(shard, &skill)?;
    } else {
        let cmd = TballArgs::augment_args(clap::Command::new("tball").no_binary_name(true));
        let matches = cmd.try_get_matches_from(&words).map_err(invalid)?;
        let opts = TballArgs::from_arg_matches(&matches).map_err(invalid)?;
        let (opts, _) = super::tball::resolve_task(&opts)?;
        let shard = Shard {
            index: 0,
            count: args.shards as usize,
        };
        seeds_of(shard, opts.seeds(), opts.rollouts())?;
    }
    let motorskill = match &args.motorskill {
        Some(p) => std::path::absolute(p)
            .with_context(|| format!("invalid --motorskill {}", p.display()))?,
        None => std::env::current_exe().context("cannot find the motorskill executable")?,
    };
    // A task file named relative to here, named so that every job finds it.
    let mut command = args.command.clone();
    if name == "skill" {
        let mut i = 1;
        while i < command.len() {
            if command[i] == "--task" && i + 1 < command.len() {
                command[i + 1] = absolute_path(&command[i + 1])?;
                i += 1;
            } else if let Some(v) = command[i].strip_prefix("--task=") {
                command[i] = format!("--task={}", absolute_path(v)?);
            }
            i += 1;
        }
    }
    let script = SlurmScript {
        motorskill,
        command,
        shards: args.shards as usize,
        out,
        job_name: args
            .job_name
            .clone()
            .unwrap_or_else(|| format!("motorskill-{name}")),
        cpus_per_task: args.cpus_per_task as usize,
        time: args.time.clone(),
        partition: args.partition.clone(),
        account: args.account.clone(),
        extra: args.sbatch_option.clone(),
    };
    motorskill_io::stdio::out(&script.render())?;
    Ok(())
}

/// The first line of a clap error, without its `error: ` prefix.
fn first_line(e: &clap::Error) -> String {
    let text = e.render().to_string();
    let line = text.lines().next().unwrap_or_default();
    line.strip_prefix("error: ").unwrap_or(line).to_string()
}
