//! What every answer carries and every request passes before a handler (issue 16):
//! security headers, the `Host` check (DNS rebinding), the `Origin` check on writes
//! (cross-site uploads), access tokens, the per-client write rate and the storage quota.

use axum::extract::Request;
use axum::http::{HeaderMap, HeaderValue, header};
use axum::middleware::Next;
use axum::response::Response;

/// The dashboard's pages: scripts, styles and images from this origin only (no inline
/// script anywhere in `web/`), never framed.
const DASHBOARD_CSP: &str = "default-src 'self'; script-src 'self'; style-src 'self'; \
     img-src 'self' data: blob:; connect-src 'self'; font-src 'self'; object-src 'none'; \
     base-uri 'none'; form-action 'self'; frame-ancestors 'none'";

/// API answers (JSON, CSV, SVG figures): nothing runs if one is opened as a page.
const API_CSP: &str = "default-src 'none'; style-src 'unsafe-inline'; img-src 'self' data:; frame-ancestors 'none'; sandbox";

/// Longest request target (path and query) answered, bytes; a longer one is a 414 with
/// the API.md error body. hyper itself refuses targets over 64 KiB before any middleware
/// runs, with an empty body that `transport::ApiErrorIo` replaces by an error body.
pub const MAX_URI_BYTES: usize = 16 * 1024;
/// Most request header fields; more is a 431 with the error body (hyper's own, empty
/// 431 is raised to [`TRANSPORT_MAX_HEADERS`] so ours answers first).
pub const MAX_HEADERS: usize = 100;
/// Largest request header section (names and values), bytes; more is a 431 with the
/// error body.
pub const MAX_HEADER_BYTES: usize = 32 * 1024;
/// hyper's limits, above ours: beyond them hyper answers 431 itself and closes the
/// connection (`transport::ApiErrorIo` gives that answer its error body).
pub const TRANSPORT_MAX_HEADERS: usize = 1000;
pub const TRANSPORT_MAX_HEADER_BYTES: usize = 256 * 1024;

/// 414 and 431 as API.md error bodies, for request targets and header sections within
/// hyper's limits but over ours (issue 16 item 7: no empty error bodies).
pub async fn request_size(req: Request, next: Next) -> Response {
    use axum::response::IntoResponse;
    let target = req.uri().path_and_query().map_or(0, |pq| pq.as_str().len());
    if target > MAX_URI_BYTES {
        return crate::error::ApiError::WithStatus {
            status: axum::http::StatusCode::URI_TOO_LONG,
            code: "uri_too_long".into(),
            message: format!(
                "the request target is {target} bytes; at most {MAX_URI_BYTES} are accepted"
            ),
            details: serde_json::json!({ "bytes": target, "limit": MAX_URI_BYTES }),
        }
        .into_response();
    }
    let count = req.headers().len();
    let bytes: usize = req
        .headers()
        .iter()
        .map(|(name, value)| name.as_str().len() + value.len())
        .sum();
    if count > MAX_HEADERS || bytes > MAX_HEADER_BYTES {
        return crate::error::ApiError::WithStatus {
            status: axum::http::StatusCode::REQUEST_HEADER_FIELDS_TOO_LARGE,
            code: "headers_too_large".into(),
            message: format!(
                "the request has {count} header fields of {bytes} bytes; at most {MAX_HEADERS} fields of {MAX_HEADER_BYTES} bytes are accepted"
            ),
            details: serde_json::json!({
                "fields": count, "bytes": bytes,
                "limit_fields": MAX_HEADERS, "limit_bytes": MAX_HEADER_BYTES,
            }),
        }
        .into_response();
    }
    next.run(req).await
}

/// Adds the security headers to every answer, handlers' and fallbacks' alike.
pub async fn headers(req: Request, next: Next) -> Response {
    let api = is_api(req.uri().path());
    let mut response = next.run(req).await;
    set_headers(response.headers_mut(), api);
    response
}

fn set_headers(headers: &mut HeaderMap, api: bool) {
    for (name, value) in header_values(api) {
        headers.insert(name, HeaderValue::from_static(value));
    }
}

