//! A job's model, from its stations' task results: assembled by the library, scored by
//! the holdout scores the tasks computed, activated by the job's policy. Runs inside the
//! transaction that ends the job's last task ([`crate::service::store::Store::end_task`]).

use super::error::JobError;
use super::model::describe_model;
use super::spec::{Activation, JobModelParams, TrainJobSpec};
use super::task_progress::{job_progress, TaskView};
use crate::learn::{assemble_model, ModelParams, StationResult, StraightLineShare};
use crate::service::engine::Model;
use crate::service::store::{ActiveArtifact, JobRow, JobStatus, NewModel, Publication, TaskRow};
use crate::service::time::now_ms;
use serde::{Deserialize, Serialize};

/// The stored plan's format. Version 2 fixes stage 2's straight-line share; version 3
/// the rest of the job's model parameters (alpha, backoff, label weights, references);
/// version 4 stores them once, in the spec, and the plan keeps only what planning decides
/// (the speed, the unreadable count). A build that reads older versions only would train
/// its stations with parameters of its own, so it must refuse these plans (its task
/// fails, saying so) rather than mix two settings in one model.
pub const PLAN_VERSION: u32 = 4;

/// The oldest plan format this build still runs. A version-1 plan was made by a build
/// whose stage 2 planned on driving times alone, and its remaining tasks keep that; plans
/// before version 3 trained with the defaults of the other parameters.
pub const OLDEST_PLAN_VERSION: u32 = 1;

/// The first plan format without its own copy of the model parameters.
const PARAMS_IN_THE_SPEC: u32 = 4;

/// What planning fixed for all of a job's tasks, whichever replica runs them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JobPlan {
    pub format_version: u32,
    /// The model parameters' speed (m/s), the planning replica's `--speed-m-per-s`: every
    /// station trains with the same parameters.
    #[serde(alias = "speed_m_per_s")]
    pub speed_mps: f64,
    /// Stored routes the readers could not read.
    pub routes_unreadable: usize,
    /// A plan before version 4 kept its own copy of the job's model parameters, and its
    /// remaining tasks keep training with it: a version-3 plan holds them all, a
    /// version-2 plan the share only (the others their defaults), a version-1 plan none
    /// (driving times alone: share 0), as the builds that wrote them did. Never written.
    #[serde(skip)]
    pub older_params: Option<JobModelParams>,
}

impl JobPlan {
    /// A plan of this build's format at the planning replica's speed.
    pub fn new(speed_mps: f64, routes_unreadable: usize) -> Self {
        JobPlan {
            format_version: PLAN_VERSION,
            speed_mps,
            routes_unreadable,
            older_params: None,
        }
    }

    /// The model parameters every task of the job trains with: the spec's (an older
    /// plan's own copy), at the plan's speed.
    pub fn params(&self, spec: &TrainJobSpec) -> ModelParams {
        self.older_params
            .as_ref()
            .unwrap_or(&spec.model)
            .at_speed(self.speed_mps)
    }

    pub fn from_stored(text: Option<&str>) -> Result<JobPlan, JobError> {
        let text = text.ok_or(JobError::NoPlan)?;
        let value: serde_json::Value =
            serde_json::from_str(text).map_err(JobError::PlanUnreadable)?;
        let mut plan: JobPlan =
            serde_json::from_value(value.clone()).map_err(JobError::PlanUnreadable)?;
        if !(OLDEST_PLAN_VERSION..=PLAN_VERSION).contains(&plan.format_version) {
            return Err(JobError::PlanVersion {
                found: plan.format_version,
                oldest: OLDEST_PLAN_VERSION,
                newest: PLAN_VERSION,
            });
        }
        if plan.format_version < PARAMS_IN_THE_SPEC {
            let before_the_share = value.get("straight_line_share").is_none();
            // The copy was flattened into the plan; a missing field reads as its default.
            let mut params: JobModelParams =
                serde_json::from_value(value).map_err(JobError::PlanUnreadable)?;
            if before_the_share {
                params.straight_line_share = StraightLineShare::written_before_the_share();
            }
            plan.older_params = Some(params);
        }
        Ok(plan)
    }
}

