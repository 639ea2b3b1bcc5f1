//! Adversarial command lines: every bad input is one line on stderr with exit code 2, no panic, no hang, no
//! half-written or replaced file; flags that cannot act are refused; continuous joints plan over their real range.

mod common;

use std::path::{Path, PathBuf};

use common::{assert_error, repo, rmplan};
use serde_json::Value;

#[test]
fn a_closed_output_pipe_ends_the_command_quietly() {
    use std::process::{Command, Stdio};
    // As `rmplan bench --help | head -1` when head has gone: the read end is closed before rmplan writes (it is
    // still starting up), so its first print meets a closed pipe.
    let mut child = Command::new(env!("CARGO_BIN_EXE_rmplan"))
        .args(["bench", "--help"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked") && stderr.is_empty(), "{stderr}");
}

#[test]
fn a_full_disk_behind_the_output_is_a_one_line_error() {
    let full = std::fs::OpenOptions::new().write(true).open("/dev/full").unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_rmplan"))
        .args(["bench", "--help"])
        .stdout(full)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert_eq!(stderr.trim(), "error: cannot write the output: No space left on device (os error 28)");
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("rmplan-hardening-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The paper task with a 300-iteration budget, writing to `out`; `extra` is appended.
fn paper_plan<'a>(ur5: &'a str, scene: &'a str, out: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    common::paper_plan(ur5, scene, out, "300", extra)
}

/// A plan between two ISO cube points with a small iteration budget.
fn cube_plan<'a>(urdf: &'a str, scene: &'a str, from: &'a str, to: &'a str, u: &'a str, out: &'a str) -> Vec<&'a str> {
    let args = ["plan", "--robot", urdf, "--from", from, "--to", to, "--direction", u, "--scene", scene];
    let mut args = args.to_vec();
    args.extend(["--iterations", "300", "--time", "30", "--out", out]);
    args
}

#[test]
fn failing_outputs_leave_existing_files_intact() {
    let (ur5, scene) = (repo("robots/ur5.urdf"), repo("robots/ur5_paper_scene.json"));
    let dir = scratch("outputs");
    let out = dir.join("plan.json");
    std::fs::write(&out, "old contents").unwrap();
    let o = out.to_str().unwrap();
    let subdir = dir.join("figure.png");
    std::fs::create_dir_all(&subdir).unwrap();
    let missing = dir.join("missing/figure.png");
    let txt = dir.join("figure.txt");
    for (plot, needle) in [
        (missing.to_str().unwrap(), "does not exist"),
        (subdir.to_str().unwrap(), "is a directory"),
        (txt.to_str().unwrap(), ".png"),
    ] {
        let o = assert_error(&paper_plan(&ur5, &scene, o, &["--plot", plot]), needle);
        assert!(o.stdout.is_empty(), "nothing planned before the check");
        assert_eq!(std::fs::read_to_string(&out).unwrap(), "old contents");
    }
    assert_error(&paper_plan(&ur5, &scene, dir.join("plan.txt").to_str().unwrap(), &[]), ".json");
    assert_error(&paper_plan(&ur5, &scene, dir.to_str().unwrap(), &[]), "");
    // A failing plan (here: an unreachable goal) replaces nothing either.
    let mut args = paper_plan(&ur5, &scene, o, &[]);
    args[6] = "3,0,0";
    assert_error(&args, "unreachable");
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "old contents");
    // Success replaces both, and no temporary file is left behind.
    let png = dir.join("ok.png");
    let ok = rmplan(&paper_plan(&ur5, &scene, o, &["--plot", png.to_str().unwrap()]));
    assert!(ok.status.success(), "{}", String::from_utf8_lossy(&ok.stderr));
    let v: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(v["positions"].as_array().unwrap().len(), 48);
    assert!(std::fs::metadata(&png).unwrap().len() > 1000);
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}

#[test]
fn sizes_and_budgets_are_bounded() {
    let (ur5, scene) = (repo("robots/ur5.urdf"), repo("robots/ur5_paper_scene.json"));
    let out = scratch("sizes").join("p.json");
    let o = out.to_str().unwrap();
    assert_error(&paper_plan(&ur5, &scene, o, &["--waypoints", "18446744073709551615"]), "waypoints");
    assert_error(&paper_plan(&ur5, &scene, o, &["--waypoints", "1000000000"]), "between 2 and 100000");
    assert_error(&paper_plan(&ur5, &scene, o, &["--waypoints", "1e9"]), "1e9");
    assert_error(&paper_plan(&ur5, &scene, o, &["--waypoints", "1"]), "between 2");
    assert_error(&["bench", "--seeds", "1000000000"], "--seeds");
    assert_error(&["bench", "--seeds", "0"], "--seeds");
    assert_error(&["bench", "--objective-iterations", "0"], "--objective-iterations");
    let o2 = assert_error(&["bench", "--time", "nan"], "planning time");
    assert!(o2.stdout.is_empty(), "bench printed before failing: {}", String::from_utf8_lossy(&o2.stdout));
    // A huge time limit is no limit (the iteration budget ends the run), not an immediate "no solution".
    let mut args = paper_plan(&ur5, &scene, o, &[]);
    args[14] = "1e12";
    let huge = rmplan(&args);
    assert!(huge.status.success(), "{}", String::from_utf8_lossy(&huge.stderr));
    let v: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(v["iterations"], 300);
    // Independent runs share the iteration budget exactly; their number is bounded.
    for runs in ["1", "3"] {
        let ok = rmplan(&paper_plan(&ur5, &scene, o, &["--runs", runs]));
        assert!(ok.status.success(), "{}", String::from_utf8_lossy(&ok.stderr));
        let v: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
        assert_eq!(v["iterations"], 300, "--runs {runs}");
    }
    // Limits in the wrong unit would time a motion of years and check it every millisecond: refused.
    for tiny in [["--velocity-scaling", "1e-9"], ["--max-acceleration", "1e-9"]] {
        assert_error(&paper_plan(&ur5, &scene, o, &tiny), "too small for this path");
    }
    assert_error(&paper_plan(&ur5, &scene, o, &["--runs", "0"]), "number of runs");
    assert_error(&paper_plan(&ur5, &scene, o, &["--runs", "1000"]), "number of runs");
    // "no solution" names the budget that ran out: the UR5's narrow passage, which neither RRT* nor the
    // RRT-Connect first-solution search solves in so small a budget (the paper task's RRT-Connect does in one
    // sample).
    let (passage, gripper) = (repo("robots/cells/ur5_passage.json"), repo("robots/ur5_gripper.collision.json"));
    let passage_plan = |iterations: &'static str, time: &'static str| -> Vec<&str> {
        let mut args = vec!["plan", "--robot", &ur5, "--scene", &passage, "--tip", "tool0", "--collision", &gripper];
        args.extend([
            "--start=2.278513,-1.725258,1.675869,0.119059,-0.621347,1.477860",
            "--goal-position=0.319858,0.430744,0.268349",
            "--goal-orientation=-0.626116,0.379052,0.376287,0.568072",
            "--direction=0,1,0",
        ]);
        args.extend(["--iterations", iterations, "--time", time, "--out", o]);
        args
    };
    assert_error(&passage_plan("1", "30"), "no solution within 1 iterations");
    assert_error(&passage_plan("100000000", "0.000001"), "no solution within 0.000001 s of planning");
}

#[test]
fn flags_that_cannot_act_are_refused_or_act() {
    let (ur5, scene) = (repo("robots/ur5.urdf"), repo("robots/ur5_paper_scene.json"));
    let dir = scratch("flags");
    let out = dir.join("p.json");
    let o = out.to_str().unwrap();
    assert_error(&paper_plan(&ur5, &scene, o, &["--planner", "rrtstar", "--maximize"]), "no effect");
    // With a beta below 1, RM is in rrtstar's cost and maximising is meaningful.
    let ok = rmplan(&paper_plan(&ur5, &scene, o, &["--planner", "rrtstar", "--maximize", "--beta", "0.5"]));
    assert!(ok.status.success(), "{}", String::from_utf8_lossy(&ok.stderr));

    // A setting of another planner is refused by name when it is given, whatever its value (these are defaults).
    let task = |extra: &[&'static str]| {
        let mut args = common::paper_task(&ur5, &scene, o, &[]);
        args.extend_from_slice(extra);
        args.into_iter().map(str::to_string).collect::<Vec<_>>()
    };
    for (extra, needle) in [
        (
            &["--planner", "dm", "--time", "0.9"][..],
            "--time is a setting of the RRT* planners (rrtstar, rrtstar-rm, hybrid), not of dm",
        ),
        (&["--planner", "clik-rm", "--runs", "2"][..], "--runs is a setting of the RRT* planners"),
        (&["--planner", "clik-rm", "--range", "0.5"][..], "not of clik-rm"),
        (
            &["--batch", "64"][..],
            "--batch is a setting of the diffusion planners (dm, dm-rm, hybrid), not of rrtstar-rm",
        ),
        (&["--hybrid-seeds", "3"][..], "--hybrid-seeds is a setting of hybrid, not of rrtstar-rm"),
        (&["--planner", "rrtstar", "--no-line-seed"][..], "not of rrtstar"),
    ] {
        let args = task(extra);
        assert_error(&args.iter().map(String::as_str).collect::<Vec<_>>(), needle);
    }

    // A seed path for another chain.
    let seed = dir.join("seed.json");
    std::fs::write(
        &seed,
        r#"{"joint_names": ["a", "b", "c", "d", "e", "f"], "positions": [[1.383, -0.933, -1.989, -1.790, 1.571, -0.188]]}"#,
    )
    .unwrap();
    assert_error(&paper_plan(&ur5, &scene, o, &["--seed-path", seed.to_str().unwrap()]), "do not match the chain");
    // A seed path outside the joint limits is refused, not cut short in the tree (issue 19 class 4).
    let names = r#"["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint", "wrist_2_joint", "wrist_3_joint"]"#;
    let text = format!(
        r#"{{"joint_names": {names}, "positions": [[1.383, -0.933, -1.989, -1.790, 1.571, -0.188], [1.0, -1.0, 4.0, -1.5, 1.5, 0.0]]}}"#
    );
    std::fs::write(&seed, text).unwrap();
    assert_error(
        &paper_plan(&ur5, &scene, o, &["--seed-path", seed.to_str().unwrap()]),
        "seed path 1: waypoint 1 is outside the joint limits",
    );

    // rm --trajectory with --grad and --worst-case reports them at every waypoint.
    let rm =
        rmplan(&["rm", "--robot", &ur5, "--direction", "1,0,0", "--trajectory", o, "--grad", "--worst-case", "--json"]);
    assert!(rm.status.success(), "{}", String::from_utf8_lossy(&rm.stderr));
    let v: Value = serde_json::from_slice(&rm.stdout).unwrap();
    assert_eq!(v["grad"].as_array().unwrap().len(), 48);
    assert_eq!(v["grad"][0].as_array().unwrap().len(), 6);
    let worst = v["worst_case"].as_array().unwrap();
    assert_eq!(worst.len(), 48);
    let rm_values = v["rm"].as_array().unwrap();
    for (w, r) in worst.iter().zip(rm_values) {
        assert!(w["rm"].as_f64().unwrap() >= r.as_f64().unwrap() - 1e-9, "worst case is the largest RM");
    }
}

#[test]
fn causes_get_their_own_messages() {
    let (ur5, scene) = (repo("robots/ur5.urdf"), repo("robots/ur5_paper_scene.json"));
    let dir = scratch("messages");
    let o = dir.join("p.json");
    let o = o.to_str().unwrap();
    assert_error(&paper_plan(&ur5, &scene, o, &["--goal-tolerance", "0.00001"]), "IK tolerance");
    let mut args = paper_plan(&ur5, &scene, o, &[]);
    args[6] = "1e308,0,0";
    assert_error(&args, "unreachable");
    // A sub-chain whose default collision file names a link above its base.
    let mut args = paper_plan(&ur5, &scene, o, &["--base", "upper_arm_link"]);
    args[4] = "-1.989,-1.790,1.571,-0.188";
    assert_error(&args, "ur5.collision.json");
    let urdf = std::fs::read_to_string(&ur5).unwrap().replacen(
        "lower=\"-3.141592653589793\" upper=\"3.141592653589793\"",
        "lower=\"-1e300\" upper=\"1e300\"",
        1,
    );
    let bad = dir.join("bad.urdf");
    std::fs::write(&bad, urdf).unwrap();
    assert_error(&["info", "--robot", bad.to_str().unwrap()], "joint 'elbow_joint' has position limits");
    // No subcommand: the usage on stderr and a non-zero exit.
    let o = rmplan(&[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("Usage: rmplan <COMMAND>"));
}

/// Average joint speeds between consecutive waypoints stay within the UR5's limit (π rad/s on every joint): the
/// trajectory's speed limit holds between waypoints too, also across wrapped continuous joints.
fn assert_within_ur5_speed(v: &Value) {
    let positions: Vec<Vec<f64>> = serde_json::from_value(v["positions"].clone()).unwrap();
    let times: Vec<f64> = serde_json::from_value(v["times"].clone()).unwrap();
    for (k, (q, t)) in positions.windows(2).zip(times.windows(2)).enumerate() {
        for (a, b) in q[0].iter().zip(&q[1]) {
            let speed = (b - a).abs() / (t[1] - t[0]);
            assert!(speed <= std::f64::consts::PI * (1.0 + 1e-9), "waypoint {k}: {speed} rad/s");
        }
    }
}

/// The UR5 with its base, first wrist and last wrist joints made continuous, and its capsules, in `dir`.
fn continuous_ur5(dir: &Path) -> PathBuf {
    let mut text = std::fs::read_to_string(repo("robots/ur5.urdf")).unwrap();
    for joint in ["shoulder_pan_joint", "wrist_1_joint", "wrist_3_joint"] {
        let from = format!("<joint name=\"{joint}\" type=\"revolute\">");
        assert!(text.contains(&from));
        text = text.replacen(&from, &format!("<joint name=\"{joint}\" type=\"continuous\">"), 1);
    }
    let urdf = dir.join("ur5_continuous.urdf");
    std::fs::write(&urdf, text).unwrap();
    std::fs::copy(repo("robots/ur5.collision.json"), dir.join("ur5_continuous.collision.json")).unwrap();
    urdf
}

#[test]
fn continuous_joints_plan_over_their_whole_range() {
    let dir = scratch("continuous");
    let urdf = continuous_ur5(&dir);
    let (urdf, scene) = (urdf.to_str().unwrap().to_string(), repo("robots/ur5_paper_scene.json"));
    let out = dir.join("p.json");
    let o = out.to_str().unwrap();
    // The paper start with the base turned a whole turn further (and wrist 3 past pi): the same pose.
    let start = "7.666185307179586,-0.933,-1.989,-1.790,1.571,4.0";
    let mut args = paper_plan(&urdf, &scene, o, &[]);
    args[4] = start;
    let p = rmplan(&args);
    assert!(p.status.success(), "{}", String::from_utf8_lossy(&p.stderr));
    let v: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    let positions: Vec<Vec<f64>> = serde_json::from_value(v["positions"].clone()).unwrap();
    let first: Vec<f64> = start.split(',').map(|s| s.parse().unwrap()).collect();
    assert_eq!(positions[0], first, "the trajectory starts at the start as given");
    for pair in positions.windows(2) {
        let step = pair[0].iter().zip(&pair[1]).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        assert!(step < 0.5, "no wrap-around jump: {step}");
    }
    assert!(v["goal_error_m"].as_f64().unwrap() < 0.005);
    assert_within_ur5_speed(&v);
    // An IK start from a cube point.
    let from = rmplan(&cube_plan(&urdf, &scene, "C10", "C14", "1,0,0", o));
    assert!(from.status.success(), "{}", String::from_utf8_lossy(&from.stderr));
}

#[test]
fn ik_starts_are_collision_free_and_independent_of_the_seed() {
    let (ur5, scene) = (repo("robots/ur5.urdf"), repo("robots/ur5_paper_scene.json"));
    let dir = scratch("ik-start");
    for point in ["C3", "C4"] {
        let mut firsts = Vec::new();
        for seed in ["1", "2"] {
            let out = dir.join(format!("{point}-{seed}.json"));
            let o = out.to_str().unwrap();
            let mut args = cube_plan(&ur5, &scene, point, "C14", "0,0,1", o);
            args.extend(["--seed", seed]);
            let p = rmplan(&args);
            assert!(p.status.success(), "{point}: {}", String::from_utf8_lossy(&p.stderr));
            let v: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
            assert_within_ur5_speed(&v);
            firsts.push(v["positions"][0].clone());
        }
        assert_eq!(firsts[0], firsts[1], "{point}: the same start for every seed");
    }
}

#[test]
fn robots_without_collision_geometry_do_not_plan_through_obstacles() {
    let dir = scratch("no-geometry");
    let out = dir.join("p.json");
    // The plain Panda URDF has mesh collision elements and boxes on the fingers only, and no collision file.
    let (panda, panda_scene) = (repo("robots/panda.urdf"), repo("robots/panda_scene.json"));
    let mut args = cube_plan(&panda, &panda_scene, "C10", "C14", "0,1,0", out.to_str().unwrap());
    args.extend(["--tip", "panda_hand_tcp"]);
    assert_error(&args, "no collision shapes on the bodies moved by joints panda_joint1,");
    // An empty capsule list is no geometry either.
    let empty = dir.join("empty.collision.json");
    std::fs::write(&empty, r#"{"capsules": []}"#).unwrap();
    let (ur5, scene) = (repo("robots/ur5.urdf"), repo("robots/ur5_paper_scene.json"));
    assert_error(
        &paper_plan(&ur5, &scene, out.to_str().unwrap(), &["--collision", empty.to_str().unwrap()]),
        "no collision shapes",
    );
    assert!(!out.exists());
}

#[test]
fn bench_task_sets_run_and_report_every_task() {
    let dir = scratch("bench");
    // One plan per task and variant on a small iteration budget, so that the runs repeat exactly.
    let run_set = |name: &str, extra: &[&str]| -> (String, Value) {
        let json = dir.join(name);
        let mut args = vec!["bench", "--tasks", "set", "--seeds", "1", "--iterations", "60", "--time", "30"];
        args.extend_from_slice(extra);
        args.extend_from_slice(&["--json", json.to_str().unwrap()]);
        let o = rmplan(&args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let report = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
        (String::from_utf8_lossy(&o.stdout).into_owned(), report)
    };
    let (stdout, v) = run_set("set.json", &[]);
    assert_eq!(stdout.lines().filter(|l| l.starts_with("| UR5") || l.starts_with("| Panda")).count(), 28, "{stdout}");
    assert_eq!(v["tasks"].as_array().unwrap().len(), 14);
    assert_eq!(v["runs"], serde_json::json!([14, 14]));
    assert_eq!(v["refined"], false);

    // --refine refines both sides; with the same seeds and iteration budgets each run only gets better.
    let (_, r) = run_set("set_refined.json", &["--refine"]);
    assert_eq!(r["refined"], true);
    let (mut compared, mut lowered) = (0, 0);
    for (task, refined_task) in v["tasks"].as_array().unwrap().iter().zip(r["tasks"].as_array().unwrap()) {
        for variant in ["rrtstar", "rrtstar-rm"] {
            // 60 iterations do not solve every task: the same runs must be solved either way.
            let plain = task["results"][variant]["cumulative_rm"][0].as_f64();
            let refined = refined_task["results"][variant]["cumulative_rm"][0].as_f64();
            let name = &task["task"];
            match (plain, refined) {
                (Some(plain), Some(refined)) => {
                    assert!(refined <= plain + 1e-9, "{name} {variant}: refined {refined} > {plain}");
                    compared += 1;
                    lowered += usize::from(refined < plain);
                }
                (None, None) => {}
                _ => panic!("{name} {variant}: solved only with or only without refinement"),
            }
        }
    }
    assert!(compared >= 10 && 2 * lowered >= compared, "refinement lowered {lowered} of {compared} runs");
    assert_error(&["bench", "--refine"], "--tasks set|cube");
    assert_error(&["bench", "--tasks", "dm", "--refine"], "--tasks set|cube");
    assert_error(&["bench", "--tasks", "dm", "--no-line-seed"], "--tasks set|cube --compare planners");
    assert_error(&["bench", "--tasks", "nope"], "--tasks");
    assert_error(&["bench", "--tasks", "set", "--compare", "nope"], "--compare");
    assert_error(&["bench", "--tasks", "set", "--plot", "x.png"], "paper task only");
}

/// Every JSON path whose value is null (a NaN or an infinity would be written so).
fn null_paths(value: &Value, path: &str, out: &mut Vec<String>) {
    match value {
        Value::Null => out.push(path.to_string()),
        Value::Array(items) => items.iter().enumerate().for_each(|(i, v)| null_paths(v, &format!("{path}[{i}]"), out)),
        Value::Object(map) => map.iter().for_each(|(k, v)| null_paths(v, &format!("{path}.{k}"), out)),
        _ => {}
    }
}

#[test]
fn plans_write_no_null_numbers() {
    // Issue 19 class 5: a skipped line seed (two waypoints), planners without RRT* and the hybrid's report write
    // finite numbers or leave the field out (with a reason where one is owed).
    let (ur5, scene) = (repo("robots/ur5.urdf"), repo("robots/ur5_paper_scene.json"));
    let out = std::env::temp_dir().join(format!("rmplan-nulls-{}.json", std::process::id()));
    let o = out.display().to_string();
    let runs: [&[&str]; 4] = [
        &["--waypoints", "2", "--iterations", "3000", "--time", "30"],
        &["--planner", "clik-rm"],
        &["--planner", "dm", "--batch", "8"],
        &["--planner", "hybrid", "--batch", "8", "--iterations", "100", "--time", "30"],
    ];
    for extra in runs {
        let args = common::paper_task(&ur5, &scene, &o, extra);
        let result = rmplan(&args);
        assert!(result.status.success(), "{extra:?}: {}", String::from_utf8_lossy(&result.stderr));
        let plan: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
        let mut nulls = Vec::new();
        null_paths(&plan, "", &mut nulls);
        assert!(nulls.is_empty(), "{extra:?}: null at {nulls:?}");
        if extra[0] == "--waypoints" {
            assert!(plan["line_seed"]["skipped_because"].as_str().unwrap().contains("too few"));
        }
    }
}

#[test]
fn dataset_obstacles_without_a_scene_are_refused() {
    // Issue 19 class 4: `--obstacles` names objects of a scene; without one it would be ignored.
    let out = std::env::temp_dir().join(format!("rmplan-obstacles-{}.safetensors", std::process::id()));
    let out = out.display().to_string();
    let (ur5, panda) = (repo("robots/ur5.urdf"), repo("robots/panda_collision.urdf"));
    let base = ["dataset", "--count", "2", "--out", &out];
    let args = [&base[..], &["--robot", &ur5, "--scene", "none", "--obstacles", "table"]].concat();
    assert_error(&args, "--obstacles table chooses among a scene's objects, but there is no scene");
    let args = [&base[..], &["--robot", &panda, "--tip", "panda_hand_tcp", "--obstacles", "cup"]].concat();
    assert_error(&args, "there is no scene");
    assert!(!Path::new(&out).exists());
}

#[test]
fn corrupt_models_are_refused_in_one_line() {
    // Issue 19 class 1: a header that would divide by zero, overflow a shape or allocate terabytes.
    let (ur5, scene) = (repo("robots/ur5.urdf"), repo("robots/ur5_paper_scene.json"));
    let dir = scratch("models");
    let bytes = std::fs::read(repo("robots/ur5_diffusion.dm")).unwrap();
    let magic = rmplan::diffusion::model::MAGIC.len();
    let len = u64::from_le_bytes(bytes[magic..magic + 8].try_into().unwrap()) as usize;
    let header: Value = serde_json::from_slice(&bytes[magic + 8..magic + 8 + len]).unwrap();
    let out = dir.join("p.json");
    let o = out.to_str().unwrap();
    for (pointer, value, needle) in [
        ("/network/groups", Value::from(0), "0 groups"),
        ("/network/dim", Value::from(1u64 << 40), "dim"),
        ("/network/kernel", Value::from(1_000_000_001u64), "kernel"),
        ("/horizon", Value::from(1u64 << 40), "inconsistent"),
    ] {
        let mut edited = header.clone();
        *edited.pointer_mut(pointer).unwrap() = value;
        let text = serde_json::to_vec(&edited).unwrap();
        let mut file = bytes[..magic].to_vec();
        file.extend((text.len() as u64).to_le_bytes());
        file.extend(text);
        file.extend(&bytes[magic + 8 + len..]);
        let model = dir.join("corrupt.dm");
        std::fs::write(&model, file).unwrap();
        let m = model.to_str().unwrap();
        for planner in ["dm", "dm-rm", "hybrid"] {
            let args = common::paper_task(&ur5, &scene, o, &["--planner", planner, "--model", m]);
            assert_error(&args, needle);
        }
    }
    assert!(!out.exists());
}

#[test]
fn one_file_under_two_names_and_failed_reports_touch_nothing() {
    // Issue 19 class 3.
    let (ur5, scene) = (repo("robots/ur5.urdf"), repo("robots/ur5_paper_scene.json"));
    let dir = scratch("clobber");
    std::fs::create_dir_all(dir.join("d")).unwrap();
    let plan = dir.join("d/p.json");
    std::fs::write(&plan, "old").unwrap();
    let other_spelling = dir.join("d/../d/p.json");
    let args = common::paper_task(
        &ur5,
        &scene,
        plan.to_str().unwrap(),
        &["--planner", "dm", "--batch", "4", "--samples-out", other_spelling.to_str().unwrap()],
    );
    assert_error(&args, "same file");
    assert_eq!(std::fs::read_to_string(&plan).unwrap(), "old");
    // A report directory is not made for a report that fails (here: its robot has no such scene file).
    let report = dir.join("iso-report");
    let missing_scene = dir.join("missing.json");
    let args = ["bench", "iso", "--runs", "1", "--scene", missing_scene.to_str().unwrap()];
    assert_error(&[&args[..], &["--out", report.to_str().unwrap()]].concat(), "missing.json");
    assert!(!report.exists(), "bench iso made its directory before failing");
    let args = ["bench", "paper", "--runs", "1", "--scene", missing_scene.to_str().unwrap()];
    assert_error(&[&args[..], &["--out", report.to_str().unwrap()]].concat(), "missing.json");
    assert!(!report.exists(), "bench paper made its directory before failing");
}

#[test]
fn trajectories_with_time_steps_too_small_for_a_speed_are_refused() {
    // Issue 19 class 5: a time step of 1e-300 s made speeds infinite and the contact direction NaN.
    let (ur5, scene) = (repo("robots/ur5.urdf"), repo("robots/ur5_paper_scene.json"));
    let dir = scratch("tiny-steps");
    let plan = dir.join("p.json");
    let ok = rmplan(&common::paper_task(&ur5, &scene, plan.to_str().unwrap(), &["--planner", "clik-rm"]));
    assert!(ok.status.success(), "{}", String::from_utf8_lossy(&ok.stderr));
    let mut value: Value = serde_json::from_str(&std::fs::read_to_string(&plan).unwrap()).unwrap();
    let n = value["times"].as_array().unwrap().len();
    for step in [1e-300, 1e-12, 1e-7] {
        value["times"] = (0..n).map(|k| k as f64 * step).collect::<Vec<_>>().into();
        let path = dir.join("tiny.json");
        std::fs::write(&path, value.to_string()).unwrap();
        let args = ["iso15066", "--robot", &ur5, "--trajectory", path.to_str().unwrap(), "--region", "face"];
        assert_error(&args, "time steps below");
        assert_error(&[&args[..], &["--json"]].concat(), "time steps below");
    }
}
