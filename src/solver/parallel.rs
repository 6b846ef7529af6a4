//! Chunked loops that run on rayon's pool with the `parallel` feature and serially
//! without it. Each chunk writes only its own slices, and every reduction happens in a
//! fixed order afterwards, so results are identical for any thread count.

/// Calls `f(first_index_of_a, a_chunk, b_chunk)` over matching chunks of `a` (length
/// `chunk_a`) and `b` (length `chunk_b`). `b` may be empty, in which case `f` receives
/// empty slices for it.
pub fn zip_chunks<A, B, F>(a: &mut [A], b: &mut [B], chunk_a: usize, chunk_b: usize, f: F)
where
    A: Send,
    B: Send,
    F: Fn(usize, &mut [A], &mut [B]) + Sync + Send,
{
    #[cfg(feature = "parallel")]
    {
        use rayon::prelude::*;
        if b.is_empty() {
            a.par_chunks_mut(chunk_a)
                .enumerate()
                .for_each(|(c, a)| f(c * chunk_a, a, &mut []));
        } else {
            a.par_chunks_mut(chunk_a)
                .zip(b.par_chunks_mut(chunk_b))
                .enumerate()
                .for_each(|(c, (a, b))| f(c * chunk_a, a, b));
        }
    }
    #[cfg(not(feature = "parallel"))]
    {
        if b.is_empty() {
            for (c, a) in a.chunks_mut(chunk_a).enumerate() {
                f(c * chunk_a, a, &mut []);
            }
        } else {
            for (c, (a, b)) in a.chunks_mut(chunk_a).zip(b.chunks_mut(chunk_b)).enumerate() {
                f(c * chunk_a, a, b);
            }
        }
    }
}
