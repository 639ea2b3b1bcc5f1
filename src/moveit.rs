//! MoveIt's files, read into rmplan's terms: planning scenes (`moveit_msgs/PlanningScene` as YAML, as
//! `ros2 topic echo` or a scene export writes it), RViz's `.scene` text export, and motion plan requests
//! (`moveit_msgs/MotionPlanRequest` as YAML), so that a cell set up in MoveIt plans here without being retyped.
//!
//! Frames: rmplan has no TF tree, so the frame a scene or a constraint names (`header.frame_id`; a `.scene` file
//! names none, it is in MoveIt's planning frame) is taken to be the robot's base, the URDF root that the chain starts
//! from. A scene must therefore keep all its objects in one frame; which one it was is returned, not checked.
//!
//! What rmplan cannot represent is refused with a message rather than dropped: cones, meshes, planes, and collision
//! object operations other than ADD. Things that only MoveIt uses are ignored: the robot state and its attached
//! objects, the allowed collision matrix, colours, octomaps, subframes, padding, planner settings.

use std::path::Path;

use nalgebra::{Isometry3, Quaternion, Rotation3, Translation3, UnitQuaternion, Vector3};
use serde::de::{DeserializeOwned, IgnoredAny};
use serde::Deserialize;
use serde_yaml_ng::Value;

use crate::error::{Error, Result};
use crate::scene::{SceneObject, Shape};

/// The objects of a MoveIt scene in rmplan's terms, and the frame they were given in (empty when none was named).
#[derive(Clone, Debug)]
pub struct MoveitScene {
    pub name: String,
    pub frame: String,
    pub objects: Vec<SceneObject>,
}

/// A `moveit_msgs/MotionPlanRequest` goal in rmplan's terms; positions and orientations in the request's frame,
/// taken as the robot's base.
#[derive(Clone, Debug, PartialEq)]
pub struct MotionRequest {
    pub group_name: Option<String>,
    /// start_state.joint_state: (name, position) pairs, if given.
    pub start: Option<Vec<(String, f64)>>,
    /// goal_constraints[0].joint_constraints: (joint name, position, tolerance = max(tolerance_above,
    /// tolerance_below)).
    pub joint_goal: Option<Vec<(String, f64, f64)>>,
    /// goal_constraints[0].position_constraints[0].
    pub position_goal: Option<PositionGoal>,
    /// goal_constraints[0].orientation_constraints[0].
    pub orientation_goal: Option<OrientationGoal>,
}

/// The link's origin must come within `tolerance` of `position`: the centre of MoveIt's constraint region, and the
/// radius of the largest ball around it that the region holds (a sphere's radius, half a box's smallest side).
#[derive(Clone, Debug, PartialEq)]
pub struct PositionGoal {
    pub link: String,
    pub position: [f64; 3],
    pub tolerance: f64,
}

/// The link's orientation, a unit quaternion `[x, y, z, w]`, within `tolerance` rad (the largest of MoveIt's three
/// axis tolerances).
#[derive(Clone, Debug, PartialEq)]
pub struct OrientationGoal {
    pub link: String,
    pub quaternion: [f64; 4],
    pub tolerance: f64,
}

// ---- ROS messages, as much of them as rmplan reads; other fields are ignored ----

#[derive(Clone, Copy, Debug, Default, Deserialize)]
struct PointMsg {
    #[serde(default)]
    x: f64,
    #[serde(default)]
    y: f64,
    #[serde(default)]
    z: f64,
}

fn one() -> f64 {
    1.0
}

/// Missing components default as in ROS 2's messages (w = 1).
#[derive(Clone, Copy, Debug, Deserialize)]
struct QuaternionMsg {
    #[serde(default)]
    x: f64,
    #[serde(default)]
    y: f64,
    #[serde(default)]
    z: f64,
    #[serde(default = "one")]
    w: f64,
}

#[derive(Clone, Copy, Debug, Default, Deserialize)]
struct PoseMsg {
    #[serde(default)]
    position: PointMsg,
    #[serde(default)]
    orientation: Option<QuaternionMsg>,
}

#[derive(Clone, Debug, Default, Deserialize)]
struct HeaderMsg {
    #[serde(default)]
    frame_id: Option<String>,
}

#[derive(Clone, Debug, Deserialize)]
struct PrimitiveMsg {
    #[serde(rename = "type")]
    kind: Value,
    #[serde(default)]
    dimensions: Vec<f64>,
}

#[derive(Clone, Debug, Deserialize)]
struct CollisionObjectMsg {
    #[serde(default)]
    id: Option<String>,
    #[serde(default)]
    header: HeaderMsg,
    #[serde(default)]
    pose: Option<PoseMsg>,
    #[serde(default)]
    primitives: Vec<PrimitiveMsg>,
    #[serde(default)]
    primitive_poses: Vec<PoseMsg>,
    #[serde(default)]
    meshes: Vec<IgnoredAny>,
    #[serde(default)]
    planes: Vec<IgnoredAny>,
    #[serde(default)]
    operation: Option<Value>,
}

#[derive(Clone, Debug, Default, Deserialize)]
struct WorldMsg {
    #[serde(default)]
    collision_objects: Vec<CollisionObjectMsg>,
}

/// A `PlanningScene`, or just its `world` (a `PlanningSceneWorld`).
#[derive(Clone, Debug, Deserialize)]
struct PlanningSceneMsg {
    #[serde(default)]
    name: Option<String>,
    #[serde(default)]
    world: Option<WorldMsg>,
    #[serde(default)]
    collision_objects: Option<Vec<CollisionObjectMsg>>,
}

#[derive(Clone, Debug, Default, Deserialize)]
struct JointStateMsg {
    #[serde(default)]
    name: Vec<String>,
    #[serde(default)]
    position: Vec<f64>,
}

#[derive(Clone, Debug, Default, Deserialize)]
struct RobotStateMsg {
    #[serde(default)]
    joint_state: JointStateMsg,
}

#[derive(Clone, Debug, Deserialize)]
struct JointConstraintMsg {
    #[serde(default)]
    joint_name: String,
    position: f64,
    #[serde(default)]
    tolerance_above: f64,
    #[serde(default)]
    tolerance_below: f64,
}

