//! `rmplan plan`: plan a reflected-mass-aware motion with OMPL's RRT* and write the timed trajectory.

use std::path::PathBuf;

use clap::Args;
use rmplan::output::Outputs;
use rmplan::planning::objective::{RmNormalization, RmSense};
use rmplan::planning::plan::{plan, Plan, PlanSpec, Planner, Sampler, Start};
use rmplan::planning::plot::{plot_plan, PlotSeries};
use rmplan::planning::speed_limit::{body_region, ContactDirection, SpeedLimit};
use rmplan::planning::task::parse_point;
use rmplan::trajectory::JointTrajectory;
use rmplan::{unit_direction, Error, Result};

use super::args::{parse_numbers, parse_vector3, Numbers, PayloadArgs, RobotArgs};

#[derive(Args, Debug)]
pub struct PlanArgs {
    #[command(flatten)]
    pub robot: RobotArgs,
    #[command(flatten)]
    pub payload: PayloadArgs,
    /// Start configuration Q1,...,Qn (rad, m).
    #[arg(long, value_name = "Q1,...,Qn", allow_hyphen_values = true, value_parser = parse_numbers,
          conflicts_with = "from", required_unless_present = "from")]
    pub start: Option<Numbers>,
    /// Start tip position: an ISO 9283 cube point C1..C14 or X,Y,Z.
    #[arg(long, value_name = "POINT", allow_hyphen_values = true)]
    pub from: Option<String>,
    /// Goal tip position X,Y,Z (m, base frame).
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true, value_parser = parse_vector3,
          conflicts_with = "to", required_unless_present = "to")]
    pub goal_position: Option<[f64; 3]>,
    /// Goal tip position: an ISO 9283 cube point C1..C14 or X,Y,Z.
    #[arg(long, value_name = "POINT", allow_hyphen_values = true)]
    pub to: Option<String>,
    /// Goal region radius (m).
    #[arg(long, value_name = "M", default_value_t = PlanSpec::DEFAULT_GOAL_TOLERANCE, allow_hyphen_values = true)]
    pub goal_tolerance: f64,
    /// RM direction X,Y,Z in base axes.
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true, value_parser = parse_vector3)]
    pub direction: [f64; 3],
    /// rrtstar (paper baseline: beta = 1, plain CLIK), rrtstar-rm (beta = 0.2, nullspace RM descent), dm (the
    /// diffusion model, start and goal guidance), dm-rm (plus RM guidance), clik-rm (the straight tip line by
    /// CLIK with nullspace RM descent) or hybrid (the best dm-rm samples seed rrtstar-rm; then --refine).
    #[arg(long, value_name = "PLANNER", default_value = "rrtstar-rm")]
    pub planner: String,
    /// Maximise RM instead of minimising it.
    #[arg(long)]
    pub maximize: bool,
    /// Weight of the travelled distance against RM (default: 0.2 for rrtstar-rm, 1 for rrtstar; the paper: 0.5).
    #[arg(long, value_name = "B", allow_hyphen_values = true)]
    pub beta: Option<f64>,
    /// How RM enters the cost: auto (from the robot's RM range along the direction), paper (RM / 1 kg), or
    /// OFFSET,SCALE (r = max(0, RM - OFFSET) / SCALE; maximising: of the mobility 1/RM).
    #[arg(long, value_name = "auto|paper|OFFSET,SCALE", default_value = "auto")]
    pub rm_normalization: String,
    /// clik (tip positions solved by CLIK; with the nullspace RM term for rrtstar-rm) or uniform (joint values
    /// uniformly within the limits, OMPL's default sampler).
    #[arg(long, value_name = "SAMPLER", default_value = "clik")]
    pub sampler: String,
    /// RRT*'s planning time (s) (default 0.9; hybrid: 0.3, after its diffusion batch).
    #[arg(long, value_name = "S", allow_hyphen_values = true)]
    pub time: Option<f64>,
    /// Independent RRT* runs that share the budget (--time and --iterations); the cheapest path is kept.
    #[arg(long, value_name = "N", default_value_t = PlanSpec::DEFAULT_RUNS)]
    pub runs: u32,
    /// Stop after N RRT* iterations (still capped by --time): with --seed, the same plan on every machine.
    #[arg(long, value_name = "N")]
    pub iterations: Option<u64>,
    /// Waypoints of the output trajectory.
    #[arg(long, value_name = "N", default_value_t = PlanSpec::DEFAULT_WAYPOINTS)]
    pub waypoints: usize,
    /// Scene JSON (obstacles).
    #[arg(long, value_name = "FILE")]
    pub scene: Option<PathBuf>,
    /// Robot collision capsules JSON (default: NAME.collision.json beside the URDF if present, else the URDF's
    /// primitive collision shapes).
    #[arg(long, value_name = "FILE")]
    pub collision: Option<PathBuf>,
    /// Also check the robot against itself (body pairs two or more joints apart that are apart in the zero pose).
    #[arg(long)]
    pub self_collision: bool,
    /// Random seed (default 1): the same seed gives the same plan. clik-rm has no randomness and refuses it.
    #[arg(long, value_name = "N")]
    pub seed: Option<u64>,
    /// RRT* steering range (rad, joint space).
    #[arg(long, value_name = "RAD", default_value_t = PlanSpec::DEFAULT_RANGE, allow_hyphen_values = true)]
    pub range: f64,
    /// A trajectory file whose positions seed the RRT* tree (repeat for several).
    #[arg(long, value_name = "FILE")]
    pub seed_path: Vec<PathBuf>,
    /// Diffusion model for dm and dm-rm (default: NAME_diffusion.dm beside the URDF, shipped for the UR5).
    #[arg(long, value_name = "MODEL")]
    pub model: Option<PathBuf>,
    /// Trajectories in the guided diffusion batch (dm, dm-rm).
    #[arg(long, value_name = "B", default_value_t = rmplan::diffusion::planner::DEFAULT_BATCH)]
    pub batch: usize,
    /// dm-rm's RM guidance weight λ₁ (model units per kg/rad of the RM gradient).
    #[arg(long, value_name = "L1")]
    pub rm_guidance: Option<f64>,
    /// The goal guidance weight λ₂ of dm and dm-rm (model units per metre/rad of the goal distance gradient).
    #[arg(long, value_name = "L2")]
    pub goal_guidance: Option<f64>,
    /// Write every valid sample of the diffusion batch (JSON: joint names, and per sample its positions,
    /// cumulative RM and goal error before and after the goal correction).
    #[arg(long, value_name = "FILE")]
    pub samples_out: Option<PathBuf>,
    /// hybrid: how many of the best valid DM-RM samples seed RRT*-RM.
    #[arg(long, value_name = "K", default_value_t = PlanSpec::DEFAULT_HYBRID_SEEDS)]
    pub hybrid_seeds: usize,
    /// rrtstar-rm, minimising: the source paper's RRT*-RM. By default the tree is seeded with the clik-rm path
    /// (the straight tip line with the nullspace RM descent) where that path is valid, and the plan is the line
    /// where its cumulative RM is lower than RRT*'s path's; the output's line_seed says what happened.
    #[arg(long)]
    pub no_line_seed: bool,
    /// Refine the timed trajectory: lower (or with --maximize raise) its cumulative RM and its jerk by a
    /// gradient descent that keeps the start, the goal, the limits and the collision checks.
    #[arg(long)]
    pub refine: bool,
    /// Time the trajectory so that the tip never exceeds the ISO/TS 15066 permissible transient-contact speed of
    /// this body region (a name of `rmplan iso15066`, or a unique start of one: hands, chest, ...).
    #[arg(long, value_name = "REGION")]
    pub region: Option<String>,
    /// With --region: the contact direction, motion (the tip's direction of motion at each instant) or X,Y,Z.
    #[arg(long, value_name = "motion|X,Y,Z", requires = "region", allow_hyphen_values = true)]
    pub contact_direction: Option<String>,
    /// Output trajectory JSON.
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// Also draw the Cartesian path and RM over the waypoints (PNG).
    #[arg(long, value_name = "FILE.png")]
    pub plot: Option<PathBuf>,
}

