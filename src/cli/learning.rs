//! What `train`, `route` and `evaluate` share: training flags, data loading with the split,
//! stations trained in parallel, progress bars.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;
use routelore::data::{load_dataset, LoadOptions};
use routelore::domain::{HistoricalRoute, Quality};
use routelore::learn::bounds::check_lateness_weight;
use routelore::learn::reference::{ReferenceWeighting, DEFAULT_REFERENCES};
use routelore::learn::stage1::{EXTRA_FEATURES, EXTRA_FEATURE_NAMES};
use routelore::learn::{
    assemble_model, planned_totals, routes_by_station, split_routes, train_station, Backoff,
    LabelWeights, LearnError, Model, ModelParams, RouteOptions, SolveBudget, Split, SplitSpec,
    StationProgress, StationResult, StraightLineShare, TrainOptions, WindowMode, LATENESS_WEIGHT,
    TRAIN_ITERATIONS,
};
use routelore::tsp::DefaultSolver;
use std::error::Error;
use std::path::PathBuf;

/// Where the routes come from and how they are split.
#[derive(clap::Args, Clone)]
pub struct DataArgs {
    /// A model-build directory (route_data.json, actual_sequences.json, travel_times.json,
    /// each plain or .gz).
    #[arg(long)]
    pub data: PathBuf,
    /// Only these station codes (comma-separated).
    #[arg(long, value_delimiter = ',')]
    pub stations: Option<Vec<String>>,
    /// Also read package_data.json (plain or .gz) from `--data`: stops' service times and
    /// time windows, which routing weighs (`soft`, the router's default) where a route has
    /// them; training does not use them.
    #[arg(long)]
    pub package_data: bool,
}

