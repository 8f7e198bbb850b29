//! What the DEM moves and what it collides with, in flat arrays.

use super::kinematics::Spin;
use crate::vector::Vector;

/// The solid grains: disks of unit depth in 2D, spheres in 3D
/// (docs/physics.md §15). In a coupled run these are the solid MPS particles.
#[derive(Clone, Debug, Default)]
pub struct Grains<const D: usize> {
    pub pos: Vec<Vector<D>>,
    pub vel: Vec<Vector<D>>,
    /// Angular velocity ω (z only in 2D).
    pub spin: Vec<Spin>,
    pub radius: Vec<f64>,
    /// m [kg] (per metre of depth in 2D). Infinite: moves at constant velocity.
    pub mass: Vec<f64>,
    /// I [kg m²]. Infinite: does not rotate.
    pub inertia: Vec<f64>,
    /// Index into the material table.
    pub material: Vec<u16>,
    /// Original id; contact keys are built from it.
    pub id: Vec<u32>,
}

impl<const D: usize> Grains<D> {
    pub fn len(&self) -> usize {
        self.pos.len()
    }
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }
    /// Moment of inertia of a uniform disk (m d²/8 = m R²/2) in 2D or
    /// sphere (m d²/10 = 2 m R²/5) in 3D.
    pub fn solid_inertia(mass: f64, radius: f64) -> f64 {
        if D == 2 {
            0.5 * mass * radius * radius
        } else {
            0.4 * mass * radius * radius
        }
    }
}

/// Fixed disks (spheres): the wall particles of the tank when solid–wall
/// contacts are on. They never move and take no reaction.
#[derive(Clone, Debug, Default)]
pub struct WallDisks<const D: usize> {
    pub pos: Vec<Vector<D>>,
    pub radius: Vec<f64>,
    pub material: Vec<u16>,
    pub id: Vec<u32>,
}

/// A fixed infinite plane: the grains stay on the side `normal` points to.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plane<const D: usize> {
    pub point: Vector<D>,
    /// Unit normal pointing into the domain.
    pub normal: Vector<D>,
    pub material: u16,
}

/// Id of plane k in contact keys: from the top of the id space down, so
/// that it never meets a particle id.
#[inline]
pub fn plane_id(k: usize) -> u32 {
    u32::MAX - k as u32
}
