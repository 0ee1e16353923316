//! Synthetic data sets in the challenge's formats, with behaviour the method can learn.
//!
//! What the generator encodes (see README, "Synthetic data"):
//! - each station (`DSY1`, `DSY2`, ...) has a territory: a grid of hierarchical zones
//!   (`A-12.3B`), addresses clustered along a few streets inside each zone;
//! - each route draws 30 to 250 stops (configurable) from a run of consecutive zones of the
//!   preferred order (a strip of the territory);
//! - the driver visits the route's zones in the station's hidden preferred order
//!   ([`Territory::preferred_order`]): lines of zones from the far side of the territory
//!   back towards the station, each swept out on every other zone and back on the rest,
//!   with deliberate detours; about twice as long as a plain sweep, so that zone
//!   transition counts beat centroid distances by a wide margin; noise swaps neighbouring
//!   zones (next2 and prev jumps) and now and then re-enters a zone;
//! - inside a zone the order is nearest-neighbour by travel time, with a few swaps;
//! - the quality label follows how far the route strays from the preferred order;
//! - travel times are road-like and asymmetric ([`travel`]).
//!
//! Everything is a pure function of the [`SynthConfig`] (seed included): route `i` is
//! generated from its own seed ([`crate::rng::derive_seed`]), so routes can be generated in
//! any order or in parallel and still give the same bytes.

mod json;
pub mod territory;
mod travel;
pub mod windows;

pub use json::{write_dataset, DatasetSummary, DatasetWriter, RouteJson, FILE_NAMES};
pub use territory::{Territory, TerritoryShape, Zone};
pub use windows::{DriverWindows, DriverWindowsError};

use crate::domain::{
    Date, DomainError, HistoricalRoute, LatLng, Quality, RouteInstance, Station, Stop,
    TravelMatrix, ZoneId,
};
use crate::rng::{derive_seed, seeded, stream, Rng};
use rand::Rng as _;
use thiserror::Error;
use travel::{standard_normal, travel_matrix, Place};

/// First day of the synthetic season (days since 1970-01-01: 2018-07-01).
const SEASON_START_DAY: i64 = 17_713;
/// Vehicle capacities seen in the real data, with their rough frequencies.
const CAPACITIES: [(f64, f64); 3] = [
    (3_313_071.0, 0.75),
    (4_247_527.0, 0.24),
    (3_539_605.75, 0.01),
];
/// Stray thresholds for the labels: below the first High, below the second Medium. Set near
/// the default configuration's 50% and 90% quantiles: about half the routes are High and
/// one in ten is Low (the real data: 49% High, 49% Medium, 2% Low).
const STRAY_HIGH: f64 = 0.4;
const STRAY_MEDIUM: f64 = 1.0;

/// Parameters of a synthetic data set. `Default` gives a small but realistic set.
#[derive(Debug, Clone, PartialEq)]
pub struct SynthConfig {
    pub stations: usize,
    pub routes_per_station: usize,
    pub seed: u64,
    /// Drop-offs per route (the station comes on top).
    pub min_stops: usize,
    pub max_stops: usize,
    /// Mean and standard deviation of the drop-offs per route before clamping.
    pub mean_stops: f64,
    pub sd_stops: f64,
    /// Mean drop-offs per zone of a route (the real data: about 7).
    pub stops_per_zone: f64,
    /// Size the territory to the data: stage 1 learns zone transitions from counts, and a
    /// station's routes see each preferred transition about
    /// `routes x (mean_stops / stops_per_zone) / zones` times. The default (96 zones, about
    /// 20 per route) gives about 10 at 50 routes per station.
    pub shape: TerritoryShape,
    /// Share of lines whose preferred zone order takes a deliberate detour.
    pub deviation_rate: f64,
    /// Share of drop-offs written without a zone (`null`).
    pub unzoned_rate: f64,
    /// Share of drop-offs with a delivery time window.
    pub time_window_rate: f64,
    /// Length of the season the dates spread over, in days from 2018-07-01.
    pub season_days: u32,
}

impl Default for SynthConfig {
    fn default() -> Self {
        SynthConfig {
            stations: 2,
            routes_per_station: 50,
            seed: 0,
            min_stops: 30,
            max_stops: 250,
            mean_stops: 140.0,
            sd_stops: 45.0,
            stops_per_zone: 7.0,
            shape: TerritoryShape {
                regions: (2, 1),
                clusters: (2, 2),
                zone_columns: 4,
            },
            deviation_rate: 0.3,
            unzoned_rate: 0.003,
            time_window_rate: 0.08,
            season_days: 91,
        }
    }
}

