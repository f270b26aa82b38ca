//! Startup that tests can drive: open the store, re-queue what a dead process left
//! running, bind the listener (port 0 picks one), serve until a shutdown future fires,
//! then stop taking work, let running jobs finish for a grace period and put the rest
//! back in the queue.

use std::future::Future;
use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;

use anyhow::Context;
use axum::serve::ListenerExt;
use tokio::net::TcpListener;
use tokio::sync::watch;

use crate::config::ServeConfig;
use crate::db::{Db, runs};
use crate::jobs::{Queue, worker};
use crate::routes;
use crate::state::AppState;

pub struct Application {
    listener: TcpListener,
    state: AppState,
    shutdown_tx: watch::Sender<bool>,
    workers: usize,
    grace: Duration,
}

impl Application {
    pub async fn build(config: ServeConfig) -> anyhow::Result<Application> {
        let db = Db::connect(&config.db).await?;
        let requeued = runs::requeue_running(&db.writer).await?;
        if requeued > 0 {
            tracing::warn!(
                requeued,
                "runs left running by an earlier process are queued again"
            );
        }
        let queued = runs::count_status(&db.writer, "queued").await? as usize;
        let workers = config.worker_count();
        let listener = TcpListener::bind(config.addr)
            .await
            .with_context(|| format!("binding {}", config.addr))?;
        let (shutdown_tx, shutdown_rx) = watch::channel(false);
        let grace = Duration::from_secs_f64(config.shutdown_grace_s.max(0.0));
        let state = AppState {
            intake: crate::jobs::intake::Intake::start(db.writer.clone()),
            series_cache: Arc::new(crate::routes::cache::SeriesCache::new(64 * 1024 * 1024)),
            db,
            queue: Arc::new(Queue::new(config.queue_limit, workers, queued)),
            config: Arc::new(config),
            shutdown: shutdown_rx,
        };
        Ok(Application {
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
            listener,
            state,
            shutdown_tx,
            workers,
            grace,
        } = self;
        let worker_handles = worker::spawn(&state, workers, state.shutdown.clone());
        let app = routes::router(state.clone());
        let mut stopping = state.shutdown.clone();
        let shutdown_tx = Arc::new(shutdown_tx);
        let signal_tx = shutdown_tx.clone();
        tokio::spawn(async move {
            shutdown.await;
            tracing::info!("shutting down: no new work; running jobs get {grace:?} to finish");
            let _ = signal_tx.send(true);
        });
        // TCP_NODELAY: a streamed answer ends with a small chunk that Nagle's algorithm
        // would hold back until the client's delayed ACK (40 ms on Linux).
        let listener = listener.tap_io(|tcp| {
            if let Err(e) = tcp.set_nodelay(true) {
                tracing::debug!("TCP_NODELAY not set on a connection: {e}");
            }
        });
        axum::serve(listener, app)
            .with_graceful_shutdown(async move {
                let _ = stopping.wait_for(|s| *s).await;
            })
            .await
            .context("serving")?;
        let all_workers = futures_util::future::join_all(worker_handles);
        if tokio::time::timeout(grace, all_workers).await.is_err() {
            let requeued = runs::requeue_running(&state.db.writer).await?;
            tracing::warn!(
                requeued,
                "jobs still running at the end of the grace period are queued again"
            );
        }
        state.db.close().await;
        tracing::info!("stopped");
        Ok(())
    }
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
