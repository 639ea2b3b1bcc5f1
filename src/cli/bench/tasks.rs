//! `rmplan bench --tasks set|cube|cells`: planners (or objectives) compared over a set of tasks, several seeds
//! each. Unsolved runs are counted, not fatal; the summary says on how many tasks the second variant beats the
//! first, and for the cells (`planning::cells`) per cell type: solved, mean cumulative RM and its ratio.

use std::path::Path;

use std::collections::BTreeMap;

use nalgebra::Vector3;
use rmplan::objective::{RmNormalization, RmSense};
use rmplan::output::Outputs;
use rmplan::planning::cells::CellTask;
use rmplan::planning::options::NormalizationChoice;
use rmplan::planning::task::{parse_point, BenchTask};
use rmplan::planning::{plan, GoalKind, PlanSpec, Planner, Start};
use rmplan::Result;
use serde_json::json;

use super::common::{repo_file, stage_json, stats, Stats};
use super::experiment::{Experiment, Outcome, Runs};

/// One way of planning a task.
pub struct Variant {
    pub label: &'static str,
    pub planner: Planner,
    pub beta: Option<f64>,
    pub sense: RmSense,
}

/// What a task-set benchmark compares.
pub enum Comparison {
    /// rrtstar (beta = 1) against rrtstar-rm at `beta`.
    Planners { beta: f64 },
    /// The objective alone: the rrtstar planner (plain CLIK sampler, no nullspace term) with path length
    /// (beta = 1) against the RM objective at `beta`, minimising and maximising.
    Objective { beta: f64 },
    /// dm against dm-rm, on the tasks whose robot has a diffusion model beside its URDF.
    Diffusion,
}

impl Comparison {
    fn variants(&self) -> Vec<Variant> {
        let variant = |label, planner, beta, sense| Variant { label, planner, beta, sense };
        match *self {
            Comparison::Planners { beta } => vec![
                variant("rrtstar", Planner::RrtStar, None, RmSense::Minimize),
                variant("rrtstar-rm", Planner::RrtStarRm, Some(beta), RmSense::Minimize),
            ],
            Comparison::Objective { beta } => vec![
                variant("path length", Planner::RrtStar, Some(1.0), RmSense::Minimize),
                variant("RM objective, minimise", Planner::RrtStar, Some(beta), RmSense::Minimize),
                variant("RM objective, maximise", Planner::RrtStar, Some(beta), RmSense::Maximize),
            ],
            Comparison::Diffusion => vec![
                variant("dm", Planner::Dm, None, RmSense::Minimize),
                variant("dm-rm", Planner::DmRm, None, RmSense::Minimize),
            ],
        }
    }
}

/// Settings shared by every run of a task-set benchmark.
pub struct RunSettings {
    pub seeds: u64,
    pub time: f64,
    pub iterations: Option<u64>,
    /// `None`: estimated from the robot.
    pub normalization: Option<RmNormalization>,
    /// Refine every plan (`plan --refine`).
    pub refine: bool,
    /// rrtstar-rm with its line seed (`false`: `--no-line-seed`).
    pub line_seed: bool,
}

/// One task of a set: its name, its group (the cell type; empty for the cube sets), and its plan request without
/// planner, seed or budget.
pub struct Case {
    pub name: String,
    pub group: String,
    pub base: PlanSpec,
}

impl Case {
    /// A cube task: start and goal tip positions (ISO cube points) in its scene.
    pub fn from_bench_task(task: &BenchTask) -> Result<Case> {
        let mut base = PlanSpec::new(
            repo_file(task.urdf),
            Start::TipPosition(parse_point(task.from)?),
            parse_point(task.to)?,
            Vector3::from(task.direction),
        );
        base.tip = task.tip.map(str::to_string);
        base.options.scene = Some(repo_file(task.scene));
        Ok(Case { name: task.name.clone(), group: String::new(), base })
    }

