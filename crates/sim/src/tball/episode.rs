//! One episode: the arm tracks a desired trajectory from the initial configuration, the
//! ball is watched once the bat comes near, and the result is measured (and optionally
//! recorded for drawing).
//!
//! The arm feels gravity; the controller compensates it from our model, and its whole
//! torque is clamped to the URDF's effort limits ([`super::controller`]); the joints'
//! speeds and positions are held within the URDF's limits by the stepper
//! ([`super::stepper`]). A swing whose simulation diverges (a non-finite state, anywhere in
//! the swing) is a miss ([`Episode::diverged_at`]).

use serde::{Deserialize, Serialize};

use super::contact::{BallWatch, ContactInfo};
use super::controller::Controller;
use super::recording::{Pose as RecPose, Recording};
use super::sim::TballSim;
use super::stepper::Stepper;
use super::trajectory::Desired;
use super::{JointTrajectory, NUM_JOINTS, TballError, ballistic_flight, ballistic_landing_x};

/// Options of [`TballSim::episode_with`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeOptions {
    /// Record poses at every policy step. A recorded episode always runs the whole swing
    /// (`stop_after_release` is ignored) and records the ball's ballistic flight until it
    /// lands ([`Recording::flight`]).
    pub record: bool,
    /// Stop as soon as the ball's velocity has been measured (after the hit), unless
    /// `record`. Default false: the rest of the swing is simulated (by our dynamics, the
    /// ball out of the physics, [`super::ArmDynamicsKind::Native`]) so that a swing that
    /// diverges after the hit is a miss too, and the tracking and limit statistics cover
    /// the whole swing. With true the episode is faster, the same when nothing diverges
    /// after the release, but such a divergence goes unseen.
    pub stop_after_release: bool,
    /// Keep simulating after the swing until the ball reaches the ground (or
    /// `max_flight_time` passes) and report the simulated landing point. Default false.
    pub simulate_flight: bool,
    /// Limit (s) of the extra flight simulation. Default 5.
    pub max_flight_time: f64,
    /// Test hook: the state turns non-finite after this physics step, as a diverging
    /// simulation's would (within the limits the arm's own physics hardly diverge, so the
    /// tests of what a divergence does inject one). Default `None`.
    #[doc(hidden)]
    #[serde(skip)]
    pub diverge_after_step: Option<usize>,
}

impl Default for EpisodeOptions {
    fn default() -> Self {
        Self {
            record: false,
            stop_after_release: false,
            simulate_flight: false,
            max_flight_time: 5.0,
            diverge_after_step: None,
        }
    }
}

