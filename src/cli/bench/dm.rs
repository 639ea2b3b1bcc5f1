//! `rmplan bench --tasks dm`: the diffusion planners on the paper task (the paper's Table I for DM and DM-RM),
//! beside rrtstar-rm: cumulative RM, RM over the last five waypoints, goal error, smoothness, collision-free
//! rate of the batch and the time of one guided batch.

use std::path::Path;

use rmplan::output::Outputs;
use rmplan::planning::planner::diffusion::DiffusionReport;
use rmplan::planning::{plan, Plan, Planner};
use rmplan::Result;
use serde_json::json;

use super::common::{stage_json, stats, SceneTask};
use super::experiment::{Experiment, Runs};

const PLANNERS: [Planner; 3] = [Planner::Dm, Planner::DmRm, Planner::RrtStarRm];

/// Plan `task` with dm, dm-rm and rrtstar-rm for seeds 1..=`seeds`; any failed plan ends the benchmark.
pub fn run(task: &SceneTask, seeds: u64, json: Option<&Path>, mut outputs: Outputs) -> Result<()> {
    println!("paper task, seeds 1..={seeds} per planner (RM along x, kg; 48 waypoints)");
    println!(
        "| planner | cumulative RM mean ± std (min, max) | RM per waypoint mean | RM last 5 waypoints mean | RM other \
         waypoints mean | goal error max (before correction, mean) | summed squared jerk mean (max) | collision-free \
         samples | batch / planning time mean (max) | duration mean (s) | time-optimal duration mean (s) |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    let mut report = serde_json::Map::new();
    let runs = Experiment::new(&PLANNERS, seeds)
        .after_each_variant(|runs: &Runs<Planner, Plan>| report_planner(runs, &mut report))
        .run(|&planner, seed| plan(&task.spec(planner, seed)).map(Ok))?;
    let means: Vec<f64> =
        runs.iter().map(|r| stats(&r.results().map(|p| p.cumulative_rm).collect::<Vec<_>>()).mean).collect();
    println!(
        "dm-rm: {:.1}% below dm; {:.3}× rrtstar-rm's mean cumulative RM",
        100.0 * (1.0 - means[1] / means[0]),
        means[1] / means[2]
    );
    if let Some(path) = json {
        stage_json(&mut outputs, path, &serde_json::Value::Object(report))?;
    }
    outputs.commit()
}

/// Print one planner's row and add its figures to the JSON report.
fn report_planner(runs: &Runs<Planner, Plan>, report: &mut serde_json::Map<String, serde_json::Value>) {
    let planner = runs.variant;
    let plans: Vec<&Plan> = runs.results().collect();
    let pick = |f: &dyn Fn(&Plan) -> f64| plans.iter().map(|p| f(p)).collect::<Vec<f64>>();
    let cumulative = pick(&|p| p.cumulative_rm);
    let last5 = pick(&|p| p.last_five_mean_rm);
    let others = pick(&|p| {
        let k = p.rm.len().saturating_sub(5);
        p.rm[..k].iter().sum::<f64>() / k.max(1) as f64
    });
    let waypoint = pick(&|p| p.mean_rm);
    let goal = pick(&|p| p.goal_error_m);
    // The diffusion measures exist for the diffusion planners' plans only.
    let diffusion: Vec<&DiffusionReport> = plans.iter().filter_map(|p| p.diffusion.as_ref()).collect();
    let before: Vec<f64> = diffusion.iter().map(|d| d.goal_error_before_correction_m).collect();
    let jerk = pick(&|p| p.summed_squared_jerk);
    let time = pick(&|p| p.diffusion.as_ref().map_or(p.planning_time_s, |d| d.batch_time_s));
    let sample_rm: Vec<f64> = diffusion.iter().map(|d| d.sample_cumulative_rm).collect();
    let free = pick(&|p| p.diffusion.as_ref().map_or(1.0, |d| 1.0 - d.rejected_collision as f64 / d.batch as f64));
    let duration = pick(&|p| p.duration_s);
    let optimal = pick(&|p| p.time_optimal_duration_s());
    let (c, j, t) = (stats(&cumulative), stats(&jerk), stats(&time));
    let max_goal = goal.iter().copied().fold(0.0, f64::max);
    println!(
        "| {} | {:.2} ± {:.2} ({:.2}, {:.2}) | {:.3} | {:.3} | {:.3} | {:.2} mm ({}) | {:.1} ({:.1}) | {:.1}% | {:.3} s ({:.3}) | {:.2} | {:.2} |",
        planner.name(),
        c.mean,
        c.std,
        c.min,
        c.max,
        stats(&waypoint).mean,
        stats(&last5).mean,
        stats(&others).mean,
        max_goal * 1000.0,
        if before.is_empty() { "—".to_string() } else { format!("{:.1} mm", stats(&before).mean * 1000.0) },
        j.mean,
        j.max,
        100.0 * stats(&free).mean,
        t.mean,
        t.max,
        stats(&duration).mean,
        stats(&optimal).mean
    );
    if !sample_rm.is_empty() {
        println!(
            "  {}: the chosen samples' own cumulative RM (48 waypoints, before smoothing and timing): {:.2} ± {:.2}",
            planner.name(),
            stats(&sample_rm).mean,
            stats(&sample_rm).std
        );
    }
    let mut entry = json!({"cumulative_rm": cumulative, "last_five_mean_rm": last5, "goal_error_m": goal,
                           "summed_squared_jerk": jerk, "time_s": time, "collision_free_fraction": free,
                           "duration_s": duration, "time_optimal_duration_s": optimal});
    if !diffusion.is_empty() {
        entry["goal_error_before_correction_m"] = json!(before);
        entry["sample_cumulative_rm"] = json!(sample_rm);
    }
    report.insert(planner.name().into(), entry);
}
