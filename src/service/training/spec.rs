//! A training job's specification: what a job is asked ([`JobRequest`], which the HTTP
//! layer builds from the `POST /train` body) checked once and turned into what the job
//! runs ([`TrainJobSpec`]: the learning core's [`TrainOptions`] with the seed resolved,
//! the history filter, the holdout and the activation policy). The spec is what the job
//! row stores (versioned); the job runner reads it back and hands the options to the core
//! as they are, without checking them again. Its formats are its own: the wire's types
//! may change without changing what a queued job reads.

use super::error::{JobError, SpecError};
use crate::domain::time::parse_date;
use crate::learn::instance::DEFAULT_SPEED_MPS;
use crate::learn::reference::ReferenceWeighting;
use crate::learn::{
    Backoff, LearnError, ModelParams, StraightLineShare, TrainOptions, ZoneModelParams,
};
use crate::service::extract::{named, whole_numbers, whole_u64};
use crate::service::store::HistoryFilter;
use serde::{Deserialize, Serialize};
use serde_json::Value;

/// The stored spec's format. Version 1: this struct's fields. A stored row without
/// `format_version` is a request body of the builds before specs, read as one.
pub const JOB_SPEC_VERSION: u32 = 1;

/// When a job's model becomes the active one.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Activation {
    #[default]
    IfBetter,
    Always,
    Never,
}

/// Default share of the selected history kept out of training to compare models.
pub const DEFAULT_HOLDOUT: f64 = 0.2;

/// A job as asked, every choice optional and not yet checked. Also what the builds
/// before specs stored: their request body, a row without `format_version`, read by
/// these field names (so they stay as they are) with the model parameters' defaults.
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JobRequest {
    #[serde(default)]
    pub stations: Option<Vec<String>>,
    #[serde(skip)]
    pub keep_other_stations: Option<bool>,
    #[serde(default)]
    pub from_date: Option<String>,
    #[serde(default)]
    pub to_date: Option<String>,
    /// The core's training options, as JSON (whole numbers written `2.0` read as `2`).
    #[serde(default, deserialize_with = "whole_numbers")]
    pub params: Option<Value>,
    #[serde(default)]
    pub holdout_fraction: Option<f64>,
    #[serde(default, deserialize_with = "named")]
    pub activate: Option<Activation>,
    #[serde(default, deserialize_with = "whole_u64")]
    pub seed: Option<u64>,
    #[serde(skip)]
    pub model: ModelRequest,
}

/// The model parameters asked for ([`JobModelParams`]), each optional: a missing one is
/// the core's default.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ModelRequest {
    pub straight_line_share: Option<f64>,
    pub alpha: Option<f64>,
    pub backoff: Option<Backoff>,
    /// Each label's weight (high, medium, low, unlabeled).
    pub label_weights: LabelWeights,
    pub reference_routes: Option<u64>,
    pub reference_weighting: Option<ReferenceWeighting>,
}

/// Each label's weight in the zone counts, when asked.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LabelWeights {
    pub high: Option<f64>,
    pub medium: Option<f64>,
    pub low: Option<f64>,
    pub unlabeled: Option<f64>,
}

/// What a training job runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainJobSpec {
    pub format_version: u32,
    /// Station codes; `None`: every stored station.
    pub stations: Option<Vec<String>>,
    /// Whether the job's model keeps the active model's stations it did not train
    /// (unchanged). Added within version 1: a stored spec without it reads as `true`.
    #[serde(default = "keep_by_default")]
    pub keep_other_stations: bool,
    pub from_date: Option<String>,
    pub to_date: Option<String>,
    /// The core's training options; `seed` is the request's `seed` (else `params.seed`).
    pub options: TrainOptions,
    /// Per station, the chronologically last fraction of its routes held out to score the
    /// new model (and the active one) on.
    pub holdout_fraction: f64,
    pub activate: Activation,
    /// The model parameters the job trains with, all but the speed (the planning
    /// replica's). Flattened: a version-1 spec stored before any of them reads them as the
    /// defaults, which are what the builds that stored it trained with.
    #[serde(flatten)]
    pub model: JobModelParams,
}

/// The model parameters a job chooses ([`ModelParams`] but the speed): `routelore train`'s
/// `--straight-line-share`, `--alpha`, `--backoff`, `--label-weights`,
/// `--reference-routes` and `--reference-weighting`.
/// A field missing from a stored spec or plan reads as its [`Default`], the core's.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct JobModelParams {
    /// Stage 2's straight-line share.
    pub straight_line_share: StraightLineShare,
    /// The zone counts' pseudo-count, label weights and backoff.
    pub zone_model: ZoneModelParams,
    pub reference_routes: usize,
    pub reference_weighting: ReferenceWeighting,
}

impl Default for JobModelParams {
    fn default() -> Self {
        let params = ModelParams::default();
        JobModelParams {
            straight_line_share: params.straight_line_share,
            zone_model: params.zone_model,
            reference_routes: params.reference_routes,
            reference_weighting: params.reference_weighting,
        }
    }
}

