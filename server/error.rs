//! The one error type of the API: every 4xx/5xx answer is
//! `{"error": {"code", "message", "details"}}` (API.md, Errors). 500s are logged with their
//! cause and hidden from the client.

use axum::http::{HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::Serialize;
use serde_json::{Value, json};

use crate::analysis::csvlog::CsvError;
use crate::model::error::ModelError;

pub type Result<T, E = ApiError> = std::result::Result<T, E>;

#[derive(Debug, thiserror::Error)]
pub enum ApiError {
    /// 400: the request is malformed (not JSON, a bad query parameter).
    #[error("{message}")]
    BadRequest {
        code: &'static str,
        message: String,
        details: Value,
    },
    /// 401: no access token, or not one the server knows (`WWW-Authenticate: Bearer`).
    #[error("{message}")]
    Unauthorized { message: String },
    /// 403: the token may not do this (a read token writing), or the `Host`/`Origin` of
    /// the request is not one the server accepts.
    #[error("{message}")]
    Forbidden {
        code: &'static str,
        message: String,
        details: Value,
    },
    /// 404: no such run, comparison, scenario or route.
    #[error("{message}")]
    NotFound {
        code: &'static str,
        message: String,
        details: Value,
    },
    /// 405: the route exists but not with this method.
    #[error("method not allowed")]
    MethodNotAllowed,
    /// 409: the resource is in the wrong state (cancelling a finished run).
    #[error("{message}")]
    Conflict {
        code: &'static str,
        message: String,
        details: Value,
    },
    /// An error of the given status: 414 or 431 for a request target or header section
    /// over its limit (`security::request_size`), or a long job's stored error given
    /// back as it was raised (`jobs::long`).
    #[error("{message}")]
    WithStatus {
        status: StatusCode,
        code: String,
        message: String,
        details: Value,
    },
    /// 413: the body is larger than the limit.
    #[error("the request body is larger than {limit_bytes} bytes")]
    TooLarge { limit_bytes: usize },
    /// 415: the body is not of a media type the route takes (`expected` lists them).
    #[error("{message}")]
    UnsupportedMediaType {
        message: String,
        expected: &'static str,
    },
    /// 422: well-formed but invalid; `details.path` is the JSON path of the (first) bad field.
    #[error("{message}")]
    Invalid {
        code: &'static str,
        message: String,
        details: Value,
    },
    /// 429: the queue is full; `Retry-After` says when to try again.
    #[error("the run queue is full ({limit} runs waiting)")]
    QueueFull { limit: usize, retry_after_s: u64 },
    /// 429: this client sent more writes than `--write-rate-per-min` allows.
    #[error(
        "too many writes: at most {per_min} a minute (burst {burst}); retry in {retry_after_s} s"
    )]
    RateLimited {
        per_min: u32,
        burst: u32,
        retry_after_s: u64,
    },
    /// 429: this client presented too many wrong access tokens in a short time.
    #[error(
        "too many wrong access tokens from this client: at most {burst} at once, then \
         {per_min} a minute; retry in {retry_after_s} s"
    )]
    AuthThrottled {
        per_min: u32,
        burst: u32,
        retry_after_s: u64,
    },
    /// 507: the store is at its quota (`--max-store-bytes`); nothing was stored.
    #[error("{}", store_full_message(.used_bytes, .limit_bytes, .incoming_bytes))]
    StoreFull {
        used_bytes: u64,
        limit_bytes: u64,
        incoming_bytes: u64,
    },
    /// 503: the process-wide memory budget (`--memory-budget-mb`) has no room for this
    /// request now; `Retry-After` says when to try again.
    #[error(
        "the server's memory budget is in use: this request needs about {} MiB, {} of {} MiB \
         are held by other uploads, runs and calibrations (--memory-budget-mb); retry in \
         {retry_after_s} s",
        .needed_bytes / (1024 * 1024), .used_bytes / (1024 * 1024), .limit_bytes / (1024 * 1024)
    )]
    MemoryBusy {
        needed_bytes: u64,
        used_bytes: u64,
        limit_bytes: u64,
        retry_after_s: u64,
    },
    /// 503: the server is shutting down and takes no new work.
    #[error("the server is shutting down")]
    ShuttingDown,
    /// 500: a bug or a broken database; the cause goes to the log, not to the client.
    #[error(transparent)]
    Internal(#[from] anyhow::Error),
}

