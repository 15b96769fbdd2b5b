//! The T-ball headline: `tball --rollouts 300 --seed 0` sends the ball at
//! least 5 m, with the same summary for 1 and 2 worker threads.

mod common;

use common::json_out;

/// The headline run, `tball --rollouts 300 --seed 0 --json`: the
/// learned swing sends the ball at least 5 m, clearly further than the
/// imitated one, and the summary is the same for 1 and 2 worker threads.
#[test]
fn headline_run_reaches_five_metres_for_any_thread_count() {
    let run = |threads: &str| {
        let mut v = json_out(&[
            "tball",
            "--rollouts",
            "300",
            "--seed",
            "0",
            "--json",
            "--threads",
            threads,
        ]);
        v.as_object_mut().unwrap().remove("elapsed_s");
        v
    };
    let one = run("1");
    let two = run("2");
    assert_eq!(one, two, "summary depends on the thread count");
    let imitation = one["imitation_distance"].as_f64().unwrap();
    let learned = one["final_distance"].as_f64().unwrap();
    assert_eq!(one["rollouts"], 300);
    assert!(learned >= 5.0, "final distance {learned} m < 5 m");
    assert!(
        imitation < learned - 1.0,
        "imitation {imitation} m not clearly below {learned} m"
    );
}
