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
use crate::planning::planner::{PlannerReport, Route};
use crate::planning::post::refine::RefineReport;
use crate::planning::post::speed_limit::SpeedProfile;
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
    pub mean_rm: f64,
    pub max_rm: f64,
    pub goal_error_m: f64,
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
    /// Time until RRT* found its first solution (s).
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
    pub path_cost: f64,
    /// The diffusion planners' batch: valid samples, goal correction, batch time.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub diffusion: Option<DiffusionReport>,
    /// RM and jerk before and after `--refine`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub refinement: Option<RefineReport>,
    /// hybrid: the seeds and which route won.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub hybrid: Option<HybridReport>,
    /// rrtstar-rm: whether the clik-rm path seeded RRT*, and which route the plan is.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub line_seed: Option<LineSeedReport>,
    /// `--region`: the permissible and the actual tip speed per waypoint, and the durations with and without it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub iso15066: Option<SpeedProfile>,
}

/// Who made the plan, for its record.
pub struct Origin<'a> {
    pub planner: &'static str,
    pub seed: u64,
    pub route: &'a Route,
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
        mean_rm: 0.0,
        max_rm: 0.0,
        goal_error_m: 0.0,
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
        path_cost: origin.route.path_cost,
        diffusion: report.diffusion.clone(),
        refinement: processed.refinement,
        hybrid: report.hybrid.clone(),
        line_seed: report.line_seed.clone(),
        iso15066: processed.iso15066,
    };
    set_trajectory(&mut plan, ctx, task, processed.trajectory)?;
    Ok(plan)
}

/// Put `trajectory` into `plan` with everything measured along it (RM profile, tip path, goal error, smoothness,
/// limit ratios).
pub fn set_trajectory(plan: &mut Plan, ctx: &Context, task: &Task, trajectory: TimedTrajectory) -> Result<()> {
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
    let last = tip_positions.last().copied().unwrap_or([f64::NAN; 3]);
    plan.goal_error_m = (Vector3::from(last) - task.goal).norm();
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
    plan.positions = trajectory.positions;
    plan.times = trajectory.times;
    Ok(())
}