fn store_full_message(used: &u64, limit: &u64, incoming: &u64) -> String {
    let adds = if *incoming > 0 {
        format!(" and this request brings {incoming} more")
    } else {
        String::new()
    };
    format!(
        "the store is full: {used} of its {limit} bytes (--max-store-bytes) are used{adds}; \
         delete runs or experiments to make room"
    )
}

#[derive(Serialize, utoipa::ToSchema)]
pub struct ErrorBody {
    pub error: ErrorObject,
}

/// API.md's error object.
#[derive(Serialize, utoipa::ToSchema)]
pub struct ErrorObject {
    /// A stable snake_case code, e.g. `invalid_field`, `queue_full`.
    pub code: String,
    /// One human sentence.
    pub message: String,
    /// Where the problem is: `path` (a JSON path such as `robot.mass_kg`), `line`/`column`,
    /// `errors` (every bad field), `id`, `status`.
    #[schema(value_type = Object)]
    pub details: Value,
}

impl ApiError {
    pub fn not_found(what: &str, id: &str) -> ApiError {
        ApiError::NotFound {
            code: "not_found",
            message: format!("no {what} with id `{id}`"),
            details: json!({ "id": id }),
        }
    }

    pub fn bad_query(path: &str, message: impl Into<String>) -> ApiError {
        ApiError::BadRequest {
            code: "bad_query",
            message: message.into(),
            details: json!({ "path": path }),
        }
    }

    /// A 422: the request's work ran past the server's time budget and was stopped.
    pub fn over_budget(what: &str, budget: std::time::Duration) -> ApiError {
        ApiError::Invalid {
            code: "over_budget",
            message: format!(
                "the {what} took longer than the server's {:.0} s budget (--job-time-limit-s) \
                 and was stopped; ask for less work (fewer voltages, segments or a lower \
                 sample_hz)",
                budget.as_secs_f64()
            ),
            details: json!({ "path": "", "budget_s": budget.as_secs_f64() }),
        }
    }

    /// The error of a part of a larger document: `details.path` (and each of
    /// `details.errors[].path`, and the message's leading path) under `prefix`, as in
    /// `cases[0].` + `trajectory.columns.vx`. Errors without a path are unchanged.
    pub fn prefixed(mut self, prefix: &str) -> ApiError {
        if let ApiError::Invalid {
            message, details, ..
        }
        | ApiError::NotFound {
            message, details, ..
        } = &mut self
        {
            let join = |p: &str| crate::model::error::join_path(prefix, p);
            if let Some(path) = details
                .get("path")
                .and_then(Value::as_str)
                .map(str::to_owned)
            {
                if let Some(rest) = message.strip_prefix(&format!("{path}: ")) {
                    *message = format!("{}: {rest}", join(&path));
                } else if let Some(rest) = message.strip_prefix(&format!("{path} must ")) {
                    *message = format!("{} must {rest}", join(&path));
                }
                details["path"] = Value::String(join(&path));
            }
            if let Some(errors) = details.get_mut("errors").and_then(Value::as_array_mut) {
                for e in errors {
                    if let Some(path) = e.get("path").and_then(Value::as_str).map(str::to_owned) {
                        e["path"] = Value::String(join(&path));
                    }
                }
            }
        }
        self
    }

    /// A 422 about one field.
    /// The JSON path of the (first) bad field of a 422 or 404 (`details.path`), if any.
    pub fn path(&self) -> Option<&str> {
        match self {
            ApiError::Invalid { details, .. } | ApiError::NotFound { details, .. } => {
                details.get("path").and_then(Value::as_str)
            }
            _ => None,
        }
    }

    pub fn invalid(path: &str, message: impl Into<String>) -> ApiError {
        let message = message.into();
        ApiError::Invalid {
            code: "invalid_field",
            details: json!({ "path": path, "errors": [{"path": path, "message": message}] }),
            message: format!("{path}: {message}"),
        }
    }

