//! The state of a run as named flat arrays: what a checkpoint stores.
//!
//! A run is rebuilt from its case file (geometry, materials, parameters and
//! everything derived from them) and then given back its state, which is
//! exactly what the next step depends on beyond the case:
//!
//! | prefix | what | saved by |
//! |---|---|---|
//! | `sim.` | time, step count, next Δt | here |
//! | `particles.` | every particle field, in storage order, with its id | here |
//! | `ppe.amg.` | the kept AMG hierarchy's schedule and the matrix it was built from (`linalg::ReusedAmg`) | here |
//! | `dem.` | grains (x, v, ω), contact histories and bonds, DEM clock, bonds broken but not yet collected | `dem::checkpoint` |
//! | `coupling.` | grain → particle links and the DEM-term switch (dem-mps) | `framework::dem_mps` |
//! | `rigid.` | each body's centroid, orientation, T, ω and particle indices | `framework::rigid` |
//!
//! in that order: the solid model's arrays ([`crate::framework::SolidModel::save_state`])
//! come last. A model writes and reads its arrays through the methods of
//! [`State`], which name the array in every error.
//!
//! Buffers, neighbour and contact candidate lists and preconditioners are
//! not state: the step rebuilds them from the above (the kept AMG hierarchy
//! from its saved source matrix), so a restored run repeats an
//! uninterrupted one bit for bit. Restoring checks every array
//! against the rebuilt run and names the one that does not fit.

use crate::framework::rigid::Orientation;
use crate::error::{input_err, Result};
use crate::linalg::CsrMatrix;
use crate::particles::{Kind, Particles};
use crate::solver::Simulation;
use crate::vector::Vector;

/// The values of one named array.
#[derive(Clone, Debug, PartialEq)]
pub enum Values {
    F64(Vec<f64>),
    U64(Vec<u64>),
    U32(Vec<u32>),
    U8(Vec<u8>),
}

impl Values {
    pub fn len(&self) -> usize {
        match self {
            Values::F64(v) => v.len(),
            Values::U64(v) => v.len(),
            Values::U32(v) => v.len(),
            Values::U8(v) => v.len(),
        }
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// One named array: `shape` [] for a scalar, [n] or [n, k] otherwise.
#[derive(Clone, Debug, PartialEq)]
pub struct Field {
    pub name: String,
    pub shape: Vec<usize>,
    pub values: Values,
}

/// The state: named arrays in a fixed order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct State {
    pub fields: Vec<Field>,
}

impl State {
    pub fn put(&mut self, name: &str, shape: Vec<usize>, values: Values) {
        debug_assert_eq!(shape.iter().product::<usize>(), values.len());
        self.fields.push(Field { name: name.to_string(), shape, values });
    }
    pub fn scalar(&mut self, name: &str, x: f64) {
        self.put(name, vec![], Values::F64(vec![x]));
    }
    pub fn count(&mut self, name: &str, x: u64) {
        self.put(name, vec![], Values::U64(vec![x]));
    }
    pub fn floats(&mut self, name: &str, v: &[f64]) {
        self.put(name, vec![v.len()], Values::F64(v.to_vec()));
    }
    pub fn rows<const K: usize>(&mut self, name: &str, v: impl ExactSizeIterator<Item = [f64; K]>) {
        let n = v.len();
        self.put(name, vec![n, K], Values::F64(v.flatten().collect()));
    }
    pub fn vectors<const D: usize>(&mut self, name: &str, v: &[Vector<D>]) {
        self.rows(name, v.iter().map(|x| x.0));
    }

    pub fn get(&self, name: &str) -> Option<&Field> {
        self.fields.iter().find(|f| f.name == name)
    }

    pub fn field(&self, name: &str) -> Result<&Field> {
        match self.get(name) {
            Some(f) => Ok(f),
            None => input_err(&format!("checkpoint.{name}"), "is missing"),
        }
    }