/// Every training option (defaults: `TrainOptions::default()`).
#[derive(clap::Args, Clone)]
pub struct TrainFlags {
    /// Perceptron epochs of each stage.
    #[arg(long, default_value_t = 1)]
    pub epochs: usize,
    /// Learning rate delta of stage 2, and of stage 1 with `--no-validation` (by default
    /// stage 1's rate and epochs are chosen per station on a validation part of the
    /// training routes).
    #[arg(long, default_value_t = 1e-3)]
    pub learning_rate: f64,
    /// Use `--learning-rate` and `--epochs` for stage 1 instead of choosing them on the
    /// chronologically last 20% of each station's training routes.
    #[arg(long)]
    pub no_validation: bool,
    /// Learn only the paper's two stage-1 weights (none of the features beyond it).
    #[arg(long)]
    pub no_extra_features: bool,
    /// Stage-1 features beyond the paper not to learn (their weights stay 0), comma
    /// separated: parent_p, same_parent, neighbour_id, same_super, adjacent_super,
    /// reference_next, reference_before, block_step.
    #[arg(long, value_delimiter = ',', value_parser = parse_feature_name)]
    pub without_features: Vec<usize>,
    /// How many of the station's most similar driven routes (zone-set overlap) the
    /// reference features average.
    #[arg(long, default_value_t = DEFAULT_REFERENCES)]
    pub reference_routes: usize,
    /// How the reference features mix those routes: `confidence` (each by its share of
    /// their overlap, times the largest overlap, so routes without a close past route get
    /// weak reference features) or `share` (the share alone, what a model file without
    /// the setting uses).
    #[arg(long, default_value = "confidence")]
    pub reference_weighting: ReferenceWeighting,
    /// The straight line's share in stage 2's travel term, in [0, 1]: each stop pair costs
    /// (1 - s) times its driving time over the route's mean plus s times its great-circle
    /// distance over the mean (docs/research/2026-12-18-session-10-stage-2-on-foot.md). 0
    /// plans on driving times alone, as models before format 5.
    #[arg(long, default_value = "0.5")]
    pub straight_line_share: StraightLineShare,
    /// Weight of each label's routes in the zone counts, e.g. `High=1,Medium=1,Low=0`
    /// (0 excludes a label; unlisted labels keep 1).
    #[arg(long, value_parser = parse_label_weights)]
    pub label_weights: Option<LabelWeights>,
    /// Training seed. Each station draws from its own stream, derived from this seed and
    /// the station's code (`routelore::rng::station_seed`), so a station's model does not
    /// depend on which other stations are trained, nor on the thread count.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Return the averaged perceptron's weights.
    #[arg(long)]
    pub averaged: bool,
    /// Count each training route's own transitions when it is the example (off by default:
    /// leave-one-out, docs/method.md, "Leave-one-out").
    #[arg(long)]
    pub no_leave_one_out: bool,
    /// Start each TSP call from scratch instead of the route's previous prediction.
    #[arg(long)]
    pub no_warm_start: bool,
    /// Unseen zone transitions: `none` (pseudo-count) or `hierarchy` (zone-id ancestors).
    #[arg(long, default_value = "hierarchy", value_parser = parse_backoff)]
    pub backoff: Backoff,
    /// Transition pseudo-count alpha where validation does not choose one (`--no-validation`
    /// or an empty `--validation-alphas`).
    #[arg(long, default_value_t = 0.1, allow_negative_numbers = true)]
    pub alpha: f64,
    /// The pseudo-counts validation tries for stage 1, per station (comma-separated; empty:
    /// `--alpha` only).
    #[arg(long, default_value = "0.1,1,10", value_parser = parse_alphas)]
    pub validation_alphas: AlphaList,
    /// The stage-1 epoch counts validation tries (comma-separated; default the core's,
    /// 3 and 10).
    #[arg(long, value_delimiter = ',')]
    pub validation_epochs: Option<Vec<usize>>,
    /// TSP iterations (local-search kicks) per training call.
    #[arg(long, default_value_t = TRAIN_ITERATIONS)]
    pub train_iterations: u64,
    /// Cap in milliseconds per training TSP call (makes training depend on the machine).
    #[arg(long)]
    pub train_budget_ms: Option<u64>,
    /// How the predicted tours of training keep the routes' time windows (routes with a
    /// departure and windows, from `--package-data`): `soft`, `strict` or `ignore`, as
    /// routing's `--time-windows` (docs/time-windows.md, "Training under windows").
    #[arg(long, default_value = "soft")]
    pub train_windows: WindowMode,
    /// Under `--train-windows soft`: seconds of travel a second of lateness costs.
    #[arg(long, default_value_t = LATENESS_WEIGHT, value_parser = parse_lateness_weight)]
    pub train_lateness_weight: f64,
}

impl TrainFlags {
    /// The model parameters, checked as `POST /train` checks them: a refusal names the
    /// field in the API's words ([`ModelParams::check`]).
    pub fn params(&self) -> Result<ModelParams, LearnError> {
        let mut params = ModelParams::default();
        params.zone_model.backoff = self.backoff;
        params.zone_model.alpha = self.alpha;
        if let Some(labels) = self.label_weights {
            params.zone_model.labels = labels;
        }
        params.reference_routes = self.reference_routes;
        params.reference_weighting = self.reference_weighting;
        params.straight_line_share = self.straight_line_share;
        params.check()?;
        Ok(params)
    }

    pub fn options(&self) -> TrainOptions {
        TrainOptions {
            stage1_epochs: self.epochs,
            stage2_epochs: self.epochs,
            stage1_rate: self.learning_rate,
            stage2_rate: self.learning_rate,
            seed: self.seed,
            averaged: self.averaged,
            leave_one_out: !self.no_leave_one_out,
            warm_start: !self.no_warm_start,
            budget: SolveBudget {
                iterations: Some(self.train_iterations),
                millis: self.train_budget_ms,
            },
            time_windows: self.train_windows,
            lateness_weight: self.train_lateness_weight,
            ..self.feature_and_validation_defaults()
        }
    }

