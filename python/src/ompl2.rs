//! The native halves of `rmplan.ompl`, the pieces for scripts that plan with PyPI `ompl` (OMPL 2.0, nanobind):
//! the RM objective's costs, the CLIK solver and state sampler, the tip goal's distance, and the installation of
//! a state sampler allocator (which ompl 2.0.1's Python bindings lack).
//!
//! The costs are those of the C++ `rmplan::ReflectedMassObjective`: the same bridge settings
//! (`ffi::objective_settings`) and the same `RmObjective`, with its per-state cache.
//!
//! # Reading OMPL states without a Python call
//! RRT* calls `motionCost` hundreds of times per iteration, so the costs read the joint values straight from the
//! C++ state behind the nanobind object (`RealVectorStateSpace::StateType` holds `double *values` after its vtable pointer), the
//! way nanobind's own `inst_ptr` finds it. That layout is checked once per accessor, on the first state it sees,
//! against `state[0:n]`; where the check fails (another nanobind version), states are read and written through
//! `state[0:n]` instead.

use std::ffi::{c_char, c_ulong, c_void};
use std::path::PathBuf;
use std::sync::atomic::{AtomicU8, Ordering};
use std::sync::{Arc, Mutex};

use nalgebra::Vector3;
use numpy::PyArray1;
use pyo3::exceptions::{PyRuntimeError, PyTypeError, PyValueError};
use pyo3::ffi;
use pyo3::prelude::*;
use pyo3::types::{PyList, PySlice, PyTuple, PyType};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use rmplan::clik::{ClikSampler, GoalMemory, GoalRestart, NullspaceSettings};
use rmplan::collision::{CollisionChecker, ObstacleFilter};
use rmplan::ffi::bridge::{ClikConfig, ObjectiveConfig};
use rmplan::ffi::{clik_settings, objective_settings};
use rmplan::kinematics::{forward_kinematics, point_position};
use rmplan::objective::RmObjective;
use rmplan::{RobotModel, Workspace};

use crate::robot::{Configurations, Robot};
use crate::{require_file, to_py_err, vector3};

/// The C++ object of a nanobind instance, as nanobind's `inst_ptr` finds it: after `PyObject_HEAD`, `nb_inst`
/// holds an `i32` offset and a `u32` of flags (bits 0–1 the state, 2 = ready; bit 2 set: the object lies at the
/// offset, clear: a pointer to it does). Null unless the instance is ready.
///
/// # Safety
/// `object` must be a live instance of a nanobind-bound type.
unsafe fn nanobind_object(object: *mut ffi::PyObject) -> *mut c_void {
    const STATE_READY: u32 = 2;
    let base = object.cast::<u8>();
    let head = std::mem::size_of::<ffi::PyObject>();
    let offset = base.add(head).cast::<i32>().read_unaligned();
    let flags = base.add(head + 4).cast::<u32>().read_unaligned();
    if flags & 0b11 != STATE_READY {
        return std::ptr::null_mut();
    }
    let at = base.offset(offset as isize);
    if flags & 0b100 != 0 {
        at.cast()
    } else {
        at.cast::<*mut c_void>().read_unaligned()
    }
}

