//! The training data of the diffusion planner: joint trajectories between points of the ISO 9283 cube, made by
//! inverse kinematics along perturbed Cartesian splines (the source paper, Section IV-B), RM-agnostic.
//!
//! # How one trajectory is made
//! 1. Two distinct points of interest C1…C14, each moved by up to [`ENDPOINT_JITTER`] per axis so the data also
//!    covers the approach to the cube (the paper task starts 0.2 m from C10, outside the cube).
//! 2. The start configuration: plain position CLIK from a random configuration (each revolute joint uniform in
//!    [−π, π] within its limits), so every IK branch appears. Its tip orientation is the start orientation.
//! 3. A natural cubic spline through four support points — start, two interior points at one and two thirds,
//!    each moved by up to [`SUPPORT_JITTER`] per axis, and the goal — and tip orientations at the support points
//!    turned from the start orientation by random rotations of up to [`ORIENTATION_JITTER`] (a cubic spline of
//!    rotation vectors between them).
//! 4. `horizon` waypoints at equal spline parameter steps, each solved by 6-D CLIK (no RM term) from the waypoint
//!    before, so the joint path is continuous.
//! 5. Rejected, and drawn again, when a waypoint does not converge, leaves the joint limits, jumps by more than
//!    [`MAX_JOINT_STEP`] between waypoints, or when a waypoint or the motion between two touches an obstacle
//!    (by default the table of the paper scene).
//!
//! Each trajectory has its own random stream, derived from the seed and its index: the data set is the same for
//! a seed whatever the number of threads.
//!
//! # File format
//! A [safetensors](https://huggingface.co/docs/safetensors) file (readable with `safetensors.numpy.load_file`):
//! * `trajectories`: float32 `[count, horizon, dof]`, joint positions (rad or m) in the chain's joint order;
//! * `endpoints`: float32 `[count, 2, 3]`, the tip's start and goal positions (base frame, m);
//! * metadata (strings): `format` = `rmplan-trajectories-1`, `robot`, `urdf`, `base`, `tip`, `horizon`, `dof`,
//!   `count`, `seed`, and `joint_names` (a JSON list).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use nalgebra::{Matrix3, Rotation3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use safetensors::tensor::Dtype;
use safetensors::SafeTensors;

use crate::clik::{self, ClikSettings, ClikWorkspace};
use crate::collision::{CollisionChecker, ObstacleFilter};
use crate::error::{Error, Result};
use crate::iso9283::iso_cube_point;
use crate::kinematics::{forward_kinematics, point_position, tip_pose};
use crate::robot::{JointKind, RobotModel};
use crate::urdf::ChainSpec;
use crate::workspace::Workspace;

pub const FORMAT: &str = "rmplan-trajectories-1";
/// Largest per-axis move of a trajectory's start and goal from their cube points (m).
pub const ENDPOINT_JITTER: f64 = 0.125;
/// Largest per-axis move of the interior spline support points (m).
pub const SUPPORT_JITTER: f64 = 0.06;
/// Largest rotation of a support point's tip orientation from the start orientation (rad).
pub const ORIENTATION_JITTER: f64 = 0.6;
/// Largest joint change between consecutive waypoints (rad or m): more is an IK branch jump.
pub const MAX_JOINT_STEP: f64 = 0.3;
/// Attempts per trajectory before the generator gives up (an arm that cannot reach the cube).
pub const MAX_ATTEMPTS: usize = 2000;
/// At most ~1.2 GB of trajectories (48 × 6 float32 each), written from memory: more would not fit comfortably.
pub const MAX_COUNT: usize = 1_000_000;
pub const MAX_HORIZON: usize = 1024;
pub const DEFAULT_HORIZON: usize = 48;

/// What to generate.
#[derive(Clone, Debug)]
pub struct DatasetSpec {
    pub urdf: PathBuf,
    pub base: Option<String>,
    pub tip: Option<String>,
    pub count: usize,
    pub horizon: usize,
    pub seed: u64,
    /// Obstacles that reject a trajectory (with `filter`); `None`: none.
    pub scene: Option<PathBuf>,
    pub filter: ObstacleFilter,
    pub collision: Option<PathBuf>,
}

