//! The Rust planning API: one call from a task description to a timed, RM-evaluated trajectory.
//!
//! It builds the OMPL problem in the C++ shim (through [`crate::ffi`]): joint state space, FCL scene, the RM
//! objective, the CLIK sampler and goal, and `rmplan::RRTstarRM`; then smooths and times the solution here and
//! evaluates RM along it.
//!
//! Planners: `rrtstar-rm` (the paper's RRT*-RM: the RM cost, default β = 0.2 — the paper's 0.5 with `--beta`, CLIK
//! with nullspace RM descent) and `rrtstar` (the
//! paper's baseline: the same planner and post-processing with β = 1 and plain CLIK).

use std::path::PathBuf;
use std::sync::Arc;

use nalgebra::Vector3;
use serde::Serialize;

use crate::diffusion::model::DiffusionModel;
use crate::diffusion::planner::{
    default_model_path, model_path_beside, plan_with_diffusion, spline_nodes, DiffusionOutcome, DiffusionReport,
    DiffusionSettings, SPLINE_NODES,
};
use crate::error::{Error, Result};
use crate::ffi::bridge;
use crate::kinematics::{forward_kinematics, point_position};
use crate::planning::clik::{self, ClikSettings, ClikWorkspace, NullspaceSettings};
use crate::planning::objective::{ObjectiveSettings, RmNormalization, RmSense};
use crate::planning::postprocess::{smooth, smooth_and_time, Shape, TimedTrajectory, TimingLimits};
use crate::planning::refine::{refine, RefineReport, RefineSettings};
use crate::planning::speed_limit::{time_with_speed_limit, SpeedLimit, SpeedProfile};
use crate::planning::validity::{CollisionChecker, ObstacleFilter};
use crate::reflected_mass::{reflected_mass, RmOptions};
use crate::robot::{ChainSpec, Payload, RobotModel};
use crate::trajectory::JointTrajectory;
use crate::workspace::Workspace;

/// Which planner.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Planner {
    #[serde(rename = "rrtstar")]
    RrtStar,
    #[serde(rename = "rrtstar-rm")]
    RrtStarRm,
    /// The diffusion model with start and goal guidance only (the paper's unguided DM).
    #[serde(rename = "dm")]
    Dm,
    /// The diffusion model with RM guidance (the paper's DM-RM).
    #[serde(rename = "dm-rm")]
    DmRm,
    /// The straight tip line to the goal by CLIK with the nullspace RM term (a control-method baseline).
    #[serde(rename = "clik-rm")]
    ClikRm,
    /// DM-RM samples seed RRT*-RM, whose result is refined (`planning::refine`).
    #[serde(rename = "hybrid")]
    Hybrid,
}

impl Planner {
    pub fn name(self) -> &'static str {
        match self {
            Planner::RrtStar => "rrtstar",
            Planner::RrtStarRm => "rrtstar-rm",
            Planner::Dm => "dm",
            Planner::DmRm => "dm-rm",
            Planner::ClikRm => "clik-rm",
            Planner::Hybrid => "hybrid",
        }
    }

    pub fn parse(text: &str) -> Result<Planner> {
        match text {
            "rrtstar" => Ok(Planner::RrtStar),
            "rrtstar-rm" => Ok(Planner::RrtStarRm),
            "dm" => Ok(Planner::Dm),
            "dm-rm" => Ok(Planner::DmRm),
            "clik-rm" => Ok(Planner::ClikRm),
            "hybrid" => Ok(Planner::Hybrid),
            other => Err(Error::Invalid(format!(
                "unknown planner '{other}' (choose rrtstar, rrtstar-rm, dm, dm-rm, clik-rm or hybrid)"
            ))),
        }
    }
}

/// What RRT* optimises.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ObjectiveKind {
    /// rmplan's ReflectedMassObjective (distance and RM, weighted by beta).
    ReflectedMass,
    /// OMPL's PathLengthOptimizationObjective in joint space: the reference for objective-cost benchmarks.
    JointPathLength,
}

/// How RRT* draws its samples.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sampler {
    /// Tip positions in the workspace box, solved by CLIK (with the nullspace RM term for rrtstar-rm).
    Clik,
    /// Joint values uniformly within the limits (OMPL's default sampler).
    Uniform,
}

/// Where the motion starts.
#[derive(Clone, Debug)]
pub enum Start {
    Configuration(Vec<f64>),
    /// A tip position, turned into a configuration by plain CLIK.
    TipPosition(Vector3<f64>),
}

/// A planning task and its settings.
#[derive(Clone, Debug)]
pub struct PlanSpec {
    pub urdf: PathBuf,
    pub base: Option<String>,
    pub tip: Option<String>,
    pub start: Start,
    pub goal_position: Vector3<f64>,
    /// Goal region radius (m).
    pub goal_tolerance: f64,
    /// Unit RM direction in base axes.
    pub direction: Vector3<f64>,
    pub planner: Planner,
    pub sense: RmSense,
    /// Distance weight; `None`: 0.2 for rrtstar-rm, 1 for rrtstar.
    pub beta: Option<f64>,
    /// How RM enters the cost; `None`: estimated from the robot (see `planning::objective`).
    pub rm_normalization: Option<RmNormalization>,
    /// Planning time (s).
    pub time_limit: f64,
    /// Stop after this many RRT* iterations instead (still capped by `time_limit`): with `seed`, the plan is
    /// then the same on every machine.
    pub max_iterations: Option<u64>,
    /// Waypoints of the output trajectory.
    pub waypoints: usize,
    pub scene: Option<PathBuf>,
    /// Robot collision capsules; `None`: `NAME.collision.json` beside the URDF when it exists, else the URDF's
    /// primitive collision elements.
    pub collision: Option<PathBuf>,
    /// Random seed (repeatable runs).
    pub seed: u64,
    /// RRT* steering range (rad, joint space).
    pub range: f64,
    pub goal_bias: f64,
    /// Tip-sampling box; `None`: the box around start and goal tips, grown by 0.15 m.
    pub workspace: Option<(Vector3<f64>, Vector3<f64>)>,
    /// Also check the robot against itself (pairs at least two joints apart that are apart in the neutral
    /// configuration: zero where the limits allow, else mid-range).
    pub self_collision: bool,
    /// Joint-space paths inserted into the RRT* tree before planning.
    /// Their joint names must be the chain's.
    pub seed_paths: Vec<JointTrajectory>,
    pub objective: ObjectiveKind,
    pub sampler: Sampler,
    /// Independent RRT* runs sharing the budget; the cheapest path is kept.
    pub runs: u32,
    /// Diffusion model of `dm`/`dm-rm`; `None`: `NAME_diffusion.dm` beside the URDF.
    pub model: Option<PathBuf>,
    /// Trajectories per guided diffusion batch.
    pub batch: usize,
    /// Guidance weights λ₁ (RM) and λ₂ (goal) of dm-rm and dm; `None`: the defaults of `diffusion::sampling`.
    pub rm_guidance: Option<f64>,
    pub goal_guidance: Option<f64>,
    /// RM-aware refinement of the timed trajectory (`planning::refine`) as the last step (hybrid always refines).
    pub refine: bool,
    /// hybrid: how many of the best valid DM-RM samples seed RRT*-RM.
    pub hybrid_seeds: usize,
    /// rrtstar-rm, minimising: seed the tree with the clik-rm path (the straight tip line with the nullspace RM
    /// descent) when that path is valid, so that every run starts from the same good route, and plan the line
    /// where its cumulative RM is below that of RRT*'s path (on by default; off, rrtstar-rm is the source paper's
    /// RRT*-RM). Not when maximising: RRT* then stays near the line, whose RM is far below what its own search
    /// reaches (BENCHMARKS.md). No other planner takes it.
    pub line_seed: bool,
    /// A rigid payload on the tip link: in M, RM and every planner's cost.
    pub payload: Option<Payload>,
    /// Time the final path so that the tip never exceeds the ISO/TS 15066 permissible speed of this body region.
    pub speed_limit: Option<SpeedLimit>,
}

