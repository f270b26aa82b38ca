//! Measured logs (issue 4, Performance):
//! 1. upload and store a 1 000 000-row log (time + 4 currents) through the real server
//!    on loopback, end to end (request sent → 201 received); the server runs as its own
//!    process (`omnisim serve`) so that its peak RSS (`VmHWM`) is the server's alone.
//!    Targets: ≤ 1.5 s and a peak ≤ 5 × the file size.
//! 2. a validation over 1 000 000 samples at 1 kHz with the lag searched over ±0.5 s,
//!    calling `validate` directly, beside one pass of `interpolate` over the same data as
//!    a baseline. Target: ≤ 200 ms.
//!
//! `cargo bench --bench experiments` (`OMNISIM_BENCH_ROWS` changes the row count,
//! `OMNISIM_BENCH_ONLY=upload|validation` runs one part).

#[path = "../tests/support/binary.rs"]
mod binary;

use std::process::Stdio;
use std::time::{Duration, Instant};

use binary::ServerProcess;
use omnisim::analysis::csvlog::ParsedLog;
use omnisim::analysis::metrics::{find_lag, interpolate};
use omnisim::analysis::validation::{Simulated, ValidationOptions, validate};

/// Motor current `m` at time `t`, A: a few slow sines, like a robot driving a square.
fn current_a(t: f64, m: usize) -> f64 {
    let phase = m as f64 * 0.7;
    0.6 * (0.9 * t + phase).sin() + 0.25 * (3.1 * t + 2.0 * phase).sin() + 0.05 * m as f64
}

/// A CSV of `rows` samples at 1 kHz: `time_s,M1 [A],..,M4 [A]`, 4 decimals.
fn make_log(rows: usize) -> Vec<u8> {
    use std::fmt::Write;
    let mut text = String::with_capacity(rows * 40);
    text.push_str("time_s,M1 [A],M2 [A],M3 [A],M4 [A]\n");
    for k in 0..rows {
        let t = k as f64 * 1e-3;
        let _ = write!(text, "{t:.3}");
        for m in 1..=4 {
            let _ = write!(text, ",{:.4}", current_a(t, m));
        }
        text.push('\n');
    }
    text.into_bytes()
}

/// The binary with one simulation worker, on a fresh SQLite file.
struct Server {
    process: ServerProcess,
    base: String,
    _dir: tempfile::TempDir,
}

impl Server {
    fn start() -> Server {
        let dir = tempfile::tempdir().unwrap();
        let db = format!("sqlite://{}", dir.path().join("bench.db").display());
        let process = ServerProcess::start(&db, 1, Stdio::inherit());
        let base = process.base.clone();
        Server {
            process,
            base,
            _dir: dir,
        }
    }

    /// The server's peak resident set so far, bytes.
    fn peak_rss(&self) -> u64 {
        status_kb(self.process.child.id(), "VmHWM:") * 1024
    }

    fn rss(&self) -> u64 {
        status_kb(self.process.child.id(), "VmRSS:") * 1024
    }
}

fn status_kb(pid: u32, key: &str) -> u64 {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap_or_default();
    status
        .lines()
        .find_map(|l| l.strip_prefix(key))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .unwrap_or(0)
}

/// Time this thread has spent on a CPU (`/proc/thread-self/schedstat`, ns); zero where
/// that file does not exist.
fn thread_cpu() -> Duration {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next()?.parse().ok())
        .map_or(Duration::ZERO, Duration::from_nanos)
}