/// The security headers of an answer from the API (`api`) or of a dashboard page; also
/// written by `transport` on the answers hyper makes itself.
pub fn header_values(api: bool) -> [(header::HeaderName, &'static str); 4] {
    [
        (header::X_CONTENT_TYPE_OPTIONS, "nosniff"),
        (header::X_FRAME_OPTIONS, "DENY"),
        (header::REFERRER_POLICY, "no-referrer"),
        (
            header::CONTENT_SECURITY_POLICY,
            if api { API_CSP } else { DASHBOARD_CSP },
        ),
    ]
}

pub fn is_api(path: &str) -> bool {
    path == "/api" || path.starts_with("/api/")
}

/// A token's rights: `read` may use GET and HEAD, `write` everything.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    Read,
    Write,
}

#[derive(Clone)]
pub struct Token {
    pub name: String,
    pub role: Role,
    secret: String,
}

impl std::fmt::Debug for Token {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Token({}, {:?})", self.name, self.role)
    }
}

/// Parses `NAME:ROLE:SECRET` entries, one a line or separated by commas; `#` lines and
/// blank entries are skipped. `origin` names the source in errors.
pub fn parse_tokens(text: &str, origin: &str) -> anyhow::Result<Vec<Token>> {
    let mut tokens = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.starts_with('#') {
            continue;
        }
        for entry in line.split(',').map(str::trim).filter(|e| !e.is_empty()) {
            let at = || format!("{origin} line {}", n + 1);
            let mut parts = entry.splitn(3, ':');
            let (Some(name), Some(role), Some(secret)) = (parts.next(), parts.next(), parts.next())
            else {
                anyhow::bail!("{}: expected NAME:ROLE:SECRET", at());
            };
            if name.is_empty()
                || !name
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || "-_.@".contains(c))
            {
                anyhow::bail!(
                    "{}: a token name is letters, digits, `-`, `_`, `.` or `@`",
                    at()
                );
            }
            let role = match role {
                "read" => Role::Read,
                "write" => Role::Write,
                other => anyhow::bail!("{}: role `{other}` is neither `read` nor `write`", at()),
            };
            if secret.len() < 16 || !secret.chars().all(|c| c.is_ascii_graphic()) {
                anyhow::bail!(
                    "{}: token `{name}`'s secret must be at least 16 printable ASCII characters",
                    at()
                );
            }
            if tokens.iter().any(|t: &Token| t.secret == secret) {
                anyhow::bail!("{}: token `{name}` repeats another token's secret", at());
            }
            tokens.push(Token {
                name: name.to_string(),
                role,
                secret: secret.to_string(),
            });
        }
    }
    Ok(tokens)
}

/// Compares in time that does not depend on where the first difference is.
fn same_secret(a: &[u8], b: &[u8]) -> bool {
    let mut diff = a.len() ^ b.len();
    for (i, x) in a.iter().enumerate() {
        diff |= usize::from(x ^ b.get(i).copied().unwrap_or(!x));
    }
    diff == 0
}

/// Which names the `Host` header may carry.
#[derive(Debug, Clone)]
pub enum HostPolicy {
    Any,
    /// Lowercase host names or IP literals (IPv6 in brackets), without port.
    Names(Vec<String>),
}

impl HostPolicy {
    pub fn allows(&self, host: &str) -> bool {
        match self {
            HostPolicy::Any => true,
            HostPolicy::Names(names) => {
                let name = host_name(host);
                names.contains(&name)
            }
        }
    }
}

/// `Example.org:8080` → `example.org`, `[::1]:80` → `[::1]`, `localhost.` → `localhost`.
fn host_name(host: &str) -> String {
    let host = host.trim().to_ascii_lowercase();
    let name = if host.starts_with('[') {
        match host.find(']') {
            Some(end) => host[..=end].to_string(),
            None => host,
        }
    } else {
        match host.rsplit_once(':') {
            Some((name, port)) if port.chars().all(|c| c.is_ascii_digit()) => name.to_string(),
            _ => host,
        }
    };
    name.trim_end_matches('.').to_string()
}

const LOOPBACK_NAMES: [&str; 3] = ["localhost", "127.0.0.1", "[::1]"];

