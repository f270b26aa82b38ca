//! The OpenAPI document describes what is served (issue 17 item 4): every JSON answer of
//! a real session (runs, comparisons, logs, validations, sweeps, decisions, errors) is
//! checked against the schema its route documents for that status. A served field the
//! schema does not list, a documented required field that is missing, or a value of
//! another type fails, so the hand-written descriptions of the core's documents
//! (`server/schemas.rs`: SUMMARY and the enums) cannot drift from the served JSON.

use crate::common;

use std::time::Duration;

use common::*;
use serde_json::{Value, json};

/// Follows a `$ref` into `components`.
fn resolve<'a>(doc: &'a Value, schema: &'a Value) -> &'a Value {
    match schema["$ref"].as_str() {
        Some(r) => {
            let name = r.trim_start_matches("#/components/schemas/");
            let target = &doc["components"]["schemas"][name];
            assert!(target.is_object(), "dangling $ref {r}");
            resolve(doc, target)
        }
        None => schema,
    }
}

fn type_matches(name: &str, value: &Value) -> bool {
    match name {
        "null" => value.is_null(),
        "boolean" => value.is_boolean(),
        "integer" => value.is_i64() || value.is_u64(),
        "number" => value.is_number(),
        "string" => value.is_string(),
        "array" => value.is_array(),
        "object" => value.is_object(),
        other => panic!("unknown schema type {other}"),
    }
}

/// Every way `value` breaks `schema` (JSON Schema as utoipa writes it for OpenAPI 3.1:
/// `$ref`, `type` (one or a list), `properties`/`required`/`additionalProperties`,
/// `items`, `oneOf`/`anyOf`/`allOf`, `enum`), each with its JSON path.
fn violations(doc: &Value, schema: &Value, value: &Value, path: &str) -> Vec<String> {
    let schema = resolve(doc, schema);
    let mut out = Vec::new();
    if schema.as_object().is_some_and(|o| o.is_empty()) || schema == &Value::Bool(true) {
        return out; // any value
    }
    for key in ["oneOf", "anyOf"] {
        if let Some(options) = schema[key].as_array() {
            let fits: Vec<bool> = options
                .iter()
                .map(|o| violations(doc, o, value, path).is_empty())
                .collect();
            if !fits.iter().any(|f| *f) {
                let why: Vec<String> = options
                    .iter()
                    .flat_map(|o| violations(doc, o, value, path))
                    .collect();
                out.push(format!("{path}: fits none of {key}: {why:?}"));
            }
            return out;
        }
    }
    if let Some(parts) = schema["allOf"].as_array() {
        for part in parts {
            out.extend(violations(doc, part, value, path));
        }
        return out;
    }
    if let Some(allowed) = schema["enum"].as_array()
        && !allowed.contains(value)
    {
        out.push(format!("{path}: {value} is not one of {allowed:?}"));
    }
    let types: Vec<&str> = match &schema["type"] {
        Value::String(t) => vec![t.as_str()],
        Value::Array(ts) => ts.iter().filter_map(Value::as_str).collect(),
        _ => Vec::new(),
    };
    if !types.is_empty() && !types.iter().any(|t| type_matches(t, value)) {
        out.push(format!("{path}: {value} is not {types:?}"));
        return out;
    }
    if let Some(object) = value.as_object() {
        if let Some(props) = schema["properties"].as_object() {
            for name in schema["required"].as_array().into_iter().flatten() {
                let name = name.as_str().unwrap();
                if !object.contains_key(name) {
                    out.push(format!("{path}.{name}: documented as required, not served"));
                }
            }
            let open = !schema["additionalProperties"].is_null()
                && schema["additionalProperties"] != Value::Bool(false);
            for (key, v) in object {
                match props.get(key) {
                    Some(p) => out.extend(violations(doc, p, v, &format!("{path}.{key}"))),
                    None if open => out.extend(violations(
                        doc,
                        &schema["additionalProperties"],
                        v,
                        &format!("{path}.{key}"),
                    )),
                    None => out.push(format!("{path}.{key}: served but not documented")),
                }
            }
        } else if let Some(extra) = schema.get("additionalProperties")
            && extra.is_object()
        {
            for (key, v) in object {
                out.extend(violations(doc, extra, v, &format!("{path}.{key}")));
            }
        }
    }
    if let (Some(items), Some(array)) = (schema.get("items"), value.as_array()) {
        for (k, v) in array.iter().enumerate() {
            out.extend(violations(doc, items, v, &format!("{path}[{k}]")));
        }
    }
    out
}

