//! Training: zone counts, then the structured perceptron for stage 1 `(w_d, w_p)`, then for
//! stage 2 (the six penalties, `w0` fixed), per station, sequential and deterministic.
//!
//! Stage 2 trains on the zone orders stage 1 *predicts* (with the learned stage-1 weights
//! and, by default, leave-one-out counts), as it will see them at inference.

use super::instance::{InstanceZones, TravelTimes};
use super::model::{driven_zone_cycle, Model, ModelParams, StationModel, Weights};
use super::perceptron::{Direction, Perceptron};
use super::router::zone_features;
use super::stage1::{ZoneFeatures, EXTRA_FEATURES, STAGE1_FEATURES};
use super::stage2::{ZoneOrderIndex, PAPER_PENALTIES, PAPER_PENALTIES_MILD};
use super::zone_model::{ZoneModel, ZoneModelParams};
use super::{solve_tour, LearnError, SolveBudget};
use crate::domain::{HistoricalRoute, ZoneId};
use crate::rng::{derive_seed, seeded};
use crate::score::{route_score, ZoneTimes};
use crate::tsp::{CostMatrix, TspError, TspSolver};
use rand::seq::SliceRandom;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// The default iteration budget of a training TSP call. Measured on the three shared
/// stations (BENCHMARKS.md, "Learning core"): 500 kicks learn the same stage-1 weights as
/// the solver's default budget and a held-out stop score within noise (0.0401 vs 0.0405);
/// one epoch of both stages over 352 routes takes seconds on one core.
pub const TRAIN_ITERATIONS: u64 = 500;

/// Every knob of training; each can be measured by `evaluate`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct TrainOptions {
    /// Epochs of each stage's perceptron (the paper: 1).
    pub stage1_epochs: usize,
    pub stage2_epochs: usize,
    /// Learning rates delta.
    pub stage1_rate: f64,
    pub stage2_rate: f64,
    /// Starting weights of both stages.
    pub initial: Weights,
    pub seed: u64,
    /// Shuffle the routes of a station every epoch (seeded).
    pub shuffle: bool,
    /// Return the average of the weights over all steps instead of the last.
    pub averaged: bool,
    /// Estimate p without the training route's own counts (METHOD.md: the default).
    pub leave_one_out: bool,
    /// Start every TSP call from the route's previous prediction.
    pub warm_start: bool,
    /// Budget of each TSP call (default [`TRAIN_ITERATIONS`] iterations).
    pub budget: SolveBudget,
    /// Which stage-1 features beyond the paper are learned
    /// ([`super::stage1::EXTRA_FEATURES`]: parent-level `log p`, same parent, neighbouring
    /// inner id); an unlearned one keeps its initial weight (0 by default: unused).
    pub stage1_features: [bool; EXTRA_FEATURES],
    /// Choose stage 1's rate, epochs and averaging per station on a validation part of the
    /// training routes (never the test part), then retrain on all of them.
    pub validation: Option<Validation>,
}

/// The stage-1 settings tried on the validation part, and how it is cut.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Validation {
    /// The chronologically last fraction of each station's training routes (by date,
    /// departure time, route id) is validation.
    pub fraction: f64,
    /// Where the validation routes' transition probabilities come from: `false`, the
    /// counts of the fitting part only (as the test part will see the training part, but
    /// with less data); `true`, all training routes' counts with leave-one-out (as much
    /// data as the final model, the same estimate training uses).
    pub all_counts: bool,
    pub rates: Vec<f64>,
    pub epochs: Vec<usize>,
    pub averaged: Vec<bool>,
    /// Stage 2's candidates: each starting weight row with each rate (the options'
    /// `stage2_epochs`). Rate 0 keeps the row as it is, so the hand weights compete with
    /// the learned ones.
    pub stage2_starts: Vec<[f64; 7]>,
    pub stage2_rates: Vec<f64>,
    /// Stage 1's candidate transition pseudo-counts `alpha` (each tried with every rate x
    /// epochs x averaged); empty: the model parameters' alpha only.
    pub alphas: Vec<f64>,
}

impl Default for Validation {
    fn default() -> Self {
        Validation {
            fraction: 0.2,
            all_counts: false,
            rates: vec![1e-4, 1e-3, 1e-2],
            // More epochs of the averaged perceptron depend less on the shuffle: with {1, 3}
            // the same chosen setting gave DLA3 0.0276 or 0.0308 by seed; with {3, 10} the
            // default's mean over seeds 0-3 went from 0.0390 to 0.0377 (BENCHMARKS.md,
            // "Learning, session 3"), for three times the training time.
            epochs: vec![3, 10],
            // The averaged perceptron: over four seeds it kept the held-out zone score
            // within 0.0035 (0.0895-0.0930) where the last weights ranged over 0.023
            // (0.0870-0.1096), once driving w_d to 0.03 (BENCHMARKS.md, "Learning").
            averaged: vec![true],
            stage2_starts: vec![PAPER_PENALTIES, PAPER_PENALTIES_MILD],
            stage2_rates: vec![0.0, 1e-3, 1e-2],
            // Log-spaced around METHOD.md's 0.1. The pseudo-count sets how far a sparse row
            // of counts is trusted against distance; on the three shared stations a larger
            // one helped every station (BENCHMARKS.md, "Learning, session 3").
            alphas: vec![0.1, 1.0, 10.0],
        }
    }
}

impl Validation {
    /// Stage 1's candidate pseudo-counts (`None`: the model parameters').
    fn alpha_candidates(&self) -> Vec<Option<f64>> {
        if self.alphas.is_empty() {
            vec![None]
        } else {
            self.alphas.iter().copied().map(Some).collect()
        }
    }

    fn settings(&self) -> Vec<Stage1Setting> {
        let mut out = Vec::new();
        for alpha in self.alpha_candidates() {
            for &rate in &self.rates {
                for &epochs in &self.epochs {
                    for &averaged in &self.averaged {
                        out.push(Stage1Setting {
                            rate,
                            epochs,
                            averaged,
                            alpha,
                        });
                    }
                }
            }
        }
        out
    }

    fn stage2_settings(&self) -> Vec<Stage2Setting> {
        let mut out = Vec::new();
        for &start in &self.stage2_starts {
            for &rate in &self.stage2_rates {
                out.push(Stage2Setting { start, rate });
            }
        }
        out
    }
}

