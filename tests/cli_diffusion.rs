//! End-to-end tests of the diffusion planner's commands: `rmplan dataset`, `rmplan train` (a smoke run only) and
//! `rmplan plan --planner dm|dm-rm` with the shipped UR5 model.

mod common;

use common::{assert_error, paper_task, repo, rmplan};
use rmplan::diffusion::dataset::TrajectoryDataset;

fn temp_dir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("rmplan-cli-diffusion-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn ok(args: &[&str]) -> String {
    let o = rmplan(args);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "rmplan {args:?}: {stderr}");
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// A small data set: 24 trajectories of 16 waypoints.
fn small_dataset(dir: &std::path::Path, robot: &str, tip: Option<&str>, seed: &str) -> String {
    let out = dir.join(format!("data-{seed}.safetensors")).display().to_string();
    let mut args = vec!["dataset", "--robot", robot, "--count", "24", "--horizon", "16", "--seed", seed, "--out", &out];
    if let Some(tip) = tip {
        args.extend(["--tip", tip, "--scene", "none"]);
    }
    ok(&args);
    out
}

#[test]
fn dataset_is_deterministic_readable_and_checked() {
    let dir = temp_dir("dataset");
    let ur5 = repo("robots/ur5.urdf");
    let a = small_dataset(&dir, &ur5, None, "4");
    let data = TrajectoryDataset::read(std::path::Path::new(&a)).unwrap();
    assert_eq!((data.count(), data.info.horizon, data.info.dof()), (24, 16, 6));
    assert_eq!(data.info.joint_names[0], "shoulder_pan_joint");
    let first = std::fs::read(&a).unwrap();
    std::fs::remove_file(&a).unwrap();
    small_dataset(&dir, &ur5, None, "4");
    assert!(std::fs::read(&a).unwrap() == first, "same seed, same file");
    let out = dir.join("x.safetensors").display().to_string();
    assert_error(&["dataset", "--robot", &ur5, "--count", "0", "--out", &out], "--count");
    assert_error(&["dataset", "--robot", &ur5, "--count", "18446744073709551615", "--out", &out], "--count");
    assert_error(&["dataset", "--robot", &ur5, "--count", "900000", "--horizon", "1024", "--out", &out], "in all");
    assert_error(&["dataset", "--robot", &ur5, "--count", "2", "--horizon", "50", "--out", &out], "multiple of 4");
    assert_error(&["dataset", "--robot", &ur5, "--count", "2", "--out", "/nonexistent/x.safetensors"], "directory");
    let json = dir.join("x.json").display().to_string();
    assert_error(&["dataset", "--robot", &ur5, "--count", "2", "--out", &json], ".safetensors");
    let scene = repo("robots/ur5_paper_scene.json");
    assert_error(
        &["dataset", "--robot", &ur5, "--count", "2", "--scene", &scene, "--obstacles", "sofa", "--out", &out],
        "sofa",
    );
}

