//! Behaviour of the motor primitives: Jacobians, scores, convergence, scaling,
//! spline continuity and imitation.

use motorskill_primitives::dmp::{DmpConfig, DmpState, MultiDmp};
use motorskill_primitives::exploration::Exploration;
use motorskill_primitives::imitation::{Demonstration, FitMethod, fit_dmp, fit_spline_nodes};
use motorskill_primitives::rollout::{MultiRollout, NoiseSharing, Rollout, rollout, rollout_multi};
use motorskill_primitives::spline::{SplineConfig, SplineState};
use motorskill_primitives::{LinearPolicy, PrimitiveError};
use proptest::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn noise_free<P: LinearPolicy>(p: &P, theta: &[f64]) -> Rollout {
    let mut out = Rollout::default();
    rollout(
        p,
        theta,
        None::<(&Exploration, &mut ChaCha8Rng)>,
        p.num_steps(),
        |_, _, _, _| 0.0,
        &mut out,
    )
    .unwrap();
    out
}

/// Checks B_k against central differences of μ_k at a fixed visited state.
fn check_jacobian<P: LinearPolicy>(p: &P, theta: &[f64], state: &P::State, k: usize) {
    let h = 1e-6;
    let b = p.jacobian(k);
    for i in 0..theta.len() {
        let mut tp = theta.to_vec();
        let mut tm = theta.to_vec();
        tp[i] += h;
        tm[i] -= h;
        let fd = (p.mean(k, state, &tp) - p.mean(k, state, &tm)) / (2.0 * h);
        let scale = 1.0 + b[i].abs();
        assert!(
            (fd - b[i]).abs() < 1e-6 * scale,
            "k={k} i={i}: fd {fd} vs B {}",
            b[i]
        );
    }
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 32,
        // The same cases on every run and machine; nothing is persisted.
        rng_seed: proptest::test_runner::RngSeed::Fixed(2008),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn dmp_jacobian_matches_finite_differences(theta in prop::collection::vec(-50.0..50.0f64, 10), k in 0usize..201, y in -2.0..2.0f64, z in -5.0..5.0f64) {
        let dmp = DmpConfig::default().build().unwrap();
        check_jacobian(&dmp, &theta, &DmpState { y, z }, k);
    }

    #[test]
    fn spline_jacobian_matches_finite_differences(theta in prop::collection::vec(-2.0..2.0f64, 10), k in 0usize..201, q in -2.0..2.0f64, qd in -5.0..5.0f64) {
        let sp = SplineConfig::default().build().unwrap();
        check_jacobian(&sp, &theta, &SplineState { q, qd }, k);
    }
}

/// Log-density of the applied actions `u` as a function of θ, the states being
/// fixed by `u` (the plant does not depend on θ).
fn log_density<P: LinearPolicy>(
    p: &P,
    ex: &Exploration,
    theta: &[f64],
    u: &[f64],
    upto: usize,
) -> f64 {
    let mut st = p.initial_state();
    let mut e = Vec::with_capacity(upto);
    for (k, &uk) in u.iter().enumerate().take(upto) {
        e.push(uk - p.mean(k, &st, theta));
        p.advance(&mut st, uk);
    }
    ex.log_density(&e)
}

fn check_scores<P: LinearPolicy>(p: &P, theta: &[f64], ex: Exploration, seed: u64) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out = Rollout::default();
    let steps = 60;
    rollout(
        p,
        theta,
        Some((&ex, &mut rng)),
        steps,
        |_, _, _, _| 0.0,
        &mut out,
    )
    .unwrap();
    let kdim = theta.len();
    let h = 1e-5;
    // ψ_k = ∇θ log p(u_0..u_k) − ∇θ log p(u_0..u_{k−1}).
    for k in [0, 1, 2, 17, 40, steps - 1] {
        for i in 0..kdim {
            let grad = |upto: usize| {
                if upto == 0 {
                    return 0.0;
                }
                let mut tp = theta.to_vec();
                let mut tm = theta.to_vec();
                tp[i] += h;
                tm[i] -= h;
                (log_density(p, &ex, &tp, &out.qdd, upto)
                    - log_density(p, &ex, &tm, &out.qdd, upto))
                    / (2.0 * h)
            };
            let fd = grad(k + 1) - grad(k);
            let psi = out.score(k)[i];
            assert!(
                (fd - psi).abs() < 1e-4 * (1.0 + psi.abs()),
                "k={k} i={i}: fd {fd} vs ψ {psi}"
            );
        }
    }
}

