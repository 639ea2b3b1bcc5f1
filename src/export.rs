//! A timed joint trajectory in the formats robot stacks read: ROS 2 `trajectory_msgs/JointTrajectory` YAML (what
//! `ros2 topic pub` and ros2_control's JointTrajectoryController take), MoveIt's `moveit_msgs/RobotTrajectory`
//! YAML, a URScript program that streams `servoj` at the samples' fixed period, and CSV.
//!
//! Positions are written with every digit they have (shortest round-trip form), so a reader gets the plan's
//! numbers back exactly; times from 0, as `time_from_start` (seconds and nanoseconds) in the ROS formats.

use serde::Serialize;

use crate::error::{Error, Result};

/// The formats, by their command-line names.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ExportFormat {
    JointTrajectory,
    MoveIt,
    UrScript,
    Csv,
}

impl ExportFormat {
    pub const NAMES: [&'static str; 4] = ["joint-trajectory", "moveit", "urscript", "csv"];

    pub fn parse(name: &str) -> Result<ExportFormat> {
        match name {
            "joint-trajectory" => Ok(ExportFormat::JointTrajectory),
            "moveit" => Ok(ExportFormat::MoveIt),
            "urscript" => Ok(ExportFormat::UrScript),
            "csv" => Ok(ExportFormat::Csv),
            other => Err(Error::Invalid(format!(
                "unknown export format '{other}' (choose {})",
                ExportFormat::NAMES.join(", ")
            ))),
        }
    }

    /// The file extension a file of this format has.
    pub fn extension(self) -> &'static str {
        match self {
            ExportFormat::JointTrajectory | ExportFormat::MoveIt => "yaml",
            ExportFormat::UrScript => "script",
            ExportFormat::Csv => "csv",
        }
    }
}

/// A trajectory to export: joint names in the chain's order, and per instant the positions, and the velocities
/// and accelerations where the trajectory has them (all or none).
#[derive(Clone, Debug, PartialEq)]
pub struct ExportTrajectory {
    pub joint_names: Vec<String>,
    pub times: Vec<f64>,
    pub positions: Vec<Vec<f64>>,
    pub velocities: Option<Vec<Vec<f64>>>,
    pub accelerations: Option<Vec<Vec<f64>>>,
    /// The fixed sample period (s) of controller-rate samples; `None` for waypoints.
    pub period_s: Option<f64>,
}

impl ExportTrajectory {
    /// Checks the shapes and that every number is finite and the times start at 0 and increase.
    pub fn validate(&self) -> Result<()> {
        let (count, n) = (self.times.len(), self.joint_names.len());
        let bad = |what: String| Err(Error::Invalid(format!("cannot export the trajectory: {what}")));
        if count < 2 || n == 0 {
            return bad(format!("{count} instants of {n} joints"));
        }
        let rows = |name: &str, rows: &[Vec<f64>]| -> Result<()> {
            if rows.len() != count || rows.iter().any(|r| r.len() != n || r.iter().any(|v| !v.is_finite())) {
                return bad(format!("its {name} are not {count} finite rows of {n} values"));
            }
            Ok(())
        };
        rows("positions", &self.positions)?;
        if let Some(v) = &self.velocities {
            rows("velocities", v)?;
        }
        if let Some(a) = &self.accelerations {
            rows("accelerations", a)?;
        }
        if self.times[0] != 0.0 || self.times.windows(2).any(|w| !(w[1] > w[0]) || !w[1].is_finite()) {
            return bad("its times must start at 0 and increase".into());
        }
        Ok(())
    }
}

