//! The cycle-time objective: the cost of a motion is the time it takes at the largest speed that both the joint
//! speed limits and the ISO/TS 15066 transient-contact limit of a body region allow (issue 20).
//!
//! # Cost of a motion `a → b`
//! Cut into pieces as the RM objective cuts it (at most 8, `motion_resolution` of joint travel each), a piece
//! `p → p'` takes at least
//! * `t_joint = sqrt(Σ_k ((q'_k − q_k) / v_k)²)`: the joints at their speed limits — the slowest joint's
//!   `max_k |q'_k − q_k| / v_k` would do as a bound, but it ranks every motion that moves the slowest joint as far
//!   the same however much the others move, and the timed plans came out slower with it (`bench iso`,
//!   BENCHMARKS.md) — and
//! * `t_iso = |u · Δx| / min(v_max(p), v_max(p'))`: the tip's travel along the contact direction `u` (the
//!   piece's own direction of travel, or a fixed one) at the permissible speed `v_max = F / sqrt(μ k)`, with
//!   `μ` the reduced mass of the region's effective mass and the RM along `u` at the piece's ends (the lower
//!   `v_max` of the two: the limit holds at both).
//!
//! and its cost is `max(t_joint, t_iso)` seconds. Accelerations are left out: an edge of a tree has no speed at
//! its ends; the plan itself is timed with them (the speed-limited time-optimal timing).
//!
//! # Per-state cache
//! A state's tip position and `Λ_v⁻¹` (3 × 3) are cached (the RM objective's `StateCache`), so RM along any direction — the direction of motion
//! differs for every neighbour RRT* costs a state against — is `1 / (uᵀ Λ_v⁻¹ u)`, six multiplications.
//!
//! # Heuristic
//! The slowest joint's time `max_k |Δq_k| / v_k` of the straight motion, a weighted max-norm of the joint
//! difference: every edge costs at least its own (the 2-norm is at least the max-norm) and the max-norm obeys the
//! triangle inequality, so it is admissible.

use std::sync::{Arc, Mutex};

use nalgebra::{Matrix3, Vector3};

use crate::error::{Error, Result};
use crate::iso15066::{max_transient_speed, BodyRegion};
use crate::kinematics::point_position;
use crate::objective::{along_motion, motion_pieces, RmObjective, StateCache};
use crate::reflected_mass::{inverse_linear_inertia, DEFAULT_RM_CAP_KG};
use crate::robot::{BodyPoint, RobotModel};
use crate::workspace::Workspace;

/// Settings of the cycle-time objective.
#[derive(Clone, Debug)]
pub struct SafeTimeSettings {
    /// Joint speed limits (rad/s or m/s), one per joint, all > 0.
    pub max_velocity: Vec<f64>,
    /// The body region whose transient-contact limit the tip keeps.
    pub region: BodyRegion,
    /// A fixed unit contact direction in base axes; `None`: along the tip's direction of travel.
    pub contact_direction: Option<Vector3<f64>>,
    /// Where RM and speed are taken (default: the tip).
    pub point: BodyPoint,
    /// Joint travel (rad) between evaluations along a motion; infinity: the two ends only.
    pub motion_resolution: f64,
    /// RM where `uᵀ Λ_v⁻¹ u` vanishes (a singular direction), kg.
    pub rm_cap: f64,
}

impl SafeTimeSettings {
    pub fn new(model: &RobotModel, max_velocity: Vec<f64>, region: BodyRegion) -> SafeTimeSettings {
        SafeTimeSettings {
            max_velocity,
            region,
            contact_direction: None,
            point: model.tip_point(),
            motion_resolution: crate::objective::ObjectiveSettings::DEFAULT_MOTION_RESOLUTION,
            rm_cap: DEFAULT_RM_CAP_KG,
        }
    }

    pub fn validate(&self, model: &RobotModel) -> Result<()> {
        if self.max_velocity.len() != model.dof() || self.max_velocity.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
            return Err(Error::Invalid(format!(
                "the cycle-time objective needs {} finite joint speed limits > 0",
                model.dof()
            )));
        }
        if let Some(u) = self.contact_direction {
            if !((u.norm() - 1.0).abs() < 1e-9) {
                return Err(Error::BadDirection);
            }
        }
        if !(self.motion_resolution > 0.0) {
            return Err(Error::Invalid(format!("motion resolution must be > 0 rad, got {}", self.motion_resolution)));
        }
        if !(self.rm_cap.is_finite() && self.rm_cap > 0.0) {
            return Err(Error::Invalid(format!("RM cap must be > 0 kg, got {}", self.rm_cap)));
        }
        if self.point.body >= model.dof() {
            return Err(Error::Invalid("evaluation point is not on the chain".into()));
        }
        Ok(())
    }
}

/// What the objective keeps of one state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SafeTimeTerms {
    pub position: Vector3<f64>,
    /// `Λ_v⁻¹` at the point (1/kg).
    pub inverse_inertia: Matrix3<f64>,
}

