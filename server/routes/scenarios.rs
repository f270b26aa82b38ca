//! `/api/scenarios`: the bundled scenario files of `scenarios/`.

use axum::Json;
use axum::extract::Path;
use serde::Serialize;
use serde_json::Value;
use utoipa::ToSchema;

use crate::error::{ErrorBody, Result};
use crate::scenarios;

#[derive(Serialize, ToSchema)]
pub struct ScenarioItem {
    pub name: String,
    pub title: String,
    #[schema(value_type = Object)]
    pub robot: Value,
    #[schema(value_type = Object)]
    pub trajectory: Value,
    /// Which paper, table or figure it reproduces.
    pub source: String,
}

/// The bundled scenarios.
#[utoipa::path(get, path = "/api/scenarios", tag = "scenarios", responses((status = 200, body = Vec<ScenarioItem>)))]
pub async fn list_scenarios() -> Json<Vec<ScenarioItem>> {
    Json(
        scenarios::all()
            .into_iter()
            .map(|s| ScenarioItem {
                name: s.name,
                title: s.title,
                robot: s.robot,
                trajectory: s.trajectory,
                source: s.source,
            })
            .collect(),
    )
}

/// One scenario file: robot and trajectory documents, options, assumptions, notes.
#[utoipa::path(get, path = "/api/scenarios/{name}", tag = "scenarios",
    params(("name" = String, Path, description = "Scenario name")),
    responses((status = 200, description = "The scenario file", body = Object),
              (status = 404, description = "Unknown scenario", body = ErrorBody)))]
pub async fn get_scenario(Path(name): Path<String>) -> Result<Json<Value>> {
    let scenario = super::common::find_scenario(&name, "name")?;
    Ok(Json(
        serde_json::to_value(scenario).map_err(|e| crate::error::ApiError::Internal(e.into()))?,
    ))
}
