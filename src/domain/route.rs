//! Route instances (what dispatch sends) and historical routes (what a driver drove).

use super::error::DomainError;
use super::matrix::TravelMatrix;
use super::stop::{Station, Stop};
use super::time::{format_time_of_day, Date};
use serde::{Deserialize, Serialize};
use std::collections::HashSet;

/// The challenge's route quality label.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Quality {
    High,
    Medium,
    Low,
}

impl Quality {
    pub const ALL: [Quality; 3] = [Quality::High, Quality::Medium, Quality::Low];

    pub fn as_str(self) -> &'static str {
        match self {
            Quality::High => "High",
            Quality::Medium => "Medium",
            Quality::Low => "Low",
        }
    }
}

impl std::str::FromStr for Quality {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "High" => Ok(Quality::High),
            "Medium" => Ok(Quality::Medium),
            "Low" => Ok(Quality::Low),
            other => Err(format!(
                "unknown route quality `{other}` (expected High, Medium or Low)"
            )),
        }
    }
}

/// One day's route to plan: the station at node 0, then the stops (nodes 1..=n).
///
/// Invariants (checked by [`RouteInstance::new`], which deserializing goes through too):
/// stop ids are unique and differ from the station's id; a matrix, when present, is
/// (n+1) x (n+1) in node order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RawRouteInstance")]
pub struct RouteInstance {
    route_id: String,
    station: Station,
    /// Node 0 is the station itself (its zone is always `None`), then the stops.
    nodes: Vec<Stop>,
    travel: Option<TravelMatrix>,
    /// The day of the route, when known.
    date: Option<Date>,
    /// The departure from the station, Unix seconds (UTC), when known: always on `date`'s
    /// day (a time of day without a date names no moment).
    departure: Option<i64>,
}

/// The serialized shape of a [`RouteInstance`], unchecked: node 0 repeats the station.
#[derive(Deserialize)]
struct RawRouteInstance {
    route_id: String,
    station: Station,
    nodes: Vec<Stop>,
    travel: Option<TravelMatrix>,
    date: Option<Date>,
    departure: Option<i64>,
}

impl TryFrom<RawRouteInstance> for RouteInstance {
    type Error = DomainError;

    fn try_from(raw: RawRouteInstance) -> Result<Self, DomainError> {
        let mut nodes = raw.nodes.into_iter();
        let node0 = nodes
            .next()
            .ok_or(DomainError::MissingStation { field: "nodes[0]" })?;
        let mut instance =
            RouteInstance::new(raw.route_id, raw.station, nodes.collect(), raw.travel)?;
        // Node 0 is derived from the station; one that differs (another id, place or zone)
        // would make the station and node 0 disagree about where the route starts.
        if instance.nodes[0] != node0 {
            return Err(DomainError::StationNodeMismatch {
                station: instance.station.id().to_owned(),
                found: node0.id().to_owned(),
            });
        }
        match raw.departure {
            Some(unix) => instance.set_departure(unix),
            None => instance.set_date(raw.date),
        }
        Ok(instance)
    }
}

impl RouteInstance {
    pub fn new(
        route_id: impl Into<String>,
        station: Station,
        stops: Vec<Stop>,
        travel: Option<TravelMatrix>,
    ) -> Result<Self, DomainError> {
        let mut seen: HashSet<&str> = HashSet::with_capacity(stops.len() + 1);
        seen.insert(station.id());
        for (index, stop) in stops.iter().enumerate() {
            if stop.id().is_empty() {
                return Err(DomainError::EmptyStopId { index });
            }
            if !seen.insert(stop.id()) {
                return Err(DomainError::DuplicateStop {
                    stop: stop.id().to_owned(),
                    index,
                });
            }
        }
        if let Some(matrix) = &travel {
            if matrix.len() != stops.len() + 1 {
                return Err(DomainError::MatrixSizeMismatch {
                    expected: stops.len() + 1,
                    found: matrix.len(),
                });
            }
        }
        let mut nodes = Vec::with_capacity(stops.len() + 1);
        nodes.push(Stop::at_station(&station));
        nodes.extend(stops);
        Ok(RouteInstance {
            route_id: route_id.into(),
            station,
            nodes,
            travel,
            date: None,
            departure: None,
        })
    }

