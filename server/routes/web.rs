//! The dashboard: the static files of `web/`, embedded in the release binary by
//! rust-embed (a debug build reads them from disk, so editing a page needs no rebuild).
//! Everything outside `/api` is served from here; the pages are a single-page app with
//! hash routes, so `/` is the only HTML entry point.
//!
//! `OMNISIM_WEB_DIR=path/to/web` serves the pages from that folder instead, read at each
//! request: for working on the dashboard against an already built binary.

use axum::body::Body;
use axum::extract::Request;
use axum::http::{HeaderValue, Method, StatusCode, header};
use axum::response::{IntoResponse, Response};
use rust_embed::Embed;

#[derive(Embed)]
#[folder = "web/"]
struct Assets;

/// The router's fallback: `/api/...` that matched no route is a JSON 404; anything else
/// is a dashboard file.
pub async fn fallback(req: Request) -> Response {
    let path = req.uri().path();
    if path == "/api" || path.starts_with("/api/") {
        return super::no_route(req).await.into_response();
    }
    if req.method() != Method::GET && req.method() != Method::HEAD {
        return super::method_not_allowed().await.into_response();
    }
    let name = match path.trim_start_matches('/') {
        "" => "index.html",
        // The model described in the project's own words (web/docs/model.html): what the
        // dashboard's help texts link to.
        "docs" | "docs/" | "docs/model" => "docs/model.html",
        other => other,
    };
    let Some((data, etag)) = load(name) else {
        return (
            StatusCode::NOT_FOUND,
            [(header::CONTENT_TYPE, "text/plain; charset=utf-8")],
            format!("no dashboard file {path}; the dashboard starts at /"),
        )
            .into_response();
    };
    let fresh = req
        .headers()
        .get(header::IF_NONE_MATCH)
        .and_then(|v| v.to_str().ok())
        .is_some_and(|v| v.split(',').any(|tag| tag.trim() == etag));
    let mut response = if fresh {
        StatusCode::NOT_MODIFIED.into_response()
    } else {
        Response::new(Body::from(data))
    };
    let headers = response.headers_mut();
    if let Ok(v) = HeaderValue::from_str(&mime_of(name)) {
        headers.insert(header::CONTENT_TYPE, v);
    }
    if let Ok(v) = HeaderValue::from_str(&etag) {
        headers.insert(header::ETAG, v);
    }
    // Revalidate every time: the files are small and a new binary must never be mixed
    // with a cached older page.
    headers.insert(header::CACHE_CONTROL, HeaderValue::from_static("no-cache"));
    headers.insert(
        header::X_CONTENT_TYPE_OPTIONS,
        HeaderValue::from_static("nosniff"),
    );
    response
}

/// A dashboard file and its entity tag, from `OMNISIM_WEB_DIR` when set, else embedded.
fn load(name: &str) -> Option<(Vec<u8>, String)> {
    if let Some(dir) = std::env::var_os("OMNISIM_WEB_DIR") {
        // Only plain relative names: no way out of the folder.
        let relative = std::path::Path::new(name);
        if relative
            .components()
            .any(|c| !matches!(c, std::path::Component::Normal(_)))
        {
            return None;
        }
        let data = std::fs::read(std::path::Path::new(&dir).join(relative)).ok()?;
        let etag = format!("\"dev-{:x}-{}\"", fnv1a(&data), data.len());
        return Some((data, etag));
    }
    let file = Assets::get(name)?;
    let etag = format!("\"{}\"", hex(&file.metadata.sha256_hash()[..12]));
    Some((file.data.into_owned(), etag))
}

fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

fn mime_of(name: &str) -> String {
    let ext = name.rsplit('.').next().unwrap_or("");
    match ext {
        "html" => "text/html; charset=utf-8",
        "js" | "mjs" => "text/javascript; charset=utf-8",
        "css" => "text/css; charset=utf-8",
        "svg" => "image/svg+xml",
        "png" => "image/png",
        "ico" => "image/x-icon",
        "json" => "application/json",
        "woff2" => "font/woff2",
        _ => "application/octet-stream",
    }
    .to_string()
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_entry_page_and_its_scripts_are_embedded() {
        let index = Assets::get("index.html").expect("web/index.html");
        let html = std::str::from_utf8(&index.data).expect("UTF-8");
        assert!(html.contains("app.js"));
        assert!(Assets::get("app.js").is_some());
        assert!(Assets::get("vendor/uplot/uPlot.iife.min.js").is_some());
        assert!(Assets::get("vendor/uplot/LICENSE").is_some());
        let docs = Assets::get("docs/model.html").expect("web/docs/model.html");
        let docs = std::str::from_utf8(&docs.data).expect("UTF-8");
        assert!(docs.contains("id=\"kinematics\""));
    }

    #[test]
    fn scripts_are_served_as_javascript_modules_can_load() {
        assert_eq!(mime_of("lib/api.js"), "text/javascript; charset=utf-8");
        assert_eq!(mime_of("index.html"), "text/html; charset=utf-8");
    }
}