#[derive(Clone, Debug, Default, Deserialize)]
struct RegionMsg {
    #[serde(default)]
    primitives: Vec<PrimitiveMsg>,
    #[serde(default)]
    primitive_poses: Vec<PoseMsg>,
    #[serde(default)]
    meshes: Vec<IgnoredAny>,
}

#[derive(Clone, Debug, Deserialize)]
struct PositionConstraintMsg {
    #[serde(default)]
    link_name: String,
    #[serde(default)]
    target_point_offset: PointMsg,
    #[serde(default)]
    constraint_region: RegionMsg,
}

#[derive(Clone, Debug, Deserialize)]
struct OrientationConstraintMsg {
    #[serde(default)]
    link_name: String,
    orientation: QuaternionMsg,
    #[serde(default)]
    absolute_x_axis_tolerance: f64,
    #[serde(default)]
    absolute_y_axis_tolerance: f64,
    #[serde(default)]
    absolute_z_axis_tolerance: f64,
}

#[derive(Clone, Debug, Default, Deserialize)]
struct ConstraintsMsg {
    #[serde(default)]
    joint_constraints: Vec<JointConstraintMsg>,
    #[serde(default)]
    position_constraints: Vec<PositionConstraintMsg>,
    #[serde(default)]
    orientation_constraints: Vec<OrientationConstraintMsg>,
}

/// A `MotionPlanRequest`, also as the `request` of a MoveGroup action goal or the `motion_plan_request` of a
/// GetMotionPlan service call.
#[derive(Clone, Debug, Deserialize)]
struct MotionPlanRequestMsg {
    #[serde(default)]
    group_name: Option<String>,
    #[serde(default)]
    start_state: Option<RobotStateMsg>,
    #[serde(default)]
    goal_constraints: Vec<ConstraintsMsg>,
    #[serde(default)]
    request: Option<Box<MotionPlanRequestMsg>>,
    #[serde(default)]
    motion_plan_request: Option<Box<MotionPlanRequestMsg>>,
}

// ---- shared helpers ----

fn invalid(path: &Path, what: impl std::fmt::Display) -> Error {
    Error::Invalid(format!("{}: {what}", path.display()))
}

fn read_text(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|e| Error::Io { path: path.to_path_buf(), reason: e.to_string() })
}

/// The one YAML document of a file (`ros2 topic echo` ends each message with `---`, so empty documents are
/// skipped), deserialized with serde's field path in any error, and the id of the collision object that the path
/// points into, when there is one.
fn one_document<T: DeserializeOwned>(text: &str, path: &Path, what: &str) -> Result<T> {
    let one_line = |e: &dyn std::fmt::Display| e.to_string().replace('\n', " ");
    let mut values = Vec::new();
    for doc in serde_yaml_ng::Deserializer::from_str(text) {
        let value = Value::deserialize(doc).map_err(|e| invalid(path, format!("not YAML: {}", one_line(&e))))?;
        values.push(value);
    }
    let filled: Vec<usize> = (0..values.len()).filter(|&i| !values[i].is_null()).collect();
    let index = match filled[..] {
        [i] => i,
        [] => return Err(invalid(path, format!("holds no {what}"))),
        _ => return Err(invalid(path, format!("holds {} YAML documents; keep one, the {what}", filled.len()))),
    };
    let doc = serde_yaml_ng::Deserializer::from_str(text).nth(index).ok_or_else(|| invalid(path, "no document"))?;
    T::deserialize(doc).map_err(|e| {
        let message = one_line(&e);
        match object_in_error(&message, &values[index]) {
            Some(id) => invalid(path, format!("collision object '{id}': {message}")),
            None => invalid(path, format!("not a {what}: {message}")),
        }
    })
}

/// The id of the collision object that a deserialization error's path (`world.collision_objects[3]...`) points at.
fn object_in_error(message: &str, doc: &Value) -> Option<String> {
    let key = "collision_objects[";
    let start = message.find(key)? + key.len();
    let index: usize = message[start..].split(']').next()?.parse().ok()?;
    let objects = doc.get("world").unwrap_or(doc).get("collision_objects")?;
    Some(objects.get(index)?.get("id")?.as_str()?.to_string())
}

/// A normalised quaternion; zero or non-finite ones are refused (`what` names where it came from).
fn unit_quaternion(q: QuaternionMsg, what: &dyn Fn(&str) -> Error) -> Result<UnitQuaternion<f64>> {
    let raw = Quaternion::new(q.w, q.x, q.y, q.z);
    let norm = raw.norm();
    if !norm.is_finite() {
        return Err(what("the orientation quaternion is not finite"));
    }
    if norm < 1e-9 {
        return Err(what("the orientation quaternion is zero (write w: 1 for no rotation)"));
    }
    Ok(UnitQuaternion::new_normalize(raw))
}

fn isometry(position: [f64; 3], rotation: UnitQuaternion<f64>, what: &dyn Fn(&str) -> Error) -> Result<Isometry3<f64>> {
    if !position.iter().all(|v| v.is_finite()) {
        return Err(what("the position is not finite"));
    }
    Ok(Isometry3::from_parts(Translation3::from(Vector3::from(position)), rotation))
}

fn pose(msg: &PoseMsg, what: &dyn Fn(&str) -> Error) -> Result<Isometry3<f64>> {
    let rotation = match msg.orientation {
        Some(q) => unit_quaternion(q, what)?,
        None => UnitQuaternion::identity(),
    };
    isometry([msg.position.x, msg.position.y, msg.position.z], rotation, what)
}

