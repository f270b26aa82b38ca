//! The one series answer of runs, logs (experiments) and validations (issue 28 item 4):
//! a [`SeriesQuery`] (`format`, `max_points`, the `from_s`/`to_s` window) asked of a
//! [`Source`], answered as JSON (the source's document: [`SeriesJson`],
//! [`ExperimentSeriesJson`], [`ValidationSeriesJson`]) or CSV, windowed and downsampled.
//! What differs between the three is in the source: a run's answer cache and `columns`
//! (with the derived `e_j`), a log's kept columns, a validation's lag.

use std::sync::Arc;

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::aligned::Aligned;
use super::answers::{Key, SeriesCache};
use super::csv::{self as csvbody, Rows};
use super::decoded::{self, DecodedSeries};
use super::downsample;
use super::encode::{OrderedColumns, json_body_of_slices, series_body, series_response, to_json};
use super::energy;
use super::extremes::Summary;
use super::stored::KEPT_PREFIX;
use super::window::Window;
use crate::db::codec::StoredSeries;
use crate::error::{ApiError, Result};

/// `?format=`: how a series is answered (JSON when absent).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Format {
    /// `json`: the source's JSON document, columns by name.
    #[default]
    Json,
    /// `csv`: a header row, then one row per sample.
    Csv,
}

/// Why a `format` is refused; also the 400's message.
pub const FORMAT_ERROR: &str = "format must be `json` or `csv`";

impl Format {
    /// `json` or `csv`.
    pub fn parse(text: &str) -> Option<Format> {
        match text {
            "json" => Some(Format::Json),
            "csv" => Some(Format::Csv),
            _ => None,
        }
    }

    pub fn is_csv(self) -> bool {
        self == Format::Csv
    }
}

impl<'de> Deserialize<'de> for Format {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Format, D::Error> {
        let text = std::borrow::Cow::<'de, str>::deserialize(d)?;
        Format::parse(&text).ok_or_else(|| serde::de::Error::custom(FORMAT_ERROR))
    }
}

/// What every series route is asked, parsed: the format, at most this many samples (the
/// ends, every column's extremes and the peaks of the source's key column), the window.
#[derive(Debug, Clone, Copy, Default)]
pub struct SeriesQuery {
    pub format: Format,
    pub max_points: Option<usize>,
    pub window: Option<Window>,
}

impl SeriesQuery {
    /// The query of the three routes: 400 at `from_s`/`to_s` for a bad window.
    pub fn new(
        format: Option<Format>,
        max_points: Option<usize>,
        from_s: Option<f64>,
        to_s: Option<f64>,
    ) -> Result<SeriesQuery> {
        Ok(SeriesQuery {
            format: format.unwrap_or_default(),
            max_points,
            window: Window::from_query(from_s, to_s)?,
        })
    }
}

/// A series as JSON: columns by name, in API.md order.
#[derive(Serialize, ToSchema)]
pub struct SeriesJson {
    pub run_id: String,
    /// Samples in this answer.
    pub samples: usize,
    /// Samples of the run.
    pub total_samples: usize,
    pub downsampled: bool,
    /// `t_s, x_m, y_m, theta_rad, w1..wn, tau1..taun, i1..in, p_w`.
    pub columns: Vec<String>,
    /// Column name → values.
    #[schema(value_type = Object)]
    pub data: OrderedColumns,
}

/// An experiment's series as JSON.
#[derive(Serialize, ToSchema)]
pub struct ExperimentSeriesJson {
    pub experiment_id: String,
    /// Samples in this answer.
    pub samples: usize,
    /// Samples of the log (of the window, with `from_s`/`to_s`).
    pub total_samples: usize,
    /// Whether `max_points` dropped samples.
    pub downsampled: bool,
    /// `t_s`, `M1_a`..`Mn_a`, `total_a`, `voltage_v` (those the log has).
    pub columns: Vec<String>,
    /// Column name → values, SI units.
    #[schema(value_type = Object)]
    pub data: OrderedColumns,
}

