//! The calibration jobs (issue 14): accepting one (its logs decoded, its problem built and
//! checked, its memory against the per-job budget), fitting it on the long-work thread,
//! storing what came of it, fitting again what a stopped process left unfinished, and on
//! PostgreSQL renewing leases and taking over a dead instance's fits. Each running fit's
//! stop switch and progress are shared by the task that runs it and the SSE stream that
//! follows it. The fits themselves are stored in the `calibrations` table.

use std::collections::HashMap;
use std::sync::atomic::AtomicBool;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use serde_json::{Value, json};
use tokio::sync::watch;

use crate::analysis::calibration::{self, CalibrationRequest, Monitor, Progress};
use crate::analysis::csvlog::ParsedLog;
use crate::db::calibrations as store;
use crate::db::{codec, experiments};
use crate::error::{ApiError, Result};
use crate::jobs::AbortOnDrop;
use crate::jobs::JobContext;
use crate::model::error::ModelError;
use crate::series::logs::trajectory_from_experiment;
use crate::series::stored::log_from_series;

/// Most calibrations queued or running at once in this process (429 beyond).
pub const MAX_ACTIVE: usize = 16;

/// A fit of this process: its stop switch and its progress.
pub struct Job {
    pub cancel: AtomicBool,
    pub progress: watch::Sender<Snapshot>,
}

impl Job {
    /// A fit not started yet: no progress, not cancelled.
    pub fn new() -> Job {
        Job {
            cancel: AtomicBool::new(false),
            progress: watch::channel(Snapshot {
                progress: None,
                finished: false,
            })
            .0,
        }
    }
}

