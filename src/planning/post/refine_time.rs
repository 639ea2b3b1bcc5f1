//! The cycle-time objective's refinement (`--objective cycle-time --refine`): the trajectory's waypoints moved while
//! its duration within the joint limits and the ISO/TS 15066 permissible speed drops. RRT* costs its edges at
//! the speed limits, blind to the accelerations and to the spline its path becomes; here every step is the real
//! thing: the spline through the moved waypoints, timed within the permissible speed (which falls where RM along
//! the motion rises) and checked. The descent is [`super::bump_descent`]; the start and the last waypoint stay,
//! so the goal is kept as the planner reached it.

use serde::Serialize;

use super::bump_descent::{self, BumpDescent, Costs};

/// What the refinement did.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct TimeRefineReport {
    /// The body region whose permissible speed the duration is timed within.
    pub region: &'static str,
    pub accepted_steps: usize,
    /// The duration within the permissible speed before and after (s).
    pub duration_before_s: f64,
    pub duration_after_s: f64,
    /// Wall time of the refinement (s).
    pub time_s: f64,
}

/// The descent: its steps screened by the estimate, so more halvings than the RM polish's.
pub const TIME_DESCENT: BumpDescent =
    BumpDescent { bumps: 6, iterations: 40, probe: 1e-3, step: 0.02, halvings: 8, quasi_newton: true };

/// What [`shorten`] gives: the best waypoints and what their full timing gave (`T`), the durations before and
/// after, and the steps kept.
pub struct Shortened<T> {
    pub positions: Vec<Vec<f64>>,
    pub timed: T,
    pub duration_before_s: f64,
    pub duration_after_s: f64,
    pub accepted_steps: usize,
}

/// A full, checked timing of waypoints: their duration and what else it gave (`None`: they fail a check).
pub type FullTiming<'c, T> = dyn FnMut(&[Vec<f64>]) -> Option<(f64, T)> + 'c;

/// `positions` (the start and the last kept) moved by `descent` while `duration` (the full, checked timing: its
/// duration and what else it gave; `None`: the waypoints fail a check) drops, each gradient from `estimate`
/// (unchecked, cheaper). `None` where `positions` itself cannot be timed.
pub fn shorten<T>(
    positions: &[Vec<f64>],
    descent: &BumpDescent,
    estimate: &mut dyn FnMut(&[Vec<f64>]) -> Option<f64>,
    duration: &mut FullTiming<'_, T>,
) -> Option<Shortened<T>> {
    struct Duration<'c, T> {
        estimate: &'c mut dyn FnMut(&[Vec<f64>]) -> Option<f64>,
        duration: &'c mut FullTiming<'c, T>,
        /// The best waypoints, their duration, their estimate and their timing.
        best: (Vec<Vec<f64>>, f64, f64, T),
    }
    impl<T> Costs for Duration<'_, T> {
        fn estimate(&mut self, q: &[Vec<f64>]) -> Option<f64> {
            (self.estimate)(q)
        }
        fn accept(&mut self, q: &[Vec<f64>]) -> bool {
            // The duration is steep across the path (a longer tip path) and flat along the few shapes that lower
            // RM: most first steps overshoot, and the estimate (no collision checks, no 1 ms verification, half the
            // grid) refuses them before a full timing is spent on them.
            let Some(estimate) = (self.estimate)(q).filter(|e| *e < self.best.2) else { return false };
            match (self.duration)(q) {
                Some((d, timed)) if d < self.best.1 => {
                    self.best = (q.to_vec(), d, estimate, timed);
                    true
                }
                _ => false,
            }
        }
    }
    let (before, timed) = duration(positions)?;
    let estimated = estimate(positions).unwrap_or(f64::INFINITY);
    let mut costs = Duration { estimate, duration, best: (positions.to_vec(), before, estimated, timed) };
    let at = bump_descent::arc_length_parameters(positions);
    let accepted_steps = bump_descent::descend(positions, &at, descent, &mut costs);
    let (positions, after, _, timed) = costs.best;
    Some(Shortened { positions, timed, duration_before_s: before, duration_after_s: after, accepted_steps })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The time of a 2-D polyline whose speed drops to a third around (0.5, 0) (a smooth slow region); waypoints
    /// inside a wall below y = -0.3 fail.
    fn travel_time(q: &[Vec<f64>]) -> Option<f64> {
        if q.iter().any(|p| p[1] < -0.3) {
            return None;
        }
        let mut time = 0.0;
        for w in q.windows(2) {
            let mid = [(w[0][0] + w[1][0]) / 2.0 - 0.5, (w[0][1] + w[1][1]) / 2.0];
            let slow = 1.0 + 2.0 * (-(mid[0] * mid[0] + mid[1] * mid[1]) / 0.02).exp();
            time += slow * (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
        }
        Some(time)
    }

    #[test]
    fn the_path_leaves_a_slow_region_when_that_is_faster_and_keeps_its_ends() {
        let line: Vec<Vec<f64>> = (0..25).map(|k| vec![k as f64 / 24.0, 0.0]).collect();
        let before = travel_time(&line).unwrap();
        let (mut estimate, mut duration) = (travel_time, |q: &[Vec<f64>]| travel_time(q).map(|d| (d, ())));
        let Shortened {
            positions: best, duration_before_s: from, duration_after_s: after, accepted_steps: kept, ..
        } = shorten(&line, &TIME_DESCENT, &mut estimate, &mut duration).unwrap();
        assert_eq!(from, before);
        assert!(kept > 0 && after < 0.95 * before, "{before} -> {after} in {kept} steps");
        assert_eq!(travel_time(&best), Some(after));
        assert_eq!((&best[0], &best[24]), (&line[0], &line[24]));
        assert!(best.iter().all(|p| p[1] >= -0.3));
    }

    #[test]
    fn an_untimable_input_gives_nothing() {
        let wall: Vec<Vec<f64>> = vec![vec![0.0, 0.0], vec![0.5, -1.0], vec![1.0, 0.0]];
        let (mut estimate, mut duration) = (travel_time, |q: &[Vec<f64>]| travel_time(q).map(|d| (d, ())));
        assert!(shorten(&wall, &TIME_DESCENT, &mut estimate, &mut duration).is_none());
    }
}
