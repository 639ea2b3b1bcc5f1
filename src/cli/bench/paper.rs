//! The paper task's reports.
//!
//! `rmplan bench paper`: the paper's Table I, extended, from one command. Every planner (and each with
//! `--refine`) on the paper task and two more cube pairs, RM along base x in the paper scene, plus maximising on the
//! paper task; a Markdown and a CSV table, a JSON summary, and figures in the style of the paper's Figs. 3–4.
//! A run that fails (no solution, no valid diffusion sample) is counted in the table, not fatal. Each `--refine`
//! row refines the plan of the row above it (`planning::refine_plan`), so the pair differs only by the
//! refinement.
//!
//! `rmplan bench` (`--tasks paper`): rrtstar against rrtstar-rm on the paper task over seeds (the paper's Table I
//! measures), and the per-iteration cost of the RM objective against OMPL's path-length objective.

use std::path::{Path, PathBuf};

use crate::cli::plot::{plot_plan, PlotSeries};
use crate::cli::plot_runs::{plot_runs, RunGroup};
use clap::Args;
use nalgebra::Vector3;
use rmplan::objective::RmSense;
use rmplan::output::Outputs;
use rmplan::planning::task::{parse_point, PAPER_GOAL, PAPER_START};
use rmplan::planning::{plan, plan_in, refine_plan, Context, ObjectiveKind, Plan, PlanSpec, Planner, Start};
use rmplan::{Error, Result};
use serde_json::json;

use super::common::{machine, mean_and_max, progress_bar, stage_json, stats, SceneTask, Stats};
use super::experiment::{Experiment, Outcome, Runs};

#[derive(Args, Debug)]
pub struct PaperArgs {
    /// URDF of the robot (the tasks are defined for the shipped UR5 and its diffusion model).
    #[arg(long, value_name = "URDF", default_value = "robots/ur5.urdf")]
    pub robot: PathBuf,
    /// Scene JSON.
    #[arg(long, value_name = "FILE", default_value = "robots/ur5_paper_scene.json")]
    pub scene: PathBuf,
    /// Runs (seeds 1..=N) per method and task.
    #[arg(long, value_name = "N", default_value_t = 20)]
    pub runs: u64,
    /// Directory for table.md, table.csv, summary.json and the figures (created if missing).
    #[arg(long, value_name = "DIR", default_value = "docs/paper")]
    pub out: PathBuf,
    /// Also write an animated view of the paper task's seed-1 plans of RRT*-RM, DM-RM and hybrid side by side,
    /// as the paper's Figs. 3–4 compare them (one HTML file that opens offline).
    #[arg(long, value_name = "FILE.html")]
    pub view: Option<PathBuf>,
}

const MAX_RUNS: u64 = 10_000;
const FILES: [&str; 6] = ["table.md", "table.csv", "summary.json", "fig_rrt.png", "fig_dm.png", "fig_hybrid.png"];

/// One row of the table: a planner, with or without refinement.
#[derive(Clone, Copy)]
struct Method {
    planner: Planner,
    refine: bool,
}

impl Method {
    fn label(&self) -> String {
        format!("{}{}", self.planner.name(), if self.refine { " + refine" } else { "" })
    }

    /// The row whose mean cumulative RM this one's change is measured against: the unrefined plan for a refined
    /// row, the planner's RM-agnostic counterpart otherwise (rrtstar for the RRT*, CLIK and hybrid planners, dm
    /// for dm-rm).
    fn baseline(&self) -> Option<String> {
        if self.refine {
            return Some(self.planner.name().to_string());
        }
        match self.planner {
            Planner::RrtStarRm | Planner::ClikRm | Planner::Hybrid => Some("rrtstar".into()),
            Planner::DmRm => Some("dm".into()),
            _ => None,
        }
    }
}

struct Task {
    name: &'static str,
    start: Start,
    goal: Vector3<f64>,
    sense: RmSense,
    methods: Vec<Method>,
}

fn with_refinement(planners: &[Planner]) -> Vec<Method> {
    planners
        .iter()
        .flat_map(|&p| {
            let plain = Method { planner: p, refine: false };
            // hybrid refines always.
            if p == Planner::Hybrid {
                vec![plain]
            } else {
                vec![plain, Method { planner: p, refine: true }]
            }
        })
        .collect()
}

