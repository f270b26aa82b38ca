//! Issue 30 item 6: the OpenAPI document as strict as the server. Each bound, enum and
//! pattern the document gives is probed on the server at its edges (inside accepted,
//! outside a 400/422 at that name), and each create operation links to the get of what
//! it made, which a client can follow.

use crate::common;

use common::*;
use serde_json::{Value, json};

async fn document(app: &TestApp) -> Value {
    let answer = app.get("/api/openapi.json").await;
    assert_eq!(answer.status, 200);
    answer.json()
}

fn query_param<'a>(doc: &'a Value, path: &str, name: &str) -> &'a Value {
    ["get", "post"]
        .iter()
        .filter_map(|m| doc["paths"][path][m]["parameters"].as_array())
        .flatten()
        .find(|p| p["name"] == name && p["in"] == "query")
        .unwrap_or_else(|| panic!("{path} declares `{name}`"))
}

#[tokio::test]
async fn every_list_limit_is_bounded_in_the_document_as_on_the_server() {
    let app = spawn_app();
    let doc = document(&app).await;
    let mut lists = 0;
    for (path, item) in doc["paths"].as_object().unwrap() {
        let Some(params) = item["get"]["parameters"].as_array() else {
            continue;
        };
        let Some(limit) = params.iter().find(|p| p["name"] == "limit") else {
            continue;
        };
        lists += 1;
        let min = limit["schema"]["minimum"].as_i64();
        let max = limit["schema"]["maximum"].as_i64();
        assert_eq!(min, Some(1), "{path}: {limit}");
        let max = max.unwrap_or_else(|| panic!("{path}: `limit` has no maximum: {limit}"));
        for (value, status) in [(1, 200), (max, 200), (max + 1, 400), (0, 400)] {
            let answer = app.get(&format!("{path}?limit={value}")).await;
            assert_eq!(
                answer.status, status,
                "{path}?limit={value}: {}",
                answer.text
            );
            if status == 400 {
                assert_eq!(answer.error_path(), "limit", "{}", answer.text);
            }
        }
    }
    assert!(lists >= 6, "the list routes: {lists}");
}

#[tokio::test]
async fn closed_query_values_are_enums_and_the_server_takes_exactly_them() {
    let app = spawn_app();
    let doc = document(&app).await;
    let id = app.done_scenario_run("paperC-omni-square", 50.0).await;
    for (path, name, route) in [
        (
            "/api/runs/{id}/series",
            "format",
            format!("/api/runs/{id}/series"),
        ),
        (
            "/api/runs/{id}/figures/{name}",
            "format",
            format!("/api/runs/{id}/figures/currents"),
        ),
    ] {
        let values = query_param(&doc, path, name)["schema"]["enum"]
            .as_array()
            .unwrap_or_else(|| panic!("{path} `{name}` is an enum"))
            .clone();
        assert!(values.len() >= 2, "{values:?}");
        for v in &values {
            let answer = app
                .get_bytes(&format!("{route}?{name}={}", v.as_str().unwrap()))
                .await;
            assert_eq!(answer.status, 200, "{route}?{name}={v}");
        }
        let answer = app.get(&format!("{route}?{name}=xml")).await;
        assert_eq!(answer.status, 400, "{}", answer.text);
        assert_eq!(answer.error_path(), name, "{}", answer.text);
    }
    // A figure's sides: the bounds in the document are the server's.
    let figure = format!("/api/runs/{id}/figures/currents");
    for name in ["width_px", "height_px"] {
        let schema = &query_param(&doc, "/api/runs/{id}/figures/{name}", name)["schema"];
        let (min, max) = (
            schema["minimum"].as_i64().expect("a minimum"),
            schema["maximum"].as_i64().expect("a maximum"),
        );
        for (value, ok) in [(min, true), (max, true), (min - 1, false), (max + 1, false)] {
            let answer = app.get_bytes(&format!("{figure}?{name}={value}")).await;
            assert_eq!(
                answer.status == 200,
                ok,
                "{name}={value}: {}",
                answer.status
            );
        }
    }
    let download = &query_param(&doc, "/api/runs/{id}/figures/{name}", "download")["schema"];
    for v in download["enum"].as_array().expect("download is an enum") {
        let answer = app
            .get_bytes(&format!("{figure}?download={}", v.as_str().unwrap()))
            .await;
        assert_eq!(answer.status, 200, "download={v}");
    }
    assert_eq!(
        app.get(&format!("{figure}?download=maybe")).await.status,
        400
    );
    for component in ["CreateSweep", "ModePlanBody"] {
        let friction = &doc["components"]["schemas"][component]["properties"]["friction"];
        let values = friction["enum"].as_array().expect("friction is an enum");
        assert!(values.contains(&json!("seed")) && values.contains(&json!("contact")));
    }
    for path in [
        "/api/experiments/{id}/series",
        "/api/validations/{id}/series",
        "/api/sweeps/{id}/table",
        "/api/experiments/{id}/figures/{name}",
    ] {
        assert!(
            query_param(&doc, path, "format")["schema"]["enum"].is_array(),
            "{path}"
        );
    }
    let time_unit = query_param(&doc, "/api/experiments", "time_unit");
    assert_eq!(
        time_unit["schema"]["enum"],
        json!(["s", "ms", "us", "ns"]),
        "{time_unit}"
    );
    // `current_unit` is a pattern (a scale like `0.01 A` is a unit too), and what it
    // matches of the plain units is taken.
    let current_unit = query_param(&doc, "/api/experiments", "current_unit");
    assert!(
        current_unit["schema"]["pattern"].is_string(),
        "{current_unit}"
    );
    let log = b"time_s,M1 [A]\n0,0.1\n0.1,0.2\n0.2,0.1\n";
    for unit in ["A", "mA"] {
        let answer = app.upload_csv(log, &format!("current_unit={unit}")).await;
        assert_eq!(answer.status, 201, "{unit}: {}", answer.text);
    }
    let answer = app.upload_csv(log, "current_unit=volts").await;
    assert_eq!(answer.status, 400, "{}", answer.text);
    assert_eq!(answer.error_path(), "current_unit", "{}", answer.text);
    let form = &doc["components"]["schemas"]["CostRequest"]["properties"]["form"];
    let forms = form["enum"].as_array().expect("`form` is an enum").clone();
    assert!(forms.contains(&json!("integral")) && forms.contains(&json!("sample_sum")));
}

