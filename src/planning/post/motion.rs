//! The continuous motion that a plan's waypoints are samples of: the joint-space curve and its time law, as the
//! last timing stage left them. A controller does not run 48 waypoints but a position (and velocity,
//! acceleration) every 2 or 8 ms: [`Motion::sample_at_rate`] gives those samples from the same trajectory whose
//! limits the timing checked every millisecond, not from an interpolation of the waypoints.

use std::sync::Arc;

use serde::Serialize;

use crate::error::{Error, Result};
use crate::planning::post::jerk_limit::{jerk_limited, JerkSmoothing};
use crate::planning::post::time_optimal::{resample, Grid, TimeLaw, TimingReport};
use crate::planning::post::timing::{Curve, Shape, TimedTrajectory, TimingLimits};

/// Controller rates a plan can be sampled at (Hz): UR's `servoj` runs at 125 or 500 Hz, ros2_control at
/// 100–1000 Hz.
pub const MIN_SAMPLE_RATE: f64 = 1.0;
pub const MAX_SAMPLE_RATE: f64 = 10_000.0;
/// At most this many samples (about 2 min at 10 kHz, or 2.2 h at 125 Hz): their JSON would not fit comfortably.
pub const MAX_SAMPLES: usize = 1_000_000;

/// A controller rate within [`MIN_SAMPLE_RATE`]..[`MAX_SAMPLE_RATE`] Hz.
pub fn check_sample_rate(rate_hz: f64) -> Result<()> {
    if !(MIN_SAMPLE_RATE..=MAX_SAMPLE_RATE).contains(&rate_hz) {
        return Err(Error::Invalid(format!(
            "--sample-rate must be between {MIN_SAMPLE_RATE} and {MAX_SAMPLE_RATE} Hz, got {rate_hz}"
        )));
    }
    Ok(())
}

/// A curve timed by a time law over a grid (time-optimal, or time-optimal within the ISO/TS 15066 speed).
#[derive(Clone)]
pub struct Motion {
    curve: Arc<Curve>,
    grid: Arc<Grid>,
    law: Arc<TimeLaw>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    /// The limits it was timed within: what its samples are measured against.
    limits: TimingLimits,
    /// With `--max-jerk`: the law's path speed averaged and slowed down (`jerk_limit`).
    smoothing: Option<JerkSmoothing>,
}

impl std::fmt::Debug for Motion {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Motion {{ duration: {} s }}", self.duration())
    }
}

/// Positions, velocities and accelerations at instants `period_s` apart (the last at the end of the motion, at
/// rest), with the largest joint speed and acceleration over the limits at those instants.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct ControllerSamples {
    pub rate_hz: f64,
    pub period_s: f64,
    pub times: Vec<f64>,
    pub positions: Vec<Vec<f64>>,
    pub velocities: Vec<Vec<f64>>,
    pub accelerations: Vec<Vec<f64>>,
    pub max_velocity_ratio: f64,
    pub max_acceleration_ratio: f64,
}

impl Motion {
    /// `curve` timed by `law` on `grid` within `limits`; positions are clamped into `lower`..`upper` (only
    /// rounding puts a checked curve outside them).
    pub fn new(curve: Curve, grid: Grid, law: TimeLaw, limits: &TimingLimits, lower: &[f64], upper: &[f64]) -> Motion {
        Motion {
            curve: Arc::new(curve),
            grid: Arc::new(grid),
            law: Arc::new(law),
            lower: lower.to_vec(),
            upper: upper.to_vec(),
            limits: limits.clone(),
            smoothing: None,
        }
    }

    pub fn duration(&self) -> f64 {
        match &self.smoothing {
            Some(smoothing) => smoothing.duration(),
            None => self.law.duration,
        }
    }

