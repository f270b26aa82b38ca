//! `GET /api/validations/{id}/series`: the two sides a validation compared, after lag,
//! offset removal and filter. The statistics recomputed from the full series are the
//! validation's own; `max_points` keeps the ends and the peaks; CSV carries the same
//! numbers; unknown validations, bad queries and deleted runs are refused.

use crate::common;

use common::*;
use serde_json::{Value, json};

/// A run's time stamps and motor currents i1..i4, from its series download.
async fn run_currents(app: &TestApp, run_id: &str) -> (Vec<f64>, Vec<Vec<f64>>) {
    let answer = app.get(&format!("/api/runs/{run_id}/series")).await;
    assert_eq!(answer.status, 200, "{}", answer.text);
    let series = answer.json();
    let t = column(&series, "t_s");
    let currents = (1..=4).map(|m| column(&series, &format!("i{m}"))).collect();
    (t, currents)
}

fn column(series: &Value, name: &str) -> Vec<f64> {
    series["data"][name]
        .as_array()
        .unwrap_or_else(|| panic!("no column {name} in {series}"))
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect()
}

/// A finished run, a log of it at 500 Hz that starts 0.25 s late (offset only before),
/// scaled by 1.2 with per-motor offsets and a small ripple, and the validation of the two
/// with offset removal and a 10 ms filter: (run id, validation).
async fn validated(app: &TestApp) -> (String, Value) {
    let run_id = app.done_scenario_run("paperC-omni-square", 1000.0).await;
    let (t, currents) = run_currents(app, &run_id).await;
    let offsets_a = [0.31, -0.12, 0.05, 0.2];
    let (dt_log, lag_samples) = (0.002, 125);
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
            let ripple = 0.01 * ((j * 7 + m) % 5) as f64;
            text.push_str(&format!(",{}", 1.2 * sim + offsets_a[m] + ripple));
        }
        text.push('\n');
    }
    let upload = app.upload_csv(text.as_bytes(), "").await;
    assert_eq!(upload.status, 201, "{}", upload.text);
    let experiment_id = upload.json()["id"].as_str().unwrap().to_string();
    let answer = app
        .post_json(
            "/api/validations",
            &json!({
                "run_id": run_id,
                "experiment_id": experiment_id,
                "options": {"remove_offset": true, "idle_window_s": [0.0, 0.2], "filter_window_s": 0.01}
            }),
        )
        .await;
    assert_eq!(answer.status, 201, "{}", answer.text);
    (run_id, answer.json())
}

fn mean(x: impl Iterator<Item = f64>) -> f64 {
    let (mut sum, mut n) = (0.0, 0usize);
    for v in x {
        sum += v;
        n += 1;
    }
    sum / n as f64
}

#[tokio::test]
async fn the_series_of_a_validation_gives_back_its_rmse_mae_bias_and_balance() {
    let app = spawn_app();
    let (_, v) = validated(&app).await;
    let id = v["id"].as_str().unwrap();
    let answer = app.get(&format!("/api/validations/{id}/series")).await;
    assert_eq!(answer.status, 200, "{}", answer.text);
    let s = answer.json();
    assert_eq!(s["validation_id"], id);
    assert_eq!(s["lag_s"], v["lag_s"]);
    assert_eq!(s["downsampled"], false);
    assert_eq!(s["samples"], v["samples"]);
    assert_eq!(s["total_samples"], v["samples"]);
    let mut want = vec!["t_s".to_string()];
    for m in 1..=4 {
        want.push(format!("M{m}_measured_a"));
        want.push(format!("M{m}_simulated_a"));
    }
    want.extend(["total_measured_a".into(), "total_simulated_a".into()]);
    let columns: Vec<String> = s["columns"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c.as_str().unwrap().to_string())
        .collect();
    assert_eq!(columns, want);
    let t = column(&s, "t_s");
    assert_eq!(t.len() as u64, v["samples"].as_u64().unwrap());
    assert!(t.windows(2).all(|w| w[0] < w[1]));
    assert!((t[t.len() - 1] - t[0] - v["overlap_s"].as_f64().unwrap()).abs() < 1e-9);
    for (m, row) in v["motors"].as_array().unwrap().iter().enumerate() {
        let meas = column(&s, &format!("M{}_measured_a", m + 1));
        let sim = column(&s, &format!("M{}_simulated_a", m + 1));
        assert_eq!(meas.len(), t.len());
        assert_eq!(sim.len(), t.len());
        let d = || sim.iter().zip(&meas).map(|(s, m)| s - m);
        let rmse = mean(d().map(|d| d * d)).sqrt();
        let close = |got: f64, key: &str| {
            let want = row[key].as_f64().unwrap();
            assert!(
                (got - want).abs() <= 1e-9,
                "M{} {key}: {got} from the series, {want} in the validation",
                m + 1
            );
        };
        close(rmse, "rmse_a");
        close(mean(d().map(f64::abs)), "mae_a");
        close(mean(d()), "bias_a");
        close(mean(meas.iter().map(|v| v.abs())), "measured_mean_abs_a");
        close(mean(sim.iter().map(|v| v.abs())), "simulated_mean_abs_a");
        let (ms, mm) = (mean(sim.iter().copied()), mean(meas.iter().copied()));
        let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
        for (s, m) in sim.iter().zip(&meas) {
            sxy += (s - ms) * (m - mm);
            sxx += (s - ms) * (s - ms);
            syy += (m - mm) * (m - mm);
        }
        close(sxy / (sxx.sqrt() * syy.sqrt()), "pearson");
    }
    // The totals are Σ|I| of each side: their means are the validation's totals.
    for (col, key) in [
        ("total_measured_a", "measured_mean_abs_a"),
        ("total_simulated_a", "simulated_mean_abs_a"),
    ] {
        let got = mean(column(&s, col).into_iter());
        let want = v["total"][key].as_f64().unwrap();
        assert!((got - want).abs() <= 1e-9, "{col}: {got} vs {want}");
    }
}