impl PlanSpec {
    pub const DEFAULT_GOAL_TOLERANCE: f64 = 0.005;
    /// Planning budget (s): the last RRT* iteration may overrun it by ~15 ms, so plans are ready within 1 s.
    pub const DEFAULT_TIME: f64 = 0.9;
    pub const DEFAULT_WAYPOINTS: usize = 48;
    pub const DEFAULT_RANGE: f64 = 0.5;
    pub const DEFAULT_GOAL_BIAS: f64 = 0.05;
    /// Two runs of half the budget each: on the paper task a half budget gives nearly the same RM, and a second
    /// tree avoids the poor routes that one run sometimes commits to early (BENCHMARKS.md, issue 6).
    pub const DEFAULT_RUNS: u32 = 2;
    pub const MAX_RUNS: u32 = 64;
    /// hybrid: seeds from the DM-RM batch, and RRT*'s share of the plan's time (the batch takes ~0.8 s; on the
    /// paper task 0.2, 0.4 and 0.6 s of RRT* gave the same cumulative RM on seeds 1–5, the refinement does the rest).
    pub const DEFAULT_HYBRID_SEEDS: usize = 3;
    pub const DEFAULT_HYBRID_TIME: f64 = 0.3;

    /// The planning budget `planner` gets when none is given: hybrid's RRT* refines seeds, the others search.
    pub fn default_time(planner: Planner) -> f64 {
        match planner {
            Planner::Hybrid => Self::DEFAULT_HYBRID_TIME,
            _ => Self::DEFAULT_TIME,
        }
    }

    pub fn new(urdf: impl Into<PathBuf>, start: Start, goal_position: Vector3<f64>, direction: Vector3<f64>) -> Self {
        PlanSpec {
            urdf: urdf.into(),
            base: None,
            tip: None,
            start,
            goal_position,
            goal_tolerance: Self::DEFAULT_GOAL_TOLERANCE,
            direction,
            planner: Planner::RrtStarRm,
            sense: RmSense::Minimize,
            beta: None,
            rm_normalization: None,
            time_limit: Self::DEFAULT_TIME,
            max_iterations: None,
            waypoints: Self::DEFAULT_WAYPOINTS,
            scene: None,
            collision: None,
            seed: 1,
            range: Self::DEFAULT_RANGE,
            goal_bias: Self::DEFAULT_GOAL_BIAS,
            workspace: None,
            self_collision: false,
            seed_paths: Vec::new(),
            objective: ObjectiveKind::ReflectedMass,
            sampler: Sampler::Clik,
            runs: Self::DEFAULT_RUNS,
            model: None,
            batch: crate::diffusion::planner::DEFAULT_BATCH,
            rm_guidance: None,
            goal_guidance: None,
            refine: false,
            hybrid_seeds: Self::DEFAULT_HYBRID_SEEDS,
            line_seed: true,
            payload: None,
            speed_limit: None,
        }
    }
}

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

/// What rrtstar-rm's line seed did.
#[derive(Clone, Debug, Serialize)]
pub struct LineSeedReport {
    /// Whether the clik-rm path was valid and seeded the tree.
    pub used: bool,
    /// RRT*'s cost of it: RRT*'s own path costs at most this (null where it was not used).
    pub path_cost: Option<f64>,
    /// Why it was not used (the line is blocked, leaves the joint limits, ...): RRT* then planned alone.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub skipped_because: Option<String>,
    /// Cumulative RM of RRT*'s path and of the line, each post-processed (null where that failed), and "rrt" or
    /// "line": the lower, which the plan is.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub chosen: Option<&'static str>,
    pub rrt_cumulative_rm: f64,
    pub line_cumulative_rm: f64,
}

impl LineSeedReport {
    /// Used, or skipped for this reason; nothing planned yet.
    fn new(skipped_because: Option<String>) -> LineSeedReport {
        LineSeedReport {
            used: skipped_because.is_none(),
            path_cost: None,
            skipped_because,
            chosen: None,
            rrt_cumulative_rm: f64::NAN,
            line_cumulative_rm: f64::NAN,
        }
    }
}

/// What the hybrid planner did.
#[derive(Clone, Debug, Serialize)]
pub struct HybridReport {
    /// Cumulative RM of each seed (the DM-RM samples, best first).
    pub seed_cumulative_rm: Vec<f64>,
    /// RRT*-RM's cost of each seed path (null where a seed did not reach the goal region in its tree).
    pub seed_path_costs: Vec<f64>,
    /// RRT*-RM's cost of its path (never above the cheapest seed's).
    pub rrt_path_cost: f64,
    /// Cumulative RM after smoothing, timing and refinement: of RRT*'s path (null if its post-processing failed),
    /// and of the best seed on its own.
    pub rrt_cumulative_rm: f64,
    pub best_seed_cumulative_rm: f64,
    /// "rrt" or "seed": the route with the better cumulative RM, which the plan is.
    pub chosen: &'static str,
    pub diffusion_time_s: f64,
    pub rrt_time_s: f64,
}

fn lcg(state: &mut u64) -> f64 {
    *state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    (*state >> 11) as f64 / (1u64 << 53) as f64
}

