#![cfg(feature = "tball")]
//! Behaviour of the T-ball simulation: hit detection, ballistic estimate vs simulated
//! flight, controller tracking, determinism and error cases.

use motorskill_sim::tball::{
    ARM7_URDF, ControllerGains, EpisodeOptions, JointTrajectory, NUM_JOINTS, TballConfig,
    TballError, TballSim, ballistic_landing_x, demonstration_swing,
};

fn sim() -> TballSim {
    TballSim::from_urdf_str(ARM7_URDF, TballConfig::default()).expect("default sim builds")
}

fn hold(sim: &TballSim, n: usize) -> JointTrajectory {
    let q0 = sim.initial_configuration();
    JointTrajectory {
        dt: sim.config().policy_dt,
        q: vec![q0; n],
        qd: vec![[0.0; NUM_JOINTS]; n],
        qdd: vec![[0.0; NUM_JOINTS]; n],
    }
}

#[test]
fn ballistic_estimate_matches_simulated_flight() {
    let sim = sim();
    let demo = demonstration_swing(&sim);
    let options = EpisodeOptions {
        simulate_flight: true,
        stop_after_release: false,
        ..Default::default()
    };
    let ep = sim.episode_with(&demo, &options).expect("episode runs");
    assert!(ep.hit, "the tracked demonstration touches the ball");
    let v = ep.ball_velocity.expect("velocity measured after the hit");
    let p = ep.release_position.expect("release position");
    assert!(v[0] > 0.5, "the ball leaves along +x: {v:?}");
    let simulated = ep
        .simulated_distance
        .expect("the ball lands within the flight limit");
    // The simulated flight integrates gravity with semi-implicit Euler at physics_dt; its
    // landing point differs from the exact parabola by O(v * dt): tolerance 3 cm + 1 %.
    let tol = 0.03 + 0.01 * ep.distance.abs();
    assert!(
        (simulated - ep.distance).abs() < tol,
        "ballistic {} vs simulated {} (release at {p:?} with {v:?})",
        ep.distance,
        simulated
    );
    let again = ballistic_landing_x(p, v, 9.81, 0.0) - sim.config().tee_position[0];
    assert_eq!(again, ep.distance);
}

#[test]
fn standing_still_does_not_hit() {
    let sim = sim();
    let ep = sim.episode(&hold(&sim, 20), false).expect("episode runs");
    assert!(!ep.hit);
    assert_eq!(ep.distance, 0.0);
    assert!(ep.ball_velocity.is_none());
    assert!(
        ep.tracking_max < 1e-3,
        "holding still tracks: {}",
        ep.tracking_max
    );
    let steps = (sim.config().episode_duration / sim.config().physics_dt).round() as usize;
    assert_eq!(ep.physics_steps, steps);
}

#[test]
fn stiff_controller_tracks_and_soft_one_lags() {
    let stiff_cfg = TballConfig {
        gains: ControllerGains {
            omega: [60.0; NUM_JOINTS],
            zeta: [1.0; NUM_JOINTS],
            feedforward: 1.0,
        },
        ..TballConfig::default()
    };
    let stiff = TballSim::from_urdf_str(ARM7_URDF, stiff_cfg).expect("builds");
    let soft = sim();
    let demo = demonstration_swing(&soft);
    let a = stiff.episode(&demo, false).expect("runs");
    let b = soft.episode(&demo, false).expect("runs");
    assert!(
        a.tracking_rms < 0.02,
        "stiff tracking rms {}",
        a.tracking_rms
    );
    assert!(
        b.tracking_rms > 3.0 * a.tracking_rms,
        "soft {} vs stiff {}",
        b.tracking_rms,
        a.tracking_rms
    );
    assert!(a.hit && b.hit);
}

