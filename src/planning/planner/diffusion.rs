//! The diffusion planners `dm` and `dm-rm` (the model itself is `crate::diffusion`, which knows nothing of
//! planning): one guided batch → the valid
//! samples → a short CLIK correction of the last waypoints onto the goal → the best sample as the joint path.
//!
//! * Valid: every waypoint within the joint limits, no joint jumping more than [`MAX_JOINT_STEP`] between
//!   waypoints (twice the data set's bound: a jump is not a motion the model learnt), and every waypoint and the
//!   motion between consecutive ones collision-free (the FCL scene of the other planners, same resolution).
//! * Goal correction: plain CLIK (for `dm-rm`, with the nullspace RM term) moves the last waypoint onto the goal
//!   from where the sample ended (at most [`MAX_CORRECTION`] away: a sample that ends farther has not planned the
//!   motion); the change is blended into the last [`CORRECTION_WAYPOINTS`] waypoints with a
//!   smoothstep weight, so the trajectory stays smooth, and the result is checked again.
//! * Best: `dm` (the paper's unguided baseline) keeps the sample closest to the goal; `dm-rm` the one with the
//!   lowest (or, maximising, highest) cumulative RM among those within the goal tolerance after correction.
//! * Pose goals: the guidance's orientation term (the paper's γ₂, Eq. 15) steers the last waypoints' tip frame,
//!   the correction solves position and orientation, and a sample must end within the orientation tolerance.
//!   Joint goals are steered to as their pose, and the corrected sample is blended onto the configuration
//!   ([`clik_line::blend_onto`]).

use std::path::{Path, PathBuf};

use burn::tensor::Device;
use nalgebra::Vector3;
use serde::Serialize;

use crate::clik::{self, ClikSettings, ClikWorkspace};
use crate::collision::CollisionChecker;
use crate::diffusion::model::DiffusionModel;
use crate::diffusion::sampling::{sample, CollisionGuidance, GuidanceSettings, RmGuidance, SampleRequest};
use crate::error::{Error, Result};
use crate::kinematics::{forward_kinematics, point_position};
use crate::metrics::max_joint_step;
use crate::objective::RmSense;
use crate::planning::context::Context;
use crate::planning::options::DiffusionConfig;
use crate::planning::planner::{clik_line, PlannerReport, Route, Solution};
use crate::planning::start::rank_starts;
use crate::planning::task::Task;
use crate::reflected_mass::{reflected_mass, RmOptions};
use crate::robot::RobotModel;
use crate::workspace::Workspace;

/// Largest joint change between consecutive waypoints of a valid sample (rad or m).
pub const MAX_JOINT_STEP: f64 = 0.6;
/// Waypoints at the end of a sample that the goal correction moves.
pub const CORRECTION_WAYPOINTS: usize = 12;
pub const DEFAULT_BATCH: usize = 64;
/// Waypoints of a sample that the smoothing spline passes through (start and end included). Denoised waypoints
/// carry a jitter of a few mrad that a spline through all 48 interpolates into jerk; the training trajectories are
/// splines through four Cartesian support points, and five nodes keep that shape (BENCHMARKS.md: same RM, a
/// fraction of the jerk).
pub const SPLINE_NODES: usize = 5;

/// `count` evenly spaced waypoints of `path`, first and last included.
pub fn spline_nodes(path: &[Vec<f64>], count: usize) -> Vec<Vec<f64>> {
    let h = path.len();
    if count < 2 || h <= count {
        return path.to_vec();
    }
    (0..count).map(|i| path[i * (h - 1) / (count - 1)].clone()).collect()
}

/// Largest goal error (m) the correction may remove: a sample ending farther away did not plan the motion.
pub const MAX_CORRECTION: f64 = 0.05;
/// Start configurations (IK solutions of a start position, best first) a batch is sampled from before the
/// planner gives up: each costs one batch.
pub const MAX_START_TRIES: usize = 3;

/// The shipped model beside a URDF: `NAME_diffusion.dm` beside `NAME.urdf` (or `NAME_collision.urdf`).
pub fn default_model_path(urdf: &Path) -> Option<PathBuf> {
    let path = model_path_beside(urdf);
    if path.is_file() {
        return Some(path);
    }
    // NAME_collision.urdf, the robot NAME with primitive collision shapes, shares NAME's model (the model knows
    // joints, not shapes; `DiffusionModel::check_robot` compares the joints).
    let stem = urdf.file_stem()?.to_str()?.strip_suffix("_collision")?;
    let shared = urdf.with_file_name(format!("{stem}_diffusion.dm"));
    shared.is_file().then_some(shared)
}

