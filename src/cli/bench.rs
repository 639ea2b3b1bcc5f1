//! `rmplan bench`: the paper task over many seeds for `rrtstar` and `rrtstar-rm` (the paper's Table I measures),
//! and the per-iteration cost of the RM objective against OMPL's path-length objective.

use std::path::PathBuf;

use super::plot::{plot_plan, PlotSeries};
use clap::Args;
use nalgebra::Vector3;
use rmplan::objective::RmNormalization;
use rmplan::output::Outputs;
use rmplan::planning::task::{bench_task_set, cube_pair_tasks, PAPER_DIRECTION, PAPER_GOAL, PAPER_START};
use rmplan::planning::{plan, ObjectiveKind, PlanSpec, Planner, Start};
use rmplan::{Error, Result};
use serde_json::json;

use super::bench_tasks::{
    diffusion_variants, has_diffusion_model, objective_variants, planner_variants, run_task_set, RunSettings,
};

#[derive(Args, Debug)]
#[command(args_conflicts_with_subcommands = true)]
pub struct BenchArgs {
    #[command(subcommand)]
    pub report: Option<BenchReport>,
    /// URDF of the robot (the paper task is defined for the shipped UR5).
    #[arg(long, value_name = "URDF", default_value = "robots/ur5.urdf")]
    pub robot: PathBuf,
    /// Scene JSON.
    #[arg(long, value_name = "FILE", default_value = "robots/ur5_paper_scene.json")]
    pub scene: PathBuf,
    /// Seeds 1..=N per planner.
    #[arg(long, value_name = "N", default_value_t = 20)]
    pub seeds: u64,
    /// Planning time per run (s).
    #[arg(long, value_name = "S", default_value_t = Planner::RrtStarRm.default_time())]
    pub time: f64,
    /// RRT* iterations per run of the objective-cost comparison.
    #[arg(long, value_name = "N", default_value_t = 1500)]
    pub objective_iterations: u64,
    /// Also write all figures as JSON.
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
    /// Also draw both planners' seed-1 plans (tip paths and RM per waypoint) into one PNG, like the paper's Fig. 3
    /// (paper task only).
    #[arg(long, value_name = "FILE.png")]
    pub plot: Option<PathBuf>,
    /// paper (the paper task and the objective's cost per iteration), set (twelve UR5 cube tasks along x, y and z
    /// and two Panda tasks), cube (all 182 ordered cube pairs on the UR5 along --direction), or dm (the paper task
    /// with dm, dm-rm and rrtstar-rm, one plan per seed).
    #[arg(long, value_name = "paper|set|cube|dm", default_value = "paper", value_parser = ["paper", "set", "cube", "dm"])]
    pub tasks: String,
    /// With --tasks set|cube: planners (rrtstar against rrtstar-rm), objective (the rrtstar planner with path
    /// length against the RM objective, minimising and maximising) or diffusion (dm against dm-rm, on the tasks
    /// whose robot has a model).
    #[arg(long, value_name = "planners|objective|diffusion", default_value = "planners",
          value_parser = ["planners", "objective", "diffusion"])]
    pub compare: String,
    /// RM direction of --tasks cube: x, y or z.
    #[arg(long, value_name = "x|y|z", default_value = "x", value_parser = ["x", "y", "z"])]
    pub direction: String,
    /// With --tasks set|cube: the RM objective's beta (rrtstar-rm's, or with --compare objective the RM
    /// objective's).
    #[arg(long, value_name = "B", default_value_t = rmplan::objective::ObjectiveSettings::DEFAULT_BETA)]
    pub beta: f64,
    /// With --tasks set|cube: the RM normalisation of the RM objective, auto (from the robot) or paper (RM / 1 kg).
    #[arg(long, value_name = "auto|paper", default_value = "auto", value_parser = ["auto", "paper"])]
    pub rm_normalization: String,
    /// With --tasks set|cube: an iteration budget per run (still capped by --time) instead of the time budget.
    #[arg(long, value_name = "N")]
    pub iterations: Option<u64>,
    /// With --tasks set|cube: refine every variant's plans (`plan --refine`), so both sides of the comparison get
    /// the same post-processing.
    #[arg(long)]
    pub refine: bool,
    /// With --tasks set|cube --compare planners: rrtstar-rm with --no-line-seed (the source paper's RRT*-RM,
    /// without its tree seeded by the clik-rm path).
    #[arg(long)]
    pub no_line_seed: bool,
}

/// Reports that run many planners and write files.
#[derive(clap::Subcommand, Debug)]
pub enum BenchReport {
    /// The paper's Table I, extended: every planner (and each with --refine) on the paper task and two more cube
    /// pairs, and maximising; Markdown, CSV, JSON and figures into --out.
    Paper(super::bench_paper::PaperArgs),
    /// What RM buys under ISO/TS 15066: every planner's plans (with payloads) timed to every body region's
    /// permissible contact speed; Markdown, JSON and a speed figure into --out.
    Iso(super::bench_iso::IsoBenchArgs),
}

