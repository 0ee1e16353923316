//! Training, station by station: [`train_station`] learns one station's model from that
//! station's routes alone, [`assemble_model`] joins station results into a [`Model`], and
//! [`train_model`] does both for routes of several stations, one station after another.
//!
//! A station's result depends only on its own routes, the parameters, the options and the
//! seed: its random stream is [`crate::rng::station_seed`] of the options' seed and its
//! code, never a position among other stations. So `routelore train` (stations in
//! parallel) and the service's training jobs (one station after another) give the same
//! station models, and adding another station's history changes nothing for this one.
//!
//! Per station: zone counts, validation (stage 1's setting, then stage 2's), then the
//! structured perceptron for stage 1 `(w_d, w_p, ...)` on all the station's routes, then
//! for stage 2 (the six penalties, `w0` fixed) on the zone orders stage 1 *predicts*
//! (with the learned stage-1 weights and, by default, leave-one-out counts), as it will see
//! them at inference.

use super::error::LearnError;
use super::fit::{Trainer, ZoneExample};
use super::model::{routes_by_station, Model, ModelParams, StationModel, TrainingSummary};
use super::options::TrainOptions;
use super::progress::{Phase, Progress, Totals};
use super::validation::Chosen;
use super::weights::Weights;
use crate::domain::HistoricalRoute;
use crate::rng::{derive_seed, station_seed, stream};
use crate::tsp::TspSolver;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

/// What training one station produced: its model and a summary of its routes. Serde: the
/// service stores it between a station's task and the job's assembly.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StationResult {
    pub code: String,
    pub model: StationModel,
    pub summary: TrainingSummary,
}

/// Trains one station on its routes (all of that station: another station's route is an
/// error). Progress counts this station's TSP calls.
pub fn train_station(
    routes: &[&HistoricalRoute],
    params: &ModelParams,
    options: &TrainOptions,
    solver: &dyn TspSolver,
    progress: &dyn Progress,
    cancel: Option<&Arc<AtomicBool>>,
) -> Result<StationResult, LearnError> {
    options.check()?;
    let first = routes.first().ok_or(LearnError::NoRoutes)?;
    let code = first.instance().station().code();
    if let Some(other) = routes
        .iter()
        .find(|r| r.instance().station().code() != code)
    {
        return Err(LearnError::OtherStation {
            route: other.instance().route_id().to_owned(),
            expected: code.to_owned(),
            found: other.instance().station().code().to_owned(),
        });
    }
    let mut station = StationModel::from_routes(routes, &params.zone_model.labels);
    let mut trainer = Trainer {
        params,
        options,
        solver,
        progress,
        cancel,
        done: 0,
        total: options.planned_calls(routes),
    };
    let (weights, chosen) =
        trainer.station(code, &station, routes, station_seed(options.seed, code))?;
    station.weights = weights;
    station.stage1_setting = chosen.stage1;
    station.stage2_setting = chosen.stage2;
    station.lateness_weight = chosen.lateness_weight;
    station.zone_window_method = chosen.zone_window_method;
    Ok(StationResult {
        code: code.to_owned(),
        model: station,
        summary: TrainingSummary::of(routes),
    })
}

/// Joins station results into one model: the stations, the fallback weights (their
/// route-weighted mean), the merged training summary and the options. The order of
/// `stations` does not matter.
pub fn assemble_model(
    stations: impl IntoIterator<Item = StationResult>,
    params: ModelParams,
    options: &TrainOptions,
) -> Model {
    let stations = stations
        .into_iter()
        .map(|result| (result.code, result.model, result.summary));
    Model::trained(params, stations, options)
}

/// Trains every station of `routes`, one after another, and assembles the model: the same
/// model as training the stations separately (in any order, or in parallel) and
/// assembling them. Progress reports carry each station's own counts; [`Totals`] sums them.
pub fn train_model(
    routes: &[HistoricalRoute],
    params: ModelParams,
    options: &TrainOptions,
    solver: &dyn TspSolver,
    progress: &dyn Progress,
    cancel: Option<&Arc<AtomicBool>>,
) -> Result<Model, LearnError> {
    if routes.is_empty() {
        return Err(LearnError::NoRoutes);
    }
    options.check()?;
    let mut results = Vec::new();
    for station_routes in routes_by_station(routes).values() {
        let result = train_station(station_routes, &params, options, solver, progress, cancel)?;
        results.push(result);
    }
    Ok(assemble_model(results, params, options))
}

/// The stations' planned calls, for [`Totals::new`].
pub fn planned_totals(routes: &[HistoricalRoute], options: &TrainOptions) -> Totals {
    Totals::new(
        routes_by_station(routes)
            .into_iter()
            .map(|(code, r)| (code.to_owned(), options.planned_calls(&r))),
    )
}

impl Trainer<'_> {
    fn station(
        &mut self,
        code: &str,
        station: &StationModel,
        routes: &[&HistoricalRoute],
        seed: u64,
    ) -> Result<(Weights, Chosen), LearnError> {
        let o = self.options;
        let chosen = match &o.validation {
            Some(v) => self.validate(
                code,
                station,
                routes,
                v,
                derive_seed(seed, stream::TRAIN_VALIDATION),
            )?,
            None => Chosen::default(),
        };
        let setting1 = chosen.stage1.unwrap_or_else(|| o.stage1_default());
        let setting2 = chosen.stage2.unwrap_or_else(|| o.stage2_default());
        self.replan(self.options.final_calls(routes.len(), &setting1, &setting2));
        let params = self.zone_params(setting1.alpha);
        let examples: Vec<ZoneExample> = routes
            .iter()
            .map(|route| self.zone_example(station, route, o.leave_one_out, &params))
            .collect::<Result<_, _>>()?;
        let refs: Vec<&ZoneExample> = examples.iter().collect();
        let stage1 = self.stage1(
            code,
            Phase::Stage1,
            &refs,
            &setting1,
            derive_seed(seed, stream::TRAIN_STAGE1),
        )?;
        let stage2 = if setting2.trains(o.stage2_epochs) {
            let phase = Phase::ZoneOrders;
            let zone_tours = self.predict_zone_orders(
                code,
                phase,
                &examples,
                stage1,
                derive_seed(seed, stream::TRAIN_ZONE_ORDERS),
            )?;
            let seed = derive_seed(seed, stream::TRAIN_STAGE2);
            self.stage2(code, Phase::Stage2, &examples, &zone_tours, &setting2, seed)?
        } else {
            setting2.start
        };
        let mut weights = Weights {
            stage2,
            ..Weights::default()
        };
        weights.set_stage1_all(stage1);
        Ok((weights, chosen))
    }
}

#[cfg(test)]
mod tests;
