use crate::backend_tests;
use crate::helpers::{spawn_app, Backend, TestDb};
use routelore::service::store::NewModel;

backend_tests!(models_list_show_and_activate);

fn model(n: i64) -> NewModel {
    NewModel {
        format_version: 1,
        job_id: None,
        metadata: format!(r#"{{"n":{n}}}"#),
        metrics: r#"{"holdout_score":0.05}"#.into(),
        artifact: crate::helpers::counts_model_json(),
    }
}

async fn models_list_show_and_activate(backend: Backend) {
    let db = TestDb::new(backend).await;
    let app = spawn_app(&db).await;
    let v1 = app.store.insert_model(&model(1), false).await.unwrap();
    let v2 = app.store.insert_model(&model(2), false).await.unwrap();
    let list = app.get("/models").await.assert_matches_spec();
    assert_eq!(list["models"].as_array().unwrap().len(), 2);
    assert_eq!(list["models"][0]["version"], v2, "newest first");
    assert_eq!(list["active_version"], serde_json::Value::Null);
    let shown = app
        .get(&format!("/models/{v1}"))
        .await
        .assert_matches_spec();
    assert_eq!(shown["metadata"]["n"], 1);
    assert!(shown.get("artifact").is_none(), "the artifact is not sent");

    let r = app
        .post_raw(&format!("/models/{v1}/activate"), "application/json", b"")
        .await;
    assert_eq!(r.status, 200, "{}", r.text());
    assert_eq!(r.assert_matches_spec()["serving"], true);
    let ready = app.get("/readyz").await;
    assert_eq!(ready.status, 200);
    assert_eq!(ready.assert_matches_spec()["ready"], true);
    // Roll forward, then back: always exactly one active.
    app.post_raw(&format!("/models/{v2}/activate"), "application/json", b"")
        .await;
    let list = app.get("/models").await.json();
    assert_eq!(list["active_version"], v2);
    assert_eq!(list["serving_version"], v2);
    let active: Vec<_> = list["models"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|m| m["active"] == true)
        .collect();
    assert_eq!(active.len(), 1);
    app.post_raw(&format!("/models/{v1}/activate"), "application/json", b"")
        .await;
    assert_eq!(app.get("/models").await.json()["active_version"], v1);
    app.post_raw("/models/999/activate", "application/json", b"")
        .await
        .assert_problem(404, None);

    // The active model is served again after a restart.
    app.stop().await;
    let app = spawn_app(&db).await;
    assert_eq!(app.get("/models").await.json()["serving_version"], v1);
    app.stop().await;
}

backend_tests!(concurrent_activations_all_succeed);

/// Activations racing each other (alternating between three models) all succeed, and one
/// model stays active: on PostgreSQL two interleaved activations used to break the unique
/// index `models_one_active` and answer 500.
async fn concurrent_activations_all_succeed(backend: Backend) {
    let db = TestDb::new(backend).await;
    let app = spawn_app(&db).await;
    let mut versions = Vec::new();
    for n in 1..=3 {
        versions.push(app.store.insert_model(&model(n), n == 1).await.unwrap());
    }
    let calls: Vec<_> = (0..40)
        .map(|i| {
            let (addr, version) = (app.addr, versions[i % versions.len()]);
            tokio::spawn(async move {
                crate::helpers::request(
                    addr,
                    "POST",
                    &format!("/models/{version}/activate"),
                    &[("content-type", "application/json")],
                    None,
                )
                .await
            })
        })
        .collect();
    for call in calls {
        let r = call.await.unwrap();
        assert_eq!(r.status, 200, "{}", r.text());
    }
    let models = app.store.list_models().await.unwrap();
    assert_eq!(models.iter().filter(|m| m.active).count(), 1, "{models:?}");
    let list = app.get("/models").await.assert_matches_spec();
    assert!(
        versions.iter().any(|v| list["active_version"] == *v),
        "{list}"
    );
    app.stop().await;
}
