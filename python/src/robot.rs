//! `rmplan.Robot`: the core's chain model with numpy in and out. One configuration is a `(dof,)` array; `(N, dof)`
//! arrays go through the core's rayon batch with the GIL released.

use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use nalgebra::{Matrix3, Vector3};
use numpy::ndarray::{Array1, Array2, Array3};
use numpy::{PyArray1, PyArray2, PyArray3, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyTuple;

use rmplan::batch::{reflected_mass_batch, reflected_mass_gradient_batch, tip_pose_batch, worst_case_batch};
use rmplan::kinematics::{forward_kinematics, tip_pose};
use rmplan::{
    reflected_mass, reflected_mass_gradient, unit_direction, worst_case, BodyPoint, ChainSpec, RmOptions, RobotModel,
    Workspace, DEFAULT_RM_CAP_KG,
};

use crate::{float_array, require_file, to_py_err, vector3};

/// A serial chain loaded from a URDF.
#[pyclass(frozen, module = "rmplan")]
pub struct Robot {
    pub(crate) model: Arc<RobotModel>,
    pub(crate) urdf: PathBuf,
    pub(crate) base: Option<String>,
    pub(crate) tip: Option<String>,
    workspace: Mutex<Workspace>,
}

/// Joint values as given: one configuration or a batch of rows.
pub(crate) enum Configurations<'py> {
    One(PyReadonlyArrayDyn<'py, f64>),
    Many(PyReadonlyArrayDyn<'py, f64>, usize),
}

impl Robot {
    pub(crate) fn new(model: RobotModel, urdf: PathBuf, base: Option<String>, tip: Option<String>) -> Robot {
        let workspace = Mutex::new(Workspace::new(&model));
        Robot { model: Arc::new(model), urdf, base, tip, workspace }
    }

    fn with_workspace<T>(&self, f: impl FnOnce(&mut Workspace) -> T) -> T {
        f(&mut self.workspace.lock().unwrap_or_else(|poisoned| poisoned.into_inner()))
    }

    /// `q` as `(dof,)` or `(N, dof)` finite values; anything else is a `ValueError` that says what was expected.
    pub(crate) fn configurations<'py>(&self, q: &Bound<'py, PyAny>) -> PyResult<Configurations<'py>> {
        let n = self.model.dof();
        let array = float_array(q, "q")?;
        let shape = array.shape().to_vec();
        let result = match shape.as_slice() {
            [len] if *len == n => Configurations::One(array),
            [rows, len] if *len == n => Configurations::Many(array, *rows),
            _ => {
                return Err(PyValueError::new_err(format!(
                    "q must have shape ({n},) or (N, {n}) for the {n} joints of this robot, got {shape:?}"
                )))
            }
        };
        let values = match &result {
            Configurations::One(a) | Configurations::Many(a, _) => a.as_slice()?,
        };
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            let at = if shape.len() == 2 { format!("row {}, joint {}", i / n, i % n) } else { format!("joint {i}") };
            return Err(PyValueError::new_err(format!("q is not finite at {at}")));
        }
        Ok(result)
    }

    /// The evaluation point: the tip origin, `point` in the tip link's frame, or `point` (default origin) in the
    /// frame of `link`.
    pub(crate) fn body_point(&self, link: Option<&str>, point: Option<&Bound<'_, PyAny>>) -> PyResult<BodyPoint> {
        let offset = match point {
            Some(p) => Vector3::from(vector3(p, "point")?),
            None => Vector3::zeros(),
        };
        match link {
            Some(link) => self.model.link_point(link, offset).map_err(to_py_err),
            None => {
                let mut tip = self.model.tip_point();
                tip.local += self.model.tip_offset().0 * offset;
                Ok(tip)
            }
        }
    }
}

fn rm_options(cap: f64) -> PyResult<RmOptions> {
    RmOptions::with_cap(cap).map_err(to_py_err)
}

fn direction(u: &Bound<'_, PyAny>) -> PyResult<Vector3<f64>> {
    unit_direction(vector3(u, "direction u").map_err(|_| to_py_err(rmplan::Error::BadDirection))?).map_err(to_py_err)
}

