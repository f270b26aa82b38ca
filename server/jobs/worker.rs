//! The worker loop: take the oldest queued run, simulate it on a blocking thread, store
//! the summary and the series in one transaction. A run cancelled or deleted meanwhile is
//! simulated to the end (the core cannot be interrupted) and its results are dropped.

use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::Context;
use tokio::sync::watch;
use tokio::task::JoinHandle;
use tracing::Instrument;

use super::EventKind;
use crate::db::{codec, runs};
use crate::error::ApiError;
use crate::jobs::JobContext;
use crate::model::watch::Watch;
use crate::simulation::{self, SimRequest};

/// What one turn of the loop did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// The queue was empty.
    Empty,
    Done,
    Failed,
    /// The run was cancelled or deleted while it ran.
    Discarded,
}

/// Starts the loops that feed `n` simulation threads; each stops when `shutdown` turns
/// true (after its current run). There is one loop more than threads, so that a thread
/// finds its next run waiting while a loop stores the previous one (a claimed run may
/// wait that long for a thread: it shows `running` meanwhile).
pub fn spawn(state: &JobContext, n: usize, shutdown: watch::Receiver<bool>) -> Vec<JoinHandle<()>> {
    let loops = if n == 0 { 0 } else { n + 1 };
    (0..loops)
        .map(|k| {
            let state = state.clone();
            let shutdown = shutdown.clone();
            tokio::spawn(worker_loop(state, shutdown).instrument(tracing::info_span!("worker", k)))
        })
        .collect()
}

async fn worker_loop(state: JobContext, mut shutdown: watch::Receiver<bool>) {
    loop {
        if *shutdown.borrow() {
            return;
        }
        match try_execute_next(&state).await {
            Ok(Outcome::Empty) => {
                tokio::select! {
                    _ = state.queue.wake.notified() => {}
                    // A safety net: runs queued by another process on the same file.
                    _ = tokio::time::sleep(Duration::from_secs(2)) => {}
                    _ = shutdown.changed() => {}
                }
            }
            Ok(_) => {}
            Err(e) => {
                tracing::error!(error = ?e, "worker turn failed");
                tokio::time::sleep(Duration::from_millis(500)).await;
            }
        }
    }
}

/// Runs the oldest queued run, if any.
pub async fn try_execute_next(state: &JobContext) -> anyhow::Result<Outcome> {
    let Some(claimed) = runs::claim_next(&state.db.writer, state.queue.lease())
        .await
        .context("claiming a run")?
    else {
        return Ok(Outcome::Empty);
    };
    state.queue.claimed(claimed.priority > 0);
    let queue = state.queue.clone();
    let _running = scopeguard(move || queue.finished());
    state.queue.publish(&claimed.id, EventKind::Running);
    let span = tracing::info_span!("run", id = %claimed.id);
    execute(state, claimed).instrument(span).await
}

/// Calls `f` when dropped, so the running count stays right on every path.
fn scopeguard(f: impl FnOnce()) -> impl Drop {
    struct Guard<F: FnOnce()>(Option<F>);
    impl<F: FnOnce()> Drop for Guard<F> {
        fn drop(&mut self) {
            if let Some(f) = self.0.take() {
                f();
            }
        }
    }
    Guard(Some(f))
}

struct Computed {
    summary: String,
    meta: String,
    /// None when the run keeps its summary only.
    channels: Option<Vec<codec::Channel>>,
    /// The series itself, to keep in memory once stored (the run a dashboard opens next);
    /// None when the run keeps its summary only.
    decoded: Option<codec::StoredSeries>,
    /// Time on the simulation thread: simulate, summarise, encode the series.
    compute_s: f64,
}

