//! The job queue and the worker pool. The queue itself is the `runs` table; this module
//! keeps the counts that bound it (429 when full), wakes workers when work arrives and
//! broadcasts run events to SSE clients.

pub mod calibrations;
pub mod intake;
pub mod long;
pub mod memory;
pub mod shared;
pub mod worker;

use std::collections::HashMap;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

use tokio::sync::{Notify, broadcast};

use crate::error::ApiError;
use crate::model::watch::Watch;

/// Something that happened to a run, for `GET /api/runs/{id}/events`.
#[derive(Debug, Clone, PartialEq)]
pub struct RunEvent {
    pub run_id: String,
    pub kind: EventKind,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum EventKind {
    Running,
    Progress(f64),
    Done,
    Failed,
    Cancelled,
    Queued,
}

/// Most queued sweep runs at once (all sweeps together), by default.
pub const DEFAULT_SWEEP_QUEUE_LIMIT: usize = 200_000;

/// What the job runners (the workers, the long-job runner, the calibrations, the shared
/// queue's listener and ticker) use: the pieces, not the whole `AppState`, so that the
/// jobs layer sits below the state (`AppState::jobs` makes one; every field is shared).
#[derive(Clone)]
pub struct JobContext {
    pub db: crate::db::Db,
    pub queue: Arc<Queue>,
    pub config: Arc<crate::config::ServeConfig>,
    /// Rendered series of done runs: a worker forgets a rerun's, the listener a deleted one's.
    pub series_cache: Arc<crate::series::answers::SeriesCache>,
    /// Series kept decoded: a worker keeps the one it just computed.
    pub decoded: Arc<crate::series::decoded::DecodedSeries>,
    /// The calibrations this process is fitting: their stop switches and progress.
    pub calibrations: Arc<calibrations::CalibrationJobs>,
    /// The mode plan or voltage sweep this process is running.
    pub long_jobs: Arc<long::LongJobs>,
    /// The memory concurrent uploads, runs and calibrations share.
    pub memory: Arc<memory::MemoryBudget>,
    /// Turns true when the server starts shutting down.
    pub shutdown: tokio::sync::watch::Receiver<bool>,
}

impl JobContext {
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

pub struct Queue {
    /// Runs with status `queued` (the bounded part).
    queued: AtomicUsize,
    /// Queued runs of parameter sweeps, bounded apart (`sweep_limit`): a sweep never
    /// fills the room interactive runs need.
    sweep_queued: AtomicUsize,
    pub sweep_limit: usize,
    /// Runs a worker of this process is executing.
    running: AtomicUsize,
    pub limit: usize,
    pub workers: usize,
    wake: Notify,
    events: broadcast::Sender<RunEvent>,
    /// Simulated samples per second of wall time, a moving estimate used to report the
    /// progress of a running run (the core reports none while it runs).
    samples_per_s: Mutex<f64>,
    /// The threads that run the simulations.
    pub sims: crate::pool::SimPool,
    /// The thread of long synchronous work (voltage sweeps, mode plans), apart from the
    /// simulation threads so that heavy requests never make runs wait (issue 16).
    pub heavy: crate::pool::SimPool,
    /// The progress and stop switch of each run a worker of this process is executing.
    watches: Mutex<HashMap<String, Arc<Watch>>>,
    /// This instance's id: the holder of the leases it takes on a shared queue.
    pub instance: String,
    /// How long a claim on a shared (PostgreSQL) queue lasts without a renewal.
    pub lease: std::time::Duration,
    /// Claims a run may have whose lease ran out before it fails.
    pub max_attempts: i64,
    /// Each sweep's time per run on a simulation thread so far (a moving estimate, s):
    /// how many of its runs a worker claims at once ([`Queue::sweep_batch`]).
    sweep_run_s: Mutex<HashMap<String, f64>>,
}

/// The work a batch of sweep runs holds at most, as its sweep's runs were timed so far:
/// an interactive run queued behind it waits at most about this long for a thread, and
/// the runs of a batch wait as long in `running` before they compute.
pub const SWEEP_BATCH_S: f64 = 0.05;

impl Queue {
    pub fn new(limit: usize, workers: usize, queued_now: usize) -> Queue {
        Queue {
            queued: AtomicUsize::new(queued_now),
            sweep_queued: AtomicUsize::new(0),
            sweep_limit: DEFAULT_SWEEP_QUEUE_LIMIT,
            running: AtomicUsize::new(0),
            limit,
            workers,
            wake: Notify::new(),
            events: broadcast::channel(4096).0,
            samples_per_s: Mutex::new(2.0e6),
            sims: crate::pool::SimPool::new(workers),
            heavy: crate::pool::SimPool::with_nice("heavy", 1, crate::pool::HEAVY_NICE),
            watches: Mutex::new(HashMap::new()),
            instance: uuid::Uuid::now_v7().to_string(),
            lease: std::time::Duration::from_secs(30),
            max_attempts: 3,
            sweep_run_s: Mutex::new(HashMap::new()),
        }
    }

