//! Chunked loops that run on rayon's pool with the `parallel` feature and serially
//! without it. Each chunk writes only its own slices, and every reduction happens in a
//! fixed order afterwards, so results are identical for any thread count.
//!
//! A time step makes several of these calls. Called from a thread outside the pool,
//! each one is handed to the pool's workers while the caller sleeps, two thread
//! wake-ups per call; an application that steps a solver should run its loop inside
//! the pool (`rayon::ThreadPool::install`), as `crush run` does. That made a level of
//! 2,235–3,309 grains 1.54 times faster on two threads (`docs/benchmarks.md`).

/// Calls `f(first_index_of_a, a_chunk, b_chunk)` over matching chunks of `a` (length
/// `chunk_a`) and `b` (length `chunk_b`) and returns what each call returned, in chunk
/// order (nothing is allocated when that is `()`). `b` may be empty, in which case `f`
/// receives empty slices for it.
pub fn zip_chunks<A, B, R, F>(
    a: &mut [A],
    b: &mut [B],
    chunk_a: usize,
    chunk_b: usize,
    f: F,
) -> Vec<R>
where
    A: Send,
    B: Send,
    R: Send,
    F: Fn(usize, &mut [A], &mut [B]) -> R + Sync + Send,
{
    #[cfg(feature = "parallel")]
    {
        use rayon::prelude::*;
        if b.is_empty() {
            a.par_chunks_mut(chunk_a)
                .enumerate()
                .map(|(c, a)| f(c * chunk_a, a, &mut []))
                .collect()
        } else {
            a.par_chunks_mut(chunk_a)
                .zip(b.par_chunks_mut(chunk_b))
                .enumerate()
                .map(|(c, (a, b))| f(c * chunk_a, a, b))
                .collect()
        }
    }
    #[cfg(not(feature = "parallel"))]
    {
        if b.is_empty() {
            a.chunks_mut(chunk_a)
                .enumerate()
                .map(|(c, a)| f(c * chunk_a, a, &mut []))
                .collect()
        } else {
            a.chunks_mut(chunk_a)
                .zip(b.chunks_mut(chunk_b))
                .enumerate()
                .map(|(c, (a, b))| f(c * chunk_a, a, b))
                .collect()
        }
    }
}

/// Calls `f(first_index, a_chunk, b_chunk, c_chunk)` over matching chunks of length
/// `chunk` of three slices of equal length, and returns what each call returned, in
/// chunk order.
pub fn zip3_chunks<A, B, C, R, F>(
    a: &mut [A],
    b: &mut [B],
    c: &mut [C],
    chunk: usize,
    f: F,
) -> Vec<R>
where
    A: Send,
    B: Send,
    C: Send,
    R: Send,
    F: Fn(usize, &mut [A], &mut [B], &mut [C]) -> R + Sync + Send,
{
    debug_assert!(a.len() == b.len() && b.len() == c.len());
    #[cfg(feature = "parallel")]
    {
        use rayon::prelude::*;
        a.par_chunks_mut(chunk)
            .zip(b.par_chunks_mut(chunk))
            .zip(c.par_chunks_mut(chunk))
            .enumerate()
            .map(|(k, ((a, b), c))| f(k * chunk, a, b, c))
            .collect()
    }
    #[cfg(not(feature = "parallel"))]
    {
        a.chunks_mut(chunk)
            .zip(b.chunks_mut(chunk))
            .zip(c.chunks_mut(chunk))
            .enumerate()
            .map(|(k, ((a, b), c))| f(k * chunk, a, b, c))
            .collect()
    }
}

/// The indices of chunk `c` of 0..n in chunks of `chunk`.
fn chunk_range(c: usize, chunk: usize, n: usize) -> std::ops::Range<usize> {
    c * chunk..((c + 1) * chunk).min(n)
}

/// Items per work item of [`any_index`] and [`max_index`] over particles when each
/// item costs a few ns (a comparison, a division): below two of these, waking a second
/// thread every step costs more than it saves.
pub const CHEAP_CHUNK: usize = 8192;

/// Threads of the pool the caller runs in: rayon's with the `parallel` feature, else 1.
pub fn threads() -> usize {
    #[cfg(feature = "parallel")]
    {
        rayon::current_num_threads()
    }
    #[cfg(not(feature = "parallel"))]
    {
        1
    }
}

/// Calls `f` on every task, on rayon's pool with the `parallel` feature. The tasks must
/// write only what they own, so that the order in which they run changes nothing.
pub fn for_each_task<T, F>(tasks: Vec<T>, f: F)
where
    T: Send,
    F: Fn(T) + Sync + Send,
{
    #[cfg(feature = "parallel")]
    {
        use rayon::prelude::*;
        tasks.into_par_iter().for_each(f);
    }
    #[cfg(not(feature = "parallel"))]
    {
        tasks.into_iter().for_each(f);
    }
}

/// Whether `f(i)` holds for any i in 0..n, tested in chunks of `chunk` in parallel.
pub fn any_index<F>(n: usize, chunk: usize, f: F) -> bool
where
    F: Fn(usize) -> bool + Sync + Send,
{
    #[cfg(feature = "parallel")]
    {
        use rayon::prelude::*;
        if n <= chunk {
            return (0..n).any(f);
        }
        (0..n.div_ceil(chunk))
            .into_par_iter()
            .any(|c| chunk_range(c, chunk, n).any(&f))
    }
    #[cfg(not(feature = "parallel"))]
    {
        let _ = chunk;
        (0..n).any(f)
    }
}

/// The largest `f(i)` over i in 0..n (0 if none is larger), in chunks of `chunk` in
/// parallel. A maximum is exact, so the result does not depend on the chunking.
pub fn max_index<F>(n: usize, chunk: usize, f: F) -> f64
where
    F: Fn(usize) -> f64 + Sync + Send,
{
    let chunk_max = |c: usize| chunk_range(c, chunk, n).map(&f).fold(0.0, f64::max);
    #[cfg(feature = "parallel")]
    {
        use rayon::prelude::*;
        if n <= chunk {
            return chunk_max(0);
        }
        (0..n.div_ceil(chunk))
            .into_par_iter()
            .map(chunk_max)
            .reduce(|| 0.0, f64::max)
    }
    #[cfg(not(feature = "parallel"))]
    {
        (0..n.div_ceil(chunk)).map(chunk_max).fold(0.0, f64::max)
    }
}

/// `f` over the ranges `0..chunk`, `chunk..2 chunk`, … covering 0..n, in parallel,
/// with the results in range order whatever the thread count.
pub fn map_chunks<T, F>(n: usize, chunk: usize, f: F) -> Vec<T>
where
    T: Send,
    F: Fn(std::ops::Range<usize>) -> T + Sync + Send,
{
    let range = |c: usize| chunk_range(c, chunk, n);
    if n <= chunk {
        return vec![f(0..n)];
    }
    #[cfg(feature = "parallel")]
    {
        use rayon::prelude::*;
        (0..n.div_ceil(chunk))
            .into_par_iter()
            .map(|c| f(range(c)))
            .collect()
    }
    #[cfg(not(feature = "parallel"))]
    {
        (0..n.div_ceil(chunk)).map(|c| f(range(c))).collect()
    }
}
