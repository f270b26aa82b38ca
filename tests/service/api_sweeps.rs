//! Parameter sweeps as queued jobs (issue 18 item 3, issue 16 item 2): grid and random
//! expansion, 422 paths and limits checked before anything is stored, priority below
//! interactive runs, cancel, delete, the results table, summaries-only runs whose series
//! is recomputed, and a kill -9 in the middle of a sweep.

use crate::binary;
use crate::common;

use std::process::Stdio;
use std::time::{Duration, Instant};

use common::*;
use serde_json::value::RawValue;
use serde_json::{Value, json};

const SCENARIO: &str = "paperC-omni-square";

/// The rows of a sweep with each summary as the server sent it (byte for byte).
#[derive(serde::Deserialize)]
struct RawSweep {
    rows: Vec<RawRow>,
}

#[derive(serde::Deserialize)]
struct RawRow {
    run_id: String,
    status: String,
    values: serde_json::Map<String, Value>,
    summary: Option<Box<RawValue>>,
}

fn grid_body(sample_hz: f64) -> Value {
    json!({
        "base": {"scenario": SCENARIO, "sample_hz": sample_hz},
        "grid": {"robot.mass_kg": [20, 25, 30], "supply_v": [12, 24]}
    })
}

async fn post_sweep(app: &TestApp, body: &Value) -> (String, usize) {
    let answer = app.post_json("/api/sweeps", body).await;
    assert_eq!(answer.status, 202, "{}", answer.text);
    let created = answer.json();
    let id = created["id"].as_str().unwrap().to_string();
    assert_eq!(
        answer.headers["location"].to_str().unwrap(),
        format!("/api/sweeps/{id}")
    );
    (id, created["runs"].as_u64().unwrap() as usize)
}

async fn sweep_state(app: &TestApp, id: &str) -> Value {
    let answer = app.get(&format!("/api/sweeps/{id}?rows=false")).await;
    assert_eq!(answer.status, 200, "{}", answer.text);
    answer.json()
}

/// Polls until no run of the sweep is queued or running; returns its full answer text.
async fn wait_sweep(app: &TestApp, id: &str, timeout: Duration) -> String {
    let start = Instant::now();
    loop {
        let state = sweep_state(app, id).await;
        if state["queued"] == 0 && state["running"] == 0 {
            let answer = app.get(&format!("/api/sweeps/{id}")).await;
            assert_eq!(answer.status, 200);
            return answer.text;
        }
        assert!(
            start.elapsed() < timeout,
            "sweep {id} not finished: {state}"
        );
        tokio::time::sleep(Duration::from_millis(25)).await;
    }
}

/// The request the sweep should have made for these values, computed by the core here.
fn expected_summary(mass_kg: f64, supply_v: f64, sample_hz: f64) -> String {
    let mut request = scenario_request(SCENARIO, sample_hz);
    request.robot["mass_kg"] = json!(mass_kg);
    request.supply_v = Some(supply_v);
    core_summary(&request)
}

#[tokio::test]
async fn a_grid_expands_into_its_cartesian_product_and_each_run_is_the_core_s_answer() {
    let app = spawn_app();
    let (id, n) = post_sweep(&app, &grid_body(100.0)).await;
    assert_eq!(n, 6);
    let text = wait_sweep(&app, &id, Duration::from_secs(120)).await;
    let sweep: Value = serde_json::from_str(&text).unwrap();
    assert_eq!(sweep["status"], "done", "{text}");
    assert_eq!(sweep["done"], 6);
    assert_eq!(sweep["progress"], 1.0);
    assert_eq!(sweep["paths"], json!(["robot.mass_kg", "supply_v"]));
    let raw: RawSweep = serde_json::from_str(&text).unwrap();
    // The first path varies slowest, as nested loops in the order the grid is written.
    let expected = [
        (20.0, 12.0),
        (20.0, 24.0),
        (25.0, 12.0),
        (25.0, 24.0),
        (30.0, 12.0),
        (30.0, 24.0),
    ];
    assert_eq!(raw.rows.len(), 6);
    for (row, (m, u)) in raw.rows.iter().zip(expected) {
        assert_eq!(row.status, "done");
        assert_eq!(row.values["robot.mass_kg"].as_f64(), Some(m));
        assert_eq!(row.values["supply_v"].as_f64(), Some(u));
        // Each run is an ordinary run whose request carries the values...
        let run = app.get_run(&row.run_id).await;
        assert_eq!(run["request"]["robot"]["mass_kg"].as_f64(), Some(m));
        assert_eq!(run["request"]["supply_v"].as_f64(), Some(u));
        // ...and whose summary is byte for byte what the core gives for that request.
        assert_eq!(
            row.summary.as_ref().unwrap().get(),
            expected_summary(m, u, 100.0)
        );
    }
    // MODEL.md 4: the quasi-static currents do not depend on the supply, the input energy
    // U·∫Σ|I| dt is proportional to it: doubling U doubles the energy at each mass.
    let rows = sweep["rows"].as_array().unwrap();
    for pair in rows.chunks(2) {
        let e12 = pair[0]["summary"]["total"]["energy_j"].as_f64().unwrap();
        let e24 = pair[1]["summary"]["total"]["energy_j"].as_f64().unwrap();
        let q12 = pair[0]["summary"]["total"]["charge_as"].as_f64().unwrap();
        let q24 = pair[1]["summary"]["total"]["charge_as"].as_f64().unwrap();
        assert!((e24 - 2.0 * e12).abs() <= 1e-9 * e24, "{e12} {e24}");
        assert!((q24 - q12).abs() <= 1e-12 * q24, "{q12} {q24}");
    }
    // A heavier robot draws more current on the same path.
    let q = |k: usize| rows[k]["summary"]["total"]["charge_as"].as_f64().unwrap();
    assert!(q(0) < q(2) && q(2) < q(4));
    // The list has it, without rows.
    let list = app.get("/api/sweeps").await.json();
    assert_eq!(list["items"][0]["id"], json!(id));
    assert!(list["items"][0].get("rows").is_none());
}

