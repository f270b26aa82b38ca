//! A time window `[from_s, to_s]` of a series: what the series, figure and validation
//! routes cut by the `from_s` / `to_s` query parameters.

use std::ops::Range;

use crate::db::codec::StoredSeries;
use crate::error::{ApiError, Result};

/// A time window `[from_s, to_s]` (either end open).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Window {
    pub from_s: f64,
    pub to_s: f64,
}

impl Window {
    /// `None` without either bound; 400 at the parameter for a non-finite bound or
    /// `from_s > to_s`.
    pub fn from_query(from_s: Option<f64>, to_s: Option<f64>) -> Result<Option<Window>> {
        for (name, value) in [("from_s", from_s), ("to_s", to_s)] {
            if let Some(v) = value
                && !v.is_finite()
            {
                return Err(ApiError::bad_query(
                    name,
                    format!("{name} must be a finite number of seconds"),
                ));
            }
        }
        if from_s.is_none() && to_s.is_none() {
            return Ok(None);
        }
        let window = Window {
            from_s: from_s.unwrap_or(f64::NEG_INFINITY),
            to_s: to_s.unwrap_or(f64::INFINITY),
        };
        if window.from_s > window.to_s {
            return Err(ApiError::bad_query(
                "from_s",
                format!(
                    "from_s ({}) must not exceed to_s ({})",
                    window.from_s, window.to_s
                ),
            ));
        }
        Ok(Some(window))
    }

    /// The rows of ascending times `t` inside the window.
    pub fn rows(&self, t: &[f64]) -> Range<usize> {
        let start = t.partition_point(|&v| v < self.from_s);
        let end = t.partition_point(|&v| v <= self.to_s).max(start);
        start..end
    }

    /// A copy of the window's rows of a shared series (by its `t_s` column, else the
    /// first): copies only what the window holds.
    pub fn cut(&self, stored: &StoredSeries) -> StoredSeries {
        let t = stored.names.iter().position(|n| n == "t_s").unwrap_or(0);
        match stored.columns.get(t) {
            Some(time) if time.is_sorted() => {
                let rows = self.rows(time);
                StoredSeries {
                    names: stored.names.clone(),
                    columns: stored
                        .columns
                        .iter()
                        .map(|c| c[rows.start.min(c.len())..rows.end.min(c.len())].to_vec())
                        .collect(),
                }
            }
            _ => self.apply(stored.clone()),
        }
    }

    /// The series cut to `window`, or whole without one.
    pub fn within(window: Option<Window>, stored: StoredSeries) -> StoredSeries {
        match window {
            Some(w) => w.apply(stored),
            None => stored,
        }
    }

    /// The series cut to the window (by its `t_s` column, else the first).
    pub fn apply(&self, mut stored: StoredSeries) -> StoredSeries {
        let t = stored.names.iter().position(|n| n == "t_s").unwrap_or(0);
        let Some(time) = stored.columns.get(t) else {
            return stored;
        };
        if time.is_sorted() {
            let rows = self.rows(time);
            for col in &mut stored.columns {
                col.truncate(rows.end);
                col.drain(..rows.start.min(col.len()));
            }
        } else {
            let keep: Vec<bool> = time
                .iter()
                .map(|&v| v >= self.from_s && v <= self.to_s)
                .collect();
            for col in stored.columns.iter_mut().filter(|c| c.len() == keep.len()) {
                let mut k = 0;
                col.retain(|_| {
                    k += 1;
                    keep[k - 1]
                });
            }
        }
        stored
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_window_keeps_the_rows_inside_both_ends_included() {
        let t: Vec<f64> = (0..11).map(|k| k as f64 * 0.1).collect();
        let w = Window::from_query(Some(0.2), Some(0.5)).unwrap().unwrap();
        let rows = w.rows(&t);
        assert_eq!((rows.start, rows.end), (2, 6));
        let w = Window::from_query(None, Some(-1.0)).unwrap().unwrap();
        assert!(w.rows(&t).is_empty());
        assert!(Window::from_query(Some(1.0), Some(0.5)).is_err());
        assert!(Window::from_query(Some(f64::NAN), None).is_err());
        assert!(Window::from_query(None, None).unwrap().is_none());
    }
}
