//! `rmplan bench iso`: what RM minimisation buys under power-and-force limiting. Every planner plans the paper task
//! with a payload; each plan's path is then timed to the ISO/TS 15066 permissible contact speed of every body
//! region (contact along the direction of motion), and the table gives the durations: where a region's limit
//! binds, a lower-RM path may run faster; where it does not, the joint limits set the time and RM buys nothing.

use std::path::PathBuf;

use super::plot::{plot_linear, Curve};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use nalgebra::Vector3;
use rmplan::iso15066::BODY_REGIONS;
use rmplan::output::Outputs;
use rmplan::planning::options::PayloadOptions;
use rmplan::planning::post::speed_limit::{ContactDirection, SpeedLimit};
use rmplan::planning::task::{PAPER_DIRECTION, PAPER_GOAL, PAPER_START};
use rmplan::planning::{plan_in, speed_limited, Context, PlanSpec, Planner, Start};
use rmplan::{Error, Payload, Result};
use serde_json::json;

use super::args::{parse_numbers, Numbers};
use super::bench::stats;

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

pub fn run(args: &IsoBenchArgs) -> Result<()> {
    if !(1..=1000).contains(&args.runs) {
        return Err(Error::Invalid(format!("--runs must be between 1 and 1000, got {}", args.runs)));
    }
    let payloads =
        args.payloads.0.iter().map(|&m| Payload::point_mass(m, Vector3::zeros())).collect::<Result<Vec<_>>>()?;
    std::fs::create_dir_all(&args.out)
        .map_err(|e| Error::Io { path: args.out.clone(), reason: format!("cannot create the directory: {e}") })?;
    let mut outputs = Outputs::new();
    for (file, ext) in [("iso.md", "md"), ("iso.json", "json"), ("speed.png", "png")] {
        outputs.declare(&args.out.join(file), ext)?;
    }
    let bar = ProgressBar::new(payloads.len() as u64 * PLANNERS.len() as u64 * args.runs).with_style(
        ProgressStyle::with_template("{msg:24} [{bar:40}] {pos}/{len} plans, {elapsed} (eta {eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let t0 = std::time::Instant::now();
    let mut markdown = format!(
        "rmplan bench iso --runs {} --payloads {} (paper task, RM along base x in the plans; contact along the \
         direction of motion; ISO/TS 15066 Annex A transient contact)\n",
        args.runs,
        args.payloads.0.iter().map(|m| m.to_string()).collect::<Vec<_>>().join(",")
    );
    let mut report = Vec::new();
    let mut figure: Option<(Vec<f64>, Vec<f64>, Vec<f64>)> = None;
    let mut timing_times = Vec::new();
    for payload in &payloads {
        // durations[planner][region] over the runs; unlimited[planner] likewise.
        let mut durations = vec![vec![Vec::new(); BODY_REGIONS.len()]; PLANNERS.len()];
        let mut unlimited = vec![Vec::new(); PLANNERS.len()];
        let mut failures = vec![0usize; PLANNERS.len()];
        for (p, planner) in PLANNERS.iter().enumerate() {
            bar.set_message(format!("{} kg: {}", payload.mass, planner.name()));
            for seed in 1..=args.runs {
                bar.inc(1);
                let mut spec = PlanSpec::new(
                    &args.robot,
                    Start::Configuration(PAPER_START.to_vec()),
                    Vector3::from(PAPER_GOAL),
                    Vector3::from(PAPER_DIRECTION),
                );
                spec.options.planner = Some(*planner);
                spec.options.scene = Some(args.scene.clone());
                spec.options.seed = planner.has_randomness().then_some(seed);
                spec.options.payload = PayloadOptions {
                    payload: Some(payload.mass),
                    payload_com: Some([payload.com.x, payload.com.y, payload.com.z]),
                    payload_inertia: Some(payload.inertia),
                };
                // The same planners as Table I (`bench paper`): the source paper's RRT*-RM, without the line seed.
                if *planner == Planner::RrtStarRm {
                    spec.options.line_seed = false;
                }
                let ctx = Context::load(&spec.context_spec()?)?;
                let Ok(planned) = plan_in(&ctx, &spec) else {
                    failures[p] += 1;
                    continue;
                };
                for (r, region) in BODY_REGIONS.iter().enumerate() {
                    let limit = SpeedLimit { region: *region, contact: ContactDirection::Motion };
                    let (trajectory, profile) = speed_limited(&ctx, &planned, &limit)?;
                    durations[p][r].push(profile.duration_s);
                    timing_times.push(profile.time_s);
                    if r == 0 {
                        unlimited[p].push(profile.duration_without_limit_s);
                    }
                    if figure.is_none() && *planner == Planner::RrtStarRm && region.name == "hands and fingers" {
                        figure = Some((trajectory.times.clone(), profile.v_max.clone(), profile.tip_speed.clone()));
                    }
                }
            }
        }
        let mean = |v: &[f64]| if v.is_empty() { f64::NAN } else { stats(v).mean };
        markdown += &format!(
            "\n### payload {} kg\n\n| region | {} | binds for | rrtstar-rm vs rrtstar | hybrid vs rrtstar |\n|---|{}---|---|---|\n",
            payload.mass,
            PLANNERS.map(|p| p.name()).join(" | "),
            "---|".repeat(PLANNERS.len())
        );
        let row = |label: &str, values: &[f64], binds: String| -> String {
            let cells: Vec<String> = values.iter().map(|v| format!("{v:.2} s")).collect();
            let saving = |k: usize| format!("{:+.1}%", 100.0 * (values[k] / values[0] - 1.0));
            format!("| {label} | {} | {binds} | {} | {} |\n", cells.join(" | "), saving(1), saving(5))
        };
        let free: Vec<f64> = unlimited.iter().map(|v| mean(v)).collect();
        markdown += &row("joint limits only", &free, "—".into());
        let mut regions_report = Vec::new();
        for (r, region) in BODY_REGIONS.iter().enumerate() {
            let values: Vec<f64> = (0..PLANNERS.len()).map(|p| mean(&durations[p][r])).collect();
            let binding: Vec<&str> = (0..PLANNERS.len())
                .filter(|&p| values[p] > free[p] * (1.0 + BINDS))
                .map(|p| PLANNERS[p].name())
                .collect();
            let binds = if binding.is_empty() { "none".to_string() } else { binding.join(", ") };
            let note = if region.contact_discouraged { " (avoid contact)" } else { "" };
            markdown += &row(&format!("{}{note}", region.name), &values, binds);
            regions_report.push(json!({"region": region.name, "mean_duration_s": values,
                                       "durations_s": (0..PLANNERS.len()).map(|p| durations[p][r].clone()).collect::<Vec<_>>()}));
        }
        if failures.iter().any(|f| *f > 0) {
            markdown += &format!(
                "\nfailed plans: {}\n",
                PLANNERS.iter().zip(&failures).map(|(p, f)| format!("{} {f}", p.name())).collect::<Vec<_>>().join(", ")
            );
        }
        report.push(json!({"payload_kg": payload.mass, "planners": PLANNERS.map(|p| p.name()),
                           "joint_limits_only_s": free, "regions": regions_report, "failures": failures}));
    }
    bar.finish_and_clear();
    let timing = stats(&timing_times);
    markdown += &format!(
        "\nOne speed-limited timing of 48 waypoints (passes and the 1 ms verification): {:.2} ms mean, {:.2} ms max \
         over {} timings.\n",
        timing.mean * 1e3,
        timing.max * 1e3,
        timing_times.len()
    );
    markdown += &format!(
        "\nDurations: the mean over the runs of each plan's path timed to the region's permissible speed (or, \"joint \
         limits only\", by the same timing without it). \"binds for\": the planners whose duration the region's \
         limit lengthens by more than {:.0}%. {:.0} s in all; {}.\n",
        100.0 * BINDS,
        t0.elapsed().as_secs_f64(),
        super::bench_paper::machine()
    );
    print!("{markdown}");
    outputs.stage(&args.out.join("iso.md"), markdown.as_bytes())?;
    let text = serde_json::to_string_pretty(&json!({"payloads": report})).map_err(|e| Error::Invalid(e.to_string()))?;
    outputs.stage(&args.out.join("iso.json"), (text + "\n").as_bytes())?;
    let (times, v_max, speed) =
        figure.ok_or_else(|| Error::Invalid("no rrtstar-rm plan succeeded: nothing to draw".into()))?;
    let limit_points: Vec<(f64, f64)> = times.iter().copied().zip(v_max.iter().copied()).collect();
    let speed_points: Vec<(f64, f64)> = times.iter().copied().zip(speed.iter().copied()).collect();
    let curves = [
        Curve { label: "permissible speed v_max (hands and fingers)", points: &limit_points },
        Curve { label: "tip speed along the motion", points: &speed_points },
    ];
    let title = format!("rrtstar-rm, paper task, {} kg payload, seed 1", payloads[0].mass);
    outputs.stage_with(&args.out.join("speed.png"), |tmp| {
        plot_linear(tmp, &title, ("time [s]", "speed [m/s]"), &curves)
    })?;
    outputs.commit()?;
    println!("wrote {} (iso.md, iso.json, speed.png)", args.out.display());
    Ok(())
}
