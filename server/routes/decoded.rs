//! Decoded series kept in memory: for zoom windows (a plot that pans asks for a new
//! window on every move; decoding a 600 000-sample log again each time costs more than
//! the window itself), for the other answers of a series decoded once, and for the
//! series workers have just computed. A stored series never changes (runs and logs are
//! immutable once written), and entries are keyed by the public UUID. A committed
//! deletion forgets its entry ([`forget`]); before reading here, a run's route checks the
//! run is done (the series cache's memo, which the deletion forgets too, or the database)
//! and a log's route finds the log in the database. The oldest entries go beyond a byte
//! budget.

use std::sync::{Arc, Mutex, OnceLock};

use super::lru::ByteLru;
use crate::db::series::StoredSeries;

/// Series decoded for a window or an answer.
const WINDOWS_BUDGET_BYTES: usize = 512 << 20;
/// Series that workers have just computed: the run a dashboard opens next, in memory
/// before anyone asks (about 47 runs of 10 000 samples).
const RECENT_BUDGET_BYTES: usize = 64 << 20;

struct Caches {
    windows: ByteLru<String, Arc<StoredSeries>>,
    recent: ByteLru<String, Arc<StoredSeries>>,
}

fn caches() -> std::sync::MutexGuard<'static, Caches> {
    static CACHE: OnceLock<Mutex<Caches>> = OnceLock::new();
    CACHE
        .get_or_init(|| {
            Mutex::new(Caches {
                windows: ByteLru::new(WINDOWS_BUDGET_BYTES, size_of),
                recent: ByteLru::new(RECENT_BUDGET_BYTES, size_of),
            })
        })
        .lock()
        .unwrap_or_else(|e| e.into_inner())
}

fn size_of(series: &Arc<StoredSeries>) -> usize {
    series.columns.iter().map(|c| c.len() * 8).sum()
}

/// The decoded series under `key` (`run:ID`, `experiment:ID`), if kept.
pub fn get(key: &str) -> Option<Arc<StoredSeries>> {
    let caches = caches();
    caches.windows.get(key).or_else(|| caches.recent.get(key))
}

/// Keeps `series` (decoded for a window) under `key`.
pub fn put(key: String, series: Arc<StoredSeries>) {
    caches().windows.put(key, series);
}

/// Keeps a series a worker has just computed and stored under `key`.
pub fn put_recent(key: String, series: Arc<StoredSeries>) {
    caches().recent.put(key, series);
}

/// Forgets `key` (after its series was deleted).
pub fn forget(key: &str) {
    let mut caches = caches();
    caches.windows.remove_where(|k| k == key);
    caches.recent.remove_where(|k| k == key);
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
        Ok(Arc::unwrap_or_clone(self.shared(key, window)?))
    }

    /// [`series`](Self::series), shared: a whole series kept in memory is not copied.
    pub fn shared(
        self,
        key: String,
        window: Option<super::figures::Window>,
    ) -> crate::error::Result<Arc<StoredSeries>> {
        Ok(match (self, window) {
            (Source::Shared(s), Some(w)) => Arc::new(w.cut(&s)),
            (Source::Shared(s), None) => s,
            (Source::Raw(raw), Some(w)) => {
                let whole = Arc::new(crate::db::series::decode(raw)?);
                put(key, whole.clone());
                Arc::new(w.cut(&whole))
            }
            (Source::Raw(raw), None) => {
                // Kept too: the next answer of another shape (CSV, JSON, downsampled) or
                // the dashboard's first zoom window needs no second decoding.
                let whole = Arc::new(crate::db::series::decode(raw)?);
                put(key, whole.clone());
                whole
            }
        })
    }
}