/// IK solutions tried as the start of a plan from a tip position.
const START_CANDIDATES: usize = 16;

fn array3(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

impl PlanSpec {
    /// The most output waypoints a plan may ask for (each is evaluated and written out).
    pub const MAX_WAYPOINTS: usize = 100_000;
    pub const MAX_HYBRID_SEEDS: usize = 64;
    /// Time limits from this many seconds on mean "no time limit" (a deadline that far ahead would overflow
    /// OMPL's clock).
    pub const UNLIMITED_TIME: f64 = 1e6;

    /// A planning time must be a positive number (`inf` and values from [`Self::UNLIMITED_TIME`] on: none).
    pub fn check_time_limit(time: f64) -> Result<()> {
        if time > 0.0 {
            Ok(())
        } else {
            Err(Error::Invalid(format!("planning time must be a positive number of seconds, got {time}")))
        }
    }

    /// Check the settings that do not depend on the robot; `clik_tolerance` is the IK position tolerance.
    fn validate(&self, clik_tolerance: f64) -> Result<()> {
        let check_positive = |v: f64, what: &str| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(Error::Invalid(format!("{what} must be a positive number, got {v}")))
            }
        };
        check_positive(self.goal_tolerance, "goal tolerance")?;
        if self.goal_tolerance <= clik_tolerance {
            return Err(Error::Invalid(format!(
                "goal tolerance {} m is not above the IK tolerance {clik_tolerance} m: goal states cannot be placed \
                 that precisely",
                self.goal_tolerance
            )));
        }
        Self::check_time_limit(self.time_limit)?;
        check_positive(self.range, "range")?;
        if !(2..=Self::MAX_WAYPOINTS).contains(&self.waypoints) {
            return Err(Error::Invalid(format!(
                "the number of waypoints must be between 2 and {}, got {}",
                Self::MAX_WAYPOINTS,
                self.waypoints
            )));
        }
        if !(1..=Self::MAX_RUNS).contains(&self.runs) {
            return Err(Error::Invalid(format!(
                "the number of runs must be between 1 and {}, got {}",
                Self::MAX_RUNS,
                self.runs
            )));
        }
        if !(1..=crate::diffusion::sampling::MAX_BATCH).contains(&self.batch) {
            return Err(Error::Invalid(format!(
                "the diffusion batch must be between 1 and {}, got {}",
                crate::diffusion::sampling::MAX_BATCH,
                self.batch
            )));
        }
        if !(0.0..=1.0).contains(&self.goal_bias) {
            return Err(Error::Invalid("goal bias must be in [0, 1]".into()));
        }
        if !self.goal_position.iter().all(|v| v.is_finite()) {
            return Err(Error::Invalid("goal position must be finite".into()));
        }
        if self.beta.is_some_and(|b| !(0.0..=1.0).contains(&b)) {
            return Err(Error::Invalid(format!("beta must be in [0, 1], got {}", self.beta.unwrap_or(f64::NAN))));
        }
        let diffusion = matches!(self.planner, Planner::Dm | Planner::DmRm | Planner::ClikRm);
        let name = self.planner.name();
        if diffusion {
            // RRT*'s settings cannot act on a diffusion planner: refuse them rather than ignore them.
            let ignored = [
                (self.beta.is_some(), "--beta"),
                (self.rm_normalization.is_some(), "--rm-normalization"),
                (self.max_iterations.is_some(), "--iterations"),
                (self.runs != Self::DEFAULT_RUNS, "--runs"),
                (self.sampler != Sampler::Clik, "--sampler"),
                (self.time_limit != Self::DEFAULT_TIME, "--time"),
                (self.range != Self::DEFAULT_RANGE, "--range"),
                (!self.seed_paths.is_empty(), "--seed-path"),
            ];
            if let Some((_, flag)) = ignored.iter().find(|(set, _)| *set) {
                return Err(Error::Invalid(format!("{flag} is a setting of the RRT* planners, not of {name}")));
            }
            if self.planner == Planner::ClikRm
                && (self.model.is_some()
                    || self.batch != crate::diffusion::planner::DEFAULT_BATCH
                    || self.rm_guidance.is_some()
                    || self.goal_guidance.is_some())
            {
                return Err(Error::Invalid(
                    "--model, --batch and the guidance weights are settings of dm and dm-rm".into(),
                ));
            }
            if self.planner == Planner::Dm && self.sense == RmSense::Maximize {
                return Err(Error::Invalid(
                    "maximising has no effect with the dm planner (no RM guidance): use --planner dm-rm".into(),
                ));
            }
            if self.planner == Planner::Dm && self.rm_guidance.is_some() {
                return Err(Error::Invalid("--rm-guidance needs RM guidance: use --planner dm-rm".into()));
            }
            for (weight, flag) in [(self.rm_guidance, "--rm-guidance"), (self.goal_guidance, "--goal-guidance")] {
                if weight.is_some_and(|w| !(w.is_finite() && w >= 0.0)) {
                    return Err(Error::Invalid(format!("{flag} must be a number >= 0")));
                }
            }
        } else if self.planner == Planner::Hybrid {
            if self.refine {
                return Err(Error::Invalid(
                    "hybrid always refines its trajectory: --refine has no effect on it".into(),
                ));
            }
            if !(1..=Self::MAX_HYBRID_SEEDS).contains(&self.hybrid_seeds) {
                return Err(Error::Invalid(format!(
                    "the hybrid planner's seeds must be between 1 and {}, got {}",
                    Self::MAX_HYBRID_SEEDS,
                    self.hybrid_seeds
                )));
            }
            for (weight, flag) in [(self.rm_guidance, "--rm-guidance"), (self.goal_guidance, "--goal-guidance")] {
                if weight.is_some_and(|w| !(w.is_finite() && w >= 0.0)) {
                    return Err(Error::Invalid(format!("{flag} must be a number >= 0")));
                }
            }
        } else if self.model.is_some()
            || self.batch != crate::diffusion::planner::DEFAULT_BATCH
            || self.rm_guidance.is_some()
            || self.goal_guidance.is_some()
        {
            return Err(Error::Invalid(format!(
                "--model, --batch and the guidance weights are settings of dm and dm-rm, not of {name}"
            )));
        }
        if !self.line_seed && self.planner != Planner::RrtStarRm {
            return Err(Error::Invalid(format!(
                "--no-line-seed turns off rrtstar-rm's seeding with the clik-rm path: it is not a setting of {name}"
            )));
        }
        if !self.line_seed && self.sense == RmSense::Maximize {
            return Err(Error::Invalid(
                "--no-line-seed has no effect when maximising: rrtstar-rm seeds its tree with the clik-rm path only \
                 when minimising"
                    .into(),
            ));
        }
        if self.planner != Planner::Hybrid && self.hybrid_seeds != Self::DEFAULT_HYBRID_SEEDS {
            return Err(Error::Invalid(format!("--hybrid-seeds is a setting of hybrid, not of {name}")));
        }
        if self.sense == RmSense::Maximize && self.planner == Planner::RrtStar && self.beta.unwrap_or(1.0) == 1.0 {
            return Err(Error::Invalid(
                "maximising has no effect with the rrtstar planner at beta = 1 (its cost is path length alone): \
                 use --planner rrtstar-rm, or a beta below 1"
                    .into(),
            ));
        }
        Ok(())
    }
}