pub struct Stats {
    pub mean: f64,
    pub std: f64,
    pub min: f64,
    pub max: f64,
}

pub fn stats(values: &[f64]) -> Stats {
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let var = values.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / (n - 1.0).max(1.0);
    Stats {
        mean,
        std: var.sqrt(),
        min: values.iter().copied().fold(f64::INFINITY, f64::min),
        max: values.iter().copied().fold(f64::NEG_INFINITY, f64::max),
    }
}

/// The paper task for `planner` and `seed`; RRT* planners get `--time`.
pub fn paper_spec(args: &BenchArgs, planner: Planner, seed: u64) -> PlanSpec {
    let mut spec = PlanSpec::new(
        &args.robot,
        Start::Configuration(PAPER_START.to_vec()),
        Vector3::from(PAPER_GOAL),
        Vector3::from(PAPER_DIRECTION),
    );
    spec.options.planner = Some(planner);
    spec.options.scene = Some(args.scene.clone());
    spec.options.seed = planner.has_randomness().then_some(seed);
    if matches!(planner, Planner::RrtStar | Planner::RrtStarRm) {
        spec.options.time = Some(args.time);
    }
    spec
}

/// The most seeds per planner and RRT* iterations per run that a benchmark accepts.
const MAX_SEEDS: u64 = 10_000;
const MAX_OBJECTIVE_ITERATIONS: u64 = 10_000_000;

fn check_args(args: &BenchArgs) -> Result<()> {
    if !(1..=MAX_SEEDS).contains(&args.seeds) {
        return Err(Error::Invalid(format!("--seeds must be between 1 and {MAX_SEEDS}, got {}", args.seeds)));
    }
    if !(1..=MAX_OBJECTIVE_ITERATIONS).contains(&args.objective_iterations) {
        return Err(Error::Invalid(format!(
            "--objective-iterations must be between 1 and {MAX_OBJECTIVE_ITERATIONS}, got {}",
            args.objective_iterations
        )));
    }
    if !(0.0..=1.0).contains(&args.beta) {
        return Err(Error::Invalid(format!("--beta must be in [0, 1], got {}", args.beta)));
    }
    if args.iterations == Some(0) {
        return Err(Error::Invalid("--iterations must be at least 1".into()));
    }
    let task_set = matches!(args.tasks.as_str(), "set" | "cube");
    if args.refine && !task_set {
        return Err(Error::Invalid(
            "--refine applies to --tasks set|cube; `rmplan bench paper` compares every planner with and without it"
                .into(),
        ));
    }
    if args.no_line_seed && !(task_set && args.compare == "planners") {
        return Err(Error::Invalid(
            "--no-line-seed applies to rrtstar-rm: use it with --tasks set|cube --compare planners".into(),
        ));
    }
    if args.tasks != "paper" && args.plot.is_some() {
        return Err(Error::Invalid("--plot draws the paper task only (--tasks paper)".into()));
    }
    rmplan::planning::options::check_time_limit(args.time)
}

fn run_tasks(args: &BenchArgs, mut outputs: Outputs) -> Result<()> {
    let mut tasks = match args.tasks.as_str() {
        "set" => bench_task_set(),
        _ => cube_pair_tasks(args.direction.chars().next().unwrap_or('x')),
    };
    let variants = match args.compare.as_str() {
        "objective" => objective_variants(args.beta),
        "diffusion" => {
            tasks.retain(has_diffusion_model);
            diffusion_variants()
        }
        _ => planner_variants(args.beta),
    };
    let normalization = match args.rm_normalization.as_str() {
        "auto" => None,
        _ => Some(RmNormalization::PAPER),
    };
    let settings = RunSettings {
        seeds: args.seeds,
        time: args.time,
        iterations: args.iterations,
        normalization,
        refine: args.refine,
        line_seed: !args.no_line_seed,
    };
    let report = run_task_set(&tasks, &variants, &settings)?;
    if let Some(path) = &args.json {
        let text = serde_json::to_string_pretty(&report).map_err(|e| Error::Invalid(e.to_string()))?;
        outputs.stage(path, (text + "\n").as_bytes())?;
    }
    outputs.commit()
}

