//! Long jobs (issue 16 item 2): mode plans and voltage sweeps, queued in the `long_jobs`
//! table and run one at a time by one runner task on the long-work thread (`heavy`, nice
//! 15), so they never hold a simulation thread that runs need. Each has a time budget
//! (`--job-time-limit-s`), progress and cancel; a job a stopped process left running is
//! queued again at start. A `POST` waits for its job and answers as before (201 with the
//! plan or sweep, or the job's error with its status); with `?wait=false` it answers 202
//! at once and the client follows `GET .../{id}`.

use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use serde::{Deserialize, Serialize};
use serde_json::{Value, json};
use tokio::sync::{Notify, broadcast, watch};

use super::AbortOnDrop;
use crate::db::long_jobs::{self, ENERGY_PLAN, LongJobRow, MODE_PLAN, VOLTAGE_SWEEP};
use crate::error::ApiError;
use crate::jobs::JobContext;
use crate::model::watch::{Span, Watch};
use crate::planning::{ModePlanRequest, plan_watched};
use crate::pool::Budgeted;
use crate::simulation::{SimRequest, voltage_sweep_watched};

/// How often a running job's progress is written to the store.
const PROGRESS_EVERY: Duration = Duration::from_millis(250);
/// The runner looks for queued jobs at least this often (a safety net for the wake-up).
const POLL_EVERY: Duration = Duration::from_secs(1);

/// A voltage sweep's job input: every motion's resolved request and the voltages.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct VoltageSweepJob {
    pub motions: Vec<Motion>,
    pub voltages_v: Vec<f64>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Motion {
    /// The scenario's name, or `inline`.
    pub motion: String,
    pub request: SimRequest,
}

/// The job this process is running: its watch (progress, stop) and whether a client
/// cancelled it (else a stop is the time budget's).
struct Running {
    watch: Arc<Watch>,
    cancelled: AtomicBool,
}

/// The long jobs of this process: owned by `JobContext`.
pub struct LongJobs {
    running: Mutex<HashMap<String, Arc<Running>>>,
    wake: Notify,
    /// The id of every job that ended (done, failed or cancelled).
    ended: broadcast::Sender<String>,
}

impl Default for LongJobs {
    fn default() -> LongJobs {
        LongJobs {
            running: Mutex::default(),
            wake: Notify::new(),
            ended: broadcast::channel(256).0,
        }
    }
}

impl LongJobs {
    /// Tells the runner a job was queued.
    pub fn wake(&self) {
        self.wake.notify_one();
    }

    /// Ends of jobs from now on (subscribe before queueing, to miss none).
    pub fn subscribe(&self) -> broadcast::Receiver<String> {
        self.ended.subscribe()
    }

    /// Stops a running job at its next check; false when this process does not run it.
    pub fn cancel_running(&self, id: &str) -> bool {
        let running = self.lock().get(id).cloned();
        match running {
            Some(job) => {
                job.cancelled.store(true, Ordering::SeqCst);
                job.watch.cancel();
                true
            }
            None => false,
        }
    }

