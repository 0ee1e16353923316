//! The service's clock and its timestamps: Unix milliseconds in the store, RFC 3339 in
//! responses. Parsing (and the calendar) is the pure core's, [`crate::domain::time`].

use crate::domain::time::civil_from_days;
use std::time::{SystemTime, UNIX_EPOCH};

/// Milliseconds since the Unix epoch, now.
pub fn now_ms() -> i64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| i64::try_from(d.as_millis()).unwrap_or(i64::MAX))
}

/// Formats Unix milliseconds as `YYYY-MM-DDThh:mm:ss.sssZ`.
pub fn format_rfc3339_ms(ms: i64) -> String {
    let (secs, millis) = (ms.div_euclid(1000), ms.rem_euclid(1000));
    let (days, day_s) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    let (year, month, day) = civil_from_days(days);
    format!(
        "{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}.{millis:03}Z",
        day_s / 3600,
        day_s % 3600 / 60,
        day_s % 60
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domain::time::parse_rfc3339;

    #[test]
    fn formatting_round_trips_through_parsing() {
        for ms in [0, 1_532_706_132_250, 951_782_400_000, -86_400_000] {
            let text = format_rfc3339_ms(ms);
            assert_eq!(parse_rfc3339(&text).unwrap(), ms.div_euclid(1000), "{text}");
        }
        assert_eq!(
            format_rfc3339_ms(1_532_706_132_250),
            "2018-07-27T15:42:12.250Z"
        );
    }
}
