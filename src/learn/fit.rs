//! The structured perceptron's loops over one station's examples: stage 1 on the zone
//! orders, the zone orders stage 2 trains on, stage 2 on the stop orders; every TSP call
//! counted for progress and checked for cancellation.

use super::error::LearnError;
use super::features::{zone_features, LeftOut};
use super::instance::TravelTimes;
use super::model::{ModelParams, StationModel};
use super::options::{Stage1Setting, Stage2Setting, TrainOptions};
use super::perceptron::{Direction, Perceptron};
use super::progress::{Phase, Progress, StationProgress};
use super::solve::solve_timed_tour;
use super::stage1::{ZoneFeatures, STAGE1_FEATURES};
use super::stage2::ZoneOrderIndex;
use super::stop_travel::StopTravel;
use super::timing::{weigh, RouteTiming, WindowMode};
use super::zone_model::ZoneModelParams;
use super::zone_timing::{zone_windows, ZoneWindowMethod};
use crate::domain::{HistoricalRoute, RouteZones};
use crate::rng::{derive_seed, seeded, stream};
use crate::tsp::{CostMatrix, TimeWindows, TspError, TspSolver};
use rand::seq::SliceRandom;
use std::borrow::Cow;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// One training example of stage 1.
pub(super) struct ZoneExample<'r> {
    pub(super) route: &'r HistoricalRoute,
    pub(super) zones: RouteZones,
    pub(super) features: ZoneFeatures,
    pub(super) truth: Vec<usize>,
    /// Its windows (`None`: the route has none). Kept even when training ignores them:
    /// validation chooses the lateness weight routing uses on them.
    pub(super) windows: Option<ExampleWindows>,
}

impl ZoneExample<'_> {
    /// The zones' windows a stage-1 prediction keeps under `mode` (none under `ignore`).
    pub(super) fn zone_windows(&self, mode: WindowMode) -> Option<&TimeWindows> {
        self.kept(mode)?.zones.as_ref()
    }

    /// The stops' windows a stage-2 prediction keeps under `mode` (none under `ignore`).
    pub(super) fn stop_windows(&self, mode: WindowMode) -> Option<&TimeWindows> {
        Some(&self.kept(mode)?.stops)
    }

    fn kept(&self, mode: WindowMode) -> Option<&ExampleWindows> {
        self.windows.as_ref().filter(|_| mode != WindowMode::Ignore)
    }
}

/// A training route's windows as routing keeps them: its stops' (stage 2) and its zones'
/// ([`zone_windows`], stage 1), before they are weighed against a step's costs.
pub(super) struct ExampleWindows {
    stops: TimeWindows,
    zones: Option<TimeWindows>,
}

impl ExampleWindows {
    /// The route's windows, `None` when it has none to keep (no window, or no departure).
    fn of(
        route: &HistoricalRoute,
        zones: &RouteZones,
        speed_mps: f64,
    ) -> Result<Option<Self>, TspError> {
        let instance = route.instance();
        let timing = RouteTiming::new(instance, &TravelTimes::new(instance, speed_mps))?;
        let Some(stops) = timing.for_solver(WindowMode::Soft) else {
            return Ok(None);
        };
        Ok(Some(ExampleWindows {
            zones: zone_windows(stops, zones)?,
            stops: timing.windows,
        }))
    }
}

/// What `prepare` gives one perceptron step ([`Trainer::run_perceptron`]): a context for
/// the features, the costs, a start tour and the windows the prediction keeps.
pub(super) type Prepared<'w, C> = (
    C,
    CostMatrix,
    Option<Vec<usize>>,
    Option<Cow<'w, TimeWindows>>,
);

/// What one perceptron run iterates over.
pub(super) struct Epochs<'a> {
    pub(super) station: &'a str,
    /// What the run's progress reports say (the validation runs report `Validation`).
    pub(super) phase: Phase,
    pub(super) epochs: usize,
    pub(super) examples: usize,
    pub(super) seed: u64,
    pub(super) averaged: bool,
}

