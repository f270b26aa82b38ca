//! The OpenAPI document parses and lists every route the router serves, and nothing else.

use crate::common;

use common::*;
use serde_json::Value;

/// Every (method, path) the service serves (API.md plus the extensions).
const ROUTES: &[(&str, &str)] = &[
    ("get", "/api/scenarios"),
    ("get", "/api/scenarios/{name}"),
    ("post", "/api/runs"),
    ("get", "/api/runs"),
    ("get", "/api/runs/{id}"),
    ("delete", "/api/runs/{id}"),
    ("get", "/api/runs/{id}/series"),
    ("get", "/api/runs/{id}/events"),
    ("post", "/api/runs/{id}/cancel"),
    ("get", "/api/runs/{id}/figures/{name}"),
    ("get", "/api/comparisons/{id}/figures/{name}"),
    ("get", "/api/experiments/{id}/figures/{name}"),
    ("get", "/api/validations/{id}/figures/{name}"),
    ("post", "/api/comparisons"),
    ("get", "/api/comparisons"),
    ("get", "/api/comparisons/{id}"),
    ("delete", "/api/comparisons/{id}"),
    ("post", "/api/cost"),
    ("post", "/api/decisions"),
    ("get", "/api/decisions/system"),
    ("post", "/api/mode-plans"),
    ("get", "/api/mode-plans"),
    ("get", "/api/mode-plans/{id}"),
    ("post", "/api/mode-plans/{id}/cancel"),
    ("post", "/api/plans/energy"),
    ("get", "/api/plans/energy/{id}"),
    ("get", "/api/plans/energy"),
    ("delete", "/api/plans/energy/{id}"),
    ("get", "/api/plans/energy/{id}/events"),
    ("post", "/api/sizing"),
    ("post", "/api/experiments"),
    ("post", "/api/experiments/preview"),
    ("get", "/api/experiments"),
    ("get", "/api/experiments/{id}"),
    ("delete", "/api/experiments/{id}"),
    ("get", "/api/experiments/{id}/file"),
    ("get", "/api/experiments/{id}/series"),
    ("post", "/api/validations"),
    ("get", "/api/validations"),
    ("get", "/api/validations/{id}"),
    ("get", "/api/validations/{id}/series"),
    ("get", "/api/reports/architectures"),
    ("get", "/api/health"),
    ("get", "/api/openapi.json"),
    ("get", "/api/robots"),
    ("get", "/api/robots/{name}"),
    ("post", "/api/robots/from-urdf"),
    ("get", "/api/motors"),
    ("get", "/api/motors/{name}"),
    ("post", "/api/voltage-sweeps"),
    ("get", "/api/voltage-sweeps/{id}"),
    ("post", "/api/voltage-sweeps/{id}/cancel"),
    ("post", "/api/sweeps"),
    ("get", "/api/sweeps"),
    ("get", "/api/sweeps/{id}"),
    ("delete", "/api/sweeps/{id}"),
    ("get", "/api/sweeps/{id}/table"),
    ("post", "/api/sweeps/{id}/cancel"),
    ("post", "/api/calibrations"),
    ("get", "/api/calibrations"),
    ("get", "/api/calibrations/{id}"),
    ("delete", "/api/calibrations/{id}"),
    ("post", "/api/calibrations/{id}/cancel"),
    ("get", "/api/calibrations/{id}/events"),
];

#[tokio::test]
async fn the_openapi_document_parses_and_lists_every_route() {
    let app = spawn_app();
    let answer = app.get("/api/openapi.json").await;
    assert_eq!(answer.status, 200);
    let doc: Value = answer.json();
    assert!(doc["openapi"].as_str().unwrap().starts_with("3."));
    let paths = doc["paths"].as_object().unwrap();
    let mut documented: Vec<(String, String)> = paths
        .iter()
        .flat_map(|(path, item)| {
            item.as_object()
                .unwrap()
                .keys()
                .filter(|k| ["get", "post", "put", "patch", "delete"].contains(&k.as_str()))
                .map(|m| (m.clone(), path.clone()))
                .collect::<Vec<_>>()
        })
        .collect();
    documented.sort();
    let mut expected: Vec<(String, String)> = ROUTES
        .iter()
        .map(|(m, p)| (m.to_string(), p.to_string()))
        .collect();
    expected.sort();
    expected.dedup();
    assert_eq!(documented, expected);
    for schema in [
        "RunView",
        "CreateRun",
        "Summary",
        "ErrorBody",
        "ComparisonView",
        "Health",
        "SeriesJson",
        "ExperimentView",
        "ExperimentList",
        "ExperimentSeriesJson",
        "ExperimentPreview",
        "CreateValidation",
        "ArchitecturesReport",
    ] {
        assert!(
            doc["components"]["schemas"][schema].is_object(),
            "schema {schema} missing"
        );
    }
}

#[tokio::test]
async fn every_documented_route_is_served() {
    let app = spawn_app();
    let doc: Value = app.get("/api/openapi.json").await.json();
    for (path, item) in doc["paths"].as_object().unwrap() {
        let concrete = path
            .replace("{id}", "01a2bcde-0000-7000-8000-000000000000")
            .replace("{name}", "paperC-omni-square");
        for method in item.as_object().unwrap().keys() {
            let request = match method.as_str() {
                "get" => app.client.get(app.url(&concrete)),
                "post" => app
                    .client
                    .post(app.url(&concrete))
                    .header("content-type", "application/json")
                    .body("{}"),
                "delete" => app.client.delete(app.url(&concrete)),
                _ => continue,
            };
            let response = request.send().await.unwrap();
            let status = response.status().as_u16();
            let text = response.text().await.unwrap();
            // Our fallback answers `no_route` and axum's method filter 405: neither may appear.
            assert!(
                !text.contains("\"no_route\"") && status != 405,
                "{method} {path}: {status} {text}"
            );
        }
    }
}