impl ExportTrajectory {
    /// The trajectory of a plan JSON (`rmplan plan --out`): its controller-rate samples (`controller`, written
    /// with `--sample-rate`) when it has them and `samples` is true, else its waypoints (`positions`, `times`, and
    /// `velocities`/`accelerations` where present).
    pub fn from_plan_json(plan: &serde_json::Value, samples: bool) -> Result<ExportTrajectory> {
        let bad = |what: &str| Error::Invalid(format!("not an rmplan plan: {what}"));
        let numbers =
            |v: &serde_json::Value| -> Option<Vec<f64>> { v.as_array()?.iter().map(|x| x.as_f64()).collect() };
        let rows = |v: &serde_json::Value| -> Option<Vec<Vec<f64>>> { v.as_array()?.iter().map(numbers).collect() };
        let joint_names: Vec<String> = plan["joint_names"]
            .as_array()
            .and_then(|names| names.iter().map(|n| n.as_str().map(str::to_string)).collect())
            .ok_or_else(|| bad("no 'joint_names' list"))?;
        let (source, period_s) = match &plan["controller"] {
            controller if samples && controller.is_object() => {
                (controller, Some(controller["period_s"].as_f64().ok_or_else(|| bad("no 'controller.period_s'"))?))
            }
            _ => (plan, None),
        };
        let optional = |key: &str| -> Result<Option<Vec<Vec<f64>>>> {
            match &source[key] {
                serde_json::Value::Null => Ok(None),
                v => rows(v).map(Some).ok_or_else(|| bad(&format!("'{key}' is not a list of number lists"))),
            }
        };
        let trajectory = ExportTrajectory {
            joint_names,
            times: numbers(&source["times"]).ok_or_else(|| bad("no 'times' list of numbers"))?,
            positions: rows(&source["positions"]).ok_or_else(|| bad("no 'positions' list of number lists"))?,
            velocities: optional("velocities")?,
            accelerations: optional("accelerations")?,
            period_s,
        };
        trajectory.validate()?;
        Ok(trajectory)
    }
}

/// The trajectory in `format`.
pub fn export(trajectory: &ExportTrajectory, format: ExportFormat) -> Result<String> {
    trajectory.validate()?;
    match format {
        ExportFormat::JointTrajectory => yaml(&joint_trajectory(trajectory)),
        ExportFormat::MoveIt => yaml(&RobotTrajectory {
            joint_trajectory: joint_trajectory(trajectory),
            multi_dof_joint_trajectory: MultiDofJointTrajectory {
                header: Header::default(),
                joint_names: Vec::new(),
                points: Vec::new(),
            },
        }),
        ExportFormat::UrScript => urscript(trajectory),
        ExportFormat::Csv => Ok(csv(trajectory)),
    }
}

#[derive(Serialize, Default)]
struct Time {
    sec: i64,
    nanosec: u32,
}

impl Time {
    /// `builtin_interfaces/Duration` of `t` seconds, to the nearest nanosecond.
    fn from_seconds(t: f64) -> Time {
        let nanoseconds = (t * 1e9).round() as i64;
        Time { sec: nanoseconds.div_euclid(1_000_000_000), nanosec: nanoseconds.rem_euclid(1_000_000_000) as u32 }
    }
}

#[derive(Serialize, Default)]
struct Header {
    stamp: Time,
    frame_id: String,
}

#[derive(Serialize)]
struct JointTrajectoryPoint {
    positions: Vec<f64>,
    velocities: Vec<f64>,
    accelerations: Vec<f64>,
    effort: Vec<f64>,
    time_from_start: Time,
}

#[derive(Serialize)]
struct JointTrajectory {
    header: Header,
    joint_names: Vec<String>,
    points: Vec<JointTrajectoryPoint>,
}

#[derive(Serialize)]
struct MultiDofJointTrajectory {
    header: Header,
    joint_names: Vec<String>,
    points: Vec<serde_json::Value>,
}

#[derive(Serialize)]
struct RobotTrajectory {
    joint_trajectory: JointTrajectory,
    multi_dof_joint_trajectory: MultiDofJointTrajectory,
}

fn joint_trajectory(t: &ExportTrajectory) -> JointTrajectory {
    let row = |rows: &Option<Vec<Vec<f64>>>, k: usize| rows.as_ref().map_or_else(Vec::new, |r| r[k].clone());
    JointTrajectory {
        header: Header::default(),
        joint_names: t.joint_names.clone(),
        points: (0..t.times.len())
            .map(|k| JointTrajectoryPoint {
                positions: t.positions[k].clone(),
                velocities: row(&t.velocities, k),
                accelerations: row(&t.accelerations, k),
                effort: Vec::new(),
                time_from_start: Time::from_seconds(t.times[k]),
            })
            .collect(),
    }
}

fn yaml<T: Serialize>(value: &T) -> Result<String> {
    serde_yaml_ng::to_string(value).map_err(|e| Error::Invalid(format!("cannot write YAML: {e}")))
}

/// Digits after the point in URScript numbers: a fixed-point form (URScript has no exponent notation), 1e-12 rad
/// from the plan's value at most.
const URSCRIPT_DECIMALS: usize = 12;
/// `servoj`'s look-ahead (s) and gain: UR's documented defaults for smooth streaming (0.03–0.2 s, 100–2000).
const SERVOJ_LOOKAHEAD_S: f64 = 0.1;
const SERVOJ_GAIN: u32 = 300;
/// `movej` to the start, slowly (rad/s, rad/s²): the robot may be anywhere when the program starts.
const APPROACH_SPEED: f64 = 0.5;
const APPROACH_ACCELERATION: f64 = 0.5;

