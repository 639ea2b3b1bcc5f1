//! `rmplan.plan`: the command line's `rmplan plan`, with keyword arguments for its flags. The result is the
//! command line's JSON (the same serialisation of the core's `Plan`), with its number arrays as numpy arrays.

use std::path::PathBuf;
use std::sync::mpsc;
use std::time::Duration;

use nalgebra::Vector3;
use numpy::ndarray::Array2;
use numpy::{PyArray1, PyArray2};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString};

use rmplan::planning::objective::{RmNormalization, RmSense};
use rmplan::planning::plan::{PlanSpec, Planner, Sampler, Start};
use rmplan::planning::task::parse_point;
use rmplan::trajectory::JointTrajectory;
use rmplan::unit_direction;

use crate::robot::{Configurations, Robot};
use crate::{float_array, require_file, to_py_err, vector3};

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

fn normalization(value: &Bound<'_, PyAny>) -> PyResult<Option<RmNormalization>> {
    if let Ok(text) = value.cast::<PyString>() {
        return match text.to_str()? {
            "auto" => Ok(None),
            "paper" => Ok(Some(RmNormalization::PAPER)),
            other => Err(PyValueError::new_err(format!(
                "rm_normalization takes 'auto', 'paper' or (offset, scale), got '{other}'"
            ))),
        };
    }
    let pair = float_array(value, "rm_normalization")?;
    match pair.as_slice()? {
        [offset, scale] => Ok(Some(RmNormalization { offset: *offset, scale: *scale })),
        _ => Err(PyValueError::new_err("rm_normalization takes 'auto', 'paper' or (offset, scale)")),
    }
}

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

