//! Controller-rate samples and exports (issue 22 items 1, 2): `plan --sample-rate`, `plan --export` and
//! `rmplan export`, read back by YAML and CSV parsers and compared with the plan to 1e-9; the samples keep the
//! limits; URScript passes a syntax check.

mod common;

use std::path::{Path, PathBuf};

use common::{assert_error, repo, rmplan};
use rmplan::export::check_urscript;
use serde_json::Value;

/// The UR5's URDF speed limit (every joint) and the default acceleration limit, 2 × that per second.
const UR5_SPEED: f64 = std::f64::consts::PI;
const UR5_ACCELERATION: f64 = 2.0 * std::f64::consts::PI;
const EXACT: f64 = 1e-9;

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("rmplan-export-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn numbers(v: &Value) -> Vec<f64> {
    v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
}

fn rows(v: &Value) -> Vec<Vec<f64>> {
    v.as_array().unwrap().iter().map(numbers).collect()
}

fn read_json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// Plans the paper task with `extra`, sampled at `rate` Hz and exported in every format into `dir`.
fn plan_and_export(dir: &Path, rate: &str, extra: &[&str]) -> Value {
    let (ur5, scene) = (repo("robots/ur5.urdf"), repo("robots/ur5_paper_scene.json"));
    let out = dir.join("plan.json");
    let files: Vec<(String, String)> = [
        ("joint-trajectory", "jt.yaml"),
        ("moveit", "moveit.yaml"),
        ("urscript", "program.script"),
        ("csv", "samples.csv"),
    ]
    .iter()
    .map(|(format, file)| (format.to_string(), dir.join(file).display().to_string()))
    .collect();
    let mut args: Vec<&str> = extra.to_vec();
    args.extend(["--sample-rate", rate]);
    for (format, file) in &files {
        args.extend(["--export", format, file]);
    }
    let args = common::paper_task(&ur5, &scene, out.to_str().unwrap(), &args);
    let o = rmplan(&args);
    assert!(o.status.success(), "{extra:?}: {}", String::from_utf8_lossy(&o.stderr));
    read_json(&out)
}

/// The samples keep the joint limits at every sample, by their own derivatives and by finite differences.
fn check_samples_keep_the_limits(controller: &Value, rate: f64) {
    let (times, q, v, a) = (
        numbers(&controller["times"]),
        rows(&controller["positions"]),
        rows(&controller["velocities"]),
        rows(&controller["accelerations"]),
    );
    let period = 1.0 / rate;
    assert!((controller["period_s"].as_f64().unwrap() - period).abs() < 1e-15);
    for (k, t) in times.iter().enumerate() {
        assert!((t - k as f64 * period).abs() < 1e-12, "sample {k} at {t}");
        for j in 0..6 {
            assert!(v[k][j].abs() <= UR5_SPEED * (1.0 + EXACT), "sample {k} joint {j}: {} rad/s", v[k][j]);
            assert!(a[k][j].abs() <= UR5_ACCELERATION * (1.0 + EXACT), "sample {k} joint {j}: {} rad/s²", a[k][j]);
        }
    }
    assert_eq!(v[0], vec![0.0; 6], "at rest at the start");
    assert_eq!(*v.last().unwrap(), vec![0.0; 6], "at rest at the end");
    for k in 1..times.len() {
        for (j, (now, before)) in q[k].iter().zip(&q[k - 1]).enumerate() {
            let speed = (now - before).abs() / period;
            assert!(speed <= UR5_SPEED * (1.0 + 1e-6), "between samples {} and {k}, joint {j}: {speed}", k - 1);
        }
    }
    assert!(controller["max_velocity_ratio"].as_f64().unwrap() <= 1.0 + EXACT);
    assert!(controller["max_acceleration_ratio"].as_f64().unwrap() <= 1.0 + EXACT);
}

fn assert_rows_equal(what: &str, got: &[Vec<f64>], expected: &[Vec<f64>]) {
    assert_eq!(got.len(), expected.len(), "{what}: row count");
    for (k, (a, b)) in got.iter().zip(expected).enumerate() {
        assert_eq!(a.len(), b.len());
        for j in 0..a.len() {
            assert!((a[j] - b[j]).abs() <= EXACT, "{what}: row {k} joint {j}: {} against {}", a[j], b[j]);
        }
    }
}

