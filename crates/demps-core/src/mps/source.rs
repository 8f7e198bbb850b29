//! Right-hand sides of the pressure Poisson equation.

/// Standard MPS source (Koshizuka & Oka 1996, divided by ρ): (1/Δt²)(n*_i − n0)/n0.
/// Positive where the particles are compressed.
#[inline]
pub fn number_density_source(n_star: f64, n0: f64, dt: f64) -> f64 {
    (n_star - n0) / (n0 * dt * dt)
}
