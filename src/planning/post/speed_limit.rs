//! Safety-rated timing: a time parameterisation of a joint path that keeps the joint speed and acceleration
//! limits and, at every instant, the tip speed along the contact direction within the ISO/TS 15066 permissible
//! speed `v_max = F_max / sqrt(μ k)` of a body region, where `μ` depends on the RM in that direction at that
//! instant (`crate::iso15066`). A low-RM path may therefore run faster beside a person.
//!
//! It is the time-optimal timing of [`super::time_optimal`] (its grid, its passes, its exact joint limits) with
//! one more cap on `x = ṡ²` at the grid points:
//! - the permissible contact speed: `c(s) ṡ ≤ v_ISO(s)` with `c = |u · J θ'|` (or `|J θ'|` along the direction of
//!   motion), imposed at the grid points with a 2% margin and then **verified** on a resampling every
//!   millisecond (and at the output waypoints); where a sample exceeds it, the caps of its piece are lowered and
//!   the passes repeated, so the result is checked, not assumed, between the grid points.
//!
//! Rest to rest; a polyline stops at its corners. The waypoints are uniform in time.

use nalgebra::{DMatrix, Vector3};
use serde::Serialize;

use crate::error::{Error, Result};
use crate::iso15066::{max_transient_speed, BodyRegion, BODY_REGIONS};
use crate::kinematics::{forward_kinematics, point_jacobian};
use crate::planning::post::motion::Motion;
use crate::planning::post::time_optimal::{
    check, fit, resample, speed_caps, uniform_times, Grid, TimeLaw, TimingReport, CHECK_STEP, ESTIMATE_GRID,
};
use crate::planning::post::timing::{Curve, Shape, TimedTrajectory, TimingLimits};
use crate::reflected_mass::{reflected_mass, unit_direction, RmOptions};
use crate::robot::RobotModel;
use crate::workspace::Workspace;

/// Along which direction a contact would happen.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ContactDirection {
    /// The tip's direction of motion at each instant (RM and speed along it).
    Motion,
    /// A fixed unit direction in base axes.
    Fixed(Vector3<f64>),
}

impl ContactDirection {
    /// `motion` or `X,Y,Z`.
    pub fn parse(text: &str) -> Result<ContactDirection> {
        if text.eq_ignore_ascii_case("motion") {
            return Ok(ContactDirection::Motion);
        }
        let v: Vec<f64> = text
            .split(',')
            .map(|p| p.trim().parse::<f64>())
            .collect::<std::result::Result<_, _>>()
            .map_err(|_| Error::Invalid(format!("--contact-direction takes 'motion' or X,Y,Z, got '{text}'")))?;
        match v.as_slice() {
            [x, y, z] => Ok(ContactDirection::Fixed(unit_direction([*x, *y, *z])?)),
            _ => Err(Error::Invalid(format!("--contact-direction takes 'motion' or X,Y,Z, got '{text}'"))),
        }
    }

    pub fn describe(&self) -> String {
        match self {
            ContactDirection::Motion => "motion".into(),
            ContactDirection::Fixed(u) => format!("{:.4},{:.4},{:.4}", u.x, u.y, u.z),
        }
    }
}

/// The body region (a name of `rmplan iso15066`, case-insensitive; a unique prefix such as `hands` will do).
pub fn body_region(name: &str) -> Result<BodyRegion> {
    let wanted = name.trim().to_lowercase();
    if let Some(r) = BODY_REGIONS.iter().find(|r| r.name == wanted) {
        return Ok(*r);
    }
    let matches: Vec<&BodyRegion> =
        BODY_REGIONS.iter().filter(|r| !wanted.is_empty() && r.name.starts_with(&wanted)).collect();
    match matches.as_slice() {
        [one] => Ok(**one),
        [_, _, ..] => Err(Error::Invalid(format!(
            "body region '{name}' is ambiguous: {} (give more of the name)",
            matches.iter().map(|r| format!("'{}'", r.name)).collect::<Vec<_>>().join(" or ")
        ))),
        [] => Err(Error::Invalid(format!(
            "unknown body region '{name}' (choose one of: {})",
            BODY_REGIONS.iter().map(|r| r.name).collect::<Vec<_>>().join(", ")
        ))),
    }
}

