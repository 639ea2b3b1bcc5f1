//! Closed-loop inverse kinematics on the 3×n linear Jacobian with reflected-mass descent in its nullspace
//! (paper Eqs. 11–12): `θ̇ = J⁺ K e_x + N ġ₀`, `N = I − J⁺J`, `ġ₀ = −α ∂m_u/∂θ` (or `+α` to maximise), integrated
//! by forward Euler. `J⁺ = Jᵀ (J Jᵀ + λ² I)⁻¹` is damped so steps stay bounded near singularities.
//! With a target orientation the task is 6-D (position and orientation) and the nullspace shrinks accordingly.
//!
//! [`ClikSampler`] turns target tip positions into configurations, each solved from the stored configuration whose
//! tip is nearest to the target, so samples stay on one smooth IK branch.

use std::sync::{Arc, Mutex};

use nalgebra::{DMatrix, Matrix3, Matrix6, Vector3, Vector6};

use crate::error::{Error, Result};
use crate::kinematics::{forward_kinematics, point_jacobian, point_position};
use crate::objective::RmSense;
use crate::reflected_mass::{reflected_mass_gradient, RmOptions};
use crate::robot::{BodyPoint, RobotModel};
use crate::workspace::Workspace;

/// The nullspace objective: move RM along `direction` down (or up).
#[derive(Clone, Debug)]
pub struct NullspaceSettings {
    pub direction: Vector3<f64>,
    pub sense: RmSense,
    /// Gradient step α (rad per kg/rad).
    pub step: f64,
    /// Largest nullspace step per iteration (rad).
    pub max_step: f64,
    /// Largest total nullspace motion of one solve (rad): the descent improves the seed's neighbourhood rather
    /// than carrying the arm to a far-off local minimum, where a planner's tree cannot follow.
    pub max_travel: f64,
}

impl NullspaceSettings {
    pub const DEFAULT_MAX_TRAVEL: f64 = 0.5;
}

#[derive(Clone, Debug)]
pub struct ClikSettings {
    /// Point that is steered to the target (default: the tip).
    pub point: BodyPoint,
    /// Optional target orientation of the tip frame (world axes).
    pub orientation: Option<Matrix3<f64>>,
    /// Position tolerance (m).
    pub tolerance: f64,
    /// Orientation tolerance (rad), with a target orientation.
    pub orientation_tolerance: f64,
    pub max_iterations: usize,
    /// Gain K on the task error per Euler step.
    pub gain: f64,
    /// λ² of the damped pseudo-inverse (m²).
    pub damping: f64,
    /// Largest joint step per iteration (rad).
    pub max_step: f64,
    /// RM descent in the nullspace; `None` is plain CLIK (the paper's baseline).
    pub nullspace: Option<NullspaceSettings>,
}

impl ClikSettings {
    pub fn new(model: &RobotModel) -> ClikSettings {
        ClikSettings {
            point: model.tip_point(),
            orientation: None,
            tolerance: 1e-4,
            orientation_tolerance: 1e-3,
            max_iterations: 200,
            gain: 1.0,
            damping: 1e-4,
            max_step: 0.2,
            nullspace: None,
        }
    }

    pub fn with_nullspace(mut self, direction: Vector3<f64>, sense: RmSense) -> ClikSettings {
        self.nullspace = Some(NullspaceSettings {
            direction,
            sense,
            step: 0.5,
            max_step: 0.1,
            max_travel: NullspaceSettings::DEFAULT_MAX_TRAVEL,
        });
        self
    }

    pub fn validate(&self, model: &RobotModel) -> Result<()> {
        let positive = [self.tolerance, self.orientation_tolerance, self.gain, self.max_step];
        if positive.iter().any(|v| !(v.is_finite() && *v > 0.0)) || self.damping.is_nan() || self.damping < 0.0 {
            return Err(Error::Invalid("CLIK tolerances, gain and step must be positive".into()));
        }
        if self.max_iterations == 0 || self.point.body >= model.dof() {
            return Err(Error::Invalid("CLIK needs iterations and a point on the chain".into()));
        }
        if let Some(ns) = &self.nullspace {
            if !(ns.step.is_finite() && ns.step >= 0.0 && ns.max_step > 0.0) {
                return Err(Error::Invalid("nullspace step must be >= 0".into()));
            }
            if ns.max_travel.is_nan() || ns.max_travel <= 0.0 {
                return Err(Error::Invalid(format!("nullspace travel must be > 0, got {}", ns.max_travel)));
            }
        }
        Ok(())
    }
}