/// The aligned series of a validation as JSON: columns by name, in `columns` order.
#[derive(Serialize, ToSchema)]
pub struct ValidationSeriesJson {
    pub validation_id: String,
    /// Samples in this answer.
    pub samples: usize,
    /// Samples compared by the validation (within the window, when one is given).
    pub total_samples: usize,
    pub downsampled: bool,
    /// Delay of the measurement behind the simulation, s.
    pub lag_s: f64,
    /// `t_s, M1_measured_a, M1_simulated_a, ..., total_measured_a, total_simulated_a`.
    pub columns: Vec<String>,
    /// Column name → values.
    #[schema(value_type = Object)]
    pub data: OrderedColumns,
}

/// A done run's series: kept decoded or stored (`source`), the whole answers cached in
/// `answers` under `(seq, format, max_points)`; `columns` asks only some of them (JSON
/// only, not cached, like a zoom window).
pub struct RunSeries {
    pub id: String,
    pub seq: i64,
    pub columns: Option<Vec<String>>,
    pub answers: Arc<SeriesCache>,
}

impl RunSeries {
    /// A run's series answer: `columns` (`t_s,p_w,e_j`) split; 400 at `columns` with
    /// `format=csv`.
    pub fn new(
        id: String,
        seq: i64,
        columns: Option<&str>,
        answers: Arc<SeriesCache>,
        query: &SeriesQuery,
    ) -> Result<RunSeries> {
        let columns: Option<Vec<String>> = columns.map(|list| {
            list.split(',')
                .map(|c| c.trim().to_string())
                .filter(|c| !c.is_empty())
                .collect()
        });
        if columns.is_some() && query.format.is_csv() {
            return Err(ApiError::bad_query(
                "columns",
                "columns applies to format=json; a CSV answer has every column",
            ));
        }
        Ok(RunSeries {
            id,
            seq,
            columns,
            answers,
        })
    }

    /// The key of its whole answer; None when the answer is not cached (a window, some
    /// columns).
    fn key(&self, query: &SeriesQuery) -> Option<Key> {
        (query.window.is_none() && self.columns.is_none()).then_some((
            self.seq,
            query.format,
            query.max_points,
        ))
    }

    /// The answer cached before, if any: then the series need not be read.
    pub fn cached(&self, query: &SeriesQuery) -> Option<axum::response::Response> {
        let answer = self.answers.get(&self.key(query)?)?;
        Some(series_response(query.format, answer.body()))
    }
}

/// What a series answer is of.
pub enum Source {
    /// A done run's series, read from `source` (kept in `decoded` under `decoded_key`).
    Run {
        run: RunSeries,
        source: decoded::Source,
        decoded: Arc<DecodedSeries>,
        decoded_key: String,
    },
    /// A stored log's channels, with its kept columns (`col:<header>`) when
    /// `kept_columns`.
    Experiment {
        id: String,
        source: decoded::Source,
        decoded: Arc<DecodedSeries>,
        decoded_key: String,
        kept_columns: bool,
    },
    /// A validation's two sides aligned again.
    Validation(Aligned),
}

/// The answer of a series route: the source's series in `query`'s format, cut to its
/// window and downsampled to its `max_points`, decoded and rendered on a blocking thread;
/// a run's whole answer is cached.
pub async fn answer(source: Source, query: SeriesQuery) -> Result<axum::response::Response> {
    let format = query.format;
    let body = match source {
        Source::Run {
            run,
            source,
            decoded,
            decoded_key,
        } => return run_answer(run, source, decoded, decoded_key, query).await,
        Source::Experiment {
            id,
            source,
            decoded,
            decoded_key,
            kept_columns,
        } => {
            blocking(move || {
                let mut stored = source.series(&decoded, decoded_key, query.window)?;
                if !kept_columns {
                    drop_kept_columns(&mut stored);
                }
                // Buckets keep the peaks of the total current, else of the last motor's.
                let key = stored
                    .names
                    .iter()
                    .position(|n| n == "total_a")
                    .or_else(|| stored.names.iter().rposition(|n| n.ends_with("_a")))
                    .unwrap_or(0);
                series_body(
                    stored.names,
                    stored.columns,
                    key,
                    query.max_points,
                    format,
                    |shape| {
                        to_json(&ExperimentSeriesJson {
                            experiment_id: id,
                            samples: shape.samples,
                            total_samples: shape.total_samples,
                            downsampled: shape.downsampled,
                            columns: shape.columns,
                            data: shape.data,
                        })
                    },
                )
            })
            .await?
        }
        Source::Validation(aligned) => {
            blocking(move || {
                let Aligned {
                    validation_id,
                    lag_s,
                    names,
                    mut columns,
                } = aligned;
                // A zoom window: only its rows (by `t_s`, the first column), then
                // downsampled.
                if let Some(window) = query.window {
                    let rows = window.rows(&columns[0]);
                    for column in &mut columns {
                        column.truncate(rows.end);
                        column.drain(..rows.start);
                    }
                }
                // Buckets keep the peaks of the measured total.
                let key = columns.len() - 2;
                series_body(names, columns, key, query.max_points, format, |shape| {
                    to_json(&ValidationSeriesJson {
                        validation_id,
                        samples: shape.samples,
                        total_samples: shape.total_samples,
                        downsampled: shape.downsampled,
                        lag_s,
                        columns: shape.columns,
                        data: shape.data,
                    })
                })
            })
            .await?
        }
    };
    Ok(series_response(format, body))
}