fn matrix_rows(m: &Matrix3<f64>) -> [[f64; 3]; 3] {
    std::array::from_fn(|i| std::array::from_fn(|j| m[(i, j)]))
}

#[pymethods]
impl Robot {
    /// Load the chain from `base` (default: the URDF root) to `tip` (default: `tool0`, else the single deepest link)
    /// of the URDF file at `path`.
    #[staticmethod]
    #[pyo3(signature = (path, base=None, tip=None))]
    fn from_urdf(path: PathBuf, base: Option<String>, tip: Option<String>) -> PyResult<Robot> {
        require_file(&path, "URDF file")?;
        let model =
            RobotModel::from_urdf_file(&path, &ChainSpec::new(base.as_deref(), tip.as_deref())).map_err(to_py_err)?;
        Ok(Robot::new(model, path, base, tip))
    }

    /// Names of the movable joints, base to tip.
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.model.joint_names()
    }

    /// Number of movable joints.
    #[getter]
    fn dof(&self) -> usize {
        self.model.dof()
    }

    /// `(lower, upper)` position limits (rad or m), each of shape `(dof,)`; ±inf for continuous joints.
    #[getter]
    fn limits<'py>(&self, py: Python<'py>) -> (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>) {
        let joints = self.model.joints();
        (
            PyArray1::from_iter(py, joints.iter().map(|j| j.lower)),
            PyArray1::from_iter(py, joints.iter().map(|j| j.upper)),
        )
    }

    /// Velocity limits from the URDF (rad/s or m/s; 0 where the URDF gives none), shape `(dof,)`.
    #[getter]
    fn velocity_limits<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_iter(py, self.model.joints().iter().map(|j| j.max_velocity))
    }

    /// The robot's name in the URDF.
    #[getter]
    fn name(&self) -> &str {
        self.model.name()
    }

    #[getter]
    fn base_link(&self) -> &str {
        self.model.base_link()
    }

    #[getter]
    fn tip_link(&self) -> &str {
        self.model.tip_link()
    }

    /// The URDF file the robot was loaded from.
    #[getter]
    fn urdf(&self) -> PathBuf {
        self.urdf.clone()
    }

    /// Total mass moved by the joints (kg).
    #[getter]
    fn moving_mass(&self) -> f64 {
        self.model.moving_mass()
    }

    /// Reflected mass (kg) along direction `u` at `q` (`(dof,)` → float, `(N, dof)` → `(N,)`); with `grad`, also
    /// ∂m/∂q (`(dof,)` or `(N, dof)`). `link` and `point` move the evaluation point off the tip (`point` in the
    /// frame of `link`, or of the tip link when `link` is None). Near singularities the value saturates
    /// smoothly at `cap` (at most 2·cap).
    #[pyo3(signature = (q, u, grad=false, link=None, point=None, cap=DEFAULT_RM_CAP_KG))]
    #[allow(clippy::too_many_arguments)]
    fn reflected_mass<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        u: &Bound<'py, PyAny>,
        grad: bool,
        link: Option<&str>,
        point: Option<&Bound<'py, PyAny>>,
        cap: f64,
    ) -> PyResult<Bound<'py, PyAny>> {
        let u = direction(u)?;
        let at = self.body_point(link, point)?;
        let options = rm_options(cap)?;
        let model = &*self.model;
        match self.configurations(q)? {
            Configurations::One(array) => {
                let q = array.as_slice()?;
                if grad {
                    let mut gradient = vec![0.0; model.dof()];
                    let rm = self
                        .with_workspace(|ws| reflected_mass_gradient(model, ws, q, &u, &at, &options, &mut gradient))
                        .map_err(to_py_err)?;
                    Ok(PyTuple::new(
                        py,
                        [rm.value.into_pyobject(py)?.into_any(), PyArray1::from_vec(py, gradient).into_any()],
                    )?
                    .into_any())
                } else {
                    let rm =
                        self.with_workspace(|ws| reflected_mass(model, ws, q, &u, &at, &options)).map_err(to_py_err)?;
                    Ok(rm.value.into_pyobject(py)?.into_any())
                }
            }
            Configurations::Many(array, rows) => {
                let qs = array.as_slice()?;
                if grad {
                    let mut gradients = vec![0.0; qs.len()];
                    let values = py
                        .detach(|| reflected_mass_gradient_batch(model, qs, &u, &at, &options, &mut gradients))
                        .map_err(to_py_err)?;
                    let values = PyArray1::from_iter(py, values.iter().map(|rm| rm.value));
                    let gradients = Array2::from_shape_vec((rows, model.dof()), gradients).expect("rows × dof");
                    Ok(PyTuple::new(py, [values.into_any(), PyArray2::from_owned_array(py, gradients).into_any()])?
                        .into_any())
                } else {
                    let values = py.detach(|| reflected_mass_batch(model, qs, &u, &at, &options)).map_err(to_py_err)?;
                    Ok(PyArray1::from_iter(py, values.iter().map(|rm| rm.value)).into_any())
                }
            }
        }
    }

    /// The largest RM over all directions and its unit direction: `(rm, direction)` for `(dof,)`, `(rm (N,),
    /// directions (N, 3))` for `(N, dof)`. The direction's sign is fixed so its largest component is positive.
    #[pyo3(signature = (q, link=None, point=None, cap=DEFAULT_RM_CAP_KG))]
    fn worst_case<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        link: Option<&str>,
        point: Option<&Bound<'py, PyAny>>,
        cap: f64,
    ) -> PyResult<Bound<'py, PyTuple>> {
        let at = self.body_point(link, point)?;
        let options = rm_options(cap)?;
        let model = &*self.model;
        match self.configurations(q)? {
            Configurations::One(array) => {
                let q = array.as_slice()?;
                let w = self.with_workspace(|ws| worst_case(model, ws, q, &at, &options)).map_err(to_py_err)?;
                let d = w.direction;
                PyTuple::new(
                    py,
                    [w.rm.value.into_pyobject(py)?.into_any(), PyArray1::from_vec(py, vec![d.x, d.y, d.z]).into_any()],
                )
            }
            Configurations::Many(array, rows) => {
                let qs = array.as_slice()?;
                let all = py.detach(|| worst_case_batch(model, qs, &at, &options)).map_err(to_py_err)?;
                let values = PyArray1::from_iter(py, all.iter().map(|w| w.rm.value));
                let directions = Array2::from_shape_fn((rows, 3), |(i, k)| all[i].direction[k]);
                PyTuple::new(py, [values.into_any(), PyArray2::from_owned_array(py, directions).into_any()])
            }
        }
    }

    /// The tip link frame in the world: `(position (3,), rotation (3, 3))` for `(dof,)`, `(positions (N, 3),
    /// rotations (N, 3, 3))` for `(N, dof)`.
    fn forward_kinematics<'py>(&self, py: Python<'py>, q: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyTuple>> {
        let model = &*self.model;
        match self.configurations(q)? {
            Configurations::One(array) => {
                let q = array.as_slice()?;
                let (r, p) = self.with_workspace(|ws| {
                    forward_kinematics(model, ws, q);
                    tip_pose(model, ws)
                });
                let rotation = Array2::from_shape_fn((3, 3), |(i, j)| matrix_rows(&r)[i][j]);
                PyTuple::new(
                    py,
                    [
                        PyArray1::from_owned_array(py, Array1::from(vec![p.x, p.y, p.z])).into_any(),
                        PyArray2::from_owned_array(py, rotation).into_any(),
                    ],
                )
            }
            Configurations::Many(array, rows) => {
                let qs = array.as_slice()?;
                let poses = py.detach(|| tip_pose_batch(model, qs)).map_err(to_py_err)?;
                let positions = Array2::from_shape_fn((rows, 3), |(i, k)| poses[i].1[k]);
                let rotations = Array3::from_shape_fn((rows, 3, 3), |(i, a, b)| poses[i].0[(a, b)]);
                PyTuple::new(
                    py,
                    [
                        PyArray2::from_owned_array(py, positions).into_any(),
                        PyArray3::from_owned_array(py, rotations).into_any(),
                    ],
                )
            }
        }
    }

    fn __repr__(&self) -> String {
        format!(
            "Robot('{}', {} joints, {} -> {}, from {})",
            self.model.name(),
            self.model.dof(),
            self.model.base_link(),
            self.model.tip_link(),
            self.urdf.display()
        )
    }
}
