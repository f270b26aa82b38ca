//! End-to-end benchmark of the service on loopback (issue 3, Performance):
//! sustained throughput of paper C square runs (submit, simulate, store series, summary
//! readable), p50/p99 latency of `POST /api/runs` and `GET /api/runs/{id}` under 50
//! concurrent clients, and the time to serve a 10 000-sample series as CSV (the first
//! request of a run read from the store, the first request of a run just computed, and
//! the cached answer, p50 and p99 of each).
//!
//! And a run page's zoom (issue 29 item 7, `zoom`): the one window request of every plot
//! (`columns` of the five plots with `e_j`, `from_s`/`to_s`, `max_points`) on a 1 M-sample
//! run against the same on a 10 s run (10 001 samples), alternated, both kept decoded.
//!
//! `cargo bench --bench service` (set `OMNISIM_BENCH_RUNS` to change the run count,
//! `OMNISIM_BENCH_ONLY=throughput|latency|csv|zoom` to run one part).

use std::time::{Duration, Instant};

use serde_json::{Value, json};

#[path = "support/server.rs"]
mod server;
use server::Server;

fn percentile(sorted: &[Duration], p: f64) -> Duration {
    if sorted.is_empty() {
        return Duration::ZERO;
    }
    let k = ((sorted.len() as f64 - 1.0) * p).round() as usize;
    sorted[k]
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

async fn wait_idle(client: &reqwest::Client, base: &str) {
    loop {
        let h: Value = client
            .get(format!("{base}/api/health"))
            .send()
            .await
            .unwrap()
            .json()
            .await
            .unwrap();
        if h["queue"]["queued"] == 0 && h["queue"]["running"] == 0 {
            return;
        }
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
}

/// Submits `n` paper C square runs from 8 clients (retrying on 429), waits until all are
/// done and their summaries readable.
async fn throughput(n: usize) {
    let server = Server::start(|c| c.queue_limit = 100_000);
    let base = server.base.clone();
    let client = reqwest::Client::new();
    let body = json!({"scenario": "paperC-omni-square"});
    // Warm up (page cache, allocator, connections).
    for _ in 0..20 {
        client
            .post(format!("{base}/api/runs"))
            .json(&body)
            .send()
            .await
            .unwrap();
    }
    wait_idle(&client, &base).await;

    let start = Instant::now();
    let clients = 8;
    let mut tasks = Vec::new();
    for c in 0..clients {
        let client = client.clone();
        let base = base.clone();
        let body = body.clone();
        tasks.push(tokio::spawn(async move {
            let mut ids = Vec::new();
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
                        ids.push(v["id"].as_str().unwrap().to_string());
                        break;
                    }
                    tokio::time::sleep(Duration::from_millis(50)).await;
                }
            }
            ids
        }));
    }
    let mut ids = Vec::new();
    for t in tasks {
        ids.extend(t.await.unwrap());
    }
    let submitted = start.elapsed();
    wait_idle(&client, &base).await;
    let finished = start.elapsed();
    // Every summary readable (not part of the timed window).
    let mut checked = 0;
    for id in ids.iter().step_by(10) {
        let run: Value = client
            .get(format!("{base}/api/runs/{id}"))
            .send()
            .await
            .unwrap()
            .json()
            .await
            .unwrap();
        assert_eq!(run["status"], "done");
        assert!(run["summary"]["total"]["energy_j"].is_number());
        checked += 1;
    }
    let compute: Vec<f64> = {
        let page: Value = client
            .get(format!("{base}/api/runs?limit=500"))
            .send()
            .await
            .unwrap()
            .json()
            .await
            .unwrap();
        page["items"]
            .as_array()
            .unwrap()
            .iter()
            .filter_map(|r| r["compute_ms"].as_f64())
            .collect()
    };
    let mean_compute = compute.iter().sum::<f64>() / compute.len().max(1) as f64;
    println!(
        "throughput: {n} paper C square runs (10 001 samples each) submitted in {:.2} s, all done in {:.2} s: {:.0} runs/s \
         (simulate + encode per run {:.2} ms mean; {checked} summaries checked)",
        submitted.as_secs_f64(),
        finished.as_secs_f64(),
        n as f64 / finished.as_secs_f64(),
        mean_compute
    );
}

