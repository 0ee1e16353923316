//! Every knob of training ([`TrainOptions`]), the validation grid ([`Validation`]), the
//! settings validation chooses per station, and how many TSP calls a station's training
//! is planned to make (its progress total). The options' bounds are in [`super::bounds`].

use super::solve::SolveBudget;
use super::split::chronological_cut;
use super::stage1::EXTRA_FEATURES;
use super::stage2::{PAPER_PENALTIES, PAPER_PENALTIES_MILD};
use super::timing::{keeps_windows, WindowMode, LATENESS_WEIGHT};
use super::weights::Weights;
use crate::domain::HistoricalRoute;
use serde::{Deserialize, Serialize};

/// The default iteration budget of a training TSP call. Measured on the three shared
/// stations (docs/research/2026-12-13-learning-core.md): 500 kicks learn the same stage-1
/// weights as the solver's default budget, and a held-out stop score within noise of it,
/// while one epoch of both stages over 352 routes takes seconds on one core.
pub const TRAIN_ITERATIONS: u64 = 500;

/// Every knob of training; each can be measured by `evaluate`. An unknown key is refused,
/// so a misspelt option (`POST /train`'s `params`) is an error, not a default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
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
    /// Estimate p without the training route's own counts (the default; docs/method.md,
    /// "Leave-one-out").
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
    /// How the perceptron's predicted tours treat the training routes' windows (routes
    /// with a departure and windowed stops, from package data): as routing will, so the
    /// weights are learned under the constraints the router applies
    /// (docs/time-windows.md, "Training under windows"). `ignore` trains as before.
    pub time_windows: WindowMode,
    /// Under [`WindowMode::Soft`]: seconds of travel a second of lateness costs in the
    /// predicted tours (routing's default unless set).
    pub lateness_weight: f64,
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
    /// The lateness weights tried (with `soft` windows, whatever `time_windows` training
    /// keeps), each with both [`crate::learn::ZoneWindowMethod`]s, on the validation routes
    /// that have windows; the station keeps the pair whose plans are closest to its
    /// drivers' among those keeping as many windows as the drivers did (ties keep the
    /// earlier) and routes `soft` with it. Empty, or no windowed history: routing's
    /// default.
    pub lateness_weights: Vec<f64>,
}

impl Default for Validation {
    fn default() -> Self {
        Validation {
            fraction: 0.2,
            all_counts: false,
            // Stage 1 starts from zero weights (`TrainOptions::initial`), so the rate only
            // scales them and the argmin does not see the scale: one rate is enough.
            rates: vec![1e-3],
            // More epochs of the averaged perceptron depend less on the shuffle: with {1, 3}
            // the same chosen setting scored a station visibly differently by seed; with
            // {3, 10} the default's mean over four seeds improved, for three times the
            // training time (docs/research/2026-12-13-session-3-validated-alpha.md).
            epochs: vec![3, 10],
            // The averaged perceptron: over four seeds it kept the held-out zone score in a
            // band several times narrower than the last weights did, which once drove w_d
            // nearly to 0 (docs/research/2026-12-13-session-2-validated-stage-2.md).
            averaged: vec![true],
            stage2_starts: vec![PAPER_PENALTIES, PAPER_PENALTIES_MILD],
            stage2_rates: vec![0.0, 1e-3, 1e-2],
            // Log-spaced around the default 0.1 (docs/method.md, "Transition
            // probabilities"). The pseudo-count sets how far a sparse row of counts is
            // trusted against distance; on the three shared stations a larger one helped
            // every station (docs/research/2026-12-13-session-3-validated-alpha.md).
            alphas: vec![0.1, 1.0, 10.0],
            // Log-spaced below routing's default 1, first so that ties keep it. On the
            // shared stations' real windows (opening hours) every step down brought plans
            // closer to the drivers'; on windows that tell where the driver was, 1 is best
            // (docs/research/2026-12-25-issue-26-training-under-windows.md).
            lateness_weights: vec![LATENESS_WEIGHT, 0.1, 0.01],
        }
    }
}

impl Validation {
    /// Stage 1's candidate pseudo-counts (`None`: the model parameters').
    pub(super) fn alpha_candidates(&self) -> Vec<Option<f64>> {
        if self.alphas.is_empty() {
            vec![None]
        } else {
            self.alphas.iter().copied().map(Some).collect()
        }
    }

