//! Joint-space mass matrix by the composite-rigid-body algorithm, done in world coordinates so composite
//! inertias are plain sums; and its Cholesky factor.

use crate::error::{Error, Result};
use crate::robot::RobotModel;
use crate::spatial::WorldInertia;
use crate::workspace::Workspace;

/// Fill `ws.mass_matrix` with `M(q)` (needs [`crate::kinematics::forward_kinematics`] first).
pub fn mass_matrix(model: &RobotModel, ws: &mut Workspace) {
    let n = model.dof();
    for (k, body) in model.bodies().iter().enumerate() {
        ws.body_inertias[k] = WorldInertia::from_body(body, &ws.rotations[k], &ws.positions[k]);
    }
    let mut composite = WorldInertia::ZERO;
    for k in (0..n).rev() {
        composite += ws.body_inertias[k];
        ws.composite[k] = composite;
    }
    for k in 0..n {
        // Momentum of everything outboard of joint k moving with unit joint-k velocity.
        let f = ws.composite[k].apply(&ws.subspaces[k]);
        for j in 0..=k {
            let m = ws.subspaces[j].dot(&f);
            ws.mass_matrix[(j, k)] = m;
            ws.mass_matrix[(k, j)] = m;
        }
    }
}

/// Factor `ws.mass_matrix = L Lᵀ` into `ws.factor` (lower triangle).
pub fn factorize(ws: &mut Workspace) -> Result<()> {
    let n = ws.mass_matrix.nrows();
    let scale = (0..n).map(|i| ws.mass_matrix[(i, i)]).fold(0.0, f64::max);
    for j in 0..n {
        let mut d = ws.mass_matrix[(j, j)];
        for k in 0..j {
            d -= ws.factor[(j, k)] * ws.factor[(j, k)];
        }
        // M is SPD for any physical chain; a vanishing pivot means a joint moves (numerically) nothing.
        if !(d > 1e-14 * scale) {
            return Err(Error::SingularMassMatrix);
        }
        let d = d.sqrt();
        ws.factor[(j, j)] = d;
        for i in j + 1..n {
            let mut s = ws.mass_matrix[(i, j)];
            for k in 0..j {
                s -= ws.factor[(i, k)] * ws.factor[(j, k)];
            }
            ws.factor[(i, j)] = s / d;
        }
    }
    Ok(())
}

/// Solve `L y = b` in place.
pub(crate) fn solve_lower(ws_factor: &nalgebra::DMatrix<f64>, b: &mut [f64]) {
    for i in 0..b.len() {
        let mut s = b[i];
        for k in 0..i {
            s -= ws_factor[(i, k)] * b[k];
        }
        b[i] = s / ws_factor[(i, i)];
    }
}

/// Solve `Lᵀ x = y` in place.
pub(crate) fn solve_lower_transpose(ws_factor: &nalgebra::DMatrix<f64>, y: &mut [f64]) {
    for i in (0..y.len()).rev() {
        let mut s = y[i];
        for k in i + 1..y.len() {
            s -= ws_factor[(k, i)] * y[k];
        }
        y[i] = s / ws_factor[(i, i)];
    }
}