/// What a station's task stores when it succeeds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TaskResult {
    pub station: StationResult,
    pub training_routes: usize,
    pub holdout_routes: usize,
    /// Holdout routes with travel times: what each score is the mean over.
    pub scored_routes: usize,
    /// The station's new model on its holdout (`None`: not scored).
    pub new_score: Option<f64>,
    /// The model served when the task ran, on the same routes.
    pub current_score: Option<f64>,
}

/// The activation policy, given the new and the active model's holdout scores.
pub fn activation(
    policy: Activation,
    has_current: bool,
    scores: (Option<f64>, Option<f64>),
) -> bool {
    match policy {
        Activation::Always => true,
        Activation::Never => false,
        Activation::IfBetter => match scores {
            (new_score, None) => !has_current || new_score.is_some(),
            (Some(new), Some(old)) => new < old,
            (None, Some(_)) => false,
        },
    }
}

/// The mean over every scored route of the stations that have the score.
fn combined(results: &[TaskResult], score: fn(&TaskResult) -> Option<f64>) -> Option<f64> {
    let (sum, routes) = results
        .iter()
        .filter_map(|r| Some((score(r)? * r.scored_routes as f64, r.scored_routes)))
        .fold((0.0, 0), |(s, n), (x, k)| (s + x, n + k));
    (routes > 0).then(|| sum / routes as f64)
}

