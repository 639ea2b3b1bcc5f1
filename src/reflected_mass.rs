//! Reflected mass `m_u(q) = 1 / (uᵀ Λ_v⁻¹ u)`, `Λ_v⁻¹ = J_v M⁻¹ J_vᵀ` (Khatib 1995), its closed-form gradient,
//! and the worst-case direction.
//!
//! # Gradient
//! With `w = J_vᵀ u`, `x = M⁻¹ w` and `s = wᵀ x = 1/m`:
//! `∂s/∂q_k = 2 uᵀ (∂J_v/∂q_k) x − xᵀ (∂M/∂q_k) x`.
//! Both terms come from one O(n) pass with `x` read as a joint velocity. Let `V_i = Σ_{j≤i} S_j x_j` be the twist
//! of body `i` and `H_k = Σ_{i≥k} I_i V_i` the momentum of everything outboard of joint `k` (world coordinates).
//! * `xᵀ (∂M/∂q_k) x = 2 ∂T/∂q_k = −2 (S_k × V_k) · H_k` — moving joint `k` rigidly turns the outboard bodies,
//!   changing their inertias and the outboard joint axes.
//! * `(∂J_v/∂q_k) x` is the change of the point's velocity: the outboard twist changes by `S_k × (V_b − V_k)` and
//!   the point itself moves with `S_k`.
//!
//! # Singular configurations
//! Where `J_vᵀ u → 0` (the point cannot move along `u`), `s → 0` and the RM grows without bound. Below
//! `s_min = 1 / cap` the value follows the tangent of `1/s` at `s_min`: `m = cap (2 − s·cap)`, which is continuous
//! with a continuous gradient, never above `2·cap`, and still points away from the singularity. Results carry a
//! `saturated` flag there. Everything above the cap is exact.

use nalgebra::{Matrix3, Vector3};
use serde::Serialize;

use crate::crba;
use crate::error::{Error, Result};
use crate::kinematics::{self, point_position};
use crate::robot::{BodyPoint, RobotModel};
use crate::spatial::{Force, Motion};
use crate::workspace::Workspace;

/// Default RM cap (kg): far above any arm's real RM away from singularities, low enough to stay well scaled.
pub const DEFAULT_RM_CAP_KG: f64 = 1000.0;

/// How RM is evaluated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RmOptions {
    /// Largest exact RM value (kg); see the module notes on singular configurations.
    pub cap: f64,
}

impl Default for RmOptions {
    fn default() -> Self {
        RmOptions { cap: DEFAULT_RM_CAP_KG }
    }
}

impl RmOptions {
    pub fn with_cap(cap: f64) -> Result<RmOptions> {
        if cap.is_finite() && cap > 0.0 {
            Ok(RmOptions { cap })
        } else {
            Err(Error::Invalid(format!("RM cap must be a positive finite mass, got {cap}")))
        }
    }

    /// `(m, dm/ds)` from `s = uᵀ Λ_v⁻¹ u`, with the saturation of the module notes.
    #[inline]
    fn value_from_inverse(&self, s: f64) -> (ReflectedMass, f64) {
        let s_min = 1.0 / self.cap;
        if s >= s_min {
            let m = 1.0 / s;
            (ReflectedMass { value: m, saturated: false }, -m * m)
        } else {
            let m = self.cap * (2.0 - s.max(0.0) * self.cap);
            (ReflectedMass { value: m, saturated: true }, -self.cap * self.cap)
        }
    }
}

/// An RM value (kg). `saturated` marks a (near-)singular configuration where the value is capped.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ReflectedMass {
    pub value: f64,
    pub saturated: bool,
}

/// The direction of largest RM at a configuration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WorstCase {
    pub rm: ReflectedMass,
    /// Unit direction; its sign is arbitrary (RM is even in `u`), fixed so the largest component is positive.
    pub direction: Vector3<f64>,
}

/// A unit direction from any finite, non-zero 3-vector.
pub fn unit_direction(u: [f64; 3]) -> Result<Vector3<f64>> {
    let v = Vector3::from(u);
    let norm = v.norm();
    if !norm.is_finite() || norm < 1e-12 {
        return Err(Error::BadDirection);
    }
    Ok(v / norm)
}

/// Check `q`, then forward kinematics, mass matrix and its factor.
fn prepare(model: &RobotModel, ws: &mut Workspace, q: &[f64]) -> Result<()> {
    model.check_configuration(q)?;
    kinematics::forward_kinematics(model, ws, q);
    crba::mass_matrix(model, ws);
    crba::factorize(ws)
}