/// Plan a motion of `robot` from `start` to the tip position `goal_position`, lowering (or with `maximize`,
/// raising) the reflected mass along `direction`. The keyword arguments are the flags of `rmplan plan`; the
/// result is its JSON as a dict. Planning runs on a worker thread with the GIL released; Ctrl-C raises
/// `KeyboardInterrupt` at once (the worker then finishes its budget in the background and its result is dropped).
#[pyfunction]
#[pyo3(signature = (
    robot, start, goal_position, direction, planner="rrtstar-rm", *, goal_tolerance=PlanSpec::DEFAULT_GOAL_TOLERANCE,
    maximize=false, beta=None, rm_normalization=None, sampler="clik", time=None,
    runs=PlanSpec::DEFAULT_RUNS, iterations=None, waypoints=PlanSpec::DEFAULT_WAYPOINTS, scene=None, collision=None,
    self_collision=false, seed=None, range=PlanSpec::DEFAULT_RANGE, seed_paths=None, model=None,
    batch=rmplan::diffusion::planner::DEFAULT_BATCH, rm_guidance=None, goal_guidance=None, refine=false,
    hybrid_seeds=PlanSpec::DEFAULT_HYBRID_SEEDS, line_seed=true, payload=None, payload_com=None, payload_inertia=None,
    region=None, contact_direction=None
))]
#[allow(clippy::too_many_arguments)]
pub fn plan<'py>(
    py: Python<'py>,
    robot: &Robot,
    start: &Bound<'py, PyAny>,
    goal_position: &Bound<'py, PyAny>,
    direction: &Bound<'py, PyAny>,
    planner: &str,
    goal_tolerance: f64,
    maximize: bool,
    beta: Option<f64>,
    rm_normalization: Option<&Bound<'py, PyAny>>,
    sampler: &str,
    time: Option<f64>,
    runs: u32,
    iterations: Option<u64>,
    waypoints: usize,
    scene: Option<PathBuf>,
    collision: Option<PathBuf>,
    self_collision: bool,
    seed: Option<u64>,
    range: f64,
    seed_paths: Option<Vec<Bound<'py, PyAny>>>,
    model: Option<PathBuf>,
    batch: usize,
    rm_guidance: Option<f64>,
    goal_guidance: Option<f64>,
    refine: bool,
    hybrid_seeds: usize,
    line_seed: bool,
    payload: Option<f64>,
    payload_com: Option<&Bound<'py, PyAny>>,
    payload_inertia: Option<Vec<f64>>,
    region: Option<&str>,
    contact_direction: Option<&str>,
) -> PyResult<Bound<'py, PyAny>> {
    let direction =
        unit_direction(vector3(direction, "direction").map_err(|_| to_py_err(rmplan::Error::BadDirection))?)
            .map_err(to_py_err)?;
    let mut spec = PlanSpec::new(
        robot.urdf.clone(),
        self::start(robot, start)?,
        point(goal_position, "goal_position")?,
        direction,
    );
    spec.base = robot.base.clone();
    spec.tip = robot.tip.clone();
    spec.goal_tolerance = goal_tolerance;
    spec.planner = Planner::parse(planner).map_err(to_py_err)?;
    spec.sense = if maximize { RmSense::Maximize } else { RmSense::Minimize };
    spec.beta = beta;
    spec.rm_normalization = match rm_normalization {
        Some(value) => normalization(value)?,
        None => None,
    };
    spec.sampler = match sampler {
        "clik" => Sampler::Clik,
        "uniform" => Sampler::Uniform,
        other => return Err(PyValueError::new_err(format!("unknown sampler '{other}' (choose clik or uniform)"))),
    };
    spec.time_limit = time.unwrap_or(PlanSpec::default_time(spec.planner));
    if iterations == Some(0) {
        return Err(PyValueError::new_err("iterations must be at least 1"));
    }
    spec.max_iterations = iterations;
    spec.runs = runs;
    spec.waypoints = waypoints;
    for (file, what) in [(&scene, "scene file"), (&collision, "collision file"), (&model, "diffusion model")] {
        if let Some(path) = file {
            require_file(path, what)?;
        }
    }
    spec.scene = scene;
    spec.collision = collision;
    spec.self_collision = self_collision;
    if seed.is_some() && spec.planner == Planner::ClikRm {
        return Err(PyValueError::new_err("clik-rm has no randomness: seed has no effect on it"));
    }
    spec.seed = seed.unwrap_or(1);
    spec.range = range;
    for value in seed_paths.unwrap_or_default() {
        spec.seed_paths.push(seed_path(robot, &value)?);
    }
    spec.model = model;
    spec.batch = batch;
    spec.rm_guidance = rm_guidance;
    spec.goal_guidance = goal_guidance;
    spec.refine = refine;
    spec.hybrid_seeds = hybrid_seeds;
    spec.line_seed = line_seed;
    spec.payload = match payload {
        None if payload_com.is_some() || payload_inertia.is_some() => {
            return Err(PyValueError::new_err("payload_com and payload_inertia need payload (the mass in kg)"))
        }
        None => None,
        Some(mass) => {
            let com = match payload_com {
                Some(value) => nalgebra::Vector3::from(vector3(value, "payload_com")?),
                None => nalgebra::Vector3::zeros(),
            };
            let inertia: [f64; 6] = match payload_inertia {
                None => [0.0; 6],
                Some(v) => v.as_slice().try_into().map_err(|_| {
                    PyValueError::new_err(format!("payload_inertia takes 6 numbers (Ixx, Iyy, Izz, Ixy, Ixz, Iyz), got {}", v.len()))
                })?,
            };
            Some(rmplan::Payload::new(mass, com, inertia).map_err(to_py_err)?)
        }
    };
    spec.speed_limit = match region {
        None if contact_direction.is_some() => {
            return Err(PyValueError::new_err("contact_direction needs region (an ISO/TS 15066 body region)"))
        }
        None => None,
        Some(name) => {
            use rmplan::planning::speed_limit::{body_region, ContactDirection, SpeedLimit};
            let contact = ContactDirection::parse(contact_direction.unwrap_or("motion")).map_err(to_py_err)?;
            Some(SpeedLimit { region: body_region(name).map_err(to_py_err)?, contact })
        }
    };

    let (sender, receiver) = mpsc::channel();
    std::thread::Builder::new()
        .name("rmplan-plan".into())
        .spawn(move || {
            // The receiver is gone after an interrupt: the result is dropped.
            let _ = sender.send(rmplan::planning::plan::plan(&spec));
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

/// The planners the core knows, in the command line's spelling (other names are passed to the core, which
/// refuses what it does not know).
#[pyfunction]
pub fn planner_names() -> Vec<&'static str> {
    ["rrtstar", "rrtstar-rm", "dm", "dm-rm", "clik-rm", "hybrid"]
        .into_iter()
        .filter(|name| Planner::parse(name).is_ok())
        .collect()
}
