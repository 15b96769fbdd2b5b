//! The mass properties of the arm's links in rapier: computed from the URDF in f64,
//! attached so that rapier keeps them exactly, and checked after insertion.

use rapier3d::prelude::*;
use rapier3d_urdf::urdf_rs;

use super::TballError;

/// Mass properties of a URDF link as rapier needs them: mass, centre of mass and the
/// principal moments of inertia with their frame, all in the link frame, computed in f64.
///
/// This replaces rapier3d-urdf 0.36's conversion, which has two faults: it ignores the
/// rotation (`rpy`) of the `<inertial><origin>` frame (the tensor is given in that frame, so
/// in the link frame it is `R I Rᵀ`), and its principal-axis decomposition (parry's
/// `MassProperties::with_inertia_matrix`, glamx's 3x3 symmetric eigensolver) assigns the
/// moments to the wrong axes when the *smallest* moment is a double one: for the hand of
/// `robots/arm7.urdf`, diag(5.17e-4, 3.23e-4, 3.23e-4) kg m², it put 3.23e-4 about x and
/// 5.17e-4 about y (measured against MuJoCo by `tests/mujoco_crosscheck.py`).
pub(super) fn link_mass_properties(inertial: &urdf_rs::Inertial) -> MassProperties {
    let origin = super::kinematics::urdf_pose(&inertial.origin);
    let i = &inertial.inertia;
    let local = nalgebra::Matrix3::new(
        i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz,
    );
    let r = origin.rotation.to_rotation_matrix().into_inner();
    let tensor = r * local * r.transpose();
    let eigen = nalgebra::SymmetricEigen::new(tensor);
    let mut frame = eigen.eigenvectors;
    if frame.determinant() < 0.0 {
        // Flipping one eigenvector keeps it an eigenvector and makes the frame a rotation.
        frame.set_column(2, &(-frame.column(2)));
    }
    let q = nalgebra::UnitQuaternion::from_rotation_matrix(
        &nalgebra::Rotation3::from_matrix_unchecked(frame),
    );
    let c = origin.translation.vector;
    let moments = eigen.eigenvalues.map(|e| e.max(0.0));
    MassProperties::with_principal_inertia_frame(
        Vector::new(c.x as Real, c.y as Real, c.z as Real),
        inertial.mass.value as Real,
        Vector::new(moments.x as Real, moments.y as Real, moments.z as Real),
        Rotation::from_xyzw(q.i as Real, q.j as Real, q.k as Real, q.w as Real).normalize(),
    )
}

/// Gives `link` the mass properties `mprops` (link frame) in a way rapier keeps exactly.
///
/// rapier sums a body's mass properties from its colliders' and the body's additional ones,
/// and every sum of two non-zero terms goes through parry's faulty eigensolver again (see
/// [`link_mass_properties`]); a collider of density 0 still counts as non-zero, because its
/// zero-mass properties sit at the collider's centre. So the link's whole mass is carried by
/// its first collider (expressed in that collider's frame, which rapier maps back into the
/// link frame without any decomposition) and the body's additional mass properties are left
/// zero. A link without colliders keeps them as additional mass properties instead (one
/// term, no sum). Links with several colliders are summed by rapier, which is why
/// [`check_mass_properties`] verifies the result.
pub(super) fn attach_mass_properties(link: &mut rapier3d_urdf::UrdfLink, mprops: MassProperties) {
    match link.colliders.first_mut() {
        Some(first) => {
            let in_collider = mprops.transform_by(&first.collider.position().inverse());
            first.collider.set_mass_properties(in_collider);
            link.body
                .set_additional_mass_properties(MassProperties::default(), false);
        }
        None => link.body.set_additional_mass_properties(mprops, false),
    }
}

/// Checks that rapier's mass properties of a link body (after insertion) are `expected`: the
/// same mass, centre of mass and inertia tensor about it, to f32 precision.
pub(super) fn check_mass_properties(
    name: &str,
    body: &RigidBody,
    expected: &MassProperties,
) -> Result<(), TballError> {
    if !body.is_dynamic() {
        return Ok(());
    }
    let got = &body.mass_properties().local_mprops;
    let (i_got, i_exp) = (
        got.reconstruct_inertia_matrix(),
        expected.reconstruct_inertia_matrix(),
    );
    let max_abs = |m: Matrix| {
        m.to_cols_array()
            .iter()
            .fold(Real::default(), |a, v| a.max(v.abs()))
    };
    let scale = max_abs(i_exp).max(Real::MIN_POSITIVE);
    let inertia_err = max_abs(i_got - i_exp) / scale;
    let com_err = (got.local_com - expected.local_com).length();
    let mass_err = (got.mass() - expected.mass()).abs() / expected.mass().max(Real::MIN_POSITIVE);
    if inertia_err > 1e-5 || com_err > 1e-6 || mass_err > 1e-6 {
        return Err(TballError::UrdfUnsupported {
            message: format!(
                "rapier changed the mass properties of link {name} (inertia off by {inertia_err:.1e} \
                 relative, centre of mass by {com_err:.1e} m, mass by {mass_err:.1e} relative); \
                 give it a single collider"
            ),
        });
    }
    Ok(())
}