/// Task errors (m, rad) above this are scaled down to it before the solve: the direction is kept, and no
/// reachable target is that far.
const MAX_TASK_ERROR: f64 = 10.0;

/// Outcome of a converged solve.
#[derive(Clone, Copy, Debug)]
pub struct ClikSolution {
    pub iterations: usize,
    pub position_error: f64,
}

/// Buffers reused across solves.
pub struct ClikWorkspace {
    ws: Workspace,
    jacobian: DMatrix<f64>,
    gradient: Vec<f64>,
    step: Vec<f64>,
}

impl ClikWorkspace {
    pub fn new(model: &RobotModel) -> ClikWorkspace {
        let n = model.dof();
        ClikWorkspace {
            ws: Workspace::new(model),
            jacobian: DMatrix::zeros(6, n),
            gradient: vec![0.0; n],
            step: vec![0.0; n],
        }
    }
}

fn clamp_to_limits(model: &RobotModel, q: &mut [f64]) {
    for (v, j) in q.iter_mut().zip(model.joints()) {
        *v = v.clamp(j.lower, j.upper);
    }
}

fn scale_to_norm(v: &mut [f64], max_norm: f64) -> f64 {
    let norm = v.iter().map(|x| x * x).sum::<f64>().sqrt();
    if norm > max_norm {
        v.iter_mut().for_each(|x| *x *= max_norm / norm);
        max_norm
    } else {
        norm
    }
}

/// Steer `settings.point` to `target` from `seed`, writing the configuration into `q`. `None` when it does not
/// converge within the iteration budget (unreachable target, joint limits in the way).
pub fn solve(
    model: &RobotModel,
    buffers: &mut ClikWorkspace,
    seed: &[f64],
    target: &Vector3<f64>,
    settings: &ClikSettings,
    q: &mut [f64],
) -> Option<ClikSolution> {
    if model.check_configuration(seed).is_err() || q.len() != model.dof() || !target.iter().all(|v| v.is_finite()) {
        return None;
    }
    let n = model.dof();
    let rows = if settings.orientation.is_some() { 6 } else { 3 };
    q.copy_from_slice(seed);
    clamp_to_limits(model, q);
    let rm_options = RmOptions::default();
    // Nullspace descent for at most `max_iterations`, then plain task iterations to settle the position (the
    // nullspace steps disturb it at second order).
    let settle = 50;
    let mut travel = 0.0;
    for iteration in 0..settings.max_iterations + settle {
        // A task as wide as the arm (6-D on six joints) leaves no nullspace: only damping residue to chase.
        let nullspace = settings
            .nullspace
            .as_ref()
            .filter(|ns| n > rows && iteration < settings.max_iterations && travel < ns.max_travel);
        forward_kinematics(model, &mut buffers.ws, q);
        let position = point_position(&buffers.ws, &settings.point);
        let mut error = [0.0; 6];
        let e_x = target - position;
        error[..3].copy_from_slice(e_x.as_slice());
        let mut orientation_error = 0.0;
        if let Some(goal) = &settings.orientation {
            let last = model.dof() - 1;
            let current = buffers.ws.body_rotation(last) * model.tip_offset().0;
            let e_o = crate::spatial::rotation_error(goal, &current);
            orientation_error = e_o.norm();
            error[3..].copy_from_slice(e_o.as_slice());
        }
        let position_error = e_x.norm();
        point_jacobian(model, &buffers.ws, &settings.point, &mut buffers.jacobian);
        let j = &buffers.jacobian;
        // J⁺ v = Jᵀ (J Jᵀ + λ² I)⁻¹ v, in a fixed 6×6 system: rows beyond the task are identity and zero.
        let mut jjt = Matrix6::identity();
        for r in 0..rows {
            for c in 0..rows {
                let dot: f64 = (0..n).map(|k| j[(r, k)] * j[(c, k)]).sum();
                jjt[(r, c)] = dot + if r == c { settings.damping } else { 0.0 };
            }
        }
        let chol = jjt.cholesky()?;
        // Far-off targets (beyond any arm's reach) would overflow the solve; the step is scaled down anyway.
        let mut e = Vector6::from_row_slice(&error);
        let error_norm = e.norm();
        if !error_norm.is_finite() {
            return None;
        }
        if error_norm > MAX_TASK_ERROR {
            e *= MAX_TASK_ERROR / error_norm;
        }
        let e = e * settings.gain;
        let y = chol.solve(&e);
        for k in 0..n {
            buffers.step[k] = (0..rows).map(|r| j[(r, k)] * y[r]).sum();
        }
        let mut nullspace_norm = 0.0;
        if let Some(ns) = nullspace {
            let sign = match ns.sense {
                RmSense::Minimize => -1.0,
                RmSense::Maximize => 1.0,
            };
            reflected_mass_gradient(
                model,
                &mut buffers.ws,
                q,
                &ns.direction,
                &settings.point,
                &rm_options,
                &mut buffers.gradient,
            )
            .ok()?;
            // g₀ = ∓α ∂m/∂q, then N g₀ = g₀ − J⁺ (J g₀)
            let g0 = &mut buffers.gradient;
            g0.iter_mut().for_each(|g| *g *= sign * ns.step);
            let mut j_g0 = Vector6::zeros();
            for r in 0..rows {
                j_g0[r] = (0..n).map(|k| j[(r, k)] * g0[k]).sum();
            }
            let z = chol.solve(&j_g0);
            for k in 0..n {
                g0[k] -= (0..rows).map(|r| j[(r, k)] * z[r]).sum::<f64>();
            }
            nullspace_norm = scale_to_norm(g0, ns.max_step.min(ns.max_travel - travel));
            travel += nullspace_norm;
            buffers.step.iter_mut().zip(g0.iter()).for_each(|(s, p)| *s += p);
        }
        let converged = position_error < settings.tolerance
            && orientation_error < settings.orientation_tolerance
            && nullspace_norm < 1e-3;
        if converged {
            return Some(ClikSolution { iterations: iteration, position_error });
        }
        if !buffers.step.iter().all(|s| s.is_finite()) {
            return None;
        }
        scale_to_norm(&mut buffers.step, settings.max_step);
        q.iter_mut().zip(&buffers.step).for_each(|(v, s)| *v += s);
        clamp_to_limits(model, q);
    }
    None
}

