//! A stored validation's two sides again (MODEL.md 7): the run's simulated currents and
//! the log's measured ones, aligned with the options the validation stored. The
//! validation series route and the validation figures both draw from [`aligned_of`].

use std::collections::BTreeMap;

use serde_json::Value;

use super::SeriesStore;
use crate::analysis::validation::{
    AlignedSeries, Matching, Simulated, ValidationOptions, aligned_series_matched,
};
use crate::db::experiments;
use crate::db::{codec, runs};
use crate::error::{ApiError, Result};
use crate::series::logs::with_stored_roles;
use crate::series::stored::{load_done_series, log_from_series};

pub type MotorMap = BTreeMap<String, Vec<String>>;

/// `options.motor_map` taken out of the options: channel → a motor name or a list of them.
pub fn take_motor_map(value: &mut Value) -> Result<Option<MotorMap>> {
    let Some(object) = value.as_object_mut() else {
        return Ok(None);
    };
    let Some(map) = object.remove("motor_map") else {
        return Ok(None);
    };
    if map.is_null() {
        return Ok(None);
    }
    let Some(entries) = map.as_object() else {
        return Err(ApiError::invalid(
            "options.motor_map",
            "must be an object: log channel → a motor name or a list of motor names",
        ));
    };
    let mut out = MotorMap::new();
    for (channel, target) in entries {
        let path = format!("options.motor_map.{channel}");
        let names: Vec<String> = match target {
            Value::String(s) => vec![s.clone()],
            Value::Array(items) => items
                .iter()
                .map(|v| {
                    v.as_str()
                        .map(str::to_string)
                        .ok_or_else(|| ApiError::invalid(&path, "motor names are strings"))
                })
                .collect::<Result<_>>()?,
            _ => {
                return Err(ApiError::invalid(
                    &path,
                    "must be a motor name or a list of motor names",
                ));
            }
        };
        out.insert(channel.clone(), names);
    }
    Ok(Some(out))
}

/// The run's motor names from its SUMMARY (`motors[k].name`, else `M{k+1}`).
pub fn motor_names_of(summary: Option<&str>) -> Vec<String> {
    let v: Value = summary
        .and_then(|s| serde_json::from_str(s).ok())
        .unwrap_or(Value::Null);
    v["motors"]
        .as_array()
        .map(|motors| {
            motors
                .iter()
                .enumerate()
                .map(|(k, m)| {
                    m["name"]
                        .as_str()
                        .map(str::to_string)
                        .unwrap_or_else(|| format!("M{}", k + 1))
                })
                .collect()
        })
        .unwrap_or_default()
}

/// The columns of an aligned series, in answer order.
fn aligned_columns(aligned: AlignedSeries) -> (Vec<String>, Vec<Vec<f64>>) {
    let mut names = vec!["t_s".to_string()];
    let mut columns = vec![aligned.t_s];
    for m in aligned.motors {
        names.push(format!("{}_measured_a", m.motor));
        columns.push(m.measured_a);
        names.push(format!("{}_simulated_a", m.motor));
        columns.push(m.simulated_a);
    }
    names.push("total_measured_a".into());
    columns.push(aligned.total_measured_a);
    names.push("total_simulated_a".into());
    columns.push(aligned.total_simulated_a);
    (names, columns)
}

/// A validation's two sides as columns (`t_s, M1_measured_a, M1_simulated_a, ...,
/// total_measured_a, total_simulated_a`), recomputed from the stored run and log.
pub struct Aligned {
    pub validation_id: String,
    pub lag_s: f64,
    pub names: Vec<String>,
    pub columns: Vec<Vec<f64>>,
}

/// Loads a validation's run and log and aligns them again with the stored options, on the
/// simulation threads: 404 for an unknown validation, or when its run was deleted.
pub async fn aligned_of(store: SeriesStore<'_>, id: &str) -> Result<Aligned> {
    let row = experiments::get_validation(&store.db.reader, id)
        .await?
        .ok_or_else(|| ApiError::not_found("validation", id))?;
    let stored: Value = serde_json::from_str(&row.result)
        .map_err(|e| ApiError::Internal(anyhow::Error::new(e).context("a validation")))?;
    let mut stored_options = stored["options"].clone();
    let motor_map = take_motor_map(&mut stored_options)?;
    let options: ValidationOptions = serde_json::from_value(stored_options)
        .map_err(|e| ApiError::Internal(anyhow::Error::new(e).context("a validation's options")))?;
    let experiment = experiments::get(&store.db.reader, &row.experiment_id)
        .await?
        .ok_or_else(|| ApiError::not_found("validation", id))?;
    let sim = load_done_series(store, &row.run_id, "run_id").await?;
    let run = runs::get(&store.db.reader, &row.run_id).await?;
    let matching = Matching {
        motor_names: motor_names_of(run.as_ref().and_then(|r| r.summary.as_deref())),
        motor_map,
    };
    let parse = experiment.parse.clone();
    let raw = experiments::load_raw(&store.db.reader, experiment.seq).await?;
    store
        .sims
        .run(move || -> Result<Aligned> {
            let log = with_stored_roles(log_from_series(codec::decode(raw)?), &parse);
            let simulated = Simulated::of_series(&sim);
            let aligned = aligned_series_matched(&simulated, &log, &options, &matching)?;
            let lag_s = aligned.lag_s;
            let (names, columns) = aligned_columns(aligned);
            Ok(Aligned {
                validation_id: row.id,
                lag_s,
                names,
                columns,
            })
        })
        .await
        .map_err(|e| ApiError::Internal(e.into()))?
}