#[tokio::test]
async fn a_random_sample_stays_in_its_ranges_and_the_same_seed_gives_the_same_values() {
    let app = spawn_app_with(|c| c.workers = Some(0));
    let body = |seed: u64| {
        json!({
            "base": {"scenario": SCENARIO, "sample_hz": 100},
            "random": {"n": 40, "seed": seed,
                       "ranges": {"robot.mass_kg": [20, 30], "supply_v": [10, 14]}}
        })
    };
    let values_of = |sweep: &Value| -> Vec<(f64, f64)> {
        sweep["rows"]
            .as_array()
            .unwrap()
            .iter()
            .map(|r| {
                (
                    r["values"]["robot.mass_kg"].as_f64().unwrap(),
                    r["values"]["supply_v"].as_f64().unwrap(),
                )
            })
            .collect()
    };
    let (a, n) = post_sweep(&app, &body(3)).await;
    assert_eq!(n, 40);
    let (b, _) = post_sweep(&app, &body(3)).await;
    let (c, _) = post_sweep(&app, &body(4)).await;
    let va = values_of(&app.get(&format!("/api/sweeps/{a}")).await.json());
    let vb = values_of(&app.get(&format!("/api/sweeps/{b}")).await.json());
    let vc = values_of(&app.get(&format!("/api/sweeps/{c}")).await.json());
    assert_eq!(va.len(), 40);
    assert_eq!(va, vb, "the same seed gives the same sample");
    assert_ne!(va, vc, "another seed another sample");
    for (m, u) in &va {
        assert!((20.0..=30.0).contains(m), "{m}");
        assert!((10.0..=14.0).contains(u), "{u}");
    }
    // Spread over the range, not stuck: both halves of each range are drawn.
    assert!(va.iter().any(|(m, _)| *m < 25.0) && va.iter().any(|(m, _)| *m > 25.0));
    assert!(va.iter().any(|(_, u)| *u < 12.0) && va.iter().any(|(_, u)| *u > 12.0));
    // Health counts them apart from the interactive queue.
    let health = app.get("/api/health").await.json();
    assert_eq!(health["queue"]["sweep_queued"], 120, "{health}");
    assert_eq!(health["queue"]["queued"], 0, "{health}");
    // The queued runs carry the values.
    let sweep = app.get(&format!("/api/sweeps/{a}")).await.json();
    let first = &sweep["rows"][0];
    assert_eq!(first["status"], "queued");
    let run = app.get_run(first["run_id"].as_str().unwrap()).await;
    assert_eq!(
        run["request"]["robot"]["mass_kg"],
        first["values"]["robot.mass_kg"]
    );
    assert_eq!(sweep["status"], "queued");
    assert_eq!(sweep["progress"], 0.0);
}

#[tokio::test]
async fn bad_values_are_422_at_their_grid_path_and_nothing_is_stored() {
    let app = spawn_app_with(|c| c.workers = Some(0));
    let base = json!({"scenario": SCENARIO, "sample_hz": 100});
    let cases = [
        (
            json!({"base": base, "grid": {"robot.mass_kg": [20, 25, -1]}}),
            "grid.robot.mass_kg[2]",
        ),
        (
            json!({"base": base, "grid": {"supply_v": [12], "robot.mass_kg": [20, "heavy"]}}),
            "grid.robot.mass_kg[1]",
        ),
        (
            json!({"base": base, "grid": {"robots.mass_kg": [20]}}),
            "grid.robots.mass_kg",
        ),
        (
            json!({"base": base, "grid": {"robot.wheels[9].radius_m": [0.05]}}),
            "grid.robot.wheels[9].radius_m",
        ),
        (
            json!({"base": base, "grid": {"robot.mass_kg": []}}),
            "grid.robot.mass_kg",
        ),
        (
            json!({"base": base, "grid": {"model": ["quasi_static", "quantum"]}}),
            "grid.model[1]",
        ),
        (
            json!({"base": base, "random": {"n": 5, "ranges": {"supply_v": [14, 10]}}}),
            "random.ranges.supply_v",
        ),
        (
            json!({"base": base, "random": {"n": 5, "ranges": {"supply_v": [-5, 0]}}}),
            "random.ranges.supply_v",
        ),
        (
            json!({"base": {"scenario": SCENARIO, "supply_v": -3}, "grid": {"robot.mass_kg": [20]}}),
            "base.supply_v",
        ),
        (
            json!({"base": {"scenario": SCENARIO, "colour": "red"}, "grid": {"supply_v": [12]}}),
            "base.colour",
        ),
        (json!({"base": base}), "grid"),
        (
            json!({"base": base, "grid": {"supply_v": [12]}, "random": {"n": 1, "ranges": {"supply_v": [1, 2]}}}),
            "random",
        ),
    ];
    for (body, path) in cases {
        let answer = app.post_json("/api/sweeps", &body).await;
        assert_eq!(answer.status, 422, "{body}: {}", answer.text);
        assert_eq!(answer.error_path(), path, "{body}: {}", answer.text);
    }
    // A skid-steer-only combination is named too: a sideways path is not drivable.
    let answer = app
        .post_json(
            "/api/sweeps",
            &json!({"base": {"scenario": "paperC-mecanum-square"},
                    "grid": {"robot.layout.type": ["mecanum_rect", "skid_rect"]}}),
        )
        .await;
    assert_eq!(answer.status, 422, "{}", answer.text);
    assert_eq!(
        answer.json()["error"]["details"]["run"],
        1,
        "{}",
        answer.text
    );
    assert_eq!(app.count_rows("sweeps").await, 0);
    assert_eq!(app.count_rows("runs").await, 0);
    // The one bad value's run index and values are in the details.
    // Written as text: the grid's order is the order of the request's members (json!
    // would sort them), supply_v varying slowest.
    let answer = app
        .post_raw(
            "/api/sweeps",
            "application/json",
            r#"{"base": {"scenario": "paperC-omni-square", "sample_hz": 100},
                "grid": {"supply_v": [12, 24], "robot.mass_kg": [20, -1]}}"#,
        )
        .await;
    let details = &answer.json()["error"]["details"];
    assert_eq!(details["path"], "grid.robot.mass_kg[1]");
    assert_eq!(details["run"], 1);
    assert_eq!(
        details["values"],
        json!({"supply_v": 12, "robot.mass_kg": -1})
    );
}

