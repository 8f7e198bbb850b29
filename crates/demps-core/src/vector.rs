//! Fixed-size vectors `Vector<D>` so that 2D and 3D physics share one source.
//!
//! Every physics routine is generic over `const D: usize`; the compiler
//! builds a 2D and a 3D version of each from the same code.

use std::ops::{Add, AddAssign, Index, IndexMut, Mul, Neg, Sub, SubAssign};

/// A point or direction in D dimensions (f64 components).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(transparent)]
pub struct Vector<const D: usize>(pub [f64; D]);

impl<const D: usize> Default for Vector<D> {
    fn default() -> Self {
        Self::zero()
    }
}

impl<const D: usize> Vector<D> {
    #[inline]
    pub const fn zero() -> Self {
        Vector([0.0; D])
    }
    #[inline]
    pub fn from_slice(s: &[f64]) -> Self {
        let mut v = [0.0; D];
        v.copy_from_slice(&s[..D]);
        Vector(v)
    }
    #[inline]
    pub fn dot(&self, o: &Self) -> f64 {
        let mut s = 0.0;
        for k in 0..D {
            s += self.0[k] * o.0[k];
        }
        s
    }
    #[inline]
    pub fn norm_squared(&self) -> f64 {
        self.dot(self)
    }
    #[inline]
    pub fn norm(&self) -> f64 {
        self.norm_squared().sqrt()
    }
    #[inline]
    pub fn is_finite(&self) -> bool {
        self.0.iter().all(|x| x.is_finite())
    }
}

impl<const D: usize> Add for Vector<D> {
    type Output = Self;
    #[inline]
    fn add(mut self, o: Self) -> Self {
        self += o;
        self
    }
}
impl<const D: usize> Sub for Vector<D> {
    type Output = Self;
    #[inline]
    fn sub(mut self, o: Self) -> Self {
        self -= o;
        self
    }
}
impl<const D: usize> AddAssign for Vector<D> {
    #[inline]
    fn add_assign(&mut self, o: Self) {
        for k in 0..D {
            self.0[k] += o.0[k];
        }
    }
}
impl<const D: usize> SubAssign for Vector<D> {
    #[inline]
    fn sub_assign(&mut self, o: Self) {
        for k in 0..D {
            self.0[k] -= o.0[k];
        }
    }
}
impl<const D: usize> Mul<f64> for Vector<D> {
    type Output = Self;
    #[inline]
    fn mul(mut self, s: f64) -> Self {
        for k in 0..D {
            self.0[k] *= s;
        }
        self
    }
}
impl<const D: usize> Mul<Vector<D>> for f64 {
    type Output = Vector<D>;
    #[inline]
    fn mul(self, v: Vector<D>) -> Vector<D> {
        v * self
    }
}
impl<const D: usize> Neg for Vector<D> {
    type Output = Self;
    #[inline]
    fn neg(self) -> Self {
        self * -1.0
    }
}
impl<const D: usize> Index<usize> for Vector<D> {
    type Output = f64;
    #[inline]
    fn index(&self, k: usize) -> &f64 {
        &self.0[k]
    }
}
impl<const D: usize> IndexMut<usize> for Vector<D> {
    #[inline]
    fn index_mut(&mut self, k: usize) -> &mut f64 {
        &mut self.0[k]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn arithmetic() {
        let a = Vector([1.0, 2.0, 2.0]);
        let b = Vector([0.5, 0.0, -1.0]);
        assert_eq!((a + b).0, [1.5, 2.0, 1.0]);
        assert_eq!((a - b).0, [0.5, 2.0, 3.0]);
        assert_eq!((2.0 * a).0, [2.0, 4.0, 4.0]);
        assert_eq!(a.norm(), 3.0);
        assert_eq!(a.dot(&b), -1.5);
    }
}
