//! Python bindings of demps-core (module `demps._core`). Thin on purpose:
//! arrays in and out, parameters from a dict, errors as Python exceptions.
//! The time loop stays in Rust; Python sees the state between `advance` calls.

use demps_core::params::{DefaultFrom, Key, Type, Value};
use demps_core::framework::{DemCoupling, Mixture, Motion, RigidBodies};
use demps_core::framework::couette::Couette;
use demps_core::dem::shear::SimpleShear;
use demps_core::rheology::channel::Channel;
use demps_core::rheology::Rheology;
use demps_core::probes::Probe;
use demps_core::{Kind, Params, PhaseTimes, Particles, Scheme, Simulation as Sim, StepStats, Vector};
use numpy::{PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2, PyArrayMethods};
use pyo3::create_exception;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;


create_exception!(_core, SimulationError, PyRuntimeError, "A run failed: non-finite values, a particle through a wall, a Courant violation, a pressure solve that did not converge or a DEM overlap. Attributes: what, step, time, particle, position.");

/// A 2D or a 3D instance of one dimension-generic core type.
pub(crate) enum ByDim<A, B> {
    D2(A),
    D3(B),
}

impl<A, B> ByDim<A, B> {
    /// Build the instance `dim` asks for (2 or 3).
    pub(crate) fn build(dim: usize, d2: impl FnOnce() -> PyResult<A>, d3: impl FnOnce() -> PyResult<B>) -> PyResult<Self> {
        match dim {
            2 => Ok(ByDim::D2(d2()?)),
            3 => Ok(ByDim::D3(d3()?)),
            _ => Err(PyValueError::new_err(format!("dim: {dim}, expected 2 or 3"))),
        }
    }
    pub(crate) fn dim(&self) -> usize {
        match self {
            ByDim::D2(_) => 2,
            ByDim::D3(_) => 3,
        }
    }
}

/// Run `$body` with `$s` bound to the 2D or 3D value of a `ByDim`
/// (pass `&x` or `&mut x`).
macro_rules! on_dim {
    ($inner:expr, $s:ident => $body:expr) => {
        match $inner {
            $crate::ByDim::D2($s) => $body,
            $crate::ByDim::D3($s) => $body,
        }
    };
}

mod dem;
mod record;
mod state;

use record::{body_row_width, Recorder};

pub(crate) fn get<'py, T: FromPyObjectOwned<'py>>(d: &Bound<'py, PyDict>, key: &str) -> PyResult<Option<T>> {
    match d.get_item(key)? {
        None => Ok(None),
        Some(v) => v.extract::<T>().map(Some).map_err(|e| {
            let e: PyErr = e.into();
            PyValueError::new_err(format!("params.{key}: {e}"))
        }),
    }
}

/// A prescribed motion from its dict (`attach_rigid`).
fn motion<const D: usize>(d: &Bound<'_, PyDict>) -> PyResult<Motion<D>> {
    let kind: String = req(d, "kind")?;
    let vec = |v: Vec<f64>, what: &str| -> PyResult<Vector<D>> {
        <[f64; D]>::try_from(v.as_slice()).map(Vector).map_err(|_| PyValueError::new_err(format!("motion.{what}: needs {D} components")))
    };
    let m = match kind.as_str() {
        "sine" => Motion::Sine { amplitude: vec(req(d, "amplitude")?, "amplitude")?, period: req(d, "period")?, ramp: req(d, "ramp")? },
        "series" => {
            let values: Vec<Vec<f64>> = req(d, "values")?;
            Motion::Series { times: req(d, "times")?, values: values.into_iter().map(|v| vec(v, "values")).collect::<PyResult<_>>()? }
        }
        "flap" => Motion::Flap { angle: req(d, "angle")?, period: req(d, "period")?, ramp: req(d, "ramp")?, hinge: vec(req(d, "hinge")?, "hinge")? },
        other => return Err(PyValueError::new_err(format!("motion.kind = {other:?}: must be \"sine\", \"series\" or \"flap\""))),
    };
    m.validate().map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok(m)
}

pub(crate) fn req<'py, T: FromPyObjectOwned<'py>>(d: &Bound<'py, PyDict>, key: &str) -> PyResult<T> {
    get(d, key)?.ok_or_else(|| PyValueError::new_err(format!("params.{key}: missing")))
}

/// A params dict as the core takes it: each key looked up in
/// `Params::KEYS` (its one declaration) and converted by its type there;
/// what is missing takes the table's default (`Params::from_values`).
fn params<const D: usize>(d: &Bound<'_, PyDict>) -> PyResult<Params<D>> {
    let mut given = Vec::with_capacity(d.len());
    for (k, v) in d.iter() {
        let k: String = k.extract()?;
        let key = Params::<D>::KEYS.iter().find(|key| key.name == k).ok_or_else(|| PyValueError::new_err(format!("params.{k}: unknown parameter")))?;
        given.push((key.name, to_value(&v, key)?));
    }
    Params::from_values(&given).map_err(|e| PyValueError::new_err(format!("params.{e}")))
}

fn to_value(v: &Bound<'_, PyAny>, key: &Key) -> PyResult<Value> {
    fn ex<'py, T: FromPyObjectOwned<'py>>(v: &Bound<'py, PyAny>, key: &Key) -> PyResult<T> {
        v.extract::<T>().map_err(|e| {
            let e: PyErr = e.into();
            PyValueError::new_err(format!("params.{}: {e}", key.name))
        })
    }
    Ok(match key.ty {
        Type::Float => Value::Float(ex(v, key)?),
        Type::Int => Value::Int(ex(v, key)?),
        Type::Bool => Value::Bool(ex(v, key)?),
        Type::Str(_) => Value::Str(ex(v, key)?),
        Type::Vector => Value::Vector(ex(v, key)?),
    })
}

fn from_value<'py>(py: Python<'py>, v: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        Value::Float(x) => x.into_pyobject(py)?.into_any(),
        Value::Int(x) => x.into_pyobject(py)?.into_any(),
        Value::Bool(x) => x.into_pyobject(py)?.to_owned().into_any(),
        Value::Str(x) => x.into_pyobject(py)?.into_any(),
        Value::Vector(x) => pyo3::types::PyList::new(py, x)?.into_any(),
    })
}

