//! Measured current logs over HTTP (issue 4): upload (multipart and raw), the parser's
//! variants round-tripping through the series download, 422 with line and column for bad
//! files, the original bytes kept, nothing stored by a failed upload, 413/415, delete with
//! and without cascade, validation against a synthetic log made from a run's own series,
//! and paper C Table 7 from two validations. Every log is generated here.

use crate::common;

use common::*;
use serde_json::{Value, json};

/// Current of motor `m` (1-based) at row `k`, A, with four decimals (so that mA have one).
fn current_a(k: usize, m: usize) -> f64 {
    (((k * 7 + m * 13) % 50) as f64 - 20.0) / 8.0 + m as f64 * 0.0001
}

const ROWS: usize = 40;
const DT_S: f64 = 0.01;

fn time_s(k: usize) -> f64 {
    k as f64 * DT_S
}

/// The series download as column name → values.
async fn series_of(app: &TestApp, id: &str) -> Value {
    let answer = app.get(&format!("/api/experiments/{id}/series")).await;
    assert_eq!(answer.status, 200, "{}", answer.text);
    answer.json()
}

fn column(series: &Value, name: &str) -> Vec<f64> {
    series["data"][name]
        .as_array()
        .unwrap_or_else(|| panic!("no column {name} in {series}"))
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect()
}

fn assert_close(got: &[f64], want: &[f64], what: &str) {
    assert_eq!(got.len(), want.len(), "{what}: length");
    for (k, (g, w)) in got.iter().zip(want).enumerate() {
        assert!(
            (g - w).abs() <= 1e-9 * w.abs().max(1.0),
            "{what}[{k}]: got {g}, want {w}"
        );
    }
}

/// Checks the uploaded log's time and motor columns against the generated values.
async fn assert_round_trip(app: &TestApp, answer: &Answer, motors: usize, what: &str) -> Value {
    assert_eq!(answer.status, 201, "{what}: {}", answer.text);
    let body = answer.json();
    assert_eq!(body["samples"], ROWS as u64, "{what}");
    let duration = body["duration_s"].as_f64().unwrap();
    assert!(
        (duration - time_s(ROWS - 1)).abs() < 1e-9,
        "{what}: {duration}"
    );
    let series = series_of(app, body["id"].as_str().unwrap()).await;
    let want_t: Vec<f64> = (0..ROWS).map(time_s).collect();
    assert_close(&column(&series, "t_s"), &want_t, &format!("{what} t_s"));
    for m in 1..=motors {
        let want: Vec<f64> = (0..ROWS).map(|k| current_a(k, m)).collect();
        assert_close(
            &column(&series, &format!("M{m}_a")),
            &want,
            &format!("{what} M{m}_a"),
        );
    }
    body
}

/// A log: `header` then one row per sample written by `row`, lines ending in `eol`.
fn log(header: &str, eol: &str, row: impl Fn(usize) -> String) -> Vec<u8> {
    let mut text = String::from(header);
    text.push_str(eol);
    for k in 0..ROWS {
        text.push_str(&row(k));
        text.push_str(eol);
    }
    text.into_bytes()
}

fn decimal_comma(x: f64) -> String {
    format!("{x}").replace('.', ",")
}

#[tokio::test]
async fn a_comma_separated_log_round_trips_with_its_detected_columns() {
    let app = spawn_app();
    let file = log("time_s,M1 [A],M2 [A],M3 [A],M4 [A]", "\n", |k| {
        format!(
            "{},{},{},{},{}",
            time_s(k),
            current_a(k, 1),
            current_a(k, 2),
            current_a(k, 3),
            current_a(k, 4)
        )
    });
    let answer = app.upload_csv(&file, "").await;
    let body = assert_round_trip(&app, &answer, 4, "comma").await;
    assert_eq!(
        body["columns"],
        json!({"time": "time_s", "M1": "M1 [A]", "M2": "M2 [A]", "M3": "M3 [A]", "M4": "M4 [A]"})
    );
    assert_eq!(body["delimiter"], ",");
    assert_eq!(body["decimal_comma"], false);
    assert_eq!(body["units"], json!({"time": "s", "current": "A"}));
    assert!(
        answer.headers["location"]
            .to_str()
            .unwrap()
            .ends_with(body["id"].as_str().unwrap())
    );
}