#[tokio::test]
async fn a_downsampled_or_csv_series_keeps_the_ends_the_peaks_and_the_numbers() {
    let app = spawn_app();
    let (_, v) = validated(&app).await;
    let id = v["id"].as_str().unwrap();
    let full = app
        .get(&format!("/api/validations/{id}/series"))
        .await
        .json();
    let small = app
        .get(&format!("/api/validations/{id}/series?max_points=200"))
        .await;
    assert_eq!(small.status, 200, "{}", small.text);
    let small = small.json();
    assert_eq!(small["downsampled"], true);
    assert_eq!(small["total_samples"], full["samples"]);
    let n = small["samples"].as_u64().unwrap() as usize;
    assert!(n <= 200 && n > 100, "{n}");
    let (t_full, t_small) = (column(&full, "t_s"), column(&small, "t_s"));
    assert_eq!(t_small.len(), n);
    assert_eq!(t_small[0], t_full[0]);
    assert_eq!(t_small[n - 1], t_full[t_full.len() - 1]);
    for name in full["columns"].as_array().unwrap() {
        let name = name.as_str().unwrap();
        let (a, b) = (column(&full, name), column(&small, name));
        let max = |x: &[f64]| x.iter().copied().fold(f64::MIN, f64::max);
        let min = |x: &[f64]| x.iter().copied().fold(f64::MAX, f64::min);
        assert_eq!(max(&a), max(&b), "{name}: the peak is kept");
        assert_eq!(min(&a), min(&b), "{name}: the trough is kept");
    }

    let csv = app
        .get_bytes(&format!("/api/validations/{id}/series?format=csv"))
        .await;
    assert_eq!(csv.status, 200);
    assert_eq!(csv.headers["content-type"], "text/csv; charset=utf-8");
    let text = String::from_utf8(csv.body).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let names: Vec<&str> = full["columns"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c.as_str().unwrap())
        .collect();
    assert_eq!(header, names);
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), t_full.len());
    for (c, name) in names.iter().enumerate() {
        let col = column(&full, name);
        for (k, row) in rows.iter().enumerate() {
            assert!(
                (row[c] - col[k]).abs() <= 1e-12 * col[k].abs().max(1.0),
                "{name}[{k}]"
            );
        }
    }
}

/// A zoom window (`from_s`, `to_s`, as on a run's series): exactly the full series' rows
/// inside it, downsampled within it by `max_points`; a reversed window is a 400 at `from_s`.
#[tokio::test]
async fn a_zoom_window_gives_the_rows_inside_it() {
    let app = spawn_app();
    let (_, v) = validated(&app).await;
    let id = v["id"].as_str().unwrap();
    let full = app
        .get(&format!("/api/validations/{id}/series"))
        .await
        .json();
    let t_full = column(&full, "t_s");
    let (lo, hi) = (t_full[0] + 1.0, t_full[0] + 2.5);
    let answer = app
        .get(&format!(
            "/api/validations/{id}/series?from_s={lo}&to_s={hi}"
        ))
        .await;
    assert_eq!(answer.status, 200, "{}", answer.text);
    let zoom = answer.json();
    let inside: Vec<usize> = (0..t_full.len())
        .filter(|&k| t_full[k] >= lo && t_full[k] <= hi)
        .collect();
    assert!(inside.len() > 100, "{}", inside.len());
    assert_eq!(zoom["samples"].as_u64().unwrap() as usize, inside.len());
    assert_eq!(
        zoom["total_samples"].as_u64().unwrap() as usize,
        inside.len()
    );
    for name in full["columns"].as_array().unwrap() {
        let name = name.as_str().unwrap();
        let (a, b) = (column(&full, name), column(&zoom, name));
        let expected: Vec<f64> = inside.iter().map(|&k| a[k]).collect();
        assert_eq!(b, expected, "{name}");
    }
    let small = app
        .get(&format!(
            "/api/validations/{id}/series?from_s={lo}&to_s={hi}&max_points=50"
        ))
        .await
        .json();
    assert_eq!(small["downsampled"], true);
    let t_small = column(&small, "t_s");
    assert!(t_small.len() <= 50, "{}", t_small.len());
    assert_eq!(t_small[0], t_full[inside[0]]);
    assert_eq!(t_small[t_small.len() - 1], t_full[*inside.last().unwrap()]);
    let reversed = app
        .get(&format!(
            "/api/validations/{id}/series?from_s={hi}&to_s={lo}"
        ))
        .await;
    assert_eq!(reversed.status, 400, "{}", reversed.text);
    assert_eq!(reversed.error_path(), "from_s");
}

