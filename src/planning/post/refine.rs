//! RM-aware refinement of a timed trajectory: the last step of the pipeline, for every planner (`--refine`).
//!
//! The planners optimise their own costs (RRT*'s path cost, the diffusion guidance), not the paper's metric. This
//! step lowers the metric itself, the cumulative RM over the output waypoints, together with their smoothness:
//!
//! `F(Q) = Σ_k m_u(q_k) + w Σ_k ‖Δ³q_k‖² / Δt⁵`
//!
//! (to maximise, the first sum is the mobility `Σ_k 1/m_u(q_k)`, which stays bounded where `m_u` grows without
//! bound towards a singularity, so the descent does not run into one) where the second sum is the trajectory's summed squared jerk ([`crate::metrics::summed_squared_jerk`])
//! at the fixed, uniform waypoint times. It is a projected-gradient descent with backtracking on the waypoints
//! 1…N−1 (the start is fixed): the RM gradient is the core's closed-form `∂m_u/∂q`, the jerk gradient is linear,
//! and the last waypoint moves only in the nullspace of its tip Jacobian, followed by a Gauss–Newton step back
//! onto the goal. A step is accepted only when `F` falls, the cumulative RM does not get worse, and the new
//! waypoints keep every limit the output states:
//! - joint position limits;
//! - joint speeds and accelerations between waypoints (the same finite differences as
//!   [`crate::metrics::limit_ratios`], at rest at both ends) within the timing limits;
//! - the tip within the goal tolerance and no farther from the goal than before (or than the IK tolerance);
//! - a distance from singularities: the smallest singular value of the tip's linear Jacobian stays above a
//!   margin (or the trajectory's own least value), and RM below the cap of `RmOptions` — when maximising, below
//!   the robot's 99th percentile of RM over its joint space (or the trajectory's own highest) — since RM grows
//!   without bound towards a singularity;
//! - every waypoint and the straight joint motion between consecutive waypoints collision-free (the caller's
//!   validity check, at most `check_resolution` apart).
//!
//! Waypoints that break a constraint are held for that iteration and the step is tried again; otherwise it is
//! halved. Starting from a trajectory that keeps those limits, every accepted step keeps them, so the result does
//! too; a trajectory where no step lowers `F` comes back unchanged. Deterministic: no randomness.

use std::collections::HashMap;

use nalgebra::{Cholesky, DMatrix, DVector, Dyn, Matrix3, Vector3};
use serde::Serialize;

use crate::error::{Error, Result};
use crate::kinematics::{forward_kinematics, point_jacobian, point_position};
use crate::metrics::summed_squared_jerk;
use crate::objective::{RmNormalization, RmSense};
use crate::planning::post::bump_descent::{self, Costs};
use crate::planning::post::cma_search::{self, CmaSearch, GoalProjection};
use crate::planning::post::goal_projection::{goal_bound, GoalProjector, DAMPING};
use crate::planning::post::timing::{TimedTrajectory, TimingLimits};
use crate::reflected_mass::{reflected_mass, reflected_mass_gradient, RmOptions};
use crate::robot::RobotModel;
use crate::workspace::Workspace;

/// Waypoints smoothed, checked and timed in full, with what that timing also gives (its report and motion).
pub type Retime<'a, T> = dyn FnMut(&[Vec<f64>]) -> Result<(TimedTrajectory, T)> + 'a;
/// Waypoints timed unchecked on a coarse grid: a probe's estimate.
pub type Estimate<'a> = dyn FnMut(&[Vec<f64>]) -> Result<TimedTrajectory> + 'a;
/// The best trajectory so far, what its timing gave, and its score.
type Best<T> = (TimedTrajectory, Option<T>, Score);

/// What refinement optimises and keeps.
#[derive(Clone, Debug)]
pub struct RefineSettings {
    /// Unit RM direction (base axes).
    pub direction: Vector3<f64>,
    pub sense: RmSense,
    pub goal: Vector3<f64>,
    /// The tip of the last waypoint stays within this distance of `goal` (m).
    pub goal_tolerance: f64,
    /// `w`: kg of cumulative RM per rad²/s⁵ of summed squared jerk.
    pub smoothness_weight: f64,
    pub max_iterations: usize,
    /// The largest joint-space distance between two validity checks along a motion.
    pub check_resolution: f64,
    /// Keep the joint speeds and accelerations between waypoints within the limits at the fixed times, and let
    /// waypoints slide along the path (a fixed timing: the trapezoid). Off, steps only change the path's shape
    /// (they are normal to it) and the limits are left to the re-timing that follows ([`refine_retimed`]).
    pub fixed_timing: bool,
    /// The time step the smoothness term is measured at (s); `None`: the trajectory's own. Re-timed rounds
    /// keep the first round's, so that the term measures the path's shape the same way in every round.
    pub smoothness_dt: Option<f64>,
    /// Hold the last waypoint as it is (a pose or joint goal, which the goal step would not keep).
    pub hold_goal: bool,
    /// At time-optimal timing ([`refine_retimed`]): the refined plan may take this much longer (relative) than
    /// the input.
    pub max_slowdown: f64,
    /// Generations of the last search ([`polish`]).
    pub search_generations: usize,
}

impl RefineSettings {
    /// The jerk weight: the planners' trajectories on the paper task carry ~250–2000 rad²/s⁵ against ~21 kg of
    /// cumulative RM, so jerk starts at 1–10% of the objective. Measured there (BENCHMARKS.md), 1e-3 lowers both;
    /// 1e-4 lets clik-rm's jerk grow.
    pub const DEFAULT_SMOOTHNESS_WEIGHT: f64 = 1e-3;
    /// Measured on the paper task: 100 iterations take 40–120 ms, and most plans converge before.
    pub const DEFAULT_MAX_ITERATIONS: usize = 100;
    /// A refined plan may take 25% longer than its input at time-optimal timing: RM is not to be bought with
    /// much cycle time. The refined plans of Table I use all of it (BENCHMARKS.md, issue 17).
    pub const DEFAULT_MAX_SLOWDOWN: f64 = 0.25;
    /// The last search's generations (its time: ~1.5 s of the ~1.8 s a refinement takes on the paper task).
    pub const DEFAULT_SEARCH_GENERATIONS: usize = SEARCH.generations;

    pub fn new(direction: Vector3<f64>, sense: RmSense, goal: Vector3<f64>, goal_tolerance: f64) -> RefineSettings {
        RefineSettings {
            direction,
            sense,
            goal,
            goal_tolerance,
            smoothness_weight: Self::DEFAULT_SMOOTHNESS_WEIGHT,
            max_iterations: Self::DEFAULT_MAX_ITERATIONS,
            check_resolution: crate::collision::OUTPUT_RESOLUTION,
            fixed_timing: true,
            smoothness_dt: None,
            hold_goal: false,
            max_slowdown: Self::DEFAULT_MAX_SLOWDOWN,
            search_generations: Self::DEFAULT_SEARCH_GENERATIONS,
        }
    }
}

/// Before and after.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct RefineReport {
    pub iterations: usize,
    pub accepted_steps: usize,
    pub cumulative_rm_before: f64,
    pub cumulative_rm_after: f64,
    pub summed_squared_jerk_before: f64,
    pub summed_squared_jerk_after: f64,
    pub goal_error_before_m: f64,
    pub goal_error_after_m: f64,
    pub time_s: f64,
}

/// The largest step (rad, any joint of any waypoint) of a first trial, and after successful steps.
const INITIAL_STEP: f64 = 0.05;
/// A gradient below this everywhere (kg/rad) counts as stationary.
const GRADIENT_TOLERANCE: f64 = 1e-9;
/// Steps below this (rad) count as converged.
const MIN_STEP: f64 = 1e-7;
/// Rounds of holding offending waypoints before a step is halved.
const HOLD_ROUNDS: usize = 8;
/// Refined waypoints keep the tip's linear Jacobian's smallest singular value at least this (m/rad), or what
/// the trajectory had where that is less. The UR5 is at about 0.3 in the middle of its workspace.
const SINGULARITY_MARGIN: f64 = 0.05;

