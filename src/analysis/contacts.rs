//! Contact statistics by size (paper Figs 21 and the rank analysis): the fraction of
//! contacts between same-sized particles, the part of them between fragments of one
//! parent, and for each size class the mean number of contacts with equal-or-larger
//! particles.

use super::grading::{size_classes, SizeClasses};
use crate::contacts::{ContactSource, Partner};
use crate::particles::ParticleStore;
use serde::{Deserialize, Serialize};

/// Contacts of one size class.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RankContacts {
    /// The class's diameter (m): its largest particle's for a rank of the fragment
    /// ladder, the class centre d_max 2^{−k/3} for a graded sample.
    pub diameter: f64,
    /// Particles in the rank.
    pub particles: usize,
    /// Mean particle–particle contacts per particle.
    pub mean_contacts: f64,
    /// Mean contacts with particles of equal or larger size (the paper finds ≈ 2).
    pub mean_equal_or_larger: f64,
}

/// Contact statistics of a packing.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ContactStatistics {
    /// Particle–particle contacts.
    pub contacts: usize,
    /// Fraction of them between particles of the same size.
    pub same_size_fraction: f64,
    /// Fraction of them between fragments of one parent
    /// ([`ParticleStore::are_siblings`]): a breakage places its equal fragments
    /// overlapping, so these are same-size contacts that breakage itself made and that
    /// the release has not yet pulled apart.
    pub sibling_fraction: f64,
    /// Per size class ([`size_classes`]), largest first.
    pub ranks: Vec<RankContacts>,
}

/// Computes the statistics from the current contacts. Two particles are the same size
/// when they fall in one of the [`size_classes`]: one rank of the fragment ladder of a
/// monodisperse sample (sizes within 1 %), or one 2^{1/3} class of a graded sample.
pub fn contact_statistics(
    particles: &ParticleStore,
    contacts: &dyn ContactSource,
) -> ContactStatistics {
    let diameters: Vec<f64> = particles.radius.iter().map(|r| 2.0 * r).collect();
    let SizeClasses { classes, class_of } = size_classes(&diameters);
    let n = particles.len();
    let mut total = vec![0usize; n];
    let mut equal_or_larger = vec![0usize; n];
    let (mut count, mut same, mut siblings) = (0usize, 0usize, 0usize);
    contacts.for_each_contact(&mut |c| {
        let Partner::Particle(j) = c.partner else {
            return;
        };
        let i = c.particle;
        count += 1;
        total[i] += 1;
        total[j] += 1;
        // Classes are numbered largest first.
        let (ci, cj) = (class_of[i], class_of[j]);
        if ci == cj {
            same += 1;
        }
        if particles.are_siblings(i, j) {
            siblings += 1;
        }
        if cj <= ci {
            equal_or_larger[i] += 1;
        }
        if ci <= cj {
            equal_or_larger[j] += 1;
        }
    });
    let mut sums = vec![(0usize, 0usize); classes.len()];
    for i in 0..n {
        sums[class_of[i]].0 += total[i];
        sums[class_of[i]].1 += equal_or_larger[i];
    }
    let ranks = classes
        .iter()
        .zip(sums)
        .map(|(class, (all, larger))| {
            let k = class.count as f64;
            RankContacts {
                diameter: class.diameter,
                particles: class.count,
                mean_contacts: all as f64 / k,
                mean_equal_or_larger: larger as f64 / k,
            }
        })
        .collect();
    let fraction = |k: usize| {
        if count > 0 {
            k as f64 / count as f64
        } else {
            0.0
        }
    };
    ContactStatistics {
        contacts: count,
        same_size_fraction: fraction(same),
        sibling_fraction: fraction(siblings),
        ranks,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contacts::ContactRecord;
    use crate::math::Vector;
    use crate::particles::{Sphere, NO_FAMILY};

    fn packing(radii: &[f64]) -> ParticleStore {
        let mut p = ParticleStore::new();
        for (k, &r) in radii.iter().enumerate() {
            let at = Vector::new(k as f64 * 1e-2, 0.0, 0.0);
            p.push_with_mass(Sphere::at_rest(at, r, 0), 1.0);
        }
        p
    }

    fn touching(pairs: &[(usize, usize)]) -> Vec<ContactRecord> {
        pairs
            .iter()
            .map(|&(i, j)| ContactRecord {
                particle: i,
                partner: Partner::Particle(j),
                point: Vector::zeros(),
                normal: Vector::x(),
                overlap: 1e-6,
                force: Vector::zeros(),
            })
            .collect()
    }

    #[test]
    fn fragments_of_one_generation_are_the_same_size() {
        // A parent, two of its halves (2^{-1/3}) and a quarter (2^{-2/3}).
        let half = 1e-3 * 2f64.powf(-1.0 / 3.0);
        let p = packing(&[1e-3, half, half, 1e-3 * 2f64.powf(-2.0 / 3.0)]);
        let stats = contact_statistics(&p, &touching(&[(0, 1), (1, 2), (2, 3)]));
        assert_eq!(stats.contacts, 3);
        assert_eq!(stats.same_size_fraction, 1.0 / 3.0);
        let larger: Vec<f64> = stats.ranks.iter().map(|r| r.mean_equal_or_larger).collect();
        // The parent touches only a smaller half; each half touches the other half and
        // one of them the parent; the quarter touches a larger half.
        assert_eq!(larger, vec![0.0, 1.5, 1.0]);
        assert_eq!(stats.sibling_fraction, 0.0);
    }

    #[test]
    fn siblings_are_fragments_of_one_parent() {
        // Four halves: 0 and 1 from one parent, 2 from another, 3 an original grain
        // of the same size. Only the contact 0–1 is between siblings, though all four
        // contacts are between same-sized particles.
        let half = 1e-3 * 2f64.powf(-1.0 / 3.0);
        let mut p = packing(&[half, half, half, half]);
        p.family = vec![7, 7, 8, NO_FAMILY];
        let stats = contact_statistics(&p, &touching(&[(0, 1), (1, 2), (0, 2), (2, 3)]));
        assert_eq!(stats.same_size_fraction, 1.0);
        assert_eq!(stats.sibling_fraction, 0.25);
        // Two originals are never siblings, though both carry NO_FAMILY.
        p.family = vec![NO_FAMILY; 4];
        let stats = contact_statistics(&p, &touching(&[(0, 1), (2, 3)]));
        assert_eq!(stats.sibling_fraction, 0.0);
    }

    #[test]
    fn a_graded_sample_counts_same_size_by_class() {
        // Continuous sizes, no two within 1 %: 1.00 and 0.95 mm share the class centred
        // on d_max, 0.70 and 0.69 mm the one centred on d_max 2^{-2/3}.
        let p = packing(&[1.0e-3, 0.95e-3, 0.70e-3, 0.69e-3]);
        let stats = contact_statistics(&p, &touching(&[(0, 1), (1, 2), (2, 3), (0, 3)]));
        assert_eq!(stats.ranks.len(), 2);
        assert_eq!(stats.ranks[0].particles, 2);
        assert_eq!(stats.same_size_fraction, 0.5);
        let larger: Vec<f64> = stats.ranks.iter().map(|r| r.mean_equal_or_larger).collect();
        assert_eq!(larger, vec![1.0, 2.0]);
    }
}
