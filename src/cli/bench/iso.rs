//! `rmplan bench iso`: what RM minimisation buys under power-and-force limiting. Every planner plans the paper task
//! with a payload; each plan's path is then timed to the ISO/TS 15066 permissible contact speed of every body
//! region (contact along the direction of motion), and the table gives the durations: where a region's limit
//! binds, a lower-RM path may run faster; where it does not, the joint limits set the time and RM buys nothing.

use std::path::PathBuf;

use crate::cli::args::{parse_numbers, Numbers};
use crate::cli::plot::{plot_linear, Curve};
use clap::Args;
use indicatif::ProgressBar;
use nalgebra::Vector3;
use rmplan::iso15066::BODY_REGIONS;
use rmplan::output::Outputs;
use rmplan::planning::post::speed_limit::{ContactDirection, SpeedLimit};
use rmplan::planning::{plan, plan_in, speed_limited, Context, ObjectiveKind, Planner};
use rmplan::{Error, Payload, Result};
use serde_json::json;

use super::common::{machine, progress_bar, stage_json, stats, SceneTask};
use super::experiment::{Experiment, Outcome, Runs};

#[derive(Args, Debug)]
pub struct IsoBenchArgs {
    /// URDF of the robot.
    #[arg(long, value_name = "URDF", default_value = "robots/ur5.urdf")]
    pub robot: PathBuf,
    /// Scene JSON.
    #[arg(long, value_name = "FILE", default_value = "robots/ur5_paper_scene.json")]
    pub scene: PathBuf,
    /// Plans (seeds 1..=N) per planner and payload.
    #[arg(long, value_name = "N", default_value_t = 10)]
    pub runs: u64,
    /// Payload masses (kg, point masses at the tip link's origin), comma-separated.
    #[arg(long, value_name = "KG,...", default_value = "1,3", value_parser = parse_numbers)]
    pub payloads: Numbers,
    /// Directory for iso.md, iso.json and speed.png (created if missing).
    #[arg(long, value_name = "DIR", default_value = "docs/iso")]
    pub out: PathBuf,
}

const PLANNERS: [Planner; 6] =
    [Planner::RrtStar, Planner::RrtStarRm, Planner::Dm, Planner::DmRm, Planner::ClikRm, Planner::Hybrid];
/// A region's limit binds when it lengthens the mean duration by more than this.
const BINDS: f64 = 0.01;
/// The region whose permissible speed the figure draws.
const FIGURE_REGION: &str = "hands and fingers";

/// One plan's path timed to every body region's permissible speed.
struct Timing {
    /// Per region, in `BODY_REGIONS`' order.
    durations_s: Vec<f64>,
    /// The same timing under the joint limits only.
    unlimited_s: f64,
    /// How long each region's timing took to compute.
    compute_s: Vec<f64>,
    /// Per region, the share of the duration at which its permissible speed binds.
    binding_share: Vec<f64>,
}

/// rrtstar-rm with the cycle-time objective, planned for each region in turn (its cost depends on the region),
/// without and with `--refine`: the ISO-limited durations of the successful runs, per region, and the failures.
struct CycleTime {
    durations_s: Vec<Vec<f64>>,
    refined_s: Vec<Vec<f64>>,
    failures: usize,
}

/// The figure's curves: time, permissible speed and tip speed of the first rrtstar-rm plan timed.
struct SpeedFigure {
    times: Vec<f64>,
    v_max: Vec<f64>,
    tip_speed: Vec<f64>,
}