/// A refined copy of `trajectory` (waypoints uniform in time, as `smooth_and_time` gives them, within `limits`);
/// `is_valid` checks one configuration for collisions.
pub fn refine(
    model: &RobotModel,
    trajectory: &TimedTrajectory,
    limits: &TimingLimits,
    settings: &RefineSettings,
    is_valid: &mut dyn FnMut(&[f64]) -> bool,
) -> Result<(TimedTrajectory, RefineReport)> {
    let t0 = std::time::Instant::now();
    let mut refiner = Refiner::new(model, trajectory, limits, settings)?;
    let before = refiner.evaluate_start()?;
    let jerk_before = summed_squared_jerk(&trajectory.times, &trajectory.positions);
    let error_before = refiner.goal_error(trajectory.positions.last().unwrap());
    let goal_bound = goal_bound(settings.goal_tolerance, error_before);
    refiner.keep_singularity_distance(&trajectory.positions);
    if settings.sense == RmSense::Maximize {
        // Maximising, RM may rise to what the robot reaches at its 99th percentile over the joint space (or the
        // trajectory's own highest), not into the near-singular values that only a singularity gives.
        let mobility = RmNormalization::estimate(
            model,
            &settings.direction,
            &model.tip_point(),
            RmSense::Maximize,
            &refiner.options,
        )?;
        let highest = before.rm_values_max;
        refiner.rm_ceiling = (1.0 / mobility.offset).max(highest);
    }
    let (iterations, accepted, after) = refiner.descend(before, goal_bound, is_valid)?;
    let positions = std::mem::take(&mut refiner.positions);
    let refined = TimedTrajectory { times: trajectory.times.clone(), positions };
    let report = RefineReport {
        iterations,
        accepted_steps: accepted,
        cumulative_rm_before: before.rm,
        cumulative_rm_after: after.rm,
        summed_squared_jerk_before: jerk_before,
        summed_squared_jerk_after: summed_squared_jerk(&refined.times, &refined.positions),
        goal_error_before_m: error_before,
        goal_error_after_m: refiner.goal_error(refined.positions.last().unwrap()),
        time_s: t0.elapsed().as_secs_f64(),
    };
    Ok((refined, report))
}

/// The settings of [`refine_retimed`]'s rounds: steps normal to the path, no timing limits, the smoothness term at
/// the input's time step and its weight capped.
fn shape_only_settings(
    model: &RobotModel,
    trajectory: &TimedTrajectory,
    limits: &TimingLimits,
    settings: &RefineSettings,
) -> Result<RefineSettings> {
    let mut shape_only = settings.clone();
    shape_only.fixed_timing = false;
    let count = trajectory.times.len();
    shape_only.smoothness_dt = Some(trajectory.times[count - 1] / (count - 1) as f64);
    // Time-optimal motions are short and their accelerations bang-bang: their jerk is hundreds of times that of
    // the slow trapezoid the weight was set for, and would crowd RM out of the objective. Cap its share.
    let mut probe = Refiner::new(model, trajectory, limits, settings)?;
    let jerk = probe.jerk(&trajectory.positions);
    if jerk > 0.0 {
        let rm_term = probe.evaluate_start()?.total - settings.smoothness_weight * jerk;
        shape_only.smoothness_weight = settings.smoothness_weight.min(RETIMED_JERK_SHARE * rm_term / jerk);
    }
    Ok(shape_only)
}

/// Rounds of [`refine_retimed`] at most, and the fewest descent iterations a round is tried with.
const RETIME_ROUNDS: usize = 12;
const MIN_ROUND_ITERATIONS: usize = 2;
/// Descent iterations of a round before the path is re-timed.
const ROUND_ITERATIONS: usize = 20;
/// At time-optimal timing the jerk term starts at no more than this share of the RM term. Measured on the
/// paper task and two cube pairs (BENCHMARKS.md, issue 17's second round): 0.0005 lowers the re-timed RM of
/// hybrid and dm-rm more than 0.005 did; 0.0002 and less let the rounds stall on rejected re-timings.
const RETIMED_JERK_SHARE: f64 = 0.0005;

/// Refinement of a time-optimally timed trajectory, so that what it gains survives the timing: rounds of the
/// descent on the path's shape (steps normal to the path, the timing limits left out), each followed by
/// `retime` (the refined waypoints smoothed, checked and timed time-optimally again); a round is kept only when
/// the re-timed trajectory's cumulative RM (the paper's metric, measured at the new timing) is better and it takes
/// at most `settings.max_slowdown` longer than the input. The jerk term only steers the descent: the bang-bang
/// accelerations of a time-optimal timing give any re-timed trajectory a jerk of their own. A rejected round is
/// tried again with a quarter of the iterations. Minimising, the rounds are followed by [`polish`], a search on
/// the re-timed metric itself (seeded: the same input gives the same output), whose samples `estimate` times
/// without checks and `is_valid` checks at their waypoints. Returns the best re-timed
/// trajectory, what `retime` said of it (`None`: the input was kept), and the report (RM at the new timing).
pub fn refine_retimed<T: Clone>(
    model: &RobotModel,
    trajectory: &TimedTrajectory,
    limits: &TimingLimits,
    settings: &RefineSettings,
    is_valid: &mut dyn FnMut(&[f64]) -> bool,
    retime: &mut Retime<'_, T>,
    estimate: &mut Estimate<'_>,
) -> Result<(TimedTrajectory, Option<T>, RefineReport)> {
    let t0 = std::time::Instant::now();
    let duration = trajectory.times[trajectory.times.len() - 1];
    let shape_only = shape_only_settings(model, trajectory, limits, settings)?;
    let mut scorer = Refiner::new(model, trajectory, limits, &shape_only)?;
    let before = scorer.score_timed(trajectory)?;
    let fits = |score: &Score, timed: &TimedTrajectory, than: &Score| {
        let slower = timed.times[timed.times.len() - 1] > duration * (1.0 + settings.max_slowdown);
        scorer_sign(settings) * score.rm < scorer_sign(settings) * than.rm && !slower
    };
    // The descent continues from the input's waypoints re-timed: a spline through 48 samples of the planner's
    // curve is not quite that curve, and comparing every round with the input itself would charge that
    // difference to each round. The output is the best round that beats the input, or the input.
    let mut working = match retime(&trajectory.positions) {
        Ok((timed, said)) => {
            let score = scorer.score_timed(&timed)?;
            (timed, Some(said), score)
        }
        Err(_) => (trajectory.clone(), None, before),
    };
    let mut best = (trajectory.clone(), None, before);
    let (mut iterations, mut accepted) = (0, 0);
    let mut budget = ROUND_ITERATIONS.min(settings.max_iterations);
    for _ in 0..RETIME_ROUNDS {
        if budget < MIN_ROUND_ITERATIONS {
            break;
        }
        let round = RefineSettings { max_iterations: budget, ..shape_only.clone() };
        let (shaped, report) = refine(model, &working.0, limits, &round, is_valid)?;
        iterations += report.iterations;
        if report.accepted_steps == 0 {
            break;
        }
        let kept = match retime(&shaped.positions) {
            Ok((timed, said)) => {
                let score = scorer.score_timed(&timed)?;
                fits(&score, &timed, &working.2).then_some((timed, Some(said), score))
            }
            Err(_) => None, // the smoothed path failed a check
        };
        match kept {
            Some(round) => {
                accepted += report.accepted_steps;
                if fits(&round.2, &round.0, &best.2) {
                    best = round.clone();
                }
                working = round;
            }
            None => budget /= 4,
        }
    }
    if settings.sense == RmSense::Minimize {
        let steps;
        let max_duration = duration * (1.0 + settings.max_slowdown);
        (best, steps) = polish(&mut scorer, &fits, max_duration, is_valid, retime, estimate, best)?;
        iterations += steps;
        accepted += steps;
    }
    let (refined, said, after) = best;
    let report = RefineReport {
        iterations,
        accepted_steps: accepted,
        cumulative_rm_before: before.rm,
        cumulative_rm_after: after.rm,
        summed_squared_jerk_before: summed_squared_jerk(&trajectory.times, &trajectory.positions),
        summed_squared_jerk_after: summed_squared_jerk(&refined.times, &refined.positions),
        goal_error_before_m: scorer.goal_error(trajectory.positions.last().unwrap()),
        goal_error_after_m: scorer.goal_error(refined.positions.last().unwrap()),
        time_s: t0.elapsed().as_secs_f64(),
    };
    Ok((refined, said, report))
}

