//! Neighbour search: a hierarchical hash grid builds Verlet pair lists with a skin,
//! rebuilt only when some particle has moved farther than its skin; particle–wall
//! candidate lists are rebuilt with them.

mod blocks;
mod crowd;
pub mod hgrid;
mod skin;
mod verlet;
mod wall_list;

pub use blocks::{PairBlocks, MIN_BLOCK_PARTICLES};
pub use crowd::SkinCap;
pub use hgrid::SearchStats;
pub(crate) use skin::SkinRule;
pub use verlet::PairList;
pub use wall_list::WallList;

use crate::math::Vector;
use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hash, Hasher};

/// A multiplicative hasher (as rustc's FxHash) for keys that are already well mixed
/// integers — packed cell coordinates, pairs of particle ids — where SipHash would
/// dominate the list build.
#[derive(Default)]
struct KeyHasher(u64);

impl Hasher for KeyHasher {
    fn finish(&self) -> u64 {
        self.0.rotate_left(29)
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(b as u64);
        }
    }
    fn write_u64(&mut self, k: u64) {
        self.0 = (self.0.rotate_left(26) ^ k).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    }
    fn write_u32(&mut self, k: u32) {
        self.write_u64(k as u64);
    }
}

/// The tangential history for `new_keys`, taken from the previous list where the same
/// contact (the same particle ids) existed, zero elsewhere. `frame` gives a key's
/// contact (the key both lists share) and the sign that turns the key's history into
/// that contact's own frame: a pair's ξ is its second particle's displacement relative
/// to its first, so when a rebuild renumbers the two the other way round, the same
/// spring is −ξ in the new pair.
fn carry_history<K: Hash + Eq + Copy>(
    old_keys: &[K],
    old: &[Vector],
    new_keys: &[K],
    frame: impl Fn(K) -> (K, f64),
) -> Vec<Vector> {
    // Sized up front: grown from empty, the map rehashed about log₂(pairs) times.
    let mut kept: HashMap<K, Vector, BuildHasherDefault<KeyHasher>> =
        HashMap::with_capacity_and_hasher(old_keys.len(), Default::default());
    kept.extend(
        old_keys
            .iter()
            .zip(old)
            .filter(|(_, h)| h.norm_squared() > 0.0)
            .map(|(&k, &h)| {
                let (contact, sign) = frame(k);
                (contact, h * sign)
            }),
    );
    new_keys
        .iter()
        .map(|&k| {
            let (contact, sign) = frame(k);
            kept.get(&contact).map_or_else(Vector::zeros, |&h| h * sign)
        })
        .collect()
}
