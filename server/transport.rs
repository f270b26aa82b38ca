//! The connection below hyper (issue 16 item 7: every error body follows API.md).
//!
//! hyper answers a request it cannot parse itself, before any of our code runs: bytes
//! that are not HTTP/1.1 (a TLS hello on the plain port, a bad header line) get a 400, a
//! request target over its fixed 64 KiB a 414, a header section over
//! [`crate::security::TRANSPORT_MAX_HEADER_BYTES`] a 431, each with an empty body and
//! then the connection is closed. It has no hook for that answer, so [`ApiErrorIo`] sits
//! between hyper and the socket and replaces exactly those answers with the same status,
//! an API.md error body and the security headers every other answer carries.
//!
//! How an automatic answer is told from ours: hyper writes it as one buffer,
//! `HTTP/1.1 <400|414|431> <reason>` with the three headers `connection: close`,
//! `content-length: 0` and `date` and nothing else. Every answer of the router carries at
//! least the security headers (`security::headers`), so none of them has that shape; a
//! buffer of any other shape passes through untouched.
//!
//! Also what holds slow and numerous clients in bounds (issue 30 item 5), used by the
//! accept loop in `startup.rs`: [`Connections`] counts the open connections per client
//! address and in all, and past either cap gives a connection one of a few reserved
//! slots that answer `GET /api/health` only; [`PacedBody`] cuts a request body that
//! falls behind its minimum rate, and the loop answers that request 408.

use std::future::Future;
use std::io;
use std::pin::Pin;
use std::task::{Context, Poll, ready};

use serde_json::json;
use tokio::io::{AsyncRead, AsyncWrite, ReadBuf};

/// A socket whose writes pass through, except hyper's empty parse-error answers, which
/// are replaced by an API.md error answer (see the module doc).
pub struct ApiErrorIo<T> {
    inner: T,
    /// A replacement answer not yet fully written, and how much of it was.
    pending: Option<(Vec<u8>, usize)>,
}

impl<T> ApiErrorIo<T> {
    pub fn new(inner: T) -> Self {
        ApiErrorIo {
            inner,
            pending: None,
        }
    }
}

impl<T: AsyncWrite + Unpin> ApiErrorIo<T> {
    /// Writes what is left of a replacement answer.
    fn poll_pending(&mut self, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        while let Some((answer, written)) = &mut self.pending {
            let n = ready!(Pin::new(&mut self.inner).poll_write(cx, &answer[*written..]))?;
            if n == 0 {
                return Poll::Ready(Err(io::ErrorKind::WriteZero.into()));
            }
            *written += n;
            if *written == answer.len() {
                self.pending = None;
            }
        }
        Poll::Ready(Ok(()))
    }
}

impl<T: AsyncRead + Unpin> AsyncRead for ApiErrorIo<T> {
    fn poll_read(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &mut ReadBuf<'_>,
    ) -> Poll<io::Result<()>> {
        Pin::new(&mut self.inner).poll_read(cx, buf)
    }
}

impl<T: AsyncWrite + Unpin> AsyncWrite for ApiErrorIo<T> {
    fn poll_write(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &[u8],
    ) -> Poll<io::Result<usize>> {
        ready!(self.poll_pending(cx))?;
        if let Some(answer) = replacement_for(buf) {
            // The whole of hyper's buffer counts as written; the replacement follows in
            // this and the next calls (hyper flushes, then shuts the socket down).
            self.pending = Some((answer, 0));
            ready!(self.poll_pending(cx))?;
            return Poll::Ready(Ok(buf.len()));
        }
        Pin::new(&mut self.inner).poll_write(cx, buf)
    }