fn build<const D: usize>(
    pos: &PyReadonlyArray2<f64>,
    vel: &PyReadonlyArray2<f64>,
    kind: &PyReadonlyArray1<u8>,
    density: &PyReadonlyArray1<f64>,
    viscosity: &PyReadonlyArray1<f64>,
    d: &Bound<'_, PyDict>,
) -> PyResult<Sim<D>> {
    let n = pos.as_array().nrows();
    for (name, a) in [("positions", pos), ("velocities", vel)] {
        if a.as_array().dim() != (n, D) {
            return Err(PyValueError::new_err(format!("{name}: shape {:?}, expected ({n}, {D})", a.as_array().dim())));
        }
    }
    for (name, a) in [("kind", kind.as_array().len()), ("density", density.as_array().len()), ("viscosity", viscosity.as_array().len())] {
        if a != n {
            return Err(PyValueError::new_err(format!("{name}: {a} entries, positions has {n}")));
        }
    }
    let (pos, vel) = (pos.as_array(), vel.as_array());
    let mut p = Particles::<D>::default();
    for i in 0..n {
        p.pos.push(Vector(std::array::from_fn(|k| pos[[i, k]])));
        p.vel.push(Vector(std::array::from_fn(|k| vel[[i, k]])));
    }
    for (i, &k) in kind.as_array().iter().enumerate() {
        p.kind.push(Kind::from_u8(k).ok_or_else(|| PyValueError::new_err(format!("kind: particle {i} has kind {k}; 0 fluid, 1 wall, 2 dummy, 4 solid")))?);
    }
    p.density = density.as_array().to_vec();
    p.viscosity = viscosity.as_array().to_vec();
    Sim::new(p, params::<D>(d)?).map_err(|e| PyValueError::new_err(e.to_string()))
}

fn stats_dict<'py>(py: Python<'py>, s: &StepStats) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("time", s.time)?;
    d.set_item("dt", s.dt)?;
    d.set_item("courant", s.courant)?;
    d.set_item("max_speed", s.max_speed)?;
    d.set_item("ppe_iterations", s.ppe.iterations)?;
    d.set_item("ppe_residual", s.ppe.relative_residual)?;
    d.set_item("ppe_converged", s.ppe.converged)?;
    d.set_item("ppe_fallback", s.ppe_fallback)?;
    d.set_item("n_free_surface", s.n_free_surface)?;
    d.set_item("n_lost", s.n_lost)?;
    d.set_item("neighbour_list_rebuilt", s.rebuilt_at_prediction)?;
    Ok(d)
}

/// An MPS simulation in 2D or 3D.
#[pyclass(module = "demps._core")]
struct Simulation {
    inner: ByDim<Sim<2>, Sim<3>>,
    /// The probes and the rows recorded after each step (`record.rs`).
    recorder: ByDim<Recorder<2>, Recorder<3>>,
}

/// Gather a per-particle field into the original particle order.
fn by_id<T: Copy + Default, const D: usize>(s: &Sim<D>, f: impl Fn(usize) -> T) -> Vec<T> {
    let mut out = vec![T::default(); s.particles.len()];
    for (k, &id) in s.particles.id.iter().enumerate() {
        out[id as usize] = f(k);
    }
    out
}

fn vectors<'py, const D: usize>(py: Python<'py>, s: &Sim<D>, field: &[Vector<D>]) -> Bound<'py, PyArray2<f64>> {
    let rows = by_id(s, |k| field[k]);
    let flat: Vec<f64> = rows.iter().flat_map(|v| v.0).collect();
    PyArray1::from_vec(py, flat).reshape([rows.len(), D]).expect("shape")
}

/// One surface wall of any shape as Python gives it: (name, vertices, facets).
type WallShapeArg<'py> = (String, PyReadonlyArray2<'py, f64>, PyReadonlyArray2<'py, i64>);

#[pymethods]
impl Simulation {
    #[new]
    #[pyo3(signature = (dim, positions, velocities, kind, density, viscosity, params))]
    fn new(
        dim: usize,
        positions: PyReadonlyArray2<f64>,
        velocities: PyReadonlyArray2<f64>,
        kind: PyReadonlyArray1<u8>,
        density: PyReadonlyArray1<f64>,
        viscosity: PyReadonlyArray1<f64>,
        params: &Bound<'_, PyDict>,
    ) -> PyResult<Self> {
        let inner = ByDim::build(
            dim,
            || build::<2>(&positions, &velocities, &kind, &density, &viscosity, params),
            || build::<3>(&positions, &velocities, &kind, &density, &viscosity, params),
        )?;
        let recorder = ByDim::build(dim, || Ok(Recorder::default()), || Ok(Recorder::default()))?;
        Ok(Simulation { inner, recorder })
    }

    #[getter]
    fn dim(&self) -> usize {
        self.inner.dim()
    }
    #[getter]
    fn time(&self) -> f64 {
        on_dim!(&self.inner, s => s.time)
    }
    #[getter]
    fn step_count(&self) -> u64 {
        on_dim!(&self.inner, s => s.step_count)
    }
    #[getter]
    fn dt(&self) -> f64 {
        on_dim!(&self.inner, s => s.dt)
    }
    #[getter]
    fn n0(&self) -> f64 {
        on_dim!(&self.inner, s => s.reference.n0)
    }
    #[getter]
    fn n0_laplacian(&self) -> f64 {
        on_dim!(&self.inner, s => s.reference_laplacian.n0)
    }
    #[getter]
    fn lambda_laplacian(&self) -> f64 {
        on_dim!(&self.inner, s => s.reference_laplacian.lambda)
    }
    #[getter]
    fn num_particles(&self) -> usize {
        on_dim!(&self.inner, s => s.particles.len())
    }
    /// Neighbour pairs stored in the last neighbour list.
    #[getter]
    fn neighbour_pairs(&self) -> usize {
        on_dim!(&self.inner, s => s.neighbour_pairs())
    }

