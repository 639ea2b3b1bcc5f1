//! The cxx bridge: the only door between the Rust core and the C++ OMPL shim.
//!
//! C++ calls the Rust robot model, RM objective and CLIK solver through opaque handles; Rust calls the C++
//! planning session (OMPL + FCL) for the command line. No Rust panic may cross into C++ (it would abort the
//! process inside an OMPL callback), so every entry point runs under `no_panic`; C++ exceptions reach Rust
//! only as `Err` through the `Result`s below.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use nalgebra::{Matrix3, Vector3};

use crate::clik::{ClikSampler, ClikSettings, GoalMemory, GoalRestart, NullspaceSettings};
use crate::error::{Error, Result};
use crate::kinematics::{forward_kinematics, tip_pose};
use crate::objective::{ObjectiveSettings, RmNormalization, RmObjective, RmSense};
use crate::reflected_mass::{reflected_mass, unit_direction, RmOptions};
use crate::robot::{BodyPoint, RobotModel};
use crate::safe_time::{SafeTimeObjective, SafeTimeSettings};
use crate::scene::{robot_shapes, RobotShape, SceneFile, SceneObject, Shape};
use crate::urdf::ChainSpec;
use crate::workspace::Workspace;

#[cxx::bridge(namespace = "rmplan::ffi")]
pub mod bridge {
    /// RM objective settings (see `objective`). An empty `link` means the tip.
    struct ObjectiveConfig {
        direction: [f64; 3],
        beta: f64,
        maximize: bool,
        joint_weight: f64,
        /// Estimate the RM normalisation from the robot; otherwise `rm_offset` and `rm_scale` are used.
        auto_normalization: bool,
        rm_offset: f64,
        rm_scale: f64,
        link: String,
        point: [f64; 3],
        /// Joint travel (rad) between RM evaluations along a motion; infinity: the ends only.
        rm_resolution: f64,
    }

    /// Cycle-time objective settings (see `safe_time`).
    struct SafeTimeConfig {
        /// Joint speed limits, one per joint (empty: the URDF's).
        velocity_limits: Vec<f64>,
        /// An ISO/TS 15066 body region, by name or a unique start of one.
        region: String,
        /// The contact direction when `fixed_contact`; else along the tip's direction of travel.
        fixed_contact: bool,
        contact_direction: [f64; 3],
        /// Joint travel (rad) between evaluations along a motion; infinity: the ends only.
        resolution: f64,
    }

    /// CLIK settings (see `clik`). `orientation` is a row-major rotation, used when `has_orientation`.
    struct ClikConfig {
        nullspace: bool,
        direction: [f64; 3],
        maximize: bool,
        step: f64,
        /// Largest total nullspace motion of one solve (rad).
        max_travel: f64,
        tolerance: f64,
        max_iterations: u32,
        has_orientation: bool,
        orientation: [f64; 9],
    }

    /// A scene primitive. `shape`: 0 box (dims = edge lengths), 1 sphere (radius), 2 cylinder, 3 capsule
    /// (radius, length).
    struct SceneObjectSpec {
        name: String,
        shape: u8,
        dims: [f64; 3],
        position: [f64; 3],
        rpy: [f64; 3],
    }

    /// A collision primitive on moving body `body` (shape codes as for scene objects), placed in that body's frame:
    /// row-major rotation and translation.
    struct RobotShapeSpec {
        body: usize,
        shape: u8,
        dims: [f64; 3],
        rotation: [f64; 9],
        translation: [f64; 3],
    }

    struct SceneSpec {
        objects: Vec<SceneObjectSpec>,
        robot_shapes: Vec<RobotShapeSpec>,
    }

