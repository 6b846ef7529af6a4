//! The particle store: one structure-of-arrays of spheres in f64, shared by every solver
//! variant and read by the crushing layer.

use crate::material::Material;
use crate::math::Vector;
use serde::{Deserialize, Serialize};

/// Index of a material in a scene's material table.
pub type MaterialId = usize;

/// The `family` of a particle that is not a fragment.
pub const NO_FAMILY: u64 = u64::MAX;

/// A single sphere, used to add particles to a [`ParticleStore`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sphere {
    /// Centre (m).
    pub position: Vector,
    /// Translational velocity (m/s).
    pub velocity: Vector,
    /// Angular velocity (rad/s).
    pub angular_velocity: Vector,
    /// Radius (m).
    pub radius: f64,
    /// Index into the material table.
    pub material: MaterialId,
}

impl Sphere {
    /// A sphere at rest.
    pub fn at_rest(position: Vector, radius: f64, material: MaterialId) -> Self {
        Self {
            position,
            velocity: Vector::zeros(),
            angular_velocity: Vector::zeros(),
            radius,
            material,
        }
    }
}

/// Spheres stored as parallel arrays. Index `i` of every array describes particle `i`.
///
/// Masses are true masses, from the material density; `mass_scale` ≥ 1 multiplies the
/// *inertial* mass and moment of inertia only (PFC-style density scaling), so gravity,
/// mass balance and momentum bookkeeping stay physical.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct ParticleStore {
    /// Centres (m).
    pub position: Vec<Vector>,
    /// Translational velocities (m/s).
    pub velocity: Vec<Vector>,
    /// Angular velocities (rad/s).
    pub angular_velocity: Vec<Vector>,
    /// Radii (m).
    pub radius: Vec<f64>,
    /// Material index of each particle.
    pub material: Vec<MaterialId>,
    /// True mass ρ (4/3) π r³ (kg).
    pub mass: Vec<f64>,
    /// Inertial-mass multiplier from density scaling (1 when off).
    pub mass_scale: Vec<f64>,
    /// Stable identifier, never reused within a scene.
    pub id: Vec<u64>,
    /// For a fragment, the id of the particle it came from (siblings share it);
    /// [`NO_FAMILY`] for an original particle.
    pub family: Vec<u64>,
    /// Simulated time at which the particle was created (s); 0 for original particles.
    pub birth: Vec<f64>,
    /// For a fragment, its centre's offset from its parent's centre at birth (m): with
    /// its siblings' it gives their initial overlaps.
    pub birth_offset: Vec<Vector>,
    /// For a fragment, the largest part of its initial overlap with a sibling that acts
    /// elastically (m); infinite unless an energy-capped release lowered it.
    pub sibling_allowance: Vec<f64>,
    next_id: u64,
}

impl ParticleStore {
    /// An empty store.
    pub fn new() -> Self {
        Self::default()
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.radius.len()
    }

    /// Whether the store is empty.
    pub fn is_empty(&self) -> bool {
        self.radius.is_empty()
    }

    /// Appends a sphere, computing its mass from `materials`, and returns its index.
    pub fn push(&mut self, sphere: Sphere, materials: &[Material]) -> usize {
        let mass = materials[sphere.material].sphere_mass(sphere.radius);
        self.push_with_mass(sphere, mass)
    }

    /// Appends a sphere with a given mass (kg), e.g. a fragment that takes exactly its
    /// share of its parent's mass, and returns its index.
    pub fn push_with_mass(&mut self, sphere: Sphere, mass: f64) -> usize {
        self.position.push(sphere.position);
        self.velocity.push(sphere.velocity);
        self.angular_velocity.push(sphere.angular_velocity);
        self.radius.push(sphere.radius);
        self.material.push(sphere.material);
        self.mass.push(mass);
        self.mass_scale.push(1.0);
        self.id.push(self.next_id);
        self.family.push(NO_FAMILY);
        self.birth.push(0.0);
        self.birth_offset.push(Vector::zeros());
        self.sibling_allowance.push(f64::INFINITY);
        self.next_id += 1;
        self.len() - 1
    }

    /// Removes each broken particle and appends its fragments (with their exact masses),
    /// born at `time` (s). Returns the new ids of each breakage's fragments, in order.
    pub fn apply_breakages(
        &mut self,
        breakages: &[crate::breakage::Breakage],
        time: f64,
    ) -> Vec<Vec<u64>> {
        let mut doomed: Vec<usize> = breakages.iter().map(|b| b.index).collect();
        doomed.sort_unstable_by(|a, b| b.cmp(a));
        doomed.dedup();
        for i in doomed {
            self.swap_remove(i);
        }
        breakages
            .iter()
            .map(|b| {
                // The offsets sum to zero, so the parent's centre is the fragments' mean.
                let centre = b.fragments.iter().map(|f| f.position).sum::<Vector>()
                    / b.fragments.len() as f64;
                b.fragments
                    .iter()
                    .map(|f| {
                        let sphere = Sphere {
                            position: f.position,
                            velocity: f.velocity,
                            angular_velocity: f.angular_velocity,
                            radius: f.radius,
                            material: f.material,
                        };
                        let i = self.push_with_mass(sphere, f.mass);
                        self.family[i] = b.id;
                        self.birth[i] = time;
                        self.birth_offset[i] = f.position - centre;
                        self.id[i]
                    })
                    .collect()
            })
            .collect()
    }

