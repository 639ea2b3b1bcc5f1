//! `rmplan.plan`: the command line's `rmplan plan`, with keyword arguments for its flags. The result is the
//! command line's JSON (the same serialisation of the core's `Plan`), with its number arrays as numpy arrays.

use std::path::PathBuf;
use std::sync::mpsc;
use std::time::Duration;

use nalgebra::Vector3;
use numpy::ndarray::Array2;
use numpy::{PyArray1, PyArray2};
use pyo3::exceptions::{PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString};

use rmplan::planning::task::{parse_orientation, parse_point};
use rmplan::planning::{GoalKind, PlanOptions, PlanSpec, Planner, Start};
use rmplan::trajectory::JointTrajectory;
use rmplan::unit_direction;

use crate::robot::{Configurations, Robot};
use crate::{require_file, to_py_err, vector3};

/// How often a waiting `plan` looks for Ctrl-C (and other signals).
const SIGNAL_POLL: Duration = Duration::from_millis(50);

/// A tip position: a 3-vector, or a string the command line accepts (an ISO 9283 cube point `C1`..`C14`, or
/// `"X,Y,Z"`).
fn point(value: &Bound<'_, PyAny>, what: &str) -> PyResult<Vector3<f64>> {
    if let Ok(text) = value.cast::<PyString>() {
        return parse_point(text.to_str()?).map_err(to_py_err);
    }
    Ok(Vector3::from(vector3(value, what)?))
}

fn start(robot: &Robot, value: &Bound<'_, PyAny>) -> PyResult<Start> {
    if value.is_instance_of::<PyString>() {
        return Ok(Start::TipPosition(point(value, "start")?));
    }
    match robot.configurations(value)? {
        Configurations::One(q) => Ok(Start::Configuration(q.as_slice()?.to_vec())),
        Configurations::Many(..) => Err(PyValueError::new_err(
            "start must be one configuration of shape (dof,), or a tip position given as a string",
        )),
    }
}

/// A keyword argument's value as JSON, for the options type: None, booleans, numbers, strings, paths
/// (`os.PathLike`), and sequences or numpy arrays of those.
fn to_json(value: &Bound<'_, PyAny>, key: &str) -> PyResult<serde_json::Value> {
    use serde_json::Value;
    if value.is_none() {
        return Ok(Value::Null);
    }
    if let Ok(b) = value.cast::<PyBool>() {
        return Ok(Value::Bool(b.is_true()));
    }
    if let Ok(i) = value.cast::<PyInt>() {
        return match i.extract::<i64>() {
            Ok(v) => Ok(Value::from(v)),
            Err(_) => Ok(Value::from(
                i.extract::<u64>().map_err(|_| PyValueError::new_err(format!("{key}: number out of range")))?,
            )),
        };
    }
    if let Ok(f) = value.cast::<PyFloat>() {
        // JSON has no infinity: ±inf becomes the largest finite number, which every option reads as such (a time
        // from `PlanConfig::UNLIMITED_TIME` on is no time limit, as `--time inf` on the command line).
        let v = match f.value() {
            v if v == f64::INFINITY => f64::MAX,
            v if v == f64::NEG_INFINITY => f64::MIN,
            v => v,
        };
        return serde_json::Number::from_f64(v)
            .map(Value::Number)
            .ok_or_else(|| PyValueError::new_err(format!("{key} must be a number, got nan")));
    }
    if let Ok(text) = value.cast::<PyString>() {
        return Ok(Value::String(text.to_str()?.to_string()));
    }
    if value.hasattr("__fspath__")? {
        let path: PathBuf = value.extract()?;
        return Ok(Value::String(path.display().to_string()));
    }
    if value.hasattr("tolist")? {
        return to_json(&value.call_method0("tolist")?, key);
    }
    if let Ok(items) = value.try_iter() {
        return items.map(|item| to_json(&item?, key)).collect::<PyResult<Vec<_>>>().map(Value::Array);
    }
    Err(PyTypeError::new_err(format!("{key}: unsupported value of type {}", value.get_type().name()?)))
}