impl Default for Job {
    fn default() -> Job {
        Job::new()
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Snapshot {
    pub progress: Option<Progress>,
    pub finished: bool,
}

/// The fits this process is running or about to run, by id: owned by `JobContext`, so
/// every server (and every test server in one process) has its own.
#[derive(Default)]
pub struct CalibrationJobs(Mutex<HashMap<String, Arc<Job>>>);

impl CalibrationJobs {
    pub fn lock(&self) -> std::sync::MutexGuard<'_, HashMap<String, Arc<Job>>> {
        self.0.lock().unwrap_or_else(|e| e.into_inner())
    }

    pub fn get(&self, id: &str) -> Option<Arc<Job>> {
        self.lock().get(id).cloned()
    }
}

/// Accepts a calibration: its cases' motions resolved, its logs decoded, its problem
/// built and checked (a bad case or parameter is a 422 now, not a failed fit later), its
/// memory charged against the per-job budget; then stored as queued and started. The id.
pub async fn submit(state: &JobContext, mut body: CalibrationRequest) -> Result<String> {
    // Counted before any log is decoded (issue 30 item 1: 5 000 cases grew past 4.8 GB).
    let max_cases = crate::model::limits::MAX_CALIBRATION_CASES;
    if body.cases.len() > max_cases {
        return Err(ApiError::invalid(
            "cases",
            format!(
                "has {} cases; at most {max_cases} are accepted",
                body.cases.len()
            ),
        ));
    }
    // A case's motion from a stored log's commanded columns, as a run takes it
    // (`trajectory.from_experiment`, API.md Runs): resolved to the trajectory document
    // now, so the stored request says what was fitted.
    for (i, case) in body.cases.iter_mut().enumerate() {
        let Some(doc) = case
            .trajectory
            .as_ref()
            .filter(|t| t.get("from_experiment").is_some())
        else {
            continue;
        };
        let robot = match &case.robot {
            Value::String(name) => crate::scenarios::find(name)
                .map(|s| s.robot.clone())
                .or_else(|| crate::catalogue::find_robot(name).map(|r| r.robot)),
            other => Some(other.clone()),
        };
        let trajectory = trajectory_from_experiment(state.series_store(), doc, robot.as_ref())
            .await
            .map_err(|e| e.prefixed(&format!("cases[{i}]")))?;
        case.trajectory = Some(trajectory);
    }
    let problem = problem_of(state, &body).await?;
    // A bad case or parameter is a 422 now, not a failed calibration later.
    let need = calibration::precheck_sized(&problem)?;
    // Its memory against the per-job budget, as a run's is (run_request::check_memory).
    let limit_mb = state.config.job_memory_limit_mb;
    let limit = (limit_mb.max(0.0) * 1024.0 * 1024.0) as u64;
    if need > limit {
        return Err(ApiError::Invalid {
            code: "over_memory_budget",
            message: format!(
                "cases: this calibration needs about {:.0} MiB (its logs, and a run's series \
                 and motion per case and thread), more than the server's {limit_mb} MiB per \
                 job (--job-memory-limit-mb); use fewer cases, a lower sample_hz or fewer \
                 options.threads",
                need as f64 / (1024.0 * 1024.0)
            ),
            details: serde_json::json!({
                "path": "cases",
                "estimated_bytes": need,
                "limit_bytes": limit,
            }),
        });
    }
    // And against the memory all work shares (issue 30 item 1), held until the fit ends
    // or is cancelled: queued fits hold their decoded logs too.
    let memory = state
        .memory
        .charge(need, crate::jobs::memory::REQUEST_WAIT)
        .await?;
    let id = uuid::Uuid::now_v7().to_string();
    let job = {
        let mut all = state.calibrations.lock();
        if all.len() >= MAX_ACTIVE {
            return Err(ApiError::QueueFull {
                limit: MAX_ACTIVE,
                retry_after_s: 5,
            });
        }
        let job = Arc::new(Job::new());
        all.insert(id.clone(), job.clone());
        job
    };
    let request = serde_json::to_string(&body).map_err(|e| ApiError::Internal(e.into()))?;
    if let Err(e) = store::insert(
        &state.db.writer,
        &id,
        body.label.as_deref(),
        &request,
        state.queue.lease(),
    )
    .await
    {
        state.calibrations.lock().remove(&id);
        return Err(e.into());
    }
    tokio::spawn(execute(state.clone(), id.clone(), job, problem, memory));
    Ok(id)
}

/// The fit a request asks for: the logs its cases name, decoded, and the problem built
/// from them (at a POST, and again for a calibration a stopped process left unfinished).
async fn problem_of(state: &JobContext, body: &CalibrationRequest) -> Result<calibration::Problem> {
    // The logs the cases name, decoded on a simulation thread.
    let mut logs: HashMap<String, ParsedLog> = HashMap::new();
    for (path, id) in body.experiment_ids() {
        if logs.contains_key(&id) {
            continue;
        }
        let row = experiments::get(&state.db.reader, &id)
            .await?
            .ok_or_else(|| ApiError::NotFound {
                code: "not_found",
                message: format!("no experiment with id `{id}`"),
                details: json!({ "path": path, "id": id }),
            })?;
        let raw = experiments::load_raw(&state.db.reader, row.seq).await?;
        let log = state
            .queue
            .sims
            .run(move || codec::decode(raw).map(log_from_series))
            .await
            .map_err(|e| ApiError::Internal(e.into()))?
            .map_err(ApiError::Internal)?;
        logs.insert(id, log);
    }
    let problem = body.into_problem(|kind, name, path| match kind {
        "experiment" => logs
            .get(name)
            .cloned()
            .ok_or_else(|| ModelError::invalid(path, "the experiment was not loaded")),
        _ => Err(ModelError::invalid(
            path,
            "a log file is read by the command line only; upload it and give `experiment_id`",
        )),
    })?;
    Ok(problem)
}

/// Calibrations a stopped process left queued or running are fitted again from their
/// stored request (a fit always gives the same answer): nothing accepted is lost.
pub async fn resume_unfinished(state: &JobContext) -> anyhow::Result<usize> {
    let unfinished = store::requeue_unfinished(&state.db.writer).await?;
    let count = unfinished.len();
    fit_again(state, unfinished).await?;
    Ok(count)
}

/// Starts fitting queued calibrations `(id, request)` in this process, from their stored
/// request; one whose log was deleted since fails.
async fn fit_again(state: &JobContext, queued: Vec<(String, String)>) -> anyhow::Result<()> {
    for (id, request) in queued {
        let outcome = async {
            let body: CalibrationRequest = serde_json::from_str(&request).map_err(|e| {
                ApiError::Internal(anyhow::Error::new(e).context("a stored calibration"))
            })?;
            problem_of(state, &body).await
        }
        .await;
        match outcome {
            Ok(problem) => {
                let job = Arc::new(Job::new());
                state.calibrations.lock().insert(id.clone(), job.clone());
                let need = calibration::precheck_sized(&problem).unwrap_or(0);
                let state = state.clone();
                tokio::spawn(async move {
                    // Fitted again once the shared budget has room for it.
                    let cancel = job.clone();
                    let memory = state
                        .memory
                        .charge_when_free(need, || {
                            cancel.cancel.load(std::sync::atomic::Ordering::Relaxed)
                        })
                        .await;
                    match memory {
                        Some(memory) => execute(state, id, job, problem, memory).await,
                        None => execute_cancelled(&state, &id, &job).await,
                    }
                });
            }
            Err(e) => {
                // A log it names was deleted since: it cannot be fitted again.
                let error = serde_json::to_string(&e.to_object())?;
                let lease = Some(state.queue.lease());
                store::finish(&state.db.writer, &id, "failed", None, Some(&error), lease).await?;
            }
        }
    }
    Ok(())
}

/// A calibration cancelled before it had memory to run: stored cancelled.
async fn execute_cancelled(state: &JobContext, id: &str, job: &Arc<Job>) {
    let lease = Some(state.queue.lease());
    if let Err(e) = store::finish(&state.db.writer, id, "cancelled", None, None, lease).await {
        tracing::error!(calibration = %id, error = ?e, "calibration could not be stored");
    }
    job.progress.send_modify(|s| s.finished = true);
    state.calibrations.lock().remove(id);
}

/// Runs one calibration to its end and stores what came of it; its share of the memory
/// budget goes back as soon as the fit stops (done, failed or cancelled).
async fn execute(
    state: JobContext,
    id: String,
    job: Arc<Job>,
    problem: calibration::Problem,
    memory: crate::jobs::memory::Charge,
) {
    let outcome = run_job(&state, &id, &job, problem, memory).await;
    if let Err(e) = outcome {
        tracing::error!(calibration = %id, error = ?e, "calibration could not be stored");
    }
    job.progress.send_modify(|s| s.finished = true);
    state.calibrations.lock().remove(&id);
}

async fn run_job(
    state: &JobContext,
    id: &str,
    job: &Arc<Job>,
    problem: calibration::Problem,
    memory: crate::jobs::memory::Charge,
) -> anyhow::Result<()> {
    if !store::start(&state.db.writer, id, state.queue.lease()).await? {
        return Ok(()); // cancelled while queued
    }
    let _renewal = AbortOnDrop(tokio::spawn(renew_lease(
        state.clone(),
        id.to_string(),
        job.clone(),
    )));
    let worker_job = job.clone();
    // On the long-work thread (nice 15), as mode plans and voltage sweeps: a fit of
    // hundreds of model runs never holds a thread that runs need (issue 16 item 2).
    let answer = state
        .queue
        .heavy
        .run(move || {
            let job = worker_job;
            let on_progress = |p: Progress| {
                job.progress.send_modify(|s| s.progress = Some(p));
            };
            let monitor = Monitor {
                on_progress: &on_progress,
                cancel: &job.cancel,
            };
            calibration::calibrate(&problem, &monitor)
        })
        .await;
    // The problem (its logs) and the fit's runs are freed with the thread's closure.
    drop(memory);
    let progress = job
        .progress
        .borrow()
        .progress
        .and_then(|p| serde_json::to_string(&p).ok());
    if let Some(p) = &progress {
        store::set_progress(&state.db.writer, id, p).await?;
    }
    // Only while the fit is still this instance's (PostgreSQL): one taken over after this
    // instance stalled past its lease is stored by the instance that took it.
    let lease = Some(state.queue.lease());
    match answer {
        Ok(Ok(Some(result))) => {
            let text = serde_json::to_string(&result)?;
            store::finish(&state.db.writer, id, "done", Some(&text), None, lease).await?;
        }
        Ok(Ok(None)) => {
            store::finish(&state.db.writer, id, "cancelled", None, None, lease).await?;
        }
        Ok(Err(e)) => {
            let error = serde_json::to_string(&ApiError::from(e).to_object())?;
            store::finish(&state.db.writer, id, "failed", None, Some(&error), lease).await?;
        }
        Err(panicked) => {
            tracing::error!(calibration = %id, "the calibration panicked");
            let error = json!({"code": "internal", "message": panicked.to_string(), "details": {}});
            store::finish(
                &state.db.writer,
                id,
                "failed",
                None,
                Some(&error.to_string()),
                lease,
            )
            .await?;
        }
    }
    Ok(())
}

/// On a shared (PostgreSQL) store, renews a running fit's lease with its progress every
/// third of the lease (at most every second); a fit found no longer this instance's
/// (cancelled from another instance, or taken over) is stopped.
async fn renew_lease(state: JobContext, id: String, job: Arc<Job>) {
    // SQLite: one server per file; the live job serves the progress and the fit's end
    // stores it, so there is nothing to renew or write meanwhile.
    if state.db.store == crate::db::Store::Sqlite {
        return;
    }
    let every = (state.queue.lease / 3).min(Duration::from_secs(1));
    let renew = || {
        let progress = job
            .progress
            .borrow()
            .progress
            .and_then(|p| serde_json::to_string(&p).ok());
        let (state, id) = (&state, &id);
        async move {
            let lease = state.queue.lease();
            store::renew_lease(&state.db.writer, id, lease, progress.as_deref()).await
        }
    };
    let failed =
        |e| tracing::warn!(calibration = %id, error = %e, "renewing a calibration's lease failed");
    crate::db::lease::renew_until_lost(every, renew, failed).await;
    tracing::info!(calibration = %id, "the calibration is no longer this instance's: stopped");
    job.cancel.store(true, std::sync::atomic::Ordering::Relaxed);
}

/// On a shared (PostgreSQL) store: every quarter lease (0.2 to 5 s), takes over the
/// calibrations whose instance died (their lease ran out) and fits them here, from their
/// stored request. Runs until shutdown.
pub fn spawn_take_over(state: &JobContext) -> tokio::task::JoinHandle<()> {
    let state = state.clone();
    tokio::spawn(async move {
        let period = crate::jobs::shared::period(state.queue.lease);
        let error = crate::jobs::shared::worker_lost_error(&state, "calibration", None);
        let mut shutdown = state.shutdown.clone();
        loop {
            tokio::select! {
                _ = tokio::time::sleep(period) => {}
                _ = shutdown.wait_for(|s| *s) => return,
            }
            let taken = store::take_over_expired(
                &state.db.writer,
                state.queue.lease(),
                state.queue.max_attempts,
                &error,
            )
            .await;
            match taken {
                Ok(taken) => {
                    for (id, _) in &taken {
                        tracing::warn!(calibration = %id, "a calibration's lease ran out (its instance stopped): fitted here");
                    }
                    if let Err(e) = fit_again(&state, taken).await {
                        tracing::error!(error = %e, "a taken-over calibration could not be started");
                    }
                }
                Err(e) => {
                    tracing::warn!(error = %e, "looking for expired calibration leases failed")
                }
            }
        }
    })
}
