//! `ApiJson<T>`: the JSON body extractor whose failures are problem documents naming the
//! field (`stops[3].lat`), instead of axum's plain-text rejections.

use super::error::ApiError;
use super::objects_only::ObjectsOnly;
use axum::body::Bytes;
use axum::extract::{FromRequest, Request};
use axum::http::header;
use serde::de::{DeserializeOwned, Error as _};
use serde::{Deserialize, Deserializer};
use serde_json::error::Category;
use serde_json::{Number, Value};
use std::time::Duration;

/// A JSON request body of type `T`, parsed with field paths in its errors.
#[derive(Debug)]
pub struct ApiJson<T>(pub T);

/// The configured body limit, put into request extensions so errors can quote it.
#[derive(Debug, Clone, Copy)]
pub struct BodyLimit(pub usize);

/// How long reading a request body may take (`--body-read-timeout-ms`), in request
/// extensions like [`BodyLimit`].
#[derive(Debug, Clone, Copy)]
pub struct BodyTimeout(pub Duration);

impl BodyTimeout {
    /// For a router built without the extension (none in the service; a safe bound anyway).
    const DEFAULT: Duration = Duration::from_secs(30);
}

impl<T: DeserializeOwned, S: Send + Sync> FromRequest<S> for ApiJson<T> {
    type Rejection = ApiError;

    async fn from_request(req: Request, _state: &S) -> Result<Self, Self::Rejection> {
        let bytes = JsonBody::check(req)?.read().await?;
        parse_json(&bytes).map(ApiJson)
    }
}

/// A JSON request whose headers passed [`JsonBody::check`] and whose body is still unread:
/// the two halves of [`ApiJson`], for a handler that must do something in between (take an
/// upload slot before any byte is read) or parse the bytes its own way.
#[derive(Debug)]
pub struct JsonBody {
    req: Request,
    limit: usize,
    timeout: Duration,
}

impl JsonBody {
    /// The checks that need no byte of the body: media type, encoding, declared length.
    pub fn check(req: Request) -> Result<Self, ApiError> {
        if !is_json(&req) {
            return Err(ApiError::UnsupportedMediaType);
        }
        if let Some(encoding) = content_encoding(&req) {
            return Err(ApiError::UnsupportedEncoding(encoding));
        }
        let limit = req.extensions().get::<BodyLimit>().map_or(0, |l| l.0);
        // A declared length over the limit is refused before a byte of the body is read:
        // otherwise the client's upload (up to the limit) is waited for and thrown away.
        if declared_length(&req).is_some_and(|length| length > limit as u64) {
            return Err(ApiError::PayloadTooLarge { limit });
        }
        let timeout = req
            .extensions()
            .get::<BodyTimeout>()
            .map_or(BodyTimeout::DEFAULT, |t| t.0);
        Ok(JsonBody {
            req,
            limit,
            timeout,
        })
    }

    /// The body's bytes, within the body limit and the body read timeout.
    pub async fn read(self) -> Result<Bytes, ApiError> {
        let JsonBody {
            req,
            limit,
            timeout,
        } = self;
        // A client that stops sending mid-body would otherwise hold the handler, and the
        // connection, for ever: the header and idle timeouts do not run during a request.
        let read = tokio::time::timeout(timeout, Bytes::from_request(req, &()))
            .await
            .map_err(|_| ApiError::BodyTimeout {
                seconds: timeout.as_secs_f64(),
            })?;
        read.map_err(|rejection| {
            if rejection.status() == axum::http::StatusCode::PAYLOAD_TOO_LARGE {
                ApiError::PayloadTooLarge { limit }
            } else {
                ApiError::MalformedJson {
                    field: None,
                    detail: rejection.body_text(),
                }
            }
        })
    }
}

/// A `Content-Encoding` other than `identity`, as sent.
fn content_encoding(req: &Request) -> Option<String> {
    let mut codings = Vec::new();
    for value in req.headers().get_all(header::CONTENT_ENCODING) {
        let text = String::from_utf8_lossy(value.as_bytes());
        codings.extend(text.split(',').map(|c| c.trim().to_owned()));
    }
    codings
        .into_iter()
        .find(|coding| !coding.is_empty() && !coding.eq_ignore_ascii_case("identity"))
}

/// The `Content-Length` the client declared, if it is a number (hyper has already refused
/// a malformed one).
fn declared_length(req: &Request) -> Option<u64> {
    req.headers()
        .get(header::CONTENT_LENGTH)?
        .to_str()
        .ok()?
        .trim()
        .parse()
        .ok()
}

fn is_json(req: &Request) -> bool {
    let Some(value) = req.headers().get(header::CONTENT_TYPE) else {
        return false;
    };
    let Ok(text) = value.to_str() else {
        return false;
    };
    let essence = text.split(';').next().unwrap_or("").trim();
    essence.eq_ignore_ascii_case("application/json")
        || (essence.starts_with("application/") && essence.ends_with("+json"))
}

