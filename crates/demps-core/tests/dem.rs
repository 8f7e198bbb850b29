//! The DEM against analytic results and conservation laws (issue: DEM).
//!
//! The analytic values are the closed forms behind the reference tables
//! shipped with the Python package (`python/demps/validation/data/dem_*.csv`);
//! `reference_tables_match_the_closed_forms` checks the two agree.

use demps_core::dem::{ContactMaterial, Dem, DemParams, Grains, Integrator, Plane, WallDisks};
use demps_core::Vector;
use std::f64::consts::PI;

fn material(kn: f64, eta_n: f64, friction: f64, cohesion: bool) -> ContactMaterial {
    ContactMaterial { normal_stiffness: kn, shear_stiffness: kn / 3.0, normal_damping: eta_n, shear_damping: eta_n / 3.0, friction, cohesion, break_strain: 0.1, no_tension: false }
}

fn params<const D: usize>(substeps: usize, gravity: Vector<D>) -> DemParams<D> {
    DemParams { substeps, integrator: Default::default(), skin: 0.002, gravity, domain_min: Vector([-10.0; D]), domain_max: Vector([10.0; D]), max_overlap: 0.5 }
}

/// Grains of radius `r` and density `rho` at `pos` with velocities `vel`.
fn grains<const D: usize>(pos: &[Vector<D>], vel: &[Vector<D>], r: f64, mass: f64) -> Grains<D> {
    let n = pos.len();
    Grains {
        pos: pos.to_vec(),
        vel: vel.to_vec(),
        spin: vec![[0.0; 3]; n],
        radius: vec![r; n],
        mass: vec![mass; n],
        inertia: vec![Grains::<D>::solid_inertia(mass, r); n],
        material: vec![0; n],
        id: (0..n as u32).collect(),
        ..Default::default()
    }
}

fn unit<const D: usize>(k: usize) -> Vector<D> {
    let mut v = Vector::zero();
    v[k] = 1.0;
    v
}

// --- binary collision ---------------------------------------------------------

struct Collision {
    restitution: f64,
    /// Contact duration × ω_n.
    duration_wn: f64,
}

/// Head-on collision of two equal grains with damping ratio ζ, δt = t_c/50.
/// Duration: from first touch to the zero of the overlap (or of the normal
/// force, `no_tension`), each interpolated linearly between sub-steps.
fn collide<const D: usize>(zeta: f64, no_tension: bool, phase: f64, per_tc: f64) -> Collision {
    collide_by::<D>(Integrator::Explicit, zeta, no_tension, phase, per_tc, false)
}

/// As [`collide`]; with `own_duration` the step is t_c/`per_tc` of the law's
/// own contact duration (for `no_tension`, the force-free separation's),
/// else of the classic t_c = π/(ω_n √(1 − ζ²)).
fn collide_by<const D: usize>(integrator: Integrator, zeta: f64, no_tension: bool, phase: f64, per_tc: f64, own_duration: bool) -> Collision {
    let (m, r, k): (f64, f64, f64) = (0.265, 0.005, 1e6);
    let m_eff = 0.5 * m;
    let wn = (k / m_eff).sqrt();
    let eta = 2.0 * zeta * (m_eff * k).sqrt();
    let tc = if own_duration && no_tension { force_free_separation(zeta).1 / wn } else { PI / (wn * (1.0 - zeta * zeta).sqrt()) };
    let dt = tc / per_tc;
    let mut mat = material(k, eta, 0.0, false);
    mat.no_tension = no_tension;
    let v0 = 0.5;
    let x = unit::<D>(0);
    // Touch `phase` of a sub-step after the 10th.
    let gap = (10.0 + phase) * v0 * dt;
    let g = grains(&[x * 0.0, x * (2.0 * r + gap)], &[x * (0.5 * v0), x * (-0.5 * v0)], r, m);
    let mut p = params(1, Vector::zero());
    p.integrator = integrator;
    let mut dem = Dem::new(g, WallDisks::default(), vec![], vec![mat], p).unwrap();
    let (mut t_in, mut t_out) = (None, None);
    let mut prev: Option<(f64, f64)> = None; // (time, signal)
    for _ in 0..(8.0 * per_tc) as usize {
        let g = &dem.grains;
        let delta = 2.0 * r - (g.pos[1] - g.pos[0]).norm();
        let u_n = (g.vel[0] - g.vel[1]).dot(&x);
        // The signal whose zero ends the contact: overlap, or k δ + η δ̇.
        let signal = if no_tension { k * delta + eta * u_n } else { delta };
        if t_in.is_none() {
            if delta > 0.0 {
                // Free flight before contact: the overlap grew at v0.
                t_in = Some(dem.time - delta / v0);
            }
        } else if t_out.is_none() && signal <= 0.0 {
            let (t0, s0) = prev.unwrap();
            t_out = Some(t0 + (dem.time - t0) * s0 / (s0 - signal));
        }
        prev = Some((dem.time, signal));
        dem.step(dt).unwrap();
    }
    let g = &dem.grains;
    let v_after = (g.vel[1] - g.vel[0]).dot(&x);
    Collision { restitution: v_after / v0, duration_wn: (t_out.unwrap() - t_in.unwrap()) * wn }
}

fn analytic_restitution(zeta: f64) -> f64 {
    (-PI * zeta / (1.0 - zeta * zeta).sqrt()).exp()
}

fn analytic_duration_wn(zeta: f64) -> f64 {
    PI / (1.0 - zeta * zeta).sqrt()
}

