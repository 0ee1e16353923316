//! Two-stage routing of one instance: the zone order (stage 1), then the stop order with
//! zone penalties (stage 2).

use super::error::LearnError;
use super::features::zone_features;
use super::instance::TravelTimes;
use super::model::{Model, StationModel};
use super::solve::{solve_timed_tour, SolveBudget};
use super::stage1::ZoneMethod;
use super::stage2::{travel_costs, ClassCounts, ZoneOrderIndex};
use super::stop_travel::StopTravel;
use super::timing::{weigh, RouteTiming, WindowMode, LATENESS_WEIGHT};
use super::weights::Weights;
use super::zone_timing::{zone_windows, ZoneWindowMethod};
use crate::domain::{RouteInstance, RouteZones, ZoneId};
use crate::rng::{derive_seed, stream};
use crate::tsp::{Schedule, TspSolver};
use serde::{Deserialize, Serialize};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

/// How the stop order is chosen.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopMethod {
    /// TSP on travel time alone; no zones (stage 1 is skipped).
    TravelTime,
    /// Zone penalties with given weights `(w0, w_same, ..., w_far)`, e.g.
    /// [`super::stage2::PAPER_PENALTIES`].
    Penalties([f64; 7]),
    /// The station's learned stage-2 weights.
    Sop,
}

/// Which way round stage 2 follows stage 1's zone tour.
///
/// Stage 1's costs (zone transition probabilities, mean travel times between zones) barely
/// tell a zone tour from its reverse, and stage 2's penalties then hold the stops to the
/// direction stage 1 happened to pick: about a quarter of the predicted routes ran mostly
/// backwards. The stop-level travel times do tell: on the shared real routes the driven
/// order is cheaper than its own reverse on 75% (DLA3, DSE2) to 92% (DBO1) of the routes
/// (one-way streets, turns). So stage 2 can solve both directions and keep the cheaper.
///
/// Measured, that does not carry over to *optimised* tours: once each direction has its own
/// best stop order, the cheaper one is the driver's less often than stage 1's own choice,
/// and the held-out stop score on the shared stations is clearly worse
/// (docs/research/2026-12-13-session-3-validated-alpha.md). So the default follows stage 1;
/// the others stay as measured options.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ZoneDirection {
    /// Follow stage 1's tour as it comes (the paper).
    #[default]
    AsPredicted,
    /// Solve stage 2 for the tour and for its reverse; keep the plan whose stage-2
    /// objective (travel time plus zone penalties, each against its own zone order) is lower.
    LowerObjective,
    /// As [`ZoneDirection::LowerObjective`], comparing the plans' travel times alone.
    LowerTravelTime,
}

/// What to route with.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RouteOptions {
    pub zones: ZoneMethod,
    pub stops: StopMethod,
    /// Budget of each TSP call (stage 1, and stage 2 once per direction tried).
    pub budget: SolveBudget,
    pub seed: u64,
    #[serde(default)]
    pub direction: ZoneDirection,
    /// How both stages (and `travel_time` routing) treat the stops' windows.
    #[serde(default)]
    pub time_windows: WindowMode,
    /// Stage 1 orders the zones against their windows ([`super::zone_timing`]) when the
    /// mode keeps windows. False gives the zone order that ignores them, as before issue 26:
    /// only the windows bench sets it, to measure what the zone windows change.
    #[serde(default = "yes")]
    pub zone_windows: bool,
    /// How stage 1 keeps the zone windows. `None`: the method training validated for the
    /// route's station ([`StationModel::zone_window_method`]), else
    /// [`ZoneWindowMethod::Search`].
    #[serde(default)]
    pub zone_window_method: Option<ZoneWindowMethod>,
    /// Under [`WindowMode::Soft`]: how many seconds of travel a second of lateness costs.
    /// `None`: the weight training validated for the route's station
    /// ([`StationModel::lateness_weight`]), else [`LATENESS_WEIGHT`].
    #[serde(default)]
    pub lateness_weight: Option<f64>,
}

fn yes() -> bool {
    true
}

/// TSP iterations (ILS kicks) per routing call by default: deterministic, about 18 ms per
/// 100-220-stop route on one core, and within noise of the 5,000-kick score on the real
/// held-out routes (docs/research/2026-12-13-learning-core.md).
pub const ROUTE_ITERATIONS: u64 = 1_000;

