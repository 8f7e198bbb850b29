//! Space-filling-curve order of the particles (Morton / Z-order of their
//! cells) within each kind: particles close in space end up close in
//! memory, so the neighbour loops of every operator read a few cache lines
//! instead of scattered ones. The kinds stay apart (fluid, then walls, then
//! dummies, …, as the lattice is built): interleaving the walls and dummies
//! with the fluid made the fluid's operator loops 18 % and the neighbour
//! search 17 % slower in a whole 2D dam break, which cost more than the
//! spatial order gained in CG (docs/performance.md). The order is a
//! function of the kinds and positions alone (ties by the current index),
//! so a run stays deterministic.

use crate::particles::Kind;
use crate::vector::Vector;

/// Bits of each cell coordinate: 3 × 20 = 60, which leaves the top bits of
/// the key for the kind.
const BITS: usize = 20;

/// Interleave the low `BITS` bits of each coordinate.
fn morton<const D: usize>(c: [u32; D]) -> u64 {
    let mut code = 0u64;
    for bit in 0..BITS {
        for (k, &ck) in c.iter().enumerate() {
            code |= (((ck >> bit) & 1) as u64) << (bit * D + k);
        }
    }
    code
}

/// The order (new position k holds old index order[k]) that sorts the
/// particles by `kind`, and each kind along the Z-curve of cells of side
/// `h` from `lo`.
pub fn morton_order<const D: usize>(pos: &[Vector<D>], kind: &[Kind], lo: Vector<D>, h: f64, keys: &mut Vec<(u64, u32)>, order: &mut Vec<u32>) {
    keys.clear();
    keys.extend(pos.iter().zip(kind).enumerate().map(|(i, (x, &k))| {
        let c: [u32; D] = std::array::from_fn(|a| ((x[a] - lo[a]) / h).floor().clamp(0.0, ((1u32 << BITS) - 1) as f64) as u32);
        (((k as u64) << (D * BITS)) | morton(c), i as u32)
    }));
    keys.sort_unstable();
    order.clear();
    order.extend(keys.iter().map(|k| k.1));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn morton_codes_follow_the_z_curve() {
        // The four cells of a 2 x 2 block come in Z order: (0,0) (1,0) (0,1) (1,1).
        let codes: Vec<u64> = [[0u32, 0], [1, 0], [0, 1], [1, 1], [2, 0]].iter().map(|&c| morton::<2>(c)).collect();
        assert_eq!(codes, vec![0, 1, 2, 3, 4]);
        let pos: Vec<Vector<2>> = [[1.5, 1.5], [0.5, 0.5], [1.5, 0.5], [0.5, 1.5]].iter().map(|&p| Vector(p)).collect();
        let (mut keys, mut order) = (vec![], vec![]);
        morton_order(&pos, &[Kind::Fluid; 4], Vector([0.0, 0.0]), 1.0, &mut keys, &mut order);
        assert_eq!(order, vec![1, 2, 3, 0]);
    }

    #[test]
    fn the_kinds_stay_apart_each_in_z_order() {
        // A wall particle in the first cell comes after every fluid particle;
        // the fluid and the walls are each in Z order.
        let pos: Vec<Vector<2>> = [[0.5, 0.5], [1.5, 1.5], [0.5, 1.5], [1.5, 0.5]].iter().map(|&p| Vector(p)).collect();
        let kind = [Kind::Wall, Kind::Fluid, Kind::Fluid, Kind::Wall];
        let (mut keys, mut order) = (vec![], vec![]);
        morton_order(&pos, &kind, Vector([0.0, 0.0]), 1.0, &mut keys, &mut order);
        assert_eq!(order, vec![2, 1, 0, 3]);
    }
}
