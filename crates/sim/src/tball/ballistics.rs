//! Ballistic flight of the ball (no drag), as in paper Section 5.2: the distance p_x is
//! estimated from the ball's velocity just after the hit.

/// Landing x coordinate of a point mass launched at `position` with `velocity` under gravity
/// `gravity` (m/s^2, along -z), when it reaches the height `ground_z` while descending.
///
/// Solves `z0 + vz t - g t^2 / 2 = ground_z` for the positive root
/// `t = (vz + sqrt(vz^2 + 2 g (z0 - ground_z))) / g` and returns `x0 + vx t`.
/// If the point is already below the ground (no real root), returns `x0`.
/// Returns NaN if `gravity <= 0` or an input is not finite (there is no landing).
///
/// # Example
/// ```
/// use motorskill_sim::tball::ballistic_landing_x;
/// // Horizontal throw at 5 m/s from 1.25 m: t = 0.5 s at g = 10.
/// let x = ballistic_landing_x([0.0, 0.0, 1.25], [5.0, 0.0, 0.0], 10.0, 0.0);
/// assert!((x - 2.5).abs() < 1e-12);
/// ```
pub fn ballistic_landing_x(
    position: [f64; 3],
    velocity: [f64; 3],
    gravity: f64,
    ground_z: f64,
) -> f64 {
    let finite = position
        .iter()
        .chain(velocity.iter())
        .all(|v| v.is_finite())
        && ground_z.is_finite();
    if !(gravity > 0.0 && gravity.is_finite() && finite) {
        return f64::NAN;
    }
    let [x0, _, z0] = position;
    let [vx, _, vz] = velocity;
    let disc = vz * vz + 2.0 * gravity * (z0 - ground_z);
    if disc < 0.0 {
        return x0;
    }
    let t = (vz + disc.sqrt()) / gravity;
    if t <= 0.0 { x0 } else { x0 + vx * t }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn symmetric_flight_from_ground() {
        // Launched from the ground at 45 degrees: range v^2 / g.
        let v = 10.0_f64;
        let c = v / 2f64.sqrt();
        let x = ballistic_landing_x([1.0, 0.0, 0.0], [c, 0.0, c], 9.81, 0.0);
        assert!((x - 1.0 - v * v / 9.81).abs() < 1e-9);
    }

    #[test]
    fn bad_gravity_is_nan() {
        assert!(ballistic_landing_x([0.0; 3], [1.0, 0.0, 1.0], 0.0, 0.0).is_nan());
    }

    #[test]
    fn below_ground_returns_start() {
        assert_eq!(
            ballistic_landing_x([2.0, 0.0, -1.0], [1.0, 0.0, 0.0], 9.81, 0.0),
            2.0
        );
    }
}