    /// The progress of a job this process runs, as the computation reports it (the store
    /// has it up to `PROGRESS_EVERY` later); None when it does not run it.
    pub fn progress_of(&self, id: &str) -> Option<f64> {
        self.lock().get(id).map(|job| job.watch.progress())
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, HashMap<String, Arc<Running>>> {
        self.running.lock().unwrap_or_else(|e| e.into_inner())
    }
}

/// Cancels a job: a queued one is marked cancelled, a running one is stopped (and then
/// marked by the runner). False when it had already ended.
pub async fn cancel(state: &JobContext, id: &str) -> Result<bool, ApiError> {
    // No holder: a cancel ends the job whichever instance runs it (on PostgreSQL that
    // instance sees it at its next lease renewal and stops).
    if long_jobs::finish(&state.db.writer, id, "cancelled", None, None).await? {
        // It was queued or running; a running one must also stop computing.
        state.long_jobs.cancel_running(id);
        state.long_jobs.ended.send(id.to_string()).ok();
        return Ok(true);
    }
    Ok(false)
}

/// Queues a job and wakes the runner; a 429 when `limit` jobs are already queued or
/// running (checked in the same statement as the insert).
pub async fn queue(
    state: &JobContext,
    id: &str,
    kind: &str,
    request: &str,
    limit: usize,
) -> Result<(), ApiError> {
    if !long_jobs::insert_within(&state.db.writer, id, kind, request, limit).await? {
        return Err(ApiError::QueueFull {
            limit,
            retry_after_s: 5,
        });
    }
    state.long_jobs.wake();
    Ok(())
}

/// Waits until job `id` ends and gives its answer (the stored plan or sweep) or its
/// error as it was raised. `ended` must have been subscribed before the job was queued.
/// Dropping the future (the client went away) cancels the job: it was asked for
/// synchronously, and nobody will read it.
pub async fn wait(
    state: &JobContext,
    id: &str,
    kind: &str,
    mut ended: broadcast::Receiver<String>,
) -> Result<Value, ApiError> {
    let mut guard = CancelUnlessEnded {
        state: state.clone(),
        id: id.to_string(),
        armed: true,
    };
    let mut shutdown = state.shutdown.clone();
    loop {
        let row = long_jobs::get(&state.db.reader, id, kind)
            .await?
            .ok_or_else(|| ApiError::not_found(kind_name(kind), id))?;
        if matches!(row.status.as_str(), "done" | "failed" | "cancelled") {
            guard.armed = false;
            return answer_of(state, &row).await;
        }
        tokio::select! {
            got = ended.recv() => match got {
                Ok(ended_id) if ended_id != id => continue,
                _ => {} // ours, or lagged/closed: read the row again
            },
            _ = tokio::time::sleep(POLL_EVERY) => {}
            // The job stays queued for the next start; the client is told to come back.
            _ = shutdown.wait_for(|s| *s) => {
                guard.armed = false;
                return Err(ApiError::ShuttingDown);
            }
        }
    }
}

struct CancelUnlessEnded {
    state: JobContext,
    id: String,
    armed: bool,
}

impl Drop for CancelUnlessEnded {
    fn drop(&mut self) {
        if self.armed {
            let (state, id) = (self.state.clone(), std::mem::take(&mut self.id));
            tokio::spawn(async move {
                if let Err(e) = cancel(&state, &id).await {
                    tracing::warn!(job = %id, error = %e, "an abandoned job was not cancelled");
                }
            });
        }
    }
}

/// A done job's stored answer, or its error (failed) as it was raised, or 409 cancelled.
async fn answer_of(state: &JobContext, row: &LongJobRow) -> Result<Value, ApiError> {
    match row.status.as_str() {
        "done" => stored_answer(state, &row.id, &row.kind)
            .await?
            .ok_or_else(|| ApiError::not_found(kind_name(&row.kind), &row.id)),
        "failed" => Err(stored_error(row.error.as_deref())),
        _ => Err(ApiError::Conflict {
            code: "cancelled",
            message: format!("the {} was cancelled", kind_name(&row.kind)),
            details: json!({ "id": row.id, "status": row.status }),
        }),
    }
}

/// The stored plan or sweep of a done job.
pub async fn stored_answer(
    state: &JobContext,
    id: &str,
    kind: &str,
) -> Result<Option<Value>, ApiError> {
    long_jobs::answer(&state.db.reader, id, kind)
        .await?
        .map(|text| serde_json::from_str(&text).map_err(|e| ApiError::Internal(e.into())))
        .transpose()
}

/// A job's view while it is not done: `{id, status, progress, attempts, created_at,
/// started_at, finished_at, error}`.
pub fn status_view(row: &LongJobRow) -> Value {
    let error = row
        .error
        .as_deref()
        .and_then(|e| serde_json::from_str::<Value>(e).ok())
        .map(|mut e| {
            if let Some(o) = e.as_object_mut() {
                o.remove("status");
            }
            e
        });
    json!({
        "id": row.id,
        "status": row.status,
        "progress": row.progress,
        "attempts": row.attempts,
        "created_at": row.created_at,
        "started_at": row.started_at,
        "finished_at": row.finished_at,
        "error": error,
    })
}

fn stored_error(text: Option<&str>) -> ApiError {
    let v: Value = text
        .and_then(|t| serde_json::from_str(t).ok())
        .unwrap_or(Value::Null);
    let status = v["status"]
        .as_u64()
        .and_then(|s| axum::http::StatusCode::from_u16(s as u16).ok())
        .unwrap_or(axum::http::StatusCode::INTERNAL_SERVER_ERROR);
    ApiError::WithStatus {
        status,
        code: v["code"].as_str().unwrap_or("job_failed").to_string(),
        message: v["message"]
            .as_str()
            .unwrap_or("the job failed")
            .to_string(),
        details: v.get("details").cloned().unwrap_or_else(|| json!({})),
    }
}

fn kind_name(kind: &str) -> &'static str {
    match kind {
        MODE_PLAN => "mode plan",
        ENERGY_PLAN => "energy plan",
        _ => "voltage sweep",
    }
}

