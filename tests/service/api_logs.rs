//! Measured logs as real labs record them, over HTTP (issue 12): each shape of the issue
//! (three header rows with a units row and trailing `;`, a unit-less ms clock, two motor
//! currents named by side, unsigned currents of a reversing robot) uploads with no
//! options, with the right roles, units, samples and values; a file with no current column
//! previews for mapping by hand; a log of fewer channels than motors is a 422 until
//! `motor_map` pairs them; |I| sensors are compared as |simulated|; offsets come from an
//! idle stretch only. Every synthetic log is made here from the service's own runs.

use crate::common;

use std::time::Duration;

use common::*;
use serde_json::{Value, json};

fn fixture(name: &str) -> Vec<u8> {
    let path = format!("{}/tests/data/logs/{name}", env!("CARGO_MANIFEST_DIR"));
    std::fs::read(&path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

/// A deterministic noise in [−0.5, 0.5).
fn noise(seed: &mut u64) -> f64 {
    *seed ^= *seed << 13;
    *seed ^= *seed >> 7;
    *seed ^= *seed << 17;
    (*seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
}

async fn preview(app: &TestApp, query: &str, file: Vec<u8>) -> Answer {
    app.post_raw(
        &format!("/api/experiments/preview{query}"),
        "text/csv",
        file,
    )
    .await
}

#[tokio::test]
async fn each_lab_shape_previews_and_uploads_with_no_options() {
    let app = spawn_app();
    // Three header rows, `;` and a trailing `;`, ms in the units row.
    let file = fixture("omni3-three-header-rows.csv");
    let p = preview(&app, "", file.clone()).await;
    assert_eq!(p.status, 200, "{}", p.text);
    let p = p.json();
    assert_eq!(p["unmapped"], Value::Null, "{p}");
    assert_eq!(
        p["columns"],
        json!({"time": "time", "M1": "1st motor current", "M2": "2nd motor current", "M3": "3rd motor current"})
    );
    assert_eq!(p["header_rows"].as_array().unwrap().len(), 3);
    assert_eq!(p["header_rows"][1][3], "rad/s");
    assert_eq!(p["column_info"][3]["unit"], "rad/s");
    assert_eq!(p["column_info"][3]["aliases"], json!(["setvel"]));
    assert_eq!(p["column_info"][16]["unit"], "A");
    assert_eq!(p["units"], json!({"time": "ms", "current": "A"}));
    assert_eq!(p["samples"], 300);
    // The first row's values in SI units, against the file's own cells.
    let text = String::from_utf8(file.clone()).unwrap();
    let row3: Vec<&str> = text.lines().nth(4).unwrap().split(';').collect();
    assert_eq!(
        p["rows"][1]["time"].as_f64().unwrap(),
        row3[0].parse::<f64>().unwrap() * 1e-3
    );
    assert_eq!(
        p["rows"][1]["M3"].as_f64().unwrap(),
        row3[18].parse::<f64>().unwrap()
    );
    assert_eq!(p["first_rows"][1][0], row3[0]);
    let up = app.upload_csv(&file, "").await;
    assert_eq!(up.status, 201, "{}", up.text);
    let e = up.json();
    assert_eq!(e["columns"], p["columns"]);
    assert_eq!(e["column_info"], p["column_info"]);
    assert_eq!(e["kept_columns"].as_array().unwrap().len(), 15);
    let id = e["id"].as_str().unwrap();
    // The kept columns come back on request only, in their own unit.
    let plain = app
        .get(&format!("/api/experiments/{id}/series"))
        .await
        .json();
    assert_eq!(plain["columns"], json!(["t_s", "M1_a", "M2_a", "M3_a"]));
    let all = app
        .get(&format!("/api/experiments/{id}/series?kept_columns=true"))
        .await
        .json();
    let xset = numbers(&all["data"]["col:x set speed"]);
    assert_eq!(xset.len(), 300);
    assert_eq!(xset[1], row3[1].parse::<f64>().unwrap());

    // Short names only, a unit-less ms clock: read as ms and said so.
    let p = preview(&app, "", fixture("omni3-short-names-ms-no-unit.csv")).await;
    assert_eq!(p.status, 200, "{}", p.text);
    let p = p.json();
    assert_eq!(p["columns"]["M2"], "m2cur");
    assert_eq!(p["units"]["time"], "ms");
    assert!(
        p["warnings"].to_string().contains("milliseconds"),
        "{}",
        p["warnings"]
    );
    assert!(
        (p["duration_s"].as_f64().unwrap() - 9.9866).abs() < 0.01,
        "{p}"
    );

    // Two motors named by side, an epoch clock, ~6 Hz for 600 s.
    let file = fixture("skid-curL-curR-epoch.csv");
    let up = app.upload_csv(&file, "").await;
    assert_eq!(up.status, 201, "{}", up.text);
    let e = up.json();
    assert_eq!(
        e["columns"],
        json!({"time": "time", "M1": "curL", "M2": "curR"})
    );
    assert_eq!(e["motor_labels"], json!({"1": "left", "2": "right"}));
    assert_eq!(e["kept_columns"], json!(["velL", "velR"]));
    assert_eq!(e["samples"], 3600);
}

#[tokio::test]
async fn a_file_with_no_current_column_previews_for_mapping_and_maps_by_hand() {
    let app = spawn_app();
    let file = b"time;speed;I_out\nms;m/s;A\n0;0.1;1.5\n33;0.2;1.6\n66;0.3;1.7\n".to_vec();
    let p = preview(&app, "", file.clone()).await;
    assert_eq!(p.status, 200, "{}", p.text);
    let body = p.json();
    assert!(
        body["unmapped"]["message"]
            .as_str()
            .unwrap()
            .contains("no current column")
    );
    assert_eq!(body["headers"], json!(["time", "speed", "I_out"]));
    assert_eq!(body["column_info"][2]["unit"], "A");
    assert_eq!(body["first_rows"][2], json!(["66", "0.3", "1.7"]));
    assert_eq!(body["samples"], 0);
    // The upload is the 422 it always was, with a line.
    let up = app.upload_csv(&file, "").await;
    assert_eq!(up.status, 422, "{}", up.text);
    assert_eq!(up.json()["error"]["details"]["line"], 1);
    // Mapped by hand (the dashboard's selects): read, in amperes as the units row says.
    let up = app
        .upload_csv(&file, "columns=M1:I_out&current_unit=A")
        .await;
    assert_eq!(up.status, 201, "{}", up.text);
    assert_eq!(up.json()["columns"], json!({"time": "time", "M1": "I_out"}));
    let meta = json!({"current_unit": "A", "columns": {"M1": "I_out"}, "header_rows": 2});
    let up = app.upload_multipart("x.csv", &file, Some(&meta)).await;
    assert_eq!(up.status, 201, "{}", up.text);
}

#[tokio::test]
async fn an_unknown_query_parameter_is_named_in_details_path() {
    let app = spawn_app();
    let p = preview(&app, "?header_row=3", b"t,M1\n0,1\n1,2\n".to_vec()).await;
    assert_eq!(p.status, 400, "{}", p.text);
    assert_eq!(p.error_path(), "header_row", "{}", p.text);
    let list = app.get("/api/experiments?bogus=1").await;
    assert_eq!(list.status, 400);
    assert_eq!(list.error_path(), "bogus", "{}", list.text);
    let bad = preview(&app, "?current_unit=kA", b"t,M1\n0,1\n1,2\n".to_vec()).await;
    assert_eq!(bad.error_path(), "current_unit");
}

/// `current_unit` takes a scale, amperes per count (issue 25: Kobuki's 10 mA counts), in
/// the query and in the multipart meta alike.
#[tokio::test]
async fn current_unit_takes_a_scale_in_the_query_and_the_meta() {
    let app = spawn_app();
    let file = b"t,M1\n0,250\n1,-50\n".to_vec();
    let p = preview(&app, "?current_unit=0.01%20A", file.clone()).await;
    assert_eq!(p.status, 200, "{}", p.text);
    assert_eq!(p.json()["units"]["current"], "0.01 A", "{}", p.text);
    let meta = json!({"current_unit": "10 mA"});
    let up = app.upload_multipart("x.csv", &file, Some(&meta)).await;
    assert_eq!(up.status, 201, "{}", up.text);
    assert_eq!(up.json()["units"]["current"], "0.01 A", "{}", up.text);
    let bad = preview(&app, "?current_unit=0%20A", file).await;
    assert_eq!(bad.error_path(), "current_unit", "{}", bad.text);
}

async fn done_run(app: &TestApp, body: Value) -> String {
    let id = app.create_run(&body).await;
    let run = app.wait_finished(&id, Duration::from_secs(120)).await;
    assert!(run.contains("\"status\":\"done\""), "{run}");
    id
}

async fn run_series(app: &TestApp, id: &str) -> (Vec<f64>, Vec<Vec<f64>>) {
    let s = app.get(&format!("/api/runs/{id}/series")).await;
    assert_eq!(s.status, 200, "{}", s.text);
    let s = s.json();
    let t = numbers(&s["data"]["t_s"]);
    let mut currents = Vec::new();
    for k in 1.. {
        match s["data"].get(format!("i{k}")) {
            Some(v) => currents.push(numbers(v)),
            None => break,
        }
    }
    (t, currents)
}

/// Linear interpolation of (t, y) at x, clamped to the ends.
fn at(t: &[f64], y: &[f64], x: f64) -> f64 {
    if x <= t[0] {
        return y[0];
    }
    let k = t.partition_point(|&v| v < x).min(t.len() - 1);
    let (t0, t1) = (t[k - 1], t[k]);
    y[k - 1] + (x - t0) / (t1 - t0) * (y[k] - y[k - 1])
}

async fn validate(app: &TestApp, run: &str, experiment: &str, options: Value) -> Answer {
    app.post_json(
        "/api/validations",
        &json!({"run_id": run, "experiment_id": experiment, "options": options}),
    )
    .await
}

fn kiwi() -> Value {
    let text = std::fs::read_to_string(format!(
        "{}/scenarios/example-kiwi-circle.json",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap();
    serde_json::from_str::<Value>(&text).unwrap()["robot"].clone()
}

/// The commanded twist of the three-wheel lab robot: 1 s at rest, then forward, sideways
/// and turning motions that reverse.
fn commanded(t: f64) -> (f64, f64, f64) {
    if t < 1.0 {
        return (0.0, 0.0, 0.0);
    }
    let s = t - 1.0;
    (
        0.25 * (0.8 * s).sin(),
        0.15 * (0.5 * s).sin(),
        0.8 * (0.6 * s).sin(),
    )
}

#[tokio::test]
async fn the_three_wheel_lab_shape_validates_against_a_run_from_its_own_commanded_columns() {
    let app = spawn_app();
    // The "lab" robot: our dynamic model on a commanded series.
    let series: Vec<Value> = (0..=120)
        .map(|k| {
            let t = k as f64 * 0.1;
            let (vx, vy, w) = commanded(t);
            json!({"t_s": t, "vx_m_s": vx, "vy_m_s": vy, "omega_rad_s": w})
        })
        .collect();
    let truth = done_run(
        &app,
        json!({"robot": kiwi(), "trajectory": {"commanded": series}, "model": "dynamic", "sample_hz": 500}),
    )
    .await;
    let (t, currents) = run_currents_or_panic(&app, &truth).await;
    assert_eq!(currents.len(), 3);
    let peak = currents
        .iter()
        .flatten()
        .fold(0.0f64, |a, v| a.max(v.abs()));
    assert!(
        currents.iter().all(|c| c.iter().any(|&v| v < -0.2 * peak)),
        "every motor reverses"
    );
    // Its log as the lab writes it: three header rows, trailing `;`, ms at ~30 Hz, the
    // commanded columns and others, |I| 0.1 s late with noise.
    let mut text = String::from(
        "time;x set speed;y set speed;rotation set speed;camera x;1st motor speed;1st motor current;2nd motor current;3rd motor current;\n\
         ms;m/s;m/s;rad/s;pix;rad/s;A;A;A;\n\
         t;xsetspeed;ysetspeed;setvel;camx;m1speed;m1cur;m2cur;m3cur;\n",
    );
    let mut seed = 0x2545_f491_4f6c_dd1d_u64;
    let end = t[t.len() - 1];
    let mut ms = 0.0;
    let mut k = 0;
    while ms * 1e-3 <= end {
        let ts = ms * 1e-3;
        let (vx, vy, w) = commanded(ts);
        text.push_str(&format!(
            "{ms:.1};{vx:.5};{vy:.5};{w:.5};{};{:.3}",
            320 + k % 7,
            12.0 * vx
        ));
        for c in &currents {
            let i = at(&t, c, ts - 0.1).abs() + 0.02 * peak * noise(&mut seed).abs();
            text.push_str(&format!(";{i:.4}"));
        }
        text.push_str(";\n");
        ms += if k % 3 == 0 { 33.3 } else { 33.4 };
        k += 1;
    }
    let up = app.upload_csv(text.as_bytes(), "").await;
    assert_eq!(up.status, 201, "{}", up.text);
    let experiment = up.json()["id"].as_str().unwrap().to_string();
    // A run from the log's own commanded columns (units from its units row: m/s, rad/s).
    let kept = app
        .get(&format!(
            "/api/experiments/{experiment}/series?kept_columns=true"
        ))
        .await
        .json();
    let (ts, vx, vy, w) = (
        numbers(&kept["data"]["t_s"]),
        numbers(&kept["data"]["col:x set speed"]),
        numbers(&kept["data"]["col:y set speed"]),
        numbers(&kept["data"]["col:rotation set speed"]),
    );
    let from_log: Vec<Value> = (0..ts.len())
        .map(|k| json!({"t_s": ts[k], "vx_m_s": vx[k], "vy_m_s": vy[k], "omega_rad_s": w[k]}))
        .collect();
    let run = done_run(
        &app,
        json!({"robot": kiwi(), "trajectory": {"commanded": from_log}, "model": "dynamic", "sample_hz": 500}),
    )
    .await;
    let v = validate(&app, &run, &experiment, json!({})).await;
    assert_eq!(v.status, 201, "{}", v.text);
    let v = v.json();
    assert_eq!(v["current_sign"], "magnitude", "{}", v["warnings"]);
    assert!(
        v["warnings"].to_string().contains("|simulated|"),
        "{}",
        v["warnings"]
    );
    let lag = v["lag_s"].as_f64().unwrap();
    assert!((lag - 0.1).abs() <= 0.035, "lag {lag}");
    for m in v["motors"].as_array().unwrap() {
        let r = m["pearson"].as_f64().unwrap();
        assert!(r > 0.9, "{}: pearson {r}", m["motor"]);
        assert_eq!(m["current_sign"], "magnitude");
    }
    // Compared as signed, the same numbers mean much less: the choice matters.
    let signed = validate(&app, &run, &experiment, json!({"current_sign": "signed"}))
        .await
        .json();
    assert_eq!(signed["current_sign"], "signed");
    let mean_r = |v: &Value| {
        let m = v["motors"].as_array().unwrap();
        m.iter()
            .map(|x| x["pearson"].as_f64().unwrap())
            .sum::<f64>()
            / m.len() as f64
    };
    assert!(
        mean_r(&signed) < mean_r(&v) - 0.2,
        "{} vs {}",
        mean_r(&signed),
        mean_r(&v)
    );
    // The same run straight from the log (`trajectory.from_experiment`, short and long
    // names, units from the units row): the same agreement.
    let from = done_run(
        &app,
        json!({"robot": kiwi(), "model": "dynamic", "sample_hz": 500, "trajectory": {
            "from_experiment": experiment, "source": "commanded_twist",
            "columns": {"vx": "xsetspeed", "vy": "y set speed", "omega": "setvel"}}}),
    )
    .await;
    let again = validate(&app, &from, &experiment, json!({})).await.json();
    for (a, b) in again["motors"]
        .as_array()
        .unwrap()
        .iter()
        .zip(v["motors"].as_array().unwrap())
    {
        let (ra, rb) = (
            a["pearson"].as_f64().unwrap(),
            b["pearson"].as_f64().unwrap(),
        );
        assert!(ra > 0.9 && (ra - rb).abs() < 0.02, "{ra} vs {rb}");
    }
    for (columns, path) in [
        (json!({"vx": "nope"}), "trajectory.columns.vx"),
        (json!({"vx": "m1cur"}), "trajectory.columns.vx"),
        (json!({"vx": "camx"}), "trajectory.columns.vx"),
        (json!({"speed": "xsetspeed"}), "trajectory.columns.speed"),
    ] {
        let bad = app
            .post_json(
                "/api/runs",
                &json!({"robot": kiwi(), "trajectory": {"from_experiment": experiment, "columns": columns}}),
            )
            .await;
        assert_eq!(bad.status, 422, "{}", bad.text);
        assert_eq!(bad.error_path(), path, "{}", bad.text);
    }
    // Offset removal finds the second at rest at the start, and says how long it is.
    let o = validate(&app, &run, &experiment, json!({"remove_offset": true}))
        .await
        .json();
    let offset = &o["offset"];
    assert_eq!(offset["source"], "detected", "{o}");
    let length = offset["length_s"].as_f64().unwrap();
    assert!(length > 0.5 && length < 1.2, "idle {length} s: {offset}");
}

async fn run_currents_or_panic(app: &TestApp, id: &str) -> (Vec<f64>, Vec<Vec<f64>>) {
    run_series(app, id).await
}

#[tokio::test]
async fn two_side_channels_against_four_motors_need_a_motor_map() {
    let app = spawn_app();
    let run = app
        .done_scenario_run("paperB-differential-square", 200.0)
        .await;
    let (t, c) = run_series(&app, &run).await;
    assert_eq!(c.len(), 4);
    // A left and a right motor, each driving two wheels: |I_left| = |I1 + I3|, at ~6 Hz
    // on an epoch clock.
    let mut text = String::from("time,curL,curR,velL,velR\n");
    let mut s = 0.0;
    while s <= t[t.len() - 1] {
        let l = at(&t, &c[0], s) + at(&t, &c[2], s);
        let r = at(&t, &c[1], s) + at(&t, &c[3], s);
        text.push_str(&format!(
            "{:.3},{:.5},{:.5},0,0\n",
            1.718e9 + s,
            l.abs(),
            r.abs()
        ));
        s += 1.0 / 6.0;
    }
    let up = app.upload_csv(text.as_bytes(), "").await;
    assert_eq!(up.status, 201, "{}", up.text);
    let experiment = up.json()["id"].as_str().unwrap().to_string();
    let v = validate(&app, &run, &experiment, json!({})).await;
    assert_eq!(v.status, 422, "{}", v.text);
    let message = v.json()["error"]["message"].as_str().unwrap().to_string();
    for name in ["left", "right", "M1", "M2", "M3", "M4"] {
        assert!(message.contains(name), "{name} not named: {message}");
    }
    assert_eq!(v.error_path(), "options.motor_map");
    let map = json!({"motor_map": {"left": ["M1", "M3"], "curR": ["M2", "M4"]}, "max_lag_s": 0.0});
    let v = validate(&app, &run, &experiment, map).await;
    assert_eq!(v.status, 201, "{}", v.text);
    let v = v.json();
    let motors = v["motors"].as_array().unwrap();
    assert_eq!(motors.len(), 2);
    assert_eq!(motors[0]["channel"], "left");
    assert_eq!(motors[0]["motors"], json!(["M1", "M3"]));
    assert_eq!(motors[1]["channel"], "right");
    for m in motors {
        let r = m["pearson"].as_f64();
        assert!(r.is_none_or(|r| r > 0.9), "{m}");
    }
    assert_eq!(v["options"]["motor_map"]["left"], json!(["M1", "M3"]));
    // A map naming a motor the run does not have: 422 at that entry.
    let bad = validate(
        &app,
        &run,
        &experiment,
        json!({"motor_map": {"left": ["M9"]}}),
    )
    .await;
    assert_eq!(bad.status, 422);
    assert_eq!(bad.error_path(), "options.motor_map.left");
    // The series of the stored validation is recomputed with the same map.
    let id = v["id"].as_str().unwrap();
    let s = app.get(&format!("/api/validations/{id}/series")).await;
    assert_eq!(s.status, 200, "{}", s.text);
    assert!(
        s.json()["columns"].to_string().contains("M1+M3_measured_a"),
        "{}",
        s.text
    );
}

#[tokio::test]
async fn offsets_come_from_an_idle_stretch_only_and_a_tag_mismatch_is_said() {
    let app = spawn_app();
    let run = app.done_scenario_run("paperC-omni-square", 500.0).await;
    let (t, c) = run_series(&app, &run).await;
    let offsets = [0.3, -0.1, 0.05, 0.2];
    let lead = 0.5;
    let make = |lead: f64| {
        let mut text = String::from("time_s,M1 [A],M2 [A],M3 [A],M4 [A]\n");
        let mut s = 0.0;
        while s <= t[t.len() - 1] + lead {
            text.push_str(&format!("{s:.4}"));
            for (m, col) in c.iter().enumerate() {
                let i = if s < lead { 0.0 } else { at(&t, col, s - lead) };
                text.push_str(&format!(",{:.6}", i + offsets[m]));
            }
            text.push('\n');
            s += 0.01;
        }
        text
    };
    let meta = json!({"scenario": "paperC-mecanum-square"});
    let up = app
        .upload_multipart("idle.csv", make(lead).as_bytes(), Some(&meta))
        .await;
    assert_eq!(up.status, 201, "{}", up.text);
    let experiment = up.json()["id"].as_str().unwrap().to_string();
    let v = validate(
        &app,
        &run,
        &experiment,
        json!({"remove_offset": true, "max_lag_s": 1.0}),
    )
    .await;
    assert_eq!(v.status, 201, "{}", v.text);
    let v = v.json();
    let o = &v["offset"];
    assert_eq!(o["source"], "detected", "{v}");
    let length = o["length_s"].as_f64().unwrap();
    assert!(length > 0.3 && length <= lead + 1e-9, "{o}");
    for (m, want) in offsets.iter().enumerate() {
        let got = o["removed_a"][format!("M{}", m + 1)].as_f64().unwrap();
        assert!((got - want).abs() < 1e-6, "M{}: {got} vs {want}", m + 1);
    }
    assert!(
        v["warnings"]
            .to_string()
            .contains("scenario `paperC-mecanum-square`"),
        "{}",
        v["warnings"]
    );
    // Moving from the first sample: nothing removed, and said so.
    let up = app.upload_csv(make(0.0).as_bytes(), "").await;
    let moving = up.json()["id"].as_str().unwrap().to_string();
    let v = validate(
        &app,
        &run,
        &moving,
        json!({"remove_offset": true, "max_lag_s": 0.0}),
    )
    .await
    .json();
    assert_eq!(v["offset"], Value::Null, "{v}");
    assert!(
        v["warnings"].to_string().contains("no idle stretch"),
        "{}",
        v["warnings"]
    );
}

/// Issue 13's "done when": a two-motor skid-steer robot (the bundled geared field robot,
/// one motor per side) is validated against a two-channel `curL,curR` log with no map:
/// the log's side labels pair with the robot's motor groups by name.
#[tokio::test]
async fn a_two_channel_log_validates_against_a_two_motor_robot_by_name() {
    let app = spawn_app();
    let run = app
        .done_scenario_run("example-skid2-field-square", 200.0)
        .await;
    let (t, c) = run_series(&app, &run).await;
    assert_eq!(c.len(), 2, "one current per motor group");
    let names: Vec<String> = app.get_run(&run).await["summary"]["motors"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["name"].as_str().unwrap().to_string())
        .collect();
    assert_eq!(names, ["left", "right"]);
    // Unsigned sensors at ~6 Hz on an epoch clock, with noise.
    let mut seed = 7;
    let mut text = String::from("time,curL,curR\n");
    let mut s = 0.0;
    while s <= t[t.len() - 1] {
        let l = at(&t, &c[0], s).abs() + 0.02 * noise(&mut seed);
        let r = at(&t, &c[1], s).abs() + 0.02 * noise(&mut seed);
        text.push_str(&format!(
            "{:.3},{:.5},{:.5}\n",
            1.718e9 + s,
            l.abs(),
            r.abs()
        ));
        s += 1.0 / 6.0;
    }
    let up = app.upload_csv(text.as_bytes(), "").await;
    assert_eq!(up.status, 201, "{}", up.text);
    let experiment = up.json()["id"].as_str().unwrap().to_string();
    let v = validate(&app, &run, &experiment, json!({"max_lag_s": 0.0})).await;
    assert_eq!(v.status, 201, "{}", v.text);
    let v = v.json();
    let motors = v["motors"].as_array().unwrap();
    assert_eq!(motors.len(), 2, "{v}");
    for m in motors {
        let r = m["pearson"].as_f64().unwrap();
        assert!(r > 0.9, "{m}");
        let err = m["current_error_pct"].as_f64().unwrap();
        assert!(err.abs() < 10.0, "{m}");
    }
}

#[tokio::test]
async fn a_log_without_a_time_column_is_stored_at_the_sample_rate_given() {
    let app = spawn_app();
    let mut file = String::from("I1(mA),I2(mA),I3(mA),I4(mA)\n");
    for k in 0..250 {
        file.push_str(&format!("{},{},{},{}\n", 500 + k % 7, 498, 505, 501));
    }
    // Without a rate: the preview says which column is missing and how to give it.
    let p = preview(&app, "", file.clone().into_bytes()).await.json();
    assert!(
        p["unmapped"]["expected"]
            .as_str()
            .unwrap()
            .contains("sample_hz"),
        "{p}"
    );
    // With it, as a query parameter of a raw upload: 250 rows at 50 Hz last 4.98 s.
    let stored = app
        .post_raw(
            "/api/experiments?sample_hz=50&name=arduino",
            "text/csv",
            file.clone().into_bytes(),
        )
        .await;
    assert_eq!(stored.status, 201, "{}", stored.text);
    let stored = stored.json();
    assert_eq!(stored["samples"], 250);
    assert!(
        (stored["duration_s"].as_f64().unwrap() - 249.0 / 50.0).abs() < 1e-9,
        "{stored}"
    );
    let id = stored["id"].as_str().unwrap();
    let series = app
        .get(&format!("/api/experiments/{id}/series"))
        .await
        .json();
    assert_eq!(series["data"]["t_s"][1], 0.02);
    assert_eq!(series["data"]["M1_a"][1], 0.501);
    // In a multipart upload's meta, and refused where it cannot be a rate.
    for (meta, path) in [
        (r#"{"sample_hz": 0}"#, "meta.sample_hz"),
        (r#"{"sample_hz": -10}"#, "meta.sample_hz"),
        // Below a row per 1 000 s (1e-300 read three rows as 2e300 s), and above 1e7.
        (r#"{"sample_hz": 1e-300}"#, "meta.sample_hz"),
        (r#"{"sample_hz": 0.0009}"#, "meta.sample_hz"),
        (r#"{"sample_hz": 1e9}"#, "meta.sample_hz"),
    ] {
        let (content_type, body) = multipart_body(&[
            Part {
                name: "file",
                filename: Some("a.csv"),
                content_type: Some("text/csv"),
                data: file.as_bytes(),
            },
            Part {
                name: "meta",
                filename: None,
                content_type: Some("application/json"),
                data: meta.as_bytes(),
            },
        ]);
        let bad = app.post_raw("/api/experiments", &content_type, body).await;
        assert_eq!(bad.status, 422, "{}", bad.text);
        assert_eq!(bad.error_path(), path, "{}", bad.text);
    }
    let bad = app
        .post_raw(
            "/api/experiments?sample_hz=NaN",
            "text/csv",
            file.into_bytes(),
        )
        .await;
    assert_eq!(bad.status, 422, "{}", bad.text);
    assert_eq!(bad.error_path(), "sample_hz", "{}", bad.text);
    // Nothing refused was stored: only the one experiment.
    let list = app.get("/api/experiments").await.json();
    assert_eq!(list["items"].as_array().unwrap().len(), 1, "{list}");
}

/// Issue 26: a Husky-shaped log (`time,curL,curR,velL,velR`, wheel speeds in m/s, no
/// units row) runs from its own wheel speeds on the catalogue Husky: two columns for its
/// two motor groups, `speed_unit` m/s converted with the wheel radius, no gear-ratio
/// trick; the commanded twist is the differential drive's (v = (vL + vR)/2, ω = (vR −
/// vL) / track), and angular speeds at the wheel or at the motor convert likewise.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_two_motor_log_in_metres_per_second_runs_a_catalogue_skid_steer_robot() {
    let app = spawn_app();
    let mut csv = String::from("time,curL,curR,velL,velR\n");
    let (v_left, v_right) = (0.4, 0.6);
    for k in 0..=200 {
        let t = k as f64 * 0.05;
        csv.push_str(&format!("{t},3.1,3.4,{v_left},{v_right}\n"));
    }
    let up = app
        .post_raw(
            "/api/experiments?name=husky.csv",
            "text/csv",
            csv.into_bytes(),
        )
        .await;
    assert_eq!(up.status, 201, "{}", up.text);
    let experiment = up.json()["id"].as_str().unwrap().to_string();
    let husky = omnisim::catalogue::find_robot("clearpath-husky")
        .unwrap()
        .robot;
    let r = husky["layout"]["wheel_radius_m"].as_f64().unwrap();
    let track = 2.0 * husky["layout"]["ly_m"].as_f64().unwrap();
    let gear = husky["motor"]["gear_ratio"].as_f64().unwrap();
    let check = |run: &Value| {
        let c = run["request"]["trajectory"]["commanded"]
            .as_array()
            .unwrap();
        let mid = &c[c.len() / 2];
        let (vx, w) = (
            mid["vx_m_s"].as_f64().unwrap(),
            mid["omega_rad_s"].as_f64().unwrap(),
        );
        assert!((vx - 0.5).abs() < 1e-9, "vx {vx}");
        assert!((w - (v_right - v_left) / track).abs() < 1e-9, "ω {w}");
    };
    let run_with = |extra: Value, columns: Value| {
        let mut trajectory =
            json!({"from_experiment": experiment, "source": "motor_speeds", "columns": columns});
        for (k, v) in extra.as_object().unwrap() {
            trajectory[k] = v.clone();
        }
        json!({"robot": "clearpath-husky", "sample_hz": 100, "trajectory": trajectory})
    };
    let id = done_run(
        &app,
        run_with(
            json!({"speed_unit": "m/s"}),
            json!({"M1": "velL", "M2": "velR"}),
        ),
    )
    .await;
    let run = app.get_run(&id).await;
    assert_eq!(run["status"], "done", "{run}");
    check(&run);
    // The same speeds as wheel rates (rad/s at the wheel) and as motor rates (at the
    // motor shaft, through the gear), in a log of their own.
    let mut csv = String::from("time,curL,curR,wL,wR,mL,mR\n");
    for k in 0..=200 {
        let t = k as f64 * 0.05;
        let (wl, wr) = (v_left / r, v_right / r);
        csv.push_str(&format!(
            "{t},3.1,3.4,{wl},{wr},{},{}\n",
            wl * gear,
            wr * gear
        ));
    }
    let up = app
        .post_raw(
            "/api/experiments?name=rates.csv",
            "text/csv",
            csv.into_bytes(),
        )
        .await;
    assert_eq!(up.status, 201, "{}", up.text);
    let rates = up.json()["id"].as_str().unwrap().to_string();
    for (extra, columns) in [
        (
            json!({"speed_unit": "rad/s", "at": "wheel"}),
            json!({"M1": "wL", "M2": "wR"}),
        ),
        (
            json!({"speed_unit": "rad/s", "at": "motor"}),
            json!({"M1": "mL", "M2": "mR"}),
        ),
    ] {
        let mut body = run_with(extra, columns.clone());
        body["trajectory"]["from_experiment"] = json!(rates);
        let id = done_run(&app, body).await;
        check(&app.get_run(&id).await);
    }
    // Four columns for a two-motor robot are not needed, and a bad `at` is named.
    let mut bad = run_with(
        json!({"speed_unit": "m/s", "at": "hub"}),
        json!({"M1": "velL", "M2": "velR"}),
    );
    let answer = app.post_json("/api/runs", &bad).await;
    assert_eq!(answer.status, 422, "{}", answer.text);
    assert_eq!(answer.error_path(), "trajectory.at");
    bad["trajectory"]["at"] = json!("wheel");
    bad["trajectory"]["columns"] = json!({"M1": "velL"});
    let answer = app.post_json("/api/runs", &bad).await;
    assert_eq!(answer.status, 422, "{}", answer.text);
    assert_eq!(answer.error_path(), "trajectory.columns.M2");
    assert!(answer.text.contains("2 motors"), "{}", answer.text);
}
