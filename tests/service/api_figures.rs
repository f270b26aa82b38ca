//! Figures of runs, comparisons and experiments over HTTP (SVG with the axis labels, units
//! and legend; PNG of the asked size that decodes), their errors, and the zoom windows of
//! the run and experiment series.

use crate::common;

use std::time::Duration;

use common::*;
use serde_json::{Value, json};

const PNG_SIGNATURE: &[u8] = b"\x89PNG\r\n\x1a\n";

/// (name, texts its SVG must contain) of a quasi-static paper C Mecanum run.
const RUN_FIGURES: [(&str, &[&str]); 6] = [
    (
        "path",
        &["x [m]", "y [m]", "path (quasi-static: actual = reference)"],
    ),
    (
        "currents",
        &[
            "time [s]",
            "current [A]",
            "M1 simulated",
            "M2 simulated",
            "M3 simulated",
            "M4 simulated",
        ],
    ),
    ("power", &["time [s]", "power [W]", "total input power p"]),
    ("energy", &["time [s]", "energy [J]", "cumulative energy"]),
    (
        "wheel_speeds",
        &["time [s]", "wheel speed [rad/s]", "\nM1\n", "\nM4\n"],
    ),
    ("torques", &["time [s]", "torque [N·m]", "\nM1\n", "\nM4\n"]),
];

fn assert_svg(answer: &RawAnswer, texts: &[&str], what: &str) {
    assert_eq!(
        answer.status,
        200,
        "{what}: {}",
        String::from_utf8_lossy(&answer.body)
    );
    assert_eq!(answer.headers["content-type"], "image/svg+xml", "{what}");
    let svg = std::str::from_utf8(&answer.body).expect("an SVG is UTF-8");
    assert!(
        svg.starts_with("<svg"),
        "{what}: {}",
        &svg[..svg.len().min(80)]
    );
    assert!(svg.trim_end().ends_with("</svg>"), "{what}");
    for text in texts {
        assert!(svg.contains(text), "{what}: no `{text}` in the SVG");
    }
}

/// Decodes a PNG answer; its width and height.
fn png_size(answer: &RawAnswer, what: &str) -> (u32, u32) {
    assert_eq!(
        answer.status,
        200,
        "{what}: {}",
        String::from_utf8_lossy(&answer.body)
    );
    assert_eq!(answer.headers["content-type"], "image/png", "{what}");
    assert!(answer.body.starts_with(PNG_SIGNATURE), "{what}");
    let decoder = png::Decoder::new(std::io::Cursor::new(&answer.body));
    let mut reader = decoder.read_info().expect("a PNG header");
    let mut pixels = vec![0; reader.output_buffer_size().expect("a frame size")];
    reader.next_frame(&mut pixels).expect("the PNG decodes");
    assert!(pixels.iter().any(|&b| b < 128), "{what}: the PNG is blank");
    (reader.info().width, reader.info().height)
}

#[tokio::test]
async fn every_run_figure_is_an_svg_with_units_and_legend_and_a_png_of_the_asked_size() {
    let app = spawn_app();
    let id = app.done_scenario_run("paperC-mecanum-square", 200.0).await;
    for (name, texts) in RUN_FIGURES {
        let svg = app
            .get_bytes(&format!("/api/runs/{id}/figures/{name}"))
            .await;
        assert_svg(&svg, texts, name);
        assert!(svg.headers.get("content-disposition").is_none(), "{name}");
        let png = app
            .get_bytes(&format!("/api/runs/{id}/figures/{name}?format=png"))
            .await;
        assert_eq!(png_size(&png, name), (1600, 1000), "{name}: default size");
    }
    let png = app
        .get_bytes(&format!(
            "/api/runs/{id}/figures/currents?format=png&width_px=640&height_px=400"
        ))
        .await;
    assert_eq!(png_size(&png, "640x400"), (640, 400));
    let svg = app
        .get_bytes(&format!(
            "/api/runs/{id}/figures/power?width_px=1000&height_px=300"
        ))
        .await;
    let text = String::from_utf8_lossy(&svg.body).to_string();
    assert!(
        text.contains("width=\"1000\"") && text.contains("height=\"300\""),
        "{}",
        &text[..200]
    );
}