impl Default for RouteOptions {
    /// The product's default: both stages' learned weights (`sop/sop`). Stage 2's weights
    /// are the ones training's validation chose: the paper's penalties (2,1,2,4,2,4,6)
    /// unless a perceptron run beat them clearly on the station's later routes. (Unguarded,
    /// the stage-2 perceptron lost to those penalties on every measurement on the shared
    /// stations, as docs/method.md, "Stage-2 perceptron", predicts;
    /// docs/research/2026-12-13-session-2-validated-stage-2.md.)
    fn default() -> Self {
        RouteOptions {
            zones: ZoneMethod::Sop,
            stops: StopMethod::Sop,
            budget: SolveBudget {
                iterations: Some(ROUTE_ITERATIONS),
                millis: None,
            },
            seed: 0,
            direction: ZoneDirection::default(),
            time_windows: WindowMode::default(),
            zone_windows: true,
            zone_window_method: None,
            lateness_weight: None,
        }
    }
}

/// Something the caller should know about how a route was planned.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum RouteWarning {
    /// Stops without a zone took the zone of the nearest zoned stop.
    ZonelessStops { stops: Vec<String> },
    /// No stop has a zone: all are in one zone, stage 1 is trivial.
    NoZones,
    /// The model has no history for this station: stage 1 used the weights pooled over the
    /// model's stations on the features that need no history (distances, zone ids), or
    /// distance alone when the model trained no station; stage 2 the fallback weights.
    UnseenStation { station: String },
    /// Zones no training route of the station visited (their transitions are estimated
    /// from the pseudo-count, or the hierarchy with backoff).
    UnseenZones { zones: Vec<String> },
    /// A given zone order missed zones of the route (they were appended) or named others.
    GivenZoneOrderMismatch {
        missing: Vec<String>,
        unknown: Vec<String>,
    },
    /// Stops have time windows but the route no departure time: the windows were ignored.
    WindowsWithoutDeparture,
    /// A stop reached after its window's end (one warning each, the first
    /// [`MAX_LATE_WARNINGS`] in route order).
    LateStop { stop: String, late_s: f64 },
    /// How many late stops the warnings above do not name.
    MoreLateStops { count: usize },
}

/// Late stops named one warning each; the rest are counted in one more.
pub const MAX_LATE_WARNINGS: usize = 10;

impl std::fmt::Display for RouteWarning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RouteWarning::ZonelessStops { stops } => write!(
                f,
                "{} stop(s) without a zone took the nearest zoned stop's zone: {}",
                stops.len(),
                stops.join(", ")
            ),
            RouteWarning::NoZones => write!(f, "no stop has a zone; zone order not used"),
            RouteWarning::UnseenStation { station } => write!(
                f,
                "station `{station}` is not in the model: zone order from distances and zone ids with the pooled weights, fallback weights"
            ),
            RouteWarning::UnseenZones { zones } => write!(
                f,
                "{} zone(s) never seen in training: {}",
                zones.len(),
                zones.join(", ")
            ),
            RouteWarning::GivenZoneOrderMismatch { missing, unknown } => write!(
                f,
                "given zone order misses {missing:?} (appended) and names unknown zones {unknown:?}"
            ),
            RouteWarning::WindowsWithoutDeparture => write!(
                f,
                "stops have time windows but the route has no departure time: windows ignored"
            ),
            RouteWarning::LateStop { stop, late_s } => {
                write!(
                    f,
                    "stop `{stop}` is reached {late_s:.0} s after its time window ends"
                )
            }
            RouteWarning::MoreLateStops { count } => {
                write!(
                    f,
                    "{count} more stop(s) are reached after their time window ends"
                )
            }
        }
    }
}

/// The planned route.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RoutePlan {
    /// Node indices, starting with the station (0).
    pub order: Vec<usize>,
    /// Stage 1's zone order, station's zone node first (empty for `travel_time`).
    pub zone_order: Vec<ZoneId>,
    /// The zones of `order` in order of first visit, station's zone node first.
    pub zone_sequence: Vec<ZoneId>,
    /// Arc classes of `order` relative to `zone_order` (`None` for `travel_time`).
    pub class_counts: Option<ClassCounts>,
    /// Travel time of the closed tour in seconds (great-circle over the model's speed when
    /// the route has no matrix).
    pub travel_time_s: f64,
    /// When each node of `order` is reached and left, and the return (seconds after the
    /// departure; windows count only when the route has a departure time).
    pub schedule: Schedule,
    pub warnings: Vec<RouteWarning>,
}