/// Why a synthetic data set could not be made or written.
#[derive(Debug, Error)]
pub enum SynthError {
    #[error("synth config: {field} {reason}")]
    InvalidConfig { field: &'static str, reason: String },
    #[error("writing `{path}`: {source}")]
    Io {
        path: std::path::PathBuf,
        source: std::io::Error,
    },
    #[error("route `{route}` does not validate: {source}")]
    Domain { route: String, source: DomainError },
}

impl SynthConfig {
    /// Checks the parameters, naming the first bad one.
    pub fn validate(&self) -> Result<(), SynthError> {
        let bad = |field, reason: &str| {
            Err(SynthError::InvalidConfig {
                field,
                reason: reason.to_owned(),
            })
        };
        let shape = &self.shape;
        if self.stations == 0 {
            return bad("stations", "must be at least 1");
        }
        if self.min_stops == 0 || self.min_stops > self.max_stops {
            return bad("min_stops", "must be between 1 and max_stops");
        }
        // Two-letter ids: 26 * 26 names for the stops and the station.
        if self.max_stops >= 26 * 26 {
            return bad("max_stops", "must be below 676 (two-letter stop ids)");
        }
        if self.stops_per_zone.is_nan() || self.stops_per_zone < 1.0 {
            return bad("stops_per_zone", "must be at least 1");
        }
        if !(self.mean_stops.is_finite() && self.sd_stops.is_finite() && self.sd_stops >= 0.0) {
            return bad("mean_stops", "and sd_stops must be finite, sd_stops >= 0");
        }
        if shape.regions.0 * shape.regions.1 == 0 || shape.clusters.0 * shape.clusters.1 == 0 {
            return bad("shape", "needs at least one region and one cluster");
        }
        if shape.regions.0 * shape.regions.1 > territory::LETTERS.len()
            || shape.zone_columns == 0
            || shape.zone_columns > territory::LETTERS.len()
        {
            return bad(
                "shape",
                "allows at most 24 regions and 1 to 24 zone columns",
            );
        }
        for (field, rate) in [
            ("deviation_rate", self.deviation_rate),
            ("unzoned_rate", self.unzoned_rate),
            ("time_window_rate", self.time_window_rate),
        ] {
            if !(0.0..=1.0).contains(&rate) {
                return bad(field, "must be in [0, 1]");
            }
        }
        if self.season_days == 0 {
            return bad("season_days", "must be at least 1");
        }
        Ok(())
    }
}

/// One package of a stop.
#[derive(Debug, Clone, PartialEq)]
pub struct SynthPackage {
    pub id: String,
    pub scan_status: &'static str,
    /// Depth, height, width in cm (one decimal).
    pub dimensions_cm: [f64; 3],
}

/// A node of a synthetic route (node 0 is the station).
#[derive(Debug, Clone, PartialEq)]
pub struct SynthStop {
    pub id: String,
    pub location: LatLng,
    /// The zone id as written (`None` for the station and the few unzoned drop-offs).
    pub zone_id: Option<ZoneId>,
    /// The territory zone the address lies in (`None` for the station), known even when
    /// `zone_id` is withheld.
    pub zone: Option<usize>,
    /// Planned service time (one decimal); 0 for the station.
    pub service_time_s: f64,
    /// Delivery window in Unix seconds, for some drop-offs.
    pub time_window: Option<(i64, i64)>,
    pub packages: Vec<SynthPackage>,
}

/// One synthetic historical route, with everything the five files hold about it.
#[derive(Debug, Clone, PartialEq)]
pub struct SynthRoute {
    pub route_id: String,
    pub station_code: String,
    /// Days since 1970-01-01.
    pub day: i64,
    /// Departure, seconds after midnight UTC.
    pub departure_s: u32,
    pub capacity_cm3: f64,
    pub label: Quality,
    /// Station first, then the drop-offs sorted by id (the files' key order).
    pub nodes: Vec<SynthStop>,
    /// Row-major travel times in seconds over `nodes` (one decimal, zero diagonal).
    pub travel: Vec<f64>,
    /// Node indices in driven order, starting at 0.
    pub driven: Vec<usize>,
    /// How far the driven order strays from the preferred one (0 = not at all); the
    /// label is a noisy threshold of it.
    pub stray: f64,
    /// The route's `invalid_sequence_scores.json` entry.
    pub invalid_score: f64,
}

impl SynthRoute {
    /// `YYYY-MM-DD`.
    pub fn date(&self) -> String {
        Date::of_unix(self.day * 86_400).to_string()
    }

