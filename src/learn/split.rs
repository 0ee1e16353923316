//! The evaluation protocol's train/test split, defined once for every command.
//!
//! Per station, the routes with stops are put in chronological order, (date, departure
//! time, route id), so that ties and missing times still give one order. `chronological:F`
//! trains on the first `max(1, floor(F * N))` of them and tests on the rest; `random:F:SEED`
//! draws `floor(F * N_l)` training routes from each (station, label) group with a seeded
//! RNG (stratified, like the paper's random split). Every training route feeds the counts;
//! which test routes are scored (those with travel times) is the scorer's business.

use crate::domain::{Date, HistoricalRoute, Quality};
use crate::rng::{derive_seed, seeded, station_seed};
use rand::seq::SliceRandom;
use std::collections::BTreeMap;
use std::fmt;
use std::str::FromStr;
use thiserror::Error;

/// How routes are split into training and test parts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SplitSpec {
    /// The first `train_fraction` of each station's routes in time.
    Chronological { train_fraction: f64 },
    /// A seeded random `train_fraction` of each station's routes of each label.
    Random { train_fraction: f64, seed: u64 },
}

#[derive(Debug, Error, PartialEq)]
pub enum SplitError {
    #[error("split `{spec}`: expected `chronological:F` or `random:F:SEED` (e.g. `chronological:0.8`, `random:0.8:42`)")]
    Shape { spec: String },
    #[error("split `{spec}`: unknown kind `{kind}` (expected `chronological` or `random`)")]
    Kind { spec: String, kind: String },
    #[error("split `{spec}`: training fraction `{value}` is not a number in (0, 1]")]
    Fraction { spec: String, value: String },
    #[error("split `{spec}`: seed `{value}` is not a non-negative integer")]
    Seed { spec: String, value: String },
}

impl SplitSpec {
    pub fn train_fraction(&self) -> f64 {
        match *self {
            SplitSpec::Chronological { train_fraction } => train_fraction,
            SplitSpec::Random { train_fraction, .. } => train_fraction,
        }
    }
}

impl FromStr for SplitSpec {
    type Err = SplitError;

    fn from_str(spec: &str) -> Result<Self, SplitError> {
        let parts: Vec<&str> = spec.trim().split(':').collect();
        let fraction = |value: &str| {
            value
                .parse::<f64>()
                .ok()
                .filter(|f| *f > 0.0 && *f <= 1.0)
                .ok_or_else(|| SplitError::Fraction {
                    spec: spec.to_owned(),
                    value: value.to_owned(),
                })
        };
        match parts.as_slice() {
            ["chronological", f] => Ok(SplitSpec::Chronological {
                train_fraction: fraction(f)?,
            }),
            ["random", f, seed] => Ok(SplitSpec::Random {
                train_fraction: fraction(f)?,
                seed: seed.parse().map_err(|_| SplitError::Seed {
                    spec: spec.to_owned(),
                    value: (*seed).to_owned(),
                })?,
            }),
            [kind, ..] if !matches!(*kind, "chronological" | "random") => Err(SplitError::Kind {
                spec: spec.to_owned(),
                kind: (*kind).to_owned(),
            }),
            _ => Err(SplitError::Shape {
                spec: spec.to_owned(),
            }),
        }
    }
}

impl fmt::Display for SplitSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SplitSpec::Chronological { train_fraction } => {
                write!(f, "chronological:{train_fraction}")
            }
            SplitSpec::Random {
                train_fraction,
                seed,
            } => write!(f, "random:{train_fraction}:{seed}"),
        }
    }
}

/// The two parts, each in (station, chronological) order.
#[derive(Debug, Clone, Default)]
pub struct Split {
    pub train: Vec<HistoricalRoute>,
    pub test: Vec<HistoricalRoute>,
}

/// The order routes are split in: (date, departure time, route id); missing first.
pub fn chronological_key(route: &HistoricalRoute) -> (Option<Date>, Option<i64>, &str) {
    let i = route.instance();
    (i.date(), i.departure_unix(), i.route_id())
}

