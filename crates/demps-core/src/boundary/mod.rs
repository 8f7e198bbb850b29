//! Static walls as surfaces (wall weight functions; Yamada et al. 2011,
//! Mitsume et al. 2015 after Harada et al. 2008): a wall is a set of planes
//! instead of layers of wall and dummy particles. Each operator that summed
//! over the wall particles takes the same sum from a table, a function of
//! the particle's distance to each plane within reach (docs/physics.md §18).
//!
//! | piece | module |
//! |---|---|
//! | the planes: distance, inward normal, which side a point is on | [`wall`] |
//! | walls of any shape (polygon, mesh): the tangent plane of the nearest feature | [`facets`] |
//! | the tabulated sums over the virtual wall lattice, corners by inclusion–exclusion | [`weights`] |
//! | the water's force on each wall, the reaction of its terms | [`force`] |
//! | free bodies of surface walls: a wall shape moved by that force | [`body`] |
//!
//! Layer: under the operators, over `mps::kernel` and `mps::stencil`
//! (it reads w and the Laplacian pair weight, nothing else).

pub mod body;
pub mod facets;
pub mod force;
pub mod wall;
pub mod weights;

pub use body::{advance_bodies, BodyOptions, SurfaceBody};
pub use facets::FacetWall;
pub use force::{wall_forces, WallForceInput, WallForces};
pub use wall::{Junction, Plane, SurfaceWalls};
pub use weights::{WallSums, WallTables, WallTerms};
