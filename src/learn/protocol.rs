//! The evaluation protocol's vocabulary: method names (`sop/paper`, `travel_time`, ...),
//! the stage-2 weight rows and training-label sets of the paper's tables, and the
//! challenge score of one held-out route.

use super::instance::TravelTimes;
use super::model::driven_zone_cycle;
use super::router::StopMethod;
use super::stage1::ZoneMethod;
use super::stage2::{PAPER_PENALTIES, PAPER_PENALTIES_MILD};
use crate::domain::{HistoricalRoute, Quality, RouteZones, TravelMatrix, ZoneId};
use crate::score::{route_score, ZoneTimes};
use std::borrow::Cow;
use std::fmt;
use std::str::FromStr;
use thiserror::Error;

/// The stage-1 methods `evaluate` compares, by name.
pub const STAGE1_METHODS: [&str; 4] = ["distance", "markov", "markov_distance", "sop"];

/// The stage-2 weight rows: the paper's two hand-set rows and the learned one.
pub const WEIGHT_ROWS: [&str; 3] = ["mild", "paper", "sop"];

/// The stage-1 method of a name in [`STAGE1_METHODS`].
pub fn zone_method(name: &str) -> Option<ZoneMethod> {
    match name {
        "distance" => Some(ZoneMethod::Distance),
        "markov" => Some(ZoneMethod::Markov),
        "markov_distance" => Some(ZoneMethod::MarkovDistance),
        "sop" => Some(ZoneMethod::Sop),
        _ => None,
    }
}

/// The stage-2 method of a name in [`WEIGHT_ROWS`]: `mild` (2, 1, 1.5, 2, 1.5, 2, 2),
/// `paper` (2, 1, 2, 4, 2, 4, 6), `sop` (learned).
pub fn stop_method(name: &str) -> Option<StopMethod> {
    match name {
        "mild" => Some(StopMethod::Penalties(PAPER_PENALTIES_MILD)),
        "paper" => Some(StopMethod::Penalties(PAPER_PENALTIES)),
        "sop" => Some(StopMethod::Sop),
        _ => None,
    }
}

/// The name in [`WEIGHT_ROWS`] of a hand-weighted row (`mild`, `paper`), if it is one.
pub fn weight_row_name(weights: &[f64; 7]) -> Option<&'static str> {
    WEIGHT_ROWS
        .iter()
        .copied()
        .find(|name| stop_method(name) == Some(StopMethod::Penalties(*weights)))
}

/// A routing method by name: `travel_time`, or `<stage1>/<weights>` such as `sop/paper`
/// (see [`STAGE1_METHODS`] and [`WEIGHT_ROWS`]).
#[derive(Debug, Clone, PartialEq)]
pub struct MethodSpec {
    pub zones: ZoneMethod,
    pub stops: StopMethod,
    name: String,
}

#[derive(Debug, Error, PartialEq)]
#[error("method `{method}`: {reason} (expected `travel_time` or `<stage1>/<weights>` with stage1 one of {stage1:?} and weights one of {weights:?}, e.g. `sop/paper`)", stage1 = STAGE1_METHODS, weights = WEIGHT_ROWS)]
pub struct MethodError {
    pub method: String,
    pub reason: String,
}

/// The service's names of methods (`POST /route`'s `options.method`), each an alias of one
/// spelling: every zone method routes its stops with the station's learned stage-2 weights,
/// the product default's stop stage (see [`super::RouteOptions::default`]).
pub const METHOD_ALIASES: [(&str, &str); 5] = [
    ("sop", "sop/sop"),
    ("markov_distance", "markov_distance/sop"),
    ("markov", "markov/sop"),
    ("distance", "distance/sop"),
    ("travel_time", "travel_time"),
];

impl MethodSpec {
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The method an alias of [`METHOD_ALIASES`] stands for, named by the alias (the name
    /// the service echoes). The aliases are not spellings: `sop` alone stays refused where a
    /// `<stage1>/<weights>` spelling is asked for.
    pub fn alias(alias: &str) -> Option<MethodSpec> {
        let (_, spelling) = METHOD_ALIASES.iter().find(|(name, _)| *name == alias)?;
        // Every spelling in the table parses (a test checks): `None` is an unknown alias.
        let spec: MethodSpec = spelling.parse().ok()?;
        Some(MethodSpec {
            name: alias.to_owned(),
            ..spec
        })
    }
}

impl fmt::Display for MethodSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.name)
    }
}

impl FromStr for MethodSpec {
    type Err = MethodError;