struct SamplerState {
    buffers: ClikWorkspace,
    /// Known configurations with their point positions: seeds for the next solves.
    pool: Vec<(Vector3<f64>, Vec<f64>)>,
    next_replaced: usize,
    attempts: u64,
    successes: u64,
}

/// Target positions → configurations by CLIK from the nearest known configuration. Safe to share.
/// The CLIK state sampler's schedule of the nullspace RM descent (C++ `rmplan::ClikStateSampler` and Python's
/// `rmplan.ompl.ClikStateSampler` both ask here): whether the sample drawn after `drawn` others descends. Of the
/// first [`EARLY_SAMPLES`] only one in [`EARLY_DESCENT_EVERY`] does: the descent carries samples away from their
/// seeds, towards RM minima the tree cannot reach yet, and plain samples grow it everywhere first (the 182 cube
/// tasks in the paper scene, seed 1: with descent on every sample and no travel limit 8 went unsolved, on every
/// other sample 3, with this schedule none).
pub fn sample_descends(drawn: u64) -> bool {
    drawn >= EARLY_SAMPLES || drawn % EARLY_DESCENT_EVERY == EARLY_DESCENT_EVERY - 1
}

/// See [`sample_descends`].
pub const EARLY_SAMPLES: u64 = 600;
pub const EARLY_DESCENT_EVERY: u64 = 3;

pub struct ClikSampler {
    model: Arc<RobotModel>,
    settings: ClikSettings,
    /// `settings` without the nullspace term, for the solves that do not descend (see [`ClikSampler::sample`]).
    plain: ClikSettings,
    state: Mutex<SamplerState>,
}

impl ClikSampler {
    pub const POOL_CAPACITY: usize = 4096;

