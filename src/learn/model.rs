//! The model artifact: one versioned JSON document with the per-station zone models and
//! weights, every parameter, a summary of the training data and held-out metrics.

use super::instance::DEFAULT_SPEED_MPS;
use super::options::{Stage1Setting, Stage2Setting, TrainOptions};
use super::reference::{
    ReferenceParams, ReferenceRoute, ReferenceWeighting, DEFAULT_REFERENCES, MAX_REFERENCES,
};
use super::split::chronological_key;
use super::stage1::{EXTRA_FEATURES, STAGE1_FEATURES};
use super::stop_travel::StraightLineShare;
use super::weights::Weights;
use super::zone_model::{LabelWeights, ZoneModel, ZoneModelParams};
use super::zone_timing::ZoneWindowMethod;
use crate::domain::{HistoricalRoute, RouteZones, ZoneId};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::{Read, Write};
use thiserror::Error;

/// The format this build writes. Bump it on any incompatible change.
///
/// Version 7: a station may carry how stage 1 keeps its zone windows
/// (`zone_window_method`, chosen by validation with the lateness weight); a version-6
/// reader would ignore it and search, which on stations whose drivers detour turns tours
/// around.
///
/// Version 6: a station may carry the lateness weight validation chose on its history with
/// windows (`lateness_weight`); a version-5 reader would ignore it and weigh lateness at the
/// default.
///
/// Version 5: stage 2's travel term mixes in the straight line (`params.straight_line_share`,
/// [`super::stop_travel`]); a version-4 reader would ignore it and plan the stops on
/// driving times alone, with weights validated on the mix. Version-4 files read with the
/// share at 0, and so route as they did.
///
/// Version 4: stage 1 has eight weights beyond the paper's two (`block_step`, the same
/// letter in the next numbered block, is new); a version-3 reader would reject the longer
/// list. Version-3 files read with `block_step` at 0, and so route as they did.
///
/// Version 3: a station keeps its driven zone orders (`references`), and stage 1 has
/// seven weights beyond the paper's two (`stage1_extra`; four new: same and adjacent
/// super-zone, the reference routes' next and before); a version-2 reader would reject the
/// longer weight list. Version-2 files read with the new weights at 0, as they routed.
///
/// Version 2: a station's stage-1 setting may carry the pseudo-count its weights were
/// learned with, which routing must use; a build that read version 1 only would ignore it
/// and route with the wrong alpha, so it must refuse these files.
pub const FORMAT_VERSION: u32 = 7;

/// The oldest format this build still reads. A version-1 file has no per-station alpha
/// and routes exactly as it did.
pub const OLDEST_READABLE_VERSION: u32 = 1;