async fn execute(state: &JobContext, claimed: runs::Claimed) -> anyhow::Result<Outcome> {
    let started = Instant::now();
    let request: Result<SimRequest, _> = serde_json::from_str(&claimed.request);
    let prepared = match request {
        Ok(request) => simulation::prepare(&request).map_err(ApiError::from),
        Err(e) => Err(ApiError::Internal(
            anyhow::Error::new(e).context("stored request"),
        )),
    };
    let prepared = match prepared {
        Ok(p) => p,
        Err(e) => return fail(state, &claimed, &e, started).await,
    };
    let samples = prepared.trajectory.sample_count(prepared.sample_hz);
    let watch = state.queue.watch(&claimed.id);
    let queue = state.queue.clone();
    let unwatch_id = claimed.id.clone();
    let _unwatch = scopeguard(move || queue.unwatch(&unwatch_id));
    // The dynamic model reports its own progress: an estimate would run ahead of its
    // first report on a loaded machine, reach 0.95 and stay there.
    let estimate = prepared.model != simulation::ModelKind::Dynamic;
    // A shared queue's lease, renewed while the run computes; lost (another instance took
    // the run over), the computation stops.
    let lease = tokio::spawn(renew_lease(state.clone(), claimed.seq, watch.clone()));
    // Its series' memory from the process-wide budget (issue 30 item 1), held until its
    // results are stored: a run waits here, `running` (its lease renewed), while others
    // hold the room. A summary-only run keeps chunks of 256 samples, not its series.
    // The estimate counts the series and its encoded copy; a run of 52 MiB estimated peaked 65 MB above the
    // idle server (VmHWM, debug binary), so the budget is charged 5/4 of it.
    let need = if claimed.store_series {
        crate::run_request::estimated_bytes(&prepared).saturating_mul(5) / 4
    } else {
        1 << 20
    };
    let waiting = watch.clone();
    let Some(_memory) = state
        .memory
        .charge_when_free(need, || waiting.is_cancelled() || *state.shutdown.borrow())
        .await
    else {
        lease.abort();
        tracing::info!("run cancelled while waiting for memory: nothing stored");
        return Ok(Outcome::Discarded);
    };
    let progress = tokio::spawn(report_progress(
        state.clone(),
        claimed.seq,
        claimed.id.clone(),
        samples,
        estimate,
        started,
        watch.clone(),
    ));
    let span = tracing::Span::current();
    let store_series = claimed.store_series;
    let computed = state
        .queue
        .sims
        .run(move || {
            let _enter = span.enter();
            let on_thread = Instant::now();
            // A run that keeps its summary only (a sweep's, by default) never holds its
            // series: the model computes in chunks and the summary accumulates.
            let (computed, channels, decoded) = if store_series {
                let Some(mut result) = simulation::run_watched(prepared, &watch)? else {
                    return Ok(None);
                };
                // Cancelled while the model ran (a quasi-static run does not look): do
                // not spend the encoding on results that will be dropped.
                if watch.is_cancelled() {
                    return Ok(None);
                }
                let samples = result.series.len();
                // The series as stored (positions rounded), kept in memory as served.
                let (channels, decoded) = codec::encode_run(std::mem::take(&mut result.series));
                let mut summary = simulation::SummaryResult::from(result);
                summary.samples = samples;
                (summary, Some(channels), Some(decoded))
            } else {
                let Some(result) = simulation::run_summary_watched(prepared, &watch)? else {
                    return Ok(None);
                };
                if watch.is_cancelled() {
                    return Ok(None);
                }
                (result, None, None)
            };
            let result = computed;
            let summary = serde_json::to_string(&result.summary).expect("a summary serialises");
            let meta = runs::RunMeta {
                architecture: result.robot.architecture.as_str().to_string(),
                friction: result.friction,
                model: result.model,
                // Columns w1..wN are per wheel, i1..in per motor (MODEL.md 1).
                motors: result.robot.motors.clone(),
                sample_hz: result.sample_hz,
                samples: result.samples,
                supply_v: result.supply_v,
                warnings: result.warnings.clone(),
                wheels: result.robot.wheel_count(),
            }
            .to_json();
            Ok::<_, crate::model::error::ModelError>(Some(Computed {
                summary,
                meta,
                channels,
                decoded,
                compute_s: on_thread.elapsed().as_secs_f64(),
            }))
        })
        .await;
    progress.abort();
    lease.abort();
    match computed {
        Ok(Ok(None)) => {
            tracing::info!("run cancelled while running: stopped, nothing stored");
            Ok(Outcome::Discarded)
        }
        Ok(Ok(Some(c))) => {
            state.queue.observe_rate(samples, c.compute_s);
            // Taken before the run is stored done: a deletion from here on makes
            // `remember_done` below a no-op.
            let epoch = state.series_cache.epoch();
            let stored = runs::finish_done(
                &state.db.writer,
                claimed.seq,
                state.queue.lease(),
                &c.summary,
                &c.meta,
                c.compute_s * 1e3,
                c.channels.as_deref(),
            )
            .await
            .context("storing a run's results")?;
            if stored {
                // Its series can be served without looking the run up again (a sweep run
                // that keeps its summary only is not kept: 10 000 of them would only churn
                // the cache).
                if let Some(decoded) = c.decoded
                    && state
                        .series_cache
                        .remember_done(&claimed.id, claimed.seq, epoch)
                {
                    let key = format!("run:{}", claimed.id);
                    state.decoded.put_recent(key, std::sync::Arc::new(decoded));
                }
                tracing::debug!(samples, ms = c.compute_s * 1e3, "run done");
                state.queue.publish(&claimed.id, EventKind::Done);
                Ok(Outcome::Done)
            } else {
                tracing::info!("run cancelled or deleted while running; results dropped");
                Ok(Outcome::Discarded)
            }
        }
        Ok(Err(model_error)) => fail(state, &claimed, &ApiError::from(model_error), started).await,
        Err(panicked) => {
            // A panic in the core fails this run, not the server.
            tracing::error!(error = %panicked, "simulation panicked");
            let e = ApiError::Internal(anyhow::anyhow!("the simulation panicked"));
            fail(state, &claimed, &e, started).await
        }
    }
}

