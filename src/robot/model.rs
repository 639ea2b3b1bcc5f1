//! The read-only chain model. Per-configuration results live in [`crate::Workspace`], never here.

use nalgebra::{Matrix3, Vector3};

use crate::error::{Error, Result};
use crate::spatial::BodyInertia;

/// How a movable joint moves.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointKind {
    /// Rotation about the axis, within position limits.
    Revolute,
    /// Rotation about the axis without position limits (limits are ±∞).
    Continuous,
    /// Translation along the axis.
    Prismatic,
}

impl JointKind {
    pub fn is_rotational(self) -> bool {
        !matches!(self, JointKind::Prismatic)
    }
}

/// One movable joint of the chain and where it sits on the body before it.
#[derive(Clone, Debug)]
pub struct Joint {
    pub name: String,
    pub kind: JointKind,
    /// Unit axis in the joint frame.
    pub axis: Vector3<f64>,
    /// Placement of the joint frame in the previous body's frame (at zero joint value); fixed joints in between
    /// are already folded in.
    pub origin_rotation: Matrix3<f64>,
    pub origin_translation: Vector3<f64>,
    /// Position limits in rad or m (±∞ for continuous joints).
    pub lower: f64,
    pub upper: f64,
    /// Velocity limit in rad/s or m/s from the URDF (0 when the URDF gives none).
    pub max_velocity: f64,
    pub max_effort: f64,
    /// `origin_rotation · [axis]×` and `origin_rotation · [axis]×²`, so that the joint's rotated frame is
    /// `origin_rotation + sin q · rodrigues[0] + (1 − cos q) · rodrigues[1]` (Rodrigues' formula, folded once).
    pub(crate) rodrigues: [Matrix3<f64>; 2],
    /// The axis is +z, by far the most common URDF convention: the rotation then only mixes two columns.
    pub(crate) axis_is_z: bool,
}

impl Joint {
    /// Cache what forward kinematics needs from the axis and origin; call after changing either.
    pub(crate) fn with_cache(mut self) -> Joint {
        let k = self.axis.cross_matrix();
        self.rodrigues = [self.origin_rotation * k, self.origin_rotation * k * k];
        self.axis_is_z = self.axis == Vector3::z();
        self
    }

    /// Rotation of the frame after this joint relative to the previous body's frame, for joint value `q`
    /// (revolute and continuous joints).
    #[inline]
    pub(crate) fn rotated_origin(&self, q: f64) -> Matrix3<f64> {
        let (s, c) = q.sin_cos();
        if self.axis_is_z {
            let r = &self.origin_rotation;
            let (x, y) = (r.column(0), r.column(1));
            Matrix3::from_columns(&[x * c + y * s, y * c - x * s, r.column(2).into_owned()])
        } else {
            self.origin_rotation + self.rodrigues[0] * s + self.rodrigues[1] * (1.0 - c)
        }
    }
}

/// Where a URDF link sits: on which moving body (`None`: the fixed base) and at which placement in that body's
/// frame. Links of side branches (locked at their zero position) are included, on the body they hang from.
#[derive(Clone, Debug)]
pub struct LinkFrame {
    pub name: String,
    pub body: Option<usize>,
    pub rotation: Matrix3<f64>,
    pub translation: Vector3<f64>,
}

/// A point rigidly attached to moving body `body`, given in that body's frame. RM can be evaluated at any such
/// point; the tip is one of them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BodyPoint {
    pub body: usize,
    pub local: Vector3<f64>,
}

/// A serial chain from a base link to a tip link. Body `k` is the rigid body moved by joint `k` (the URDF links
/// after it up to the next movable joint, and every side branch hanging off them, merged).
#[derive(Clone, Debug)]
pub struct RobotModel {
    pub(crate) name: String,
    pub(crate) base_link: String,
    pub(crate) tip_link: String,
    pub(crate) joints: Vec<Joint>,
    pub(crate) bodies: Vec<BodyInertia>,
    pub(crate) links: Vec<LinkFrame>,
    /// Placement of the tip link frame in the last body's frame.
    pub(crate) tip_rotation: Matrix3<f64>,
    pub(crate) tip_translation: Vector3<f64>,
    /// Placement of the base link in the world (identity unless set).
    pub(crate) base_rotation: Matrix3<f64>,
    pub(crate) base_translation: Vector3<f64>,
}

impl RobotModel {
    /// Number of movable joints.
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    pub fn name(&self) -> &str {
        &self.name
    }

