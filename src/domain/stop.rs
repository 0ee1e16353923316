//! Stops and the station.

use super::error::DomainError;
use super::geo::LatLng;
use serde::{Deserialize, Serialize};

pub use super::zone_id::ZoneId;

/// A delivery time window in seconds since the Unix epoch (UTC), `start <= end`.
///
/// Not `Deserialize` on its own: [`Stop::with_time_window`] checks it and names the stop,
/// and a stop reads its window through that.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct TimeWindow {
    start: i64,
    end: i64,
}

impl TimeWindow {
    /// The window `[start, end]`; `None` when it would end before it starts.
    pub fn new(start: i64, end: i64) -> Option<Self> {
        (start <= end).then_some(TimeWindow { start, end })
    }

    /// The earliest arrival, Unix seconds.
    pub fn start(&self) -> i64 {
        self.start
    }

    /// The latest arrival, Unix seconds.
    pub fn end(&self) -> i64 {
        self.end
    }
}

/// One node of a route: a drop-off or the station. Built only through [`Stop::new`] (and
/// deserialized through it too), so its coordinates are finite and in range.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RawStop")]
pub struct Stop {
    id: String,
    location: LatLng,
    zone: Option<ZoneId>,
    service_time_s: Option<f64>,
    time_window: Option<TimeWindow>,
}

/// The serialized shape of a [`Stop`], unchecked.
#[derive(Deserialize)]
struct RawStop {
    id: String,
    location: LatLng,
    zone: Option<ZoneId>,
    service_time_s: Option<f64>,
    time_window: Option<RawTimeWindow>,
}

#[derive(Deserialize)]
struct RawTimeWindow {
    start: i64,
    end: i64,
}

impl TryFrom<RawStop> for Stop {
    type Error = DomainError;

    fn try_from(raw: RawStop) -> Result<Self, DomainError> {
        let mut stop = Stop::new(raw.id, raw.location.lat, raw.location.lng, raw.zone)?;
        if let Some(seconds) = raw.service_time_s {
            stop = stop.with_service_time(seconds)?;
        }
        if let Some(window) = raw.time_window {
            stop = stop.with_time_window(window.start, window.end)?;
        }
        Ok(stop)
    }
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
        let zone = zone.filter(|z| !z.as_str().trim().is_empty());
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
        let Some(window) = TimeWindow::new(start, end) else {
            return Err(DomainError::InvalidTimeWindow {
                stop: self.id,
                start,
                end,
            });
        };
        self.time_window = Some(window);
        Ok(self)
    }

    /// The station as a route's node 0: its id and place, no zone, service time or window.
    pub(crate) fn at_station(station: &Station) -> Stop {
        Stop {
            id: station.id.clone(),
            location: station.location,
            zone: None,
            service_time_s: None,
            time_window: None,
        }
    }

    /// The stop's id, unique within its route.
    pub fn id(&self) -> &str {
        &self.id
    }

    pub fn location(&self) -> LatLng {
        self.location
    }

    /// The zone id, `None` when the data gave none (never an empty id).
    pub fn zone(&self) -> Option<&ZoneId> {
        self.zone.as_ref()
    }

    /// The planned service time in seconds, when known.
    pub fn service_time_s(&self) -> Option<f64> {
        self.service_time_s
    }

    pub fn time_window(&self) -> Option<TimeWindow> {
        self.time_window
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
/// Built (and deserialized) only through [`Station::new`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RawStation")]
pub struct Station {
    id: String,
    code: String,
    location: LatLng,
}

/// The serialized shape of a [`Station`], unchecked.
#[derive(Deserialize)]
struct RawStation {
    id: String,
    code: String,
    location: LatLng,
}

impl TryFrom<RawStation> for Station {
    type Error = DomainError;

    fn try_from(raw: RawStation) -> Result<Self, DomainError> {
        Station::new(raw.id, raw.code, raw.location.lat, raw.location.lng)
    }
}

impl Station {
    /// A validated station: a non-empty id (it is node 0's id, the first of every driven
    /// or proposed sequence) and coordinates in range.
    pub fn new(
        id: impl Into<String>,
        code: impl Into<String>,
        lat: f64,
        lng: f64,
    ) -> Result<Self, DomainError> {
        let id = id.into();
        if id.is_empty() {
            return Err(DomainError::EmptyStationId);
        }
        check_coordinate(&id, "lat", lat, 90.0)?;
        check_coordinate(&id, "lng", lng, 180.0)?;
        Ok(Station {
            id,
            code: code.into(),
            location: LatLng { lat, lng },
        })
    }

    /// The station's stop id: node 0's id in its routes.
    pub fn id(&self) -> &str {
        &self.id
    }

    /// The station code (e.g. `DLA3`), which keys its learned preferences.
    pub fn code(&self) -> &str {
        &self.code
    }

    pub fn location(&self) -> LatLng {
        self.location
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
    fn the_station_needs_an_id_and_valid_coordinates() {
        assert_eq!(
            Station::new("", "DXX1", 0.0, 0.0).unwrap_err(),
            DomainError::EmptyStationId
        );
        assert!(matches!(
            Station::new("ST", "DXX1", -91.0, 0.0).unwrap_err(),
            DomainError::CoordinateOutOfRange { field: "lat", .. }
        ));
    }

    #[test]
    fn stops_and_stations_deserialize_through_their_constructors() {
        let stop = Stop::new("AB", 47.0, -122.0, Some("A-1.1A".into()))
            .unwrap()
            .with_service_time(30.0)
            .unwrap()
            .with_time_window(5, 10)
            .unwrap();
        let json = serde_json::to_string(&stop).unwrap();
        assert_eq!(
            json,
            r#"{"id":"AB","location":{"lat":47.0,"lng":-122.0},"zone":"A-1.1A","service_time_s":30.0,"time_window":{"start":5,"end":10}}"#
        );
        assert_eq!(serde_json::from_str::<Stop>(&json).unwrap(), stop);
        for bad in [
            json.replace("47.0", "91.0"),
            json.replace("-122.0", "-180.5"),
            json.replace("30.0", "-1.0"),
            json.replace(r#""end":10"#, r#""end":4"#),
        ] {
            assert!(serde_json::from_str::<Stop>(&bad).is_err(), "{bad}");
        }
        let err = serde_json::from_str::<Stop>(&json.replace("47.0", "91.0")).unwrap_err();
        assert!(
            err.to_string().contains("lat = 91 is out of range"),
            "{err}"
        );

        let station = Station::new("ST", "DXX1", 47.0, -122.0).unwrap();
        let json = serde_json::to_string(&station).unwrap();
        assert_eq!(
            json,
            r#"{"id":"ST","code":"DXX1","location":{"lat":47.0,"lng":-122.0}}"#
        );
        assert_eq!(serde_json::from_str::<Station>(&json).unwrap(), station);
        assert!(serde_json::from_str::<Station>(&json.replace("47.0", "-90.1")).is_err());
        assert!(serde_json::from_str::<Station>(&json.replace(r#""ST""#, r#""""#)).is_err());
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
            TimeWindow::new(5, 10)
        );
    }
}