    fn from_str(text: &str) -> Result<Self, MethodError> {
        let error = |reason: String| MethodError {
            method: text.to_owned(),
            reason,
        };
        if text == "travel_time" {
            return Ok(MethodSpec {
                zones: ZoneMethod::Distance,
                stops: StopMethod::TravelTime,
                name: text.to_owned(),
            });
        }
        let (stage1, weights) = text
            .split_once('/')
            .ok_or_else(|| error("no `/` between the stage-1 method and the weights".into()))?;
        let zones = zone_method(stage1)
            .ok_or_else(|| error(format!("unknown stage-1 method `{stage1}`")))?;
        let stops =
            stop_method(weights).ok_or_else(|| error(format!("unknown weights `{weights}`")))?;
        Ok(MethodSpec {
            zones,
            stops,
            name: text.to_owned(),
        })
    }
}

/// Which training routes' labels a model counts (the paper's High / High+Medium / all).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum TrainingLabels {
    High,
    HighMedium,
    All,
}

impl TrainingLabels {
    pub const ALL: [TrainingLabels; 3] = [
        TrainingLabels::High,
        TrainingLabels::HighMedium,
        TrainingLabels::All,
    ];

    /// Whether a route with this label trains (unlabelled routes only with `All`).
    pub fn admits(self, label: Option<Quality>) -> bool {
        match self {
            TrainingLabels::High => label == Some(Quality::High),
            TrainingLabels::HighMedium => {
                matches!(label, Some(Quality::High | Quality::Medium))
            }
            TrainingLabels::All => true,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            TrainingLabels::High => "High",
            TrainingLabels::HighMedium => "High+Medium",
            TrainingLabels::All => "all",
        }
    }
}

/// The zone score's inputs of a route on `matrix` (its nodes' zones, stops without one
/// assigned as routing assigns them).
pub(crate) fn route_zone_times(route: &HistoricalRoute, matrix: &TravelMatrix) -> ZoneTimes {
    ZoneTimes::of(RouteZones::of(route.instance()), matrix)
}

/// Scores proposals for one held-out route: on its travel matrix, or (built with
/// [`HeldOutRoute::or_estimated`]) on the great-circle estimate routing uses.
pub struct HeldOutRoute<'r> {
    pub route: &'r HistoricalRoute,
    matrix: Cow<'r, TravelMatrix>,
    zone_times: ZoneTimes,
    driven_zones: Vec<ZoneId>,
}

impl<'r> HeldOutRoute<'r> {
    /// `None` when the route has no travel matrix (it cannot be scored).
    pub fn new(route: &'r HistoricalRoute) -> Option<Self> {
        Some(Self::with_matrix(
            route,
            Cow::Borrowed(route.instance().travel()?),
        ))
    }

    /// A route without a travel matrix scored on great-circle times at `speed_mps` (the
    /// estimate the router plans such a route with), else as [`HeldOutRoute::new`]. Only
    /// for comparing methods on stations whose data has no matrices (drivers' orders alone):
    /// such scores are not comparable with scores on real travel times.
    pub fn or_estimated(route: &'r HistoricalRoute, speed_mps: f64) -> Option<Self> {
        let matrix = TravelTimes::matrix_or_estimate(route.instance(), speed_mps)?;
        Some(Self::with_matrix(route, matrix))
    }

    /// Whether the scores are on estimated times ([`HeldOutRoute::or_estimated`]).
    pub fn estimated(&self) -> bool {
        matches!(self.matrix, Cow::Owned(_))
    }

    fn with_matrix(route: &'r HistoricalRoute, matrix: Cow<'r, TravelMatrix>) -> Self {
        HeldOutRoute {
            route,
            zone_times: route_zone_times(route, &matrix),
            matrix,
            driven_zones: driven_zone_cycle(route),
        }
    }

    /// The stop score of a proposed node order (station first).
    pub fn stop_score(&self, order: &[usize]) -> f64 {
        route_score(self.route.driven(), order, &self.matrix)
    }

    /// The zone score of a stage-1 zone order (station's zone node first); an order that is
    /// not a permutation of the driven zones scores as the worst case, 1.
    pub fn zone_score(&self, zone_order: &[ZoneId]) -> f64 {
        self.zone_times
            .score_sequences(&self.driven_zones, zone_order)
            .unwrap_or(1.0)
    }

