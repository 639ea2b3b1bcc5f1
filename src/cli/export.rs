//! `rmplan export`: a plan written by `rmplan plan --out` in a format robot stacks read (see `rmplan::export`).

use std::path::PathBuf;

use clap::Args;
use rmplan::export::{export, ExportFormat, ExportTrajectory};
use rmplan::output::Outputs;
use rmplan::{Error, Result};

#[derive(Args, Debug)]
pub struct ExportArgs {
    /// The plan (JSON, as `rmplan plan --out` writes it).
    #[arg(long, value_name = "PLAN.json")]
    pub trajectory: PathBuf,
    /// joint-trajectory (ROS 2 trajectory_msgs/JointTrajectory YAML), moveit (moveit_msgs/RobotTrajectory YAML),
    /// urscript (servoj at the plan's controller rate: plan with --sample-rate), csv.
    #[arg(long, value_name = "FORMAT")]
    pub format: String,
    /// Export the waypoints even where the plan has controller-rate samples (`plan --sample-rate`).
    #[arg(long)]
    pub waypoints: bool,
    /// Output file (.yaml, .script or .csv by format).
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
}

pub fn run(args: &ExportArgs) -> Result<()> {
    let format = ExportFormat::parse(&args.format)?;
    let mut outputs = Outputs::new();
    outputs.declare(&args.out, format.extension())?;
    let io = |reason: String| Error::Io { path: args.trajectory.clone(), reason };
    let text = std::fs::read_to_string(&args.trajectory).map_err(|e| io(e.to_string()))?;
    let plan: serde_json::Value = serde_json::from_str(&text).map_err(|e| io(format!("not JSON: {e}")))?;
    let trajectory = ExportTrajectory::from_plan_json(&plan, !args.waypoints).map_err(|e| io(e.to_string()))?;
    outputs.stage(&args.out, export(&trajectory, format)?.as_bytes())?;
    outputs.commit()?;
    let what = match trajectory.period_s {
        Some(period) => format!("{} samples every {period} s", trajectory.times.len()),
        None => format!("{} waypoints", trajectory.times.len()),
    };
    println!("{}: {what} -> {}", args.format, args.out.display());
    Ok(())
}
