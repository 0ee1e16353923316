//! `openapi.yaml` as the judge of real responses: the operation's response schema for a
//! status and content type, its `#/components/...` references inlined, validated as JSON
//! Schema 2020-12 (the dialect of OpenAPI 3.1) with formats checked.

use serde_json::Value;
use std::collections::HashMap;
use std::sync::{Arc, Mutex, OnceLock};

/// The parsed spec (the file the server serves).
pub fn document() -> &'static Value {
    static DOC: OnceLock<Value> = OnceLock::new();
    DOC.get_or_init(|| {
        serde_yaml_ng::from_str(include_str!("../../openapi.yaml")).expect("openapi.yaml parses")
    })
}

/// The spec's path template that `path` (query string ignored) is an instance of.
pub fn template(path: &str) -> Option<&'static str> {
    let path = path.split('?').next().unwrap_or(path);
    let wanted: Vec<&str> = path.split('/').collect();
    document()["paths"].as_object()?.keys().find_map(|t| {
        let parts: Vec<&str> = t.split('/').collect();
        let fits = parts.len() == wanted.len()
            && parts
                .iter()
                .zip(&wanted)
                .all(|(p, w)| p == w || (p.starts_with('{') && p.ends_with('}') && !w.is_empty()));
        fits.then_some(t.as_str())
    })
}

/// Whether the spec has `method` on the path template.
pub fn has_operation(method: &str, template: &str) -> bool {
    document()["paths"][template][method.to_ascii_lowercase()].is_object()
}

/// Checks `body` against the schema the spec gives `method template` for `status` and
/// `content_type` (parameters such as `charset` ignored): the error list, or nothing.
pub fn check(
    method: &str,
    template: &str,
    status: u16,
    content_type: &str,
    body: &Value,
) -> Result<(), String> {
    let media = content_type.split(';').next().unwrap_or("").trim();
    let key = format!("{method} {template} {status} {media}");
    let validator = validator(&key, || response_schema(method, template, status, media))?;
    errors(&validator, body)
}

/// Checks `body` against `#/components/schemas/{name}`.
pub fn check_component(name: &str, body: &Value) -> Result<(), String> {
    let validator = validator(name, || {
        let schema = &document()["components"]["schemas"][name];
        (!schema.is_null())
            .then(|| inline(schema, 0))
            .ok_or_else(|| format!("no schema {name}"))
    })?;
    errors(&validator, body)
}

fn errors(validator: &jsonschema::Validator, body: &Value) -> Result<(), String> {
    let errors: Vec<String> = validator
        .iter_errors(body)
        .map(|e| format!("at `{}`: {e}", e.instance_path()))
        .collect();
    if errors.is_empty() {
        Ok(())
    } else {
        Err(errors.join("\n"))
    }
}

/// Compiled validators by key: the suite checks the same few schemas many times.
fn validator(
    key: &str,
    schema: impl FnOnce() -> Result<Value, String>,
) -> Result<Arc<jsonschema::Validator>, String> {
    static CACHE: OnceLock<Mutex<HashMap<String, Arc<jsonschema::Validator>>>> = OnceLock::new();
    let cache = CACHE.get_or_init(Default::default);
    if let Some(v) = cache.lock().unwrap().get(key) {
        return Ok(v.clone());
    }
    let schema = schema()?;
    let compiled = jsonschema::draft202012::options()
        .should_validate_formats(true)
        .build(&schema)
        .map_err(|e| format!("{key}: the spec's schema does not compile: {e}"))?;
    let compiled = Arc::new(compiled);
    cache
        .lock()
        .unwrap()
        .insert(key.to_owned(), compiled.clone());
    Ok(compiled)
}

fn response_schema(
    method: &str,
    template: &str,
    status: u16,
    media: &str,
) -> Result<Value, String> {
    let operation = &document()["paths"][template][method.to_ascii_lowercase()];
    if !operation.is_object() {
        return Err(format!("the spec has no operation {method} {template}"));
    }
    let response = operation["responses"]
        .get(status.to_string())
        .or_else(|| operation["responses"].get("default"))
        .map(|r| inline(r, 0))
        .ok_or_else(|| format!("{method} {template} does not declare status {status}"))?;
    let schema = &response["content"][media]["schema"];
    if schema.is_null() {
        return Err(format!(
            "{method} {template} {status} declares no `{media}` body (it has {})",
            response["content"]
        ));
    }
    Ok(schema.clone())
}

