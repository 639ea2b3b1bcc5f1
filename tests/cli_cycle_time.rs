//! The cycle-time objective (issue 20): `--objective cycle-time --region R` plans for the shortest duration within
//! the joint limits and R's ISO/TS 15066 permissible speed; its plans keep both at every 1 ms sample.

mod common;

use common::{assert_error, repo, rmplan};
use serde_json::Value;

fn plan(extra: &[&str], out: &str) -> Value {
    let (ur5, scene) = (repo("robots/ur5.urdf"), repo("robots/ur5_paper_scene.json"));
    let base = ["--payload", "3", "--iterations", "600", "--time", "30"];
    let args = common::paper_task(&ur5, &scene, out, &[extra, &base[..]].concat());
    let o = rmplan(&args);
    assert!(o.status.success(), "{extra:?}: {}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_str(&std::fs::read_to_string(out).unwrap()).unwrap()
}

#[test]
fn cycle_time_plans_keep_the_limits_and_report_where_the_limit_binds() {
    let dir = std::env::temp_dir().join(format!("rmplan-cycle-time-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("plan.json").display().to_string();
    for planner in ["rrtstar-rm", "rrtstar", "hybrid"] {
        let p = plan(&["--planner", planner, "--objective", "cycle-time", "--region", "face"], &out);
        let iso = &p["iso15066"];
        let (duration, free) = (p["duration_s"].as_f64().unwrap(), iso["duration_without_limit_s"].as_f64().unwrap());
        assert!(duration >= free - 1e-9, "{planner}: {duration} against {free} without the limit");
        let share = iso["binding_share"].as_f64().unwrap();
        assert!(share > 0.2 && share <= 1.0, "{planner}: the face's limit binds for {share} of the time");
        assert!(iso["worst_ratio"].as_f64().unwrap() <= 1.0);
        assert!(p["timing"]["max_velocity_ratio"].as_f64().unwrap() <= 1.0 + 1e-9);
        assert!(p["timing"]["max_acceleration_ratio"].as_f64().unwrap() <= 1.0 + 1e-9);
        assert!(p.get("refinement").is_none(), "{planner}: a cycle-time plan is not refined for RM");
        // hybrid refines always: for the duration, with the cycle-time objective.
        assert_eq!(p.get("time_refinement").is_some(), planner == "hybrid", "{planner}");
        // The independent check of the plan against the permissible speed exits 0.
        let ur5 = repo("robots/ur5.urdf");
        let args = ["iso15066", "--robot", &ur5, "--payload", "3", "--trajectory", &out, "--region", "face"];
        let o = rmplan(&args);
        assert!(o.status.success(), "{planner}: {}", String::from_utf8_lossy(&o.stderr));
    }
    // Against the RM objective on the same budget and seed: rrtstar-rm's low-RM route (its line seed) is slower.
    let time = plan(&["--objective", "cycle-time", "--region", "face"], &out)["duration_s"].as_f64().unwrap();
    let rm = plan(&["--region", "face"], &out)["duration_s"].as_f64().unwrap();
    assert!(time < rm, "cycle-time {time} s against the RM objective's {rm} s");
    println!("paper task, face, 3 kg: {time:.3} s with the cycle-time objective, {rm:.3} s with the RM objective");
    // Where the limit hardly binds (hands), the path shortened at the plan's own timing beats rrtstar's shortest
    // path (tip path length) on the same budget.
    let time = plan(&["--objective", "cycle-time", "--region", "hands"], &out);
    let baseline = plan(&["--planner", "rrtstar", "--region", "hands"], &out)["duration_s"].as_f64().unwrap();
    let nodes = time["path_nodes"].as_array().unwrap().len();
    let time = time["duration_s"].as_f64().unwrap();
    assert!(time < baseline, "cycle-time {time} s against rrtstar's {baseline} s");
    println!("paper task, hands, 3 kg: {time:.3} s with the cycle-time objective ({nodes} path nodes), rrtstar {baseline:.3} s");
}

#[test]
fn refinement_shortens_a_cycle_time_plan_within_every_limit() {
    let dir = std::env::temp_dir().join(format!("rmplan-cycle-time-refine-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("plan.json").display().to_string();
    for region in ["lower legs", "face"] {
        let args = ["--objective", "cycle-time", "--region", region, "--seed", "2"];
        let plain = plan(&args, &out)["duration_s"].as_f64().unwrap();
        let p = plan(&[&args[..], &["--refine"]].concat(), &out);
        let report = &p["time_refinement"];
        let (before, after) =
            (report["duration_before_s"].as_f64().unwrap(), report["duration_after_s"].as_f64().unwrap());
        let duration = p["duration_s"].as_f64().unwrap();
        // The same iteration budget and seed, so the same routes; each is refined and the fastest chosen, which
        // may be another route than the unrefined plan's, but never slower than that.
        assert!(after < before && report["accepted_steps"].as_u64().unwrap() > 0, "{region}: {report}");
        assert!(duration < plain, "{region}: refined {duration} s against {plain} s");
        assert_eq!(duration, after, "{region}: the plan is timed as the refinement measured it");
        assert!(p.get("refinement").is_none(), "{region}: not refined for RM");
        assert!(p["iso15066"]["worst_ratio"].as_f64().unwrap() <= 1.0);
        assert!(p["timing"]["max_velocity_ratio"].as_f64().unwrap() <= 1.0 + 1e-9);
        assert!(p["timing"]["max_acceleration_ratio"].as_f64().unwrap() <= 1.0 + 1e-9);
        assert!(p["goal_error_m"].as_f64().unwrap() <= 0.005);
        let ur5 = repo("robots/ur5.urdf");
        let check = ["iso15066", "--robot", &ur5, "--payload", "3", "--trajectory", &out, "--region", region];
        let o = rmplan(&check);
        assert!(o.status.success(), "{region}: {}", String::from_utf8_lossy(&o.stderr));
        println!("paper task, {region}, 3 kg, seed 2: {plain:.3} s, refined {after:.3} s");
    }
}

#[test]
fn clik_rm_lowers_rm_along_its_line_for_the_cycle_time_objective() {
    let (ur5, scene) = (repo("robots/ur5.urdf"), repo("robots/ur5_paper_scene.json"));
    let dir = std::env::temp_dir().join(format!("rmplan-cycle-time-clik-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("plan.json").display().to_string();
    let run = |extra: &[&str]| -> Value {
        let base = ["--planner", "clik-rm", "--payload", "3", "--region", "face"];
        let o = rmplan(&common::paper_task(&ur5, &scene, &out, &[&base[..], extra].concat()));
        assert!(o.status.success(), "{extra:?}: {}", String::from_utf8_lossy(&o.stderr));
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap()
    };
    // The RM line (descending RM along x) timed within the face's limit, against the line descending RM along
    // its own direction and shortened at that timing.
    let rm = run(&[]);
    let fast = run(&["--objective", "cycle-time"]);
    let mean = |p: &Value| {
        let v: Vec<f64> = p["iso15066"]["contact_rm"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
        v.iter().sum::<f64>() / v.len() as f64
    };
    let (t_rm, t_fast) = (rm["duration_s"].as_f64().unwrap(), fast["duration_s"].as_f64().unwrap());
    assert!(t_fast < t_rm, "cycle-time {t_fast} s against the RM line's {t_rm} s");
    assert!(mean(&fast) < mean(&rm), "RM along the motion {} against {} kg", mean(&fast), mean(&rm));
    assert!(fast.get("refinement").is_none() && fast.get("time_refinement").is_none());
    let refined = run(&["--objective", "cycle-time", "--refine"]);
    assert!(refined["duration_s"].as_f64().unwrap() < t_fast);
    for p in [&fast, &refined] {
        assert!(p["iso15066"]["worst_ratio"].as_f64().unwrap() <= 1.0);
        assert!(p["timing"]["max_velocity_ratio"].as_f64().unwrap() <= 1.0 + 1e-9);
        assert!(p["timing"]["max_acceleration_ratio"].as_f64().unwrap() <= 1.0 + 1e-9);
    }
    println!(
        "clik-rm, paper task, face, 3 kg: {t_rm:.3} s (RM line), {t_fast:.3} s (cycle-time), {:.3} s (refined)",
        refined["duration_s"].as_f64().unwrap()
    );
}

#[test]
fn the_cycle_time_objective_is_refused_where_it_cannot_act() {
    let (ur5, scene) = (repo("robots/ur5.urdf"), repo("robots/ur5_paper_scene.json"));
    let out = std::env::temp_dir().join(format!("rmplan-cycle-time-bad-{}.json", std::process::id()));
    let o = out.to_str().unwrap();
    for (extra, needle) in [
        (&["--objective", "cycle-time"][..], "needs --region"),
        (
            &["--objective", "cycle-time", "--region", "face", "--refine", "--refine-slowdown", "0.1"][..],
            "only shortens",
        ),
        (&["--objective", "cycle-time", "--region", "face", "--maximize"][..], "no effect"),
        (&["--objective", "path-length", "--planner", "clik-rm"][..], "clik-rm takes cycle-time"),
        (&["--objective", "cycle-time", "--region", "face", "--planner", "dm-rm"][..], "RRT* planners"),
        (&["--objective", "speed"][..], "unknown objective 'speed'"),
        (&["--objective", "cycle-time", "--region", "elbow"][..], "region"),
        (&["--objective", "cycle-time", "--region", "face", "--beta", "0.5"][..], "--beta weighs the RM objective"),
        (&["--objective", "path-length", "--rm-normalization", "paper"][..], "--rm-normalization weighs"),
    ] {
        assert_error(&common::paper_task(&ur5, &scene, o, extra), needle);
    }
    assert!(!out.exists());
}
