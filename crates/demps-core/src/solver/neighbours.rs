//! The neighbour list a step's operators share, kept over steps while it
//! still serves the positions.

use crate::neighbour::NeighbourList;
use crate::params::Params;
use crate::particles::Kind;
use crate::vector::Vector;
use rayon::prelude::*;

/// The list, the positions it was built at, and whether it still lists
/// every present particle (a particle lost or the storage reordered since
/// voids it). The list holds every pair within re + skin at `at`, so it
/// serves, unchanged, every later position while no particle has moved
/// more than half the skin: the rows are sorted and the operators skip
/// pairs beyond their radius, so the results are those of a fresh list,
/// bit for bit, and the list is no part of the state.
#[derive(Default)]
pub(crate) struct NeighbourCache<const D: usize> {
    pub(crate) list: NeighbourList<D>,
    at: Vec<Vector<D>>,
    valid: bool,
}

impl<const D: usize> NeighbourCache<D> {
    /// The list still serves the positions `pos`.
    fn covers(&self, pos: &[Vector<D>], params: &Params<D>) -> bool {
        let at = &self.at;
        let half_skin2 = (0.5 * params.scheme.neighbour_skin * params.l0).powi(2);
        self.valid && pos.len() == at.len() && !pos.par_iter().zip(at.par_iter()).any(|(a, b)| (*a - *b).norm_squared() > half_skin2)
    }

    /// Rebuild the list unless it still serves `pos`; true if it was rebuilt.
    pub(crate) fn refresh(&mut self, pos: &[Vector<D>], kind: &[Kind], params: &Params<D>) -> bool {
        if self.covers(pos, params) {
            return false;
        }
        self.rebuild(pos, kind, params);
        true
    }

    /// A new list at `pos`: the rows of the particles that carry pressure,
    /// each listing every present particle within the largest radius + skin.
    pub(crate) fn rebuild(&mut self, pos: &[Vector<D>], kind: &[Kind], params: &Params<D>) {
        let pad = Vector([params.l0; D]);
        let cutoff = params.max_radius() + params.scheme.neighbour_skin * params.l0;
        self.list.build_for(pos, params.domain_min - pad, params.domain_max + pad, cutoff, |i| kind[i].has_pressure(), |j| kind[j].interacts());
        self.at.clear();
        self.at.extend_from_slice(pos);
        self.valid = true;
    }

    /// The list is void: the next refresh builds a new one.
    pub(crate) fn invalidate(&mut self) {
        self.valid = false;
    }
}