    /// One planning problem for the command line. Empty file names mean "none"; `seed_paths` holds the seed
    /// paths' states flattened (`dof` values each), `seed_path_lengths` the number of states of each path.
    struct PlanRequest {
        /// The start configuration (`dof` values), chosen and checked on the Rust side (`planning::start`).
        start: Vec<f64>,
        goal_position: [f64; 3],
        /// The goal region's radius (m); with `goal_joints`, the joint-space distance to them (rad).
        goal_tolerance: f64,
        /// A joint goal (`dof` values; empty: the goal is the tip position, or pose).
        goal_joints: Vec<f64>,
        /// A pose goal: the tip frame's orientation (row-major rotation, world axes) within
        /// `orientation_tolerance` (rad), when `has_goal_orientation`.
        has_goal_orientation: bool,
        goal_orientation: [f64; 9],
        orientation_tolerance: f64,
        objective: ObjectiveConfig,
        /// Plan with the cycle-time objective (`safe_time`) instead of the RM objective.
        cycle_time: bool,
        safe_time: SafeTimeConfig,
        clik: ClikConfig,
        /// Seconds; infinite: no time limit.
        time_limit: f64,
        /// Stop after this many RRT* iterations (0: run for `time_limit`); with `seed`, makes runs repeatable.
        max_iterations: u64,
        seed: u64,
        range: f64,
        goal_bias: f64,
        workspace_min: [f64; 3],
        workspace_max: [f64; 3],
        /// Joint travel (rad) between checked states of a motion.
        motion_resolution: f64,
        seed_paths: Vec<f64>,
        seed_path_lengths: Vec<u64>,
        /// Plan with OMPL's joint-space PathLengthOptimizationObjective instead (for benchmarks).
        path_length_objective: bool,
        /// Sample joint values uniformly (OMPL's default sampler) instead of with the CLIK sampler.
        uniform_sampler: bool,
        /// Independent RRT* runs that share the budget (time and iterations); the cheapest path is kept.
        runs: u32,
        /// Only the first run starts from the seed paths; the others explore without them, from an RRT-Connect
        /// path (another route than the seeds' may be cheaper, and a seeded tree seldom leaves the seeds' route
        /// within the budget).
        seeds_in_first_run_only: bool,
    }

    /// The raw OMPL solution (flattened states) and planner statistics.
    struct PlanResult {
        solved: bool,
        exact: bool,
        path: Vec<f64>,
        iterations: u64,
        tree_size: u64,
        best_cost: f64,
        planning_time: f64,
        /// Seconds until the first solution; negative when none was found.
        first_solution_time: f64,
        goal_distance: f64,
        /// The planner's cost of each seed path (the first run's tree; infinite where a seed did not reach the
        /// goal region).
        seed_costs: Vec<f64>,
        /// Runs whose tree was seeded with an RRT-Connect path: RRT* found no solution in its share of the budget,
        /// or the run explores without the seed paths.
        connect_runs: u32,
        /// The exact solution of every run but the best (flattened states, and the number of states of each):
        /// routes of their own where the objective is not the metric the plan is chosen by.
        other_paths: Vec<f64>,
        other_path_states: Vec<u64>,
    }

