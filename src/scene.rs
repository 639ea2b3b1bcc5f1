//! Scene and robot-collision descriptions (JSON), read here so the C++ shim only builds FCL objects from them.
//!
//! Scene file: `{"objects": [{"name": "table", "shape": "box", "size": [x, y, z], "position": [..],
//! "rpy": [..]}, {"shape": "sphere", "radius": r, ...}, {"shape": "cylinder" | "capsule", "radius": r,
//! "length": l, ...}]}` — positions in the robot's base frame, cylinders and capsules along their local z axis.
//! MoveIt's scenes are read too, by extension: `.yaml`/`.yml` a `moveit_msgs/PlanningScene`, `.scene` RViz's text
//! export ([`crate::moveit`]; their frame is taken as the robot's base).
//!
//! Robot geometry comes from a collision file, `{"capsules": [{"link": NAME, "radius": r, "from": [x, y, z],
//! "to": [x, y, z]}]}` — one or more capsules per link, segment ends in that link's frame — for URDFs that only
//! have meshes; otherwise from the URDF's own primitive `<collision>` elements (box, sphere, cylinder, capsule) of
//! every link that moves. Meshes are not used.

use std::path::Path;

use nalgebra::{Matrix3, Rotation3, Vector3};
use serde::Deserialize;

use crate::error::{Error, Result};
use crate::robot::RobotModel;
use crate::spatial::rotation_from_rpy;

/// Shapes of scene objects.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Shape {
    Box,
    Sphere,
    Cylinder,
    Capsule,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneObject {
    pub name: String,
    pub shape: Shape,
    #[serde(default)]
    pub size: Option<[f64; 3]>,
    #[serde(default)]
    pub radius: Option<f64>,
    #[serde(default)]
    pub length: Option<f64>,
    pub position: [f64; 3],
    #[serde(default)]
    pub rpy: [f64; 3],
}

impl SceneObject {
    /// Box: edge lengths; sphere: (r, 0, 0); cylinder and capsule: (r, length, 0).
    pub fn dimensions(&self) -> Result<[f64; 3]> {
        let bad = |what: &str| Error::Invalid(format!("scene object '{}': {what}", self.name));
        let positive = |v: f64| v.is_finite() && v > 0.0;
        let dims = match self.shape {
            Shape::Box => self.size.ok_or_else(|| bad("a box needs \"size\""))?,
            Shape::Sphere => [self.radius.ok_or_else(|| bad("a sphere needs \"radius\""))?, 0.0, 0.0],
            Shape::Cylinder | Shape::Capsule => [
                self.radius.ok_or_else(|| bad("needs \"radius\""))?,
                self.length.ok_or_else(|| bad("needs \"length\""))?,
                0.0,
            ],
        };
        let needed = match self.shape {
            Shape::Box => 3,
            Shape::Sphere => 1,
            _ => 2,
        };
        if !dims[..needed].iter().all(|&v| positive(v)) {
            return Err(bad("dimensions must be positive"));
        }
        if !self.position.iter().chain(&self.rpy).all(|v| v.is_finite()) {
            return Err(bad("position and rpy must be finite"));
        }
        Ok(dims)
    }
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    #[serde(default)]
    pub comment: Option<String>,
    pub objects: Vec<SceneObject>,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinkCapsule {
    pub link: String,
    pub radius: f64,
    pub from: [f64; 3],
    pub to: [f64; 3],
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CollisionFile {
    #[serde(default)]
    pub comment: Option<String>,
    pub capsules: Vec<LinkCapsule>,
}

/// A collision primitive rigidly attached to a moving body, placed in the body's frame. Cylinders and capsules
/// run along their local z axis; `dims` as for [`SceneObject::dimensions`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RobotShape {
    pub body: usize,
    pub shape: Shape,
    pub dims: [f64; 3],
    pub rotation: Matrix3<f64>,
    pub translation: Vector3<f64>,
}

impl RobotShape {
    /// A capsule around the segment `from`–`to` (a sphere when they coincide).
    pub fn capsule(body: usize, radius: f64, from: Vector3<f64>, to: Vector3<f64>) -> RobotShape {
        let axis = to - from;
        let length = axis.norm();
        let centre = (from + to) / 2.0;
        if length < 1e-9 {
            return RobotShape {
                body,
                shape: Shape::Sphere,
                dims: [radius, 0.0, 0.0],
                rotation: Matrix3::identity(),
                translation: centre,
            };
        }
        // z onto the segment; the half-turn about x covers the antiparallel case.
        let rotation = Rotation3::rotation_between(&Vector3::z(), &axis)
            .unwrap_or_else(|| Rotation3::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI));
        RobotShape {
            body,
            shape: Shape::Capsule,
            dims: [radius, length, 0.0],
            rotation: *rotation.matrix(),
            translation: centre,
        }
    }
}