    /// Sets the lease of claims on a shared queue and the attempts before a run fails.
    pub fn with_lease(mut self, lease_s: f64, max_attempts: i64) -> Queue {
        self.lease = std::time::Duration::from_secs_f64(lease_s.clamp(0.1, 86_400.0));
        self.max_attempts = max_attempts.max(1);
        self
    }

    /// The lease this instance takes on the runs it claims.
    pub fn lease(&self) -> crate::db::lease::Lease<'_> {
        crate::db::lease::Lease {
            holder: &self.instance,
            seconds: self.lease.as_secs_f64(),
        }
    }

    /// Sets the queued counts to the store's (a shared queue: other instances claim and
    /// queue runs too, so this process's own bookkeeping drifts).
    pub fn resync(&self, queued: usize, sweep_queued: usize) {
        self.queued.store(queued, Ordering::SeqCst);
        self.sweep_queued.store(sweep_queued, Ordering::SeqCst);
    }

    /// How many runs of sweep `id` to claim at once: [`SWEEP_BATCH_S`] of its runs as
    /// timed so far, between 1 and `max`; 1 until one of them has been timed.
    pub fn sweep_batch(&self, id: &str, max: usize) -> usize {
        let per_run_s = self
            .sweep_run_s
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .get(id)
            .copied();
        match per_run_s {
            Some(s) if s > 0.0 => ((SWEEP_BATCH_S / s) as usize).clamp(1, max.max(1)),
            Some(_) => max.max(1),
            None => 1,
        }
    }

    /// A run of sweep `id` took `seconds` on its thread (the mean of a batch's).
    fn observe_sweep_run(&self, id: &str, seconds: f64) {
        let mut map = self.sweep_run_s.lock().unwrap_or_else(|e| e.into_inner());
        // Sweeps come and go: the estimates of finished ones need not stay.
        if map.len() >= 256 && !map.contains_key(id) {
            map.clear();
        }
        let s = map.entry(id.to_string()).or_insert(seconds);
        // The slower of the two counts fully at once: a batch never holds much more than
        // its target even when the sweep's runs get longer.
        *s = if seconds > *s {
            seconds
        } else {
            0.7 * *s + 0.3 * seconds
        };
    }

    fn watches(&self) -> std::sync::MutexGuard<'_, HashMap<String, Arc<Watch>>> {
        self.watches.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// A worker starts executing run `id`: its watch, listed until the worker is done.
    fn watch(&self, id: &str) -> Arc<Watch> {
        let watch = Arc::new(Watch::default());
        self.watches().insert(id.to_string(), watch.clone());
        watch
    }

    fn unwatch(&self, id: &str) {
        self.watches().remove(id);
    }

    /// Stops run `id` at its next sample if a worker of this process is executing it (its
    /// status is already `cancelled` in the table: the worker drops what it computed).
    pub fn interrupt(&self, id: &str) {
        if let Some(watch) = self.watches().get(id) {
            watch.cancel();
        }
    }