    extern "Rust" {
        type RobotHandle;
        fn load_robot(urdf: &str, base: &str, tip: &str) -> Result<Box<RobotHandle>>;
        /// Whether the CLIK state sampler's sample after `drawn` others uses the nullspace RM descent.
        fn clik_sample_descends(drawn: u64) -> bool;

        /// The memory of a tip-goal sampler (`clik::GoalMemory`).
        type GoalMemoryHandle;
        fn new_goal_memory() -> Box<GoalMemoryHandle>;
        /// Half-width of the perturbation that restarts CLIK near an earlier goal sample (rad or m per joint).
        fn goal_restart_spread() -> f64;
        /// Where attempt `attempt` of `attempts` restarts CLIK: 0 the nearest known configuration, 1 a perturbed
        /// earlier sample, 2 a random configuration.
        fn restart(self: &GoalMemoryHandle, attempt: u32, attempts: u32) -> u8;
        fn sample_count(self: &GoalMemoryHandle) -> usize;
        fn perturbed(
            self: &GoalMemoryHandle,
            index: usize,
            offsets: &[f64],
            lower: &[f64],
            upper: &[f64],
            out: &mut [f64],
        ) -> Result<()>;
        fn descends(self: &GoalMemoryHandle) -> bool;
        fn is_new(self: &GoalMemoryHandle, q: &[f64]) -> bool;
        /// The end of one goal sample: its state, or an empty slice where it failed.
        fn record(self: &mut GoalMemoryHandle, found: &[f64]);
        /// `[drawn, failed]`.
        fn statistics(self: &GoalMemoryHandle) -> [u64; 2];
        /// The chain with a rigid payload on the tip link (mass kg; centre of mass m and inertia about it kg m²,
        /// Ixx, Iyy, Izz, Ixy, Ixz, Iyz, in the tip link's frame).
        fn load_robot_with_payload(
            urdf: &str,
            base: &str,
            tip: &str,
            mass: f64,
            com: [f64; 3],
            inertia: [f64; 6],
        ) -> Result<Box<RobotHandle>>;
        fn dof(self: &RobotHandle) -> usize;
        fn joint_names(self: &RobotHandle) -> Vec<String>;
        fn lower_limits(self: &RobotHandle) -> Vec<f64>;
        fn upper_limits(self: &RobotHandle) -> Vec<f64>;
        fn velocity_limits(self: &RobotHandle) -> Vec<f64>;
        fn tip_position(self: &RobotHandle, q: &[f64]) -> Result<[f64; 3]>;
        /// Tip frame in the world: row-major rotation, then position.
        fn tip_pose(self: &RobotHandle, q: &[f64]) -> Result<[f64; 12]>;
        /// The tip's distance (m) from `position` and its frame's angle (rad) from `orientation` (row-major).
        fn tip_pose_errors(
            self: &RobotHandle,
            q: &[f64],
            position: [f64; 3],
            orientation: [f64; 9],
        ) -> Result<[f64; 2]>;
        /// 12 values per moving body: row-major rotation, then translation (world frame).
        fn body_poses(self: &RobotHandle, q: &[f64], out: &mut [f64]) -> Result<()>;
        fn reflected_mass(self: &RobotHandle, q: &[f64], direction: [f64; 3]) -> Result<f64>;
        /// Obstacles from `scene_file` ("" for none) and the robot's geometry from `collision_file`, or when that is
        /// "", from NAME.collision.json beside the URDF if present, else the URDF's primitive collision elements.
        /// Fails when the scene has obstacles but the robot has no collision shapes (nothing could be checked).
        fn load_scene(self: &RobotHandle, scene_file: &str, collision_file: &str) -> Result<SceneSpec>;
        /// Whether `point` in the frame of `link` ("": the tip link) is the tip frame origin.
        fn is_tip_point(self: &RobotHandle, link: &str, point: [f64; 3]) -> Result<bool>;

        type ObjectiveHandle;
        fn new_objective(robot: &RobotHandle, config: &ObjectiveConfig) -> Result<Box<ObjectiveHandle>>;
        /// Cost density at a state; +inf for a state the model cannot evaluate.
        fn state_cost(self: &ObjectiveHandle, q: &[f64]) -> f64;
        /// Additive cost of the straight motion; +inf for states the model cannot evaluate.
        fn motion_cost(self: &ObjectiveHandle, a: &[f64], b: &[f64]) -> f64;
        /// Admissible lower bound on the cost of any path from `a` to `b`; 0 where the model cannot evaluate.
        fn motion_cost_heuristic(self: &ObjectiveHandle, a: &[f64], b: &[f64]) -> f64;
        /// Admissible lower bound on the cost from `q` to the region "tip within `tolerance` of `goal`".
        fn tip_cost_to_go(self: &ObjectiveHandle, q: &[f64], goal: [f64; 3], tolerance: f64) -> f64;

        type SafeTimeHandle;
        fn new_safe_time_objective(robot: &RobotHandle, config: &SafeTimeConfig) -> Result<Box<SafeTimeHandle>>;
        /// The least time of the straight motion (s); +inf for states the model cannot evaluate.
        fn motion_cost(self: &SafeTimeHandle, a: &[f64], b: &[f64]) -> f64;
        /// The joints' time at their speed limits: admissible.
        fn motion_cost_heuristic(self: &SafeTimeHandle, a: &[f64], b: &[f64]) -> f64;

        type ClikHandle;
        fn new_clik(robot: &RobotHandle, config: &ClikConfig) -> Result<Box<ClikHandle>>;
        fn add_seed(self: &ClikHandle, q: &[f64]) -> Result<()>;
        /// CLIK to `target` from `near` (or, when `near` is empty, from the nearest known configuration), with the
        /// nullspace term when `descend`; with `remember`, a solution joins the known configurations.
        fn solve_towards(
            self: &ClikHandle,
            target: [f64; 3],
            near: &[f64],
            out: &mut [f64],
            remember: bool,
            descend: bool,
        ) -> bool;
        /// `[attempts, successes]`.
        fn statistics(self: &ClikHandle) -> [u64; 2];
    }

