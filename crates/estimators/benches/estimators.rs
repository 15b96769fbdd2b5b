//! One estimate per iteration for each estimator at M = 20 rollouts,
//! H = 200 (201 steps), K = 10 and K = 70 parameters, on random batches.
//!
//! Run: `cargo bench -p motorskill-estimators --bench estimators`
//!
//! At K = 70 with M = 20 < K + 1, the regressions (fd, enac, enac-tv) need
//! regularisation (Tikhonov λ = 1e-6); the block-diagonal eNAC of the arm
//! (7 blocks of 10) needs none.
//!
//! `push-batch` fills a batch with the M rollouts (validation plus every
//! per-rollout and batch-wide sum computed at push time); divide by M for the
//! cost per rollout.
//!
//! Every benchmark is measured twice: in wall-clock time (criterion's
//! default) and, on Linux, in CPU time of the benchmarking thread (`cpu/…`
//! groups, `clock_gettime(CLOCK_THREAD_CPUTIME_ID)`), which is the figure to
//! quote on a shared, oversubscribed machine.

use std::hint::black_box;

use criterion::measurement::{Measurement, WallTime};
use criterion::{Criterion, criterion_group, criterion_main};
use motorskill_estimators::{
    Enac, EnacTv, FiniteDifference, Gpomdp, GradientEstimator, Regularization, Reinforce,
    RolloutBatch,
};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

const M: usize = 20;
const S: usize = 201;

fn batch(k: usize) -> RolloutBatch {
    let mut rng = ChaCha8Rng::seed_from_u64(42);
    let mut b = RolloutBatch::with_capacity(k, S, M);
    for _ in 0..M {
        let scores: Vec<f64> = (0..S * k).map(|_| rng.sample(StandardNormal)).collect();
        let rewards: Vec<f64> = (0..S)
            .map(|i| -1.0 + 0.1 * scores[i * k] + rng.random_range(-0.1..0.1))
            .collect();
        b.push(&scores, &rewards, None).unwrap();
    }
    b
}

fn perturbations(k: usize) -> (Vec<f64>, Vec<f64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let d: Vec<f64> = (0..M * k).map(|_| rng.random_range(-0.01..0.01)).collect();
    let j: Vec<f64> = d
        .chunks(k)
        .map(|p| p.iter().sum::<f64>() + rng.random_range(-1e-4..1e-4))
        .collect();
    (d, j)
}

#[cfg(target_os = "linux")]
#[path = "../../primitives/benches/support/thread_cpu_time.rs"]
mod thread_cpu_time;
#[cfg(target_os = "linux")]
use thread_cpu_time::ThreadCpuTime;

fn wall(c: &mut Criterion) {
    bench(c, "");
}

#[cfg(target_os = "linux")]
fn cpu(c: &mut Criterion<ThreadCpuTime>) {
    bench(c, "cpu/");
}

fn bench<T: Measurement>(c: &mut Criterion<T>, prefix: &str) {
    for k in [10usize, 70] {
        let b = batch(k);
        let reg = if k + 1 > M {
            Regularization::Tikhonov { lambda: 1e-6 }
        } else {
            Regularization::None
        };
        let mut group = c.benchmark_group(format!("{prefix}K={k}"));
        let (d, j) = perturbations(k);
        let fd = FiniteDifference::new().regularization(reg);
        group.bench_function("fd", |bench| {
            bench.iter(|| fd.estimate_fd(black_box(&d), black_box(&j)).unwrap())
        });
        let estimators: Vec<(&str, Box<dyn GradientEstimator>)> = vec![
            ("reinforce", Box::new(Reinforce::new())),
            ("gpomdp", Box::new(Gpomdp::new())),
            ("enac", Box::new(Enac::new().regularization(reg))),
            ("enac-tv", Box::new(EnacTv::new().regularization(reg))),
        ];
        for (name, est) in &estimators {
            group.bench_function(*name, |bench| {
                bench.iter(|| est.estimate(black_box(&b)).unwrap())
            });
        }
        if k == 70 {
            let blocks = Enac::new().block_diagonal(vec![10; 7]);
            group.bench_function("enac-block7x10", |bench| {
                bench.iter(|| blocks.estimate(black_box(&b)).unwrap())
            });
            let blocks_tv = EnacTv::new().block_diagonal(vec![10; 7]);
            group.bench_function("enac-tv-block7x10", |bench| {
                bench.iter(|| blocks_tv.estimate(black_box(&b)).unwrap())
            });
        }
        // Building the batch (validation and the sums computed once at push).
        let raw: Vec<(Vec<f64>, Vec<f64>)> = (0..M)
            .map(|m| (b.scores(m).to_vec(), b.rewards(m).to_vec()))
            .collect();
        let mut fill = RolloutBatch::with_capacity(k, S, M);
        group.bench_function("push-batch", |bench| {
            bench.iter(|| {
                fill.clear();
                for (s, r) in &raw {
                    fill.push(black_box(s), black_box(r), None).unwrap();
                }
            })
        });
        group.finish();
    }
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
