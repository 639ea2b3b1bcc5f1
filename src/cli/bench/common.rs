//! What the benchmarks share: summary statistics, the one builder of a benchmark run's `PlanSpec`
//! ([`SceneTask`], the paper task unless told otherwise), and small helpers: repository files, the output
//! directory, progress bars, JSON files and the machine's name.

use std::path::{Path, PathBuf};

use indicatif::{ProgressBar, ProgressStyle};
use nalgebra::Vector3;
use rmplan::output::Outputs;
use rmplan::planning::options::PayloadOptions;
use rmplan::planning::task::{PAPER_DIRECTION, PAPER_GOAL, PAPER_START};
use rmplan::planning::{PlanSpec, Planner, Start};
use rmplan::{Error, Payload, Result};

/// Summary statistics of a sample.
pub struct Stats {
    pub mean: f64,
    pub std: f64,
    pub min: f64,
    pub max: f64,
}

/// Mean, sample standard deviation (n − 1), minimum and maximum.
pub fn stats(values: &[f64]) -> Stats {
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let var = values.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / (n - 1.0).max(1.0);
    Stats {
        mean,
        std: var.sqrt(),
        min: values.iter().copied().fold(f64::INFINITY, f64::min),
        max: values.iter().copied().fold(f64::NEG_INFINITY, f64::max),
    }
}

/// "mean unit (max)" of `values` with `digits` decimals, or "—" when there are none (a measure that no plan has,
/// such as the first-solution time of plans that took the line seed): a table never prints NaN or −inf.
pub fn mean_and_max(values: &[f64], digits: usize, unit: &str) -> String {
    if values.is_empty() {
        return "—".into();
    }
    let s = stats(values);
    format!("{:.digits$}{unit} ({:.digits$})", s.mean, s.max)
}

/// A task that a benchmark plans many times: robot, scene, start, goal, RM sense, budget and payload.
#[derive(Clone, Debug)]
pub struct SceneTask {
    pub robot: PathBuf,
    pub scene: PathBuf,
    pub start: Start,
    pub goal: Vector3<f64>,
    /// Unit RM direction in base axes.
    pub direction: Vector3<f64>,
    pub maximize: bool,
    /// Planning time (s) of the planners that run RRT*; `None`: each planner's default.
    pub time: Option<f64>,
    pub payload: Option<Payload>,
}

impl SceneTask {
    /// The paper task (C10 → C14, RM along base x), minimising, each planner's default time, no payload.
    pub fn paper(robot: &Path, scene: &Path) -> SceneTask {
        SceneTask {
            robot: robot.to_path_buf(),
            scene: scene.to_path_buf(),
            start: Start::Configuration(PAPER_START.to_vec()),
            goal: Vector3::from(PAPER_GOAL),
            direction: Vector3::from(PAPER_DIRECTION),
            maximize: false,
            time: None,
            payload: None,
        }
    }

    /// One run of `planner` with `seed`. The options refuse a setting the planner does not take, so the time goes
    /// only to planners that run RRT* and the seed only to planners with randomness.
    pub fn spec(&self, planner: Planner, seed: u64) -> PlanSpec {
        let mut spec = PlanSpec::new(&self.robot, self.start.clone(), self.goal, self.direction);
        let o = &mut spec.options;
        o.planner = Some(planner);
        o.scene = Some(self.scene.clone());
        o.maximize = self.maximize;
        o.seed = planner.has_randomness().then_some(seed);
        o.time = self.time.filter(|_| planner.runs_rrt());
        if let Some(payload) = &self.payload {
            o.payload = PayloadOptions {
                payload: Some(payload.mass),
                payload_com: Some([payload.com.x, payload.com.y, payload.com.z]),
                payload_inertia: Some(payload.inertia),
            };
        }
        spec
    }
}

/// A repository file: relative to the working directory, else to the source tree rmplan was built from.
pub fn repo_file(path: &str) -> PathBuf {
    let local = PathBuf::from(path);
    if local.exists() {
        local
    } else {
        Path::new(env!("CARGO_MANIFEST_DIR")).join(path)
    }
}

/// A progress bar over `plans` plans, its message padded to `message_width` characters.
pub fn progress_bar(plans: u64, message_width: usize) -> ProgressBar {
    let template = format!("{{msg:{message_width}}} [{{bar:40}}] {{pos}}/{{len}} plans, {{elapsed}} (eta {{eta}})");
    ProgressBar::new(plans)
        .with_style(ProgressStyle::with_template(&template).unwrap_or_else(|_| ProgressStyle::default_bar()))
}

/// Stage `value` as pretty JSON with a final newline.
pub fn stage_json(outputs: &mut Outputs, path: &Path, value: &impl serde::Serialize) -> Result<()> {
    let text = serde_json::to_string_pretty(value).map_err(|e| Error::Invalid(e.to_string()))?;
    outputs.stage(path, (text + "\n").as_bytes())
}

/// The CPU and its core count, for the reports' headers.
pub fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    format!("{cpu}, {cores} cores")
}
