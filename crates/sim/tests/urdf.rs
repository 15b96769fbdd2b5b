#![cfg(feature = "tball")]
//! Checks robots/arm7.urdf: 7 revolute joints with the expected axes, sane limits,
//! physically consistent inertias, and a bat.

use rapier3d_urdf::urdf_rs;

fn robot() -> urdf_rs::Robot {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/arm7.urdf");
    let text = std::fs::read_to_string(path).expect("robots/arm7.urdf is readable");
    urdf_rs::read_from_string(&text).expect("robots/arm7.urdf parses")
}

#[test]
fn seven_revolute_joints_with_expected_axes() {
    let robot = robot();
    let revolute: Vec<_> = robot
        .joints
        .iter()
        .filter(|j| matches!(j.joint_type, urdf_rs::JointType::Revolute))
        .collect();
    assert_eq!(revolute.len(), 7, "exactly 7 revolute joints");
    let expected = [
        ("shoulder_yaw", [0.0, 0.0, 1.0]),
        ("shoulder_flexion", [1.0, 0.0, 0.0]),
        ("shoulder_rotation", [0.0, 0.0, 1.0]),
        ("elbow_flexion", [1.0, 0.0, 0.0]),
        ("wrist_pronation", [0.0, 0.0, 1.0]),
        ("wrist_flexion", [1.0, 0.0, 0.0]),
        ("wrist_deviation", [0.0, 1.0, 0.0]),
    ];
    for (j, (name, axis)) in revolute.iter().zip(expected) {
        assert_eq!(j.name, name);
        for (got, want) in j.axis.xyz.iter().zip(axis) {
            assert!(
                (got - want).abs() < 1e-12,
                "axis of {name}: {:?}",
                j.axis.xyz
            );
        }
        assert!(j.limit.lower < j.limit.upper, "limits of {name}");
        assert!(
            j.limit.effort > 0.0 && j.limit.effort <= 200.0,
            "effort of {name}"
        );
        assert!(
            j.limit.velocity > 0.0 && j.limit.velocity <= 50.0,
            "velocity of {name}"
        );
    }
    // The joints form one chain: each revolute joint's parent is the previous one's child.
    for w in revolute.windows(2) {
        assert_eq!(w[1].parent.link, w[0].child.link);
    }
}

#[test]
fn inertias_are_physical() {
    let robot = robot();
    for link in &robot.links {
        let m = link.inertial.mass.value;
        assert!(m > 0.0, "mass of {}", link.name);
        let i = &link.inertial.inertia;
        let mat = nalgebra::Matrix3::new(
            i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz,
        );
        let eig = mat.symmetric_eigen().eigenvalues;
        assert!(
            eig.iter().all(|&e| e > 0.0),
            "inertia of {} positive definite: {eig:?}",
            link.name
        );
        // Triangle inequality on the principal moments.
        let (a, b, c) = (eig[0], eig[1], eig[2]);
        let tol = 1e-12;
        assert!(
            i.ixx + i.iyy >= i.izz - tol
                && i.iyy + i.izz >= i.ixx - tol
                && i.ixx + i.izz >= i.iyy - tol,
            "triangle inequality of the diagonal of {}",
            link.name
        );
        assert!(
            a + b >= c - tol && b + c >= a - tol && a + c >= b - tol,
            "triangle inequality for {}",
            link.name
        );
    }
}

#[test]
fn has_a_bat_of_realistic_size() {
    let robot = robot();
    let bat = robot
        .links
        .iter()
        .find(|l| l.name.contains("bat"))
        .expect("a bat link");
    assert!((0.8..=0.9).contains(&bat.inertial.mass.value));
    let length = bat
        .collision
        .iter()
        .find_map(|c| match c.geometry {
            urdf_rs::Geometry::Cylinder { length, .. } => Some(length),
            _ => None,
        })
        .expect("the bat is a cylinder");
    assert!((0.7..=0.8).contains(&length));
    // The bat hangs off the last link by a fixed joint.
    let grip = robot
        .joints
        .iter()
        .find(|j| j.child.link == bat.name)
        .expect("bat joint");
    assert!(matches!(grip.joint_type, urdf_rs::JointType::Fixed));
    assert_eq!(grip.parent.link, "hand_link");
}

#[test]
fn only_primitive_geometry() {
    for link in &robot().links {
        for g in link
            .collision
            .iter()
            .map(|c| &c.geometry)
            .chain(link.visual.iter().map(|v| &v.geometry))
        {
            assert!(
                matches!(
                    g,
                    urdf_rs::Geometry::Box { .. }
                        | urdf_rs::Geometry::Cylinder { .. }
                        | urdf_rs::Geometry::Sphere { .. }
                ),
                "{} has a non-primitive geometry",
                link.name
            );
        }
    }
}
