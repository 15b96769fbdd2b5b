//! The Slurm job-array script of a sharded sweep (`motorskill slurm`):
//! one array task per shard (`--array=0-(N-1)`, the task's
//! `SLURM_ARRAY_TASK_ID` as K of `--shard K/N`, its
//! `SLURM_CPUS_PER_TASK` as `--threads`), and a merge job that the array's
//! first task submits with `--dependency=afterok:` on the whole array, so it
//! starts once every shard has succeeded. The script is submitted as it is
//! printed (`sbatch FILE`); a failed or cancelled shard is re-run alone
//! with `sbatch --array=K FILE`, which submits the merge again. Nothing here
//! schedules anything: the shards are plain `motorskill` processes and
//! Slurm runs them.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// What the job array runs and where it writes.
#[derive(Debug, Clone, PartialEq)]
pub struct SlurmScript {
    /// The `motorskill` executable the jobs run (an absolute path on the
    /// cluster's file system).
    pub motorskill: PathBuf,
    /// The sharded command and its options, without `--out`, `--shard` and
    /// `--threads` (e.g. `["compare", "--seeds", "20"]`).
    pub command: Vec<String>,
    /// Shards N (array tasks).
    pub shards: usize,
    /// The sweep's folder: shard K writes `OUT/shard-K`, the merge
    /// `OUT/merged`.
    pub out: PathBuf,
    /// Slurm job name (the merge job's is it with `-merge`).
    pub job_name: String,
    /// CPUs of each array task (`--cpus-per-task`), the shard's `--threads`.
    pub cpus_per_task: usize,
    /// Time limit of each task (`--time`), if any.
    pub time: Option<String>,
    /// Partition (`--partition`), if any.
    pub partition: Option<String>,
    /// Account (`--account`), if any.
    pub account: Option<String>,
    /// Further `sbatch` options for every job (e.g. `--mem=4G`,
    /// `--qos=long`), each one word starting with `--`.
    pub extra: Vec<String>,
}

/// `text` as one word of a POSIX shell: unchanged if it holds only
/// characters no shell treats specially, else in single quotes.
pub fn shell_word(text: &str) -> String {
    let safe = |c: char| c.is_ascii_alphanumeric() || "-_./=:,+@%^".contains(c);
    if !text.is_empty() && text.chars().all(safe) {
        text.to_string()
    } else {
        format!("'{}'", text.replace('\'', r"'\''"))
    }
}

impl SlurmScript {
    /// The folder of shard `k`.
    pub fn shard_dir(&self, k: usize) -> PathBuf {
        self.out.join(format!("shard-{k}"))
    }

    /// The merged sweep's folder.
    pub fn merged_dir(&self) -> PathBuf {
        self.out.join("merged")
    }

    /// The merge job's command line.
    fn merge_command(&self) -> String {
        let mut words = vec![path_word(&self.motorskill), "merge".to_string()];
        words.extend((0..self.shards).map(|k| path_word(&self.shard_dir(k))));
        words.push("--out".into());
        words.push(path_word(&self.merged_dir()));
        words.join(" ")
    }

    /// The `#SBATCH` lines and `sbatch` options both jobs share.
    fn common(&self) -> Vec<String> {
        let mut v = Vec::new();
        if let Some(p) = &self.partition {
            v.push(format!("--partition={}", shell_word(p)));
        }
        if let Some(a) = &self.account {
            v.push(format!("--account={}", shell_word(a)));
        }
        if let Some(t) = &self.time {
            v.push(format!("--time={}", shell_word(t)));
        }
        v.extend(self.extra.iter().map(|o| shell_word(o)));
        v
    }