#[test]
fn dmp_scores_match_log_density_white_and_ar1() {
    let dmp = DmpConfig::default().build().unwrap();
    let theta: Vec<f64> = (0..10).map(|i| (i as f64 - 4.5) * 3.0).collect();
    check_scores(&dmp, &theta, Exploration::white(2.0).unwrap(), 1);
    check_scores(&dmp, &theta, Exploration::ar1(2.0, 0.8).unwrap(), 2);
}

#[test]
fn spline_scores_match_log_density_white_and_ar1() {
    let cfg = SplineConfig::default();
    let sp = cfg.build().unwrap();
    let theta = cfg.straight_line();
    check_scores(&sp, &theta, Exploration::white(0.5).unwrap(), 3);
    check_scores(&sp, &theta, Exploration::ar1(0.5, 0.5).unwrap(), 4);
}

#[test]
fn zero_weight_dmp_converges_to_goal() {
    for goal in [1.0, -0.7, 3.0] {
        // Run 10 s: the goal is an attractor.
        let dmp = DmpConfig::default()
            .goal(goal)
            .steps(1001, 100)
            .build()
            .unwrap();
        let out = noise_free(&dmp, &[0.0; 10]);
        let (q, qd) = (*out.q.last().unwrap(), *out.qd.last().unwrap());
        assert!((q - goal).abs() < 1e-9 * goal.abs(), "goal {goal}: q = {q}");
        assert!(qd.abs() < 1e-9 * goal.abs(), "goal {goal}: qd = {qd}");
        // Monotone approach (critically damped, no overshoot).
        assert!(out.q.windows(2).all(|w| (w[1] - w[0]) * goal >= -1e-15));
        // The benchmark's B_0 vanishes because v = 0 at k = 0.
        assert!(dmp.jacobian(0).iter().all(|&b| b == 0.0));
    }
}

#[test]
fn goal_scaling_scales_the_movement() {
    let theta: Vec<f64> = (0..10)
        .map(|i| ((i * 7) % 5) as f64 * 10.0 - 20.0)
        .collect();
    let a = noise_free(&DmpConfig::default().build().unwrap(), &theta);
    let b = noise_free(&DmpConfig::default().goal(2.5).build().unwrap(), &theta);
    for k in 0..a.len() {
        assert!((b.q[k] - 2.5 * a.q[k]).abs() < 1e-12 * (1.0 + b.q[k].abs()));
        assert!((b.qd[k] - 2.5 * a.qd[k]).abs() < 1e-11 * (1.0 + b.qd[k].abs()));
    }
    // Shifting the start shifts and scales: y − y0 ∝ g − y0.
    let c = noise_free(
        &DmpConfig::default().start(0.5).goal(3.0).build().unwrap(),
        &theta,
    );
    for k in 0..a.len() {
        assert!(((c.q[k] - 0.5) - 2.5 * a.q[k]).abs() < 1e-11);
    }
}

#[test]
fn tau_scaling_speeds_up_the_movement() {
    // (τ, dt) and (2τ, dt/2) visit the same positions step by step; velocities double.
    let theta: Vec<f64> = (0..10).map(|i| (i as f64).sin() * 30.0).collect();
    let slow = DmpConfig::default().build().unwrap();
    let fast = DmpConfig::default().tau(1.0).dt(0.005).build().unwrap();
    let a = noise_free(&slow, &theta);
    let b = noise_free(&fast, &theta);
    for k in 0..a.len() {
        assert!((a.q[k] - b.q[k]).abs() < 1e-12, "k={k}");
        assert!((2.0 * a.qd[k] - b.qd[k]).abs() < 1e-11, "k={k}");
        assert!((b.t[k] - 0.5 * a.t[k]).abs() < 1e-12);
    }
}

