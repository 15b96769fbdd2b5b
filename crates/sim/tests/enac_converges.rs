//! Issue #11's must-show for the paper's eNAC: with action-space
//! exploration at its tuned defaults on DMP reach (compare's σ, step and M,
//! `crates/sim/src/tuned.rs`) and the Fisher shrinkage option
//! (`PolicyGradient::fisher_shrinkage`, λ = 0.3), the median over the
//! evaluation seeds 0–9 of the rollouts to gap ≤ 1e-3 is at most 2 000
//! within compare's budget of 10⁴ rollouts (BENCHMARKS.md §1.2); plain
//! Table 5 does not get there, and the result does not depend on the
//! thread count.

use std::ops::ControlFlow;

use motorskill_estimators::learn::{
    FisherShrinkage, IterationInfo, LearnConfig, MethodKind, PolicyGradient, learn,
};
use motorskill_estimators::{Enac, EstimatorKind};
use motorskill_primitives::exploration::Exploration;
use motorskill_sim::BenchmarkTask;
use motorskill_sim::benchmark::{Benchmark, PolicyKind, TaskKind};
use motorskill_sim::tuned::{DEFAULT_BATCH, lookup};

/// λ of the must-show (BENCHMARKS.md §1.2: 0.2–0.4 all reach it).
const LAMBDA: f64 = 0.3;

fn task() -> BenchmarkTask {
    BenchmarkTask::new(Benchmark::new(PolicyKind::Dmp, TaskKind::Reach).unwrap()).unwrap()
}

/// eNAC at its tuned defaults on dmp reach, with or without the shrinkage.
fn enac(shrinkage: Option<f64>) -> PolicyGradient<Enac> {
    let row = lookup(
        PolicyKind::Dmp,
        TaskKind::Reach,
        MethodKind::Paper(EstimatorKind::Enac),
    )
    .unwrap();
    let p = row.params;
    let m = PolicyGradient::new(Enac::new(), Exploration::white(p.sigma).unwrap())
        .rollouts(p.batch.unwrap_or(DEFAULT_BATCH))
        .step(p.step.unwrap());
    match shrinkage {
        Some(lambda) => m.fisher_shrinkage(FisherShrinkage { lambda }),
        None => m,
    }
}

/// Rollouts at which the gap first reaches 1e-3 (+∞ if never within 10⁴).
fn rollouts_to_1e3(task: &BenchmarkTask, mut method: PolicyGradient<Enac>, seed: u64) -> f64 {
    let mut to3 = f64::INFINITY;
    let mut observer = |info: &IterationInfo<'_>| {
        if info.gap.unwrap() <= 1e-3 {
            to3 = info.rollouts as f64;
            return ControlFlow::Break(());
        }
        ControlFlow::Continue(())
    };
    let config = LearnConfig::default().budget(10_000).seed(seed);
    learn(task, &mut method, &config, &mut [&mut observer]).unwrap();
    to3
}

/// Median over seeds 0..10 (mean of the middle two, as compare's table).
fn median_to_1e3(task: &BenchmarkTask, shrinkage: Option<f64>) -> (f64, Vec<f64>) {
    let mut v: Vec<f64> = (0..10)
        .map(|s| rollouts_to_1e3(task, enac(shrinkage), s))
        .collect();
    let runs = v.clone();
    v.sort_by(f64::total_cmp);
    (0.5 * (v[4] + v[5]), runs)
}

#[test]
fn shrunk_enac_reaches_gap_1e3_on_dmp_reach_within_2000_rollouts() {
    let t = task();
    let (shrunk, runs) = median_to_1e3(&t, Some(LAMBDA));
    assert!(shrunk <= 2000.0, "median {shrunk}, per seed {runs:?}");
    let (plain, runs) = median_to_1e3(&t, None);
    assert!(
        plain > 2000.0,
        "plain Table 5: median {plain}, per seed {runs:?}"
    );
}

#[test]
fn shrunk_enac_does_not_depend_on_the_thread_count() {
    let t = task();
    let config = LearnConfig::default().budget(1500).seed(4);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| learn(&t, &mut enac(Some(LAMBDA)), &config, &mut []).unwrap())
    };
    let (a, b) = (run(1), run(2));
    assert_eq!(a.theta, b.theta);
    assert_eq!(a.history, b.history);
}
