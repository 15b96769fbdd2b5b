//! Behaviour tests of the 1-DOF benchmarks (docs/definition.md §2): the exact optimum θ*
//! (docs/definition.md §2.4), the rewards (docs/definition.md §2.3, Eqs. 51–52) and the analytic optimal
//! movements of Figs. 2–3.
//!
//! Every reference value is recomputed here from first principles (rewards
//! written out from docs/definition.md §2.3, the quadratic of J identified from evaluations
//! of J alone, cubics written out by hand), never pasted from program output.

use motorskill_primitives::rollout::Rollout;
use motorskill_sim::benchmark::{Benchmark, Optimum, PolicyKind, RewardSpec, TaskKind};
use nalgebra::{DMatrix, DVector};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

const PAIRS: [(PolicyKind, TaskKind); 4] = [
    (PolicyKind::Dmp, TaskKind::Reach),
    (PolicyKind::Dmp, TaskKind::Via),
    (PolicyKind::Spline, TaskKind::Reach),
    (PolicyKind::Spline, TaskKind::Via),
];

fn setup(p: PolicyKind, t: TaskKind) -> (Benchmark, Optimum) {
    let b = Benchmark::new(p, t).unwrap();
    let o = b.optimum().unwrap();
    (b, o)
}

fn j(b: &Benchmark, theta: &[f64]) -> f64 {
    b.noise_free_return(theta).unwrap()
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

fn add(a: &[f64], d: &[f64], s: f64) -> Vec<f64> {
    a.iter().zip(d).map(|(x, y)| x + s * y).collect()
}

/// Scales of a benchmark: ΔJ = J(θ*) − J(θ0) and the parameter scale
/// ‖θ* − θ0‖, so that tolerances are free of units.
fn scales(o: &Optimum) -> (f64, f64) {
    let dj = o.j_star - o.j0;
    let dtheta = norm(&add(&o.theta_star, &o.theta0, -1.0));
    (dj, dtheta)
}

/// θ* is a stationary point: central differences of J along every axis
/// vanish relative to the mean slope ΔJ/‖Δθ‖ between θ0 and θ*.
///
/// J is an exact quadratic, so a central difference equals the derivative up
/// to rounding; with steps h = 1e-3‖Δθ‖ the rounding floor is about
/// ε_mach·|J|/h, far below the 1e-6 relative tolerance.
#[test]
fn optimum_is_stationary() {
    for (p, t) in PAIRS {
        let (b, o) = setup(p, t);
        let (dj, dtheta) = scales(&o);
        assert!(dj > 0.0, "{p}/{t}: J(θ*) = {} ≤ J(θ0) = {}", o.j_star, o.j0);
        let slope = dj / dtheta;
        let h = 1e-3 * dtheta;
        for i in 0..b.num_params() {
            let mut e = vec![0.0; b.num_params()];
            e[i] = 1.0;
            let g = (j(&b, &add(&o.theta_star, &e, h)) - j(&b, &add(&o.theta_star, &e, -h)))
                / (2.0 * h);
            assert!(
                g.abs() <= 1e-6 * slope,
                "{p}/{t}: ∂J/∂θ_{i} = {g:e} at θ* (mean slope {slope:e})"
            );
        }
    }
}

/// No seeded random perturbation of θ*, at magnitudes from 1e-4 to 10 times
/// the parameter scale, improves on J(θ*); J is symmetric about θ* and its
/// second difference is negative and scales exactly with the square of the
/// step (J is an exact quadratic with maximum θ*).
#[test]
fn optimum_beats_random_perturbations_and_is_exact_quadratic() {
    let mut rng = ChaCha8Rng::seed_from_u64(2008);
    for (p, t) in PAIRS {
        let (b, o) = setup(p, t);
        let (dj, dtheta) = scales(&o);
        let k = b.num_params();
        for draw in 0..100 {
            let mag = [1e-4, 1e-2, 1.0, 10.0][draw % 4] * dtheta;
            let mut d: Vec<f64> = (0..k).map(|_| rng.random_range(-1.0..1.0)).collect();
            let n = norm(&d);
            d.iter_mut().for_each(|x| *x *= mag / n);
            let jp = j(&b, &add(&o.theta_star, &d, 1.0));
            let jm = j(&b, &add(&o.theta_star, &d, -1.0));
            let jp2 = j(&b, &add(&o.theta_star, &d, 2.0));
            assert!(
                jp <= o.j_star && jm <= o.j_star,
                "{p}/{t}: perturbation {draw} improves J"
            );
            // Rounding floor of J differences: a few ulps of the largest
            // reward sum involved.
            let floor = 1e-12 * (o.j_star.abs() + jp2.abs());
            // Second difference: −2 dᵀAd < 0.
            let second = jp + jm - 2.0 * o.j_star;
            assert!(
                second < 0.0,
                "{p}/{t}: second difference {second:e} not negative"
            );
            // Symmetry: the linear term vanishes at θ*.
            assert!(
                (jp - jm).abs() <= 1e-6 * mag * dj / dtheta + floor,
                "{p}/{t}: J(θ*+d) − J(θ*−d) = {:e}",
                jp - jm
            );
            // Exactness: J(θ*+2d) − J* = 4 (J(θ*+d) − J*).
            let (q1, q2) = (o.j_star - jp, o.j_star - jp2);
            assert!(
                (q2 - 4.0 * q1).abs() <= 1e-8 * q2 + floor,
                "{p}/{t}: not quadratic: {q2:e} vs 4·{q1:e}"
            );
        }
        assert!(o.j_star > o.j0);
    }
}

/// Gap of θ0 is 1 and of θ* is 0 (docs/definition.md §2.4), from freshly computed returns.
#[test]
fn gap_endpoints() {
    for (p, t) in PAIRS {
        let (b, o) = setup(p, t);
        assert_eq!(o.theta0, b.theta0());
        assert_eq!(b.gap(j(&b, b.theta0()), &o), 1.0, "{p}/{t}");
        assert_eq!(b.gap(j(&b, &o.theta_star), &o), 0.0, "{p}/{t}");
        // A point halfway (in θ) from θ0 to θ* closes exactly 3/4 of the gap.
        let mid: Vec<f64> = o
            .theta0
            .iter()
            .zip(&o.theta_star)
            .map(|(a, s)| 0.5 * (a + s))
            .collect();
        let g = b.gap(j(&b, &mid), &o);
        assert!((g - 0.25).abs() < 1e-9, "{p}/{t}: gap at midpoint {g}");
    }
}

/// Two calls give bit-identical optima.
#[test]
fn optimum_is_reproducible() {
    for (p, t) in PAIRS {
        let b = Benchmark::new(p, t).unwrap();
        let (o1, o2) = (b.optimum().unwrap(), b.optimum().unwrap());
        let bits = |o: &Optimum| {
            let mut v: Vec<u64> = o.theta_star.iter().map(|x| x.to_bits()).collect();
            v.push(o.j_star.to_bits());
            v.push(o.j0.to_bits());
            v
        };
        assert_eq!(bits(&o1), bits(&o2), "{p}/{t}");
        // A fresh benchmark gives the same bits too.
        let o3 = Benchmark::new(p, t).unwrap().optimum().unwrap();
        assert_eq!(bits(&o1), bits(&o3), "{p}/{t}");
    }
}

const CHILD_ENV: &str = "MOTORSKILL_TEST_OPTIMUM_CHILD";
const BEGIN: &str = "<<optimum-begin>>";
const END: &str = "<<optimum-end>>";

/// Run as a child process by [`optimum_prints_nothing`]; does nothing otherwise.
#[test]
fn optimum_prints_nothing_child() {
    if std::env::var_os(CHILD_ENV).is_none() {
        return;
    }
    use std::io::Write;
    for (p, t) in PAIRS {
        let b = Benchmark::new(p, t).unwrap();
        println!("{BEGIN}");
        eprintln!("{BEGIN}");
        std::io::stdout().flush().unwrap();
        let _ = b.optimum().unwrap();
        let _ = b.analytic_movement();
        std::io::stdout().flush().unwrap();
        println!("{END}");
        eprintln!("{END}");
    }
}

/// `optimum()` (and `analytic_movement()`) write nothing to stdout or stderr:
/// the test binary re-runs itself with output capture off and checks that
/// nothing appears between the markers.
#[test]
fn optimum_prints_nothing() {
    let exe = std::env::current_exe().unwrap();
    let out = std::process::Command::new(exe)
        .args([
            "--exact",
            "optimum_prints_nothing_child",
            "--nocapture",
            "--test-threads=1",
        ])
        .env(CHILD_ENV, "1")
        .output()
        .unwrap();
    assert!(out.status.success());
    for (name, stream) in [("stdout", &out.stdout), ("stderr", &out.stderr)] {
        let s = String::from_utf8_lossy(stream);
        let mut count = 0;
        let mut rest = &s[..];
        while let Some(i) = rest.find(BEGIN) {
            let after = &rest[i + BEGIN.len()..];
            let e = after.find(END).expect("end marker");
            assert_eq!(
                after[..e].trim(),
                "",
                "{name} got output: {:?}",
                &after[..e]
            );
            count += 1;
            rest = &after[e + END.len()..];
        }
        assert_eq!(count, PAIRS.len(), "{name}: markers missing");
    }
}

/// J(θ*) against an independent brute-force value: the quadratic
/// J(θ) = c + gᵀθ − θᵀAθ is identified from evaluations of J alone (at 0,
/// ±s·e_i and s(e_i + e_j)), its maximiser solved by nalgebra's LU, and the
/// model's maximum c + ¼ gᵀA⁻¹g compared to `optimum().j_star` to 1e-9.
#[test]
fn optimum_value_matches_brute_force_identification() {
    for (p, t) in PAIRS {
        let (b, o) = setup(p, t);
        let k = b.num_params();
        let (_, dtheta) = scales(&o);
        let s = dtheta;
        let unit = |i: usize, v: f64| {
            let mut e = vec![0.0; k];
            e[i] = v;
            e
        };
        let c = j(&b, &vec![0.0; k]);
        let jp: Vec<f64> = (0..k).map(|i| j(&b, &unit(i, s))).collect();
        let jm: Vec<f64> = (0..k).map(|i| j(&b, &unit(i, -s))).collect();
        let g = DVector::from_fn(k, |i, _| (jp[i] - jm[i]) / (2.0 * s));
        let mut a = DMatrix::zeros(k, k);
        for i in 0..k {
            a[(i, i)] = (2.0 * c - jp[i] - jm[i]) / (2.0 * s * s);
        }
        for i in 0..k {
            for jj in (i + 1)..k {
                let mut e = unit(i, s);
                e[jj] = s;
                let v = j(&b, &e);
                // v = c + s(g_i + g_j) − s²(A_ii + A_jj + 2A_ij)
                let aij = ((c + s * (g[i] + g[jj]) - v) / (s * s) - a[(i, i)] - a[(jj, jj)]) / 2.0;
                a[(i, jj)] = aij;
                a[(jj, i)] = aij;
            }
        }
        let x = a.clone().lu().solve(&g).expect("A is invertible");
        // θ* = ½A⁻¹g, J* = c + ¼gᵀA⁻¹g.
        let j_model = c + 0.25 * g.dot(&x);
        let theta_model: Vec<f64> = x.iter().map(|v| 0.5 * v).collect();
        let rel = (j_model - o.j_star).abs() / o.j_star.abs();
        assert!(
            rel < 1e-9,
            "{p}/{t}: J(θ*) = {} but brute force gives {j_model} (rel {rel:e})",
            o.j_star
        );
        // The return of the brute-force maximiser agrees as well.
        let j_at_model = j(&b, &theta_model);
        let rel = (j_at_model - o.j_star).abs() / o.j_star.abs();
        assert!(
            rel < 1e-9,
            "{p}/{t}: J(θ_model) = {j_at_model} vs {}",
            o.j_star
        );
        // θ* is the maximiser: the model's θ cannot do better beyond rounding.
        assert!(j_at_model <= o.j_star + 1e-13 * o.j_star.abs());
    }
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-13 * (1.0 + a.abs().max(b.abs()))
}

/// `RewardSpec::reward` against docs/definition.md §2.3 written out.
#[test]
fn rewards_follow_spec() {
    let reach = RewardSpec::of(TaskKind::Reach);
    let via = RewardSpec::of(TaskKind::Via);
    assert_eq!((reach.horizon, via.horizon), (200, 200));
    assert_eq!(via.via_step, 70);
    let (q, qd, u) = (0.3, -0.7, 2.5);
    // Reach (Eq. 51): c1 = 1/100 up to H/2, c2 = 1000 afterwards.
    for k in [0, 1, 50, 70, 99, 100] {
        assert!(
            close(reach.reward(k, q, qd, u), -u * u / 100.0),
            "reach k={k}"
        );
    }
    let late = -1000.0 * ((q - 1.0) * (q - 1.0) + qd * qd);
    for k in [101, 150, 200] {
        assert!(close(reach.reward(k, q, qd, u), late), "reach k={k}");
    }
    // At the goal at rest, the late reward is exactly 0 whatever u.
    assert_eq!(reach.reward(101, 1.0, 0.0, 5.0), 0.0);
    assert_eq!(reach.reward(100, 1.0, 0.0, 0.0), 0.0);
    // Via (Eq. 52): c1 = 1, c2 = 20, c3 = 20000 at F = 70 with p_F = 0.5.
    for k in [0, 69, 71, 100] {
        assert!(close(via.reward(k, q, qd, u), -u * u), "via k={k}");
    }
    let via_term = -u * u - 20000.0 * (q - 0.5) * (q - 0.5);
    assert!(close(via.reward(70, q, qd, u), via_term), "via k=70");
    assert!(close(via.reward(70, 0.5, qd, u), -u * u), "via k=70 at p_F");
    let late = -20.0 * ((q - 1.0) * (q - 1.0) + qd * qd);
    for k in [101, 200] {
        assert!(close(via.reward(k, q, qd, u), late), "via k={k}");
    }
    // The reward ignores u after H/2 and the state before.
    assert_eq!(via.reward(101, q, qd, 1.0), via.reward(101, q, qd, -9.0));
    assert_eq!(via.reward(100, 0.1, 3.0, u), via.reward(100, 0.9, -3.0, u));
}

/// Value, velocity and acceleration of a cubic Hermite segment on [0, d],
/// written out as a polynomial q0 + v0 t + a t² + b t³.
fn cubic(t: f64, d: f64, q0: f64, v0: f64, q1: f64, v1: f64) -> (f64, f64, f64) {
    let dq = q1 - q0;
    let a = (3.0 * dq - (2.0 * v0 + v1) * d) / (d * d);
    let b = ((v0 + v1) * d - 2.0 * dq) / (d * d * d);
    (
        q0 + v0 * t + a * t * t + b * t * t * t,
        v0 + 2.0 * a * t + 3.0 * b * t * t,
        2.0 * a + 6.0 * b * t,
    )
}

/// ∫q̈² of a cubic segment by composite Simpson (exact for the quadratic q̈²).
fn cost(d: f64, q0: f64, v0: f64, q1: f64, v1: f64) -> f64 {
    let n = 64;
    let h = d / n as f64;
    let f = |t: f64| cubic(t, d, q0, v0, q1, v1).2.powi(2);
    let mut s = f(0.0) + f(d);
    for i in 1..n {
        s += if i % 2 == 1 { 4.0 } else { 2.0 } * f(i as f64 * h);
    }
    s * h / 3.0
}

/// Reach: the analytic movement is the minimum-jerk-free cubic g(3s² − 2s³),
/// from rest at 0 to rest at g over T = 1 s, held at g afterwards.
#[test]
fn analytic_reach_is_the_cubic() {
    for p in PolicyKind::ALL {
        let b = Benchmark::new(p, TaskKind::Reach).unwrap();
        let m = b.analytic_movement();
        assert_eq!(m.q.len(), 201);
        let (g, tt) = (1.0, 1.0);
        for k in 0..=200 {
            let t = k as f64 * 0.01;
            assert!(close(m.t[k], t));
            let (q, qd, qdd) = if t < tt {
                let s = t / tt;
                (
                    g * (3.0 * s * s - 2.0 * s * s * s),
                    g * (6.0 * s - 6.0 * s * s) / tt,
                    g * (6.0 - 12.0 * s) / (tt * tt),
                )
            } else {
                (g, 0.0, 0.0)
            };
            assert!(
                close(m.q[k], q) && close(m.qd[k], qd) && close(m.qdd[k], qdd),
                "k={k}"
            );
        }
        assert_eq!((m.q[0], m.qd[0]), (0.0, 0.0));
        assert_eq!((m.q[100], m.qd[100]), (1.0, 0.0));
        // The cubic arrives at rest: the velocity just before T tends to 0.
        assert!(m.qd[99].abs() < 0.07 && m.q[99] > 0.999);
    }
}

/// Via: two cubics through p_F = 0.5 at t_F = 0.7 s with continuous position
/// and velocity; the via velocity minimises ∫q̈² among all cubic pairs.
#[test]
fn analytic_via_passes_the_via_point_optimally() {
    let b = Benchmark::new(PolicyKind::Dmp, TaskKind::Via).unwrap();
    let m = b.analytic_movement();
    let (tf, pf, tt, g) = (0.7, 0.5, 1.0, 1.0);
    assert!((m.t[70] - tf).abs() < 1e-12);
    assert!((m.q[70] - pf).abs() < 1e-12, "q(t_F) = {}", m.q[70]);
    assert_eq!((m.q[0], m.qd[0]), (0.0, 0.0));
    assert_eq!((m.q[100], m.qd[100]), (g, 0.0));
    let v = m.qd[70];
    // Continuity from the left: the first segment is a cubic, so q is
    // extrapolated exactly from 4 samples and q̇ from 3 (Lagrange).
    let lagrange = |ks: &[usize], vals: &[f64], t: f64| {
        let mut s = 0.0;
        for &ki in ks {
            let mut w = 1.0;
            for &kj in ks {
                if kj != ki {
                    w *= (t - m.t[kj]) / (m.t[ki] - m.t[kj]);
                }
            }
            s += w * vals[ki];
        }
        s
    };
    let q_left = lagrange(&[66, 67, 68, 69], &m.q, tf);
    let v_left = lagrange(&[67, 68, 69], &m.qd, tf);
    assert!((q_left - pf).abs() < 1e-9, "q(t_F−) = {q_left}");
    assert!(
        (v_left - v).abs() < 1e-9,
        "q̇(t_F−) = {v_left} vs q̇(t_F) = {v}"
    );
    // The samples are our own two-cubic construction with that via velocity.
    for k in 0..=100 {
        let t = m.t[k];
        let (q, qd, qdd) = if t < tf - 1e-9 {
            cubic(t, tf, 0.0, 0.0, pf, v)
        } else if t < tt - 1e-9 {
            cubic(t - tf, tt - tf, pf, v, g, 0.0)
        } else {
            (g, 0.0, 0.0)
        };
        let ok = (m.q[k] - q).abs() < 1e-9 && (m.qd[k] - qd).abs() < 1e-8;
        assert!(ok && (m.qdd[k] - qdd).abs() < 1e-6, "k={k}");
    }
    // Optimality of the via velocity among cubic pairs, numerically.
    let total = |w: f64| cost(tf, 0.0, 0.0, pf, w) + cost(tt - tf, pf, w, g, 0.0);
    let best = total(v);
    for dv in [-1.0, -0.1, -1e-3, 1e-3, 0.1, 1.0] {
        assert!(total(v + dv) > best, "via velocity {} beats {v}", v + dv);
    }
    // The cost is a parabola in w: its vertex from three samples is v.
    let (c0, c1, c2) = (total(v - 1.0), total(v), total(v + 1.0));
    let vertex = v - (c2 - c0) / (2.0 * (c2 - 2.0 * c1 + c0));
    assert!(
        (vertex - v).abs() < 1e-9,
        "optimal via velocity {vertex} vs {v}"
    );
}

/// A noise-free rollout of θ* of the spline ends at the goal at rest (its
/// last node is fixed at (g, 0), and PD tracking of a reachable trajectory
/// leaves a residual of ~1e-11 here; the bound is 1e-6).
///
/// Via: the reward sums −c1·u² over 101 steps (≈ 100·∫q̈²), so passing p_F
/// exactly (the two-cubic movement costs ≈ 3800) is dearer than the via
/// penalty saved; θ* of the spline trades the two and passes q(t_F) ≈ 0.68.
/// Checked: the via term pulls q(t_F) from the reach optimum's value towards
/// p_F, and the two-cubic movement itself, scored with the via reward, is
/// worse than J(θ*).
#[test]
fn spline_optimum_reaches_goal() {
    let mut q_tf = Vec::new();
    for t in TaskKind::ALL {
        let (b, o) = setup(PolicyKind::Spline, t);
        let mut out = Rollout::default();
        b.rollout(&o.theta_star, None::<(&_, &mut ChaCha8Rng)>, &mut out)
            .unwrap();
        let (q, qd) = (*out.q.last().unwrap(), *out.qd.last().unwrap());
        assert!(
            (q - 1.0).abs() < 1e-6 && qd.abs() < 1e-6,
            "{t}: q(H) = {q}, q̇(H) = {qd}"
        );
        // Already close after the movement phase (k = H/2 + 1, the first step
        // with the goal cost).
        assert!(
            (out.q[101] - 1.0).abs() < 2e-2,
            "{t}: q(T) = {}",
            out.q[101]
        );
        q_tf.push(out.q[70]);
        if t == TaskKind::Via {
            let spec = b.reward_spec();
            let an = b.analytic_movement();
            let j_an: f64 = (0..an.q.len())
                .map(|k| spec.reward(k, an.q[k], an.qd[k], an.qdd[k]))
                .sum();
            assert!(
                j_an < o.j_star,
                "two-cubic movement J = {j_an} vs J(θ*) = {}",
                o.j_star
            );
        }
    }
    let (reach, via) = (q_tf[0], q_tf[1]);
    assert!(
        0.5 < via && via < reach,
        "q(t_F): reach θ* {reach}, via θ* {via}"
    );
}

/// The DMP's θ* movement lies near the analytic optimum. Loose: a DMP with
/// 10 basis functions cannot represent the cubic(s) exactly and its reward
/// trades acceleration against the goal cost. Reach: max position error 0.06
/// (measured 0.030). Via: up to t_F the error stays below 0.15 (measured
/// 0.095) and q(t_F) is within 0.02 of p_F (measured 0.0044); afterwards the
/// DMP arrives late (the goal weight c2 = 20 is small, so q(T) ≈ 0.80), and
/// is at the goal within 1e-2 at H.
#[test]
fn dmp_optimum_is_near_analytic_movement() {
    for t in TaskKind::ALL {
        let (b, o) = setup(PolicyKind::Dmp, t);
        let mv = b.movement(&o.theta_star).unwrap();
        let an = b.analytic_movement();
        let upto = match t {
            TaskKind::Reach => 201,
            TaskKind::Via => 71,
        };
        let max_err = |q: &[f64]| {
            q[..upto]
                .iter()
                .zip(&an.q)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max)
        };
        let err = max_err(&mv.q);
        let bound = if t == TaskKind::Reach { 0.06 } else { 0.15 };
        assert!(err < bound, "{t}: max |q − q_analytic| = {err}");
        // θ0 = 0 is much further from the analytic movement than θ*.
        let err0 = max_err(&b.movement(b.theta0()).unwrap().q);
        assert!(err < 0.5 * err0, "{t}: θ* error {err} vs θ0 error {err0}");
        assert!((mv.q[200] - 1.0).abs() < 1e-2, "{t}: q(H) = {}", mv.q[200]);
        if t == TaskKind::Via {
            assert!((mv.q[70] - 0.5).abs() < 0.02, "q(t_F) = {}", mv.q[70]);
        }
    }
}
