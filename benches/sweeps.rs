//! Issue 18's sweep target: a 10 000-run quasi-static sweep (the paper C omni square at
//! its 1 kHz, 10 000 samples a run, the robot's mass varied) through the real queue and
//! store, summaries only (the default), with one instance on this machine: ≤ 30 s from
//! `POST /api/sweeps` to the last run done. Prints the time of each phase (expansion and
//! storing, running, reading the table as CSV), runs/s, and as the baseline measured in
//! the same command the time of one run computed in memory on one thread × the run
//! count (and over the worker count).
//!
//! The sweep runs twice on fresh servers, one run per claim (`--sweep-batch 1`, the
//! queue before issue 31's batches) and in batches (the default), and the tables must be
//! the same; the process's CPU per run of each is printed against the model core's.
//!
//! `cargo bench --bench sweeps` (`OMNISIM_BENCH_RUNS=N` for another run count). Without
//! `--bench` (nextest, `cargo test --benches`) a 40-run smoke test.

use std::time::{Duration, Instant};

use serde_json::{Value, json};

const SCENARIO: &str = "paperC-omni-square";

#[path = "support/server.rs"]
mod server;
use server::Server;

fn median(mut x: Vec<f64>) -> f64 {
    x.sort_by(f64::total_cmp);
    x[x.len() / 2]
}

/// One run of the sweep's base computed in memory on this thread, median of `k`, s.
fn one_run_s(k: usize) -> f64 {
    let mut request = omnisim::scenarios::find(SCENARIO).unwrap().request();
    request.robot["mass_kg"] = json!(25.0);
    let times = (0..k)
        .map(|_| {
            let t0 = Instant::now();
            std::hint::black_box(omnisim::simulation::simulate(&request).unwrap());
            t0.elapsed().as_secs_f64()
        })
        .collect();
    median(times)
}

/// One run of the sweep's base as the model core does it (the `quasi_static` bench's
/// `quasi_static_seed_with_summary` for this scenario: prepared once, the model and its
/// summary), median of `k`, s.
fn core_run_s(k: usize) -> f64 {
    let mut request = omnisim::scenarios::find(SCENARIO).unwrap().request();
    request.robot["mass_kg"] = json!(25.0);
    let prepared = omnisim::simulation::prepare(&request).unwrap();
    let times = (0..k)
        .map(|_| {
            let t0 = Instant::now();
            std::hint::black_box(omnisim::simulation::run(prepared.clone()).unwrap());
            t0.elapsed().as_secs_f64()
        })
        .collect();
    median(times)
}

/// One run of the sweep's base as a worker computes a sweep's summary-only run: prepared
/// once, `run_summary_with` in one kept scratch (chunks of 256 samples, the summary
/// accumulated), median of `k`, s.
fn summary_run_s(k: usize) -> f64 {
    let mut request = omnisim::scenarios::find(SCENARIO).unwrap().request();
    request.robot["mass_kg"] = json!(25.0);
    let prepared = omnisim::simulation::prepare(&request).unwrap();
    let mut scratch = omnisim::model::quasistatic::Scratch::default();
    let watch = omnisim::model::watch::Watch::default();
    let times = (0..k)
        .map(|_| {
            let t0 = Instant::now();
            std::hint::black_box(
                omnisim::simulation::run_summary_with(prepared.clone(), &watch, &mut scratch)
                    .unwrap(),
            );
            t0.elapsed().as_secs_f64()
        })
        .collect();
    median(times)
}

/// CPU time of this process (every thread: the server's workers, its store, this
/// client), user and system, s; from /proc (Linux's USER_HZ is 100).
fn process_cpu_s() -> (f64, f64) {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    // After the command's closing parenthesis: fields 3.. of proc(5); utime and stime
    // are fields 14 and 15.
    let rest = stat.rsplit_once(')').map_or("", |(_, r)| r);
    let f: Vec<f64> = rest
        .split_whitespace()
        .map(|x| x.parse().unwrap_or(0.0))
        .collect();
    (
        f.get(11).copied().unwrap_or(0.0) / 100.0,
        f.get(12).copied().unwrap_or(0.0) / 100.0,
    )
}

