//! `rmplan bench paper`: the paper's Table I, extended, from one command. Every planner (and each with
//! `--refine`) on the paper task and two more cube pairs, RM along base x in the paper scene, plus maximising on the
//! paper task; a Markdown and a CSV table, a JSON summary, and figures in the style of the paper's Figs. 3–4.
//!
//! A run that fails (no solution, no valid diffusion sample) is counted in the table, not fatal. Each `--refine`
//! row refines the plan of the row above it (`planning::refine_plan`), so the pair differs only by the
//! refinement.

use std::path::PathBuf;

use super::plot_runs::{plot_runs, RunGroup};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use nalgebra::Vector3;
use rmplan::objective::RmSense;
use rmplan::output::Outputs;
use rmplan::planning::task::{parse_point, PAPER_DIRECTION, PAPER_GOAL, PAPER_START};
use rmplan::planning::{plan_in, refine_plan, Context, Plan, PlanSpec, Planner, Start};
use rmplan::{Error, Result};
use serde_json::json;

use super::bench::stats;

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
}

const MAX_RUNS: u64 = 10_000;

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

/// What one method achieved on one task.
struct Row {
    task: &'static str,
    method: String,
    baseline: Option<String>,
    plans: Vec<Plan>,
    failures: Vec<String>,
}

pub fn run(args: &PaperArgs) -> Result<()> {
    if !(1..=MAX_RUNS).contains(&args.runs) {
        return Err(Error::Invalid(format!("--runs must be between 1 and {MAX_RUNS}, got {}", args.runs)));
    }
    if !args.robot.is_file() {
        return Err(Error::Io { path: args.robot.clone(), reason: "no such file".into() });
    }
    if !args.scene.is_file() {
        return Err(Error::Io { path: args.scene.clone(), reason: "no such file".into() });
    }
    std::fs::create_dir_all(&args.out)
        .map_err(|e| Error::Io { path: args.out.clone(), reason: format!("cannot create the directory: {e}") })?;
    let files = ["table.md", "table.csv", "summary.json", "fig_rrt.png", "fig_dm.png", "fig_hybrid.png"];
    let mut outputs = Outputs::new();
    for f in files {
        let path = args.out.join(f);
        outputs.declare(&path, path.extension().and_then(|e| e.to_str()).unwrap_or(""))?;
    }
    let tasks = tasks()?;
    let total: u64 =
        tasks.iter().map(|t| t.methods.iter().filter(|m| !m.refine).count() as u64).sum::<u64>() * args.runs;
    let bar = ProgressBar::new(total).with_style(
        ProgressStyle::with_template("{msg:32} [{bar:40}] {pos}/{len} plans, {elapsed} (eta {eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let t0 = std::time::Instant::now();
    let mut rows: Vec<Row> = Vec::new();
    for task in &tasks {
        for method in task.methods.iter().filter(|m| !m.refine) {
            bar.set_message(format!("{}: {}", short(task.name), method.planner.name()));
            let refined_method = task.methods.iter().find(|m| m.refine && m.planner == method.planner);
            let mut plain = Row::new(task.name, method);
            let mut refined = refined_method.map(|m| Row::new(task.name, m));
            for seed in 1..=args.runs {
                let spec = spec_for(args, task, method.planner, seed);
                let planned = spec.context_spec().and_then(|c| Context::load(&c)).and_then(|ctx| {
                    let p = plan_in(&ctx, &spec)?;
                    let refined_plan = refined.is_some().then(|| refine_plan(&ctx, &spec, &p));
                    Ok((p, refined_plan))
                });
                match planned {
                    Ok((p, refined_plan)) => {
                        if let (Some(row), Some(refined_plan)) = (refined.as_mut(), refined_plan) {
                            match refined_plan {
                                Ok(r) => row.plans.push(r),
                                Err(e) => row.failures.push(e.to_string()),
                            }
                        }
                        plain.plans.push(p);
                    }
                    Err(e) => {
                        plain.failures.push(e.to_string());
                        if let Some(row) = refined.as_mut() {
                            row.failures.push(format!("no plan to refine: {e}"));
                        }
                    }
                }
                bar.inc(1);
            }
            rows.push(plain);
            rows.extend(refined);
        }
    }
    bar.finish_and_clear();
    let elapsed = t0.elapsed().as_secs_f64();

    let header = format!(
        "rmplan bench paper --runs {} ({} runs per method and task, {:.0} s in all); {}; RM along base x (kg), \
         48 waypoints",
        args.runs,
        args.runs,
        elapsed,
        machine()
    );
    let markdown = markdown_table(&header, &rows);
    print!("{markdown}");
    outputs.stage(&args.out.join("table.md"), markdown.as_bytes())?;
    outputs.stage(&args.out.join("table.csv"), csv_table(&rows).as_bytes())?;
    let summary = json!({
        "command": format!("rmplan bench paper --runs {}", args.runs),
        "machine": machine(),
        "elapsed_s": elapsed,
        "rows": rows.iter().map(|r| r.summary()).collect::<Vec<_>>(),
    });
    let text = serde_json::to_string_pretty(&summary).map_err(|e| Error::Invalid(e.to_string()))? + "\n";
    outputs.stage(&args.out.join("summary.json"), text.as_bytes())?;

    let paper = tasks[0].name;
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
    outputs.commit()?;
    println!("wrote {} ({})", args.out.display(), files.join(", "));
    Ok(())
}

fn short(name: &str) -> &str {
    name.split(" (").next().unwrap_or(name)
}

fn spec_for(args: &PaperArgs, task: &Task, planner: Planner, seed: u64) -> PlanSpec {
    let mut spec = PlanSpec::new(&args.robot, task.start.clone(), task.goal, Vector3::from(PAPER_DIRECTION));
    spec.options.planner = Some(planner);
    spec.options.maximize = task.sense == RmSense::Maximize;
    spec.options.scene = Some(args.scene.clone());
    spec.options.seed = planner.has_randomness().then_some(seed);
    // Table I compares the source paper's methods: its RRT*-RM has no line seed (rrtstar-rm has none when
    // maximising anyway).
    if planner == Planner::RrtStarRm && task.sense == RmSense::Minimize {
        spec.options.line_seed = false;
    }
    spec
}

/// The CPU and its core count, for the table's header.
pub(super) fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    format!("{cpu}, {cores} cores")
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
    waypoint: super::bench::Stats,
    cumulative: super::bench::Stats,
    /// Mean cumulative RM over the baseline row's, minus 1.
    change: Option<f64>,
    last_five: f64,
    goal: super::bench::Stats,
    jerk: f64,
    duration: f64,
    time: super::bench::Stats,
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
            goal: stats(&self.values(|p| p.goal_error_m)),
            jerk: self.mean(|p| p.summed_squared_jerk),
            duration: self.mean(|p| p.duration_s),
            time: stats(&self.values(|p| p.planning_time_s)),
            limit: self.values(|p| p.max_velocity_ratio.max(p.max_acceleration_ratio)).into_iter().fold(0.0, f64::max),
        })
    }
}

