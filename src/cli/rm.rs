//! `rmplan rm`: RM at one configuration (optionally with its gradient and the worst-case direction) or along a
//! trajectory file.

use std::path::PathBuf;

use clap::Args;
use nalgebra::Vector3;
use rmplan::trajectory::JointTrajectory;
use rmplan::{
    kinematics, reflected_mass, reflected_mass_gradient, unit_direction, worst_case, BodyPoint, Error, Result,
    RmOptions, RobotModel, Workspace, DEFAULT_RM_CAP_KG,
};
use serde_json::json;

use super::args::{parse_numbers, parse_vector3, Numbers, PayloadArgs, RobotArgs};

#[derive(Args, Debug)]
pub struct RmArgs {
    #[command(flatten)]
    pub robot: RobotArgs,
    #[command(flatten)]
    pub payload: PayloadArgs,
    /// Collision direction X,Y,Z in base axes (normalised).
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true, value_parser = parse_vector3)]
    pub direction: [f64; 3],
    /// Joint values Q1,...,Qn of the movable joints, base to tip (rad, m).
    #[arg(long, value_name = "Q1,...,Qn", allow_hyphen_values = true, value_parser = parse_numbers,
          conflicts_with = "trajectory", required_unless_present = "trajectory")]
    pub q: Option<Numbers>,
    /// Trajectory JSON file {"joint_names": [...], "positions": [[...], ...]}.
    #[arg(long, value_name = "FILE")]
    pub trajectory: Option<PathBuf>,
    /// Also print the gradient dm/dq (with --trajectory: at every waypoint).
    #[arg(long)]
    pub grad: bool,
    /// Also print the worst-case direction and its RM (with --trajectory: at every waypoint).
    #[arg(long)]
    pub worst_case: bool,
    /// Evaluate at a point on this chain link instead of the tip origin.
    #[arg(long, value_name = "LINK")]
    pub link: Option<String>,
    /// The point in --link's frame (default: its origin).
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true, value_parser = parse_vector3, requires = "link")]
    pub point: Option<[f64; 3]>,
    /// RM cap (kg) at singular configurations.
    #[arg(long, value_name = "KG", default_value_t = DEFAULT_RM_CAP_KG, allow_hyphen_values = true)]
    pub cap: f64,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

fn evaluation_point(model: &RobotModel, args: &RmArgs) -> Result<BodyPoint> {
    match &args.link {
        Some(link) => model.link_point(link, Vector3::from(args.point.unwrap_or([0.0; 3]))),
        None => Ok(model.tip_point()),
    }
}

pub fn run(args: &RmArgs) -> Result<()> {
    let model = args.robot.load_with(&args.payload)?;
    let u = unit_direction(args.direction)?;
    let options = RmOptions::with_cap(args.cap)?;
    let point = evaluation_point(&model, args)?;
    let mut ws = Workspace::new(&model);
    match (&args.q, &args.trajectory) {
        (Some(Numbers(q)), _) => single(&model, &mut ws, q, &u, &point, &options, args),
        (None, Some(path)) => along_trajectory(&model, &mut ws, path, &u, &point, &options, args),
        (None, None) => Err(Error::Invalid("give --q or --trajectory".into())),
    }
}

fn fmt_vec(v: &[f64]) -> String {
    v.iter().map(|x| format!("{x:.6}")).collect::<Vec<_>>().join(", ")
}