    /// One step; returns its statistics.
    fn step<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let r = py.detach(|| in_pool(|| on_dim!(&mut self.inner, s => s.step())));
        let st = r.map_err(state::sim_error)?;
        stats_dict(py, &st)
    }

    /// Step to `t_end` (or until `max_wall_seconds` of wall time, or
    /// `max_steps` steps); returns a summary: steps, ppe_iterations_total/max,
    /// ppe_fallbacks, wall_seconds, last.
    #[pyo3(signature = (t_end, max_wall_seconds=None, max_steps=None))]
    fn advance<'py>(&mut self, py: Python<'py>, t_end: f64, max_wall_seconds: Option<f64>, max_steps: Option<u64>) -> PyResult<Bound<'py, PyDict>> {
        let start = std::time::Instant::now();
        let (mut total, mut max) = (0usize, 0usize);
        let mut phases = PhaseTimes::default();
        let (mut dem_updates, mut fallbacks) = (0u64, 0u64);
        let (inner, recorder) = (&mut self.inner, &mut self.recorder);
        let r = py.detach(|| {
            in_pool(|| {
                let mut on_step = |st: &StepStats| {
                    total += st.ppe.iterations;
                    fallbacks += st.ppe_fallback as u64;
                    max = max.max(st.ppe.iterations);
                    phases.add(&st.phases);
                    dem_updates += st.dem_contact_updates;
                };
                match (inner, recorder) {
                    (ByDim::D2(s), ByDim::D2(rec)) => s.advance_observed(t_end, max_wall_seconds, max_steps, |st, s| {
                        on_step(st);
                        rec.record(s);
                    }),
                    (ByDim::D3(s), ByDim::D3(rec)) => s.advance_observed(t_end, max_wall_seconds, max_steps, |st, s| {
                        on_step(st);
                        rec.record(s);
                    }),
                    _ => unreachable!("the recorder has the run's dimension"),
                }
            })
        });
        let steps = r.map_err(state::sim_error)?;
        let d = PyDict::new(py);
        d.set_item("steps", steps)?;
        d.set_item("ppe_fallbacks", fallbacks)?;
        d.set_item("ppe_iterations_total", total)?;
        d.set_item("ppe_iterations_max", max)?;
        d.set_item("dem_contact_updates", dem_updates)?;
        let ph = PyDict::new(py);
        for (k, v) in [("neighbours", phases.neighbours), ("operators", phases.operators), ("ppe_assembly", phases.ppe_assembly), ("ppe_preconditioner", phases.ppe_preconditioner), ("ppe_solve", phases.ppe_solve), ("solids", phases.solids), ("other", phases.other)] {
            ph.set_item(k, v)?;
        }
        d.set_item("phase_seconds", ph)?;
        d.set_item("wall_seconds", start.elapsed().as_secs_f64())?;
        d.set_item("last", stats_dict(py, &on_dim!(&self.inner, s => s.last))?)?;
        Ok(d)
    }

    /// The probes read after every step, in order: each a dict with kind
    /// "pressure" (point, reach [m], nearest: bool) or "gauge" (point,
    /// half_width [m], top [m]: added to the highest particle). Replaces
    /// any probes set before and drops their unread rows.
    fn set_probes(&mut self, probes: Vec<Bound<'_, PyDict>>) -> PyResult<()> {
        match &mut self.recorder {
            ByDim::D2(r) => set_probes(r, &probes),
            ByDim::D3(r) => set_probes(r, &probes),
        }
    }

    /// The probe rows recorded since the last call, (steps, 1 + probes):
    /// time [s], then each probe's reading (pressure [Pa] or elevation
    /// [m]; NaN: dry).
    fn take_probe_rows<'py>(&mut self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let (rows, width) = on_dim!(&mut self.recorder, r => (std::mem::take(&mut r.probe_rows), 1 + r.probes.len()));
        let n = rows.len() / width;
        PyArray1::from_vec(py, rows).reshape([n, width]).expect("shape")
    }

    /// The rigid-body rows recorded since the last call, one per body and
    /// step: time, body, centroid (dim), velocity (dim), orientation (w, x,
    /// y, z), spin (3), force (dim), torque (3) (`RigidBody::force`).
    fn take_body_rows<'py>(&mut self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let dim = self.inner.dim();
        let rows = on_dim!(&mut self.recorder, r => std::mem::take(&mut r.body_rows));
        let width = body_row_width(dim);
        let n = rows.len() / width;
        PyArray1::from_vec(py, rows).reshape([n, width]).expect("shape")
    }

    /// The surface walls' rows recorded since the last call, (steps, 1 +
    /// dim × walls): time [s], then the water's force on each wall (planes,
    /// then shapes; pressure and viscous, [N/m] in 2D, [N] in 3D).
    fn take_wall_rows<'py>(&mut self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let dim = self.inner.dim();
        let walls = on_dim!(&self.inner, s => s.walls().map_or(0, |w| w.count()));
        let rows = on_dim!(&mut self.recorder, r => std::mem::take(&mut r.wall_rows));
        let width = 1 + dim * walls;
        let n = if walls == 0 { 0 } else { rows.len() / width };
        PyArray1::from_vec(py, rows).reshape([n, width]).expect("shape")
    }

    /// The run's state as {name: array} (demps_core::state): what a
    /// checkpoint stores.
    fn get_state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        state::to_dict(py, &on_dim!(&self.inner, s => s.save_state()))
    }

    /// Continue from `state` (from `get_state` of a run of the same case,
    /// with the same solid framework attached). ValueError naming the array
    /// if it does not fit; the run is unchanged then.
    fn set_state(&mut self, state: &Bound<'_, PyDict>) -> PyResult<()> {
        let st = state::from_dict(state)?;
        on_dim!(&mut self.inner, s => s.restore_state(&st)).map_err(state::restore_error)
    }

    fn positions<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        on_dim!(&self.inner, s => vectors(py, s, &s.particles.pos))
    }
    fn velocities<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        on_dim!(&self.inner, s => vectors(py, s, &s.particles.vel))
    }
    fn pressure<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, on_dim!(&self.inner, s => by_id(s, |k| s.particles.pressure[k])))
    }
    fn number_density<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, on_dim!(&self.inner, s => by_id(s, |k| s.particles.number_density[k])))
    }
    fn density<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, on_dim!(&self.inner, s => by_id(s, |k| s.particles.density[k])))
    }
    fn kind<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u8>> {
        PyArray1::from_vec(py, on_dim!(&self.inner, s => by_id(s, |k| s.particles.kind[k] as u8)))
    }
    fn free_surface<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<bool>> {
        PyArray1::from_vec(py, on_dim!(&self.inner, s => by_id(s, |k| s.particles.free_surface[k])))
    }

    // -- solid frameworks --

    /// Couple a DEM to the solid particles `particles` (ids): dem-mps.
    /// Grain arrays as for `DemSimulation`, ids = particle ids; params:
    /// substeps, skin. Bonds the touching cohesive grains and returns how many.
    #[pyo3(signature = (particles, radius, material, walls, materials, params, bond_tolerance))]
    #[allow(clippy::too_many_arguments)]
    fn attach_dem(
        &mut self,
        py: Python<'_>,
        particles: PyReadonlyArray1<u32>,
        radius: PyReadonlyArray1<f64>,
        material: PyReadonlyArray1<u16>,
        walls: &Bound<'_, PyDict>,
        materials: &Bound<'_, pyo3::types::PyList>,
        params: &Bound<'_, PyDict>,
        bond_tolerance: f64,
    ) -> PyResult<usize> {
        let ids = particles.as_array().to_vec();
        on_dim!(&mut self.inner, s => attach_dem(py, s, &ids, &radius, &material, walls, materials, params, bond_tolerance))
    }

    /// Static walls as planes (docs/physics.md §18): `points` (M, dim) on
    /// the planes and `normals` (M, dim), unit, pointing into the fluid;
    /// `shapes`, walls of any shape (§18.9): (name, vertices (V, dim),
    /// facets (F, dim) vertex indices wound so that the normal points into
    /// the fluid). Before the first step; ValueError naming the plane,
    /// shape or particle.
    #[pyo3(signature = (points, normals, shapes=None))]
    fn set_walls(&mut self, points: PyReadonlyArray2<f64>, normals: PyReadonlyArray2<f64>, shapes: Option<Vec<WallShapeArg<'_>>>) -> PyResult<()> {
        let (pa, na) = (points.as_array(), normals.as_array());
        let shapes = shapes.unwrap_or_default();
        on_dim!(&mut self.inner, s => {
            let dim = s.particles.pos.first().map_or(0, |x| x.0.len());
            if pa.ncols() != dim || na.ncols() != dim || pa.nrows() != na.nrows() {
                return Err(PyValueError::new_err(format!("walls: points {:?} and normals {:?} must both be (M, {dim})", pa.dim(), na.dim())));
            }
            let p: Vec<_> = (0..pa.nrows()).map(|i| Vector(std::array::from_fn(|k| pa[[i, k]]))).collect();
            let n: Vec<_> = (0..na.nrows()).map(|i| Vector(std::array::from_fn(|k| na[[i, k]]))).collect();
            let mut walls = Vec::with_capacity(shapes.len());
            for (name, v, f) in &shapes {
                let (va, fa) = (v.as_array(), f.as_array());
                if va.ncols() != dim || fa.ncols() != dim {
                    return Err(PyValueError::new_err(format!("{name}: vertices {:?} and facets {:?} must both have {dim} columns", va.dim(), fa.dim())));
                }
                if fa.iter().any(|&i| i < 0) {
                    return Err(PyValueError::new_err(format!("{name}: a facet names a negative vertex index")));
                }
                let vs: Vec<_> = (0..va.nrows()).map(|i| Vector(std::array::from_fn(|k| va[[i, k]]))).collect();
                let fs: Vec<_> = (0..fa.nrows()).map(|i| std::array::from_fn(|k| fa[[i, k]] as usize)).collect();
                walls.push((name.clone(), vs, fs));
            }
            s.set_surface_walls(&p, &n, walls).map_err(|e| PyValueError::new_err(e.to_string()))
        })
    }

    /// Plane `plane` of the surface walls (in the order `set_walls` gave
    /// them) moves by a prescribed translation, {"kind": "sine", ...} or
    /// {"kind": "series", ...} as in `attach_rigid` (docs/physics.md
    /// §18.10). After `set_walls`, before the first step.
    fn set_wall_motion(&mut self, plane: usize, motion: Bound<'_, PyDict>) -> PyResult<()> {
        on_dim!(&mut self.inner, s => {
            let m = self::motion(&motion)?;
            s.set_wall_motion(plane, m).map_err(|e| PyValueError::new_err(e.to_string()))
        })
    }

    /// Wall shape `shape` (its index among the shapes given to `set_walls`)
    /// is a free body (docs/physics.md §18.12): mass [kg, kg/m in 2D], the
    /// artificial added mass, the clearance it keeps from the static
    /// planes [m], the point it is reported by (its centroid), the time
    /// it is held at rest until [s], whether it turns, the factor of its
    /// artificial added inertia (in its own inertia) and the Coulomb
    /// friction coefficient of its contacts. After
    /// `set_walls`, before the first step; returns its index among the
    /// surface bodies.
    #[pyo3(signature = (shape, mass, added_mass, clearance, reference, release, rotates=true, added_inertia=1.0, friction=0.0))]
    #[allow(clippy::too_many_arguments)]
    fn add_surface_body(&mut self, shape: usize, mass: f64, added_mass: f64, clearance: f64, reference: Vec<f64>, release: f64, rotates: bool, added_inertia: f64, friction: f64) -> PyResult<usize> {
        on_dim!(&mut self.inner, s => {
            if reference.len() != s.particles.pos.first().map_or(reference.len(), |x| x.0.len()) {
                return Err(PyValueError::new_err(format!("surface_body.reference: {} components", reference.len())));
            }
            let r = Vector::from_slice(&reference);
            let options = demps_core::boundary::BodyOptions { added_mass, added_inertia, clearance, reference: r, release, rotates, friction };
            s.add_surface_body(shape, mass, options).map_err(|e| PyValueError::new_err(e.to_string()))
        })
    }

    /// Number of free bodies of surface walls.
    #[getter]
    fn surface_bodies(&self) -> usize {
        on_dim!(&self.inner, s => s.surface_bodies().len())
    }

    /// Where each free body of surface walls is now (its reference point,
    /// the centroid): (bodies, dim).
    fn surface_body_positions<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        on_dim!(&self.inner, s => {
            let b = s.surface_bodies();
            let dim = s.particles.pos.first().map_or(0, |x| x.0.len());
            let flat: Vec<f64> = b.iter().flat_map(|b| b.position().0).collect();
            PyArray1::from_vec(py, flat).reshape([b.len(), dim]).expect("shape")
        })
    }

    /// The water's force and torque on each free body of surface walls over
    /// the last step (pressure over its surface and the viscous mirror;
    /// no contacts): (bodies, dim + 3), the force then the torque about
    /// its centroid (2D: its z component in the last column, the others 0).
    fn surface_body_loads<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        on_dim!(&self.inner, s => {
            let b = s.surface_bodies();
            let dim = s.particles.pos.first().map_or(0, |x| x.0.len());
            let flat: Vec<f64> = b.iter().flat_map(|b| b.force.0.into_iter().chain(b.torque)).collect();
            PyArray1::from_vec(py, flat).reshape([b.len(), dim + 3]).expect("shape")
        })
    }

    /// The surface-wall planes now, each row a point on the plane, its
    /// inward normal and its velocity: (M, 3 dim); (0, 3 dim) without
    /// surface walls.
    fn wall_plane_state<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        on_dim!(&self.inner, s => {
            let planes = s.walls().map_or(&[][..], |w| &w.planes[..]);
            let dim = s.particles.pos.first().map_or(0, |x| x.0.len());
            let flat: Vec<f64> = planes.iter().flat_map(|p| p.point.0.into_iter().chain(p.normal.0).chain(p.velocity.0)).collect();
            PyArray1::from_vec(py, flat).reshape([planes.len(), 3 * dim]).expect("shape")
        })
    }

    /// Number of surface-wall planes (0: the walls are particles).
    #[getter]
    fn wall_planes(&self) -> usize {
        on_dim!(&self.inner, s => s.walls().map_or(0, |w| w.planes.len()))
    }

    /// Number of surface walls of any shape (polygons, meshes).
    #[getter]
    fn wall_shapes(&self) -> usize {
        on_dim!(&self.inner, s => s.walls().map_or(0, |w| w.shapes.len()))
    }

    /// Rigid bodies, each a list of particle ids: the rigid framework.
    /// `motions`: per body None (it moves with the water) or a prescribed
    /// motion, {"kind": "sine", "amplitude": [..], "period": T, "ramp": t}
    /// {"kind": "series", "times": [..], "values": [[..], ..]} or {"kind":
    /// "flap", "angle": rad, "period": T, "ramp": t, "hinge": [..]}.
    #[pyo3(signature = (bodies, motions=None))]
    fn attach_rigid(&mut self, bodies: Vec<Vec<u32>>, motions: Option<Vec<Option<Bound<'_, PyDict>>>>) -> PyResult<()> {
        on_dim!(&mut self.inner, s => {
            let index = storage_index(s);
            let groups = bodies.iter().map(|b| b.iter().map(|&id| index.get(id as usize).copied().ok_or_else(|| PyValueError::new_err(format!("rigid.bodies: no particle {id}")))).collect::<PyResult<Vec<u32>>>()).collect::<PyResult<Vec<_>>>()?;
            let mut b = RigidBodies::new(groups, &s.particles).map_err(|e| PyValueError::new_err(e.to_string()))?;
            for (k, m) in motions.unwrap_or_default().into_iter().enumerate() {
                let Some(m) = m else { continue };
                let body = b.bodies.get_mut(k).ok_or_else(|| PyValueError::new_err(format!("motion of body {k}: there are {} bodies", bodies.len())))?;
                body.motion = Some(motion(&m)?);
            }
            s.set_solids(b);
            Ok(())
        })
    }

    /// The mixture framework: `laws[m]` the rheology of material m (a dict
    /// as `rheology_law` reads it), `material[id]` the material of each
    /// particle id; `transpose_term` adds (∇u)ᵀ·∇μ of the stress divergence.
    #[pyo3(signature = (laws, material, transpose_term=true))]
    fn attach_mixture(&mut self, laws: Vec<Bound<'_, PyDict>>, material: Vec<u16>, transpose_term: bool) -> PyResult<()> {
        let laws = laws.iter().enumerate().map(|(m, d)| rheology_law(d, &format!("laws[{m}]"))).collect::<PyResult<Vec<_>>>()?;
        on_dim!(&mut self.inner, s => {
            let model = Mixture::new(laws, material, transpose_term, &s.particles).map_err(|e| PyValueError::new_err(e.to_string()))?;
            s.set_solids(model);
            Ok(())
        })
    }

    /// "none", "dem", "rigid" or "mixture".
    #[getter]
    fn solids(&self) -> &'static str {
        on_dim!(&self.inner, s => s.solids().name())
    }

    /// Whether the DEM contact forces act on the solids (dem-mps only).
    #[getter]
    fn dem_forces(&self) -> PyResult<bool> {
        on_dim!(&self.inner, s => Ok(coupling(s)?.apply_forces))
    }
    #[setter]
    fn set_dem_forces(&mut self, on: bool) -> PyResult<()> {
        on_dim!(&mut self.inner, s => {
            coupling_mut(s)?.apply_forces = on;
            Ok(())
        })
    }

    /// Whether the grains' spin enters the viscous pairs with the fluid and
    /// the fluid's torque spins them (dem-mps only; `dem.rotation_coupling`).
    #[getter]
    fn rotation_coupling(&self) -> PyResult<bool> {
        on_dim!(&self.inner, s => Ok(coupling(s)?.rotation_coupling))
    }
    #[setter]
    fn set_rotation_coupling(&mut self, on: bool) -> PyResult<()> {
        on_dim!(&mut self.inner, s => {
            coupling_mut(s)?.rotation_coupling = on;
            Ok(())
        })
    }

    /// The DEM contact network now (see `DemSimulation.contacts`).
    fn contacts<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        on_dim!(&self.inner, s => dem::contacts_dict(py, &coupling(s)?.dem))
    }
    /// Bonds broken since the last call (see `DemSimulation.take_broken`).
    fn take_broken<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        on_dim!(&mut self.inner, s => dem::broken_dict(py, &mut coupling_mut(s)?.dem))
    }
    /// The DEM statistics of the last step.
    #[getter]
    fn dem_last<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        on_dim!(&self.inner, s => dem::stats_dict(py, &coupling(s)?.last))
    }
    /// Angular velocity of each grain (k, 3), in grain order.
    fn dem_spin<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        on_dim!(&self.inner, s => Ok(dem::array2(py, coupling(s)?.dem.grains.spin.iter().copied())))
    }
    /// The explicit limits that the DEM sub-step of an MPS step `outer_dt`
    /// exceeds, one dict each (`dem::stability_dicts`).
    fn stability_limits<'py>(&self, py: Python<'py>, outer_dt: f64) -> PyResult<Vec<Bound<'py, PyDict>>> {
        on_dim!(&self.inner, s => dem::stability_dicts(py, &coupling(s)?.dem, outer_dt))
    }
    /// Each rigid body: centroid, velocity, spin (3), orientation quaternion (w, x, y, z).
    fn rigid_bodies<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        on_dim!(&self.inner, s => {
            let b = s.solid_model::<RigidBodies<_>>().ok_or_else(|| PyValueError::new_err("the run has no rigid bodies"))?;
            b.bodies.iter().map(|body| {
                let d = PyDict::new(py);
                d.set_item("centroid", body.centroid.0.to_vec())?;
                d.set_item("velocity", body.velocity.0.to_vec())?;
                d.set_item("spin", body.spin.to_vec())?;
                d.set_item("orientation", body.orientation.0.to_vec())?;
                d.set_item("force", body.force.0.to_vec())?;
                d.set_item("torque", body.torque.to_vec())?;
                Ok(d)
            }).collect()
        })
    }
}

