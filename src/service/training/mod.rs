//! Training jobs: from `POST /train` to a published model. Jobs live in the store, so they
//! survive restarts and are shared by the replicas on one database.
//!
//! 1. `POST /train` parses its body once into a [`spec::TrainJobSpec`], the versioned
//!    format the job row keeps, and queues the job.
//! 2. A training thread ([`runner`]) claims it with a lease that the thread renews
//!    ([`lease`]; [`crate::service::store`] has the claim rules) and plans it ([`plan`]):
//!    it reads the job's history and split once, and turns each station with training
//!    routes into a task with its planned TSP calls, storing the job's plan (what every
//!    task trains with, whichever replica runs it) in the same transaction.
//! 3. Any idle thread of any replica claims a task ([`task`]): it reads its station's
//!    routes, trains the station (the library's one-station training), scores its
//!    holdout with the new station model and with the served one, and stores the result.
//! 4. The thread that ends the last task publishes the model in the same transaction
//!    ([`publish`]): assembled by the library, activated by the job's policy.
//!
//! Progress ([`progress`], [`task_progress`]) is live in memory on the replica doing the
//! work ([`context`]) and written to the store, throttled, for the others. Idle threads
//! sweep for queued work and for work whose lease ran out (its replica is gone); a
//! notification of new tasks (PostgreSQL) wakes them at once.

mod context;
pub mod error;
mod lease;
pub mod model;
pub mod plan;
pub mod progress;
pub mod publish;
mod reporter;
pub mod runner;
pub mod spec;
pub mod task;
pub mod task_progress;

pub use context::LiveSnapshot;
pub use error::JobError;
pub use runner::{JobRunner, Waker, Workers, MAX_ATTEMPTS};