fn read_json<T: for<'de> Deserialize<'de>>(path: &Path, what: &str) -> Result<T> {
    let io = |reason: String| Error::Io { path: path.to_path_buf(), reason };
    let text = std::fs::read_to_string(path).map_err(|e| io(e.to_string()))?;
    serde_json::from_str(&text).map_err(|e| io(format!("not a {what} file: {e}")))
}

impl SceneFile {
    /// A scene by its extension: `.yaml`/`.yml` a MoveIt planning scene, `.scene` MoveIt's text export, anything
    /// else rmplan's JSON.
    pub fn read(path: &Path) -> Result<SceneFile> {
        crate::reads::count(&crate::reads::SCENE_READS);
        let extension = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
        let moveit = match extension.as_deref() {
            Some("yaml" | "yml") => Some(crate::moveit::read_planning_scene(path)?),
            Some("scene") => Some(crate::moveit::read_scene_text(path)?),
            _ => None,
        };
        let Some(moveit) = moveit else {
            let scene: SceneFile = read_json(path, "scene")?;
            for o in &scene.objects {
                o.dimensions()?;
            }
            return Ok(scene);
        };
        for o in &moveit.objects {
            o.dimensions().map_err(|e| Error::Invalid(format!("{}: {e}", path.display())))?;
        }
        let frame = if moveit.frame.is_empty() {
            "its planning frame".to_string()
        } else {
            format!("frame '{}'", moveit.frame)
        };
        Ok(SceneFile {
            comment: Some(format!("MoveIt scene '{}' in {frame}, read as the robot's base frame", moveit.name)),
            objects: moveit.objects,
        })
    }
}

impl CollisionFile {
    pub fn read(path: &Path) -> Result<CollisionFile> {
        read_json(path, "robot collision")
    }

    /// The capsules on the moving bodies of `model`. Capsules on links of the fixed base are dropped (they cannot
    /// move into anything); capsules on unknown links are an error.
    pub fn robot_shapes(&self, model: &RobotModel) -> Result<Vec<RobotShape>> {
        let mut out = Vec::new();
        for c in &self.capsules {
            if !(c.radius.is_finite() && c.radius > 0.0 && c.from.iter().chain(&c.to).all(|v| v.is_finite())) {
                return Err(Error::Invalid(format!("collision capsule on '{}' has bad numbers", c.link)));
            }
            let frame = model.links().iter().find(|l| l.name == c.link).ok_or_else(|| Error::UnknownLink {
                name: c.link.clone(),
                known: model.links().iter().map(|l| l.name.as_str()).collect::<Vec<_>>().join(", "),
            })?;
            let Some(body) = frame.body else { continue };
            let place = |p: [f64; 3]| frame.rotation * Vector3::from(p) + frame.translation;
            out.push(RobotShape::capsule(body, c.radius, place(c.from), place(c.to)));
        }
        Ok(out)
    }
}

/// The collision file that belongs to a URDF: `NAME.collision.json` beside `NAME.urdf`.
pub fn default_collision_file(urdf: &Path) -> std::path::PathBuf {
    urdf.with_extension("collision.json")
}

