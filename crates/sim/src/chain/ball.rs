//! A ball on a tee struck by a tool shape on the chain's tool link (the `hit` objective,
//! docs/skill.md): the ball in rapier (f32, CCD), the tool shape a kinematic body that
//! follows our forward kinematics at every physics step, the contact's reaction fed back
//! to the arm as joint torques Jᵀ F at the next step.
//!
//! The tee holds the ball where the task puts it and gives way at the first touch (the
//! ball floats there without gravity until the tool touches it; then it falls and flies).
//! rapier steps only once the tool shape comes within [`CONTACT_WINDOW`] of the ball. The
//! ball is released when it has been free of contact for two physics steps; from there its
//! flight is ballistic to the ground (z = `ground_z` of the base frame), and the distance
//! is its landing point's displacement from the tee along `direction`.

use nalgebra::{Isometry3, Point3, Vector3};
use rapier3d::prelude::*;

use super::model::Chain;
use super::shapes::{LinkGeometry, LinkShape, bounding_radius};

/// Distance (m) between the tool shape's bounding sphere and the ball within which rapier
/// steps.
pub const CONTACT_WINDOW: f64 = 0.3;

/// The tool's contact shape, in the tool link's frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ToolGeometry {
    /// A cylinder about the shape's z axis.
    Cylinder {
        /// Radius (m).
        radius: f64,
        /// Length (m).
        length: f64,
    },
    /// A box of these full side lengths (m).
    Box {
        /// Sides along x, y, z.
        size: [f64; 3],
    },
    /// A sphere.
    Sphere {
        /// Radius (m).
        radius: f64,
    },
}

/// A hit: the ball, the tool shape, how the distance is measured.
#[derive(Clone, Debug, PartialEq)]
pub struct HitSpec {
    /// The ball's centre on the tee (m, base frame).
    pub ball: Vector3<f64>,
    /// Ball radius (m).
    pub radius: f64,
    /// Ball mass (kg).
    pub mass: f64,
    /// Restitution of the ball–tool contact. 0.55 (the T-ball's).
    pub restitution: f64,
    /// Friction of the ball–tool contact. 0.45 (the T-ball's ball 0.5 and bat 0.4).
    pub friction: f64,
    /// Height of the ground (m, base frame).
    pub ground_z: f64,
    /// Horizontal unit direction along which the distance is measured.
    pub direction: Vector3<f64>,
    /// Where the ball should land, if the task says (then the objective is the miss).
    pub target: Option<Vector3<f64>>,
    /// The tool shape.
    pub geometry: ToolGeometry,
    /// Its pose in the tool link's frame.
    pub pose: Isometry3<f64>,
    /// The arm's own collision shapes ([`Chain::collision_shapes`]), which the ball
    /// collides with too.
    pub links: Vec<LinkShape>,
}

/// What the ball did in an episode.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BallTrack {
    /// Ball centre at every policy step (m, base frame).
    pub positions: Vec<[f64; 3]>,
    /// Whether the tool touched the ball.
    pub hit: bool,
    /// Time (s) of the first touch.
    pub contact_time: Option<f64>,
    /// Where and how fast the ball left the tool (position, velocity), if it did.
    pub release: Option<([f64; 3], [f64; 3])>,
    /// Where it lands on the ground, if it was hit.
    pub landing: Option<[f64; 3]>,
    /// Landing displacement from the tee along the direction (m; 0 if not hit).
    pub distance: f64,
    /// Distance of the landing point from the target (m), if the task has one (the tee's
    /// distance from it if not hit).
    pub miss: Option<f64>,
}

fn pose32(p: &Isometry3<f64>) -> Pose {
    let t = p.translation.vector;
    let r = p.rotation;
    Pose::from_parts(
        Vector::new(t.x as Real, t.y as Real, t.z as Real),
        Rotation::from_xyzw(r.i as Real, r.j as Real, r.k as Real, r.w as Real).normalize(),
    )
}

/// rapier's collider of a shape (its cylinders stand on y, the URDF's and the task's on z).
fn collider(g: &LinkGeometry) -> Option<ColliderBuilder> {
    Some(match g {
        LinkGeometry::Box(s) => ColliderBuilder::cuboid(
            (0.5 * s[0]) as Real,
            (0.5 * s[1]) as Real,
            (0.5 * s[2]) as Real,
        ),
        LinkGeometry::Cylinder { radius, length } => {
            ColliderBuilder::cylinder((0.5 * length) as Real, *radius as Real)
                .rotation(Vector::new(std::f32::consts::FRAC_PI_2, 0.0, 0.0))
        }
        LinkGeometry::Sphere(r) => ColliderBuilder::ball(*r as Real),
        LinkGeometry::Hull(points) => {
            let p: Vec<Vector> = points
                .iter()
                .map(|v| Vector::new(v[0] as Real, v[1] as Real, v[2] as Real))
                .collect();
            ColliderBuilder::convex_hull(&p)?
        }
    })
}

