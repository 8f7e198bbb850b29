//! Small parallel helpers: disjoint writes into a shared slice and
//! reductions whose result does not depend on the number of threads.

use rayon::prelude::*;

/// Fixed chunk length of deterministic reductions. The partial sums are
/// always formed over the same chunks and added in the same order, so the
/// result is bit-identical for 1, 2 or 64 threads.
pub const REDUCE_CHUNK: usize = 2048;

/// A slice that several threads write to at provably disjoint indices
/// (e.g. CSR rows whose offsets come from a prefix sum).
#[derive(Clone, Copy)]
pub struct DisjointSlice<T> {
    ptr: *mut T,
    len: usize,
}
unsafe impl<T: Send> Send for DisjointSlice<T> {}
unsafe impl<T: Send> Sync for DisjointSlice<T> {}

impl<T> DisjointSlice<T> {
    pub fn new(s: &mut [T]) -> Self {
        Self { ptr: s.as_mut_ptr(), len: s.len() }
    }
    /// # Safety
    /// No two threads may access overlapping ranges at the same time.
    #[inline]
    #[allow(clippy::mut_from_ref)]
    pub unsafe fn range(&self, start: usize, end: usize) -> &mut [T] {
        assert!(start <= end && end <= self.len);
        std::slice::from_raw_parts_mut(self.ptr.add(start), end - start)
    }
}

/// Deterministic parallel sum of `f(i)` for i in 0..n.
pub fn det_sum<F>(n: usize, partials: &mut Vec<f64>, f: F) -> f64
where
    F: Fn(usize) -> f64 + Sync,
{
    (0..n.div_ceil(REDUCE_CHUNK))
        .into_par_iter()
        .map(|c| {
            let end = ((c + 1) * REDUCE_CHUNK).min(n);
            let mut s = 0.0;
            for i in c * REDUCE_CHUNK..end {
                s += f(i);
            }
            s
        })
        .collect_into_vec(partials);
    partials.iter().sum()
}

/// Update `a` and `b` together, `f(i, &mut a[i], &mut b[i])`, and return the
/// sum of what `f` returns, over the chunks of `det_sum` and in its order:
/// the same bits as a separate update followed by `det_sum`, in one pass.
pub fn update_and_sum<F>(a: &mut [f64], b: &mut [f64], partials: &mut Vec<f64>, f: F) -> f64
where
    F: Fn(usize, &mut f64, &mut f64) -> f64 + Sync,
{
    a.par_chunks_mut(REDUCE_CHUNK)
        .zip(b.par_chunks_mut(REDUCE_CHUNK))
        .enumerate()
        .map(|(c, (ac, bc))| {
            let mut s = 0.0;
            for (k, (x, y)) in ac.iter_mut().zip(bc.iter_mut()).enumerate() {
                s += f(c * REDUCE_CHUNK + k, x, y);
            }
            s
        })
        .collect_into_vec(partials);
    partials.iter().sum()
}

/// Below this many items a loop runs on the calling thread: waking the
/// pool costs microseconds, more than a small loop (the DEM sub-steps of a
/// 37-grain lump run 100 times per step).
pub const SEQUENTIAL_BELOW: usize = 4096;

/// `f(i, &mut s[i])` for every item, in parallel when the slice is large;
/// true if any call returned true (every call runs either way).
pub fn any_mut<T: Send>(s: &mut [T], f: impl Fn(usize, &mut T) -> bool + Sync + Send) -> bool {
    if s.len() < SEQUENTIAL_BELOW {
        s.iter_mut().enumerate().fold(false, |any, (i, x)| f(i, x) | any)
    } else {
        s.par_iter_mut().enumerate().with_min_len(256).map(|(i, x)| f(i, x)).reduce(|| false, |a, b| a | b)
    }
}

/// [`any_mut`] over two slices of one length, item by item.
pub fn any_mut2<A: Send, B: Send>(a: &mut [A], b: &mut [B], f: impl Fn(usize, &mut A, &mut B) -> bool + Sync + Send) -> bool {
    assert_eq!(a.len(), b.len());
    if a.len() < SEQUENTIAL_BELOW {
        a.iter_mut().zip(b.iter_mut()).enumerate().fold(false, |any, (i, (x, y))| f(i, x, y) | any)
    } else {
        a.par_iter_mut().zip(b.par_iter_mut()).enumerate().with_min_len(256).map(|(i, (x, y))| f(i, x, y)).reduce(|| false, |p, q| p | q)
    }
}

/// [`any_mut`] over three slices of one length, item by item.
pub fn any_mut3<A: Send, B: Send, C: Send>(a: &mut [A], b: &mut [B], c: &mut [C], f: impl Fn(usize, &mut A, &mut B, &mut C) -> bool + Sync + Send) -> bool {
    assert!(a.len() == b.len() && a.len() == c.len());
    if a.len() < SEQUENTIAL_BELOW {
        a.iter_mut().zip(b.iter_mut()).zip(c.iter_mut()).enumerate().fold(false, |any, (i, ((x, y), z))| f(i, x, y, z) | any)
    } else {
        a.par_iter_mut().zip(b.par_iter_mut()).zip(c.par_iter_mut()).enumerate().with_min_len(256).map(|(i, ((x, y), z))| f(i, x, y, z)).reduce(|| false, |p, q| p | q)
    }
}

/// Exclusive prefix sum of `counts` into `offsets` (length n + 1).
pub fn prefix_sum(counts: &[usize], offsets: &mut Vec<usize>) {
    offsets.clear();
    offsets.reserve(counts.len() + 1);
    let mut acc = 0;
    offsets.push(0);
    for &c in counts {
        acc += c;
        offsets.push(acc);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn det_sum_is_thread_independent() {
        let f = |i: usize| ((i as f64) * 0.37).sin() * 1e3;
        let mut p = Vec::new();
        let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        let four = rayon::ThreadPoolBuilder::new().num_threads(4).build().unwrap();
        let a = one.install(|| det_sum(100_003, &mut p, f));
        let b = four.install(|| det_sum(100_003, &mut p, f));
        assert_eq!(a.to_bits(), b.to_bits());
    }

    #[test]
    fn update_and_sum_gives_the_bits_of_an_update_then_det_sum() {
        let n = 10_007;
        let (mut x, mut r): (Vec<f64>, Vec<f64>) = (0..n).map(|i| ((i as f64 * 0.3).sin(), (i as f64 * 0.7).cos())).unzip();
        let (mut x2, mut r2) = (x.clone(), r.clone());
        let mut p = Vec::new();
        let fused = update_and_sum(&mut x, &mut r, &mut p, |i, x, r| {
            *x += 0.5 * i as f64;
            *r -= 0.25;
            *r * *r
        });
        x2.iter_mut().enumerate().for_each(|(i, x)| *x += 0.5 * i as f64);
        r2.iter_mut().for_each(|r| *r -= 0.25);
        let separate = det_sum(n, &mut p, |i| r2[i] * r2[i]);
        assert_eq!(fused.to_bits(), separate.to_bits());
        assert_eq!(x, x2);
    }
}