/// A primitive in rmplan's terms: the shape and [`SceneObject::dimensions`]' numbers (box: sides; sphere: r;
/// cylinder: r, length); `names` lists the dimensions as the file orders them, for the message when some are
/// missing.
fn primitive(kind: &str, dims: &[f64], names: &str, what: &dyn Fn(&str) -> Error) -> Result<(Shape, [f64; 3])> {
    let needed = match kind {
        "box" => 3,
        "sphere" => 1,
        "cylinder" => 2,
        "cone" => return Err(what("cones are not supported")),
        "mesh" => return Err(what("meshes are not supported")),
        "plane" => return Err(what("planes are not supported")),
        other => return Err(what(&format!("unknown shape type '{other}'"))),
    };
    if dims.len() != needed {
        return Err(what(&format!("a {kind} needs {needed} dimensions ({names}), got {}", dims.len())));
    }
    if !dims.iter().all(|&v| v.is_finite() && v > 0.0) {
        return Err(what(&format!("the {kind}'s dimensions must be positive")));
    }
    Ok(match kind {
        "box" => (Shape::Box, [dims[0], dims[1], dims[2]]),
        "sphere" => (Shape::Sphere, [dims[0], 0.0, 0.0]),
        _ => (Shape::Cylinder, [dims[0], dims[1], 0.0]),
    })
}

/// MoveIt's `SolidPrimitive` type (1 BOX, 2 SPHERE, 3 CYLINDER, 4 CONE; the names are accepted too) as a shape
/// name, and its dimensions in [`primitive`]'s order (a cylinder's are [height, radius] in the message).
fn solid_primitive(msg: &PrimitiveMsg, what: &dyn Fn(&str) -> Error) -> Result<(Shape, [f64; 3])> {
    let kind = match &msg.kind {
        Value::Number(n) => match n.as_u64() {
            Some(1) => "box",
            Some(2) => "sphere",
            Some(3) => "cylinder",
            Some(4) => "cone",
            _ => return Err(what(&format!("unknown primitive type {n}"))),
        },
        Value::String(s) => match s.to_ascii_uppercase().as_str() {
            "BOX" => "box",
            "SPHERE" => "sphere",
            "CYLINDER" => "cylinder",
            "CONE" => "cone",
            _ => return Err(what(&format!("unknown primitive type '{s}'"))),
        },
        _ => return Err(what("a primitive's type must be a number")),
    };
    let mut dims = msg.dimensions.clone();
    let names = match kind {
        "box" => "x, y, z",
        "cylinder" => {
            if dims.len() == 2 {
                dims.swap(0, 1);
            }
            "height, radius"
        }
        _ => "radius",
    };
    primitive(kind, &dims, names, what)
}

/// The scene object of one primitive placed at `placement` (in the scene frame).
fn scene_object(name: String, (shape, dims): (Shape, [f64; 3]), placement: &Isometry3<f64>) -> SceneObject {
    let [roll, pitch, yaw] = rpy(&placement.rotation.to_rotation_matrix());
    let t = placement.translation.vector;
    SceneObject {
        name,
        shape,
        size: (shape == Shape::Box).then_some(dims),
        radius: (shape != Shape::Box).then_some(dims[0]),
        length: (shape == Shape::Cylinder).then_some(dims[1]),
        position: [t.x, t.y, t.z],
        rpy: [roll, pitch, yaw],
    }
}

/// The roll, pitch, yaw that [`crate::spatial::rotation_from_rpy`] turns back into `r` (R = Rz(yaw) Ry(pitch)
/// Rx(roll)), to rounding also at and near pitch ±90°, where nalgebra's `euler_angles` loses 1e-8: the yaw first,
/// then pitch and roll from the rotation with that yaw taken off, so that they make up for any error in it.
fn rpy(r: &Rotation3<f64>) -> [f64; 3] {
    let m = r.matrix();
    let yaw = if m[(0, 0)].hypot(m[(1, 0)]) > 1e-12 { m[(1, 0)].atan2(m[(0, 0)]) } else { 0.0 };
    let rest = (Rotation3::from_axis_angle(&Vector3::z_axis(), -yaw) * r).into_inner();
    let pitch = (-rest[(2, 0)]).atan2(rest[(0, 0)]);
    let roll = (-rest[(1, 2)]).atan2(rest[(1, 1)]);
    [roll, pitch, yaw]
}

/// `id`, or `id/k` (k from 0, the primitive's index) when the object has several shapes.
fn shape_name(id: &str, k: usize, count: usize) -> String {
    if count == 1 {
        id.to_string()
    } else {
        format!("{id}/{k}")
    }
}

// ---- planning scene YAML ----

/// A `moveit_msgs/PlanningScene` (or `PlanningSceneWorld`) YAML file: every primitive of every collision object
/// becomes one scene object, placed at the object's pose composed with the primitive's.
pub fn read_planning_scene(path: &Path) -> Result<MoveitScene> {
    planning_scene_from_str(&read_text(path)?, path)
}

fn planning_scene_from_str(text: &str, path: &Path) -> Result<MoveitScene> {
    let msg: PlanningSceneMsg = one_document(text, path, "MoveIt planning scene")?;
    let objects = match (msg.world, msg.collision_objects) {
        (Some(world), _) => world.collision_objects,
        (None, Some(objects)) => objects,
        (None, None) => return Err(invalid(path, "not a MoveIt planning scene: no world.collision_objects")),
    };
    let mut out = Vec::new();
    let mut frame: Option<(String, String)> = None; // (frame, the first object in it)
    let mut ids: Vec<String> = Vec::new();
    for (i, object) in objects.iter().enumerate() {
        let id = object.id.clone().unwrap_or_default();
        if id.trim().is_empty() {
            return Err(invalid(path, format!("collision object {i} (world.collision_objects[{i}]) has no id")));
        }
        if ids.contains(&id) {
            return Err(invalid(path, format!("collision object '{id}' is listed twice")));
        }
        ids.push(id.clone());
        let bad = |what: &str| invalid(path, format!("collision object '{id}': {what}"));
        check_operation(object.operation.as_ref(), &bad)?;
        if !object.meshes.is_empty() {
            return Err(bad("meshes are not supported (only box, sphere and cylinder primitives)"));
        }
        if !object.planes.is_empty() {
            return Err(bad("planes are not supported (only box, sphere and cylinder primitives)"));
        }
        if object.primitives.is_empty() {
            return Err(bad("has no primitives"));
        }
        if object.primitive_poses.len() != object.primitives.len() {
            return Err(bad(&format!(
                "{} primitives but {} primitive_poses",
                object.primitives.len(),
                object.primitive_poses.len()
            )));
        }
        let object_frame = object.header.frame_id.clone().unwrap_or_default();
        let object_frame = object_frame.trim().trim_start_matches('/');
        if !object_frame.is_empty() {
            match &frame {
                None => frame = Some((object_frame.to_string(), id.clone())),
                Some((f, first)) if f != object_frame => {
                    return Err(bad(&format!(
                        "is in frame '{object_frame}' but '{first}' is in '{f}'; rmplan reads every object in one \
                         frame, the robot's base"
                    )))
                }
                Some(_) => {}
            }
        }
        let object_pose = match &object.pose {
            // MoveIt's unset pose (all zeros, as ROS 1 leaves it) is the identity.
            Some(p) if is_unset(p) => Isometry3::identity(),
            Some(p) => pose(p, &|what| bad(&format!("pose: {what}")))?,
            None => Isometry3::identity(),
        };
        let count = object.primitives.len();
        for (k, (prim, prim_pose)) in object.primitives.iter().zip(&object.primitive_poses).enumerate() {
            let bad_k = |what: &str| bad(&format!("primitive {k}: {what}"));
            let shape = solid_primitive(prim, &bad_k)?;
            let placement = object_pose * pose(prim_pose, &|what| bad_k(&format!("pose: {what}")))?;
            out.push(scene_object(shape_name(&id, k, count), shape, &placement));
        }
    }
    Ok(MoveitScene {
        name: msg.name.unwrap_or_default(),
        frame: frame.map(|(f, _)| f).unwrap_or_default(),
        objects: out,
    })
}

