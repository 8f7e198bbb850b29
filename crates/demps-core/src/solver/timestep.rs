//! Δt control: a Courant check of a fixed step, or the next step limited
//! by the Courant number, the explicit viscosity and the solid model's own
//! limit (adaptive).

use crate::params::TimeParams;

/// The time-step policy of a run (`params.time`) on the lattice spacing l0.
pub(crate) struct StepControl<'a> {
    pub time: &'a TimeParams,
    pub l0: f64,
    /// The solid model's longest stable step (`SolidModel::max_dt`).
    pub solid_max_dt: f64,
}

/// The Courant number the run would need, above the limit.
pub(crate) struct CourantExceeded(pub f64);

impl StepControl<'_> {
    /// The Δt of the next step after a step of `dt_taken` that ended with
    /// the largest speed `max_speed` and Courant number `courant`, when the
    /// current next-step Δt is `dt_next` and `viscosity` is every
    /// particle's ν (read only when adaptive).
    pub(crate) fn next_dt(&self, dt_next: f64, dt_taken: f64, max_speed: f64, courant: f64, viscosity: &[f64]) -> Result<f64, CourantExceeded> {
        let (t, l0) = (self.time, self.l0);
        if !t.adaptive {
            if courant > t.courant_max {
                return Err(CourantExceeded(courant));
            }
            return Ok(dt_next);
        }
        let nu_max = viscosity.iter().cloned().fold(0.0, f64::max);
        let mut dt = t.dt_max.min(1.2 * dt_next.max(dt_taken)).min(self.solid_max_dt);
        if max_speed > 0.0 {
            dt = dt.min(t.courant_max * l0 / max_speed);
        }
        if nu_max > 0.0 {
            // Explicit viscosity: Δt ≤ 0.2 l0²/ν.
            dt = dt.min(0.2 * l0 * l0 / nu_max);
        }
        if dt < t.dt_min {
            return Err(CourantExceeded(max_speed * t.dt_min / l0));
        }
        Ok(dt)
    }
}
