//! Learn the DMP reach of Section 5.1 with eNAC from the tuned defaults.
//!
//! The whole program: build the 1-DOF benchmark (a DMP with θ0 = 0 that must
//! reach q = 1 with little acceleration, Eq. 51), look up the tuned eNAC
//! settings (σ = 0.3, α = 1, M = 15; BENCHMARKS.md §1), run the learning loop
//! of Table 1 for 1000 rollouts and print the final normalised gap
//! (J(θ*) − J(θ))/(J(θ*) − J(θ0)), which must fall below 1e-2.
//!
//! Run: `cargo run -p motorskill-examples --example learn_reach`

use motorskill_estimators::EstimatorKind;
use motorskill_estimators::learn::{LearnConfig, learn};
use motorskill_sim::BenchmarkTask;
use motorskill_sim::benchmark::{Benchmark, PolicyKind, TaskKind};
use motorskill_sim::tuned::lookup;

fn main() -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
    let (policy, task) = (PolicyKind::Dmp, TaskKind::Reach);
    let reach = BenchmarkTask::new(Benchmark::new(policy, task)?)?;
    let row = lookup(policy, task, EstimatorKind::Enac).ok_or("no tuned eNAC row")?;
    let mut enac = row.params().build()?;
    let config = LearnConfig::default().budget(1000).seed(1);
    let result = learn(&reach, &mut enac, &config, &mut [])?;
    let gap = result.final_gap.ok_or("the benchmark knows its optimum")?;
    let rollouts = result.rollouts;
    println!("eNAC on DMP reach: final gap {gap:.2e} after {rollouts} rollouts");
    assert!(gap < 1e-2, "the final gap {gap:.3e} is not below 1e-2");
    Ok(())
}