/// Runs `job` on tokio's blocking threads (decoding and rendering are CPU work).
async fn blocking<T: Send + 'static>(
    job: impl FnOnce() -> Result<T> + Send + 'static,
) -> Result<T> {
    tokio::task::spawn_blocking(job)
        .await
        .map_err(|e| ApiError::Internal(e.into()))?
}

/// Drops a log's kept columns (`col:<header>`), in place.
fn drop_kept_columns(stored: &mut StoredSeries) {
    let keep: Vec<bool> = stored
        .names
        .iter()
        .map(|n| !n.starts_with(KEPT_PREFIX))
        .collect();
    let mut k = 0;
    stored.names.retain(|_| {
        k += 1;
        keep[k - 1]
    });
    let mut k = 0;
    stored.columns.retain(|_| {
        k += 1;
        keep[k - 1]
    });
}

async fn run_answer(
    run: RunSeries,
    source: decoded::Source,
    kept: Arc<DecodedSeries>,
    decoded_key: String,
    query: SeriesQuery,
) -> Result<axum::response::Response> {
    let key = run.key(&query);
    let cache = key.map(|key| (key, run.answers.clone()));
    let (window, max_points) = (query.window, query.max_points);
    if query.format.is_csv() {
        // Decoded first, so that a corrupt series is a 500, not a cut-off answer; then
        // streamed as it is formatted.
        let (stored, rows) = blocking(move || {
            let stored = source.shared(&kept, decoded_key, window)?;
            let picked =
                downsample::within(&stored.columns, power_column(&stored.names), max_points);
            let rows = Rows::new(stored.len(), picked);
            Ok((stored, rows))
        })
        .await?;
        let keep_bytes = run.answers.largest_entry_bytes();
        let body = csvbody::stream(stored, rows, keep_bytes, move |blocks| {
            if let Some((key, cache)) = cache {
                cache.put(key, blocks);
            }
        });
        return Ok(series_response(Format::Csv, body));
    }
    let RunSeries { id, columns, .. } = run;
    let body = blocking(move || {
        let started = std::time::Instant::now();
        // A zoom window: read from the whole series shared, not copied (issue 29 item 7).
        if let Some(w) = window {
            let whole = source.shared(&kept, decoded_key.clone(), None)?;
            let summary = kept.summary(&decoded_key, &whole);
            if let Some(body) =
                window_json(&id, &whole, &summary, columns.as_deref(), w, max_points)?
            {
                tracing::debug!(
                    render_ms = started.elapsed().as_secs_f64() * 1e3,
                    "series window rendered"
                );
                return Ok(body);
            }
            return render_run_json(
                &id,
                cut_columns(&whole, columns.as_deref(), window)?,
                max_points,
            );
        }
        // The whole series (kept decoded for the first zoom window), then the asked columns.
        let whole = source.shared(&kept, decoded_key, None)?;
        let stored = match &columns {
            None => Arc::unwrap_or_clone(whole),
            Some(only) => select_columns(&whole, only, None)?,
        };
        let decoded = started.elapsed();
        let body = render_run_json(&id, stored, max_points);
        tracing::debug!(
            decode_ms = decoded.as_secs_f64() * 1e3,
            render_ms = (started.elapsed() - decoded).as_secs_f64() * 1e3,
            "series rendered"
        );
        body
    })
    .await?;
    let body = bytes::Bytes::from(body);
    if let Some((key, cache)) = cache {
        cache.put(key, body.clone());
    }
    Ok(series_response(Format::Json, body))
}

