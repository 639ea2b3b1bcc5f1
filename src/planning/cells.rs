//! The cluttered-cell task set (issue 18 item 5): planning problems in realistic robot cells — a shelf, a bin, a
//! cage, under a table, a narrow passage — for the UR5 (with a gripper's collision shapes) and the Panda, 20 per
//! cell type and robot, each with a start and a goal configuration and the goal tip pose. Made and shown feasible
//! (RRT* from the start to the goal position, orientation free, within 10 s) by
//! `cargo run --release --example make_cells`; the cells are described in `robots/README.md`. Paths are relative to
//! the repository root.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// Where the set lives, relative to the repository root.
pub const CELL_TASKS: &str = "robots/cells/tasks.json";

/// One problem of the set.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CellTask {
    pub name: String,
    /// The cell type: `shelf`, `bin`, `cage`, `under_table` or `passage`.
    pub cell: String,
    /// `UR5` or `Panda`.
    pub robot: String,
    pub urdf: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tip: Option<String>,
    /// The robot's collision shapes; `None`: the URDF's own (as `rmplan plan --collision`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub collision: Option<String>,
    pub scene: String,
    pub start: Vec<f64>,
    pub goal_q: Vec<f64>,
    /// The tip frame's position (m) and orientation (quaternion x, y, z, w) at `goal_q`, in base axes.
    pub goal_position: [f64; 3],
    pub goal_orientation: [f64; 4],
    /// Unit RM direction: the approach direction into the cell's target region.
    pub direction: [f64; 3],
}

/// The file: a comment and the tasks.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CellTaskFile {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub comment: Option<String>,
    pub tasks: Vec<CellTask>,
}

impl CellTask {
    /// The checks that need no robot model: known robot, matching lengths, finite numbers, a unit direction.
    pub fn check(&self) -> Result<()> {
        let bad = |what: String| Error::Invalid(format!("cell task '{}': {what}", self.name));
        if !matches!(self.robot.as_str(), "UR5" | "Panda") {
            return Err(bad(format!("unknown robot '{}' (UR5 or Panda)", self.robot)));
        }
        if self.start.is_empty() || self.start.len() != self.goal_q.len() {
            return Err(bad(format!("start has {} joints, goal_q {}", self.start.len(), self.goal_q.len())));
        }
        let numbers = self.start.iter().chain(&self.goal_q).chain(&self.goal_position);
        if !numbers.chain(&self.goal_orientation).chain(&self.direction).all(|v| v.is_finite()) {
            return Err(bad("numbers must be finite".into()));
        }
        let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
        if (norm(&self.direction) - 1.0).abs() > 1e-6 {
            return Err(bad(format!("direction {:?} is not a unit vector", self.direction)));
        }
        if (norm(&self.goal_orientation) - 1.0).abs() > 1e-5 {
            return Err(bad(format!("goal_orientation {:?} is not a unit quaternion", self.goal_orientation)));
        }
        Ok(())
    }
}

/// The task set of [`CELL_TASKS`] under the repository root `root`, each task checked by [`CellTask::check`].
pub fn cell_tasks(root: &Path) -> Result<Vec<CellTask>> {
    let path = root.join(CELL_TASKS);
    let text = std::fs::read_to_string(&path).map_err(|e| Error::Invalid(format!("{}: {e}", path.display())))?;
    let file: CellTaskFile = serde_json::from_str(&text)
        .map_err(|e| Error::Invalid(format!("{}: not a cell task file: {e}", path.display())))?;
    for task in &file.tasks {
        task.check()?;
    }
    Ok(file.tasks)
}

#[cfg(test)]
mod tests {
    use std::collections::BTreeMap;

    use nalgebra::{Quaternion, Rotation3, UnitQuaternion, Vector3};

    use super::*;
    use crate::batch::tip_pose_batch;
    use crate::planning::context::{Context, ContextSpec};