#[tokio::test]
async fn sizes_beyond_the_limits_are_422_before_any_expansion() {
    let app = spawn_app_with(|c| c.workers = Some(0));
    // 10 paths of 10 values: 10¹⁰ runs, refused from the product alone (at once).
    let values: Vec<f64> = (1..=10).map(|k| 10.0 + k as f64).collect();
    let mut grid = serde_json::Map::new();
    for path in [
        "supply_v",
        "sample_hz",
        "robot.mass_kg",
        "robot.supply_v",
        "robot.motor.kt_nm_per_a",
        "robot.motor.resistance_ohm",
        "robot.friction.mu_rolling",
        "robot.friction.mu_roller",
        "robot.friction.mu_sliding",
        "robot.motor.no_load_current_a",
    ] {
        grid.insert(path.into(), json!(values));
    }
    let started = Instant::now();
    let answer = app
        .post_json(
            "/api/sweeps",
            &json!({"base": {"scenario": SCENARIO}, "grid": grid}),
        )
        .await;
    assert_eq!(answer.status, 422, "{}", answer.text);
    assert_eq!(answer.error_path(), "grid");
    assert!(answer.text.contains("100000"), "{}", answer.text);
    assert!(started.elapsed() < Duration::from_secs(10));
    let answer = app
        .post_json(
            "/api/sweeps",
            &json!({"base": {"scenario": SCENARIO},
                    "random": {"n": 100_001, "ranges": {"supply_v": [10, 14]}}}),
        )
        .await;
    assert_eq!(answer.status, 422, "{}", answer.text);
    assert_eq!(answer.error_path(), "random.n");
    let answer = app
        .post_json(
            "/api/sweeps",
            &json!({"base": {"scenario": SCENARIO},
                    "random": {"n": 0, "ranges": {"supply_v": [10, 14]}}}),
        )
        .await;
    assert_eq!(answer.error_path(), "random.n");
    assert_eq!(app.count_rows("runs").await, 0);
}

/// Issue 16: long work never blocks short work. Four heavy sweeps are queued first; a
/// paper run submitted after them is claimed before any of their remaining runs and is
/// done while sweep runs are still waiting in the queue.
#[tokio::test]
async fn an_interactive_run_overtakes_four_heavy_sweeps() {
    let app = spawn_app();
    let mut sweeps = Vec::new();
    for k in 0..4 {
        let body = json!({
            "base": {"scenario": SCENARIO, "sample_hz": 2000},
            "grid": {"supply_v": (0..50).map(|i| 10.0 + k as f64 + 0.01 * i as f64).collect::<Vec<_>>()}
        });
        sweeps.push(post_sweep(&app, &body).await.0);
    }
    let run = app
        .create_run(&json!({"scenario": "paperC-mecanum-square"}))
        .await;
    let text = app.wait_finished(&run, Duration::from_secs(120)).await;
    assert!(text.contains("\"status\":\"done\""), "{text}");
    let mut queued = 0;
    for id in &sweeps {
        queued += sweep_state(&app, id).await["queued"].as_i64().unwrap();
    }
    // Still queued after the run is done: they were queued while it ran and finished.
    assert!(
        queued > 0,
        "the sweeps finished before the paper run: nothing shows the order"
    );
    // Cancel them all: every queued run is cancelled, and the sweeps say so.
    for id in &sweeps {
        let answer = app
            .post_raw(&format!("/api/sweeps/{id}/cancel"), "application/json", "")
            .await;
        assert_eq!(answer.status, 200, "{}", answer.text);
    }
    for id in &sweeps {
        let text = wait_sweep(&app, id, Duration::from_secs(60)).await;
        let sweep: Value = serde_json::from_str(&text).unwrap();
        assert_eq!(sweep["status"], "cancelled");
        assert_eq!(sweep["queued"], 0);
    }
}