fn set_probes<const D: usize>(r: &mut Recorder<D>, probes: &[Bound<'_, PyDict>]) -> PyResult<()> {
    let mut out = Vec::with_capacity(probes.len());
    for (i, d) in probes.iter().enumerate() {
        let kind: String = req(d, "kind")?;
        let point: Vec<f64> = req(d, "point")?;
        if point.len() != D || point.iter().any(|x| !x.is_finite()) {
            return Err(PyValueError::new_err(format!("probes[{i}].point: {point:?}, expected {D} finite numbers")));
        }
        let point = Vector(std::array::from_fn(|k| point[k]));
        let positive = |key: &str, v: f64| if v > 0.0 && v.is_finite() { Ok(v) } else { Err(PyValueError::new_err(format!("probes[{i}].{key}: {v}, must be > 0"))) };
        out.push(match kind.as_str() {
            "pressure" => Probe::Pressure { point, reach: positive("reach", req(d, "reach")?)?, nearest: req(d, "nearest")? },
            "gauge" => Probe::Gauge { point, half_width: positive("half_width", req(d, "half_width")?)?, top: req(d, "top")? },
            k => return Err(PyValueError::new_err(format!("probes[{i}].kind: {k:?}, expected \"pressure\" or \"gauge\""))),
        });
    }
    r.probes = out;
    r.probe_rows.clear();
    Ok(())
}

/// Storage index of each particle id.
fn storage_index<const D: usize>(s: &Sim<D>) -> Vec<u32> {
    let mut index = vec![0u32; s.particles.len()];
    for (k, &id) in s.particles.id.iter().enumerate() {
        index[id as usize] = k as u32;
    }
    index
}

/// The run's DEM coupling (framework dem-mps).
fn coupling<const D: usize>(s: &Sim<D>) -> PyResult<&DemCoupling<D>> {
    s.solid_model().ok_or_else(no_dem)
}

fn coupling_mut<const D: usize>(s: &mut Sim<D>) -> PyResult<&mut DemCoupling<D>> {
    s.solid_model_mut().ok_or_else(no_dem)
}

fn no_dem() -> PyErr {
    PyValueError::new_err("the run has no DEM (framework dem-mps)")
}

#[allow(clippy::too_many_arguments)]
fn attach_dem<const D: usize>(
    py: Python<'_>,
    s: &mut Sim<D>,
    ids: &[u32],
    radius: &PyReadonlyArray1<f64>,
    material: &PyReadonlyArray1<u16>,
    walls: &Bound<'_, PyDict>,
    materials: &Bound<'_, pyo3::types::PyList>,
    params: &Bound<'_, PyDict>,
    bond_tolerance: f64,
) -> PyResult<usize> {
    let index = storage_index(s);
    let mut at = Vec::with_capacity(ids.len());
    for &id in ids {
        at.push(*index.get(id as usize).ok_or_else(|| PyValueError::new_err(format!("dem.particles: no particle {id}")))?);
    }
    let p = &s.particles;
    let n = at.len();
    let pos = numpy::PyArray2::from_vec2(py, &at.iter().map(|&k| p.pos[k as usize].0.to_vec()).collect::<Vec<_>>()).map_err(|e| PyValueError::new_err(e.to_string()))?;
    let vel = numpy::PyArray2::from_vec2(py, &at.iter().map(|&k| p.vel[k as usize].0.to_vec()).collect::<Vec<_>>()).map_err(|e| PyValueError::new_err(e.to_string()))?;
    let l0d = s.params.l0.powi(D as i32);
    let mass = PyArray1::from_vec(py, at.iter().map(|&k| p.density[k as usize] * l0d).collect());
    let gid = PyArray1::from_vec(py, ids.to_vec());
    let full = PyDict::new(py);
    for (k, v) in params.iter() {
        full.set_item(k, v)?;
    }
    full.set_item("gravity", vec![0.0; D])?;
    full.set_item("domain_min", s.params.domain_min.0.to_vec())?;
    full.set_item("domain_max", s.params.domain_max.0.to_vec())?;
    let mut d = dem::build::<D>(&pos.readonly(), &vel.readonly(), radius, &mass.readonly(), material, &gid.readonly(), walls, &pyo3::types::PyList::empty(py), materials, &full)?;
    let bonds = d.bond_touching(bond_tolerance);
    debug_assert_eq!(d.grains.len(), n);
    let c = DemCoupling::new(d, at, &s.particles).map_err(|e| PyValueError::new_err(e.to_string()))?;
    s.set_solids(c);
    Ok(bonds)
}

/// Size the global thread pool (once, before the first simulation).
/// The worker pool every core call runs in. A parallel loop started from a
/// thread outside the pool (Python's) must hand its work over and wait for
/// it, a wake-up of tens of microseconds per loop and about 30 loops per MPS
/// step; run inside the pool (`in_pool`), the calling worker does the work
/// itself and only splits it with the others.
static POOL: std::sync::OnceLock<rayon::ThreadPool> = std::sync::OnceLock::new();

fn pool_with(n: Option<usize>) -> PyResult<&'static rayon::ThreadPool> {
    let mut made = None;
    let p = POOL.get_or_init(|| {
        let mut b = rayon::ThreadPoolBuilder::new();
        if let Some(n) = n {
            b = b.num_threads(n);
        }
        made = n;
        b.build().expect("thread pool")
    });
    match n {
        Some(n) if made.is_none() && p.current_num_threads() != n => Err(PyValueError::new_err(format!(
            "threads: the thread pool already runs {} threads; set it once, before the first simulation",
            p.current_num_threads()
        ))),
        _ => Ok(p),
    }
}

