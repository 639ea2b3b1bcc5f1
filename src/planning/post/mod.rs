//! Post-processing (MoveIt's response adapters): a chain of stages with one signature, each taking the route
//! as the stage before left it. The chain is built from the request once ([`chain`]) and run on every route.

pub mod bump_descent;
pub mod cma_search;
pub mod goal_projection;
pub mod jerk_limit;
pub mod motion;
pub mod refine;
pub mod refine_time;
pub mod shortcut;
pub mod speed_limit;
pub mod time_optimal;
pub mod timing;

use crate::collision::{MOTION_RESOLUTION, OUTPUT_RESOLUTION};
use crate::error::{Error, Result};
use crate::planning::context::Context;
use crate::planning::options::{PostConfig, TimingMethod};
use crate::planning::post::motion::Motion;
use crate::planning::task::Task;

use self::cma_search::{CmaSearch, GoalProjection};
use self::goal_projection::GoalProjector;
use self::refine::{RefineReport, RefineSettings};
use self::refine_time::TimeRefineReport;
use self::speed_limit::{time_with_speed_limit, SpeedLimit, SpeedProfile};
use self::time_optimal::TimingReport;
use self::timing::{Shape, TimedTrajectory};

/// One post-processing stage.
#[derive(Clone, Debug, PartialEq)]
pub enum Stage {
    /// With the cycle-time objective: the planner's path with nodes dropped while the spline through the rest
    /// stays collision-free and its duration within the permissible speed of the limit shortens (a shortcut
    /// judged at the timing the plan runs).
    Shortcut(SpeedLimit),
    /// The natural cubic spline through the planner's path (the polyline where it fails a check), timed (by
    /// default time-optimally) and resampled at the output's waypoints.
    SmoothAndTime { waypoints: usize, timing: TimingMethod },
    /// The RM-aware refinement of the timed trajectory (`refine`); at time-optimal timing the refined path is
    /// re-timed inside its loop, so that the RM it reports is the RM at that timing.
    Refine { timing: TimingMethod, max_slowdown: f64, search: Search },
    /// The time-optimal motion re-timed within the context's jerk limits too (`jerk_limit`), resampled at as many
    /// waypoints.
    JerkLimit,
    /// The final path through all its waypoints, timed again within the ISO/TS 15066 permissible speed.
    SpeedLimit(SpeedLimit),
    /// With the cycle-time objective and `--refine`: the waypoints moved while the path's duration within the
    /// permissible speed drops (`refine_time`), then timed within it as [`Stage::SpeedLimit`] does.
    RefineTime(SpeedLimit, Search),
}

/// How long the refinements' last search runs ([`cma_search`]): in full, or a few generations to screen routes
/// against each other (the first generations of a full search are the same, so the full one is never worse).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Search {
    Full,
    Screening,
}

impl Search {
    /// Generations of a screening search: where several routes compete, each is refined with these, and the chosen
    /// one again in full (BENCHMARKS.md, issue 17's fourth round).
    pub const SCREENING_GENERATIONS: usize = 40;

    fn generations(self, full: usize) -> usize {
        match self {
            Search::Full => full,
            Search::Screening => full.min(Self::SCREENING_GENERATIONS),
        }
    }
}

/// A timing's report and the continuous motion it timed.
type TimedReport = (TimingReport, Motion);

/// A route as the stages leave it.
#[derive(Clone, Debug)]
pub struct Processed {
    /// The planner's joint path this came from.
    pub path_nodes: Vec<Vec<f64>>,
    pub trajectory: TimedTrajectory,
    pub shape: Shape,
    pub refinement: Option<RefineReport>,
    pub time_refinement: Option<TimeRefineReport>,
    pub iso15066: Option<SpeedProfile>,
    /// How the trajectory was timed last, and its limits checked on the continuous motion.
    pub timing: Option<TimingReport>,
    /// That continuous motion (absent at the trapezoid's timing, which keeps no time law).
    pub motion: Option<Motion>,
}

