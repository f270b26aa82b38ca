//! Comparisons over HTTP: paper C's omni and Mecanum robots on the square.

use crate::common;

use std::time::Duration;

use common::*;
use serde_json::{Value, json};

const WAIT: Duration = Duration::from_secs(60);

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
async fn paper_c_omni_versus_mecanum_on_the_square_matches_its_two_runs() {
    let app = spawn_app();
    let answer = app
        .post_json(
            "/api/comparisons",
            &json!({"scenario": "paperC-omni-square",
                    "robots": ["paperC-omni-square", "paperC-mecanum-square"],
                    "sample_hz": 200.0}),
        )
        .await;
    assert_eq!(answer.status, 202, "{}", answer.text);
    let created = answer.json();
    let id = created["id"].as_str().unwrap();
    let run_ids: Vec<String> = serde_json::from_value(created["runs"].clone()).unwrap();
    assert_eq!(run_ids.len(), 2);
    let table = wait_comparison(&app, id).await;
    assert_eq!(table["status"], "done", "{table}");
    let rows = table["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 2);
    assert_eq!(rows[0]["architecture"], "omni");
    assert_eq!(rows[1]["architecture"], "mecanum");
    for (row, run_id) in rows.iter().zip(&run_ids) {
        assert_eq!(row["run_id"], run_id.as_str());
        assert_eq!(row["mode"], "omni");
        let run = app.get_run(run_id).await;
        assert_eq!(run["status"], "done");
        assert_eq!(run["comparison_id"], id);
        let total = &run["summary"]["total"];
        assert_eq!(row["total_mean_power_w"], total["mean_power_w"]);
        assert_eq!(row["energy_j"], total["energy_j"]);
        assert_eq!(row["total_mean_abs_current_a"], total["mean_abs_current_a"]);
        assert_eq!(row["cost"], run["summary"]["cost"]["value"]);
    }
    // The runs equal the scenarios run on their own (the comparison uses the same trajectory).
    let omni = app.get_run(&run_ids[0]).await;
    let mut expected = scenario_request("paperC-omni-square", 200.0);
    expected.mode = Some(omnisim::model::trajectory::DrivingMode::Omni);
    let core: Value = serde_json::from_str(&core_summary(&expected)).unwrap();
    assert_eq!(omni["summary"], core);

    let p_omni = rows[0]["total_mean_power_w"].as_f64().unwrap();
    let p_mecanum = rows[1]["total_mean_power_w"].as_f64().unwrap();
    let expected_pct = (p_omni - p_mecanum) / p_omni * 100.0;
    let reported = table["reduction_pct"]["total_mean_power_w"][run_ids[1].as_str()]
        .as_f64()
        .unwrap();
    assert!(
        (reported - expected_pct).abs() < 1e-12,
        "{reported} vs {expected_pct}"
    );
    assert_eq!(
        table["reduction_pct"]["baseline_run_id"],
        run_ids[0].as_str()
    );
    assert_eq!(rows[1]["reduction_pct"].as_f64().unwrap(), reported);
    assert_eq!(rows[0]["reduction_pct"].as_f64().unwrap(), 0.0);
    // Paper C: Mecanum draws less than omni on the square.
    assert!(reported > 0.0, "{reported}");
}

#[tokio::test]
async fn a_comparison_runs_each_robot_in_every_mode_it_can_drive() {
    let app = spawn_app();
    let mut skid = inline_robot();
    skid["name"] = json!("skid");
    skid["layout"] =
        json!({"type": "skid_rect", "lx_m": 0.19, "ly_m": 0.2, "wheel_radius_m": 0.05});
    let answer = app
        .post_json(
            "/api/comparisons",
            &json!({"trajectory": square_trajectory(), "robots": [inline_robot(), skid],
                    "modes": ["omni", "differential"], "sample_hz": 100.0, "label": "modes"}),
        )
        .await;
    assert_eq!(answer.status, 202, "{}", answer.text);
    let id = answer.json()["id"].as_str().unwrap().to_string();
    let table = wait_comparison(&app, &id).await;
    assert_eq!(table["status"], "done", "{table}");
    let rows: Vec<(String, String)> = table["rows"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            (
                r["robot"].as_str().unwrap().to_string(),
                r["mode"].as_str().unwrap().to_string(),
            )
        })
        .collect();
    let expected: Vec<(String, String)> = [
        ("inline mecanum", "omni"),
        ("inline mecanum", "differential"),
        ("skid", "differential"),
    ]
    .iter()
    .map(|(a, b)| (a.to_string(), b.to_string()))
    .collect();
    assert_eq!(rows, expected);
    let labelled = app.get("/api/runs?label=modes").await.json();
    assert_eq!(labelled["items"].as_array().unwrap().len(), 3);
}

#[tokio::test]
async fn comparison_errors_name_the_bad_robot() {
    let app = spawn_app();
    let mut bad = inline_robot();
    bad["mass_kg"] = json!(0.0);
    let answer = app
        .post_json(
            "/api/comparisons",
            &json!({"trajectory": square_trajectory(), "robots": [inline_robot(), bad]}),
        )
        .await;
    assert_eq!(answer.status, 422, "{}", answer.text);
    assert_eq!(answer.error_path(), "robots[1].mass_kg");
    let unknown = app
        .post_json(
            "/api/comparisons",
            &json!({"trajectory": square_trajectory(), "robots": ["no-such-scenario"]}),
        )
        .await;
    assert_eq!(unknown.status, 404);
    assert_eq!(unknown.error_path(), "robots[0]");
    let none = app
        .post_json("/api/comparisons", &json!({"robots": [inline_robot()]}))
        .await;
    assert_eq!(none.status, 422);
    assert_eq!(none.error_path(), "trajectory");
}

