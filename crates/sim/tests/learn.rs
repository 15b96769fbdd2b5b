//! Behaviour tests of the learning loop of Table 1
//! (`motorskill_estimators::learn`) on the benchmark task
//! [`motorskill_sim::BenchmarkTask`]: bit-identical results for any thread
//! count, PEGASUS stream reuse (Section 5.1), eNAC convergence on dmp/reach,
//! typed errors for bad options, observers (the Table 1 convergence test
//! among them), divergence, and a user-defined method on the same loop.

use std::collections::BTreeMap;
use std::ops::ControlFlow;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use motorskill_estimators::learn::{
    Batch, FdMethod, InvalidOption, IterationInfo, LearnConfig, LearnError, LearnResult, Method,
    Observer, PolicyGradient, Problem, Request, Sample, Task, TaskError, Update, learn,
    rollout_rng,
};
use motorskill_estimators::{
    Convergence, Enac, EnacTv, EstimatorError, EstimatorKind, Gpomdp, Regularization, StepRule,
};
use motorskill_primitives::exploration::Exploration;
use motorskill_sim::BenchmarkTask;
use motorskill_sim::benchmark::{Benchmark, PolicyKind, TaskKind};
use rand::{Rng, RngExt};
use rand_chacha::ChaCha8Rng;

fn dmp_reach() -> BenchmarkTask {
    BenchmarkTask::new(Benchmark::new(PolicyKind::Dmp, TaskKind::Reach).unwrap()).unwrap()
}

/// The test's exploration: white noise σ = 1 on the accelerations.
fn exploration() -> Exploration {
    Exploration::white(1.0).unwrap()
}

/// The test's eNAC on dmp/reach: σ = 1, M = 15, KL ε = 2, no regularisation.
fn enac() -> PolicyGradient<Enac> {
    PolicyGradient::new(Enac::new(), exploration())
        .rollouts(15)
        .step(StepRule::NaturalKl { epsilon: 2.0 })
}

/// The test's loop options: 1000 rollouts, no PEGASUS.
fn loop_config(seed: u64) -> LearnConfig {
    LearnConfig::default().budget(1000).seed(seed)
}

/// M = 20 rollouts per update with the estimator's step rule (KL ε = 2 for
/// the natural gradient, α = 1e-3 otherwise); σ = 1, fd δ = 1.
fn method(estimator: EstimatorKind) -> Box<dyn Method> {
    let kl = StepRule::NaturalKl { epsilon: 2.0 };
    let fixed = StepRule::Fixed { alpha: 1e-3 };
    match estimator {
        EstimatorKind::Fd => Box::new(FdMethod::new().rollouts(20).delta(1.0).alpha(1e-3)),
        EstimatorKind::Enac => Box::new(
            PolicyGradient::new(Enac::new(), exploration())
                .rollouts(20)
                .step(kl),
        ),
        EstimatorKind::Gpomdp => Box::new(
            PolicyGradient::new(Gpomdp::new(), exploration())
                .rollouts(20)
                .step(fixed),
        ),
        other => panic!("no test method for {other}"),
    }
}

/// 200 rollouts, seed 7.
fn config() -> LearnConfig {
    LearnConfig::default().budget(200).seed(7)
}

/// One run on `task` with a fresh `method`, no observers.
fn run(task: &dyn Task, method: &mut dyn Method, cfg: &LearnConfig) -> LearnResult {
    learn(task, method, cfg, &mut []).unwrap()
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
    let cfg = config();
    for est in [
        EstimatorKind::Enac,
        EstimatorKind::Gpomdp,
        EstimatorKind::Fd,
    ] {
        let one = in_pool(1, || run(&task, &mut method(est), &cfg));
        assert_eq!(one.history.len(), 11, "{est}");
        assert_eq!(one.rollouts, 200, "{est}");
        assert!(
            one.final_return > one.history[0].noise_free_return,
            "{est} did not improve"
        );
        for threads in [2, 3] {
            let other = in_pool(threads, || run(&task, &mut method(est), &cfg));
            assert_eq!(bits(&one), bits(&other), "{est} with {threads} threads");
            assert_eq!(one, other, "{est} with {threads} threads");
        }
        // A different seed gives a different run (the seed is used).
        let other = run(&task, &mut method(est), &cfg.seed(8));
        assert_ne!(one.theta, other.theta, "{est}: seed ignored");
    }
}

