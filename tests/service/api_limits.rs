//! Issue 16, bounded work: every size that drives memory or time has a limit checked
//! before anything is allocated, with a 422 at its path, and the server stays up.
//! Each case is a request that, before the limits, aborted the process, panicked, ate
//! gigabytes or finished as a "done" run of no samples.

use crate::common;

use common::*;
use serde_json::{Value, json};

/// Posts a run and expects a 422 at `path`; then the server must still answer.
async fn refused_at(app: &TestApp, body: &Value, path: &str) -> Value {
    let answer = app.post_json("/api/runs", body).await;
    assert_eq!(answer.status, 422, "{}", answer.text);
    assert_eq!(answer.error_path(), path, "{}", answer.text);
    let health = app.get("/api/health").await;
    assert_eq!(
        health.status, 200,
        "the server must survive: {}",
        health.text
    );
    answer.json()
}

fn ring(count: Value) -> Value {
    let mut robot = inline_robot();
    robot["layout"] = json!({
        "type": "omni_ring", "count": count, "mount_radius_m": 0.3, "wheel_radius_m": 0.05
    });
    robot
}

#[tokio::test]
async fn a_wheel_count_of_two_billion_is_refused_and_the_server_stays_up() {
    let app = spawn_app();
    let body = json!({"robot": ring(json!(2_000_000_000u64)), "trajectory": square_trajectory()});
    let answer = refused_at(&app, &body, "robot.layout.count").await;
    let message = answer["error"]["message"].as_str().unwrap().to_string();
    assert!(message.contains("64"), "{message}");
    // 1e19 panicked in expand_layout with `capacity overflow`; 10 000 grew past 3 GB.
    for count in [
        json!(10_000_000_000_000_000_000u64),
        json!(10_000),
        json!(65),
    ] {
        let body = json!({"robot": ring(count), "trajectory": square_trajectory()});
        refused_at(&app, &body, "robot.layout.count").await;
    }
    // The largest accepted ring still runs.
    let body =
        json!({"robot": ring(json!(64)), "trajectory": square_trajectory(), "sample_hz": 50});
    let id = app.create_run(&body).await;
    let run = app
        .wait_finished(&id, std::time::Duration::from_secs(30))
        .await;
    let run: Value = serde_json::from_str(&run).unwrap();
    assert_eq!(run["status"], "done", "{run}");
    assert_eq!(run["summary"]["motors"].as_array().unwrap().len(), 64);
}

#[tokio::test]
async fn a_list_of_too_many_wheels_is_refused() {
    let app = spawn_app();
    let wheel = json!({"x_m": 0.2, "y_m": 0.1, "radius_m": 0.05, "roller_angle_deg": 90});
    let mut robot = inline_robot();
    robot.as_object_mut().unwrap().remove("layout");
    robot["wheels"] = Value::Array(vec![wheel; 65]);
    let body = json!({"robot": robot, "trajectory": square_trajectory()});
    refused_at(&app, &body, "robot.wheels").await;
}

#[tokio::test]
async fn values_that_overflow_are_refused_with_their_range() {
    let app = spawn_app();
    // `length_m` 1e300 gave a "done" run of 0 samples and an all-zero summary.
    let trajectory = json!({
        "mode": "omni", "segments": [{"type": "line", "length_m": 1e300}]
    });
    let answer = refused_at(
        &app,
        &json!({"robot": inline_robot(), "trajectory": trajectory}),
        "trajectory.segments[0].length_m",
    )
    .await;
    assert!(
        answer["error"]["message"].as_str().unwrap().contains("m"),
        "the message names the unit: {answer}"
    );
    // `t_s` 1e17 did the same through a commanded series.
    let commanded = json!({
        "mode": "omni",
        "commanded": [
            {"t_s": 0.0, "vx_m_s": 0.1, "vy_m_s": 0.0, "omega_rad_s": 0.0},
            {"t_s": 1e17, "vx_m_s": 0.1, "vy_m_s": 0.0, "omega_rad_s": 0.0}
        ]
    });
    refused_at(
        &app,
        &json!({"robot": inline_robot(), "trajectory": commanded}),
        "trajectory.commanded[1].t_s",
    )
    .await;
    // A commanded span within each time's range but too long in all.
    let long_span = json!({
        "mode": "omni",
        "commanded": [
            {"t_s": 0.0, "vx_m_s": 0.1, "vy_m_s": 0.0, "omega_rad_s": 0.0},
            {"t_s": 5e9, "vx_m_s": 0.1, "vy_m_s": 0.0, "omega_rad_s": 0.0}
        ]
    });
    refused_at(
        &app,
        &json!({"robot": inline_robot(), "trajectory": long_span}),
        "trajectory.commanded",
    )
    .await;
    // `mass_kg` 1e300 gave `null` currents.
    let mut heavy = inline_robot();
    heavy["mass_kg"] = json!(1e300);
    refused_at(
        &app,
        &json!({"robot": heavy, "trajectory": square_trajectory()}),
        "robot.mass_kg",
    )
    .await;
    // Many segments each in range whose sum lasts too long.
    let segments: Vec<Value> = (0..3)
        .map(|_| json!({"type": "hold", "duration_s": 9e5}))
        .collect();
    refused_at(
        &app,
        &json!({"robot": inline_robot(), "trajectory": {"mode": "omni", "segments": segments}}),
        "trajectory.segments",
    )
    .await;
    assert_eq!(app.count_rows("runs").await, 0, "nothing refused is stored");
}