#[derive(Debug, Error)]
pub enum ModelError {
    #[error("model format_version {found} is not supported (this build reads versions {OLDEST_READABLE_VERSION} to {expected}); retrain the model")]
    WrongVersion { found: u64, expected: u32 },
    #[error("model document has no numeric `format_version` field")]
    MissingVersion,
    #[error("model document is not valid: {0}")]
    Json(#[from] serde_json::Error),
    #[error("model I/O failed: {0}")]
    Io(#[from] std::io::Error),
    /// Parameters no checked training writes ([`ModelParams::check`]).
    #[error("model parameters are out of bounds: {0}")]
    Params(#[source] super::error::LearnError),
}

/// Parameters that shape the features (fixed at training, used again when routing).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ModelParams {
    pub zone_model: ZoneModelParams,
    /// Great-circle speed for routes without a travel matrix (m/s).
    pub speed_mps: f64,
    /// How many of the station's most similar driven routes stage 1's reference features
    /// average ([`super::reference`]).
    #[serde(default = "default_reference_routes")]
    pub reference_routes: usize,
    /// How the reference features mix their routes. A model file without it was written
    /// before `confidence` and learned its weights with `share`, which it keeps.
    #[serde(default = "share_weighting")]
    pub reference_weighting: ReferenceWeighting,
    /// The straight line's share in stage 2's travel term ([`super::stop_travel`]). A model
    /// file without it (before format 5) learned its stage-2 weights on driving times alone.
    #[serde(default = "StraightLineShare::written_before_the_share")]
    pub straight_line_share: StraightLineShare,
}

fn default_reference_routes() -> usize {
    DEFAULT_REFERENCES
}

fn share_weighting() -> ReferenceWeighting {
    ReferenceWeighting::Share
}

impl ModelParams {
    /// The reference features' parameters.
    pub fn references(&self) -> ReferenceParams {
        ReferenceParams {
            count: self.reference_routes,
            weighting: self.reference_weighting,
        }
    }
}

impl Default for ModelParams {
    fn default() -> Self {
        ModelParams {
            zone_model: ZoneModelParams::default(),
            speed_mps: DEFAULT_SPEED_MPS,
            reference_routes: DEFAULT_REFERENCES,
            reference_weighting: ReferenceWeighting::Confidence,
            straight_line_share: StraightLineShare::DEFAULT,
        }
    }
}

/// What one station learned.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StationModel {
    pub zone_model: ZoneModel,
    pub weights: Weights,
    /// Training routes of this station (all, whatever their label weight).
    pub routes: usize,
    /// The stage-1 perceptron setting chosen on validation, when training chose one.
    #[serde(default)]
    pub stage1_setting: Option<Stage1Setting>,
    /// The stage-2 setting chosen on validation, when training chose one.
    #[serde(default)]
    pub stage2_setting: Option<Stage2Setting>,
    /// The zone orders of the station's driven routes with a nonzero label weight, by route
    /// id: the reference routes of stage 1 (empty in models written before them).
    #[serde(default)]
    pub references: Vec<ReferenceRoute>,
    /// Under `soft` windows, seconds of travel a second of lateness costs on this
    /// station's routes: the weight validation chose on its history with windows
    /// (`None`: no windowed history, and routing uses
    /// [`super::timing::LATENESS_WEIGHT`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lateness_weight: Option<f64>,
    /// How stage 1 keeps zone windows on this station's routes: the method validation
    /// chose with the lateness weight (`None`: no windowed history, and routing searches).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub zone_window_method: Option<ZoneWindowMethod>,
}

impl StationModel {
    /// Counts only: the zone model of a station's driven routes (label-weighted), default
    /// weights, no settings.
    pub fn from_routes(routes: &[&HistoricalRoute], labels: &LabelWeights) -> Self {
        let mut zone_model = ZoneModel::new();
        let mut dated = Vec::new();
        for route in routes {
            let cycle = driven_zone_cycle(route);
            let weight = labels.weight(route.label());
            zone_model.add_cycle(&cycle, weight);
            if weight > 0.0 {
                dated.push((chronological_key(route), cycle));
            }
        }
        // The latest MAX_REFERENCES (the key ends with the route id: no ties).
        dated.sort_by(|a, b| b.0.cmp(&a.0));
        dated.truncate(MAX_REFERENCES);
        let mut references: Vec<ReferenceRoute> = dated
            .into_iter()
            .map(|((_, _, id), cycle)| ReferenceRoute {
                route_id: id.to_owned(),
                zones: cycle.into_iter().skip(1).collect(),
            })
            .collect();
        // By id, so that the choice among equally similar routes does not depend on the
        // order the routes came in (file, database, or another replica).
        references.sort_by(|a, b| a.route_id.cmp(&b.route_id));
        StationModel {
            zone_model,
            weights: Weights::default(),
            routes: routes.len(),
            stage1_setting: None,
            stage2_setting: None,
            references,
            lateness_weight: None,
            zone_window_method: None,
        }
    }

    /// The zone-model parameters this station routes with: `base` with the pseudo-count
    /// its stage-1 weights were learned with (validation may choose one per station).
    pub fn zone_params(&self, base: &ZoneModelParams) -> ZoneModelParams {
        let mut params = *base;
        if let Some(alpha) = self.stage1_setting.and_then(|s| s.alpha) {
            params.alpha = alpha;
        }
        params
    }
}

/// The training data, summarised.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TrainingSummary {
    pub routes: usize,
    /// Routes per station code.
    pub stations: BTreeMap<String, usize>,
    /// Routes per label (`High`, `Medium`, `Low`, `none`).
    pub labels: BTreeMap<String, usize>,
    pub first_date: Option<String>,
    pub last_date: Option<String>,
}

