//! The planning pipeline, shaped like MoveIt 2's: the context loaded once → the planner → its candidate routes →
//! the post-processing chain on each → evaluation → the choice of the best route, once → the plan.

use std::path::PathBuf;
use std::time::Instant;

use nalgebra::Vector3;

use crate::clik::ClikSettings;
use crate::error::{Error, Result};
use crate::kinematics::{forward_kinematics, point_position, tip_pose};
use crate::objective::RmSense;
use crate::planning::context::{Context, ContextSpec};
use crate::planning::evaluate::{evaluate, set_trajectory, Origin, Plan, RouteScore};
use crate::planning::options::{ObjectiveKind, PlanConfig, PlanOptions};
use crate::planning::planner::{self, PlannerReport, Route, Solution};
use crate::planning::post::refine::RefineSettings;
use crate::planning::post::speed_limit::{SpeedLimit, SpeedProfile};
use crate::planning::post::timing::TimedTrajectory;
use crate::planning::post::{self as post_stages, chain, Stage};
use crate::planning::select::select;
use crate::planning::start;
use crate::planning::task::{GoalKind, Start, Task};
use crate::trajectory::JointTrajectory;
use crate::workspace::Workspace;

/// A plan request: the robot, the task, and the options.
#[derive(Clone, Debug)]
pub struct PlanSpec {
    pub urdf: PathBuf,
    pub base: Option<String>,
    pub tip: Option<String>,
    pub start: Start,
    /// The goal tip position (ignored with a joint goal, whose tip position is its forward kinematics).
    pub goal_position: Vector3<f64>,
    /// An orientation or a configuration to reach besides the position (default: the position alone).
    pub goal_kind: GoalKind,
    /// Unit RM direction in base axes.
    pub direction: Vector3<f64>,
    /// Joint-space paths inserted into the RRT* tree before planning; their joint names must be the chain's.
    pub seed_paths: Vec<JointTrajectory>,
    /// RRT*'s tip-sampling box; `None`: the box around start and goal tips, grown by 0.15 m.
    pub workspace: Option<(Vector3<f64>, Vector3<f64>)>,
    pub options: PlanOptions,
}

impl PlanSpec {
    pub fn new(urdf: impl Into<PathBuf>, start: Start, goal_position: Vector3<f64>, direction: Vector3<f64>) -> Self {
        PlanSpec {
            urdf: urdf.into(),
            base: None,
            tip: None,
            start,
            goal_position,
            goal_kind: GoalKind::Position,
            direction,
            seed_paths: Vec::new(),
            workspace: None,
            options: PlanOptions::new(),
        }
    }

    /// Where the context comes from.
    pub fn context_spec(&self) -> Result<ContextSpec> {
        Ok(ContextSpec {
            urdf: self.urdf.clone(),
            base: self.base.clone(),
            tip: self.tip.clone(),
            payload: self.options.payload.payload()?,
            scene: self.options.scene.clone(),
            collision: self.options.collision.clone(),
            self_collision: self.options.self_collision,
            limits: self.options.limits.clone(),
        })
    }