fn ompl_base(py: Python<'_>) -> PyResult<Bound<'_, PyModule>> {
    PyModule::import(py, "ompl.base")
        .map_err(|e| PyRuntimeError::new_err(format!("rmplan.ompl needs PyPI ompl 2.0.1 (pip install ompl): {e}")))
}

/// Reads and writes the joint values of `RealVectorStateSpace` states of one dimension.
struct StateAccess {
    dof: usize,
    /// `ompl.base.RealVectorStateType`: states of exactly this type are read through the C++ pointer once the
    /// layout has passed the check on the first such state.
    state_type: Option<Py<PyType>>,
    layout: AtomicU8,
}

const LAYOUT_UNCHECKED: u8 = 0;
const LAYOUT_DIRECT: u8 = 1;
const LAYOUT_PYTHON: u8 = 2;

impl StateAccess {
    /// For the states of `space` (a `StateSpace` or `SpaceInformation`), which must have `dof` dimensions.
    fn new(space: &Bound<'_, PyAny>, dof: usize) -> PyResult<StateAccess> {
        let py = space.py();
        let dimension: usize = match space.getattr("getStateDimension") {
            Ok(method) => method.call0()?.extract()?,
            Err(_) => space.call_method0("getDimension")?.extract()?,
        };
        if dimension != dof {
            return Err(PyValueError::new_err(format!(
                "the state space has dimension {dimension}, but the robot has {dof} joints"
            )));
        }
        let state_type = ompl_base(py)?.getattr("RealVectorStateType").ok().and_then(|t| t.cast_into::<PyType>().ok());
        Ok(StateAccess { dof, state_type: state_type.map(Bound::unbind), layout: AtomicU8::new(LAYOUT_UNCHECKED) })
    }

    /// Whether the C++ pointer of `state` (a RealVectorStateType) shows the same values as `state[0:n]`.
    fn layout_matches(&self, state: &Bound<'_, PyAny>) -> bool {
        let Ok(through_python) = self.read_slow(state) else { return false };
        // SAFETY: `state` is a live RealVectorStateType of a space with `dof` dimensions.
        let Some(pointer) = (unsafe { Self::values_pointer(state) }) else { return false };
        let through_pointer = unsafe { std::slice::from_raw_parts(pointer, self.dof) };
        through_pointer.iter().zip(&through_python).all(|(a, b)| a.to_bits() == b.to_bits())
    }

    /// `values` of the C++ `RealVectorStateSpace::StateType` behind `state`.
    ///
    /// # Safety
    /// `state` must be a live `ompl.base.RealVectorStateType`.
    unsafe fn values_pointer(state: &Bound<'_, PyAny>) -> Option<*mut f64> {
        let object = nanobind_object(state.as_ptr());
        if object.is_null() {
            return None;
        }
        // `State` has a virtual destructor: `double *values` follows the vtable pointer.
        let values = object.cast::<u8>().add(std::mem::size_of::<*const c_void>()).cast::<*mut f64>().read();
        (!values.is_null()).then_some(values)
    }

    /// The C++ values of a RealVectorStateType state, once its layout passed the check; `None` for other states.
    /// A state whose values block is smaller than the robot's joints (a state of a smaller space) is an error
    /// before anything is read or written: a state does not know its space, but the block it points to knows its
    /// size (OMPL allocates it with `new double[dimension]`).
    fn direct(&self, state: &Bound<'_, PyAny>) -> PyResult<Option<*mut f64>> {
        let Some(state_type) = self.state_type.as_ref() else { return Ok(None) };
        if !state.get_type().is(state_type.bind(state.py())) {
            return Ok(None);
        }
        // SAFETY: the type is exactly RealVectorStateType.
        let Some(values) = (unsafe { Self::values_pointer(state) }) else { return Ok(None) };
        // SAFETY: `values` is OMPL's heap block of the state's values (glibc's operator new is malloc).
        let capacity = unsafe { libc::malloc_usable_size(values.cast()) } / std::mem::size_of::<f64>();
        if capacity < self.dof {
            return Err(PyValueError::new_err(format!(
                "the state holds {capacity} values or fewer, but the robot has {} joints (a state of another space)",
                self.dof
            )));
        }
        let layout = match self.layout.load(Ordering::Relaxed) {
            LAYOUT_UNCHECKED => {
                let layout = if self.layout_matches(state) { LAYOUT_DIRECT } else { LAYOUT_PYTHON };
                self.layout.store(layout, Ordering::Relaxed);
                layout
            }
            layout => layout,
        };
        Ok((layout == LAYOUT_DIRECT).then_some(values))
    }

    fn slice<'py>(&self, py: Python<'py>) -> Bound<'py, PySlice> {
        PySlice::new(py, 0, self.dof as isize, 1)
    }

    fn read_slow(&self, state: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
        let values: Vec<f64> = state.get_item(self.slice(state.py())).and_then(|v| v.extract()).map_err(|_| {
            PyTypeError::new_err(format!("expected an OMPL RealVectorStateSpace state, got {}", type_name(state)))
        })?;
        if values.len() != self.dof {
            return Err(PyValueError::new_err(format!(
                "expected a state of {} values, got {}",
                self.dof,
                values.len()
            )));
        }
        Ok(values)
    }

    fn write_slow(&self, state: &Bound<'_, PyAny>, values: &[f64]) -> PyResult<()> {
        state.set_item(self.slice(state.py()), PyList::new(state.py(), values)?)
    }

    fn write(&self, state: &Bound<'_, PyAny>, values: &[f64]) -> PyResult<()> {
        match self.direct(state)? {
            // SAFETY: as in `read`.
            Some(p) => unsafe { std::ptr::copy_nonoverlapping(values.as_ptr(), p, self.dof) },
            None => self.write_slow(state, values)?,
        }
        Ok(())
    }
}

fn type_name(value: &Bound<'_, PyAny>) -> String {
    value.get_type().name().map(|n| n.to_string()).unwrap_or_else(|_| "?".into())
}

/// Joint values on the stack for chains of up to this many joints (RRT*'s hot path allocates nothing).
const STACK_JOINTS: usize = 16;

/// Joint values read from OMPL states or arrays.
struct Joints {
    stack: [f64; STACK_JOINTS],
    heap: Vec<f64>,
    dof: usize,
}

impl Joints {
    fn new(dof: usize) -> Joints {
        Joints { stack: [0.0; STACK_JOINTS], heap: if dof > STACK_JOINTS { vec![0.0; dof] } else { Vec::new() }, dof }
    }

    fn values(&mut self) -> &mut [f64] {
        if self.dof > STACK_JOINTS {
            &mut self.heap
        } else {
            &mut self.stack[..self.dof]
        }
    }
}

