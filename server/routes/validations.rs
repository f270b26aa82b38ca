//! `/api/validations` (a finished run against a measured log, MODEL.md 7, paper C Tables
//! 3-6) and `/api/reports/architectures` (paper C Table 7 from stored validations).

use axum::extract::{Path, State};
use axum::http::{HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::{Deserialize, Serialize};
use serde_json::{Value, json};
use utoipa::{IntoParams, ToSchema};

use super::ApiJson;
use super::common::{Params, page_limit, seq_cursor};
use crate::analysis::metrics::{ArchitectureRow, Reduction, architecture_table};
use crate::analysis::validation::{Matching, Simulated, ValidationOptions, validate_matched};
use crate::db::experiments::{self, NewValidation};
use crate::db::{codec, runs};
use crate::error::{ApiError, ErrorBody, Result};
use crate::series::aligned::{aligned_of, motor_names_of, take_motor_map};
use crate::series::answer::{Format, SeriesQuery, Source, ValidationSeriesJson, answer};
use crate::series::logs::with_stored_roles;
use crate::series::stored::{load_done_series, log_from_series};
use crate::state::AppState;

#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct CreateValidation {
    /// A finished run.
    pub run_id: String,
    /// A stored experiment.
    pub experiment_id: String,
    /// `{"max_lag_s": 0.5, "remove_offset": false, "idle_window_s": [start, end],
    /// "filter_window_s": 0, "supply_v": V, "current_sign": "auto" | "signed" |
    /// "magnitude", "motor_map": {"left": ["M1", "M3"], "M2": "right", ...}}`;
    /// `supply_v` defaults to the experiment's (its `supply_v`), else the run's (every done
    /// run has the supply it was simulated at). `motor_map`
    /// pairs log channels (`M1`, a side label, or a header) with the run's motors (by
    /// name or `M<k>`; several motors' currents add).
    #[serde(default)]
    #[schema(value_type = Option<Object>)]
    pub options: Option<Value>,
}

/// A robot's name from a log's meta or a run's request: a string or a document's `name`.
fn robot_name(v: &Value) -> Option<String> {
    match v {
        Value::String(s) => Some(s.clone()),
        Value::Object(o) => o.get("name").and_then(Value::as_str).map(str::to_string),
        _ => None,
    }
}

/// Warnings when the log was tagged with another robot or scenario than the run's.
fn tag_warnings(experiment_meta: &str, run: &runs::RunRow) -> Vec<String> {
    let meta: Value = serde_json::from_str(experiment_meta).unwrap_or(Value::Null);
    let request: Value = serde_json::from_str(&run.request).unwrap_or(Value::Null);
    let mut out = Vec::new();
    let run_scenario = run
        .scenario
        .clone()
        .or_else(|| request["scenario"].as_str().map(str::to_string));
    if let (Some(a), Some(b)) = (meta["scenario"].as_str(), run_scenario.as_deref())
        && !a.trim().eq_ignore_ascii_case(b.trim())
    {
        out.push(format!(
            "the log is tagged with scenario `{a}` but the run is of scenario `{b}`"
        ));
    }
    if let (Some(a), Some(b)) = (robot_name(&meta["robot"]), robot_name(&request["robot"]))
        && !a.trim().eq_ignore_ascii_case(b.trim())
    {
        out.push(format!(
            "the log is tagged with robot `{a}` but the run's robot is `{b}`"
        ));
    }
    out
}

/// The options with `supply_v` filled in from the experiment or the run when absent.
fn resolve_options(given: Option<Value>, default_supply_v: f64) -> Result<ValidationOptions> {
    let mut value = given.unwrap_or_else(|| json!({}));
    let Some(object) = value.as_object_mut() else {
        return Err(ApiError::invalid("options", "must be an object"));
    };
    object
        .entry("supply_v")
        .or_insert_with(|| json!(default_supply_v));
    let options: ValidationOptions = serde_path_to_error::deserialize(value).map_err(|e| {
        let path = e.path().to_string();
        let path = if path == "." {
            "options".to_string()
        } else {
            format!("options.{path}")
        };
        ApiError::invalid(&path, e.inner().to_string())
    })?;
    // The same range as a run's supply (model/limits.rs, issue 30 item 3).
    let mut check = crate::model::error::Checker::default();
    crate::model::limits::check_request_number(
        "supply_v",
        "options.supply_v",
        options.supply_v,
        &mut check,
    );
    check.finish()?;
    Ok(options)
}

