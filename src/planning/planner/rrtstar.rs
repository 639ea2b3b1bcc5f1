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
    let rm_started = Instant::now();
    let rm_outcome = solve_rrt_share(ctx, task, &main, rrt, &start, &seed_paths, line_used);
    let rm_time_s = rm_started.elapsed().as_secs_f64();
    // Where the length runs find nothing in their share, the plan is what the RM runs found.
    let length_outcome = length.and_then(|config| solve_rrt(ctx, task, &config, &start, &task.seed_paths, false).ok());
    let (mut routes, mut report, seed_costs) =
        rrt_routes(rm_outcome, rm_time_s, length_outcome, rrt.rm_aware, rrt.beta)?;
    report.planning_time_s += seeding_time_s;
    if let (Some(Ok(positions)), Some(mut line_report)) = (line, line_report.clone()) {
        // The line is the last seed path (absent where the RM runs failed).
        line_report.path_cost = seed_costs.last().copied();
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

/// `path`'s last state moved onto the tip goal where RRT* stopped short of it: OMPL's goal region takes any state
/// within the goal tolerance (5 mm by default), and a steered state that lands inside it ends the path there
/// rather than a goal sample (Panda passage 14, seed 3: 4.6 mm from the goal position; BENCHMARKS.md, issue 18).
/// Plain CLIK from that state to the goal (and its orientation), kept where the last motion to it is
/// collision-free; otherwise the path stays as it is, within the tolerance. A joint goal is reached exactly.
fn settle_on_goal(ctx: &Context, task: &Task, path: &mut [Vec<f64>]) {
    let [.., previous, last] = path else { return };
    if task.goal_joints.is_some() {
        return;
    }
    let model = &*ctx.model;
    let mut settings = ClikSettings::new(model);
    settings.orientation = task.goal_orientation.map(|(r, _)| r);
    let mut ws = Workspace::new(model);
    forward_kinematics(model, &mut ws, last);
    let position_error = (point_position(&ws, &settings.point) - task.goal).norm();
    let orientation_error = settings
        .orientation
        .map_or(0.0, |goal| crate::spatial::rotation_angle(&goal, &crate::kinematics::tip_pose(model, &ws).0));
    if position_error <= settings.tolerance && orientation_error <= settings.orientation_tolerance {
        return;
    }
    let mut q = vec![0.0; model.dof()];
    let mut buffers = crate::clik::ClikWorkspace::new(model);
    if crate::clik::solve(model, &mut buffers, last, &task.goal, &settings, &mut q).is_none() {
        return;
    }
    if ctx.is_valid(&q) && matches!(ctx.world.motion_contact(previous, &q, &mut Vec::new()), Ok(None)) {
        last.copy_from_slice(&q);
    }
}

/// The routes of the RRT* runs, their report and RRT*'s costs of the seed paths: the RM runs' best path ("rrt"),
/// rrtstar-rm's other runs ("rrt-run"), the length runs' paths ("rrt-length"). Where the RM runs found nothing and
/// the length runs did (Panda passage 13, seed 3: the RM runs found nothing in four tries, BENCHMARKS.md, issue
/// 18), the length runs' paths alone; the report then counts the RM runs' time (`rm_time_s`) but not their
/// iterations, which a failed session does not return, and keeps the request's `beta`.
fn rrt_routes(
    rm: Result<RrtOutcome>,
    rm_time_s: f64,
    length: Option<RrtOutcome>,
    rm_aware: bool,
    beta: f64,
) -> Result<(Vec<Route>, PlannerReport, Vec<f64>)> {
    let route = |name, path| Route { name, paths: vec![path], path_cost: f64::NAN };
    let length_routes =
        |o: RrtOutcome| std::iter::once(o.path).chain(o.other_paths).map(move |p| route("rrt-length", p));
    match (rm, length) {
        (Err(e), None) => Err(e),
        (Err(_), Some(mut length)) => {
            let mut report = std::mem::take(&mut length.report);
            report.planning_time_s += rm_time_s;
            report.beta = beta;
            Ok((length_routes(length).collect(), report, Vec::new()))
        }
        (Ok(rm), length) => {
            let RrtOutcome { path, path_cost, seed_costs, other_paths, mut report } = rm;
            let mut routes = vec![Route { name: "rrt", paths: vec![path], path_cost }];
            // rrtstar-rm: the other runs' paths compete too. The choice is by the cumulative RM of the timed plan,
            // which RRT*'s cost (RM per metre of tip travel) ranks differently where the arm turns its joints far
            // for little tip travel; in the cells a run that RRT*'s cost ranked second was the better plan
            // (BENCHMARKS.md, issue 18). rrtstar keeps them as fallbacks of its one route, tried only where its
            // path fails the post-processing: RRT* checks its motions every 0.02 rad, the output every 0.005 rad,
            // and a path can touch an obstacle in between (UR5 shelf 17, seed 3: "neither the smoothed nor the
            // piecewise-linear path is valid").
            if rm_aware {
                routes.extend(other_paths.into_iter().map(|p| route("rrt-run", p)));
            } else {
                routes[0].paths.extend(other_paths);
            }
            if let Some(extra) = length {
                report.planning_time_s += extra.report.planning_time_s;
                report.iterations += extra.report.iterations;
                report.connect_runs += extra.report.connect_runs;
                routes.extend(length_routes(extra));
            }
            Ok((routes, report, seed_costs))
        }
    }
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
    let mut path = unwrapped(&result.path);
    settle_on_goal(ctx, task, &mut path);
    let mut other_paths = Vec::new();
    let mut offset = 0;
    for &states in &result.other_path_states {
        let end = offset + states as usize * dof;
        let mut other = unwrapped(&result.other_paths[offset..end]);
        settle_on_goal(ctx, task, &mut other);
        other_paths.push(other);
        offset = end;
    }
    Ok(RrtOutcome {
        path,
        path_cost: result.best_cost,
        seed_costs: result.seed_costs.to_vec(),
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

#[cfg(test)]
mod tests {
    use super::*;

    fn outcome(first: f64, others: usize, iterations: u64) -> RrtOutcome {
        RrtOutcome {
            path: vec![vec![first; 2]; 3],
            path_cost: first,
            seed_costs: vec![first + 1.0],
            other_paths: (0..others).map(|k| vec![vec![first + k as f64 + 1.0; 2]; 3]).collect(),
            report: PlannerReport { planning_time_s: 0.5, beta: 1.0, iterations, ..PlannerReport::default() },
        }
    }

    fn names(routes: &[Route]) -> Vec<&'static str> {
        routes.iter().map(|r| r.name).collect()
    }

    #[test]
    fn every_run_is_a_route_and_the_budget_is_counted_once() {
        let (routes, report, seed_costs) =
            rrt_routes(Ok(outcome(1.0, 1, 300)), 0.6, Some(outcome(5.0, 2, 100)), true, 0.2).unwrap();
        assert_eq!(names(&routes), ["rrt", "rrt-run", "rrt-length", "rrt-length", "rrt-length"]);
        assert_eq!(routes[0].path_cost, 1.0);
        assert!(routes[1..].iter().all(|r| r.path_cost.is_nan()));
        assert_eq!(routes[2].paths[0][0][0], 5.0);
        assert_eq!((report.iterations, report.planning_time_s, report.beta), (400, 1.0, 1.0));
        assert_eq!(seed_costs, [2.0]);
        // rrtstar keeps its other runs' paths to itself: fallbacks of its route, after its own path.
        let (routes, ..) = rrt_routes(Ok(outcome(1.0, 2, 300)), 0.6, None, false, 1.0).unwrap();
        assert_eq!(names(&routes), ["rrt"]);
        let firsts: Vec<f64> = routes[0].paths.iter().map(|p| p[0][0]).collect();
        assert_eq!(firsts, [1.0, 2.0, 3.0]);
    }

    #[test]
    fn a_path_that_stops_short_of_the_goal_is_settled_on_it() {
        use crate::planning::context::ContextSpec;
        use crate::planning::task::PAPER_START;
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let spec = ContextSpec {
            urdf: root.join("robots/ur5.urdf"),
            scene: Some(root.join("robots/ur5_paper_scene.json")),
            ..ContextSpec::default()
        };
        let ctx = Context::load(&spec).unwrap();
        let model = &*ctx.model;
        let tip_of = |q: &[f64]| {
            let mut ws = Workspace::new(model);
            forward_kinematics(model, &mut ws, q);
            (point_position(&ws, &model.tip_point()), crate::kinematics::tip_pose(model, &ws).0)
        };
        let (tip, rotation) = tip_of(&PAPER_START);
        let mut previous = PAPER_START.to_vec();
        previous[0] -= 0.05;
        // The path ends 3 mm short of the goal, within the 5 mm goal region.
        let goal = tip + Vector3::new(0.003, 0.0, 0.0);
        let mut task = Task {
            start_candidates: vec![previous.clone()],
            goal,
            goal_tolerance: 0.005,
            goal_orientation: Some((rotation, 0.01)),
            goal_joints: None,
            direction: Vector3::x(),
            sense: RmSense::Minimize,
            seed_paths: Vec::new(),
            workspace: None,
        };
        for orientation in [true, false] {
            task.goal_orientation = orientation.then_some((rotation, 0.01));
            let mut path = vec![previous.clone(), PAPER_START.to_vec()];
            settle_on_goal(&ctx, &task, &mut path);
            assert_eq!(path[0], previous);
            let (end, end_rotation) = tip_of(&path[1]);
            assert!((end - goal).norm() <= 1e-4, "{}", (end - goal).norm());
            if orientation {
                assert!(crate::spatial::rotation_angle(&rotation, &end_rotation) <= 1e-3);
            }
        }
        // A joint goal is the planner's to reach exactly: the path is left as it is.
        task.goal_joints = Some(PAPER_START.to_vec());
        let mut path = vec![previous.clone(), PAPER_START.to_vec()];
        settle_on_goal(&ctx, &task, &mut path);
        assert_eq!(path[1], PAPER_START.to_vec());
    }

    #[test]
    fn the_length_runs_make_the_plan_where_the_rm_runs_found_nothing() {
        let failed = || Err(Error::Invalid("no solution within 0.9 s".into()));
        let (routes, report, seed_costs) = rrt_routes(failed(), 0.25, Some(outcome(5.0, 1, 100)), true, 0.2).unwrap();
        assert_eq!(names(&routes), ["rrt-length", "rrt-length"]);
        assert!(routes.iter().all(|r| r.path_cost.is_nan()));
        // The RM runs' time counts; the plan's beta is the request's.
        assert_eq!((report.iterations, report.planning_time_s, report.beta), (100, 0.75, 0.2));
        assert!(seed_costs.is_empty());
        // Without a length run's path the RM runs' failure is the plan's.
        let error = rrt_routes(failed(), 0.6, None, true, 0.2).err().unwrap();
        assert_eq!(error.to_string(), Error::Invalid("no solution within 0.9 s".into()).to_string());
    }
}
