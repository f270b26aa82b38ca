//! Light pages (issue 15): answers are gzip/br compressed when the client asks, and the
//! decompressed bytes are the plain answer's; Server-Sent Events are not compressed
//! (nothing buffers them); a run series gives only the `columns` asked for; dashboard
//! files carry an ETag and answer 304 to `If-None-Match`.

use crate::common;

use common::*;
use std::io::Read;

async fn get_with(app: &TestApp, path: &str, headers: &[(&str, &str)]) -> RawAnswer {
    let mut request = app.client.get(app.url(path));
    for (k, v) in headers {
        request = request.header(*k, *v);
    }
    let response = request.send().await.expect("GET");
    RawAnswer {
        status: response.status().as_u16(),
        headers: response.headers().clone(),
        body: response.bytes().await.expect("a body").to_vec(),
    }
}

#[tokio::test]
async fn a_series_is_gzip_compressed_on_request_and_decompresses_to_the_plain_answer() {
    let app = spawn_app();
    let id = app.done_scenario_run("paperC-omni-square", 1000.0).await;
    let path = format!("/api/runs/{id}/series?format=json");
    let plain = get_with(&app, &path, &[]).await;
    assert_eq!(plain.status, 200);
    assert!(plain.headers.get("content-encoding").is_none());
    let zipped = get_with(&app, &path, &[("accept-encoding", "gzip")]).await;
    assert_eq!(zipped.status, 200);
    assert_eq!(zipped.headers["content-encoding"], "gzip");
    assert!(
        zipped.body.len() * 3 < plain.body.len(),
        "{} vs {} bytes",
        zipped.body.len(),
        plain.body.len()
    );
    let mut unzipped = Vec::new();
    flate2::read::GzDecoder::new(&zipped.body[..])
        .read_to_end(&mut unzipped)
        .unwrap();
    assert_eq!(unzipped, plain.body);
    // The streamed CSV too.
    let csv = format!("/api/runs/{id}/series?format=csv");
    let plain = get_with(&app, &csv, &[]).await;
    let zipped = get_with(&app, &csv, &[("accept-encoding", "gzip")]).await;
    assert_eq!(zipped.headers["content-encoding"], "gzip");
    let mut unzipped = Vec::new();
    flate2::read::GzDecoder::new(&zipped.body[..])
        .read_to_end(&mut unzipped)
        .unwrap();
    assert_eq!(unzipped, plain.body);
    let br = get_with(&app, &path, &[("accept-encoding", "br")]).await;
    assert_eq!(br.headers["content-encoding"], "br");
}

#[tokio::test]
async fn server_sent_events_are_not_compressed() {
    let app = spawn_app();
    let id = app.done_scenario_run("paperC-omni-square", 200.0).await;
    let events = get_with(
        &app,
        &format!("/api/runs/{id}/events"),
        &[("accept-encoding", "gzip, br")],
    )
    .await;
    assert_eq!(events.status, 200);
    assert!(
        events.headers["content-type"]
            .to_str()
            .unwrap()
            .starts_with("text/event-stream")
    );
    assert!(events.headers.get("content-encoding").is_none());
    let text = String::from_utf8(events.body).unwrap();
    assert!(text.contains("event: done"), "{text}");
}

#[tokio::test]
async fn a_run_series_gives_only_the_columns_asked_for() {
    let app = spawn_app();
    let id = app.done_scenario_run("paperC-omni-square", 1000.0).await;
    let full = app.get(&format!("/api/runs/{id}/series")).await.json();
    let some = app
        .get(&format!("/api/runs/{id}/series?columns=p_w,t_s"))
        .await;
    assert_eq!(some.status, 200, "{}", some.text);
    let some = some.json();
    // In the series' order, whatever the order asked.
    assert_eq!(some["columns"], serde_json::json!(["t_s", "p_w"]));
    assert_eq!(some["data"]["t_s"], full["data"]["t_s"]);
    assert_eq!(some["data"]["p_w"], full["data"]["p_w"]);
    assert_eq!(some["data"].as_object().unwrap().len(), 2);
    assert_eq!(some["samples"], full["samples"]);
    let small = app
        .get(&format!(
            "/api/runs/{id}/series?columns=t_s,p_w&max_points=100"
        ))
        .await
        .json();
    assert!(small["samples"].as_u64().unwrap() <= 100);
    let unknown = app
        .get(&format!("/api/runs/{id}/series?columns=t_s,volts"))
        .await;
    assert_eq!(unknown.status, 400, "{}", unknown.text);
    assert_eq!(unknown.error_path(), "columns");
    assert!(unknown.text.contains("volts"), "{}", unknown.text);
    let csv = app
        .get(&format!("/api/runs/{id}/series?format=csv&columns=t_s"))
        .await;
    assert_eq!(csv.status, 400, "{}", csv.text);
    assert_eq!(csv.error_path(), "columns");
    // The whole series is still the whole series afterwards (no cache mix-up).
    let again = app.get(&format!("/api/runs/{id}/series")).await.json();
    assert_eq!(again["columns"], full["columns"]);
}