/// Read a state or, for calls from Python with arrays, a `(dof,)` array.
fn read_joints(access: &StateAccess, robot: Option<&Robot>, value: &Bound<'_, PyAny>) -> PyResult<Joints> {
    let mut joints = Joints::new(access.dof);
    if let Some(pointer) = access.direct(value)? {
        // SAFETY: `dof` values: the space's dimension was checked when the accessor was made.
        joints.values().copy_from_slice(unsafe { std::slice::from_raw_parts(pointer, access.dof) });
        return Ok(joints);
    }
    if let (Some(robot), true) = (robot, value.cast::<numpy::PyUntypedArray>().is_ok()) {
        return match robot.configurations(value)? {
            Configurations::One(q) => {
                joints.values().copy_from_slice(q.as_slice()?);
                Ok(joints)
            }
            Configurations::Many(..) => Err(PyValueError::new_err("expected one configuration of shape (dof,)")),
        };
    }
    joints.values().copy_from_slice(&access.read_slow(value)?);
    Ok(joints)
}

/// The RM objective of the C++ `rmplan::ReflectedMassObjective`, for `rmplan.ompl.ReflectedMassObjective`.
#[pyclass(frozen, module = "rmplan._rmplan")]
struct ObjectiveCore {
    objective: RmObjective,
    robot: Py<Robot>,
    access: StateAccess,
    /// RM is evaluated at the tip: the tip's travel then bounds the cost from below.
    at_tip: bool,
}

#[pymethods]
impl ObjectiveCore {
    #[new]
    #[pyo3(signature = (robot, si, direction, beta, maximize, joint_weight, normalization, link=None, point=None, rm_resolution=0.2))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        robot: Bound<'_, Robot>,
        si: &Bound<'_, PyAny>,
        direction: &Bound<'_, PyAny>,
        beta: f64,
        maximize: bool,
        joint_weight: f64,
        normalization: Option<(f64, f64)>,
        link: Option<String>,
        point: Option<&Bound<'_, PyAny>>,
        rm_resolution: f64,
    ) -> PyResult<ObjectiveCore> {
        let model = robot.get().model.clone();
        let direction = vector3(direction, "direction").map_err(|_| to_py_err(rmplan::Error::BadDirection))?;
        let point = match point {
            Some(p) => vector3(p, "point")?,
            None => [0.0; 3],
        };
        let config = ObjectiveConfig {
            direction,
            beta,
            maximize,
            joint_weight,
            auto_normalization: normalization.is_none(),
            rm_offset: normalization.map_or(0.0, |n| n.0),
            rm_scale: normalization.map_or(1.0, |n| n.1),
            link: link.unwrap_or_default(),
            point,
            rm_resolution,
        };
        let settings = objective_settings(&model, &config).map_err(to_py_err)?;
        let at_tip = settings.point.body == model.tip_point().body
            && (settings.point.local - model.tip_point().local).norm() <= 1e-12;
        let objective = RmObjective::new(model.clone(), settings).map_err(to_py_err)?;
        let access = StateAccess::new(si, model.dof())?;
        Ok(ObjectiveCore { objective, robot: robot.unbind(), access, at_tip })
    }

    /// Cost density `β + (1 − β) r(q)` (per metre travelled); inf where the model cannot evaluate the state.
    fn state_cost(&self, state: &Bound<'_, PyAny>) -> PyResult<f64> {
        let mut q = read_joints(&self.access, Some(self.robot.get()), state)?;
        Ok(self.objective.state_cost(q.values()).unwrap_or(f64::INFINITY))
    }

    /// Additive cost of the straight motion `a → b`; inf where the model cannot evaluate a state.
    fn motion_cost(&self, a: &Bound<'_, PyAny>, b: &Bound<'_, PyAny>) -> PyResult<f64> {
        let robot = Some(self.robot.get());
        let (mut qa, mut qb) = (read_joints(&self.access, robot, a)?, read_joints(&self.access, robot, b)?);
        Ok(self.objective.motion_cost(qa.values(), qb.values()).unwrap_or(f64::INFINITY))
    }

    /// Admissible lower bound `β · d(a, b)` on the cost of any path `a → b`.
    fn motion_cost_heuristic(&self, a: &Bound<'_, PyAny>, b: &Bound<'_, PyAny>) -> PyResult<f64> {
        let robot = Some(self.robot.get());
        let (mut qa, mut qb) = (read_joints(&self.access, robot, a)?, read_joints(&self.access, robot, b)?);
        Ok(self.objective.motion_cost_heuristic(qa.values(), qb.values()).unwrap_or(0.0))
    }

    /// Admissible lower bound on the cost from `state` to "tip within `tolerance` of `goal`" (0 when RM is
    /// evaluated away from the tip).
    fn tip_cost_to_go(&self, state: &Bound<'_, PyAny>, goal: &Bound<'_, PyAny>, tolerance: f64) -> PyResult<f64> {
        if !self.at_tip {
            return Ok(0.0);
        }
        let goal = Vector3::from(vector3(goal, "goal")?);
        let mut q = read_joints(&self.access, Some(self.robot.get()), state)?;
        Ok(self.objective.tip_cost_to_go(q.values(), &goal, tolerance).unwrap_or(0.0))
    }

    /// RM (kg) at the state, from the objective's cache.
    fn reflected_mass(&self, state: &Bound<'_, PyAny>) -> PyResult<f64> {
        let mut q = read_joints(&self.access, Some(self.robot.get()), state)?;
        Ok(self.objective.state_terms(q.values()).map_err(to_py_err)?.rm)
    }

    /// `(offset, scale)` of the RM term `r = max(0, x − offset) / scale`, resolved.
    #[getter]
    fn normalization(&self) -> (f64, f64) {
        let n = self.objective.normalization();
        (n.offset, n.scale)
    }

    #[getter]
    fn beta(&self) -> f64 {
        self.objective.settings().beta
    }

    /// `(hits, misses)` of the per-state cache.
    #[getter]
    fn cache_statistics(&self) -> (u64, u64) {
        self.objective.cache_statistics()
    }

    /// Whether states are read through the C++ pointer (false: through `state[0:n]`, or no state seen yet).
    #[getter]
    fn direct_state_access(&self) -> bool {
        self.access.layout.load(Ordering::Relaxed) == LAYOUT_DIRECT
    }
}

