//! `rmplan dataset`: the diffusion planner's training data (see `rmplan::diffusion::dataset`).

use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use rmplan::collision::ObstacleFilter;
use rmplan::diffusion::dataset::{self, DatasetSpec};
use rmplan::output::{sibling, Outputs};
use rmplan::{Error, Result};

use super::args::RobotArgs;

#[derive(Args, Debug)]
pub struct DatasetArgs {
    #[command(flatten)]
    pub robot: RobotArgs,
    /// Number of trajectories.
    #[arg(long)]
    pub count: usize,
    /// Waypoints per trajectory (a multiple of 4, at least 8: the U-Net halves it twice).
    #[arg(long, default_value_t = dataset::DEFAULT_HORIZON)]
    pub horizon: usize,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Scene whose obstacles reject a trajectory (default: NAME_paper_scene.json beside the URDF when it exists;
    /// `none` for no obstacles).
    #[arg(long, value_name = "FILE")]
    pub scene: Option<PathBuf>,
    /// Comma-separated names of the scene objects to check, or `all` [default: table].
    #[arg(long, value_name = "NAMES")]
    pub obstacles: Option<String>,
    /// Robot collision shapes (as for `rmplan plan`).
    #[arg(long, value_name = "FILE")]
    pub collision: Option<PathBuf>,
    /// Output file (.safetensors).
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
}

/// `NAME_paper_scene.json` beside `NAME.urdf`.
fn default_scene(urdf: &Path) -> Option<PathBuf> {
    let path = sibling(urdf, "_paper_scene.json");
    path.is_file().then_some(path)
}

pub fn run(args: &DatasetArgs) -> Result<()> {
    let mut outputs = Outputs::new();
    outputs.declare(&args.out, "safetensors")?;
    let scene = match &args.scene {
        Some(p) if p.as_os_str() == "none" => None,
        Some(p) => Some(p.clone()),
        None => default_scene(&args.robot.robot),
    };
    // Names chosen among no scene's objects would be ignored (issue 19 class 4).
    if let (Some(names), None) = (&args.obstacles, &scene) {
        return Err(Error::Invalid(format!(
            "--obstacles {names} chooses among a scene's objects, but there is no scene (--scene none, or no \
             NAME_paper_scene.json beside the URDF)"
        )));
    }
    let obstacles = args.obstacles.as_deref().unwrap_or("table");
    let filter = if obstacles == "all" {
        ObstacleFilter::All
    } else {
        ObstacleFilter::Named(obstacles.split(',').map(|s| s.trim().to_string()).collect())
    };
    let spec = DatasetSpec {
        urdf: args.robot.robot.clone(),
        base: args.robot.base.clone(),
        tip: args.robot.tip.clone(),
        count: args.count,
        horizon: args.horizon,
        seed: args.seed,
        scene,
        filter,
        collision: args.collision.clone(),
    };
    spec.validate()?;
    let bar = ProgressBar::new(args.count as u64);
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} trajectories, {per_sec}, eta {eta}")
            .expect("valid template"),
    );
    let t0 = Instant::now();
    let result = dataset::generate(&spec, &|| bar.inc(1));
    bar.finish_and_clear();
    let (data, stats) = result?;
    outputs.stage(&args.out, &data.to_bytes()?)?;
    outputs.commit()?;
    println!(
        "{} trajectories of {} waypoints ({} joints) in {:.1} s, seed {}: {} attempts ({} IK failures, {} branch \
         jumps, {} collisions) -> {}",
        data.count(),
        data.info.horizon,
        data.info.dof(),
        t0.elapsed().as_secs_f64(),
        args.seed,
        stats.attempts,
        stats.rejected_ik,
        stats.rejected_jump,
        stats.rejected_collision,
        args.out.display()
    );
    Ok(())
}