/// Result of one episode.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Episode {
    /// True if an arm collider (normally the bat) touched the ball (false if the simulation
    /// diverged: a miss).
    pub hit: bool,
    /// Time of the first contact (s).
    pub hit_time: Option<f64>,
    /// Details of the first contact.
    pub contact: Option<ContactInfo>,
    /// Ball velocity (m/s) measured `release_delay` after the last contact ended (or at the
    /// end of the swing if it never ended).
    pub ball_velocity: Option<[f64; 3]>,
    /// Ball position (m) at that instant.
    pub release_position: Option<[f64; 3]>,
    /// Time (s) of that instant.
    pub release_time: Option<f64>,
    /// p_x of Eq. 53: ballistic landing x minus the tee's x (m); 0 when not hit or when the
    /// simulation diverged. Signed.
    pub distance: f64,
    /// Landing x minus the tee's x from the simulated flight (only with
    /// [`EpisodeOptions::simulate_flight`]).
    pub simulated_distance: Option<f64>,
    /// RMS over joints and physics steps of the tracking error q_d - q (rad), over the
    /// simulated part of the swing.
    pub tracking_rms: f64,
    /// Largest absolute tracking error (rad).
    pub tracking_max: f64,
    /// Per joint RMS tracking error (rad).
    pub tracking_rms_per_joint: [f64; NUM_JOINTS],
    /// Number of (physics step, joint) pairs at which the torque hit the effort limit.
    pub saturated: usize,
    /// Largest joint speed over the simulated swing relative to the joint's URDF velocity
    /// limit (`max |qd_j| / velocity_j`, at the start of every physics step; ≤ 1: the
    /// limit is enforced).
    pub speed_ratio: f64,
    /// Largest applied joint torque relative to the joint's URDF effort limit
    /// (`max |tau_j| / effort_j`, gravity compensation included; ≤ 1: the limit is
    /// enforced).
    #[serde(default)]
    pub effort_ratio: f64,
    /// Largest torque the controller demanded before the clamp, relative to the limit
    /// (above 1: the effort limit shaped the swing).
    #[serde(default)]
    pub effort_demand: f64,
    /// Largest excursion of a joint beyond its URDF position limit (rad; 0: the hard stops
    /// hold them in both arm dynamics).
    #[serde(default)]
    pub position_excess: f64,
    /// Physics steps after which a joint was slowed to its velocity limit.
    #[serde(default)]
    pub speed_clamps: usize,
    /// Physics steps after which a joint was put back on a position stop.
    #[serde(default)]
    pub stop_steps: usize,
    /// Time (s) of the physics step at which the simulation diverged (a non-finite state):
    /// the swing is then a miss (`hit` false, `distance` 0), the episode ends there, and
    /// `contact` and `release` keep what was seen before.
    #[serde(default)]
    pub diverged_at: Option<f64>,
    /// Physics steps simulated.
    pub physics_steps: usize,
    /// Of those, the steps rapier's multibody moved the arm (the others: our dynamics,
    /// [`super::TballConfig::arm_dynamics`]).
    pub rapier_steps: usize,
    /// Recorded poses (if asked for).
    pub recording: Option<Recording>,
}

impl TballSim {
    /// Runs one episode: the arm tracks `desired` from the initial configuration; stops soon
    /// after the ball leaves the arm unless `record` is set (then the whole swing is run).
    pub fn episode(&self, desired: &JointTrajectory, record: bool) -> Result<Episode, TballError> {
        self.episode_with(
            desired,
            &EpisodeOptions {
                record,
                ..Default::default()
            },
        )
    }

    /// Runs one episode with explicit options.
    pub fn episode_with(
        &self,
        desired: &JointTrajectory,
        options: &EpisodeOptions,
    ) -> Result<Episode, TballError> {
        desired.validate(self.config.policy_dt)?;
        let mut run = EpisodeRun::new(self, desired, options);
        let steps = run.swing_steps + run.flight_steps;
        for step in 0..steps {
            match run.physics_step(step) {
                Ok(true) => {}
                Ok(false) => break,
                Err(TballError::Diverged { .. }) => {
                    run.diverged_at = Some(step as f64 * self.config.physics_dt);
                    break;
                }
                Err(e) => return Err(e),
            }
        }
        Ok(run.finish())
    }
}

/// The tracking statistics of an episode's swing.
#[derive(Default)]
struct Tracking {
    sq_err: [f64; NUM_JOINTS],
    max_err: f64,
    count: usize,
    saturated: usize,
    speed_ratio: f64,
    effort_ratio: f64,
    effort_demand: f64,
    position_excess: f64,
}

impl Tracking {
    /// Adds the state (q, qd) against the desired angles `q_d`; `velocities` and `limits`:
    /// the joints' velocity and position limits.
    fn observe(
        &mut self,
        q: &[f64; NUM_JOINTS],
        qd: &[f64; NUM_JOINTS],
        q_d: &[f64; NUM_JOINTS],
        velocities: &[f64],
        limits: &[(f64, f64)],
    ) {
        for j in 0..NUM_JOINTS {
            self.speed_ratio = self.speed_ratio.max(qd[j].abs() / velocities[j]);
            let (lo, hi) = limits[j];
            self.position_excess = self.position_excess.max(lo - q[j]).max(q[j] - hi);
            let e = q_d[j] - q[j];
            self.sq_err[j] += e * e;
            self.max_err = self.max_err.max(e.abs());
        }
        self.count += 1;
    }

