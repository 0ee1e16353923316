//! Training progress as `GET /train/{id}` shows it: the current phase, a `done` that never
//! goes back within its count nor past `total`, and an ETA only once the observed rate
//! means something.

use serde::{Deserialize, Serialize};
use std::time::{Duration, Instant};

/// `done` of `total`, never more: the one place progress keeps `done <= total` (stored
/// rows of other replicas, the core's reports and the holdout's all come through it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(from = "CountFields")]
pub struct Count {
    done: u64,
    total: u64,
}

/// A [`Count`] as stored, before its check.
#[derive(Deserialize)]
struct CountFields {
    done: u64,
    total: u64,
}

impl From<CountFields> for Count {
    fn from(stored: CountFields) -> Count {
        Count::new(stored.done, stored.total)
    }
}

impl Count {
    pub fn new(done: u64, total: u64) -> Count {
        Count {
            done: done.min(total),
            total,
        }
    }

    /// `done` of a total announced as `total`, raised to `done` when below it: a count
    /// whose work is re-estimated as it goes (the core's validation) keeps what is done.
    pub fn raised(done: u64, total: u64) -> Count {
        Count {
            done,
            total: total.max(done),
        }
    }

    /// All of the count done: its work is over.
    pub fn completed(self) -> Count {
        Count::new(self.total, self.total)
    }

    pub fn done(&self) -> u64 {
        self.done
    }

    pub fn total(&self) -> u64 {
        self.total
    }
}

/// A job's progress as shown, and as its row stores it (the same JSON fields as the
/// rows of the builds before this type: `phase`, `epoch`, `done`, `total`, `eta_s`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JobProgress {
    pub phase: String,
    pub epoch: Option<u32>,
    #[serde(flatten)]
    pub count: Count,
    /// Seconds left, once the observed rate says.
    pub eta_s: Option<f64>,
}

impl JobProgress {
    pub fn new(phase: &str, epoch: Option<u32>, count: Count, eta_s: Option<f64>) -> JobProgress {
        JobProgress {
            phase: phase.to_owned(),
            epoch,
            count,
            eta_s,
        }
    }
}

/// What a report's count counts. Each has its own figures and its own rate: training's
/// TSP calls are not comparable with the holdout's routes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Counting {
    Training,
    Holdout,
}

/// An ETA needs this share of the count's work observed...
const ETA_MIN_FRACTION: f64 = 0.03;
/// ...over at least this long: the first calls of a run say little about the rest.
const ETA_MIN_ELAPSED: Duration = Duration::from_secs(3);

/// Turns raw reports into shown progress.
#[derive(Debug, Default)]
pub struct Meter {
    counting: Option<Counting>,
    /// When the count's work was first announced (a total above 0) and how much was done then.
    start: Option<(Instant, u64)>,
    /// What was shown last.
    count: Count,
}

/// One raw report: a phase, and its place in a count (`None`: a phase that counts nothing).
#[derive(Debug, Clone, PartialEq)]
pub struct Report<'a> {
    pub phase: &'a str,
    pub epoch: Option<u32>,
    pub counting: Option<Counting>,
    pub count: Count,
}

impl Meter {
    /// The progress to show for `report` at `now`. A phase that counts nothing shows the last
    /// count's figures (the work finished so far); a new count starts from its own.
    pub fn show(&mut self, report: &Report<'_>, now: Instant) -> JobProgress {
        let Some(counting) = report.counting else {
            return JobProgress::new(report.phase, None, self.count, None);
        };
        if self.counting != Some(counting) {
            *self = Meter {
                counting: Some(counting),
                ..Meter::default()
            };
        }
        // The core may re-announce a larger total as it learns more (validation); a total
        // shrinking below what was shown never moves done back (the total keeps it).
        let done = self.count.done.max(report.count.done);
        self.count = Count::raised(done, report.count.total);
        if self.start.is_none() && self.count.total > 0 {
            self.start = Some((now, self.count.done));
        }
        JobProgress::new(report.phase, report.epoch, self.count, self.eta_s(now))
    }