/// The publication of a job whose tasks all succeeded, and the model itself (to serve it
/// at once when activated). With `keep_other_stations`, the model also holds the `active`
/// model's stations the job did not train.
pub fn publication(
    job: &JobRow,
    tasks: &[TaskRow],
    active: Option<ActiveArtifact<'_>>,
) -> Result<(Publication, Model), JobError> {
    let spec = TrainJobSpec::from_stored(&job.request)?;
    let plan = JobPlan::from_stored(job.plan.as_deref())?;
    let mut results = Vec::with_capacity(tasks.len());
    for task in tasks {
        let text = task.result.as_deref().unwrap_or("");
        let result: TaskResult =
            serde_json::from_str(text).map_err(|source| JobError::ResultUnreadable {
                station: task.station_code.clone(),
                source,
            })?;
        results.push(result);
    }
    let new_score = combined(&results, |r| r.new_score);
    let current_score = combined(&results, |r| r.current_score);
    let activate = activation(spec.activate, active.is_some(), (new_score, current_score));
    let training_routes: usize = results.iter().map(|r| r.training_routes).sum();
    let holdout_routes: usize = results.iter().map(|r| r.holdout_routes).sum();
    let mut model = assemble_model(
        results.into_iter().map(|r| r.station),
        plan.params(&spec),
        &spec.options,
    );
    let kept = match active.filter(|_| spec.keep_other_stations) {
        Some(active) => {
            let old = Model::from_reader(active.artifact.as_bytes()).map_err(|source| {
                JobError::ActiveModelUnreadable {
                    version: active.version,
                    source,
                }
            })?;
            model.keep_stations_of(&old)
        }
        None => Vec::new(),
    };
    let (artifact, metadata) = describe_model(&model, &spec.options)?;
    let metrics = serde_json::json!({
        "training_routes": training_routes,
        "holdout_routes": holdout_routes,
        "holdout_score": new_score,
        "active_model_holdout_score": current_score,
        "activated": activate,
        "kept_stations": kept,
        "training": {"routes_used": training_routes, "routes_unreadable": plan.routes_unreadable},
    })
    .to_string();
    let views: Vec<TaskView<'_>> = tasks.iter().map(|t| TaskView::new(t, None)).collect();
    let progress = job_progress(&views, JobStatus::Succeeded, now_ms());
    let publication = Publication {
        model: NewModel {
            format_version: i64::from(model.format_version()),
            job_id: Some(job.id.clone()),
            metadata: metadata.to_string(),
            metrics: metrics.clone(),
            artifact,
        },
        activate,
        metrics,
        progress: serde_json::to_string(&progress).map_err(JobError::serialise("progress"))?,
    };
    Ok((publication, model))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learn::reference::ReferenceWeighting;
    use crate::learn::Backoff;

    /// A spec whose model parameters are not the defaults.
    fn spec_with(model: JobModelParams) -> TrainJobSpec {
        let mut spec = TrainJobSpec::from_stored("{}").unwrap();
        spec.model = model;
        spec
    }

    #[test]
    fn a_plan_fixes_the_parameters_and_older_plans_keep_theirs() {
        let mut model = JobModelParams::default();
        model.zone_model.alpha = 2.5;
        model.zone_model.backoff = Backoff::None;
        model.zone_model.labels.low = 0.0;
        model.reference_routes = 3;
        model.reference_weighting = ReferenceWeighting::Share;
        let spec = spec_with(model);
        let plan = JobPlan::new(8.0, 2);
        assert_eq!(plan.params(&spec), model.at_speed(8.0));
        let stored = serde_json::to_string(&plan).unwrap();
        assert_eq!(JobPlan::from_stored(Some(&stored)).unwrap(), plan);
        // Plans are written with the speed's one name; older plans' name still reads.
        assert!(stored.contains(r#""speed_mps":8.0"#), "{stored}");
        // Older plans train with their own copy, whatever the spec says.
        let v1 = r#"{"format_version":1,"speed_m_per_s":8.0,"routes_unreadable":0}"#;
        let old = JobPlan::from_stored(Some(v1)).unwrap();
        assert_eq!(
            old.params(&spec).straight_line_share,
            StraightLineShare::NONE
        );
        assert_eq!(old.params(&spec).speed_mps, 8.0);
        let v2 = r#"{"format_version":2,"speed_m_per_s":8.0,"straight_line_share":0.5,"routes_unreadable":0}"#;
        let old = JobPlan::from_stored(Some(v2)).unwrap();
        assert_eq!(
            old.params(&spec),
            ModelParams {
                speed_mps: 8.0,
                ..ModelParams::default()
            }
        );
        let v5 = r#"{"format_version":5,"speed_m_per_s":8.0,"routes_unreadable":0}"#;
        let err = JobPlan::from_stored(Some(v5)).unwrap_err();
        assert!(err.to_string().contains("format_version 5"), "{err}");
        let bad = r#"{"format_version":2,"speed_m_per_s":8.0,"straight_line_share":2.0,"routes_unreadable":0}"#;
        assert!(JobPlan::from_stored(Some(bad)).is_err());
        assert!(JobPlan::from_stored(None).is_err());
    }

    #[test]
    fn stored_plans_of_versions_3_and_4_read_as_written() {
        // Written as the builds of each version store them.
        let v3 = r#"{"format_version":3,"speed_m_per_s":8.0,"straight_line_share":0.25,
            "zone_model":{"alpha":2.5,"labels":{"high":1.0,"medium":1.0,"low":0.0,"unlabeled":1.0},
            "backoff":"none"},"reference_routes":3,"reference_weighting":"share",
            "routes_unreadable":2}"#;
        let spec = spec_with(JobModelParams::default());
        let old = JobPlan::from_stored(Some(v3)).unwrap();
        let params = old.params(&spec);
        assert_eq!(old.routes_unreadable, 2);
        assert_eq!(params.straight_line_share.get(), 0.25);
        assert_eq!(params.zone_model.alpha, 2.5);
        assert_eq!(params.zone_model.backoff, Backoff::None);
        assert_eq!(params.zone_model.labels.low, 0.0);
        assert_eq!(params.reference_routes, 3);
        assert_eq!(params.reference_weighting, ReferenceWeighting::Share);
        let v4 = r#"{"format_version":4,"speed_mps":7.5,"routes_unreadable":1}"#;
        let plan = JobPlan::from_stored(Some(v4)).unwrap();
        assert_eq!(plan, JobPlan::new(7.5, 1));
        assert_eq!(
            serde_json::to_value(&plan).unwrap(),
            serde_json::from_str::<serde_json::Value>(v4).unwrap()
        );
        assert_eq!(plan.params(&spec), spec.model.at_speed(7.5));
    }
}