/// The checks of every request, built once from the config.
#[derive(Debug)]
pub struct Guard {
    /// Empty: no authentication (loopback, or `--insecure-no-auth`).
    tokens: Vec<Token>,
    hosts: HostPolicy,
    /// Lowercase `scheme://host[:port]`.
    origins: Vec<String>,
    limiter: Option<RateLimiter>,
    /// Wrong tokens per client address (issue 30 item 6): [`AUTH_FAILURE_BURST`] at once,
    /// then [`AUTH_FAILURES_PER_MIN`] a minute; beyond, 429 with `Retry-After`.
    auth_failures: RateLimiter,
    pub max_store_bytes: Option<u64>,
}

/// Wrong access tokens one client address may present at once before it gets 429.
pub const AUTH_FAILURE_BURST: u32 = 10;
/// Wrong access tokens a minute one client address may present after its burst (one
/// every 6 s: a 16-character secret stays out of reach).
pub const AUTH_FAILURES_PER_MIN: u32 = 10;

impl Guard {
    /// Reads the tokens and decides the policies; refuses a non-loopback address without
    /// tokens unless `--insecure-no-auth`.
    pub fn from_config(config: &crate::config::ServeConfig) -> anyhow::Result<Guard> {
        let sec = &config.security;
        let mut tokens = Vec::new();
        if let Some(path) = &sec.token_file {
            let text = std::fs::read_to_string(path)
                .map_err(|e| anyhow::anyhow!("reading the token file {}: {e}", path.display()))?;
            tokens.extend(parse_tokens(&text, &path.display().to_string())?);
        }
        if let Some(text) = &sec.tokens {
            for t in parse_tokens(text, "OMNISIM_TOKENS")? {
                if tokens.iter().any(|o| o.secret == t.secret) {
                    anyhow::bail!(
                        "OMNISIM_TOKENS: token `{}` repeats another token's secret",
                        t.name
                    );
                }
                tokens.push(t);
            }
        }
        let ip = config.addr.ip();
        if tokens.is_empty() && !ip.is_loopback() {
            if !sec.insecure_no_auth {
                anyhow::bail!(
                    "refusing to serve {} without access tokens: anyone who reaches it could \
                     read and delete everything. Give tokens (--token-file FILE or \
                     OMNISIM_TOKENS=NAME:ROLE:SECRET, role `read` or `write`), listen on \
                     127.0.0.1, or pass --insecure-no-auth if the network is trusted",
                    config.addr
                );
            }
            tracing::warn!(
                addr = %config.addr,
                "serving a non-loopback address WITHOUT access tokens (--insecure-no-auth): \
                 anyone who reaches it can read, write and delete everything"
            );
        }
        let mut names: Vec<String> = LOOPBACK_NAMES.iter().map(|s| s.to_string()).collect();
        let hosts = if sec.allowed_hosts.iter().any(|h| h.trim() == "*") {
            HostPolicy::Any
        } else if !sec.allowed_hosts.is_empty() {
            names.extend(sec.allowed_hosts.iter().map(|h| host_name(h)));
            HostPolicy::Names(names)
        } else if ip.is_unspecified() {
            tracing::warn!(
                "listening on {}: any Host header is accepted; name the server's host names \
                 with --allowed-hosts to refuse others (DNS rebinding)",
                config.addr
            );
            HostPolicy::Any
        } else {
            if !ip.is_loopback() {
                names.push(match ip {
                    std::net::IpAddr::V4(v4) => v4.to_string(),
                    std::net::IpAddr::V6(v6) => format!("[{v6}]"),
                });
            }
            HostPolicy::Names(names)
        };
        let origins = sec
            .allowed_origins
            .iter()
            .map(|o| o.trim().trim_end_matches('/').to_ascii_lowercase())
            .filter(|o| !o.is_empty())
            .collect();
        let limiter = (sec.write_rate_per_min > 0)
            .then(|| RateLimiter::new(sec.write_rate_per_min, sec.write_burst.max(1)));
        if !tokens.is_empty() {
            tracing::info!(
                tokens = tokens.len(),
                "access tokens required on /api (all but /api/health)"
            );
        }
        Ok(Guard {
            tokens,
            hosts,
            origins,
            limiter,
            auth_failures: RateLimiter::new(AUTH_FAILURES_PER_MIN, AUTH_FAILURE_BURST),
            max_store_bytes: sec.max_store_bytes,
        })
    }

