//! Figures for papers (`server/plot`) of runs, comparisons and experiments, as SVG or PNG;
//! and what the series routes share with them: a time window (`from_s`, `to_s`) and query
//! parsing that names the bad parameter.
//!
//! A done run's series never changes and ids are never reused, so a rendered figure is
//! cached by id and parameters (after the run is looked up, so a deleted run is a 404).

use std::collections::HashMap;
use std::future::Future;

use axum::extract::{Path, RawQuery, State};
use axum::http::{HeaderValue, header};
use axum::response::{IntoResponse, Response};
use bytes::Bytes;
use serde::Deserialize;
use serde_json::json;
use utoipa::IntoParams;

use super::common::parse_query;
use crate::db::codec::{self, StoredSeries};
use crate::db::runs::RunMeta;
use crate::db::{comparisons, experiments, runs};
use crate::error::{ApiError, ErrorBody, Result};
use crate::plot::{self, Figure, Format, Line, Panel, PanelFigure, Size};
use crate::series::decoded::Source;
use crate::series::energy::with_energy;
use crate::series::stored::run_source;
use crate::series::window::Window;
use crate::simulation::ModelKind;
use crate::state::AppState;

/// The figures of a run.
const RUN_FIGURES: [&str; 6] = [
    "path",
    "currents",
    "power",
    "energy",
    "wheel_speeds",
    "torques",
];
/// The figures of a comparison.
const COMPARISON_FIGURES: [&str; 4] = ["power", "currents", "energy", "path"];
/// The figures of an experiment.
const EXPERIMENT_FIGURES: [&str; 1] = ["currents"];
/// Figures of a validation: measured against simulated current per motor (paper C
/// Figures 12 and 17), and the total.
const VALIDATION_FIGURES: [&str; 2] = ["currents", "total"];

#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct FigureParams {
    /// `svg` (default) or `png`.
    pub format: Option<String>,
    /// `1` (or `true`): send `Content-Disposition: attachment; filename="…"`.
    pub download: Option<String>,
    /// Width, px (logical px for SVG), 200..=4000; default 800 (SVG) or 1600 (PNG).
    pub width_px: Option<i64>,
    /// Height, px, 150..=4000; default 500 (SVG) or 1000 (PNG).
    pub height_px: Option<i64>,
    /// Only samples at t ≥ `from_s`, s (cumulative energy still counts from t = 0).
    pub from_s: Option<f64>,
    /// Only samples at t ≤ `to_s`, s. With both, `from_s` must not exceed `to_s`: a rule
    /// between two parameters that OpenAPI cannot state (400 `bad_query` at `from_s`).
    pub to_s: Option<f64>,
}

/// Format, size and download choice of a figure request.
struct Request {
    format: Format,
    size: Size,
    download: bool,
    window: Option<Window>,
}

impl Request {
    fn from_query(query: Option<&str>) -> Result<Request> {
        let p: FigureParams = parse_query(query)?;
        let format = match p.format.as_deref() {
            None => Format::Svg,
            Some(f) => Format::parse(f)
                .ok_or_else(|| ApiError::bad_query("format", "format must be `svg` or `png`"))?,
        };
        let download = match p.download.as_deref() {
            None | Some("0") | Some("false") => false,
            Some("1") | Some("true") => true,
            Some(_) => {
                return Err(ApiError::bad_query(
                    "download",
                    "download must be `1`, `true`, `0` or `false`",
                ));
            }
        };
        let default = format.default_size();
        let side = |name: &str, value: Option<i64>, min: u32, default: u32| match value {
            None => Ok(default),
            Some(v) if (i64::from(min)..=i64::from(plot::MAX_SIDE_PX)).contains(&v) => Ok(v as u32),
            Some(v) => Err(ApiError::invalid(
                name,
                format!(
                    "must be between {min} and {} px, got {v}",
                    plot::MAX_SIDE_PX
                ),
            )),
        };
        let size = Size {
            width_px: side("width_px", p.width_px, plot::MIN_WIDTH_PX, default.width_px)?,
            height_px: side(
                "height_px",
                p.height_px,
                plot::MIN_HEIGHT_PX,
                default.height_px,
            )?,
        };
        Ok(Request {
            format,
            size,
            download,
            window: Window::from_query(p.from_s, p.to_s)?,
        })
    }