impl JobModelParams {
    /// The model parameters at a speed.
    pub fn at_speed(&self, speed_mps: f64) -> ModelParams {
        ModelParams {
            zone_model: self.zone_model,
            speed_mps,
            reference_routes: self.reference_routes,
            reference_weighting: self.reference_weighting,
            straight_line_share: self.straight_line_share,
        }
    }

    /// The requested model parameters, a missing one the default, checked as
    /// `routelore train` checks them ([`ModelParams::check`]); errors name the field.
    fn from_request(request: &ModelRequest) -> Result<Self, SpecError> {
        let mut params = JobModelParams::default();
        if let Some(share) = request.straight_line_share {
            params.straight_line_share = StraightLineShare::try_from(share)
                .map_err(|_| SpecError::new("straight_line_share", "must be in [0, 1]"))?;
        }
        if let Some(alpha) = request.alpha {
            params.zone_model.alpha = alpha;
        }
        if let Some(backoff) = request.backoff {
            params.zone_model.backoff = backoff;
        }
        let (given, labels) = (request.label_weights, &mut params.zone_model.labels);
        for (value, slot) in [
            (given.high, &mut labels.high),
            (given.medium, &mut labels.medium),
            (given.low, &mut labels.low),
            (given.unlabeled, &mut labels.unlabeled),
        ] {
            if let Some(value) = value {
                *slot = value;
            }
        }
        if let Some(count) = request.reference_routes {
            // Beyond usize: out of bounds, as any count over the cap.
            params.reference_routes = usize::try_from(count).unwrap_or(usize::MAX);
        }
        if let Some(weighting) = request.reference_weighting {
            params.reference_weighting = weighting;
        }
        params
            .at_speed(DEFAULT_SPEED_MPS)
            .check()
            .map_err(|err| match err {
                LearnError::InvalidOption { field, reason } => SpecError::new(field, reason),
                other => SpecError::new("params", other.to_string()),
            })?;
        Ok(params)
    }
}

impl TryFrom<JobRequest> for TrainJobSpec {
    type Error = SpecError;

    fn try_from(request: JobRequest) -> Result<Self, SpecError> {
        for (field, date) in [
            ("from_date", &request.from_date),
            ("to_date", &request.to_date),
        ] {
            if let Some(date) = date {
                if parse_date(date).is_err() {
                    return Err(SpecError::new(
                        field,
                        format!("`{date}` is not a YYYY-MM-DD date"),
                    ));
                }
            }
        }
        if let (Some(from), Some(to)) = (&request.from_date, &request.to_date) {
            if from > to {
                return Err(SpecError::new("to_date", "is before from_date"));
            }
        }
        let holdout_fraction = request.holdout_fraction.unwrap_or(DEFAULT_HOLDOUT);
        if !(0.0..0.9).contains(&holdout_fraction) {
            return Err(SpecError::new("holdout_fraction", "must be in [0, 0.9)"));
        }
        if request.stations.as_ref().is_some_and(Vec::is_empty) {
            return Err(SpecError::new(
                "stations",
                "name at least one station, or leave it out",
            ));
        }
        let model = JobModelParams::from_request(&request.model)?;
        let mut options = match &request.params {
            Some(params) => parse_params(params)?,
            None => TrainOptions::default(),
        };
        if let Some(seed) = request.seed {
            options.seed = seed;
        }
        Ok(TrainJobSpec {
            format_version: JOB_SPEC_VERSION,
            stations: request.stations,
            keep_other_stations: request.keep_other_stations.unwrap_or(true),
            from_date: request.from_date,
            to_date: request.to_date,
            options,
            holdout_fraction,
            activate: request.activate.unwrap_or_default(),
            model,
        })
    }
}

impl TrainJobSpec {
    /// The stored form.
    pub fn to_json(&self) -> Result<String, JobError> {
        serde_json::to_string(self).map_err(JobError::serialise("job spec"))
    }

    /// Reads a stored spec: this version's, or the request body an older build stored
    /// (checked as `POST /train` checks it).
    pub fn from_stored(text: &str) -> Result<TrainJobSpec, JobError> {
        let value: Value = serde_json::from_str(text).map_err(JobError::JobUnreadable)?;
        match value.get("format_version").and_then(Value::as_u64) {
            Some(v) if v == u64::from(JOB_SPEC_VERSION) => {
                serde_json::from_value(value).map_err(JobError::SpecUnreadable)
            }
            Some(found) => Err(JobError::SpecVersion {
                found,
                reads: JOB_SPEC_VERSION,
            }),
            None => {
                let request: JobRequest =
                    serde_json::from_value(value).map_err(JobError::RequestUnreadable)?;
                Ok(TrainJobSpec::try_from(request)?)
            }
        }
    }

