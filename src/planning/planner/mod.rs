//! The planner stage (OMPL's `Planner::solve`): one `solve` per planner, each returning a [`Solution`] of one or
//! more candidate routes and a report. Post-processing, the choice among routes and the evaluation are the
//! pipeline's (`planning::pipeline`), the same for every planner.

pub mod clik_line;
pub mod diffusion;
pub mod hybrid;
pub mod rrtstar;

use crate::error::Result;
use crate::planning::context::Context;
use crate::planning::options::{PlanConfig, PlannerConfig};
use crate::planning::task::Task;

use self::diffusion::DiffusionReport;
use self::hybrid::HybridReport;
use self::rrtstar::LineSeedReport;

/// One candidate route of a planner.
#[derive(Clone, Debug)]
pub struct Route {
    /// "rrt", "line", "seed" (hybrid's best sample alone) or "sample" (dm, dm-rm).
    pub name: &'static str,
    /// Joint paths to post-process, tried in order until one passes (a diffusion sample: a few of its waypoints
    /// for the smoothing spline, then all of them).
    pub paths: Vec<Vec<Vec<f64>>>,
    /// The planner's cost of the route (RRT*'s objective; NaN for planners without one).
    pub path_cost: f64,
}

/// What every planner reports beside its routes.
#[derive(Clone, Debug, Default)]
pub struct PlannerReport {
    pub planning_time_s: f64,
    /// Time until RRT* found its first solution (s).
    pub first_solution_time_s: Option<f64>,
    /// RRT*'s distance weight (0 for planners without RRT*).
    pub beta: f64,
    pub iterations: u64,
    pub tree_size: u64,
    /// RRT* runs whose tree was seeded with an RRT-Connect path (see `Plan::connect_runs`).
    pub connect_runs: u32,
    pub diffusion: Option<DiffusionReport>,
    pub line_seed: Option<LineSeedReport>,
    pub hybrid: Option<HybridReport>,
}

impl PlannerReport {
    /// The choice among the routes (each route's name and cumulative RM after post-processing, NaN where that
    /// failed: recorded as absent), recorded where the planner reports it.
    pub fn record_choice(&mut self, chosen: &'static str, routes: &[(&'static str, f64)]) {
        let rm_of = |name: &str| routes.iter().find(|(n, _)| *n == name).map(|(_, rm)| *rm).filter(|rm| rm.is_finite());
        if let Some(line) = self.line_seed.as_mut().filter(|_| routes.len() > 1) {
            line.rrt_cumulative_rm = rm_of("rrt");
            line.line_cumulative_rm = rm_of("line");
            line.chosen = Some(chosen);
        }
        if let Some(hybrid) = self.hybrid.as_mut() {
            hybrid.rrt_cumulative_rm = rm_of("rrt");
            hybrid.best_seed_cumulative_rm = rm_of("seed");
            hybrid.chosen = chosen;
        }
    }
}

/// A planner's result.
#[derive(Clone, Debug)]
pub struct Solution {
    /// Best first where the planner knows (the choice among them is by cumulative RM, the first on a tie).
    pub routes: Vec<Route>,
    pub report: PlannerReport,
}

/// Run the configured planner.
pub fn solve(ctx: &Context, task: &Task, config: &PlanConfig) -> Result<Solution> {
    let waypoints = config.post.waypoints;
    match &config.stage {
        PlannerConfig::Rrt { rrt, line_seed } => rrtstar::solve(ctx, task, rrt, *line_seed, waypoints),
        PlannerConfig::Diffusion(diffusion) => diffusion::solve(ctx, task, diffusion, waypoints),
        PlannerConfig::ClikLine { along_travel } => clik_line::solve(ctx, task, *along_travel, waypoints),
        PlannerConfig::Hybrid { diffusion, rrt, seeds } => hybrid::solve(ctx, task, diffusion, rrt, *seeds, waypoints),
    }
}
