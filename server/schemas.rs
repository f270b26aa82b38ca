//! What the OpenAPI document adds to the derived schemas: the documents' ranges from
//! `model::limits`, the list routes' bounds (`tighten`), and the descriptions of answers
//! the service composes (a stored validation, a run's status, a cost answer). The core's
//! own documents (SUMMARY, the model, friction and mode enums, a decision) derive their
//! schemas in the core under its `openapi` feature; nothing of them is copied here.

#![allow(dead_code)]

use serde_json::{Value, json};
use utoipa::ToSchema;

/// Status of a run.
#[derive(ToSchema)]
#[schema(as = RunStatus, rename_all = "snake_case")]
pub enum RunStatusSchema {
    Queued,
    Running,
    Done,
    Failed,
    Cancelled,
}

/// Adds `RobotDocument` and `TrajectoryDocument` to the OpenAPI components: every limited
/// field's `minimum`/`maximum` and every list's `maxItems`, from the tables the server
/// enforces (`model::limits`), so the documented ranges cannot drift from the checked ones.
pub fn add_document_limits(openapi: &mut utoipa::openapi::OpenApi) {
    use crate::model::limits;
    let documents = [
        (
            "RobotDocument",
            limits::schema(
                limits::ROBOT_FIELDS,
                limits::ROBOT_LISTS,
                "A robot document (MODEL.md 1); the limited fields and their physical ranges.",
            ),
        ),
        (
            "TrajectoryDocument",
            limits::schema(
                limits::TRAJECTORY_FIELDS,
                limits::TRAJECTORY_LISTS,
                "A trajectory document (MODEL.md 6); the limited fields and their ranges.",
            ),
        ),
    ];
    let components = openapi.components.get_or_insert_with(Default::default);
    for (name, schema) in documents {
        let schema: utoipa::openapi::Schema =
            serde_json::from_value(schema).expect("the limits schema is a JSON Schema");
        components.schemas.insert(name.to_string(), schema.into());
    }
}

/// A stored validation (API.md `POST /api/validations`, MODEL.md 7): a run against a
/// measured log, per motor and in total.
#[derive(ToSchema)]
#[schema(as = Validation)]
pub struct ValidationSchema {
    id: String,
    run_id: String,
    experiment_id: String,
    /// `skid_steer`, `mecanum` or `omni` (the run's robot).
    architecture: Option<String>,
    /// Delay of the measurement behind the simulation, s.
    lag_s: f64,
    /// Length of the compared stretch, s.
    overlap_s: f64,
    /// Measured samples compared.
    samples: u64,
    /// Correlation at the chosen lag (of the summed |I|).
    lag_correlation: Option<f64>,
    motors: Vec<MotorValidationSchema>,
    total: TotalValidationSchema,
    /// The options used, defaults filled in.
    #[schema(value_type = Object)]
    options: serde_json::Value,
    /// `signed`, `magnitude`, or `mixed` (per motor in `motors[].current_sign`).
    current_sign: String,
    /// The offset removed, when `remove_offset` found an idle stretch.
    offset: Option<OffsetSchema>,
    warnings: Vec<String>,
}

#[derive(ToSchema)]
#[schema(as = MotorValidation)]
pub struct MotorValidationSchema {
    motor: String,
    /// The log channel compared (`M1`, or the side it was named by: `left`).
    channel: String,
    /// The run's motors it is compared with (several: their currents add).
    motors: Vec<String>,
    /// `signed` or `magnitude` (|simulated| against a sensor that reports |I|).
    current_sign: String,
    rmse_a: f64,
    mae_a: f64,
    /// Null when a side is constant (a reason is in `warnings`).
    pearson: Option<f64>,
    /// mean(simulated − measured), A.
    bias_a: f64,
    measured_mean_abs_a: f64,
    simulated_mean_abs_a: f64,
    current_error_pct: Option<f64>,
    measured_power_w: f64,
    simulated_power_w: f64,
    power_error_pct: Option<f64>,
}

