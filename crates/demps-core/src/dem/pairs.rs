//! The candidate contacts of one outer step: every grain pair, grain–wall
//! pair and grain–plane pair that could touch within it (reach plus a skin),
//! found once with the cell grid; each carries its contact history while
//! the sub-steps run, and an incidence list gathers the pair forces per
//! grain in a fixed order (sums independent of the thread count).

use super::contact_law::{pair_key, ContactState};
use super::grains::{plane_id, Grains, Plane, WallDisks};
use super::kinematics::Spin;
use super::material::LawTable;
use crate::neighbour::CellGrid;
use crate::parallel::prefix_sum;
use crate::vector::Vector;

/// Who grain `i` of a pair meets.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Partner {
    Grain(u32),
    Wall(u32),
    Plane(u32),
}

/// One candidate contact: its history and the result of its last evaluation.
#[derive(Clone, Copy, Debug)]
pub struct PairSlot<const D: usize> {
    pub i: u32,
    pub partner: Partner,
    /// In contact (or bonded); when false `state` is unused.
    pub active: bool,
    pub state: ContactState<D>,
    /// Force on i, torques on i and on the partner; zero when inactive.
    pub force_i: Vector<D>,
    pub torque_i: Spin,
    pub torque_j: Spin,
    /// Last normal force (> 0 compression) and tangential force magnitude.
    pub f_n: f64,
    pub f_s: f64,
    /// Overlap / mean diameter at the last evaluation.
    pub strain: f64,
    /// Tension at which eq. (24) broke the bond in the last sub-step.
    pub broke: Option<f64>,
}

impl<const D: usize> PairSlot<D> {
    fn new(i: u32, partner: Partner, key: u64) -> Self {
        PairSlot {
            i,
            partner,
            active: false,
            state: ContactState { key, spring_n: 0.0, spring_s: Vector::zero(), xi_n: 0.0, bonded: false },
            force_i: Vector::zero(),
            torque_i: [0.0; 3],
            torque_j: [0.0; 3],
            f_n: 0.0,
            f_s: 0.0,
            strain: 0.0,
            broke: None,
        }
    }
}

#[derive(Clone, Debug, Default)]
pub struct PairList<const D: usize> {
    pub slots: Vec<PairSlot<D>>,
    /// Incidences of grain g: `incidence[offsets[g]..offsets[g + 1]]`, each
    /// 2 × slot + (1 if g is the slot's partner).
    offsets: Vec<usize>,
    incidence: Vec<u32>,
    /// Grain positions when the list was built (for the skin check).
    pub built_at: Vec<Vector<D>>,
    grid: CellGrid<D>,
    /// Grains, then the walls near them; `near_walls[k]` is the wall at
    /// all_pos[n + k].
    all_pos: Vec<Vector<D>>,
    near_walls: Vec<u32>,
    row: Vec<Partner>,
    counts: Vec<usize>,
}

/// Reach of a pair: contact distance, stretched by the break strain when
/// the pair is cohesive (a bond holds beyond touching).
#[inline]
fn reach(ri: f64, rj: f64, cohesive: bool, strain: f64) -> f64 {
    (ri + rj) * if cohesive { 1.0 + strain } else { 1.0 }
}

