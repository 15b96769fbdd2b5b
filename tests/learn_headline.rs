//! The learn headline: eNAC on DMP reach reaches gap 1e-2 within 1000
//! rollouts.

mod common;

use common::json_out;

#[test]
fn learn_enac_dmp_reach_reaches_the_headline_gap() {
    let v = json_out(&[
        "learn",
        "--policy",
        "dmp",
        "--task",
        "reach",
        "--estimator",
        "enac",
        "--rollouts",
        "1000",
        "--seed",
        "0",
        "--json",
    ]);
    let gap = v["final_gap"].as_f64().unwrap();
    assert!(gap <= 1e-2, "final gap {gap}");
    assert!(v["final_return"].as_f64().unwrap() < 0.0);
    assert!(v["rollouts"].as_u64().unwrap() <= 1000);
    assert_eq!(v["theta"].as_array().unwrap().len(), 10);
}
