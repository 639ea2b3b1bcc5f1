//! `clik-rm`: the paper's missing control-method baseline (Section V) — the tip follows the straight Cartesian
//! line from its start to the goal by CLIK, with the RM descent (or ascent) in the nullspace of J_v at every
//! waypoint, each solved from the one before. A local method: no search, no obstacle avoidance; a waypoint that
//! does not converge, a joint jump or a collision along the way is an error.
//!
//! With a pose goal the tip frame turns along the line too (spherical interpolation from the start's orientation
//! to the goal's) and CLIK solves position and orientation (6-D: the nullspace RM term acts only where the arm is
//! redundant). A joint goal is steered to as its pose; the remaining joint difference at the end (the nullspace
//! of a redundant arm, the orientation tolerance) is blended in along the path, or, where it is more than a small
//! motion (another IK branch), the line is refused.

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};

use crate::clik::{self, ClikSettings, ClikWorkspace};
use crate::collision::CollisionChecker;
use crate::error::{Error, Result};
use crate::kinematics::{forward_kinematics, point_position, tip_pose};
use crate::objective::RmSense;
use crate::planning::context::Context;
use crate::planning::planner::{PlannerReport, Route, Solution};
use crate::planning::start::choose_start;
use crate::planning::task::Task;
use crate::robot::RobotModel;
use crate::workspace::Workspace;

/// Largest joint change between waypoints (rad or m): more is a jump to another IK branch, not a motion.
pub const MAX_JOINT_STEP: f64 = 0.6;

/// The most a line may end away from a joint goal (rad or m, any joint) and still be blended onto it.
pub const MAX_JOINT_GOAL_BLEND: f64 = 0.6;

/// Where the line ends besides its position.
#[derive(Clone, Copy, Debug, Default)]
pub struct LineEnd<'a> {
    /// The tip frame's orientation at the goal (world axes).
    pub orientation: Option<&'a Matrix3<f64>>,
    /// The configuration the last waypoint must be.
    pub joints: Option<&'a [f64]>,
}

/// `waypoints` configurations along the straight tip line from `start`'s tip to `goal`.
#[allow(clippy::too_many_arguments)]
pub fn straight_line_path(
    model: &RobotModel,
    start: &[f64],
    goal: &Vector3<f64>,
    end: LineEnd,
    direction: &Vector3<f64>,
    sense: RmSense,
    waypoints: usize,
    checker: &CollisionChecker,
) -> Result<Vec<Vec<f64>>> {
    let mut ws = Workspace::new(model);
    forward_kinematics(model, &mut ws, start);
    let from = point_position(&ws, &model.tip_point());
    // Shepperd's exact conversion: nalgebra's iterative `from_matrix` starts at the identity and stalls on a
    // rotation half a turn from it.
    let quaternion = |r: &Matrix3<f64>| UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*r));
    let turn = end.orientation.map(|goal_rotation| (quaternion(&tip_pose(model, &ws).0), quaternion(goal_rotation)));
    let mut settings = ClikSettings::new(model).with_nullspace(*direction, sense);
    if let Some(ns) = settings.nullspace.as_mut() {
        // Per waypoint the descent moves the arm a little; over the line it adds up.
        ns.max_travel = 0.1;
    }
    let mut buffers = ClikWorkspace::new(model);
    let mut path = vec![start.to_vec()];
    let mut q = vec![0.0; model.dof()];
    for i in 1..waypoints {
        let s = i as f64 / (waypoints - 1) as f64;
        let target = from + (goal - from) * s;
        if let Some((a, b)) = &turn {
            settings.orientation = Some(*a.slerp(b, s).to_rotation_matrix().matrix());
        }
        let previous = path.last().expect("the start is there");
        clik::solve(model, &mut buffers, previous, &target, &settings, &mut q).ok_or_else(|| {
            Error::Invalid(format!(
                "clik-rm: CLIK does not reach waypoint {i} of the straight line to the goal (joint limits or \
                 reach in the way)"
            ))
        })?;
        if previous.iter().zip(&q).any(|(a, b)| (a - b).abs() > MAX_JOINT_STEP) {
            return Err(Error::Invalid(if waypoints <= 8 {
                format!(
                    "clik-rm: the arm moves more than {MAX_JOINT_STEP} rad between waypoints {} and {i}: {waypoints} \
                     waypoints are too few for this line (--waypoints)",
                    i - 1
                )
            } else {
                format!(
                    "clik-rm: the arm jumps by more than {MAX_JOINT_STEP} rad at waypoint {i} of the straight line \
                     (a singularity on the way)"
                )
            }));
        }
        path.push(q.clone());
    }
    if let Some(goal_q) = end.joints {
        blend_onto(model, &mut path, goal_q)?;
    }
    if let Some((i, obstacle)) = checker.path_contact(&path)? {
        return Err(Error::Invalid(format!(
            "clik-rm: the straight line to the goal collides with {obstacle} between waypoints {i} and {}",
            i + 1
        )));
    }
    Ok(path)
}