#[derive(ToSchema)]
#[schema(as = TotalValidation)]
pub struct TotalValidationSchema {
    measured_mean_abs_a: f64,
    simulated_mean_abs_a: f64,
    current_error_pct: Option<f64>,
    measured_power_w: f64,
    simulated_power_w: f64,
    power_error_pct: Option<f64>,
    /// Waveform agreement of the total current, when the log has one or every motor.
    rmse_a: Option<f64>,
    mae_a: Option<f64>,
    pearson: Option<f64>,
    bias_a: Option<f64>,
}

#[derive(ToSchema)]
#[schema(as = OffsetReport)]
pub struct OffsetSchema {
    /// [start, end] of the idle stretch in the log's time, s.
    window_s: [f64; 2],
    length_s: f64,
    samples: u64,
    /// `detected` or `given` (`options.idle_window_s`).
    source: String,
    /// Channel → the offset subtracted, A.
    #[schema(value_type = Object)]
    removed_a: serde_json::Value,
}

/// Paper B's cost of a run (MODEL.md 8).
#[derive(ToSchema)]
#[schema(as = CostAnswer)]
pub struct CostAnswerSchema {
    run_id: String,
    value: f64,
    /// `integral` or `sample_sum`.
    form: String,
    /// `current` (A·s or A), `rotations` (wheel revolutions), `time_s` (s).
    #[schema(value_type = Object)]
    terms: serde_json::Value,
    #[schema(value_type = Object)]
    weights: serde_json::Value,
}

/// The `limit` of each list route: `(path, largest)`, as its handler checks it
/// (`routes::common::page_limit`: 1..=largest, else 400 at `limit`).
pub const LIST_LIMITS: &[(&str, i64)] = &[
    ("/api/runs", 500),
    ("/api/experiments", 1000),
    ("/api/validations", 200),
    ("/api/comparisons", 100),
    ("/api/calibrations", 100),
    ("/api/sweeps", 500),
    ("/api/mode-plans", 200),
    ("/api/plans/energy", 100),
];

/// What a log's `current_unit` may be: `A`, `mA`, `µA` (and their spellings), or a
/// positive scale before one of them (`0.01 A`: counts of 10 mA).
pub const CURRENT_UNIT_PATTERN: &str = r"^\s*([0-9]*[1-9][0-9]*(\.[0-9]+)?|[0-9]*\.[0-9]*[1-9][0-9]*)?\s*(A|a|mA|ma|MA|µA|μA|uA|ua)\s*$";

/// Query parameters whose values are a closed set: `(path suffix, name, values)`.
/// `(list route, the pattern of its cursor)`: a sequence number or a UUID (empty is no cursor).
const CURSOR_PATTERNS: &[(&str, &str)] = &[
    ("/api/runs", SEQ_CURSOR),
    ("/api/experiments", SEQ_CURSOR),
    ("/api/validations", SEQ_CURSOR),
    ("/api/plans/energy", SEQ_CURSOR),
    ("/api/comparisons", UUID_CURSOR),
    ("/api/calibrations", UUID_CURSOR),
    ("/api/sweeps", UUID_CURSOR),
    ("/api/mode-plans", UUID_CURSOR),
];
const SEQ_CURSOR: &str = "^[0-9]{0,18}$";
const UUID_CURSOR: &str =
    "^([0-9a-fA-F]{8}-[0-9a-fA-F]{4}-[0-9a-fA-F]{4}-[0-9a-fA-F]{4}-[0-9a-fA-F]{12})?$";

/// An upload's `columns` query: `role:header` pairs (the JSON object form is accepted too).
const COLUMNS_PATTERN: &str =
    "^(time|total|voltage|M[1-9][0-9]?):[^,]+(,(time|total|voltage|M[1-9][0-9]?):[^,]+)*$";

const QUERY_ENUMS: &[(&str, &str, &[&str])] = &[
    ("/series", "format", &["json", "csv"]),
    ("/figures/{name}", "format", &["svg", "png"]),
    ("/table", "format", &["json", "csv"]),
    ("/api/experiments", "time_unit", &["s", "ms", "us", "ns"]),
    (
        "/api/experiments/preview",
        "time_unit",
        &["s", "ms", "us", "ns"],
    ),
];

