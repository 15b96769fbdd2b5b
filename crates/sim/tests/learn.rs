//! Behaviour tests of the learning loop of Table 1 (`motorskill_sim::learn`):
//! bit-identical results for any thread count, PEGASUS stream reuse
//! (Section 5.1), eNAC convergence on dmp/reach, typed errors for bad options,
//! and observers.

use std::collections::BTreeMap;
use std::ops::ControlFlow;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use motorskill_estimators::{EstimatorKind, Regularization, StepRule};
use motorskill_primitives::exploration::Exploration;
use motorskill_sim::benchmark::{Benchmark, PolicyKind, TaskError, TaskKind};
use motorskill_sim::learn::{
    BenchmarkTask, IterationInfo, LearnConfig, LearnError, LearnResult, Observer, Sample, Task,
    learn, rollout_rng,
};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

fn dmp_reach() -> BenchmarkTask {
    BenchmarkTask::new(Benchmark::new(PolicyKind::Dmp, TaskKind::Reach).unwrap()).unwrap()
}

/// The defaults of the command line for dmp/reach: σ = 1, M = 15, KL ε = 2,
/// 1000 rollouts.
fn enac_config(seed: u64) -> LearnConfig {
    LearnConfig {
        estimator: EstimatorKind::Enac,
        rollouts_per_update: 15,
        budget: 1000,
        exploration: Exploration::white(1.0).unwrap(),
        step: StepRule::NaturalKl { epsilon: 2.0 },
        seed,
        pegasus: false,
        fd_delta: 1.0,
        regularization: Regularization::None,
        tv_segments: None,
    }
}

fn config(estimator: EstimatorKind) -> LearnConfig {
    let step = match estimator {
        EstimatorKind::Fd => StepRule::Fixed { alpha: 1e-3 },
        e if e.is_natural() => StepRule::NaturalKl { epsilon: 2.0 },
        _ => StepRule::Fixed { alpha: 1e-3 },
    };
    LearnConfig {
        estimator,
        rollouts_per_update: 20,
        budget: 200,
        step,
        ..enac_config(7)
    }
}

fn run(task: &dyn Task, cfg: &LearnConfig) -> LearnResult {
    learn(task, cfg, &mut []).unwrap()
}

fn in_pool<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(f)
}

fn bits(r: &LearnResult) -> Vec<u64> {
    let mut v: Vec<u64> = r.theta.iter().map(|x| x.to_bits()).collect();
    v.push(r.final_return.to_bits());
    for h in &r.history {
        v.extend([h.iteration, h.rollouts, h.noise_free_return.to_bits()]);
        v.push(h.gap.map_or(u64::MAX, f64::to_bits));
    }
    v
}

/// Same seed, same result, bit for bit, with 1, 2 and 3 worker threads.
#[test]
fn results_do_not_depend_on_thread_count() {
    let task = dmp_reach();
    for est in [
        EstimatorKind::Enac,
        EstimatorKind::Gpomdp,
        EstimatorKind::Fd,
    ] {
        let cfg = config(est);
        let one = in_pool(1, || run(&task, &cfg));
        assert_eq!(one.history.len(), 11, "{est}");
        assert_eq!(one.rollouts, 200, "{est}");
        assert!(
            one.final_return > one.history[0].noise_free_return,
            "{est} did not improve"
        );
        for threads in [2, 3] {
            let other = in_pool(threads, || run(&task, &cfg));
            assert_eq!(bits(&one), bits(&other), "{est} with {threads} threads");
            assert_eq!(one, other, "{est} with {threads} threads");
        }
        // A different seed gives a different run (the seed is used).
        let other = run(
            &task,
            &LearnConfig {
                seed: 8,
                ..cfg.clone()
            },
        );
        assert_ne!(one.theta, other.theta, "{est}: seed ignored");
    }
}

/// A task that records, per θ it is explored at, the first 64-bit draw of
/// each rollout's random stream (drawn from a clone, so the rollout itself
/// is unaffected), and counts rollouts.
struct Recording {
    inner: BenchmarkTask,
    first_draws: Mutex<BTreeMap<Vec<u64>, Vec<u64>>>,
    explores: AtomicUsize,
    evaluations: AtomicUsize,
}

