//! Schemes: which operator, source term and surface test an MPS step uses.
//!
//! A scheme is a composition of named pieces (see `crate::mps`). `paper`
//! reproduces Koshizuka & Oka (1996) as used by Gotoh et al. (2003).

use crate::error::{input_err, Result};
use crate::params::positive;

/// Right-hand side of the pressure Poisson equation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SourceTerm {
    /// (1/Δt²)(n* − n0)/n0 (Koshizuka & Oka 1996).
    NumberDensity,
}

/// Discrete pressure gradient.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Gradient {
    /// (d/n0) Σ (p_j − p̂_i) r_ij w_ij/|r_ij|², p̂_i = min over neighbours
    /// (Koshizuka & Oka 1996): only repulsive, hence stable.
    MinimumPressure,
}

/// Free-surface detection.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SurfaceTest {
    /// n*_i < β n0 (Koshizuka & Oka 1996).
    NumberDensity,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Scheme {
    pub name: String,
    /// Radius of number density and gradient, in units of l0.
    pub re_number_density: f64,
    /// Radius of the Laplacian (viscosity and PPE), in units of l0.
    pub re_laplacian: f64,
    /// β of the number-density surface test.
    pub surface_beta: f64,
    /// Particles closer than this (units of l0) collide.
    pub collision_distance: f64,
    /// Restitution coefficient of the collision model.
    pub collision_restitution: f64,
    /// Artificial compressibility α [1/Pa] of the PPE (0: incompressible).
    pub compressibility: f64,
    /// Relaxation γ of the source term, b = γ (n* − n0)/(n0 Δt²); 1 is the
    /// plain method, values < 1 damp the pressure oscillation of standard
    /// MPS (as in the reference code of Koshizuka's group).
    pub source_relaxation: f64,
    /// Set negative PPE pressures to zero before the gradient.
    pub clamp_negative_pressure: bool,
    /// Extra neighbour-list radius in units of l0, so that one list built at
    /// r^n serves every operator of the step, also at the predicted r*.
    pub neighbour_skin: f64,
    pub source: SourceTerm,
    pub gradient: Gradient,
    pub surface: SurfaceTest,
}

impl Scheme {
    /// The method of Koshizuka & Oka (1996) and Gotoh et al. (2003). The
    /// paper leaves the source relaxation and compressibility open; the
    /// values are those of the reference MPS code of Koshizuka's group
    /// (γ = 0.2, α = 0.45e-9 1/Pa), without which the plain source term
    /// lets a hydrostatic tank boil (docs/physics.md).
    pub fn paper() -> Self {
        Scheme {
            name: "paper".into(),
            re_number_density: 2.1,
            re_laplacian: 4.0,
            surface_beta: 0.97,
            collision_distance: 0.5,
            collision_restitution: 0.2,
            compressibility: 0.45e-9,
            source_relaxation: 0.2,
            clamp_negative_pressure: true,
            neighbour_skin: 0.5,
            source: SourceTerm::NumberDensity,
            gradient: Gradient::MinimumPressure,
            surface: SurfaceTest::NumberDensity,
        }
    }

    pub fn by_name(name: &str) -> Option<Self> {
        match name {
            "paper" => Some(Self::paper()),
            _ => None,
        }
    }

    pub fn validate(&self) -> Result<()> {
        positive("re_number_density", self.re_number_density)?;
        positive("re_laplacian", self.re_laplacian)?;
        if self.re_number_density <= 1.0 || self.re_laplacian <= 1.0 {
            return input_err("re_number_density", "radii must exceed 1 l0 to reach the nearest neighbours");
        }
        if !(self.surface_beta > 0.0 && self.surface_beta < 1.0) {
            return input_err("surface_beta", format!("= {}: must be in (0, 1)", self.surface_beta));
        }
        if !(self.collision_distance >= 0.0 && self.collision_distance < 1.0) {
            return input_err("collision_distance", format!("= {}: must be in [0, 1)", self.collision_distance));
        }
        if !(0.0..=1.0).contains(&self.collision_restitution) {
            return input_err("collision_restitution", format!("= {}: must be in [0, 1]", self.collision_restitution));
        }
        if !(self.source_relaxation > 0.0 && self.source_relaxation <= 1.0) {
            return input_err("source_relaxation", format!("= {}: must be in (0, 1]", self.source_relaxation));
        }
        if !(self.neighbour_skin >= 0.0 && self.neighbour_skin.is_finite()) {
            return input_err("neighbour_skin", format!("= {}: must be >= 0", self.neighbour_skin));
        }
        if !(self.compressibility >= 0.0 && self.compressibility.is_finite()) {
            return input_err("compressibility", format!("= {}: must be >= 0", self.compressibility));
        }
        Ok(())
    }
}
