//! End-to-end tests of `rmplan rm`, `rmplan iso15066` and `rmplan info`: machine-readable output and the
//! one-line errors with exit code 2.

mod common;

use std::path::PathBuf;

use common::{repo, rmplan, PAPER_START as PAPER_Q};
use serde_json::Value;

fn json_out(args: &[&str]) -> Value {
    let out = rmplan(args);
    assert!(out.status.success(), "rmplan {args:?} failed: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("stdout is one JSON object")
}

/// A one-line error on stderr, nothing on stdout, exit code 2, no panic.
fn assert_error(args: &[&str], needle: &str) {
    assert!(common::assert_error(args, needle).stdout.is_empty());
}

fn temp_file(name: &str, contents: &str) -> PathBuf {
    let path = std::env::temp_dir().join(format!("rmplan-test-{}-{name}", std::process::id()));
    std::fs::write(&path, contents).unwrap();
    path
}

#[test]
fn rm_json_at_the_paper_start() {
    let ur5 = repo("robots/ur5.urdf");
    let v = json_out(&["rm", "--robot", &ur5, "--direction", "2,0,0", "--q", PAPER_Q, "--grad", "--json"]);
    let rm = v["rm"].as_f64().unwrap();
    assert!((rm - 0.4610134577590623).abs() < 1e-9, "matches the Pinocchio fixture: {rm}");
    assert_eq!(v["grad"].as_array().unwrap().len(), 6);
    let tip: Vec<f64> = v["tip_position"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    assert!((tip[0] - 0.149).abs() < 1e-3 && (tip[1] - 0.200).abs() < 1e-3 && (tip[2] - 0.434).abs() < 1e-3);
    assert_eq!(v["joint_names"][0], "shoulder_pan_joint");
    // Without --grad there is no gradient; the `=` form and a leading minus both parse.
    let w = json_out(&["rm", "--robot", &ur5, "--direction=-1,0,0", &format!("--q={PAPER_Q}"), "--json"]);
    assert!(w.get("grad").is_none());
    assert_eq!(w["rm"], v["rm"]);
    let neg = json_out(&["rm", "--robot", &ur5, "--direction", "-1,0,0", "--q", "-0.5,1.2,-1,0.3,0.2,0", "--json"]);
    assert!(neg["rm"].as_f64().unwrap() > 0.0);
}

#[test]
fn rm_at_a_link_point_and_worst_case() {
    let ur5 = repo("robots/ur5.urdf");
    let base = ["rm", "--robot", &ur5, "--direction", "1,0,0", "--q", PAPER_Q, "--json"];
    let tip = json_out(&base);
    let mut args = base.to_vec();
    args.extend(["--link", "forearm_link", "--point", "-0.2,0,0.02", "--worst-case"]);
    let elbow = json_out(&args);
    assert_ne!(elbow["rm"], tip["rm"]);
    let worst = elbow["worst_case"]["rm"].as_f64().unwrap();
    assert!(worst >= elbow["rm"].as_f64().unwrap());
}

#[test]
fn rm_along_a_trajectory() {
    let ur5 = repo("robots/ur5.urdf");
    let names =
        r#"["shoulder_pan_joint","shoulder_lift_joint","elbow_joint","wrist_1_joint","wrist_2_joint","wrist_3_joint"]"#;
    let file = temp_file(
        "traj.json",
        &format!(
            r#"{{"joint_names": {names}, "positions": [[1.383,-0.933,-1.989,-1.790,1.571,-0.188],[0.5,-1.0,-1.5,-1.5,1.5,0.0]]}}"#
        ),
    );
    let v =
        json_out(&["rm", "--robot", &ur5, "--direction", "1,0,0", "--trajectory", file.to_str().unwrap(), "--json"]);
    let rm: Vec<f64> = v["rm"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    assert_eq!(rm.len(), 2);
    assert!((rm[0] - 0.4610134577590623).abs() < 1e-9);
    assert!((v["cumulative_rm"].as_f64().unwrap() - (rm[0] + rm[1])).abs() < 1e-12);
    assert!((v["mean_rm"].as_f64().unwrap() - (rm[0] + rm[1]) / 2.0).abs() < 1e-12);
    assert_eq!(v["max_rm"].as_f64().unwrap(), rm[0].max(rm[1]));

    let wrong_joints = temp_file("traj-bad.json", r#"{"joint_names": ["a"], "positions": [[0.0]]}"#);
    assert_error(
        &["rm", "--robot", &ur5, "--direction", "1,0,0", "--trajectory", wrong_joints.to_str().unwrap()],
        "do not match",
    );
    let short_row = temp_file("traj-short.json", &format!(r#"{{"joint_names": {names}, "positions": [[0.0, 1.0]]}}"#));
    assert_error(
        &["rm", "--robot", &ur5, "--direction", "1,0,0", "--trajectory", short_row.to_str().unwrap()],
        "waypoint 0",
    );
    let garbage = temp_file("traj-garbage.json", "{not json");
    assert_error(
        &["rm", "--robot", &ur5, "--direction", "1,0,0", "--trajectory", garbage.to_str().unwrap()],
        "not a trajectory",
    );
}

#[test]
fn bad_inputs_give_one_line_errors() {
    let ur5 = repo("robots/ur5.urdf");
    let rm = |dir: &str, q: &str| {
        vec!["rm".to_string(), "--robot".into(), ur5.clone(), "--direction".into(), dir.into(), "--q".into(), q.into()]
    };
    let run = |v: Vec<String>, needle: &str| assert_error(&v.iter().map(String::as_str).collect::<Vec<_>>(), needle);
    run(rm("0,0,0", PAPER_Q), "direction");
    run(rm("nan,0,1", PAPER_Q), "direction");
    run(rm("inf,0,1", PAPER_Q), "direction");
    run(rm("1,0", PAPER_Q), "3 comma-separated");
    run(rm("1,0,0", "0,0,0"), "expected 6 joint values, got 3");
    run(rm("1,0,0", "0,0,0,0,0,0,0"), "expected 6 joint values, got 7");
    run(rm("1,0,0", "0,nan,0,0,0,0"), "not a finite number");
    run(rm("1,0,0", "0,x,0,0,0,0"), "not a number");

    assert_error(
        &["rm", "--robot", &ur5, "--tip", "hand", "--direction", "1,0,0", "--q", PAPER_Q],
        "unknown link 'hand'",
    );
    assert_error(
        &["rm", "--robot", &ur5, "--base", "nope", "--direction", "1,0,0", "--q", PAPER_Q],
        "unknown link 'nope'",
    );
    assert_error(
        &["rm", "--robot", &ur5, "--link", "nope", "--direction", "1,0,0", "--q", PAPER_Q],
        "unknown link 'nope'",
    );
    assert_error(&["rm", "--robot", "/nonexistent.urdf", "--direction", "1,0,0", "--q", PAPER_Q], "cannot read URDF");
    let malformed = temp_file("malformed.urdf", "<robot name='x'><link name='a'>");
    assert_error(&["rm", "--robot", malformed.to_str().unwrap(), "--direction", "1,0,0", "--q", "0"], "malformed URDF");
    let massless = std::fs::read_to_string(&ur5).unwrap().replace("<mass value=", "<mass value=\"0\" old=");
    let massless = temp_file("massless.urdf", &massless);
    assert_error(&["rm", "--robot", massless.to_str().unwrap(), "--direction", "1,0,0", "--q", PAPER_Q], "no mass");
    let panda = repo("robots/panda.urdf");
    assert_error(
        &["rm", "--robot", &panda, "--direction", "1,0,0", "--q", "0,0,0,-1,0,1,0"],
        "name the tip link with --tip",
    );
    assert_error(&["rm", "--robot", &ur5, "--direction", "1,0,0"], "--q");
    assert_error(&["rm", "--robot", &ur5, "--direction", "1,0,0", "--q", PAPER_Q, "--cap", "-1"], "cap");
    assert_error(&["frobnicate"], "unrecognized subcommand");
}

#[test]
fn panda_with_explicit_tip() {
    let panda = repo("robots/panda.urdf");
    let q = "0,-0.785,0,-2.356,0,1.571,0.785";
    let v = json_out(&["rm", "--robot", &panda, "--tip", "panda_hand_tcp", "--direction", "1,0,0", "--q", q, "--json"]);
    assert!((v["rm"].as_f64().unwrap() - 0.9599888733008325).abs() < 1e-9, "Pinocchio fixture value");
    let info = json_out(&["info", "--robot", &panda, "--tip", "panda_hand_tcp", "--json"]);
    assert_eq!(info["dof"], 7);
    // Fingers are locked and carried by the hand: every link but the fixed link0 moves.
    assert!((info["moving_mass_kg"].as_f64().unwrap() - 16.822132).abs() < 1e-9);
}

#[test]
fn iso15066_speed_limits() {
    let ur5 = repo("robots/ur5.urdf");
    let v = json_out(&["iso15066", "--robot", &ur5, "--q", PAPER_Q, "--direction", "1,0,0", "--json"]);
    let rm = v["rm"].as_f64().unwrap();
    let regions = v["regions"].as_array().unwrap();
    assert_eq!(regions.len(), 12);
    let hand = regions.iter().find(|r| r["region"] == "hands and fingers").unwrap();
    let mu = 1.0 / (1.0 / 0.6 + 1.0 / rm);
    let expected = 280.0 / (mu * 75_000.0f64).sqrt();
    assert!((hand["max_speed_m_s"].as_f64().unwrap() - expected).abs() < 1e-12);
    // Default direction is the worst case, which allows no higher speed than any fixed direction.
    let w = json_out(&["iso15066", "--robot", &ur5, "--q", PAPER_Q, "--json"]);
    assert_eq!(w["worst_case_direction"], true);
    assert!(w["rm"].as_f64().unwrap() >= rm);
    assert!(w["regions"][9]["max_speed_m_s"].as_f64().unwrap() <= hand["max_speed_m_s"].as_f64().unwrap());
    assert_error(&["iso15066", "--robot", &ur5, "--q", "1,2"], "expected 6 joint values");
}