struct Evaluator {
    workspace: Workspace,
    cache: StateCache<SafeTimeTerms>,
    cut: Vec<f64>,
}

/// The cycle-time objective. Safe to share between threads.
pub struct SafeTimeObjective {
    model: Arc<RobotModel>,
    settings: SafeTimeSettings,
    evaluator: Mutex<Evaluator>,
}

impl SafeTimeObjective {
    pub fn new(model: Arc<RobotModel>, settings: SafeTimeSettings) -> Result<SafeTimeObjective> {
        settings.validate(&model)?;
        let workspace = Workspace::new(&model);
        Ok(SafeTimeObjective {
            model,
            settings,
            evaluator: Mutex::new(Evaluator {
                workspace,
                cache: StateCache::new(RmObjective::DEFAULT_CACHE_CAPACITY),
                cut: Vec::new(),
            }),
        })
    }

    pub fn settings(&self) -> &SafeTimeSettings {
        &self.settings
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Evaluator> {
        self.evaluator.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
    }

    fn evaluate(&self, workspace: &mut Workspace, q: &[f64]) -> Result<SafeTimeTerms> {
        let inverse_inertia = inverse_linear_inertia(&self.model, workspace, q, &self.settings.point)?;
        Ok(SafeTimeTerms { position: point_position(workspace, &self.settings.point), inverse_inertia })
    }

    fn terms(&self, ev: &mut Evaluator, q: &[f64]) -> Result<SafeTimeTerms> {
        let key = StateCache::<SafeTimeTerms>::key(q);
        if let Some(terms) = ev.cache.get(key, q) {
            return Ok(terms);
        }
        let terms = self.evaluate(&mut ev.workspace, q)?;
        ev.cache.insert(key, q, terms);
        Ok(terms)
    }

    /// Position and `Λ_v⁻¹` at `q`, from the cache when possible.
    pub fn state_terms(&self, q: &[f64]) -> Result<SafeTimeTerms> {
        self.terms(&mut self.lock(), q)
    }

    /// RM along unit `u` from a state's `Λ_v⁻¹`, capped where the direction is singular.
    fn rm_along(&self, terms: &SafeTimeTerms, u: &Vector3<f64>) -> f64 {
        let mobility = u.dot(&(terms.inverse_inertia * u));
        (1.0 / mobility.max(1.0 / self.settings.rm_cap)).min(self.settings.rm_cap)
    }

    /// The slowest joint's time for the straight motion `a → b` at the speed limits.
    pub fn joint_time(&self, a: &[f64], b: &[f64]) -> f64 {
        (0..a.len())
            .map(|k| self.model.joint_difference(k, a[k], b[k]).abs() / self.settings.max_velocity[k])
            .fold(0.0, f64::max)
    }

    /// The speed-scaled joint distance `sqrt(Σ (Δq_k / v_k)²)` of the straight motion: at least the joint time,
    /// and (unlike it) shorter for a motion that moves fewer joints less.
    pub fn joint_length(&self, a: &[f64], b: &[f64]) -> f64 {
        (0..a.len())
            .map(|k| (self.model.joint_difference(k, a[k], b[k]) / self.settings.max_velocity[k]).powi(2))
            .sum::<f64>()
            .sqrt()
    }

    /// The time of one piece between two evaluated states (see the module notes).
    fn piece_time(&self, from: &SafeTimeTerms, to: &SafeTimeTerms, joint_time: f64) -> f64 {
        let travel = to.position - from.position;
        let (along, u) = match self.settings.contact_direction {
            Some(u) => (u.dot(&travel).abs(), u),
            None => {
                let length = travel.norm();
                if length < 1e-12 {
                    return joint_time;
                }
                (length, travel / length)
            }
        };
        let rm = self.rm_along(from, &u).max(self.rm_along(to, &u));
        joint_time.max(along / max_transient_speed(&self.settings.region, rm))
    }

    /// The least time of the straight joint-space motion `a → b` within the joint speed limits and the region's
    /// permissible speed (s), integrated along the motion.
    pub fn motion_cost(&self, a: &[f64], b: &[f64]) -> Result<f64> {
        let mut ev = self.lock();
        let ta = self.terms(&mut ev, a)?;
        let tb = self.terms(&mut ev, b)?;
        let pieces = motion_pieces(self.model.joint_distance(a, b), self.settings.motion_resolution);
        // Every piece of the straight motion has the same joint time.
        let joint_time = self.joint_length(a, b) / pieces as f64;
        let Evaluator { workspace, cut, .. } = &mut *ev;
        let mut evaluate = |q: &[f64]| self.evaluate(workspace, q);
        let piece = |from: &SafeTimeTerms, to: &SafeTimeTerms| self.piece_time(from, to, joint_time);
        along_motion(&self.model, a, b, pieces, (ta, tb), cut, &mut evaluate, &piece)
    }

    /// An admissible lower bound on the cost of any path `a → b`: the straight motion's slowest joint's time.
    pub fn motion_cost_heuristic(&self, a: &[f64], b: &[f64]) -> f64 {
        self.joint_time(a, b)
    }

    /// The permissible speed (m/s) at `q` along unit `u` (the RM from the cached `Λ_v⁻¹`).
    pub fn permissible_speed(&self, q: &[f64], u: &Vector3<f64>) -> Result<f64> {
        let terms = self.state_terms(q)?;
        Ok(max_transient_speed(&self.settings.region, self.rm_along(&terms, u)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::iso15066::BODY_REGIONS;
    use crate::reflected_mass::{reflected_mass, RmOptions};
    use crate::urdf::ChainSpec;

    const A: [f64; 6] = [1.383, -0.933, -1.989, -1.790, 1.571, -0.188];
    const B: [f64; 6] = [0.9, -1.1, -1.7, -1.6, 1.5, 0.0];
    const C: [f64; 6] = [0.5, -1.3, -1.4, -1.5, 1.4, 0.1];

    fn ur5() -> Arc<RobotModel> {
        Arc::new(
            RobotModel::from_urdf_file(concat!(env!("CARGO_MANIFEST_DIR"), "/robots/ur5.urdf"), &ChainSpec::default())
                .unwrap(),
        )
    }

    fn region(name: &str) -> BodyRegion {
        *BODY_REGIONS.iter().find(|r| r.name.starts_with(name)).unwrap()
    }

    fn objective(name: &str) -> SafeTimeObjective {
        let model = ur5();
        let settings = SafeTimeSettings::new(&model, vec![std::f64::consts::PI; 6], region(name));
        SafeTimeObjective::new(model, settings).unwrap()
    }

    #[test]
    fn rm_from_the_cached_inverse_inertia_is_the_rm() {
        let o = objective("chest");
        let model = ur5();
        let mut ws = Workspace::new(&model);
        for u in [Vector3::x(), Vector3::new(0.3, -0.5, 0.8).normalize()] {
            let expected = reflected_mass(&model, &mut ws, &A, &u, &model.tip_point(), &RmOptions::default()).unwrap();
            let terms = o.state_terms(&A).unwrap();
            assert!((o.rm_along(&terms, &u) - expected.value).abs() < 1e-9 * expected.value);
        }
    }

    #[test]
    fn costs_are_times_bounded_by_the_joints_and_the_contact_limit() {
        let loose = objective("thighs"); // 220 N · 2 / sqrt(μ 50 kN/m): a few m/s, rarely binding
        let tight = objective("face"); // 65 N · 2 / sqrt(μ 75 kN/m): about 0.3 m/s
        for o in [&loose, &tight] {
            let ab = o.motion_cost(&A, &B).unwrap();
            assert!(ab >= o.motion_cost_heuristic(&A, &B) - 1e-15);
            assert!((ab - o.motion_cost(&B, &A).unwrap()).abs() < 1e-9 * ab, "symmetric");
            assert_eq!(o.motion_cost(&A, &A).unwrap(), 0.0);
            // Admissible along a path, too.
            let path = o.motion_cost(&A, &B).unwrap() + o.motion_cost(&B, &C).unwrap();
            assert!(path >= o.motion_cost_heuristic(&A, &C) - 1e-12);
        }
        let (l, t) = (loose.motion_cost(&A, &C).unwrap(), tight.motion_cost(&A, &C).unwrap());
        assert!(t > 1.2 * l, "the face's limit makes the motion slower: {t} against {l}");
        // Where the region's limit does not bind, a motion costs its speed-scaled joint length.
        assert!((l - loose.joint_length(&A, &C)).abs() < 1e-9 * l, "{l}");
        // The face's time is the tip's travel at about its permissible speed.
        let model = ur5();
        let mut ws = Workspace::new(&model);
        let tip = |q: &[f64], ws: &mut Workspace| {
            crate::kinematics::forward_kinematics(&model, ws, q);
            point_position(ws, &model.tip_point())
        };
        let chord = (tip(&C, &mut ws) - tip(&A, &mut ws)).norm();
        let slowest = tight.permissible_speed(&A, &(tip(&C, &mut ws) - tip(&A, &mut ws)).normalize()).unwrap();
        assert!(t > 0.5 * chord / slowest && t < 20.0 * chord / slowest, "{t} s for {chord} m at {slowest} m/s");
    }

    #[test]
    fn bad_settings_are_refused() {
        let model = ur5();
        let mut s = SafeTimeSettings::new(&model, vec![1.0; 5], region("chest"));
        assert!(SafeTimeObjective::new(model.clone(), s.clone()).is_err());
        s.max_velocity = vec![1.0, 1.0, 1.0, 1.0, 1.0, f64::NAN];
        assert!(SafeTimeObjective::new(model.clone(), s.clone()).is_err());
        s.max_velocity = vec![1.0; 6];
        s.contact_direction = Some(Vector3::new(1.0, 1.0, 0.0));
        assert!(SafeTimeObjective::new(model.clone(), s.clone()).is_err());
        s.contact_direction = Some(Vector3::z());
        assert!(SafeTimeObjective::new(model, s).is_ok());
    }
}