pub fn spec_from_args(args: &PlanArgs) -> Result<PlanSpec> {
    let start = match (&args.start, &args.from) {
        (Some(Numbers(q)), _) => Start::Configuration(q.clone()),
        (None, Some(point)) => Start::TipPosition(parse_point(point)?),
        (None, None) => return Err(Error::Invalid("give --start or --from".into())),
    };
    let goal = match (&args.goal_position, &args.to) {
        (Some(p), _) => nalgebra::Vector3::from(*p),
        (None, Some(point)) => parse_point(point)?,
        (None, None) => return Err(Error::Invalid("give --goal-position or --to".into())),
    };
    let mut spec = PlanSpec::new(&args.robot.robot, start, goal, unit_direction(args.direction)?);
    spec.base = args.robot.base.clone();
    spec.tip = args.robot.tip.clone();
    spec.goal_tolerance = args.goal_tolerance;
    spec.planner = Planner::parse(&args.planner)?;
    spec.sense = if args.maximize { RmSense::Maximize } else { RmSense::Minimize };
    spec.beta = args.beta; // checked with the rest of the spec by `plan`
    spec.rm_normalization = match args.rm_normalization.as_str() {
        "auto" => None,
        "paper" => Some(RmNormalization::PAPER),
        text => match parse_numbers(text).map(|Numbers(v)| v).as_deref() {
            Ok([offset, scale]) => Some(RmNormalization { offset: *offset, scale: *scale }),
            _ => {
                return Err(Error::Invalid(format!(
                    "--rm-normalization takes auto, paper or OFFSET,SCALE, got '{text}'"
                )))
            }
        },
    };
    spec.sampler = match args.sampler.as_str() {
        "clik" => Sampler::Clik,
        "uniform" => Sampler::Uniform,
        other => return Err(Error::Invalid(format!("unknown sampler '{other}' (choose clik or uniform)"))),
    };
    spec.time_limit = args.time.unwrap_or(PlanSpec::default_time(spec.planner));
    if args.iterations == Some(0) {
        return Err(Error::Invalid("--iterations must be at least 1".into()));
    }
    spec.max_iterations = args.iterations;
    spec.runs = args.runs;
    spec.waypoints = args.waypoints;
    spec.scene = args.scene.clone();
    spec.collision = args.collision.clone();
    spec.self_collision = args.self_collision;
    if args.seed.is_some() && spec.planner == Planner::ClikRm {
        return Err(Error::Invalid("clik-rm has no randomness: --seed has no effect on it".into()));
    }
    spec.seed = args.seed.unwrap_or(1);
    spec.range = args.range;
    spec.model = args.model.clone();
    spec.batch = args.batch;
    spec.rm_guidance = args.rm_guidance;
    spec.goal_guidance = args.goal_guidance;
    spec.refine = args.refine;
    spec.hybrid_seeds = args.hybrid_seeds;
    spec.line_seed = !args.no_line_seed;
    spec.payload = args.payload.payload()?;
    if let Some(region) = &args.region {
        let contact =
            args.contact_direction.as_deref().map_or(Ok(ContactDirection::Motion), ContactDirection::parse)?;
        spec.speed_limit = Some(SpeedLimit { region: body_region(region)?, contact });
    }
    for path in &args.seed_path {
        spec.seed_paths.push(JointTrajectory::read(path)?);
    }
    Ok(spec)
}

