//! Validation: each station's training routes are cut again in time, and the stage-1
//! setting (alpha x rate x epochs x averaged) with the best zone score on the later part is
//! chosen, then stage 2's weights by the stop score, a challenger only when significantly
//! better than the paper's row. Held routes without travel times count for stage 1 (their
//! zone score uses estimated times) and not for stage 2 (a stop score needs real ones).

use super::error::LearnError;
use super::fit::{Trainer, ZoneExample};
use super::instance::TravelTimes;
use super::model::StationModel;
use super::options::{Stage1Setting, Stage2Setting, Validation};
use super::progress::Phase;
use super::protocol::route_zone_times;
use super::split::chronological_cut;
use super::stage1::STAGE1_FEATURES;
use super::stage2::ZoneOrderIndex;
use super::stop_travel::StopTravel;
use super::timing::{weigh, WindowMode};
use super::zone_model::ZoneModelParams;
use super::zone_timing::ZoneWindowMethod;
use crate::domain::HistoricalRoute;
use crate::rng::{derive_seed, stream};
use crate::score::{route_score, ZoneTimes};
use crate::tsp::TspError;

/// How many standard errors a stage-2 challenger must gain over the incumbent: a one-sided
/// test at 1% per challenger, 5% over the default five (Bonferroni). At one standard error,
/// validation picked a perceptron run for DLA3 that then lost on the test routes
/// (docs/research/2026-12-13-session-2-validated-stage-2.md).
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

/// The zone score's inputs of a route: its travel times, or for a route without them (a
/// driven zone order only) the great-circle estimate routing uses ([`TravelTimes`] at
/// `speed_mps`). The zone score needs travel times only to weigh how far apart zones are, so
/// a station whose history has no matrices still chooses its stage-1 setting instead of
/// falling back to the options' untuned one.
fn zone_times(route: &HistoricalRoute, speed_mps: f64) -> Option<ZoneTimes> {
    let travel = TravelTimes::matrix_or_estimate(route.instance(), speed_mps)?;
    Some(route_zone_times(route, &travel))
}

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

impl ValidationPart<'_> {
    /// The held routes with travel times: those stage 2's stop scores can use.
    fn scored(&self) -> usize {
        self.held
            .iter()
            .filter(|ex| ex.route.instance().travel().is_some())
            .count()
    }
}

/// A stage-2 setting and the weights it gives (learned on the fitting part, or its start).
type Stage2Choice = (Stage2Setting, [f64; 7]);

/// How `soft` keeps a station's windows: the lateness weight and stage 1's method.
type WindowsChoice = (f64, ZoneWindowMethod);

/// A windows candidate as validation compares it: whether it keeps at least as many
/// windows as the drivers did, how many it misses, its mean stop score.
type WindowsKey = (bool, usize, f64);

/// What validation chose for one station (`None`: nothing to validate on).
#[derive(Default)]
pub(super) struct Chosen {
    pub(super) stage1: Option<Stage1Setting>,
    pub(super) stage2: Option<Stage2Setting>,
    /// The lateness weight its windowed history chose ([`Trainer::choose_windows`]).
    pub(super) lateness_weight: Option<f64>,
    /// How stage 1 keeps its zone windows, chosen with the weight.
    pub(super) zone_window_method: Option<ZoneWindowMethod>,
}