    fn cache_key(&self, what: &str, id: &str, name: &str) -> String {
        format!(
            "{what}:{id}:{name}:{}:{}x{}:{:?}",
            self.format.extension(),
            self.size.width_px,
            self.size.height_px,
            self.window.map(|w| (w.from_s, w.to_s)),
        )
    }

    fn answer(&self, body: Bytes, filename_stem: &str) -> Response {
        let mut response =
            ([(header::CONTENT_TYPE, self.format.content_type())], body).into_response();
        if self.download {
            let disposition = format!(
                "attachment; filename=\"{filename_stem}.{}\"",
                self.format.extension()
            );
            if let Ok(v) = HeaderValue::from_str(&disposition) {
                response
                    .headers_mut()
                    .insert(header::CONTENT_DISPOSITION, v);
            }
        }
        response
    }
}

fn check_name(name: &str, known: &[&str], what: &str) -> Result<()> {
    if known.contains(&name) {
        return Ok(());
    }
    Err(ApiError::NotFound {
        code: "unknown_figure",
        message: format!(
            "no {what} figure named `{name}`; the figures are {}",
            known.join(", ")
        ),
        details: json!({ "path": "name", "name": name, "known": known }),
    })
}

/// Renders on a blocking thread (a PNG at publication size is CPU work).
/// The figure under `key` from the cache, or rendered by `render` and kept.
async fn cached(
    state: &AppState,
    key: String,
    render: impl Future<Output = Result<Bytes>>,
) -> Result<Bytes> {
    if let Some(body) = state.figures.get(&key) {
        return Ok(body);
    }
    let body = render.await?;
    state.figures.put(key, body.clone());
    Ok(body)
}

async fn render_blocking(job: impl FnOnce() -> Result<Vec<u8>> + Send + 'static) -> Result<Bytes> {
    let body = tokio::task::spawn_blocking(job)
        .await
        .map_err(|e| ApiError::Internal(e.into()))??;
    Ok(Bytes::from(body))
}

fn plot_error(e: plot::PlotError) -> ApiError {
    ApiError::Internal(e.into())
}

/// What the figure routes differ in beside their data: what a figure is of (`run`:
/// the cache key's and the file name's prefix, the 404's wording), its figure names, and
/// whether a rendered figure is cached.
struct Kind {
    what: &'static str,
    names: &'static [&'static str],
    cached: bool,
}

/// What a figure is drawn with beside its data: its name and the request's format, size
/// and window.
struct Drawing {
    name: String,
    format: Format,
    size: Size,
    window: Option<Window>,
}

/// The one skeleton of the figure routes: the query and the figure's name checked, then
/// `find` (the lookup and status: 404, 409), then, unless cached, `load` (what the figure
/// draws, read from the store) and `draw` on a blocking thread (a PNG at publication
/// size is CPU work); answered as SVG or PNG, as an attachment with `download`.
#[allow(clippy::too_many_arguments)]
async fn figure<Found, Loaded, LoadFut>(
    state: &AppState,
    kind: Kind,
    id: &str,
    name: &str,
    query: Option<&str>,
    find: impl Future<Output = Result<Found>>,
    load: impl FnOnce(Found) -> LoadFut,
    draw: fn(Loaded, &Drawing) -> Result<Vec<u8>>,
) -> Result<Response>
where
    LoadFut: Future<Output = Result<Loaded>>,
    Loaded: Send + 'static,
{
    let request = Request::from_query(query)?;
    check_name(name, kind.names, kind.what)?;
    let found = find.await?;
    let drawing = Drawing {
        name: name.to_string(),
        format: request.format,
        size: request.size,
        window: request.window,
    };
    let render = async {
        let loaded = load(found).await?;
        render_blocking(move || draw(loaded, &drawing)).await
    };
    let body = if kind.cached {
        cached(state, request.cache_key(kind.what, id, name), render).await?
    } else {
        render.await?
    };
    Ok(request.answer(body, &format!("{}-{id}-{name}", kind.what)))
}

