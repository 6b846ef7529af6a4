//! Verlet pair lists with a per-particle skin: the candidate pairs are found once by the
//! hierarchical grid and reused until some particle has moved farther than its skin.
//!
//! A pair (i, j) is listed when |x_i − x_j| < r_i + s_i + r_j + s_j. If no particle has
//! moved more than its own skin s since the build, no unlisted pair can touch, so the
//! list stays exact (the LIGGGHTS criterion, generalised to unequal skins).

use super::hgrid::{self, SearchStats};
use crate::math::Vector;
use std::collections::HashMap;

/// Candidate contact pairs, their tangential history, and the adjacency of each particle.
#[derive(Clone, Debug, Default)]
pub struct PairList {
    /// Candidate pairs (i, j), i < j, sorted.
    pub pairs: Vec<[u32; 2]>,
    /// Tangential displacement of each pair (m); empty when nothing has friction.
    pub history: Vec<Vector>,
    /// Stable particle ids of each pair at build time, to carry history across rebuilds
    /// in which particles are renumbered (breakage).
    keys: Vec<(u64, u64)>,
    /// For each particle, the indices of its pairs in increasing order (CSR layout).
    adjacency_start: Vec<u32>,
    adjacency: Vec<u32>,
    reference: Vec<Vector>,
    skin: Vec<f64>,
    stats: SearchStats,
    builds: usize,
}

impl PairList {
    /// Whether any particle has moved farther than its skin since the last build, or the
    /// particle set has changed size.
    pub fn is_stale(&self, position: &[Vector]) -> bool {
        position.len() != self.reference.len()
            || position
                .iter()
                .zip(&self.reference)
                .zip(&self.skin)
                .any(|((x, x0), s)| (x - x0).norm_squared() > s * s)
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
        let old: HashMap<(u64, u64), Vector> = if with_history {
            self.keys
                .iter()
                .zip(&self.history)
                .filter(|(_, h)| h.norm_squared() > 0.0)
                .map(|(k, h)| (*k, *h))
                .collect()
        } else {
            HashMap::new()
        };
        let search: Vec<f64> = radius.iter().zip(skin).map(|(r, s)| r + s).collect();
        self.stats = hgrid::find_pairs(position, &search, usize::MAX, &mut self.pairs);
        self.keys.clear();
        self.keys.extend(self.pairs.iter().map(|&[i, j]| {
            let (a, b) = (id[i as usize], id[j as usize]);
            (a.min(b), a.max(b))
        }));
        self.history.clear();
        if with_history {
            self.history.extend(
                self.keys
                    .iter()
                    .map(|k| old.get(k).copied().unwrap_or_else(Vector::zeros)),
            );
        }
        self.build_adjacency(position.len());
        self.reference.clear();
        self.reference.extend_from_slice(position);
        self.skin.clear();
        self.skin.extend_from_slice(skin);
        self.builds += 1;
    }

    fn build_adjacency(&mut self, n: usize) {
        let mut count = vec![0u32; n + 1];
        for &[i, j] in &self.pairs {
            count[i as usize + 1] += 1;
            count[j as usize + 1] += 1;
        }
        for k in 1..=n {
            count[k] += count[k - 1];
        }
        self.adjacency.clear();
        self.adjacency.resize(2 * self.pairs.len(), 0);
        let mut fill = count.clone();
        // Pairs are visited in increasing index, so each particle's list is sorted: the
        // summation order of forces is then the same whatever the thread count.
        for (k, &[i, j]) in self.pairs.iter().enumerate() {
            for p in [i as usize, j as usize] {
                self.adjacency[fill[p] as usize] = k as u32;
                fill[p] += 1;
            }
        }
        self.adjacency_start = count;
    }

    /// The pair indices of particle `i`, in increasing order.
    #[inline]
    pub fn pairs_of(&self, i: usize) -> &[u32] {
        let (s, e) = (
            self.adjacency_start[i] as usize,
            self.adjacency_start[i + 1] as usize,
        );
        &self.adjacency[s..e]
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