fn mb(bytes: u64) -> f64 {
    bytes as f64 / 1e6
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

fn median(mut v: Vec<Duration>) -> Duration {
    v.sort();
    v[v.len() / 2]
}

/// Uploads `file`: the time to the 201 and the experiment's id.
async fn upload_id(client: &reqwest::Client, base: &str, file: &[u8]) -> (Duration, String) {
    let start = Instant::now();
    let response = client
        .post(format!("{base}/api/experiments"))
        .header("content-type", "text/csv")
        .body(file.to_vec())
        .send()
        .await
        .unwrap();
    let status = response.status();
    let text = response.text().await.unwrap();
    let elapsed = start.elapsed();
    assert_eq!(status.as_u16(), 201, "{text}");
    let body: serde_json::Value = serde_json::from_str(&text).unwrap();
    (elapsed, body["id"].as_str().unwrap().to_string())
}

async fn upload(client: &reqwest::Client, base: &str, file: &[u8]) -> Duration {
    upload_id(client, base, file).await.0
}

/// A finished paper C run on `base`: its id.
async fn finished_run(client: &reqwest::Client, base: &str) -> String {
    let run: serde_json::Value = client
        .post(format!("{base}/api/runs"))
        .json(&serde_json::json!({"scenario": "paperC-mecanum-square"}))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    let id = run["id"].as_str().unwrap().to_string();
    loop {
        let r: serde_json::Value = client
            .get(format!("{base}/api/runs/{id}"))
            .send()
            .await
            .unwrap()
            .json()
            .await
            .unwrap();
        match r["status"].as_str() {
            Some("done") => return id,
            Some("queued" | "running") => tokio::time::sleep(Duration::from_millis(5)).await,
            other => panic!("the run ended {other:?}"),
        }
    }
}

/// `POST /api/validations` of a paper C run (10 s) against the stored log: the route's
/// own cost beyond `validate` is loading and decoding the log's channels.
async fn validate_route(
    client: &reqwest::Client,
    base: &str,
    run_id: &str,
    experiment_id: &str,
) -> Duration {
    let start = Instant::now();
    let response = client
        .post(format!("{base}/api/validations"))
        .json(&serde_json::json!({"run_id": run_id, "experiment_id": experiment_id}))
        .send()
        .await
        .unwrap();
    let status = response.status();
    let text = response.text().await.unwrap();
    let elapsed = start.elapsed();
    assert_eq!(status.as_u16(), 201, "{text}");
    elapsed
}

fn bench_upload(rows: usize) {
    let file = make_log(rows);
    let server = Server::start();
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap();
    let client = reqwest::Client::new();
    // A small upload first, so the baseline includes a warmed-up server.
    runtime.block_on(upload(&client, &server.base, &make_log(1000)));
    let rss_before = server.rss();
    let peak_before = server.peak_rss();
    let (first, experiment_id) = runtime.block_on(upload_id(&client, &server.base, &file));
    let peak_after_first = server.peak_rss();
    let mut times = vec![first];
    for _ in 0..2 {
        times.push(runtime.block_on(upload(&client, &server.base, &file)));
    }
    let peak = server.peak_rss();
    let run_id = runtime.block_on(finished_run(&client, &server.base));
    let route: Vec<Duration> = (0..5)
        .map(|_| {
            runtime.block_on(validate_route(
                &client,
                &server.base,
                &run_id,
                &experiment_id,
            ))
        })
        .collect();
    let size = file.len() as u64;
    println!(
        "upload {rows} rows ({:.1} MB, time + 4 currents), raw text/csv over loopback, 3 times:",
        mb(size)
    );
    println!(
        "  end to end: first {:.0} ms, median {:.0} ms, min {:.0} ms (target <= 1500 ms)",
        ms(first),
        ms(median(times.clone())),
        ms(*times.iter().min().unwrap())
    );
    println!(
        "  server peak RSS: {:.1} MB = {:.2} x the file (target <= 5 x); before the upload: \
         RSS {:.1} MB, peak {:.1} MB; after the first: peak {:.1} MB",
        mb(peak),
        peak as f64 / size as f64,
        mb(rss_before),
        mb(peak_before),
        mb(peak_after_first)
    );
    println!(
        "  peak growth over the pre-upload RSS: {:.1} MB = {:.2} x the file",
        mb(peak.saturating_sub(rss_before)),
        peak.saturating_sub(rss_before) as f64 / size as f64
    );
    println!(
        "  POST /api/validations of a 10 s paper C run against this log (load and decode {rows} rows, validate the overlap): median {:.0} ms, min {:.0} ms over 5",
        ms(median(route.clone())),
        ms(*route.iter().min().unwrap())
    );
}

/// Validations timed (the median of a noisy machine needs more than a few).
const REPEATS: usize = 11;

fn bench_validation(samples: usize) {
    let dt = 1e-3;
    let t: Vec<f64> = (0..samples).map(|k| k as f64 * dt).collect();
    let sim_currents: Vec<Vec<f64>> = (1..=4)
        .map(|m| t.iter().map(|&t| current_a(t, m)).collect())
        .collect();
    // The measurement: the simulation delayed by 0.2 s, scaled, with an offset (which,
    // inside the |I| the lag search correlates, moves the slow sines' broad peak a few ms).
    let lag_s = 0.2;
    let log = ParsedLog {
        time_s: t.clone(),
        motors: (1..=4)
            .map(|m| {
                (
                    m,
                    t.iter()
                        .map(|&t| 1.1 * current_a(t - lag_s, m) + 0.02)
                        .collect(),
                )
            })
            .collect(),
        ..ParsedLog::default()
    };
    let simulated = Simulated {
        t_s: &t,
        current_a: &sim_currents,
        duty: None,
    };
    let options = ValidationOptions::default();
    let mut times = Vec::new();
    let mut on_cpu = Vec::new();
    let mut found = 0.0;
    for _ in 0..REPEATS {
        let (start, cpu) = (Instant::now(), thread_cpu());
        let result = validate(&simulated, &log, &options).expect("a validation");
        times.push(start.elapsed());
        on_cpu.push(thread_cpu().saturating_sub(cpu));
        found = result.lag_s;
    }
    let mut baseline = Vec::new();
    for _ in 0..5 {
        let start = Instant::now();
        let at: Vec<f64> = t.iter().map(|t| t - lag_s).collect();
        let out = interpolate(&t, &sim_currents[0], &at);
        std::hint::black_box(out);
        baseline.push(start.elapsed());
    }
    // Where the time goes: the lag search alone on the summed |I| of both sides.
    let sum_abs = |channels: &[&[f64]]| -> Vec<f64> {
        (0..samples)
            .map(|k| channels.iter().map(|c| c[k].abs()).sum())
            .collect()
    };
    let sim_sum = sum_abs(&sim_currents.iter().map(Vec::as_slice).collect::<Vec<_>>());
    let meas_sum = sum_abs(
        &log.motors
            .iter()
            .map(|m| m.1.as_slice())
            .collect::<Vec<_>>(),
    );
    let mut lag_only = Vec::new();
    let mut lag_cpu = Vec::new();
    for _ in 0..5 {
        let (start, cpu) = (Instant::now(), thread_cpu());
        std::hint::black_box(find_lag(&sim_sum, &meas_sum, dt, 0.5));
        lag_only.push(start.elapsed());
        lag_cpu.push(thread_cpu().saturating_sub(cpu));
    }
    println!(
        "validation of {samples} samples x 4 motors at 1 kHz, lag search +-0.5 s (found {found:.3} s, true {lag_s} s):"
    );
    println!(
        "  median {:.0} ms, min {:.0} ms over {REPEATS} (target <= 200 ms); baseline, one interpolate pass of one channel: median {:.1} ms; the lag search (find_lag) alone: median {:.0} ms",
        ms(median(times.clone())),
        ms(*times.iter().min().unwrap()),
        ms(median(baseline)),
        ms(median(lag_only))
    );
    println!(
        "  on-CPU time of this thread (what the machine's other load does not inflate): validation median {:.0} ms, min {:.0} ms; find_lag alone median {:.0} ms",
        ms(median(on_cpu.clone())),
        ms(*on_cpu.iter().min().unwrap()),
        ms(median(lag_cpu))
    );
}

fn main() {
    // Test runners list tests first (nextest: `--list --format terse`): there are none.
    if std::env::args().any(|a| a == "--list") {
        return;
    }
    // `cargo test --benches` runs this with `--bench` absent: keep that quick.
    let benching = std::env::args().any(|a| a == "--bench");
    let rows: usize = std::env::var("OMNISIM_BENCH_ROWS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(if benching { 1_000_000 } else { 10_000 });
    // `OMNISIM_BENCH_ONLY=validation` (or `upload`) runs one part.
    let only = std::env::var("OMNISIM_BENCH_ONLY").unwrap_or_default();
    if only.is_empty() || only == "upload" {
        bench_upload(rows);
    }
    if only.is_empty() || only == "validation" {
        bench_validation(rows);
    }
}