    /// The script, ready for `sbatch`.
    pub fn render(&self) -> String {
        let n = self.shards;
        let command: Vec<String> = self.command.iter().map(|w| shell_word(w)).collect();
        let shown = format!("motorskill {}", command.join(" "));
        let mut s = String::new();
        let _ = writeln!(s, "#!/bin/bash");
        let _ = writeln!(
            s,
            "# A motorskill sweep on Slurm, written by `motorskill slurm` (motorskill {}):",
            env!("CARGO_PKG_VERSION")
        );
        let _ = writeln!(s, "#   {shown}");
        let _ = writeln!(
            s,
            "# as {n} shards (one array task each, `--shard K/{n}` into {}/shard-K),",
            self.out.display()
        );
        let _ = writeln!(
            s,
            "# then `motorskill merge` into {} once every shard has succeeded.",
            self.merged_dir().display()
        );
        let _ = writeln!(s, "#");
        let _ = writeln!(s, "# Submit:              sbatch THIS_FILE");
        let _ = writeln!(
            s,
            "# Re-run shard K alone: sbatch --array=K THIS_FILE   (submits the merge again)"
        );
        let _ = writeln!(s, "# Merge by hand:       {}", self.merge_command());
        let _ = writeln!(s, "#SBATCH --job-name={}", shell_word(&self.job_name));
        let _ = writeln!(s, "#SBATCH --array=0-{}", n - 1);
        let _ = writeln!(s, "#SBATCH --ntasks=1");
        let _ = writeln!(s, "#SBATCH --cpus-per-task={}", self.cpus_per_task);
        for o in self.common() {
            let _ = writeln!(s, "#SBATCH {o}");
        }
        let _ = writeln!(s, "set -euo pipefail");
        let _ = writeln!(
            s,
            "k=\"${{SLURM_ARRAY_TASK_ID:?submit this script with sbatch}}\""
        );
        let _ = writeln!(
            s,
            "# The array's first task submits the merge, to start after every task of the array."
        );
        let _ = writeln!(s, "if [ \"$k\" = \"${{SLURM_ARRAY_TASK_MIN:-0}}\" ]; then");
        let mut merge = vec![
            "sbatch".to_string(),
            "--parsable".into(),
            format!(
                "--job-name={}",
                shell_word(&format!("{}-merge", self.job_name))
            ),
            "--dependency=\"afterok:${SLURM_ARRAY_JOB_ID}\"".into(),
            "--ntasks=1".into(),
            "--cpus-per-task=1".into(),
        ];
        merge.extend(self.common());
        merge.push(format!("--wrap={}", shell_word(&self.merge_command())));
        let _ = writeln!(s, "  {} \\", merge.join(" "));
        let _ = writeln!(
            s,
            "    || echo \"motorskill: could not submit the merge job; when every shard is done, run: {}\" >&2",
            double_quoted(&self.merge_command())
        );
        let _ = writeln!(s, "fi");
        let _ = writeln!(
            s,
            "exec {} {} --threads \"${{SLURM_CPUS_PER_TASK:-{}}}\" --shard \"$k/{n}\" --out {}/shard-\"$k\"",
            path_word(&self.motorskill),
            command.join(" "),
            self.cpus_per_task,
            path_word(&self.out),
        );
        s
    }
}

/// `text` for the inside of a shell's double quotes.
fn double_quoted(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        if matches!(c, '\\' | '"' | '$' | '`') {
            out.push('\\');
        }
        out.push(c);
    }
    out
}

fn path_word(p: &Path) -> String {
    shell_word(&p.to_string_lossy())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn script() -> SlurmScript {
        SlurmScript {
            motorskill: "/opt/motor skill/motorskill".into(),
            command: vec!["compare".into(), "--seeds".into(), "3".into()],
            shards: 4,
            out: "/scratch/sweep".into(),
            job_name: "motorskill-compare".into(),
            cpus_per_task: 2,
            time: Some("01:00:00".into()),
            partition: None,
            account: None,
            extra: vec!["--mem=4G".into()],
        }
    }

    #[test]
    fn shell_words() {
        assert_eq!(shell_word("a/b-c.d"), "a/b-c.d");
        assert_eq!(shell_word("it's"), r"'it'\''s'");
        assert_eq!(shell_word(""), "''");
        assert_eq!(shell_word("$HOME"), "'$HOME'");
    }

    #[test]
    fn array_and_merge() {
        let s = script().render();
        assert!(s.starts_with("#!/bin/bash\n"));
        assert!(s.contains("#SBATCH --array=0-3\n"));
        assert!(s.contains("#SBATCH --time=01:00:00\n"));
        assert!(s.contains("#SBATCH --mem=4G\n"));
        assert!(s.contains("--dependency=\"afterok:${SLURM_ARRAY_JOB_ID}\""));
        assert!(s.contains(
            "exec '/opt/motor skill/motorskill' compare --seeds 3 --threads \"${SLURM_CPUS_PER_TASK:-2}\" --shard \"$k/4\" --out /scratch/sweep/shard-\"$k\""
        ));
        assert!(s.contains("/scratch/sweep/shard-3 --out /scratch/sweep/merged"));
        // Every #SBATCH line comes before the first command (sbatch stops
        // reading directives there).
        let first_cmd = s.find("set -euo").unwrap();
        assert!(s.rfind("#SBATCH").unwrap() < first_cmd);
    }
}
