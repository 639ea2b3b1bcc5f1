//! Descent on a cost that only a timing can measure (the cumulative RM or the duration of a trajectory as the
//! robot runs it): gradients by finite differences in a few smooth bumps per joint (hat functions over the
//! waypoints, zero at the start and the last), each probe costed by a cheap estimate, each step checked and costed
//! in full by the caller, who keeps it or not. The start and the last waypoint stay. Deterministic.

use nalgebra::{DMatrix, DVector};

/// How a descent moves.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BumpDescent {
    /// Interior bumps per joint.
    pub bumps: usize,
    /// Gradient steps at most.
    pub iterations: usize,
    /// The finite-difference probe (rad).
    pub probe: f64,
    /// The first step (rad, the largest entry); it grows by half after a kept step.
    pub step: f64,
    /// Halvings of a rejected step before the descent stops.
    pub halvings: usize,
    /// Steps along the BFGS estimate of the Newton direction after the first (otherwise steepest descent): the
    /// duration's valley is narrow across the path and long along it, where steepest steps zigzag.
    pub quasi_newton: bool,
}

/// What a descent minimises.
pub trait Costs {
    /// The estimated cost of the waypoints `q` (`None`: it cannot be costed; the probe counts as no change).
    fn estimate(&mut self, q: &[Vec<f64>]) -> Option<f64>;
    /// Whether `q`, checked and costed in full, beats the best so far — and is kept as that.
    fn accept(&mut self, q: &[Vec<f64>]) -> bool;
}

/// Where along a path each of `positions` lies, 0 at the first and 1 at the last: by joint-space arc length
/// (by index where the path has no length). A bump over the waypoints' indices moves the waypoints that a
/// rest-to-rest timing crowds near the ends much farther per radian of path than the rest, and kinks the path
/// there: every such step makes it longer.
pub fn arc_length_parameters(positions: &[Vec<f64>]) -> Vec<f64> {
    let mut at = vec![0.0; positions.len()];
    for k in 1..positions.len() {
        let step: f64 = positions[k].iter().zip(&positions[k - 1]).map(|(a, b)| (a - b).powi(2)).sum::<f64>().sqrt();
        at[k] = at[k - 1] + step;
    }
    let length = at.last().copied().unwrap_or(0.0);
    if length > 0.0 && length.is_finite() {
        at.iter_mut().for_each(|u| *u /= length);
    } else {
        let last = positions.len().saturating_sub(1).max(1) as f64;
        at.iter_mut().enumerate().for_each(|(k, u)| *u = k as f64 / last);
    }
    at
}

/// Index parameters: waypoint k of `count` at k / (count − 1).
pub fn index_parameters(count: usize) -> Vec<f64> {
    let last = count.saturating_sub(1).max(1) as f64;
    (0..count).map(|k| k as f64 / last).collect()
}

/// The weight of interior bump `c` of `bumps` at `u` (0 to 1 along the path): hats of width `2 / (bumps + 1)`,
/// zero at both ends, summing to 1 between the first and the last bump's peak.
pub fn hat(c: usize, bumps: usize, u: f64) -> f64 {
    let width = 1.0 / (bumps + 1) as f64;
    (1.0 - (u - (c + 1) as f64 * width).abs() / width).max(0.0)
}

/// Descend from `positions`, whose bumps are hats over `at` (each waypoint's place along the path, 0 to 1:
/// [`arc_length_parameters`] or [`index_parameters`]); returns the number of steps `costs` accepted (the best
/// lies with it).
pub fn descend(positions: &[Vec<f64>], at: &[f64], settings: &BumpDescent, costs: &mut dyn Costs) -> usize {
    let count = positions.len();
    if count < 3 || settings.bumps == 0 || at.len() != count {
        return 0;
    }
    let n = positions[0].len();
    let bumps = settings.bumps;
    let bump = |c: usize, k: usize| hat(c, bumps, at[k]);
    let moved = |base: &[Vec<f64>], direction: &[Vec<f64>], scale: f64| -> Vec<Vec<f64>> {
        let mut q = base.to_vec();
        for (k, qk) in q.iter_mut().enumerate().take(count - 1).skip(1) {
            for (c, along) in direction.iter().enumerate() {
                let w = bump(c, k);
                if w > 0.0 {
                    for j in 0..n {
                        qk[j] += scale * w * along[j];
                    }
                }
            }
        }
        q
    };
    let dims = bumps * n;
    let as_rows = |v: &DVector<f64>| -> Vec<Vec<f64>> {
        (0..bumps).map(|c| v.rows(c * n, n).iter().copied().collect()).collect()
    };
    // x: the bump amplitudes of the best waypoints so far, from `positions`.
    let mut x = DVector::<f64>::zeros(dims);
    let gradient_at = |costs: &mut dyn Costs, base: &[Vec<f64>]| -> Option<DVector<f64>> {
        let at_base = costs.estimate(base)?;
        let mut gradient = DVector::<f64>::zeros(dims);
        for e in 0..dims {
            let mut unit = vec![vec![0.0; n]; bumps];
            unit[e / n][e % n] = 1.0;
            if let Some(cost) = costs.estimate(&moved(base, &unit, settings.probe)) {
                gradient[e] = (cost - at_base) / settings.probe;
            }
        }
        Some(gradient)
    };
    let Some(mut gradient) = gradient_at(costs, positions) else { return 0 };
    // The inverse Hessian's estimate (BFGS); None: steepest descent with a step that grows after a kept one.
    let mut inverse_hessian: Option<DMatrix<f64>> = None;
    let (mut step, mut kept) = (settings.step, 0);
    for _ in 0..settings.iterations {
        let largest = gradient.amax();
        if !(largest > 0.0 && largest.is_finite()) {
            break;
        }
        let (direction, mut scale) = match &inverse_hessian {
            Some(h) => (-(h * &gradient), 1.0),
            None => (-&gradient / largest, step),
        };
        let mut accepted = None;
        for _ in 0..=settings.halvings {
            let trial = &x + &direction * scale;
            let candidate = moved(positions, &as_rows(&trial), 1.0);
            if costs.accept(&candidate) {
                accepted = Some((trial, candidate));
                break;
            }
            scale *= 0.5;
        }
        let Some((trial, candidate)) = accepted else {
            // A curvature estimate that leads nowhere is dropped for a steepest step; a failed steepest step ends.
            if inverse_hessian.take().is_some() {
                continue;
            }
            break;
        };
        kept += 1;
        let Some(next) = gradient_at(costs, &candidate) else { break };
        if settings.quasi_newton {
            let (moved_by, change) = (&trial - &x, &next - &gradient);
            let curvature = moved_by.dot(&change);
            if curvature > 1e-12 * moved_by.norm() * change.norm() {
                let rho = 1.0 / curvature;
                let h = inverse_hessian.take().unwrap_or_else(|| {
                    // The first estimate: the scale of the step just taken (Nocedal and Wright, eq. 6.20).
                    DMatrix::identity(dims, dims) * (curvature / change.norm_squared())
                });
                let left = DMatrix::identity(dims, dims) - &moved_by * change.transpose() * rho;
                inverse_hessian = Some(&left * h * left.transpose() + &moved_by * moved_by.transpose() * rho);
            }
        } else {
            step = scale * 1.5;
        }
        (x, gradient) = (trial, next);
    }
    kept
}