/// Starts the runner: one task that claims queued jobs in order and runs each on the
/// long-work thread. It ends when `shutdown` turns true (a job still running then is
/// queued again at the next start).
pub fn spawn(
    state: &JobContext,
    mut shutdown: watch::Receiver<bool>,
) -> tokio::task::JoinHandle<()> {
    let state = state.clone();
    tokio::spawn(async move {
        loop {
            if *shutdown.borrow() {
                return;
            }
            match long_jobs::claim_next(&state.db.writer, state.queue.lease()).await {
                Ok(Some(row)) => {
                    tokio::select! {
                        _ = run_one(&state, row) => {}
                        _ = shutdown.wait_for(|s| *s) => return,
                    }
                }
                Ok(None) => {
                    tokio::select! {
                        _ = state.long_jobs.wake.notified() => {}
                        _ = tokio::time::sleep(POLL_EVERY) => {}
                        _ = shutdown.wait_for(|s| *s) => return,
                    }
                }
                Err(e) => {
                    tracing::error!(error = %e, "could not claim a long job");
                    tokio::time::sleep(POLL_EVERY).await;
                }
            }
        }
    })
}

async fn run_one(state: &JobContext, row: LongJobRow) {
    let running = Arc::new(Running {
        watch: Arc::new(Watch::default()),
        cancelled: AtomicBool::new(false),
    });
    state
        .long_jobs
        .lock()
        .insert(row.id.clone(), running.clone());
    // Writes the progress while it changes and, on a shared (PostgreSQL) store, renews
    // the job's lease at least every third of it; a lease found lost (a cancel from any
    // instance, or another instance took the job over) stops the computation.
    let progress = AbortOnDrop({
        let (state, id, running) = (state.clone(), row.id.clone(), running.clone());
        tokio::spawn(async move {
            let shared = state.db.store == crate::db::Store::Postgres;
            let renew_every = state.queue.lease / 3;
            let (mut last, mut renewed) = (-1.0, std::time::Instant::now());
            loop {
                tokio::time::sleep(PROGRESS_EVERY.min(renew_every)).await;
                let now = running.watch.progress();
                if now == last && !(shared && renewed.elapsed() >= renew_every) {
                    continue;
                }
                match long_jobs::renew_lease(&state.db.writer, &id, state.queue.lease(), now).await
                {
                    Ok(true) => (last, renewed) = (now, std::time::Instant::now()),
                    Ok(false) => {
                        tracing::info!(job = %id, "the long job is no longer this instance's: stopped");
                        running.cancelled.store(true, Ordering::SeqCst);
                        running.watch.cancel();
                        return;
                    }
                    // The store does not answer: keep computing, the next try may get through.
                    Err(e) => {
                        tracing::warn!(job = %id, error = %e, "writing a long job's progress failed")
                    }
                }
            }
        })
    });
    // Its memory from the process-wide budget (issue 30 item 1), as a run's: charged
    // before it allocates, held until it ends (done, failed or cancelled). It waits here,
    // `running` at progress 0 (its lease renewed), while other work holds the room.
    let need = memory_need(&row.kind, &row.request).saturating_mul(5) / 4;
    let waiting = running.clone();
    let Some(memory) = state
        .memory
        .charge_when_free(need.max(1 << 20), || {
            waiting.watch.is_cancelled() || *state.shutdown.borrow()
        })
        .await
    else {
        drop(progress);
        // Cancelled while it waited (a shutdown leaves it to be queued again at start).
        if running.cancelled.load(Ordering::SeqCst) {
            let lease = Some(state.queue.lease());
            if let Err(e) =
                long_jobs::finish(&state.db.writer, &row.id, "cancelled", None, lease).await
            {
                tracing::error!(job = %row.id, error = %e, "a long job's end could not be stored");
            }
        }
        state.long_jobs.lock().remove(&row.id);
        state.long_jobs.ended.send(row.id).ok();
        return;
    };
    let budget = state.config.job_time_limit();
    let (kind, id, request) = (row.kind.clone(), row.id.clone(), row.request.clone());
    let outcome = state
        .queue
        .heavy
        .run_budgeted_on(budget, running.watch.clone(), move |watch| {
            compute(&kind, &id, &request, watch)
        })
        .await;
    drop(progress);
    drop(memory);
    let stored = match outcome {
        Ok(Budgeted::Done(Ok(Some(answer)))) => long_jobs::finish_done(
            &state.db.writer,
            &row,
            state.queue.lease(),
            &answer.to_string(),
        )
        .await
        .map(|_| ()),
        Ok(Budgeted::Done(Ok(None))) if running.cancelled.load(Ordering::SeqCst) => {
            let lease = Some(state.queue.lease());
            long_jobs::finish(&state.db.writer, &row.id, "cancelled", None, lease)
                .await
                .map(|_| ())
        }
        Ok(Budgeted::Done(Ok(None))) | Ok(Budgeted::OverBudget) => {
            let e = ApiError::over_budget(kind_name(&row.kind), budget);
            fail(state, &row.id, &e).await
        }
        Ok(Budgeted::Done(Err(e))) => fail(state, &row.id, &e).await,
        Err(panicked) => fail(state, &row.id, &ApiError::Internal(panicked.into())).await,
    };
    if let Err(e) = stored {
        tracing::error!(job = %row.id, error = %e, "a long job's end could not be stored");
    }
    state.long_jobs.lock().remove(&row.id);
    state.long_jobs.ended.send(row.id).ok();
}