/// What is stored beside the trajectories.
#[derive(Clone, Debug, PartialEq)]
pub struct DatasetInfo {
    pub robot: String,
    pub urdf: String,
    pub base: String,
    pub tip: String,
    pub joint_names: Vec<String>,
    pub horizon: usize,
    pub seed: u64,
}

impl DatasetInfo {
    pub fn dof(&self) -> usize {
        self.joint_names.len()
    }
}

/// Trajectories `[count][horizon][dof]`, flattened.
#[derive(Clone, Debug)]
pub struct TrajectoryDataset {
    pub info: DatasetInfo,
    pub trajectories: Vec<f32>,
    pub endpoints: Vec<f32>,
}

/// Generation statistics.
#[derive(Clone, Copy, Debug, Default)]
pub struct DatasetStats {
    pub attempts: u64,
    pub rejected_ik: u64,
    pub rejected_jump: u64,
    pub rejected_collision: u64,
}

impl TrajectoryDataset {
    pub fn count(&self) -> usize {
        self.trajectories.len() / (self.info.horizon * self.info.dof()).max(1)
    }

    /// Trajectory `i` as `[horizon * dof]`.
    pub fn trajectory(&self, i: usize) -> &[f32] {
        let len = self.info.horizon * self.info.dof();
        &self.trajectories[i * len..(i + 1) * len]
    }

    /// The file's bytes (see the module documentation). Written here rather than by `safetensors::serialize`,
    /// whose metadata order follows a hash map: the same data set gives the same bytes.
    pub fn to_bytes(&self) -> Result<Vec<u8>> {
        let (count, h, n) = (self.count(), self.info.horizon, self.info.dof());
        let i = &self.info;
        let metadata: BTreeMap<&str, String> = [
            ("format", FORMAT.to_string()),
            ("robot", i.robot.clone()),
            ("urdf", i.urdf.clone()),
            ("base", i.base.clone()),
            ("tip", i.tip.clone()),
            ("horizon", h.to_string()),
            ("dof", n.to_string()),
            ("count", count.to_string()),
            ("seed", i.seed.to_string()),
            ("joint_names", serde_json::to_string(&i.joint_names).expect("strings serialise")),
        ]
        .into_iter()
        .collect();
        let endpoints_len = self.endpoints.len() * 4;
        let trajectories_len = self.trajectories.len() * 4;
        // Tensors in name order, as safetensors lays them out.
        let header = serde_json::json!({
            "__metadata__": metadata,
            "endpoints": {"dtype": "F32", "shape": [count, 2, 3], "data_offsets": [0, endpoints_len]},
            "trajectories": {"dtype": "F32", "shape": [count, h, n],
                             "data_offsets": [endpoints_len, endpoints_len + trajectories_len]},
        });
        let mut header = serde_json::to_vec(&header).map_err(|e| Error::Invalid(format!("data set header: {e}")))?;
        // The data starts 8-byte aligned.
        while header.len() % 8 != 0 {
            header.push(b' ');
        }
        let mut bytes = Vec::with_capacity(8 + header.len() + endpoints_len + trajectories_len);
        bytes.extend_from_slice(&(header.len() as u64).to_le_bytes());
        bytes.extend_from_slice(&header);
        bytes.extend(self.endpoints.iter().flat_map(|v| v.to_le_bytes()));
        bytes.extend(self.trajectories.iter().flat_map(|v| v.to_le_bytes()));
        Ok(bytes)
    }

    pub fn read(path: &Path) -> Result<TrajectoryDataset> {
        let bytes = std::fs::read(path).map_err(|e| Error::Io { path: path.to_path_buf(), reason: e.to_string() })?;
        Self::from_bytes(&bytes).map_err(|reason| Error::Io {
            path: path.to_path_buf(),
            reason: format!("not an rmplan trajectory data set: {reason}"),
        })
    }