/// Where [`default_model_path`] looks.
pub fn model_path_beside(urdf: &Path) -> PathBuf {
    crate::output::sibling(urdf, "_diffusion.dm")
}

#[derive(Clone, Debug)]
pub struct DiffusionSettings {
    pub guidance: GuidanceSettings,
    pub batch: usize,
    pub seed: u64,
    pub goal_tolerance: f64,
    /// The goal orientation's tolerance (rad), with `guidance.goal_orientation`.
    pub orientation_tolerance: f64,
    /// A joint goal the samples are blended onto.
    pub goal_joints: Option<Vec<f64>>,
}

impl DiffusionSettings {
    /// `rm`: `None` for `dm`, the direction and sense for `dm-rm`.
    pub fn new(rm: Option<(Vector3<f64>, RmSense)>, goal_tolerance: f64, seed: u64) -> DiffusionSettings {
        let rm = rm.map(|(direction, sense)| RmGuidance {
            direction,
            sense,
            weight: GuidanceSettings::DEFAULT_RM_WEIGHT,
            near_goal_nullspace: true,
        });
        DiffusionSettings {
            guidance: GuidanceSettings::new(rm),
            batch: DEFAULT_BATCH,
            seed,
            goal_tolerance,
            orientation_tolerance: f64::INFINITY,
            goal_joints: None,
        }
    }
}

/// One valid sample, as evaluated.
#[derive(Clone, Debug, Serialize)]
pub struct EvaluatedSample {
    pub positions: Vec<Vec<f64>>,
    pub cumulative_rm: f64,
    /// Before and after the goal correction.
    pub goal_error_before_m: f64,
    pub goal_error_m: f64,
}

/// What the diffusion stage reports beside the path.
#[derive(Clone, Debug, Serialize)]
pub struct DiffusionReport {
    pub model: String,
    pub batch: usize,
    pub valid_samples: usize,
    /// Samples dropped: in collision, outside the limits or jumping, missing the goal after correction.
    pub rejected_collision: usize,
    pub rejected_limits: usize,
    pub rejected_goal: usize,
    pub goal_error_before_correction_m: f64,
    pub goal_error_after_correction_m: f64,
    /// Cumulative RM of the chosen sample at its own waypoints (before smoothing and timing).
    pub sample_cumulative_rm: f64,
    /// Time of the guided batch (network and gradients), s.
    pub batch_time_s: f64,
    /// The RM guidance's weight λ₁ (dm-rm; the user's, the model's own or the default).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rm_guidance: Option<f64>,
    /// The obstacle guidance's weight λ₃ (absent where it was off: no obstacles, or `--collision-guidance 0`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub collision_guidance: Option<f64>,
    /// The batches sampled until one had a valid sample: 1, or more where the first gave none and the planner
    /// tried the start position's other IK solutions the model knows, then each with stronger obstacle guidance.
    pub batch_attempts: usize,
    #[serde(skip)]
    pub samples: Vec<EvaluatedSample>,
}

pub struct DiffusionOutcome {
    /// The chosen sample, all its waypoints.
    pub path: Vec<Vec<f64>>,
    /// Evenly spaced waypoints of it (start and end included) for the smoothing spline.
    pub spline_nodes: Vec<Vec<f64>>,
    pub report: DiffusionReport,
}

enum Verdict {
    Valid,
    Limits,
    Collision,
    /// Ending too far from the goal, or not within the tolerance after the correction.
    Goal,
}

/// Checks, corrects and evaluates the samples of one batch.
struct SampleJudge<'a> {
    robot: &'a RobotModel,
    checker: &'a CollisionChecker,
    goal: &'a Vector3<f64>,
    direction: &'a Vector3<f64>,
    goal_tolerance: f64,
    /// With a goal orientation (in `clik` too), the largest angle from it (rad).
    orientation_tolerance: f64,
    goal_joints: Option<&'a [f64]>,
    clik: ClikSettings,
    buffers: ClikWorkspace,
    ws: Workspace,
}