/// `(create operation's path, its success statuses)`: the OpenAPI links from an
/// answer's `id` to the get of `{path}/{id}`, so a stateful client (schemathesis)
/// reaches what it created.
const CREATE_LINKS: &[(&str, &[&str])] = &[
    ("/api/runs", &["202"]),
    ("/api/experiments", &["201"]),
    ("/api/validations", &["201"]),
    ("/api/comparisons", &["202"]),
    ("/api/calibrations", &["202"]),
    ("/api/sweeps", &["202"]),
    ("/api/voltage-sweeps", &["202"]),
    ("/api/mode-plans", &["202"]),
];

/// Makes the document as strict as the server (issue 30 item 6): the list routes'
/// `limit` with its bounds, closed sets of query values as enums, `current_unit` as a
/// pattern, the request numbers of runs, comparisons and voltage sweeps with the ranges
/// of `model/limits.rs`, and links from each create to the get of what it made.
/// Works on the document's JSON: utoipa's types do not read back every keyword.
pub fn tighten(doc: &mut Value) {
    use crate::model::limits::request_limit;
    let mut get_ops = std::collections::HashMap::new();
    if let Some(paths) = doc["paths"].as_object() {
        for (path, item) in paths {
            if let Some(id) = item["get"]["operationId"].as_str() {
                get_ops.insert(path.clone(), id.to_string());
            }
        }
    }
    let Some(paths) = doc["paths"].as_object_mut() else {
        return;
    };
    for (path, item) in paths.iter_mut() {
        let Some(item) = item.as_object_mut() else {
            continue;
        };
        for (method, op) in item.iter_mut() {
            let Some(params) = op["parameters"].as_array_mut() else {
                continue;
            };
            for p in params.iter_mut().filter(|p| p["in"] == "query") {
                let name = p["name"].as_str().unwrap_or_default().to_string();
                if name == "limit"
                    && method == "get"
                    && let Some((_, max)) = LIST_LIMITS.iter().find(|(route, _)| route == path)
                {
                    p["schema"]["minimum"] = json!(1);
                    p["schema"]["maximum"] = json!(max);
                }
                if path.ends_with("/figures/{name}") {
                    use crate::plot::{MAX_SIDE_PX, MIN_HEIGHT_PX, MIN_WIDTH_PX};
                    let side = match name.as_str() {
                        "width_px" => Some(MIN_WIDTH_PX),
                        "height_px" => Some(MIN_HEIGHT_PX),
                        _ => None,
                    };
                    if let Some(min) = side {
                        p["schema"]["minimum"] = json!(min);
                        p["schema"]["maximum"] = json!(MAX_SIDE_PX);
                    }
                    if name == "download" {
                        p["schema"]["enum"] = json!(["1", "true", "0", "false"]);
                    }
                }
                // What a list's cursor is (issue 30 item 6: a stateful schemathesis run sent
                // any text and read the 400 as a valid request refused): the previous page's
                // `next_cursor`, a run/log/validation/plan sequence number or an id.
                if name == "cursor"
                    && let Some((_, pattern)) = CURSOR_PATTERNS.iter().find(|(p, _)| p == path)
                {
                    p["schema"]["pattern"] = json!(pattern);
                }
                if name == "status" && path == "/api/runs" {
                    p["schema"]["enum"] =
                        json!(["queued", "running", "done", "failed", "cancelled"]);
                }
                if name == "current_unit" {
                    p["schema"]["pattern"] = json!(CURRENT_UNIT_PATTERN);
                }
                // Counts read as machine integers: a larger number does not parse (a 400).
                if matches!(name.as_str(), "max_points" | "header_rows" | "skip_rows")
                    && p["schema"].get("maximum").is_none()
                {
                    p["schema"]["maximum"] = json!(u32::MAX);
                }
                // An upload's options as query parameters (a stateful schemathesis run
                // sent any text as `columns` and read its 400 as a valid request refused).
                if path.starts_with("/api/experiments") && method == "post" {
                    let said = p["description"].as_str().unwrap_or_default().to_string();
                    p["description"] =
                        json!(format!(
                        "{said} Raw uploads only: a multipart upload takes its options in the \
                         `meta` part, and one with query options is a 400 (a rule between \
                         the body's type and the query that OpenAPI cannot state)."
                    ).trim_start());
                    if name == "columns" {
                        p["schema"]["pattern"] = json!(COLUMNS_PATTERN);
                    }
                    if name == "supply_v" || name == "sample_hz" {
                        let limit = request_limit(&name);
                        p["schema"]["minimum"] = json!(limit.min_positive);
                        p["schema"]["maximum"] = json!(limit.max);
                    }
                }
                if let Some((_, _, values)) = QUERY_ENUMS
                    .iter()
                    .find(|(suffix, n, _)| *n == name && path.ends_with(suffix))
                {
                    p["schema"]["enum"] = json!(values);
                }
            }
        }
    }
    for (path, statuses) in CREATE_LINKS {
        let Some(get_id) = get_ops.get(&format!("{path}/{{id}}")).cloned() else {
            continue;
        };
        for status in *statuses {
            let response = &mut doc["paths"][*path]["post"]["responses"][*status];
            if response.is_object() {
                response["links"] = json!({
                    "GetCreated": {
                        "operationId": get_id,
                        "parameters": {"id": "$response.body#/id"},
                        "description": "The stored object this answer's `id` names",
                    }
                });
            }
        }
    }
    let schemas = &mut doc["components"]["schemas"];
    let bound = |node: &mut Value, name: &str| {
        let limit = request_limit(name);
        node["minimum"] = json!(limit.min_positive);
        node["maximum"] = json!(limit.max);
        node["description"] = json!(format!(
            "{} ({}, within [{}, {}])",
            node["description"].as_str().unwrap_or(name),
            limit.unit,
            limit.min_positive,
            limit.max
        ));
    };
    for component in ["CreateRun", "CreateComparison", "CreateSweep"] {
        for name in ["supply_v", "sample_hz"] {
            let Some(node) = property(schemas, component, name) else {
                continue;
            };
            if node.is_object() {
                bound(node, name);
            }
        }
    }
    let voltages = &mut schemas["CreateSweep"]["properties"]["voltages_v"]["items"];
    if voltages.is_object() {
        bound(voltages, "supply_v");
    }
    // A friction law given as a plain string where the server reads `FrictionModel`
    // (found by a stateful schemathesis run: `""` was schema-valid).
    for component in ["CreateSweep", "ModePlanBody"] {
        let Some(node) = property(schemas, component, "friction") else {
            continue;
        };
        if node.is_object() && node.get("enum").is_none() && node.get("$ref").is_none() {
            let nullable = node["type"]
                .as_array()
                .is_some_and(|t| t.iter().any(|t| t == "null"));
            node["enum"] = if nullable {
                json!(["seed", "contact", null])
            } else {
                json!(["seed", "contact"])
            };
        }
    }
    tighten_bodies(schemas);
    for component in ["CostRequest", "CostAnswer"] {
        let Some(node) = property(schemas, component, "form") else {
            continue;
        };
        if node.is_object() {
            let nullable = node["type"]
                .as_array()
                .is_some_and(|t| t.iter().any(|t| t == "null"));
            node["enum"] = if nullable {
                json!(["integral", "sample_sum", null])
            } else {
                json!(["integral", "sample_sum"])
            };
        }
    }
    tighten_upload(doc);
}

