//! Every error case of API.md over HTTP, with its status, code and `details.path`.

use crate::common;

use common::*;
use serde_json::json;

fn assert_error_shape(answer: &Answer) {
    let body = answer.json();
    let error = &body["error"];
    assert!(error["code"].is_string(), "{}", answer.text);
    assert!(error["message"].is_string(), "{}", answer.text);
    assert!(error["details"].is_object(), "{}", answer.text);
    assert!(
        answer.headers["content-type"]
            .to_str()
            .unwrap()
            .starts_with("application/json")
    );
}

#[tokio::test]
async fn an_unknown_scenario_is_404_at_path_scenario() {
    let app = spawn_app();
    let answer = app
        .post_json("/api/runs", &json!({"scenario": "no-such-scenario"}))
        .await;
    assert_eq!(answer.status, 404);
    assert_error_shape(&answer);
    assert_eq!(answer.error_code(), "unknown_scenario");
    assert_eq!(answer.error_path(), "scenario");
    assert_eq!(app.get("/api/scenarios/no-such-scenario").await.status, 404);
}

#[tokio::test]
async fn an_invalid_robot_field_is_422_at_its_json_path() {
    let app = spawn_app();
    let mut robot = inline_robot();
    robot["mass_kg"] = json!(-5.0);
    let answer = app
        .post_json(
            "/api/runs",
            &json!({"robot": robot, "trajectory": square_trajectory()}),
        )
        .await;
    assert_eq!(answer.status, 422, "{}", answer.text);
    assert_error_shape(&answer);
    assert_eq!(answer.error_path(), "robot.mass_kg");
    assert!(answer.json()["error"]["details"]["errors"].is_array());
}

#[tokio::test]
async fn a_robot_field_of_the_wrong_type_is_422_at_its_json_path() {
    let app = spawn_app();
    let mut robot = inline_robot();
    robot["mass_kg"] = json!("heavy");
    let answer = app
        .post_json(
            "/api/runs",
            &json!({"robot": robot, "trajectory": square_trajectory()}),
        )
        .await;
    assert_eq!(answer.status, 422, "{}", answer.text);
    assert_eq!(answer.error_path(), "robot.mass_kg");
}

/// serde's wording (`invalid type: string "twenty", expected f64`) reaches nobody: the
/// message says in plain words what the field must be, naming the field once; the entry
/// of `details.errors` says it without the path (the page puts it next to the field).
#[tokio::test]
async fn a_wrong_type_is_said_in_plain_words() {
    let app = spawn_app();
    let cases = [
        ("mass_kg", json!("twenty"), "must be a number"),
        ("mass_kg", json!(null), "must be a number"),
        ("mass_kg", json!(true), "must be a number"),
        ("name", json!(12), "must be a text in quotes"),
        ("size_m", json!(0.5), "must be an object"),
        ("friction", json!(3), "must be an object"),
    ];
    for (field, value, plain) in cases {
        let mut robot = inline_robot();
        robot[field] = value.clone();
        let answer = app
            .post_json(
                "/api/runs",
                &json!({"robot": robot, "trajectory": square_trajectory()}),
            )
            .await;
        assert_eq!(answer.status, 422, "{field}={value}: {}", answer.text);
        assert_error_shape(&answer);
        let path = format!("robot.{field}");
        assert_eq!(answer.error_path(), path);
        let error = &answer.json()["error"];
        assert_eq!(
            error["message"],
            format!("{path} {plain}"),
            "{field}={value}"
        );
        assert_eq!(error["details"]["errors"][0]["path"], path.as_str());
        assert_eq!(error["details"]["errors"][0]["message"], plain);
        assert!(!answer.text.contains("invalid type"), "{}", answer.text);
    }
    let answer = app
        .post_json(
            "/api/runs",
            &json!({"scenario": "paperC-omni-square", "model": "magic"}),
        )
        .await;
    assert_eq!(answer.status, 422, "{}", answer.text);
    let message = answer.json()["error"]["message"]
        .as_str()
        .unwrap()
        .to_string();
    assert!(message.starts_with("model must be "), "{message}");
    assert!(
        message.contains("quasi_static")
            && message.contains("dynamic")
            && message.contains("(not \"magic\")"),
        "{message}"
    );
}

