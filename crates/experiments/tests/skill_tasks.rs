//! The reach tasks of the two vendored robots (tasks/panda_reach.toml: Franka Panda,
//! 7-DOF; tasks/ur5_reach.toml: UR5, 6-DOF) at the task files' settings (pibb, 500
//! rollouts): over 5 seeds the median final tool-point error is at most 1 cm, from a
//! demonstration whose end misses the target by at least 10 cm, with every joint within
//! its URDF speed and effort limits.

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use motorskill_experiments::skill::run::{Overrides, Skill};

fn reach(name: &str) -> Vec<f64> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../tasks")
        .join(name);
    let skill = Skill::load(&path, &Overrides::default()).unwrap();
    assert_eq!(skill.rollouts, 500);
    let imitation = skill.outcome(skill.task.imitation_theta()).unwrap();
    assert!(
        imitation.values[0] >= 0.10,
        "{name}: the demonstration ends {} m from the target",
        imitation.values[0]
    );
    let stop = Arc::new(AtomicBool::new(false));
    let mut finals: Vec<f64> = (0..5)
        .map(|seed| {
            let r = skill.learn_seed(seed, &mut [], &stop).unwrap();
            assert_eq!(r.rollouts, 500);
            let o = skill.outcome(&r.theta).unwrap();
            assert!(o.episode.speed_ratio <= 1.0 && o.episode.effort_ratio <= 1.0);
            assert!(o.episode.diverged_at.is_none());
            o.values[0]
        })
        .collect();
    finals.sort_by(f64::total_cmp);
    eprintln!("{name}: final errors over 5 seeds (m): {finals:?}");
    finals
}

#[test]
fn panda_reaches_within_a_centimetre() {
    let f = reach("panda_reach.toml");
    assert!(f[2] <= 0.01, "median {} m", f[2]);
}

#[test]
fn ur5_reaches_within_a_centimetre() {
    let f = reach("ur5_reach.toml");
    assert!(f[2] <= 0.01, "median {} m", f[2]);
}

/// tasks/panda_hit.toml (pibb, 500 rollouts): over 5 seeds the median distance is at
/// least twice the imitated swing's, every final swing within its speed and effort
/// limits.
#[test]
fn panda_hits_twice_as_far_as_its_demonstration() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tasks/panda_hit.toml");
    let skill = Skill::load(&path, &Overrides::default()).unwrap();
    let imitation = skill.outcome(skill.task.imitation_theta()).unwrap();
    let demo = imitation.ball.as_ref().unwrap();
    assert!(
        demo.hit && demo.distance > 0.3,
        "the demonstration hits: {demo:?}"
    );
    let stop = Arc::new(AtomicBool::new(false));
    let mut finals: Vec<f64> = (0..5)
        .map(|seed| {
            let r = skill.learn_seed(seed, &mut [], &stop).unwrap();
            let o = skill.outcome(&r.theta).unwrap();
            assert!(o.episode.speed_ratio <= 1.0 && o.episode.effort_ratio <= 1.0);
            let b = o.ball.unwrap();
            assert!(b.hit);
            assert_eq!(o.values[0], b.distance);
            b.distance
        })
        .collect();
    finals.sort_by(f64::total_cmp);
    eprintln!(
        "panda_hit: imitation {} m, finals {finals:?}",
        demo.distance
    );
    assert!(finals[2] >= 2.0 * demo.distance, "median {} m", finals[2]);
}

/// tasks/tball_demo.csv is the T-ball's designed swing (`demonstration_swing`), exactly.
#[test]
fn the_tball_task_files_demonstration_is_the_designed_swing() {
    use motorskill_sim::tball::{ARM7_URDF, TballConfig, TballSim, demonstration_swing};
    let sim = TballSim::from_urdf_str(ARM7_URDF, TballConfig::default()).unwrap();
    let demo = demonstration_swing(&sim);
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tasks/tball_demo.csv");
    let csv = motorskill_experiments::skill::demo::read_csv(&path).unwrap();
    assert_eq!(csv.names, sim.joint_names());
    assert_eq!(csv.q.len(), demo.q.len());
    for (k, (row, q)) in csv.q.iter().zip(&demo.q).enumerate() {
        assert_eq!(csv.t[k], k as f64 * demo.dt);
        assert_eq!(row.as_slice(), q.as_slice(), "row {k}");
    }
}

/// tasks/tball.toml, the T-ball of Section 5.2 as a task file, run by the skill runner at
/// its settings (pibb, 300 rollouts) over 10 seeds: the median final distance is at least
/// 5 m, the worst seed's at least 4.5 m, and every final swing is within its limits.
#[test]
fn the_tball_task_file_hits_past_five_metres_within_the_limits() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tasks/tball.toml");
    let ten = Overrides {
        seeds: Some(10),
        ..Overrides::default()
    };
    let skill = Skill::load(&path, &ten).unwrap();
    assert_eq!((skill.rollouts, skill.seeds.len()), (300, 10));
    let stop = Arc::new(AtomicBool::new(false));
    let mut finals: Vec<f64> = skill
        .seeds
        .iter()
        .map(|&seed| {
            let r = skill.learn_seed(seed, &mut [], &stop).unwrap();
            let o = skill.outcome(&r.theta).unwrap();
            assert!(o.episode.speed_ratio <= 1.0 && o.episode.effort_ratio <= 1.0);
            o.ball.unwrap().distance
        })
        .collect();
    finals.sort_by(f64::total_cmp);
    eprintln!("tasks/tball.toml: finals {finals:?}");
    let median = 0.5 * (finals[4] + finals[5]);
    assert!(
        median >= 5.0 && finals[0] >= 4.5,
        "median {median} m, worst {} m",
        finals[0]
    );
}