#[tokio::test]
async fn a_european_spreadsheet_log_with_semicolons_decimal_commas_and_milli_units_round_trips() {
    let app = spawn_app();
    let file = log("t [ms];I1 [mA];I2 [mA];I3 [mA];I4 [mA]", "\r\n", |k| {
        let ma = |m| decimal_comma(current_a(k, m) * 1000.0);
        format!(
            "{};{};{};{};{}",
            decimal_comma(time_s(k) * 1000.0),
            ma(1),
            ma(2),
            ma(3),
            ma(4)
        )
    });
    let answer = app.upload_multipart("messung.csv", &file, None).await;
    let body = assert_round_trip(&app, &answer, 4, "semicolon").await;
    assert_eq!(body["delimiter"], ";");
    assert_eq!(body["decimal_comma"], true);
    assert_eq!(body["units"], json!({"time": "ms", "current": "mA"}));
    assert_eq!(body["columns"]["M3"], "I3 [mA]");
    assert_eq!(body["name"], "messung.csv");
}

#[tokio::test]
async fn a_tab_separated_log_round_trips() {
    let app = spawn_app();
    let file = log("time\tm1\tm2", "\n", |k| {
        format!("{}\t{}\t{}", time_s(k), current_a(k, 1), current_a(k, 2))
    });
    let body = assert_round_trip(&app, &app.upload_csv(&file, "").await, 2, "tab").await;
    assert_eq!(body["delimiter"], "\t");
}

#[tokio::test]
async fn a_log_with_a_bom_and_crlf_round_trips() {
    let app = spawn_app();
    let mut file = b"\xEF\xBB\xBF".to_vec();
    file.extend(log("time_s,M1,M2", "\r\n", |k| {
        format!("{},{},{}", time_s(k), current_a(k, 1), current_a(k, 2))
    }));
    let body = assert_round_trip(&app, &app.upload_csv(&file, "").await, 2, "bom").await;
    assert_eq!(body["columns"]["time"], "time_s");
}

#[tokio::test]
async fn quoted_fields_with_delimiters_inside_round_trip() {
    let app = spawn_app();
    // A comma-delimited file whose quoted cells hold decimal commas.
    let file = log("\"time (s)\",\"M1 (A)\",\"M2, left (A)\"", "\n", |k| {
        format!(
            "\"{}\",\"{}\",{}",
            decimal_comma(time_s(k)),
            decimal_comma(current_a(k, 1)),
            current_a(k, 2)
        )
    });
    let answer = app
        // A mapping that names a current names them all (issue 12: a partial mapping
        // maps only what it names).
        .upload_csv(
            &file,
            "columns=%7B%22M1%22%3A%22M1%20(A)%22%2C%22M2%22%3A%22M2%2C%20left%20(A)%22%7D",
        )
        .await;
    let body = assert_round_trip(&app, &answer, 2, "quoted").await;
    assert_eq!(body["columns"]["M2"], "M2, left (A)");
}

#[tokio::test]
async fn trailing_empty_columns_and_comment_lines_are_ignored() {
    let app = spawn_app();
    let mut text = String::from("# logged by the ACS712 rig\n// firmware 1.2\ntime,M1,M2,,\n");
    for k in 0..ROWS {
        if k == 10 {
            text.push_str("# pause\n");
        }
        text.push_str(&format!(
            "{},{},{},,\n",
            time_s(k),
            current_a(k, 1),
            current_a(k, 2)
        ));
    }
    let body = assert_round_trip(
        &app,
        &app.upload_csv(text.as_bytes(), "").await,
        2,
        "comments",
    )
    .await;
    assert_eq!(body["channels"], json!(["t_s", "M1_a", "M2_a"]));
}

#[tokio::test]
async fn options_in_the_query_override_detection_and_units() {
    let app = spawn_app();
    let file = log("a,b,c", "\n", |k| {
        format!(
            "{},{},{}",
            time_s(k) * 1000.0,
            current_a(k, 1) * 1000.0,
            current_a(k, 2) * 1000.0
        )
    });
    let answer = app
        .upload_csv(
            &file,
            "columns=time:a,M1:b,M2:c&time_unit=ms&current_unit=mA&name=bench%20log&supply_v=24",
        )
        .await;
    let body = assert_round_trip(&app, &answer, 2, "query options").await;
    assert_eq!(body["columns"], json!({"time": "a", "M1": "b", "M2": "c"}));
    assert_eq!(body["units"], json!({"time": "ms", "current": "mA"}));
    assert_eq!(body["name"], "bench log");
    assert_eq!(body["supply_v"], 24.0);
}