fn tasks() -> Result<Vec<Task>> {
    use Planner::*;
    let all = with_refinement(&[RrtStar, RrtStarRm, Dm, DmRm, ClikRm, Hybrid]);
    let paper_start = || Start::Configuration(PAPER_START.to_vec());
    let cube = |from: &str| parse_point(from).map(Start::TipPosition);
    Ok(vec![
        Task {
            name: "paper task (C10 → C14)",
            start: paper_start(),
            goal: Vector3::from(PAPER_GOAL),
            sense: RmSense::Minimize,
            methods: all.clone(),
        },
        Task {
            name: "C11 → C12",
            start: cube("C11")?,
            goal: parse_point("C12")?,
            sense: RmSense::Minimize,
            methods: all.clone(),
        },
        Task {
            name: "C2 → C8", start: cube("C2")?, goal: parse_point("C8")?, sense: RmSense::Minimize, methods: all
        },
        Task {
            name: "paper task (maximise)",
            start: paper_start(),
            goal: Vector3::from(PAPER_GOAL),
            sense: RmSense::Maximize,
            methods: with_refinement(&[RrtStarRm, DmRm, ClikRm, Hybrid]),
        },
    ])
}

/// What the experiment runs: one unrefined method on one task, with the refined method that refines its plans.
struct Variant<'t> {
    task: &'t Task,
    plain: Method,
    refined: Option<Method>,
}

/// One run's plan, and its refinement when the variant has a refined row.
type Planned = (Plan, Option<Outcome<Plan>>);

/// What one method achieved on one task.
struct Row {
    task: &'static str,
    method: String,
    baseline: Option<String>,
    plans: Vec<Plan>,
    failures: Vec<String>,
}

pub fn run(args: &PaperArgs) -> Result<()> {
    check_paper_args(args)?;
    let mut outputs = Outputs::new();
    outputs.declare_directory(&args.out)?;
    for f in FILES {
        let path = args.out.join(f);
        outputs.declare(&path, path.extension().and_then(|e| e.to_str()).unwrap_or(""))?;
    }
    if let Some(html) = &args.view {
        outputs.declare(html, "html")?;
    }
    let tasks = tasks()?;
    let t0 = std::time::Instant::now();
    let rows = plan_rows(args, &tasks)?;
    let elapsed = t0.elapsed().as_secs_f64();
    write_tables(args, &rows, elapsed, &mut outputs)?;
    draw_figures(args, tasks[0].name, &rows, &mut outputs)?;
    if let Some(html) = &args.view {
        draw_view(args, tasks[0].name, &rows, html, &mut outputs)?;
    }
    outputs.commit()?;
    println!("wrote {} ({})", args.out.display(), FILES.join(", "));
    Ok(())
}

fn check_paper_args(args: &PaperArgs) -> Result<()> {
    if !(1..=MAX_RUNS).contains(&args.runs) {
        return Err(Error::Invalid(format!("--runs must be between 1 and {MAX_RUNS}, got {}", args.runs)));
    }
    if !args.robot.is_file() {
        return Err(Error::Io { path: args.robot.clone(), reason: "no such file".into() });
    }
    if !args.scene.is_file() {
        return Err(Error::Io { path: args.scene.clone(), reason: "no such file".into() });
    }
    Ok(())
}

/// Every method on every task for seeds 1..=`runs`, as table rows in the order of the tasks and their methods.
fn plan_rows(args: &PaperArgs, tasks: &[Task]) -> Result<Vec<Row>> {
    let variants: Vec<Variant> = tasks
        .iter()
        .flat_map(|task| {
            task.methods.iter().filter(|m| !m.refine).map(move |&plain| Variant {
                task,
                plain,
                refined: task.methods.iter().find(|m| m.refine && m.planner == plain.planner).copied(),
            })
        })
        .collect();
    let bar = progress_bar(variants.len() as u64 * args.runs, 32);
    let runs = Experiment::new(&variants, args.runs)
        .before_each_variant(|v: &Variant| {
            bar.set_message(format!("{}: {}", short(v.task.name), v.plain.planner.name()))
        })
        .run(|variant, seed| {
            let planned = plan_and_refine(args, variant, seed);
            bar.inc(1);
            Ok(planned)
        })?;
    bar.finish_and_clear();
    Ok(runs.into_iter().flat_map(rows_of).collect())
}

