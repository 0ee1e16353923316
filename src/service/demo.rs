//! `routelore serve --demo`: a small synthetic station (`crate::data::synth`), its history
//! stored and a model trained and activated on first start, so a fresh server routes
//! within seconds. A database that already has history or models is left alone.

use super::dto::{HistoryRequest, RawRoutes};
use super::engine::RouteEngine;
use super::http::history::route_records;
use super::store::{HistoryRecord, NewModel, Store};
use super::training::error::JobError;
use super::training::model::{describe_model, plan_stations, train_station_part};
use super::training::publish::JobPlan;
use super::training::spec::{Activation, JobModelParams, TrainJobSpec, JOB_SPEC_VERSION};
use crate::data::synth::{RouteJson, Synth, SynthConfig, SynthError};
use crate::learn::{assemble_model, ModelParams, SolveBudget, TrainOptions};
use serde_json::{json, Value};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

/// Driven routes stored as the demo station's history.
pub const DEMO_HISTORY_ROUTES: usize = 40;
/// The demo trains with this many solver iterations per TSP call (the default is 25 x
/// more): seconds, not minutes, at a small cost in quality.
pub const DEMO_TRAIN_ITERATIONS: u64 = 200;

#[derive(Debug, thiserror::Error)]
pub enum DemoError {
    #[error("demo data: {0}")]
    Synth(#[from] SynthError),
    #[error("demo data: {0}")]
    Json(#[from] serde_json::Error),
    #[error("demo: {0}")]
    Failed(String),
}

/// One station, `DSY1`: the history routes, then one more route (never stored) that
/// `examples/demo-route-request.json` asks for.
fn demo_synth() -> Result<Synth, SynthError> {
    Synth::new(SynthConfig {
        stations: 1,
        routes_per_station: DEMO_HISTORY_ROUTES + 1,
        seed: 2022,
        min_stops: 40,
        max_stops: 80,
        mean_stops: 60.0,
        sd_stops: 10.0,
        ..SynthConfig::default()
    })
}

/// The demo history as a `POST /history` body (the challenge's file contents).
pub fn demo_history() -> Result<HistoryRequest, DemoError> {
    let synth = demo_synth()?;
    let routes: Vec<RouteJson> = (0..DEMO_HISTORY_ROUTES)
        .map(|i| synth.route(i).to_json())
        .collect();
    let part = |pick: fn(&RouteJson) -> &[u8]| -> Result<RawRoutes, DemoError> {
        let members: Vec<&[u8]> = routes.iter().map(pick).collect();
        let object = [b"{".as_slice(), &members.join(b",".as_slice()), b"}"].concat();
        Ok(serde_json::from_slice(&object)?)
    };
    Ok(HistoryRequest {
        route_data: part(|r| &r.route_data)?,
        actual_sequences: part(|r| &r.actual)?,
        travel_times: Some(part(|r| &r.travel)?),
        package_data: Some(part(|r| &r.packages)?),
    })
}

/// A `POST /route` body for a new route of the demo station (no travel times: the server
/// uses great-circle distance over the model's speed).
pub fn demo_route_request() -> Result<Value, DemoError> {
    let route = demo_synth()?.route(DEMO_HISTORY_ROUTES);
    let station = route
        .nodes
        .iter()
        .find(|n| n.zone.is_none())
        .ok_or_else(|| DemoError::Failed("the synthetic route has no station".into()))?;
    let stops: Vec<Value> = route
        .nodes
        .iter()
        .filter(|n| n.zone.is_some())
        .map(|n| {
            json!({"id": n.id, "lat": n.location.lat, "lng": n.location.lng, "zone_id": n.zone_id})
        })
        .collect();
    Ok(json!({
        "station": {"id": station.id, "code": route.station_code, "lat": station.location.lat, "lng": station.location.lng},
        "stops": stops,
        "options": {"method": "sop", "seed": 0},
    }))
}

/// The demo's model, trained as a job's are: its stations planned ([`plan_stations`]),
/// each trained as its task trains it ([`train_station_part`]), and assembled and
/// described as the job's publication does it.
fn train(
    engine: &dyn RouteEngine,
    spec: &TrainJobSpec,
    params: ModelParams,
    history: &[HistoryRecord],
) -> Result<NewModel, JobError> {
    let planned = plan_stations(spec, history)?;
    let cancel = Arc::new(AtomicBool::new(false));
    let mut stations = Vec::with_capacity(planned.stations.len());
    let mut training_routes = 0;
    for (code, _) in &planned.stations {
        let part = train_station_part(engine, spec, &params, code, history, &|_| {}, &cancel)?;
        training_routes += part.training_routes;
        stations.push(part.result);
    }
    let model = assemble_model(stations, params, &spec.options);
    let (artifact, metadata) = describe_model(&model, &spec.options)?;
    let training = json!({"routes_used": training_routes, "routes_unreadable": planned.rejected});
    Ok(NewModel {
        format_version: i64::from(model.format_version()),
        job_id: None,
        metadata: metadata.to_string(),
        metrics: json!({"activated": true, "demo": true, "training": training}).to_string(),
        artifact,
    })
}

/// On an empty database: stores the demo history, trains on it and activates the model
/// (returning its version). Otherwise does nothing and returns `None`.
pub async fn prepare(
    store: &Store,
    engine: &Arc<dyn RouteEngine>,
    speed_mps: f64,
) -> Result<Option<i64>, DemoError> {
    let failed = |e: super::store::StoreError| DemoError::Failed(e.to_string());
    let has_history = !store.history_stats().await.map_err(failed)?.is_empty();
    if has_history || !store.list_models().await.map_err(failed)?.is_empty() {
        tracing::info!("demo: the database has history or models already; serving it as is");
        return Ok(None);
    }
    let (records, rejected) =
        route_records(demo_history()?).map_err(|err| DemoError::Failed(err.to_string()))?;
    if let Some(r) = rejected.first() {
        return Err(DemoError::Failed(format!(
            "route {}: {}",
            r.route_id, r.reason
        )));
    }
    store.put_history(&records).await.map_err(failed)?;
    // The job's own training path, with no holdout and a small budget.
    let spec = TrainJobSpec {
        format_version: JOB_SPEC_VERSION,
        stations: None,
        keep_other_stations: true,
        from_date: None,
        to_date: None,
        options: TrainOptions {
            budget: SolveBudget {
                iterations: Some(DEMO_TRAIN_ITERATIONS),
                millis: None,
            },
            validation: None,
            ..TrainOptions::default()
        },
        holdout_fraction: 0.0,
        activate: Activation::Always,
        model: JobModelParams::default(),
    };
    // The parameters a job's plan would fix (one mapping from a job to its parameters).
    let params = JobPlan::new(speed_mps, 0).params(&spec);
    let engine = engine.clone();
    let model = tokio::task::spawn_blocking(move || train(&*engine, &spec, params, &records))
        .await
        .map_err(|e| DemoError::Failed(format!("training task: {e}")))?
        .map_err(|e| DemoError::Failed(format!("training: {}", e.message())))?;
    let version = store.insert_model(&model, true).await.map_err(failed)?;
    tracing::info!(
        version,
        routes = DEMO_HISTORY_ROUTES,
        "demo: stored the synthetic station DSY1 and activated its model"
    );
    Ok(Some(version))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The README's example file is this generator's output (set ROUTELORE_BLESS=1 to
    /// rewrite it after changing the demo station).
    #[test]
    fn example_request_file_is_current() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("examples/demo-route-request.json");
        let want = demo_route_request().unwrap();
        if std::env::var("ROUTELORE_BLESS").as_deref() == Ok("1") {
            let text = serde_json::to_string_pretty(&want).unwrap() + "\n";
            std::fs::write(&path, text).unwrap();
        }
        let text = std::fs::read_to_string(&path).unwrap();
        let got: Value = serde_json::from_str(&text).unwrap();
        assert_eq!(got, want);
    }

    #[test]
    fn demo_history_is_one_station_s_storable_routes() {
        let history = demo_history().unwrap();
        assert_eq!(history.route_data.len(), DEMO_HISTORY_ROUTES);
        let (records, rejected) = route_records(history).unwrap();
        assert!(rejected.is_empty(), "{rejected:?}");
        assert!(records.iter().all(|r| r.station_code == "DSY1"));
        let stops = demo_route_request().unwrap()["stops"]
            .as_array()
            .unwrap()
            .len();
        assert!((40..=80).contains(&stops), "{stops} stops");
    }
}