#[tokio::test]
async fn too_many_segments_are_refused_for_runs_and_for_the_mode_planner() {
    let app = spawn_app();
    let line = json!({"type": "line", "dx_m": 0.01, "dy_m": 0.0});
    let many = |n: usize| json!({"mode": "omni", "segments": vec![line.clone(); n]});
    refused_at(
        &app,
        &json!({"robot": inline_robot(), "trajectory": many(10_001)}),
        "trajectory.segments",
    )
    .await;
    // The planner simulates each segment twice: 20 000 took 14 s and 2 GB.
    let plan = |n: usize| {
        json!({
            "robot": inline_robot(), "trajectory": many(n),
            "precision": 0.5, "maneuverability": 0.5
        })
    };
    let answer = app.post_json("/api/mode-plans", &plan(1_001)).await;
    assert_eq!(answer.status, 422, "{}", answer.text);
    assert_eq!(
        answer.error_path(),
        "trajectory.segments",
        "{}",
        answer.text
    );
    let answer = app.post_json("/api/mode-plans", &plan(20_000)).await;
    assert_eq!(answer.status, 422, "{}", answer.text);
    assert_eq!(app.get("/api/health").await.status, 200);
}

#[tokio::test]
async fn the_sample_cap_is_on_samples_times_motors() {
    // No workers: the accepted run only has to be accepted, not computed.
    let app = spawn_app_with(|config| config.workers = Some(0));
    // 200 s at 10 kHz is 2 M samples: accepted for four motors (8 M cells), refused for
    // 64 (128 M cells).
    let trajectory = json!({
        "mode": "omni", "segments": [{"type": "hold", "duration_s": 200.0}]
    });
    let body = json!({"robot": ring(json!(64)), "trajectory": trajectory, "sample_hz": 10_000});
    let answer = refused_at(&app, &body, "sample_hz").await;
    assert!(
        answer["error"]["message"]
            .as_str()
            .unwrap()
            .contains("motors"),
        "{answer}"
    );
    let four =
        json!({"robot": inline_robot(), "trajectory": body["trajectory"], "sample_hz": 10_000});
    let accepted = app.post_json("/api/runs", &four).await;
    assert_eq!(accepted.status, 202, "{}", accepted.text);
}

#[tokio::test]
async fn the_openapi_document_gives_every_range() {
    let app = spawn_app();
    let doc = app.get("/api/openapi.json").await.json();
    let robot = &doc["components"]["schemas"]["RobotDocument"];
    assert_eq!(
        robot["properties"]["mass_kg"]["maximum"].as_f64(),
        Some(1e5)
    );
    assert_eq!(
        robot["properties"]["mass_kg"]["minimum"].as_f64(),
        Some(1e-3)
    );
    assert_eq!(
        robot["properties"]["layout"]["properties"]["count"]["maximum"].as_f64(),
        Some(64.0)
    );
    let trajectory = &doc["components"]["schemas"]["TrajectoryDocument"];
    assert_eq!(
        trajectory["properties"]["segments"]["maxItems"].as_f64(),
        Some(10_000.0)
    );
    assert_eq!(
        trajectory["properties"]["segments"]["items"]["properties"]["length_m"]["maximum"].as_f64(),
        Some(1e6)
    );
}

