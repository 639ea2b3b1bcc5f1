//! rmplan: reflected-mass-aware motion planning for robot arms.
//!
//! Layers, each with one home: [`robot`] (the read-only chain model from a URDF) → [`kinematics`] and [`crba`]
//! (forward kinematics, Jacobians, mass matrix, written into a reusable [`Workspace`]) → [`reflected_mass`](mod@reflected_mass)
//! (RM, its closed-form gradient, worst-case direction) → [`batch`] and [`iso15066`] → [`planning`] (objective,
//! CLIK sampler, scenes, tasks, post-processing) → [`ffi`] (the cxx bridge to the C++ OMPL shim).

// Numeric kernels index several arrays by joint number; iterator chains would hide that.
#![allow(clippy::needless_range_loop)]

pub mod batch;
pub mod crba;
pub mod diffusion;
pub mod error;
pub mod ffi;
pub mod iso15066;
pub mod kinematics;
pub mod output;
pub mod planning;
pub mod reflected_mass;
pub mod robot;
pub mod spatial;
pub mod trajectory;
mod workspace;

pub use error::{Error, Result};
pub use reflected_mass::{
    inverse_linear_inertia, reflected_mass, reflected_mass_gradient, unit_direction, worst_case, ReflectedMass,
    RmOptions, WorstCase, DEFAULT_RM_CAP_KG,
};
pub use robot::{BodyPoint, ChainSpec, Joint, JointKind, Payload, RobotModel};
pub use workspace::Workspace;