/// The options of `rmplan plan` from the keyword arguments (their names are the options' keys); an unknown key is
/// a `TypeError`, as for any function.
fn options(planner: &str, kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<PlanOptions> {
    let mut map = serde_json::Map::new();
    map.insert("planner".into(), serde_json::Value::String(planner.to_string()));
    if let Some(kwargs) = kwargs {
        for (key, value) in kwargs.iter() {
            let key: String = key.extract()?;
            if let Some(path) = PATH_OPTIONS.iter().find(|(k, _)| *k == key) {
                if !value.is_none() {
                    require_file(&value.extract::<PathBuf>()?, path.1)?;
                }
            }
            let json = to_json(&value, &key)?;
            map.insert(key, json);
        }
    }
    PlanOptions::from_keywords(map).map_err(|e| match e {
        rmplan::Error::UnknownOption(key) => {
            PyTypeError::new_err(format!("plan() got an unexpected keyword argument '{key}'"))
        }
        other => to_py_err(other),
    })
}

/// The options that name files, checked here so that a missing one is `FileNotFoundError` naming it.
const PATH_OPTIONS: [(&str, &str); 3] =
    [("scene", "scene file"), ("collision", "collision file"), ("model", "diffusion model")];

/// A seed path: a trajectory file, a dict with `joint_names` and `positions` (a previous plan), or an `(M, dof)`
/// array of the robot's joints.
fn seed_path(robot: &Robot, value: &Bound<'_, PyAny>) -> PyResult<JointTrajectory> {
    if let Ok(path) = value.extract::<PathBuf>() {
        require_file(&path, "seed path")?;
        return JointTrajectory::read(&path).map_err(to_py_err);
    }
    if let Ok(dict) = value.cast::<PyDict>() {
        let item = |key: &str| {
            dict.get_item(key)?.ok_or_else(|| PyValueError::new_err(format!("a seed path dict needs '{key}'")))
        };
        let joint_names: Vec<String> = item("joint_names")?.extract()?;
        return Ok(JointTrajectory { joint_names, positions: rows(robot, &item("positions")?)? });
    }
    Ok(JointTrajectory { joint_names: robot.model.joint_names(), positions: rows(robot, value)? })
}

fn rows(robot: &Robot, value: &Bound<'_, PyAny>) -> PyResult<Vec<Vec<f64>>> {
    match robot.configurations(value)? {
        Configurations::Many(array, _) => {
            Ok(array.as_slice()?.chunks(robot.model.dof()).map(<[f64]>::to_vec).collect())
        }
        Configurations::One(_) => Err(PyValueError::new_err("a seed path must have shape (M, dof)")),
    }
}

/// The JSON value as Python: number arrays become numpy arrays (rectangular nested ones 2-D), null None.
fn to_python<'py>(py: Python<'py>, value: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    use serde_json::Value;
    let numbers = |items: &[Value]| items.iter().map(Value::as_f64).collect::<Option<Vec<f64>>>();
    Ok(match value {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => b.into_pyobject(py)?.to_owned().into_any(),
        Value::Number(n) => match (n.as_u64(), n.as_i64()) {
            (Some(u), _) => u.into_pyobject(py)?.into_any(),
            (None, Some(i)) => i.into_pyobject(py)?.into_any(),
            _ => n.as_f64().unwrap_or(f64::NAN).into_pyobject(py)?.into_any(),
        },
        Value::String(s) => s.into_pyobject(py)?.into_any(),
        Value::Array(items) => {
            if let Some(v) = numbers(items).filter(|v| !v.is_empty() || items.is_empty()) {
                return Ok(PyArray1::from_vec(py, v).into_any());
            }
            let matrix: Option<Vec<Vec<f64>>> =
                items.iter().map(|row| row.as_array().and_then(|r| numbers(r).filter(|v| !v.is_empty()))).collect();
            if let Some(matrix) = matrix.filter(|m| m.iter().all(|row| row.len() == m[0].len())) {
                let (r, c) = (matrix.len(), matrix[0].len());
                let flat: Vec<f64> = matrix.into_iter().flatten().collect();
                return Ok(
                    PyArray2::from_owned_array(py, Array2::from_shape_vec((r, c), flat).expect("r × c")).into_any()
                );
            }
            let list = PyList::empty(py);
            for item in items {
                list.append(to_python(py, item)?)?;
            }
            list.into_any()
        }
        Value::Object(map) => {
            let dict = PyDict::new(py);
            for (key, item) in map {
                dict.set_item(key, to_python(py, item)?)?;
            }
            dict.into_any()
        }
    })
}

/// The goal besides its position: `goal_q` (a configuration), or `goal_orientation` ("start", roll-pitch-yaw (3)
/// or a quaternion x, y, z, w (4)) with `orientation_tolerance` (rad).
fn goal_kind(
    robot: &Robot,
    goal_q: Option<&Bound<'_, PyAny>>,
    goal_orientation: Option<&Bound<'_, PyAny>>,
    orientation_tolerance: Option<f64>,
) -> PyResult<GoalKind> {
    if orientation_tolerance.is_some() && goal_orientation.is_none() {
        return Err(PyValueError::new_err("orientation_tolerance needs goal_orientation"));
    }
    match (goal_q, goal_orientation) {
        (Some(_), Some(_)) => {
            Err(PyValueError::new_err("give goal_q or goal_orientation, not both (a joint goal fixes the orientation)"))
        }
        (Some(q), None) => match robot.configurations(q)? {
            Configurations::One(q) => Ok(GoalKind::Joints(q.as_slice()?.to_vec())),
            Configurations::Many(..) => Err(PyValueError::new_err("goal_q must be one configuration of shape (dof,)")),
        },
        (None, Some(o)) => {
            let text = match o.extract::<String>() {
                Ok(text) => text,
                Err(_) => o
                    .extract::<Vec<f64>>()
                    .map_err(|_| PyValueError::new_err("goal_orientation takes 'start' or 3 or 4 numbers"))?
                    .iter()
                    .map(f64::to_string)
                    .collect::<Vec<_>>()
                    .join(","),
            };
            Ok(GoalKind::Pose {
                orientation: parse_orientation(&text).map_err(to_py_err)?,
                tolerance: orientation_tolerance.unwrap_or(GoalKind::DEFAULT_ORIENTATION_TOLERANCE),
            })
        }
        (None, None) => Ok(GoalKind::Position),
    }
}

