//! One T-ball episode (default demonstration swing, ball included) on one core, and the
//! time per physics step of that default episode.
//!
//! `cargo bench -p motorskill-sim --bench tball_episode`
//!
//! * `tball/episode_demo_early_stop`: one default episode, stopping once the ball's
//!   velocity after the hit has been measured (what a learning rollout costs);
//! * `tball/episode_demo_full_swing_recorded`: the whole 1.2 s swing, recorded;
//! * `tball_step/default_episode`: the early-stop episode's time divided by its number of
//!   physics steps (criterion's figure is then the time per physics step);
//! * `cpu/...`: the same two per-step and per-episode figures in CPU time of the
//!   benchmarking thread (`CLOCK_THREAD_CPUTIME_ID`, Linux), the figure to quote on a
//!   shared, oversubscribed machine.

use criterion::measurement::{Measurement, ValueFormatter, WallTime};
use criterion::{Criterion, Throughput};
use motorskill_sim::tball::{
    ARM7_URDF, ArmDynamicsKind, TballConfig, TballSim, demonstration_swing,
};

#[cfg(target_os = "linux")]
#[path = "../../primitives/benches/support/thread_cpu_time.rs"]
mod thread_cpu_time;

/// A measurement that reports the wrapped one divided by a fixed number of physics steps:
/// with one episode per iteration, criterion's time is then the time per physics step.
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

fn sim() -> TballSim {
    TballSim::from_urdf_str(ARM7_URDF, TballConfig::default()).expect("sim builds")
}

fn episodes<M: Measurement>(c: &mut Criterion<M>, prefix: &str) {
    let sim = sim();
    let demo = demonstration_swing(&sim);
    let steps = sim.episode(&demo, false).expect("episode").physics_steps;
    let full_steps = sim.episode(&demo, true).expect("episode").physics_steps;
    let mut group = c.benchmark_group(format!("{prefix}tball"));
    group.throughput(Throughput::Elements(steps as u64));
    group.bench_function("episode_demo_early_stop", |b| {
        b.iter(|| {
            sim.episode(std::hint::black_box(&demo), false)
                .expect("episode")
        })
    });
    group.throughput(Throughput::Elements(full_steps as u64));
    group.bench_function("episode_demo_full_swing_recorded", |b| {
        b.iter(|| {
            sim.episode(std::hint::black_box(&demo), true)
                .expect("episode")
        })
    });
    group.finish();
}

/// Variants of the default configuration measured per step (on the default episode's
/// step count, so their figures compare costs of the same simulated time): rapier's
/// multibody moving the arm throughout (the ball still only in the 0.3 m contact window,
/// and in the world throughout as before 2026-12-18), and fewer rapier substeps.
fn variants() -> Vec<(&'static str, TballConfig)> {
    let d = TballConfig::default;
    let rapier = || TballConfig {
        arm_dynamics: ArmDynamicsKind::Rapier,
        ..d()
    };
    vec![
        ("default_episode", d()),
        ("rapier_arm", rapier()),
        (
            "rapier_arm_ball_throughout",
            TballConfig {
                contact_window: f64::INFINITY,
                ..rapier()
            },
        ),
        (
            "rapier_arm_solver_iterations_1",
            TballConfig {
                solver_iterations: 1,
                ..rapier()
            },
        ),
    ]
}

fn per_step<M: Measurement>(c: &mut Criterion<PerStep<M>>, prefix: &str) {
    let mut group = c.benchmark_group(format!("{prefix}tball_step"));
    for (name, config) in variants() {
        let sim = TballSim::from_urdf_str(ARM7_URDF, config).expect("sim builds");
        let demo = demonstration_swing(&sim);
        group.bench_function(name, |b| {
            b.iter(|| {
                sim.episode(std::hint::black_box(&demo), false)
                    .expect("episode")
            })
        });
    }
    group.finish();
}

fn main() {
    let sim = sim();
    let demo = demonstration_swing(&sim);
    let steps = sim.episode(&demo, false).expect("episode").physics_steps;
    let full_steps = sim.episode(&demo, true).expect("episode").physics_steps;
    println!(
        "physics steps per episode: early stop {steps}, full swing {full_steps}; \
         tball_step/* report the early-stop episode's time / {steps}"
    );
    for (name, config) in variants() {
        let sim = TballSim::from_urdf_str(ARM7_URDF, config).expect("sim builds");
        let ep = sim
            .episode(&demonstration_swing(&sim), false)
            .expect("episode");
        println!(
            "{name}: {} physics steps ({} by rapier), hit {}, distance {:.3} m",
            ep.physics_steps, ep.rapier_steps, ep.hit, ep.distance
        );
    }
    let mut wall = Criterion::default().configure_from_args();
    episodes(&mut wall, "");
    let mut wall_step = Criterion::default()
        .configure_from_args()
        .with_measurement(PerStep {
            inner: WallTime,
            steps: steps as f64,
        });
    per_step(&mut wall_step, "");
    #[cfg(target_os = "linux")]
    {
        let mut cpu = Criterion::default()
            .configure_from_args()
            .with_measurement(thread_cpu_time::ThreadCpuTime(WallTime));
        episodes(&mut cpu, "cpu/");
        let mut cpu_step = Criterion::default()
            .configure_from_args()
            .with_measurement(PerStep {
                inner: thread_cpu_time::ThreadCpuTime(WallTime),
                steps: steps as f64,
            });
        per_step(&mut cpu_step, "cpu/");
    }
    Criterion::default().configure_from_args().final_summary();
}
