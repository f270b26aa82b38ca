//! Issue 30, bounded by the request, measured from outside on the real binary: slow
//! clients (item 5) cannot starve the server, and no small request makes the process
//! grow past a stated memory bound (item 1).

use crate::binary;

use std::io::{ErrorKind, Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::process::Stdio;
use std::time::{Duration, Instant};

use binary::ServerProcess;

fn addr_of(server: &ServerProcess) -> SocketAddr {
    server
        .base
        .strip_prefix("http://")
        .unwrap()
        .parse()
        .unwrap()
}

/// How a trickling connection ended.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
enum End {
    /// The server answered with this status.
    Status(u16),
    /// The server closed (or reset) it without an answer we could read.
    Closed,
    /// Still open at the end of the test.
    Open,
}

/// A request whose body comes one byte at a time: headers promising `length` bytes,
/// then whatever [`Trickle::step`] sends.
struct Trickle {
    stream: TcpStream,
    received: Vec<u8>,
    end: End,
}

impl Trickle {
    fn open(addr: SocketAddr, path: &str, length: usize) -> Option<Trickle> {
        let mut stream = TcpStream::connect_timeout(&addr, Duration::from_secs(5)).ok()?;
        let head = format!(
            "POST {path} HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\nContent-Length: {length}\r\n\r\n{{"
        );
        let end = match stream.write_all(head.as_bytes()) {
            Ok(()) => End::Open,
            Err(_) => End::Closed,
        };
        stream.set_nonblocking(true).ok()?;
        Some(Trickle {
            stream,
            received: Vec::new(),
            end,
        })
    }

    /// Reads what the server sent; then, while the connection is open and unanswered,
    /// sends one more byte of the body.
    fn step(&mut self, send: bool) {
        if self.end != End::Open {
            return;
        }
        let mut buf = [0u8; 4096];
        loop {
            match self.stream.read(&mut buf) {
                Ok(0) => {
                    self.finish();
                    return;
                }
                Ok(n) => self.received.extend_from_slice(&buf[..n]),
                Err(e) if e.kind() == ErrorKind::WouldBlock => break,
                Err(_) => {
                    self.finish();
                    return;
                }
            }
        }
        if !self.received.is_empty() {
            // An answer (the server closes after it): no more body.
            if self.received.windows(4).any(|w| w == b"\r\n\r\n") {
                self.finish();
            }
            return;
        }
        if send && self.stream.write(b" ").is_err() {
            self.finish();
        }
    }

    fn finish(&mut self) {
        let text = String::from_utf8_lossy(&self.received);
        self.end = text
            .strip_prefix("HTTP/1.1 ")
            .and_then(|rest| rest.get(..3))
            .and_then(|code| code.parse().ok())
            .map_or(End::Closed, End::Status);
    }
}

/// `GET /api/health` from `local` (a loopback address of its own, or the trickling
/// clients' 127.0.0.1): its status and how long it took.
async fn health_from(base: &str, local: [u8; 4]) -> (Result<u16, String>, Duration) {
    let client = reqwest::Client::builder()
        .local_address(std::net::IpAddr::from(local))
        .timeout(Duration::from_secs(3))
        .build()
        .unwrap();
    let started = Instant::now();
    let status = client
        .get(format!("{base}/api/health"))
        .send()
        .await
        .map(|r| r.status().as_u16())
        .map_err(|e| e.to_string());
    (status, started.elapsed())
}

/// Open file descriptors of process `pid` (its sockets among them).
fn open_fds(pid: u32) -> usize {
    std::fs::read_dir(format!("/proc/{pid}/fd")).map_or(0, |d| d.count())
}

/// What [`trickle_and_ask_health`] saw.
struct Seen {
    /// How the trickling connections ended.
    ends: std::collections::BTreeMap<End, usize>,
    /// Every health answer (from 127.0.0.1 and from 127.0.0.2) and its time.
    health: Vec<(Result<u16, String>, Duration)>,
    /// The server's open file descriptors before, and at most during the test.
    fds_before: usize,
    fds_max: usize,
}

impl Seen {
    fn count(&self, end: End) -> usize {
        self.ends.get(&end).copied().unwrap_or(0)
    }
}

/// Opens `count` trickling bodies to `path`, then sends a byte of each every 100 ms for
/// `for_s` seconds; meanwhile health is asked from 127.0.0.1 and 127.0.0.2 every 300 ms
/// and the server's open file descriptors are counted every 20 ms.
async fn trickle_and_ask_health(server: &ServerProcess, count: usize, for_s: f64) -> Seen {
    let addr = addr_of(server);
    let pid = server.pid();
    let fds_before = open_fds(pid);
    let done = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let sampler = {
        let done = done.clone();
        std::thread::spawn(move || {
            let mut most = 0;
            while !done.load(std::sync::atomic::Ordering::Relaxed) {
                most = most.max(open_fds(pid));
                std::thread::sleep(Duration::from_millis(20));
            }
            most
        })
    };
    let trickler = std::thread::spawn(move || {
        let opened = Instant::now();
        let mut open: Vec<Trickle> = (0..count)
            .map_while(|_| Trickle::open(addr, "/api/runs", 100_000))
            .collect();
        assert_eq!(
            open.len(),
            count,
            "every connection is accepted by the kernel"
        );
        eprintln!("{count} connections opened in {:?}", opened.elapsed());
        let started = Instant::now();
        while started.elapsed().as_secs_f64() < for_s {
            for t in open.iter_mut() {
                t.step(true);
            }
            std::thread::sleep(Duration::from_millis(100));
        }
        // The last answers, without sending more.
        for t in open.iter_mut() {
            t.step(false);
        }
        let mut ends = std::collections::BTreeMap::new();
        for t in &open {
            *ends.entry(t.end.clone()).or_insert(0) += 1;
        }
        ends
    });
    // Health from the same address as the trickling clients, and from another, until
    // the trickling ends.
    let mut health = Vec::new();
    while !trickler.is_finished() {
        tokio::time::sleep(Duration::from_millis(300)).await;
        health.push(health_from(&server.base, [127, 0, 0, 1]).await);
        health.push(health_from(&server.base, [127, 0, 0, 2]).await);
    }
    let ends = trickler.join().unwrap();
    done.store(true, std::sync::atomic::Ordering::Relaxed);
    let fds_max = sampler.join().unwrap();
    eprintln!("ends {ends:?}; server fds {fds_before} before, at most {fds_max}");
    Seen {
        ends,
        health,
        fds_before,
        fds_max,
    }
}

fn assert_health_answered(health: &[(Result<u16, String>, Duration)]) {
    assert!(health.len() >= 8, "{health:?}");
    for (status, took) in health {
        assert_eq!(status.as_ref(), Ok(&200), "health: {health:?}");
        assert!(
            *took < Duration::from_secs(2),
            "health took {took:?}: {health:?}"
        );
    }
}

/// 1 100 trickling bodies against a process of 512 file descriptors (the issue's attack:
/// before, `accept` failed with EMFILE and every health check timed out). Now 256 of
/// them (the per-address cap) are read and cut with 408 once they fall behind the
/// minimum rate, the others are refused with 429 or closed, and health answers
/// throughout, to the same address as to another.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn trickling_bodies_are_cut_and_health_answers_throughout() {
    let server = ServerProcess::start_limited(
        "sqlite::memory:",
        1,
        Stdio::null(),
        &["--body-grace-s", "1", "--min-body-rate", "1024"],
        512,
    );
    let seen = trickle_and_ask_health(&server, 1_100, 3.0).await;
    assert_health_answered(&seen.health);
    let ends = &seen.ends;
    assert_eq!(
        seen.count(End::Open),
        0,
        "every trickling body is cut: {ends:?}"
    );
    // Never more than the per-address cap and the reserve open (and a few of the
    // store's files); before, all 1 100 and then EMFILE.
    assert!(
        seen.fds_max <= seen.fds_before + 256 + 32 + 8,
        "{} file descriptors open at most, {} before",
        seen.fds_max,
        seen.fds_before
    );
    // At least the first 256 read are cut with 408 (a few may see the close first);
    // later ones take the slots the cut ones leave.
    assert!(seen.count(End::Status(408)) >= 230, "408s: {ends:?}");
    assert!(seen.count(End::Status(429)) > 0, "429s: {ends:?}");
    for end in ends.keys() {
        assert!(
            matches!(end, End::Status(408 | 429) | End::Closed),
            "no other answer: {ends:?}"
        );
    }
    // The server still serves an ordinary request afterwards.
    let (status, _) = health_from(&server.base, [127, 0, 0, 1]).await;
    assert_eq!(status, Ok(200));
}

