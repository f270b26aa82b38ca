//! Errors of the simulation core: every one names the JSON path of the field it is about,
//! so the service can answer 422 with `details.path` and the CLI can print it.

use std::fmt;

/// One bad field: where it is (a JSON path such as `wheels[2].radius_m`) and what is wrong.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct FieldError {
    pub path: String,
    pub message: String,
}

/// Why a robot, a trajectory or a simulation request was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModelError {
    /// The document is not valid JSON or does not have the expected shape.
    #[error("{path}: {message}")]
    Parse { path: String, message: String },
    /// Well-formed but physically or logically invalid fields; the first is the headline.
    #[error("{}", render_fields(.0))]
    Invalid(Vec<FieldError>),
    /// The robot cannot follow this trajectory (lateral motion for a skid-steer robot).
    #[error("{path}: {message}")]
    NotDrivable { path: String, message: String },
}

fn render_fields(errors: &[FieldError]) -> String {
    errors
        .iter()
        .map(|e| format!("{}: {}", e.path, e.message))
        .collect::<Vec<_>>()
        .join("; ")
}

impl ModelError {
    /// One invalid field.
    pub fn invalid(path: impl Into<String>, message: impl fmt::Display) -> ModelError {
        ModelError::Invalid(vec![FieldError {
            path: path.into(),
            message: message.to_string(),
        }])
    }

    /// The JSON path of the (first) field the error is about.
    pub fn path(&self) -> &str {
        match self {
            ModelError::Parse { path, .. } | ModelError::NotDrivable { path, .. } => path,
            ModelError::Invalid(errors) => errors.first().map(|e| e.path.as_str()).unwrap_or(""),
        }
    }

    /// The same error with every path prefixed, e.g. by `robot` when the robot was nested
    /// in a request.
    pub fn prefixed(self, prefix: &str) -> ModelError {
        let join = |p: &str| join_path(prefix, p);
        match self {
            ModelError::Parse { path, message } => ModelError::Parse {
                path: join(&path),
                message,
            },
            ModelError::NotDrivable { path, message } => ModelError::NotDrivable {
                path: join(&path),
                message,
            },
            ModelError::Invalid(errors) => ModelError::Invalid(
                errors
                    .into_iter()
                    .map(|e| FieldError {
                        path: join(&e.path),
                        message: e.message,
                    })
                    .collect(),
            ),
        }
    }
}

/// `join_path("robot", "wheels[2].radius_m")` is `robot.wheels[2].radius_m`;
/// an index joins without a dot.
pub fn join_path(prefix: &str, path: &str) -> String {
    if prefix.is_empty() {
        path.to_string()
    } else if path.is_empty() || path == "." {
        prefix.to_string()
    } else if path.starts_with('[') {
        format!("{prefix}{path}")
    } else {
        format!("{prefix}.{path}")
    }
}

/// Collects field errors while a document is checked, so one answer lists them all.
#[derive(Debug, Default)]
pub struct Checker {
    errors: Vec<FieldError>,
}

impl Checker {
    pub fn fail(&mut self, path: impl Into<String>, message: impl fmt::Display) {
        self.errors.push(FieldError {
            path: path.into(),
            message: message.to_string(),
        });
    }

    /// A finite number, strictly positive.
    pub fn positive(&mut self, path: impl Into<String>, value: f64) {
        if !value.is_finite() {
            self.fail(path, format!("must be a finite number, got {value}"));
        } else if value <= 0.0 {
            self.fail(path, format!("must be greater than zero, got {value}"));
        }
    }

    /// A finite number, zero or more.
    pub fn non_negative(&mut self, path: impl Into<String>, value: f64) {
        if !value.is_finite() {
            self.fail(path, format!("must be a finite number, got {value}"));
        } else if value < 0.0 {
            self.fail(path, format!("must not be negative, got {value}"));
        }
    }

    /// Any finite number.
    pub fn finite(&mut self, path: impl Into<String>, value: f64) {
        if !value.is_finite() {
            self.fail(path, format!("must be a finite number, got {value}"));
        }
    }

    pub fn is_empty(&self) -> bool {
        self.errors.is_empty()
    }

    /// The errors so far as one error (call only when there are some).
    pub fn into_error(self) -> ModelError {
        ModelError::Invalid(self.errors)
    }

    pub fn finish(self) -> Result<(), ModelError> {
        if self.errors.is_empty() {
            Ok(())
        } else {
            Err(ModelError::Invalid(self.errors))
        }
    }
}

/// Deserialises a JSON value, reporting the path of the field that does not fit.
pub fn from_json_value<T: serde::de::DeserializeOwned>(
    value: &serde_json::Value,
) -> Result<T, ModelError> {
    serde_path_to_error::deserialize(value).map_err(|e| {
        let message = e.inner().to_string();
        ModelError::Parse {
            path: serde_error_path(&e.path().to_string(), &message),
            message,
        }
    })
}

/// Deserialises JSON text, reporting the path (or line and column) of what does not fit.
pub fn from_json_str<T: serde::de::DeserializeOwned>(text: &str) -> Result<T, ModelError> {
    let mut de = serde_json::Deserializer::from_str(text);
    serde_path_to_error::deserialize(&mut de).map_err(|e| {
        let message = e.inner().to_string();
        ModelError::Parse {
            path: serde_error_path(&e.path().to_string(), &message),
            message,
        }
    })
}

/// serde reports a missing field at its parent; the path should name the field itself.
fn serde_error_path(path: &str, message: &str) -> String {
    let parent = if path == "." { "" } else { path };
    match message
        .strip_prefix("missing field `")
        .and_then(|rest| rest.split('`').next())
    {
        Some(field) => join_path(parent, field),
        None => parent.to_string(),
    }
}