/// The cells of one row of the Markdown table.
fn cells(row: &Row, rows: &[Row]) -> Vec<String> {
    let failed = format!("{}/{}", row.failures.len(), row.failures.len() + row.plans.len());
    let Some(f) = row.figures(rows) else {
        let mut out = vec!["—".to_string(); 9];
        out.push(failed);
        return out;
    };
    let (w, c) = (&f.waypoint, &f.cumulative);
    vec![
        format!("{:.3} ± {:.3} ({:.3}–{:.3})", w.mean, w.std, w.min, w.max),
        format!("{:.2} ± {:.2} ({:.2}–{:.2})", c.mean, c.std, c.min, c.max),
        f.change.map_or("—".to_string(), |v| format!("{:+.1}%", 100.0 * v)),
        format!("{:.3}", f.last_five),
        format!("{:.2} / {:.2}", f.goal.mean * 1e3, f.goal.max * 1e3),
        format!("{:.0}", f.jerk),
        format!("{:.2}", f.duration),
        format!("{:.2} ({:.2})", f.time.mean, f.time.max),
        format!("{:.3}", f.limit),
        failed,
    ]
}

const COLUMNS: [&str; 12] = [
    "task",
    "method",
    "RM per waypoint mean ± std (min–max)",
    "cumulative RM mean ± std (min–max)",
    "vs baseline",
    "RM last 5 mean",
    "goal error mean / max (mm)",
    "summed squared jerk mean",
    "duration mean (s)",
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
            rrtstar (rrtstar-rm, clik-rm, hybrid) or dm (dm-rm). Planning time includes the refinement.\n";
    out
}

fn csv_table(rows: &[Row]) -> String {
    let mut out = String::from(
        "task,method,runs,failed,waypoint_rm_mean,waypoint_rm_std,waypoint_rm_min,waypoint_rm_max,\
         cumulative_rm_mean,cumulative_rm_std,cumulative_rm_min,cumulative_rm_max,change_vs_baseline,\
         last_five_mean_rm,goal_error_mean_m,goal_error_max_m,summed_squared_jerk_mean,duration_mean_s,\
         planning_time_mean_s,planning_time_max_s,max_limit_ratio\n",
    );
    for row in rows {
        let runs = row.plans.len() + row.failures.len();
        let Some(f) = row.figures(rows) else {
            out += &format!("{},{},{runs},{}{}\n", row.task, row.method, row.failures.len(), ",".repeat(17));
            continue;
        };
        let (w, c) = (&f.waypoint, &f.cumulative);
        out += &format!(
            "{},{},{runs},{},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{},{:.6},{:.6e},{:.6e},{:.3},{:.4},{:.4},{:.4},{:.6}\n",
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
            f.goal.mean,
            f.goal.max,
            f.jerk,
            f.duration,
            f.time.mean,
            f.time.max,
            f.limit
        );
    }
    out
}