    /// The options checked against the robot and the task's inputs.
    fn config(&self, ctx: &Context) -> Result<PlanConfig> {
        let config = self.options.resolve(ClikSettings::new(&ctx.model).tolerance)?;
        if !config.planner.runs_rrt() && !self.seed_paths.is_empty() {
            return Err(Error::Invalid(format!(
                "--seed-path is a setting of the RRT* planners (rrtstar, rrtstar-rm, hybrid), not of {}",
                config.planner.name()
            )));
        }
        // A seed path outside the limits would be cut short in the tree without a word (issue 19 class 4).
        for (n, path) in self.seed_paths.iter().enumerate() {
            if let Some(k) = path.positions.iter().position(|q| q.iter().any(|v| !v.is_finite())) {
                return Err(Error::Invalid(format!("seed path {}: waypoint {k} is not finite", n + 1)));
            }
            if let Some(k) =
                path.positions.iter().position(|q| q.len() == ctx.model.dof() && !ctx.model.within_limits(q))
            {
                return Err(Error::Invalid(format!("seed path {}: waypoint {k} is outside the joint limits", n + 1)));
            }
        }
        match &self.goal_kind {
            GoalKind::Position => {}
            GoalKind::Pose { tolerance, .. } => {
                if !(tolerance.is_finite() && *tolerance > 0.0 && *tolerance <= std::f64::consts::PI) {
                    return Err(Error::Invalid(format!(
                        "orientation tolerance must be in (0, pi] rad, got {tolerance}"
                    )));
                }
            }
            GoalKind::Joints(q) => {
                ctx.model.check_configuration(q).map_err(|e| Error::Invalid(format!("goal configuration: {e}")))?;
                if let Some(why) = start::refusal(ctx, q)? {
                    return Err(Error::Invalid(format!("goal configuration {why}")));
                }
            }
        }
        if !matches!(self.goal_kind, GoalKind::Joints(_)) && !self.goal_position.iter().all(|v| v.is_finite()) {
            return Err(Error::Invalid("goal position must be finite".into()));
        }
        Ok(config)
    }

    /// The task under `config`, starting from one of `start_candidates`: a joint goal's tip pose, a pose goal's
    /// orientation ("the start's": that of the first candidate) resolved.
    fn task(&self, ctx: &Context, config: &PlanConfig, start_candidates: Vec<Vec<f64>>) -> Task {
        let model = &*ctx.model;
        let pose_of = |q: &[f64]| {
            let mut ws = Workspace::new(model);
            forward_kinematics(model, &mut ws, q);
            (point_position(&ws, &model.tip_point()), tip_pose(model, &ws).0)
        };
        let (goal, goal_orientation, goal_joints) = match &self.goal_kind {
            GoalKind::Position => (self.goal_position, None, None),
            GoalKind::Pose { orientation, tolerance } => {
                let orientation = orientation.or_else(|| start_candidates.first().map(|q| pose_of(q).1));
                (self.goal_position, orientation.map(|r| (r, *tolerance)), None)
            }
            GoalKind::Joints(q) => {
                let (position, rotation) = pose_of(q);
                (position, Some((rotation, JOINT_GOAL_ORIENTATION_TOLERANCE)), Some(q.clone()))
            }
        };
        Task {
            start_candidates,
            goal,
            goal_tolerance: config.goal_tolerance,
            goal_orientation,
            goal_joints,
            direction: self.direction,
            sense: config.sense,
            seed_paths: self.seed_paths.clone(),
            workspace: self.workspace,
        }
    }
}

/// The orientation tolerance (rad) a joint goal's tip pose is steered to before the last waypoint is put on the
/// configuration itself.
const JOINT_GOAL_ORIENTATION_TOLERANCE: f64 = 1e-3;

/// Load the context, plan, post-process, choose and evaluate.
pub fn plan(spec: &PlanSpec) -> Result<Plan> {
    let ctx = Context::load(&spec.context_spec()?)?;
    plan_in(&ctx, spec)
}

/// [`plan`] in a context loaded already (from `spec.context_spec()`).
pub fn plan_in(ctx: &Context, spec: &PlanSpec) -> Result<Plan> {
    let config = spec.config(ctx)?;
    let task = spec.task(ctx, &config, start::candidates(ctx, &spec.start)?);
    let t0 = Instant::now();
    let solution = planner::solve(ctx, &task, &config)?;
    let several_routes = solution.routes.len() > 1;
    let mut plan = finish(ctx, &task, &config, solution)?;
    if several_routes {
        // Choosing among the routes (each post-processed) is part of planning.
        plan.planning_time_s = t0.elapsed().as_secs_f64();
    }
    Ok(plan)
}

/// The planner's cost of the path of `route` that was post-processed (`used`: which one): its own for the
/// first, none for a fallback path.
fn path_cost(route: &Route, used: usize) -> f64 {
    if used == 0 {
        route.path_cost
    } else {
        f64::NAN
    }
}

