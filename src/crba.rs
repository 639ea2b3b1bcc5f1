//! Joint-space mass matrix by the composite-rigid-body algorithm, done in world coordinates so composite
//! inertias are plain sums; and its Cholesky factor.

use nalgebra::DMatrix;

use crate::error::{Error, Result};
use crate::robot::RobotModel;
use crate::spatial::WorldInertia;
use crate::workspace::Workspace;

/// Fill `ws.mass_matrix` with `M(q)` (needs [`crate::kinematics::forward_kinematics`] first).
pub fn mass_matrix(model: &RobotModel, ws: &mut Workspace) {
    let n = model.dof();
    let mut composite = WorldInertia::ZERO;
    for k in (0..n).rev() {
        let body = WorldInertia::from_body(&model.bodies()[k], &ws.rotations[k], &ws.positions[k]);
        ws.body_inertias[k] = body;
        composite += body;
        ws.composite[k] = composite;
    }
    let m = ws.mass_matrix.as_mut_slice(); // column-major: (row, col) at row + col * n
    for k in 0..n {
        // Momentum of everything outboard of joint k moving with unit joint-k velocity.
        let f = ws.composite[k].apply(&ws.subspaces[k]);
        for (j, s_j) in ws.subspaces[..=k].iter().enumerate() {
            let value = s_j.dot(&f);
            m[j + k * n] = value;
            m[k + j * n] = value;
        }
    }
}

/// Factor `ws.mass_matrix = L Lᵀ` into `ws.factor` (lower triangle; the strict upper triangle is not used).
pub fn factorize(ws: &mut Workspace) -> Result<()> {
    let n = ws.mass_matrix.nrows();
    let m = ws.mass_matrix.as_slice();
    let l = ws.factor.as_mut_slice(); // column-major: L[i][k] at i + k * n
    let scale = (0..n).map(|i| m[i + i * n]).fold(0.0, f64::max);
    for j in 0..n {
        let mut d = m[j + j * n];
        for k in 0..j {
            d -= l[j + k * n] * l[j + k * n];
        }
        // M is SPD for any physical chain; a vanishing pivot means a joint moves (numerically) nothing.
        if d.is_nan() || d <= 1e-14 * scale {
            return Err(Error::SingularMassMatrix);
        }
        let d = d.sqrt();
        l[j + j * n] = d;
        let inv = 1.0 / d;
        for i in j + 1..n {
            let mut s = m[i + j * n];
            for k in 0..j {
                s -= l[i + k * n] * l[j + k * n];
            }
            l[i + j * n] = s * inv;
        }
    }
    Ok(())
}

/// Solve `L y = b` in place.
pub(crate) fn solve_lower(factor: &DMatrix<f64>, b: &mut [f64]) {
    let n = b.len();
    let l = factor.as_slice();
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= l[i + k * n] * b[k];
        }
        b[i] = s / l[i + i * n];
    }
}

/// Solve `Lᵀ x = y` in place.
pub(crate) fn solve_lower_transpose(factor: &DMatrix<f64>, y: &mut [f64]) {
    let n = y.len();
    let l = factor.as_slice();
    for i in (0..n).rev() {
        let mut s = y[i];
        for k in i + 1..n {
            s -= l[k + i * n] * y[k];
        }
        y[i] = s / l[i + i * n];
    }
}
