//! Compressed neighbour list: neighbours of i are
//! `indices[offsets[i]..offsets[i + 1]]`, every j ≠ i within `cutoff`, in
//! ascending order.

use super::CellGrid;
use crate::parallel::{prefix_sum, DisjointSlice};
use crate::vector::Vector;
use rayon::prelude::*;

#[derive(Clone, Debug, Default)]
pub struct NeighbourList<const D: usize> {
    pub offsets: Vec<usize>,
    pub indices: Vec<u32>,
    /// Radius the list was built with [m].
    pub cutoff: f64,
    grid: CellGrid<D>,
    counts: Vec<usize>,
}

impl<const D: usize> NeighbourList<D> {
    /// Rebuild for `pos`. Buffers are reused: no allocation once warm.
    pub fn build(&mut self, pos: &[Vector<D>], lo: Vector<D>, hi: Vector<D>, cutoff: f64) {
        self.build_for(pos, lo, hi, cutoff, |_| true, |_| true);
    }

    /// Rebuild, listing neighbours only of the particles where `wanted(i)`
    /// and only neighbours j where `present(j)`. Dummy particles need no
    /// list of their own (nothing is ever summed at them); lost particles
    /// are neither listed nor anyone's neighbour.
    pub fn build_for(
        &mut self,
        pos: &[Vector<D>],
        lo: Vector<D>,
        hi: Vector<D>,
        cutoff: f64,
        wanted: impl Fn(usize) -> bool + Sync,
        present: impl Fn(usize) -> bool + Sync,
    ) {
        self.cutoff = cutoff;
        self.grid.build(pos, lo, hi, cutoff);
        let r2 = cutoff * cutoff;
        let grid = &self.grid;
        self.counts.resize(pos.len(), 0);
        self.counts.par_iter_mut().enumerate().for_each(|(i, n)| {
            let mut c = 0;
            if !wanted(i) {
                *n = 0;
                return;
            }
            grid.for_each_near(&pos[i], |j| {
                if j != i && (pos[j] - pos[i]).norm_squared() < r2 && present(j) {
                    c += 1;
                }
            });
            *n = c;
        });
        prefix_sum(&self.counts, &mut self.offsets);
        self.indices.resize(*self.offsets.last().unwrap(), 0);
        let out = DisjointSlice::new(&mut self.indices);
        let offsets = &self.offsets;
        (0..pos.len()).into_par_iter().for_each(|i| {
            // SAFETY: rows i occupy disjoint ranges given by the prefix sum.
            let row = unsafe { out.range(offsets[i], offsets[i + 1]) };
            if row.is_empty() {
                return;
            }
            let mut k = 0;
            grid.for_each_near(&pos[i], |j| {
                if j != i && (pos[j] - pos[i]).norm_squared() < r2 && present(j) {
                    row[k] = j as u32;
                    k += 1;
                }
            });
            // Ascending order makes every sum over neighbours independent of
            // the grid and of when the list was built.
            row.sort_unstable();
        });
    }

    #[inline]
    pub fn of(&self, i: usize) -> &[u32] {
        &self.indices[self.offsets[i]..self.offsets[i + 1]]
    }

    pub fn total(&self) -> usize {
        self.indices.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn brute<const D: usize>(pos: &[Vector<D>], i: usize, r: f64) -> Vec<u32> {
        let mut v: Vec<u32> = (0..pos.len())
            .filter(|&j| j != i && (pos[j] - pos[i]).norm() < r)
            .map(|j| j as u32)
            .collect();
        v.sort();
        v
    }

    fn check<const D: usize>(pos: Vec<Vector<D>>) {
        let mut nl = NeighbourList::<D>::default();
        nl.build(&pos, Vector([-0.1; D]), Vector([1.1; D]), 0.13);
        for i in 0..pos.len() {
            let mut got = nl.of(i).to_vec();
            got.sort();
            assert_eq!(got, brute(&pos, i, 0.13), "particle {i}");
        }
    }

    fn pseudo_random(n: usize, d: usize) -> Vec<f64> {
        let mut s = 12345u64;
        (0..n * d)
            .map(|_| {
                s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                (s >> 11) as f64 / (1u64 << 53) as f64
            })
            .collect()
    }

    #[test]
    fn matches_brute_force_2d_and_3d() {
        let r = pseudo_random(400, 2);
        check::<2>(r.chunks(2).map(Vector::from_slice).collect());
        let r = pseudo_random(400, 3);
        check::<3>(r.chunks(3).map(Vector::from_slice).collect());
    }
}