/// MoveIt's `isEmpty(Pose)`: position and quaternion all zero.
fn is_unset(p: &PoseMsg) -> bool {
    let q = p.orientation.map_or([0.0; 4], |q| [q.x, q.y, q.z, q.w]);
    [p.position.x, p.position.y, p.position.z].iter().chain(&q).all(|&v| v == 0.0)
}

/// Only ADD (0) describes geometry; `ros2 topic echo` writes the byte as `"\0"`, ROS 1 as `0`.
fn check_operation(op: Option<&Value>, bad: &dyn Fn(&str) -> Error) -> Result<()> {
    let code = match op {
        None | Some(Value::Null) => return Ok(()),
        Some(Value::Number(n)) => n.as_u64(),
        Some(Value::String(s)) => match s.as_str() {
            "\0" | "0" | "ADD" | "add" => Some(0),
            "\u{1}" | "REMOVE" | "remove" => Some(1),
            "\u{2}" | "APPEND" | "append" => Some(2),
            "\u{3}" | "MOVE" | "move" => Some(3),
            other => other.parse().ok(),
        },
        Some(_) => None,
    };
    match code {
        Some(0) => Ok(()),
        Some(1) => Err(bad("operation REMOVE is not supported (only ADD describes a scene)")),
        Some(2) => Err(bad("operation APPEND is not supported (only ADD describes a scene)")),
        Some(3) => Err(bad("operation MOVE is not supported (only ADD describes a scene)")),
        _ => Err(bad("unknown operation (only ADD, 0, describes a scene)")),
    }
}

// ---- the .scene text format ----

/// One whitespace-separated word of a `.scene` file and its line, or the rest of a `* NAME` line.
enum Token<'a> {
    Word(usize, &'a str),
    Object(usize, &'a str),
}

struct Words<'a> {
    tokens: Vec<Token<'a>>,
    next: usize,
    path: &'a Path,
}

impl<'a> Words<'a> {
    fn error(&self, what: &str) -> Error {
        match self.tokens.get(self.next.saturating_sub(1)) {
            Some(Token::Word(line, _) | Token::Object(line, _)) => invalid(self.path, format!("line {line}: {what}")),
            None => invalid(self.path, what),
        }
    }

    fn word(&mut self, expected: &str) -> Result<&'a str> {
        let token = self.tokens.get(self.next);
        self.next += 1;
        match token {
            Some(Token::Word(_, w)) => Ok(w),
            Some(Token::Object(line, name)) => {
                Err(invalid(self.path, format!("line {line}: expected {expected}, found the object '* {name}'")))
            }
            None => Err(invalid(self.path, format!("ends early: expected {expected} (and the closing '.')"))),
        }
    }

    fn number(&mut self, expected: &str) -> Result<f64> {
        let w = self.word(expected)?;
        match w.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(self.error(&format!("expected {expected}, found '{w}'"))),
        }
    }

    fn numbers<const N: usize>(&mut self, expected: &str) -> Result<[f64; N]> {
        let mut out = [0.0; N];
        for v in &mut out {
            *v = self.number(expected)?;
        }
        Ok(out)
    }

    fn count(&mut self, expected: &str) -> Result<usize> {
        let w = self.word(expected)?;
        w.parse().map_err(|_| self.error(&format!("expected {expected}, found '{w}'")))
    }

    /// MoveIt's `readPoseFromText`: a position line, then a quaternion line x y z w.
    fn pose(&mut self, of: &str) -> Result<Isometry3<f64>> {
        let position = self.numbers::<3>(&format!("the position of {of}"))?;
        let [x, y, z, w] = self.numbers::<4>(&format!("the orientation x y z w of {of}"))?;
        let what = |problem: &str| self.error(&format!("{of}: {problem}"));
        let rotation = unit_quaternion(QuaternionMsg { x, y, z, w }, &what)?;
        isometry(position, rotation, &what)
    }
}

/// MoveIt's `.scene` text (RViz's scene export, `PlanningScene::saveGeometryToStream`): the scene's name, then per
/// object `* NAME`, in the newer form its pose (a position line, an x y z w line), the shape count, per shape its
/// type, dimensions (box: x y z; sphere: r; cylinder: r length), pose and colour lines, in the newer form the
/// subframes (a count, then a name and a pose each); a `.` line ends the scene. Like MoveIt, the form is told by the
/// line after the first `* NAME`: a pose line has spaces, a shape count has none.
pub fn read_scene_text(path: &Path) -> Result<MoveitScene> {
    scene_text_from_str(&read_text(path)?, path)
}

