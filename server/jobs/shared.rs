//! A queue several instances share (PostgreSQL, issue 18 item 2): what each instance
//! runs beside its workers. A listener (`LISTEN`) wakes the workers when any instance
//! queues a run, passes every run's changes to this instance's SSE streams, stops a run
//! this instance computes when another cancels it, and forgets what memory keeps of a run
//! or log another instance deleted. A ticker takes back runs and long jobs whose lease
//! ran out (their instance died) and keeps the queued counts (429 and health) equal to
//! the store's.

use std::time::Duration;

use serde_json::json;
use sqlx::postgres::PgListener;
use tokio::sync::watch;
use tokio::task::JoinHandle;

use super::EventKind;
use crate::db::{long_jobs, runs};
use crate::jobs::JobContext;

/// Starts the listener and the ticker; both stop when `shutdown` turns true.
pub fn spawn(state: &JobContext, shutdown: watch::Receiver<bool>) -> Vec<JoinHandle<()>> {
    vec![
        tokio::spawn(listen(state.clone(), shutdown.clone())),
        tokio::spawn(tick(state.clone(), shutdown)),
    ]
}

async fn listen(state: JobContext, mut shutdown: watch::Receiver<bool>) {
    let mut listener = loop {
        match connect(&state.config.db).await {
            Ok(l) => break l,
            Err(e) => {
                tracing::warn!(error = %e, "LISTEN failed; the workers poll meanwhile");
                tokio::select! {
                    _ = tokio::time::sleep(Duration::from_secs(2)) => {}
                    _ = shutdown.changed() => return,
                }
            }
        }
    };
    loop {
        let note = tokio::select! {
            note = listener.try_recv() => note,
            _ = shutdown.changed() => return,
        };
        match note {
            Ok(Some(n)) => on_notification(&state, n.channel(), n.payload()),
            // The connection was lost (and is made again by the next call): whatever was
            // said meanwhile is lost, so look at the queue, and look runs up again before
            // answering from memory (decoded series are only read once a run is found).
            Ok(None) => {
                tracing::warn!("the LISTEN connection was lost; reconnecting");
                state.queue.notify(state.queue.workers);
                state.series_cache.forget_all();
            }
            Err(e) => {
                tracing::warn!(error = %e, "LISTEN failed; retrying");
                tokio::time::sleep(Duration::from_millis(500)).await;
            }
        }
    }
}

async fn connect(url: &str) -> sqlx::Result<PgListener> {
    let mut listener = PgListener::connect(url).await?;
    listener
        .listen_all(["omnisim_queue", "omnisim_runs", "omnisim_experiments"])
        .await?;
    Ok(listener)
}

fn on_notification(state: &JobContext, channel: &str, payload: &str) {
    match channel {
        "omnisim_queue" => state.queue.notify(state.queue.workers),
        "omnisim_runs" => {
            let mut words = payload.split(' ');
            let (Some(what), Some(id)) = (words.next(), words.next()) else {
                return;
            };
            let kind = match what {
                "deleted" => {
                    state.forget_run(id);
                    EventKind::Cancelled
                }
                "queued" => EventKind::Queued,
                "running" => match words.next().and_then(|p| p.parse::<f64>().ok()) {
                    Some(p) if p > 0.0 => EventKind::Progress(p),
                    _ => EventKind::Running,
                },
                "done" => EventKind::Done,
                "failed" => EventKind::Failed,
                "cancelled" => {
                    // Cancelled on another instance: stop computing it here.
                    state.queue.interrupt(id);
                    EventKind::Cancelled
                }
                _ => return,
            };
            state.queue.publish(id, kind);
        }
        "omnisim_experiments" => {
            if let Some(id) = payload.strip_prefix("deleted ") {
                state.decoded.forget(&format!("experiment:{id}"));
            }
        }
        _ => {}
    }
}

/// The error a run, long job or calibration gets after `--max-attempts` claims each lost
/// with its instance, as stored JSON text; long jobs store the HTTP `status` their
/// waiting client gets.
pub fn worker_lost_error(state: &JobContext, what: &str, status: Option<u16>) -> String {
    let mut error = json!({
        "code": "worker_lost",
        "message": format!(
            "the {what} was claimed {} times and each time its instance stopped answering \
             before it finished (its lease of {} s ran out); it is not tried again",
            state.queue.max_attempts,
            state.queue.lease.as_secs_f64()
        ),
        "details": {"attempts": state.queue.max_attempts},
    });
    if let Some(status) = status {
        error["status"] = json!(status);
    }
    error.to_string()
}

/// How often the ticker looks for expired leases and recounts the queue: a quarter of
/// the lease, between 0.2 s and 5 s.
pub fn period(lease: Duration) -> Duration {
    (lease / 4).clamp(Duration::from_millis(200), Duration::from_secs(5))
}

async fn tick(state: JobContext, mut shutdown: watch::Receiver<bool>) {
    let mut every = tokio::time::interval(period(state.queue.lease));
    every.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    let error = worker_lost_error(&state, "run", None);
    let job_error = worker_lost_error(&state, "job", Some(503));
    loop {
        tokio::select! {
            _ = every.tick() => {}
            _ = shutdown.changed() => return,
        }
        match runs::reap_expired(&state.db.writer, state.queue.max_attempts, &error).await {
            Ok(expired) => {
                for run in &expired {
                    tracing::warn!(
                        id = %run.id,
                        status = %run.status,
                        "a run's lease ran out (its instance stopped): taken back"
                    );
                }
            }
            Err(e) => tracing::warn!(error = %e, "looking for expired leases failed"),
        }
        // Mode plans and voltage sweeps whose instance died: queued again for any
        // instance's long-job runner (this one is woken; the others poll every second).
        match long_jobs::reap_expired(&state.db.writer, state.queue.max_attempts, &job_error).await
        {
            Ok(expired) if !expired.is_empty() => {
                for job in &expired {
                    tracing::warn!(id = %job.id, status = %job.status, "a long job's lease ran out (its instance stopped): taken back");
                }
                state.long_jobs.wake();
            }
            Ok(_) => {}
            Err(e) => tracing::warn!(error = %e, "looking for expired long-job leases failed"),
        }
        if let Ok((queued, sweep_queued)) = runs::count_queued(&state.db.reader).await {
            state.queue.resync(queued as usize, sweep_queued as usize);
        }
    }
}