    fn root() -> &'static Path {
        Path::new(env!("CARGO_MANIFEST_DIR"))
    }

    /// What a group of tasks shares, so that it plans in one context: URDF, tip link, collision shapes, scene.
    type ContextKey = (String, Option<String>, Option<String>, String);

    /// The tasks grouped by the context they plan in (robot, tip, collision shapes, scene): one load each.
    fn by_context(tasks: &[CellTask]) -> BTreeMap<ContextKey, Vec<&CellTask>> {
        let mut groups: BTreeMap<_, Vec<&CellTask>> = BTreeMap::new();
        for t in tasks {
            let key = (t.urdf.clone(), t.tip.clone(), t.collision.clone(), t.scene.clone());
            groups.entry(key).or_default().push(t);
        }
        groups
    }

    fn context(urdf: &str, tip: &Option<String>, collision: &Option<String>, scene: &str) -> Context {
        let spec = ContextSpec {
            urdf: root().join(urdf),
            tip: tip.clone(),
            collision: collision.as_ref().map(|c| root().join(c)),
            scene: Some(root().join(scene)),
            ..ContextSpec::default()
        };
        Context::load(&spec).unwrap_or_else(|e| panic!("{urdf} in {scene}: {e}"))
    }

    #[test]
    fn cells_set_has_five_cell_types_of_twenty_problems_per_robot() {
        let tasks = cell_tasks(root()).unwrap();
        for robot in ["UR5", "Panda"] {
            let mut per_cell: BTreeMap<&str, usize> = BTreeMap::new();
            for t in tasks.iter().filter(|t| t.robot == robot) {
                *per_cell.entry(t.cell.as_str()).or_default() += 1;
            }
            assert!(per_cell.len() >= 5, "{robot}: {per_cell:?}");
            assert!(per_cell.values().all(|&n| n >= 20), "{robot}: {per_cell:?}");
        }
        let mut names: Vec<&str> = tasks.iter().map(|t| t.name.as_str()).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), tasks.len(), "task names repeat");
        for t in &tasks {
            assert!(root().join(&t.urdf).is_file() && root().join(&t.scene).is_file(), "{}", t.name);
            assert!(t.collision.as_ref().is_none_or(|c| root().join(c).is_file()), "{}", t.name);
            let norm = Vector3::from(t.direction).norm();
            assert!((norm - 1.0).abs() < 1e-6, "{}: direction {:?}", t.name, t.direction);
        }
    }

    #[test]
    fn cells_configurations_are_valid_and_goals_are_their_forward_kinematics() {
        let tasks = cell_tasks(root()).unwrap();
        for ((urdf, tip, collision, scene), group) in by_context(&tasks) {
            let ctx = context(&urdf, &tip, &collision, &scene);
            for t in group {
                for (what, q) in [("start", &t.start), ("goal_q", &t.goal_q)] {
                    assert!(ctx.model.within_limits(q), "{}: {what} outside the joint limits", t.name);
                    let contact = ctx.world.contact(q).unwrap();
                    assert!(contact.is_none(), "{}: {what} collides with {contact:?}", t.name);
                }
                let (rotation, position) = tip_pose_batch(&ctx.model, &t.goal_q).unwrap()[0];
                let error = (position - Vector3::from(t.goal_position)).amax();
                assert!(error < 1e-6, "{}: goal_position is {error} m off the forward kinematics", t.name);
                let [x, y, z, w] = t.goal_orientation;
                let stored = UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z));
                let fk = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(rotation));
                // q and −q are the same rotation.
                let off = (fk.coords - stored.coords).amax().min((fk.coords + stored.coords).amax());
                assert!(off < 1e-6, "{}: goal_orientation is {off} off the forward kinematics", t.name);
            }
        }
    }

    #[test]
    fn cells_file_refuses_unknown_fields_and_bad_tasks() {
        let tasks = cell_tasks(root()).unwrap();
        let mut text = serde_json::to_value(&tasks[0]).unwrap();
        text["extra"] = serde_json::json!(1);
        assert!(serde_json::from_value::<CellTask>(text).is_err());
        let mut bad = tasks[0].clone();
        bad.direction = [1.0, 1.0, 0.0];
        assert!(bad.check().unwrap_err().to_string().contains("not a unit vector"));
        bad = tasks[0].clone();
        bad.goal_q.pop();
        assert!(bad.check().is_err());
        assert!(cell_tasks(Path::new("/nonexistent")).is_err());
    }
}