/// Parses `bytes` as `T`; errors name the JSON path of the bad value.
pub fn parse_json<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, ApiError> {
    let mut de = serde_json::Deserializer::from_slice(bytes);
    let value = serde_path_to_error::deserialize(ObjectsOnly(&mut de)).map_err(path_error)?;
    de.end().map_err(|err| ApiError::MalformedJson {
        field: None,
        detail: strip_position(&err.to_string()),
    })?;
    Ok(value)
}

/// Deserializes one already-parsed JSON value (a batch entry) as `T`, with field paths.
pub fn from_value<T: DeserializeOwned>(value: serde_json::Value) -> Result<T, ApiError> {
    serde_path_to_error::deserialize(ObjectsOnly(value)).map_err(path_error)
}

fn path_error(err: serde_path_to_error::Error<serde_json::Error>) -> ApiError {
    let path = err.path().to_string();
    let inner = err.into_inner();
    let message = strip_position(&inner.to_string());
    match inner.classify() {
        Category::Data => {
            // serde_path_to_error's path already ends at an unknown field, but stops at
            // the parent of a missing one.
            let field = match missing_field(&message) {
                Some(name) => join_path(&path, name),
                None => path_or_body(&path),
            };
            ApiError::InvalidField {
                field,
                detail: message,
            }
        }
        Category::Syntax | Category::Eof | Category::Io => ApiError::MalformedJson {
            field: known_prefix(&path),
            detail: message,
        },
    }
}

/// The part of a syntax error's path that names real fields: serde_path_to_error writes
/// `?` for a key it never finished reading (truncated or broken JSON), which names no
/// field; `None` when nothing before it does either.
fn known_prefix(path: &str) -> Option<String> {
    let end = path.find('?').unwrap_or(path.len());
    let known = path[..end].trim_end_matches('.');
    (!known.is_empty() && known != ".").then(|| known.to_owned())
}

/// The field a "missing field `x`" message is about.
fn missing_field(message: &str) -> Option<&str> {
    message.strip_prefix("missing field `")?.split('`').next()
}

fn join_path(path: &str, name: &str) -> String {
    if path == "." {
        name.to_owned()
    } else {
        format!("{path}.{name}")
    }
}

fn path_or_body(path: &str) -> String {
    if path == "." {
        "body".to_owned()
    } else {
        path.to_owned()
    }
}

/// An optional `u64` written `3` or `3.0`: JSON Schema (and so `openapi.yaml`) counts a
/// whole number with a fraction part as an integer, so the server must take both.
pub fn whole_u64<'de, D: Deserializer<'de>>(de: D) -> Result<Option<u64>, D::Error> {
    let Some(number) = Option::<Number>::deserialize(de)? else {
        return Ok(None);
    };
    as_whole_u64(&number).map(Some).ok_or_else(|| {
        D::Error::custom(format!(
            "invalid value: {number}, expected a non-negative integer"
        ))
    })
}

fn as_whole_u64(number: &Number) -> Option<u64> {
    // 2^64 is exact as an f64; every whole f64 below it fits a u64.
    const TWO_POW_64: f64 = 18_446_744_073_709_551_616.0;
    number.as_u64().or_else(|| {
        let f = number.as_f64()?;
        (f.fract() == 0.0 && (0.0..TWO_POW_64).contains(&f)).then_some(f as u64)
    })
}

/// An optional enum written by name (`"activate": "always"`), read through its JSON value:
/// serde_json reports a value of the wrong kind for an enum (`"activate": 5`) as a syntax
/// error, a 400 for a well-formed body; read this way it is the field's 422.
pub fn named<'de, D: Deserializer<'de>, T: DeserializeOwned>(de: D) -> Result<Option<T>, D::Error> {
    match Option::<Value>::deserialize(de)? {
        None => Ok(None),
        Some(value) => T::deserialize(value).map(Some).map_err(D::Error::custom),
    }
}

/// An optional JSON value whose whole numbers written with a fraction part (`2.0`) become
/// integers, for values read later as typed options (`TrainRequest::params`).
pub fn whole_numbers<'de, D: Deserializer<'de>>(de: D) -> Result<Option<Value>, D::Error> {
    Ok(Option::<Value>::deserialize(de)?.map(integral))
}

fn integral(value: Value) -> Value {
    match value {
        Value::Number(n) if n.is_f64() => whole_value(&n).unwrap_or(Value::Number(n)),
        Value::Array(items) => Value::Array(items.into_iter().map(integral).collect()),
        Value::Object(map) => {
            Value::Object(map.into_iter().map(|(k, v)| (k, integral(v))).collect())
        }
        other => other,
    }
}

fn whole_value(number: &Number) -> Option<Value> {
    if let Some(u) = as_whole_u64(number) {
        return Some(u.into());
    }
    let f = number.as_f64()?;
    // -2^63 is exact as an f64; every whole f64 from it up to 0 fits an i64.
    let fits = (-9_223_372_036_854_775_808.0..0.0).contains(&f);
    (fits && f.fract() == 0.0).then_some(Value::from(f as i64))
}