impl TrainingSummary {
    /// The summary of some routes.
    pub fn of(routes: &[&HistoricalRoute]) -> Self {
        let mut summary = TrainingSummary {
            routes: routes.len(),
            ..TrainingSummary::default()
        };
        for route in routes {
            *summary
                .stations
                .entry(route.instance().station().code().to_owned())
                .or_insert(0) += 1;
            let label = route.label().map_or("none", |q| q.as_str());
            *summary.labels.entry(label.to_owned()).or_insert(0) += 1;
            let date = route.instance().date().map(|d| d.to_string());
            summary.widen(date.clone(), date);
        }
        summary
    }

    /// Adds another summary's routes (summaries of disjoint route sets).
    pub fn merge(&mut self, other: &TrainingSummary) {
        self.routes += other.routes;
        for (code, n) in &other.stations {
            *self.stations.entry(code.clone()).or_insert(0) += n;
        }
        for (label, n) in &other.labels {
            *self.labels.entry(label.clone()).or_insert(0) += n;
        }
        self.widen(other.first_date.clone(), other.last_date.clone());
    }

    fn widen(&mut self, first: Option<String>, last: Option<String>) {
        if let Some(date) = first {
            if self.first_date.as_ref().is_none_or(|d| &date < d) {
                self.first_date = Some(date);
            }
        }
        if let Some(date) = last {
            if self.last_date.as_ref().is_none_or(|d| &date > d) {
                self.last_date = Some(date);
            }
        }
    }
}

/// The model artifact: per-station models, the parameters they were built with, and the
/// weights for a station never seen. Its fields are read through accessors and changed only
/// through the constructors and methods below, which keep the fallback the route-weighted
/// mean of the trained stations' weights (a station added by
/// [`Model::add_pooled_station`] borrows that mean rather than joining it).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Model {
    format_version: u32,
    params: ModelParams,
    stations: BTreeMap<String, StationModel>,
    /// Weights for a station the model has never seen (route-weighted mean of stations').
    fallback: Weights,
    training: TrainingSummary,
    /// The options training ran with (`None` for a counts-only model).
    train_options: Option<TrainOptions>,
    /// Held-out metrics, filled by `evaluate` (e.g. `sop.stop_score`).
    metrics: BTreeMap<String, f64>,
}

#[cfg(test)]
impl Model {
    /// The model as if trained with `options`, its fallback weights set by hand (for tests
    /// of what routing makes of them: they need not agree with the stations).
    pub(crate) fn trained_by_hand(mut self, options: TrainOptions, fallback: Weights) -> Self {
        self.train_options = Some(options);
        self.fallback = fallback;
        self
    }
}

/// The routes of each station, by code.
pub fn routes_by_station(routes: &[HistoricalRoute]) -> BTreeMap<&str, Vec<&HistoricalRoute>> {
    let mut out: BTreeMap<&str, Vec<&HistoricalRoute>> = BTreeMap::new();
    for route in routes {
        out.entry(route.instance().station().code())
            .or_default()
            .push(route);
    }
    out
}

/// The zone cycle of a driven route: the station's zone node, then the zones in order of
/// first visit (the return to the station is implied).
pub fn driven_zone_cycle(route: &HistoricalRoute) -> Vec<ZoneId> {
    RouteZones::of(route.instance()).sequence_names(route.driven())
}

impl Model {
    /// No stations yet (what the constructors fill).
    pub fn empty(params: ModelParams) -> Self {
        Model {
            format_version: FORMAT_VERSION,
            params,
            stations: BTreeMap::new(),
            fallback: Weights::default(),
            training: TrainingSummary::default(),
            train_options: None,
            metrics: BTreeMap::new(),
        }
    }

    /// Counts only: zone models from the history, default weights everywhere.
    pub fn from_history(routes: &[HistoricalRoute], params: ModelParams) -> Self {
        let mut model = Model::empty(params);
        for (code, station_routes) in routes_by_station(routes) {
            let station = StationModel::from_routes(&station_routes, &params.zone_model.labels);
            model.training.merge(&TrainingSummary::of(&station_routes));
            model.stations.insert(code.to_owned(), station);
        }
        model
    }

