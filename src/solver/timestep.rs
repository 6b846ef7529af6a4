//! The critical time step of Hertzian DEM (the Rayleigh-wave time) and PFC-style density
//! scaling to a target step.

use crate::material::Material;
use serde::{Deserialize, Serialize};

/// How the time step is chosen.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum TimeStep {
    /// dt = safety × min_i T_R(i), recomputed whenever particles change.
    Safety(f64),
    /// A fixed dt (s).
    Fixed(f64),
}

impl Default for TimeStep {
    fn default() -> Self {
        TimeStep::Safety(0.2)
    }
}

/// Rayleigh time T_R = π r √(ρ s / G) / (0.1631 ν + 0.8766) (s) of a sphere of radius `r`
/// (m) whose inertia is scaled by `mass_scale` (Li et al. 2005; `references.md`).
pub fn rayleigh_time(r: f64, material: &Material, mass_scale: f64) -> f64 {
    std::f64::consts::PI * r * (material.density * mass_scale / material.shear_modulus).sqrt()
        / (0.1631 * material.poisson_ratio + 0.8766)
}

/// The inertial-mass factor s ≥ 1 that raises a particle's `safety` × T_R to at least
/// `target_dt` (s). T_R grows as √s, so s = (target / (safety T_R))².
pub fn density_scale_for(target_dt: f64, safety: f64, r: f64, material: &Material) -> f64 {
    let dt = safety * rayleigh_time(r, material, 1.0);
    (target_dt / dt).powi(2).max(1.0)
}

/// The stability limit 2/ω_max (s) of particles whose contacts have summed stiffness
/// `k_sum` (N/m, one value per particle in store order), with ω_max² bounded by
/// max_i 2 `k_sum[i]` / m_i (Gershgorin on M⁻¹K; exact for an isolated pair of equal
/// spheres), m_i the inertial mass. Infinite without contacts.
pub fn contact_stability_limit(
    k_sum: impl IntoIterator<Item = f64>,
    particles: &crate::particles::ParticleStore,
) -> f64 {
    let omega2 = k_sum
        .into_iter()
        .enumerate()
        .map(|(i, k)| contact_omega2(k, particles.inertial_mass(i)))
        .fold(0.0, f64::max);
    limit_of_omega2(omega2)
}

/// One particle's Gershgorin bound on ω² (1/s²): 2 `k_sum` / m, its contacts' summed
/// normal stiffness `k_sum` (N/m) over its inertial mass `inertial_mass` (kg).
#[inline]
pub fn contact_omega2(k_sum: f64, inertial_mass: f64) -> f64 {
    2.0 * k_sum / inertial_mass
}

/// The stability limit 2/ω_max (s) of the largest contact frequency squared `omega2`
/// (1/s²): infinite when nothing is in contact.
pub fn limit_of_omega2(omega2: f64) -> f64 {
    if omega2 > 0.0 {
        2.0 / omega2.sqrt()
    } else {
        f64::INFINITY
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quartz_2mm_matches_reference() {
        // references.md: T_R = 1.0535e-6 s for a 2 mm quartz sphere.
        let quartz = Material::new(28e9, 0.25, 2650.0);
        let t = rayleigh_time(1e-3, &quartz, 1.0);
        assert!((t / 1.0535e-6 - 1.0).abs() < 1e-4, "{t}");
    }

    #[test]
    fn scaling_reaches_target() {
        let quartz = Material::new(28e9, 0.25, 2650.0);
        let s = density_scale_for(1e-6, 0.2, 1e-5, &quartz);
        let dt = 0.2 * rayleigh_time(1e-5, &quartz, s);
        assert!((dt / 1e-6 - 1.0).abs() < 1e-12);
        assert_eq!(density_scale_for(1e-9, 0.2, 1e-3, &quartz), 1.0);
    }
}
