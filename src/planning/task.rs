//! Planning tasks: points given by name (the ISO 9283 cube of [`crate::iso9283`]) or coordinates, the source
//! paper's own task, and the benchmark task sets.
//!
//! # The paper's task
//! Start configuration (1.383, −0.933, −1.989, −1.790, 1.571, −0.188) rad (tip ≈ (0.149, 0.200, 0.434) m), goal tip
//! position (0.55, 0.0, 0.234) m, RM along the base x axis, orientation free.

use nalgebra::{Matrix3, Vector3};

use crate::error::{Error, Result};

pub use crate::iso9283::{iso_cube_point, ISO_CUBE_CENTRE, ISO_CUBE_SIDE};

/// A point given as an ISO cube name or as `X,Y,Z`.
pub fn parse_point(text: &str) -> Result<Vector3<f64>> {
    if let Some(p) = iso_cube_point(text.trim()) {
        return Ok(p);
    }
    let values: Vec<f64> = text
        .split(',')
        .map(|s| s.trim().parse::<f64>())
        .collect::<std::result::Result<_, _>>()
        .map_err(|_| Error::Invalid(format!("'{text}' is neither an ISO cube point (C1..C14) nor X,Y,Z")))?;
    match values.as_slice() {
        [x, y, z] if values.iter().all(|v| v.is_finite()) => Ok(Vector3::new(*x, *y, *z)),
        _ => Err(Error::Invalid(format!("'{text}' is neither an ISO cube point (C1..C14) nor X,Y,Z"))),
    }
}

/// The paper's task on the UR5.
pub const PAPER_START: [f64; 6] = [1.383, -0.933, -1.989, -1.790, 1.571, -0.188];
pub const PAPER_GOAL: [f64; 3] = [0.55, 0.0, 0.234];
pub const PAPER_DIRECTION: [f64; 3] = [1.0, 0.0, 0.0];

/// A benchmark task: a robot, a start and goal tip position (ISO cube points) and the RM direction, in a scene.
/// Paths are relative to the repository root.
#[derive(Clone, Debug, PartialEq)]
pub struct BenchTask {
    pub name: String,
    pub urdf: &'static str,
    pub tip: Option<&'static str>,
    pub scene: &'static str,
    pub from: &'static str,
    pub to: &'static str,
    pub direction: [f64; 3],
}

const UR5: &str = "robots/ur5.urdf";
const UR5_SCENE: &str = "robots/ur5_paper_scene.json";
const PANDA: &str = "robots/panda_collision.urdf";
const PANDA_SCENE: &str = "robots/panda_scene.json";

fn axis(name: char) -> [f64; 3] {
    match name {
        'x' => [1.0, 0.0, 0.0],
        'y' => [0.0, 1.0, 0.0],
        _ => [0.0, 0.0, 1.0],
    }
}

/// The held-out task set of `rmplan bench --tasks set`: twelve ISO cube pairs on the UR5 in the paper's scene,
/// four per RM direction (x, y, z), covering diagonals, edges, face-to-face and top-to-bottom moves and the pairs
/// that were hard before (C2 → C8 along z, C10 → C14 along y, C6 → C2 along y), and two on the Panda.
pub fn bench_task_set() -> Vec<BenchTask> {
    let ur5 = [
        ("C10", "C14", 'x'),
        ("C5", "C3", 'x'),
        ("C13", "C9", 'x'),
        ("C1", "C7", 'x'),
        ("C10", "C14", 'y'),
        ("C6", "C2", 'y'),
        ("C5", "C12", 'y'),
        ("C3", "C5", 'y'),
        ("C2", "C8", 'z'),
        ("C6", "C4", 'z'),
        ("C13", "C11", 'z'),
        ("C4", "C6", 'z'),
    ];
    let panda = [("C10", "C14", 'y'), ("C2", "C8", 'z')];
    let task = |robot: &str, urdf, tip, scene, (from, to, u): (&'static str, &'static str, char)| BenchTask {
        name: format!("{robot} {from}->{to} u={u}"),
        urdf,
        tip,
        scene,
        from,
        to,
        direction: axis(u),
    };
    ur5.into_iter()
        .map(|t| task("UR5", UR5, None, UR5_SCENE, t))
        .chain(panda.into_iter().map(|t| task("Panda", PANDA, Some("panda_hand_tcp"), PANDA_SCENE, t)))
        .collect()
}