#[tokio::test]
async fn cancel_stops_a_sweep_and_delete_removes_it_with_its_runs() {
    let app = spawn_app_with(|c| c.workers = Some(0));
    let (id, n) = post_sweep(&app, &grid_body(100.0)).await;
    let answer = app
        .post_raw(&format!("/api/sweeps/{id}/cancel"), "application/json", "")
        .await;
    assert_eq!(answer.status, 200, "{}", answer.text);
    let sweep = answer.json();
    assert_eq!(sweep["status"], "cancelled");
    assert_eq!(sweep["cancelled"], n as i64);
    assert_eq!(sweep["queued"], 0);
    // Their room in the queue is given back.
    assert_eq!(
        app.get("/api/health").await.json()["queue"]["sweep_queued"],
        0
    );
    let sweep = app.get(&format!("/api/sweeps/{id}")).await.json();
    for row in sweep["rows"].as_array().unwrap() {
        assert_eq!(row["status"], "cancelled");
        assert_eq!(
            app.get_run(row["run_id"].as_str().unwrap()).await["status"],
            "cancelled"
        );
    }
    // Nothing left to cancel.
    let again = app
        .post_raw(&format!("/api/sweeps/{id}/cancel"), "application/json", "")
        .await;
    assert_eq!(again.status, 409, "{}", again.text);
    // Delete: the sweep and its runs go; an interactive run stays.
    let kept = app.create_run(&json!({"scenario": SCENARIO})).await;
    let (other, _) = post_sweep(&app, &grid_body(100.0)).await;
    assert_eq!(app.delete(&format!("/api/sweeps/{id}")).await.status, 204);
    assert_eq!(app.get(&format!("/api/sweeps/{id}")).await.status, 404);
    assert_eq!(app.delete(&format!("/api/sweeps/{id}")).await.status, 404);
    assert_eq!(
        app.get(&format!(
            "/api/runs/{}",
            sweep["rows"][0]["run_id"].as_str().unwrap()
        ))
        .await
        .status,
        404
    );
    assert_eq!(app.count_rows("runs").await, 1 + 6);
    assert_eq!(app.get(&format!("/api/runs/{kept}")).await.status, 200);
    assert_eq!(
        app.delete(&format!("/api/sweeps/{other}")).await.status,
        204
    );
    assert_eq!(app.count_rows("runs").await, 1);
    assert_eq!(app.get("/api/sweeps").await.json()["items"], json!([]));
    assert_eq!(app.get("/api/sweeps/nope").await.status, 404);
}

