//! Fields shared by every scenario kind: solver, seed, materials, friction, damping,
//! time step and gravity (see `contract.md`).

use super::error::ScenarioError;
use crate::contact_law::Damping;
use crate::material::{Material, WallMaterial};
use crate::math::Vector;
use crate::solver::{DemConfig, TimeStep};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The reserved material name of a wall that does not deform.
pub const RIGID: &str = "rigid";

/// Which solver variant runs the scene.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum SolverKind {
    /// The project's own explicit solver (default).
    #[default]
    #[serde(rename = "dem")]
    Dem,
    /// Rapier's pipeline with the Hertz–Mindlin law as a contact-force hook.
    #[serde(rename = "rapier-hertz")]
    RapierHertz,
    /// Rapier's own constraint solver.
    #[serde(rename = "rapier-native")]
    RapierNative,
}

/// Friction coefficients.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct Friction {
    /// Particle–particle μ.
    #[serde(default)]
    pub particle: f64,
    /// Default particle–wall μ (a wall may override it).
    #[serde(default)]
    pub wall: f64,
}

/// Density scaling settings.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DensityScalingSpec {
    /// Target time step (s): particles whose critical step is smaller get heavier.
    pub target_dt: f64,
}

/// `{ "safety": s }` or `{ "fixed": dt }`, optionally with `"density_scaling"`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct TimeStepSpec {
    /// Fraction of the smallest Rayleigh time.
    pub safety: Option<f64>,
    /// A fixed time step (s).
    pub fixed: Option<f64>,
    /// Optional density scaling.
    pub density_scaling: Option<DensityScalingSpec>,
}

/// Neighbour-search settings: they change how often the pair lists are rebuilt, never
/// which contacts exist.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct NeighborSpec {
    /// Floor of the base Verlet skins as a fraction of the mean radius, in [0, 1]; 0
    /// (default) ties them to the smallest particle (`DemConfig::skin_floor`).
    #[serde(default)]
    pub skin_floor: f64,
    /// Largest skin as a multiple of the particle's own radius, ≥ 0; 0 (default) sets
    /// no cap (`DemConfig::skin_cap`).
    #[serde(default)]
    pub skin_cap: f64,
    /// Fines about a fine above which the cap applies to it; 0 (default) caps every
    /// fine (`DemConfig::skin_cap_crowd`).
    #[serde(default)]
    pub skin_cap_crowd: usize,
    /// Most particles relisted on their own, instead of a build of every list, when
    /// they have used their skins; 0 (default) always builds (`DemConfig::relist_limit`).
    /// Left out of a written block when 0, so that blocks written before it existed
    /// read back the same.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub relist_limit: usize,
}

fn is_zero(n: &usize) -> bool {
    *n == 0
}

impl NeighborSpec {
    /// Checks each field, naming the first that is out of range.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        let floor = self.skin_floor;
        non_negative("neighbor.skin_floor", floor)?;
        if floor > 1.0 {
            return Err(ScenarioError::invalid(
                "neighbor.skin_floor",
                format!("is a fraction of the mean radius and must be at most 1, got {floor}"),
            ));
        }
        non_negative("neighbor.skin_cap", self.skin_cap)?;
        if self.skin_cap_crowd > 0 && self.skin_cap == 0.0 {
            return Err(ScenarioError::invalid(
                "neighbor.skin_cap_crowd",
                "says which particles the skin cap applies to, but neighbor.skin_cap is 0 (no cap)",
            ));
        }
        Ok(())
    }

    /// `config` with these neighbour settings.
    pub fn apply(&self, config: DemConfig) -> DemConfig {
        config
            .with_skin_floor(self.skin_floor)
            .with_skin_cap(self.skin_cap)
            .with_skin_cap_crowd(self.skin_cap_crowd)
            .with_relist_limit(self.relist_limit)
    }
}

/// The fields every scenario kind has.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Common {
    /// A name for the run (default: the file name without extension).
    #[serde(default)]
    pub name: Option<String>,
    /// Solver variant.
    #[serde(default)]
    pub solver: SolverKind,
    /// Random seed.
    #[serde(default)]
    pub seed: u64,
    /// Materials by name. `"rigid"` is reserved.
    pub materials: BTreeMap<String, Material>,
    /// Friction coefficients.
    #[serde(default)]
    pub friction: Friction,
    /// Damping model.
    #[serde(default)]
    pub damping: Damping,
    /// Time-step rule.
    #[serde(default)]
    pub time_step: TimeStepSpec,
    /// Gravity (m/s²); none by default.
    #[serde(default)]
    pub gravity: Option<[f64; 3]>,
    /// Neighbour search (`dem` only).
    #[serde(default)]
    pub neighbor: NeighborSpec,
}