/// Make `path` end exactly at `goal_q`: the difference at its end added in proportion to the joint travel so far,
/// so the start stays and the motion stays smooth; refused when the difference is more than a small motion.
pub fn blend_onto(model: &RobotModel, path: &mut [Vec<f64>], goal_q: &[f64]) -> Result<()> {
    let last = path.last().expect("a path has a start").clone();
    let difference: Vec<f64> = (0..goal_q.len()).map(|k| model.joint_difference(k, last[k], goal_q[k])).collect();
    let largest = difference.iter().fold(0.0_f64, |m, d| m.max(d.abs()));
    if largest > MAX_JOINT_GOAL_BLEND {
        return Err(Error::Invalid(format!(
            "the path ends {largest:.3} rad from the joint goal in some joint (another IK solution of the goal's \
             pose); plan a joint goal with rrtstar or rrtstar-rm"
        )));
    }
    let travel: Vec<f64> = std::iter::once(0.0)
        .chain(path.windows(2).scan(0.0, |total, w| {
            *total += model.joint_distance(&w[0], &w[1]);
            Some(*total)
        }))
        .collect();
    let whole = travel.last().copied().unwrap_or(0.0);
    let count = path.len();
    for (i, q) in path.iter_mut().enumerate().skip(1) {
        // By travel, or by index where the path does not move.
        let share = if whole > 0.0 { travel[i] / whole } else { i as f64 / (count - 1) as f64 };
        for (v, d) in q.iter_mut().zip(&difference) {
            *v += share * d;
        }
    }
    if let Some(end) = path.last_mut() {
        end.copy_from_slice(goal_q);
    }
    if path.iter().any(|q| !model.within_limits(q)) {
        return Err(Error::Invalid("the path blended onto the joint goal leaves the joint limits".into()));
    }
    Ok(())
}

/// The clik-rm path from `start` in the context's world.
pub fn line(ctx: &Context, task: &Task, start: &[f64], waypoints: usize) -> Result<Vec<Vec<f64>>> {
    let end =
        LineEnd { orientation: task.goal_orientation.as_ref().map(|(r, _)| r), joints: task.goal_joints.as_deref() };
    straight_line_path(&ctx.model, start, &task.goal, end, &task.direction, task.sense, waypoints, &ctx.world)
}

/// clik-rm: the straight tip line by CLIK with nullspace RM descent, checked in the context's world; with
/// `along_travel` the descent lowers RM along the line's direction (the cycle-time objective: the tip moves
/// along it, so that is the contact direction whose RM sets the permissible speed at every waypoint).
pub fn solve(ctx: &Context, task: &Task, along_travel: bool, waypoints: usize) -> Result<Solution> {
    let t0 = std::time::Instant::now();
    let start = choose_start(ctx, &task.start_candidates, &task.goal, &|_| true)?.to_vec();
    let path = if along_travel {
        let mut ws = Workspace::new(&ctx.model);
        forward_kinematics(&ctx.model, &mut ws, &start);
        let travel = task.goal - point_position(&ws, &ctx.model.tip_point());
        let Some(direction) = travel.try_normalize(1e-9) else {
            return Err(Error::Invalid("clik-rm: the tip is at the goal already: no line to move along".into()));
        };
        line(ctx, &Task { direction, ..task.clone() }, &start, waypoints)?
    } else {
        line(ctx, task, &start, waypoints)?
    };
    let report = PlannerReport { planning_time_s: t0.elapsed().as_secs_f64(), ..PlannerReport::default() };
    Ok(Solution { routes: vec![Route { name: "line", paths: vec![path], path_cost: f64::NAN }], report })
}
