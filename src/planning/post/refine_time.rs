//! The cycle-time objective's refinement (`--objective cycle-time --refine`): the trajectory's waypoints moved while
//! its duration within the joint limits and the ISO/TS 15066 permissible speed drops. RRT* costs its edges at
//! the speed limits, blind to the accelerations and to the spline its path becomes; here every step is the real
//! thing: the spline through the moved waypoints, timed within the permissible speed (which falls where RM along
//! the motion rises) and checked. First the descent of [`super::bump_descent`] (start and last waypoint fixed),
//! then the search of [`super::cma_search`] from where it stopped, which may also move the last waypoint in the
//! nullspace of a tip-position goal (the caller's projection puts it back on the goal).

use serde::Serialize;

use super::bump_descent::{self, BumpDescent, Costs};
use super::cma_search::{self, CmaSearch, GoalProjection};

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

/// The search after the descent, from where it stopped: the descent stalls on the valley's floor, the search
/// samples along it. Measured on the paper task with 3 kg, lower legs (BENCHMARKS.md, issue 20): 1.137 s after
/// the descent; 120 generations 1.120 s, with the goal's nullspace 150 generations 1.113 s, 400 generations 1.111 s;
/// 2 or 8 bumps instead of 4 no better.
pub const TIME_SEARCH: CmaSearch = CmaSearch { bumps: 4, generations: 150, sigma: 0.01, check_every: 10, seed: 1 };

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

/// `positions` (the start kept) moved by `descent`, then by `search`, while `duration` (the full, checked timing:
/// its duration and what else it gave; `None`: the waypoints fail a check) drops, each gradient and sample costed
/// by `estimate` (unchecked, cheaper). The last waypoint stays, or with `goal` moves in the search and is put back
/// on the goal. `None` where `positions` itself cannot be timed.
pub fn shorten<T>(
    positions: &[Vec<f64>],
    descent: &BumpDescent,
    search: &CmaSearch,
    estimate: &mut dyn FnMut(&[Vec<f64>]) -> Option<f64>,
    duration: &mut FullTiming<'_, T>,
    goal: Option<&mut GoalProjection<'_>>,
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
    let mut accepted_steps = bump_descent::descend(positions, &at, descent, &mut costs);
    let from = costs.best.0.clone();
    accepted_steps += cma_search::search(&from, &bump_descent::arc_length_parameters(&from), search, &mut costs, goal);
    let (positions, after, _, timed) = costs.best;
    Some(Shortened { positions, timed, duration_before_s: before, duration_after_s: after, accepted_steps })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The time of a 2-D polyline whose speed drops to `1 / (1 + depth)` around `(x, 0)` (a smooth slow region).
    fn slowed_time(q: &[Vec<f64>], x: f64, depth: f64) -> f64 {
        let mut time = 0.0;
        for w in q.windows(2) {
            let mid = [(w[0][0] + w[1][0]) / 2.0 - x, (w[0][1] + w[1][1]) / 2.0];
            let slow = 1.0 + depth * (-(mid[0] * mid[0] + mid[1] * mid[1]) / 0.02).exp();
            time += slow * (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
        }
        time
    }

    /// Slowed to a third around (0.5, 0); waypoints inside a wall below y = -0.3 fail.
    fn travel_time(q: &[Vec<f64>]) -> Option<f64> {
        (!q.iter().any(|p| p[1] < -0.3)).then(|| slowed_time(q, 0.5, 2.0))
    }

    #[test]
    fn the_path_leaves_a_slow_region_when_that_is_faster_and_keeps_its_ends() {
        let line: Vec<Vec<f64>> = (0..25).map(|k| vec![k as f64 / 24.0, 0.0]).collect();
        let before = travel_time(&line).unwrap();
        let (mut estimate, mut duration) = (travel_time, |q: &[Vec<f64>]| travel_time(q).map(|d| (d, ())));
        let Shortened {
            positions: best, duration_before_s: from, duration_after_s: after, accepted_steps: kept, ..
        } = shorten(&line, &TIME_DESCENT, &TIME_SEARCH, &mut estimate, &mut duration, None).unwrap();
        assert_eq!(from, before);
        assert!(kept > 0 && after < 0.95 * before, "{before} -> {after} in {kept} steps");
        assert_eq!(travel_time(&best), Some(after));
        assert_eq!((&best[0], &best[24]), (&line[0], &line[24]));
        assert!(best.iter().all(|p| p[1] >= -0.3));
    }

    #[test]
    fn with_a_goal_projection_the_end_leaves_a_slow_region_and_stays_on_the_goal() {
        // The slow region sits on the end (1, 0); the "goal" is the line x = 1.
        let slow_end = |q: &[Vec<f64>]| Some(slowed_time(q, 1.0, 4.0));
        let line: Vec<Vec<f64>> = (0..25).map(|k| vec![k as f64 / 24.0, 0.0]).collect();
        let (mut estimate, mut duration) = (slow_end, |q: &[Vec<f64>]| slow_end(q).map(|d| (d, ())));
        let held = shorten(&line, &TIME_DESCENT, &TIME_SEARCH, &mut estimate, &mut duration, None).unwrap();
        let mut project = |q: &mut [f64]| {
            q[0] = 1.0;
            true
        };
        let moved =
            shorten(&line, &TIME_DESCENT, &TIME_SEARCH, &mut estimate, &mut duration, Some(&mut project)).unwrap();
        assert_eq!(held.positions[24], line[24]);
        assert_eq!(moved.positions[24][0], 1.0);
        assert!(moved.positions[24][1].abs() > 0.05, "{:?}", moved.positions[24]);
        assert!(
            moved.duration_after_s < 0.97 * held.duration_after_s,
            "{} against {}",
            moved.duration_after_s,
            held.duration_after_s
        );
    }

    #[test]
    fn an_untimable_input_gives_nothing() {
        let wall: Vec<Vec<f64>> = vec![vec![0.0, 0.0], vec![0.5, -1.0], vec![1.0, 0.0]];
        let (mut estimate, mut duration) = (travel_time, |q: &[Vec<f64>]| travel_time(q).map(|d| (d, ())));
        assert!(shorten(&wall, &TIME_DESCENT, &TIME_SEARCH, &mut estimate, &mut duration, None).is_none());
    }
}
