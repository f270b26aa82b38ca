//! The series layer, below the routes and beside the store: what runs, logs and
//! validations are served as. The stored codec lives in `db::codec`; here are the
//! one answer of a series route ([`answer`]: runs, logs and validations alike), the
//! decoded series kept in memory ([`decoded`]), the cache of rendered answers
//! ([`answers`]) with their byte budget ([`lru`]), time windows ([`window`]), downsampling
//! ([`downsample`]), the derived energy column ([`energy`]), the CSV encoding ([`csv`]) the answers built from them ([`encode`]) and a validation's two sides
//! aligned again ([`aligned`]). Both caches are owned by `AppState`
//! (no process-wide state), as is the cache of rendered figures ([`figures`]), and routes, workers and figures use them alike.

pub mod aligned;
pub mod answer;
pub mod answers;
pub mod csv;
pub mod decoded;
pub mod downsample;
pub mod encode;
pub mod energy;
pub mod extremes;
pub mod figures;
pub mod logs;
pub mod lru;
pub mod stored;
pub mod window;

/// What the series layer reads a stored series from: the store, the series it keeps
/// decoded, and the simulation threads that decode (or recompute) one. Pieces, not the
/// whole `AppState`: the series layer sits below the state (`AppState::series_store`).
#[derive(Clone, Copy)]
pub struct SeriesStore<'a> {
    pub db: &'a crate::db::Db,
    pub decoded: &'a std::sync::Arc<decoded::DecodedSeries>,
    pub sims: &'a crate::pool::SimPool,
}

/// After a run's deletion is committed: its rendered answers and its decoded series go
/// (the handlers through `AppState`, the shared queue's listener through `JobContext`).
pub fn forget_run(answers: &answers::SeriesCache, decoded: &decoded::DecodedSeries, id: &str) {
    answers.forget(id);
    decoded.forget(&format!("run:{id}"));
}