/// A via point, a reach and the three costs on the Panda, from keyframes: learning lowers
/// the via error well below the imitation's, and every value is in its unit (the costs
/// positive, the errors in metres).
#[test]
fn via_reach_and_costs_from_keyframes() {
    let dir = tempfile::tempdir().unwrap();
    let urdf = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/panda/panda.urdf");
    let text = format!(
        r#"[robot]
urdf = "{}"
tool = "panda_hand"
tool_point = [0.0, 0.0, 0.1034]

[demo]
keyframes = [[0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785], [0.5, -0.35, 0.2, -2.1, 0.15, 1.85, 0.9]]
times = [0.0, 1.5]

[[objective]]
kind = "via"
target = [0.45, 0.15, 0.55]
at = 0.75
weight = 1000.0

[[objective]]
kind = "reach"
target = [0.30, 0.46, 0.47]
weight = 1000.0

[[objective]]
kind = "acceleration"
weight = 0.01

[[objective]]
kind = "effort"
weight = 0.1

[[objective]]
kind = "jerk"
weight = 1e-6

[learn]
rollouts = 300
"#,
        urdf.display()
    );
    let path = dir.path().join("via.toml");
    std::fs::write(&path, text).unwrap();
    let skill = Skill::load(&path, &Overrides::default()).unwrap();
    assert!(skill.task.learns_goals());
    let imitation = skill.outcome(skill.task.imitation_theta()).unwrap();
    let r = skill
        .learn_seed(0, &mut [], &Arc::new(AtomicBool::new(false)))
        .unwrap();
    let o = skill.outcome(&r.theta).unwrap();
    eprintln!(
        "via: imitation {:?}, final {:?}",
        imitation.values, o.values
    );
    assert!(
        o.values[0] < 0.3 * imitation.values[0],
        "via {} from {}",
        o.values[0],
        imitation.values[0]
    );
    assert!(
        o.values[1] < 0.3 * imitation.values[1],
        "reach {} from {}",
        o.values[1],
        imitation.values[1]
    );
    assert!(o.values[2..].iter().all(|v| v.is_finite() && *v > 0.0));
    assert!(o.ret > imitation.ret);
    let summary = skill.summary(&[(r, o)], &imitation, 0.0);
    let units: Vec<&str> = summary["final"]["objectives"]
        .as_array()
        .unwrap()
        .iter()
        .map(|o| {
            o.as_object()
                .unwrap()
                .keys()
                .find(|k| *k != "kind" && *k != "weight")
                .unwrap()
                .as_str()
        })
        .collect();
    assert_eq!(
        units,
        ["error_m", "error_m", "rad2_per_s3", "s", "rad2_per_s5"]
    );
}

/// A hit with a landing target, struck by a box and by a sphere on the Panda's hand: the
/// objective is the miss from the target (`miss_m`), which learning makes smaller.
#[test]
fn a_hit_aims_at_a_landing_target_with_a_box_or_a_sphere() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let task = std::fs::read_to_string(root.join("tasks/panda_hit.toml")).unwrap();
    let task = task
        .replace(
            "\"../robots/panda/panda.urdf\"",
            &format!("\"{}\"", root.join("robots/panda/panda.urdf").display()),
        )
        .replace(
            "\"panda_hit_demo.csv\"",
            &format!("\"{}\"", root.join("tasks/panda_hit_demo.csv").display()),
        )
        .replace(
            "weight = 1000.0",
            "target = [1.5, -1.2, 0.0]\nweight = 1000.0",
        )
        .replace("rollouts = 500", "rollouts = 300");
    let dir = tempfile::tempdir().unwrap();
    for shape in [
        "kind = \"box\"\nsize = [0.06, 0.06, 0.5]",
        // Where the bat's axis passes the ball (83 % of its length).
        "kind = \"sphere\"\nradius = 0.08\norigin = [0.0, 0.0, 0.465]",
    ] {
        let mut text = task.replace("kind = \"cylinder\"\nradius = 0.03\nlength = 0.5", shape);
        if shape.contains("origin") {
            text = text.replacen("origin = [0.0, 0.0, 0.3]", "", 1);
        }
        assert_ne!(text, task, "the tool shape is replaced");
        let path = dir.path().join("target.toml");
        std::fs::write(&path, text).unwrap();
        let skill = Skill::load(&path, &Overrides::default()).unwrap();
        assert_eq!(skill.task.objectives()[0].unit(), "miss_m");
        let imitation = skill.outcome(skill.task.imitation_theta()).unwrap();
        let r = skill
            .learn_seed(0, &mut [], &Arc::new(AtomicBool::new(false)))
            .unwrap();
        let o = skill.outcome(&r.theta).unwrap();
        let (before, after) = (imitation.ball.unwrap(), o.ball.unwrap());
        eprintln!("{shape:?}: miss {:?} -> {:?}", before.miss, after.miss);
        assert!(after.hit);
        assert!(after.miss.unwrap() < 0.5 * before.miss.unwrap());
        assert_eq!(o.values[0], after.miss.unwrap());
    }
}