/// Routes instances with a model and a TSP oracle.
#[derive(Clone, Copy)]
pub struct Router<'a> {
    pub model: &'a Model,
    pub solver: &'a dyn TspSolver,
}

impl<'a> Router<'a> {
    pub fn new(model: &'a Model, solver: &'a dyn TspSolver) -> Self {
        Router { model, solver }
    }

    pub fn route(
        &self,
        instance: &RouteInstance,
        options: &RouteOptions,
        cancel: Option<&Arc<AtomicBool>>,
    ) -> Result<RoutePlan, LearnError> {
        let mut route = self.prepare(instance)?;
        let mut warnings = std::mem::take(&mut route.warnings);
        if route.timing.windows_without_departure {
            warnings.push(RouteWarning::WindowsWithoutDeparture);
        }
        let windows = route.timing.for_solver(options.time_windows);
        let travel = &route.travel;
        let (order, zone_tour, counts) = match &options.stops {
            StopMethod::TravelTime => {
                let costs = travel_costs(travel)?;
                let seed = derive_seed(options.seed, stream::ROUTE_STOPS);
                let budget = &options.budget;
                let weight = options.lateness_weight_for(route.station);
                let windows = weigh(windows, &costs, options.time_windows, weight)?;
                let windows = windows.as_deref();
                let order =
                    solve_timed_tour(self.solver, &costs, windows, budget, cancel, seed, None)?;
                (order, Vec::new(), None)
            }
            stops => {
                let zone_tour = self.zone_tour(&route, options, cancel, &mut warnings)?;
                let w = match stops {
                    StopMethod::Penalties(w) => *w,
                    _ => {
                        route
                            .station
                            .map_or(*self.model.fallback(), |s| s.weights)
                            .stage2
                    }
                };
                let share = self.model.params().straight_line_share;
                let stage2 = Stage2 {
                    router: self,
                    travel,
                    stop_travel: &StopTravel::new(instance, travel, share),
                    zones: &route.zones,
                    weights: &w,
                    windows,
                    lateness_weight: options.lateness_weight_for(route.station),
                    options,
                    cancel,
                };
                let best = stage2.best_direction(zone_tour)?;
                (best.order, best.zone_tour, Some(best.counts))
            }
        };
        let zones = &route.zones;
        let name = |z: usize| zones.names()[z].clone();
        let schedule = route.timing.windows.schedule(&order);
        late_warnings(instance, &schedule, &mut warnings);
        Ok(RoutePlan {
            travel_time_s: travel.tour_seconds(&order),
            schedule,
            zone_sequence: zones.sequence_names(&order),
            zone_order: zone_tour.into_iter().map(name).collect(),
            class_counts: counts,
            order,
            warnings,
        })
    }

    /// Stage 1 alone: the zone order (station's zone node first) and the warnings, as
    /// [`Router::route`] would compute it (same seed stream).
    pub fn zone_order(
        &self,
        instance: &RouteInstance,
        options: &RouteOptions,
        cancel: Option<&Arc<AtomicBool>>,
    ) -> Result<(Vec<ZoneId>, Vec<RouteWarning>), LearnError> {
        let mut route = self.prepare(instance)?;
        let mut warnings = std::mem::take(&mut route.warnings);
        let tour = self.zone_tour(&route, options, cancel, &mut warnings)?;
        let names = tour
            .into_iter()
            .map(|z| route.zones.names()[z].clone())
            .collect();
        Ok((names, warnings))
    }

