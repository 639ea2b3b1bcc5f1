//! A last waypoint put back on a tip-position goal: damped Gauss–Newton steps on the tip's linear Jacobian, for
//! the searches that move the end of a path in the goal's nullspace ([`super::cma_search`]).

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

use crate::kinematics::{forward_kinematics, point_jacobian, point_position};
use crate::robot::RobotModel;
use crate::workspace::Workspace;

/// Steps at most, the tip error (m) at which they stop, and the damping of `J Jᵀ` (m², also the refinement's
/// goal step's).
const STEPS: usize = 20;
const PRECISION: f64 = 1e-10;
pub const DAMPING: f64 = 1e-8;
/// The tip may always be this close to the goal (the IK tolerance), even when it started closer.
pub const GOAL_SLACK: f64 = 1e-4;

/// How far from the goal a moved end may be (m): within `tolerance`, and no farther than it already is
/// (`error_now`) or than the IK tolerance.
pub fn goal_bound(tolerance: f64, error_now: f64) -> f64 {
    tolerance.min(error_now.max(GOAL_SLACK))
}

/// Puts configurations' tips on `goal`; one workspace, reused.
pub struct GoalProjector<'a> {
    model: &'a RobotModel,
    ws: Workspace,
    jacobian: DMatrix<f64>,
    goal: Vector3<f64>,
    /// A projection counts where the tip ends at most this far from the goal (m).
    bound: f64,
}

impl<'a> GoalProjector<'a> {
    pub fn new(model: &'a RobotModel, goal: Vector3<f64>, bound: f64) -> GoalProjector<'a> {
        GoalProjector { model, ws: Workspace::new(model), jacobian: DMatrix::zeros(6, model.dof()), goal, bound }
    }

    /// A projector whose bound keeps a path's end `last` where it is or closer ([`goal_bound`]).
    pub fn keeping(model: &'a RobotModel, goal: Vector3<f64>, tolerance: f64, last: &[f64]) -> GoalProjector<'a> {
        let mut projector = GoalProjector::new(model, goal, tolerance);
        projector.bound = goal_bound(tolerance, projector.error(last));
        projector
    }

    /// How far from the goal a projection may end (m).
    pub fn bound(&self) -> f64 {
        self.bound
    }

    /// The tip of `q` from the goal (m).
    pub fn error(&mut self, q: &[f64]) -> f64 {
        forward_kinematics(self.model, &mut self.ws, q);
        (point_position(&self.ws, &self.model.tip_point()) - self.goal).norm()
    }

    /// Move `q` until its tip is on the goal; whether it ends within the bound.
    pub fn project(&mut self, q: &mut [f64]) -> bool {
        let tip = self.model.tip_point();
        for _ in 0..STEPS {
            forward_kinematics(self.model, &mut self.ws, q);
            let error = self.goal - point_position(&self.ws, &tip);
            if error.norm() <= PRECISION {
                return true;
            }
            point_jacobian(self.model, &self.ws, &tip, &mut self.jacobian);
            let j = self.jacobian.fixed_rows::<3>(0).into_owned();
            let gram: Matrix3<f64> = &j * j.transpose() + Matrix3::identity() * DAMPING;
            let Some(inverse) = gram.try_inverse() else { return false };
            let step: DVector<f64> = j.transpose() * (inverse * error);
            q.iter_mut().zip(step.iter()).for_each(|(v, s)| *v += s);
            if !q.iter().all(|v| v.is_finite()) {
                return false;
            }
        }
        self.error(q) <= self.bound
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::urdf::{parse_urdf_file, ChainSpec};

    #[test]
    fn a_moved_configuration_comes_back_to_the_goal_and_an_unreachable_goal_fails() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let parsed = parse_urdf_file(&root.join("robots/ur5.urdf")).unwrap();
        let model = RobotModel::from_urdf(&parsed, &ChainSpec::new(None, None)).unwrap();
        let q0 = [1.383, -0.933, -1.989, -1.790, 1.571, -0.188];
        let mut ws = Workspace::new(&model);
        forward_kinematics(&model, &mut ws, &q0);
        let goal = point_position(&ws, &model.tip_point());
        let mut projector = GoalProjector::new(&model, goal, 1e-6);
        let mut q: Vec<f64> = q0.iter().enumerate().map(|(j, v)| v + 0.05 * (j as f64 - 2.5)).collect();
        assert!(projector.error(&q) > 0.01);
        assert!(projector.project(&mut q));
        assert!(projector.error(&q) <= 1e-9, "{}", projector.error(&q));
        // 3 m away: beyond the UR5's reach.
        let mut far = GoalProjector::new(&model, Vector3::new(3.0, 0.0, 0.0), 1e-6);
        let mut q = q0.to_vec();
        assert!(!far.project(&mut q));
    }
}