fn heavy_sweep() -> Value {
    let voltages: Vec<f64> = (0..16).map(|k| 6.0 + 0.5 * k as f64).collect();
    json!({
        "scenarios": ["paperA-mecanum-forward", "paperA-mecanum-lateral", "paperA-mecanum-rotation"],
        "voltages_v": voltages
    })
}

/// Time from submitting the paper C omni run to its being done.
async fn paper_run_time(app: &TestApp) -> std::time::Duration {
    let start = std::time::Instant::now();
    let id = app
        .create_run(&json!({"scenario": "paperC-omni-square"}))
        .await;
    let run = app
        .wait_finished(&id, std::time::Duration::from_secs(60))
        .await;
    let run: Value = serde_json::from_str(&run).unwrap();
    assert_eq!(run["status"], "done", "{run}");
    start.elapsed()
}

/// Issue 16 item 2: long work never blocks short work. Four heavy voltage sweeps are in
/// flight (minutes of dynamic simulation between them); a paper run submitted after them
/// still finishes in under a second, or, on a loaded machine, within a few times its
/// time on the same server without them. Before, the sweeps held both simulation threads
/// and the run waited for a whole sweep.
#[tokio::test]
async fn four_heavy_sweeps_do_not_make_a_paper_run_wait() {
    // A budget that outlasts the paper run but ends the sweeps soon after the test.
    let app = spawn_app_with(|config| config.job_time_limit_s = 15.0);
    let baseline = paper_run_time(&app).await;
    let url = app.url("/api/voltage-sweeps");
    let client = reqwest::Client::new();
    let sweeps: Vec<_> = (0..4)
        .map(|_| {
            let request = client.post(&url).json(&heavy_sweep()).send();
            tokio::spawn(request)
        })
        .collect();
    // Let the sweeps reach the server and start computing.
    tokio::time::sleep(std::time::Duration::from_millis(300)).await;
    let loaded = paper_run_time(&app).await;
    assert!(
        loaded < std::time::Duration::from_secs(1) || loaded < baseline * 4,
        "a paper run took {loaded:?} behind four sweeps ({baseline:?} alone)"
    );
    assert!(
        sweeps.iter().all(|s| !s.is_finished()),
        "the sweeps must still be computing for the test to mean anything"
    );
    for s in sweeps {
        s.abort();
    }
}

/// A sweep past the server's time budget is stopped and answered 422 `over_budget`; the
/// server then computes the next request as usual.
#[tokio::test]
async fn a_sweep_past_its_time_budget_is_stopped_with_a_clear_error() {
    let app = spawn_app_with(|config| config.job_time_limit_s = 0.2);
    let start = std::time::Instant::now();
    let answer = app.post_json("/api/voltage-sweeps", &heavy_sweep()).await;
    eprintln!("over budget answered after {:?}", start.elapsed());
    assert_eq!(answer.status, 422, "{}", answer.text);
    assert_eq!(answer.error_code(), "over_budget", "{}", answer.text);
    assert!(
        answer.json()["error"]["message"]
            .as_str()
            .unwrap()
            .contains("budget"),
        "{}",
        answer.text
    );
    assert_eq!(app.count_rows("voltage_sweeps").await, 0);
    // The server goes on as usual.
    paper_run_time(&app).await;
}

/// A log of 100 000 columns took 10 s to preview (detection is quadratic in the column
/// count); now it is a 422 at the header line, and nothing is stored.
#[tokio::test]
async fn a_log_with_too_many_columns_is_refused_at_its_header() {
    let app = spawn_app();
    let columns = 100_000;
    let mut file = String::from("t_s");
    for k in 1..columns {
        file.push_str(&format!(",I{k}"));
    }
    file.push('\n');
    for row in 0..3 {
        file.push_str(&format!("{}", row as f64 * 0.01));
        for _ in 1..columns {
            file.push_str(",0.5");
        }
        file.push('\n');
    }
    for route in ["/api/experiments/preview", "/api/experiments"] {
        let answer = app
            .post_raw(route, "text/csv", file.clone().into_bytes())
            .await;
        assert_eq!(answer.status, 422, "{route}: {}", answer.text);
        let details = &answer.json()["error"]["details"];
        assert_eq!(details["line"], 1, "{}", answer.text);
        assert_eq!(details["column"], 1025, "{}", answer.text);
    }
    assert_eq!(app.count_rows("experiments").await, 0);
    assert_eq!(app.get("/api/health").await.status, 200);
}

