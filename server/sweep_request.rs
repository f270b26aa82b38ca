//! A sweep request (`POST /api/sweeps`, `omnisim sweep`) resolved against its base and
//! checked: the base resolved as a run request is (`run_request::resolve`), then the
//! core's [`crate::sweep`] plan over it, run by run. Like `run_request`, below the routes.

use serde::Deserialize;
use serde_json::Value;
use utoipa::ToSchema;

use crate::error::{ApiError, Result};
use crate::model::limits::Label;
use crate::run_request::{self, CreateRun};
use crate::simulation::{Prepared, SimRequest};
use crate::sweep::{self, OrderedMap, RandomSpec, SweepError, Varied};

/// `POST /api/sweeps`.
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct CreateParamSweep {
    /// A run request, as `POST /api/runs` takes (`scenario`, or `robot` and `trajectory`,
    /// and overrides).
    #[schema(value_type = Object)]
    pub base: Value,
    /// Path → values: one run per combination (the cartesian product; the first path
    /// varies slowest). Paths go into the resolved request: `robot.mass_kg`,
    /// `robot.wheels[0].radius_m`, `supply_v`, `friction`, `model`, `sample_hz`, `mode`,
    /// `trajectory.…`, `dynamic.…`.
    #[schema(value_type = Option<Object>)]
    pub grid: Option<OrderedMap<Vec<Value>>>,
    /// Or `n` runs with values drawn uniformly from `ranges` (path → `[lo, hi]`).
    pub random: Option<RandomSpec>,
    /// Store each run's series (default false: summaries only; a run's series is
    /// recomputed on demand, which is exact: a request always gives the same result).
    pub store_series: Option<bool>,
    // Text here, parsed as a `Label` by `plan`: this body is read from its text to keep
    // the grid's order, and serde_json would add its line and column to the label's error.
    /// A label for the sweep and its runs (at most 200 characters).
    pub label: Option<String>,
}

impl CreateParamSweep {
    /// What the sweep varies, for the core.
    pub fn varied(&self) -> Varied<'_> {
        Varied {
            grid: self.grid.as_ref(),
            random: self.random.as_ref(),
        }
    }
}

impl From<SweepError> for ApiError {
    fn from(e: SweepError) -> ApiError {
        let mut details = serde_json::Map::new();
        details.insert("path".into(), Value::String(e.path.clone()));
        details.insert(
            "errors".into(),
            serde_json::json!([{ "path": e.path, "message": e.reason }]),
        );
        details.extend(e.details);
        ApiError::Invalid {
            code: e.code,
            message: e.message,
            details: Value::Object(details),
        }
    }
}

/// A sweep expanded and checked: its paths and one resolved request per run.
pub struct Expanded {
    pub paths: Vec<String>,
    /// Each run's values (in path order) and its resolved request.
    pub runs: Vec<(Vec<Value>, SimRequest)>,
    pub scenario: Option<String>,
    pub label: Option<String>,
    pub store_series: bool,
    /// The random sample's seed, when there is one.
    pub seed: Option<u64>,
    /// What the runs' series will take in the store, bytes, when they are stored
    /// (`store_series`; estimated before the sweep is accepted, charged to the quota).
    pub series_bytes: u64,
}

/// The base request, resolved (a scenario's documents and options, then the base's):
/// the documents the paths go into. 422 at `base.…` for a bad base.
pub fn resolve_base(base: &Value) -> Result<(CreateRun, SimRequest)> {
    let body: CreateRun = serde_path_to_error::deserialize(base.clone()).map_err(|e| {
        let path = e.path().to_string();
        let path = if path == "." {
            "base".to_string()
        } else {
            format!("base.{path}")
        };
        ApiError::invalid(&path, e.inner().to_string())
    })?;
    if body
        .trajectory
        .as_ref()
        .is_some_and(|t| t.get("from_experiment").is_some())
    {
        return Err(ApiError::invalid(
            "base.trajectory.from_experiment",
            "a sweep's base takes a trajectory document or a scenario, not a stored log's motion",
        ));
    }
    let request = run_request::resolve(&body).map_err(|e| match e {
        ApiError::Invalid { .. } => e.prefixed("base"),
        other => other,
    })?;
    Ok((body, request))
}