    /// RMS over joints and steps, and per joint.
    fn rms(&self) -> (f64, [f64; NUM_JOINTS]) {
        let n = self.count.max(1) as f64;
        let per_joint: [f64; NUM_JOINTS] = std::array::from_fn(|j| (self.sq_err[j] / n).sqrt());
        let rms = (self.sq_err.iter().sum::<f64>() / (n * NUM_JOINTS as f64)).sqrt();
        (rms, per_joint)
    }
}

/// One episode in progress.
struct EpisodeRun<'a> {
    sim: &'a TballSim,
    desired: &'a JointTrajectory,
    options: EpisodeOptions,
    stepper: Stepper<'a>,
    controller: Controller,
    watch: BallWatch,
    tracking: Tracking,
    recording: Option<Recording>,
    /// Whether the ball and the arm's colliders have been let into the physics.
    ball_in: bool,
    /// Whether the ball's release has been acted on (the arm handed back to our dynamics).
    released: bool,
    /// Whether the ball left the physics at the release (then the recording draws it on
    /// its ballistic flight).
    ball_out: bool,
    /// Gravity (m/s^2) of the links, felt in both arm dynamics and compensated by the
    /// controller.
    gravity: nalgebra::Vector3<f64>,
    /// When the simulation diverged (s).
    diverged_at: Option<f64>,
    swing_steps: usize,
    flight_steps: usize,
    steps_done: usize,
}

impl<'a> EpisodeRun<'a> {
    fn new(sim: &'a TballSim, desired: &'a JointTrajectory, options: &EpisodeOptions) -> Self {
        let cfg = &sim.config;
        let dt = cfg.physics_dt;
        let swing_steps = (cfg.episode_duration / dt).round() as usize;
        let flight_steps = if options.simulate_flight {
            (options.max_flight_time.max(0.0) / dt).round() as usize
        } else {
            0
        };
        let recording = options.record.then(|| Recording {
            times: Vec::new(),
            link_names: sim.world.link_names.clone(),
            link_parents: sim.world.link_parents.clone(),
            joint_names: sim.model.joint_names.clone(),
            link_poses: Vec::new(),
            ball: Vec::new(),
            joint_positions: Vec::new(),
            joint_velocities: Vec::new(),
            desired_positions: Vec::new(),
            desired_velocities: Vec::new(),
            flight: Vec::new(),
            shapes: sim.world.shapes.clone(),
        });
        let mut world = sim.world.template();
        // The arm feels gravity (the template's links do not: the ball settles alone).
        for &h in &sim.world.link_bodies {
            world.bodies[h].set_gravity_scale(1.0, false);
        }
        let gravity = nalgebra::Vector3::new(0.0, 0.0, -cfg.gravity);
        // The ball and the arm colliders wait outside the physics until the hand or bat
        // comes within `contact_window` of the ball (see `TballConfig::contact_window`).
        let ball_in = !cfg.contact_window.is_finite();
        if !ball_in {
            sim.world.set_ball_in_world(&mut world, false);
        }
        Self {
            sim,
            desired,
            options: *options,
            stepper: Stepper::new(sim, world, gravity, true),
            controller: Controller::new(&cfg.gains, &sim.model.efforts),
            watch: BallWatch::new(sim, swing_steps, options.simulate_flight),
            tracking: Tracking::default(),
            recording,
            ball_in,
            released: false,
            ball_out: false,
            gravity,
            diverged_at: None,
            swing_steps,
            flight_steps,
            steps_done: 0,
        }
    }

