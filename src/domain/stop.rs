//! Stops and the station.

use super::error::DomainError;
use super::geo::LatLng;
use serde::{Deserialize, Serialize};

/// A zone id such as `D-16.2C` (region D, 16, .2, C). Hierarchical: see [`crate::domain::zone`].
pub type ZoneId = String;

/// A delivery time window in seconds since the Unix epoch (UTC), `start <= end`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct TimeWindow {
    pub start: i64,
    pub end: i64,
}

/// One node of a route: a drop-off or the station. Built only through [`Stop::new`],
/// so its coordinates are finite and in range.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Stop {
    pub id: String,
    pub location: LatLng,
    pub zone: Option<ZoneId>,
    pub service_time_s: Option<f64>,
    pub time_window: Option<TimeWindow>,
}

impl Stop {
    /// A validated stop. An empty zone id counts as no zone.
    pub fn new(
        id: impl Into<String>,
        lat: f64,
        lng: f64,
        zone: Option<ZoneId>,
    ) -> Result<Self, DomainError> {
        let id = id.into();
        check_coordinate(&id, "lat", lat, 90.0)?;
        check_coordinate(&id, "lng", lng, 180.0)?;
        let zone = zone.filter(|z| !z.trim().is_empty());
        Ok(Stop {
            id,
            location: LatLng { lat, lng },
            zone,
            service_time_s: None,
            time_window: None,
        })
    }

    /// Adds a planned service time in seconds.
    pub fn with_service_time(mut self, seconds: f64) -> Result<Self, DomainError> {
        if !seconds.is_finite() || seconds < 0.0 {
            return Err(DomainError::InvalidServiceTime {
                stop: self.id,
                value: seconds,
            });
        }
        self.service_time_s = Some(seconds);
        Ok(self)
    }

    /// Adds a time window (Unix seconds).
    pub fn with_time_window(mut self, start: i64, end: i64) -> Result<Self, DomainError> {
        if end < start {
            return Err(DomainError::InvalidTimeWindow {
                stop: self.id,
                start,
                end,
            });
        }
        self.time_window = Some(TimeWindow { start, end });
        Ok(self)
    }
}

fn check_coordinate(
    stop: &str,
    field: &'static str,
    value: f64,
    limit: f64,
) -> Result<(), DomainError> {
    if !value.is_finite() {
        return Err(DomainError::NonFiniteCoordinate {
            stop: stop.to_owned(),
            field,
        });
    }
    if value.abs() > limit {
        return Err(DomainError::CoordinateOutOfRange {
            stop: stop.to_owned(),
            field,
            value,
        });
    }
    Ok(())
}

/// The depot a route starts and ends at. `code` (e.g. `DLA3`) selects the station's learned preferences.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Station {
    pub id: String,
    pub code: String,
    pub location: LatLng,
}

impl Station {
    pub fn new(
        id: impl Into<String>,
        code: impl Into<String>,
        lat: f64,
        lng: f64,
    ) -> Result<Self, DomainError> {
        let id = id.into();
        check_coordinate(&id, "lat", lat, 90.0)?;
        check_coordinate(&id, "lng", lng, 180.0)?;
        Ok(Station {
            id,
            code: code.into(),
            location: LatLng { lat, lng },
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_bad_coordinates_naming_the_stop() {
        let err = Stop::new("AB", f64::NAN, 0.0, None).unwrap_err();
        assert_eq!(err.to_string(), "stop `AB`: lat is not a finite number");
        let err = Stop::new("AB", 10.0, 190.0, None).unwrap_err();
        assert!(err.to_string().contains("lng = 190"));
    }

    #[test]
    fn empty_zone_means_no_zone() {
        assert_eq!(
            Stop::new("NA", 1.0, 2.0, Some(" ".into())).unwrap().zone,
            None
        );
    }

    #[test]
    fn time_window_must_not_end_before_it_starts() {
        let s = Stop::new("X", 0.0, 0.0, None).unwrap();
        assert!(s.clone().with_time_window(10, 5).is_err());
        assert_eq!(
            s.with_time_window(5, 10).unwrap().time_window,
            Some(TimeWindow { start: 5, end: 10 })
        );
    }
}
