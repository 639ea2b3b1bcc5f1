//! `rmplan plan`: plan a reflected-mass-aware motion with OMPL's RRT* and write the timed trajectory.

use std::path::PathBuf;

use clap::Args;
use rmplan::export::{export, ExportFormat, ExportTrajectory};
use rmplan::output::Outputs;
use rmplan::planning::task::{parse_orientation, parse_point};
use rmplan::planning::{plan, GoalKind, Plan, PlanOptions, PlanSpec, Start};
use rmplan::trajectory::JointTrajectory;
use rmplan::{unit_direction, Error, Result};

use super::args::{parse_numbers, parse_vector3, Numbers, RobotArgs};
use super::plot::{plot_plan, PlotSeries};

#[derive(Args, Debug)]
pub struct PlanArgs {
    #[command(flatten)]
    pub robot: RobotArgs,
    /// Start configuration Q1,...,Qn (rad, m).
    #[arg(long, value_name = "Q1,...,Qn", allow_hyphen_values = true, value_parser = parse_numbers,
          conflicts_with = "from", required_unless_present_any = ["from", "request"])]
    pub start: Option<Numbers>,
    /// Start tip position: an ISO 9283 cube point C1..C14 or X,Y,Z.
    #[arg(long, value_name = "POINT", allow_hyphen_values = true)]
    pub from: Option<String>,
    /// Goal tip position X,Y,Z (m, base frame).
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true, value_parser = parse_vector3,
          conflicts_with_all = ["to", "goal_q", "request"], required_unless_present_any = ["to", "goal_q", "request"])]
    pub goal_position: Option<[f64; 3]>,
    /// A MoveIt `MotionPlanRequest` (YAML, as `ros2 topic echo` or a MoveGroup goal writes it): its start joint
    /// state (unless --start or --from is given) and its first goal constraint — joint constraints, or a position
    /// constraint on the tip link (its region's radius the goal tolerance) with an optional orientation constraint.
    /// Frames: the URDF's root.
    #[arg(long, value_name = "FILE.yaml", conflicts_with_all = ["to", "goal_q", "goal_orientation"])]
    pub request: Option<PathBuf>,
    /// Goal tip position: an ISO 9283 cube point C1..C14 or X,Y,Z.
    #[arg(long, value_name = "POINT", allow_hyphen_values = true, conflicts_with = "goal_q")]
    pub to: Option<String>,
    /// Goal configuration Q1,...,Qn (rad, m): the plan ends exactly there (a teach pendant's or an IK service's
    /// joint values).
    #[arg(long, value_name = "Q1,...,Qn", allow_hyphen_values = true, value_parser = parse_numbers,
          conflicts_with = "goal_orientation")]
    pub goal_q: Option<Numbers>,
    /// Goal orientation of the tip frame (base axes): a quaternion X,Y,Z,W, roll,pitch,yaw R,P,Y (rad, as URDF's
    /// rpy), or `start` (the start's orientation). Without it the orientation is free.
    #[arg(long, value_name = "X,Y,Z,W|R,P,Y|start", allow_hyphen_values = true)]
    pub goal_orientation: Option<String>,
    /// Largest angle between the tip frame at the goal and the goal orientation (rad) [default: 0.01].
    #[arg(long, value_name = "RAD", allow_hyphen_values = true, requires = "goal_orientation")]
    pub orientation_tolerance: Option<f64>,
    /// RM direction X,Y,Z in base axes.
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true, value_parser = parse_vector3)]
    pub direction: [f64; 3],
    /// A trajectory file whose positions seed the RRT* tree (repeat for several).
    #[arg(long, value_name = "FILE")]
    pub seed_path: Vec<PathBuf>,
    #[command(flatten)]
    pub options: PlanOptions,
    /// Write every valid sample of the diffusion batch (JSON: joint names, and per sample its positions,
    /// cumulative RM and goal error before and after the goal correction).
    #[arg(long, value_name = "FILE")]
    pub samples_out: Option<PathBuf>,
    /// Output trajectory JSON.
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// Also draw the Cartesian path and RM over the waypoints (PNG).
    #[arg(long, value_name = "FILE.png")]
    pub plot: Option<PathBuf>,
    /// Also sample the continuous trajectory at a controller's rate (Hz; UR's servoj: 125 or 500): positions,
    /// velocities and accelerations every 1/HZ s, written as the plan JSON's `controller` block and used by
    /// --export.
    #[arg(long, value_name = "HZ")]
    pub sample_rate: Option<f64>,
    /// Also write the trajectory as FORMAT to FILE (repeatable): joint-trajectory (ROS 2
    /// trajectory_msgs/JointTrajectory YAML), moveit (moveit_msgs/RobotTrajectory YAML), urscript (servoj at the
    /// --sample-rate), csv. The controller-rate samples when --sample-rate is given, else the waypoints.
    #[arg(long, num_args = 2, value_names = ["FORMAT", "FILE"], action = clap::ArgAction::Append)]
    pub export: Vec<String>,
    /// Also write an animated view of the plan (one HTML file that opens offline; see `rmplan view`).
    #[arg(long, value_name = "FILE.html")]
    pub view: Option<PathBuf>,
}