#[tokio::test]
async fn the_energy_column_integrates_the_power_of_every_sample_from_the_start() {
    let app = spawn_app();
    let id = app.done_scenario_run("paperC-omni-square", 1000.0).await;
    let run = app.get(&format!("/api/runs/{id}")).await.json();
    let full = app
        .get(&format!("/api/runs/{id}/series?columns=t_s,p_w,e_j"))
        .await;
    assert_eq!(full.status, 200, "{}", full.text);
    let full = full.json();
    assert_eq!(full["columns"], serde_json::json!(["t_s", "p_w", "e_j"]));
    let col = |body: &serde_json::Value, name: &str| numbers(&body["data"][name]);
    let (t, p, e) = (col(&full, "t_s"), col(&full, "p_w"), col(&full, "e_j"));
    // E(0) = 0, and each step adds the trapezoid of the power over it (MODEL.md 4).
    assert_eq!(e[0], 0.0);
    for k in 1..t.len() {
        let step = 0.5 * (p[k - 1] + p[k]) * (t[k] - t[k - 1]);
        assert!(
            (e[k] - e[k - 1] - step).abs() <= 1e-9 * e[k].abs().max(1.0),
            "step {k}"
        );
    }
    // Its end is the summary's energy.
    let summary_j = run["summary"]["total"]["energy_j"].as_f64().unwrap();
    let last = *e.last().unwrap();
    assert!(
        (last - summary_j).abs() <= 1e-9 * summary_j,
        "{last} vs {summary_j}"
    );

    // A window does not restart at 0: its values are the whole series' at the same times.
    let window = app
        .get(&format!(
            "/api/runs/{id}/series?columns=e_j,t_s&from_s=4&to_s=6"
        ))
        .await
        .json();
    assert_eq!(window["columns"], serde_json::json!(["t_s", "e_j"]));
    let (wt, we) = (col(&window, "t_s"), col(&window, "e_j"));
    assert!(wt[0] >= 4.0 && *wt.last().unwrap() <= 6.0 && we[0] > 0.0);
    let start = t.iter().position(|&v| v == wt[0]).unwrap();
    assert_eq!(we, e[start..start + we.len()]);

    // Downsampled, it keeps both ends: the last value is still the summary's energy.
    let small = app
        .get(&format!(
            "/api/runs/{id}/series?columns=t_s,e_j&max_points=200"
        ))
        .await
        .json();
    assert!(small["samples"].as_u64().unwrap() <= 200);
    assert_eq!(small["total_samples"], full["total_samples"]);
    assert_eq!(*col(&small, "e_j").last().unwrap(), last);
    // Only what was asked for: e_j alone has neither t_s nor p_w.
    let alone = app
        .get(&format!("/api/runs/{id}/series?columns=e_j"))
        .await
        .json();
    assert_eq!(alone["columns"], serde_json::json!(["e_j"]));
    // An unknown column's message names the derived one as available.
    let unknown = app
        .get(&format!("/api/runs/{id}/series?columns=t_s,e_kwh"))
        .await;
    assert_eq!(unknown.status, 400, "{}", unknown.text);
    assert_eq!(unknown.error_path(), "columns");
    assert!(unknown.text.contains("derived e_j"), "{}", unknown.text);
}

#[tokio::test]
async fn dashboard_files_have_an_etag_and_answer_304_to_it() {
    let app = spawn_app();
    let first = get_with(&app, "/app.js", &[]).await;
    assert_eq!(first.status, 200);
    let etag = first.headers["etag"].to_str().unwrap().to_string();
    let again = get_with(&app, "/app.js", &[("if-none-match", &etag)]).await;
    assert_eq!(again.status, 304);
    assert!(again.body.is_empty());
    let other = get_with(&app, "/app.js", &[("if-none-match", "\"something-else\"")]).await;
    assert_eq!(other.status, 200);
    assert_eq!(other.body, first.body);
    let zipped = get_with(&app, "/app.js", &[("accept-encoding", "gzip")]).await;
    assert_eq!(zipped.headers["content-encoding"], "gzip");
}

/// The model's description ships in the binary: `/docs/model` is an HTML page with every
/// section the dashboard's help texts link to, and names no file a user does not have.
#[tokio::test]
async fn the_model_description_is_served_at_docs_model() {
    let app = spawn_app();
    let page = get_with(&app, "/docs/model", &[]).await;
    assert_eq!(page.status, 200);
    assert_eq!(
        page.headers["content-type"].to_str().unwrap(),
        "text/html; charset=utf-8"
    );
    let html = String::from_utf8(page.body).unwrap();
    for id in [
        "frames",
        "kinematics",
        "friction",
        "quasi-static",
        "dynamic",
        "trajectories",
        "validation",
        "cost",
        "calibration",
    ] {
        assert!(html.contains(&format!("id=\"{id}\"")), "section {id}");
    }
    assert!(
        !html.contains("MODEL.md"),
        "no reference to a file users lack"
    );
    // The same bytes under the file's own name.
    let file = get_with(&app, "/docs/model.html", &[]).await;
    assert_eq!(file.status, 200);
    assert_eq!(file.body, html.as_bytes());
}
