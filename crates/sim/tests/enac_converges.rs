//! The paper's eNAC with the Fisher shrinkage option
//! (`PolicyGradient::fisher_shrinkage`, λ = 0.3) at its tuned defaults on
//! DMP reach (compare's σ, step and M, `crates/sim/src/tuned.rs`), evaluation
//! seeds 0–9, compare's budget of 10⁴ rollouts: the rollouts to gap ≤ 1e-3
//! in both statistics BENCHMARKS.md §1.2 gives — the median of the per-seed
//! first crossings (compare's table: 1 455, 6 of 10 seeds within 2 000, all
//! 10 within 10⁴) and the first crossing of the median curve (Fig. 4's:
//! 2 340) —, plain Table 5 far behind, and no dependence on the thread
//! count.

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

/// The gap after every update of one run (θ0's first), within compare's
/// budget of 10⁴ rollouts, as (rollouts used, gap); the run stops once it
/// has reached 1e-3 and used at least `until` rollouts.
fn gap_curve(
    task: &BenchmarkTask,
    mut method: PolicyGradient<Enac>,
    seed: u64,
    until: u64,
) -> Vec<(u64, f64)> {
    let mut curve = Vec::new();
    let mut crossed = false;
    let mut observer = |info: &IterationInfo<'_>| {
        curve.push((info.rollouts, info.gap.unwrap()));
        crossed |= info.gap.unwrap() <= 1e-3;
        if crossed && info.rollouts >= until {
            return ControlFlow::Break(());
        }
        ControlFlow::Continue(())
    };
    let config = LearnConfig::default().budget(10_000).seed(seed);
    learn(task, &mut method, &config, &mut [&mut observer]).unwrap();
    curve
}

/// Rollouts at which a curve first reaches 1e-3 (+∞ if it never does).
fn first_crossing(curve: &[(u64, f64)]) -> f64 {
    curve
        .iter()
        .find(|(_, gap)| *gap <= 1e-3)
        .map_or(f64::INFINITY, |(r, _)| *r as f64)
}

/// Rollouts to gap 1e-3 over the evaluation seeds 0–9 in the statistic of
/// compare's table (the median of the per-seed first crossings, unreached
/// counted as +∞, mean of the middle two), the per-seed crossings, and the
/// first crossing of the median curve (Fig. 4's: the median over seeds of
/// the gap after each update) if it crosses within the first `until`
/// rollouts (+∞ otherwise; the runs stop early to keep the test short).
struct ToGap {
    table: f64,
    per_seed: Vec<f64>,
    median_curve: f64,
}

fn to_1e3(task: &BenchmarkTask, shrinkage: Option<f64>, until: u64) -> ToGap {
    let curves: Vec<_> = (0..10)
        .map(|s| gap_curve(task, enac(shrinkage), s, until))
        .collect();
    let per_seed: Vec<f64> = curves.iter().map(|c| first_crossing(c)).collect();
    let mut sorted = per_seed.clone();
    sorted.sort_by(f64::total_cmp);
    let table = 0.5 * (sorted[4] + sorted[5]);
    // M is fixed, so update k has used the same rollouts in every seed.
    let len = curves.iter().map(Vec::len).min().unwrap();
    let median: Vec<(u64, f64)> = (0..len)
        .map(|k| {
            let mut g: Vec<f64> = curves.iter().map(|c| c[k].1).collect();
            g.sort_by(f64::total_cmp);
            (curves[0][k].0, 0.5 * (g[4] + g[5]))
        })
        .take_while(|(r, _)| *r <= until)
        .collect();
    ToGap {
        table,
        per_seed,
        median_curve: first_crossing(&median),
    }
}

#[test]
fn shrunk_enac_reaches_gap_1e3_on_dmp_reach_within_2000_rollouts() {
    let t = task();
    let shrunk = to_1e3(&t, Some(LAMBDA), 3000);
    let reached = |v: &[f64], max: f64| v.iter().filter(|r| **r <= max).count();
    // BENCHMARKS.md §1.2 states these numbers; they are exact (seeded).
    assert_eq!(shrunk.table, 1455.0, "per seed {:?}", shrunk.per_seed);
    assert_eq!(
        reached(&shrunk.per_seed, 2000.0),
        6,
        "{:?}",
        shrunk.per_seed
    );
    assert_eq!(reached(&shrunk.per_seed, 1e4), 10, "{:?}", shrunk.per_seed);
    assert_eq!(
        shrunk.median_curve, 2340.0,
        "the median curve crosses later"
    );
    eprintln!(
        "shrunk eNAC: table {} | seeds reaching within 10^4: {} | median curve {} | per seed {:?}",
        shrunk.table,
        reached(&shrunk.per_seed, 1e4),
        shrunk.median_curve,
        shrunk.per_seed
    );
    let plain = to_1e3(&t, None, 0);
    assert!(
        plain.table > 2000.0,
        "plain Table 5: median {}, per seed {:?}",
        plain.table,
        plain.per_seed
    );
    eprintln!(
        "plain eNAC: table {} | seeds reaching within 10^4: {} | per seed {:?}",
        plain.table,
        reached(&plain.per_seed, 1e4),
        plain.per_seed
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
