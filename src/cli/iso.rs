//! `rmplan iso15066`: transient-contact speed limits per ISO/TS 15066 body region from the RM at a configuration.

use clap::Args;
use nalgebra::Vector3;
use rmplan::iso15066::speed_limits;
use rmplan::{reflected_mass, unit_direction, worst_case, Result, RmOptions, Workspace, DEFAULT_RM_CAP_KG};
use serde_json::json;

use super::args::{parse_numbers, parse_vector3, Numbers, PayloadArgs, RobotArgs};

#[derive(Args, Debug)]
pub struct IsoArgs {
    #[command(flatten)]
    pub robot: RobotArgs,
    #[command(flatten)]
    pub payload: PayloadArgs,
    /// Joint values Q1,...,Qn (rad, m).
    #[arg(long, value_name = "Q1,...,Qn", allow_hyphen_values = true, value_parser = parse_numbers)]
    pub q: Numbers,
    /// Contact direction X,Y,Z; default: the worst-case (largest-RM) direction.
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true, value_parser = parse_vector3)]
    pub direction: Option<[f64; 3]>,
    /// RM cap (kg) at singular configurations.
    #[arg(long, value_name = "KG", default_value_t = DEFAULT_RM_CAP_KG, allow_hyphen_values = true)]
    pub cap: f64,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: &IsoArgs) -> Result<()> {
    let model = args.robot.load_with(&args.payload)?;
    let options = RmOptions::with_cap(args.cap)?;
    let tip = model.tip_point();
    let mut ws = Workspace::new(&model);
    let q = &args.q.0;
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
