//! Decoded series kept in memory: for zoom windows (a plot that pans asks for a new
//! window on every move; decoding a 600 000-sample log again each time costs more than
//! the window itself), for the other answers of a series decoded once, and for the
//! series workers have just computed. A stored series never changes (runs and logs are
//! immutable once written), and entries are keyed by the public UUID. A committed
//! deletion forgets its entry ([`DecodedSeries::forget`]); before reading here, a run's
//! route checks the run is done (the answer cache's memo, which the deletion forgets too,
//! or the database) and a log's route finds the log in the database. The oldest entries
//! go beyond a byte budget. One is owned by each server's `AppState`.

use std::sync::{Arc, Mutex, MutexGuard};

use super::extremes::Summary;
use super::lru::ByteLru;
use super::window::Window;
use crate::db::codec::StoredSeries;

/// Series decoded for a window or an answer.
const WINDOWS_BUDGET_BYTES: usize = 512 << 20;
/// Series that workers have just computed: the run a dashboard opens next, in memory
/// before anyone asks (about 47 runs of 10 000 samples).
const RECENT_BUDGET_BYTES: usize = 64 << 20;

/// The zoom windows' summaries of kept series (their `e_j` and block extremes, about a
/// sixth of a series' bytes: 10 MB for a 1 M-sample run).
const SUMMARIES_BUDGET_BYTES: usize = 96 << 20;

struct Caches {
    windows: ByteLru<String, Arc<StoredSeries>>,
    recent: ByteLru<String, Arc<StoredSeries>>,
    summaries: ByteLru<String, Arc<Summary>>,
}

/// The decoded series of one server, under `run:ID` and `experiment:ID`.
pub struct DecodedSeries {
    caches: Mutex<Caches>,
}

impl Default for DecodedSeries {
    fn default() -> Self {
        DecodedSeries::with_budgets(WINDOWS_BUDGET_BYTES, RECENT_BUDGET_BYTES)
    }
}

fn size_of(series: &Arc<StoredSeries>) -> usize {
    series.columns.iter().map(|c| c.len() * 8).sum()
}

impl DecodedSeries {
    /// Byte budgets of the series decoded for answers and of those workers computed.
    pub fn with_budgets(windows_bytes: usize, recent_bytes: usize) -> DecodedSeries {
        DecodedSeries {
            caches: Mutex::new(Caches {
                // Up to half the budget per series: a 1 M-sample run of four motors
                // (~170 MB decoded) stays decoded between its zoom windows (issue 29: each
                // window decoded it again, 5× the zoom of a 10 s run); the total is the same.
                windows: ByteLru::new(windows_bytes, size_of).with_largest(windows_bytes / 2),
                recent: ByteLru::new(recent_bytes, size_of),
                summaries: ByteLru::new(SUMMARIES_BUDGET_BYTES, |s: &Arc<Summary>| s.bytes()),
            }),
        }
    }

    fn caches(&self) -> MutexGuard<'_, Caches> {
        self.caches.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// The decoded series under `key` (`run:ID`, `experiment:ID`), if kept.
    pub fn get(&self, key: &str) -> Option<Arc<StoredSeries>> {
        let caches = self.caches();
        caches.windows.get(key).or_else(|| caches.recent.get(key))
    }

    /// Keeps `series` (decoded for a window) under `key`.
    pub fn put(&self, key: String, series: Arc<StoredSeries>) {
        self.caches().windows.put(key, series);
    }

    /// Keeps a series a worker has just computed and stored under `key`.
    pub fn put_recent(&self, key: String, series: Arc<StoredSeries>) {
        self.caches().recent.put(key, series);
    }

    /// What zoom windows read beside the series `series` kept under `key` (computed on
    /// the first window, one pass, then kept: a stored series never changes).
    pub fn summary(&self, key: &str, series: &StoredSeries) -> Arc<Summary> {
        if let Some(summary) = self.caches().summaries.get(key) {
            return summary;
        }
        let summary = Arc::new(Summary::new(series));
        self.caches()
            .summaries
            .put(key.to_string(), summary.clone());
        summary
    }

