//! The HTTP service over the core: config, startup, the HTTP API (routes, errors, DTOs),
//! the store (SQLite or PostgreSQL), training jobs and telemetry.
//!
//! The only module of the library that uses axum, sqlx and tokio. Routing, training a
//! station and scoring go through [`engine::RouteEngine`]; the rest of the core (reading
//! stored routes, splitting, assembling a model) is called directly, as the CLI calls it.

pub mod config;
pub mod conn;
pub mod demo;
pub mod dto;
pub mod engine;
pub mod error;
pub mod extract;
pub mod http;
pub mod map_tiles;
pub mod model_sync;
mod objects_only;
pub mod served;
pub mod startup;
pub mod state;
pub mod store;
pub mod sync;
pub mod telemetry;
pub mod time;
pub mod training;
pub mod travel;

pub use config::{Connections, JobLeases, Limits, ModelSyncConfig, ServiceConfig};
pub use engine::{default_engine, RouteEngine};
pub use error::ApiError;
pub use startup::{Application, Shutdown, StartupError};
pub use store::Store;