/// Run `f` on a worker of the pool (see [`POOL`]).
pub(crate) fn in_pool<T: Send>(f: impl FnOnce() -> T + Send) -> T {
    pool_with(None).expect("thread pool").install(f)
}

#[pyfunction]
fn set_threads(n: usize) -> PyResult<()> {
    if n == 0 {
        return Err(PyValueError::new_err("threads: must be >= 1"));
    }
    pool_with(Some(n)).map(|_| ())
}

/// `Params::KEYS`, the one declaration of every key of `Simulation(params=…)`,
/// in order: key, case_key (the case-file key, or None where the front
/// computes the value), type ("float", "int", "bool", "str", "vector"),
/// choices (of a "str"), default_from ("required", "preset" or "fixed") and
/// default (the value of a "fixed" one, else None). The Python front
/// generates `demps/core_keys.py` from it (`python -m demps.reference`).
#[pyfunction]
fn parameter_table<'py>(py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
    Params::<2>::KEYS
        .iter()
        .map(|k| {
            let d = PyDict::new(py);
            d.set_item("key", k.name)?;
            d.set_item("case_key", k.case_key)?;
            d.set_item("type", k.ty.name())?;
            d.set_item("choices", k.ty.choices())?;
            d.set_item(
                "default_from",
                match k.default {
                    DefaultFrom::Required => "required",
                    DefaultFrom::Preset => "preset",
                    DefaultFrom::Fixed => "fixed",
                },
            )?;
            let v = Params::<2>::default_value(k.name).map(|v| from_value(py, &v)).transpose()?;
            d.set_item("default", v)?;
            Ok(d)
        })
        .collect()
}