    /// This motion's path under the jerk-limited timing within its limits and `max_jerk` (one per joint),
    /// resampled at `waypoints` instants uniform in time (a polyline still stops at its corners).
    pub fn jerk_limited(&self, max_jerk: &[f64], waypoints: usize) -> Result<(TimedTrajectory, TimingReport, Motion)> {
        if self.smoothing.is_some() {
            return Err(Error::Invalid("the motion is already jerk-limited".into()));
        }
        // A polyline (where the spline failed a check) turns at corners; a spline has none.
        let shape = match (1..self.curve.segments()).any(|i| self.curve.is_corner(i)) {
            true => Shape::Linear,
            false => Shape::CubicSpline,
        };
        let (base, smoothing, report) =
            jerk_limited(&self.curve, shape, &self.grid, &self.law, &self.limits, max_jerk, waypoints)?;
        let motion = Motion { law: Arc::new(base), smoothing: Some(smoothing), ..self.clone() };
        let trajectory = resample(&self.curve, motion.duration(), waypoints, &self.lower, &self.upper, &mut |t| {
            let (segment, offset, _, _) = motion.law_at(t);
            (segment, offset)
        });
        Ok((trajectory, report, motion))
    }

    /// (curve segment, offset into it, ṡ, s̈) at time `t` within the motion.
    fn law_at(&self, t: f64) -> (usize, f64, f64, f64) {
        match &self.smoothing {
            None => self.law.at(&self.grid, t),
            Some(smoothing) => {
                let p = smoothing.at(&self.law, t);
                let (segment, offset) = p.on_curve(&self.grid);
                (segment, offset, p.s_dot, p.s_ddot)
            }
        }
    }

    pub fn dof(&self) -> usize {
        self.lower.len()
    }

    /// Position, velocity and acceleration at time `t` (clamped to the motion; at rest at both ends). The first
    /// and last instants are the curve's ends bit for bit, as the waypoints are.
    pub fn state(&self, t: f64, q: &mut [f64], velocity: &mut [f64], acceleration: &mut [f64]) {
        let n = self.dof();
        let (first, last) = self.curve.ends();
        if t <= 0.0 || t >= self.duration() {
            q.copy_from_slice(if t <= 0.0 { first } else { last });
            velocity.fill(0.0);
            acceleration.fill(0.0);
            return;
        }
        let (segment, offset, s_dot, s_ddot) = self.law_at(t);
        self.curve.eval_in_segment(segment, offset, q);
        // velocity and acceleration hold the curve's slope and curvature first.
        self.curve.derivatives(segment, offset, velocity, acceleration);
        for j in 0..n {
            q[j] = q[j].clamp(self.lower[j], self.upper[j]);
            let (slope, curvature) = (velocity[j], acceleration[j]);
            velocity[j] = slope * s_dot;
            acceleration[j] = slope * s_ddot + curvature * s_dot * s_dot;
        }
    }