#[tokio::test]
async fn the_table_has_one_row_per_run_as_json_and_csv() {
    let app = spawn_app();
    let (id, _) = post_sweep(&app, &grid_body(100.0)).await;
    let text = wait_sweep(&app, &id, Duration::from_secs(120)).await;
    let sweep: Value = serde_json::from_str(&text).unwrap();
    let table = app
        .get(&format!("/api/sweeps/{id}/table?format=json"))
        .await;
    assert_eq!(table.status, 200, "{}", table.text);
    let table = table.json();
    let columns: Vec<String> = table["columns"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c.as_str().unwrap().to_string())
        .collect();
    assert_eq!(
        columns[..4],
        ["run_id", "status", "robot.mass_kg", "supply_v"]
    );
    for c in [
        "duration_s",
        "distance_m",
        "total.energy_j",
        "total.mean_power_w",
        "cost.value",
        "M1.mean_abs_current_a",
        "M4.energy_j",
    ] {
        assert!(columns.contains(&c.to_string()), "{c} in {columns:?}");
    }
    assert!(!columns.iter().any(|c| c.starts_with("cost.weights")));
    let rows = table["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 6);
    let col = |name: &str| columns.iter().position(|c| c == name).unwrap();
    for (row, srow) in rows.iter().zip(sweep["rows"].as_array().unwrap()) {
        assert_eq!(row[0], srow["run_id"]);
        assert_eq!(row[col("robot.mass_kg")], srow["values"]["robot.mass_kg"]);
        assert_eq!(
            row[col("total.energy_j")],
            srow["summary"]["total"]["energy_j"]
        );
        assert_eq!(
            row[col("M2.peak_current_a")],
            srow["summary"]["motors"][1]["peak_current_a"]
        );
        // The totals are the sums over the motors (MODEL.md 4).
        let sum: f64 = (1..=4)
            .map(|m| row[col(&format!("M{m}.energy_j"))].as_f64().unwrap())
            .sum();
        let total = row[col("total.energy_j")].as_f64().unwrap();
        assert!((sum - total).abs() <= 1e-9 * total, "{sum} {total}");
    }
    let csv = app.get(&format!("/api/sweeps/{id}/table?format=csv")).await;
    assert_eq!(csv.status, 200);
    assert!(
        csv.headers["content-type"]
            .to_str()
            .unwrap()
            .starts_with("text/csv")
    );
    let lines: Vec<&str> = csv.text.lines().collect();
    assert_eq!(lines.len(), 7);
    assert_eq!(lines[0], columns.join(","));
    for (line, row) in lines[1..].iter().zip(rows) {
        let cells: Vec<&str> = line.split(',').collect();
        assert_eq!(cells.len(), columns.len());
        assert_eq!(cells[0], row[0].as_str().unwrap());
        for (k, cell) in cells.iter().enumerate().skip(2) {
            // Every number reads back to the JSON's f64 exactly.
            let x: f64 = cell
                .parse()
                .unwrap_or_else(|_| panic!("{cell} in column {k}"));
            assert_eq!(Some(x), row[k].as_f64(), "column {}", columns[k]);
        }
    }
    assert_eq!(
        app.get(&format!("/api/sweeps/{id}/table?format=xml"))
            .await
            .status,
        400
    );
}

#[tokio::test]
async fn summaries_only_runs_recompute_their_series_exactly_on_demand() {
    let app = spawn_app();
    let (id, _) = post_sweep(&app, &grid_body(100.0)).await;
    let text = wait_sweep(&app, &id, Duration::from_secs(120)).await;
    let sweep: Value = serde_json::from_str(&text).unwrap();
    assert_eq!(sweep["store_series"], false);
    // No series were stored...
    assert_eq!(app.count_rows("run_series").await, 0);
    // ...but each run's series is there, recomputed: the same bytes as an ordinary run of
    // the same request, which does store its series.
    let row = &sweep["rows"][3];
    let run = app.get_run(row["run_id"].as_str().unwrap()).await;
    let again = app.create_run(&run["request"]).await;
    let done = app.wait_finished(&again, Duration::from_secs(60)).await;
    assert!(done.contains("\"status\":\"done\""), "{done}");
    assert!(app.count_rows("run_series").await > 0);
    for query in [
        "format=csv",
        "format=json&max_points=50",
        "format=csv&from_s=1&to_s=2",
    ] {
        let recomputed = app
            .get(&format!(
                "/api/runs/{}/series?{query}",
                row["run_id"].as_str().unwrap()
            ))
            .await;
        let stored = app.get(&format!("/api/runs/{again}/series?{query}")).await;
        assert_eq!(recomputed.status, 200, "{}", recomputed.text);
        assert_eq!(stored.status, 200);
        let strip = |t: &str| {
            t.replace(row["run_id"].as_str().unwrap(), "ID")
                .replace(&again, "ID")
        };
        assert_eq!(strip(&recomputed.text), strip(&stored.text), "{query}");
    }
    // Its figures and cost too: the same as the stored run's.
    let sweep_run = row["run_id"].as_str().unwrap();
    for name in ["power", "currents"] {
        let a = app
            .get(&format!("/api/runs/{sweep_run}/figures/{name}"))
            .await;
        let b = app.get(&format!("/api/runs/{again}/figures/{name}")).await;
        assert_eq!(a.status, 200, "{}", a.text);
        assert_eq!(a.text.len(), b.text.len(), "{name}");
        assert!(
            a.text.contains("<path") || a.text.contains("<polyline"),
            "{name} draws a line"
        );
    }
    let cost = |id: &str| json!({"run_id": id, "weights": {"current": 1.0, "rotations": 0.5, "time": 2.0}, "form": "integral"});
    let a = app.post_json("/api/cost", &cost(sweep_run)).await;
    let b = app.post_json("/api/cost", &cost(&again)).await;
    assert_eq!(a.status, 200, "{}", a.text);
    assert_eq!(a.json()["value"], b.json()["value"]);
    assert_eq!(raw_summary(&done), {
        #[derive(serde::Deserialize)]
        struct S {
            rows: Vec<RawRow>,
        }
        let s: S = serde_json::from_str(&text).unwrap();
        s.rows[3].summary.as_ref().unwrap().get().to_string()
    });
    // store_series true keeps them.
    let before = app.count_rows("run_series").await;
    let mut body = grid_body(100.0);
    body["store_series"] = json!(true);
    let (kept, n) = post_sweep(&app, &body).await;
    wait_sweep(&app, &kept, Duration::from_secs(120)).await;
    // One run (the ordinary one) had stored its channels so far; each sweep run adds as many.
    assert_eq!(
        app.count_rows("run_series").await,
        before + n as i64 * before
    );
}

/// A sweep's runs are queued rows: a kill -9 in the middle of a sweep loses none, and
/// after the restart every run finishes once, with the core's summary.
#[tokio::test]
async fn a_sweep_survives_a_kill_9_and_finishes_after_the_restart() {
    let dir = tempfile::tempdir().unwrap();
    let db_url = format!("sqlite://{}", dir.path().join("sweep.db").display());
    let client = reqwest::Client::new();
    let server = binary::ServerProcess::start(&db_url, 1, Stdio::null());
    let supplies: Vec<f64> = (0..40).map(|k| 10.0 + 0.1 * k as f64).collect();
    let body = json!({
        "base": {"scenario": SCENARIO, "sample_hz": 1000},
        "grid": {"supply_v": supplies},
        "store_series": true
    });
    let created: Value = client
        .post(format!("{}/api/sweeps", server.base))
        .json(&body)
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    let id = created["id"].as_str().unwrap().to_string();
    let state = |base: String| {
        let client = client.clone();
        let id = id.clone();
        async move {
            client
                .get(format!("{base}/api/sweeps/{id}?rows=false"))
                .send()
                .await
                .unwrap()
                .json::<Value>()
                .await
                .unwrap()
        }
    };
    let start = Instant::now();
    loop {
        let s = state(server.base.clone()).await;
        if s["done"].as_i64().unwrap() >= 3 {
            assert!(
                s["queued"].as_i64().unwrap() > 0,
                "finished before the kill: {s}"
            );
            break;
        }
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "no progress: {s}"
        );
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
    server.kill_9();
    let server = binary::ServerProcess::start(&db_url, 2, Stdio::null());
    let start = Instant::now();
    let text = loop {
        let s = state(server.base.clone()).await;
        if s["queued"] == 0 && s["running"] == 0 {
            break client
                .get(format!("{}/api/sweeps/{id}", server.base))
                .send()
                .await
                .unwrap()
                .text()
                .await
                .unwrap();
        }
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "not finished: {s}"
        );
        tokio::time::sleep(Duration::from_millis(20)).await;
    };
    let sweep: Value = serde_json::from_str(&text).unwrap();
    assert_eq!(sweep["status"], "done", "{text}");
    assert_eq!(sweep["done"], 40);
    let raw: RawSweep = serde_json::from_str(&text).unwrap();
    for (row, u) in raw.rows.iter().zip(&supplies) {
        let mut request = scenario_request(SCENARIO, 1000.0);
        request.supply_v = Some(*u);
        assert_eq!(row.summary.as_ref().unwrap().get(), core_summary(&request));
    }
    // Each run's series stored once: every run has the same channel count.
    let pool = sqlx::SqlitePool::connect(&db_url).await.unwrap();
    let per_run: Vec<i64> = sqlx::query_scalar(
        "SELECT COUNT(s.idx) FROM runs r LEFT JOIN run_series s ON s.run_seq = r.seq \
         WHERE r.sweep_id = ? GROUP BY r.seq",
    )
    .bind(&id)
    .fetch_all(&pool)
    .await
    .unwrap();
    assert_eq!(per_run.len(), 40);
    assert!(
        per_run.iter().all(|&c| c == per_run[0] && c > 0),
        "{per_run:?}"
    );
    pool.close().await;
}

