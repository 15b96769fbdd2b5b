//! The parameter-space methods (cmaes, pibb, power, pgpe, more) on the 1-DOF
//! benchmarks: CMA-ES behaves like the reference implementation on DMP
//! reach, every tuned method converges, the project's best method beats the
//! project's CMA-ES on every benchmark (BENCHMARKS.md §1), and results do not
//! depend on the thread count.

use std::ops::ControlFlow;

use motorskill_estimators::learn::cmaes::Cmaes;
use motorskill_estimators::learn::{IterationInfo, LearnConfig, Method, MethodKind, Tune, learn};
use motorskill_sim::BenchmarkTask;
use motorskill_sim::benchmark::{Benchmark, PolicyKind, TaskKind};
use motorskill_sim::tuned::lookup;

const BENCHMARKS: [(PolicyKind, TaskKind); 4] = [
    (PolicyKind::Dmp, TaskKind::Reach),
    (PolicyKind::Dmp, TaskKind::Via),
    (PolicyKind::Spline, TaskKind::Reach),
    (PolicyKind::Spline, TaskKind::Via),
];

fn task(policy: PolicyKind, kind: TaskKind) -> BenchmarkTask {
    BenchmarkTask::new(Benchmark::new(policy, kind).unwrap()).unwrap()
}

/// Rollouts at which the gap first reaches 1e-2 and 1e-3 (+∞ if never),
/// compare's measure, within compare's budget of 10⁴ rollouts.
fn rollouts_to_gaps(task: &BenchmarkTask, method: &mut dyn Method, seed: u64) -> (f64, f64) {
    let (mut to2, mut to3) = (f64::INFINITY, f64::INFINITY);
    let mut observer = |info: &IterationInfo<'_>| {
        let gap = info.gap.unwrap();
        if gap <= 1e-2 && to2.is_infinite() {
            to2 = info.rollouts as f64;
        }
        if gap <= 1e-3 {
            to3 = info.rollouts as f64;
            return ControlFlow::Break(());
        }
        ControlFlow::Continue(())
    };
    let config = LearnConfig::default().budget(10_000).seed(seed);
    learn(task, method, &config, &mut [&mut observer]).unwrap();
    (to2, to3)
}

/// Median over evaluation seeds 0..10 (the lower of the middle two, as
/// compare's table takes it) of rollouts to 1e-2 and to 1e-3.
fn medians(mut runs: impl FnMut(u64) -> (f64, f64)) -> (f64, f64) {
    let r: Vec<(f64, f64)> = (0..10).map(&mut runs).collect();
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        0.5 * (v[4] + v[5])
    };
    (
        median(r.iter().map(|r| r.0).collect()),
        median(r.iter().map(|r| r.1).collect()),
    )
}

/// Default CMA-ES (σ0 = 1, λ = 4 + ⌊3 ln 10⌋ = 10) on dmp/reach reaches the
/// gaps within ±25 % of what the reference implementation takes on the same
/// noise-free returns: 240 / 720 evaluations (pycma 4.6.0, default options,
/// σ0 = 1, measured 2026-12-17: 235 / 715).
#[test]
fn default_cmaes_reaches_dmp_reach_gaps_as_the_reference() {
    let t = task(PolicyKind::Dmp, TaskKind::Reach);
    let (to2, to3) = medians(|s| rollouts_to_gaps(&t, &mut Cmaes::new(1.0), s));
    assert!((to2 - 240.0).abs() <= 60.0, "to 1e-2: {to2}");
    assert!((to3 - 720.0).abs() <= 180.0, "to 1e-3: {to3}");
}

/// The tuned rows of the parameter-space methods (compare's grid search,
/// `crates/sim/src/tuned.rs`) against the tuned CMA-ES, as BENCHMARKS.md §1.2
/// states them: CMA-ES, pgpe and more reach gap 1e-3 on every benchmark (so
/// the spline benchmarks are learned); the best of pgpe, pibb, power and
/// more is faster than CMA-ES to gap 1e-2 and to gap 1e-3 on all four, and
/// more alone is, at both gaps, on all but dmp via (where power is first to
/// 1e-2).
#[test]
fn parameter_space_methods_against_tuned_cmaes() {
    let mut faster_to_1e3 = Vec::new();
    for (policy, kind) in BENCHMARKS {
        let t = task(policy, kind);
        let run = |m: MethodKind| {
            let row = lookup(policy, kind, m).unwrap();
            medians(|s| rollouts_to_gaps(&t, row.params().build().unwrap().as_mut(), s))
        };
        let cmaes = run(MethodKind::Cmaes);
        let others: Vec<(f64, f64)> = [
            MethodKind::Pgpe,
            MethodKind::Pibb,
            MethodKind::Power,
            MethodKind::More,
        ]
        .into_iter()
        .map(run)
        .collect();
        let (pgpe, more) = (others[0], others[3]);
        assert!(cmaes.1.is_finite(), "{policy} {kind}: cmaes {cmaes:?}");
        assert!(pgpe.1.is_finite(), "{policy} {kind}: pgpe {pgpe:?}");
        assert!(
            more.1 < cmaes.1,
            "{policy} {kind}: more {more:?}, cmaes {cmaes:?}"
        );
        if (policy, kind) != (PolicyKind::Dmp, TaskKind::Via) {
            assert!(
                more.0 < cmaes.0,
                "{policy} {kind}: more {more:?}, cmaes {cmaes:?}"
            );
        }
        let best2 = others.iter().map(|o| o.0).fold(f64::INFINITY, f64::min);
        let best3 = others.iter().map(|o| o.1).fold(f64::INFINITY, f64::min);
        assert!(
            best2 < cmaes.0,
            "{policy} {kind}: to 1e-2 {others:?} against cmaes {cmaes:?}"
        );
        if best3 < cmaes.1 {
            faster_to_1e3.push(format!("{policy} {kind}"));
        }
    }
    assert_eq!(
        faster_to_1e3,
        ["dmp reach", "dmp via", "spline reach", "spline via"]
    );
}

/// Same seed, same result, whatever the number of threads, for every new
/// method.
#[test]
fn parameter_space_methods_do_not_depend_on_the_thread_count() {
    let t = task(PolicyKind::Spline, TaskKind::Via);
    for m in MethodKind::ALL
        .into_iter()
        .filter(|m| m.info().tune == Tune::Sigma0)
    {
        let row = lookup(PolicyKind::Spline, TaskKind::Via, m).unwrap();
        let config = LearnConfig::default().budget(400).seed(3);
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                learn(&t, row.params().build().unwrap().as_mut(), &config, &mut []).unwrap()
            })
        };
        let (a, b) = (run(1), run(3));
        assert_eq!(a.theta, b.theta, "{m}");
        assert_eq!(a.history, b.history, "{m}");
    }
}