fn check_point(model: &RobotModel, point: &BodyPoint) -> Result<()> {
    if point.body >= model.dof() || !point.local.iter().all(|v| v.is_finite()) {
        return Err(Error::Invalid(format!("body point must be on bodies 0..{} with finite coordinates", model.dof())));
    }
    Ok(())
}

/// `w = J_vᵀ u` into `ws.vec_a`, then `y = L⁻¹ w` into `ws.vec_b`; returns `s = |y|² = wᵀ M⁻¹ w`.
fn inverse_along(ws: &mut Workspace, u: &Vector3<f64>, p: &Vector3<f64>, body: usize) -> f64 {
    let n = ws.vec_a.len();
    for k in 0..n {
        // u · (v_k + ω_k × p) = u · v_k + ω_k · (p × u)
        ws.vec_a[k] = if k <= body { kinematics::linear_column(ws, k, p).dot(u) } else { 0.0 };
    }
    ws.vec_b.copy_from_slice(&ws.vec_a);
    crba::solve_lower(&ws.factor, &mut ws.vec_b);
    ws.vec_b.iter().map(|y| y * y).sum()
}

/// RM at `point` along unit direction `u` for configuration `q`.
pub fn reflected_mass(
    model: &RobotModel,
    ws: &mut Workspace,
    q: &[f64],
    u: &Vector3<f64>,
    point: &BodyPoint,
    options: &RmOptions,
) -> Result<ReflectedMass> {
    check_point(model, point)?;
    prepare(model, ws, q)?;
    let p = point_position(ws, point);
    let s = inverse_along(ws, u, &p, point.body);
    Ok(options.value_from_inverse(s).0)
}

/// RM and its gradient `∂m_u/∂q` (written into `gradient`, length `dof`), in closed form.
pub fn reflected_mass_gradient(
    model: &RobotModel,
    ws: &mut Workspace,
    q: &[f64],
    u: &Vector3<f64>,
    point: &BodyPoint,
    options: &RmOptions,
    gradient: &mut [f64],
) -> Result<ReflectedMass> {
    check_point(model, point)?;
    if gradient.len() != model.dof() {
        return Err(Error::WrongDof { expected: model.dof(), got: gradient.len() });
    }
    prepare(model, ws, q)?;
    let n = model.dof();
    let b = point.body;
    let p = point_position(ws, point);
    let s = inverse_along(ws, u, &p, b);
    let (rm, dm_ds) = options.value_from_inverse(s);

    // x = M⁻¹ w, read as a joint velocity.
    crba::solve_lower_transpose(&ws.factor, &mut ws.vec_b);
    let mut twist = Motion::ZERO;
    for k in 0..n {
        twist = twist + ws.subspaces[k].scaled(ws.vec_b[k]);
        ws.velocities[k] = twist;
    }
    let mut outboard = Force::default();
    for k in (0..n).rev() {
        outboard += ws.body_inertias[k].apply(&ws.velocities[k]);
        ws.momenta[k] = outboard;
    }
    let point_twist = ws.velocities[b];
    for k in 0..n {
        let s_k = ws.subspaces[k];
        // −xᵀ (∂M/∂q_k) x
        let mut ds = 2.0 * s_k.cross(&ws.velocities[k]).dot(&ws.momenta[k]);
        if k <= b {
            let d_twist = s_k.cross(&(point_twist - ws.velocities[k]));
            let d_point_velocity = d_twist.velocity_at(&p) + point_twist.ang.cross(&s_k.velocity_at(&p));
            ds += 2.0 * u.dot(&d_point_velocity);
        }
        gradient[k] = dm_ds * ds;
    }
    Ok(rm)
}

/// `Λ_v⁻¹ = J_v M⁻¹ J_vᵀ` at `point` (3×3, world axes).
pub fn inverse_linear_inertia(
    model: &RobotModel,
    ws: &mut Workspace,
    q: &[f64],
    point: &BodyPoint,
) -> Result<Matrix3<f64>> {
    check_point(model, point)?;
    prepare(model, ws, q)?;
    let p = point_position(ws, point);
    let n = model.dof();
    for k in 0..n {
        let v = if k <= point.body { kinematics::linear_column(ws, k, &p) } else { Vector3::zeros() };
        for axis in 0..3 {
            ws.columns[axis][k] = v[axis];
        }
    }
    for column in ws.columns.iter_mut() {
        crba::solve_lower(&ws.factor, column);
    }
    let c = &ws.columns;
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    Ok(Matrix3::from_fn(|i, j| dot(&c[i], &c[j])))
}

