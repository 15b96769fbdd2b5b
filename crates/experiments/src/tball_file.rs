//! The T-ball of Section 5.2 as a task file (`tasks/tball.toml`, docs/skill.md): what
//! `motorskill tball` takes from it for the paper's simulator ([`motorskill_sim::tball`]).
//!
//! From the task file: the arm's URDF and its bat link (`robot.urdf`, `robot.tool`), the
//! ball on its tee (`hit`: `ball`, `ball_radius`, `ball_mass`), Eq. 53's weights ĉ1 (the
//! `hit`'s weight) and ĉ2 (the `acceleration` weight), the demonstration, the learning
//! run's defaults (`[learn]`: method, rollouts, seed, seeds; the command line overrides
//! them) and the time steps and gravity of `[sim]` where the file gives them. The paper's
//! simulator strikes with the URDF's bat collider and measures the distance along +x: a
//! declared tool shape must be that collider, and the `hit` must have `direction = [1, 0,
//! 0]` and no landing target. Other objectives are the skill runner's (`motorskill
//! skill`); `motorskill tball` refuses them. Where the demonstration is the designed swing
//! (`tasks/tball_demo.csv` holds its positions), the swing's exact velocities and
//! accelerations are used, so that the default run is the paper's, bit for bit.

use std::path::{Path, PathBuf};

use motorskill_sim::tball::{
    JointTrajectory, NUM_JOINTS, ShapeKind, TballConfig, TballSim, demonstration_swing,
};

use crate::skill::demo::parse_csv;
use crate::skill::task::{DemoSource, Geometry, Learn, ObjectiveSpec, TaskFile, TaskFileError};

/// `tasks/tball.toml`, embedded: the default of `motorskill tball --task`.
pub const TBALL_TASK: &str = include_str!("../../../tasks/tball.toml");

/// `tasks/tball_demo.csv`, embedded: the designed swing's positions.
pub const TBALL_DEMO: &str = include_str!("../../../tasks/tball_demo.csv");

/// The name the embedded task file goes by in messages.
pub const TBALL_TASK_NAME: &str = "tasks/tball.toml";

/// What `motorskill tball` takes from a task file.
#[derive(Debug, Clone)]
pub struct TballDefinition {
    /// The task file.
    pub file: TaskFile,
    /// The URDF file (`None`: the embedded robots/arm7.urdf of the embedded task file).
    pub urdf: Option<PathBuf>,
    /// The ball's centre on the tee (m).
    pub tee_position: [f64; 3],
    /// Ball radius (m) and mass (kg).
    pub ball: (f64, f64),
    /// ĉ1 and ĉ2 of Eq. 53.
    pub weights: (f64, f64),
    /// The learning run's defaults.
    pub learn: Learn,
}

impl TballDefinition {
    /// The definition of the task file at `path`, or of the embedded `tasks/tball.toml`.
    pub fn load(path: Option<&Path>) -> Result<Self, TaskFileError> {
        let file = match path {
            Some(p) => TaskFile::load(p)?,
            None => TaskFile::parse(TBALL_TASK, Path::new(TBALL_TASK_NAME))?,
        };
        let mut hit = None;
        let mut c2 = 0.0;
        for (i, o) in file.objectives.iter().enumerate() {
            let key = format!("objective[{i}]");
            match o {
                ObjectiveSpec::Hit {
                    ball,
                    ball_radius,
                    ball_mass,
                    direction,
                    target,
                    weight,
                } => {
                    if hit.is_some() {
                        return Err(file
                            .error_at(&format!("{key}.kind"), "motorskill tball takes one `hit`"));
                    }
                    if *direction != [1.0, 0.0, 0.0] {
                        return Err(file.error_at(
                            &format!("{key}.direction"),
                            "motorskill tball measures the distance along +x (Eq. 53's p_x): `direction = [1.0, 0.0, 0.0]`; other directions run in `motorskill skill`",
                        ));
                    }
                    if target.is_some() {
                        return Err(file.error_at(
                            &format!("{key}.target"),
                            "motorskill tball rewards the distance (Eq. 53); a landing target runs in `motorskill skill`",
                        ));
                    }
                    hit = Some((*ball, (*ball_radius, *ball_mass), *weight));
                }
                ObjectiveSpec::Acceleration { weight } => c2 += weight,
                other => {
                    return Err(file.error_at(
                        &format!("{key}.kind"),
                        format!(
                            "motorskill tball takes a `hit` and an `acceleration` cost (Eq. 53); `{}` runs in `motorskill skill`",
                            other.kind()
                        ),
                    ));
                }
            }
        }
        let Some((tee_position, ball, c1)) = hit else {
            return Err(file.error_at(
                "objective",
                "motorskill tball needs a `hit` (the ball on its tee)",
            ));
        };
        let urdf = path.map(|_| file.robot.urdf.clone());
        let learn = file.learn.clone();
        Ok(Self {
            file,
            urdf,
            tee_position,
            ball,
            weights: (c1, c2),
            learn,
        })
    }