/// The search of [`polish`]: four bumps per joint (six and eight measured no better within the same number of
/// samples), 180 generations of 13–14 samples, first steps of 10 mrad (BENCHMARKS.md, issue 17's fourth round).
const SEARCH: CmaSearch = CmaSearch { bumps: 4, generations: 180, sigma: 0.01, check_every: 20, seed: 1 };
/// The estimates keep their duration this much inside the allowance: the full timing's finer grid gives a
/// slightly different duration.
const SEARCH_MARGIN: f64 = 0.005;
/// What an estimate adds, in kg of cumulative RM: per unit of relative duration beyond the allowance (the search
/// trades about 2 kg of RM for it at the bound), and per waypoint that collides or is inadmissible.
const OVERTIME_PENALTY: f64 = 1000.0;
const INVALID_PENALTY: f64 = 10.0;

/// The last part of [`refine_retimed`] (minimising): a search on the metric itself as the robot runs it. The
/// rounds' gradient is taken at fixed times and the re-timing changes how long the arm stays where; here samples
/// of the path ([`cma_search`]: bumps, and where the goal is a tip position a ramp whose end is projected back
/// onto it) are costed at `estimate`'s timing (unchecked, on a coarser grid), with penalties for a duration past
/// `max_duration` and for waypoints that collide or come near a singularity, and the best is checked by `retime`
/// (smoothed, checked, timed) and kept where that trajectory `fits` (lower RM, within the slowdown) against the best so
/// far, its waypoints admissible and its tip on the goal. The start stays. Returns the best and the candidates kept.
#[allow(clippy::too_many_arguments)]
fn polish<T: Clone>(
    scorer: &mut Refiner,
    fits: &dyn Fn(&Score, &TimedTrajectory, &Score) -> bool,
    max_duration: f64,
    is_valid: &mut dyn FnMut(&[f64]) -> bool,
    retime: &mut Retime<'_, T>,
    estimate: &mut Estimate<'_>,
    best: Best<T>,
) -> Result<(Best<T>, usize)> {
    struct RetimedRm<'s, 'a, T> {
        scorer: &'s mut Refiner<'a>,
        fits: &'s dyn Fn(&Score, &TimedTrajectory, &Score) -> bool,
        is_valid: &'s mut dyn FnMut(&[f64]) -> bool,
        retime: &'s mut Retime<'s, T>,
        estimate: &'s mut Estimate<'s>,
        max_duration: f64,
        goal_bound: f64,
        best: Best<T>,
    }
    impl<T> RetimedRm<'_, '_, T> {
        /// The cumulative RM of `positions` and how many of them collide or are inadmissible.
        fn rm_and_offenders(&mut self, positions: &[Vec<f64>]) -> Option<(f64, usize)> {
            let (mut rm, mut offenders) = (0.0, 0);
            for q in positions {
                let (m, admissible) = self.scorer.rm_and_admissible(q).ok()?;
                rm += m;
                offenders += usize::from(!admissible || !(self.is_valid)(q));
            }
            Some((rm, offenders))
        }
    }
    impl<T> Costs for RetimedRm<'_, '_, T> {
        fn estimate(&mut self, q: &[Vec<f64>]) -> Option<f64> {
            let timed = (self.estimate)(q).ok()?;
            let (rm, offenders) = self.rm_and_offenders(&timed.positions)?;
            let overtime = (timed.times[timed.times.len() - 1] / self.max_duration - 1.0).max(0.0);
            Some(rm + OVERTIME_PENALTY * overtime + INVALID_PENALTY * offenders as f64)
        }
        fn accept(&mut self, q: &[Vec<f64>]) -> bool {
            let Ok((timed, said)) = (self.retime)(q) else { return false };
            let Ok(score) = self.scorer.score_timed(&timed) else { return false };
            let on_goal = self.scorer.goal_error(&timed.positions[timed.positions.len() - 1]) <= self.goal_bound;
            let kept = (self.fits)(&score, &timed, &self.best.2)
                && on_goal
                && self.rm_and_offenders(&timed.positions).is_some_and(|(_, offenders)| offenders == 0);
            if kept {
                self.best = (timed, Some(said), score);
            }
            kept
        }
    }
    let start = best.0.positions.clone();
    scorer.keep_singularity_distance(&start);
    let (goal, tolerance) = (scorer.settings.goal, scorer.settings.goal_tolerance);
    let mut projector = GoalProjector::keeping(scorer.model, goal, tolerance, &start[start.len() - 1]);
    let goal_bound = projector.bound();
    let mut project = |q: &mut [f64]| projector.project(q);
    let goal: Option<&mut GoalProjection<'_>> = if scorer.settings.hold_goal { None } else { Some(&mut project) };
    let mut costs = RetimedRm {
        scorer,
        fits,
        is_valid,
        retime,
        estimate,
        max_duration: max_duration * (1.0 - SEARCH_MARGIN),
        goal_bound,
        best,
    };
    let at = bump_descent::index_parameters(start.len());
    let search = CmaSearch { generations: costs.scorer.settings.search_generations, ..SEARCH };
    let kept = cma_search::search(&start, &at, &search, &mut costs, goal);
    Ok((costs.best, kept))
}

fn scorer_sign(settings: &RefineSettings) -> f64 {
    if settings.sense == RmSense::Maximize {
        -1.0
    } else {
        1.0
    }
}

#[derive(Clone, Copy, Debug)]
struct Score {
    /// Cumulative RM (kg).
    rm: f64,
    /// The largest RM of a waypoint (kg).
    rm_values_max: f64,
    /// `F`.
    total: f64,
}

struct Refiner<'a> {
    model: &'a RobotModel,
    limits: &'a TimingLimits,
    settings: &'a RefineSettings,
    lower: Vec<f64>,
    upper: Vec<f64>,
    dt: f64,
    sign: f64,
    positions: Vec<Vec<f64>>,
    ws: Workspace,
    options: RmOptions,
    jacobian: DMatrix<f64>,
    /// Every waypoint keeps the smallest singular value of its tip's linear Jacobian at least this (m/rad).
    manipulability_bound: f64,
    /// and its RM at most this (kg).
    rm_ceiling: f64,
    /// RM of each of `positions` (kg), and of a candidate's waypoints (those it did not move copied).
    rm_values: Vec<f64>,
    candidate_rm: Vec<f64>,
    /// Cholesky factors of the smoothness metric restricted to sets of free waypoints: the same few sets (the
    /// ends held by the acceleration limits) come back at every iteration.
    metric_factors: HashMap<Vec<usize>, Cholesky<f64, Dyn>>,
}