#[test]
fn episodes_are_deterministic_and_recorded() {
    let sim = sim();
    let demo = demonstration_swing(&sim);
    let a = sim.episode(&demo, true).expect("runs");
    let b = sim.episode(&demo, true).expect("runs");
    assert_eq!(a.distance, b.distance);
    assert_eq!(a.ball_velocity, b.ball_velocity);
    let rec = a.recording.expect("recording asked for");
    assert_eq!(rec.times.len(), rec.link_poses.len());
    assert_eq!(rec.times.len(), rec.ball.len());
    assert_eq!(rec.times.len(), rec.joint_positions.len());
    assert!(
        rec.link_poses
            .iter()
            .all(|f| f.len() == rec.link_names.len())
    );
    assert!(rec.link_names.iter().any(|n| n.contains("bat")));
    assert!(
        rec.shapes.iter().any(|s| s.owner == "ball") && rec.shapes.iter().any(|s| s.owner == "tee")
    );
    // With record the whole swing is simulated: the ball flies off the tee.
    let last = rec.ball.last().expect("frames").translation;
    assert!(
        last[0] - sim.config().tee_position[0] > 0.1,
        "ball moved along +x: {last:?}"
    );
}

#[test]
fn rejects_bad_urdfs() {
    let cfg = TballConfig::default;
    assert!(matches!(
        TballSim::from_urdf_str("<robot name='x'><link name=", cfg()),
        Err(TballError::UrdfMalformed { .. })
    ));
    let six = ARM7_URDF.replacen(
        "<joint name=\"wrist_deviation\" type=\"revolute\">",
        "<joint name=\"wrist_deviation\" type=\"fixed\">",
        1,
    );
    let err = TballSim::from_urdf_str(&six, cfg()).err();
    assert!(
        matches!(
            err,
            Some(TballError::RevoluteJointCount {
                expected: 7,
                found: 6,
                ..
            })
        ),
        "{err:?}"
    );
    // One line, naming the joint that is not revolute.
    let msg = err.map(|e| e.to_string()).unwrap_or_default();
    assert!(
        msg.contains("wrist_deviation (fixed)") && !msg.contains('\n'),
        "{msg}"
    );
    // A joint the task needs is missing altogether (the hand hangs off the wrist flexion).
    let start = ARM7_URDF
        .find("<joint name=\"wrist_deviation\"")
        .expect("joint in the URDF");
    let end = start + ARM7_URDF[start..].find("</joint>").expect("end") + "</joint>".len();
    let missing = format!("{}{}", &ARM7_URDF[..start], &ARM7_URDF[end..]);
    let err = TballSim::from_urdf_str(&missing, cfg()).err();
    assert!(
        matches!(
            err,
            Some(TballError::RevoluteJointCount {
                expected: 7,
                found: 0,
                ..
            })
        ),
        "{err:?}"
    );
    let msg = err.map(|e| e.to_string()).unwrap_or_default();
    assert!(
        msg.contains("from hand_link (the link without a parent joint) to bat_link")
            && !msg.contains('\n'),
        "{msg}"
    );
    let no_bat = ARM7_URDF.replace("bat_link", "stick_link");
    assert!(matches!(
        TballSim::from_urdf_str(&no_bat, cfg()),
        Err(TballError::NoBat { .. })
    ));
    let missing = TballSim::from_urdf_file("/nonexistent/arm.urdf".as_ref(), cfg());
    assert!(matches!(missing, Err(TballError::UrdfIo { .. })));
    let msg = missing.err().map(|e| e.to_string()).unwrap_or_default();
    assert!(msg.contains("/nonexistent/arm.urdf"), "{msg}");
}

