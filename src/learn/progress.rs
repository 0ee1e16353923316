//! Training progress: each station reports its own TSP calls ([`StationProgress`]);
//! [`Totals`] adds the stations up for a caller that trains several (a progress bar, a
//! service job).

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::sync::{Mutex, PoisonError};

/// Which part of training a progress report is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    /// The stage-1 perceptron.
    Stage1,
    /// Predicting the zone orders stage 2 trains on.
    ZoneOrders,
    /// Choosing both stages' settings on the validation part.
    Validation,
    /// The stage-2 perceptron.
    Stage2,
}

impl Phase {
    /// Its name in words, as progress reports show it: `stage 1`, `zone orders`,
    /// `validation`, `stage 2`.
    pub fn label(self) -> &'static str {
        match self {
            Phase::Stage1 => "stage 1",
            Phase::ZoneOrders => "zone orders",
            Phase::Validation => "validation",
            Phase::Stage2 => "stage 2",
        }
    }
}

/// One progress report of one station: `done` of `total` TSP calls of its training.
#[derive(Debug, Clone, PartialEq)]
pub struct StationProgress<'a> {
    pub station: &'a str,
    pub phase: Phase,
    /// Epoch within the phase, from 0.
    pub epoch: usize,
    pub done: usize,
    /// Re-announced as validation chooses settings; never below `done`.
    pub total: usize,
    /// Mistakes (updates) so far in this epoch.
    pub mistakes: usize,
}

/// Receives progress reports (e.g. a progress bar, or an HTTP job's status).
pub trait Progress {
    fn report(&self, progress: &StationProgress<'_>);
}

/// Ignores progress.
pub struct NoProgress;

impl Progress for NoProgress {
    fn report(&self, _: &StationProgress<'_>) {}
}

impl<F: Fn(&StationProgress<'_>)> Progress for F {
    fn report(&self, progress: &StationProgress<'_>) {
        self(progress)
    }
}

/// The sum over stations trained one after another or in parallel: each station counts
/// with its latest report, or with its planned calls until it reports. So `done` never
/// exceeds `total`, and `total` moves only when a station re-announces its own.
#[derive(Debug)]
pub struct Totals {
    stations: Mutex<BTreeMap<String, (usize, usize)>>,
}

impl Totals {
    /// Stations by code with their planned calls ([`super::TrainOptions::planned_calls`]).
    pub fn new(planned: impl IntoIterator<Item = (String, usize)>) -> Self {
        let stations = planned
            .into_iter()
            .map(|(code, total)| (code, (0, total)))
            .collect();
        Totals {
            stations: Mutex::new(stations),
        }
    }

    /// Takes a station's report; returns `(done, total)` over all stations.
    pub fn update(&self, progress: &StationProgress<'_>) -> (usize, usize) {
        let mut stations = self.stations.lock().unwrap_or_else(PoisonError::into_inner);
        stations.insert(
            progress.station.to_owned(),
            (progress.done, progress.total.max(progress.done)),
        );
        add_up(&stations)
    }

    /// `(done, total)` over all stations now.
    pub fn sum(&self) -> (usize, usize) {
        add_up(&self.stations.lock().unwrap_or_else(PoisonError::into_inner))
    }
}

fn add_up(stations: &BTreeMap<String, (usize, usize)>) -> (usize, usize) {
    stations
        .values()
        .fold((0, 0), |(d, t), &(done, total)| (d + done, t + total))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The words the service has always shown: the serde name with `_` as a space and a
    /// space before a digit (`stage1` -> `stage 1`).
    #[test]
    fn a_phase_label_is_its_serde_name_in_words() {
        for phase in [
            Phase::Stage1,
            Phase::ZoneOrders,
            Phase::Validation,
            Phase::Stage2,
        ] {
            let name = serde_json::to_value(phase).unwrap();
            let mut words = String::new();
            let mut previous = ' ';
            for c in name.as_str().unwrap().chars() {
                if c.is_ascii_digit() && previous.is_ascii_alphabetic() {
                    words.push(' ');
                }
                words.push(if c == '_' { ' ' } else { c });
                previous = c;
            }
            assert_eq!(phase.label(), words);
        }
    }

    fn report(station: &str, done: usize, total: usize) -> StationProgress<'_> {
        StationProgress {
            station,
            phase: Phase::Stage1,
            epoch: 0,
            done,
            total,
            mistakes: 0,
        }
    }

    #[test]
    fn totals_add_the_stations_latest_reports_to_the_others_plans() {
        let totals = Totals::new([("A".to_owned(), 10), ("B".to_owned(), 20)]);
        assert_eq!(totals.sum(), (0, 30));
        assert_eq!(totals.update(&report("B", 5, 25)), (5, 35));
        assert_eq!(totals.update(&report("A", 10, 10)), (15, 35));
        assert_eq!(totals.update(&report("B", 25, 25)), (35, 35));
    }
}
