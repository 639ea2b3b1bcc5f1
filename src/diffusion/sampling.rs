//! Guided denoising (the source paper's Algorithm 1): a batch of noise trajectories, the start configuration
//! imposed at every step, and the reverse mean shifted by `g = −λ₁ ∇J_RM − λ₂ ∇J_goal − λ₃ ∇J_coll`.
//!
//! * `J_RM = Σ_i m_u(θ_i)` over the waypoints after the start (minus that for maximising), its gradient from the
//!   core's closed-form `∂m_u/∂θ`.
//! * `J_goal = Σ_{i ≥ H−h} γ₁ ρ(‖x_goal − f(θ_i)‖) (+ γ₂ ‖Log(R_i R_goalᵀ)‖ with a goal orientation)`, its gradient
//!   from the kinematic Jacobian; ρ is the distance, made quadratic within [`GOAL_SMOOTHING`] of the goal (a
//!   Huber norm) so the pull does not chatter once the goal is reached.
//! * `J_coll = Σ_i ½ Σ max(0, margin − d)²` over the robot's collision spheres and the scene's obstacles at
//!   every waypoint after the start ([`crate::clearance`]), its gradient through the Jacobians of the spheres'
//!   centres: obstacle guidance as in Motion Planning Diffusion (Carvalho et al. 2023), so that the model, trained
//!   in one scene, keeps clear of obstacles it never saw; the model itself stays scene-agnostic.
//! * On the last h waypoints the RM gradient is projected onto the nullspace of the tip's position Jacobian:
//!   RM keeps improving there without pulling the tip off the goal (the paper's DM-RM loses its RM gains near the
//!   goal, where its goal term dominates).
//! * Both gradients are taken at the step's prediction of the clean trajectory, x̂₀ (clipped to the data's range
//!   and the joint limits, as the result is),
//!   rather than at the noisy τ_t, whose early-step RM gradient is that of noise; each waypoint's shift is
//!   clipped to [`GuidanceSettings::max_shift`] (model units).
//!
//! Gradients are computed per trajectory on rayon threads; the network runs on burn's flex CPU backend.

use std::time::Instant;

use burn::tensor::{Device, Tensor};
use nalgebra::{DMatrix, Matrix3, Matrix6, Vector3, Vector6};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use rayon::prelude::*;

use crate::clearance::Clearance;
use crate::diffusion::model::DiffusionModel;
use crate::error::{Error, Result};
use crate::kinematics::{forward_kinematics, point_jacobian, point_position, tip_pose};
use crate::objective::RmSense;
use crate::reflected_mass::{reflected_mass_gradient, RmOptions};
use crate::robot::RobotModel;
use crate::workspace::Workspace;

/// Distance (m) below which the goal pull falls off linearly (Huber).
pub const GOAL_SMOOTHING: f64 = 0.02;
/// The largest batch of one plan: 512 UR5 samples took 20 s on two CPU cores, so this many finish in well under
/// two minutes (4096 did not finish in 120 s).
pub const MAX_BATCH: usize = 1024;

/// RM guidance.
#[derive(Clone, Debug)]
pub struct RmGuidance {
    pub direction: Vector3<f64>,
    pub sense: RmSense,
    /// λ₁ (model units per kg/rad).
    pub weight: f64,
    /// Keep descending RM on the last h waypoints, in the nullspace of the goal.
    pub near_goal_nullspace: bool,
}

/// Obstacle guidance.
#[derive(Clone, Debug)]
pub struct CollisionGuidance {
    pub clearance: std::sync::Arc<Clearance>,
    /// λ₃ (joint-space shift per unit of the hinge's gradient, m·rad⁻¹ · m), before the shift's clip.
    pub weight: f64,
    /// Clearance (m) below which the hinge pushes.
    pub margin: f64,
}

impl CollisionGuidance {
    pub const DEFAULT_WEIGHT: f64 = 4.0;
    pub const DEFAULT_MARGIN: f64 = 0.06;
    /// The factor on the weight of a planner's second pass where the first left no valid sample.
    pub const ESCALATION: f64 = 4.0;
}

#[derive(Clone, Debug)]
pub struct GuidanceSettings {
    /// `None`: start and goal guidance only (the paper's unguided DM).
    pub rm: Option<RmGuidance>,
    /// `None`: no obstacle guidance.
    pub collision: Option<CollisionGuidance>,
    /// λ₂: the fraction of the goal error (through its Gauss-Newton step) removed per denoising step.
    pub goal_weight: f64,
    /// γ₂ / γ₁ (m per rad), with a goal orientation.
    pub orientation_weight: f64,
    pub goal_orientation: Option<Matrix3<f64>>,
    /// h: the waypoints the goal term acts on.
    pub goal_waypoints: usize,
    /// Largest shift of one waypoint per denoising step (model units).
    pub max_shift: f64,
    /// The last steps take the posterior mean without fresh noise: the small model's final steps cannot remove
    /// all of the noise added just before them, which leaves jitter between waypoints.
    pub noise_free_steps: usize,
}