    /// `hh:mm:ss`.
    pub fn departure_time(&self) -> String {
        let s = self.departure_s;
        format!("{:02}:{:02}:{:02}", s / 3600, s / 60 % 60, s % 60)
    }

    /// The route as the domain's validated historical route (exactly what the challenge
    /// readers should load back from the written files).
    pub fn to_historical(&self) -> Result<HistoricalRoute, DomainError> {
        let station_node = &self.nodes[0];
        let station = Station::new(
            station_node.id.clone(),
            self.station_code.clone(),
            station_node.location.lat,
            station_node.location.lng,
        )?;
        let stops = self.nodes[1..]
            .iter()
            .map(|s| {
                let stop = Stop::new(
                    s.id.clone(),
                    s.location.lat,
                    s.location.lng,
                    s.zone_id.clone(),
                )?
                .with_service_time(s.service_time_s)?;
                match s.time_window {
                    Some((start, end)) => stop.with_time_window(start, end),
                    None => Ok(stop),
                }
            })
            .collect::<Result<Vec<_>, _>>()?;
        let matrix = TravelMatrix::from_flat(self.nodes.len(), self.travel.clone())?;
        let mut instance = RouteInstance::new(self.route_id.clone(), station, stops, Some(matrix))?;
        instance.set_departure(self.day * 86_400 + i64::from(self.departure_s));
        HistoricalRoute::new(instance, self.driven.clone(), Some(self.label))
    }
}

/// A configured generator: the territories, and any route on demand.
#[derive(Debug, Clone)]
pub struct Synth {
    config: SynthConfig,
    territories: Vec<Territory>,
}

impl Synth {
    pub fn new(config: SynthConfig) -> Result<Self, SynthError> {
        config.validate()?;
        let territories = (0..config.stations)
            .map(|s| Territory::generate(config.seed, s, config.shape, config.deviation_rate))
            .collect();
        Ok(Synth {
            config,
            territories,
        })
    }

    pub fn config(&self) -> &SynthConfig {
        &self.config
    }

    /// One territory per station, station `s` coded `DSY<s+1>`.
    pub fn territories(&self) -> &[Territory] {
        &self.territories
    }

    /// Number of routes (stations x routes per station).
    pub fn len(&self) -> usize {
        self.config.stations * self.config.routes_per_station
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Route `index` (0..len): station `index / routes_per_station`. Pure in the index.
    pub fn route(&self, index: usize) -> SynthRoute {
        let station = index / self.config.routes_per_station.max(1);
        let territory = &self.territories[station];
        let route_seed = derive_seed(
            derive_seed(
                self.config.seed,
                stream::SYNTH_STATION_ROUTES + station as u64,
            ),
            index as u64,
        );
        RouteBuilder {
            config: &self.config,
            territory,
            seed: route_seed,
        }
        .build()
    }

    /// All routes in index order.
    pub fn routes(&self) -> impl Iterator<Item = SynthRoute> + '_ {
        (0..self.len()).map(|i| self.route(i))
    }

    /// All routes as validated domain routes (for tests and in-process experiments; a full
    /// challenge-size set does not fit in memory this way, write it with [`write_dataset`]).
    pub fn historical_routes(&self) -> Result<Vec<HistoricalRoute>, SynthError> {
        self.routes()
            .map(|r| {
                r.to_historical().map_err(|source| SynthError::Domain {
                    route: r.route_id.clone(),
                    source,
                })
            })
            .collect()
    }
}

/// Independent random streams of one route, so that changing how packages are drawn does
/// not change the driving.
#[derive(Clone, Copy)]
enum Stream {
    Meta = 1,
    Stops,
    Travel,
    Drive,
    Packages,
}

struct RouteBuilder<'a> {
    config: &'a SynthConfig,
    territory: &'a Territory,
    seed: u64,
}

/// A zone visit of the driven route: the zone and the nodes delivered during it.
struct Visit {
    zone: usize,
    nodes: Vec<usize>,
}