    /// What both stages read of one route: its zones, its station's model, its travel times
    /// and timing, and the warnings about its zones.
    fn prepare<'r>(&self, instance: &'r RouteInstance) -> Result<Prepared<'r, 'a>, LearnError> {
        let zones = RouteZones::of(instance);
        let warnings = zone_warnings(instance, &zones);
        let travel = TravelTimes::new(instance, self.model.params().speed_mps);
        Ok(Prepared {
            instance,
            station: self.model.stations().get(instance.station().code()),
            timing: RouteTiming::new(instance, &travel)?,
            zones,
            travel,
            warnings,
        })
    }
    /// Stage 1: the zone tour (local zone ids from the station's 0). With the stops'
    /// `windows`, the zone tour is solved against the zones' windows
    /// ([`super::zone_timing`]) too.
    fn zone_tour(
        &self,
        route: &Prepared<'_, '_>,
        options: &RouteOptions,
        cancel: Option<&Arc<AtomicBool>>,
        warnings: &mut Vec<RouteWarning>,
    ) -> Result<Vec<usize>, LearnError> {
        let (instance, zones, station) = (route.instance, &route.zones, route.station);
        let windows = route.timing.for_solver(options.time_windows);
        if let ZoneMethod::Given(order) = &options.zones {
            return Ok(given_zone_tour(zones, order, warnings));
        }
        let weights = match (&options.zones, station) {
            (ZoneMethod::Distance, _) => None,
            (method, None) => {
                warnings.push(RouteWarning::UnseenStation {
                    station: instance.station().code().to_owned(),
                });
                // Only the learned method borrows: the fixed-weight ones need counts.
                match method {
                    ZoneMethod::Sop => self.model.pooled_stage1(),
                    _ => None,
                }
            }
            (method, Some(s)) => {
                let unseen = s.zone_model.unseen_zones(zones.names());
                if !unseen.is_empty() {
                    warnings.push(RouteWarning::UnseenZones {
                        zones: unseen
                            .iter()
                            .map(|&z| zones.names()[z].to_string())
                            .collect(),
                    });
                }
                Some(match method.fixed_weights() {
                    Some(w) => Weights {
                        stage1: w,
                        ..Weights::default()
                    }
                    .stage1_all(),
                    None => s.weights.stage1_all(),
                })
            }
        };
        // The learned weights route with the pseudo-count they were learned with; the
        // fixed-weight methods keep the model's, as the paper compares them (docs/method.md,
        // "Methods").
        let base = self.model.params().zone_model;
        let params = match (&options.zones, station) {
            (ZoneMethod::Sop, Some(s)) => s.zone_params(&base),
            _ => base,
        };
        let references = self.model.params().references();
        let features = zone_features(&params, references, instance, zones, station, None);
        let costs = match weights {
            Some(w) => features.costs_all(&w)?,
            None => features.distance_costs()?,
        };
        let seed = derive_seed(options.seed, stream::ROUTE_ZONES);
        let zone_windows = match windows.filter(|_| options.zone_windows) {
            Some(w) => zone_windows(w, zones)?,
            None => None,
        };
        let weight = options.lateness_weight_for(station);
        let zone_windows = weigh(zone_windows.as_ref(), &costs, options.time_windows, weight)?;
        let budget = &options.budget;
        let method = options.zone_window_method_for(station);
        Ok(method.keep(&costs, zone_windows.as_deref(), |w| {
            solve_timed_tour(self.solver, &costs, w, budget, cancel, seed, None)
        })?)
    }
}

/// One route as both stages read it ([`Router::prepare`]).
struct Prepared<'r, 'a> {
    instance: &'r RouteInstance,
    station: Option<&'a StationModel>,
    zones: RouteZones,
    travel: TravelTimes,
    timing: RouteTiming,
    warnings: Vec<RouteWarning>,
}

impl RouteOptions {
    /// The lateness weight for a route of `station`: the options' own, else the one
    /// training validated for the station, else [`LATENESS_WEIGHT`].
    pub fn lateness_weight_for(&self, station: Option<&StationModel>) -> f64 {
        self.lateness_weight
            .or_else(|| station.and_then(|s| s.lateness_weight))
            .unwrap_or(LATENESS_WEIGHT)
    }

    /// How stage 1 keeps the zone windows on a route of `station`: the options' own, else
    /// the method training validated for the station, else [`ZoneWindowMethod::Search`].
    pub fn zone_window_method_for(&self, station: Option<&StationModel>) -> ZoneWindowMethod {
        self.zone_window_method
            .or_else(|| station.and_then(|s| s.zone_window_method))
            .unwrap_or_default()
    }
}

