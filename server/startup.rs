//! Startup that tests can drive: open the store, re-queue what a dead process left
//! running, bind the listener (port 0 picks one), serve until a shutdown future fires,
//! then stop taking work, let running jobs finish for a grace period and put the rest
//! back in the queue.

use std::future::Future;
use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;

use anyhow::Context;
use axum::Router;
use axum::extract::ConnectInfo;
use tokio::net::TcpListener;
use tokio::sync::watch;

use crate::config::ServeConfig;
use crate::db::{Db, StoreLock, runs};
use crate::jobs::{Queue, worker};
use crate::routes;
use crate::state::AppState;

pub struct Application {
    /// The store's lock, released after the store is closed.
    lock: Option<StoreLock>,
    listener: TcpListener,
    state: AppState,
    shutdown_tx: watch::Sender<bool>,
    workers: usize,
    grace: Duration,
}

impl Application {
    pub async fn build(mut config: ServeConfig) -> anyhow::Result<Application> {
        if !config.memory_budget_mb.is_finite() || config.memory_budget_mb <= 0.0 {
            anyhow::bail!("--memory-budget-mb must be a positive number of MiB");
        }
        // One job never needs more than all the work may share.
        config.job_memory_limit_mb = config.job_memory_limit_mb.min(config.memory_budget_mb);
        if !config.security.idle_timeout_s.is_finite() || config.security.idle_timeout_s <= 0.0 {
            anyhow::bail!("--idle-timeout-s must be a positive number of seconds");
        }
        if !config.security.body_grace_s.is_finite() || config.security.body_grace_s <= 0.0 {
            anyhow::bail!("--body-grace-s must be a positive number of seconds");
        }
        let guard = Arc::new(crate::security::Guard::from_config(&config)?);
        // Before anything reads or re-queues: a second server must not touch the store.
        let lock = StoreLock::acquire(&config.db, &format!("serving {}", config.addr))?;
        let db = Db::connect(&config.db).await?;
        // The whole file's check reads every page: in the background, reported by
        // `GET /api/health`, so that the start takes the same time at any store size.
        db.spawn_integrity_check(&config.db);
        // SQLite: this process owns the store, so a `running` run is one a dead process
        // left. PostgreSQL: other instances' runs are running; a dead one's come back
        // when their lease runs out (jobs/shared.rs).
        let requeued = if db.store == crate::db::Store::Sqlite {
            runs::requeue_running(&db.writer).await?
        } else {
            0
        };
        if requeued > 0 {
            tracing::warn!(
                requeued,
                "runs left running by an earlier process are queued again"
            );
        }
        // The same for long jobs; on PostgreSQL they are not leased (yet): a job whose
        // instance died stays `running` there and can be cancelled.
        let requeued_jobs = if db.store == crate::db::Store::Sqlite {
            crate::db::long_jobs::requeue_running(&db.writer).await?
        } else {
            0
        };
        if requeued_jobs > 0 {
            tracing::warn!(
                requeued_jobs,
                "mode plans or voltage sweeps left running by an earlier process are queued again"
            );
        }
        let (queued, sweep_queued) = runs::count_queued(&db.writer).await?;
        let workers = config.worker_count();
        let listener = TcpListener::bind(config.addr)
            .await
            .with_context(|| format!("binding {}", config.addr))?;
        let (shutdown_tx, shutdown_rx) = watch::channel(false);
        let grace = Duration::from_secs_f64(config.shutdown_grace_s.max(0.0));
        if let (Some(lock), Ok(addr)) = (&lock, listener.local_addr()) {
            lock.describe(&format!("serving http://{addr}"))?;
        }
        let memory =
            crate::jobs::memory::MemoryBudget::new((config.memory_budget_mb * 1048576.0) as u64);
        let state = AppState {
            intake: crate::jobs::intake::Intake::start(db.writer.clone()),
            series_cache: Arc::new(crate::series::answers::SeriesCache::new(64 * 1024 * 1024)),
            decoded: Arc::default(),
            figures: Arc::default(),
            db,
            queue: Arc::new(
                Queue::new(config.queue_limit, workers, queued as usize)
                    .with_sweeps(
                        crate::jobs::DEFAULT_SWEEP_QUEUE_LIMIT,
                        sweep_queued as usize,
                    )
                    .with_lease(config.lease_s, config.max_attempts),
            ),
            config: Arc::new(config),
            guard,
            calibrations: Arc::default(),
            long_jobs: Arc::default(),
            memory,
            shutdown: shutdown_rx,
        };
        Ok(Application {
            lock,
            listener,
            state,
            shutdown_tx,
            workers,
            grace,
        })
    }

