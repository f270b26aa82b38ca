//! The service's settings: defaults, then `OMNISIM_*` environment variables, then flags
//! (clap reads both).

use std::net::SocketAddr;

/// `omnisim serve` flags.
#[derive(Debug, Clone, clap::Args)]
pub struct ServeConfig {
    /// Address to listen on; port 0 picks a free port (printed on the first stdout line).
    #[arg(long, env = "OMNISIM_ADDR", default_value = "127.0.0.1:8080")]
    pub addr: SocketAddr,
    /// sqlx SQLite URL, e.g. `sqlite://omnisim.db` (created if missing) or `sqlite::memory:`.
    #[arg(long, env = "OMNISIM_DB", default_value = "sqlite://omnisim.db")]
    pub db: String,
    /// Simulation workers (threads running runs at once); default: the machine's cores.
    /// 0 accepts runs but runs none (a paused queue).
    #[arg(long, env = "OMNISIM_WORKERS")]
    pub workers: Option<usize>,
    /// Most runs waiting in the queue; beyond it `POST /api/runs` answers 429.
    #[arg(long, env = "OMNISIM_QUEUE_LIMIT", default_value_t = 10_000)]
    pub queue_limit: usize,
    /// Largest request body, bytes (413 beyond).
    #[arg(long, env = "OMNISIM_BODY_LIMIT", default_value_t = 2 * 1024 * 1024)]
    pub body_limit: usize,
    /// Largest measured log `POST /api/experiments` takes, bytes (413 beyond); the body
    /// limit above does not apply to that route.
    #[arg(long, env = "OMNISIM_UPLOAD_LIMIT", default_value_t = 64 * 1024 * 1024)]
    pub upload_limit: usize,
    /// On SIGINT/SIGTERM, how long running jobs may take to finish before they are put
    /// back in the queue, seconds.
    #[arg(long, env = "OMNISIM_SHUTDOWN_GRACE_S", default_value_t = 10.0)]
    pub shutdown_grace_s: f64,
    /// The longest a voltage sweep or mode plan may compute, seconds; beyond it the work
    /// is stopped and the request answered 422 `over_budget`.
    #[arg(long, env = "OMNISIM_JOB_TIME_LIMIT_S", default_value_t = 600.0)]
    pub job_time_limit_s: f64,
}

impl ServeConfig {
    /// A config for tests and benches: loopback port 0, the given database.
    pub fn local(db: impl Into<String>) -> ServeConfig {
        ServeConfig {
            addr: SocketAddr::from(([127, 0, 0, 1], 0)),
            db: db.into(),
            workers: None,
            queue_limit: 10_000,
            body_limit: 2 * 1024 * 1024,
            upload_limit: 64 * 1024 * 1024,
            shutdown_grace_s: 10.0,
            job_time_limit_s: 600.0,
        }
    }

    /// [`ServeConfig::job_time_limit_s`] as a duration (at least 1 ms).
    pub fn job_time_limit(&self) -> std::time::Duration {
        std::time::Duration::from_secs_f64(self.job_time_limit_s.clamp(0.001, 1e9))
    }

    pub fn worker_count(&self) -> usize {
        self.workers.unwrap_or_else(|| {
            std::thread::available_parallelism()
                .map(|n| n.get())
                .unwrap_or(2)
        })
    }
}