/// A request target or header section over the router's limits gets 414/431 with the
/// API.md error body (issue 16 item 7), and the server keeps answering; one within them
/// is served as before.
#[tokio::test]
async fn a_long_target_and_too_many_headers_get_error_bodies() {
    let app = spawn_app();
    let long = format!("/api/runs?label={}", "x".repeat(20 * 1024));
    let answer = app.get(&long).await;
    assert_eq!(answer.status, 414, "{}", answer.text);
    assert_eq!(answer.error_code(), "uri_too_long");
    assert_eq!(answer.json()["error"]["details"]["limit"], 16 * 1024);

    let mut request = app.client.get(app.url("/api/health"));
    for k in 0..150 {
        request = request.header(format!("x-filler-{k}"), "1");
    }
    let response = request.send().await.unwrap();
    assert_eq!(response.status().as_u16(), 431);
    let body: Value = response.json().await.unwrap();
    assert_eq!(body["error"]["code"], "headers_too_large");
    assert!(body["error"]["details"]["fields"].as_u64().unwrap() > 100);

    let big = "y".repeat(40 * 1024);
    let response = app
        .client
        .get(app.url("/api/health"))
        .header("x-big", big)
        .send()
        .await
        .unwrap();
    assert_eq!(response.status().as_u16(), 431);
    let body: Value = response.json().await.unwrap();
    assert_eq!(body["error"]["code"], "headers_too_large");

    // Within the limits, as before.
    let fine = format!("/api/runs?label={}", "x".repeat(100));
    assert_eq!(app.get(&fine).await.status, 200);
    assert_eq!(app.get("/api/health").await.status, 200);
}

/// A configurable per-job memory budget (`--job-memory-limit-mb`): a run whose series
/// would need more is a 422 at `sample_hz` before anything is queued, for a run, each
/// run of a comparison or sweep and each motion of a voltage sweep; a lighter request
/// is served.
#[tokio::test]
async fn a_run_over_the_memory_budget_is_refused_before_it_is_queued() {
    let app = spawn_app_with(|config| config.job_memory_limit_mb = 1.0);
    // 10 s at 1 kHz, 17 columns, two copies: about 2.6 MiB.
    let heavy = app
        .post_json(
            "/api/runs",
            &json!({"scenario": "paperC-omni-square", "sample_hz": 1000}),
        )
        .await;
    assert_eq!(heavy.status, 422, "{}", heavy.text);
    assert_eq!(heavy.error_code(), "over_memory_budget");
    assert_eq!(heavy.error_path(), "sample_hz");
    let need = heavy.json()["error"]["details"]["estimated_bytes"]
        .as_u64()
        .unwrap();
    // 10 001 samples × (5 + 3·4) columns × 8 bytes × 2.
    assert_eq!(need, 10_001 * 17 * 16);
    let light = app
        .post_json(
            "/api/runs",
            &json!({"scenario": "paperC-omni-square", "sample_hz": 100}),
        )
        .await;
    assert_eq!(light.status, 202, "{}", light.text);

    let comparison = app
        .post_json(
            "/api/comparisons",
            &json!({"scenario": "paperC-omni-square", "robots": ["paperC-omni-square"]}),
        )
        .await;
    assert_eq!(comparison.status, 422, "{}", comparison.text);
    assert_eq!(comparison.error_path(), "robots[0].sample_hz");
    let sweep = app
        .post_json(
            "/api/sweeps",
            &json!({"base": {"scenario": "paperC-omni-square"}, "grid": {"robot.mass_kg": [10, 20]}}),
        )
        .await;
    assert_eq!(sweep.status, 422, "{}", sweep.text);
    assert_eq!(sweep.error_path(), "base.sample_hz");
    let voltages = app
        .post_json(
            "/api/voltage-sweeps",
            &json!({"scenarios": ["paperA-mecanum-forward"], "voltages_v": [12.0]}),
        )
        .await;
    assert_eq!(voltages.status, 422, "{}", voltages.text);
    assert_eq!(voltages.error_path(), "scenarios[0].sample_hz");
    assert_eq!(app.count_rows("comparisons").await, 0);
    assert_eq!(app.count_rows("long_jobs").await, 0);
}

