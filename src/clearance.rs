//! Clearance between the robot's collision shapes and the scene's primitives, and its gradient in joint space:
//! the cost the diffusion planners' obstacle guidance descends (as Motion Planning Diffusion, Carvalho et al.
//! 2023, guides with a collision cost).
//!
//! The robot's shapes are covered by spheres on their bodies (a capsule or cylinder by spheres along its axis at
//! most one radius apart, a box by spheres along its longest edge, each as wide as the box's cross-section); the
//! scene's boxes, spheres, cylinders and capsules keep their exact signed distance. The cost of a configuration is
//! the hinge `½ Σ max(0, margin − d)²` over every sphere and obstacle, `d` the sphere's signed distance (negative
//! inside); its gradient is `−Σ (margin − d) n · J_p`, `n` the obstacle's outward normal at the sphere's centre and
//! `J_p` the centre's linear Jacobian. FCL (the collision checker) stays the judge of validity: this is a smooth
//! cost that pushes a sample out of the obstacles, not a check.

use nalgebra::{Matrix3, Vector3};

use crate::error::{Error, Result};
use crate::kinematics::{linear_column, point_position};
use crate::robot::{BodyPoint, RobotModel};
use crate::scene::{RobotShape, SceneObject, Shape};
use crate::spatial::rotation_from_rpy;
use crate::workspace::Workspace;

/// Spheres per robot shape, at most.
const MAX_SPHERES_PER_SHAPE: usize = 12;

/// A sphere fixed to a body.
#[derive(Clone, Copy, Debug)]
struct BodySphere {
    centre: BodyPoint,
    radius: f64,
}

/// A scene primitive in the base frame.
#[derive(Clone, Copy, Debug)]
struct Obstacle {
    shape: Shape,
    dims: [f64; 3],
    /// Base from local.
    rotation: Matrix3<f64>,
    position: Vector3<f64>,
}

/// The robot's spheres and the scene's obstacles (read-only; the configuration comes with a [`Workspace`]).
#[derive(Clone, Debug, Default)]
pub struct Clearance {
    spheres: Vec<BodySphere>,
    obstacles: Vec<Obstacle>,
}

impl Clearance {
    /// The clearance model of a robot with collision `shapes` among `objects`.
    pub fn new(shapes: &[RobotShape], objects: &[SceneObject]) -> Result<Clearance> {
        let mut spheres = Vec::new();
        for shape in shapes {
            cover(shape, &mut spheres);
        }
        let obstacles = objects
            .iter()
            .map(|o| {
                Ok(Obstacle {
                    shape: o.shape,
                    dims: o.dimensions()?,
                    rotation: rotation_from_rpy(o.rpy),
                    position: Vector3::from(o.position),
                })
            })
            .collect::<Result<Vec<_>>>()?;
        if spheres.is_empty() && !obstacles.is_empty() {
            return Err(Error::Invalid("the robot has no collision shapes to keep clear of the scene".into()));
        }
        Ok(Clearance { spheres, obstacles })
    }

    /// Whether there is nothing to keep clear of.
    pub fn is_empty(&self) -> bool {
        self.obstacles.is_empty()
    }

    /// The smallest signed distance (m) between the robot's spheres and the obstacles at the configuration in `ws`
    /// (after `forward_kinematics`); infinite without obstacles.
    pub fn min_distance(&self, ws: &Workspace) -> f64 {
        let mut best = f64::INFINITY;
        for sphere in &self.spheres {
            let p = point_position(ws, &sphere.centre);
            for obstacle in &self.obstacles {
                best = best.min(signed_distance(obstacle, &p).0 - sphere.radius);
            }
        }
        best
    }

    /// The hinge cost `½ Σ max(0, margin − d)²` at the configuration in `ws` (after `forward_kinematics`), its
    /// gradient (per joint) added into `gradient`.
    pub fn hinge_cost(&self, model: &RobotModel, ws: &Workspace, margin: f64, gradient: &mut [f64]) -> f64 {
        debug_assert_eq!(gradient.len(), model.dof());
        let mut cost = 0.0;
        for sphere in &self.spheres {
            let p = point_position(ws, &sphere.centre);
            for obstacle in &self.obstacles {
                let (distance, normal) = signed_distance(obstacle, &p);
                let depth = margin - (distance - sphere.radius);
                if depth <= 0.0 || !depth.is_finite() {
                    continue;
                }
                cost += 0.5 * depth * depth;
                // ∂d/∂q_k = n · v_k(p); the cost falls as d grows.
                for (k, g) in gradient.iter_mut().enumerate().take(sphere.centre.body + 1) {
                    *g -= depth * normal.dot(&linear_column(ws, k, &p));
                }
            }
        }
        cost
    }
}

