//! One physics step of the arm, whoever moves it: our dynamics ([`super::dynamics`]) while
//! nothing can touch the arm, rapier's multibody from the hand-over on (the bat in the
//! contact window, or a joint near its limit). Episodes and [`super::TballSim::arm_motion`]
//! both step through here, so the hand-over is written once.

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
    /// Whether the joint limits are enforced (then a joint near one hands the arm over).
    joint_limits: bool,
    rapier_steps: usize,
}

impl<'a> Stepper<'a> {
    /// Steps `world` (a copy of `sim`'s template, the arm at rest in the initial
    /// configuration) with `sim`'s arm dynamics; `gravity` is what our dynamics' links feel.
    pub fn new(
        sim: &'a TballSim,
        world: PhysicsWorld,
        gravity: Vector3<f64>,
        joint_limits: bool,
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
            joint_limits,
            rapier_steps: 0,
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

    /// The hand-over: from now on rapier's multibody moves the arm, started from our state
    /// (q, qd), if `now` or (with the joint limits enforced) a joint is near its limit.
    pub fn hand_over_if(&mut self, now: bool, q: &[f64; NUM_JOINTS], qd: &[f64; NUM_JOINTS]) {
        if self.native.is_some() && (now || (self.joint_limits && self.near_limit(q, qd))) {
            self.sim.world.load_arm_state(&mut self.world, q, qd);
            self.native = None;
        }
    }

    /// Whether a joint of state (q, qd) is within two physics steps (plus a milliradian)
    /// of a limit, where rapier's limit constraints must take over.
    fn near_limit(&self, q: &[f64; NUM_JOINTS], qd: &[f64; NUM_JOINTS]) -> bool {
        let dt = self.sim.config.physics_dt;
        q.iter()
            .zip(qd)
            .zip(&self.sim.model.limits)
            .any(|((&q, &v), &(lo, hi))| {
                let margin = 2.0 * v.abs() * dt + 1e-3;
                q - lo < margin || hi - q < margin
            })
    }

    /// Physics step `step` with the joint torques `tau` (N m) held over it.
    pub fn step(&mut self, tau: &[f64; NUM_JOINTS], step: usize) -> Result<(), TballError> {
        if let Some(n) = self.native.as_mut() {
            if !self.fresh {
                self.scratch.kin.update(&self.sim.model, &n.q);
            }
            self.fresh = false;
            if !n
                .dynamics
                .step(&mut n.q, &mut n.qd, tau, self.gravity, &mut self.scratch)
            {
                return Err(TballError::Diverged { step });
            }
            return Ok(());
        }
        self.sim.world.apply_joint_torques(&mut self.world, tau);
        self.world.step();
        self.rapier_steps += 1;
        self.fresh = false;
        Ok(())
    }
}