/// The validation cut of a station's routes: the chronologically last `fraction` (by date,
/// departure time, route id) is held out.
fn validation_cut<'r>(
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

/// How many standard errors a stage-2 challenger must gain over the incumbent: a
/// one-sided test at 1% per challenger, 5% over the default five (Bonferroni). At one
/// standard error, validation picked a perceptron run for DLA3 that lost on the test
/// routes (0.0426 vs 0.0419 overall, BENCHMARKS.md, "Learning").
pub const CHALLENGER_Z: f64 = 2.33;

/// The mean of `base[r] - candidate[r]` (positive: the candidate scores lower, i.e.
/// better) and the standard error of that mean.
fn paired_gain(base: &[f64], candidate: &[f64]) -> (f64, f64) {
    let diffs: Vec<f64> = base.iter().zip(candidate).map(|(b, c)| b - c).collect();
    let n = diffs.len() as f64;
    if diffs.len() < 2 {
        return (diffs.first().copied().unwrap_or(0.0), f64::INFINITY);
    }
    let mean = diffs.iter().sum::<f64>() / n;
    let variance = diffs.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, (variance / n).sqrt())
}

/// One stage-1 perceptron setting; the one validation chose is kept in the station's model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Stage1Setting {
    pub rate: f64,
    pub epochs: usize,
    pub averaged: bool,
    /// The transition pseudo-count the weights were learned with (`None`: the model
    /// parameters'). Routing uses the same one: the weights are calibrated to it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub alpha: Option<f64>,
}

/// One stage-2 perceptron setting: where it starts and its rate; the one validation chose
/// is kept in the station's model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Stage2Setting {
    pub start: [f64; 7],
    pub rate: f64,
}

impl Stage2Setting {
    /// Whether the perceptron runs at all (rate 0 or no epochs keep the start).
    fn trains(&self, epochs: usize) -> bool {
        self.rate > 0.0 && epochs > 0
    }
}

impl TrainOptions {
    /// Stage 1's setting when validation does not choose one.
    fn stage1_default(&self) -> Stage1Setting {
        Stage1Setting {
            rate: self.stage1_rate,
            epochs: self.stage1_epochs,
            averaged: self.averaged,
            alpha: None,
        }
    }

    /// Stage 2's setting when validation does not choose one.
    fn stage2_default(&self) -> Stage2Setting {
        Stage2Setting {
            start: self.initial.stage2,
            rate: self.stage2_rate,
        }
    }

    /// The TSP calls of the final fit of a station of `n` routes with these settings.
    fn final_calls(&self, n: usize, stage1: &Stage1Setting, stage2: &Stage2Setting) -> usize {
        let stage2_calls = if stage2.trains(self.stage2_epochs) {
            n * (1 + self.stage2_epochs)
        } else {
            0
        };
        n * stage1.epochs + stage2_calls
    }

    /// The TSP calls validation makes for a station of `fit` and `held` routes.
    fn validation_calls(&self, fit: usize, held: usize) -> usize {
        let Some(v) = &self.validation else {
            return 0;
        };
        if fit == 0 || held == 0 {
            return 0;
        }
        let stage1: usize = v.settings().iter().map(|s| s.epochs * fit + held).sum();
        let epochs = self.stage2_epochs;
        let stage2: usize = v
            .stage2_settings()
            .iter()
            .map(|s| if s.trains(epochs) { epochs * fit } else { 0 } + held)
            .sum();
        stage1 + fit + held + stage2
    }

    /// The calls a station is expected to make before validation has chosen.
    fn planned_calls(&self, routes: &[&HistoricalRoute]) -> usize {
        let (fit, held) = match &self.validation {
            Some(v) => {
                let (fit, held) = validation_cut(routes, v.fraction);
                let scored = held.iter().filter(|r| r.instance.travel().is_some());
                (fit.len(), scored.count())
            }
            None => (0, 0),
        };
        self.validation_calls(fit, held)
            + self.final_calls(routes.len(), &self.stage1_default(), &self.stage2_default())
    }
}

impl Default for TrainOptions {
    fn default() -> Self {
        TrainOptions {
            stage1_epochs: 1,
            stage2_epochs: 1,
            stage1_rate: 1e-3,
            stage2_rate: 1e-3,
            initial: Weights::default(),
            seed: 0,
            shuffle: true,
            averaged: false,
            leave_one_out: true,
            warm_start: true,
            budget: SolveBudget {
                iterations: Some(TRAIN_ITERATIONS),
                millis: None,
            },
            stage1_features: [true; EXTRA_FEATURES],
            validation: Some(Validation::default()),
        }
    }
}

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

/// One progress report: `done` of `total` TSP calls of the whole training.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainProgress<'a> {
    pub station: &'a str,
    pub phase: Phase,
    /// Epoch within the phase, from 0.
    pub epoch: usize,
    pub done: usize,
    pub total: usize,
    /// Mistakes (updates) so far in this epoch.
    pub mistakes: usize,
}

