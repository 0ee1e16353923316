//! A planned job's progress, from its stations' tasks: what `GET /train/{id}` shows as the
//! job's `progress` and `stations` on any replica. A task's runner writes its own progress
//! ([`TaskProgress`]); the job's figures are the sums over its tasks, its ETA the rate
//! observed since its tasks were created (any replica computes the same from the rows).

use super::error::JobError;
use super::progress::{Count, JobProgress};
use crate::service::store::{JobStatus, TaskRow};
use serde::{Deserialize, Serialize};

/// Where a task is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TaskStage {
    #[default]
    Queued,
    /// Reading its station's routes.
    Loading,
    Training,
    /// Scoring the holdout: training is over.
    Evaluating,
    Done,
}

/// A task's progress as its runner writes it. Stored with flat fields: `done` and
/// `total` (training's count), then `holdout_done` and `holdout_total` (missing in rows
/// from before the holdout was counted: nothing).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TaskProgress {
    pub stage: TaskStage,
    pub phase: String,
    pub epoch: Option<u32>,
    /// Training's TSP calls.
    #[serde(flatten)]
    pub training: Count,
    /// Holdout routes scored (per model) of those to score, once training is over.
    #[serde(flatten, with = "holdout_fields")]
    pub holdout: Count,
    /// When scoring began, Unix ms.
    #[serde(default)]
    pub holdout_started_at_ms: Option<i64>,
}

/// The holdout's [`Count`] under its stored names.
mod holdout_fields {
    use super::Count;
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    #[derive(Serialize, Deserialize, Default)]
    #[serde(default)]
    struct Fields {
        holdout_done: u64,
        holdout_total: u64,
    }

    pub(super) fn serialize<S: Serializer>(
        count: &Count,
        serializer: S,
    ) -> Result<S::Ok, S::Error> {
        let fields = Fields {
            holdout_done: count.done(),
            holdout_total: count.total(),
        };
        fields.serialize(serializer)
    }

    pub(super) fn deserialize<'de, D: Deserializer<'de>>(
        deserializer: D,
    ) -> Result<Count, D::Error> {
        let fields = Fields::deserialize(deserializer)?;
        Ok(Count::new(fields.holdout_done, fields.holdout_total))
    }
}

impl TaskProgress {
    /// The stored form.
    pub fn to_json(&self) -> Result<String, JobError> {
        serde_json::to_string(self).map_err(JobError::serialise("task progress"))
    }

    /// Training is over (the task scores its holdout, or has ended after that).
    fn trained(&self) -> bool {
        matches!(self.stage, TaskStage::Evaluating | TaskStage::Done)
    }
}

/// A task with the progress to show for it: its runner's live one on this replica, else
/// what the row says.
pub struct TaskView<'a> {
    pub row: &'a TaskRow,
    pub progress: TaskProgress,
}

