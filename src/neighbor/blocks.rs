//! The pair list cut into blocks of consecutive particles, so that the force loop can
//! run blocks in parallel and still add every particle's forces into its load in a
//! fixed order.
//!
//! Why blocks: a block owns the loads of its particles. Its pairs are those whose first
//! particle is in it; a pair whose second particle is in it too is scattered to both
//! loads at once, while the load stays in cache. A pair that reaches into a later block
//! is evaluated again by that block, before its own pairs, without keeping anything:
//! particles are in Morton order, so those pairs are few, and each particle's load is
//! then summed in ascending pair order, as one pass over the whole list would sum it,
//! whatever the threads and the size of the blocks.

/// The fewest particles per block the force loop uses. The sums do not depend on the
/// block size (see the module docs), only the speed: 1,024 makes three blocks of 2,600
/// particles for two threads, against one and a part with 2,048, and costs no more at
/// 12,000 particles (`docs/benchmarks.md`); 512 was 12 % slower there on one thread,
/// from the crossing pairs evaluated twice.
pub const MIN_BLOCK_PARTICLES: usize = 1024;

/// The blocks of a pair list sorted by first particle.
#[derive(Clone, Debug, Default)]
pub struct PairBlocks {
    /// Block b's pairs are `pair_start[b]..pair_start[b + 1]`.
    pair_start: Vec<usize>,
    /// The pairs whose second particle lies in a later block than the first, grouped by
    /// the block of the second particle and ascending within each group.
    crossing: Vec<u32>,
    /// The group of block b is `crossing[crossing_start[b]..crossing_start[b + 1]]`.
    crossing_start: Vec<usize>,
    n_particles: usize,
    block_particles: usize,
}

impl PairBlocks {
    /// The blocks of `block_particles` particles (at least 1) of `pairs` (each (i, j)
    /// with i < j, sorted) over `n_particles`.
    pub fn build(pairs: &[[u32; 2]], n_particles: usize, block_particles: usize) -> Self {
        let size = block_particles.max(1);
        let n_blocks = n_particles.div_ceil(size);
        let pair_start = (0..=n_blocks)
            .map(|b| pairs.partition_point(|&[i, _]| (i as usize) < b * size))
            .collect();
        let block_of = |k: u32| pairs[k as usize].map(|x| x as usize / size);
        let mut crossing: Vec<u32> = (0..pairs.len() as u32)
            .filter(|&k| {
                let [a, b] = block_of(k);
                a != b
            })
            .collect();
        // Stable, so that each group keeps the pair order.
        crossing.sort_by_key(|&k| block_of(k)[1]);
        let crossing_start = (0..=n_blocks)
            .map(|b| crossing.partition_point(|&k| block_of(k)[1] < b))
            .collect();
        Self {
            pair_start,
            crossing,
            crossing_start,
            n_particles,
            block_particles: size,
        }
    }

    /// Whether these are the blocks of `block_particles` particles of a list of
    /// `n_pairs` pairs over `n_particles`.
    pub fn matches(&self, n_pairs: usize, n_particles: usize, block_particles: usize) -> bool {
        self.n_particles == n_particles
            && self.block_particles == block_particles.max(1)
            && self.pair_start.last() == Some(&n_pairs)
    }

    /// Number of blocks.
    pub fn len(&self) -> usize {
        self.pair_start.len().saturating_sub(1)
    }

    /// Whether there are no blocks (no particles).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Block b's particles and pairs, as index ranges.
    pub fn block(&self, b: usize) -> (std::ops::Range<usize>, std::ops::Range<usize>) {
        let first = b * self.block_particles;
        let particles = first..(first + self.block_particles).min(self.n_particles);
        (particles, self.pair_start[b]..self.pair_start[b + 1])
    }

    /// Every pair that reaches from one block into a later one, grouped by the block it
    /// reaches into and ascending within each group.
    pub fn crossing(&self) -> impl Iterator<Item = usize> + '_ {
        self.crossing.iter().map(|&k| k as usize)
    }

    /// The pairs that reach from an earlier block into block b, ascending, each with its
    /// position in [`Self::crossing`].
    pub fn crossing_into(&self, b: usize) -> impl Iterator<Item = (usize, usize)> + '_ {
        (self.crossing_start[b]..self.crossing_start[b + 1]).map(|c| (c, self.crossing[c] as usize))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_pair_is_in_the_block_of_its_first_particle() {
        let b = MIN_BLOCK_PARTICLES as u32;
        let pairs = [
            [0, 1],
            [0, b],
            [1, 2 * b + 3],
            [2, b + 4],
            [3, 4],
            [b, b + 1],
            [b + 2, 2 * b],
            [b + 3, 2 * b + 2],
            [2 * b, 2 * b + 1],
        ];
        let n = 2 * MIN_BLOCK_PARTICLES + 5;
        let blocks = PairBlocks::build(&pairs, n, MIN_BLOCK_PARTICLES);
        assert!(blocks.matches(pairs.len(), n, MIN_BLOCK_PARTICLES));
        assert!(!blocks.matches(pairs.len(), n, 2 * MIN_BLOCK_PARTICLES));
        assert_eq!(blocks.len(), 3);
        assert_eq!(blocks.block(0), (0..MIN_BLOCK_PARTICLES, 0..5));
        assert_eq!(
            blocks.block(1),
            (MIN_BLOCK_PARTICLES..2 * MIN_BLOCK_PARTICLES, 5..8)
        );
        assert_eq!(blocks.block(2), (2 * MIN_BLOCK_PARTICLES..n, 8..9));
        // Grouped by the block they reach into, in pair order within each group.
        let into = |b| blocks.crossing_into(b).map(|(_, k)| k).collect::<Vec<_>>();
        assert_eq!(into(0), Vec::<usize>::new());
        assert_eq!(into(1), [1, 3]);
        assert_eq!(into(2), [2, 6, 7]);
        let positions = (0..3).flat_map(|b| blocks.crossing_into(b).map(|(c, _)| c));
        assert!(positions.eq(0..5));
        assert!(blocks.crossing().eq([1, 3, 2, 6, 7]));
    }
}