    /// Which stored routes the job trains and holds out on.
    pub fn history_filter(&self) -> HistoryFilter {
        HistoryFilter {
            stations: self.stations.clone(),
            from_date: self.from_date.clone(),
            to_date: self.to_date.clone(),
        }
    }
}

fn keep_by_default() -> bool {
    true
}

/// `params` are the learning core's training options: known names, right types, within
/// the core's bounds (epochs, grid sizes, budgets), each error naming `params.<field>`.
fn parse_params(params: &Value) -> Result<TrainOptions, SpecError> {
    // Checked here so that the problem names `params`, not `params.body`.
    if !params.is_object() {
        return Err(SpecError::new("params", "must be an object"));
    }
    let options =
        crate::service::extract::from_value::<TrainOptions>(params.clone()).map_err(|err| {
            // A JSON value has no syntax to break: the problem names a field.
            let problem = err.problem();
            let field = problem
                .field
                .map_or_else(|| "params".to_owned(), |field| format!("params.{field}"));
            SpecError::new(field, problem.detail)
        })?;
    options.check().map_err(|err| match err {
        LearnError::InvalidOption { field, reason } => {
            SpecError::new(format!("params.{field}"), reason)
        }
        other => SpecError::new("params", other.to_string()),
    })?;
    Ok(options)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stored_spec_of_this_version_reads_as_written() {
        // Written as this version's builds store it (`to_json`), every field present.
        let stored = r#"{"format_version":1,"stations":["DLA3"],"keep_other_stations":false,
            "from_date":"2018-07-01","to_date":null,
            "options":{"stage1_epochs":1,"stage2_epochs":1,"stage1_rate":0.001,
                "stage2_rate":0.001,"initial":{"stage1":[0.0,0.0],
                "stage2":[2.0,1.0,2.0,4.0,2.0,4.0,6.0],
                "stage1_extra":[0.0,0.0,0.0,0.0,0.0,0.0,0.0,0.0]},"seed":7,"shuffle":true,
                "averaged":false,"leave_one_out":true,"warm_start":true,
                "budget":{"iterations":100,"millis":null},
                "stage1_features":[true,true,true,true,true,true,true,true],
                "validation":{"fraction":0.2,"all_counts":false,"rates":[0.001],"epochs":[1,3],
                "averaged":[true],"stage2_starts":[[2.0,1.0,2.0,4.0,2.0,4.0,6.0],
                [2.0,1.0,1.5,2.0,1.5,2.0,2.0]],"stage2_rates":[0.0,0.001,0.01],
                "alphas":[0.1,1.0,10.0],"lateness_weights":[1.0,0.1,0.01]},
                "time_windows":"strict","lateness_weight":0.5},
            "holdout_fraction":0.25,"activate":"never","straight_line_share":0.25,
            "zone_model":{"alpha":2.5,"labels":{"high":1.0,"medium":0.5,"low":0.0,
                "unlabeled":1.0},"backoff":"none"},
            "reference_routes":3,"reference_weighting":"share"}"#;
        let spec = TrainJobSpec::from_stored(stored).unwrap();
        assert_eq!(spec.stations.as_deref(), Some(&["DLA3".to_owned()][..]));
        assert!(!spec.keep_other_stations);
        assert_eq!(spec.from_date.as_deref(), Some("2018-07-01"));
        assert_eq!(
            (spec.holdout_fraction, spec.activate),
            (0.25, Activation::Never)
        );
        assert_eq!(
            (spec.options.seed, spec.options.budget.iterations),
            (7, Some(100))
        );
        assert_eq!(spec.model.straight_line_share.get(), 0.25);
        assert_eq!(spec.model.zone_model.alpha, 2.5);
        assert_eq!(spec.model.zone_model.labels.medium, 0.5);
        assert_eq!(spec.model.reference_routes, 3);
        assert_eq!(spec.model.reference_weighting, ReferenceWeighting::Share);
        assert_eq!(
            (spec.options.time_windows, spec.options.lateness_weight),
            (crate::learn::WindowMode::Strict, 0.5)
        );
        // And this build writes the same fields back.
        let written: Value = serde_json::from_str(&spec.to_json().unwrap()).unwrap();
        assert_eq!(written, serde_json::from_str::<Value>(stored).unwrap());
        // A spec stored before training kept windows (issue 26) trains with the defaults.
        let mut older: Value = serde_json::from_str(stored).unwrap();
        let options = older["options"].as_object_mut().unwrap();
        options.remove("time_windows");
        options.remove("lateness_weight");
        options["validation"]
            .as_object_mut()
            .unwrap()
            .remove("lateness_weights");
        let spec = TrainJobSpec::from_stored(&older.to_string()).unwrap();
        let defaults = TrainOptions::default();
        assert_eq!(spec.options.time_windows, defaults.time_windows);
        assert_eq!(spec.options.lateness_weight, defaults.lateness_weight);
        let lateness = |o: &TrainOptions| o.validation.clone().map(|v| v.lateness_weights);
        assert_eq!(lateness(&spec.options), lateness(&defaults));
    }
}