fn vec64(v: Vector) -> Vector3<f64> {
    Vector3::new(f64::from(v.x), f64::from(v.y), f64::from(v.z))
}

/// A kinematic body of the ball's world: its chain body, its pose there, its bounding
/// radius.
struct Kinematic {
    handle: RigidBodyHandle,
    collider: ColliderHandle,
    body: usize,
    pose: Isometry3<f64>,
    radius: f64,
}

/// The ball's world during one episode.
pub(crate) struct BallWorld {
    spec: HitSpec,
    world: PhysicsWorld,
    ball: RigidBodyHandle,
    ball_collider: ColliderHandle,
    /// The tool shape (on the last body), then the links' shapes.
    kinematic: Vec<Kinematic>,
    frames: Vec<super::BodyFrame>,
    stepping: bool,
    touched: bool,
    free_steps: usize,
    released: bool,
    h: f64,
    gravity: f64,
    /// The track so far.
    pub track: BallTrack,
}

impl BallWorld {
    /// The ball at rest on its tee beside `chain`'s tool shape and link shapes.
    pub fn new(spec: &HitSpec, chain: &Chain, h: f64, gravity: f64) -> Self {
        let mut world = PhysicsWorld::new();
        world.gravity = Vector::new(0.0, 0.0, -gravity as Real);
        world.integration_parameters.dt = h as Real;
        let b = spec.ball;
        let ball = world.bodies.insert(
            RigidBodyBuilder::dynamic()
                .translation(Vector::new(b.x as Real, b.y as Real, b.z as Real))
                .gravity_scale(0.0)
                .ccd_enabled(true)
                .can_sleep(false),
        );
        let ball_collider = world.colliders.insert_with_parent(
            ColliderBuilder::ball(spec.radius as Real)
                .mass(spec.mass as Real)
                .restitution(spec.restitution as Real)
                .friction(spec.friction as Real),
            ball,
            &mut world.bodies,
        );
        let tool_shape = match spec.geometry {
            ToolGeometry::Cylinder { radius, length } => LinkGeometry::Cylinder { radius, length },
            ToolGeometry::Box { size } => LinkGeometry::Box(size),
            ToolGeometry::Sphere { radius } => LinkGeometry::Sphere(radius),
        };
        let tool = (chain.dof(), chain.tool_offset * spec.pose, &tool_shape);
        let mut kinematic = Vec::new();
        for (body, pose, geometry) in
            std::iter::once(tool).chain(spec.links.iter().map(|l| (l.body, l.pose, &l.geometry)))
        {
            let Some(builder) = collider(geometry) else {
                continue;
            };
            let handle = world
                .bodies
                .insert(RigidBodyBuilder::kinematic_position_based());
            let collider = world.colliders.insert_with_parent(
                builder
                    .restitution(spec.restitution as Real)
                    .friction(spec.friction as Real),
                handle,
                &mut world.bodies,
            );
            kinematic.push(Kinematic {
                handle,
                collider,
                body,
                pose,
                radius: bounding_radius(geometry),
            });
        }
        Self {
            spec: spec.clone(),
            world,
            ball,
            ball_collider,
            kinematic,
            frames: Vec::new(),
            stepping: false,
            touched: false,
            free_steps: 0,
            released: false,
            h,
            gravity,
            track: BallTrack::default(),
        }
    }

    fn ball_state(&self) -> (Vector3<f64>, Vector3<f64>) {
        let b = &self.world.bodies[self.ball];
        (vec64(b.translation()), vec64(b.linvel()))
    }

