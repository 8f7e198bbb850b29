//! Landing on an output time with whole steps (shared by the MPS and DEM loops).

/// The number of equal steps, none longer than `dt` (to 1e-9), that cover `remaining`
/// exactly, and their length. A remainder within 1e-9 of a whole number of
/// steps is round-off, not a sliver of a step: the density term of the MPS
/// source scales as 1/Δt², and a step of 1e-3 Δt would kick the particles by
/// (density error) l0/Δt.
pub fn even_steps(remaining: f64, dt: f64) -> (u64, f64) {
    let n = (remaining / dt * (1.0 - 1e-9)).ceil().max(1.0);
    (n as u64, remaining / n)
}

#[cfg(test)]
mod tests {
    use super::even_steps;
    #[test]
    fn round_off_is_not_an_extra_step() {
        assert_eq!(even_steps(0.3, 5e-5).0, 6000);
        assert_eq!(even_steps(0.0105, 1e-3).0, 11);
        let (n, h) = even_steps(1.0, 0.3);
        assert_eq!(n, 4);
        assert!((h - 0.25).abs() < 1e-15);
    }
}
