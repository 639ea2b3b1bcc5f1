//! Search on a cost that only a timing can measure, where a gradient descent stalls: the cumulative RM of a
//! time-optimally timed path whose duration must stay within an allowance. Its optimum lies on that bound, the
//! coarse timing grid makes finite-difference gradients ragged, and the descents of [`super::bump_descent`]
//! stop there (BENCHMARKS.md, issue 17). This is the covariance-matrix adaptation evolution strategy (CMA-ES,
//! with the default parameters of Hansen, "The CMA Evolution Strategy: A Tutorial", 2016) over the same bump
//! amplitudes, plus, where the goal is a tip position, a smooth ramp per joint that moves the last waypoint, which
//! the caller's projection puts back on the goal. Samples are costed by the caller's cheap estimate (which
//! carries its own penalties); every few generations the best so far is checked and costed in full, and kept or
//! not, with halvings back towards the last kept one where it fails. Deterministic: a seeded generator. Written
//! here rather than taken from the `cmaes` crate, which would bring second copies of nalgebra and rand.

use nalgebra::{DMatrix, DVector};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::planning::post::bump_descent::{hat, Costs};

/// How a search runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CmaSearch {
    /// Interior bumps per joint.
    pub bumps: usize,
    /// Generations at most (each of `4 + ⌊3 ln d⌋` samples, d the number of amplitudes).
    pub generations: usize,
    /// The first step size (rad).
    pub sigma: f64,
    /// Generations between full checks of the best sample so far.
    pub check_every: usize,
    pub seed: u64,
}

/// Moves a last waypoint back onto the goal in place; false where it cannot.
pub type GoalProjection<'a> = dyn FnMut(&mut [f64]) -> bool + 'a;

/// Halvings towards the last kept amplitudes of a best sample that fails its full check.
const HALVINGS: usize = 2;
/// The search ends when its steps are below this (rad).
const MIN_STEP: f64 = 1e-6;

/// Amplitudes to waypoints: bumps over `at` on the interior waypoints and, with a goal projection, a ramp on all
/// but the start whose end is put back on the goal (its correction spread along the same ramp).
struct Basis<'p, 'g> {
    positions: &'p [Vec<f64>],
    at: &'p [f64],
    bumps: usize,
    goal: Option<&'p mut GoalProjection<'g>>,
}

impl Basis<'_, '_> {
    fn dims(&self) -> usize {
        let n = self.positions[0].len();
        n * self.bumps + if self.goal.is_some() { n } else { 0 }
    }

    /// Smoothstep from 0 at the start to 1 at the end: the ramp moves the ends' neighbours least.
    fn ramp(u: f64) -> f64 {
        u * u * (3.0 - 2.0 * u)
    }

    fn waypoints(&mut self, x: &DVector<f64>) -> Option<Vec<Vec<f64>>> {
        let (count, n) = (self.positions.len(), self.positions[0].len());
        let mut q = self.positions.to_vec();
        for k in 1..count {
            let u = self.at[k];
            if k + 1 < count {
                for c in 0..self.bumps {
                    let w = hat(c, self.bumps, u);
                    if w > 0.0 {
                        q[k].iter_mut().zip(x.rows(c * n, n).iter()).for_each(|(v, a)| *v += w * a);
                    }
                }
            }
            if self.goal.is_some() {
                let r = Self::ramp(u);
                q[k].iter_mut().zip(x.rows(self.bumps * n, n).iter()).for_each(|(v, a)| *v += r * a);
            }
        }
        if let Some(project) = self.goal.as_mut() {
            let mut last = q[count - 1].clone();
            if !project(&mut last) {
                return None;
            }
            let correction: Vec<f64> = last.iter().zip(&q[count - 1]).map(|(a, b)| a - b).collect();
            for k in 1..count {
                let r = Self::ramp(self.at[k]);
                q[k].iter_mut().zip(&correction).for_each(|(v, c)| *v += r * c);
            }
            q[count - 1] = last;
        }
        Some(q)
    }
}

