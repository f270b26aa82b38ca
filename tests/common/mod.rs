//! The harness of the `api_*` tests: the real server on a random loopback port, with a
//! fresh SQLite file in a temp dir (or, with `OMNISIM_TEST_STORE=postgres`, a fresh
//! database on the PostgreSQL cluster of `OMNISIM_TEST_PG`), and one helper per endpoint.

#![allow(dead_code)]

#[path = "../support/pg.rs"]
pub mod pg;

use std::time::{Duration, Instant};

use omnisim::config::ServeConfig;
use omnisim::startup::Application;
use serde_json::{Value, json};

pub struct TestApp {
    pub base: String,
    pub client: reqwest::Client,
    pub db_url: String,
    shutdown: Option<tokio::sync::oneshot::Sender<()>>,
    thread: Option<std::thread::JoinHandle<()>>,
    _dir: tempfile::TempDir,
    /// The server's PostgreSQL database, dropped after the server stops (declared after
    /// `thread`, which `drop` joins first).
    _pg: Option<pg::TempDatabase>,
}

/// Whether the harness's servers use PostgreSQL (`OMNISIM_TEST_STORE=postgres`).
pub fn on_postgres() -> bool {
    pg::harness_on_postgres()
}

/// For a test of something only the SQLite store has (its file, lock, `quick_check`,
/// backups, its WAL): such a test is named `sqlite_only_…` and `scripts/test.sh` leaves it
/// out of the PostgreSQL pass (`!test(/::sqlite_only_/)`). Reached on PostgreSQL anyway,
/// it fails with the reason instead of passing without checking anything.
pub fn sqlite_only(reason: &str) {
    assert!(
        !on_postgres(),
        "a SQLite-only test run on PostgreSQL ({reason}): leave out `sqlite_only_` tests there"
    );
}

/// Starts a server with default settings (2 workers).
pub fn spawn_app() -> TestApp {
    spawn_app_with(|_| {})
}

/// Starts a server on its own runtime thread, after `tweak` adjusts its config.
pub fn spawn_app_with(tweak: impl FnOnce(&mut ServeConfig)) -> TestApp {
    let dir = tempfile::tempdir().expect("a temp dir");
    let pg_db = on_postgres().then(|| {
        let cluster = pg::cluster_url().expect(
            "OMNISIM_TEST_STORE=postgres needs OMNISIM_TEST_PG (scripts/test.sh sets both)",
        );
        pg::TempDatabase::create(&cluster)
    });
    let db_url = match &pg_db {
        Some(db) => db.url.clone(),
        None => format!("sqlite://{}", dir.path().join("omnisim.db").display()),
    };
    let mut config = ServeConfig::local(db_url);
    config.workers = Some(2);
    config.shutdown_grace_s = 0.5;
    tweak(&mut config);
    let db_url = config.db.clone();
    let (addr_tx, addr_rx) = std::sync::mpsc::channel();
    let (shutdown_tx, shutdown_rx) = tokio::sync::oneshot::channel::<()>();
    let thread = std::thread::spawn(move || {
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .enable_all()
            .build()
            .expect("a runtime");
        runtime.block_on(async move {
            let app = Application::build(config).await.expect("the server starts");
            addr_tx.send(app.local_addr()).expect("the test waits");
            app.run_until(async {
                let _ = shutdown_rx.await;
            })
            .await
            .expect("the server stops cleanly");
        });
    });
    let addr = addr_rx
        .recv_timeout(Duration::from_secs(30))
        .expect("the server reports its address");
    TestApp {
        base: format!("http://{addr}"),
        client: reqwest::Client::new(),
        db_url,
        shutdown: Some(shutdown_tx),
        thread: Some(thread),
        _dir: dir,
        _pg: pg_db,
    }
}