/// The force-free separation variant (reference table columns *_force0),
/// from the exact solution of m x'' + η x' + k x = 0, x(0) = 0, x'(0) = v0:
/// x = (v0/ω_d) e^{−ζω t} sin(ω_d t); the force k x + η x' first vanishes at
/// the root of tan(ω_d t) = −2ζ√(1−ζ²)/(1−2ζ²) in (π/2, π]/ω_d.
fn force_free_separation(zeta: f64) -> (f64, f64) {
    let s = (1.0 - zeta * zeta).sqrt();
    // k x + η x' ∝ sin(φ) (1 − 2ζ²) + 2ζ s cos(φ), φ = ω_d t (ω_n = 1).
    let mut phi = (-(2.0 * zeta * s) / (1.0 - 2.0 * zeta * zeta)).atan();
    if phi <= 0.0 {
        phi += PI;
    }
    let t = phi / s;
    // Velocity at that time over v0.
    let v = (-zeta * t).exp() * ((phi).cos() - zeta / s * phi.sin());
    (-v, t)
}

/// Symplectic Euler feeds the dashpot the velocity of the last drift, half a
/// sub-step old, so the dissipation carries a first-order error ∝ ζ ω_n δt
/// (measured: −0.05 % at ζ = 0.1, −0.7 % at 0.3, −1.7 % at 0.5 for
/// δt = t_c/50; halved at t_c/100). A second-order dashpot velocity halves
/// the stability limit of the paper's over-damped lump, which matters more.
/// Checked wherever in a sub-step the grains touch:
/// - default law (`no_tension`) against the force-free separation of the
///   reference table: at δt = t_c/50, e within 1 % and t_c within 2 % for
///   ζ = 0.1 and 0.3, and within 2 % / 2.5 % for ζ = 0.5, which meets 1 % /
///   2 % at t_c/100;
/// - a dashpot that may pull at parting, against the classic closed forms:
///   ζ ≤ 0.3 within 1.5 % / 2 % at t_c/50; ζ = 0.5 within 4.5 % at t_c/50 and
///   2.5 % at t_c/100 (the parting falls anywhere within a sub-step).
#[test]
fn binary_collision_restitution_and_duration_2d_and_3d() {
    let within = |what: &str, got: f64, want: f64, tol: f64| assert!((got - want).abs() < tol * want, "{what}: {got} vs {want} (tolerance {} %)", 100.0 * tol);
    for zeta in [0.1, 0.3, 0.5] {
        let (e0, tc0) = force_free_separation(zeta);
        let (e, tc) = (analytic_restitution(zeta), analytic_duration_wn(zeta));
        let coarse = if zeta < 0.4 { (0.01, 0.02) } else { (0.02, 0.025) };
        for phase in [0.0, 0.25, 0.5, 0.75] {
            for (dim, c) in [("2D", collide::<2>(zeta, true, phase, 50.0)), ("3D", collide::<3>(zeta, true, phase, 50.0))] {
                within(&format!("{dim} ζ={zeta} phase {phase}: e"), c.restitution, e0, coarse.0);
                within(&format!("{dim} ζ={zeta} phase {phase}: t_c ω_n"), c.duration_wn, tc0, coarse.1);
            }
            let fine = collide::<2>(zeta, true, phase, 100.0);
            within(&format!("t_c/100 ζ={zeta} phase {phase}: e"), fine.restitution, e0, 0.01);
            within(&format!("t_c/100 ζ={zeta} phase {phase}: t_c ω_n"), fine.duration_wn, tc0, 0.02);
            let pulling = collide::<2>(zeta, false, phase, 50.0);
            within(&format!("pulling ζ={zeta} phase {phase}: e"), pulling.restitution, e, if zeta < 0.4 { 0.015 } else { 0.045 });
            within(&format!("pulling ζ={zeta} phase {phase}: t_c ω_n"), pulling.duration_wn, tc, 0.02);
            if zeta > 0.4 {
                within(&format!("pulling t_c/100 ζ={zeta} phase {phase}: e"), collide::<2>(zeta, false, phase, 100.0).restitution, e, 0.025);
            }
        }
    }
}

// --- incline --------------------------------------------------------------

#[derive(Clone, Copy, Debug, PartialEq)]
enum Shape {
    Disk,
    Sphere,
    Block,
}

/// Acceleration along the slope and R × angular acceleration (closed forms
/// of the reference table).
fn incline_analytic(shape: Shape, mu: f64, theta: f64) -> (f64, f64) {
    let g = 9.81;
    let (s, c) = (theta.sin(), theta.cos());
    let slide = g * (s - mu * c);
    match shape {
        Shape::Block => (if theta.tan() <= mu { 0.0 } else { slide }, 0.0),
        Shape::Disk | Shape::Sphere => {
            let (roll, ratio, arm) = if shape == Shape::Disk { (2.0 / 3.0, 3.0, 2.0) } else { (5.0 / 7.0, 3.5, 2.5) };
            if theta.tan() <= ratio * mu {
                (roll * g * s, roll * g * s)
            } else {
                (slide, arm * mu * g * c)
            }
        }
    }
}

/// A grain released at rest on a plane tilted by θ (gravity tilted
/// instead): acceleration along the slope and R × angular acceleration,
/// fitted by least squares to v(t) and ω(t) R over the last 80 % of 0.3 s.
fn incline<const D: usize>(shape: Shape, mu: f64, theta: f64) -> (f64, f64) {
    incline_by::<D>(Integrator::Explicit, 10, 1e-4, shape, mu, theta)
}