    pub fn status(&self) -> StatusCode {
        match self {
            ApiError::BadRequest { .. } => StatusCode::BAD_REQUEST,
            ApiError::Unauthorized { .. } => StatusCode::UNAUTHORIZED,
            ApiError::Forbidden { .. } => StatusCode::FORBIDDEN,
            ApiError::NotFound { .. } => StatusCode::NOT_FOUND,
            ApiError::MethodNotAllowed => StatusCode::METHOD_NOT_ALLOWED,
            ApiError::Conflict { .. } => StatusCode::CONFLICT,
            ApiError::TooLarge { .. } => StatusCode::PAYLOAD_TOO_LARGE,
            ApiError::WithStatus { status, .. } => *status,
            ApiError::UnsupportedMediaType { .. } => StatusCode::UNSUPPORTED_MEDIA_TYPE,
            ApiError::Invalid { .. } => StatusCode::UNPROCESSABLE_ENTITY,
            ApiError::QueueFull { .. }
            | ApiError::RateLimited { .. }
            | ApiError::AuthThrottled { .. } => StatusCode::TOO_MANY_REQUESTS,
            ApiError::StoreFull { .. } => StatusCode::INSUFFICIENT_STORAGE,
            ApiError::ShuttingDown | ApiError::MemoryBusy { .. } => StatusCode::SERVICE_UNAVAILABLE,
            ApiError::Internal(_) => StatusCode::INTERNAL_SERVER_ERROR,
        }
    }

    /// The error object as stored with a failed run and as sent to clients.
    pub fn to_object(&self) -> ErrorObject {
        let (code, details) = match self {
            ApiError::BadRequest { code, details, .. }
            | ApiError::NotFound { code, details, .. }
            | ApiError::Forbidden { code, details, .. }
            | ApiError::Conflict { code, details, .. }
            | ApiError::Invalid { code, details, .. } => (code.to_string(), details.clone()),
            ApiError::WithStatus { code, details, .. } => (code.clone(), details.clone()),
            ApiError::MethodNotAllowed => ("method_not_allowed".into(), json!({})),
            ApiError::Unauthorized { .. } => ("unauthorized".into(), json!({})),
            ApiError::RateLimited {
                per_min,
                burst,
                retry_after_s,
            } => (
                "rate_limited".into(),
                json!({ "per_min": per_min, "burst": burst, "retry_after_s": retry_after_s }),
            ),
            ApiError::AuthThrottled {
                per_min,
                burst,
                retry_after_s,
            } => (
                "auth_throttled".into(),
                json!({ "per_min": per_min, "burst": burst, "retry_after_s": retry_after_s }),
            ),
            ApiError::StoreFull {
                used_bytes,
                limit_bytes,
                incoming_bytes,
            } => (
                "store_full".into(),
                json!({ "used_bytes": used_bytes, "limit_bytes": limit_bytes, "incoming_bytes": incoming_bytes }),
            ),
            ApiError::TooLarge { limit_bytes } => {
                ("too_large".into(), json!({ "limit_bytes": limit_bytes }))
            }
            ApiError::UnsupportedMediaType { expected, .. } => (
                "unsupported_media_type".into(),
                json!({ "expected": expected }),
            ),
            ApiError::QueueFull {
                limit,
                retry_after_s,
            } => (
                "queue_full".into(),
                json!({ "queue_limit": limit, "retry_after_s": retry_after_s }),
            ),
            ApiError::MemoryBusy {
                needed_bytes,
                used_bytes,
                limit_bytes,
                retry_after_s,
            } => (
                "memory_busy".into(),
                json!({ "needed_bytes": needed_bytes, "used_bytes": used_bytes,
                        "limit_bytes": limit_bytes, "retry_after_s": retry_after_s }),
            ),
            ApiError::ShuttingDown => ("shutting_down".into(), json!({})),
            ApiError::Internal(_) => ("internal".into(), json!({})),
        };
        let message = match self {
            ApiError::Internal(_) => "an internal error occurred; it has been logged".to_string(),
            other => other.to_string(),
        };
        ErrorObject {
            code,
            message,
            details,
        }
    }
}

impl From<ModelError> for ApiError {
    fn from(e: ModelError) -> ApiError {
        if let ModelError::Parse { path, message } = &e {
            // serde's wording in plain words: "robot.mass_kg must be a number".
            let plain = plain_serde_message(message);
            let message = if plain.starts_with("must ") && !path.is_empty() {
                format!("{path} {plain}")
            } else {
                format!("{path}: {plain}")
            };
            return ApiError::Invalid {
                code: "invalid_document",
                message,
                details: json!({ "path": path, "errors": [{"path": path, "message": plain}] }),
            };
        }
        let (code, errors) = match &e {
            ModelError::Parse { path, message } => (
                "invalid_document",
                json!([{"path": path, "message": message}]),
            ),
            ModelError::Invalid(fields) => (
                "invalid_field",
                serde_json::to_value(fields).unwrap_or_default(),
            ),
            ModelError::NotDrivable { path, message } => {
                ("not_drivable", json!([{"path": path, "message": message}]))
            }
        };
        ApiError::Invalid {
            code,
            message: e.to_string(),
            details: json!({ "path": e.path(), "errors": errors }),
        }
    }
}