/// Without a per-address cap, the server-wide `--max-connections` holds: 300 trickling
/// bodies against a cap of 100, the 100 cut with 408, the rest refused with 503 (or
/// closed), and health answered throughout from the reserve.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_server_wide_cap_holds_and_health_is_answered_from_the_reserve() {
    let server = ServerProcess::start_with(
        "sqlite::memory:",
        1,
        Stdio::null(),
        &[
            "--body-grace-s",
            "1",
            "--max-connections-per-ip",
            "0",
            "--max-connections",
            "100",
        ],
    );
    let seen = trickle_and_ask_health(&server, 300, 3.0).await;
    assert_health_answered(&seen.health);
    let ends = &seen.ends;
    assert_eq!(seen.count(End::Open), 0, "{ends:?}");
    assert!(
        seen.fds_max <= seen.fds_before + 100 + 32 + 8,
        "{} file descriptors open at most, {} before",
        seen.fds_max,
        seen.fds_before
    );
    assert!(seen.count(End::Status(408)) >= 90, "408s: {ends:?}");
    assert!(seen.count(End::Status(503)) > 0, "{ends:?}");
    for end in ends.keys() {
        assert!(
            matches!(end, End::Status(408 | 503) | End::Closed),
            "no other answer: {ends:?}"
        );
    }
}