/// A figure of a finished run.
#[utoipa::path(get, path = "/api/runs/{id}/figures/{name}", tag = "figures",
    params(("id" = String, Path, description = "Run id"),
           ("name" = String, Path, description = "`path`, `currents`, `power`, `energy`, `wheel_speeds` or `torques`"),
           FigureParams),
    responses(
        (status = 200, description = "The figure: SVG (`image/svg+xml`) or PNG (`image/png`)",
         content((String = "image/svg+xml"), (String = "image/png"))),
        (status = 400, description = "Bad query parameter; details.path names it", body = ErrorBody),
        (status = 404, description = "Unknown run, or unknown figure (details.known lists them)", body = ErrorBody),
        (status = 409, description = "The run is not done", body = ErrorBody),
        (status = 422, description = "width_px or height_px out of bounds", body = ErrorBody)))]
pub async fn get_run_figure(
    State(state): State<AppState>,
    Path((id, name)): Path<(String, String)>,
    RawQuery(query): RawQuery,
) -> Result<Response> {
    let kind = Kind {
        what: "run",
        names: &RUN_FIGURES,
        cached: true,
    };
    let find = async {
        let run = runs::get(&state.db.reader, &id)
            .await?
            .ok_or_else(|| ApiError::not_found("run", &id))?;
        if run.status != "done" {
            return Err(ApiError::Conflict {
                code: "run_not_done",
                message: format!(
                    "the run is {}; its figures exist once it is done",
                    run.status
                ),
                details: json!({ "id": id, "status": run.status }),
            });
        }
        Ok(run)
    };
    let state_ref = &state;
    let load = |run: runs::RunRow| async move {
        let source = run_source(
            state_ref.series_store(),
            run.seq,
            &format!("run:{}", run.id),
        )
        .await?;
        let meta = run
            .meta()
            .map_err(|e| ApiError::Internal(anyhow::Error::new(e).context("a run's result")))?
            .ok_or_else(|| ApiError::Internal(anyhow::anyhow!("a done run without a result")))?;
        Ok((source, run_title(&run, &meta), motor_names(&meta)))
    };
    let q = query.as_deref();
    figure(
        &state,
        kind,
        &id,
        &name,
        q,
        find,
        load,
        |(source, title, names), d| {
            // Stored channels: decode only those the figure draws.
            let stored = match source {
                Source::Raw(raw) => codec::decode(only_columns(raw, &d.name))?,
                Source::Shared(whole) => std::sync::Arc::unwrap_or_clone(whole),
            };
            let stored = Window::within(d.window, with_energy(stored));
            run_figure(&d.name, &title, &names, &stored, d.format, d.size).map_err(plot_error)
        },
    )
    .await
}

/// The run's motor names in order (MODEL.md 1 groups, `result.motors`); empty for runs
/// stored before they were recorded.
fn motor_names(meta: &RunMeta) -> Vec<String> {
    meta.motors.iter().map(|g| g.name.clone()).collect()
}

/// Motor m's label (from 1): `left (M1)` for a named group, else `M1`.
fn motor_label(names: &[String], m: u32) -> String {
    let pos = format!("M{m}");
    match names.get((m as usize).wrapping_sub(1)) {
        Some(name) if !name.is_empty() && *name != pos => format!("{name} ({pos})"),
        _ => pos,
    }
}

fn run_title(run: &runs::RunRow, meta: &RunMeta) -> String {
    let base = run
        .label
        .clone()
        .or_else(|| run.scenario.clone())
        .unwrap_or_else(|| format!("run {}", &run.id[..run.id.len().min(8)]));
    let model = match meta.model {
        ModelKind::QuasiStatic => "quasi-static",
        ModelKind::Dynamic => "dynamic",
    };
    format!("{base} ({model})")
}

