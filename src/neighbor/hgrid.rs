//! A hierarchical hash grid (Ogarko & Luding 2012) that finds all pairs of spheres whose
//! search radii overlap, in time that stays linear at size ratios of 1000:1.
//!
//! Level L has cubic cells of edge c_L = c₀ 2^L; each sphere lives in the finest level
//! whose cells are at least its search diameter. A sphere looks for partners in its own
//! level (half of the 27 cells around it) and in every coarser level (a box one coarse
//! cell wide), so small spheres never scan the crowd of other small spheres around a
//! large one, and large spheres never scan fine cells.

use super::KeyHasher;
use crate::math::Vector;
use crate::parallel::map_chunks;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::hash::BuildHasherDefault;

type CellMap = HashMap<u64, (u32, u32), BuildHasherDefault<KeyHasher>>;

/// One level: particles sorted by cell, and the range of each occupied cell.
struct Level {
    cell: f64,
    /// Largest search radius stored in this level (m).
    max_radius: f64,
    members: Vec<u32>,
    /// Centre and search radius of each member, in member order, so that a cell's
    /// candidates are read from consecutive memory.
    points: Vec<(Vector, f64)>,
    cells: CellMap,
}

/// Statistics of the last pair search, used to compare neighbour-search strategies.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct SearchStats {
    /// Number of levels used.
    pub levels: usize,
    /// Candidate pairs whose distance was tested.
    pub tested: usize,
    /// Pairs found (search radii overlapping).
    pub found: usize,
}

/// Packs integer cell coordinates into one key (21 bits each, offset to be positive).
#[inline]
pub(super) fn key(ix: i64, iy: i64, iz: i64) -> u64 {
    const OFF: i64 = 1 << 20;
    const MASK: u64 = (1 << 21) - 1;
    (((ix + OFF) as u64) & MASK)
        | ((((iy + OFF) as u64) & MASK) << 21)
        | ((((iz + OFF) as u64) & MASK) << 42)
}

/// The integer cell coordinate ⌊x / cell⌋. Written out because `f64::floor` is a libm
/// call on the x86-64 baseline (no SSE4.1), and the grid build makes millions of them.
#[inline]
pub(super) fn cell_of(x: f64, cell: f64) -> i64 {
    let q = x / cell;
    let t = q as i64;
    t - ((t as f64) > q) as i64
}

/// Particles per work item of the pair query: enough that a work item outweighs waking
/// a thread, few enough that two threads share a burst's 20,000 particles evenly.
const QUERY_CHUNK: usize = 2048;

/// Finds every pair (i, j), i < j, with |x_i − x_j| < a_i + a_j, where `a` are search
/// radii (m). Pairs are appended to `out` sorted by (i, j). `max_levels` limits the
/// hierarchy (1 gives a single-level grid with cells of twice the largest radius).
///
/// The query runs in parallel over chunks of particles; each pair is found exactly once
/// and the list is sorted, so it is the same for any thread count.
pub fn find_pairs(
    position: &[Vector],
    search_radius: &[f64],
    max_levels: usize,
    out: &mut Vec<[u32; 2]>,
) -> SearchStats {
    out.clear();
    let n = position.len();
    if n < 2 {
        return SearchStats::default();
    }
    let grid = Grid::build(position, search_radius, max_levels);
    let parts = map_chunks(n, QUERY_CHUNK, |range| grid.query(range));
    let mut stats = SearchStats {
        levels: grid.levels.len(),
        ..Default::default()
    };
    stats.tested = parts.iter().map(|(_, tested)| tested).sum();
    sort_by_particle(n, &parts, out);
    stats.found = out.len();
    stats
}

/// Writes the pairs of `parts` into `out` sorted by (i, j): counted into one range per
/// first particle i, then each range (a particle's few partners) sorted by j. O(pairs),
/// where a comparison sort of them all took a tenth of the search.
fn sort_by_particle(n: usize, parts: &[(Vec<[u32; 2]>, usize)], out: &mut Vec<[u32; 2]>) {
    let mut start = vec![0u32; n + 1];
    for &[i, _] in parts.iter().flat_map(|(pairs, _)| pairs) {
        start[i as usize + 1] += 1;
    }
    for k in 1..=n {
        start[k] += start[k - 1];
    }
    out.resize(start[n] as usize, [0, 0]);
    let mut next = start.clone();
    for &pair in parts.iter().flat_map(|(pairs, _)| pairs) {
        let slot = &mut next[pair[0] as usize];
        out[*slot as usize] = pair;
        *slot += 1;
    }
    for w in start.windows(2) {
        out[w[0] as usize..w[1] as usize].sort_unstable();
    }
}