    pub fn requires_tokens(&self) -> bool {
        !self.tokens.is_empty()
    }

    /// The token a request carries (`Authorization: Bearer`, else the dashboard's
    /// `omnisim_token` cookie), if it is one of ours.
    fn token_of(&self, headers: &HeaderMap) -> Option<&Token> {
        let presented = bearer(headers).or_else(|| cookie(headers, "omnisim_token"))?;
        let mut found = None;
        for t in &self.tokens {
            // Compare against every token, so the time says nothing about which matched.
            if same_secret(t.secret.as_bytes(), presented.as_bytes()) {
                found = Some(t);
            }
        }
        found
    }

    /// Whether a write from `origin` to a server reached as `host` may pass: no `Origin`
    /// (not a browser), the server's own origin, or a configured one.
    fn origin_allowed(&self, origin: &str, host: Option<&str>) -> bool {
        let origin = origin.trim().to_ascii_lowercase();
        if self.origins.contains(&origin) {
            return true;
        }
        let Some(authority) = origin
            .strip_prefix("http://")
            .or_else(|| origin.strip_prefix("https://"))
        else {
            return false; // `null` (sandboxed frames, file: pages) and other schemes
        };
        host.is_some_and(|h| h.trim().eq_ignore_ascii_case(authority))
    }
}

fn bearer(headers: &HeaderMap) -> Option<String> {
    let value = headers.get(header::AUTHORIZATION)?.to_str().ok()?.trim();
    let (scheme, token) = value.split_once(' ')?;
    scheme
        .eq_ignore_ascii_case("bearer")
        .then(|| token.trim().to_string())
}

fn cookie(headers: &HeaderMap, name: &str) -> Option<String> {
    headers
        .get_all(header::COOKIE)
        .iter()
        .filter_map(|v| v.to_str().ok())
        .flat_map(|v| v.split(';'))
        .filter_map(|pair| pair.trim().split_once('='))
        .find(|(k, _)| *k == name)
        .map(|(_, v)| {
            form_urlencoded::parse(format!("v={v}").as_bytes())
                .next()
                .map(|(_, v)| v.into_owned())
                .unwrap_or_default()
        })
}

/// Per-client token buckets: `burst` writes at once, refilled at `per_min` a minute.
#[derive(Debug)]
pub struct RateLimiter {
    per_min: u32,
    burst: u32,
    buckets: std::sync::Mutex<std::collections::HashMap<String, (f64, std::time::Instant)>>,
}

impl RateLimiter {
    pub fn new(per_min: u32, burst: u32) -> RateLimiter {
        RateLimiter {
            per_min,
            burst,
            buckets: Default::default(),
        }
    }

    /// Whether `client`'s bucket holds one, without taking it (or in how many seconds).
    pub fn peek(&self, client: &str) -> Result<(), u64> {
        let now = std::time::Instant::now();
        let rate = f64::from(self.per_min) / 60.0;
        let buckets = self
            .buckets
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        let Some((level, at)) = buckets.get(client) else {
            return Ok(());
        };
        let level = level + now.duration_since(*at).as_secs_f64() * rate;
        if level >= 1.0 {
            Ok(())
        } else {
            Err(((1.0 - level) / rate).ceil().max(1.0) as u64)
        }
    }

    /// Takes one write from `client`'s bucket, or says in how many seconds one is back.
    pub fn take(&self, client: &str) -> Result<(), u64> {
        let now = std::time::Instant::now();
        let rate = f64::from(self.per_min) / 60.0;
        let burst = f64::from(self.burst);
        let mut buckets = self
            .buckets
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        if buckets.len() > 10_000 {
            // Forget clients whose bucket has filled up again: they lose nothing.
            buckets.retain(|_, (level, at)| {
                *level + now.duration_since(*at).as_secs_f64() * rate < burst
            });
        }
        let (level, at) = buckets.entry(client.to_string()).or_insert((burst, now));
        *level = (*level + now.duration_since(*at).as_secs_f64() * rate).min(burst);
        *at = now;
        if *level >= 1.0 {
            *level -= 1.0;
            Ok(())
        } else {
            Err(((1.0 - *level) / rate).ceil().max(1.0) as u64)
        }
    }
}