/// The permissible-speed constraint of one body region.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpeedLimit {
    pub region: BodyRegion,
    pub contact: ContactDirection,
}

/// Along the timed trajectory, per waypoint, and the finest check.
#[derive(Clone, Debug, Serialize)]
pub struct SpeedProfile {
    pub region: &'static str,
    pub contact_direction: String,
    /// RM along the contact direction (kg).
    pub contact_rm: Vec<f64>,
    /// Permissible speed (m/s).
    pub v_max: Vec<f64>,
    /// Tip speed along the contact direction (m/s).
    pub tip_speed: Vec<f64>,
    pub ratio: Vec<f64>,
    /// The largest tip speed / v_max on the 1 ms resampling (≤ 1).
    pub worst_ratio: f64,
    /// The share of the duration at which the permissible speed binds (tip speed ≥ 95% of v_max, 1 ms samples).
    pub binding_share: f64,
    pub duration_s: f64,
    /// The duration of the same path by the same timing with the joint limits alone: what the permissible speed
    /// costs.
    pub duration_without_limit_s: f64,
    /// Samples checked (every millisecond and the waypoints), and passes needed until all passed.
    pub checked_samples: usize,
    pub passes: usize,
    /// Wall time of the timing, verification included (s).
    pub time_s: f64,
}

/// Pieces of the grid: coarser than the joint-limit timing's, since each grid point costs an RM evaluation (the
/// contact speed is verified every millisecond anyway).
const SPEED_LIMIT_GRID: usize = 500;
/// The speed limit is imposed at the grid points with this margin, then verified between them.
const MARGIN: f64 = 0.98;
/// How often the caps may be lowered after a failed verification.
const MAX_PASSES: usize = 30;

/// Evaluates the contact speed coefficient `c(s)` and the permissible speed at configurations.
struct ContactEvaluator<'a> {
    model: &'a RobotModel,
    limit: &'a SpeedLimit,
    ws: Workspace,
    jacobian: DMatrix<f64>,
    options: RmOptions,
    q: Vec<f64>,
    slope: Vec<f64>,
}

impl<'a> ContactEvaluator<'a> {
    fn new(model: &'a RobotModel, limit: &'a SpeedLimit) -> Self {
        let n = model.dof();
        ContactEvaluator {
            model,
            limit,
            ws: Workspace::new(model),
            jacobian: DMatrix::zeros(6, n),
            options: RmOptions::default(),
            q: vec![0.0; n],
            slope: vec![0.0; n],
        }
    }

    /// At `(segment, t)` of `curve`: (tip speed per unit ṡ along the contact direction, RM along it, v_max).
    fn at(&mut self, curve: &Curve, segment: usize, t: f64) -> Result<(f64, f64, f64)> {
        curve.point_and_slope(segment, t, &mut self.q, &mut self.slope);
        forward_kinematics(self.model, &mut self.ws, &self.q);
        point_jacobian(self.model, &self.ws, &self.model.tip_point(), &mut self.jacobian);
        let mut velocity = Vector3::zeros();
        for k in 0..self.model.dof() {
            for r in 0..3 {
                velocity[r] += self.jacobian[(r, k)] * self.slope[k];
            }
        }
        let (coefficient, u) = match self.limit.contact {
            ContactDirection::Fixed(u) => (u.dot(&velocity).abs(), u),
            ContactDirection::Motion => {
                let speed = velocity.norm();
                // Where the tip does not move (pure nullspace motion) there is no contact speed; any direction.
                (speed, if speed > 1e-12 { velocity / speed } else { Vector3::x() })
            }
        };
        let rm = reflected_mass(self.model, &mut self.ws, &self.q, &u, &self.model.tip_point(), &self.options)?.value;
        Ok((coefficient, rm, max_transient_speed(&self.limit.region, rm)))
    }
}