#[tokio::test]
async fn a_total_only_log_round_trips_as_total_a_and_csv() {
    let app = spawn_app();
    let file = log("time_s,current_total [mA]", "\n", |k| {
        format!("{},{}", time_s(k), current_a(k, 1) * 1000.0)
    });
    let answer = app.upload_csv(&file, "").await;
    assert_eq!(answer.status, 201, "{}", answer.text);
    let body = answer.json();
    assert_eq!(body["channels"], json!(["t_s", "total_a"]));
    let id = body["id"].as_str().unwrap();
    let series = series_of(&app, id).await;
    let want: Vec<f64> = (0..ROWS).map(|k| current_a(k, 1)).collect();
    assert_close(&column(&series, "total_a"), &want, "total_a");
    // The CSV form has the same numbers.
    let csv = app
        .get(&format!("/api/experiments/{id}/series?format=csv"))
        .await;
    assert_eq!(csv.status, 200);
    assert!(
        csv.headers["content-type"]
            .to_str()
            .unwrap()
            .starts_with("text/csv")
    );
    let mut lines = csv.text.lines();
    assert_eq!(lines.next(), Some("t_s,total_a"));
    let back: Vec<f64> = lines
        .map(|l| l.split(',').nth(1).unwrap().parse().unwrap())
        .collect();
    assert_close(&back, &want, "csv total_a");
}

/// (what, file, line, column) of each bad file.
fn bad_files() -> Vec<(&'static str, Vec<u8>, u64, Option<u64>)> {
    let good = |k: usize| format!("{},{},{}\n", time_s(k), current_a(k, 1), current_a(k, 2));
    let with_row = |bad_at: usize, bad: &str| {
        let mut text = String::from("time_s,M1 [A],M2 [A]\n");
        for k in 0..6 {
            text.push_str(&if k == bad_at {
                bad.to_string()
            } else {
                good(k)
            });
        }
        text.into_bytes()
    };
    vec![
        // Line 1 is the header: row k is on line k + 2.
        (
            "non-numeric cell",
            with_row(2, "0.02,abc,1.0\n"),
            4,
            Some(2),
        ),
        ("ragged row", with_row(3, "0.03,1.0\n"), 5, Some(3)),
        ("empty file", Vec::new(), 1, None),
        ("header only", b"time_s,M1 [A],M2 [A]\n".to_vec(), 2, None),
        (
            "no time column",
            b"foo,M1,M2\n1,2,3\n2,3,4\n".to_vec(),
            1,
            None,
        ),
        ("time backwards", with_row(4, "0.01,1.0,1.0\n"), 6, Some(1)),
        ("time repeats", with_row(1, "0,1.0,1.0\n"), 3, Some(1)),
        // A `NaN` cell is a missing sample (issue 25): only a channel with no sample at
        // all is refused, at its column of the header.
        (
            "a channel without a sample",
            b"time_s,M1 [A],M2 [A]\n0,1.0,NaN\n0.01,1.1,\n0.02,1.2,NaN\n".to_vec(),
            1,
            Some(3),
        ),
        ("inf", with_row(5, "0.05,inf,1.0\n"), 7, Some(2)),
    ]
}

/// Rows of the experiments, experiment_files and experiment_series tables.
async fn stored_counts(app: &TestApp) -> [i64; 3] {
    [
        app.count_rows("experiments").await,
        app.count_rows("experiment_files").await,
        app.count_rows("experiment_series").await,
    ]
}

async fn assert_nothing_stored(app: &TestApp, what: &str) {
    assert_eq!(
        stored_counts(app).await,
        [0, 0, 0],
        "{what}: rows left behind"
    );
}