#[tokio::test]
async fn a_dynamic_runs_path_draws_the_reference_and_the_actual_path() {
    let app = spawn_app();
    let id = app
        .create_run(
            &json!({"scenario": "paperC-mecanum-square", "model": "dynamic", "sample_hz": 200.0}),
        )
        .await;
    let run = app.wait_finished(&id, Duration::from_secs(60)).await;
    assert!(run.contains("\"status\":\"done\""), "{run}");
    let svg = app.get_bytes(&format!("/api/runs/{id}/figures/path")).await;
    assert_svg(
        &svg,
        &["x [m]", "y [m]", "\nreference\n", "\nactual\n"],
        "dynamic path",
    );
}

#[tokio::test]
async fn the_same_run_gives_byte_identical_figures_and_downloads_name_the_file() {
    let app = spawn_app();
    // Two runs of one request: equal figures without the cache's help.
    let a = app.done_scenario_run("paperC-omni-square", 100.0).await;
    let b = app.done_scenario_run("paperC-omni-square", 100.0).await;
    for name in ["currents", "path", "energy"] {
        let fa = app
            .get_bytes(&format!("/api/runs/{a}/figures/{name}"))
            .await;
        let fb = app
            .get_bytes(&format!("/api/runs/{b}/figures/{name}"))
            .await;
        assert_eq!(fa.status, 200);
        assert!(fa.body == fb.body, "{name}: the SVGs differ");
        let again = app
            .get_bytes(&format!("/api/runs/{a}/figures/{name}"))
            .await;
        assert!(again.body == fa.body, "{name}: the cached SVG differs");
    }
    let png = app
        .get_bytes(&format!(
            "/api/runs/{a}/figures/power?format=png&download=1"
        ))
        .await;
    assert_eq!(png.status, 200);
    assert_eq!(
        png.headers["content-disposition"],
        format!("attachment; filename=\"run-{a}-power.png\"").as_str()
    );
    let svg = app
        .get_bytes(&format!("/api/runs/{a}/figures/path?download=1"))
        .await;
    assert_eq!(
        svg.headers["content-disposition"],
        format!("attachment; filename=\"run-{a}-path.svg\"").as_str()
    );
}

#[tokio::test]
async fn unknown_figures_and_runs_are_404_and_a_run_not_done_is_409() {
    let app = spawn_app_with(|c| c.workers = Some(0));
    let id = app
        .create_run(&json!({"scenario": "paperC-omni-square", "sample_hz": 50.0}))
        .await;
    let answer = app.get(&format!("/api/runs/{id}/figures/voltage")).await;
    assert_eq!(answer.status, 404, "{}", answer.text);
    assert_eq!(answer.error_code(), "unknown_figure");
    let known = answer.json()["error"]["details"]["known"].clone();
    assert_eq!(
        known,
        json!([
            "path",
            "currents",
            "power",
            "energy",
            "wheel_speeds",
            "torques"
        ])
    );
    assert!(
        answer.json()["error"]["message"]
            .as_str()
            .unwrap()
            .contains("path, currents, power, energy, wheel_speeds, torques")
    );
    let answer = app.get(&format!("/api/runs/{id}/figures/power")).await;
    assert_eq!(answer.status, 409, "{}", answer.text);
    assert_eq!(answer.error_code(), "run_not_done");
    let answer = app.get("/api/runs/no-such-run/figures/power").await;
    assert_eq!(answer.status, 404);
    assert_eq!(answer.error_code(), "not_found");
    let answer = app.get("/api/comparisons/nope/figures/power").await;
    assert_eq!(answer.status, 404);
    let answer = app.get("/api/comparisons/nope/figures/torques").await;
    assert_eq!(answer.error_code(), "unknown_figure");
    let answer = app.get("/api/experiments/nope/figures/currents").await;
    assert_eq!(answer.status, 404);
    assert_eq!(answer.error_code(), "not_found");
}