/// `--export FORMAT FILE` pairs, each file declared as an output.
pub fn declared_exports(pairs: &[String], outputs: &mut Outputs) -> Result<Vec<(ExportFormat, PathBuf)>> {
    let mut exports = Vec::new();
    for pair in pairs.chunks_exact(2) {
        let format = ExportFormat::parse(&pair[0])?;
        let path = PathBuf::from(&pair[1]);
        outputs.declare(&path, format.extension())?;
        exports.push((format, path));
    }
    Ok(exports)
}

pub fn spec_from_args(args: &PlanArgs) -> Result<PlanSpec> {
    if let Some(path) = &args.request {
        return spec_from_request(args, path);
    }
    let start = match (&args.start, &args.from) {
        (Some(Numbers(q)), _) => Start::Configuration(q.clone()),
        (None, Some(point)) => Start::TipPosition(parse_point(point)?),
        (None, None) => return Err(Error::Invalid("give --start or --from".into())),
    };
    let goal = match (&args.goal_position, &args.to, &args.goal_q) {
        (Some(p), _, _) => nalgebra::Vector3::from(*p),
        (None, Some(point), _) => parse_point(point)?,
        // The joint goal's forward kinematics, in the pipeline.
        (None, None, Some(_)) => nalgebra::Vector3::zeros(),
        (None, None, None) => return Err(Error::Invalid("give --goal-position, --to or --goal-q".into())),
    };
    let mut spec = PlanSpec::new(&args.robot.robot, start, goal, unit_direction(args.direction)?);
    spec.goal_kind = match (&args.goal_q, &args.goal_orientation) {
        (Some(Numbers(q)), _) => GoalKind::Joints(q.clone()),
        (None, Some(text)) => GoalKind::Pose {
            orientation: parse_orientation(text)?,
            tolerance: args.orientation_tolerance.unwrap_or(GoalKind::DEFAULT_ORIENTATION_TOLERANCE),
        },
        (None, None) => GoalKind::Position,
    };
    spec.base = args.robot.base.clone();
    spec.tip = args.robot.tip.clone();
    spec.options = args.options.clone();
    for path in &args.seed_path {
        spec.seed_paths.push(JointTrajectory::read(path)?);
    }
    Ok(spec)
}

/// The plan request of `--request`: the start and goal of a MoveIt `MotionPlanRequest`, the chain's joints picked
/// by name, the other flags as given.
fn spec_from_request(args: &PlanArgs, path: &std::path::Path) -> Result<PlanSpec> {
    let request = rmplan::moveit::read_motion_request(path)?;
    let (_, model) = rmplan::planning::Context::load_model(&rmplan::planning::ContextSpec {
        urdf: args.robot.robot.clone(),
        base: args.robot.base.clone(),
        tip: args.robot.tip.clone(),
        ..Default::default()
    })?;
    let names = model.joint_names();
    let file = path.display();
    let by_name = |values: &[(String, f64)], what: &str| -> Result<Vec<f64>> {
        names
            .iter()
            .map(|name| {
                values.iter().find(|(n, _)| n == name).map(|(_, v)| *v).ok_or_else(|| {
                    Error::Invalid(format!("{file}: the request's {what} has no value for joint '{name}'"))
                })
            })
            .collect()
    };
    let start = match (&args.start, &args.from, &request.start) {
        (Some(Numbers(q)), _, _) => Start::Configuration(q.clone()),
        (None, Some(point), _) => Start::TipPosition(parse_point(point)?),
        (None, None, Some(state)) if !state.is_empty() => Start::Configuration(by_name(state, "start state")?),
        (None, None, _) => {
            return Err(Error::Invalid(format!("{file}: the request has no start joint state: give --start or --from")))
        }
    };
    let tip = model.tip_link().to_string();
    let on_tip = |link: &str| -> Result<()> {
        match link == tip {
            true => Ok(()),
            false => Err(Error::Invalid(format!(
                "{file}: the request constrains link '{link}', but the chain's tip is '{tip}' (choose it with --tip)"
            ))),
        }
    };
    let mut options = args.options.clone();
    let (goal, goal_kind) = match (&request.joint_goal, &request.position_goal) {
        (Some(joints), _) => {
            let values: Vec<(String, f64)> = joints.iter().map(|(n, v, _)| (n.clone(), *v)).collect();
            (nalgebra::Vector3::zeros(), GoalKind::Joints(by_name(&values, "joint goal")?))
        }
        (None, Some(position)) => {
            on_tip(&position.link)?;
            options.goal_tolerance = options.goal_tolerance.or(Some(position.tolerance));
            let kind = match &request.orientation_goal {
                Some(o) => {
                    on_tip(&o.link)?;
                    let orientation = rmplan::spatial::rotation_from_quaternion(o.quaternion).ok_or_else(|| {
                        Error::Invalid(format!("{file}: the request's goal quaternion has no length"))
                    })?;
                    GoalKind::Pose { orientation: Some(orientation), tolerance: o.tolerance }
                }
                None => GoalKind::Position,
            };
            (nalgebra::Vector3::from(position.position), kind)
        }
        (None, None) => {
            return Err(Error::Invalid(format!(
                "{file}: the request's goal has an orientation constraint only: rmplan needs a position or joints"
            )))
        }
    };
    let mut spec = PlanSpec::new(&args.robot.robot, start, goal, unit_direction(args.direction)?);
    spec.goal_kind = goal_kind;
    spec.base = args.robot.base.clone();
    spec.tip = args.robot.tip.clone();
    spec.options = options;
    for path in &args.seed_path {
        spec.seed_paths.push(JointTrajectory::read(path)?);
    }
    Ok(spec)
}

