//! The service's settings: defaults, then `OMNISIM_*` environment variables, then flags
//! (clap reads both).

use std::net::SocketAddr;
use std::path::PathBuf;

/// `omnisim serve` flags.
#[derive(Debug, Clone, clap::Args)]
pub struct ServeConfig {
    /// Address to listen on; port 0 picks a free port (printed on the first stdout line).
    #[arg(long, env = "OMNISIM_ADDR", default_value = "127.0.0.1:8080")]
    pub addr: SocketAddr,
    /// The store: a sqlx SQLite URL, e.g. `sqlite://omnisim.db` (created if missing) or
    /// `sqlite::memory:`, or a PostgreSQL one, `postgres://USER:PASSWORD@HOST/DB`, which
    /// several instances may share (issue 18).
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
    /// The most memory one run may need for its series, MiB (estimated from its samples
    /// and columns before it is queued: 422 `over_memory_budget` beyond). Applies to runs,
    /// comparison and sweep runs, each motion of a voltage sweep and a mode or energy plan's run.
    #[arg(long, env = "OMNISIM_JOB_MEMORY_LIMIT_MB", default_value_t = 2048.0)]
    pub job_memory_limit_mb: f64,
    /// The memory that concurrent uploads, runs, calibrations and long jobs share, MiB (issue 30
    /// item 1): each charges its estimate before it allocates; a run waits in the queue
    /// for room, an upload or calibration waits up to 5 s, then 503 `memory_busy` with
    /// `Retry-After`. The per-job limit above is at most this.
    #[arg(long, env = "OMNISIM_MEMORY_BUDGET_MB", default_value_t = 4096.0)]
    pub memory_budget_mb: f64,
    /// PostgreSQL store: how long a claimed run stays this instance's without a renewal,
    /// seconds (renewed every third of it while the run computes). A run whose instance
    /// died is taken over by another once its lease has run out.
    #[arg(long, env = "OMNISIM_LEASE_S", default_value_t = 30.0)]
    pub lease_s: f64,
    /// PostgreSQL store: claims a run may have whose lease ran out before it fails (its
    /// instance died each time it computed it).
    #[arg(long, env = "OMNISIM_MAX_ATTEMPTS", default_value_t = 3)]
    pub max_attempts: i64,
    /// Most summary-only runs of one sweep a worker claims at once, computes one after
    /// the other on its thread and stores in one statement (issue 31 item 1: the store's
    /// and the queue's cost per run shared by the batch); a batch also holds at most
    /// ~50 ms of the sweep's runs as timed so far, and a sweep's first run is claimed
    /// alone. 1 claims every run on its own.
    #[arg(long, env = "OMNISIM_SWEEP_BATCH", default_value_t = 32,
          value_parser = clap::value_parser!(u64).range(1..=1024))]
    pub sweep_batch: u64,
    /// Access control, connection timeouts, fair use.
    #[command(flatten)]
    pub security: SecurityConfig,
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
            job_memory_limit_mb: 2048.0,
            memory_budget_mb: 4096.0,
            lease_s: 30.0,
            max_attempts: 3,
            sweep_batch: 32,
            security: SecurityConfig::default(),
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