    /// The values of `name`, which must have `shape` and the element type
    /// `pick` accepts (`what` names it in the error).
    pub fn array<'a, T>(&'a self, name: &str, shape: &[usize], what: &str, pick: impl Fn(&'a Values) -> Option<&'a [T]>) -> Result<&'a [T]> {
        let f = self.field(name)?;
        check_shape(f, shape)?;
        match pick(&f.values) {
            Some(v) => Ok(v),
            None => input_err(&format!("checkpoint.{name}"), format!("is not an array of {what}")),
        }
    }
    pub fn f64s(&self, name: &str, shape: &[usize]) -> Result<&[f64]> {
        self.array(name, shape, "float64", |v| if let Values::F64(x) = v { Some(x) } else { None })
    }
    pub fn u64s(&self, name: &str, shape: &[usize]) -> Result<&[u64]> {
        self.array(name, shape, "uint64", |v| if let Values::U64(x) = v { Some(x) } else { None })
    }
    pub fn u32s(&self, name: &str, shape: &[usize]) -> Result<&[u32]> {
        self.array(name, shape, "uint32", |v| if let Values::U32(x) = v { Some(x) } else { None })
    }
    pub fn u8s(&self, name: &str, shape: &[usize]) -> Result<&[u8]> {
        self.array(name, shape, "uint8", |v| if let Values::U8(x) = v { Some(x) } else { None })
    }
    pub fn f64_at(&self, name: &str) -> Result<f64> {
        Ok(self.f64s(name, &[])?[0])
    }
    pub fn u64_at(&self, name: &str) -> Result<u64> {
        Ok(self.u64s(name, &[])?[0])
    }
    /// Length of the first axis of `name` (arrays whose length is state,
    /// such as the contact list).
    pub fn rows_of(&self, name: &str) -> Result<usize> {
        Ok(self.field(name)?.shape.first().copied().unwrap_or(0))
    }
    pub fn vectors_of<const D: usize>(&self, name: &str, n: usize) -> Result<Vec<Vector<D>>> {
        let v = self.f64s(name, &[n, D])?;
        Ok(v.chunks_exact(D).map(|c| Vector(std::array::from_fn(|k| c[k]))).collect())
    }
    pub fn rows_array<const K: usize>(&self, name: &str, n: usize) -> Result<Vec<[f64; K]>> {
        let v = self.f64s(name, &[n, K])?;
        Ok(v.chunks_exact(K).map(|c| std::array::from_fn(|k| c[k])).collect())
    }
}

fn check_shape(f: &Field, shape: &[usize]) -> Result<()> {
    if f.shape != shape || f.values.len() != shape.iter().product::<usize>() {
        return input_err(&format!("checkpoint.{}", f.name), format!("has shape {:?}, the case needs {:?}: the checkpoint is of another case", f.shape, shape));
    }
    Ok(())
}

fn bools(v: &[bool]) -> Vec<u8> {
    v.iter().map(|&b| b as u8).collect()
}

impl<const D: usize> Particles<D> {
    fn save(&self, s: &mut State) {
        let n = self.len();
        s.vectors("particles.position", &self.pos);
        s.vectors("particles.velocity", &self.vel);
        s.put("particles.kind", vec![n], Values::U8(self.kind.iter().map(|&k| k as u8).collect()));
        s.floats("particles.density", &self.density);
        s.floats("particles.viscosity", &self.viscosity);
        s.floats("particles.pressure", &self.pressure);
        s.floats("particles.number_density", &self.number_density);
        s.put("particles.free_surface", vec![n], Values::U8(bools(&self.free_surface)));
        s.put("particles.id", vec![n], Values::U32(self.id.clone()));
        s.put("particles.body", vec![self.body.len()], Values::U32(self.body.clone()));
    }

