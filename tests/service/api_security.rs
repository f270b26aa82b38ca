//! Issue 16 over HTTP: security headers on every answer, stored logs served as CSV,
//! idle and slow connections closed, tokens (missing, wrong, read, write), the `Origin`
//! check on writes, the `Host` check, a non-loopback address refused without tokens,
//! the per-client write rate and the storage quota.

use crate::common;

use std::io::{Read, Write};
use std::net::TcpStream;
use std::time::Duration;

use common::*;
use serde_json::json;

const WRITER: &str = "0123456789abcdef-writer";
const READER: &str = "0123456789abcdef-reader";

fn small_log() -> Vec<u8> {
    let mut text = String::from("time_s,current_total [mA]\n");
    for k in 0..40 {
        text.push_str(&format!("{},{}\n", k as f64 * 0.01, 100 + k));
    }
    text.into_bytes()
}

fn addr_of(app: &TestApp) -> String {
    app.base.trim_start_matches("http://").to_string()
}

/// One raw HTTP/1.1 exchange (`Connection: close`), for headers reqwest will not send
/// as given (`Host`); returns the status and the whole answer.
fn raw_exchange(addr: &str, request: &str) -> (u16, String) {
    let mut stream = TcpStream::connect(addr).expect("connect");
    stream
        .set_read_timeout(Some(Duration::from_secs(20)))
        .unwrap();
    stream.write_all(request.as_bytes()).unwrap();
    let mut answer = String::new();
    stream.read_to_string(&mut answer).unwrap();
    let status = answer
        .split_whitespace()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(0);
    (status, answer)
}

fn assert_security_headers(headers: &reqwest::header::HeaderMap, what: &str) {
    assert_eq!(headers["x-content-type-options"], "nosniff", "{what}");
    assert_eq!(headers["x-frame-options"], "DENY", "{what}");
    assert_eq!(headers["referrer-policy"], "no-referrer", "{what}");
    let csp = headers["content-security-policy"].to_str().unwrap();
    assert!(csp.contains("frame-ancestors 'none'"), "{what}: {csp}");
    assert!(!csp.contains("unsafe-eval"), "{what}: {csp}");
}

#[tokio::test]
async fn every_answer_carries_the_security_headers() {
    let app = spawn_app();
    for path in [
        "/",
        "/app.js",
        "/no-such-file.js",
        "/api/health",
        "/api/scenarios",
        "/api/runs/not-a-run",
        "/api/no-such-route",
    ] {
        let answer = app.get(path).await;
        assert_security_headers(&answer.headers, path);
    }
    // The dashboard's policy allows its own scripts only: no inline script may run.
    let page = app.get("/").await;
    let csp = page.headers["content-security-policy"].to_str().unwrap();
    assert!(csp.contains("script-src 'self'"), "{csp}");
    assert!(!csp.contains("unsafe-inline"), "{csp}");
    // And the page has none to run.
    assert!(
        !page.text.contains("<script>"),
        "inline script in index.html"
    );
    assert!(!page.text.contains(" on"), "inline handler in index.html?");
    // A refused write has them too.
    let refused = app
        .client
        .post(app.url("/api/runs"))
        .header("origin", "http://evil.example")
        .header("content-type", "application/json")
        .body("{}")
        .send()
        .await
        .unwrap();
    assert_eq!(refused.status(), 403);
    assert_security_headers(refused.headers(), "refused POST");
}

#[tokio::test]
async fn a_stored_log_comes_back_as_csv_whatever_type_it_was_uploaded_with() {
    let app = spawn_app();
    let log = small_log();
    let (content_type, body) = multipart_body(&[Part {
        name: "file",
        filename: Some("log.html"),
        content_type: Some("text/html"),
        data: &log,
    }]);
    let answer = app.post_raw("/api/experiments", &content_type, body).await;
    assert_eq!(answer.status, 201, "{}", answer.text);
    let id = answer.json()["id"].as_str().unwrap().to_string();
    let back = app.get_bytes(&format!("/api/experiments/{id}/file")).await;
    assert_eq!(back.status, 200);
    assert_eq!(back.body, log, "the original bytes");
    let served = back.headers["content-type"].to_str().unwrap();
    assert!(served.starts_with("text/csv"), "{served}");
    assert_eq!(back.headers["x-content-type-options"], "nosniff");
    assert!(
        back.headers["content-disposition"]
            .to_str()
            .unwrap()
            .starts_with("attachment")
    );
}