impl<'a> Refiner<'a> {
    fn new(
        model: &'a RobotModel,
        trajectory: &TimedTrajectory,
        limits: &'a TimingLimits,
        settings: &'a RefineSettings,
    ) -> Result<Refiner<'a>> {
        let n = model.dof();
        let positions = trajectory.positions.clone();
        let count = positions.len();
        if count < 2 || trajectory.times.len() != count || positions.iter().any(|q| q.len() != n) {
            return Err(Error::Invalid("refinement needs at least 2 waypoints of the robot's joints".into()));
        }
        let dt = trajectory.times[count - 1] / (count - 1) as f64;
        let uniform = trajectory.times.iter().enumerate().all(|(k, t)| (t - dt * k as f64).abs() <= 1e-9 * (1.0 + t));
        if !(dt > 0.0 && dt.is_finite() && uniform) {
            return Err(Error::Invalid("refinement needs waypoints uniform in time".into()));
        }
        if limits.max_velocity.len() != n || limits.max_acceleration.len() != n {
            return Err(Error::Invalid("refinement needs speed and acceleration limits for every joint".into()));
        }
        if !(settings.smoothness_weight.is_finite() && settings.smoothness_weight >= 0.0) {
            return Err(Error::Invalid("the refinement's smoothness weight must be a number >= 0".into()));
        }
        Ok(Refiner {
            model,
            limits,
            settings,
            lower: model.joints().iter().map(|j| j.lower).collect(),
            upper: model.joints().iter().map(|j| j.upper).collect(),
            dt,
            sign: if settings.sense == RmSense::Maximize { -1.0 } else { 1.0 },
            positions,
            ws: Workspace::new(model),
            options: RmOptions::default(),
            jacobian: DMatrix::zeros(6, n),
            manipulability_bound: 0.0,
            rm_ceiling: f64::INFINITY,
            rm_values: vec![0.0; count],
            candidate_rm: vec![0.0; count],
            metric_factors: HashMap::new(),
        })
    }

    /// RM at `q` when `q` is a waypoint refinement may move to: RM below the ceiling and not at the cap of
    /// `RmOptions` (a near-singular configuration, where the value is only a bound), and the tip's Jacobian at
    /// least the manipulability bound from a singularity. One kinematics pass for both.
    fn admissible_rm(&mut self, q: &[f64]) -> Option<f64> {
        let (m, admissible) = self.rm_and_admissible(q).ok()?;
        admissible.then_some(m)
    }

    /// RM at `q` and whether `q` is admissible (as [`Self::admissible_rm`] has it).
    fn rm_and_admissible(&mut self, q: &[f64]) -> Result<(f64, bool)> {
        let tip = self.model.tip_point();
        let m = reflected_mass(self.model, &mut self.ws, q, &self.settings.direction, &tip, &self.options)?;
        // reflected_mass leaves the forward kinematics of q in the workspace.
        let admissible = !m.saturated
            && m.value <= self.rm_ceiling
            && self.manipulability_at_kinematics() >= self.manipulability_bound;
        Ok((m.value, admissible))
    }

    /// Towards a singularity RM grows without bound along some directions (and the arm loses a direction of
    /// motion): maximising would run into one, and a search finds low RM along others there. Moved waypoints keep
    /// the distance `positions` have, up to a margin.
    fn keep_singularity_distance(&mut self, positions: &[Vec<f64>]) {
        let least = positions.iter().map(|q| self.manipulability(q)).fold(f64::INFINITY, f64::min);
        self.manipulability_bound = least.min(SINGULARITY_MARGIN);
    }

    /// The smallest singular value of the tip's linear Jacobian at `q` (m/rad): 0 at a singularity.
    fn manipulability(&mut self, q: &[f64]) -> f64 {
        forward_kinematics(self.model, &mut self.ws, q);
        self.manipulability_at_kinematics()
    }

    /// `manipulability` at the configuration whose forward kinematics the workspace holds.
    fn manipulability_at_kinematics(&mut self) -> f64 {
        point_jacobian(self.model, &self.ws, &self.model.tip_point(), &mut self.jacobian);
        let j = self.jacobian.fixed_rows::<3>(0);
        let gram: Matrix3<f64> = j * j.transpose();
        gram.symmetric_eigenvalues().min().max(0.0).sqrt()
    }

    fn goal_error(&mut self, q: &[f64]) -> f64 {
        forward_kinematics(self.model, &mut self.ws, q);
        (point_position(&self.ws, &self.model.tip_point()) - self.settings.goal).norm()
    }

    fn jerk_dt(&self) -> f64 {
        self.settings.smoothness_dt.unwrap_or(self.dt)
    }

    /// Summed squared jerk at the uniform times (interior third differences, as `summed_squared_jerk`).
    fn jerk(&self, q: &[Vec<f64>]) -> f64 {
        let scale = self.jerk_dt().powi(5);
        q.windows(4)
            .map(|w| (0..w[0].len()).map(|j| (w[3][j] - 3.0 * w[2][j] + 3.0 * w[1][j] - w[0][j]).powi(2)).sum::<f64>())
            .sum::<f64>()
            / scale
    }

    /// The score of `timed` (uniform in time, its own time step), which becomes the waypoints scored.
    fn score_timed(&mut self, timed: &TimedTrajectory) -> Result<Score> {
        self.positions = timed.positions.clone();
        self.dt = timed.times[timed.times.len() - 1] / (timed.times.len() - 1) as f64;
        self.evaluate_start()
    }

    /// The score of `positions`, filling `rm_values`.
    fn evaluate_start(&mut self) -> Result<Score> {
        let tip = self.model.tip_point();
        for (qk, m) in self.positions.iter().zip(self.rm_values.iter_mut()) {
            *m = reflected_mass(self.model, &mut self.ws, qk, &self.settings.direction, &tip, &self.options)?.value;
        }
        // The start never moves: its entry of candidate_rm stays this one.
        self.candidate_rm.copy_from_slice(&self.rm_values);
        Ok(self.score(&self.rm_values, &self.positions))
    }

    /// The score of waypoints `q` with RM values `rm_values`.
    fn score(&self, rm_values: &[f64], q: &[Vec<f64>]) -> Score {
        let (mut rm, mut mobility, mut rm_values_max) = (0.0, 0.0, 0.0_f64);
        for &m in rm_values {
            rm += m;
            mobility += 1.0 / m;
            rm_values_max = rm_values_max.max(m);
        }
        let rm_term = if self.sign > 0.0 { rm } else { mobility };
        let total = rm_term + self.settings.smoothness_weight * self.jerk(q);
        Score { rm, rm_values_max, total }
    }

    /// `∂F/∂q_k` for k ≥ 1 (row 0 stays zero: the start is fixed).
    fn gradient(&mut self, out: &mut [Vec<f64>]) -> Result<()> {
        let tip = self.model.tip_point();
        let count = self.positions.len();
        for row in out.iter_mut() {
            row.fill(0.0);
        }
        for k in 1..count {
            let m = reflected_mass_gradient(
                self.model,
                &mut self.ws,
                &self.positions[k],
                &self.settings.direction,
                &tip,
                &self.options,
                &mut out[k],
            )?
            .value;
            if self.sign < 0.0 {
                // ∂(1/m)/∂q = −(∂m/∂q) / m²
                for g in out[k].iter_mut() {
                    *g *= -1.0 / (m * m);
                }
            }
        }
        let weight = 2.0 * self.settings.smoothness_weight / self.jerk_dt().powi(5);
        const STENCIL: [f64; 4] = [-1.0, 3.0, -3.0, 1.0];
        for i in 0..count.saturating_sub(3) {
            for j in 0..self.model.dof() {
                let p = &self.positions;
                let r = p[i + 3][j] - 3.0 * p[i + 2][j] + 3.0 * p[i + 1][j] - p[i][j];
                for (c, s) in STENCIL.iter().enumerate() {
                    if i + c >= 1 {
                        out[i + c][j] += weight * s * r;
                    }
                }
            }
        }
        Ok(())
    }

    /// Remove from the rows of the interior waypoints the part along the path (the chord through their
    /// neighbours): only the path's shape may change, since a step along the path only re-times it, and the
    /// re-timing that follows would undo that.
    fn project_off_tangents(&self, rows: &mut [Vec<f64>]) {
        let count = self.positions.len();
        for k in 1..count - 1 {
            let (next, prev) = (&self.positions[k + 1], &self.positions[k - 1]);
            let norm2: f64 = next.iter().zip(prev).map(|(a, b)| (a - b) * (a - b)).sum();
            if norm2 > 0.0 {
                let along: f64 =
                    rows[k].iter().zip(next.iter().zip(prev)).map(|(d, (a, b))| d * (a - b)).sum::<f64>() / norm2;
                for (d, (a, b)) in rows[k].iter_mut().zip(next.iter().zip(prev)) {
                    *d -= along * (a - b);
                }
            }
        }
    }

    /// Remove from `step` the part that moves the tip of `q` (the last waypoint): `step − J⁺ J step`.
    fn project_to_nullspace(&mut self, q: &[f64], step: &mut [f64]) {
        let pinv = self.linear_pseudo_inverse(q);
        let j = self.jacobian.fixed_rows::<3>(0);
        let moved: Vector3<f64> = j * DVector::from_column_slice(step);
        let back = &pinv * moved;
        for (s, b) in step.iter_mut().zip(back.iter()) {
            *s -= b;
        }
    }

    /// `J_v⁺ = J_vᵀ (J_v J_vᵀ + λI)⁻¹` at `q`; leaves `J` in `self.jacobian`.
    fn linear_pseudo_inverse(
        &mut self,
        q: &[f64],
    ) -> nalgebra::Matrix<f64, nalgebra::Dyn, nalgebra::U3, nalgebra::VecStorage<f64, nalgebra::Dyn, nalgebra::U3>>
    {
        forward_kinematics(self.model, &mut self.ws, q);
        point_jacobian(self.model, &self.ws, &self.model.tip_point(), &mut self.jacobian);
        let j = self.jacobian.fixed_rows::<3>(0).into_owned();
        let gram: Matrix3<f64> = &j * j.transpose() + Matrix3::identity() * DAMPING;
        let inverse = gram.try_inverse().unwrap_or_else(Matrix3::zeros);
        j.transpose() * inverse
    }

    /// One Gauss–Newton step of `q` towards the goal.
    fn goal_step(&mut self, q: &mut [f64]) {
        let pinv = self.linear_pseudo_inverse(q);
        let error = self.settings.goal - point_position(&self.ws, &self.model.tip_point());
        let step = pinv * error;
        for (v, s) in q.iter_mut().zip(step.iter()) {
            *v += s;
        }
    }

    /// Entries `k·n + j` (waypoint `k`, joint `j`) of `q` that take part in a broken joint, speed, acceleration,
    /// singularity or goal limit (empty: none). Leaves the RM of `q`'s admissible waypoints in `candidate_rm`.
    fn limit_offenders(&mut self, q: &[Vec<f64>], goal_bound: f64) -> Vec<usize> {
        let count = q.len();
        let (dt, n) = (self.dt, self.model.dof());
        let mut offenders = Vec::new();
        for (k, qk) in q.iter().enumerate().skip(1) {
            for j in 0..n {
                if !(qk[j] >= self.lower[j] && qk[j] <= self.upper[j]) {
                    offenders.push(k * n + j);
                }
            }
            if qk == &self.positions[k] {
                self.candidate_rm[k] = self.rm_values[k];
            } else if let Some(m) = self.admissible_rm(qk) {
                self.candidate_rm[k] = m;
            } else {
                offenders.extend((0..n).map(|j| k * n + j));
            }
        }
        for k in 0..if self.settings.fixed_timing { count - 1 } else { 0 } {
            for j in 0..n {
                let v = (q[k + 1][j] - q[k][j]) / dt;
                let a_limit = self.limits.max_acceleration[j];
                let mut bad = !(v.abs() <= self.limits.max_velocity[j]);
                // Acceleration between interval midpoints, and from rest at both ends over half an interval.
                let before = if k == 0 { 0.0 } else { (q[k][j] - q[k - 1][j]) / dt };
                let span = if k == 0 { 0.5 * dt } else { dt };
                bad |= !((v - before).abs() / span <= a_limit);
                if k + 2 == count {
                    bad |= !(v.abs() / (0.5 * dt) <= a_limit);
                }
                if bad {
                    for i in k.saturating_sub(1)..=k + 1 {
                        offenders.push(i * n + j);
                    }
                }
            }
        }
        if !(self.goal_error(&q[count - 1]) <= goal_bound) {
            offenders.extend((0..n).map(|j| (count - 1) * n + j));
        }
        offenders.retain(|&e| e >= n);
        offenders.sort_unstable();
        offenders.dedup();
        offenders
    }

    /// Entries of the waypoints at either end of a motion of `q` that collides (only motions with a moved end are
    /// checked, waypoints first).
    fn collision_offenders(&self, q: &[Vec<f64>], is_valid: &mut dyn FnMut(&[f64]) -> bool) -> Vec<usize> {
        let n = self.model.dof();
        let moved = |k: usize| q[k] != self.positions[k];
        let mut waypoints = Vec::new();
        for k in 1..q.len() {
            if moved(k) && !is_valid(&q[k]) {
                waypoints.push(k);
            }
        }
        if waypoints.is_empty() {
            let mut sample = vec![0.0; n];
            for k in 0..q.len() - 1 {
                if !(moved(k) || moved(k + 1)) {
                    continue;
                }
                let distance = q[k].iter().zip(&q[k + 1]).map(|(a, b)| (a - b) * (a - b)).sum::<f64>().sqrt();
                let steps = (distance / self.settings.check_resolution).ceil() as usize;
                for s in 1..steps {
                    let t = s as f64 / steps as f64;
                    for j in 0..n {
                        sample[j] = q[k][j] + t * (q[k + 1][j] - q[k][j]);
                    }
                    if !is_valid(&sample) {
                        waypoints.extend([k, k + 1].iter().filter(|&&i| i >= 1));
                        break;
                    }
                }
            }
        }
        waypoints.iter().flat_map(|&k| (0..n).map(move |j| k * n + j)).collect()
    }

    /// The descent direction for the entries that are not `held`: the gradient itself, or (`covariant`) through
    /// the inverse smoothness metric restricted to the free entries, so that waypoints move as smooth bumps that
    /// vanish at the held ones (the jerk term is stiff when they move one by one, CHOMP's observation). The last
    /// waypoint moves only in its tip's nullspace, so the goal is kept to first order.
    fn direction(
        &mut self,
        gradient: &[Vec<f64>],
        held: &[bool],
        covariant: bool,
        metric: &DMatrix<f64>,
    ) -> Vec<Vec<f64>> {
        let count = gradient.len();
        let n = self.model.dof();
        // Shape only: the direction is −P M⁻¹ P g (P the projection off the path's tangents), a descent
        // direction whatever the metric M.
        let projected;
        let gradient = if self.settings.fixed_timing {
            gradient
        } else {
            let mut g = gradient.to_vec();
            self.project_off_tangents(&mut g);
            projected = g;
            &projected[..]
        };
        let mut out = vec![vec![0.0; n]; count];
        for j in 0..n {
            let free: Vec<usize> = (1..count).filter(|&k| !held[k * n + j]).collect();
            if free.is_empty() {
                continue;
            }
            if covariant {
                let rhs = DVector::from_iterator(free.len(), free.iter().map(|&k| gradient[k][j]));
                if !self.metric_factors.contains_key(&free) {
                    if self.metric_factors.len() >= METRIC_FACTOR_CACHE {
                        self.metric_factors.clear();
                    }
                    let sub = DMatrix::from_fn(free.len(), free.len(), |a, b| metric[(free[a] - 1, free[b] - 1)]);
                    // A principal submatrix of a positive definite matrix is positive definite.
                    if let Some(factor) = Cholesky::new(sub) {
                        self.metric_factors.insert(free.clone(), factor);
                    }
                }
                let solved = match self.metric_factors.get(&free) {
                    Some(factor) => factor.solve(&rhs),
                    None => rhs,
                };
                for (a, &k) in free.iter().enumerate() {
                    out[k][j] = -solved[a];
                }
            } else {
                for &k in &free {
                    out[k][j] = -gradient[k][j];
                }
            }
        }
        if !self.settings.fixed_timing {
            self.project_off_tangents(&mut out);
        }
        let last = self.positions[count - 1].clone();
        self.project_to_nullspace(&last, &mut out[count - 1]);
        out
    }

    /// The descent; returns (iterations, accepted steps, final score).
    fn descend(
        &mut self,
        mut score: Score,
        goal_bound: f64,
        is_valid: &mut dyn FnMut(&[f64]) -> bool,
    ) -> Result<(usize, usize, Score)> {
        let count = self.positions.len();
        let n = self.model.dof();
        if count < 3 {
            // Only the start and the goal waypoint: nothing between them to lower.
            return Ok((0, 0, score));
        }
        let mut search = LineSearch {
            gradient: vec![vec![0.0; n]; count],
            metric: smoothness_metric(count),
            step_size: INITIAL_STEP,
            covariant: true,
            goal_bound,
        };
        let (mut iterations, mut accepted) = (0, 0);
        while iterations < self.settings.max_iterations {
            iterations += 1;
            self.gradient(&mut search.gradient)?;
            let largest = search.gradient.iter().flatten().fold(0.0_f64, |m, g| m.max(g.abs()));
            if !(largest > GRADIENT_TOLERANCE) {
                break; // stationary (or not finite): nothing left to gain
            }
            let improved = self.line_search(&mut search, &mut score, is_valid);
            accepted += usize::from(improved);
            if !improved {
                // The smooth step is blocked: try the plain gradient, which moves single entries; stop when that
                // is blocked too.
                if !search.covariant {
                    break;
                }
                search.covariant = false;
                search.step_size = INITIAL_STEP;
            } else if !search.covariant {
                search.covariant = true;
            }
        }
        Ok((iterations, accepted, score))
    }

    /// One step along the (covariant or plain) descent direction: the step is halved until the candidate keeps
    /// every limit and check, with entries that break them held in place for a few rounds. Whether a step was
    /// taken (`score` and the positions are then the new ones).
    fn line_search(
        &mut self,
        search: &mut LineSearch,
        score: &mut Score,
        is_valid: &mut dyn FnMut(&[f64]) -> bool,
    ) -> bool {
        let count = self.positions.len();
        let n = self.model.dof();
        let hold_goal = self.settings.hold_goal;
        let unheld = || -> Vec<bool> { (0..count * n).map(|e| e < n || (hold_goal && e >= (count - 1) * n)).collect() };
        let mut held = unheld();
        let mut direction = self.direction(&search.gradient, &held, search.covariant, &search.metric);
        let mut rounds = 0;
        while search.step_size >= MIN_STEP {
            let largest = direction.iter().flatten().fold(0.0_f64, |m, d| m.max(d.abs()));
            if !(largest > 0.0 && largest.is_finite()) {
                if rounds == 0 {
                    return false;
                }
                // Everything that could move is held: try a shorter step with nothing held.
                search.step_size *= 0.5;
                held = unheld();
                direction = self.direction(&search.gradient, &held, search.covariant, &search.metric);
                rounds = 0;
                continue;
            }
            let candidate = self.stepped(&direction, search.step_size / largest);
            let mut offenders = self.limit_offenders(&candidate, search.goal_bound);
            let mut trial = None;
            if offenders.is_empty() {
                let s = self.score(&self.candidate_rm, &candidate);
                if s.total < score.total && self.sign * s.rm <= self.sign * score.rm {
                    offenders = self.collision_offenders(&candidate, is_valid);
                    trial = Some(s);
                }
            }
            let fresh: Vec<usize> = offenders.iter().copied().filter(|&e| !held[e]).collect();
            if !fresh.is_empty() && rounds < HOLD_ROUNDS {
                for e in fresh {
                    held[e] = true;
                }
                // The goal step moves every joint of the last waypoint: it is held whole or not at all.
                if (0..n).any(|j| held[(count - 1) * n + j]) {
                    (0..n).for_each(|j| held[(count - 1) * n + j] = true);
                }
                direction = self.direction(&search.gradient, &held, search.covariant, &search.metric);
                rounds += 1;
                continue;
            }
            match trial {
                Some(s) if offenders.is_empty() => {
                    self.positions = candidate;
                    std::mem::swap(&mut self.rm_values, &mut self.candidate_rm);
                    *score = s;
                    search.step_size = (search.step_size * 2.0).min(INITIAL_STEP);
                    return true;
                }
                _ => {
                    search.step_size *= 0.5;
                    if rounds > 0 {
                        held = unheld();
                        direction = self.direction(&search.gradient, &held, search.covariant, &search.metric);
                        rounds = 0;
                    }
                }
            }
        }
        false
    }

    /// The positions moved by `scale × direction` (the start stays), the last waypoint then put back on the goal
    /// where it moved.
    fn stepped(&mut self, direction: &[Vec<f64>], scale: f64) -> Vec<Vec<f64>> {
        let count = self.positions.len();
        let mut candidate = self.positions.clone();
        for k in 1..count {
            for (v, d) in candidate[k].iter_mut().zip(&direction[k]) {
                *v += scale * d;
            }
        }
        if direction[count - 1].iter().any(|d| *d != 0.0) {
            let mut end = candidate[count - 1].clone();
            self.goal_step(&mut end);
            candidate[count - 1] = end;
        }
        candidate
    }
}