    unsafe extern "C++" {
        include!("rmplan/cpp/session.h");

        type PlanningSession;
        /// RRT* in `world` (its robot and scene are shared, not copied).
        fn new_planning_session(world: &CollisionChecker, request: &PlanRequest) -> Result<UniquePtr<PlanningSession>>;
        fn solve(self: Pin<&mut PlanningSession>) -> Result<PlanResult>;
        /// Within limits and collision-free.
        fn is_valid(self: &PlanningSession, q: &[f64]) -> bool;

        include!("rmplan/cpp/collision_checker.h");

        type CollisionChecker;
        /// The FCL world of `robot` (a chain the Rust core has loaded) among the parsed `scene`; an empty
        /// `self_collision_reference`: no self-collision check.
        fn new_collision_world(
            robot: Box<RobotHandle>,
            scene: &SceneSpec,
            self_collision_reference: &[f64],
        ) -> Result<UniquePtr<CollisionChecker>>;
        /// Name of the first obstacle touched at `q` ("itself (...)" for a self-contact), "" when free.
        fn first_contact(self: &CollisionChecker, q: &[f64]) -> Result<String>;
        fn obstacle_count(self: &CollisionChecker) -> usize;
    }
}

/// Run `f`, turning a panic into `fallback` so it never unwinds into C++.
fn no_panic<T>(fallback: impl FnOnce() -> T, f: impl FnOnce() -> T) -> T {
    catch_unwind(AssertUnwindSafe(f)).unwrap_or_else(|_| fallback())
}

fn no_panic_result<T>(f: impl FnOnce() -> Result<T>) -> Result<T> {
    no_panic(|| Err(Error::Invalid("internal error (panic) in rmplan".into())), f)
}

/// A pose as the bridge passes it: row-major rotation, then translation.
fn pose_values(rotation: &Matrix3<f64>, translation: &Vector3<f64>) -> [f64; 12] {
    let mut out = [0.0; 12];
    for i in 0..3 {
        for j in 0..3 {
            out[3 * i + j] = rotation[(i, j)];
        }
        out[9 + i] = translation[i];
    }
    out
}

/// The robot model as C++ sees it.
pub struct RobotHandle {
    model: Arc<RobotModel>,
    urdf: PathBuf,
    workspace: Mutex<Workspace>,
}

fn clik_sample_descends(drawn: u64) -> bool {
    crate::clik::sample_descends(drawn)
}

/// The goal sampler's memory as C++ sees it.
pub struct GoalMemoryHandle(GoalMemory);

fn goal_restart_spread() -> f64 {
    GoalMemory::RESTART_SPREAD
}

fn new_goal_memory() -> Box<GoalMemoryHandle> {
    Box::new(GoalMemoryHandle(GoalMemory::default()))
}

impl GoalMemoryHandle {
    fn restart(&self, attempt: u32, attempts: u32) -> u8 {
        match self.0.restart(attempt, attempts) {
            GoalRestart::Nearest => 0,
            GoalRestart::NearEarlierSample => 1,
            GoalRestart::Uniform => 2,
        }
    }

    fn sample_count(&self) -> usize {
        self.0.sample_count()
    }

    fn perturbed(&self, index: usize, offsets: &[f64], lower: &[f64], upper: &[f64], out: &mut [f64]) -> Result<()> {
        no_panic_result(|| self.0.perturbed(index, offsets, lower, upper, out))
    }

    fn descends(&self) -> bool {
        self.0.descends()
    }

    fn is_new(&self, q: &[f64]) -> bool {
        self.0.is_new(q)
    }

    fn record(&mut self, found: &[f64]) {
        self.0.record((!found.is_empty()).then_some(found));
    }

    fn statistics(&self) -> [u64; 2] {
        self.0.statistics()
    }
}

fn load_robot(urdf: &str, base: &str, tip: &str) -> Result<Box<RobotHandle>> {
    load_robot_with_payload(urdf, base, tip, 0.0, [0.0; 3], [0.0; 6])
}

fn load_robot_with_payload(
    urdf: &str,
    base: &str,
    tip: &str,
    mass: f64,
    com: [f64; 3],
    inertia: [f64; 6],
) -> Result<Box<RobotHandle>> {
    no_panic_result(|| {
        let spec = ChainSpec::new((!base.is_empty()).then_some(base), (!tip.is_empty()).then_some(tip));
        let mut model = RobotModel::from_urdf_file(urdf, &spec)?;
        let payload = crate::robot::Payload::new(mass, Vector3::from(com), inertia)?;
        if payload.mass > 0.0 || payload.inertia.iter().any(|v| *v != 0.0) {
            model.attach_payload(&payload);
        }
        Ok(Box::new(RobotHandle::new(Arc::new(model), PathBuf::from(urdf))))
    })
}