/// Time `curve` (the output of `postprocess::smooth`) within `limits` and the permissible speed of `limit`, and
/// resample it at `waypoints` instants uniform in time.
pub fn time_with_speed_limit(
    model: &RobotModel,
    curve: &Curve,
    shape: Shape,
    limits: &TimingLimits,
    limit: &SpeedLimit,
    waypoints: usize,
) -> Result<(TimedTrajectory, SpeedProfile, TimingReport, Motion)> {
    let started = std::time::Instant::now();
    let n = model.dof();
    if waypoints < 2 || limits.max_velocity.len() != n || limits.max_acceleration.len() != n {
        return Err(Error::Invalid("speed-limited timing needs 2 waypoints or more and limits for every joint".into()));
    }
    let grid = Grid::new(curve, n, SPEED_LIMIT_GRID);
    let points = grid.pieces() + 1;
    let cap = speed_caps(curve, shape, &grid, limits);
    let mut contact = ContactEvaluator::new(model, limit);
    let mut iso_cap = contact_caps(curve, &grid, &mut contact)?;
    let unlimited = {
        let mut caps = cap.clone();
        TimeLaw::new(&grid, &fit(curve, &grid, &mut caps, limits)?.0)?.duration
    };
    let mut passes = 0;
    loop {
        passes += 1;
        let mut caps: Vec<f64> = cap.iter().zip(&iso_cap).map(|(a, b)| a.min(*b)).collect();
        let (x, _) = fit(curve, &grid, &mut caps, limits)?;
        let law = TimeLaw::new(&grid, &x)?;
        let (worst, samples, binding_share) = worst_contact_ratio(curve, &grid, &law, &mut contact, waypoints)?;
        if worst.0 <= 1.0 {
            let lower: Vec<f64> = model.joints().iter().map(|j| j.lower).collect();
            let upper: Vec<f64> = model.joints().iter().map(|j| j.upper).collect();
            let bounds = (lower.as_slice(), upper.as_slice());
            let (trajectory, mut profile) =
                resample_with_speeds(curve, &grid, &law, &mut contact, waypoints, bounds, limit)?;
            profile.worst_ratio = worst.0;
            profile.binding_share = binding_share;
            profile.duration_without_limit_s = unlimited;
            profile.time_s = started.elapsed().as_secs_f64();
            profile.checked_samples = samples;
            profile.passes = passes;
            let mut report = check(curve, limits, law.duration, waypoints, &mut |t| law.at(&grid, t));
            report.method = "time-optimal within the permissible speed";
            report.time_s = profile.time_s;
            report.time_optimal_duration_s = unlimited;
            let motion = Motion::new(curve.clone(), grid, law, limits, &lower, &upper);
            return Ok((trajectory, profile, report, motion));
        }
        if passes >= MAX_PASSES {
            return Err(Error::Invalid(format!(
                "the speed-limited timing did not converge: the tip still reaches {:.3}× the permissible speed",
                worst.0
            )));
        }
        // Lower the caps around the offending piece by the excess (x scales with the square of the speed).
        let factor = (MARGIN / worst.0).powi(2);
        for g in worst.1.saturating_sub(1)..=(worst.1 + 2).min(points - 1) {
            let current = iso_cap[g].min(caps[g]).min(x[g].max(1e-300));
            iso_cap[g] = current * factor;
        }
    }
}