/// Plan a motion of `robot` from `start` to the tip position `goal_position`, lowering (or with `maximize`,
/// raising) the reflected mass along `direction`. `goal_q` makes the goal a configuration (then `goal_position` may
/// be None), `goal_orientation` a pose. The keyword arguments are the options of `rmplan plan` (their names with
/// underscores; `line_seed=False` for `--no-line-seed`), mapped through the core's one options type, and
/// `seed_paths` (files, previous plans or arrays); the result is its JSON as a dict. Planning runs on a worker
/// thread with the GIL released; Ctrl-C raises `KeyboardInterrupt` at once (the worker then finishes its budget in
/// the background and its result is dropped).
#[pyfunction]
#[pyo3(signature = (robot, start, goal_position, direction, planner="rrtstar-rm", *, seed_paths=None,
                     goal_q=None, goal_orientation=None, orientation_tolerance=None, **kwargs))]
#[allow(clippy::too_many_arguments)]
pub fn plan<'py>(
    py: Python<'py>,
    robot: &Robot,
    start: &Bound<'py, PyAny>,
    goal_position: &Bound<'py, PyAny>,
    direction: &Bound<'py, PyAny>,
    planner: &str,
    seed_paths: Option<Vec<Bound<'py, PyAny>>>,
    goal_q: Option<Bound<'py, PyAny>>,
    goal_orientation: Option<Bound<'py, PyAny>>,
    orientation_tolerance: Option<f64>,
    kwargs: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyAny>> {
    let direction =
        unit_direction(vector3(direction, "direction").map_err(|_| to_py_err(rmplan::Error::BadDirection))?)
            .map_err(to_py_err)?;
    let goal_kind = goal_kind(robot, goal_q.as_ref(), goal_orientation.as_ref(), orientation_tolerance)?;
    let goal = match (&goal_kind, goal_position.is_none()) {
        // A joint goal's position is its forward kinematics.
        (GoalKind::Joints(_), true) => Vector3::zeros(),
        (GoalKind::Joints(_), false) => {
            return Err(PyValueError::new_err(
                "goal_q fixes the goal position (its forward kinematics): give goal_position=None",
            ))
        }
        _ => point(goal_position, "goal_position")?,
    };
    let mut spec = PlanSpec::new(robot.urdf.clone(), self::start(robot, start)?, goal, direction);
    spec.goal_kind = goal_kind;
    spec.base = robot.base.clone();
    spec.tip = robot.tip.clone();
    spec.options = options(planner, kwargs)?;
    for value in seed_paths.unwrap_or_default() {
        spec.seed_paths.push(seed_path(robot, &value)?);
    }

    let (sender, receiver) = mpsc::channel();
    std::thread::Builder::new()
        .name("rmplan-plan".into())
        .spawn(move || {
            // The receiver is gone after an interrupt: the result is dropped.
            let _ = sender.send(rmplan::planning::plan(&spec));
        })
        .map_err(|e| PyRuntimeError::new_err(format!("cannot start the planning thread: {e}")))?;
    let mut receiver = receiver;
    let result = loop {
        // The receiver moves into the GIL-free wait and back: it is Send, not Sync.
        let (received, returned) = py.detach(move || (receiver.recv_timeout(SIGNAL_POLL), receiver));
        receiver = returned;
        match received {
            Ok(result) => break result,
            Err(mpsc::RecvTimeoutError::Timeout) => py.check_signals()?,
            Err(mpsc::RecvTimeoutError::Disconnected) => {
                return Err(PyRuntimeError::new_err("internal error (panic) in the rmplan planner"))
            }
        }
    };
    let plan = result.map_err(to_py_err)?;
    let json = serde_json::to_value(&plan).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    to_python(py, &json)
}

/// The planners the core knows, in the command line's spelling.
#[pyfunction]
pub fn planner_names() -> Vec<&'static str> {
    Planner::ALL.iter().map(|p| p.name()).collect()
}
