//! Plane Poiseuille flow of Bingham and power-law fluids on particles
//! (`rheology::channel`) against the closed forms: the velocity profile's
//! L2 error within 2 % at 20 and 40 particles across, and smaller at 40
//! (docs/validation.md, "Non-Newtonian channel flow"; measured 0.87 % and
//! 0.39 % Bingham, 1.11 % and 0.29 % n = 0.5, 1.21 % and 0.31 % n = 1.5).
//! The tolerance is the issue's; the measured errors fall as l0 (Bingham:
//! the kink of the profile at the plug's edge) or l0² (power law).

use demps_core::rheology::channel::Channel;
use demps_core::rheology::Rheology;
use demps_core::Scheme;

const H: f64 = 0.05;
const RHO: f64 = 1000.0;
const G: f64 = 1.0;

/// The closed-form u(y) of the law (walls at ±H, force ρg per volume).
fn exact(law: Rheology, y: f64) -> f64 {
    let f = RHO * G;
    let a = y.abs();
    match law {
        Rheology::Bingham { yield_stress: ty, plastic_viscosity: eta, .. } => {
            // Plug |y| < y0 = τ_y/(ρg) moving with the yielded layer's edge.
            let y0 = (ty / f).min(H);
            let s = a.max(y0);
            f / (2.0 * eta) * (H * H - s * s) - ty / eta * (H - s)
        }
        Rheology::PowerLaw { consistency: k, index: n, .. } => n / (n + 1.0) * (f / k).powf(1.0 / n) * (H.powf(1.0 + 1.0 / n) - a.powf(1.0 + 1.0 / n)),
        Rheology::Newtonian => unreachable!(),
    }
}

fn channel(law: Rheology, rows: usize) -> Channel {
    Channel { half_width: H, rows, density: RHO, body_force: G, law, dt: 1.0, max_steps: 2000, tolerance: 1e-10, scheme: Scheme::modern(), mirror_walls: true, eddy: None }
}

fn l2_error(law: Rheology, rows: usize) -> f64 {
    let p = channel(law, rows).solve().unwrap();
    assert!(p.change <= 1e-10, "not steady after {} steps: {}", p.steps, p.change);
    let (mut e2, mut u2) = (0.0, 0.0);
    for (y, u) in p.y.iter().zip(&p.u) {
        let ue = exact(law, *y);
        e2 += (u - ue).powi(2);
        u2 += ue * ue;
    }
    (e2 / u2).sqrt()
}

fn check(law: Rheology, name: &str) {
    let (coarse, fine) = (l2_error(law, 20), l2_error(law, 40));
    eprintln!("{name}: L2 error {coarse:.4} (20 rows), {fine:.4} (40 rows)");
    assert!(coarse < 0.02 && fine < 0.02, "{name}: {coarse} {fine}");
    assert!(fine < 0.6 * coarse, "{name}: no convergence {coarse} -> {fine}");
}

const BINGHAM: Rheology = Rheology::Bingham { yield_stress: 0.3 * RHO * G * H, plastic_viscosity: 1.0, regularisation: 100.0 };

#[test]
fn bingham_poiseuille_with_its_plug() {
    // Plug half-width τ_y/(ρg) = 0.3 H: the closed form is flat there, so
    // the profile's L2 error holds the plug's width and speed.
    check(BINGHAM, "bingham");
}

#[test]
fn shear_thinning_power_law_poiseuille() {
    check(Rheology::PowerLaw { consistency: 10.0, index: 0.5, min_shear_rate: 1e-3 }, "power law n = 0.5");
}

#[test]
fn dilatant_power_law_poiseuille() {
    check(Rheology::PowerLaw { consistency: 1.0, index: 1.5, min_shear_rate: 1e-3 }, "power law n = 1.5");
}

#[test]
fn a_newtonian_channel_converges_at_second_order() {
    // n = 1: the parabola u = ρg (H² − y²)/(2K).
    let law = Rheology::PowerLaw { consistency: 1.0, index: 1.0, min_shear_rate: 1e-3 };
    let (coarse, fine) = (l2_error(law, 20), l2_error(law, 40));
    assert!(coarse < 0.01 && fine < 0.3 * coarse, "{coarse} -> {fine}");
}