    pub fn local_addr(&self) -> SocketAddr {
        self.listener
            .local_addr()
            .expect("a bound listener has an address")
    }

    pub fn state(&self) -> &AppState {
        &self.state
    }

    /// Serves until `shutdown` completes, then shuts down gracefully.
    pub async fn run_until(
        self,
        shutdown: impl Future<Output = ()> + Send + 'static,
    ) -> anyhow::Result<()> {
        let Application {
            lock,
            listener,
            state,
            shutdown_tx,
            workers,
            grace,
        } = self;
        // The job runners take their pieces of the state (jobs::JobContext), not all of it.
        let jobs = state.jobs();
        let worker_handles = worker::spawn(&jobs, workers, state.shutdown.clone());
        let _long_jobs = crate::jobs::long::spawn(&jobs, state.shutdown.clone());
        // On PostgreSQL an unfinished calibration may be another instance's: only a
        // SQLite store (one server per file) fits them again at start; on PostgreSQL one
        // whose instance died is taken over once its lease runs out (`spawn_take_over`).
        if state.db.store == crate::db::Store::Sqlite {
            let resumed = crate::jobs::calibrations::resume_unfinished(&jobs).await?;
            if resumed > 0 {
                tracing::warn!(
                    resumed,
                    "calibrations left unfinished by an earlier process are fitted again"
                );
            }
        }
        let shared_handles = if state.db.store == crate::db::Store::Postgres {
            let mut handles = crate::jobs::shared::spawn(&jobs, state.shutdown.clone());
            handles.push(crate::jobs::calibrations::spawn_take_over(&jobs));
            handles
        } else {
            Vec::new()
        };
        let app = routes::router(state.clone());
        let mut stopping = state.shutdown.clone();
        let shutdown_tx = Arc::new(shutdown_tx);
        let signal_tx = shutdown_tx.clone();
        tokio::spawn(async move {
            shutdown.await;
            tracing::info!("shutting down: no new work; running jobs get {grace:?} to finish");
            let _ = signal_tx.send(true);
        });
        let idle = Duration::from_secs_f64(state.config.security.idle_timeout_s.max(0.1));
        let fd_limit = crate::transport::raise_fd_limit();
        let limits =
            crate::transport::ConnectionLimits::from_config(&state.config.security, fd_limit);
        tracing::debug!(?fd_limit, ?limits, "connection limits");
        let pace = crate::transport::BodyPace::from_config(&state.config.security);
        let transport = Transport { idle, limits, pace };
        serve_connections(listener, app, transport, async move {
            let _ = stopping.wait_for(|s| *s).await;
        })
        .await;
        let all_workers = futures_util::future::join_all(worker_handles);
        if tokio::time::timeout(grace, all_workers).await.is_err() {
            let requeued = runs::requeue_held(&state.db.writer, &state.queue.instance).await?;
            tracing::warn!(
                requeued,
                "jobs still running at the end of the grace period are queued again"
            );
        }
        for handle in shared_handles {
            handle.abort();
        }
        state.db.close().await;
        drop(lock);
        tracing::info!("stopped");
        Ok(())
    }
}

/// What the accept loop holds every connection to.
struct Transport {
    /// The header-read and idle keep-alive timeout.
    idle: Duration,
    limits: crate::transport::ConnectionLimits,
    pace: crate::transport::BodyPace,
}