    /// The departure from the station in Unix seconds (UTC), when known.
    pub fn departure_unix(&self) -> Option<i64> {
        self.departure
    }

    /// The day of the route, when known.
    pub fn date(&self) -> Option<Date> {
        self.date
    }

    /// The departure's time of day, `hh:mm:ss` UTC (the challenge's `departure_time_utc`).
    pub fn departure_time_of_day(&self) -> Option<String> {
        self.departure.map(format_time_of_day)
    }

    /// Departs at `unix` (UTC); the route's date becomes that day.
    pub fn set_departure(&mut self, unix: i64) {
        self.date = Some(Date::of_unix(unix));
        self.departure = Some(unix);
    }

    /// The route's day without a known departure time.
    pub fn set_date(&mut self, date: Option<Date>) {
        self.date = date;
        self.departure = None;
    }

    /// The challenge's pair of fields: a day, and a time of day in seconds after midnight
    /// that gives the departure only together with the day.
    pub fn set_schedule(&mut self, date: Option<Date>, time_of_day_s: Option<i64>) {
        match (date, time_of_day_s) {
            (Some(day), Some(seconds)) => self.set_departure(day.midnight_unix() + seconds),
            _ => self.set_date(date),
        }
    }

    /// The route's id (e.g. `RouteID_...`).
    pub fn route_id(&self) -> &str {
        &self.route_id
    }

    /// The station the route starts and ends at. Read-only: node 0 is derived from it.
    pub fn station(&self) -> &Station {
        &self.station
    }

    /// All nodes, station first.
    pub fn nodes(&self) -> &[Stop] {
        &self.nodes
    }

    /// The ids of the nodes of `order` (node indices; the station's id for node 0), in that
    /// order: a plan as `proposed_sequences.json` lists it. Indices past the nodes are
    /// skipped.
    pub fn ids_in_order(&self, order: &[usize]) -> Vec<String> {
        order
            .iter()
            .filter_map(|&i| self.nodes.get(i).map(|node| node.id().to_owned()))
            .collect()
    }

    /// The drop-offs (nodes 1..=n).
    pub fn stops(&self) -> &[Stop] {
        &self.nodes[1..]
    }

    /// The node indices of the stops that have a time window, in node order.
    pub fn windowed_stops(&self) -> impl Iterator<Item = usize> + '_ {
        (1..self.nodes.len()).filter(|&v| self.nodes[v].time_window().is_some())
    }

    /// Number of nodes including the station.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// True when the route has no drop-offs.
    pub fn is_empty(&self) -> bool {
        self.nodes.len() == 1
    }

    pub fn travel(&self) -> Option<&TravelMatrix> {
        self.travel.as_ref()
    }

    /// Attaches (or replaces) the travel matrix, which must be in node order.
    pub fn set_travel(&mut self, travel: TravelMatrix) -> Result<(), DomainError> {
        if travel.len() != self.nodes.len() {
            return Err(DomainError::MatrixSizeMismatch {
                expected: self.nodes.len(),
                found: travel.len(),
            });
        }
        self.travel = Some(travel);
        Ok(())
    }

    /// Node index of a stop id (0 for the station).
    pub fn index_of(&self, id: &str) -> Option<usize> {
        self.nodes.iter().position(|s| s.id() == id)
    }
}

/// A route as driven: the instance, the order the driver took and the quality label.
/// Built (and deserialized) only through [`HistoricalRoute::new`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RawHistoricalRoute")]
pub struct HistoricalRoute {
    instance: RouteInstance,
    /// Node indices in driven order, starting with 0 (the station), each node exactly once.
    driven: Vec<usize>,
    label: Option<Quality>,
}

/// The serialized shape of a [`HistoricalRoute`], unchecked.
#[derive(Deserialize)]
struct RawHistoricalRoute {
    instance: RouteInstance,
    driven: Vec<usize>,
    label: Option<Quality>,
}

impl TryFrom<RawHistoricalRoute> for HistoricalRoute {
    type Error = DomainError;

    fn try_from(raw: RawHistoricalRoute) -> Result<Self, DomainError> {
        HistoricalRoute::new(raw.instance, raw.driven, raw.label)
    }
}