/// A URScript program: `movej` to the first sample, then one `servoj` per sample at the fixed period.
fn urscript(t: &ExportTrajectory) -> Result<String> {
    let period = t.period_s.ok_or_else(|| {
        Error::Invalid(
            "URScript streams servoj at a fixed period: export controller-rate samples (plan with --sample-rate 125)"
                .into(),
        )
    })?;
    if t.joint_names.len() != 6 {
        return Err(Error::Invalid(format!(
            "URScript drives six-joint UR arms; this chain has {} joints",
            t.joint_names.len()
        )));
    }
    let list = |q: &[f64]| {
        let values: Vec<String> = q.iter().map(|v| format!("{v:.URSCRIPT_DECIMALS$}")).collect();
        format!("[{}]", values.join(", "))
    };
    let mut script = String::new();
    script += "# Generated by rmplan: the planned trajectory streamed with servoj.\n";
    script += &format!("# Joints in order: {}.\n", t.joint_names.join(", "));
    script += &format!("# {} samples every {} s ({:.3} s).\n", t.times.len(), period, t.times[t.times.len() - 1]);
    script += "def rmplan_trajectory():\n";
    script += &format!("  movej({}, a={APPROACH_ACCELERATION}, v={APPROACH_SPEED})\n", list(&t.positions[0]));
    for q in &t.positions {
        script +=
            &format!("  servoj({}, t={period}, lookahead_time={SERVOJ_LOOKAHEAD_S}, gain={SERVOJ_GAIN})\n", list(q));
    }
    script += "  stopj(2.0)\n";
    script += "end\n";
    script += "rmplan_trajectory()\n";
    Ok(script)
}

/// CSV: `time_s`, then a column per joint position, and velocity and acceleration columns where present.
fn csv(t: &ExportTrajectory) -> String {
    let mut header = vec!["time_s".to_string()];
    header.extend(t.joint_names.iter().cloned());
    if t.velocities.is_some() {
        header.extend(t.joint_names.iter().map(|j| format!("{j}_velocity")));
    }
    if t.accelerations.is_some() {
        header.extend(t.joint_names.iter().map(|j| format!("{j}_acceleration")));
    }
    let mut text = header.join(",") + "\n";
    for k in 0..t.times.len() {
        let mut row = vec![format!("{:?}", t.times[k])];
        row.extend(t.positions[k].iter().map(|v| format!("{v:?}")));
        for rows in [&t.velocities, &t.accelerations].into_iter().flatten() {
            row.extend(rows[k].iter().map(|v| format!("{v:?}")));
        }
        text += &row.join(",");
        text += "\n";
    }
    text
}