    pub fn new(model: Arc<RobotModel>, settings: ClikSettings) -> Result<ClikSampler> {
        settings.validate(&model)?;
        let buffers = ClikWorkspace::new(&model);
        let state = SamplerState { buffers, pool: Vec::new(), next_replaced: 0, attempts: 0, successes: 0 };
        let plain = ClikSettings { nullspace: None, ..settings.clone() };
        Ok(ClikSampler { model, settings, plain, state: Mutex::new(state) })
    }

    pub fn settings(&self) -> &ClikSettings {
        &self.settings
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, SamplerState> {
        self.state.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
    }

    fn remember(&self, state: &mut SamplerState, q: &[f64]) {
        forward_kinematics(&self.model, &mut state.buffers.ws, q);
        let p = point_position(&state.buffers.ws, &self.settings.point);
        if state.pool.len() < Self::POOL_CAPACITY {
            state.pool.push((p, q.to_vec()));
        } else {
            // Keep the first entries (start, goal seeds); cycle through the rest.
            let i = 8 + state.next_replaced % (Self::POOL_CAPACITY - 8);
            state.pool[i] = (p, q.to_vec());
            state.next_replaced += 1;
        }
    }

    /// Add a configuration to seed from (the start state, a known goal configuration).
    pub fn add_seed(&self, q: &[f64]) -> Result<()> {
        self.model.check_configuration(q)?;
        let mut state = self.lock();
        self.remember(&mut state, q);
        Ok(())
    }

    /// Solve for `target`, from `near` when given, else from the stored configuration nearest to the target;
    /// with the nullspace term of the settings when `descend` is set, plain CLIK otherwise.
    /// Successful solutions join the seed pool when `remember` is set (callers that check validity first pass
    /// false and [`ClikSampler::add_seed`] the valid ones, so the pool does not drift into collisions).
    /// Writes into `q`; false when CLIK did not converge.
    pub fn sample(
        &self,
        target: &Vector3<f64>,
        near: Option<&[f64]>,
        q: &mut [f64],
        remember: bool,
        descend: bool,
    ) -> bool {
        let mut guard = self.lock();
        let state = &mut *guard;
        state.attempts += 1;
        let seed: Vec<f64> = match near {
            Some(near) => near.to_vec(),
            None => state
                .pool
                .iter()
                .min_by(|a, b| (a.0 - target).norm_squared().total_cmp(&(b.0 - target).norm_squared()))
                .map(|(_, q)| q.clone())
                .unwrap_or_else(|| self.model.neutral_configuration()),
        };
        let settings = if descend { &self.settings } else { &self.plain };
        if solve(&self.model, &mut state.buffers, &seed, target, settings, q).is_none() {
            return false;
        }
        state.successes += 1;
        if remember {
            self.remember(state, q);
        }
        true
    }

    /// `(attempts, successes)` so far.
    pub fn statistics(&self) -> (u64, u64) {
        let s = self.lock();
        (s.attempts, s.successes)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reflected_mass::reflected_mass;
    use crate::urdf::ChainSpec;

    fn ur5() -> Arc<RobotModel> {
        Arc::new(
            RobotModel::from_urdf_file(concat!(env!("CARGO_MANIFEST_DIR"), "/robots/ur5.urdf"), &ChainSpec::default())
                .unwrap(),
        )
    }

    const START: [f64; 6] = [1.383, -0.933, -1.989, -1.790, 1.571, -0.188];

    #[test]
    fn reaches_the_paper_goal_and_the_nullspace_lowers_rm() {
        let model = ur5();
        let goal = Vector3::new(0.55, 0.0, 0.234);
        let plain = ClikSettings::new(&model);
        let unlimited = |mut s: ClikSettings| {
            s.nullspace.as_mut().unwrap().max_travel = f64::INFINITY;
            s
        };
        let descent = unlimited(ClikSettings::new(&model).with_nullspace(Vector3::x(), RmSense::Minimize));
        let raise = unlimited(ClikSettings::new(&model).with_nullspace(Vector3::x(), RmSense::Maximize));
        let local = ClikSettings::new(&model).with_nullspace(Vector3::x(), RmSense::Minimize);
        let mut buffers = ClikWorkspace::new(&model);
        let mut ws = Workspace::new(&model);
        let tip = model.tip_point();
        let rm_of = |ws: &mut Workspace, q: &[f64]| {
            reflected_mass(&model, ws, q, &Vector3::x(), &tip, &RmOptions::default()).unwrap().value
        };
        let mut results = Vec::new();
        for settings in [&plain, &descent, &raise, &local] {
            let mut q = [0.0; 6];
            let sol = solve(&model, &mut buffers, &START, &goal, settings, &mut q).expect("converges");
            assert!(sol.position_error < 1e-4);
            forward_kinematics(&model, &mut ws, &q);
            assert!((point_position(&ws, &tip) - goal).norm() < 1e-4);
            results.push(rm_of(&mut ws, &q));
        }
        let (plain_rm, low_rm, high_rm, local_rm) = (results[0], results[1], results[2], results[3]);
        assert!(low_rm < 0.8 * plain_rm, "nullspace descent must lower RM: {low_rm} vs plain {plain_rm}");
        assert!(high_rm > plain_rm, "ascent raises it: {high_rm} vs {plain_rm}");
        // The default descent stops after 0.5 rad of nullspace motion: lower than plain, not as low as unlimited.
        assert!(local_rm < plain_rm && local_rm > low_rm, "{local_rm} between {low_rm} and {plain_rm}");
    }

    #[test]
    fn orientation_targets_are_met() {
        let model = ur5();
        let mut buffers = ClikWorkspace::new(&model);
        let mut ws = Workspace::new(&model);
        let near = [1.2, -1.0, -1.8, -1.7, 1.5, -0.1];
        forward_kinematics(&model, &mut ws, &near);
        let (orientation, position) = crate::kinematics::tip_pose(&model, &ws);
        let mut settings = ClikSettings::new(&model);
        settings.orientation = Some(orientation);
        let mut q = [0.0; 6];
        solve(&model, &mut buffers, &START, &position, &settings, &mut q).expect("converges");
        forward_kinematics(&model, &mut ws, &q);
        let (r, p) = crate::kinematics::tip_pose(&model, &ws);
        assert!((p - position).norm() < 1e-4);
        assert!(crate::spatial::rotation_angle(&orientation, &r) < 1e-3);
    }

    #[test]
    fn unreachable_targets_fail_cleanly() {
        let model = ur5();
        let sampler = ClikSampler::new(model.clone(), ClikSettings::new(&model)).unwrap();
        sampler.add_seed(&START).unwrap();
        let mut q = [0.0; 6];
        assert!(!sampler.sample(&Vector3::new(3.0, 0.0, 0.0), None, &mut q, true, true));
        // Far beyond reach: no overflow into NaN joint values.
        assert!(!sampler.sample(&Vector3::new(1e308, 0.0, -1e308), None, &mut q, true, true));
        assert!(sampler.sample(&Vector3::new(0.4, 0.1, 0.3), None, &mut q, true, true));
        assert_eq!(sampler.statistics(), (3, 1));
        assert!(sampler.add_seed(&[0.0; 3]).is_err());
    }
}

/// The memory of a tip-goal sampler, shared by the C++ `rmplan::TipPositionGoal` and Python's
/// `rmplan.ompl.TipPositionGoal` (each face keeps its own random numbers and its CLIK calls): where each attempt
/// restarts CLIK, whether the sample descends in the nullspace, which solutions are new, and the kept samples.
#[derive(Clone, Debug, Default)]
pub struct GoalMemory {
    samples: Vec<Vec<f64>>,
    next_replaced: usize,
    drawn: u64,
    failed: u64,
}

/// Where attempt `i` of a goal sample starts CLIK.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GoalRestart {
    /// From the known configuration whose tip is nearest (the solver's memory): the first attempt of the first
    /// sample.
    Nearest,
    /// From a random perturbation of an earlier goal sample (another state on the same IK branch): the first half
    /// of the attempts once there are samples (the nearest known configuration would be an earlier sample, which
    /// CLIK would return again).
    NearEarlierSample,
    /// From a random configuration within the bounds.
    Uniform,
}

impl GoalMemory {
    /// Half-width (rad or m per joint) of the perturbation that restarts CLIK near an earlier goal sample.
    pub const RESTART_SPREAD: f64 = 0.3;
    /// Earlier samples kept for restarts and the distinctness check.
    pub const KEPT_SAMPLES: usize = 256;
    /// Joint-space distance below which a solution is the same state as an earlier sample.
    pub const SAME_STATE: f64 = 1e-9;