impl HistoricalRoute {
    pub fn new(
        instance: RouteInstance,
        driven: Vec<usize>,
        label: Option<Quality>,
    ) -> Result<Self, DomainError> {
        check_order(&instance, &driven)?;
        Ok(HistoricalRoute {
            instance,
            driven,
            label,
        })
    }

    /// The route as dispatch sent it. Never handed out mutably: replacing it could break
    /// the driven order, so [`HistoricalRoute::with_instance`] checks a replacement.
    pub fn instance(&self) -> &RouteInstance {
        &self.instance
    }

    /// The driven order as node indices, station first.
    pub fn driven(&self) -> &[usize] {
        &self.driven
    }

    /// The challenge's quality label, when known.
    pub fn label(&self) -> Option<Quality> {
        self.label
    }

    /// Attaches (or replaces) the instance's travel matrix ([`RouteInstance::set_travel`]):
    /// the nodes stay as they are, so the driven order stays valid.
    pub fn set_travel(&mut self, travel: TravelMatrix) -> Result<(), DomainError> {
        self.instance.set_travel(travel)
    }

    /// The same drive over another instance (e.g. one with a travel matrix attached); the
    /// driven order must still be a permutation of its nodes from the station.
    pub fn with_instance(self, instance: RouteInstance) -> Result<Self, DomainError> {
        HistoricalRoute::new(instance, self.driven, self.label)
    }
}

