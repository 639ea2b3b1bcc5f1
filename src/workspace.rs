//! Per-configuration scratch space, like Pinocchio's `Data`: allocated once per model, reused for every
//! evaluation, so the hot path allocates nothing.

use nalgebra::{DMatrix, Matrix3, Vector3};

use crate::robot::RobotModel;
use crate::spatial::{Force, Motion, WorldInertia};

/// Results and buffers of the kinematics and dynamics algorithms for one configuration.
#[derive(Clone, Debug)]
pub struct Workspace {
    /// World rotation and origin of each moving body frame.
    pub(crate) rotations: Vec<Matrix3<f64>>,
    pub(crate) positions: Vec<Vector3<f64>>,
    /// Joint motion subspace `S_k` (unit joint velocity → body twist) in world coordinates.
    pub(crate) subspaces: Vec<Motion>,
    pub(crate) body_inertias: Vec<WorldInertia>,
    pub(crate) composite: Vec<WorldInertia>,
    /// Joint-space mass matrix `M(q)` (full, symmetric).
    pub(crate) mass_matrix: DMatrix<f64>,
    /// Lower Cholesky factor `L` of `M = L Lᵀ`.
    pub(crate) factor: DMatrix<f64>,
    /// `n`-vectors and 6-D buffers for the RM recursions.
    pub(crate) vec_a: Vec<f64>,
    pub(crate) vec_b: Vec<f64>,
    pub(crate) columns: [Vec<f64>; 3],
    pub(crate) velocities: Vec<Motion>,
    pub(crate) momenta: Vec<Force>,
}

impl Workspace {
    pub fn new(model: &RobotModel) -> Workspace {
        let n = model.dof();
        Workspace {
            rotations: vec![Matrix3::identity(); n],
            positions: vec![Vector3::zeros(); n],
            subspaces: vec![Motion::ZERO; n],
            body_inertias: vec![WorldInertia::ZERO; n],
            composite: vec![WorldInertia::ZERO; n],
            mass_matrix: DMatrix::zeros(n, n),
            factor: DMatrix::zeros(n, n),
            vec_a: vec![0.0; n],
            vec_b: vec![0.0; n],
            columns: [vec![0.0; n], vec![0.0; n], vec![0.0; n]],
            velocities: vec![Motion::ZERO; n],
            momenta: vec![Force::default(); n],
        }
    }

    /// World rotation of body `k` after [`crate::kinematics::forward_kinematics`].
    pub fn body_rotation(&self, k: usize) -> &Matrix3<f64> {
        &self.rotations[k]
    }

    /// World position of body `k`'s frame origin.
    pub fn body_position(&self, k: usize) -> &Vector3<f64> {
        &self.positions[k]
    }

    /// Joint `k`'s motion subspace in world coordinates.
    pub fn joint_subspace(&self, k: usize) -> &Motion {
        &self.subspaces[k]
    }

    /// The mass matrix after [`crate::crba::mass_matrix`].
    pub fn mass_matrix(&self) -> &DMatrix<f64> {
        &self.mass_matrix
    }
}