impl Recording {
    fn new() -> Self {
        Self {
            inner: dmp_reach(),
            first_draws: Mutex::new(BTreeMap::new()),
            explores: AtomicUsize::new(0),
            evaluations: AtomicUsize::new(0),
        }
    }

    /// First draws grouped by iteration (each group sorted), in the order the
    /// θs were visited, given the θ history.
    fn draws_by_theta(&self, thetas: &[Vec<f64>]) -> Vec<Vec<u64>> {
        let map = self.first_draws.lock().unwrap();
        thetas
            .iter()
            .map(|t| {
                let key: Vec<u64> = t.iter().map(|x| x.to_bits()).collect();
                let mut v = map.get(&key).cloned().unwrap_or_default();
                v.sort_unstable();
                v
            })
            .collect()
    }
}

impl Task for Recording {
    fn num_params(&self) -> usize {
        self.inner.num_params()
    }
    fn num_steps(&self) -> usize {
        self.inner.num_steps()
    }
    fn initial_theta(&self) -> Vec<f64> {
        self.inner.initial_theta()
    }
    fn explore(
        &self,
        theta: &[f64],
        exploration: &Exploration,
        rng: &mut ChaCha8Rng,
    ) -> Result<Sample, TaskError> {
        let first = rng.clone().next_u64();
        let key: Vec<u64> = theta.iter().map(|x| x.to_bits()).collect();
        self.first_draws
            .lock()
            .unwrap()
            .entry(key)
            .or_default()
            .push(first);
        self.explores.fetch_add(1, Ordering::Relaxed);
        self.inner.explore(theta, exploration, rng)
    }
    fn evaluate(&self, theta: &[f64]) -> Result<(f64, u64), TaskError> {
        self.evaluations.fetch_add(1, Ordering::Relaxed);
        self.inner.evaluate(theta)
    }
    fn gap(&self, j: f64) -> Option<f64> {
        self.inner.gap(j)
    }
}

/// Records θ after every update.
struct Thetas(Vec<Vec<f64>>);

impl Observer for Thetas {
    fn observe(&mut self, info: &IterationInfo<'_>) -> ControlFlow<()> {
        self.0.push(info.theta.to_vec());
        ControlFlow::Continue(())
    }
}

/// With PEGASUS every iteration's rollout m reuses stream (seed, 0, m);
/// without it, iteration i uses (seed, i, m) (learn.rs, Reproducibility).
#[test]
fn pegasus_reuses_random_streams() {
    let m = 15;
    let base = LearnConfig {
        budget: 4 * m,
        ..enac_config(3)
    };
    let expected = |iteration: u64| {
        let mut v: Vec<u64> = (0..m as u32)
            .map(|r| rollout_rng(base.seed, iteration, r).next_u64())
            .collect();
        v.sort_unstable();
        v
    };
    let mut results = Vec::new();
    for pegasus in [true, false] {
        let task = Recording::new();
        let cfg = LearnConfig {
            pegasus,
            ..base.clone()
        };
        let mut thetas = Thetas(Vec::new());
        let res = learn(&task, &cfg, &mut [&mut thetas]).unwrap();
        assert_eq!(res.iterations, 4);
        assert_eq!(task.explores.load(Ordering::Relaxed), 4 * m);
        // θ after update i is where iteration i + 1 explored.
        let draws = task.draws_by_theta(&thetas.0[..4]);
        for (i, d) in draws.iter().enumerate() {
            assert_eq!(d.len(), m, "iteration {}", i + 1);
            let stream = if pegasus { 0 } else { i as u64 + 1 };
            assert_eq!(
                *d,
                expected(stream),
                "pegasus={pegasus}, iteration {}",
                i + 1
            );
        }
        if pegasus {
            assert!(
                draws.windows(2).all(|w| w[0] == w[1]),
                "PEGASUS draws differ"
            );
        } else {
            assert!(
                draws.windows(2).all(|w| w[0] != w[1]),
                "streams reused without PEGASUS"
            );
        }
        results.push(res);
    }
    // Different streams, different runs.
    assert_ne!(results[0].theta, results[1].theta);
    assert_ne!(results[0].history, results[1].history);
}