/// Checks that `order` is a permutation of the instance's nodes starting at the station.
pub fn check_order(instance: &RouteInstance, order: &[usize]) -> Result<(), DomainError> {
    let len = instance.len();
    match order.first() {
        Some(0) => {}
        Some(&first) => return Err(DomainError::OrderNotFromStation { first }),
        None => {
            return Err(DomainError::OrderMissing {
                stop: instance.station.id().to_owned(),
            })
        }
    }
    let mut seen = vec![false; len];
    for &node in order {
        if node >= len {
            return Err(DomainError::OrderUnknown { node, len });
        }
        if std::mem::replace(&mut seen[node], true) {
            return Err(DomainError::OrderDuplicate {
                node,
                stop: instance.nodes[node].id().to_owned(),
            });
        }
    }
    if let Some(missing) = seen.iter().position(|&s| !s) {
        return Err(DomainError::OrderMissing {
            stop: instance.nodes[missing].id().to_owned(),
        });
    }
    Ok(())
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    pub(crate) fn three_stop_instance() -> RouteInstance {
        let station = Station::new("ST", "DXX1", 47.0, -122.0).unwrap();
        let stops = vec![
            Stop::new("AA", 47.01, -122.0, Some("A-1.1A".into())).unwrap(),
            Stop::new("NA", 47.02, -122.0, None).unwrap(),
            Stop::new("CC", 47.03, -122.0, Some("A-1.2A".into())).unwrap(),
        ];
        RouteInstance::new("RouteID_x", station, stops, None).unwrap()
    }

    #[test]
    fn station_is_node_zero() {
        let r = three_stop_instance();
        assert_eq!(r.len(), 4);
        assert_eq!(r.nodes()[0].id(), "ST");
        assert_eq!(r.index_of("NA"), Some(2));
    }

    #[test]
    fn rejects_duplicate_stops_and_wrong_matrix_size() {
        let station = Station::new("ST", "D", 0.0, 0.0).unwrap();
        let a = Stop::new("AA", 0.0, 0.0, None).unwrap();
        let err =
            RouteInstance::new("r", station.clone(), vec![a.clone(), a.clone()], None).unwrap_err();
        assert_eq!(
            err,
            DomainError::DuplicateStop {
                stop: "AA".into(),
                index: 1
            }
        );
        let st = Stop::new("ST", 0.0, 0.0, None).unwrap();
        let err = RouteInstance::new("r", station.clone(), vec![a.clone(), st], None).unwrap_err();
        assert_eq!(
            err,
            DomainError::DuplicateStop {
                stop: "ST".into(),
                index: 1
            }
        );
        let m = TravelMatrix::from_rows(vec![vec![0.0]]).unwrap();
        let err = RouteInstance::new("r", station, vec![a], Some(m)).unwrap_err();
        assert_eq!(
            err,
            DomainError::MatrixSizeMismatch {
                expected: 2,
                found: 1
            }
        );
    }

    #[test]
    fn a_departure_needs_its_day_and_gives_it() {
        let day = "2018-07-27".parse::<super::Date>().unwrap();
        let mut r = three_stop_instance();
        assert_eq!((r.date(), r.departure_unix()), (None, None));
        r.set_schedule(Some(day), Some(15 * 3600));
        assert_eq!(r.date(), Some(day));
        assert_eq!(r.departure_unix(), Some(day.midnight_unix() + 15 * 3600));
        assert_eq!(r.departure_time_of_day().as_deref(), Some("15:00:00"));
        // A time of day without its day names no moment.
        r.set_schedule(None, Some(15 * 3600));
        assert_eq!((r.date(), r.departure_unix()), (None, None));
        r.set_schedule(Some(day), None);
        assert_eq!((r.date(), r.departure_unix()), (Some(day), None));
        r.set_departure(day.midnight_unix() - 1);
        assert_eq!(
            r.date().map(|d| d.to_string()).as_deref(),
            Some("2018-07-26")
        );
    }

    #[test]
    fn routes_round_trip_through_json_and_bad_ones_are_refused() {
        let mut instance = three_stop_instance();
        let rows = (0..4)
            .map(|i| (0..4).map(|j| (i * 4 + j) as f64).collect())
            .collect();
        instance
            .set_travel(TravelMatrix::from_rows(rows).unwrap())
            .unwrap();
        instance.set_date(Some("2018-07-27".parse().unwrap()));
        let driven = HistoricalRoute::new(instance, vec![0, 2, 1, 3], Some(Quality::Low)).unwrap();
        let json = serde_json::to_value(&driven).unwrap();
        assert_eq!(
            serde_json::from_value::<HistoricalRoute>(json.clone()).unwrap(),
            driven
        );
        let refused = |edit: &dyn Fn(&mut serde_json::Value)| {
            let mut bad = json.clone();
            edit(&mut bad);
            serde_json::from_value::<HistoricalRoute>(bad)
                .unwrap_err()
                .to_string()
        };
        // Each of these got through the derived `Deserialize` before.
        let err = refused(&|v| v["driven"] = serde_json::json!([0, 1, 1, 3]));
        assert!(err.contains("visits node 1"), "{err}");
        let err = refused(&|v| v["instance"]["nodes"][3]["id"] = "AA".into());
        assert!(err.contains("`AA` appears more than once"), "{err}");
        let err = refused(&|v| v["instance"]["nodes"][0]["id"] = "XX".into());
        assert!(err.contains("must be the station `ST`"), "{err}");
        let err = refused(&|v| v["instance"]["nodes"][0]["zone"] = "A-1.1A".into());
        assert!(err.contains("must be the station"), "{err}");
        let err = refused(&|v| v["instance"]["nodes"] = serde_json::json!([]));
        assert!(err.contains("`nodes[0]` is missing"), "{err}");
        let err = refused(&|v| {
            v["instance"]["travel"] = serde_json::json!({"n": 1, "data": [0.0]});
        });
        assert!(err.contains("travel matrix has 1 rows"), "{err}");
        let err = refused(&|v| v["instance"]["station"]["location"]["lng"] = 200.0.into());
        assert!(err.contains("lng = 200 is out of range"), "{err}");
    }

    #[test]
    fn driven_order_must_be_a_permutation_from_the_station() {
        let r = three_stop_instance();
        assert!(HistoricalRoute::new(r.clone(), vec![0, 2, 1, 3], Some(Quality::High)).is_ok());
        assert_eq!(
            check_order(&r, &[1, 0, 2, 3]).unwrap_err(),
            DomainError::OrderNotFromStation { first: 1 }
        );
        assert_eq!(
            check_order(&r, &[0, 1, 1, 3]).unwrap_err(),
            DomainError::OrderDuplicate {
                node: 1,
                stop: "AA".into()
            }
        );
        assert_eq!(
            check_order(&r, &[0, 1, 2]).unwrap_err(),
            DomainError::OrderMissing { stop: "CC".into() }
        );
        assert_eq!(
            check_order(&r, &[0, 1, 2, 9]).unwrap_err(),
            DomainError::OrderUnknown { node: 9, len: 4 }
        );
    }
}
