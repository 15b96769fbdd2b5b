//! Upper bounds of every count option and input file, checked before any
//! allocation, so that no option or file makes the program abort (they hold
//! with `ulimit -v 4000000`, 4 GB of address space): a value past its bound
//! is refused in one line.
//!
//! The bounds are far above what the paper's experiments use (batches of
//! 15-150 rollouts, budgets of 10⁴ rollouts, 10-20 seeds).

use std::io::Read;
use std::path::Path;

use anyhow::{Result, bail};

use crate::output::io_reason;

/// Most rollouts of a learning budget (`--rollouts`).
pub const MAX_ROLLOUTS: u64 = 1_000_000_000;
/// Most updates of a learning run (budget / rollouts per update): the loop
/// keeps a 40-byte summary of each.
pub const MAX_UPDATES: u64 = 10_000_000;
/// Most rollouts per update or estimate (`--batch`): a batch of the 1-DOF
/// benchmarks holds about 35 kB per rollout.
pub const MAX_BATCH: u64 = 100_000;
/// Most seeds (`--seeds`, `--tune-seeds`).
pub const MAX_SEEDS: u64 = 100_000;
/// Most worker threads (`--threads`; 0 means all cores).
pub const MAX_THREADS: u64 = 256;
/// Most batch sizes in one `accuracy --batch` list.
pub const MAX_LIST: usize = 1000;
/// Memory for rollout batches held at once (all threads together).
pub const BATCH_MEMORY_BYTES: u64 = 1 << 30;

/// Largest TOML settings file read (`--config`).
pub const MAX_CONFIG_BYTES: u64 = 1 << 20;
/// Largest batch file read (`estimate --input`).
pub const MAX_BATCH_FILE_BYTES: u64 = 256 << 20;
/// Largest θ file read (`rollout --theta`).
pub const MAX_THETA_BYTES: u64 = 1 << 20;
/// Largest URDF read (`tball --urdf`).
pub const MAX_URDF_BYTES: u64 = 16 << 20;
/// Largest MCAP log read (`plot`).
pub const MAX_LOG_BYTES: u64 = 512 << 20;

/// Largest exploration σ (and smallest, [`MIN_POSITIVE`]).
pub const MAX_SIGMA: f64 = 1e6;
/// Largest step size α or KL bound ε, fd δ, ridge or Tikhonov λ.
pub const MAX_SIZE: f64 = 1e12;
/// Smallest positive value of a float option that must be > 0.
pub const MIN_POSITIVE: f64 = 1e-300;
/// Largest |θ_i| accepted from a θ file or reached by learning.
pub const MAX_THETA: f64 = 1e12;

/// Refuses a count `value` of option `name` past `max` (or below `min`).
pub fn check_count(name: &str, value: u64, min: u64, max: u64) -> Result<()> {
    if value < min {
        bail!("invalid option {name}: {value}, must be at least {min}");
    }
    if value > max {
        bail!("invalid option {name}: {value}, above the limit {max}");
    }
    Ok(())
}

/// Refuses a float `value` of option `name` outside `[min, max]` (and any
/// non-finite value).
pub fn check_range(name: &str, value: f64, min: f64, max: f64) -> Result<()> {
    if !value.is_finite() || value < min || value > max {
        bail!(
            "invalid {name} {}: must lie in [{}, {}]",
            short(value),
            short(min),
            short(max)
        );
    }
    Ok(())
}

