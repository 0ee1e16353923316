//! Showing running work's progress: live in memory at once, and in the store, throttled,
//! for the other replicas. One [`Reporter`] for a job's planning and for a station's task,
//! generic over the claim whose row it writes.

use super::context::{Context, LiveWork};
use super::error::JobError;
use super::progress::{JobProgress, Meter, Report};
use crate::service::store::{JobClaim, StoreError, TaskClaim};
use crate::service::sync::lock;
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// Progress is written to the store at most this often within a phase (it is always live
/// in memory, and a new phase is written at once): what other replicas show.
const PERSIST_EVERY: Duration = Duration::from_secs(1);

/// A claim whose row holds its work's progress.
pub(super) trait Claimed {
    /// Writes the progress; false when the claim is gone.
    fn write_progress(&self, context: &Context, json: &str) -> Result<bool, StoreError>;
    /// The work, for the log.
    fn describe(&self) -> String;
    fn job_id(&self) -> &str;
}

impl Claimed for JobClaim {
    fn write_progress(&self, context: &Context, json: &str) -> Result<bool, StoreError> {
        let write = context.store.update_job_progress(self, json);
        context.runtime.block_on(write)
    }

    fn describe(&self) -> String {
        format!("job {}", self.job_id)
    }

    fn job_id(&self) -> &str {
        &self.job_id
    }
}

impl Claimed for TaskClaim {
    fn write_progress(&self, context: &Context, json: &str) -> Result<bool, StoreError> {
        let write = context.store.update_task_progress(self, json);
        context.runtime.block_on(write)
    }

    fn describe(&self) -> String {
        format!("job {} station {}", self.job_id, self.station)
    }

    fn job_id(&self) -> &str {
        &self.job_id
    }
}

/// Shows claimed work's progress, live and in the store: at once on a new phase,
/// throttled within one.
pub(super) struct Reporter<'a, C> {
    pub(super) context: &'a Context,
    pub(super) claim: &'a C,
    pub(super) live: &'a LiveWork,
    meter: Mutex<Meter>,
    throttle: Throttle,
}

impl<'a, C: Claimed> Reporter<'a, C> {
    pub(super) fn new(context: &'a Context, claim: &'a C, live: &'a LiveWork) -> Self {
        Reporter {
            context,
            claim,
            live,
            meter: Mutex::default(),
            throttle: Throttle::default(),
        }
    }

    /// The progress to show for a raw report: its count's figures and ETA.
    pub(super) fn show(&self, report: &Report<'_>) -> JobProgress {
        lock(&self.meter).show(report, Instant::now())
    }

    /// Writes progress for other replicas to show when it is due (at once on a new
    /// phase, then at most every [`PERSIST_EVERY`]); a refused write means the claim is
    /// gone.
    pub(super) fn persist(&self, phase: &str, json: impl FnOnce() -> Result<String, JobError>) {
        if !self.throttle.due(phase) || self.live.is_lost() {
            return;
        }
        let json = match json() {
            Ok(json) => json,
            Err(err) => {
                // Nothing is written rather than an empty row: the next report tries again.
                tracing::warn!(job_id = %self.claim.job_id(), work = %self.claim.describe(), error = %err.message(), "could not serialise progress");
                return;
            }
        };
        match self.claim.write_progress(self.context, &json) {
            Ok(true) => {}
            Ok(false) => self.live.lose(&self.claim.describe()),
            Err(err) => {
                tracing::warn!(job_id = %self.claim.job_id(), work = %self.claim.describe(), error = %err, "could not persist progress")
            }
        }
    }
}

/// Whether a phase's progress is due to be written: at once on a new phase, then at most
/// every [`PERSIST_EVERY`].
#[derive(Default)]
struct Throttle(Mutex<Option<(Instant, String)>>);

impl Throttle {
    fn due(&self, phase: &str) -> bool {
        let mut last = lock(&self.0);
        let due = last
            .as_ref()
            .is_none_or(|(at, written)| written != phase || at.elapsed() >= PERSIST_EVERY);
        if due {
            *last = Some((Instant::now(), phase.to_owned()));
        }
        due
    }
}