/// One run. Both the plan and the refinement load one context.
fn plan_and_refine(args: &PaperArgs, variant: &Variant, seed: u64) -> Outcome<Planned> {
    let spec = spec_for(args, variant.task, variant.plain.planner, seed);
    let ctx = spec.context_spec().and_then(|c| Context::load(&c)).map_err(|e| e.to_string())?;
    let plan = plan_in(&ctx, &spec).map_err(|e| e.to_string())?;
    let refined = variant.refined.map(|_| refine_plan(&ctx, &spec, &plan).map_err(|e| e.to_string()));
    Ok((plan, refined))
}

fn spec_for(args: &PaperArgs, task: &Task, planner: Planner, seed: u64) -> PlanSpec {
    let scene_task = SceneTask {
        start: task.start.clone(),
        goal: task.goal,
        maximize: task.sense == RmSense::Maximize,
        ..SceneTask::paper(&args.robot, &args.scene)
    };
    let mut spec = scene_task.spec(planner, seed);
    // Table I compares the source paper's methods: its RRT*-RM has no line seed (rrtstar-rm has none when
    // maximising anyway).
    if planner == Planner::RrtStarRm && task.sense == RmSense::Minimize {
        spec.options.line_seed = false;
    }
    spec
}

/// The unrefined row of a variant and, if it has one, the refined row; a run without a plan fails in both.
fn rows_of(runs: Runs<Variant, Planned>) -> Vec<Row> {
    let variant = runs.variant;
    let mut plain = Row::new(variant.task.name, &variant.plain);
    let mut refined = variant.refined.map(|m| Row::new(variant.task.name, &m));
    for record in runs.records {
        match record.outcome {
            Ok((p, refined_plan)) => {
                if let (Some(row), Some(refined_plan)) = (refined.as_mut(), refined_plan) {
                    match refined_plan {
                        Ok(r) => row.plans.push(r),
                        Err(e) => row.failures.push(e),
                    }
                }
                plain.plans.push(p);
            }
            Err(e) => {
                if let Some(row) = refined.as_mut() {
                    row.failures.push(format!("no plan to refine: {e}"));
                }
                plain.failures.push(e);
            }
        }
    }
    std::iter::once(plain).chain(refined).collect()
}

fn short(name: &str) -> &str {
    name.split(" (").next().unwrap_or(name)
}

/// table.md (also printed), table.csv and summary.json.
fn write_tables(args: &PaperArgs, rows: &[Row], elapsed: f64, outputs: &mut Outputs) -> Result<()> {
    let header = format!(
        "rmplan bench paper --runs {} ({} runs per method and task, {:.0} s in all); {}; RM along base x (kg), \
         48 waypoints",
        args.runs,
        args.runs,
        elapsed,
        machine()
    );
    let markdown = markdown_table(&header, rows);
    print!("{markdown}");
    outputs.stage(&args.out.join("table.md"), markdown.as_bytes())?;
    outputs.stage(&args.out.join("table.csv"), csv_table(rows).as_bytes())?;
    let summary = json!({
        "command": format!("rmplan bench paper --runs {}", args.runs),
        "machine": machine(),
        "elapsed_s": elapsed,
        "rows": rows.iter().map(|r| r.summary()).collect::<Vec<_>>(),
    });
    stage_json(outputs, &args.out.join("summary.json"), &summary)
}