fn single(
    model: &RobotModel,
    ws: &mut Workspace,
    q: &[f64],
    u: &Vector3<f64>,
    point: &BodyPoint,
    options: &RmOptions,
    args: &RmArgs,
) -> Result<()> {
    let mut grad = vec![0.0; model.dof()];
    let rm = reflected_mass_gradient(model, ws, q, u, point, options, &mut grad)?;
    let tip = kinematics::tip_pose(model, ws).1;
    let point_position = kinematics::point_position(ws, point);
    let worst = if args.worst_case { Some(worst_case(model, ws, q, point, options)?) } else { None };
    if args.json {
        let mut out = json!({
            "rm": rm.value,
            "saturated": rm.saturated,
            "direction": [u.x, u.y, u.z],
            "tip_position": [tip.x, tip.y, tip.z],
            "point_position": [point_position.x, point_position.y, point_position.z],
            "joint_names": model.joint_names(),
        });
        if args.grad {
            out["grad"] = json!(grad);
        }
        if let Some(w) = worst {
            out["worst_case"] = json!({"rm": w.rm.value, "saturated": w.rm.saturated,
                                       "direction": [w.direction.x, w.direction.y, w.direction.z]});
        }
        println!("{out}");
    } else {
        let flag = if rm.saturated { " (saturated: near-singular configuration)" } else { "" };
        println!("reflected mass along [{}]: {:.6} kg{flag}", fmt_vec(u.as_slice()), rm.value);
        println!("tip position: [{}] m", fmt_vec(tip.as_slice()));
        if args.link.is_some() {
            println!("point position: [{}] m", fmt_vec(point_position.as_slice()));
        }
        if args.grad {
            println!("gradient dm/dq: [{}]", fmt_vec(&grad));
        }
        if let Some(w) = worst {
            println!("worst-case direction [{}]: {:.6} kg", fmt_vec(w.direction.as_slice()), w.rm.value);
        }
    }
    Ok(())
}

fn along_trajectory(
    model: &RobotModel,
    ws: &mut Workspace,
    path: &std::path::Path,
    u: &Vector3<f64>,
    point: &BodyPoint,
    options: &RmOptions,
    args: &RmArgs,
) -> Result<()> {
    let trajectory = JointTrajectory::read(path)?;
    trajectory.check_joints(&model.joint_names())?;
    let mut values = Vec::with_capacity(trajectory.positions.len());
    let mut grads = Vec::new();
    let mut worst = Vec::new();
    let mut saturated = 0;
    let mut grad = vec![0.0; model.dof()];
    for q in &trajectory.positions {
        let rm = if args.grad {
            let rm = reflected_mass_gradient(model, ws, q, u, point, options, &mut grad)?;
            grads.push(grad.clone());
            rm
        } else {
            reflected_mass(model, ws, q, u, point, options)?
        };
        if args.worst_case {
            worst.push(worst_case(model, ws, q, point, options)?);
        }
        saturated += rm.saturated as usize;
        values.push(rm.value);
    }
    let cumulative: f64 = values.iter().sum();
    let mean = cumulative / values.len() as f64;
    let max = values.iter().cloned().fold(f64::MIN, f64::max);
    if args.json {
        let mut out = json!({"rm": values, "cumulative_rm": cumulative, "mean_rm": mean, "max_rm": max,
                             "saturated_waypoints": saturated});
        if args.grad {
            out["grad"] = json!(grads);
        }
        if args.worst_case {
            out["worst_case"] = worst
                .iter()
                .map(|w| {
                    json!({"rm": w.rm.value, "saturated": w.rm.saturated,
                                "direction": [w.direction.x, w.direction.y, w.direction.z]})
                })
                .collect();
        }
        println!("{out}");
    } else {
        println!("waypoints: {}", values.len());
        println!("cumulative RM: {cumulative:.6} kg");
        println!("mean RM: {mean:.6} kg");
        println!("max RM: {max:.6} kg");
        if saturated > 0 {
            println!("saturated waypoints (near-singular): {saturated}");
        }
        for (i, rm) in values.iter().enumerate() {
            if !args.grad && !args.worst_case {
                break;
            }
            let mut line = format!("waypoint {i}: RM {rm:.6} kg");
            if let Some(g) = grads.get(i) {
                line += &format!(", gradient dm/dq [{}]", fmt_vec(g));
            }
            if let Some(w) = worst.get(i) {
                line += &format!(", worst case {:.6} kg along [{}]", w.rm.value, fmt_vec(w.direction.as_slice()));
            }
            println!("{line}");
        }
    }
    Ok(())
}
