//! Checks of the numbers in a parsed URDF before anything is built from them: every
//! length, mass, inertia, pose, axis and limit must be finite, and of the sign it needs,
//! so that a hostile value (`radius="NaN"`, `mass="-1"`, `upper="1e308"`) is refused in
//! one message naming its element instead of panicking or running to a silent result.

use rapier3d_urdf::urdf_rs;

use super::TballError;

/// Largest magnitude of a revolute joint limit accepted, in rad (a joint may turn
/// many times; `±1e308` or `±inf` would overflow the swing design's arithmetic).
pub const MAX_JOINT_LIMIT: f64 = 1e4;

/// Largest magnitude of a length (origin offset, shape size) accepted, in m.
pub const MAX_LENGTH: f64 = 1e6;

/// A number as a reader writes it: `1e308`, `-inf`, `NaN`, `0.03`.
fn show(v: f64) -> String {
    if v.is_finite() && v != 0.0 && !(1e-4..1e6).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

fn bad(message: String) -> TballError {
    TballError::UrdfUnsupported { message }
}

fn finite_within(what: &dyn Fn() -> String, v: f64, max: f64) -> Result<(), TballError> {
    if !v.is_finite() || v.abs() > max {
        return Err(bad(format!(
            "{} is {}: must be finite and at most {max:e} in magnitude",
            what(),
            show(v)
        )));
    }
    Ok(())
}

fn positive(what: &dyn Fn() -> String, v: f64) -> Result<(), TballError> {
    if !(v.is_finite() && v > 0.0 && v <= MAX_LENGTH) {
        return Err(bad(format!(
            "{} is {}: must be positive, finite and at most {MAX_LENGTH:e}",
            what(),
            show(v)
        )));
    }
    Ok(())
}

fn pose(what: &str, p: &urdf_rs::Pose) -> Result<(), TballError> {
    for (k, v) in p.xyz.0.iter().enumerate() {
        finite_within(&|| format!("{what} <origin xyz> [{k}]"), *v, MAX_LENGTH)?;
    }
    for (k, v) in p.rpy.0.iter().enumerate() {
        finite_within(
            &|| format!("{what} <origin rpy> [{k}]"),
            *v,
            MAX_JOINT_LIMIT,
        )?;
    }
    Ok(())
}

fn geometry(what: &str, g: &urdf_rs::Geometry) -> Result<(), TballError> {
    match g {
        urdf_rs::Geometry::Box { size } => {
            for (k, v) in size.0.iter().enumerate() {
                positive(&|| format!("{what} <box size> [{k}]"), *v)?;
            }
        }
        urdf_rs::Geometry::Cylinder { radius, length } => {
            positive(&|| format!("{what} <cylinder radius>"), *radius)?;
            positive(&|| format!("{what} <cylinder length>"), *length)?;
        }
        urdf_rs::Geometry::Capsule { radius, length } => {
            positive(&|| format!("{what} <capsule radius>"), *radius)?;
            positive(&|| format!("{what} <capsule length>"), *length)?;
        }
        urdf_rs::Geometry::Sphere { radius } => {
            positive(&|| format!("{what} <sphere radius>"), *radius)?;
        }
        urdf_rs::Geometry::Mesh { scale, .. } => {
            if let Some(s) = scale {
                for (k, v) in s.0.iter().enumerate() {
                    positive(&|| format!("{what} <mesh scale> [{k}]"), *v)?;
                }
            }
        }
    }
    Ok(())
}

/// Checks every number of `robot` that the simulation uses (see the module docs); the
/// error names the link or joint and the element, e.g. `link bat_link <collision> 0
/// <cylinder radius> is NaN`.
pub(crate) fn check_urdf_values(robot: &urdf_rs::Robot) -> Result<(), TballError> {
    for link in &robot.links {
        let name = &link.name;
        let inertial = &link.inertial;
        pose(&format!("link {name} <inertial>"), &inertial.origin)?;
        let mass = inertial.mass.value;
        if !(mass.is_finite() && mass >= 0.0) {
            return Err(bad(format!(
                "link {name} <inertial> <mass value> is {}: must be finite and not negative",
                show(mass)
            )));
        }
        let i = &inertial.inertia;
        for (key, v) in [("ixy", i.ixy), ("ixz", i.ixz), ("iyz", i.iyz)] {
            finite_within(
                &|| format!("link {name} <inertia {key}>"),
                v,
                f64::MAX / 4.0,
            )?;
        }
        for (key, v) in [("ixx", i.ixx), ("iyy", i.iyy), ("izz", i.izz)] {
            if !(v.is_finite() && (0.0..f64::MAX / 4.0).contains(&v)) {
                return Err(bad(format!(
                    "link {name} <inertia {key}> is {}: must be finite and not negative",
                    show(v)
                )));
            }
        }
        for (k, c) in link.collision.iter().enumerate() {
            let what = format!("link {name} <collision> {k}");
            pose(&what, &c.origin)?;
            geometry(&what, &c.geometry)?;
        }
        for (k, v) in link.visual.iter().enumerate() {
            let what = format!("link {name} <visual> {k}");
            pose(&what, &v.origin)?;
            geometry(&what, &v.geometry)?;
        }
    }
    for joint in &robot.joints {
        let name = &joint.name;
        pose(&format!("joint {name}"), &joint.origin)?;
        for (k, v) in joint.axis.xyz.0.iter().enumerate() {
            finite_within(&|| format!("joint {name} <axis xyz> [{k}]"), *v, 1e6)?;
        }
        let l = &joint.limit;
        for (key, v) in [("lower", l.lower), ("upper", l.upper)] {
            finite_within(
                &|| format!("joint {name} <limit {key}>"),
                v,
                MAX_JOINT_LIMIT,
            )?;
        }
        for (key, v) in [("effort", l.effort), ("velocity", l.velocity)] {
            finite_within(&|| format!("joint {name} <limit {key}>"), v, 1e12)?;
        }
        if let Some(d) = &joint.dynamics {
            for (key, v) in [("damping", d.damping), ("friction", d.friction)] {
                if !(v.is_finite() && (0.0..=1e12).contains(&v)) {
                    return Err(bad(format!(
                        "joint {name} <dynamics {key}> is {}: must be finite and not negative",
                        show(v)
                    )));
                }
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tball::ARM7_URDF;

    fn check(urdf: &str) -> Result<(), TballError> {
        check_urdf_values(&urdf_rs::read_from_string(urdf).unwrap())
    }

    #[test]
    fn the_bundled_arm_passes_and_hostile_values_are_named() {
        check(ARM7_URDF).unwrap();
        let lim = ARM7_URDF.find("<limit lower=\"").unwrap();
        let end = lim + ARM7_URDF[lim..].find("effort").unwrap();
        for (limits, needle) in [
            (
                "lower=\"-1e308\" upper=\"1e308\" ",
                "<limit lower> is -1e308",
            ),
            ("lower=\"-inf\" upper=\"inf\" ", "<limit lower> is -inf"),
            ("lower=\"0\" upper=\"NaN\" ", "<limit upper> is NaN"),
        ] {
            let urdf = format!("{}<limit {limits}{}", &ARM7_URDF[..lim], &ARM7_URDF[end..]);
            let err = check(&urdf).unwrap_err().to_string();
            assert!(err.contains(needle), "{err}");
            assert!(err.contains("joint "), "{err}");
        }
        let nan_radius = ARM7_URDF.replacen("radius=\"", "radius=\"NaN\" x=\"", 1);
        let err = check(&nan_radius).unwrap_err().to_string();
        assert!(err.contains("radius> is NaN"), "{err}");
        let m = ARM7_URDF.find("<mass value=\"").unwrap() + 13;
        let negative = format!("{}-{}", &ARM7_URDF[..m], &ARM7_URDF[m..]);
        let err = check(&negative).unwrap_err().to_string();
        assert!(err.contains("<mass value> is -"), "{err}");
    }
}