impl SampleJudge<'_> {
    /// The sample checked, moved onto the goal and evaluated; or why it is dropped.
    fn judge(&mut self, path: Vec<Vec<f64>>) -> Result<std::result::Result<EvaluatedSample, Verdict>> {
        let (robot, checker, goal) = (self.robot, self.checker, self.goal);
        match check_sample(robot, checker, &path)? {
            Verdict::Valid => {}
            other => return Ok(Err(other)),
        }
        let before = tip_error(robot, &mut self.ws, path.last().expect("horizon >= 2"), goal);
        if before > MAX_CORRECTION {
            return Ok(Err(Verdict::Goal));
        }
        let corrected = correct_goal(robot, &path, goal, &self.clik, &mut self.buffers)
            .filter(|c| matches!(check_sample(robot, checker, c), Ok(Verdict::Valid)));
        let Some(path) = corrected.or_else(|| (before <= self.goal_tolerance).then_some(path)) else {
            return Ok(Err(Verdict::Goal));
        };
        let mut path = path;
        if let Some(goal_q) = self.goal_joints {
            if clik_line::blend_onto(robot, &mut path, goal_q).is_err()
                || !matches!(check_sample(robot, checker, &path)?, Verdict::Valid)
            {
                return Ok(Err(Verdict::Goal));
            }
        }
        let after = tip_error(robot, &mut self.ws, path.last().expect("horizon >= 2"), goal);
        if after > self.goal_tolerance {
            return Ok(Err(Verdict::Goal));
        }
        if let Some(target) = &self.clik.orientation {
            // `tip_error` left the last waypoint's kinematics in the workspace.
            let rotation = crate::kinematics::tip_pose(robot, &self.ws).0;
            if crate::spatial::rotation_angle(target, &rotation) > self.orientation_tolerance {
                return Ok(Err(Verdict::Goal));
            }
        }
        let (tip, options) = (robot.tip_point(), RmOptions::default());
        let mut cumulative_rm = 0.0;
        for q in &path {
            cumulative_rm += reflected_mass(robot, &mut self.ws, q, self.direction, &tip, &options)?.value;
        }
        Ok(Ok(EvaluatedSample { positions: path, cumulative_rm, goal_error_before_m: before, goal_error_m: after }))
    }
}

fn check_sample(robot: &RobotModel, checker: &CollisionChecker, path: &[Vec<f64>]) -> Result<Verdict> {
    if path.iter().any(|q| !robot.within_limits(q) || q.iter().any(|v| !v.is_finite())) {
        return Ok(Verdict::Limits);
    }
    if max_joint_step(path) > MAX_JOINT_STEP {
        return Ok(Verdict::Limits);
    }
    Ok(if checker.path_contact(path)?.is_some() { Verdict::Collision } else { Verdict::Valid })
}

fn tip_error(robot: &RobotModel, ws: &mut Workspace, q: &[f64], goal: &Vector3<f64>) -> f64 {
    forward_kinematics(robot, ws, q);
    (point_position(ws, &robot.tip_point()) - goal).norm()
}

/// Move the last waypoint onto the goal and blend the change into the last waypoints; `None` if CLIK fails.
fn correct_goal(
    robot: &RobotModel,
    path: &[Vec<f64>],
    goal: &Vector3<f64>,
    clik_settings: &ClikSettings,
    buffers: &mut ClikWorkspace,
) -> Option<Vec<Vec<f64>>> {
    let h = path.len();
    let last = &path[h - 1];
    let mut target = vec![0.0; robot.dof()];
    clik::solve(robot, buffers, last, goal, clik_settings, &mut target)?;
    let delta: Vec<f64> = target.iter().zip(last).map(|(a, b)| a - b).collect();
    let span = CORRECTION_WAYPOINTS.min(h - 1);
    let from = h - 1 - span;
    let mut corrected = path.to_vec();
    for (i, q) in corrected.iter_mut().enumerate().skip(from + 1) {
        let s = (i - from) as f64 / span as f64;
        let w = s * s * (3.0 - 2.0 * s);
        q.iter_mut().zip(&delta).for_each(|(v, d)| *v += w * d);
    }
    Some(corrected)
}

