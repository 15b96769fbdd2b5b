//! Observers of the learning loop: a progress bar over the rollout budget
//! (on a terminal only), the stop on SIGINT, SIGTERM or SIGHUP
//! ([`motorskill_io::signals`]) and the stop of a diverging run (the MCAP logging
//! observer is [`motorskill_log::LogObserver`]).

use std::io::IsTerminal;
use std::ops::ControlFlow;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use indicatif::{ProgressBar, ProgressStyle};
use motorskill_estimators::learn::{IterationInfo, Observer};

/// Set by the first SIGINT, SIGTERM or SIGHUP; the learning loop stops at
/// the next update. Asking for it switches the process to the graceful mode
/// of [`motorskill_io::signals`] (a second signal still exits at once).
pub fn interrupt_flag() -> Arc<AtomicBool> {
    motorskill_io::signals::graceful();
    motorskill_io::signals::interrupt_flag()
}

/// Stops the run when a signal was received ([`interrupt_flag`]).
pub struct InterruptObserver(pub Arc<AtomicBool>);

impl Observer for InterruptObserver {
    fn observe(&mut self, _info: &IterationInfo<'_>) -> ControlFlow<()> {
        if self.0.load(Ordering::SeqCst) {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    }
}

/// A progress bar over the rollout budget, drawn only on a terminal.
pub struct ProgressObserver {
    bar: ProgressBar,
}

impl ProgressObserver {
    /// A bar for `budget` rollouts; hidden unless stderr is a terminal.
    pub fn new(budget: u64, label: &str) -> Self {
        let bar = if std::io::stderr().is_terminal() {
            ProgressBar::new(budget)
        } else {
            ProgressBar::hidden()
        };
        bar.set_style(
            ProgressStyle::with_template(
                "{prefix} [{bar:30}] {pos}/{len} rollouts {msg} ({elapsed}, eta {eta})",
            )
            .expect("valid template")
            .progress_chars("=> "),
        );
        bar.set_prefix(label.to_string());
        Self { bar }
    }

    /// Finishes and clears the bar.
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

impl Observer for ProgressObserver {
    fn observe(&mut self, info: &IterationInfo<'_>) -> ControlFlow<()> {
        self.bar.set_position(info.rollouts);
        match info.gap {
            Some(g) => self.bar.set_message(format!("gap {g:.3e}")),
            None => self
                .bar
                .set_message(format!("J {:.4}", info.noise_free_return)),
        }
        ControlFlow::Continue(())
    }
}

/// Why [`DivergenceObserver`] stopped a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Divergence {
    /// The update at which it stopped.
    pub iteration: u64,
    /// Rollouts used by then.
    pub rollouts: u64,
    /// The gap then (where known).
    pub gap: Option<f64>,
    /// The noise-free return then.
    pub noise_free_return: f64,
}

/// Stops a run whose gap exceeds `max_gap` (compare's rule,
/// [`motorskill_sim::results::DIVERGED_GAP`]), whose return is not finite or whose
/// parameters leave `[-max_theta, max_theta]`.
pub struct DivergenceObserver {
    /// Largest gap of a run that has not diverged.
    pub max_gap: f64,
    /// Largest |θ_i|.
    pub max_theta: f64,
    /// Set when the run was stopped.
    pub diverged: Option<Divergence>,
}

impl DivergenceObserver {
    /// With compare's gap rule and [`motorskill_io::limits::MAX_THETA`].
    pub fn new() -> Self {
        Self {
            max_gap: motorskill_sim::results::DIVERGED_GAP,
            max_theta: motorskill_io::limits::MAX_THETA,
            diverged: None,
        }
    }
}

impl Default for DivergenceObserver {
    fn default() -> Self {
        Self::new()
    }
}

impl Observer for DivergenceObserver {
    fn observe(&mut self, info: &IterationInfo<'_>) -> ControlFlow<()> {
        let bad_gap = info.gap.is_some_and(|g| g.is_nan() || g > self.max_gap);
        let bad_theta = info
            .theta
            .iter()
            .any(|t| t.is_nan() || t.abs() > self.max_theta);
        if bad_gap || bad_theta || !info.noise_free_return.is_finite() {
            self.diverged = Some(Divergence {
                iteration: info.iteration,
                rollouts: info.rollouts,
                gap: info.gap,
                noise_free_return: info.noise_free_return,
            });
            return ControlFlow::Break(());
        }
        ControlFlow::Continue(())
    }
}