/// Sends `bytes` on a fresh connection and reads the answer until the server closes it.
async fn raw_exchange(app: &TestApp, bytes: &[u8]) -> String {
    use tokio::io::{AsyncReadExt, AsyncWriteExt};
    let addr = app.base.trim_start_matches("http://");
    let mut socket = tokio::net::TcpStream::connect(addr).await.unwrap();
    // The server may answer and close before it has read everything (a too-long
    // target): a failed write is then expected, the answer is what counts.
    let _ = socket.write_all(bytes).await;
    let mut answer = Vec::new();
    let read = tokio::time::timeout(
        std::time::Duration::from_secs(20),
        socket.read_to_end(&mut answer),
    )
    .await
    .expect("the server closes the connection after its answer");
    if answer.is_empty() {
        read.unwrap();
    }
    String::from_utf8(answer).unwrap()
}

/// Requests hyper refuses before any of our code runs (not HTTP, a target over its
/// 64 KiB, headers over its 256 KiB) get their status with the API.md error body and
/// the security headers, like every other answer (issue 16 item 7); the server keeps
/// answering, and ordinary answers on a kept-alive connection are untouched.
#[tokio::test]
async fn requests_hyper_refuses_itself_get_error_bodies_too() {
    let app = spawn_app();
    let mut tls_hello = vec![0x16, 0x03, 0x01, 0x02, 0x00, 0x01, 0x00, 0x01, 0xfc, 0x03];
    tls_hello.extend([0u8; 200]);
    let huge_target = format!("GET /{} HTTP/1.1\r\nHost: x\r\n\r\n", "a".repeat(70_000));
    let huge_header = format!(
        "GET /api/health HTTP/1.1\r\nHost: x\r\nX-Big: {}\r\n\r\n",
        "y".repeat(300_000)
    );
    let cases: [(&[u8], u16, &str); 4] = [
        (&tls_hello, 400, "malformed_request"),
        (
            b"GET /api/health HTTP/1.1\r\nno colon here\r\n\r\n",
            400,
            "malformed_request",
        ),
        (huge_target.as_bytes(), 414, "uri_too_long"),
        (huge_header.as_bytes(), 431, "headers_too_large"),
    ];
    for (bytes, status, code) in cases {
        let answer = raw_exchange(&app, bytes).await;
        let (head, body) = answer.split_once("\r\n\r\n").expect("a head and a body");
        assert!(
            head.starts_with(&format!("HTTP/1.1 {status} ")),
            "{code}: {head}"
        );
        let head = head.to_ascii_lowercase();
        assert!(head.contains("content-type: application/json"), "{head}");
        assert!(head.contains("x-content-type-options: nosniff"), "{head}");
        let body: Value = serde_json::from_str(body).expect("a JSON body");
        assert_eq!(body["error"]["code"], code, "{body}");
        assert!(body["error"]["message"].is_string(), "{body}");
        assert!(body["error"]["details"].is_object(), "{body}");
        assert_eq!(app.get("/api/health").await.status, 200);
    }

    // Two requests on one kept-alive connection: both answered as the router made them.
    let host = app.base.trim_start_matches("http://");
    let two = format!(
        "GET /api/health HTTP/1.1\r\nHost: {host}\r\n\r\nGET /api/runs/nothing HTTP/1.1\r\nHost: {host}\r\nConnection: close\r\n\r\n"
    );
    let answer = raw_exchange(&app, two.as_bytes()).await;
    assert_eq!(answer.matches("HTTP/1.1 ").count(), 2, "{answer}");
    assert!(answer.starts_with("HTTP/1.1 200 OK\r\n"), "{answer}");
    let second = &answer[answer.rfind("HTTP/1.1 ").unwrap()..];
    assert!(second.starts_with("HTTP/1.1 404"), "{second}");
    assert!(second.contains("\"code\":\"not_found\""), "{second}");
}

/// Posts `body` to `route` and expects a 422 at `path` that names the range.
async fn refused_on(app: &TestApp, route: &str, body: &Value, path: &str) {
    let answer = app.post_json(route, body).await;
    assert_eq!(answer.status, 422, "{route} {body}: {}", answer.text);
    assert_eq!(answer.error_path(), path, "{route}: {}", answer.text);
}