pub fn run(args: &BenchArgs) -> Result<()> {
    match &args.report {
        Some(BenchReport::Paper(paper)) => return super::bench_paper::run(paper),
        Some(BenchReport::Iso(iso)) => return super::bench_iso::run(iso),
        None => {}
    }
    check_args(args)?;
    let mut outputs = Outputs::new();
    if let Some(path) = &args.json {
        outputs.declare(path, "json")?;
    }
    if let Some(png) = &args.plot {
        outputs.declare(png, "png")?;
    }
    if args.tasks == "dm" {
        return super::bench_dm::run(args, outputs);
    }
    if args.tasks != "paper" {
        return run_tasks(args, outputs);
    }
    let mut report = serde_json::Map::new();
    let mut cumulative_means = Vec::new();
    println!("paper task, {} seeds, {} s each (RM along x, kg)", args.seeds, args.time);
    println!("| planner | RM per waypoint mean ± std (min, max) | cumulative RM mean ± std (min, max) | max goal error | planning time mean (max) | first solution mean (max) | iterations mean |");
    println!("|---|---|---|---|---|---|---|");
    let mut first_plans = Vec::new();
    for planner in [Planner::RrtStar, Planner::RrtStarRm] {
        let (mut cumulative, mut waypoint_rm, mut goal, mut time, mut first, mut iterations) =
            (vec![], vec![], vec![], vec![], vec![], vec![]);
        for seed in 1..=args.seeds {
            let p = plan(&paper_spec(args, planner, seed))?;
            cumulative.push(p.cumulative_rm);
            if seed == 1 {
                first_plans.push(p.clone());
            }
            waypoint_rm.extend(&p.rm);
            goal.push(p.goal_error_m);
            time.push(p.planning_time_s);
            first.push(p.first_solution_time_s.unwrap_or(f64::NAN));
            iterations.push(p.iterations as f64);
        }
        let (c, w, t, f, it) =
            (stats(&cumulative), stats(&waypoint_rm), stats(&time), stats(&first), stats(&iterations));
        let max_goal = goal.iter().copied().fold(0.0, f64::max);
        println!(
            "| {} | {:.3} ± {:.3} ({:.3}, {:.3}) | {:.2} ± {:.2} ({:.2}, {:.2}) | {:.2} mm | {:.3} s ({:.3}) | {:.3} s ({:.3}) | {:.0} |",
            planner.name(), w.mean, w.std, w.min, w.max, c.mean, c.std, c.min, c.max, max_goal * 1000.0,
            t.mean, t.max, f.mean, f.max, it.mean
        );
        cumulative_means.push(c.mean);
        report.insert(
            planner.name().into(),
            json!({"cumulative_rm": cumulative, "goal_error_m": goal, "planning_time_s": time,
                   "first_solution_time_s": first, "iterations": iterations,
                   "waypoint_rm_mean": w.mean, "waypoint_rm_std": w.std}),
        );
    }
    let reduction = 1.0 - cumulative_means[1] / cumulative_means[0];
    if let Some(png) = &args.plot {
        let series: Vec<PlotSeries> = first_plans
            .iter()
            .map(|p| PlotSeries { label: p.planner, tip_positions: &p.tip_positions, rm: &p.rm })
            .collect();
        outputs
            .stage_with(png, |tmp| plot_plan(tmp, "paper task (seed 1): RM along base x", &series, Some(PAPER_GOAL)))?;
    }
    println!("rrtstar-rm reduces the mean cumulative RM by {:.1}% against rrtstar", 100.0 * reduction);
    report.insert("cumulative_rm_reduction".into(), json!(reduction));

    // Per-iteration cost: the same RRT* (plain CLIK sampler) for a fixed number of iterations.
    println!(
        "\nper-iteration cost over {} RRT* iterations (rrtstar sampler, paper task, seeds 1..=5)",
        args.objective_iterations
    );
    println!("| objective | µs per iteration mean (min, max) |");
    println!("|---|---|");
    for (name, kind) in [
        ("ReflectedMassObjective", ObjectiveKind::ReflectedMass),
        ("PathLengthOptimizationObjective", ObjectiveKind::JointPathLength),
    ] {
        let mut per_iteration = Vec::new();
        for seed in 1..=5 {
            let mut spec = paper_spec(args, Planner::RrtStar, seed);
            spec.options.objective = kind;
            spec.options.iterations = Some(args.objective_iterations);
            spec.options.time = Some(60.0);
            let p = plan(&spec)?;
            per_iteration.push(1e6 * p.planning_time_s / p.iterations as f64);
        }
        let s = stats(&per_iteration);
        println!("| {name} | {:.1} ({:.1}, {:.1}) |", s.mean, s.min, s.max);
        report.insert(format!("us_per_iteration_{name}"), json!(per_iteration));
    }
    if let Some(path) = &args.json {
        let text = serde_json::to_string_pretty(&serde_json::Value::Object(report))
            .map_err(|e| Error::Invalid(e.to_string()))?;
        outputs.stage(path, (text + "\n").as_bytes())?;
    }
    outputs.commit()
}
