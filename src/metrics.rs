//! Trajectory measures shared by the planners' reports and the benchmarks.

/// ∫ ‖d³q/dt³‖² dt of a timed trajectory (rad²/s⁵ for revolute joints), by finite differences: velocities on the
/// intervals, accelerations and jerks between their midpoints. 0 for fewer than four waypoints.
pub fn summed_squared_jerk(times: &[f64], positions: &[Vec<f64>]) -> f64 {
    if positions.len() < 4 || times.len() != positions.len() {
        return 0.0;
    }
    let n = positions[0].len();
    let midpoints = |t: &[f64]| -> Vec<f64> { t.windows(2).map(|w| 0.5 * (w[0] + w[1])).collect() };
    let derivative = |values: &[Vec<f64>], t: &[f64]| -> Vec<Vec<f64>> {
        values
            .windows(2)
            .zip(t.windows(2))
            .map(|(v, t)| {
                let dt = (t[1] - t[0]).max(1e-9);
                (0..n).map(|k| (v[1][k] - v[0][k]) / dt).collect()
            })
            .collect()
    };
    let t1 = midpoints(times);
    let v = derivative(positions, times);
    let t2 = midpoints(&t1);
    let a = derivative(&v, &t1);
    let j = derivative(&a, &t2);
    // Each jerk sample stands for the time between its neighbouring acceleration samples.
    j.iter().zip(t2.windows(2)).map(|(jk, w)| jk.iter().map(|x| x * x).sum::<f64>() * (w[1] - w[0])).sum()
}

/// The dimensionless squared jerk `T⁵ / L² · ∫ ‖d³q/dt³‖² dt` (Hogan & Sternad 2009) of a timed trajectory of
/// duration `T` and joint-space path length `L`: smoothness independent of how long and how large the motion is,
/// where [`summed_squared_jerk`] grows as `L² / T⁵` (a short motion timed at the same limits has far more of it).
/// 720 for a minimum-jerk motion along a line. 0 for a trajectory that does not move.
pub fn dimensionless_jerk(times: &[f64], positions: &[Vec<f64>]) -> f64 {
    let duration = match (times.first(), times.last()) {
        (Some(first), Some(last)) => last - first,
        _ => return 0.0,
    };
    let length: f64 =
        positions.windows(2).map(|w| w[0].iter().zip(&w[1]).map(|(a, b)| (a - b) * (a - b)).sum::<f64>().sqrt()).sum();
    if !(length > 0.0 && duration > 0.0) {
        return 0.0;
    }
    summed_squared_jerk(times, positions) * duration.powi(5) / (length * length)
}

/// Σ ‖Δ³q_i‖² over the waypoint index: the smoothness of an untimed path (e.g. a data-set trajectory).
pub fn index_jerk(positions: &[Vec<f64>]) -> f64 {
    positions
        .windows(4)
        .map(|w| (0..w[0].len()).map(|k| (w[3][k] - 3.0 * w[2][k] + 3.0 * w[1][k] - w[0][k]).powi(2)).sum::<f64>())
        .sum()
}

/// The largest joint change between consecutive waypoints.
pub fn max_joint_step(positions: &[Vec<f64>]) -> f64 {
    positions
        .windows(2)
        .map(|w| w[0].iter().zip(&w[1]).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max))
        .fold(0.0, f64::max)
}