/// The JSON answer of a run's zoom window when its `t_s` is sorted (else None): the asked
/// columns (every stored one without `columns`) of the window's rows, found by binary
/// search on `t_s`, downsampled straight from the shared decoded series; only the picked
/// rows are copied, and `e_j` is integrated from t = 0 to the window's end
/// ([`energy::cumulative_trapezoid_rows`]). The same bytes as [`cut_columns`] then
/// [`render_run_json`] (`api_series_cache` compares them).
fn window_json(
    id: &str,
    whole: &StoredSeries,
    summary: &Summary,
    only: Option<&[String]>,
    window: Window,
    max_points: Option<usize>,
) -> Result<Option<Vec<u8>>> {
    if let Some(only) = only {
        check_columns(whole, only)?;
    }
    let Some(t) = whole.names.iter().position(|n| n == "t_s") else {
        return Ok(None);
    };
    if !summary.sorted {
        return Ok(None);
    }
    let rows = window.rows(&whole.columns[t]);
    let asked = |name: &String| only.is_none_or(|o| o.contains(name));
    let wants_energy = only.is_some_and(|o| o.iter().any(|c| c == energy::ENERGY_COLUMN));
    // Its `e_j` rows: those of the whole curve kept in the summary (the same numbers as
    // `cumulative_trapezoid_rows`, bit for bit), else integrated up to the window's end.
    let integrated;
    let energy: Option<&[f64]> = match (wants_energy, &summary.energy) {
        (false, _) => None,
        (true, Some(e)) => Some(&e[rows.start.min(e.len())..rows.end.min(e.len())]),
        (true, None) => match whole.names.iter().position(|n| n == "p_w") {
            Some(p) => {
                integrated = energy::cumulative_trapezoid_rows(
                    &whole.columns[t],
                    &whole.columns[p],
                    rows.clone(),
                );
                Some(&integrated)
            }
            None => None,
        },
    };
    let mut names = Vec::new();
    let mut columns: Vec<&[f64]> = Vec::new();
    // The blocks of each answered column: its stored column's, `e_j`'s last.
    let mut blocks = Vec::new();
    for (k, (name, column)) in whole.names.iter().zip(&whole.columns).enumerate() {
        if asked(name) {
            names.push(name.clone());
            columns.push(&column[rows.start.min(column.len())..rows.end.min(column.len())]);
            blocks.push(k);
        }
    }
    if let Some(e) = energy {
        names.push(energy::ENERGY_COLUMN.into());
        columns.push(e);
        blocks.push(whole.columns.len());
    }
    let key = power_column(&names);
    let total = columns.first().map_or(0, |c| c.len());
    let picked = max_points
        .filter(|&m| m < total)
        .map(|m| match &summary.blocks {
            // Every column has the series' length: the window's rows are `rows` of each.
            Some(kept) if blocks.iter().all(|&b| b < kept.len()) => {
                let whole_of = |c: usize| -> &[f64] {
                    match blocks[c] {
                        b if b < whole.columns.len() => &whole.columns[b],
                        _ => summary.energy.as_deref().unwrap_or_default(),
                    }
                };
                let off = rows.start;
                downsample::pick_with(total, columns.len(), key, m, |c, start, end| {
                    let (lo, hi) = kept[blocks[c]].extremes(whole_of(c), off + start, off + end);
                    (lo - off, hi - off)
                })
            }
            _ => downsample::pick(&columns, key, m),
        });
    json_body_of_slices(names, &columns, picked, |shape| {
        to_json(&SeriesJson {
            run_id: id.to_string(),
            samples: shape.samples,
            total_samples: shape.total_samples,
            downsampled: shape.downsampled,
            columns: shape.columns,
            data: shape.data,
        })
    })
    .map(Some)
}

