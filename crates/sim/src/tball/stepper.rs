//! One physics step of the arm, whoever moves it: our dynamics ([`super::dynamics`]) while
//! nothing can touch the arm, rapier's multibody from the hand-over on (the bat in the
//! contact window) until the ball's velocity has been measured, when an episode may hand the
//! arm back to our dynamics. Episodes and [`super::TballSim::arm_motion`] both step through
//! here, so the hand-over and the limits are written once.
//!
//! # Limits (with `limits` on, as in every episode)
//! * **velocity**: a velocity-limited drive: after each physics step a joint faster than its
//!   `<limit velocity>` is slowed to it (a clamp, not a torque–speed envelope: the URDF gives
//!   no motor constant to shape an envelope with, and a clamp holds the limit exactly in
//!   discrete time), in our dynamics and in rapier's multibody alike; the same model as
//!   the skill runner's (`crate::chain`).
//! * **position**: hard stops: after each physics step a joint past `<limit lower/upper>` is
//!   put back on it and its velocity into the stop removed (an inelastic stop), in our
//!   dynamics and in rapier's multibody (whose own joint-limit constraints act within the
//!   step and leave a few milliradians for the stop to take back).
//! * **effort**: the controller's ([`super::controller`]).
use nalgebra::Vector3;
use rapier3d::prelude::PhysicsWorld;

use super::dynamics::{ArmDynamics, StepScratch};
use super::kinematics::ChainKinematics;
use super::sim::TballSim;
use super::{NUM_JOINTS, TballError};

/// The arm's state while our dynamics move it.
struct Native<'a> {
    dynamics: &'a ArmDynamics,
    q: [f64; NUM_JOINTS],
    qd: [f64; NUM_JOINTS],
}

/// A copy of the template world and the arm in it, stepped one physics step at a time.
pub(super) struct Stepper<'a> {
    sim: &'a TballSim,
    world: PhysicsWorld,
    /// `None`: rapier's multibody moves the arm (it holds the state).
    native: Option<Native<'a>>,
    /// The joint angles [`Self::measure`] last returned.
    measured: [f64; NUM_JOINTS],
    /// The chain's kinematics at `measured` (valid if `fresh`) and the scratch space of
    /// our dynamics.
    scratch: StepScratch,
    fresh: bool,
    /// Gravity felt by the links in our dynamics (rapier's is set on the world).
    gravity: Vector3<f64>,
    /// Whether the velocity and position limits are enforced.
    limits: bool,
    /// Scratch space of the controller's gravity torques.
    gravity_store: Vec<(Vector3<f64>, Vector3<f64>)>,
    rapier_steps: usize,
    /// Physics steps after which a joint was slowed to its velocity limit.
    speed_clamps: usize,
    /// Physics steps after which a joint was put back on a position stop.
    stop_steps: usize,
}

impl<'a> Stepper<'a> {
    /// Steps `world` (a copy of `sim`'s template, the arm at rest in the initial
    /// configuration) with `sim`'s arm dynamics; `gravity` is what our dynamics' links feel;
    /// `limits`: enforce the velocity and position limits.
    pub fn new(
        sim: &'a TballSim,
        world: PhysicsWorld,
        gravity: Vector3<f64>,
        limits: bool,
    ) -> Self {
        let native = sim.native_dynamics().map(|dynamics| Native {
            dynamics,
            q: sim.initial_q,
            qd: [0.0; NUM_JOINTS],
        });
        Self {
            sim,
            world,
            native,
            measured: sim.initial_q,
            scratch: StepScratch::default(),
            fresh: false,
            gravity,
            limits,
            gravity_store: Vec::new(),
            rapier_steps: 0,
            speed_clamps: 0,
            stop_steps: 0,
        }
    }

    /// Puts the arm in the state (q, qd) (from the template's rest).
    pub fn set_state(&mut self, q: &[f64; NUM_JOINTS], qd: &[f64; NUM_JOINTS]) {
        match self.native.as_mut() {
            Some(n) => (n.q, n.qd) = (*q, *qd),
            None => self.sim.world.load_arm_state(&mut self.world, q, qd),
        }
        self.fresh = false;
    }

    /// The arm's joint angles and velocities.
    pub fn state(&self) -> ([f64; NUM_JOINTS], [f64; NUM_JOINTS]) {
        match &self.native {
            Some(n) => (n.q, n.qd),
            None => self.sim.world.joint_state(&self.world),
        }
    }

    /// The state at the start of physics step `step`, checked finite.
    pub fn measure(
        &mut self,
        step: usize,
    ) -> Result<([f64; NUM_JOINTS], [f64; NUM_JOINTS]), TballError> {
        let (q, qd) = self.state();
        if q.iter().chain(qd.iter()).any(|v| !v.is_finite()) {
            return Err(TballError::Diverged { step });
        }
        self.measured = q;
        self.fresh = false;
        Ok((q, qd))
    }