/// A station's routes cut in time: the chronologically last `fraction` (by
/// [`chronological_key`]) is held out, the rest comes first; the first part has
/// `floor((1 - fraction) * n)` routes and may be empty. Training's validation (and the call
/// count planned for it) cuts each station's training routes this way. The service's
/// holdout and `--split chronological:F` do not: they use [`split_routes`], which rounds
/// the training part `F * n` down instead and keeps at least one route to train on.
pub fn chronological_cut<'r>(
    routes: &[&'r HistoricalRoute],
    fraction: f64,
) -> (Vec<&'r HistoricalRoute>, Vec<&'r HistoricalRoute>) {
    let mut sorted = routes.to_vec();
    sorted.sort_by(|a, b| chronological_key(a).cmp(&chronological_key(b)));
    let n = sorted.len();
    let cut = ((1.0 - fraction.clamp(0.0, 1.0)) * n as f64).floor() as usize;
    let held = sorted.split_off(cut.min(n));
    (sorted, held)
}

/// Splits routes per station; routes without stops are in neither part. The random
/// split's generator for a station is seeded from its code, so a station's split does not
/// depend on which other stations are in the data.
pub fn split_routes(routes: Vec<HistoricalRoute>, spec: &SplitSpec) -> Split {
    let mut by_station: BTreeMap<String, Vec<HistoricalRoute>> = BTreeMap::new();
    for route in routes.into_iter().filter(|r| !r.instance().is_empty()) {
        by_station
            .entry(route.instance().station().code().to_owned())
            .or_default()
            .push(route);
    }
    let mut split = Split::default();
    for (code, mut routes) in by_station {
        routes.sort_by(|a, b| chronological_key(a).cmp(&chronological_key(b)));
        let in_training = match *spec {
            SplitSpec::Chronological { train_fraction } => {
                // A station with routes keeps at least one to train on, so a tiny station
                // is never dropped from the model (it only goes untested).
                let cut = training_count(routes.len(), train_fraction).max(1);
                (0..routes.len()).map(|i| i < cut).collect()
            }
            SplitSpec::Random {
                train_fraction,
                seed,
            } => stratified(&routes, train_fraction, station_seed(seed, &code)),
        };
        for (route, train) in routes.into_iter().zip(in_training) {
            if train {
                split.train.push(route);
            } else {
                split.test.push(route);
            }
        }
    }
    split
}

/// `floor(fraction * n)`, robust to the float product landing just below an integer.
fn training_count(n: usize, fraction: f64) -> usize {
    ((n as f64 * fraction + 1e-9).floor() as usize).min(n)
}

