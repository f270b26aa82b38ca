//! Any motor count through every route (issue 13): a three-wheel, a six-wheel, an
//! eight-wheel and a two-motor (four-wheel, per-side) robot through runs, series (JSON
//! and CSV), comparisons, the cost, the mode planner and the figures.

use crate::common;

use std::time::Duration;

use common::*;
use serde_json::{Value, json};

const WAIT: Duration = Duration::from_secs(120);

fn motor() -> Value {
    json!({"kt_nm_per_a": 0.5, "resistance_ohm": 1.0, "no_load_current_a": 0.05})
}

fn omni_ring(count: usize) -> Value {
    json!({"name": format!("omni ring {count}"), "mass_kg": 15.0, "motor": motor(),
        "layout": {"type": "omni_ring", "count": count, "mount_radius_m": 0.25, "wheel_radius_m": 0.05}})
}

/// Six conventional wheels, three per side, driven by one motor per side.
fn six_wheel_two_motor() -> Value {
    let wheel = |x: f64, y: f64| json!({"x_m": x, "y_m": y, "radius_m": 0.1});
    json!({"name": "six-wheel skid", "mass_kg": 40.0, "motor": motor(),
        "wheels": [wheel(0.3, 0.25), wheel(0.3, -0.25), wheel(0.0, 0.25), wheel(0.0, -0.25),
                   wheel(-0.3, 0.25), wheel(-0.3, -0.25)],
        "motors": [{"name": "left", "wheels": [0, 2, 4]}, {"name": "right", "wheels": [1, 3, 5]}]})
}

fn two_motor_skid() -> Value {
    json!({"name": "field skid", "mass_kg": 50.0, "motor": {"kt_nm_per_a": 1.2, "resistance_ohm": 0.5},
        "layout": {"type": "skid_rect", "lx_m": 0.255, "ly_m": 0.275, "wheel_radius_m": 0.165, "motors": "per_side"}})
}

fn square(mode: &str) -> Value {
    json!({"mode": mode, "segments": [
        {"type": "line", "dx_m": 1.0, "dy_m": 0.0}, {"type": "line", "dx_m": 0.0, "dy_m": 1.0},
        {"type": "line", "dx_m": -1.0, "dy_m": 0.0}, {"type": "line", "dx_m": 0.0, "dy_m": -1.0}]})
}

/// (robot, wheels, motors, motor names, holonomic)
fn robots() -> Vec<(Value, usize, usize, Vec<String>, bool)> {
    let m = |n: usize| (1..=n).map(|k| format!("M{k}")).collect::<Vec<_>>();
    vec![
        (omni_ring(3), 3, 3, m(3), true),
        (omni_ring(6), 6, 6, m(6), true),
        (omni_ring(8), 8, 8, m(8), true),
        (
            six_wheel_two_motor(),
            6,
            2,
            vec!["left".into(), "right".into()],
            false,
        ),
        (
            two_motor_skid(),
            4,
            2,
            vec!["left".into(), "right".into()],
            false,
        ),
    ]
}

fn columns(wheels: usize, motors: usize, dynamic: bool) -> Vec<String> {
    let mut c: Vec<String> = ["t_s", "x_m", "y_m", "theta_rad"]
        .map(String::from)
        .to_vec();
    c.extend((1..=wheels).map(|i| format!("w{i}")));
    c.extend((1..=motors).map(|i| format!("tau{i}")));
    c.extend((1..=motors).map(|i| format!("i{i}")));
    c.push("p_w".into());
    if dynamic {
        c.extend(["x_ref_m", "y_ref_m", "theta_ref_rad", "u_v"].map(String::from));
        c.extend((1..=motors).map(|i| format!("d{i}")));
    }
    c
}

