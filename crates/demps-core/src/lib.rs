//! demps-core: the numerics of demps, an incompressible MPS fluid solver
//! (Koshizuka & Oka 1996) that couples with DEM solids (Gotoh et al. 2003).
//!
//! Everything is generic over the dimension `D` (2 or 3): one source, two
//! instantiations. No Python here; the bindings live in `demps-py`.
//!
//! Layout: [`neighbour`] (cell grid, neighbour list) · [`mps`] (weight,
//! operators, surface test, PPE) · [`linalg`] (CSR, preconditioners, PCG)
//! · [`boundary`] (static walls as planes: the wall weight functions)
//! · [`scheme`] (which pieces a run uses) · [`solver`] (the time step in
//! named phases) · [`dem`] (contact law, grains, sub-cycled integrator)
//! · [`framework`] (the solid models and their hooks in the step: DEM or
//! rigid bodies) · [`probes`] (pressure sensors and wave gauges read from
//! the particles) · [`state`] (a run's state as named arrays).

pub mod boundary;
pub mod dem;
pub mod error;
pub mod framework;
pub mod linalg;
pub mod mps;
pub mod neighbour;
pub mod parallel;
pub mod params;
pub mod particles;
pub mod probes;
pub mod rheology;
pub mod scheme;
pub mod solver;
pub mod state;
pub mod stepping;
pub mod turbulence;
pub mod vector;

pub use error::{Error, Result};
pub use params::{Params, PpeParams, Preconditioner, TimeParams};
pub use particles::{Kind, Particles};
pub use scheme::Scheme;
pub use solver::{PhaseTimes, Simulation, StepStats};
pub use vector::Vector;
