//! A hierarchical hash grid (Ogarko & Luding 2012) that finds all pairs of spheres whose
//! search radii overlap, in time that stays linear at size ratios of 1000:1.
//!
//! Level L has cubic cells of edge c_L = c₀ 2^L; each sphere lives in the finest level
//! whose cells are at least its search diameter. A sphere looks for partners in its own
//! level (27 cells) and in every coarser level (a box one coarse cell wide), so small
//! spheres never scan the crowd of other small spheres around a large one, and large
//! spheres never scan fine cells.

use super::KeyHasher;
use crate::math::Vector;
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
fn key(ix: i64, iy: i64, iz: i64) -> u64 {
    const OFF: i64 = 1 << 20;
    const MASK: u64 = (1 << 21) - 1;
    (((ix + OFF) as u64) & MASK)
        | ((((iy + OFF) as u64) & MASK) << 21)
        | ((((iz + OFF) as u64) & MASK) << 42)
}

/// The integer cell coordinate ⌊x / cell⌋. Written out because `f64::floor` is a libm
/// call on the x86-64 baseline (no SSE4.1), and the grid build makes millions of them.
#[inline]
fn cell_of(x: f64, cell: f64) -> i64 {
    let q = x / cell;
    let t = q as i64;
    t - ((t as f64) > q) as i64
}

/// Finds every pair (i, j), i < j, with |x_i − x_j| < a_i + a_j, where `a` are search
/// radii (m). Pairs are appended to `out` sorted by (i, j). `max_levels` limits the
/// hierarchy (1 gives a single-level grid with cells of twice the largest radius).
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
    let (a_min, a_max) = search_radius
        .iter()
        .fold((f64::INFINITY, 0.0_f64), |(lo, hi), &a| {
            (lo.min(a), hi.max(a))
        });
    let span = (a_max / a_min).log2().ceil().max(0.0) as usize + 1;
    let n_levels = span.min(max_levels.max(1));
    // The coarsest level must hold the largest sphere: with fewer levels than the size
    // span, the finest cell grows accordingly.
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
            cells: CellMap::default(),
        })
        .collect();
    let mut level_index = vec![0usize; n];
    for i in 0..n {
        let l = level_of(search_radius[i]);
        level_index[i] = l;
        levels[l].members.push(i as u32);
        levels[l].max_radius = levels[l].max_radius.max(search_radius[i]);
    }
    let mut keyed: Vec<(u64, u32)> = Vec::new();
    for level in &mut levels {
        let c = level.cell;
        keyed.clear();
        keyed.extend(level.members.iter().map(|&i| {
            let x = position[i as usize];
            (key(cell_of(x.x, c), cell_of(x.y, c), cell_of(x.z, c)), i)
        }));
        keyed.sort_unstable();
        level.cells.reserve(keyed.len());
        for (slot, &(_, i)) in level.members.iter_mut().zip(&keyed) {
            *slot = i;
        }
        let mut start = 0;
        while start < keyed.len() {
            let kk = keyed[start].0;
            let mut end = start + 1;
            while end < keyed.len() && keyed[end].0 == kk {
                end += 1;
            }
            level.cells.insert(kk, (start as u32, end as u32));
            start = end;
        }
    }

    let mut stats = SearchStats {
        levels: n_levels,
        ..Default::default()
    };
    for i in 0..n {
        let (xi, ai) = (position[i], search_radius[i]);
        for level in &levels[level_index[i]..] {
            if level.members.is_empty() {
                continue;
            }
            let same_level = std::ptr::eq(level, &levels[level_index[i]]);
            let reach = ai + level.max_radius;
            let c = level.cell;
            let lo = [
                cell_of(xi.x - reach, c),
                cell_of(xi.y - reach, c),
                cell_of(xi.z - reach, c),
            ];
            let hi = [
                cell_of(xi.x + reach, c),
                cell_of(xi.y + reach, c),
                cell_of(xi.z + reach, c),
            ];
            for ix in lo[0]..=hi[0] {
                for iy in lo[1]..=hi[1] {
                    for iz in lo[2]..=hi[2] {
                        let Some(&(s, e)) = level.cells.get(&key(ix, iy, iz)) else {
                            continue;
                        };
                        for &j in &level.members[s as usize..e as usize] {
                            let j = j as usize;
                            if same_level && j <= i {
                                continue;
                            }
                            stats.tested += 1;
                            let r = ai + search_radius[j];
                            if (position[j] - xi).norm_squared() < r * r {
                                out.push(if i < j {
                                    [i as u32, j as u32]
                                } else {
                                    [j as u32, i as u32]
                                });
                            }
                        }
                    }
                }
            }
        }
    }
    out.sort_unstable();
    stats.found = out.len();
    stats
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

    #[test]
    fn matches_brute_force_at_large_size_ratio() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let n = 1500;
        let x: Vec<Vector> = (0..n)
            .map(|_| {
                (Vector::new(rng.random(), rng.random(), rng.random()) - Vector::repeat(0.5)) * 0.01
            })
            .collect();
        // Log-uniform radii over three decades, centres on both sides of every axis.
        let a: Vec<f64> = (0..n)
            .map(|_| 1e-6 * 10f64.powf(3.0 * rng.random::<f64>()))
            .collect();
        let expected = brute_force(&x, &a);
        for levels in [1, 3, 64] {
            let mut got = Vec::new();
            let stats = find_pairs(&x, &a, levels, &mut got);
            assert_eq!(got, expected, "levels = {levels}");
            assert_eq!(stats.found, expected.len());
        }
    }
}