/// The column `name`, or an empty one.
fn column<'a>(stored: &'a StoredSeries, name: &str) -> &'a [f64] {
    stored
        .names
        .iter()
        .position(|n| n == name)
        .map_or(&[], |k| stored.columns[k].as_slice())
}

/// `prefix1, prefix2, …` in column order (`i1`, `tau1`, `M1_a` with suffix `_a`): (motor
/// number, values).
fn numbered<'a>(stored: &'a StoredSeries, prefix: &str, suffix: &str) -> Vec<(u32, &'a [f64])> {
    stored
        .names
        .iter()
        .zip(&stored.columns)
        .filter_map(|(n, col)| {
            let digits = n.strip_prefix(prefix)?.strip_suffix(suffix)?;
            let motor = digits.parse::<u32>().ok()?;
            digits
                .bytes()
                .all(|b| b.is_ascii_digit())
                .then_some((motor, col.as_slice()))
        })
        .collect()
}

/// The stored channels a figure draws (decoding all 17 of a 600 000-sample run would take
/// most of the time a figure takes).
fn only_columns(
    mut raw: Vec<(String, String, i64, Vec<u8>)>,
    figure: &str,
) -> Vec<(String, String, i64, Vec<u8>)> {
    let numbered = |name: &str, prefix: &str| {
        name.strip_prefix(prefix)
            .is_some_and(|d| !d.is_empty() && d.bytes().all(|b| b.is_ascii_digit()))
    };
    raw.retain(|(name, ..)| {
        let name = name.as_str();
        name == "t_s"
            || match figure {
                "path" => ["x_m", "y_m", "x_ref_m", "y_ref_m"].contains(&name),
                "currents" => numbered(name, "i"),
                "power" | "energy" => name == "p_w",
                "wheel_speeds" => numbered(name, "w"),
                "torques" => numbered(name, "tau"),
                _ => true,
            }
    });
    raw
}

const TIME: &str = "time [s]";

fn line(label: impl Into<String>, xs: &[f64], ys: &[f64]) -> Line {
    Line {
        label: label.into(),
        xs: xs.to_vec(),
        ys: ys.to_vec(),
    }
}

fn run_figure(
    name: &str,
    title: &str,
    names: &[String],
    stored: &StoredSeries,
    format: Format,
    size: Size,
) -> std::result::Result<Vec<u8>, plot::PlotError> {
    let t = column(stored, "t_s");
    // Currents and torques are per motor (named by group), wheel speeds per wheel: with
    // one motor per wheel, wheel m is motor m.
    let lines_of = |prefix: &str| -> Vec<Line> {
        let columns = numbered(stored, prefix, "");
        let per_wheel = prefix == "w" && !names.is_empty() && names.len() != columns.len();
        columns
            .into_iter()
            .map(|(m, ys)| {
                let label = if per_wheel {
                    format!("wheel {m}")
                } else {
                    motor_label(names, m)
                };
                line(label, t, ys)
            })
            .collect()
    };
    let time_figure = |what: &str, y_label: &str, lines: Vec<Line>| {
        let fig = Figure {
            title: format!("{title}: {what}"),
            x_label: TIME.into(),
            y_label: y_label.into(),
            lines,
        };
        plot::time_figure(&fig, format, size)
    };
    match name {
        "path" => {
            let (x, y) = (column(stored, "x_m"), column(stored, "y_m"));
            let lines = if stored.names.iter().any(|n| n == "x_ref_m") {
                vec![
                    line(
                        "reference",
                        column(stored, "x_ref_m"),
                        column(stored, "y_ref_m"),
                    ),
                    line("actual", x, y),
                ]
            } else {
                vec![line("path (quasi-static: actual = reference)", x, y)]
            };
            let fig = Figure {
                title: format!("{title}: path"),
                x_label: "x [m]".into(),
                y_label: "y [m]".into(),
                lines,
            };
            plot::xy_figure(&fig, format, size)
        }
        "currents" => {
            let fig = PanelFigure {
                title: format!("{title}: motor currents"),
                x_label: TIME.into(),
                y_label: "current [A]".into(),
                panels: numbered(stored, "i", "")
                    .into_iter()
                    .map(|(m, ys)| Panel {
                        title: motor_label(names, m),
                        lines: vec![line(format!("{} simulated", motor_label(names, m)), t, ys)],
                    })
                    .collect(),
            };
            plot::panel_figure(&fig, format, size)
        }
        "power" => time_figure(
            "total input power",
            "power [W]",
            vec![line("total input power p", t, column(stored, "p_w"))],
        ),
        "energy" => time_figure(
            "energy drawn",
            "energy [J]",
            vec![line("cumulative energy ∫p dt", t, column(stored, "e_j"))],
        ),
        "wheel_speeds" => time_figure("wheel speeds", "wheel speed [rad/s]", lines_of("w")),
        _ => time_figure("motor torques", "torque [N·m]", lines_of("tau")),
    }
}

