//! Issue 18's sweep target: a 10 000-run quasi-static sweep (the paper C omni square at
//! its 1 kHz, 10 000 samples a run, the robot's mass varied) through the real queue and
//! store, summaries only (the default), with one instance on this machine: ≤ 30 s from
//! `POST /api/sweeps` to the last run done. Prints the time of each phase (expansion and
//! storing, running, reading the table as CSV), runs/s, and as the baseline measured in
//! the same command the time of one run computed in memory on one thread × the run
//! count (and over the worker count).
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

fn bench(n: usize) {
    let server = Server::start(|_| {});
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
        let one = one_run_s(if n >= 1000 { 200 } else { 10 });
        let core = core_run_s(if n >= 1000 { 200 } else { 10 });
        let (user_s, system_s) = (cpu1.0 - cpu0.0, cpu1.1 - cpu0.1);
        let per_run_ms = 1e3 * (user_s + system_s) / n as f64;
        let baseline = one * n as f64;
        println!(
            "sweep of {n} quasi-static runs ({SCENARIO}, 10 000 samples each, summaries only, \
             {} workers):",
            server.workers
        );
        println!("  expanded, checked and queued (202) in {queued_s:.2} s");
        println!(
            "  all runs done in {total_s:.2} s from the POST ({:.0} runs/s){}",
            n as f64 / total_s,
            if n >= 10_000 {
                if total_s <= 30.0 {
                    ", within the 30 s target"
                } else {
                    ", OVER the 30 s target"
                }
            } else {
                ""
            }
        );
        println!("  table as CSV ({} bytes) in {table_s:.2} s", table.len());
        println!(
            "  baseline: one run in memory {:.2} ms × {n} = {baseline:.2} s on one thread \
             ({:.2} s over {} workers); the sweep took {:.2}× the one-thread baseline",
            one * 1e3,
            baseline / server.workers as f64,
            server.workers,
            total_s / baseline
        );
        println!(
            "  CPU of the whole process while the sweep ran (queue, workers, store, this \
             client): {user_s:.2} s user + {system_s:.2} s system = {per_run_ms:.3} ms per run; \
             baseline, the model core on one run (prepared once, model and summary, the \
             quasi_static bench's measure): {:.3} ms; per-run CPU / core = {:.2} (target \
             ≤ 1.3)",
            core * 1e3,
            per_run_ms / (core * 1e3)
        );
        println!(
            "  memory: peak RSS {:.0} MiB, RSS after the sweep {:.0} MiB",
            status_mib("VmHWM"),
            status_mib("VmRSS")
        );
    });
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