/// `omnisim sweep FILE` runs the sweep in its own process and prints the table the
/// server gives for the same request (but for the run ids: the CLI numbers its runs).
#[tokio::test]
async fn the_cli_prints_the_table_the_server_gives() {
    let text = r#"{"base": {"scenario": "paperC-omni-square", "sample_hz": 100},
                   "grid": {"supply_v": [12, 24], "robot.mass_kg": [20, 25, 30]}}"#;
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("sweep.json");
    std::fs::write(&file, text).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_omnisim"))
        .arg("sweep")
        .arg(&file)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let cli = String::from_utf8(out.stdout).unwrap();
    assert!(String::from_utf8_lossy(&out.stderr).contains("6/6 runs"));

    let app = spawn_app();
    let answer = app.post_raw("/api/sweeps", "application/json", text).await;
    assert_eq!(answer.status, 202, "{}", answer.text);
    let id = answer.json()["id"].as_str().unwrap().to_string();
    wait_sweep(&app, &id, Duration::from_secs(120)).await;
    let server = app
        .get(&format!("/api/sweeps/{id}/table?format=csv"))
        .await
        .text;
    let without_ids = |t: &str| -> Vec<String> {
        t.lines()
            .map(|l| l.split_once(',').unwrap().1.to_string())
            .collect()
    };
    assert_eq!(without_ids(&cli), without_ids(&server));
    assert!(
        cli.starts_with("run_id,status,supply_v,robot.mass_kg,"),
        "{cli}"
    );
    assert_eq!(
        cli.lines()
            .nth(1)
            .unwrap()
            .split(',')
            .take(4)
            .collect::<Vec<_>>(),
        ["0", "done", "12", "20"]
    );

    // A bad sweep: the path on stderr, a failing exit, nothing on stdout.
    std::fs::write(
        &file,
        r#"{"base": {"scenario": "paperC-omni-square"}, "grid": {"robot.mass_kg": [20, -1]}}"#,
    )
    .unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_omnisim"))
        .arg("sweep")
        .arg(&file)
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(out.stdout.is_empty());
    assert!(String::from_utf8_lossy(&out.stderr).contains("grid.robot.mass_kg[1]"));
}