/// Receives progress reports (e.g. a progress bar, or an HTTP job's status).
pub trait Progress {
    fn report(&self, progress: &TrainProgress<'_>);
}

/// Ignores progress.
pub struct NoProgress;

impl Progress for NoProgress {
    fn report(&self, _: &TrainProgress<'_>) {}
}

impl<F: Fn(&TrainProgress<'_>)> Progress for F {
    fn report(&self, progress: &TrainProgress<'_>) {
        self(progress)
    }
}

/// The routes of each station, by code.
fn by_station(routes: &[HistoricalRoute]) -> BTreeMap<&str, Vec<&HistoricalRoute>> {
    let mut out: BTreeMap<&str, Vec<&HistoricalRoute>> = BTreeMap::new();
    for route in routes {
        out.entry(route.instance.station.code.as_str())
            .or_default()
            .push(route);
    }
    out
}

/// The TSP calls [`train`] expects to make (its first progress report's `total`; the
/// total is re-announced as validation chooses settings, and never falls below `done`).
pub fn planned_calls(routes: &[HistoricalRoute], options: &TrainOptions) -> usize {
    by_station(routes)
        .values()
        .map(|r| options.planned_calls(r))
        .sum()
}

/// Trains a model on historical routes: counts, then both perceptrons per station.
pub fn train(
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
    let mut model = Model::from_history(routes, params);
    let by_station = by_station(routes);
    let mut trainer = Trainer {
        model: &model,
        options,
        solver,
        progress,
        cancel,
        done: 0,
        later: 0,
        total: 0,
    };
    let planned: Vec<usize> = by_station
        .values()
        .map(|r| options.planned_calls(r))
        .collect();
    trainer.later = planned.iter().sum();
    trainer.total = trainer.later;
    let mut learned = BTreeMap::new();
    for (index, (code, station_routes)) in by_station.iter().enumerate() {
        trainer.later -= planned[index];
        let Some(station) = model.stations.get(*code) else {
            continue;
        };
        let seed = derive_seed(options.seed, index as u64);
        let learned_station = trainer.station(code, station, station_routes, seed)?;
        learned.insert(code.to_string(), learned_station);
    }
    for (code, (weights, chosen)) in learned {
        if let Some(station) = model.stations.get_mut(&code) {
            station.weights = weights;
            station.stage1_setting = chosen.stage1;
            station.stage2_setting = chosen.stage2;
        }
    }
    model.update_fallback();
    model.train_options = Some(options.clone());
    Ok(model)
}

/// The most epochs either perceptron (or a validation setting) may run.
pub const MAX_EPOCHS: usize = 100;
/// The most values of a validation grid's rates or starting rows (so a grid holds at most
/// 8 x 4 x 2 = 64 stage-1 and 8 x 8 stage-2 settings).
pub const MAX_GRID_VALUES: usize = 8;
/// The most epoch counts of a validation grid.
pub const MAX_GRID_EPOCHS: usize = 4;
/// The most pseudo-counts of a validation grid (each multiplies stage 1's grid).
pub const MAX_GRID_ALPHAS: usize = 4;
/// The largest pseudo-count validation may try (beyond it p is uniform for any real count).
pub const MAX_ALPHA: f64 = 1e6;
/// The largest iteration budget of one training TSP call.
pub const MAX_TRAIN_ITERATIONS: u64 = 100_000;
/// The largest millisecond cap of one training TSP call.
pub const MAX_TRAIN_MILLIS: u64 = 60_000;

fn invalid(field: &'static str, reason: impl Into<String>) -> LearnError {
    LearnError::InvalidOption {
        field,
        reason: reason.into(),
    }
}

fn check_rate(field: &'static str, rate: f64) -> Result<(), LearnError> {
    if rate.is_finite() && rate >= 0.0 {
        Ok(())
    } else {
        Err(invalid(
            field,
            format!("{rate} is not a finite non-negative number"),
        ))
    }
}

fn check_epochs(field: &'static str, epochs: usize) -> Result<(), LearnError> {
    if epochs <= MAX_EPOCHS {
        Ok(())
    } else {
        Err(invalid(
            field,
            format!("{epochs} is more than {MAX_EPOCHS}"),
        ))
    }
}

fn check_weights(field: &'static str, weights: &[f64]) -> Result<(), LearnError> {
    match weights.iter().find(|w| !w.is_finite()) {
        None => Ok(()),
        Some(w) => Err(invalid(field, format!("{w} is not a finite number"))),
    }
}

impl TrainOptions {
    /// Checks every option, so that bad input fails at once with the field it names
    /// instead of running for ever or producing non-finite weights.
    pub fn check(&self) -> Result<(), LearnError> {
        check_rate("stage1_rate", self.stage1_rate)?;
        check_rate("stage2_rate", self.stage2_rate)?;
        check_epochs("stage1_epochs", self.stage1_epochs)?;
        check_epochs("stage2_epochs", self.stage2_epochs)?;
        check_weights("initial.stage1", &self.initial.stage1_all())?;
        check_weights("initial.stage2", &self.initial.stage2)?;
        if self
            .budget
            .iterations
            .is_some_and(|i| i > MAX_TRAIN_ITERATIONS)
        {
            return Err(invalid(
                "budget.iterations",
                format!("more than {MAX_TRAIN_ITERATIONS}"),
            ));
        }
        if self.budget.millis.is_some_and(|m| m > MAX_TRAIN_MILLIS) {
            return Err(invalid(
                "budget.millis",
                format!("more than {MAX_TRAIN_MILLIS}"),
            ));
        }
        match &self.validation {
            Some(v) => v.check(),
            None => Ok(()),
        }
    }
}

impl Validation {
    fn check(&self) -> Result<(), LearnError> {
        if !(0.0..=1.0).contains(&self.fraction) {
            return Err(invalid("validation.fraction", "must be within 0 and 1"));
        }
        for &rate in &self.rates {
            check_rate("validation.rates", rate)?;
        }
        for &rate in &self.stage2_rates {
            check_rate("validation.stage2_rates", rate)?;
        }
        for &epochs in &self.epochs {
            check_epochs("validation.epochs", epochs)?;
        }
        for start in &self.stage2_starts {
            check_weights("validation.stage2_starts", start)?;
        }
        for &alpha in &self.alphas {
            if !(0.0..=MAX_ALPHA).contains(&alpha) {
                return Err(invalid(
                    "validation.alphas",
                    format!("{alpha} is not within 0 and {MAX_ALPHA}"),
                ));
            }
        }
        let lengths = [
            ("validation.rates", self.rates.len(), MAX_GRID_VALUES),
            ("validation.epochs", self.epochs.len(), MAX_GRID_EPOCHS),
            ("validation.averaged", self.averaged.len(), 2),
            (
                "validation.stage2_starts",
                self.stage2_starts.len(),
                MAX_GRID_VALUES,
            ),
            (
                "validation.stage2_rates",
                self.stage2_rates.len(),
                MAX_GRID_VALUES,
            ),
            ("validation.alphas", self.alphas.len(), MAX_GRID_ALPHAS),
        ];
        for (field, len, max) in lengths {
            if len > max {
                return Err(invalid(field, format!("{len} values, more than {max}")));
            }
        }
        Ok(())
    }
}

/// The chronological order of the validation cut: date, departure time, route id.
fn chronological_key(route: &HistoricalRoute) -> (&Option<String>, &Option<String>, &str) {
    let i = &route.instance;
    (&i.date, &i.departure_time, i.route_id.as_str())
}

/// The zone score's inputs of a route with travel times.
fn zone_times(route: &HistoricalRoute) -> Option<ZoneTimes> {
    let travel = route.instance.travel()?;
    let zones = InstanceZones::new(&route.instance);
    let names: Vec<ZoneId> = zones
        .node_zone()
        .iter()
        .map(|&z| zones.names()[z].clone())
        .collect();
    Some(ZoneTimes::new(&names, travel))
}

/// One training example of stage 1.
struct ZoneExample<'r> {
    route: &'r HistoricalRoute,
    zones: InstanceZones,
    features: ZoneFeatures,
    truth: Vec<usize>,
}

/// What one perceptron run iterates over.
struct Epochs<'a> {
    station: &'a str,
    /// What the run's progress reports say (the validation runs report `Validation`).
    phase: Phase,
    epochs: usize,
    examples: usize,
    seed: u64,
    averaged: bool,
}