/// 50 clients, each: POST a run, GET it, repeat (every `pace`, or at once when `None`:
/// a closed loop that saturates the machine); workers simulate meanwhile.
async fn latency(rounds: usize, pace: Option<Duration>, workers: Option<usize>) {
    let server = Server::start(|c| {
        c.queue_limit = 100_000;
        c.workers = workers;
    });
    let base = server.base.clone();
    let body = json!({"scenario": "paperC-omni-square"});
    let mut tasks = Vec::new();
    let start = Instant::now();
    for c in 0..50u32 {
        let base = base.clone();
        let body = body.clone();
        tasks.push(tokio::spawn(async move {
            let client = reqwest::Client::new();
            // Paced clients start out of phase, as independent clients would, instead of
            // all firing in the same millisecond every period.
            if let Some(p) = pace {
                tokio::time::sleep(p * c / 50).await;
            }
            let (mut post, mut get) = (Vec::new(), Vec::new());
            let mut tick = pace.map(|p| {
                let mut i = tokio::time::interval(p);
                i.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
                i
            });
            for _ in 0..rounds {
                if let Some(tick) = tick.as_mut() {
                    tick.tick().await;
                }
                let t = Instant::now();
                let r = client
                    .post(format!("{base}/api/runs"))
                    .json(&body)
                    .send()
                    .await
                    .unwrap();
                assert_eq!(r.status().as_u16(), 202);
                let v: Value = r.json().await.unwrap();
                post.push(t.elapsed());
                let id = v["id"].as_str().unwrap().to_string();
                let t = Instant::now();
                let r = client
                    .get(format!("{base}/api/runs/{id}"))
                    .send()
                    .await
                    .unwrap();
                assert_eq!(r.status().as_u16(), 200);
                let _ = r.bytes().await.unwrap();
                get.push(t.elapsed());
            }
            (post, get)
        }));
    }
    let (mut post, mut get) = (Vec::new(), Vec::new());
    for t in tasks {
        let (p, g) = t.await.unwrap();
        post.extend(p);
        get.extend(g);
    }
    let elapsed = start.elapsed();
    post.sort();
    get.sort();
    let mode = match pace {
        Some(p) => format!("each every {:.0} ms", ms(p)),
        None => "closed loop, no pause".to_string(),
    };
    let background = match workers {
        Some(0) => "with no workers (the API alone)".to_string(),
        _ => "while 2 workers simulate".to_string(),
    };
    println!(
        "latency, 50 clients ({mode}), {} POST + {} GET in {:.2} s {background}:\n  POST /api/runs      p50 {:.2} ms  p99 {:.2} ms  max {:.2} ms\n  GET /api/runs/{{id}}  p50 {:.2} ms  p99 {:.2} ms  max {:.2} ms",
        post.len(),
        get.len(),
        elapsed.as_secs_f64(),
        ms(percentile(&post, 0.5)),
        ms(percentile(&post, 0.99)),
        ms(percentile(&post, 1.0)),
        ms(percentile(&get, 0.5)),
        ms(percentile(&get, 0.99)),
        ms(percentile(&get, 1.0)),
    );
    drop(server);
}

async fn get_bytes(client: &reqwest::Client, url: &str) -> (Duration, usize) {
    let t = Instant::now();
    let response = client.get(url).send().await.unwrap();
    assert_eq!(response.status().as_u16(), 200);
    let body = response.bytes().await.unwrap();
    (t.elapsed(), body.len())
}

fn summary(times: &mut [Duration]) -> String {
    times.sort();
    format!(
        "p50 {:.2} ms  p99 {:.2} ms  min {:.2} ms  max {:.2} ms ({} requests)",
        ms(percentile(times, 0.5)),
        ms(percentile(times, 0.99)),
        ms(percentile(times, 0.0)),
        ms(percentile(times, 1.0)),
        times.len()
    )
}