/// Reads until the server closes the socket; true if it did within the read timeout.
fn closed_by_server(stream: &mut TcpStream) -> bool {
    stream
        .set_read_timeout(Some(Duration::from_secs(15)))
        .unwrap();
    let mut buf = [0u8; 4096];
    loop {
        match stream.read(&mut buf) {
            Ok(0) => return true,
            Ok(_) => continue,
            Err(e) if e.kind() == std::io::ErrorKind::ConnectionReset => return true,
            Err(_) => return false, // timed out: still open
        }
    }
}

#[tokio::test]
async fn idle_and_slow_connections_are_closed_and_the_server_keeps_accepting() {
    let app = spawn_app_with(|c| c.security.idle_timeout_s = 1.0);
    let addr = addr_of(&app);
    // Sockets that never send a byte.
    let mut silent: Vec<TcpStream> = (0..200)
        .map(|_| TcpStream::connect(&addr).expect("connect"))
        .collect();
    // A keep-alive connection left idle after one answered request.
    let mut kept = TcpStream::connect(&addr).unwrap();
    kept.write_all(b"GET /api/health HTTP/1.1\r\nHost: localhost\r\n\r\n")
        .unwrap();
    // A client sending its headers one byte at a time, slower than the timeout allows.
    let mut slow = TcpStream::connect(&addr).unwrap();
    slow.write_all(b"GET /api/health HTTP/1.1\r\nHost: localhost\r\n")
        .unwrap();
    let slow_addr = addr.clone();
    let dripping = std::thread::spawn(move || {
        let _ = slow_addr;
        for _ in 0..40 {
            std::thread::sleep(Duration::from_millis(100));
            if slow.write_all(b"X").is_err() {
                return (slow, true);
            }
        }
        (slow, false)
    });
    for (i, s) in silent.iter_mut().enumerate() {
        assert!(closed_by_server(s), "silent socket {i} is still open");
    }
    assert!(
        closed_by_server(&mut kept),
        "the idle keep-alive connection"
    );
    let (mut slow, _) = dripping.join().unwrap();
    assert!(closed_by_server(&mut slow), "the slow-header connection");
    // The server still answers.
    assert_eq!(app.get("/api/health").await.status, 200);
}

fn with_tokens(c: &mut omnisim::config::ServeConfig) {
    c.security.tokens = Some(format!("lab:write:{WRITER},viewer:read:{READER}"));
}

#[tokio::test]
async fn tokens_are_needed_on_the_api_and_a_read_token_cannot_write() {
    let app = spawn_app_with(with_tokens);
    let get = |token: Option<&str>, path: &str| {
        let mut request = app.client.get(app.url(path));
        if let Some(t) = token {
            request = request.bearer_auth(t);
        }
        request.send()
    };
    // Missing and wrong: 401 with the error format and a Bearer challenge.
    for token in [None, Some("not-a-token-of-this-server")] {
        let answer = get(token, "/api/runs").await.unwrap();
        assert_eq!(answer.status(), 401, "{token:?}");
        assert_eq!(
            answer.headers()["www-authenticate"],
            "Bearer realm=\"omnisim\""
        );
        let body: serde_json::Value = answer.json().await.unwrap();
        assert_eq!(body["error"]["code"], "unauthorized");
    }
    // The OpenAPI document is an /api route like the rest.
    assert_eq!(get(None, "/api/openapi.json").await.unwrap().status(), 401);
    // Health and the dashboard's files need none (the page must load to ask for one).
    assert_eq!(get(None, "/api/health").await.unwrap().status(), 200);
    assert_eq!(get(None, "/").await.unwrap().status(), 200);
    assert_eq!(get(None, "/app.js").await.unwrap().status(), 200);
    // Both roles read.
    for token in [READER, WRITER] {
        assert_eq!(get(Some(token), "/api/runs").await.unwrap().status(), 200);
    }
    // Only the write token writes.
    let post = |token: &str| {
        app.client
            .post(app.url("/api/runs"))
            .bearer_auth(token)
            .json(&json!({"scenario": "paperC-omni-square", "sample_hz": 50.0}))
            .send()
    };
    let refused = post(READER).await.unwrap();
    assert_eq!(refused.status(), 403);
    let body: serde_json::Value = refused.json().await.unwrap();
    assert_eq!(body["error"]["code"], "read_only_token");
    assert_eq!(body["error"]["details"]["token"], "viewer");
    assert_eq!(
        app.count_rows("runs").await,
        0,
        "the refused run is not stored"
    );
    let created = post(WRITER).await.unwrap();
    assert_eq!(created.status(), 202);
    let id = created.json::<serde_json::Value>().await.unwrap()["id"]
        .as_str()
        .unwrap()
        .to_string();
    let deleted = app
        .client
        .delete(app.url(&format!("/api/runs/{id}")))
        .bearer_auth(READER)
        .send()
        .await
        .unwrap();
    assert_eq!(deleted.status(), 403, "DELETE is a write");
    // The dashboard's session cookie is accepted like the header.
    let by_cookie = app
        .client
        .get(app.url("/api/runs"))
        .header("cookie", format!("other=1; omnisim_token={READER}"))
        .send()
        .await
        .unwrap();
    assert_eq!(by_cookie.status(), 200);
}

