//! Structure-of-arrays particle storage.
//!
//! One flat array per field, so kernels stream through memory and a later
//! GPU or MPI backend can move fields independently. `id` keeps each
//! particle's original index: storage may be reordered (cell order) while
//! users always see the order they created.

use crate::vector::Vector;

/// What a particle is. Stored as `u8` to keep arrays small.
#[repr(u8)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// Moves; takes part in every operator and the PPE.
    Fluid = 0,
    /// Fixed; solves the PPE (gives the wall its pressure) but does not move.
    Wall = 1,
    /// Fixed; only counted in the number density, so that wall particles
    /// near the boundary see a full neighbourhood (Koshizuka & Oka 1996).
    Dummy = 2,
    /// Spray that left the domain above the walls: removed from every
    /// interaction and frozen where it left (counted, not an error).
    Lost = 3,
    /// A particle of the solid phase (two-fluid's heavy phase, a DEM grain
    /// of dem-mps, a rigid-body particle): in the MPS step it is a fluid
    /// particle of its own density and viscosity; the solid framework acts
    /// on it after the step. Never shifted, so the phases stay apart.
    Solid = 4,
}

impl Kind {
    pub fn from_u8(k: u8) -> Option<Kind> {
        match k {
            0 => Some(Kind::Fluid),
            1 => Some(Kind::Wall),
            2 => Some(Kind::Dummy),
            3 => Some(Kind::Lost),
            4 => Some(Kind::Solid),
            _ => None,
        }
    }
    /// Takes part in the pressure solve and pressure gradient.
    #[inline]
    pub fn has_pressure(self) -> bool {
        matches!(self, Kind::Fluid | Kind::Wall | Kind::Solid)
    }
    /// Present in the neighbourhood of others.
    #[inline]
    pub fn interacts(self) -> bool {
        self != Kind::Lost
    }
    #[inline]
    pub fn moves(self) -> bool {
        matches!(self, Kind::Fluid | Kind::Solid)
    }
}

/// The particle state: everything the next step depends on, and nothing else.
#[derive(Clone, Debug, Default)]
pub struct Particles<const D: usize> {
    pub pos: Vec<Vector<D>>,
    pub vel: Vec<Vector<D>>,
    pub kind: Vec<Kind>,
    /// Density ρ_i [kg/m³] (per particle so that phases can differ).
    pub density: Vec<f64>,
    /// Kinematic viscosity ν_i [m²/s].
    pub viscosity: Vec<f64>,
    /// Pressure [Pa] of the last step (warm start of the next PPE solve).
    pub pressure: Vec<f64>,
    /// Particle number density n_i of the last step (at r*).
    pub number_density: Vec<f64>,
    /// Free-surface flag of the last step (Dirichlet p = 0).
    pub free_surface: Vec<bool>,
    /// Original index of each stored particle.
    pub id: Vec<u32>,
    /// Rigid body of each particle, [`NO_BODY`] for none; empty when the run
    /// has no rigid bodies.
    pub body: Vec<u32>,
}

/// `Particles::body` of a particle that belongs to no rigid body.
pub const NO_BODY: u32 = u32::MAX;

/// v ← (v[order[0]], v[order[1]], …), through `scratch`.
fn gather<T: Copy>(v: &mut Vec<T>, order: &[u32], scratch: &mut Vec<T>) {
    if v.is_empty() {
        return;
    }
    scratch.clear();
    scratch.extend(order.iter().map(|&i| v[i as usize]));
    std::mem::swap(v, scratch);
}

impl<const D: usize> Particles<D> {
    /// Store the particles in a new order: position k gets the particle
    /// that was at `order[k]`. Every field moves (ids too, so users still
    /// see the original order).
    pub fn permute(&mut self, order: &[u32]) {
        assert_eq!(order.len(), self.len());
        let mut vecs = Vec::new();
        gather(&mut self.pos, order, &mut vecs);
        gather(&mut self.vel, order, &mut vecs);
        let mut f = Vec::new();
        gather(&mut self.density, order, &mut f);
        gather(&mut self.viscosity, order, &mut f);
        gather(&mut self.pressure, order, &mut f);
        gather(&mut self.number_density, order, &mut f);
        let mut k = Vec::new();
        gather(&mut self.kind, order, &mut k);
        let mut b = Vec::new();
        gather(&mut self.free_surface, order, &mut b);
        let mut u = Vec::new();
        gather(&mut self.id, order, &mut u);
        gather(&mut self.body, order, &mut u);
    }

    pub fn len(&self) -> usize {
        self.pos.len()
    }
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }
    pub fn count(&self, k: Kind) -> usize {
        self.kind.iter().filter(|&&x| x == k).count()
    }
}