#[test]
fn joint_limits_that_make_the_demonstration_infeasible_are_named() {
    // The elbow cannot bend far enough to bring the bat to the ball.
    let stiff_elbow = ARM7_URDF.replace(
        "<limit lower=\"0\" upper=\"2.5\" effort=\"80\"",
        "<limit lower=\"1.5\" upper=\"2.5\" effort=\"80\"",
    );
    assert_ne!(stiff_elbow, ARM7_URDF);
    let err = TballSim::from_urdf_str(&stiff_elbow, TballConfig::default()).err();
    assert!(
        matches!(err, Some(TballError::DemoInfeasible { .. })),
        "{err:?}"
    );
    let msg = err.map(|e| e.to_string()).unwrap_or_default();
    assert!(
        msg.contains("elbow_flexion at its lower limit 1.5 rad") && !msg.contains('\n'),
        "{msg}"
    );
    // The shoulder yaw cannot swing through the contact pose at speed.
    let short_yaw = ARM7_URDF.replace(
        "<limit lower=\"-2.6\" upper=\"2.6\"",
        "<limit lower=\"-0.5\" upper=\"0.5\"",
    );
    assert_ne!(short_yaw, ARM7_URDF);
    let err = TballSim::from_urdf_str(&short_yaw, TballConfig::default()).err();
    assert!(
        matches!(err, Some(TballError::DemoInfeasible { .. })),
        "{err:?}"
    );
    let msg = err.map(|e| e.to_string()).unwrap_or_default();
    assert!(
        msg.contains("joint shoulder_yaw") && msg.contains("limit") && !msg.contains('\n'),
        "{msg}"
    );
}

#[test]
fn rejects_bad_time_steps() {
    for dt in [
        0.0,
        -0.001,
        0.01,
        1.0 / 200.0,
        5e-5,
        f64::NAN,
        f64::INFINITY,
    ] {
        let cfg = TballConfig {
            physics_dt: dt,
            ..TballConfig::default()
        };
        let err = TballSim::from_urdf_str(ARM7_URDF, cfg).err();
        assert!(
            matches!(
                err,
                Some(TballError::InvalidTimeStep {
                    name: "physics_dt",
                    ..
                })
            ),
            "physics_dt {dt}: {err:?}"
        );
        let msg = err.map(|e| e.to_string()).unwrap_or_default();
        assert!(
            msg.contains("physics_dt") && msg.contains("1/10000 s, 1/240 s") && !msg.contains('\n'),
            "{msg}"
        );
    }
    // Both ends of the range are accepted (with a policy step that is a multiple).
    for (physics_dt, policy_dt) in [(1.0 / 10000.0, 0.01), (1.0 / 240.0, 1.0 / 80.0)] {
        let cfg = TballConfig {
            physics_dt,
            policy_dt,
            ..TballConfig::default()
        };
        assert!(
            cfg.validate().is_ok(),
            "physics_dt {physics_dt}: {:?}",
            cfg.validate()
        );
    }
    let cfg = TballConfig {
        physics_dt: 0.003,
        ..TballConfig::default()
    };
    assert!(matches!(
        TballSim::from_urdf_str(ARM7_URDF, cfg),
        Err(TballError::IncommensurateTimeSteps { .. })
    ));
}

#[test]
fn rejects_bad_trajectories() {
    let sim = sim();
    let mut t = hold(&sim, 5);
    t.qdd.pop();
    assert!(matches!(
        sim.episode(&t, false),
        Err(TballError::TrajectoryShape { .. })
    ));
    let empty = JointTrajectory {
        dt: 0.01,
        q: vec![],
        qd: vec![],
        qdd: vec![],
    };
    assert!(matches!(
        sim.episode(&empty, false),
        Err(TballError::TrajectoryShape { .. })
    ));
    let mut t = hold(&sim, 5);
    t.dt = 0.02;
    assert!(matches!(
        sim.episode(&t, false),
        Err(TballError::TrajectoryShape { .. })
    ));
    let mut t = hold(&sim, 5);
    t.q[3][2] = f64::NAN;
    let Err(err) = sim.episode(&t, false) else {
        panic!("NaN is rejected")
    };
    assert!(matches!(
        err,
        TballError::TrajectoryNotFinite {
            field: "q",
            step: 3,
            joint: 2
        }
    ));
    assert!(err.to_string().contains("q[3][2]"));
}