    fn poll_write_vectored(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        bufs: &[io::IoSlice<'_>],
    ) -> Poll<io::Result<usize>> {
        ready!(self.poll_pending(cx))?;
        let mut filled = bufs.iter().filter(|b| !b.is_empty());
        if let (Some(only), None) = (filled.next(), filled.next())
            && let Some(answer) = replacement_for(only)
        {
            let len = only.len();
            self.pending = Some((answer, 0));
            ready!(self.poll_pending(cx))?;
            return Poll::Ready(Ok(len));
        }
        Pin::new(&mut self.inner).poll_write_vectored(cx, bufs)
    }

    fn is_write_vectored(&self) -> bool {
        self.inner.is_write_vectored()
    }

    fn poll_flush(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        ready!(self.poll_pending(cx))?;
        Pin::new(&mut self.inner).poll_flush(cx)
    }

    fn poll_shutdown(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        ready!(self.poll_pending(cx))?;
        Pin::new(&mut self.inner).poll_shutdown(cx)
    }
}

/// The API.md answer replacing `buf` when `buf` is one of hyper's automatic parse-error
/// answers, else `None`.
pub fn replacement_for(buf: &[u8]) -> Option<Vec<u8>> {
    // hyper's answer is about 110 bytes: anything longer, or not a 4xx, is not one of
    // them, whatever it holds (the cheap test every write of a large answer takes).
    if buf.len() > 256 || !buf.starts_with(b"HTTP/1.1 4") {
        return None;
    }
    let text = std::str::from_utf8(buf).ok()?;
    let head = text.strip_suffix("\r\n\r\n")?;
    let mut lines = head.split("\r\n");
    let status_line = lines.next()?;
    let rest = status_line.strip_prefix("HTTP/1.1 ")?;
    let (code, reason) = rest.split_once(' ')?;
    let (mut close, mut empty, mut date) = (false, false, None);
    for line in lines {
        let (name, value) = line.split_once(": ")?;
        match name {
            "connection" if value == "close" && !close => close = true,
            "content-length" if value == "0" && !empty => empty = true,
            "date" if date.is_none() => date = Some(value),
            _ => return None,
        }
    }
    let date = date?;
    if !(close && empty) {
        return None;
    }
    let body = match code {
        "400" => json!({ "error": {
            "code": "malformed_request",
            "message": "the request is not HTTP/1.1: its request line or a header line cannot be parsed",
            "details": {},
        }}),
        "414" => json!({ "error": {
            "code": "uri_too_long",
            "message": format!(
                "the request target is over 64 KiB; at most {} bytes are accepted",
                crate::security::MAX_URI_BYTES
            ),
            "details": { "limit": crate::security::MAX_URI_BYTES },
        }}),
        "431" => json!({ "error": {
            "code": "headers_too_large",
            "message": format!(
                "the request's header section is over {} bytes; at most {} fields of {} bytes are accepted",
                crate::security::TRANSPORT_MAX_HEADER_BYTES,
                crate::security::MAX_HEADERS,
                crate::security::MAX_HEADER_BYTES
            ),
            "details": {
                "limit_fields": crate::security::MAX_HEADERS,
                "limit_bytes": crate::security::MAX_HEADER_BYTES,
            },
        }}),
        _ => return None,
    };
    let body = body.to_string();
    let mut answer = format!("HTTP/1.1 {code} {reason}\r\nconnection: close\r\n");
    answer.push_str("content-type: application/json\r\n");
    answer.push_str(&format!("content-length: {}\r\n", body.len()));
    for (name, value) in crate::security::header_values(true) {
        answer.push_str(&format!("{name}: {value}\r\n"));
    }
    answer.push_str(&format!("date: {date}\r\n\r\n"));
    answer.push_str(&body);
    Some(answer.into_bytes())
}

/// How many connections the accept loop serves (issue 30 item 5): at most `max_total`
/// at once, at most `per_ip` of them from one client address (0: no such cap), and
/// `reserved` more beyond either cap that answer `GET /api/health` and refuse anything
/// else, so that health still answers when the ordinary connections are all taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ConnectionLimits {
    pub max_total: usize,
    pub per_ip: usize,
    pub reserved: usize,
}

/// Connections beyond the caps that may still ask for `/api/health`.
pub const RESERVED_CONNECTIONS: usize = 32;
/// How long a reserved connection may take to send its request's headers: it serves one
/// request and is closed, so a slow one gives its slot back soon.
pub const RESERVED_HEADER_TIMEOUT: std::time::Duration = std::time::Duration::from_secs(2);