#[tokio::test]
async fn request_numbers_carry_the_ranges_the_server_enforces() {
    let app = spawn_app();
    let doc = document(&app).await;
    let schemas = &doc["components"]["schemas"];
    for (component, name) in [
        ("CreateRun", "supply_v"),
        ("CreateRun", "sample_hz"),
        ("CreateComparison", "supply_v"),
        ("CreateSweep", "sample_hz"),
    ] {
        let node = &schemas[component]["properties"][name];
        let (min, max) = (node["minimum"].as_f64(), node["maximum"].as_f64());
        let (Some(min), Some(max)) = (min, max) else {
            panic!("{component}.{name} has no range: {node}");
        };
        if component != "CreateRun" {
            continue;
        }
        // Probed on the server: the edges are taken, just beyond them refused there.
        for (value, status) in [(min, 202), (max * 1.01, 422), (min * 0.99, 422)] {
            let body = json!({"robot": inline_robot(), "trajectory": square_trajectory(),
                              "sample_hz": 20.0, name: value});
            let answer = app.post_json("/api/runs", &body).await;
            assert_eq!(answer.status, status, "{name} {value}: {}", answer.text);
            if status == 422 {
                assert_eq!(answer.error_path(), name, "{}", answer.text);
            }
        }
    }
    let item = &schemas["CreateSweep"]["properties"]["voltages_v"]["items"];
    assert!(item["maximum"].is_number(), "{item}");
}

#[tokio::test]
async fn every_create_links_to_the_get_of_what_it_made() {
    let app = spawn_app();
    let doc = document(&app).await;
    let mut operations = std::collections::HashMap::new();
    for (path, item) in doc["paths"].as_object().unwrap() {
        for (method, op) in item.as_object().unwrap() {
            if let Some(id) = op["operationId"].as_str() {
                operations.insert(id.to_string(), (method.clone(), path.clone()));
            }
        }
    }
    for create in [
        "/api/runs",
        "/api/experiments",
        "/api/validations",
        "/api/comparisons",
        "/api/calibrations",
        "/api/sweeps",
        "/api/voltage-sweeps",
        "/api/mode-plans",
    ] {
        let responses = doc["paths"][create]["post"]["responses"]
            .as_object()
            .unwrap();
        let link = responses
            .iter()
            .filter(|(code, _)| code.starts_with('2'))
            .find_map(|(_, r)| r["links"]["GetCreated"].as_object())
            .unwrap_or_else(|| panic!("{create}: no link to the get"));
        let (method, path) = &operations[link["operationId"].as_str().unwrap()];
        assert_eq!(method, "get", "{create}");
        assert_eq!(path, &format!("{create}/{{id}}"), "{create}");
        assert_eq!(link["parameters"]["id"], "$response.body#/id", "{create}");
    }
    // Followed: the run a POST made is at the linked operation's path.
    let answer = app
        .post_json(
            "/api/runs",
            &json!({"scenario": "paperC-omni-square", "sample_hz": 20.0}),
        )
        .await;
    assert_eq!(answer.status, 202, "{}", answer.text);
    let id = answer.json()["id"].as_str().unwrap().to_string();
    let answer = app.get(&format!("/api/runs/{id}")).await;
    assert_eq!(answer.status, 200, "{}", answer.text);
}

