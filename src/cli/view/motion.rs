//! One plan's motion as the view draws it: the plan JSON checked against the robot's chain, resampled into frames,
//! and every collision shape posed in the world at every frame by the library's forward kinematics. The page only
//! places meshes at these poses.

use nalgebra::{Rotation3, UnitQuaternion, Vector3};
use rmplan::kinematics::{forward_kinematics, point_position};
use rmplan::scene::RobotShape;
use rmplan::trajectory::JointTrajectory;
use rmplan::{Error, Result, RobotModel, Workspace};
use serde::Deserialize;
use serde_json::Value;

/// Frames per second of the animation (linear interpolation between the plan's samples in between).
pub const FRAME_RATE: f64 = 30.0;
/// Frames per plan at most: a longer motion is shown at a lower rate, so the file stays small.
pub const MAX_FRAMES: usize = 1800;
/// Poses are written as integers in units of this many metres (and of this much of a unit quaternion): a tenth of a
/// millimetre, invisible on screen, and a third of the file of full precision.
pub const QUANTUM: f64 = 1e-4;
/// How far (m) the plan's own tip positions may be from this chain's forward kinematics: beyond it the plan was
/// made for another chain (another --base or --tip) and the drawn arm would not follow its path.
const TIP_TOLERANCE: f64 = 1e-3;

/// The fields of a plan JSON (`rmplan plan --out`) that the view reads; the others are ignored.
#[derive(Deserialize)]
struct PlanFields {
    joint_names: Vec<String>,
    positions: Vec<Vec<f64>>,
    times: Vec<f64>,
    rm: Vec<f64>,
    #[serde(default)]
    tip_positions: Option<Vec<[f64; 3]>>,
    #[serde(default)]
    planner: Option<String>,
    #[serde(default)]
    cumulative_rm: Option<f64>,
    #[serde(default)]
    direction: Option<[f64; 3]>,
    /// Controller-rate samples of the same motion (`plan --sample-rate`): the animation follows them when present.
    #[serde(default)]
    controller: Option<Value>,
    #[serde(default)]
    iso15066: Option<IsoFields>,
}

#[derive(Deserialize)]
struct IsoFields {
    region: String,
    ratio: Vec<f64>,
}

/// A plan, checked, with what the view draws of it.
#[derive(Clone, Debug)]
pub struct Motion {
    pub planner: String,
    pub cumulative_rm: f64,
    pub direction: Option<[f64; 3]>,
    /// Waypoint times (s) and RM (kg) at them.
    pub times: Vec<f64>,
    pub rm: Vec<f64>,
    /// The tip at each waypoint (m), from forward kinematics.
    pub tips: Vec<Vector3<f64>>,
    /// ISO/TS 15066 body region and tip speed / permissible speed at each waypoint.
    pub iso: Option<(String, Vec<f64>)>,
    /// The first frame's time, the time between frames (s), and per frame and shape the world pose as
    /// `[x, y, z, qx, qy, qz, qw]` in units of [`QUANTUM`].
    pub start: f64,
    pub step: f64,
    pub frames: usize,
    pub poses: Vec<i64>,
}

impl Motion {
    /// Check `plan` against `model`'s chain and pose `shapes` along it.
    pub fn new(plan: &Value, model: &RobotModel, shapes: &[RobotShape]) -> Result<Motion> {
        let fields = PlanFields::deserialize(plan).map_err(|e| Error::Invalid(format!("not a plan: {e}")))?;
        let names = model.joint_names();
        let waypoints = JointTrajectory { joint_names: fields.joint_names.clone(), positions: fields.positions };
        waypoints.check_joints(&names)?;
        let n = waypoints.positions.len();
        if n == 0 {
            return Err(Error::Invalid("the plan has no positions".into()));
        }
        check_times(&fields.times, n, "times")?;
        check_values(&fields.rm, n, "rm")?;
        let iso = match fields.iso15066 {
            Some(iso) => {
                check_values(&iso.ratio, n, "iso15066.ratio")?;
                Some((iso.region, iso.ratio))
            }
            None => None,
        };
        let mut ws = Workspace::new(model);
        let tip = model.tip_point();
        let tips: Vec<Vector3<f64>> = waypoints
            .positions
            .iter()
            .map(|q| {
                forward_kinematics(model, &mut ws, q);
                point_position(&ws, &tip)
            })
            .collect();
        if let Some(planned) = &fields.tip_positions {
            check_tips(planned, &tips, model)?;
        }
        // The animation follows the densest samples of the motion the plan has.
        let (times, positions) = match controller_samples(fields.controller.as_ref(), &fields.joint_names)? {
            Some(samples) => samples,
            None => (fields.times.clone(), waypoints.positions),
        };
        let (start, end) = (times[0], times[times.len() - 1]);
        let frames = (((end - start) * FRAME_RATE).ceil() as usize + 1).min(MAX_FRAMES);
        let step = if frames > 1 { (end - start) / (frames - 1) as f64 } else { 0.0 };
        let mut poses = Vec::with_capacity(frames * shapes.len() * 7);
        let mut q = vec![0.0; model.dof()];
        for f in 0..frames {
            interpolate(&times, &positions, start + f as f64 * step, &mut q);
            forward_kinematics(model, &mut ws, &q);
            for s in shapes {
                let rotation = ws.body_rotation(s.body) * s.rotation;
                let position = ws.body_position(s.body) + ws.body_rotation(s.body) * s.translation;
                poses.extend(quantised_pose(&position, &rotation));
            }
        }
        Ok(Motion {
            planner: fields.planner.unwrap_or_else(|| "plan".into()),
            cumulative_rm: fields.cumulative_rm.unwrap_or_else(|| fields.rm.iter().sum()),
            direction: fields.direction,
            times: fields.times,
            rm: fields.rm,
            tips,
            iso,
            start,
            step,
            frames,
            poses,
        })
    }

