//! `POST /api/experiments/preview`: the upload's parser without the store. A semicolon,
//! decimal-comma, milli-unit log is read with its detected mapping, headers, units and
//! first rows in SI units; a corrected mapping in `meta.columns` is applied; a bad file is
//! the upload's 422 with line and column; nothing is ever stored.

use crate::common;

use common::*;
use serde_json::{Value, json};

const ROWS: usize = 25;

/// Current of motor `m` (1-based) at row `k`, A, with three decimals (whole mA).
fn current_a(k: usize, m: usize) -> f64 {
    (((k * 7 + m * 13) % 50) as i64 - 20) as f64 / 8.0
}

fn comma(x: f64) -> String {
    format!("{x}").replace('.', ",")
}

/// `Zeit [ms];I1 [mA];...;Kanal X [mA]`: the fourth motor under a name no detector
/// knows, so only a mapping by hand reads it.
fn german_log() -> Vec<u8> {
    let mut text =
        String::from("# Messung 3\r\nZeit [ms];I1 [mA];I2 [mA];I3 [mA];Kanal X [mA]\r\n");
    for k in 0..ROWS {
        let t_ms = k as f64 * 2.5;
        text.push_str(&comma(t_ms));
        for m in 1..=4 {
            text.push(';');
            text.push_str(&comma(current_a(k, m) * 1000.0));
        }
        text.push_str("\r\n");
    }
    text.into_bytes()
}

async fn assert_nothing_stored(app: &TestApp) {
    let list = app.get("/api/experiments").await.json();
    assert_eq!(list["items"], json!([]), "{list}");
    assert_eq!(app.count_rows("experiments").await, 0);
}

fn close(got: &Value, want: f64, what: &str) {
    let g = got
        .as_f64()
        .unwrap_or_else(|| panic!("{what}: not a number: {got}"));
    assert!(
        (g - want).abs() <= 1e-9 * want.abs().max(1.0),
        "{what}: got {g}, want {want}"
    );
}

