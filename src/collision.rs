//! The FCL world of a request: the robot the Rust core has loaded, among the parsed scene, in the C++ shim. The
//! planners that run in Rust (the start choice, the clik-rm line, diffusion sampling, post-processing, the
//! training data set) query it here, and the RRT* session plans in the same world.

use std::path::Path;
use std::sync::Arc;

use cxx::UniquePtr;

use crate::error::{Error, Result};
use crate::ffi::{bridge, scene_spec, RobotHandle};
use crate::robot::RobotModel;
use crate::scene::{robot_shapes, RobotShape, SceneFile, SceneObject};

/// Joint travel (rad) between checked states of a motion while planning: the RRT* session's motion validator and
/// the Rust-side planners' paths.
pub const MOTION_RESOLUTION: f64 = 0.02;

/// Joint travel (rad) between checked states of what a plan outputs: the post-processing's spline (or polyline)
/// and every step of the refinements. Four times finer than planning: at 0.02 rad, 2 of 400 cell plans touched an
/// obstacle between their checks (UR5 passage 13, Panda bin 02; BENCHMARKS.md, issue 18), which issue 18's check
/// at 0.005 rad finds. A route that fails it falls back to its polyline, or out of the choice.
pub const OUTPUT_RESOLUTION: f64 = 0.005;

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
    model: Arc<RobotModel>,
}

/// Where the robot's collision shapes come from: the collision file when one is given or `NAME.collision.json`
/// exists beside the URDF, else the URDF's primitive collision elements (of `parsed` where the URDF is parsed
/// already).
pub struct ShapeSource<'a> {
    pub urdf: &'a Path,
    pub parsed: Option<&'a urdf_rs::Robot>,
    pub collision: Option<&'a Path>,
}

impl CollisionChecker {
    /// The world of `model` among `objects` (from `source`, for messages); `self_collision`: the reference
    /// configuration of the self-collision check.
    pub fn from_objects(
        model: Arc<RobotModel>,
        shapes: &ShapeSource,
        objects: &[SceneObject],
        source: &str,
        self_collision: Option<Vec<f64>>,
    ) -> Result<CollisionChecker> {
        let robot = robot_shapes(shapes.urdf, shapes.parsed, shapes.collision, &model)?;
        Self::from_shapes(model, shapes.urdf, &robot, objects, source, self_collision)
    }

    /// The world of `model`, whose collision shapes are `robot` (from [`robot_shapes`]), among `objects`.
    pub fn from_shapes(
        model: Arc<RobotModel>,
        urdf: &Path,
        robot: &[RobotShape],
        objects: &[SceneObject],
        source: &str,
        self_collision: Option<Vec<f64>>,
    ) -> Result<CollisionChecker> {
        let spec = scene_spec(&model, objects, robot, source)?;
        let handle = Box::new(RobotHandle::new(Arc::clone(&model), urdf.to_path_buf()));
        let reference = self_collision.unwrap_or_default();
        let inner =
            bridge::new_collision_world(handle, &spec, &reference).map_err(|e| Error::Invalid(e.what().to_string()))?;
        Ok(CollisionChecker { inner, model })
    }

    /// `scene`: the obstacles (none when `None`), `filter`ed; `collision`: the robot's shapes as for `rmplan plan`;
    /// `self_collision`: the reference configuration of the self-collision check.
    pub fn new(
        model: &RobotModel,
        urdf: &Path,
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
        let source = scene.map(|p| p.display().to_string()).unwrap_or_default();
        let shapes = ShapeSource { urdf, parsed: None, collision };
        Self::from_objects(Arc::new(model.clone()), &shapes, &objects, &source, self_collision)
    }

    /// The C++ world, for the RRT* session that plans in it.
    pub fn world(&self) -> &bridge::CollisionChecker {
        &self.inner
    }

    pub fn obstacle_count(&self) -> usize {
        self.inner.obstacle_count()
    }

    /// The first obstacle touched at `q`, `None` when free.
    pub fn contact(&self, q: &[f64]) -> Result<Option<String>> {
        if q.len() != self.model.dof() {
            return Err(Error::Invalid(format!("a configuration needs {} joint values", self.model.dof())));
        }
        let name = self.inner.first_contact(q).map_err(|e| Error::Invalid(e.what().to_string()))?;
        Ok((!name.is_empty()).then_some(name))
    }

    /// Within the joint limits and collision-free at `q` (a query that fails counts as a collision): the validity
    /// check of the planners that run in Rust and of post-processing.
    pub fn is_valid(&self, q: &[f64]) -> bool {
        self.model.within_limits(q) && matches!(self.contact(q), Ok(None))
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
