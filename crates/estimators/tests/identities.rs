//! Identities the paper proves, checked on random batches:
//! Table 5 = the regression of Eq. (45); PGT = G(PO)MDP (Eq. 24); Table 6 =
//! the direct solve of Eq. (48); block-diagonal eNAC = eNAC per block.

use faer::Mat;
use faer::prelude::*;
use motorskill_estimators::{
    Enac, EnacTv, Gpomdp, GpomdpForm, GradientEstimator, Regularization, Reinforce, RolloutBatch,
    VanillaBaseline,
};
use proptest::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

/// A random batch: standard-normal scores, rewards correlated with them,
/// random positive weights if `weighted`.
fn random_batch(k: usize, s: usize, m: usize, seed: u64, weighted: bool) -> RolloutBatch {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut batch = RolloutBatch::new(k, s);
    for _ in 0..m {
        let scores: Vec<f64> = (0..s * k).map(|_| rng.sample(StandardNormal)).collect();
        let rewards: Vec<f64> = (0..s)
            .map(|i| {
                let n: f64 = rng.sample(StandardNormal);
                scores[i * k] * 0.7 - 1.0 + n
            })
            .collect();
        let weights: Vec<f64> = (0..s).map(|_| rng.random_range(0.2..1.5)).collect();
        batch
            .push(&scores, &rewards, weighted.then_some(weights.as_slice()))
            .unwrap();
    }
    batch
}

fn rel_err(a: &[f64], b: &[f64]) -> f64 {
    let diff: f64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt();
    let norm: f64 = b.iter().map(|y| y * y).sum::<f64>().sqrt();
    diff / norm.max(f64::MIN_POSITIVE)
}

/// Least squares of R on [Tᵀ, 1] (Eq. 45–47) by Householder QR, with an
/// optional ridge penalty `ridge`·‖w‖² (rows √ridge·e_h appended).
fn regression(batch: &RolloutBatch, ridge: f64) -> (Vec<f64>, f64) {
    let (k, m) = (batch.num_params(), batch.len());
    let extra = if ridge > 0.0 { k } else { 0 };
    let rows = m + extra;
    let a = Mat::from_fn(rows, k + 1, |i, j| {
        if i < m {
            if j < k { batch.score_sum(i)[j] } else { 1.0 }
        } else if j == i - m {
            ridge.sqrt()
        } else {
            0.0
        }
    });
    let mut rhs = Mat::from_fn(rows, 1, |i, _| if i < m { batch.returns()[i] } else { 0.0 });
    a.qr().solve_lstsq_in_place(rhs.as_mut());
    let w = (0..k).map(|j| rhs[(j, 0)]).collect();
    (w, rhs[(k, 0)])
}

/// Fixed-seed proptest settings: the same cases on every run and machine
/// (a failure is reproducible from the test alone; nothing is persisted).
/// [w; b] of Table 6 by one dense solve of its normal equations with sums,
/// [[F, ΦX], [(ΦX)ᵀ, M I]] [w; β] = [g; Xᵀr̄], and b = Xβ per step, for `nseg`
/// equal segments with the orthonormal piecewise-constant basis X of
/// Section 4.3.2 (`nseg` = S: X = I, the literal table).
fn direct_table6(batch: &RolloutBatch, nseg: usize) -> Vec<f64> {
    let (k, s, m) = (batch.num_params(), batch.num_steps(), batch.len());
    let seg_of = |step: usize| (0..nseg).find(|&j| step < (j + 1) * s / nseg).unwrap();
    let len = |j: usize| (j + 1) * s / nseg - j * s / nseg;
    let chi = |step: usize| 1.0 / (len(seg_of(step)) as f64).sqrt();
    let n = k + nseg;
    let mut a = Mat::<f64>::zeros(n, n);
    let mut rhs = Mat::<f64>::zeros(n, 1);
    for r in 0..m {
        let c = batch.cumulative_scores(r);
        let psi = batch.scores(r);
        let ar = batch.weighted_rewards(r);
        for step in 0..s {
            let (j, x) = (seg_of(step), chi(step));
            for i in 0..k {
                for l in 0..k {
                    a[(i, l)] += c[step * k + i] * psi[step * k + l];
                }
                a[(i, k + j)] += c[step * k + i] * x;
                a[(k + j, i)] += c[step * k + i] * x;
                rhs[(i, 0)] += c[step * k + i] * ar[step];
            }
            rhs[(k + j, 0)] += x * ar[step];
        }
    }
    for j in 0..nseg {
        a[(k + j, k + j)] = m as f64;
    }
    let x = a.partial_piv_lu().solve(&rhs);
    let mut out: Vec<f64> = (0..k).map(|i| x[(i, 0)]).collect();
    out.extend((0..s).map(|step| chi(step) * x[(k + seg_of(step), 0)]));
    out
}

