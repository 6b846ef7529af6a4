//! Neighbour search: a hierarchical hash grid builds Verlet pair lists with a skin,
//! rebuilt only when some particle has moved farther than its skin; particle–wall
//! candidate lists are rebuilt with them.

pub mod hgrid;
mod verlet;
mod wall_list;

pub use hgrid::SearchStats;
pub use verlet::PairList;
pub use wall_list::WallList;

use crate::math::Vector;
use std::collections::HashMap;
use std::hash::Hash;

/// The tangential history for `new_keys`, taken from the previous list where the same
/// contact (same key, i.e. the same particle ids) existed, zero elsewhere.
fn carry_history<K: Hash + Eq + Copy>(
    old_keys: &[K],
    old: &[Vector],
    new_keys: &[K],
) -> Vec<Vector> {
    let kept: HashMap<K, Vector> = old_keys
        .iter()
        .zip(old)
        .filter(|(_, h)| h.norm_squared() > 0.0)
        .map(|(k, h)| (*k, *h))
        .collect();
    new_keys
        .iter()
        .map(|k| kept.get(k).copied().unwrap_or_else(Vector::zeros))
        .collect()
}
