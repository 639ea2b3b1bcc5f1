//! rrtstar and rrtstar-rm: OMPL's RRT* (`rmplan::RRTstarRM`) in the C++ session, planning in the context's world.
//! rrtstar-rm, minimising, also seeds its tree with the clik-rm line and offers it as a second route, and spends a
//! third of its budget on short runs of rrtstar's own search, whose paths are more routes.

use std::time::Instant;

use nalgebra::Vector3;
use serde::Serialize;

use crate::clik::{ClikSettings, NullspaceSettings};
use crate::collision::MOTION_RESOLUTION;
use crate::error::{Error, Result};
use crate::ffi::bridge;
use crate::kinematics::{forward_kinematics, point_position};
use crate::objective::{ObjectiveSettings, RmSense};
use crate::planning::context::Context;
use crate::planning::options::{ObjectiveKind, RrtConfig, Sampler};
use crate::planning::planner::{clik_line, PlannerReport, Route, Solution};
use crate::planning::post::speed_limit::ContactDirection;
use crate::planning::start::choose_start;
use crate::planning::task::{GoalKind, Task};
use crate::trajectory::JointTrajectory;
use crate::workspace::Workspace;

/// What rrtstar-rm's line seed did.
#[derive(Clone, Debug, Serialize)]
pub struct LineSeedReport {
    /// Whether the clik-rm path was valid and seeded the tree.
    pub used: bool,
    /// RRT*'s cost of it: RRT*'s own path costs at most this (absent where it was not used).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub path_cost: Option<f64>,
    /// Why it was not used (the line is blocked, leaves the joint limits, ...): RRT* then planned alone.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub skipped_because: Option<String>,
    /// Cumulative RM of RRT*'s path and of the line, each post-processed (absent where that failed or the line
    /// was skipped), and "rrt", "rrt-run" (another run's path) or "line": the lowest, which the plan is.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub chosen: Option<&'static str>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rrt_cumulative_rm: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub line_cumulative_rm: Option<f64>,
}

impl LineSeedReport {
    /// Used, or skipped for this reason; nothing planned yet.
    fn new(skipped_because: Option<String>) -> LineSeedReport {
        LineSeedReport {
            used: skipped_because.is_none(),
            path_cost: None,
            skipped_because,
            chosen: None,
            rrt_cumulative_rm: None,
            line_cumulative_rm: None,
        }
    }
}

/// RRT*'s path and statistics.
pub struct RrtOutcome {
    pub path: Vec<Vec<f64>>,
    pub path_cost: f64,
    /// RRT*'s cost of each seed path (infinite where a seed did not reach the goal region in its tree).
    pub seed_costs: Vec<f64>,
    /// The other runs' exact paths (unwrapped as `path`), cheapest first is not implied.
    pub other_paths: Vec<Vec<Vec<f64>>>,
    pub report: PlannerReport,
}

