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

/// Runs the oldest queued run, if any; when it is a summary-only run of a sweep whose
/// runs are short, with the next queued runs of that sweep (a batch, [`execute_batch`]).
pub async fn try_execute_next(state: &JobContext) -> anyhow::Result<Outcome> {
    let Some(head) = runs::claim_next(&state.db.writer, state.queue.lease())
        .await
        .context("claiming a run")?
    else {
        return Ok(Outcome::Empty);
    };
    let more = match head.sweep_id.as_deref() {
        Some(sweep) if !head.store_series => state
            .queue
            .sweep_batch(sweep, state.config.sweep_batch as usize)
            .saturating_sub(1),
        _ => 0,
    };
    let mut batch = vec![head];
    if more > 0 {
        // The head is claimed whatever happens here: it runs alone if the rest fail.
        match runs::claim_following(&state.db.writer, &batch[0], more, state.queue.lease()).await {
            Ok(rest) => batch.extend(rest),
            Err(e) => tracing::warn!(error = %e, "claiming a sweep's following runs"),
        }
    }
    for claimed in &batch {
        state.queue.claimed(claimed.priority > 0);
        state.queue.publish(&claimed.id, EventKind::Running);
    }
    let queue = state.queue.clone();
    let n = batch.len();
    let _running = scopeguard(move || (0..n).for_each(|_| queue.finished()));
    if n == 1 {
        let claimed = batch.pop().expect("one run");
        let span = tracing::info_span!("run", id = %claimed.id);
        execute(state, claimed).instrument(span).await
    } else {
        let span = tracing::info_span!("batch", first = %batch[0].id, runs = n);
        execute_batch(state, batch).instrument(span).await
    }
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
            let (summary, meta) = stored_texts(&computed);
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
            if let Some(sweep) = claimed.sweep_id.as_deref() {
                state.queue.observe_sweep_run(sweep, c.compute_s);
            }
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

/// A done run's stored summary and meta (JSON text).
fn stored_texts(result: &simulation::SummaryResult) -> (String, String) {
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
    (summary, meta)
}

/// The run a batch is computing, for its progress.
struct Current {
    /// Its index in the batch.
    index: usize,
    started: Instant,
    samples: usize,
    /// Whether its progress is estimated (the quasi-static model reports none).
    estimate: bool,
}

/// How one run of a batch ended on the simulation thread.
enum BatchRun {
    Computed {
        summary: String,
        meta: String,
        samples: usize,
        compute_s: f64,
    },
    /// Cancelled (or deleted) before or while it computed: nothing to store.
    Cancelled,
    Failed(ApiError),
}

/// Runs a batch of summary-only runs of one sweep ([`try_execute_next`] claimed them in
/// two statements): one after the other in one job on one simulation thread (one
/// scratch for the model's passes, the documents the runs share parsed once), then their
/// summaries stored in one statement per 64 runs (`runs::finish_done_many`). What each
/// run stores is what [`execute`] would store for it (`api_sweeps` compares the tables).
/// Every run of the batch is `running` from its claim on, with a watch (cancelling one,
/// or its sweep, skips it or stops it) and, on PostgreSQL, a lease renewed for all of
/// them at once: a batch claimed and never stored (the process killed) is queued again
/// at the next start (SQLite) or once its leases run out (PostgreSQL), as a run is.
async fn execute_batch(state: &JobContext, batch: Vec<runs::Claimed>) -> anyhow::Result<Outcome> {
    let started = Instant::now();
    let watches: Vec<Arc<Watch>> = batch.iter().map(|c| state.queue.watch(&c.id)).collect();
    let ids: Vec<String> = batch.iter().map(|c| c.id.clone()).collect();
    let queue = state.queue.clone();
    let _unwatch = scopeguard(move || ids.iter().for_each(|id| queue.unwatch(id)));
    let seqs: Vec<i64> = batch.iter().map(|c| c.seq).collect();
    let _lease = super::AbortOnDrop(tokio::spawn(renew_leases(
        state.clone(),
        seqs.clone(),
        watches.clone(),
    )));
    // Summary-only runs keep chunks of 256 samples, one run at a time: the budget a
    // single such run charges.
    let all_cancelled = {
        let watches = watches.clone();
        move || watches.iter().all(|w| w.is_cancelled())
    };
    let Some(_memory) = state
        .memory
        .charge_when_free(1 << 20, || all_cancelled() || *state.shutdown.borrow())
        .await
    else {
        tracing::info!("batch cancelled while waiting for memory: nothing stored");
        return Ok(Outcome::Discarded);
    };
    let current = Arc::new(std::sync::Mutex::new(None::<Current>));
    let _progress = super::AbortOnDrop(tokio::spawn(report_batch_progress(
        state.clone(),
        batch.iter().map(|c| (c.seq, c.id.clone())).collect(),
        watches.clone(),
        current.clone(),
    )));
    let requests: Vec<String> = batch.iter().map(|c| c.request.clone()).collect();
    let span = tracing::Span::current();
    let job_watches = watches.clone();
    let outcomes = state
        .queue
        .sims
        .run(move || {
            let _enter = span.enter();
            // One set of model buffers for the batch, keeping the sampled motion while
            // its runs share it (a sweep over the robot samples its path once a batch).
            let mut scratch = crate::model::quasistatic::Scratch::caching_motion();
            let mut parsed = Parsed::default();
            requests
                .iter()
                .zip(&job_watches)
                .enumerate()
                .map(|(index, (request, watch))| {
                    if watch.is_cancelled() {
                        return BatchRun::Cancelled;
                    }
                    let run = std::panic::AssertUnwindSafe(|| {
                        compute_summary(request, watch, &mut scratch, &mut parsed, index, &current)
                    });
                    std::panic::catch_unwind(run).unwrap_or_else(|_| {
                        // A panic in the core fails this run, not the batch.
                        tracing::error!("simulation panicked");
                        BatchRun::Failed(ApiError::Internal(anyhow::anyhow!(
                            "the simulation panicked"
                        )))
                    })
                })
                .collect::<Vec<_>>()
        })
        .await;
    drop(_progress);
    drop(_lease);
    let Ok(outcomes) = outcomes else {
        // The job itself panicked outside a run (it cannot): fail none, the runs stay
        // running and are queued again at the next start or once their leases run out.
        anyhow::bail!("a batch's job panicked");
    };
    let (mut samples, mut compute_s, mut timed) = (0usize, 0.0f64, 0usize);
    let mut done = Vec::new();
    let mut failed = 0;
    for (claimed, outcome) in batch.iter().zip(&outcomes) {
        match outcome {
            BatchRun::Computed {
                summary,
                meta,
                samples: n,
                compute_s: s,
            } => {
                samples += n;
                compute_s += s;
                timed += 1;
                done.push(runs::Done {
                    seq: claimed.seq,
                    summary,
                    meta,
                    compute_ms: s * 1e3,
                });
            }
            BatchRun::Cancelled => {}
            BatchRun::Failed(e) => {
                failed += 1;
                fail(state, claimed, e, started).await?;
            }
        }
    }
    state.queue.observe_rate(samples, compute_s);
    if timed > 0
        && let Some(sweep) = batch[0].sweep_id.as_deref()
    {
        state
            .queue
            .observe_sweep_run(sweep, compute_s / timed as f64);
    }
    let stored = runs::finish_done_many(&state.db.writer, &done, state.queue.lease())
        .await
        .context("storing a batch's results")?;
    for claimed in &batch {
        if stored.contains(&claimed.seq) {
            state.queue.publish(&claimed.id, EventKind::Done);
        }
    }
    tracing::debug!(
        runs = batch.len(),
        stored = stored.len(),
        failed,
        ms = started.elapsed().as_secs_f64() * 1e3,
        "batch done"
    );
    Ok(if stored.is_empty() && failed == 0 {
        Outcome::Discarded
    } else if stored.is_empty() {
        Outcome::Failed
    } else {
        Outcome::Done
    })
}

/// The robot and trajectory documents the first run of a batch parsed: the runs of a
/// sweep share those its paths do not go into, which are then parsed once per batch.
#[derive(Default)]
struct Parsed {
    robot: Cached<serde_json::Value, crate::model::robot::Robot>,
    trajectory: Cached<
        (
            serde_json::Value,
            Option<crate::model::trajectory::DrivingMode>,
        ),
        crate::model::trajectory::Trajectory,
    >,
}

/// A parsed document and what it was parsed from; `Varies` once a run's document
/// differed (a path goes into it: each run parses its own, nothing is kept).
#[derive(Default)]
enum Cached<K, T> {
    #[default]
    Empty,
    Kept(K, T),
    Varies,
}

impl<K: PartialEq, T: Clone> Cached<K, T> {
    fn get<E>(
        &mut self,
        same: impl Fn(&K) -> bool,
        key: impl FnOnce() -> K,
        parse: impl FnOnce() -> Result<T, E>,
    ) -> Result<T, E> {
        match self {
            Cached::Kept(k, t) if same(k) => Ok(t.clone()),
            Cached::Kept(..) | Cached::Varies => {
                *self = Cached::Varies;
                parse()
            }
            Cached::Empty => {
                let t = parse()?;
                *self = Cached::Kept(key(), t.clone());
                Ok(t)
            }
        }
    }
}

impl Parsed {
    /// `simulation::prepare(request)`: the same result and errors (its two parsing steps
    /// are skipped for a document equal to the one they parsed without error).
    fn prepare(
        &mut self,
        request: &SimRequest,
    ) -> Result<simulation::Prepared, crate::model::error::ModelError> {
        let robot = self.robot.get(
            |doc| *doc == request.robot,
            || request.robot.clone(),
            || simulation::parse_robot(request),
        )?;
        let trajectory = self.trajectory.get(
            |(doc, mode)| *doc == request.trajectory && *mode == request.mode,
            || (request.trajectory.clone(), request.mode),
            || simulation::parse_trajectory(request),
        )?;
        simulation::prepare_parsed(request, robot, trajectory)
    }
}

/// One run of a batch on its simulation thread: its stored request read and checked as
/// [`execute`] does, then its summary computed in `scratch`.
fn compute_summary(
    request: &str,
    watch: &Watch,
    scratch: &mut crate::model::quasistatic::Scratch,
    parsed: &mut Parsed,
    index: usize,
    current: &std::sync::Mutex<Option<Current>>,
) -> BatchRun {
    let request: SimRequest = match serde_json::from_str(request) {
        Ok(r) => r,
        Err(e) => {
            return BatchRun::Failed(ApiError::Internal(
                anyhow::Error::new(e).context("stored request"),
            ));
        }
    };
    let prepared = match parsed.prepare(&request) {
        Ok(p) => p,
        Err(e) => return BatchRun::Failed(ApiError::from(e)),
    };
    let on_thread = Instant::now();
    *current.lock().unwrap_or_else(|e| e.into_inner()) = Some(Current {
        index,
        started: on_thread,
        samples: prepared.trajectory.sample_count(prepared.sample_hz),
        estimate: prepared.model != simulation::ModelKind::Dynamic,
    });
    match simulation::run_summary_with(prepared, watch, scratch) {
        Ok(Some(_)) if watch.is_cancelled() => BatchRun::Cancelled,
        Ok(Some(result)) => {
            let (summary, meta) = stored_texts(&result);
            BatchRun::Computed {
                summary,
                meta,
                samples: result.samples,
                compute_s: on_thread.elapsed().as_secs_f64(),
            }
        }
        Ok(None) => BatchRun::Cancelled,
        Err(e) => BatchRun::Failed(ApiError::from(e)),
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

/// [`renew_lease`] for the runs of a batch, in one statement each time; a run whose lease
/// is lost is stopped (the others go on).
async fn renew_leases(state: JobContext, seqs: Vec<i64>, watches: Vec<Arc<Watch>>) {
    if state.db.store == crate::db::Store::Sqlite {
        return;
    }
    let every = state.queue.lease / 3;
    let mut held: Vec<(i64, Arc<Watch>)> = seqs.into_iter().zip(watches).collect();
    while !held.is_empty() {
        tokio::time::sleep(every).await;
        let seqs: Vec<i64> = held.iter().map(|(seq, _)| *seq).collect();
        match runs::renew_leases(&state.db.writer, &seqs, state.queue.lease()).await {
            Ok(renewed) => held.retain(|(seq, watch)| {
                let kept = renewed.contains(seq);
                if !kept {
                    tracing::info!(seq, "the run is no longer this instance's: stopped");
                    watch.cancel();
                }
                kept
            }),
            // The store does not answer: keep computing, the next renewal may get through.
            Err(e) => tracing::warn!(error = %e, "renewing a batch's leases failed"),
        }
    }
}

/// [`report_progress`] for a batch: the progress of the run it is computing (runs of a
/// batch are short, so this seldom writes any).
async fn report_batch_progress(
    state: JobContext,
    runs: Vec<(i64, String)>,
    watches: Vec<Arc<Watch>>,
    current: Arc<std::sync::Mutex<Option<Current>>>,
) {
    let (mut index, mut last) = (usize::MAX, 0.0);
    loop {
        tokio::time::sleep(Duration::from_millis(250)).await;
        let now = current
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .as_ref()
            .map(|c| (c.index, c.started, c.samples, c.estimate));
        let Some((k, started, samples, estimate)) = now else {
            continue;
        };
        if k != index {
            (index, last) = (k, 0.0);
        }
        let reported = watches[k].progress();
        let expected_s = samples as f64 / state.queue.samples_per_s();
        let p = if reported > 0.0 || !estimate {
            reported.min(0.99)
        } else {
            (started.elapsed().as_secs_f64() / expected_s.max(1e-3)).min(0.95)
        };
        if p - last >= 0.01 {
            last = p;
            let p = (p * 100.0).round() / 100.0;
            let (seq, id) = &runs[k];
            if runs::set_progress(&state.db.writer, *seq, p).await.is_ok() {
                state.queue.publish(id, EventKind::Progress(p));
            }
        }
    }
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
