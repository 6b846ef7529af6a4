//! Sample preparation: random sequential insertion of non-overlapping spheres into a
//! cylinder, and radius expansion (Itasca 2005) to a dense packing.

use crate::math::Vector;
use rand::Rng;
use std::collections::HashMap;
use thiserror::Error;

/// Why a packing could not be made.
#[derive(Debug, Error, PartialEq)]
pub enum PackingError {
    /// Random insertion gave up: the region is too full for the requested spheres.
    #[error("could place only {placed} of {requested} spheres after {attempts} attempts: the region is too small for this solid fraction")]
    TooDense {
        /// Spheres placed.
        placed: usize,
        /// Spheres requested.
        requested: usize,
        /// Attempts made.
        attempts: usize,
    },
}

/// A vertical cylindrical region r ≤ `radius`, `z_min` ≤ z ≤ `z_max` (m), axis through
/// the origin along z.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CylinderRegion {
    /// Radius (m).
    pub radius: f64,
    /// Bottom (m).
    pub z_min: f64,
    /// Top (m).
    pub z_max: f64,
}

impl CylinderRegion {
    /// Volume π r² h (m³).
    pub fn volume(&self) -> f64 {
        std::f64::consts::PI * self.radius * self.radius * (self.z_max - self.z_min)
    }
}

/// Places spheres of the given radii, largest first, at uniformly random positions
/// entirely inside `region` without overlaps (random sequential addition). Returns the
/// centres in the order of `radii`.
pub fn insert_random<R: Rng>(
    radii: &[f64],
    region: &CylinderRegion,
    rng: &mut R,
) -> Result<Vec<Vector>, PackingError> {
    let r_max = radii.iter().copied().fold(0.0_f64, f64::max);
    let cell = 2.0 * r_max;
    let key = |x: &Vector| {
        (
            (x.x / cell).floor() as i64,
            (x.y / cell).floor() as i64,
            (x.z / cell).floor() as i64,
        )
    };
    let mut order: Vec<usize> = (0..radii.len()).collect();
    order.sort_by(|&a, &b| radii[b].total_cmp(&radii[a]));
    let mut grid: HashMap<(i64, i64, i64), Vec<usize>> = HashMap::new();
    let mut centre = vec![Vector::zeros(); radii.len()];
    let max_attempts = 2000 * radii.len().max(1);
    let mut attempts = 0;
    for (placed, &i) in order.iter().enumerate() {
        let r = radii[i];
        loop {
            attempts += 1;
            if attempts > max_attempts {
                return Err(PackingError::TooDense {
                    placed,
                    requested: radii.len(),
                    attempts,
                });
            }
            let rho = (region.radius - r) * rng.random::<f64>().sqrt();
            let phi = std::f64::consts::TAU * rng.random::<f64>();
            let z =
                region.z_min + r + (region.z_max - region.z_min - 2.0 * r) * rng.random::<f64>();
            let x = Vector::new(rho * phi.cos(), rho * phi.sin(), z);
            let (cx, cy, cz) = key(&x);
            let free = (-1..=1).all(|dx| {
                (-1..=1).all(|dy| {
                    (-1..=1).all(|dz| {
                        grid.get(&(cx + dx, cy + dy, cz + dz))
                            .is_none_or(|members| {
                                members
                                    .iter()
                                    .all(|&j| (centre[j] - x).norm() >= radii[j] + r)
                            })
                    })
                })
            });
            if free {
                centre[i] = x;
                grid.entry((cx, cy, cz)).or_default().push(i);
                break;
            }
        }
    }
    Ok(centre)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn inserted_spheres_do_not_overlap_and_stay_inside() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let radii: Vec<f64> = (0..400)
            .map(|k| 1e-3 * (0.5 + 0.5 * (k % 7) as f64 / 6.0))
            .collect();
        let region = CylinderRegion {
            radius: 15e-3,
            z_min: 0.0,
            z_max: 20e-3,
        };
        let x = insert_random(&radii, &region, &mut rng).unwrap();
        for i in 0..x.len() {
            assert!(x[i].xy().norm() + radii[i] <= region.radius + 1e-15);
            assert!(x[i].z - radii[i] >= region.z_min && x[i].z + radii[i] <= region.z_max);
            for j in 0..i {
                assert!((x[i] - x[j]).norm() >= radii[i] + radii[j]);
            }
        }
    }

    #[test]
    fn overfull_region_is_an_error_not_a_hang() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let region = CylinderRegion {
            radius: 3e-3,
            z_min: 0.0,
            z_max: 3e-3,
        };
        let err = insert_random(&[1e-3; 50], &region, &mut rng).unwrap_err();
        assert!(matches!(err, PackingError::TooDense { .. }));
    }
}
