//! The average stress tensor of each particle from its contact forces, its principal
//! stresses and directions, and the octahedral shear stress of the paper's eq. (2).
//!
//! σ_ij = −(1/V) Σ_c x_i^c F_j^c, symmetrised, where F^c is the force *on* the particle at
//! contact c, V = (4/3) π r³ and x^c = l n^c runs from the centre to the point where the
//! force acts. The minus sign makes compression positive, the geomechanics convention
//! of the paper. Where along the normal the force acts, the lever l, is a [`Lever`]:
//!
//! * [`Lever::Surface`] (default), l = r: the undeformed surface, the average stress
//!   theorem with lever and volume in the undeformed configuration; diametral loading
//!   gives exactly q = 0.9003 F/d² (eq. 3) at any overlap.
//! * [`Lever::MidOverlap`], l = max(r − δ/2, 0): the contact point of PFC3D's
//!   force–displacement law, at the middle of the overlap δ, which is where the paper's
//!   stress tensors came from ("the stress tensor function within PFC3D"). For two
//!   spheres of one material it is also the centre of the Hertz contact plane, since
//!   each surface gives way by δ/2. A sphere squeezed between two diametral forces F
//!   has q = 0.9003 (F/d²)(1 − δ/(2r)), eq. (3) less 0.7 % at failure in the silica
//!   single-particle test. Along the line of centres the overlap is the segment from
//!   the sphere's near surface to δ − r beyond its centre, clipped at its far surface:
//!   its middle is r − δ/2 from the centre until δ = 2r, and the centre itself once the
//!   sphere lies wholly inside its neighbour or a wall. So a fine pressed in by its
//!   diameter or more feels no stress from that contact; r − δ/2 unclipped would put
//!   the force outside the fine, on its far side, and stress it the more the deeper it
//!   sinks.
//!
//! The two differ by δ/(2r), which is small for ordinary contacts and large only for
//! fines squeezed deep into larger neighbours: with the surface lever such a fine is
//! stressed as if its neighbour only touched its surface. On seed 3's path the
//! mid-overlap lever carried the density-scaled silica run past the 19 MPa cascade of
//! the surface lever (`docs/results.md`, "The stress lever"), and clipped at the
//! centre it carried that seed to 30 MPa (session 22); `scenarios/silica_sand_scaled.json`
//! sets it, and seeds 1–4 of that file reach 30 MPa within the hour (session 23).

use crate::contacts::{ContactSource, Partner};
use crate::math::{Matrix, Vector};
use crate::particles::{sphere_volume, ParticleStore};
use serde::{Deserialize, Serialize};

/// Where a contact force acts on a particle for its average stress tensor: the lever l
/// of x^c = l n^c (module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Lever {
    /// l = r, the undeformed surface: exactly eq. (3) under diametral loading.
    #[default]
    Surface,
    /// l = max(r − δ/2, 0), the middle of the overlap δ: PFC3D's contact point, as in
    /// the paper, and the centre for a sphere wholly inside its neighbour (δ ≥ 2r).
    MidOverlap,
}

impl Lever {
    /// The lever (m) of a contact of overlap `overlap` (m) on a sphere of radius `r` (m),
    /// never negative: the middle of the overlap lies inside the sphere.
    #[inline]
    pub fn arm(self, r: f64, overlap: f64) -> f64 {
        match self {
            Lever::MidOverlap => (r - 0.5 * overlap).max(0.0),
            Lever::Surface => r,
        }
    }
}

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
/// (resized to the particle count), each force acting at `lever`. Only called when a
/// scene needs stresses.
pub fn particle_stresses(
    particles: &ParticleStore,
    contacts: &dyn ContactSource,
    lever: Lever,
    out: &mut Vec<Matrix>,
) {
    out.clear();
    out.resize(particles.len(), Matrix::zeros());
    contacts.for_each_contact(&mut |c| {
        let i = c.particle;
        let arm_i = lever.arm(particles.radius[i], c.overlap);
        out[i] -= (c.normal * arm_i) * c.force.transpose();
        if let Partner::Particle(j) = c.partner {
            // j sees −F at the arm −l_j n.
            let arm_j = lever.arm(particles.radius[j], c.overlap);
            out[j] -= (c.normal * arm_j) * c.force.transpose();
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

    /// Two diametral contacts of overlap δ seen through `particle_stresses`.
    fn diametral(r: f64, f: f64, overlap: f64, lever: Lever) -> Matrix {
        use crate::contacts::ContactRecord;
        let mut particles = ParticleStore::default();
        particles.push_with_mass(
            crate::particles::Sphere::at_rest(Vector::zeros(), r, 0),
            1e-6,
        );
        let contact = |normal: Vector, wall| ContactRecord {
            particle: 0,
            partner: Partner::Wall(wall),
            point: normal * (r - 0.5 * overlap),
            normal,
            overlap,
            force: -normal * f,
        };
        let contacts = vec![contact(Vector::z(), 0), contact(-Vector::z(), 1)];
        let mut out = Vec::new();
        particle_stresses(&particles, &contacts, lever, &mut out);
        out[0]
    }

    #[test]
    fn the_mid_overlap_lever_shortens_eq_3_by_half_the_overlap() {
        let (r, f, d) = (1e-3, 100.0, 2e-3);
        for overlap in [0.0, 1e-5, 3e-4] {
            let surface = octahedral_shear(&diametral(r, f, overlap, Lever::Surface));
            assert!(
                (surface / (f / (d * d)) - 0.900_316).abs() < 1e-6,
                "{surface}"
            );
            let mid = octahedral_shear(&diametral(r, f, overlap, Lever::MidOverlap));
            let expected = 0.900_316 * (f / (d * d)) * (1.0 - overlap / (2.0 * r));
            assert!(
                (mid / expected - 1.0).abs() < 1e-6,
                "δ = {overlap}: {mid} vs {expected}"
            );
        }
    }

    #[test]
    fn a_sphere_pressed_in_by_its_diameter_or_more_feels_no_stress_at_mid_overlap() {
        let (r, f) = (1e-5, 2.0);
        for depth in [2.0, 2.5, 40.0] {
            let pressed = diametral(r, f, depth * r, Lever::MidOverlap);
            assert!(
                pressed.norm() < 1e-9 * f / (r * r),
                "δ = {depth} r: {pressed}"
            );
        }
        assert!(
            octahedral_shear(&diametral(r, f, 2.0 * r, Lever::Surface)) > 0.8 * f / (4.0 * r * r)
        );
    }

    #[test]
    fn the_mid_overlap_lever_is_the_middle_of_the_overlap_segment() {
        // A sphere of radius r at the origin and a neighbour of radius R whose centre
        // lies at −(r + R − δ) on the line of centres: both hold the segment
        // [−r, min(r, δ − r)], whose middle lies at −l, towards the neighbour.
        let (r, big): (f64, f64) = (1e-5, 1e-3);
        for depth in [0.0, 0.3, 1.0, 1.9, 2.0, 3.0, 50.0] {
            let overlap = depth * r;
            let far_end = (overlap - r).min(r);
            let middle = 0.5 * (far_end - r);
            let arm = Lever::MidOverlap.arm(r, overlap);
            assert!((arm + middle).abs() < 1e-12 * r, "δ = {depth} r: {arm}");
            assert!(Lever::MidOverlap.arm(big, overlap) > 0.0);
        }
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