    /// A cell problem: a start configuration and a pose goal (the goal configuration's tip pose).
    pub fn from_cell_task(task: &CellTask, orientation_tolerance: f64) -> Result<Case> {
        let orientation = rmplan::spatial::rotation_from_quaternion(task.goal_orientation).ok_or_else(|| {
            rmplan::Error::Invalid(format!("cell task '{}': its goal quaternion has no length", task.name))
        })?;
        let mut base = PlanSpec::new(
            repo_file(&task.urdf),
            Start::Configuration(task.start.clone()),
            Vector3::from(task.goal_position),
            Vector3::from(task.direction),
        );
        base.goal_kind = GoalKind::Pose { orientation: Some(orientation), tolerance: orientation_tolerance };
        base.tip = task.tip.clone();
        base.options.scene = Some(repo_file(&task.scene));
        base.options.collision = task.collision.as_deref().map(repo_file);
        Ok(Case { name: task.name.clone(), group: format!("{} {}", task.robot, task.cell), base })
    }
}

/// Plan every task with every variant of `comparison`, print a table and write the JSON report to `json`.
pub fn run(
    mut tasks: Vec<Case>,
    comparison: &Comparison,
    settings: &RunSettings,
    json: Option<&Path>,
    mut outputs: Outputs,
) -> Result<()> {
    if matches!(comparison, Comparison::Diffusion) {
        tasks.retain(has_diffusion_model);
    }
    let report = run_task_set(&tasks, &comparison.variants(), settings)?;
    if let Some(path) = json {
        stage_json(&mut outputs, path, &report)?;
    }
    outputs.commit()
}

/// Whether a task's robot has a diffusion model beside its URDF.
fn has_diffusion_model(task: &Case) -> bool {
    rmplan::planning::planner::diffusion::default_model_path(&task.base.urdf).is_some()
}

/// One task planned with one variant; `index` is the variant's place in the comparison.
struct Trial<'a> {
    task: &'a Case,
    variant: &'a Variant,
    index: usize,
}

/// What a solved run contributes: its cumulative and its largest RM, and what it reached.
struct Solved {
    cumulative_rm: f64,
    max_rm: f64,
    duration_s: f64,
    time_optimal_duration_s: f64,
    goal_error_m: f64,
    goal_orientation_error_rad: Option<f64>,
}

/// Plan every task with every variant for seeds 1..=`seeds`; print a table and return the JSON report.
fn run_task_set(tasks: &[Case], variants: &[Variant], settings: &RunSettings) -> Result<serde_json::Value> {
    print_header(tasks.len(), settings);
    let trials: Vec<Trial> = tasks
        .iter()
        .flat_map(|task| variants.iter().enumerate().map(move |(index, variant)| Trial { task, variant, index }))
        .collect();
    let mut tally = Tally::new(variants.len(), settings.seeds);
    Experiment::new(&trials, settings.seeds)
        .after_each_variant(|runs: &Runs<Trial, Solved>| tally.add(runs))
        .run(|trial, seed| Ok(run_once(trial, seed, settings)))?;
    Ok(tally.finish(tasks.len(), variants, settings))
}

fn print_header(tasks: usize, settings: &RunSettings) {
    let RunSettings { seeds, time, iterations, refine, line_seed, .. } = *settings;
    let mut budget = match iterations {
        Some(i) => format!("{i} iterations (at most {time} s)"),
        None => format!("{time} s"),
    };
    if refine {
        budget += ", refined";
    }
    if !line_seed {
        budget += ", rrtstar-rm without its line seed";
    }
    println!("{tasks} tasks, seeds 1..={seeds}, {budget} per run; cumulative RM over 48 waypoints (kg)");
    println!(
        "| task | variant | solved | cumulative RM mean ± std (min, max) | std/mean | max RM mean | duration mean (s) \
         | time-optimal duration mean (s) |"
    );
    println!("|---|---|---|---|---|---|---|---|");
}

fn run_once(trial: &Trial, seed: u64, settings: &RunSettings) -> Outcome<Solved> {
    task_spec(trial.task, trial.variant, seed, settings)
        .and_then(|spec| plan(&spec))
        .map(|p| Solved {
            cumulative_rm: p.cumulative_rm,
            max_rm: p.max_rm,
            duration_s: p.duration_s,
            time_optimal_duration_s: p.time_optimal_duration_s(),
            goal_error_m: p.goal_error_m,
            goal_orientation_error_rad: p.goal_orientation_error_rad,
        })
        .map_err(|e| e.to_string())
}