    fn feature_and_validation_defaults(&self) -> TrainOptions {
        let mut defaults = TrainOptions::default();
        if let Some(validation) = &mut defaults.validation {
            validation.alphas = self.validation_alphas.0.clone();
            if let Some(epochs) = &self.validation_epochs {
                validation.epochs = epochs.clone();
            }
        }
        if self.no_validation {
            defaults.validation = None;
        }
        if self.no_extra_features {
            defaults.stage1_features = [false; EXTRA_FEATURES];
        }
        for &k in &self.without_features {
            defaults.stage1_features[k] = false;
        }
        defaults
    }
}

/// A lateness weight, checked as the API checks `options.lateness_weight`.
pub fn parse_lateness_weight(text: &str) -> Result<f64, String> {
    let weight: f64 = text.trim().parse().map_err(|e| format!("`{text}`: {e}"))?;
    check_lateness_weight("lateness_weight", weight)
        .map(|()| weight)
        .map_err(LearnError::into_reason)
}

/// A name of [`EXTRA_FEATURE_NAMES`], as its index.
fn parse_feature_name(text: &str) -> Result<usize, String> {
    EXTRA_FEATURE_NAMES
        .iter()
        .position(|name| *name == text.trim())
        .ok_or_else(|| format!("unknown stage-1 feature `{text}` (one of {EXTRA_FEATURE_NAMES:?})"))
}

/// `--validation-alphas`: comma-separated pseudo-counts, possibly none.
#[derive(Debug, Clone, PartialEq)]
pub struct AlphaList(pub Vec<f64>);

fn parse_alphas(text: &str) -> Result<AlphaList, String> {
    text.split(',')
        .map(str::trim)
        .filter(|part| !part.is_empty())
        .map(|part| {
            part.parse::<f64>()
                .ok()
                .filter(|alpha| alpha.is_finite() && *alpha >= 0.0)
                .ok_or_else(|| format!("`{part}`: expected a pseudo-count >= 0, e.g. 0.1,1,10"))
        })
        .collect::<Result<Vec<f64>, String>>()
        .map(AlphaList)
}

fn parse_label_weights(text: &str) -> Result<LabelWeights, String> {
    let mut weights = LabelWeights::default();
    for part in text.split(',').filter(|p| !p.trim().is_empty()) {
        let (label, value) = part
            .split_once('=')
            .ok_or_else(|| format!("`{part}`: expected LABEL=WEIGHT, e.g. High=1"))?;
        let value: f64 = value
            .trim()
            .parse()
            .ok()
            .filter(|v: &f64| v.is_finite() && *v >= 0.0)
            .ok_or_else(|| format!("`{part}`: weight is not a non-negative number"))?;
        let quality: Quality = label
            .trim()
            .parse()
            .map_err(|_| format!("`{part}`: unknown label (High, Medium or Low)"))?;
        match quality {
            Quality::High => weights.high = value,
            Quality::Medium => weights.medium = value,
            Quality::Low => weights.low = value,
        }
    }
    Ok(weights)
}

fn parse_backoff(text: &str) -> Result<Backoff, String> {
    match text {
        "none" => Ok(Backoff::None),
        "hierarchy" => Ok(Backoff::Hierarchy),
        _ => Err(format!("`{text}`: expected `none` or `hierarchy`")),
    }
}

/// A TSP budget from the command line: iterations and/or a millisecond cap.
/// The routing budget of one TSP call; without either limit, the router's default
/// ([`RouteOptions::default`]: a fixed iteration count, deterministic).
pub fn solve_budget(iterations: Option<u64>, millis: Option<u64>) -> SolveBudget {
    match (iterations, millis) {
        (None, None) => RouteOptions::default().budget,
        _ => SolveBudget { iterations, millis },
    }
}

