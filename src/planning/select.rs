//! The choice among a planner's routes, once, after each was post-processed and evaluated: the best cumulative
//! RM in the task's sense (the paper's metric), the first on a tie; a route whose post-processing failed is out.

use crate::error::{Error, Result};
use crate::objective::RmSense;

/// The index of the best of `scores` (cumulative RM; `None` where that route failed), or `None` where all failed.
pub fn best_route(scores: &[Option<f64>], sense: RmSense) -> Option<usize> {
    let better = |a: f64, b: f64| match sense {
        RmSense::Minimize => a < b,
        RmSense::Maximize => a > b,
    };
    let mut best: Option<(usize, f64)> = None;
    for (i, score) in scores.iter().enumerate() {
        if let Some(score) = *score {
            if best.is_none_or(|(_, b)| better(score, b)) {
                best = Some((i, score));
            }
        }
    }
    best.map(|(i, _)| i)
}

/// The best of `outcomes` by `score`, with its index; where all failed, the first route's error.
pub fn select<T>(outcomes: Vec<Result<T>>, score: impl Fn(&T) -> f64, sense: RmSense) -> Result<(usize, T)> {
    let scores: Vec<Option<f64>> = outcomes.iter().map(|o| o.as_ref().ok().map(&score)).collect();
    let chosen = best_route(&scores, sense);
    let mut first_error = None;
    for (i, outcome) in outcomes.into_iter().enumerate() {
        match outcome {
            Ok(value) if Some(i) == chosen => return Ok((i, value)),
            Err(e) if first_error.is_none() => first_error = Some(e),
            _ => {}
        }
    }
    Err(first_error.unwrap_or_else(|| Error::Invalid("the planner gave no route".into())))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_best_route_wins_and_the_first_on_a_tie() {
        assert_eq!(best_route(&[Some(3.0), Some(2.0), Some(2.5)], RmSense::Minimize), Some(1));
        assert_eq!(best_route(&[Some(3.0), Some(2.0), Some(2.5)], RmSense::Maximize), Some(0));
        assert_eq!(best_route(&[Some(2.0), Some(2.0)], RmSense::Minimize), Some(0));
        assert_eq!(best_route(&[None, Some(5.0)], RmSense::Minimize), Some(1));
        assert_eq!(best_route(&[None, None], RmSense::Minimize), None);
        // NaN never beats a number.
        assert_eq!(best_route(&[Some(1.0), Some(f64::NAN)], RmSense::Minimize), Some(0));
    }

    #[test]
    fn failed_routes_are_out_and_the_first_error_is_kept() {
        let outcomes: Vec<Result<f64>> = vec![Err(Error::Invalid("first".into())), Ok(4.0)];
        assert_eq!(select(outcomes, |v| *v, RmSense::Minimize).unwrap(), (1, 4.0));
        let outcomes: Vec<Result<f64>> =
            vec![Err(Error::Invalid("first".into())), Err(Error::Invalid("second".into()))];
        assert_eq!(select(outcomes, |v| *v, RmSense::Minimize).unwrap_err().to_string(), "first");
    }
}