impl From<CsvError> for ApiError {
    /// A rejected log: 422 with the line and column of the first bad cell.
    fn from(e: CsvError) -> ApiError {
        ApiError::Invalid {
            code: "invalid_csv",
            message: e.to_string(),
            details: json!({
                "line": e.line,
                "column": e.column,
                "column_name": e.column_name,
                "expected": e.expected,
            }),
        }
    }
}

impl From<sqlx::Error> for ApiError {
    fn from(e: sqlx::Error) -> ApiError {
        // PostgreSQL refuses a NUL character in text (SQLite stores it): the request's
        // text is at fault, not the server (a 400, whether in a query or a body).
        if let sqlx::Error::Database(db) = &e
            && db.code().as_deref() == Some("22021")
        {
            return ApiError::BadRequest {
                code: "invalid_text",
                message: "text holding a NUL character (\\u0000) cannot be stored in the \
                          PostgreSQL store"
                    .into(),
                details: json!({ "path": "", "store": "postgres" }),
            };
        }
        ApiError::Internal(anyhow::Error::new(e).context("database"))
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let status = self.status();
        if let ApiError::Internal(cause) = &self {
            tracing::error!(error = ?cause, "internal error");
        }
        let mut response = (
            status,
            axum::Json(ErrorBody {
                error: self.to_object(),
            }),
        )
            .into_response();
        match self {
            ApiError::QueueFull { retry_after_s, .. }
            | ApiError::RateLimited { retry_after_s, .. }
            | ApiError::AuthThrottled { retry_after_s, .. }
            | ApiError::MemoryBusy { retry_after_s, .. } => {
                response
                    .headers_mut()
                    .insert(header::RETRY_AFTER, HeaderValue::from(retry_after_s));
            }
            ApiError::Unauthorized { .. } => {
                response.headers_mut().insert(
                    header::WWW_AUTHENTICATE,
                    HeaderValue::from_static("Bearer realm=\"omnisim\""),
                );
            }
            _ => {}
        }
        response
    }
}

/// serde's wording of a wrong JSON type in plain words: `invalid type: string "twenty",
/// expected f64` → `must be a number`; `unknown variant `x`, expected one of `a`, `b``
/// → `must be one of a, b (not x)`. Anything else unchanged.
pub fn plain_serde_message(inner: &str) -> String {
    // serde_json's text errors end in " at line L column C": the page shows the path.
    let original = inner;
    let inner = match inner.rsplit_once(" at line ") {
        Some((head, tail))
            if tail
                .split_once(" column ")
                .is_some_and(|(l, c)| l.parse::<u64>().is_ok() && c.parse::<u64>().is_ok()) =>
        {
            head
        }
        _ => inner,
    };
    if let Some(rest) = inner.strip_prefix("invalid type: ")
        && let Some((_, expected)) = rest.rsplit_once(", expected ")
    {
        let expected = expected.trim();
        let number = ["f64", "f32", "a number", "a float", "an integer"].contains(&expected)
            || ((expected.starts_with('u') || expected.starts_with('i'))
                && expected[1..].parse::<u32>().is_ok());
        let plain = if number {
            "a number"
        } else if expected == "a boolean" {
            "true or false"
        } else if expected.ends_with("string") || expected == "a character" {
            "a text in quotes"
        } else if expected == "a sequence" || expected.starts_with("an array") {
            "a list"
        } else if expected.starts_with("struct ") || expected == "a map" {
            "an object"
        } else {
            return format!("must be {expected}");
        };
        return format!("must be {plain}");
    }
    if let Some(rest) = inner.strip_prefix("unknown variant ")
        && let Some((given, expected)) = rest.split_once(", expected ")
    {
        let given = given.replace('`', "\"");
        return match expected.strip_prefix("one of ") {
            Some(choices) => format!("must be one of {} (not {given})", choices.replace('`', "")),
            None => format!("must be {} (not {given})", expected.replace('`', "")),
        };
    }
    original.to_string()
}
