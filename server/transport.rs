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

#[cfg(test)]
mod tests {
    use super::*;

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
}