impl RouteBuilder<'_> {
    fn rng(&self, stream: Stream) -> Rng {
        seeded(derive_seed(self.seed, stream as u64))
    }

    fn build(&self) -> SynthRoute {
        let mut meta = self.rng(Stream::Meta);
        let route_id = format!("RouteID_{}", uuid(&mut meta));
        let day = SEASON_START_DAY + i64::from(meta.gen_range(0..self.config.season_days));
        let departure_s = meta.gen_range(10 * 3600 + 1800..16 * 3600 + 1800);
        let capacity_cm3 = pick_capacity(meta.gen());
        // Most drivers are careful; a few are sloppy (the square skews towards 0).
        let sloppiness = meta.gen::<f64>().powi(2);
        let invalid_score = meta.gen_range(0.6..1.25);

        let mut nodes = self.place_stops();
        let places: Vec<Place> = nodes
            .iter()
            .map(|s| Place {
                xy: s.xy,
                zone: s.stop.zone,
            })
            .collect();
        let travel = travel_matrix(self.territory, &places, &mut self.rng(Stream::Travel));
        let (driven, stray) = self.drive(&nodes, &travel, sloppiness);
        let label = label_for(stray + 0.05 * standard_normal(&mut meta));
        self.add_packages(&mut nodes, day, departure_s);
        SynthRoute {
            route_id,
            station_code: self.territory.station_code.clone(),
            day,
            departure_s,
            capacity_cm3,
            label,
            nodes: nodes.into_iter().map(|n| n.stop).collect(),
            travel,
            driven,
            stray,
            invalid_score,
        }
    }

    /// The station and the drop-offs (sorted by id), with their local coordinates.
    fn place_stops(&self) -> Vec<PlacedStop> {
        let mut rng = self.rng(Stream::Stops);
        let config = self.config;
        let wanted = (config.mean_stops + config.sd_stops * standard_normal(&mut rng)).round();
        let n = (wanted.max(0.0) as usize).clamp(config.min_stops, config.max_stops);
        let zone_count = ((n as f64 / config.stops_per_zone).ceil() as usize)
            .clamp(1, n.min(self.territory.zones.len()));
        let zones = self.zone_run(zone_count, &mut rng);
        let per_zone = self.split_stops(&zones, n, &mut rng);
        let mut ids = two_letter_ids(n + 1, &mut rng);
        let station_id = ids.pop().unwrap_or_default();
        ids.sort_unstable();
        let mut zone_of_stop: Vec<usize> = zones
            .iter()
            .zip(&per_zone)
            .flat_map(|(&z, &k)| std::iter::repeat_n(z, k))
            .collect();
        // Ids are random, so the zones must not follow id order: shuffle the pairing.
        shuffle(&mut zone_of_stop, &mut rng);
        let mut out = Vec::with_capacity(n + 1);
        out.push(PlacedStop {
            xy: self.territory.station_xy,
            stop: SynthStop {
                id: station_id,
                location: self.territory.to_lat_lng(self.territory.station_xy),
                zone_id: None,
                zone: None,
                service_time_s: 0.0,
                time_window: None,
                packages: Vec::new(),
            },
        });
        for (id, zone) in ids.into_iter().zip(zone_of_stop) {
            let xy = self.territory.address(zone, &mut rng);
            let withheld = rng.gen_bool(config.unzoned_rate);
            out.push(PlacedStop {
                xy,
                stop: SynthStop {
                    id,
                    location: self.territory.to_lat_lng(xy),
                    zone_id: (!withheld).then(|| self.territory.zones[zone].id.clone()),
                    zone: Some(zone),
                    service_time_s: 0.0,
                    time_window: None,
                    packages: Vec::new(),
                },
            });
        }
        out
    }

    /// A run of `count` consecutive zones of the station's preferred order: a strip of the
    /// territory. Runs start anywhere, so the routes of a station overlap and every
    /// preferred transition recurs across them (about `routes x count / zones` times).
    fn zone_run(&self, count: usize, rng: &mut Rng) -> Vec<usize> {
        let order = self.territory.preferred_order();
        let count = count.min(order.len());
        let start = rng.gen_range(0..=order.len() - count);
        order[start..start + count].to_vec()
    }

    /// Stops per zone: one each, the rest in proportion to the zones' densities.
    fn split_stops(&self, zones: &[usize], n: usize, rng: &mut Rng) -> Vec<usize> {
        let mut counts = vec![1usize; zones.len()];
        let mut cumulative = Vec::with_capacity(zones.len());
        let mut total = 0.0;
        for &z in zones {
            total += self.territory.zones[z].density * rng.gen_range(0.5..1.5);
            cumulative.push(total);
        }
        for _ in zones.len()..n {
            let x = rng.gen_range(0.0..total);
            let k = cumulative.partition_point(|&c| c <= x).min(zones.len() - 1);
            counts[k] += 1;
        }
        counts
    }

    /// The driven order and its stray score.
    fn drive(&self, nodes: &[PlacedStop], travel: &[f64], sloppiness: f64) -> (Vec<usize>, f64) {
        let mut rng = self.rng(Stream::Drive);
        let visits = self.zone_visits(nodes, sloppiness, &mut rng);
        let n = nodes.len();
        let local_swap = 0.03 + 0.25 * sloppiness;
        let mut driven = Vec::with_capacity(n);
        driven.push(0);
        let mut local_swaps = 0usize;
        for visit in &visits {
            let start = driven.len();
            nearest_neighbour_path(
                *driven.last().unwrap_or(&0),
                &visit.nodes,
                travel,
                n,
                &mut driven,
            );
            let mut k = start;
            while k + 1 < driven.len() {
                if rng.gen_bool(local_swap) {
                    driven.swap(k, k + 1);
                    local_swaps += 1;
                    k += 1;
                }
                k += 1;
            }
        }
        let stray = self.stray(nodes, &visits, local_swaps);
        (driven, stray)
    }

    /// The route's zones in preferred order, perturbed: neighbouring zones swapped now and
    /// then, and a zone split into two visits now and then (a re-entered zone).
    fn zone_visits(&self, nodes: &[PlacedStop], sloppiness: f64, rng: &mut Rng) -> Vec<Visit> {
        let t = self.territory;
        let mut zones: Vec<usize> = nodes.iter().filter_map(|s| s.stop.zone).collect();
        zones.sort_unstable_by_key(|&z| t.rank(z));
        zones.dedup();
        let swap = 0.03 + 0.3 * sloppiness;
        let mut k = 0;
        while k + 1 < zones.len() {
            if rng.gen_bool(swap) {
                zones.swap(k, k + 1);
                k += 1;
            }
            k += 1;
        }
        let mut visits: Vec<Visit> = zones
            .iter()
            .map(|&zone| Visit {
                zone,
                nodes: (1..nodes.len())
                    .filter(|&i| nodes[i].stop.zone == Some(zone))
                    .collect(),
            })
            .collect();
        let reenter = 0.02 + 0.18 * sloppiness;
        let mut k = 0;
        while k + 2 < visits.len() {
            if visits[k].nodes.len() >= 4 && rng.gen_bool(reenter) {
                let later = split_off_far_side(&mut visits[k].nodes, nodes, rng);
                let at = (k + 2 + rng.gen_range(0..2)).min(visits.len());
                visits.insert(
                    at,
                    Visit {
                        zone: visits[k].zone,
                        nodes: later,
                    },
                );
                k = at;
            }
            k += 1;
        }
        visits
    }

    /// Share of zone-level moves that leave the preferred order (plus a smaller weight for
    /// within-zone swaps), per zone of the route.
    fn stray(&self, nodes: &[PlacedStop], visits: &[Visit], local_swaps: usize) -> f64 {
        let t = self.territory;
        let mut ranked: Vec<usize> = visits.iter().map(|v| v.zone).collect();
        ranked.sort_unstable_by_key(|&z| t.rank(z));
        ranked.dedup();
        let position = |zone: usize| ranked.iter().position(|&z| z == zone).unwrap_or(0) as i64;
        let mut previous = -1i64;
        let mut off = 0usize;
        for visit in visits {
            let p = position(visit.zone);
            off += usize::from(p != previous + 1);
            previous = p;
        }
        off += usize::from(previous != ranked.len() as i64 - 1);
        let stops = nodes.len().saturating_sub(1).max(1) as f64;
        (off as f64 + 2.0 * local_swaps as f64 * ranked.len() as f64 / stops)
            / (ranked.len() + 1) as f64
    }

    fn add_packages(&self, nodes: &mut [PlacedStop], day: i64, departure_s: u32) {
        let mut rng = self.rng(Stream::Packages);
        let day_start = day * 86_400;
        for placed in nodes.iter_mut().skip(1) {
            let stop = &mut placed.stop;
            stop.service_time_s = (rng.gen_range(3.0f64..5.8).exp() * 10.0).round() / 10.0;
            if rng.gen_bool(self.config.time_window_rate) {
                let from_hour = i64::from(departure_s / 3600) + rng.gen_range(0..4);
                let start = day_start + from_hour * 3600;
                stop.time_window = Some((start, start + rng.gen_range(2..=8) * 3600));
            }
            let count = 1 + geometric(&mut rng, 0.55).min(19);
            stop.packages = (0..count)
                .map(|_| SynthPackage {
                    id: format!("PackageID_{}", uuid(&mut rng)),
                    scan_status: scan_status(rng.gen()),
                    dimensions_cm: [
                        tenth(rng.gen_range(10.0..50.0)),
                        tenth(rng.gen_range(1.0..30.0)),
                        tenth(rng.gen_range(8.0..40.0)),
                    ],
                })
                .collect();
        }
    }
}