#[tokio::test]
async fn a_semicolon_decimal_comma_log_is_previewed_with_its_mapping_and_not_stored() {
    let app = spawn_app();
    let file = german_log();
    let answer = app
        .post_raw(
            "/api/experiments/preview?filename=messung.csv",
            "text/csv",
            file.clone(),
        )
        .await;
    assert_eq!(answer.status, 200, "{}", answer.text);
    let body = answer.json();
    assert_eq!(body["delimiter"], ";");
    assert_eq!(body["decimal_comma"], true);
    assert_eq!(
        body["columns"],
        json!({"time": "Zeit [ms]", "M1": "I1 [mA]", "M2": "I2 [mA]", "M3": "I3 [mA]"})
    );
    assert_eq!(
        body["headers"],
        json!(["Zeit [ms]", "I1 [mA]", "I2 [mA]", "I3 [mA]", "Kanal X [mA]"])
    );
    assert_eq!(body["channels"], json!(["t_s", "M1_a", "M2_a", "M3_a"]));
    assert_eq!(body["units"], json!({"time": "ms", "current": "mA"}));
    assert_eq!(body["samples"], ROWS as u64);
    close(&body["duration_s"], (ROWS - 1) as f64 * 2.5e-3, "duration");
    assert_eq!(body["filename"], "messung.csv");
    assert_eq!(body["size_bytes"], file.len() as u64);
    let rows = body["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 10);
    for (k, row) in rows.iter().enumerate() {
        close(&row["time"], k as f64 * 2.5e-3, &format!("rows[{k}].time"));
        for m in 1..=3 {
            close(
                &row[format!("M{m}")],
                current_a(k, m),
                &format!("rows[{k}].M{m}"),
            );
        }
        assert!(row.get("M4").is_none(), "{row}");
    }
    assert_nothing_stored(&app).await;

    // The mapping corrected by hand (multipart with `meta`, as the dashboard sends it):
    // the unknown column becomes M4, and M1/M2 are swapped.
    let meta = json!({"columns": {
        "time": "Zeit [ms]", "M1": "I2 [mA]", "M2": "I1 [mA]",
        "M3": "I3 [mA]", "M4": "Kanal X [mA]"}});
    let (content_type, multipart) = multipart_body(&[
        Part {
            name: "file",
            filename: Some("messung.csv"),
            content_type: Some("text/csv"),
            data: &file,
        },
        Part {
            name: "meta",
            filename: None,
            content_type: Some("application/json"),
            data: meta.to_string().as_bytes(),
        },
    ]);
    let answer = app
        .post_raw("/api/experiments/preview", &content_type, multipart)
        .await;
    assert_eq!(answer.status, 200, "{}", answer.text);
    let body = answer.json();
    assert_eq!(body["columns"], meta["columns"]);
    assert_eq!(
        body["channels"],
        json!(["t_s", "M1_a", "M2_a", "M3_a", "M4_a"])
    );
    let rows = body["rows"].as_array().unwrap();
    for (k, row) in rows.iter().enumerate() {
        close(&row["M1"], current_a(k, 2), &format!("rows[{k}].M1"));
        close(&row["M2"], current_a(k, 1), &format!("rows[{k}].M2"));
        close(&row["M4"], current_a(k, 4), &format!("rows[{k}].M4"));
    }
    assert_nothing_stored(&app).await;
}

#[tokio::test]
async fn a_bad_file_is_the_uploads_422_with_line_and_column_and_stores_nothing() {
    let app = spawn_app();
    let text = String::from_utf8(german_log()).unwrap();
    // Line 6 (comment, header, three rows before it): the third cell is not a number.
    let lines: Vec<&str> = text.split("\r\n").collect();
    let mut cells: Vec<String> = lines[5].split(';').map(str::to_string).collect();
    cells[2] = "zwölf".into();
    let bad_line = cells.join(";");
    let bad = lines
        .iter()
        .enumerate()
        .map(|(k, l)| if k == 5 { bad_line.as_str() } else { l })
        .collect::<Vec<_>>()
        .join("\r\n");
    let file = bad.into_bytes();
    let preview = app
        .post_raw("/api/experiments/preview", "text/csv", file.clone())
        .await;
    let upload = app.upload_csv(&file, "").await;
    assert_eq!(preview.status, 422, "{}", preview.text);
    assert_eq!(preview.error_code(), "invalid_csv");
    let details = &preview.json()["error"]["details"];
    assert_eq!(details["line"], 6, "{details}");
    assert_eq!(details["column"], 3, "{details}");
    assert_eq!(details["column_name"], "I2 [mA]", "{details}");
    assert_eq!(
        preview.json(),
        upload.json(),
        "the same error as the upload"
    );
    // A role the parser does not know, in the mapping: the upload's 422 too.
    let answer = app
        .post_raw(
            "/api/experiments/preview?columns=speed:Kanal%20X%20%5BmA%5D",
            "text/csv",
            german_log(),
        )
        .await;
    assert_eq!(answer.status, 422, "{}", answer.text);
    // JSON is read as a JSON log (issue 25): an object with no time column is the
    // upload's 422, naming the format; a media type of no log is 415 like the upload.
    let answer = app.post_json("/api/experiments/preview", &json!({})).await;
    assert_eq!(answer.status, 422, "{}", answer.text);
    assert!(answer.text.contains("JSON"), "{}", answer.text);
    let answer = app
        .post_raw("/api/experiments/preview", "image/png", german_log())
        .await;
    assert_eq!(answer.status, 415, "{}", answer.text);
    assert_nothing_stored(&app).await;
}

/// A long log's preview carries a plot of every channel: at most 1500 rows, each one a row
/// of the file in SI units, every channel's extremes and the first and last rows kept.
#[tokio::test]
async fn a_long_logs_preview_plots_every_channel_downsampled_with_its_extremes() {
    let app = spawn_app();
    let n = 20_000usize;
    let value = |k: usize, m: usize| -> f64 {
        // mA, with one spike per channel at a row of its own.
        let spike = if k == 1234 * m { 9000.0 } else { 0.0 };
        ((k * (3 + m)) % 997) as f64 - 500.0 + spike
    };
    let mut text = String::from("time [ms],M1 [mA],M2 [mA],M3 [mA],M4 [mA],total [mA]\n");
    for k in 0..n {
        text.push_str(&k.to_string());
        let mut total = 0.0;
        for m in 1..=4 {
            text.push_str(&format!(",{}", value(k, m)));
            total += value(k, m);
        }
        text.push_str(&format!(",{total}\n"));
    }
    let answer = app
        .post_raw("/api/experiments/preview", "text/csv", text.into_bytes())
        .await;
    assert_eq!(answer.status, 200, "{}", answer.text);
    let plot = &answer.json()["plot"];
    assert_eq!(
        plot["columns"],
        json!(["t_s", "M1_a", "M2_a", "M3_a", "M4_a", "total_a"])
    );
    assert_eq!(plot["total_samples"], n as u64);
    let t: Vec<f64> = serde_json::from_value(plot["data"]["t_s"].clone()).unwrap();
    assert!(t.len() <= 1500 && t.len() > 500, "{} rows", t.len());
    assert_eq!(t[0], 0.0);
    close(&json!(t[t.len() - 1]), (n - 1) as f64 / 1000.0, "last row");
    assert!(t.windows(2).all(|w| w[0] < w[1]), "rows in time order");
    for m in 1..=4 {
        let got: Vec<f64> =
            serde_json::from_value(plot["data"][format!("M{m}_a")].clone()).unwrap();
        for (i, &ti) in t.iter().enumerate() {
            let k = (ti * 1000.0).round() as usize;
            close(
                &json!(got[i]),
                value(k, m) / 1000.0,
                &format!("M{m} at row {k}"),
            );
        }
        let all: Vec<f64> = (0..n).map(|k| value(k, m) / 1000.0).collect();
        let max = all.iter().cloned().fold(f64::MIN, f64::max);
        let min = all.iter().cloned().fold(f64::MAX, f64::min);
        assert_eq!(
            got.iter().cloned().fold(f64::MIN, f64::max),
            max,
            "M{m}'s peak kept"
        );
        assert_eq!(
            got.iter().cloned().fold(f64::MAX, f64::min),
            min,
            "M{m}'s minimum kept"
        );
    }
    // The total is the sum of the motors in every plotted row, as in the file.
    let total: Vec<f64> = serde_json::from_value(plot["data"]["total_a"].clone()).unwrap();
    for (i, &ti) in t.iter().enumerate() {
        let k = (ti * 1000.0).round() as usize;
        let sum: f64 = (1..=4).map(|m| value(k, m) / 1000.0).sum();
        close(&json!(total[i]), sum, &format!("total at row {k}"));
    }
    assert_nothing_stored(&app).await;
}