/// A figure of a comparison's finished runs, overlaid.
#[utoipa::path(get, path = "/api/comparisons/{id}/figures/{name}", tag = "figures",
    params(("id" = String, Path, description = "Comparison id"),
           ("name" = String, Path, description = "`power`, `currents` (Σ|i| of the motors), `energy` or `path`"),
           FigureParams),
    responses(
        (status = 200, description = "The figure: SVG or PNG, one line per run (legend: robot, architecture, mode)",
         content((String = "image/svg+xml"), (String = "image/png"))),
        (status = 400, body = ErrorBody),
        (status = 404, description = "Unknown comparison or figure", body = ErrorBody),
        (status = 409, description = "A run is still queued or running, or none is done", body = ErrorBody),
        (status = 422, description = "width_px or height_px out of bounds", body = ErrorBody)))]
pub async fn get_comparison_figure(
    State(state): State<AppState>,
    Path((id, name)): Path<(String, String)>,
    RawQuery(query): RawQuery,
) -> Result<Response> {
    let kind = Kind {
        what: "comparison",
        names: &COMPARISON_FIGURES,
        cached: true,
    };
    let find = async {
        comparisons::get(&state.db.reader, &id)
            .await?
            .ok_or_else(|| ApiError::not_found("comparison", &id))?;
        let refs = comparisons::rows(&state.db.reader, &id).await?;
        let runs: HashMap<String, runs::RunRow> = runs::by_comparison(&state.db.reader, &id)
            .await?
            .into_iter()
            .map(|r| (r.id.clone(), r))
            .collect();
        let status =
            |r: &comparisons::RowRef| runs.get(&r.run_id).map_or("cancelled", |r| &r.status);
        let done: Vec<(String, i64)> = refs
            .iter()
            .filter(|r| status(r) == "done")
            .map(|r| {
                let label = format!("{} ({}, {})", r.robot, r.architecture, r.mode);
                (label, runs[&r.run_id].seq)
            })
            .collect();
        if refs
            .iter()
            .any(|r| matches!(status(r), "queued" | "running"))
            || done.is_empty()
        {
            let statuses: HashMap<&str, &str> = refs
                .iter()
                .map(|r| (r.run_id.as_str(), status(r)))
                .collect();
            return Err(ApiError::Conflict {
                code: "comparison_not_done",
                message:
                    "the comparison's figures exist once its runs are finished and one is done"
                        .into(),
                details: json!({ "id": id, "runs": statuses }),
            });
        }
        Ok(done)
    };
    let reader = &state.db.reader;
    let load = |done: Vec<(String, i64)>| async move {
        let mut loaded = Vec::with_capacity(done.len());
        for (label, seq) in done {
            loaded.push((label, codec::load_raw(reader, seq).await?));
        }
        Ok(loaded)
    };
    let q = query.as_deref();
    figure(&state, kind, &id, &name, q, find, load, |loaded, d| {
        let mut decoded = Vec::with_capacity(loaded.len());
        for (label, raw) in loaded {
            let raw = only_columns(raw, &d.name);
            let stored = with_energy(codec::decode(raw)?);
            decoded.push((label, Window::within(d.window, stored)));
        }
        comparison_figure(&d.name, &decoded, d.format, d.size).map_err(plot_error)
    })
    .await
}

