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
}

/// Where a URDF link of the chain sits: on which moving body (`None`: the fixed base) and at which placement in
/// that body's frame.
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

    /// The URDF links of the chain, each with the body it rides on.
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

    /// A point given in the frame of chain link `link`. Links of the fixed base do not move and have no RM.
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

    /// A configuration inside the limits: zero where allowed, otherwise the middle of the range.
    pub fn neutral_configuration(&self) -> Vec<f64> {
        self.joints
            .iter()
            .map(|j| if j.lower <= 0.0 && j.upper >= 0.0 { 0.0 } else { 0.5 * (j.lower + j.upper) })
            .collect()
    }
}