/// The plan of a route post-processed already, for `route`, which has the same paths.
fn twin(plan: &Plan, used: usize, route: &Route) -> Plan {
    let mut plan = plan.clone();
    plan.path_cost = path_cost(route, used);
    plan
}

/// Where several routes compete with a refinement, how many of the best after a screening search are refined again
/// in full (hybrid's two routes both: the plan is never worse than its best seed refined on its own).
const FULLY_REFINED_ROUTES: usize = 2;

/// Post-process and evaluate every route, keep the best. Where several routes compete and the stages have a
/// refinement, the routes are refined with a screening search and the best [`FULLY_REFINED_ROUTES`] again in full
/// (their first generations are the screening's, so a full search is never worse): it costs ~1.5 s a route.
fn finish(ctx: &Context, task: &Task, config: &PlanConfig, solution: Solution) -> Result<Plan> {
    let stages = chain(&config.post);
    let screened = if solution.routes.len() > 1 { post_stages::screening(&stages) } else { None };
    let Solution { routes, mut report } = solution;
    // A route's plan through `stages`, and which of its paths it came from.
    let process = |route: &Route, stages: &[Stage], report: &PlannerReport| -> (usize, Result<Plan>) {
        match post_stages::run_first(ctx, task, stages, &route.paths) {
            Ok((used, processed)) => {
                let origin = Origin {
                    planner: config.planner.name(),
                    seed: config.seed,
                    path_cost: path_cost(route, used),
                    report,
                };
                (used, evaluate(ctx, task, &origin, processed))
            }
            Err(e) => (0, Err(e)),
        }
    };
    let first_stages = screened.as_deref().unwrap_or(&stages);
    let mut outcomes: Vec<Result<Plan>> = Vec::with_capacity(routes.len());
    let mut used_paths: Vec<usize> = Vec::with_capacity(routes.len());
    for (i, route) in routes.iter().enumerate() {
        // A route that is another's paths (rrtstar-rm's tree kept its line seed as it was) is post-processed once:
        // the stages are deterministic, and the refinement is the costly one.
        let same = (0..i).find(|&j| routes[j].paths == route.paths && outcomes[j].is_ok());
        let (used, outcome) = match same {
            Some(j) => (used_paths[j], Ok(twin(outcomes[j].as_ref().expect("an Ok outcome"), used_paths[j], route))),
            None => process(route, first_stages, &report),
        };
        used_paths.push(used);
        outcomes.push(outcome);
    }
    // The routes compete on what the planner optimised: the cumulative RM, or with the cycle-time objective the
    // duration (timed within the permissible speed).
    let (score, sense): (fn(&Plan) -> f64, RmSense) = match config.objective() {
        ObjectiveKind::CycleTime => (|p| p.duration_s, RmSense::Minimize),
        _ => (|p| p.cumulative_rm, task.sense),
    };
    if screened.is_some() {
        // The best screened routes again in full; the rest keep their screening (never better than in full).
        // Lower is better; failed and unscored routes last.
        let rank = |plan: &Plan| match score(plan) {
            v if !v.is_finite() => f64::INFINITY,
            v if sense == RmSense::Maximize => -v,
            v => v,
        };
        let key = |outcome: &Result<Plan>| outcome.as_ref().map_or(f64::INFINITY, rank);
        let mut ranked: Vec<usize> = (0..routes.len()).filter(|&i| key(&outcomes[i]).is_finite()).collect();
        ranked.sort_by(|&a, &b| key(&outcomes[a]).total_cmp(&key(&outcomes[b])));
        let mut refined: Vec<usize> = Vec::new();
        for &i in &ranked {
            // A twin of a route refined in full already (the same paths) takes its plan; others count.
            if let Some(&j) = refined.iter().find(|&&j| routes[j].paths == routes[i].paths) {
                if let Ok(plan) = &outcomes[j] {
                    outcomes[i] = Ok(twin(plan, used_paths[j], &routes[i]));
                }
                continue;
            }
            if refined.len() == FULLY_REFINED_ROUTES {
                break;
            }
            if let (_, Ok(full)) = process(&routes[i], &stages, &report) {
                if rank(&full) <= key(&outcomes[i]) {
                    outcomes[i] = Ok(full);
                }
            }
            refined.push(i);
        }
    }
    let scores: Vec<(&'static str, f64)> =
        routes.iter().zip(&outcomes).map(|(route, plan)| (route.name, plan.as_ref().map_or(f64::NAN, score))).collect();
    let (chosen, mut plan) = select(outcomes, score, sense)?;
    report.record_choice(routes[chosen].name, &scores);
    if routes.len() > 1 {
        plan.routes = scores
            .iter()
            .enumerate()
            .map(|(i, &(name, score))| RouteScore {
                name,
                score: score.is_finite().then_some(score),
                chosen: i == chosen,
            })
            .collect();
    }
    plan.line_seed = report.line_seed;
    plan.hybrid = report.hybrid;
    Ok(plan)
}

/// The path of `plan` (made in `ctx`) timed again within the permissible speed of `limit`, as `--region` would
/// time it: for benchmarks that compare regions and payloads on the same plans.
pub fn speed_limited(ctx: &Context, plan: &Plan, limit: &SpeedLimit) -> Result<(TimedTrajectory, SpeedProfile)> {
    let (trajectory, profile, _, _) = post_stages::speed_limited(ctx, &plan.positions, limit)?;
    Ok((trajectory, profile))
}

/// `plan` (made from `spec` in `ctx` without `--refine`) refined afterwards, as `--refine` would have: for
/// benchmarks, which compare a planner with and without refinement on the same plan.
pub fn refine_plan(ctx: &Context, spec: &PlanSpec, plan: &Plan) -> Result<Plan> {
    if plan.refinement.is_some() {
        return Err(Error::Invalid("the plan is refined already".into()));
    }
    // The refinement and the evaluation need the goal and the RM direction, not the start candidates.
    let config = spec.config(ctx)?;
    let task = spec.task(ctx, &config, vec![plan.positions[0].clone()]);
    let t0 = Instant::now();
    let trajectory = TimedTrajectory { positions: plan.positions.clone(), times: plan.times.clone() };
    let mut out = plan.clone();
    let (checked, motion) = (out.timing.take(), out.motion.take());
    let method = config.post.timing;
    let refined = post_stages::refined_by(
        ctx,
        &task,
        &trajectory,
        (checked, motion),
        method,
        config.post.refine_slowdown,
        RefineSettings::DEFAULT_SEARCH_GENERATIONS,
    )?;
    (out.refinement, out.timing) = (Some(refined.report), refined.timing);
    set_trajectory(&mut out, ctx, &task, refined.trajectory, refined.motion)?;
    out.planning_time_s += t0.elapsed().as_secs_f64();
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planning::options::Planner;
    use crate::planning::task::{PAPER_DIRECTION, PAPER_GOAL, PAPER_START};

    fn paper_spec(planner: Planner) -> PlanSpec {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let mut spec = PlanSpec::new(
            root.join("robots/ur5.urdf"),
            Start::Configuration(PAPER_START.to_vec()),
            Vector3::from(PAPER_GOAL),
            Vector3::from(PAPER_DIRECTION),
        );
        spec.options.planner = Some(planner);
        spec.options.scene = Some(root.join("robots/ur5_paper_scene.json"));
        spec
    }

    #[test]
    fn a_plan_parses_its_urdf_once_and_reads_its_scene_once() {
        for planner in [Planner::RrtStarRm, Planner::RrtStar, Planner::ClikRm] {
            let mut spec = paper_spec(planner);
            if planner.runs_rrt() {
                spec.options.iterations = Some(300);
                spec.options.time = Some(30.0);
            }
            spec.options.refine = true;
            let before = crate::reads::on_this_thread();
            let plan = plan(&spec).unwrap();
            let after = crate::reads::on_this_thread();
            assert_eq!((after.0 - before.0, after.1 - before.1), (1, 1), "{}", planner.name());
            assert!(plan.goal_error_m <= 0.005 && plan.refinement.is_some());
        }
    }
}
