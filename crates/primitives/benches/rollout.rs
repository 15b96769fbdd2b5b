//! One 1-DOF rollout of the benchmark of docs/definition.md §2 (H = 200, i.e. 201 steps,
//! dt = 0.01 s, K = 10 parameters), as the learning loop of Table 1 runs it:
//!
//! * `dmp/explore` and `spline/explore`: white exploration σ = 1 on the
//!   acceleration (Eq. 10), exact scores ψ_k recorded (docs/definition.md §1), the reach
//!   reward of Eq. 51 (docs/definition.md §2.3) computed per step in the closure;
//! * `dmp/noise_free` and `spline/noise_free`: the same without exploration
//!   (what evaluating J(θ) costs).
//!
//! One [`Rollout`] is reused across iterations, as a worker of the learning
//! loop could, so no iteration allocates. The reward is written inline here
//! because primitives must not depend on motorskill-sim.
//!
//! Run: `cargo bench -p motorskill-primitives --bench rollout`.
//! Throughput is reported in rollouts per second (one element = one rollout).
//!
//! Every benchmark is measured twice: in wall-clock time (criterion's
//! default) and, on Linux, in CPU time of the benchmarking thread
//! (`cpu/…` groups, `clock_gettime(CLOCK_THREAD_CPUTIME_ID)`), which is what
//! to quote on a shared, oversubscribed machine: time the thread spends
//! descheduled is not counted.

use std::hint::black_box;

use criterion::measurement::{Measurement, WallTime};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use motorskill_primitives::LinearPolicy;
use motorskill_primitives::dmp::DmpConfig;
use motorskill_primitives::exploration::Exploration;
use motorskill_primitives::rollout::{Rollout, rollout};
use motorskill_primitives::spline::SplineConfig;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Horizon H of docs/definition.md §2 (steps 0..=H).
const H: usize = 200;

/// Reach reward of Eq. 51 (docs/definition.md §2.3): c1 = 1/100, c2 = 1000, g = 1.
#[inline]
fn reach_reward(k: usize, q: f64, qd: f64, u: f64) -> f64 {
    if k <= H / 2 {
        -0.01 * u * u
    } else {
        let e = q - 1.0;
        -1000.0 * (e * e + qd * qd)
    }
}

#[cfg(target_os = "linux")]
#[path = "support/thread_cpu_time.rs"]
mod thread_cpu_time;
#[cfg(target_os = "linux")]
use thread_cpu_time::ThreadCpuTime;

fn bench_policy<M: Measurement, P: LinearPolicy>(
    c: &mut Criterion<M>,
    name: &str,
    policy: &P,
    theta: &[f64],
) {
    let steps = policy.num_steps();
    assert_eq!(steps, H + 1);
    let exploration = Exploration::white(1.0).unwrap();
    let mut group = c.benchmark_group(name);
    group.throughput(Throughput::Elements(1));

    let mut out = Rollout::default();
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    group.bench_function("explore", |b| {
        b.iter(|| {
            rollout(
                policy,
                black_box(theta),
                Some((&exploration, &mut rng)),
                steps,
                reach_reward,
                &mut out,
            )
            .unwrap();
            black_box(out.total_reward())
        })
    });

    // The learning loop seeds a fresh stream per rollout (learn.rs,
    // `rollout_rng`); this variant includes that cost.
    let mut index = 0u64;
    group.bench_function("explore_seeded", |b| {
        b.iter(|| {
            let mut rng = ChaCha8Rng::seed_from_u64(0);
            rng.set_stream(index);
            index += 1;
            rollout(
                policy,
                black_box(theta),
                Some((&exploration, &mut rng)),
                steps,
                reach_reward,
                &mut out,
            )
            .unwrap();
            black_box(out.total_reward())
        })
    });

    group.bench_function("noise_free", |b| {
        b.iter(|| {
            rollout(
                policy,
                black_box(theta),
                None::<(&Exploration, &mut ChaCha8Rng)>,
                steps,
                reach_reward,
                &mut out,
            )
            .unwrap();
            black_box(out.total_reward())
        })
    });
    group.finish();
}

fn rollouts<M: Measurement>(c: &mut Criterion<M>, prefix: &str) {
    let dmp = DmpConfig::default().build().unwrap();
    assert_eq!(dmp.num_params(), 10);
    // A non-trivial θ so that the forcing term is active.
    let theta: Vec<f64> = (0..10).map(|i| 5.0 * (i as f64 - 4.5)).collect();
    bench_policy(c, &format!("{prefix}dmp"), &dmp, &theta);

    let cfg = SplineConfig::default();
    let spline = cfg.build().unwrap();
    assert_eq!(spline.num_params(), 10);
    bench_policy(c, &format!("{prefix}spline"), &spline, &cfg.straight_line());
}

fn wall(c: &mut Criterion) {
    rollouts(c, "");
}

#[cfg(target_os = "linux")]
fn cpu(c: &mut Criterion<ThreadCpuTime>) {
    rollouts(c, "cpu/");
}

criterion_group!(wall_time, wall);
#[cfg(target_os = "linux")]
criterion_group! {
    name = cpu_time;
    config = Criterion::default().with_measurement(ThreadCpuTime(WallTime));
    targets = cpu
}
#[cfg(target_os = "linux")]
criterion_main!(wall_time, cpu_time);
#[cfg(not(target_os = "linux"))]
criterion_main!(wall_time);
