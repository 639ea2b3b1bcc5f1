//! `rmplan bench`: the benchmarks of the planners. This module holds the subcommand's arguments, their checks and
//! the dispatch to the reports; each report is a submodule that imports only [`common`] (statistics, the
//! benchmark task's `PlanSpec`, helpers) and [`experiment`] (variants × seeds → records), never this module or
//! another report.

mod common;
mod dm;
mod experiment;
mod iso;
mod paper;
mod tasks;

use std::path::PathBuf;

use clap::Args;
use rmplan::objective::RmNormalization;
use rmplan::output::Outputs;
use rmplan::planning::task::{bench_task_set, cube_pair_tasks};
use rmplan::planning::Planner;
use rmplan::{Error, Result};

use common::SceneTask;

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
    /// and two Panda tasks), cube (all 182 ordered cube pairs on the UR5 along --direction), cells (the cluttered
    /// cells of robots/cells/: shelf, bin, cage, under a table, a narrow passage; pose goals on the UR5 with a
    /// gripper and the Panda), or dm (the paper task with dm, dm-rm and rrtstar-rm, one plan per seed).
    #[arg(long, value_name = "paper|set|cube|cells|dm", default_value = "paper",
          value_parser = ["paper", "set", "cube", "cells", "dm"])]
    pub tasks: String,
    /// With --tasks cells: only the cells whose "ROBOT TYPE" name contains this (e.g. `shelf`, `Panda`).
    #[arg(long, value_name = "TEXT")]
    pub cell: Option<String>,
    /// With --tasks cells: the first N problems of each cell.
    #[arg(long, value_name = "N")]
    pub problems: Option<usize>,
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
    Paper(paper::PaperArgs),
    /// What RM buys under ISO/TS 15066: every planner's plans (with payloads) timed to every body region's
    /// permissible contact speed; Markdown, JSON and a speed figure into --out.
    Iso(iso::IsoBenchArgs),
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
    let task_set = matches!(args.tasks.as_str(), "set" | "cube" | "cells");
    if args.tasks != "cells" && (args.cell.is_some() || args.problems.is_some()) {
        return Err(Error::Invalid("--cell and --problems choose among the cells: use them with --tasks cells".into()));
    }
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

pub fn run(args: &BenchArgs) -> Result<()> {
    match &args.report {
        Some(BenchReport::Paper(paper)) => return paper::run(paper),
        Some(BenchReport::Iso(iso)) => return iso::run(iso),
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
    // --time is given (it has a default), so the RRT* planners get it.
    let paper_task = SceneTask { time: Some(args.time), ..SceneTask::paper(&args.robot, &args.scene) };
    match args.tasks.as_str() {
        "paper" => {
            let table = paper::SeedTable {
                task: paper_task,
                seeds: args.seeds,
                objective_iterations: args.objective_iterations,
                json: args.json.clone(),
                plot: args.plot.clone(),
            };
            paper::run_seed_table(&table, outputs)
        }
        "dm" => dm::run(&paper_task, args.seeds, args.json.as_deref(), outputs),
        _ => run_task_set(args, outputs),
    }
}

/// The cell problems `--cell` and `--problems` choose, with pose goals at the default orientation tolerance.
fn cell_cases(args: &BenchArgs) -> Result<Vec<tasks::Case>> {
    let root = common::repo_file("robots/cells/tasks.json");
    let root = root.parent().and_then(|p| p.parent()).and_then(|p| p.parent()).unwrap_or(std::path::Path::new("."));
    let mut per_cell: std::collections::BTreeMap<String, usize> = Default::default();
    let mut cases = Vec::new();
    for task in rmplan::planning::cells::cell_tasks(root)? {
        let case = tasks::Case::from_cell_task(&task, rmplan::planning::GoalKind::DEFAULT_ORIENTATION_TOLERANCE)?;
        if args.cell.as_ref().is_some_and(|c| !case.group.contains(c.as_str())) {
            continue;
        }
        let taken = per_cell.entry(case.group.clone()).or_default();
        if args.problems.is_some_and(|n| *taken >= n) {
            continue;
        }
        *taken += 1;
        cases.push(case);
    }
    if cases.is_empty() {
        return Err(Error::Invalid("no cell problem matches --cell".into()));
    }
    Ok(cases)
}

fn run_task_set(args: &BenchArgs, outputs: Outputs) -> Result<()> {
    let cube_cases = |tasks: Vec<rmplan::planning::task::BenchTask>| -> Result<Vec<tasks::Case>> {
        tasks.iter().map(tasks::Case::from_bench_task).collect()
    };
    let task_list = match args.tasks.as_str() {
        "set" => cube_cases(bench_task_set())?,
        "cells" => cell_cases(args)?,
        _ => cube_cases(cube_pair_tasks(args.direction.chars().next().unwrap_or('x')))?,
    };
    let comparison = match args.compare.as_str() {
        "objective" => tasks::Comparison::Objective { beta: args.beta },
        "diffusion" => tasks::Comparison::Diffusion,
        _ => tasks::Comparison::Planners { beta: args.beta },
    };
    let settings = tasks::RunSettings {
        seeds: args.seeds,
        time: args.time,
        iterations: args.iterations,
        normalization: match args.rm_normalization.as_str() {
            "auto" => None,
            _ => Some(RmNormalization::PAPER),
        },
        refine: args.refine,
        line_seed: !args.no_line_seed,
    };
    tasks::run(task_list, &comparison, &settings, args.json.as_deref(), outputs)
}
