//! `rmplan plan --planner clik-rm`: the straight-line CLIK baseline with nullspace RM descent.

mod common;

use common::{assert_error, paper_task, repo, rmplan};

/// The paper task with clik-rm in `scene` (default: the paper scene), writing to `out`.
fn clik_rm_task<'a>(ur5: &'a str, scene: &'a str, out: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut args = paper_task(ur5, scene, out, &["--planner", "clik-rm"]);
    args.extend_from_slice(extra);
    args
}

fn plan(extra: &[&str], out: &str) -> std::process::Output {
    let (ur5, scene) = (repo("robots/ur5.urdf"), repo("robots/ur5_paper_scene.json"));
    rmplan(&clik_rm_task(&ur5, &scene, out, extra))
}

fn read(out: &str) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out).unwrap()).unwrap()
}

#[test]
fn clik_rm_follows_the_line_lowers_and_raises_rm_and_reports_collisions() {
    let dir = std::env::temp_dir().join(format!("rmplan-clik-rm-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (min, max) = (dir.join("min.json").display().to_string(), dir.join("max.json").display().to_string());
    assert!(plan(&[], &min).status.success());
    assert!(plan(&["--maximize"], &max).status.success());
    let (a, b) = (read(&min), read(&max));
    assert_eq!(a["planner"], "clik-rm");
    assert!(a["goal_error_m"].as_f64().unwrap() < 1e-3);
    assert!(b["cumulative_rm"].as_f64().unwrap() > 3.0 * a["cumulative_rm"].as_f64().unwrap());
    // The tip stays on the straight line (within the spline's smoothing).
    let tips = a["tip_positions"].as_array().unwrap();
    let p = |v: &serde_json::Value| {
        nalgebra::Vector3::new(v[0].as_f64().unwrap(), v[1].as_f64().unwrap(), v[2].as_f64().unwrap())
    };
    let (start, goal) = (p(&tips[0]), nalgebra::Vector3::new(0.55, 0.0, 0.234));
    let axis = (goal - start).normalize();
    for t in tips {
        let d = p(t) - start;
        assert!((d - axis * d.dot(&axis)).norm() < 0.01, "tip {:.3} m off the line", (d - axis * d.dot(&axis)).norm());
    }
    // An obstacle on the line is an error, not a plan through it.
    let scene = dir.join("wall.json");
    std::fs::write(
        &scene,
        r#"{"objects": [{"name": "wall", "shape": "box", "size": [0.02, 0.6, 0.6], "position": [0.40, 0.1, 0.33]}]}"#,
    )
    .unwrap();
    let out = dir.join("wall-out.json").display().to_string();
    let ur5 = repo("robots/ur5.urdf");
    let scene = scene.display().to_string();
    assert_error(&clik_rm_task(&ur5, &scene, &out, &[]), "collides with");
    let paper_scene = repo("robots/ur5_paper_scene.json");
    assert_error(&clik_rm_task(&ur5, &paper_scene, &out, &["--beta", "0.5"]), "--beta");
    assert_error(&clik_rm_task(&ur5, &paper_scene, &out, &["--seed", "3"]), "--seed");
}

/// `--refine-slowdown`: the refinement's allowance of extra time at time-optimal timing is the user's to set. The
/// clik-rm line is the fastest of the paths near it, so with no allowance the refinement keeps it; with more, the
/// refined plan is slower, within the allowance, and lower in RM.
#[test]
fn the_refinement_stays_within_the_time_it_is_allowed() {
    let dir = std::env::temp_dir().join(format!("rmplan-clik-rm-slowdown-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = |name: &str| dir.join(name).display().to_string();
    let (plain, none, some) = (out("plain.json"), out("none.json"), out("some.json"));
    assert!(plan(&[], &plain).status.success());
    assert!(plan(&["--refine", "--refine-slowdown", "0"], &none).status.success());
    assert!(plan(&["--refine", "--refine-slowdown", "0.1"], &some).status.success());
    let (p, n, s) = (read(&plain), read(&none), read(&some));
    let value = |v: &serde_json::Value, key: &str| v[key].as_f64().unwrap();
    let duration = value(&p, "duration_s");
    assert!(value(&n, "duration_s") <= duration * (1.0 + 1e-9), "{} > {duration}", value(&n, "duration_s"));
    assert!(value(&n, "cumulative_rm") <= value(&p, "cumulative_rm") + 1e-9);
    assert!(value(&s, "duration_s") <= 1.1 * duration + 1e-9 && value(&s, "duration_s") > duration);
    assert!(
        value(&s, "cumulative_rm") < value(&p, "cumulative_rm") - 0.05,
        "{} vs {}",
        s["cumulative_rm"],
        p["cumulative_rm"]
    );
    let (ur5, scene) = (repo("robots/ur5.urdf"), repo("robots/ur5_paper_scene.json"));
    assert_error(&clik_rm_task(&ur5, &scene, &out("x.json"), &["--refine-slowdown", "0.1"]), "a setting of --refine");
    assert_error(
        &clik_rm_task(&ur5, &scene, &out("x.json"), &["--refine", "--refine-slowdown=-1"]),
        "--refine-slowdown must be",
    );
}
