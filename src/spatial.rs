//! Rigid-body inertia and 6-D motion/force vectors in one fixed frame.
//!
//! All dynamics in rmplan is done in base-aligned (world) coordinates, so composite inertias are plain sums and
//! no frame changes happen inside the recursions. Motion vectors are `(ω, v_O)`: angular velocity and the
//! velocity of the body point at the frame origin. Force vectors are `(n_O, f)`: moment about the origin and force.

use nalgebra::{Matrix3, Vector3};

/// A spatial motion vector `(ω, v_O)`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Motion {
    pub ang: Vector3<f64>,
    pub lin: Vector3<f64>,
}

/// A spatial force vector `(n_O, f)`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Force {
    pub ang: Vector3<f64>,
    pub lin: Vector3<f64>,
}

impl Motion {
    pub const ZERO: Motion = Motion { ang: Vector3::new(0.0, 0.0, 0.0), lin: Vector3::new(0.0, 0.0, 0.0) };

    #[inline]
    pub fn new(ang: Vector3<f64>, lin: Vector3<f64>) -> Self {
        Motion { ang, lin }
    }

    /// Motion cross product `self × other` (the derivative of `other` carried along by `self`).
    #[inline]
    pub fn cross(&self, other: &Motion) -> Motion {
        Motion { ang: self.ang.cross(&other.ang), lin: self.ang.cross(&other.lin) + self.lin.cross(&other.ang) }
    }

    /// Power pairing `self · f`.
    #[inline]
    pub fn dot(&self, f: &Force) -> f64 {
        self.ang.dot(&f.ang) + self.lin.dot(&f.lin)
    }

    /// Linear velocity of the world point `p` under this motion.
    #[inline]
    pub fn velocity_at(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.lin + self.ang.cross(p)
    }

    #[inline]
    pub fn scaled(&self, s: f64) -> Motion {
        Motion { ang: self.ang * s, lin: self.lin * s }
    }
}

impl std::ops::Add for Motion {
    type Output = Motion;
    #[inline]
    fn add(self, o: Motion) -> Motion {
        Motion { ang: self.ang + o.ang, lin: self.lin + o.lin }
    }
}

impl std::ops::Sub for Motion {
    type Output = Motion;
    #[inline]
    fn sub(self, o: Motion) -> Motion {
        Motion { ang: self.ang - o.ang, lin: self.lin - o.lin }
    }
}

impl std::ops::AddAssign for Force {
    #[inline]
    fn add_assign(&mut self, o: Force) {
        self.ang += o.ang;
        self.lin += o.lin;
    }
}

/// Inertia of a rigid body in its own frame: mass, centre of mass and the rotational inertia about the centre of
/// mass, both expressed in that frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BodyInertia {
    pub mass: f64,
    pub com: Vector3<f64>,
    pub inertia_com: Matrix3<f64>,
}

impl BodyInertia {
    pub const ZERO: BodyInertia = BodyInertia {
        mass: 0.0,
        com: Vector3::new(0.0, 0.0, 0.0),
        inertia_com: Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    };

    /// The same body described in a parent frame, where the body frame sits at `(rotation, translation)`.
    pub fn transformed(&self, rotation: &Matrix3<f64>, translation: &Vector3<f64>) -> BodyInertia {
        BodyInertia {
            mass: self.mass,
            com: rotation * self.com + translation,
            inertia_com: rotation * self.inertia_com * rotation.transpose(),
        }
    }

    /// Two bodies rigidly joined (both in the same frame): masses add, inertias by the parallel-axis theorem.
    pub fn combined(&self, other: &BodyInertia) -> BodyInertia {
        let mass = self.mass + other.mass;
        if mass <= 0.0 {
            // Massless parts can still carry rotational inertia, which needs no parallel-axis shift.
            return BodyInertia { mass: 0.0, com: Vector3::zeros(), inertia_com: self.inertia_com + other.inertia_com };
        }
        let com = (self.com * self.mass + other.com * other.mass) / mass;
        let shift = |b: &BodyInertia| b.inertia_com + parallel_axis(b.mass, &(b.com - com));
        BodyInertia { mass, com, inertia_com: shift(self) + shift(other) }
    }
}

/// `m (|d|² 1 − d dᵀ)`: the inertia a point mass `m` at offset `d` adds about the reference point.
#[inline]
pub fn parallel_axis(mass: f64, d: &Vector3<f64>) -> Matrix3<f64> {
    (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * mass
}

/// Spatial inertia in world coordinates, about the world origin: mass `m`, first moment `h = m c` and rotational
/// inertia `I_O`. Sums of these are composite inertias.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WorldInertia {
    pub mass: f64,
    pub first_moment: Vector3<f64>,
    pub inertia_origin: Matrix3<f64>,
}

impl WorldInertia {
    pub const ZERO: WorldInertia = WorldInertia {
        mass: 0.0,
        first_moment: Vector3::new(0.0, 0.0, 0.0),
        inertia_origin: Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    };

    /// World inertia of a body whose frame is at `(rotation, position)` in the world.
    #[inline]
    pub fn from_body(body: &BodyInertia, rotation: &Matrix3<f64>, position: &Vector3<f64>) -> WorldInertia {
        let c = rotation * body.com + position;
        // R I Rᵀ + m (|c|² 1 − c cᵀ), filling only the upper triangle: this is the hot spot of the mass matrix.
        let t = rotation * body.inertia_com;
        let m = body.mass;
        let c2 = c.norm_squared();
        let mut inertia = Matrix3::zeros();
        for i in 0..3 {
            for j in i..3 {
                let rotated =
                    t[(i, 0)] * rotation[(j, 0)] + t[(i, 1)] * rotation[(j, 1)] + t[(i, 2)] * rotation[(j, 2)];
                let shift = if i == j { m * (c2 - c[i] * c[i]) } else { -m * c[i] * c[j] };
                inertia[(i, j)] = rotated + shift;
                inertia[(j, i)] = rotated + shift;
            }
        }
        WorldInertia { mass: m, first_moment: c * m, inertia_origin: inertia }
    }