#[test]
fn spline_boundary_conditions_and_c1_continuity() {
    let cfg = SplineConfig::default();
    let sp = cfg.build().unwrap();
    let theta: Vec<f64> = (0..10).map(|i| 0.3 * (i as f64).cos()).collect();
    let d0 = sp.desired(0.0, &theta);
    assert!(d0[0].abs() < 1e-15 && d0[1].abs() < 1e-15);
    let eps = 1e-9;
    let dt = sp.desired(cfg.duration - eps, &theta);
    assert!((dt[0] - cfg.goal).abs() < 1e-7 && dt[1].abs() < 1e-6);
    assert_eq!(sp.desired(cfg.duration, &theta), [cfg.goal, 0.0, 0.0]);
    for j in 1..cfg.segments {
        let tj = j as f64 * cfg.duration / cfg.segments as f64;
        let left = sp.desired(tj - eps, &theta);
        let right = sp.desired(tj + eps, &theta);
        assert!(
            (left[0] - right[0]).abs() < 1e-7,
            "position jump at node {j}"
        );
        assert!(
            (left[1] - right[1]).abs() < 1e-6,
            "velocity jump at node {j}"
        );
        // Node values are the parameters.
        let at = sp.desired(tj, &theta);
        assert!((at[0] - theta[2 * (j - 1)]).abs() < 1e-12);
        assert!((at[1] - theta[2 * (j - 1) + 1]).abs() < 1e-12);
    }
    // The straight-line start is straight between the inner nodes (the end
    // nodes are at rest, docs/definition.md §2.2).
    let line = cfg.straight_line();
    for t in [0.2, 0.33, 0.5, 0.8] {
        let d = sp.desired(t, &line);
        assert!((d[0] - t).abs() < 1e-12, "{t}: {d:?}");
        assert!((d[1] - 1.0).abs() < 1e-9, "{t}: {d:?}");
        assert!(d[2].abs() < 1e-9, "{t}: {d:?}");
    }
}

#[test]
fn dmp_imitation_recovers_a_representable_movement() {
    let dmp = DmpConfig::default().build().unwrap();
    let truth: Vec<f64> = (0..10).map(|i| 40.0 * ((i as f64) * 0.9).sin()).collect();
    let demo_run = noise_free(&dmp, &truth);
    let demo = Demonstration::new(
        0.01,
        demo_run.q.clone(),
        demo_run.qd.clone(),
        demo_run.qdd.clone(),
    )
    .unwrap();
    let fit = fit_dmp(&dmp, &demo, FitMethod::default()).unwrap();
    let err = fit
        .iter()
        .zip(&truth)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(err < 1e-5 * 40.0, "max weight error {err}");
    let replay = noise_free(&dmp, &fit);
    let qerr = replay
        .q
        .iter()
        .zip(&demo_run.q)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(qerr < 1e-6, "max position error {qerr}");
    // LWR is approximate but close.
    let lwr = fit_dmp(&dmp, &demo, FitMethod::Lwr).unwrap();
    let replay = noise_free(&dmp, &lwr);
    let qerr = replay
        .q
        .iter()
        .zip(&demo_run.q)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(qerr < 0.1, "LWR position error {qerr}");
}

#[test]
fn spline_imitation_recovers_nodes() {
    let cfg = SplineConfig::default();
    let sp = cfg.build().unwrap();
    let truth: Vec<f64> = (0..10).map(|i| 0.5 + 0.4 * (i as f64).sin()).collect();
    let (mut q, mut qd, mut qdd) = (vec![], vec![], vec![]);
    for k in 0..=100 {
        let d = sp.desired(k as f64 * 0.01, &truth);
        q.push(d[0]);
        qd.push(d[1]);
        qdd.push(d[2]);
    }
    let demo = Demonstration::new(0.01, q, qd, qdd).unwrap();
    let fit = fit_spline_nodes(&sp, &demo, 1e-2).unwrap();
    for (a, b) in fit.iter().zip(&truth) {
        assert!((a - b).abs() < 1e-6, "{a} vs {b}");
    }
}