/// [`incline`] with `substeps` steps of the given integrator per `dt`.
fn incline_by<const D: usize>(integrator: Integrator, substeps: usize, dt: f64, shape: Shape, mu: f64, theta: f64) -> (f64, f64) {
    let (m, r, k): (f64, f64, f64) = (0.1, 0.005, 1e5);
    let zeta = 0.5;
    let eta = 2.0 * zeta * (m * k).sqrt();
    let mut mat = material(k, eta, mu, false);
    mat.shear_stiffness = 0.5 * k;
    mat.shear_damping = 0.5 * eta;
    mat.no_tension = true;
    let gv = 9.81;
    let up = unit::<D>(D - 1);
    let down_slope = unit::<D>(0);
    let gravity = down_slope * (gv * theta.sin()) - up * (gv * theta.cos());
    let sag = m * gv * theta.cos() / k;
    let mut g = grains(&[up * (r - sag)], &[Vector::zero()], r, m);
    if shape == Shape::Block {
        g.inertia[0] = f64::INFINITY;
    }
    let plane = Plane { point: Vector::zero(), normal: up, material: 0 };
    let mut p = params(substeps, gravity);
    p.integrator = integrator;
    p.domain_min = Vector([-100.0; D]);
    p.domain_max = Vector([100.0; D]);
    let mut dem = Dem::new(g, WallDisks::default(), vec![plane], vec![mat], p).unwrap();
    let spin_axis = if D == 2 { 2 } else { 1 };
    // Rolling towards +x without slip: ω_z = −v/R in 2D (up = y), ω_y = +v/R
    // in 3D (up = z).
    let sign = if D == 2 { -1.0 } else { 1.0 };
    let (mut ts, mut vs, mut ws) = (vec![], vec![], vec![]);
    while dem.time < 0.3 - 1e-12 {
        dem.step(dt).unwrap();
        if dem.time > 0.06 {
            ts.push(dem.time);
            vs.push(dem.grains.vel[0].dot(&down_slope));
            ws.push(sign * dem.grains.spin[0][spin_axis] * r);
        }
    }
    (slope(&ts, &vs), slope(&ts, &ws))
}

fn slope(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx) * (a - mx)).sum();
    sxy / sxx
}

fn check_incline(shape: Shape, mu: f64, theta_deg: f64, got: (f64, f64)) {
    let theta = theta_deg.to_radians();
    let (a, ar) = incline_analytic(shape, mu, theta);
    let scale = 9.81 * theta.sin();
    // 2 % of the value, or of g sin θ where the value is zero (sticking).
    let tol = |x: f64| 0.02 * if x.abs() > 1e-9 { x.abs() } else { scale };
    assert!((got.0 - a).abs() < tol(a), "{shape:?} μ={mu} θ={theta_deg}: a = {} vs {a}", got.0);
    assert!((got.1 - ar).abs() < tol(ar), "{shape:?} μ={mu} θ={theta_deg}: αR = {} vs {ar}", got.1);
}

#[test]
fn disk_sphere_and_block_on_an_incline() {
    for mu in [0.3, 0.5] {
        for theta in [10.0, 20.0, 30.0, 45.0, 60.0] {
            check_incline(Shape::Disk, mu, theta, incline::<2>(Shape::Disk, mu, f64::to_radians(theta)));
            check_incline(Shape::Sphere, mu, theta, incline::<3>(Shape::Sphere, mu, f64::to_radians(theta)));
            check_incline(Shape::Block, mu, theta, incline::<2>(Shape::Block, mu, f64::to_radians(theta)));
        }
    }
}

// --- reference tables -------------------------------------------------------