impl RobotHandle {
    pub fn new(model: Arc<RobotModel>, urdf: PathBuf) -> RobotHandle {
        let workspace = Mutex::new(Workspace::new(&model));
        RobotHandle { model, urdf, workspace }
    }

    pub fn model(&self) -> &Arc<RobotModel> {
        &self.model
    }

    fn with_workspace<T>(&self, f: impl FnOnce(&mut Workspace) -> T) -> T {
        let mut ws = self.workspace.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        f(&mut ws)
    }

    fn dof(&self) -> usize {
        self.model.dof()
    }

    fn joint_names(&self) -> Vec<String> {
        self.model.joint_names()
    }

    fn lower_limits(&self) -> Vec<f64> {
        self.model.joints().iter().map(|j| j.lower).collect()
    }

    fn upper_limits(&self) -> Vec<f64> {
        self.model.joints().iter().map(|j| j.upper).collect()
    }

    fn velocity_limits(&self) -> Vec<f64> {
        self.model.joints().iter().map(|j| j.max_velocity).collect()
    }

    fn tip_position(&self, q: &[f64]) -> Result<[f64; 3]> {
        self.tip_pose(q).map(|pose| [pose[9], pose[10], pose[11]])
    }

    fn tip_pose(&self, q: &[f64]) -> Result<[f64; 12]> {
        no_panic_result(|| {
            self.model.check_configuration(q)?;
            self.with_workspace(|ws| {
                forward_kinematics(&self.model, ws, q);
                let (r, p) = tip_pose(&self.model, ws);
                Ok(pose_values(&r, &p))
            })
        })
    }

    fn tip_pose_errors(&self, q: &[f64], position: [f64; 3], orientation: [f64; 9]) -> Result<[f64; 2]> {
        no_panic_result(|| {
            self.model.check_configuration(q)?;
            self.with_workspace(|ws| {
                forward_kinematics(&self.model, ws, q);
                let (r, p) = tip_pose(&self.model, ws);
                let goal = Matrix3::from_row_slice(&orientation);
                Ok([(p - Vector3::from(position)).norm(), crate::spatial::rotation_angle(&goal, &r)])
            })
        })
    }

    fn body_poses(&self, q: &[f64], out: &mut [f64]) -> Result<()> {
        no_panic_result(|| {
            self.model.check_configuration(q)?;
            if out.len() != 12 * self.model.dof() {
                return Err(Error::Invalid(format!("body_poses needs {} values", 12 * self.model.dof())));
            }
            self.with_workspace(|ws| {
                forward_kinematics(&self.model, ws, q);
                for (k, chunk) in out.chunks_exact_mut(12).enumerate() {
                    chunk.copy_from_slice(&pose_values(ws.body_rotation(k), ws.body_position(k)));
                }
                Ok(())
            })
        })
    }

    fn reflected_mass(&self, q: &[f64], direction: [f64; 3]) -> Result<f64> {
        no_panic_result(|| {
            let u = unit_direction(direction)?;
            let tip = self.model.tip_point();
            self.with_workspace(|ws| Ok(reflected_mass(&self.model, ws, q, &u, &tip, &RmOptions::default())?.value))
        })
    }

    fn load_scene(&self, scene_file: &str, collision_file: &str) -> Result<bridge::SceneSpec> {
        no_panic_result(|| {
            let objects = match scene_file {
                "" => Vec::new(),
                file => SceneFile::read(Path::new(file))?.objects,
            };
            let collision = (!collision_file.is_empty()).then(|| Path::new(collision_file));
            let shapes = robot_shapes(&self.urdf, None, collision, &self.model)?;
            scene_spec(&self.model, &objects, &shapes, scene_file)
        })
    }

    fn is_tip_point(&self, link: &str, point: [f64; 3]) -> Result<bool> {
        no_panic_result(|| Ok(same_point(&point_of(&self.model, link, point)?, &self.model.tip_point())))
    }
}

/// Whether two points on the chain are the same (to rounding).
fn shape_code(shape: Shape) -> u8 {
    match shape {
        Shape::Box => 0,
        Shape::Sphere => 1,
        Shape::Cylinder => 2,
        Shape::Capsule => 3,
    }
}

