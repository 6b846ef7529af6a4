//! Verlet pair lists with a per-particle skin: the candidate pairs are found once by the
//! hierarchical grid and reused until some particle has moved farther than its skin.
//!
//! A pair (i, j) is listed when |x_i − x_j| < r_i + s_i + r_j + s_j. If no particle has
//! moved more than its own skin s since the build, no unlisted pair can touch, so the
//! list stays exact (the LIGGGHTS criterion, generalised to unequal skins).

use super::hgrid::{self, SearchStats};
use super::PairBlocks;
use crate::math::Vector;
use crate::parallel::{any_index, map_chunks, CHEAP_CHUNK};
use serde::{Deserialize, Serialize};

/// References scanned per work item when a few particles are relisted: each costs a
/// distance test per relisted particle, a few ns.
const RELIST_CHUNK: usize = 16_384;

/// Candidate contact pairs and their tangential history.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct PairList {
    /// Candidate pairs (i, j), i < j, sorted.
    pub pairs: Vec<[u32; 2]>,
    /// Tangential displacement of each pair (m); empty when nothing has friction.
    pub history: Vec<Vector>,
    /// Stable particle ids of each pair, first particle first, to carry history across
    /// rebuilds in which particles are renumbered (the spatial sort, breakage) with the
    /// sign of the pair's new order.
    keys: Vec<(u64, u64)>,
    /// Whether `keys` are in pair order. Lists saved before they were (session 42)
    /// hold (smaller id, larger id); [`Self::orient_keys`] puts them in order.
    #[serde(default)]
    oriented: bool,
    reference: Vec<Vector>,
    reference_radius: Vec<f64>,
    skin: Vec<f64>,
    stats: SearchStats,
    builds: usize,
    /// Relistings of a few particles since the list was made ([`Self::relist`]).
    #[serde(default)]
    relists: usize,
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
        self.keys.extend(
            self.pairs
                .iter()
                .map(|&[i, j]| (id[i as usize], id[j as usize])),
        );
        // Keys of an older list that could not be put in order carry their history
        // unsigned, as the build that made them did.
        let frame = if self.oriented {
            |(a, b)| crate::contact_law::mindlin::spring_key(a, b)
        } else {
            unsigned_contact_of
        };
        self.oriented = true;
        self.history = if with_history {
            super::carry_history(&old_keys, &old_history, &self.keys, frame)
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

    /// Puts the keys of a list saved before they were kept in pair order into that
    /// order, from the ids `id` of the particles the list was made for. A rebuild's
    /// caller calls it before renumbering the particles; a relisting does it itself. When particles have been added or removed since
    /// (breakage), which pair holds which of its ids first cannot be told any more: the
    /// keys are left as they are, and the next rebuild carries their history unsigned,
    /// the rule of the build that saved them.
    pub fn orient_keys(&mut self, id: &[u64]) {
        if self.oriented || !self.tracks(id.len()) {
            return;
        }
        for (key, &[i, j]) in self.keys.iter_mut().zip(&self.pairs) {
            *key = (id[i as usize], id[j as usize]);
        }
        self.oriented = true;
    }

    /// Relists the particles in `moved` (ascending, distinct), each from where it is now:
    /// its reference becomes its present position `position[k]` and radius `radius[k]`,
    /// its skin becomes `skin(k)` (m), and its pairs are found again against every other
    /// particle's reference, while every other pair is kept as it is, in place. The pairs
    /// that persist keep their history when `with_history`.
    ///
    /// The list so stays what a build gives for each particle's own reference: (i, j)
    /// is listed when |x⁰_i − x⁰_j| < r⁰_i + s_i + r⁰_j + s_j. That is all the exactness
    /// argument of the module asks, since a particle still within its skin of x⁰ and
    /// one within its skin of its new x⁰ cannot touch unlisted. So when one fragment in
    /// flight has used its skin, the step costs a scan of the references and one pass
    /// over the list instead of a grid search of every particle (at the 43 MPa cascade
    /// of the scaled silica run, one particle had forced 86 of 120 builds, and at most
    /// 32 had forced 119).
    pub fn relist(
        &mut self,
        moved: &[usize],
        position: &[Vector],
        radius: &[f64],
        id: &[u64],
        skin: impl Fn(usize) -> f64,
        with_history: bool,
    ) {
        // The particles are numbered as at the last listing (a relisting renumbers
        // nothing), so an older list's keys can be put in order first.
        self.orient_keys(id);
        let mut is_moved = vec![false; self.reference.len()];
        for &k in moved {
            is_moved[k] = true;
            self.reference[k] = position[k];
            self.reference_radius[k] = radius[k];
            self.skin[k] = skin(k);
        }
        let found = self.pairs_of(moved, &is_moved);
        if !with_history {
            self.history.clear();
        } else if self.history.len() != self.pairs.len() {
            self.history.resize(self.pairs.len(), Vector::zeros());
        }
        let fresh = self.drop_lost_pairs(&found, &is_moved, with_history);
        let key_of = |[i, j]: [u32; 2]| (id[i as usize], id[j as usize]);
        self.insert_sorted(&fresh, key_of, with_history);
        self.relists += 1;
        self.blocks = PairBlocks::default();
    }

    /// The pairs of the particles in `moved` at their references, each once, sorted: one
    /// pass over the references for all of them, so that the store is read once, in
    /// chunks in parallel (the sort makes the result the same for any thread count).
    fn pairs_of(&self, moved: &[usize], is_moved: &[bool]) -> Vec<[u32; 2]> {
        let (x, r, s) = (&self.reference, &self.reference_radius, &self.skin);
        let centres: Vec<(usize, Vector, f64)> =
            moved.iter().map(|&k| (k, x[k], r[k] + s[k])).collect();
        let parts = map_chunks(x.len(), RELIST_CHUNK, |range| {
            let mut found = Vec::new();
            for j in range {
                let (xj, aj) = (x[j], r[j] + s[j]);
                for &(k, xk, ak) in &centres {
                    let a = ak + aj;
                    // A pair of two moved particles is found from its first one only.
                    let counted = j != k && (!is_moved[j] || k < j);
                    if (xj - xk).norm_squared() < a * a && counted {
                        found.push([k.min(j) as u32, k.max(j) as u32]);
                    }
                }
            }
            found
        });
        let mut found = parts.concat();
        found.sort_unstable();
        found
    }

    /// Removes the pairs of moved particles that are not in `found` (sorted), moving the
    /// pairs between them in blocks, and returns the found pairs that were not listed.
    fn drop_lost_pairs(
        &mut self,
        found: &[[u32; 2]],
        is_moved: &[bool],
        with_history: bool,
    ) -> Vec<[u32; 2]> {
        let mut fresh = Vec::new();
        let mut lost = Vec::new();
        let mut next = found.iter().copied().peekable();
        for (k, &pair) in self.pairs.iter().enumerate() {
            let [i, j] = pair.map(|x| x as usize);
            if !(is_moved[i] || is_moved[j]) {
                continue;
            }
            while let Some(f) = next.next_if(|&f| f < pair) {
                fresh.push(f);
            }
            if next.next_if_eq(&pair).is_none() {
                lost.push(k);
            }
        }
        fresh.extend(next);
        remove_at(&mut self.pairs, &lost);
        remove_at(&mut self.keys, &lost);
        if with_history {
            remove_at(&mut self.history, &lost);
        }
        fresh
    }

    /// Inserts `fresh` (sorted, none listed) into the sorted list with no history, moving
    /// the pairs between insertion points in blocks, from the back.
    fn insert_sorted(
        &mut self,
        fresh: &[[u32; 2]],
        key_of: impl Fn([u32; 2]) -> (u64, u64),
        with_history: bool,
    ) {
        let at: Vec<usize> = fresh
            .iter()
            .map(|f| self.pairs.partition_point(|p| p < f))
            .collect();
        let keys: Vec<(u64, u64)> = fresh.iter().map(|&f| key_of(f)).collect();
        insert_at(&mut self.pairs, &at, fresh);
        insert_at(&mut self.keys, &at, &keys);
        if with_history {
            insert_at(&mut self.history, &at, &vec![Vector::zeros(); fresh.len()]);
        }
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

    /// Each particle's skin (m) as of its last listing (a build or a relisting).
    pub fn skins(&self) -> &[f64] {
        &self.skin
    }

    /// How many times the list has been built.
    pub fn builds(&self) -> usize {
        self.builds
    }

    /// How many times a few particles have been relisted instead ([`Self::relist`]).
    pub fn relists(&self) -> usize {
        self.relists
    }
}

/// A key's contact with the history taken as it is: the rule of lists saved before the
/// keys kept the pair's order.
fn unsigned_contact_of((a, b): (u64, u64)) -> ((u64, u64), f64) {
    ((a.min(b), a.max(b)), 1.0)
}

/// Removes the items at `at` (ascending, distinct) from `v`, keeping the order.
fn remove_at<T: Copy>(v: &mut Vec<T>, at: &[usize]) {
    let mut kept = at.first().copied().unwrap_or(v.len());
    for (n, &k) in at.iter().enumerate() {
        let end = at.get(n + 1).copied().unwrap_or(v.len());
        v.copy_within(k + 1..end, kept);
        kept += end - k - 1;
    }
    v.truncate(kept);
}

/// Inserts the `items` so that each lands before the item now at its `at` (ascending),
/// moving every item at most once.
fn insert_at<T: Copy + Default>(v: &mut Vec<T>, at: &[usize], items: &[T]) {
    let old = v.len();
    v.resize(old + at.len(), T::default());
    let mut end = old;
    for (n, (&k, &item)) in at.iter().zip(items).enumerate().rev() {
        v.copy_within(k..end, k + n + 1);
        v[k + n] = item;
        end = k;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use std::collections::HashMap;

    /// Every pair within the sum of its search radii at the given references.
    fn expected(x: &[Vector], r: &[f64], s: &[f64]) -> Vec<[u32; 2]> {
        let mut v = Vec::new();
        for i in 0..x.len() {
            for j in i + 1..x.len() {
                if (x[i] - x[j]).norm() < r[i] + s[i] + r[j] + s[j] {
                    v.push([i as u32, j as u32]);
                }
            }
        }
        v
    }

    /// ξ is the second particle's displacement relative to the first. When a rebuild
    /// renumbers two particles in contact so that their order in the pair flips (the
    /// spatial sort, or a swap-remove at breakage), the same physical spring is the
    /// negated vector in the new pair's frame.
    #[test]
    fn a_pair_whose_order_flips_keeps_its_spring_with_the_sign_of_the_new_order() {
        let r = vec![1e-3, 1e-3, 1e-3];
        let s = vec![1e-4; 3];
        let x = vec![
            Vector::zeros(),
            Vector::new(1.9e-3, 0.0, 0.0),
            Vector::new(0.0, 5e-3, 0.0),
        ];
        let id = vec![10, 20, 30];
        let mut list = PairList::default();
        list.rebuild(&x, &r, &id, &s, true);
        assert_eq!(list.pairs, vec![[0, 1]]);
        let xi = Vector::new(0.0, 2e-7, -1e-7);
        list.history[0] = xi;
        // The same two spheres where they were, numbered the other way round, and a
        // third one moved in front of them.
        let x2 = vec![x[2], x[1], x[0]];
        let id2 = vec![30, 20, 10];
        list.rebuild(&x2, &r, &id2, &s, true);
        assert_eq!(list.pairs, vec![[1, 2]]);
        assert_eq!(list.history[0], -xi, "particle 20 is now first in the pair");
        // Back in the first order: the spring is the first vector again.
        list.rebuild(&x, &r, &id, &s, true);
        assert_eq!(list.history[0], xi);
        // A list saved before the keys kept the pair's order holds (smaller id, larger
        // id): here (10, 20) for its pair (20, 10).
        let x3 = vec![x[1], x[0], x[2]];
        let id3 = vec![20, 10, 30];
        list.rebuild(&x3, &r, &id3, &s, true);
        list.history[0] = xi;
        list.keys[0] = (10, 20);
        list.oriented = false;
        list.orient_keys(&id3);
        assert_eq!(list.keys[0], (20, 10));
        list.rebuild(&x, &r, &id, &s, true);
        assert_eq!(list.history[0], -xi, "(10, 20) after (20, 10)");
    }

    #[test]
    fn relisting_gives_the_list_a_build_gives_at_the_same_references() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let n = 400;
        let mut x: Vec<Vector> = (0..n)
            .map(|_| Vector::new(rng.random(), rng.random(), rng.random()) * 0.01)
            .collect();
        let r: Vec<f64> = (0..n).map(|_| 2e-4 + 6e-4 * rng.random::<f64>()).collect();
        let mut s: Vec<f64> = r.iter().map(|r| 0.1 * r).collect();
        let id: Vec<u64> = (0..n as u64).map(|k| 1000 + 7 * k).collect();
        let mut list = PairList::default();
        list.rebuild(&x, &r, &id, &s, true);
        // A distinct history on every pair, to follow it through the relistings.
        let mut history: HashMap<[u32; 2], Vector> = HashMap::new();
        for (k, (&pair, h)) in list.pairs.iter().zip(&mut list.history).enumerate() {
            *h = Vector::new(k as f64 + 1.0, 0.0, 0.0);
            history.insert(pair, *h);
        }
        let mut relisted = 0;
        for _ in 0..40 {
            // A particle and some of its listed partners, so that pairs of two moved
            // particles are relisted too.
            let k = rng.random_range(0..n as u32);
            let mut moved: Vec<usize> = list
                .pairs
                .iter()
                .filter(|p| p.contains(&k))
                .flat_map(|p| p.map(|i| i as usize))
                .take(6)
                .collect();
            moved.push(k as usize);
            moved.sort_unstable();
            moved.dedup();
            for &m in &moved {
                let step = Vector::new(rng.random(), rng.random(), rng.random());
                x[m] += (step - Vector::repeat(0.5)) * 2e-3;
                s[m] = 0.3 * r[m] * rng.random::<f64>();
            }
            list.relist(&moved, &x, &r, &id, |m| s[m], true);
            relisted += moved.len();
            assert_eq!(list.pairs, expected(&x, &r, &s));
            for (k, &[i, j]) in list.pairs.iter().enumerate() {
                let (a, b) = (id[i as usize], id[j as usize]);
                assert_eq!(list.keys[k], (a, b));
                let kept = history.get(&[i, j]).copied().unwrap_or_else(Vector::zeros);
                assert_eq!(list.history[k], kept, "history of ({i}, {j})");
            }
            history = list
                .pairs
                .iter()
                .copied()
                .zip(list.history.iter().copied())
                .collect();
        }
        assert!(relisted > 100 && list.relists() == 40);
        assert_eq!(list.history.len(), list.pairs.len());
    }
}
