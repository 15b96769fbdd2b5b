//! The vendored robots (robots/panda, robots/ur5) as chains: their joints, and forward
//! kinematics against an independent implementation (tools/robots/fk.py, numpy, which
//! itself agrees with yourdfpy to 4e-16 m and pybullet to 1e-7 m).

use motorskill_sim::chain::{Chain, ChainSim, ChainSimConfig, Motion};
use nalgebra::Vector3;

fn read(path: &str) -> String {
    std::fs::read_to_string(format!("{}/../../{path}", env!("CARGO_MANIFEST_DIR"))).unwrap()
}

#[test]
fn panda_chain_holds_the_fingers_and_matches_fk_py() {
    let c = Chain::from_urdf_str(&read("robots/panda/panda.urdf"), None, "panda_hand").unwrap();
    let names: Vec<String> = (1..=7).map(|k| format!("panda_joint{k}")).collect();
    assert_eq!(c.joint_names(), names);
    // The fingers (0.015 kg each) and the hand (0.73 kg) join link 7's body with link 8.
    assert!(c.link("panda_leftfinger").is_some() && c.link("panda_rightfinger").is_some());
    let p = c.tool_point(
        &[0.3, -0.5, 0.2, -2.0, 0.4, 1.8, -0.6],
        &Vector3::new(0.0, 0.0, 0.1034),
    );
    // python3 tools/robots/fk.py robots/panda/panda.urdf --tool panda_hand --point 0 0 0.1034 -- 0.3 -0.5 0.2 -2.0 0.4 1.8 -0.6
    let fk = Vector3::new(0.35171321959167584, 0.290081153286116, 0.5870931989876897);
    assert!((p - fk).norm() < 1e-12, "{p} vs {fk}");
}

#[test]
fn ur5_chain_matches_fk_py() {
    let c = Chain::from_urdf_str(&read("robots/ur5/ur5.urdf"), None, "tool0").unwrap();
    assert_eq!(c.base, "world");
    assert_eq!(c.dof(), 6);
    let p = c.tool_point(&[0.4, -1.2, 1.1, -1.0, -1.3, 0.7], &Vector3::zeros());
    // python3 tools/robots/fk.py robots/ur5/ur5.urdf --tool tool0 -- 0.4 -1.2 1.1 -1.0 -1.3 0.7
    let fk = Vector3::new(0.4948113885790518, 0.3516094877541682, 0.4108289052533082);
    assert!((p - fk).norm() < 1e-12, "{p} vs {fk}");
}

#[test]
fn a_held_posture_stays_put_under_gravity_within_the_limits() {
    for (urdf, tool, q) in [
        (
            "robots/panda/panda.urdf",
            "panda_hand",
            vec![0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785],
        ),
        (
            "robots/ur5/ur5.urdf",
            "tool0",
            vec![0.0, -1.4, 1.4, -1.571, -1.571, 0.0],
        ),
    ] {
        let c = Chain::from_urdf_str(&read(urdf), None, tool).unwrap();
        let sim = ChainSim::new(c, ChainSimConfig::default()).unwrap();
        let n = q.len();
        let m = Motion {
            q: vec![q.clone(); 100],
            qd: vec![vec![0.0; n]; 100],
            qdd: vec![vec![0.0; n]; 100],
        };
        let ep = sim.episode(&m);
        assert!(ep.diverged_at.is_none());
        for (a, b) in ep.q[99].iter().zip(&q) {
            assert!((a - b).abs() < 1e-9, "{urdf}: {a} vs {b}");
        }
        assert!(ep.effort_ratio <= 1.0 && ep.speed_ratio <= 1.0);
    }
}

/// A two-joint arm whose URDF the error cases below alter.
const TWO: &str = r#"<robot name="two">
  <link name="base"/>
  <link name="upper"><inertial><origin xyz="0.2 0 0"/><mass value="1"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <link name="fore"><inertial><origin xyz="0.2 0 0"/><mass value="1"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <link name="tip"/>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="upper"/><axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="20" velocity="3"/></joint>
  <joint name="elbow" type="revolute"><parent link="upper"/><child link="fore"/><origin xyz="0.4 0 0"/><axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="20" velocity="3"/></joint>
  <joint name="flange" type="fixed"><parent link="fore"/><child link="tip"/><origin xyz="0.4 0 0"/></joint>
</robot>"#;

fn error(urdf: &str, base: Option<&str>, tool: &str, want: &str) -> String {
    match Chain::from_urdf_str(urdf, base, tool) {
        Ok(_) => panic!("no error, want {want:?}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn bad_chains_are_one_line_naming_the_link_or_joint() {
    let ok = Chain::from_urdf_str(TWO, None, "tip").unwrap();
    assert_eq!(ok.joint_names(), ["shoulder", "elbow"]);
    let cases: Vec<(String, Option<&str>, &str, &str)> = vec![
        (TWO.into(), None, "hand", "the tool link `hand` is not in the URDF"),
        (TWO.into(), Some("fore"), "upper", "the tool link `upper` is not below the base link `fore`"),
        (
            TWO.replace(r#"<mass value="1"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <link name="tip"/>"#, r#"<mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>
  <link name="tip"/>"#),
            None,
            "tip",
            "link `fore` (moved by joint `elbow`) has no <inertial>",
        ),
        (TWO.replacen(r#"<mass value="1"/>"#, r#"<mass value="-1"/>"#, 1), None, "tip", "link `upper`: <inertial> mass -1: must be positive"),
        (TWO.replacen(r#"ixx="0.001""#, r#"ixx="0.5""#, 1), None, "tip", "link `upper`: <inertial> inertia: not a physical inertia"),
        (
            TWO.replace("</robot>", r#"<joint name="again" type="fixed"><parent link="base"/><child link="fore"/></joint></robot>"#),
            None,
            "tip",
            "link `fore` is the child of joints `elbow` and `again`: a loop, not a tree",
        ),
        (TWO.replace("<link name=\"tip\"/>", "<link name=\"tip\"/><link name=\"stray\"/>"), None, "tip", "2 root links (`base`, `stray`)"),
        (
            TWO.replace(r#"<origin xyz="0.4 0 0"/><axis xyz="0 0 1"/>"#, r#"<origin xyz="0.4 0 0"/><axis xyz="0 0 1"/><mimic joint="shoulder"/>"#),
            None,
            "tip",
            "joint `elbow` on the chain mimics another joint",
        ),
        (TWO.replacen(r#"type="revolute""#, r#"type="floating""#, 1), None, "tip", "joint `shoulder` on the chain is Floating"),
        (TWO.replacen(r#"velocity="3""#, r#"velocity="0""#, 1), None, "tip", "joint `shoulder` <limit>: velocity 0 and effort 20 must be positive"),
        (TWO.replacen(r#"lower="-2""#, r#"lower="NaN""#, 1), None, "tip", "joint `shoulder` <limit lower> is NaN"),
        (TWO.replace("</robot>", ""), None, "tip", "not a URDF"),
    ];
    for (urdf, base, tool, want) in cases {
        let got = error(&urdf, base, tool, want);
        assert!(got.contains(want), "want {want:?} in {got:?}");
        assert!(!got.contains('\n'), "one line: {got:?}");
    }
}