/// Scene objects in their bridge form.
pub fn scene_objects(objects: &[SceneObject]) -> Result<Vec<bridge::SceneObjectSpec>> {
    objects
        .iter()
        .map(|o| {
            Ok(bridge::SceneObjectSpec {
                name: o.name.clone(),
                shape: shape_code(o.shape),
                dims: o.dimensions()?,
                position: o.position,
                rpy: o.rpy,
            })
        })
        .collect()
}

/// The scene as the C++ world takes it: the obstacles and the robot's shapes, checked (`source` names the
/// obstacles' origin in messages).
pub fn scene_spec(
    model: &RobotModel,
    objects: &[SceneObject],
    shapes: &[RobotShape],
    source: &str,
) -> Result<bridge::SceneSpec> {
    let mut spec = bridge::SceneSpec { objects: scene_objects(objects)?, robot_shapes: Vec::new() };
    if !spec.objects.is_empty() {
        require_shapes_on_every_body(model, shapes, source)?;
    }
    for s in shapes {
        let pose = pose_values(&s.rotation, &s.translation);
        spec.robot_shapes.push(bridge::RobotShapeSpec {
            body: s.body,
            shape: shape_code(s.shape),
            dims: s.dims,
            rotation: std::array::from_fn(|i| pose[i]),
            translation: [pose[9], pose[10], pose[11]],
        });
    }
    Ok(spec)
}

/// With obstacles to check, every moving body needs a collision shape: a bare one would pass through the
/// obstacles unnoticed (meshes are not used). `scene` names the obstacles' source in the message.
pub fn require_shapes_on_every_body(model: &RobotModel, shapes: &[RobotShape], scene: &str) -> Result<()> {
    if shapes.is_empty() {
        return Err(Error::Invalid(format!(
            "the robot has no collision shapes, so the obstacles of {scene} cannot be checked \
             (give a collision file, or a URDF with primitive collision elements)"
        )));
    }
    let bare: Vec<&str> = (0..model.dof())
        .filter(|&b| !shapes.iter().any(|s| s.body == b))
        .map(|b| model.joints()[b].name.as_str())
        .collect();
    if !bare.is_empty() {
        return Err(Error::Invalid(format!(
            "the robot has no collision shapes on the bodies moved by joints {}, so they cannot be checked \
             against the obstacles of {scene} (meshes are not used: give a collision file, or a URDF \
             with primitive collision elements on every moving link)",
            bare.join(", ")
        )));
    }
    Ok(())
}

fn same_point(a: &BodyPoint, b: &BodyPoint) -> bool {
    a.body == b.body && (a.local - b.local).norm() <= 1e-12
}

fn point_of(model: &RobotModel, link: &str, point: [f64; 3]) -> Result<BodyPoint> {
    if link.is_empty() {
        let mut tip = model.tip_point();
        tip.local += model.tip_offset().0 * Vector3::from(point);
        Ok(tip)
    } else {
        model.link_point(link, Vector3::from(point))
    }
}

/// Objective settings from their bridge form.
pub fn objective_settings(model: &RobotModel, c: &bridge::ObjectiveConfig) -> Result<ObjectiveSettings> {
    let mut s = ObjectiveSettings::new(model, unit_direction(c.direction)?);
    s.beta = c.beta;
    s.sense = if c.maximize { RmSense::Maximize } else { RmSense::Minimize };
    s.joint_weight = c.joint_weight;
    s.normalization = (!c.auto_normalization).then_some(RmNormalization { offset: c.rm_offset, scale: c.rm_scale });
    s.point = point_of(model, &c.link, c.point)?;
    s.motion_resolution = c.rm_resolution;
    s.validate(model)?;
    Ok(s)
}

/// CLIK settings from their bridge form.
pub fn clik_settings(model: &RobotModel, c: &bridge::ClikConfig) -> Result<ClikSettings> {
    let mut s = ClikSettings::new(model);
    s.tolerance = c.tolerance;
    if c.max_iterations > 0 {
        s.max_iterations = c.max_iterations as usize;
    }
    if c.has_orientation {
        s.orientation = Some(Matrix3::from_row_slice(&c.orientation));
    }
    if c.nullspace {
        let sense = if c.maximize { RmSense::Maximize } else { RmSense::Minimize };
        s.nullspace = Some(NullspaceSettings {
            direction: unit_direction(c.direction)?,
            sense,
            step: c.step,
            max_step: 0.1,
            max_travel: c.max_travel,
        });
    }
    s.validate(model)?;
    Ok(s)
}

