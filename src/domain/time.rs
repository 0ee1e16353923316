//! Civil time (proleptic Gregorian calendar, UTC) and the crate's one timestamp parser.
//!
//! The API's RFC 3339 timestamps and the challenge's `YYYY-MM-DD hh:mm:ss` times are read by
//! the same function up to the end of the seconds, so both refuse the same impossible dates
//! (`2018-02-31`, `2019-02-29`) and times of day; they differ only in what may follow.

use thiserror::Error;

/// Which textual form a timestamp was expected in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Form {
    /// `YYYY-MM-DDThh:mm:ss[.frac](Z|±hh:mm)` (RFC 3339; `t` or a space may replace `T`).
    Rfc3339,
    /// The challenge's `YYYY-MM-DD hh:mm:ss`, UTC (`T` may replace the space).
    Challenge,
}

impl Form {
    fn describe(self) -> &'static str {
        match self {
            Form::Rfc3339 => "an RFC 3339 timestamp (e.g. 2018-07-27T15:42:12Z)",
            Form::Challenge => "a `YYYY-MM-DD hh:mm:ss` UTC timestamp (e.g. 2018-07-27 15:42:12)",
        }
    }
}

/// Why a timestamp was refused.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum TimeError {
    #[error("`{text}` is not {}", form.describe())]
    Malformed { text: String, form: Form },
    #[error("`{text}`: there is no date {year:04}-{month:02}-{day:02}")]
    NoSuchDate {
        text: String,
        year: i64,
        month: i64,
        day: i64,
    },
    #[error("`{text}`: {hour:02}:{minute:02}:{second:02} is not a time of day")]
    NoSuchTime {
        text: String,
        hour: i64,
        minute: i64,
        second: i64,
    },
}

pub fn is_leap_year(year: i64) -> bool {
    year % 4 == 0 && (year % 100 != 0 || year % 400 == 0)
}

/// Days in `month` (1-12) of `year`; 0 for a month that does not exist.
pub fn days_in_month(year: i64, month: i64) -> i64 {
    match month {
        2 if is_leap_year(year) => 29,
        2 => 28,
        4 | 6 | 9 | 11 => 30,
        1 | 3 | 5 | 7 | 8 | 10 | 12 => 31,
        _ => 0,
    }
}

/// True when `year-month-day` is a day of the calendar.
pub fn is_valid_date(year: i64, month: i64, day: i64) -> bool {
    day >= 1 && day <= days_in_month(year, month)
}

// Howard Hinnant's days_from_civil / civil_from_days (proleptic Gregorian calendar); exact
// for every date of the i64 range these parsers can produce (years 0000-9999).

/// Days since 1970-01-01 of a valid date (see [`is_valid_date`]).
pub fn days_from_civil(year: i64, month: i64, day: i64) -> i64 {
    let y = if month <= 2 { year - 1 } else { year };
    let era = y.div_euclid(400);
    let yoe = y - era * 400;
    let mp = (month + 9) % 12;
    let doy = (153 * mp + 2) / 5 + day - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    era * 146_097 + doe - 719_468
}

/// The date `(year, month, day)` of a day number since 1970-01-01.
pub fn civil_from_days(days: i64) -> (i64, i64, i64) {
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    (year, month, day)
}

/// A day of the calendar (UTC), e.g. the challenge's `date_YYYY_MM_DD`: kept as days since
/// 1970-01-01, so it orders as time does and cannot name a day that does not exist. It reads
/// and writes as `YYYY-MM-DD`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Date {
    days: i64,
}

impl Date {
    /// `YYYY-MM-DD` ([`parse_date`]'s rules).
    pub fn parse(text: &str) -> Result<Date, TimeError> {
        parse_date(text).map(Date::of_unix)
    }

    /// The day a Unix time falls on (UTC).
    pub fn of_unix(unix: i64) -> Date {
        Date {
            days: unix.div_euclid(86_400),
        }
    }

    /// The Unix time of its midnight (UTC).
    pub fn midnight_unix(self) -> i64 {
        self.days * 86_400
    }
}

impl std::fmt::Display for Date {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let (y, m, d) = civil_from_days(self.days);
        write!(f, "{y:04}-{m:02}-{d:02}")
    }
}

impl std::str::FromStr for Date {
    type Err = TimeError;

    fn from_str(text: &str) -> Result<Date, TimeError> {
        Date::parse(text)
    }
}

impl serde::Serialize for Date {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.collect_str(self)
    }
}

