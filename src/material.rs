//! Elastic materials and the effective (pair) properties of Hertz–Mindlin contact theory.
//!
//! A material is given as in the paper's Table 1 (shear modulus, Poisson ratio, density);
//! Young's modulus follows from E = 2G(1 + ν).

use serde::{Deserialize, Serialize};

/// An isotropic linear-elastic particle or wall material.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Material {
    /// Shear modulus G (Pa).
    pub shear_modulus: f64,
    /// Poisson ratio ν (dimensionless, in (−1, 0.5)).
    pub poisson_ratio: f64,
    /// Density ρ (kg/m³).
    pub density: f64,
}

impl Material {
    /// Creates a material from G (Pa), ν and ρ (kg/m³).
    pub fn new(shear_modulus: f64, poisson_ratio: f64, density: f64) -> Self {
        Self {
            shear_modulus,
            poisson_ratio,
            density,
        }
    }

    /// Creates a material from Young's modulus E (Pa), ν and ρ (kg/m³): G = E / (2(1 + ν)).
    pub fn from_young(young_modulus: f64, poisson_ratio: f64, density: f64) -> Self {
        Self::new(
            young_modulus / (2.0 * (1.0 + poisson_ratio)),
            poisson_ratio,
            density,
        )
    }

    /// Mass ρ (4/3) π r³ of a sphere of this material with radius `radius` (m), in kg.
    pub fn sphere_mass(&self, radius: f64) -> f64 {
        self.density * crate::particles::sphere_volume(radius)
    }

    /// Young's modulus E = 2G(1 + ν) (Pa).
    pub fn young_modulus(&self) -> f64 {
        2.0 * self.shear_modulus * (1.0 + self.poisson_ratio)
    }

    /// This body's share of 1/E*: (1 − ν²)/E (1/Pa).
    pub fn normal_compliance(&self) -> f64 {
        (1.0 - self.poisson_ratio * self.poisson_ratio) / self.young_modulus()
    }

    /// This body's share of 1/G*: 2(2 − ν)(1 + ν)/E (1/Pa).
    pub fn tangential_compliance(&self) -> f64 {
        2.0 * (2.0 - self.poisson_ratio) * (1.0 + self.poisson_ratio) / self.young_modulus()
    }

    /// Checks the physical admissibility of the constants, returning the offending field
    /// and the reason.
    pub fn check(&self) -> Result<(), (&'static str, String)> {
        let finite_positive = |name: &'static str, v: f64| {
            if !v.is_finite() {
                Err((name, format!("must be a finite number, got {v}")))
            } else if v <= 0.0 {
                Err((name, format!("must be positive, got {v}")))
            } else {
                Ok(())
            }
        };
        finite_positive("shear_modulus", self.shear_modulus)?;
        finite_positive("density", self.density)?;
        let nu = self.poisson_ratio;
        if !nu.is_finite() || nu <= -1.0 || nu >= 0.5 {
            return Err((
                "poisson_ratio",
                format!("must lie in the open interval (-1, 0.5), got {nu}"),
            ));
        }
        Ok(())
    }
}

/// The material of a wall: either perfectly rigid or elastic.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum WallMaterial {
    /// A wall that does not deform: E* and G* come from the particle alone.
    Rigid,
    /// A deformable wall of the given material.
    Elastic(Material),
}

impl WallMaterial {
    fn normal_compliance(&self) -> f64 {
        match self {
            WallMaterial::Rigid => 0.0,
            WallMaterial::Elastic(m) => m.normal_compliance(),
        }
    }

    fn tangential_compliance(&self) -> f64 {
        match self {
            WallMaterial::Rigid => 0.0,
            WallMaterial::Elastic(m) => m.tangential_compliance(),
        }
    }
}

/// Effective elastic constants of one contact: 1/E* = Σ (1 − ν²)/E and
/// 1/G* = Σ 2(2 − ν)(1 + ν)/E over the two bodies.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct EffectiveModuli {
    /// Effective Young's modulus E* (Pa).
    pub young: f64,
    /// Effective shear modulus G* (Pa).
    pub shear: f64,
}

impl EffectiveModuli {
    /// The moduli of a particle–particle contact.
    pub fn between(a: &Material, b: &Material) -> Self {
        Self {
            young: 1.0 / (a.normal_compliance() + b.normal_compliance()),
            shear: 1.0 / (a.tangential_compliance() + b.tangential_compliance()),
        }
    }

    /// The moduli of a particle–wall contact.
    pub fn with_wall(a: &Material, wall: &WallMaterial) -> Self {
        Self {
            young: 1.0 / (a.normal_compliance() + wall.normal_compliance()),
            shear: 1.0 / (a.tangential_compliance() + wall.tangential_compliance()),
        }
    }
}

/// Effective radius R* = R_i R_j / (R_i + R_j) (m).
pub fn effective_radius(r_i: f64, r_j: f64) -> f64 {
    r_i * r_j / (r_i + r_j)
}

/// Effective mass m* = m_i m_j / (m_i + m_j) (kg).
pub fn effective_mass(m_i: f64, m_j: f64) -> f64 {
    m_i * m_j / (m_i + m_j)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quartz_young_modulus_is_70_gpa() {
        let quartz = Material::new(28e9, 0.25, 2650.0);
        assert!((quartz.young_modulus() - 70e9).abs() < 1.0);
    }

    #[test]
    fn rigid_wall_doubles_effective_modulus_of_identical_pair() {
        let m = Material::new(28e9, 0.25, 2650.0);
        let pair = EffectiveModuli::between(&m, &m);
        let wall = EffectiveModuli::with_wall(&m, &WallMaterial::Rigid);
        assert!((wall.young / pair.young - 2.0).abs() < 1e-12);
        assert!((wall.shear / pair.shear - 2.0).abs() < 1e-12);
    }

    #[test]
    fn check_rejects_bad_poisson_ratio() {
        let m = Material::new(28e9, 0.5, 2650.0);
        assert_eq!(m.check().unwrap_err().0, "poisson_ratio");
        let m = Material::new(28e9, 0.25, 0.0);
        assert_eq!(m.check().unwrap_err().0, "density");
    }
}