/// The CLIK solver of the C++ `rmplan::ClikSolver` (the core's `ClikSampler`): tip targets solved from the known
/// configuration whose tip is nearest, with the nullspace RM descent when a direction is given.
#[pyclass(frozen, module = "rmplan._rmplan")]
pub struct ClikCore {
    sampler: ClikSampler,
    robot: Py<Robot>,
}

#[pymethods]
impl ClikCore {
    #[new]
    #[pyo3(signature = (robot, direction=None, maximize=false, step=0.5, max_travel=NullspaceSettings::DEFAULT_MAX_TRAVEL,
                        tolerance=1e-4, max_iterations=200, orientation=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        robot: Bound<'_, Robot>,
        direction: Option<&Bound<'_, PyAny>>,
        maximize: bool,
        step: f64,
        max_travel: f64,
        tolerance: f64,
        max_iterations: u32,
        orientation: Option<Vec<f64>>,
    ) -> PyResult<ClikCore> {
        let model = robot.get().model.clone();
        let nullspace_direction = match direction {
            Some(d) => Some(vector3(d, "direction").map_err(|_| to_py_err(rmplan::Error::BadDirection))?),
            None => None,
        };
        let config = ClikConfig {
            nullspace: nullspace_direction.is_some(),
            direction: nullspace_direction.unwrap_or([1.0, 0.0, 0.0]),
            maximize,
            step,
            max_travel,
            tolerance,
            max_iterations,
            has_orientation: orientation.is_some(),
            orientation: match &orientation {
                Some(r) => r.as_slice().try_into().map_err(|_| {
                    PyValueError::new_err("orientation must be a rotation matrix of 9 values (row by row)")
                })?,
                None => [0.0; 9],
            },
        };
        if max_iterations == 0 {
            return Err(PyValueError::new_err("max_iterations must be at least 1"));
        }
        let settings = clik_settings(&model, &config).map_err(to_py_err)?;
        Ok(ClikCore { sampler: ClikSampler::new(model, settings).map_err(to_py_err)?, robot: robot.unbind() })
    }

    /// Remember a configuration to solve from (the start, a known goal configuration).
    fn add_seed(&self, q: &Bound<'_, PyAny>) -> PyResult<()> {
        match self.robot.get().configurations(q)? {
            Configurations::One(q) => self.sampler.add_seed(q.as_slice()?).map_err(to_py_err),
            Configurations::Many(..) => Err(PyValueError::new_err("add_seed takes one configuration")),
        }
    }

    /// Steer the tip to `target` from `near` (None: the known configuration whose tip is nearest); the solution,
    /// or None when CLIK does not converge. `descend`: with the nullspace RM term (when the solver has one);
    /// `remember`: a solution joins the known configurations.
    #[pyo3(signature = (target, near=None, descend=true, remember=true))]
    fn solve<'py>(
        &self,
        py: Python<'py>,
        target: &Bound<'py, PyAny>,
        near: Option<&Bound<'py, PyAny>>,
        descend: bool,
        remember: bool,
    ) -> PyResult<Option<Bound<'py, PyArray1<f64>>>> {
        let target = Vector3::from(vector3(target, "target")?);
        let near = match near {
            Some(value) => match self.robot.get().configurations(value)? {
                Configurations::One(q) => Some(q.as_slice()?.to_vec()),
                Configurations::Many(..) => return Err(PyValueError::new_err("near must be one configuration")),
            },
            None => None,
        };
        let mut q = vec![0.0; self.robot.get().model.dof()];
        let solved = py.detach(|| self.sampler.sample(&target, near.as_deref(), &mut q, remember, descend));
        Ok(solved.then(|| PyArray1::from_vec(py, q)))
    }

    /// `(attempts, successes)` so far.
    #[getter]
    fn statistics(&self) -> (u64, u64) {
        self.sampler.statistics()
    }
}

/// What `ClikSamplerCore` changes per sample.
struct SamplerProgress {
    rng: ChaCha8Rng,
    drawn: u64,
    fallbacks: u64,
}

