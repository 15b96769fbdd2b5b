//! The eNAC convergence options of `PolicyGradient` (learn::schedule): off,
//! an update is Table 5's plain estimate; growth doubles M on its trigger;
//! options that do not fit are rejected before the first update.

use motorskill_estimators::learn::{
    BatchGrowth, FisherShrinkage, LearnConfig, LearnError, LearnResult, PolicyGradient, Reuse,
    Sample, SigmaAnneal, SnrStep, Task, TaskError, Trigger, learn,
};
use motorskill_estimators::{Enac, Reinforce, StepRule};
use motorskill_primitives::exploration::Exploration;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// J(θ) = −‖θ − 1‖² on S = 3 steps, action u_k = θ_k mod K + ε_k: a
/// linear-Gaussian policy (docs/definition.md §1) with K = 3.
struct Bowl;

impl Task for Bowl {
    fn num_params(&self) -> usize {
        3
    }
    fn num_steps(&self) -> usize {
        3
    }
    fn initial_theta(&self) -> Vec<f64> {
        vec![0.0; 3]
    }
    fn explore(
        &self,
        th: &[f64],
        ex: &Exploration,
        rng: &mut ChaCha8Rng,
    ) -> Result<Sample, TaskError> {
        let s = ex.sigma();
        let mut scores = vec![0.0; 9];
        let mut rewards = Vec::new();
        for k in 0..3 {
            let e: f64 = s * <StandardNormal as Distribution<f64>>::sample(&StandardNormal, rng);
            scores[k * 3 + k] = e / (s * s);
            rewards.push(-(th[k] + e - 1.0).powi(2));
        }
        Ok(Sample {
            scores,
            rewards,
            ..Sample::default()
        })
    }
    fn evaluate(&self, th: &[f64]) -> Result<(f64, u64), TaskError> {
        Ok((-th.iter().map(|t| (t - 1.0).powi(2)).sum::<f64>(), 3))
    }
}

fn plain() -> PolicyGradient<Enac> {
    PolicyGradient::new(Enac::new(), Exploration::white(0.3).unwrap())
        .rollouts(6)
        .step(StepRule::Fixed { alpha: 1.0 })
}

fn run(mut m: PolicyGradient<Enac>, budget: usize) -> Result<LearnResult, LearnError> {
    learn(
        &Bowl,
        &mut m,
        &LearnConfig::default().budget(budget).seed(3),
        &mut [],
    )
}

fn batch_sizes(r: &LearnResult) -> Vec<u64> {
    r.history
        .windows(2)
        .map(|w| w[1].rollouts - w[0].rollouts)
        .collect()
}

#[test]
fn without_options_every_update_is_the_plain_table5_step() {
    let a = run(plain(), 120).unwrap();
    let b = run(plain().rollouts(6), 120).unwrap();
    assert_eq!(a, b);
    assert!(batch_sizes(&a).iter().all(|&m| m == 6));
    // The options only change the step after the statistics say so: a
    // trigger that never fires and no other option leaves the run as it is.
    let c = run(
        plain().batch_growth(BatchGrowth::doubling(Trigger::Snr(1e-300), 96)),
        120,
    )
    .unwrap();
    assert_eq!(a.history, c.history);
    assert_eq!(a.theta, c.theta);
}

#[test]
fn growth_doubles_the_batch_on_its_trigger_up_to_the_cap() {
    let r = run(
        plain().batch_growth(BatchGrowth::doubling(Trigger::Snr(f64::MAX), 24)),
        6 + 12 + 24 + 24,
    )
    .unwrap();
    assert_eq!(batch_sizes(&r), vec![6, 12, 24, 24]);
}

#[test]
fn reuse_and_snr_step_still_learn_the_bowl() {
    let start = -3.0;
    for m in [
        plain().reuse(Reuse {
            batches: 3,
            importance: true,
        }),
        plain().snr_step(SnrStep::Ratio),
        plain().sigma_anneal(SigmaAnneal {
            trigger: Trigger::Pflug(3),
            factor: 0.5,
            min: 0.05,
        }),
        plain().fisher_shrinkage(FisherShrinkage { lambda: 0.3 }),
        plain()
            .fisher_shrinkage(FisherShrinkage { lambda: 1.0 })
            .reuse(Reuse {
                batches: 3,
                importance: true,
            }),
    ] {
        let r = run(m, 300).unwrap();
        assert!(r.final_return > 0.05 * start, "{}", r.final_return);
    }
}