/// Issue 30 item 3: the top-level `supply_v` of 1.7e308 gave a "done" run with null
/// energy and power, 1e300 an energy of 2.1e301 J, `sample_hz` 1e-300 two samples and a
/// wrong energy. The same numbers enter through comparisons, sweep grids, voltage sweeps,
/// validations and experiment metadata: one table (`model/limits.rs`) bounds them all.
#[tokio::test]
async fn top_level_supply_and_sample_rate_are_bounded_on_every_route() {
    let app = spawn_app();
    let run = |extra: Value| {
        let mut body = json!({"robot": inline_robot(), "trajectory": square_trajectory()});
        for (k, v) in extra.as_object().unwrap() {
            body[k] = v.clone();
        }
        body
    };
    for (extra, path) in [
        (json!({"supply_v": 1.7e308}), "supply_v"),
        (json!({"supply_v": 1e300}), "supply_v"),
        (json!({"supply_v": 1e-300}), "supply_v"),
        (json!({"sample_hz": 1e-300}), "sample_hz"),
        (json!({"sample_hz": 0.5}), "sample_hz"),
        (json!({"sample_hz": 1e6}), "sample_hz"),
    ] {
        let answer = app.post_json("/api/runs", &run(extra.clone())).await;
        assert_eq!(answer.status, 422, "{extra}: {}", answer.text);
        assert_eq!(answer.error_path(), path, "{}", answer.text);
        let message = answer.json()["error"]["message"]
            .as_str()
            .unwrap()
            .to_string();
        assert!(
            message.contains(" V") || message.contains(" Hz"),
            "the message names the unit: {message}"
        );
    }
    // The bounds themselves are accepted.
    let id = app
        .create_run(&run(json!({"supply_v": 1e5, "sample_hz": 1.0})))
        .await;
    let done: Value = serde_json::from_str(
        &app.wait_finished(&id, std::time::Duration::from_secs(30))
            .await,
    )
    .unwrap();
    assert_eq!(done["status"], "done", "{done}");
    refused_on(
        &app,
        "/api/comparisons",
        &json!({"trajectory": square_trajectory(), "robots": [inline_robot()], "supply_v": 1e300}),
        "supply_v",
    )
    .await;
    refused_on(
        &app,
        "/api/comparisons",
        &json!({"trajectory": square_trajectory(), "robots": [inline_robot()], "sample_hz": 1e-300}),
        "sample_hz",
    )
    .await;
    refused_on(
        &app,
        "/api/sweeps",
        &json!({"base": {"scenario": "paperC-omni-square", "sample_hz": 100},
                "grid": {"supply_v": [12, 1.7e308]}}),
        "grid.supply_v[1]",
    )
    .await;
    refused_on(
        &app,
        "/api/sweeps",
        &json!({"base": {"scenario": "paperC-omni-square", "sample_hz": 100},
                "random": {"n": 3, "ranges": {"sample_hz": [1e-300, 1e-299]}}}),
        "random.ranges.sample_hz",
    )
    .await;
    refused_on(
        &app,
        "/api/voltage-sweeps",
        &json!({"scenarios": ["paperA-mecanum-forward"], "voltages_v": [6.5, 1e-300], "sample_hz": 200.0}),
        "voltages_v[1]",
    )
    .await;
    refused_on(
        &app,
        "/api/voltage-sweeps",
        &json!({"scenarios": ["paperA-mecanum-forward"], "voltages_v": [6.5], "sample_hz": 1e-300}),
        "scenarios[0].sample_hz",
    )
    .await;
    let meta = json!({"supply_v": 1e300});
    let answer = app
        .upload_multipart("log.csv", b"time_s,M1 [A]\n0,0.1\n0.1,0.2\n", Some(&meta))
        .await;
    assert_eq!(answer.status, 422, "{}", answer.text);
    assert_eq!(answer.error_path(), "meta.supply_v", "{}", answer.text);
    let answer = app
        .upload_multipart(
            "log.csv",
            b"time_s,M1 [A],M2 [A],M3 [A],M4 [A]\n0,0.1,0.1,0.1,0.1\n0.5,0.2,0.2,0.2,0.2\n1,0.1,0.1,0.1,0.1\n",
            None,
        )
        .await;
    assert_eq!(answer.status, 201, "{}", answer.text);
    let experiment_id = answer.json()["id"].as_str().unwrap().to_string();
    refused_on(
        &app,
        "/api/validations",
        &json!({"run_id": id, "experiment_id": experiment_id, "options": {"supply_v": 1e300}}),
        "options.supply_v",
    )
    .await;
}