/// What the descent carries from one line search to the next.
struct LineSearch {
    gradient: Vec<Vec<f64>>,
    metric: DMatrix<f64>,
    step_size: f64,
    covariant: bool,
    goal_bound: f64,
}

/// The smoothness metric of the free waypoints 1…N−1: `DᵀD + εI` with `D` the third-difference operator (the start
/// fixed). `ε` keeps it definite: with only the start fixed, ramps and parabolas have no jerk.
fn smoothness_metric(count: usize) -> DMatrix<f64> {
    let free = count - 1;
    let mut metric = DMatrix::<f64>::identity(free, free) * METRIC_REGULARISATION;
    const STENCIL: [f64; 4] = [-1.0, 3.0, -3.0, 1.0];
    for i in 0..count.saturating_sub(3) {
        for (a, sa) in STENCIL.iter().enumerate() {
            for (b, sb) in STENCIL.iter().enumerate() {
                let (ka, kb) = (i + a, i + b);
                if ka >= 1 && kb >= 1 {
                    metric[(ka - 1, kb - 1)] += sa * sb;
                }
            }
        }
    }
    metric
}

/// `ε` of the smoothness metric. It sets how far the smooth, low-frequency part of a step (where RM is lowered)
/// goes against the part that changes jerk, whose curvature bounds the step: at 0.05 RM moved too slowly to
/// converge in 100 iterations. Measured (BENCHMARKS.md, 6 seeds of three UR5 tasks), 0.001 lowers rrtstar-rm's
/// cumulative RM by 4.4–17% against 3.4–12% at 0.05, and unblocks a plan where 0.05 found no step.
const METRIC_REGULARISATION: f64 = 0.001;
/// At most this many factors of the metric are kept (~17 kB each for 48 waypoints).
const METRIC_FACTOR_CACHE: usize = 64;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::metrics::limit_ratios;
    use crate::planning::context::timing_limits;
    use crate::planning::post::timing::smooth_and_time;
    use crate::urdf::ChainSpec;

    fn ur5() -> RobotModel {
        RobotModel::from_urdf_file(concat!(env!("CARGO_MANIFEST_DIR"), "/robots/ur5.urdf"), &ChainSpec::default())
            .unwrap()
    }

    const START: [f64; 6] = [1.383, -0.933, -1.989, -1.790, 1.571, -0.188];
    const END: [f64; 6] = [0.0, -1.2, -1.6, -1.9, 1.571, 0.3];

    fn tip(model: &RobotModel, q: &[f64]) -> Vector3<f64> {
        let mut ws = Workspace::new(model);
        forward_kinematics(model, &mut ws, q);
        point_position(&ws, &model.tip_point())
    }

    /// A timed 48-waypoint trajectory from START to END through a bent middle, with its goal settings.
    fn timed(model: &RobotModel, sense: RmSense) -> (TimedTrajectory, RefineSettings) {
        let middle: Vec<f64> = START.iter().zip(&END).map(|(a, b)| 0.5 * (a + b) + 0.2).collect();
        let path = vec![START.to_vec(), middle, END.to_vec()];
        let lower: Vec<f64> = model.joints().iter().map(|j| j.lower).collect();
        let upper: Vec<f64> = model.joints().iter().map(|j| j.upper).collect();
        let (traj, _) =
            smooth_and_time(&path, &lower, &upper, &timing_limits(model), 48, 0.02, &mut |_: &[f64]| true).unwrap();
        let settings = RefineSettings::new(Vector3::x(), sense, tip(model, &END), 0.005);
        (traj, settings)
    }

    fn cumulative_rm(model: &RobotModel, q: &[Vec<f64>], u: &Vector3<f64>) -> f64 {
        let mut ws = Workspace::new(model);
        let options = RmOptions::default();
        q.iter().map(|q| reflected_mass(model, &mut ws, q, u, &model.tip_point(), &options).unwrap().value).sum()
    }

    fn check_kept_limits(model: &RobotModel, traj: &TimedTrajectory, settings: &RefineSettings) {
        let limits = timing_limits(model);
        let (v, a) = limit_ratios(&traj.times, &traj.positions, &limits.max_velocity, &limits.max_acceleration);
        assert!(v <= 1.0 + 1e-12 && a <= 1.0 + 1e-12, "speed {v}, acceleration {a} of the limits");
        assert!(traj.positions.iter().all(|q| model.within_limits(q)));
        let error = (tip(model, traj.positions.last().unwrap()) - settings.goal).norm();
        assert!(error <= settings.goal_tolerance, "goal error {error}");
    }

    #[test]
    fn lowers_rm_and_jerk_and_keeps_start_goal_and_limits() {
        let model = ur5();
        let (traj, settings) = timed(&model, RmSense::Minimize);
        let (refined, report) = refine(&model, &traj, &timing_limits(&model), &settings, &mut |_| true).unwrap();
        assert_eq!(refined.positions[0], traj.positions[0]);
        assert_eq!(refined.times, traj.times);
        let (before, after) = (cumulative_rm(&model, &traj.positions, &settings.direction), report.cumulative_rm_after);
        assert!((report.cumulative_rm_before - before).abs() < 1e-9);
        assert!((cumulative_rm(&model, &refined.positions, &settings.direction) - after).abs() < 1e-9);
        assert!(after < 0.99 * before, "{before} -> {after}");
        assert!(report.summed_squared_jerk_after < report.summed_squared_jerk_before, "{report:?}");
        assert!(report.accepted_steps > 0);
        check_kept_limits(&model, &refined, &settings);
        // Deterministic.
        let (again, _) = refine(&model, &traj, &timing_limits(&model), &settings, &mut |_| true).unwrap();
        assert_eq!(again, refined);
    }

    /// The same trajectory timed time-optimally, as the default pipeline gives it, and its re-timing.
    fn timed_optimally(model: &RobotModel, positions: &[Vec<f64>]) -> Result<(TimedTrajectory, f64)> {
        let lower: Vec<f64> = model.joints().iter().map(|j| j.lower).collect();
        let upper: Vec<f64> = model.joints().iter().map(|j| j.upper).collect();
        let (curve, shape) = crate::planning::post::timing::smooth(positions, &lower, &upper, 0.02, &mut |_| true)?;
        let limits = timing_limits(model);
        let (traj, report) =
            crate::planning::post::time_optimal::time_optimal(&curve, shape, &limits, 48, &lower, &upper)?;
        assert!(report.max_velocity_ratio <= 1.0 + 1e-9 && report.max_acceleration_ratio <= 1.0 + 1e-9);
        Ok((traj, report.duration_s))
    }

    /// A path bent off the straight joint motion, timed time-optimally (its duration), and minimising settings.
    fn bent_and_timed(model: &RobotModel) -> (TimedTrajectory, f64, RefineSettings) {
        let middle: Vec<f64> = START.iter().zip(&END).map(|(a, b)| 0.5 * (a + b) + 0.2).collect();
        let (traj, duration) = timed_optimally(model, &[START.to_vec(), middle, END.to_vec()]).unwrap();
        (traj, duration, RefineSettings::new(Vector3::x(), RmSense::Minimize, tip(model, &END), 0.005))
    }

    #[test]
    fn re_timed_refinement_reports_the_rm_at_the_new_timing() {
        let model = ur5();
        let (traj, duration, settings) = bent_and_timed(&model);
        let mut estimate = |q: &[Vec<f64>]| timed_optimally(&model, q).map(|(t, _)| t);
        let mut retimed = 0;
        let mut retime = |q: &[Vec<f64>]| {
            retimed += 1;
            timed_optimally(&model, q)
        };
        let (refined, said, report) =
            refine_retimed(&model, &traj, &timing_limits(&model), &settings, &mut |_| true, &mut retime, &mut estimate)
                .unwrap();
        assert!(retimed >= 2);
        // Lower RM, measured at the timing the output has: the output is a re-timing, not the input's times.
        let new_duration = said.expect("a round was kept");
        assert_eq!(refined.times.last().copied(), Some(new_duration));
        assert!(new_duration <= duration * (1.0 + RefineSettings::DEFAULT_MAX_SLOWDOWN));
        assert_eq!(report.cumulative_rm_before, cumulative_rm(&model, &traj.positions, &Vector3::x()));
        assert_eq!(report.cumulative_rm_after, cumulative_rm(&model, &refined.positions, &Vector3::x()));
        assert!(report.cumulative_rm_after < report.cumulative_rm_before, "{report:?}");
        assert_eq!(refined.positions[0], traj.positions[0]);
        let error = (tip(&model, refined.positions.last().unwrap()) - settings.goal).norm();
        assert!(error <= settings.goal_tolerance);
        // When no re-timed round is better, the input comes back as it was.
        let mut worse = |q: &[Vec<f64>]| -> Result<(TimedTrajectory, f64)> {
            let (t, d) = timed_optimally(&model, q)?;
            Ok((TimedTrajectory { times: t.times.iter().map(|x| 2.0 * x).collect(), ..t }, d))
        };
        let (kept, said, _) =
            refine_retimed(&model, &traj, &timing_limits(&model), &settings, &mut |_| true, &mut worse, &mut estimate)
                .unwrap();
        assert!(said.is_none(), "a round twice as slow was kept");
        assert_eq!(kept, traj);
    }

    #[test]
    fn the_polish_lowers_the_re_timed_rm() {
        let model = ur5();
        let (traj, duration, settings) = bent_and_timed(&model);
        let limits = timing_limits(&model);
        let mut scorer = Refiner::new(&model, &traj, &limits, &settings).unwrap();
        let before = scorer.score_timed(&traj).unwrap();
        let fits = |score: &Score, timed: &TimedTrajectory, than: &Score| {
            score.rm < than.rm && timed.times[timed.times.len() - 1] <= 1.25 * duration
        };
        let mut estimate = |q: &[Vec<f64>]| timed_optimally(&model, q).map(|(t, _)| t);
        let mut retime = |q: &[Vec<f64>]| timed_optimally(&model, q);
        let bound = 1.25 * duration;
        let ((polished, said, score), steps) =
            polish(&mut scorer, &fits, bound, &mut |_| true, &mut retime, &mut estimate, (traj.clone(), None, before))
                .unwrap();
        assert!(steps > 0);
        // The output is a re-timing, and its score the metric at that timing.
        assert_eq!(polished.times.last().copied(), said);
        assert!(polished.times[47] <= bound);
        assert_eq!(score.rm, cumulative_rm(&model, &polished.positions, &Vector3::x()));
        assert!(score.rm < before.rm - 1e-3, "{} -> {}", before.rm, score.rm);
        assert_eq!(polished.positions[0], traj.positions[0]);
        // The last waypoint may move in the goal's nullspace, and stays on the goal.
        let error = (tip(&model, &polished.positions[47]) - settings.goal).norm();
        assert!(error <= settings.goal_tolerance, "{error}");
        // Holding the goal, the last waypoint stays where it was.
        let held = RefineSettings { hold_goal: true, ..settings.clone() };
        let mut holding = Refiner::new(&model, &traj, &limits, &held).unwrap();
        let ((kept, _, score), _) =
            polish(&mut holding, &fits, bound, &mut |_| true, &mut retime, &mut estimate, (traj.clone(), None, before))
                .unwrap();
        assert_eq!(kept.positions[47], traj.positions[47]);
        assert!(score.rm < before.rm - 1e-3, "{} -> {}", before.rm, score.rm);
        // A re-timing that fails every check leaves the best as it was; so does a world where every moved
        // waypoint collides.
        let mut failing = |_: &[Vec<f64>]| -> Result<(TimedTrajectory, f64)> { Err(Error::Invalid("collides".into())) };
        let ((kept, said, _), steps) =
            polish(&mut scorer, &fits, bound, &mut |_| true, &mut failing, &mut estimate, (traj.clone(), None, before))
                .unwrap();
        assert_eq!((kept, said, steps), (traj.clone(), None, 0));
        let original = traj.positions.clone();
        let mut only_the_input = |q: &[f64]| original.iter().any(|p| p.as_slice() == q);
        let ((kept, said, _), steps) = polish(
            &mut scorer,
            &fits,
            bound,
            &mut only_the_input,
            &mut retime,
            &mut estimate,
            (traj.clone(), None, before),
        )
        .unwrap();
        assert_eq!((kept, said, steps), (traj, None, 0));
    }

    #[test]
    fn a_longer_search_is_never_worse_than_its_first_generations() {
        let model = ur5();
        let (traj, duration, settings) = bent_and_timed(&model);
        let limits = timing_limits(&model);
        let fits = |score: &Score, timed: &TimedTrajectory, than: &Score| {
            score.rm < than.rm && timed.times[timed.times.len() - 1] <= 1.25 * duration
        };
        let mut estimate = |q: &[Vec<f64>]| timed_optimally(&model, q).map(|(t, _)| t);
        let mut retime = |q: &[Vec<f64>]| timed_optimally(&model, q);
        let mut rm_after = |generations: usize| {
            let short = RefineSettings { search_generations: generations, ..settings.clone() };
            let mut scorer = Refiner::new(&model, &traj, &limits, &short).unwrap();
            let before = scorer.score_timed(&traj).unwrap();
            let args = (traj.clone(), None, before);
            let ((_, _, score), _) =
                polish(&mut scorer, &fits, 1.25 * duration, &mut |_| true, &mut retime, &mut estimate, args).unwrap();
            score.rm
        };
        let (screened, full) = (rm_after(20), rm_after(80));
        assert!(full <= screened, "{full} after 80 generations against {screened} after 20");
    }

    #[test]
    fn maximising_raises_rm() {
        let model = ur5();
        let (traj, settings) = timed(&model, RmSense::Maximize);
        let (refined, report) = refine(&model, &traj, &timing_limits(&model), &settings, &mut |_| true).unwrap();
        assert!(report.cumulative_rm_after > 1.01 * report.cumulative_rm_before, "{report:?}");
        check_kept_limits(&model, &refined, &settings);
    }

    #[test]
    fn never_enters_invalid_configurations_or_motions() {
        let model = ur5();
        let (traj, settings) = timed(&model, RmSense::Minimize);
        // Unconstrained, the refinement moves some waypoint away from the original trajectory: forbid a ball
        // around the one that moves farthest, of half that distance.
        let (free, _) = refine(&model, &traj, &timing_limits(&model), &settings, &mut |_| true).unwrap();
        let distance = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f64>().sqrt();
        let fine: Vec<Vec<f64>> = traj
            .positions
            .windows(2)
            .flat_map(|w| {
                (0..50).map(move |s| {
                    w[0].iter().zip(&w[1]).map(|(a, b)| a + s as f64 / 50.0 * (b - a)).collect::<Vec<f64>>()
                })
            })
            .collect();
        let away = |q: &[f64]| fine.iter().map(|p| distance(p, q)).fold(f64::MAX, f64::min);
        let centre = free.positions.iter().max_by(|a, b| away(a).total_cmp(&away(b))).unwrap().clone();
        let radius = 0.5 * away(&centre);
        assert!(radius > 0.005, "the free refinement hardly moves: {radius}");
        let inside = |q: &[f64]| distance(q, &centre) > radius;
        // The refinement checks motions at `check_resolution`: between two checks a motion may cut into a ball by
        // up to resolution² / (8 radius), so it is given one inflated by more than that.
        let inflated = radius + settings.check_resolution.powi(2) / radius;
        let mut checked = 0usize;
        let mut wall = |q: &[f64]| {
            checked += 1;
            distance(q, &centre) > inflated
        };
        let (refined, report) = refine(&model, &traj, &timing_limits(&model), &settings, &mut wall).unwrap();
        assert!(checked > 0);
        for w in refined.positions.windows(2) {
            for s in 0..=50 {
                let q: Vec<f64> = w[0].iter().zip(&w[1]).map(|(a, b)| a + s as f64 / 50.0 * (b - a)).collect();
                assert!(inside(&q), "the refined trajectory enters the ball");
            }
        }
        assert!(report.accepted_steps > 0 && report.cumulative_rm_after < report.cumulative_rm_before);
        check_kept_limits(&model, &refined, &settings);
    }

    #[test]
    fn a_stationary_trajectory_at_an_rm_minimum_is_unchanged() {
        let model = ur5();
        let u = Vector3::x();
        let (mut ws, options, tip_point) = (Workspace::new(&model), RmOptions::default(), model.tip_point());
        // Gradient descent with backtracking towards a minimum of m_u (a smooth function on the joint torus),
        // then Newton steps with a finite-difference Hessian of the closed-form gradient to converge.
        let mut q = START.to_vec();
        let mut g = vec![0.0; 6];
        for _ in 0..3000 {
            let m = reflected_mass_gradient(&model, &mut ws, &q, &u, &tip_point, &options, &mut g).unwrap().value;
            let mut step = 1.0;
            loop {
                let trial: Vec<f64> = q.iter().zip(&g).map(|(a, b)| a - step * b).collect();
                if reflected_mass(&model, &mut ws, &trial, &u, &tip_point, &options).unwrap().value < m || step < 1e-12
                {
                    q = trial;
                    break;
                }
                step *= 0.5;
            }
        }
        for _ in 0..20 {
            reflected_mass_gradient(&model, &mut ws, &q, &u, &tip_point, &options, &mut g).unwrap();
            let mut hessian = nalgebra::Matrix6::<f64>::zeros();
            let mut g2 = vec![0.0; 6];
            for c in 0..6 {
                let mut qh = q.clone();
                qh[c] += 1e-6;
                reflected_mass_gradient(&model, &mut ws, &qh, &u, &tip_point, &options, &mut g2).unwrap();
                for r in 0..6 {
                    hessian[(r, c)] = (g2[r] - g[r]) / 1e-6;
                }
            }
            let hessian = 0.5 * (hessian + hessian.transpose());
            // Wrist 3 turns about the tip's own axis and leaves m_u unchanged: the Hessian is singular there.
            let step = hessian.svd(true, true).solve(&nalgebra::Vector6::from_column_slice(&g), 1e-8).unwrap();
            for (v, s) in q.iter_mut().zip(step.iter()) {
                *v -= s;
            }
        }
        reflected_mass_gradient(&model, &mut ws, &q, &u, &tip_point, &options, &mut g).unwrap();
        assert!(g.iter().all(|v| v.abs() < 1e-9), "not stationary: {g:?}");
        let traj =
            TimedTrajectory { positions: vec![q.clone(); 48], times: (0..48).map(|k| 2.0 * k as f64 / 47.0).collect() };
        let settings = RefineSettings::new(u, RmSense::Minimize, tip(&model, &q), 0.005);
        let (refined, report) = refine(&model, &traj, &timing_limits(&model), &settings, &mut |_| true).unwrap();
        assert_eq!(refined, traj);
        assert_eq!(report.accepted_steps, 0);
    }

    #[test]
    fn rejects_bad_input() {
        let model = ur5();
        let (mut traj, settings) = timed(&model, RmSense::Minimize);
        traj.times[5] += 0.01;
        let err = refine(&model, &traj, &timing_limits(&model), &settings, &mut |_| true).unwrap_err();
        assert!(err.to_string().contains("uniform in time"), "{err}");
        let (traj, mut settings) = timed(&model, RmSense::Minimize);
        settings.smoothness_weight = f64::NAN;
        assert!(refine(&model, &traj, &timing_limits(&model), &settings, &mut |_| true).is_err());
    }
}