/// `value` with every `{"$ref": "#/..."}` replaced by what it points at (the spec has no
/// recursive schemas; the depth bound turns a cycle into a failure, not a hang).
fn inline(value: &Value, depth: usize) -> Value {
    assert!(depth < 64, "$ref nesting too deep (a cycle?)");
    match value {
        Value::Object(map) => {
            if let Some(Value::String(target)) = map.get("$ref") {
                let pointer = target
                    .strip_prefix('#')
                    .unwrap_or_else(|| panic!("only local refs are used: {target}"));
                let found = document()
                    .pointer(pointer)
                    .unwrap_or_else(|| panic!("dangling $ref {target}"));
                return inline(found, depth + 1);
            }
            Value::Object(
                map.iter()
                    .map(|(k, v)| (k.clone(), inline(v, depth + 1)))
                    .collect(),
            )
        }
        Value::Array(items) => Value::Array(items.iter().map(|v| inline(v, depth + 1)).collect()),
        other => other.clone(),
    }
}

/// The checker itself: it must be able to say no.
#[test]
fn the_checker_rejects_bodies_the_spec_does_not_allow() {
    let route = serde_json::json!({
        "sequence": ["ST", "A"], "zone_sequence": [], "total_travel_time_s": 1.5,
        "transitions": {"same": 0, "next": 0, "next2": 0, "prev": 0, "prev2": 0, "far": 0},
        "method": "sop", "model_version": 1, "solve_ms": 0.1, "warnings": [],
        "schedule": [
            {"id": "ST", "arrival_s": 0.0, "wait_s": 0.0, "departure_s": 0.0, "late_s": 0.0},
            {"id": "A", "arrival_s": 0.7, "wait_s": 0.0, "departure_s": 0.7, "late_s": 0.0},
            {"id": "ST", "arrival_s": 1.5, "wait_s": 0.0, "departure_s": 1.5, "late_s": 0.0}
        ],
        "duration_s": 1.5, "late_stops": 0, "total_late_s": 0.0, "travel_time_source": "osrm"
    });
    assert_eq!(
        check("POST", "/route", 200, "application/json", &route),
        Ok(())
    );
    let mut broken = route.clone();
    broken["total_travel_time_s"] = Value::Null;
    assert!(check("POST", "/route", 200, "application/json", &broken).is_err());
    let mut unsourced = route.clone();
    unsourced["travel_time_source"] = "valhalla".into();
    assert!(check("POST", "/route", 200, "application/json", &unsourced).is_err());
    // A road path is a GeoJSON LineString of [lon, lat] pairs, two at least.
    let mut drawn = route.clone();
    drawn["geometry"] = serde_json::json!({"type": "LineString", "coordinates": [[-118.25, 34.05], [-118.2, 34.0]]});
    assert_eq!(
        check("POST", "/route", 200, "application/json", &drawn),
        Ok(())
    );
    for bad in [
        serde_json::json!({"type": "Point", "coordinates": [[-118.25, 34.05], [-118.2, 34.0]]}),
        serde_json::json!({"type": "LineString", "coordinates": [[-118.25, 34.05]]}),
        serde_json::json!({"type": "LineString", "coordinates": [[-118.25], [-118.2, 34.0]]}),
        serde_json::json!(null),
    ] {
        drawn["geometry"] = bad;
        assert!(check("POST", "/route", 200, "application/json", &drawn).is_err());
    }
    let mut unscheduled = route.clone();
    unscheduled.as_object_mut().unwrap().remove("schedule");
    assert!(check("POST", "/route", 200, "application/json", &unscheduled).is_err());
    assert!(check("POST", "/route", 201, "application/json", &route).is_err());
    assert!(check("POST", "/route", 200, "text/html", &route).is_err());
    let bad_date = serde_json::json!({"version": 1, "created_at": "yesterday"});
    assert!(
        check_component("Model", &bad_date).is_err(),
        "formats are checked"
    );
    assert_eq!(
        template("/models/7/activate"),
        Some("/models/{version}/activate")
    );
    assert_eq!(template("/models//activate"), None);
}