#[test]
fn demonstration_starts_and_ends_at_rest_within_limits() {
    let sim = sim();
    let demo = demonstration_swing(&sim);
    assert_eq!(demo.q[0], sim.initial_configuration());
    for row in [&demo.qd[0], &demo.qd[demo.len() - 1]] {
        assert!(row.iter().all(|v| v.abs() < 1e-9));
    }
    for q in &demo.q {
        for (v, (lo, hi)) in q.iter().zip(sim.joint_limits()) {
            assert!(v >= lo && v <= hi);
        }
    }
    // The contact pose puts the sweet spot under the ball centre.
    let (p, axis) = sim.sweet_spot(&sim.demo_design().contact);
    let tee = sim.config().tee_position;
    assert!((p[0] - tee[0]).abs() < 2e-3 && (p[1] - tee[1]).abs() < 2e-3);
    assert!(p[2] < tee[2] && tee[2] - p[2] < 0.067);
    assert!(axis[2].abs() < 0.02, "bat horizontal at contact: {axis:?}");
    // Moderate accelerations (docs/definition.md §5 cost comparable to 1000 * a few metres).
    let cost: f64 = demo.acceleration_cost().iter().sum();
    assert!(cost > 10.0 && cost < 2000.0, "acceleration cost {cost}");
}

/// A swing whose simulation diverges is a miss wherever it diverges, recorded or not
/// (issue #20: a divergence after the hit used to score the hit unrecorded and end the
/// recorded run with an error): here the demonstration, which hits, diverges 0.75 s in,
/// after the ball's velocity was measured.
#[test]
fn a_diverging_swing_is_a_miss_recorded_or_not() {
    let sim = sim();
    let demo = demonstration_swing(&sim);
    let clean = sim.episode(&demo, false).expect("runs");
    assert!(clean.hit && clean.distance > 1.0 && clean.diverged_at.is_none());
    let release = clean.release_time.expect("released");
    let step = 300;
    let dt = sim.config().physics_dt;
    assert!(release < step as f64 * dt, "{release}");
    for record in [false, true] {
        let options = EpisodeOptions {
            record,
            diverge_after_step: Some(step),
            ..Default::default()
        };
        let ep = sim
            .episode_with(&demo, &options)
            .expect("a divergence is a result");
        assert_eq!(
            ep.diverged_at,
            Some((step + 1) as f64 * dt),
            "record {record}"
        );
        assert!(!ep.hit && ep.distance == 0.0, "record {record}: {ep:?}");
        assert_eq!(ep.physics_steps, step + 1);
        if let Some(rec) = &ep.recording {
            assert!(rec.flight.is_empty());
            let finite = rec.joint_positions.iter().flatten().all(|q| q.is_finite())
                && rec.link_poses.iter().flatten().all(|p| {
                    p.translation
                        .iter()
                        .chain(&p.rotation)
                        .all(|v| v.is_finite())
                });
            assert!(finite && *rec.times.last().unwrap() <= step as f64 * dt);
        }
    }
    // Stopping at the release does not see it (the option's documented trade).
    let early = EpisodeOptions {
        stop_after_release: true,
        diverge_after_step: Some(step),
        ..Default::default()
    };
    let ep = sim.episode_with(&demo, &early).unwrap();
    assert!(ep.diverged_at.is_none() && ep.distance == clean.distance);
}

/// The limits hold over the tracked demonstration: joint speeds, applied torques
/// (gravity compensation included) and positions within the URDF's.
#[test]
fn the_demonstration_stays_within_the_limits() {
    let sim = sim();
    let ep = sim.episode(&demonstration_swing(&sim), false).unwrap();
    assert!(ep.speed_ratio <= 1.0 && ep.effort_ratio <= 1.0, "{ep:?}");
    assert_eq!(ep.position_excess, 0.0);
    assert!(ep.effort_demand >= ep.effort_ratio);
}
