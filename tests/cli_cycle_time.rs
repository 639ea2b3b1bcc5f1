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
fn the_cycle_time_objective_is_refused_where_it_cannot_act() {
    let (ur5, scene) = (repo("robots/ur5.urdf"), repo("robots/ur5_paper_scene.json"));
    let out = std::env::temp_dir().join(format!("rmplan-cycle-time-bad-{}.json", std::process::id()));
    let o = out.to_str().unwrap();
    for (extra, needle) in [
        (&["--objective", "cycle-time"][..], "needs --region"),
        (&["--objective", "cycle-time", "--region", "face", "--refine"][..], "--refine lowers RM"),
        (&["--objective", "cycle-time", "--region", "face", "--maximize"][..], "no effect"),
        (&["--objective", "cycle-time", "--region", "face", "--planner", "clik-rm"][..], "RRT* planners"),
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
