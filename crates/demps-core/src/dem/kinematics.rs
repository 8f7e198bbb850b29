//! Rotation in 2D and 3D from one source.
//!
//! Angular quantities are stored as 3-vectors `[f64; 3]`: in 2D only the
//! z component is used (a disk spins about the axis normal to the plane),
//! in 3D all three. The two products below are the only places that know
//! the difference.

use crate::vector::Vector;

/// Angular velocity, torque or angular momentum (z only in 2D).
pub type Spin = [f64; 3];

/// ω × a for a spin ω and an in-space vector a.
#[inline]
pub fn spin_cross<const D: usize>(w: &Spin, a: &Vector<D>) -> Vector<D> {
    let mut out = Vector::zero();
    if D == 2 {
        out[0] = -w[2] * a[1];
        out[1] = w[2] * a[0];
    } else {
        out[0] = w[1] * a[2] - w[2] * a[1];
        out[1] = w[2] * a[0] - w[0] * a[2];
        out[2] = w[0] * a[1] - w[1] * a[0];
    }
    out
}

/// a × f: the moment of force f about a point at −a from where it acts.
#[inline]
pub fn moment<const D: usize>(a: &Vector<D>, f: &Vector<D>) -> Spin {
    if D == 2 {
        [0.0, 0.0, a[0] * f[1] - a[1] * f[0]]
    } else {
        [a[1] * f[2] - a[2] * f[1], a[2] * f[0] - a[0] * f[2], a[0] * f[1] - a[1] * f[0]]
    }
}

#[inline]
pub fn spin_add(a: &mut Spin, b: &Spin, s: f64) {
    for k in 0..3 {
        a[k] += b[k] * s;
    }
}

/// I ω for a 3×3 inertia I (2D: only I_zz matters, as ω is along z).
#[inline]
pub fn spin_times(i: &[[f64; 3]; 3], w: &Spin) -> Spin {
    std::array::from_fn(|a| (0..3).map(|b| i[a][b] * w[b]).sum())
}

/// ω = I⁻¹ L: in 2D L_z / I_zz, in 3D by Cramer's rule; zero where the
/// inertia is singular (a single particle does not rotate).
pub fn solve_spin<const D: usize>(i: &[[f64; 3]; 3], l: &Spin) -> Spin {
    if D == 2 {
        return if i[2][2] > 0.0 { [0.0, 0.0, l[2] / i[2][2]] } else { [0.0; 3] };
    }
    let det = det3(i);
    if det == 0.0 {
        return [0.0; 3];
    }
    // column k of I replaced by L
    std::array::from_fn(|k| {
        let mut a = *i;
        for r in 0..3 {
            a[r][k] = l[r];
        }
        det3(&a) / det
    })
}

pub fn det3(a: &[[f64; 3]; 3]) -> f64 {
    a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0]) + a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_d_is_the_z_component_of_three_d() {
        let w = [0.0, 0.0, 2.0];
        let a2 = Vector([0.3, -0.7]);
        let a3 = Vector([0.3, -0.7, 0.0]);
        let (c2, c3) = (spin_cross(&w, &a2), spin_cross(&w, &a3));
        assert_eq!([c2[0], c2[1], 0.0], c3.0);
        let f2 = Vector([1.5, 0.25]);
        let f3 = Vector([1.5, 0.25, 0.0]);
        assert_eq!(moment(&a2, &f2), moment(&a3, &f3));
    }

    #[test]
    fn moment_is_antisymmetric_and_spin_cross_is_orthogonal() {
        let a = Vector([0.3, -0.7, 1.1]);
        let f = Vector([-2.0, 0.5, 0.9]);
        let m1 = moment(&a, &f);
        let m2 = moment(&f, &a);
        for k in 0..3 {
            assert_eq!(m1[k], -m2[k]);
        }
        let w = [0.4, -1.0, 2.5];
        assert!(spin_cross(&w, &a).dot(&a).abs() < 1e-15);
    }
}
