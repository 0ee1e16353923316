//! `serve --demo`: an empty database gets a synthetic station, a trained and active model,
//! and routes the README's example request; a non-empty one is served as is.

use crate::backend_tests;
use crate::helpers::{spawn_with, test_config, Backend, TestDb};
use routelore::service::default_engine;
use serde_json::Value;

backend_tests!(demo_trains_on_an_empty_database_and_routes_the_example);

fn example_request() -> Value {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/demo-route-request.json");
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

async fn demo_trains_on_an_empty_database_and_routes_the_example(backend: Backend) {
    let db = TestDb::new(backend).await;
    let mut config = test_config(&db.url);
    config.demo = true;
    let app = spawn_with(config.clone(), default_engine()).await;
    assert_eq!(app.get("/readyz").await.status, 200);
    let models = app.get("/models").await.assert_matches_spec();
    let version = models["serving_version"]
        .as_i64()
        .expect("a model is served");
    assert_eq!(models["active_version"], version, "{models}");
    let stats = app.get("/history/stats").await.assert_matches_spec();
    assert_eq!(stats["stations"][0]["station_code"], "DSY1", "{stats}");

    let request = example_request();
    let r = app.post_json("/route", &request).await;
    assert_eq!(r.status, 200, "{}", r.text());
    let plan = r.assert_matches_spec();
    let stops = request["stops"].as_array().unwrap().len();
    assert_eq!(plan["sequence"].as_array().unwrap().len(), stops + 1);
    assert_eq!(plan["model_version"], version);
    assert!(
        !plan["warnings"].to_string().contains("not in the model"),
        "the demo model knows the station: {plan}"
    );
    app.stop().await;

    // Demo mode on a database with history and a model changes nothing.
    let again = spawn_with(config, default_engine()).await;
    let models = again.get("/models").await.json();
    assert_eq!(models["models"].as_array().unwrap().len(), 1, "{models}");
    assert_eq!(models["serving_version"], version);
    again.stop().await;
}