    /// Whether particles `i` and `j` are fragments of the same parent (siblings):
    /// original particles have no siblings.
    #[inline]
    pub fn are_siblings(&self, i: usize, j: usize) -> bool {
        self.family[i] == self.family[j] && self.family[i] != NO_FAMILY
    }

    /// The first particle whose position, velocity or spin is not finite, as a readable
    /// message naming it and the simulated `time` (s).
    pub fn check_finite(&self, time: f64) -> Result<(), String> {
        let finite = |v: &Vector| v.iter().all(|x| x.is_finite());
        match (0..self.len()).find(|&i| {
            !(finite(&self.position[i])
                && finite(&self.velocity[i])
                && finite(&self.angular_velocity[i]))
        }) {
            Some(i) => Err(format!(
                "particle {i} (id {}) has a non-finite state at t = {time:.6e} s",
                self.id[i]
            )),
            None => Ok(()),
        }
    }

    /// Removes particle `i` by moving the last particle into its slot (O(1)).
    pub fn swap_remove(&mut self, i: usize) {
        self.position.swap_remove(i);
        self.velocity.swap_remove(i);
        self.angular_velocity.swap_remove(i);
        self.radius.swap_remove(i);
        self.material.swap_remove(i);
        self.mass.swap_remove(i);
        self.mass_scale.swap_remove(i);
        self.id.swap_remove(i);
        self.family.swap_remove(i);
        self.birth.swap_remove(i);
        self.birth_offset.swap_remove(i);
        self.sibling_allowance.swap_remove(i);
    }

    /// Reorders the particles so that new index k holds old particle `order[k]`.
    /// `order` must be a permutation of 0..len.
    pub fn permute(&mut self, order: &[usize]) {
        fn apply<T: Copy>(v: &mut Vec<T>, order: &[usize]) {
            *v = order.iter().map(|&k| v[k]).collect();
        }
        apply(&mut self.position, order);
        apply(&mut self.velocity, order);
        apply(&mut self.angular_velocity, order);
        apply(&mut self.radius, order);
        apply(&mut self.material, order);
        apply(&mut self.mass, order);
        apply(&mut self.mass_scale, order);
        apply(&mut self.id, order);
        apply(&mut self.family, order);
        apply(&mut self.birth, order);
        apply(&mut self.birth_offset, order);
        apply(&mut self.sibling_allowance, order);
    }

    /// Inertial mass of particle `i`: true mass times the density-scaling factor (kg).
    #[inline]
    pub fn inertial_mass(&self, i: usize) -> f64 {
        self.mass[i] * self.mass_scale[i]
    }

    /// Moment of inertia of particle `i` about its centre, (2/5) m r², with scaling (kg m²).
    #[inline]
    pub fn inertia(&self, i: usize) -> f64 {
        0.4 * self.inertial_mass(i) * self.radius[i] * self.radius[i]
    }

    /// Total true mass (kg).
    pub fn total_mass(&self) -> f64 {
        self.mass.iter().sum()
    }

    /// Total solid volume Σ (4/3) π r³ (m³).
    pub fn solid_volume(&self) -> f64 {
        self.radius.iter().map(|&r| sphere_volume(r)).sum()
    }

    /// Total linear momentum Σ m v with inertial masses (kg m/s): the quantity the
    /// equations of motion conserve (equal to the true momentum without density scaling).
    pub fn momentum(&self) -> Vector {
        (0..self.len())
            .map(|i| self.velocity[i] * self.inertial_mass(i))
            .sum()
    }

    /// Translational plus rotational kinetic energy with inertial masses (J).
    pub fn kinetic_energy(&self) -> f64 {
        (0..self.len())
            .map(|i| {
                0.5 * self.inertial_mass(i) * self.velocity[i].norm_squared()
                    + 0.5 * self.inertia(i) * self.angular_velocity[i].norm_squared()
            })
            .sum()
    }
}

/// Volume of a sphere of radius `r`, (4/3) π r³ (m³).
#[inline]
pub fn sphere_volume(r: f64) -> f64 {
    4.0 / 3.0 * std::f64::consts::PI * r * r * r
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn push_computes_mass_and_ids() {
        let mats = [Material::new(28e9, 0.25, 2650.0)];
        let mut s = ParticleStore::new();
        s.push(Sphere::at_rest(Vector::zeros(), 1e-3, 0), &mats);
        s.push(Sphere::at_rest(Vector::x(), 2e-3, 0), &mats);
        assert_eq!(s.id, vec![0, 1]);
        assert!((s.mass[0] - 2650.0 * sphere_volume(1e-3)).abs() < 1e-18);
        s.swap_remove(0);
        assert_eq!(s.id, vec![1]);
        assert_eq!(s.len(), 1);
    }
}