    /// The driven zone order (the true-zone-order diagnostic's input).
    pub fn driven_zones(&self) -> &[ZoneId] {
        &self.driven_zones
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::data::synth::{Synth, SynthConfig};

    #[test]
    fn parses_method_names_and_explains_bad_ones() {
        let m: MethodSpec = "sop/paper".parse().unwrap();
        assert_eq!(m.zones, ZoneMethod::Sop);
        assert_eq!(m.stops, StopMethod::Penalties(PAPER_PENALTIES));
        assert_eq!(m.to_string(), "sop/paper");
        assert_eq!(weight_row_name(&PAPER_PENALTIES), Some("paper"));
        assert_eq!(weight_row_name(&PAPER_PENALTIES_MILD), Some("mild"));
        assert_eq!(weight_row_name(&[2.0; 7]), None);
        let t: MethodSpec = "travel_time".parse().unwrap();
        assert_eq!(t.stops, StopMethod::TravelTime);
        for name in STAGE1_METHODS {
            for w in WEIGHT_ROWS {
                assert!(format!("{name}/{w}").parse::<MethodSpec>().is_ok());
            }
        }
        let err = "sop".parse::<MethodSpec>().unwrap_err();
        assert!(err.to_string().contains("no `/`"), "{err}");
        let err = "tsp/paper".parse::<MethodSpec>().unwrap_err();
        assert!(err.to_string().contains("unknown stage-1 method `tsp`"));
        let err = "sop/heavy".parse::<MethodSpec>().unwrap_err();
        assert!(err.to_string().contains("unknown weights `heavy`"));
    }

    #[test]
    fn every_alias_names_a_spelling_under_its_own_name() {
        for (alias, spelling) in METHOD_ALIASES {
            let named = MethodSpec::alias(alias).unwrap();
            let spelled: MethodSpec = spelling.parse().unwrap();
            assert_eq!(
                (&named.zones, &named.stops),
                (&spelled.zones, &spelled.stops)
            );
            assert_eq!(named.name(), alias);
        }
        let sop = MethodSpec::alias("sop").unwrap();
        let default = super::super::RouteOptions::default();
        assert_eq!((sop.zones, sop.stops), (default.zones, default.stops));
        assert_eq!(MethodSpec::alias("sop/sop"), None);
        assert_eq!(MethodSpec::alias("teleport"), None);
    }

    #[test]
    fn label_sets_nest() {
        use TrainingLabels::*;
        let admitted = |set: TrainingLabels| {
            [
                Some(Quality::High),
                Some(Quality::Medium),
                Some(Quality::Low),
                None,
            ]
            .into_iter()
            .filter(|&l| set.admits(l))
            .count()
        };
        assert_eq!(
            (admitted(High), admitted(HighMedium), admitted(All)),
            (1, 2, 4)
        );
    }

    #[test]
    fn a_route_without_travel_times_scores_on_the_estimate_only_when_asked() {
        let routes = crate::learn::testutil::history();
        let route = &routes[0];
        assert!(route.instance().travel().is_none());
        assert!(HeldOutRoute::new(route).is_none());
        let held = HeldOutRoute::or_estimated(route, 8.0).unwrap();
        assert!(held.estimated());
        assert_eq!(held.stop_score(route.driven()), 0.0);
        assert_eq!(held.zone_score(held.driven_zones()), 0.0);
        let mut swapped = route.driven().to_vec();
        let last = swapped.len() - 1;
        swapped.swap(1, last);
        assert!(held.stop_score(&swapped) > 0.0);
        // A route with a matrix scores on it, whichever constructor.
        let config = SynthConfig {
            stations: 1,
            routes_per_station: 1,
            ..SynthConfig::default()
        };
        let routes = Synth::new(config).unwrap().historical_routes().unwrap();
        let real = HeldOutRoute::new(&routes[0]).unwrap();
        let either = HeldOutRoute::or_estimated(&routes[0], 8.0).unwrap();
        assert!(!either.estimated() && !real.estimated());
        let mut order = routes[0].driven().to_vec();
        order[1..].reverse();
        assert_eq!(either.stop_score(&order), real.stop_score(&order));
    }

    #[test]
    fn the_driven_order_scores_zero_and_a_wrong_zone_order_more() {
        let config = SynthConfig {
            stations: 1,
            routes_per_station: 1,
            min_stops: 50,
            max_stops: 60,
            mean_stops: 55.0,
            ..SynthConfig::default()
        };
        let routes = Synth::new(config).unwrap().historical_routes().unwrap();
        let held = HeldOutRoute::new(&routes[0]).unwrap();
        assert_eq!(held.stop_score(routes[0].driven()), 0.0);
        assert_eq!(held.zone_score(held.driven_zones()), 0.0);
        // (A full reversal scores 0: the challenge's sequence deviation only sees jumps.)
        let mut swapped = held.driven_zones().to_vec();
        assert!(swapped.len() > 4, "{swapped:?}");
        swapped.swap(1, 3);
        assert!(held.zone_score(&swapped) > 0.0);
        assert_eq!(held.zone_score(&swapped[1..]), 1.0);
    }
}
