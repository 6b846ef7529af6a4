//! Scenario files (JSON, `contract.md`): parsing with field paths in every error, and
//! validation of physically impossible input before anything runs.

mod common;
mod error;
mod impact;
mod oedometer;
mod single_particle;

pub use common::{
    finite_vector, non_negative, positive, Common, DensityScalingSpec, Friction, NeighborSpec,
    SolverKind, TimeStepSpec, RIGID,
};
pub use error::ScenarioError;
pub use impact::{
    check_overlaps, ImpactSetup, ImpactSpec, ParticleSpec, WallGeometrySpec, OVERLAP_TOLERANCE,
};
pub use oedometer::{
    BreakageSpec, Grading, LoadingSpec, OedometerGeometry, OedometerSetup, OedometerSpec,
    OutputSpec, SampleSpec,
};
pub use single_particle::{SingleParticleSetup, SingleParticleSpec};

use serde::Serialize;
use std::path::Path;

/// What a scenario simulates, selected by its `kind` field.
#[derive(Clone, Debug, PartialEq)]
pub enum Kind {
    /// Binary impacts and other short dynamic events.
    Impact(ImpactSpec),
    /// Single-particle crushing tests between flat platens.
    SingleParticle(SingleParticleSpec),
    /// One-dimensional compression of crushable grains.
    Oedometer(Box<OedometerSpec>),
}

/// The `kind` names, as written in scenario files.
pub const KINDS: [&str; 3] = ["impact", "single_particle", "oedometer"];

impl Kind {
    /// The `kind` name, as written in scenario files.
    pub fn name(&self) -> &'static str {
        match self {
            Kind::Impact(_) => KINDS[0],
            Kind::SingleParticle(_) => KINDS[1],
            Kind::Oedometer(_) => KINDS[2],
        }
    }
}

/// A parsed scenario: the shared fields and the kind-specific ones.
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    /// Fields every kind has.
    pub common: Common,
    /// The kind and its fields.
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
    ///
    /// The shared and the kind-specific fields are read from the same object by two
    /// structs (no `#[serde(flatten)]`, which would lose the field paths in errors);
    /// keys that neither knows are then rejected by name.
    pub fn from_json(text: &str) -> Result<Self, ScenarioError> {
        let value: serde_json::Value =
            serde_json::from_str(text).map_err(|e| parse_error("(file)", &e, text))?;
        let Some(object) = value.as_object() else {
            return Err(ScenarioError::invalid(
                "(top level)",
                "a scenario must be a JSON object",
            ));
        };
        let kind_name = match object.get("kind") {
            Some(serde_json::Value::String(k)) => k.as_str(),
            Some(other) => {
                return Err(ScenarioError::invalid(
                    "kind",
                    format!("must be a string, got {other}"),
                ))
            }
            None => {
                return Err(ScenarioError::invalid(
                    "kind",
                    format!("missing; expected one of {}", KINDS.join(", ")),
                ))
            }
        };
        let common: Common = parse_part(&value)?;
        let (kind, known) = match kind_name {
            "impact" => {
                let spec: ImpactSpec = parse_part(&value)?;
                let known = keys_of(&spec);
                (Kind::Impact(spec), known)
            }
            "single_particle" => {
                let spec: SingleParticleSpec = parse_part(&value)?;
                let known = keys_of(&spec);
                (Kind::SingleParticle(spec), known)
            }
            "oedometer" => {
                let spec: OedometerSpec = parse_part(&value)?;
                let known = keys_of(&spec);
                (Kind::Oedometer(Box::new(spec)), known)
            }
            other => {
                return Err(ScenarioError::invalid(
                    "kind",
                    format!(
                        "unknown kind \"{other}\"; expected one of {}",
                        KINDS.join(", ")
                    ),
                ))
            }
        };
        let known: Vec<String> = known
            .into_iter()
            .chain(keys_of(&common))
            .chain(["kind".to_string()])
            .collect();
        if let Some(k) = object.keys().find(|k| !known.contains(k)) {
            return Err(ScenarioError::Parse {
                field: k.clone(),
                reason: format!("unknown field; expected one of: {}", known.join(", ")),
            });
        }
        let scenario = Scenario { common, kind };
        scenario.validate()?;
        Ok(scenario)
    }

    /// Checks everything that can be checked without running.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        self.common.validate()?;
        self.check_solver()?;
        match &self.kind {
            Kind::Impact(spec) => spec.setup(&self.common).map(|_| ()),
            Kind::SingleParticle(spec) => spec.setup(&self.common).map(|_| ()),
            Kind::Oedometer(spec) => spec.setup(&self.common).map(|_| ()),
        }
    }

    /// The resolved oedometer of an `oedometer` scenario, or an error naming `kind`.
    pub fn oedometer_setup(&self) -> Result<OedometerSetup, ScenarioError> {
        match &self.kind {
            Kind::Oedometer(spec) => spec.setup(&self.common),
            _ => Err(ScenarioError::invalid(
                "kind",
                format!("\"{}\" is not an oedometer scenario", self.kind.name()),
            )),
        }
    }

    /// Whether the chosen solver variant can run this scenario: the rapier variants need
    /// the `rapier` feature; they run impact scenes with plane walls and single-particle
    /// tests, and `rapier-hertz` also runs the oedometer.
    fn check_solver(&self) -> Result<(), ScenarioError> {
        let solver = self.common.solver;
        if solver == SolverKind::Dem {
            return Ok(());
        }
        let name = serde_json::to_string(&solver).unwrap_or_default();
        if !cfg!(feature = "rapier") {
            return Err(ScenarioError::invalid(
                "solver",
                format!("{name} needs the `rapier` feature, which this build lacks; use \"dem\""),
            ));
        }
        match &self.kind {
            Kind::Impact(spec) => match spec
                .walls
                .iter()
                .position(|w| !matches!(w, impact::WallGeometrySpec::Plane { .. }))
            {
                Some(k) => Err(ScenarioError::invalid(
                    format!("walls[{k}].type"),
                    format!("only \"plane\" walls are available with solver {name}"),
                )),
                None => Ok(()),
            },
            Kind::SingleParticle(_) => Ok(()),
            Kind::Oedometer(_) if solver == SolverKind::RapierHertz => Ok(()),
            Kind::Oedometer(_) => Err(ScenarioError::invalid(
                "solver",
                format!(
                    "{name} cannot run oedometer scenarios: the cell's inner cylinder is an analytic wall, which acts only in rapier-hertz; use \"rapier-hertz\" or \"dem\""
                ),
            )),
        }
    }

    /// The run's name.
    pub fn name(&self) -> &str {
        self.common.name.as_deref().unwrap_or("scenario")
    }
}

/// Deserialises one part of a scenario, reporting the path of the offending field.
fn parse_part<T: serde::de::DeserializeOwned>(
    value: &serde_json::Value,
) -> Result<T, ScenarioError> {
    serde_path_to_error::deserialize(value).map_err(|e| {
        let field = e.path().to_string();
        ScenarioError::Parse {
            field: if field == "." {
                "(top level)".into()
            } else {
                field
            },
            reason: e.into_inner().to_string(),
        }
    })
}

/// The top-level keys a part knows: those it serialises back.
fn keys_of<T: Serialize>(part: &T) -> Vec<String> {
    match serde_json::to_value(part) {
        Ok(serde_json::Value::Object(m)) => m.keys().cloned().collect(),
        _ => Vec::new(),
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