    pub fn from_bytes(bytes: &[u8]) -> std::result::Result<TrajectoryDataset, String> {
        let (_, header) = SafeTensors::read_metadata(bytes).map_err(|e| e.to_string())?;
        let meta = header.metadata().clone().ok_or("no metadata")?;
        let get = |key: &str| meta.get(key).cloned().ok_or(format!("no '{key}' in the metadata"));
        if get("format")? != FORMAT {
            return Err(format!("format is '{}', expected '{FORMAT}'", get("format")?));
        }
        let number = |key: &str| get(key)?.parse::<u64>().map_err(|_| format!("'{key}' is not a number"));
        let joint_names: Vec<String> =
            serde_json::from_str(&get("joint_names")?).map_err(|_| "'joint_names' is not a list of names")?;
        let info = DatasetInfo {
            robot: get("robot")?,
            urdf: get("urdf")?,
            base: get("base")?,
            tip: get("tip")?,
            horizon: number("horizon")? as usize,
            seed: number("seed")?,
            joint_names,
        };
        let count = number("count")? as usize;
        let tensors = SafeTensors::deserialize(bytes).map_err(|e| e.to_string())?;
        let read = |name: &str, shape: [usize; 3]| -> std::result::Result<Vec<f32>, String> {
            let t = tensors.tensor(name).map_err(|e| e.to_string())?;
            if t.dtype() != Dtype::F32 || t.shape() != shape {
                return Err(format!("'{name}' is {:?} {:?}, expected F32 {shape:?}", t.dtype(), t.shape()));
            }
            let values: Vec<f32> =
                t.data().chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect();
            if values.iter().any(|v| !v.is_finite()) {
                return Err(format!("'{name}' has non-finite values"));
            }
            Ok(values)
        };
        let trajectories = read("trajectories", [count, info.horizon, info.dof()])?;
        let endpoints = read("endpoints", [count, 2, 3])?;
        if count == 0 || info.horizon < 2 || info.dof() == 0 {
            return Err("the data set is empty".into());
        }
        Ok(TrajectoryDataset { info, trajectories, endpoints })
    }
}

impl DatasetSpec {
    pub fn validate(&self) -> Result<()> {
        if self.count == 0 || self.count > MAX_COUNT {
            return Err(Error::Invalid(format!("--count must be 1..{MAX_COUNT}, got {}", self.count)));
        }
        if self.count.saturating_mul(self.horizon) > MAX_COUNT * DEFAULT_HORIZON {
            return Err(Error::Invalid(format!(
                "--count × --horizon must be at most {} waypoints in all, got {} × {}",
                MAX_COUNT * DEFAULT_HORIZON,
                self.count,
                self.horizon
            )));
        }
        if self.horizon < 8 || self.horizon > MAX_HORIZON || !self.horizon.is_multiple_of(4) {
            return Err(Error::Invalid(format!(
                "--horizon must be a multiple of 4 in 8..{MAX_HORIZON} (the U-Net halves it twice), got {}",
                self.horizon
            )));
        }
        Ok(())
    }
}

/// A random stream per trajectory: independent of the thread that makes it.
fn trajectory_rng(seed: u64, index: usize) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(index as u64);
    rng
}

/// Natural cubic spline through `values` at knots 0, 1/(m−1), …, 1, evaluated at `s`.
fn natural_spline(values: &[f64], s: f64) -> f64 {
    let m = values.len();
    let h = 1.0 / (m - 1) as f64;
    // Second derivatives: tridiagonal system (Thomas algorithm), zero at both ends.
    let mut c = vec![0.0; m];
    let mut d = vec![0.0; m];
    let mut second = vec![0.0; m];
    for i in 1..m - 1 {
        let rhs = 6.0 * (values[i + 1] - 2.0 * values[i] + values[i - 1]) / (h * h);
        let denom = 4.0 - c[i - 1];
        c[i] = 1.0 / denom;
        d[i] = (rhs - d[i - 1]) / denom;
    }
    for i in (1..m - 1).rev() {
        second[i] = d[i] - c[i] * second[i + 1];
    }
    let k = ((s / h).floor() as usize).min(m - 2);
    let t = (s - k as f64 * h) / h;
    let (a, b) = (values[k], values[k + 1]);
    let (ma, mb) = (second[k], second[k + 1]);
    (1.0 - t) * a + t * b + h * h / 6.0 * (((1.0 - t).powi(3) - (1.0 - t)) * ma + (t.powi(3) - t) * mb)
}