/// A voltage sweep is a parameter sweep over `supply_v` (issue 18 item 3): every point
/// of `POST /api/voltage-sweeps` is the supply block of the dynamic run a
/// `POST /api/sweeps` over the same voltages makes, field for field; and the steady
/// current of each lies within its run's peak.
#[tokio::test]
async fn a_voltage_sweep_equals_a_parameter_sweep_over_the_supply_voltage() {
    let app = spawn_app();
    let voltages = [6.5, 12.0];
    let motion = "paperA-mecanum-forward";
    let sweep = app
        .post_json(
            "/api/voltage-sweeps",
            &json!({"scenarios": [motion], "voltages_v": voltages, "sample_hz": 200.0}),
        )
        .await;
    assert_eq!(sweep.status, 201, "{}", sweep.text);
    let points = sweep.json()["motions"][0]["points"].clone();
    let body = json!({
        "base": {"scenario": motion, "model": "dynamic", "sample_hz": 200.0},
        "grid": {"supply_v": voltages}
    });
    let (id, runs) = post_sweep(&app, &body).await;
    assert_eq!(runs, voltages.len());
    let answer: Value =
        serde_json::from_str(&wait_sweep(&app, &id, Duration::from_secs(120)).await).unwrap();
    let rows = answer["rows"].as_array().unwrap();
    for (k, &u) in voltages.iter().enumerate() {
        let point = &points[k];
        let row = rows
            .iter()
            .find(|r| r["values"]["supply_v"].as_f64() == Some(u))
            .unwrap_or_else(|| panic!("no row at {u} V: {answer}"));
        assert_eq!(row["status"], "done", "{row}");
        let supply = &row["summary"]["supply"];
        assert_eq!(point["supply_v"], json!(u));
        for field in [
            "steady_bus_current_a",
            "mean_bus_current_a",
            "peak_bus_current_a",
            "mean_input_power_w",
        ] {
            assert_eq!(
                point[field], supply[field],
                "{field} at {u} V: {point} vs {supply}"
            );
        }
        let papers = supply["nominal_mean_power_w"].as_f64().unwrap() / u;
        assert_eq!(
            point["mean_abs_current_a"].as_f64().unwrap(),
            papers,
            "at {u} V"
        );
        let steady = point["steady_bus_current_a"].as_f64().unwrap();
        assert!(steady.abs() <= point["peak_bus_current_a"].as_f64().unwrap() + 1e-12);
    }
    // The table has the same fields as columns, so the dashboard plots them over supply_v.
    let table = app
        .get(&format!("/api/sweeps/{id}/table?format=json"))
        .await;
    assert_eq!(table.status, 200);
    let columns = table.json()["columns"].to_string();
    assert!(columns.contains("supply.steady_bus_current_a"), "{columns}");
}

/// Issue 29 item 9: `GET /api/runs?sweeps=exclude` lists the runs a user made without the
/// sweep's, `only` the sweep's, the default every run; each run says its sweep.
#[tokio::test]
async fn the_runs_list_can_leave_out_or_keep_only_the_runs_of_sweeps() {
    let app = spawn_app();
    let own = app.done_scenario_run(SCENARIO, 50.0).await;
    let (sweep, n) = post_sweep(&app, &grid_body(50.0)).await;
    wait_sweep(&app, &sweep, Duration::from_secs(120)).await;
    let ids = |query: &str| {
        let app = &app;
        let query = query.to_string();
        async move {
            let answer = app.get(&format!("/api/runs?limit=500{query}")).await;
            assert_eq!(answer.status, 200, "{}", answer.text);
            answer.json()["items"]
                .as_array()
                .unwrap()
                .iter()
                .map(|r| (r["id"].as_str().unwrap().to_string(), r["sweep_id"].clone()))
                .collect::<Vec<_>>()
        }
    };
    let all = ids("").await;
    assert_eq!(all.len(), n + 1);
    assert_eq!(ids("&sweeps=include").await, all);
    let exclude = ids("&sweeps=exclude").await;
    assert_eq!(exclude, vec![(own.clone(), Value::Null)]);
    let only = ids("&sweeps=only").await;
    assert_eq!(only.len(), n);
    assert!(only.iter().all(|(id, s)| *id != own && *s == json!(sweep)));
    let bad = app.get("/api/runs?sweeps=some").await;
    assert_eq!(bad.status, 400, "{}", bad.text);
    assert_eq!(bad.json()["error"]["details"]["path"], "sweeps");
}

/// A sweep of `n` runs of the mass at 20 Hz (tiny runs: their claim and store are most of
/// their cost, what batches are for), summaries only.
fn tiny_mass_sweep(n: usize, sample_hz: f64) -> (Value, Vec<f64>) {
    let masses: Vec<f64> = (0..n).map(|k| 20.0 + 0.01 * k as f64).collect();
    let body = json!({"base": {"scenario": SCENARIO, "sample_hz": sample_hz},
                      "grid": {"robot.mass_kg": masses}});
    (body, masses)
}

/// The most runs of a sweep that one claim statement took (they share its `started_at`).
async fn largest_claim(app: &TestApp, raw: &RawSweep) -> usize {
    let mut started = std::collections::HashMap::<String, usize>::new();
    for row in &raw.rows {
        let run = app.get_run(&row.run_id).await;
        assert_eq!(run["attempts"], 1, "{run}");
        *started
            .entry(run["started_at"].as_str().unwrap().to_string())
            .or_default() += 1;
    }
    started.into_values().max().unwrap_or(0)
}

/// Issue 31 item 1: a worker claims a sweep's summary-only runs in batches (one claim
/// statement, one store statement for many runs); each run stores what it stores when
/// claimed on its own, byte for byte: the core's summary.
#[tokio::test]
async fn batches_of_a_sweep_store_what_one_run_per_claim_stores() {
    let (body, masses) = tiny_mass_sweep(60, 20.0);
    let mut largest = Vec::new();
    let mut tables = Vec::new();
    for batch in [1, 32] {
        let app = spawn_app_with(|c| {
            c.workers = Some(1);
            c.sweep_batch = batch;
        });
        let (id, n) = post_sweep(&app, &body).await;
        assert_eq!(n, 60);
        let text = wait_sweep(&app, &id, Duration::from_secs(120)).await;
        let raw: RawSweep = serde_json::from_str(&text).unwrap();
        for (row, m) in raw.rows.iter().zip(&masses) {
            assert_eq!(row.status, "done");
            let mut request = scenario_request(SCENARIO, 20.0);
            request.robot["mass_kg"] = json!(m);
            assert_eq!(row.summary.as_ref().unwrap().get(), core_summary(&request));
        }
        largest.push(largest_claim(&app, &raw).await);
        let table = app
            .get(&format!("/api/sweeps/{id}/table?format=csv"))
            .await
            .text;
        let without_ids: Vec<String> = table
            .lines()
            .map(|l| l.split_once(',').unwrap().1.to_string())
            .collect();
        tables.push(without_ids);
    }
    assert_eq!(tables[0], tables[1]);
    // One run per claim: at most the two worker loops' claims in one millisecond.
    assert!(largest[0] <= 2, "one run per claim, yet {largest:?}");
    assert!(largest[1] >= 4, "no batch was claimed: {largest:?}");
}