/// The figures of the paper task's runs, in the style of the paper's Figs. 3–4.
fn draw_figures(args: &PaperArgs, paper: &str, rows: &[Row], outputs: &mut Outputs) -> Result<()> {
    let find = |method: &str| rows.iter().find(|r| r.task == paper && r.method == method);
    let figures = [
        ("fig_rrt.png", "RRT* (baseline) and RRT*-RM, paper task", vec!["rrtstar", "rrtstar-rm"]),
        ("fig_dm.png", "DM (baseline) and DM-RM, paper task", vec!["dm", "dm-rm"]),
        ("fig_hybrid.png", "RRT*-RM, DM-RM and hybrid, paper task", vec!["rrtstar-rm", "dm-rm", "hybrid"]),
    ];
    for (file, title, methods) in figures {
        let groups: Vec<RunGroup> = methods
            .iter()
            .filter_map(|m| find(m))
            .filter(|r| !r.plans.is_empty())
            .map(|r| RunGroup {
                label: &r.method,
                tip_paths: r.plans.iter().map(|p| p.tip_positions.as_slice()).collect(),
                rm: r.plans.iter().map(|p| p.rm.as_slice()).collect(),
            })
            .collect();
        if groups.is_empty() {
            return Err(Error::Invalid(format!("{file}: none of {methods:?} has a successful run")));
        }
        outputs.stage_with(&args.out.join(file), |tmp| plot_runs(tmp, title, &groups, PAPER_GOAL))?;
    }
    Ok(())
}

/// The view of `bench paper --view`: the paper task's first successful plan of each compared planner.
fn draw_view(args: &PaperArgs, paper: &str, rows: &[Row], html: &Path, outputs: &mut Outputs) -> Result<()> {
    let plans = ["rrtstar-rm", "dm-rm", "hybrid"]
        .iter()
        .filter_map(|m| rows.iter().find(|r| r.task == paper && r.method == *m)?.plans.first())
        .map(|p| serde_json::to_value(p).map_err(|e| Error::Invalid(e.to_string())))
        .collect::<Result<Vec<_>>>()?;
    let robot = crate::cli::args::RobotArgs { robot: args.robot.clone(), base: None, tip: None };
    let world = crate::cli::view::ViewWorld::load(&robot, Some(&args.scene), None)?;
    let page = crate::cli::view::view_html(&plans, &world.model, &world.shapes, &world.obstacles)?;
    outputs.stage(html, page.as_bytes())
}

impl Row {
    fn new(task: &'static str, method: &Method) -> Row {
        Row { task, method: method.label(), baseline: method.baseline(), plans: Vec::new(), failures: Vec::new() }
    }

    fn values(&self, f: impl Fn(&Plan) -> f64) -> Vec<f64> {
        self.plans.iter().map(f).collect()
    }

    fn mean(&self, f: impl Fn(&Plan) -> f64) -> f64 {
        let v = self.values(f);
        if v.is_empty() {
            f64::NAN
        } else {
            stats(&v).mean
        }
    }

    fn summary(&self) -> serde_json::Value {
        json!({
            "task": self.task,
            "method": self.method,
            "runs": self.plans.len() + self.failures.len(),
            "failures": self.failures,
            "cumulative_rm": self.values(|p| p.cumulative_rm),
            "path_average_rm": self.values(|p| p.path_average_rm),
            "time_optimal_duration_s": self.values(|p| p.time_optimal_duration_s()),
            "at_limit_share": self.values(|p| p.at_limit_share()),
            "last_five_mean_rm": self.values(|p| p.last_five_mean_rm),
            "goal_error_m": self.values(|p| p.goal_error_m),
            "summed_squared_jerk": self.values(|p| p.summed_squared_jerk),
            "duration_s": self.values(|p| p.duration_s),
            "planning_time_s": self.values(|p| p.planning_time_s),
            "max_velocity_ratio": self.values(|p| p.max_velocity_ratio),
            "max_acceleration_ratio": self.values(|p| p.max_acceleration_ratio),
        })
    }
}

/// The statistics of one row's successful runs.
struct Figures {
    waypoint: Stats,
    cumulative: Stats,
    /// Mean cumulative RM over the baseline row's, minus 1.
    change: Option<f64>,
    last_five: f64,
    path_average: f64,
    goal: Stats,
    jerk: f64,
    duration: f64,
    optimal_duration: f64,
    at_limit: f64,
    time: Stats,
    /// The largest speed or acceleration ratio of any run.
    limit: f64,
}

