//! Requests generated from the OpenAPI document (a small schemathesis): for every
//! operation, odd ids, odd and unknown query parameters and odd bodies. Every answer
//! must be below 500, one of the statuses the document lists for that operation, and an
//! error answer must have API.md's error body. Also: `cursor=garbage` is 400 on every
//! list route, and an unknown query parameter is 400 naming it on every route.

use crate::common;

use common::*;
use serde_json::{Value, json};

/// Values tried for each declared query parameter, whatever its type.
const ODD_VALUES: &[&str] = &[
    "",
    "garbage",
    "-1",
    "0",
    "1e309",
    "NaN",
    "99999999999999999999999",
    "%FF%FE",
    "1.5",
    "true",
    "json",
    "csv",
    "%00",
];

/// Bodies tried on each operation that takes one: (content type, body).
fn odd_bodies() -> Vec<(&'static str, Vec<u8>)> {
    let deep = "[".repeat(5000) + &"]".repeat(5000);
    vec![
        ("application/json", b"{}".to_vec()),
        ("application/json", b"[]".to_vec()),
        ("application/json", b"null".to_vec()),
        ("application/json", b"1e400".to_vec()),
        ("application/json", b"{\"a\":".to_vec()),
        ("application/json", b"\xff\xfe".to_vec()),
        ("application/json", deep.into_bytes()),
        (
            "application/json",
            json!({"scenario": 5, "robot": [], "trajectory": "x", "run_id": {}, "runs": "x"})
                .to_string()
                .into_bytes(),
        ),
        ("text/plain", b"hello".to_vec()),
        ("multipart/form-data", b"--x\r\n\r\n".to_vec()),
        (
            "multipart/form-data; boundary=x",
            b"--x\r\nContent-Disposition: form-data; name=\"file\"\r\n\r\nnot,a\ncsv\r\n--x--\r\n"
                .to_vec(),
        ),
        ("text/csv", b"t_s,i1_a\n0,zz\n".to_vec()),
        ("text/csv", Vec::new()),
    ]
}

struct Probe {
    method: String,
    path: String,
    documented: Vec<String>,
}

fn documented_statuses(op: &Value) -> Vec<String> {
    op["responses"]
        .as_object()
        .map(|r| r.keys().cloned().collect())
        .unwrap_or_default()
}

fn query_params(op: &Value) -> Vec<String> {
    op["parameters"]
        .as_array()
        .into_iter()
        .flatten()
        .filter(|p| p["in"] == "query")
        .filter_map(|p| p["name"].as_str().map(str::to_string))
        .collect()
}

async fn check(app: &TestApp, probe: &Probe, request: reqwest::RequestBuilder, what: &str) -> u16 {
    let response = request
        .send()
        .await
        .unwrap_or_else(|e| panic!("{} {} ({what}): no answer: {e}", probe.method, probe.path));
    let status = response.status().as_u16();
    let content_type = response
        .headers()
        .get("content-type")
        .and_then(|v| v.to_str().ok())
        .unwrap_or("")
        .to_string();
    let is_events = content_type.starts_with("text/event-stream");
    let text = if is_events {
        String::new()
    } else {
        response.text().await.unwrap_or_default()
    };
    assert!(
        status < 500,
        "{} {} ({what}): {status} {text}",
        probe.method,
        probe.path
    );
    assert!(
        probe.documented.contains(&status.to_string()),
        "{} {} ({what}): {status} is not among the documented {:?}: {text}",
        probe.method,
        probe.path,
        probe.documented
    );
    if status >= 400 {
        let body: Value = serde_json::from_str(&text).unwrap_or_else(|_| {
            panic!(
                "{} {} ({what}): {status} without a JSON error body: {text:?}",
                probe.method, probe.path
            )
        });
        let error = &body["error"];
        assert!(
            error["code"].is_string()
                && error["message"].is_string()
                && error["details"].is_object(),
            "{} {} ({what}): {text}",
            probe.method,
            probe.path
        );
    }
    let _ = app;
    status
}

