//! The task-file runner (`motorskill skill --task FILE.toml`): a user's own robot (any URDF
//! chain), a demonstration and objectives, imitated and then learned (docs/skill.md).

mod check;
pub mod demo;
pub mod output;
pub mod run;
pub mod scene;
pub mod task;
