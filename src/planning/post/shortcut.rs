//! Shortcutting judged at the timing the plan runs (the cycle-time objective's first stage): a planner's path
//! loses nodes, one at a time, while the trajectory through the rest stays valid and gets faster. RRT* edges are
//! costed at the speed limits, blind to accelerations and to the spline the path becomes; here each candidate is
//! the real thing, timed.

/// Timings one shortening may try (each a speed-limited time-optimal timing, ~5 ms): a 48-waypoint seed path gets
/// this many, not 48².
pub const MAX_TRIES: usize = 60;

/// `nodes` with interior nodes dropped while `duration` (`None`: the candidate is invalid) drops, first and last
/// kept; at most `max_tries` calls of `duration`. `nodes` itself where its own duration is `None`.
pub fn drop_nodes(
    nodes: &[Vec<f64>],
    duration: &mut dyn FnMut(&[Vec<f64>]) -> Option<f64>,
    max_tries: usize,
) -> Vec<Vec<f64>> {
    let mut best = nodes.to_vec();
    let Some(mut best_duration) = duration(&best) else {
        return best;
    };
    let mut tries = 1;
    'rounds: while best.len() > 2 {
        for drop in 1..best.len() - 1 {
            if tries >= max_tries {
                break 'rounds;
            }
            let mut candidate = best.clone();
            candidate.remove(drop);
            tries += 1;
            if let Some(d) = duration(&candidate).filter(|d| *d < best_duration) {
                (best, best_duration) = (candidate, d);
                continue 'rounds;
            }
        }
        break;
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Polyline length in 1-D.
    fn length(nodes: &[Vec<f64>]) -> f64 {
        nodes.windows(2).map(|w| (w[1][0] - w[0][0]).abs()).sum()
    }

    #[test]
    fn nodes_go_while_the_duration_drops_and_the_candidate_is_valid() {
        let path: Vec<Vec<f64>> = [0.0, 2.0, 1.0, 3.0, 2.5, 4.0].iter().map(|v| vec![*v]).collect();
        let mut duration = |n: &[Vec<f64>]| Some(length(n));
        let short = drop_nodes(&path, &mut duration, 100);
        assert_eq!(length(&short), 4.0, "{short:?}");
        assert_eq!((short.first(), short.last()), (path.first(), path.last()));
        // A door at 3.0: a candidate without it is invalid (in collision).
        let mut door = |n: &[Vec<f64>]| n.contains(&vec![3.0]).then(|| length(n));
        let kept = drop_nodes(&path, &mut door, 100);
        assert!(kept.contains(&vec![3.0]), "{kept:?}");
        assert!(length(&kept) < length(&path));
    }

    #[test]
    fn the_try_budget_is_kept_and_an_invalid_input_is_returned_as_it_is() {
        let path: Vec<Vec<f64>> = (0..48).map(|i| vec![(i % 3) as f64]).collect();
        let mut calls = 0;
        let mut duration = |n: &[Vec<f64>]| {
            calls += 1;
            Some(length(n))
        };
        drop_nodes(&path, &mut duration, 10);
        assert_eq!(calls, 10);
        let mut invalid = |_: &[Vec<f64>]| None;
        assert_eq!(drop_nodes(&path, &mut invalid, 10), path);
    }
}
