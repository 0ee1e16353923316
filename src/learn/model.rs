//! The model artifact: one versioned JSON document with the per-station zone models and
//! weights, every parameter, a summary of the training data and held-out metrics.

use super::instance::{InstanceZones, DEFAULT_SPEED_MPS};
use super::stage2::PAPER_PENALTIES;
use super::train::TrainOptions;
use super::zone_model::{ZoneModel, ZoneModelParams};
use crate::domain::{HistoricalRoute, ZoneId};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::{Read, Write};
use thiserror::Error;

/// The format this build writes and reads. Bump it on any incompatible change.
pub const FORMAT_VERSION: u32 = 1;

#[derive(Debug, Error)]
pub enum ModelError {
    #[error("model format_version {found} is not supported (this build reads version {expected}); retrain the model")]
    WrongVersion { found: u64, expected: u32 },
    #[error("model document has no numeric `format_version` field")]
    MissingVersion,
    #[error("model document is not valid: {0}")]
    Json(#[from] serde_json::Error),
    #[error("model I/O failed: {0}")]
    Io(#[from] std::io::Error),
}

/// The weights of both stages.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Weights {
    /// `(w_d, w_p)`.
    pub stage1: [f64; 2],
    /// `(w0, w_same, w_next, w_next2, w_prev, w_prev2, w_far)`.
    pub stage2: [f64; 7],
}

impl Default for Weights {
    /// Uniform stage-1 weights (markov+distance) and the paper's best penalties.
    fn default() -> Self {
        Weights {
            stage1: [1.0, 1.0],
            stage2: PAPER_PENALTIES,
        }
    }
}

/// Parameters that shape the features (fixed at training, used again when routing).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ModelParams {
    pub zone_model: ZoneModelParams,
    /// Great-circle speed for routes without a travel matrix (m/s).
    pub speed_mps: f64,
}

impl Default for ModelParams {
    fn default() -> Self {
        ModelParams {
            zone_model: ZoneModelParams::default(),
            speed_mps: DEFAULT_SPEED_MPS,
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

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Model {
    pub format_version: u32,
    pub params: ModelParams,
    pub stations: BTreeMap<String, StationModel>,
    /// Weights for a station the model has never seen (route-weighted mean of stations').
    pub fallback: Weights,
    pub training: TrainingSummary,
    /// The options training ran with (`None` for a counts-only model).
    pub train_options: Option<TrainOptions>,
    /// Held-out metrics, filled by `evaluate` (e.g. `sop.stop_score`).
    pub metrics: BTreeMap<String, f64>,
}

/// The zone cycle of a driven route: the station's zone node, then the zones in order of
/// first visit (the return to the station is implied).
pub fn driven_zone_cycle(route: &HistoricalRoute) -> Vec<ZoneId> {
    let zones = InstanceZones::new(&route.instance);
    zones
        .sequence(route.driven())
        .into_iter()
        .map(|z| zones.names()[z].clone())
        .collect()
}

impl Model {
    /// Counts only: zone models from the history, default weights everywhere.
    pub fn from_history(routes: &[HistoricalRoute], params: ModelParams) -> Self {
        let mut stations: BTreeMap<String, StationModel> = BTreeMap::new();
        for route in routes {
            let station = stations
                .entry(route.instance.station.code.clone())
                .or_insert_with(|| StationModel {
                    zone_model: ZoneModel::new(),
                    weights: Weights::default(),
                    routes: 0,
                });
            station.routes += 1;
            let weight = params.zone_model.labels.weight(route.label);
            station
                .zone_model
                .add_cycle(&driven_zone_cycle(route), weight);
        }
        Model {
            format_version: FORMAT_VERSION,
            params,
            stations,
            fallback: Weights::default(),
            training: summarise(routes),
            train_options: None,
            metrics: BTreeMap::new(),
        }
    }

    /// Sets the fallback weights to the route-weighted mean of the stations' weights.
    pub fn update_fallback(&mut self) {
        let total: usize = self.stations.values().map(|s| s.routes).sum();
        if total == 0 {
            return;
        }
        let mut mean = Weights {
            stage1: [0.0; 2],
            stage2: [0.0; 7],
        };
        for s in self.stations.values() {
            let share = s.routes as f64 / total as f64;
            for (m, w) in mean.stage1.iter_mut().zip(&s.weights.stage1) {
                *m += share * w;
            }
            for (m, w) in mean.stage2.iter_mut().zip(&s.weights.stage2) {
                *m += share * w;
            }
        }
        self.fallback = mean;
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
        if found != u64::from(FORMAT_VERSION) {
            return Err(ModelError::WrongVersion {
                found,
                expected: FORMAT_VERSION,
            });
        }
        Ok(serde_json::from_value(value)?)
    }
}

fn summarise(routes: &[HistoricalRoute]) -> TrainingSummary {
    let mut summary = TrainingSummary {
        routes: routes.len(),
        ..TrainingSummary::default()
    };
    for route in routes {
        *summary
            .stations
            .entry(route.instance.station.code.clone())
            .or_insert(0) += 1;
        let label = route.label.map_or("none", |q| q.as_str());
        *summary.labels.entry(label.to_owned()).or_insert(0) += 1;
        if let Some(date) = &route.instance.date {
            if summary.first_date.as_ref().is_none_or(|d| date < d) {
                summary.first_date = Some(date.clone());
            }
            if summary.last_date.as_ref().is_none_or(|d| date > d) {
                summary.last_date = Some(date.clone());
            }
        }
    }
    summary
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learn::testutil::history;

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
                expected: 1
            }
        ));
        assert!(err.to_string().contains("format_version 99"));
        assert!(matches!(
            Model::from_reader(&b"{\"stations\": {}}"[..]).unwrap_err(),
            ModelError::MissingVersion
        ));
    }
}