#[test]
fn train_smoke_run_writes_model_log_and_curve_and_refuses_bad_input() {
    let dir = temp_dir("train");
    let ur5 = repo("robots/ur5.urdf");
    let data = small_dataset(&dir, &ur5, None, "1");
    let model = dir.join("m.dm").display().to_string();
    let stdout = ok(&["train", "--data", &data, "--out", &model, "--steps", "3", "--batch", "4"]);
    assert!(stdout.contains("trained 3 steps") && stdout.contains("on flex"), "{stdout}");
    // The GPU backends are cargo features: a build without one refuses it in one line, before any output.
    let gpu = dir.join("gpu.dm").display().to_string();
    for device in ["cuda", "wgpu"] {
        if !rmplan::diffusion::device::ComputeDevice::parse(device).unwrap().built() {
            let args = ["train", "--data", data.as_str(), "--out", gpu.as_str(), "--steps", "1", "--device", device];
            assert_error(&args, &format!("--features {device}"));
            assert!(!dir.join("gpu.dm").exists());
        }
    }
    assert_error(&["train", "--data", &data, "--out", &gpu, "--steps", "1", "--device", "tpu"], "unknown device");
    assert_error(&["train", "--data", &data, "--out", &gpu, "--steps", "1", "--ema-decay", "1"], "EMA decay");
    let csv = std::fs::read_to_string(dir.join("m.loss.csv")).unwrap();
    assert!(csv.starts_with("step,loss,seconds\n") && csv.lines().count() == 2, "{csv}");
    assert!(std::fs::metadata(dir.join("m.loss.png")).unwrap().len() > 1000);
    assert!(!dir.join("m.checkpoint.dm").exists());
    // Resumed training continues the step count. A checkpoint this run did not write is left alone.
    std::fs::write(dir.join("r.checkpoint.dm"), "someone else's").unwrap();
    let resumed = dir.join("r.dm").display().to_string();
    ok(&["train", "--data", &data, "--out", &resumed, "--steps", "2", "--batch", "4", "--resume", &model]);
    assert_eq!(std::fs::read_to_string(dir.join("r.checkpoint.dm")).unwrap(), "someone else's");
    // A model whose header is corrupt (issue 19 class 1): refused in one line, not a panic.
    let bytes = std::fs::read(&model).unwrap();
    let text = String::from_utf8_lossy(&bytes);
    let groups = text.find("\"groups\":").expect("a groups field");
    let mut corrupt = bytes.clone();
    let digits = text[groups + 9..].find(|c: char| !c.is_ascii_digit()).unwrap();
    corrupt.splice(groups + 9..groups + 9 + digits, std::iter::repeat_n(b'0', digits));
    let corrupt_model = dir.join("groups0.dm");
    std::fs::write(&corrupt_model, &corrupt).unwrap();
    let resume = corrupt_model.display().to_string();
    assert_error(&["train", "--data", &data, "--out", &resumed, "--steps", "2", "--resume", &resume], "0 groups");

    assert_error(&["train", "--data", &data, "--out", &model, "--steps", "0"], "--steps");
    assert_error(&["train", "--data", &data, "--out", &model, "--batch", "0"], "--batch");
    assert_error(&["train", "--data", &data, "--out", &model, "--lr", "nan"], "--lr");
    assert_error(&["train", "--data", "/nonexistent.safetensors", "--out", &model], "nonexistent");
    let corrupt = dir.join("corrupt.safetensors");
    std::fs::write(&corrupt, b"\x10\0\0\0\0\0\0\0{not json").unwrap();
    assert_error(
        &["train", "--data", &corrupt.display().to_string(), "--out", &model],
        "not an rmplan trajectory data set",
    );
    assert_error(&["train", "--data", &data, "--out", &dir.join("m.json").display().to_string()], ".dm");
}

fn paper_dm<'a>(planner: &'a str, out: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut args = paper_task("robots/ur5.urdf", "robots/ur5_paper_scene.json", out, &["--planner", planner]);
    args.extend_from_slice(extra);
    args
}

fn in_repo(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_rmplan"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn dm_and_dm_rm_plan_the_paper_task_with_the_shipped_model() {
    let dir = temp_dir("plan");
    let mut results = Vec::new();
    for planner in ["dm", "dm-rm"] {
        let out = dir.join(format!("{planner}.json")).display().to_string();
        let samples = dir.join(format!("{planner}-samples.json")).display().to_string();
        let o = in_repo(&paper_dm(planner, &out, &["--samples-out", &samples]));
        assert!(o.status.success(), "{planner}: {}", String::from_utf8_lossy(&o.stderr));
        let plan: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
        assert_eq!(plan["planner"], planner);
        assert_eq!(plan["positions"].as_array().unwrap().len(), 48);
        assert!(plan["goal_error_m"].as_f64().unwrap() <= 0.005, "{planner}: {}", plan["goal_error_m"]);
        let report = &plan["diffusion"];
        assert_eq!(report["batch"], 64);
        assert!(report["valid_samples"].as_u64().unwrap() >= 1);
        assert!(report["goal_error_after_correction_m"].as_f64().unwrap() <= 0.005);
        let samples: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&samples).unwrap()).unwrap();
        assert_eq!(samples["samples"].as_array().unwrap().len() as u64, report["valid_samples"].as_u64().unwrap());
        results.push(plan["cumulative_rm"].as_f64().unwrap());
    }
    assert!(results[1] < results[0], "dm-rm {} should be below dm {}", results[1], results[0]);
}

