//! The demonstration swing (the teacher of paper Section 5.2, Fig. 5b).
//!
//! How it is made: three joint-space key poses and quintic (minimum-jerk type) segments.
//! 1. **Contact pose**: damped least-squares inverse kinematics (our own forward kinematics)
//!    puts the bat's sweet spot `contact_height_offset` below the centre of the ball on the
//!    tee, with the bat horizontal and radial from the shoulder's vertical (yaw) axis, so that
//!    a yaw rotation moves the sweet spot along +x.
//! 2. **Start pose**: contact pose plus `start_offset` (bat wound up behind, raised, wrist
//!    cocked). **End pose**: contact pose plus `end_offset` (follow-through).
//! 3. Timing: rest for `t_rest`, a quintic segment from the start pose (at rest) to the
//!    contact pose in `t_down`, reached with the yaw velocity that gives the sweet spot the
//!    speed `bat_speed` along +x (other joints pass the contact pose at rest, zero
//!    accelerations everywhere at contact), a quintic segment to the end pose (at rest) in
//!    `t_follow`, and rest for `t_hold`. Sampled at the policy step.

use nalgebra::{SMatrix, SVector, Vector3};
use serde::{Deserialize, Serialize};

use super::kinematics::ArmModel;
use super::{JointTrajectory, NUM_JOINTS, TballConfig, TballError};

/// Parameters and key poses of the demonstration swing. Edit a copy and call
/// [`SwingDesign::trajectory`] to make perturbed swings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SwingDesign {
    /// Start pose (rad), at rest.
    pub start: [f64; NUM_JOINTS],
    /// Contact pose (rad): sweet spot at the ball.
    pub contact: [f64; NUM_JOINTS],
    /// End pose (rad), at rest.
    pub end: [f64; NUM_JOINTS],
    /// Joint velocities when passing the contact pose (rad/s).
    pub contact_velocity: [f64; NUM_JOINTS],
    /// Rest before the swing (s).
    pub t_rest: f64,
    /// Duration of the down-swing, start to contact (s).
    pub t_down: f64,
    /// Duration of the follow-through, contact to end (s).
    pub t_follow: f64,
    /// Rest after the swing (s).
    pub t_hold: f64,
}

/// Knobs of the demonstration design (defaults used by [`crate::tball::demonstration_swing`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct DemoParams {
    /// Height of the bat axis below the ball centre at the contact pose (m). Default 0.045:
    /// executed exactly this gives a steep launch (~3.7 m); tracked with the default gains the
    /// bat lags low and pops the ball up (~1.7 m).
    pub contact_height_offset: f64,
    /// Speed of the sweet spot along +x at contact (m/s). Default 6.0.
    pub bat_speed: f64,
    /// Start pose minus contact pose (rad).
    pub start_offset: [f64; NUM_JOINTS],
    /// End pose minus contact pose (rad).
    pub end_offset: [f64; NUM_JOINTS],
    /// See [`SwingDesign::t_rest`]. Default 0.1.
    pub t_rest: f64,
    /// See [`SwingDesign::t_down`]. Default 0.6.
    pub t_down: f64,
    /// See [`SwingDesign::t_follow`]. Default 0.4.
    pub t_follow: f64,
    /// See [`SwingDesign::t_hold`]. Default 0.1.
    pub t_hold: f64,
}

impl Default for DemoParams {
    fn default() -> Self {
        Self {
            contact_height_offset: 0.045,
            bat_speed: 6.0,
            start_offset: [1.9, 0.35, 0.0, 0.2, 0.0, 0.5, 0.0],
            end_offset: [-1.2, 0.5, 0.0, -0.1, 0.0, 0.4, 0.0],
            t_rest: 0.1,
            t_down: 0.6,
            t_follow: 0.4,
            t_hold: 0.1,
        }
    }
}

/// Quintic Hermite segment on [0, T] from (p, v, a) `from` to `to`: value, velocity and
/// acceleration at time t.
fn quintic(from: [f64; 3], to: [f64; 3], t_total: f64, t: f64) -> (f64, f64, f64) {
    let [p0, v0, a0] = from;
    let [p1, v1, a1] = to;
    let tt = t_total;
    let s = (t / tt).clamp(0.0, 1.0);
    let d = p1 - p0 - v0 * tt - 0.5 * a0 * tt * tt;
    let dv = (v1 - v0) * tt - a0 * tt * tt;
    let da = (a1 - a0) * tt * tt;
    let c3 = 10.0 * d - 4.0 * dv + 0.5 * da;
    let c4 = -15.0 * d + 7.0 * dv - da;
    let c5 = 6.0 * d - 3.0 * dv + 0.5 * da;
    let p = p0
        + v0 * tt * s
        + 0.5 * a0 * tt * tt * s * s
        + c3 * s.powi(3)
        + c4 * s.powi(4)
        + c5 * s.powi(5);
    let dp =
        v0 * tt + a0 * tt * tt * s + 3.0 * c3 * s * s + 4.0 * c4 * s.powi(3) + 5.0 * c5 * s.powi(4);
    let ddp = a0 * tt * tt + 6.0 * c3 * s + 12.0 * c4 * s * s + 20.0 * c5 * s.powi(3);
    (p, dp / tt, ddp / (tt * tt))
}

