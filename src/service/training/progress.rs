//! Training progress as `GET /train/{id}` shows it: the current phase, a `done` that never
//! goes back within its count nor past `total`, and an ETA only once the observed rate
//! means something.

use crate::service::dto::ProgressDto;
use std::time::{Duration, Instant};

/// What a report's `done`/`total` count. Each count has its own figures and its own rate:
/// training's TSP calls are not comparable with the holdout's routes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Count {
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
    count: Option<Count>,
    /// When the count's work was first announced (a total above 0) and how much was done then.
    start: Option<(Instant, u64)>,
    done: u64,
    total: u64,
}

/// One raw report: a phase, and its place in a count (`None`: a phase that counts nothing).
#[derive(Debug, Clone, PartialEq)]
pub struct Report<'a> {
    pub phase: &'a str,
    pub epoch: Option<u32>,
    pub count: Option<Count>,
    pub done: u64,
    pub total: u64,
}

impl Meter {
    /// The progress to show for `report` at `now`. A phase that counts nothing shows the last
    /// count's figures (the work finished so far); a new count starts from its own.
    pub fn show(&mut self, report: &Report<'_>, now: Instant) -> ProgressDto {
        let Some(count) = report.count else {
            return progress(report.phase, None, self.done, self.total, None);
        };
        if self.count != Some(count) {
            *self = Meter {
                count: Some(count),
                ..Meter::default()
            };
        }
        // The core may re-announce a larger total as it learns more (validation); a report
        // beyond its total, or a total shrinking below what was shown, never shows done > total
        // nor moves done back.
        self.done = self.done.max(report.done.min(report.total));
        self.total = report.total.max(self.done);
        if self.start.is_none() && self.total > 0 {
            self.start = Some((now, self.done));
        }
        progress(
            report.phase,
            report.epoch,
            self.done,
            self.total,
            self.eta_s(now),
        )
    }

    /// Seconds left at the rate observed since the count's work was announced.
    fn eta_s(&self, now: Instant) -> Option<f64> {
        let (since, done_then) = self.start?;
        let elapsed = now.saturating_duration_since(since);
        let observed = self.done.saturating_sub(done_then);
        let enough = elapsed >= ETA_MIN_ELAPSED
            && observed > 0
            && observed as f64 >= ETA_MIN_FRACTION * self.total as f64;
        enough.then(|| elapsed.as_secs_f64() / observed as f64 * (self.total - self.done) as f64)
    }
}

pub fn progress(
    phase: &str,
    epoch: Option<u32>,
    done: u64,
    total: u64,
    eta_s: Option<f64>,
) -> ProgressDto {
    ProgressDto {
        phase: phase.to_owned(),
        epoch,
        done,
        total,
        eta_s,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn training(done: u64, total: u64) -> Report<'static> {
        Report {
            phase: "training D: stage 1",
            epoch: Some(0),
            count: Some(Count::Training),
            done,
            total,
        }
    }

    #[test]
    fn done_never_passes_total_nor_goes_back() {
        let mut meter = Meter::default();
        let t = Instant::now();
        let shown = meter.show(&training(12, 10), t);
        assert_eq!((shown.done, shown.total), (10, 10));
        // A larger total re-announced: done continues from where it was.
        let shown = meter.show(&training(11, 20), t);
        assert_eq!((shown.done, shown.total), (11, 20));
        // A report with less done (or a total shrinking below it) does not move done back.
        let shown = meter.show(&training(5, 8), t);
        assert_eq!((shown.done, shown.total), (11, 11));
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
            count: Some(Count::Holdout),
            done: 0,
            total: 4,
        };
        let shown = meter.show(&holdout, t + Duration::from_secs(60));
        assert_eq!((shown.done, shown.total, shown.eta_s), (0, 4, None));
        let storing = Report {
            phase: "storing model",
            epoch: Some(3),
            count: None,
            done: 0,
            total: 0,
        };
        let shown = meter.show(&Report { done: 4, ..holdout }, t);
        assert_eq!(shown.done, 4);
        let shown = meter.show(&storing, t);
        assert_eq!(
            (shown.phase.as_str(), shown.epoch, shown.done, shown.total),
            ("storing model", None, 4, 4)
        );
    }
}