    fn restore(&mut self, s: &State) -> Result<()> {
        let n = self.len();
        self.pos = s.vectors_of("particles.position", n)?;
        self.vel = s.vectors_of("particles.velocity", n)?;
        let mut kind = Vec::with_capacity(n);
        for &k in s.u8s("particles.kind", &[n])? {
            match Kind::from_u8(k) {
                Some(k) => kind.push(k),
                None => return input_err("checkpoint.particles.kind", format!("{k} is not a particle kind")),
            }
        }
        self.kind = kind;
        self.density = s.f64s("particles.density", &[n])?.to_vec();
        self.viscosity = s.f64s("particles.viscosity", &[n])?.to_vec();
        self.pressure = s.f64s("particles.pressure", &[n])?.to_vec();
        self.number_density = s.f64s("particles.number_density", &[n])?.to_vec();
        self.free_surface = s.u8s("particles.free_surface", &[n])?.iter().map(|&b| b != 0).collect();
        let id = s.u32s("particles.id", &[n])?;
        let mut seen = vec![false; n];
        for &i in id {
            if i as usize >= n || std::mem::replace(&mut seen[i as usize], true) {
                return input_err("checkpoint.particles.id", format!("{i} is not a permutation of the {n} particle ids"));
            }
        }
        self.id = id.to_vec();
        self.body = s.u32s("particles.body", &[self.body.len()])?.to_vec();
        Ok(())
    }
}

impl<const D: usize> Simulation<D> {
    /// The run's state (see the module docs).
    pub fn save_state(&self) -> State {
        let mut s = State::default();
        s.scalar("sim.time", self.time);
        s.count("sim.step_count", self.step_count);
        s.scalar("sim.dt", self.dt);
        self.particles.save(&mut s);
        if !self.bodies.is_empty() {
            let b = &self.bodies;
            s.vectors("surface_bodies.displacement", &b.iter().map(|b| b.displacement).collect::<Vec<_>>());
            s.vectors("surface_bodies.velocity", &b.iter().map(|b| b.velocity).collect::<Vec<_>>());
            s.vectors("surface_bodies.acceleration", &b.iter().map(|b| b.acceleration).collect::<Vec<_>>());
            s.vectors("surface_bodies.free_acceleration", &b.iter().map(|b| b.free_acceleration).collect::<Vec<_>>());
            s.rows("surface_bodies.orientation", b.iter().map(|b| b.orientation.0));
            s.rows("surface_bodies.spin", b.iter().map(|b| b.spin));
            s.rows("surface_bodies.spin_rate", b.iter().map(|b| b.spin_rate));
            s.rows("surface_bodies.free_spin_rate", b.iter().map(|b| b.free_spin_rate));
        }
        self.save_amg(&mut s);
        self.solids.save_state(&mut s);
        s
    }

    /// Give a run rebuilt from its case (with the same solid framework
    /// attached) the state `s`. Nothing changes unless every array fits.
    pub fn restore_state(&mut self, s: &State) -> Result<()> {
        let n = self.particles.len();
        let (time, steps, dt) = (s.f64_at("sim.time")?, s.u64_at("sim.step_count")?, s.f64_at("sim.dt")?);
        if !(dt > 0.0 && time.is_finite()) {
            return input_err("checkpoint.sim.dt", format!("= {dt} at t = {time}: not a state a run can continue from"));
        }
        // Restore into copies first, so a bad checkpoint leaves the run as it was.
        let mut particles = self.particles.clone();
        particles.restore(s)?;
        let amg = restore_amg(s, n)?;
        let nb = self.bodies.len();
        let bodies = if nb > 0 {
            let linear = (s.vectors_of::<D>("surface_bodies.displacement", nb)?, s.vectors_of::<D>("surface_bodies.velocity", nb)?, s.vectors_of::<D>("surface_bodies.acceleration", nb)?, s.vectors_of::<D>("surface_bodies.free_acceleration", nb)?);
            let angular = (s.rows_array::<4>("surface_bodies.orientation", nb)?, s.rows_array::<3>("surface_bodies.spin", nb)?, s.rows_array::<3>("surface_bodies.spin_rate", nb)?, s.rows_array::<3>("surface_bodies.free_spin_rate", nb)?);
            Some((linear, angular))
        } else {
            None
        };
        // The model checks all its arrays before it takes any.
        self.solids.restore_state(s, n)?;
        if let Some(((x, v, a, af), (q, w, wr, wf))) = bodies {
            for (k, b) in self.bodies.iter_mut().enumerate() {
                (b.displacement, b.velocity, b.acceleration, b.free_acceleration) = (x[k], v[k], a[k], af[k]);
                (b.orientation, b.spin, b.spin_rate, b.free_spin_rate) = (Orientation(q[k]), w[k], wr[k], wf[k]);
                if let Some(walls) = self.walls.as_mut() {
                    b.stand(walls);
                }
            }
        }
        self.particles = particles;
        (self.time, self.step_count, self.dt) = (time, steps, dt);
        self.invalidate_neighbours();
        self.restore_kept_amg(amg);
        Ok(())
    }