async fn fail(state: &JobContext, id: &str, e: &ApiError) -> sqlx::Result<()> {
    if let ApiError::Internal(cause) = e {
        tracing::error!(job = %id, error = ?cause, "a long job failed");
    }
    let object = e.to_object();
    let text = json!({
        "status": e.status().as_u16(),
        "code": object.code,
        "message": object.message,
        "details": object.details,
    })
    .to_string();
    let lease = Some(state.queue.lease());
    long_jobs::finish(&state.db.writer, id, "failed", Some(&text), lease)
        .await
        .map(|_| ())
}

/// What a long job holds in memory at once, bytes (issue 30 item 1), estimated from its
/// stored request as a run's series are (`run_request::estimated_bytes`): a voltage sweep
/// runs one dynamic run at a time, so its largest motion's; a mode plan one quasi-static
/// run of the whole path at a time; an energy plan its dynamic check (or a quasi-static
/// evaluation) of the path, stretched to its time budget when that is longer. 0 when the
/// request does not prepare: the job then fails with its own error, before allocating.
pub fn memory_need(kind: &str, request: &str) -> u64 {
    use crate::simulation::{ModelKind, prepare};
    let estimate = |r: &SimRequest| {
        prepare(r)
            .map(|p| {
                (
                    crate::run_request::estimated_bytes(&p),
                    p.trajectory.duration_s(),
                )
            })
            .ok()
    };
    match kind {
        VOLTAGE_SWEEP => serde_json::from_str::<VoltageSweepJob>(request)
            .ok()
            .and_then(|job| {
                job.motions
                    .iter()
                    .filter_map(|m| estimate(&m.request).map(|(b, _)| b))
                    .max()
            })
            .unwrap_or(0),
        MODE_PLAN => serde_json::from_str::<ModePlanRequest>(request)
            .ok()
            .and_then(|r| {
                estimate(&SimRequest {
                    robot: r.robot,
                    trajectory: r.trajectory,
                    model: Some(ModelKind::QuasiStatic),
                    friction: r.friction,
                    supply_v: r.supply_v,
                    sample_hz: r.sample_hz,
                    mode: None,
                    dynamic: None,
                })
            })
            .map_or(0, |(b, _)| b),
        ENERGY_PLAN => serde_json::from_str::<crate::optimal::PlanRequest>(request)
            .ok()
            .and_then(|r| {
                let model = if r.dynamic_check.unwrap_or(true) {
                    ModelKind::Dynamic
                } else {
                    ModelKind::QuasiStatic
                };
                let (bytes, duration_s) = estimate(&SimRequest {
                    robot: r.robot,
                    trajectory: r.path,
                    model: Some(model),
                    friction: r.friction,
                    supply_v: None,
                    sample_hz: r.sample_hz,
                    mode: None,
                    dynamic: None,
                })?;
                let stretch = match r.time_s {
                    Some(t) if duration_s > 0.0 && t > duration_s => t / duration_s,
                    _ => 1.0,
                };
                Some((bytes as f64 * stretch) as u64)
            })
            .unwrap_or(0),
        _ => 0,
    }
}