impl<const D: usize> PairList<D> {
    /// Rebuild for the current positions and load the history of every
    /// candidate from `store` (sorted by key).
    #[allow(clippy::too_many_arguments)]
    pub fn build(
        &mut self,
        grains: &Grains<D>,
        walls: &WallDisks<D>,
        planes: &[Plane<D>],
        laws: &LawTable,
        skin: f64,
        store: &[ContactState<D>],
    ) {
        let n = grains.len();
        let r_max = grains.radius.iter().chain(walls.radius.iter()).cloned().fold(0.0, f64::max);
        let s_max = (0..laws.len()).flat_map(|a| (0..laws.len()).map(move |b| (a, b))).map(|(a, b)| laws.get(a as u16, b as u16).break_strain).fold(0.0, f64::max);
        let cell = (2.0 * r_max * (1.0 + s_max) + skin).max(f64::MIN_POSITIVE);
        // The grid spans the grains (plus one reach): walls beyond it can
        // touch no grain, and the grid stays small in a large domain.
        let (mut lo, mut hi) = (Vector([f64::INFINITY; D]), Vector([f64::NEG_INFINITY; D]));
        for p in &grains.pos {
            for k in 0..D {
                lo[k] = lo[k].min(p[k] - cell);
                hi[k] = hi[k].max(p[k] + cell);
            }
        }
        self.all_pos.clear();
        self.all_pos.extend_from_slice(&grains.pos);
        self.near_walls.clear();
        for (w, p) in walls.pos.iter().enumerate() {
            if (0..D).all(|k| p[k] >= lo[k] && p[k] <= hi[k]) {
                self.all_pos.push(*p);
                self.near_walls.push(w as u32);
            }
        }
        if n > 0 {
            self.grid.build(&self.all_pos, lo, hi, cell);
        }
        self.slots.clear();
        for i in 0..n {
            let (pi, ri, mi) = (grains.pos[i], grains.radius[i], grains.material[i]);
            self.row.clear();
            let (grid, all_pos, row, near_walls) = (&self.grid, &self.all_pos, &mut self.row, &self.near_walls);
            grid.for_each_near(&pi, |j| {
                let (rj, mj, partner) = if j < n {
                    if j <= i {
                        return;
                    }
                    (grains.radius[j], grains.material[j], Partner::Grain(j as u32))
                } else {
                    let w = near_walls[j - n] as usize;
                    (walls.radius[w], walls.material[w], Partner::Wall(w as u32))
                };
                let law = laws.get(mi, mj);
                let r = reach(ri, rj, law.cohesion, law.break_strain) + skin;
                if (all_pos[j] - pi).norm_squared() < r * r {
                    row.push(partner);
                }
            });
            for (k, pl) in planes.iter().enumerate() {
                let law = laws.get(mi, pl.material);
                if (pi - pl.point).dot(&pl.normal) < reach(ri, 0.0, law.cohesion, law.break_strain) + skin {
                    row.push(Partner::Plane(k as u32));
                }
            }
            // The grid visits cells in a fixed order, but sorting makes the
            // list independent of the grid altogether.
            row.sort_unstable();
            for &p in row.iter() {
                let other = match p {
                    Partner::Grain(j) => grains.id[j as usize],
                    Partner::Wall(w) => walls.id[w as usize],
                    Partner::Plane(k) => plane_id(k as usize),
                };
                let key = pair_key(grains.id[i], other);
                let mut slot = PairSlot::new(i as u32, p, key);
                if let Ok(at) = store.binary_search_by_key(&key, |s| s.key) {
                    slot.state = store[at];
                    slot.active = true;
                }
                self.slots.push(slot);
            }
        }
        // Incidence lists: slot order within each grain.
        self.counts.clear();
        self.counts.resize(n, 0);
        for s in &self.slots {
            self.counts[s.i as usize] += 1;
            if let Partner::Grain(j) = s.partner {
                self.counts[j as usize] += 1;
            }
        }
        prefix_sum(&self.counts, &mut self.offsets);
        self.incidence.resize(*self.offsets.last().unwrap(), 0);
        self.counts.copy_from_slice(&self.offsets[..n]);
        for (k, s) in self.slots.iter().enumerate() {
            let i = s.i as usize;
            self.incidence[self.counts[i]] = 2 * k as u32;
            self.counts[i] += 1;
            if let Partner::Grain(j) = s.partner {
                let j = j as usize;
                self.incidence[self.counts[j]] = 2 * k as u32 + 1;
                self.counts[j] += 1;
            }
        }
        self.built_at.clear();
        self.built_at.extend_from_slice(&grains.pos);
    }

    /// Force and torque on grain g: the sum over its pairs, in slot order.
    #[inline]
    pub fn gather(&self, g: usize) -> (Vector<D>, Spin) {
        let mut f = Vector::zero();
        let mut t = [0.0; 3];
        for &code in &self.incidence[self.offsets[g]..self.offsets[g + 1]] {
            let s = &self.slots[(code >> 1) as usize];
            let tq = if code & 1 == 0 {
                f += s.force_i;
                &s.torque_i
            } else {
                f -= s.force_i;
                &s.torque_j
            };
            for k in 0..3 {
                t[k] += tq[k];
            }
        }
        (f, t)
    }

    /// The slots grain g takes part in, in slot order: (slot, true if g is
    /// the slot's partner rather than its i).
    #[inline]
    pub fn incident(&self, g: usize) -> impl Iterator<Item = (usize, bool)> + '_ {
        self.incidence[self.offsets[g]..self.offsets[g + 1]].iter().map(|&c| ((c >> 1) as usize, c & 1 == 1))
    }

    /// Contacts of grain g now (active slots), for the stability guard.
    pub fn active_count(&self, g: usize) -> usize {
        self.incidence[self.offsets[g]..self.offsets[g + 1]].iter().filter(|&&c| self.slots[(c >> 1) as usize].active).count()
    }

    /// Write the histories of the active contacts into `store`, sorted by key.
    pub fn flush(&self, store: &mut Vec<ContactState<D>>) {
        store.clear();
        store.extend(self.slots.iter().filter(|s| s.active).map(|s| s.state));
        store.sort_unstable_by_key(|s| s.key);
    }
}
