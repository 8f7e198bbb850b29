//! Space-filling-curve order of the particles (Morton / Z-order of their
//! cells): particles close in space end up close in memory, so the
//! neighbour loops of every operator read a few cache lines instead of
//! scattered ones. The order is a function of the positions alone
//! (ties by the current index), so a run stays deterministic.

use crate::vector::Vector;

/// Interleave the low 21 bits of each coordinate (3 × 21 = 63 bits; 2D
/// uses 2 × 21).
fn morton<const D: usize>(c: [u32; D]) -> u64 {
    let mut code = 0u64;
    for bit in 0..21 {
        for (k, &ck) in c.iter().enumerate() {
            code |= (((ck >> bit) & 1) as u64) << (bit * D + k);
        }
    }
    code
}

/// The order (new position k holds old index order[k]) that sorts `pos`
/// along the Z-curve of cells of side `h` from `lo`.
pub fn morton_order<const D: usize>(pos: &[Vector<D>], lo: Vector<D>, h: f64, keys: &mut Vec<(u64, u32)>, order: &mut Vec<u32>) {
    keys.clear();
    keys.extend(pos.iter().enumerate().map(|(i, x)| {
        let c: [u32; D] = std::array::from_fn(|k| ((x[k] - lo[k]) / h).floor().clamp(0.0, (1u32 << 21) as f64 - 1.0) as u32);
        (morton(c), i as u32)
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
        morton_order(&pos, Vector([0.0, 0.0]), 1.0, &mut keys, &mut order);
        assert_eq!(order, vec![1, 2, 3, 0]);
    }
}