/// A robot whose fastest electrical mode is extreme (1 nH beside 0.94 Ω: τ = 1 ns)
/// needs ~1e9 steps per second of motion at the dynamic model's default step, beyond its
/// 2e7. The README promises a 422 at POST; it was a 202 and a run failed later.
#[tokio::test]
async fn a_dynamic_run_beyond_the_step_limit_is_refused_at_post() {
    let app = spawn_app();
    let mut robot = inline_robot();
    robot["motor"]["inductance_h"] = json!(1e-9);
    let body = json!({"robot": robot, "trajectory": square_trajectory(), "model": "dynamic",
                      "sample_hz": 100});
    let answer = refused_at(&app, &body, "robot").await;
    let message = answer["error"]["message"].as_str().unwrap();
    assert!(message.contains("steps"), "{message}");
    // A voltage sweep of it too, before it is queued as a long job.
    refused_on(
        &app,
        "/api/voltage-sweeps?wait=false",
        &json!({"robot": robot, "trajectory": square_trajectory(), "voltages_v": [12.0],
                "sample_hz": 100}),
        "robot",
    )
    .await;
    // The quasi-static model has no step: the same robot runs.
    let mut quasi = body.clone();
    quasi["model"] = json!("quasi_static");
    let id = app.create_run(&quasi).await;
    let done: Value = serde_json::from_str(
        &app.wait_finished(&id, std::time::Duration::from_secs(30))
            .await,
    )
    .unwrap();
    assert_eq!(done["status"], "done", "{done}");
    assert_eq!(
        app.count_rows("long_jobs").await,
        0,
        "nothing refused is queued"
    );
}

/// Issue 30 item 6: a voltage sweep's progress went back to 0 at each of its points (each
/// run reported its own fraction). Polled while it runs, it only grows, and reaches
/// past the first point's share (so the polls saw more than one point).
#[tokio::test]
async fn a_voltage_sweep_s_progress_never_goes_back() {
    let app = spawn_app_with(|config| config.job_time_limit_s = 70.0);
    let mut sweep = heavy_sweep();
    sweep["sample_hz"] = json!(200.0);
    let answer = app
        .post_json("/api/voltage-sweeps?wait=false", &sweep)
        .await;
    assert_eq!(answer.status, 202, "{}", answer.text);
    let id = answer.json()["id"].as_str().unwrap().to_string();
    let points = 3 * 16;
    let mut seen: Vec<f64> = Vec::new();
    let start = std::time::Instant::now();
    // Watched for 10 s from its first progress (a point takes 0.3-2 s in a debug build;
    // the progress is written every 250 ms), and on until it has passed two points, at
    // most 60 s in all: on a loaded machine the long-work thread (nice 15) may not start
    // at once, nor finish a point within 10 s. No early stop on a value alone: before,
    // each point's progress was in 0..1 and would have passed any threshold within the
    // first point; the 10 s still watch across points.
    let mut running_since: Option<std::time::Instant> = None;
    let passed_two_points = |seen: &[f64]| seen.last().is_some_and(|p| *p > 2.0 / points as f64);
    while start.elapsed() < std::time::Duration::from_secs(60)
        && (running_since.is_none_or(|t| t.elapsed() < std::time::Duration::from_secs(10))
            || !passed_two_points(&seen))
    {
        let view = app.get(&format!("/api/voltage-sweeps/{id}")).await.json();
        if let Some(p) = view["progress"].as_f64() {
            seen.push(p);
            if p > 0.0 && running_since.is_none() {
                running_since = Some(std::time::Instant::now());
            }
        }
        if view["status"] == "done" || view["status"] == "failed" {
            break;
        }
        tokio::time::sleep(std::time::Duration::from_millis(25)).await;
    }
    let _ = app
        .post_raw(
            &format!("/api/voltage-sweeps/{id}/cancel"),
            "application/json",
            "",
        )
        .await;
    for w in seen.windows(2) {
        assert!(w[1] >= w[0], "the progress went back: {seen:?}");
    }
    let last = seen.last().copied().unwrap_or(0.0);
    assert!(
        last > 1.0 / points as f64,
        "the sweep must pass its first point for the test to mean anything: {seen:?}"
    );
}