impl GuidanceSettings {
    pub const DEFAULT_GOAL_WEIGHT: f64 = 1.0;
    pub const DEFAULT_RM_WEIGHT: f64 = 0.2;
    pub const DEFAULT_GOAL_WAYPOINTS: usize = 5;
    pub const DEFAULT_NOISE_FREE_STEPS: usize = 8;

    pub fn new(rm: Option<RmGuidance>) -> GuidanceSettings {
        GuidanceSettings {
            rm,
            collision: None,
            goal_weight: Self::DEFAULT_GOAL_WEIGHT,
            orientation_weight: 0.1,
            goal_orientation: None,
            goal_waypoints: Self::DEFAULT_GOAL_WAYPOINTS,
            max_shift: 0.3,
            noise_free_steps: Self::DEFAULT_NOISE_FREE_STEPS,
        }
    }
}

/// One guided batch.
pub struct SampleRequest<'a> {
    pub start: &'a [f64],
    pub goal: Vector3<f64>,
    pub batch: usize,
    pub seed: u64,
    pub guidance: &'a GuidanceSettings,
}

/// The batch's trajectories in joint space (`batch` × `horizon` × `dof`), and the time the sampling took.
pub struct SampleBatch {
    pub trajectories: Vec<Vec<Vec<f64>>>,
    pub seconds: f64,
}

struct GuidanceBuffers {
    ws: Workspace,
    jacobian: DMatrix<f64>,
    gradient: Vec<f64>,
    q: Vec<f64>,
    g: Vec<f64>,
    step: Vec<f64>,
    clearance: Vec<f64>,
}

/// Guidance shift for one trajectory `x0` (model units, `horizon × dof`), written into `shift`.
#[allow(clippy::too_many_arguments)]
fn guidance_shift(
    robot: &RobotModel,
    model: &DiffusionModel,
    settings: &GuidanceSettings,
    goal: &Vector3<f64>,
    start: &[f64],
    x0: &[f32],
    shift: &mut [f32],
    buffers: &mut GuidanceBuffers,
) {
    let n = robot.dof();
    let h = x0.len() / n;
    let norm = &model.info.normalization;
    let tip = robot.tip_point();
    let options = RmOptions::default();
    let goal_from = h.saturating_sub(settings.goal_waypoints).max(1);
    shift[..n].iter_mut().for_each(|s| *s = 0.0); // the start is imposed
    for i in 1..h {
        for k in 0..n {
            buffers.q[k] = norm.to_joint(k, x0[i * n + k] as f64, start[k]);
        }
        let mut g = std::mem::take(&mut buffers.g);
        g.clear();
        g.resize(n, 0.0);
        let near_goal = i >= goal_from;
        let rm_ok = match &settings.rm {
            Some(rm) => reflected_mass_gradient(
                robot,
                &mut buffers.ws,
                &buffers.q,
                &rm.direction,
                &tip,
                &options,
                &mut buffers.gradient,
            )
            .is_ok(),
            None => false,
        };
        if !rm_ok {
            forward_kinematics(robot, &mut buffers.ws, &buffers.q);
        }
        if near_goal {
            point_jacobian(robot, &buffers.ws, &tip, &mut buffers.jacobian);
        }
        if let (Some(rm), true) = (&settings.rm, rm_ok) {
            let sign = match rm.sense {
                RmSense::Minimize => -1.0,
                RmSense::Maximize => 1.0,
            };
            for k in 0..n {
                g[k] = sign * rm.weight * buffers.gradient[k];
            }
            if near_goal && rm.near_goal_nullspace {
                project_out_position(&buffers.jacobian, &mut g);
            }
        }
        if let Some(collision) = &settings.collision {
            buffers.clearance.iter_mut().for_each(|v| *v = 0.0);
            collision.clearance.hinge_cost(robot, &buffers.ws, collision.margin, &mut buffers.clearance);
            for k in 0..n {
                g[k] -= collision.weight * buffers.clearance[k];
            }
        }
        // Joint-space RM and clearance gradients → model units (q = q₀ + scale·x, so ∂/∂x = scale · ∂/∂q).
        for k in 0..n {
            g[k] *= norm.motion_scale[k];
        }
        if near_goal {
            // The goal term's Gauss-Newton step, J⁺ e (damped): the joint motion that removes the tip error to first
            // order, a fraction λ₂ of it per denoising step. Steps are joint displacements: ÷ scale into model units.
            let p = point_position(&buffers.ws, &tip);
            let mut e = [0.0; 6];
            e[..3].copy_from_slice((goal - p).as_slice());
            let mut rows = 3;
            if let Some(target) = &settings.goal_orientation {
                let (rotation, _) = tip_pose(robot, &buffers.ws);
                let e_o = crate::spatial::rotation_error(target, &rotation);
                e[3..].copy_from_slice((e_o * settings.orientation_weight).as_slice());
                rows = 6;
            }
            if damped_least_squares(&buffers.jacobian, &e[..rows], settings.orientation_weight, &mut buffers.step) {
                for k in 0..n {
                    g[k] += settings.goal_weight * buffers.step[k] / norm.motion_scale[k];
                }
            }
        }
        // Clip the waypoint's shift.
        let norm2: f64 = g.iter().map(|v| v * v).sum();
        let factor = if norm2.sqrt() > settings.max_shift { settings.max_shift / norm2.sqrt() } else { 1.0 };
        for k in 0..n {
            let value = g[k] * factor;
            shift[i * n + k] = if value.is_finite() { value as f32 } else { 0.0 };
        }
        buffers.g = g;
    }
}

