//! Scene and robot-collision descriptions (JSON), read here so the C++ shim only builds FCL objects from them.
//!
//! Scene file: `{"objects": [{"name": "table", "shape": "box", "size": [x, y, z], "position": [..],
//! "rpy": [..]}, {"shape": "sphere", "radius": r, ...}, {"shape": "cylinder" | "capsule", "radius": r,
//! "length": l, ...}]}` — positions in the robot's base frame, cylinders and capsules along their local z axis.
//!
//! Robot collision file: `{"capsules": [{"link": NAME, "radius": r, "from": [x, y, z], "to": [x, y, z]}]}` — one
//! or more capsules per link, segment ends in that link's frame. Used where the URDF only has meshes.

use std::path::Path;

use nalgebra::Vector3;
use serde::Deserialize;

use crate::error::{Error, Result};
use crate::robot::RobotModel;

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

/// A capsule on a moving body, segment ends in the body's frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BodyCapsule {
    pub body: usize,
    pub radius: f64,
    pub from: Vector3<f64>,
    pub to: Vector3<f64>,
}

fn read_json<T: for<'de> Deserialize<'de>>(path: &Path, what: &str) -> Result<T> {
    let io = |reason: String| Error::Io { path: path.to_path_buf(), reason };
    let text = std::fs::read_to_string(path).map_err(|e| io(e.to_string()))?;
    serde_json::from_str(&text).map_err(|e| io(format!("not a {what} file: {e}")))
}

impl SceneFile {
    pub fn read(path: &Path) -> Result<SceneFile> {
        let scene: SceneFile = read_json(path, "scene")?;
        for o in &scene.objects {
            o.dimensions()?;
        }
        Ok(scene)
    }
}

impl CollisionFile {
    pub fn read(path: &Path) -> Result<CollisionFile> {
        read_json(path, "robot collision")
    }

    /// The capsules on the moving bodies of `model`. Capsules on links of the fixed base are dropped (they cannot
    /// move into anything); capsules on links outside the chain are an error.
    pub fn body_capsules(&self, model: &RobotModel) -> Result<Vec<BodyCapsule>> {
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
            out.push(BodyCapsule { body, radius: c.radius, from: place(c.from), to: place(c.to) });
        }
        Ok(out)
    }
}

/// The collision file that belongs to a URDF: `NAME.collision.json` beside `NAME.urdf`.
pub fn default_collision_file(urdf: &Path) -> std::path::PathBuf {
    urdf.with_extension("collision.json")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::ChainSpec;

    #[test]
    fn shipped_ur5_files_parse() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("robots");
        let model = RobotModel::from_urdf_file(dir.join("ur5.urdf"), &ChainSpec::default()).unwrap();
        let capsules = CollisionFile::read(&default_collision_file(&dir.join("ur5.urdf"))).unwrap();
        let on_bodies = capsules.body_capsules(&model).unwrap();
        assert!(on_bodies.len() >= model.dof(), "every moving body has geometry");
        let scene = SceneFile::read(&dir.join("ur5_paper_scene.json")).unwrap();
        let names: Vec<&str> = scene.objects.iter().map(|o| o.name.as_str()).collect();
        assert_eq!(names, ["table", "cup", "hand"]);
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