/// Candidate start configurations for a tip position, in a fixed order that does not depend on the plan's seed:
/// plain CLIK from the neutral configuration, then from deterministic pseudo-random ones within the limits, each
/// with whole turns of its revolute joints folded towards zero. The planning session picks among them.
pub fn start_candidates(model: &RobotModel, target: &Vector3<f64>, count: usize) -> Vec<Vec<f64>> {
    let settings = ClikSettings::new(model);
    let mut buffers = ClikWorkspace::new(model);
    let mut q = vec![0.0; model.dof()];
    let mut state = 0x9e37_79b9_7f4a_7c15;
    let mut start = model.neutral_configuration();
    let mut found: Vec<Vec<f64>> = Vec::new();
    for _ in 0..4 * count {
        if found.len() == count {
            break;
        }
        let distinct = |q: &[f64]| found.iter().all(|f| f.iter().zip(q).any(|(a, b)| (a - b).abs() > 1e-3));
        if clik::solve(model, &mut buffers, &start, target, &settings, &mut q).is_some() {
            model.fold_turns(&mut q);
            if distinct(&q) {
                found.push(q.clone());
            }
        }
        for (v, j) in start.iter_mut().zip(model.joints()) {
            let (lo, hi) = (j.lower.max(-std::f64::consts::PI), j.upper.min(std::f64::consts::PI));
            *v = lo + (hi - lo) * lcg(&mut state);
        }
    }
    found
}

impl PlanSpec {
    /// The robot of the plan: the chain from the URDF, with the payload attached.
    pub fn load_model(&self) -> Result<RobotModel> {
        let mut model =
            RobotModel::from_urdf_file(&self.urdf, &ChainSpec::new(self.base.as_deref(), self.tip.as_deref()))?;
        if let Some(payload) = &self.payload {
            model.attach_payload(payload);
        }
        Ok(model)
    }
}

/// Plan, smooth, time and evaluate.
pub fn plan(spec: &PlanSpec) -> Result<Plan> {
    let model = Arc::new(spec.load_model()?);
    let clik = ClikSettings::new(&model);
    spec.validate(clik.tolerance)?;
    let candidates = match &spec.start {
        Start::Configuration(q) => {
            model.check_configuration(q)?;
            if !model.within_limits(q) {
                return Err(Error::Invalid("start configuration is outside the joint limits".into()));
            }
            vec![q.clone()]
        }
        Start::TipPosition(p) => {
            let found = start_candidates(&model, p, START_CANDIDATES);
            if found.is_empty() {
                return Err(Error::Invalid(format!(
                    "start position ({:.4}, {:.4}, {:.4}) is unreachable",
                    p.x, p.y, p.z
                )));
            }
            found
        }
    };
    match spec.planner {
        Planner::RrtStar | Planner::RrtStarRm => plan_rrt(spec, model, clik, candidates),
        Planner::Dm | Planner::DmRm => plan_diffusion(spec, model, candidates),
        Planner::ClikRm => plan_clik_rm(spec, model, candidates),
        Planner::Hybrid => plan_hybrid(spec, model, clik, candidates),
    }
}

/// What a planner stage hands to post-processing beside its path.
struct Solved {
    path_nodes: Vec<Vec<f64>>,
    planning_time_s: f64,
    first_solution_time_s: Option<f64>,
    beta: f64,
    iterations: u64,
    tree_size: u64,
    path_cost: f64,
    diffusion: Option<DiffusionReport>,
    hybrid: Option<HybridReport>,
    /// RRT*'s cost of each seed path.
    seed_costs: Vec<f64>,
}

impl Solved {
    /// The path of a planner without a tree or a path cost (dm, dm-rm, clik-rm).
    fn without_tree(path_nodes: Vec<Vec<f64>>, planning_time_s: f64, diffusion: Option<DiffusionReport>) -> Solved {
        Solved {
            path_nodes,
            planning_time_s,
            first_solution_time_s: None,
            beta: 0.0,
            iterations: 0,
            tree_size: 0,
            path_cost: f64::NAN,
            diffusion,
            hybrid: None,
            seed_costs: Vec::new(),
        }
    }
}

/// RRT* (rrtstar, rrtstar-rm) in the C++ OMPL session.
fn plan_rrt(spec: &PlanSpec, model: Arc<RobotModel>, clik: ClikSettings, candidates: Vec<Vec<f64>>) -> Result<Plan> {
    let t0 = std::time::Instant::now();
    let seeded = spec.line_seed && spec.planner == Planner::RrtStarRm && spec.sense == RmSense::Minimize;
    let (spec, candidates, line_seed) = match seeded {
        true => line_seeded(spec, &model, candidates)?,
        false => (spec.clone(), candidates, None),
    };
    let seeding_time_s = t0.elapsed().as_secs_f64();
    let (mut solved, session) = solve_rrt(&spec, &model, clik, &candidates)?;
    solved.planning_time_s += seeding_time_s;
    let mut is_valid = |q: &[f64]| session.is_valid(q);
    let Some(mut report) = line_seed else {
        return finish(&spec, &model, solved, &mut is_valid);
    };
    if !report.used {
        let mut plan = finish(&spec, &model, solved, &mut is_valid)?;
        plan.line_seed = Some(report);
        return Ok(plan);
    }
    // The line is the last seed path. RRT* keeps a path of its own cost at most the line's, but that cost (path
    // length and RM along the path) is not the cumulative RM over the timed waypoints: post-process both routes
    // and keep the one with the lower cumulative RM, as hybrid does with its seeds.
    let line_path = spec.seed_paths.last().map(|p| p.positions.clone()).unwrap_or_default();
    report.path_cost = solved.seed_costs.last().copied();
    let mut line_solved = Solved::without_tree(line_path, solved.planning_time_s, None);
    line_solved.beta = solved.beta;
    line_solved.path_cost = report.path_cost.unwrap_or(f64::NAN);
    (line_solved.iterations, line_solved.tree_size) = (solved.iterations, solved.tree_size);
    line_solved.first_solution_time_s = solved.first_solution_time_s;
    let rrt_plan = finish(&spec, &model, solved, &mut is_valid);
    let line_plan = finish(&spec, &model, line_solved, &mut is_valid);
    report.rrt_cumulative_rm = rrt_plan.as_ref().map_or(f64::NAN, |p| p.cumulative_rm);
    report.line_cumulative_rm = line_plan.as_ref().map_or(f64::NAN, |p| p.cumulative_rm);
    let (mut plan, line_chosen) = better_route(rrt_plan, line_plan, spec.sense)?;
    report.chosen = Some(if line_chosen { "line" } else { "rrt" });
    plan.planning_time_s = t0.elapsed().as_secs_f64();
    plan.line_seed = Some(report);
    Ok(plan)
}