    /// Momentum `I v` of a body with this inertia moving with `v`.
    #[inline]
    pub fn apply(&self, v: &Motion) -> Force {
        Force {
            ang: self.inertia_origin * v.ang + self.first_moment.cross(&v.lin),
            lin: v.lin * self.mass + v.ang.cross(&self.first_moment),
        }
    }
}

impl std::ops::AddAssign for WorldInertia {
    #[inline]
    fn add_assign(&mut self, o: WorldInertia) {
        self.mass += o.mass;
        self.first_moment += o.first_moment;
        self.inertia_origin += o.inertia_origin;
    }
}

/// Rotation matrix from URDF roll-pitch-yaw (fixed axes X, then Y, then Z: `R = Rz(y) Ry(p) Rx(r)`).
/// The rotation vector (axis × angle, world axes) that turns `current` into `target`: the orientation error of a
/// 6-D task. From the skew part and the trace by atan2, so a product of near-equal rotations that is a little off
/// orthonormal (trace just above 3, where `acos` of nalgebra's angle gives NaN) still gives a tiny, finite error.
pub fn rotation_error(target: &Matrix3<f64>, current: &Matrix3<f64>) -> Vector3<f64> {
    let r = target * current.transpose();
    let v = Vector3::new(r[(2, 1)] - r[(1, 2)], r[(0, 2)] - r[(2, 0)], r[(1, 0)] - r[(0, 1)]) * 0.5;
    let sin = v.norm();
    let cos = ((r.trace() - 1.0) * 0.5).clamp(-1.0, 1.0);
    if sin < 1e-12 {
        if cos > 0.0 {
            return v;
        }
        // A half turn: the axis from the symmetric part (its largest diagonal column).
        let k = (0..3).max_by(|&a, &b| r[(a, a)].total_cmp(&r[(b, b)])).unwrap_or(0);
        let axis = (r.column(k) + Matrix3::identity().column(k)).normalize();
        return axis * std::f64::consts::PI;
    }
    v * (sin.atan2(cos) / sin)
}

/// The angle (rad) between two orientations: the norm of [`rotation_error`].
pub fn rotation_angle(target: &Matrix3<f64>, current: &Matrix3<f64>) -> f64 {
    rotation_error(target, current).norm()
}

/// The rotation of a quaternion given as `[x, y, z, w]` (ROS's and MoveIt's order), normalised; `None` when it has
/// no length.
pub fn rotation_from_quaternion([x, y, z, w]: [f64; 4]) -> Option<Matrix3<f64>> {
    let q = nalgebra::Quaternion::new(w, x, y, z);
    (q.norm() > 1e-9).then(|| *nalgebra::UnitQuaternion::from_quaternion(q).to_rotation_matrix().matrix())
}

pub fn rotation_from_rpy(rpy: [f64; 3]) -> Matrix3<f64> {
    *nalgebra::Rotation3::from_euler_angles(rpy[0], rpy[1], rpy[2]).matrix()
}

/// Rotation by `angle` about the unit `axis` (Rodrigues).
#[inline]
pub fn rotation_about(axis: &Vector3<f64>, angle: f64) -> Matrix3<f64> {
    let (s, c) = angle.sin_cos();
    let k = axis.cross_matrix();
    Matrix3::identity() + k * s + k * k * (1.0 - c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn combined_inertia_matches_point_masses() {
        // Two 1 kg point masses 2 m apart: I about the middle is 2 kg m² across the line, 0 along it.
        let a = BodyInertia { mass: 1.0, com: Vector3::new(-1.0, 0.0, 0.0), inertia_com: Matrix3::zeros() };
        let b = BodyInertia { mass: 1.0, com: Vector3::new(1.0, 0.0, 0.0), inertia_com: Matrix3::zeros() };
        let ab = a.combined(&b);
        assert_eq!(ab.mass, 2.0);
        assert!(ab.com.norm() < 1e-15);
        assert!((ab.inertia_com - Matrix3::from_diagonal(&Vector3::new(0.0, 2.0, 2.0))).norm() < 1e-15);
    }

    #[test]
    fn momentum_is_mass_times_com_velocity() {
        let body = BodyInertia { mass: 2.0, com: Vector3::new(0.1, 0.2, 0.3), inertia_com: Matrix3::identity() };
        let w = WorldInertia::from_body(&body, &Matrix3::identity(), &Vector3::zeros());
        let v = Motion::new(Vector3::new(0.3, -0.2, 0.5), Vector3::new(1.0, 2.0, 3.0));
        let h = w.apply(&v);
        let v_com = v.velocity_at(&body.com);
        assert!((h.lin - v_com * 2.0).norm() < 1e-14);
        // kinetic energy two ways
        let e_spatial = 0.5 * v.dot(&h);
        let e_split = 0.5 * 2.0 * v_com.norm_squared() + 0.5 * v.ang.dot(&(body.inertia_com * v.ang));
        assert!((e_spatial - e_split).abs() < 1e-14);
    }

    #[test]
    fn rodrigues_matches_nalgebra() {
        let axis = Vector3::new(1.0, -2.0, 0.5).normalize();
        let r = rotation_about(&axis, 0.7);
        let reference = nalgebra::Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(axis), 0.7);
        assert!((r - reference.matrix()).norm() < 1e-15);
    }
}