/// Accepts connections until `stop` completes, then lets every open connection finish
/// its request and closes it. HTTP/1.1 only, with a header-read timeout that is also the
/// idle keep-alive timeout: a socket that sends nothing, or its headers too slowly, is
/// closed after `idle` (thousands of idle sockets would otherwise use up the process's
/// file descriptors and stop `accept`). At most `limits.max_total` connections, and
/// `limits.per_ip` from one address; beyond, a reserved connection answers health only
/// (issue 30 item 5). Every request body keeps `pace` or is cut with a 408.
async fn serve_connections(
    listener: TcpListener,
    app: Router,
    transport: Transport,
    stop: impl Future<Output = ()> + Send + 'static,
) {
    use crate::transport::Admission;
    use hyper_util::rt::{TokioIo, TokioTimer};
    let Transport { idle, limits, pace } = transport;
    let (stop_tx, stop_rx) = watch::channel(false);
    tokio::spawn(async move {
        stop.await;
        let _ = stop_tx.send(true);
    });
    let connections = crate::transport::Connections::new(limits);
    // Every connection task holds a clone; `closed()` completes when the last is gone.
    let (open_tx, open_rx) = watch::channel(());
    let mut accepting = stop_rx.clone();
    loop {
        let (tcp, peer) = tokio::select! {
            accepted = listener.accept() => match accepted {
                Ok(pair) => pair,
                Err(e) => {
                    if !is_connection_error(&e) {
                        // EMFILE and friends: wait for idle connections to time out.
                        tracing::error!("accept error: {e}");
                        tokio::time::sleep(Duration::from_millis(250)).await;
                    }
                    continue;
                }
            },
            _ = async { let _ = accepting.wait_for(|s| *s).await; } => break,
        };
        let (slot, over) = match connections.admit(peer.ip()) {
            Admission::Served(slot) => (slot, None),
            Admission::Reserved(slot, over) => (slot, Some(over)),
            Admission::Refused(over) => {
                // The reserve is taken too: a short answer if the socket takes it now.
                let _ = tcp.try_write(&crate::transport::refused_answer(over));
                tracing::debug!("connection from {peer} refused: {over:?}");
                continue;
            }
        };
        // TCP_NODELAY: a streamed answer ends with a small chunk that Nagle's algorithm
        // would hold back until the client's delayed ACK (40 ms on Linux).
        if let Err(e) = tcp.set_nodelay(true) {
            tracing::debug!("TCP_NODELAY not set on a connection: {e}");
        }
        let app = app.clone();
        let mut stopping = stop_rx.clone();
        let open = open_rx.clone();
        tokio::spawn(async move {
            let service = hyper::service::service_fn(move |req: hyper::Request<_>| {
                let app = app.clone();
                async move {
                    // Over a cap: health only, then the connection closes.
                    if let Some(over) = over {
                        let health = req.uri().path() == "/api/health"
                            && matches!(*req.method(), hyper::Method::GET | hyper::Method::HEAD);
                        if !health {
                            return Ok::<_, std::convert::Infallible>(over.response());
                        }
                    }
                    let cut = Arc::new(std::sync::atomic::AtomicBool::new(false));
                    let mut req = req.map(|body| {
                        axum::body::Body::new(crate::transport::PacedBody::new(
                            body,
                            pace,
                            cut.clone(),
                        ))
                    });
                    req.extensions_mut().insert(ConnectInfo(peer));
                    let response = tower::ServiceExt::oneshot(app, req).await;
                    if cut.load(std::sync::atomic::Ordering::Relaxed) {
                        tracing::debug!("a request body from {peer} was cut: too slow");
                        return Ok(crate::transport::body_too_slow(pace));
                    }
                    response
                }
            });
            let mut builder = hyper::server::conn::http1::Builder::new();
            builder
                .timer(TokioTimer::new())
                .header_read_timeout(if over.is_some() {
                    idle.min(crate::transport::RESERVED_HEADER_TIMEOUT)
                } else {
                    idle
                })
                // Above the router's own limits (security::request_size), which answer
                // 414/431 with an error body; hyper's answers have none.
                .max_headers(crate::security::TRANSPORT_MAX_HEADERS)
                .max_header_size(crate::security::TRANSPORT_MAX_HEADER_BYTES)
                .keep_alive(over.is_none());
            // hyper's own empty parse-error answers get API.md bodies (see `transport`).
            let io = TokioIo::new(crate::transport::ApiErrorIo::new(tcp));
            let conn = builder.serve_connection(io, service);
            let mut conn = std::pin::pin!(conn);
            tokio::select! {
                result = conn.as_mut() => {
                    if let Err(e) = result {
                        tracing::debug!("connection from {peer}: {e}");
                    }
                }
                _ = async { let _ = stopping.wait_for(|s| *s).await; } => {
                    conn.as_mut().graceful_shutdown();
                    let _ = conn.await;
                }
            }
            drop(slot);
            drop(open);
        });
    }
    drop(listener);
    drop(open_rx);
    open_tx.closed().await;
}

fn is_connection_error(e: &std::io::Error) -> bool {
    use std::io::ErrorKind::*;
    matches!(
        e.kind(),
        ConnectionRefused | ConnectionAborted | ConnectionReset
    )
}

/// Completes on SIGINT (Ctrl-C) or SIGTERM.
pub async fn shutdown_signal() {
    let ctrl_c = async {
        let _ = tokio::signal::ctrl_c().await;
    };
    #[cfg(unix)]
    let terminate = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut s) => {
                s.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    #[cfg(not(unix))]
    let terminate = std::future::pending::<()>();
    tokio::select! {
        _ = ctrl_c => {},
        _ = terminate => {},
    }
}