pub fn run(args: &IsoBenchArgs) -> Result<()> {
    if !(1..=1000).contains(&args.runs) {
        return Err(Error::Invalid(format!("--runs must be between 1 and 1000, got {}", args.runs)));
    }
    let payloads =
        args.payloads.0.iter().map(|&m| Payload::point_mass(m, Vector3::zeros())).collect::<Result<Vec<_>>>()?;
    let mut outputs = Outputs::new();
    outputs.declare_directory(&args.out)?;
    for (file, ext) in [("iso.md", "md"), ("iso.json", "json"), ("speed.png", "png")] {
        outputs.declare(&args.out.join(file), ext)?;
    }
    let plans_per_payload = (PLANNERS.len() + 2 * BODY_REGIONS.len()) as u64 * args.runs;
    let bar = progress_bar(payloads.len() as u64 * plans_per_payload, 40);
    let t0 = std::time::Instant::now();
    let mut markdown = header(args);
    let mut report = Vec::new();
    let mut figure = None;
    let mut compute_s = Vec::new();
    for payload in &payloads {
        let runs = time_plans(args, payload, &bar, &mut figure)?;
        compute_s.extend(runs.iter().flat_map(|r| r.results().flat_map(|t| t.compute_s.iter().copied())));
        let cycle = plan_cycle_time(args, payload, &bar)?;
        let (section, payload_report) = payload_section(payload, &runs, &cycle);
        markdown += &section;
        report.push(payload_report);
    }
    bar.finish_and_clear();
    markdown += &footer(&compute_s, t0.elapsed().as_secs_f64());
    print!("{markdown}");
    outputs.stage(&args.out.join("iso.md"), markdown.as_bytes())?;
    stage_json(&mut outputs, &args.out.join("iso.json"), &json!({"payloads": report}))?;
    let figure = figure.ok_or_else(|| Error::Invalid("no rrtstar-rm plan succeeded: nothing to draw".into()))?;
    draw_speed(args, &payloads[0], &figure, &mut outputs)?;
    outputs.commit()?;
    println!("wrote {} (iso.md, iso.json, speed.png)", args.out.display());
    Ok(())
}

fn header(args: &IsoBenchArgs) -> String {
    format!(
        "rmplan bench iso --runs {} --payloads {} (paper task, RM along base x in the plans; contact along the \
         direction of motion; ISO/TS 15066 Annex A transient contact)\n",
        args.runs,
        args.payloads.0.iter().map(|m| m.to_string()).collect::<Vec<_>>().join(",")
    )
}

/// Every planner's plans with `payload`, each timed to every region; the first rrtstar-rm plan fills `figure`.
fn time_plans(
    args: &IsoBenchArgs,
    payload: &Payload,
    bar: &ProgressBar,
    figure: &mut Option<SpeedFigure>,
) -> Result<Vec<Runs<'static, Planner, Timing>>> {
    let task = SceneTask { payload: Some(*payload), ..SceneTask::paper(&args.robot, &args.scene) };
    Experiment::new(&PLANNERS, args.runs)
        .before_each_variant(|planner: &Planner| bar.set_message(format!("{} kg: {}", payload.mass, planner.name())))
        .run(|&planner, seed| {
            bar.inc(1);
            time_plan(&task, planner, seed, figure)
        })
}

/// One plan, timed to every region. A failed plan is counted; a failed timing ends the benchmark.
fn time_plan(
    task: &SceneTask,
    planner: Planner,
    seed: u64,
    figure: &mut Option<SpeedFigure>,
) -> Result<Outcome<Timing>> {
    let mut spec = task.spec(planner, seed);
    // The same planners as Table I (`bench paper`): the source paper's RRT*-RM, without the line seed.
    if planner == Planner::RrtStarRm {
        spec.options.line_seed = false;
    }
    let ctx = Context::load(&spec.context_spec()?)?;
    let planned = match plan_in(&ctx, &spec) {
        Ok(planned) => planned,
        Err(e) => return Ok(Err(e.to_string())),
    };
    let mut timing =
        Timing { durations_s: Vec::new(), unlimited_s: f64::NAN, compute_s: Vec::new(), binding_share: Vec::new() };
    for (r, region) in BODY_REGIONS.iter().enumerate() {
        let limit = SpeedLimit { region: *region, contact: ContactDirection::Motion };
        let (trajectory, profile) = speed_limited(&ctx, &planned, &limit)?;
        timing.durations_s.push(profile.duration_s);
        timing.compute_s.push(profile.time_s);
        timing.binding_share.push(profile.binding_share);
        if r == 0 {
            timing.unlimited_s = profile.duration_without_limit_s;
        }
        if figure.is_none() && planner == Planner::RrtStarRm && region.name == FIGURE_REGION {
            *figure = Some(SpeedFigure {
                times: trajectory.times.clone(),
                v_max: profile.v_max.clone(),
                tip_speed: profile.tip_speed.clone(),
            });
        }
    }
    Ok(Ok(timing))
}

