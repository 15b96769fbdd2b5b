//! Observers of the learning loop for a run at a terminal: a progress bar
//! over the rollout budget and the Ctrl-C stop (the MCAP logging observer is
//! [`crate::log::LogObserver`]).

use std::io::IsTerminal;
use std::ops::ControlFlow;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use indicatif::{ProgressBar, ProgressStyle};
use motorskill_estimators::learn::{IterationInfo, Observer};

/// Set by the Ctrl-C handler; the learning loop stops at the next update.
pub fn interrupt_flag() -> Arc<AtomicBool> {
    static FLAG: std::sync::OnceLock<Arc<AtomicBool>> = std::sync::OnceLock::new();
    FLAG.get_or_init(|| {
        let flag = Arc::new(AtomicBool::new(false));
        let f = Arc::clone(&flag);
        // If a handler cannot be installed (e.g. one exists), Ctrl-C keeps its
        // default behaviour; the log is still finished by its Drop on unwind.
        let _ = ctrlc::set_handler(move || f.store(true, Ordering::SeqCst));
        flag
    })
    .clone()
}

/// Stops the run when Ctrl-C was pressed.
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
