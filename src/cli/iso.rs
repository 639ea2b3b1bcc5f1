//! `rmplan iso15066`: transient-contact speed limits per ISO/TS 15066 body region from the RM at a configuration.

use clap::Args;
use nalgebra::Vector3;
use rmplan::iso15066::speed_limits;
use rmplan::planning::post::speed_limit::{body_region, check_trajectory, ContactDirection, SpeedLimit};
use rmplan::{reflected_mass, unit_direction, worst_case, Error, Result, RmOptions, Workspace, DEFAULT_RM_CAP_KG};
use serde_json::json;

use super::args::{parse_numbers, parse_vector3, Numbers, PayloadArgs, RobotArgs};

#[derive(Args, Debug)]
pub struct IsoArgs {
    #[command(flatten)]
    pub robot: RobotArgs,
    #[command(flatten)]
    pub payload: PayloadArgs,
    /// Joint values Q1,...,Qn (rad, m).
    #[arg(long, value_name = "Q1,...,Qn", allow_hyphen_values = true, value_parser = parse_numbers,
          required_unless_present = "trajectory", conflicts_with = "trajectory")]
    pub q: Option<Numbers>,
    /// Check a timed trajectory (JSON with `positions` and `times`, e.g. `rmplan plan --out`) against the
    /// permissible speed of --region: exits with 1 at the first waypoint that exceeds it.
    #[arg(long, value_name = "FILE", requires = "region")]
    pub trajectory: Option<std::path::PathBuf>,
    /// With --trajectory: the body region (a name below, or a unique start of one: hands, chest, ...).
    #[arg(long, value_name = "REGION", requires = "trajectory")]
    pub region: Option<String>,
    /// With --trajectory: the contact direction, motion (the tip's direction of motion) or X,Y,Z [default: motion].
    #[arg(long, value_name = "motion|X,Y,Z", allow_hyphen_values = true, requires = "trajectory")]
    pub contact_direction: Option<String>,
    /// With --q: the contact direction X,Y,Z; default: the worst-case (largest-RM) direction.
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true, value_parser = parse_vector3,
          conflicts_with = "trajectory")]
    pub direction: Option<[f64; 3]>,
    /// With --q: the RM cap (kg) at singular configurations [default: 1000] (a trajectory is checked with the
    /// planner's own cap).
    #[arg(long, value_name = "KG", allow_hyphen_values = true, conflicts_with = "trajectory")]
    pub cap: Option<f64>,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: &IsoArgs) -> Result<()> {
    let model = args.robot.load_with(&args.payload)?;
    if let Some(path) = &args.trajectory {
        return check(args, &model, path);
    }
    let options = RmOptions::with_cap(args.cap.unwrap_or(DEFAULT_RM_CAP_KG))?;
    let tip = model.tip_point();
    let mut ws = Workspace::new(&model);
    let q = &args.q.as_ref().expect("clap requires --q without --trajectory").0;
    let (u, rm): (Vector3<f64>, _) = match args.direction {
        Some(d) => {
            let u = unit_direction(d)?;
            (u, reflected_mass(&model, &mut ws, q, &u, &tip, &options)?)
        }
        None => {
            let w = worst_case(&model, &mut ws, q, &tip, &options)?;
            (w.direction, w.rm)
        }
    };
    let limits = speed_limits(rm.value);
    if args.json {
        let regions: Vec<_> = limits
            .iter()
            .map(|l| {
                json!({"region": l.region.name, "effective_mass_kg": l.region.effective_mass_kg,
                       "spring_constant_n_per_mm": l.region.spring_constant_n_per_mm,
                       "max_transient_force_n": l.region.max_transient_force_n,
                       "contact_discouraged": l.region.contact_discouraged,
                       "reduced_mass_kg": l.reduced_mass_kg, "max_speed_m_s": l.max_speed_m_s})
            })
            .collect();
        let out = json!({"rm": rm.value, "saturated": rm.saturated, "direction": [u.x, u.y, u.z],
                         "worst_case_direction": args.direction.is_none(), "regions": regions,
                         "source": "ISO/TS 15066:2016 Annex A, Tables A.2 and A.3"});
        println!("{out}");
    } else {
        let which = if args.direction.is_none() { "worst-case direction" } else { "direction" };
        println!("reflected mass {:.4} kg along {which} [{:.4}, {:.4}, {:.4}]", rm.value, u.x, u.y, u.z);
        println!(
            "{:<30} {:>8} {:>8} {:>8} {:>12}",
            "body region (ISO/TS 15066)", "m_H kg", "k N/mm", "F_max N", "v_max m/s"
        );
        for l in &limits {
            let note = if l.region.contact_discouraged { "  (avoid contact)" } else { "" };
            println!(
                "{:<30} {:>8.1} {:>8.0} {:>8.0} {:>12.3}{note}",
                l.region.name,
                l.region.effective_mass_kg,
                l.region.spring_constant_n_per_mm,
                l.region.max_transient_force_n,
                l.max_speed_m_s
            );
        }
    }
    Ok(())
}

