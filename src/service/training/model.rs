//! The pieces of a training job's work: the stations it plans ([`plan_stations`]), one
//! station trained from its stored routes with its chronological holdout cut off
//! ([`train_station_part`]: the engine runs the library's one-station training), and a
//! model's artifact and metadata, serialised once ([`describe_model`]). Jobs and the demo
//! train through them; `routelore train` takes the same core path, so both give the same
//! stations.

use super::error::JobError;
use super::progress::{Count, Counting, Report};
use super::spec::TrainJobSpec;
use crate::domain::HistoricalRoute;
use crate::learn::{
    routes_by_station, split_routes, ModelParams, SplitSpec, StationProgress, StationResult,
    TrainOptions,
};
use crate::service::engine::{Model, RouteEngine};
use crate::service::store::{historical_routes, HistoryRecord};
use serde_json::{json, Value};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

/// A station's training phase as a job's progress names it, e.g. `training DBO1: zone orders`.
fn training_phase(p: &StationProgress<'_>) -> String {
    format!("training {}: {}", p.station, p.phase.label())
}

/// The training and holdout parts: per station, the holdout is the chronologically last
/// `holdout_fraction` of its routes (by date, departure time, route id), exactly the
/// split `--split chronological:F` makes with `F = 1 - holdout_fraction`; every station
/// with routes keeps at least one to train on.
pub fn holdout_split(
    routes: Vec<HistoricalRoute>,
    holdout_fraction: f64,
) -> (Vec<HistoricalRoute>, Vec<HistoricalRoute>) {
    let spec = SplitSpec::Chronological {
        train_fraction: 1.0 - holdout_fraction,
    };
    let split = split_routes(routes, &spec);
    (split.train, split.test)
}

/// A model's artifact, serialised once, and the metadata the store keeps beside it
/// (training summary, weights per station, the options).
pub fn describe_model(model: &Model, options: &TrainOptions) -> Result<(String, Value), JobError> {
    let mut artifact = Vec::new();
    model.to_writer(&mut artifact).map_err(JobError::Artifact)?;
    let artifact_json = String::from_utf8(artifact).map_err(JobError::ArtifactText)?;
    let weights: serde_json::Map<String, Value> = model
        .stations()
        .iter()
        .map(|(code, station)| {
            let weights = serde_json::to_value(station.weights).unwrap_or_default();
            (code.clone(), weights)
        })
        .collect();
    let metadata = json!({
        "training": serde_json::to_value(model.training()).unwrap_or_default(),
        "weights": weights,
        "options": serde_json::to_value(options).unwrap_or_default(),
        "params": serde_json::to_value(model.params()).unwrap_or_default(),
    });
    Ok((artifact_json, metadata))
}

/// What planning a job found in its history.
#[derive(Debug, Clone, PartialEq)]
pub struct Planned {
    /// Each station with training routes, in code order, with its planned TSP calls.
    pub stations: Vec<(String, usize)>,
    /// Stored routes the readers could not read.
    pub rejected: usize,
}

/// The stations a job trains: its history read and split ([`holdout_split`] cuts each
/// station's holdout from its own routes, so the tasks' splits agree).
pub fn plan_stations(spec: &TrainJobSpec, history: &[HistoryRecord]) -> Result<Planned, JobError> {
    let (routes, rejected) = historical_routes(history)?;
    if routes.is_empty() {
        return Err(JobError::NoReadableRoutes {
            stored: history.len(),
        });
    }
    let (training, _) = holdout_split(routes, spec.holdout_fraction);
    if training.is_empty() {
        return Err(JobError::NoStops);
    }
    let stations = routes_by_station(&training)
        .into_iter()
        .map(|(code, routes)| (code.to_owned(), spec.options.planned_calls(&routes)))
        .collect();
    Ok(Planned { stations, rejected })
}

/// One station of a job, trained.
#[derive(Debug, Clone)]
pub struct StationPart {
    pub result: StationResult,
    pub training_routes: usize,
    /// The station's chronologically last `holdout_fraction` of routes.
    pub holdout: Vec<HistoricalRoute>,
}

/// Trains station `code` of a job from its stored routes (`history` may hold others':
/// they are left out), split as the whole job's history would be: a station's split
/// depends on its own routes only. `progress` gets the station's training phases.
pub fn train_station_part(
    engine: &dyn RouteEngine,
    spec: &TrainJobSpec,
    params: &ModelParams,
    code: &str,
    history: &[HistoryRecord],
    progress: &dyn Fn(&Report<'_>),
    cancel: &Arc<AtomicBool>,
) -> Result<StationPart, JobError> {
    let (routes, _) = historical_routes(history)?;
    let routes: Vec<HistoricalRoute> = routes
        .into_iter()
        .filter(|r| r.instance().station().code() == code)
        .collect();
    let (training, holdout) = holdout_split(routes, spec.holdout_fraction);
    let refs: Vec<&HistoricalRoute> = training.iter().collect();
    if refs.is_empty() {
        return Err(JobError::NoStationRoutes {
            station: code.to_owned(),
        });
    }
    let report = |p: &StationProgress<'_>| {
        progress(&Report {
            phase: &training_phase(p),
            epoch: u32::try_from(p.epoch).ok(),
            counting: Some(Counting::Training),
            count: Count::raised(p.done as u64, p.total as u64),
        })
    };
    let result = engine.train_station(&refs, params, &spec.options, &report, cancel)?;
    Ok(StationPart {
        result,
        training_routes: refs.len(),
        holdout,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::data::synth::{Synth, SynthConfig};

    fn ids(routes: &[HistoricalRoute], code: &str) -> Vec<String> {
        routes
            .iter()
            .filter(|r| r.instance().station().code() == code)
            .map(|r| r.instance().route_id().to_owned())
            .collect()
    }

    #[test]
    fn a_stations_holdout_is_its_own_latest_routes_whatever_else_is_stored() {
        let config = SynthConfig {
            stations: 2,
            routes_per_station: 10,
            min_stops: 5,
            max_stops: 8,
            mean_stops: 6.0,
            sd_stops: 1.0,
            ..SynthConfig::default()
        };
        let routes = Synth::new(config).unwrap().historical_routes().unwrap();
        let alone: Vec<HistoricalRoute> = routes
            .iter()
            .filter(|r| r.instance().station().code() == "DSY2")
            .cloned()
            .collect();
        let (train_all, held_all) = holdout_split(routes.clone(), 0.2);
        let (train_one, held_one) = holdout_split(alone, 0.2);
        assert_eq!(ids(&held_all, "DSY2"), ids(&held_one, "DSY2"));
        assert_eq!(ids(&train_all, "DSY2"), ids(&train_one, "DSY2"));
        assert_eq!((train_one.len(), held_one.len()), (8, 2));
        // The held-out routes are the station's latest.
        let latest = held_one.iter().map(|r| r.instance().date()).min();
        assert!(train_one
            .iter()
            .all(|r| r.instance().date() <= latest.flatten()));
        // A station's only route trains: it is never dropped for the holdout.
        let (train, held) = holdout_split(routes[..1].to_vec(), 0.5);
        assert_eq!((train.len(), held.len()), (1, 0));
    }
}