fn config(cases: u32) -> ProptestConfig {
    ProptestConfig {
        cases,
        rng_seed: proptest::test_runner::RngSeed::Fixed(2008),
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

/// `diff` is a rounding error of terms of size `scale`, or small against `norm`.
fn close(diff: f64, norm: f64, scale: f64) -> bool {
    diff <= 1e-10 * norm || diff <= 1e-12 * scale
}

/// PGT and G(PO)MDP agree on a batch (Eq. 24), up to rounding of the summed terms.
fn check_pgt_equals_gpomdp(
    k: usize,
    s: usize,
    m: usize,
    seed: u64,
    weighted: bool,
) -> Result<(), String> {
    let batch = random_batch(k, s, m, seed, weighted);
    // Scale of the summed terms, ⟨Σ_l ‖c_l‖ |a_l r_l|⟩: the gradient itself
    // can cancel to zero (M = 1 with the optimal baseline).
    let scale: f64 = (0..m)
        .map(|r| {
            let c = batch.cumulative_scores(r);
            let ar = batch.weighted_rewards(r);
            (0..s)
                .map(|l| {
                    c[l * k..(l + 1) * k]
                        .iter()
                        .map(|v| v * v)
                        .sum::<f64>()
                        .sqrt()
                        * ar[l].abs()
                })
                .sum::<f64>()
        })
        .sum::<f64>()
        / m as f64;
    for baseline in [VanillaBaseline::Optimal, VanillaBaseline::None] {
        let g = Gpomdp::new().baseline(baseline).estimate(&batch).unwrap();
        let p = Gpomdp::new()
            .baseline(baseline)
            .form(GpomdpForm::PolicyGradientTheorem)
            .estimate(&batch)
            .unwrap();
        let diff: f64 = p
            .gradient
            .iter()
            .zip(&g.gradient)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            .sqrt();
        let norm: f64 = g.gradient.iter().map(|v| v * v).sum::<f64>().sqrt();
        if !close(diff, norm, scale) {
            return Err(format!(
                "{:?} vs {:?} (scale {scale})",
                p.gradient, g.gradient
            ));
        }
    }
    Ok(())
}

/// A case a random-seeded run once found: M = 1 with the optimal baseline
/// cancels the gradient to ~1e-16, so only the rounding bound applies.
#[test]
fn pgt_equals_gpomdp_when_the_gradient_cancels() {
    check_pgt_equals_gpomdp(2, 11, 1, 3415932039174440643, true).unwrap();
}

proptest! {
    #![proptest_config(config(64))]

    #[test]
    fn enac_equals_the_regression_of_eq45(k in 1usize..6, s in 1usize..6, extra in 0usize..20, seed in any::<u64>(), weighted in any::<bool>()) {
        let m = 2 * (k + 1) + extra;
        let batch = random_batch(k, s, m, seed, weighted);
        let est = Enac::new().estimate(&batch).unwrap();
        let (w, j0) = regression(&batch, 0.0);
        let mut full = w.clone();
        full.push(j0);
        let mut got = est.gradient.clone();
        got.push(est.j0.unwrap());
        prop_assert!(rel_err(&got, &full) < 1e-10, "enac {:?} vs regression {:?}", got, full);
    }

    #[test]
    fn tikhonov_enac_is_ridge_regression(k in 1usize..6, m in 1usize..12, seed in any::<u64>(), lambda in 0.01f64..10.0) {
        let batch = random_batch(k, 3, m, seed, false);
        let est = Enac::new().regularization(Regularization::Tikhonov { lambda }).estimate(&batch).unwrap();
        let (w, j0) = regression(&batch, m as f64 * lambda);
        let mut full = w;
        full.push(j0);
        let mut got = est.gradient.clone();
        got.push(est.j0.unwrap());
        prop_assert!(rel_err(&got, &full) < 1e-10, "{:?} vs {:?}", got, full);
    }

    #[test]
    fn pgt_equals_gpomdp(k in 1usize..6, s in 1usize..12, m in 1usize..12, seed in any::<u64>(), weighted in any::<bool>()) {
        let r = check_pgt_equals_gpomdp(k, s, m, seed, weighted);
        prop_assert!(r.is_ok(), "{}", r.unwrap_err());
    }

    #[test]
    fn enac_tv_equals_the_direct_solve_of_eq48(k in 1usize..5, s in 1usize..8, extra in 0usize..10, seed in any::<u64>(), weighted in any::<bool>()) {
        let m = 2 * (k + 1) + extra;
        let batch = random_batch(k, s, m, seed, weighted);
        let est = EnacTv::new().estimate(&batch).unwrap();
        let want = direct_table6(&batch, s);
        let mut got = est.gradient.clone();
        got.extend_from_slice(&est.baselines);
        prop_assert!(rel_err(&got, &want) < 1e-9, "{:?} vs {:?}", got, want);
    }

    #[test]
    fn segmented_enac_tv_equals_the_direct_solve_with_fewer_baselines(k in 1usize..5, s in 1usize..12, seg in 1usize..12, extra in 0usize..10, seed in any::<u64>(), weighted in any::<bool>()) {
        let nseg = seg.min(s);
        let m = 2 * (k + 1) + extra;
        let batch = random_batch(k, s, m, seed, weighted);
        let est = EnacTv::new().time_segments(nseg).estimate(&batch).unwrap();
        let want = direct_table6(&batch, nseg);
        let mut got = est.gradient.clone();
        got.extend_from_slice(&est.baselines);
        prop_assert!(rel_err(&got, &want) < 1e-9, "{:?} vs {:?}", got, want);
    }
}

#[test]
fn one_segment_per_step_is_the_literal_table6_bit_for_bit() {
    for seed in 0..20 {
        let (k, s) = (3, 9);
        let batch = random_batch(k, s, 2 * (k + 1) + seed as usize % 5, seed, seed % 2 == 0);
        let literal = EnacTv::new().estimate(&batch).unwrap();
        let segmented = EnacTv::new().time_segments(s).estimate(&batch).unwrap();
        assert_eq!(literal, segmented, "seed {seed}");
    }
    let batch = random_batch(2, 5, 8, 1, false);
    for bad in [0, 6] {
        let err = EnacTv::new()
            .time_segments(bad)
            .estimate(&batch)
            .unwrap_err();
        assert!(err.to_string().contains("time segments"), "{err}");
    }
}

#[test]
fn block_diagonal_enac_solves_each_block_alone() {
    let (k, s, m) = (6, 4, 15);
    let batch = random_batch(k, s, m, 3, true);
    let est = Enac::new()
        .block_diagonal(vec![2, 4])
        .estimate(&batch)
        .unwrap();
    // Sub-batches holding only one block's scores.
    let mut offset = 0;
    for (b, &n) in [2usize, 4].iter().enumerate() {
        let mut sub = RolloutBatch::new(n, s);
        for r in 0..m {
            let scores: Vec<f64> = batch
                .scores(r)
                .chunks(k)
                .flat_map(|row| row[offset..offset + n].to_vec())
                .collect();
            sub.push(&scores, batch.rewards(r), Some(batch.weights(r)))
                .unwrap();
        }
        let alone = Enac::new().estimate(&sub).unwrap();
        assert!(rel_err(&est.gradient[offset..offset + n], &alone.gradient) < 1e-12);
        assert!(
            (est.baselines[b] - alone.j0.unwrap()).abs() < 1e-10 * alone.j0.unwrap().abs().max(1.0)
        );
        let tv = EnacTv::new()
            .block_diagonal(vec![2, 4])
            .estimate(&batch)
            .unwrap();
        let tv_alone = EnacTv::new().estimate(&sub).unwrap();
        assert!(rel_err(&tv.gradient[offset..offset + n], &tv_alone.gradient) < 1e-10);
        offset += n;
    }
    // The Fisher matrix is block-diagonal.
    let f = est.fisher.unwrap();
    assert_eq!(f.get(0, 3), 0.0);
    assert!(f.get(3, 4) != 0.0);
    // Per-block returns: with every block given the batch's return, same result.
    let rets: Vec<f64> = batch.returns().iter().flat_map(|r| [*r, *r]).collect();
    let same = Enac::new()
        .block_diagonal(vec![2, 4])
        .estimate_block_returns(&batch, &rets)
        .unwrap();
    assert_eq!(same.gradient, est.gradient);
}

#[test]
fn pseudo_inverse_gives_the_minimum_norm_solution_on_rank_deficient_batches() {
    // Parameter 1 is never excited: its score is zero in every rollout.
    let (k, s, m) = (3, 2, 8);
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut batch = RolloutBatch::new(k, s);
    for _ in 0..m {
        let mut scores: Vec<f64> = (0..s * k).map(|_| rng.sample(StandardNormal)).collect();
        for step in 0..s {
            scores[step * k + 1] = 0.0;
        }
        let rewards = [scores[0] * 2.0 + 1.0, scores[2]];
        batch.push(&scores, &rewards, None).unwrap();
    }
    assert!(Enac::new().estimate(&batch).is_err());
    assert!(EnacTv::new().estimate(&batch).is_err());
    let est = Enac::new()
        .regularization(Regularization::PseudoInverse { rcond: 1e-10 })
        .estimate(&batch)
        .unwrap();
    assert!(est.gradient[1].abs() < 1e-12);
    assert!(est.gradient.iter().all(|v| v.is_finite()));
    // Agrees with the regression restricted to the excited parameters.
    let mut sub = RolloutBatch::new(2, s);
    for r in 0..m {
        let sc: Vec<f64> = batch
            .scores(r)
            .chunks(k)
            .flat_map(|row| [row[0], row[2]])
            .collect();
        sub.push(&sc, batch.rewards(r), None).unwrap();
    }
    let reduced = Enac::new().estimate(&sub).unwrap();
    assert!(rel_err(&[est.gradient[0], est.gradient[2]], &reduced.gradient) < 1e-9);
    let tv = EnacTv::new()
        .regularization(Regularization::PseudoInverse { rcond: 1e-10 })
        .estimate(&batch)
        .unwrap();
    assert!(tv.gradient[1].abs() < 1e-12);
    let tv_reduced = EnacTv::new().estimate(&sub).unwrap();
    assert!(rel_err(&[tv.gradient[0], tv.gradient[2]], &tv_reduced.gradient) < 1e-8);
}

#[test]
fn reinforce_matches_table3_by_hand_and_zero_denominators_give_zero_baselines() {
    // K = 2, S = 2; the second score is zero everywhere (as at k = 0 of a DMP).
    let mut batch = RolloutBatch::new(2, 2);
    batch
        .push(&[1.0, 0.0, 1.0, 0.0], &[1.0, 2.0], None)
        .unwrap(); // T = (2, 0), R = 3
    batch
        .push(&[-1.0, 0.0, 0.0, 0.0], &[0.0, 1.0], None)
        .unwrap(); // T = (-1, 0), R = 1
    let est = Reinforce::new().estimate(&batch).unwrap();
    let b0 = (4.0 * 3.0 + 1.0 * 1.0) / 5.0;
    assert_eq!(est.baselines, vec![b0, 0.0]);
    let g0 = (2.0 * (3.0 - b0) - (1.0 - b0)) / 2.0;
    assert!((est.gradient[0] - g0).abs() < 1e-15);
    assert_eq!(est.gradient[1], 0.0);
    let g = Gpomdp::new().estimate(&batch).unwrap();
    assert_eq!(g.baselines[1], 0.0);
    assert_eq!(g.baselines[3], 0.0);
    assert!(g.gradient.iter().all(|v| v.is_finite()));
}

#[test]
fn enac_rejects_too_few_rollouts_and_singular_fishers() {
    let batch = random_batch(4, 3, 4, 9, false);
    let err = Enac::new().estimate(&batch).unwrap_err();
    assert!(matches!(
        err,
        motorskill_estimators::EstimatorError::NotEnoughRollouts {
            needed: 5,
            found: 4,
            ..
        }
    ));
    assert!(err.to_string().contains("Tikhonov"));
    assert!(matches!(
        EnacTv::new().estimate(&batch),
        Err(motorskill_estimators::EstimatorError::NotEnoughRollouts { .. })
    ));
    assert_eq!(Enac::new().min_rollouts(4), 5);
    // Regularised, four rollouts suffice.
    let reg = Enac::new().regularization(Regularization::Tikhonov { lambda: 1e-3 });
    assert!(
        reg.estimate(&batch)
            .unwrap()
            .gradient
            .iter()
            .all(|v| v.is_finite())
    );
    // Duplicated rollouts: enough of them, but the Fisher matrix has rank 1.
    let mut dup = RolloutBatch::new(2, 1);
    for i in 0..5 {
        dup.push(&[1.0, 2.0], &[i as f64], None).unwrap();
    }
    let err = Enac::new().estimate(&dup).unwrap_err();
    assert!(
        matches!(
            err,
            motorskill_estimators::EstimatorError::IllConditioned { .. }
                | motorskill_estimators::EstimatorError::SingularMatrix { .. }
        ),
        "{err:?}"
    );
    assert!(
        Enac::new()
            .regularization(Regularization::Tikhonov { lambda: -1.0 })
            .estimate(&batch)
            .is_err()
    );
}
