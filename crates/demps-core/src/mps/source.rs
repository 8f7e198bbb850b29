//! Right-hand sides of the pressure Poisson equation, divided by ρ and
//! positive where the fluid is compressed (see `crate::scheme::SourceTerm`).

/// Standard MPS source (Koshizuka & Oka 1996, divided by ρ), relaxed by γ:
/// γ (n*_i − n0)/(n0 Δt²).
#[inline]
pub fn number_density_source(n_star: f64, n0: f64, dt: f64, gamma: f64) -> f64 {
    gamma * (n_star - n0) / (n0 * dt * dt)
}

/// Mixed source: the higher-order velocity divergence (Khayyer & Gotoh
/// 2009), (1/(n0 Δt)) Dn*/Dt = −(1/Δt) ∇·u*, plus the density-error term
/// γ (n* − n0)/(n0 Δt²) that keeps the number density from drifting
/// (Tanaka & Masunaga 2010). The divergence part projects the velocity
/// instead of the positions, so a density error no longer turns into a
/// velocity of order ε l0/Δt.
#[inline]
pub fn mixed_source(n_star: f64, dn_dt: f64, n0: f64, dt: f64, gamma: f64) -> f64 {
    dn_dt / (n0 * dt) + number_density_source(n_star, n0, dt, gamma)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sources_vanish_at_rest_and_grow_with_compression() {
        assert_eq!(number_density_source(6.5, 6.5, 1e-3, 1.0), 0.0);
        assert_eq!(mixed_source(6.5, 0.0, 6.5, 1e-3, 0.01), 0.0);
        assert!(number_density_source(6.6, 6.5, 1e-3, 1.0) > 0.0);
        assert!(mixed_source(6.5, 1.0, 6.5, 1e-3, 0.01) > 0.0);
    }
}