fn task_spec(task: &Case, variant: &Variant, seed: u64, settings: &RunSettings) -> Result<PlanSpec> {
    let mut spec = task.base.clone();
    let o = &mut spec.options;
    o.planner = Some(variant.planner);
    o.maximize = variant.sense == RmSense::Maximize;
    o.seed = variant.planner.has_randomness().then_some(seed);
    o.time = variant.planner.runs_rrt().then_some(settings.time);
    let o = &mut spec.options;
    o.beta = variant.beta;
    o.refine = settings.refine;
    o.line_seed = settings.line_seed || variant.planner != Planner::RrtStarRm;
    if variant.planner.runs_rrt() {
        o.iterations = settings.iterations;
        o.rm_normalization = settings.normalization.map(NormalizationChoice::Fixed);
    }
    Ok(spec)
}

/// The table's rows as each task and variant finishes, and the totals for the summary.
struct Tally {
    seeds: u64,
    runs: Vec<u64>,
    solved: Vec<u64>,
    worst_spread: Vec<f64>,
    /// Tasks on which the second variant has the lower mean.
    wins: usize,
    report: Vec<serde_json::Value>,
    /// The task under way: each finished variant's mean and results.
    means: Vec<f64>,
    task_report: serde_json::Map<String, serde_json::Value>,
    /// Per group (cell type) and variant: runs, solved runs, per-task means, the largest goal errors.
    groups: BTreeMap<String, Vec<GroupTally>>,
}

#[derive(Clone, Default)]
struct GroupTally {
    runs: u64,
    solved: u64,
    /// Mean cumulative RM of each task (NaN where unsolved), in task order.
    task_means: Vec<f64>,
    worst_goal_error_m: f64,
    worst_orientation_error_rad: f64,
}

impl Tally {
    fn new(variants: usize, seeds: u64) -> Tally {
        Tally {
            seeds,
            runs: vec![0; variants],
            solved: vec![0; variants],
            worst_spread: vec![0.0; variants],
            wins: 0,
            report: Vec::new(),
            means: Vec::new(),
            task_report: serde_json::Map::new(),
            groups: BTreeMap::new(),
        }
    }

    /// Print the row of one task and variant; after the task's last variant, close the task.
    fn add(&mut self, runs: &Runs<Trial, Solved>) {
        let Trial { task, variant, index: v } = *runs.variant;
        let seeds = self.seeds;
        let cumulative: Vec<f64> = runs.results().map(|s| s.cumulative_rm).collect();
        let peaks: Vec<f64> = runs.results().map(|s| s.max_rm).collect();
        let durations: Vec<f64> = runs.results().map(|s| s.duration_s).collect();
        let optimal: Vec<f64> = runs.results().map(|s| s.time_optimal_duration_s).collect();
        let errors: Vec<String> = runs.failures().map(|(seed, e)| format!("seed {seed}: {e}")).collect();
        self.runs[v] += runs.records.len() as u64;
        self.solved[v] += cumulative.len() as u64;
        if !task.group.is_empty() {
            let variants = self.runs.len();
            let group =
                &mut self.groups.entry(task.group.clone()).or_insert_with(|| vec![GroupTally::default(); variants])[v];
            group.runs += runs.records.len() as u64;
            group.solved += cumulative.len() as u64;
            group.task_means.push(if cumulative.is_empty() { f64::NAN } else { stats(&cumulative).mean });
            for solved in runs.results() {
                group.worst_goal_error_m = group.worst_goal_error_m.max(solved.goal_error_m);
                group.worst_orientation_error_rad =
                    group.worst_orientation_error_rad.max(solved.goal_orientation_error_rad.unwrap_or(0.0));
            }
        }
        let line = if cumulative.is_empty() {
            self.means.push(f64::NAN);
            format!("| {} | {} | 0/{seeds} | – | – | – | – | – |", task.name, variant.label)
        } else {
            let Stats { mean, std, min, max } = stats(&cumulative);
            let spread = std / mean;
            self.worst_spread[v] = self.worst_spread[v].max(spread);
            self.means.push(mean);
            format!(
                "| {} | {} | {}/{seeds} | {mean:.2} ± {std:.2} ({min:.2}, {max:.2}) | {:.1}% | {:.3} | {:.2} | {:.2} |",
                task.name,
                variant.label,
                cumulative.len(),
                100.0 * spread,
                stats(&peaks).mean,
                stats(&durations).mean,
                stats(&optimal).mean
            )
        };
        println!("{line}");
        self.task_report.insert(
            variant.label.into(),
            json!({"cumulative_rm": cumulative, "max_rm": peaks, "duration_s": durations,
                                           "time_optimal_duration_s": optimal, "errors": errors}),
        );
        if v + 1 == self.runs.len() {
            self.close_task(&task.name);
        }
    }

