//! End-to-end tests of `--refine` and `--planner hybrid` (issue 8): on the paper task and on another cube pair,
//! minimising and maximising.

mod common;

use common::{assert_error, paper_plan, paper_task, repo, rmplan};
use serde_json::Value;

fn temp_dir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("rmplan-cli-hybrid-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn plan(args: &[&str]) -> Value {
    let o = rmplan(args);
    assert!(o.status.success(), "rmplan {args:?}: {}", String::from_utf8_lossy(&o.stderr));
    let out = args[args.iter().position(|a| *a == "--out").unwrap() + 1];
    serde_json::from_str(&std::fs::read_to_string(out).unwrap()).unwrap()
}

fn f(v: &Value, key: &str) -> f64 {
    v[key].as_f64().unwrap_or_else(|| panic!("{key} missing in {v}"))
}

/// Within the goal tolerance and the speed and acceleration limits, and consistent with its RM profile.
fn check_plan(plan: &Value, tolerance: f64) {
    assert!(f(plan, "goal_error_m") <= tolerance, "goal error {}", plan["goal_error_m"]);
    assert!(f(plan, "max_velocity_ratio") <= 1.0 + 1e-9, "speed {}", plan["max_velocity_ratio"]);
    assert!(f(plan, "max_acceleration_ratio") <= 1.0 + 1e-9, "acceleration {}", plan["max_acceleration_ratio"]);
    let rm: f64 = plan["rm"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).sum();
    assert!((rm - f(plan, "cumulative_rm")).abs() < 1e-9);
}

#[test]
fn refine_lowers_rm_at_the_timing_the_plan_runs_and_keeps_the_limits() {
    let dir = temp_dir("refine");
    let (ur5, scene) = (repo("robots/ur5.urdf"), repo("robots/ur5_paper_scene.json"));
    for planner in ["rrtstar-rm", "clik-rm"] {
        for timing in ["time-optimal", "trapezoid"] {
            let (plain_out, refined_out) = (dir.join("plain.json"), dir.join("refined.json"));
            let (plain_out, refined_out) = (plain_out.to_str().unwrap(), refined_out.to_str().unwrap());
            let mut budget: Vec<&str> = vec!["--planner", planner, "--timing", timing];
            if planner != "clik-rm" {
                budget.extend_from_slice(&["--iterations", "600", "--time", "30"]);
            }
            let plain = plan(&paper_task(&ur5, &scene, plain_out, &budget));
            let mut with_refine = budget.clone();
            with_refine.push("--refine");
            let refined = plan(&paper_task(&ur5, &scene, refined_out, &with_refine));
            let report = &refined["refinement"];
            assert!(plain["refinement"].is_null());
            // The same plan before refinement (deterministic), then lower RM.
            assert_eq!(f(report, "cumulative_rm_before"), f(&plain, "cumulative_rm"), "{planner}");
            assert_eq!(f(report, "summed_squared_jerk_before"), f(&plain, "summed_squared_jerk"));
            assert_eq!(f(report, "cumulative_rm_after"), f(&refined, "cumulative_rm"));
            assert!(f(&refined, "cumulative_rm") < f(&plain, "cumulative_rm"), "{planner} {timing}: {report}");
            assert_eq!(refined["positions"][0], plain["positions"][0]);
            check_plan(&refined, 0.005);
            if timing == "trapezoid" {
                // At a fixed timing the waypoints move at their times, and jerk falls with RM.
                assert_eq!(refined["times"], plain["times"]);
                assert!(f(&refined, "summed_squared_jerk") < f(&plain, "summed_squared_jerk"), "{planner}: {report}");
            } else {
                // Re-timed time-optimally inside the loop: the RM reported is the RM at the timing the plan runs,
                // checked on the continuous motion, and not bought with much cycle time.
                let timing = &refined["timing"];
                assert_eq!(timing["method"], "time-optimal");
                assert!(
                    f(timing, "max_velocity_ratio") <= 1.0 + 1e-9 && f(timing, "max_acceleration_ratio") <= 1.0 + 1e-9
                );
                assert_eq!(f(timing, "duration_s"), f(&refined, "duration_s"));
                assert!(f(&refined, "duration_s") <= 1.25 * f(&plain, "duration_s") + 1e-9);
            }
        }
    }
    // Maximising raises it.
    let out = dir.join("max.json");
    let out = out.to_str().unwrap();
    let refined = plan(&paper_plan(&ur5, &scene, out, "600", &["--maximize", "--refine"]));
    let report = &refined["refinement"];
    assert!(f(report, "cumulative_rm_after") > f(report, "cumulative_rm_before"), "{report}");
    check_plan(&refined, 0.005);
}

