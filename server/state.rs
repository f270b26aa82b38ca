//! What every handler and worker shares.

use std::sync::Arc;

use tokio::sync::watch;

use crate::config::ServeConfig;
use crate::db::Db;
use crate::jobs::Queue;

#[derive(Clone)]
pub struct AppState {
    pub db: Db,
    pub queue: Arc<Queue>,
    pub config: Arc<ServeConfig>,
    /// Turns true when the server starts shutting down (SSE streams end, workers stop).
    pub shutdown: watch::Receiver<bool>,
}
