//! The shared queue's cost and scaling (issue 18, Performance): runs/s of one instance on
//! SQLite, one on PostgreSQL and two on one PostgreSQL store, each instance with one
//! simulation worker (on this 2-core machine the ratio shows the queue's overhead and
//! scaling, not the cores), and the claim latency (p50/p99 from submit to start, the
//! store's `created_at` to `started_at`, of runs submitted one at a time to an idle
//! queue, alternately to each instance).
//!
//! `cargo bench --bench instances`. PostgreSQL: the cluster of `OMNISIM_TEST_PG`, else a
//! throwaway one started with scripts/pg-test-cluster.sh (installed from Debian's
//! packages when missing). `OMNISIM_BENCH_RUNS` sets the runs per configuration (400;
//! a quarter of them, at most 100, measure the claim latency). Without `--bench`
//! (nextest, `cargo test --benches`) a 20-run smoke test on `OMNISIM_TEST_PG`.

use std::time::{Duration, Instant};

use serde_json::{Value, json};

#[path = "support/server.rs"]
mod server;
use server::Server;
#[path = "../tests/support/pg.rs"]
mod pg;

/// A throwaway cluster, stopped and removed on drop.
struct Cluster {
    dir: tempfile::TempDir,
    url: String,
}

fn script() -> String {
    format!("{}/scripts/pg-test-cluster.sh", env!("CARGO_MANIFEST_DIR"))
}

impl Cluster {
    fn start() -> Cluster {
        let dir = tempfile::tempdir().unwrap();
        let out = std::process::Command::new(script())
            .arg("start")
            .arg(dir.path())
            .stderr(std::process::Stdio::inherit())
            .output()
            .expect("scripts/pg-test-cluster.sh runs");
        assert!(out.status.success(), "the PostgreSQL cluster did not start");
        Cluster {
            url: String::from_utf8(out.stdout).unwrap().trim().to_string(),
            dir,
        }
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        let _ = std::process::Command::new(script())
            .arg("stop")
            .arg(self.dir.path())
            .status();
    }
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    sorted[((sorted.len() as f64 - 1.0) * p).round() as usize]
}

async fn count_done(store: &sqlx::AnyPool) -> i64 {
    sqlx::query_scalar("SELECT COUNT(*) FROM runs WHERE status = 'done'")
        .fetch_one(store)
        .await
        .unwrap()
}