impl<'de> serde::Deserialize<'de> for Date {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Date, D::Error> {
        let text = String::deserialize(deserializer)?;
        Date::parse(&text).map_err(serde::de::Error::custom)
    }
}

/// `hh:mm:ss`, a time of day -> seconds after midnight (the challenge's
/// `departure_time_utc`; the time part of [`parse_challenge_timestamp`]).
pub fn parse_time_of_day(text: &str) -> Result<i64, TimeError> {
    parse_challenge_timestamp(&format!("1970-01-01 {text}"))
}

/// Seconds after midnight -> `hh:mm:ss`.
pub fn format_time_of_day(seconds: i64) -> String {
    let secs = seconds.rem_euclid(86_400);
    format!("{:02}:{:02}:{:02}", secs / 3600, secs / 60 % 60, secs % 60)
}

/// Unix seconds -> `YYYY-MM-DD` and `hh:mm:ss` (UTC), the challenge's date and time fields.
pub fn date_and_time_of_day(unix: i64) -> (String, String) {
    (Date::of_unix(unix).to_string(), format_time_of_day(unix))
}

/// Unix seconds -> `YYYY-MM-DDThh:mm:ssZ` (RFC 3339, UTC).
pub fn format_rfc3339(unix: i64) -> String {
    let (date, time) = date_and_time_of_day(unix);
    format!("{date}T{time}Z")
}

/// `YYYY-MM-DDThh:mm:ss[.frac](Z|±hh:mm)` -> Unix seconds (the fraction dropped).
pub fn parse_rfc3339(text: &str) -> Result<i64, TimeError> {
    let malformed = || TimeError::Malformed {
        text: text.to_owned(),
        form: Form::Rfc3339,
    };
    let (local, mut rest) = date_time(text, Form::Rfc3339)?;
    if let Some(frac) = rest.strip_prefix('.') {
        let digits = frac.bytes().take_while(u8::is_ascii_digit).count();
        if digits == 0 {
            return Err(malformed());
        }
        rest = &frac[digits..];
    }
    let offset_s = match rest {
        "Z" | "z" => 0,
        _ => parse_offset(rest).ok_or_else(malformed)?,
    };
    Ok(local - offset_s)
}

/// `YYYY-MM-DD`, a day of the calendar -> Unix seconds of its midnight (UTC): the date
/// part both timestamp forms share, for the API's and the challenge's bare dates.
pub fn parse_date(text: &str) -> Result<i64, TimeError> {
    parse_challenge_timestamp(&format!("{text} 00:00:00"))
}

/// The challenge's `YYYY-MM-DD hh:mm:ss` (UTC, nothing after the seconds) -> Unix seconds.
pub fn parse_challenge_timestamp(text: &str) -> Result<i64, TimeError> {
    match date_time(text, Form::Challenge)? {
        (seconds, "") => Ok(seconds),
        _ => Err(TimeError::Malformed {
            text: text.to_owned(),
            form: Form::Challenge,
        }),
    }
}

/// The part both forms share: `YYYY-MM-DD`, a separator (`T`, `t` or a space), `hh:mm:ss`,
/// as Unix seconds read as UTC, and the text after the seconds.
fn date_time(text: &str, form: Form) -> Result<(i64, &str), TimeError> {
    let malformed = || TimeError::Malformed {
        text: text.to_owned(),
        form,
    };
    let b = text.as_bytes();
    if b.len() < 19
        || b[4] != b'-'
        || b[7] != b'-'
        || !matches!(b[10], b'T' | b't' | b' ')
        || b[13] != b':'
        || b[16] != b':'
    {
        return Err(malformed());
    }
    // Fixed-width unsigned digits only: `str::parse` alone would take `+7`.
    let num = |range: std::ops::Range<usize>| -> Result<i64, TimeError> {
        let part = b.get(range).ok_or_else(malformed)?;
        if !part.iter().all(u8::is_ascii_digit) {
            return Err(malformed());
        }
        Ok(part
            .iter()
            .fold(0, |acc, digit| acc * 10 + i64::from(digit - b'0')))
    };
    let (year, month, day) = (num(0..4)?, num(5..7)?, num(8..10)?);
    let (hour, minute, second) = (num(11..13)?, num(14..16)?, num(17..19)?);
    if !is_valid_date(year, month, day) {
        return Err(TimeError::NoSuchDate {
            text: text.to_owned(),
            year,
            month,
            day,
        });
    }
    // Second 60 is a leap second (RFC 3339 allows it); it reads as the next minute's first.
    if hour > 23 || minute > 59 || second > 60 {
        return Err(TimeError::NoSuchTime {
            text: text.to_owned(),
            hour,
            minute,
            second,
        });
    }
    let seconds = days_from_civil(year, month, day) * 86_400 + hour * 3600 + minute * 60 + second;
    // Bytes 0..19 are ASCII (checked above), so 19 is a character boundary.
    Ok((seconds, text.get(19..).unwrap_or_default()))
}