/// The largest RM over all unit directions at `point`, and its direction: `1/λ_min(Λ_v⁻¹)` and the eigenvector.
pub fn worst_case(
    model: &RobotModel,
    ws: &mut Workspace,
    q: &[f64],
    point: &BodyPoint,
    options: &RmOptions,
) -> Result<WorstCase> {
    let lv_inv = inverse_linear_inertia(model, ws, q, point)?;
    let eigen = lv_inv.symmetric_eigen();
    let i = eigen.eigenvalues.imin();
    let mut direction: Vector3<f64> = eigen.eigenvectors.column(i).into_owned().normalize();
    if direction[direction.iamax()] < 0.0 {
        direction = -direction;
    }
    Ok(WorstCase { rm: options.value_from_inverse(eigen.eigenvalues[i]).0, direction })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::urdf::ChainSpec;

    fn ur5() -> RobotModel {
        RobotModel::from_urdf_file(concat!(env!("CARGO_MANIFEST_DIR"), "/robots/ur5.urdf"), &ChainSpec::default())
            .unwrap()
    }

    const PAPER_Q: [f64; 6] = [1.383, -0.933, -1.989, -1.790, 1.571, -0.188];

    #[test]
    fn gradient_matches_central_differences_of_own_value() {
        let model = ur5();
        let mut ws = Workspace::new(&model);
        let u = unit_direction([0.3, -0.5, 0.8]).unwrap();
        let opts = RmOptions::default();
        for point in [model.tip_point(), BodyPoint { body: 2, local: Vector3::new(-0.1, 0.02, 0.03) }] {
            let mut grad = vec![0.0; 6];
            reflected_mass_gradient(&model, &mut ws, &PAPER_Q, &u, &point, &opts, &mut grad).unwrap();
            for k in 0..6 {
                let h = 1e-6;
                let mut qp = PAPER_Q;
                let mut qm = PAPER_Q;
                qp[k] += h;
                qm[k] -= h;
                let fp = reflected_mass(&model, &mut ws, &qp, &u, &point, &opts).unwrap().value;
                let fm = reflected_mass(&model, &mut ws, &qm, &u, &point, &opts).unwrap().value;
                let fd = (fp - fm) / (2.0 * h);
                assert!((fd - grad[k]).abs() < 1e-6 * (1.0 + fd.abs()), "k={k} fd={fd} analytic={}", grad[k]);
            }
        }
    }

    #[test]
    fn saturation_is_finite_and_continuous() {
        let model = ur5();
        let mut ws = Workspace::new(&model);
        // Stretched out along x with the wrist folded: straight up is (nearly) unreachable.
        let q = [0.0, -std::f64::consts::FRAC_PI_2, 0.0, -std::f64::consts::FRAC_PI_2, 0.0, 0.0];
        let u = unit_direction([0.0, 0.0, 1.0]).unwrap();
        let opts = RmOptions::with_cap(5.0).unwrap();
        let mut grad = vec![0.0; 6];
        let rm = reflected_mass_gradient(&model, &mut ws, &q, &u, &model.tip_point(), &opts, &mut grad).unwrap();
        assert!(rm.value.is_finite() && rm.value <= 10.0);
        assert!(grad.iter().all(|g| g.is_finite()));
        // The tangent extension meets 1/s at the cap.
        let (at_cap, slope) = opts.value_from_inverse(1.0 / 5.0);
        let (below, slope_below) = opts.value_from_inverse(1.0 / 5.0 - 1e-12);
        assert!((at_cap.value - 5.0).abs() < 1e-12 && (below.value - 5.0).abs() < 1e-9 && below.saturated);
        assert!((slope - slope_below).abs() < 1e-9);
        assert!(opts.value_from_inverse(0.0).0.value == 10.0);
    }

    /// A slider (prismatic x) carrying an arm (revolute z) with a point mass at its end: closed-form M and RM.
    const SLIDER_ARM: &str = r#"<robot name="slider">
      <link name="world"/>
      <link name="carriage"><inertial><origin xyz="0 0 0"/><mass value="2"/>
        <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>
      <link name="arm"><inertial><origin xyz="0.5 0 0"/><mass value="1"/>
        <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>
      <link name="tip"/>
      <joint name="slide" type="prismatic"><parent link="world"/><child link="carriage"/><axis xyz="1 0 0"/>
        <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
      <joint name="turn" type="continuous"><parent link="carriage"/><child link="arm"/><axis xyz="0 0 1"/>
        <limit effort="1" velocity="1"/></joint>
      <joint name="fix" type="fixed"><parent link="arm"/><child link="tip"/><origin xyz="0.5 0 0"/></joint>
    </robot>"#;

    #[test]
    fn prismatic_chain_matches_closed_form() {
        let model = RobotModel::from_urdf_str(SLIDER_ARM, &ChainSpec::default()).unwrap();
        let mut ws = Workspace::new(&model);
        let opts = RmOptions::default();
        let tip = model.tip_point();
        for &theta in &[0.3f64, 1.1, -2.0] {
            let q = [0.2, theta];
            crate::kinematics::forward_kinematics(&model, &mut ws, &q);
            crate::crba::mass_matrix(&model, &mut ws);
            // M = [[m1 + m2, -m2 l s], [-m2 l s, m2 l²]] with m1 = 2, m2 = 1, l = 0.5 (point mass at the tip)
            let (s_, c_) = theta.sin_cos();
            let expected = nalgebra::DMatrix::from_row_slice(2, 2, &[3.0, -0.5 * s_, -0.5 * s_, 0.25]);
            assert!((ws.mass_matrix() - &expected).amax() < 1e-14, "{}", ws.mass_matrix());
            let along = unit_direction([c_, s_, 0.0]).unwrap();
            let across = unit_direction([-s_, c_, 0.0]).unwrap();
            let rm_along = reflected_mass(&model, &mut ws, &q, &along, &tip, &opts).unwrap().value;
            let rm_across = reflected_mass(&model, &mut ws, &q, &across, &tip, &opts).unwrap().value;
            // Λ_v⁻¹ = J M⁻¹ Jᵀ in closed form for this chain
            let j = nalgebra::Matrix2::new(1.0, -0.5 * s_, 0.0, 0.5 * c_);
            let lv_inv = j * expected.fixed_view::<2, 2>(0, 0).try_inverse().unwrap() * j.transpose();
            for (u, rm) in [(along, rm_along), (across, rm_across)] {
                let u2 = nalgebra::Vector2::new(u.x, u.y);
                assert!((rm - 1.0 / (u2.transpose() * lv_inv * u2)[0]).abs() < 1e-12);
            }
            // A push along the arm drives only the slider (Jᵀu = (cos θ, 0)), but the free rotation couples in:
            // RM = det M / (cos²θ · M₁₁) = (3 − sin²θ) / cos²θ.
            assert!((rm_along - (3.0 - s_ * s_) / (c_ * c_)).abs() < 1e-12, "{rm_along}");
            // Straight up, the planar chain cannot move at all: saturated, finite.
            let up = reflected_mass(&model, &mut ws, &q, &Vector3::z(), &tip, &opts).unwrap();
            assert!(up.saturated && up.value == 2.0 * opts.cap);
            // The closed-form gradient holds for prismatic joints too.
            let u = unit_direction([0.3, 0.8, 0.0]).unwrap();
            let mut grad = [0.0; 2];
            reflected_mass_gradient(&model, &mut ws, &q, &u, &tip, &opts, &mut grad).unwrap();
            for k in 0..2 {
                let (mut qp, mut qm) = (q, q);
                qp[k] += 1e-6;
                qm[k] -= 1e-6;
                let fd = (reflected_mass(&model, &mut ws, &qp, &u, &tip, &opts).unwrap().value
                    - reflected_mass(&model, &mut ws, &qm, &u, &tip, &opts).unwrap().value)
                    / 2e-6;
                assert!((fd - grad[k]).abs() < 1e-6 * (1.0 + fd.abs()), "joint {k}: {fd} vs {}", grad[k]);
            }
        }
    }

    #[test]
    fn bad_inputs_are_errors() {
        let model = ur5();
        let mut ws = Workspace::new(&model);
        let u = unit_direction([1.0, 0.0, 0.0]).unwrap();
        let tip = model.tip_point();
        let o = RmOptions::default();
        assert!(matches!(reflected_mass(&model, &mut ws, &[0.0; 5], &u, &tip, &o), Err(Error::WrongDof { .. })));
        let q = [0.0, f64::NAN, 0.0, 0.0, 0.0, 0.0];
        assert!(matches!(reflected_mass(&model, &mut ws, &q, &u, &tip, &o), Err(Error::NonFiniteJoint { index: 1 })));
        assert!(unit_direction([0.0; 3]).is_err());
        assert!(unit_direction([f64::INFINITY, 0.0, 0.0]).is_err());
        assert!(RmOptions::with_cap(0.0).is_err());
    }
}