pub struct ObjectiveHandle {
    objective: RmObjective,
    /// RM is evaluated at the tip, so the tip's travel bounds the cost from below.
    at_tip: bool,
}

fn new_objective(robot: &RobotHandle, config: &bridge::ObjectiveConfig) -> Result<Box<ObjectiveHandle>> {
    no_panic_result(|| {
        let settings = objective_settings(&robot.model, config)?;
        let at_tip = same_point(&settings.point, &robot.model.tip_point());
        Ok(Box::new(ObjectiveHandle { objective: RmObjective::new(robot.model.clone(), settings)?, at_tip }))
    })
}

impl ObjectiveHandle {
    fn state_cost(&self, q: &[f64]) -> f64 {
        no_panic(|| f64::INFINITY, || self.objective.state_cost(q).unwrap_or(f64::INFINITY))
    }

    fn motion_cost(&self, a: &[f64], b: &[f64]) -> f64 {
        no_panic(|| f64::INFINITY, || self.objective.motion_cost(a, b).unwrap_or(f64::INFINITY))
    }

    fn motion_cost_heuristic(&self, a: &[f64], b: &[f64]) -> f64 {
        no_panic(|| 0.0, || self.objective.motion_cost_heuristic(a, b).unwrap_or(0.0))
    }

    /// See [`RmObjective::tip_cost_to_go`]; 0, the trivial bound, when RM is evaluated away from the tip.
    fn tip_cost_to_go(&self, q: &[f64], goal: [f64; 3], tolerance: f64) -> f64 {
        if !self.at_tip {
            return 0.0;
        }
        no_panic(|| 0.0, || self.objective.tip_cost_to_go(q, &Vector3::from(goal), tolerance).unwrap_or(0.0))
    }
}

pub struct SafeTimeHandle {
    objective: SafeTimeObjective,
}

/// Cycle-time objective settings from their bridge form.
pub fn safe_time_settings(model: &RobotModel, c: &bridge::SafeTimeConfig) -> Result<SafeTimeSettings> {
    let velocity = if c.velocity_limits.is_empty() {
        model.joints().iter().map(|j| j.max_velocity).collect()
    } else {
        c.velocity_limits.clone()
    };
    let mut s = SafeTimeSettings::new(model, velocity, crate::planning::post::speed_limit::body_region(&c.region)?);
    s.contact_direction = if c.fixed_contact { Some(unit_direction(c.contact_direction)?) } else { None };
    s.motion_resolution = c.resolution;
    s.validate(model)?;
    Ok(s)
}

fn new_safe_time_objective(robot: &RobotHandle, config: &bridge::SafeTimeConfig) -> Result<Box<SafeTimeHandle>> {
    no_panic_result(|| {
        let settings = safe_time_settings(&robot.model, config)?;
        Ok(Box::new(SafeTimeHandle { objective: SafeTimeObjective::new(robot.model.clone(), settings)? }))
    })
}

impl SafeTimeHandle {
    fn motion_cost(&self, a: &[f64], b: &[f64]) -> f64 {
        no_panic(|| f64::INFINITY, || self.objective.motion_cost(a, b).unwrap_or(f64::INFINITY))
    }

    fn motion_cost_heuristic(&self, a: &[f64], b: &[f64]) -> f64 {
        no_panic(|| 0.0, || self.objective.motion_cost_heuristic(a, b))
    }
}

pub struct ClikHandle {
    sampler: ClikSampler,
}

fn new_clik(robot: &RobotHandle, config: &bridge::ClikConfig) -> Result<Box<ClikHandle>> {
    no_panic_result(|| {
        let settings = clik_settings(&robot.model, config)?;
        Ok(Box::new(ClikHandle { sampler: ClikSampler::new(robot.model.clone(), settings)? }))
    })
}

impl ClikHandle {
    fn add_seed(&self, q: &[f64]) -> Result<()> {
        no_panic_result(|| self.sampler.add_seed(q))
    }

    fn solve_towards(&self, target: [f64; 3], near: &[f64], out: &mut [f64], remember: bool, descend: bool) -> bool {
        no_panic(
            || false,
            || {
                let near = (!near.is_empty()).then_some(near);
                self.sampler.sample(&Vector3::from(target), near, out, remember, descend)
            },
        )
    }

    fn statistics(&self) -> [u64; 2] {
        let (a, s) = self.sampler.statistics();
        [a, s]
    }
}
