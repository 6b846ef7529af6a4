//! When a particle breaks: the paper's octahedral shear stress, and the alternatives that
//! de Bono & McDowell (Géotechnique 2016) compared with it.

use crate::stress::PrincipalStress;
use serde::{Deserialize, Serialize};

/// √2/3: q/σ₁ for diametral loading (σ₂ = σ₃ = 0).
const Q_PER_MAJOR: f64 = std::f64::consts::SQRT_2 / 3.0;
/// 2√2/π = 0.9003: q/(F/d²) for diametral loading (eq. 3).
const Q_PER_CHARACTERISTIC: f64 = 2.0 * std::f64::consts::SQRT_2 / std::f64::consts::PI;

/// The stress measure compared with a particle's strength.
///
/// Every measure is scaled to equal q for a sphere compressed diametrically between two
/// platens, so one strength model, calibrated by single-particle tests (Fig. 1), serves
/// all criteria.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Criterion {
    /// Octahedral shear stress q, eq. (2) (the paper's criterion).
    #[default]
    OctahedralShear,
    /// Major principal stress σ₁, scaled by √2/3.
    MajorPrincipalStress,
    /// Mean stress p, scaled by √2.
    MeanStress,
    /// The largest contact force as the characteristic stress F/d², scaled by 0.9003.
    MaxContactForce,
}

impl Criterion {
    /// The criterion value (Pa) from a particle's principal stresses and the largest
    /// normal force on it (N), for diameter `d` (m).
    pub fn value(&self, principal: &PrincipalStress, max_contact_force: f64, d: f64) -> f64 {
        match self {
            Criterion::OctahedralShear => principal.octahedral_shear(),
            Criterion::MajorPrincipalStress => Q_PER_MAJOR * principal.values[0],
            Criterion::MeanStress => std::f64::consts::SQRT_2 * principal.mean(),
            Criterion::MaxContactForce => Q_PER_CHARACTERISTIC * max_contact_force / (d * d),
        }
    }

    /// Whether the criterion needs the largest contact force of each particle.
    pub fn needs_contact_forces(&self) -> bool {
        matches!(self, Criterion::MaxContactForce)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Vector;
    use crate::stress::contact_stress;

    #[test]
    fn all_criteria_agree_under_diametral_loading() {
        let (r, f) = (1e-3, 50.0);
        let sigma = contact_stress(&(Vector::z() * r), &(-Vector::z() * f), r)
            + contact_stress(&(-Vector::z() * r), &(Vector::z() * f), r);
        let p = PrincipalStress::of(&sigma);
        let q = p.octahedral_shear();
        for c in [
            Criterion::MajorPrincipalStress,
            Criterion::MeanStress,
            Criterion::MaxContactForce,
        ] {
            assert!((c.value(&p, f, 2.0 * r) / q - 1.0).abs() < 1e-12, "{c:?}");
        }
    }
}
