//! Tasks for motorskill: the 1-DOF benchmarks of Section 5.1 (reach, Eq. 51;
//! via point, Eq. 52) with their exact optimum, the learning loop of Table 1,
//! and the simulated 7-DOF T-ball arm of Section 5.2.
//!
//! # Example
//! ```
//! use motorskill_sim::benchmark::{Benchmark, PolicyKind, TaskKind};
//!
//! let bench = Benchmark::new(PolicyKind::Dmp, TaskKind::Reach).unwrap();
//! let opt = bench.optimum().unwrap();
//! assert!(opt.j_star > opt.j0);
//! assert!(bench.gap(opt.j_star, &opt).abs() < 1e-12);
//! ```

pub mod accuracy;
pub mod benchmark;
pub mod conditioning;
pub mod learn;
pub mod tball;
pub mod tball_task;
