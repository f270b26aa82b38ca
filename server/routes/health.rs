//! `GET /api/health`: liveness, the database and the queue.

use axum::Json;
use axum::extract::State;
use axum::http::StatusCode;
use serde::Serialize;
use utoipa::ToSchema;

use crate::state::AppState;

#[derive(Serialize, ToSchema)]
pub struct Health {
    /// `ok`, or `degraded` when the database does not answer or its integrity check
    /// found it damaged.
    pub status: String,
    pub version: String,
    pub db: String,
    /// The store's integrity check (SQLite; it runs in the background after the start):
    /// `checking`, `ok`, `damaged: ...` (what `PRAGMA quick_check` found), or
    /// `not_checked` (PostgreSQL, an in-memory store).
    pub integrity: String,
    /// The store's engine: `sqlite` or `postgres`.
    pub store: String,
    pub queue: QueueHealth,
    pub memory: MemoryHealth,
}

/// The process-wide memory budget (`--memory-budget-mb`): what uploads, runs and
/// calibrations hold of it now.
#[derive(Serialize, ToSchema)]
pub struct MemoryHealth {
    pub limit_bytes: u64,
    pub used_bytes: u64,
}

#[derive(Serialize, ToSchema)]
pub struct QueueHealth {
    /// Interactive runs waiting (bounded by `limit`).
    pub queued: usize,
    pub running: usize,
    pub workers: usize,
    pub limit: usize,
    /// Runs of parameter sweeps waiting (claimed after every interactive run; bounded
    /// apart by `sweep_limit`).
    pub sweep_queued: usize,
    pub sweep_limit: usize,
}

/// Health of the service.
#[utoipa::path(get, path = "/api/health", tag = "meta",
    responses((status = 200, body = Health), (status = 503, description = "Database down or damaged", body = Health)))]
pub async fn health(State(state): State<AppState>) -> (StatusCode, Json<Health>) {
    let db_ok = state.db.ping().await;
    let integrity = state.db.integrity();
    let healthy = db_ok && !matches!(integrity, crate::db::Integrity::Damaged(_));
    let status = if healthy {
        StatusCode::OK
    } else {
        StatusCode::SERVICE_UNAVAILABLE
    };
    (
        status,
        Json(Health {
            status: if healthy { "ok" } else { "degraded" }.into(),
            version: env!("CARGO_PKG_VERSION").into(),
            db: if db_ok { "ok" } else { "unavailable" }.into(),
            integrity: integrity.describe(),
            store: state.db.store.as_str().into(),
            queue: QueueHealth {
                queued: state.queue.queued(),
                running: state.queue.running(),
                workers: state.queue.workers,
                limit: state.queue.limit,
                sweep_queued: state.queue.sweep_queued(),
                sweep_limit: state.queue.sweep_limit,
            },
            memory: MemoryHealth {
                limit_bytes: state.memory.limit(),
                used_bytes: state.memory.used(),
            },
        }),
    )
}
