//! The noise-free analysis of `conditioning` against exact ascent run on the
//! benchmarks themselves (gaps from noise-free rollouts, docs/definition.md §2.4).

use motorskill_sim::benchmark::{Benchmark, PolicyKind, TaskKind};
use motorskill_sim::conditioning::{ExactAscent, conditioning};
use nalgebra::{DMatrix, DVector};

/// Runs exact ascent `θ ← θ + h P(b − Aθ)` (P = I or G⁻¹) for `n` updates and
/// returns the gap of every iterate, measured by rollouts.
fn run(bench: &Benchmark, natural: bool, h: f64, n: u64) -> Vec<f64> {
    let q = bench.quadratic().unwrap();
    let k = q.k;
    let a = DMatrix::from_column_slice(k, k, &q.a);
    let b = DVector::from_column_slice(&q.b);
    let g = DMatrix::from_column_slice(k, k, &bench.exploration_metric())
        .cholesky()
        .unwrap();
    let opt = bench.optimum().unwrap();
    let mut theta = DVector::from_column_slice(bench.theta0());
    let mut gaps = Vec::new();
    for _ in 0..=n {
        let j = bench.noise_free_return(theta.as_slice()).unwrap();
        gaps.push(bench.gap(j, &opt));
        let d = &b - &a * &theta;
        let d = if natural { g.solve(&d) } else { d };
        theta += d * h;
    }
    gaps
}

fn check(bench: &Benchmark, a: &ExactAscent, natural: bool, thr: f64, which: usize) {
    let (n, frac) = a.to_gap[which].expect("reached");
    let lmax = a.eigenvalues[a.eigenvalues.len() - 1];
    let gaps = run(bench, natural, 2.0 * frac / lmax, n);
    assert!(
        gaps[n as usize] <= thr * (1.0 + 1e-9),
        "after {n} updates the gap is {} > {thr}",
        gaps[n as usize]
    );
    assert!(
        gaps[n as usize - 1] > thr * (1.0 - 1e-9),
        "the gap reached {thr} before {n} updates"
    );
}

#[test]
fn update_counts_match_exact_ascent_on_the_benchmark() {
    for (p, t) in [
        (PolicyKind::Dmp, TaskKind::Reach),
        (PolicyKind::Dmp, TaskKind::Via),
        (PolicyKind::Spline, TaskKind::Reach),
    ] {
        let bench = Benchmark::new(p, t).unwrap();
        let c = conditioning(&bench, &[1e-2, 1e-3]).unwrap();
        for which in 0..2 {
            let thr = c.thresholds[which];
            check(&bench, &c.vanilla, false, thr, which);
            check(&bench, &c.natural, true, thr, which);
        }
    }
}

#[test]
fn fisher_metric_is_the_exploration_covariance_of_the_scores() {
    // For white exploration E[(Σψ)(Σψ)ᵀ] = G/σ² (Eq. 29): check G against
    // the sample second moment of the scores' sums over many rollouts.
    use motorskill_primitives::exploration::Exploration;
    use motorskill_primitives::rollout::Rollout;
    use rand::SeedableRng;
    let bench = Benchmark::new(PolicyKind::Dmp, TaskKind::Reach).unwrap();
    let k = bench.num_params();
    let sigma = 0.5;
    let ex = Exploration::white(sigma).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let n = 20_000;
    let mut f = DMatrix::<f64>::zeros(k, k);
    let mut out = Rollout::default();
    let theta = vec![0.0; k];
    for _ in 0..n {
        bench
            .rollout(&theta, Some((&ex, &mut rng)), &mut out)
            .unwrap();
        let mut s = DVector::<f64>::zeros(k);
        for step in 0..out.len() {
            s += DVector::from_column_slice(out.score(step));
        }
        f += &s * s.transpose();
    }
    f /= n as f64;
    let g = DMatrix::from_column_slice(k, k, &bench.exploration_metric()) / (sigma * sigma);
    let rel = (&f - &g).norm() / g.norm();
    assert!(rel < 0.05, "sample Fisher differs from G/σ² by {rel}");
}

#[test]
fn natural_eigenvalues_are_those_of_g_inverse_a() {
    // The whitening: the product of the natural eigenvalues is det(A)/det(G).
    let bench = Benchmark::new(PolicyKind::Dmp, TaskKind::Reach).unwrap();
    let c = conditioning(&bench, &[1e-2]).unwrap();
    let q = bench.quadratic().unwrap();
    let k = q.k;
    let a = DMatrix::from_column_slice(k, k, &q.a);
    let g = DMatrix::from_column_slice(k, k, &bench.exploration_metric());
    let log_det_ratio = a.cholesky().unwrap().l().diagonal().map(f64::ln).sum() * 2.0
        - g.cholesky().unwrap().l().diagonal().map(f64::ln).sum() * 2.0;
    let log_prod: f64 = c.natural.eigenvalues.iter().map(|l| l.ln()).sum();
    assert!((log_det_ratio - log_prod).abs() < 1e-6 * log_det_ratio.abs().max(1.0));
}

#[test]
fn exact_gradient_is_the_derivative_of_the_noise_free_return() {
    use motorskill_sim::accuracy::exact_gradient;
    for (p, t) in [
        (PolicyKind::Dmp, TaskKind::Via),
        (PolicyKind::Spline, TaskKind::Reach),
    ] {
        let bench = Benchmark::new(p, t).unwrap();
        let theta: Vec<f64> = bench
            .theta0()
            .iter()
            .enumerate()
            .map(|(i, x)| x + 0.1 * i as f64)
            .collect();
        let g = exact_gradient(&bench, &theta).unwrap();
        let h = 1e-3;
        for i in 0..theta.len() {
            let mut up = theta.clone();
            up[i] += h;
            let mut down = theta.clone();
            down[i] -= h;
            let fd = (bench.noise_free_return(&up).unwrap()
                - bench.noise_free_return(&down).unwrap())
                / (2.0 * h);
            assert!(
                (fd - g[i]).abs() <= 1e-6 * g[i].abs().max(1.0),
                "{p} {t}: ∂J/∂θ_{i} = {fd} by differences, {} exact",
                g[i]
            );
        }
    }
}