/// The minimum is a rate, not a deadline: a body sent at 4 KiB/s for 3 s (past the 1 s
/// grace, above the 1 KiB/s minimum) is read whole and the run accepted.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_slow_body_above_the_minimum_rate_is_read_whole() {
    let server = ServerProcess::start_with(
        "sqlite::memory:",
        1,
        Stdio::null(),
        &["--body-grace-s", "1", "--min-body-rate", "1024"],
    );
    let addr = addr_of(&server);
    let status = tokio::task::spawn_blocking(move || {
        let json = br#"{"scenario": "paperC-omni-square", "sample_hz": 20"#;
        let padding = 12 * 1024 - json.len() - 1;
        let mut body = json.to_vec();
        body.extend(std::iter::repeat_n(b' ', padding));
        body.push(b'}');
        let mut stream = TcpStream::connect(addr).unwrap();
        let head = format!(
            "POST /api/runs HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n",
            body.len()
        );
        stream.write_all(head.as_bytes()).unwrap();
        for piece in body.chunks(410) {
            stream.write_all(piece).unwrap();
            std::thread::sleep(Duration::from_millis(100));
        }
        let mut answer = String::new();
        stream.read_to_string(&mut answer).unwrap();
        answer
    })
    .await
    .unwrap();
    assert!(status.starts_with("HTTP/1.1 202"), "{status}");
}

/// `VmHWM` (peak resident set) and `VmRSS` of process `pid`, bytes.
fn memory_of(pid: u32) -> (u64, u64) {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap();
    let field = |name: &str| {
        status
            .lines()
            .find_map(|l| l.strip_prefix(name))
            .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<u64>().ok())
            .map_or(0, |kb| kb * 1024)
    };
    (field("VmHWM:"), field("VmRSS:"))
}

/// A CSV log of four motor currents, about `bytes` long.
fn csv_log(bytes: usize) -> Vec<u8> {
    let mut csv = String::from("time,i1,i2,i3,i4\n");
    let mut k = 0usize;
    while csv.len() < bytes {
        let i = |m: usize| 0.5 + ((k * 7 + m * 3) % 11) as f64 * 0.1;
        csv.push_str(&format!(
            "{:.3},{:.4},{:.4},{:.4},{:.4}\n",
            k as f64 * 0.01,
            i(0),
            i(1),
            i(2),
            i(3)
        ));
        k += 1;
    }
    csv.into_bytes()
}

