//! `rmplan view`: one self-contained HTML file that animates plans — the robot's collision shapes moving along each
//! trajectory among the scene's obstacles, the tip path coloured by RM, RM and the ISO/TS 15066 speed ratio over
//! time, play/pause and a time slider; several plans side by side, one viewport each, as the paper's Figs. 3–4
//! compare planners.
//!
//! Rust poses every shape at every frame ([`motion`]); the page (`view/view.html`, `view/view.js`) only places
//! meshes and draws the charts. three.js (Debian's `libjs-three`, found by `build.rs`) is bundled into the file with
//! its licence, so the view opens offline.
//!
//! Other commands write a view with [`ViewWorld::load`] and [`view_html`].

mod motion;
mod scale;

use std::path::{Path, PathBuf};

use clap::Args;
use nalgebra::Vector3;
use rmplan::output::Outputs;
use rmplan::scene::{robot_shapes, RobotShape, SceneFile, SceneObject, Shape};
use rmplan::spatial::rotation_from_rpy;
use rmplan::{Error, Result, RobotModel};
use serde_json::{json, Value};

use self::motion::{quantise, quantised_pose, Motion, QUANTUM};
use self::scale::{hex, Scale, STOPS};
use super::args::RobotArgs;
use super::plot::PALETTE;

#[derive(Args, Debug)]
pub struct ViewArgs {
    /// A plan JSON (`rmplan plan --out`); repeat it to compare plans side by side.
    #[arg(long, value_name = "PLAN.json", required = true)]
    pub trajectory: Vec<PathBuf>,
    #[command(flatten)]
    pub robot: RobotArgs,
    /// Scene whose obstacles to draw (rmplan's JSON, or a MoveIt scene), as given to `rmplan plan`.
    #[arg(long, value_name = "FILE")]
    pub scene: Option<PathBuf>,
    /// Robot collision capsules JSON (default: NAME.collision.json beside the URDF if present, else the URDF's
    /// primitive collision shapes), as given to `rmplan plan`.
    #[arg(long, value_name = "FILE")]
    pub collision: Option<PathBuf>,
    /// The view (HTML).
    #[arg(long, value_name = "FILE.html")]
    pub out: PathBuf,
}

const TEMPLATE: &str = include_str!("view/view.html");
const SCRIPT: &str = include_str!("view/view.js");
const THREE_JS: &str = include_str!(env!("RMPLAN_THREE_JS_FILE"));
const THREE_JS_LICENSE: &str = include_str!(env!("RMPLAN_THREE_JS_LICENSE_FILE"));
/// Radius of the drawn tip path (m): a few pixels at the views' scale.
const PATH_RADIUS: f64 = 0.008;

pub fn run(args: &ViewArgs) -> Result<()> {
    let mut outputs = Outputs::new();
    outputs.declare(&args.out, "html")?;
    let world = ViewWorld::load(&args.robot, args.scene.as_deref(), args.collision.as_deref())?;
    let mut motions = Vec::with_capacity(args.trajectory.len());
    for path in &args.trajectory {
        let io = |reason: String| Error::Io { path: path.clone(), reason };
        let text = std::fs::read_to_string(path).map_err(|e| io(e.to_string()))?;
        let plan: Value = serde_json::from_str(&text).map_err(|e| io(format!("not a plan: {e}")))?;
        motions.push(Motion::new(&plan, &world.model, &world.shapes).map_err(|e| io(e.to_string()))?);
    }
    let html = render(&motions, &world.shapes, &world.obstacles)?;
    outputs.stage(&args.out, html.as_bytes())?;
    outputs.commit()?;
    let planners: Vec<&str> = motions.iter().map(|m| m.planner.as_str()).collect();
    println!(
        "{} plan{} ({}), {} shapes, {} obstacles, {:.2} MB -> {}",
        motions.len(),
        if motions.len() == 1 { "" } else { "s" },
        planners.join(", "),
        world.shapes.len(),
        world.obstacles.len(),
        html.len() as f64 / 1e6,
        args.out.display()
    );
    Ok(())
}

/// What a view shows besides the plans: the chain, its collision shapes and the scene's obstacles.
pub struct ViewWorld {
    pub model: RobotModel,
    pub shapes: Vec<RobotShape>,
    pub obstacles: Vec<SceneObject>,
}

impl ViewWorld {
    /// From the files a plan was made with (`--robot`, `--base`, `--tip`, `--scene`, `--collision`).
    pub fn load(robot: &RobotArgs, scene: Option<&Path>, collision: Option<&Path>) -> Result<ViewWorld> {
        let model = robot.load()?;
        let shapes = robot_shapes(&robot.robot, None, collision, &model)?;
        let obstacles = match scene {
            Some(path) => SceneFile::read(path)?.objects,
            None => Vec::new(),
        };
        Ok(ViewWorld { model, shapes, obstacles })
    }
}

