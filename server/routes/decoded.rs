//! Decoded series kept in memory for zoom windows. A plot that pans asks for a new
//! window on every move; decoding a 600 000-sample log again each time costs more than
//! the window itself. A stored series never changes (runs and logs are immutable once
//! written), and entries are keyed by the public UUID, so a deleted one is never found:
//! its route answers 404 from the database before it looks here. The oldest entries go
//! beyond a byte budget.

use std::collections::{HashMap, VecDeque};
use std::sync::{Arc, Mutex, OnceLock};

use crate::db::series::StoredSeries;

const BUDGET_BYTES: usize = 512 << 20;

#[derive(Default)]
struct Inner {
    entries: HashMap<String, Arc<StoredSeries>>,
    order: VecDeque<String>,
    bytes: usize,
}

fn cache() -> &'static Mutex<Inner> {
    static CACHE: OnceLock<Mutex<Inner>> = OnceLock::new();
    CACHE.get_or_init(|| Mutex::new(Inner::default()))
}

fn size_of(series: &StoredSeries) -> usize {
    series.columns.iter().map(|c| c.len() * 8).sum()
}

/// The decoded series under `key` (`run:ID`, `experiment:ID`), if kept.
pub fn get(key: &str) -> Option<Arc<StoredSeries>> {
    let inner = cache().lock().unwrap_or_else(|e| e.into_inner());
    inner.entries.get(key).cloned()
}

/// Keeps `series` under `key`, dropping the oldest entries beyond the budget.
pub fn put(key: String, series: Arc<StoredSeries>) {
    let size = size_of(&series);
    if size > BUDGET_BYTES / 4 {
        return;
    }
    let mut inner = cache().lock().unwrap_or_else(|e| e.into_inner());
    if inner.entries.contains_key(&key) {
        return;
    }
    inner.bytes += size;
    inner.order.push_back(key.clone());
    inner.entries.insert(key, series);
    while inner.bytes > BUDGET_BYTES {
        let Some(old) = inner.order.pop_front() else {
            break;
        };
        if let Some(gone) = inner.entries.remove(&old) {
            inner.bytes -= size_of(&gone);
        }
    }
}

/// Where a request's series comes from: kept decoded, or the stored bytes.
pub enum Source {
    Shared(Arc<StoredSeries>),
    /// The stored channels: (name, unit, kind, bytes), as `db::series::load_raw` reads them.
    Raw(Vec<(String, String, i64, Vec<u8>)>),
}

impl Source {
    /// The series a request needs: the window's rows (decoding once and keeping the whole
    /// series under `key` for the next window), or the whole series.
    pub fn series(
        self,
        key: String,
        window: Option<super::figures::Window>,
    ) -> crate::error::Result<StoredSeries> {
        Ok(match (self, window) {
            (Source::Shared(s), Some(w)) => w.cut(&s),
            (Source::Shared(s), None) => (*s).clone(),
            (Source::Raw(raw), Some(w)) => {
                let whole = Arc::new(crate::db::series::decode(raw)?);
                put(key, whole.clone());
                w.cut(&whole)
            }
            (Source::Raw(raw), None) => crate::db::series::decode(raw)?,
        })
    }
}