/// Stage 2 of one instance, given everything but the zone tour.
struct Stage2<'r, 'a> {
    router: &'r Router<'a>,
    travel: &'r TravelTimes,
    /// The travel term stage 2 plans with (`travel` stays in driving seconds).
    stop_travel: &'r StopTravel,
    zones: &'r RouteZones,
    weights: &'r [f64; 7],
    windows: Option<&'r crate::tsp::TimeWindows>,
    /// Seconds of travel a second late costs under `soft` ([`RouteOptions::lateness_weight_for`]).
    lateness_weight: f64,
    options: &'r RouteOptions,
    cancel: Option<&'r Arc<AtomicBool>>,
}

/// A stage-2 solution for one direction of the zone tour.
struct Stage2Plan {
    order: Vec<usize>,
    zone_tour: Vec<usize>,
    counts: ClassCounts,
    objective: f64,
    travel_s: f64,
}

impl Stage2<'_, '_> {
    /// The stop order for `zone_tour`, or for its reverse when the options say so and the
    /// reverse plan is cheaper (ties keep stage 1's direction).
    fn best_direction(&self, zone_tour: Vec<usize>) -> Result<Stage2Plan, LearnError> {
        let direction = self.options.direction;
        // A tour of the station and at most two zones is its own reverse up to rotation.
        if direction == ZoneDirection::AsPredicted || zone_tour.len() <= 2 {
            return self.solve(zone_tour);
        }
        let reverse: Vec<usize> = zone_tour[..1]
            .iter()
            .chain(zone_tour[1..].iter().rev())
            .copied()
            .collect();
        let forward = self.solve(zone_tour)?;
        let backward = self.solve(reverse)?;
        let key = |plan: &Stage2Plan| match direction {
            ZoneDirection::LowerTravelTime => plan.travel_s,
            _ => plan.objective,
        };
        Ok(if key(&backward) < key(&forward) {
            backward
        } else {
            forward
        })
    }

    fn solve(&self, zone_tour: Vec<usize>) -> Result<Stage2Plan, LearnError> {
        let index = ZoneOrderIndex::new(&zone_tour, self.zones.node_zone(), self.zones.len());
        let costs = index.costs(self.stop_travel, self.weights)?;
        // Both directions use the same seed: the comparison is between tours, not seeds.
        let seed = derive_seed(self.options.seed, stream::ROUTE_STOPS);
        let budget = &self.options.budget;
        let (solver, cancel) = (self.router.solver, self.cancel);
        // From the zone order itself: at the routing budget, given the driven zone order,
        // this start ends clearly closer to the driver than the solver's own construction
        // (docs/research/2026-12-18-session-6-closer-to-the-driver.md).
        let start = index.zone_ordered_tour(&costs);
        let warm = Some(start.as_slice());
        let mode = self.options.time_windows;
        let windows = weigh(self.windows, &costs, mode, self.lateness_weight)?;
        let order = solve_timed_tour(
            solver,
            &costs,
            windows.as_deref(),
            budget,
            cancel,
            seed,
            warm,
        )?;
        Ok(Stage2Plan {
            counts: index.class_counts(&order),
            objective: costs.tour_cost(&order),
            travel_s: self.travel.tour_seconds(&order),
            order,
            zone_tour,
        })
    }
}

/// One warning per late stop in route order, up to [`MAX_LATE_WARNINGS`], then the count.
fn late_warnings(instance: &RouteInstance, schedule: &Schedule, warnings: &mut Vec<RouteWarning>) {
    let late: Vec<_> = schedule.visits.iter().filter(|v| v.late_s > 0.0).collect();
    for visit in late.iter().take(MAX_LATE_WARNINGS) {
        warnings.push(RouteWarning::LateStop {
            stop: instance.nodes()[visit.node].id().to_owned(),
            late_s: visit.late_s,
        });
    }
    if late.len() > MAX_LATE_WARNINGS {
        warnings.push(RouteWarning::MoreLateStops {
            count: late.len() - MAX_LATE_WARNINGS,
        });
    }
}

