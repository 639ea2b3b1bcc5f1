//! `rmplan bench --tasks set|cube`: planners (or objectives) compared over a set of tasks, several seeds each.
//! Unsolved runs are counted, not fatal; the summary says on how many tasks the second variant beats the first.

use std::path::Path;

use nalgebra::Vector3;
use rmplan::objective::{RmNormalization, RmSense};
use rmplan::output::Outputs;
use rmplan::planning::options::NormalizationChoice;
use rmplan::planning::task::{parse_point, BenchTask};
use rmplan::planning::{plan, PlanSpec, Planner, Start};
use rmplan::Result;
use serde_json::json;

use super::common::{repo_file, stage_json, stats, SceneTask, Stats};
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

/// Plan every task with every variant of `comparison`, print a table and write the JSON report to `json`.
pub fn run(
    mut tasks: Vec<BenchTask>,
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
fn has_diffusion_model(task: &BenchTask) -> bool {
    rmplan::planning::planner::diffusion::default_model_path(&repo_file(task.urdf)).is_some()
}

/// One task planned with one variant; `index` is the variant's place in the comparison.
struct Trial<'a> {
    task: &'a BenchTask,
    variant: &'a Variant,
    index: usize,
}

/// What a solved run contributes: its cumulative and its largest RM.
struct Solved {
    cumulative_rm: f64,
    max_rm: f64,
    duration_s: f64,
    time_optimal_duration_s: f64,
}

/// Plan every task with every variant for seeds 1..=`seeds`; print a table and return the JSON report.
fn run_task_set(tasks: &[BenchTask], variants: &[Variant], settings: &RunSettings) -> Result<serde_json::Value> {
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
        })
        .map_err(|e| e.to_string())
}

fn task_spec(task: &BenchTask, variant: &Variant, seed: u64, settings: &RunSettings) -> Result<PlanSpec> {
    let scene_task = SceneTask {
        robot: repo_file(task.urdf),
        scene: repo_file(task.scene),
        start: Start::TipPosition(parse_point(task.from)?),
        goal: parse_point(task.to)?,
        direction: Vector3::from(task.direction),
        maximize: variant.sense == RmSense::Maximize,
        time: Some(settings.time),
        payload: None,
    };
    let mut spec = scene_task.spec(variant.planner, seed);
    spec.tip = task.tip.map(str::to_string);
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
        json!({
            "tasks": self.report,
            "solved": self.solved,
            "runs": self.runs,
            "second_wins": self.wins,
            "refined": settings.refine,
            "line_seed": settings.line_seed,
        })
    }
}