/// The asked columns of a series cut to `window` (a copy): every column without `columns`.
fn cut_columns(
    whole: &StoredSeries,
    only: Option<&[String]>,
    window: Option<Window>,
) -> Result<StoredSeries> {
    let cut = |w: Option<Window>| match w {
        Some(w) => w.cut(whole),
        None => whole.clone(),
    };
    match only {
        // `e_j` integrates from the run's start: cut after.
        Some(only) if only.iter().any(|c| c == energy::ENERGY_COLUMN) => {
            select_columns(whole, only, window)
        }
        Some(only) => select_columns(&cut(window), only, None),
        None => Ok(cut(window)),
    }
}

/// 400 at `columns` for a name the series lacks (the derived `e_j` needs `t_s` and `p_w`).
fn check_columns(whole: &StoredSeries, only: &[String]) -> Result<()> {
    let has = |name: &str| whole.names.iter().any(|n| n == name);
    let derivable = has("t_s") && has("p_w");
    let known = |c: &String| has(c) || (c == energy::ENERGY_COLUMN && derivable);
    if let Some(missing) = only.iter().find(|c| !known(c)) {
        let derived = if derivable {
            format!(" and the derived {}", energy::ENERGY_COLUMN)
        } else {
            String::new()
        };
        return Err(ApiError::bad_query(
            "columns",
            format!(
                "the series has no column `{missing}`; it has {}{derived}",
                whole.names.join(", ")
            ),
        ));
    }
    Ok(())
}

/// The named columns of a series, in its own order, then the derived `e_j` if asked for
/// (MODEL.md 4: ∫ p_w dt from t = 0, [`energy::with_energy`]), cut to the window; 400 at
/// `columns` for a name it lacks. Copies only the columns needed.
fn select_columns(
    whole: &StoredSeries,
    only: &[String],
    window: Option<Window>,
) -> Result<StoredSeries> {
    check_columns(whole, only)?;
    let wants_energy = only.iter().any(|c| c == energy::ENERGY_COLUMN);
    // A window of a series sorted in time: only its rows are copied, and `e_j` is
    // integrated from t = 0 to the window's end without a whole-length column (a zoom of a
    // 1 M-sample run copied every column whole first, issue 29 item 7). The same numbers
    // as the path below, bit for bit.
    let time = whole.names.iter().position(|n| n == "t_s");
    if let (Some(w), Some(t)) = (window, time)
        && whole.columns[t].is_sorted()
    {
        let rows = w.rows(&whole.columns[t]);
        let mut names = Vec::new();
        let mut columns = Vec::new();
        for (name, column) in whole.names.iter().zip(&whole.columns) {
            if only.contains(name) {
                names.push(name.clone());
                columns.push(
                    column[rows.start.min(column.len())..rows.end.min(column.len())].to_vec(),
                );
            }
        }
        if wants_energy && let Some(p) = whole.names.iter().position(|n| n == "p_w") {
            names.push(energy::ENERGY_COLUMN.into());
            columns.push(energy::cumulative_trapezoid_rows(
                &whole.columns[t],
                &whole.columns[p],
                rows,
            ));
        }
        return Ok(StoredSeries { names, columns });
    }
    let needed = |name: &str| {
        only.iter().any(|c| c == name) || (wants_energy && (name == "t_s" || name == "p_w"))
    };
    let (names, columns): (Vec<String>, Vec<Vec<f64>>) = whole
        .names
        .iter()
        .zip(&whole.columns)
        .filter(|(name, _)| needed(name))
        .map(|(name, column)| (name.clone(), column.clone()))
        .unzip();
    let mut picked = StoredSeries { names, columns };
    if wants_energy {
        let with = energy::with_energy(picked);
        let (names, columns) = with
            .names
            .into_iter()
            .zip(with.columns)
            .filter(|(name, _)| only.contains(name))
            .unzip();
        picked = StoredSeries { names, columns };
    }
    Ok(Window::within(window, picked))
}

/// The column whose peaks downsampling keeps: the total input power, else the energy.
fn power_column(names: &[String]) -> usize {
    names
        .iter()
        .position(|n| n == "p_w")
        .or_else(|| names.iter().position(|n| n == energy::ENERGY_COLUMN))
        .unwrap_or(0)
}