/// `J Jᵀ + μ² I` for the first `rows` rows of `jacobian` (orientation rows scaled by `w`), in a fixed 6×6 whose
/// unused rows are the identity.
fn damped_gram(jacobian: &DMatrix<f64>, rows: usize, w: f64, damping: f64) -> Matrix6<f64> {
    let n = jacobian.ncols();
    let scale = |r: usize| if r >= 3 { w } else { 1.0 };
    let mut gram = Matrix6::identity();
    for r in 0..rows {
        for c in 0..rows {
            let dot: f64 = (0..n).map(|k| jacobian[(r, k)] * jacobian[(c, k)]).sum();
            gram[(r, c)] = scale(r) * scale(c) * dot + if r == c { damping } else { 0.0 };
        }
    }
    gram
}

/// `step = J⁺ e = Jᵀ (J Jᵀ + μ² I)⁻¹ e` for the first `e.len()` (3 or 6) rows of `jacobian`, orientation rows scaled
/// by `w` (as `e`'s are); μ² = 1e-3 keeps it bounded near singular configurations. `false` if it cannot be solved.
fn damped_least_squares(jacobian: &DMatrix<f64>, e: &[f64], w: f64, step: &mut [f64]) -> bool {
    let rows = e.len();
    let Some(cholesky) = damped_gram(jacobian, rows, w, 1e-3).cholesky() else { return false };
    let mut rhs = Vector6::zeros();
    rhs.as_mut_slice()[..rows].copy_from_slice(e);
    let y = cholesky.solve(&rhs);
    for (k, s) in step.iter_mut().enumerate() {
        *s = (0..rows).map(|r| if r >= 3 { w } else { 1.0 } * jacobian[(r, k)] * y[r]).sum();
    }
    true
}

/// `g ← (I − J⁺J) g` for the 3 position rows of `jacobian` (damped pseudo-inverse).
fn project_out_position(jacobian: &DMatrix<f64>, g: &mut [f64]) {
    let n = g.len();
    let Some(cholesky) = damped_gram(jacobian, 3, 1.0, 1e-6).cholesky() else { return };
    let mut jg = Vector6::zeros();
    for r in 0..3 {
        jg[r] = (0..n).map(|k| jacobian[(r, k)] * g[k]).sum();
    }
    let y = cholesky.solve(&jg);
    for (k, v) in g.iter_mut().enumerate() {
        *v -= (0..3).map(|r| jacobian[(r, k)] * y[r]).sum::<f64>();
    }
}

/// ε̂ for the batch `x` (`b × h × n`, all with the start `condition`) at step `t`, in two halves on rayon's
/// threads: the flex backend runs these small convolutions on one core each, so two halves use both cores
/// (0.8 s instead of 1.4 s per batch here, the same numbers).
fn predict_noise(
    model: &DiffusionModel,
    x: &[f32],
    condition: &[f32],
    t: usize,
    (b, h, n): (usize, usize, usize),
    device: &Device,
) -> Result<Vec<f32>> {
    let run = |x: &[f32], m: usize| -> Result<Vec<f32>> {
        let input = Tensor::<1>::from_floats(x, device).reshape([m, h, n]);
        let start: Vec<f32> = (0..m).flat_map(|_| condition.iter().copied()).collect();
        let start = Tensor::<1>::from_floats(start.as_slice(), device).reshape([m, n]);
        model
            .network
            .forward(input, start, &vec![t; m])
            .into_data()
            .try_into_vec::<f32>()
            .map_err(|e| Error::Invalid(format!("diffusion model output: {e:?}")))
    };
    if b >= 2 {
        let half = b / 2;
        let (a, c) = x.split_at(half * h * n);
        let (first, second) = rayon::join(|| run(a, half), || run(c, b - half));
        let mut eps = first?;
        eps.extend(second?);
        Ok(eps)
    } else {
        run(x, b)
    }
}