/// Which of a station's (chronologically ordered) routes train, drawn per label.
fn stratified(routes: &[HistoricalRoute], fraction: f64, seed: u64) -> Vec<bool> {
    let mut by_label: BTreeMap<Option<Quality>, Vec<usize>> = BTreeMap::new();
    for (i, route) in routes.iter().enumerate() {
        by_label.entry(route.label()).or_default().push(i);
    }
    let mut train = vec![false; routes.len()];
    for (group, mut members) in by_label.into_values().enumerate() {
        members.shuffle(&mut seeded(derive_seed(seed, group as u64)));
        let cut = training_count(members.len(), fraction);
        for &i in &members[..cut] {
            train[i] = true;
        }
    }
    train
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::data::synth::{Synth, SynthConfig};

    fn routes() -> Vec<HistoricalRoute> {
        let config = SynthConfig {
            stations: 2,
            routes_per_station: 23,
            min_stops: 5,
            max_stops: 12,
            mean_stops: 8.0,
            sd_stops: 2.0,
            seed: 3,
            ..SynthConfig::default()
        };
        Synth::new(config).unwrap().historical_routes().unwrap()
    }

    fn ids(routes: &[HistoricalRoute]) -> Vec<&str> {
        routes.iter().map(|r| r.instance().route_id()).collect()
    }

    #[test]
    fn parses_specs_and_names_what_is_wrong() {
        assert_eq!(
            "chronological:0.8".parse(),
            Ok(SplitSpec::Chronological {
                train_fraction: 0.8
            })
        );
        assert_eq!(
            "random:0.8:42".parse(),
            Ok(SplitSpec::Random {
                train_fraction: 0.8,
                seed: 42
            })
        );
        let spec: SplitSpec = "random:0.5:7".parse().unwrap();
        assert_eq!(spec.to_string().parse(), Ok(spec));
        let err = |s: &str| s.parse::<SplitSpec>().unwrap_err();
        assert!(matches!(err("chrono:0.8"), SplitError::Kind { kind, .. } if kind == "chrono"));
        assert!(
            matches!(err("chronological:1.5"), SplitError::Fraction { value, .. } if value == "1.5")
        );
        assert!(matches!(
            err("chronological:0"),
            SplitError::Fraction { .. }
        ));
        assert!(matches!(err("random:0.8:-1"), SplitError::Seed { value, .. } if value == "-1"));
        assert!(matches!(err("random:0.8"), SplitError::Shape { .. }));
        assert!(err("random:0.8").to_string().contains("random:F:SEED"));
    }

    #[test]
    fn chronological_trains_on_the_first_floor_of_each_station() {
        let mut all = routes();
        // Same date for two routes: the departure time, then the id break the tie.
        let mut instance = all[1].instance().clone();
        instance.set_schedule(all[0].instance().date(), Some(0));
        all[1] = all[1].clone().with_instance(instance).unwrap();
        all.reverse();
        let split = split_routes(
            all.clone(),
            &SplitSpec::Chronological {
                train_fraction: 0.8,
            },
        );
        // 23 routes per station: floor(18.4) = 18 train, 5 test.
        assert_eq!((split.train.len(), split.test.len()), (36, 10));
        for station in ["DSY1", "DSY2"] {
            let mut mine: Vec<HistoricalRoute> = all
                .iter()
                .filter(|r| r.instance().station().code() == station)
                .cloned()
                .collect();
            mine.sort_by(|a, b| chronological_key(a).cmp(&chronological_key(b)));
            let train: Vec<&HistoricalRoute> = split
                .train
                .iter()
                .filter(|r| r.instance().station().code() == station)
                .collect();
            assert_eq!(
                ids(&mine[..18]),
                train
                    .iter()
                    .map(|r| r.instance().route_id())
                    .collect::<Vec<_>>()
            );
            let last_train = chronological_key(train[17]);
            assert!(split
                .test
                .iter()
                .filter(|r| r.instance().station().code() == station)
                .all(|r| chronological_key(r) > last_train));
        }
        assert_eq!(training_count(10, 0.8), 8);
        assert_eq!(training_count(5, 0.8), 4);
        assert_eq!(training_count(3, 1.0), 3);
    }

    #[test]
    fn random_split_is_stratified_and_deterministic() {
        let spec = SplitSpec::Random {
            train_fraction: 0.8,
            seed: 42,
        };
        let a = split_routes(routes(), &spec);
        let mut shuffled = routes();
        shuffled.reverse();
        let b = split_routes(shuffled, &spec);
        assert_eq!(ids(&a.train), ids(&b.train));
        assert_eq!(ids(&a.test), ids(&b.test));
        let other = split_routes(
            routes(),
            &SplitSpec::Random {
                train_fraction: 0.8,
                seed: 43,
            },
        );
        assert_ne!(ids(&a.test), ids(&other.test));
        // Per (station, label): floor(0.8 n) training routes.
        let all = routes();
        for station in ["DSY1", "DSY2"] {
            for label in Quality::ALL {
                let count = |rs: &[HistoricalRoute]| {
                    rs.iter()
                        .filter(|r| {
                            r.instance().station().code() == station && r.label() == Some(label)
                        })
                        .count()
                };
                assert_eq!(count(&a.train), training_count(count(&all), 0.8));
                assert_eq!(count(&a.train) + count(&a.test), count(&all));
            }
        }
    }
}