/// A line of /proc/self/status in MiB (`VmHWM`, `VmRSS`).
fn status_mib(key: &str) -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .unwrap_or_default()
        .lines()
        .find_map(|l| l.strip_prefix(key)?.strip_prefix(':'))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<f64>().ok())
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

/// What one sweep through the server cost.
struct Measured {
    workers: usize,
    queued_s: f64,
    total_s: f64,
    table_s: f64,
    table_bytes: usize,
    /// The table as CSV without its `run_id` column (the ids differ between sweeps).
    rows: Vec<String>,
    user_s: f64,
    system_s: f64,
}

impl Measured {
    fn per_run_ms(&self, n: usize) -> f64 {
        1e3 * (self.user_s + self.system_s) / n as f64
    }
}

/// A sweep of `n` runs on a fresh server whose workers claim up to `batch` runs of a
/// sweep at once (`--sweep-batch`; 1: one claim and one store statement per run, as
/// before issue 31's batches).
fn sweep(n: usize, batch: u64) -> Measured {
    // `OMNISIM_BENCH_WORKERS=N`: N simulation workers (default: one per core).
    let workers = std::env::var("OMNISIM_BENCH_WORKERS")
        .ok()
        .and_then(|w| w.parse().ok());
    let server = Server::start(|c| {
        c.sweep_batch = batch;
        c.workers = workers.or(c.workers);
    });
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap();
    runtime.block_on(async {
        let client = reqwest::Client::new();
        // n distinct masses from 20 to 30 kg.
        let masses: Vec<f64> = (0..n)
            .map(|k| 20.0 + 10.0 * k as f64 / (n.max(2) - 1) as f64)
            .collect();
        let body = json!({"base": {"scenario": SCENARIO}, "grid": {"robot.mass_kg": masses}});
        let t0 = Instant::now();
        let cpu0 = process_cpu_s();
        let answer = client
            .post(format!("{}/api/sweeps", server.base))
            .json(&body)
            .send()
            .await
            .unwrap();
        assert_eq!(answer.status().as_u16(), 202);
        let created: Value = answer.json().await.unwrap();
        let queued_s = t0.elapsed().as_secs_f64();
        let id = created["id"].as_str().unwrap().to_string();
        let status = loop {
            let s: Value = client
                .get(format!("{}/api/sweeps/{id}?rows=false", server.base))
                .send()
                .await
                .unwrap()
                .json()
                .await
                .unwrap();
            if s["queued"] == 0 && s["running"] == 0 {
                break s;
            }
            tokio::time::sleep(Duration::from_millis(50)).await;
        };
        let total_s = t0.elapsed().as_secs_f64();
        let cpu1 = process_cpu_s();
        assert_eq!(status["done"].as_u64(), Some(n as u64), "{status}");
        let t1 = Instant::now();
        let table = client
            .get(format!("{}/api/sweeps/{id}/table?format=csv", server.base))
            .send()
            .await
            .unwrap()
            .text()
            .await
            .unwrap();
        let table_s = t1.elapsed().as_secs_f64();
        assert_eq!(table.lines().count(), n + 1);
        Measured {
            workers: server.workers,
            queued_s,
            total_s,
            table_s,
            table_bytes: table.len(),
            rows: table
                .lines()
                .map(|l| l.split_once(',').map_or(l, |(_, rest)| rest).to_string())
                .collect(),
            user_s: cpu1.0 - cpu0.0,
            system_s: cpu1.1 - cpu0.1,
        }
    })
}

