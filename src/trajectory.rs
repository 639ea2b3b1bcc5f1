//! The joint-trajectory file format shared by the command line and the planners.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// `{"joint_names": [...], "positions": [[..n..], ...]}`; planners add more fields, which readers ignore.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct JointTrajectory {
    pub joint_names: Vec<String>,
    pub positions: Vec<Vec<f64>>,
}

impl JointTrajectory {
    pub fn read(path: &Path) -> Result<JointTrajectory> {
        let io = |reason: String| Error::Io { path: path.to_path_buf(), reason };
        let text = std::fs::read_to_string(path).map_err(|e| io(e.to_string()))?;
        let t: JointTrajectory = serde_json::from_str(&text).map_err(|e| io(format!("not a trajectory: {e}")))?;
        if t.positions.is_empty() {
            return Err(io("the trajectory has no waypoints".into()));
        }
        Ok(t)
    }

    /// Check that the trajectory is for these joints, in this order, and has finite values.
    pub fn check_joints(&self, joint_names: &[String]) -> Result<()> {
        if self.joint_names != joint_names {
            return Err(Error::Invalid(format!(
                "trajectory joints [{}] do not match the chain [{}]",
                self.joint_names.join(", "),
                joint_names.join(", ")
            )));
        }
        for (i, row) in self.positions.iter().enumerate() {
            if row.len() != joint_names.len() {
                return Err(Error::Invalid(format!(
                    "waypoint {i} has {} values, expected {}",
                    row.len(),
                    joint_names.len()
                )));
            }
            if row.iter().any(|v| !v.is_finite()) {
                return Err(Error::Invalid(format!("waypoint {i} has a non-finite value")));
            }
        }
        Ok(())
    }
}