#[test]
fn hybrid_is_never_worse_than_its_best_seed() {
    let dir = temp_dir("hybrid");
    let (ur5, scene) = (repo("robots/ur5.urdf"), repo("robots/ur5_paper_scene.json"));
    // The paper task, and C2 -> C8 with RM along z, minimising and maximising.
    let other: Vec<&str> =
        vec!["plan", "--robot", &ur5, "--from", "C2", "--to", "C8", "--direction", "0,0,1", "--scene", &scene];
    let tasks: Vec<(Vec<&str>, &str)> = vec![
        (paper_task(&ur5, &scene, "OUT", &[]), "min"),
        (other.clone(), "min"),
        (paper_task(&ur5, &scene, "OUT", &["--maximize"]), "max"),
    ];
    for (i, (task, sense)) in tasks.into_iter().enumerate() {
        let hybrid_out = dir.join(format!("hybrid-{i}.json")).display().to_string();
        let seed_out = dir.join(format!("dmrm-{i}.json")).display().to_string();
        let with = |out: &str, extra: &[&str]| -> Vec<String> {
            let mut args: Vec<String> = task.iter().map(|a| a.to_string()).collect();
            if let Some(k) = args.iter().position(|a| a == "--out") {
                args.drain(k..k + 2);
            }
            args.extend(["--out", out, "--seed", "5"].iter().map(|a| a.to_string()));
            args.extend(extra.iter().map(|a| a.to_string()));
            args
        };
        let hybrid_args = with(&hybrid_out, &["--planner", "hybrid", "--iterations", "400", "--time", "30"]);
        let hybrid = plan(&hybrid_args.iter().map(String::as_str).collect::<Vec<_>>());
        // dm-rm with the same seed draws the same batch; refined, it is the hybrid's best seed on its own.
        let seed_args = with(&seed_out, &["--planner", "dm-rm", "--refine"]);
        let seed = plan(&seed_args.iter().map(String::as_str).collect::<Vec<_>>());
        let report = &hybrid["hybrid"];
        assert_eq!(hybrid["planner"], "hybrid");
        assert_eq!(f(report, "best_seed_cumulative_rm"), f(&seed, "cumulative_rm"), "task {i}: {report}");
        let (h, s) = (f(&hybrid, "cumulative_rm"), f(&seed, "cumulative_rm"));
        if sense == "min" {
            assert!(h <= s, "task {i}: hybrid {h} above its best seed {s}");
        } else {
            assert!(h >= s, "task {i}: hybrid {h} below its best seed {s}");
        }
        // RRT*'s path is never costlier than the cheapest seed in its tree.
        let seed_costs: Vec<f64> =
            report["seed_path_costs"].as_array().unwrap().iter().filter_map(Value::as_f64).collect();
        assert!(!seed_costs.is_empty(), "no seed reached the goal in the tree: {report}");
        let cheapest = seed_costs.iter().cloned().fold(f64::INFINITY, f64::min);
        assert!(f(report, "rrt_path_cost") <= cheapest + 1e-12, "task {i}: {report}");
        assert_eq!(report["seed_cumulative_rm"].as_array().unwrap().len(), 3);
        assert!(hybrid["refinement"].is_object());
        check_plan(&hybrid, 0.005);
    }
}

#[test]
fn hybrid_settings_are_checked() {
    let dir = temp_dir("settings");
    let (ur5, scene) = (repo("robots/ur5.urdf"), repo("robots/ur5_paper_scene.json"));
    let out = dir.join("x.json").display().to_string();
    assert_error(&paper_task(&ur5, &scene, &out, &["--planner", "hybrid", "--refine"]), "always refines");
    assert_error(&paper_task(&ur5, &scene, &out, &["--planner", "hybrid", "--hybrid-seeds", "0"]), "seeds");
    assert_error(&paper_task(&ur5, &scene, &out, &["--planner", "rrtstar-rm", "--hybrid-seeds", "2"]), "hybrid");
    assert_error(&paper_task(&ur5, &scene, &out, &["--planner", "hybrid", "--waypoints", "20"]), "horizon");
    assert!(!std::path::Path::new(&out).exists());
}

#[test]
fn refining_a_plan_afterwards_equals_planning_with_refine() {
    use rmplan::planning::{plan, plan_in, refine_plan, Context, PlanSpec, Planner, Start};
    let mut spec = PlanSpec::new(
        repo("robots/ur5.urdf"),
        Start::Configuration(vec![1.383, -0.933, -1.989, -1.790, 1.571, -0.188]),
        nalgebra::Vector3::new(0.55, 0.0, 0.234),
        nalgebra::Vector3::x(),
    );
    spec.options.scene = Some(repo("robots/ur5_paper_scene.json").into());
    spec.options.planner = Some(Planner::DmRm);
    let ctx = Context::load(&spec.context_spec().unwrap()).unwrap();
    let plain = plan_in(&ctx, &spec).unwrap();
    let afterwards = refine_plan(&ctx, &spec, &plain).unwrap();
    spec.options.refine = true;
    let direct = plan(&spec).unwrap();
    assert_eq!(afterwards.positions, direct.positions);
    assert_eq!(afterwards.cumulative_rm, direct.cumulative_rm);
    assert_eq!(afterwards.refinement.as_ref().unwrap().iterations, direct.refinement.as_ref().unwrap().iterations);
    assert!(refine_plan(&ctx, &spec, &direct).is_err(), "a refined plan is not refined twice");
}

