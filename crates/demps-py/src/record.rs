//! What the run loop records after every step, between two `advance`
//! calls: one row of probe readings (`demps_core::probes`) and one row per
//! rigid body, and one row of the water's force on the surface walls.
//! Python drains the rows after each call (`take_probe_rows`,
//! `take_body_rows`, `take_wall_rows`) into probes.csv, bodies.csv and
//! walls.csv.

use demps_core::framework::RigidBodies;
use demps_core::probes::{sample, Probe, ProbeInput};
use demps_core::Simulation as Sim;

/// Columns of a body row: time, body index, centroid (D), T (D),
/// orientation (w, x, y, z), ω (3), force (D), torque (3).
pub(crate) const fn body_row_width(d: usize) -> usize {
    2 + 3 * d + 4 + 3 + 3
}

/// The probes of a run and the rows recorded since the last drain.
#[derive(Default)]
pub(crate) struct Recorder<const D: usize> {
    pub probes: Vec<Probe<D>>,
    /// Rows of 1 + probes.len() values: time, then each probe's reading.
    pub probe_rows: Vec<f64>,
    /// Rows of `body_row_width(D)` values.
    pub body_rows: Vec<f64>,
    /// Rows of 1 + D × walls values: time, then each surface wall's force
    /// (pressure and viscous parts summed; docs/physics.md §18.11).
    pub wall_rows: Vec<f64>,
}

impl<const D: usize> Recorder<D> {
    /// Record the state `s` has reached at the end of a step.
    pub fn record(&mut self, s: &Sim<D>) {
        if !self.probes.is_empty() {
            let p = &s.particles;
            let input = ProbeInput { pos: &p.pos, kind: &p.kind, pressure: &p.pressure, density: &p.density, gravity: s.params.gravity };
            self.probe_rows.push(s.time);
            sample(&self.probes, &input, &mut self.probe_rows);
        }
        if let Some(w) = s.walls() {
            let f = s.wall_forces();
            self.wall_rows.push(s.time);
            for k in 0..w.count() {
                let total = f.pressure.get(k).copied().unwrap_or_default() + f.viscous.get(k).copied().unwrap_or_default();
                self.wall_rows.extend(total.0);
            }
        }
        let mut k = 0;
        if let Some(bodies) = s.solid_model::<RigidBodies<D>>() {
            for b in &bodies.bodies {
                self.body_rows.extend([s.time, k as f64]);
                self.body_rows.extend(b.centroid.0);
                self.body_rows.extend(b.velocity.0);
                self.body_rows.extend(b.orientation.0);
                self.body_rows.extend(b.spin);
                self.body_rows.extend(b.force.0);
                self.body_rows.extend(b.torque);
                k += 1;
            }
        }
        // free bodies of surface walls, after the bodies of particles: their
        // force and torque are the water's and the contacts' (docs/physics.md
        // §18.12), as a body of particles' are the water's and the walls'
        for b in s.surface_bodies() {
            self.body_rows.extend([s.time, k as f64]);
            self.body_rows.extend(b.position().0);
            self.body_rows.extend(b.velocity.0);
            self.body_rows.extend(b.orientation.0);
            self.body_rows.extend(b.spin);
            self.body_rows.extend((b.force + b.contact).0);
            self.body_rows.extend(std::array::from_fn::<f64, 3, _>(|a| b.torque[a] + b.contact_torque[a]));
            k += 1;
        }
    }
}
