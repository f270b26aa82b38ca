//! OpenAPI descriptions of the core's documents, which know nothing of utoipa: the
//! SUMMARY of API.md and the override enums. Used only in `#[schema(value_type = ...)]`.

#![allow(dead_code)]

use utoipa::ToSchema;

#[derive(ToSchema)]
#[schema(as = Summary)]
/// API.md's SUMMARY of a finished run.
pub struct SummarySchema {
    duration_s: f64,
    distance_m: f64,
    motors: Vec<MotorSummarySchema>,
    total: TotalSummarySchema,
    cost: CostSchema,
    tracking: Option<TrackingSchema>,
}

#[derive(ToSchema)]
#[schema(as = MotorSummary)]
pub struct MotorSummarySchema {
    /// `M1`, `M2`, ... by position.
    motor: String,
    /// The motor's name: its group's (`left`, MODEL.md 1), or `M1`, ... without groups.
    name: String,
    mean_abs_current_a: f64,
    rms_current_a: f64,
    peak_current_a: f64,
    charge_as: f64,
    revolutions: f64,
    /// supply_v · mean|I|, W.
    mean_power_w: f64,
    energy_j: f64,
}

#[derive(ToSchema)]
#[schema(as = TotalSummary)]
pub struct TotalSummarySchema {
    mean_abs_current_a: f64,
    /// U · Σ mean|I|, W (MODEL.md 4, both models).
    mean_power_w: f64,
    /// U · max Σ|I|, W.
    peak_power_w: f64,
    /// ∫ U Σ|I| dt, J (MODEL.md 4, both models; a dynamic run's signed bus energy is
    /// `supply.bus_energy_j`).
    energy_j: f64,
    charge_as: f64,
}

#[derive(ToSchema)]
#[schema(as = Cost)]
pub struct CostSchema {
    value: f64,
    #[schema(value_type = Object)]
    weights: serde_json::Value,
}

#[derive(ToSchema)]
#[schema(as = Tracking)]
pub struct TrackingSchema {
    rms_error_m: f64,
    max_error_m: f64,
    final_error_m: f64,
    max_heading_error_rad: f64,
}

/// Which model computes the currents (`quasi-static`, the CLI's spelling, is accepted for
/// `quasi_static`).
#[derive(ToSchema)]
#[schema(as = ModelKind, rename_all = "snake_case")]
pub enum ModelKindSchema {
    QuasiStatic,
    Dynamic,
}

/// Which friction law a run uses.
#[derive(ToSchema)]
#[schema(as = FrictionModel, rename_all = "snake_case")]
pub enum FrictionSchema {
    Seed,
    Contact,
}

/// Holonomic (`omni`) or turn-then-drive (`differential`).
#[derive(ToSchema)]
#[schema(as = DrivingMode, rename_all = "snake_case")]
pub enum DrivingModeSchema {
    Omni,
    Differential,
}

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