fn bench(n: usize) {
    // After (batches), then before (one run per claim), one after the other in this
    // process; then the baselines.
    // `OMNISIM_BENCH_SWEEP_BATCH=N`: batches of at most N (default: the server's);
    // `OMNISIM_BENCH_ONLY=batches` leaves out the sweep of one run per claim (profiling).
    let batch = std::env::var("OMNISIM_BENCH_SWEEP_BATCH")
        .ok()
        .and_then(|b| b.parse().ok())
        .unwrap_or(omnisim::config::ServeConfig::local("").sweep_batch);
    let only_batches = std::env::var("OMNISIM_BENCH_ONLY").is_ok_and(|o| o == "batches");
    let after = sweep(n, batch);
    let before = if only_batches {
        None
    } else {
        Some(sweep(n, 1))
    };
    if let Some(before) = &before {
        assert!(
            before.rows == after.rows,
            "the batched sweep's table differs from the one-run-per-claim sweep's"
        );
    }
    let one = one_run_s(if n >= 1000 { 200 } else { 10 });
    let core = core_run_s(if n >= 1000 { 200 } else { 10 });
    let summary_only = summary_run_s(if n >= 1000 { 200 } else { 10 });
    let baseline = one * n as f64;
    println!(
        "sweep of {n} quasi-static runs ({SCENARIO}, 10 000 samples each, summaries only, \
         {} workers); the same table (run ids aside) both ways:",
        after.workers
    );
    let batches = format!("batches (--sweep-batch {batch})");
    let measured = before
        .iter()
        .map(|m| ("one run per claim (--sweep-batch 1)", m))
        .chain([(batches.as_str(), &after)]);
    for (what, m) in measured {
        println!("  {what}:");
        println!(
            "    expanded, checked and queued (202) in {:.2} s",
            m.queued_s
        );
        println!(
            "    all runs done in {:.2} s from the POST ({:.0} runs/s){}; {:.2}× the \
             one-thread in-memory baseline",
            m.total_s,
            n as f64 / m.total_s,
            if n >= 10_000 {
                if m.total_s <= 30.0 {
                    ", within the 30 s target"
                } else {
                    ", OVER the 30 s target"
                }
            } else {
                ""
            },
            m.total_s / baseline
        );
        println!(
            "    table as CSV ({} bytes) in {:.2} s",
            m.table_bytes, m.table_s
        );
        println!(
            "    CPU of the whole process while the sweep ran (queue, workers, store, this \
             client): {:.2} s user + {:.2} s system = {:.3} ms per run; per-run CPU / core = \
             {:.2} (target ≤ 1.3)",
            m.user_s,
            m.system_s,
            m.per_run_ms(n),
            m.per_run_ms(n) / (core * 1e3)
        );
    }
    println!(
        "  baselines: one run in memory {:.2} ms × {n} = {baseline:.2} s on one thread \
         ({:.2} s over {} workers); the model core on one run (prepared once, model and \
         summary, the quasi_static bench's measure) {:.3} ms; the same run as a worker \
         computes a summary-only one (`run_summary_with`, one scratch) {:.3} ms",
        one * 1e3,
        baseline / after.workers as f64,
        after.workers,
        core * 1e3,
        summary_only * 1e3,
    );
    if let Some(before) = &before {
        println!(
            "  batches / one run per claim: {:.2}× the CPU per run",
            after.per_run_ms(n) / before.per_run_ms(n)
        );
    }
    println!(
        "  memory (both sweeps): peak RSS {:.0} MiB, RSS after {:.0} MiB",
        status_mib("VmHWM"),
        status_mib("VmRSS")
    );
}

fn main() {
    // Test runners list tests first (nextest: `--list --format terse`): there are none.
    if std::env::args().any(|a| a == "--list") {
        return;
    }
    if !std::env::args().any(|a| a == "--bench") {
        bench(40);
        return;
    }
    let n = std::env::var("OMNISIM_BENCH_RUNS")
        .ok()
        .and_then(|r| r.parse().ok())
        .unwrap_or(10_000);
    bench(n);
}