fn supply_of(json_text: &str) -> Option<f64> {
    let v: Value = serde_json::from_str(json_text).ok()?;
    v["supply_v"].as_f64().filter(|v| v.is_finite() && *v > 0.0)
}

/// Compare a finished run with a measured log.
#[utoipa::path(post, path = "/api/validations", tag = "validations", request_body = CreateValidation,
    responses(
        (status = 201, description = "`{id, run_id, experiment_id, architecture, lag_s, overlap_s, samples, lag_correlation, motors: [{motor, rmse_a, mae_a, pearson, bias_a, measured_mean_abs_a, simulated_mean_abs_a, current_error_pct, measured_power_w, simulated_power_w, power_error_pct}], total: {measured_mean_abs_a, simulated_mean_abs_a, current_error_pct, measured_power_w, simulated_power_w, power_error_pct, ...}, options, warnings}`", body = crate::schemas::ValidationSchema),
        (status = 404, description = "No such run (`details.path` = `run_id`) or experiment (`experiment_id`)", body = ErrorBody),
        (status = 409, description = "The run is not done", body = ErrorBody),
        (status = 422, body = ErrorBody)))]
pub async fn create_validation(
    State(state): State<AppState>,
    ApiJson(body): ApiJson<CreateValidation>,
) -> Result<Response> {
    let experiment = experiments::get(&state.db.reader, &body.experiment_id)
        .await?
        .ok_or_else(|| ApiError::NotFound {
            code: "not_found",
            message: format!("no experiment with id `{}`", body.experiment_id),
            details: json!({ "path": "experiment_id", "id": body.experiment_id }),
        })?;
    let sim = load_done_series(state.series_store(), &body.run_id, "run_id").await?;
    let run = runs::get(&state.db.reader, &body.run_id)
        .await?
        .ok_or_else(|| ApiError::NotFound {
            code: "not_found",
            message: format!("no run with id `{}`", body.run_id),
            details: json!({ "path": "run_id", "id": body.run_id }),
        })?;
    // The run is done (`load_done_series`): it has its result.
    let meta = run
        .meta()
        .map_err(|e| ApiError::Internal(anyhow::Error::new(e).context("a run's result")))?
        .ok_or_else(|| ApiError::Internal(anyhow::anyhow!("a done run without a result")))?;
    let architecture = meta.architecture.clone();
    let default_supply_v = supply_of(&experiment.meta).unwrap_or(meta.supply_v);
    let mut given = body.options.unwrap_or_else(|| json!({}));
    let motor_map = take_motor_map(&mut given)?;
    let options = resolve_options(Some(given), default_supply_v)?;
    let matching = Matching {
        motor_names: motor_names_of(run.summary.as_deref()),
        motor_map: motor_map.clone(),
    };
    let parse = experiment.parse.clone();
    let tags = tag_warnings(&experiment.meta, &run);
    let raw = experiments::load_raw(&state.db.reader, experiment.seq).await?;
    let mut result = state
        .queue
        .sims
        .run(move || -> Result<_> {
            let log = with_stored_roles(log_from_series(codec::decode(raw)?), &parse);
            let simulated = Simulated::of_series(&sim);
            Ok(validate_matched(&simulated, &log, &options, &matching)?)
        })
        .await
        .map_err(|e| ApiError::Internal(e.into()))??;
    result.warnings.extend(tags);
    let id = uuid::Uuid::now_v7().to_string();
    let mut view = serde_json::to_value(&result).map_err(|e| ApiError::Internal(e.into()))?;
    if let Some(map) = &motor_map {
        view["options"]["motor_map"] = json!(map);
    }
    if let Some(object) = view.as_object_mut() {
        object.insert("id".into(), json!(id));
        object.insert("run_id".into(), json!(body.run_id));
        object.insert("experiment_id".into(), json!(experiment.id));
        object.insert("architecture".into(), json!(architecture));
    }
    let text = serde_json::to_string(&view).map_err(|e| ApiError::Internal(e.into()))?;
    let stored = experiments::insert_validation(
        &state.db.writer,
        &NewValidation {
            id: &id,
            run_id: &body.run_id,
            experiment_seq: experiment.seq,
            architecture: &architecture,
            result: &text,
        },
    )
    .await?;
    if !stored {
        return Err(ApiError::NotFound {
            code: "not_found",
            message: format!(
                "the experiment `{}` was deleted during the validation",
                experiment.id
            ),
            details: json!({ "path": "experiment_id", "id": experiment.id }),
        });
    }
    let location = HeaderValue::from_str(&format!("/api/validations/{id}"))
        .map_err(|e| ApiError::Internal(e.into()))?;
    Ok((
        StatusCode::CREATED,
        [
            (header::LOCATION, location),
            (
                header::CONTENT_TYPE,
                HeaderValue::from_static("application/json"),
            ),
        ],
        text,
    )
        .into_response())
}