#[tokio::test]
async fn bad_figure_parameters_name_themselves() {
    let app = spawn_app();
    let id = app.done_scenario_run("paperC-omni-square", 50.0).await;
    for (query, status, path) in [
        ("width_px=10", 422, "width_px"),
        ("width_px=100000", 422, "width_px"),
        ("height_px=-4", 422, "height_px"),
        ("height_px=tall", 400, "height_px"),
        ("format=gif", 400, "format"),
        ("download=maybe", 400, "download"),
        ("from_s=5&to_s=1", 400, "from_s"),
    ] {
        let answer = app
            .get(&format!("/api/runs/{id}/figures/power?{query}"))
            .await;
        assert_eq!(answer.status, status, "{query}: {}", answer.text);
        assert_eq!(answer.error_path(), path, "{query}");
    }
    let answer = app
        .get(&format!("/api/runs/{id}/figures/power?colour=red"))
        .await;
    assert_eq!(answer.status, 400, "{}", answer.text);
}

async fn wait_comparison(app: &TestApp, id: &str) -> Value {
    let start = std::time::Instant::now();
    loop {
        let answer = app.get(&format!("/api/comparisons/{id}")).await;
        assert_eq!(answer.status, 200, "{}", answer.text);
        let body = answer.json();
        if body["status"] != "queued" && body["status"] != "running" {
            return body;
        }
        assert!(start.elapsed() < Duration::from_secs(60), "{body}");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
}

#[tokio::test]
async fn comparison_figures_overlay_every_run_with_robot_architecture_and_mode() {
    let app = spawn_app();
    let answer = app
        .post_json(
            "/api/comparisons",
            &json!({"scenario": "paperC-omni-square", "sample_hz": 100.0,
                    "robots": ["paperC-omni-square", "paperC-mecanum-square"]}),
        )
        .await;
    assert_eq!(answer.status, 202, "{}", answer.text);
    let id = answer.json()["id"].as_str().unwrap().to_string();
    let early = app
        .get(&format!("/api/comparisons/{id}/figures/power"))
        .await;
    assert!([200, 409].contains(&early.status), "{}", early.text);
    let comparison = wait_comparison(&app, &id).await;
    assert_eq!(comparison["status"], "done", "{comparison}");
    let legend = [
        "paperC-omni-square (omni, omni)",
        "paperC-mecanum-square (mecanum, omni)",
    ];
    for (name, label) in [
        ("power", "power [W]"),
        ("currents", "total |current| [A]"),
        ("energy", "energy [J]"),
        ("path", "y [m]"),
    ] {
        let svg = app
            .get_bytes(&format!("/api/comparisons/{id}/figures/{name}"))
            .await;
        let mut texts = vec![label];
        texts.extend(legend);
        assert_svg(&svg, &texts, name);
    }
    let png = app
        .get_bytes(&format!(
            "/api/comparisons/{id}/figures/energy?format=png&download=1"
        ))
        .await;
    assert_eq!(png_size(&png, "comparison energy"), (1600, 1000));
    assert_eq!(
        png.headers["content-disposition"],
        format!("attachment; filename=\"comparison-{id}-energy.png\"").as_str()
    );
}

#[tokio::test]
async fn a_comparison_with_runs_still_queued_has_no_figures_yet() {
    let app = spawn_app_with(|c| c.workers = Some(0));
    let answer = app
        .post_json(
            "/api/comparisons",
            &json!({"scenario": "paperC-omni-square", "robots": ["paperC-omni-square"]}),
        )
        .await;
    let id = answer.json()["id"].as_str().unwrap().to_string();
    let answer = app
        .get(&format!("/api/comparisons/{id}/figures/path"))
        .await;
    assert_eq!(answer.status, 409, "{}", answer.text);
    assert_eq!(answer.error_code(), "comparison_not_done");
}

/// A measured log of four motors: `rows` samples at 1 kHz with a spike at `spike`.
fn motor_log(rows: usize, spike: usize) -> Vec<u8> {
    let mut csv = String::from("time_s,M1,M2,M3,M4\n");
    for k in 0..rows {
        let t = k as f64 * 1e-3;
        let m1 = if k == spike { 9.5 } else { (t * 5.0).sin() };
        csv.push_str(&format!(
            "{t},{m1},{},{},{}\n",
            (t * 3.0).cos(),
            0.5 - (t * 2.0).sin(),
            0.1 * (k % 10) as f64
        ));
    }
    csv.into_bytes()
}

#[tokio::test]
async fn an_experiment_figure_draws_each_measured_channel() {
    let app = spawn_app();
    let answer = app.upload_csv(&motor_log(3000, 1234), "name=bench").await;
    assert_eq!(answer.status, 201, "{}", answer.text);
    let id = answer.json()["id"].as_str().unwrap().to_string();
    let svg = app
        .get_bytes(&format!("/api/experiments/{id}/figures/currents"))
        .await;
    assert_svg(
        &svg,
        &[
            "time [s]",
            "current [A]",
            "M1 measured",
            "M4 measured",
            "bench",
        ],
        "experiment",
    );
    let png = app
        .get_bytes(&format!(
            "/api/experiments/{id}/figures/currents?format=png&width_px=1200&height_px=900"
        ))
        .await;
    assert_eq!(png_size(&png, "experiment png"), (1200, 900));
    let answer = app
        .get(&format!("/api/experiments/{id}/figures/power"))
        .await;
    assert_eq!(answer.status, 404);
    assert_eq!(
        answer.json()["error"]["details"]["known"],
        json!(["currents"])
    );
}

fn numbers(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap_or_else(|| panic!("not an array: {v}"))
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

#[tokio::test]
async fn a_windowed_series_stays_in_its_window_keeps_its_ends_and_peaks_and_fits_max_points() {
    let app = spawn_app();
    let id = app.done_scenario_run("paperC-mecanum-square", 1000.0).await;
    let full = app.get(&format!("/api/runs/{id}/series")).await.json();
    let t_full = numbers(&full["data"]["t_s"]);
    let (from_s, to_s) = (2.0, 4.25);
    let inside: Vec<usize> = (0..t_full.len())
        .filter(|&k| t_full[k] >= from_s && t_full[k] <= to_s)
        .collect();
    assert!(inside.len() > 2000, "{}", inside.len());
    let answer = app
        .get(&format!(
            "/api/runs/{id}/series?from_s={from_s}&to_s={to_s}&max_points=200"
        ))
        .await;
    assert_eq!(answer.status, 200, "{}", answer.text);
    let zoom = answer.json();
    let t = numbers(&zoom["data"]["t_s"]);
    assert!(t.len() <= 200, "{} samples", t.len());
    assert_eq!(zoom["samples"], t.len());
    assert_eq!(zoom["total_samples"], inside.len(), "samples in the window");
    assert_eq!(zoom["downsampled"], true);
    assert!(t.iter().all(|&v| (from_s..=to_s).contains(&v)), "{t:?}");
    assert_eq!(
        t.first(),
        Some(&t_full[inside[0]]),
        "the window's first sample"
    );
    assert_eq!(t.last(), Some(&t_full[*inside.last().unwrap()]), "its last");
    for column in full["columns"].as_array().unwrap() {
        let name = column.as_str().unwrap();
        let values = numbers(&full["data"][name]);
        let window: Vec<f64> = inside.iter().map(|&k| values[k]).collect();
        let got = numbers(&zoom["data"][name]);
        let max = window.iter().cloned().fold(f64::MIN, f64::max);
        let min = window.iter().cloned().fold(f64::MAX, f64::min);
        assert!(
            got.contains(&max),
            "{name}: the window's peak {max} is missing"
        );
        assert!(
            got.contains(&min),
            "{name}: the window's minimum {min} is missing"
        );
    }
    // Without max_points the window is whole; CSV takes the same window.
    let whole = app
        .get(&format!(
            "/api/runs/{id}/series?from_s={from_s}&to_s={to_s}"
        ))
        .await
        .json();
    assert_eq!(whole["samples"], inside.len());
    assert_eq!(whole["downsampled"], false);
    let csv = app
        .get(&format!(
            "/api/runs/{id}/series?format=csv&from_s={from_s}&to_s={to_s}"
        ))
        .await;
    assert_eq!(csv.status, 200);
    assert_eq!(csv.text.lines().count(), inside.len() + 1);
    // An open end.
    let tail = app
        .get(&format!("/api/runs/{id}/series?from_s=9.5"))
        .await
        .json();
    let t_tail = numbers(&tail["data"]["t_s"]);
    assert_eq!(t_tail.last(), t_full.last());
    assert!(t_tail.iter().all(|&v| v >= 9.5));
}

#[tokio::test]
async fn bad_series_windows_are_400_at_the_parameter() {
    let app = spawn_app();
    let id = app.done_scenario_run("paperC-omni-square", 50.0).await;
    for (query, path) in [
        ("from_s=3&to_s=2", "from_s"),
        ("from_s=NaN", "from_s"),
        ("to_s=inf", "to_s"),
        ("to_s=later", "to_s"),
        ("max_points=-5", "max_points"),
    ] {
        let answer = app.get(&format!("/api/runs/{id}/series?{query}")).await;
        assert_eq!(answer.status, 400, "{query}: {}", answer.text);
        assert_eq!(answer.error_path(), path, "{query}");
    }
}

#[tokio::test]
async fn an_experiment_series_honours_max_points_and_the_window() {
    let app = spawn_app();
    let rows = 5000;
    let spike = 3210;
    let answer = app.upload_csv(&motor_log(rows, spike), "").await;
    assert_eq!(answer.status, 201, "{}", answer.text);
    let id = answer.json()["id"].as_str().unwrap().to_string();
    let all = app
        .get(&format!("/api/experiments/{id}/series"))
        .await
        .json();
    assert_eq!(all["samples"], rows);
    assert_eq!(all["total_samples"], rows);
    assert_eq!(all["downsampled"], false);
    let small = app
        .get(&format!("/api/experiments/{id}/series?max_points=100"))
        .await;
    assert_eq!(small.status, 200, "{}", small.text);
    let small = small.json();
    let t = numbers(&small["data"]["t_s"]);
    assert!(t.len() <= 100, "{}", t.len());
    assert_eq!(small["samples"], t.len());
    assert_eq!(small["total_samples"], rows);
    assert_eq!(small["downsampled"], true);
    assert_eq!(t.first(), Some(&0.0));
    assert_eq!(t.last(), Some(&((rows - 1) as f64 * 1e-3)));
    assert!(
        numbers(&small["data"]["M1_a"]).contains(&9.5),
        "the spike is kept"
    );
    let window = app
        .get(&format!(
            "/api/experiments/{id}/series?from_s=3&to_s=3.5&max_points=60"
        ))
        .await
        .json();
    let t = numbers(&window["data"]["t_s"]);
    assert!(
        t.len() <= 60 && t.iter().all(|&v| (3.0..=3.5).contains(&v)),
        "{t:?}"
    );
    let expected = (0..rows)
        .map(|k| k as f64 * 1e-3)
        .filter(|t| (3.0..=3.5).contains(t))
        .count();
    assert_eq!(window["total_samples"], expected);
    assert!((t[0] - 3.0).abs() < 1.1e-3 && (t[t.len() - 1] - 3.5).abs() < 1.1e-3);
    assert!(numbers(&window["data"]["M1_a"]).contains(&9.5));
    let csv = app
        .get(&format!(
            "/api/experiments/{id}/series?format=csv&max_points=50"
        ))
        .await;
    assert!(csv.text.lines().count() <= 51);
    for (query, path) in [
        ("max_points=-1", "max_points"),
        ("from_s=2&to_s=1", "from_s"),
    ] {
        let answer = app
            .get(&format!("/api/experiments/{id}/series?{query}"))
            .await;
        assert_eq!(answer.status, 400, "{query}: {}", answer.text);
        assert_eq!(answer.error_path(), path);
    }
}