    /// Per group: each variant's solved share, mean cumulative RM over the tasks both solved, and the second's
    /// ratio to the first (mean over those tasks, and the largest on one task); printed as a table.
    fn group_summary(&self, variants: &[Variant]) -> serde_json::Value {
        if self.groups.is_empty() {
            return json!([]);
        }
        let second = variants.get(1).map_or("-", |v| v.label);
        println!();
        println!("| cell | variant | solved | mean cumulative RM (both solved) | {second} / {} mean (max) | worst goal error (mm, rad) |", variants[0].label);
        println!("|---|---|---|---|---|---|");
        let mut out = Vec::new();
        for (name, tallies) in &self.groups {
            let both: Vec<usize> = (0..tallies[0].task_means.len())
                .filter(|&t| tallies.iter().all(|g| g.task_means.get(t).is_some_and(|m| m.is_finite())))
                .collect();
            let ratios: Vec<f64> = match tallies.get(1) {
                Some(g) => both.iter().map(|&t| g.task_means[t] / tallies[0].task_means[t]).collect(),
                None => Vec::new(),
            };
            let (ratio_mean, ratio_max) = match ratios.is_empty() {
                true => (f64::NAN, f64::NAN),
                false => {
                    (ratios.iter().sum::<f64>() / ratios.len() as f64, ratios.iter().copied().fold(f64::MIN, f64::max))
                }
            };
            let mut rows = Vec::new();
            for (v, g) in tallies.iter().enumerate() {
                let mean = match both.is_empty() {
                    true => f64::NAN,
                    false => both.iter().map(|&t| g.task_means[t]).sum::<f64>() / both.len() as f64,
                };
                let ratio = if v == 1 && ratio_mean.is_finite() {
                    format!("{ratio_mean:.3} ({ratio_max:.3})")
                } else {
                    "–".into()
                };
                let finite = |x: f64| if x.is_finite() { format!("{x:.2}") } else { "–".into() };
                println!(
                    "| {name} | {} | {}/{} ({:.0}%) | {} | {ratio} | {:.3}, {:.4} |",
                    variants[v].label,
                    g.solved,
                    g.runs,
                    100.0 * g.solved as f64 / g.runs.max(1) as f64,
                    finite(mean),
                    1000.0 * g.worst_goal_error_m,
                    g.worst_orientation_error_rad
                );
                rows.push(json!({"variant": variants[v].label, "solved": g.solved, "runs": g.runs,
                                 "mean_cumulative_rm_both_solved": mean.is_finite().then_some(mean),
                                 "worst_goal_error_m": g.worst_goal_error_m,
                                 "worst_orientation_error_rad": g.worst_orientation_error_rad}));
            }
            out.push(json!({"group": name, "tasks_both_solved": both.len(), "variants": rows,
                            "ratio_mean": ratio_mean.is_finite().then_some(ratio_mean),
                            "ratio_max": ratio_max.is_finite().then_some(ratio_max)}));
        }
        json!(out)
    }

    fn close_task(&mut self, name: &str) {
        // For the minimising variants: does the second beat the first on this task's mean?
        if self.means.len() >= 2 && self.means[1] < self.means[0] {
            self.wins += 1;
        }
        self.means.clear();
        let results = std::mem::take(&mut self.task_report);
        self.report.push(json!({"task": name, "results": results}));
    }

    /// Print the summary and return the JSON report.
    fn finish(self, tasks: usize, variants: &[Variant], settings: &RunSettings) -> serde_json::Value {
        for (v, variant) in variants.iter().enumerate() {
            println!(
                "{}: solved {}/{} runs ({:.1}%), largest std/mean on a task {:.1}%",
                variant.label,
                self.solved[v],
                self.runs[v],
                100.0 * self.solved[v] as f64 / self.runs[v] as f64,
                100.0 * self.worst_spread[v]
            );
        }
        if variants.len() >= 2 {
            println!("{} has the lower mean cumulative RM on {} of {tasks} tasks", variants[1].label, self.wins);
        }
        let groups = self.group_summary(variants);
        json!({
            "groups": groups,
            "tasks": self.report,
            "solved": self.solved,
            "runs": self.runs,
            "second_wins": self.wins,
            "refined": settings.refine,
            "line_seed": settings.line_seed,
        })
    }
}