    /// One physics step of the ball with the arm at `q` at its end (time `t`). Returns
    /// the contact forces on the arm's bodies (body index, a point on the line of action,
    /// the force; base frame), to be applied to the arm at the next step.
    pub fn step(&mut self, chain: &Chain, q: &[f64], t: f64) -> Contacts {
        if self.released {
            return Vec::new();
        }
        chain.frames(q, &mut self.frames);
        let frames = &self.frames;
        let world_pose = |k: &Kinematic| {
            if k.body == 0 {
                k.pose
            } else {
                frames[k.body - 1].pose * k.pose
            }
        };
        if !self.stepping {
            let near = self.kinematic.iter().any(|k| {
                (world_pose(k).translation.vector - self.spec.ball).norm()
                    - k.radius
                    - self.spec.radius
                    <= CONTACT_WINDOW
            });
            if !near {
                return Vec::new();
            }
            self.stepping = true;
            for k in &self.kinematic {
                self.world.bodies[k.handle].set_position(pose32(&world_pose(k)), true);
            }
            return Vec::new();
        }
        for k in &self.kinematic {
            self.world.bodies[k.handle].set_next_kinematic_position(pose32(&world_pose(k)));
        }
        self.world.step();
        let (pos, vel) = self.ball_state();
        if !pos.iter().chain(vel.iter()).all(|v| v.is_finite()) {
            self.released = true;
            return Vec::new();
        }
        let mut forces = Vec::new();
        for k in &self.kinematic {
            let Some(p) = self
                .world
                .narrow_phase
                .contact_pair(k.collider, self.ball_collider)
            else {
                continue;
            };
            // total_impulse is on the pair's first collider.
            let i = vec64(p.total_impulse());
            let i = if p.collider1 == k.collider { i } else { -i };
            if i.norm() > 0.0 {
                let f = i / self.h;
                forces.push((k.body, pos - f.normalize() * self.spec.radius, f));
            }
        }
        if !forces.is_empty() {
            if !self.touched {
                self.touched = true;
                self.track.hit = true;
                self.track.contact_time = Some(t);
                self.world.bodies[self.ball].set_gravity_scale(1.0, true);
            }
            self.free_steps = 0;
        } else if self.touched {
            self.free_steps += 1;
            if self.free_steps >= 2 {
                self.release(pos, vel);
            }
        }
        forces
    }

    fn release(&mut self, pos: Vector3<f64>, vel: Vector3<f64>) {
        self.released = true;
        self.track.release = Some((pos.into(), vel.into()));
    }

    /// The ball's centre now (for the policy-step record).
    pub fn record(&mut self) {
        let p = self.ball_state().0;
        self.track.positions.push(p.into());
    }

    /// Ends the episode: a ball touched but not yet released flies from where it is; the
    /// landing point by the ballistic flight, the distance and the miss.
    pub fn finish(mut self) -> BallTrack {
        if self.touched && self.track.release.is_none() {
            let (p, v) = self.ball_state();
            self.release(p, v);
        }
        let tee = self.spec.ball;
        let mut landing = tee;
        if let Some((p, v)) = self.track.release {
            let (p, v) = (Vector3::from(p), Vector3::from(v));
            let g = self.gravity;
            let drop = (p.z - self.spec.ground_z).max(0.0);
            let time = if g > 0.0 {
                (v.z + (v.z * v.z + 2.0 * g * drop).sqrt()) / g
            } else {
                0.0
            };
            landing = Point3::from(p + v * time).coords;
            landing.z = self.spec.ground_z;
            self.track.landing = Some(landing.into());
            let d = Vector3::new(self.spec.direction.x, self.spec.direction.y, 0.0);
            let d = if d.norm() > 0.0 { d.normalize() } else { d };
            self.track.distance = (landing - tee).dot(&d);
        }
        if let Some(target) = self.spec.target {
            let flat = |v: Vector3<f64>| Vector3::new(v.x, v.y, 0.0);
            self.track.miss = Some((flat(landing) - flat(target)).norm());
        }
        self.track
    }
}

impl super::episode::Contact for BallWorld {
    fn step(&mut self, chain: &Chain, q: &[f64], t: f64) -> Contacts {
        BallWorld::step(self, chain, q, t)
    }

    fn record(&mut self) {
        BallWorld::record(self);
    }
}

/// Contact forces on the arm's bodies: (body index, a point on the line of action, the
/// force), base frame.
pub(crate) type Contacts = Vec<(usize, Vector3<f64>, Vector3<f64>)>;

impl super::ChainSim {
    /// An episode with the ball of `hit` on its tee: the arm as [`super::ChainSim::episode`],
    /// the ball struck by the tool shape or the arm's collision shapes, and what the ball
    /// did.
    pub fn episode_with_ball(
        &self,
        desired: &super::Motion,
        hit: &HitSpec,
    ) -> (super::ChainEpisode, BallTrack) {
        let h = self.config().policy_dt / self.config().substeps as f64;
        let mut ball = BallWorld::new(hit, self.chain(), h, self.config().gravity);
        let ep = self.episode_in(desired, Some(&mut ball));
        (ep, ball.finish())
    }
}
