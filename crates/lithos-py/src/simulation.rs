//! `lithos.Simulation`: the world of a job = "simulation" case, stepped by the script.
//!
//! The per-particle and per-node arrays are NumPy views of the world's own vectors
//! (read-only: the script changes the world through the setters). The library keeps those
//! vectors' buffers for the life of the world (a renumbering reorders them in place,
//! `lithos::math::permute`), so that a view shows every later step; a new world (`resume`)
//! is a new `Simulation`, and the views of the old one keep it alive.

use crate::case::Case;
use crate::convert::json_to_py;
use crate::errors::{run_error, unstable};
use crate::{in_pool, pool, SigintGuard};
use glam::{DVec2, DVec3};
use lithos::dem::particles::Motion;
use lithos::driver::{self, StopRequest};
use lithos::run::scripted;
use lithos::{Dim, World, D2, D3};
use numpy::PyArrayDyn;
use pyo3::exceptions::{PyKeyboardInterrupt, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::path::PathBuf;
use std::sync::Arc;

/// Types laid out as `N` consecutive f64 (the vectors of 2D and 3D, and scalars): their
/// vectors can be viewed as an (n, N) array of f64 without a copy.
///
/// # Safety
/// The type is `repr(C)` of exactly `N` f64 (glam's DVec2 and DVec3 are).
unsafe trait F64s: Copy {
    const N: usize;
}
unsafe impl F64s for f64 {
    const N: usize = 1;
}
unsafe impl F64s for DVec2 {
    const N: usize = 2;
}
unsafe impl F64s for DVec3 {
    const N: usize = 3;
}

/// The dimensions' types as the views need them.
pub trait PyDim: Dim<V = Self::Vec, A = Self::Ang> {
    #[allow(private_bounds)]
    type Vec: F64s + lithos::Vector;
    #[allow(private_bounds)]
    type Ang: F64s + lithos::Vector;
    /// The orientation as numbers: the angle (rad) in 2D, a unit quaternion (x, y, z, w) in 3D.
    fn orientation(r: &Self::R) -> Vec<f64>;
}

impl PyDim for D2 {
    type Vec = DVec2;
    type Ang = f64;
    fn orientation(r: &Self::R) -> Vec<f64> {
        vec![r.angle]
    }
}

impl PyDim for D3 {
    type Vec = DVec3;
    type Ang = DVec3;
    fn orientation(r: &Self::R) -> Vec<f64> {
        vec![r.x, r.y, r.z, r.w]
    }
}

fn flat<T: F64s>(v: &[T]) -> &[f64] {
    // SAFETY: `F64s` types are N consecutive f64 with f64's alignment
    unsafe { std::slice::from_raw_parts(v.as_ptr() as *const f64, v.len() * T::N) }
}

/// A read-only NumPy array over `data`, kept alive by (and only valid with) `owner`.
fn view<'py, T: numpy::Element>(
    owner: &Bound<'py, PyAny>,
    data: &[T],
    shape: &[usize],
) -> PyResult<Bound<'py, PyAny>> {
    let a = ndarray::ArrayViewD::from_shape(ndarray::IxDyn(shape), data)
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    // SAFETY: the data lives in the world that `owner` holds; the buffers are never
    // reallocated while the world lives (see the module's doc)
    let arr = unsafe { PyArrayDyn::<T>::borrow_from_array(&a, owner.clone()) };
    let kw = PyDict::new(owner.py());
    kw.set_item("write", false)?;
    arr.call_method("setflags", (), Some(&kw))?;
    Ok(arr.into_any())
}

/// A view of a vector of vectors: (n, N), or (n,) for scalars.
fn vec_view<'py, T: F64s>(owner: &Bound<'py, PyAny>, v: &[T]) -> PyResult<Bound<'py, PyAny>> {
    if T::N == 1 {
        view(owner, flat(v), &[v.len()])
    } else {
        view(owner, flat(v), &[v.len(), T::N])
    }
}

