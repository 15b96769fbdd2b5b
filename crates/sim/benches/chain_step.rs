//! One physics step of the vendored Panda (7-DOF, robots/panda/panda.urdf) in our chain
//! dynamics ([`motorskill_sim::chain`]), to compare with MuJoCo's `mj_step` of the same
//! URDF (`tests/mujoco_chain_crosscheck.py --time`).
//!
//! `cargo bench -p motorskill-sim --bench chain_step`
//!
//! * `chain_step/substep`: what one substep of `ChainSim::episode` computes, without its
//!   bookkeeping: `Dynamics::update` (frames and M), `bias` (RNEA), the computed-torque
//!   product M a, `forward` (Cholesky solve) and the semi-implicit Euler update;
//! * `chain_step/update`, `chain_step/bias`, `chain_step/forward`: its parts;
//! * `chain_step/episode_1s`: a 1 s `ChainSim::episode` (default settings, 0.0025 s physics
//!   step, 400 physics steps) divided by its physics steps (criterion's figure is then the
//!   time per physics step, controller, clamps and recording included);
//! * `cpu/...`: the same in CPU time of the benchmarking thread (Linux), the figure to
//!   quote on a shared, oversubscribed machine.

use criterion::measurement::{Measurement, ValueFormatter, WallTime};
use criterion::{BenchmarkGroup, Criterion};
use motorskill_sim::chain::{Chain, ChainSim, ChainSimConfig, Dynamics, Motion};
use std::hint::black_box;

#[cfg(target_os = "linux")]
#[path = "../../primitives/benches/support/thread_cpu_time.rs"]
mod thread_cpu_time;

const PANDA_URDF: &str = include_str!("../../../robots/panda/panda.urdf");
const Q0: [f64; 7] = [0.3, -0.5, 0.2, -2.0, 0.4, 1.6, 0.7];
const H: f64 = 0.0025;

/// A measurement that reports the wrapped one divided by a fixed number of physics steps.
struct PerStep<M> {
    inner: M,
    steps: f64,
}

impl<M: Measurement> Measurement for PerStep<M> {
    type Intermediate = M::Intermediate;
    type Value = M::Value;
    fn start(&self) -> Self::Intermediate {
        self.inner.start()
    }
    fn end(&self, i: Self::Intermediate) -> Self::Value {
        self.inner.end(i)
    }
    fn add(&self, a: &Self::Value, b: &Self::Value) -> Self::Value {
        self.inner.add(a, b)
    }
    fn zero(&self) -> Self::Value {
        self.inner.zero()
    }
    fn to_f64(&self, v: &Self::Value) -> f64 {
        self.inner.to_f64(v) / self.steps
    }
    fn formatter(&self) -> &dyn ValueFormatter {
        self.inner.formatter()
    }
}

fn panda() -> Chain {
    Chain::from_urdf_str(PANDA_URDF, None, "panda_hand").expect("the Panda URDF gives a chain")
}

/// A 1 s desired motion at the policy rate: a slow sine about `Q0` on every joint.
fn motion(config: &ChainSimConfig) -> Motion {
    let steps = (1.0 / config.policy_dt).round() as usize + 1;
    let mut m = Motion::default();
    for k in 0..steps {
        let t = k as f64 * config.policy_dt;
        let w = std::f64::consts::TAU * 0.5;
        m.q.push(Q0.iter().map(|q| q + 0.2 * (w * t).sin()).collect());
        m.qd.push(vec![0.2 * w * (w * t).cos(); 7]);
        m.qdd.push(vec![-0.2 * w * w * (w * t).sin(); 7]);
    }
    m
}

/// The state and scratch of one substep loop.
struct Step {
    chain: Chain,
    dynamics: Dynamics,
    q: Vec<f64>,
    qd: Vec<f64>,
    bias: Vec<f64>,
    a: Vec<f64>,
    rhs: Vec<f64>,
    qdd: Vec<f64>,
}