/// A calibration of `cases` copies of paper C's omni case at `sample_hz`.
fn many_case_calibration(cases: usize, sample_hz: f64) -> serde_json::Value {
    let case = serde_json::json!({"robot": "paperC-omni-square", "sample_hz": sample_hz,
        "measured": {"mean_abs_current_a": [0.58, 0.50, 0.48, 0.60], "uncertainty_a": 0.0108}});
    serde_json::json!({
        "friction": "contact",
        "objective": "means",
        "cases": vec![case; cases],
        "parameters": [
            {"path": "friction.mu_roller", "min": 0.0, "max": 0.3, "start": 0.04},
            {"path": "motor.kt_nm_per_a", "min": 0.2, "max": 1.5}
        ],
    })
}

/// The budget of the memory test, and the bound its process stays under.
const BUDGET_MB: u64 = 192;
const RSS_BOUND: u64 = 512 << 20;

/// Issue 30 item 1, from outside: with `--memory-budget-mb 192`, the issue's hostile
/// requests of at most 2 MiB each, all at once (12 parallel 2 MiB uploads, a one-line
/// `1,` CSV, 4 runs of ~156 MiB of estimated series each on 2 workers, 3 calibrations of 32
/// cases), never take the server's peak resident set (`VmHWM`) past 512 MiB; they wait
/// for room or get 503 `memory_busy` with `Retry-After`, and cancelling the
/// calibrations gives their memory back within a second.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn hostile_small_requests_keep_the_process_under_its_memory_bound() {
    let dir = tempfile::tempdir().unwrap();
    let db = format!("sqlite://{}", dir.path().join("m.db").display());
    let budget = BUDGET_MB.to_string();
    let server =
        ServerProcess::start_with(&db, 2, Stdio::inherit(), &["--memory-budget-mb", &budget]);
    let pid = server.pid();
    let base = server.base.clone();
    let client = reqwest::Client::new();
    let (hwm_before, _) = memory_of(pid);
    let log = csv_log(2 << 20);
    let uploads = (0..12).map(|_| {
        let (client, base, log) = (client.clone(), base.clone(), log.clone());
        async move {
            let r = client
                .post(format!("{base}/api/experiments?name=log"))
                .header("content-type", "text/csv")
                .body(log)
                .send()
                .await
                .unwrap();
            let status = r.status().as_u16();
            let retry = r.headers().contains_key("retry-after");
            (status, retry, r.text().await.unwrap())
        }
    });
    let one_line = {
        let (client, base) = (client.clone(), base.clone());
        async move {
            client
                .post(format!("{base}/api/experiments?name=oneline"))
                .header("content-type", "text/csv")
                .body("1,".repeat(1 << 20))
                .send()
                .await
                .unwrap()
                .status()
                .as_u16()
        }
    };
    let post_json = |path: &'static str, body: serde_json::Value| {
        let (client, base) = (client.clone(), base.clone());
        async move {
            let r = client
                .post(format!("{base}{path}"))
                .json(&body)
                .send()
                .await
                .unwrap();
            let status = r.status().as_u16();
            let v: serde_json::Value = r.json().await.unwrap();
            (status, v)
        }
    };
    let run = serde_json::json!({"scenario": "paperC-omni-square", "sample_hz": 60000});
    let runs = (0..4).map(|_| post_json("/api/runs", run.clone()));
    let calibrations =
        (0..3).map(|_| post_json("/api/calibrations", many_case_calibration(32, 1000.0)));
    let (uploads, one_line, runs, calibrations) = tokio::join!(
        futures_util::future::join_all(uploads),
        one_line,
        futures_util::future::join_all(runs),
        futures_util::future::join_all(calibrations),
    );
    eprintln!(
        "uploads {:?}",
        uploads.iter().map(|u| u.0).collect::<Vec<_>>()
    );
    eprintln!("calibrations {calibrations:?}");
    for (status, retry, text) in &uploads {
        assert!(
            *status == 201 || (*status == 503 && *retry && text.contains("memory_busy")),
            "{status} {text}"
        );
    }
    assert!(
        uploads.iter().any(|u| u.0 == 201),
        "some uploads are stored"
    );
    assert_eq!(one_line, 422);
    for (status, v) in &runs {
        assert_eq!(*status, 202, "{v}");
    }
    // The runs wait for room in the queue and all end done.
    let started = Instant::now();
    let health = || {
        let (client, base) = (client.clone(), base.clone());
        async move {
            client
                .get(format!("{base}/api/health"))
                .send()
                .await
                .unwrap()
                .json::<serde_json::Value>()
                .await
                .unwrap()
        }
    };
    for (_, v) in &runs {
        let id = v["id"].as_str().unwrap();
        loop {
            let h = health().await;
            let used = h["memory"]["used_bytes"].as_u64().unwrap();
            assert!(used <= BUDGET_MB << 20, "{h}");
            let r: serde_json::Value = client
                .get(format!("{base}/api/runs/{id}"))
                .send()
                .await
                .unwrap()
                .json()
                .await
                .unwrap();
            if r["status"] == "done" {
                break;
            }
            assert!(
                matches!(r["status"].as_str(), Some("queued" | "running")),
                "{r}"
            );
            assert!(started.elapsed() < Duration::from_secs(300), "{r}");
            tokio::time::sleep(Duration::from_millis(200)).await;
        }
    }
    for (status, v) in &calibrations {
        assert!(
            *status == 202 || *status == 503 || *status == 429,
            "{status} {v}"
        );
    }
    // Those accepted, and one more posted now that the runs are done, are cancelled once
    // running: their memory comes back within a second.
    let (status, v) = post_json("/api/calibrations", many_case_calibration(32, 1000.0)).await;
    assert_eq!(status, 202, "{v}");
    let mut accepted: Vec<String> = calibrations
        .iter()
        .filter(|(status, _)| *status == 202)
        .map(|(_, v)| v["id"].as_str().unwrap().to_string())
        .collect();
    accepted.push(v["id"].as_str().unwrap().to_string());
    let last = accepted.last().unwrap().clone();
    loop {
        let c: serde_json::Value = client
            .get(format!("{base}/api/calibrations/{last}"))
            .send()
            .await
            .unwrap()
            .json()
            .await
            .unwrap();
        if c["status"] == "running" {
            break;
        }
        assert_eq!(c["status"], "queued", "{c}");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    let held = health().await["memory"]["used_bytes"].as_u64().unwrap();
    assert!(held > 0, "a running calibration holds memory");
    tokio::time::sleep(Duration::from_millis(500)).await;
    for id in &accepted {
        let r = client
            .post(format!("{base}/api/calibrations/{id}/cancel"))
            .send()
            .await
            .unwrap();
        // One of the first may have finished meanwhile (409); the last runs.
        let finished = r.status() == 409 && *id != last;
        assert!(r.status().is_success() || finished, "{:?}", r.status());
    }
    let cancelled = Instant::now();
    loop {
        let h = health().await;
        if h["memory"]["used_bytes"] == 0 {
            break;
        }
        assert!(
            cancelled.elapsed() < Duration::from_secs(1),
            "memory still held 1 s after the cancels: {h}"
        );
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    eprintln!(
        "{} MiB given back {:?} after the cancels",
        held >> 20,
        cancelled.elapsed()
    );
    let (hwm, rss) = memory_of(pid);
    eprintln!(
        "VmHWM {} MiB (before {} MiB), VmRSS {} MiB, budget {BUDGET_MB} MiB",
        hwm >> 20,
        hwm_before >> 20,
        rss >> 20
    );
    assert!(hwm <= RSS_BOUND, "peak RSS {} MiB", hwm >> 20);
}

/// Issue 30 item 1 for long jobs, from outside: a voltage sweep charges the shared budget
/// (`--memory-budget-mb 64`) before it allocates, so it waits (`running`, progress 0)
/// while a stalled upload holds the room, runs once that is gone, and shows its charge
/// in `/api/health`; a mode plan or an energy plan whose one run would need more than the
/// whole budget is a 422 `over_memory_budget` at POST, not a job.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn long_jobs_charge_the_shared_memory_budget() {
    let dir = tempfile::tempdir().unwrap();
    let db = format!("sqlite://{}", dir.path().join("l.db").display());
    let server = ServerProcess::start_with(
        &db,
        2,
        Stdio::inherit(),
        &["--memory-budget-mb", "64", "--body-grace-s", "600"],
    );
    let base = server.base.clone();
    let client = reqwest::Client::new();
    let get = |path: String| {
        let (client, base) = (client.clone(), base.clone());
        async move {
            client
                .get(format!("{base}{path}"))
                .send()
                .await
                .unwrap()
                .json::<serde_json::Value>()
                .await
                .unwrap()
        }
    };
    let post = |path: &'static str, body: serde_json::Value| {
        let (client, base) = (client.clone(), base.clone());
        async move {
            let r = client
                .post(format!("{base}{path}"))
                .json(&body)
                .send()
                .await
                .unwrap();
            (
                r.status().as_u16(),
                r.json::<serde_json::Value>().await.unwrap(),
            )
        }
    };
    let used = || async {
        get("/api/health".into()).await["memory"]["used_bytes"]
            .as_u64()
            .unwrap()
    };

    // One run of either would need more than the whole 64 MiB (10 s at 50 kHz: 500 000
    // samples of 17 or 21 columns, twice): refused before it is queued.
    let plan = serde_json::json!({"scenario": "paperB-mecanum-square-omni", "precision": 0.5,
        "maneuverability": 0.5, "sample_hz": 50000.0});
    let (status, v) = post("/api/mode-plans?wait=false", plan).await;
    assert_eq!(
        (status, v["error"]["code"].as_str()),
        (422, Some("over_memory_budget")),
        "{v}"
    );
    assert_eq!(v["error"]["details"]["path"], "sample_hz", "{v}");
    assert!(
        v["error"]["details"]["estimated_bytes"].as_u64().unwrap() > 64 << 20,
        "{v}"
    );
    let energy =
        serde_json::json!({"scenario": "paperB-mecanum-square-omni", "sample_hz": 50000.0});
    let (status, v) = post("/api/plans/energy?wait=false", energy).await;
    assert_eq!(
        (status, v["error"]["code"].as_str()),
        (422, Some("over_memory_budget")),
        "{v}"
    );

    // An upload that promises 7.6 MB and stalls (within a long body grace) holds 8× its
    // Content-Length, ~61 MB of the 64 MiB, until its client goes away.
    let mut upload = TcpStream::connect(addr_of(&server)).unwrap();
    let head = "POST /api/experiments?name=hold HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: text/csv\r\nContent-Length: 7600000\r\n\r\ntime,i1\n";
    upload.write_all(head.as_bytes()).unwrap();
    let mut held = 0;
    for _ in 0..50 {
        held = used().await;
        if held > 0 {
            break;
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
    }

    assert!(held > 40 << 20, "the upload holds 8× its length: {held}");
    // A sweep of one motion at 5 kHz (~7.6 MB of series, charged 5/4 of it) does not fit
    // beside it: it waits, running at progress 0, and is not done while the room is held
    // (unbudgeted, it was done within 3 s).
    let sweep = serde_json::json!({"scenarios": ["paperA-mecanum-forward"], "voltages_v": [12.0],
        "sample_hz": 5000.0});
    let (status, v) = post("/api/voltage-sweeps?wait=false", sweep).await;
    assert_eq!(status, 202, "{v}");
    let sweep_id = v["id"].as_str().unwrap().to_string();
    let started = Instant::now();
    while started.elapsed() < Duration::from_secs(8) {
        let s = get(format!("/api/voltage-sweeps/{sweep_id}")).await;
        assert!(
            matches!(s["status"].as_str(), Some("queued" | "running")) && s["progress"] == 0.0,
            "the sweep waits for memory while the upload holds it: {s}"
        );
        tokio::time::sleep(Duration::from_millis(250)).await;
    }
    assert!(used().await <= 64 << 20);
    // The upload's client goes away: its charge comes back and the sweep runs.
    drop(upload);
    // Then it runs, its charge visible in the health answer, and ends done.
    let mut most = 0u64;
    loop {
        let s = get(format!("/api/voltage-sweeps/{sweep_id}")).await;
        if s["motions"].is_array() {
            break;
        }
        assert!(
            matches!(s["status"].as_str(), Some("queued" | "running")),
            "{s}"
        );
        most = most.max(used().await);
        assert!(started.elapsed() < Duration::from_secs(180), "{s}");
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    assert!(
        most >= 8 << 20,
        "the running sweep's charge shows in /api/health: {most}"
    );
    assert_eq!(used().await, 0, "and goes back when it is done");
}