/// The levels of the grid over one set of spheres.
struct Grid<'a> {
    position: &'a [Vector],
    search_radius: &'a [f64],
    levels: Vec<Level>,
    /// The level of each sphere.
    level_index: Vec<usize>,
}

impl<'a> Grid<'a> {
    fn build(position: &'a [Vector], search_radius: &'a [f64], max_levels: usize) -> Self {
        let (a_min, a_max) = search_radius
            .iter()
            .fold((f64::INFINITY, 0.0_f64), |(lo, hi), &a| {
                (lo.min(a), hi.max(a))
            });
        let span = (a_max / a_min).log2().ceil().max(0.0) as usize + 1;
        let n_levels = span.min(max_levels.max(1));
        // The coarsest level must hold the largest sphere: with fewer levels than the
        // size span, the finest cell grows accordingly.
        let coarsest = 2.0 * a_max;
        let c0 = coarsest / 2f64.powi(n_levels as i32 - 1);
        let level_of = |a: f64| -> usize {
            let l = ((2.0 * a / c0).log2().ceil()).max(0.0) as usize;
            l.min(n_levels - 1)
        };

        let mut levels: Vec<Level> = (0..n_levels)
            .map(|l| Level {
                cell: c0 * 2f64.powi(l as i32),
                max_radius: 0.0,
                members: Vec::new(),
                points: Vec::new(),
                cells: CellMap::default(),
            })
            .collect();
        let mut level_index = vec![0usize; position.len()];
        for (i, &a) in search_radius.iter().enumerate() {
            let l = level_of(a);
            level_index[i] = l;
            levels[l].members.push(i as u32);
            levels[l].max_radius = levels[l].max_radius.max(a);
        }
        let mut keyed: Vec<(u64, u32)> = Vec::new();
        for level in &mut levels {
            level.fill_cells(position, search_radius, &mut keyed);
        }
        Grid {
            position,
            search_radius,
            levels,
            level_index,
        }
    }

    /// The pairs found from the spheres of `range` (each pair is found from exactly one
    /// of its spheres), in the order found, and the number of candidates tested.
    fn query(&self, range: std::ops::Range<usize>) -> (Vec<[u32; 2]>, usize) {
        let mut found = Vec::new();
        let mut tested = 0;
        for i in range {
            let own = self.level_index[i];
            for (l, level) in self.levels.iter().enumerate().skip(own) {
                if !level.members.is_empty() {
                    tested += level.query(
                        i,
                        self.position[i],
                        self.search_radius[i],
                        l == own,
                        &mut found,
                    );
                }
            }
        }
        (found, tested)
    }
}

impl Level {
    /// Appends to `found` the pairs of sphere `i` (centre `xi`, search radius `ai`) with
    /// the members of this level, and returns the number of members tested.
    ///
    /// The search covers the cells within the reach ai + a_max of the level. In the
    /// sphere's own level only the half of them from its own cell on (lexicographically)
    /// are searched, and in its own cell only members of higher index: two overlapping
    /// spheres of one level each lie within the other's reach, so the pair is found from
    /// the one whose cell comes first, and only from it. That halves the own level's
    /// cells and so took a tenth off the search at the 43 MPa cascade (53,857 spheres).
    #[inline]
    fn query(
        &self,
        i: usize,
        xi: Vector,
        ai: f64,
        own_level: bool,
        found: &mut Vec<[u32; 2]>,
    ) -> usize {
        let reach = ai + self.max_radius;
        let c = self.cell;
        let lo = xi.map(|x| cell_of(x - reach, c));
        let hi = xi.map(|x| cell_of(x + reach, c));
        let home = xi.map(|x| cell_of(x, c));
        let mut tested = 0;
        let x0 = if own_level { home.x } else { lo.x };
        for ix in x0..=hi.x {
            let y0 = if own_level && ix == home.x {
                home.y
            } else {
                lo.y
            };
            for iy in y0..=hi.y {
                let home_row = own_level && ix == home.x && iy == home.y;
                let z0 = if home_row { home.z } else { lo.z };
                for iz in z0..=hi.z {
                    let Some(&(s, e)) = self.cells.get(&key(ix, iy, iz)) else {
                        continue;
                    };
                    let (s, e) = (s as usize, e as usize);
                    let home_cell = home_row && iz == home.z;
                    for (&j, &(xj, aj)) in self.members[s..e].iter().zip(&self.points[s..e]) {
                        let j = j as usize;
                        if home_cell && j <= i {
                            continue;
                        }
                        tested += 1;
                        let r = ai + aj;
                        if (xj - xi).norm_squared() < r * r {
                            found.push([i.min(j) as u32, i.max(j) as u32]);
                        }
                    }
                }
            }
        }
        tested
    }