/// A task that records, per θ it is explored at, the first 64-bit draw of
/// each rollout's random stream (drawn from a clone, so the rollout itself
/// is unaffected), and counts rollouts and noise-free evaluations.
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
/// without it, iteration i uses (seed, i, m) (learn module, Reproducibility).
#[test]
fn pegasus_reuses_random_streams() {
    let m = 15;
    let base = LearnConfig::default().budget(4 * m).seed(3);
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
        let cfg = base.pegasus(pegasus);
        let mut thetas = Thetas(Vec::new());
        let res = learn(&task, &mut enac(), &cfg, &mut [&mut thetas]).unwrap();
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

/// eNAC at the test's settings on dmp/reach (σ = 1, M = 15, KL ε = 2, 1000
/// rollouts) closes the normalised gap to below 0.05 for several seeds.
/// (Measured: seeds 0, 1, 2 reach 5.6e-3, 3.0e-3, 3.2e-3; the bound leaves a wide margin for the noise
/// of a 66-update run while still failing for a loop that does not learn.)
#[test]
fn enac_learns_dmp_reach() {
    let task = dmp_reach();
    for seed in [0, 1, 2] {
        let res = run(&task, &mut enac(), &loop_config(seed));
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
        Err(LearnError::InvalidOption(InvalidOption { name, reason })) => (name, reason),
        other => panic!("expected InvalidOption, got {other:?}"),
    }
}

/// Whether an `InvalidOption` error names an option containing `what`.
fn names(r: Result<LearnResult, LearnError>, what: &str) -> bool {
    let (name, reason) = invalid_option(r);
    assert!(!reason.is_empty());
    name.contains(what)
}

/// Bad options are typed errors, raised before any rollout or evaluation.
#[test]
fn bad_options_are_typed_errors() {
    let task = Recording::new();
    let go = |method: &mut dyn Method, cfg: LearnConfig| learn(&task, method, &cfg, &mut []);
    let base = loop_config(0);
    assert!(names(go(&mut enac(), base.budget(0)), "budget"));
    assert!(names(go(&mut enac().rollouts(0), base), "per update"));
    // eNAC needs M ≥ K + 1 = 11 without regularisation; 11 is accepted.
    let (name, reason) = invalid_option(go(&mut enac().rollouts(10), base));
    assert!(
        name.contains("per update") && reason.contains("11"),
        "{name}: {reason}"
    );
    assert!(go(&mut enac().rollouts(11), base.budget(11)).is_ok());
    // With Tikhonov regularisation fewer rollouts are fine.
    let mut ridge = PolicyGradient::new(
        Enac::new().regularization(Regularization::Tikhonov { lambda: 1e-3 }),
        exploration(),
    )
    .rollouts(5)
    .step(StepRule::NaturalKl { epsilon: 2.0 });
    assert!(go(&mut ridge, base.budget(5)).is_ok());
    // Budget smaller than one update.
    assert!(names(go(&mut enac(), base.budget(14)), "budget"));
    // fd has no Fisher matrix, so no KL step: `FdMethod` takes only a fixed
    // rate α (`alpha`), so that combination cannot be written any more; its
    // α is checked like a fixed step below.
    let fd = || FdMethod::new().rollouts(15).delta(1.0).alpha(1e-3);
    assert!(names(go(&mut fd().delta(0.0), base), "fd-delta"));
    assert!(names(go(&mut fd().delta(f64::NAN), base), "fd-delta"));
    assert!(names(go(&mut fd().delta(-1.0), base), "fd-delta"));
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
        assert!(names(go(&mut enac().step(step), base), "step"), "{step:?}");
        if let StepRule::Fixed { alpha } = step {
            assert!(
                names(go(&mut fd().alpha(alpha), base), "step"),
                "fd {step:?}"
            );
        }
    }
    // Bad regularisation.
    let bad = Regularization::Tikhonov { lambda: -1.0 };
    let mut bad_enac = PolicyGradient::new(Enac::new().regularization(bad), exploration())
        .rollouts(15)
        .step(StepRule::NaturalKl { epsilon: 2.0 });
    assert!(names(go(&mut bad_enac, base), "regularization"));
    assert!(names(
        go(&mut fd().regularization(bad), base),
        "regularization"
    ));
    // Time segments: 1..=S. (That they are enac-tv only is now a matter of
    // types: only `EnacTv` has `time_segments`.)
    let segs = |n| {
        PolicyGradient::new(EnacTv::new().time_segments(n), exploration())
            .rollouts(15)
            .step(StepRule::NaturalKl { epsilon: 2.0 })
    };
    for n in [0, task.num_steps() + 1] {
        let (name, reason) = invalid_option(go(&mut segs(n), base));
        // The option is reported under the name "regularization" today (see
        // `PolicyGradient::check`); the reason names the segments.
        assert!(
            reason.contains("segments") && reason.contains(&n.to_string()),
            "{n}: {name}: {reason}"
        );
    }
    // Only the two accepted runs explored (11 + 5 rollouts) and evaluated
    // (θ0 and one update each).
    assert_eq!(task.explores.load(Ordering::Relaxed), 16);
    assert_eq!(task.evaluations.load(Ordering::Relaxed), 4);
}

