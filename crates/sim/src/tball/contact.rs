//! What happens to the ball once it is in the physics: the first contact with the arm, the
//! release (the ball's state `release_delay` after the last contact) and, if asked, the
//! landing point of the simulated flight.

use rapier3d::prelude::{PhysicsWorld, Real, Vector};
use serde::{Deserialize, Serialize};

use super::TballError;
use super::sim::TballSim;
use super::world::v3;

/// What happened at the first contact between the arm and the ball.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ContactInfo {
    /// Time of the first contact (s).
    pub time: f64,
    /// Name of the link that touched the ball.
    pub link: String,
    /// Only for the bat: speed (m/s) of the bat axis point nearest the ball centre.
    pub bat_speed: Option<f64>,
    /// Only for the bat: distance (m) of that point from the bat tip.
    pub from_tip: Option<f64>,
    /// Only for the bat: ball centre height minus that point's height (m); positive means the
    /// bat met the ball below its centre (upward launch).
    pub height_offset: Option<f64>,
}

/// The ball's state at the release: time (s), position (m), velocity (m/s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Release {
    pub time: f64,
    pub position: [f64; 3],
    pub velocity: [f64; 3],
}

/// Watches the ball after every physics step rapier took.
pub(super) struct BallWatch {
    release_steps: usize,
    swing_steps: usize,
    simulate_flight: bool,
    dt: f64,
    ground_z: f64,
    tee_x: f64,
    last_touch: Option<usize>,
    /// The first contact.
    pub contact: Option<ContactInfo>,
    /// The release, once measured.
    pub release: Option<Release>,
    /// Landing x minus the tee's x of the simulated flight, once it landed.
    pub simulated_distance: Option<f64>,
}

impl BallWatch {
    /// A watch for an episode of `sim` whose swing lasts `swing_steps` physics steps;
    /// `simulate_flight`: also find where the simulated ball lands.
    pub fn new(sim: &TballSim, swing_steps: usize, simulate_flight: bool) -> Self {
        let cfg = &sim.config;
        Self {
            release_steps: (cfg.release_delay / cfg.physics_dt).round() as usize,
            swing_steps,
            simulate_flight,
            dt: cfg.physics_dt,
            ground_z: cfg.ground_z,
            tee_x: cfg.tee_position[0],
            last_touch: None,
            contact: None,
            release: None,
            simulated_distance: None,
        }
    }

    /// Looks at `world` after physics step `step`: contacts between the arm and the ball,
    /// the release, the landing. A non-finite ball is a diverged simulation.
    pub fn observe(
        &mut self,
        sim: &TballSim,
        world: &PhysicsWorld,
        step: usize,
    ) -> Result<(), TballError> {
        let now = (step + 1) as f64 * self.dt;
        let arm = &sim.world;
        let touching = arm.arm_colliders.iter().find(|(c, _)| {
            world
                .narrow_phase
                .contact_pair(*c, arm.ball_collider)
                .is_some_and(|p| {
                    p.manifolds()
                        .iter()
                        .any(|m| m.points.iter().any(|c| c.data.impulse > 0.0))
                })
        });
        if let Some(&(_, link)) = touching {
            self.last_touch = Some(step);
            if self.contact.is_none() {
                self.contact = Some(contact_info(sim, world, link, now));
            }
        } else if let Some(lt) = self.last_touch
            && self.release.is_none()
            && step - lt >= self.release_steps
        {
            self.release = Some(ball_state(sim, world, now));
        }
        let ball = world.bodies[arm.ball_body].translation();
        if !ball.is_finite() {
            return Err(TballError::Diverged { step });
        }
        if step + 1 == self.swing_steps && self.contact.is_some() && self.release.is_none() {
            self.release = Some(ball_state(sim, world, now));
        }
        if self.simulate_flight && self.release.is_some() && self.simulated_distance.is_none() {
            let z = ball.z as f64;
            if z <= self.ground_z {
                // Interpolate the crossing linearly within the last step.
                let v = world.bodies[arm.ball_body].linvel();
                let z_prev = z - v.z as f64 * self.dt;
                let a = if z_prev > z {
                    ((z_prev - self.ground_z) / (z_prev - z)).clamp(0.0, 1.0)
                } else {
                    1.0
                };
                let x = ball.x as f64 - (1.0 - a) * v.x as f64 * self.dt;
                self.simulated_distance = Some(x - self.tee_x);
            }
        }
        Ok(())
    }
}

fn ball_state(sim: &TballSim, world: &PhysicsWorld, now: f64) -> Release {
    let rb = &world.bodies[sim.world.ball_body];
    Release {
        time: now,
        position: v3(rb.translation()),
        velocity: v3(rb.linvel()),
    }
}

fn contact_info(sim: &TballSim, world: &PhysicsWorld, link: usize, now: f64) -> ContactInfo {
    let arm = &sim.world;
    let mut info = ContactInfo {
        time: now,
        link: arm.link_names[link].clone(),
        bat_speed: None,
        from_tip: None,
        height_offset: None,
    };
    if link == arm.bat_link_index {
        let model = &sim.model;
        let rb = &world.bodies[arm.link_bodies[link]];
        let pose = rb.position();
        let c = model.bat_center;
        let a = model.bat_axis.into_inner();
        let center = pose.transform_point(Vector::new(c.x as Real, c.y as Real, c.z as Real));
        let axis = pose.transform_vector(Vector::new(a.x as Real, a.y as Real, a.z as Real));
        let ball = world.bodies[arm.ball_body].translation();
        let h = model.bat_half_length as Real;
        let s = (ball - center).dot(axis).clamp(-h, h);
        let p = center + axis * s;
        info.bat_speed = Some(rb.velocity_at_point(p).length() as f64);
        info.from_tip = Some((h - s) as f64);
        info.height_offset = Some((ball.z - p.z) as f64);
    }
    info
}