/// Search from `positions` (whose bumps are hats over `at`, as in [`super::bump_descent::descend`]); `goal`
/// (where the goal is a tip position) lets the last waypoint move and puts it back. Returns the number of
/// candidates `costs` accepted (the best lies with it).
pub fn search(
    positions: &[Vec<f64>],
    at: &[f64],
    settings: &CmaSearch,
    costs: &mut dyn Costs,
    goal: Option<&mut GoalProjection<'_>>,
) -> usize {
    let count = positions.len();
    if count < 3 || at.len() != count || settings.bumps == 0 || settings.generations == 0 {
        return 0;
    }
    let mut basis = Basis { positions, at, bumps: settings.bumps, goal };
    let dims = basis.dims();
    let d = dims as f64;
    // Population, recombination weights and adaptation rates: the tutorial's defaults.
    let lambda = 4 + (3.0 * d.ln()).floor() as usize;
    let mu = lambda / 2;
    let raw: Vec<f64> = (0..mu).map(|i| (mu as f64 + 0.5).ln() - ((i + 1) as f64).ln()).collect();
    let total: f64 = raw.iter().sum();
    let weights: Vec<f64> = raw.iter().map(|w| w / total).collect();
    let mu_eff = 1.0 / weights.iter().map(|w| w * w).sum::<f64>();
    let cc = (4.0 + mu_eff / d) / (d + 4.0 + 2.0 * mu_eff / d);
    let cs = (mu_eff + 2.0) / (d + mu_eff + 5.0);
    let c1 = 2.0 / ((d + 1.3).powi(2) + mu_eff);
    let cmu = (1.0 - c1).min(2.0 * (mu_eff - 2.0 + 1.0 / mu_eff) / ((d + 2.0).powi(2) + mu_eff));
    let damps = 1.0 + 2.0 * (((mu_eff - 1.0) / (d + 1.0)).sqrt() - 1.0).max(0.0) + cs;
    let chi_n = d.sqrt() * (1.0 - 1.0 / (4.0 * d) + 1.0 / (21.0 * d * d));

    let cost_of = |basis: &mut Basis, costs: &mut dyn Costs, x: &DVector<f64>| -> f64 {
        basis.waypoints(x).and_then(|q| costs.estimate(&q)).filter(|c| !c.is_nan()).unwrap_or(f64::INFINITY)
    };
    let start_cost = cost_of(&mut basis, costs, &DVector::zeros(dims));
    if !start_cost.is_finite() {
        return 0;
    }
    let mut rng = ChaCha8Rng::seed_from_u64(settings.seed);
    let (mut mean, mut sigma) = (DVector::<f64>::zeros(dims), settings.sigma);
    let mut covariance = DMatrix::<f64>::identity(dims, dims);
    let (mut path_c, mut path_s) = (DVector::<f64>::zeros(dims), DVector::<f64>::zeros(dims));
    // The best sample by estimate, the estimate last checked in full, and the amplitudes last kept.
    let (mut best, mut best_cost) = (DVector::<f64>::zeros(dims), start_cost);
    let (mut checked_cost, mut kept_x, mut kept) = (start_cost, DVector::<f64>::zeros(dims), 0);
    let mut samples: Vec<(f64, DVector<f64>)> = Vec::with_capacity(lambda);
    for generation in 0..settings.generations {
        let eigen = covariance.clone().symmetric_eigen();
        let scales = eigen.eigenvalues.map(|v| v.max(1e-300).sqrt());
        samples.clear();
        for _ in 0..lambda {
            let z = DVector::<f64>::from_fn(dims, |_, _| StandardNormal.sample(&mut rng));
            let y = &eigen.eigenvectors * z.component_mul(&scales);
            let cost = cost_of(&mut basis, costs, &(&mean + &y * sigma));
            samples.push((cost, y));
        }
        samples.sort_by(|a, b| a.0.total_cmp(&b.0));
        if samples[0].0 < best_cost {
            (best, best_cost) = (&mean + &samples[0].1 * sigma, samples[0].0);
        }
        let step: DVector<f64> = samples.iter().zip(&weights).fold(DVector::zeros(dims), |s, ((_, y), w)| s + y * *w);
        mean += &step * sigma;
        let whitened = &eigen.eigenvectors * (eigen.eigenvectors.transpose() * &step).component_div(&scales);
        path_s = &path_s * (1.0 - cs) + whitened * (cs * (2.0 - cs) * mu_eff).sqrt();
        let norm_s = path_s.norm() / (1.0 - (1.0 - cs).powi(2 * (generation as i32 + 1))).sqrt();
        // Hansen's h_σ = 0: the step-size path is long (σ is growing fast), and the rank-one path pauses.
        let sigma_rising = norm_s / chi_n >= 1.4 + 2.0 / (d + 1.0);
        path_c = &path_c * (1.0 - cc)
            + if sigma_rising { DVector::zeros(dims) } else { &step * (cc * (2.0 - cc) * mu_eff).sqrt() };
        let rank_mu =
            samples.iter().zip(&weights).fold(DMatrix::zeros(dims, dims), |m, ((_, y), w)| m + y * y.transpose() * *w);
        let correction = if sigma_rising { c1 * cc * (2.0 - cc) } else { 0.0 };
        covariance = &covariance * (1.0 - c1 - cmu + correction) + &path_c * path_c.transpose() * c1 + rank_mu * cmu;
        sigma *= ((cs / damps) * (path_s.norm() / chi_n - 1.0)).exp();
        let last = generation + 1 == settings.generations
            || sigma * covariance.diagonal().amax().sqrt() < MIN_STEP
            || !sigma.is_finite();
        if ((generation + 1) % settings.check_every.max(1) == 0 || last) && best_cost < checked_cost {
            checked_cost = best_cost;
            let mut trial = best.clone();
            for _ in 0..=HALVINGS {
                if basis.waypoints(&trial).is_some_and(|q| costs.accept(&q)) {
                    (kept_x, kept) = (trial, kept + 1);
                    break;
                }
                trial = (&trial + &kept_x) * 0.5;
            }
        }
        if last {
            break;
        }
    }
    kept
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planning::post::bump_descent::{index_parameters, Bowl};

    fn line(count: usize) -> Vec<Vec<f64>> {
        (0..count).map(|k| vec![k as f64 / (count - 1) as f64, 0.0]).collect()
    }

    const SETTINGS: CmaSearch = CmaSearch { bumps: 4, generations: 150, sigma: 0.02, check_every: 10, seed: 7 };

    #[test]
    fn the_search_lowers_a_smooth_cost_keeps_the_ends_and_repeats_itself() {
        let from = line(21);
        let target: Vec<Vec<f64>> =
            from.iter().map(|q| vec![q[0], 0.1 * (std::f64::consts::PI * q[0]).sin()]).collect();
        let mut bowl = Bowl::new(target.clone(), &from);
        let before = bowl.best;
        let kept = search(&from, &index_parameters(21), &SETTINGS, &mut bowl, None);
        assert!(kept >= 2, "{kept}");
        // Four hats reproduce the sine bump to a few percent of its cost.
        assert!(bowl.best < 0.05 * before, "{} against {before}", bowl.best);
        assert_eq!((bowl.best_q[0].clone(), bowl.best_q[20].clone()), (from[0].clone(), from[20].clone()));
        let mut again = Bowl::new(target, &from);
        search(&from, &index_parameters(21), &SETTINGS, &mut again, None);
        assert_eq!(again.best_q, bowl.best_q);
    }

    #[test]
    fn with_a_goal_projection_the_last_waypoint_moves_and_stays_on_the_goal() {
        // The "goal" fixes joint 0 of the last waypoint at 1; the cost wants joint 1 at 0.3 there.
        let from = line(21);
        let target: Vec<Vec<f64>> = from.iter().map(|q| vec![q[0], 0.3 * q[0]]).collect();
        let mut bowl = Bowl::new(target, &from);
        let mut project = |q: &mut [f64]| {
            q[0] = 1.0;
            true
        };
        let kept = search(&from, &index_parameters(21), &SETTINGS, &mut bowl, Some(&mut project));
        assert!(kept >= 1);
        let last = bowl.best_q.last().unwrap();
        assert_eq!(last[0], 1.0);
        assert!((last[1] - 0.3).abs() < 0.05, "{last:?}");
        assert_eq!(bowl.best_q[0], from[0]);
        // Without the projection the last waypoint stays.
        let mut fixed = Bowl::new(bowl.target.clone(), &from);
        search(&from, &index_parameters(21), &SETTINGS, &mut fixed, None);
        assert_eq!(fixed.best_q.last(), from.last());
    }

    #[test]
    fn a_best_that_fails_its_full_check_is_not_kept() {
        let from = line(21);
        let target: Vec<Vec<f64>> = from.iter().map(|q| vec![q[0], 0.2]).collect();
        let mut bowl = Bowl::new(target, &from);
        bowl.reject_beyond = 0.05;
        search(&from, &index_parameters(21), &SETTINGS, &mut bowl, None);
        assert!(bowl.checks > 0);
        assert!(bowl.best_q[10][1] <= 0.05, "{:?}", bowl.best_q[10]);
        // Halving back from rejected samples still finds kept ones below the bound.
        assert!(bowl.best < Bowl::new(bowl.target.clone(), &from).best);
    }

    #[test]
    fn nothing_is_accepted_at_a_minimum_or_without_interior_waypoints() {
        let from = line(5);
        let mut bowl = Bowl::new(from.clone(), &from);
        assert_eq!(search(&from, &index_parameters(5), &SETTINGS, &mut bowl, None), 0);
        assert_eq!(bowl.checks, 0);
        assert_eq!(search(&from[..2], &index_parameters(2), &SETTINGS, &mut bowl, None), 0);
    }
}