impl Common {
    /// Checks the shared fields.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        if self.materials.is_empty() {
            return Err(ScenarioError::invalid(
                "materials",
                "at least one material is required",
            ));
        }
        for (name, m) in &self.materials {
            if name == RIGID {
                return Err(ScenarioError::invalid(
                    format!("materials.{name}"),
                    "the name \"rigid\" is reserved for walls that do not deform",
                ));
            }
            m.check()
                .map_err(|(f, why)| ScenarioError::invalid(format!("materials.{name}.{f}"), why))?;
        }
        non_negative("friction.particle", self.friction.particle)?;
        non_negative("friction.wall", self.friction.wall)?;
        self.damping
            .check()
            .map_err(|(f, why)| ScenarioError::invalid(format!("damping.{f}"), why))?;
        let ts = &self.time_step;
        match (ts.safety, ts.fixed) {
            (Some(_), Some(_)) => {
                return Err(ScenarioError::invalid(
                    "time_step",
                    "give either \"safety\" or \"fixed\", not both",
                ))
            }
            (Some(s), None) => positive("time_step.safety", s)?,
            (None, Some(dt)) => positive("time_step.fixed", dt)?,
            (None, None) => {}
        }
        if let Some(ds) = ts.density_scaling {
            positive("time_step.density_scaling.target_dt", ds.target_dt)?;
            if ts.fixed.is_some() {
                return Err(ScenarioError::invalid(
                    "time_step.density_scaling",
                    "density scaling needs a \"safety\" time step, not a fixed one",
                ));
            }
        }
        if let Some(g) = self.gravity {
            finite_vector("gravity", &g)?;
        }
        self.neighbor.validate()?;
        Ok(())
    }

    /// The material table in a fixed (alphabetical) order, and a lookup by name.
    pub fn material_table(&self) -> (Vec<Material>, Vec<&str>) {
        (
            self.materials.values().copied().collect(),
            self.materials.keys().map(String::as_str).collect(),
        )
    }

    /// Resolves a particle material name to its index, naming `field` on failure.
    pub fn material_index(&self, name: &str, field: &str) -> Result<usize, ScenarioError> {
        self.materials
            .keys()
            .position(|k| k == name)
            .ok_or_else(|| {
                ScenarioError::invalid(
                    field,
                    format!(
                        "unknown material \"{name}\"; defined: {}",
                        self.materials
                            .keys()
                            .cloned()
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                )
            })
    }

    /// Resolves a wall material name (`"rigid"` or a defined material).
    pub fn wall_material(&self, name: &str, field: &str) -> Result<WallMaterial, ScenarioError> {
        if name == RIGID {
            return Ok(WallMaterial::Rigid);
        }
        let i = self.material_index(name, field)?;
        Ok(WallMaterial::Elastic(self.material_table().0[i]))
    }

    /// The solver configuration these fields describe.
    pub fn dem_config(&self) -> DemConfig {
        let time_step = match (self.time_step.safety, self.time_step.fixed) {
            (_, Some(dt)) => TimeStep::Fixed(dt),
            (Some(s), None) => TimeStep::Safety(s),
            (None, None) => TimeStep::default(),
        };
        let mut c = DemConfig::default()
            .with_gravity(self.gravity.map_or_else(Vector::zeros, Vector::from))
            .with_damping(self.damping)
            .with_friction(self.friction.particle)
            .with_time_step(time_step);
        c = self.neighbor.apply(c);
        if let Some(ds) = self.time_step.density_scaling {
            c = c.with_density_scaling(ds.target_dt);
        }
        c
    }
}

/// Requires a finite, strictly positive number.
pub fn positive(field: &str, v: f64) -> Result<(), ScenarioError> {
    if !v.is_finite() {
        Err(ScenarioError::invalid(
            field,
            format!("must be a finite number, got {v}"),
        ))
    } else if v <= 0.0 {
        Err(ScenarioError::invalid(
            field,
            format!("must be positive, got {v}"),
        ))
    } else {
        Ok(())
    }
}

/// Requires a finite number ≥ 0.
pub fn non_negative(field: &str, v: f64) -> Result<(), ScenarioError> {
    if !v.is_finite() || v < 0.0 {
        Err(ScenarioError::invalid(
            field,
            format!("must be a finite number ≥ 0, got {v}"),
        ))
    } else {
        Ok(())
    }
}

/// Requires three finite components.
pub fn finite_vector(field: &str, v: &[f64; 3]) -> Result<(), ScenarioError> {
    match v.iter().position(|c| !c.is_finite()) {
        Some(k) => Err(ScenarioError::invalid(
            format!("{field}[{k}]"),
            format!("must be a finite number, got {}", v[k]),
        )),
        None => Ok(()),
    }
}
