//! Particle–wall candidate lists: the particles within their skin of each wall, rebuilt
//! together with the pair list, so that a step evaluates only the particles near a wall
//! rather than every particle against every wall.

use crate::math::Vector;
use crate::particles::ParticleStore;
use crate::walls::Wall;
use serde::{Deserialize, Serialize};

/// Particles near each wall, with the tangential history of their contacts.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct WallList {
    /// Candidates (particle, wall), sorted by particle then wall.
    pub entries: Vec<[u32; 2]>,
    /// Tangential displacement of each candidate (m); empty when no wall has friction.
    pub history: Vec<Vector>,
    keys: Vec<(u64, u32)>,
    start: Vec<u32>,
    origin: Vec<Vector>,
    wall_skin: f64,
}

impl WallList {
    /// Whether a wall has moved farther than the wall skin since the last build.
    pub fn is_stale(&self, walls: &[Wall]) -> bool {
        walls.len() != self.origin.len()
            || walls
                .iter()
                .zip(&self.origin)
                .any(|(w, o)| (w.shape.origin() - o).norm() > self.wall_skin)
    }

    /// Rebuilds the candidates: particle i is listed for wall w when its gap is below
    /// s_i + `wall_skin`, so neither the particle moving by s_i nor the wall by
    /// `wall_skin` can bring an unlisted contact. History is matched by particle id.
    pub fn rebuild(
        &mut self,
        particles: &ParticleStore,
        skin: &[f64],
        wall_skin: f64,
        walls: &[Wall],
        with_history: bool,
    ) {
        let (position, radius, id) = (&particles.position, &particles.radius, &particles.id);
        let old_keys = std::mem::take(&mut self.keys);
        let old_history = std::mem::take(&mut self.history);
        self.entries.clear();
        self.start.clear();
        for i in 0..position.len() {
            self.start.push(self.entries.len() as u32);
            for (w, wall) in walls.iter().enumerate() {
                let near = wall
                    .shape
                    .touch(&position[i], radius[i])
                    .is_some_and(|t| t.overlap > -(skin[i] + wall_skin));
                if near {
                    self.entries.push([i as u32, w as u32]);
                }
            }
        }
        self.start.push(self.entries.len() as u32);
        self.keys.clear();
        self.keys
            .extend(self.entries.iter().map(|&[i, w]| (id[i as usize], w)));
        self.history = if with_history {
            super::carry_history(&old_keys, &old_history, &self.keys, |k| (k, 1.0))
        } else {
            Vec::new()
        };
        self.origin.clear();
        self.origin.extend(walls.iter().map(|w| w.shape.origin()));
        self.wall_skin = wall_skin;
    }

    /// Finds the candidates of the particles in `moved` (ascending, distinct) again from
    /// their present positions, keeping every other particle's, with the history of the
    /// candidates that persist. The walls have moved by some d_w ≤ `wall_skin` since the
    /// build and may move up to `wall_skin` from their build positions before one is
    /// stale, so a moved particle is listed for wall w when its gap is below
    /// s_i + `wall_skin` + d_w: still exact, as in [`Self::rebuild`]. History is kept
    /// when `with_history`.
    pub fn relist(
        &mut self,
        moved: &[usize],
        particles: &ParticleStore,
        skin: &[f64],
        walls: &[Wall],
        with_history: bool,
    ) {
        let drift: Vec<f64> = walls
            .iter()
            .zip(&self.origin)
            .map(|(w, o)| (w.shape.origin() - o).norm())
            .collect();
        let (position, radius, id) = (&particles.position, &particles.radius, &particles.id);
        self.history.resize(
            if with_history { self.entries.len() } else { 0 },
            Vector::zeros(),
        );
        for &i in moved {
            let old = self.range_of(i);
            let near: Vec<u32> = (0..walls.len() as u32)
                .filter(|&w| {
                    let reach = skin[i] + self.wall_skin + drift[w as usize];
                    walls[w as usize]
                        .shape
                        .touch(&position[i], radius[i])
                        .is_some_and(|t| t.overlap > -reach)
                })
                .collect();
            if with_history {
                let kept: Vec<Vector> = near
                    .iter()
                    .map(|&w| {
                        let c = old.clone().find(|&c| self.entries[c][1] == w);
                        c.map_or_else(Vector::zeros, |c| self.history[c])
                    })
                    .collect();
                self.history.splice(old.clone(), kept);
            }
            self.keys
                .splice(old.clone(), near.iter().map(|&w| (id[i], w)));
            self.entries
                .splice(old.clone(), near.iter().map(|&w| [i as u32, w]));
            let grown = near.len() as i64 - old.len() as i64;
            for start in &mut self.start[i + 1..] {
                *start = (*start as i64 + grown) as u32;
            }
        }
    }

    /// The candidate indices of particle `i`.
    #[inline]
    pub fn range_of(&self, i: usize) -> std::ops::Range<usize> {
        self.start[i] as usize..self.start[i + 1] as usize
    }

    /// Number of candidates.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::Material;
    use crate::particles::Sphere;
    use crate::walls::WallShape;

    #[test]
    fn a_relisted_particle_is_listed_for_a_wall_that_may_still_come_back() {
        // The floor has moved down by d since the build, within its skin w. It may yet
        // rise to w above its build position, d + w from where it is, while the particle
        // falls by its skin s: a particle relisted at a gap of s + w + d/2 can still
        // touch it before anything is stale, so it must be listed.
        let (r, s, w, d) = (1e-3, 1e-4, 5e-5, 4e-5);
        let materials = [Material::new(28e9, 0.25, 2650.0)];
        let mut p = ParticleStore::new();
        p.push(
            Sphere::at_rest(Vector::new(0.0, 0.0, r + 1e-3), r, 0),
            &materials,
        );
        let mut walls = vec![Wall::new(WallShape::Plane {
            point: Vector::zeros(),
            normal: Vector::z(),
        })];
        let mut list = WallList::default();
        list.rebuild(&p, &[s], w, &walls, false);
        assert!(list.is_empty());
        walls[0].shape.translate(&Vector::new(0.0, 0.0, -d));
        p.position[0].z = -d + r + s + w + 0.5 * d;
        list.relist(&[0], &p, &[s], &walls, false);
        assert!(!list.is_stale(&walls));
        assert_eq!(list.entries, vec![[0, 0]]);
        assert_eq!(list.range_of(0), 0..1);
        // Relisted from far off again, it leaves the list.
        p.position[0].z = 1e-2;
        list.relist(&[0], &p, &[s], &walls, false);
        assert!(list.is_empty() && list.range_of(0).is_empty());
    }
}