#[test]
fn multi_dmp_shares_phase_and_noise() {
    let m = MultiDmp::new(
        &DmpConfig::default(),
        &[(0.0, 1.0), (0.5, 0.5), (1.0, -1.0)],
    )
    .unwrap();
    assert_eq!(m.num_params(), 30);
    let theta = vec![1.0; 30];
    let ex = [
        Exploration::white(1.0).unwrap(),
        Exploration::white(2.0).unwrap(),
        Exploration::white(0.5).unwrap(),
    ];
    let mut out = MultiRollout::default();
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    rollout_multi(
        m.dofs(),
        &theta,
        Some((&ex[..], NoiseSharing::Shared, &mut rng)),
        201,
        &mut out,
    )
    .unwrap();
    let mut clean = MultiRollout::default();
    rollout_multi(
        m.dofs(),
        &theta,
        None::<(&[Exploration], NoiseSharing, &mut ChaCha8Rng)>,
        201,
        &mut clean,
    )
    .unwrap();
    // A joint starting at its goal stays put without forcing, and moves with it.
    assert!(clean.q.chunks(3).any(|s| (s[1] - 0.5).abs() > 1e-6));
    // The shared draw: exploration of DOF j is σ_j η_k for the same η_k. Noise
    // at step k shows in q at k+2 (z then y); compare accelerations instead:
    // u − μ is the noise; recover μ from the noisy run's own states.
    let eta: Vec<f64> = (0..201)
        .map(|k| {
            let j = 0;
            let d = m.dof(j);
            let st = DmpState {
                y: out.q[k * 3 + j],
                z: out.qd[k * 3 + j] / d.tau(),
            };
            (out.qdd[k * 3 + j] - d.mean(k, &st, &theta[0..10])) / 1.0
        })
        .collect();
    for (k, &eta_k) in eta.iter().enumerate() {
        let d = m.dof(1);
        let st = DmpState {
            y: out.q[k * 3 + 1],
            z: out.qd[k * 3 + 1] / d.tau(),
        };
        let e1 = out.qdd[k * 3 + 1] - d.mean(k, &st, &theta[10..20]);
        assert!((e1 - 2.0 * eta_k).abs() < 1e-9);
    }
}

#[test]
fn bad_parameters_are_typed_errors() {
    assert!(matches!(
        DmpConfig::default().tau(-1.0).build(),
        Err(PrimitiveError::InvalidParameter { name: "tau", .. })
    ));
    assert!(matches!(
        DmpConfig::default().tau(f64::NAN).build(),
        Err(PrimitiveError::InvalidParameter { .. })
    ));
    assert!(matches!(
        Exploration::white(0.0),
        Err(PrimitiveError::InvalidParameter { name: "sigma", .. })
    ));
    assert!(Exploration::ar1(1.0, 1.0).is_err());
    let dmp = DmpConfig::default().build().unwrap();
    let mut out = Rollout::default();
    let r = rollout(
        &dmp,
        &[0.0; 9],
        None::<(&Exploration, &mut ChaCha8Rng)>,
        201,
        |_, _, _, _| 0.0,
        &mut out,
    );
    assert!(matches!(
        r,
        Err(PrimitiveError::SizeMismatch {
            expected: 10,
            found: 9,
            ..
        })
    ));
    let mut th = vec![0.0; 10];
    th[3] = f64::NAN;
    let r = rollout(
        &dmp,
        &th,
        None::<(&Exploration, &mut ChaCha8Rng)>,
        201,
        |_, _, _, _| 0.0,
        &mut out,
    );
    assert!(matches!(r, Err(PrimitiveError::NonFinite { index: 3, .. })));
}