/// A NumPy array that owns a copy of `data`.
fn owned<'py, T: numpy::Element>(
    py: Python<'py>,
    data: Vec<T>,
    shape: &[usize],
) -> PyResult<Bound<'py, PyAny>> {
    let a = ndarray::ArrayD::from_shape_vec(ndarray::IxDyn(shape), data)
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok(numpy::PyArray::from_owned_array(py, a).into_any())
}

pub enum Worlds {
    D2(Box<World<D2>>),
    D3(Box<World<D3>>),
}

/// Calls `$body` with `$w` the world, whatever its dimension (`D` its type).
macro_rules! on_world {
    ($s:expr, $w:ident => $body:expr) => {
        match $s {
            Worlds::D2($w) => {
                #[allow(unused)]
                type D = D2;
                $body
            }
            Worlds::D3($w) => {
                #[allow(unused)]
                type D = D3;
                $body
            }
        }
    };
}

/// The world of a job = "simulation" case, built as `lithos run` builds it and stepped by
/// the script: `step(n)`, `run(steps, every, hook)`; its state read between steps.
#[pyclass(module = "lithos")]
pub struct Simulation {
    world: Worlds,
    case: Case,
    pool: Option<Arc<rayon::ThreadPool>>,
    /// The outputs `snapshot` writes, and their folder.
    output: Option<(PathBuf, lithos::run::output::Output)>,
}

impl Simulation {
    pub fn build(py: Python<'_>, case: &Case, threads: Option<usize>) -> PyResult<Self> {
        let cf = case.file(py)?;
        let pool = pool(threads)?;
        let world = py
            .detach(|| {
                in_pool(&pool, || match case.dimension() {
                    2 => scripted::build::<D2>(&cf).map(|w| Worlds::D2(Box::new(w))),
                    _ => scripted::build::<D3>(&cf).map(|w| Worlds::D3(Box::new(w))),
                })
            })
            .map_err(|e| case.error(py, e))?;
        Ok(Self {
            world,
            case: case.clone(),
            pool,
            output: None,
        })
    }

    /// Advances by `n` steps with the interpreter released; a stop from Ctrl-C ends it early
    /// (then KeyboardInterrupt).
    fn advance(&mut self, py: Python<'_>, n: u64) -> PyResult<()> {
        let stop = StopRequest::default();
        let guard = SigintGuard::new(&stop);
        let pool = self.pool.clone();
        let world = &mut self.world;
        let outcome = py.detach(|| {
            in_pool(&pool, || {
                on_world!(world, w => {
                    let mut job = driver::Steps::more(&**w, n);
                    let Ok(o) = driver::drive(&mut **w, &mut job, &stop);
                    o
                })
            })
        });
        drop(guard);
        if let Some(e) = outcome.failure {
            return Err(unstable(py, e));
        }
        if stop.status().is_some() {
            // Python's handler has seen the signal too; raise it now, as Python would
            py.check_signals()?;
            return Err(PyKeyboardInterrupt::new_err("stopped by Ctrl-C"));
        }
        Ok(())
    }

    fn slot_of_ids(&self, ids: &[u64]) -> PyResult<Vec<usize>> {
        let gid = on_world!(&self.world, w => &w.particles.gid);
        let mut by_id: Vec<(u64, usize)> = gid.iter().enumerate().map(|(k, &g)| (g, k)).collect();
        by_id.sort_unstable();
        ids.iter()
            .map(|id| {
                by_id
                    .binary_search_by_key(id, |&(g, _)| g)
                    .map(|i| by_id[i].1)
                    .map_err(|_| {
                        PyValueError::new_err(format!(
                            "no particle has the id {id} (ids are 0 to {} in the order the \
                             particles were made; see Simulation.ids)",
                            gid.len().saturating_sub(1)
                        ))
                    })
            })
            .collect()
    }
}

/// A vector of `T::N` components from a list, `what` naming it in the error.
fn components<T: F64s>(v: &[f64], what: &str, dimension: usize) -> PyResult<T> {
    if v.len() != T::N {
        return Err(PyValueError::new_err(format!(
            "{what} has {} components; in {dimension}D it has {}",
            v.len(),
            T::N
        )));
    }
    // SAFETY: `F64s` types are N consecutive f64; the length is checked
    Ok(unsafe { std::ptr::read_unaligned(v.as_ptr() as *const T) })
}