#[test]
fn bad_models_and_flags_that_cannot_act_are_refused() {
    let dir = temp_dir("bad-model");
    let out = dir.join("o.json").display().to_string();
    let err = |extra: &[&str], needle: &str| {
        let args = paper_dm("dm-rm", &out, extra);
        let o = in_repo(&args);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {stderr}");
        assert_eq!(stderr.trim_end().lines().count(), 1, "{stderr}");
        assert!(stderr.contains(needle) && !stderr.contains("panicked"), "expected '{needle}': {stderr}");
    };
    err(&["--model", "/nonexistent.dm"], "nonexistent.dm");
    let corrupt = dir.join("corrupt.dm");
    std::fs::write(&corrupt, b"RMPLAN-DM1\n garbage").unwrap();
    err(&["--model", &corrupt.display().to_string()], "not a usable rmplan diffusion model");
    let shipped = std::fs::read(repo("robots/ur5_diffusion.dm")).unwrap();
    let truncated = dir.join("truncated.dm");
    std::fs::write(&truncated, &shipped[..shipped.len() / 2]).unwrap();
    err(&["--model", &truncated.display().to_string()], "truncated");
    // A model of another robot (the Panda, 7 joints) and one of another horizon (16).
    let panda = small_dataset(&dir, &repo("robots/panda_collision.urdf"), Some("panda_hand_tcp"), "2");
    let panda_model = dir.join("panda.dm").display().to_string();
    ok(&["train", "--data", &panda, "--out", &panda_model, "--steps", "1", "--batch", "2"]);
    err(&["--model", &panda_model], "trained for");
    let short = small_dataset(&dir, &repo("robots/ur5.urdf"), None, "3");
    let short_model = dir.join("short.dm").display().to_string();
    ok(&["train", "--data", &short, "--out", &short_model, "--steps", "1", "--batch", "2"]);
    err(&["--model", &short_model], "horizon");
    err(&["--batch", "0"], "batch");
    // Flags that cannot act on these planners.
    err(&["--beta", "0.5"], "--beta");
    err(&["--iterations", "100"], "--iterations");
    let args = paper_dm("dm", &out, &["--maximize"]);
    assert!(String::from_utf8_lossy(&in_repo(&args).stderr).contains("dm-rm"));
    assert_error(&paper_dm("rrtstar", &out, &["--model", "x.dm"]), "--model");
    assert_error(&paper_dm("rrtstar", &out, &["--samples-out", "x.json"]), "--samples-out");
}

/// The paper scene plus the unseen post of `python/bench/obstacle_guidance.py` (a cylinder, r = 4 cm, 30 cm tall)
/// centred at `position`, written into `dir`; its path.
fn scene_with_post(dir: &std::path::Path, position: [f64; 3]) -> String {
    let mut scene: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(repo("robots/ur5_paper_scene.json")).unwrap()).unwrap();
    scene["objects"].as_array_mut().unwrap().push(serde_json::json!({
        "name": "post", "shape": "cylinder", "radius": 0.04, "length": 0.3, "position": position
    }));
    let scene_file = dir.join("post.json");
    std::fs::write(&scene_file, scene.to_string()).unwrap();
    scene_file.display().to_string()
}

#[test]
fn obstacle_guidance_keeps_samples_clear_of_an_unseen_post() {
    // The paper scene plus a post the model never saw, on the straight tip path C11 → C12 at 60% of the way
    // (python/bench/obstacle_guidance.py): without the obstacle guidance no sample of the first start's batch is
    // valid (the planner then plans from another IK solution of C11, at a higher RM); with it (the default in a
    // scene with obstacles) dm-rm plans from the first batch, collision-free (the pipeline checks every 0.02 rad).
    let dir = temp_dir("post");
    let (ur5, scene) = (repo("robots/ur5.urdf"), scene_with_post(&dir, [0.40, 0.13, 0.30]));
    let out = dir.join("plan.json").display().to_string();
    let task = |planner: &'static str, extra: &[&'static str]| -> Vec<&str> {
        let mut args = vec!["plan", "--robot", &ur5, "--scene", &scene, "--from", "C11", "--to", "C12"];
        args.extend(["--direction", "1,0,0", "--planner", planner, "--out", &out]);
        args.extend(extra);
        args
    };
    let read = || -> serde_json::Value { serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap() };
    ok(&task("dm-rm", &["--collision-guidance", "0"]));
    let unguided = read();
    assert!(unguided["diffusion"]["batch_attempts"].as_u64().unwrap() > 1, "{}", unguided["diffusion"]);
    assert!(unguided["diffusion"].get("collision_guidance").is_none());
    ok(&task("dm-rm", &[]));
    let plan = read();
    assert!(plan["diffusion"]["valid_samples"].as_u64().unwrap() > 0);
    assert_eq!(plan["diffusion"]["batch_attempts"], 1);
    assert_eq!(plan["diffusion"]["collision_guidance"], 4.0);
    assert!(plan["cumulative_rm"].as_f64().unwrap() < unguided["cumulative_rm"].as_f64().unwrap());
    assert!(plan["goal_error_m"].as_f64().unwrap() <= 0.005);
    assert_error(&task("dm-rm", &["--collision-guidance=-1"]), "--collision-guidance must be a number >= 0");
    assert_error(&task("rrtstar", &["--collision-guidance", "4"]), "--collision-guidance");
}