struct Worker {
    buffers: ClikWorkspace,
    ws: Workspace,
    checker: Option<CollisionChecker>,
    motion: Vec<f64>,
}

enum Rejection {
    Ik,
    Jump,
    Collision,
}

fn uniform_vector(rng: &mut ChaCha8Rng, half_width: f64) -> Vector3<f64> {
    Vector3::from_fn(|_, _| rng.random_range(-half_width..=half_width))
}

/// One attempt at trajectory `rng`'s next draw: `horizon` waypoints into `out`.
fn attempt(
    model: &RobotModel,
    worker: &mut Worker,
    rng: &mut ChaCha8Rng,
    horizon: usize,
    out: &mut Vec<Vec<f64>>,
) -> std::result::Result<[Vector3<f64>; 2], Rejection> {
    let n = model.dof();
    let from = rng.random_range(1..=14usize);
    let to = loop {
        let to = rng.random_range(1..=14usize);
        if to != from {
            break to;
        }
    };
    let cube = |i: usize| iso_cube_point(&format!("C{i}")).expect("C1..C14 exist");
    let start = cube(from) + uniform_vector(rng, ENDPOINT_JITTER);
    let goal = cube(to) + uniform_vector(rng, ENDPOINT_JITTER);
    let supports = [
        start,
        start + (goal - start) / 3.0 + uniform_vector(rng, SUPPORT_JITTER),
        start + (goal - start) * (2.0 / 3.0) + uniform_vector(rng, SUPPORT_JITTER),
        goal,
    ];
    // Rotation vectors of the support orientations relative to the start orientation (the first is zero).
    let mut turns = [Vector3::zeros(); 4];
    for turn in turns.iter_mut().skip(1) {
        let axis = uniform_vector(rng, 1.0);
        if axis.norm() > 1e-6 {
            *turn = axis.normalize() * rng.random_range(0.0..=ORIENTATION_JITTER);
        }
    }

    // Start: plain position CLIK from a random configuration.
    let seed: Vec<f64> = model
        .joints()
        .iter()
        .map(|j| {
            let (lo, hi) = match j.kind {
                JointKind::Prismatic => (j.lower, j.upper),
                _ => (j.lower.max(-std::f64::consts::PI), j.upper.min(std::f64::consts::PI)),
            };
            rng.random_range(lo..=hi)
        })
        .collect();
    let mut settings = ClikSettings::new(model);
    let mut q = vec![0.0; n];
    clik::solve(model, &mut worker.buffers, &seed, &start, &settings, &mut q).ok_or(Rejection::Ik)?;
    model.fold_turns(&mut q);
    if !model.within_limits(&q) {
        return Err(Rejection::Ik);
    }
    forward_kinematics(model, &mut worker.ws, &q);
    let start_rotation: Matrix3<f64> = tip_pose(model, &worker.ws).0;

    out.clear();
    out.push(q.clone());
    let mut next = vec![0.0; n];
    for i in 1..horizon {
        let s = i as f64 / (horizon - 1) as f64;
        let target = Vector3::from_fn(|r, _| natural_spline(&supports.map(|p| p[r]), s));
        let turn = Vector3::from_fn(|r, _| natural_spline(&turns.map(|w| w[r]), s));
        settings.orientation = Some(Rotation3::from_scaled_axis(turn).into_inner() * start_rotation);
        clik::solve(model, &mut worker.buffers, &q, &target, &settings, &mut next).ok_or(Rejection::Ik)?;
        if !model.within_limits(&next) {
            return Err(Rejection::Ik);
        }
        if q.iter().zip(&next).any(|(a, b)| (a - b).abs() > MAX_JOINT_STEP) {
            return Err(Rejection::Jump);
        }
        q.copy_from_slice(&next);
        out.push(q.clone());
    }
    if let Some(checker) = &worker.checker {
        for pair in out.windows(2) {
            match checker.motion_contact(&pair[0], &pair[1], &mut worker.motion) {
                Ok(None) => {}
                _ => return Err(Rejection::Collision),
            }
        }
    }
    forward_kinematics(model, &mut worker.ws, out.last().expect("horizon >= 2"));
    let reached = point_position(&worker.ws, &model.tip_point());
    Ok([start, reached])
}