struct PlacedStop {
    xy: (f64, f64),
    stop: SynthStop,
}

/// Appends `nodes` to `out` in nearest-neighbour order from `from` (ties to the lower node).
fn nearest_neighbour_path(
    from: usize,
    nodes: &[usize],
    travel: &[f64],
    n: usize,
    out: &mut Vec<usize>,
) {
    let mut left = nodes.to_vec();
    let mut current = from;
    while !left.is_empty() {
        let (k, _) = left
            .iter()
            .enumerate()
            .min_by(|a, b| travel[current * n + a.1].total_cmp(&travel[current * n + b.1]))
            .unwrap_or((0, &0));
        current = left.remove(k);
        out.push(current);
    }
}

/// Splits a zone's stops along a random direction: the far side is delivered on a second
/// visit (how a re-entered zone arises: the driver crosses the zone and comes back).
fn split_off_far_side(
    zone_nodes: &mut Vec<usize>,
    nodes: &[PlacedStop],
    rng: &mut Rng,
) -> Vec<usize> {
    let angle: f64 = rng.gen_range(0.0..std::f64::consts::TAU);
    let (s, c) = angle.sin_cos();
    let key = |i: usize| nodes[i].xy.0 * c + nodes[i].xy.1 * s;
    zone_nodes.sort_by(|&a, &b| key(a).total_cmp(&key(b)));
    let keep = zone_nodes.len() / 2 + rng.gen_range(0..=zone_nodes.len() / 4);
    zone_nodes.split_off(keep.max(1))
}