    pub fn base_link(&self) -> &str {
        &self.base_link
    }

    pub fn tip_link(&self) -> &str {
        &self.tip_link
    }

    pub fn joints(&self) -> &[Joint] {
        &self.joints
    }

    pub fn joint_names(&self) -> Vec<String> {
        self.joints.iter().map(|j| j.name.clone()).collect()
    }

    /// Inertia of each moving body in its own frame.
    pub fn bodies(&self) -> &[BodyInertia] {
        &self.bodies
    }

    /// The URDF links below the base (chain and side branches), each with the body it rides on.
    pub fn links(&self) -> &[LinkFrame] {
        &self.links
    }

    /// Total mass moved by the joints (kg).
    pub fn moving_mass(&self) -> f64 {
        self.bodies.iter().map(|b| b.mass).sum()
    }

    /// The tip link's origin as a body point.
    pub fn tip_point(&self) -> BodyPoint {
        BodyPoint { body: self.dof() - 1, local: self.tip_translation }
    }

    /// Placement of the tip link frame in the last body's frame.
    pub fn tip_offset(&self) -> (Matrix3<f64>, Vector3<f64>) {
        (self.tip_rotation, self.tip_translation)
    }

    /// A point given in the frame of link `link` (a chain link or a locked side branch). Links of the fixed base
    /// do not move and have no RM.
    pub fn link_point(&self, link: &str, point: Vector3<f64>) -> Result<BodyPoint> {
        let frame = self.links.iter().find(|l| l.name == link).ok_or_else(|| Error::UnknownLink {
            name: link.to_string(),
            known: self.links.iter().map(|l| l.name.as_str()).collect::<Vec<_>>().join(", "),
        })?;
        let body = frame
            .body
            .ok_or_else(|| Error::Invalid(format!("link '{link}' is part of the fixed base: it does not move")))?;
        Ok(BodyPoint { body, local: frame.rotation * point + frame.translation })
    }

    /// Mount the base link at `(rotation, translation)` in the world. Jacobians, directions and positions are
    /// then all in world axes.
    pub fn set_base_pose(&mut self, rotation: Matrix3<f64>, translation: Vector3<f64>) {
        self.base_rotation = rotation;
        self.base_translation = translation;
    }

    pub fn base_pose(&self) -> (Matrix3<f64>, Vector3<f64>) {
        (self.base_rotation, self.base_translation)
    }

    /// Check a configuration: right length, finite values. Limits are not enforced here (RM is defined
    /// everywhere); planners check them.
    pub fn check_configuration(&self, q: &[f64]) -> Result<()> {
        if q.len() != self.dof() {
            return Err(Error::WrongDof { expected: self.dof(), got: q.len() });
        }
        if let Some(index) = q.iter().position(|v| !v.is_finite()) {
            return Err(Error::NonFiniteJoint { index });
        }
        Ok(())
    }

    /// Whether `q` lies within every joint's position limits.
    pub fn within_limits(&self, q: &[f64]) -> bool {
        q.len() == self.dof() && self.joints.iter().zip(q).all(|(j, &v)| v >= j.lower && v <= j.upper)
    }

    /// Difference `b − a` of joint `k`, the short way round (within [−π, π]) for a continuous joint.
    pub fn joint_difference(&self, k: usize, a: f64, b: f64) -> f64 {
        let d = b - a;
        match self.joints[k].kind {
            JointKind::Continuous => d - std::f64::consts::TAU * (d / std::f64::consts::TAU).round(),
            _ => d,
        }
    }

    /// Joint-space distance between two configurations, continuous joints the short way round (as the planner's
    /// state space measures it).
    pub fn joint_distance(&self, a: &[f64], b: &[f64]) -> f64 {
        (0..self.dof().min(a.len()).min(b.len()))
            .map(|k| self.joint_difference(k, a[k], b[k]).powi(2))
            .sum::<f64>()
            .sqrt()
    }

    /// Make a path continuous in its continuous joints: it starts at `start` exactly (the first node may differ
    /// from it by whole turns), and each node follows the one before by the short way round.
    pub fn unwrap_path(&self, start: &[f64], path: &mut [Vec<f64>]) {
        for (k, joint) in self.joints.iter().enumerate() {
            if joint.kind != JointKind::Continuous || path.is_empty() {
                continue;
            }
            let mut previous = start[k];
            for node in path.iter_mut() {
                node[k] = previous + self.joint_difference(k, previous, node[k]);
                previous = node[k];
            }
        }
    }