#[tokio::test]
async fn a_non_loopback_address_needs_tokens_or_an_explicit_insecure_flag() {
    use omnisim::config::ServeConfig;
    use omnisim::startup::Application;
    let dir = tempfile::tempdir().unwrap();
    let db = format!("sqlite://{}", dir.path().join("a.db").display());
    let mut config = ServeConfig::local(db.clone());
    config.addr = "0.0.0.0:0".parse().unwrap();
    let refused = Application::build(config.clone())
        .await
        .err()
        .expect("refused");
    let message = format!("{refused:#}");
    assert!(message.contains("without access tokens"), "{message}");
    assert!(message.contains("--insecure-no-auth"), "{message}");
    assert!(message.contains("--token-file"), "{message}");
    // Nothing was created or locked by the refusal.
    assert!(!dir.path().join("a.db").exists());
    let mut insecure = config.clone();
    insecure.security.insecure_no_auth = true;
    let app = Application::build(insecure)
        .await
        .expect("starts when told to");
    drop(app);
    let mut with_tokens = config;
    with_tokens.security.tokens = Some(format!("lab:write:{WRITER}"));
    let app = Application::build(with_tokens)
        .await
        .expect("starts with tokens");
    drop(app);
    // A token file in a bad format stops the start with the line named.
    let file = dir.path().join("tokens");
    std::fs::write(&file, "# ours\nlab:admin:0123456789abcdef\n").unwrap();
    let mut bad = ServeConfig::local(db);
    bad.security.token_file = Some(file);
    let message = format!("{:#}", Application::build(bad).await.err().unwrap());
    assert!(
        message.contains("line 2") && message.contains("admin"),
        "{message}"
    );
}

#[tokio::test]
async fn cross_site_writes_are_refused_and_store_nothing() {
    let app = spawn_app_with(|c| c.security.allowed_origins = vec!["https://lab.example".into()]);
    let log = small_log();
    let (content_type, body) = multipart_body(&[Part {
        name: "file",
        filename: Some("log.csv"),
        content_type: Some("text/csv"),
        data: &log,
    }]);
    let upload = |origin: Option<&str>, site: Option<&str>| {
        let mut request = app
            .client
            .post(app.url("/api/experiments"))
            .header("content-type", content_type.clone())
            .body(body.clone());
        if let Some(o) = origin {
            request = request.header("origin", o);
        }
        if let Some(s) = site {
            request = request.header("sec-fetch-site", s);
        }
        request.send()
    };
    for (origin, site) in [
        (Some("http://evil.example"), None),
        (Some("null"), None),
        (Some("http://127.0.0.1:1"), None), // another port is another origin
        (None, Some("cross-site")),
    ] {
        let answer = upload(origin, site).await.unwrap();
        assert_eq!(answer.status(), 403, "{origin:?} {site:?}");
        let error: serde_json::Value = answer.json().await.unwrap();
        assert_eq!(error["error"]["code"], "cross_origin");
    }
    assert_eq!(app.count_rows("experiments").await, 0);
    // The server's own pages, a configured origin, and non-browser clients may write.
    let own = app.base.clone();
    for origin in [Some(own.as_str()), Some("https://lab.example"), None] {
        let answer = upload(origin, Some("same-origin")).await.unwrap();
        assert_eq!(answer.status(), 201, "{origin:?}");
    }
    assert_eq!(app.count_rows("experiments").await, 3);
    // Reads are not Origin-checked (the browser keeps a cross-site page from reading).
    let read = app
        .client
        .get(app.url("/api/experiments"))
        .header("origin", "http://evil.example")
        .send()
        .await
        .unwrap();
    assert_eq!(read.status(), 200);
}