fn label_for(noisy_stray: f64) -> Quality {
    if noisy_stray < STRAY_HIGH {
        Quality::High
    } else if noisy_stray < STRAY_MEDIUM {
        Quality::Medium
    } else {
        Quality::Low
    }
}

fn pick_capacity(u: f64) -> f64 {
    let mut acc = 0.0;
    for (capacity, share) in CAPACITIES {
        acc += share;
        if u < acc {
            return capacity;
        }
    }
    CAPACITIES[0].0
}

fn scan_status(u: f64) -> &'static str {
    if u < 0.985 {
        "DELIVERED"
    } else if u < 0.997 {
        "DELIVERY_ATTEMPTED"
    } else {
        "REJECTED"
    }
}

fn tenth(v: f64) -> f64 {
    (v * 10.0).round() / 10.0
}

/// Failures before the first success, success probability `p`.
fn geometric(rng: &mut Rng, p: f64) -> usize {
    let mut k = 0;
    while !rng.gen_bool(p) {
        k += 1;
    }
    k
}

fn shuffle<T>(items: &mut [T], rng: &mut Rng) {
    for i in (1..items.len()).rev() {
        items.swap(i, rng.gen_range(0..=i));
    }
}

/// `count` distinct ids of two uppercase letters (`NA` included among the candidates).
fn two_letter_ids(count: usize, rng: &mut Rng) -> Vec<String> {
    let mut all: Vec<u16> = (0..26 * 26).collect();
    for i in 0..count.min(all.len()) {
        let j = rng.gen_range(i..all.len());
        all.swap(i, j);
    }
    all[..count.min(all.len())]
        .iter()
        .map(|&k| {
            let bytes = [b'A' + (k / 26) as u8, b'A' + (k % 26) as u8];
            String::from_utf8_lossy(&bytes).into_owned()
        })
        .collect()
}

/// A UUID-shaped random hex string (8-4-4-4-12).
fn uuid(rng: &mut Rng) -> String {
    let v: u128 = rng.gen();
    let h = format!("{v:032x}");
    format!(
        "{}-{}-{}-{}-{}",
        &h[..8],
        &h[8..12],
        &h[12..16],
        &h[16..20],
        &h[20..]
    )
}

#[cfg(test)]
mod tests;
