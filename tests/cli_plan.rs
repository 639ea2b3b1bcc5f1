//! End-to-end tests of `rmplan plan`: the paper task through OMPL, the output format, repeatability, and the
//! one-line errors. Runs use an iteration budget so they are quick and repeatable on any machine.

mod common;

use std::path::PathBuf;

use common::{assert_error, repo, rmplan, PAPER_START};
use serde_json::Value;

fn out_file(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("rmplan-plan-{}-{name}", std::process::id()))
}

fn plan_args<'a>(ur5: &'a str, scene: &'a str, out: &'a str, planner: &'a str, seed: &'a str) -> Vec<&'a str> {
    common::paper_plan(ur5, scene, out, "400", &["--planner", planner, "--seed", seed])
}

fn run_plan(args: &[&str], out: &PathBuf) -> Value {
    let o = rmplan(args);
    assert!(o.status.success(), "rmplan plan failed: {}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_str(&std::fs::read_to_string(out).unwrap()).unwrap()
}

fn numbers(v: &Value) -> Vec<f64> {
    v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
}

#[test]
fn paper_task_output_is_complete_and_repeatable() {
    let (ur5, scene) = (repo("robots/ur5.urdf"), repo("robots/ur5_paper_scene.json"));
    let out = out_file("paper.json");
    let png = out_file("paper.png");
    let o = out.to_str().unwrap();
    let mut args = plan_args(&ur5, &scene, o, "rrtstar-rm", "3");
    args.extend(["--plot", png.to_str().unwrap()]);
    let v = run_plan(&args, &out);
    assert_eq!(v["planner"], "rrtstar-rm");
    assert_eq!(v["joint_names"].as_array().unwrap().len(), 6);
    let positions = v["positions"].as_array().unwrap();
    assert_eq!(positions.len(), 48);
    let times = numbers(&v["times"]);
    assert_eq!(times[0], 0.0);
    assert!(times.windows(2).all(|w| w[1] > w[0]));
    let rm = numbers(&v["rm"]);
    assert_eq!(rm.len(), 48);
    assert!((rm.iter().sum::<f64>() - v["cumulative_rm"].as_f64().unwrap()).abs() < 1e-9);
    assert!(v["goal_error_m"].as_f64().unwrap() <= 0.005);
    assert!(v["planning_time_s"].as_f64().unwrap() > 0.0);
    // The trajectory starts exactly at the start configuration.
    let first = numbers(&positions[0]);
    let start: Vec<f64> = PAPER_START.split(',').map(|x| x.parse().unwrap()).collect();
    assert_eq!(first, start);
    assert!(std::fs::metadata(&png).unwrap().len() > 10_000, "plot written");

    // Same seed, same iterations: the same trajectory.
    let again = run_plan(&args, &out);
    assert_eq!(again["positions"], v["positions"]);
    assert_eq!(again["rm"], v["rm"]);
}

#[test]
fn rrtstar_rm_lowers_rm_against_the_baseline() {
    let (ur5, scene) = (repo("robots/ur5.urdf"), repo("robots/ur5_paper_scene.json"));
    let mut totals = [0.0; 2];
    for (i, planner) in ["rrtstar", "rrtstar-rm"].iter().enumerate() {
        for seed in ["1", "2", "3"] {
            let out = out_file(&format!("cmp-{planner}-{seed}.json"));
            let mut args = plan_args(&ur5, &scene, out.to_str().unwrap(), planner, seed);
            // The nullspace descent acts in one CLIK solve of three: give the tree time to use it.
            let iterations = args.iter().position(|a| *a == "--iterations").unwrap();
            args[iterations + 1] = "1000";
            let v = run_plan(&args, &out);
            assert_eq!(v["beta"].as_f64().unwrap(), if i == 0 { 1.0 } else { 0.2 });
            totals[i] += v["cumulative_rm"].as_f64().unwrap();
        }
    }
    assert!(totals[1] < 0.8 * totals[0], "rrtstar-rm {} vs rrtstar {}", totals[1], totals[0]);
}

#[test]
fn a_seed_path_is_refined_instead_of_searched_for() {
    let (ur5, scene) = (repo("robots/ur5.urdf"), repo("robots/ur5_paper_scene.json"));
    let first = out_file("seed-source.json");
    run_plan(&plan_args(&ur5, &scene, first.to_str().unwrap(), "rrtstar-rm", "5"), &first);
    // One RRT* iteration cannot reach the goal from scratch (see plan_errors_are_one_line), but with the previous
    // trajectory in the tree (here twice: several seed paths are accepted) it starts from a solution.
    let out = out_file("seeded.json");
    let mut args = plan_args(&ur5, &scene, out.to_str().unwrap(), "rrtstar-rm", "5");
    args.push("--no-line-seed");
    let iterations = args.iter().position(|a| *a == "--iterations").unwrap();
    args[iterations + 1] = "1";
    let seed = first.to_str().unwrap();
    args.extend(["--seed-path", seed, "--seed-path", seed]);
    let v = run_plan(&args, &out);
    assert!(v["goal_error_m"].as_f64().unwrap() <= 0.005);
    assert_eq!(v["iterations"], 1);
}

#[test]
fn rrtstar_rm_offers_rrtstars_own_search_as_a_route() {
    let (ur5, scene) = (repo("robots/ur5.urdf"), repo("robots/ur5_paper_scene.json"));
    let out = out_file("length-route.json");
    let o = out.to_str().unwrap();
    let names = |v: &Value| -> Vec<String> {
        // A plan of one route lists none.
        let routes = v["routes"].as_array().cloned().unwrap_or_default();
        routes.iter().map(|r| r["name"].as_str().unwrap().to_string()).collect()
    };
    // A third of the 400 iterations go to one run of rrtstar's search; the iterations reported are all 400.
    let v = run_plan(&plan_args(&ur5, &scene, o, "rrtstar-rm", "2"), &out);
    assert!(names(&v).contains(&"rrt-length".to_string()), "{:?}", names(&v));
    assert_eq!(v["iterations"], 400);
    let scores: Vec<f64> = v["routes"].as_array().unwrap().iter().filter_map(|r| r["score"].as_f64()).collect();
    assert_eq!(v["cumulative_rm"].as_f64().unwrap(), scores.iter().copied().fold(f64::INFINITY, f64::min));
    // rrtstar's own search ranks routes by length: it is not a route of rrtstar, nor of rrtstar-rm maximising
    // (rrtstar's search is the low-RM side's baseline, not the high side's), nor of a budget too small to split.
    for (planner, iterations, extra) in
        [("rrtstar", "400", &[][..]), ("rrtstar-rm", "400", &["--maximize"]), ("rrtstar-rm", "2", &[])]
    {
        let args = [&["--planner", planner, "--seed", "2"][..], extra].concat();
        let v = run_plan(&common::paper_plan(&ur5, &scene, o, iterations, &args), &out);
        assert!(!names(&v).contains(&"rrt-length".to_string()), "{extra:?}: {:?}", names(&v));
    }
}

#[test]
fn rrtstar_rm_starts_its_tree_from_the_clik_rm_path() {
    let (ur5, scene) = (repo("robots/ur5.urdf"), repo("robots/ur5_paper_scene.json"));
    let cube_task = |from: &'static str, to: &'static str, extra: &[&'static str], out: &PathBuf| -> Value {
        let o = out.to_str().unwrap();
        let mut args = vec![
            "plan",
            "--robot",
            &ur5,
            "--from",
            from,
            "--to",
            to,
            "--direction",
            "1,0,0",
            "--scene",
            &scene,
            "--out",
            o,
        ];
        args.extend_from_slice(extra);
        run_plan(&args, out)
    };
    // One iteration of RRT* cannot reach the goal from scratch: the seeded tree starts from a solution, so no
    // RRT-Connect search for a first one ran.
    let out = out_file("line-seed.json");
    let v = cube_task("C10", "C14", &["--iterations", "1", "--time", "30"], &out);
    assert_eq!(v["line_seed"]["used"], true, "{}", v["line_seed"]);
    assert!(v["connect_runs"].is_null(), "{}", v["connect_runs"]);
    let seed_cost = v["line_seed"]["path_cost"].as_f64().unwrap();
    assert!(v["path_cost"].as_f64().unwrap() <= seed_cost + 1e-9, "RRT* returned a path above its seed's cost");
    assert!(v["goal_error_m"].as_f64().unwrap() <= 0.005);
    // Both routes post-processed; the plan is the one with the lower cumulative RM.
    let chosen_of = |v: &Value| {
        let (rrt, line) = (v["line_seed"]["rrt_cumulative_rm"].as_f64(), v["line_seed"]["line_cumulative_rm"].as_f64());
        let best = rrt.unwrap_or(f64::INFINITY).min(line.unwrap());
        assert_eq!(v["cumulative_rm"].as_f64().unwrap(), best, "{}", v["line_seed"]);
        // `routes` lists every route with its score, the chosen one the best.
        let routes = v["routes"].as_array().unwrap();
        let chosen: Vec<&Value> = routes.iter().filter(|r| r["chosen"] == true).collect();
        assert_eq!(chosen.len(), 1, "{routes:?}");
        assert_eq!(chosen[0]["name"], v["line_seed"]["chosen"]);
        assert_eq!(chosen[0]["score"].as_f64().unwrap(), v["cumulative_rm"].as_f64().unwrap());
        assert!(routes.iter().filter_map(|r| r["score"].as_f64()).all(|s| s >= best), "{routes:?}");
        assert!(routes.iter().any(|r| r["name"] == "line"), "{routes:?}");
        v["line_seed"]["chosen"].as_str().unwrap().to_string()
    };
    chosen_of(&v);
    // After one iteration RRT*'s path is the seed itself.
    assert_eq!(v["line_seed"]["rrt_cumulative_rm"], v["line_seed"]["line_cumulative_rm"]);
    let longer = cube_task("C2", "C8", &["--iterations", "1500", "--time", "30", "--seed", "3"], &out);
    chosen_of(&longer);
    // The IK start is the one clik-rm picks, so the seed begins at the tree's root.
    let line = cube_task("C10", "C14", &["--planner", "clik-rm"], &out_file("line-seed-clik.json"));
    assert_eq!(v["positions"][0], line["positions"][0]);

    // Where the straight line is blocked (C6 → C13 in the paper scene), RRT* plans alone and says why.
    let v = cube_task("C6", "C13", &["--iterations", "1500", "--time", "30"], &out_file("line-seed-blocked.json"));
    assert_eq!(v["line_seed"]["used"], false);
    assert!(v["line_seed"]["skipped_because"].as_str().unwrap().contains("collides"), "{}", v["line_seed"]);
    assert!(v["line_seed"]["path_cost"].is_null());
    assert!(v["goal_error_m"].as_f64().unwrap() <= 0.005);

    // --no-line-seed: the source paper's RRT*-RM, and only rrtstar-rm takes it.
    let v = cube_task("C10", "C14", &["--iterations", "300", "--time", "30", "--no-line-seed"], &out);
    assert!(v.get("line_seed").is_none());
    for planner in ["rrtstar", "dm-rm", "clik-rm", "hybrid"] {
        let args = common::paper_task(&ur5, &scene, out.to_str().unwrap(), &["--planner", planner, "--no-line-seed"]);
        assert_error(&args, "--no-line-seed");
    }
    // Maximising, RRT* searches alone (the line's RM is far below what it finds).
    let v = cube_task("C10", "C14", &["--iterations", "300", "--time", "30", "--maximize"], &out);
    assert!(v.get("line_seed").is_none());
    let args = common::paper_task(&ur5, &scene, out.to_str().unwrap(), &["--maximize", "--no-line-seed"]);
    assert_error(&args, "only when minimising");
    assert_error(&["bench", "--no-line-seed"], "--no-line-seed");
    assert_error(&["bench", "--tasks", "set", "--compare", "objective", "--no-line-seed"], "--no-line-seed");
}

#[test]
fn maximize_raises_rm_and_cube_points_work() {
    let (ur5, scene) = (repo("robots/ur5.urdf"), repo("robots/ur5_paper_scene.json"));
    let base = |extra: &[&'static str], name: &str| {
        let out = out_file(name);
        let mut args = vec![
            "plan",
            "--robot",
            &ur5,
            "--from",
            "C10",
            "--to",
            "C14",
            "--direction",
            "1,0,0",
            "--scene",
            &scene,
            "--iterations",
            "300",
            "--time",
            "30",
            "--out",
        ];
        let o = out.to_str().unwrap().to_string();
        args.push(&o);
        args.extend(extra);
        run_plan(&args, &out)
    };
    let low = base(&[], "cube-min.json");
    let high = base(&["--maximize"], "cube-max.json");
    assert_eq!(high["maximize"], true);
    assert!(high["mean_rm"].as_f64().unwrap() > low["mean_rm"].as_f64().unwrap());
    let tip = numbers(&low["tip_positions"][47]);
    // C14 = centre (0.40, 0.10, 0.30) + (0.15, 0, 0)
    assert!(((tip[0] - 0.55).powi(2) + (tip[1] - 0.10).powi(2) + (tip[2] - 0.30).powi(2)).sqrt() <= 0.005);
}

#[test]
fn plans_are_timed_time_optimally_within_the_limits_the_user_sets() {
    let (ur5, scene) = (repo("robots/ur5.urdf"), repo("robots/ur5_paper_scene.json"));
    let out = out_file("timing.json");
    let o = out.to_str().unwrap();
    let timed = |extra: &[&str]| {
        // rrtstar: one route, so the path does not depend on the timing (the line seed is chosen by its RM).
        let mut args = common::paper_plan(&ur5, &scene, o, "400", &["--planner", "rrtstar", "--seed", "2"]);
        args.extend_from_slice(extra);
        run_plan(&args, &out)
    };
    let fast = timed(&[]);
    let timing = &fast["timing"];
    assert_eq!(timing["method"], "time-optimal");
    // Checked every millisecond on the continuous motion, and the waypoints' differences within the limits too.
    let duration = fast["duration_s"].as_f64().unwrap();
    assert!(timing["checked_samples"].as_u64().unwrap() as f64 >= duration / 1e-3);
    for key in ["max_velocity_ratio", "max_acceleration_ratio"] {
        assert!(timing[key].as_f64().unwrap() <= 1.0 + 1e-9, "{key}: {timing}");
        assert!(fast[key].as_f64().unwrap() <= 1.0 + 1e-9, "{key}");
    }
    assert!(timing["at_limit_share"].as_f64().unwrap() > 0.5, "{timing}");
    assert_eq!(timing["time_optimal_duration_s"].as_f64().unwrap(), duration);
    let path_average = fast["path_average_rm"].as_f64().unwrap();
    assert!(path_average > 0.0 && path_average <= fast["max_rm"].as_f64().unwrap());
    // The same path by the trapezoid: slower, and it says what the time-optimal timing would take.
    let slow = timed(&["--timing", "trapezoid"]);
    assert_eq!(slow["path_nodes"], fast["path_nodes"]);
    assert_eq!(slow["timing"]["method"], "trapezoid");
    assert!(slow["duration_s"].as_f64().unwrap() > duration);
    assert!((slow["timing"]["time_optimal_duration_s"].as_f64().unwrap() - duration).abs() < 1e-9);
    // Half the speed and a quarter of the acceleration: the same path takes longer, still within those limits.
    let scaled = timed(&["--velocity-scaling", "0.5", "--acceleration-scaling", "0.25", "--max-acceleration", "2"]);
    assert_eq!(scaled["path_nodes"], fast["path_nodes"]);
    assert!(scaled["duration_s"].as_f64().unwrap() > 1.5 * duration);
    assert!(scaled["timing"]["max_acceleration_ratio"].as_f64().unwrap() <= 1.0 + 1e-9);
}

#[test]
fn plan_errors_are_one_line() {
    let (ur5, scene) = (repo("robots/ur5.urdf"), repo("robots/ur5_paper_scene.json"));
    let out = out_file("err.json");
    let o = out.to_str().unwrap();
    let with = |start: &str, goal: &str, extra: &[&str]| {
        let mut a = vec![
            "plan".to_string(),
            "--robot".into(),
            ur5.clone(),
            "--start".into(),
            start.into(),
            "--goal-position".into(),
            goal.into(),
            "--direction".into(),
            "1,0,0".into(),
            "--scene".into(),
            scene.clone(),
            "--out".into(),
            o.into(),
        ];
        a.extend(extra.iter().map(|s| s.to_string()));
        a
    };
    let check = |a: Vec<String>, needle: &str| assert_error(&a.iter().map(String::as_str).collect::<Vec<_>>(), needle);
    check(with(PAPER_START, "3.0,0,0.2", &[]), "unreachable");
    check(with("0,0.6,0,0,0,0", "0.55,0,0.234", &[]), "collides with 'table'");
    check(with("0,-1,4.0,0,0,0", "0.55,0,0.234", &[]), "outside the joint limits");
    check(with("0,-1.5,2.9,0,0,0", "0.55,0,0.234", &["--self-collision"]), "collides with itself (the bodies of");
    // Values with a leading minus parse after a space as well as after '='.
    check(with("-10,0,0,0,0,0", "-0.3,0.2,0.3", &[]), "outside the joint limits");
    check(with("0,-1,0", "0.55,0,0.234", &[]), "expected 6 joint values");
    check(with(PAPER_START, "0.55,0,0.234", &["--planner", "prm"]), "unknown planner 'prm'");
    check(with(PAPER_START, "0.55,0,0.234", &["--beta", "1.5"]), "beta must be in [0, 1], got 1.5");
    check(with(PAPER_START, "0.55,0,0.234", &["--time", "-1"]), "planning time must be a positive number");
    check(with(PAPER_START, "nan,0,0", &[]), "goal position must be finite");
    check(with(PAPER_START, "0.55,0,0.234", &["--timing", "fast"]), "unknown timing 'fast'");
    check(with(PAPER_START, "0.55,0,0.234", &["--max-acceleration", "1,2"]), "one value or one per joint (6), got 2");
    check(with(PAPER_START, "0.55,0,0.234", &["--max-acceleration", "0"]), "--max-acceleration must be positive");
    check(with(PAPER_START, "0.55,0,0.234", &["--velocity-scaling", "2"]), "--velocity-scaling must be in (0, 1]");
    check(with(PAPER_START, "0.55,0,0.234", &["--acceleration-scaling", "-1"]), "--acceleration-scaling must be in");
    let mut missing_scene = with(PAPER_START, "0.55,0,0.234", &[]);
    missing_scene[10] = "/nonexistent.json".into();
    check(missing_scene, "/nonexistent.json");
    assert_error(
        &["plan", "--robot", &ur5, "--from", "C99", "--to", "C14", "--direction", "1,0,0", "--out", o],
        "neither an ISO cube point",
    );
}
