//! The stencil layer: which neighbours j of a particle i enter its sums,
//! and the loops over them that the operators, the surface tests, the
//! ghosts and the PPE share. It lies between the kernel (w, n0, λ) and its
//! consumers, so that none of them imports another for a loop.

use super::kernel::weight;
use crate::neighbour::NeighbourList;
use crate::particles::Kind;
use crate::scheme::Laplacian;
use crate::vector::Vector;

/// The stencil of radius re: the neighbours j with 0 < |r_ij| < re, the
/// support of w (paper eq. 13).
///
/// [`Stencil::within`] is the one cut-off predicate: every loop that asks
/// whether j is in i's stencil (the operators, the surface tests, the
/// shifting, the collisions, both passes of the PPE assembly) asks it, so
/// no two of them can disagree about a pair.
///
/// A coincident pair (r = 0) is outside. There w = re/r − 1 is infinite
/// and r_ij/|r_ij| has no direction, so no sum can take it: `kernel::weight`
/// already gives it w = 0. The PPE's sizing pass used to count it all the
/// same, which left a slot of the row that the filling pass never wrote.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stencil {
    /// Radius re [m].
    pub re: f64,
    /// The smallest |r|² [m²] whose rounded square root is re or more.
    cut2: f64,
}

impl Stencil {
    /// The stencil of radius `re` [m].
    pub fn new(re: f64) -> Self {
        // The rounded root is monotone, so d2 < cut2 exactly when √d2 < re
        // in floating point: the members are those with w(√d2) > 0, decided
        // without the root (most of a list built to re + skin lies beyond
        // re), and |r|² = re² needs no tolerance. re² is at most an ulp or
        // two from the bound.
        let mut cut2 = re * re;
        while cut2.sqrt() < re {
            cut2 = cut2.next_up();
        }
        while cut2.next_down().sqrt() >= re {
            cut2 = cut2.next_down();
        }
        Stencil { re, cut2 }
    }

    /// Whether a neighbour at squared distance `d2` [m²] is in the
    /// stencil: 0 < √d2 < re.
    #[inline]
    pub fn within(&self, d2: f64) -> bool {
        // The bound first: it alone rejects most of a list built to re + skin.
        d2 < self.cut2 && d2 > 0.0
    }
}

/// Call `f(j, r_ij, |r_ij|², w_ij)` for every neighbour j of i in the
/// stencil, with w_ij of paper eq. (13): the loop the operators share
/// (walls and dummies included).
#[inline]
pub fn for_each_weighted<const D: usize>(i: usize, pos: &[Vector<D>], nl: &NeighbourList<D>, stencil: Stencil, mut f: impl FnMut(usize, Vector<D>, f64, f64)) {
    let pi = pos[i];
    for &j in nl.of(i) {
        let j = j as usize;
        let r = pos[j] - pi;
        let d2 = r.norm_squared();
        if !stencil.within(d2) {
            continue;
        }
        // √d2 < re is at most re less an ulp, so re/√d2 rounds above 1.
        let w = weight(d2.sqrt(), stencil.re);
        debug_assert!(w > 0.0);
        f(j, r, d2, w);
    }
}

/// [`for_each_weighted`] over the neighbours that carry pressure (fluid,
/// wall and solid particles), the stencil of viscosity, gradient and PPE.
#[inline]
pub fn for_each_pressure_neighbour<const D: usize>(
    i: usize,
    pos: &[Vector<D>],
    kind: &[Kind],
    nl: &NeighbourList<D>,
    stencil: Stencil,
    mut f: impl FnMut(usize, Vector<D>, f64, f64),
) {
    for_each_weighted(i, pos, nl, stencil, |j, r, d2, w| {
        if kind[j].has_pressure() {
            f(j, r, d2, w)
        }
    });
}

/// (Σ_j w_ij r_ij, Σ_j w_ij) over the stencil of i: the first points into
/// the fluid at a free surface (the asymmetry test's centroid, Khayyer et
/// al. 2009; the ghosts' normal).
#[inline]
pub fn weighted_offset<const D: usize>(i: usize, pos: &[Vector<D>], nl: &NeighbourList<D>, stencil: Stencil) -> (Vector<D>, f64) {
    let (mut c, mut sw) = (Vector::<D>::zero(), 0.0);
    for_each_weighted(i, pos, nl, stencil, |_, r, _, w| {
        c += r * w;
        sw += w;
    });
    (c, sw)
}

/// The pair weight of the discrete Laplacian, ⟨∇²φ⟩_i = Σ_j c(r_ij)(φ_j − φ_i).
#[derive(Clone, Copy, Debug)]
pub struct LaplacianWeights {
    pub form: Laplacian,
    /// Laplacian radius [m].
    pub re: f64,
    /// 2d/(λ n0) (standard, paper eq. 10) or the lattice normalisation of
    /// re/r³ (higher order, `kernel::higher_order_laplacian_coeff`).
    pub coeff: f64,
}

impl LaplacianWeights {
    /// c(r): a w(r) (paper eq. 10; Koshizuka & Oka 1996) or c re/r³ (HL,
    /// Khayyer & Gotoh 2010); zero outside 0 < r < re, the stencil.
    #[inline]
    pub fn pair(&self, r: f64) -> f64 {
        if !(r < self.re && r > 0.0) {
            return 0.0;
        }
        match self.form {
            Laplacian::Standard => self.coeff * weight(r, self.re),
            Laplacian::HigherOrder => self.coeff * self.re / (r * r * r),
        }
    }

    /// The stencil c is taken over.
    #[inline]
    pub fn stencil(&self) -> Stencil {
        Stencil::new(self.re)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn within_is_exactly_where_the_weight_is_positive() {
        // Every |r|² within 64 ulps of re², for radii of the shipped cases
        // and awkward ones: the predicate on r² and w(√r²) > 0 agree.
        for &re in &[0.021, 0.031, 2.1e-3, 0.0105, 1.0, 2.1, 3.0, 4.0, 1e-7, 0.1 + 0.2] {
            let s = Stencil::new(re);
            let mut d2 = re * re;
            for _ in 0..64 {
                d2 = d2.next_down();
            }
            for _ in 0..128 {
                assert_eq!(s.within(d2), weight(d2.sqrt(), re) > 0.0, "re = {re}, d2 = {d2:e}");
                assert_eq!(s.within(d2), LaplacianWeights { form: Laplacian::Standard, re, coeff: 1.0 }.pair(d2.sqrt()) > 0.0);
                d2 = d2.next_up();
            }
            assert!(s.within((0.5 * re) * (0.5 * re)));
            assert!(!s.within(re * re * 1.01));
        }
    }

    #[test]
    fn a_coincident_pair_is_outside_the_stencil() {
        let s = Stencil::new(0.021);
        assert!(!s.within(0.0));
        assert_eq!(weight(0.0, 0.021), 0.0);
        // The nearest pair that is not coincident is in, with a finite weight.
        assert!(s.within(f64::MIN_POSITIVE) && weight(f64::MIN_POSITIVE.sqrt(), 0.021).is_finite());
    }
}