fn is_write(method: &axum::http::Method) -> bool {
    !matches!(
        *method,
        axum::http::Method::GET | axum::http::Method::HEAD | axum::http::Method::OPTIONS
    )
}

/// Routes that store something new: they count against the storage quota.
pub fn stores(method: &axum::http::Method, path: &str) -> bool {
    *method == axum::http::Method::POST
        && matches!(
            path.trim_end_matches('/'),
            "/api/runs"
                | "/api/experiments"
                | "/api/validations"
                | "/api/calibrations"
                | "/api/comparisons"
                | "/api/voltage-sweeps"
                | "/api/sweeps"
                | "/api/mode-plans"
        )
}

/// What the guard middleware needs: its policy and counters, and the store (for the
/// quota). Its own state, not the whole `AppState`: security sits below the state.
#[derive(Clone)]
pub struct GuardState {
    pub guard: std::sync::Arc<Guard>,
    pub db: crate::db::Db,
}

/// The checks, in order: `Host` (every request), then for `/api`: `Origin` on writes,
/// the token (all but `/api/health`), the write rate, the storage quota.
pub async fn guard(
    axum::extract::State(state): axum::extract::State<GuardState>,
    req: Request,
    next: Next,
) -> Response {
    let peer = req
        .extensions()
        .get::<axum::extract::ConnectInfo<std::net::SocketAddr>>()
        .map(|c| c.0);
    // The body is not `Sync`: check the parts, not the request.
    let (parts, body) = req.into_parts();
    match check(&state.guard, &state.db, &parts, peer).await {
        Ok(()) => next.run(Request::from_parts(parts, body)).await,
        Err(e) => axum::response::IntoResponse::into_response(e),
    }
}

