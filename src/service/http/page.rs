//! The web page at `/` and its files at `/ui/{asset}`: compiled into the binary (no build
//! step, nothing fetched from elsewhere), each response with the page's security headers.

use crate::service::error::ApiError;
use crate::service::map_tiles::MapTiles;
use crate::service::state::AppState;
use axum::extract::{Path, State};
use axum::http::{header, HeaderName, HeaderValue};
use axum::response::{IntoResponse, Response};

const INDEX_HTML: &str = include_str!("../../../web/index.html");
/// Where `index.html` takes the tile URL template (an attribute value, HTML-escaped).
const TILES_PLACEHOLDER: &str = "{{MAP_TILES}}";
/// Where it learns whether routes can have road paths (`osrm` with an engine, else empty),
/// so the page asks for `options.geometry` only where that can work.
const ROAD_GEOMETRY_PLACEHOLDER: &str = "{{ROAD_GEOMETRY}}";

/// (name under `/ui/`, content type, content).
const ASSETS: &[(&str, &str, &str)] = &[
    (
        "app.js",
        "text/javascript; charset=utf-8",
        include_str!("../../../web/app.js"),
    ),
    (
        "app.css",
        "text/css; charset=utf-8",
        include_str!("../../../web/app.css"),
    ),
    (
        "leaflet.js",
        "text/javascript; charset=utf-8",
        include_str!("../../../web/vendor/leaflet/leaflet.js"),
    ),
    (
        "leaflet.css",
        "text/css; charset=utf-8",
        include_str!("../../../web/vendor/leaflet/leaflet.css"),
    ),
    (
        "leaflet-LICENSE.txt",
        "text/plain; charset=utf-8",
        include_str!("../../../web/vendor/leaflet/LICENSE"),
    ),
];

pub async fn index(State(state): State<AppState>) -> Response {
    let tiles = state
        .config
        .map_tiles
        .as_ref()
        .map_or(String::new(), |t| html_escape(t.template()));
    let roads = if state.osrm.is_some() { "osrm" } else { "" };
    let html = INDEX_HTML
        .replace(TILES_PLACEHOLDER, &tiles)
        .replace(ROAD_GEOMETRY_PLACEHOLDER, roads);
    with_headers(&state, "text/html; charset=utf-8", html)
}

pub async fn asset(
    State(state): State<AppState>,
    Path(name): Path<String>,
) -> Result<Response, ApiError> {
    let (_, content_type, content) = ASSETS
        .iter()
        .find(|(n, _, _)| *n == name)
        .ok_or_else(|| ApiError::NotFound(format!("no page file `{name}`")))?;
    Ok(with_headers(&state, content_type, *content))
}

fn with_headers(state: &AppState, content_type: &'static str, body: impl IntoResponse) -> Response {
    let mut response = body.into_response();
    let headers = response.headers_mut();
    headers.insert(header::CONTENT_TYPE, HeaderValue::from_static(content_type));
    // The files change only with the binary: revalidate rather than serve a stale page.
    headers.insert(header::CACHE_CONTROL, HeaderValue::from_static("no-cache"));
    let csp = content_security_policy(state.config.map_tiles.as_ref());
    // MapTiles admits no character a header value refuses; without tiles it is static.
    if let Ok(value) = HeaderValue::from_str(&csp) {
        headers.insert(header::CONTENT_SECURITY_POLICY, value);
    }
    for (name, value) in [
        (header::X_CONTENT_TYPE_OPTIONS, "nosniff"),
        (header::REFERRER_POLICY, "no-referrer"),
        (header::X_FRAME_OPTIONS, "DENY"),
        (
            HeaderName::from_static("cross-origin-opener-policy"),
            "same-origin",
        ),
    ] {
        headers.insert(name, HeaderValue::from_static(value));
    }
    response
}

/// Scripts, styles and requests from this origin only (no inline script or style, no
/// `eval`); images also from the tile server when one is set. Leaflet sets element styles
/// from its script (CSSOM), which `style-src 'self'` allows.
pub fn content_security_policy(tiles: Option<&MapTiles>) -> String {
    let tile_origin = tiles.map_or(String::new(), |t| format!(" {}", t.origin()));
    format!(
        "default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self' data:{tile_origin}; \
         connect-src 'self'; font-src 'self'; base-uri 'none'; form-action 'none'; \
         frame-ancestors 'none'"
    )
}

fn html_escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
        .replace('\'', "&#39;")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_policy_admits_the_tile_origin_only_when_set() {
        let plain = content_security_policy(None);
        assert!(plain.contains("img-src 'self' data:;"), "{plain}");
        assert!(plain.contains("frame-ancestors 'none'"));
        let tiles: MapTiles = "https://tile.example/{z}/{x}/{y}.png".parse().unwrap();
        let with = content_security_policy(Some(&tiles));
        assert!(
            with.contains("img-src 'self' data: https://tile.example;"),
            "{with}"
        );
        assert!(with.contains("connect-src 'self';"), "{with}");
    }

    #[test]
    fn the_page_loads_only_its_own_files() {
        assert!(INDEX_HTML.contains(TILES_PLACEHOLDER));
        assert!(INDEX_HTML.contains(ROAD_GEOMETRY_PLACEHOLDER));
        // No inline script or style: everything the policy would block is in a file.
        assert!(!INDEX_HTML.contains("<script>"));
        assert!(!INDEX_HTML.contains("<style"));
        assert!(!INDEX_HTML.contains(" style="));
        for src in [
            "/ui/leaflet.js",
            "/ui/app.js",
            "/ui/leaflet.css",
            "/ui/app.css",
        ] {
            assert!(INDEX_HTML.contains(src), "{src}");
        }
        assert!(!INDEX_HTML.contains("http://") && !INDEX_HTML.contains("https://"));
    }
}