/// The sampling of the C++ `rmplan::ClikStateSampler`, for `rmplan.ompl.ClikStateSampler`: tip targets drawn
/// uniformly in a box, solved by CLIK; the same early schedule of nullspace descent; a uniform joint sample after
/// `attempts` failed solves.
#[pyclass(frozen, module = "rmplan._rmplan")]
struct ClikSamplerCore {
    clik: Py<ClikCore>,
    access: StateAccess,
    lower: Vec<f64>,
    upper: Vec<f64>,
    box_min: [f64; 3],
    box_max: [f64; 3],
    attempts: u32,
    /// Called with the state of each CLIK solution; only those it accepts are remembered as starting points.
    memory_filter: Option<Py<PyAny>>,
    progress: Mutex<SamplerProgress>,
}

impl ClikSamplerCore {
    fn progress(&self) -> std::sync::MutexGuard<'_, SamplerProgress> {
        self.progress.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
    }

    fn clamp(&self, q: &mut [f64]) {
        for (k, v) in q.iter_mut().enumerate() {
            *v = v.clamp(self.lower[k], self.upper[k]);
        }
    }
}

#[pymethods]
impl ClikSamplerCore {
    #[new]
    #[pyo3(signature = (clik, space, lower, upper, box_min, box_max, attempts=10, seed=None, memory_filter=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        clik: Bound<'_, ClikCore>,
        space: &Bound<'_, PyAny>,
        lower: Vec<f64>,
        upper: Vec<f64>,
        box_min: &Bound<'_, PyAny>,
        box_max: &Bound<'_, PyAny>,
        attempts: u32,
        seed: Option<u64>,
        memory_filter: Option<Py<PyAny>>,
    ) -> PyResult<ClikSamplerCore> {
        let dof = clik.get().robot.get().model.dof();
        let access = StateAccess::new(space, dof)?;
        if lower.len() != dof
            || upper.len() != dof
            || lower.iter().zip(&upper).any(|(l, u)| l.partial_cmp(u).is_none_or(|o| o.is_gt()))
        {
            return Err(PyValueError::new_err(format!("bounds must be {dof} pairs with lower <= upper")));
        }
        if lower.iter().chain(&upper).any(|v| !v.is_finite()) {
            return Err(PyValueError::new_err("the state space bounds must be finite"));
        }
        let (box_min, box_max) = (vector3(box_min, "box_min")?, vector3(box_max, "box_max")?);
        if box_min.iter().zip(&box_max).any(|(a, b)| a > b) {
            return Err(PyValueError::new_err("the workspace box needs box_min <= box_max"));
        }
        if attempts == 0 {
            return Err(PyValueError::new_err("attempts must be at least 1"));
        }
        let rng = match seed {
            Some(seed) => ChaCha8Rng::seed_from_u64(seed),
            None => ChaCha8Rng::from_os_rng(),
        };
        Ok(ClikSamplerCore {
            clik: clik.unbind(),
            access,
            lower,
            upper,
            box_min,
            box_max,
            attempts,
            memory_filter,
            progress: Mutex::new(SamplerProgress { rng, drawn: 0, fallbacks: 0 }),
        })
    }

    /// Draw a state: CLIK to a random tip target in the box, or after `attempts` failures uniform joint values.
    fn sample_uniform(&self, py: Python<'_>, state: &Bound<'_, PyAny>) -> PyResult<()> {
        let clik = self.clik.get();
        let dof = self.lower.len();
        let mut q = vec![0.0; dof];
        for _ in 0..self.attempts {
            let (target, descend) = {
                let mut p = self.progress();
                let target: [f64; 3] = std::array::from_fn(|a| p.rng.random_range(self.box_min[a]..=self.box_max[a]));
                let descend = rmplan::clik::sample_descends(p.drawn);
                p.drawn += 1;
                (Vector3::from(target), descend)
            };
            let remember = self.memory_filter.is_none();
            if clik.sampler.sample(&target, None, &mut q, remember, descend) {
                self.clamp(&mut q);
                self.access.write(state, &q)?;
                if let Some(filter) = &self.memory_filter {
                    if filter.bind(py).call1((state,))?.is_truthy()? {
                        clik.sampler.add_seed(&q).map_err(to_py_err)?;
                    }
                }
                return Ok(());
            }
        }
        let mut p = self.progress();
        p.fallbacks += 1;
        for (k, v) in q.iter_mut().enumerate() {
            *v = p.rng.random_range(self.lower[k]..=self.upper[k]);
        }
        drop(p);
        self.access.write(state, &q)
    }

    /// Joint values uniformly within `distance` of `near`, within the bounds.
    fn sample_uniform_near(&self, state: &Bound<'_, PyAny>, near: &Bound<'_, PyAny>, distance: f64) -> PyResult<()> {
        let mut q = read_joints(&self.access, None, near)?;
        let q = q.values();
        let mut p = self.progress();
        for (k, v) in q.iter_mut().enumerate() {
            let (lo, hi) = ((*v - distance).max(self.lower[k]), (*v + distance).min(self.upper[k]));
            *v = if lo < hi { p.rng.random_range(lo..=hi) } else { lo };
        }
        drop(p);
        self.clamp(q);
        self.access.write(state, q)
    }

    /// Joint values normally distributed around `mean`, clamped to the bounds.
    fn sample_gaussian(&self, state: &Bound<'_, PyAny>, mean: &Bound<'_, PyAny>, std_dev: f64) -> PyResult<()> {
        let mut q = read_joints(&self.access, None, mean)?;
        let q = q.values();
        let normal = Normal::new(0.0, std_dev.abs()).map_err(|e| PyValueError::new_err(e.to_string()))?;
        let mut p = self.progress();
        for v in q.iter_mut() {
            *v += normal.sample(&mut p.rng);
        }
        drop(p);
        self.clamp(q);
        self.access.write(state, q)
    }

    /// Samples that fell back to uniform joint values.
    #[getter]
    fn fallbacks(&self) -> u64 {
        self.progress().fallbacks
    }

    /// Tip targets drawn so far.
    #[getter]
    fn drawn(&self) -> u64 {
        self.progress().drawn
    }
}