    /// A trained model of the given stations (code, model, summary of its routes): the
    /// fallback weights their route-weighted mean, the summaries merged, and the options
    /// training ran with. The order of `stations` does not matter.
    pub fn trained(
        params: ModelParams,
        stations: impl IntoIterator<Item = (String, StationModel, TrainingSummary)>,
        options: &TrainOptions,
    ) -> Self {
        let mut model = Model::empty(params);
        for (code, station, summary) in stations {
            model.training.merge(&summary);
            model.stations.insert(code, station);
        }
        model.update_fallback();
        model.train_options = Some(options.clone());
        model
    }

    pub fn format_version(&self) -> u32 {
        self.format_version
    }

    pub fn params(&self) -> &ModelParams {
        &self.params
    }

    /// The stations' models, by code.
    pub fn stations(&self) -> &BTreeMap<String, StationModel> {
        &self.stations
    }

    /// Weights for a station the model has never seen: the route-weighted mean of the
    /// trained stations' weights (the defaults for a counts-only model).
    pub fn fallback(&self) -> &Weights {
        &self.fallback
    }

    pub fn training(&self) -> &TrainingSummary {
        &self.training
    }

    /// The options training ran with (`None` for a counts-only model).
    pub fn train_options(&self) -> Option<&TrainOptions> {
        self.train_options.as_ref()
    }

    /// Held-out metrics, filled by `evaluate` and `train` (e.g. `sop.stop_score`).
    pub fn metrics(&self) -> &BTreeMap<String, f64> {
        &self.metrics
    }

    /// Records a held-out metric (replacing one of the same name).
    pub fn set_metric(&mut self, name: impl Into<String>, value: f64) {
        self.metrics.insert(name.into(), value);
    }

    /// Adds a station the model has not trained, from its own routes
    /// ([`Model::pooled_station`]). Its weights are the fallback, which stays the mean of
    /// the trained stations.
    pub fn add_pooled_station(&mut self, code: impl Into<String>, routes: &[&HistoricalRoute]) {
        let station = self.pooled_station(routes);
        self.stations.insert(code.into(), station);
    }

    /// Sets the fallback weights to the route-weighted mean of the stations' weights.
    fn update_fallback(&mut self) {
        let total: usize = self.stations.values().map(|s| s.routes).sum();
        if total == 0 {
            return;
        }
        let mut mean = Weights {
            stage1: [0.0; 2],
            stage2: [0.0; 7],
            stage1_extra: [0.0; EXTRA_FEATURES],
        };
        let mut stage1 = [0.0; STAGE1_FEATURES];
        for s in self.stations.values() {
            let share = s.routes as f64 / total as f64;
            // Stage 1's argmin does not change with the weights' scale, and stations
            // trained from a zero start end at different scales: mix directions (unit L1
            // norm), not raw vectors, so that each station counts by its routes only.
            let w = s.weights.stage1_all();
            let norm: f64 = w.iter().map(|v| v.abs()).sum();
            let scale = if norm > 0.0 { share / norm } else { 0.0 };
            for (m, v) in stage1.iter_mut().zip(w) {
                *m += scale * v;
            }
            for (m, w) in mean.stage2.iter_mut().zip(&s.weights.stage2) {
                *m += share * w;
            }
        }
        mean.set_stage1_all(stage1);
        self.fallback = mean;
    }

    /// The stage-1 weights for a station with no history at all: the pooled directions (the
    /// fallback) of a trained model, used on the features that need no history (distances,
    /// zone-id indicators). `None` for a model that trained no station (counts only, or
    /// empty): there stage 1 orders an unseen station's zones by distance. Measured with
    /// `evaluate --split leave-station-out`, the pooled weights route a station with no
    /// history clearly closer to its drivers than distance alone
    /// (docs/research/2026-12-18-session-7-station-without-history.md, "A station with no
    /// history").
    pub fn pooled_stage1(&self) -> Option<[f64; STAGE1_FEATURES]> {
        let w = self.fallback.stage1_all();
        let trained = self.train_options.is_some() && !self.stations.is_empty();
        (trained && w.iter().any(|&v| v > 0.0)).then_some(w)
    }