#[tokio::test]
async fn only_the_configured_host_names_are_answered() {
    let app = spawn_app();
    let addr = addr_of(&app);
    let port = addr.rsplit(':').next().unwrap().to_string();
    for host in [
        format!("localhost:{port}"),
        format!("127.0.0.1:{port}"),
        format!("[::1]:{port}"),
        "LOCALHOST".to_string(),
    ] {
        let (status, answer) = raw_exchange(
            &addr,
            &format!("GET /api/health HTTP/1.1\r\nHost: {host}\r\nConnection: close\r\n\r\n"),
        );
        assert_eq!(status, 200, "{host}: {answer}");
    }
    // A DNS-rebinding page reaches us under its own name: refused, dashboard included.
    for path in ["/api/runs", "/"] {
        let (status, answer) = raw_exchange(
            &addr,
            &format!(
                "GET {path} HTTP/1.1\r\nHost: rebind.evil.example:{port}\r\nConnection: close\r\n\r\n"
            ),
        );
        assert_eq!(status, 403, "{path}: {answer}");
        assert!(answer.contains("host_not_allowed"), "{answer}");
    }
    // A configured name is answered.
    let named = spawn_app_with(|c| c.security.allowed_hosts = vec!["sim.lab.example".into()]);
    let (status, _) = raw_exchange(
        &addr_of(&named),
        "GET /api/health HTTP/1.1\r\nHost: sim.lab.example:8080\r\nConnection: close\r\n\r\n",
    );
    assert_eq!(status, 200);
}

#[tokio::test]
async fn writes_beyond_the_rate_get_429_with_retry_after_per_client() {
    let app = spawn_app_with(|c| {
        with_tokens(c);
        c.security.tokens = Some(format!(
            "lab:write:{WRITER},other:write:0123456789abcdef-other"
        ));
        c.security.write_rate_per_min = 6;
        c.security.write_burst = 2;
    });
    let decide = |token: &str| {
        app.client
            .post(app.url("/api/decisions"))
            .bearer_auth(token)
            .json(&json!({"precision": 0.5, "energy": 0.5, "maneuverability": 0.5, "time": 0.5}))
            .send()
    };
    for _ in 0..2 {
        let ok = decide(WRITER).await.unwrap();
        assert_ne!(ok.status(), 429);
    }
    let limited = decide(WRITER).await.unwrap();
    assert_eq!(limited.status(), 429);
    let retry: u64 = limited.headers()["retry-after"]
        .to_str()
        .unwrap()
        .parse()
        .unwrap();
    // 6 a minute: one write is back within 10 s.
    assert!((1..=10).contains(&retry), "{retry}");
    let body: serde_json::Value = limited.json().await.unwrap();
    assert_eq!(body["error"]["code"], "rate_limited");
    assert_eq!(body["error"]["details"]["per_min"], 6);
    // Another client still has its burst; reads are not limited.
    assert_ne!(
        decide("0123456789abcdef-other").await.unwrap().status(),
        429
    );
    for _ in 0..5 {
        let read = app
            .client
            .get(app.url("/api/runs"))
            .bearer_auth(WRITER)
            .send()
            .await
            .unwrap();
        assert_eq!(read.status(), 200);
    }
}