/// The primitive `<collision>` elements of every moving link of `model` in the URDF at `urdf`, placed on their
/// bodies. Meshes are skipped.
pub fn urdf_collision_shapes(robot: &urdf_rs::Robot, model: &RobotModel) -> Result<Vec<RobotShape>> {
    let mut out = Vec::new();
    for link in &robot.links {
        let Some(frame) = model.links().iter().find(|f| f.name == link.name) else { continue };
        let Some(body) = frame.body else { continue };
        for c in &link.collision {
            let (shape, dims) = match c.geometry {
                urdf_rs::Geometry::Box { size } => (Shape::Box, size.0),
                urdf_rs::Geometry::Sphere { radius } => (Shape::Sphere, [radius, 0.0, 0.0]),
                urdf_rs::Geometry::Cylinder { radius, length } => (Shape::Cylinder, [radius, length, 0.0]),
                urdf_rs::Geometry::Capsule { radius, length } => (Shape::Capsule, [radius, length, 0.0]),
                urdf_rs::Geometry::Mesh { .. } => continue,
            };
            let origin_rotation = rotation_from_rpy(c.origin.rpy.0);
            let origin = Vector3::from(c.origin.xyz.0);
            let values = dims.iter().chain(&c.origin.xyz.0).chain(&c.origin.rpy.0);
            if !values.clone().all(|v| v.is_finite()) || dims[0] <= 0.0 {
                return Err(Error::UrdfMalformed(format!(
                    "collision geometry of link '{}' has bad numbers",
                    link.name
                )));
            }
            out.push(RobotShape {
                body,
                shape,
                dims,
                rotation: frame.rotation * origin_rotation,
                translation: frame.rotation * origin + frame.translation,
            });
        }
    }
    Ok(out)
}