/// A station's training routes cut for validation: the chronologically earlier routes fit,
/// the later ones (those with travel times: they are scored) judge.
/// A station's validation cut: its fitting and held-out routes and the counts p comes from.
struct ValidationCut<'c, 'r> {
    counts: &'c StationModel,
    fit: Vec<&'r HistoricalRoute>,
    held: Vec<&'r HistoricalRoute>,
}

/// The mean zone score of predicted zone tours over the validation part's held routes.
fn mean_zone_score(part: &ValidationPart<'_>, tours: &[Vec<usize>]) -> f64 {
    let mut total = 0.0;
    for ((ex, times), tour) in part.held.iter().zip(&part.held_zone_times).zip(tours) {
        let proposed: Vec<usize> = tour
            .iter()
            .flat_map(|&z| ex.zones.members()[z].iter().copied())
            .collect();
        total += times.score_orders(ex.route.driven(), &proposed);
    }
    total / part.held.len() as f64
}

struct ValidationPart<'r> {
    fit: Vec<ZoneExample<'r>>,
    held: Vec<ZoneExample<'r>>,
    held_zone_times: Vec<ZoneTimes>,
}

/// What validation chose for one station (`None`: nothing to validate on).
#[derive(Default)]
struct Chosen {
    stage1: Option<Stage1Setting>,
    stage2: Option<Stage2Setting>,
}

struct Trainer<'a> {
    model: &'a Model,
    options: &'a TrainOptions,
    solver: &'a dyn TspSolver,
    progress: &'a dyn Progress,
    cancel: Option<&'a Arc<AtomicBool>>,
    done: usize,
    /// TSP calls planned for the stations not started yet: `total` is `done` plus the
    /// current station's remaining calls plus this, so `done <= total` always holds.
    later: usize,
    total: usize,
}

