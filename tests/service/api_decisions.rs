//! Issue 6 over HTTP: cost, decisions, the default system, mode plans and sizing.

use crate::common;

use std::time::Duration;

use common::spawn_app;
use serde_json::{Value, json};

#[tokio::test]
async fn cost_of_a_finished_run_matches_the_core_term_by_term() {
    let app = spawn_app();
    let id = app
        .create_run(&json!({"scenario": "paperB-mecanum-square-omni"}))
        .await;
    let finished: serde_json::Value =
        serde_json::from_str(&app.wait_finished(&id, Duration::from_secs(30)).await).unwrap();
    assert_eq!(finished["status"], "done");
    let a = app
        .post_json(
            "/api/cost",
            &json!({"run_id": id, "weights": {"current": 2.0, "rotations": 0.5, "time": 1.0}}),
        )
        .await;
    assert_eq!(a.status, 200, "{}", a.text);
    let v = a.json();
    let r = omnisim::simulation::simulate(
        &omnisim::scenarios::find("paperB-mecanum-square-omni")
            .unwrap()
            .request(),
    )
    .unwrap();
    let core = omnisim::analysis::cost::cost(
        &r.series,
        omnisim::analysis::cost::CostWeights {
            current: 2.0,
            rotations: 0.5,
            time: 1.0,
        },
        Default::default(),
    );
    assert!(
        (v["value"].as_f64().unwrap() - core.value).abs() < 1e-9,
        "{v}"
    );
    assert!((v["terms"]["current"].as_f64().unwrap() - core.terms.current).abs() < 1e-9);
    // The SUMMARY's cost (weights 1) uses the same code.
    let run = app.get_run(&id).await;
    let ones = app
        .post_json("/api/cost", &json!({"run_id": id}))
        .await
        .json();
    assert!(
        (ones["value"].as_f64().unwrap() - run["summary"]["cost"]["value"].as_f64().unwrap()).abs()
            < 1e-9
    );
    let sum = app
        .post_json("/api/cost", &json!({"run_id": id, "form": "sample_sum"}))
        .await
        .json();
    assert!(
        sum["terms"]["current"].as_f64().unwrap()
            > 100.0 * ones["terms"]["current"].as_f64().unwrap()
    );
    // Errors: unknown run, bad weight, unknown form.
    assert_eq!(
        app.post_json("/api/cost", &json!({"run_id": "nope"}))
            .await
            .status,
        404
    );
    let bad = app
        .post_json(
            "/api/cost",
            &json!({"run_id": id, "weights": {"time": -1.0}}),
        )
        .await;
    assert_eq!(
        (bad.status, bad.error_path().as_str()),
        (422, "weights.time")
    );
    assert_eq!(
        app.post_json("/api/cost", &json!({"run_id": id, "form": "median"}))
            .await
            .status,
        422
    );
}

#[tokio::test]
async fn decisions_answer_live_and_refuse_inputs_outside_the_unit_interval() {
    let app = spawn_app();
    let a = app
        .post_json(
            "/api/decisions",
            &json!({"precision": 0.5, "energy": 0.5, "maneuverability": 0.8, "time": 0.5}),
        )
        .await;
    assert_eq!(a.status, 200, "{}", a.text);
    let v = a.json();
    assert_eq!(v["recommendation"], "omni");
    assert_eq!(v["rules"].as_array().unwrap().len(), 10);
    assert!((v["rules"][6]["strength"].as_f64().unwrap() - 0.6).abs() < 1e-12);
    let none = app
        .post_json(
            "/api/decisions",
            &json!({"precision": 0.5, "energy": 0.5, "maneuverability": 0.5, "time": 0.5}),
        )
        .await
        .json();
    assert!(none["omni_drive"].is_null() && none["differential_drive"].is_null());
    assert_eq!(none["recommendation"], "undecided");
    let bad = app
        .post_json(
            "/api/decisions",
            &json!({"precision": 1.5, "energy": 0.5, "maneuverability": 0.5, "time": 0.5}),
        )
        .await;
    assert_eq!((bad.status, bad.error_path().as_str()), (422, "precision"));
    let missing = app
        .post_json(
            "/api/decisions",
            &json!({"precision": 0.5, "energy": 0.5, "maneuverability": 0.5}),
        )
        .await;
    assert_eq!(
        (missing.status, missing.error_path().as_str()),
        (422, "time")
    );
    // The default system round-trips through the API and can be edited.
    let mut system = app.get("/api/decisions/system").await.json();
    assert_eq!(system["rules"].as_array().unwrap().len(), 10);
    system["rules"][6]["weight"] = json!(0.5);
    let weighted = app.post_json("/api/decisions", &json!({"precision": 0.5, "energy": 0.5, "maneuverability": 0.8, "time": 0.5, "system": system})).await.json();
    assert!((weighted["rules"][6]["strength"].as_f64().unwrap() - 0.3).abs() < 1e-12);
    system["rules"][0]["if"][0]["variable"] = json!("speed");
    let bad = app.post_json("/api/decisions", &json!({"precision": 0.5, "energy": 0.5, "maneuverability": 0.8, "time": 0.5, "system": system})).await;
    assert_eq!(
        (bad.status, bad.error_path().as_str()),
        (422, "system.rules[0].if[0].variable")
    );
}