impl ConnectionLimits {
    /// The caps from `--max-connections` (default: from the file-descriptor limit, see
    /// [`default_max_connections`]) and `--max-connections-per-ip`.
    pub fn from_config(sec: &crate::config::SecurityConfig, fd_limit: Option<u64>) -> Self {
        ConnectionLimits {
            max_total: sec
                .max_connections
                .unwrap_or_else(|| default_max_connections(fd_limit))
                .max(1),
            per_ip: sec.max_connections_per_ip,
            reserved: RESERVED_CONNECTIONS,
        }
    }
}

/// The connections a process may hold open with `fd_limit` file descriptors: what is
/// left after the reserve for health and a margin (an eighth, at least 64) for the
/// store's files, spooled uploads and the listener. No limit known: 16 384.
pub fn default_max_connections(fd_limit: Option<u64>) -> usize {
    let Some(limit) = fd_limit else {
        return 16_384;
    };
    let limit = usize::try_from(limit).unwrap_or(usize::MAX).min(1 << 20);
    let margin = (limit / 8).max(64);
    limit
        .saturating_sub(margin)
        .saturating_sub(RESERVED_CONNECTIONS)
        .clamp(1, 16_384)
}

/// Raises the soft limit on open files to the hard one (a default soft limit of 1 024
/// let 1 100 idle connections use them all up: `accept` failed with EMFILE and health
/// went unanswered); returns the limit now in force (`None`: unlimited or unknown).
pub fn raise_fd_limit() -> Option<u64> {
    #[cfg(target_os = "linux")]
    {
        use rustix::process::{Resource, Rlimit, getrlimit, setrlimit};
        let now = getrlimit(Resource::Nofile);
        if now.current != now.maximum {
            let raised = Rlimit {
                current: now.maximum,
                maximum: now.maximum,
            };
            if let Err(e) = setrlimit(Resource::Nofile, raised) {
                tracing::debug!("the open-file limit stays at {:?}: {e}", now.current);
            }
        }
        getrlimit(Resource::Nofile).current
    }
    #[cfg(not(target_os = "linux"))]
    {
        None
    }
}

/// Why a connection got a reserved slot instead of an ordinary one.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OverCap {
    /// Its address already holds `limit` connections (429 `too_many_connections`).
    PerIp { limit: usize },
    /// The server holds `limit` connections (503 `too_many_connections`).
    Total { limit: usize },
}

impl OverCap {
    /// The answer to any request but health on a reserved connection; it closes.
    pub fn response(self) -> axum::response::Response {
        use axum::http::StatusCode;
        let (status, message, details) = match self {
            OverCap::PerIp { limit } => (
                StatusCode::TOO_MANY_REQUESTS,
                format!(
                    "this client address already has {limit} connections open to the \
                     server (--max-connections-per-ip); close some or retry later"
                ),
                json!({ "scope": "client", "limit": limit }),
            ),
            OverCap::Total { limit } => (
                StatusCode::SERVICE_UNAVAILABLE,
                format!("the server has {limit} connections open (--max-connections); retry later"),
                json!({ "scope": "server", "limit": limit }),
            ),
        };
        let mut response =
            axum::response::IntoResponse::into_response(crate::error::ApiError::WithStatus {
                status,
                code: "too_many_connections".into(),
                message,
                details,
            });
        finish_transport_answer(&mut response, 1);
        response
    }
}

/// The security headers, `Connection: close` and (when given) `Retry-After` on an answer
/// made below the router.
fn finish_transport_answer(response: &mut axum::response::Response, retry_after_s: u64) {
    use axum::http::{HeaderValue, header};
    let headers = response.headers_mut();
    for (name, value) in crate::security::header_values(true) {
        headers.insert(name, HeaderValue::from_static(value));
    }
    headers.insert(header::CONNECTION, HeaderValue::from_static("close"));
    if retry_after_s > 0 {
        headers.insert(header::RETRY_AFTER, HeaderValue::from(retry_after_s));
    }
}