/// serde_json appends " at line L column C"; the field path says more to a client.
fn strip_position(message: &str) -> String {
    match message.rfind(" at line ") {
        Some(at) => message[..at].to_owned(),
        None => message.to_owned(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;

    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Stop {
        id: String,
        lat: f64,
    }

    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Body {
        stops: Vec<Stop>,
    }

    #[test]
    fn truncated_json_names_only_the_fields_it_read() {
        for (json, field) in [
            (r#"{"sto"#, None),
            (r#"{"stops":[{"id":"A","la"#, Some("stops[0]")),
            (r#"{"stops":[{"id":"A","lat":"#, Some("stops[0].lat")),
            (r#"{"stops":[{"id":"A","lat":1}"#, Some("stops")),
        ] {
            let (status, got) = field_of(json);
            assert_eq!(status, 400, "{json}");
            assert!(
                !got.as_deref().unwrap_or("").contains('?'),
                "{json}: {got:?}"
            );
            if field.is_some() {
                assert_eq!(got.as_deref(), field, "{json}");
            }
        }
    }

    fn field_of(json: &str) -> (u16, Option<String>) {
        let err = parse_json::<Body>(json.as_bytes()).unwrap_err();
        let p = err.problem();
        (p.status, p.field)
    }

    #[test]
    fn wrong_type_names_the_indexed_path() {
        let json = r#"{"stops":[{"id":"A","lat":1},{"id":"B","lat":"x"}]}"#;
        assert_eq!(field_of(json), (422, Some("stops[1].lat".into())));
    }

    #[test]
    fn missing_and_unknown_fields_name_the_field() {
        assert_eq!(
            field_of(r#"{"stops":[{"id":"A"}]}"#),
            (422, Some("stops[0].lat".into()))
        );
        let (status, field) = field_of(r#"{"stops":[{"id":"A","lat":1,"colour":2}]}"#);
        assert_eq!(status, 422);
        assert_eq!(field.as_deref(), Some("stops[0].colour"));
        assert_eq!(field_of(r#"{}"#), (422, Some("stops".into())));
    }

    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Count {
        #[serde(default, deserialize_with = "whole_u64")]
        n: Option<u64>,
    }

    #[test]
    fn integers_may_be_written_as_whole_floats() {
        let n = |json: &str| parse_json::<Count>(json.as_bytes()).map(|c| c.n);
        assert_eq!(n(r#"{"n":3}"#).unwrap(), Some(3));
        assert_eq!(n(r#"{"n":3.0}"#).unwrap(), Some(3));
        assert_eq!(
            n(r#"{"n":1e19}"#).unwrap(),
            Some(10_000_000_000_000_000_000)
        );
        assert_eq!(n(r#"{"n":null}"#).unwrap(), None);
        assert_eq!(n(r#"{}"#).unwrap(), None);
        for bad in [
            r#"{"n":3.5}"#,
            r#"{"n":-1}"#,
            r#"{"n":2e19}"#,
            r#"{"n":"3"}"#,
        ] {
            assert_eq!(
                n(bad).unwrap_err().problem().field.as_deref(),
                Some("n"),
                "{bad}"
            );
        }
        let params = serde_json::json!({"a": 2.0, "b": [1.0, 1.5], "c": {"d": -4.0}, "e": 2e19});
        assert_eq!(
            integral(params),
            serde_json::json!({"a": 2, "b": [1, 1.5], "c": {"d": -4}, "e": 2e19})
        );
    }

    #[test]
    fn a_struct_is_not_read_from_an_array() {
        assert_eq!(field_of(r#"[[{"id":"A","lat":1}]]"#).0, 422);
        assert_eq!(
            field_of(r#"{"stops":[["A",1]]}"#),
            (422, Some("stops[0]".into()))
        );
    }

    #[derive(Debug, Deserialize)]
    #[serde(rename_all = "snake_case")]
    enum Mode {
        Fast,
    }

    #[derive(Debug, Deserialize)]
    #[allow(dead_code)]
    struct WithMode {
        #[serde(default, deserialize_with = "named")]
        mode: Option<Mode>,
    }

    #[test]
    fn a_value_of_the_wrong_kind_for_a_name_is_the_fields_fault() {
        let mode = |json: &str| parse_json::<WithMode>(json.as_bytes()).map(|w| w.mode);
        assert!(matches!(mode(r#"{"mode":"fast"}"#), Ok(Some(Mode::Fast))));
        assert!(matches!(mode(r#"{"mode":null}"#), Ok(None)));
        assert!(matches!(mode(r#"{}"#), Ok(None)));
        for json in [
            r#"{"mode":5}"#,
            r#"{"mode":true}"#,
            r#"{"mode":[1]}"#,
            r#"{"mode":"slow"}"#,
        ] {
            let p = mode(json).unwrap_err().problem();
            assert_eq!(
                (p.status, p.field.as_deref()),
                (422, Some("mode")),
                "{json}"
            );
        }
        assert_eq!(mode(r#"{"mode":}"#).unwrap_err().problem().status, 400);
    }

    #[test]
    fn syntax_errors_are_400() {
        assert_eq!(field_of(r#"{"stops":[{"id":"A","lat":1}"#).0, 400);
        assert_eq!(field_of("not json").0, 400);
        assert_eq!(field_of(r#"{"stops":[]} trailing"#).0, 400);
    }
}
