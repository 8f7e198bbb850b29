//! Neighbour search: a uniform cell grid and a compressed (CSR) neighbour
//! list built from it once per step and shared by every operator.

mod cell_grid;
mod list;
pub mod order;

pub use cell_grid::CellGrid;
pub use list::NeighbourList;
pub use order::morton_order;
