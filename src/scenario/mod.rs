//! Scenario files (JSON, `contract.md`): parsing with field paths in every error, and
//! validation of physically impossible input before anything runs.

mod common;
mod error;
mod impact;

pub use common::{
    finite_vector, non_negative, positive, Common, DensityScalingSpec, Friction, SolverKind,
    TimeStepSpec, RIGID,
};
pub use error::ScenarioError;
pub use impact::{
    check_overlaps, ImpactSetup, ImpactSpec, ParticleSpec, WallGeometrySpec, OVERLAP_TOLERANCE,
};

use serde::{Deserialize, Serialize};
use std::path::Path;

/// What a scenario simulates, selected by its `kind` field.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Kind {
    /// Binary impacts and other short dynamic events.
    Impact(ImpactSpec),
}

/// A parsed scenario: the shared fields and the kind-specific ones.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Scenario {
    /// Fields every kind has.
    #[serde(flatten)]
    pub common: Common,
    /// The kind and its fields.
    #[serde(flatten)]
    pub kind: Kind,
}

impl Scenario {
    /// Reads and validates a scenario file. The name defaults to the file stem.
    pub fn from_file(path: &Path) -> Result<Self, ScenarioError> {
        let text = std::fs::read_to_string(path).map_err(|source| ScenarioError::Io {
            path: path.display().to_string(),
            source,
        })?;
        let mut s = Self::from_json(&text)?;
        if s.common.name.is_none() {
            s.common.name = path.file_stem().map(|n| n.to_string_lossy().into_owned());
        }
        Ok(s)
    }

    /// Parses and validates scenario JSON.
    pub fn from_json(text: &str) -> Result<Self, ScenarioError> {
        let value: serde_json::Value =
            serde_json::from_str(text).map_err(|e| parse_error("(file)", &e, text))?;
        let scenario: Scenario = serde_path_to_error::deserialize(&value).map_err(|e| {
            let field = e.path().to_string();
            ScenarioError::Parse {
                field: if field == "." {
                    "(top level)".into()
                } else {
                    field
                },
                reason: e.into_inner().to_string(),
            }
        })?;
        reject_unknown_top_level(&value, &scenario)?;
        scenario.validate()?;
        Ok(scenario)
    }

    /// Checks everything that can be checked without running.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        self.common.validate()?;
        if self.common.solver != SolverKind::Dem {
            return Err(ScenarioError::invalid(
                "solver",
                format!(
                    "{:?} is not available in this build yet; use \"dem\"",
                    serde_json::to_string(&self.common.solver).unwrap_or_default()
                ),
            ));
        }
        match &self.kind {
            Kind::Impact(spec) => spec.setup(&self.common).map(|_| ()),
        }
    }

    /// The run's name.
    pub fn name(&self) -> &str {
        self.common.name.as_deref().unwrap_or("scenario")
    }
}

/// Top-level fields are flattened from two structs, where serde cannot deny unknown
/// fields itself: any input key that the parsed scenario does not serialise back is
/// unknown.
fn reject_unknown_top_level(
    value: &serde_json::Value,
    parsed: &Scenario,
) -> Result<(), ScenarioError> {
    let known = serde_json::to_value(parsed)
        .map_err(|e| ScenarioError::invalid("(top level)", e.to_string()))?;
    let (Some(input), Some(known)) = (value.as_object(), known.as_object()) else {
        return Err(ScenarioError::invalid(
            "(top level)",
            "a scenario must be a JSON object",
        ));
    };
    match input.keys().find(|k| !known.contains_key(*k)) {
        Some(k) => Err(ScenarioError::Parse {
            field: k.clone(),
            reason: format!(
                "unknown field; expected one of: {}",
                known.keys().cloned().collect::<Vec<_>>().join(", ")
            ),
        }),
        None => Ok(()),
    }
}

/// Turns a JSON syntax error into a message with its position, and explains the common
/// case of NaN or infinity, which JSON cannot express.
fn parse_error(field: &str, e: &serde_json::Error, text: &str) -> ScenarioError {
    let line = text.lines().nth(e.line().saturating_sub(1)).unwrap_or("");
    let near = line
        .get(e.column().saturating_sub(1)..)
        .unwrap_or("")
        .trim_start();
    let lower = near.to_ascii_lowercase();
    let reason = if lower.starts_with("nan")
        || lower.starts_with("inf")
        || lower.starts_with("-inf")
    {
        format!(
            "line {} column {}: NaN and infinity are not numbers in JSON; every value must be finite",
            e.line(),
            e.column()
        )
    } else {
        format!("malformed JSON: {e}")
    };
    ScenarioError::Parse {
        field: field.into(),
        reason,
    }
}
