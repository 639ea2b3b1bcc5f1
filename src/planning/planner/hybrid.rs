//! hybrid: the best DM-RM samples seed RRT*-RM, which refines them for its time budget. Its path and the best
//! seed on its own are both routes (smoothed, timed and refined by the pipeline), and the one with the better
//! cumulative RM is the plan: never worse than its best seed, in cumulative RM by that choice, in RRT*'s cost
//! because the seeds are in its tree from the start. Where no sample is valid (a scene the model was not trained
//! for), it plans as rrtstar-rm with the line seed, and its report says why.

use std::time::Instant;

use serde::Serialize;

use crate::error::{Error, Result};
use crate::objective::RmSense;
use crate::planning::context::Context;
use crate::planning::options::{DiffusionConfig, ObjectiveKind, RrtConfig};
use crate::planning::planner::diffusion::{batch, spline_nodes, EvaluatedSample, SPLINE_NODES};
use crate::planning::planner::rrtstar::{self, solve_rrt};
use crate::planning::planner::{Route, Solution};
use crate::planning::task::Task;
use crate::safe_time::SafeTimeObjective;
use crate::trajectory::JointTrajectory;

/// What the hybrid planner did.
#[derive(Clone, Debug, Serialize)]
pub struct HybridReport {
    /// Cumulative RM of each seed (the DM-RM samples, best first).
    pub seed_cumulative_rm: Vec<f64>,
    /// RRT*-RM's cost of each seed path that reached the goal region in its tree, in the seeds' order.
    pub seed_path_costs: Vec<f64>,
    /// The seeds (indices into `seed_cumulative_rm`, then the user's seed paths) that did not reach the goal
    /// region in the tree, so have no cost; absent when every seed did.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub seeds_off_goal: Vec<usize>,
    /// RRT*-RM's cost of its path (never above the cheapest seed's).
    pub rrt_path_cost: f64,
    /// Cumulative RM after smoothing, timing and refinement: of RRT*'s path, and of the best seed on its own
    /// (each absent where its post-processing failed).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rrt_cumulative_rm: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub best_seed_cumulative_rm: Option<f64>,
    /// "rrt" or "seed": the route with the better cumulative RM, which the plan is ("line" in a fallback).
    pub chosen: &'static str,
    /// Why the plan is RRT*-RM's alone (with the clik-rm line seed): no diffusion sample was valid in this scene.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fallback: Option<String>,
    pub diffusion_time_s: f64,
    pub rrt_time_s: f64,
}