/// `--trajectory`: every waypoint against the permissible speed; exit 1 (an `Error::LimitExceeded`) at the first
/// that exceeds it.
fn check(args: &IsoArgs, model: &rmplan::RobotModel, path: &std::path::Path) -> Result<()> {
    let io = |reason: String| Error::Io { path: path.to_path_buf(), reason };
    let text = std::fs::read_to_string(path).map_err(|e| io(e.to_string()))?;
    let value: serde_json::Value = serde_json::from_str(&text).map_err(|e| io(format!("not JSON: {e}")))?;
    let numbers = |v: &serde_json::Value| -> Option<Vec<f64>> { v.as_array()?.iter().map(|x| x.as_f64()).collect() };
    let positions: Vec<Vec<f64>> = value["positions"]
        .as_array()
        .and_then(|rows| rows.iter().map(numbers).collect())
        .ok_or_else(|| io("no 'positions' array of number arrays".into()))?;
    let times = numbers(&value["times"]).ok_or_else(|| io("no 'times' array of numbers".into()))?;
    if let Some(names) = value["joint_names"].as_array() {
        let names: Vec<&str> = names.iter().filter_map(|n| n.as_str()).collect();
        if names != model.joint_names().iter().map(String::as_str).collect::<Vec<_>>() {
            return Err(io(format!("its joints ({}) are not the chain's", names.join(", "))));
        }
    }
    let region = body_region(args.region.as_deref().unwrap_or_default())?;
    let limit =
        SpeedLimit { region, contact: ContactDirection::parse(args.contact_direction.as_deref().unwrap_or("motion"))? };
    let rows = check_trajectory(model, &positions, &times, &limit)?;
    let worst = rows.iter().enumerate().max_by(|a, b| a.1.ratio.total_cmp(&b.1.ratio)).map(|(k, r)| (k, r.ratio));
    if args.json {
        println!(
            "{}",
            json!({"region": region.name, "contact_direction": limit.contact.describe(), "waypoints": rows,
                              "worst_ratio": worst.map(|w| w.1), "worst_waypoint": worst.map(|w| w.0)})
        );
    } else {
        println!(
            "{}: permissible transient-contact speed along {} (ISO/TS 15066 Annex A)",
            region.name,
            limit.contact.describe()
        );
        println!("{:>4} {:>9} {:>9} {:>11} {:>11} {:>7}", "k", "t s", "RM kg", "v_max m/s", "speed m/s", "ratio");
        for (k, r) in rows.iter().enumerate() {
            println!("{k:>4} {:>9.4} {:>9.4} {:>11.4} {:>11.4} {:>7.3}", r.time_s, r.rm, r.v_max, r.tip_speed, r.ratio);
        }
        if let Some((k, ratio)) = worst {
            println!("worst ratio {ratio:.3} at waypoint {k}");
        }
    }
    match rows.iter().position(|r| r.ratio > 1.0) {
        Some(k) => Err(Error::LimitExceeded(format!(
            "waypoint {k} exceeds the permissible speed: {:.4} m/s against {:.4} m/s ({}) at t = {:.4} s",
            rows[k].tip_speed, rows[k].v_max, region.name, rows[k].time_s
        ))),
        None => Ok(()),
    }
}