/// Spheres covering one robot shape.
fn cover(shape: &RobotShape, out: &mut Vec<BodySphere>) {
    let place = |local: Vector3<f64>| BodyPoint { body: shape.body, local: shape.rotation * local + shape.translation };
    let along = |half_length: f64, radius: f64, axis: Vector3<f64>, out: &mut Vec<BodySphere>| {
        // Centres at most one radius apart from end to end of the axis.
        let count = ((2.0 * half_length / radius).ceil() as usize + 1).clamp(1, MAX_SPHERES_PER_SHAPE);
        for i in 0..count {
            let s = if count == 1 { 0.0 } else { -half_length + 2.0 * half_length * i as f64 / (count - 1) as f64 };
            out.push(BodySphere { centre: place(axis * s), radius });
        }
    };
    match shape.shape {
        Shape::Sphere => out.push(BodySphere { centre: place(Vector3::zeros()), radius: shape.dims[0] }),
        // A cylinder's end rims stand out of the end spheres by less than (1 − 1/√2) of its radius.
        Shape::Capsule | Shape::Cylinder => along(shape.dims[1] / 2.0, shape.dims[0], Vector3::z(), out),
        Shape::Box => {
            let d = shape.dims;
            let longest = (0..3).max_by(|&a, &b| d[a].total_cmp(&d[b])).unwrap_or(0);
            let (a, b) = ((longest + 1) % 3, (longest + 2) % 3);
            let radius = 0.5 * (d[a] * d[a] + d[b] * d[b]).sqrt();
            let mut axis = Vector3::zeros();
            axis[longest] = 1.0;
            along((d[longest] / 2.0 - radius).max(0.0), radius, axis, out);
        }
    }
}

/// Signed distance (m, negative inside) from `p` to the obstacle's surface, and the outward unit normal there.
fn signed_distance(obstacle: &Obstacle, p: &Vector3<f64>) -> (f64, Vector3<f64>) {
    let local = obstacle.rotation.transpose() * (p - obstacle.position);
    let (distance, normal) = match obstacle.shape {
        Shape::Sphere => sphere_distance(&local, obstacle.dims[0]),
        Shape::Box => box_distance(&local, &(Vector3::from(obstacle.dims) / 2.0)),
        Shape::Cylinder => cylinder_distance(&local, obstacle.dims[0], obstacle.dims[1] / 2.0),
        Shape::Capsule => {
            let half = obstacle.dims[1] / 2.0;
            let on_axis = Vector3::new(0.0, 0.0, local.z.clamp(-half, half));
            sphere_distance(&(local - on_axis), obstacle.dims[0])
        }
    };
    (distance, obstacle.rotation * normal)
}

fn sphere_distance(p: &Vector3<f64>, radius: f64) -> (f64, Vector3<f64>) {
    let r = p.norm();
    let normal = if r > 1e-12 { p / r } else { Vector3::z() };
    (r - radius, normal)
}

fn box_distance(p: &Vector3<f64>, half: &Vector3<f64>) -> (f64, Vector3<f64>) {
    let q = p.abs() - half;
    let sign = p.map(|v| if v < 0.0 { -1.0 } else { 1.0 });
    let outside = q.map(|v| v.max(0.0));
    let norm = outside.norm();
    if norm > 0.0 {
        return (norm, outside.component_mul(&sign) / norm);
    }
    // Inside: the nearest face.
    let axis = (0..3).max_by(|&a, &b| q[a].total_cmp(&q[b])).unwrap_or(0);
    let mut normal = Vector3::zeros();
    normal[axis] = sign[axis];
    (q[axis], normal)
}