/// A learning rate far too large makes θ or J leave the finite numbers:
/// `LearnError::Diverged`, not a panic or a NaN result.
#[test]
fn diverging_step_is_reported() {
    let task = dmp_reach();
    let mut gpomdp = PolicyGradient::new(Gpomdp::new(), exploration())
        .rollouts(15)
        .step(StepRule::Fixed { alpha: 1e150 });
    match learn(&task, &mut gpomdp, &loop_config(0), &mut []) {
        Err(LearnError::Diverged { iteration }) => assert!(iteration >= 1),
        other => panic!("expected Diverged, got {other:?}"),
    }
}

/// An observer that breaks after 3 updates stops the run there; every update
/// costs exactly M rollouts.
#[test]
fn observer_stops_run_and_sees_rollout_counts() {
    let task = Recording::new();
    let cfg = loop_config(0);
    let m = enac().rollouts_per_update() as u64;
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
    let res = learn(&task, &mut enac(), &cfg, &mut [&mut stop, &mut counter]).unwrap();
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
    let res = learn(&task, &mut enac(), &cfg, &mut [&mut at_once]).unwrap();
    assert!(res.stopped);
    assert_eq!((res.iterations, res.rollouts, res.history.len()), (0, 0, 1));
    assert_eq!(task.explores.load(Ordering::Relaxed), 0);
}

/// Without an observer the run uses the budget in whole updates.
#[test]
fn budget_is_used_in_whole_updates() {
    let task = Recording::new();
    let res = learn(&task, &mut enac(), &loop_config(0).budget(50), &mut []).unwrap();
    assert!(!res.stopped);
    assert_eq!((res.iterations, res.rollouts), (3, 45));
    assert_eq!(task.explores.load(Ordering::Relaxed), 45);
}

