//! A training job's specification: the `POST /train` body checked once, at the edge, and
//! turned into what the job runs ([`TrainJobSpec`]: the learning core's [`TrainOptions`]
//! with the seed resolved, the history filter, the holdout and the activation policy).
//! The spec is what the job row stores (versioned); the job runner reads it back and hands
//! the options to the core as they are, without checking them again.

use super::error::JobError;
use crate::domain::time::parse_date;
use crate::learn::instance::DEFAULT_SPEED_MPS;
use crate::learn::reference::ReferenceWeighting;
use crate::learn::{LearnError, ModelParams, StraightLineShare, TrainOptions, ZoneModelParams};
use crate::service::dto::{Activation, LabelWeightsRequest, TrainRequest, DEFAULT_HOLDOUT};
use crate::service::error::ApiError;
use crate::service::store::HistoryFilter;
use serde::{Deserialize, Serialize};
use serde_json::Value;

/// The stored spec's format. Version 1: this struct's fields. A stored row without
/// `format_version` is a request body of the builds before specs, read as one.
pub const JOB_SPEC_VERSION: u32 = 1;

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

    /// The request's model parameters, a missing one the default, checked as
    /// `routelore train` checks them ([`ModelParams::check`]); errors name the field.
    fn from_request(request: &TrainRequest) -> Result<Self, ApiError> {
        let mut params = JobModelParams::default();
        if let Some(share) = request.straight_line_share {
            params.straight_line_share = StraightLineShare::try_from(share)
                .map_err(|_| ApiError::invalid("straight_line_share", "must be in [0, 1]"))?;
        }
        if let Some(alpha) = request.alpha {
            params.zone_model.alpha = alpha;
        }
        if let Some(backoff) = request.backoff {
            params.zone_model.backoff = backoff;
        }
        if let Some(given) = request.label_weights {
            let labels = &mut params.zone_model.labels;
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
                LearnError::InvalidOption { field, reason } => ApiError::invalid(field, reason),
                other => ApiError::invalid("params", other.to_string()),
            })?;
        Ok(params)
    }
}

impl TryFrom<TrainRequest> for TrainJobSpec {
    type Error = ApiError;