impl<'a> TaskView<'a> {
    pub fn new(row: &'a TaskRow, live: Option<TaskProgress>) -> TaskView<'a> {
        let stored = || serde_json::from_str(&row.progress).unwrap_or_default();
        let mut progress: TaskProgress = live.unwrap_or_else(stored);
        if row.status == JobStatus::Queued {
            // What a re-queued task did is lost: it starts over from its planned calls.
            progress = TaskProgress {
                phase: "queued".into(),
                training: Count::new(0, u64::try_from(row.planned_calls).unwrap_or(0)),
                ..TaskProgress::default()
            };
        }
        // A stored row was read through its counts: one written by another (e.g. older)
        // replica that breaks done <= total reads clamped.
        TaskView { row, progress }
    }
}

/// An ETA needs this share of the count's work observed, over at least this long (as
/// [`super::progress::Meter`] has it for one replica's own job).
const ETA_MIN_FRACTION: f64 = 0.03;
const ETA_MIN_ELAPSED_MS: i64 = 3_000;

fn eta_s(done: u64, total: u64, since_ms: Option<i64>, now_ms: i64) -> Option<f64> {
    let elapsed = now_ms.saturating_sub(since_ms?);
    let enough =
        elapsed >= ETA_MIN_ELAPSED_MS && done > 0 && done as f64 >= ETA_MIN_FRACTION * total as f64;
    enough.then(|| elapsed as f64 / 1000.0 / done as f64 * total.saturating_sub(done) as f64)
}

/// The job's progress: training's calls summed over its stations until every station is
/// trained, then the holdout routes scored (when there are any); the phase is the one
/// station's when one is training, else `training`; `done` once succeeded.
pub fn job_progress(tasks: &[TaskView<'_>], status: JobStatus, now_ms: i64) -> JobProgress {
    let sum = |f: fn(&TaskProgress) -> u64| tasks.iter().map(|t| f(&t.progress)).sum::<u64>();
    let (done, total) = (sum(|p| p.training.done()), sum(|p| p.training.total()));
    let (held_done, held_total) = (sum(|p| p.holdout.done()), sum(|p| p.holdout.total()));
    let all_trained = tasks.iter().all(|t| t.progress.trained());
    let holdout = all_trained && held_total > 0;
    let finished = status.is_finished();
    let mut shown = if holdout {
        let since = tasks
            .iter()
            .filter_map(|t| t.progress.holdout_started_at_ms)
            .min();
        let eta = eta_s(held_done, held_total, since, now_ms);
        JobProgress::new(
            "evaluating holdout",
            None,
            Count::new(held_done, held_total),
            eta,
        )
    } else {
        let training: Vec<&TaskView<'_>> = tasks
            .iter()
            .filter(|t| t.progress.stage == TaskStage::Training)
            .collect();
        let (phase, epoch) = match training.as_slice() {
            [one] => (one.progress.phase.as_str(), one.progress.epoch),
            _ => ("training", None),
        };
        let since = tasks.iter().map(|t| t.row.created_at_ms).min();
        let eta = eta_s(done, total, since, now_ms);
        JobProgress::new(phase, epoch, Count::new(done, total), eta)
    };
    if status == JobStatus::Succeeded {
        shown.phase = "done".into();
        shown.epoch = None;
    }
    if finished {
        shown.eta_s = None;
    }
    shown
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(code: &str, status: JobStatus, planned: i64, progress: &TaskProgress) -> TaskRow {
        TaskRow {
            job_id: "j".into(),
            station_code: code.into(),
            status,
            planned_calls: planned,
            attempts: 1,
            lease_owner: None,
            lease_expires_at_ms: None,
            replica: Some("r".into()),
            progress: progress.to_json().unwrap(),
            result: None,
            error: None,
            created_at_ms: 0,
            started_at_ms: None,
            finished_at_ms: None,
            updated_at_ms: 0,
        }
    }

    fn training(code: &str, done: u64, total: u64) -> TaskProgress {
        TaskProgress {
            stage: TaskStage::Training,
            phase: format!("training {code}: stage 1"),
            epoch: Some(0),
            training: Count::new(done, total),
            ..TaskProgress::default()
        }
    }

    #[test]
    fn stations_add_up_and_one_training_station_names_the_phase() {
        let a = row("A", JobStatus::Running, 10, &training("A", 5, 10));
        let b = row("B", JobStatus::Queued, 20, &TaskProgress::default());
        let views = [TaskView::new(&a, None), TaskView::new(&b, None)];
        let p = job_progress(&views, JobStatus::Running, 10_000);
        assert_eq!(
            (p.phase.as_str(), p.count.done(), p.count.total()),
            ("training A: stage 1", 5, 30)
        );
        // 5 calls in 10 s, 25 left: 50 s.
        assert_eq!(p.eta_s, Some(50.0));
        let b = row("B", JobStatus::Running, 20, &training("B", 1, 20));
        let views = [TaskView::new(&a, None), TaskView::new(&b, None)];
        let p = job_progress(&views, JobStatus::Running, 1_000);
        assert_eq!(
            (p.phase.as_str(), p.count.done(), p.count.total(), p.eta_s),
            ("training", 6, 30, None)
        );
    }

    #[test]
    fn the_holdout_count_follows_once_every_station_is_trained() {
        let evaluating = TaskProgress {
            stage: TaskStage::Evaluating,
            phase: "evaluating holdout".into(),
            training: Count::new(10, 10),
            holdout: Count::new(1, 4),
            holdout_started_at_ms: Some(0),
            ..TaskProgress::default()
        };
        let done = TaskProgress {
            stage: TaskStage::Done,
            holdout: Count::new(2, 2),
            ..evaluating.clone()
        };
        let a = row("A", JobStatus::Running, 10, &evaluating);
        let b = row("B", JobStatus::Succeeded, 10, &done);
        let views = [TaskView::new(&a, None), TaskView::new(&b, None)];
        let p = job_progress(&views, JobStatus::Running, 1_000);
        assert_eq!(
            (p.phase.as_str(), p.count.done(), p.count.total()),
            ("evaluating holdout", 3, 6)
        );
        let p = job_progress(&views, JobStatus::Succeeded, 1_000);
        assert_eq!((p.phase.as_str(), p.eta_s), ("done", None));
        // A re-queued task starts over: its planned calls, nothing done.
        let c = row("C", JobStatus::Queued, 7, &training("C", 5, 9));
        let view = TaskView::new(&c, None);
        assert_eq!(
            (
                view.progress.training.done(),
                view.progress.training.total()
            ),
            (0, 7)
        );
    }

    #[test]
    fn a_stored_task_progress_reads_and_writes_the_same_bytes() {
        // Rows as the builds before Count wrote them: training's, then the holdout's.
        let stored = r#"{"stage":"evaluating","phase":"evaluating holdout","epoch":null,"done":40,"total":40,"holdout_done":3,"holdout_total":8,"holdout_started_at_ms":1700000000000}"#;
        let progress: TaskProgress = serde_json::from_str(stored).unwrap();
        assert_eq!(
            (progress.training, progress.holdout),
            (Count::new(40, 40), Count::new(3, 8))
        );
        assert_eq!(progress.to_json().unwrap(), stored);
        // What planning writes for a new task, without the holdout's fields.
        let initial = r#"{"stage":"queued","phase":"queued","epoch":null,"done":0,"total":0}"#;
        let progress: TaskProgress = serde_json::from_str(initial).unwrap();
        assert_eq!(
            progress,
            TaskProgress {
                phase: "queued".into(),
                ..TaskProgress::default()
            }
        );
        let written = r#"{"stage":"queued","phase":"queued","epoch":null,"done":0,"total":0,"holdout_done":0,"holdout_total":0,"holdout_started_at_ms":null}"#;
        assert_eq!(progress.to_json().unwrap(), written);
        // Another build's row that breaks done <= total reads clamped.
        let over = r#"{"stage":"training","phase":"t","epoch":1,"done":9,"total":5,"holdout_done":4,"holdout_total":2}"#;
        let progress: TaskProgress = serde_json::from_str(over).unwrap();
        assert_eq!(
            (progress.training, progress.holdout),
            (Count::new(5, 5), Count::new(2, 2))
        );
    }
}