    /// `config` with the task file's tee, ball, time steps and gravity.
    pub fn configure(&self, mut config: TballConfig) -> TballConfig {
        config.tee_position = self.tee_position;
        (config.ball.radius, config.ball.mass) = self.ball;
        let sim = &self.file.sim;
        config.policy_dt = sim.policy_dt;
        config.physics_dt = sim.physics_dt;
        config.gravity = sim.gravity;
        config
    }

    /// Checks the simulator against the task file (its bat is the tool, a declared tool
    /// shape is the URDF's bat collider) and gives the demonstration: the designed swing
    /// where the task's demonstration holds its positions, else the task's, resampled at
    /// the policy step.
    pub fn demonstration(&self, sim: &TballSim) -> Result<JointTrajectory, TaskFileError> {
        let file = &self.file;
        if file.robot.tool != sim.bat_link() {
            return Err(file.error_at(
                "robot.tool",
                format!(
                    "motorskill tball swings the URDF's bat link `{}`, not `{}`",
                    sim.bat_link(),
                    file.robot.tool
                ),
            ));
        }
        if let Some(shape) = &file.robot.tool_shape {
            let bat = sim.shapes().iter().find_map(|s| match s.kind {
                ShapeKind::Cylinder {
                    radius,
                    half_height,
                } if s.owner == sim.bat_link() => Some((radius, half_height)),
                _ => None,
            });
            let same = match (&shape.geometry, bat) {
                (Geometry::Cylinder { radius, length }, Some((r, h))) => {
                    (radius - r).abs() < 1e-9 && (0.5 * length - h).abs() < 1e-9
                }
                _ => false,
            };
            if !same {
                return Err(file.error_at(
                    "robot.tool_shape",
                    "motorskill tball strikes with the URDF's bat collider (a cylinder on the bat link); declare that one, or run the task in `motorskill skill`",
                ));
            }
        }
        let names: Vec<String> = sim.joint_names().to_vec();
        let demo = match &file.demo {
            DemoSource::Csv(path) if self.urdf.is_none() => {
                parse_csv(TBALL_DEMO, path)?.select(&names)?
            }
            _ => file.demonstration(&names)?,
        };
        let designed = demonstration_swing(sim);
        let is_designed = demo.q.len() == designed.q.len()
            && demo
                .q
                .iter()
                .zip(&designed.q)
                .all(|(a, b)| a.as_slice() == b.as_slice())
            && demo
                .t
                .iter()
                .enumerate()
                .all(|(k, t)| *t == k as f64 * designed.dt);
        if is_designed {
            return Ok(designed);
        }
        let r = demo.resample(sim.config().policy_dt, None);
        let row = |v: &Vec<f64>| -> [f64; NUM_JOINTS] { std::array::from_fn(|j| v[j]) };
        Ok(JointTrajectory {
            dt: r.dt,
            q: r.q.iter().map(row).collect(),
            qd: r.qd.iter().map(row).collect(),
            qdd: r.qdd.iter().map(row).collect(),
        })
    }
}
