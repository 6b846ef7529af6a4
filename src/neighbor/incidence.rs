//! The pairs each particle belongs to, in pair order (compressed rows): what lets the
//! contact loads be gathered per particle in parallel yet summed in exactly the order
//! of a serial pass over the pairs, so results stay bitwise identical for any thread
//! count.

/// For each particle, the indices of the pairs it belongs to, ascending, each tagged
/// with whether the particle is the pair's first or second member.
#[derive(Clone, Debug, Default)]
pub struct PairIncidence {
    /// `offsets[i]..offsets[i + 1]` indexes `entries` for particle `i`.
    offsets: Vec<u32>,
    /// `pair << 1 | second`.
    entries: Vec<u32>,
}

impl PairIncidence {
    /// Rebuilds the rows of `particles` particles from the pair list.
    pub fn rebuild(&mut self, pairs: &[[u32; 2]], particles: usize) {
        let mut offsets = std::mem::take(&mut self.offsets);
        offsets.clear();
        offsets.resize(particles + 1, 0);
        for pair in pairs {
            for &i in pair {
                offsets[i as usize + 1] += 1;
            }
        }
        for i in 0..particles {
            offsets[i + 1] += offsets[i];
        }
        let mut next: Vec<u32> = offsets[..particles].to_vec();
        self.entries.clear();
        self.entries.resize(2 * pairs.len(), 0);
        // Pairs are visited in order, so every row comes out ascending.
        for (k, pair) in pairs.iter().enumerate() {
            for (second, &i) in pair.iter().enumerate() {
                let slot = &mut next[i as usize];
                self.entries[*slot as usize] = (k as u32) << 1 | second as u32;
                *slot += 1;
            }
        }
        self.offsets = offsets;
    }

    /// Whether the rows were built for `particles` particles and `pairs` pairs.
    pub fn matches(&self, particles: usize, pairs: usize) -> bool {
        self.offsets.len() == particles + 1 && self.entries.len() == 2 * pairs
    }

    /// Forgets the rows (the pair list changed).
    pub fn clear(&mut self) {
        self.offsets.clear();
        self.entries.clear();
    }

    /// The pairs of particle `i`, ascending, as `(pair index, i is the first member)`.
    #[inline]
    pub fn of(&self, i: usize) -> impl Iterator<Item = (usize, bool)> + '_ {
        let range = self.offsets[i] as usize..self.offsets[i + 1] as usize;
        self.entries[range]
            .iter()
            .map(|&e| ((e >> 1) as usize, e & 1 == 0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_list_each_particles_pairs_in_pair_order() {
        let pairs = [[0, 2], [1, 2], [0, 1], [2, 3]];
        let mut inc = PairIncidence::default();
        inc.rebuild(&pairs, 5);
        let row = |i| inc.of(i).collect::<Vec<_>>();
        assert_eq!(row(0), [(0, true), (2, true)]);
        assert_eq!(row(1), [(1, true), (2, false)]);
        assert_eq!(row(2), [(0, false), (1, false), (3, true)]);
        assert_eq!(row(3), [(3, false)]);
        assert!(row(4).is_empty());
        assert!(inc.matches(5, 4) && !inc.matches(5, 3));
    }
}