/// The stages of a request, in order.
pub fn chain(post: &PostConfig) -> Vec<Stage> {
    let mut stages = Vec::new();
    if let Some(limit) = post.shortcut {
        stages.push(Stage::Shortcut(limit));
    }
    stages.push(Stage::SmoothAndTime { waypoints: post.waypoints, timing: post.timing });
    if post.refine {
        stages.push(Stage::Refine { timing: post.timing, max_slowdown: post.refine_slowdown, search: Search::Full });
    }
    if post.jerk_limit {
        stages.push(Stage::JerkLimit);
    }
    match (post.refine_time, post.speed_limit) {
        (Some(limit), _) => stages.push(Stage::RefineTime(limit, Search::Full)),
        (None, Some(limit)) => stages.push(Stage::SpeedLimit(limit)),
        (None, None) => {}
    }
    stages
}

/// `stages` with their searches cut to [`Search::Screening`]; `None` where none has a search.
pub fn screening(stages: &[Stage]) -> Option<Vec<Stage>> {
    let mut any = false;
    let screened = stages
        .iter()
        .map(|stage| match stage {
            Stage::Refine { timing, max_slowdown, .. } => {
                any = true;
                Stage::Refine { timing: *timing, max_slowdown: *max_slowdown, search: Search::Screening }
            }
            Stage::RefineTime(limit, _) => {
                any = true;
                Stage::RefineTime(*limit, Search::Screening)
            }
            other => other.clone(),
        })
        .collect();
    any.then_some(screened)
}

impl Stage {
    /// Apply the stage: every stage but the first starts from a timed trajectory.
    pub fn apply(&self, ctx: &Context, task: &Task, route: Processed) -> Result<Processed> {
        let mut route = route;
        match self {
            Stage::Shortcut(limit) => {
                route.path_nodes = shortcut(ctx, &route.path_nodes, limit)?;
            }
            Stage::SmoothAndTime { waypoints, timing } => {
                let (curve, shape) = smoothed(ctx, &route.path_nodes)?;
                let (trajectory, report, motion) = time_curve(ctx, &curve, shape, *timing, *waypoints)?;
                (route.trajectory, route.shape, route.timing, route.motion) = (trajectory, shape, Some(report), motion);
            }
            Stage::Refine { timing, max_slowdown, search } => {
                let (checked, motion) = (route.timing.take(), route.motion.take());
                let generations = search.generations(RefineSettings::DEFAULT_SEARCH_GENERATIONS);
                let refined =
                    refined_by(ctx, task, &route.trajectory, (checked, motion), *timing, *max_slowdown, generations)?;
                (route.trajectory, route.refinement, route.timing, route.motion) =
                    (refined.trajectory, Some(refined.report), refined.timing, refined.motion);
            }
            Stage::JerkLimit => {
                let (Some(max_jerk), Some(motion)) = (&ctx.max_jerk, &route.motion) else {
                    return Err(Error::Invalid("--max-jerk needs the jerk limits and the time-optimal timing".into()));
                };
                let (trajectory, report, motion) = motion.jerk_limited(max_jerk, route.trajectory.positions.len())?;
                (route.trajectory, route.timing, route.motion) = (trajectory, Some(report), Some(motion));
            }
            Stage::SpeedLimit(limit) | Stage::RefineTime(limit, _) => {
                let (timed, profile, report, motion) = match self {
                    Stage::RefineTime(_, search) => {
                        let search = CmaSearch {
                            generations: search.generations(refine_time::TIME_SEARCH.generations),
                            ..refine_time::TIME_SEARCH
                        };
                        let (timed, refinement) =
                            refined_for_time(ctx, task, &route.trajectory.positions, limit, &search)?;
                        route.time_refinement = Some(refinement);
                        timed
                    }
                    _ => speed_limited(ctx, &route.trajectory.positions, limit)?,
                };
                route.trajectory = timed;
                route.iso15066 = Some(profile);
                route.timing = Some(report);
                route.motion = Some(motion);
            }
        }
        Ok(route)
    }
}

/// `nodes` shortened ([`shortcut::drop_nodes`]) by their duration within `limit`: the spline through them, where it
/// passes its checks, timed time-optimally within the joint limits and the permissible speed.
fn shortcut(ctx: &Context, nodes: &[Vec<f64>], limit: &SpeedLimit) -> Result<Vec<Vec<f64>>> {
    // The waypoints only set the speed check's sampling here.
    const WAYPOINTS: usize = 48;
    let mut duration = |nodes: &[Vec<f64>]| -> Option<f64> {
        let (curve, shape) = smoothed(ctx, nodes).ok()?;
        if shape != Shape::CubicSpline {
            return None;
        }
        time_with_speed_limit(&ctx.model, &curve, shape, &ctx.timing, limit, WAYPOINTS).ok().map(|t| t.1.duration_s)
    };
    Ok(shortcut::drop_nodes(nodes, &mut duration, shortcut::MAX_TRIES))
}