/// The robot's collision geometry: the collision file when one is given or `NAME.collision.json` exists beside the
/// URDF, else the URDF's primitive collision elements (of `parsed` when the caller has the URDF parsed already,
/// else read from `urdf`).
pub fn robot_shapes(
    urdf: &Path,
    parsed: Option<&urdf_rs::Robot>,
    collision_file: Option<&Path>,
    model: &RobotModel,
) -> Result<Vec<RobotShape>> {
    let default = default_collision_file(urdf);
    let from_file = |file: &Path| {
        CollisionFile::read(file)?.robot_shapes(model).map_err(|e| match e {
            Error::UnknownLink { name, known } => Error::Io {
                path: file.to_path_buf(),
                reason: format!(
                    "collision shapes on link '{name}', which is not on the chain {} -> {} (links: {known}); \
                     give a collision file for this chain",
                    model.base_link(),
                    model.tip_link()
                ),
            },
            other => other,
        })
    };
    match collision_file {
        Some(file) => from_file(file),
        None if default.exists() => from_file(&default),
        None => match parsed {
            Some(robot) => urdf_collision_shapes(robot, model),
            None => urdf_collision_shapes(&crate::urdf::parse_urdf_file(urdf)?, model),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::urdf::ChainSpec;

    #[test]
    fn shipped_ur5_files_parse() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("robots");
        let model = RobotModel::from_urdf_file(dir.join("ur5.urdf"), &ChainSpec::default()).unwrap();
        let shapes = robot_shapes(&dir.join("ur5.urdf"), None, None, &model).unwrap();
        assert_eq!(shapes.len(), 6, "the shipped collision file: one capsule per moving body");
        assert!(shapes.iter().all(|s| s.shape == Shape::Capsule));
        // The UR5 URDF itself only has meshes.
        assert!(urdf_collision_shapes(&crate::urdf::parse_urdf_file(&dir.join("ur5.urdf")).unwrap(), &model)
            .unwrap()
            .is_empty());
        let scene = SceneFile::read(&dir.join("ur5_paper_scene.json")).unwrap();
        let names: Vec<&str> = scene.objects.iter().map(|o| o.name.as_str()).collect();
        assert_eq!(names, ["table", "cup", "hand"]);
    }

    #[test]
    fn sub_chain_names_the_collision_file_and_the_link_outside_it() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("robots");
        let model =
            RobotModel::from_urdf_file(dir.join("ur5.urdf"), &ChainSpec::new(Some("upper_arm_link"), None)).unwrap();
        let message = robot_shapes(&dir.join("ur5.urdf"), None, None, &model).unwrap_err().to_string();
        assert!(message.contains("ur5.collision.json") && message.contains("'shoulder_link'"), "{message}");
        assert!(message.contains("upper_arm_link -> tool0") && !message.contains('\n'), "{message}");
    }

    #[test]
    fn urdf_primitives_become_robot_shapes() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("robots");
        let urdf = dir.join("panda_collision.urdf");
        let model = RobotModel::from_urdf_file(&urdf, &ChainSpec::new(None, Some("panda_hand_tcp"))).unwrap();
        let shapes = robot_shapes(&urdf, None, None, &model).unwrap();
        // Every moving body has geometry; link0 (the fixed base) contributes none.
        assert!((0..model.dof()).all(|b| shapes.iter().any(|s| s.body == b)));
        assert!(shapes.iter().any(|s| s.shape == Shape::Cylinder) && shapes.iter().any(|s| s.shape == Shape::Sphere));
        // The finger (a locked side branch) rides on the hand's body.
        let finger = model.link_point("panda_leftfinger", Vector3::zeros()).unwrap();
        assert_eq!(finger.body, model.dof() - 1);
    }

    #[test]
    fn capsules_align_their_axis_with_the_segment() {
        for (from, to) in [([0.0, 0.0, 0.0], [0.3, -0.1, 0.2]), ([0.0, 0.0, 0.1], [0.0, 0.0, -0.1])] {
            let (a, b) = (Vector3::from(from), Vector3::from(to));
            let c = RobotShape::capsule(0, 0.05, a, b);
            assert!((c.rotation * Vector3::z() * c.dims[1] / 2.0 + c.translation - b).norm() < 1e-12);
        }
        assert_eq!(RobotShape::capsule(0, 0.05, Vector3::zeros(), Vector3::zeros()).shape, Shape::Sphere);
    }

    #[test]
    fn scene_files_dispatch_on_the_extension() {
        let moveit = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/moveit");
        let yaml = SceneFile::read(&moveit.join("planning_scene.yaml")).unwrap();
        assert_eq!(yaml.objects.len(), 5);
        assert!(yaml.comment.as_deref().is_some_and(|c| c.contains("frame 'base_link'")), "{:?}", yaml.comment);
        assert_eq!(SceneFile::read(&moveit.join("newer_form.scene")).unwrap().objects.len(), 3);
        assert_eq!(SceneFile::read(&moveit.join("bookshelf.scene.yaml")).unwrap().objects.len(), 5);
        // Any other extension is JSON, as before: a MoveIt scene under another name is not read as one.
        let copy = std::env::temp_dir().join(format!("rmplan_moveit_scene_{}.json", std::process::id()));
        std::fs::copy(moveit.join("planning_scene.yaml"), &copy).unwrap();
        let read = SceneFile::read(&copy);
        std::fs::remove_file(&copy).unwrap();
        assert!(read.unwrap_err().to_string().contains("not a scene file"));
    }

    #[test]
    fn bad_scene_objects_are_rejected() {
        let o: SceneObject =
            serde_json::from_str(r#"{"name": "s", "shape": "sphere", "radius": -1, "position": [0, 0, 0]}"#).unwrap();
        assert!(o.dimensions().is_err());
        let o: SceneObject = serde_json::from_str(r#"{"name": "b", "shape": "box", "position": [0, 0, 0]}"#).unwrap();
        assert!(o.dimensions().is_err());
        assert!(
            serde_json::from_str::<SceneObject>(r#"{"name": "x", "shape": "cone", "position": [0, 0, 0]}"#).is_err()
        );
    }
}
