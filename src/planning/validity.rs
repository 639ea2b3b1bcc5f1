//! Collision checks for the planners that run in Rust (diffusion sampling, the training data set): the same FCL
//! scene and robot shapes as the OMPL planners' validity checker, with the same motion resolution.

use std::path::Path;

use cxx::UniquePtr;

use crate::error::{Error, Result};
use crate::ffi::{bridge, require_shapes_on_every_body, scene_objects};
use crate::planning::scene::{robot_shapes, SceneFile};
use crate::robot::RobotModel;

/// Joint travel (rad) between checked states of a motion, as in the OMPL planners (`session.cpp`).
pub const MOTION_RESOLUTION: f64 = 0.02;

/// Which obstacles of a scene file to check.
#[derive(Clone, Debug)]
pub enum ObstacleFilter {
    All,
    /// Only the objects with these names; a name the scene lacks is an error.
    Named(Vec<String>),
}

/// The robot in a scene. Not shared between threads: make one per worker.
pub struct CollisionChecker {
    inner: UniquePtr<bridge::CollisionChecker>,
    dof: usize,
}

impl CollisionChecker {
    /// `scene`: the obstacles (none when `None`); `collision`: the robot's shapes as for `rmplan plan`;
    /// `self_collision`: the reference configuration of the self-collision check.
    pub fn new(
        model: &RobotModel,
        urdf: &Path,
        chain: (Option<&str>, Option<&str>),
        scene: Option<&Path>,
        filter: &ObstacleFilter,
        collision: Option<&Path>,
        self_collision: Option<Vec<f64>>,
    ) -> Result<CollisionChecker> {
        let mut objects = match scene {
            Some(path) => SceneFile::read(path)?.objects,
            None => Vec::new(),
        };
        if let ObstacleFilter::Named(names) = filter {
            if let (Some(path), Some(missing)) = (scene, names.iter().find(|n| !objects.iter().any(|o| &o.name == *n)))
            {
                return Err(Error::Invalid(format!("{} has no object named '{missing}'", path.display())));
            }
            objects.retain(|o| names.contains(&o.name));
        }
        if !objects.is_empty() {
            let shapes = robot_shapes(urdf, collision, model)?;
            let source = scene.map(|p| p.display().to_string()).unwrap_or_default();
            require_shapes_on_every_body(model, &shapes, &source)?;
        }
        let request = bridge::CheckerRequest {
            urdf: urdf.display().to_string(),
            base: chain.0.unwrap_or_default().to_string(),
            tip: chain.1.unwrap_or_default().to_string(),
            collision_file: collision.map(|p| p.display().to_string()).unwrap_or_default(),
            objects: scene_objects(&objects)?,
            self_collision_reference: self_collision.unwrap_or_default(),
        };
        let inner = bridge::new_collision_checker(&request).map_err(|e| Error::Invalid(e.what().to_string()))?;
        Ok(CollisionChecker { inner, dof: model.dof() })
    }

    pub fn obstacle_count(&self) -> usize {
        self.inner.obstacle_count()
    }

    /// The first obstacle touched at `q`, `None` when free.
    pub fn contact(&self, q: &[f64]) -> Result<Option<String>> {
        if q.len() != self.dof {
            return Err(Error::Invalid(format!("a configuration needs {} joint values", self.dof)));
        }
        let name = self.inner.first_contact(q).map_err(|e| Error::Invalid(e.what().to_string()))?;
        Ok((!name.is_empty()).then_some(name))
    }

    /// Within the joint limits and collision-free at `q` (a query that fails counts as a collision): the validity
    /// check of post-processing for the planners that run in Rust.
    pub fn is_valid(&self, model: &RobotModel, q: &[f64]) -> bool {
        model.within_limits(q) && matches!(self.contact(q), Ok(None))
    }

    /// The first contact along the straight joint motion from `a` to `b` (both ends included), checked every
    /// [`MOTION_RESOLUTION`] of the largest joint travel.
    pub fn motion_contact(&self, a: &[f64], b: &[f64], buffer: &mut Vec<f64>) -> Result<Option<String>> {
        let travel = a.iter().zip(b).map(|(x, y)| (y - x).abs()).fold(0.0, f64::max);
        let steps = (travel / MOTION_RESOLUTION).ceil().max(1.0) as usize;
        buffer.resize(a.len(), 0.0);
        for s in 0..=steps {
            let t = s as f64 / steps as f64;
            for ((v, x), y) in buffer.iter_mut().zip(a).zip(b) {
                *v = x + t * (y - x);
            }
            if let Some(name) = self.contact(buffer)? {
                return Ok(Some(name));
            }
        }
        Ok(None)
    }

    /// The first contact along a joint path (waypoints and the straight motions between them), with the index of
    /// the motion's first waypoint.
    pub fn path_contact(&self, path: &[Vec<f64>]) -> Result<Option<(usize, String)>> {
        let mut buffer = Vec::new();
        if let [only] = path {
            return Ok(self.contact(only)?.map(|name| (0, name)));
        }
        for (i, pair) in path.windows(2).enumerate() {
            if let Some(name) = self.motion_contact(&pair[0], &pair[1], &mut buffer)? {
                return Ok(Some((i, name)));
            }
        }
        Ok(None)
    }
}