/// The memory of `rmplan.ompl.TipPositionGoal`: the core's `clik::GoalMemory`, which the C++
/// `rmplan::TipPositionGoal` uses too (restarts, nullspace schedule, distinctness, kept samples, statistics); the
/// random numbers stay Python's.
#[pyclass(frozen, module = "rmplan._rmplan")]
struct GoalMemoryCore {
    memory: Mutex<GoalMemory>,
}

#[pymethods]
impl GoalMemoryCore {
    #[new]
    fn new() -> GoalMemoryCore {
        GoalMemoryCore { memory: Mutex::new(GoalMemory::default()) }
    }

    #[classattr]
    const RESTART_SPREAD: f64 = GoalMemory::RESTART_SPREAD;
    #[classattr]
    const KEPT_SAMPLES: usize = GoalMemory::KEPT_SAMPLES;

    /// Where attempt `attempt` of `attempts` restarts CLIK: "nearest", "near_sample" or "uniform".
    fn restart(&self, attempt: u32, attempts: u32) -> &'static str {
        match self.lock().restart(attempt, attempts) {
            GoalRestart::Nearest => "nearest",
            GoalRestart::NearEarlierSample => "near_sample",
            GoalRestart::Uniform => "uniform",
        }
    }

    fn sample_count(&self) -> usize {
        self.lock().sample_count()
    }

    /// Earlier sample `index` moved by `offsets`, within `lower` and `upper`.
    fn perturbed(&self, index: usize, offsets: Vec<f64>, lower: Vec<f64>, upper: Vec<f64>) -> PyResult<Vec<f64>> {
        let mut out = vec![0.0; offsets.len()];
        self.lock().perturbed(index, &offsets, &lower, &upper, &mut out).map_err(to_py_err)?;
        Ok(out)
    }

    fn descends(&self) -> bool {
        self.lock().descends()
    }

    fn is_new(&self, q: Vec<f64>) -> bool {
        self.lock().is_new(&q)
    }

    /// The end of one goal sample: its state, or None where it failed.
    #[pyo3(signature = (found=None))]
    fn record(&self, found: Option<Vec<f64>>) {
        self.lock().record(found.as_deref());
    }

    /// `(drawn, failed)`.
    fn statistics(&self) -> (u64, u64) {
        let [drawn, failed] = self.lock().statistics();
        (drawn, failed)
    }
}

impl GoalMemoryCore {
    fn lock(&self) -> std::sync::MutexGuard<'_, GoalMemory> {
        self.memory.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
    }
}

/// The tip's distance to a goal position, for `rmplan.ompl.TipPositionGoal`, and state conversions for it; with
/// a goal orientation (`rmplan.ompl.TipPoseGoal`), max(position error, metres_per_radian × rotation angle).
#[pyclass(frozen, module = "rmplan._rmplan")]
struct TipDistanceCore {
    model: Arc<RobotModel>,
    access: StateAccess,
    goal: Vector3<f64>,
    orientation: Option<(nalgebra::Matrix3<f64>, f64)>,
    workspace: Mutex<Workspace>,
}

#[pymethods]
impl TipDistanceCore {
    #[new]
    #[pyo3(signature = (robot, space, goal, orientation=None, metres_per_radian=0.0))]
    fn new(
        robot: &Robot,
        space: &Bound<'_, PyAny>,
        goal: &Bound<'_, PyAny>,
        orientation: Option<Vec<f64>>,
        metres_per_radian: f64,
    ) -> PyResult<TipDistanceCore> {
        let model = robot.model.clone();
        let access = StateAccess::new(space, model.dof())?;
        let workspace = Mutex::new(Workspace::new(&model));
        let orientation = match orientation {
            Some(r) if r.len() == 9 && r.iter().all(|v| v.is_finite()) => {
                Some((nalgebra::Matrix3::from_row_slice(&r), metres_per_radian))
            }
            Some(_) => return Err(PyValueError::new_err("orientation must be 9 finite values (row by row)")),
            None => None,
        };
        Ok(TipDistanceCore {
            model,
            access,
            goal: Vector3::from(vector3(goal, "goal position")?),
            orientation,
            workspace,
        })
    }

    /// Distance (m) of the tip at `state` from the goal position (with an orientation: the pose distance).
    fn distance(&self, state: &Bound<'_, PyAny>) -> PyResult<f64> {
        let (position, angle) = self.errors(state)?;
        Ok(match &self.orientation {
            Some((_, scale)) => position.max(scale * angle),
            None => position,
        })
    }

