//! `GET /history`'s `cursor`: the last listed route's place (date, route id) as one opaque
//! query value. Its content is not part of the API (openapi.yaml says so), which leaves it
//! free to change again; the version prefix makes a cursor of another format (a bare
//! route id, as before openapi 0.5) a 422 instead of a silently wrong page.

use crate::domain::time::parse_date;
use crate::service::store::HistoryKey;

/// The format's name: `n1` for "newest first, version 1".
const PREFIX: &str = "n1";

/// `n1.<date or nothing>.<route id in lowercase hex>`: the id in hex, since a route id may
/// hold any character (a `.` or `&` included) and the cursor travels in a query string.
pub fn encode(key: &HistoryKey) -> String {
    let hex: String = key.route_id.bytes().map(|b| format!("{b:02x}")).collect();
    format!("{PREFIX}.{}.{hex}", key.date.as_deref().unwrap_or_default())
}

/// The key a cursor of [`encode`] names, or why this text is none.
pub fn decode(cursor: &str) -> Result<HistoryKey, String> {
    let not_ours = || {
        format!(
            "`{}` is not a next_cursor of GET /history (pass next_cursor as it is; \
             cursors of openapi versions before 0.5 were route ids and are no longer read)",
            cursor.escape_debug()
        )
    };
    let mut parts = cursor.splitn(3, '.');
    let (Some(PREFIX), Some(date), Some(hex)) = (parts.next(), parts.next(), parts.next()) else {
        return Err(not_ours());
    };
    let date = match date {
        "" => None,
        text => {
            parse_date(text).map_err(|_| not_ours())?;
            Some(text.to_owned())
        }
    };
    let bytes = unhex(hex).ok_or_else(not_ours)?;
    let route_id = String::from_utf8(bytes).map_err(|_| not_ours())?;
    if route_id.is_empty() {
        return Err(not_ours());
    }
    Ok(HistoryKey { date, route_id })
}

/// Lowercase hex, two digits a byte (what [`encode`] writes, and nothing else).
fn unhex(text: &str) -> Option<Vec<u8>> {
    let digit = |c: u8| match c {
        b'0'..=b'9' => Some(c - b'0'),
        b'a'..=b'f' => Some(c - b'a' + 10),
        _ => None,
    };
    let bytes = text.as_bytes();
    if bytes.len() % 2 != 0 {
        return None;
    }
    bytes
        .chunks(2)
        .map(|pair| Some((digit(pair[0])? << 4) | digit(pair[1])?))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key(date: Option<&str>, route_id: &str) -> HistoryKey {
        HistoryKey {
            date: date.map(str::to_owned),
            route_id: route_id.to_owned(),
        }
    }

    #[test]
    fn a_cursor_reads_back_as_its_key() {
        for k in [
            key(Some("2018-07-27"), "RouteID_00143bdd"),
            key(None, "R1"),
            key(Some("2026-12-25"), "a.b&c=d é\u{1F69A}"),
        ] {
            let text = encode(&k);
            assert!(text.is_ascii() && !text.contains('&'), "{text}");
            assert_eq!(decode(&text), Ok(k));
        }
        assert_eq!(encode(&key(None, "R1")), "n1..5231");
    }

    #[test]
    fn old_and_bad_cursors_are_refused() {
        for bad in [
            "RouteID_00143bdd",
            "n1",
            "n1.2018-07-27",
            "n1.2018-07-27.",
            "n1.2018-02-30.5231",
            "n1.yesterday.5231",
            "n1..523",
            "n1..52G1",
            "n1..5A31",
            "n1..ff",
            "n2..5231",
        ] {
            let err = decode(bad).expect_err(bad);
            assert!(err.contains("not a next_cursor"), "{err}");
        }
    }
}
