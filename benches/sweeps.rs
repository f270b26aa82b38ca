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