    /// Forgets `key` (after its series was deleted).
    pub fn forget(&self, key: &str) {
        let mut caches = self.caches();
        caches.windows.remove_where(|k| k == key);
        caches.recent.remove_where(|k| k == key);
        caches.summaries.remove_where(|k| k == key);
    }
}

/// The stored channels: (name, unit, kind, bytes), as `db::codec::load_raw` reads them.
pub type RawChannels = Vec<(String, String, i64, Vec<u8>)>;

/// Where a request's series comes from: kept decoded, or the stored bytes.
pub enum Source {
    Shared(Arc<StoredSeries>),
    Raw(RawChannels),
}

impl Source {
    /// The series a request needs: the window's rows (decoding once and keeping the whole
    /// series in `kept` under `key` for the next window), or the whole series.
    pub fn series(
        self,
        kept: &DecodedSeries,
        key: String,
        window: Option<Window>,
    ) -> crate::error::Result<StoredSeries> {
        Ok(Arc::unwrap_or_clone(self.shared(kept, key, window)?))
    }

    /// [`series`](Self::series), shared: a whole series kept in memory is not copied.
    pub fn shared(
        self,
        kept: &DecodedSeries,
        key: String,
        window: Option<Window>,
    ) -> crate::error::Result<Arc<StoredSeries>> {
        Ok(match (self, window) {
            (Source::Shared(s), Some(w)) => Arc::new(w.cut(&s)),
            (Source::Shared(s), None) => s,
            (Source::Raw(raw), Some(w)) => {
                let whole = Arc::new(crate::db::codec::decode(raw)?);
                kept.put(key, whole.clone());
                Arc::new(w.cut(&whole))
            }
            (Source::Raw(raw), None) => {
                // Kept too: the next answer of another shape (CSV, JSON, downsampled) or
                // the dashboard's first zoom window needs no second decoding.
                let whole = Arc::new(crate::db::codec::decode(raw)?);
                kept.put(key, whole.clone());
                whole
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn series(n: usize) -> Arc<StoredSeries> {
        Arc::new(StoredSeries {
            names: vec!["t_s".into()],
            columns: vec![(0..n).map(|k| k as f64).collect()],
        })
    }

    #[test]
    fn two_servers_keep_their_own_series_and_a_deletion_forgets_both_kinds() {
        let (a, b) = (DecodedSeries::default(), DecodedSeries::default());
        a.put("run:1".into(), series(10));
        a.put_recent("run:2".into(), series(10));
        assert!(a.get("run:1").is_some() && a.get("run:2").is_some());
        assert!(b.get("run:1").is_none(), "state of one server only");
        a.forget("run:1");
        a.forget("run:2");
        assert!(a.get("run:1").is_none() && a.get("run:2").is_none());
    }

    #[test]
    fn the_oldest_series_go_beyond_the_budget() {
        // 80 bytes each; four fit in 320.
        let kept = DecodedSeries::with_budgets(4 * 80, 0);
        for k in 0..5 {
            kept.put(format!("run:{k}"), series(10));
        }
        assert!(kept.get("run:0").is_none());
        assert!((1..5).all(|k| kept.get(&format!("run:{k}")).is_some()));
    }

    #[test]
    fn a_series_of_up_to_half_the_budget_stays_decoded_and_a_larger_one_does_not() {
        // A 1 M-sample run is ~1/3 of the 512 MB budget: kept for its next zoom window.
        let kept = DecodedSeries::with_budgets(1000 * 8, 0);
        kept.put("run:third".into(), series(333));
        assert!(kept.get("run:third").is_some());
        kept.put("run:half".into(), series(500));
        assert!(kept.get("run:half").is_some(), "half the budget is kept");
        kept.put("run:more".into(), series(501));
        assert!(kept.get("run:more").is_none(), "more than half is not");
        // The total stays within the budget: one more third pushes the oldest out.
        kept.put("run:next".into(), series(333));
        assert!(kept.get("run:third").is_none());
        assert!(kept.get("run:half").is_some() && kept.get("run:next").is_some());
    }
}