/// {preset name: {key: value}} of every "preset" key of `parameter_table()`
/// (`Scheme::paper`, `Scheme::modern`), in table order.
#[pyfunction]
fn scheme_presets<'py>(py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    for &name in Scheme::NAMES {
        let d = PyDict::new(py);
        for (k, v) in Params::<2>::preset_values(name).expect("a preset of Scheme::NAMES") {
            d.set_item(k, from_value(py, &v)?)?;
        }
        out.set_item(name, d)?;
    }
    Ok(out)
}

/// A material's law from {"rheology": "newtonian" | "bingham" |
/// "power_law", "yield_stress", "plastic_viscosity", "regularisation",
/// "consistency", "flow_index", "min_shear_rate"} (the keys of its law).
fn rheology_law(d: &Bound<'_, PyDict>, what: &str) -> PyResult<Rheology> {
    let num = |k: &str| -> PyResult<f64> {
        d.get_item(k)?.ok_or_else(|| PyValueError::new_err(format!("{what}.{k}: missing")))?.extract::<f64>()
    };
    let name: String = match d.get_item("rheology")? {
        Some(v) => v.extract()?,
        None => "newtonian".into(),
    };
    let law = match name.as_str() {
        "newtonian" => Rheology::Newtonian,
        "bingham" => Rheology::Bingham { yield_stress: num("yield_stress")?, plastic_viscosity: num("plastic_viscosity")?, regularisation: num("regularisation")? },
        "power_law" => Rheology::PowerLaw { consistency: num("consistency")?, index: num("flow_index")?, min_shear_rate: num("min_shear_rate")? },
        other => return Err(PyValueError::new_err(format!("{what}.rheology: {other:?}, expected \"newtonian\", \"bingham\" or \"power_law\""))),
    };
    law.validate(what).map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok(law)
}

