//! A stored run or log read back: a run's series as the core's `Series` (404 unknown,
//! 409 not done), a log's channels as the parser's `ParsedLog`, and the stored names of
//! a log's kept columns.

use serde_json::json;

use super::SeriesStore;
use crate::analysis::csvlog::ParsedLog;
use crate::db::codec::{self, StoredSeries};
use crate::db::runs;
use crate::error::{ApiError, Result};
use crate::model::series::Series;
use crate::series::decoded::Source;
use crate::simulation::{self, SimRequest};

/// The stored name of a kept column: `col:` and its header.
pub const KEPT_PREFIX: &str = "col:";

/// Rebuilds a parsed log (SI units) from a stored experiment's channels.
pub fn log_from_series(stored: StoredSeries) -> ParsedLog {
    let mut log = ParsedLog::default();
    for (name, values) in stored.names.into_iter().zip(stored.columns) {
        match name.as_str() {
            "t_s" => log.time_s = values,
            "total_a" => log.total_a = Some(values),
            "voltage_v" => log.voltage_v = Some(values),
            other if other.starts_with(KEPT_PREFIX) => {
                log.extras
                    .push((other[KEPT_PREFIX.len()..].to_string(), values));
            }
            other => {
                if let Some(n) = other
                    .strip_prefix('M')
                    .and_then(|s| s.strip_suffix("_a"))
                    .and_then(|s| s.parse::<usize>().ok())
                {
                    log.motors.push((n, values));
                }
            }
        }
    }
    log
}

/// Rebuilds the core's `Series` from a stored run's channels (API.md column names).
fn series_from_columns(names: &[String], columns: Vec<Vec<f64>>) -> Series {
    let mut s = Series::default();
    let mut wheels: Vec<(usize, Vec<f64>)> = Vec::new();
    let mut currents: Vec<(usize, Vec<f64>)> = Vec::new();
    let mut duties: Vec<(usize, Vec<f64>)> = Vec::new();
    let mut reference = crate::model::series::Reference::default();
    for (name, col) in names.iter().zip(columns) {
        let index = |prefix: &str| {
            name.strip_prefix(prefix)
                .and_then(|n| n.parse::<usize>().ok())
        };
        match name.as_str() {
            "t_s" => s.t_s = col,
            "x_m" => s.x_m = col,
            "y_m" => s.y_m = col,
            "theta_rad" => s.theta_rad = col,
            "p_w" => s.power_w = col,
            "x_ref_m" => reference.x_ref_m = col,
            "y_ref_m" => reference.y_ref_m = col,
            "theta_ref_rad" => reference.theta_ref_rad = col,
            "u_v" => reference.u_v = col,
            _ => {
                if let Some(k) = index("w") {
                    wheels.push((k, col));
                } else if let Some(k) = index("i") {
                    currents.push((k, col));
                } else if let Some(k) = index("d") {
                    duties.push((k, col));
                }
            }
        }
    }
    // A dynamic run's reference columns and duties (a validation compares a total-only
    // log with its bus current Σ d_i·I_i, MODEL.md 5).
    if !duties.is_empty() {
        duties.sort_by_key(|d| d.0);
        reference.duty = duties.into_iter().map(|d| d.1).collect();
        s.reference = Some(reference);
    }
    wheels.sort_by_key(|w| w.0);
    currents.sort_by_key(|c| c.0);
    s.wheel_rad_s = wheels.into_iter().map(|w| w.1).collect();
    s.current_a = currents.into_iter().map(|c| c.1).collect();
    s
}

/// Loads the series of a finished run: 404 unknown, 409 not done.
pub async fn load_done_series(store: SeriesStore<'_>, run_id: &str, path: &str) -> Result<Series> {
    let row = runs::get(&store.db.reader, run_id)
        .await?
        .ok_or_else(|| ApiError::NotFound {
            code: "not_found",
            message: format!("no run with id `{run_id}`"),
            details: json!({ "path": path, "id": run_id }),
        })?;
    if row.status != "done" {
        return Err(ApiError::Conflict {
            code: "run_not_done",
            message: format!(
                "the run is {}; it has no series until it is done",
                row.status
            ),
            details: json!({ "path": path, "id": run_id, "status": row.status }),
        });
    }
    let key = format!("run:{run_id}");
    let source = run_source(store, row.seq, &key).await?;
    let kept = store.decoded.clone();
    let stored = store
        .sims
        .run(move || source.series(&kept, key, None))
        .await
        .map_err(|e| ApiError::Internal(e.into()))??;
    Ok(series_from_columns(&stored.names, stored.columns))
}

/// Where a done run's series comes from: kept decoded under `decoded_key`, else its
/// stored channels, or, for a sweep run that kept its summary only (`store_series:
/// false`), the series recomputed from its stored request on a simulation thread (exact:
/// a request always gives the same result; its positions rounded as `col-v2` stores
/// them, so that it answers what the same run with its series stored answers) and kept
/// decoded. The caller has checked the
/// run is done.
pub async fn run_source(store: SeriesStore<'_>, seq: i64, decoded_key: &str) -> Result<Source> {
    if let Some(shared) = store.decoded.get(decoded_key) {
        return Ok(Source::Shared(shared));
    }
    let Some((false, request)) = runs::series_source(&store.db.reader, seq).await? else {
        return Ok(Source::Raw(codec::load_raw(&store.db.reader, seq).await?));
    };
    let request: SimRequest =
        serde_json::from_str(&request).map_err(|e| ApiError::Internal(e.into()))?;
    // Served as a stored run's series would be: its positions rounded as stored.
    let computed = store
        .sims
        .run(move || simulation::simulate(&request).map(|c| codec::as_stored(c.series)))
        .await
        .map_err(|e| ApiError::Internal(e.into()))??;
    let shared = std::sync::Arc::new(computed);
    store.decoded.put(decoded_key.to_string(), shared.clone());
    Ok(Source::Shared(shared))
}