/// Checks a URScript program as this module writes it: balanced `def`/`end` blocks and parentheses and
/// brackets, one `servoj` per sample, every number finite. Returns the `servoj` targets.
pub fn check_urscript(script: &str) -> Result<Vec<Vec<f64>>> {
    let bad = |what: String| Err(Error::Invalid(format!("URScript check: {what}")));
    let mut depth = 0i32;
    let mut targets = Vec::new();
    for (line_number, line) in script.lines().enumerate() {
        let code = line.split('#').next().unwrap_or("").trim();
        if code.is_empty() {
            continue;
        }
        let (mut round, mut square) = (0i32, 0i32);
        for c in code.chars() {
            match c {
                '(' => round += 1,
                ')' => round -= 1,
                '[' => square += 1,
                ']' => square -= 1,
                _ => {}
            }
            if round < 0 || square < 0 {
                return bad(format!("line {}: a closing bracket before its opening one", line_number + 1));
            }
        }
        if round != 0 || square != 0 {
            return bad(format!("line {}: unbalanced brackets", line_number + 1));
        }
        if code.starts_with("def ") {
            if !code.ends_with("():") {
                return bad(format!("line {}: a def without '():'", line_number + 1));
            }
            depth += 1;
        } else if code == "end" {
            depth -= 1;
            if depth < 0 {
                return bad(format!("line {}: 'end' without a block", line_number + 1));
            }
        } else if let Some(arguments) = code.strip_prefix("servoj(") {
            if depth == 0 {
                return bad(format!("line {}: servoj outside a function", line_number + 1));
            }
            let list = arguments.strip_prefix('[').and_then(|a| a.split(']').next());
            let values: Option<Vec<f64>> = list
                .and_then(|l| l.split(',').map(|v| v.trim().parse::<f64>().ok().filter(|v| v.is_finite())).collect());
            match values {
                Some(q) if q.len() == 6 => targets.push(q),
                _ => return bad(format!("line {}: servoj needs six finite joint values", line_number + 1)),
            }
        }
    }
    if depth != 0 {
        return bad("a def without its end".into());
    }
    Ok(targets)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn trajectory(period: Option<f64>) -> ExportTrajectory {
        let times: Vec<f64> = (0..5).map(|k| k as f64 * 0.008).collect();
        let positions: Vec<Vec<f64>> =
            (0..5).map(|k| (0..6).map(|j| 0.1 * j as f64 - 1.0 / 3.0 + 1e-7 * k as f64).collect()).collect();
        ExportTrajectory {
            joint_names: (1..=6).map(|j| format!("joint_{j}")).collect(),
            times,
            velocities: Some(positions.iter().map(|q| q.iter().map(|v| v * 0.5).collect()).collect()),
            accelerations: None,
            positions,
            period_s: period,
        }
    }

    #[test]
    fn yaml_formats_read_back_exactly() {
        let t = trajectory(None);
        for format in [ExportFormat::JointTrajectory, ExportFormat::MoveIt] {
            let text = export(&t, format).unwrap();
            let value: serde_json::Value = serde_yaml_ng::from_str(&text).unwrap();
            let jt = if format == ExportFormat::MoveIt { &value["joint_trajectory"] } else { &value };
            assert_eq!(jt["joint_names"][5], "joint_6");
            let points = jt["points"].as_array().unwrap();
            assert_eq!(points.len(), 5);
            for (k, p) in points.iter().enumerate() {
                let q: Vec<f64> = p["positions"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
                assert_eq!(q, t.positions[k]);
                let time = p["time_from_start"]["sec"].as_f64().unwrap()
                    + 1e-9 * p["time_from_start"]["nanosec"].as_f64().unwrap();
                assert!((time - t.times[k]).abs() < 1e-9);
                assert!(p["accelerations"].as_array().unwrap().is_empty());
            }
        }
    }

    #[test]
    fn urscript_needs_a_fixed_period_and_six_joints_and_passes_its_check() {
        assert!(export(&trajectory(None), ExportFormat::UrScript).unwrap_err().to_string().contains("--sample-rate"));
        let t = trajectory(Some(0.008));
        let script = export(&t, ExportFormat::UrScript).unwrap();
        let targets = check_urscript(&script).unwrap();
        assert_eq!(targets.len(), 5);
        for (q, p) in targets.iter().zip(&t.positions) {
            for j in 0..6 {
                assert!((q[j] - p[j]).abs() < 1e-11);
            }
        }
        let mut seven = t.clone();
        seven.joint_names.push("joint_7".into());
        for rows in [&mut seven.positions].into_iter().chain(seven.velocities.as_mut()) {
            rows.iter_mut().for_each(|r| r.push(0.0));
        }
        assert!(export(&seven, ExportFormat::UrScript).unwrap_err().to_string().contains("six-joint"));
        // The check catches what a broken program would have.
        for broken in
            [script.replace("end\n", ""), script.replacen("servoj([", "servoj(", 1), script.replacen(']', "", 1)]
        {
            assert_ne!(broken, script);
            assert!(check_urscript(&broken).is_err(), "{broken}");
        }
        assert!(check_urscript("def f():\n  servoj([1, 2, nan, 4, 5, 6], t=0.008)\nend\n").is_err());
    }

    #[test]
    fn csv_reads_back_exactly_and_bad_trajectories_are_refused() {
        let t = trajectory(None);
        let text = export(&t, ExportFormat::Csv).unwrap();
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        assert_eq!(header.len(), 13);
        assert_eq!(header[7], "joint_1_velocity");
        for (k, line) in lines.enumerate() {
            let values: Vec<f64> = line.split(',').map(|v| v.parse().unwrap()).collect();
            assert_eq!(values[0], t.times[k]);
            assert_eq!(&values[1..7], t.positions[k].as_slice());
        }
        let mut nan = t.clone();
        nan.positions[2][3] = f64::NAN;
        assert!(export(&nan, ExportFormat::Csv).is_err());
        let mut late = t.clone();
        late.times[0] = 0.5;
        assert!(export(&late, ExportFormat::Csv).is_err());
        assert!(ExportFormat::parse("rosbag").unwrap_err().to_string().contains("joint-trajectory"));
    }
}