#[tokio::test]
async fn generated_requests_get_documented_statuses_and_no_5xx() {
    let app = spawn_app();
    // One of each resource, so that ids reach the handlers' own checks too.
    let run = app.done_scenario_run("paperC-omni-square", 50.0).await;
    let mut log = String::from("time_s,current_total [mA]\n");
    for k in 0..20 {
        log.push_str(&format!("{},{}\n", k as f64 * 0.01, 100 + k));
    }
    let experiment = app.upload_csv(log.as_bytes(), "").await.json()["id"]
        .as_str()
        .unwrap()
        .to_string();
    let doc: Value = app.get("/api/openapi.json").await.json();
    let mut requests = 0;
    for (template, item) in doc["paths"].as_object().unwrap() {
        for (method, op) in item.as_object().unwrap() {
            if !["get", "post", "delete"].contains(&method.as_str()) {
                continue;
            }
            let documented = documented_statuses(op);
            let mut ids = vec![
                "zz-not-an-id".to_string(),
                "01a2bcde-0000-7000-8000-000000000000".to_string(),
                "%2e%2e%2f%2e%2e%2fetc".to_string(),
                "%FF%FE".to_string(),
            ];
            // Real ids, except where a good request would delete or stream.
            if method == "get" && !template.ends_with("/events") {
                if template.starts_with("/api/runs/") {
                    ids.push(run.clone());
                }
                if template.starts_with("/api/experiments/") {
                    ids.push(experiment.clone());
                }
            }
            let names = ["paperC-omni-square", "currents", "no-such-name"];
            let mut paths = Vec::new();
            for id in &ids {
                for name in names {
                    let path = template.replace("{id}", id).replace("{name}", name);
                    if !paths.contains(&path) {
                        paths.push(path);
                    }
                }
            }
            for path in paths {
                let probe = Probe {
                    method: method.to_uppercase(),
                    path: path.clone(),
                    documented: documented.clone(),
                };
                let url = app.url(&path);
                let base = |url: &str| match method.as_str() {
                    "get" => app.client.get(url),
                    "post" => app.client.post(url),
                    _ => app.client.delete(url),
                };
                let skip_plain = method == "delete" && path.contains(&run);
                if !skip_plain {
                    check(&app, &probe, base(&url), "as is").await;
                    requests += 1;
                }
                // An unknown parameter: 400 naming it, on every route.
                let status = check(
                    &app,
                    &probe,
                    base(&format!("{url}?zz_unknown=1")),
                    "unknown parameter",
                )
                .await;
                assert_eq!(status, 400, "{method} {path}?zz_unknown=1");
                requests += 1;
                for name in query_params(op) {
                    for value in ODD_VALUES {
                        let what = format!("{name}={value}");
                        check(&app, &probe, base(&format!("{url}?{name}={value}")), &what).await;
                        requests += 1;
                    }
                }
                if op.get("requestBody").is_some() {
                    for (content_type, body) in odd_bodies() {
                        let what = format!(
                            "{content_type} body {:?}",
                            String::from_utf8_lossy(&body[..body.len().min(40)])
                        );
                        let request = base(&url).header("content-type", content_type).body(body);
                        check(&app, &probe, request, &what).await;
                        requests += 1;
                    }
                }
            }
        }
    }
    assert!(requests > 1000, "only {requests} requests generated");
    // The run and the log survived the barrage (deletes only hit unknown ids).
    assert_eq!(app.get(&format!("/api/runs/{run}")).await.status, 200);
    assert_eq!(
        app.get(&format!("/api/experiments/{experiment}"))
            .await
            .status,
        200
    );
    assert_eq!(app.get("/api/health").await.status, 200);
}

#[tokio::test]
async fn a_garbage_cursor_is_400_at_cursor_on_every_list_route() {
    let app = spawn_app();
    let doc: Value = app.get("/api/openapi.json").await.json();
    let mut lists = 0;
    for (path, item) in doc["paths"].as_object().unwrap() {
        let Some(op) = item.get("get") else { continue };
        if !query_params(op).contains(&"cursor".to_string()) {
            continue;
        }
        lists += 1;
        // (An empty cursor is the first page, as on `runs` since v1.)
        for cursor in [
            "garbage",
            "%FF",
            "zz-not-a-cursor",
            "99999999999999999999999",
        ] {
            let answer = app.get(&format!("{path}?cursor={cursor}")).await;
            assert_eq!(
                answer.status, 400,
                "{path}?cursor={cursor}: {}",
                answer.text
            );
            assert_eq!(answer.error_path(), "cursor", "{path}?cursor={cursor}");
        }
    }
    assert!(
        lists >= 4,
        "runs, comparisons, experiments, validations: {lists}"
    );
}

#[tokio::test]
async fn a_bad_query_value_names_its_parameter() {
    let app = spawn_app();
    for (path, name) in [
        ("/api/runs?limit=abc", "limit"),
        ("/api/experiments?limit=-x", "limit"),
        ("/api/runs?status=done&zz=1", "zz"),
        ("/api/scenarios?verbose=1", "verbose"),
        ("/api/health?x=1", "x"),
    ] {
        let answer = app.get(path).await;
        assert_eq!(answer.status, 400, "{path}: {}", answer.text);
        assert_eq!(answer.error_code(), "bad_query", "{path}");
        assert_eq!(answer.error_path(), name, "{path}");
    }
}

#[tokio::test]
async fn the_document_lists_the_statuses_the_layers_add() {
    let app = spawn_app();
    let doc: Value = app.get("/api/openapi.json").await.json();
    let statuses = |path: &str, method: &str| documented_statuses(&doc["paths"][path][method]);
    let runs = statuses("/api/runs", "post");
    for code in ["400", "401", "403", "413", "415", "422", "429", "507"] {
        assert!(
            runs.contains(&code.to_string()),
            "POST /api/runs lacks {code}: {runs:?}"
        );
    }
    let upload = statuses("/api/experiments", "post");
    assert!(upload.contains(&"507".to_string()), "{upload:?}");
    // A computation stores nothing: no quota answer; a read is not rate limited.
    assert!(!statuses("/api/decisions", "post").contains(&"507".to_string()));
    // A read is not rate limited: its 429 is the per-address connection cap's only
    // (issue 30 item 5), which, like 503 and a body's 408, any route may answer.
    let read_429 = doc["paths"]["/api/runs"]["get"]["responses"]["429"]["description"]
        .as_str()
        .unwrap_or_default();
    assert!(read_429.contains("too_many_connections"), "{read_429}");
    assert!(!read_429.contains("write-rate"), "{read_429}");
    for code in ["408", "503"] {
        assert!(
            runs.contains(&code.to_string()),
            "POST /api/runs lacks {code}"
        );
    }
    assert!(!statuses("/api/runs", "get").contains(&"408".to_string()));
    // Health needs no token.
    assert!(!statuses("/api/health", "get").contains(&"401".to_string()));
    // Error answers point at ErrorBody.
    let unauthorized = &doc["paths"]["/api/runs"]["get"]["responses"]["401"];
    assert_eq!(
        unauthorized["content"]["application/json"]["schema"]["$ref"],
        "#/components/schemas/ErrorBody"
    );
}