/// A reference table shipped with the Python package (python/demps/validation/data/).
fn reference_file(name: &str) -> String {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../python/demps/validation/data").join(name);
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn rows(text: &str) -> Vec<Vec<String>> {
    text.lines().filter(|l| !l.starts_with('#')).skip(1).map(|l| l.split(',').map(|s| s.trim().to_string()).collect()).collect()
}

#[test]
fn reference_tables_match_the_closed_forms() {
    let rest = reference_file("dem_linear_spring_dashpot_restitution.csv");
    for r in rows(&rest) {
        let f: Vec<f64> = r.iter().map(|x| x.parse().unwrap()).collect();
        let zeta = f[0];
        assert!((analytic_restitution(zeta) - f[2]).abs() < 1e-5, "e at ζ={zeta}");
        assert!((analytic_duration_wn(zeta) - f[4]).abs() < 1e-5, "t_c at ζ={zeta}");
        if zeta > 0.0 {
            let (e0, t0) = force_free_separation(zeta);
            assert!((e0 - f[6]).abs() < 2e-4, "force-free e at ζ={zeta}: {e0} vs {}", f[6]);
            assert!((t0 - f[7]).abs() < 2e-3, "force-free t_c at ζ={zeta}: {t0} vs {}", f[7]);
        }
    }
    let incl = reference_file("dem_incline_rolling_sliding_analytic.csv");
    for r in rows(&incl) {
        let shape = match r[0].as_str() {
            "disk2D" => Shape::Disk,
            "sphere3D" => Shape::Sphere,
            _ => Shape::Block,
        };
        let (mu, th): (f64, f64) = (r[1].parse().unwrap(), r[2].parse().unwrap());
        let (a, ar) = incline_analytic(shape, mu, th.to_radians());
        assert!((a - r[4].parse::<f64>().unwrap()).abs() < 2e-4, "{r:?}");
        assert!((ar - r[5].parse::<f64>().unwrap()).abs() < 2e-4, "{r:?}");
    }
}


// --- cohesion, conservation, stability -------------------------------------------

/// The paper's lump: a regular hexagon of side 4 in hexagonal packing
/// (37 = 1 + 6 + 12 + 18 grains, 90 bonds) centred at `c`.
fn hex_lump(c: Vector<2>, d: f64) -> Vec<Vector<2>> {
    let mut out = vec![];
    for r in -3i32..=3 {
        for q in -3i32..=3 {
            if (q + r).abs() <= 3 {
                out.push(c + Vector([d * (q as f64 + 0.5 * r as f64), d * (r as f64) * 3f64.sqrt() / 2.0]));
            }
        }
    }
    out
}

fn mud_grains(pos: &[Vector<2>]) -> Grains<2> {
    let (d, rho) = (0.01, 2650.0);
    grains(pos, &vec![Vector::zero(); pos.len()], 0.5 * d, rho * d * d)
}

#[test]
fn a_bonded_pair_pulled_apart_breaks_at_ten_percent_and_not_before() {
    bonded_pair_breaks(Integrator::Explicit, 100);
    // One implicit step per 1e-3 s (the explicit sub-step is 1e-5 s).
    bonded_pair_breaks(Integrator::Implicit, 1);
}

/// The pair driven apart at 0.01 m/s: no break before 10 % separation, then
/// a break within one (sub-)step of it, carrying k_n 0.1 d + η_n v.
fn bonded_pair_breaks(integrator: Integrator, substeps: usize) {
    let d = 0.01;
    let v = 0.01; // relative speed [m/s]
    let mut g = grains(&[Vector([0.0, 0.0]), Vector([d, 0.0])], &[Vector([-0.5 * v, 0.0]), Vector([0.5 * v, 0.0])], 0.5 * d, 1.0);
    // Infinite mass: the pair is driven at constant speed whatever it carries.
    g.mass = vec![f64::INFINITY; 2];
    let mud = ContactMaterial::mud();
    let mut p = params(substeps, Vector::zero());
    p.integrator = integrator;
    let mut dem = Dem::new(g, WallDisks::default(), vec![], vec![mud.clone()], p).unwrap();
    assert_eq!(dem.bond_touching(1e-6), 1);
    let dt: f64 = 1e-3;
    let sub = dt / substeps as f64;
    let t_break = 0.1 * d / v;
    while dem.time < t_break - sub - 1e-12 {
        let s = dem.step(dt.min(t_break - sub - dem.time)).unwrap();
        assert_eq!(s.broken, 0, "broke early at t = {}", dem.time);
        assert_eq!(s.bonds, 1);
    }
    while dem.broken.is_empty() && dem.time < 2.0 * t_break {
        dem.step(sub).unwrap();
    }
    let b = dem.broken[0];
    assert_eq!(b.ids, (0, 1));
    assert!((b.time - t_break).abs() <= 1.01 * sub, "broke at {} s, expected {t_break} s", b.time);
    // Spring k_n × 0.1 d plus the dashpot η_n v.
    let expect = mud.normal_stiffness * 0.1 * d + mud.normal_damping * v;
    assert!((b.tension - expect).abs() < 0.01 * expect, "tension {} N vs {expect} N", b.tension);
    assert!(dem.contacts.is_empty());
}

/// A closed system of cohesive and frictional grains, overlapping and
/// spinning: Σ m v and Σ (x × m v + I ω) are conserved to round-off.
/// Returns the largest |ΔL_k| / L after 0.02 s in `steps` steps.
fn momentum_is_conserved<const D: usize>(integrator: Integrator, steps: usize) -> f64 {
    let n_side = 4usize;
    let d = 0.01;
    let mut pos = vec![];
    let mut vel = vec![];
    let mut seed = 7u64;
    let mut rnd = || {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    for k in 0..n_side.pow(D as u32) {
        let mut x = Vector::<D>::zero();
        let mut u = Vector::<D>::zero();
        let mut rest = k;
        for a in 0..D {
            x[a] = (rest % n_side) as f64 * 0.97 * d + 0.02 * d * rnd();
            u[a] = 0.2 * rnd();
            rest /= n_side;
        }
        pos.push(x);
        vel.push(u);
    }
    let n = pos.len();
    let mut g = grains(&pos, &vel, 0.5 * d, 0.01);
    for i in 0..n {
        g.spin[i] = [10.0 * rnd(), 10.0 * rnd(), 10.0 * rnd()];
        if D == 2 {
            g.spin[i][0] = 0.0;
            g.spin[i][1] = 0.0;
        }
        g.material[i] = (i % 2) as u16;
    }
    let sticky = material(1e4, 5.0, 0.4, true);
    let loose = material(1e4, 5.0, 0.4, false);
    let mut p = params(if integrator == Integrator::Explicit { 50 } else { 1 }, Vector::zero());
    p.integrator = integrator;
    let mut dem = Dem::new(g, WallDisks::default(), vec![], vec![sticky, loose], p).unwrap();
    dem.bond_touching(0.05);
    let (p0, l0) = dem.momentum();
    let g = &dem.grains;
    let p_scale: f64 = (0..n).map(|i| g.mass[i] * g.vel[i].norm()).sum();
    let l_scale: f64 = (0..n).map(|i| g.mass[i] * g.vel[i].norm() * g.pos[i].norm() + g.inertia[i] * g.spin[i].iter().map(|w| w.abs()).sum::<f64>()).sum();
    let mut touched = 0;
    for _ in 0..steps {
        let s = dem.step(0.02 / steps as f64).unwrap();
        touched = touched.max(s.contacts);
    }
    assert!(touched > n, "the test needs contacts ({touched})");
    let (p1, l1) = dem.momentum();
    assert!((p1 - p0).norm() < 1e-13 * p_scale, "Δp = {:?}", (p1 - p0).0);
    (0..3).map(|k| (l1[k] - l0[k]).abs() / l_scale).fold(0.0, f64::max)
}

#[test]
fn linear_and_angular_momentum_are_conserved_to_round_off() {
    // Explicit: both to round-off (the pair's torques balance its force
    // couple at the positions where it acts).
    for dl in [momentum_is_conserved::<2>(Integrator::Explicit, 40), momentum_is_conserved::<3>(Integrator::Explicit, 40)] {
        assert!(dl < 1e-13, "explicit ΔL/L = {dl:e}");
    }
    // Implicit: Σ m v to round-off (each contact force acts on its pair
    // with opposite signs); Σ (x × m v + I ω) not exactly (the scheme is
    // not symplectic), and only about to first order through the many
    // collisions of this set. Measured ΔL/L after 0.02 s: 1.0e-4 (2D) and
    // 3.9e-5 (3D) with 40 steps, 4.8e-5 and 1.4e-5 with 80. The smooth case
    // is `implicit_spinning_bonded_pair_keeps_its_angular_momentum`.
    for (coarse, fine) in [(momentum_is_conserved::<2>(Integrator::Implicit, 40), momentum_is_conserved::<2>(Integrator::Implicit, 80)), (momentum_is_conserved::<3>(Integrator::Implicit, 40), momentum_is_conserved::<3>(Integrator::Implicit, 80))] {
        eprintln!("implicit ΔL/L: {coarse:e} (40 steps), {fine:e} (80 steps)");
        assert!(coarse < 1e-3 && fine < 0.6 * coarse, "implicit ΔL/L = {coarse:e} with 40 steps, {fine:e} with 80");
    }
}

/// The four walls of the square [0, side]², as planes facing inwards.
fn square_box(side: f64) -> Vec<Plane<2>> {
    let (lo, hi) = (Vector([0.0, 0.0]), Vector([side, side]));
    [(lo, [1.0, 0.0]), (lo, [0.0, 1.0]), (hi, [-1.0, 0.0]), (hi, [0.0, -1.0])].into_iter().map(|(point, n)| Plane { point, normal: Vector(n), material: 0 }).collect()
}

#[test]
fn energy_never_grows_in_a_closed_box() {
    // A frictional, damped gas between four planes without gravity: the
    // energy at every instant without contacts is at most the last one.
    let d = 0.01;
    let mut pos = vec![];
    let mut vel = vec![];
    for k in 0..25 {
        pos.push(Vector([0.02 + 0.025 * (k % 5) as f64, 0.02 + 0.025 * (k / 5) as f64]));
        let a = k as f64 * 2.4;
        vel.push(Vector([a.cos(), a.sin()]));
    }
    let mut g = grains(&pos, &vel, 0.5 * d, 0.01);
    for (i, w) in g.spin.iter_mut().enumerate() {
        w[2] = 50.0 * ((i as f64) * 0.7).sin();
    }
    let mut mat = material(1e4, 0.0, 0.3, false);
    mat.no_tension = true;
    let zeta = 0.2;
    mat.normal_damping = 2.0 * zeta * (0.005f64 * 1e4).sqrt();
    mat.shear_damping = mat.normal_damping / 3.0;
    let box_planes = square_box(0.14);
    let mut dem = Dem::new(g, WallDisks::default(), box_planes, vec![mat], params(1, Vector::zero())).unwrap();
    let mut last_free = dem.energy().total();
    let e0 = last_free;
    let mut free_instants = 0;
    for _ in 0..20000 {
        let s = dem.step(2e-5).unwrap();
        if s.contacts == 0 {
            let e = dem.energy().total();
            assert!(e <= last_free * (1.0 + 1e-12), "energy grew from {last_free} to {e} at t = {}", dem.time);
            last_free = e;
            free_instants += 1;
        }
    }
    assert!(free_instants > 100 && last_free < 0.9 * e0, "{free_instants} free instants, E {e0} -> {last_free}");
}

#[test]
fn a_bonded_lump_at_rest_on_a_floor_stays_at_rest() {
    // The paper's lump and constants, δt = Δt_MPS/100 = 5e-7 s, resting on
    // a non-cohesive floor under gravity for 0.05 s.
    let d = 0.01;
    let pos = hex_lump(Vector([0.0, 0.5 * d + 3.0 * d * 3f64.sqrt() / 2.0]), d);
    let g = mud_grains(&pos);
    let mut floor = ContactMaterial::mud();
    floor.cohesion = false;
    let planes = vec![Plane { point: Vector::zero(), normal: Vector([0.0, 1.0]), material: 1 }];
    let mut dem = Dem::new(g, WallDisks::default(), planes, vec![ContactMaterial::mud(), floor], params(100, Vector([0.0, -9.81]))).unwrap();
    assert_eq!(dem.bond_touching(1e-6), 90);
    let start = dem.grains.pos.clone();
    for _ in 0..1000 {
        let s = dem.step(5e-5).unwrap();
        assert_eq!((s.bonds, s.broken), (90, 0));
    }
    let vmax = dem.grains.vel.iter().map(|v| v.norm()).fold(0.0, f64::max);
    let dmax = dem.grains.pos.iter().zip(&start).map(|(a, b)| (*a - *b).norm()).fold(0.0, f64::max);
    // The over-damped springs creep to that sag with τ = η_n/k_n = 0.1 s:
    // ~2e-4 m/s, against 0.5 m/s had it fallen.
    assert!(vmax < 1e-3, "max speed {vmax} m/s");
    // The lump sags under its weight by ~ m g (rows) / k_n = 2e-5 m.
    assert!(dmax < 0.01 * d, "moved {dmax} m");
}

/// Largest speed after 2 000 sub-steps of `dt` of the free paper lump
/// (no gravity, a small random shake), or infinity if it blew up.
fn shaken_lump_speed(dt: f64) -> (f64, usize) {
    let d = 0.01;
    let pos = hex_lump(Vector([0.5, 0.5]), d);
    let mut g = mud_grains(&pos);
    for (i, v) in g.vel.iter_mut().enumerate() {
        *v = Vector([1e-3 * ((i * 7) as f64).sin(), 1e-3 * ((i * 13) as f64).cos()]);
    }
    let mut dem = Dem::new(g, WallDisks::default(), vec![], vec![ContactMaterial::mud()], params(100, Vector::zero())).unwrap();
    dem.bond_touching(1e-6);
    let warnings = dem.stability_warnings(dt).len();
    for _ in 0..20 {
        match dem.step(100.0 * dt) {
            Ok(_) => {}
            Err(_) => return (f64::INFINITY, warnings),
        }
    }
    (dem.grains.vel.iter().map(|v| v.norm()).fold(0.0, f64::max), warnings)
}

#[test]
fn the_stability_guard_matches_the_paper_lump() {
    // The paper lump (docs/physics.md §15): stable at 5e-7 s, unstable at 2e-6 s; the dashpot limit
    // 2 m/(Z η_n) = 2 × 0.265/(6 × 1e5) = 8.8e-7 s sits between.
    let (v_ok, w_ok) = shaken_lump_speed(5e-7);
    assert!(v_ok < 2e-3 && w_ok == 0, "5e-7 s: speed {v_ok}, {w_ok} warnings");
    let (v_bad, w_bad) = shaken_lump_speed(2e-6);
    assert!(v_bad > 1.0 && w_bad == 1, "2e-6 s: speed {v_bad}, {w_bad} warnings");
    let d = 0.01;
    let mut dem = Dem::new(mud_grains(&hex_lump(Vector([0.5, 0.5]), d)), WallDisks::default(), vec![], vec![ContactMaterial::mud()], params(100, Vector::zero())).unwrap();
    dem.bond_touching(1e-6);
    let w = dem.stability_warnings(1e-6);
    assert_eq!(w.len(), 1);
    assert_eq!(w[0].limit, "dashpot");
    assert!((w[0].limit_dt - 2.0 * 0.265 / 6e5).abs() < 1e-12, "{}", w[0].message);
}

/// 36 grains (d = 1 cm, frictional, no tension) flying apart at 3 m/s in
/// all directions inside an 8 cm box: the colliding set-up of the
/// contact-list tests, stepped with `p`.
fn colliding_in_a_box(p: DemParams<2>) -> Dem<2> {
    let d = 0.01;
    let mut pos = vec![];
    let mut vel = vec![];
    for k in 0..36 {
        pos.push(Vector([0.01 + 0.012 * (k % 6) as f64, 0.01 + 0.012 * (k / 6) as f64]));
        let a = k as f64 * 1.7;
        vel.push(Vector([3.0 * a.cos(), 3.0 * a.sin()]));
    }
    let g = grains(&pos, &vel, 0.5 * d, 0.01);
    let mut mat = material(1e4, 1.0, 0.3, false);
    mat.no_tension = true;
    Dem::new(g, WallDisks::default(), square_box(0.08), vec![mat], p).unwrap()
}

#[test]
fn a_small_skin_with_rebuilds_gives_the_same_run_as_a_large_one() {
    // Fast grains and a skin of 5 % of d force rebuilds inside the outer
    // step; the trajectories must equal those of a skin no grain outruns,
    // bit for bit: no contact is ever missed.
    let run = |skin: f64| {
        let mut p = params(200, Vector([0.0, -9.81]));
        p.skin = skin;
        let mut dem = colliding_in_a_box(p);
        let mut rebuilds = 0;
        for _ in 0..10 {
            rebuilds += dem.step(2e-3).unwrap().rebuilds;
        }
        (dem.grains.pos.clone(), dem.grains.spin.clone(), rebuilds)
    };
    let (pa, wa, ra) = run(0.0005);
    let (pb, wb, rb) = run(0.5);
    assert!(ra > 10 && rb == 0, "rebuilds: {ra} with the small skin, {rb} with the large");
    assert_eq!(pa, pb);
    assert_eq!(wa, wb);
}
/// The implicit step keeps its candidate list across steps while it still
/// covers them (`Dem::implicit_list`, docs/physics.md §15.1): colliding
/// grains with friction in a box, one implicit step of 2e-4 s at a time,
/// with no configured skin (the list rebuilt every few steps) and with a
/// skin of 50 d (every pair a candidate, the list never rebuilt), must run
/// bit for bit alike: a candidate that does not touch adds exact zeros.
#[test]
fn the_implicit_run_does_not_depend_on_its_candidate_list() {
    let run = |skin: f64| {
        let mut p = params(1, Vector([0.0, -9.81]));
        p.integrator = Integrator::Implicit;
        p.skin = skin;
        let mut dem = colliding_in_a_box(p);
        let mut touched = 0;
        for _ in 0..100 {
            touched = touched.max(dem.step(2e-4).unwrap().contacts);
        }
        (dem.grains.pos.clone(), dem.grains.vel.clone(), dem.grains.spin.clone(), touched)
    };
    let (pa, va, wa, ca) = run(0.0);
    let (pb, vb, wb, _) = run(0.5);
    assert!(ca >= 10, "{ca} contacts at most: the run must collide");
    assert_eq!(pa, pb);
    assert_eq!(va, vb);
    assert_eq!(wa, wb);
}

/// From 4096 grains on, the implicit step's CG runs its grain loops in
/// parallel and adds their sums over fixed chunks of grains: a run gives
/// the same bits on one thread and on two, and Σ m v stays to round-off.
#[test]
fn a_large_implicit_lump_gives_the_same_bits_on_one_and_two_threads() {
    let (d, side) = (0.01, 38i32);
    let mut pos = vec![];
    for r in -(side - 1)..side {
        for q in -(side - 1)..side {
            if (q + r).abs() < side {
                pos.push(Vector([d * (q as f64 + 0.5 * r as f64), d * (r as f64) * 3f64.sqrt() / 2.0]));
            }
        }
    }
    assert!(pos.len() >= 4096, "{} grains: the chunked path needs 4096", pos.len());
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let mut g = mud_grains(&pos);
            for (i, v) in g.vel.iter_mut().enumerate() {
                *v = Vector([0.05 * ((i * 7) as f64).sin(), 0.05 * ((i * 13) as f64).cos()]);
                g.spin[i][2] = 5.0 * ((i * 3) as f64).sin();
            }
            let mut p = params(1, Vector::zero());
            p.integrator = Integrator::Implicit;
            let mut dem = Dem::new(g, WallDisks::default(), vec![], vec![ContactMaterial::mud()], p).unwrap();
            dem.bond_touching(1e-6);
            let p0 = dem.momentum().0;
            let mut iterations = 0;
            for _ in 0..5 {
                iterations += dem.step(2.5e-4).unwrap().iterations;
            }
            assert!(iterations > 0, "the solves must iterate");
            (dem.grains.pos.clone(), dem.grains.vel.clone(), dem.grains.spin.clone(), p0, dem.momentum().0)
        })
    };
    let (x1, v1, w1, p0, p1) = run(1);
    let (x2, v2, w2, _, _) = run(2);
    assert_eq!(x1, x2);
    assert_eq!(v1, v2);
    assert_eq!(w1, w2);
    let scale = 0.05 * pos.len() as f64 * 2650.0 * d * d;
    assert!((p1 - p0).norm() < 1e-13 * scale, "Δp = {:?}", (p1 - p0).0);
}