    pub fn duration(&self) -> f64 {
        self.times[self.times.len() - 1] - self.times[0]
    }
}

/// `[x, y, z, qx, qy, qz, qw]` in units of [`QUANTUM`] (three.js's quaternion order).
pub fn quantised_pose(position: &Vector3<f64>, rotation: &nalgebra::Matrix3<f64>) -> [i64; 7] {
    let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*rotation));
    let c = q.coords; // i, j, k, w
    [position.x, position.y, position.z, c.x, c.y, c.z, c.w].map(quantise)
}

pub fn quantise(v: f64) -> i64 {
    (v / QUANTUM).round() as i64
}

fn check_values(values: &[f64], n: usize, what: &str) -> Result<()> {
    if values.len() != n {
        return Err(Error::Invalid(format!("\"{what}\" has {} values for {n} waypoints", values.len())));
    }
    match values.iter().position(|v| !v.is_finite()) {
        Some(k) => Err(Error::Invalid(format!("\"{what}\" value {k} is not a finite number"))),
        None => Ok(()),
    }
}

fn check_times(times: &[f64], n: usize, what: &str) -> Result<()> {
    check_values(times, n, what)?;
    match times.windows(2).position(|w| w[1] < w[0]) {
        Some(k) => Err(Error::Invalid(format!("\"{what}\" go back in time after sample {k}"))),
        None => Ok(()),
    }
}

fn check_tips(planned: &[[f64; 3]], tips: &[Vector3<f64>], model: &RobotModel) -> Result<()> {
    if planned.len() != tips.len() {
        return Err(Error::Invalid(format!(
            "\"tip_positions\" has {} values for {} waypoints",
            planned.len(),
            tips.len()
        )));
    }
    let worst = planned.iter().zip(tips).map(|(p, t)| (Vector3::from(*p) - t).norm()).fold(0.0, f64::max);
    // `!(<=)`: a NaN tip position fails too.
    if !(worst <= TIP_TOLERANCE) {
        return Err(Error::Invalid(format!(
            "its tip positions are up to {:.1} mm from the tip '{}' of this chain: was it planned with another \
             --base or --tip?",
            worst * 1000.0,
            model.tip_link()
        )));
    }
    Ok(())
}

/// Times (s) and joint positions of a motion's samples.
type Samples = (Vec<f64>, Vec<Vec<f64>>);

/// The `controller` block's `times` and `positions`, checked, when it has both.
fn controller_samples(block: Option<&Value>, names: &[String]) -> Result<Option<Samples>> {
    let Some(block) = block else { return Ok(None) };
    #[derive(Deserialize)]
    struct Block {
        times: Vec<f64>,
        positions: Vec<Vec<f64>>,
    }
    let Ok(samples) = Block::deserialize(block) else { return Ok(None) };
    let bad = |e: Error| Error::Invalid(format!("\"controller\": {e}"));
    let trajectory = JointTrajectory { joint_names: names.to_vec(), positions: samples.positions };
    trajectory.check_joints(names).map_err(bad)?;
    if trajectory.positions.is_empty() {
        return Err(bad(Error::Invalid("no positions".into())));
    }
    check_times(&samples.times, trajectory.positions.len(), "times").map_err(bad)?;
    Ok(Some((samples.times, trajectory.positions)))
}