impl Drop for TestApp {
    fn drop(&mut self) {
        if let Some(tx) = self.shutdown.take() {
            let _ = tx.send(());
        }
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

/// A response: status, headers and body text.
pub struct Answer {
    pub status: u16,
    pub headers: reqwest::header::HeaderMap,
    pub text: String,
}

impl Answer {
    pub fn json(&self) -> Value {
        serde_json::from_str(&self.text).unwrap_or_else(|e| panic!("not JSON ({e}): {}", self.text))
    }

    /// The `details.path` of an error answer.
    pub fn error_path(&self) -> String {
        self.json()["error"]["details"]["path"]
            .as_str()
            .unwrap_or("<none>")
            .to_string()
    }

    pub fn error_code(&self) -> String {
        self.json()["error"]["code"]
            .as_str()
            .unwrap_or("<none>")
            .to_string()
    }
}

impl TestApp {
    pub fn url(&self, path: &str) -> String {
        format!("{}{path}", self.base)
    }

    async fn answer(response: reqwest::Response) -> Answer {
        let status = response.status().as_u16();
        let headers = response.headers().clone();
        let text = response.text().await.expect("a body");
        Answer {
            status,
            headers,
            text,
        }
    }

    pub async fn get(&self, path: &str) -> Answer {
        Self::answer(self.client.get(self.url(path)).send().await.expect("GET")).await
    }

    pub async fn delete(&self, path: &str) -> Answer {
        Self::answer(
            self.client
                .delete(self.url(path))
                .send()
                .await
                .expect("DELETE"),
        )
        .await
    }

    pub async fn post_json(&self, path: &str, body: &Value) -> Answer {
        self.post_raw(path, "application/json", body.to_string())
            .await
    }

    pub async fn post_raw(
        &self,
        path: &str,
        content_type: &str,
        body: impl Into<reqwest::Body>,
    ) -> Answer {
        let request = self
            .client
            .post(self.url(path))
            .header(reqwest::header::CONTENT_TYPE, content_type)
            .body(body);
        Self::answer(request.send().await.expect("POST")).await
    }

    /// `POST /api/runs`; panics unless 202. Returns the id.
    pub async fn create_run(&self, body: &Value) -> String {
        let answer = self.post_json("/api/runs", body).await;
        assert_eq!(answer.status, 202, "{}", answer.text);
        answer.json()["id"].as_str().expect("an id").to_string()
    }

    pub async fn get_run(&self, id: &str) -> Value {
        let answer = self.get(&format!("/api/runs/{id}")).await;
        assert_eq!(answer.status, 200, "{}", answer.text);
        answer.json()
    }

    /// Polls until the run is finished; returns the run's raw JSON text.
    pub async fn wait_finished(&self, id: &str, timeout: Duration) -> String {
        let start = Instant::now();
        loop {
            let answer = self.get(&format!("/api/runs/{id}")).await;
            assert_eq!(answer.status, 200, "{}", answer.text);
            let status = answer.json()["status"].as_str().unwrap_or("").to_string();
            if ["done", "failed", "cancelled"].contains(&status.as_str()) {
                return answer.text;
            }
            assert!(
                start.elapsed() < timeout,
                "run {id} still {status} after {timeout:?}"
            );
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    }

    pub async fn cancel(&self, id: &str) -> Answer {
        self.post_raw(&format!("/api/runs/{id}/cancel"), "application/json", "")
            .await
    }
}

/// The `summary` member of a run's JSON, byte for byte as the server sent it.
pub fn raw_summary(run_text: &str) -> String {
    #[derive(serde::Deserialize)]
    struct Run<'a> {
        #[serde(borrow)]
        summary: Option<&'a serde_json::value::RawValue>,
    }
    let run: Run = serde_json::from_str(run_text).expect("a run");
    run.summary.expect("a summary").get().to_string()
}

/// The summary the core computes for a request, serialised as the service stores it.
pub fn core_summary(request: &omnisim::simulation::SimRequest) -> String {
    let result = omnisim::simulation::simulate(request).expect("the core simulates");
    serde_json::to_string(&result.summary).expect("a summary serialises")
}

/// A bundled scenario's request with a coarser sampling rate, so tests stay fast.
pub fn scenario_request(name: &str, sample_hz: f64) -> omnisim::simulation::SimRequest {
    let mut request = omnisim::scenarios::find(name)
        .unwrap_or_else(|| panic!("scenario {name} is bundled"))
        .request();
    request.sample_hz = Some(sample_hz);
    request
}

/// A paper C style inline robot (the test does not depend on the scenario files).
pub fn inline_robot() -> Value {
    json!({
        "name": "inline mecanum",
        "mass_kg": 23.0,
        "size_m": {"length_m": 0.493, "width_m": 0.454},
        "layout": {"type": "mecanum_rect", "lx_m": 0.19, "ly_m": 0.2, "wheel_radius_m": 0.05},
        "friction": {"mu_rolling": 0.05, "mu_sliding": 0.3, "mu_roller": 0.03},
        "motor": {"kt_nm_per_a": 0.573, "resistance_ohm": 0.94, "no_load_current_a": 0.1},
        "supply_v": 12.0
    })
}

pub fn square_trajectory() -> Value {
    json!({
        "mode": "omni",
        "limits": {"v_max_m_s": 0.5, "a_max_m_s2": 1.0},
        "segments": [
            {"type": "line", "dx_m": 1.0, "dy_m": 0.0},
            {"type": "line", "dx_m": 0.0, "dy_m": 1.0},
            {"type": "line", "dx_m": -1.0, "dy_m": 0.0},
            {"type": "line", "dx_m": 0.0, "dy_m": -1.0}
        ]
    })
}

/// A trajectory that takes long to simulate (for cancelling a running run).
pub fn long_trajectory() -> Value {
    json!({
        "mode": "omni",
        "limits": {"v_max_m_s": 0.5, "a_max_m_s2": 1.0},
        "segments": [{"type": "line", "dx_m": 0.5, "dy_m": 0.0}, {"type": "hold", "duration_s": 60.0}]
    })
}

/// A JSON array of numbers (a series column) as floats.
pub fn numbers(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .unwrap_or_else(|| panic!("not an array: {v}"))
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

/// One part of a `multipart/form-data` body.
pub struct Part<'a> {
    pub name: &'a str,
    pub filename: Option<&'a str>,
    pub content_type: Option<&'a str>,
    pub data: &'a [u8],
}

/// A `multipart/form-data` body written by hand (byte for byte what a browser sends), with
/// its `Content-Type` header value.
pub fn multipart_body(parts: &[Part<'_>]) -> (String, Vec<u8>) {
    let boundary = "----omnisim-test-boundary-7MA4YWxkTrZu0gW";
    let mut body = Vec::new();
    for part in parts {
        body.extend_from_slice(format!("--{boundary}\r\n").as_bytes());
        let mut disposition = format!("Content-Disposition: form-data; name=\"{}\"", part.name);
        if let Some(f) = part.filename {
            disposition.push_str(&format!("; filename=\"{f}\""));
        }
        body.extend_from_slice(disposition.as_bytes());
        body.extend_from_slice(b"\r\n");
        if let Some(t) = part.content_type {
            body.extend_from_slice(format!("Content-Type: {t}\r\n").as_bytes());
        }
        body.extend_from_slice(b"\r\n");
        body.extend_from_slice(part.data);
        body.extend_from_slice(b"\r\n");
    }
    body.extend_from_slice(format!("--{boundary}--\r\n").as_bytes());
    (format!("multipart/form-data; boundary={boundary}"), body)
}

/// A response with its body as bytes (for byte-for-byte checks).
pub struct RawAnswer {
    pub status: u16,
    pub headers: reqwest::header::HeaderMap,
    pub body: Vec<u8>,
}

impl TestApp {
    pub async fn get_bytes(&self, path: &str) -> RawAnswer {
        let response = self.client.get(self.url(path)).send().await.expect("GET");
        RawAnswer {
            status: response.status().as_u16(),
            headers: response.headers().clone(),
            body: response.bytes().await.expect("a body").to_vec(),
        }
    }

    /// `POST /api/experiments` as multipart with a `file` part and an optional `meta` part.
    pub async fn upload_multipart(
        &self,
        filename: &str,
        file: &[u8],
        meta: Option<&Value>,
    ) -> Answer {
        let meta_text = meta.map(|m| m.to_string());
        let mut parts = vec![Part {
            name: "file",
            filename: Some(filename),
            content_type: Some("text/csv"),
            data: file,
        }];
        if let Some(m) = &meta_text {
            parts.push(Part {
                name: "meta",
                filename: None,
                content_type: Some("application/json"),
                data: m.as_bytes(),
            });
        }
        let (content_type, body) = multipart_body(&parts);
        self.post_raw("/api/experiments", &content_type, body).await
    }

    /// `POST /api/experiments` as a raw `text/csv` body; `query` without the `?`.
    pub async fn upload_csv(&self, file: &[u8], query: &str) -> Answer {
        let path = if query.is_empty() {
            "/api/experiments".to_string()
        } else {
            format!("/api/experiments?{query}")
        };
        self.post_raw(&path, "text/csv", file.to_vec()).await
    }

    /// A pool on the server's store itself (not through the API), SQLite or PostgreSQL.
    pub async fn pool(&self) -> sqlx::AnyPool {
        sqlx::any::install_default_drivers();
        sqlx::AnyPool::connect(&self.db_url)
            .await
            .expect("the test opens the database")
    }

    /// Rows of a table, counted in the store itself (not through the API).
    pub async fn count_rows(&self, table: &str) -> i64 {
        let pool = self.pool().await;
        let n: i64 =
            sqlx::query_scalar(sqlx::AssertSqlSafe(format!("SELECT COUNT(*) FROM {table}")))
                .fetch_one(&pool)
                .await
                .expect("a count");
        pool.close().await;
        n
    }

    /// A run of a bundled scenario at `sample_hz`, waited for until done; its id.
    pub async fn done_scenario_run(&self, scenario: &str, sample_hz: f64) -> String {
        let id = self
            .create_run(&json!({"scenario": scenario, "sample_hz": sample_hz}))
            .await;
        let run = self.wait_finished(&id, Duration::from_secs(60)).await;
        assert!(run.contains("\"status\":\"done\""), "{run}");
        id
    }
}