    /// The position error (m) and the rotation angle to the goal orientation (rad; 0 without one).
    fn errors(&self, state: &Bound<'_, PyAny>) -> PyResult<(f64, f64)> {
        let mut q = read_joints(&self.access, None, state)?;
        let q = q.values();
        if q.iter().any(|v| !v.is_finite()) {
            return Ok((f64::INFINITY, f64::INFINITY));
        }
        let mut ws = self.workspace.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        forward_kinematics(&self.model, &mut ws, q);
        let position = (point_position(&ws, &self.model.tip_point()) - self.goal).norm();
        let angle = match &self.orientation {
            Some((goal, _)) => rmplan::spatial::rotation_angle(goal, &rmplan::kinematics::tip_pose(&self.model, &ws).0),
            None => 0.0,
        };
        Ok((position, angle))
    }

    /// The state's joint values as a `(dof,)` array.
    fn read<'py>(&self, py: Python<'py>, state: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let mut q = read_joints(&self.access, None, state)?;
        Ok(PyArray1::from_slice(py, q.values()))
    }

    /// Write `(dof,)` joint values into the state.
    fn write(&self, state: &Bound<'_, PyAny>, values: Vec<f64>) -> PyResult<()> {
        if values.len() != self.access.dof {
            return Err(PyValueError::new_err(format!("expected {} values, got {}", self.access.dof, values.len())));
        }
        self.access.write(state, &values)
    }
}

/// The planning scene of the core (FCL, in the C++ shim): obstacles from a scene file, the robot's collision
/// shapes, optionally self-collision. States are valid within the joint limits and free of contact.
#[pyclass(unsendable, module = "rmplan._rmplan")]
struct SceneCore {
    checker: CollisionChecker,
    robot: Py<Robot>,
    access: StateAccess,
}

#[pymethods]
impl SceneCore {
    #[new]
    #[pyo3(signature = (robot, space, scene=None, collision=None, self_collision=false))]
    fn new(
        robot: Bound<'_, Robot>,
        space: &Bound<'_, PyAny>,
        scene: Option<PathBuf>,
        collision: Option<PathBuf>,
        self_collision: bool,
    ) -> PyResult<SceneCore> {
        for (file, what) in [(&scene, "scene file"), (&collision, "collision file")] {
            if let Some(path) = file {
                require_file(path, what)?;
            }
        }
        let r = robot.get();
        let model = r.model.clone();
        let checker = CollisionChecker::new(
            &model,
            &r.urdf,
            scene.as_deref(),
            &ObstacleFilter::All,
            collision.as_deref(),
            self_collision.then(|| model.neutral_configuration()),
        )
        .map_err(to_py_err)?;
        let access = StateAccess::new(space, model.dof())?;
        Ok(SceneCore { checker, robot: robot.unbind(), access })
    }

    /// Whether the state (or `(dof,)` array) is within the joint limits and free of contact.
    fn is_valid(&self, state: &Bound<'_, PyAny>) -> PyResult<bool> {
        let mut q = read_joints(&self.access, Some(self.robot.get()), state)?;
        Ok(self.checker.is_valid(q.values()))
    }

    /// The name of the first obstacle the robot touches at the state (`"itself (...)"` for a self-contact), or None.
    fn contact(&self, state: &Bound<'_, PyAny>) -> PyResult<Option<String>> {
        let mut q = read_joints(&self.access, Some(self.robot.get()), state)?;
        self.checker.contact(q.values()).map_err(to_py_err)
    }

    /// Number of obstacles in the scene.
    #[getter]
    fn obstacle_count(&self) -> usize {
        self.checker.obstacle_count()
    }
}

// The sampler allocator (cpp/sampler_allocator.cpp).

#[repr(C)]
struct SamplerCallbacks {
    context: *mut c_void,
    make: unsafe extern "C" fn(*mut c_void, *mut *mut c_void, *mut c_char, c_ulong) -> *mut c_void,
    release: unsafe extern "C" fn(*mut c_void),
}

extern "C" {
    fn rmplan_set_state_sampler_allocator(
        libompl: *const c_char,
        space: *mut c_void,
        callbacks: SamplerCallbacks,
        error: *mut c_char,
        error_size: c_ulong,
    ) -> i32;
}

fn write_message(message: &str, buffer: *mut c_char, size: c_ulong) {
    if buffer.is_null() || size == 0 {
        return;
    }
    let bytes = message.as_bytes();
    let n = bytes.len().min(size as usize - 1);
    // SAFETY: the C++ caller passes a buffer of `size` bytes.
    unsafe {
        std::ptr::copy_nonoverlapping(bytes.as_ptr(), buffer.cast::<u8>(), n);
        *buffer.add(n) = 0;
    }
}