    pub(super) fn settings(&self) -> Vec<Stage1Setting> {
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

    pub(super) fn stage2_settings(&self) -> Vec<Stage2Setting> {
        let mut out = Vec::new();
        for &start in &self.stage2_starts {
            for &rate in &self.stage2_rates {
                out.push(Stage2Setting { start, rate });
            }
        }
        out
    }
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
    pub(super) fn trains(&self, epochs: usize) -> bool {
        self.rate > 0.0 && epochs > 0
    }
}

impl TrainOptions {
    /// Stage 1's setting when validation does not choose one.
    pub(super) fn stage1_default(&self) -> Stage1Setting {
        Stage1Setting {
            rate: self.stage1_rate,
            epochs: self.stage1_epochs,
            averaged: self.averaged,
            alpha: None,
        }
    }

    /// Stage 2's setting when validation does not choose one.
    pub(super) fn stage2_default(&self) -> Stage2Setting {
        Stage2Setting {
            start: self.initial.stage2,
            rate: self.stage2_rate,
        }
    }

    /// The TSP calls of the final fit of a station of `n` routes with these settings.
    pub(super) fn final_calls(
        &self,
        n: usize,
        stage1: &Stage1Setting,
        stage2: &Stage2Setting,
    ) -> usize {
        let stage2_calls = if stage2.trains(self.stage2_epochs) {
            n * (1 + self.stage2_epochs)
        } else {
            0
        };
        n * stage1.epochs + stage2_calls
    }

    /// The TSP calls validation makes for a station of `fit` and `held` routes, `scored` of
    /// the held ones with travel times (stage 2 is chosen on those only; with none, not at
    /// all), `windowed` of those with windows too (the lateness weight is chosen on them,
    /// two calls per route and candidate).
    pub(super) fn validation_calls(
        &self,
        fit: usize,
        held: usize,
        scored: usize,
        windowed: usize,
    ) -> usize {
        let Some(v) = &self.validation else {
            return 0;
        };
        if fit == 0 || held == 0 {
            return 0;
        }
        let stage1: usize = v.settings().iter().map(|s| s.epochs * fit + held).sum();
        if scored == 0 {
            return stage1;
        }
        let epochs = self.stage2_epochs;
        let stage2: usize = v
            .stage2_settings()
            .iter()
            .map(|s| if s.trains(epochs) { epochs * fit } else { 0 } + scored)
            .sum();
        // Both stages per held windowed route, per weight and zone window method.
        let methods = crate::learn::ZoneWindowMethod::ALL.len();
        let lateness = 2 * windowed * v.lateness_weights.len() * methods;
        stage1 + fit + held + stage2 + lateness
    }

    /// The TSP calls training a station on `routes` is expected to make before validation
    /// has chosen (its first progress report's `total`; the total is re-announced as
    /// validation chooses settings, and never falls below `done`).
    pub fn planned_calls(&self, routes: &[&HistoricalRoute]) -> usize {
        let (fit, held, scored, windowed) = match &self.validation {
            Some(v) => {
                let (fit, held) = chronological_cut(routes, v.fraction);
                let scored: Vec<_> = held
                    .iter()
                    .filter(|r| r.instance().travel().is_some())
                    .collect();
                let windowed = scored
                    .iter()
                    .filter(|r| keeps_windows(r.instance()))
                    .count();
                (fit.len(), held.len(), scored.len(), windowed)
            }
            None => (0, 0, 0, 0),
        };
        self.validation_calls(fit, held, scored, windowed)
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
            initial: Weights {
                // From zero the perceptron's stage-1 weights, and so its zone orders, do
                // not depend on the rate (every update scales with it); from (1, 1) the
                // rate decided how far the weights left that start, and validation's choice
                // of it was noisy (1e-4 to 1e-2 between similar stations). Measured, the
                // zero start with one rate scores better than (1, 1) with the rate grid
                // (docs/research/2026-12-18-session-6-closer-to-the-driver.md).
                stage1: [0.0, 0.0],
                ..Weights::default()
            },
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
            time_windows: WindowMode::default(),
            lateness_weight: LATENESS_WEIGHT,
        }
    }
}
