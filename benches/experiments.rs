//! Measured logs (issue 4, Performance):
//! 1. upload and store a 1 000 000-row log (time + 4 currents) through the real server
//!    on loopback, end to end (request sent → 201 received); the server runs as its own
//!    process (`omnisim serve`) so that its peak RSS (`VmHWM`) is the server's alone.
//!    Targets: ≤ 1.5 s and a peak ≤ 5 × the file size.
//! 2. a validation over 1 000 000 samples at 1 kHz with the lag searched over ±0.5 s,
//!    calling `validate` directly, beside one pass of `interpolate` over the same data as
//!    a baseline. Target: ≤ 200 ms.
//!
//! 3. upload a 100 MB ROS 1 bag (issue 25): 4 motor currents at 1 kHz mapped by
//!    `columns`, and a `sensor_msgs/Imu` topic (~2.7 kHz) nobody selected that fills the
//!    rest, in uncompressed 1 MB chunks; its time and the server's peak RSS against a
//!    CSV upload of the same four series on a fresh server of its own.
//!
//! `cargo bench --bench experiments` (`OMNISIM_BENCH_ROWS` changes the row count,
//! `OMNISIM_BENCH_BAG_MB` the bag's size, `OMNISIM_BENCH_ONLY=upload|validation|bag`
//! runs one part).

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

    /// CPU time the server process has used so far, all its threads (user + system,
    /// `/proc/PID/stat`): what the machine's other load does not inflate.
    fn cpu(&self) -> Duration {
        process_cpu(self.process.child.id())
    }
}

