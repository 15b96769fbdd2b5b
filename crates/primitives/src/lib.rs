//! Motor primitives as parameterised stochastic policies (Peters & Schaal 2008,
//! Section 1.2 and Appendix).
//!
//! Two representations of a 1-DOF movement plan are provided, both *linear-Gaussian
//! in θ* as `docs/definition.md` §1 requires: at every visited state the
//! mean desired acceleration is `μ_k = a_k + B_k θ`, and Gaussian exploration on
//! the acceleration (Eq. 10) yields the exact per-step score `ψ_k`.
//!
//! * [`dmp`]: dynamic movement primitives (Eqs. A.1–A.7), multi-DOF with one
//!   shared canonical system ([`dmp::MultiDmp`]).
//! * [`spline`]: six equal cubic Hermite segments tracked by a PD controller
//!   (Eq. 8 and Section 5.1).
//! * [`exploration`]: white or AR(1) exploration noise and its exact scores.
//! * [`rollout`]: runs a policy for one episode and records trajectory, scores
//!   and rewards.
//! * [`imitation`]: one-shot supervised fits to a demonstration (Section 5.2,
//!   footnote 12).
//!
//! # Example
//! ```
//! use motorskill_primitives::{LinearPolicy, dmp::DmpConfig, exploration::Exploration};
//! use motorskill_primitives::rollout::{Rollout, rollout};
//! use rand_chacha::ChaCha8Rng;
//!
//! let dmp = DmpConfig::default().build().unwrap();
//! let theta = vec![0.0; dmp.num_params()];
//! let mut out = Rollout::default();
//! let no_noise: Option<(&Exploration, &mut ChaCha8Rng)> = None;
//! rollout(&dmp, &theta, no_noise, dmp.num_steps(), |_, _, _, _| 0.0, &mut out).unwrap();
//! // θ = 0: the DMP approaches its goal g = 1 (within 0.3 % after 2 s).
//! assert!((out.q.last().unwrap() - 1.0).abs() < 3e-3);
//! ```

#![warn(missing_docs)]

pub mod dmp;
pub mod error;
pub mod exploration;
pub mod imitation;
mod linalg;
pub mod policy;
pub mod rollout;
pub mod spline;

pub use error::PrimitiveError;
pub use policy::LinearPolicy;