/// 422 `over_memory_budget` when a long job would hold more at once than the server's
/// per-job limit (`--job-memory-limit-mb`, at most the shared `--memory-budget-mb`):
/// checked at POST, before it is queued, as a run's series are.
pub fn check_memory(kind: &str, request: &str, limit_mb: f64) -> Result<(), ApiError> {
    let need = memory_need(kind, request);
    let limit = (limit_mb.max(0.0) * 1024.0 * 1024.0) as u64;
    if need <= limit {
        return Ok(());
    }
    Err(ApiError::Invalid {
        code: "over_memory_budget",
        message: format!(
            "sample_hz: this {} holds about {:.0} MiB at once (one run's series), more \
             than the server's {limit_mb} MiB per job (--job-memory-limit-mb); lower \
             sample_hz or shorten the path",
            kind_name(kind),
            need as f64 / (1024.0 * 1024.0)
        ),
        details: json!({
            "path": "sample_hz",
            "estimated_bytes": need,
            "limit_bytes": limit,
        }),
    })
}

/// Runs one job to its answer (`None`: stopped by its watch). On the long-work thread.
fn compute(kind: &str, id: &str, request: &str, watch: &Watch) -> Result<Option<Value>, ApiError> {
    let internal =
        |e: serde_json::Error| ApiError::Internal(anyhow::Error::new(e).context("a job"));
    match kind {
        MODE_PLAN => {
            let request: ModePlanRequest = serde_json::from_str(request).map_err(internal)?;
            let Some(plan) = plan_watched(&request, |f| watch.report(f), watch)? else {
                return Ok(None);
            };
            let mut v = serde_json::to_value(&plan).map_err(internal)?;
            v["id"] = json!(id);
            Ok(Some(v))
        }
        ENERGY_PLAN => {
            // MODEL.md 11 (server/optimal): the optimiser reports its progress and asks the
            // watch between pieces, so a cancel (or the time budget) stops it mid-front.
            let request: crate::optimal::PlanRequest =
                serde_json::from_str(request).map_err(internal)?;
            let Some(plan) =
                crate::optimal::optimise_cancellable(&request, &|f| watch.report(f), &|| {
                    watch.is_cancelled()
                })?
            else {
                return Ok(None);
            };
            if watch.is_cancelled() {
                return Ok(None);
            }
            let mut v = serde_json::to_value(&plan).map_err(internal)?;
            v["id"] = json!(id);
            v["status"] = json!("done");
            // The robot it was planned for: what a client needs to run the profile.
            v["robot"] = request.robot;
            // And how it was evaluated, so that a run of the profile is the same model run.
            v["friction"] = json!(request.friction);
            v["sample_hz"] = json!(
                request
                    .sample_hz
                    .unwrap_or(crate::simulation::DEFAULT_SAMPLE_HZ)
            );
            Ok(Some(v))
        }
        VOLTAGE_SWEEP => {
            let job: VoltageSweepJob = serde_json::from_str(request).map_err(internal)?;
            let count = job.motions.len().max(1) as f64;
            let mut motions = Vec::with_capacity(job.motions.len());
            for (i, m) in job.motions.iter().enumerate() {
                // The motion's share of the job: its points report within it.
                watch.set_span(Span::WHOLE.part(i, job.motions.len()));
                let points = voltage_sweep_watched(&m.request, &job.voltages_v, watch);
                watch.set_span(Span::WHOLE);
                let points = points.map_err(|e| {
                    // Paths of an inline document stay as they are; a scenario's are its own.
                    ApiError::from(if m.motion == "inline" {
                        e
                    } else {
                        e.prefixed(&format!("scenarios[{i}]"))
                    })
                })?;
                let Some(points) = points else {
                    return Ok(None);
                };
                watch.report((i + 1) as f64 / count);
                motions.push(json!({"motion": m.motion, "points": points}));
            }
            Ok(Some(
                json!({"id": id, "voltages_v": job.voltages_v, "motions": motions}),
            ))
        }
        other => Err(ApiError::Internal(anyhow::anyhow!(
            "unknown job kind {other}"
        ))),
    }
}