/// Loads the data set (travel times included) and splits it; without a spec every route
/// with stops trains and none tests.
pub fn load_split(data: &DataArgs, spec: Option<&SplitSpec>) -> Result<Split, Box<dyn Error>> {
    let dataset = load_dataset(
        &data.data,
        &LoadOptions {
            stations: data.stations.clone(),
            travel_times: true,
            package_data: data.package_data,
        },
    )?;
    if !dataset.issues.is_empty() {
        eprintln!(
            "{} data issue(s) (first: {})",
            dataset.issues.len(),
            dataset.issues[0]
        );
    }
    let split = match spec {
        Some(spec) => split_routes(dataset.routes, spec),
        None => Split {
            train: dataset
                .routes
                .into_iter()
                .filter(|r| !r.instance().is_empty())
                .collect(),
            test: Vec::new(),
        },
    };
    if split.train.is_empty() {
        return Err(format!("no training routes in {}", data.data.display()).into());
    }
    Ok(split)
}

/// TSP calls training expects to make (the progress bar's first length; training
/// re-announces its total as validation chooses settings, and the bar follows).
pub fn training_calls(routes: &[HistoricalRoute], options: &TrainOptions) -> u64 {
    planned_totals(routes, options).sum().1 as u64
}

/// Trains each station on its own thread with the library's one-station training, then
/// assembles the model with the library's assembly: the model the service's jobs train
/// from the same routes, whatever the thread count (a station's seed is its code's).
pub fn train_stations(
    routes: &[HistoricalRoute],
    params: ModelParams,
    options: &TrainOptions,
    bar: &ProgressBar,
) -> Result<Model, LearnError> {
    let by_station = routes_by_station(routes);
    let totals = planned_totals(routes, options);
    let solver = DefaultSolver::default();
    // The bar may count other trainings too (evaluate's label sets): move it by this
    // training's changes, under a lock so that two stations' changes do not interleave.
    let shown = std::sync::Mutex::new(totals.sum());
    let trained: Vec<StationResult> = by_station
        .par_iter()
        .map(|(code, station_routes)| {
            let report = |p: &StationProgress<'_>| {
                let mut last = shown.lock().unwrap_or_else(|e| e.into_inner());
                let (done, total) = totals.update(p);
                let length = bar.length().unwrap_or(0) + total as u64;
                bar.set_length(length.saturating_sub(last.1 as u64));
                bar.inc(done.saturating_sub(last.0) as u64);
                *last = (done, total);
                bar.set_message(format!("{code} {:?} epoch {}", p.phase, p.epoch + 1));
            };
            train_station(station_routes, &params, options, &solver, &report, None)
        })
        .collect::<Result<_, _>>()?;
    Ok(assemble_model(trained, params, options))
}

/// A progress bar on stderr (hidden when stderr is not a terminal, by indicatif).
pub fn progress_bar(len: u64, unit: &str) -> ProgressBar {
    let bar = ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::stderr());
    let template =
        format!("{{elapsed_precise}} [{{bar:30}}] {{pos}}/{{len}} {unit} ({{eta}} left) {{msg}}");
    if let Ok(style) = ProgressStyle::with_template(&template) {
        bar.set_style(style.progress_chars("=> "));
    }
    bar
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_label_weights_and_backoff() {
        let w = parse_label_weights("High=1, Medium=0.5,Low=0").unwrap();
        assert_eq!((w.high, w.medium, w.low), (1.0, 0.5, 0.0));
        assert!(parse_label_weights("Top=1")
            .unwrap_err()
            .contains("unknown label"));
        assert!(parse_label_weights("High=-1")
            .unwrap_err()
            .contains("non-negative"));
        assert!(parse_label_weights("High")
            .unwrap_err()
            .contains("LABEL=WEIGHT"));
        assert_eq!(parse_backoff("hierarchy"), Ok(Backoff::Hierarchy));
        assert!(parse_backoff("tree").is_err());
    }

    #[test]
    fn parses_validation_alphas_including_none() {
        assert_eq!(
            parse_alphas("0.1, 1,10"),
            Ok(AlphaList(vec![0.1, 1.0, 10.0]))
        );
        assert_eq!(parse_alphas(""), Ok(AlphaList(Vec::new())));
        assert!(parse_alphas("1,x").unwrap_err().contains("`x`"));
        assert!(parse_alphas("-1").is_err());
    }
}