impl SwingDesign {
    /// Total duration (s).
    pub fn duration(&self) -> f64 {
        self.t_rest + self.t_down + self.t_follow + self.t_hold
    }

    /// Time of the contact pose (s).
    pub fn contact_time(&self) -> f64 {
        self.t_rest + self.t_down
    }

    /// Samples the swing at spacing `dt`, from t = 0 to the total duration inclusive.
    pub fn trajectory(&self, dt: f64) -> JointTrajectory {
        let n = (self.duration() / dt).round() as usize + 1;
        let mut out = JointTrajectory {
            dt,
            q: Vec::with_capacity(n),
            qd: Vec::with_capacity(n),
            qdd: Vec::with_capacity(n),
        };
        let t1 = self.t_rest;
        let t2 = t1 + self.t_down;
        let t3 = t2 + self.t_follow;
        for k in 0..n {
            let t = k as f64 * dt;
            let mut q = [0.0; NUM_JOINTS];
            let mut qd = [0.0; NUM_JOINTS];
            let mut qdd = [0.0; NUM_JOINTS];
            for j in 0..NUM_JOINTS {
                let (p, v, a) = if t <= t1 {
                    (self.start[j], 0.0, 0.0)
                } else if t <= t2 {
                    quintic(
                        [self.start[j], 0.0, 0.0],
                        [self.contact[j], self.contact_velocity[j], 0.0],
                        self.t_down,
                        t - t1,
                    )
                } else if t <= t3 {
                    quintic(
                        [self.contact[j], self.contact_velocity[j], 0.0],
                        [self.end[j], 0.0, 0.0],
                        self.t_follow,
                        t - t2,
                    )
                } else {
                    (self.end[j], 0.0, 0.0)
                };
                q[j] = p;
                qd[j] = v;
                qdd[j] = a;
            }
            out.q.push(q);
            out.qd.push(qd);
            out.qdd.push(qdd);
        }
        out
    }

    /// Designs the demonstration for `model` and the tee of `config`.
    pub(crate) fn design(
        model: &ArmModel,
        config: &TballConfig,
        params: &DemoParams,
    ) -> Result<Self, TballError> {
        let zero = [0.0; NUM_JOINTS];
        // The shoulder: origin of the first revolute joint's frame.
        let poses = model.link_poses(&zero);
        let first = model
            .chain
            .iter()
            .position(|j| j.revolute.is_some())
            .unwrap_or(0);
        let shoulder = poses[first + 1].translation.vector;
        let ball = Vector3::from(config.tee_position);
        let target = ball - Vector3::z() * params.contact_height_offset;
        let radial = Vector3::new(target.x - shoulder.x, target.y - shoulder.y, 0.0);
        let reach = radial.norm();
        if reach < 0.2 {
            return Err(TballError::InvalidConfig {
                name: "tee_position",
                value: reach,
                reason: "the ball is too close to the shoulder axis",
            });
        }
        let axis_target = radial / reach;
        // Posture prior: arm inclined forward and down, elbow slightly bent, wrist bent back
        // so that the bat (mounted 45 degrees off the forearm line) is horizontal.
        let yaw = (-radial.x).atan2(radial.y);
        let q_ref = [yaw, 0.8, 0.0, 0.4, 0.0, -0.41, 0.0];
        let q_c = solve_ik(
            model,
            config.sweet_spot_from_tip,
            &target,
            &axis_target,
            &q_ref,
        )?;
        // Yaw velocity giving the sweet spot the speed bat_speed along +x.
        let (p, _) = model.bat_point(&q_c, config.sweet_spot_from_tip);
        let r = Vector3::new(p.x - shoulder.x, p.y - shoulder.y, 0.0);
        let r2 = r.norm_squared().max(1e-6);
        // v = omega z x r = omega (-r_y, r_x, 0); choose omega so that v_x = bat_speed * (r_y^2 / r^2).
        let omega = -params.bat_speed * r.y / r2;
        let mut contact_velocity = [0.0; NUM_JOINTS];
        contact_velocity[0] = omega;
        let clamp = |q: [f64; NUM_JOINTS], off: &[f64; NUM_JOINTS]| {
            let mut out = [0.0; NUM_JOINTS];
            for j in 0..NUM_JOINTS {
                let (lo, hi) = model.limits[j];
                let margin = 0.05 * (hi - lo);
                out[j] = (q[j] + off[j]).clamp(lo + margin, hi - margin);
            }
            out
        };
        let design = Self {
            start: clamp(q_c, &params.start_offset),
            contact: q_c,
            end: clamp(q_c, &params.end_offset),
            contact_velocity,
            t_rest: params.t_rest,
            t_down: params.t_down,
            t_follow: params.t_follow,
            t_hold: params.t_hold,
        };
        design.check_limits(model, config.policy_dt)?;
        Ok(design)
    }