    /// Sorts the level's members by cell and records each occupied cell's range.
    /// `keyed` is scratch space.
    fn fill_cells(
        &mut self,
        position: &[Vector],
        search_radius: &[f64],
        keyed: &mut Vec<(u64, u32)>,
    ) {
        let c = self.cell;
        keyed.clear();
        keyed.extend(self.members.iter().map(|&i| {
            let x = position[i as usize];
            (key(cell_of(x.x, c), cell_of(x.y, c), cell_of(x.z, c)), i)
        }));
        keyed.sort_unstable();
        self.cells.reserve(keyed.len());
        for (slot, &(_, i)) in self.members.iter_mut().zip(keyed.iter()) {
            *slot = i;
        }
        self.points.clear();
        self.points.extend(
            self.members
                .iter()
                .map(|&i| (position[i as usize], search_radius[i as usize])),
        );
        let mut start = 0;
        while start < keyed.len() {
            let kk = keyed[start].0;
            let mut end = start + 1;
            while end < keyed.len() && keyed[end].0 == kk {
                end += 1;
            }
            self.cells.insert(kk, (start as u32, end as u32));
            start = end;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn brute_force(x: &[Vector], a: &[f64]) -> Vec<[u32; 2]> {
        let mut v = Vec::new();
        for i in 0..x.len() {
            for j in i + 1..x.len() {
                if (x[i] - x[j]).norm() < a[i] + a[j] {
                    v.push([i as u32, j as u32]);
                }
            }
        }
        v
    }

    /// `n` centres on both sides of every axis in a 10 mm box, with log-uniform radii
    /// over `decades` decades from `smallest` (m).
    fn cloud(seed: u64, n: usize, smallest: f64, decades: f64) -> (Vec<Vector>, Vec<f64>) {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let x = (0..n)
            .map(|_| {
                (Vector::new(rng.random(), rng.random(), rng.random()) - Vector::repeat(0.5)) * 0.01
            })
            .collect();
        let a = (0..n)
            .map(|_| smallest * 10f64.powf(decades * rng.random::<f64>()))
            .collect();
        (x, a)
    }

    #[test]
    fn matches_brute_force_at_large_size_ratio() {
        let (x, a) = cloud(7, 1500, 1e-6, 3.0);
        let expected = brute_force(&x, &a);
        for levels in [1, 3, 64] {
            let mut got = Vec::new();
            let stats = find_pairs(&x, &a, levels, &mut got);
            assert_eq!(got, expected, "levels = {levels}");
            assert_eq!(stats.found, expected.len());
        }
    }

    /// Several query chunks, so pairs found from a later chunk's sphere with a partner in
    /// an earlier chunk (a coarser level) must land in their sorted place.
    #[test]
    fn chunked_query_matches_brute_force() {
        let n = 3 * QUERY_CHUNK + 100;
        let (x, a) = cloud(11, n, 1e-5, 2.0);
        let expected = brute_force(&x, &a);
        assert!(
            expected.len() > n,
            "too few pairs to test: {}",
            expected.len()
        );
        let mut got = Vec::new();
        let stats = find_pairs(&x, &a, usize::MAX, &mut got);
        assert_eq!(got, expected);
        assert!(stats.levels > 1 && stats.tested >= stats.found);
    }
}
