//! The robot model: a read-only kinematic chain with the inertia each joint moves, loaded from a URDF.

mod model;
mod payload;
mod urdf;

pub use model::{BodyPoint, Joint, JointKind, LinkFrame, RobotModel};
pub use payload::Payload;
pub use urdf::{parse_urdf_file, ChainSpec};