/// The preset `name` with the viscous pair term `viscous_term`.
fn scheme_with(name: &str, viscous_term: &str) -> PyResult<Scheme> {
    let mut scheme = Scheme::by_name(name).ok_or_else(|| PyValueError::new_err(format!("scheme: unknown {name:?}")))?;
    scheme.viscous_term = demps_core::scheme::ViscousTerm::parse(viscous_term)
        .ok_or_else(|| PyValueError::new_err(format!("viscous_term: unknown {viscous_term:?}; one of {:?}", demps_core::scheme::ViscousTerm::NAMES)))?;
    Ok(scheme)
}

/// Steady plane Poiseuille flow of `law` on particles
/// (`demps_core::rheology::channel`), with `eddy` = (C_s, Δ [m]) the SPS
/// eddy viscosity on top, `viscous_term` the scheme's viscous pair term:
/// {"y", "u", "mu", "steps", "change"}.
#[pyfunction]
#[pyo3(signature = (law, half_width, rows, density, body_force, dt, max_steps, tolerance, scheme="modern", mirror_walls=true, eddy=None, viscous_term="laplacian"))]
#[allow(clippy::too_many_arguments)]
fn channel_flow<'py>(py: Python<'py>, law: Bound<'py, PyDict>, half_width: f64, rows: usize, density: f64, body_force: f64, dt: f64, max_steps: usize, tolerance: f64, scheme: &str, mirror_walls: bool, eddy: Option<(f64, f64)>, viscous_term: &str) -> PyResult<Bound<'py, PyDict>> {
    let law = rheology_law(&law, "law")?;
    let scheme = scheme_with(scheme, viscous_term)?;
    let c = Channel { half_width, rows, density, body_force, law, dt, max_steps, tolerance, scheme, mirror_walls, eddy };
    let p = py.detach(|| in_pool(|| c.solve())).map_err(|e| PyValueError::new_err(e.to_string()))?;
    let d = PyDict::new(py);
    d.set_item("y", PyArray1::from_vec(py, p.y))?;
    d.set_item("u", PyArray1::from_vec(py, p.u))?;
    d.set_item("mu", PyArray1::from_vec(py, p.mu))?;
    d.set_item("steps", p.steps)?;
    d.set_item("change", p.change)?;
    Ok(d)
}

