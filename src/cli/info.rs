//! `rmplan info`: what rmplan made of a URDF.

use clap::Args;
use rmplan::{JointKind, Result};
use serde_json::json;

use super::args::{PayloadArgs, RobotArgs};

#[derive(Args, Debug)]
pub struct InfoArgs {
    #[command(flatten)]
    pub robot: RobotArgs,
    #[command(flatten)]
    pub payload: PayloadArgs,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

fn kind_name(kind: JointKind) -> &'static str {
    match kind {
        JointKind::Revolute => "revolute",
        JointKind::Continuous => "continuous",
        JointKind::Prismatic => "prismatic",
    }
}

pub fn run(args: &InfoArgs) -> Result<()> {
    let model = args.robot.load_with(&args.payload)?;
    // JSON has no infinity: continuous joints print null limits.
    let finite = |v: f64| if v.is_finite() { json!(v) } else { json!(null) };
    if args.json {
        let joints: Vec<_> = model
            .joints()
            .iter()
            .zip(model.bodies())
            .map(|(j, b)| {
                json!({"name": j.name, "type": kind_name(j.kind), "lower": finite(j.lower), "upper": finite(j.upper),
                       "max_velocity": j.max_velocity, "max_effort": j.max_effort, "moved_body_mass_kg": b.mass})
            })
            .collect();
        let out = json!({"robot": model.name(), "base": model.base_link(), "tip": model.tip_link(),
                         "dof": model.dof(), "moving_mass_kg": model.moving_mass(), "joints": joints});
        println!("{out}");
    } else {
        println!(
            "robot '{}': chain {} -> {}, {} joints, moving mass {:.4} kg",
            model.name(),
            model.base_link(),
            model.tip_link(),
            model.dof(),
            model.moving_mass()
        );
        for (j, b) in model.joints().iter().zip(model.bodies()) {
            println!(
                "  {:<24} {:<10} [{:>9.4}, {:>9.4}]  vmax {:.3}  body {:.4} kg",
                j.name,
                kind_name(j.kind),
                j.lower,
                j.upper,
                j.max_velocity,
                b.mass
            );
        }
    }
    Ok(())
}