/// eNAC at the command-line defaults of dmp/reach (σ = 1, M = 15, KL ε = 2,
/// 1000 rollouts) closes the normalised gap to below 0.05 for several seeds.
/// (Measured: seeds 0, 1, 2 reach 5.6e-3, 3.0e-3, 3.2e-3; the bound leaves a wide margin for the noise
/// of a 66-update run while still failing for a loop that does not learn.)
#[test]
fn enac_learns_dmp_reach() {
    let task = dmp_reach();
    for seed in [0, 1, 2] {
        let res = run(&task, &enac_config(seed));
        let gap = res.final_gap.unwrap();
        assert_eq!(res.rollouts, 990, "seed {seed}");
        assert_eq!(res.iterations, 66);
        assert!(gap >= 0.0, "seed {seed}: negative gap {gap}");
        assert!(gap <= 0.05, "seed {seed}: gap {gap}");
        assert_eq!(res.history[0].gap, Some(1.0));
    }
}

/// The option named by an `InvalidOption` error, and its reason.
fn invalid_option(r: Result<LearnResult, LearnError>) -> (&'static str, String) {
    match r {
        Err(LearnError::InvalidOption { name, reason }) => (name, reason),
        other => panic!("expected InvalidOption, got {other:?}"),
    }
}

/// Whether an `InvalidOption` error names an option containing `what`.
fn names(r: Result<LearnResult, LearnError>, what: &str) -> bool {
    let (name, reason) = invalid_option(r);
    assert!(!reason.is_empty());
    name.contains(what)
}

/// Bad options are typed errors, raised before any rollout.
#[test]
fn bad_options_are_typed_errors() {
    let task = Recording::new();
    let go = |cfg: LearnConfig| learn(&task, &cfg, &mut []);
    let base = enac_config(0);
    assert!(names(
        go(LearnConfig {
            budget: 0,
            ..base.clone()
        }),
        "budget"
    ));
    assert!(names(
        go(LearnConfig {
            rollouts_per_update: 0,
            ..base.clone()
        }),
        "per update"
    ));
    // eNAC needs M ≥ K + 1 = 11 without regularisation; 11 is accepted.
    let (name, reason) = invalid_option(go(LearnConfig {
        rollouts_per_update: 10,
        ..base.clone()
    }));
    assert!(
        name.contains("per update") && reason.contains("11"),
        "{name}: {reason}"
    );
    assert!(
        go(LearnConfig {
            rollouts_per_update: 11,
            budget: 11,
            ..base.clone()
        })
        .is_ok()
    );
    // With Tikhonov regularisation fewer rollouts are fine.
    let ridge = LearnConfig {
        rollouts_per_update: 5,
        budget: 5,
        regularization: Regularization::Tikhonov { lambda: 1e-3 },
        ..base.clone()
    };
    assert!(go(ridge).is_ok());
    // Budget smaller than one update.
    assert!(names(
        go(LearnConfig {
            budget: 14,
            ..base.clone()
        }),
        "budget"
    ));
    // fd has no Fisher matrix: no KL step.
    let fd = LearnConfig {
        estimator: EstimatorKind::Fd,
        ..base.clone()
    };
    assert!(names(go(fd.clone()), "step"));
    let fd_fixed = LearnConfig {
        step: StepRule::Fixed { alpha: 1e-3 },
        ..fd
    };
    assert!(names(
        go(LearnConfig {
            fd_delta: 0.0,
            ..fd_fixed.clone()
        }),
        "fd-delta"
    ));
    assert!(names(
        go(LearnConfig {
            fd_delta: f64::NAN,
            ..fd_fixed.clone()
        }),
        "fd-delta"
    ));
    // Non-finite or non-positive step sizes.
    for step in [
        StepRule::Fixed { alpha: f64::NAN },
        StepRule::Fixed {
            alpha: f64::INFINITY,
        },
        StepRule::Fixed { alpha: -1.0 },
        StepRule::NaturalKl { epsilon: f64::NAN },
        StepRule::NaturalKl {
            epsilon: f64::INFINITY,
        },
        StepRule::NaturalKl { epsilon: 0.0 },
    ] {
        assert!(
            names(
                go(LearnConfig {
                    step,
                    ..base.clone()
                }),
                "step"
            ),
            "{step:?}"
        );
    }
    // Bad regularisation.
    let bad_reg = LearnConfig {
        regularization: Regularization::Tikhonov { lambda: -1.0 },
        ..base.clone()
    };
    assert!(names(go(bad_reg), "regularization"));
    // Time segments: enac-tv only, 1..=S.
    let segs = |estimator, n| LearnConfig {
        estimator,
        tv_segments: Some(n),
        ..base.clone()
    };
    assert!(names(go(segs(EstimatorKind::Enac, 5)), "tv-segments"));
    assert!(names(go(segs(EstimatorKind::EnacTv, 0)), "tv-segments"));
    assert!(names(
        go(segs(EstimatorKind::EnacTv, task.num_steps() + 1)),
        "tv-segments"
    ));
    // Only the two accepted runs explored (11 + 5 rollouts).
    assert_eq!(task.explores.load(Ordering::Relaxed), 16);
}

