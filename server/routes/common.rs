//! What the route modules share that is HTTP (no handlers here): the bundled scenario a
//! request names, query strings parsed with the bad parameter named. A route module imports this and the layers below, never
//! another route module.

use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use serde_json::json;
use utoipa::{IntoParams, ToSchema};

use crate::error::{ApiError, Result};

pub use crate::run_request::find_scenario;

/// Parses a query string into `T`; a bad value is a 400 `bad_query` whose `details.path`
/// is the parameter's name, from serde's path (axum's `Query` does not say which
/// parameter was bad): `bad query parameter `max_points`: invalid digit found in string`.
pub fn parse_query<T: DeserializeOwned>(query: Option<&str>) -> Result<T> {
    parse_query_with(query, |path, reason| {
        format!("bad query parameter `{path}`: {reason}")
    })
}

/// [`parse_query`] with the message `says` gives a named parameter's error; a reason
/// that already names its parameter (`format must be `json` or `csv``, from
/// `series::answer::Format`) is the message as it is.
fn parse_query_with<T: DeserializeOwned>(
    query: Option<&str>,
    says: impl Fn(&str, &str) -> String,
) -> Result<T> {
    let query = query.unwrap_or("");
    let de = serde_urlencoded::Deserializer::new(form_urlencoded::parse(query.as_bytes()));
    serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        let path = if path == "." { String::new() } else { path };
        let reason = e.inner().to_string();
        let message = if path.is_empty() {
            format!("bad query string: {reason}")
        } else if reason.starts_with(&format!("{path} ")) {
            reason
        } else {
            says(&path, &reason)
        };
        ApiError::bad_query(&path, message)
    })
}

/// The query string parsed as `T`, as axum's `Query` would, but with the bad or unknown
/// parameter named from serde's path (not read back out of serde's message): a 400
/// `bad_query` at it, `query parameter `limit`: must be a whole number ≥ 0`.
pub struct Params<T>(pub T);

impl<T: DeserializeOwned, S: Send + Sync> axum::extract::FromRequestParts<S> for Params<T> {
    type Rejection = ApiError;

    async fn from_request_parts(
        parts: &mut axum::http::request::Parts,
        _: &S,
    ) -> Result<Params<T>> {
        parse_query_with(parts.uri.query(), |path, reason| {
            // serde's reason for a negative or fractional count, in plain words.
            let reason = match reason {
                "invalid digit found in string" => "must be a whole number ≥ 0",
                other => other,
            };
            format!("query parameter `{path}`: {reason}")
        })
        .map(Params)
    }
}

/// `limit` and `cursor` of the comparison and calibration lists.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct PageParams {
    /// Page size, 1..=100 (default 20).
    pub limit: Option<i64>,
    /// `next_cursor` of the previous page.
    pub cursor: Option<String>,
}

/// `limit` of a list route: `default` when absent, else within `1..=max` (400 at `limit`).
pub fn page_limit(limit: Option<i64>, default: i64, max: i64) -> Result<i64> {
    let limit = limit.unwrap_or(default);
    if (1..=max).contains(&limit) {
        Ok(limit)
    } else {
        Err(ApiError::bad_query(
            "limit",
            format!("limit must be between 1 and {max}"),
        ))
    }
}

/// The answer of a queued job (a run, a calibration).
#[derive(Serialize, ToSchema)]
pub struct Created {
    pub id: String,
    /// Always `queued`.
    pub status: String,
}

/// `202 Accepted` with `Location: {location}` and `{"id", "status": "queued"}`.
pub fn queued(location: String, id: String) -> Result<Response> {
    let location =
        axum::http::HeaderValue::from_str(&location).map_err(|e| ApiError::Internal(e.into()))?;
    Ok((
        StatusCode::ACCEPTED,
        [(header::LOCATION, location)],
        axum::Json(Created {
            id,
            status: "queued".into(),
        }),
    )
        .into_response())
}

/// A list route's `cursor` when it is the id (a UUID) of the previous page's last item:
/// None for none or empty, 400 `bad_query` at `cursor` for anything else.
pub fn uuid_cursor(cursor: Option<&str>) -> Result<Option<&str>> {
    let cursor = cursor.filter(|c| !c.is_empty());
    if cursor.is_some_and(|c| uuid::Uuid::parse_str(c).is_err()) {
        return Err(ApiError::bad_query(
            "cursor",
            "cursor must be a `next_cursor` value",
        ));
    }
    Ok(cursor)
}

/// A list route's `cursor` when it is the store sequence number of the previous page's
/// last item: None for none or empty, 400 `bad_query` at `cursor` for anything else.
pub fn seq_cursor(cursor: Option<&str>) -> Result<Option<i64>> {
    match cursor {
        None | Some("") => Ok(None),
        Some(c) => c
            .parse::<i64>()
            .map(Some)
            .map_err(|_| ApiError::bad_query("cursor", "cursor must be a `next_cursor` value")),
    }
}

/// The query of a route that queues a long job (a mode plan, a voltage sweep).
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct JobParams {
    /// `true` (default): wait for the job and answer 201 with its result, or with its
    /// error. `false`: answer 202 `{id, status: "queued"}` at once; follow
    /// `GET .../{id}` (status and progress until it is done, then the result).
    pub wait: Option<bool>,
}

/// Most long jobs waiting or running at once; beyond it a new one is a 429.
pub const MAX_PENDING_LONG_JOBS: usize = 64;