    fn try_from(request: TrainRequest) -> Result<Self, ApiError> {
        for (field, date) in [
            ("from_date", &request.from_date),
            ("to_date", &request.to_date),
        ] {
            if let Some(date) = date {
                if parse_date(date).is_err() {
                    return Err(ApiError::invalid(
                        field,
                        format!("`{date}` is not a YYYY-MM-DD date"),
                    ));
                }
            }
        }
        if let (Some(from), Some(to)) = (&request.from_date, &request.to_date) {
            if from > to {
                return Err(ApiError::invalid("to_date", "is before from_date"));
            }
        }
        let holdout_fraction = request.holdout_fraction.unwrap_or(DEFAULT_HOLDOUT);
        if !(0.0..0.9).contains(&holdout_fraction) {
            return Err(ApiError::invalid("holdout_fraction", "must be in [0, 0.9)"));
        }
        if request.stations.as_ref().is_some_and(Vec::is_empty) {
            return Err(ApiError::invalid(
                "stations",
                "name at least one station, or leave it out",
            ));
        }
        let model = JobModelParams::from_request(&request)?;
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
                let request: TrainRequest =
                    serde_json::from_value(value).map_err(JobError::RequestUnreadable)?;
                Ok(TrainJobSpec::try_from(request)?)
            }
        }
    }

    /// The request as the job runs it, every parameter resolved: `GET /train/{id}`'s
    /// `request`.
    pub fn to_request(&self) -> TrainRequest {
        let labels = self.model.zone_model.labels;
        TrainRequest {
            stations: self.stations.clone(),
            keep_other_stations: Some(self.keep_other_stations),
            from_date: self.from_date.clone(),
            to_date: self.to_date.clone(),
            params: serde_json::to_value(&self.options).ok(),
            holdout_fraction: Some(self.holdout_fraction),
            activate: Some(self.activate),
            seed: Some(self.options.seed),
            straight_line_share: Some(self.model.straight_line_share.get()),
            alpha: Some(self.model.zone_model.alpha),
            backoff: Some(self.model.zone_model.backoff),
            label_weights: Some(LabelWeightsRequest {
                high: Some(labels.high),
                medium: Some(labels.medium),
                low: Some(labels.low),
                unlabeled: Some(labels.unlabeled),
            }),
            reference_routes: u64::try_from(self.model.reference_routes).ok(),
            reference_weighting: Some(self.model.reference_weighting),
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
fn parse_params(params: &Value) -> Result<TrainOptions, ApiError> {
    // Checked here so that the problem names `params`, not `params.body`.
    if !params.is_object() {
        return Err(ApiError::invalid("params", "must be an object"));
    }
    let options = crate::service::extract::from_value::<TrainOptions>(params.clone()).map_err(
        |err| match err {
            ApiError::InvalidField { field, detail } => {
                ApiError::invalid(format!("params.{field}"), detail)
            }
            other => other,
        },
    )?;
    options.check().map_err(|err| match err {
        LearnError::InvalidOption { field, reason } => {
            ApiError::invalid(format!("params.{field}"), reason)
        }
        other => ApiError::invalid("params", other.to_string()),
    })?;
    Ok(options)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::service::extract::parse_json;

    fn spec(body: &[u8]) -> Result<TrainJobSpec, ApiError> {
        TrainJobSpec::try_from(parse_json::<TrainRequest>(body)?)
    }

    fn field(body: &[u8]) -> Option<String> {
        spec(body).unwrap_err().problem().field
    }

    #[test]
    fn the_request_is_checked_once_into_a_spec() {
        assert_eq!(
            field(br#"{"from_date":"2018-13-01"}"#).as_deref(),
            Some("from_date")
        );
        assert_eq!(
            field(br#"{"holdout_fraction":1.5}"#).as_deref(),
            Some("holdout_fraction")
        );
        assert_eq!(
            field(br#"{"activate":"sometimes"}"#).as_deref(),
            Some("activate")
        );
        assert_eq!(
            field(br#"{"params":{"stage1_epochs":"two"}}"#).as_deref(),
            Some("params.stage1_epochs")
        );
        assert_eq!(
            field(br#"{"params":{"epochs":2}}"#).as_deref(),
            Some("params.epochs")
        );
        // serde's refusal (`deny_unknown_fields`) lists the known names.
        let unknown = spec(br#"{"params":{"epochs":2}}"#)
            .unwrap_err()
            .problem()
            .detail;
        assert!(
            unknown.contains("unknown field `epochs`") && unknown.contains("`stage1_epochs`"),
            "{unknown}"
        );
        assert_eq!(
            field(br#"{"params":{"stage1_epochs":1000}}"#).as_deref(),
            Some("params.stage1_epochs")
        );
        let ok =
            spec(br#"{"stations":["DLA3"],"from_date":"2018-07-01","activate":"never"}"#).unwrap();
        assert_eq!(ok.activate, Activation::Never);
        assert_eq!(ok.holdout_fraction, DEFAULT_HOLDOUT);
        assert_eq!(ok.options, TrainOptions::default());
        assert!(ok.keep_other_stations);
        assert!(
            !spec(br#"{"keep_other_stations":false}"#)
                .unwrap()
                .keep_other_stations
        );
        assert_eq!(
            field(br#"{"keep_other_stations":"yes"}"#).as_deref(),
            Some("keep_other_stations")
        );
    }

    #[test]
    fn the_model_parameters_are_checked_and_kept() {
        for (body, name) in [
            (&br#"{"alpha":-1}"#[..], "alpha"),
            (br#"{"alpha":2000000}"#, "alpha"),
            (br#"{"alpha":"small"}"#, "alpha"),
            (br#"{"backoff":"parents"}"#, "backoff"),
            (br#"{"label_weights":{"low":-0.5}}"#, "label_weights.low"),
            (br#"{"label_weights":{"poor":0}}"#, "label_weights"),
            (br#"{"label_weights":[1,1,0]}"#, "label_weights"),
            (br#"{"reference_routes":1001}"#, "reference_routes"),
            (br#"{"reference_routes":2.5}"#, "reference_routes"),
            (br#"{"reference_routes":-1}"#, "reference_routes"),
            (
                br#"{"reference_weighting":"overlap"}"#,
                "reference_weighting",
            ),
            (br#"{"straight_line_share":1.5}"#, "straight_line_share"),
        ] {
            let got = field(body);
            assert!(
                got.as_deref().is_some_and(|f| f.starts_with(name)),
                "{}: {got:?}",
                String::from_utf8_lossy(body)
            );
        }
        let defaults = spec(b"{}").unwrap();
        assert_eq!(defaults.model, JobModelParams::default());
        assert_eq!(
            defaults.model.at_speed(8.0),
            ModelParams {
                speed_mps: 8.0,
                ..ModelParams::default()
            }
        );
        let s = spec(
            br#"{"alpha":0,"backoff":"none","label_weights":{"medium":0.5,"low":0},
                "reference_routes":3.0,"reference_weighting":"share","straight_line_share":0.25}"#,
        )
        .unwrap();
        let labels = s.model.zone_model.labels;
        assert_eq!(s.model.zone_model.alpha, 0.0);
        assert_eq!(s.model.zone_model.backoff, crate::learn::Backoff::None);
        assert_eq!(
            (labels.high, labels.medium, labels.low, labels.unlabeled),
            (1.0, 0.5, 0.0, 1.0)
        );
        assert_eq!(s.model.reference_routes, 3);
        assert_eq!(s.model.reference_weighting, ReferenceWeighting::Share);
        assert_eq!(s.model.straight_line_share.get(), 0.25);
        assert_eq!(TrainJobSpec::from_stored(&s.to_json().unwrap()).unwrap(), s);
        assert_eq!(TrainJobSpec::try_from(s.to_request()).unwrap(), s);
        // A version-1 spec stored before these parameters trains with the defaults.
        let mut stored: Value = serde_json::from_str(&s.to_json().unwrap()).unwrap();
        for key in [
            "zone_model",
            "reference_routes",
            "reference_weighting",
            "straight_line_share",
        ] {
            stored.as_object_mut().unwrap().remove(key);
        }
        assert_eq!(
            TrainJobSpec::from_stored(&stored.to_string())
                .unwrap()
                .model,
            JobModelParams::default()
        );
    }

    #[test]
    fn the_request_seed_wins_and_the_stored_spec_reads_back() {
        let s = spec(br#"{"seed":7,"params":{"seed":3,"stage1_epochs":2}}"#).unwrap();
        assert_eq!((s.options.seed, s.options.stage1_epochs), (7, 2));
        let s = spec(br#"{"params":{"seed":3}}"#).unwrap();
        assert_eq!(s.options.seed, 3);
        assert_eq!(TrainJobSpec::from_stored(&s.to_json().unwrap()).unwrap(), s);
        // What an older build stored: the request body itself.
        let old = TrainJobSpec::from_stored(r#"{"seed":5,"activate":"always"}"#).unwrap();
        assert_eq!((old.options.seed, old.activate), (5, Activation::Always));
        // A version-1 spec stored before `keep_other_stations` existed keeps them.
        let mut stored: Value = serde_json::from_str(&s.to_json().unwrap()).unwrap();
        stored
            .as_object_mut()
            .unwrap()
            .remove("keep_other_stations");
        assert!(
            TrainJobSpec::from_stored(&stored.to_string())
                .unwrap()
                .keep_other_stations
        );
        assert!(TrainJobSpec::from_stored(r#"{"format_version":99}"#)
            .unwrap_err()
            .to_string()
            .contains("format_version 99"));
        // The resolved request is itself a valid request for the same spec.
        let again = TrainJobSpec::try_from(s.to_request()).unwrap();
        assert_eq!(again, s);
    }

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
                "alphas":[0.1,1.0,10.0]}},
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
        // And this build writes the same fields back.
        let written: Value = serde_json::from_str(&spec.to_json().unwrap()).unwrap();
        assert_eq!(written, serde_json::from_str::<Value>(stored).unwrap());
    }
}