impl Row {
    fn figures(&self, rows: &[Row]) -> Option<Figures> {
        if self.plans.is_empty() {
            return None;
        }
        let waypoint: Vec<f64> = self.plans.iter().flat_map(|p| p.rm.iter().copied()).collect();
        let cumulative = stats(&self.values(|p| p.cumulative_rm));
        let change = self
            .baseline
            .as_ref()
            .and_then(|b| rows.iter().find(|r| r.task == self.task && &r.method == b))
            .map(|b| cumulative.mean / b.mean(|p| p.cumulative_rm) - 1.0)
            .filter(|v| v.is_finite());
        Some(Figures {
            waypoint: stats(&waypoint),
            cumulative,
            change,
            last_five: self.mean(|p| p.last_five_mean_rm),
            path_average: self.mean(|p| p.path_average_rm),
            goal: stats(&self.values(|p| p.goal_error_m)),
            jerk: self.mean(|p| p.summed_squared_jerk),
            duration: self.mean(|p| p.duration_s),
            optimal_duration: self.mean(|p| p.time_optimal_duration_s()),
            at_limit: self.mean(|p| p.at_limit_share()),
            time: stats(&self.values(|p| p.planning_time_s)),
            limit: self.values(|p| p.max_velocity_ratio.max(p.max_acceleration_ratio)).into_iter().fold(0.0, f64::max),
        })
    }
}

/// The cells of one row of the Markdown table.
fn cells(row: &Row, rows: &[Row]) -> Vec<String> {
    let failed = format!("{}/{}", row.failures.len(), row.failures.len() + row.plans.len());
    let Some(f) = row.figures(rows) else {
        let mut out = vec!["—".to_string(); COLUMNS.len() - 3];
        out.push(failed);
        return out;
    };
    let (w, c) = (&f.waypoint, &f.cumulative);
    vec![
        format!("{:.3} ± {:.3} ({:.3}–{:.3})", w.mean, w.std, w.min, w.max),
        format!("{:.2} ± {:.2} ({:.2}–{:.2})", c.mean, c.std, c.min, c.max),
        f.change.map_or("—".to_string(), |v| format!("{:+.1}%", 100.0 * v)),
        format!("{:.3}", f.last_five),
        format!("{:.4}", f.path_average),
        format!("{:.2} / {:.2}", f.goal.mean * 1e3, f.goal.max * 1e3),
        format!("{:.0}", f.jerk),
        format!("{:.2}", f.duration),
        format!("{:.2}", f.optimal_duration),
        format!("{:.0}%", 100.0 * f.at_limit),
        format!("{:.2} ({:.2})", f.time.mean, f.time.max),
        format!("{:.3}", f.limit),
        failed,
    ]
}

const COLUMNS: [&str; 15] = [
    "task",
    "method",
    "RM per waypoint mean ± std (min–max)",
    "cumulative RM mean ± std (min–max)",
    "vs baseline",
    "RM last 5 mean",
    "path-average RM mean",
    "goal error mean / max (mm)",
    "summed squared jerk mean",
    "duration mean (s)",
    "time-optimal duration mean (s)",
    "time at a joint limit",
    "planning time mean (max) (s)",
    "max speed or acceleration / limit",
    "failed runs",
];

fn markdown_table(header: &str, rows: &[Row]) -> String {
    let mut out = format!("{header}\n\n| {} |\n|{}\n", COLUMNS.join(" | "), "---|".repeat(COLUMNS.len()));
    for row in rows {
        out += &format!("| {} | {} | {} |\n", row.task, row.method, cells(row, rows).join(" | "));
    }
    out += "\n\"vs baseline\": the change of the mean cumulative RM against the unrefined plan (rows + refine), \
            rrtstar (rrtstar-rm, clik-rm, hybrid) or dm (dm-rm). Planning time includes the refinement. RM is \
            measured at the plan's timing (time-optimal unless the plan says otherwise); the path-average RM is RM \
            averaged over the path's joint-space arc length, whatever the timing. \"time at a joint limit\": the \
            share of the duration at which some joint is at 99% or more of its speed or acceleration limit.\n";
    out
}