/// Of two post-processed routes, the one with the better cumulative RM (the first on a tie, or where the second
/// failed); whether it is the second. An error only where both failed.
fn better_route(first: Result<Plan>, second: Result<Plan>, sense: RmSense) -> Result<(Plan, bool)> {
    let better = |a: f64, b: f64| match sense {
        RmSense::Minimize => a < b,
        RmSense::Maximize => a > b,
    };
    match (first, second) {
        (Ok(first), Ok(second)) if better(second.cumulative_rm, first.cumulative_rm) => Ok((second, true)),
        (Ok(first), _) => Ok((first, false)),
        (Err(_), Ok(second)) => Ok((second, true)),
        (Err(e), Err(_)) => Err(e),
    }
}

/// rrtstar-rm's line seed: the clik-rm path from the start that RRT* will use, added to the seed paths. Where that
/// path is invalid, RRT* plans alone and the report says why. Measured on the held-out task set (BENCHMARKS.md,
/// issue 6), seed and choice bring the largest spread over seeds from 11.6% to 2.7% and lower the mean on every
/// task; on most of them the line wins.
fn line_seeded(
    spec: &PlanSpec,
    model: &RobotModel,
    candidates: Vec<Vec<f64>>,
) -> Result<(PlanSpec, Vec<Vec<f64>>, Option<LineSeedReport>)> {
    let checker = scene_checker(spec, model)?;
    let skipped = |why: String| Some(LineSeedReport::new(Some(why)));
    let start = match choose_start(model, &candidates, &spec.goal_position, &checker, &|_| true) {
        Ok(q) => q.to_vec(),
        // No valid start: RRT*'s session refuses it too, and names the obstacle or the limit.
        Err(e) => return Ok((spec.clone(), candidates, skipped(e.to_string()))),
    };
    let line = crate::planning::clik_rm::straight_line_path(
        model,
        &start,
        &spec.goal_position,
        &spec.direction,
        spec.sense,
        spec.waypoints,
        &checker,
    );
    match line {
        Ok(positions) => {
            let mut seeded = spec.clone();
            seeded.start = Start::Configuration(start.clone());
            seeded.seed_paths.push(JointTrajectory { joint_names: model.joint_names(), positions });
            Ok((seeded, vec![start], Some(LineSeedReport::new(None))))
        }
        // Planned as without the line seed.
        Err(e) => Ok((spec.clone(), candidates, skipped(e.to_string()))),
    }
}

/// The RRT* stage: the planner's path, and the session whose validity checker post-processing uses. The
/// objective and sampler are rrtstar-rm's unless `spec.planner` is rrtstar.
fn solve_rrt(
    spec: &PlanSpec,
    model: &RobotModel,
    mut clik: ClikSettings,
    candidates: &[Vec<f64>],
) -> Result<(Solved, cxx::UniquePtr<bridge::PlanningSession>)> {
    let n = model.dof();
    let mut ws = Workspace::new(&model);
    forward_kinematics(&model, &mut ws, &candidates[0]);
    let tip = model.tip_point();
    let start_tip = point_position(&ws, &tip);

    let (rm_planner, default_beta) = match spec.planner {
        Planner::RrtStar => (false, 1.0),
        _ => (true, ObjectiveSettings::DEFAULT_BETA),
    };
    let beta = spec.beta.unwrap_or(default_beta);
    let collision = spec.collision.as_ref().map(|p| p.display().to_string()).unwrap_or_default();
    let (lo, hi) = spec.workspace.unwrap_or_else(|| {
        let margin = Vector3::repeat(0.15);
        (start_tip.inf(&spec.goal_position) - margin, start_tip.sup(&spec.goal_position) + margin)
    });
    for seed_path in &spec.seed_paths {
        seed_path.check_joints(&model.joint_names()).map_err(|e| Error::Invalid(format!("seed path: {e}")))?;
    }
    let maximize = spec.sense == RmSense::Maximize;
    let sense = spec.sense;
    if rm_planner {
        clik = clik.with_nullspace(spec.direction, sense);
    }
    let nullspace_step = clik.nullspace.as_ref().map_or(0.0, |ns| ns.step);
    let request = bridge::PlanRequest {
        urdf: spec.urdf.display().to_string(),
        base: spec.base.clone().unwrap_or_default(),
        tip: spec.tip.clone().unwrap_or_default(),
        payload_mass: spec.payload.map_or(0.0, |p| p.mass),
        payload_com: spec.payload.map_or([0.0; 3], |p| [p.com.x, p.com.y, p.com.z]),
        payload_inertia: spec.payload.map_or([0.0; 6], |p| p.inertia),
        start_candidates: candidates.iter().flatten().copied().collect(),
        goal_position: array3(&spec.goal_position),
        goal_tolerance: spec.goal_tolerance,
        objective: bridge::ObjectiveConfig {
            direction: array3(&spec.direction),
            beta,
            maximize,
            joint_weight: ObjectiveSettings::DEFAULT_JOINT_WEIGHT,
            auto_normalization: spec.rm_normalization.is_none(),
            rm_offset: spec.rm_normalization.map_or(0.0, |n| n.offset),
            rm_scale: spec.rm_normalization.map_or(1.0, |n| n.scale),
            link: String::new(),
            point: [0.0; 3],
        },
        clik: bridge::ClikConfig {
            nullspace: clik.nullspace.is_some(),
            direction: array3(&spec.direction),
            maximize,
            step: nullspace_step,
            max_travel: clik.nullspace.as_ref().map_or(NullspaceSettings::DEFAULT_MAX_TRAVEL, |ns| ns.max_travel),
            tolerance: clik.tolerance,
            max_iterations: clik.max_iterations as u32,
            has_orientation: false,
            orientation: [0.0; 9],
        },
        time_limit: if spec.time_limit >= PlanSpec::UNLIMITED_TIME { f64::INFINITY } else { spec.time_limit },
        max_iterations: spec.max_iterations.unwrap_or(0),
        seed: spec.seed,
        range: spec.range,
        goal_bias: spec.goal_bias,
        workspace_min: array3(&lo),
        workspace_max: array3(&hi),
        scene_file: spec.scene.as_ref().map(|p| p.display().to_string()).unwrap_or_default(),
        collision_file: collision,
        self_collision_reference: if spec.self_collision { model.neutral_configuration() } else { Vec::new() },
        seed_paths: spec.seed_paths.iter().flat_map(|p| p.positions.iter().flatten()).copied().collect(),
        seed_path_lengths: spec.seed_paths.iter().map(|p| p.positions.len() as u64).collect(),
        path_length_objective: spec.objective == ObjectiveKind::JointPathLength,
        uniform_sampler: spec.sampler == Sampler::Uniform,
        runs: spec.runs,
    };
    let mut session = bridge::new_planning_session(&request).map_err(|e| Error::Invalid(e.what().to_string()))?;
    let result = session.pin_mut().solve().map_err(|e| Error::Invalid(e.what().to_string()))?;
    if !result.exact {
        let closest = if result.goal_distance.is_finite() {
            format!(" (closest approach {:.4} m from the goal)", result.goal_distance)
        } else {
            String::new()
        };
        // Name the budget that ran out.
        let budget = match spec.max_iterations {
            Some(i) if result.iterations >= i => format!("{i} iterations"),
            _ => format!("{} s of planning", spec.time_limit),
        };
        return Err(Error::Invalid(format!("no solution within {budget}{closest}")));
    }
    let mut path_nodes: Vec<Vec<f64>> = result.path.chunks(n).map(<[f64]>::to_vec).collect();
    // OMPL wraps continuous joints into [-π, π]; the trajectory continues from the start as given.
    let start = &candidates[result.start_index.min(candidates.len() - 1)];
    model.unwrap_path(start, &mut path_nodes);

    let solved = Solved {
        path_nodes,
        planning_time_s: result.planning_time,
        first_solution_time_s: (result.first_solution_time >= 0.0).then_some(result.first_solution_time),
        beta,
        iterations: result.iterations,
        tree_size: result.tree_size,
        path_cost: result.best_cost,
        diffusion: None,
        hybrid: None,
        seed_costs: result.seed_costs.iter().copied().collect(),
    };
    Ok((solved, session))
}

