//! Cohesion, eq. (24): a bond carries tension until the normal displacement
//! accumulated since it formed passes a fraction s (paper: 0.1) of the mean
//! diameter, ξ_n < −s (d_i + d_j)/2; then f_n = f_s = 0 and it is broken.

/// True when eq. (24) breaks a bond with accumulated normal displacement
/// `xi_n` (overlap positive) between grains of mean diameter `mean_diameter`.
#[inline]
pub fn breaks(xi_n: f64, mean_diameter: f64, break_strain: f64) -> bool {
    xi_n < -break_strain * mean_diameter
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn breaks_beyond_the_strain_only() {
        assert!(!breaks(-0.00099, 0.01, 0.1));
        assert!(!breaks(-0.001, 0.01, 0.1));
        assert!(breaks(-0.00101, 0.01, 0.1));
        assert!(!breaks(0.0005, 0.01, 0.1));
    }
}