impl Trainer<'_> {
    /// Chooses both stages' settings on the chronologically last part of the station's
    /// training routes, trained on the rest: stage 1 by the mean zone score, then stage 2
    /// (on the zone orders the chosen stage 1 predicts) by the mean stop score.
    pub(super) fn validate(
        &mut self,
        code: &str,
        station: &StationModel,
        routes: &[&HistoricalRoute],
        validation: &Validation,
        seed: u64,
    ) -> Result<Chosen, LearnError> {
        let (fit, held) = chronological_cut(routes, validation.fraction);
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
            let Some(part) = self.validation_part(&cut, validation, &params)? else {
                return Ok(Chosen::default());
            };
            parts.push((alpha, part));
        }
        let (fit, held, scored, windowed) = parts.first().map_or((0, 0, 0, 0), |(_, p)| {
            let windowed = p.held.iter().filter(|ex| windowed(ex)).count();
            (p.fit.len(), p.held.len(), p.scored(), windowed)
        });
        let remaining = self.options.validation_calls(fit, held, scored, windowed);
        let o = self.options;
        let planned_final =
            self.options
                .final_calls(routes.len(), &o.stage1_default(), &o.stage2_default());
        self.replan(remaining + planned_final);
        let (setting1, w1) = self.choose_stage1(code, &parts, validation, seed)?;
        if scored == 0 {
            // Stop scores need real travel times, so stage 2 cannot be chosen here. Its
            // perceptron would run unmeasured: keep the grid's first setting that does not
            // train (the default grid's is the paper's row as it is, what validation kept
            // on every shared station it could measure;
            // docs/research/2026-12-18-session-9-next-zone-signals.md, "Stage 2 without
            // travel times"). A grid with no such setting: the options' own.
            let kept = validation
                .stage2_settings()
                .into_iter()
                .find(|s| !s.trains(self.options.stage2_epochs));
            return Ok(Chosen {
                stage1: Some(setting1),
                stage2: kept,
                lateness_weight: None,
                zone_window_method: None,
            });
        }
        let fallback;
        let part = match parts.iter().find(|(alpha, _)| *alpha == setting1.alpha) {
            Some((_, part)) => part,
            // No setting was tried (an empty grid): the options' own, with the model's alpha.
            None => {
                fallback = self.validation_part(&cut, validation, &self.zone_params(None))?;
                match &fallback {
                    Some(part) => part,
                    None => return Ok(Chosen::default()),
                }
            }
        };
        let (setting2, w2) = self.choose_stage2(
            code,
            part,
            w1,
            validation,
            derive_seed(seed, stream::VALIDATION_STAGE2),
        )?;
        let windows = self.choose_windows(
            code,
            part,
            w1,
            &w2,
            validation,
            derive_seed(seed, stream::VALIDATION_LATENESS),
        )?;
        Ok(Chosen {
            stage1: Some(setting1),
            stage2: Some(setting2),
            lateness_weight: windows.map(|(weight, _)| weight),
            zone_window_method: windows.map(|(_, method)| method),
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
        let mut part = StationModel::from_routes(fit, &self.params.zone_model.labels);
        part.weights = station.weights;
        part
    }

    /// The validation cut's examples with the zone parameters `params`; `None` when either
    /// part would be empty.
    fn validation_part<'r>(
        &self,
        cut: &ValidationCut<'_, 'r>,
        validation: &Validation,
        params: &ZoneModelParams,
    ) -> Result<Option<ValidationPart<'r>>, TspError> {
        let loo = self.options.leave_one_out;
        let fit: Vec<ZoneExample> = cut
            .fit
            .iter()
            .map(|r| self.zone_example(cut.counts, r, loo, params))
            .collect::<Result<_, _>>()?;
        let mut held = Vec::new();
        let mut held_zone_times = Vec::new();
        for r in &cut.held {
            let Some(times) = zone_times(r, self.params.speed_mps) else {
                continue;
            };
            held.push(self.zone_example(cut.counts, r, validation.all_counts, params)?);
            held_zone_times.push(times);
        }
        Ok(
            (!fit.is_empty() && !held.is_empty()).then_some(ValidationPart {
                fit,
                held,
                held_zone_times,
            }),
        )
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
    /// start, kept when its rate is 0) is the incumbent: the hand weights, which sit near a
    /// local optimum (docs/method.md, "Stage-2 perceptron"). Another candidate replaces it
    /// only when its mean improvement over the same validation routes is significant
    /// ([`CHALLENGER_Z`] standard errors of the paired differences), because on a few dozen
    /// routes smaller gains are noise that does not carry over to later routes; among
    /// those, the best mean wins.
    fn choose_stage2(
        &mut self,
        code: &str,
        part: &ValidationPart<'_>,
        stage1: [f64; STAGE1_FEATURES],
        validation: &Validation,
        seed: u64,
    ) -> Result<Stage2Choice, LearnError> {
        let phase = Phase::Validation;
        let fit_tours = self.predict_zone_orders(code, phase, &part.fit, stage1, seed)?;
        let held_tours = self.predict_zone_orders(code, phase, &part.held, stage1, seed)?;
        let held: Vec<&ZoneExample> = part.held.iter().collect();
        let mut incumbent: Option<(Vec<f64>, Stage2Choice)> = None;
        let mut best: Option<(f64, Stage2Choice)> = None;
        for setting in validation.stage2_settings() {
            let w = if setting.trains(self.options.stage2_epochs) {
                self.stage2(code, phase, &part.fit, &fit_tours, &setting, seed)?
            } else {
                setting.start
            };
            let windows = (self.options.time_windows, self.options.lateness_weight);
            let scores = self.held_stop_scores(code, &held, &held_tours, &w, windows, seed)?;
            let Some((base, _)) = &incumbent else {
                incumbent = Some((scores, (setting, w)));
                continue;
            };
            let (gain, standard_error) = paired_gain(base, &scores);
            if gain > CHALLENGER_Z * standard_error && best.is_none_or(|(b, _)| gain > b) {
                best = Some((gain, (setting, w)));
            }
        }
        let incumbent = incumbent.map(|(_, chosen)| chosen);
        Ok(best
            .map(|(_, chosen)| chosen)
            .or(incumbent)
            .unwrap_or_else(|| {
                let setting = self.options.stage2_default();
                (setting, setting.start)
            }))
    }

    /// The stop scores of the `held` examples with real travel times ([`Self::held_plans`]).
    fn held_stop_scores(
        &mut self,
        code: &str,
        held: &[&ZoneExample],
        zone_tours: &[Vec<usize>],
        w: &[f64; 7],
        windows: (WindowMode, f64),
        seed: u64,
    ) -> Result<Vec<f64>, LearnError> {
        let plans = self.held_plans(code, held, zone_tours, w, windows, seed)?;
        Ok(plans.into_iter().map(|(_, score)| score).collect())
    }

    /// The plans of the `held` examples with real travel times and their stop scores, each
    /// solved from its zone tour in `zone_tours` with stage-2 weights `w` and its windows
    /// kept under `mode`, weighed at `lateness` (under `soft`).
    fn held_plans(
        &mut self,
        code: &str,
        held: &[&ZoneExample],
        zone_tours: &[Vec<usize>],
        w: &[f64; 7],
        (mode, lateness): (WindowMode, f64),
        seed: u64,
    ) -> Result<Vec<(Vec<usize>, f64)>, LearnError> {
        let (speed, share) = (self.params.speed_mps, self.params.straight_line_share);
        let mut plans = Vec::with_capacity(held.len());
        for (r, (ex, zone_tour)) in held.iter().zip(zone_tours).enumerate() {
            let instance = ex.route.instance();
            let Some(matrix) = instance.travel() else {
                continue; // its zone score used estimated times; a stop score cannot
            };
            let travel = StopTravel::new(instance, &TravelTimes::new(instance, speed), share);
            let index = ZoneOrderIndex::new(zone_tour, ex.zones.node_zone(), ex.zones.len());
            let costs = index.costs(&travel, w)?;
            let start = index.zone_ordered_tour(&costs);
            let windows = weigh(ex.stop_windows(mode), &costs, mode, lateness)?;
            let seed = derive_seed(seed, r as u64);
            let tour = self.solve_from(&costs, windows.as_deref(), seed, Some(&start))?;
            self.tick(code, Phase::Validation, 0, 0)?;
            let score = route_score(ex.route.driven(), &tour, matrix);
            plans.push((tour, score));
        }
        Ok(plans)
    }

    /// How `soft` keeps the windows of this station's routes: the lateness weight of
    /// [`Validation::lateness_weights`] and the [`ZoneWindowMethod`] whose plans of the held
    /// routes with windows (and travel times) are closest to the drivers' (lowest mean stop
    /// score) among those that keep at least as many of the windows as the drivers did on
    /// the same routes; when none does, the one that keeps the most. Ties keep the earlier
    /// candidate (weights in the grid's order, searching before detours). The stage
    /// weights are the ones already chosen, whatever windows training itself kept. `None`
    /// when no held route has windows or the grid is empty: routing then searches at
    /// [`super::timing::LATENESS_WEIGHT`].
    ///
    /// Why the drivers' rate bounds it: the stop score alone prefers plans that keep
    /// fewer windows than the drivers do (opening hours the drivers keep with a detour,
    /// docs/time-windows.md, "Zone detours"), and dispatchers send windows to have them
    /// kept; the drivers show how many can be kept while driving their way.
    fn choose_windows(
        &mut self,
        code: &str,
        part: &ValidationPart<'_>,
        stage1: [f64; STAGE1_FEATURES],
        stage2: &[f64; 7],
        validation: &Validation,
        seed: u64,
    ) -> Result<Option<WindowsChoice>, LearnError> {
        let windowed: Vec<&ZoneExample> = part.held.iter().filter(|ex| windowed(ex)).collect();
        if windowed.is_empty() {
            return Ok(None);
        }
        let drivers_late: usize = windowed
            .iter()
            .map(|ex| late_windows(ex, ex.route.driven()))
            .sum();
        let mut best: Option<(WindowsKey, WindowsChoice)> = None;
        for method in ZoneWindowMethod::ALL {
            for &weight in &validation.lateness_weights {
                let phase = Phase::Validation;
                let keeping = (WindowMode::Soft, weight, method);
                let tours =
                    self.predict_zone_orders_at(code, phase, &windowed, stage1, keeping, seed)?;
                let soft = (WindowMode::Soft, weight);
                let plans = self.held_plans(code, &windowed, &tours, stage2, soft, seed)?;
                let late: usize = windowed
                    .iter()
                    .zip(&plans)
                    .map(|(ex, (tour, _))| late_windows(ex, tour))
                    .sum();
                let mean = plans.iter().map(|(_, s)| s).sum::<f64>() / plans.len().max(1) as f64;
                let key = (late <= drivers_late, late, mean);
                if best.is_none_or(|(b, _)| preferred(key, b)) {
                    best = Some((key, (weight, method)));
                }
            }
        }
        Ok(best.map(|(_, chosen)| chosen))
    }
}

