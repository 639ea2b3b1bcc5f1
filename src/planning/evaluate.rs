//! Evaluation (once per route, the same for every planner): the timed trajectory with everything measured along
//! it — the RM profile along the task's direction, the tip path, the goal error, smoothness, the limit ratios —
//! as the plan the command line, Python and bench write out.

use nalgebra::Vector3;
use serde::Serialize;

use crate::error::Result;
use crate::kinematics::point_position;
use crate::metrics::{limit_ratios, summed_squared_jerk};
use crate::objective::RmSense;
use crate::planning::context::Context;
use crate::planning::planner::diffusion::DiffusionReport;
use crate::planning::planner::hybrid::HybridReport;
use crate::planning::planner::rrtstar::LineSeedReport;
use crate::planning::planner::PlannerReport;
use crate::planning::post::motion::Motion;
use crate::planning::post::refine::RefineReport;
use crate::planning::post::refine_time::TimeRefineReport;
use crate::planning::post::speed_limit::SpeedProfile;
use crate::planning::post::time_optimal::TimingReport;
use crate::planning::post::timing::{Shape, TimedTrajectory};
use crate::planning::post::Processed;
use crate::planning::task::Task;
use crate::reflected_mass::{reflected_mass, RmOptions};
use crate::workspace::Workspace;

/// A planned, timed trajectory with its RM profile.
#[derive(Clone, Debug, Serialize)]
pub struct Plan {
    pub joint_names: Vec<String>,
    pub positions: Vec<Vec<f64>>,
    pub times: Vec<f64>,
    /// RM (kg) at each waypoint along the planning direction.
    pub rm: Vec<f64>,
    pub cumulative_rm: f64,
    /// RM averaged over the path's arc length in joint space (kg): the path's RM whatever its timing, where the
    /// cumulative RM (48 waypoints uniform in time) also weighs where the motion is slow.
    pub path_average_rm: f64,
    pub mean_rm: f64,
    pub max_rm: f64,
    pub goal_error_m: f64,
    /// With a pose or joint goal: the angle between the tip frame at the end and the goal orientation (rad).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub goal_orientation_error_rad: Option<f64>,
    /// With a joint goal: the largest joint difference between the last waypoint and the goal (rad or m).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub goal_joint_error: Option<f64>,
    /// Mean RM over the last 5 waypoints (where the paper's DM-RM loses its gains).
    pub last_five_mean_rm: f64,
    /// Smoothness: ∫ ‖joint jerk‖² dt of the timed trajectory (rad²/s⁵).
    pub summed_squared_jerk: f64,
    /// Trajectory duration (s).
    pub duration_s: f64,
    /// The largest joint speed and acceleration between the waypoints (finite differences, at rest at both
    /// ends), as fractions of the limits of `timing_limits`: ≤ 1 when the trajectory keeps them.
    pub max_velocity_ratio: f64,
    pub max_acceleration_ratio: f64,
    pub planning_time_s: f64,
    /// Time until RRT* found its first solution (s); absent for planners without RRT* or where none was found.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub first_solution_time_s: Option<f64>,
    pub planner: &'static str,
    pub tip_positions: Vec<[f64; 3]>,
    pub direction: [f64; 3],
    pub maximize: bool,
    pub beta: f64,
    pub seed: u64,
    /// "cubic-spline", or "linear" when the spline failed a check.
    pub shape: &'static str,
    /// The planner's own path (joint space) before smoothing.
    pub path_nodes: Vec<Vec<f64>>,
    pub iterations: u64,
    pub tree_size: u64,
    /// RRT* runs whose tree was seeded with an RRT-Connect path: RRT* had found no solution in its share of the
    /// budget, or (rrtstar-rm's second run) the run explores without the line seed (absent where none was).
    #[serde(skip_serializing_if = "is_zero")]
    pub connect_runs: u32,
    /// RRT*'s cost of its path; absent for the planners without RRT* and for a fallback path (rrtstar's other runs).
    #[serde(skip_serializing_if = "not_finite")]
    pub path_cost: f64,
    /// The diffusion planners' batch: valid samples, goal correction, batch time.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub diffusion: Option<DiffusionReport>,
    /// RM and jerk before and after `--refine`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub refinement: Option<RefineReport>,
    /// `--objective cycle-time --refine`: the duration within the permissible speed before and after.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub time_refinement: Option<TimeRefineReport>,
    /// hybrid: the seeds and which route won.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub hybrid: Option<HybridReport>,
    /// rrtstar-rm: whether the clik-rm path seeded RRT*, and which route the plan is.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub line_seed: Option<LineSeedReport>,
    /// Every route the planner gave, post-processed and scored as the choice compared them (where there were
    /// several): what the plan was chosen from.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub routes: Vec<RouteScore>,
    /// How the trajectory was timed, with its joint limits checked every millisecond on the continuous motion
    /// (absent after a fixed-time refinement, where only the waypoints' differences above are checked).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub timing: Option<TimingReport>,
    /// `--region`: the permissible and the actual tip speed per waypoint, and the durations with and without it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub iso15066: Option<SpeedProfile>,
    /// Joint velocities and accelerations at the waypoints, from the continuous motion (absent at the
    /// trapezoid's timing).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub velocities: Option<Vec<Vec<f64>>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub accelerations: Option<Vec<Vec<f64>>>,
    /// The continuous motion the waypoints are samples of: `--sample-rate` samples it at a controller's rate.
    #[serde(skip)]
    pub motion: Option<Motion>,
}