#[tokio::test]
async fn a_deleted_comparison_takes_its_runs_with_it() {
    let app = spawn_app();
    let answer = app
        .post_json(
            "/api/comparisons",
            &json!({"scenario": "paperC-omni-square", "robots": ["paperC-omni-square"], "sample_hz": 100.0}),
        )
        .await;
    let created = answer.json();
    let id = created["id"].as_str().unwrap();
    let run = created["runs"][0].as_str().unwrap();
    wait_comparison(&app, id).await;
    let refused = app.delete(&format!("/api/runs/{run}")).await;
    assert_eq!(refused.status, 409);
    assert_eq!(
        app.delete(&format!("/api/comparisons/{id}")).await.status,
        204
    );
    assert_eq!(app.get(&format!("/api/comparisons/{id}")).await.status, 404);
    assert_eq!(app.get(&format!("/api/runs/{run}")).await.status, 404);
}

#[tokio::test]
async fn comparisons_are_listed_newest_first_with_their_tables_and_pages() {
    let app = spawn_app();
    let mut ids = Vec::new();
    for robot in [
        "paperC-omni-square",
        "paperC-mecanum-square",
        "paperC-omni-square",
    ] {
        let answer = app
            .post_json(
                "/api/comparisons",
                &json!({"scenario": "paperC-omni-square", "robots": [robot], "sample_hz": 100.0}),
            )
            .await;
        assert_eq!(answer.status, 202, "{}", answer.text);
        ids.push(answer.json()["id"].as_str().unwrap().to_string());
    }
    for id in &ids {
        wait_comparison(&app, id).await;
    }
    let first = app.get("/api/comparisons?limit=2").await;
    assert_eq!(first.status, 200, "{}", first.text);
    let first = first.json();
    let listed: Vec<&str> = first["items"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["id"].as_str().unwrap())
        .collect();
    assert_eq!(listed, [ids[2].as_str(), ids[1].as_str()]);
    // Each item is the same table GET /api/comparisons/{id} answers.
    let one = app
        .get(&format!("/api/comparisons/{}", ids[1]))
        .await
        .json();
    assert_eq!(first["items"][1], one);
    let cursor = first["next_cursor"].as_str().expect("a second page");
    let second = app
        .get(&format!("/api/comparisons?limit=2&cursor={cursor}"))
        .await
        .json();
    assert_eq!(second["items"].as_array().unwrap().len(), 1);
    assert_eq!(second["items"][0]["id"], ids[0].as_str());
    assert!(second["next_cursor"].is_null());
    let bad = app.get("/api/comparisons?limit=0").await;
    assert_eq!(bad.status, 400, "{}", bad.text);
    assert_eq!(bad.json()["error"]["details"]["path"], "limit");
}

#[tokio::test]
async fn each_row_names_its_model_friction_and_rate_and_a_fallback_is_said() {
    let app = spawn_app();
    // One law for both rows: the two paper C robots under `contact` are comparable.
    let answer = app
        .post_json(
            "/api/comparisons",
            &json!({"scenario": "paperC-omni-square",
                    "robots": ["paperC-omni-square", "paperC-mecanum-square"],
                    "friction": "contact", "sample_hz": 100.0}),
        )
        .await;
    assert_eq!(answer.status, 202, "{}", answer.text);
    let table = wait_comparison(&app, answer.json()["id"].as_str().unwrap()).await;
    assert_eq!(table["differs"], json!([]), "{table}");
    for row in table["rows"].as_array().unwrap() {
        assert_eq!(row["model"], "quasi_static");
        assert_eq!(row["friction"], "contact");
        assert_eq!(row["requested_friction"], "contact");
        assert_eq!(row["sample_hz"], 100.0);
        assert!(row.get("friction_note").is_none(), "{row}");
        // What the row says is what its run used.
        let run = app.get_run(row["run_id"].as_str().unwrap()).await;
        assert_eq!(run["result"]["friction"], row["friction"]);
        assert_eq!(run["result"]["model"], row["model"]);
        assert_eq!(run["result"]["sample_hz"], row["sample_hz"]);
    }
    // Under `seed`, the omni robot has no row in the seed table and falls back to
    // `contact`; the Mecanum robot keeps `seed`: the rows differ, and the table says so.
    let answer = app
        .post_json(
            "/api/comparisons",
            &json!({"scenario": "paperC-omni-square",
                    "robots": ["paperC-omni-square", "paperC-mecanum-square"],
                    "friction": "seed", "sample_hz": 100.0}),
        )
        .await;
    assert_eq!(answer.status, 202, "{}", answer.text);
    let table = wait_comparison(&app, answer.json()["id"].as_str().unwrap()).await;
    assert_eq!(table["differs"], json!(["friction"]), "{table}");
    let rows = table["rows"].as_array().unwrap();
    assert_eq!(rows[0]["architecture"], "omni");
    assert_eq!(rows[0]["requested_friction"], "seed");
    assert_eq!(rows[0]["friction"], "contact");
    assert!(
        rows[0]["friction_note"]
            .as_str()
            .unwrap()
            .contains("contact"),
        "{}",
        rows[0]
    );
    assert_eq!(rows[1]["friction"], "seed");
    assert!(rows[1].get("friction_note").is_none(), "{}", rows[1]);
    for row in rows {
        let run = app.get_run(row["run_id"].as_str().unwrap()).await;
        assert_eq!(run["result"]["friction"], row["friction"]);
    }
}
