//! How close each likelihood-ratio estimator comes to the exact gradient at
//! θ0, as a function of the rollouts per estimate M.
//!
//! Every benchmark's noise-free return is an exact quadratic
//! (`Benchmark::quadratic`), and for white exploration the expected return
//! differs from it by a constant, so the exact gradient is `∇J = 2(b − Aθ)`
//! and the exact natural gradient (Eq. 35) `F⁻¹∇J = σ²G⁻¹∇J`
//! (`Benchmark::exploration_metric`). This program draws M rollouts at θ0,
//! estimates with `reinforce`, `gpomdp` (against ∇J) and `enac`, `enac-tv`
//! (against F⁻¹∇J), and prints the median over seeds of the relative error
//! ‖ĝ − g‖/‖g‖ and of the cosine between ĝ and g.
//!
//! ```text
//! cargo run --release -p motorskill-sim --example gradient_error -- [POLICY] [TASK] [SIGMA]
//! ```
//! (defaults: dmp reach 0.3).

use motorskill_estimators::{Enac, EnacTv, Gpomdp, GradientEstimator, Reinforce, RolloutBatch};
use motorskill_primitives::exploration::Exploration;
use motorskill_primitives::rollout::Rollout;
use motorskill_sim::benchmark::{Benchmark, PolicyKind, TaskKind};
use nalgebra::{DMatrix, DVector};
use rand::SeedableRng;

/// Rollouts per estimate.
const BATCHES: [usize; 4] = [15, 150, 1500, 15000];
/// Seeds per batch size.
const SEEDS: u64 = 11;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let policy: PolicyKind = args.first().map_or("dmp", String::as_str).parse()?;
    let task: TaskKind = args.get(1).map_or("reach", String::as_str).parse()?;
    let sigma: f64 = args.get(2).map_or(Ok(0.3), |s| s.parse())?;
    let bench = Benchmark::new(policy, task)?;
    let k = bench.num_params();
    let q = bench.quadratic()?;
    let a = DMatrix::from_column_slice(k, k, &q.a);
    let b = DVector::from_column_slice(&q.b);
    let g = DMatrix::from_column_slice(k, k, &bench.exploration_metric());
    let theta = bench.theta0().to_vec();
    let grad = (&b - &a * DVector::from_column_slice(&theta)) * 2.0;
    let natural = g
        .cholesky()
        .ok_or("the exploration metric is singular")?
        .solve(&grad)
        * (sigma * sigma);
    let exploration = Exploration::white(sigma)?;
    println!("{policy} {task}, σ = {sigma}, at θ0; median over {SEEDS} seeds");
    println!();
    println!("| M | estimator | relative error | cosine |");
    println!("|---:|---|---:|---:|");
    for m in BATCHES {
        let mut errors = vec![Vec::new(); 4];
        let mut cosines = vec![Vec::new(); 4];
        for seed in 0..SEEDS {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let mut batch = RolloutBatch::new(k, bench.num_steps());
            let mut out = Rollout::default();
            for _ in 0..m {
                bench.rollout(&theta, Some((&exploration, &mut rng)), &mut out)?;
                batch.push(&out.scores, &out.rewards, None)?;
            }
            let estimates = [
                (Reinforce::new().estimate(&batch)?, &grad),
                (Gpomdp::new().estimate(&batch)?, &grad),
                (Enac::new().estimate(&batch)?, &natural),
                (EnacTv::new().estimate(&batch)?, &natural),
            ];
            for (i, (est, exact)) in estimates.iter().enumerate() {
                let e = DVector::from_column_slice(&est.gradient);
                errors[i].push((&e - *exact).norm() / exact.norm());
                cosines[i].push(e.dot(exact) / (e.norm() * exact.norm()));
            }
        }
        for (i, name) in ["reinforce", "gpomdp", "enac", "enac-tv"]
            .iter()
            .enumerate()
        {
            println!(
                "| {m} | {name} | {:.3} | {:.3} |",
                median(&mut errors[i]),
                median(&mut cosines[i])
            );
        }
    }
    Ok(())
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}