/// The open connections, per client address (one table per accept loop).
#[derive(Debug)]
pub struct Connections {
    limits: ConnectionLimits,
    open: std::sync::Mutex<Open>,
}

#[derive(Debug, Default)]
struct Open {
    total: usize,
    reserved: usize,
    per_ip: std::collections::HashMap<std::net::IpAddr, usize>,
}

/// What the accept loop does with a new connection.
#[derive(Debug)]
pub enum Admission {
    /// An ordinary connection; its slot is given back when dropped.
    Served(Slot),
    /// Over a cap: one request, health only (see [`OverCap::response`]).
    Reserved(Slot, OverCap),
    /// Over a cap with the reserve taken too: closed at once.
    Refused(OverCap),
}

/// A connection's place in [`Connections`], given back on drop.
#[derive(Debug)]
pub struct Slot {
    table: std::sync::Arc<Connections>,
    ip: std::net::IpAddr,
    reserved: bool,
}

impl Connections {
    pub fn new(limits: ConnectionLimits) -> std::sync::Arc<Connections> {
        std::sync::Arc::new(Connections {
            limits,
            open: std::sync::Mutex::default(),
        })
    }

    fn open(&self) -> std::sync::MutexGuard<'_, Open> {
        self.open.lock().unwrap_or_else(|e| e.into_inner())
    }

    pub fn admit(self: &std::sync::Arc<Self>, ip: std::net::IpAddr) -> Admission {
        let ip = crate::security::client_key(ip);
        let limits = self.limits;
        let mut open = self.open();
        let from_ip = open.per_ip.get(&ip).copied().unwrap_or(0);
        let over = if limits.per_ip > 0 && from_ip >= limits.per_ip {
            Some(OverCap::PerIp {
                limit: limits.per_ip,
            })
        } else if open.total >= limits.max_total {
            Some(OverCap::Total {
                limit: limits.max_total,
            })
        } else {
            None
        };
        let slot = |reserved| Slot {
            table: self.clone(),
            ip,
            reserved,
        };
        match over {
            None => {
                open.total += 1;
                *open.per_ip.entry(ip).or_insert(0) += 1;
                Admission::Served(slot(false))
            }
            Some(over) if open.reserved < limits.reserved => {
                open.reserved += 1;
                Admission::Reserved(slot(true), over)
            }
            Some(over) => Admission::Refused(over),
        }
    }

    /// Ordinary and reserved connections open now.
    pub fn counts(&self) -> (usize, usize) {
        let open = self.open();
        (open.total, open.reserved)
    }
}

impl Drop for Slot {
    fn drop(&mut self) {
        let mut open = self.table.open();
        if self.reserved {
            open.reserved -= 1;
            return;
        }
        open.total -= 1;
        if let Some(n) = open.per_ip.get_mut(&self.ip) {
            *n -= 1;
            if *n == 0 {
                open.per_ip.remove(&self.ip);
            }
        }
    }
}

/// The pace a request body must keep (issue 30 item 5): once its first `grace` has
/// passed, at least `min_rate` bytes a second on average since the handler began to
/// read it. A body that falls behind is cut: the request is answered 408 `body_too_slow`
/// and the connection closed. `min_rate` 0: no minimum.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyPace {
    pub grace: std::time::Duration,
    pub min_rate: u64,
}

impl BodyPace {
    pub fn from_config(sec: &crate::config::SecurityConfig) -> BodyPace {
        BodyPace {
            grace: std::time::Duration::from_secs_f64(sec.body_grace_s.clamp(0.001, 1e9)),
            min_rate: sec.min_body_rate,
        }
    }

    /// When a body that began at `start` and brought `received` bytes so far is late.
    fn deadline(&self, start: tokio::time::Instant, received: u64) -> tokio::time::Instant {
        let earned = received as f64 / self.min_rate.max(1) as f64;
        start + self.grace + std::time::Duration::from_secs_f64(earned.min(1e9))
    }
}

/// The error a cut body gives its reader.
#[derive(Debug, thiserror::Error)]
#[error("the request body arrived slower than the server's minimum rate")]
pub struct BodyTooSlow;