/// The view of `plans` (plan JSON values, e.g. `serde_json::to_value(&plan)`) as one HTML document. An error names
/// the plan by its place in `plans`.
pub fn view_html(
    plans: &[Value],
    model: &RobotModel,
    shapes: &[RobotShape],
    obstacles: &[SceneObject],
) -> Result<String> {
    let motions = plans
        .iter()
        .enumerate()
        .map(|(k, p)| Motion::new(p, model, shapes).map_err(|e| Error::Invalid(format!("plan {}: {e}", k + 1))))
        .collect::<Result<Vec<_>>>()?;
    render(&motions, shapes, obstacles)
}

fn render(motions: &[Motion], shapes: &[RobotShape], obstacles: &[SceneObject]) -> Result<String> {
    if motions.is_empty() {
        return Err(Error::Invalid("a view needs at least one plan".into()));
    }
    let data = view_data(motions, shapes, obstacles)?;
    // `</` would end the <script> element that holds the data; `<\/` is the same JSON string.
    let data = serde_json::to_string(&data).map_err(|e| Error::Invalid(e.to_string()))?.replace("</", "<\\/");
    let title: Vec<&str> = motions.iter().map(|m| m.planner.as_str()).collect();
    Ok(fill(
        TEMPLATE,
        &[
            ("TITLE", &html_escape(&format!("rmplan view: {}", title.join(" | ")))),
            // An HTML comment ends at `-->`; the licence text has no reason to contain `--`.
            ("THREE_JS_LICENSE", &THREE_JS_LICENSE.replace("--", "- -")),
            ("THREE_JS", THREE_JS),
            ("DATA", &data),
            ("SCRIPT", SCRIPT),
        ],
    ))
}

/// Everything the page draws, as JSON: positions in metres, big arrays as integers in units of [`QUANTUM`].
fn view_data(motions: &[Motion], shapes: &[RobotShape], obstacles: &[SceneObject]) -> Result<Value> {
    let scale = Scale::spanning(motions.iter().flat_map(|m| m.rm.iter().copied()));
    let direction = motions[0].direction.filter(|d| motions.iter().all(|m| m.direction == Some(*d)));
    let scale_label = match direction {
        Some(d) => format!("RM along [{}, {}, {}] (kg)", short(d[0]), short(d[1]), short(d[2])),
        None => "RM (kg)".into(),
    };
    let robot: Vec<Value> =
        shapes.iter().map(|s| json!({"shape": shape_name(s.shape), "dims": round(&s.dims)})).collect();
    let mut scene = Vec::with_capacity(obstacles.len());
    for o in obstacles {
        let pose = quantised_pose(&Vector3::from(o.position), &rotation_from_rpy(o.rpy));
        scene
            .push(json!({"name": o.name, "shape": shape_name(o.shape), "dims": round(&o.dimensions()?), "pose": pose}));
    }
    let plans: Vec<Value> = motions
        .iter()
        .enumerate()
        .map(|(k, m)| {
            let c = PALETTE[k % PALETTE.len()];
            json!({
                "planner": m.planner,
                "colour": hex(&[c.0, c.1, c.2]),
                "cumulative_rm": round4(m.cumulative_rm),
                "duration": round4(m.duration()),
                "start": m.start,
                "step": m.step,
                "frames": m.frames,
                "poses": m.poses,
                "path": path(m, &scale),
                "times": m.times.iter().map(|&t| round4(t)).collect::<Vec<_>>(),
                "rm": m.rm.iter().map(|&v| round4(v)).collect::<Vec<_>>(),
                "iso": m.iso.as_ref().map(|(region, ratio)| json!({
                    "region": region, "ratio": ratio.iter().map(|&v| round4(v)).collect::<Vec<_>>()})),
            })
        })
        .collect();
    let (target, radius) = framing(motions, shapes);
    Ok(json!({
        "quantum": QUANTUM,
        "scale": {"min": round4(scale.min), "max": round4(scale.max), "label": scale_label,
                  "stops": STOPS.iter().map(hex).collect::<Vec<_>>()},
        "view": {"target": round(&target), "radius": round4(radius)},
        "robot": robot,
        "obstacles": scene,
        "path_radius": PATH_RADIUS,
        "plans": plans,
    }))
}

/// The tip path: a sphere at each waypoint and a cylinder between consecutive ones (placed as a capsule is, centre
/// and axis), each coloured by its RM on `scale`.
fn path(m: &Motion, scale: &Scale) -> Value {
    let points: Vec<i64> = m.tips.iter().flat_map(|p| [p.x, p.y, p.z].map(quantise)).collect();
    let mut segments = Vec::new();
    let mut segment_colours = Vec::new();
    for k in 1..m.tips.len() {
        let piece = RobotShape::capsule(0, PATH_RADIUS, m.tips[k - 1], m.tips[k]);
        if piece.shape != Shape::Capsule {
            continue; // the tip at rest
        }
        segments.extend(quantised_pose(&piece.translation, &piece.rotation));
        segments.push(quantise(piece.dims[1]));
        segment_colours.push(scale.colour((m.rm[k - 1] + m.rm[k]) / 2.0));
    }
    json!({
        "points": points,
        "colours": m.rm.iter().map(|&v| scale.colour(v)).collect::<Vec<_>>(),
        "segments": segments,
        "segment_colours": segment_colours,
    })
}