impl Step {
    fn new() -> Self {
        let chain = panda();
        let mut s = Self {
            chain,
            dynamics: Dynamics::default(),
            q: Q0.to_vec(),
            qd: vec![0.5, -0.3, 0.4, 0.2, -0.6, 0.3, 0.8],
            bias: vec![0.0; 7],
            a: vec![0.0; 7],
            rhs: vec![0.0; 7],
            qdd: vec![0.0; 7],
        };
        s.dynamics.update(&s.chain, &s.q);
        s
    }

    /// One substep of computed-torque tracking of `Q0` (the episode's ω = 20, ζ = 1),
    /// so the state stays bounded however many steps are timed.
    fn substep(&mut self) {
        let n = 7;
        self.dynamics.update(&self.chain, &self.q);
        self.dynamics
            .bias(&self.chain, &self.qd, 9.81, &mut self.bias);
        for (a, (q0, (q, qd))) in self
            .a
            .iter_mut()
            .zip(Q0.iter().zip(self.q.iter().zip(&self.qd)))
        {
            *a = 400.0 * (q0 - q) - 40.0 * qd;
        }
        for i in 0..n {
            // τ = M a + h; M q̈ = τ − h.
            let mut v = self.bias[i];
            for j in 0..n {
                v += self.dynamics.mass[(i, j)] * self.a[j];
            }
            self.rhs[i] = v - self.bias[i];
        }
        self.dynamics
            .forward(&self.rhs, &mut self.qdd)
            .expect("M is positive definite");
        for j in 0..n {
            self.qd[j] += H * self.qdd[j];
            self.q[j] += H * self.qd[j];
        }
    }
}

fn parts<M: Measurement>(group: &mut BenchmarkGroup<'_, M>) {
    let mut s = Step::new();
    group.bench_function("substep", |b| b.iter(|| s.substep()));
    let mut s = Step::new();
    group.bench_function("update", |b| {
        b.iter(|| s.dynamics.update(&s.chain, black_box(&s.q)))
    });
    group.bench_function("bias", |b| {
        b.iter(|| {
            s.dynamics
                .bias(&s.chain, black_box(&s.qd), 9.81, &mut s.bias)
        })
    });
    s.rhs
        .copy_from_slice(&[1.0, -2.0, 0.5, 1.5, 0.1, -0.2, 0.05]);
    group.bench_function("forward", |b| {
        b.iter(|| s.dynamics.forward(black_box(&s.rhs), &mut s.qdd))
    });
}

/// The parts, then the episode per physics step measured by `inner` (the same clock as
/// `c`'s).
fn all<M: Measurement>(c: &mut Criterion<M>, inner: M, prefix: &str) {
    let mut group = c.benchmark_group(format!("{prefix}chain_step"));
    parts(&mut group);
    group.finish();
    let (sim, desired, steps) = episode_sim();
    let mut c = Criterion::default()
        .configure_from_args()
        .with_measurement(PerStep {
            inner,
            steps: steps as f64,
        });
    let mut group = c.benchmark_group(format!("{prefix}chain_step"));
    group.bench_function("episode_1s", |b| {
        b.iter(|| sim.episode(black_box(&desired)))
    });
    group.finish();
}

fn episode_sim() -> (ChainSim, Motion, u64) {
    let config = ChainSimConfig::default();
    assert!((config.policy_dt / config.substeps as f64 - H).abs() < 1e-15);
    let sim = ChainSim::new(panda(), config).expect("default settings are valid");
    let desired = motion(&config);
    let ep = sim.episode(&desired);
    assert!(ep.diverged_at.is_none());
    (sim, desired, ep.physics_steps)
}

fn main() {
    let (_, _, steps) = episode_sim();
    println!(
        "Panda chain: 7 joints; episode_1s = {steps} physics steps of {H} s (figures per step)"
    );
    let mut wall = Criterion::default().configure_from_args();
    all(&mut wall, WallTime, "");
    #[cfg(target_os = "linux")]
    {
        let mut cpu = Criterion::default()
            .configure_from_args()
            .with_measurement(thread_cpu_time::ThreadCpuTime(WallTime));
        all(&mut cpu, thread_cpu_time::ThreadCpuTime(WallTime), "cpu/");
    }
    Criterion::default().configure_from_args().final_summary();
}
