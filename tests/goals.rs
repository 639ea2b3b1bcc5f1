//! Pose and joint goals (issue 18 items 1 and 2): every planner ends on a joint goal exactly and within the
//! tolerances of a pose goal, on the UR5's paper task and on the Panda; bad goals are one-line errors.

mod common;

use std::path::Path;

use common::{assert_error, repo, PAPER_START};

const START: [f64; 6] = [1.383, -0.933, -1.989, -1.790, 1.571, -0.188];
use nalgebra::Vector3;
use rmplan::batch::tip_pose_batch;
use rmplan::planning::{plan, GoalKind, PlanSpec, Planner, Start};

/// A collision-free IK solution of the paper's goal position (plain CLIK from the start, `--from`-style).
const PAPER_GOAL_Q: [f64; 6] = [0.26418064, -1.83799344, -1.72675625, -1.51924458, 1.13870488, -0.188];

fn paper_spec(planner: Planner, goal_kind: GoalKind) -> PlanSpec {
    let mut spec = PlanSpec::new(
        Path::new(&repo("robots/ur5.urdf")),
        Start::Configuration(START.to_vec()),
        Vector3::new(0.55, 0.0, 0.234),
        Vector3::x(),
    );
    spec.goal_kind = goal_kind;
    spec.options.planner = Some(planner);
    spec.options.scene = Some(repo("robots/ur5_paper_scene.json").into());
    if planner.runs_rrt() {
        spec.options.iterations = Some(400);
        spec.options.time = Some(30.0);
    }
    spec
}

const EVERY_PLANNER: [Planner; 6] =
    [Planner::RrtStar, Planner::RrtStarRm, Planner::ClikRm, Planner::Dm, Planner::DmRm, Planner::Hybrid];

#[test]
fn every_planner_ends_exactly_on_a_joint_goal() {
    for planner in EVERY_PLANNER {
        let plan = plan(&paper_spec(planner, GoalKind::Joints(PAPER_GOAL_Q.to_vec())))
            .unwrap_or_else(|e| panic!("{}: {e}", planner.name()));
        let last = plan.positions.last().unwrap();
        for (a, b) in last.iter().zip(PAPER_GOAL_Q) {
            assert!((a - b).abs() <= GoalKind::JOINT_TOLERANCE, "{}: {last:?}", planner.name());
        }
        assert!(plan.goal_joint_error.unwrap() <= GoalKind::JOINT_TOLERANCE);
        // The goal position is the goal configuration's tip.
        let tip = tip_pose_batch(
            &rmplan::robot::RobotModel::from_urdf_file(repo("robots/ur5.urdf"), &Default::default()).unwrap(),
            &PAPER_GOAL_Q,
        )
        .unwrap()[0]
            .1;
        assert!((Vector3::from(*plan.tip_positions.last().unwrap()) - tip).norm() < 1e-6);
        assert!(plan.goal_error_m < 1e-6 && plan.goal_orientation_error_rad.unwrap() < 1e-6, "{}", planner.name());
        assert_eq!(plan.positions[0], START.to_vec());
    }
}

#[test]
fn every_planner_reaches_a_pose_goal_with_the_start_orientation() {
    let tolerance = 0.01;
    for planner in EVERY_PLANNER {
        let mut spec = paper_spec(planner, GoalKind::Pose { orientation: None, tolerance });
        spec.options.refine = planner == Planner::RrtStarRm; // the refinement keeps the pose
        let plan = plan(&spec).unwrap_or_else(|e| panic!("{}: {e}", planner.name()));
        assert!(plan.goal_error_m <= 0.001, "{}: {} m", planner.name(), plan.goal_error_m);
        let angle = plan.goal_orientation_error_rad.unwrap();
        assert!(angle <= tolerance, "{}: {angle} rad", planner.name());
        assert!(plan.goal_joint_error.is_none());
    }
}

#[test]
fn the_panda_reaches_a_pose_goal() {
    let urdf = repo("robots/panda_collision.urdf");
    let start = vec![0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.785];
    // A goal pose of a configuration the Panda can be in: its tip pose.
    let goal_q = [0.5, 0.2, 0.1, -1.8, 0.0, 2.1, 0.6];
    let model_spec = rmplan::urdf::ChainSpec { tip: Some("panda_hand_tcp".into()), ..Default::default() };
    let model = rmplan::robot::RobotModel::from_urdf_file(&urdf, &model_spec).unwrap();
    let (rotation, position) = tip_pose_batch(&model, &goal_q).unwrap()[0];
    for planner in [Planner::RrtStar, Planner::RrtStarRm, Planner::ClikRm] {
        let mut spec = PlanSpec::new(Path::new(&urdf), Start::Configuration(start.clone()), position, Vector3::y());
        spec.tip = Some("panda_hand_tcp".into());
        spec.goal_kind = GoalKind::Pose { orientation: Some(rotation), tolerance: 0.01 };
        spec.options.planner = Some(planner);
        spec.options.scene = Some(repo("robots/panda_scene.json").into());
        if planner.runs_rrt() {
            spec.options.iterations = Some(600);
            spec.options.time = Some(30.0);
        }
        let plan = plan(&spec).unwrap_or_else(|e| panic!("Panda {}: {e}", planner.name()));
        assert!(plan.goal_error_m <= 0.001, "{}: {}", planner.name(), plan.goal_error_m);
        assert!(plan.goal_orientation_error_rad.unwrap() <= 0.01, "{}", planner.name());
    }
}