/// rrtstar-rm `--objective cycle-time --region R`, without and with `--refine`, for every region R and seeds
/// 1..=runs.
fn plan_cycle_time(args: &IsoBenchArgs, payload: &Payload, bar: &ProgressBar) -> Result<CycleTime> {
    let task = SceneTask { payload: Some(*payload), ..SceneTask::paper(&args.robot, &args.scene) };
    let regions = BODY_REGIONS.len();
    let mut cycle =
        CycleTime { durations_s: vec![Vec::new(); regions], refined_s: vec![Vec::new(); regions], failures: 0 };
    for (r, region) in BODY_REGIONS.iter().enumerate() {
        bar.set_message(format!("{} kg: cycle-time, {}", payload.mass, region.name));
        for refine in [false, true] {
            for seed in 1..=args.runs {
                let mut spec = task.spec(Planner::RrtStarRm, seed);
                spec.options.objective = ObjectiveKind::CycleTime;
                spec.options.region = Some(region.name.to_string());
                spec.options.refine = refine;
                match plan(&spec) {
                    Ok(p) if refine => cycle.refined_s[r].push(p.duration_s),
                    Ok(p) => cycle.durations_s[r].push(p.duration_s),
                    Err(_) => cycle.failures += 1,
                }
                bar.inc(1);
            }
        }
    }
    Ok(cycle)
}

/// The Markdown table of one payload and its JSON report.
fn payload_section(
    payload: &Payload,
    runs: &[Runs<Planner, Timing>],
    cycle: &CycleTime,
) -> (String, serde_json::Value) {
    let mean = |v: &[f64]| if v.is_empty() { f64::NAN } else { stats(v).mean };
    // durations[planner][region] over the successful runs.
    let durations: Vec<Vec<Vec<f64>>> = runs
        .iter()
        .map(|r| (0..BODY_REGIONS.len()).map(|k| r.results().map(|t| t.durations_s[k]).collect()).collect())
        .collect();
    let free: Vec<f64> = runs.iter().map(|r| mean(&r.results().map(|t| t.unlimited_s).collect::<Vec<_>>())).collect();
    let failures: Vec<usize> = runs.iter().map(|r| r.failures().count()).collect();
    let mut markdown = format!(
        "\n### payload {} kg\n\n| region | {} | cycle-time | cycle-time + refine | binds for | rrtstar's time at the \
         limit | rrtstar-rm vs rrtstar | hybrid vs rrtstar | cycle-time vs rrtstar | cycle-time vs rrtstar-rm | \
         cycle-time + refine vs rrtstar | cycle-time + refine vs rrtstar-rm |\n|---|{}---|---|---|---|---|---|---|---|---|---|\n",
        payload.mass,
        PLANNERS.map(|p| p.name()).join(" | "),
        "---|".repeat(PLANNERS.len())
    );
    markdown += &table_row("joint limits only", &free, [None, None], "—".into(), f64::NAN);
    let mut regions_report = Vec::new();
    for (r, region) in BODY_REGIONS.iter().enumerate() {
        let values: Vec<f64> = (0..PLANNERS.len()).map(|p| mean(&durations[p][r])).collect();
        let binding: Vec<&str> =
            (0..PLANNERS.len()).filter(|&p| values[p] > free[p] * (1.0 + BINDS)).map(|p| PLANNERS[p].name()).collect();
        let binds = if binding.is_empty() { "none".to_string() } else { binding.join(", ") };
        let note = if region.contact_discouraged { " (avoid contact)" } else { "" };
        let cycle_means = [&cycle.durations_s[r], &cycle.refined_s[r]].map(|d| (!d.is_empty()).then(|| mean(d)));
        let binding = mean(&runs[0].results().map(|t| t.binding_share[r]).collect::<Vec<_>>());
        markdown += &table_row(&format!("{}{note}", region.name), &values, cycle_means, binds, binding);
        regions_report.push(json!({"region": region.name, "mean_duration_s": values,
                                   "durations_s": (0..PLANNERS.len()).map(|p| durations[p][r].clone()).collect::<Vec<_>>(),
                                   "cycle_time_durations_s": cycle.durations_s[r],
                                   "cycle_time_refined_durations_s": cycle.refined_s[r],
                                   "rrtstar_binding_share": binding}));
    }
    if cycle.failures > 0 {
        markdown += &format!("\nfailed cycle-time plans: {}\n", cycle.failures);
    }
    if failures.iter().any(|f| *f > 0) {
        markdown += &format!(
            "\nfailed plans: {}\n",
            PLANNERS.iter().zip(&failures).map(|(p, f)| format!("{} {f}", p.name())).collect::<Vec<_>>().join(", ")
        );
    }
    let report = json!({"payload_kg": payload.mass, "planners": PLANNERS.map(|p| p.name()),
                        "joint_limits_only_s": free, "regions": regions_report, "failures": failures});
    (markdown, report)
}