    /// The chain's kinematics (frames, mass matrix) at the joint angles [`Self::measure`]
    /// returned, computed once per physics step whoever asks (the contact window, the
    /// controller, our dynamics).
    pub fn kinematics(&mut self) -> &ChainKinematics {
        if !self.fresh {
            self.scratch.kin.update(&self.sim.model, &self.measured);
            self.fresh = true;
        }
        &self.scratch.kin
    }

    /// Whether our dynamics move the arm.
    pub fn is_native(&self) -> bool {
        self.native.is_some()
    }

    /// The world (the arm's bodies hold the initial configuration while [`Self::is_native`]).
    pub fn world(&self) -> &PhysicsWorld {
        &self.world
    }

    /// The world, to change.
    pub fn world_mut(&mut self) -> &mut PhysicsWorld {
        &mut self.world
    }

    /// Physics steps rapier's multibody has moved the arm.
    pub fn rapier_steps(&self) -> usize {
        self.rapier_steps
    }

    /// Physics steps after which a joint was slowed to its velocity limit, and those after
    /// which one was put back on a position stop.
    pub fn limit_counts(&self) -> (usize, usize) {
        (self.speed_clamps, self.stop_steps)
    }

    /// The gravity torques of our model at the joint angles [`Self::measure`] returned,
    /// under the links' gravity `gravity` (the controller's compensation).
    pub fn gravity_torques(&mut self, gravity: Vector3<f64>) -> [f64; NUM_JOINTS] {
        let sim = self.sim;
        let mut store = std::mem::take(&mut self.gravity_store);
        let g =
            sim.chain_dynamics()
                .gravity_torques(&self.kinematics().frames, gravity, &mut store);
        self.gravity_store = store;
        g
    }

    /// The hand-over: from now on rapier's multibody moves the arm, started from our state
    /// (q, qd), if `now`.
    pub fn hand_over_if(&mut self, now: bool, q: &[f64; NUM_JOINTS], qd: &[f64; NUM_JOINTS]) {
        if self.native.is_some() && now {
            self.sim.world.load_arm_state(&mut self.world, q, qd);
            self.native = None;
        }
    }

    /// The hand-back: from now on our dynamics move the arm again, from rapier's state
    /// (q, qd), if they can ([`TballSim::native_dynamics`]; rapier keeps it otherwise).
    /// Returns whether they took it. rapier's bodies keep their last pose.
    pub fn hand_back(&mut self, q: &[f64; NUM_JOINTS], qd: &[f64; NUM_JOINTS]) -> bool {
        if self.native.is_none()
            && let Some(dynamics) = self.sim.native_dynamics()
        {
            self.native = Some(Native {
                dynamics,
                q: *q,
                qd: *qd,
            });
            self.fresh = false;
        }
        self.native.is_some()
    }

    /// Physics step `step` with the joint torques `tau` (N m) held over it, then the limits.
    pub fn step(&mut self, tau: &[f64; NUM_JOINTS], step: usize) -> Result<(), TballError> {
        let model = &self.sim.model;
        if let Some(n) = self.native.as_mut() {
            if !self.fresh {
                self.scratch.kin.update(model, &n.q);
            }
            self.fresh = false;
            if !n
                .dynamics
                .step(&mut n.q, &mut n.qd, tau, self.gravity, &mut self.scratch)
            {
                return Err(TballError::Diverged { step });
            }
            if self.limits {
                let (mut clamped, mut stopped) = (false, false);
                for j in 0..NUM_JOINTS {
                    let (v, (lo, hi)) = (model.velocities[j], model.limits[j]);
                    if n.qd[j].abs() > v {
                        n.qd[j] = v.copysign(n.qd[j]);
                        clamped = true;
                    }
                    if n.q[j] < lo || n.q[j] > hi {
                        n.q[j] = n.q[j].clamp(lo, hi);
                        if (n.q[j] == lo && n.qd[j] < 0.0) || (n.q[j] == hi && n.qd[j] > 0.0) {
                            n.qd[j] = 0.0;
                        }
                        stopped = true;
                    }
                }
                self.speed_clamps += usize::from(clamped);
                self.stop_steps += usize::from(stopped);
            }
            return Ok(());
        }
        self.sim.world.apply_joint_torques(&mut self.world, tau);
        self.world.step();
        self.rapier_steps += 1;
        self.fresh = false;
        if self.limits {
            let (clamped, stopped) =
                self.sim
                    .world
                    .enforce_limits(&mut self.world, &model.velocities, &model.limits);
            self.speed_clamps += usize::from(clamped);
            self.stop_steps += usize::from(stopped);
        }
        Ok(())
    }
}