pub fn solve(
    ctx: &Context,
    task: &Task,
    diffusion: &DiffusionConfig,
    rrt: &RrtConfig,
    seeds: usize,
    waypoints: usize,
) -> Result<Solution> {
    let t0 = Instant::now();
    let (start, outcome) = match batch(ctx, task, diffusion, waypoints) {
        Ok(batch) => batch,
        // The RRT* half can still plan: as rrtstar-rm, with the line seed, and the report says so.
        Err(Error::NoValidSample(why)) => return fallback(ctx, task, rrt, waypoints, why, t0),
        Err(e) => return Err(e),
    };
    let diffusion_time_s = t0.elapsed().as_secs_f64();
    let mut samples = outcome.report.samples.clone();
    // Best first; a stable sort keeps the batch's order among equals. With the cycle-time objective the seeds
    // are ranked by the time RRT* will cost them at, not by RM.
    match seed_times(ctx, rrt, &samples)? {
        Some(times) => {
            let mut ranked: Vec<(f64, _)> = times.into_iter().zip(samples).collect();
            ranked.sort_by(|a, b| a.0.total_cmp(&b.0));
            samples = ranked.into_iter().map(|(_, s)| s).collect();
        }
        None => samples.sort_by(|a, b| {
            match task.sense {
                RmSense::Minimize => a.cumulative_rm.partial_cmp(&b.cumulative_rm),
                RmSense::Maximize => b.cumulative_rm.partial_cmp(&a.cumulative_rm),
            }
            .unwrap_or(std::cmp::Ordering::Equal)
        }),
    }
    samples.truncate(seeds);
    let joint_names = ctx.model.joint_names();
    let dm_seeds =
        samples.iter().map(|s| JointTrajectory { joint_names: joint_names.clone(), positions: s.positions.clone() });
    let seed_paths: Vec<JointTrajectory> = dm_seeds.chain(task.seed_paths.iter().cloned()).collect();
    let t_rrt = Instant::now();
    let found = solve_rrt(ctx, task, rrt, &start, &seed_paths, false)?;
    let rrt_time_s = t_rrt.elapsed().as_secs_f64();
    let best = &samples[0];
    let seed_cost = found.seed_costs.first().copied().unwrap_or(f64::INFINITY);
    let routes = vec![
        Route { name: "rrt", paths: vec![found.path], path_cost: found.path_cost },
        // The best seed alone, as dm-rm post-processes it: the spline through a few of its waypoints, else all.
        Route {
            name: "seed",
            paths: vec![spline_nodes(&best.positions, SPLINE_NODES), best.positions.clone()],
            path_cost: seed_cost,
        },
    ];
    let mut report = found.report;
    report.hybrid = Some(HybridReport {
        seed_cumulative_rm: samples.iter().map(|s| s.cumulative_rm).collect(),
        seed_path_costs: found.seed_costs.iter().copied().filter(|c| c.is_finite()).collect(),
        seeds_off_goal: (0..found.seed_costs.len()).filter(|&k| !found.seed_costs[k].is_finite()).collect(),
        rrt_path_cost: found.path_cost,
        rrt_cumulative_rm: None,
        best_seed_cumulative_rm: None,
        chosen: "rrt",
        fallback: None,
        diffusion_time_s,
        rrt_time_s,
    });
    report.diffusion = Some(outcome.report);
    Ok(Solution { routes, report })
}

/// With the cycle-time objective, each sample's path cost under it (s); `None` for the other objectives.
fn seed_times(ctx: &Context, rrt: &RrtConfig, samples: &[EvaluatedSample]) -> Result<Option<Vec<f64>>> {
    if rrt.objective != ObjectiveKind::CycleTime {
        return Ok(None);
    }
    // The settings RRT*'s session gets, converted as the session converts them.
    let settings = crate::ffi::safe_time_settings(&ctx.model, &rrtstar::safe_time_config(ctx, rrt))?;
    let objective = SafeTimeObjective::new(ctx.model.clone(), settings)?;
    let path_time = |positions: &[Vec<f64>]| -> Result<f64> {
        positions.windows(2).map(|w| objective.motion_cost(&w[0], &w[1])).sum()
    };
    samples.iter().map(|s| path_time(&s.positions)).collect::<Result<Vec<_>>>().map(Some)
}

/// Hybrid without seeds: RRT*-RM with the line seed within the same budget (the batch's time counted in).
fn fallback(
    ctx: &Context,
    task: &Task,
    rrt: &RrtConfig,
    waypoints: usize,
    why: String,
    t0: Instant,
) -> Result<Solution> {
    let diffusion_time_s = t0.elapsed().as_secs_f64();
    let t_rrt = Instant::now();
    // The line is the low-RM route: the cycle-time objective plans without it (as rrtstar-rm does).
    let line_seed = rrt.objective != ObjectiveKind::CycleTime;
    let mut solution = rrtstar::solve(ctx, task, rrt, line_seed, waypoints)?;
    solution.report.planning_time_s += diffusion_time_s;
    solution.report.hybrid = Some(HybridReport {
        seed_cumulative_rm: Vec::new(),
        seed_path_costs: Vec::new(),
        seeds_off_goal: Vec::new(),
        rrt_path_cost: solution.routes[0].path_cost,
        rrt_cumulative_rm: None,
        best_seed_cumulative_rm: None,
        chosen: "rrt",
        fallback: Some(format!("{why}: planned as rrtstar-rm{}", if line_seed { " with the line seed" } else { "" })),
        diffusion_time_s,
        rrt_time_s: t_rrt.elapsed().as_secs_f64(),
    });
    Ok(solution)
}