    pub fn restart(&self, attempt: u32, attempts: u32) -> GoalRestart {
        if !self.samples.is_empty() && attempt < attempts / 2 {
            GoalRestart::NearEarlierSample
        } else if attempt > 0 || !self.samples.is_empty() {
            GoalRestart::Uniform
        } else {
            GoalRestart::Nearest
        }
    }

    pub fn sample_count(&self) -> usize {
        self.samples.len()
    }

    /// Earlier sample `index` moved by `offsets` (each drawn in ±[`Self::RESTART_SPREAD`]), within the bounds.
    pub fn perturbed(
        &self,
        index: usize,
        offsets: &[f64],
        lower: &[f64],
        upper: &[f64],
        out: &mut [f64],
    ) -> Result<()> {
        let base = self.samples.get(index).ok_or_else(|| Error::Invalid(format!("no goal sample {index}")))?;
        if [offsets.len(), lower.len(), upper.len(), out.len()].iter().any(|&len| len != base.len()) {
            return Err(Error::Invalid(format!("a goal restart needs {} values", base.len())));
        }
        for k in 0..base.len() {
            // max then min, as numpy.clip and std::clamp do (f64::clamp would panic on crossed bounds).
            out[k] = (base[k] + offsets[k]).max(lower[k]).min(upper[k]);
        }
        Ok(())
    }