    /// Seconds left at the rate observed since the count's work was announced.
    fn eta_s(&self, now: Instant) -> Option<f64> {
        let (since, done_then) = self.start?;
        let elapsed = now.saturating_duration_since(since);
        let Count { done, total } = self.count;
        let observed = done.saturating_sub(done_then);
        let enough = elapsed >= ETA_MIN_ELAPSED
            && observed > 0
            && observed as f64 >= ETA_MIN_FRACTION * total as f64;
        enough.then(|| elapsed.as_secs_f64() / observed as f64 * (total - done) as f64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn training(done: u64, total: u64) -> Report<'static> {
        Report {
            phase: "training D: stage 1",
            epoch: Some(0),
            counting: Some(Counting::Training),
            count: Count::new(done, total),
        }
    }

    #[test]
    fn a_count_never_has_more_done_than_total() {
        let count = Count::new(12, 10);
        assert_eq!((count.done(), count.total()), (10, 10));
        let count = Count::new(3, 10);
        assert_eq!((count.done(), count.total()), (3, 10));
    }

    #[test]
    fn done_never_passes_total_nor_goes_back() {
        let mut meter = Meter::default();
        let t = Instant::now();
        let shown = meter.show(&training(12, 10), t);
        assert_eq!((shown.count.done(), shown.count.total()), (10, 10));
        // A larger total re-announced: done continues from where it was.
        let shown = meter.show(&training(11, 20), t);
        assert_eq!((shown.count.done(), shown.count.total()), (11, 20));
        // A report with less done (or a total shrinking below it) does not move done back.
        let shown = meter.show(&training(5, 8), t);
        assert_eq!((shown.count.done(), shown.count.total()), (11, 11));
    }

    #[test]
    fn the_eta_waits_for_enough_work_and_time_then_follows_the_rate() {
        let mut meter = Meter::default();
        let t0 = Instant::now();
        assert_eq!(meter.show(&training(1, 1000), t0).eta_s, None);
        // 2% of the work in 10 s: too little work to say.
        let at = |s: u64| t0 + Duration::from_secs(s);
        assert_eq!(meter.show(&training(21, 1000), at(10)).eta_s, None);
        // 10% in 1 s (a fast start): too little time to say.
        let mut fast = Meter::default();
        fast.show(&training(1, 1000), t0);
        let early = fast.show(&training(101, 1000), t0 + Duration::from_secs(1));
        assert_eq!(early.eta_s, None);
        // 100 calls in the 20 s since the first report: 5 calls per second, 899 left.
        let eta = meter.show(&training(101, 1000), at(20)).eta_s.unwrap();
        assert!((eta - 179.8).abs() < 1e-9, "{eta}");
    }

    #[test]
    fn each_count_has_its_own_figures_and_uncounted_phases_keep_the_last() {
        let mut meter = Meter::default();
        let t = Instant::now();
        meter.show(&training(10, 10), t);
        let holdout = Report {
            phase: "evaluating holdout",
            epoch: None,
            counting: Some(Counting::Holdout),
            count: Count::new(0, 4),
        };
        let shown = meter.show(&holdout, t + Duration::from_secs(60));
        assert_eq!(
            (shown.count.done(), shown.count.total(), shown.eta_s),
            (0, 4, None)
        );
        let storing = Report {
            phase: "storing model",
            epoch: Some(3),
            counting: None,
            count: Count::default(),
        };
        let shown = meter.show(
            &Report {
                count: Count::new(4, 4),
                ..holdout
            },
            t,
        );
        assert_eq!(shown.count.done(), 4);
        let shown = meter.show(&storing, t);
        assert_eq!(
            (
                shown.phase.as_str(),
                shown.epoch,
                shown.count.done(),
                shown.count.total()
            ),
            ("storing model", None, 4, 4)
        );
    }

    #[test]
    fn a_stored_job_progress_reads_and_writes_the_same_bytes() {
        // A row as the builds before this type wrote it, and the initial one.
        let stored =
            r#"{"phase":"training DLA3: stage 1","epoch":2,"done":7,"total":40,"eta_s":12.5}"#;
        let progress: JobProgress = serde_json::from_str(stored).unwrap();
        assert_eq!(progress.count, Count::new(7, 40));
        assert_eq!(serde_json::to_string(&progress).unwrap(), stored);
        let initial = crate::service::store::INITIAL_PROGRESS;
        let progress: JobProgress = serde_json::from_str(initial).unwrap();
        assert_eq!(serde_json::to_string(&progress).unwrap(), initial);
        // A row that breaks done <= total (another build's) reads clamped.
        let over = r#"{"phase":"x","epoch":null,"done":9,"total":4,"eta_s":null}"#;
        let progress: JobProgress = serde_json::from_str(over).unwrap();
        assert_eq!(progress.count, Count::new(4, 4));
    }
}