/// Joint positions at time `t`, linear between the samples around it (the ends held outside them).
pub fn interpolate(times: &[f64], positions: &[Vec<f64>], t: f64, q: &mut [f64]) {
    let k = times.partition_point(|&s| s <= t);
    if k == 0 || k == times.len() {
        q.copy_from_slice(&positions[if k == 0 { 0 } else { times.len() - 1 }]);
        return;
    }
    let (t0, t1) = (times[k - 1], times[k]);
    let w = if t1 > t0 { (t - t0) / (t1 - t0) } else { 1.0 };
    for (j, v) in q.iter_mut().enumerate() {
        *v = positions[k - 1][j] + w * (positions[k][j] - positions[k - 1][j]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rmplan::ChainSpec;

    fn ur5() -> (RobotModel, Vec<RobotShape>) {
        let urdf = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/ur5.urdf");
        let model = RobotModel::from_urdf_file(&urdf, &ChainSpec::default()).unwrap();
        let shapes = rmplan::scene::robot_shapes(&urdf, None, None, &model).unwrap();
        (model, shapes)
    }

    /// A two-waypoint plan of the UR5 over 1 s, without the planner's extra fields.
    fn plan(model: &RobotModel) -> Value {
        serde_json::json!({
            "joint_names": model.joint_names(),
            "positions": [[0.0, -1.0, 1.0, 0.0, 0.0, 0.0], [1.0, -1.0, 1.0, 0.0, 0.0, 0.0]],
            "times": [0.0, 1.0],
            "rm": [1.0, 2.0],
        })
    }

    #[test]
    fn frames_follow_the_waypoints_at_thirty_per_second() {
        let (model, shapes) = ur5();
        let m = Motion::new(&plan(&model), &model, &shapes).unwrap();
        assert_eq!(m.frames, 31);
        assert!((m.step - 1.0 / 30.0).abs() < 1e-12);
        assert_eq!(m.poses.len(), 31 * shapes.len() * 7);
        // The last frame is the last waypoint: its shapes are where forward kinematics puts them.
        let mut ws = Workspace::new(&model);
        forward_kinematics(&model, &mut ws, &[1.0, -1.0, 1.0, 0.0, 0.0, 0.0]);
        let s = shapes[2];
        let p = ws.body_position(s.body) + ws.body_rotation(s.body) * s.translation;
        let at = (30 * shapes.len() + 2) * 7;
        for (k, v) in [p.x, p.y, p.z].iter().enumerate() {
            assert!((m.poses[at + k] as f64 * QUANTUM - v).abs() <= QUANTUM / 2.0 + 1e-12);
        }
        // Halfway, the joints are halfway (linear interpolation).
        let mut q = [0.0; 6];
        interpolate(&[0.0, 1.0], &[vec![0.0; 6], vec![1.0; 6]], 0.5, &mut q);
        assert_eq!(q, [0.5; 6]);
    }

    #[test]
    fn quaternions_are_three_js_order_and_unit() {
        let r = *Rotation3::from_axis_angle(&Vector3::z_axis(), std::f64::consts::FRAC_PI_2).matrix();
        let p = quantised_pose(&Vector3::new(0.1, -0.2, 0.30004), &r);
        assert_eq!(&p[..3], &[1000, -2000, 3000]);
        let s = std::f64::consts::FRAC_1_SQRT_2 / QUANTUM;
        assert_eq!(&p[3..], &[0, 0, s.round() as i64, s.round() as i64]);
    }

    #[test]
    fn dense_controller_samples_drive_the_frames() {
        let (model, shapes) = ur5();
        let mut p = plan(&model);
        // Controller samples that take a detour the waypoints do not: the frames follow them.
        p["controller"] = serde_json::json!({
            "times": [0.0, 0.5, 1.0],
            "positions": [[0.0, -1.0, 1.0, 0.0, 0.0, 0.0], [2.0, -1.0, 1.0, 0.0, 0.0, 0.0],
                          [1.0, -1.0, 1.0, 0.0, 0.0, 0.0]],
        });
        let dense = Motion::new(&p, &model, &shapes).unwrap();
        let linear = Motion::new(&plan(&model), &model, &shapes).unwrap();
        let middle = 15 * shapes.len() * 7;
        assert_ne!(dense.poses[middle..middle + 7], linear.poses[middle..middle + 7]);
        p["controller"]["positions"][1] = serde_json::json!([0.0]);
        assert!(Motion::new(&p, &model, &shapes).unwrap_err().to_string().contains("\"controller\""));
    }

    #[test]
    fn bad_plans_are_refused_in_one_line() {
        let (model, shapes) = ur5();
        let message = |edit: &dyn Fn(&mut Value)| {
            let mut p = plan(&model);
            edit(&mut p);
            let e = Motion::new(&p, &model, &shapes).unwrap_err().to_string();
            assert!(!e.contains('\n'), "{e}");
            e
        };
        assert!(message(&|p| p["joint_names"][0] = "other".into()).contains("do not match the chain"));
        assert!(message(&|p| p["positions"] = serde_json::json!([])).contains("no positions"));
        assert!(message(&|p| p.as_object_mut().unwrap().remove("positions").map(drop).unwrap())
            .contains("missing field `positions`"));
        assert!(message(&|p| p["times"] = serde_json::json!([1.0, 0.0])).contains("back in time"));
        assert!(message(&|p| p["rm"] = serde_json::json!([1.0])).contains("\"rm\" has 1 values for 2"));
        assert!(message(&|p| p["tip_positions"] = serde_json::json!([[0, 0, 0], [0, 0, 0]]))
            .contains("another --base or --tip"));
        assert!(message(&|p| p["iso15066"] = serde_json::json!({"region": "chest", "ratio": [0.5]}))
            .contains("iso15066.ratio"));
    }
}