/// The JSON answer of a run's series.
fn render_run_json(id: &str, stored: StoredSeries, max_points: Option<usize>) -> Result<Vec<u8>> {
    let key = power_column(&stored.names);
    series_body(
        stored.names,
        stored.columns,
        key,
        max_points,
        Format::Json,
        |shape| {
            to_json(&SeriesJson {
                run_id: id.to_string(),
                samples: shape.samples,
                total_samples: shape.total_samples,
                downsampled: shape.downsampled,
                columns: shape.columns,
                data: shape.data,
            })
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A run's series: sorted times with uneven steps, a power that goes negative (a
    /// dynamic run's regenerated energy) with one spike.
    fn series(n: usize) -> StoredSeries {
        let t: Vec<f64> = (0..n)
            .map(|k| k as f64 * 1e-3 + (k as f64).sin() * 1e-5)
            .collect();
        let i1: Vec<f64> = t.iter().map(|t| (t * 7.0).sin()).collect();
        let mut p: Vec<f64> = t.iter().map(|t| 2.0 + 5.0 * (t * 3.0).cos()).collect();
        p[n / 3] = 99.0;
        let w1: Vec<f64> = t.iter().map(|t| t * t).collect();
        StoredSeries {
            names: ["t_s", "i1", "p_w", "w1"].map(String::from).to_vec(),
            columns: vec![t, i1, p, w1],
        }
    }

    /// The reference: every column and `e_j` over the whole series, cut to the window,
    /// the asked columns kept (the answer before issue 29 item 7), rendered.
    fn reference(
        whole: &StoredSeries,
        only: Option<&[&str]>,
        w: Window,
        m: Option<usize>,
    ) -> Vec<u8> {
        let cut = w.apply(energy::with_energy(whole.clone()));
        let keep = |name: &String| {
            only.map_or(name != energy::ENERGY_COLUMN, |o| {
                o.contains(&name.as_str())
            })
        };
        let (names, columns) = cut
            .names
            .into_iter()
            .zip(cut.columns)
            .filter(|(name, _)| keep(name))
            .unzip();
        render_run_json("r", StoredSeries { names, columns }, m).unwrap()
    }

    #[test]
    fn a_window_from_the_shared_series_is_the_answer_of_its_copied_rows_byte_for_byte() {
        let whole = series(5000);
        let summary = Summary::new(&whole);
        let windows = [
            (-1.0, 10.0),
            (0.0, 0.0),
            (1.2345, 3.5),
            (4.9, 9.0),
            (6.0, 7.0),
        ];
        let sets: [Option<&[&str]>; 4] = [
            None,
            Some(&["t_s", "i1", "p_w", "w1", "e_j"]),
            Some(&["t_s", "e_j"]),
            Some(&["w1", "t_s"]),
        ];
        for (from_s, to_s) in windows {
            let w = Window { from_s, to_s };
            for only in sets {
                let asked: Option<Vec<String>> =
                    only.map(|o| o.iter().map(|c| c.to_string()).collect());
                for m in [None, Some(1), Some(40), Some(400), Some(100_000)] {
                    let fast = window_json("r", &whole, &summary, asked.as_deref(), w, m)
                        .unwrap()
                        .expect("sorted times");
                    let copied = render_run_json(
                        "r",
                        cut_columns(&whole, asked.as_deref(), Some(w)).unwrap(),
                        m,
                    )
                    .unwrap();
                    assert_eq!(fast, copied, "{w:?} {only:?} {m:?}");
                    assert_eq!(fast, reference(&whole, only, w, m), "{w:?} {only:?} {m:?}");
                }
            }
        }
    }

    #[test]
    fn a_window_of_unsorted_times_is_left_to_the_copy_and_an_unknown_column_is_a_400() {
        let mut whole = series(100);
        whole.columns[0].swap(3, 4);
        let w = Window {
            from_s: 0.01,
            to_s: 0.05,
        };
        let summary = Summary::new(&whole);
        assert!(
            window_json("r", &whole, &summary, None, w, None)
                .unwrap()
                .is_none()
        );
        let asked = vec!["t_s".to_string(), "nope".to_string()];
        let whole = series(100);
        let summary = Summary::new(&whole);
        assert!(window_json("r", &whole, &summary, Some(&asked), w, None).is_err());
    }
}