fn scene_text_from_str(text: &str, path: &Path) -> Result<MoveitScene> {
    let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l));
    let name = lines.next().map(|(_, l)| l.trim().to_string()).unwrap_or_default();
    let rest: Vec<(usize, &str)> = lines.collect();
    let newer = rest
        .iter()
        .position(|(_, l)| l.starts_with('*'))
        .and_then(|i| rest.get(i + 1))
        .is_some_and(|(_, l)| l.trim().contains(char::is_whitespace));
    let mut tokens = Vec::new();
    for &(number, line) in &rest {
        let mut words = line.split_whitespace();
        if words.next() == Some("*") {
            let name = line.trim_start().strip_prefix('*').unwrap_or_default().trim();
            tokens.push(Token::Object(number, name));
        } else {
            tokens.extend(line.split_whitespace().map(|w| Token::Word(number, w)));
        }
    }
    let mut words = Words { tokens, next: 0, path };
    let mut objects = Vec::new();
    let mut ids: Vec<&str> = Vec::new();
    loop {
        let token = words.tokens.get(words.next);
        words.next += 1;
        let (line, id) = match token {
            Some(Token::Object(line, id)) => (*line, *id),
            Some(Token::Word(_, ".")) => break,
            Some(Token::Word(line, w)) => {
                return Err(invalid(path, format!("line {line}: expected '* NAME' or the closing '.', found '{w}'")))
            }
            None => return Err(invalid(path, "ends before the closing '.'")),
        };
        if id.is_empty() {
            return Err(invalid(path, format!("line {line}: an object without a name")));
        }
        if ids.contains(&id) {
            return Err(invalid(path, format!("line {line}: object '{id}' is listed twice")));
        }
        ids.push(id);
        let object_pose = if newer { words.pose(&format!("object '{id}'"))? } else { Isometry3::identity() };
        let count = words.count(&format!("the shape count of object '{id}'"))?;
        if count == 0 {
            return Err(invalid(path, format!("line {line}: object '{id}' has no shapes")));
        }
        for k in 0..count {
            let of = format!("object '{id}' shape {k}");
            let kind = words.word(&format!("the type of {of}"))?;
            let (wanted, names) = match kind {
                "box" => (3, "x y z"),
                "sphere" => (1, "radius"),
                "cylinder" => (2, "radius length"),
                _ => (0, ""),
            };
            let mut dims = Vec::with_capacity(wanted);
            for _ in 0..wanted {
                dims.push(words.number(&format!("the dimensions ({names}) of {of}"))?);
            }
            let shape = primitive(kind, &dims, names, &|what| words.error(&format!("{of}: {what}")))?;
            let placement = object_pose * words.pose(&of)?;
            words.numbers::<4>(&format!("the colour r g b a of {of}"))?;
            objects.push(scene_object(shape_name(id, k, count), shape, &placement));
        }
        if newer {
            let subframes = words.count(&format!("the subframe count of object '{id}'"))?;
            for _ in 0..subframes {
                let subframe = words.word(&format!("a subframe name of object '{id}'"))?;
                words.pose(&format!("subframe '{subframe}' of object '{id}'"))?;
            }
        }
    }
    Ok(MoveitScene { name, frame: String::new(), objects })
}

// ---- motion plan request YAML ----

/// A `moveit_msgs/MotionPlanRequest` YAML file (also as a MoveGroup goal's `request` or a GetMotionPlan call's
/// `motion_plan_request`): the group, the start joint state and the first goal's joint, position and orientation
/// constraints (the first of each; MoveIt accepts any one of several goals, so the first is one it would accept).
pub fn read_motion_request(path: &Path) -> Result<MotionRequest> {
    motion_request_from_str(&read_text(path)?, path)
}

fn motion_request_from_str(text: &str, path: &Path) -> Result<MotionRequest> {
    let mut msg: MotionPlanRequestMsg = one_document(text, path, "MoveIt motion plan request")?;
    while msg.goal_constraints.is_empty() {
        match msg.request.take().or(msg.motion_plan_request.take()) {
            Some(inner) => msg = *inner,
            None => break,
        }
    }
    let start = match msg.start_state.map(|s| s.joint_state) {
        Some(js) if !js.name.is_empty() => {
            if js.name.len() != js.position.len() {
                return Err(invalid(
                    path,
                    format!("start_state: {} joint names but {} positions", js.name.len(), js.position.len()),
                ));
            }
            for (name, value) in js.name.iter().zip(&js.position) {
                if name.trim().is_empty() {
                    return Err(invalid(path, "start_state: a joint without a name"));
                }
                if !value.is_finite() {
                    return Err(invalid(path, format!("start_state: joint '{name}' has no finite position")));
                }
            }
            Some(js.name.into_iter().zip(js.position).collect())
        }
        Some(js) if !js.position.is_empty() => {
            return Err(invalid(path, "start_state: joint positions without joint names"));
        }
        _ => None,
    };
    let goal = msg.goal_constraints.into_iter().next().unwrap_or_default();
    if goal.joint_constraints.is_empty()
        && goal.position_constraints.is_empty()
        && goal.orientation_constraints.is_empty()
    {
        return Err(invalid(path, "the request has no goal constraint (joint, position or orientation)"));
    }
    let mut joint_goal = Vec::new();
    for c in &goal.joint_constraints {
        let name = c.joint_name.trim();
        if name.is_empty() {
            return Err(invalid(path, "goal joint constraint without a joint_name"));
        }
        let bad = |what: &str| invalid(path, format!("goal joint constraint on '{name}': {what}"));
        if !c.position.is_finite() {
            return Err(bad("the position is not finite"));
        }
        let tolerance = c.tolerance_above.max(c.tolerance_below);
        let tolerances = [c.tolerance_above, c.tolerance_below];
        if !tolerances.iter().all(|t| t.is_finite() && *t >= 0.0) || tolerance <= 0.0 {
            return Err(bad("tolerance_above and tolerance_below must be finite, not negative, one positive"));
        }
        joint_goal.push((name.to_string(), c.position, tolerance));
    }
    let position_goal = goal.position_constraints.first().map(|c| position_goal(c, path)).transpose()?;
    let orientation_goal = goal.orientation_constraints.first().map(|c| orientation_goal(c, path)).transpose()?;
    Ok(MotionRequest {
        group_name: msg.group_name.filter(|g| !g.trim().is_empty()),
        start,
        joint_goal: (!joint_goal.is_empty()).then_some(joint_goal),
        position_goal,
        orientation_goal,
    })
}