/// `±hh:mm` -> seconds east of UTC.
fn parse_offset(text: &str) -> Option<i64> {
    let b = text.as_bytes();
    if b.len() != 6 || b[3] != b':' || !b[1..3].iter().chain(&b[4..6]).all(u8::is_ascii_digit) {
        return None;
    }
    let sign = match b[0] {
        b'+' => 1,
        b'-' => -1,
        _ => return None,
    };
    let hours: i64 = text.get(1..3)?.parse().ok()?;
    let minutes: i64 = text.get(4..6)?.parse().ok()?;
    (hours <= 23 && minutes <= 59).then_some(sign * (hours * 3600 + minutes * 60))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_date_reads_writes_and_orders_as_the_calendar() {
        let date = Date::parse("2018-07-27").unwrap();
        assert_eq!(date.to_string(), "2018-07-27");
        assert_eq!(date.midnight_unix(), parse_date("2018-07-27").unwrap());
        assert_eq!(Date::of_unix(date.midnight_unix() + 86_399), date);
        assert!(Date::parse("2018-07-26").unwrap() < date);
        assert!(date < Date::parse("2019-01-01").unwrap());
        assert_eq!(Date::parse("1969-12-31").unwrap().to_string(), "1969-12-31");
        assert!(Date::parse("2018-02-30").is_err());
        assert!(Date::parse("day00001").is_err());
        let json = serde_json::to_string(&date).unwrap();
        assert_eq!(json, "\"2018-07-27\"");
        assert_eq!(serde_json::from_str::<Date>(&json).unwrap(), date);
        assert!(serde_json::from_str::<Date>("\"2019-02-29\"").is_err());
    }

    #[test]
    fn a_time_of_day_reads_and_writes_as_hh_mm_ss() {
        assert_eq!(parse_time_of_day("15:42:12"), Ok(15 * 3600 + 42 * 60 + 12));
        assert_eq!(format_time_of_day(15 * 3600 + 42 * 60 + 12), "15:42:12");
        assert!(parse_time_of_day("24:00:01").is_err());
        assert!(parse_time_of_day("15:42").is_err());
    }

    #[test]
    fn bare_dates_are_days_of_the_calendar() {
        assert_eq!(parse_date("1970-01-02"), Ok(86_400));
        assert!(matches!(
            parse_date("2018-02-30"),
            Err(TimeError::NoSuchDate { .. })
        ));
        for bad in ["2018-7-01", "2018-07-011", "2018-07-01 ", ""] {
            assert!(
                matches!(parse_date(bad), Err(TimeError::Malformed { .. })),
                "{bad:?}"
            );
        }
    }

    #[test]
    fn rfc3339_with_offsets_and_fractions() {
        assert_eq!(parse_rfc3339("1970-01-01T00:00:00Z"), Ok(0));
        assert_eq!(parse_rfc3339("2018-07-27T15:42:12Z"), Ok(1_532_706_132));
        assert_eq!(parse_rfc3339("2018-07-27t15:42:12z"), Ok(1_532_706_132));
        assert_eq!(parse_rfc3339("2018-07-27 15:42:12Z"), Ok(1_532_706_132));
        assert_eq!(
            parse_rfc3339("2018-07-27T17:42:12.250+02:00"),
            Ok(1_532_706_132)
        );
        assert_eq!(
            parse_rfc3339("2018-07-27T10:12:12.999999-05:30"),
            Ok(1_532_706_132)
        );
        assert_eq!(parse_rfc3339("2000-02-29T00:00:00-00:30"), Ok(951_784_200));
        // The fraction is dropped: floor, also before 1970.
        assert_eq!(parse_rfc3339("1969-12-31T23:59:59.5Z"), Ok(-1));
    }

    #[test]
    fn the_challenge_form_reads_the_same_instants() {
        assert_eq!(parse_challenge_timestamp("1970-01-01 00:00:00"), Ok(0));
        assert_eq!(
            parse_challenge_timestamp("2018-07-27 15:42:12"),
            Ok(1_532_706_132)
        );
        assert_eq!(
            parse_challenge_timestamp("2018-07-27T15:42:12"),
            parse_rfc3339("2018-07-27T15:42:12Z")
        );
        // No offset or fraction: the challenge's times are UTC to the second.
        for text in [
            "2018-07-27 15:42:12Z",
            "2018-07-27 15:42:12.5",
            "2018-07-27 15:42",
            " 2018-07-27 15:42:12",
            "2018-7-27 15:42:12",
            "+018-07-27 15:42:12",
        ] {
            assert!(
                matches!(
                    parse_challenge_timestamp(text),
                    Err(TimeError::Malformed { .. })
                ),
                "{text}"
            );
        }
    }

    #[test]
    fn impossible_dates_are_refused_by_both_forms() {
        for (date, valid) in [
            ("2018-02-31", false),
            ("2018-02-29", false),
            ("2019-02-29", false),
            ("1900-02-29", false),
            ("2018-04-31", false),
            ("2018-13-01", false),
            ("2018-00-10", false),
            ("2018-01-00", false),
            ("2020-02-29", true),
            ("2000-02-29", true),
            ("2018-12-31", true),
        ] {
            let rfc = parse_rfc3339(&format!("{date}T00:00:00Z"));
            let challenge = parse_challenge_timestamp(&format!("{date} 00:00:00"));
            assert_eq!(rfc.is_ok(), valid, "{date}: {rfc:?}");
            assert_eq!(challenge.clone().ok(), rfc.clone().ok(), "{date}");
            if !valid {
                for refused in [rfc, challenge] {
                    assert!(
                        matches!(refused, Err(TimeError::NoSuchDate { .. })),
                        "{date}: {refused:?}"
                    );
                }
            }
        }
        let err = parse_challenge_timestamp("2018-02-31 12:00:00").unwrap_err();
        assert_eq!(
            err.to_string(),
            "`2018-02-31 12:00:00`: there is no date 2018-02-31"
        );
        assert_eq!(
            parse_challenge_timestamp("2020-02-29 00:00:00"),
            Ok(days_from_civil(2020, 2, 29) * 86_400)
        );
    }

    #[test]
    fn malformed_times_and_offsets_are_refused() {
        for text in [
            "",
            "2018-07-27",
            "2018-07-27T15:42:12",
            "2018-07-27T15:42:12+2",
            "2018-07-27T15:42:12+02:0a",
            "2018-07-27T15:42:12+24:00",
            "2018-07-27T15:42:12.Z",
            "20x8-07-27T15:42:12Z",
            "2018-07-27X15:42:12Z",
            "2018-07-27T15:42:1éZ",
        ] {
            assert!(parse_rfc3339(text).is_err(), "{text}");
        }
        for text in [
            "2018-07-27T24:00:00Z",
            "2018-07-27T15:60:00Z",
            "2018-07-27T15:42:61Z",
        ] {
            assert!(
                matches!(parse_rfc3339(text), Err(TimeError::NoSuchTime { .. })),
                "{text}"
            );
        }
        // A leap second is a time of day.
        assert_eq!(
            parse_rfc3339("2016-12-31T23:59:60Z"),
            parse_rfc3339("2017-01-01T00:00:00Z")
        );
        assert_eq!(
            parse_rfc3339("soon").unwrap_err().to_string(),
            "`soon` is not an RFC 3339 timestamp (e.g. 2018-07-27T15:42:12Z)"
        );
    }

    #[test]
    fn days_and_dates_round_trip() {
        for days in [-719_468, -1, 0, 11_016, 17_740, 2_932_896] {
            let (y, m, d) = civil_from_days(days);
            assert!(is_valid_date(y, m, d), "{days}");
            assert_eq!(days_from_civil(y, m, d), days);
        }
        assert_eq!(civil_from_days(11_016), (2000, 2, 29));
        assert_eq!(days_in_month(2100, 2), 28);
        assert_eq!(days_in_month(2400, 2), 29);
    }

    #[test]
    fn formatting_round_trips_through_the_parsers() {
        for text in [
            "2018-07-27T15:42:12Z",
            "1969-12-31T23:59:59Z",
            "2024-02-29T00:00:00Z",
        ] {
            let unix = parse_rfc3339(text).unwrap();
            assert_eq!(format_rfc3339(unix), text);
            let (date, time) = date_and_time_of_day(unix);
            assert_eq!(
                parse_challenge_timestamp(&format!("{date} {time}")),
                Ok(unix)
            );
        }
    }
}