/// A cost for the searches' tests: a bowl around `target`, accepted where lower than the best and, with
/// `reject_beyond`, where the middle waypoint's joint 1 stays at most that (a full check the estimate does not know).
#[cfg(test)]
pub(crate) struct Bowl {
    pub target: Vec<Vec<f64>>,
    pub best: f64,
    pub best_q: Vec<Vec<f64>>,
    pub reject_beyond: f64,
    /// Estimates and full checks asked for.
    pub calls: usize,
    pub checks: usize,
}

#[cfg(test)]
impl Bowl {
    /// The bowl around `target`, its best so far `from`.
    pub fn new(target: Vec<Vec<f64>>, from: &[Vec<f64>]) -> Bowl {
        let mut bowl =
            Bowl { target, best: 0.0, best_q: from.to_vec(), reject_beyond: f64::INFINITY, calls: 0, checks: 0 };
        bowl.best = bowl.cost(from);
        bowl
    }

    pub fn cost(&self, q: &[Vec<f64>]) -> f64 {
        q.iter().zip(&self.target).map(|(a, b)| a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>()).sum()
    }
}

#[cfg(test)]
impl Costs for Bowl {
    fn estimate(&mut self, q: &[Vec<f64>]) -> Option<f64> {
        self.calls += 1;
        Some(self.cost(q))
    }
    fn accept(&mut self, q: &[Vec<f64>]) -> bool {
        self.checks += 1;
        let cost = self.cost(q);
        let fits = cost < self.best && q[q.len() / 2][1] <= self.reject_beyond;
        fits.then(|| (self.best, self.best_q) = (cost, q.to_vec())).is_some()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_descent_lowers_a_smooth_cost_and_keeps_the_ends() {
        // A straight line in 2 joints; the cost pulls the middle towards a bump of 0.1 rad.
        let line: Vec<Vec<f64>> = (0..21).map(|k| vec![k as f64 / 20.0, 0.0]).collect();
        let target: Vec<Vec<f64>> =
            line.iter().map(|q| vec![q[0], 0.1 * (std::f64::consts::PI * q[0]).sin()]).collect();
        let mut bowl = Bowl::new(target, &line);
        let before = bowl.best;
        let settings =
            BumpDescent { bumps: 4, iterations: 8, probe: 1e-4, step: 0.05, halvings: 3, quasi_newton: false };
        let kept = descend(&line, &index_parameters(21), &settings, &mut bowl);
        assert!(kept >= 2, "{kept}");
        assert!(bowl.best < 0.5 * before, "{} against {before}", bowl.best);
        assert_eq!((bowl.best_q[0].clone(), bowl.best_q[20].clone()), (line[0].clone(), line[20].clone()));
        // One estimate at the base and one per bump and joint, each iteration.
        assert!(bowl.calls <= 8 * (1 + 4 * 2), "{}", bowl.calls);
    }

    #[test]
    fn nothing_is_accepted_at_a_minimum_or_without_interior_waypoints() {
        let line: Vec<Vec<f64>> = (0..5).map(|k| vec![k as f64]).collect();
        let mut bowl = Bowl::new(line.clone(), &line);
        let settings = BumpDescent { bumps: 3, iterations: 5, probe: 1e-3, step: 0.1, halvings: 2, quasi_newton: true };
        assert_eq!(descend(&line, &arc_length_parameters(&line), &settings, &mut bowl), 0);
        assert_eq!(descend(&line[..2], &index_parameters(2), &settings, &mut bowl), 0);
    }
}