#[tokio::test]
async fn each_bad_file_is_422_with_its_line_and_column_and_stores_nothing() {
    let app = spawn_app();
    for (what, file, line, column) in bad_files() {
        for answer in [
            app.upload_csv(&file, "").await,
            app.upload_multipart("bad.csv", &file, None).await,
        ] {
            assert_eq!(answer.status, 422, "{what}: {}", answer.text);
            assert_eq!(answer.error_code(), "invalid_csv", "{what}");
            let details = &answer.json()["error"]["details"];
            assert_eq!(details["line"], line, "{what}: {details}");
            assert_eq!(details["column"].as_u64(), column, "{what}: {details}");
            assert!(
                details["expected"].as_str().is_some_and(|e| !e.is_empty()),
                "{what}: {details}"
            );
        }
        assert_nothing_stored(&app, what).await;
    }
    // The column's header is named where there is one.
    let (_, file, _, _) = &bad_files()[0];
    let answer = app.upload_csv(file, "").await;
    assert_eq!(answer.json()["error"]["details"]["column_name"], "M1 [A]");
    let list = app.get("/api/experiments").await.json();
    assert_eq!(list["items"], json!([]));
}

#[tokio::test]
async fn a_failed_upload_after_a_good_one_leaves_the_good_one_as_it_was() {
    let app = spawn_app();
    let file = log("time_s,M1,M2", "\n", |k| {
        format!("{},{},{}", time_s(k), current_a(k, 1), current_a(k, 2))
    });
    let good = app.upload_csv(&file, "").await;
    assert_eq!(good.status, 201, "{}", good.text);
    let before = stored_counts(&app).await;
    assert_eq!(before, [1, 1, 3]);
    for (what, bad, _, _) in bad_files() {
        assert_eq!(app.upload_csv(&bad, "").await.status, 422, "{what}");
    }
    let after = stored_counts(&app).await;
    assert_eq!(after, before);
    let id = good.json()["id"].as_str().unwrap().to_string();
    assert_eq!(
        app.get_bytes(&format!("/api/experiments/{id}/file"))
            .await
            .body,
        file
    );
}

#[tokio::test]
async fn the_original_bytes_come_back_byte_for_byte_even_past_the_general_body_limit() {
    // The general body limit is 64 KiB; the upload limit (default 64 MiB) governs uploads.
    let app = spawn_app_with(|c| c.body_limit = 64 * 1024);
    // A BOM, CRLF, a non-ASCII comment, a trailing blank line, and > 1 MiB (two chunks).
    let mut text = String::from("\u{feff}# Messung µC-Log, Straße 3\r\nt [ms];I1 [mA];I2 [mA]\r\n");
    let mut k = 0usize;
    while text.len() < 1_300_000 {
        text.push_str(&format!(
            "{};{};{}\r\n",
            k,
            decimal_comma(current_a(k, 1) * 1000.0),
            decimal_comma(current_a(k, 2) * 1000.0)
        ));
        k += 1;
    }
    text.push_str("\r\n");
    let file = text.into_bytes();

    let raw = app.upload_csv(&file, "filename=run%203.csv").await;
    assert_eq!(raw.status, 201, "{}", raw.text);
    let body = raw.json();
    assert_eq!(body["size_bytes"], file.len() as u64);
    assert_eq!(body["samples"], k as u64);
    assert!(
        body["warnings"]
            .as_array()
            .unwrap()
            .iter()
            .any(|w| w.as_str().unwrap().contains("blank")),
        "{body}"
    );
    let id = body["id"].as_str().unwrap();
    let back = app.get_bytes(&format!("/api/experiments/{id}/file")).await;
    assert_eq!(back.status, 200);
    assert!(back.body == file, "the stored file differs from the upload");
    assert_eq!(back.headers["content-type"], "text/csv");
    assert_eq!(
        back.headers["content-disposition"],
        "attachment; filename=\"run 3.csv\""
    );

    let multipart = app.upload_multipart("messung.csv", &file, None).await;
    assert_eq!(multipart.status, 201, "{}", multipart.text);
    let id = multipart.json()["id"].as_str().unwrap().to_string();
    let back = app.get_bytes(&format!("/api/experiments/{id}/file")).await;
    assert!(
        back.body == file,
        "the stored multipart file differs from the upload"
    );
    assert_eq!(app.count_rows("experiment_files").await, 4);

    let list = app.get("/api/experiments").await.json();
    let items = list["items"].as_array().unwrap();
    assert_eq!(items.len(), 2);
    for item in items {
        assert_eq!(item["size_bytes"], file.len() as u64);
        assert_eq!(item["samples"], k as u64);
        assert!(item["duration_s"].as_f64().unwrap() > 0.0);
    }
}