/// Table 1 line 4 as an observer: `Convergence` stops the run once the
/// last `window` updates moved θ by at most the step tolerance and their
/// mean rollout returns lie within the return tolerance, and not before.
/// Finite differences with PEGASUS: noise-free rollouts of the same
/// perturbations every update, so the mean return settles as θ does.
#[test]
fn convergence_observer_stops_run_early() {
    let task = dmp_reach();
    let fd = || FdMethod::new().rollouts(15).delta(1.0).alpha(3e-2);
    let cfg = loop_config(0).budget(1500).pegasus(true);
    let (window, step_tol, return_tol) = (3, 0.2, 2.0);
    // (step norm, mean rollout return) of every update, seen alongside.
    let mut seen: Vec<(f64, f64)> = Vec::new();
    let mut record = |info: &IterationInfo<'_>| {
        if info.iteration > 0 {
            let r = info.rollout_returns;
            seen.push((info.step_size, r.iter().sum::<f64>() / r.len() as f64));
        }
        ControlFlow::Continue(())
    };
    let mut test = Convergence::new(window, step_tol, return_tol).unwrap();
    let res = learn(&task, &mut fd(), &cfg, &mut [&mut record, &mut test]).unwrap();
    assert!(res.stopped);
    assert_eq!(res.history.len() as u64, res.iterations + 1);
    assert_eq!(res.rollouts, 15 * res.iterations);
    // Early: well inside the 100 updates of the budget (measured: 45), and
    // not before a whole window of updates.
    assert!(
        (window as u64 + 1..=80).contains(&res.iterations),
        "stopped after {} updates",
        res.iterations
    );
    // Exactly at the first update whose window meets the test.
    let met = |end: usize| {
        let w = &seen[end - window..end];
        let (lo, hi) = w
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                (lo.min(p.1), hi.max(p.1))
            });
        w.iter().all(|p| p.0 <= step_tol) && hi - lo <= return_tol
    };
    assert_eq!(seen.len() as u64, res.iterations);
    assert!(met(seen.len()));
    assert!((window..seen.len()).all(|end| !met(end)));
    // The same run without the test uses the whole budget; the test only
    // cut it short (the updates up to the stop are the same).
    let full = run(&task, &mut fd(), &cfg);
    assert!(!full.stopped);
    assert_eq!(full.iterations, 100);
    assert_eq!(full.history[..res.history.len()], res.history[..]);

    // The initial call (no rollouts yet) never counts: a test that any
    // update meets stops after the first update, not before it.
    let mut any = Convergence::new(1, f64::INFINITY, f64::INFINITY).unwrap();
    let res = learn(&task, &mut fd(), &cfg, &mut [&mut any]).unwrap();
    assert!(res.stopped);
    assert_eq!((res.iterations, res.rollouts), (1, 15));
    // A test that no update meets never stops the run.
    let mut never = Convergence::new(1, 0.0, 0.0).unwrap();
    let res = learn(&task, &mut fd(), &cfg.budget(150), &mut [&mut never]).unwrap();
    assert!(!res.stopped);
    assert_eq!((res.iterations, res.rollouts), (10, 150));
}

/// A method written here, not in the library ([`RandomSearch`]), runs on
/// dmp/reach through the same loop: it improves the return, is bit-identical
/// for 1 and 2 threads, and the loop counts its rollouts (noise-free
/// evaluations of [`Request::Evaluate`]) and simulation steps.
#[test]
fn user_defined_method_runs_on_the_loop() {
    let n = 10;
    // 205 rollouts: 20 whole updates of 10.
    let cfg = loop_config(0).budget(205);
    type Seen = Vec<(u64, u64, Vec<f64>, f64)>;
    let go = |threads: usize| {
        let task = Recording::new();
        let mut method = RandomSearch::new(n, 10.0);
        let mut seen: Seen = Vec::new();
        let mut watch = |info: &IterationInfo<'_>| {
            seen.push((
                info.iteration,
                info.rollouts,
                info.rollout_returns.to_vec(),
                info.noise_free_return,
            ));
            ControlFlow::Continue(())
        };
        let res = in_pool(threads, || {
            learn(&task, &mut method, &cfg, &mut [&mut watch]).unwrap()
        });
        let counts = (
            task.explores.load(Ordering::Relaxed),
            task.evaluations.load(Ordering::Relaxed),
        );
        (res, seen, method, counts)
    };
    let (one, seen, method, (explores, evaluations)) = go(1);
    assert!(!one.stopped);
    assert_eq!((one.iterations, one.rollouts), (20, 200));
    assert_eq!(one.history.len(), 21);
    // Improves: the noise-free return never falls (θ is among the
    // candidates) and the gap closes to below 0.05 (measured: 1.4e-2).
    assert!(one.final_return > one.history[0].noise_free_return);
    assert!(
        one.history
            .windows(2)
            .all(|w| w[1].noise_free_return >= w[0].noise_free_return)
    );
    let gap = one.final_gap.unwrap();
    assert!((0.0..0.05).contains(&gap), "gap {gap}");
    // The loop counted the rollouts: n per update, each a noise-free
    // evaluation; the first re-evaluates θ, and the new θ is the best
    // candidate, re-evaluated by the loop to the same bits.
    assert_eq!(seen.len(), 21);
    for (i, (iteration, rollouts, returns, j)) in seen.iter().enumerate().skip(1) {
        assert_eq!((*iteration, *rollouts), (i as u64, i as u64 * n as u64));
        assert_eq!(returns.len(), n);
        assert_eq!(returns[0].to_bits(), seen[i - 1].3.to_bits(), "update {i}");
        let best = returns.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        assert_eq!(j.to_bits(), best.to_bits(), "update {i}");
    }
    assert_eq!(method.updates, 20);
    // The loop may ask for one more request to learn that its update would
    // exceed the budget, but never runs it.
    assert!(
        (20..=21).contains(&method.requests),
        "{} requests",
        method.requests
    );
    // No exploratory rollout; one evaluation per rollout, of θ0 and of θ
    // after every update; 201 steps each.
    assert_eq!(explores, 0);
    assert_eq!(evaluations, 200 + 20 + 1);
    assert_eq!(one.steps, 221 * 201);
    // Bit for bit the same with two threads, the method's state included.
    let (two, seen2, method2, counts2) = go(2);
    assert_eq!(bits(&one), bits(&two));
    assert_eq!(one, two);
    assert_eq!(seen, seen2);
    assert_eq!(method.spread.to_bits(), method2.spread.to_bits());
    assert_eq!((explores, evaluations), counts2);
    // The perturbations come from the method's stream of the seed.
    let other = run(
        &Recording::new(),
        &mut RandomSearch::new(n, 10.0),
        &cfg.seed(1),
    );
    assert_ne!(one.theta, other.theta);
    // Its own option checks surface as typed errors, before any rollout.
    let task = Recording::new();
    let go = |mut m: RandomSearch| learn(&task, &mut m, &cfg, &mut []);
    assert!(names(go(RandomSearch::new(1, 10.0)), "per update"));
    assert!(names(go(RandomSearch::new(n, f64::NAN)), "spread"));
    assert!(names(go(RandomSearch::new(n, 0.0)), "spread"));
    // More candidates than the budget covers.
    assert!(names(go(RandomSearch::new(206, 10.0)), "budget"));
    assert_eq!(task.evaluations.load(Ordering::Relaxed), 0);
}

