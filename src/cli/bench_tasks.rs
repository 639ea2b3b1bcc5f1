//! `rmplan bench --tasks set|cube`: planners (or objectives) compared over a set of tasks, several seeds each.
//! Unsolved runs are counted, not fatal; the summary says on how many tasks the second variant beats the first.

use std::path::{Path, PathBuf};

use nalgebra::Vector3;
use rmplan::objective::{RmNormalization, RmSense};
use rmplan::planning::options::NormalizationChoice;
use rmplan::planning::task::{parse_point, BenchTask};
use rmplan::planning::{plan, PlanSpec, Planner, Start};
use rmplan::Result;
use serde_json::json;

use super::bench::{stats, Stats};

/// One way of planning a task.
pub struct Variant {
    pub label: &'static str,
    pub planner: Planner,
    pub beta: Option<f64>,
    pub sense: RmSense,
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

/// rrtstar (beta = 1) against rrtstar-rm at `beta`.
pub fn planner_variants(beta: f64) -> Vec<Variant> {
    vec![
        Variant { label: "rrtstar", planner: Planner::RrtStar, beta: None, sense: RmSense::Minimize },
        Variant { label: "rrtstar-rm", planner: Planner::RrtStarRm, beta: Some(beta), sense: RmSense::Minimize },
    ]
}

/// The objective alone: the rrtstar planner (plain CLIK sampler, no nullspace term) with path length (beta = 1)
/// against the RM objective at `beta`, minimising and maximising.
pub fn objective_variants(beta: f64) -> Vec<Variant> {
    let beta = Some(beta);
    vec![
        Variant { label: "path length", planner: Planner::RrtStar, beta: Some(1.0), sense: RmSense::Minimize },
        Variant { label: "RM objective, minimise", planner: Planner::RrtStar, beta, sense: RmSense::Minimize },
        Variant { label: "RM objective, maximise", planner: Planner::RrtStar, beta, sense: RmSense::Maximize },
    ]
}

/// dm against dm-rm (the diffusion planners, with the model beside each task's URDF).
pub fn diffusion_variants() -> Vec<Variant> {
    vec![
        Variant { label: "dm", planner: Planner::Dm, beta: None, sense: RmSense::Minimize },
        Variant { label: "dm-rm", planner: Planner::DmRm, beta: None, sense: RmSense::Minimize },
    ]
}

/// Whether a task's robot has a diffusion model beside its URDF.
pub fn has_diffusion_model(task: &BenchTask) -> bool {
    rmplan::planning::planner::diffusion::default_model_path(&repo_file(task.urdf)).is_some()
}

/// A repository file: relative to the working directory, else to the source tree rmplan was built from.
fn repo_file(path: &str) -> PathBuf {
    let local = PathBuf::from(path);
    if local.exists() {
        local
    } else {
        Path::new(env!("CARGO_MANIFEST_DIR")).join(path)
    }
}

fn task_spec(task: &BenchTask, variant: &Variant, seed: u64, settings: &RunSettings) -> Result<PlanSpec> {
    let mut spec = PlanSpec::new(
        repo_file(task.urdf),
        Start::TipPosition(parse_point(task.from)?),
        parse_point(task.to)?,
        Vector3::from(task.direction),
    );
    spec.tip = task.tip.map(str::to_string);
    let o = &mut spec.options;
    o.scene = Some(repo_file(task.scene));
    o.planner = Some(variant.planner);
    o.beta = variant.beta;
    o.maximize = variant.sense == RmSense::Maximize;
    o.seed = variant.planner.has_randomness().then_some(seed);
    o.refine = settings.refine;
    o.line_seed = settings.line_seed || variant.planner != Planner::RrtStarRm;
    if variant.planner.runs_rrt() {
        o.time = Some(settings.time);
        o.iterations = settings.iterations;
        o.rm_normalization = settings.normalization.map(NormalizationChoice::Fixed);
    }
    Ok(spec)
}

/// Plan every task with every variant for seeds 1..=`seeds`; print a table and return the JSON report.
pub fn run_task_set(tasks: &[BenchTask], variants: &[Variant], settings: &RunSettings) -> Result<serde_json::Value> {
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
    println!("{} tasks, seeds 1..={seeds}, {budget} per run; cumulative RM over 48 waypoints (kg)", tasks.len());
    println!("| task | variant | solved | cumulative RM mean ± std (min, max) | std/mean | max RM mean |");
    println!("|---|---|---|---|---|---|");
    let mut report = Vec::new();
    let (mut runs, mut solved) = (vec![0u64; variants.len()], vec![0u64; variants.len()]);
    let mut wins = 0;
    let mut worst_spread = vec![0.0f64; variants.len()];
    for task in tasks {
        let mut means = Vec::new();
        let mut task_report = serde_json::Map::new();
        for (v, variant) in variants.iter().enumerate() {
            let (mut cumulative, mut peaks, mut errors) = (Vec::new(), Vec::new(), Vec::new());
            for seed in 1..=seeds {
                runs[v] += 1;
                match task_spec(task, variant, seed, settings).and_then(|spec| plan(&spec)) {
                    Ok(p) => {
                        solved[v] += 1;
                        cumulative.push(p.cumulative_rm);
                        peaks.push(p.max_rm);
                    }
                    Err(e) => errors.push(format!("seed {seed}: {e}")),
                }
            }
            let line = if cumulative.is_empty() {
                means.push(f64::NAN);
                format!("| {} | {} | 0/{seeds} | – | – | – |", task.name, variant.label)
            } else {
                let Stats { mean, std, min, max } = stats(&cumulative);
                let spread = std / mean;
                worst_spread[v] = worst_spread[v].max(spread);
                means.push(mean);
                format!(
                    "| {} | {} | {}/{seeds} | {mean:.2} ± {std:.2} ({min:.2}, {max:.2}) | {:.1}% | {:.3} |",
                    task.name,
                    variant.label,
                    cumulative.len(),
                    100.0 * spread,
                    stats(&peaks).mean
                )
            };
            println!("{line}");
            task_report
                .insert(variant.label.into(), json!({"cumulative_rm": cumulative, "max_rm": peaks, "errors": errors}));
        }
        // For the minimising variants: does the second beat the first on this task's mean?
        if means.len() >= 2 && means[1] < means[0] {
            wins += 1;
        }
        report.push(json!({"task": task.name, "results": task_report}));
    }
    for (v, variant) in variants.iter().enumerate() {
        println!(
            "{}: solved {}/{} runs ({:.1}%), largest std/mean on a task {:.1}%",
            variant.label,
            solved[v],
            runs[v],
            100.0 * solved[v] as f64 / runs[v] as f64,
            100.0 * worst_spread[v]
        );
    }
    if variants.len() >= 2 {
        println!("{} has the lower mean cumulative RM on {wins} of {} tasks", variants[1].label, tasks.len());
    }
    Ok(json!({
        "tasks": report,
        "solved": solved,
        "runs": runs,
        "second_wins": wins,
        "refined": refine,
        "line_seed": line_seed,
    }))
}