fn vector_list<'py, V: F64s>(py: Python<'py>, v: &V) -> PyResult<Bound<'py, PyAny>> {
    Ok(PyList::new(py, flat(std::slice::from_ref(v)))?.into_any())
}

#[pymethods]
impl Simulation {
    #[new]
    #[pyo3(signature = (case, threads=None))]
    fn py_new(py: Python<'_>, case: &Case, threads: Option<usize>) -> PyResult<Self> {
        Self::build(py, case, threads)
    }

    /// The case's world at the newest checkpoint in `path`: one that `save` wrote, or one of
    /// `lithos run CASE --out OUT` (its output folder). Stepped on, it gives the bits of the
    /// uninterrupted run.
    #[staticmethod]
    #[pyo3(signature = (case, path, threads=None))]
    fn resume(
        py: Python<'_>,
        case: &Case,
        path: PathBuf,
        threads: Option<usize>,
    ) -> PyResult<Self> {
        let cf = case.file(py)?;
        let pool = pool(threads)?;
        let world = py
            .detach(|| {
                in_pool(&pool, || match case.dimension() {
                    2 => scripted::resume::<D2>(&cf, &path).map(|w| Worlds::D2(Box::new(w))),
                    _ => scripted::resume::<D3>(&cf, &path).map(|w| Worlds::D3(Box::new(w))),
                })
            })
            .map_err(|e| case.error(py, e))?;
        Ok(Self {
            world,
            case: case.clone(),
            pool,
            output: None,
        })
    }

    /// Writes a checkpoint of the world into the folder `path` (`checkpoint_<step>.lck`, the
    /// newest two kept); returns the file's path.
    fn save(&self, py: Python<'_>, path: PathBuf) -> PyResult<PathBuf> {
        let r = on_world!(&self.world, w => scripted::save(&**w, &path));
        r.map(|(p, _)| p).map_err(|e| run_error(py, e))
    }

    /// Writes the world's state into the folder `out` as `lithos run` writes a snapshot of the
    /// same case: the particle (bond, mesh) VTU frames and their PVD series (ParaView opens
    /// `simulation.pvd`), a row of history.csv, bond_breaks.csv and energy.png. The first call
    /// for a folder prepares it as a run does; each later one adds a frame.
    fn snapshot(&mut self, py: Python<'_>, out: PathBuf) -> PyResult<()> {
        let cf = self.case.file(py)?;
        if self.output.as_ref().is_none_or(|(dir, _)| *dir != out) {
            let o = on_world!(&self.world, w => scripted::open_output(&cf, &**w, &out));
            self.output = Some((out, o.map_err(|e| self.case.error(py, e))?));
        }
        let Some((_, o)) = &mut self.output else {
            unreachable!("opened above")
        };
        let r = on_world!(&self.world, w => scripted::write_snapshot(o, &**w));
        r.map_err(|e| run_error(py, e))
    }

    /// Advances the world by `n` steps (the interpreter released meanwhile).
    #[pyo3(signature = (n=1))]
    fn step(&mut self, py: Python<'_>, n: u64) -> PyResult<()> {
        self.advance(py, n)
    }