/// A learning rate far too large makes θ or J leave the finite numbers:
/// `LearnError::Diverged`, not a panic or a NaN result.
#[test]
fn diverging_step_is_reported() {
    let task = dmp_reach();
    let cfg = LearnConfig {
        estimator: EstimatorKind::Gpomdp,
        step: StepRule::Fixed { alpha: 1e150 },
        ..enac_config(0)
    };
    match learn(&task, &cfg, &mut []) {
        Err(LearnError::Diverged { iteration }) => assert!(iteration >= 1),
        other => panic!("expected Diverged, got {other:?}"),
    }
}

/// An observer that breaks after 3 updates stops the run there; every update
/// costs exactly M rollouts.
#[test]
fn observer_stops_run_and_sees_rollout_counts() {
    let task = Recording::new();
    let cfg = enac_config(0);
    let m = cfg.rollouts_per_update as u64;
    let mut seen: Vec<(u64, u64, usize)> = Vec::new();
    let mut stop = |info: &IterationInfo<'_>| {
        seen.push((info.iteration, info.rollouts, info.rollout_returns.len()));
        assert_eq!(info.theta.len(), 10);
        if info.iteration == 3 {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    };
    // A second observer sees the same calls.
    let mut count = 0usize;
    let mut counter = |_: &IterationInfo<'_>| {
        count += 1;
        ControlFlow::Continue(())
    };
    let res = learn(&task, &cfg, &mut [&mut stop, &mut counter]).unwrap();
    assert!(res.stopped);
    assert_eq!(res.iterations, 3);
    assert_eq!(res.history.len(), 4);
    assert_eq!(res.rollouts, 3 * m);
    assert_eq!(count, 4);
    assert_eq!(
        seen,
        vec![
            (0, 0, 0),
            (1, m, m as usize),
            (2, 2 * m, m as usize),
            (3, 3 * m, m as usize)
        ]
    );
    assert_eq!(task.explores.load(Ordering::Relaxed), 3 * m as usize);
    // One evaluation of θ0 and one per update.
    assert_eq!(task.evaluations.load(Ordering::Relaxed), 4);
    for (i, h) in res.history.iter().enumerate() {
        assert_eq!(h.iteration, i as u64);
        assert_eq!(h.rollouts, i as u64 * m);
    }
    // Steps: 201 per rollout and per evaluation.
    assert_eq!(res.steps, (3 * m + 4) * 201);

    // Breaking at the initial call stops before any rollout.
    let task = Recording::new();
    let mut at_once = |_: &IterationInfo<'_>| ControlFlow::Break(());
    let res = learn(&task, &cfg, &mut [&mut at_once]).unwrap();
    assert!(res.stopped);
    assert_eq!((res.iterations, res.rollouts, res.history.len()), (0, 0, 1));
    assert_eq!(task.explores.load(Ordering::Relaxed), 0);
}

/// Without an observer the run uses the budget in whole updates.
#[test]
fn budget_is_used_in_whole_updates() {
    let task = Recording::new();
    let cfg = LearnConfig {
        budget: 50,
        ..enac_config(0)
    };
    let res = learn(&task, &cfg, &mut []).unwrap();
    assert!(!res.stopped);
    assert_eq!((res.iterations, res.rollouts), (3, 45));
    assert_eq!(task.explores.load(Ordering::Relaxed), 45);
}