fn zone_warnings(instance: &RouteInstance, zones: &RouteZones) -> Vec<RouteWarning> {
    let mut warnings = Vec::new();
    if instance.stops().iter().all(|s| s.zone().is_none()) && !instance.is_empty() {
        warnings.push(RouteWarning::NoZones);
    } else if !zones.filled().is_empty() {
        warnings.push(RouteWarning::ZonelessStops {
            stops: zones
                .filled()
                .iter()
                .map(|&i| instance.nodes()[i].id().to_owned())
                .collect(),
        });
    }
    warnings
}

/// The local zone tour of a given zone order; zones it misses are appended in id order.
fn given_zone_tour(
    zones: &RouteZones,
    order: &[ZoneId],
    warnings: &mut Vec<RouteWarning>,
) -> Vec<usize> {
    let mut tour = vec![0];
    let mut unknown = Vec::new();
    for name in order {
        match zones.local_id(name.as_str()) {
            Some(0) => {}
            Some(z) if !tour.contains(&z) => tour.push(z),
            Some(_) => {}
            None => unknown.push(name.to_string()),
        }
    }
    let missing: Vec<usize> = (1..zones.len()).filter(|z| !tour.contains(z)).collect();
    if !missing.is_empty() || !unknown.is_empty() {
        warnings.push(RouteWarning::GivenZoneOrderMismatch {
            missing: missing
                .iter()
                .map(|&z| zones.names()[z].to_string())
                .collect(),
            unknown,
        });
    }
    tour.extend(missing);
    tour
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domain::{Station, Stop};
    use crate::learn::model::{driven_zone_cycle, ModelParams};
    use crate::learn::stage1::STAGE1_FEATURES;
    use crate::learn::stage2::PAPER_PENALTIES;
    use crate::learn::testutil::{history, renamed, route, BruteForce, DRIVEN_ZONES, ZONES};

    fn plan(model: &Model, day: usize, zones: ZoneMethod, stops: StopMethod) -> RoutePlan {
        let options = RouteOptions {
            zones,
            stops,
            ..RouteOptions::default()
        };
        Router::new(model, &BruteForce)
            .route(route(day).instance(), &options, None)
            .unwrap()
    }

    fn driven_zone_names() -> Vec<String> {
        std::iter::once("station:DTS1".to_string())
            .chain(DRIVEN_ZONES.iter().map(|&z| ZONES[z].0.to_string()))
            .collect()
    }

    #[test]
    fn markov_reproduces_the_drivers_zone_order_and_distance_does_not() {
        let model = Model::from_history(&history(), ModelParams::default());
        let markov = plan(
            &model,
            1,
            ZoneMethod::Markov,
            StopMethod::Penalties(PAPER_PENALTIES),
        );
        assert_eq!(markov.zone_order, driven_zone_names());
        let distance = plan(
            &model,
            1,
            ZoneMethod::Distance,
            StopMethod::Penalties(PAPER_PENALTIES),
        );
        assert_ne!(distance.zone_order, driven_zone_names());
        assert!(markov.warnings.is_empty(), "{:?}", markov.warnings);
        // With penalties this steep the stop order follows the zone order.
        assert_eq!(markov.zone_sequence, markov.zone_order);
        let counts = markov.class_counts.unwrap();
        assert_eq!(counts.same + counts.next, 9);
    }

    #[test]
    fn a_direction_choice_keeps_stage_ones_tour_or_its_reverse_whichever_is_cheaper() {
        let model = Model::from_history(&history(), ModelParams::default());
        let route1 = route(1);
        let instance = route1.instance();
        let with = |direction| {
            let options = RouteOptions {
                zones: ZoneMethod::Markov,
                stops: StopMethod::Penalties(PAPER_PENALTIES),
                direction,
                ..RouteOptions::default()
            };
            Router::new(&model, &BruteForce)
                .route(instance, &options, None)
                .unwrap()
        };
        let forward = with(ZoneDirection::AsPredicted);
        let mut reverse = forward.zone_order.clone();
        reverse[1..].reverse();
        for direction in [
            ZoneDirection::LowerObjective,
            ZoneDirection::LowerTravelTime,
        ] {
            let chosen = with(direction);
            crate::domain::check_order(instance, &chosen.order).unwrap();
            assert!(
                chosen.zone_order == forward.zone_order || chosen.zone_order == reverse,
                "{direction:?}: {:?}",
                chosen.zone_order
            );
            if direction == ZoneDirection::LowerTravelTime {
                assert!(chosen.travel_time_s <= forward.travel_time_s + 1e-9);
            }
        }
    }

    #[test]
    fn given_zone_order_and_travel_time_and_the_zone_sequence() {
        let model = Model::from_history(&history(), ModelParams::default());
        let given = ZoneMethod::Given(driven_zone_cycle(&route(2)));
        let p = plan(&model, 2, given, StopMethod::Penalties(PAPER_PENALTIES));
        assert_eq!(p.zone_order, driven_zone_names());
        let tt = plan(&model, 2, ZoneMethod::Sop, StopMethod::TravelTime);
        assert!(tt.zone_order.is_empty() && tt.class_counts.is_none());
        assert!(tt.travel_time_s <= p.travel_time_s + 1e-9);
        let travel = TravelTimes::new(route(2).instance(), model.params().speed_mps);
        assert!((tt.travel_time_s - travel.tour_seconds(&tt.order)).abs() < 1e-9);
    }

    #[test]
    fn stage_2_mixes_in_the_straight_line_but_reports_driving_seconds() {
        let model = Model::from_history(&history(), ModelParams::default());
        assert!(model.params().straight_line_share.get() > 0.0);
        // The same route with a driving matrix: great-circle seconds, and every arc into
        // stop 1 a long way round.
        let route2 = route(2);
        let r = route2.instance();
        let nodes = r.nodes();
        let rows = (0..nodes.len())
            .map(|i| {
                (0..nodes.len())
                    .map(|j| {
                        let s =
                            crate::domain::haversine_m(nodes[i].location(), nodes[j].location());
                        if i != j && j == 1 {
                            s / 8.0 + 600.0
                        } else {
                            s / 8.0
                        }
                    })
                    .collect()
            })
            .collect();
        let matrix = crate::domain::TravelMatrix::from_rows(rows).unwrap();
        let with =
            RouteInstance::new("m", r.station().clone(), r.stops().to_vec(), Some(matrix)).unwrap();
        let options = RouteOptions::default();
        let p = Router::new(&model, &BruteForce)
            .route(&with, &options, None)
            .unwrap();
        let travel = TravelTimes::new(&with, model.params().speed_mps);
        assert!((p.travel_time_s - travel.tour_seconds(&p.order)).abs() < 1e-9);
        assert!(p.travel_time_s > 600.0);
    }

    #[test]
    fn warns_about_zoneless_stops_unseen_zones_and_stations() {
        let routes = history();
        let model = Model::from_history(&routes[1..], ModelParams::default());
        let p = plan(&model, 0, ZoneMethod::Markov, StopMethod::Sop);
        assert_eq!(
            p.warnings,
            [RouteWarning::ZonelessStops {
                stops: vec!["N0".into()]
            }]
        );
        let station = routes[2].instance().station();
        let location = station.location();
        let new_station = Station::new(station.id(), "DNEW", location.lat, location.lng).unwrap();
        let instance = renamed(
            routes[2].instance(),
            routes[2].instance().route_id(),
            Some(new_station),
        );
        let other = routes[2].clone().with_instance(instance).unwrap();
        let options = RouteOptions {
            zones: ZoneMethod::Sop,
            ..RouteOptions::default()
        };
        let p = Router::new(&model, &BruteForce)
            .route(other.instance(), &options, None)
            .unwrap();
        assert_eq!(
            p.warnings,
            [RouteWarning::UnseenStation {
                station: "DNEW".into()
            }]
        );
        let partial = Model::from_history(&routes[..0], ModelParams::default());
        assert!(partial.stations().is_empty());
        let given = ZoneMethod::Given(vec!["A-1.2B".into(), "Z-9".into()]);
        let p = plan(&model, 1, given, StopMethod::Sop);
        assert!(matches!(
            &p.warnings[0],
            RouteWarning::GivenZoneOrderMismatch { missing, unknown }
                if missing.len() == 3 && unknown == &["Z-9"]
        ));
        assert_eq!(p.zone_order[1], "A-1.2B");
    }

    /// A station no model has seen and four zones on the corners of a 1 km square east of
    /// it, super-zones `A-1` and `B-1` alternating round the square (two stops each): the
    /// shortest zone tour goes round it, A, B, A, B.
    fn unseen_station_route() -> RouteInstance {
        let (lat, lng) = (47.0, -122.0);
        let (km_lat, km_lng) = (0.008983, 0.013170);
        let station = crate::domain::Station::new("S", "DNEW", lat + 0.5 * km_lat, lng).unwrap();
        let zones = [
            ("A-1.1A", 1.0, 0.0),
            ("B-1.1A", 2.0, 0.0),
            ("A-1.2A", 2.0, 1.0),
            ("B-1.2A", 1.0, 1.0),
        ];
        let stops = zones
            .iter()
            .enumerate()
            .flat_map(|(k, &(zone, x, y))| {
                (0..2).map(move |j| {
                    let at = (lat + y * km_lat, lng + (x + 0.02 * j as f64) * km_lng);
                    crate::domain::Stop::new(format!("s{k}{j}"), at.0, at.1, Some(zone.into()))
                        .unwrap()
                })
            })
            .collect();
        RouteInstance::new("new", station, stops, None).unwrap()
    }

    #[test]
    fn an_unseen_station_borrows_the_pooled_weights_on_the_zone_id_features() {
        let instance = unseen_station_route();
        let sop = RouteOptions::default();
        let route = |model: &Model, options: &RouteOptions| {
            Router::new(model, &BruteForce)
                .route(&instance, options, None)
                .unwrap()
        };
        let names = |p: &RoutePlan| p.zone_order[1..].to_vec();
        // A counts-only model trained no weights: by distance, round the square.
        let counts = Model::from_history(&history(), ModelParams::default());
        assert_eq!(counts.pooled_stage1(), None);
        let by_distance = route(&counts, &sop);
        let supers = |p: &RoutePlan| -> Vec<String> {
            names(p)
                .iter()
                .map(|z| z.as_str()[..3].to_string())
                .collect()
        };
        let alternating = supers(&by_distance);
        assert!(
            alternating.windows(2).all(|w| w[0] != w[1]),
            "{alternating:?}"
        );
        assert_eq!(
            by_distance.warnings,
            [RouteWarning::UnseenStation {
                station: "DNEW".into()
            }]
        );
        // A trained model whose stations learned to keep super-zones together: the new
        // station's zone order does too, with no history of its own.
        let mut w = [0.0; STAGE1_FEATURES];
        w[0] = 1.0;
        w[2 + 3] = 10.0; // same_super
        let mut fallback = *counts.fallback();
        fallback.set_stage1_all(w);
        let trained = counts
            .clone()
            .trained_by_hand(crate::learn::TrainOptions::default(), fallback);
        assert_eq!(trained.pooled_stage1(), Some(w));
        let pooled = route(&trained, &sop);
        let together = supers(&pooled);
        assert_eq!(together[0], together[1], "{together:?}");
        assert_eq!(together[2], together[3], "{together:?}");
        assert_eq!(pooled.warnings, by_distance.warnings);
        // The fixed-weight methods need counts: still by distance.
        let markov = RouteOptions {
            zones: ZoneMethod::Markov,
            ..RouteOptions::default()
        };
        assert_eq!(names(&route(&trained, &markov)), names(&by_distance));
    }

    #[test]
    fn warns_about_zones_the_station_never_saw() {
        let model = Model::from_history(&history(), ModelParams::default());
        let route1 = route(1);
        let base = route1.instance();
        let stops = base
            .stops()
            .iter()
            .cloned()
            .map(|s| {
                if s.zone().map(|z| z.as_str()) == Some("A-1.2B") {
                    let at = s.location();
                    Stop::new(s.id(), at.lat, at.lng, Some("B-9.9A".into())).unwrap()
                } else {
                    s
                }
            })
            .collect();
        let instance = RouteInstance::new("new", base.station().clone(), stops, None).unwrap();
        let options = RouteOptions {
            zones: ZoneMethod::MarkovDistance,
            ..RouteOptions::default()
        };
        let p = Router::new(&model, &BruteForce)
            .route(&instance, &options, None)
            .unwrap();
        assert_eq!(
            p.warnings,
            [RouteWarning::UnseenZones {
                zones: vec!["B-9.9A".into()]
            }]
        );
        assert_eq!(p.order.len(), instance.len());
    }
}