/// Submits `n` paper C square runs and waits until the server is idle; their ids.
async fn submit_square_runs(client: &reqwest::Client, base: &str, n: usize) -> Vec<String> {
    let mut ids = Vec::new();
    for _ in 0..n {
        let v: Value = client
            .post(format!("{base}/api/runs"))
            .json(&json!({"scenario": "paperC-mecanum-square"}))
            .send()
            .await
            .unwrap()
            .json()
            .await
            .unwrap();
        ids.push(v["id"].as_str().unwrap().to_string());
    }
    wait_idle(client, base).await;
    ids
}

/// Time to serve a 10 001-sample, 17-column series as CSV (then JSON), idle server:
/// - the first request of each of `fresh` runs read from the store (decode, then format:
///   nothing in memory; `evict` newer runs pushed them out of the recent-series memory),
/// - the first request of each of `fresh` runs just computed (their series still in memory:
///   format only),
/// - `repeats` requests of one run (the cached answer),
/// - and, as the floor of a request on this machine, `GET /api/health`.
async fn csv(fresh: usize, evict: usize, repeats: usize) {
    let server = Server::start(|c| c.queue_limit = 10_000);
    let base = server.base.clone();
    let client = reqwest::Client::new();
    let stored = submit_square_runs(&client, &base, fresh.max(1)).await;
    let recent = submit_square_runs(&client, &base, evict + fresh.max(1)).await;
    let recent = &recent[evict..];
    let url = |id: &str, format: &str| format!("{base}/api/runs/{id}/series?format={format}");
    let mut health = Vec::new();
    for _ in 0..repeats {
        health.push(get_bytes(&client, &format!("{base}/api/health")).await.0);
    }
    let mut from_store = Vec::new();
    let mut bytes = 0;
    for id in &stored {
        let (t, n) = get_bytes(&client, &url(id, "csv")).await;
        from_store.push(t);
        bytes = n;
    }
    let mut from_memory = Vec::new();
    for id in recent {
        from_memory.push(get_bytes(&client, &url(id, "csv")).await.0);
    }
    let mut cached = Vec::new();
    for _ in 0..repeats {
        cached.push(get_bytes(&client, &url(&stored[0], "csv")).await.0);
    }
    let lines = client
        .get(url(&stored[0], "csv"))
        .send()
        .await
        .unwrap()
        .text()
        .await
        .unwrap()
        .lines()
        .count();
    println!(
        "series CSV: {} samples, {:.1} MB, request to last byte:\n  first request, series read from the store  {}\n  first request, run just computed           {}\n  cached answer                              {}\n  baseline, GET /api/health                  {}",
        lines - 1,
        bytes as f64 / 1e6,
        summary(&mut from_store),
        summary(&mut from_memory),
        summary(&mut cached),
        summary(&mut health),
    );
    let mut first_json = Vec::new();
    for id in recent {
        first_json.push(get_bytes(&client, &url(id, "json")).await.0);
    }
    let mut cached_json = Vec::new();
    for _ in 0..repeats / 4 {
        cached_json.push(get_bytes(&client, &url(&stored[0], "json")).await.0);
    }
    println!(
        "series JSON:\n  first request, run just computed           {}\n  cached answer                              {}",
        summary(&mut first_json),
        summary(&mut cached_json),
    );
}