fn csv_table(rows: &[Row]) -> String {
    let mut out = String::from(
        "task,method,runs,failed,waypoint_rm_mean,waypoint_rm_std,waypoint_rm_min,waypoint_rm_max,\
         cumulative_rm_mean,cumulative_rm_std,cumulative_rm_min,cumulative_rm_max,change_vs_baseline,\
         last_five_mean_rm,path_average_rm_mean,goal_error_mean_m,goal_error_max_m,summed_squared_jerk_mean,\
         duration_mean_s,time_optimal_duration_mean_s,at_limit_share_mean,planning_time_mean_s,planning_time_max_s,\
         max_limit_ratio\n",
    );
    for row in rows {
        let runs = row.plans.len() + row.failures.len();
        let Some(f) = row.figures(rows) else {
            out += &format!("{},{},{runs},{}{}\n", row.task, row.method, row.failures.len(), ",".repeat(20));
            continue;
        };
        let (w, c) = (&f.waypoint, &f.cumulative);
        out += &format!(
            "{},{},{runs},{},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{},{:.6},{:.6},{:.6e},{:.6e},{:.3},{:.4},{:.4},{:.4},{:.4},{:.4},{:.6}\n",
            row.task,
            row.method,
            row.failures.len(),
            w.mean,
            w.std,
            w.min,
            w.max,
            c.mean,
            c.std,
            c.min,
            c.max,
            f.change.map_or(String::new(), |v| format!("{v:.6}")),
            f.last_five,
            f.path_average,
            f.goal.mean,
            f.goal.max,
            f.jerk,
            f.duration,
            f.optimal_duration,
            f.at_limit,
            f.time.mean,
            f.time.max,
            f.limit
        );
    }
    out
}

// `rmplan bench --tasks paper`.

/// What `rmplan bench --tasks paper` runs: rrtstar and rrtstar-rm on `task` for seeds 1..=`seeds`, then the
/// objectives' cost over `objective_iterations` RRT* iterations.
pub struct SeedTable {
    pub task: SceneTask,
    pub seeds: u64,
    pub objective_iterations: u64,
    pub json: Option<PathBuf>,
    pub plot: Option<PathBuf>,
}

const SEED_TABLE_PLANNERS: [Planner; 2] = [Planner::RrtStar, Planner::RrtStarRm];

/// Any failed plan ends this benchmark.
pub fn run_seed_table(table: &SeedTable, mut outputs: Outputs) -> Result<()> {
    let mut report = serde_json::Map::new();
    let runs = compare_planners(table, &mut report)?;
    let cumulative_mean =
        |r: &Runs<Planner, Plan>| stats(&r.results().map(|p| p.cumulative_rm).collect::<Vec<_>>()).mean;
    let reduction = 1.0 - cumulative_mean(&runs[1]) / cumulative_mean(&runs[0]);
    if let Some(png) = &table.plot {
        draw_seed_one(png, &runs, &mut outputs)?;
    }
    println!("rrtstar-rm reduces the mean cumulative RM by {:.1}% against rrtstar", 100.0 * reduction);
    report.insert("cumulative_rm_reduction".into(), json!(reduction));
    objective_cost(table, &mut report)?;
    if let Some(path) = &table.json {
        stage_json(&mut outputs, path, &serde_json::Value::Object(report))?;
    }
    outputs.commit()
}

/// The Table I measures of rrtstar and rrtstar-rm, one printed row and one report entry per planner.
fn compare_planners(
    table: &SeedTable,
    report: &mut serde_json::Map<String, serde_json::Value>,
) -> Result<Vec<Runs<'static, Planner, Plan>>> {
    let time = table.task.time.unwrap_or_else(|| Planner::RrtStar.default_time());
    println!("paper task, {} seeds, {} s each (RM along x, kg)", table.seeds, time);
    println!("| planner | RM per waypoint mean ± std (min, max) | cumulative RM mean ± std (min, max) | max goal error | planning time mean (max) | first solution mean (max) | iterations mean |");
    println!("|---|---|---|---|---|---|---|");
    Experiment::new(&SEED_TABLE_PLANNERS, table.seeds)
        .after_each_variant(|runs: &Runs<Planner, Plan>| report_planner(runs, report))
        .run(|&planner, seed| plan(&table.task.spec(planner, seed)).map(Ok))
}

