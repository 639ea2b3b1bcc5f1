//! rmplan: reflected-mass-aware motion planning for robot arms.
//!
//! Layers, each with one home: [`robot`] (the read-only chain model) → [`kinematics`] and [`crba`]
//! (forward kinematics, Jacobians, mass matrix, written into a reusable [`Workspace`]) → [`reflected_mass`](mod@reflected_mass)
//! (RM, its closed-form gradient, worst-case direction) → [`urdf`] (the model from a URDF) → [`batch`] and
//! [`iso15066`] → [`objective`] and [`clik`]
//! (the RM cost and the CLIK solver/sampler) → [`scene`] (scene and collision files; [`moveit`]
//! reads MoveIt's scenes and motion plan requests) → [`ffi`] (the cxx bridge to
//! the C++ OMPL/FCL shim) → [`collision`] (the FCL world of a request) → [`diffusion`] (the model, which knows
//! nothing of planning) → [`planning`] (the pipeline: context, planners, post-processing, evaluation).

// Numeric kernels index several arrays by joint number; iterator chains would hide that.
#![allow(clippy::needless_range_loop)]
// `!(x > 0.0)` on purpose: it refuses NaN where `x <= 0.0` would let it through.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod batch;
pub mod clearance;
pub mod clik;
pub mod collision;
pub mod crba;
pub mod diffusion;
pub mod error;
pub mod export;
pub mod ffi;
pub mod iso15066;
pub mod iso9283;
pub mod kinematics;
pub mod metrics;
pub mod moveit;
pub mod objective;
pub mod output;
pub mod planning;
pub mod reads;
pub mod reflected_mass;
pub mod robot;
pub mod safe_time;
pub mod scene;
pub mod spatial;
pub mod trajectory;
pub mod urdf;
mod workspace;

pub use error::{Error, Result};
pub use reflected_mass::{
    inverse_linear_inertia, reflected_mass, reflected_mass_gradient, unit_direction, worst_case, ReflectedMass,
    RmOptions, WorstCase, DEFAULT_RM_CAP_KG,
};
pub use robot::{BodyPoint, Joint, JointKind, Payload, RobotModel};
pub use urdf::ChainSpec;
pub use workspace::Workspace;
