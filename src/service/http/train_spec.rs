//! `POST /train`'s body turned into a job's spec, and the spec shown back as the request
//! the job runs (`GET /train/{id}`'s `request`): the wire's names on this side, the
//! spec's own ([`crate::service::training::spec`]) on the other, which checks them.

use crate::service::dto::{LabelWeightsRequest, TrainRequest};
use crate::service::error::ApiError;
use crate::service::training::error::SpecError;
use crate::service::training::spec::{JobRequest, LabelWeights, ModelRequest, TrainJobSpec};

impl From<TrainRequest> for JobRequest {
    fn from(request: TrainRequest) -> JobRequest {
        let labels = request.label_weights.unwrap_or_default();
        JobRequest {
            stations: request.stations,
            keep_other_stations: request.keep_other_stations,
            from_date: request.from_date,
            to_date: request.to_date,
            params: request.params,
            holdout_fraction: request.holdout_fraction,
            activate: request.activate,
            seed: request.seed,
            model: ModelRequest {
                straight_line_share: request.straight_line_share,
                alpha: request.alpha,
                backoff: request.backoff,
                label_weights: LabelWeights {
                    high: labels.high,
                    medium: labels.medium,
                    low: labels.low,
                    unlabeled: labels.unlabeled,
                },
                reference_routes: request.reference_routes,
                reference_weighting: request.reference_weighting,
            },
        }
    }
}

/// The body checked once, into what the job stores and runs.
impl TryFrom<TrainRequest> for TrainJobSpec {
    type Error = ApiError;

    fn try_from(request: TrainRequest) -> Result<Self, ApiError> {
        Ok(TrainJobSpec::try_from(JobRequest::from(request))?)
    }
}

/// A refused request is the field's 422.
impl From<SpecError> for ApiError {
    fn from(err: SpecError) -> ApiError {
        ApiError::invalid(err.field, err.detail)
    }
}

/// The request as the job runs it, every parameter resolved: `GET /train/{id}`'s
/// `request`.
impl From<&TrainJobSpec> for TrainRequest {
    fn from(spec: &TrainJobSpec) -> TrainRequest {
        let labels = spec.model.zone_model.labels;
        TrainRequest {
            stations: spec.stations.clone(),
            keep_other_stations: Some(spec.keep_other_stations),
            from_date: spec.from_date.clone(),
            to_date: spec.to_date.clone(),
            params: serde_json::to_value(&spec.options).ok(),
            holdout_fraction: Some(spec.holdout_fraction),
            activate: Some(spec.activate),
            seed: Some(spec.options.seed),
            straight_line_share: Some(spec.model.straight_line_share.get()),
            alpha: Some(spec.model.zone_model.alpha),
            backoff: Some(spec.model.zone_model.backoff),
            label_weights: Some(LabelWeightsRequest {
                high: Some(labels.high),
                medium: Some(labels.medium),
                low: Some(labels.low),
                unlabeled: Some(labels.unlabeled),
            }),
            reference_routes: u64::try_from(spec.model.reference_routes).ok(),
            reference_weighting: Some(spec.model.reference_weighting),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learn::reference::ReferenceWeighting;
    use crate::learn::{ModelParams, TrainOptions};
    use crate::service::extract::parse_json;
    use crate::service::training::spec::{Activation, JobModelParams, DEFAULT_HOLDOUT};
    use serde_json::Value;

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
        assert_eq!(TrainJobSpec::try_from(TrainRequest::from(&s)).unwrap(), s);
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
        let again = TrainJobSpec::try_from(TrainRequest::from(&s)).unwrap();
        assert_eq!(again, s);
    }
}