    /// Advances by `steps`, calling `hook(simulation)` after every `every` steps (and after
    /// the last). A hook that returns True stops the run there. Returns "completed" or
    /// "stopped".
    #[pyo3(signature = (steps, hook=None, every=1))]
    fn run(
        slf: &Bound<'_, Self>,
        steps: u64,
        hook: Option<Py<PyAny>>,
        every: u64,
    ) -> PyResult<&'static str> {
        let py = slf.py();
        if every == 0 {
            return Err(PyValueError::new_err("every is 0; give at least 1 step"));
        }
        let Some(hook) = hook else {
            slf.borrow_mut().advance(py, steps)?;
            return Ok("completed");
        };
        let mut done = 0;
        while done < steps {
            let n = every.min(steps - done);
            slf.borrow_mut().advance(py, n)?;
            done += n;
            if hook.call1(py, (slf,))?.is_truthy(py)? {
                return Ok("stopped");
            }
        }
        Ok("completed")
    }

    /// Steps done, time t^n (s), time step (s) and the guaranteed critical step (s).
    #[getter]
    fn steps(&self) -> u64 {
        on_world!(&self.world, w => w.steps)
    }
    #[getter]
    fn time(&self) -> f64 {
        on_world!(&self.world, w => w.time)
    }
    #[getter]
    fn dt(&self) -> f64 {
        on_world!(&self.world, w => w.dt)
    }
    #[getter]
    fn critical_time_step(&self) -> f64 {
        on_world!(&self.world, w => w.critical_time_step)
    }
    #[getter]
    fn dimension(&self) -> u8 {
        self.case.dimension()
    }
    #[getter]
    fn case(&self) -> Case {
        self.case.clone()
    }
    fn __len__(&self) -> usize {
        on_world!(&self.world, w => w.particles.len())
    }
    fn __repr__(&self) -> String {
        on_world!(&self.world, w => format!(
            "Simulation({}D, {} particles, {} bonds, {} elements, step {}, t = {:.6e} s)",
            D::D,
            w.particles.len(),
            w.bonds.len(),
            w.fem.as_ref().map_or(0, |f| f.solid.mesh.elements()),
            w.steps,
            w.time
        ))
    }

    // --- particle arrays: views, in storage order (`ids` gives each slot's particle) ---

    /// Each slot's particle id (its place in the order particles were made; stable).
    #[getter]
    fn ids<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyAny>> {
        let s = slf.borrow();
        on_world!(&s.world, w => view(slf.as_any(), &w.particles.gid, &[w.particles.len()]))
    }
    /// Centres x^n (m), (n, dim).
    #[getter]
    fn positions<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyAny>> {
        let s = slf.borrow();
        on_world!(&s.world, w => vec_view(slf.as_any(), &w.particles.x))
    }
    /// Centres at the start (m), (n, dim).
    #[getter]
    fn reference_positions<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyAny>> {
        let s = slf.borrow();
        on_world!(&s.world, w => vec_view(slf.as_any(), &w.particles.x_ref))
    }
    /// Velocities v^(n-1/2) (m/s, the central difference's half step), (n, dim).
    #[getter]
    fn velocities<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyAny>> {
        let s = slf.borrow();
        on_world!(&s.world, w => vec_view(slf.as_any(), &w.particles.v))
    }
    /// Angular velocities (rad/s) at the half step: (n,) in 2D, (n, 3) in 3D.
    #[getter]
    fn angular_velocities<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyAny>> {
        let s = slf.borrow();
        on_world!(&s.world, w => vec_view(slf.as_any(), &w.particles.w))
    }
    /// Resultant contact forces F^cont at x^n (N; 2D per unit thickness), (n, dim).
    #[getter]
    fn forces<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyAny>> {
        let s = slf.borrow();
        on_world!(&s.world, w => vec_view(slf.as_any(), &w.particles.f))
    }
    /// Resultant contact torques T^cont at x^n (N m): (n,) in 2D, (n, 3) in 3D.
    #[getter]
    fn torques<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyAny>> {
        let s = slf.borrow();
        on_world!(&s.world, w => vec_view(slf.as_any(), &w.particles.t))
    }
    /// Radii (m), (n,).
    #[getter]
    fn radii<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyAny>> {
        let s = slf.borrow();
        on_world!(&s.world, w => view(slf.as_any(), &w.particles.radius, &[w.particles.len()]))
    }
    /// Masses (kg; 2D per unit thickness), (n,).
    #[getter]
    fn masses<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyAny>> {
        let s = slf.borrow();
        on_world!(&s.world, w => view(slf.as_any(), &w.particles.mass, &[w.particles.len()]))
    }
    /// Orientations (a copy): the angle (rad), (n,), in 2D; unit quaternions (x, y, z, w),
    /// (n, 4), in 3D. Tracked where bonds need them or `[output] orientation = true`.
    #[getter]
    fn orientations<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        on_world!(&self.world, w => {
            let n = w.particles.len();
            let data: Vec<f64> = w.particles.rot.iter().flat_map(D::orientation).collect();
            if D::D == 2 { owned(py, data, &[n]) } else { owned(py, data, &[n, 4]) }
        })
    }
    /// Each particle's stress, eq. (50) (Pa; a copy), (n, 3, 3).
    #[getter]
    fn stresses<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        on_world!(&self.world, w => {
            let s = lithos::averaging::particle_stresses(&**w);
            let n = s.len();
            owned(py, s.into_iter().flatten().flatten().collect(), &[n, 3, 3])
        })
    }

    /// The bonds (copies), in the bond list's order: a dict of arrays `i`, `j` (the partners'
    /// ids), `intact` (bool), `normal_force` (N, tension positive) and `tangential_force`
    /// (N, magnitude); forces are zero for broken bonds.
    #[getter]
    fn bonds<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        on_world!(&self.world, w => {
            let nb = w.bonds.len();
            let d = PyDict::new(py);
            d.set_item("i", owned(py, w.bonds.iter().map(|b| b.gid_i).collect(), &[nb])?)?;
            d.set_item("j", owned(py, w.bonds.iter().map(|b| b.gid_j).collect(), &[nb])?)?;
            d.set_item("intact", owned(py, w.bonds.iter().map(|b| b.intact).collect(), &[nb])?)?;
            let (fnv, ftv) = lithos::run::output::bond_forces(&**w);
            d.set_item("normal_force", owned(py, fnv, &[nb])?)?;
            d.set_item("tangential_force", owned(py, ftv, &[nb])?)?;
            Ok(d)
        })
    }
    /// Bonds broken so far.
    #[getter]
    fn bonds_broken(&self) -> usize {
        on_world!(&self.world, w => w.breaks.len())
    }

    /// The energy ledger at the current level (J; 2D per unit thickness), with the keys of
    /// summary.json `energy_j`, and `balance_error` (the residual over its scale).
    #[getter]
    fn energy<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        on_world!(&self.world, w => {
            let mut e = lithos::run::energy_json(&w.energy.level);
            e["balance_error"] = serde_json::json!(w.energy.balance_error());
            json_to_py(py, &e)
        })
    }

    /// The walls: a list of dicts with `name`, `point`, `normal`, `velocity` (m/s),
    /// `displacement` (m) and `force_on_particles` (N, the force the wall exerts).
    #[getter]
    fn walls<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let list = PyList::empty(py);
        on_world!(&self.world, w => {
            for wall in &w.walls {
                let d = PyDict::new(py);
                d.set_item("name", &wall.name)?;
                d.set_item("point", vector_list(py, &wall.point)?)?;
                d.set_item("normal", vector_list(py, &wall.normal)?)?;
                d.set_item("velocity", vector_list(py, &wall.velocity)?)?;
                d.set_item("displacement", vector_list(py, &wall.displacement)?)?;
                d.set_item("force_on_particles", vector_list(py, &wall.force_on_particles)?)?;
                list.append(d)?;
            }
        });
        Ok(list)
    }

    /// The tools: a list of dicts with `name`, `centre` (m), `angle` (rad),
    /// `force_on_particles` (N) and `moment_on_particles` (N m).
    #[getter]
    fn tools<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let list = PyList::empty(py);
        on_world!(&self.world, w => {
            for t in &w.tools {
                let d = PyDict::new(py);
                d.set_item("name", &t.name)?;
                d.set_item("centre", vector_list(py, &t.state.centre)?)?;
                d.set_item("angle", t.state.angle)?;
                d.set_item("force_on_particles", vector_list(py, &t.state.force_on_particles)?)?;
                d.set_item("moment_on_particles", vector_list(py, &t.state.moment_on_particles)?)?;
                list.append(d)?;
            }
        });
        Ok(list)
    }

    /// Sets a wall's velocity (m/s) from the next step on (a `ramp` of the case still
    /// scales it while it lasts).
    fn set_wall_velocity(&mut self, name: &str, velocity: Vec<f64>) -> PyResult<()> {
        on_world!(&mut self.world, w => {
            let names: Vec<String> = w.walls.iter().map(|x| x.name.clone()).collect();
            let Some(wall) = w.walls.iter_mut().find(|x| x.name == name) else {
                return Err(PyValueError::new_err(format!(
                    "no wall is named \"{name}\"; the walls are {names:?}"
                )));
            };
            wall.velocity = components(&velocity, "velocity", D::D)?;
            Ok(())
        })
    }

    /// Sets the prescribed velocity (m/s) and, optionally, angular velocity (rad/s; a
    /// number in 2D, 3 in 3D) of particles with a prescribed motion, by id.
    #[pyo3(signature = (ids, velocity, angular_velocity=None))]
    fn set_prescribed_velocity(
        &mut self,
        ids: Vec<u64>,
        velocity: Vec<f64>,
        angular_velocity: Option<Vec<f64>>,
    ) -> PyResult<()> {
        let slots = self.slot_of_ids(&ids)?;
        on_world!(&mut self.world, w => {
            let v = components(&velocity, "velocity", D::D)?;
            let om = match &angular_velocity {
                None => None,
                Some(a) => Some(components(a, "angular_velocity", D::D)?),
            };
            let p = &mut w.particles;
            for (&k, id) in slots.iter().zip(&ids) {
                if p.motion[k] != Motion::Prescribed {
                    return Err(PyValueError::new_err(format!(
                        "particle {id} moves as {:?}; only particles with a prescribed motion \
                         ([[particles]] velocity or a region's prescribed motion) take one",
                        p.motion[k]
                    )));
                }
            }
            for &k in &slots {
                p.presc_v[k] = v;
                if let Some(om) = om {
                    p.presc_w[k] = om;
                }
            }
            Ok(())
        })
    }

    // --- finite elements ---

    /// The mesh's node coordinates (m; a copy), (nodes, dim); None without elements.
    #[getter]
    fn fe_nodes<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        on_world!(&self.world, w => {
            let Some(fe) = &w.fem else { return Ok(None) };
            let m = &fe.solid.mesh;
            let data = m.nodes.iter().flat_map(|x| x[..D::D].to_vec()).collect();
            owned(py, data, &[m.nodes.len(), D::D]).map(Some)
        })
    }
    /// The elements' node indices (a copy), (elements, nodes per element).
    #[getter]
    fn fe_connectivity<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        on_world!(&self.world, w => {
            let Some(fe) = &w.fem else { return Ok(None) };
            let m = &fe.solid.mesh;
            owned(py, m.connectivity.clone(), &[m.elements(), m.kind.nodes()]).map(Some)
        })
    }
    /// Node displacements (m; a view), (nodes, dim).
    #[getter]
    fn fe_displacements<'py>(slf: &Bound<'py, Self>) -> PyResult<Option<Bound<'py, PyAny>>> {
        let s = slf.borrow();
        on_world!(&s.world, w => match &w.fem {
            None => Ok(None),
            Some(fe) => vec_view(slf.as_any(), &fe.solid.u).map(Some),
        })
    }
    /// Node velocities (m/s; a view, the half step), (nodes, dim).
    #[getter]
    fn fe_velocities<'py>(slf: &Bound<'py, Self>) -> PyResult<Option<Bound<'py, PyAny>>> {
        let s = slf.borrow();
        on_world!(&s.world, w => match &w.fem {
            None => Ok(None),
            Some(fe) => vec_view(slf.as_any(), &fe.solid.v).map(Some),
        })
    }
    /// Each element's mean stress over its integration points (Pa; a copy), (elements, 6):
    /// xx, yy, zz, xy, yz, xz (ParaView's order, as in the mesh VTU files).
    #[getter]
    fn fe_stresses<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        on_world!(&self.world, w => {
            let Some(fe) = &w.fem else { return Ok(None) };
            let s = &fe.solid;
            let ne = s.mesh.elements();
            let mut data = Vec::with_capacity(6 * ne);
            for e in 0..ne {
                let m = s.element_mean(&s.stress, e);
                data.extend([m[0], m[1], m[2], m[5], m[3], m[4]]);
            }
            owned(py, data, &[ne, 6]).map(Some)
        })
    }
}
