//! The shape of `openapi.yaml` that client generators need (scripts/ci/clients.sh runs two of
//! them): every JSON body of an operation is a named schema; every object with properties,
//! and every enum, is a component of its own (a generator names an inline one after where it
//! sits: `RouteRequestOptionsType0`); and "may be null" is a `oneOf` with `{type: "null"}`
//! beside a reference, never a type list with `object` or an enum with `null` in it.

use crate::spec::document;
use serde_json::Value;

#[test]
fn bodies_and_the_objects_in_them_are_named_schemas() {
    let doc = document();
    let mut problems = Vec::new();
    for (path, item) in doc["paths"].as_object().unwrap() {
        for (method, operation) in item.as_object().unwrap() {
            let at = format!("{method} {path}");
            named_json_body(
                &operation["requestBody"],
                &format!("{at} request"),
                &mut problems,
            );
            for (status, response) in operation["responses"].as_object().unwrap() {
                named_json_body(response, &format!("{at} {status}"), &mut problems);
            }
        }
    }
    for (name, response) in doc["components"]["responses"].as_object().unwrap() {
        named_json_body(response, &format!("responses/{name}"), &mut problems);
    }
    for (name, schema) in doc["components"]["schemas"].as_object().unwrap() {
        inline_shapes(schema, &format!("schemas/{name}"), true, &mut problems);
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

/// A request body or response whose JSON content is not a `$ref` to a schema.
fn named_json_body(body: &Value, at: &str, problems: &mut Vec<String>) {
    let Some(content) = body["content"].as_object() else {
        return;
    };
    for (media, entry) in content {
        let json = media == "application/json" || media.ends_with("+json");
        if json && entry["schema"]["$ref"].as_str().is_none() {
            problems.push(format!("{at} ({media}): the body is not a named schema"));
        }
    }
}

/// Objects with properties and enums below a component's top level, and nullable type lists
/// of objects or enums, anywhere in `schema`.
fn inline_shapes(schema: &Value, at: &str, top: bool, problems: &mut Vec<String>) {
    let Some(map) = schema.as_object() else {
        return;
    };
    let types: Vec<&str> = match map.get("type") {
        Some(Value::String(t)) => vec![t.as_str()],
        Some(Value::Array(ts)) => ts.iter().filter_map(Value::as_str).collect(),
        _ => Vec::new(),
    };
    if types.contains(&"null") && (types.contains(&"object") || map.contains_key("enum")) {
        problems.push(format!(
            "{at}: a nullable type list of an object or an enum"
        ));
    }
    // A subschema with properties but no type (`Station`'s `if`/`then`) is a rule on its
    // object, not an object of its own.
    let record = types.contains(&"object") && map.contains_key("properties");
    if !top && (record || map.contains_key("enum")) {
        problems.push(format!("{at}: an inline object or enum, not a component"));
    }
    for (keyword, value) in map {
        match keyword.as_str() {
            "properties" => {
                for (name, property) in value.as_object().into_iter().flatten() {
                    inline_shapes(property, &format!("{at}.{name}"), false, problems);
                }
            }
            "oneOf" | "anyOf" | "allOf" => {
                for (i, alternative) in value.as_array().into_iter().flatten().enumerate() {
                    inline_shapes(alternative, &format!("{at}/{keyword}/{i}"), false, problems);
                }
            }
            "items" | "additionalProperties" | "if" | "then" | "else" | "not" => {
                inline_shapes(value, &format!("{at}/{keyword}"), false, problems);
            }
            _ => {}
        }
    }
}

/// The checks above can say no.
#[test]
fn the_shape_check_finds_an_inline_nullable_object() {
    let schema: Value = serde_json::json!({
        "type": "object",
        "properties": {
            "options": {"type": ["object", "null"], "properties": {"seed": {"type": "integer"}}},
            "label": {"type": ["string", "null"], "enum": ["High", null]}
        }
    });
    let mut problems = Vec::new();
    inline_shapes(&schema, "schemas/Example", true, &mut problems);
    assert_eq!(problems.len(), 4, "{problems:#?}");
    let mut body = Vec::new();
    named_json_body(
        &serde_json::json!({"content": {"application/json": {"schema": {"type": "object"}}}}),
        "POST /x 200",
        &mut body,
    );
    assert_eq!(body.len(), 1);
}