#[tokio::test]
async fn an_upload_over_the_upload_limit_is_413_and_stores_nothing() {
    let app = spawn_app_with(|c| c.upload_limit = 10_000);
    let file = log("time_s,M1", "\n", |k| {
        format!("{},{}", time_s(k), current_a(k, 1))
    });
    assert_eq!(app.upload_csv(&file, "").await.status, 201);
    let mut big = b"time_s,M1\n".to_vec();
    let mut k = 0;
    while big.len() < 20_000 {
        big.extend(format!("{},{}\n", time_s(k), current_a(k, 1)).into_bytes());
        k += 1;
    }
    for answer in [
        app.upload_csv(&big, "").await,
        app.upload_multipart("big.csv", &big, None).await,
    ] {
        assert_eq!(answer.status, 413, "{}", answer.text);
        assert_eq!(answer.error_code(), "too_large");
        assert_eq!(answer.json()["error"]["details"]["limit_bytes"], 10_000);
    }
    assert_eq!(stored_counts(&app).await, [1, 1, 2]);
}

#[tokio::test]
async fn an_upload_of_another_media_type_is_415() {
    // Logs are read by their bytes (issue 25): `application/octet-stream` and
    // `application/json` are uploads like `text/csv`; media types of no log are 415.
    let app = spawn_app();
    let file = log("time_s,M1", "\n", |k| {
        format!("{},{}", time_s(k), current_a(k, 1))
    });
    for content_type in ["image/png", "application/pdf", "video/mp4"] {
        let answer = app
            .post_raw("/api/experiments", content_type, file.clone())
            .await;
        assert_eq!(answer.status, 415, "{content_type}: {}", answer.text);
        assert_eq!(answer.error_code(), "unsupported_media_type");
    }
    let untyped = app
        .client
        .post(app.url("/api/experiments"))
        .body(file)
        .send()
        .await
        .unwrap();
    assert_eq!(untyped.status().as_u16(), 415);
    assert_nothing_stored(&app, "415").await;
}

#[tokio::test]
async fn bad_meta_and_bad_query_options_name_the_field() {
    let app = spawn_app();
    let file = log("time_s,M1", "\n", |k| {
        format!("{},{}", time_s(k), current_a(k, 1))
    });
    let answer = app
        .upload_multipart("x.csv", &file, Some(&json!({"supply_v": -3.0})))
        .await;
    assert_eq!(answer.status, 422, "{}", answer.text);
    assert_eq!(answer.error_path(), "meta.supply_v");
    let answer = app
        .upload_multipart("x.csv", &file, Some(&json!({"time_unit": "hours"})))
        .await;
    assert_eq!(answer.status, 422, "{}", answer.text);
    assert_eq!(answer.error_path(), "meta.time_unit");
    let answer = app
        .upload_multipart("x.csv", &file, Some(&json!({"columns": {"M1": "nope"}})))
        .await;
    assert_eq!(answer.status, 422, "{}", answer.text);
    assert_eq!(answer.error_code(), "invalid_csv");
    let answer = app.upload_csv(&file, "time_unit=hours").await;
    assert_eq!(answer.status, 400, "{}", answer.text);
    assert_eq!(answer.error_path(), "time_unit");
    // Issue 30: a count that is not a whole number names its parameter (the path was "").
    for query in ["header_rows=-1", "skip_rows=x"] {
        let answer = app.upload_csv(&file, query).await;
        assert_eq!(answer.status, 400, "{query}: {}", answer.text);
        let name = query.split('=').next().unwrap();
        assert_eq!(answer.error_path(), name, "{query}: {}", answer.text);
        assert!(answer.text.contains(name), "{}", answer.text);
    }
    let (content_type, body) = multipart_body(&[Part {
        name: "meta",
        filename: None,
        content_type: None,
        data: b"{}",
    }]);
    let answer = app.post_raw("/api/experiments", &content_type, body).await;
    assert_eq!(answer.status, 422, "{}", answer.text);
    assert_eq!(answer.error_path(), "file");
    assert_nothing_stored(&app, "bad options").await;
}

/// A run's time stamps and motor currents i1..i4, from its series download.
async fn run_currents(app: &TestApp, run_id: &str) -> (Vec<f64>, Vec<Vec<f64>>) {
    let answer = app.get(&format!("/api/runs/{run_id}/series")).await;
    assert_eq!(answer.status, 200, "{}", answer.text);
    let series = answer.json();
    let t = column(&series, "t_s");
    let currents = (1..=4).map(|m| column(&series, &format!("i{m}"))).collect();
    (t, currents)
}