    /// Checks that the sampled swing stays within every joint's limits (the quintic
    /// segments through the contact pose, passed at speed, can overshoot them).
    fn check_limits(&self, model: &ArmModel, dt: f64) -> Result<(), TballError> {
        let traj = self.trajectory(dt);
        for (k, q) in traj.q.iter().enumerate() {
            for (j, (&v, &(lo, hi))) in q.iter().zip(&model.limits).enumerate() {
                let tol = 1e-9 * (hi - lo);
                if v < lo - tol || v > hi + tol {
                    let (side, limit) = if v < lo { ("lower", lo) } else { ("upper", hi) };
                    return Err(TballError::DemoInfeasible {
                        message: format!(
                            "the swing takes joint {} to {v:.3} rad at t = {:.2} s, beyond its {side} limit {limit} rad",
                            model.joint_names[j],
                            k as f64 * dt
                        ),
                    });
                }
            }
        }
        Ok(())
    }
}

/// Damped least squares IK: sweet spot at `target`, bat axis along `axis_target`, staying near
/// `q_ref`; joint limits are respected by clamping.
fn solve_ik(
    model: &ArmModel,
    from_tip: f64,
    target: &Vector3<f64>,
    axis_target: &Vector3<f64>,
    q_ref: &[f64; NUM_JOINTS],
) -> Result<[f64; NUM_JOINTS], TballError> {
    const AXIS_WEIGHT: f64 = 0.3;
    const MU: f64 = 1e-4;
    let residual = |q: &[f64; NUM_JOINTS]| -> SVector<f64, 6> {
        let (p, a) = model.bat_point(q, from_tip);
        let e = p - target;
        let ea = (a - axis_target) * AXIS_WEIGHT;
        SVector::<f64, 6>::from_column_slice(&[e.x, e.y, e.z, ea.x, ea.y, ea.z])
    };
    let clamp = |q: &mut [f64; NUM_JOINTS]| {
        for (v, (lo, hi)) in q.iter_mut().zip(&model.limits) {
            *v = v.clamp(*lo, *hi);
        }
    };
    let mut q = *q_ref;
    clamp(&mut q);
    for _ in 0..200 {
        let r = residual(&q);
        let mut jac = SMatrix::<f64, 6, NUM_JOINTS>::zeros();
        let h = 1e-6;
        for j in 0..NUM_JOINTS {
            let mut qp = q;
            let mut qm = q;
            qp[j] += h;
            qm[j] -= h;
            let col = (residual(&qp) - residual(&qm)) / (2.0 * h);
            jac.set_column(j, &col);
        }
        let qv = SVector::<f64, NUM_JOINTS>::from_column_slice(&q);
        let qr = SVector::<f64, NUM_JOINTS>::from_column_slice(q_ref);
        let lhs = jac.transpose() * jac + SMatrix::<f64, NUM_JOINTS, NUM_JOINTS>::identity() * MU;
        let rhs = -(jac.transpose() * r + (qv - qr) * MU);
        let Some(step) = lhs.cholesky().map(|c| c.solve(&rhs)) else {
            break;
        };
        for j in 0..NUM_JOINTS {
            q[j] += step[j].clamp(-0.2, 0.2);
        }
        clamp(&mut q);
        if step.norm() < 1e-10 {
            break;
        }
    }
    let (p, a) = model.bat_point(&q, from_tip);
    let pos_err = (p - target).norm();
    let axis_err = (a - axis_target).norm();
    if pos_err > 2e-3 || axis_err > 0.02 {
        // Name the joints the limits hold, if any: that is what makes the pose unreachable.
        let held: Vec<String> = q
            .iter()
            .zip(&model.limits)
            .zip(&model.joint_names)
            .filter_map(|((&v, &(lo, hi)), name)| {
                let tol = 1e-9 * (hi - lo);
                if v <= lo + tol {
                    Some(format!("{name} at its lower limit {lo} rad"))
                } else if v >= hi - tol {
                    Some(format!("{name} at its upper limit {hi} rad"))
                } else {
                    None
                }
            })
            .collect();
        if !held.is_empty() {
            return Err(TballError::DemoInfeasible {
                message: format!(
                    "the contact pose is out of reach within the joint limits (sweet spot {pos_err:.3} m from the ball's contact point, joint limits hold {})",
                    held.join(", ")
                ),
            });
        }
        return Err(TballError::InvalidConfig {
            name: "tee_position",
            value: pos_err,
            reason: "the bat's sweet spot cannot reach the ball (inverse kinematics failed)",
        });
    }
    Ok(q)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quintic_meets_boundary_conditions() {
        let (p, v, a) = quintic([1.0, 0.5, 0.2], [-2.0, 3.0, -1.0], 0.7, 0.0);
        assert!((p - 1.0).abs() < 1e-12 && (v - 0.5).abs() < 1e-12 && (a - 0.2).abs() < 1e-12);
        let (p, v, a) = quintic([1.0, 0.5, 0.2], [-2.0, 3.0, -1.0], 0.7, 0.7);
        assert!((p + 2.0).abs() < 1e-9 && (v - 3.0).abs() < 1e-9 && (a + 1.0).abs() < 1e-9);
    }
}