/// A request body held to a [`BodyPace`]; `cut` is set when it falls behind, so that
/// the connection's service answers 408 whatever the handler made of the error.
pub struct PacedBody<B> {
    inner: B,
    pace: BodyPace,
    started: Option<tokio::time::Instant>,
    received: u64,
    timer: Pin<Box<tokio::time::Sleep>>,
    cut: std::sync::Arc<std::sync::atomic::AtomicBool>,
}

impl<B> PacedBody<B> {
    pub fn new(
        inner: B,
        pace: BodyPace,
        cut: std::sync::Arc<std::sync::atomic::AtomicBool>,
    ) -> Self {
        PacedBody {
            inner,
            pace,
            started: None,
            received: 0,
            timer: Box::pin(tokio::time::sleep(pace.grace)),
            cut,
        }
    }
}

impl<B> http_body::Body for PacedBody<B>
where
    B: http_body::Body<Data = bytes::Bytes> + Unpin,
    B::Error: Into<axum::BoxError>,
{
    type Data = bytes::Bytes;
    type Error = axum::BoxError;

    fn poll_frame(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
    ) -> Poll<Option<Result<http_body::Frame<bytes::Bytes>, Self::Error>>> {
        let this = &mut *self;
        let started = *this.started.get_or_insert_with(tokio::time::Instant::now);
        match Pin::new(&mut this.inner).poll_frame(cx) {
            Poll::Ready(Some(Ok(frame))) => {
                if let Some(data) = frame.data_ref() {
                    this.received += data.len() as u64;
                }
                Poll::Ready(Some(Ok(frame)))
            }
            Poll::Ready(Some(Err(e))) => Poll::Ready(Some(Err(e.into()))),
            Poll::Ready(None) => Poll::Ready(None),
            Poll::Pending if this.pace.min_rate == 0 => Poll::Pending,
            Poll::Pending => {
                let deadline = this.pace.deadline(started, this.received);
                if this.timer.deadline() != deadline {
                    this.timer.as_mut().reset(deadline);
                }
                ready!(this.timer.as_mut().poll(cx));
                this.cut.store(true, std::sync::atomic::Ordering::Relaxed);
                Poll::Ready(Some(Err(Box::new(BodyTooSlow))))
            }
        }
    }

    fn is_end_stream(&self) -> bool {
        self.inner.is_end_stream()
    }

    fn size_hint(&self) -> http_body::SizeHint {
        self.inner.size_hint()
    }
}

/// The answer to a request whose body was cut (see [`PacedBody`]); the connection closes.
pub fn body_too_slow(pace: BodyPace) -> axum::response::Response {
    let mut response =
        axum::response::IntoResponse::into_response(crate::error::ApiError::WithStatus {
            status: axum::http::StatusCode::REQUEST_TIMEOUT,
            code: "body_too_slow".into(),
            message: format!(
                "the request body arrived slower than {} bytes/s after its first {} s \
                 (--min-body-rate, --body-grace-s); the connection is closed",
                pace.min_rate,
                pace.grace.as_secs_f64()
            ),
            details: json!({
                "min_bytes_per_s": pace.min_rate,
                "grace_s": pace.grace.as_secs_f64(),
            }),
        });
    finish_transport_answer(&mut response, 0);
    response
}