#[tokio::test]
async fn beyond_the_store_quota_uploads_and_runs_get_507_and_nothing_is_stored() {
    // A store that already holds its fresh schema is over a 1-byte quota.
    let app = spawn_app_with(|c| c.security.max_store_bytes = Some(1));
    let run = app
        .post_json("/api/runs", &json!({"scenario": "paperC-omni-square"}))
        .await;
    assert_eq!(run.status, 507, "{}", run.text);
    assert_eq!(run.error_code(), "store_full");
    assert!(
        run.json()["error"]["message"]
            .as_str()
            .unwrap()
            .contains("delete")
    );
    let upload = app.upload_multipart("log.csv", &small_log(), None).await;
    assert_eq!(upload.status, 507, "{}", upload.text);
    assert_eq!(app.count_rows("runs").await, 0);
    assert_eq!(app.count_rows("experiments").await, 0);
    // Reading and computing without storing still work.
    assert_eq!(app.get("/api/runs").await.status, 200);
    let cost = app
        .post_json(
            "/api/decisions",
            &json!({"precision": 0.5, "energy": 0.5, "maneuverability": 0.5, "time": 0.5}),
        )
        .await;
    assert_ne!(cost.status, 507, "{}", cost.text);

    // With room for a small log but not for a large one, the large one is refused from
    // its declared length alone.
    let probe = spawn_app();
    let pool = probe.pool().await;
    let empty = omnisim::db::used_bytes(&pool).await.unwrap();
    pool.close().await;
    let app = spawn_app_with(|c| c.security.max_store_bytes = Some(empty + 200_000));
    let small = app.upload_multipart("log.csv", &small_log(), None).await;
    assert_eq!(small.status, 201, "{}", small.text);
    let mut big = small_log();
    big.extend(std::iter::repeat_n(b'\n', 300_000));
    let refused = app.upload_multipart("big.csv", &big, None).await;
    assert_eq!(refused.status, 507, "{}", refused.text);
    assert!(
        refused.json()["error"]["details"]["incoming_bytes"]
            .as_u64()
            .unwrap()
            > 300_000
    );
    assert_eq!(app.count_rows("experiments").await, 1);
}

/// Issue 30 item 6: 300 wrong tokens in 0.3 s got 300 × 401 and no 429. Now one client
/// address gets `AUTH_FAILURE_BURST` (10) wrong tokens answered 401, then 429 with
/// `Retry-After`, for every request it sends until the allowance refills, a right token
/// included (so guessing gains nothing); health stays open.
#[tokio::test]
async fn wrong_tokens_are_throttled_after_ten_per_client() {
    assert_eq!(omnisim::security::AUTH_FAILURE_BURST, 10);
    let app = spawn_app_with(with_tokens);
    let get = |token: &str| {
        app.client
            .get(app.url("/api/runs"))
            .bearer_auth(token)
            .send()
    };
    // A right token before any failure is answered, and costs nothing.
    assert_eq!(get(WRITER).await.unwrap().status(), 200);
    // No token at all is not a guess: it is not counted.
    for _ in 0..20 {
        let answer = app.client.get(app.url("/api/runs")).send().await.unwrap();
        assert_eq!(answer.status(), 401);
    }
    for k in 0..10 {
        let answer = get(&format!("wrong-token-number-{k:04}")).await.unwrap();
        assert_eq!(answer.status(), 401, "guess {k}");
    }
    let answer = get("wrong-token-number-0010").await.unwrap();
    assert_eq!(answer.status(), 429);
    let retry: u64 = answer.headers()["retry-after"]
        .to_str()
        .unwrap()
        .parse()
        .unwrap();
    assert!((1..=60).contains(&retry), "{retry}");
    let body: serde_json::Value = answer.json().await.unwrap();
    assert_eq!(body["error"]["code"], "auth_throttled", "{body}");
    assert_eq!(body["error"]["details"]["burst"], 10, "{body}");
    // Throttled: the right token waits too.
    assert_eq!(get(WRITER).await.unwrap().status(), 429);
    // Health needs no token and is never throttled.
    assert_eq!(app.get("/api/health").await.status, 200);
}

/// Issue 30 item 6: two `Host` fields (an allowed one first, an evil one second) and an
/// absolute-form target naming another host passed the Host check, which read only the
/// first `Host`.
#[tokio::test]
async fn two_host_fields_or_an_absolute_form_target_do_not_pass_the_host_check() {
    let app = spawn_app();
    let addr = addr_of(&app);
    let (status, answer) = raw_exchange(
        &addr,
        "GET /api/health HTTP/1.1\r\nHost: localhost\r\nHost: rebind.evil.example\r\nConnection: close\r\n\r\n",
    );
    assert_eq!(status, 400, "{answer}");
    assert!(answer.contains("duplicate_host"), "{answer}");
    for path in ["/api/runs", "/"] {
        let (status, answer) = raw_exchange(
            &addr,
            &format!(
                "GET http://rebind.evil.example{path} HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n\r\n"
            ),
        );
        assert_eq!(status, 403, "{path}: {answer}");
        assert!(answer.contains("host_not_allowed"), "{answer}");
    }
    // An absolute-form target of an allowed name is answered like the origin form.
    let (status, answer) = raw_exchange(
        &addr,
        "GET http://localhost/api/health HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n\r\n",
    );
    assert_eq!(status, 200, "{answer}");
}