#[test]
fn options_that_do_not_fit_are_rejected() {
    let bad = run(
        plain().reuse(Reuse {
            batches: 1,
            importance: false,
        }),
        60,
    );
    assert!(matches!(bad, Err(LearnError::InvalidOption(o)) if o.name == "reuse"));
    let mut reinforce = PolicyGradient::new(Reinforce::new(), Exploration::white(0.3).unwrap())
        .rollouts(6)
        .snr_step(SnrStep::JamesStein);
    let r = learn(
        &Bowl,
        &mut reinforce,
        &LearnConfig::default().budget(60),
        &mut [],
    );
    assert!(matches!(r, Err(LearnError::InvalidOption(o)) if o.name == "enac options"));
}

/// λ → 0 is Table 5's regression (the shrunk solve tends to the plain one),
/// λ = 1 the inverse all-action Fisher times the likelihood-ratio gradient:
/// on the bowl (scores e_k/σ² on their own step) the all-action Fisher is
/// exactly diag(Σ_i e_{i,k}²/σ⁴), so the first update can be checked by hand.
#[test]
fn fisher_shrinkage_interpolates_between_table5_and_the_all_action_fisher() {
    let first_delta = |m: PolicyGradient<Enac>| {
        let r = run(m, 6).unwrap();
        r.theta
    };
    let table5 = first_delta(plain());
    let tiny = first_delta(plain().fisher_shrinkage(FisherShrinkage { lambda: 1e-12 }));
    for (a, b) in table5.iter().zip(&tiny) {
        assert!(
            (a - b).abs() < 1e-6 * (1.0 + a.abs()),
            "{table5:?} vs {tiny:?}"
        );
    }
    assert_ne!(table5, tiny, "the shrunk solve is a different computation");
    // λ = 1 by hand: the same six rollouts (seed 3, iteration 1).
    let full = first_delta(plain().fisher_shrinkage(FisherShrinkage { lambda: 1.0 }));
    let s = 0.3;
    let mut e = [[0.0; 3]; 6];
    for (m, em) in e.iter_mut().enumerate() {
        let mut rng = motorskill_estimators::learn::rollout_rng(3, 1, m as u32);
        for ek in em.iter_mut() {
            *ek = s * <StandardNormal as Distribution<f64>>::sample(&StandardNormal, &mut rng);
        }
    }
    let ret: Vec<f64> = e
        .iter()
        .map(|em| em.iter().map(|ek| -(ek - 1.0).powi(2)).sum())
        .collect();
    let rbar = ret.iter().sum::<f64>() / 6.0;
    for k in 0..3 {
        let t: Vec<f64> = e.iter().map(|em| em[k] / (s * s)).collect();
        let tbar = t.iter().sum::<f64>() / 6.0;
        let g: f64 = t
            .iter()
            .zip(&ret)
            .map(|(t, r)| (t - tbar) * (r - rbar))
            .sum();
        let phi: f64 = t.iter().map(|t| t * t).sum();
        let w = g / phi;
        assert!(
            (full[k] - w).abs() < 1e-12 * (1.0 + w.abs()),
            "{k}: {} vs {w}",
            full[k]
        );
    }
}

#[test]
fn fisher_shrinkage_outside_0_1_or_on_another_estimator_is_rejected() {
    for lambda in [0.0, 1.5, f64::NAN] {
        let r = run(plain().fisher_shrinkage(FisherShrinkage { lambda }), 60);
        assert!(
            matches!(&r, Err(LearnError::InvalidOption(o)) if o.name == "fisher-shrinkage"),
            "{lambda}: {r:?}"
        );
    }
    let mut reinforce = PolicyGradient::new(Reinforce::new(), Exploration::white(0.3).unwrap())
        .rollouts(6)
        .fisher_shrinkage(FisherShrinkage { lambda: 0.3 });
    let r = learn(
        &Bowl,
        &mut reinforce,
        &LearnConfig::default().budget(60),
        &mut [],
    );
    assert!(matches!(r, Err(LearnError::InvalidOption(o)) if o.name == "enac options"));
}