/// The plan as the JSON text of `--out`.
pub fn plan_json(plan: &Plan) -> Result<String> {
    serde_json::to_string_pretty(plan).map(|text| text + "\n").map_err(|e| Error::Invalid(e.to_string()))
}

pub fn run(args: &PlanArgs) -> Result<()> {
    // Every output path is checked before planning; nothing is replaced until all of them are written.
    let mut outputs = Outputs::new();
    outputs.declare(&args.out, "json")?;
    if let Some(png) = &args.plot {
        outputs.declare(png, "png")?;
    }
    if let Some(samples) = &args.samples_out {
        outputs.declare(samples, "json")?;
    }
    let spec = spec_from_args(args)?;
    if args.samples_out.is_some() && !matches!(spec.planner, Planner::Dm | Planner::DmRm | Planner::Hybrid) {
        return Err(Error::Invalid("--samples-out writes the diffusion batch: use it with dm or dm-rm".into()));
    }
    let plan = plan(&spec)?;
    outputs.stage(&args.out, plan_json(&plan)?.as_bytes())?;
    if let (Some(path), Some(report)) = (&args.samples_out, &plan.diffusion) {
        let samples = serde_json::json!({ "joint_names": plan.joint_names, "samples": report.samples });
        let text = serde_json::to_string(&samples).map_err(|e| Error::Invalid(e.to_string()))? + "\n";
        outputs.stage(path, text.as_bytes())?;
    }
    if let Some(png) = &args.plot {
        let series = [PlotSeries { label: plan.planner, tip_positions: &plan.tip_positions, rm: &plan.rm }];
        let title = format!(
            "{} — RM along [{:.2}, {:.2}, {:.2}]",
            plan.planner, plan.direction[0], plan.direction[1], plan.direction[2]
        );
        let goal = [spec.goal_position.x, spec.goal_position.y, spec.goal_position.z];
        outputs.stage_with(png, |tmp| plot_plan(tmp, &title, &series, Some(goal)))?;
    }
    outputs.commit()?;
    println!(
        "{}: {} waypoints over {:.2} s, cumulative RM {:.4} kg (mean {:.4}, max {:.4}), goal error {:.2} mm, \
         planned in {:.2} s ({} iterations, {} tree states, {}) -> {}",
        plan.planner,
        plan.positions.len(),
        plan.times.last().copied().unwrap_or(0.0),
        plan.cumulative_rm,
        plan.mean_rm,
        plan.max_rm,
        plan.goal_error_m * 1000.0,
        plan.planning_time_s,
        plan.iterations,
        plan.tree_size,
        plan.shape,
        args.out.display()
    );
    Ok(())
}
