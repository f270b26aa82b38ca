//! Issue 30, bounded by the request, measured from outside on the real binary: slow
//! clients (item 5) cannot starve the server, and no small request makes the process
//! grow past a stated memory bound (item 1).

#[path = "support/binary.rs"]
mod binary;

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
