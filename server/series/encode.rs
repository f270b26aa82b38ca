//! How a series is answered (runs, logs, validations): its columns as a JSON object in
//! column order or as CSV, downsampled to at most `max_points` rows, with its content
//! type; `?format=json|csv` ([`Format`]).

use axum::http::header;
use axum::response::{IntoResponse, Response};
use serde::Serialize;

use super::answer::Format;
use super::csv::{self as csvbody, Rows};
use super::downsample;
use crate::error::{ApiError, Result};

/// Serialises as a JSON object keyed by column name, in column order.
pub struct OrderedColumns(pub Vec<(String, Vec<f64>)>);

impl Serialize for OrderedColumns {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut map = s.serialize_map(Some(self.0.len()))?;
        for (name, values) in &self.0 {
            map.serialize_entry(name, values)?;
        }
        map.end()
    }
}

/// What every series answer (runs, experiments, validations) says about its columns.
pub struct SeriesShape {
    /// Samples in this answer.
    pub samples: usize,
    /// Samples before downsampling.
    pub total_samples: usize,
    pub downsampled: bool,
    pub columns: Vec<String>,
    pub data: OrderedColumns,
}

/// The body of a series answer: at most `max_points` rows (the ends, every column's
/// extremes and the peaks of column `key`, `downsample::pick`), as CSV or as the JSON
/// that `json` builds from the shape.
pub fn series_body(
    names: Vec<String>,
    columns: Vec<Vec<f64>>,
    key: usize,
    max_points: Option<usize>,
    format: Format,
    json: impl FnOnce(SeriesShape) -> Result<Vec<u8>>,
) -> Result<Vec<u8>> {
    let total = columns.first().map_or(0, Vec::len);
    let rows = downsample::within(&columns, key, max_points);
    if format == Format::Csv {
        return Ok(csvbody::write(&names, &columns, &Rows::new(total, rows)));
    }
    let data = names
        .iter()
        .cloned()
        .zip(columns)
        .map(|(name, col)| match &rows {
            Some(rows) => (name, rows.iter().map(|&k| col[k]).collect()),
            None => (name, col),
        })
        .collect();
    json(SeriesShape {
        samples: rows.as_ref().map_or(total, Vec::len),
        total_samples: total,
        downsampled: rows.is_some(),
        columns: names,
        data: OrderedColumns(data),
    })
}

/// [`series_body`]'s JSON of borrowed columns (a zoom window's rows of a series kept
/// decoded): downsampled from the slices and only the picked rows copied, where
/// `series_body` needs every column of the window copied first (issue 29 item 7: the
/// copy of a 1 M-sample run's 500 000-row window, 15 columns, was most of its zoom).
/// The same bytes as `series_body` on the same values.
/// `rows` are the picked rows (`downsample::within`'s), None for all.
pub fn json_body_of_slices(
    names: Vec<String>,
    columns: &[&[f64]],
    rows: Option<Vec<usize>>,
    json: impl FnOnce(SeriesShape) -> Result<Vec<u8>>,
) -> Result<Vec<u8>> {
    let total = columns.first().map_or(0, |c| c.len());
    let data = names
        .iter()
        .cloned()
        .zip(columns)
        .map(|(name, col)| match &rows {
            Some(rows) => (name, rows.iter().map(|&k| col[k]).collect()),
            None => (name, col.to_vec()),
        })
        .collect();
    json(SeriesShape {
        samples: rows.as_ref().map_or(total, Vec::len),
        total_samples: total,
        downsampled: rows.is_some(),
        columns: names,
        data: OrderedColumns(data),
    })
}

/// A JSON body, or a 500 if it cannot be serialised.
pub fn to_json<T: Serialize>(body: &T) -> Result<Vec<u8>> {
    serde_json::to_vec(body).map_err(|e| ApiError::Internal(e.into()))
}

/// A series answer with its content type.
pub fn series_response(format: Format, body: impl Into<axum::body::Body>) -> Response {
    let content_type = match format {
        Format::Csv => "text/csv; charset=utf-8",
        Format::Json => "application/json",
    };
    ([(header::CONTENT_TYPE, content_type)], body.into()).into_response()
}
