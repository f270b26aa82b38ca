//! What the route modules share that is HTTP (no handlers here): the bundled scenario a
//! request names, label checks, query strings parsed with the bad parameter named. A route module imports this and the layers below, never
//! another route module.

use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use serde_json::json;
use utoipa::{IntoParams, ToSchema};

use crate::error::{ApiError, Result};

pub use crate::run_request::find_scenario;

pub fn check_label(label: Option<&str>, path: &str) -> Result<()> {
    match label {
        Some(l) if l.chars().count() > 200 => {
            Err(ApiError::invalid(path, "must be at most 200 characters"))
        }
        _ => Ok(()),
    }
}

/// Parses a query string into `T`; a bad value is a 400 `bad_query` whose `details.path`
/// is the parameter's name (axum's `Query` does not say which parameter was bad).
pub fn parse_query<T: DeserializeOwned>(query: Option<&str>) -> Result<T> {
    let query = query.unwrap_or("");
    let de = serde_urlencoded::Deserializer::new(form_urlencoded::parse(query.as_bytes()));
    serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        let path = if path == "." { String::new() } else { path };
        let message = if path.is_empty() {
            format!("bad query string: {}", e.inner())
        } else {
            format!("bad query parameter `{path}`: {}", e.inner())
        };
        ApiError::bad_query(&path, message)
    })
}

/// A 400 about the query whose `details.path` is empty names the parameter when serde
/// said which one it did not know (`unknown field `x``).
pub fn name_unknown_parameter(e: ApiError) -> ApiError {
    match e {
        ApiError::BadRequest {
            code,
            message,
            details,
        } if details["path"].as_str() == Some("") => {
            let path = unknown_field(&message);
            match path {
                Some(p) => ApiError::BadRequest {
                    code,
                    message: format!("unknown query parameter `{p}`: {}", message),
                    details: json!({ "path": p }),
                },
                None => ApiError::BadRequest {
                    code,
                    message,
                    details,
                },
            }
        }
        other => other,
    }
}

fn unknown_field(message: &str) -> Option<String> {
    let rest = &message[message.find("unknown field `")? + "unknown field `".len()..];
    Some(rest[..rest.find('`')?].to_string())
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