    fn save_amg(&self, s: &mut State) {
        let k = self.kept_amg();
        // No hierarchy in use: its (stale) source is not saved.
        let none = (CsrMatrix::default(), Vec::new());
        let (m, rows) = if k.age > 0 { (&k.source, &k.source_row) } else { (&none.0, &none.1) };
        s.count("ppe.amg.age", k.age);
        s.count("ppe.amg.first_iterations", k.first_iterations);
        s.count("ppe.amg.last_iterations", k.last_iterations);
        s.put("ppe.amg.source_row", vec![rows.len()], Values::U32(rows.clone()));
        s.put("ppe.amg.matrix_row_ptr", vec![m.row_ptr.len()], Values::U64(m.row_ptr.iter().map(|&x| x as u64).collect()));
        s.put("ppe.amg.matrix_col", vec![m.col.len()], Values::U32(m.col.clone()));
        s.floats("ppe.amg.matrix_val", &m.val);
    }
}

/// The kept AMG schedule of a checkpoint, checked; a checkpoint written
/// before hierarchies were kept has none (the next solve builds one).
pub(crate) struct SavedAmg {
    pub matrix: CsrMatrix,
    pub source_row: Vec<u32>,
    pub age: u64,
    pub first_iterations: u64,
    pub last_iterations: u64,
}

fn restore_amg(s: &State, n_particles: usize) -> Result<Option<SavedAmg>> {
    if s.get("ppe.amg.age").is_none() {
        return Ok(None);
    }
    let age = s.u64_at("ppe.amg.age")?;
    let (first_iterations, last_iterations) = (s.u64_at("ppe.amg.first_iterations")?, s.u64_at("ppe.amg.last_iterations")?);
    if age == 0 {
        return Ok(Some(SavedAmg { matrix: CsrMatrix::default(), source_row: Vec::new(), age, first_iterations, last_iterations }));
    }
    let source_row = s.u32s("ppe.amg.source_row", &[n_particles])?.to_vec();
    let nr = s.rows_of("ppe.amg.matrix_row_ptr")?;
    let ptr = s.u64s("ppe.amg.matrix_row_ptr", &[nr])?;
    let nnz = s.rows_of("ppe.amg.matrix_col")?;
    let col = s.u32s("ppe.amg.matrix_col", &[nnz])?;
    let val = s.f64s("ppe.amg.matrix_val", &[nnz])?;
    let n = nr.saturating_sub(1);
    if nr == 0 || ptr[0] != 0 || ptr[n] as usize != nnz || ptr.windows(2).any(|w| w[0] > w[1]) {
        return input_err("checkpoint.ppe.amg.matrix_row_ptr", "is not the row index of the stored matrix");
    }
    if let Some(&j) = col.iter().find(|&&j| j as usize >= n) {
        return input_err("checkpoint.ppe.amg.matrix_col", format!("{j} is not a row of the {n}-row matrix"));
    }
    if let Some(&r) = source_row.iter().find(|&&r| r != u32::MAX && r as usize >= n) {
        return input_err("checkpoint.ppe.amg.source_row", format!("{r} is not a row of the {n}-row matrix"));
    }
    let matrix = CsrMatrix { n, row_ptr: ptr.iter().map(|&x| x as usize).collect(), col: col.to_vec(), val: val.to_vec() };
    Ok(Some(SavedAmg { matrix, source_row, age, first_iterations, last_iterations }))
}