#[test]
fn without_a_valid_sample_the_planner_tries_other_starts_and_stronger_obstacle_guidance() {
    // C5 → C3 with the unseen post at 40% of the straight tip path (python/bench/obstacle_guidance.py): no sample of
    // the first start's batch is valid (most jump away from the start, whose wrist sits at the edge of the data);
    // the other IK solutions of C5 at the same weight give none either; the second pass, at 4 × the weight, does.
    let dir = temp_dir("escalation");
    let (ur5, scene) = (repo("robots/ur5.urdf"), scene_with_post(&dir, [0.37, 0.07, 0.33]));
    let out = dir.join("plan.json").display().to_string();
    let mut args = vec!["plan", "--robot", &ur5, "--scene", &scene, "--from", "C5", "--to", "C3"];
    args.extend(["--direction", "1,0,0", "--planner", "dm-rm", "--out", &out]);
    ok(&args);
    let plan: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    let report = &plan["diffusion"];
    assert!(report["batch_attempts"].as_u64().unwrap() > 3, "{report}");
    assert_eq!(report["collision_guidance"], 16.0);
    assert!(plan["goal_error_m"].as_f64().unwrap() <= 0.005);
    // A weight the user sets is kept: the starts are tried, not a stronger guidance, and the error says so.
    let mut fixed = args.clone();
    fixed.extend(["--collision-guidance", "4"]);
    assert_error(&fixed, "nor in 2 more batches (from 3 IK solutions of the start)");
}

#[test]
fn the_shipped_panda_model_plans_with_dm_and_dm_rm() {
    // robots/panda_diffusion.dm, found beside robots/panda_collision.urdf; the held-out set's C10 → C14 along y.
    let dir = temp_dir("panda");
    let (panda, scene) = (repo("robots/panda_collision.urdf"), repo("robots/panda_scene.json"));
    let mut rm = Vec::new();
    for planner in ["dm", "dm-rm"] {
        let out = dir.join(format!("{planner}.json")).display().to_string();
        ok(&[
            "plan",
            "--robot",
            &panda,
            "--tip",
            "panda_hand_tcp",
            "--scene",
            &scene,
            "--from",
            "C10",
            "--to",
            "C14",
            "--direction",
            "0,1,0",
            "--planner",
            planner,
            "--out",
            &out,
        ]);
        let plan: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
        assert!(plan["goal_error_m"].as_f64().unwrap() <= 0.001, "{planner}: {}", plan["goal_error_m"]);
        assert!(plan["diffusion"]["model"].as_str().unwrap().ends_with("panda_diffusion.dm"));
        // dm-rm guides with the model's own weight (its header's `rm_guidance`), dm with none.
        let weight = plan["diffusion"]["rm_guidance"].as_f64();
        assert_eq!(weight, (planner == "dm-rm").then_some(0.5), "{planner}");
        rm.push(plan["cumulative_rm"].as_f64().unwrap());
    }
    // Measured: 61.25 kg and 45.97 kg (seed 1), −25%; over seeds 1–5 −26.1% (BENCHMARKS.md, issue 21).
    assert!(rm[1] < 0.85 * rm[0], "dm-rm {} against dm {}", rm[1], rm[0]);
}
