//! What the API tests share, one concern per file: the HTTP client and its spec checks
//! (`client`), fresh databases (`db`), the real server (`app`), the learning-core double
//! (`engine`), the data to start from (`fixtures`), and a real OSRM engine on a
//! synthetic street grid (`osrm`, `road_grid`). Everything is re-exported here, so a
//! test names `crate::helpers::X` whichever file `X` lives in.

mod app;
mod client;
mod db;
mod engine;
mod fixtures;
mod osrm;
mod road_grid;

pub use app::*;
pub use client::*;
pub use db::*;
pub use engine::*;
pub use fixtures::*;
pub use osrm::*;
pub use road_grid::*;