/// Who may talk to the server and how much (issue 16): tokens, `Host`/`Origin` checks,
/// connection timeouts, write rate and storage quota.
#[derive(Debug, Clone, clap::Args)]
pub struct SecurityConfig {
    /// A file of access tokens, one `NAME:ROLE:SECRET` a line (`ROLE` is `read` or
    /// `write`; blank lines and lines starting with `#` are skipped). With tokens, every
    /// `/api` route but `/api/health` needs `Authorization: Bearer SECRET`.
    #[arg(long, env = "OMNISIM_TOKEN_FILE")]
    pub token_file: Option<PathBuf>,
    /// Access tokens as `NAME:ROLE:SECRET`, separated by commas (added to the file's).
    #[arg(long, env = "OMNISIM_TOKENS", hide_env_values = true)]
    pub tokens: Option<String>,
    /// Serve a non-loopback address without tokens (anyone who reaches the port can
    /// read and write everything); warned about at every start.
    #[arg(long, env = "OMNISIM_INSECURE_NO_AUTH")]
    pub insecure_no_auth: bool,
    /// Host names (or IP literals) the `Host` header may name, comma-separated, besides
    /// `localhost`, `127.0.0.1` and `[::1]`; `*` accepts any. Default: the loopback names,
    /// plus the listening IP when it is a specific one; any host when listening on
    /// 0.0.0.0 or [::] (warned about).
    #[arg(long, env = "OMNISIM_ALLOWED_HOSTS", value_delimiter = ',')]
    pub allowed_hosts: Vec<String>,
    /// Origins (`scheme://host:port`) besides the server's own whose pages may send
    /// writes (POST, DELETE), comma-separated.
    #[arg(long, env = "OMNISIM_ALLOWED_ORIGINS", value_delimiter = ',')]
    pub allowed_origins: Vec<String>,
    /// Seconds a client may take to send a request's headers, and may keep an idle
    /// connection open between requests; then the connection is closed.
    #[arg(long, env = "OMNISIM_IDLE_TIMEOUT_S", default_value_t = 30.0)]
    pub idle_timeout_s: f64,
    /// Most connections open at once; beyond, a connection may only ask for
    /// `/api/health` (32 reserved connections) and gets 503 `too_many_connections` for
    /// anything else. Default: from the open-file limit (raised to its hard limit at
    /// start), less an eighth (at least 64) for the store's files and the reserve.
    #[arg(long, env = "OMNISIM_MAX_CONNECTIONS")]
    pub max_connections: Option<usize>,
    /// Most connections open at once from one client address (IPv6: its /64); beyond, 429
    /// `too_many_connections` for all but `/api/health`. 0: no cap (behind a reverse
    /// proxy every client has the proxy's address).
    #[arg(long, env = "OMNISIM_MAX_CONNECTIONS_PER_IP", default_value_t = 256)]
    pub max_connections_per_ip: usize,
    /// Seconds a request body may take before its pace is checked (`--min-body-rate`).
    #[arg(long, env = "OMNISIM_BODY_GRACE_S", default_value_t = 10.0)]
    pub body_grace_s: f64,
    /// Bytes a second a request body must average once its grace has passed; a slower
    /// one is cut with 408 `body_too_slow` and the connection closed. 0: no minimum.
    #[arg(long, env = "OMNISIM_MIN_BODY_RATE", default_value_t = 1024)]
    pub min_body_rate: u64,
    /// Writes (POST, DELETE) per minute per client (its token, else its IP address, an
    /// IPv6 one by its /64);
    /// beyond it 429 with `Retry-After`. 0: no limit.
    #[arg(long, env = "OMNISIM_WRITE_RATE_PER_MIN", default_value_t = 0)]
    pub write_rate_per_min: u32,
    /// Writes a client may send at once before the rate applies (the bucket size).
    #[arg(long, env = "OMNISIM_WRITE_BURST", default_value_t = 60)]
    pub write_burst: u32,
    /// Largest store, bytes: beyond it uploads and new runs, sweeps, comparisons,
    /// validations and mode plans get 507 (deleting makes room). Default: no quota.
    #[arg(long, env = "OMNISIM_MAX_STORE_BYTES")]
    pub max_store_bytes: Option<u64>,
}

impl Default for SecurityConfig {
    fn default() -> Self {
        SecurityConfig {
            token_file: None,
            tokens: None,
            insecure_no_auth: false,
            allowed_hosts: Vec::new(),
            allowed_origins: Vec::new(),
            idle_timeout_s: 30.0,
            max_connections: None,
            max_connections_per_ip: 256,
            body_grace_s: 10.0,
            min_body_rate: 1024,
            write_rate_per_min: 0,
            write_burst: 60,
            max_store_bytes: None,
        }
    }
}