/// Sample, filter, correct and choose. `direction` is the evaluation direction of RM (the guidance's for
/// `dm-rm`; for `dm` the plan's direction, used only to report RM).
#[allow(clippy::too_many_arguments)]
pub fn plan_with_diffusion(
    robot: &RobotModel,
    model: &DiffusionModel,
    model_path: &Path,
    start: &[f64],
    goal: &Vector3<f64>,
    direction: &Vector3<f64>,
    sense: RmSense,
    checker: &CollisionChecker,
    settings: &DiffusionSettings,
    device: &Device,
) -> Result<DiffusionOutcome> {
    let request =
        SampleRequest { start, goal: *goal, batch: settings.batch, seed: settings.seed, guidance: &settings.guidance };
    let batch = sample(model, robot, &request, device)?;
    let rm_guided = settings.guidance.rm.is_some();
    let mut clik = ClikSettings::new(robot);
    if rm_guided {
        clik = clik.with_nullspace(*direction, sense);
    }
    clik.orientation = settings.guidance.goal_orientation;
    let mut judge = SampleJudge {
        robot,
        checker,
        goal,
        direction,
        goal_tolerance: settings.goal_tolerance,
        orientation_tolerance: settings.orientation_tolerance,
        goal_joints: settings.goal_joints.as_deref(),
        clik,
        buffers: ClikWorkspace::new(robot),
        ws: Workspace::new(robot),
    };
    let (mut rejected_collision, mut rejected_limits, mut rejected_goal) = (0, 0, 0);
    let mut samples = Vec::new();
    for path in batch.trajectories {
        match judge.judge(path)? {
            Ok(sample) => samples.push(sample),
            Err(Verdict::Limits) => rejected_limits += 1,
            Err(Verdict::Collision) => rejected_collision += 1,
            Err(_) => rejected_goal += 1,
        }
    }
    let best = if rm_guided {
        let key = |s: &EvaluatedSample| match sense {
            RmSense::Minimize => s.cumulative_rm,
            RmSense::Maximize => -s.cumulative_rm,
        };
        samples.iter().min_by(|a, b| key(a).total_cmp(&key(b)))
    } else {
        samples.iter().min_by(|a, b| a.goal_error_before_m.total_cmp(&b.goal_error_before_m))
    };
    let Some(best) = best.cloned() else {
        return Err(Error::NoValidSample(format!(
            "none of the {} diffusion samples is valid ({rejected_collision} in collision, {rejected_limits} outside \
             the joint limits or jumping, {rejected_goal} ending more than {MAX_CORRECTION} m from the goal or not \
             within {} m{} of it after correction)",
            settings.batch,
            settings.goal_tolerance,
            match (&settings.goal_joints, settings.guidance.goal_orientation) {
                (Some(_), _) => " or not blending onto the joint goal".to_string(),
                (None, Some(_)) => format!(" and {} rad", settings.orientation_tolerance),
                (None, None) => String::new(),
            }
        )));
    };
    let report = DiffusionReport {
        model: model_path.display().to_string(),
        batch: settings.batch,
        valid_samples: samples.len(),
        rejected_collision,
        rejected_limits,
        rejected_goal,
        goal_error_before_correction_m: best.goal_error_before_m,
        goal_error_after_correction_m: best.goal_error_m,
        sample_cumulative_rm: best.cumulative_rm,
        batch_time_s: batch.seconds,
        rm_guidance: settings.guidance.rm.as_ref().map(|rm| rm.weight),
        collision_guidance: settings.guidance.collision.as_ref().map(|c| c.weight),
        batch_attempts: 1,
        samples,
    };
    Ok(DiffusionOutcome { spline_nodes: spline_nodes(&best.positions, SPLINE_NODES), path: best.positions, report })
}

