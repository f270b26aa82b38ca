//! The store's size and start (issue 31 items 3 and 4):
//!
//! - `wal`: a sustained load of paper C square runs (10 001 samples, series stored) from 8
//!   clients, while 2 more read (run lists, series of earlier runs: readers holding WAL
//!   snapshots, which starved the PASSIVE checkpoints): the WAL file's size sampled every
//!   5 ms, its maximum during the load and how long after the load it is back under
//!   `journal_size_limit`, beside the database file's size; and the stored bytes of a
//!   run's series (the `col-v2` codec) against the same series encoded the old way
//!   (`f64le-xor-shuffle-lz4`), in the same run.
//! - `startup`: the release binary's time from spawn to its first `GET /api/health` 200,
//!   on an empty store and on one of 100 000 stored runs (rows copied in SQL from one real
//!   run); beside it, in the same run, `omnisim check` on that store (the `quick_check`
//!   every start used to wait for) and the time until the health's `integrity` is `ok`.
//!
//! `cargo bench --bench store` (`OMNISIM_BENCH_ONLY=wal|startup`; `OMNISIM_BENCH_RUNS`,
//! default 5 000, the runs of the load; `OMNISIM_BENCH_STORED`, default 100 000, the
//! stored runs of the start). Without `--bench` (nextest, `cargo test --benches`) a
//! smoke test: 100 runs, 2 000 stored.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use serde_json::{Value, json};

#[path = "support/server.rs"]
mod server;
use server::Server;

use omnisim::db::JOURNAL_SIZE_LIMIT;

fn mb(bytes: u64) -> f64 {
    bytes as f64 / 1e6
}

fn file_len(path: &Path) -> u64 {
    std::fs::metadata(path).map_or(0, |m| m.len())
}

fn with_suffix(path: &Path, suffix: &str) -> PathBuf {
    let mut name = path.as_os_str().to_owned();
    name.push(suffix);
    name.into()
}

async fn queue_empty(client: &reqwest::Client, base: &str) -> bool {
    let h: Value = client
        .get(format!("{base}/api/health"))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    h["queue"]["queued"] == 0 && h["queue"]["running"] == 0
}

/// The WAL's size every 5 ms until `stop`, as (seconds since `t0`, bytes).
fn sample_wal(
    wal: PathBuf,
    t0: Instant,
    stop: Arc<std::sync::atomic::AtomicBool>,
) -> std::thread::JoinHandle<Vec<(f64, u64)>> {
    std::thread::spawn(move || {
        let mut out = Vec::new();
        while !stop.load(std::sync::atomic::Ordering::Relaxed) {
            out.push((t0.elapsed().as_secs_f64(), file_len(&wal)));
            std::thread::sleep(Duration::from_millis(5));
        }
        out
    })
}