/// The largest joint speed and acceleration along a timed trajectory, each relative to its joint's limit, by finite
/// differences between the waypoints (the first and last at rest). A trajectory within its limits at every instant
/// gives ratios ≤ 1: a difference quotient is an average of the derivative it estimates.
pub fn limit_ratios(
    times: &[f64],
    positions: &[Vec<f64>],
    max_velocity: &[f64],
    max_acceleration: &[f64],
) -> (f64, f64) {
    let (mut speed, mut accel) = (0.0_f64, 0.0_f64);
    let n = max_velocity.len();
    let velocity = |k: usize, j: usize| (positions[k + 1][j] - positions[k][j]) / (times[k + 1] - times[k]);
    for k in 0..positions.len().saturating_sub(1) {
        for j in 0..n {
            speed = speed.max(velocity(k, j).abs() / max_velocity[j]);
            // Between interval midpoints; at both ends from rest over half an interval.
            let (before, t_before) = if k == 0 { (0.0, 0.0) } else { (velocity(k - 1, j), times[k] - times[k - 1]) };
            let t_now = times[k + 1] - times[k];
            accel = accel.max((velocity(k, j) - before).abs() / (0.5 * (t_before + t_now)) / max_acceleration[j]);
            if k + 2 == positions.len() {
                accel = accel.max(velocity(k, j).abs() / (0.5 * t_now) / max_acceleration[j]);
            }
        }
    }
    (speed, accel)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jerk_of_a_cubic_is_its_constant_third_derivative_squared_times_duration() {
        // q(t) = t³ on [0, 2]: q''' = 6, ∫ 36 dt over the interior ≈ 36 · (2 − 3 h) for step h.
        let times: Vec<f64> = (0..=200).map(|i| i as f64 * 0.01).collect();
        let positions: Vec<Vec<f64>> = times.iter().map(|t| vec![t * t * t, 0.0]).collect();
        let j = summed_squared_jerk(&times, &positions);
        assert!((j - 36.0 * (2.0 - 0.02)).abs() < 0.5, "{j}");
        // A straight line at constant speed has none.
        let line: Vec<Vec<f64>> = times.iter().map(|t| vec![3.0 * t]).collect();
        assert!(summed_squared_jerk(&times, &line).abs() < 1e-6);
        assert!(index_jerk(&line) < 1e-20);
        let cubic: Vec<Vec<f64>> = (0..5).map(|i| vec![(i as f64).powi(3)]).collect();
        assert_eq!(index_jerk(&cubic), 2.0 * 36.0);
        assert_eq!(max_joint_step(&cubic), 37.0);
    }

    #[test]
    fn dimensionless_jerk_of_a_minimum_jerk_motion_is_720_at_any_duration_and_size() {
        // q(t) = L (10 τ³ − 15 τ⁴ + 6 τ⁵), τ = t / T, along a line in joint space: ∫ q'''² dt = 720 L² / T⁵.
        for (duration, scale) in [(1.0, 1.0), (3.0, 0.2), (0.5, 2.5)] {
            let times: Vec<f64> = (0..=2000).map(|i| duration * i as f64 / 2000.0).collect();
            let positions: Vec<Vec<f64>> = times
                .iter()
                .map(|t| {
                    let tau = t / duration;
                    let s = scale * (10.0 * tau.powi(3) - 15.0 * tau.powi(4) + 6.0 * tau.powi(5));
                    vec![0.6 * s, 0.8 * s, 0.0]
                })
                .collect();
            let d = dimensionless_jerk(&times, &positions);
            assert!((d - 720.0).abs() < 5.0, "T = {duration}, L = {scale}: {d}");
            let summed = summed_squared_jerk(&times, &positions);
            assert!((summed / (720.0 * scale * scale / duration.powi(5)) - 1.0).abs() < 0.01);
        }
        let still = vec![vec![0.3, 0.1]; 10];
        assert_eq!(dimensionless_jerk(&(0..10).map(f64::from).collect::<Vec<_>>(), &still), 0.0);
    }

    #[test]
    fn limit_ratios_of_a_rest_to_rest_parabola() {
        // q = t² on [0, 1], then 2 − (2 − t)² on [1, 2]: speed peaks at 2, acceleration ±2.
        let times: Vec<f64> = (0..=2000).map(|i| i as f64 * 0.001).collect();
        let positions: Vec<Vec<f64>> =
            times.iter().map(|&t| vec![if t <= 1.0 { t * t } else { 2.0 - (2.0 - t) * (2.0 - t) }]).collect();
        let (v, a) = limit_ratios(&times, &positions, &[4.0], &[4.0]);
        assert!((v - 0.5).abs() < 1e-3, "{v}");
        assert!((a - 0.5).abs() < 1e-3, "{a}");
        // A jump from rest shows up as a large acceleration.
        let (_, a) = limit_ratios(&[0.0, 0.1, 0.2], &[vec![0.0], vec![0.0], vec![1.0]], &[100.0], &[1.0]);
        assert!(a > 100.0);
    }
}