/// A float as a reader writes it: `1e300`, `2.5e-7`, `0`, `0.3`.
fn short(x: f64) -> String {
    if x != 0.0 && x.is_finite() && !(1e-4..1e6).contains(&x.abs()) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

/// Refuses worker threads past [`MAX_THREADS`].
pub fn check_threads(threads: usize) -> Result<()> {
    check_count("threads", threads as u64, 0, MAX_THREADS)
}

/// The threads that will actually run (`0` → all cores).
pub fn effective_threads(threads: usize) -> u64 {
    if threads == 0 {
        std::thread::available_parallelism().map_or(1, |n| n.get() as u64)
    } else {
        threads as u64
    }
}

/// Refuses rollout batches that would need more than
/// [`BATCH_MEMORY_BYTES`]: `in_flight` batches of `batch` rollouts of
/// `steps` steps and `params` parameters at once (scores and rewards as
/// f64, with room for a growing vector's doubling).
pub fn check_batch_memory(
    option: &str,
    batch: u64,
    in_flight: u64,
    steps: usize,
    params: usize,
) -> Result<()> {
    let per_rollout = (steps as u64) * (params as u64 + 1) * 8 * 2;
    let need = per_rollout
        .saturating_mul(batch)
        .saturating_mul(in_flight.max(1));
    if need > BATCH_MEMORY_BYTES {
        bail!(
            "invalid option {option}: {batch} rollouts × {} batch(es) at once need about {} MB, above the limit of {} MB (use a smaller batch or fewer threads)",
            in_flight.max(1),
            need >> 20,
            BATCH_MEMORY_BYTES >> 20
        );
    }
    Ok(())
}

/// Refuses a learning budget past [`MAX_ROLLOUTS`] or past
/// [`MAX_UPDATES`] updates of `per_update` rollouts.
pub fn check_budget(option: &str, rollouts: u64, per_update: u64) -> Result<()> {
    check_count(option, rollouts, 1, MAX_ROLLOUTS)?;
    let updates = rollouts / per_update.max(1);
    if updates > MAX_UPDATES {
        bail!(
            "invalid option {option}: {rollouts} rollouts make {updates} updates of {per_update}, above the limit of {MAX_UPDATES} updates"
        );
    }
    Ok(())
}

/// Reads at most `max` bytes of `path` (any kind of file, `/dev/zero`
/// included), refusing a longer one in one line; `what` names the file in
/// messages ("config file").
pub fn read_limited(path: &Path, max: u64, what: &str) -> Result<Vec<u8>> {
    let shown = path.display();
    if path.is_dir() {
        bail!("cannot read {what} {shown}: it is a directory");
    }
    let file = std::fs::File::open(path)
        .map_err(|e| anyhow::anyhow!("cannot read {what} {shown}: {}", io_reason(&e)))?;
    if let Ok(m) = file.metadata()
        && m.is_file()
        && m.len() > max
    {
        bail!(
            "{what} {shown} is too large: {} bytes, the limit is {max}",
            m.len()
        );
    }
    let mut bytes = Vec::new();
    file.take(max + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| anyhow::anyhow!("cannot read {what} {shown}: {}", io_reason(&e)))?;
    if bytes.len() as u64 > max {
        bail!("{what} {shown} is too large: more than {max} bytes");
    }
    Ok(bytes)
}

/// [`read_limited`] as UTF-8 text.
pub fn read_text_limited(path: &Path, max: u64, what: &str) -> Result<String> {
    let bytes = read_limited(path, max, what)?;
    String::from_utf8(bytes).map_err(|e| {
        anyhow::anyhow!(
            "cannot read {what} {}: not UTF-8 text (byte {})",
            path.display(),
            e.utf8_error().valid_up_to()
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_and_ranges_are_bounded() {
        assert!(check_count("batch", MAX_BATCH, 1, MAX_BATCH).is_ok());
        assert!(check_count("batch", MAX_BATCH + 1, 1, MAX_BATCH).is_err());
        assert!(check_count("batch", 0, 1, MAX_BATCH).is_err());
        assert!(check_range("sigma", f64::NAN, 0.0, 1.0).is_err());
        assert!(check_range("sigma", 2.0, 0.0, 1.0).is_err());
        assert!(check_range("sigma", 0.5, 0.0, 1.0).is_ok());
        assert!(check_batch_memory("batch", 1_000_000_000, 1, 201, 10).is_err());
        assert!(check_batch_memory("batch", 1500, 2, 201, 10).is_ok());
    }

    #[test]
    fn reads_stop_at_the_limit() {
        let err = read_limited(Path::new("/dev/zero"), 1000, "config file")
            .unwrap_err()
            .to_string();
        assert!(err.contains("too large"), "{err}");
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a");
        std::fs::write(&p, "12345").unwrap();
        assert_eq!(read_limited(&p, 5, "x").unwrap(), b"12345");
        assert!(read_limited(&p, 4, "x").is_err());
        assert!(read_limited(dir.path(), 4, "x").is_err());
    }
}