/// Run Algorithm 1 for one batch.
pub fn sample(
    model: &DiffusionModel,
    robot: &RobotModel,
    request: &SampleRequest,
    device: &Device,
) -> Result<SampleBatch> {
    model.check_robot(robot)?;
    robot.check_configuration(request.start)?;
    if request.batch == 0 || request.batch > MAX_BATCH {
        return Err(Error::Invalid(format!("the batch must be 1..{MAX_BATCH}, got {}", request.batch)));
    }
    if !request.goal.iter().all(|v| v.is_finite()) {
        return Err(Error::Invalid("the goal position has a non-finite value".into()));
    }
    let t0 = Instant::now();
    let (b, h, n) = (request.batch, model.info.horizon, robot.dof());
    let len = h * n;
    let norm = &model.info.normalization;
    let condition: Vec<f32> = (0..n).map(|k| norm.start_unit(k, request.start[k]) as f32).collect();
    let schedule = &model.schedule;
    let mut rng = ChaCha8Rng::seed_from_u64(request.seed);
    let mut x: Vec<f32> = (0..b * len).map(|_| StandardNormal.sample(&mut rng)).collect();
    // The start: zero motion at the first waypoint.
    let impose_start = |x: &mut [f32]| {
        for j in 0..b {
            x[j * len..j * len + n].iter_mut().for_each(|v| *v = 0.0);
        }
    };
    impose_start(&mut x);
    // The joint limits in model units (for this start): predictions and the result are projected into them.
    let unit_lower: Vec<f64> =
        robot.joints().iter().enumerate().map(|(k, j)| norm.motion_unit(k, j.lower, request.start[k])).collect();
    let unit_upper: Vec<f64> =
        robot.joints().iter().enumerate().map(|(k, j)| norm.motion_unit(k, j.upper, request.start[k])).collect();
    let mut x0 = vec![0.0f32; b * len];
    let mut shift = vec![0.0f32; b * len];
    for t in (1..=schedule.steps()).rev() {
        let eps = predict_noise(model, &x, &condition, t, (b, h, n), device)?;
        let i = t - 1;
        let (bar, beta, alpha) = (schedule.alpha_bars[i], schedule.betas[i], schedule.alphas[i]);
        let bar_prev = if i == 0 { 1.0 } else { schedule.alpha_bars[i - 1] };
        // x̂₀ from ε̂, clipped to the data range; the posterior mean from x̂₀ and x_t.
        for e in 0..b * len {
            let predicted = (x[e] as f64 - (1.0 - bar).sqrt() * eps[e] as f64) / bar.sqrt();
            let k = e % n;
            x0[e] =
                predicted.clamp(-norm.motion_limit[k], norm.motion_limit[k]).clamp(unit_lower[k], unit_upper[k]) as f32;
        }
        x0.par_chunks(len).zip(shift.par_chunks_mut(len)).for_each_init(
            || GuidanceBuffers {
                ws: Workspace::new(robot),
                jacobian: DMatrix::zeros(6, n),
                gradient: vec![0.0; n],
                q: vec![0.0; n],
                g: vec![0.0; n],
                step: vec![0.0; n],
                clearance: vec![0.0; n],
            },
            |buffers, (trajectory, out)| {
                guidance_shift(robot, model, request.guidance, &request.goal, request.start, trajectory, out, buffers)
            },
        );
        let c0 = bar_prev.sqrt() * beta / (1.0 - bar);
        let ct = alpha.sqrt() * (1.0 - bar_prev) / (1.0 - bar);
        let sigma = if t <= request.guidance.noise_free_steps { 0.0 } else { schedule.posterior_variances[i].sqrt() };
        for e in 0..b * len {
            let mean = c0 * x0[e] as f64 + ct * x[e] as f64 + shift[e] as f64;
            let z: f64 = if i > 0 { StandardNormal.sample(&mut rng) } else { 0.0 };
            x[e] = (mean + sigma * z) as f32;
        }
        impose_start(&mut x);
    }
    let trajectories = x
        .chunks(len)
        .map(|traj| {
            traj.chunks(n)
                .enumerate()
                .map(|(i, w)| {
                    if i == 0 {
                        request.start.to_vec()
                    } else {
                        robot
                            .joints()
                            .iter()
                            .enumerate()
                            .map(|(k, j)| norm.to_joint(k, w[k] as f64, request.start[k]).clamp(j.lower, j.upper))
                            .collect()
                    }
                })
                .collect()
        })
        .collect();
    Ok(SampleBatch { trajectories, seconds: t0.elapsed().as_secs_f64() })
}