/// One route of the choice.
#[derive(Clone, Debug, Serialize)]
pub struct RouteScore {
    /// The planner's name for it: `rrt` (the best run's tree), `rrt-run` (another run's), `line`, `seed`, ...
    pub name: &'static str,
    /// The cumulative RM of its plan (with the cycle-time objective its duration, s); absent where its
    /// post-processing failed.
    pub score: Option<f64>,
    pub chosen: bool,
}

impl Plan {
    /// The time-optimal duration of the plan's path within its joint limits (s); NaN where it was not measured.
    pub fn time_optimal_duration_s(&self) -> f64 {
        self.timing.as_ref().map_or(f64::NAN, |t| t.time_optimal_duration_s)
    }

    /// The share of the duration at which some joint is at its speed or acceleration limit; NaN where it was not
    /// measured.
    pub fn at_limit_share(&self) -> f64 {
        self.timing.as_ref().map_or(f64::NAN, |t| t.at_limit_share)
    }
}

/// Numbers that are not finite are left out of the output (the brief: every number written is finite).
fn not_finite(value: &f64) -> bool {
    !value.is_finite()
}

fn is_zero(value: &u32) -> bool {
    *value == 0
}

/// Who made the plan, for its record.
pub struct Origin<'a> {
    pub planner: &'static str,
    pub seed: u64,
    /// The planner's cost of the path that was post-processed (NaN for a fallback path, whose cost the planner
    /// does not report).
    pub path_cost: f64,
    pub report: &'a PlannerReport,
}

/// The plan of a post-processed route.
pub fn evaluate(ctx: &Context, task: &Task, origin: &Origin, processed: Processed) -> Result<Plan> {
    let report = origin.report;
    let mut plan = Plan {
        joint_names: ctx.model.joint_names(),
        positions: Vec::new(),
        times: Vec::new(),
        rm: Vec::new(),
        cumulative_rm: 0.0,
        path_average_rm: 0.0,
        mean_rm: 0.0,
        max_rm: 0.0,
        goal_error_m: 0.0,
        goal_orientation_error_rad: None,
        goal_joint_error: None,
        last_five_mean_rm: 0.0,
        summed_squared_jerk: 0.0,
        duration_s: 0.0,
        max_velocity_ratio: 0.0,
        max_acceleration_ratio: 0.0,
        planning_time_s: report.planning_time_s,
        first_solution_time_s: report.first_solution_time_s,
        planner: origin.planner,
        tip_positions: Vec::new(),
        direction: [task.direction.x, task.direction.y, task.direction.z],
        maximize: task.sense == RmSense::Maximize,
        beta: report.beta,
        seed: origin.seed,
        shape: match processed.shape {
            Shape::CubicSpline => "cubic-spline",
            Shape::Linear => "linear",
        },
        path_nodes: processed.path_nodes,
        iterations: report.iterations,
        tree_size: report.tree_size,
        connect_runs: report.connect_runs,
        path_cost: origin.path_cost,
        diffusion: report.diffusion.clone(),
        refinement: processed.refinement,
        time_refinement: processed.time_refinement,
        hybrid: report.hybrid.clone(),
        line_seed: report.line_seed.clone(),
        routes: Vec::new(),
        iso15066: processed.iso15066,
        timing: processed.timing,
        velocities: None,
        accelerations: None,
        motion: None,
    };
    set_trajectory(&mut plan, ctx, task, processed.trajectory, processed.motion)?;
    check_goal(&plan, task)?;
    Ok(plan)
}

/// A route that does not end on its goal is no plan: every planner promises the goal within its tolerances (a
/// little slack for the smoothing's rounding).
fn check_goal(plan: &Plan, task: &Task) -> Result<()> {
    let slack = 1.0 + 1e-6;
    if let (Some(angle), Some((_, tolerance))) = (plan.goal_orientation_error_rad, task.goal_orientation) {
        if task.goal_joints.is_none() && angle > tolerance * slack {
            return Err(crate::error::Error::Invalid(format!(
                "the {} route ends {angle:.4} rad from the goal orientation (tolerance {tolerance} rad)",
                plan.planner
            )));
        }
    }
    if let Some(error) = plan.goal_joint_error {
        if error > crate::planning::task::GoalKind::JOINT_TOLERANCE * slack {
            return Err(crate::error::Error::Invalid(format!(
                "the {} route ends {error:.2e} rad from the goal configuration",
                plan.planner
            )));
        }
    }
    Ok(())
}