/// Centre and radius (m) of a sphere around every robot shape at every frame and the tip paths: what the cameras
/// look at (the obstacles may be much larger, a table or a cell).
fn framing(motions: &[Motion], shapes: &[RobotShape]) -> ([f64; 3], f64) {
    let (mut lo, mut hi) = (Vector3::repeat(f64::INFINITY), Vector3::repeat(f64::NEG_INFINITY));
    let mut include = |p: Vector3<f64>, r: f64| {
        lo = lo.inf(&(p - Vector3::repeat(r)));
        hi = hi.sup(&(p + Vector3::repeat(r)));
    };
    for m in motions {
        for tip in &m.tips {
            include(*tip, PATH_RADIUS);
        }
        // Frame after frame, the shapes in order.
        for (k, pose) in m.poses.chunks_exact(7).enumerate() {
            let s = &shapes[k % shapes.len()];
            let reach = match s.shape {
                Shape::Box => Vector3::from(s.dims).norm() / 2.0,
                Shape::Sphere => s.dims[0],
                Shape::Cylinder | Shape::Capsule => s.dims[0] + s.dims[1] / 2.0,
            };
            include(Vector3::new(pose[0] as f64, pose[1] as f64, pose[2] as f64) * QUANTUM, reach);
        }
    }
    let centre = (lo + hi) / 2.0;
    ([centre.x, centre.y, centre.z], ((hi - lo).norm() / 2.0).max(0.1))
}

fn shape_name(shape: Shape) -> &'static str {
    match shape {
        Shape::Box => "box",
        Shape::Sphere => "sphere",
        Shape::Cylinder => "cylinder",
        Shape::Capsule => "capsule",
    }
}

fn round4(v: f64) -> f64 {
    (v / QUANTUM).round() * QUANTUM
}

fn round(v: &[f64; 3]) -> [f64; 3] {
    v.map(round4)
}

/// A direction component without trailing zeros: `1`, `-0.5`.
fn short(v: f64) -> String {
    let text = format!("{v:.3}");
    text.trim_end_matches('0').trim_end_matches('.').to_string()
}

fn html_escape(text: &str) -> String {
    text.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// `template` with each `{{KEY}}` replaced by its value, in one pass: a value is never searched for markers (three.js
/// could contain anything).
fn fill(template: &str, values: &[(&str, &str)]) -> String {
    let mut out = String::with_capacity(template.len() + values.iter().map(|(_, v)| v.len()).sum::<usize>());
    let mut rest = template;
    while let Some(open) = rest.find("{{") {
        let Some(close) = rest[open..].find("}}") else { break };
        let key = &rest[open + 2..open + close];
        match values.iter().find(|(k, _)| *k == key) {
            Some((_, value)) => {
                out.push_str(&rest[..open]);
                out.push_str(value);
            }
            None => out.push_str(&rest[..open + close + 2]),
        }
        rest = &rest[open + close + 2..];
    }
    out.push_str(rest);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use rmplan::ChainSpec;

    #[test]
    fn markers_are_filled_once_and_values_are_not_searched() {
        let filled = fill("a {{X}} b {{Y}} {{other}}", &[("X", "{{Y}}"), ("Y", "y")]);
        assert_eq!(filled, "a {{Y}} b y {{other}}");
    }

    #[test]
    fn views_name_their_plans_and_bundle_three_js() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("robots");
        let robot = RobotArgs { robot: dir.join("ur5.urdf"), base: None, tip: None };
        let world = ViewWorld::load(&robot, Some(&dir.join("ur5_paper_scene.json")), None).unwrap();
        let model = RobotModel::from_urdf_file(dir.join("ur5.urdf"), &ChainSpec::default()).unwrap();
        let plan = json!({
            "joint_names": model.joint_names(), "planner": "clik-rm</script>",
            "positions": [[0.0, -1.0, 1.0, 0.0, 0.0, 0.0], [1.0, -1.0, 1.0, 0.0, 0.0, 0.0]],
            "times": [0.0, 1.0], "rm": [1.0, 2.0], "direction": [1.0, 0.0, 0.0],
        });
        let html = view_html(&[plan.clone(), plan], &world.model, &world.shapes, &world.obstacles).unwrap();
        assert!(html.contains("REVISION") && html.contains("License: Expat"));
        assert!(!html.contains("{{"), "every marker filled");
        // The planner's name cannot end the data's <script>: only the page's own three script elements close.
        assert_eq!(html.matches("</script>").count(), 3);
        assert!(html.contains("RM along [1, 0, 0] (kg)"));
        let bad = json!({"joint_names": ["a"], "positions": [[0.0]], "times": [0.0], "rm": [1.0]});
        let e = view_html(&[bad], &world.model, &world.shapes, &world.obstacles).unwrap_err().to_string();
        assert!(e.starts_with("plan 1: trajectory joints [a]"), "{e}");
    }
}