/// Issue 30 item 2: three ways around the quota. A chunked upload has no Content-Length
/// and was counted as 0 bytes (7.4 MB went into a 3 MB quota); a sweep accepted just
/// under the quota stored all its series (8.29× the quota); calibrations were never
/// checked. Now the bytes read, the sweep's estimated series and every storing route
/// are charged before anything is stored.
#[tokio::test]
async fn the_quota_counts_chunked_uploads_sweep_series_and_calibrations() {
    let probe = spawn_app();
    let pool = probe.pool().await;
    let empty = omnisim::db::used_bytes(&pool).await.unwrap();
    pool.close().await;
    drop(probe);
    let app = spawn_app_with(|c| c.security.max_store_bytes = Some(empty + 200_000));
    // A chunked body (`Transfer-Encoding: chunked`, no Content-Length) of 400 kB.
    let mut big = small_log();
    big.extend(std::iter::repeat_n(b'\n', 400_000));
    let mut request = b"POST /api/experiments HTTP/1.1\r\nHost: localhost\r\n\
        Content-Type: text/csv\r\nTransfer-Encoding: chunked\r\nConnection: close\r\n\r\n"
        .to_vec();
    for chunk in big.chunks(16 * 1024) {
        request.extend(format!("{:x}\r\n", chunk.len()).as_bytes());
        request.extend(chunk);
        request.extend(b"\r\n");
    }
    request.extend(b"0\r\n\r\n");
    let addr = addr_of(&app);
    let (status, text) = tokio::task::spawn_blocking(move || {
        let mut stream = TcpStream::connect(&addr).expect("connect");
        stream
            .set_read_timeout(Some(Duration::from_secs(20)))
            .unwrap();
        stream.write_all(&request).unwrap();
        let mut answer = String::new();
        stream.read_to_string(&mut answer).unwrap();
        let status: u16 = answer
            .split_whitespace()
            .nth(1)
            .and_then(|s| s.parse().ok())
            .unwrap_or(0);
        (status, answer)
    })
    .await
    .unwrap();
    assert_eq!(status, 507, "{text}");
    let body = &text[text.find("\r\n\r\n").unwrap() + 4..];
    let json_start = body.find('{').unwrap();
    let json_end = body.rfind('}').unwrap();
    let error: serde_json::Value = serde_json::from_str(&body[json_start..=json_end]).unwrap();
    assert!(
        error["error"]["details"]["incoming_bytes"]
            .as_u64()
            .unwrap()
            >= 400_000,
        "{error}"
    );
    assert_eq!(app.count_rows("experiments").await, 0);
    // A small one fits.
    let small = app.upload_csv(&small_log(), "").await;
    assert_eq!(small.status, 201, "{}", small.text);

    // A sweep that stores its series: 6 runs of 20 s at 1 kHz, ~1.2 MB each, far past
    // the room left, is refused before anything is stored.
    let sweep = json!({
        "base": {"scenario": "paperC-omni-square", "sample_hz": 1000},
        "grid": {"robot.mass_kg": [20, 22, 24], "supply_v": [12, 24]},
        "store_series": true
    });
    let answer = app.post_json("/api/sweeps", &sweep).await;
    assert_eq!(answer.status, 507, "{}", answer.text);
    assert_eq!(app.count_rows("sweeps").await, 0);
    // The same sweep keeping summaries only fits.
    let mut light = sweep.clone();
    light["store_series"] = json!(false);
    let answer = app.post_json("/api/sweeps", &light).await;
    assert_eq!(answer.status, 202, "{}", answer.text);

    // A full store refuses calibrations too.
    let full = spawn_app_with(|c| c.security.max_store_bytes = Some(1));
    let answer = full
        .post_json(
            "/api/calibrations",
            &json!({
                "objective": "means",
                "cases": [{"robot": "paperC-omni-square", "sample_hz": 50.0,
                           "measured": {"mean_abs_current_a": [0.58, 0.50, 0.48, 0.60],
                                        "uncertainty_a": 0.0108}}],
                "parameters": [{"path": "friction.mu_roller", "min": 0.0, "max": 0.3}]
            }),
        )
        .await;
    assert_eq!(answer.status, 507, "{}", answer.text);
    assert_eq!(full.count_rows("calibrations").await, 0);
}
