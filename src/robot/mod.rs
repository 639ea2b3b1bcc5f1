//! The robot model: a read-only kinematic chain with the inertia each joint moves (loaded from a URDF by [`crate::urdf`]).

mod model;
mod payload;

pub use model::{BodyPoint, Joint, JointKind, LinkFrame, RobotModel};
pub use payload::Payload;