/// One row: the mean durations per planner and of the cycle-time objective (without and with `--refine`), the
/// share of rrtstar's duration at the region's limit, and the changes against rrtstar (and rrtstar-rm).
fn table_row(label: &str, values: &[f64], cycle: [Option<f64>; 2], binds: String, binding: f64) -> String {
    let cells: Vec<String> = values.iter().map(|v| format!("{v:.2} s")).collect();
    let change = |a: f64, b: f64| format!("{:+.1}%", 100.0 * (a / b - 1.0));
    let columns = cycle.map(|c| match c {
        Some(c) => (format!("{c:.2} s"), format!("{} | {}", change(c, values[0]), change(c, values[1]))),
        None => ("—".into(), "— | —".into()),
    });
    let binding = if binding.is_finite() { format!("{:.0}%", 100.0 * binding) } else { "—".into() };
    format!(
        "| {label} | {} | {} | {} | {binds} | {binding} | {} | {} | {} | {} |\n",
        cells.join(" | "),
        columns[0].0,
        columns[1].0,
        change(values[1], values[0]),
        change(values[5], values[0]),
        columns[0].1,
        columns[1].1
    )
}

fn footer(compute_s: &[f64], elapsed_s: f64) -> String {
    let timing = stats(compute_s);
    format!(
        "\nOne speed-limited timing of 48 waypoints (passes and the 1 ms verification): {:.2} ms mean, {:.2} ms max \
         over {} timings.\n\nDurations: the mean over the runs of each plan's path timed to the region's permissible \
         speed (or, \"joint limits only\", by the same timing without it). \"binds for\": the planners whose \
         duration the region's limit lengthens by more than {:.0}%. {:.0} s in all; {}.\n",
        timing.mean * 1e3,
        timing.max * 1e3,
        compute_s.len(),
        100.0 * BINDS,
        elapsed_s,
        machine()
    )
}

fn draw_speed(args: &IsoBenchArgs, payload: &Payload, figure: &SpeedFigure, outputs: &mut Outputs) -> Result<()> {
    let limit_points: Vec<(f64, f64)> = figure.times.iter().copied().zip(figure.v_max.iter().copied()).collect();
    let speed_points: Vec<(f64, f64)> = figure.times.iter().copied().zip(figure.tip_speed.iter().copied()).collect();
    let curves = [
        Curve { label: "permissible speed v_max (hands and fingers)", points: &limit_points },
        Curve { label: "tip speed along the motion", points: &speed_points },
    ];
    let title = format!("rrtstar-rm, paper task, {} kg payload, seed 1", payload.mass);
    outputs
        .stage_with(&args.out.join("speed.png"), |tmp| plot_linear(tmp, &title, ("time [s]", "speed [m/s]"), &curves))
}