/// The natural cubic spline through `positions` (the polyline where it fails a check), checked in the context's
/// world every [`OUTPUT_RESOLUTION`].
fn smoothed(ctx: &Context, positions: &[Vec<f64>]) -> Result<(timing::Curve, Shape)> {
    timing::smooth(positions, &ctx.lower, &ctx.upper, OUTPUT_RESOLUTION, &mut |q: &[f64]| ctx.is_valid(q))
}

/// What [`refined_by`] gives: the refined trajectory, the refinement's report, and its timing's report and
/// continuous motion where it has them.
pub struct Refined {
    pub trajectory: TimedTrajectory,
    pub report: RefineReport,
    pub timing: Option<TimingReport>,
    pub motion: Option<Motion>,
}

/// `trajectory` (timed by `method`; `timed`: the report and the continuous motion of that timing) refined as
/// `--refine` does at that timing: at time-optimal timing the re-timing's report and motion (or the input's
/// where no round was kept); none at the trapezoid's fixed times, where only the new waypoints' differences are
/// checked and no continuous motion is kept.
pub fn refined_by(
    ctx: &Context,
    task: &Task,
    trajectory: &TimedTrajectory,
    timed: (Option<TimingReport>, Option<Motion>),
    method: TimingMethod,
    max_slowdown: f64,
    search_generations: usize,
) -> Result<Refined> {
    let (checked, motion) = timed;
    match method {
        TimingMethod::Trapezoid => {
            let (refined, report) = refined(ctx, task, trajectory)?;
            Ok(Refined { trajectory: refined, report, timing: None, motion: None })
        }
        TimingMethod::TimeOptimal => {
            let (refined, said, report) = refined_retimed(ctx, task, trajectory, max_slowdown, search_generations)?;
            let (timing, motion) = match said {
                Some((timing, motion)) => (Some(timing), Some(motion)),
                None => (checked, motion),
            };
            Ok(Refined { trajectory: refined, report, timing, motion })
        }
    }
}

/// `curve` timed by `method` and resampled at `waypoints` instants uniform in time, with its continuous motion
/// where the timing keeps one.
fn time_curve(
    ctx: &Context,
    curve: &timing::Curve,
    shape: Shape,
    method: TimingMethod,
    waypoints: usize,
) -> Result<(TimedTrajectory, TimingReport, Option<Motion>)> {
    match method {
        TimingMethod::TimeOptimal => {
            let (trajectory, report, motion) =
                time_optimal::time_optimal_motion(curve, shape, &ctx.timing, waypoints, &ctx.lower, &ctx.upper)?;
            Ok((trajectory, report, Some(motion)))
        }
        TimingMethod::Trapezoid => {
            let (trajectory, report) = timing::trapezoid(curve, shape, &ctx.timing, waypoints, &ctx.lower, &ctx.upper)?;
            Ok((trajectory, report, None))
        }
    }
}

/// `trajectory` (timed time-optimally) refined for the task, the refined path re-timed time-optimally inside
/// the loop (`refine::refine_retimed`); the re-timing's report where a round was kept.
fn refined_retimed(
    ctx: &Context,
    task: &Task,
    trajectory: &TimedTrajectory,
    max_slowdown: f64,
    search_generations: usize,
) -> Result<(TimedTrajectory, Option<TimedReport>, RefineReport)> {
    let settings = RefineSettings { max_slowdown, search_generations, ..refine_settings(task) };
    let waypoints = trajectory.positions.len();
    let mut retime = |positions: &[Vec<f64>]| -> Result<(TimedTrajectory, TimedReport)> {
        let (curve, shape) = smoothed(ctx, positions)?;
        if shape != Shape::CubicSpline {
            // Stopping at every waypoint is no refinement.
            return Err(Error::Invalid("the refined waypoints' spline failed a check".into()));
        }
        let (trajectory, report, motion) =
            time_optimal::time_optimal_motion(&curve, shape, &ctx.timing, waypoints, &ctx.lower, &ctx.upper)?;
        Ok((trajectory, (report, motion)))
    };
    // The polish's samples: the same spline and time law on a coarser grid, without the collision checks.
    let mut estimate = |positions: &[Vec<f64>]| -> Result<TimedTrajectory> {
        let (curve, shape) = timing::smooth(positions, &ctx.lower, &ctx.upper, MOTION_RESOLUTION, &mut |_| true)?;
        if shape != Shape::CubicSpline {
            return Err(Error::Invalid("the refined waypoints' spline leaves the joint limits".into()));
        }
        time_optimal::time_optimal_estimate(&curve, shape, &ctx.timing, waypoints, &ctx.lower, &ctx.upper)
    };
    refine::refine_retimed(
        &ctx.model,
        trajectory,
        &ctx.timing,
        &settings,
        &mut |q: &[f64]| ctx.is_valid(q),
        &mut retime,
        &mut estimate,
    )
}