/// The measured errors behind the tolerances above:
/// `cargo test --release -p demps-core --test dem collision_error_table -- --ignored --nocapture`
#[test]
#[ignore]
fn collision_error_table() {
    for zeta in [0.1, 0.3, 0.5] {
        let (e, tc) = force_free_separation(zeta);
        for phase in [0.0, 0.25, 0.5, 0.75] {
            let c = collide::<2>(zeta, true, phase, 100.0);
            let c2 = collide::<2>(zeta, false, phase, 100.0);
            eprintln!("zeta {zeta} phase {phase}: no-tension e {:+.3}% tc {:+.3}% | pulling e {:+.3}% tc {:+.3}%", 100.0 * (c.restitution / e - 1.0), 100.0 * (c.duration_wn / tc - 1.0), 100.0 * (c2.restitution / analytic_restitution(zeta) - 1.0), 100.0 * (c2.duration_wn / analytic_duration_wn(zeta) - 1.0));
        }
    }
}

// --- the implicit integrator ---------------------------------------------------

/// The implicit integrator's collision errors at one step per t_c/10 and t_c/50:
/// `cargo test --release -p demps-core --test dem implicit_collision_error_table -- --ignored --nocapture`
#[test]
#[ignore]
fn implicit_collision_error_table() {
    for per_tc in [10.0, 50.0] {
        for zeta in [0.1, 0.3, 0.5, 0.9] {
            let (e, tc) = force_free_separation(zeta);
            let row: Vec<String> = [0.0, 0.25, 0.5, 0.75]
                .iter()
                .map(|&phase| {
                    let c = collide_by::<2>(Integrator::Implicit, zeta, true, phase, per_tc, true);
                    let pull = collide_by::<2>(Integrator::Implicit, zeta, false, phase, per_tc, true);
                    format!("e {:+.3}% tc {:+.3}% (pulling e {:+.2}%)", 100.0 * (c.restitution / e - 1.0), 100.0 * (c.duration_wn / tc - 1.0), 100.0 * (pull.restitution / analytic_restitution(zeta) - 1.0))
                })
                .collect();
            eprintln!("t_c/{per_tc} zeta {zeta}: {}", row.join(" | "));
        }
    }
}