fn comparison_figure(
    name: &str,
    runs: &[(String, StoredSeries)],
    format: Format,
    size: Size,
) -> std::result::Result<Vec<u8>, plot::PlotError> {
    let per_run = |f: &dyn Fn(&StoredSeries) -> Line| -> Vec<Line> {
        runs.iter()
            .map(|(label, s)| Line {
                label: label.clone(),
                ..f(s)
            })
            .collect()
    };
    let over_time = |what: &str, y_label: &str, lines: Vec<Line>| {
        let fig = Figure {
            title: format!("comparison: {what}"),
            x_label: TIME.into(),
            y_label: y_label.into(),
            lines,
        };
        plot::time_figure(&fig, format, size)
    };
    match name {
        "path" => {
            let fig = Figure {
                title: "comparison: path".into(),
                x_label: "x [m]".into(),
                y_label: "y [m]".into(),
                lines: per_run(&|s| line("", column(s, "x_m"), column(s, "y_m"))),
            };
            plot::xy_figure(&fig, format, size)
        }
        "currents" => over_time(
            "total motor current Σ|i|",
            "total |current| [A]",
            per_run(&|s| {
                let t = column(s, "t_s");
                let mut sum = vec![0.0; t.len()];
                for (_, i) in numbered(s, "i", "") {
                    for (acc, v) in sum.iter_mut().zip(i) {
                        *acc += v.abs();
                    }
                }
                Line {
                    label: String::new(),
                    xs: t.to_vec(),
                    ys: sum,
                }
            }),
        ),
        "energy" => over_time(
            "energy drawn",
            "energy [J]",
            per_run(&|s| line("", column(s, "t_s"), column(s, "e_j"))),
        ),
        _ => over_time(
            "total input power",
            "power [W]",
            per_run(&|s| line("", column(s, "t_s"), column(s, "p_w"))),
        ),
    }
}

/// A figure of a measured log: one panel per motor current channel.
#[utoipa::path(get, path = "/api/experiments/{id}/figures/{name}", tag = "figures",
    params(("id" = String, Path, description = "Experiment id"),
           ("name" = String, Path, description = "`currents`"),
           FigureParams),
    responses(
        (status = 200, description = "The figure: SVG or PNG",
         content((String = "image/svg+xml"), (String = "image/png"))),
        (status = 400, body = ErrorBody),
        (status = 404, description = "Unknown experiment or figure", body = ErrorBody),
        (status = 422, description = "width_px or height_px out of bounds", body = ErrorBody)))]
pub async fn get_experiment_figure(
    State(state): State<AppState>,
    Path((id, name)): Path<(String, String)>,
    RawQuery(query): RawQuery,
) -> Result<Response> {
    let kind = Kind {
        what: "experiment",
        names: &EXPERIMENT_FIGURES,
        cached: true,
    };
    let find = async {
        experiments::get(&state.db.reader, &id)
            .await?
            .ok_or_else(|| ApiError::not_found("experiment", &id))
    };
    let reader = &state.db.reader;
    let load = |row: experiments::ExperimentRow| async move {
        let raw = experiments::load_raw(reader, row.seq).await?;
        Ok((raw, format!("{}: measured currents", row.name)))
    };
    let q = query.as_deref();
    figure(
        &state,
        kind,
        &id,
        &name,
        q,
        find,
        load,
        |(raw, title), d| {
            let stored = Window::within(d.window, codec::decode(raw)?);
            experiment_figure(&title, &stored, d.format, d.size).map_err(plot_error)
        },
    )
    .await
}