/// DM and DM-RM: one guided batch of the diffusion model, checked in the same FCL scene.
fn plan_diffusion(spec: &PlanSpec, model: Arc<RobotModel>, candidates: Vec<Vec<f64>>) -> Result<Plan> {
    let t0 = std::time::Instant::now();
    if !spec.seed_paths.is_empty() {
        return Err(Error::Invalid("seed paths seed RRT*: the dm and dm-rm planners take none".into()));
    }
    let (_, outcome, checker) = diffusion_batch(spec, &model, &candidates, spec.planner == Planner::DmRm)?;
    let planning_time_s = t0.elapsed().as_secs_f64();
    let solved = |path_nodes| Solved::without_tree(path_nodes, planning_time_s, Some(outcome.report.clone()));
    let mut is_valid = |q: &[f64]| checker.is_valid(&model, q);
    // The spline through evenly spaced waypoints of the sample; where it (or its polyline) collides, through all.
    finish(spec, &model, solved(outcome.spline_nodes), &mut is_valid)
        .or_else(|_| finish(spec, &model, solved(outcome.path), &mut is_valid))
}

/// One guided batch of the diffusion model (RM guidance when `rm_guided`) from the start among `candidates` that
/// the model knows and that reaches the goal best; with the chosen start and the scene's checker.
fn diffusion_batch(
    spec: &PlanSpec,
    model: &RobotModel,
    candidates: &[Vec<f64>],
    rm_guided: bool,
) -> Result<(Vec<f64>, DiffusionOutcome, CollisionChecker)> {
    let model_path = match &spec.model {
        Some(path) => path.clone(),
        None => default_model_path(&spec.urdf).ok_or_else(|| {
            Error::Invalid(format!(
                "no diffusion model: give --model, or train one (rmplan train) as {}",
                model_path_beside(&spec.urdf).display()
            ))
        })?,
    };
    let device = burn::tensor::Device::flex();
    let dm = DiffusionModel::read(&model_path, &device)?;
    dm.check_robot(model)?;
    // Diffusion plans keep the model's waypoints, so that they compare waypoint for waypoint (the paper's Table I).
    if spec.waypoints != dm.info.horizon {
        return Err(Error::Invalid(format!(
            "the diffusion model's horizon is {} waypoints, but {} were asked for (--waypoints)",
            dm.info.horizon, spec.waypoints
        )));
    }
    let checker = scene_checker(spec, model)?;
    let norm = &dm.info.normalization;
    let start = choose_start(model, candidates, &spec.goal_position, &checker, &|q| norm.start_is_inside(q))?;
    let rm = rm_guided.then_some((spec.direction, spec.sense));
    let mut settings = DiffusionSettings::new(rm, spec.goal_tolerance, spec.seed);
    settings.batch = spec.batch;
    if let (Some(weight), Some(rm)) = (spec.rm_guidance, settings.guidance.rm.as_mut()) {
        rm.weight = weight;
    }
    if let Some(weight) = spec.goal_guidance {
        settings.guidance.goal_weight = weight;
    }
    let outcome = plan_with_diffusion(
        model,
        &dm,
        &model_path,
        start,
        &spec.goal_position,
        &spec.direction,
        spec.sense,
        &checker,
        &settings,
        &device,
    )?;
    Ok((start.to_vec(), outcome, checker))
}