/// Why `--sample-rate` cannot act on a plan timed by the trapezoid.
const NO_CONTINUOUS_MOTION: &str =
    "--sample-rate samples the continuous trajectory, which --timing trapezoid does not keep";

/// The plan as the JSON of `--out`, with its controller-rate samples at `sample_rate` Hz where asked for.
pub fn plan_value(plan: &Plan, sample_rate: Option<f64>) -> Result<serde_json::Value> {
    let mut value = serde_json::to_value(plan).map_err(|e| Error::Invalid(e.to_string()))?;
    if let Some(rate) = sample_rate {
        let motion = plan.motion.as_ref().ok_or_else(|| Error::Invalid(NO_CONTINUOUS_MOTION.into()))?;
        let samples = motion.sample_at_rate(rate)?;
        value["controller"] = serde_json::to_value(samples).map_err(|e| Error::Invalid(e.to_string()))?;
    }
    Ok(value)
}

fn json_text(value: &serde_json::Value) -> Result<String> {
    serde_json::to_string_pretty(value).map(|text| text + "\n").map_err(|e| Error::Invalid(e.to_string()))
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
    let exports = declared_exports(&args.export, &mut outputs)?;
    if let Some(html) = &args.view {
        outputs.declare(html, "html")?;
    }
    let spec = spec_from_args(args)?;
    if let Some(rate) = args.sample_rate {
        if spec.options.limits.method() == rmplan::planning::options::TimingMethod::Trapezoid {
            return Err(Error::Invalid(NO_CONTINUOUS_MOTION.into()));
        }
        rmplan::planning::post::motion::check_sample_rate(rate)?;
    }
    if args.samples_out.is_some() && !spec.options.planner().samples_diffusion() {
        return Err(Error::Invalid("--samples-out writes the diffusion batch: use it with dm or dm-rm".into()));
    }
    let plan = plan(&spec)?;
    let value = plan_value(&plan, args.sample_rate)?;
    outputs.stage(&args.out, json_text(&value)?.as_bytes())?;
    if !exports.is_empty() {
        // One trajectory for every format: the controller samples where there are some, else the waypoints.
        let trajectory = ExportTrajectory::from_plan_json(&value, true)?;
        for (format, path) in &exports {
            outputs.stage(path, export(&trajectory, *format)?.as_bytes())?;
        }
    }
    if let Some(html) = &args.view {
        let (scene, collision) = (spec.options.scene.as_deref(), spec.options.collision.as_deref());
        let world = super::view::ViewWorld::load(&args.robot, scene, collision)?;
        let page = super::view::view_html(std::slice::from_ref(&value), &world.model, &world.shapes, &world.obstacles)?;
        outputs.stage(html, page.as_bytes())?;
    }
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
        let goal = match spec.goal_kind {
            // A joint goal's tip position is where the plan ends.
            GoalKind::Joints(_) => plan.tip_positions.last().copied().unwrap_or_default(),
            _ => [spec.goal_position.x, spec.goal_position.y, spec.goal_position.z],
        };
        outputs.stage_with(png, |tmp| plot_plan(tmp, &title, &series, Some(goal)))?;
    }
    outputs.commit()?;
    println!(
        "{}: {} waypoints over {:.2} s{}, cumulative RM {:.4} kg (mean {:.4}, max {:.4}), goal error {:.2} mm{}, \
         planned in {:.2} s ({} iterations, {} tree states, {}) -> {}",
        plan.planner,
        plan.positions.len(),
        plan.times.last().copied().unwrap_or(0.0),
        match &plan.timing {
            Some(t) if t.max_jerk_ratio.is_some() => format!(
                " (jerk-limited: {:+.1}% on the time-optimal {:.2} s)",
                100.0 * (t.duration_s / t.time_optimal_duration_s - 1.0),
                t.time_optimal_duration_s
            ),
            _ => String::new(),
        },
        plan.cumulative_rm,
        plan.mean_rm,
        plan.max_rm,
        plan.goal_error_m * 1000.0,
        plan.goal_orientation_error_rad.map_or(String::new(), |e| format!(" and {e:.4} rad")),
        plan.planning_time_s,
        plan.iterations,
        plan.tree_size,
        plan.shape,
        args.out.display()
    );
    Ok(())
}
