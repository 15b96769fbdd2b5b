//! A user's own robot: any serial chain of a URDF tree (the path base → tool), its
//! dynamics in f64 and episodes that hold the URDF's position, velocity and effort
//! limits as physics (docs/skill.md). No rapier: the skill runner's reach and via tasks
//! have no contact.
//!
//! # Example
//! ```
//! use motorskill_sim::chain::{Chain, ChainSim, ChainSimConfig, Motion};
//! let urdf = r#"<robot name="one">
//!   <link name="base"/>
//!   <link name="arm"><inertial><origin xyz="0.2 0 0"/><mass value="1"/>
//!     <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
//!   <joint name="hinge" type="revolute"><parent link="base"/><child link="arm"/>
//!     <axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="20" velocity="3"/></joint>
//! </robot>"#;
//! let chain = Chain::from_urdf_str(urdf, None, "arm")?;
//! let sim = ChainSim::new(chain, ChainSimConfig::default())?;
//! let rest = Motion { q: vec![vec![0.5]; 50], qd: vec![vec![0.0]; 50], qdd: vec![vec![0.0]; 50] };
//! let ep = sim.episode(&rest);
//! assert!((ep.q[49][0] - 0.5).abs() < 1e-9);
//! # Ok::<(), motorskill_sim::chain::ChainError>(())
//! ```

#[cfg(feature = "tball")]
mod ball;
mod dynamics;
mod episode;
mod model;
#[cfg(feature = "tball")]
mod shapes;

#[cfg(feature = "tball")]
pub use ball::{BallTrack, CONTACT_WINDOW, HitSpec, ToolGeometry};
pub use dynamics::{BodyFrame, Dynamics};
pub use episode::{ChainEpisode, ChainSim, ChainSimConfig, Motion};
pub use model::{Chain, ChainJoint, Inertial, JointKind, MAX_ELEMENTS, urdf_pose};
#[cfg(feature = "tball")]
pub use shapes::{LinkGeometry, LinkShape, MAX_HULL_POINTS, MAX_MESH_BYTES, Unused};

/// Why a chain cannot be built or simulated: one line naming the link, joint or value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ChainError {
    /// The URDF cannot give a chain (a bad value, a loop, a missing inertial, ...).
    #[error("{message}")]
    Urdf {
        /// What is wrong, naming the link or joint.
        message: String,
    },
    /// The base or tool link is not in the URDF.
    #[error("the {role} link `{link}` is not in the URDF")]
    UnknownLink {
        /// `base` or `tool`.
        role: &'static str,
        /// The name asked for.
        link: String,
    },
    /// The tool link is not below the base link.
    #[error("the tool link `{tool}` is not below the base link `{base}`")]
    NotBelow {
        /// The tool link.
        tool: String,
        /// The base link.
        base: String,
    },
    /// Bad simulation settings.
    #[error("{message}")]
    Config {
        /// What is wrong.
        message: String,
    },
}