/// The duration of `curve` timed within `limits` and the permissible speed of `limit` on a coarser grid
/// ([`ESTIMATE_GRID`] pieces), unverified: for a search's many probes, whose result is timed with
/// [`time_with_speed_limit`] before it is used.
pub fn speed_limited_duration_estimate(
    model: &RobotModel,
    curve: &Curve,
    shape: Shape,
    limits: &TimingLimits,
    limit: &SpeedLimit,
) -> Result<f64> {
    let grid = Grid::new(curve, model.dof(), ESTIMATE_GRID);
    let cap = speed_caps(curve, shape, &grid, limits);
    let iso_cap = contact_caps(curve, &grid, &mut ContactEvaluator::new(model, limit))?;
    let mut caps: Vec<f64> = cap.iter().zip(&iso_cap).map(|(a, b)| a.min(*b)).collect();
    let (x, _) = fit(curve, &grid, &mut caps, limits)?;
    Ok(TimeLaw::new(&grid, &x)?.duration)
}

/// Caps on x = ṡ² at the grid points from the permissible contact speed (with a margin).
fn contact_caps(curve: &Curve, grid: &Grid, contact: &mut ContactEvaluator) -> Result<Vec<f64>> {
    let mut iso_cap = vec![f64::INFINITY; grid.pieces() + 1];
    for (g, cap) in iso_cap.iter_mut().enumerate() {
        let (segment, t) = grid.point(g);
        let (c, _, v) = contact.at(curve, segment, t)?;
        if c > 1e-12 {
            *cap = (MARGIN * v / c).powi(2);
        }
    }
    Ok(iso_cap)
}

/// The largest ratio of the tip's contact speed to the permissible one under `law`, checked every millisecond
/// and at the waypoints, with its piece; and the number of checks.
fn worst_contact_ratio(
    curve: &Curve,
    grid: &Grid,
    law: &TimeLaw,
    contact: &mut ContactEvaluator,
    waypoints: usize,
) -> Result<((f64, usize), usize, f64)> {
    let mut worst = (0.0_f64, 0usize);
    let (mut samples, mut binding) = (0usize, 0usize);
    let checks = (law.duration / CHECK_STEP).ceil() as usize;
    let dense = (0..=checks).map(|k| (true, (k as f64 * CHECK_STEP).min(law.duration)));
    for (is_dense, t) in dense.chain(uniform_times(law.duration, waypoints).map(|t| (false, t))) {
        let (segment, offset, s_dot, _) = law.at(grid, t);
        let (c, _, v) = contact.at(curve, segment, offset)?;
        samples += 1;
        let ratio = c * s_dot / v;
        if ratio > worst.0 {
            worst = (ratio, law.locate(t).0);
        }
        if is_dense && ratio >= BINDING_RATIO {
            binding += 1;
        }
    }
    Ok((worst, samples, binding as f64 / (checks + 1) as f64))
}

/// The permissible speed binds where the tip reaches this share of it (the limit is imposed with [`MARGIN`]).
const BINDING_RATIO: f64 = 0.95;

/// The trajectory at `waypoints` instants uniform in time, with the permissible and the actual contact speed at
/// each.
fn resample_with_speeds(
    curve: &Curve,
    grid: &Grid,
    law: &TimeLaw,
    contact: &mut ContactEvaluator,
    waypoints: usize,
    (lower, upper): (&[f64], &[f64]),
    limit: &SpeedLimit,
) -> Result<(TimedTrajectory, SpeedProfile)> {
    let trajectory = resample(curve, law.duration, waypoints, lower, upper, &mut |t| {
        let (segment, offset, _, _) = law.at(grid, t);
        (segment, offset)
    });
    let (mut contact_rm, mut v_max, mut tip_speed, mut ratio) = (vec![], vec![], vec![], vec![]);
    for &t in &trajectory.times {
        let (segment, offset, s_dot, _) = law.at(grid, t);
        let (c, rm, v) = contact.at(curve, segment, offset)?;
        contact_rm.push(rm);
        v_max.push(v);
        tip_speed.push(c * s_dot);
        ratio.push(c * s_dot / v);
    }
    let profile = SpeedProfile {
        region: limit.region.name,
        contact_direction: limit.contact.describe(),
        contact_rm,
        v_max,
        tip_speed,
        ratio,
        worst_ratio: 0.0,
        binding_share: 0.0,
        duration_s: law.duration,
        duration_without_limit_s: f64::NAN,
        checked_samples: 0,
        passes: 0,
        time_s: 0.0,
    };
    Ok((trajectory, profile))
}

