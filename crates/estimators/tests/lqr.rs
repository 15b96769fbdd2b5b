//! The LQR test bed (Example 2, Fig. 1): the likelihood-ratio estimators
//! are unbiased for the closed-form gradient (eNAC for F⁻¹∇J), and the
//! vanilla gradient stalls where the natural gradient reaches the optimum.

use motorskill_estimators::lqr::Lqr;
use motorskill_estimators::{
    Enac, EnacTv, FdReference, FiniteDifference, Gpomdp, GradientEstimator, Reinforce, StepRule,
    VanillaBaseline, kiefer_wolfowitz,
};

/// Mean and standard error of the mean of each gradient component over
/// `batches` seeded batches of `m` rollouts.
fn mean_and_sem(
    lqr: &Lqr,
    theta: [f64; 2],
    est: &dyn GradientEstimator,
    batches: usize,
    m: usize,
) -> ([f64; 2], [f64; 2]) {
    let mut sum = [0.0; 2];
    let mut sq = [0.0; 2];
    for b in 0..batches {
        let batch = lqr.sample_batch(theta, m, 10_000 + b as u64).unwrap();
        let g = est.estimate(&batch).unwrap().gradient;
        for i in 0..2 {
            sum[i] += g[i];
            sq[i] += g[i] * g[i];
        }
    }
    let n = batches as f64;
    let mut mean = [0.0; 2];
    let mut sem = [0.0; 2];
    for i in 0..2 {
        mean[i] = sum[i] / n;
        let var = (sq[i] - n * mean[i] * mean[i]) / (n - 1.0);
        sem[i] = (var / n).sqrt();
    }
    (mean, sem)
}

#[test]
fn likelihood_ratio_estimators_are_unbiased_on_lqr() {
    let lqr = Lqr::default();
    let theta = [-0.3, 0.4];
    let an = lqr.analytic(theta).unwrap();
    let vanilla = an.gradient;
    let natural = an.natural_gradient();
    // Without a baseline the estimators are exactly unbiased: many small
    // batches. The optimal baselines and the eNAC regressions are fitted on
    // the batch itself, which costs an O(1/M) bias (at M = 100 it is ~4.6% on
    // ∂J/∂θ2 for REINFORCE, whose θ2-score is chi-square skewed): large
    // batches, so that the bias is well below the standard error.
    type Case = (
        &'static str,
        Box<dyn GradientEstimator>,
        [f64; 2],
        usize,
        usize,
    );
    let cases: Vec<Case> = vec![
        (
            "reinforce, b = 0",
            Box::new(Reinforce::new().baseline(VanillaBaseline::None)),
            vanilla,
            1000,
            20,
        ),
        (
            "gpomdp, b = 0",
            Box::new(Gpomdp::new().baseline(VanillaBaseline::None)),
            vanilla,
            1000,
            20,
        ),
        ("reinforce", Box::new(Reinforce::new()), vanilla, 50, 800),
        ("gpomdp", Box::new(Gpomdp::new()), vanilla, 50, 800),
        ("enac", Box::new(Enac::new()), natural, 50, 800),
        ("enac-tv", Box::new(EnacTv::new()), natural, 50, 800),
    ];
    for (name, est, truth, batches, m) in &cases {
        let (mean, sem) = mean_and_sem(&lqr, theta, est.as_ref(), *batches, *m);
        for i in 0..2 {
            let z = (mean[i] - truth[i]) / sem[i];
            assert!(
                z.abs() < 4.5,
                "{name}: component {i}: mean {} ± {} vs closed form {} (z = {z:.2})",
                mean[i],
                sem[i],
                truth[i]
            );
            // The test has power: the standard error is small next to the value.
            assert!(
                sem[i] < 0.1 * truth[i].abs(),
                "{name}: component {i}: SEM {} too large",
                sem[i]
            );
        }
    }
}

