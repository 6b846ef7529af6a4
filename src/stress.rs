//! The average stress tensor of each particle from its contact forces, its principal
//! stresses and directions, and the octahedral shear stress of the paper's eq. (2).
//!
//! σ_ij = −(1/V) Σ_c x_i^c F_j^c, symmetrised, where F^c is the force *on* the particle at
//! contact c and x^c = r n^c runs from the centre to the contact point on the particle's
//! undeformed surface. The minus sign makes compression positive, the geomechanics
//! convention of the paper: a sphere squeezed between two diametral forces F has
//! σ_zz = 6F/(πd²) and q = 0.9003 F/d² (eq. 3).
//!
//! Why the undeformed surface: V = (4/3) π r³ is the undeformed volume, and the average
//! stress theorem holds with positions and volume in the same configuration. Taking the
//! mid-overlap point instead mixes a deformed lever with the undeformed volume and
//! under-reports σ by δ/(2r): 0.7 % at failure in the silica single-particle test.

use crate::contacts::{ContactSource, Partner};
use crate::math::{Matrix, Vector};
use crate::particles::{sphere_volume, ParticleStore};

/// Principal stresses σ₁ ≥ σ₂ ≥ σ₃ (Pa, compression positive) and their unit directions.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PrincipalStress {
    /// σ₁ ≥ σ₂ ≥ σ₃ (Pa).
    pub values: [f64; 3],
    /// `directions[k]` is the unit eigenvector of `values[k]`.
    pub directions: [Vector; 3],
}

impl PrincipalStress {
    /// Eigen-decomposition of a symmetric stress tensor (nalgebra's `SymmetricEigen`).
    pub fn of(sigma: &Matrix) -> Self {
        let eig = sigma.symmetric_eigen();
        let mut order = [0usize, 1, 2];
        order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
        Self {
            values: order.map(|k| eig.eigenvalues[k]),
            directions: order.map(|k| eig.eigenvectors.column(k).into_owned()),
        }
    }

    /// Octahedral shear stress q = (1/3) √((σ₁−σ₂)² + (σ₂−σ₃)² + (σ₁−σ₃)²) (Pa), eq. (2).
    pub fn octahedral_shear(&self) -> f64 {
        let [s1, s2, s3] = self.values;
        ((s1 - s2).powi(2) + (s2 - s3).powi(2) + (s1 - s3).powi(2)).sqrt() / 3.0
    }

    /// Mean stress p = (σ₁ + σ₂ + σ₃)/3 (Pa).
    pub fn mean(&self) -> f64 {
        self.values.iter().sum::<f64>() / 3.0
    }
}

/// Octahedral shear stress of a symmetric tensor without an eigen-decomposition, through
/// the second deviatoric invariant: q = √(6 J₂)/3 = √(2 J₂/3) (Pa).
pub fn octahedral_shear(sigma: &Matrix) -> f64 {
    let p = sigma.trace() / 3.0;
    let dev = sigma - Matrix::identity() * p;
    // J₂ = ½ s:s, and (σ₁−σ₂)² + (σ₂−σ₃)² + (σ₁−σ₃)² = 6 J₂.
    let j2 = 0.5 * dev.component_mul(&dev).sum();
    (6.0 * j2).sqrt() / 3.0
}

/// Computes every particle's average stress tensor from a contact source into `out`
/// (resized to the particle count). Only called when a scene needs stresses.
pub fn particle_stresses(
    particles: &ParticleStore,
    contacts: &dyn ContactSource,
    out: &mut Vec<Matrix>,
) {
    out.clear();
    out.resize(particles.len(), Matrix::zeros());
    contacts.for_each_contact(&mut |c| {
        let i = c.particle;
        out[i] -= (c.normal * particles.radius[i]) * c.force.transpose();
        if let Partner::Particle(j) = c.partner {
            // j sees −F at the arm −r_j n.
            out[j] -= (c.normal * particles.radius[j]) * c.force.transpose();
        }
    });
    for (sigma, &r) in out.iter_mut().zip(&particles.radius) {
        let s = *sigma / sphere_volume(r);
        *sigma = (s + s.transpose()) * 0.5;
    }
}

/// The stress a single contact adds to a particle of radius `r` (Pa), for tests and
/// closed-form checks: −(x ⊗ F + F ⊗ x)/(2V).
pub fn contact_stress(arm: &Vector, force: &Vector, r: f64) -> Matrix {
    let s = arm * force.transpose() / sphere_volume(r);
    -(s + s.transpose()) * 0.5
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn diametral_loading_gives_eq_3() {
        let (r, f) = (1e-3, 100.0);
        let sigma = contact_stress(&(Vector::z() * r), &(-Vector::z() * f), r)
            + contact_stress(&(-Vector::z() * r), &(Vector::z() * f), r);
        let p = PrincipalStress::of(&sigma);
        let d = 2.0 * r;
        assert!((p.values[0] - 6.0 * f / (std::f64::consts::PI * d * d)).abs() < 1e-6);
        let ratio = p.octahedral_shear() / (f / (d * d));
        assert!((ratio - 0.900_316).abs() < 1e-6, "{ratio}");
        assert!((octahedral_shear(&sigma) - p.octahedral_shear()).abs() < 1e-6);
        assert!(p.directions[0].z.abs() > 1.0 - 1e-12);
    }

    #[test]
    fn hydrostatic_loading_has_no_shear() {
        let (r, f) = (1e-3, 100.0);
        let mut sigma = Matrix::zeros();
        for axis in [Vector::x(), Vector::y(), Vector::z()] {
            sigma += contact_stress(&(axis * r), &(-axis * f), r);
            sigma += contact_stress(&(-axis * r), &(axis * f), r);
        }
        assert!(octahedral_shear(&sigma) < 1e-9 * sigma.trace());
    }
}
