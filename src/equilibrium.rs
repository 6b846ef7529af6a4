//! How close a packing is to static equilibrium: the unbalanced-force ratio of PFC and
//! YADE (`unbalancedForce()`), from the same contact records the stress computation
//! reads, so that it is the same measure on every solver variant.

use crate::contacts::{ContactSource, Partner};
use crate::math::Vector;
use crate::particles::ParticleStore;

/// The mean magnitude of the particles' resultant forces over the mean contact-force
/// magnitude (dimensionless):
///
/// R = (1/N) Σᵢ |Σ_c F_c,i + mᵢ g| / ((1/C) Σ_c |F_c|),
///
/// over the N particles and the C contacts of `contacts`, with `gravity` (m/s²) acting
/// on each particle's true mass. R is 0 in exact equilibrium and of order 1 when the
/// contact forces act on nothing that balances them; PFC and YADE take R below 0.01 or
/// so as static. Local damping is no force of the packing's and is left out.
///
/// Without contacts R is 0 if no gravity acts on the particles (nothing is unbalanced)
/// and infinite otherwise (they are falling).
///
/// ```
/// use rapier_crush::equilibrium::unbalanced_force_ratio;
/// use rapier_crush::{ContactRecord, ParticleStore, Partner, Sphere, Vector};
/// let mut p = ParticleStore::new();
/// p.push_with_mass(Sphere::at_rest(Vector::zeros(), 1e-3, 0), 1e-5);
/// // One wall pushes the sphere along +z and nothing pushes back.
/// let push = ContactRecord {
///     particle: 0,
///     partner: Partner::Wall(0),
///     point: Vector::new(0.0, 0.0, -1e-3),
///     normal: -Vector::z(),
///     overlap: 1e-6,
///     force: Vector::new(0.0, 0.0, 2.0),
/// };
/// assert_eq!(unbalanced_force_ratio(&p, &vec![push], Vector::zeros()), 1.0);
/// ```
pub fn unbalanced_force_ratio(
    particles: &ParticleStore,
    contacts: &dyn ContactSource,
    gravity: Vector,
) -> f64 {
    let n = particles.len();
    if n == 0 {
        return 0.0;
    }
    let mut resultant: Vec<Vector> = particles.mass.iter().map(|&m| m * gravity).collect();
    let (mut contact_sum, mut count) = (0.0_f64, 0_usize);
    contacts.for_each_contact(&mut |c| {
        resultant[c.particle] += c.force;
        if let Partner::Particle(j) = c.partner {
            resultant[j] -= c.force;
        }
        contact_sum += c.force.norm();
        count += 1;
    });
    let unbalanced = resultant.iter().map(Vector::norm).sum::<f64>() / n as f64;
    if count == 0 {
        return if unbalanced > 0.0 { f64::INFINITY } else { 0.0 };
    }
    unbalanced / (contact_sum / count as f64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contacts::ContactRecord;
    use crate::particles::Sphere;

    fn store(n: usize) -> ParticleStore {
        let mut p = ParticleStore::new();
        for k in 0..n {
            let x = Vector::new(2e-3 * k as f64, 0.0, 0.0);
            p.push_with_mass(Sphere::at_rest(x, 1e-3, 0), 1e-5);
        }
        p
    }

    fn contact(particle: usize, partner: Partner, force: Vector) -> ContactRecord {
        ContactRecord {
            particle,
            partner,
            point: Vector::zeros(),
            normal: Vector::x(),
            overlap: 1e-7,
            force,
        }
    }

    #[test]
    fn a_chain_squeezed_between_two_walls_is_balanced() {
        // wall 0 | 0 | 1 | wall 1, each contact carrying 3 N of compression along x.
        let f = Vector::new(3.0, 0.0, 0.0);
        let contacts = vec![
            contact(0, Partner::Wall(0), f),
            contact(0, Partner::Particle(1), -f),
            contact(1, Partner::Wall(1), -f),
        ];
        let r = unbalanced_force_ratio(&store(2), &contacts, Vector::zeros());
        assert_eq!(r, 0.0);
    }

    #[test]
    fn a_pair_pushed_apart_counts_the_force_on_both_particles() {
        // Each particle feels 3 N and nothing else: mean resultant 3 N over a mean
        // contact force of 3 N. Counting the partner's reaction is what makes it 1.
        let contacts = vec![contact(
            0,
            Partner::Particle(1),
            Vector::new(-3.0, 0.0, 0.0),
        )];
        let r = unbalanced_force_ratio(&store(2), &contacts, Vector::zeros());
        assert!((r - 1.0).abs() < 1e-15, "{r}");
    }

    #[test]
    fn a_sphere_resting_on_a_floor_balances_its_weight() {
        let p = store(1);
        let g = Vector::new(0.0, 0.0, -9.81);
        let weight = p.mass[0] * 9.81;
        let floor = vec![contact(0, Partner::Wall(0), Vector::new(0.0, 0.0, weight))];
        assert!(unbalanced_force_ratio(&p, &floor, g) < 1e-12);
        // Half the support leaves half the weight unbalanced: 0.5 W over 0.5 W.
        let half = vec![contact(
            0,
            Partner::Wall(0),
            Vector::new(0.0, 0.0, 0.5 * weight),
        )];
        assert!((unbalanced_force_ratio(&p, &half, g) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn without_contacts_only_gravity_unbalances() {
        let p = store(3);
        let none: Vec<ContactRecord> = Vec::new();
        assert_eq!(unbalanced_force_ratio(&p, &none, Vector::zeros()), 0.0);
        let falling = unbalanced_force_ratio(&p, &none, Vector::new(0.0, 0.0, -9.81));
        assert!(falling.is_infinite());
    }
}