/// Cancelling a sweep while batches of its runs are claimed: nothing is left running or
/// queued, and no run of it is stored done after the cancel answered (a batch's runs
/// computed meanwhile are dropped).
#[tokio::test]
async fn cancelling_a_sweep_drops_its_claimed_batches() {
    let app = spawn_app_with(|c| c.workers = Some(1));
    let (body, _) = tiny_mass_sweep(3000, 200.0);
    let (id, n) = post_sweep(&app, &body).await;
    let start = Instant::now();
    loop {
        let s = sweep_state(&app, &id).await;
        if s["done"].as_i64().unwrap() >= 40 {
            break;
        }
        assert!(start.elapsed() < Duration::from_secs(120), "{s}");
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
    let answer = app
        .post_raw(&format!("/api/sweeps/{id}/cancel"), "application/json", "")
        .await;
    assert_eq!(answer.status, 200, "{}", answer.text);
    let cancelled = answer.json();
    assert_eq!(cancelled["queued"], 0, "{cancelled}");
    assert_eq!(cancelled["running"], 0, "{cancelled}");
    let done = cancelled["done"].as_i64().unwrap();
    assert!(
        done < n as i64 - 100,
        "finished before the cancel: {cancelled}"
    );
    // The worker stops: it runs nothing within a second.
    let start = Instant::now();
    while app.get("/api/health").await.json()["queue"]["running"] != 0 {
        assert!(
            start.elapsed() < Duration::from_secs(1),
            "a worker is still running the cancelled sweep's runs"
        );
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    let after = sweep_state(&app, &id).await;
    assert_eq!(after["done"], done, "stored after the cancel: {after}");
    assert_eq!(after["cancelled"], n as i64 - done, "{after}");
}

/// A kill -9 while batches of a summary-only sweep are claimed: the runs claimed and not
/// stored are run again after the restart, and every run ends done once with the core's
/// summary.
#[tokio::test]
async fn a_batched_sweep_survives_a_kill_9_and_reruns_its_claimed_batch() {
    let dir = tempfile::tempdir().unwrap();
    let db_url = format!("sqlite://{}", dir.path().join("batches.db").display());
    let client = reqwest::Client::new();
    let server = binary::ServerProcess::start(&db_url, 1, Stdio::null());
    let (body, masses) = tiny_mass_sweep(400, 200.0);
    let created: Value = client
        .post(format!("{}/api/sweeps", server.base))
        .json(&body)
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    let id = created["id"].as_str().unwrap().to_string();
    let state = |base: String| {
        let client = client.clone();
        let id = id.clone();
        async move {
            client
                .get(format!("{base}/api/sweeps/{id}?rows=false"))
                .send()
                .await
                .unwrap()
                .json::<Value>()
                .await
                .unwrap()
        }
    };
    let start = Instant::now();
    loop {
        let s = state(server.base.clone()).await;
        // More runs `running` than the worker's two loops hold one at a time: a batch.
        if s["done"].as_i64().unwrap() >= 20 && s["running"].as_i64().unwrap() >= 3 {
            assert!(s["queued"].as_i64().unwrap() > 0, "finished: {s}");
            break;
        }
        assert!(start.elapsed() < Duration::from_secs(60), "no batch: {s}");
        tokio::time::sleep(Duration::from_millis(2)).await;
    }
    server.kill_9();
    let server = binary::ServerProcess::start(&db_url, 2, Stdio::null());
    let start = Instant::now();
    let text = loop {
        let s = state(server.base.clone()).await;
        if s["queued"] == 0 && s["running"] == 0 {
            break client
                .get(format!("{}/api/sweeps/{id}", server.base))
                .send()
                .await
                .unwrap()
                .text()
                .await
                .unwrap();
        }
        assert!(start.elapsed() < Duration::from_secs(120), "{s}");
        tokio::time::sleep(Duration::from_millis(20)).await;
    };
    let raw: RawSweep = serde_json::from_str(&text).unwrap();
    assert_eq!(raw.rows.len(), 400);
    for (row, m) in raw.rows.iter().zip(&masses) {
        assert_eq!(row.status, "done", "{}", row.run_id);
        let mut request = scenario_request(SCENARIO, 200.0);
        request.robot["mass_kg"] = json!(m);
        assert_eq!(row.summary.as_ref().unwrap().get(), core_summary(&request));
    }
    let pool = sqlx::SqlitePool::connect(&db_url).await.unwrap();
    let rerun: i64 =
        sqlx::query_scalar("SELECT COUNT(*) FROM runs WHERE sweep_id = ? AND attempts = 2")
            .bind(&id)
            .fetch_one(&pool)
            .await
            .unwrap();
    assert!(
        rerun >= 2,
        "a claimed batch was not run again: {rerun} runs"
    );
    pool.close().await;
}