#[tokio::test]
async fn a_bad_override_is_422_at_its_path() {
    let app = spawn_app();
    for (body, path) in [
        (
            json!({"scenario": "paperC-omni-square", "supply_v": -12.0}),
            "supply_v",
        ),
        (
            json!({"scenario": "paperC-omni-square", "sample_hz": 0.0}),
            "sample_hz",
        ),
        (
            json!({"scenario": "paperC-omni-square", "model": "magic"}),
            "model",
        ),
        (
            json!({"scenario": "paperC-omni-square", "suply_v": 12.0}),
            "suply_v",
        ),
        (json!({"trajectory": square_trajectory()}), "robot"),
        (json!({"robot": inline_robot()}), "trajectory"),
    ] {
        let answer = app.post_json("/api/runs", &body).await;
        assert_eq!(answer.status, 422, "{body}: {}", answer.text);
        assert_error_shape(&answer);
        assert_eq!(answer.error_path(), path, "{body}");
    }
}

#[tokio::test]
async fn a_skid_steer_robot_asked_to_drive_sideways_is_422() {
    let app = spawn_app();
    let mut robot = inline_robot();
    robot["layout"] =
        json!({"type": "skid_rect", "lx_m": 0.19, "ly_m": 0.2, "wheel_radius_m": 0.05});
    let answer = app
        .post_json(
            "/api/runs",
            &json!({"robot": robot, "trajectory": square_trajectory()}),
        )
        .await;
    assert_eq!(answer.status, 422, "{}", answer.text);
    assert_eq!(answer.error_code(), "not_drivable");
    assert!(
        answer.error_path().starts_with("trajectory.segments["),
        "{}",
        answer.error_path()
    );
}

#[tokio::test]
async fn malformed_json_is_400_with_line_and_column() {
    let app = spawn_app();
    let answer = app
        .post_raw(
            "/api/runs",
            "application/json",
            "{\"scenario\": \"paperC-omni-square\",\n  oops}",
        )
        .await;
    assert_eq!(answer.status, 400, "{}", answer.text);
    assert_error_shape(&answer);
    assert_eq!(answer.error_code(), "malformed_json");
    assert_eq!(answer.json()["error"]["details"]["line"], 2);
    assert!(
        answer.json()["error"]["details"]["column"]
            .as_u64()
            .unwrap()
            > 0
    );
}

#[tokio::test]
async fn a_body_that_is_not_json_typed_is_415() {
    let app = spawn_app();
    for content_type in ["text/plain", "application/x-www-form-urlencoded"] {
        let answer = app
            .post_raw(
                "/api/runs",
                content_type,
                json!({"scenario": "paperC-omni-square"}).to_string(),
            )
            .await;
        assert_eq!(answer.status, 415, "{content_type}");
        assert_error_shape(&answer);
    }
    let no_type = app
        .client
        .post(app.url("/api/runs"))
        .body("{}")
        .send()
        .await
        .unwrap();
    assert_eq!(no_type.status().as_u16(), 415);
}

#[tokio::test]
async fn a_body_over_the_limit_is_413() {
    let app = spawn_app_with(|c| c.body_limit = 64 * 1024);
    let big =
        json!({"scenario": "paperC-omni-square", "label": "x".repeat(100 * 1024)}).to_string();
    let answer = app.post_raw("/api/runs", "application/json", big).await;
    assert_eq!(answer.status, 413, "{}", answer.text);
    assert_error_shape(&answer);
    assert_eq!(answer.error_code(), "too_large");
    let comparison =
        json!({"scenario": "paperC-omni-square", "robots": ["x".repeat(100 * 1024)]}).to_string();
    assert_eq!(
        app.post_raw("/api/comparisons", "application/json", comparison)
            .await
            .status,
        413
    );
}

#[tokio::test]
async fn an_unknown_id_is_404_on_every_run_and_comparison_route() {
    let app = spawn_app();
    let id = "01a2bcde-0000-7000-8000-000000000000";
    for answer in [
        app.get(&format!("/api/runs/{id}")).await,
        app.get(&format!("/api/runs/{id}/series")).await,
        app.get(&format!("/api/runs/{id}/events")).await,
        app.cancel(id).await,
        app.delete(&format!("/api/runs/{id}")).await,
        app.get(&format!("/api/comparisons/{id}")).await,
        app.delete(&format!("/api/comparisons/{id}")).await,
    ] {
        assert_eq!(answer.status, 404, "{}", answer.text);
        assert_error_shape(&answer);
        assert_eq!(answer.json()["error"]["details"]["id"], id);
    }
}