/// A run page's zoom window (the plots' one request, `web/pages/run.js`: every column of
/// the five plots and `e_j`) on a 1 M-sample run and on a 10 s run, request to last byte,
/// `rounds` of each alternated (so that load on the machine falls on both alike), after
/// one whole answer and one window each (the series decoded and kept, as on a page that
/// has drawn). Windows are "Zoom in" of the whole 10 s and pans of it, never the same
/// twice in a row (window answers are not cached anyway).
/// (`long_hz` is the long run's sample rate: 100 kHz, 1 000 001 samples, in the bench.)
async fn zoom(rounds: usize, long_hz: u32) {
    let server = Server::start(|c| c.queue_limit = 100);
    let base = server.base.clone();
    let client = reqwest::Client::new();
    let mut ids = Vec::new();
    for body in [
        json!({"scenario": "paperC-omni-square"}),
        json!({"scenario": "paperC-omni-square", "sample_hz": long_hz}),
    ] {
        let v: Value = client
            .post(format!("{base}/api/runs"))
            .json(&body)
            .send()
            .await
            .unwrap()
            .json()
            .await
            .unwrap();
        ids.push(v["id"].as_str().unwrap().to_string());
    }
    wait_idle(&client, &base).await;
    let columns = "t_s,i1,i2,i3,i4,p_w,w1,w2,w3,w4,tau1,tau2,tau3,tau4,e_j";
    let window = |id: &str, k: usize| {
        let from = 2.5 + 0.01 * (k % 7) as f64;
        format!(
            "{base}/api/runs/{id}/series?format=json&max_points=2000&columns={columns}&from_s={from:.6}&to_s={:.6}",
            from + 5.0
        )
    };
    let mut samples = Vec::new();
    for id in &ids {
        get_bytes(
            &client,
            &format!("{base}/api/runs/{id}/series?max_points=2000"),
        )
        .await;
        get_bytes(&client, &window(id, 99)).await;
        let run: Value = client
            .get(format!("{base}/api/runs/{id}"))
            .send()
            .await
            .unwrap()
            .json()
            .await
            .unwrap();
        samples.push(run["result"]["samples"].as_u64().unwrap_or(0));
    }
    let (mut short, mut long) = (Vec::new(), Vec::new());
    let mut bytes = (0, 0);
    for k in 0..rounds {
        let (t, n) = get_bytes(&client, &window(&ids[0], k)).await;
        short.push(t);
        bytes.0 = n;
        let (t, n) = get_bytes(&client, &window(&ids[1], k)).await;
        long.push(t);
        bytes.1 = n;
    }
    let (mut s, mut l) = (short.clone(), long.clone());
    s.sort();
    l.sort();
    let ratio = ms(percentile(&l, 0.5)) / ms(percentile(&s, 0.5));
    println!(
        "zoom: a run page's window request (15 columns with e_j, 5 s of 10 s, max_points 2000), request to last byte:\n  {} samples ({} kB) {}\n  {} samples ({} kB) {}\n  ratio of the medians {ratio:.2}x (target <= 2x)",
        samples[1],
        bytes.1 / 1000,
        summary(&mut long),
        samples[0],
        bytes.0 / 1000,
        summary(&mut short),
    );
}

fn main() {
    // Test runners list tests first (nextest: `--list --format terse`): there are none.
    if std::env::args().any(|a| a == "--list") {
        return;
    }
    // `cargo test --benches` runs bench binaries with `--bench` absent: keep it quick.
    let quick = !std::env::args().any(|a| a == "--bench");
    let runs: usize = std::env::var("OMNISIM_BENCH_RUNS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(if quick { 20 } else { 2000 });
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .unwrap();
    // `OMNISIM_BENCH_ONLY=csv` (or `throughput`, `latency`) runs one part.
    let only = std::env::var("OMNISIM_BENCH_ONLY").unwrap_or_default();
    let part = |name: &str| only.is_empty() || only == name;
    runtime.block_on(async {
        if part("throughput") {
            throughput(runs).await;
        }
        if part("latency") {
            let rounds = if quick { 1 } else { 40 };
            latency(rounds, Some(Duration::from_millis(100)), None).await;
            latency(rounds, None, None).await;
            latency(rounds, Some(Duration::from_millis(100)), Some(0)).await;
        }
        if part("csv") {
            // 60 newer runs (82 MB) push the first ones out of the 64 MB of recent series.
            let (fresh, evict, repeats) = if quick { (2, 2, 4) } else { (40, 60, 400) };
            csv(fresh, evict, repeats).await;
        }
        if part("zoom") {
            // The smoke test's long run is a tenth (the debug build simulates slowly).
            let (rounds, long_hz) = if quick { (2, 10_000) } else { (41, 100_000) };
            zoom(rounds, long_hz).await;
        }
    });
}