/// Every export of `dir` read back and compared with the plan's controller samples.
fn check_exports(dir: &Path, plan: &Value) {
    let controller = &plan["controller"];
    let (times, positions) = (numbers(&controller["times"]), rows(&controller["positions"]));
    let names: Vec<&str> = plan["joint_names"].as_array().unwrap().iter().map(|n| n.as_str().unwrap()).collect();
    for (file, key) in [("jt.yaml", None), ("moveit.yaml", Some("joint_trajectory"))] {
        let yaml: Value = serde_yaml_ng::from_str(&std::fs::read_to_string(dir.join(file)).unwrap()).unwrap();
        let jt = key.map_or(&yaml, |k| &yaml[k]);
        let joint_names: Vec<&str> =
            jt["joint_names"].as_array().unwrap().iter().map(|n| n.as_str().unwrap()).collect();
        assert_eq!(joint_names, names);
        let points = jt["points"].as_array().unwrap();
        let read: Vec<Vec<f64>> = points.iter().map(|p| numbers(&p["positions"])).collect();
        assert_rows_equal(file, &read, &positions);
        let velocities: Vec<Vec<f64>> = points.iter().map(|p| numbers(&p["velocities"])).collect();
        assert_rows_equal(file, &velocities, &rows(&controller["velocities"]));
        for (p, t) in points.iter().zip(&times) {
            let stamp = &p["time_from_start"];
            let time = stamp["sec"].as_f64().unwrap() + 1e-9 * stamp["nanosec"].as_f64().unwrap();
            assert!((time - t).abs() <= 1e-9, "{file}: {time} against {t}");
        }
    }
    // CSV: a header of names, then time and positions first.
    let csv = std::fs::read_to_string(dir.join("samples.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header[0], "time_s");
    assert_eq!(&header[1..7], names.as_slice());
    let table: Vec<Vec<f64>> = lines.map(|l| l.split(',').map(|v| v.parse().unwrap()).collect()).collect();
    assert_rows_equal("csv", &table.iter().map(|r| r[1..7].to_vec()).collect::<Vec<_>>(), &positions);
    assert_eq!(table.iter().map(|r| r[0]).collect::<Vec<_>>(), times);
    // URScript: one servoj per sample, at the samples' positions.
    let script = std::fs::read_to_string(dir.join("program.script")).unwrap();
    let targets = check_urscript(&script).unwrap();
    assert_rows_equal("urscript", &targets, &positions);
    assert!(script.contains(&format!("t={}", controller["period_s"].as_f64().unwrap())));
}

#[test]
fn controller_rate_samples_and_exports_reproduce_the_plan() {
    for (name, rate, extra) in [
        ("plain", "125", &[][..]),
        ("refined", "500", &["--planner", "clik-rm", "--refine"][..]),
        ("iso", "500", &["--planner", "clik-rm", "--region", "chest", "--payload", "3"][..]),
    ] {
        let dir = scratch(name);
        let plan = plan_and_export(&dir, rate, extra);
        let controller = &plan["controller"];
        let rate: f64 = rate.parse().unwrap();
        check_samples_keep_the_limits(controller, rate);
        check_exports(&dir, &plan);
        // The samples are the same continuous trajectory as the waypoints: same ends, same duration.
        let (positions, samples) = (rows(&plan["positions"]), rows(&controller["positions"]));
        assert_eq!(samples[0], positions[0]);
        assert_eq!(samples.last(), positions.last());
        let (duration, last) = (plan["duration_s"].as_f64().unwrap(), *numbers(&controller["times"]).last().unwrap());
        assert!(last >= duration && last < duration + 1.0 / rate, "{name}: {last} against {duration}");
        // The waypoints carry their velocities and accelerations too, at rest at both ends.
        assert_eq!(rows(&plan["velocities"]).len(), 48);
        assert_eq!(rows(&plan["accelerations"])[0].len(), 6);
        // `rmplan export` of the written plan gives the same files.
        for (format, file) in [("joint-trajectory", "jt.yaml"), ("urscript", "program.script"), ("csv", "samples.csv")]
        {
            let again = dir.join(format!("again-{file}"));
            let plan_file = dir.join("plan.json");
            let args = ["export", "--trajectory", plan_file.to_str().unwrap(), "--format", format];
            let o = rmplan(&[&args[..], &["--out", again.to_str().unwrap()]].concat());
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            assert_eq!(std::fs::read(&again).unwrap(), std::fs::read(dir.join(file)).unwrap(), "{name}: {format}");
        }
        if name == "iso" {
            // The samples keep the permissible speed as the waypoints do: the ISO check exits 0 on them.
            let samples = serde_json::json!({"joint_names": plan["joint_names"], "positions": controller["positions"],
                                             "times": controller["times"]});
            let path = dir.join("samples.json");
            std::fs::write(&path, samples.to_string()).unwrap();
            let args = ["iso15066", "--robot", &repo("robots/ur5.urdf"), "--payload", "3", "--region", "chest"];
            let o = rmplan(&[&args[..], &["--trajectory", path.to_str().unwrap(), "--json"]].concat());
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        }
    }
}

#[test]
fn waypoint_exports_and_bad_requests() {
    let (ur5, scene) = (repo("robots/ur5.urdf"), repo("robots/ur5_paper_scene.json"));
    let dir = scratch("waypoints");
    let out = dir.join("plan.json");
    let o = out.to_str().unwrap();
    let yaml = dir.join("wp.yaml");
    let y = yaml.to_str().unwrap();
    let view = dir.join("view.html");
    let extra = ["--planner", "clik-rm", "--export", "joint-trajectory", y, "--view", view.to_str().unwrap()];
    assert!(rmplan(&common::paper_task(&ur5, &scene, o, &extra)).status.success());
    // plan --view: the view of tests/cli_view.rs, written beside the plan.
    let html = std::fs::read_to_string(&view).unwrap();
    assert!(html.contains("<input") && html.contains("id=\"time\"") && html.len() < 3_000_000);
    // Without --sample-rate: the 48 waypoints, exactly, with their velocities.
    let plan = read_json(&out);
    assert!(plan.get("controller").is_none());
    let jt: Value = serde_yaml_ng::from_str(&std::fs::read_to_string(&yaml).unwrap()).unwrap();
    let points = jt["points"].as_array().unwrap();
    let read: Vec<Vec<f64>> = points.iter().map(|p| numbers(&p["positions"])).collect();
    assert_rows_equal("waypoints", &read, &rows(&plan["positions"]));
    assert_eq!(points[47]["velocities"].as_array().unwrap().len(), 6);

    let script = dir.join("p.script");
    let s = script.to_str().unwrap();
    assert_error(&["export", "--trajectory", o, "--format", "urscript", "--out", s], "--sample-rate");
    assert_error(&["export", "--trajectory", o, "--format", "rosbag", "--out", s], "unknown export format");
    assert_error(&["export", "--trajectory", o, "--format", "csv", "--out", s], ".csv");
    assert_error(&["export", "--trajectory", y, "--format", "csv", "--out", dir.join("x.csv").to_str().unwrap()], "");
    for (extra, needle) in [
        (&["--sample-rate", "0"][..], "--sample-rate must be between"),
        (&["--sample-rate", "nan"][..], "--sample-rate must be between"),
        (&["--sample-rate", "125", "--timing", "trapezoid"][..], "trapezoid"),
        (&["--export", "urscript", s][..], "--sample-rate"),
        (&["--export", "yaml", y][..], "unknown export format"),
        (&["--export", "csv", o][..], ".csv"),
        (&["--export", "joint-trajectory", o][..], ".yaml"),
    ] {
        std::fs::write(&out, "old").unwrap();
        let args = common::paper_task(&ur5, &scene, o, &[&["--planner", "clik-rm"][..], extra].concat());
        assert_error(&args, needle);
        assert_eq!(std::fs::read_to_string(&out).unwrap(), "old", "{extra:?}");
    }
    // URScript drives UR arms: six joints.
    let panda = repo("robots/panda_collision.urdf");
    let args = [
        "plan",
        "--robot",
        &panda,
        "--tip",
        "panda_hand_tcp",
        "--from",
        "C1",
        "--to",
        "C7",
        "--direction",
        "1,0,0",
        "--planner",
        "clik-rm",
        "--sample-rate",
        "125",
        "--out",
        o,
        "--export",
        "urscript",
        s,
    ];
    assert_error(&args, "six-joint");
}