/// rrtstar, rrtstar-rm: RRT*'s path, and where `line_seed` is on and the clik-rm line valid, the line too (it is
/// in the tree from the start; RRT*'s cost is not the cumulative RM over the timed waypoints, so both routes go
/// to post-processing and the choice). Measured on the held-out task set (BENCHMARKS.md, issue 6), seed and choice
/// bring the largest spread over seeds from 11.6% to 2.7% and lower the mean on every task.
pub fn solve(ctx: &Context, task: &Task, rrt: &RrtConfig, line_seed: bool, waypoints: usize) -> Result<Solution> {
    let t0 = Instant::now();
    let start = choose_start(ctx, &task.start_candidates, &task.goal, &|_| true)?.to_vec();
    let mut seed_paths = task.seed_paths.clone();
    let line = line_seed.then(|| clik_line::line(ctx, task, &start, waypoints));
    let line_report = match &line {
        None => None,
        Some(Ok(positions)) => {
            seed_paths.push(JointTrajectory { joint_names: ctx.model.joint_names(), positions: positions.clone() });
            Some(LineSeedReport::new(None))
        }
        // Planned as without the line seed.
        Some(Err(e)) => Some(LineSeedReport::new(Some(e.to_string()))),
    };
    let seeding_time_s = t0.elapsed().as_secs_f64();
    // With the line, the second run explores without it, from an RRT-Connect path (the session's): in a cage the
    // line crosses the shoulder singularity (14 kg along y), a tree seeded with it keeps it for the whole budget,
    // and a tree of its own finds a route that costs half as much (BENCHMARKS.md, issue 18).
    let line_used = matches!(line, Some(Ok(_)));
    // rrtstar-rm, minimising RM: a third of the budget goes to short runs of rrtstar's own search (tip path length,
    // plain CLIK samples), whose paths are more routes. In a cage or on a shelf the low-RM route is often in
    // another passage than the one the RM-seeded trees commit to; the choice then has it (BENCHMARKS.md, issue 18).
    let splittable = rrt.max_iterations.is_none_or(|i| i >= 3);
    let length = (rrt.rm_aware
        && rrt.objective == ObjectiveKind::ReflectedMass
        && task.sense == RmSense::Minimize
        && splittable)
        .then(|| length_run_config(rrt));
    let mut main = rrt.clone();
    if length.is_some() {
        main.time_limit = rrt.time_limit * (1.0 - LENGTH_RUN_SHARE);
        main.max_iterations = rrt.max_iterations.map(|i| i - length_run_iterations(i));
    }
    // A failure names the request's budget, not the RM runs' share of it.
    let mut outcome = solve_rrt_share(ctx, task, &main, rrt, &start, &seed_paths, line_used)?;
    // Where the length runs find nothing in their share, the plan is what the RM runs found.
    let length_outcome = length.and_then(|config| solve_rrt(ctx, task, &config, &start, &task.seed_paths, false).ok());
    if let Some(extra) = &length_outcome {
        outcome.report.planning_time_s += extra.report.planning_time_s;
        outcome.report.iterations += extra.report.iterations;
        outcome.report.connect_runs += extra.report.connect_runs;
    }
    outcome.report.planning_time_s += seeding_time_s;
    let mut routes = vec![Route { name: "rrt", paths: vec![outcome.path], path_cost: outcome.path_cost }];
    // rrtstar-rm: the other runs' paths compete too. The choice is by the cumulative RM of the timed plan, which
    // RRT*'s cost (RM per metre of tip travel) ranks differently where the arm turns its joints far for little tip
    // travel; in the cells a run that RRT*'s cost ranked second was the better plan (BENCHMARKS.md, issue 18).
    if rrt.rm_aware {
        for path in std::mem::take(&mut outcome.other_paths) {
            routes.push(Route { name: "rrt-run", paths: vec![path], path_cost: f64::NAN });
        }
    }
    if let Some(extra) = length_outcome {
        routes.push(Route { name: "rrt-length", paths: vec![extra.path], path_cost: f64::NAN });
        for path in extra.other_paths {
            routes.push(Route { name: "rrt-length", paths: vec![path], path_cost: f64::NAN });
        }
    }
    let mut report = outcome.report;
    if let (Some(Ok(positions)), Some(mut line_report)) = (line, line_report.clone()) {
        // The line is the last seed path.
        line_report.path_cost = outcome.seed_costs.last().copied();
        routes.push(Route {
            name: "line",
            paths: vec![positions],
            path_cost: line_report.path_cost.unwrap_or(f64::NAN),
        });
        report.line_seed = Some(line_report);
    } else {
        report.line_seed = line_report;
    }
    Ok(Solution { routes, report })
}

/// The share of rrtstar-rm's budget (time and iterations) that its path-length runs get, and how many they are:
/// measured on the UR5 cage and shelf cells (BENCHMARKS.md, issue 18), more short runs find more passages —
/// one run 0.92 × rrtstar's RM in the cage, two 0.84–0.87, three 0.83; half the budget instead of a third no
/// better.
const LENGTH_RUN_SHARE: f64 = 1.0 / 3.0;
const LENGTH_RUNS: u32 = 3;

/// The iterations of `total` (at least 3) that the length run gets: at least one, and the RM runs keep two.
fn length_run_iterations(total: u64) -> u64 {
    ((total as f64 * LENGTH_RUN_SHARE) as u64).clamp(1, total.saturating_sub(2).max(1))
}

/// rrtstar's search within rrtstar-rm's share for it: the tip-path-length cost (β = 1), CLIK samples without the
/// nullspace term, a random stream of its own, [`LENGTH_RUNS`] runs.
fn length_run_config(rrt: &RrtConfig) -> RrtConfig {
    RrtConfig {
        beta: 1.0,
        rm_aware: false,
        runs: LENGTH_RUNS,
        time_limit: rrt.time_limit * LENGTH_RUN_SHARE,
        max_iterations: rrt.max_iterations.map(length_run_iterations),
        seed: rrt.seed.wrapping_add(LENGTH_RUN_STREAM),
        ..rrt.clone()
    }
}