/// A figure of a validation: what it compared, after lag, offset removal and filter.
#[utoipa::path(get, path = "/api/validations/{id}/figures/{name}", tag = "figures",
    params(("id" = String, Path, description = "Validation id"),
           ("name" = String, Path, description = "`currents` (one panel per motor, measured and simulated) or `total`"),
           FigureParams),
    responses(
        (status = 200, description = "The figure: SVG (`image/svg+xml`) or PNG (`image/png`)",
         content((String = "image/svg+xml"), (String = "image/png"))),
        (status = 400, description = "Bad query parameter; details.path names it", body = ErrorBody),
        (status = 404, description = "Unknown validation or figure, or its run was deleted", body = ErrorBody),
        (status = 422, description = "width_px or height_px out of bounds", body = ErrorBody)))]
pub async fn get_validation_figure(
    State(state): State<AppState>,
    Path((id, name)): Path<(String, String)>,
    RawQuery(query): RawQuery,
) -> Result<Response> {
    // Not cached: the figure must disappear with the run it compares, and aligning again
    // costs what rendering does.
    let kind = Kind {
        what: "validation",
        names: &VALIDATION_FIGURES,
        cached: false,
    };
    let find = crate::series::aligned::aligned_of(state.series_store(), &id);
    let load = |aligned| async { Ok(aligned) };
    let q = query.as_deref();
    figure(&state, kind, &id, &name, q, find, load, |aligned, d| {
        let lag_s = aligned.lag_s;
        let stored = StoredSeries {
            names: aligned.names,
            columns: aligned.columns,
        };
        let stored = Window::within(d.window, stored);
        validation_figure(&d.name, lag_s, &stored, d.format, d.size).map_err(plot_error)
    })
    .await
}

fn validation_figure(
    name: &str,
    lag_s: f64,
    stored: &StoredSeries,
    format: Format,
    size: Size,
) -> std::result::Result<Vec<u8>, plot::PlotError> {
    let t = column(stored, "t_s");
    let pair = |prefix: &str| {
        vec![
            line(
                format!("{prefix} measured"),
                t,
                column(stored, &format!("{prefix}_measured_a")),
            ),
            line(
                format!("{prefix} simulated"),
                t,
                column(stored, &format!("{prefix}_simulated_a")),
            ),
        ]
    };
    let motors: Vec<String> = stored
        .names
        .iter()
        .filter_map(|n| n.strip_suffix("_measured_a"))
        .filter(|m| *m != "total")
        .map(str::to_string)
        .collect();
    let title = format!("measured vs simulated current (lag {:.3} s)", lag_s);
    let panels: Vec<Panel> = if name == "total" || motors.is_empty() {
        vec![Panel {
            title: "total Σ|I|".into(),
            lines: pair("total"),
        }]
    } else {
        motors
            .iter()
            .map(|m| Panel {
                title: m.clone(),
                lines: pair(m),
            })
            .collect()
    };
    let fig = PanelFigure {
        title,
        x_label: TIME.into(),
        y_label: "current [A]".into(),
        panels,
    };
    plot::panel_figure(&fig, format, size)
}

fn experiment_figure(
    title: &str,
    stored: &StoredSeries,
    format: Format,
    size: Size,
) -> std::result::Result<Vec<u8>, plot::PlotError> {
    let t = column(stored, "t_s");
    let mut panels: Vec<Panel> = numbered(stored, "M", "_a")
        .into_iter()
        .map(|(m, ys)| Panel {
            title: format!("M{m}"),
            lines: vec![line(format!("M{m} measured"), t, ys)],
        })
        .collect();
    if panels.is_empty() {
        panels.push(Panel {
            title: "total".into(),
            lines: vec![line("total measured", t, column(stored, "total_a"))],
        });
    }
    let fig = PanelFigure {
        title: title.into(),
        x_label: TIME.into(),
        y_label: "current [A]".into(),
        panels,
    };
    plot::panel_figure(&fig, format, size)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn query_errors_name_the_parameter() {
        #[derive(Debug, Deserialize)]
        #[allow(dead_code)]
        struct P {
            max_points: Option<usize>,
        }
        let e = parse_query::<P>(Some("max_points=-3")).unwrap_err();
        assert_eq!(e.to_object().details["path"], "max_points");
        assert!(parse_query::<P>(Some("max_points=3")).is_ok());
    }
}