    /// A station the model has not trained, from its own routes: their counts and
    /// reference routes, with the weights pooled over the trained stations (the fallback,
    /// their route-weighted mean) and the pseudo-count most of their routes were learned
    /// with (the weights are calibrated to it). How a new station borrows what the others
    /// learned; `evaluate --split leave-station-out` measures it.
    pub fn pooled_station(&self, routes: &[&HistoricalRoute]) -> StationModel {
        let mut station = StationModel::from_routes(routes, &self.params.zone_model.labels);
        station.weights = self.fallback;
        station.stage1_setting = self.pooled_stage1_setting();
        station
    }

    /// Adds, unchanged, the stations of `other` this model does not hold, and recomputes
    /// the fallback over all of them; returns their codes. How a training of some stations
    /// keeps the rest of the model it replaces: a station's model depends only on its own
    /// routes, so a kept station routes as it did (with this model's `params`).
    pub fn keep_stations_of(&mut self, other: &Model) -> Vec<String> {
        let mut kept = Vec::new();
        for (code, station) in &other.stations {
            if !self.stations.contains_key(code) {
                self.stations.insert(code.clone(), station.clone());
                kept.push(code.clone());
            }
        }
        if !kept.is_empty() {
            self.update_fallback();
        }
        kept
    }

    /// The trained stations' stage-1 setting with the most routes behind its pseudo-count
    /// (ties: the smaller pseudo-count, so the choice does not depend on station order).
    fn pooled_stage1_setting(&self) -> Option<Stage1Setting> {
        let mut routes_by_alpha: Vec<(f64, usize, Stage1Setting)> = Vec::new();
        for s in self.stations.values() {
            let Some(setting) = s.stage1_setting else {
                continue;
            };
            let alpha = setting.alpha.unwrap_or(self.params.zone_model.alpha);
            match routes_by_alpha.iter_mut().find(|(a, _, _)| *a == alpha) {
                Some(entry) => entry.1 += s.routes,
                None => routes_by_alpha.push((alpha, s.routes, setting)),
            }
        }
        routes_by_alpha
            .into_iter()
            .max_by(|a, b| a.1.cmp(&b.1).then(b.0.total_cmp(&a.0)))
            .map(|(_, _, setting)| setting)
    }

    pub fn to_writer(&self, writer: impl Write) -> Result<(), ModelError> {
        serde_json::to_writer(writer, self)?;
        Ok(())
    }

    /// Reads a model, rejecting any other format version before reading the rest.
    pub fn from_reader(reader: impl Read) -> Result<Self, ModelError> {
        let value: serde_json::Value = serde_json::from_reader(reader)?;
        let found = value
            .get("format_version")
            .and_then(serde_json::Value::as_u64)
            .ok_or(ModelError::MissingVersion)?;
        let readable = u64::from(OLDEST_READABLE_VERSION)..=u64::from(FORMAT_VERSION);
        if !readable.contains(&found) {
            return Err(ModelError::WrongVersion {
                found,
                expected: FORMAT_VERSION,
            });
        }
        let model: Model = serde_json::from_value(value)?;
        model.check()?;
        Ok(model)
    }

