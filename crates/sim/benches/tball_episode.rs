//! One T-ball episode (default demonstration swing, ball included) on one core.
//!
//! `cargo bench -p motorskill-sim --bench tball_episode`

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use motorskill_sim::tball::{ARM7_URDF, TballConfig, TballSim, demonstration_swing};

fn bench(c: &mut Criterion) {
    let sim = TballSim::from_urdf_str(ARM7_URDF, TballConfig::default()).expect("sim builds");
    let demo = demonstration_swing(&sim);
    let steps = sim.episode(&demo, false).expect("episode").physics_steps;
    let full_steps = sim.episode(&demo, true).expect("episode").physics_steps;
    let mut group = c.benchmark_group("tball");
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
    println!("physics steps per episode: early stop {steps}, full swing {full_steps}");
}

criterion_group!(benches, bench);
criterion_main!(benches);