#[tokio::test]
async fn the_series_of_an_unknown_validation_or_of_a_deleted_run_is_not_found() {
    let app = spawn_app();
    let unknown = "0190d4a8-0000-7000-8000-000000000000";
    let answer = app.get(&format!("/api/validations/{unknown}/series")).await;
    assert_eq!(answer.status, 404, "{}", answer.text);
    let (run_id, v) = validated(&app).await;
    let id = v["id"].as_str().unwrap();
    let answer = app
        .get(&format!("/api/validations/{id}/series?format=xml"))
        .await;
    assert_eq!(answer.status, 400, "{}", answer.text);
    assert_eq!(answer.error_path(), "format");
    let answer = app
        .get(&format!("/api/validations/{id}/series?max_points=ten"))
        .await;
    assert_eq!(answer.status, 400, "{}", answer.text);
    assert_eq!(app.delete(&format!("/api/runs/{run_id}")).await.status, 204);
    let answer = app.get(&format!("/api/validations/{id}/series")).await;
    assert_eq!(answer.status, 404, "{}", answer.text);
    assert_eq!(answer.error_path(), "run_id");
    // The validation itself stays readable.
    assert_eq!(app.get(&format!("/api/validations/{id}")).await.status, 200);
}

#[tokio::test]
async fn a_validation_figure_overlays_measured_and_simulated_per_motor_and_goes_with_its_run() {
    let app = spawn_app();
    let (run_id, v) = validated(&app).await;
    let id = v["id"].as_str().unwrap();
    let svg = app
        .get_bytes(&format!("/api/validations/{id}/figures/currents"))
        .await;
    assert_eq!(svg.status, 200);
    assert_eq!(svg.headers["content-type"], "image/svg+xml");
    let text = String::from_utf8(svg.body).expect("SVG is text");
    assert!(text.starts_with("<svg"), "{}", &text[..80.min(text.len())]);
    for label in [
        "time [s]",
        "current [A]",
        "M1 measured",
        "M4 simulated",
        "lag",
    ] {
        assert!(text.contains(label), "the figure shows {label}");
    }
    let total = app
        .get_bytes(&format!(
            "/api/validations/{id}/figures/total?format=png&width_px=900&height_px=600&download=1"
        ))
        .await;
    assert_eq!(total.status, 200);
    assert_eq!(&total.body[..8], b"\x89PNG\r\n\x1a\n");
    // IHDR: width and height, big-endian, right after the signature and chunk header.
    let width = u32::from_be_bytes(total.body[16..20].try_into().unwrap());
    let height = u32::from_be_bytes(total.body[20..24].try_into().unwrap());
    assert_eq!((width, height), (900, 600));
    assert!(
        total.headers["content-disposition"]
            .to_str()
            .unwrap()
            .contains(&format!("validation-{id}-total.png"))
    );
    let unknown = app
        .get(&format!("/api/validations/{id}/figures/spectrum"))
        .await;
    assert_eq!(unknown.status, 404, "{}", unknown.text);
    assert!(unknown.text.contains("currents"), "{}", unknown.text);
    assert_eq!(app.delete(&format!("/api/runs/{run_id}")).await.status, 204);
    let gone = app
        .get(&format!("/api/validations/{id}/figures/currents"))
        .await;
    assert_eq!(gone.status, 404, "{}", gone.text);
}

#[tokio::test]
async fn validations_are_listed_newest_first_in_pages() {
    let app = spawn_app();
    let (_, first) = validated(&app).await;
    let (_, second) = validated(&app).await;
    let page = app.get("/api/validations?limit=1").await;
    assert_eq!(page.status, 200, "{}", page.text);
    let page = page.json();
    assert_eq!(page["items"][0], second);
    let cursor = page["next_cursor"].as_str().expect("a second page");
    let rest = app
        .get(&format!("/api/validations?limit=1&cursor={cursor}"))
        .await
        .json();
    assert_eq!(rest["items"][0], first);
    assert!(rest["next_cursor"].is_null());
    let bad = app.get("/api/validations?cursor=abc").await;
    assert_eq!(bad.status, 400);
    assert_eq!(bad.error_path(), "cursor");
}