/// One guided batch of the diffusion model from the start among the task's candidates that the model knows and
/// that reaches the goal best; with the chosen start.
pub fn batch(
    ctx: &Context,
    task: &Task,
    config: &DiffusionConfig,
    waypoints: usize,
) -> Result<(Vec<f64>, DiffusionOutcome)> {
    let model_path = match &config.model {
        Some(path) => path.clone(),
        None => default_model_path(&ctx.urdf).ok_or_else(|| {
            Error::Invalid(format!(
                "no diffusion model: give --model, or train one (rmplan train) as {}",
                model_path_beside(&ctx.urdf).display()
            ))
        })?,
    };
    let device = burn::tensor::Device::flex();
    let dm = DiffusionModel::read(&model_path, &device)?;
    dm.check_robot(&ctx.model)?;
    // Diffusion plans keep the model's waypoints, so that they compare waypoint for waypoint (the paper's Table I).
    if waypoints != dm.info.horizon {
        return Err(Error::Invalid(format!(
            "the diffusion model's horizon is {} waypoints, but {waypoints} were asked for (--waypoints)",
            dm.info.horizon
        )));
    }
    let norm = &dm.info.normalization;
    let known = |q: &[f64]| norm.start_is_inside(q);
    let ranked = rank_starts(ctx, &task.start_candidates, &task.goal, &known)?;
    // Where a start leaves no valid sample, the next IK solution of the start position the model knows: a
    // start at the edge of the data's range can make every sample jump away from it (BENCHMARKS.md, issue 21).
    let mut starts: Vec<&[f64]> = ranked.iter().copied().filter(|q| known(q)).take(MAX_START_TRIES).collect();
    if starts.is_empty() {
        starts.push(ranked[0]);
    }
    let rm = config.rm_guided.then_some((task.direction, task.sense));
    let mut settings = DiffusionSettings::new(rm, task.goal_tolerance, config.seed);
    settings.batch = config.batch;
    // The user's weight, else the model's own (tuned for its units), else the default.
    if let (Some(weight), Some(rm)) = (config.rm_guidance.or(dm.info.rm_guidance), settings.guidance.rm.as_mut()) {
        rm.weight = weight;
    }
    if let Some(weight) = config.goal_guidance {
        settings.guidance.goal_weight = weight;
    }
    // Obstacle guidance whenever the scene has obstacles (and is not turned off).
    let collision_weight = config.collision_guidance.unwrap_or(CollisionGuidance::DEFAULT_WEIGHT);
    if collision_weight > 0.0 && !ctx.clearance.is_empty() {
        settings.guidance.collision = Some(CollisionGuidance {
            clearance: std::sync::Arc::clone(&ctx.clearance),
            weight: collision_weight,
            margin: CollisionGuidance::DEFAULT_MARGIN,
        });
    }
    if let Some((orientation, tolerance)) = task.goal_orientation {
        settings.guidance.goal_orientation = Some(orientation);
        settings.orientation_tolerance = tolerance;
    }
    settings.goal_joints = task.goal_joints.clone();
    // Where no start gives a valid sample at the default obstacle weight, every start again at a stronger one
    // (not where the user set the weight): on the unseen-post tasks 25 of 30 had a valid sample at λ₃ = 4, 27 of 30
    // with this second pass, and a stronger weight for all moved samples off the goal elsewhere (BENCHMARKS.md).
    let mut weights = vec![settings.guidance.collision.as_ref().map(|c| c.weight)];
    if config.collision_guidance.is_none() {
        if let Some(weight) = weights[0] {
            weights.push(Some(weight * CollisionGuidance::ESCALATION));
        }
    }
    let escalated = weights.len() > 1;
    let mut first_failure = None;
    let mut attempts = 0;
    for weight in weights {
        if let (Some(weight), Some(collision)) = (weight, settings.guidance.collision.as_mut()) {
            collision.weight = weight;
        }
        for start in &starts {
            attempts += 1;
            let attempt = plan_with_diffusion(
                &ctx.model,
                &dm,
                &model_path,
                start,
                &task.goal,
                &task.direction,
                task.sense,
                &ctx.world,
                &settings,
                &device,
            );
            match attempt {
                Ok(mut outcome) => {
                    outcome.report.batch_attempts = attempts;
                    return Ok((start.to_vec(), outcome));
                }
                Err(Error::NoValidSample(why)) => {
                    first_failure.get_or_insert(why);
                }
                Err(other) => return Err(other),
            }
        }
    }
    let why = first_failure.expect("at least one batch was sampled");
    Err(Error::NoValidSample(match attempts {
        1 => why,
        n => format!(
            "{why}; nor in {} more batch{} ({})",
            n - 1,
            if n == 2 { "" } else { "es" },
            match (starts.len() > 1, escalated) {
                (true, true) => format!(
                    "from {} IK solutions of the start, each also with the obstacle guidance × {}",
                    starts.len(),
                    CollisionGuidance::ESCALATION
                ),
                (true, false) => format!("from {} IK solutions of the start", starts.len()),
                _ => format!("with the obstacle guidance × {}", CollisionGuidance::ESCALATION),
            }
        ),
    }))
}

/// dm and dm-rm: one guided batch; the route is the chosen sample, smoothed through a few of its waypoints, or
/// where that spline (or its polyline) collides, through all of them.
pub fn solve(ctx: &Context, task: &Task, config: &DiffusionConfig, waypoints: usize) -> Result<Solution> {
    let t0 = std::time::Instant::now();
    let (_, outcome) = batch(ctx, task, config, waypoints)?;
    let report = PlannerReport {
        planning_time_s: t0.elapsed().as_secs_f64(),
        diffusion: Some(outcome.report),
        ..PlannerReport::default()
    };
    let paths = vec![outcome.spline_nodes, outcome.path];
    Ok(Solution { routes: vec![Route { name: "sample", paths, path_cost: f64::NAN }], report })
}