/// Expands a sweep into its runs and checks every one of them (CPU work: call it off
/// the async threads). A run that the core refuses is a 422 at the grid value (or the
/// random range) that made it invalid, or at `base.…` when the error is elsewhere, with
/// the run's index and values in `details`.
pub fn expand(body: &CreateParamSweep) -> Result<Expanded> {
    expand_until(body, &|| false, f64::INFINITY).map(|e| e.expect("an expansion nobody stops"))
}

/// [`expand`], checking `stop` between runs: None once it says to stop (the client went
/// away, or the job's time budget is spent); each run within `memory_limit_mb`
/// (`--job-memory-limit-mb`, 422 at `base.sample_hz` beyond).
pub fn expand_until(
    body: &CreateParamSweep,
    stop: &dyn Fn() -> bool,
    memory_limit_mb: f64,
) -> Result<Option<Expanded>> {
    let plan = plan(body)?;
    let mut runs = Vec::with_capacity(plan.len());
    let mut series_bytes = 0u64;
    for k in 0..plan.len() {
        if k % 256 == 0 && stop() {
            return Ok(None);
        }
        let (request, prepared) = plan.request(k)?;
        run_request::check_memory(&prepared, memory_limit_mb).map_err(|e| e.prefixed("base"))?;
        // The stored channels: the series' columns of f64, half the memory estimate (which
        // counts the series and its encoded copy).
        series_bytes = series_bytes.saturating_add(run_request::estimated_bytes(&prepared) / 2);
        runs.push((plan.runs.values(k).to_vec(), request));
    }
    let seed = plan.runs.seed;
    let paths = plan.runs.path_names();
    let Plan {
        scenario,
        label,
        store_series,
        ..
    } = plan;
    Ok(Some(Expanded {
        paths,
        runs,
        scenario,
        label,
        store_series,
        seed,
        series_bytes: if store_series { series_bytes } else { 0 },
    }))
}

/// A sweep's plan with what the service stores beside its runs.
pub struct Plan {
    /// The core's plan: the runs' values, each run's request built on demand.
    pub runs: sweep::Plan,
    pub scenario: Option<String>,
    pub label: Option<String>,
    pub store_series: bool,
}

impl Plan {
    /// How many runs.
    pub fn len(&self) -> usize {
        self.runs.len()
    }

    pub fn is_empty(&self) -> bool {
        self.runs.is_empty()
    }

    /// Run k's request, checked by the core.
    pub fn request(&self, k: usize) -> Result<(SimRequest, Prepared)> {
        Ok(self.runs.request(k)?)
    }

    /// Run k checked and prepared, as [`Plan::request`] (the same errors), without its
    /// whole request: what `omnisim sweep` runs.
    pub fn prepared(&self, k: usize) -> Result<Prepared> {
        Ok(self.runs.prepared(k)?)
    }
}

/// The sizes of a sweep checked without expanding it; its run count.
pub fn planned_runs(body: &CreateParamSweep) -> Result<usize> {
    Ok(sweep::planned_runs(body.varied())?)
}

/// A sweep's plan: its base resolved and its runs' values, none of them built yet (see
/// [`expand`] for the checks and errors).
pub fn plan(body: &CreateParamSweep) -> Result<Plan> {
    sweep::planned_runs(body.varied())?;
    let label = body.label.clone().map(Label::parse).transpose();
    let label = label.map_err(|m| ApiError::invalid("label", m))?;
    let (base, resolved) = resolve_base(&body.base)?;
    let template = serde_json::to_value(&resolved).map_err(|e| ApiError::Internal(e.into()))?;
    Ok(Plan {
        runs: sweep::plan(body.varied(), template)?,
        scenario: base.scenario,
        label: label.or(base.label).map(String::from),
        store_series: body.store_series.unwrap_or(false),
    })
}
