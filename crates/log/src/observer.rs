//! [`LogObserver`]: an observer of the learning loop
//! ([`motorskill_estimators::learn::Observer`]) that writes an [`IterationRecord`]
//! and the rollout returns of every update to a [`RunLog`].

use std::collections::BTreeMap;
use std::ops::ControlFlow;

use motorskill_estimators::learn::{IterationInfo, Observer};

use super::error::LogError;
use super::records::IterationRecord;
use super::writer::RunLog;

/// Computes the named scalars of an iteration record.
type ExtrasFn<'a> = Box<dyn Fn(&IterationInfo<'_>) -> BTreeMap<String, f64> + 'a>;

/// Logs every update to an MCAP run log; remembers the first write error and
/// stops the run on it.
pub struct LogObserver<'a> {
    log: &'a mut RunLog,
    run: String,
    /// The first error, if any.
    pub error: Option<LogError>,
    extras: ExtrasFn<'a>,
}

impl<'a> LogObserver<'a> {
    /// Logs to `run` (topic prefix; "" for a single run).
    pub fn new(log: &'a mut RunLog, run: &str) -> Self {
        Self {
            log,
            run: run.to_string(),
            error: None,
            extras: Box::new(|_| BTreeMap::new()),
        }
    }

    /// Adds named scalars to every iteration record.
    pub fn with_extras(
        mut self,
        f: impl Fn(&IterationInfo<'_>) -> BTreeMap<String, f64> + 'a,
    ) -> Self {
        self.extras = Box::new(f);
        self
    }
}

impl Observer for LogObserver<'_> {
    fn observe(&mut self, info: &IterationInfo<'_>) -> ControlFlow<()> {
        let rec = IterationRecord {
            extras: (self.extras)(info),
            ..IterationRecord::from_info(info)
        };
        let result = self.log.log_iteration_in(&self.run, &rec).and_then(|()| {
            self.log
                .log_rollout_returns_in(&self.run, info.iteration, info.rollout_returns)
        });
        match result {
            Ok(()) => ControlFlow::Continue(()),
            Err(e) => {
                self.error = Some(e);
                ControlFlow::Break(())
            }
        }
    }
}