    /// Physics step `step`: measure, maybe hand the arm over and let the ball in (or, after
    /// the release, hand it back and take the ball out), track, step, watch the ball.
    /// Returns whether the episode goes on.
    fn physics_step(&mut self, step: usize) -> Result<bool, TballError> {
        let sim = self.sim;
        let cfg = &sim.config;
        let t = step as f64 * cfg.physics_dt;
        let in_swing = step < self.swing_steps;
        let d = self.desired.sample(t);
        let (q, qd) = self.stepper.measure(step)?;
        let near_ball = !self.ball_in
            && sim
                .model
                .hand_bat_distance(&self.stepper.kinematics().frames, &cfg.tee_position)
                < cfg.contact_window;
        self.stepper.hand_over_if(near_ball, &q, &qd);
        if near_ball {
            self.ball_in = true;
            sim.world.set_ball_in_world(self.stepper.world_mut(), true);
        }
        if !self.released && self.watch.release.is_some() && !self.options.simulate_flight {
            // The ball's velocity is measured: nothing the arm does from now on changes the
            // result, so our dynamics finish the swing (to see it stay finite and within
            // its limits), the ball out of the physics.
            self.released = true;
            if self.stepper.hand_back(&q, &qd) {
                self.ball_out = true;
                sim.world.set_ball_in_world(self.stepper.world_mut(), false);
            }
        }
        if in_swing {
            self.tracking
                .observe(&q, &qd, &d.q, &sim.model.velocities, &sim.model.limits);
        }
        if let Some(rec) = self.recording.as_mut()
            && step.is_multiple_of(cfg.substeps())
            && in_swing
        {
            let native = self.stepper.is_native();
            let ball = self.ball_out.then(|| ballistic_ball(cfg, &self.watch, t));
            record_frame(sim, self.stepper.world(), native, rec, t, (q, qd), &d, ball);
        }
        let gravity = self.stepper.gravity_torques(self.gravity);
        let mass = self.stepper.kinematics().mass;
        let cmd = self.controller.torque(&mass, &gravity, &d, &q, &qd);
        if in_swing {
            let t = &mut self.tracking;
            t.saturated += cmd.saturated;
            t.effort_ratio = t.effort_ratio.max(cmd.effort_ratio);
            t.effort_demand = t.effort_demand.max(cmd.demand_ratio);
        }
        self.steps_done = step + 1;
        let native = self.stepper.is_native();
        self.stepper.step(&cmd.tau, step)?;
        if self.options.diverge_after_step == Some(step) {
            let (mut q, qd) = self.stepper.state();
            q[0] = f64::NAN;
            self.stepper.set_state(&q, &qd);
        }
        let done_swing = step + 1 >= self.swing_steps;
        if native {
            // Nothing touched the ball yet (it rests out of the physics), so the episode
            // ends with the swing.
            return Ok(!done_swing);
        }
        self.watch.observe(sim, self.stepper.world(), step)?;
        let options = &self.options;
        let watch = &self.watch;
        Ok(if options.simulate_flight {
            !(done_swing && (watch.simulated_distance.is_some() || watch.contact.is_none()))
        } else {
            !((options.stop_after_release && !options.record && watch.release.is_some())
                || done_swing)
        })
    }

