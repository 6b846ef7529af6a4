//! Verlet pair lists with a per-particle skin: the candidate pairs are found once by the
//! hierarchical grid and reused until some particle has moved farther than its skin.
//!
//! A pair (i, j) is listed when |x_i − x_j| < r_i + s_i + r_j + s_j. If no particle has
//! moved more than its own skin s since the build, no unlisted pair can touch, so the
//! list stays exact (the LIGGGHTS criterion, generalised to unequal skins).

use super::hgrid::{self, SearchStats};
use super::PairBlocks;
use crate::math::Vector;
use crate::parallel::{any_index, CHEAP_CHUNK};
use serde::{Deserialize, Serialize};

/// Candidate contact pairs and their tangential history.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct PairList {
    /// Candidate pairs (i, j), i < j, sorted.
    pub pairs: Vec<[u32; 2]>,
    /// Tangential displacement of each pair (m); empty when nothing has friction.
    pub history: Vec<Vector>,
    /// Stable particle ids of each pair at build time, to carry history across rebuilds
    /// in which particles are renumbered (breakage).
    keys: Vec<(u64, u64)>,
    reference: Vec<Vector>,
    reference_radius: Vec<f64>,
    skin: Vec<f64>,
    stats: SearchStats,
    builds: usize,
    /// The list cut into blocks, made on first use after a build (derived data: not
    /// saved, remade after a resume).
    #[serde(skip)]
    blocks: PairBlocks,
}

impl PairList {
    /// Whether any particle has used up its skin since the last build, by moving or by
    /// growing (radius expansion), or the particle set has changed size.
    pub fn is_stale(&self, position: &[Vector], radius: &[f64]) -> bool {
        !self.tracks(position.len())
            || any_index(position.len(), CHEAP_CHUNK, |i| {
                self.has_used_skin(i, &position[i], radius[i])
            })
    }

    /// Whether the list was built for `n` particles, so that [`Self::has_used_skin`]
    /// may be asked of each of them.
    pub fn tracks(&self, n: usize) -> bool {
        self.reference.len() == n
    }

    /// Whether particle `i`, now at `x` (m) with radius `r` (m), has moved or grown past
    /// its skin since the last build. `i` must be below the `n` that [`Self::tracks`].
    #[inline]
    pub fn has_used_skin(&self, i: usize, x: &Vector, r: f64) -> bool {
        let growth = r - self.reference_radius[i];
        let budget = self.skin[i] - growth.max(0.0);
        budget < 0.0 || (x - self.reference[i]).norm_squared() > budget * budget
    }

    /// Rebuilds the list. `skin[i]` is particle i's skin (m). Tangential history of pairs
    /// that persist (matched by particle id) is kept when `with_history`.
    pub fn rebuild(
        &mut self,
        position: &[Vector],
        radius: &[f64],
        id: &[u64],
        skin: &[f64],
        with_history: bool,
    ) {
        let old_keys = std::mem::take(&mut self.keys);
        let old_history = std::mem::take(&mut self.history);
        let search: Vec<f64> = radius.iter().zip(skin).map(|(r, s)| r + s).collect();
        self.stats = hgrid::find_pairs(position, &search, usize::MAX, &mut self.pairs);
        self.keys.clear();
        self.keys.extend(self.pairs.iter().map(|&[i, j]| {
            let (a, b) = (id[i as usize], id[j as usize]);
            (a.min(b), a.max(b))
        }));
        self.history = if with_history {
            super::carry_history(&old_keys, &old_history, &self.keys)
        } else {
            Vec::new()
        };
        self.reference.clear();
        self.reference.extend_from_slice(position);
        self.reference_radius.clear();
        self.reference_radius.extend_from_slice(radius);
        self.skin.clear();
        self.skin.extend_from_slice(skin);
        self.builds += 1;
        self.blocks = PairBlocks::default();
    }

    /// Makes the list's blocks of `block_particles` particles (see [`PairBlocks`]) unless
    /// they are already made for this list, particle count and size.
    pub fn update_blocks(&mut self, n_particles: usize, block_particles: usize) {
        if !self
            .blocks
            .matches(self.pairs.len(), n_particles, block_particles)
        {
            self.blocks = PairBlocks::build(&self.pairs, n_particles, block_particles);
        }
    }

    /// The list's blocks as of the last [`Self::update_blocks`].
    pub fn blocks(&self) -> &PairBlocks {
        &self.blocks
    }

    /// Number of candidate pairs.
    pub fn len(&self) -> usize {
        self.pairs.len()
    }

    /// Whether there are no candidate pairs.
    pub fn is_empty(&self) -> bool {
        self.pairs.is_empty()
    }

    /// Statistics of the last grid search.
    pub fn search_stats(&self) -> SearchStats {
        self.stats
    }

    /// How many times the list has been built.
    pub fn builds(&self) -> usize {
        self.builds
    }
}