/// utime + stime of a process (`/proc/PID/stat` fields 14 and 15, in clock ticks of
/// 1/100 s); zero where that file does not exist.
fn process_cpu(pid: u32) -> Duration {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap_or_default();
    // The command name (field 2) is in parentheses and may hold spaces: count from ')'.
    let rest = stat.rsplit_once(')').map_or("", |(_, r)| r);
    let fields: Vec<u64> = rest
        .split_whitespace()
        .map(|f| f.parse().unwrap_or(0))
        .collect();
    // After ')': field 3 is index 0, so utime (14) is index 11 and stime (15) index 12.
    let ticks = fields.get(11).copied().unwrap_or(0) + fields.get(12).copied().unwrap_or(0);
    Duration::from_millis(ticks * 10)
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
    let cpu0 = server.cpu();
    let (first, experiment_id) = runtime.block_on(upload_id(&client, &server.base, &file));
    let peak_after_first = server.peak_rss();
    let mut times = vec![first];
    let mut cpu = vec![server.cpu().saturating_sub(cpu0)];
    for _ in 0..2 {
        let before = server.cpu();
        times.push(runtime.block_on(upload(&client, &server.base, &file)));
        cpu.push(server.cpu().saturating_sub(before));
    }
    let peak = server.peak_rss();
    let run_id = runtime.block_on(finished_run(&client, &server.base));
    let mut route_cpu = Vec::new();
    let route: Vec<Duration> = (0..5)
        .map(|_| {
            let before = server.cpu();
            let t = runtime.block_on(validate_route(
                &client,
                &server.base,
                &run_id,
                &experiment_id,
            ));
            route_cpu.push(server.cpu().saturating_sub(before));
            t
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
        "  server CPU time per upload (all its threads, user + system, what other load does \
         not inflate): median {:.0} ms, min {:.0} ms",
        ms(median(cpu.clone())),
        ms(*cpu.iter().min().unwrap())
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
        "  POST /api/validations of a 10 s paper C run against this log (load and decode {rows} rows, validate the overlap): median {:.0} ms, min {:.0} ms over 5; server CPU time median {:.0} ms",
        ms(median(route.clone())),
        ms(*route.iter().min().unwrap()),
        ms(median(route_cpu))
    );
}

// ---------------------------------------------------------------------------------------
// A ROS 1 bag (wiki.ros.org/Bags/Format/2.0) written here: records of `name=value` header
// fields and data; connections and messages in uncompressed chunks; no index (the
// reader reads front to back).

fn bag_field(out: &mut Vec<u8>, name: &str, value: &[u8]) {
    out.extend(((name.len() + 1 + value.len()) as u32).to_le_bytes());
    out.extend(name.as_bytes());
    out.push(b'=');
    out.extend(value);
}

fn bag_record(out: &mut Vec<u8>, fields: &[(&str, &[u8])], data: &[u8]) {
    let mut header = Vec::new();
    for (n, v) in fields {
        bag_field(&mut header, n, v);
    }
    out.extend((header.len() as u32).to_le_bytes());
    out.extend(header);
    out.extend((data.len() as u32).to_le_bytes());
    out.extend(data);
}

const IMU_DEF: &str = "std_msgs/Header header\ngeometry_msgs/Quaternion orientation\n\
    float64[9] orientation_covariance\ngeometry_msgs/Vector3 angular_velocity\n\
    float64[9] angular_velocity_covariance\ngeometry_msgs/Vector3 linear_acceleration\n\
    float64[9] linear_acceleration_covariance\n\
    ================================================================================\n\
    MSG: std_msgs/Header\nuint32 seq\ntime stamp\nstring frame_id\n\
    ================================================================================\n\
    MSG: geometry_msgs/Quaternion\nfloat64 x\nfloat64 y\nfloat64 z\nfloat64 w\n\
    ================================================================================\n\
    MSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n";

const CURRENTS_DEF: &str = "float64 m1\nfloat64 m2\nfloat64 m3\nfloat64 m4\n";

/// A bag of about `bytes` bytes whose `/motor_currents` holds the same four series as
/// `make_log(rows)` (1 kHz, 4 decimals) and whose `/imu` at 2.5 kHz fills the rest.
fn make_bag(rows: usize, bytes: usize) -> Vec<u8> {
    let mut out = b"#ROSBAG V2.0\n".to_vec();
    let mut header = Vec::new();
    bag_record(
        &mut header,
        &[
            ("op", &[3]),
            ("index_pos", &0u64.to_le_bytes()),
            ("conn_count", &2u32.to_le_bytes()),
            ("chunk_count", &0u32.to_le_bytes()),
        ],
        &[],
    );
    let pad = 4096usize.saturating_sub(header.len());
    header.clear();
    bag_record(
        &mut header,
        &[
            ("op", &[3]),
            ("index_pos", &0u64.to_le_bytes()),
            ("conn_count", &2u32.to_le_bytes()),
            ("chunk_count", &0u32.to_le_bytes()),
        ],
        &vec![b' '; pad],
    );
    out.extend(header);
    let connection = |chunk: &mut Vec<u8>, id: u32, topic: &str, ty: &str, def: &str| {
        let mut data = Vec::new();
        bag_field(&mut data, "topic", topic.as_bytes());
        bag_field(&mut data, "type", ty.as_bytes());
        bag_field(&mut data, "md5sum", b"*");
        bag_field(&mut data, "message_definition", def.as_bytes());
        bag_record(
            chunk,
            &[
                ("op", &[7]),
                ("conn", &id.to_le_bytes()),
                ("topic", topic.as_bytes()),
            ],
            &data,
        );
    };
    let time = |ns: u64| {
        let mut t = ((ns / 1_000_000_000) as u32).to_le_bytes().to_vec();
        t.extend(((ns % 1_000_000_000) as u32).to_le_bytes());
        t
    };
    let flush = |out: &mut Vec<u8>, chunk: &mut Vec<u8>| {
        bag_record(
            out,
            &[
                ("op", &[5]),
                ("compression", b"none"),
                ("size", &(chunk.len() as u32).to_le_bytes()),
            ],
            chunk,
        );
        chunk.clear();
    };
    let t0 = 1_700_000_000_000_000_000u64;
    let mut chunk = Vec::with_capacity(1 << 20);
    connection(
        &mut chunk,
        0,
        "/motor_currents",
        "lab_msgs/Currents",
        CURRENTS_DEF,
    );
    connection(&mut chunk, 1, "/imu", "sensor_msgs/Imu", IMU_DEF);
    // The Imu's share: what the currents leave of `bytes`, spread over their duration.
    let imu_size = IMU_RECORD_BYTES;
    let currents_size = rows * (32 + 46);
    let imu_count = bytes.saturating_sub(currents_size) / imu_size;
    let per_row = imu_count as f64 / rows.max(1) as f64;
    let imu_dt_ns = 1e6 / per_row.max(1e-9);
    let mut imu_sent = 0usize;
    let mut seq = 0u32;
    for k in 0..rows {
        let ns = t0 + k as u64 * 1_000_000;
        let mut data = Vec::with_capacity(32);
        for m in 1..=4 {
            let v = (current_a(k as f64 * 1e-3, m) * 1e4).round() / 1e4;
            data.extend(v.to_le_bytes());
        }
        bag_record(
            &mut chunk,
            &[
                ("op", &[2]),
                ("conn", &0u32.to_le_bytes()),
                ("time", &time(ns)),
            ],
            &data,
        );
        while (imu_sent as f64) < per_row * (k + 1) as f64 {
            let ins = t0 + (imu_sent as f64 * imu_dt_ns) as u64;
            let mut data = Vec::with_capacity(imu_size);
            data.extend(seq.to_le_bytes());
            data.extend(time(ins));
            data.extend(3u32.to_le_bytes());
            data.extend(b"imu");
            for i in 0..37 {
                data.extend(((seq as f64) * 1e-3 + i as f64).to_le_bytes());
            }
            bag_record(
                &mut chunk,
                &[
                    ("op", &[2]),
                    ("conn", &1u32.to_le_bytes()),
                    ("time", &time(ins)),
                ],
                &data,
            );
            imu_sent += 1;
            seq = seq.wrapping_add(1);
        }
        if chunk.len() >= 1 << 20 {
            flush(&mut out, &mut chunk);
        }
    }
    if !chunk.is_empty() {
        flush(&mut out, &mut chunk);
    }
    out
}

/// The Imu's rate in [`make_bag`]'s bag of `rows` current samples and `bytes` bytes.
fn imu_hz(rows: usize, bytes: usize) -> f64 {
    let imu_count = bytes.saturating_sub(rows * (32 + 46)) / IMU_RECORD_BYTES;
    imu_count as f64 / (rows as f64 * 1e-3)
}

/// One Imu message record: its header (seq, stamp, "imu"), 37 float64 and the record's
/// own header fields and lengths.
const IMU_RECORD_BYTES: usize = 4 + 8 + 4 + 3 + 8 * 37 + 46;

/// Uploads a bag with `columns` in the query: the time to the 201 and the answer.
async fn upload_bag(
    client: &reqwest::Client,
    base: &str,
    file: &[u8],
) -> (Duration, serde_json::Value) {
    let columns = r#"{"M1":"/motor_currents/m1","M2":"/motor_currents/m2","M3":"/motor_currents/m3","M4":"/motor_currents/m4"}"#;
    let query: String = form_urlencoded::byte_serialize(columns.as_bytes()).collect();
    let start = Instant::now();
    let response = client
        .post(format!("{base}/api/experiments?columns={query}"))
        .header("content-type", "application/octet-stream")
        .body(file.to_vec())
        .send()
        .await
        .unwrap();
    let status = response.status();
    let text = response.text().await.unwrap();
    let elapsed = start.elapsed();
    assert_eq!(status.as_u16(), 201, "{}", &text[..text.len().min(2000)]);
    (elapsed, serde_json::from_str(&text).unwrap())
}

/// The bag and the CSV of the same series, each on a fresh server (so each peak is its
/// own), each uploaded 3 times after a warm-up upload.
fn bench_bag_upload(rows: usize, bag_bytes: usize) {
    let csv = make_log(rows);
    let bag = make_bag(rows, bag_bytes);
    let limit = (bag.len() + (16 << 20)).to_string();
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap();
    let client = reqwest::Client::new();
    let measure = |file: &[u8], is_bag: bool| {
        let dir = tempfile::tempdir().unwrap();
        let db = format!("sqlite://{}", dir.path().join("bench.db").display());
        let process =
            ServerProcess::start_with(&db, 1, Stdio::inherit(), &["--upload-limit", &limit]);
        let pid = process.child.id();
        runtime.block_on(upload(&client, &process.base, &make_log(1000)));
        let rss_before = status_kb(pid, "VmRSS:") * 1024;
        let mut times = Vec::new();
        let mut samples = 0;
        for _ in 0..3 {
            let t = if is_bag {
                let (t, answer) = runtime.block_on(upload_bag(&client, &process.base, file));
                samples = answer["samples"].as_u64().unwrap_or(0);
                t
            } else {
                runtime.block_on(upload(&client, &process.base, file))
            };
            times.push(t);
        }
        let peak = status_kb(pid, "VmHWM:") * 1024;
        drop(process);
        (median(times), peak, rss_before, samples)
    };
    let (csv_time, csv_peak, csv_before, _) = measure(&csv, false);
    let (bag_time, bag_peak, bag_before, samples) = measure(&bag, true);
    assert_eq!(samples as usize, rows, "the bag's currents are all read");
    println!(
        "upload a ROS 1 bag of {:.1} MB (4 mapped currents at 1 kHz, {rows} samples; an unselected sensor_msgs/Imu at {:.0} Hz fills the rest), against a CSV of the same series ({:.1} MB), each on a fresh server, median of 3:",
        mb(bag.len() as u64),
        imu_hz(rows, bag.len()),
        mb(csv.len() as u64)
    );
    println!(
        "  time: bag {:.0} ms, CSV {:.0} ms ({:.2} x)",
        ms(bag_time),
        ms(csv_time),
        bag_time.as_secs_f64() / csv_time.as_secs_f64()
    );
    println!(
        "  server peak RSS: bag {:.1} MB ({:.2} x the bag; {:.1} MB over its pre-upload RSS), CSV {:.1} MB ({:.1} MB over its pre-upload RSS); bag / CSV peak {:.2} x",
        mb(bag_peak),
        bag_peak as f64 / bag.len() as f64,
        mb(bag_peak.saturating_sub(bag_before)),
        mb(csv_peak),
        mb(csv_peak.saturating_sub(csv_before)),
        bag_peak as f64 / csv_peak as f64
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
    if only.is_empty() || only == "bag" {
        let bag_mb: usize = std::env::var("OMNISIM_BENCH_BAG_MB")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(if benching { 100 } else { 2 });
        // 100 s of currents in the bag (10 s outside a benchmark run).
        bench_bag_upload(if benching { 100_000 } else { 10_000 }, bag_mb << 20);
    }
}