#[tokio::test]
async fn an_unknown_route_is_a_json_404_and_a_wrong_method_a_json_405() {
    let app = spawn_app();
    let answer = app.get("/api/nothing-here").await;
    assert_eq!(answer.status, 404);
    assert_error_shape(&answer);
    let answer = app.delete("/api/scenarios").await;
    assert_eq!(answer.status, 405);
    assert_error_shape(&answer);
}

#[tokio::test]
async fn a_full_queue_is_429_with_retry_after_and_frees_up_on_cancel() {
    let app = spawn_app_with(|c| {
        c.workers = Some(0);
        c.queue_limit = 2;
    });
    let a = app
        .create_run(&json!({"scenario": "paperC-omni-square"}))
        .await;
    app.create_run(&json!({"scenario": "paperC-omni-square"}))
        .await;
    let answer = app
        .post_json("/api/runs", &json!({"scenario": "paperC-omni-square"}))
        .await;
    assert_eq!(answer.status, 429, "{}", answer.text);
    assert_error_shape(&answer);
    assert_eq!(answer.error_code(), "queue_full");
    let retry: u64 = answer.headers["retry-after"]
        .to_str()
        .unwrap()
        .parse()
        .unwrap();
    assert!(retry >= 1);
    let comparison = app
        .post_json(
            "/api/comparisons",
            &json!({"scenario": "paperC-omni-square", "robots": ["paperC-omni-square"]}),
        )
        .await;
    assert_eq!(comparison.status, 429);
    assert_eq!(app.cancel(&a).await.status, 200);
    app.create_run(&json!({"scenario": "paperC-omni-square"}))
        .await;
}

#[tokio::test]
async fn wrong_states_are_409() {
    let app = spawn_app_with(|c| c.workers = Some(0));
    let id = app
        .create_run(&json!({"scenario": "paperC-omni-square"}))
        .await;
    let series = app.get(&format!("/api/runs/{id}/series")).await;
    assert_eq!(series.status, 409);
    assert_error_shape(&series);
    assert_eq!(series.json()["error"]["details"]["status"], "queued");
    app.cancel(&id).await;
    let again = app.cancel(&id).await;
    assert_eq!(again.status, 409);
    assert_eq!(again.error_code(), "run_finished");
}

#[tokio::test]
async fn bad_query_parameters_are_400_at_their_name() {
    let app = spawn_app();
    for (query, path) in [
        ("status=sleeping", "status"),
        ("limit=0", "limit"),
        ("limit=100000", "limit"),
        ("cursor=abc", "cursor"),
    ] {
        let answer = app.get(&format!("/api/runs?{query}")).await;
        assert_eq!(answer.status, 400, "{query}: {}", answer.text);
        assert_error_shape(&answer);
        assert_eq!(answer.error_path(), path);
    }
    let answer = app.get("/api/runs?limit=many").await;
    assert_eq!(answer.status, 400);
    assert_error_shape(&answer);
}

#[tokio::test]
async fn bad_input_leaves_stored_runs_untouched() {
    let app = spawn_app();
    let id = app
        .create_run(&json!({"scenario": "paperC-omni-square", "sample_hz": 100.0}))
        .await;
    let before = app
        .wait_finished(&id, std::time::Duration::from_secs(60))
        .await;
    app.post_raw("/api/runs", "application/json", "{{{{").await;
    app.post_json(
        "/api/runs",
        &json!({"robot": {"mass_kg": "x"}, "trajectory": {}}),
    )
    .await;
    app.cancel(&id).await;
    app.post_raw(&format!("/api/runs/{id}/cancel"), "text/plain", "junk")
        .await;
    assert_eq!(app.get(&format!("/api/runs/{id}")).await.text, before);
    assert_eq!(
        app.get("/api/runs").await.json()["items"]
            .as_array()
            .unwrap()
            .len(),
        1
    );
}
