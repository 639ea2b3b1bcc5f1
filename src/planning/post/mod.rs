//! Post-processing (MoveIt's response adapters): a chain of stages with one signature, each taking the route
//! as the stage before left it. The chain is built from the request once ([`chain`]) and run on every route.

pub mod refine;
pub mod speed_limit;
pub mod timing;

use crate::collision::MOTION_RESOLUTION;
use crate::error::{Error, Result};
use crate::planning::context::Context;
use crate::planning::options::PostConfig;
use crate::planning::task::Task;

use self::refine::{RefineReport, RefineSettings};
use self::speed_limit::{time_with_speed_limit, SpeedLimit, SpeedProfile};
use self::timing::{Shape, TimedTrajectory};

/// One post-processing stage.
#[derive(Clone, Debug, PartialEq)]
pub enum Stage {
    /// The natural cubic spline through the planner's path (the polyline where it fails a check), timed and
    /// resampled at the output's waypoints.
    SmoothAndTime { waypoints: usize },
    /// The RM-aware refinement of the timed trajectory (`refine`).
    Refine,
    /// The final path through all its waypoints, timed again within the ISO/TS 15066 permissible speed.
    SpeedLimit(SpeedLimit),
}

/// A route as the stages leave it.
#[derive(Clone, Debug)]
pub struct Processed {
    /// The planner's joint path this came from.
    pub path_nodes: Vec<Vec<f64>>,
    pub trajectory: TimedTrajectory,
    pub shape: Shape,
    pub refinement: Option<RefineReport>,
    pub iso15066: Option<SpeedProfile>,
}

/// The stages of a request, in order.
pub fn chain(post: &PostConfig) -> Vec<Stage> {
    let mut stages = vec![Stage::SmoothAndTime { waypoints: post.waypoints }];
    if post.refine {
        stages.push(Stage::Refine);
    }
    if let Some(limit) = &post.speed_limit {
        stages.push(Stage::SpeedLimit(*limit));
    }
    stages
}

impl Stage {
    /// Apply the stage: every stage but the first starts from a timed trajectory.
    pub fn apply(&self, ctx: &Context, task: &Task, route: Processed) -> Result<Processed> {
        let mut route = route;
        match self {
            Stage::SmoothAndTime { waypoints } => {
                let (trajectory, shape) = timing::smooth_and_time(
                    &route.path_nodes,
                    &ctx.lower,
                    &ctx.upper,
                    &ctx.timing,
                    *waypoints,
                    MOTION_RESOLUTION,
                    &mut |q: &[f64]| ctx.is_valid(q),
                )?;
                (route.trajectory, route.shape) = (trajectory, shape);
            }
            Stage::Refine => {
                let (refined, report) = refined(ctx, task, &route.trajectory)?;
                route.trajectory = refined;
                route.refinement = Some(report);
            }
            Stage::SpeedLimit(limit) => {
                let (timed, profile) = speed_limited(ctx, &route.trajectory.positions, limit)?;
                route.trajectory = timed;
                route.iso15066 = Some(profile);
            }
        }
        Ok(route)
    }
}

/// `trajectory` refined for the task (the times fixed), checked in the context's world.
pub fn refined(ctx: &Context, task: &Task, trajectory: &TimedTrajectory) -> Result<(TimedTrajectory, RefineReport)> {
    let settings = RefineSettings::new(task.direction, task.sense, task.goal, task.goal_tolerance);
    refine::refine(&ctx.model, trajectory, &ctx.timing, &settings, &mut |q: &[f64]| ctx.is_valid(q))
}

/// The path through all of `positions`, smoothed and timed again within the joint limits and the permissible speed
/// of `limit`, resampled at as many waypoints.
pub fn speed_limited(
    ctx: &Context,
    positions: &[Vec<f64>],
    limit: &SpeedLimit,
) -> Result<(TimedTrajectory, SpeedProfile)> {
    let mut is_valid = |q: &[f64]| ctx.is_valid(q);
    let (curve, shape) = timing::smooth(positions, &ctx.lower, &ctx.upper, MOTION_RESOLUTION, &mut is_valid)?;
    time_with_speed_limit(&ctx.model, &curve, shape, &ctx.timing, limit, positions.len())
}

/// Run `stages` on a planner path.
pub fn run(ctx: &Context, task: &Task, stages: &[Stage], path_nodes: Vec<Vec<f64>>) -> Result<Processed> {
    let empty = TimedTrajectory { positions: Vec::new(), times: Vec::new() };
    let mut route = Processed { path_nodes, trajectory: empty, shape: Shape::Linear, refinement: None, iso15066: None };
    for stage in stages {
        route = stage.apply(ctx, task, route)?;
    }
    Ok(route)
}

/// Run `stages` on the first of `paths` that passes them all; the last failure where none does.
pub fn run_first(ctx: &Context, task: &Task, stages: &[Stage], paths: &[Vec<Vec<f64>>]) -> Result<Processed> {
    let mut failure = Error::Invalid("the planner gave no path".into());
    for path in paths {
        match run(ctx, task, stages, path.clone()) {
            Ok(route) => return Ok(route),
            Err(e) => failure = e,
        }
    }
    Err(failure)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::iso15066::BODY_REGIONS;
    use crate::planning::post::speed_limit::ContactDirection;

    #[test]
    fn the_chain_smooths_and_times_first_then_refines_then_limits_the_speed() {
        let plain = PostConfig { waypoints: 48, refine: false, speed_limit: None };
        assert_eq!(chain(&plain), [Stage::SmoothAndTime { waypoints: 48 }]);
        let limit = SpeedLimit { region: BODY_REGIONS[0], contact: ContactDirection::Motion };
        let all = PostConfig { waypoints: 20, refine: true, speed_limit: Some(limit) };
        assert_eq!(chain(&all), [Stage::SmoothAndTime { waypoints: 20 }, Stage::Refine, Stage::SpeedLimit(limit)]);
    }
}