#[tokio::test]
async fn robots_of_any_motor_count_run_and_give_per_motor_series_summaries_cost_and_figures() {
    let app = spawn_app();
    for (robot, wheels, motors, names, _) in robots() {
        for model in ["quasi_static", "dynamic"] {
            let id = app
                .create_run(
                    &json!({"robot": robot, "trajectory": square("differential"),
                    "model": model, "sample_hz": 200.0}),
                )
                .await;
            let text = app.wait_finished(&id, WAIT).await;
            let run: Value = serde_json::from_str(&text).unwrap();
            assert_eq!(run["status"], "done", "{} {model}: {text}", robot["name"]);
            let s = &run["summary"];
            let got: Vec<&str> = s["motors"]
                .as_array()
                .unwrap()
                .iter()
                .map(|m| m["name"].as_str().unwrap())
                .collect();
            assert_eq!(got, names, "{} {model}", robot["name"]);
            assert_eq!(run["result"]["wheels"], wheels);
            // The total is the motors' sum.
            let sum: f64 = s["motors"]
                .as_array()
                .unwrap()
                .iter()
                .map(|m| m["energy_j"].as_f64().unwrap())
                .sum();
            let total = s["total"]["energy_j"].as_f64().unwrap();
            assert!(
                total > 0.0 && (sum - total).abs() <= 1e-9 * total,
                "{sum} vs {total}"
            );

            let series = app.get(&format!("/api/runs/{id}/series")).await;
            assert_eq!(series.status, 200, "{}", series.text);
            let series = series.json();
            let cols: Vec<String> = serde_json::from_value(series["columns"].clone()).unwrap();
            assert_eq!(cols, columns(wheels, motors, model == "dynamic"));
            let csv = app
                .get_bytes(&format!("/api/runs/{id}/series?format=csv"))
                .await;
            assert_eq!(csv.status, 200);
            let csv = String::from_utf8(csv.body.to_vec()).unwrap();
            assert_eq!(
                csv.lines().next().unwrap(),
                columns(wheels, motors, model == "dynamic").join(",")
            );

            let cost = app.post_json("/api/cost", &json!({"run_id": id})).await;
            assert_eq!(cost.status, 200, "{}", cost.text);
            let cost = cost.json();
            // The stored series gives the summary's own cost.
            let a = cost["value"].as_f64().unwrap();
            let b = s["cost"]["value"].as_f64().unwrap();
            assert!((a - b).abs() <= 1e-9 * b, "cost {a} vs summary {b}");

            for figure in [
                "path",
                "currents",
                "power",
                "energy",
                "wheel_speeds",
                "torques",
            ] {
                let f = app
                    .get_bytes(&format!("/api/runs/{id}/figures/{figure}"))
                    .await;
                assert_eq!(f.status, 200, "{} {figure}", robot["name"]);
                let svg = String::from_utf8(f.body.to_vec()).unwrap();
                assert!(svg.contains("<svg"), "{figure}");
                if figure == "currents" && names[0] == "left" {
                    assert!(svg.contains("left (M1)"), "named panels");
                }
            }
        }
    }
}

async fn wait_comparison(app: &TestApp, id: &str) -> Value {
    let start = std::time::Instant::now();
    loop {
        let c = app.get(&format!("/api/comparisons/{id}")).await;
        assert_eq!(c.status, 200, "{}", c.text);
        let c = c.json();
        if c["status"] != "queued" && c["status"] != "running" {
            return c;
        }
        assert!(start.elapsed() < WAIT);
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
}

#[tokio::test]
async fn a_comparison_of_robots_with_two_three_four_six_and_eight_motors() {
    let app = spawn_app();
    let mut list: Vec<Value> = robots().into_iter().map(|r| r.0).collect();
    list.push(json!("paperC-mecanum-square"));
    let answer = app
        .post_json(
            "/api/comparisons",
            &json!({"trajectory": square("differential"), "robots": list, "sample_hz": 200.0}),
        )
        .await;
    assert_eq!(answer.status, 202, "{}", answer.text);
    let id = answer.json()["id"].as_str().unwrap().to_string();
    let table = wait_comparison(&app, &id).await;
    assert_eq!(table["status"], "done", "{table}");
    let rows = table["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 6, "{table}");
    for row in rows {
        let run = app.get_run(row["run_id"].as_str().unwrap()).await;
        assert_eq!(row["energy_j"], run["summary"]["total"]["energy_j"]);
        assert!(row["energy_j"].as_f64().unwrap() > 0.0);
    }
    for figure in ["power", "currents", "energy", "path"] {
        let f = app
            .get_bytes(&format!("/api/comparisons/{id}/figures/{figure}"))
            .await;
        assert_eq!(f.status, 200, "{figure}");
    }
}

#[tokio::test]
async fn the_mode_planner_takes_holonomic_robots_of_any_wheel_count_and_refuses_two_motor_skids() {
    let app = spawn_app();
    for (robot, _, _, _, holonomic) in robots() {
        let a = app
            .post_json(
                "/api/mode-plans",
                &json!({"robot": robot, "trajectory": square("omni"), "precision": 0.5,
                    "maneuverability": 0.8, "sample_hz": 200.0}),
            )
            .await;
        if holonomic {
            assert_eq!(a.status, 201, "{}: {}", robot["name"], a.text);
            let v = a.json();
            assert_eq!(v["segments"].as_array().unwrap().len(), 4);
        } else {
            assert_eq!(
                (a.status, a.error_path().as_str()),
                (422, "robot"),
                "{}",
                a.text
            );
        }
    }
}