/// A component's property schema, if the component declares it (indexing a
/// `serde_json::Value` mutably inserts a `null` for a missing key, and a `null` schema
/// admits anything: `CreateSweep.supply_v` was one).
fn property<'a>(schemas: &'a mut Value, component: &str, name: &str) -> Option<&'a mut Value> {
    schemas
        .get_mut(component)?
        .get_mut("properties")?
        .get_mut(name)
}

/// The JSON bodies as strict as the server reads them (issue 30 item 6; a stateful
/// schemathesis run found `{}` and `{"voltages_v": []}` schema-valid and refused): the
/// bundled scenario names as enums, what a body needs as `anyOf` of `required` sets
/// (a scenario, or the inline documents), the voltage list's length, the request numbers
/// of plans with the ranges of `model/limits.rs`, and an energy plan's `front`.
fn tighten_bodies(schemas: &mut Value) {
    use crate::model::limits::request_limit;
    let names: Vec<String> = crate::scenarios::all()
        .into_iter()
        .map(|s| s.name)
        .collect();
    for component in [
        "CreateRun",
        "CreateComparison",
        "ModePlanBody",
        "EnergyPlanBody",
    ] {
        let Some(node) = property(schemas, component, "scenario") else {
            continue;
        };
        if node.is_object() {
            node["enum"] = json!(
                names
                    .iter()
                    .map(|n| json!(n))
                    .chain([Value::Null])
                    .collect::<Vec<_>>()
            );
        }
    }
    let items = &mut schemas["CreateSweep"]["properties"]["scenarios"];
    if items.is_object() {
        items["items"]["enum"] = json!(names);
        items["maxItems"] = json!(crate::model::limits::MAX_VOLTAGE_SWEEP_RUNS);
    }
    let voltages = &mut schemas["CreateSweep"]["properties"]["voltages_v"];
    if voltages.is_object() {
        voltages["minItems"] = json!(1);
        voltages["maxItems"] = json!(crate::model::limits::MAX_VOLTAGE_SWEEP_RUNS);
        voltages["description"] = json!(format!(
            "Supply voltages, V (at least one; motions × voltages at most {}, a rule the \
             schema cannot state: 422 at `voltages_v` beyond).",
            crate::model::limits::MAX_VOLTAGE_SWEEP_RUNS
        ));
    }
    let object = json!({"type": "object"});
    let scenario =
        json!({"required": ["scenario"], "properties": {"scenario": {"type": "string"}}});
    let inline = |a: &str, b: &str| json!({"required": [a, b], "properties": {a: object.clone(), b: object.clone()}});
    let needs = [
        (
            "CreateSweep",
            json!([
                {"required": ["scenarios"], "properties": {"scenarios": {"minItems": 1}}},
                inline("robot", "trajectory"),
            ]),
        ),
        (
            "ModePlanBody",
            json!([scenario, inline("robot", "trajectory")]),
        ),
        (
            "EnergyPlanBody",
            json!([
                scenario,
                {"required": ["robot", "path"], "properties": {"robot": object, "path": object}},
                inline("robot", "trajectory"),
            ]),
        ),
    ];
    for (component, any_of) in needs {
        if schemas[component].is_object() {
            schemas[component]["anyOf"] = any_of;
        }
    }
    for component in ["ModePlanBody", "EnergyPlanBody"] {
        for name in ["supply_v", "sample_hz"] {
            let Some(node) = property(schemas, component, name) else {
                continue;
            };
            if node.is_object() {
                let limit = request_limit(name);
                node["minimum"] = json!(limit.min_positive);
                node["maximum"] = json!(limit.max);
                node["description"] = json!(format!(
                    "{name} ({}, within [{}, {}])",
                    limit.unit, limit.min_positive, limit.max
                ));
            }
        }
    }
    let plan = &mut schemas["EnergyPlanBody"]["properties"];
    if plan.is_object() {
        plan["front"] = json!({
            "description": "`{\"points\": n}`: the energy-time front from the fastest feasible time to T*.",
            "type": ["object", "null"],
            "additionalProperties": false,
            "required": ["points"],
            "properties": {"points": {"type": "integer", "minimum": 2, "maximum": 200}},
        });
        plan["time_s"]["exclusiveMinimum"] = json!(0);
        plan["time_s"]["maximum"] = json!(1e6);
        plan["heading"]["enum"] = json!(["best", "path", null]);
    }
}

/// The upload's multipart body: a `file` part (required: without it a 400) and a `meta`
/// part sent as JSON (`ExperimentMeta`).
fn tighten_upload(doc: &mut Value) {
    let raw = &mut doc["paths"]["/api/experiments"]["post"]["requestBody"]["content"]["text/csv"]["schema"];
    if raw.is_object() {
        raw["minLength"] = json!(1);
    }
    let multipart = &mut doc["paths"]["/api/experiments"]["post"]["requestBody"]["content"]["multipart/form-data"];
    if multipart.is_object() {
        // Parts other than these two are refused (400).
        if let Some(form) = doc["components"]["schemas"].get_mut("UploadForm") {
            form["additionalProperties"] = json!(false);
        }
        let multipart = &mut doc["paths"]["/api/experiments"]["post"]["requestBody"]["content"]["multipart/form-data"];
        multipart["encoding"] = json!({
            "file": {"contentType": "application/octet-stream"},
            "meta": {"contentType": "application/json"},
        });
    }
}