/// Simple shear of a bonded strip of grains (`demps_core::dem::shear`):
/// {"strain", "stress", "broken", "broken_all", "bonds", "substep",
/// "modulus", "viscosity", "break_shear"} (the last three: the intact
/// lattice's closed forms).
#[pyfunction]
#[pyo3(signature = (material, diameter, density, rows, cols, rate, strain_end, samples=100, step_fraction=0.1))]
#[allow(clippy::too_many_arguments)]
fn dem_simple_shear<'py>(py: Python<'py>, material: Bound<'py, PyDict>, diameter: f64, density: f64, rows: usize, cols: usize, rate: f64, strain_end: f64, samples: usize, step_fraction: f64) -> PyResult<Bound<'py, PyDict>> {
    let material = dem::material(&material, 0)?;
    let t = SimpleShear { material, diameter, density, rows, cols, rate, strain_end, samples, step_fraction };
    let c = py.detach(|| in_pool(|| t.run())).map_err(|e| PyValueError::new_err(e.to_string()))?;
    let d = PyDict::new(py);
    d.set_item("strain", PyArray1::from_vec(py, c.strain))?;
    d.set_item("stress", PyArray1::from_vec(py, c.stress))?;
    d.set_item("broken", PyArray1::from_vec(py, c.broken.into_iter().map(|b| b as u64).collect()))?;
    d.set_item("broken_all", PyArray1::from_vec(py, c.broken_all.into_iter().map(|b| b as u64).collect()))?;
    d.set_item("bonds", c.bonds)?;
    d.set_item("substep", c.substep)?;
    d.set_item("modulus", t.lattice_modulus())?;
    d.set_item("viscosity", t.lattice_viscosity())?;
    d.set_item("break_shear", t.lattice_break_shear())?;
    Ok(d)
}

/// Steady circular Couette flow between a rotating cylinder of grains and
/// a fixed outer wall (`demps_core::framework::couette`): {"l0", "r",
/// "u_theta", "exact", "l2_error", "torque", "exact_torque", "spin_torque",
/// "profile_torque", "wall_torque", "grains", "fluid", "steps"};
/// `viscous_term` the scheme's viscous pair term.
#[pyfunction]
#[pyo3(signature = (inner_radius, outer_radius, gap_particles, omega, density, viscosity, rotation_coupling, scheme="modern", max_steps=200, tolerance=1e-9, viscous_term="laplacian"))]
#[allow(clippy::too_many_arguments)]
fn couette_flow<'py>(py: Python<'py>, inner_radius: f64, outer_radius: f64, gap_particles: usize, omega: f64, density: f64, viscosity: f64, rotation_coupling: bool, scheme: &str, max_steps: usize, tolerance: f64, viscous_term: &str) -> PyResult<Bound<'py, PyDict>> {
    let scheme = scheme_with(scheme, viscous_term)?;
    let c = Couette { inner_radius, outer_radius, gap_particles, omega, density, viscosity, rotation_coupling, max_steps, tolerance, scheme };
    let r = py.detach(|| in_pool(|| c.solve())).map_err(|e| PyValueError::new_err(e.to_string()))?;
    let d = PyDict::new(py);
    d.set_item("l0", r.l0)?;
    d.set_item("r", PyArray1::from_vec(py, r.r))?;
    d.set_item("u_theta", PyArray1::from_vec(py, r.u_theta))?;
    d.set_item("exact", PyArray1::from_vec(py, r.exact))?;
    for (k, v) in [("l2_error", r.l2_error), ("torque", r.torque), ("exact_torque", r.exact_torque), ("spin_torque", r.spin_torque), ("profile_torque", r.profile_torque), ("wall_torque", r.wall_torque)] {
        d.set_item(k, v)?;
    }
    d.set_item("grains", r.grains)?;
    d.set_item("fluid", r.fluid)?;
    d.set_item("steps", r.steps)?;
    Ok(d)
}

/// The SPS eddy viscosity ν_t (`demps_core::turbulence`) of fluid
/// particles at `positions` (N, dim) with `velocities` (N, dim), lattice
/// spacing `l0`, gradient radius `re` [m], C_s and Δ [m].
#[pyfunction]
fn eddy_viscosity<'py>(py: Python<'py>, positions: PyReadonlyArray2<f64>, velocities: PyReadonlyArray2<f64>, l0: f64, re: f64, smagorinsky: f64, filter_width: f64) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let (x, u) = (positions.as_array(), velocities.as_array());
    if x.dim() != u.dim() || !(x.ncols() == 2 || x.ncols() == 3) {
        return Err(PyValueError::new_err(format!("eddy_viscosity: positions {:?} and velocities {:?} must both be (N, 2) or (N, 3)", x.dim(), u.dim())));
    }
    fn rows<const D: usize>(a: &numpy::ndarray::ArrayView2<f64>) -> Vec<Vector<D>> {
        (0..a.nrows()).map(|i| Vector(std::array::from_fn(|k| a[[i, k]]))).collect()
    }
    let nu = if x.ncols() == 2 {
        demps_core::turbulence::eddy_viscosity_of::<2>(rows(&x), rows(&u), l0, re, smagorinsky, filter_width)
    } else {
        demps_core::turbulence::eddy_viscosity_of::<3>(rows(&x), rows(&u), l0, re, smagorinsky, filter_width)
    };
    Ok(PyArray1::from_vec(py, nu))
}

#[pyfunction]
fn threads() -> usize {
    in_pool(rayon::current_num_threads)
}

#[pyfunction]
fn version() -> &'static str {
    env!("CARGO_PKG_VERSION")
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Simulation>()?;
    m.add_class::<dem::DemSimulation>()?;
    m.add_function(wrap_pyfunction!(set_threads, m)?)?;
    m.add_function(wrap_pyfunction!(threads, m)?)?;
    m.add_function(wrap_pyfunction!(parameter_table, m)?)?;
    m.add_function(wrap_pyfunction!(scheme_presets, m)?)?;
    m.add_function(wrap_pyfunction!(version, m)?)?;
    m.add_function(wrap_pyfunction!(channel_flow, m)?)?;
    m.add_function(wrap_pyfunction!(couette_flow, m)?)?;
    m.add_function(wrap_pyfunction!(dem_simple_shear, m)?)?;
    m.add_function(wrap_pyfunction!(eddy_viscosity, m)?)?;
    m.add("SimulationError", m.py().get_type::<SimulationError>())?;
    Ok(())
}