/// Queues a long job (`jobs::long`) and answers as the route's `wait` asks.
pub async fn queue_long_job(
    state: &crate::state::AppState,
    kind: &str,
    request: &str,
    location_prefix: &str,
    wait: bool,
) -> Result<Response> {
    use crate::jobs::long;
    let id = uuid::Uuid::now_v7().to_string();
    let location = format!("{location_prefix}/{id}");
    // Subscribe before queueing: the job may end before `wait` starts listening.
    let ended = state.long_jobs.subscribe();
    // One motion (one run) larger than a job may hold is a 422 now, not a wait forever.
    long::check_memory(kind, request, state.config.job_memory_limit_mb)?;
    long::queue(&state.jobs(), &id, kind, request, MAX_PENDING_LONG_JOBS).await?;
    if !wait {
        return queued(location, id);
    }
    let answer = long::wait(&state.jobs(), &id, kind, ended).await?;
    let location =
        axum::http::HeaderValue::from_str(&location).map_err(|e| ApiError::Internal(e.into()))?;
    Ok((
        StatusCode::CREATED,
        [(header::LOCATION, location)],
        axum::Json(answer),
    )
        .into_response())
}

/// `GET` of a long job: its result once done, else its status and progress.
pub async fn long_job_view(
    state: &crate::state::AppState,
    kind: &str,
    what: &str,
    id: &str,
) -> Result<axum::Json<serde_json::Value>> {
    use crate::jobs::long;
    if let Some(answer) = long::stored_answer(&state.jobs(), id, kind).await? {
        return Ok(axum::Json(answer));
    }
    let row = crate::db::long_jobs::get(&state.db.reader, id, kind)
        .await?
        .ok_or_else(|| ApiError::not_found(what, id))?;
    Ok(axum::Json(long::status_view(&row)))
}

/// `POST .../{id}/cancel` of a long job: 202 when it was queued or running, 409 when it
/// had ended.
pub async fn cancel_long_job(
    state: &crate::state::AppState,
    kind: &str,
    what: &str,
    id: &str,
) -> Result<Response> {
    use crate::jobs::long;
    let status = match crate::db::long_jobs::get(&state.db.reader, id, kind).await? {
        Some(row) if matches!(row.status.as_str(), "queued" | "running") => {
            if long::cancel(&state.jobs(), id).await? {
                return Ok((
                    StatusCode::ACCEPTED,
                    axum::Json(json!({"id": id, "status": "cancelled"})),
                )
                    .into_response());
            }
            "done".to_string() // it ended in between
        }
        Some(row) => row.status,
        None if long::stored_answer(&state.jobs(), id, kind)
            .await?
            .is_some() =>
        {
            "done".to_string()
        }
        None => return Err(ApiError::not_found(what, id)),
    };
    Err(ApiError::Conflict {
        code: "not_cancellable",
        message: format!("the {what} is {status}; only a queued or running one can be cancelled"),
        details: json!({ "id": id, "status": status }),
    })
}

/// The events a route's task sends on its channel as a `text/event-stream` answer: a
/// keep-alive comment every 15 s (proxies close idle connections) and `Cache-Control:
/// no-cache`. Runs', calibrations' and energy plans' event routes answer with it.
pub fn event_stream_response(
    events: tokio::sync::mpsc::Receiver<
        std::result::Result<axum::response::sse::Event, std::convert::Infallible>,
    >,
) -> Response {
    use axum::response::sse::{KeepAlive, Sse};
    let mut response = Sse::new(tokio_stream::wrappers::ReceiverStream::new(events))
        .keep_alive(KeepAlive::new().interval(std::time::Duration::from_secs(15)))
        .into_response();
    response.headers_mut().insert(
        axum::http::header::CACHE_CONTROL,
        axum::http::HeaderValue::from_static("no-cache"),
    );
    response
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::series::answer::{FORMAT_ERROR, Format};

    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Q {
        format: Option<Format>,
        max_points: Option<usize>,
    }

    fn refused(e: ApiError) -> (String, String) {
        let body = e.to_object();
        (
            body.details["path"]
                .as_str()
                .unwrap_or_default()
                .to_string(),
            body.message,
        )
    }

    #[test]
    fn a_bad_or_unknown_parameter_is_named_by_serde_s_path() {
        let (path, message) = refused(parse_query::<Q>(Some("max_points=-3")).unwrap_err());
        assert_eq!(path, "max_points");
        assert_eq!(
            message,
            "bad query parameter `max_points`: invalid digit found in string"
        );
        // The unknown name comes from the path serde was at, not from its message.
        let (path, message) = refused(parse_query::<Q>(Some("zz_x=1")).unwrap_err());
        assert_eq!(path, "zz_x");
        assert!(message.contains("unknown field `zz_x`"), "{message}");
        // A reason that names its parameter is the message as it is.
        let (path, message) = refused(parse_query::<Q>(Some("format=xml")).unwrap_err());
        assert_eq!((path.as_str(), message.as_str()), ("format", FORMAT_ERROR));
        let q: Q = parse_query(Some("format=csv&max_points=3")).unwrap();
        assert_eq!((q.format, q.max_points), (Some(Format::Csv), Some(3)));
    }

    #[tokio::test]
    async fn params_keep_the_wording_of_the_routes_that_read_axum_s_query() {
        use axum::extract::FromRequestParts;
        let extract = |uri: &'static str| async move {
            let (mut parts, ()) = axum::http::Request::builder()
                .uri(uri)
                .body(())
                .unwrap()
                .into_parts();
            Params::<Q>::from_request_parts(&mut parts, &()).await
        };
        let (path, message) = refused(extract("/x?max_points=-1").await.err().unwrap());
        assert_eq!(path, "max_points");
        assert_eq!(
            message,
            "query parameter `max_points`: must be a whole number ≥ 0"
        );
        let Params(q) = extract("/x?max_points=7").await.unwrap();
        assert_eq!(q.max_points, Some(7));
    }
}