/// Restitution and contact duration of the tension-free law at one implicit
/// step per t_c/10 and t_c/50 (t_c the law's own duration, the force-free
/// separation of the reference table), wherever in a step the grains touch.
/// Targets: e within 2 % at t_c/10 and 1 % at t_c/50 for ζ ≤ 0.9 (measured
/// by `implicit_collision_error_table`: at most 1.0 % and 0.05 %); the
/// duration, interpolated by the test between steps, within 2.5 % and 0.2 %.
#[test]
fn implicit_binary_collision_restitution_and_duration_2d_and_3d() {
    let within = |what: &str, got: f64, want: f64, tol: f64| assert!((got - want).abs() < tol * want, "{what}: {got} vs {want} (tolerance {} %)", 100.0 * tol);
    for (per_tc, tol_e, tol_t) in [(10.0, 0.02, 0.025), (50.0, 0.01, 0.002)] {
        for zeta in [0.1, 0.3, 0.5, 0.9] {
            let (e, tc) = force_free_separation(zeta);
            for phase in [0.0, 0.25, 0.5, 0.75] {
                for (dim, c) in [("2D", collide_by::<2>(Integrator::Implicit, zeta, true, phase, per_tc, true)), ("3D", collide_by::<3>(Integrator::Implicit, zeta, true, phase, per_tc, true))] {
                    within(&format!("{dim} t_c/{per_tc} ζ={zeta} phase {phase}: e"), c.restitution, e, tol_e);
                    within(&format!("{dim} t_c/{per_tc} ζ={zeta} phase {phase}: t_c ω_n"), c.duration_wn, tc, tol_t);
                }
            }
        }
    }
}

