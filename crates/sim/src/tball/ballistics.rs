//! Ballistic flight of the ball (no drag), as in paper Section 5.2: the distance p_x is
//! estimated from the ball's velocity just after the hit.

use serde::{Deserialize, Serialize};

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
    let t = ballistic_landing_time(position, velocity, gravity, ground_z);
    if t.is_nan() {
        return f64::NAN;
    }
    let [x0, _, _] = position;
    let [vx, _, _] = velocity;
    if t <= 0.0 { x0 } else { x0 + vx * t }
}

/// Flight time (s) of the point mass of [`ballistic_landing_x`] until it reaches `ground_z`
/// while descending: `(vz + sqrt(vz^2 + 2 g (z0 - ground_z))) / g`; 0 if it is already below
/// the ground (no real root); NaN if `gravity <= 0` or an input is not finite.
///
/// # Example
/// ```
/// use motorskill_sim::tball::ballistic_landing_time;
/// let t = ballistic_landing_time([0.0, 0.0, 1.25], [5.0, 0.0, 0.0], 10.0, 0.0);
/// assert!((t - 0.5).abs() < 1e-12);
/// ```
pub fn ballistic_landing_time(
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
    let [_, _, z0] = position;
    let [_, _, vz] = velocity;
    let disc = vz * vz + 2.0 * gravity * (z0 - ground_z);
    if disc < 0.0 {
        return 0.0;
    }
    let t = (vz + disc.sqrt()) / gravity;
    t.max(0.0)
}

/// One sample of a ballistic flight: time (s) and position (m).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FlightPoint {
    /// Time (s, on the episode's clock).
    pub t: f64,
    /// Position of the ball's centre (m, world frame).
    pub position: [f64; 3],
}

/// The ballistic flight (no drag) of [`ballistic_landing_x`] sampled for drawing: launched at
/// time `t0` from `position` with `velocity`, one point at `t0`, one at every multiple
/// `k * sample_dt` strictly between `t0` and the landing, and the landing point itself
/// (`z = ground_z` exactly, `x =` [`ballistic_landing_x`]) at `t0 +`
/// [`ballistic_landing_time`]. Empty if there is no landing (NaN time, `sample_dt <= 0`).
///
/// # Example
/// ```
/// use motorskill_sim::tball::{ballistic_flight, ballistic_landing_x};
/// let (p, v) = ([0.0, 0.0, 1.25], [5.0, 0.0, 0.0]);
/// let flight = ballistic_flight(p, v, 10.0, 0.0, 0.005, 0.01);
/// assert_eq!(flight.len(), 52); // 0.005, 0.01, ..., 0.50, and the landing at 0.505
/// let last = flight.last().unwrap();
/// assert_eq!(last.position[0], ballistic_landing_x(p, v, 10.0, 0.0));
/// assert_eq!(last.position[2], 0.0);
/// ```
pub fn ballistic_flight(
    position: [f64; 3],
    velocity: [f64; 3],
    gravity: f64,
    ground_z: f64,
    t0: f64,
    sample_dt: f64,
) -> Vec<FlightPoint> {
    let t_land = ballistic_landing_time(position, velocity, gravity, ground_z);
    if t_land.is_nan() || !(sample_dt > 0.0 && sample_dt.is_finite() && t0.is_finite()) {
        return Vec::new();
    }
    let at = |dt: f64| -> [f64; 3] {
        [
            position[0] + velocity[0] * dt,
            position[1] + velocity[1] * dt,
            position[2] + velocity[2] * dt - 0.5 * gravity * dt * dt,
        ]
    };
    let mut points = vec![FlightPoint { t: t0, position }];
    let end = t0 + t_land;
    let mut k = (t0 / sample_dt).floor() as i64 + 1;
    loop {
        let t = k as f64 * sample_dt;
        // Skip samples within a nanosecond of the ends (they would share a log time).
        if t >= end - 1e-9 {
            break;
        }
        if t > t0 + 1e-9 {
            points.push(FlightPoint {
                t,
                position: at(t - t0),
            });
        }
        k += 1;
    }
    if t_land > 0.0 {
        let landing = [
            ballistic_landing_x(position, velocity, gravity, ground_z),
            position[1] + velocity[1] * t_land,
            ground_z,
        ];
        points.push(FlightPoint {
            t: end,
            position: landing,
        });
    }
    points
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
    fn flight_ends_at_the_landing_point_on_the_grid() {
        let (p, v) = ([0.0, 1.0, 0.78], [4.0, 0.5, 3.0]);
        let flight = ballistic_flight(p, v, 9.81, 0.0, 0.7125, 0.01);
        assert_eq!(
            flight[0],
            FlightPoint {
                t: 0.7125,
                position: p
            }
        );
        assert!((flight[1].t - 0.72).abs() < 1e-12);
        let last = flight.last().unwrap();
        assert_eq!(last.position[0], ballistic_landing_x(p, v, 9.81, 0.0));
        assert_eq!(last.position[2], 0.0);
        let t = ballistic_landing_time(p, v, 9.81, 0.0);
        assert!((last.t - 0.7125 - t).abs() < 1e-12);
        assert!(flight.windows(2).all(|w| w[1].t > w[0].t));
        assert!(
            flight[..flight.len() - 1]
                .iter()
                .all(|f| f.position[2] > 0.0)
        );
        assert!(ballistic_flight(p, v, 0.0, 0.0, 0.0, 0.01).is_empty());
    }

    #[test]
    fn below_ground_returns_start() {
        assert_eq!(
            ballistic_landing_x([2.0, 0.0, -1.0], [1.0, 0.0, 0.0], 9.81, 0.0),
            2.0
        );
    }
}
