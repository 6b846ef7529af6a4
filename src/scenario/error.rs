//! Errors in scenario files: every one names the field and the reason.

use thiserror::Error;

/// Why a scenario cannot be run.
#[derive(Debug, Error)]
pub enum ScenarioError {
    /// The file could not be read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The JSON is malformed or does not match the schema.
    #[error("{field}: {reason}")]
    Parse {
        /// Path of the offending field, e.g. `particles[2].radius`.
        field: String,
        /// What is wrong.
        reason: String,
    },
    /// The scenario is well formed but physically impossible or inconsistent.
    #[error("{field}: {reason}")]
    Invalid {
        /// Path of the offending field.
        field: String,
        /// What is wrong.
        reason: String,
    },
}

impl ScenarioError {
    /// A semantic error on `field`.
    pub fn invalid(field: impl Into<String>, reason: impl Into<String>) -> Self {
        ScenarioError::Invalid {
            field: field.into(),
            reason: reason.into(),
        }
    }

    /// The field the error is about.
    pub fn field(&self) -> &str {
        match self {
            ScenarioError::Io { path, .. } => path,
            ScenarioError::Parse { field, .. } | ScenarioError::Invalid { field, .. } => field,
        }
    }
}