/// One station's training: its options, the oracle, and the count of its TSP calls.
pub(super) struct Trainer<'a> {
    pub(super) params: &'a ModelParams,
    pub(super) options: &'a TrainOptions,
    pub(super) solver: &'a dyn TspSolver,
    pub(super) progress: &'a dyn Progress,
    pub(super) cancel: Option<&'a Arc<AtomicBool>>,
    /// TSP calls made so far, and the planned total (`done <= total` always holds).
    pub(super) done: usize,
    pub(super) total: usize,
}

impl Trainer<'_> {
    /// Re-announces the total once the station's remaining calls are known.
    pub(super) fn replan(&mut self, remaining_here: usize) {
        self.total = self.done + remaining_here;
    }

    /// The model's zone-model parameters with `alpha` in place of theirs (when given).
    pub(super) fn zone_params(&self, alpha: Option<f64>) -> ZoneModelParams {
        let mut params = self.params.zone_model;
        if let Some(alpha) = alpha {
            params.alpha = alpha;
        }
        params
    }

    pub(super) fn zone_example<'r>(
        &self,
        station: &StationModel,
        route: &'r HistoricalRoute,
        leave_one_out: bool,
        params: &ZoneModelParams,
    ) -> Result<ZoneExample<'r>, TspError> {
        let zones = RouteZones::of(route.instance());
        let windows = ExampleWindows::of(route, &zones, self.params.speed_mps)?;
        let left_out = leave_one_out.then(|| {
            let weight = params.labels.weight(route.label());
            LeftOut {
                transitions: station
                    .zone_model
                    .transitions(&zones.sequence_names(route.driven()), weight),
                route_id: route.instance().route_id(),
            }
        });
        let features = zone_features(
            params,
            self.params.references(),
            route.instance(),
            &zones,
            Some(station),
            left_out.as_ref(),
        );
        let truth = zones.sequence(route.driven());
        Ok(ZoneExample {
            route,
            zones,
            features,
            truth,
            windows,
        })
    }

    pub(super) fn stage1(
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
            |r, w| {
                let ex = examples[r];
                let costs = ex.features.costs_all(w)?;
                let windows = ex.zone_windows(o.time_windows);
                let windows = weigh(windows, &costs, o.time_windows, o.lateness_weight)?;
                Ok(((), costs, None, windows))
            },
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
    pub(super) fn predict_zone_orders(
        &mut self,
        code: &str,
        phase: Phase,
        examples: &[ZoneExample],
        w: [f64; STAGE1_FEATURES],
        seed: u64,
    ) -> Result<Vec<Vec<usize>>, LearnError> {
        let (mode, lateness) = (self.options.time_windows, self.options.lateness_weight);
        let examples: Vec<&ZoneExample> = examples.iter().collect();
        let keeping = (mode, lateness, ZoneWindowMethod::Search);
        self.predict_zone_orders_at(code, phase, &examples, w, keeping, seed)
    }

    /// [`Trainer::predict_zone_orders`] with windows kept under `mode` by `method`, weighed
    /// at `lateness` seconds of travel per second late (under `soft`).
    pub(super) fn predict_zone_orders_at(
        &mut self,
        code: &str,
        phase: Phase,
        examples: &[&ZoneExample],
        w: [f64; STAGE1_FEATURES],
        (mode, lateness, method): (WindowMode, f64, ZoneWindowMethod),
        seed: u64,
    ) -> Result<Vec<Vec<usize>>, LearnError> {
        let mut tours = Vec::with_capacity(examples.len());
        for (r, ex) in examples.iter().enumerate() {
            let costs = ex.features.costs_all(&w)?;
            let windows = weigh(ex.zone_windows(mode), &costs, mode, lateness)?;
            let seed = derive_seed(seed, r as u64);
            let tour = method.keep(&costs, windows.as_deref(), |w| {
                self.solve(&costs, w, seed, None)
            })?;
            tours.push(tour);
            self.tick(code, phase, 0, 0)?;
        }
        Ok(tours)
    }

    pub(super) fn stage2(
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
        let (speed, share) = (self.params.speed_mps, self.params.straight_line_share);
        self.run_perceptron(
            &epochs,
            perceptron,
            |r, w| {
                let ex = &examples[r];
                let instance = ex.route.instance();
                let travel = StopTravel::new(instance, &TravelTimes::new(instance, speed), share);
                let index =
                    ZoneOrderIndex::new(&zone_tours[r], ex.zones.node_zone(), ex.zones.len());
                let costs = index.costs(&travel, w)?;
                let start = index.zone_ordered_tour(&costs);
                let windows = ex.stop_windows(o.time_windows);
                let windows = weigh(windows, &costs, o.time_windows, o.lateness_weight)?;
                Ok(((travel, index), costs, Some(start), windows))
            },
            |(travel, index), r, tour| {
                let truth = examples[r].route.driven();
                let wrong = tour != truth;
                (index.phi(travel, truth), index.phi(travel, tour), wrong)
            },
        )
    }

    /// The perceptron's epochs over one station's examples. `prepare` builds the costs of
    /// example r for weights w (and a context, a start tour for the solver when the
    /// example has no previous prediction yet: stage 2 starts from the zone order, as
    /// routing does, and the windows the prediction keeps), `features` returns Phi of the
    /// truth and of the prediction and whether they differ.
    pub(super) fn run_perceptron<'w, const N: usize, C>(
        &mut self,
        epochs: &Epochs<'_>,
        mut perceptron: Perceptron<N>,
        prepare: impl Fn(usize, &[f64; N]) -> Result<Prepared<'w, C>, TspError>,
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
                let (context, costs, start, windows) = prepare(r, &perceptron.current())?;
                let call_seed = derive_seed(epochs.seed, (epoch * n + step) as u64);
                let previous = warm[r].as_deref().filter(|_| self.options.warm_start);
                let from = previous.or(start.as_deref());
                let tour = self.solve_from(&costs, windows.as_deref(), call_seed, from)?;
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
    pub(super) fn epoch_order(&self, n: usize, seed: u64, epoch: usize) -> Vec<usize> {
        let mut order: Vec<usize> = (0..n).collect();
        if self.options.shuffle {
            order.shuffle(&mut seeded(derive_seed(
                seed,
                stream::EPOCH_SHUFFLE - epoch as u64,
            )));
        }
        order
    }

    /// One TSP call from the example's previous prediction (when `warm_start` is on).
    pub(super) fn solve(
        &self,
        costs: &CostMatrix,
        windows: Option<&TimeWindows>,
        seed: u64,
        warm: Option<&[usize]>,
    ) -> Result<Vec<usize>, LearnError> {
        self.solve_from(
            costs,
            windows,
            seed,
            warm.filter(|_| self.options.warm_start),
        )
    }

    /// One TSP call from a given start (not a previous prediction: `warm_start` does not
    /// apply), the solver keeping the cheaper of it and its own construction.
    pub(super) fn solve_from(
        &self,
        costs: &CostMatrix,
        windows: Option<&TimeWindows>,
        seed: u64,
        start: Option<&[usize]>,
    ) -> Result<Vec<usize>, LearnError> {
        self.check_cancel()?;
        let tour = solve_timed_tour(
            self.solver,
            costs,
            windows,
            &self.options.budget,
            self.cancel,
            seed,
            start,
        )?;
        self.check_cancel()?;
        Ok(tour)
    }

    pub(super) fn check_cancel(&self) -> Result<(), LearnError> {
        match self.cancel {
            Some(flag) if flag.load(Ordering::Relaxed) => Err(LearnError::Cancelled),
            _ => Ok(()),
        }
    }

    pub(super) fn tick(
        &mut self,
        station: &str,
        phase: Phase,
        epoch: usize,
        mistakes: usize,
    ) -> Result<(), LearnError> {
        self.done += 1;
        self.progress.report(&StationProgress {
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
