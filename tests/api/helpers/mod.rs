//! What the API tests share, one concern per file: the HTTP client and its spec checks
//! (`client`), fresh databases (`db`), the real server (`app`), the learning-core double
//! (`engine`) and the data to start from (`fixtures`). Everything is re-exported here, so a
//! test names `crate::helpers::X` whichever file `X` lives in.

mod app;
mod client;
mod db;
mod engine;
mod fixtures;

pub use app::*;
pub use client::*;
pub use db::*;
pub use engine::*;
pub use fixtures::*;