    /// A read model holds only what checked training writes: its parameters pass
    /// [`ModelParams::check`] and every station's chosen pseudo-count is one validation may
    /// try, so routing never sees a negative one.
    fn check(&self) -> Result<(), ModelError> {
        self.params.check().map_err(ModelError::Params)?;
        for station in self.stations.values() {
            let params = station.zone_params(&self.params.zone_model);
            let mut chosen = self.params;
            chosen.zone_model = params;
            chosen.check().map_err(ModelError::Params)?;
            station.check().map_err(ModelError::Params)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domain::Date;
    use crate::learn::testutil::{history, renamed, route};

    #[test]
    fn counts_the_driven_zone_cycles_and_summarises_the_data() {
        let routes = history();
        let model = Model::from_history(&routes, ModelParams::default());
        let station = &model.stations["DTS1"];
        assert_eq!(station.routes, routes.len());
        assert_eq!(model.training.routes, routes.len());
        assert_eq!(model.training.first_date.as_deref(), Some("2018-07-01"));
        assert_eq!(model.training.last_date.as_deref(), Some("2018-07-04"));
        assert_eq!(model.training.labels["High"], 3);
        assert_eq!(model.training.labels["Medium"], 1);
        // Every route leaves the station for A-1.1A first.
        assert_eq!(
            station.zone_model.count(0, "station:DTS1", "A-1.1A"),
            routes.len() as f64
        );
    }

    #[test]
    fn a_station_keeps_its_latest_routes_as_references_and_counts_them_all() {
        let extra = 5;
        // Route ids run against time: r0000 is the latest, so the cap cannot be by id.
        let routes: Vec<HistoricalRoute> = (0..MAX_REFERENCES + extra)
            .map(|k| {
                let r = route(1);
                let mut instance = renamed(r.instance(), &format!("r{k:04}"), None);
                let day = i64::try_from(MAX_REFERENCES + extra - k).unwrap();
                instance.set_date(Some(Date::of_unix(day * 86_400)));
                r.with_instance(instance).unwrap()
            })
            .collect();
        let refs: Vec<&HistoricalRoute> = routes.iter().collect();
        let station = StationModel::from_routes(&refs, &LabelWeights::default());
        assert_eq!(station.routes, MAX_REFERENCES + extra);
        assert_eq!(station.zone_model.routes(), MAX_REFERENCES + extra);
        assert_eq!(station.references.len(), MAX_REFERENCES);
        let ids: Vec<&str> = station
            .references
            .iter()
            .map(|r| r.route_id.as_str())
            .collect();
        assert_eq!(ids.first(), Some(&"r0000"));
        assert_eq!(ids.last(), Some(&"r0999"));
        assert!(ids.windows(2).all(|w| w[0] < w[1]));
        // The input order does not matter.
        let reversed: Vec<&HistoricalRoute> = routes.iter().rev().collect();
        let again = StationModel::from_routes(&reversed, &LabelWeights::default());
        assert_eq!(again.references, station.references);
    }

    #[test]
    fn a_pooled_station_has_its_own_counts_and_references_and_the_pooled_weights() {
        let routes = history();
        let mut model = Model::from_history(&routes[..2], ModelParams::default());
        let mut other = model.stations["DTS1"].clone();
        other.weights.stage1 = [3.0, 5.0];
        other.routes = 6;
        other.stage1_setting = Some(Stage1Setting {
            rate: 0.01,
            epochs: 3,
            averaged: false,
            alpha: Some(10.0),
        });
        let mut small = other.clone();
        small.routes = 2;
        small.stage1_setting = Some(Stage1Setting {
            alpha: Some(0.1),
            ..small.stage1_setting.unwrap()
        });
        small.weights.stage1 = [1.0, 1.0];
        model.stations.insert("BIG".into(), other);
        model.stations.insert("SMALL".into(), small);
        model.stations.remove("DTS1");
        model.update_fallback();
        let own: Vec<&HistoricalRoute> = routes[2..].iter().collect();
        let pooled = model.pooled_station(&own);
        assert_eq!(pooled.routes, own.len());
        assert_eq!(pooled.references.len(), own.len());
        assert_eq!(pooled, {
            let mut expected = StationModel::from_routes(&own, &LabelWeights::default());
            expected.weights = model.fallback;
            expected.stage1_setting = model.stations["BIG"].stage1_setting;
            expected
        });
        // Route-weighted directions: 6/8 * (3, 5)/8 + 2/8 * (1, 1)/2.
        let expected = [0.75 * 3.0 / 8.0 + 0.25 * 0.5, 0.75 * 5.0 / 8.0 + 0.25 * 0.5];
        assert!((pooled.weights.stage1[0] - expected[0]).abs() < 1e-12);
        assert!((pooled.weights.stage1[1] - expected[1]).abs() < 1e-12);
        assert_eq!(pooled.stage1_setting.and_then(|s| s.alpha), Some(10.0));
    }

    #[test]
    fn keeping_another_models_stations_adds_only_the_missing_ones_and_repools() {
        let routes = history();
        let mut old = Model::from_history(&routes, ModelParams::default());
        let mut a = old.stations["DTS1"].clone();
        a.weights.stage1 = [1.0, 0.0];
        let mut b = a.clone();
        b.weights.stage1 = [0.0, 1.0];
        old.stations.insert("A".into(), a.clone());
        old.stations.insert("B".into(), b.clone());
        let mut new = Model::from_history(&routes, ModelParams::default());
        let mut retrained = b.clone();
        retrained.weights.stage1 = [2.0, 2.0];
        new.stations.insert("B".into(), retrained.clone());
        new.update_fallback();
        let before = new.fallback;
        assert_eq!(new.keep_stations_of(&old), ["A"]);
        assert_eq!(new.stations["A"], a);
        assert_eq!(
            new.stations["B"], retrained,
            "a trained station is never replaced"
        );
        assert_ne!(
            new.fallback, before,
            "the fallback is pooled over the kept station too"
        );
        let mut again = new.clone();
        again.update_fallback();
        assert_eq!(again.fallback, new.fallback);
        assert!(new.keep_stations_of(&old).is_empty());
    }

    #[test]
    fn round_trips_through_json_and_rejects_another_version() {
        let mut model = Model::from_history(&history(), ModelParams::default());
        model.metrics.insert("sop.stop_score".into(), 0.05);
        let mut bytes = Vec::new();
        model.to_writer(&mut bytes).unwrap();
        let back = Model::from_reader(bytes.as_slice()).unwrap();
        assert_eq!(back, model);

        let mut value: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
        value["format_version"] = serde_json::json!(99);
        let err = Model::from_reader(value.to_string().as_bytes()).unwrap_err();
        assert!(matches!(
            err,
            ModelError::WrongVersion {
                found: 99,
                expected: FORMAT_VERSION
            }
        ));
        assert!(err.to_string().contains("format_version 99"));
        // A version-1 file (no per-station alpha) still reads.
        value["format_version"] = serde_json::json!(1);
        let old = Model::from_reader(value.to_string().as_bytes()).unwrap();
        assert_eq!(old.format_version, 1);
        assert!(matches!(
            Model::from_reader(&b"{\"stations\": {}}"[..]).unwrap_err(),
            ModelError::MissingVersion
        ));
    }

    #[test]
    fn a_version_2_file_reads_without_references_and_with_the_new_weights_at_zero() {
        let model = Model::from_history(&history(), ModelParams::default());
        assert!(!model.stations["DTS1"].references.is_empty());
        let mut value = serde_json::to_value(&model).unwrap();
        // A version-2 file: no references, three extra weights, no reference count.
        value["format_version"] = serde_json::json!(2);
        value["params"]
            .as_object_mut()
            .unwrap()
            .remove("reference_routes");
        value["params"]
            .as_object_mut()
            .unwrap()
            .remove("reference_weighting");
        let station = &mut value["stations"]["DTS1"];
        station.as_object_mut().unwrap().remove("references");
        station["weights"]["stage1_extra"] = serde_json::json!([0.1, 0.2, 0.3]);
        let old = Model::from_reader(value.to_string().as_bytes()).unwrap();
        let s = &old.stations["DTS1"];
        assert!(s.references.is_empty());
        assert_eq!(s.weights.stage1_extra[..3], [0.1, 0.2, 0.3]);
        assert!(s.weights.stage1_extra[3..].iter().all(|&w| w == 0.0));
        assert_eq!(old.params.reference_routes, DEFAULT_REFERENCES);
        assert_eq!(old.params.reference_weighting, ReferenceWeighting::Share);
    }

    #[test]
    fn a_version_3_file_reads_with_the_block_step_weight_at_zero() {
        let model = Model::from_history(&history(), ModelParams::default());
        let mut value = serde_json::to_value(&model).unwrap();
        value["format_version"] = serde_json::json!(3);
        let seven = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7];
        value["stations"]["DTS1"]["weights"]["stage1_extra"] = serde_json::json!(seven);
        let old = Model::from_reader(value.to_string().as_bytes()).unwrap();
        let w = &old.stations["DTS1"].weights.stage1_extra;
        assert_eq!(w[..7], seven);
        assert_eq!(w[7], 0.0);
        assert_eq!(crate::learn::stage1::EXTRA_FEATURE_NAMES[7], "block_step");
    }

    #[test]
    fn a_station_lateness_weight_is_read_back_and_checked() {
        let model = Model::from_history(&history(), ModelParams::default());
        let mut value = serde_json::to_value(&model).unwrap();
        // Without one, a station writes no field (and reads back as none).
        assert!(value["stations"]["DTS1"].get("lateness_weight").is_none());
        value["stations"]["DTS1"]["lateness_weight"] = serde_json::json!(0.1);
        let read = Model::from_reader(value.to_string().as_bytes()).unwrap();
        assert_eq!(read.stations["DTS1"].lateness_weight, Some(0.1));
        for bad in [
            serde_json::json!(0.0),
            serde_json::json!(-1.0),
            serde_json::json!(1e7),
        ] {
            value["stations"]["DTS1"]["lateness_weight"] = bad;
            assert!(Model::from_reader(value.to_string().as_bytes()).is_err());
        }
    }

    #[test]
    fn a_station_zone_window_method_is_read_back_and_older_files_search() {
        let model = Model::from_history(&history(), ModelParams::default());
        let mut value = serde_json::to_value(&model).unwrap();
        assert!(value["stations"]["DTS1"]
            .get("zone_window_method")
            .is_none());
        value["stations"]["DTS1"]["zone_window_method"] = serde_json::json!("detours");
        let read = Model::from_reader(value.to_string().as_bytes()).unwrap();
        let method = read.stations["DTS1"].zone_window_method;
        assert_eq!(method, Some(ZoneWindowMethod::Detours));
        let back = serde_json::to_value(&read).unwrap();
        assert_eq!(back["stations"]["DTS1"]["zone_window_method"], "detours");
        value["stations"]["DTS1"]["zone_window_method"] = serde_json::json!("reverse");
        assert!(Model::from_reader(value.to_string().as_bytes()).is_err());
        // A version-6 file has no method and routes as it did: searching.
        value["format_version"] = serde_json::json!(6);
        value["stations"]["DTS1"]
            .as_object_mut()
            .unwrap()
            .remove("zone_window_method");
        let old = Model::from_reader(value.to_string().as_bytes()).unwrap();
        assert_eq!(old.stations["DTS1"].zone_window_method, None);
        let options = crate::learn::RouteOptions::default();
        let station = old.stations.get("DTS1");
        assert_eq!(
            options.zone_window_method_for(station),
            ZoneWindowMethod::Search
        );
    }

    #[test]
    fn a_version_4_file_reads_with_stage_2_on_driving_times_alone() {
        let model = Model::from_history(&history(), ModelParams::default());
        let mut value = serde_json::to_value(&model).unwrap();
        assert_eq!(value["params"]["straight_line_share"], 0.5);
        assert_eq!(value["format_version"], FORMAT_VERSION);
        value["format_version"] = serde_json::json!(4);
        value["params"]
            .as_object_mut()
            .unwrap()
            .remove("straight_line_share");
        let old = Model::from_reader(value.to_string().as_bytes()).unwrap();
        assert_eq!(old.params.straight_line_share, StraightLineShare::NONE);
        // A share outside [0, 1] is refused when the file is read, not when it routes.
        value["params"]["straight_line_share"] = serde_json::json!(1.5);
        let err = Model::from_reader(value.to_string().as_bytes()).unwrap_err();
        assert!(err.to_string().contains("[0, 1]"), "{err}");
    }

    #[test]
    fn a_file_without_a_reference_weighting_keeps_the_one_its_weights_were_learned_with() {
        let model = Model::from_history(&history(), ModelParams::default());
        assert_eq!(
            model.params.reference_weighting,
            ReferenceWeighting::Confidence
        );
        let mut value = serde_json::to_value(&model).unwrap();
        assert_eq!(value["params"]["reference_weighting"], "confidence");
        let again = Model::from_reader(value.to_string().as_bytes()).unwrap();
        assert_eq!(again.params, model.params);
        // A file written before the field existed (format 3 or older) learned with `share`,
        // and keeps it.
        value["params"]
            .as_object_mut()
            .unwrap()
            .remove("reference_weighting");
        let old = Model::from_reader(value.to_string().as_bytes()).unwrap();
        assert_eq!(old.params.reference_weighting, ReferenceWeighting::Share);
    }
}
