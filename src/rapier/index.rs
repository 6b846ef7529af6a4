//! A map from collider handles to grain indices, stored by the handle's arena slot: the
//! lookup runs for every candidate pair of every step (and in the pair filter hook),
//! where the hashing of a `HashMap` took 7 % of a perf profile of `crush bench --cases
//! variants2k`.

use rapier3d_f64::geometry::ColliderHandle;

/// Grain index of each collider handle, checked against the handle's generation.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct GrainIndex {
    /// Per arena slot: the generation of the handle stored there and its grain index.
    slots: Vec<Option<(u32, usize)>>,
}

impl GrainIndex {
    /// The grain of collider `c`, if it is one.
    #[inline]
    pub fn get(&self, c: ColliderHandle) -> Option<usize> {
        let (slot, generation) = c.into_raw_parts();
        match self.slots.get(slot as usize) {
            Some(Some((g, i))) if *g == generation => Some(*i),
            _ => None,
        }
    }

    /// Whether collider `c` is a grain.
    #[inline]
    pub fn contains(&self, c: ColliderHandle) -> bool {
        self.get(c).is_some()
    }

    /// Records that collider `c` is grain `i`.
    pub fn insert(&mut self, c: ColliderHandle, i: usize) {
        let (slot, generation) = c.into_raw_parts();
        let slot = slot as usize;
        if self.slots.len() <= slot {
            self.slots.resize(slot + 1, None);
        }
        self.slots[slot] = Some((generation, i));
    }

    /// Forgets collider `c`.
    pub fn remove(&mut self, c: ColliderHandle) {
        let (slot, generation) = c.into_raw_parts();
        if let Some(entry) = self.slots.get_mut(slot as usize) {
            if entry.is_some_and(|(g, _)| g == generation) {
                *entry = None;
            }
        }
    }
}