/// Whether `body` satisfies one of the `anyOf` `required` sets of `schema` (the keys
/// present and not null).
fn meets_any_of(schema: &Value, body: &Value) -> bool {
    schema["anyOf"].as_array().unwrap().iter().any(|branch| {
        branch["required"]
            .as_array()
            .unwrap()
            .iter()
            .all(|k| !body[k.as_str().unwrap()].is_null())
    })
}

/// Issue 30 item 6, what a stateful schemathesis run found typed loosely: the bodies
/// `{}` of an energy plan, `{"voltages_v": []}`, a free-form fuzzy `system`, and the
/// multipart upload without its `file`. The document now refuses each as the server
/// does, and still admits what the server takes.
#[tokio::test]
async fn the_bodies_are_typed_as_strictly_as_the_server_reads_them() {
    let app = spawn_app();
    let doc = document(&app).await;
    let schemas = &doc["components"]["schemas"];
    // No property is a `null` schema (which admits anything: `CreateSweep.supply_v` was).
    for (component, schema) in schemas.as_object().unwrap() {
        for (name, node) in schema["properties"].as_object().into_iter().flatten() {
            assert!(!node.is_null(), "{component}.{name} is a null schema");
        }
    }
    // What a body needs: a scenario, or the inline documents.
    for (component, path, refused, taken) in [
        (
            "EnergyPlanBody",
            "/api/plans/energy?wait=false",
            json!({}),
            json!({"scenario": "paperC-omni-square"}),
        ),
        (
            "ModePlanBody",
            "/api/mode-plans?wait=false",
            json!({"precision": 0.5, "maneuverability": 0.5}),
            json!({"scenario": "paperB-mecanum-square-omni", "precision": 0.5, "maneuverability": 0.5}),
        ),
        (
            "CreateSweep",
            "/api/voltage-sweeps?wait=false",
            json!({"voltages_v": [12.0]}),
            json!({"scenarios": ["paperA-mecanum-forward"], "voltages_v": [12.0], "sample_hz": 100.0}),
        ),
    ] {
        let schema = &schemas[component];
        assert!(!meets_any_of(schema, &refused), "{component}: {schema}");
        let answer = app.post_json(path, &refused).await;
        assert_eq!(answer.status, 422, "{component} {refused}: {}", answer.text);
        assert!(meets_any_of(schema, &taken), "{component}: {schema}");
        let answer = app.post_json(path, &taken).await;
        assert_eq!(answer.status, 202, "{component} {taken}: {}", answer.text);
        let names = schema["properties"]["scenario"]["enum"]
            .as_array()
            .or(schema["properties"]["scenarios"]["items"]["enum"].as_array())
            .unwrap_or_else(|| panic!("{component}: the scenario names as an enum"));
        assert!(names.iter().any(|n| n == "paperC-omni-square"), "{names:?}");
    }
    // The voltages: at least one, at most the runs one sweep may hold.
    let voltages = &schemas["CreateSweep"]["properties"]["voltages_v"];
    assert_eq!(voltages["minItems"], 1, "{voltages}");
    let max = voltages["maxItems"].as_u64().unwrap() as usize;
    for (list, status) in [(vec![], 422), (vec![12.0; max + 1], 422)] {
        let body = json!({"scenarios": ["paperA-mecanum-forward"], "voltages_v": list});
        let answer = app.post_json("/api/voltage-sweeps?wait=false", &body).await;
        assert_eq!(answer.status, status, "{}", answer.text);
        assert_eq!(answer.error_path(), "voltages_v", "{}", answer.text);
    }
    // The fuzzy system: its shape, the one `GET /api/decisions/system` answers.
    let paper_b = app.get("/api/decisions/system").await.json();
    for component in ["DecisionRequest", "ModePlanBody"] {
        let node = serde_json::to_string(&schemas[component]["properties"]["system"]).unwrap();
        assert!(
            node.contains("#/components/schemas/FuzzySystem"),
            "{component}: {node}"
        );
    }
    let system = &schemas["FuzzySystem"];
    let required: Vec<&str> = system["required"]
        .as_array()
        .unwrap()
        .iter()
        .map(|k| k.as_str().unwrap())
        .collect();
    assert_eq!(required, ["inputs", "outputs", "rules"], "{system}");
    for key in paper_b.as_object().unwrap().keys() {
        assert!(system["properties"][key].is_object(), "{key} is documented");
    }
    assert_eq!(system["additionalProperties"], false, "{system}");
    let body = json!({"system": paper_b, "precision": 0.5, "energy": 0.5, "maneuverability": 0.5, "time": 0.5});
    assert_eq!(app.post_json("/api/decisions", &body).await.status, 200);
    let body = json!({"system": {"inputs": []}});
    assert_eq!(app.post_json("/api/decisions", &body).await.status, 422);
    // The multipart upload: a `file` part is required (without it a 422), `meta` is JSON.
    let multipart =
        &doc["paths"]["/api/experiments"]["post"]["requestBody"]["content"]["multipart/form-data"];
    let form = match multipart["schema"]["$ref"].as_str() {
        Some(r) => &schemas[r.rsplit('/').next().unwrap()],
        None => &multipart["schema"],
    };
    assert_eq!(form["required"], json!(["file"]), "{form}");
    assert_eq!(form["additionalProperties"], false, "{form}");
    assert_eq!(
        multipart["encoding"]["meta"]["contentType"],
        "application/json"
    );
    let answer = app
        .post_raw(
            "/api/experiments",
            "multipart/form-data; boundary=b",
            "--b\r\nContent-Disposition: form-data; name=\"meta\"\r\n\r\n{}\r\n--b--\r\n",
        )
        .await;
    assert_eq!(answer.status, 422, "{}", answer.text);
    assert_eq!(answer.error_path(), "file", "{}", answer.text);
    // `from_s > to_s` cannot be stated in OpenAPI: the description says it.
    for path in ["/api/runs/{id}/series", "/api/runs/{id}/figures/{name}"] {
        let to = query_param(&doc, path, "to_s");
        assert!(
            to["description"]
                .as_str()
                .unwrap()
                .contains("must not exceed"),
            "{path}: {to}"
        );
    }
}