/// hybrid: the best DM-RM samples seed RRT*-RM, which refines them for its time budget; its path and the best
/// seed on its own both go through smoothing, timing and refinement, and the one with the better cumulative RM is
/// the plan. So the plan is never worse than its best seed: in cumulative RM by this choice, in RRT*'s cost
/// because the seeds are in its tree from the start.
fn plan_hybrid(spec: &PlanSpec, model: Arc<RobotModel>, clik: ClikSettings, candidates: Vec<Vec<f64>>) -> Result<Plan> {
    let t0 = std::time::Instant::now();
    let (start, outcome, checker) = diffusion_batch(spec, &model, &candidates, true)?;
    let diffusion_time_s = t0.elapsed().as_secs_f64();
    let better = |a: f64, b: f64| match spec.sense {
        RmSense::Minimize => a < b,
        RmSense::Maximize => a > b,
    };
    let mut samples = outcome.report.samples.clone();
    samples.sort_by(|a, b| {
        if better(a.cumulative_rm, b.cumulative_rm) {
            std::cmp::Ordering::Less
        } else if better(b.cumulative_rm, a.cumulative_rm) {
            std::cmp::Ordering::Greater
        } else {
            std::cmp::Ordering::Equal
        }
    });
    samples.truncate(spec.hybrid_seeds);
    let mut rrt_spec = spec.clone();
    rrt_spec.start = Start::Configuration(start.clone());
    let joint_names = model.joint_names();
    let dm_seeds =
        samples.iter().map(|s| JointTrajectory { joint_names: joint_names.clone(), positions: s.positions.clone() });
    rrt_spec.seed_paths = dm_seeds.chain(spec.seed_paths.iter().cloned()).collect();
    let t_rrt = std::time::Instant::now();
    let (mut rrt, session) = solve_rrt(&rrt_spec, &model, clik, std::slice::from_ref(&start))?;
    let rrt_time_s = t_rrt.elapsed().as_secs_f64();

    let mut final_spec = spec.clone();
    final_spec.refine = true;
    let seed_costs: Vec<f64> = rrt.seed_costs.clone();
    rrt.diffusion = Some(outcome.report.clone());
    let rrt_path_cost = rrt.path_cost;
    let beta = rrt.beta;
    let rrt_plan = finish(&final_spec, &model, rrt, &mut |q: &[f64]| session.is_valid(q));
    // The best seed alone, post-processed as dm-rm does (the spline through a few of its waypoints, else all).
    let best = &samples[0];
    let seed_solved = |nodes: Vec<Vec<f64>>| {
        let mut solved = Solved::without_tree(nodes, 0.0, Some(outcome.report.clone()));
        solved.beta = beta;
        solved.path_cost = seed_costs.first().copied().unwrap_or(f64::INFINITY);
        solved
    };
    let mut is_valid = |q: &[f64]| checker.is_valid(&model, q);
    let seed_plan =
        finish(&final_spec, &model, seed_solved(spline_nodes(&best.positions, SPLINE_NODES)), &mut is_valid)
            .or_else(|_| finish(&final_spec, &model, seed_solved(best.positions.clone()), &mut is_valid))?;
    let rrt_cumulative_rm = rrt_plan.as_ref().map_or(f64::NAN, |p| p.cumulative_rm);
    let (mut plan, seed_chosen) = better_route(rrt_plan, Ok(seed_plan.clone()), spec.sense)?;
    let chosen = if seed_chosen { "seed" } else { "rrt" };
    plan.hybrid = Some(HybridReport {
        seed_cumulative_rm: samples.iter().map(|s| s.cumulative_rm).collect(),
        seed_path_costs: seed_costs,
        rrt_path_cost,
        rrt_cumulative_rm,
        best_seed_cumulative_rm: seed_plan.cumulative_rm,
        chosen,
        diffusion_time_s,
        rrt_time_s,
    });
    plan.planning_time_s = t0.elapsed().as_secs_f64();
    Ok(plan)
}

/// clik-rm: the straight tip line by CLIK with nullspace RM descent, checked in the same FCL scene.
fn plan_clik_rm(spec: &PlanSpec, model: Arc<RobotModel>, candidates: Vec<Vec<f64>>) -> Result<Plan> {
    let t0 = std::time::Instant::now();
    let checker = scene_checker(spec, &model)?;
    let start = choose_start(&model, &candidates, &spec.goal_position, &checker, &|_| true)?;
    let path = crate::planning::clik_rm::straight_line_path(
        &model,
        start,
        &spec.goal_position,
        &spec.direction,
        spec.sense,
        spec.waypoints,
        &checker,
    )?;
    let solved = Solved::without_tree(path, t0.elapsed().as_secs_f64(), None);
    finish(spec, &model, solved, &mut |q: &[f64]| checker.is_valid(&model, q))
}

/// The FCL scene of a plan (obstacles, robot shapes, optional self-collision) for the planners that run in Rust.
fn scene_checker(spec: &PlanSpec, model: &RobotModel) -> Result<CollisionChecker> {
    CollisionChecker::new(
        model,
        &spec.urdf,
        (spec.base.as_deref(), spec.tip.as_deref()),
        spec.scene.as_deref(),
        &ObstacleFilter::All,
        spec.collision.as_deref(),
        spec.self_collision.then(|| model.neutral_configuration()),
    )
}

/// The start among the candidates, as the RRT* session chooses it: collision-free, and the IK branch that reaches
/// the goal by the shortest collision-free joint motion (plain CLIK from it); candidates that are not `preferred`
/// come last.
fn choose_start<'a>(
    model: &RobotModel,
    candidates: &'a [Vec<f64>],
    goal: &Vector3<f64>,
    checker: &CollisionChecker,
    preferred: &dyn Fn(&[f64]) -> bool,
) -> Result<&'a [f64]> {
    let clik_settings = ClikSettings::new(model);
    let mut buffers = ClikWorkspace::new(model);
    let mut reached = vec![0.0; model.dof()];
    let mut motion = Vec::new();
    let mut best: Option<(f64, &Vec<f64>)> = None;
    for q in candidates {
        if checker.contact(q)?.is_some() {
            continue;
        }
        let mut score = if preferred(q) { 0.0 } else { 1e9 };
        if candidates.len() > 1 {
            score += match clik::solve(model, &mut buffers, q, goal, &clik_settings, &mut reached) {
                Some(_) => {
                    let blocked = checker.motion_contact(q, &reached, &mut motion)?.is_some();
                    model.joint_distance(q, &reached) + if blocked { 1e3 } else { 0.0 }
                }
                None => 1e6,
            };
        }
        if best.is_none_or(|(s, _)| score < s) {
            best = Some((score, q));
        }
    }
    match best {
        Some((_, q)) => Ok(q),
        None => Err(Error::Invalid(if candidates.len() == 1 {
            "start configuration is in collision".into()
        } else {
            format!("none of the {} IK solutions for the start position is collision-free", candidates.len())
        })),
    }
}