/// Put `trajectory` (the samples of `motion` where there is one) into `plan` with everything measured along it
/// (RM profile, tip path, goal error, smoothness, limit ratios, the waypoints' velocities and accelerations).
pub fn set_trajectory(
    plan: &mut Plan,
    ctx: &Context,
    task: &Task,
    trajectory: TimedTrajectory,
    motion: Option<Motion>,
) -> Result<()> {
    let model = &*ctx.model;
    let mut ws = Workspace::new(model);
    let tip = model.tip_point();
    let options = RmOptions::default();
    let mut rm = Vec::with_capacity(trajectory.positions.len());
    let mut tip_positions = Vec::with_capacity(trajectory.positions.len());
    for q in &trajectory.positions {
        rm.push(reflected_mass(model, &mut ws, q, &task.direction, &tip, &options)?.value);
        let p = point_position(&ws, &tip);
        tip_positions.push([p.x, p.y, p.z]);
    }
    let cumulative_rm: f64 = rm.iter().sum();
    plan.path_average_rm = path_average_rm(model, &mut ws, &trajectory.positions, &task.direction)?;
    let last = tip_positions.last().copied().unwrap_or([f64::NAN; 3]);
    plan.goal_error_m = (Vector3::from(last) - task.goal).norm();
    let end = trajectory.positions.last().expect("a trajectory has waypoints");
    crate::kinematics::forward_kinematics(model, &mut ws, end);
    let end_rotation = crate::kinematics::tip_pose(model, &ws).0;
    plan.goal_orientation_error_rad =
        task.goal_orientation.map(|(goal, _)| crate::spatial::rotation_angle(&goal, &end_rotation));
    plan.goal_joint_error = task
        .goal_joints
        .as_ref()
        .map(|goal| (0..goal.len()).map(|k| model.joint_difference(k, end[k], goal[k]).abs()).fold(0.0, f64::max));
    plan.last_five_mean_rm = rm[rm.len().saturating_sub(5)..].iter().sum::<f64>() / rm.len().min(5) as f64;
    plan.summed_squared_jerk = summed_squared_jerk(&trajectory.times, &trajectory.positions);
    (plan.max_velocity_ratio, plan.max_acceleration_ratio) =
        limit_ratios(&trajectory.times, &trajectory.positions, &ctx.timing.max_velocity, &ctx.timing.max_acceleration);
    plan.duration_s = trajectory.times.last().copied().unwrap_or(0.0);
    plan.mean_rm = cumulative_rm / rm.len() as f64;
    plan.max_rm = rm.iter().copied().fold(f64::MIN, f64::max);
    plan.cumulative_rm = cumulative_rm;
    plan.rm = rm;
    plan.tip_positions = tip_positions;
    (plan.velocities, plan.accelerations) = match &motion {
        Some(m) => {
            let (v, a) = m.derivatives_at(&trajectory.times);
            (Some(v), Some(a))
        }
        None => (None, None),
    };
    plan.motion = motion;
    plan.positions = trajectory.positions;
    plan.times = trajectory.times;
    Ok(())
}

/// Samples along the waypoints' polyline for [`path_average_rm`].
const PATH_AVERAGE_SAMPLES: usize = 200;

/// RM along `direction` averaged over the arc length of the polyline through `positions` (joint space), by the
/// trapezoidal rule on samples uniform in arc length; RM at the start where the path has no length.
pub fn path_average_rm(
    model: &crate::robot::RobotModel,
    ws: &mut Workspace,
    positions: &[Vec<f64>],
    direction: &Vector3<f64>,
) -> Result<f64> {
    let tip = model.tip_point();
    let options = RmOptions::default();
    let lengths: Vec<f64> = positions
        .windows(2)
        .map(|w| w[0].iter().zip(&w[1]).map(|(a, b)| (a - b) * (a - b)).sum::<f64>().sqrt())
        .collect();
    let total: f64 = lengths.iter().sum();
    if !(total > 0.0) {
        return Ok(reflected_mass(model, ws, &positions[0], direction, &tip, &options)?.value);
    }
    let mut q = vec![0.0; positions[0].len()];
    let (mut segment, mut start) = (0, 0.0);
    let mut sum = 0.0;
    for k in 0..=PATH_AVERAGE_SAMPLES {
        let s = total * k as f64 / PATH_AVERAGE_SAMPLES as f64;
        while segment + 1 < lengths.len() && start + lengths[segment] < s {
            start += lengths[segment];
            segment += 1;
        }
        let w = if lengths[segment] > 0.0 { ((s - start) / lengths[segment]).clamp(0.0, 1.0) } else { 0.0 };
        for (j, v) in q.iter_mut().enumerate() {
            *v = positions[segment][j] + w * (positions[segment + 1][j] - positions[segment][j]);
        }
        let weight = if k == 0 || k == PATH_AVERAGE_SAMPLES { 0.5 } else { 1.0 };
        sum += weight * reflected_mass(model, ws, &q, direction, &tip, &options)?.value;
    }
    Ok(sum / PATH_AVERAGE_SAMPLES as f64)
}