async fn fail(
    state: &JobContext,
    claimed: &runs::Claimed,
    e: &ApiError,
    started: Instant,
) -> anyhow::Result<Outcome> {
    let body = serde_json::to_string(&e.to_object()).context("error object")?;
    let ms = started.elapsed().as_secs_f64() * 1e3;
    if runs::finish_failed(
        &state.db.writer,
        claimed.seq,
        state.queue.lease(),
        &body,
        ms,
    )
    .await?
    {
        state.queue.publish(&claimed.id, EventKind::Failed);
        Ok(Outcome::Failed)
    } else {
        Ok(Outcome::Discarded)
    }
}

/// Renews the lease of a claimed run every third of its length (PostgreSQL; on SQLite the
/// renewal is a no-op and this returns). A run whose lease is lost (it was cancelled,
/// deleted, or taken over after this instance stalled) is stopped.
async fn renew_lease(state: JobContext, seq: i64, watch: Arc<Watch>) {
    if state.db.store == crate::db::Store::Sqlite {
        return;
    }
    let every = state.queue.lease / 3;
    let renew = || runs::renew_lease(&state.db.writer, seq, state.queue.lease());
    // The store does not answer: keep computing, the next renewal may get through.
    let failed = |e| tracing::warn!(error = %e, seq, "renewing a run's lease failed");
    crate::db::lease::renew_until_lost(every, renew, failed).await;
    tracing::info!(seq, "the run is no longer this instance's: stopped");
    watch.cancel();
}

/// Writes the progress every 250 ms while a long run computes (short runs never write
/// one): what the model reports (the dynamic model, sample by sample), or else an estimate
/// (elapsed time over the expected time, at most 0.95: the quasi-static model reports only
/// its end).
async fn report_progress(
    state: JobContext,
    seq: i64,
    id: String,
    samples: usize,
    estimate: bool,
    started: Instant,
    watch: Arc<Watch>,
) {
    let expected_s = samples as f64 / state.queue.samples_per_s();
    let mut last = 0.0;
    loop {
        tokio::time::sleep(Duration::from_millis(250)).await;
        let reported = watch.progress();
        let p = if reported > 0.0 || !estimate {
            reported.min(0.99)
        } else {
            (started.elapsed().as_secs_f64() / expected_s.max(1e-3)).min(0.95)
        };
        if p - last >= 0.01 {
            last = p;
            let p = (p * 100.0).round() / 100.0;
            if runs::set_progress(&state.db.writer, seq, p).await.is_ok() {
                state.queue.publish(&id, EventKind::Progress(p));
            }
        }
    }
}