/// A log at the run's time stamps `t[k]` for every `step`-th k: `scale · I_m` per motor.
fn scaled_log(t: &[f64], currents: &[Vec<f64>], step: usize, scale: f64) -> Vec<u8> {
    let mut text = String::from("time_s,M1 [A],M2 [A],M3 [A],M4 [A]\n");
    for k in (0..t.len()).step_by(step) {
        text.push_str(&format!("{}", t[k]));
        for c in currents {
            text.push_str(&format!(",{}", scale * c[k]));
        }
        text.push('\n');
    }
    text.into_bytes()
}

async fn upload_ok(app: &TestApp, file: &[u8], meta: Option<&Value>) -> String {
    let answer = app.upload_multipart("log.csv", file, meta).await;
    assert_eq!(answer.status, 201, "{}", answer.text);
    answer.json()["id"].as_str().unwrap().to_string()
}

async fn validate_ok(app: &TestApp, run_id: &str, experiment_id: &str, options: Value) -> Value {
    let answer = app
        .post_json(
            "/api/validations",
            &json!({"run_id": run_id, "experiment_id": experiment_id, "options": options}),
        )
        .await;
    assert_eq!(answer.status, 201, "{}", answer.text);
    answer.json()
}

#[tokio::test]
async fn a_delayed_scaled_offset_log_of_a_run_gives_back_its_lag_and_a_pearson_of_one() {
    let app = spawn_app();
    let run_id = app.done_scenario_run("paperC-omni-square", 1000.0).await;
    let (t, currents) = run_currents(&app, &run_id).await;
    let (lag_s, scale, offsets_a) = (0.25, 1.2, [0.31, -0.12, 0.05, 0.2]);
    // The log at 500 Hz: idle (offset only) until the run starts `lag_s` late, then
    // scale · I(τ − lag) + offset. τ − lag falls on every second sample of the run.
    let dt_log = 0.002;
    let lag_samples = 125; // lag_s / dt_log
    let rows = (t.len() - 1) / 2 + lag_samples + 1;
    let mut text = String::from("time_s,M1 [A],M2 [A],M3 [A],M4 [A]\n");
    for j in 0..rows {
        text.push_str(&format!("{}", j as f64 * dt_log));
        for (m, c) in currents.iter().enumerate() {
            let sim = if j < lag_samples {
                0.0
            } else {
                c[2 * (j - lag_samples)]
            };
            text.push_str(&format!(",{}", scale * sim + offsets_a[m]));
        }
        text.push('\n');
    }
    let experiment_id = upload_ok(&app, text.as_bytes(), Some(&json!({"supply_v": 24.0}))).await;
    let v = validate_ok(
        &app,
        &run_id,
        &experiment_id,
        json!({"remove_offset": true, "idle_window_s": [0.0, 0.2], "max_lag_s": 0.5}),
    )
    .await;
    let found = v["lag_s"].as_f64().unwrap();
    assert!((found - lag_s).abs() <= dt_log + 1e-12, "lag {found}");
    assert_eq!(v["run_id"], run_id.as_str());
    assert_eq!(v["experiment_id"], experiment_id.as_str());
    assert_eq!(v["architecture"], "omni");
    // The experiment's supply voltage is the default.
    assert_eq!(v["options"]["supply_v"], 24.0);
    let motors = v["motors"].as_array().unwrap();
    assert_eq!(motors.len(), 4);
    let mut measured_sum = 0.0;
    for (m, row) in motors.iter().enumerate() {
        assert_eq!(row["motor"], format!("M{}", m + 1));
        let r = row["pearson"].as_f64().unwrap();
        assert!(r > 0.9999, "M{}: pearson {r}", m + 1);
        // After the offset is removed the log is scale · I: RMSE = (scale − 1) · rms(I)
        // over the compared samples, all of the run's even samples.
        let even: Vec<f64> = currents[m].iter().step_by(2).copied().collect();
        let rms = (even.iter().map(|x| x * x).sum::<f64>() / even.len() as f64).sqrt();
        let mean_abs = even.iter().map(|x| x.abs()).sum::<f64>() / even.len() as f64;
        let rmse = row["rmse_a"].as_f64().unwrap();
        assert!(
            (rmse - (scale - 1.0) * rms).abs() < 1e-3 * rms,
            "M{}: rmse {rmse}, want {}",
            m + 1,
            (scale - 1.0) * rms
        );
        let measured = row["measured_mean_abs_a"].as_f64().unwrap();
        assert!(
            (measured - scale * mean_abs).abs() < 1e-3 * mean_abs,
            "M{}",
            m + 1
        );
        let simulated = row["simulated_mean_abs_a"].as_f64().unwrap();
        assert!((simulated - mean_abs).abs() < 1e-3 * mean_abs, "M{}", m + 1);
        assert!((row["measured_power_w"].as_f64().unwrap() - 24.0 * measured).abs() < 1e-9);
        measured_sum += measured;
    }
    let total = &v["total"];
    assert!((total["measured_power_w"].as_f64().unwrap() - 24.0 * measured_sum).abs() < 1e-9);
    assert!(v["warnings"].is_array());
    // Stored as answered.
    let id = v["id"].as_str().unwrap();
    let again = app.get(&format!("/api/validations/{id}")).await;
    assert_eq!(again.status, 200);
    assert_eq!(again.json(), v);
}

