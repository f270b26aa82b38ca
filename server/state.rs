//! What every handler and worker shares.

use std::sync::Arc;

use tokio::sync::watch;

use crate::config::ServeConfig;
use crate::db::Db;
use crate::jobs::Queue;
use crate::jobs::intake::Intake;
use crate::series::answers::SeriesCache;
use crate::series::decoded::DecodedSeries;

#[derive(Clone)]
pub struct AppState {
    pub db: Db,
    pub queue: Arc<Queue>,
    pub config: Arc<ServeConfig>,
    /// Writes submitted runs in batches.
    pub intake: Intake,
    /// Rendered series of done runs (they never change).
    pub series_cache: Arc<SeriesCache>,
    /// Series kept decoded in memory: for zoom windows and the runs workers just computed.
    pub decoded: Arc<DecodedSeries>,
    /// Rendered figures of done runs, comparisons, logs and validations.
    pub figures: Arc<crate::series::figures::FigureCache>,
    /// Tokens, `Host`/`Origin` policy, write rate, storage quota (security.rs).
    pub guard: Arc<crate::security::Guard>,
    /// The calibrations this process is fitting: their stop switches and progress.
    pub calibrations: Arc<crate::jobs::calibrations::CalibrationJobs>,
    /// The mode plan or voltage sweep this process is running (jobs/long.rs).
    pub long_jobs: Arc<crate::jobs::long::LongJobs>,
    /// The memory concurrent uploads, runs and calibrations share (jobs/memory.rs).
    pub memory: Arc<crate::jobs::memory::MemoryBudget>,
    /// Turns true when the server starts shutting down (SSE streams end, workers stop).
    pub shutdown: watch::Receiver<bool>,
}

impl AppState {
    /// The pieces the job runners use.
    pub fn jobs(&self) -> crate::jobs::JobContext {
        crate::jobs::JobContext {
            db: self.db.clone(),
            queue: self.queue.clone(),
            config: self.config.clone(),
            series_cache: self.series_cache.clone(),
            decoded: self.decoded.clone(),
            calibrations: self.calibrations.clone(),
            long_jobs: self.long_jobs.clone(),
            memory: self.memory.clone(),
            shutdown: self.shutdown.clone(),
        }
    }

    /// The pieces the series layer reads from.
    pub fn series_store(&self) -> crate::series::SeriesStore<'_> {
        crate::series::SeriesStore {
            db: &self.db,
            decoded: &self.decoded,
            sims: &self.queue.sims,
        }
    }

    /// After a run's deletion is committed: its cached answers and decoded series go too.
    pub fn forget_run(&self, id: &str) {
        crate::series::forget_run(&self.series_cache, &self.decoded, id);
    }
}