/// Checks one answer against what its route documents for its status.
fn check(doc: &Value, method: &str, template: &str, answer: &Answer) -> usize {
    let responses = &doc["paths"][template][method]["responses"];
    assert!(
        responses.is_object(),
        "{method} {template} is not documented"
    );
    let status = answer.status.to_string();
    let documented = &responses[&status];
    assert!(
        documented.is_object(),
        "{method} {template} answered {status}, which it does not document: {}",
        answer.text
    );
    let schema = &documented["content"]["application/json"]["schema"];
    assert!(
        schema.is_object(),
        "{method} {template} {status}: no JSON schema documented for a JSON answer"
    );
    let value = answer.json();
    let found = violations(doc, schema, &value, "$");
    assert!(
        found.is_empty(),
        "{method} {template} {status} does not match its schema:\n{}",
        found.join("\n")
    );
    1
}

/// The checker itself fails on each kind of drift (so the test below can fail).
#[test]
fn the_checker_finds_an_undocumented_a_missing_and_a_mistyped_field() {
    let doc = json!({"components": {"schemas": {"M": {
        "type": "object", "required": ["a"],
        "properties": {"a": {"type": "number"}, "b": {"type": ["string", "null"]}}
    }}}});
    let schema = json!({"$ref": "#/components/schemas/M"});
    assert!(violations(&doc, &schema, &json!({"a": 1.0, "b": null}), "$").is_empty());
    assert_eq!(
        violations(&doc, &schema, &json!({"a": 1, "c": 2}), "$").len(),
        1
    );
    assert_eq!(violations(&doc, &schema, &json!({"b": "x"}), "$").len(), 1);
    assert_eq!(violations(&doc, &schema, &json!({"a": "1"}), "$").len(), 1);
    let list = json!({"type": "array", "items": schema});
    assert_eq!(
        violations(&doc, &list, &json!([{"a": 1}, {}]), "$").len(),
        1
    );
}

fn assert_done(run_text: &str) {
    let run: Value = serde_json::from_str(run_text).unwrap();
    assert_eq!(run["status"], "done", "{run_text}");
}

const LOG: &str = "time_s,M1_A,M2_A,M3_A,M4_A\n\
0.0,1.0,1.1,1.2,1.3\n0.5,1.4,1.5,1.6,1.7\n1.0,1.2,1.3,1.4,1.5\n1.5,1.0,1.1,1.2,1.3\n\
2.0,0.9,1.0,1.1,1.2\n2.5,1.1,1.2,1.3,1.4\n3.0,1.3,1.4,1.5,1.6\n";