fn cylinder_distance(p: &Vector3<f64>, radius: f64, half_length: f64) -> (f64, Vector3<f64>) {
    let rho = (p.x * p.x + p.y * p.y).sqrt();
    let radial = if rho > 1e-12 { Vector3::new(p.x / rho, p.y / rho, 0.0) } else { Vector3::x() };
    let axial = Vector3::new(0.0, 0.0, if p.z < 0.0 { -1.0 } else { 1.0 });
    let (dr, dz) = (rho - radius, p.z.abs() - half_length);
    if dr > 0.0 && dz > 0.0 {
        let norm = (dr * dr + dz * dz).sqrt();
        return (norm, (radial * dr + axial * dz) / norm);
    }
    if dr >= dz {
        (dr, radial)
    } else {
        (dz, axial)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::forward_kinematics;

    fn object(
        shape: Shape,
        size: Option<[f64; 3]>,
        radius: Option<f64>,
        length: Option<f64>,
        position: [f64; 3],
    ) -> SceneObject {
        SceneObject { name: "o".into(), shape, size, radius, length, position, rpy: [0.3, -0.2, 0.5] }
    }

    #[test]
    fn signed_distances_of_the_primitives() {
        let at = |o: &SceneObject| Obstacle {
            shape: o.shape,
            dims: o.dimensions().unwrap(),
            rotation: rotation_from_rpy(o.rpy),
            position: Vector3::from(o.position),
        };
        let boxed = at(&object(Shape::Box, Some([0.2, 0.4, 0.6]), None, None, [1.0, 0.0, 0.0]));
        let r = boxed.rotation;
        // Outside along local x by 5 cm, inside 3 cm below the local +z face, outside past a corner.
        let (d, n) = signed_distance(&boxed, &(boxed.position + r * Vector3::new(0.15, 0.0, 0.0)));
        assert!((d - 0.05).abs() < 1e-12 && (n - r * Vector3::x()).norm() < 1e-12);
        let (d, n) = signed_distance(&boxed, &(boxed.position + r * Vector3::new(0.0, 0.0, 0.27)));
        assert!((d + 0.03).abs() < 1e-12 && (n - r * Vector3::z()).norm() < 1e-12);
        let (d, _) = signed_distance(&boxed, &(boxed.position + r * Vector3::new(0.13, 0.24, 0.0)));
        assert!((d - 0.05).abs() < 1e-12);
        let cylinder = at(&object(Shape::Cylinder, None, Some(0.04), Some(0.3), [0.0, 0.5, 0.2]));
        let (d, _) = signed_distance(&cylinder, &(cylinder.position + cylinder.rotation * Vector3::new(0.0, 0.1, 0.0)));
        assert!((d - 0.06).abs() < 1e-12);
        let (d, _) = signed_distance(&cylinder, &(cylinder.position + cylinder.rotation * Vector3::new(0.0, 0.0, 0.2)));
        assert!((d - 0.05).abs() < 1e-12);
        let (d, _) =
            signed_distance(&cylinder, &(cylinder.position + cylinder.rotation * Vector3::new(0.01, 0.0, 0.0)));
        assert!((d + 0.03).abs() < 1e-12);
        let capsule = at(&object(Shape::Capsule, None, Some(0.05), Some(0.2), [0.0, 0.0, 1.0]));
        let (d, _) = signed_distance(&capsule, &(capsule.position + capsule.rotation * Vector3::new(0.0, 0.0, 0.25)));
        assert!((d - 0.1).abs() < 1e-12);
        let sphere = at(&object(Shape::Sphere, None, Some(0.1), None, [0.0, 0.0, 0.0]));
        assert!((signed_distance(&sphere, &Vector3::new(0.0, 0.3, 0.0)).0 - 0.2).abs() < 1e-12);
    }

    #[test]
    fn the_hinge_gradient_matches_finite_differences() {
        let urdf = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/ur5.urdf");
        let model = RobotModel::from_urdf_file(&urdf, &Default::default()).unwrap();
        let shapes = crate::scene::robot_shapes(&urdf, None, None, &model).unwrap();
        let objects = vec![
            object(Shape::Cylinder, None, Some(0.04), Some(0.3), [0.35, 0.1, 0.3]),
            object(Shape::Box, Some([0.3, 0.3, 0.1]), None, None, [0.4, -0.1, 0.1]),
        ];
        let clearance = Clearance::new(&shapes, &objects).unwrap();
        let mut ws = Workspace::new(&model);
        let q = [0.1, -1.2, 1.6, -1.9, -1.57, 0.3];
        let cost_at = |q: &[f64], ws: &mut Workspace| {
            forward_kinematics(&model, ws, q);
            let mut g = vec![0.0; 6];
            (clearance.hinge_cost(&model, ws, 0.3, &mut g), g)
        };
        let (cost, gradient) = cost_at(&q, &mut ws);
        assert!(cost > 0.0, "the test configuration must be within the margin");
        for k in 0..6 {
            let h = 1e-6;
            let (mut up, mut down) = (q, q);
            up[k] += h;
            down[k] -= h;
            let numeric = (cost_at(&up, &mut ws).0 - cost_at(&down, &mut ws).0) / (2.0 * h);
            assert!(
                (numeric - gradient[k]).abs() <= 1e-5 * (1.0 + numeric.abs()),
                "joint {k}: {numeric} vs {}",
                gradient[k]
            );
        }
    }

    #[test]
    fn no_robot_shapes_among_obstacles_is_an_error() {
        let objects = vec![object(Shape::Sphere, None, Some(0.1), None, [0.5, 0.0, 0.0])];
        assert!(Clearance::new(&[], &objects).is_err());
        assert!(Clearance::new(&[], &[]).unwrap().is_empty());
    }
}