    pub fn queued(&self) -> usize {
        self.queued.load(Ordering::SeqCst)
    }

    pub fn running(&self) -> usize {
        self.running.load(Ordering::SeqCst)
    }

    /// Makes room for `n` more queued runs, all or none; 429 when they do not fit.
    pub fn reserve(&self, n: usize) -> Result<(), ApiError> {
        self.queued
            .fetch_update(Ordering::SeqCst, Ordering::SeqCst, |q| {
                (q + n <= self.limit).then_some(q + n)
            })
            .map(|_| ())
            .map_err(|_| ApiError::QueueFull {
                limit: self.limit,
                retry_after_s: self.retry_after_s(),
            })
    }

    /// Gives back room: a reservation not used, or a queued run cancelled or deleted.
    pub fn release(&self, n: usize) {
        let _ = self
            .queued
            .fetch_update(Ordering::SeqCst, Ordering::SeqCst, |q| {
                Some(q.saturating_sub(n))
            });
    }

    /// Sets the sweep runs' room and how many are queued now (at start).
    pub fn with_sweeps(mut self, limit: usize, queued_now: usize) -> Queue {
        self.sweep_limit = limit;
        self.sweep_queued = AtomicUsize::new(queued_now);
        self
    }

    pub fn sweep_queued(&self) -> usize {
        self.sweep_queued.load(Ordering::SeqCst)
    }

    /// Makes room for a sweep's `n` runs, all or none; 429 when they do not fit.
    pub fn reserve_sweep(&self, n: usize) -> Result<(), ApiError> {
        self.sweep_queued
            .fetch_update(Ordering::SeqCst, Ordering::SeqCst, |q| {
                (q + n <= self.sweep_limit).then_some(q + n)
            })
            .map(|_| ())
            .map_err(|_| ApiError::QueueFull {
                limit: self.sweep_limit,
                retry_after_s: self.retry_after_s(),
            })
    }

    /// Gives back room of sweep runs.
    pub fn release_sweep(&self, n: usize) {
        let _ = self
            .sweep_queued
            .fetch_update(Ordering::SeqCst, Ordering::SeqCst, |q| {
                Some(q.saturating_sub(n))
            });
    }

    /// Gives back the room of one run, interactive or of a sweep.
    pub fn release_run(&self, sweep: bool) {
        if sweep {
            self.release_sweep(1)
        } else {
            self.release(1)
        }
    }

    /// A worker took a queued run (`sweep`: one of a sweep).
    fn claimed(&self, sweep: bool) {
        self.release_run(sweep);
        self.running.fetch_add(1, Ordering::SeqCst);
    }

    fn finished(&self) {
        self.running.fetch_sub(1, Ordering::SeqCst);
    }

    /// Wakes a worker: new runs are in the table.
    pub fn notify(&self, runs: usize) {
        for _ in 0..runs.min(self.workers.max(1)) {
            self.wake.notify_one();
        }
    }

    pub fn subscribe(&self) -> broadcast::Receiver<RunEvent> {
        self.events.subscribe()
    }

    pub fn publish(&self, run_id: &str, kind: EventKind) {
        // No subscriber is the common case and not an error.
        let _ = self.events.send(RunEvent {
            run_id: run_id.to_string(),
            kind,
        });
    }

    fn retry_after_s(&self) -> u64 {
        1
    }

    fn samples_per_s(&self) -> f64 {
        *self.samples_per_s.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn observe_rate(&self, samples: usize, seconds: f64) {
        if seconds > 1e-4 && samples > 0 {
            let mut rate = self.samples_per_s.lock().unwrap_or_else(|e| e.into_inner());
            *rate = 0.8 * *rate + 0.2 * (samples as f64 / seconds);
        }
    }
}

/// Aborts a task when dropped: a helper task (progress writer, lease renewal) that must
/// not outlive the work it serves, however that work ends.
pub struct AbortOnDrop(pub tokio::task::JoinHandle<()>);

impl Drop for AbortOnDrop {
    fn drop(&mut self) {
        self.0.abort();
    }
}