async fn check(
    guard: &Guard,
    db: &crate::db::Db,
    req: &axum::http::request::Parts,
    peer: Option<std::net::SocketAddr>,
) -> Result<(), crate::error::ApiError> {
    use crate::error::ApiError;
    use serde_json::json;
    let headers = &req.headers;
    // One `Host` (RFC 9112 3.2: a request with two is a 400): with two, a check of the
    // first and a proxy routing by the second would disagree (issue 30 item 6).
    let host_fields: Vec<&HeaderValue> = headers.get_all(header::HOST).iter().collect();
    if host_fields.len() > 1 {
        return Err(ApiError::BadRequest {
            code: "duplicate_host",
            message: format!(
                "the request has {} `Host` header fields; exactly one is accepted",
                host_fields.len()
            ),
            details: json!({ "path": "Host" }),
        });
    }
    let host_header = host_fields
        .first()
        .map(|v| v.to_str().unwrap_or("\u{fffd}").to_string());
    // An absolute-form target (`GET http://evil.example/ HTTP/1.1`) names the host the
    // request is for (RFC 9112 3.2.2): it passes the same check as the `Host` header.
    let authority = req.uri.authority().map(|a| a.to_string());
    if !matches!(guard.hosts, HostPolicy::Any) {
        let refused = match (&host_header, &authority) {
            (None, None) => Some(String::new()),
            (h, a) => [h, a]
                .into_iter()
                .flatten()
                .find(|name| !guard.hosts.allows(name))
                .cloned(),
        };
        if let Some(refused) = refused {
            return Err(ApiError::Forbidden {
                code: "host_not_allowed",
                message: format!(
                    "this server does not answer to the host `{refused}` (--allowed-hosts)"
                ),
                details: json!({ "host": refused }),
            });
        }
    }
    let host = authority.or(host_header);
    let path = req.uri.path();
    if !is_api(path) {
        return Ok(());
    }
    let method = &req.method;
    let write = is_write(method);
    if write {
        let origin = headers.get(header::ORIGIN).and_then(|v| v.to_str().ok());
        let cross_site = headers
            .get("sec-fetch-site")
            .and_then(|v| v.to_str().ok())
            .is_some_and(|v| v.eq_ignore_ascii_case("cross-site"));
        let refused = match origin {
            Some(o) => !guard.origin_allowed(o, host.as_deref()),
            None => cross_site,
        };
        if refused {
            return Err(ApiError::Forbidden {
                code: "cross_origin",
                message: format!(
                    "writes from the page at `{}` are refused: only this server's own pages \
                     (and --allowed-origins) may send them",
                    origin.unwrap_or("another site")
                ),
                details: json!({ "origin": origin }),
            });
        }
    }
    let mut client = None;
    if guard.requires_tokens() && path != "/api/health" {
        // Wrong tokens are counted per client address; past the allowance every request
        // of that client waits, a right token too, so guessing gains nothing.
        let address = peer_client(peer);
        let throttled = |retry_after_s| ApiError::AuthThrottled {
            per_min: AUTH_FAILURES_PER_MIN,
            burst: AUTH_FAILURE_BURST,
            retry_after_s,
        };
        guard.auth_failures.peek(&address).map_err(throttled)?;
        let Some(token) = guard.token_of(headers) else {
            let presented = bearer(headers).is_some() || cookie(headers, "omnisim_token").is_some();
            if presented {
                guard.auth_failures.take(&address).map_err(throttled)?;
            }
            let message = if presented {
                "this access token is not valid here"
            } else {
                "an access token is required: send `Authorization: Bearer TOKEN`"
            };
            return Err(ApiError::Unauthorized {
                message: message.into(),
            });
        };
        if write && token.role == Role::Read {
            return Err(ApiError::Forbidden {
                code: "read_only_token",
                message: format!(
                    "token `{}` may only read; {} needs a `write` token",
                    token.name, method
                ),
                details: json!({ "token": token.name, "role": "read" }),
            });
        }
        client = Some(format!("token:{}", token.name));
    }
    if !write {
        return Ok(());
    }
    if let Some(limiter) = &guard.limiter {
        let client = client.unwrap_or_else(|| peer_client(peer));
        if let Err(retry_after_s) = limiter.take(&client) {
            return Err(ApiError::RateLimited {
                per_min: limiter.per_min,
                burst: limiter.burst,
                retry_after_s,
            });
        }
    }
    if guard.max_store_bytes.is_some() && stores(method, path) {
        // An upload's declared length is charged now; what it really brings is charged
        // again once read (`check_quota` in the route), so a chunked body counts too.
        let incoming = if path.starts_with("/api/experiments") {
            headers
                .get(header::CONTENT_LENGTH)
                .and_then(|v| v.to_str().ok())
                .and_then(|v| v.parse::<u64>().ok())
                .unwrap_or(0)
        } else {
            0
        };
        check_quota(guard, db, incoming).await?;
    }
    Ok(())
}

/// 507 `store_full` when the store's live bytes plus `incoming_bytes` (what a request
/// is about to write: an upload's bytes as read, a sweep's estimated series) pass
/// `--max-store-bytes` (issue 30 item 2: the quota by the bytes actually written, on
/// every route that stores). Nothing to check without a quota.
pub async fn check_quota(
    guard: &Guard,
    db: &crate::db::Db,
    incoming_bytes: u64,
) -> Result<(), crate::error::ApiError> {
    let Some(limit) = guard.max_store_bytes else {
        return Ok(());
    };
    let used = crate::db::used_bytes(&db.reader).await?;
    if used.saturating_add(incoming_bytes) > limit {
        return Err(crate::error::ApiError::StoreFull {
            used_bytes: used,
            limit_bytes: limit,
            incoming_bytes,
        });
    }
    Ok(())
}

/// The address a client is counted under: its connections (`--max-connections-per-ip`),
/// its writes (`--rate-limit`) and its wrong tokens. An IPv4 address (or an IPv4-mapped
/// IPv6 one) as it is, an IPv6 address by its /64, the prefix one subscriber or host is
/// usually given, so that one client cannot take a slot per address of its own /64.
pub fn client_key(ip: std::net::IpAddr) -> std::net::IpAddr {
    match ip {
        std::net::IpAddr::V4(_) => ip,
        std::net::IpAddr::V6(v6) => match v6.to_ipv4_mapped() {
            Some(v4) => v4.into(),
            None => std::net::Ipv6Addr::from(v6.to_bits() & !u128::from(u64::MAX)).into(),
        },
    }
}