/// A validation's `supply_v` defaults to the experiment's, else the run's: every done run
/// has one, so the 12 V fallback the description named cannot happen and is not named.
#[tokio::test]
async fn a_validation_s_supply_defaults_to_the_run_s_and_the_document_names_no_other_fallback() {
    let app = spawn_app();
    let doc = document(&app).await;
    let options = &doc["components"]["schemas"]["CreateValidation"]["properties"]["options"];
    let said = options["description"].as_str().unwrap();
    assert!(said.contains("the run's"), "{said}");
    assert!(
        !said.contains("12 V"),
        "no fallback beyond the run's: {said}"
    );
    let id = app
        .create_run(
            &json!({"scenario": "paperC-omni-square", "sample_hz": 200.0, "supply_v": 10.5}),
        )
        .await;
    let run = app
        .wait_finished(&id, std::time::Duration::from_secs(60))
        .await;
    assert!(run.contains("\"status\":\"done\""), "{run}");
    let log = "time_s,M1 [A],M2 [A],M3 [A],M4 [A]\n0,0.5,0.5,0.5,0.5\n1,0.5,0.5,0.5,0.5\n2,0.5,0.5,0.5,0.5\n";
    let upload = app.upload_csv(log.as_bytes(), "").await;
    assert_eq!(upload.status, 201, "{}", upload.text);
    let experiment = upload.json()["id"].as_str().unwrap().to_string();
    let answer = app
        .post_json(
            "/api/validations",
            &json!({"run_id": id, "experiment_id": experiment}),
        )
        .await;
    assert_eq!(answer.status, 201, "{}", answer.text);
    assert_eq!(
        answer.json()["options"]["supply_v"],
        10.5,
        "{}",
        answer.text
    );
}