/// OMPL asks for a sampler: call the Python allocator with the space, and hand OMPL the C++ sampler behind the
/// Python one, with a strong reference that keeps it alive.
unsafe extern "C" fn make_sampler(
    context: *mut c_void,
    owner: *mut *mut c_void,
    error: *mut c_char,
    error_size: c_ulong,
) -> *mut c_void {
    let made = std::panic::catch_unwind(|| {
        Python::attach(|py| -> PyResult<*mut c_void> {
            // SAFETY: the context is the (allocator, weakref to the space) tuple made by the installer.
            let context = unsafe { Bound::from_borrowed_ptr(py, context.cast::<ffi::PyObject>()) };
            let (allocator, space) = context.extract::<(Bound<'_, PyAny>, Bound<'_, PyAny>)>()?;
            let sampler = allocator.call1((space.call0()?,))?;
            if !sampler.is_instance(&ompl_base(py)?.getattr("StateSampler")?)? {
                return Err(PyTypeError::new_err(format!(
                    "the allocator must return an ompl.base.StateSampler, got {}",
                    type_name(&sampler)
                )));
            }
            // SAFETY: a live nanobind StateSampler instance.
            let object = unsafe { nanobind_object(sampler.as_ptr()) };
            if object.is_null() {
                return Err(PyRuntimeError::new_err("the sampler is not initialised (call StateSampler.__init__)"));
            }
            // SAFETY: `owner` points to the C++ caller's slot.
            unsafe { *owner = sampler.into_ptr().cast() };
            Ok(object)
        })
    });
    match made {
        Ok(Ok(object)) => object,
        Ok(Err(e)) => {
            let message = Python::attach(|py| e.value(py).to_string());
            write_message(&message, error, error_size);
            std::ptr::null_mut()
        }
        Err(_) => {
            write_message("internal error (panic) in rmplan", error, error_size);
            std::ptr::null_mut()
        }
    }
}

/// Drop a strong reference held by OMPL; after the interpreter has gone there is nothing left to drop.
unsafe extern "C" fn release_object(object: *mut c_void) {
    if object.is_null() || ffi::Py_IsInitialized() == 0 {
        return;
    }
    let gil = ffi::PyGILState_Ensure();
    ffi::Py_DecRef(object.cast());
    ffi::PyGILState_Release(gil);
}

/// Make `allocator(space)` the state sampler allocator of `space` (a PyPI ompl `StateSpace`), as OMPL's
/// `StateSpace::setStateSamplerAllocator` does; `libompl` is the path of PyPI ompl's `libompl.so`.
#[pyfunction]
fn set_state_sampler_allocator(
    py: Python<'_>,
    space: &Bound<'_, PyAny>,
    allocator: &Bound<'_, PyAny>,
    libompl: &str,
) -> PyResult<()> {
    if !space.is_instance(&ompl_base(py)?.getattr("StateSpace")?)? {
        return Err(PyTypeError::new_err(format!("expected an ompl.base.StateSpace, got {}", type_name(space))));
    }
    if !allocator.is_callable() {
        return Err(PyTypeError::new_err("the allocator must be callable: allocator(space) -> StateSampler"));
    }
    // SAFETY: a live nanobind StateSpace instance.
    let object = unsafe { nanobind_object(space.as_ptr()) };
    if object.is_null() {
        return Err(PyRuntimeError::new_err("the state space is not initialised"));
    }
    // A weak reference: the allocator lives in the space, and a strong one would keep the space alive forever.
    let weak_space = PyModule::import(py, "weakref")?.getattr("ref")?.call1((space,))?;
    let context = PyTuple::new(py, [allocator.clone(), weak_space])?;
    let callbacks =
        SamplerCallbacks { context: context.into_ptr().cast(), make: make_sampler, release: release_object };
    let path = std::ffi::CString::new(libompl).map_err(|_| PyValueError::new_err("bad library path"))?;
    let mut error = [0 as c_char; 512];
    // SAFETY: the callbacks match the C++ declarations; the C++ side takes over the context reference.
    let status = unsafe {
        rmplan_set_state_sampler_allocator(path.as_ptr(), object, callbacks, error.as_mut_ptr(), error.len() as c_ulong)
    };
    if status != 0 {
        // SAFETY: the C++ side wrote a NUL-terminated message.
        let message = unsafe { std::ffi::CStr::from_ptr(error.as_ptr()) }.to_string_lossy().into_owned();
        return Err(PyRuntimeError::new_err(message));
    }
    Ok(())
}

/// `(lower, upper)` bounds of the joint state space: the joint limits, continuous joints within [−π, π].
#[pyfunction]
fn joint_space_bounds(robot: &Robot) -> (Vec<f64>, Vec<f64>) {
    let bound = |v: f64| v.clamp(-std::f64::consts::PI, std::f64::consts::PI);
    let joints = robot.model.joints();
    (
        joints.iter().map(|j| if j.lower.is_finite() { j.lower } else { bound(j.lower) }).collect(),
        joints.iter().map(|j| if j.upper.is_finite() { j.upper } else { bound(j.upper) }).collect(),
    )
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<ObjectiveCore>()?;
    m.add_class::<ClikCore>()?;
    m.add_class::<ClikSamplerCore>()?;
    m.add_class::<TipDistanceCore>()?;
    m.add_class::<GoalMemoryCore>()?;
    m.add_class::<SceneCore>()?;
    m.add_function(wrap_pyfunction!(set_state_sampler_allocator, m)?)?;
    m.add_function(wrap_pyfunction!(joint_space_bounds, m)?)?;
    Ok(())
}