/// What the refinement of a plan for `task` keeps: a pose or joint goal holds the last waypoint where the
/// planner put it (the refinement's goal step moves the tip position only).
fn refine_settings(task: &Task) -> RefineSettings {
    let mut settings = RefineSettings::new(task.direction, task.sense, task.goal, task.goal_tolerance);
    settings.hold_goal = task.goal_orientation.is_some() || task.goal_joints.is_some();
    settings
}

/// `trajectory` refined for the task (the times fixed), checked in the context's world.
fn refined(ctx: &Context, task: &Task, trajectory: &TimedTrajectory) -> Result<(TimedTrajectory, RefineReport)> {
    let settings = refine_settings(task);
    refine::refine(&ctx.model, trajectory, &ctx.timing, &settings, &mut |q: &[f64]| ctx.is_valid(q))
}

/// The path through all of `positions`, smoothed and timed again within the joint limits and the permissible speed
/// of `limit`, resampled at as many waypoints.
pub fn speed_limited(ctx: &Context, positions: &[Vec<f64>], limit: &SpeedLimit) -> Result<SpeedLimited> {
    let (curve, shape) = smoothed(ctx, positions)?;
    time_with_speed_limit(&ctx.model, &curve, shape, &ctx.timing, limit, positions.len())
}

/// What [`speed_limited`] gives.
type SpeedLimited = (TimedTrajectory, SpeedProfile, TimingReport, Motion);

/// `positions` moved by the cycle-time refinement ([`refine_time::shorten`]) and timed as [`speed_limited`] times
/// them: each probe's spline timed unchecked on the estimate's grid, each step's checked in the context's world
/// (one that fails a check is refused, not stopped at every waypoint) and timed in full; the best step's timing
/// is the result.
fn refined_for_time(
    ctx: &Context,
    task: &Task,
    positions: &[Vec<f64>],
    limit: &SpeedLimit,
    search: &CmaSearch,
) -> Result<(SpeedLimited, TimeRefineReport)> {
    let started = std::time::Instant::now();
    // Where the goal is a tip position, the last waypoint may move in its nullspace and is put back on it.
    let mut projector =
        positions.last().map(|last| GoalProjector::keeping(&ctx.model, task.goal, task.goal_tolerance, last));
    let mut project = |q: &mut [f64]| projector.as_mut().is_some_and(|p| p.project(q));
    let holds_goal = task.goal_orientation.is_some() || task.goal_joints.is_some();
    let goal: Option<&mut GoalProjection<'_>> = if holds_goal { None } else { Some(&mut project) };
    let mut estimate = |q: &[Vec<f64>]| -> Option<f64> {
        let (curve, shape) = timing::smooth(q, &ctx.lower, &ctx.upper, MOTION_RESOLUTION, &mut |_| true).ok()?;
        speed_limit::speed_limited_duration_estimate(&ctx.model, &curve, shape, &ctx.timing, limit).ok()
    };
    let mut duration = |q: &[Vec<f64>]| -> Option<(f64, SpeedLimited)> {
        let (curve, shape) = smoothed(ctx, q).ok()?;
        if shape != Shape::CubicSpline {
            return None;
        }
        let timed = time_with_speed_limit(&ctx.model, &curve, shape, &ctx.timing, limit, q.len()).ok()?;
        Some((timed.1.duration_s, timed))
    };
    let (timed, before, after, accepted_steps) =
        match refine_time::shorten(positions, &refine_time::TIME_DESCENT, search, &mut estimate, &mut duration, goal) {
            Some(s) => (s.timed, s.duration_before_s, s.duration_after_s, s.accepted_steps),
            None => {
                // The input's spline failed a check: left as it is, to the speed limit's timing (its polyline).
                let as_it_is = speed_limited(ctx, positions, limit)?;
                let d = as_it_is.1.duration_s;
                (as_it_is, d, d, 0)
            }
        };
    let report = TimeRefineReport {
        region: limit.region.name,
        accepted_steps,
        duration_before_s: before,
        duration_after_s: after,
        time_s: started.elapsed().as_secs_f64(),
    };
    Ok((timed, report))
}