/// Whether candidate `a` beats `b`: meeting the drivers' rate first; among those that meet
/// it the lower score, among those that do not the fewer late windows (then the lower
/// score).
fn preferred(a: WindowsKey, b: WindowsKey) -> bool {
    match (a.0, b.0) {
        (true, false) => true,
        (false, true) => false,
        (true, true) => a.2 < b.2,
        (false, false) => a.1 < b.1 || (a.1 == b.1 && a.2 < b.2),
    }
}

/// How many of a validation example's windows `tour` misses (served after the window's
/// end, under the schedule rules).
fn late_windows(ex: &ZoneExample, tour: &[usize]) -> usize {
    ex.stop_windows(WindowMode::Strict).map_or(0, |w| {
        w.schedule(tour)
            .visits
            .iter()
            .filter(|v| v.late_s > 0.0)
            .count()
    })
}

/// Whether a validation example's plans can show what its windows change: it has windows
/// to keep and real travel times to score with.
pub(super) fn windowed(ex: &ZoneExample) -> bool {
    ex.windows.is_some() && ex.route.instance().travel().is_some()
}

#[cfg(test)]
mod tests {
    use super::preferred;

    #[test]
    fn keeping_the_drivers_rate_comes_before_the_score() {
        // (meets the drivers' rate, late windows, mean stop score)
        let keeps = (true, 3, 0.05);
        assert!(preferred(keeps, (false, 10, 0.04)));
        assert!(!preferred((false, 10, 0.04), keeps));
        // Among those that keep it, the lower score; ties keep the earlier.
        assert!(preferred((true, 5, 0.04), keeps));
        assert!(!preferred((true, 0, 0.05), keeps));
        // Among those that do not, fewer late windows, then the lower score.
        assert!(preferred((false, 8, 0.09), (false, 10, 0.04)));
        assert!(preferred((false, 10, 0.03), (false, 10, 0.04)));
        assert!(!preferred((false, 10, 0.04), (false, 10, 0.04)));
    }
}