/// The incline table (2 %) with one implicit step per 1e-4 s (t_c/30 of the
/// grain on the plane) and per 1e-3 s (t_c/3).
#[test]
fn implicit_disk_sphere_and_block_on_an_incline() {
    for mu in [0.3, 0.5] {
        for theta in [10.0, 20.0, 30.0, 45.0, 60.0] {
            let th = f64::to_radians(theta);
            for dt in [1e-4, 1e-3] {
                check_incline(Shape::Disk, mu, theta, incline_by::<2>(Integrator::Implicit, 1, dt, Shape::Disk, mu, th));
                check_incline(Shape::Sphere, mu, theta, incline_by::<3>(Integrator::Implicit, 1, dt, Shape::Sphere, mu, th));
                check_incline(Shape::Block, mu, theta, incline_by::<2>(Integrator::Implicit, 1, dt, Shape::Block, mu, th));
            }
        }
    }
}

/// The paper's lump and constants (k_n = 1e6, η_n = 1e5: explicit limit
/// 8.8e-7 s) with one implicit step per MPS step, 2.5e-4 s and 5e-5 s:
/// shaken in free space its speeds decay instead of growing; resting on a
/// floor under gravity for 0.1 s it stays there, every bond whole.
#[test]
fn implicit_paper_lump_is_stable_at_the_mps_step() {
    let d = 0.01;
    for dt in [2.5e-4, 5e-5] {
        let mut g = mud_grains(&hex_lump(Vector([0.5, 0.5]), d));
        for (i, v) in g.vel.iter_mut().enumerate() {
            *v = Vector([1e-3 * ((i * 7) as f64).sin(), 1e-3 * ((i * 13) as f64).cos()]);
        }
        let mut p = params(1, Vector::zero());
        p.integrator = Integrator::Implicit;
        let mut dem = Dem::new(g, WallDisks::default(), vec![], vec![ContactMaterial::mud()], p).unwrap();
        dem.bond_touching(1e-6);
        assert!(dem.stability_warnings(dt).is_empty());
        let p0 = dem.momentum().0;
        let spread = |dem: &Dem<2>| dem.grains.vel.iter().map(|v| (*v - p0 * (1.0 / (37.0 * 0.265))).norm()).fold(0.0, f64::max);
        let v0 = spread(&dem);
        for _ in 0..40 {
            dem.step(dt).unwrap();
        }
        let v1 = spread(&dem);
        assert!(v1 < v0, "dt {dt}: relative speeds grew from {v0} to {v1} m/s");

        let pos = hex_lump(Vector([0.0, 0.5 * d + 3.0 * d * 3f64.sqrt() / 2.0]), d);
        let mut floor = ContactMaterial::mud();
        floor.cohesion = false;
        let planes = vec![Plane { point: Vector::zero(), normal: Vector([0.0, 1.0]), material: 1 }];
        let mut p = params(1, Vector([0.0, -9.81]));
        p.integrator = Integrator::Implicit;
        let mut dem = Dem::new(mud_grains(&pos), WallDisks::default(), planes, vec![ContactMaterial::mud(), floor], p).unwrap();
        assert_eq!(dem.bond_touching(1e-6), 90);
        let start = dem.grains.pos.clone();
        let steps = (0.1 / dt).round() as usize;
        for _ in 0..steps {
            let s = dem.step(dt).unwrap();
            assert_eq!((s.bonds, s.broken), (90, 0));
        }
        let vmax = dem.grains.vel.iter().map(|v| v.norm()).fold(0.0, f64::max);
        let dmax = dem.grains.pos.iter().zip(&start).map(|(a, b)| (*a - *b).norm()).fold(0.0, f64::max);
        assert!(vmax < 1e-3, "dt {dt}: max speed {vmax} m/s");
        assert!(dmax < 0.01 * d, "dt {dt}: moved {dmax} m");
    }
}