fn position_goal(c: &PositionConstraintMsg, path: &Path) -> Result<PositionGoal> {
    let link = c.link_name.trim();
    if link.is_empty() {
        return Err(invalid(path, "goal position constraint without a link_name"));
    }
    let bad = |what: &str| invalid(path, format!("goal position constraint on '{link}': {what}"));
    let offset = c.target_point_offset;
    if [offset.x, offset.y, offset.z] != [0.0; 3] {
        return Err(bad("a non-zero target_point_offset is not supported (the goal is the link's origin)"));
    }
    let region = &c.constraint_region;
    let (Some(prim), Some(centre)) = (region.primitives.first(), region.primitive_poses.first()) else {
        return Err(bad(if region.meshes.is_empty() {
            "the constraint_region needs a primitive and its pose"
        } else {
            "mesh constraint regions are not supported"
        }));
    };
    let (shape, dims) = solid_primitive(prim, &|what| bad(&format!("constraint_region: {what}")))?;
    let centre = pose(centre, &|what| bad(&format!("constraint_region pose: {what}")))?.translation.vector;
    // The largest ball around the centre that the region holds.
    let tolerance = match shape {
        Shape::Box => dims.iter().cloned().fold(f64::INFINITY, f64::min) / 2.0,
        Shape::Cylinder => dims[0].min(dims[1] / 2.0),
        _ => dims[0],
    };
    Ok(PositionGoal { link: link.to_string(), position: [centre.x, centre.y, centre.z], tolerance })
}