/// Offset of the length run's seed from the request's.
const LENGTH_RUN_STREAM: u64 = 7919;

/// The request of one RRT* session from `start`, with `seed_paths` in the tree (of the first run only where
/// `seeds_in_first_run_only`).
fn request(
    ctx: &Context,
    task: &Task,
    rrt: &RrtConfig,
    start: &[f64],
    seed_paths: &[JointTrajectory],
    seeds_in_first_run_only: bool,
) -> bridge::PlanRequest {
    let model = &*ctx.model;
    let mut ws = Workspace::new(model);
    forward_kinematics(model, &mut ws, start);
    let start_tip = point_position(&ws, &model.tip_point());
    let (lo, hi) = task.workspace.unwrap_or_else(|| {
        let margin = Vector3::repeat(0.15);
        (start_tip.inf(&task.goal) - margin, start_tip.sup(&task.goal) + margin)
    });
    let maximize = task.sense == RmSense::Maximize;
    let mut clik = ClikSettings::new(model);
    // With the cycle-time objective the sampler has no nullspace RM term: lowering RM along the start-to-goal
    // direction of the tip gave slower plans on 5 of 6 regions than plain CLIK samples (BENCHMARKS.md, issue 20).
    if rrt.rm_aware && rrt.objective != ObjectiveKind::CycleTime {
        clik = clik.with_nullspace(task.direction, task.sense);
    }
    let array3 = |v: &Vector3<f64>| [v.x, v.y, v.z];
    bridge::PlanRequest {
        start: start.to_vec(),
        goal_position: array3(&task.goal),
        goal_tolerance: if task.goal_joints.is_some() { GoalKind::JOINT_TOLERANCE } else { task.goal_tolerance },
        goal_joints: task.goal_joints.clone().unwrap_or_default(),
        // A joint goal is reached as a configuration, not through its pose.
        has_goal_orientation: task.goal_orientation.is_some() && task.goal_joints.is_none(),
        goal_orientation: task.goal_orientation.map_or([0.0; 9], |(r, _)| row_major(&r)),
        orientation_tolerance: task.goal_orientation.map_or(0.0, |(_, tolerance)| tolerance),
        objective: bridge::ObjectiveConfig {
            direction: array3(&task.direction),
            beta: rrt.beta,
            maximize,
            joint_weight: ObjectiveSettings::DEFAULT_JOINT_WEIGHT,
            auto_normalization: rrt.rm_normalization.is_none(),
            rm_offset: rrt.rm_normalization.map_or(0.0, |n| n.offset),
            rm_scale: rrt.rm_normalization.map_or(1.0, |n| n.scale),
            link: String::new(),
            point: [0.0; 3],
            rm_resolution: rrt.rm_resolution,
        },
        cycle_time: rrt.objective == ObjectiveKind::CycleTime,
        safe_time: safe_time_config(ctx, rrt),
        clik: bridge::ClikConfig {
            nullspace: clik.nullspace.is_some(),
            direction: array3(&task.direction),
            maximize,
            step: clik.nullspace.as_ref().map_or(0.0, |ns| ns.step),
            max_travel: clik.nullspace.as_ref().map_or(NullspaceSettings::DEFAULT_MAX_TRAVEL, |ns| ns.max_travel),
            tolerance: clik.tolerance,
            max_iterations: clik.max_iterations as u32,
            has_orientation: false,
            orientation: [0.0; 9],
        },
        time_limit: rrt.time_limit,
        max_iterations: rrt.max_iterations.unwrap_or(0),
        seed: rrt.seed,
        range: rrt.range,
        goal_bias: rrt.goal_bias,
        workspace_min: array3(&lo),
        workspace_max: array3(&hi),
        motion_resolution: MOTION_RESOLUTION,
        seed_paths: seed_paths.iter().flat_map(|p| p.positions.iter().flatten()).copied().collect(),
        seed_path_lengths: seed_paths.iter().map(|p| p.positions.len() as u64).collect(),
        path_length_objective: rrt.objective == ObjectiveKind::JointPathLength,
        uniform_sampler: rrt.sampler == Sampler::Uniform,
        runs: rrt.runs,
        seeds_in_first_run_only,
    }
}

