//! A rigid payload (gripper, tool, workpiece) attached to the tip link: it adds to the inertia of the last body,
//! so it changes the mass matrix and with it RM, its gradient and everything downstream.

use nalgebra::{Matrix3, Vector3};

use crate::error::{Error, Result};
use crate::robot::RobotModel;
use crate::spatial::BodyInertia;

/// Mass (kg), centre of mass (m) and rotational inertia about the centre of mass (kg m²: Ixx, Iyy, Izz, Ixy,
/// Ixz, Iyz), all in the tip link's frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Payload {
    pub mass: f64,
    pub com: Vector3<f64>,
    pub inertia: [f64; 6],
}

impl Payload {
    /// The heaviest payload accepted (kg): ten times what heavy industrial arms carry.
    pub const MAX_MASS: f64 = 10_000.0;
    /// The farthest centre of mass from the tip link accepted (m).
    pub const MAX_COM_DISTANCE: f64 = 10.0;
    /// The largest inertia entry accepted (kg m²): the heaviest payload at the farthest centre of mass.
    pub const MAX_INERTIA: f64 = Self::MAX_MASS * Self::MAX_COM_DISTANCE * Self::MAX_COM_DISTANCE;

    /// A checked payload: finite values, mass ≥ 0, and a physical inertia (symmetric positive semi-definite,
    /// principal moments obeying the triangle inequality).
    pub fn new(mass: f64, com: Vector3<f64>, inertia: [f64; 6]) -> Result<Payload> {
        if !(mass.is_finite() && mass >= 0.0) {
            return Err(Error::Invalid(format!("the payload mass must be a finite number >= 0 kg, got {mass}")));
        }
        // Far beyond any arm's rating, the mass matrix loses its precision and every later error would blame
        // CLIK or the matrix instead of the payload.
        if mass > Self::MAX_MASS {
            return Err(Error::Invalid(format!(
                "the payload mass must be at most {} kg, got {mass:e} kg",
                Self::MAX_MASS
            )));
        }
        if com.norm() > Self::MAX_COM_DISTANCE {
            return Err(Error::Invalid(format!(
                "the payload's centre of mass must be within {} m of the tip link, got {:.3} m",
                Self::MAX_COM_DISTANCE,
                com.norm()
            )));
        }
        if !com.iter().all(|v| v.is_finite()) {
            return Err(Error::Invalid("the payload's centre of mass must be finite".into()));
        }
        if !inertia.iter().all(|v| v.is_finite()) {
            return Err(Error::Invalid("the payload inertia must be finite".into()));
        }
        if inertia.iter().any(|v| v.abs() > Self::MAX_INERTIA) {
            return Err(Error::Invalid(format!(
                "the payload inertia's entries must be at most {} kg m^2",
                Self::MAX_INERTIA
            )));
        }
        let payload = Payload { mass, com, inertia };
        let moments = payload.inertia_matrix().symmetric_eigenvalues();
        let scale = moments.iter().fold(0.0_f64, |m, v| m.max(v.abs())).max(1e-12);
        let (a, b, c) = (moments[0], moments[1], moments[2]);
        let tolerance = 1e-9 * scale;
        if moments.iter().any(|&m| m < -tolerance)
            || a + b < c - tolerance
            || a + c < b - tolerance
            || b + c < a - tolerance
        {
            return Err(Error::Invalid(
                "the payload inertia is not physical (it must be positive semi-definite and its principal moments \
                 must satisfy the triangle inequality)"
                    .into(),
            ));
        }
        Ok(payload)
    }

    /// A point mass at `com`.
    pub fn point_mass(mass: f64, com: Vector3<f64>) -> Result<Payload> {
        Payload::new(mass, com, [0.0; 6])
    }

    fn inertia_matrix(&self) -> Matrix3<f64> {
        let [xx, yy, zz, xy, xz, yz] = self.inertia;
        Matrix3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz)
    }
}

impl RobotModel {
    /// Attach `payload` to the tip link (rigidly, on the last moving body). Attaching twice adds both.
    pub fn attach_payload(&mut self, payload: &Payload) {
        let in_tip = BodyInertia { mass: payload.mass, com: payload.com, inertia_com: payload.inertia_matrix() };
        let (rotation, translation) = self.tip_offset();
        let in_body = in_tip.transformed(&rotation, &translation);
        let last = self.bodies.len() - 1;
        self.bodies[last] = self.bodies[last].combined(&in_body);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::urdf::ChainSpec;

    #[test]
    fn payload_adds_mass_at_the_tip_and_bad_values_are_refused() {
        let mut model =
            RobotModel::from_urdf_file(concat!(env!("CARGO_MANIFEST_DIR"), "/robots/ur5.urdf"), &ChainSpec::default())
                .unwrap();
        let before = model.moving_mass();
        model.attach_payload(&Payload::point_mass(1.5, Vector3::new(0.0, 0.0, 0.05)).unwrap());
        assert!((model.moving_mass() - before - 1.5).abs() < 1e-12);
        assert!(Payload::new(-1.0, Vector3::zeros(), [0.0; 6]).is_err());
        assert!(Payload::new(f64::NAN, Vector3::zeros(), [0.0; 6]).is_err());
        assert!(Payload::new(1.0, Vector3::new(f64::INFINITY, 0.0, 0.0), [0.0; 6]).is_err());
        assert!(Payload::new(1.0, Vector3::zeros(), [-0.1, 0.1, 0.1, 0.0, 0.0, 0.0]).is_err());
        // Triangle inequality: Izz > Ixx + Iyy is impossible for a rigid body.
        assert!(Payload::new(1.0, Vector3::zeros(), [0.01, 0.01, 0.05, 0.0, 0.0, 0.0]).is_err());
        assert!(Payload::new(1.0, Vector3::zeros(), [0.01, 0.01, 0.015, 0.001, 0.0, 0.0]).is_ok());
    }
}