fn report_planner(runs: &Runs<Planner, Plan>, report: &mut serde_json::Map<String, serde_json::Value>) {
    let planner = runs.variant;
    let plans: Vec<&Plan> = runs.results().collect();
    let pick = |f: &dyn Fn(&Plan) -> f64| plans.iter().map(|p| f(p)).collect::<Vec<f64>>();
    let cumulative = pick(&|p| p.cumulative_rm);
    let waypoint_rm: Vec<f64> = plans.iter().flat_map(|p| p.rm.iter().copied()).collect();
    let goal = pick(&|p| p.goal_error_m);
    let time = pick(&|p| p.planning_time_s);
    // Only plans whose RRT* found a solution itself have a first-solution time.
    let first: Vec<f64> = plans.iter().filter_map(|p| p.first_solution_time_s).collect();
    let iterations = pick(&|p| p.iterations as f64);
    let (c, w, it) = (stats(&cumulative), stats(&waypoint_rm), stats(&iterations));
    let max_goal = goal.iter().copied().fold(0.0, f64::max);
    println!(
        "| {} | {:.3} ± {:.3} ({:.3}, {:.3}) | {:.2} ± {:.2} ({:.2}, {:.2}) | {:.2} mm | {} | {} | {:.0} |",
        planner.name(),
        w.mean,
        w.std,
        w.min,
        w.max,
        c.mean,
        c.std,
        c.min,
        c.max,
        max_goal * 1000.0,
        mean_and_max(&time, 3, " s"),
        mean_and_max(&first, 3, " s"),
        it.mean
    );
    let mut entry = json!({"cumulative_rm": cumulative, "goal_error_m": goal, "planning_time_s": time,
                           "iterations": iterations, "waypoint_rm_mean": w.mean, "waypoint_rm_std": w.std});
    if !first.is_empty() {
        entry["first_solution_time_s"] = json!(first);
    }
    report.insert(planner.name().into(), entry);
}

/// Both planners' seed-1 plans in one figure, like the paper's Fig. 3.
fn draw_seed_one(png: &Path, runs: &[Runs<Planner, Plan>], outputs: &mut Outputs) -> Result<()> {
    let series: Vec<PlotSeries> = runs
        .iter()
        .filter_map(|r| r.results().next())
        .map(|p| PlotSeries { label: p.planner, tip_positions: &p.tip_positions, rm: &p.rm })
        .collect();
    outputs.stage_with(png, |tmp| plot_plan(tmp, "paper task (seed 1): RM along base x", &series, Some(PAPER_GOAL)))
}

/// Per-iteration cost: the same RRT* (plain CLIK sampler) for a fixed number of iterations, seeds 1..=5.
fn objective_cost(table: &SeedTable, report: &mut serde_json::Map<String, serde_json::Value>) -> Result<()> {
    println!(
        "\nper-iteration cost over {} RRT* iterations (rrtstar sampler, paper task, seeds 1..=5)",
        table.objective_iterations
    );
    println!("| objective | µs per iteration mean (min, max) |");
    println!("|---|---|");
    let objectives = [
        ("ReflectedMassObjective", ObjectiveKind::ReflectedMass),
        ("PathLengthOptimizationObjective", ObjectiveKind::JointPathLength),
    ];
    // The iteration count sets the work; the time only caps it.
    let capped = SceneTask { time: Some(60.0), ..table.task.clone() };
    Experiment::new(&objectives, 5)
        .after_each_variant(|runs: &Runs<(&str, ObjectiveKind), f64>| {
            let (name, _) = runs.variant;
            let per_iteration: Vec<f64> = runs.results().copied().collect();
            let s = stats(&per_iteration);
            println!("| {name} | {:.1} ({:.1}, {:.1}) |", s.mean, s.min, s.max);
            debug_assert!(per_iteration.iter().all(|v| v.is_finite()));
            report.insert(format!("us_per_iteration_{name}"), json!(per_iteration));
        })
        .run(|&(_, objective), seed| {
            let mut spec = capped.spec(Planner::RrtStar, seed);
            spec.options.objective = objective;
            spec.options.iterations = Some(table.objective_iterations);
            let p = plan(&spec)?;
            if p.iterations == 0 {
                return Err(Error::Invalid(format!(
                    "seed {seed}: RRT* ran no iteration, nothing to time per iteration"
                )));
            }
            Ok(Ok(1e6 * p.planning_time_s / p.iterations as f64))
        })?;
    Ok(())
}