impl Trainer<'_> {
    /// Re-announces the total once the current station's remaining calls are known.
    fn replan(&mut self, remaining_here: usize) {
        self.total = self.done + remaining_here + self.later;
    }

    fn station(
        &mut self,
        code: &str,
        station: &StationModel,
        routes: &[&HistoricalRoute],
        seed: u64,
    ) -> Result<(Weights, Chosen), LearnError> {
        let o = self.options;
        let chosen = match &o.validation {
            Some(v) => self.validate(code, station, routes, v, derive_seed(seed, 4))?,
            None => Chosen::default(),
        };
        let setting1 = chosen.stage1.unwrap_or_else(|| o.stage1_default());
        let setting2 = chosen.stage2.unwrap_or_else(|| o.stage2_default());
        self.replan(self.options.final_calls(routes.len(), &setting1, &setting2));
        let params = self.zone_params(setting1.alpha);
        let examples: Vec<ZoneExample> = routes
            .iter()
            .map(|route| self.zone_example(station, route, o.leave_one_out, &params))
            .collect();
        let refs: Vec<&ZoneExample> = examples.iter().collect();
        let stage1 = self.stage1(code, Phase::Stage1, &refs, &setting1, derive_seed(seed, 1))?;
        let stage2 = if setting2.trains(o.stage2_epochs) {
            let phase = Phase::ZoneOrders;
            let zone_tours =
                self.predict_zone_orders(code, phase, &examples, stage1, derive_seed(seed, 2))?;
            let seed = derive_seed(seed, 3);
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

    /// The model's zone-model parameters with `alpha` in place of theirs (when given).
    fn zone_params(&self, alpha: Option<f64>) -> ZoneModelParams {
        let mut params = self.model.params.zone_model;
        if let Some(alpha) = alpha {
            params.alpha = alpha;
        }
        params
    }

    /// Chooses both stages' settings on the chronologically last part of the station's
    /// training routes, trained on the rest: stage 1 by the mean zone score, then stage 2
    /// (on the zone orders the chosen stage 1 predicts) by the mean stop score.
    fn validate(
        &mut self,
        code: &str,
        station: &StationModel,
        routes: &[&HistoricalRoute],
        validation: &Validation,
        seed: u64,
    ) -> Result<Chosen, LearnError> {
        let (fit, held) = validation_cut(routes, validation.fraction);
        let counts = self.validation_counts(station, &fit, validation);
        let cut = ValidationCut {
            counts: &counts,
            fit,
            held,
        };
        // Each alpha has its own examples (p depends on it); which parts are empty does not.
        let mut parts = Vec::new();
        for alpha in validation.alpha_candidates() {
            let params = self.zone_params(alpha);
            let Some(part) = self.validation_part(&cut, validation, &params) else {
                return Ok(Chosen::default());
            };
            parts.push((alpha, part));
        }
        let (fit, held) = parts
            .first()
            .map_or((0, 0), |(_, p)| (p.fit.len(), p.held.len()));
        let remaining = self.options.validation_calls(fit, held);
        let o = self.options;
        let planned_final =
            self.options
                .final_calls(routes.len(), &o.stage1_default(), &o.stage2_default());
        self.replan(remaining + planned_final);
        let (setting1, w1) = self.choose_stage1(code, &parts, validation, seed)?;
        let fallback;
        let part = match parts.iter().find(|(alpha, _)| *alpha == setting1.alpha) {
            Some((_, part)) => part,
            // No setting was tried (an empty grid): the options' own, with the model's alpha.
            None => {
                fallback = self.validation_part(&cut, validation, &self.zone_params(None));
                match &fallback {
                    Some(part) => part,
                    None => return Ok(Chosen::default()),
                }
            }
        };
        let setting2 = self.choose_stage2(code, part, w1, validation, derive_seed(seed, 5))?;
        Ok(Chosen {
            stage1: Some(setting1),
            stage2: Some(setting2),
        })
    }

    /// The counts validation estimates p from: the fitting part's own (as the test part
    /// will see the training part, with less data), or all training routes' (`all_counts`,
    /// used with leave-one-out).
    fn validation_counts(
        &self,
        station: &StationModel,
        fit: &[&HistoricalRoute],
        validation: &Validation,
    ) -> StationModel {
        if validation.all_counts {
            return station.clone();
        }
        let labels = &self.model.params.zone_model.labels;
        let mut part = StationModel {
            zone_model: ZoneModel::new(),
            weights: station.weights,
            routes: fit.len(),
            stage1_setting: None,
            stage2_setting: None,
        };
        for route in fit {
            part.zone_model
                .add_cycle(&driven_zone_cycle(route), labels.weight(route.label));
        }
        part
    }

    /// The validation cut's examples with the zone parameters `params`; `None` when either
    /// part would be empty or no validation route has travel times.
    fn validation_part<'r>(
        &self,
        cut: &ValidationCut<'_, 'r>,
        validation: &Validation,
        params: &ZoneModelParams,
    ) -> Option<ValidationPart<'r>> {
        let loo = self.options.leave_one_out;
        let fit: Vec<ZoneExample> = cut
            .fit
            .iter()
            .map(|r| self.zone_example(cut.counts, r, loo, params))
            .collect();
        let (held, held_zone_times): (Vec<ZoneExample>, Vec<ZoneTimes>) = cut
            .held
            .iter()
            .filter_map(|r| {
                let times = zone_times(r)?;
                let example = self.zone_example(cut.counts, r, validation.all_counts, params);
                Some((example, times))
            })
            .unzip();
        (!fit.is_empty() && !held.is_empty()).then_some(ValidationPart {
            fit,
            held,
            held_zone_times,
        })
    }

    /// The stage-1 setting with the best mean validation zone score, and its weights; each
    /// setting is scored on the part built with its alpha. Ties keep the earlier setting.
    fn choose_stage1(
        &mut self,
        code: &str,
        parts: &[(Option<f64>, ValidationPart<'_>)],
        validation: &Validation,
        seed: u64,
    ) -> Result<(Stage1Setting, [f64; STAGE1_FEATURES]), LearnError> {
        let mut best: Option<(f64, Stage1Setting, [f64; STAGE1_FEATURES])> = None;
        for setting in validation.settings() {
            let Some((_, part)) = parts.iter().find(|(alpha, _)| *alpha == setting.alpha) else {
                continue;
            };
            let refs: Vec<&ZoneExample> = part.fit.iter().collect();
            let w = self.stage1(code, Phase::Validation, &refs, &setting, seed)?;
            let tours = self.predict_zone_orders(code, Phase::Validation, &part.held, w, seed)?;
            let score = mean_zone_score(part, &tours);
            if best.is_none_or(|(b, _, _)| score < b) {
                best = Some((score, setting, w));
            }
        }
        let o = self.options;
        Ok(best
            .map(|(_, setting, w)| (setting, w))
            .unwrap_or((o.stage1_default(), o.initial.stage1_all())))
    }

    /// The stage-2 setting chosen by validation stop scores. The first candidate (the first
    /// start, kept when its rate is 0) is the incumbent: the hand weights METHOD.md finds
    /// near a local optimum. Another candidate replaces it only when its mean improvement
    /// over the same validation routes is significant ([`CHALLENGER_Z`] standard errors of
    /// the paired differences), because on a few dozen routes smaller gains are noise that
    /// does not carry over to later routes; among those, the best mean wins.
    fn choose_stage2(
        &mut self,
        code: &str,
        part: &ValidationPart<'_>,
        stage1: [f64; STAGE1_FEATURES],
        validation: &Validation,
        seed: u64,
    ) -> Result<Stage2Setting, LearnError> {
        let phase = Phase::Validation;
        let fit_tours = self.predict_zone_orders(code, phase, &part.fit, stage1, seed)?;
        let held_tours = self.predict_zone_orders(code, phase, &part.held, stage1, seed)?;
        let speed = self.model.params.speed_mps;
        let mut incumbent: Option<(Vec<f64>, Stage2Setting)> = None;
        let mut best: Option<(f64, Stage2Setting)> = None;
        for setting in validation.stage2_settings() {
            let w = if setting.trains(self.options.stage2_epochs) {
                self.stage2(code, phase, &part.fit, &fit_tours, &setting, seed)?
            } else {
                setting.start
            };
            let mut scores = Vec::with_capacity(part.held.len());
            for (r, (ex, zone_tour)) in part.held.iter().zip(&held_tours).enumerate() {
                let instance = &ex.route.instance;
                let Some(matrix) = instance.travel() else {
                    continue; // held examples all have travel times
                };
                let travel = TravelTimes::new(instance, speed);
                let index = ZoneOrderIndex::new(zone_tour, ex.zones.node_zone(), ex.zones.len());
                let tour = self.solve(
                    &index.costs(&travel, &w)?,
                    derive_seed(seed, r as u64),
                    None,
                )?;
                self.tick(code, phase, 0, 0)?;
                scores.push(route_score(ex.route.driven(), &tour, matrix));
            }
            let Some((base, _)) = &incumbent else {
                incumbent = Some((scores, setting));
                continue;
            };
            let (gain, standard_error) = paired_gain(base, &scores);
            if gain > CHALLENGER_Z * standard_error && best.is_none_or(|(b, _)| gain > b) {
                best = Some((gain, setting));
            }
        }
        let incumbent = incumbent.map(|(_, setting)| setting);
        Ok(best
            .map(|(_, setting)| setting)
            .or(incumbent)
            .unwrap_or_else(|| self.options.stage2_default()))
    }

    fn zone_example<'r>(
        &self,
        station: &StationModel,
        route: &'r HistoricalRoute,
        leave_one_out: bool,
        params: &ZoneModelParams,
    ) -> ZoneExample<'r> {
        let zones = InstanceZones::new(&route.instance);
        let exclude = leave_one_out.then(|| {
            let weight = params.labels.weight(route.label);
            station
                .zone_model
                .transitions(&driven_zone_cycle(route), weight)
        });
        let features = zone_features(
            params,
            &route.instance,
            &zones,
            Some(station),
            exclude.as_ref(),
        );
        let truth = zones.sequence(route.driven());
        ZoneExample {
            route,
            zones,
            features,
            truth,
        }
    }

    fn stage1(
        &mut self,
        code: &str,
        phase: Phase,
        examples: &[&ZoneExample],
        setting: &Stage1Setting,
        seed: u64,
    ) -> Result<[f64; STAGE1_FEATURES], LearnError> {
        let o = self.options;
        let mut fixed = [false; STAGE1_FEATURES];
        for (f, learned) in fixed[2..].iter_mut().zip(o.stage1_features) {
            *f = !learned;
        }
        let perceptron = Perceptron::new(
            o.initial.stage1_all(),
            setting.rate,
            Direction::TowardsTruth,
        )
        .non_negative()
        .with_fixed(fixed);
        let epochs = Epochs {
            station: code,
            phase,
            epochs: setting.epochs,
            examples: examples.len(),
            seed,
            averaged: setting.averaged,
        };
        self.run_perceptron(
            &epochs,
            perceptron,
            |r, w| Ok(((), examples[r].features.costs_all(w)?)),
            |_, r, tour| {
                let ex = examples[r];
                (
                    ex.features.phi_all(&ex.truth),
                    ex.features.phi_all(tour),
                    tour != ex.truth,
                )
            },
        )
    }

    /// Stage 1's predictions with weights `w`: the zone orders stage 2 trains on.
    fn predict_zone_orders(
        &mut self,
        code: &str,
        phase: Phase,
        examples: &[ZoneExample],
        w: [f64; STAGE1_FEATURES],
        seed: u64,
    ) -> Result<Vec<Vec<usize>>, LearnError> {
        let mut tours = Vec::with_capacity(examples.len());
        for (r, ex) in examples.iter().enumerate() {
            let costs = ex.features.costs_all(&w)?;
            tours.push(self.solve(&costs, derive_seed(seed, r as u64), None)?);
            self.tick(code, phase, 0, 0)?;
        }
        Ok(tours)
    }

    fn stage2(
        &mut self,
        code: &str,
        phase: Phase,
        examples: &[ZoneExample],
        zone_tours: &[Vec<usize>],
        setting: &Stage2Setting,
        seed: u64,
    ) -> Result<[f64; 7], LearnError> {
        let o = self.options;
        let mut fixed = [false; 7];
        fixed[0] = true;
        let perceptron =
            Perceptron::new(setting.start, setting.rate, Direction::AwayFromPrediction)
                .with_fixed(fixed);
        let epochs = Epochs {
            station: code,
            phase,
            epochs: o.stage2_epochs,
            examples: examples.len(),
            seed,
            averaged: o.averaged,
        };
        let speed = self.model.params.speed_mps;
        self.run_perceptron(
            &epochs,
            perceptron,
            |r, w| {
                let ex = &examples[r];
                let travel = TravelTimes::new(&ex.route.instance, speed);
                let index =
                    ZoneOrderIndex::new(&zone_tours[r], ex.zones.node_zone(), ex.zones.len());
                let costs = index.costs(&travel, w)?;
                Ok(((travel, index), costs))
            },
            |(travel, index), r, tour| {
                let truth = examples[r].route.driven();
                let wrong = tour != truth;
                (index.phi(travel, truth), index.phi(travel, tour), wrong)
            },
        )
    }

    /// The perceptron's epochs over one station's examples. `prepare` builds the costs of
    /// example r for weights w (and a context), `features` returns Phi of the truth and of
    /// the prediction and whether they differ.
    fn run_perceptron<const N: usize, C>(
        &mut self,
        epochs: &Epochs<'_>,
        mut perceptron: Perceptron<N>,
        prepare: impl Fn(usize, &[f64; N]) -> Result<(C, CostMatrix), TspError>,
        features: impl Fn(&C, usize, &[usize]) -> ([f64; N], [f64; N], bool),
    ) -> Result<[f64; N], LearnError> {
        let n = epochs.examples;
        let mut warm: Vec<Option<Vec<usize>>> = vec![None; n];
        for epoch in 0..epochs.epochs {
            let mut mistakes = 0;
            for (step, r) in self
                .epoch_order(n, epochs.seed, epoch)
                .into_iter()
                .enumerate()
            {
                let (context, costs) = prepare(r, &perceptron.current())?;
                let call_seed = derive_seed(epochs.seed, (epoch * n + step) as u64);
                let tour = self.solve(&costs, call_seed, warm[r].as_deref())?;
                let (phi_true, phi_pred, wrong) = features(&context, r, &tour);
                perceptron.step(wrong, &phi_true, &phi_pred);
                mistakes += usize::from(wrong);
                warm[r] = Some(tour);
                self.tick(epochs.station, epochs.phase, epoch, mistakes)?;
            }
        }
        Ok(perceptron.result(epochs.averaged))
    }

    /// The visiting order of an epoch: shuffled with a seeded RNG, or the input order.
    fn epoch_order(&self, n: usize, seed: u64, epoch: usize) -> Vec<usize> {
        let mut order: Vec<usize> = (0..n).collect();
        if self.options.shuffle {
            order.shuffle(&mut seeded(derive_seed(seed, u64::MAX - epoch as u64)));
        }
        order
    }

    fn solve(
        &self,
        costs: &CostMatrix,
        seed: u64,
        warm: Option<&[usize]>,
    ) -> Result<Vec<usize>, LearnError> {
        self.check_cancel()?;
        let warm = warm.filter(|_| self.options.warm_start);
        let tour = solve_tour(
            self.solver,
            costs,
            &self.options.budget,
            self.cancel,
            seed,
            warm,
        )?;
        self.check_cancel()?;
        Ok(tour)
    }

    fn check_cancel(&self) -> Result<(), LearnError> {
        match self.cancel {
            Some(flag) if flag.load(Ordering::Relaxed) => Err(LearnError::Cancelled),
            _ => Ok(()),
        }
    }

    fn tick(
        &mut self,
        station: &str,
        phase: Phase,
        epoch: usize,
        mistakes: usize,
    ) -> Result<(), LearnError> {
        self.done += 1;
        self.progress.report(&TrainProgress {
            station,
            phase,
            epoch,
            done: self.done,
            total: self.total,
            mistakes,
        });
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learn::testutil::{history, BruteForce};
    use std::cell::RefCell;

    fn options() -> TrainOptions {
        TrainOptions {
            stage1_epochs: 2,
            stage2_epochs: 2,
            stage1_rate: 0.05,
            stage2_rate: 0.05,
            ..TrainOptions::default()
        }
    }

    #[test]
    fn training_is_deterministic_and_reports_every_call() {
        let routes = history();
        let calls = RefCell::new(Vec::new());
        let record = |p: &TrainProgress<'_>| calls.borrow_mut().push((p.phase, p.done, p.total));
        let a = train(
            &routes,
            ModelParams::default(),
            &options(),
            &BruteForce,
            &record,
            None,
        )
        .unwrap();
        let b = train(
            &routes,
            ModelParams::default(),
            &options(),
            &BruteForce,
            &NoProgress,
            None,
        )
        .unwrap();
        assert_eq!(a, b);
        let calls = calls.into_inner();
        assert_eq!(calls.len(), 4 * 5);
        assert_eq!(calls.last(), Some(&(Phase::Stage2, 20, 20)));
        assert_eq!(a.train_options, Some(options()));
        let w = a.stations["DTS1"].weights;
        assert!(w.stage1.iter().all(|&v| v >= 0.0));
        assert_eq!(w.stage2[0], options().initial.stage2[0]);
        assert_eq!(a.fallback, w);
    }

    #[test]
    fn the_perceptron_moves_towards_the_markov_weight_when_distance_misleads() {
        // The drivers' zone order crosses itself: distance alone mispredicts it, the
        // transition counts (leave-one-out: three other identical routes) predict it.
        let routes = history();
        let opts = TrainOptions {
            stage1_epochs: 3,
            ..distance_start()
        };
        let m = train(
            &routes,
            ModelParams::default(),
            &opts,
            &BruteForce,
            &NoProgress,
            None,
        )
        .unwrap();
        let w = m.stations["DTS1"].weights.stage1;
        assert!(w[1] > 0.0, "{w:?}");
        // With the learned weights, stage 1 reproduces the driven zone order.
        let ex_zones = InstanceZones::new(&routes[1].instance);
        let station = &m.stations["DTS1"];
        let params = station.zone_params(&m.params.zone_model);
        let f = zone_features(&params, &routes[1].instance, &ex_zones, Some(station), None);
        let tour = solve_tour(
            &BruteForce,
            &f.costs(w).unwrap(),
            &SolveBudget::default(),
            None,
            0,
            None,
        )
        .unwrap();
        assert_eq!(tour, ex_zones.sequence(routes[1].driven()));
    }

    fn with_travel_times(mut route: HistoricalRoute) -> HistoricalRoute {
        let nodes = route.instance.nodes();
        let n = nodes.len();
        let data = (0..n * n)
            .map(|k| {
                crate::domain::haversine_m(nodes[k / n].location, nodes[k % n].location) / 10.0
            })
            .collect();
        let travel = crate::domain::TravelMatrix::from_flat(n, data).unwrap();
        route.instance.set_travel(travel).unwrap();
        route
    }

    fn distance_start() -> TrainOptions {
        TrainOptions {
            initial: Weights {
                stage1: [1.0, 0.0],
                ..Weights::default()
            },
            stage1_epochs: 2,
            stage2_epochs: 0,
            stage1_rate: 0.5,
            shuffle: false,
            ..TrainOptions::default()
        }
    }

    #[test]
    fn extra_stage1_features_are_learned_only_when_enabled_and_stay_non_negative() {
        let routes = history();
        let fit = |features| {
            let opts = TrainOptions {
                stage1_features: features,
                ..distance_start()
            };
            train(
                &routes,
                ModelParams::default(),
                &opts,
                &BruteForce,
                &NoProgress,
                None,
            )
            .unwrap()
            .stations["DTS1"]
                .weights
        };
        assert_eq!(
            fit([false; EXTRA_FEATURES]).stage1_extra,
            [0.0; EXTRA_FEATURES]
        );
        let w = fit([true; EXTRA_FEATURES]);
        assert!(w.stage1_extra.iter().all(|&v| v >= 0.0), "{w:?}");
        // The drivers alternate parents: the parent-level p learns that.
        assert!(w.stage1_extra[0] > 0.0, "{w:?}");
    }

    #[test]
    fn validation_chooses_the_rate_that_predicts_the_later_routes() {
        let routes: Vec<HistoricalRoute> = history().into_iter().map(with_travel_times).collect();
        let opts = |all_counts| TrainOptions {
            validation: Some(Validation {
                fraction: 0.25,
                all_counts,
                rates: vec![0.0, 0.5],
                epochs: vec![2],
                averaged: vec![false],
                alphas: Vec::new(),
                ..Validation::default()
            }),
            ..distance_start()
        };
        for all_counts in [false, true] {
            let m = train(
                &routes,
                ModelParams::default(),
                &opts(all_counts),
                &BruteForce,
                &NoProgress,
                None,
            )
            .unwrap();
            let chosen = m.stations["DTS1"].stage1_setting;
            let expected = Stage1Setting {
                rate: 0.5,
                epochs: 2,
                averaged: false,
                alpha: None,
            };
            assert_eq!(chosen, Some(expected), "all_counts {all_counts}");
            assert!(m.stations["DTS1"].weights.stage1[1] > 0.0);
        }
        let opts = opts(false);
        // Without travel times there is nothing to validate on: the options' setting.
        let m = train(
            &history(),
            ModelParams::default(),
            &opts,
            &BruteForce,
            &NoProgress,
            None,
        )
        .unwrap();
        assert_eq!(m.stations["DTS1"].stage1_setting, None);
    }

    #[test]
    fn validation_chooses_the_pseudo_count_and_routing_uses_it() {
        // The history's zone order is in the counts, distance misleads. With the weights
        // held at (1, 1) (rate 0: the perceptron cannot rescale them), a huge alpha flattens
        // p until distance wins, so validation must keep the small one, whichever order
        // the grid lists them in.
        let routes: Vec<HistoricalRoute> = history().into_iter().map(with_travel_times).collect();
        for alphas in [vec![0.1, 1e4], vec![1e4, 0.1]] {
            let opts = TrainOptions {
                initial: Weights {
                    stage1: [1.0, 1.0],
                    ..Weights::default()
                },
                validation: Some(Validation {
                    fraction: 0.25,
                    rates: vec![0.0],
                    epochs: vec![2],
                    averaged: vec![false],
                    alphas,
                    ..Validation::default()
                }),
                // The paper's features and formula only: no parent-level estimate to fall
                // back on, so nothing but the pseudo-count decides how flat p is.
                stage1_features: [false; EXTRA_FEATURES],
                ..distance_start()
            };
            let mut params = ModelParams::default();
            params.zone_model.backoff = crate::learn::Backoff::None;
            let m = train(&routes, params, &opts, &BruteForce, &NoProgress, None).unwrap();
            let station = &m.stations["DTS1"];
            assert_eq!(station.stage1_setting.and_then(|s| s.alpha), Some(0.1));
            assert_eq!(station.zone_params(&m.params.zone_model).alpha, 0.1);
        }
        // The chosen alpha replaces the model parameters' when the station routes.
        let mut station = StationModel {
            zone_model: ZoneModel::new(),
            weights: Weights::default(),
            routes: 0,
            stage1_setting: None,
            stage2_setting: None,
        };
        let base = ZoneModelParams::default();
        assert_eq!(station.zone_params(&base), base);
        station.stage1_setting = Some(Stage1Setting {
            rate: 0.1,
            epochs: 1,
            averaged: true,
            alpha: Some(10.0),
        });
        assert_eq!(station.zone_params(&base).alpha, 10.0);
        let bad = TrainOptions {
            validation: Some(Validation {
                alphas: vec![-1.0],
                ..Validation::default()
            }),
            ..TrainOptions::default()
        };
        assert!(bad
            .check()
            .unwrap_err()
            .to_string()
            .contains("validation.alphas"));
    }

    #[test]
    fn validation_chooses_stage_two_and_progress_never_passes_its_total() {
        let routes: Vec<HistoricalRoute> = history().into_iter().map(with_travel_times).collect();
        let reports = RefCell::new(Vec::new());
        let record = |p: &TrainProgress<'_>| reports.borrow_mut().push((p.phase, p.done, p.total));
        let opts = TrainOptions {
            validation: Some(Validation {
                fraction: 0.25,
                ..Validation::default()
            }),
            ..options()
        };
        let m = train(
            &routes,
            ModelParams::default(),
            &opts,
            &BruteForce,
            &record,
            None,
        )
        .unwrap();
        let station = &m.stations["DTS1"];
        let chosen = station
            .stage2_setting
            .expect("validation chose a stage-2 setting");
        if chosen.rate == 0.0 {
            assert_eq!(station.weights.stage2, chosen.start);
        }
        let reports = reports.into_inner();
        assert!(reports.iter().any(|r| r.0 == Phase::Validation));
        for (k, &(_, done, total)) in reports.iter().enumerate() {
            assert_eq!(done, k + 1);
            assert!(done <= total, "report {k}: {done} of {total}");
        }
        let &(_, done, total) = reports.last().unwrap();
        assert_eq!(done, total);
    }

    #[test]
    fn cancellation_stops_training() {
        let flag = Arc::new(AtomicBool::new(true));
        let err = train(
            &history(),
            ModelParams::default(),
            &options(),
            &BruteForce,
            &NoProgress,
            Some(&flag),
        )
        .unwrap_err();
        assert!(matches!(err, LearnError::Cancelled));
        let huge = TrainOptions {
            stage1_epochs: usize::MAX,
            ..options()
        };
        assert!(matches!(
            huge.check(),
            Err(LearnError::InvalidOption {
                field: "stage1_epochs",
                ..
            })
        ));
        let grid = TrainOptions {
            validation: Some(Validation {
                rates: vec![1e-3; 1000],
                ..Validation::default()
            }),
            ..options()
        };
        assert!(matches!(
            grid.check(),
            Err(LearnError::InvalidOption {
                field: "validation.rates",
                ..
            })
        ));
        assert!(TrainOptions::default().check().is_ok());
        let bad = TrainOptions {
            stage1_rate: f64::NAN,
            ..options()
        };
        assert!(matches!(
            train(
                &history(),
                ModelParams::default(),
                &bad,
                &BruteForce,
                &NoProgress,
                None
            ),
            Err(LearnError::InvalidOption {
                field: "stage1_rate",
                ..
            })
        ));
        assert!(matches!(
            train(
                &[],
                ModelParams::default(),
                &options(),
                &BruteForce,
                &NoProgress,
                None
            ),
            Err(LearnError::NoRoutes)
        ));
    }

    #[test]
    fn trains_and_routes_real_sample_routes_with_the_default_solver() {
        use crate::data::dataset::{load_dataset, LoadOptions};
        use crate::learn::{RouteOptions, Router};
        let dir = std::path::Path::new("../shared/data/lmrrc/sample");
        let data = load_dataset(dir, &LoadOptions::all()).unwrap();
        let (test, train_set) = data.routes.split_first().unwrap();
        let solver = crate::tsp::DefaultSolver::default();
        let opts = TrainOptions {
            budget: SolveBudget {
                iterations: Some(50),
                millis: None,
            },
            stage1_rate: 0.01,
            stage2_rate: 0.01,
            ..TrainOptions::default()
        };
        let train_once = || {
            train(
                train_set,
                ModelParams::default(),
                &opts,
                &solver,
                &NoProgress,
                None,
            )
            .unwrap()
        };
        let model = train_once();
        assert_eq!(model, train_once());
        let options = RouteOptions {
            budget: opts.budget,
            ..RouteOptions::default()
        };
        let plan = Router::new(&model, &solver)
            .route(&test.instance, &options, None)
            .unwrap();
        crate::domain::check_order(&test.instance, &plan.order).unwrap();
        assert!(plan.travel_time_s > 0.0);
        assert_eq!(plan.zone_order.len(), plan.zone_sequence.len());
    }
}