/// Issue 30 item 1: a one-line CSV (`"1,"` repeated) cost ~87× its size before the
/// reader's 1 024-column check at its header refused it. The upload route counts the
/// first line's fields before any row is split: 422 at line 1, column 1 025, for the
/// upload and its preview; a log whose header carries trailing empty columns is not
/// counted past them.
#[tokio::test]
async fn a_first_line_over_the_column_limit_is_refused_before_it_is_split() {
    let app = spawn_app();
    let file = "1,".repeat(200_000).into_bytes();
    for route in ["/api/experiments/preview", "/api/experiments"] {
        let answer = app.post_raw(route, "text/csv", file.clone()).await;
        assert_eq!(answer.status, 422, "{route}: {}", answer.text);
        assert_eq!(answer.error_code(), "invalid_csv", "{}", answer.text);
        let error = &answer.json()["error"];
        assert_eq!(error["details"]["line"], 1, "{error}");
        assert_eq!(error["details"]["column"], 1025, "{error}");
        assert!(
            error["message"].as_str().unwrap().contains("first line"),
            "refused by the first-line count, not after splitting: {error}"
        );
    }
    // A comment line first, then the wide line: the count is on the first line of text.
    let mut commented = b"# exported by the bench\n".to_vec();
    commented.extend("0.5;".repeat(5000).as_bytes());
    let answer = app.upload_csv(&commented, "").await;
    assert_eq!(answer.status, 422, "{}", answer.text);
    assert_eq!(
        answer.json()["error"]["details"]["line"],
        2,
        "{}",
        answer.text
    );
    // Quoted delimiters and trailing empty columns are not fields.
    let mut header = String::from("time_s,\"M1, left [A]\"");
    header.push_str(&",".repeat(3000));
    let log = format!("{header}\n0,0.1\n0.1,0.2\n0.2,0.1\n");
    let answer = app.upload_csv(log.as_bytes(), "").await;
    assert!(
        !answer.text.contains("first line"),
        "trailing empty columns are not counted: {}",
        answer.text
    );
}

/// Issue 30 item 1: a calibration's case count had no cap (each case ~8 MB; 5 000 cases
/// grew past 4.8 GB), and its memory was never compared with the per-job budget. Now
/// more than 32 cases is a 422 at `cases` before any log is decoded, and the estimate
/// (logs, runs' series and motions per thread) is checked against
/// `--job-memory-limit-mb` like a run's.
#[tokio::test]
async fn a_calibration_s_cases_are_counted_and_its_memory_estimated_before_it_is_queued() {
    let case = json!({"robot": "paperC-omni-square", "sample_hz": 50.0,
                      "measured": {"mean_abs_current_a": [0.58, 0.50, 0.48, 0.60],
                                   "uncertainty_a": 0.0108}});
    let body = |cases: Vec<Value>| {
        json!({"objective": "means", "friction": "contact", "cases": cases,
               "parameters": [{"path": "friction.mu_roller", "min": 0.0, "max": 0.3}]})
    };
    let app = spawn_app();
    let answer = app
        .post_json("/api/calibrations", &body(vec![case.clone(); 33]))
        .await;
    assert_eq!(answer.status, 422, "{}", answer.text);
    assert_eq!(answer.error_path(), "cases", "{}", answer.text);
    assert!(answer.text.contains("32"), "{}", answer.text);
    assert_eq!(app.count_rows("calibrations").await, 0);
    // Within a budget of 1 MiB, one case at 5 kHz (about 11 MB of series) is refused.
    let small = spawn_app_with(|c| c.job_memory_limit_mb = 1.0);
    let mut heavy = case.clone();
    heavy["sample_hz"] = json!(5000.0);
    let answer = small
        .post_json("/api/calibrations", &body(vec![heavy]))
        .await;
    assert_eq!(answer.status, 422, "{}", answer.text);
    assert_eq!(answer.error_code(), "over_memory_budget", "{}", answer.text);
    assert_eq!(answer.error_path(), "cases", "{}", answer.text);
    assert_eq!(small.count_rows("calibrations").await, 0);
    // Its validation options' supply has the run's range too.
    let mut bad_supply = body(vec![case.clone()]);
    bad_supply["options"] = json!({"validation": {"supply_v": 1e300}});
    let answer = app.post_json("/api/calibrations", &bad_supply).await;
    assert_eq!(answer.status, 422, "{}", answer.text);
    assert_eq!(
        answer.error_path(),
        "options.validation.supply_v",
        "{}",
        answer.text
    );
    // 32 light cases are accepted.
    let answer = app
        .post_json("/api/calibrations", &body(vec![case; 32]))
        .await;
    assert_eq!(answer.status, 202, "{}", answer.text);
}
