//! `kind: "single_particle"`: crushing tests between two flat rigid platens, repeated on
//! `count` particles, to calibrate strengths (paper Fig. 1).

use super::common::{positive, Common};
use super::error::ScenarioError;
use crate::breakage::Criterion;
use crate::material::Material;
use crate::strength::StrengthModel;
use serde::{Deserialize, Serialize};

/// The fields specific to a single-particle crushing scenario.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SingleParticleSpec {
    /// The particles' material.
    pub material: String,
    /// The particles' diameter (m).
    pub diameter: f64,
    /// How many particles to test.
    pub count: usize,
    /// Speed at which the top platen approaches the fixed bottom one (m/s).
    pub platen_speed: f64,
    /// The strength model the particles' strengths are drawn from.
    pub strength: StrengthModel,
    /// The failure criterion (default: octahedral shear stress).
    #[serde(default)]
    pub criterion: Criterion,
}

/// A validated single-particle test.
#[derive(Clone, Debug)]
pub struct SingleParticleSetup {
    /// Material table.
    pub materials: Vec<Material>,
    /// Index of the particles' material.
    pub material: usize,
    /// Diameter (m).
    pub diameter: f64,
    /// Number of tests.
    pub count: usize,
    /// Platen speed (m/s).
    pub platen_speed: f64,
    /// Strength model.
    pub strength: StrengthModel,
    /// Failure criterion.
    pub criterion: Criterion,
}

impl SingleParticleSpec {
    /// Validates against `common` and resolves names.
    pub fn setup(&self, common: &Common) -> Result<SingleParticleSetup, ScenarioError> {
        positive("diameter", self.diameter)?;
        positive("platen_speed", self.platen_speed)?;
        // The scene compresses one grain between two platens without gravity, in both
        // solver variants; a gravity given here would be ignored, so it is refused.
        if common.gravity.is_some_and(|g| g != [0.0; 3]) {
            return Err(ScenarioError::invalid(
                "gravity",
                "a single-particle test compresses one grain between two platens without gravity \
                 (the paper's Fig. 1 tests); leave the field out or set it to [0, 0, 0]",
            ));
        }
        if self.count == 0 {
            return Err(ScenarioError::invalid(
                "count",
                "at least one test is required",
            ));
        }
        self.strength
            .check()
            .map_err(|(f, why)| ScenarioError::invalid(format!("strength.{f}"), why))?;
        if !self.strength.can_break(self.diameter) {
            return Err(ScenarioError::invalid(
                "strength.comminution_limit",
                "the particles are at or below the comminution limit and can never break",
            ));
        }
        let (materials, _) = common.material_table();
        Ok(SingleParticleSetup {
            material: common.material_index(&self.material, "material")?,
            materials,
            diameter: self.diameter,
            count: self.count,
            platen_speed: self.platen_speed,
            strength: self.strength,
            criterion: self.criterion,
        })
    }
}
