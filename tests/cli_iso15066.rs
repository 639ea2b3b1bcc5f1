//! End-to-end tests of the safety-rated timing (issue 10): payloads on the command line, `plan --region`, the
//! trajectory check's exit codes and `bench iso`.

mod common;

use common::{assert_error, paper_task, repo, rmplan, PAPER_START};
use serde_json::Value;

fn temp_dir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("rmplan-cli-iso-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn read(path: &str) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn rm_value(extra: &[&str]) -> f64 {
    let ur5 = repo("robots/ur5.urdf");
    let mut args = vec!["rm", "--robot", &ur5, "--q", PAPER_START, "--direction", "1,0,0"];
    args.extend_from_slice(extra);
    let o = rmplan(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout).to_string();
    let first = text.lines().next().unwrap();
    first.split(": ").nth(1).unwrap().trim_end_matches(" kg").parse().unwrap()
}

#[test]
fn payload_changes_rm_and_bad_payloads_are_one_line_errors() {
    let (bare, one, three) = (rm_value(&[]), rm_value(&["--payload", "1"]), rm_value(&["--payload", "3"]));
    assert!(bare < one && one < three, "{bare} {one} {three}");
    // An offset centre of mass and an inertia change it again.
    let offset = rm_value(&["--payload", "1", "--payload-com", "0,0,0.1", "--payload-inertia", "0.01,0.01,0.01,0,0,0"]);
    assert!((offset - one).abs() > 1e-4);
    let ur5 = repo("robots/ur5.urdf");
    let base = ["rm", "--robot", ur5.as_str(), "--q", PAPER_START, "--direction", "1,0,0"];
    let with = |extra: &[&'static str]| -> Vec<String> { base.iter().chain(extra).map(|s| s.to_string()).collect() };
    for (extra, needle) in [
        (&["--payload", "-1"][..], "payload mass"),
        (&["--payload", "nan"][..], "payload mass"),
        (&["--payload", "1", "--payload-com", "0,0,inf"][..], "centre of mass"),
        (&["--payload", "1", "--payload-inertia", "1,1,5,0,0,0"][..], "not physical"),
        (&["--payload", "1", "--payload-inertia", "1,1"][..], "6 numbers"),
        (&["--payload-com", "0,0,1"][..], "--payload"),
    ] {
        let args = with(extra);
        assert_error(&args.iter().map(String::as_str).collect::<Vec<_>>(), needle);
    }
}

#[test]
fn region_timing_keeps_the_permissible_speed_and_the_check_exits_by_result() {
    let dir = temp_dir("region");
    let (ur5, scene) = (repo("robots/ur5.urdf"), repo("robots/ur5_paper_scene.json"));
    let limited = dir.join("face.json").display().to_string();
    let plain = dir.join("plain.json").display().to_string();
    let o =
        rmplan(&paper_task(&ur5, &scene, &limited, &["--planner", "clik-rm", "--region", "face", "--payload", "1"]));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let plan = read(&limited);
    let iso = &plan["iso15066"];
    assert_eq!(iso["region"], "face");
    assert!(iso["worst_ratio"].as_f64().unwrap() <= 1.0);
    assert!(iso["ratio"].as_array().unwrap().iter().all(|r| r.as_f64().unwrap() <= 1.0));
    assert_eq!(iso["v_max"].as_array().unwrap().len(), 48);
    assert!(plan["max_velocity_ratio"].as_f64().unwrap() <= 1.0 + 1e-9);
    assert!(plan["max_acceleration_ratio"].as_f64().unwrap() <= 1.0 + 1e-9);
    // The face's limit binds on this path: slower than the joint limits alone.
    assert!(iso["duration_s"].as_f64().unwrap() > iso["duration_without_limit_s"].as_f64().unwrap());
    let o = rmplan(&paper_task(&ur5, &scene, &plain, &["--planner", "dm-rm", "--payload", "1"]));
    assert!(o.status.success());

    // The check: within the limit it exits 0; the plain timing exceeds the face's limit with 3 kg: exit 1.
    let check = |file: &str, payload: &str| {
        rmplan(&["iso15066", "--robot", &ur5, "--trajectory", file, "--region", "face", "--payload", payload])
    };
    let ok = check(&limited, "1");
    assert_eq!(ok.status.code(), Some(0), "{}", String::from_utf8_lossy(&ok.stderr));
    assert!(String::from_utf8_lossy(&ok.stdout).contains("worst ratio"));
    let over = check(&plain, "3");
    assert_eq!(over.status.code(), Some(1), "{}", String::from_utf8_lossy(&over.stderr));
    let stderr = String::from_utf8_lossy(&over.stderr);
    assert!(
        stderr.starts_with("waypoint ") && stderr.contains("exceeds") && stderr.trim().lines().count() == 1,
        "{stderr}"
    );

    // Bad input: exit 2 with one line.
    assert_error(&["iso15066", "--robot", &ur5, "--trajectory", &plain, "--region", "elbow"], "unknown body region");
    // Issue 19 class 4: flags that cannot act are refused, not ignored: --cap and --direction belong to --q, the
    // contact direction to --trajectory, and a contact direction must be one.
    let check = ["iso15066", "--robot", &ur5, "--trajectory", &plain, "--region", "hands"];
    let with = |extra: &[&'static str]| check.iter().copied().chain(extra.iter().copied()).collect::<Vec<&str>>();
    assert_error(&with(&["--cap", "-5"]), "cannot be used with '--cap");
    assert_error(&with(&["--direction", "0,0,0"]), "cannot be used with '--direction");
    assert_error(&with(&["--contact-direction", "up"]), "--contact-direction takes 'motion' or X,Y,Z, got 'up'");
    let q = format!("--q={}", common::PAPER_START);
    assert_error(&["iso15066", "--robot", &ur5, &q, "--contact-direction", "1,0,0"], "--trajectory");
    assert_error(&["iso15066", "--robot", &ur5, &q, "--cap", "-5"], "RM cap must be a positive finite mass");
    assert_error(&["iso15066", "--robot", &ur5, "--trajectory", &plain], "--region");
    let missing = dir.join("missing.json").display().to_string();
    assert_error(&["iso15066", "--robot", &ur5, "--trajectory", &missing, "--region", "hands"], "missing.json");
    assert_error(
        &["iso15066", "--robot", &ur5, "--trajectory", &plain, "--region", "hands", "--contact-direction", "0,0,0"],
        "direction",
    );
    let out = dir.join("x.json").display().to_string();
    // Issue 19 class 6: an ambiguous prefix is called so, not "unknown"; an absurd payload is refused by name;
    // clik-rm with two waypoints blames the waypoints, not a singularity.
    assert_error(
        &paper_task(&ur5, &scene, &out, &["--region", "lower"]),
        "body region 'lower' is ambiguous: 'lower arms and wrist joints' or 'lower legs'",
    );
    assert_error(&paper_task(&ur5, &scene, &out, &["--region", "xyz"]), "unknown body region");
    assert_error(&paper_task(&ur5, &scene, &out, &["--payload", "1e300"]), "payload mass must be at most 10000 kg");
    assert_error(&paper_task(&ur5, &scene, &out, &["--payload", "1", "--payload-com", "1e9,0,0"]), "centre of mass");
    let two = ["--planner", "clik-rm", "--waypoints", "2"];
    assert_error(&paper_task(&ur5, &scene, &out, &two), "2 waypoints are too few for this line");
    // Class 8: the largest batch is one that finishes.
    assert_error(&paper_task(&ur5, &scene, &out, &["--planner", "dm", "--batch", "4096"]), "between 1 and 1024");
    assert_error(&paper_task(&ur5, &scene, &out, &["--contact-direction", "motion"]), "--region");
}

#[test]
fn bench_iso_writes_durations_per_region() {
    let dir = temp_dir("bench");
    let out = dir.join("iso");
    let o = rmplan(&[
        "bench",
        "iso",
        "--runs",
        "1",
        "--payloads",
        "1",
        "--robot",
        &repo("robots/ur5.urdf"),
        "--scene",
        &repo("robots/ur5_paper_scene.json"),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let report: Value = read(out.join("iso.json").to_str().unwrap());
    let payload = &report["payloads"][0];
    assert_eq!(payload["regions"].as_array().unwrap().len(), 12);
    let free = payload["joint_limits_only_s"].as_array().unwrap();
    for region in payload["regions"].as_array().unwrap() {
        // No region's limit makes a plan faster than the joint limits alone.
        for (d, f) in region["mean_duration_s"].as_array().unwrap().iter().zip(free) {
            assert!(d.as_f64().unwrap() >= f.as_f64().unwrap() - 1e-9, "{region}");
        }
    }
    assert!(std::fs::read_to_string(out.join("iso.md")).unwrap().contains("| hands and fingers |"));
    assert_eq!(&std::fs::read(out.join("speed.png")).unwrap()[1..4], b"PNG");
}