/// One generated trajectory: its joint values (flat, horizon × joints), its start and goal tip positions, and its
/// attempt's statistics.
type Generated = (Vec<f32>, [Vector3<f64>; 2], DatasetStats);

/// Generate the data set. `progress` is called once per finished trajectory (from any thread).
pub fn generate(spec: &DatasetSpec, progress: &(dyn Fn() + Sync)) -> Result<(TrajectoryDataset, DatasetStats)> {
    spec.validate()?;
    let chain = ChainSpec::new(spec.base.as_deref(), spec.tip.as_deref());
    let model = RobotModel::from_urdf_file(&spec.urdf, &chain)?;
    let make_checker = || -> Result<Option<CollisionChecker>> {
        match &spec.scene {
            None => Ok(None),
            Some(scene) => {
                CollisionChecker::new(&model, &spec.urdf, Some(scene), &spec.filter, spec.collision.as_deref(), None)
                    .map(Some)
            }
        }
    };
    make_checker()?; // errors (bad scene, no collision shapes) before the threads start
    let (n, h) = (model.dof(), spec.horizon);
    let results: Vec<Result<Generated>> = (0..spec.count)
        .into_par_iter()
        .map_init(
            || {
                make_checker().map(|checker| Worker {
                    buffers: ClikWorkspace::new(&model),
                    ws: Workspace::new(&model),
                    checker,
                    motion: Vec::new(),
                })
            },
            |worker, index| {
                let worker = worker.as_mut().map_err(|e| Error::Invalid(e.to_string()))?;
                let mut rng = trajectory_rng(spec.seed, index);
                let mut stats = DatasetStats::default();
                let mut path = Vec::with_capacity(h);
                for _ in 0..MAX_ATTEMPTS {
                    stats.attempts += 1;
                    match attempt(&model, worker, &mut rng, h, &mut path) {
                        Ok(ends) => {
                            progress();
                            let flat = path.iter().flatten().map(|&v| v as f32).collect();
                            return Ok((flat, ends, stats));
                        }
                        Err(Rejection::Ik) => stats.rejected_ik += 1,
                        Err(Rejection::Jump) => stats.rejected_jump += 1,
                        Err(Rejection::Collision) => stats.rejected_collision += 1,
                    }
                }
                Err(Error::Invalid(format!(
                    "no valid trajectory in {MAX_ATTEMPTS} attempts: can the arm reach the ISO cube around ({:.2}, \
                     {:.2}, {:.2}) m without touching the obstacles?",
                    crate::iso9283::ISO_CUBE_CENTRE[0],
                    crate::iso9283::ISO_CUBE_CENTRE[1],
                    crate::iso9283::ISO_CUBE_CENTRE[2]
                )))
            },
        )
        .collect();
    let mut trajectories = Vec::with_capacity(spec.count * h * n);
    let mut endpoints = Vec::with_capacity(spec.count * 6);
    let mut total = DatasetStats::default();
    for result in results {
        let (flat, ends, stats) = result?;
        trajectories.extend(flat);
        endpoints.extend(ends.iter().flat_map(|p| p.iter().map(|&v| v as f32)));
        total.attempts += stats.attempts;
        total.rejected_ik += stats.rejected_ik;
        total.rejected_jump += stats.rejected_jump;
        total.rejected_collision += stats.rejected_collision;
    }
    let info = DatasetInfo {
        robot: model.name().to_string(),
        urdf: spec.urdf.display().to_string(),
        base: model.base_link().to_string(),
        tip: model.tip_link().to_string(),
        joint_names: model.joint_names(),
        horizon: h,
        seed: spec.seed,
    };
    Ok((TrajectoryDataset { info, trajectories, endpoints }, total))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ur5() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/ur5.urdf")
    }

    fn spec(count: usize, seed: u64) -> DatasetSpec {
        DatasetSpec {
            urdf: ur5(),
            base: None,
            tip: None,
            count,
            horizon: 16,
            seed,
            scene: Some(Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/ur5_paper_scene.json")),
            filter: ObstacleFilter::Named(vec!["table".into()]),
            collision: None,
        }
    }

    #[test]
    fn natural_spline_interpolates_and_is_linear_for_linear_data() {
        let v = [0.0, 1.0, 2.0, 3.0];
        for s in [0.0, 0.1, 0.5, 0.77, 1.0] {
            assert!((natural_spline(&v, s) - 3.0 * s).abs() < 1e-12);
        }
        let w = [0.3, -1.0, 2.0, 0.5];
        for (k, value) in w.iter().enumerate() {
            assert!((natural_spline(&w, k as f64 / 3.0) - value).abs() < 1e-12);
        }
    }

    #[test]
    fn trajectories_are_continuous_within_limits_and_deterministic() {
        let model = RobotModel::from_urdf_file(ur5(), &ChainSpec::default()).unwrap();
        let (data, stats) = generate(&spec(12, 7), &|| {}).unwrap();
        assert_eq!(data.count(), 12);
        assert!(stats.attempts >= 12);
        let n = model.dof();
        let mut ws = Workspace::new(&model);
        for i in 0..data.count() {
            let t: Vec<Vec<f64>> =
                data.trajectory(i).chunks(n).map(|w| w.iter().map(|&v| v as f64).collect()).collect();
            assert_eq!(t.len(), 16);
            for pair in t.windows(2) {
                assert!(pair[0].iter().zip(&pair[1]).all(|(a, b)| (a - b).abs() <= MAX_JOINT_STEP + 1e-6));
            }
            assert!(t.iter().all(|q| model.within_limits(q)));
            // The start is where the endpoints say, within float precision.
            forward_kinematics(&model, &mut ws, &t[0]);
            let p = point_position(&ws, &model.tip_point());
            let e = &data.endpoints[i * 6..i * 6 + 3];
            assert!((p - Vector3::new(e[0] as f64, e[1] as f64, e[2] as f64)).norm() < 1e-3);
        }
        // The same seed gives the same data, another seed other data.
        let (again, _) = generate(&spec(12, 7), &|| {}).unwrap();
        assert_eq!(again.trajectories, data.trajectories);
        let (other, _) = generate(&spec(12, 8), &|| {}).unwrap();
        assert_ne!(other.trajectories, data.trajectories);
    }

    #[test]
    fn file_round_trip_and_corruption() {
        let (data, _) = generate(&spec(3, 1), &|| {}).unwrap();
        let bytes = data.to_bytes().unwrap();
        let back = TrajectoryDataset::from_bytes(&bytes).unwrap();
        assert_eq!(back.info, data.info);
        assert_eq!(back.trajectories, data.trajectories);
        assert!(TrajectoryDataset::from_bytes(&bytes[..bytes.len() - 5]).is_err());
        assert!(TrajectoryDataset::from_bytes(b"not a file").is_err());
    }

    #[test]
    fn bad_specs_are_refused() {
        let mut s = spec(0, 1);
        assert!(generate(&s, &|| {}).is_err());
        s.count = 1;
        s.horizon = 50;
        assert!(generate(&s, &|| {}).unwrap_err().to_string().contains("multiple of 4"));
        s.horizon = 16;
        s.filter = ObstacleFilter::Named(vec!["sofa".into()]);
        assert!(generate(&s, &|| {}).unwrap_err().to_string().contains("sofa"));
    }
}
