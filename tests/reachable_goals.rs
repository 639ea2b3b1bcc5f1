//! A reachable goal is never reported unreachable (issue 18): goal and start positions made from random valid
//! configurations (within the joint limits, collision-free in the paper scene) are planned with an iteration
//! budget; a plan may still run out of iterations, but no error may claim the position unreachable or without a
//! collision-free IK solution.

use std::path::Path;

use nalgebra::Vector3;
use rmplan::batch::tip_pose_batch;
use rmplan::planning::{plan_in, Context, PlanSpec, Planner, Start};

fn repo(path: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(path).display().to_string()
}

/// Deterministic valid configurations of the UR5 in the paper scene, with the tip above the table top.
fn valid_configurations(ctx: &Context, count: usize) -> Vec<Vec<f64>> {
    let model = &*ctx.model;
    let mut state = 0x51f1_5eed_u64;
    let mut uniform = move || {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut found = Vec::new();
    while found.len() < count {
        let q: Vec<f64> = model
            .joints()
            .iter()
            .map(|j| {
                let (lo, hi) = (j.lower.max(-std::f64::consts::PI), j.upper.min(std::f64::consts::PI));
                lo + (hi - lo) * uniform()
            })
            .collect();
        if ctx.is_valid(&q) && tip(ctx, &q).z > 0.05 {
            found.push(q);
        }
    }
    found
}

/// The tip link's position (the UR5's tip point).
fn tip(ctx: &Context, q: &[f64]) -> Vector3<f64> {
    tip_pose_batch(&ctx.model, q).unwrap()[0].1
}

#[test]
fn goals_and_starts_from_valid_configurations_are_never_called_unreachable() {
    let start = vec![1.383, -0.933, -1.989, -1.790, 1.571, -0.188];
    let mut spec = PlanSpec::new(repo("robots/ur5.urdf"), Start::Configuration(start), Vector3::zeros(), Vector3::x());
    spec.options.scene = Some(repo("robots/ur5_paper_scene.json").into());
    spec.options.planner = Some(Planner::RrtStarRm);
    spec.options.iterations = Some(60);
    spec.options.time = Some(30.0);
    let ctx = Context::load(&spec.context_spec().unwrap()).unwrap();
    let configurations = valid_configurations(&ctx, 24);
    let mut planned = 0;
    for (i, q) in configurations.iter().enumerate() {
        let mut goal = spec.clone();
        goal.goal_position = tip(&ctx, q);
        // Every other one also starts from the tip position of the previous configuration.
        if i % 2 == 1 {
            goal.start = Start::TipPosition(tip(&ctx, &configurations[i - 1]));
        }
        match plan_in(&ctx, &goal) {
            Ok(_) => planned += 1,
            Err(e) => {
                let message = e.to_string();
                eprintln!("configuration {i}: {message}");
                assert!(
                    !message.contains("unreachable") && !message.contains("IK solution"),
                    "configuration {i} {q:?}: {message}"
                );
            }
        }
    }
    assert!(planned >= configurations.len() / 2, "only {planned} of {} planned", configurations.len());
}