async fn wal(n: usize) {
    let server = Server::start(|c| c.queue_limit = 100_000);
    let base = server.base.clone();
    let db = server.db.clone();
    let wal = with_suffix(&db, "-wal");
    let client = reqwest::Client::new();
    let body = json!({"scenario": "paperC-omni-square"});
    let t0 = Instant::now();
    let stop = Arc::new(std::sync::atomic::AtomicBool::new(false));
    let sampler = sample_wal(wal.clone(), t0, stop.clone());
    let ids = Arc::new(Mutex::new(Vec::<String>::new()));
    let loading = Arc::new(std::sync::atomic::AtomicBool::new(true));
    let mut readers = Vec::new();
    for r in 0..2u64 {
        let (client, base, ids, loading) =
            (client.clone(), base.clone(), ids.clone(), loading.clone());
        readers.push(tokio::spawn(async move {
            let mut k = r;
            let mut reads = 0usize;
            while loading.load(std::sync::atomic::Ordering::Relaxed) {
                k = k
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let id = {
                    let ids = ids.lock().unwrap();
                    (!ids.is_empty()).then(|| ids[(k >> 33) as usize % ids.len()].clone())
                };
                let path = match id {
                    // A zoom window is never cached: the series is read (decoded, kept).
                    Some(id) if k % 3 != 0 => format!(
                        "/api/runs/{id}/series?from_s={}&to_s=9&max_points=400",
                        (k >> 40) % 8
                    ),
                    _ => "/api/runs?limit=100".to_string(),
                };
                let r = client.get(format!("{base}{path}")).send().await.unwrap();
                let _ = r.bytes().await.unwrap();
                reads += 1;
            }
            reads
        }));
    }
    let clients = 8;
    let mut tasks = Vec::new();
    for c in 0..clients {
        let (client, base, body, ids) = (client.clone(), base.clone(), body.clone(), ids.clone());
        tasks.push(tokio::spawn(async move {
            for _ in (c..n).step_by(clients) {
                loop {
                    let r = client
                        .post(format!("{base}/api/runs"))
                        .json(&body)
                        .send()
                        .await
                        .unwrap();
                    if r.status().as_u16() == 202 {
                        let v: Value = r.json().await.unwrap();
                        ids.lock()
                            .unwrap()
                            .push(v["id"].as_str().unwrap().to_string());
                        break;
                    }
                    tokio::time::sleep(Duration::from_millis(50)).await;
                }
            }
        }));
    }
    for t in tasks {
        t.await.unwrap();
    }
    while !queue_empty(&client, &base).await {
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    let end = t0.elapsed().as_secs_f64();
    loading.store(false, std::sync::atomic::Ordering::Relaxed);
    let mut reads = 0;
    for r in readers {
        reads += r.await.unwrap();
    }
    // Six seconds after the load, idle.
    tokio::time::sleep(Duration::from_secs(6)).await;
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    let samples = sampler.join().unwrap();
    let during = samples
        .iter()
        .filter(|(t, _)| *t <= end)
        .map(|s| s.1)
        .max()
        .unwrap_or(0);
    let last_over = samples
        .iter()
        .filter(|(_, b)| *b > JOURNAL_SIZE_LIMIT)
        .map(|s| s.0)
        .fold(f64::NEG_INFINITY, f64::max);
    let back_under = if last_over.is_finite() {
        format!("{:.2} s", (last_over - end).max(0.0))
    } else {
        "never over".to_string()
    };
    let at = |s: f64| {
        samples
            .iter()
            .find(|(t, _)| *t >= end + s)
            .map_or(0, |x| x.1)
    };
    let store = file_len(&db);
    // What a run's series takes: the new codec as stored, the old one on the same values.
    let (v2, v1, runs) = stored_bytes(&db, 20).await;
    println!(
        "wal: {n} paper C square runs from 8 clients and {reads} reads from 2 in {end:.1} s \
         ({:.0} runs/s); journal_size_limit {:.1} MB",
        n as f64 / end,
        mb(JOURNAL_SIZE_LIMIT)
    );
    println!(
        "  WAL max during the load {:.1} MB ({:.2}x the limit); at the end {:.1} MB, +1 s {:.1} MB, \
         +5 s {:.1} MB; last over the limit {back_under} after the end",
        mb(during),
        during as f64 / JOURNAL_SIZE_LIMIT as f64,
        mb(at(0.0)),
        mb(at(1.0)),
        mb(at(5.0)),
    );
    println!(
        "  database file {:.1} MB; series per run {:.1} kB (col-v2, as stored, mean of {runs}) \
         vs {:.1} kB (f64le-xor-shuffle-lz4, the same values): {:.2}x smaller",
        mb(store),
        v2 / 1e3,
        v1 / 1e3,
        v1 / v2
    );
    drop(server);
}

/// Mean bytes of a stored run's series channels (the first `runs` runs), as stored and
/// re-encoded with the old codec.
async fn stored_bytes(db: &Path, runs: i64) -> (f64, f64, i64) {
    let pool = sqlx::SqlitePool::connect(&format!("sqlite://{}", db.display()))
        .await
        .unwrap();
    let rows: Vec<(i64, String, String, i64, Vec<u8>)> = sqlx::query_as(
        "SELECT run_seq, name, codec, samples, data FROM run_series \
         WHERE run_seq IN (SELECT seq FROM runs WHERE status = 'done' ORDER BY seq LIMIT ?) \
         ORDER BY run_seq, idx",
    )
    .bind(runs)
    .fetch_all(&pool)
    .await
    .unwrap();
    pool.close().await;
    let count = rows
        .iter()
        .map(|r| r.0)
        .collect::<std::collections::BTreeSet<_>>()
        .len()
        .max(1) as i64;
    let stored: usize = rows.iter().map(|r| r.4.len()).sum();
    let raw = rows
        .into_iter()
        .map(|(_, name, codec, samples, data)| (name, codec, samples, data))
        .collect();
    let decoded = omnisim::db::codec::decode(raw).unwrap();
    let old: usize = decoded
        .columns
        .iter()
        .map(|c| omnisim::db::codec::encode_column(c).len())
        .sum();
    (
        stored as f64 / count as f64,
        old as f64 / count as f64,
        count,
    )
}

/// A store of one real paper C square run, copied `n` times in SQL (its series too).
fn build_store(dir: &Path, n: usize, runtime: &tokio::runtime::Runtime) -> String {
    let url = format!("sqlite://{}", dir.join("stored.db").display());
    {
        let server = Server::start_on(url.clone(), |c| c.queue_limit = 10);
        runtime.block_on(async {
            let client = reqwest::Client::new();
            let r = client
                .post(format!("{}/api/runs", server.base))
                .json(&json!({"scenario": "paperC-omni-square"}))
                .send()
                .await
                .unwrap();
            assert_eq!(r.status().as_u16(), 202);
            while !queue_empty(&client, &server.base).await {
                tokio::time::sleep(Duration::from_millis(10)).await;
            }
        });
    }
    runtime.block_on(async {
        let pool = sqlx::SqlitePool::connect(&url).await.unwrap();
        let columns: Vec<String> =
            sqlx::query_scalar("SELECT name FROM pragma_table_info('runs') WHERE name NOT IN ('seq', 'id')")
                .fetch_all(&pool)
                .await
                .unwrap();
        let columns = columns.join(", ");
        let mut conn = pool.acquire().await.unwrap();
        sqlx::raw_sql("PRAGMA synchronous = OFF")
            .execute(&mut *conn)
            .await
            .unwrap();
        let batch = 10_000;
        for start in (0..n.saturating_sub(1)).step_by(batch) {
            let end = (start + batch).min(n - 1);
            let sql = format!(
                "BEGIN; \
                 WITH RECURSIVE k(i) AS (SELECT {start} UNION ALL SELECT i + 1 FROM k WHERE i + 1 < {end}) \
                 INSERT INTO runs (id, {columns}) SELECT printf('bench-%08d', i), {columns} \
                 FROM k, (SELECT * FROM runs WHERE seq = 1); \
                 INSERT INTO run_series (run_seq, idx, name, codec, samples, data) \
                 SELECT r.seq, s.idx, s.name, s.codec, s.samples, s.data FROM runs r, run_series s \
                 WHERE s.run_seq = 1 AND r.id >= printf('bench-%08d', {start}) AND r.id LIKE 'bench-%'; \
                 COMMIT; PRAGMA wal_checkpoint(TRUNCATE);"
            );
            sqlx::raw_sql(sqlx::AssertSqlSafe(sql))
                .execute(&mut *conn)
                .await
                .unwrap();
        }
        drop(conn);
        pool.close().await;
    });
    url
}

/// Spawns the binary on `url`: milliseconds to its first health 200, and to its
/// `integrity` being `ok` (None if it did not turn `ok` within a minute).
fn time_start(url: &str, runtime: &tokio::runtime::Runtime) -> (f64, Option<f64>) {
    let t0 = Instant::now();
    let mut child = Command::new(env!("CARGO_BIN_EXE_omnisim"))
        .args(["serve", "--addr", "127.0.0.1:0", "--db", url])
        .env("RUST_LOG", "warn")
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut line = String::new();
    std::io::BufRead::read_line(
        &mut std::io::BufReader::new(child.stdout.take().unwrap()),
        &mut line,
    )
    .unwrap();
    let addr = line
        .trim()
        .strip_prefix("listening on ")
        .unwrap_or_else(|| panic!("unexpected first line: {line}"))
        .to_string();
    let times = runtime.block_on(async {
        let client = reqwest::Client::new();
        let mut first = None;
        loop {
            if let Ok(r) = client.get(format!("{addr}/api/health")).send().await
                && r.status().as_u16() == 200
            {
                let first = *first.get_or_insert_with(|| t0.elapsed().as_secs_f64() * 1e3);
                let h: Value = r.json().await.unwrap();
                if h["integrity"] == "ok" {
                    return (first, Some(t0.elapsed().as_secs_f64() * 1e3));
                }
                if t0.elapsed() > Duration::from_secs(60) {
                    return (first, None);
                }
                tokio::time::sleep(Duration::from_millis(5)).await;
            } else {
                tokio::time::sleep(Duration::from_micros(500)).await;
            }
        }
    });
    let _ = child.kill();
    let _ = child.wait();
    times
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn startup(stored: usize, rounds: usize, runtime: &tokio::runtime::Runtime) {
    let dir = tempfile::tempdir().unwrap();
    let built = Instant::now();
    let full = build_store(dir.path(), stored, runtime);
    let build_s = built.elapsed().as_secs_f64();
    let empty = format!("sqlite://{}", dir.path().join("empty.db").display());
    // The empty store migrated once, so that each start finds it as a server left it.
    time_start(&empty, runtime);
    let (mut empty_first, mut full_first, mut full_ok) = (Vec::new(), Vec::new(), Vec::new());
    // Alternating, so that load on the machine falls on both alike.
    for _ in 0..rounds {
        empty_first.push(time_start(&empty, runtime).0);
        let (first, ok) = time_start(&full, runtime);
        full_first.push(first);
        full_ok.push(ok.unwrap_or(f64::NAN));
    }
    let check = Instant::now();
    let out = Command::new(env!("CARGO_BIN_EXE_omnisim"))
        .args(["check", "--db", &full])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let check_ms = check.elapsed().as_secs_f64() * 1e3;
    let size = file_len(&dir.path().join("stored.db"));
    println!(
        "startup: spawn to first GET /api/health 200, median of {rounds} (min..max), release binary"
    );
    let range = |v: &[f64]| {
        let (lo, hi) = v
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
                (a.min(*x), b.max(*x))
            });
        format!("{lo:.1}..{hi:.1}")
    };
    println!(
        "  empty store                  {:>8.1} ms ({})",
        median(empty_first.clone()),
        range(&empty_first)
    );
    println!(
        "  {stored} stored runs ({:.0} MB) {:>8.1} ms ({}); integrity `ok` after {:.0} ms",
        mb(size),
        median(full_first.clone()),
        range(&full_first),
        median(full_ok)
    );
    println!(
        "  baseline, same store: `omnisim check` (the quick_check each start used to wait for) {check_ms:.0} ms; \
         store built in {build_s:.0} s"
    );
}

fn main() {
    if std::env::args().any(|a| a == "--list") {
        return;
    }
    let quick = !std::env::args().any(|a| a == "--bench");
    let only = std::env::var("OMNISIM_BENCH_ONLY").unwrap_or_default();
    let number = |name: &str, default: usize| {
        std::env::var(name)
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(default)
    };
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap();
    if only.is_empty() || only == "wal" {
        let n = number("OMNISIM_BENCH_RUNS", if quick { 100 } else { 5_000 });
        runtime.block_on(wal(n));
    }
    if only.is_empty() || only == "startup" {
        let stored = number("OMNISIM_BENCH_STORED", if quick { 2_000 } else { 100_000 });
        startup(stored, if quick { 2 } else { 7 }, &runtime);
    }
}
