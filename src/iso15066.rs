//! ISO/TS 15066:2016 speed limits for transient contact, from the robot's reflected mass.
//!
//! Annex A models a contact as a spring of stiffness `k` between the human body region (effective mass `m_H`)
//! and the robot (effective mass `m_R`, here the reflected mass in the contact direction). The energy-transfer
//! limit gives the largest permissible relative speed `v_max = F_max / sqrt(μ k)`, `μ = (1/m_H + 1/m_R)⁻¹`.
//!
//! Source of the table: ISO/TS 15066:2016 "Robots and robotic devices — Collaborative robots", Annex A:
//! Table A.2 (maximum permissible quasi-static forces per body region; transient contact allows twice these
//! values, A.3.2) and Table A.3 (effective spring constant and effective mass per body region).
//! The standard advises against any contact with the skull, forehead and face; their rows are listed for
//! completeness and flagged.

use serde::Serialize;

/// One body region of ISO/TS 15066 Annex A.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct BodyRegion {
    pub name: &'static str,
    /// Effective mass `m_H` (kg), Table A.3.
    pub effective_mass_kg: f64,
    /// Effective spring constant `k` (N/mm), Table A.3.
    pub spring_constant_n_per_mm: f64,
    /// Maximum permissible quasi-static force (N), Table A.2.
    pub max_quasi_static_force_n: f64,
    /// Maximum permissible transient force (N): twice the quasi-static value.
    pub max_transient_force_n: f64,
    /// Whether the standard advises against contact with this region altogether.
    pub contact_discouraged: bool,
}

const fn region(name: &'static str, mass: f64, k: f64, force: f64, discouraged: bool) -> BodyRegion {
    BodyRegion {
        name,
        effective_mass_kg: mass,
        spring_constant_n_per_mm: k,
        max_quasi_static_force_n: force,
        max_transient_force_n: 2.0 * force,
        contact_discouraged: discouraged,
    }
}

/// The body regions of ISO/TS 15066:2016 Annex A (Tables A.2 and A.3).
pub const BODY_REGIONS: [BodyRegion; 12] = [
    region("skull and forehead", 4.4, 150.0, 130.0, true),
    region("face", 4.4, 75.0, 65.0, true),
    region("neck", 1.2, 50.0, 150.0, false),
    region("back and shoulders", 40.0, 35.0, 210.0, false),
    region("chest", 40.0, 25.0, 140.0, false),
    region("abdomen", 40.0, 10.0, 110.0, false),
    region("pelvis", 40.0, 25.0, 180.0, false),
    region("upper arms and elbow joints", 3.0, 30.0, 150.0, false),
    region("lower arms and wrist joints", 2.0, 40.0, 160.0, false),
    region("hands and fingers", 0.6, 75.0, 140.0, false),
    region("thighs and knees", 75.0, 50.0, 220.0, false),
    region("lower legs", 75.0, 60.0, 130.0, false),
];

/// Reduced mass `μ = (1/m_H + 1/m_R)⁻¹` of the two-body contact (kg).
pub fn reduced_mass(human_kg: f64, robot_kg: f64) -> f64 {
    1.0 / (1.0 / human_kg + 1.0 / robot_kg)
}

/// Largest permissible relative speed (m/s) for transient contact with `region` by a robot of reflected mass
/// `robot_rm_kg`.
pub fn max_transient_speed(region: &BodyRegion, robot_rm_kg: f64) -> f64 {
    let k = region.spring_constant_n_per_mm * 1000.0; // N/m
    region.max_transient_force_n / (reduced_mass(region.effective_mass_kg, robot_rm_kg) * k).sqrt()
}

/// Speed limit of one region for a given RM.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct SpeedLimit {
    pub region: BodyRegion,
    pub reduced_mass_kg: f64,
    pub max_speed_m_s: f64,
}

/// Speed limits for every body region.
pub fn speed_limits(robot_rm_kg: f64) -> Vec<SpeedLimit> {
    BODY_REGIONS
        .iter()
        .map(|r| SpeedLimit {
            region: *r,
            reduced_mass_kg: reduced_mass(r.effective_mass_kg, robot_rm_kg),
            max_speed_m_s: max_transient_speed(r, robot_rm_kg),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn named(name: &str) -> BodyRegion {
        *BODY_REGIONS.iter().find(|r| r.name == name).unwrap()
    }

    #[test]
    fn table_holds_the_values_of_the_standard() {
        let hand = named("hands and fingers");
        assert_eq!(
            (hand.effective_mass_kg, hand.spring_constant_n_per_mm, hand.max_transient_force_n),
            (0.6, 75.0, 280.0)
        );
        let chest = named("chest");
        assert_eq!(
            (chest.effective_mass_kg, chest.spring_constant_n_per_mm, chest.max_transient_force_n),
            (40.0, 25.0, 280.0)
        );
    }

    #[test]
    fn speed_limit_worked_example() {
        // Hand, robot RM 2 kg: μ = 1/(1/0.6 + 1/2) = 0.4615 kg; v = 280 / sqrt(0.4615 · 75000) = 1.5050 m/s.
        let v = max_transient_speed(&named("hands and fingers"), 2.0);
        assert!((v - 280.0 / (0.6 * 2.0 / 2.6 * 75_000.0f64).sqrt()).abs() < 1e-12);
        assert!((v - 1.5050).abs() < 1e-4);
        // A heavier robot must move slower; an infinitely heavy one is limited by the human mass alone.
        assert!(max_transient_speed(&named("chest"), 10.0) < max_transient_speed(&named("chest"), 1.0));
        let rigid = max_transient_speed(&named("chest"), f64::INFINITY);
        assert!((rigid - 280.0 / (40.0 * 25_000.0f64).sqrt()).abs() < 1e-12);
    }
}