#[tokio::test]
async fn a_validation_names_an_unknown_run_or_experiment_and_refuses_a_run_not_done() {
    let app = spawn_app_with(|c| c.workers = Some(0));
    let file = log("time_s,M1", "\n", |k| {
        format!("{},{}", time_s(k), current_a(k, 1))
    });
    let experiment_id = upload_ok(&app, &file, None).await;
    let unknown = "01a2bcde-0000-7000-8000-000000000000";
    let queued = app
        .create_run(&json!({"scenario": "paperC-omni-square"}))
        .await;
    let post = |run: &str, experiment: &str| json!({"run_id": run, "experiment_id": experiment});
    let answer = app
        .post_json("/api/validations", &post(unknown, &experiment_id))
        .await;
    assert_eq!(answer.status, 404, "{}", answer.text);
    assert_eq!(answer.error_path(), "run_id");
    let answer = app
        .post_json("/api/validations", &post(&queued, unknown))
        .await;
    assert_eq!(answer.status, 404, "{}", answer.text);
    assert_eq!(answer.error_path(), "experiment_id");
    let answer = app
        .post_json("/api/validations", &post(&queued, &experiment_id))
        .await;
    assert_eq!(answer.status, 409, "{}", answer.text);
    assert_eq!(answer.error_code(), "run_not_done");
    assert_eq!(
        app.get(&format!("/api/validations/{unknown}")).await.status,
        404
    );
    assert_eq!(app.count_rows("validations").await, 0);
}

#[tokio::test]
async fn deleting_an_experiment_in_use_is_409_unless_cascaded() {
    let app = spawn_app();
    let run_id = app.done_scenario_run("paperC-omni-square", 100.0).await;
    let (t, currents) = run_currents(&app, &run_id).await;
    let experiment_id = upload_ok(&app, &scaled_log(&t, &currents, 1, 1.0), None).await;
    let v = validate_ok(&app, &run_id, &experiment_id, json!({})).await;
    let validation_id = v["id"].as_str().unwrap();

    let refused = app
        .delete(&format!("/api/experiments/{experiment_id}"))
        .await;
    assert_eq!(refused.status, 409, "{}", refused.text);
    assert_eq!(refused.error_code(), "experiment_in_use");
    assert_eq!(
        refused.json()["error"]["details"]["validations"],
        json!([validation_id])
    );
    assert_eq!(
        app.get(&format!("/api/experiments/{experiment_id}"))
            .await
            .status,
        200
    );
    assert_eq!(
        app.get(&format!("/api/validations/{validation_id}"))
            .await
            .status,
        200
    );

    let gone = app
        .delete(&format!("/api/experiments/{experiment_id}?cascade=true"))
        .await;
    assert_eq!(gone.status, 204, "{}", gone.text);
    assert_eq!(
        app.get(&format!("/api/experiments/{experiment_id}"))
            .await
            .status,
        404
    );
    assert_eq!(
        app.get(&format!("/api/experiments/{experiment_id}/file"))
            .await
            .status,
        404
    );
    assert_eq!(
        app.get(&format!("/api/validations/{validation_id}"))
            .await
            .status,
        404
    );
    assert_nothing_stored(&app, "cascade").await;
    assert_eq!(app.count_rows("validations").await, 0);
    assert_eq!(
        app.delete(&format!("/api/experiments/{experiment_id}"))
            .await
            .status,
        404
    );
}