#[test]
fn bench_paper_writes_the_extended_table_and_figures() {
    let dir = temp_dir("bench-paper");
    let out = dir.join("paper");
    let o = rmplan(&[
        "bench",
        "paper",
        "--runs",
        "1",
        "--robot",
        &repo("robots/ur5.urdf"),
        "--scene",
        &repo("robots/ur5_paper_scene.json"),
        "--out",
        out.to_str().unwrap(),
        "--view",
        dir.join("paper.html").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // The three planners side by side in one view (issue 22: < 3 MB, nothing fetched at view time).
    let html = std::fs::read_to_string(dir.join("paper.html")).unwrap();
    assert!(html.len() < 3_000_000, "{} bytes", html.len());
    for planner in ["rrtstar-rm", "dm-rm", "hybrid"] {
        assert!(html.contains(&format!("\"{planner}\"")), "{planner} missing from the view");
    }
    assert!(!html.contains("src=\"http"), "a script fetched at view time");
    let table = std::fs::read_to_string(out.join("table.md")).unwrap();
    for method in ["rrtstar", "rrtstar + refine", "rrtstar-rm", "dm", "dm-rm + refine", "clik-rm", "hybrid"] {
        assert!(table.contains(&format!("| {method} |")), "{method} missing:\n{table}");
    }
    for task in ["paper task (C10 → C14)", "C11 → C12", "C2 → C8", "paper task (maximise)"] {
        assert!(table.contains(task), "{task} missing");
    }
    let csv = std::fs::read_to_string(out.join("table.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    let columns = lines[0].split(',').count();
    // 3 tasks × 11 methods + 7 maximising rows, each with every column and no failed run.
    assert_eq!(lines.len(), 1 + 3 * 11 + 7, "{csv}");
    for line in &lines[1..] {
        let fields: Vec<&str> = line.split(',').collect();
        assert_eq!(fields.len(), columns, "{line}");
        assert_eq!(fields[3], "0", "a failed run: {line}");
        let limit: f64 = fields[columns - 1].parse().unwrap();
        assert!(limit <= 1.0 + 1e-9, "a limit exceeded: {line}");
    }
    for figure in ["fig_rrt.png", "fig_dm.png", "fig_hybrid.png"] {
        assert_eq!(&std::fs::read(out.join(figure)).unwrap()[1..4], b"PNG");
    }
    let summary: Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["rows"].as_array().unwrap().len(), 40);
    assert_error(&["bench", "paper", "--runs", "0", "--out", out.to_str().unwrap()], "--runs");
}

#[test]
fn hybrid_without_a_valid_sample_plans_as_rrtstar_rm_and_says_so() {
    // Issue 21 item 2: a ball on the paper task's way that every diffusion sample of the batch hits.
    let mut scene: Value =
        serde_json::from_str(&std::fs::read_to_string(repo("robots/ur5_paper_scene.json")).unwrap()).unwrap();
    let ball = serde_json::json!({"name": "ball", "shape": "sphere", "radius": 0.06, "position": [0.3, 0.12, 0.36]});
    scene["objects"].as_array_mut().unwrap().push(ball);
    let dir = std::env::temp_dir().join(format!("rmplan-hybrid-fallback-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scene_path = dir.join("ball.json");
    std::fs::write(&scene_path, scene.to_string()).unwrap();
    let (ur5, s) = (repo("robots/ur5.urdf"), scene_path.display().to_string());
    let out = dir.join("plan.json").display().to_string();
    let batch = ["--batch", "16", "--seed", "1"];
    // dm-rm alone has nothing to plan with here.
    let args = common::paper_task(&ur5, &s, &out, &[&["--planner", "dm-rm"][..], &batch].concat());
    common::assert_error(&args, "none of the 16 diffusion samples is valid");
    let args = common::paper_task(&ur5, &s, &out, &[&["--planner", "hybrid"][..], &batch].concat());
    let o = rmplan(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let plan: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    let hybrid = &plan["hybrid"];
    let fallback = hybrid["fallback"].as_str().expect("the report says why");
    assert!(fallback.contains("none of the 16") && fallback.contains("rrtstar-rm"), "{fallback}");
    assert!(hybrid["seed_cumulative_rm"].as_array().unwrap().is_empty());
    assert!(plan["iterations"].as_u64().unwrap() > 0, "RRT* ran");
    assert!(plan["line_seed"].is_object(), "the line seed was tried");
    assert_eq!(plan["planner"], "hybrid");
}