/// Submits `n` runs from 8 clients, round-robin over `bases`, and waits until all are
/// done: runs per second from the first submission to the last run stored.
async fn throughput(bases: &[String], store: &sqlx::AnyPool, n: usize, body: &Value) -> f64 {
    let client = reqwest::Client::new();
    let before = count_done(store).await;
    let start = Instant::now();
    let mut clients = Vec::new();
    for c in 0..8 {
        let client = client.clone();
        let bases = bases.to_vec();
        let body = body.clone();
        clients.push(tokio::spawn(async move {
            let mut k = c;
            while k < n {
                let base = &bases[k % bases.len()];
                let r = client
                    .post(format!("{base}/api/runs"))
                    .json(&body)
                    .send()
                    .await
                    .unwrap();
                assert_eq!(r.status().as_u16(), 202);
                k += 8;
            }
        }));
    }
    for c in clients {
        c.await.unwrap();
    }
    while count_done(store).await < before + n as i64 {
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    n as f64 / start.elapsed().as_secs_f64()
}

/// Milliseconds from `created_at` to `started_at` of the runs submitted one at a time.
async fn claim_latency(bases: &[String], store: &sqlx::AnyPool, n: usize) -> Vec<f64> {
    let client = reqwest::Client::new();
    let body = json!({"scenario": "paperC-omni-square", "sample_hz": 10.0});
    let mut ids = Vec::new();
    for k in 0..n {
        let before = count_done(store).await;
        let r: serde_json::Value = client
            .post(format!("{}/api/runs", bases[k % bases.len()]))
            .json(&body)
            .send()
            .await
            .unwrap()
            .json()
            .await
            .unwrap();
        ids.push(r["id"].as_str().unwrap().to_string());
        while count_done(store).await <= before {
            tokio::time::sleep(Duration::from_millis(2)).await;
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    let parse = |s: &str| {
        time::OffsetDateTime::parse(s, &time::format_description::well_known::Rfc3339).unwrap()
    };
    let mut out = Vec::new();
    for id in ids {
        let (created, started): (String, String) =
            sqlx::query_as("SELECT created_at, started_at FROM runs WHERE id = $1")
                .bind(&id)
                .fetch_one(store)
                .await
                .unwrap();
        out.push((parse(&started) - parse(&created)).as_seconds_f64() * 1e3);
    }
    out.sort_by(f64::total_cmp);
    out
}

struct Figures {
    name: &'static str,
    runs_per_s: f64,
    claim_ms: Vec<f64>,
}

async fn measure(name: &'static str, bases: Vec<String>, url: &str, n: usize) -> Figures {
    sqlx::any::install_default_drivers();
    let store = sqlx::AnyPool::connect(url).await.unwrap();
    // The paper C square run at its own rate (10 001 samples); coarse for a smoke test.
    let body = if n < 100 {
        json!({"scenario": "paperC-omni-square", "sample_hz": 20.0})
    } else {
        json!({"scenario": "paperC-omni-square"})
    };
    // Warm up: connections, page cache, the allocator.
    throughput(&bases, &store, 20.min(n), &body).await;
    let runs_per_s = throughput(&bases, &store, n, &body).await;
    let claim_ms = claim_latency(&bases, &store, (n / 4).clamp(10, 100)).await;
    store.close().await;
    Figures {
        name,
        runs_per_s,
        claim_ms,
    }
}

fn one_worker(db: &str) -> impl FnOnce(&mut omnisim::config::ServeConfig) + use<> {
    let db = db.to_string();
    move |c| {
        c.db = db;
        c.workers = Some(1);
        c.queue_limit = 100_000;
    }
}

fn main() {
    // Test runners list tests first (nextest: `--list --format terse`): there are none.
    if std::env::args().any(|a| a == "--list") {
        return;
    }
    // Without `--bench` (`cargo test --benches`): a smoke test of 20 runs, and only on
    // the test cluster when there is one (no cluster of its own).
    let quick = !std::env::args().any(|a| a == "--bench");
    if quick && pg::cluster_url().is_none() {
        eprintln!("skipped: no OMNISIM_TEST_PG for the smoke test of the instances bench");
        return;
    }
    let n: usize = std::env::var("OMNISIM_BENCH_RUNS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(if quick { 20 } else { 400 });
    let own_cluster = pg::cluster_url().is_none().then(Cluster::start);
    let cluster = pg::cluster_url()
        .or_else(|| own_cluster.as_ref().map(|c| c.url.clone()))
        .unwrap();
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap();
    let mut figures = Vec::new();
    {
        let dir = tempfile::tempdir().unwrap();
        let url = format!("sqlite://{}", dir.path().join("bench.db").display());
        let a = Server::start(one_worker(&url));
        figures.push(runtime.block_on(measure(
            "1 instance, SQLite",
            vec![a.base.clone()],
            &url,
            n,
        )));
    }
    {
        let db = pg::TempDatabase::create(&cluster);
        let a = Server::start(one_worker(&db.url));
        figures.push(runtime.block_on(measure(
            "1 instance, PostgreSQL",
            vec![a.base.clone()],
            &db.url,
            n,
        )));
    }
    {
        let db = pg::TempDatabase::create(&cluster);
        let a = Server::start(one_worker(&db.url));
        let b = Server::start(one_worker(&db.url));
        figures.push(runtime.block_on(measure(
            "2 instances, one PostgreSQL",
            vec![a.base.clone(), b.base.clone()],
            &db.url,
            n,
        )));
    }
    println!(
        "paper C square runs ({n} per configuration{}), one simulation worker per instance",
        if n < 100 { ", at 20 Hz" } else { "" }
    );
    println!(
        "{:30} {:>10} {:>16} {:>16}",
        "configuration", "runs/s", "claim p50 (ms)", "claim p99 (ms)"
    );
    for f in &figures {
        println!(
            "{:30} {:>10.1} {:>16.1} {:>16.1}",
            f.name,
            f.runs_per_s,
            percentile(&f.claim_ms, 0.5),
            percentile(&f.claim_ms, 0.99)
        );
    }
    drop(own_cluster);
}