/// Smooth, time and evaluate a planner's joint path (every planner's common post-processing).
fn finish(
    spec: &PlanSpec,
    model: &RobotModel,
    solved: Solved,
    is_valid: &mut dyn FnMut(&[f64]) -> bool,
) -> Result<Plan> {
    let lower: Vec<f64> = model.joints().iter().map(|j| j.lower).collect();
    let upper: Vec<f64> = model.joints().iter().map(|j| j.upper).collect();
    let timing = timing_limits(model);
    let (mut trajectory, shape) =
        smooth_and_time(&solved.path_nodes, &lower, &upper, &timing, spec.waypoints, CHECK_RESOLUTION, is_valid)?;
    let mut refinement = None;
    if spec.refine {
        let mut settings = RefineSettings::new(spec.direction, spec.sense, spec.goal_position, spec.goal_tolerance);
        settings.check_resolution = CHECK_RESOLUTION;
        let (refined, report) = refine(model, &trajectory, &timing, &settings, is_valid)?;
        trajectory = refined;
        refinement = Some(report);
    }
    let mut iso15066 = None;
    if let Some(limit) = &spec.speed_limit {
        // The final path (refined or not) through all its waypoints, timed again within the permissible speed.
        let (curve, curve_shape) = smooth(&trajectory.positions, &lower, &upper, CHECK_RESOLUTION, is_valid)?;
        let (timed, profile) = time_with_speed_limit(model, &curve, curve_shape, &timing, limit, spec.waypoints)?;
        trajectory = timed;
        iso15066 = Some(profile);
    }

    let mut plan = Plan {
        joint_names: model.joint_names(),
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
        planning_time_s: solved.planning_time_s,
        first_solution_time_s: solved.first_solution_time_s,
        planner: spec.planner.name(),
        tip_positions: Vec::new(),
        direction: array3(&spec.direction),
        maximize: spec.sense == RmSense::Maximize,
        beta: solved.beta,
        seed: spec.seed,
        shape: match shape {
            Shape::CubicSpline => "cubic-spline",
            Shape::Linear => "linear",
        },
        path_nodes: solved.path_nodes,
        iterations: solved.iterations,
        tree_size: solved.tree_size,
        path_cost: solved.path_cost,
        diffusion: solved.diffusion,
        refinement,
        hybrid: solved.hybrid,
        line_seed: None,
        iso15066,
    };
    set_trajectory(&mut plan, spec, model, trajectory)?;
    Ok(plan)
}

/// Put `trajectory` into `plan` with everything measured along it (RM profile, tip path, goal error, smoothness,
/// limit ratios).
fn set_trajectory(plan: &mut Plan, spec: &PlanSpec, model: &RobotModel, trajectory: TimedTrajectory) -> Result<()> {
    let timing = timing_limits(model);
    let mut ws = Workspace::new(model);
    let tip = model.tip_point();
    let options = RmOptions::default();
    let mut rm = Vec::with_capacity(trajectory.positions.len());
    let mut tip_positions = Vec::with_capacity(trajectory.positions.len());
    for q in &trajectory.positions {
        rm.push(reflected_mass(model, &mut ws, q, &spec.direction, &tip, &options)?.value);
        let p = point_position(&ws, &tip);
        tip_positions.push([p.x, p.y, p.z]);
    }
    let cumulative_rm: f64 = rm.iter().sum();
    let last = tip_positions.last().copied().unwrap_or([f64::NAN; 3]);
    plan.goal_error_m = (Vector3::from(last) - spec.goal_position).norm();
    plan.last_five_mean_rm = rm[rm.len().saturating_sub(5)..].iter().sum::<f64>() / rm.len().min(5) as f64;
    plan.summed_squared_jerk = crate::planning::metrics::summed_squared_jerk(&trajectory.times, &trajectory.positions);
    (plan.max_velocity_ratio, plan.max_acceleration_ratio) = crate::planning::metrics::limit_ratios(
        &trajectory.times,
        &trajectory.positions,
        &timing.max_velocity,
        &timing.max_acceleration,
    );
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

/// The path of `plan` (made from `spec`) timed again within the permissible speed of `limit`, as `--region` would
/// time it: for benchmarks that compare regions and payloads on the same plans. `spec.payload` is the robot's.
pub fn speed_limited(spec: &PlanSpec, plan: &Plan, limit: &SpeedLimit) -> Result<(TimedTrajectory, SpeedProfile)> {
    let model = spec.load_model()?;
    let checker = scene_checker(spec, &model)?;
    let lower: Vec<f64> = model.joints().iter().map(|j| j.lower).collect();
    let upper: Vec<f64> = model.joints().iter().map(|j| j.upper).collect();
    let (curve, shape) =
        smooth(&plan.positions, &lower, &upper, CHECK_RESOLUTION, &mut |q: &[f64]| checker.is_valid(&model, q))?;
    time_with_speed_limit(&model, &curve, shape, &timing_limits(&model), limit, plan.positions.len())
}

/// `plan` (made from `spec` without `--refine`) refined afterwards, as `--refine` would have: the collision checks
/// are the scene's FCL checker on the Rust side (the same scene and robot shapes as the planner's). For
/// benchmarks, which compare a planner with and without refinement on the same plan.
pub fn refine_plan(spec: &PlanSpec, plan: &Plan) -> Result<Plan> {
    if plan.refinement.is_some() {
        return Err(Error::Invalid("the plan is refined already".into()));
    }
    let model = spec.load_model()?;
    let checker = scene_checker(spec, &model)?;
    let t0 = std::time::Instant::now();
    let mut settings = RefineSettings::new(spec.direction, spec.sense, spec.goal_position, spec.goal_tolerance);
    settings.check_resolution = CHECK_RESOLUTION;
    let trajectory = TimedTrajectory { positions: plan.positions.clone(), times: plan.times.clone() };
    let (refined, report) =
        refine(&model, &trajectory, &timing_limits(&model), &settings, &mut |q: &[f64]| checker.is_valid(&model, q))?;
    let mut out = plan.clone();
    set_trajectory(&mut out, spec, &model, refined)?;
    out.refinement = Some(report);
    out.planning_time_s += t0.elapsed().as_secs_f64();
    Ok(out)
}

/// The largest joint-space distance between two collision checks of the post-processing (rad).
const CHECK_RESOLUTION: f64 = 0.02;

/// Joint speed limits from the URDF (1 rad/s where it gives none) and accelerations of twice that per second.
pub fn timing_limits(model: &RobotModel) -> TimingLimits {
    let max_velocity: Vec<f64> =
        model.joints().iter().map(|j| if j.max_velocity > 0.0 { j.max_velocity } else { 1.0 }).collect();
    let max_acceleration = max_velocity.iter().map(|v| 2.0 * v).collect();
    TimingLimits { max_velocity, max_acceleration }
}