    /// The episode's result (and the recording's last frame and ballistic flight).
    fn finish(mut self) -> Episode {
        let sim = self.sim;
        let cfg = &sim.config;
        let end = self.steps_done as f64 * cfg.physics_dt;
        let release = self.watch.release;
        let diverged = self.diverged_at.is_some();
        if let Some(rec) = self.recording.as_mut() {
            // A diverged state is not drawn: the recording ends with its last finite frame.
            if !diverged {
                let state = self.stepper.state();
                let d = self.desired.sample(end);
                let native = self.stepper.is_native();
                let ball = self.ball_out.then(|| ballistic_ball(cfg, &self.watch, end));
                record_frame(sim, self.stepper.world(), native, rec, end, state, &d, ball);
            }
            if let Some(r) = &release
                && !diverged
            {
                rec.flight = ballistic_flight(
                    r.position,
                    r.velocity,
                    cfg.gravity,
                    cfg.ground_z,
                    r.time,
                    cfg.policy_dt,
                );
            }
        }
        let (rms, per_joint) = self.tracking.rms();
        let distance = match &release {
            Some(r) => {
                ballistic_landing_x(r.position, r.velocity, cfg.gravity, cfg.ground_z)
                    - cfg.tee_position[0]
            }
            None => 0.0,
        };
        let contact = self.watch.contact;
        let (speed_clamps, stop_steps) = self.stepper.limit_counts();
        Episode {
            hit: contact.is_some() && !diverged,
            hit_time: contact.as_ref().map(|c| c.time),
            contact,
            ball_velocity: release.map(|r| r.velocity),
            release_position: release.map(|r| r.position),
            release_time: release.map(|r| r.time),
            distance: if distance.is_finite() && !diverged {
                distance
            } else {
                0.0
            },
            simulated_distance: self.watch.simulated_distance,
            tracking_rms: rms,
            tracking_max: self.tracking.max_err,
            tracking_rms_per_joint: per_joint,
            saturated: self.tracking.saturated,
            speed_ratio: self.tracking.speed_ratio,
            effort_ratio: self.tracking.effort_ratio,
            effort_demand: self.tracking.effort_demand,
            position_excess: self.tracking.position_excess.max(0.0),
            speed_clamps,
            stop_steps,
            diverged_at: self.diverged_at,
            physics_steps: self.steps_done,
            rapier_steps: self.stepper.rapier_steps(),
            recording: self.recording,
        }
    }
}

/// The ball's pose at time `t` on its ballistic flight from the release (resting where it
/// lands), for a ball taken out of the physics at the release.
fn ballistic_ball(cfg: &super::TballConfig, watch: &BallWatch, t: f64) -> RecPose {
    let r = watch
        .release
        .expect("the ball leaves the physics at its release");
    let land = super::ballistic_landing_time(r.position, r.velocity, cfg.gravity, cfg.ground_z);
    let mut tau = (t - r.time).max(0.0);
    if land.is_finite() {
        tau = tau.min(land.max(0.0));
    }
    let [x, y, z] = r.position;
    let [vx, vy, vz] = r.velocity;
    RecPose {
        translation: [
            x + vx * tau,
            y + vy * tau,
            z + vz * tau - 0.5 * cfg.gravity * tau * tau,
        ],
        rotation: [0.0, 0.0, 0.0, 1.0],
    }
}

/// Records one frame; `native`: the arm's poses follow from our forward kinematics of
/// `measured` (rapier's bodies then hold the initial configuration, or the pose of the
/// release); `ball`: the ball's pose if it is not rapier's.
#[allow(clippy::too_many_arguments)]
fn record_frame(
    sim: &TballSim,
    world: &rapier3d::prelude::PhysicsWorld,
    native: bool,
    rec: &mut Recording,
    t: f64,
    measured: ([f64; NUM_JOINTS], [f64; NUM_JOINTS]),
    desired: &Desired,
    ball: Option<RecPose>,
) {
    let arm = &sim.world;
    rec.times.push(t);
    let poses = if native {
        let chain = sim.model.link_poses(&measured.0);
        sim.chain_index
            .iter()
            .map(|&k| RecPose::from_isometry(&chain[k]))
            .collect()
    } else {
        arm.link_bodies
            .iter()
            .map(|h| RecPose::from_rapier(world.bodies[*h].position()))
            .collect()
    };
    rec.link_poses.push(poses);
    rec.ball
        .push(ball.unwrap_or_else(|| RecPose::from_rapier(world.bodies[arm.ball_body].position())));
    rec.joint_positions.push(measured.0);
    rec.joint_velocities.push(measured.1);
    rec.desired_positions.push(desired.q);
    rec.desired_velocities.push(desired.qd);
}
