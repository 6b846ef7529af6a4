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
            super::carry_history(&old_keys, &old_history, &self.keys)
        } else {
            Vec::new()
        };
        self.origin.clear();
        self.origin.extend(walls.iter().map(|w| w.shape.origin()));
        self.wall_skin = wall_skin;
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