/// A bonded pair spinning about its centre, no damping, one revolution
/// per `per_rev` steps: (relative change of |L|, of the separation) after 20 revolutions.
fn spinning_pair(integrator: Integrator, per_rev: f64) -> (f64, f64) {
    let d = 0.01;
    let omega = 20.0; // rad/s: 0.1 m/s tangential
    let mut g = grains(&[Vector([-0.5 * d, 0.0]), Vector([0.5 * d, 0.0])], &[Vector([0.0, -0.5 * d * omega]), Vector([0.0, 0.5 * d * omega])], 0.5 * d, 0.265);
    g.spin = vec![[0.0, 0.0, omega]; 2];
    let mut mat = ContactMaterial::mud();
    mat.normal_damping = 0.0;
    mat.shear_damping = 0.0;
    mat.normal_stiffness = 1e4;
    mat.shear_stiffness = 1e3;
    let mut p = params(1, Vector::zero());
    p.integrator = integrator;
    let mut dem = Dem::new(g, WallDisks::default(), vec![], vec![mat], p).unwrap();
    assert_eq!(dem.bond_touching(1e-6), 1);
    let l0 = dem.momentum().1[2];
    let dt = 2.0 * PI / omega / per_rev;
    for _ in 0..(20.0 * per_rev) as usize {
        if dem.step(dt).is_err() {
            return (f64::NAN, f64::NAN);
        }
    }
    let l1 = dem.momentum().1[2];
    let sep = (dem.grains.pos[1] - dem.grains.pos[0]).norm();
    ((l1 - l0) / l0, (sep - d) / d)
}

/// A bonded pair spinning about its centre (both grains turning with the
/// line between them, ω = 20 rad/s, k_n = 1e4 N/m, no damping), 20 turns.
/// The implicit step takes each contact's normal at the positions each
/// stage reaches (iterated within the step, docs/physics.md §15.1); with
/// the normal frozen at the start of the step the pair gained angular
/// momentum at about π ωh per turn and flew apart. Measured: |ΔL|/L =
/// 9.8e-4 at 320 steps per turn, 4.1e-3 at 160, 2.7e-2 at 80 (second
/// order; ω_n h = 0.27, 0.54, 1.1), losing it (the scheme damps); the
/// separation stays within 1 % of d, down to 20 steps per turn.
#[test]
fn implicit_spinning_bonded_pair_keeps_its_angular_momentum() {
    let (fine, ds) = spinning_pair(Integrator::Implicit, 320.0);
    assert!(fine.abs() < 2e-3 && ds.abs() < 0.015, "320 steps per turn: ΔL/L {fine:e}, Δsep/d {ds:e}");
    let (coarse, ds) = spinning_pair(Integrator::Implicit, 160.0);
    assert!(coarse.abs() < 1e-2 && ds.abs() < 0.015, "160 steps per turn: ΔL/L {coarse:e}, Δsep/d {ds:e}");
    assert!(coarse.abs() > 3.0 * fine.abs(), "second order: {coarse:e} at 160, {fine:e} at 320 steps per turn");
    let (_, ds) = spinning_pair(Integrator::Implicit, 20.0);
    assert!(ds.abs() < 0.015, "20 steps per turn: Δsep/d {ds:e}");
}

#[test]
#[ignore]
fn spinning_pair_table() {
    for per_rev in [20.0, 40.0, 80.0, 160.0, 320.0] {
        let (dl, ds) = spinning_pair(Integrator::Implicit, per_rev);
        eprintln!("implicit {per_rev} steps/rev: dL/L {dl:+.3e} dsep/d {ds:+.3e}");
    }
    let (dl, ds) = spinning_pair(Integrator::Explicit, 2000.0);
    eprintln!("explicit 2000 steps/rev: dL/L {dl:+.3e} dsep/d {ds:+.3e}");
}
