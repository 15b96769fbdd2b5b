//! The T-ball headline (issue #14 item 1, BENCHMARKS.md §2.1):
//! `tball --rollouts 300 --seed 0 --seeds 10 --json` with the default method
//! sends the ball at least 5.0 m in the median over the ten seeds and at
//! least 4.5 m on every seed, every seed ending with at least 90 % of the
//! best swing it met, every final swing within every URDF limit (speed,
//! effort with gravity compensation included, position: enforced by the
//! simulation since issue #20, so a ratio above 1 is a bug) and none
//! diverged; the median and the worst seed are the ones measured on
//! 2026-12-24 (BENCHMARKS.md §2.2), to the millimetre; and seed 0's run gives
//! the same summary with 1 worker thread as inside the ten-seed run with 2.
//!
//! Cost: 3 300 learning rollouts; about 13 s with the dev profile on the
//! 2-core box (2026-12-24, limits enforced, every swing simulated to its end).

mod common;

/// Median and worst final distance (m) of the ten seeds, as measured for
/// BENCHMARKS.md §2.2 with the limits enforced.
const MEDIAN_M: f64 = 9.290_876_876_592_19;
const WORST_M: f64 = 7.451_658_105_654_014;

use common::json_out;

fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    }
}

/// The must-show run, and its seed 0 again with one thread.
#[test]
fn ten_seeds_reach_five_metres_and_hold_for_any_thread_count() {
    let ten = json_out(&[
        "tball",
        "--rollouts",
        "300",
        "--seed",
        "0",
        "--seeds",
        "10",
        "--json",
        "--threads",
        "2",
    ]);
    let seeds = ten["seeds"].as_array().expect("one summary per seed");
    assert_eq!(seeds.len(), 10);
    let mut finals = Vec::new();
    for s in seeds {
        assert_eq!(s["rollouts"], 300);
        let (seed, f, best) = (
            s["seed"].as_u64().unwrap(),
            s["final_distance"].as_f64().unwrap(),
            s["best_distance"].as_f64().unwrap(),
        );
        assert!(f >= 4.5, "seed {seed}: final distance {f} m < 4.5 m");
        assert!(
            f >= 0.9 * best,
            "seed {seed}: final {f} m below 90 % of the best {best} m"
        );
        let speed = s["speed_ratio"].as_f64().unwrap();
        assert!(
            speed <= 1.0,
            "seed {seed}: a joint at {speed} times its URDF velocity limit"
        );
        let effort = s["effort_ratio"].as_f64().unwrap();
        assert!(
            effort <= 1.0,
            "seed {seed}: a joint at {effort} times its URDF effort limit"
        );
        let excess = s["position_excess"].as_f64().unwrap();
        assert!(
            excess == 0.0,
            "seed {seed}: a joint {excess} rad past a limit"
        );
        assert!(s.get("final_diverged").is_none(), "seed {seed} diverged");
        finals.push(f);
    }
    let med = median(&finals);
    assert!(med >= 5.0, "median final distance {med} m < 5.0 m");
    let worst = finals.iter().copied().fold(f64::INFINITY, f64::min);
    // The measurement of BENCHMARKS.md §2.2 (2026-12-24).
    for (what, got, want) in [("median", med, MEDIAN_M), ("worst", worst, WORST_M)] {
        assert!(
            (got - want).abs() < 1e-3,
            "{what} final distance {got} m, measured {want} m"
        );
    }
    let imitation = ten["imitation_distance"].as_f64().unwrap();
    assert!(
        imitation < med - 1.0,
        "imitation {imitation} m not clearly below {med} m"
    );

    let mut one = json_out(&[
        "tball",
        "--rollouts",
        "300",
        "--seed",
        "0",
        "--json",
        "--threads",
        "1",
    ]);
    let obj = one.as_object_mut().unwrap();
    obj.retain(|k, _| !(k.starts_with("imitation_") || k == "elapsed_s"));
    assert_eq!(one, seeds[0], "seed 0 depends on the thread count");
}