    /// Goal samples alternate between the solver's nullspace RM descent and plain CLIK: descended goal states
    /// alone can all lie where the tree cannot reach them (cube tasks ending at C2 or C13 in the paper scene went
    /// unsolved), plain ones alone leave RM at the goal to chance.
    pub fn descends(&self) -> bool {
        self.drawn % 2 == 1
    }

    /// Whether `q` differs from every kept sample.
    pub fn is_new(&self, q: &[f64]) -> bool {
        self.samples.iter().all(|s| {
            let d2: f64 = s.iter().zip(q).map(|(a, b)| (a - b) * (a - b)).sum();
            d2 > Self::SAME_STATE * Self::SAME_STATE
        })
    }

    /// The end of one goal sample: its state, or `None` where every attempt failed.
    pub fn record(&mut self, found: Option<&[f64]>) {
        self.drawn += 1;
        let Some(q) = found else {
            self.failed += 1;
            return;
        };
        if self.samples.len() < Self::KEPT_SAMPLES {
            self.samples.push(q.to_vec());
        } else {
            self.samples[self.next_replaced % Self::KEPT_SAMPLES] = q.to_vec();
            self.next_replaced += 1;
        }
    }

    /// Goal samples drawn so far and how many of them failed.
    pub fn statistics(&self) -> [u64; 2] {
        [self.drawn, self.failed]
    }
}

#[cfg(test)]
mod goal_memory_tests {
    use super::*;

    #[test]
    fn restarts_descent_and_memory_follow_the_schedule() {
        let mut memory = GoalMemory::default();
        assert_eq!(memory.restart(0, 10), GoalRestart::Nearest);
        assert_eq!(memory.restart(1, 10), GoalRestart::Uniform);
        assert!(!memory.descends());
        memory.record(Some(&[0.5, 0.5]));
        assert!(memory.descends());
        assert_eq!(memory.restart(0, 10), GoalRestart::NearEarlierSample);
        assert_eq!(memory.restart(4, 10), GoalRestart::NearEarlierSample);
        assert_eq!(memory.restart(5, 10), GoalRestart::Uniform);
        assert!(!memory.is_new(&[0.5, 0.5]) && memory.is_new(&[0.5, 0.6]));
        let mut out = [0.0; 2];
        memory.perturbed(0, &[0.3, -0.2], &[0.0, 0.0], &[0.7, 1.0], &mut out).unwrap();
        assert_eq!(out, [0.7, 0.3]);
        assert!(memory.perturbed(1, &[0.0; 2], &[0.0; 2], &[1.0; 2], &mut out).is_err());
        memory.record(None);
        assert_eq!(memory.statistics(), [2, 1]);
        for i in 0..GoalMemory::KEPT_SAMPLES + 3 {
            memory.record(Some(&[i as f64, 0.0]));
        }
        assert_eq!(memory.sample_count(), GoalMemory::KEPT_SAMPLES);
    }
}
