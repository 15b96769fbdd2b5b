//! Fig. 1 on the LQR of Example 2: vanilla versus natural policy gradient.
//!
//! Both follow the closed-form gradient with steps of the same KL size
//! (Eq. 35); then both are repeated with sampled estimates (G(PO)MDP and
//! eNAC on seeded batches). The vanilla path spends its KL budget on the
//! exploration θ2, which collapses towards zero while θ1 stalls short of the
//! optimum; the natural path reaches the optimal gain.
//!
//! Run: `cargo run --release -p motorskill-estimators --example lqr_fig1`

use motorskill_estimators::lqr::Lqr;
use motorskill_estimators::{Enac, Gpomdp, GradientEstimator, StepRule};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let lqr = Lqr::default();
    let theta0 = [0.0, 1.0];
    let epsilon = 0.05;
    let iterations = 400;
    let best = lqr.optimal_gain()?;
    println!(
        "LQR {lqr:?}\noptimal gain θ1* = {best:.5}, J(θ1*, 0) = {:.5}",
        lqr.expected_return([best, 0.0])?
    );
    for natural in [false, true] {
        let path = lqr.closed_form_path(theta0, epsilon, natural, iterations)?;
        println!(
            "\n{} gradient, closed form, KL step ε = {epsilon}",
            if natural { "natural" } else { "vanilla" }
        );
        println!("{:>6} {:>10} {:>12} {:>12}", "iter", "θ1", "θ2", "J");
        for p in path.iter().filter(|p| p.iteration % 25 == 0) {
            println!(
                "{:>6} {:>10.5} {:>12.4e} {:>12.5}",
                p.iteration, p.theta[0], p.theta[1], p.expected_return
            );
        }
    }
    // Sampled: 40 rollouts per update, seeded batches.
    let rule = StepRule::NaturalKl { epsilon };
    let estimators: [(&str, Box<dyn GradientEstimator>); 2] = [
        ("gpomdp", Box::new(Gpomdp::new())),
        ("enac", Box::new(Enac::new())),
    ];
    for (name, est) in estimators {
        println!("\n{name}, sampled (40 rollouts per update), KL step ε = {epsilon}");
        println!("{:>6} {:>10} {:>12} {:>12}", "iter", "θ1", "θ2", "J");
        let mut theta = theta0;
        for it in 0..=iterations {
            if it % 25 == 0 {
                println!(
                    "{:>6} {:>10.5} {:>12.4e} {:>12.5}",
                    it,
                    theta[0],
                    theta[1],
                    lqr.expected_return(theta)?
                );
            }
            let batch = lqr.sample_batch(theta, 40, 1000 + it as u64)?;
            let e = est.estimate(&batch)?;
            let step = rule.step(&e)?;
            let next = [theta[0] + step[0], theta[1] + step[1]];
            if next[1] <= 0.0 {
                println!("stopped: exploration would become non-positive");
                break;
            }
            theta = next;
        }
    }
    Ok(())
}