#[tokio::test]
async fn every_json_answer_of_a_session_matches_its_documented_schema() {
    let app = spawn_app();
    let doc: Value = app.get("/api/openapi.json").await.json();
    let mut checked = 0;
    for name in ["Summary", "Supply", "Validation", "Decision", "CostAnswer"] {
        assert!(
            doc["components"]["schemas"][name]["properties"].is_object(),
            "{name} is not described field by field"
        );
    }

    checked += check(&doc, "get", "/api/health", &app.get("/api/health").await);
    checked += check(
        &doc,
        "get",
        "/api/scenarios",
        &app.get("/api/scenarios").await,
    );
    let scenario = app.get("/api/scenarios/paperC-omni-square").await;
    checked += check(&doc, "get", "/api/scenarios/{name}", &scenario);

    // Runs: queued, done (SUMMARY), a dynamic run (tracking), the list, the series.
    let created = app
        .post_json(
            "/api/runs",
            &json!({"scenario": "paperC-omni-square", "sample_hz": 100}),
        )
        .await;
    checked += check(&doc, "post", "/api/runs", &created);
    let run_id = created.json()["id"].as_str().unwrap().to_string();
    assert_done(&app.wait_finished(&run_id, Duration::from_secs(60)).await);
    let run = app.get(&format!("/api/runs/{run_id}")).await;
    checked += check(&doc, "get", "/api/runs/{id}", &run);
    assert!(run.json()["summary"]["motors"].is_array());
    let dynamic = app
        .create_run(
            &json!({"scenario": "paperC-omni-square", "model": "dynamic", "sample_hz": 100}),
        )
        .await;
    assert_done(&app.wait_finished(&dynamic, Duration::from_secs(120)).await);
    let dynamic_run = app.get(&format!("/api/runs/{dynamic}")).await;
    assert!(dynamic_run.json()["summary"]["tracking"].is_object());
    checked += check(&doc, "get", "/api/runs/{id}", &dynamic_run);
    checked += check(
        &doc,
        "get",
        "/api/runs",
        &app.get("/api/runs?limit=5").await,
    );
    let series = app
        .get(&format!("/api/runs/{run_id}/series?max_points=50"))
        .await;
    checked += check(&doc, "get", "/api/runs/{id}/series", &series);

    // Errors: 404, 422, 400 and 409 all carry the documented error body.
    checked += check(
        &doc,
        "get",
        "/api/runs/{id}",
        &app.get("/api/runs/nope").await,
    );
    let bad = app
        .post_json(
            "/api/runs",
            &json!({"scenario": "paperC-omni-square", "supply_v": -1}),
        )
        .await;
    assert_eq!(bad.status, 422);
    checked += check(&doc, "post", "/api/runs", &bad);
    checked += check(
        &doc,
        "get",
        "/api/runs",
        &app.get("/api/runs?cursor=garbage").await,
    );
    checked += check(
        &doc,
        "post",
        "/api/runs/{id}/cancel",
        &app.cancel(&run_id).await,
    );

    // A comparison.
    let comparison = app
        .post_json(
            "/api/comparisons",
            &json!({"scenario": "paperC-omni-square", "robots": ["paperC-omni-square", "paperC-mecanum-square"], "sample_hz": 100}),
        )
        .await;
    let comparison = if comparison.status == 422 {
        // `sample_hz` is not a comparison field: the plain body.
        app.post_json(
            "/api/comparisons",
            &json!({"scenario": "paperC-omni-square", "robots": ["paperC-omni-square", "paperC-mecanum-square"]}),
        )
        .await
    } else {
        comparison
    };
    checked += check(&doc, "post", "/api/comparisons", &comparison);
    let comparison_id = comparison.json()["id"].as_str().unwrap().to_string();
    for id in comparison.json()["runs"].as_array().unwrap() {
        app.wait_finished(id.as_str().unwrap(), Duration::from_secs(120))
            .await;
    }
    let comparison = app.get(&format!("/api/comparisons/{comparison_id}")).await;
    checked += check(&doc, "get", "/api/comparisons/{id}", &comparison);
    checked += check(
        &doc,
        "get",
        "/api/comparisons",
        &app.get("/api/comparisons").await,
    );

    // A log, its preview, and a validation of the run against it.
    let preview = app
        .post_raw(
            "/api/experiments/preview",
            "text/csv",
            LOG.as_bytes().to_vec(),
        )
        .await;
    checked += check(&doc, "post", "/api/experiments/preview", &preview);
    let upload = app.upload_csv(LOG.as_bytes(), "name=conformance").await;
    checked += check(&doc, "post", "/api/experiments", &upload);
    let experiment_id = upload.json()["id"].as_str().unwrap().to_string();
    let experiment = app.get(&format!("/api/experiments/{experiment_id}")).await;
    checked += check(&doc, "get", "/api/experiments/{id}", &experiment);
    checked += check(
        &doc,
        "get",
        "/api/experiments",
        &app.get("/api/experiments").await,
    );
    let log_series = app
        .get(&format!("/api/experiments/{experiment_id}/series"))
        .await;
    checked += check(&doc, "get", "/api/experiments/{id}/series", &log_series);
    let bad_log = app.upload_csv(b"time_s,M1_A\n0,1\n0.5,abc\n", "").await;
    assert_eq!(bad_log.status, 422, "{}", bad_log.text);
    checked += check(&doc, "post", "/api/experiments", &bad_log);
    let validation = app
        .post_json(
            "/api/validations",
            &json!({"run_id": run_id, "experiment_id": experiment_id, "options": {"max_lag_s": 0.2}}),
        )
        .await;
    checked += check(&doc, "post", "/api/validations", &validation);
    let validation_id = validation.json()["id"].as_str().unwrap().to_string();
    let stored = app.get(&format!("/api/validations/{validation_id}")).await;
    checked += check(&doc, "get", "/api/validations/{id}", &stored);
    checked += check(
        &doc,
        "get",
        "/api/validations",
        &app.get("/api/validations").await,
    );
    let aligned = app
        .get(&format!("/api/validations/{validation_id}/series"))
        .await;
    checked += check(&doc, "get", "/api/validations/{id}/series", &aligned);
    let report = app
        .get(&format!(
            "/api/reports/architectures?validations={validation_id}"
        ))
        .await;
    checked += check(&doc, "get", "/api/reports/architectures", &report);

    // Decisions, cost, a mode plan, a voltage sweep, a sizing.
    let cost = app.post_json("/api/cost", &json!({"run_id": run_id})).await;
    checked += check(&doc, "post", "/api/cost", &cost);
    let decision = app
        .post_json(
            "/api/decisions",
            &json!({"precision": 0.8, "energy": 0.3, "maneuverability": 0.9, "time": 0.4}),
        )
        .await;
    checked += check(&doc, "post", "/api/decisions", &decision);
    checked += check(
        &doc,
        "get",
        "/api/decisions/system",
        &app.get("/api/decisions/system").await,
    );
    let plan = app
        .post_json(
            "/api/mode-plans",
            &json!({"scenario": "paperB-mecanum-square-omni", "precision": 0.5, "maneuverability": 0.8}),
        )
        .await;
    checked += check(&doc, "post", "/api/mode-plans", &plan);
    let plan_id = plan.json()["id"].as_str().unwrap().to_string();
    let plan = app.get(&format!("/api/mode-plans/{plan_id}")).await;
    checked += check(&doc, "get", "/api/mode-plans/{id}", &plan);

    // A parameter sweep.
    let sweep = app
        .post_json(
            "/api/sweeps",
            &json!({"base": {"scenario": "paperC-omni-square", "sample_hz": 100},
                    "grid": {"robot.mass_kg": [10, 12]}}),
        )
        .await;
    checked += check(&doc, "post", "/api/sweeps", &sweep);
    let sweep_id = sweep.json()["id"].as_str().unwrap().to_string();
    let mut sweep_view = app.get(&format!("/api/sweeps/{sweep_id}")).await;
    for _ in 0..600 {
        if sweep_view.json()["status"] == "done" {
            break;
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
        sweep_view = app.get(&format!("/api/sweeps/{sweep_id}")).await;
    }
    assert_eq!(sweep_view.json()["status"], "done", "{}", sweep_view.text);
    checked += check(&doc, "get", "/api/sweeps/{id}", &sweep_view);
    checked += check(&doc, "get", "/api/sweeps", &app.get("/api/sweeps").await);

    assert!(checked >= 34, "{checked} answers checked");
}