/// Run `stages` on a planner path.
pub fn run(ctx: &Context, task: &Task, stages: &[Stage], path_nodes: Vec<Vec<f64>>) -> Result<Processed> {
    let empty = TimedTrajectory { positions: Vec::new(), times: Vec::new() };
    let mut route = Processed {
        path_nodes,
        trajectory: empty,
        shape: Shape::Linear,
        refinement: None,
        time_refinement: None,
        iso15066: None,
        timing: None,
        motion: None,
    };
    for stage in stages {
        route = stage.apply(ctx, task, route)?;
    }
    Ok(route)
}

/// Run `stages` on the first of `paths` that passes them all, with its index; the last failure where none does.
pub fn run_first(ctx: &Context, task: &Task, stages: &[Stage], paths: &[Vec<Vec<f64>>]) -> Result<(usize, Processed)> {
    let mut failure = Error::Invalid("the planner gave no path".into());
    for (index, path) in paths.iter().enumerate() {
        match run(ctx, task, stages, path.clone()) {
            Ok(route) => return Ok((index, route)),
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
        let timing = TimingMethod::TimeOptimal;
        let plain = PostConfig {
            waypoints: 48,
            timing,
            refine: false,
            refine_slowdown: 0.25,
            speed_limit: None,
            jerk_limit: false,
            shortcut: None,
            refine_time: None,
        };
        assert_eq!(chain(&plain), [Stage::SmoothAndTime { waypoints: 48, timing }]);
        let jerk = PostConfig { refine: true, jerk_limit: true, ..plain.clone() };
        assert_eq!(
            chain(&jerk),
            [
                Stage::SmoothAndTime { waypoints: 48, timing },
                Stage::Refine { timing, max_slowdown: 0.25, search: Search::Full },
                Stage::JerkLimit
            ]
        );
        let limit = SpeedLimit { region: BODY_REGIONS[0], contact: ContactDirection::Motion };
        let all = PostConfig {
            waypoints: 20,
            timing: TimingMethod::Trapezoid,
            refine: true,
            refine_slowdown: 0.1,
            speed_limit: Some(limit),
            jerk_limit: false,
            shortcut: Some(limit),
            refine_time: None,
        };
        let timing = TimingMethod::Trapezoid;
        assert_eq!(
            chain(&all),
            [
                Stage::Shortcut(limit),
                Stage::SmoothAndTime { waypoints: 20, timing },
                Stage::Refine { timing, max_slowdown: 0.1, search: Search::Full },
                Stage::SpeedLimit(limit)
            ]
        );
        // The cycle-time objective's refinement times within the limit itself: no second speed-limit stage.
        let cycle_time = PostConfig { refine: false, refine_time: Some(limit), ..all.clone() };
        assert_eq!(
            chain(&cycle_time),
            [
                Stage::Shortcut(limit),
                Stage::SmoothAndTime { waypoints: 20, timing },
                Stage::RefineTime(limit, Search::Full)
            ]
        );
        // Screening cuts the refinements' searches and nothing else; without a refinement there is none.
        assert_eq!(screening(&chain(&plain)), None);
        assert_eq!(
            screening(&chain(&all)).unwrap(),
            [
                Stage::Shortcut(limit),
                Stage::SmoothAndTime { waypoints: 20, timing },
                Stage::Refine { timing, max_slowdown: 0.1, search: Search::Screening },
                Stage::SpeedLimit(limit)
            ]
        );
        assert_eq!(screening(&chain(&cycle_time)).unwrap()[2], Stage::RefineTime(limit, Search::Screening));
        assert_eq!(Search::Screening.generations(180), Search::SCREENING_GENERATIONS);
        assert_eq!((Search::Full.generations(180), Search::Screening.generations(10)), (180, 10));
    }
}
