//! `clik-rm`: the paper's missing control-method baseline (Section V) — the tip follows the straight Cartesian
//! line from its start to the goal by CLIK, with the RM descent (or ascent) in the nullspace of J_v at every
//! waypoint, each solved from the one before. A local method: no search, no obstacle avoidance; a waypoint that
//! does not converge, a joint jump or a collision along the way is an error.

use nalgebra::Vector3;

use crate::clik::{self, ClikSettings, ClikWorkspace};
use crate::collision::CollisionChecker;
use crate::error::{Error, Result};
use crate::kinematics::{forward_kinematics, point_position};
use crate::objective::RmSense;
use crate::planning::context::Context;
use crate::planning::planner::{PlannerReport, Route, Solution};
use crate::planning::start::choose_start;
use crate::planning::task::Task;
use crate::robot::RobotModel;
use crate::workspace::Workspace;

/// Largest joint change between waypoints (rad or m): more is a jump to another IK branch, not a motion.
pub const MAX_JOINT_STEP: f64 = 0.6;

/// `waypoints` configurations along the straight tip line from `start`'s tip to `goal`.
pub fn straight_line_path(
    model: &RobotModel,
    start: &[f64],
    goal: &Vector3<f64>,
    direction: &Vector3<f64>,
    sense: RmSense,
    waypoints: usize,
    checker: &CollisionChecker,
) -> Result<Vec<Vec<f64>>> {
    let mut ws = Workspace::new(model);
    forward_kinematics(model, &mut ws, start);
    let from = point_position(&ws, &model.tip_point());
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
        let previous = path.last().expect("the start is there");
        clik::solve(model, &mut buffers, previous, &target, &settings, &mut q).ok_or_else(|| {
            Error::Invalid(format!(
                "clik-rm: CLIK does not reach waypoint {i} of the straight line to the goal (joint limits or \
                 reach in the way)"
            ))
        })?;
        if previous.iter().zip(&q).any(|(a, b)| (a - b).abs() > MAX_JOINT_STEP) {
            return Err(Error::Invalid(format!(
                "clik-rm: the arm jumps by more than {MAX_JOINT_STEP} rad at waypoint {i} of the straight line \
                 (a singularity on the way)"
            )));
        }
        path.push(q.clone());
    }
    if let Some((i, obstacle)) = checker.path_contact(&path)? {
        return Err(Error::Invalid(format!(
            "clik-rm: the straight line to the goal collides with {obstacle} between waypoints {i} and {}",
            i + 1
        )));
    }
    Ok(path)
}

/// The clik-rm path from `start` in the context's world.
pub fn line(ctx: &Context, task: &Task, start: &[f64], waypoints: usize) -> Result<Vec<Vec<f64>>> {
    straight_line_path(&ctx.model, start, &task.goal, &task.direction, task.sense, waypoints, &ctx.world)
}

/// clik-rm: the straight tip line by CLIK with nullspace RM descent, checked in the context's world.
pub fn solve(ctx: &Context, task: &Task, waypoints: usize) -> Result<Solution> {
    let t0 = std::time::Instant::now();
    let start = choose_start(ctx, &task.start_candidates, &task.goal, &|_| true)?.to_vec();
    let path = line(ctx, task, &start, waypoints)?;
    let report = PlannerReport { planning_time_s: t0.elapsed().as_secs_f64(), ..PlannerReport::default() };
    Ok(Solution { routes: vec![Route { name: "line", paths: vec![path], path_cost: f64::NAN }], report })
}
