//! Planning in the cluttered cells (issue 18 item 5): problems that RRT*'s single tree does not solve in ten
//! times its budget (a UR5 pose goal under a table, the UR5's narrow passage, a Panda shelf) are solved through
//! the RRT-Connect first solution, to the pose within its tolerances, collision-free on the continuous motion
//! and within the joint limits. Iteration budgets, so the runs repeat exactly.

mod common;

use std::path::Path;

use common::repo;
use nalgebra::Vector3;
use rmplan::planning::cells::{cell_tasks, CellTask};
use rmplan::planning::context::{Context, ContextSpec};
use rmplan::planning::{plan, GoalKind, PlanSpec, Planner, Start};

fn task(name: &str) -> CellTask {
    let tasks = cell_tasks(Path::new(env!("CARGO_MANIFEST_DIR"))).unwrap();
    tasks.into_iter().find(|t| t.name == name).unwrap_or_else(|| panic!("no cell task '{name}'"))
}

fn spec(task: &CellTask, planner: Planner) -> PlanSpec {
    let orientation = rmplan::spatial::rotation_from_quaternion(task.goal_orientation).unwrap();
    let mut spec = PlanSpec::new(
        Path::new(&repo(&task.urdf)),
        Start::Configuration(task.start.clone()),
        Vector3::from(task.goal_position),
        Vector3::from(task.direction),
    );
    spec.goal_kind = GoalKind::Pose { orientation: Some(orientation), tolerance: 0.01 };
    spec.tip = task.tip.clone();
    spec.options.scene = Some(repo(&task.scene).into());
    spec.options.collision = task.collision.as_deref().map(|c| repo(c).into());
    spec.options.planner = Some(planner);
    spec.options.iterations = Some(1200);
    spec.options.time = Some(120.0);
    spec.options.goal_tolerance = Some(0.001);
    spec
}

fn context(task: &CellTask) -> Context {
    let spec = ContextSpec {
        urdf: repo(&task.urdf).into(),
        tip: task.tip.clone(),
        collision: task.collision.as_deref().map(|c| repo(c).into()),
        scene: Some(repo(&task.scene).into()),
        ..ContextSpec::default()
    };
    Context::load(&spec).unwrap()
}

#[test]
fn cell_problems_beyond_one_tree_are_solved_through_the_bidirectional_first_solution() {
    for (name, planner) in [
        ("UR5 under_table 01", Planner::RrtStar),
        ("UR5 passage 01", Planner::RrtStarRm),
        ("Panda shelf 02", Planner::RrtStarRm),
    ] {
        let task = task(name);
        let plan = plan(&spec(&task, planner)).unwrap_or_else(|e| panic!("{name}, {}: {e}", planner.name()));
        assert!(plan.connect_runs >= 1, "{name}: RRT* alone solved it, the test no longer tests the fallback");
        assert!(plan.goal_error_m <= 0.001, "{name}: {} m", plan.goal_error_m);
        assert!(plan.goal_orientation_error_rad.unwrap() <= 0.01, "{name}");
        assert!(plan.max_velocity_ratio <= 1.0 + 1e-9 && plan.max_acceleration_ratio <= 1.0 + 1e-9, "{name}");
        // Collision-free on the continuous motion: at 1 kHz no joint moves 5 mrad between samples.
        let ctx = context(&task);
        let samples =
            plan.motion.as_ref().expect("a time-optimal plan keeps its motion").sample_at_rate(1000.0).unwrap();
        let mut previous: Option<&Vec<f64>> = None;
        for q in &samples.positions {
            if let Some(p) = previous {
                let step = p.iter().zip(q).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
                assert!(step <= 0.005, "{name}: {step} rad between samples");
            }
            assert!(ctx.world.is_valid(q), "{name}: {q:?} collides");
            assert!(ctx.model.within_limits(q), "{name}: {q:?} leaves the joint limits");
            previous = Some(q);
        }
    }
}
