//! The web page at `/` and its files: served from the binary, with the page's security
//! headers; the tile origin in the policy only when `--map-tiles` is set.

use crate::helpers::{spawn_with, test_config, Backend, TestDb, TestEngine};
use std::sync::Arc;

fn assert_page_headers(r: &crate::helpers::Response) {
    assert_eq!(r.header("x-content-type-options"), Some("nosniff"));
    assert_eq!(r.header("referrer-policy"), Some("no-referrer"));
    assert_eq!(r.header("x-frame-options"), Some("DENY"));
    let csp = r.header("content-security-policy").unwrap_or("");
    for directive in [
        "default-src 'none'",
        "script-src 'self'",
        "connect-src 'self'",
        "frame-ancestors 'none'",
    ] {
        assert!(csp.contains(directive), "{directive} missing from {csp}");
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_page_and_its_files_are_served_with_their_headers() {
    let db = TestDb::new(Backend::Sqlite).await;
    let app = spawn_with(test_config(&db.url), Arc::new(TestEngine::default())).await;
    let page = app.get("/").await;
    assert_eq!(page.status, 200);
    assert_eq!(
        page.header("content-type"),
        Some("text/html; charset=utf-8")
    );
    assert_page_headers(&page);
    let html = page.text();
    assert!(html.contains(r#"<meta name="routelore-map-tiles" content="">"#));
    // No engine: the page is told not to ask for road paths.
    assert!(html.contains(r#"<meta name="routelore-road-geometry" content="">"#));
    assert!(page
        .header("content-security-policy")
        .unwrap()
        .contains("img-src 'self' data:;"));
    for (asset, content_type) in [
        ("app.js", "text/javascript; charset=utf-8"),
        ("leaflet.js", "text/javascript; charset=utf-8"),
        ("app.css", "text/css; charset=utf-8"),
        ("leaflet.css", "text/css; charset=utf-8"),
        ("leaflet-LICENSE.txt", "text/plain; charset=utf-8"),
    ] {
        let r = app.get(&format!("/ui/{asset}")).await;
        assert_eq!(r.status, 200, "{asset}");
        assert_eq!(r.header("content-type"), Some(content_type), "{asset}");
        assert_page_headers(&r);
        assert!(
            html.contains(&format!("/ui/{asset}")),
            "{asset} is not linked"
        );
    }
    assert!(app
        .get("/ui/leaflet.js")
        .await
        .text()
        .contains("Leaflet 1.9.4"));
    app.get("/ui/nothing.js").await.assert_problem(404, None);
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn map_tiles_add_their_origin_and_template() {
    let db = TestDb::new(Backend::Sqlite).await;
    let mut config = test_config(&db.url);
    config.map_tiles = Some(
        "https://{s}.tiles.example/{z}/{x}/{y}.png?a=1&b=2"
            .parse()
            .unwrap(),
    );
    let app = spawn_with(config, Arc::new(TestEngine::default())).await;
    let page = app.get("/").await;
    let csp = page.header("content-security-policy").unwrap();
    assert!(
        csp.contains("img-src 'self' data: https://*.tiles.example;"),
        "{csp}"
    );
    assert!(csp.contains("connect-src 'self';"), "{csp}");
    assert!(page
        .text()
        .contains(r#"content="https://{s}.tiles.example/{z}/{x}/{y}.png?a=1&amp;b=2""#));
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn with_an_engine_the_page_is_told_it_can_ask_for_road_paths() {
    let db = TestDb::new(Backend::Sqlite).await;
    let mut config = test_config(&db.url);
    // Named, not asked: the page is served whether the engine answers or not.
    config.osrm = Some(routelore::service::travel::OsrmConfig::new(
        "http://127.0.0.1:9",
    ));
    let app = spawn_with(config, Arc::new(TestEngine::default())).await;
    let html = app.get("/").await.text();
    assert!(
        html.contains(r#"<meta name="routelore-road-geometry" content="osrm">"#),
        "{html}"
    );
    app.stop().await;
}