#[test]
fn finite_differences_on_the_closed_form_return_recover_the_gradient() {
    let lqr = Lqr::default();
    let theta = [-0.3, 0.4];
    let g = lqr.analytic(theta).unwrap().gradient;
    for reference in [FdReference::Forward, FdReference::Central] {
        let delta = 1e-5;
        let d = kiefer_wolfowitz(2, delta, reference).unwrap();
        let j: Vec<f64> = d
            .chunks(2)
            .map(|p| {
                lqr.expected_return([theta[0] + p[0], theta[1] + p[1]])
                    .unwrap()
            })
            .collect();
        let est = FiniteDifference::new().estimate_fd(&d, &j).unwrap();
        let tol = if reference == FdReference::Central {
            1e-6
        } else {
            1e-3
        };
        for (got, want) in est.gradient.iter().zip(g) {
            assert!(
                (got - want).abs() < tol * want.abs(),
                "{reference:?}: {got} vs {want}"
            );
        }
        assert!((est.j0.unwrap() - lqr.expected_return(theta).unwrap()).abs() < 1e-6);
    }
}

#[test]
fn fig1_vanilla_stalls_natural_reaches_the_optimum_closed_form() {
    let lqr = Lqr::default();
    let best = lqr.optimal_gain().unwrap();
    let j_best = lqr.expected_return([best, 0.0]).unwrap();
    let (theta0, eps, iters) = ([0.0, 1.0], 0.05, 400);
    let vanilla = lqr.closed_form_path(theta0, eps, false, iters).unwrap();
    let natural = lqr.closed_form_path(theta0, eps, true, iters).unwrap();
    assert_eq!(vanilla.len(), iters + 1);
    assert_eq!(natural.len(), iters + 1);
    let v_end = vanilla[iters];
    let n_end = natural[iters];
    // Natural: at the optimum gain, exploration gone, return optimal.
    assert!(
        (n_end.theta[0] - best).abs() < 1e-4,
        "natural θ1 = {}",
        n_end.theta[0]
    );
    assert!((n_end.expected_return - j_best).abs() < 1e-6 * j_best.abs());
    // Vanilla: exploration collapsed, θ1 stalled short of the optimum.
    assert!(v_end.theta[1] < 1e-12, "vanilla θ2 = {}", v_end.theta[1]);
    assert!(
        (v_end.theta[0] - best).abs() > 0.05,
        "vanilla θ1 = {} vs θ1* = {best}",
        v_end.theta[0]
    );
    let moved_late = (vanilla[iters].theta[0] - vanilla[iters / 4].theta[0]).abs();
    assert!(moved_late < 1e-3, "vanilla θ1 still moving: {moved_late}");
    assert!(v_end.expected_return < j_best - 0.01);
}

#[test]
fn fig1_with_sampled_gradients() {
    let lqr = Lqr::default();
    let best = lqr.optimal_gain().unwrap();
    let rule = StepRule::NaturalKl { epsilon: 0.05 };
    let run = |est: &dyn GradientEstimator| {
        let mut theta = [0.0, 1.0];
        for it in 0..300u64 {
            let batch = lqr.sample_batch(theta, 40, 1000 + it).unwrap();
            let step = rule.step(&est.estimate(&batch).unwrap()).unwrap();
            let next = [theta[0] + step[0], theta[1] + step[1]];
            assert!(next[1] > 0.0);
            theta = next;
        }
        theta
    };
    let vanilla = run(&Gpomdp::new());
    let natural = run(&Enac::new());
    assert!(
        (natural[0] - best).abs() < 0.03,
        "eNAC θ1 = {} vs θ1* = {best}",
        natural[0]
    );
    assert!(
        (vanilla[0] - best).abs() > 0.05,
        "G(PO)MDP θ1 = {} vs θ1* = {best}",
        vanilla[0]
    );
    assert!(natural[1] < 1e-3 && vanilla[1] < 1e-3);
}
