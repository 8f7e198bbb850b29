//! Uniform grid of cubic cells of side ≥ cutoff: the neighbours of a
//! particle lie in its own cell and the 3^D cells around it.

use crate::vector::Vector;

#[derive(Clone, Debug)]
pub struct CellGrid<const D: usize> {
    origin: Vector<D>,
    cell_size: f64,
    dims: [usize; D],
    /// Particles sorted by cell; cell c holds sorted[start[c]..start[c+1]].
    pub start: Vec<usize>,
    pub sorted: Vec<u32>,
    /// Cell of each particle.
    pub cell_of: Vec<usize>,
    counts: Vec<usize>,
}

impl<const D: usize> Default for CellGrid<D> {
    fn default() -> Self {
        Self { origin: Vector::zero(), cell_size: 1.0, dims: [1; D], start: vec![], sorted: vec![], cell_of: vec![], counts: vec![] }
    }
}

impl<const D: usize> CellGrid<D> {
    /// Bin `pos` into cells covering [lo, hi]. Particles outside are clamped
    /// into the border cells, which keeps the search correct (distances are
    /// checked) while the run reports them as having left the domain.
    pub fn build(&mut self, pos: &[Vector<D>], lo: Vector<D>, hi: Vector<D>, cutoff: f64) {
        self.origin = lo;
        self.cell_size = cutoff;
        let mut ncell = 1usize;
        for k in 0..D {
            self.dims[k] = (((hi[k] - lo[k]) / cutoff).ceil() as usize).max(1);
            ncell *= self.dims[k];
        }
        self.cell_of.resize(pos.len(), 0);
        {
            use rayon::prelude::*;
            let (origin, h, dims) = (self.origin, self.cell_size, self.dims);
            self.cell_of.par_iter_mut().zip(pos.par_iter()).for_each(|(c, p)| {
                *c = linear(cell_coords(p, origin, h, dims), dims);
            });
        }
        // Counting sort: stable, so particles of a cell stay in index order
        // and the neighbour order is a function of the positions alone.
        self.counts.clear();
        self.counts.resize(ncell, 0);
        for &c in &self.cell_of {
            self.counts[c] += 1;
        }
        crate::parallel::prefix_sum(&self.counts, &mut self.start);
        self.sorted.resize(pos.len(), 0);
        self.counts.copy_from_slice(&self.start[..ncell]);
        for (i, &c) in self.cell_of.iter().enumerate() {
            self.sorted[self.counts[c]] = i as u32;
            self.counts[c] += 1;
        }
    }

    /// Call `f(j)` for every particle j in the cells around the cell of `p`.
    #[inline]
    pub fn for_each_near(&self, p: &Vector<D>, mut f: impl FnMut(usize)) {
        let c = cell_coords(p, self.origin, self.cell_size, self.dims);
        let mut off = [0i64; D];
        let total = 3usize.pow(D as u32);
        'cells: for code in 0..total {
            let mut rest = code;
            for k in 0..D {
                off[k] = (rest % 3) as i64 - 1;
                rest /= 3;
            }
            let mut lin = 0usize;
            for k in (0..D).rev() {
                let ck = c[k] as i64 + off[k];
                if ck < 0 || ck >= self.dims[k] as i64 {
                    continue 'cells;
                }
                lin = lin * self.dims[k] + ck as usize;
            }
            for &j in &self.sorted[self.start[lin]..self.start[lin + 1]] {
                f(j as usize);
            }
        }
    }
}

#[inline]
fn cell_coords<const D: usize>(p: &Vector<D>, origin: Vector<D>, h: f64, dims: [usize; D]) -> [usize; D] {
    let mut c = [0usize; D];
    for k in 0..D {
        let x = ((p[k] - origin[k]) / h).floor();
        // NaN and out-of-range positions clamp into the grid.
        c[k] = if x.is_nan() || x < 0.0 { 0 } else { (x as usize).min(dims[k] - 1) };
    }
    c
}

#[inline]
fn linear<const D: usize>(c: [usize; D], dims: [usize; D]) -> usize {
    let mut lin = 0;
    for k in (0..D).rev() {
        lin = lin * dims[k] + c[k];
    }
    lin
}
