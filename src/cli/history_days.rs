//! `evaluate --history-days`: how much history a station needs. Each station's training
//! routes are cut to its last D days of them, and the same test routes are planned as a
//! station with D days of history would plan them.

use routelore::domain::HistoricalRoute;
use std::collections::BTreeMap;

const DAY_S: i64 = 86_400;

/// The training routes of each station dated within its last `days` days of training
/// routes (the day of its latest one and the `days - 1` before it; none for 0). Routes
/// without a date cannot be placed in time and are left out.
pub fn last_days(train: &[HistoricalRoute], days: u32) -> Vec<HistoricalRoute> {
    let day_of = |route: &HistoricalRoute| {
        let instance = route.instance();
        let day = instance.date()?.midnight_unix();
        Some((instance.station().code().to_owned(), day))
    };
    let mut last: BTreeMap<String, i64> = BTreeMap::new();
    for (station, day) in train.iter().filter_map(day_of) {
        let entry = last.entry(station).or_insert(day);
        *entry = (*entry).max(day);
    }
    train
        .iter()
        .filter(|route| {
            day_of(route).is_some_and(|(station, day)| {
                last.get(&station)
                    .is_some_and(|&end| day > end - i64::from(days) * DAY_S)
            })
        })
        .cloned()
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use routelore::data::{load_dataset, LoadOptions};

    #[test]
    fn keeps_each_stations_last_days() {
        let dir =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/lmrrc/sample");
        let routes = load_dataset(&dir, &LoadOptions::all()).unwrap().routes;
        let day = |r: &HistoricalRoute| r.instance().date().unwrap().midnight_unix();
        let end = routes.iter().map(day).max().unwrap();
        assert!(last_days(&routes, 0).is_empty());
        for days in [1, 2, 7, 3650] {
            let kept = last_days(&routes, days);
            let expected: Vec<&str> = routes
                .iter()
                .filter(|r| end - day(r) < i64::from(days) * DAY_S)
                .map(|r| r.instance().route_id())
                .collect();
            let got: Vec<&str> = kept.iter().map(|r| r.instance().route_id()).collect();
            assert_eq!(got, expected, "{days} days");
        }
        assert_eq!(last_days(&routes, 3650).len(), routes.len());
        assert!(!last_days(&routes, 1).is_empty());
    }
}