/// A method of the test's own, not of the paper: (1 + λ) random search with
/// a step size adapted by success. Each update evaluates θ itself and n − 1
/// perturbations with coordinates uniform in [−s, s], all noise-free
/// ([`Request::Evaluate`]), and moves to the best of them (θ itself on ties,
/// so the noise-free return never falls); s grows by 1.5 after a success and
/// shrinks by 0.6 after a failure.
struct RandomSearch {
    n: usize,
    spread: f64,
    requests: usize,
    updates: usize,
}

impl RandomSearch {
    fn new(n: usize, spread: f64) -> Self {
        Self {
            n,
            spread,
            requests: 0,
            updates: 0,
        }
    }
}

impl Method for RandomSearch {
    fn name(&self) -> String {
        "random-search".into()
    }

    fn check(&self, problem: &Problem<'_>) -> Result<(), InvalidOption> {
        if self.n < 2 {
            return Err(InvalidOption {
                name: "batch (rollouts per update)",
                reason: format!("random search needs θ and one perturbation, got {}", self.n),
            });
        }
        if !(self.spread.is_finite() && self.spread > 0.0) {
            return Err(InvalidOption {
                name: "spread",
                reason: format!("must be finite and > 0, got {}", self.spread),
            });
        }
        assert_eq!((problem.num_params, problem.num_steps), (10, 201));
        assert_eq!(problem.blocks, None);
        Ok(())
    }

    fn request(&mut self, theta: &[f64], rng: &mut ChaCha8Rng) -> Result<Request, EstimatorError> {
        self.requests += 1;
        let k = theta.len();
        let mut offsets = vec![0.0; self.n * k];
        for d in &mut offsets[k..] {
            *d = rng.random_range(-self.spread..=self.spread);
        }
        Ok(Request::Evaluate { offsets })
    }

    fn update(&mut self, theta: &[f64], batch: Batch<'_>) -> Result<Update, EstimatorError> {
        let Batch::Evaluated { offsets, returns } = batch else {
            return Err(EstimatorError::WrongBatch {
                expected: "evaluated",
            });
        };
        self.updates += 1;
        let k = theta.len();
        assert_eq!((offsets.len(), returns.len()), (self.n * k, self.n));
        let mut best = 0;
        for (i, r) in returns.iter().enumerate() {
            if *r > returns[best] {
                best = i;
            }
        }
        self.spread *= if best == 0 { 0.6 } else { 1.5 };
        Ok(Update {
            delta: offsets[best * k..(best + 1) * k].to_vec(),
            gradient_norm: 0.0,
        })
    }
}
