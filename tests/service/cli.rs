//! The command line: `omnisim simulate NAME|FILE` prints the SUMMARY as JSON.

use std::process::Command;

fn omnisim() -> Command {
    Command::new(env!("CARGO_BIN_EXE_omnisim"))
}

#[test]
fn simulate_a_bundled_scenario_prints_its_summary_and_writes_the_csv() {
    let dir = std::env::temp_dir().join(format!("omnisim-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let csv = dir.join("series.csv");
    let out = omnisim()
        .args(["simulate", "paperC-mecanum-square", "--csv"])
        .arg(&csv)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["summary"]["motors"].as_array().unwrap().len(), 4);
    // The paper C scenarios run the contact law (issue 14: one law for both robots).
    assert_eq!(v["friction"], "contact");
    let expected = omnisim::simulation::simulate(
        &omnisim::scenarios::find("paperC-mecanum-square")
            .unwrap()
            .request(),
    )
    .unwrap();
    assert_eq!(
        v["summary"],
        serde_json::to_value(&expected.summary).unwrap()
    );
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        "t_s,x_m,y_m,theta_rad,w1,w2,w3,w4,tau1,tau2,tau3,tau4,i1,i2,i3,i4,p_w"
    );
    assert_eq!(lines.count(), 10_001);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn simulate_with_overrides_and_table() {
    let out = omnisim()
        .args([
            "simulate",
            "paperC-mecanum-square",
            "--friction",
            "contact",
            "--supply-v",
            "24",
            "--table",
        ])
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains("contact friction") && text.contains("24 V") && text.contains("M4"),
        "{text}"
    );
}

#[test]
fn an_unknown_scenario_fails_and_lists_the_bundled_ones() {
    let out = omnisim()
        .args(["simulate", "no-such-scenario"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(
        err.contains("no-such-scenario") && err.contains("paperC-omni-square"),
        "{err}"
    );
}

#[test]
fn an_invalid_scenario_file_names_the_bad_field() {
    let dir = std::env::temp_dir().join(format!("omnisim-cli-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut s: serde_json::Value =
        serde_json::from_str(&omnisim::scenarios::raw("paperC-omni-square").unwrap()).unwrap();
    s["robot"]["mass_kg"] = serde_json::json!(-23.0);
    let file = dir.join("bad.json");
    std::fs::write(&file, s.to_string()).unwrap();
    let out = omnisim().arg("simulate").arg(&file).output().unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(err.contains("robot.mass_kg"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn decide_and_plan_print_json() {
    let out = omnisim()
        .args([
            "decide",
            "--precision",
            "0.5",
            "--energy",
            "0.5",
            "--maneuverability",
            "0.8",
            "--time",
            "0.5",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["recommendation"], "omni");
    let out = omnisim()
        .args([
            "decide",
            "--precision",
            "2",
            "--energy",
            "0.5",
            "--maneuverability",
            "0.8",
            "--time",
            "0.5",
        ])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("precision"));
    let out = omnisim()
        .args([
            "plan",
            "paperB-mecanum-square-omni",
            "--precision",
            "0.5",
            "--maneuverability",
            "0.8",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["segments"].as_array().unwrap().len(), 4);
}

#[test]
fn simulate_into_a_closed_pipe_exits_quietly() {
    // `omnisim simulate ... | head`: the reader closes its end before the output is
    // written. The process must not panic, and must say nothing on stderr.
    let mut child = omnisim()
        .args(["simulate", "paperC-mecanum-square", "--table"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !err.contains("panicked") && err.trim().is_empty(),
        "stderr: {err}"
    );
    assert!(out.status.success(), "{:?}", out.status);
}

#[test]
fn the_model_is_accepted_as_quasi_static_and_quasi_hyphen_static() {
    for spelling in ["quasi-static", "quasi_static", "dynamic"] {
        let out = omnisim()
            .args([
                "simulate",
                "paperC-mecanum-square",
                "--model",
                spelling,
                "--sample-hz",
                "100",
            ])
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{spelling}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let expected = if spelling == "dynamic" {
            "dynamic"
        } else {
            "quasi_static"
        };
        assert_eq!(v["model"], expected, "{spelling}");
    }
    // Documents accept the CLI's spelling too.
    let mut request = omnisim::scenarios::find("paperC-mecanum-square")
        .unwrap()
        .request();
    let mut value = serde_json::to_value(&request).unwrap();
    value["model"] = serde_json::json!("quasi-static");
    request = omnisim::simulation::request_from_value(&value).unwrap();
    assert_eq!(
        request.model,
        Some(omnisim::simulation::ModelKind::QuasiStatic)
    );
}

#[test]
fn a_users_scenario_file_needs_only_robot_and_trajectory() {
    let sc = omnisim::scenarios::find("paperC-omni-square").unwrap();
    let dir = std::env::temp_dir().join(format!("omnisim-cli-own-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("my-robot.json");
    let doc = serde_json::json!({"robot": sc.robot, "trajectory": sc.trajectory});
    std::fs::write(&file, doc.to_string()).unwrap();
    let out = omnisim()
        .arg("simulate")
        .arg(&file)
        .args(["--sample-hz", "100"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["scenario"], "my-robot");
    assert_eq!(v["summary"]["motors"].as_array().unwrap().len(), 4);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn every_bundled_scenario_still_names_its_title_and_source() {
    let names = omnisim::scenarios::file_names();
    let all = omnisim::scenarios::all();
    assert_eq!(all.len(), names.len(), "every bundled file parses");
    for s in all {
        assert!(
            !s.name.is_empty() && !s.title.is_empty() && !s.source.is_empty(),
            "{}",
            s.name
        );
    }
}
