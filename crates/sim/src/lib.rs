//! Tasks for motorskill: the 1-DOF benchmarks of Section 5.1 (reach, Eq. 51;
//! via point, Eq. 52) with their exact optimum, as tasks of the learning loop
//! ([`motorskill_estimators::learn`]), the noise-free analyses behind
//! BENCHMARKS.md §1, and (cargo feature `tball`, on by default) the simulated
//! 7-DOF T-ball arm of Section 5.2 in rapier.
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

#![warn(missing_docs)]

pub mod accuracy;
pub mod benchmark;
pub mod benchmark_task;
pub mod chain;
pub mod conditioning;
pub mod results;
pub mod skill_task;
#[cfg(feature = "tball")]
pub mod tball;
#[cfg(feature = "tball")]
pub mod tball_task;
pub mod tuned;

pub use benchmark_task::BenchmarkTask;
