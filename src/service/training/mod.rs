//! Training jobs: from `POST /train` to a published model.

pub mod model;
pub mod plan;
pub mod progress;
pub mod publish;
pub mod runner;
pub mod spec;
pub mod task;
pub mod task_progress;