#[tokio::test]
async fn a_mode_plan_is_stored_and_compares_the_pure_plans() {
    let app = spawn_app();
    let a = app.post_json("/api/mode-plans", &json!({"scenario": "paperB-mecanum-square-omni", "precision": 0.5, "maneuverability": 0.8})).await;
    assert_eq!(a.status, 201, "{}", a.text);
    let v = a.json();
    assert_eq!(v["segments"].as_array().unwrap().len(), 4);
    assert!(
        v["plans"]["differential"]["cost"].as_f64().unwrap()
            > v["plans"]["omni"]["cost"].as_f64().unwrap()
    );
    let id = v["id"].as_str().unwrap();
    let again = app.get(&format!("/api/mode-plans/{id}")).await;
    assert_eq!(again.status, 200);
    assert_eq!(again.json(), v);
    assert_eq!(app.get("/api/mode-plans/nope").await.status, 404);
    let skid = app.post_json("/api/mode-plans", &json!({"scenario": "paperB-differential-square", "precision": 0.5, "maneuverability": 0.8})).await;
    assert_eq!((skid.status, skid.error_path().as_str()), (422, "robot"));
    assert_eq!(
        app.post_json(
            "/api/mode-plans",
            &json!({"scenario": "nope", "precision": 0.5, "maneuverability": 0.8})
        )
        .await
        .status,
        404
    );
}

#[tokio::test]
async fn sizing_reproduces_paper_a_and_names_bad_fields() {
    let app = spawn_app();
    let a = app.post_json("/api/sizing", &json!({"mass_kg": 3.0, "wheel_mass_kg": 0.05, "wheel_radius_m": 0.03, "wheel_count": 4, "accel_m_s2": 1.0, "speed_m_s": 0.5, "mu": 0.3})).await;
    assert_eq!(a.status, 200, "{}", a.text);
    let v = a.json();
    assert!((v["gravity_n"].as_f64().unwrap() - 29.43).abs() < 0.005);
    assert!((v["friction_n"].as_f64().unwrap() - 8.83).abs() < 0.005);
    assert!((v["inertia_n"].as_f64().unwrap() - 3.0).abs() < 1e-12);
    let bad = app.post_json("/api/sizing", &json!({"mass_kg": 3.0, "wheel_mass_kg": 0.05, "wheel_radius_m": 0.0, "accel_m_s2": 1.0, "speed_m_s": 0.5, "mu": 0.3})).await;
    assert_eq!(
        (bad.status, bad.error_path().as_str()),
        (422, "wheel_radius_m")
    );
}

/// Issue 29 item 8: stored mode plans are listed (newest first, paged) so they can be
/// reopened, and each segment of a plan says why it got its mode.
#[tokio::test]
async fn mode_plans_are_listed_and_each_segment_gives_its_reason() {
    let app = spawn_app();
    assert_eq!(app.get("/api/mode-plans").await.json()["items"], json!([]));
    let mut ids = Vec::new();
    for (p, m) in [(0.5, 0.5), (0.2, 0.9), (0.9, 0.1)] {
        let body =
            json!({"scenario": "paperB-mecanum-square-omni", "precision": p, "maneuverability": m});
        let answer = app.post_json("/api/mode-plans", &body).await;
        assert_eq!(answer.status, 201, "{}", answer.text);
        let plan = answer.json();
        for s in plan["segments"].as_array().unwrap() {
            let r = &s["reason"];
            assert!(
                r["text"]
                    .as_str()
                    .unwrap()
                    .starts_with(s["mode"].as_str().unwrap()),
                "{r}"
            );
            assert!(r["worse_on_both"].is_boolean());
            assert!(!r["decided_by"].as_array().unwrap().is_empty(), "{r}");
            for input in ["precision", "energy", "maneuverability", "time"] {
                let grades = &r["memberships"][input];
                assert!(
                    grades["LOW"].is_number() && grades["HIGH"].is_number(),
                    "{r}"
                );
            }
        }
        ids.push(plan["id"].as_str().unwrap().to_string());
    }
    let page = app.get("/api/mode-plans?limit=2").await;
    assert_eq!(page.status, 200, "{}", page.text);
    let page = page.json();
    let listed: Vec<&str> = page["items"]
        .as_array()
        .unwrap()
        .iter()
        .map(|i| i["id"].as_str().unwrap())
        .collect();
    assert_eq!(listed, [ids[2].as_str(), ids[1].as_str()], "newest first");
    assert_eq!(page["items"][0]["status"], "done");
    assert_eq!(page["items"][0]["precision"], 0.9);
    assert_eq!(page["items"][0]["segments"], 4);
    assert_eq!(page["items"][0]["architecture"], "mecanum");
    let cursor = page["next_cursor"].as_str().unwrap();
    let rest = app
        .get(&format!("/api/mode-plans?limit=2&cursor={cursor}"))
        .await
        .json();
    assert_eq!(rest["items"].as_array().unwrap().len(), 1);
    assert_eq!(rest["items"][0]["id"], ids[0].as_str());
    assert_eq!(rest["next_cursor"], Value::Null);
    let bad = app.get("/api/mode-plans?limit=0").await;
    assert_eq!(bad.status, 400, "{}", bad.text);
}