#[test]
fn bad_goals_are_one_line_errors() {
    let (ur5, scene) = (repo("robots/ur5.urdf"), repo("robots/ur5_paper_scene.json"));
    let out = std::env::temp_dir().join(format!("rmplan-goals-{}.json", std::process::id()));
    let out = out.to_str().unwrap();
    let start = format!("--start={PAPER_START}");
    let base = ["plan", "--robot", &ur5, "--scene", &scene, &start, "--direction", "1,0,0", "--out", out];
    fn with<'a>(base: &[&'a str], extra: &[&'a str]) -> Vec<&'a str> {
        base.iter().chain(extra).copied().collect()
    }
    assert_error(&with(&base, &["--goal-q=0.1,0.2"]), "goal configuration");
    assert_error(&with(&base, &["--goal-q=0,-1,4,0,0,0"]), "goal configuration is outside the joint limits");
    assert_error(&with(&base, &["--goal-q=0,0.6,0,0,0,0"]), "goal configuration collides with");
    assert_error(
        &with(&base, &["--goal-position", "0.55,0,0.234", "--goal-orientation", "1,2"]),
        "goal orientation '1,2'",
    );
    assert_error(&with(&base, &["--goal-position", "0.55,0,0.234", "--goal-orientation", "0,0,0,0"]), "has no length");
    let tolerance = ["--goal-position", "0.55,0,0.234", "--goal-orientation", "start", "--orientation-tolerance", "0"];
    assert_error(&with(&base, &tolerance), "orientation tolerance must be in (0, pi]");
    assert_error(&with(&base, &["--goal-q=0,-1,1,0,0,0", "--goal-position", "0.5,0,0.2"]), "cannot be used with");
    assert!(!Path::new(out).exists());
}

#[test]
fn moveit_requests_give_the_start_and_the_goal() {
    let (ur5, scene) = (repo("robots/ur5.urdf"), repo("robots/ur5_paper_scene.json"));
    let dir = std::env::temp_dir().join(format!("rmplan-requests-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let plan_of = |request: &str, extra: &[&str]| -> serde_json::Value {
        let out = dir.join("plan.json");
        let request = repo(&format!("tests/fixtures/moveit/{request}"));
        let mut args = vec!["plan", "--robot", &ur5, "--scene", &scene, "--direction", "1,0,0", "--request", &request];
        let out_text = out.display().to_string();
        args.extend(["--out", &out_text, "--iterations", "300", "--time", "30"]);
        args.extend(extra);
        let o = common::rmplan(&args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap()
    };
    // Start and joint goal from the request.
    let joint = plan_of("ur5_paper_joint_goal.request.yaml", &[]);
    let positions = joint["positions"].as_array().unwrap();
    let number = |v: &serde_json::Value| v.as_f64().unwrap();
    let first: Vec<f64> = positions[0].as_array().unwrap().iter().map(number).collect();
    let last: Vec<f64> = positions.last().unwrap().as_array().unwrap().iter().map(number).collect();
    assert!(first.iter().zip(START).all(|(a, b)| (a - b).abs() < 1e-12));
    assert!(last.iter().zip(PAPER_GOAL_Q).all(|(a, b)| (a - b).abs() <= 1e-6));
    // A pose request (position region 1 cm, orientation half a turn about y, 0.02 rad) with --start.
    let start = format!("--start={PAPER_START}");
    let pose = plan_of("pose_goal.request.yaml", &[&start]);
    assert!(number(&pose["goal_error_m"]) <= 0.01);
    assert!(number(&pose["goal_orientation_error_rad"]) <= 0.02);
    // The request's joints must be the chain's.
    let request = repo("tests/fixtures/moveit/joint_goal.request.yaml");
    let out = dir.join("x.json").display().to_string();
    let args = ["plan", "--robot", &ur5, "--direction", "1,0,0", "--request", &request, "--out", &out];
    assert_error(&args, "has no value for joint 'elbow_joint'");
    let args =
        ["plan", "--robot", &ur5, "--direction", "1,0,0", "--request", &request, "--goal-q=0,0,0,0,0,0", "--out", &out];
    assert_error(&args, "cannot be used with");
}