/// The throttles' name of a client without a token: `ip:` and its [`client_key`].
fn peer_client(peer: Option<std::net::SocketAddr>) -> String {
    peer.map(|p| format!("ip:{}", client_key(p.ip())))
        .unwrap_or_else(|| "unknown".into())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn host_names_lose_their_port_and_case() {
        assert_eq!(host_name("LocalHost:8080"), "localhost");
        assert_eq!(host_name("[::1]:80"), "[::1]");
        assert_eq!(host_name("127.0.0.1"), "127.0.0.1");
        assert_eq!(host_name("example.org."), "example.org");
        let policy = HostPolicy::Names(LOOPBACK_NAMES.iter().map(|s| s.to_string()).collect());
        assert!(policy.allows("localhost:1234"));
        assert!(policy.allows("[::1]:1234"));
        assert!(!policy.allows("evil.example:1234"));
        assert!(!policy.allows("localhost.evil.example"));
    }

    #[test]
    fn tokens_parse_with_their_roles_and_bad_lines_are_refused() {
        let t = parse_tokens(
            "# lab\nalice:write:0123456789abcdef\n\nbob:read:fedcba9876543210,carol:read:0000111122223333",
            "f",
        )
        .unwrap();
        assert_eq!(t.len(), 3);
        assert_eq!((t[0].name.as_str(), t[0].role), ("alice", Role::Write));
        assert_eq!((t[2].name.as_str(), t[2].role), ("carol", Role::Read));
        assert!(parse_tokens("a:admin:0123456789abcdef", "f").is_err());
        assert!(parse_tokens("a:read:short", "f").is_err());
        assert!(parse_tokens("a:read", "f").is_err());
        assert!(parse_tokens("a:read:0123456789abcdef\nb:write:0123456789abcdef", "f").is_err());
    }

    #[test]
    fn secrets_compare_equal_only_when_equal() {
        assert!(same_secret(b"abcdef", b"abcdef"));
        assert!(!same_secret(b"abcdef", b"abcdeg"));
        assert!(!same_secret(b"abcdef", b"abcde"));
        assert!(!same_secret(b"abcde", b"abcdef"));
        assert!(!same_secret(b"", b"a"));
    }

    #[test]
    fn a_bucket_gives_its_burst_then_says_when_to_retry() {
        let limiter = RateLimiter::new(60, 3);
        for _ in 0..3 {
            assert_eq!(limiter.take("a"), Ok(()));
        }
        let retry = limiter.take("a").unwrap_err();
        assert!((1..=2).contains(&retry), "{retry}");
        // Another client has its own bucket.
        assert_eq!(limiter.take("b"), Ok(()));
    }

    /// The write rate and the wrong-token throttle count an IPv6 client by its /64, as
    /// the connection cap does: a new address of the same /64 is the same client.
    #[test]
    fn the_throttles_count_an_ipv6_client_by_its_64() {
        let at = |a: &str| Some(a.parse::<std::net::SocketAddr>().unwrap());
        let limiter = RateLimiter::new(60, 1);
        assert_eq!(
            limiter.take(&peer_client(at("[2001:db8:1:2::1]:4000"))),
            Ok(())
        );
        assert!(
            limiter
                .take(&peer_client(at("[2001:db8:1:2::ffff]:4001")))
                .is_err()
        );
        assert_eq!(
            limiter.take(&peer_client(at("[2001:db8:1:3::1]:4000"))),
            Ok(())
        );
        assert_eq!(limiter.take(&peer_client(at("10.0.0.1:4000"))), Ok(()));
        assert!(
            limiter
                .take(&peer_client(at("[::ffff:10.0.0.1]:4000")))
                .is_err()
        );
        assert_eq!(limiter.take(&peer_client(at("10.0.0.2:4000"))), Ok(()));
        assert_eq!(peer_client(None), "unknown");
    }
}