#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct ListValidationsParams {
    /// Page size, 1..=200 (default 50).
    pub limit: Option<i64>,
    /// `next_cursor` of the previous page.
    pub cursor: Option<String>,
}

/// A page of validations, newest first; each item is what `GET /api/validations/{id}` gives.
#[derive(Serialize, ToSchema)]
pub struct ValidationPage {
    #[schema(value_type = Vec<crate::schemas::ValidationSchema>)]
    pub items: Vec<Box<serde_json::value::RawValue>>,
    /// Pass as `cursor` for the next page; null on the last.
    pub next_cursor: Option<String>,
}

/// List the stored validations, newest first (to pick rows of the architectures report).
#[utoipa::path(get, path = "/api/validations", tag = "validations", params(ListValidationsParams),
    responses((status = 200, body = ValidationPage), (status = 400, description = "Bad parameter", body = ErrorBody)))]
pub async fn list_validations(
    State(state): State<AppState>,
    Params(params): Params<ListValidationsParams>,
) -> Result<axum::Json<ValidationPage>> {
    let limit = page_limit(params.limit, 50, 200)?;
    let before = seq_cursor(params.cursor.as_deref())?;
    let rows = experiments::list_validations(&state.db.reader, before, limit + 1).await?;
    let more = rows.len() as i64 > limit;
    let mut items = Vec::with_capacity(rows.len());
    let mut last = None;
    for (seq, result) in rows.into_iter().take(limit as usize) {
        let raw = serde_json::value::RawValue::from_string(result)
            .map_err(|e| ApiError::Internal(anyhow::Error::new(e).context("a validation")))?;
        items.push(raw);
        last = Some(seq);
    }
    let next_cursor = if more {
        last.map(|s| s.to_string())
    } else {
        None
    };
    Ok(axum::Json(ValidationPage { items, next_cursor }))
}

/// A stored validation, as `POST /api/validations` answered it.
#[utoipa::path(get, path = "/api/validations/{id}", tag = "validations",
    params(("id" = String, Path, description = "Validation id")),
    responses((status = 200, description = "The validation", body = crate::schemas::ValidationSchema),
              (status = 404, body = ErrorBody)))]
pub async fn get_validation(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Response> {
    let row = experiments::get_validation(&state.db.reader, &id)
        .await?
        .ok_or_else(|| ApiError::not_found("validation", &id))?;
    Ok(([(header::CONTENT_TYPE, "application/json")], row.result).into_response())
}

#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct ValidationSeriesParams {
    /// `json` (default) or `csv`.
    #[param(value_type = Option<String>)]
    pub format: Option<Format>,
    /// At most this many samples (at least the ends and every column's extremes), within
    /// the window when one is given.
    pub max_points: Option<usize>,
    /// Only samples at t ≥ `from_s`, s (a zoom window, as on a run's series).
    pub from_s: Option<f64>,
    /// Only samples at t ≤ `to_s`, s. With both, `from_s` must not exceed `to_s`: a rule
    /// between two parameters that OpenAPI cannot state (400 `bad_query` at `from_s`).
    pub to_s: Option<f64>,
}

