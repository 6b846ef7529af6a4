//! Contact statistics by size (paper Figs 21 and the rank analysis): the fraction of
//! contacts between same-sized particles, and for each size rank the mean number of
//! contacts with equal-or-larger particles.

use crate::contacts::{ContactSource, Partner};
use crate::particles::ParticleStore;
use serde::{Deserialize, Serialize};

/// Two diameters within this relative difference count as the same size.
const SAME_SIZE: f64 = 0.01;

/// Contacts of one size rank.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RankContacts {
    /// The rank's diameter (m).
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
    /// Per size rank, largest first.
    pub ranks: Vec<RankContacts>,
}

fn same_size(a: f64, b: f64) -> bool {
    (a - b).abs() <= SAME_SIZE * a.max(b)
}

/// Computes the statistics from the current contacts.
pub fn contact_statistics(
    particles: &ParticleStore,
    contacts: &dyn ContactSource,
) -> ContactStatistics {
    let n = particles.len();
    let mut total = vec![0usize; n];
    let mut equal_or_larger = vec![0usize; n];
    let (mut count, mut same) = (0usize, 0usize);
    let r = &particles.radius;
    contacts.for_each_contact(&mut |c| {
        let Partner::Particle(j) = c.partner else {
            return;
        };
        let i = c.particle;
        count += 1;
        total[i] += 1;
        total[j] += 1;
        if same_size(r[i], r[j]) {
            same += 1;
            equal_or_larger[i] += 1;
            equal_or_larger[j] += 1;
        } else if r[j] > r[i] {
            equal_or_larger[i] += 1;
        } else {
            equal_or_larger[j] += 1;
        }
    });
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| r[b].total_cmp(&r[a]));
    let mut ranks: Vec<RankContacts> = Vec::new();
    let mut members: Vec<usize> = Vec::new();
    let flush = |members: &mut Vec<usize>, ranks: &mut Vec<RankContacts>| {
        if let Some(&first) = members.first() {
            let k = members.len() as f64;
            ranks.push(RankContacts {
                diameter: 2.0 * r[first],
                particles: members.len(),
                mean_contacts: members.iter().map(|&i| total[i]).sum::<usize>() as f64 / k,
                mean_equal_or_larger: members.iter().map(|&i| equal_or_larger[i]).sum::<usize>()
                    as f64
                    / k,
            });
        }
        members.clear();
    };
    for i in order {
        if members
            .first()
            .is_some_and(|&f| r[i] < r[f] * (1.0 - SAME_SIZE))
        {
            flush(&mut members, &mut ranks);
        }
        members.push(i);
    }
    flush(&mut members, &mut ranks);
    ContactStatistics {
        contacts: count,
        same_size_fraction: if count > 0 {
            same as f64 / count as f64
        } else {
            0.0
        },
        ranks,
    }
}