#[tokio::test]
async fn the_architectures_report_reduces_the_two_validations_own_powers() {
    let app = spawn_app();
    // Paper C Table 7: the omni robot is the baseline, the Mecanum robot the reduction.
    let omni = app.done_scenario_run("paperC-omni-square", 200.0).await;
    let mecanum = app.done_scenario_run("paperC-mecanum-square", 200.0).await;
    let mut validations = Vec::new();
    let mut expected_measured_w = Vec::new();
    for (run_id, scale) in [(&omni, 1.1), (&mecanum, 0.9)] {
        let (t, currents) = run_currents(&app, run_id).await;
        let experiment_id = upload_ok(&app, &scaled_log(&t, &currents, 2, scale), None).await;
        let v = validate_ok(&app, run_id, &experiment_id, json!({"max_lag_s": 0})).await;
        // 12 V · Σ mean|scale · I_m| over the logged samples, computed here.
        let sum: f64 = currents
            .iter()
            .map(|c| {
                let logged: Vec<f64> = c.iter().step_by(2).map(|x| (scale * x).abs()).collect();
                logged.iter().sum::<f64>() / logged.len() as f64
            })
            .sum();
        expected_measured_w.push(12.0 * sum);
        validations.push(v);
    }
    let ids: Vec<&str> = validations
        .iter()
        .map(|v| v["id"].as_str().unwrap())
        .collect();
    let answer = app
        .get(&format!(
            "/api/reports/architectures?validations={},{}",
            ids[0], ids[1]
        ))
        .await;
    assert_eq!(answer.status, 200, "{}", answer.text);
    let report = answer.json();
    let rows = report["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 2);
    assert_eq!(rows[0]["architecture"], "omni");
    assert_eq!(rows[1]["architecture"], "mecanum");
    for (k, row) in rows.iter().enumerate() {
        assert_eq!(row["validation_id"], ids[k]);
        let measured = row["measured_w"].as_f64().unwrap();
        let simulated = row["simulated_w"].as_f64().unwrap();
        assert_eq!(
            measured,
            validations[k]["total"]["measured_power_w"]
                .as_f64()
                .unwrap()
        );
        assert_eq!(
            simulated,
            validations[k]["total"]["simulated_power_w"]
                .as_f64()
                .unwrap()
        );
        assert!(
            (measured - expected_measured_w[k]).abs() < 1e-9 * measured,
            "row {k}: {measured} W, want {}",
            expected_measured_w[k]
        );
        let deviation = row["deviation_pct"].as_f64().unwrap();
        assert!((deviation - (measured - simulated) / measured * 100.0).abs() < 1e-9);
    }
    let (m0, m1) = (
        rows[0]["measured_w"].as_f64().unwrap(),
        rows[1]["measured_w"].as_f64().unwrap(),
    );
    let (s0, s1) = (
        rows[0]["simulated_w"].as_f64().unwrap(),
        rows[1]["simulated_w"].as_f64().unwrap(),
    );
    let measured_pct = report["reduction_pct"]["measured"].as_f64().unwrap();
    let simulated_pct = report["reduction_pct"]["simulated"].as_f64().unwrap();
    assert!(
        (measured_pct - (m0 - m1) / m0 * 100.0).abs() < 1e-9,
        "{report}"
    );
    assert!(
        (simulated_pct - (s0 - s1) / s0 * 100.0).abs() < 1e-9,
        "{report}"
    );
    // The Mecanum robot draws less than the omni one on the square (paper C Table 7).
    assert!(simulated_pct > 0.0, "{report}");

    let unknown = "01a2bcde-0000-7000-8000-000000000000";
    let answer = app
        .get(&format!(
            "/api/reports/architectures?validations={},{unknown}",
            ids[0]
        ))
        .await;
    assert_eq!(answer.status, 404, "{}", answer.text);
    let answer = app
        .get(&format!(
            "/api/reports/architectures?validations={}",
            ids[0]
        ))
        .await;
    assert_eq!(answer.status, 400, "{}", answer.text);
}