/// Every ordered pair of the 14 ISO cube points on the UR5 in the paper's scene, along `u` (182 tasks).
pub fn cube_pair_tasks(u: char) -> Vec<BenchTask> {
    const NAMES: [&str; 14] = ["C1", "C2", "C3", "C4", "C5", "C6", "C7", "C8", "C9", "C10", "C11", "C12", "C13", "C14"];
    let mut tasks = Vec::new();
    for from in NAMES {
        for to in NAMES.iter().filter(|&&t| t != from) {
            tasks.push(BenchTask {
                name: format!("UR5 {from}->{to} u={u}"),
                urdf: UR5,
                tip: None,
                scene: UR5_SCENE,
                from,
                to,
                direction: axis(u),
            });
        }
    }
    tasks
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cube_points() {
        let c = Vector3::from(ISO_CUBE_CENTRE);
        let corners: Vec<_> = (1..=8).map(|i| iso_cube_point(&format!("C{i}")).unwrap()).collect();
        for a in &corners {
            assert!(((a - c).amax() - 0.15).abs() < 1e-12);
        }
        let c10 = iso_cube_point("c10").unwrap();
        let c14 = iso_cube_point("C14").unwrap();
        assert!((c14 - c10 - Vector3::new(0.3, 0.0, 0.0)).norm() < 1e-12);
        assert!(iso_cube_point("C15").is_none() && iso_cube_point("X1").is_none());
        assert_eq!(parse_point("0.5, -0.1,0.2").unwrap(), Vector3::new(0.5, -0.1, 0.2));
        assert!(parse_point("0.5,0.1").is_err() && parse_point("C0").is_err() && parse_point("nan,0,0").is_err());
    }

    #[test]
    fn task_sets_are_well_formed() {
        let set = bench_task_set();
        assert_eq!(set.len(), 14);
        for u in ['x', 'y', 'z'] {
            assert_eq!(set.iter().filter(|t| t.urdf == UR5 && t.direction == axis(u)).count(), 4);
        }
        let pairs = cube_pair_tasks('x');
        assert_eq!(pairs.len(), 182);
        assert!(pairs.iter().chain(&set).all(|t| t.from != t.to && iso_cube_point(t.to).is_some()));
    }
}

/// What the motion must end at besides the tip position that every stage plans to ([`Task::goal`]).
#[derive(Clone, Debug, Default, PartialEq)]
pub enum GoalKind {
    /// The tip position alone; the orientation is free (the paper's task).
    #[default]
    Position,
    /// The tip frame's orientation too, within `tolerance` (rad); `orientation` `None`: the start's.
    Pose { orientation: Option<Matrix3<f64>>, tolerance: f64 },
    /// A joint configuration (a teach pendant's, an IK service's, a MoveIt request's), reached exactly; the tip
    /// position is its forward kinematics.
    Joints(Vec<f64>),
}

impl GoalKind {
    /// The default orientation tolerance of a pose goal (rad): about 0.6°.
    pub const DEFAULT_ORIENTATION_TOLERANCE: f64 = 0.01;
    /// How far the last waypoint may be from a joint goal (rad or m, any joint): the planners end on it exactly.
    pub const JOINT_TOLERANCE: f64 = 1e-6;
}

/// A goal orientation given as a quaternion `X,Y,Z,W` (4 numbers, normalised) or roll, pitch, yaw `R,P,Y` (3
/// numbers, rad, fixed axes x then y then z, as URDF's `rpy`), or `start` (the start's orientation: `None`).
pub fn parse_orientation(text: &str) -> Result<Option<Matrix3<f64>>> {
    if text.trim() == "start" {
        return Ok(None);
    }
    let bad = || {
        Error::Invalid(format!("goal orientation '{text}' is neither X,Y,Z,W (quaternion), R,P,Y (rad) nor 'start'"))
    };
    let values: Vec<f64> =
        text.split(',').map(|s| s.trim().parse::<f64>()).collect::<std::result::Result<_, _>>().map_err(|_| bad())?;
    if !values.iter().all(|v| v.is_finite()) {
        return Err(bad());
    }
    match values.as_slice() {
        [x, y, z, w] => crate::spatial::rotation_from_quaternion([*x, *y, *z, *w])
            .map(Some)
            .ok_or_else(|| Error::Invalid(format!("goal orientation quaternion '{text}' has no length"))),
        [r, p, y] => Ok(Some(crate::spatial::rotation_from_rpy([*r, *p, *y]))),
        _ => Err(bad()),
    }
}

/// Where the motion starts.
#[derive(Clone, Debug)]
pub enum Start {
    Configuration(Vec<f64>),
    /// A tip position, turned into a configuration by plain CLIK.
    TipPosition(Vector3<f64>),
}

/// What to plan, as every stage sees it: the start candidates, the goal region, the RM direction and sense.
#[derive(Clone, Debug)]
pub struct Task {
    /// One configuration, or IK solutions of a start position (the planners choose among them the same way,
    /// `planning::start`).
    pub start_candidates: Vec<Vec<f64>>,
    pub goal: Vector3<f64>,
    /// Goal region radius (m).
    pub goal_tolerance: f64,
    /// The tip frame's goal orientation (world axes) and its tolerance (rad): a pose goal's, or a joint goal's
    /// forward kinematics (the stages that steer the tip reach the configuration through its pose).
    pub goal_orientation: Option<(Matrix3<f64>, f64)>,
    /// A joint goal: the last waypoint is this configuration.
    pub goal_joints: Option<Vec<f64>>,
    /// Unit RM direction in base axes.
    pub direction: Vector3<f64>,
    pub sense: crate::objective::RmSense,
    /// Joint-space paths inserted into the RRT* tree before planning (the chain's joints).
    pub seed_paths: Vec<crate::trajectory::JointTrajectory>,
    /// RRT*'s tip-sampling box; `None`: the box around start and goal tips, grown by 0.15 m.
    pub workspace: Option<(Vector3<f64>, Vector3<f64>)>,
}
