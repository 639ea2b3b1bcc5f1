//! Forward kinematics and point Jacobians, in world (base-aligned) axes.

use nalgebra::{DMatrix, Matrix3, Vector3};

use crate::robot::{BodyPoint, JointKind, RobotModel};
use crate::spatial::Motion;
use crate::workspace::Workspace;

/// Place every body and joint axis in the world for configuration `q` (length checked by the caller).
pub fn forward_kinematics(model: &RobotModel, ws: &mut Workspace, q: &[f64]) {
    debug_assert_eq!(q.len(), model.dof());
    let (mut rotation, mut position) = model.base_pose();
    for (k, joint) in model.joints().iter().enumerate() {
        let origin = position + rotation * joint.origin_translation;
        // The axis is the same in the joint frame before and after the joint's own motion.
        match joint.kind {
            JointKind::Revolute | JointKind::Continuous => {
                rotation *= joint.rotated_origin(q[k]);
                let axis = rotation * joint.axis;
                position = origin;
                ws.subspaces[k] = Motion::new(axis, origin.cross(&axis));
            }
            JointKind::Prismatic => {
                rotation *= joint.origin_rotation;
                let axis = rotation * joint.axis;
                position = origin + axis * q[k];
                ws.subspaces[k] = Motion::new(Vector3::zeros(), axis);
            }
        }
        ws.rotations[k] = rotation;
        ws.positions[k] = position;
    }
}

/// World position of a body point (after [`forward_kinematics`]).
#[inline]
pub fn point_position(ws: &Workspace, point: &BodyPoint) -> Vector3<f64> {
    ws.positions[point.body] + ws.rotations[point.body] * point.local
}

/// World placement (rotation, position) of the tip link frame.
pub fn tip_pose(model: &RobotModel, ws: &Workspace) -> (Matrix3<f64>, Vector3<f64>) {
    let last = model.dof() - 1;
    let (r, t) = model.tip_offset();
    (ws.rotations[last] * r, ws.positions[last] + ws.rotations[last] * t)
}

/// Linear velocity of the world point `p` per unit velocity of joint `k` (a column of `J_v`).
#[inline]
pub(crate) fn linear_column(ws: &Workspace, k: usize, p: &Vector3<f64>) -> Vector3<f64> {
    ws.subspaces[k].velocity_at(p)
}

/// The 6×n geometric Jacobian of a body point in world axes: rows 0–2 linear velocity of the point, rows 3–5
/// angular velocity. Columns of joints after the point's body are zero.
pub fn point_jacobian(model: &RobotModel, ws: &Workspace, point: &BodyPoint, jacobian: &mut DMatrix<f64>) {
    assert_eq!(jacobian.shape(), (6, model.dof()), "jacobian must be 6 x dof");
    let p = point_position(ws, point);
    jacobian.fill(0.0);
    for k in 0..=point.body {
        let v = linear_column(ws, k, &p);
        let w = ws.subspaces[k].ang;
        for r in 0..3 {
            jacobian[(r, k)] = v[r];
            jacobian[(r + 3, k)] = w[r];
        }
    }
}