/// The smallest time step between a checked trajectory's waypoints (s): finer steps make finite differences of the
/// tip positions meaningless (or infinite).
pub const MIN_TIME_STEP: f64 = 1e-6;

/// One waypoint of a trajectory against the permissible speed.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct WaypointSpeed {
    pub time_s: f64,
    /// RM along the contact direction (kg).
    pub rm: f64,
    pub v_max: f64,
    /// Tip speed along the contact direction (m/s), by differences of the tip positions: central between
    /// neighbours, one-sided at the ends.
    pub tip_speed: f64,
    pub ratio: f64,
}

/// The permissible and the actual speed at every waypoint of a timed trajectory (any source: only positions and
/// strictly increasing times are used).
pub fn check_trajectory(
    model: &RobotModel,
    positions: &[Vec<f64>],
    times: &[f64],
    limit: &SpeedLimit,
) -> Result<Vec<WaypointSpeed>> {
    if positions.len() < 2 || times.len() != positions.len() {
        return Err(Error::Invalid(format!(
            "the trajectory needs at least 2 waypoints with one time each, got {} waypoints and {} times",
            positions.len(),
            times.len()
        )));
    }
    if let Some(k) = times.windows(2).position(|w| !(w[1] > w[0]) || !w[0].is_finite() || !w[1].is_finite()) {
        return Err(Error::Invalid(format!(
            "the times must be finite and strictly increasing (at waypoint {})",
            k + 1
        )));
    }
    if let Some(k) = times.windows(2).position(|w| w[1] - w[0] < MIN_TIME_STEP) {
        return Err(Error::Invalid(format!(
            "waypoints {k} and {} are {:e} s apart: time steps below {MIN_TIME_STEP:e} s (a thousandth of a 1 kHz \
             controller's period) are not a trajectory a robot runs",
            k + 1,
            times[k + 1] - times[k]
        )));
    }
    let mut ws = Workspace::new(model);
    let tip = model.tip_point();
    let mut tips = Vec::with_capacity(positions.len());
    for q in positions {
        model.check_configuration(q)?;
        forward_kinematics(model, &mut ws, q);
        tips.push(crate::kinematics::point_position(&ws, &tip));
    }
    let options = RmOptions::default();
    let last = positions.len() - 1;
    let mut out = Vec::with_capacity(positions.len());
    for k in 0..=last {
        let (a, b) = (k.saturating_sub(1), (k + 1).min(last));
        let velocity = (tips[b] - tips[a]) / (times[b] - times[a]);
        let (speed, u) = match limit.contact {
            ContactDirection::Fixed(u) => (u.dot(&velocity).abs(), u),
            ContactDirection::Motion => {
                let speed = velocity.norm();
                (speed, if speed > 1e-12 { velocity / speed } else { Vector3::x() })
            }
        };
        if !speed.is_finite() {
            return Err(Error::Invalid(format!(
                "the tip speed at waypoint {k} is not finite (positions too far apart)"
            )));
        }
        let rm = reflected_mass(model, &mut ws, &positions[k], &u, &tip, &options)?.value;
        let v_max = max_transient_speed(&limit.region, rm);
        out.push(WaypointSpeed { time_s: times[k], rm, v_max, tip_speed: speed, ratio: speed / v_max });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planning::context::timing_limits;
    use crate::planning::post::timing::smooth;
    use crate::urdf::ChainSpec;

    fn ur5() -> RobotModel {
        RobotModel::from_urdf_file(concat!(env!("CARGO_MANIFEST_DIR"), "/robots/ur5.urdf"), &ChainSpec::default())
            .unwrap()
    }

    fn paper_curve(model: &RobotModel) -> (Curve, Shape) {
        let path = vec![
            vec![1.383, -0.933, -1.989, -1.790, 1.571, -0.188],
            vec![0.8, -1.1, -1.8, -1.8, 1.571, 0.0],
            vec![0.0, -1.2, -1.6, -1.9, 1.571, 0.3],
        ];
        let lower: Vec<f64> = model.joints().iter().map(|j| j.lower).collect();
        let upper: Vec<f64> = model.joints().iter().map(|j| j.upper).collect();
        smooth(&path, &lower, &upper, 0.02, &mut |_: &[f64]| true).unwrap()
    }

    /// Resample the timed path every `dt` by finite differences of the output is not enough (the check must see
    /// between the waypoints): re-time with many waypoints and check those.
    #[test]
    fn never_exceeds_the_permissible_speed_or_the_joint_limits() {
        let model = ur5();
        let (curve, shape) = paper_curve(&model);
        let limits = timing_limits(&model);
        for (region, contact) in [
            ("hands", ContactDirection::Motion),
            ("chest", ContactDirection::Fixed(Vector3::x())),
            ("face", ContactDirection::Motion),
        ] {
            let limit = SpeedLimit { region: body_region(region).unwrap(), contact };
            let (coarse, profile, _, _) = time_with_speed_limit(&model, &curve, shape, &limits, &limit, 48).unwrap();
            assert!(profile.worst_ratio <= 1.0, "{region}: {}", profile.worst_ratio);
            assert!(profile.ratio.iter().all(|r| *r <= 1.0));
            assert!(profile.checked_samples as f64 >= profile.duration_s / CHECK_STEP);
            // A dense resampling (about 1 ms apart) of the same time law: joint limits by finite differences.
            let dense = ((profile.duration_s / 1e-3).ceil() as usize + 1).max(48);
            let (fine, fine_profile, _, _) =
                time_with_speed_limit(&model, &curve, shape, &limits, &limit, dense).unwrap();
            assert!((fine_profile.duration_s - profile.duration_s).abs() < 1e-12);
            assert!(fine_profile.ratio.iter().all(|r| *r <= 1.0), "{region}");
            let (v, a) = crate::metrics::limit_ratios(
                &fine.times,
                &fine.positions,
                &limits.max_velocity,
                &limits.max_acceleration,
            );
            assert!(v <= 1.0 + 1e-9 && a <= 1.0 + 1e-6, "{region}: speed {v}, acceleration {a}");
            assert_eq!(coarse.positions[0], fine.positions[0]);
            assert_eq!(coarse.positions.last(), fine.positions.last());
        }
    }

    #[test]
    fn a_binding_limit_slows_the_motion_and_a_loose_one_does_not() {
        let model = ur5();
        let (curve, shape) = paper_curve(&model);
        let limits = timing_limits(&model);
        let time = |region: &str| {
            let limit = SpeedLimit { region: body_region(region).unwrap(), contact: ContactDirection::Motion };
            time_with_speed_limit(&model, &curve, shape, &limits, &limit, 48).unwrap().1
        };
        // The face allows the least speed, the thighs much more: the face's timing is slower and it binds.
        let (face, thighs) = (time("face"), time("thighs"));
        assert!(face.duration_s > thighs.duration_s, "{} vs {}", face.duration_s, thighs.duration_s);
        assert!(face.worst_ratio > 0.95, "the face's limit should bind: {}", face.worst_ratio);
        assert!(face.duration_s > face.duration_without_limit_s);
        // The thighs' limit does not bind: the same duration as without it.
        assert!(thighs.worst_ratio < 0.95);
        assert!((thighs.duration_s - thighs.duration_without_limit_s).abs() < 1e-9);
    }

    #[test]
    fn trajectory_check_measures_tip_speed_by_differences() {
        let model = ur5();
        let (curve, shape) = paper_curve(&model);
        let limits = timing_limits(&model);
        let limit = SpeedLimit { region: body_region("face").unwrap(), contact: ContactDirection::Motion };
        let (traj, profile, report, _) = time_with_speed_limit(&model, &curve, shape, &limits, &limit, 400).unwrap();
        // The joint limits hold on the continuous motion too, checked every millisecond.
        assert!(report.max_velocity_ratio <= 1.0 + 1e-9 && report.max_acceleration_ratio <= 1.0 + 1e-9);
        assert_eq!(report.duration_s, profile.duration_s);
        let checked = check_trajectory(&model, &traj.positions, &traj.times, &limit).unwrap();
        // With many waypoints the differences approach the exact speeds of the timing.
        for (c, exact) in checked.iter().zip(&profile.tip_speed).skip(1).take(398) {
            assert!((c.tip_speed - exact).abs() < 0.02, "{} vs {exact}", c.tip_speed);
        }
        // The same trajectory twice as fast breaks the face's limit.
        let fast: Vec<f64> = traj.times.iter().map(|t| 0.5 * t).collect();
        let fast_check = check_trajectory(&model, &traj.positions, &fast, &limit).unwrap();
        assert!(fast_check.iter().any(|w| w.ratio > 1.0));
        assert!(check_trajectory(&model, &traj.positions, &traj.times[..10], &limit).is_err());
        let mut backwards = traj.times.clone();
        backwards[3] = backwards[2];
        assert!(check_trajectory(&model, &traj.positions, &backwards, &limit).is_err());
    }

    #[test]
    fn a_polyline_with_a_short_first_leg_stops_at_its_corners() {
        let model = ur5();
        let a = vec![1.383, -0.933, -1.989, -1.790, 1.571, -0.188];
        let b: Vec<f64> = a.iter().map(|v| v + 0.001).collect(); // far shorter than a grid piece
        let c = vec![0.0, -1.2, -1.6, -1.9, 1.571, 0.3];
        let path = vec![a.clone(), b.clone(), c.clone()];
        // Valid only on the polyline itself: the spline's bulge is rejected.
        let on_polyline = |q: &[f64]| {
            [(&a, &b), (&b, &c)].iter().any(|(p, r)| {
                let d: Vec<f64> = r.iter().zip(p.iter()).map(|(x, y)| x - y).collect();
                let w = q.iter().zip(p.iter()).zip(&d).map(|((x, y), e)| (x - y) * e).sum::<f64>()
                    / d.iter().map(|e| e * e).sum::<f64>();
                let w = w.clamp(0.0, 1.0);
                q.iter().zip(p.iter()).zip(&d).all(|((x, y), e)| (x - y - w * e).abs() < 1e-6)
            })
        };
        let lower: Vec<f64> = model.joints().iter().map(|j| j.lower).collect();
        let upper: Vec<f64> = model.joints().iter().map(|j| j.upper).collect();
        let (curve, shape) = smooth(&path, &lower, &upper, 0.02, &mut |q: &[f64]| on_polyline(q)).unwrap();
        assert_eq!(shape, Shape::Linear);
        let limit = SpeedLimit { region: body_region("hands").unwrap(), contact: ContactDirection::Motion };
        let (traj, profile, _, _) =
            time_with_speed_limit(&model, &curve, shape, &timing_limits(&model), &limit, 200).unwrap();
        assert!(profile.worst_ratio <= 1.0);
        assert_eq!(traj.positions[199], c);
    }

    #[test]
    fn region_names_and_directions_parse() {
        assert_eq!(body_region("hands").unwrap().name, "hands and fingers");
        assert_eq!(body_region("Chest").unwrap().name, "chest");
        assert_eq!(body_region("lower arms and wrist joints").unwrap().name, "lower arms and wrist joints");
        assert!(body_region("lower").is_err(), "ambiguous");
        assert!(body_region("elbow").is_err());
        assert!(body_region("").is_err());
        assert_eq!(ContactDirection::parse("motion").unwrap(), ContactDirection::Motion);
        assert_eq!(ContactDirection::parse("0,0,2").unwrap(), ContactDirection::Fixed(Vector3::z()));
        assert!(ContactDirection::parse("0,0,0").is_err());
        assert!(ContactDirection::parse("1,nan,0").is_err());
        assert!(ContactDirection::parse("up").is_err());
    }

    /// Every UR5 curve of the TOPP-RA fixture (plans of every planner on several tasks), timed within the
    /// permissible speed of two regions with a 3 kg payload: it always settles, and keeps every limit.
    #[test]
    fn plan_curves_always_settle_within_every_limit() {
        let mut model = ur5();
        model.attach_payload(&crate::robot::Payload::new(3.0, Vector3::zeros(), [0.0; 6]).unwrap());
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/toppra_timing.json");
        let fixture: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
        let numbers =
            |v: &serde_json::Value| -> Vec<f64> { v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect() };
        let limits = timing_limits(&model);
        let (lower, upper): (Vec<f64>, Vec<f64>) = model.joints().iter().map(|j| (j.lower, j.upper)).unzip();
        let mut timed = 0;
        for case in fixture["cases"].as_array().unwrap() {
            let name = case["name"].as_str().unwrap();
            if name.starts_with("panda") {
                continue;
            }
            let nodes: Vec<Vec<f64>> = case["nodes"].as_array().unwrap().iter().map(numbers).collect();
            let (curve, shape) = smooth(&nodes, &lower, &upper, 0.02, &mut |_| true).unwrap();
            for region in ["face", "lower legs"] {
                let limit = SpeedLimit { region: body_region(region).unwrap(), contact: ContactDirection::Motion };
                let (_, profile, report, _) = time_with_speed_limit(&model, &curve, shape, &limits, &limit, 48)
                    .unwrap_or_else(|e| panic!("{name}, {region}: {e}"));
                assert!(profile.worst_ratio <= 1.0, "{name}, {region}");
                assert!(report.max_velocity_ratio <= 1.0 + 1e-9 && report.max_acceleration_ratio <= 1.0 + 1e-9);
                timed += 1;
            }
        }
        assert!(timed >= 100, "{timed}");
    }

    /// A plan's path on which lowering the caps of a piece whose interior exceeded an acceleration limit kept
    /// moving the excess to its neighbours (the timing "did not settle"): now such pieces get bounds that hold
    /// everywhere on them.
    #[test]
    fn a_path_that_did_not_settle_does() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/speed_limit_unsettled.json");
        let fixture: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
        let positions: Vec<Vec<f64>> = serde_json::from_value(fixture["positions"].clone()).unwrap();
        let region = body_region(fixture["region"].as_str().unwrap()).unwrap();
        for payload in [1.0, 3.0] {
            let mut model = ur5();
            model.attach_payload(&crate::robot::Payload::new(payload, Vector3::zeros(), [0.0; 6]).unwrap());
            let (lower, upper): (Vec<f64>, Vec<f64>) = model.joints().iter().map(|j| (j.lower, j.upper)).unzip();
            let (curve, shape) = smooth(&positions, &lower, &upper, 0.02, &mut |_| true).unwrap();
            let limit = SpeedLimit { region, contact: ContactDirection::Motion };
            let (_, profile, report, _) =
                time_with_speed_limit(&model, &curve, shape, &timing_limits(&model), &limit, 48).unwrap();
            assert!(profile.worst_ratio <= 1.0);
            assert!(report.max_velocity_ratio <= 1.0 + 1e-9 && report.max_acceleration_ratio <= 1.0 + 1e-9);
        }
    }
}