/// The cycle-time objective's settings: the context's speed limits (with the request's scaling) and the
/// request's body region and contact direction (the region's name only when the objective is cycle-time).
pub(crate) fn safe_time_config(ctx: &Context, rrt: &RrtConfig) -> bridge::SafeTimeConfig {
    let fixed = match rrt.cycle_time_limit.map(|l| l.contact) {
        Some(ContactDirection::Fixed(u)) => Some([u.x, u.y, u.z]),
        _ => None,
    };
    bridge::SafeTimeConfig {
        velocity_limits: ctx.timing.max_velocity.clone(),
        region: rrt.cycle_time_limit.map_or(String::new(), |l| l.region.name.to_string()),
        fixed_contact: fixed.is_some(),
        contact_direction: fixed.unwrap_or([1.0, 0.0, 0.0]),
        resolution: rrt.rm_resolution,
    }
}

/// `r` row by row, as the bridge takes rotations.
pub fn row_major(r: &nalgebra::Matrix3<f64>) -> [f64; 9] {
    std::array::from_fn(|i| r[(i / 3, i % 3)])
}

/// One RRT* session in the context's world from `start`: its path (continuous joints unwrapped to continue from
/// the start) or the budget that ran out. `seed_paths` go into every run's tree, or only the first run's.
pub fn solve_rrt(
    ctx: &Context,
    task: &Task,
    rrt: &RrtConfig,
    start: &[f64],
    seed_paths: &[JointTrajectory],
    seeds_in_first_run_only: bool,
) -> Result<RrtOutcome> {
    solve_rrt_share(ctx, task, rrt, rrt, start, seed_paths, seeds_in_first_run_only)
}

/// [`solve_rrt`] within `rrt`, a share of the request's budget `whole`, which a failure names.
fn solve_rrt_share(
    ctx: &Context,
    task: &Task,
    rrt: &RrtConfig,
    whole: &RrtConfig,
    start: &[f64],
    seed_paths: &[JointTrajectory],
    seeds_in_first_run_only: bool,
) -> Result<RrtOutcome> {
    let joint_names = ctx.model.joint_names();
    for seed_path in seed_paths {
        seed_path.check_joints(&joint_names).map_err(|e| Error::Invalid(format!("seed path: {e}")))?;
    }
    let request = request(ctx, task, rrt, start, seed_paths, seeds_in_first_run_only);
    let bridge_error = |e: cxx::Exception| Error::Invalid(e.what().to_string());
    let mut session = bridge::new_planning_session(ctx.world.world(), &request).map_err(bridge_error)?;
    let result = session.pin_mut().solve().map_err(bridge_error)?;
    if !result.exact {
        let unit = if task.goal_joints.is_some() { "rad" } else { "m" };
        let closest = match result.goal_distance.is_finite() {
            true => format!(" (closest approach {:.4} {unit} from the goal)", result.goal_distance),
            false => String::new(),
        };
        // Name the budget that ran out.
        let budget = match (rrt.max_iterations, whole.max_iterations) {
            (Some(i), Some(all)) if result.iterations >= i => format!("{all} iterations"),
            // The session plans up to ten times its budget for a first solution (OMPL's way: solve, then
            // improve for the budget).
            _ => format!("{} s of planning, nor in ten times that for a first solution", whole.time_limit),
        };
        return Err(Error::Invalid(format!("no solution within {budget}{closest}")));
    }
    let dof = ctx.model.dof();
    let unwrapped = |flat: &[f64]| {
        let mut path: Vec<Vec<f64>> = flat.chunks(dof).map(<[f64]>::to_vec).collect();
        // OMPL wraps continuous joints into [-π, π]; the trajectory continues from the start as given.
        ctx.model.unwrap_path(start, &mut path);
        path
    };
    let path = unwrapped(&result.path);
    let mut other_paths = Vec::new();
    let mut offset = 0;
    for &states in &result.other_path_states {
        let end = offset + states as usize * dof;
        other_paths.push(unwrapped(&result.other_paths[offset..end]));
        offset = end;
    }
    Ok(RrtOutcome {
        path,
        path_cost: result.best_cost,
        seed_costs: result.seed_costs.iter().copied().collect(),
        other_paths,
        report: PlannerReport {
            planning_time_s: result.planning_time,
            first_solution_time_s: (result.first_solution_time >= 0.0).then_some(result.first_solution_time),
            beta: rrt.beta,
            iterations: result.iterations,
            tree_size: result.tree_size,
            connect_runs: result.connect_runs,
            ..PlannerReport::default()
        },
    })
}