    /// Take whole turns off revolute joints where the limits allow, so each lies within [−π, π] if it can: the
    /// same pose, away from the far ends of wide (±2π) ranges, where a planner would have to turn a joint all the
    /// way round to reach the usual representation of nearby poses.
    pub fn fold_turns(&self, q: &mut [f64]) {
        for (v, j) in q.iter_mut().zip(&self.joints) {
            if j.kind == JointKind::Revolute {
                let folded = *v - std::f64::consts::TAU * (*v / std::f64::consts::TAU).round();
                if folded >= j.lower && folded <= j.upper {
                    *v = folded;
                }
            }
        }
    }

    /// A configuration inside the limits: zero where allowed, otherwise the middle of the range.
    pub fn neutral_configuration(&self) -> Vec<f64> {
        self.joints
            .iter()
            .map(|j| if j.lower <= 0.0 && j.upper >= 0.0 { 0.0 } else { 0.5 * (j.lower + j.upper) })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn continuous_joints_wrap_and_revolute_turns_fold() {
        let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/robots/ur5.urdf")).unwrap().replacen(
            "<joint name=\"shoulder_pan_joint\" type=\"revolute\">",
            "<joint name=\"shoulder_pan_joint\" type=\"continuous\">",
            1,
        );
        let model = RobotModel::from_urdf_str(&text, &crate::ChainSpec::default()).unwrap();
        let tau = std::f64::consts::TAU;
        // Continuous: the short way round; revolute: plain differences.
        assert!((model.joint_difference(0, 3.0, -3.0) - (tau - 6.0)).abs() < 1e-12);
        assert_eq!(model.joint_difference(1, 3.0, -3.0), -6.0);
        let a = [3.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        let b = [-3.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        assert!((model.joint_distance(&a, &b) - (tau - 6.0)).abs() < 1e-12);
        // Unwrapping starts at the start as given and never jumps.
        let mut path = vec![
            vec![-2.283, 0.0, 0.0, 0.0, 0.0, 0.0],
            vec![-3.1, 0.1, 0.0, 0.0, 0.0, 0.0],
            vec![3.1, 0.2, 0.0, 0.0, 0.0, 0.0],
        ];
        model.unwrap_path(&[4.0, 0.0, 0.0, 0.0, 0.0, 0.0], &mut path);
        assert!(
            (path[0][0] - 4.0).abs() < 1e-3 && path[1][0] > path[0][0] - 1.0 && (path[2][0] - path[1][0]).abs() < 0.1
        );
        assert_eq!(path[2][1], 0.2);
        // Whole turns of revolute joints fold towards zero where the ±2π limits allow; the elbow (±π) keeps its value.
        let mut q = [0.5, 4.108, 3.0, -5.0, 0.0, 6.0];
        model.fold_turns(&mut q);
        assert!((q[1] - (4.108 - tau)).abs() < 1e-12 && q[2] == 3.0 && (q[3] - (tau - 5.0)).abs() < 1e-12);
        assert!((q[5] - (6.0 - tau)).abs() < 1e-12);
    }

    #[test]
    fn z_axis_fast_path_equals_rodrigues() {
        let origin_rotation = *nalgebra::Rotation3::from_euler_angles(0.3, -0.7, 1.9).matrix();
        let joint = Joint {
            name: "j".into(),
            kind: JointKind::Revolute,
            axis: Vector3::z(),
            origin_rotation,
            origin_translation: Vector3::zeros(),
            lower: -1.0,
            upper: 1.0,
            max_velocity: 1.0,
            max_effort: 1.0,
            rodrigues: [Matrix3::zeros(); 2],
            axis_is_z: false,
        }
        .with_cache();
        assert!(joint.axis_is_z);
        for q in [-2.0, 0.0, 0.4, 3.0] {
            let (s, c) = f64::sin_cos(q);
            let generic = joint.origin_rotation + joint.rodrigues[0] * s + joint.rodrigues[1] * (1.0 - c);
            let reference = origin_rotation * crate::spatial::rotation_about(&Vector3::z(), q);
            assert!((joint.rotated_origin(q) - generic).norm() < 1e-15);
            assert!((generic - reference).norm() < 1e-15);
        }
        let tilted = Joint { axis: Vector3::new(0.0, 0.6, 0.8), ..joint }.with_cache();
        assert!(!tilted.axis_is_z);
        let reference = origin_rotation * crate::spatial::rotation_about(&tilted.axis, 0.9);
        assert!((tilted.rotated_origin(0.9) - reference).norm() < 1e-15);
    }
}