/// A canned 503 written (if the socket takes it at once) to a connection refused with
/// the reserve taken too, before it is closed.
pub fn refused_answer(over: OverCap) -> Vec<u8> {
    let (status, scope) = match over {
        OverCap::PerIp { .. } => ("429 Too Many Requests", "client"),
        OverCap::Total { .. } => ("503 Service Unavailable", "server"),
    };
    let body = json!({ "error": {
        "code": "too_many_connections",
        "message": "too many connections are open; retry later",
        "details": { "scope": scope },
    }})
    .to_string();
    let mut answer = format!("HTTP/1.1 {status}\r\nconnection: close\r\nretry-after: 1\r\n");
    answer.push_str("content-type: application/json\r\n");
    answer.push_str(&format!("content-length: {}\r\n", body.len()));
    for (name, value) in crate::security::header_values(true) {
        answer.push_str(&format!("{name}: {value}\r\n"));
    }
    answer.push_str("\r\n");
    answer.push_str(&body);
    answer.into_bytes()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::security::client_key;

    const HYPER_400: &str = "HTTP/1.1 400 Bad Request\r\nconnection: close\r\ncontent-length: 0\r\ndate: Wed, 16 Dec 2026 19:34:56 GMT\r\n\r\n";

    fn split(answer: &[u8]) -> (String, serde_json::Value) {
        let text = String::from_utf8(answer.to_vec()).unwrap();
        let (head, body) = text.split_once("\r\n\r\n").unwrap();
        (head.to_string(), serde_json::from_str(body).unwrap())
    }

    #[test]
    fn hyper_s_empty_answers_get_the_same_status_and_an_error_body() {
        for (status, code) in [
            ("400 Bad Request", "malformed_request"),
            ("414 URI Too Long", "uri_too_long"),
            ("431 Request Header Fields Too Large", "headers_too_large"),
        ] {
            let hyper = HYPER_400.replace("400 Bad Request", status);
            let answer = replacement_for(hyper.as_bytes()).expect("replaced");
            let (head, body) = split(&answer);
            assert!(
                head.starts_with(&format!("HTTP/1.1 {status}\r\n")),
                "{head}"
            );
            assert!(head.contains("content-type: application/json"), "{head}");
            assert!(head.contains("x-content-type-options: nosniff"), "{head}");
            assert!(
                head.contains("date: Wed, 16 Dec 2026 19:34:56 GMT"),
                "{head}"
            );
            let length: usize = head
                .lines()
                .find_map(|l| l.strip_prefix("content-length: "))
                .unwrap()
                .parse()
                .unwrap();
            assert_eq!(length, body.to_string().len());
            assert_eq!(body["error"]["code"], code);
            assert!(body["error"]["message"].as_str().unwrap().len() > 10);
        }
    }

    #[test]
    fn any_other_buffer_passes_through() {
        let others = [
            // One of our own answers: it carries more headers.
            "HTTP/1.1 400 Bad Request\r\nconnection: close\r\ncontent-length: 0\r\nx-content-type-options: nosniff\r\ndate: Wed, 16 Dec 2026 19:34:56 GMT\r\n\r\n".to_string(),
            // A body follows the head.
            format!("{HYPER_400}{{}}"),
            // Another status.
            HYPER_400.replace("400 Bad Request", "200 OK"),
            HYPER_400.replace("400 Bad Request", "500 Internal Server Error"),
            // Not closing, or not empty.
            HYPER_400.replace("connection: close", "connection: keep-alive"),
            HYPER_400.replace("content-length: 0", "content-length: 2"),
            // Longer than any answer of hyper's.
            HYPER_400.replace("date: ", &format!("date: {}", "x".repeat(300))),
            // Only part of the head.
            HYPER_400[..30].to_string(),
            String::new(),
        ];
        for other in others {
            assert_eq!(replacement_for(other.as_bytes()), None, "{other:?}");
        }
        assert_eq!(replacement_for(&[0xff, 0xfe, b'\r', b'\n']), None);
    }

    #[test]
    fn connections_past_a_cap_get_the_reserve_then_are_refused_and_slots_come_back() {
        let table = Connections::new(ConnectionLimits {
            max_total: 3,
            per_ip: 2,
            reserved: 1,
        });
        let a: std::net::IpAddr = [10, 0, 0, 1].into();
        let b: std::net::IpAddr = [10, 0, 0, 2].into();
        let a1 = table.admit(a);
        let a2 = table.admit(a);
        assert!(matches!(a1, Admission::Served(_)) && matches!(a2, Admission::Served(_)));
        // A third from `a`: over its cap, into the reserve; a fourth: refused.
        let a3 = table.admit(a);
        assert!(matches!(
            a3,
            Admission::Reserved(_, OverCap::PerIp { limit: 2 })
        ));
        assert!(matches!(
            table.admit(a),
            Admission::Refused(OverCap::PerIp { .. })
        ));
        // Another address still gets an ordinary slot, until the server-wide cap.
        let b1 = table.admit(b);
        assert!(matches!(b1, Admission::Served(_)));
        assert_eq!(table.counts(), (3, 1));
        drop(a3);
        assert!(matches!(
            table.admit(b),
            Admission::Reserved(_, OverCap::Total { limit: 3 })
        ));
        // A closed connection gives its slot back.
        drop(a1);
        assert_eq!(table.counts(), (2, 0));
        assert!(matches!(table.admit(a), Admission::Served(_)));
    }

    #[test]
    fn ipv6_clients_share_the_cap_of_their_64_and_ipv4_keeps_its_address() {
        let ip = |s: &str| s.parse::<std::net::IpAddr>().unwrap();
        // Every address of one /64 counts as one client, another /64 as another.
        assert_eq!(client_key(ip("2001:db8:1:2:aaaa::1")), ip("2001:db8:1:2::"));
        assert_eq!(
            client_key(ip("2001:db8:1:2:ffff:ffff:ffff:ffff")),
            ip("2001:db8:1:2::")
        );
        assert_eq!(client_key(ip("2001:db8:1:3::1")), ip("2001:db8:1:3::"));
        // IPv4, and IPv4 mapped into IPv6 (a dual-stack socket), by the full address.
        assert_eq!(client_key(ip("10.0.0.1")), ip("10.0.0.1"));
        assert_eq!(client_key(ip("::ffff:10.0.0.1")), ip("10.0.0.1"));
        assert_ne!(
            client_key(ip("::ffff:10.0.0.2")),
            client_key(ip("10.0.0.1"))
        );
        let table = Connections::new(ConnectionLimits {
            max_total: 10,
            per_ip: 2,
            reserved: 0,
        });
        let a = table.admit(ip("2001:db8:1:2::1"));
        let b = table.admit(ip("2001:db8:1:2::2"));
        assert!(matches!(a, Admission::Served(_)) && matches!(b, Admission::Served(_)));
        // A third address of the same /64 is over the cap; one of another /64 is not.
        assert!(matches!(
            table.admit(ip("2001:db8:1:2:dead:beef::3")),
            Admission::Refused(OverCap::PerIp { limit: 2 })
        ));
        assert!(matches!(
            table.admit(ip("2001:db8:1:3::1")),
            Admission::Served(_)
        ));
        // A mapped IPv4 client and the same plain IPv4 client share one count.
        let c = table.admit(ip("::ffff:192.0.2.7"));
        let d = table.admit(ip("192.0.2.7"));
        assert!(matches!(c, Admission::Served(_)) && matches!(d, Admission::Served(_)));
        assert!(matches!(
            table.admit(ip("192.0.2.7")),
            Admission::Refused(OverCap::PerIp { .. })
        ));
        drop(a);
        assert!(matches!(
            table.admit(ip("2001:db8:1:2::99")),
            Admission::Served(_)
        ));
    }

    #[test]
    fn a_body_is_late_once_it_falls_behind_its_grace_and_rate() {
        let pace = BodyPace {
            grace: std::time::Duration::from_secs(10),
            min_rate: 1000,
        };
        let start = tokio::time::Instant::now();
        assert_eq!(
            pace.deadline(start, 0),
            start + std::time::Duration::from_secs(10)
        );
        // 5 000 bytes buy 5 s more.
        assert_eq!(
            pace.deadline(start, 5_000),
            start + std::time::Duration::from_secs(15)
        );
    }

    #[test]
    fn the_default_connection_cap_leaves_room_for_files_and_the_reserve() {
        assert_eq!(default_max_connections(Some(1024)), 1024 - 128 - 32);
        assert_eq!(default_max_connections(Some(512)), 512 - 64 - 32);
        assert_eq!(default_max_connections(Some(50)), 1);
        assert_eq!(default_max_connections(None), 16_384);
        assert_eq!(default_max_connections(Some(1 << 40)), 16_384);
    }
}
