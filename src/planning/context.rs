//! What a plan request loads once and every stage shares (MoveIt's planning scene): the robot model (its URDF
//! parsed once, the payload attached), the scene (read once) in one FCL world that the RRT* session plans in and
//! the Rust-side stages check against, and the timing limits.

use std::path::PathBuf;
use std::sync::Arc;

use crate::clearance::Clearance;
use crate::collision::CollisionChecker;
use crate::error::Result;
/// The default joint limits of a model (the URDF's speed limits, accelerations of twice those per second).
pub use crate::planning::options::default_timing_limits as timing_limits;
use crate::planning::options::TimingOptions;
use crate::planning::post::timing::TimingLimits;
use crate::robot::{Payload, RobotModel};
use crate::scene::{robot_shapes, SceneFile};
use crate::urdf::{parse_urdf_file, ChainSpec};

/// Where a request's robot and scene come from.
#[derive(Clone, Debug, Default)]
pub struct ContextSpec {
    pub urdf: PathBuf,
    pub base: Option<String>,
    pub tip: Option<String>,
    pub payload: Option<Payload>,
    /// Obstacles; `None`: an empty scene.
    pub scene: Option<PathBuf>,
    /// Robot collision shapes; `None`: `NAME.collision.json` beside the URDF when it exists, else the URDF's
    /// primitive collision elements.
    pub collision: Option<PathBuf>,
    /// Also check the robot against itself (pairs at least two joints apart that are apart in the neutral
    /// configuration).
    pub self_collision: bool,
    /// The joint speed and acceleration limits the timing keeps.
    pub limits: TimingOptions,
}

/// The loaded request: read-only for every stage.
pub struct Context {
    pub model: Arc<RobotModel>,
    pub urdf: PathBuf,
    pub world: CollisionChecker,
    /// The same robot shapes and obstacles as smooth clearances (the diffusion planners' obstacle guidance).
    pub clearance: Arc<Clearance>,
    pub timing: TimingLimits,
    /// `--max-jerk`, one per joint (rad/s³, m/s³): the plan is then jerk-limited too.
    pub max_jerk: Option<Vec<f64>>,
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
}

impl Context {
    /// The robot model alone (the URDF parsed once), for checks that come before the scene.
    pub fn load_model(spec: &ContextSpec) -> Result<(urdf_rs::Robot, RobotModel)> {
        let parsed = parse_urdf_file(&spec.urdf)?;
        let mut model = RobotModel::from_urdf(&parsed, &ChainSpec::new(spec.base.as_deref(), spec.tip.as_deref()))?;
        if let Some(payload) = &spec.payload {
            model.attach_payload(payload);
        }
        Ok((parsed, model))
    }

    pub fn load(spec: &ContextSpec) -> Result<Context> {
        let (parsed, model) = Self::load_model(spec)?;
        Self::with_model(spec, &parsed, model)
    }

    /// The context of `model` (made from `parsed` by [`Self::load_model`]): the scene read, the world built.
    pub fn with_model(spec: &ContextSpec, parsed: &urdf_rs::Robot, model: RobotModel) -> Result<Context> {
        let objects = match &spec.scene {
            Some(path) => SceneFile::read(path)?.objects,
            None => Vec::new(),
        };
        let model = Arc::new(model);
        let shapes = robot_shapes(&spec.urdf, Some(parsed), spec.collision.as_deref(), &model)?;
        let source = spec.scene.as_ref().map(|p| p.display().to_string()).unwrap_or_default();
        let reference = spec.self_collision.then(|| model.neutral_configuration());
        let world =
            CollisionChecker::from_shapes(Arc::clone(&model), &spec.urdf, &shapes, &objects, &source, reference)?;
        let clearance = Arc::new(Clearance::new(&shapes, &objects)?);
        let lower = model.joints().iter().map(|j| j.lower).collect();
        let upper = model.joints().iter().map(|j| j.upper).collect();
        let timing = spec.limits.limits(&model)?;
        let max_jerk = spec.limits.jerk_limits(&model)?;
        Ok(Context { timing, max_jerk, model, urdf: spec.urdf.clone(), world, clearance, lower, upper })
    }

    /// Within the joint limits and collision-free: the validity check of every Rust-side stage.
    pub fn is_valid(&self, q: &[f64]) -> bool {
        self.world.is_valid(q)
    }
}
