//! The data model: stops, stations, routes, travel matrices and zones, and civil time.
//! Constructors validate and return [`DomainError`]s that name the offending stop or field;
//! everything downstream relies on these invariants.

pub mod error;
pub mod geo;
pub mod matrix;
pub mod route;
pub mod stop;
pub mod time;
pub mod zone;
pub mod zone_id;

pub use error::DomainError;
pub use geo::{haversine_m, LatLng};
pub use matrix::TravelMatrix;
pub use route::{check_order, HistoricalRoute, Quality, RouteInstance};
pub use stop::{Station, Stop, TimeWindow};
pub use time::Date;
pub use zone::{assign_zones, zone_sequence, RouteZones, ZoneAssignment};
pub use zone_id::{zone_ancestors, InnerId, SuperZone, ZoneId, UNZONED};