    /// Velocities and accelerations at `times` (e.g. the plan's waypoints).
    pub fn derivatives_at(&self, times: &[f64]) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
        let n = self.dof();
        let mut q = vec![0.0; n];
        let (mut velocities, mut accelerations) = (Vec::with_capacity(times.len()), Vec::with_capacity(times.len()));
        for &t in times {
            let (mut v, mut a) = (vec![0.0; n], vec![0.0; n]);
            self.state(t, &mut q, &mut v, &mut a);
            velocities.push(v);
            accelerations.push(a);
        }
        (velocities, accelerations)
    }

    /// The motion at `rate_hz`: instants `k / rate_hz` for k = 0, 1, … up to the first at or past the end, which
    /// is the end (at rest), so a controller streams one fixed period throughout.
    pub fn sample_at_rate(&self, rate_hz: f64) -> Result<ControllerSamples> {
        let limits = &self.limits;
        check_sample_rate(rate_hz)?;
        let period = 1.0 / rate_hz;
        let duration = self.duration();
        let steps = (duration / period).ceil();
        if steps + 1.0 > MAX_SAMPLES as f64 {
            return Err(Error::Invalid(format!(
                "{rate_hz} Hz over {duration:.1} s is {steps} samples, more than {MAX_SAMPLES}"
            )));
        }
        let n = self.dof();
        let count = steps as usize + 1;
        let mut samples = ControllerSamples {
            rate_hz,
            period_s: period,
            times: Vec::with_capacity(count),
            positions: Vec::with_capacity(count),
            velocities: Vec::with_capacity(count),
            accelerations: Vec::with_capacity(count),
            max_velocity_ratio: 0.0,
            max_acceleration_ratio: 0.0,
        };
        for k in 0..count {
            // k · period, not a running sum: no drift over long motions.
            let t = k as f64 * period;
            let (mut q, mut v, mut a) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
            self.state(t, &mut q, &mut v, &mut a);
            for j in 0..n {
                samples.max_velocity_ratio = samples.max_velocity_ratio.max(v[j].abs() / limits.max_velocity[j]);
                samples.max_acceleration_ratio =
                    samples.max_acceleration_ratio.max(a[j].abs() / limits.max_acceleration[j]);
            }
            samples.times.push(t);
            samples.positions.push(q);
            samples.velocities.push(v);
            samples.accelerations.push(a);
        }
        Ok(samples)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planning::post::time_optimal::time_optimal_motion;
    use crate::planning::post::timing::smooth;

    const INF: f64 = f64::INFINITY;

    fn paper_like() -> (Motion, TimingLimits, crate::planning::post::timing::TimedTrajectory) {
        let path = vec![
            vec![1.383, -0.933, -1.989, -1.790, 1.571, -0.188],
            vec![0.8, -1.1, -1.8, -1.8, 1.571, 0.0],
            vec![0.0, -1.2, -1.6, -1.9, 1.571, 0.3],
        ];
        let n = 6;
        let limits = TimingLimits { max_velocity: vec![3.15; n], max_acceleration: vec![6.3; n] };
        let (curve, shape) = smooth(&path, &vec![-INF; n], &vec![INF; n], 0.01, &mut |_: &[f64]| true).unwrap();
        let (trajectory, _, motion) =
            time_optimal_motion(&curve, shape, &limits, 48, &vec![-INF; n], &vec![INF; n]).unwrap();
        (motion, limits, trajectory)
    }

    #[test]
    fn samples_are_the_waypoints_curve_within_the_limits() {
        let (motion, _, trajectory) = paper_like();
        // The motion at the waypoints' times is the waypoints.
        let (mut q, mut v, mut a) = (vec![0.0; 6], vec![0.0; 6], vec![0.0; 6]);
        for (t, p) in trajectory.times.iter().zip(&trajectory.positions) {
            motion.state(*t, &mut q, &mut v, &mut a);
            for j in 0..6 {
                assert!((q[j] - p[j]).abs() < 1e-12, "t = {t}: {} against {}", q[j], p[j]);
            }
        }
        let samples = motion.sample_at_rate(500.0).unwrap();
        assert_eq!(samples.period_s, 0.002);
        assert!(samples.times.last().unwrap() >= &motion.duration());
        assert!(samples.times[samples.times.len() - 2] < motion.duration());
        assert_eq!(samples.positions.last().unwrap(), trajectory.positions.last().unwrap());
        assert_eq!(samples.velocities[0], vec![0.0; 6]);
        assert!(samples.max_velocity_ratio <= 1.0 + 1e-9 && samples.max_velocity_ratio > 0.9);
        assert!(samples.max_acceleration_ratio <= 1.0 + 1e-9);
        // Velocities are the derivative of the positions (central differences, to the step's order).
        for k in 1..samples.times.len() - 2 {
            for j in 0..6 {
                let difference = (samples.positions[k + 1][j] - samples.positions[k - 1][j]) / (2.0 * 0.002);
                assert!((difference - samples.velocities[k][j]).abs() < 0.02, "k {k} joint {j}");
            }
        }
    }

    #[test]
    fn rates_outside_the_range_and_too_many_samples_are_refused() {
        let (motion, _, _) = paper_like();
        for rate in [0.0, -1.0, f64::NAN, 1e9, f64::INFINITY] {
            assert!(motion.sample_at_rate(rate).is_err(), "{rate}");
        }
        assert_eq!(motion.sample_at_rate(1.0).unwrap().times.len(), motion.duration().ceil() as usize + 1);
    }
}
