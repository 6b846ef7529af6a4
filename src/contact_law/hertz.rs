//! Hertz's normal contact between elastic spheres, and the closed-form impact it implies.
//!
//! F_n = (4/3) E* √R* δ^{3/2}, with normal stiffness S_n = dF_n/dδ = 2 E* √(R* δ)
//! (Johnson, *Contact Mechanics*, §4.2; `references.md`).

/// Elastic normal force F_n = (4/3) E* √R* δ^{3/2} (N), for overlap δ ≥ 0 (m),
/// effective modulus E* (Pa) and effective radius R* (m).
#[inline]
pub fn normal_force(e_eff: f64, r_eff: f64, overlap: f64) -> f64 {
    4.0 / 3.0 * e_eff * (r_eff * overlap).sqrt() * overlap
}

/// Tangent normal stiffness S_n = 2 E* √(R* δ) (N/m).
#[inline]
pub fn normal_stiffness(e_eff: f64, r_eff: f64, overlap: f64) -> f64 {
    2.0 * e_eff * (r_eff * overlap).sqrt()
}

/// Elastic energy stored in a Hertz contact, (8/15) E* √R* δ^{5/2} (J).
#[inline]
pub fn elastic_energy(e_eff: f64, r_eff: f64, overlap: f64) -> f64 {
    8.0 / 15.0 * e_eff * r_eff.sqrt() * overlap.powf(2.5)
}

/// Closed-form peak values of an undamped, frictionless normal impact at approach
/// speed `v` (m/s) between bodies of effective mass `m_eff` (kg), radius `r_eff` (m)
/// and modulus `e_eff` (Pa).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HertzImpact {
    /// Maximum overlap δ_max = (15 m* v² / (16 E* √R*))^{2/5} (m).
    pub max_overlap: f64,
    /// Maximum force F_max = (4/3) E* √R* δ_max^{3/2} (N).
    pub max_force: f64,
    /// Contact duration t_c = 2.8683 (m*² / (R* E*² v))^{1/5} (s).
    pub duration: f64,
}

impl HertzImpact {
    /// Evaluates the closed form.
    pub fn new(m_eff: f64, r_eff: f64, e_eff: f64, v: f64) -> Self {
        let max_overlap = (15.0 * m_eff * v * v / (16.0 * e_eff * r_eff.sqrt())).powf(0.4);
        // Energy conservation gives dδ/dt = v √(1 − (δ/δ_max)^{5/2}); integrating from
        // 0 to δ_max and back gives t_c = 2 I δ_max / v with I the integral below.
        let duration = 2.0 * HERTZ_TIME_INTEGRAL * max_overlap / v;
        Self {
            max_overlap,
            max_force: normal_force(e_eff, r_eff, max_overlap),
            duration,
        }
    }
}

/// ∫₀¹ dx / √(1 − x^{5/2}) = √π Γ(7/5) / Γ(9/10) = 1.471637…, the dimensionless half
/// duration of a Hertz impact in units of δ_max / v.
pub const HERTZ_TIME_INTEGRAL: f64 = 1.471_637_6;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stiffness_is_derivative_of_force() {
        let (e, r, d) = (3.7e10, 1e-3, 2e-6);
        let h = 1e-12;
        let numeric = (normal_force(e, r, d + h) - normal_force(e, r, d - h)) / (2.0 * h);
        assert!((numeric / normal_stiffness(e, r, d) - 1.0).abs() < 1e-6);
    }

    #[test]
    fn duration_matches_textbook_prefactor() {
        // t_c = 2.868 (m*²/(R* E*² v))^{1/5} (references.md).
        let (m, r, e, v) = (1e-3, 2e-3, 5e10, 1.5);
        let t = HertzImpact::new(m, r, e, v).duration;
        let textbook = 2.868 * (m * m / (r * e * e * v)).powf(0.2);
        assert!((t / textbook - 1.0).abs() < 2e-4, "{t} vs {textbook}");
    }

    #[test]
    fn energy_at_peak_equals_kinetic_energy() {
        let (m, r, e, v) = (1e-3, 2e-3, 5e10, 1.5);
        let imp = HertzImpact::new(m, r, e, v);
        let stored = elastic_energy(e, r, imp.max_overlap);
        assert!((stored / (0.5 * m * v * v) - 1.0).abs() < 1e-12);
    }
}