fn orientation_goal(c: &OrientationConstraintMsg, path: &Path) -> Result<OrientationGoal> {
    let link = c.link_name.trim();
    if link.is_empty() {
        return Err(invalid(path, "goal orientation constraint without a link_name"));
    }
    let bad = |what: &str| invalid(path, format!("goal orientation constraint on '{link}': {what}"));
    let q = unit_quaternion(c.orientation, &bad)?;
    let tolerances = [c.absolute_x_axis_tolerance, c.absolute_y_axis_tolerance, c.absolute_z_axis_tolerance];
    let tolerance = tolerances.iter().cloned().fold(0.0, f64::max);
    if !tolerances.iter().all(|t| t.is_finite() && *t >= 0.0) || tolerance <= 0.0 {
        return Err(bad("the absolute axis tolerances must be finite, not negative, one positive"));
    }
    Ok(OrientationGoal { link: link.to_string(), quaternion: [q.i, q.j, q.k, q.w], tolerance })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::SceneFile;
    use crate::spatial::rotation_from_rpy;
    use nalgebra::Matrix3;
    use std::f64::consts::FRAC_PI_2;

    fn fixture(name: &str) -> std::path::PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/moveit").join(name)
    }

    fn object<'a>(objects: &'a [SceneObject], name: &str) -> &'a SceneObject {
        objects.iter().find(|o| o.name == name).unwrap_or_else(|| panic!("no object '{name}'"))
    }

    fn close(a: &[f64], b: &[f64]) -> bool {
        a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-9)
    }

    fn rotation(o: &SceneObject) -> Matrix3<f64> {
        rotation_from_rpy(o.rpy)
    }

    /// The error message of reading `file` through [`SceneFile::read`], checked to be one line naming the file.
    fn scene_error(file: &str) -> String {
        let message = SceneFile::read(&fixture(file)).unwrap_err().to_string();
        assert!(message.contains(file) && !message.contains('\n'), "{message}");
        message
    }

    fn request_error(file: &str) -> String {
        let message = read_motion_request(&fixture(file)).unwrap_err().to_string();
        assert!(message.contains(file) && !message.contains('\n'), "{message}");
        message
    }

    /// The two objects of `fixture`, a quarter turn about z at (1, 0, 0.5): a box 0.2 along the object's x, a
    /// cylinder 0.1 up and turned a quarter about the object's x.
    fn check_fixture_object(objects: &[SceneObject]) {
        let b = object(objects, "fixture/0");
        assert_eq!((b.shape, b.size), (Shape::Box, Some([0.1, 0.2, 0.3])));
        assert!(close(&b.position, &[1.0, 0.2, 0.5]), "{:?}", b.position);
        assert!(close(&b.rpy, &[0.0, 0.0, FRAC_PI_2]), "{:?}", b.rpy);
        let c = object(objects, "fixture/1");
        assert_eq!((c.shape, c.radius, c.length), (Shape::Cylinder, Some(0.02), Some(0.4)));
        assert!(close(&c.position, &[1.0, 0.0, 0.6]), "{:?}", c.position);
        // Rz(90°) Rx(90°) by hand: local x -> scene y, local y -> scene z, local z (the axis) -> scene x.
        let expected = Matrix3::new(0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0);
        assert!((rotation(c) - expected).norm() < 1e-9, "{}", rotation(c));
    }

    #[test]
    fn planning_scene_primitives_become_scene_objects() {
        let scene = read_planning_scene(&fixture("planning_scene.yaml")).unwrap();
        assert_eq!((scene.name.as_str(), scene.frame.as_str()), ("test_cell", "base_link"));
        let names: Vec<&str> = scene.objects.iter().map(|o| o.name.as_str()).collect();
        assert_eq!(names, ["table", "ball", "bottle", "fixture/0", "fixture/1"]);
        let table = object(&scene.objects, "table");
        assert_eq!((table.shape, table.size), (Shape::Box, Some([1.2, 0.8, 0.1])));
        assert!(close(&table.position, &[0.5, 0.0, -0.05]) && close(&table.rpy, &[0.0; 3]));
        let ball = object(&scene.objects, "ball");
        assert_eq!((ball.shape, ball.radius, ball.length), (Shape::Sphere, Some(0.05), None));
        assert!(close(&ball.position, &[0.4, -0.3, 0.05]));
        // MoveIt's [height, radius] is rmplan's radius and length; (0, 0, 2, 2) normalises to a quarter turn.
        let bottle = object(&scene.objects, "bottle");
        assert_eq!((bottle.shape, bottle.radius, bottle.length), (Shape::Cylinder, Some(0.04), Some(0.25)));
        assert!(close(&bottle.position, &[0.3, 0.3, 0.125]) && close(&bottle.rpy, &[0.0, 0.0, FRAC_PI_2]));
        check_fixture_object(&scene.objects);
        for o in &scene.objects {
            o.dimensions().unwrap();
        }
    }

    #[test]
    fn scene_text_in_both_forms() {
        let older = read_scene_text(&fixture("older_form.scene")).unwrap();
        assert_eq!(older.name, "older_cell");
        let names: Vec<&str> = older.objects.iter().map(|o| o.name.as_str()).collect();
        assert_eq!(names, ["table", "bottle/0", "bottle/1"]);
        let bottle = object(&older.objects, "bottle/0");
        // The text form writes a cylinder as radius, length.
        assert_eq!((bottle.shape, bottle.radius, bottle.length), (Shape::Cylinder, Some(0.04), Some(0.25)));
        assert!(close(&bottle.position, &[0.3, 0.3, 0.125]) && close(&bottle.rpy, &[0.0, 0.0, FRAC_PI_2]));
        let ball = object(&older.objects, "bottle/1");
        assert_eq!((ball.shape, ball.radius), (Shape::Sphere, Some(0.05)));
        assert!(close(&ball.position, &[0.3, 0.3, 0.3]));
        let table = object(&older.objects, "table");
        assert!(close(&table.position, &[0.5, 0.0, -0.05]) && table.size == Some([1.2, 0.8, 0.1]));

        let newer = read_scene_text(&fixture("newer_form.scene")).unwrap();
        assert_eq!(newer.name, "newer cell (RViz export)");
        let names: Vec<&str> = newer.objects.iter().map(|o| o.name.as_str()).collect();
        assert_eq!(names, ["table", "fixture/0", "fixture/1"]);
        assert!(close(&object(&newer.objects, "table").position, &[0.5, 0.0, -0.05]));
        check_fixture_object(&newer.objects);
    }

    #[test]
    fn rpy_reproduces_the_composed_rotation() {
        // At and near gimbal lock (pitch ±90°) too, the angles must give back the rotation to rounding.
        let bad = |what: &str| Error::Invalid(what.to_string());
        let mut quaternions =
            vec![(0.3, -0.2, 0.5, 0.8), (0.0, 1.0, 0.0, 1.0), (0.5, 0.5, 0.5, 0.5), (0.0, -1.0, 0.0, 0.0)];
        for pitch in [FRAC_PI_2 - 1e-7, -FRAC_PI_2 + 1e-9, 1.0] {
            let q = UnitQuaternion::from_euler_angles(0.3, pitch, -2.5);
            quaternions.push((q.i, q.j, q.k, q.w));
        }
        for (x, y, z, w) in quaternions {
            let q = unit_quaternion(QuaternionMsg { x, y, z, w }, &bad).unwrap();
            let placement = Isometry3::from_parts(Translation3::identity(), q);
            let o = scene_object("o".into(), (Shape::Sphere, [0.1, 0.0, 0.0]), &placement);
            assert!((rotation(&o) - q.to_rotation_matrix().matrix()).norm() < 1e-14, "{q:?} -> {:?}", o.rpy);
        }
    }

    #[test]
    fn bookshelf_cell_parses() {
        let scene = SceneFile::read(&fixture("bookshelf.scene.yaml")).unwrap();
        assert_eq!(scene.objects.len(), 5, "two side walls and three boards");
        assert!(scene.objects.iter().all(|o| o.shape == Shape::Box && o.name.starts_with("bookshelf/")));
        // Its front 0.6 m from the base along +x, nothing behind that; the boards between the walls.
        let front = |o: &SceneObject| o.position[0] - o.size.unwrap()[0] / 2.0;
        assert!(scene.objects.iter().all(|o| (front(o) - 0.6).abs() < 1e-9));
        let heights: Vec<f64> = scene.objects.iter().map(|o| o.position[2]).collect();
        assert!(close(&heights, &[0.45, 0.45, 0.01, 0.45, 0.89]), "{heights:?}");
    }

    #[test]
    fn unsupported_or_malformed_scenes_are_refused_by_name() {
        let m = scene_error("bad_cone.yaml");
        assert!(m.contains("'funnel'") && m.contains("cones are not supported"), "{m}");
        let m = scene_error("bad_mesh.yaml");
        assert!(m.contains("'bracket'") && m.contains("meshes are not supported"), "{m}");
        let m = scene_error("bad_frames.yaml");
        assert!(m.contains("'wall'") && m.contains("'world'") && m.contains("'base_link'"), "{m}");
        let m = scene_error("bad_quaternion.yaml");
        assert!(m.contains("'crate'") && m.contains("quaternion is zero"), "{m}");
        let m = scene_error("bad_dimensions.yaml");
        assert!(m.contains("'post'") && m.contains("cylinder needs 2 dimensions (height, radius), got 1"), "{m}");
        let m = scene_error("bad_cone.scene");
        assert!(m.contains("'funnel'") && m.contains("cones are not supported") && m.contains("line 6"), "{m}");
    }

    #[test]
    fn scene_details_follow_moveit() {
        let path = Path::new("inline.yaml");
        let object = |fields: &str| {
            format!(
                "world:\n  collision_objects:\n  - id: o\n    primitives:\n    - type: 2\n      dimensions: [0.1]\n    \
                 primitive_poses:\n    - position: {{x: 0.1, y: 0.0, z: 0.0}}\n{fields}"
            )
        };
        // An all-zero object pose is MoveIt's unset pose, the identity; an empty frame is the base.
        let zero = "    pose:\n      position: {x: 0, y: 0, z: 0}\n      orientation: {x: 0, y: 0, z: 0, w: 0}\n";
        let scene = planning_scene_from_str(&object(zero), path).unwrap();
        assert!(close(&scene.objects[0].position, &[0.1, 0.0, 0.0]) && scene.frame.is_empty());
        let moved = "    pose:\n      position: {x: 1, y: 0, z: 0}\n      orientation: {x: 0, y: 0, z: 0, w: 0}\n";
        assert!(planning_scene_from_str(&object(moved), path).unwrap_err().to_string().contains("quaternion is zero"));
        for (operation, accepted) in [("0", true), ("\"\\0\"", true), ("ADD", true), ("1", false), ("\"\\x03\"", false)]
        {
            let result = planning_scene_from_str(&object(&format!("    operation: {operation}\n")), path);
            assert_eq!(result.is_ok(), accepted, "{operation}: {result:?}");
        }
        let m = planning_scene_from_str(&object("    operation: 2\n"), path).unwrap_err().to_string();
        assert!(m.contains("'o'") && m.contains("APPEND"), "{m}");
        // A malformed field names the object it is in.
        let m = planning_scene_from_str(&object("    header: {frame_id: [1]}\n"), path).unwrap_err().to_string();
        assert!(m.starts_with("inline.yaml: collision object 'o'") && m.contains("frame_id"), "{m}");
        let two = object("").replace("primitive_poses:", "primitive_poses:\n    - {}\n   ");
        assert!(planning_scene_from_str(&two, path).unwrap_err().to_string().contains("1 primitives but 2"));
        let m = planning_scene_from_str("world: {collision_objects: []}\n---\nname: x\n", path).unwrap_err();
        assert!(m.to_string().contains("2 YAML documents"), "{m}");
        assert!(planning_scene_from_str("world: {collision_objects: [}", path).is_err());
        assert_eq!(planning_scene_from_str("collision_objects: []", path).unwrap().objects.len(), 0);
        assert!(planning_scene_from_str("name: nothing", path).is_err());
    }

    #[test]
    fn scene_text_errors_name_the_line() {
        let path = Path::new("inline.scene");
        let m = scene_text_from_str("s\n* box\n1\nbox\n0.1 0.1\n", path).unwrap_err().to_string();
        assert!(m.contains("inline.scene") && m.contains("dimensions (x y z) of object 'box' shape 0"), "{m}");
        let m = scene_text_from_str("s\n* b\n1\nmesh\n3 1\n", path).unwrap_err().to_string();
        assert!(m.contains("meshes are not supported"), "{m}");
        let m = scene_text_from_str("s\n* b\n1\nsphere\n0.1\n0 0 0\n0 0 0 1\n0 0 0 0\n", path).unwrap_err();
        assert!(m.to_string().contains("closing '.'"), "{m}");
        let m = scene_text_from_str("s\n* b\n1\nsphere\n0.1\n0 0 0\n0 0 0 0\n0 0 0 0\n.\n", path).unwrap_err();
        assert!(m.to_string().contains("line 7") && m.to_string().contains("quaternion is zero"), "{m}");
        assert_eq!(scene_text_from_str("empty\n.\n", path).unwrap().objects.len(), 0);
    }

    #[test]
    fn joint_goal_request() {
        let r = read_motion_request(&fixture("joint_goal.request.yaml")).unwrap();
        assert_eq!(r.group_name.as_deref(), Some("manipulator"));
        let start = r.start.unwrap();
        assert_eq!(start.len(), 6);
        assert_eq!(start[0], ("shoulder_pan_joint".to_string(), 1.383));
        // The first goal only; a joint's tolerance is the wider side.
        let goal = r.joint_goal.unwrap();
        assert_eq!(
            goal,
            [("shoulder_pan_joint".to_string(), 0.0, 0.02), ("shoulder_lift_joint".to_string(), -1.57, 0.01)]
        );
        assert!(r.position_goal.is_none() && r.orientation_goal.is_none());
    }

    #[test]
    fn pose_goal_request() {
        let r = read_motion_request(&fixture("pose_goal.request.yaml")).unwrap();
        assert_eq!(r.group_name.as_deref(), Some("manipulator"));
        assert!(r.start.is_none() && r.joint_goal.is_none());
        let p = r.position_goal.unwrap();
        assert_eq!((p.link.as_str(), p.position, p.tolerance), ("tool0", [0.55, 0.0, 0.234], 0.01));
        let o = r.orientation_goal.unwrap();
        assert_eq!(o.link, "tool0");
        assert!(close(&o.quaternion, &[0.0, 1.0, 0.0, 0.0]) && o.tolerance == 0.02, "{o:?}");
    }

    #[test]
    fn bad_requests_are_refused() {
        let m = request_error("bad_empty_goal.request.yaml");
        assert!(m.contains("the request has no goal constraint"), "{m}");
        let path = Path::new("inline.yaml");
        let request = |constraints: &str| format!("goal_constraints:\n- {constraints}\n");
        let error = |constraints: &str| motion_request_from_str(&request(constraints), path).unwrap_err().to_string();
        assert!(error("joint_constraints: [{joint_name: j, position: 0}]").contains("tolerance"));
        assert!(error("joint_constraints: [{joint_name: '', position: 0, tolerance_above: 1}]").contains("joint_name"));
        assert!(error("joint_constraints: [{joint_name: j, position: .nan, tolerance_above: 1}]").contains("finite"));
        let region = |kind: u8, dims: &str| {
            format!(
                "position_constraints: [{{link_name: tool0, constraint_region: {{primitives: [{{type: {kind}, \
                 dimensions: {dims}}}], primitive_poses: [{{position: {{x: 1, y: 2, z: 3}}}}]}}}}]"
            )
        };
        let goal = motion_request_from_str(&request(&region(1, "[0.1, 0.04, 0.2]")), path).unwrap();
        assert_eq!(
            goal.position_goal.unwrap(),
            PositionGoal { link: "tool0".into(), position: [1.0, 2.0, 3.0], tolerance: 0.02 }
        );
        assert!(error(&region(4, "[0.1, 0.1]")).contains("cones are not supported"));
        assert!(error(&region(2, "[-0.1]")).contains("positive"));
        assert!(error("orientation_constraints: [{link_name: t, orientation: {w: 1}}]").contains("tolerances"));
        let zero = "orientation_constraints: [{link_name: t, orientation: {w: 0}, absolute_x_axis_tolerance: 1}]";
        assert!(error(zero).contains("quaternion is zero"));
        let start = "start_state: {joint_state: {name: [a, b], position: [0]}}\n";
        let m = motion_request_from_str(&format!("{start}{}", request(&region(2, "[0.1]"))), path).unwrap_err();
        assert!(m.to_string().contains("2 joint names but 1 positions"), "{m}");
    }
}