/// The measured and simulated currents a validation compared, per motor and in total,
/// after its lag, offset removal and filter, on the measured time stamps of the overlap
/// (the simulation read at `t_s − lag_s`): each motor's RMSE, MAE, Pearson r and bias
/// follow from its two columns. Recomputed from the stored run and log.
#[utoipa::path(get, path = "/api/validations/{id}/series", tag = "validations",
    params(("id" = String, Path, description = "Validation id"), ValidationSeriesParams),
    responses(
        (status = 200, description = "JSON (`ValidationSeriesJson`) or CSV with a header row",
         content((ValidationSeriesJson = "application/json"), (String = "text/csv"))),
        (status = 400, body = ErrorBody),
        (status = 404, description = "No such validation, or its run was deleted (`details.path` = `run_id`)", body = ErrorBody)))]
pub async fn get_validation_series(
    State(state): State<AppState>,
    Path(id): Path<String>,
    Params(params): Params<ValidationSeriesParams>,
) -> Result<Response> {
    let query = SeriesQuery::new(params.format, params.max_points, params.from_s, params.to_s)?;
    let aligned = aligned_of(state.series_store(), &id).await?;
    answer(Source::Validation(aligned), query).await
}

#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct ArchitecturesParams {
    /// Validation ids, comma-separated; the first row is the baseline.
    pub validations: Option<String>,
}

/// Paper C Table 7.
#[derive(Serialize, ToSchema)]
pub struct ArchitecturesReport {
    /// One row per validation, in the order asked; each row's `reduction_*_pct` is against
    /// the first.
    #[schema(value_type = Vec<Object>)]
    pub rows: Vec<ArchitectureRow>,
    /// `{"measured", "simulated"}`: `(P_first − P_last)/P_first · 100`.
    #[schema(value_type = Object)]
    pub reduction_pct: Reduction,
    pub baseline_validation_id: String,
}

/// Total measured and simulated power per validation, deviation %, and the reduction
/// against the first row (paper C Table 7).
#[utoipa::path(get, path = "/api/reports/architectures", tag = "validations",
    params(ArchitecturesParams),
    responses((status = 200, body = ArchitecturesReport),
              (status = 400, description = "Fewer than two ids", body = ErrorBody),
              (status = 404, description = "An unknown validation (`details.id`)", body = ErrorBody)))]
pub async fn architectures_report(
    State(state): State<AppState>,
    Params(params): Params<ArchitecturesParams>,
) -> Result<axum::Json<ArchitecturesReport>> {
    let ids: Vec<String> = params
        .validations
        .unwrap_or_default()
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(str::to_string)
        .collect();
    if ids.len() < 2 {
        return Err(ApiError::bad_query(
            "validations",
            "give two or more validation ids: `?validations=ID,ID`",
        ));
    }
    if ids.len() > 100 {
        return Err(ApiError::bad_query(
            "validations",
            "at most 100 validations",
        ));
    }
    let mut rows = Vec::with_capacity(ids.len());
    for id in &ids {
        let row = experiments::get_validation(&state.db.reader, id)
            .await?
            .ok_or_else(|| ApiError::NotFound {
                code: "not_found",
                message: format!("no validation with id `{id}`"),
                details: json!({ "path": "validations", "id": id }),
            })?;
        let result: Value = serde_json::from_str(&row.result)
            .map_err(|e| ApiError::Internal(anyhow::Error::new(e).context("a validation")))?;
        let power = |key: &str| {
            result["total"][key].as_f64().ok_or_else(|| {
                ApiError::Internal(anyhow::anyhow!("validation {id} has no total.{key}"))
            })
        };
        rows.push((
            row.id.clone(),
            row.architecture.clone(),
            power("measured_power_w")?,
            power("simulated_power_w")?,
        ));
    }
    let (rows, reduction_pct) = architecture_table(&rows);
    Ok(axum::Json(ArchitecturesReport {
        rows,
        reduction_pct,
        baseline_validation_id: ids[0].clone(),
    }))
}
