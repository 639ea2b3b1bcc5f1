//! Jerk-limited timing (issue 17 item 2, `--max-jerk`): the plan keeps the jerk limit, checked independently by
//! differences of its 1 kHz controller samples, next to the same plan at time-optimal timing, which does not;
//! and how much longer it is, as the plan reports it.

mod common;

use common::{assert_error, paper_plan, repo, rmplan};
use serde_json::Value;

const JERK: f64 = 500.0;

fn rows(v: &Value) -> Vec<Vec<f64>> {
    v.as_array().unwrap().iter().map(|r| r.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()).collect()
}

/// The paper task with a fixed iteration budget (the same path every time), sampled at 1 kHz.
fn plan(name: &str, extra: &[&str]) -> Value {
    let (ur5, scene) = (repo("robots/ur5.urdf"), repo("robots/ur5_paper_scene.json"));
    let out = std::env::temp_dir().join(format!("rmplan-jerk-{}-{name}.json", std::process::id()));
    let out_str = out.display().to_string();
    let mut more = vec!["--seed", "1", "--sample-rate", "1000"];
    more.extend_from_slice(extra);
    let o = rmplan(&paper_plan(&ur5, &scene, &out_str, "300", &more));
    assert!(o.status.success(), "{extra:?}: {}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap()
}

/// The largest joint jerk of the controller samples, from differences of their (analytic) accelerations.
fn sampled_jerk(plan: &Value) -> f64 {
    let controller = &plan["controller"];
    let (a, period) = (rows(&controller["accelerations"]), controller["period_s"].as_f64().unwrap());
    a.windows(2).flat_map(|w| (0..6).map(move |j| (w[1][j] - w[0][j]).abs() / period)).fold(0.0, f64::max)
}

#[test]
fn the_jerk_limited_plan_keeps_the_jerk_limit_that_the_time_optimal_one_breaks() {
    let optimal = plan("optimal", &[]);
    let limited = plan("limited", &["--max-jerk", "500"]);
    // Same path, timed two ways.
    assert_eq!(optimal["path_nodes"], limited["path_nodes"]);
    assert!(sampled_jerk(&optimal) > 5.0 * JERK, "time-optimal: {} rad/s³", sampled_jerk(&optimal));
    let jerk = sampled_jerk(&limited);
    assert!(jerk <= JERK * 1.02, "jerk-limited: {jerk} rad/s³ between 1 ms samples");
    let timing = &limited["timing"];
    assert_eq!(timing["method"], "jerk-limited");
    for ratio in ["max_velocity_ratio", "max_acceleration_ratio", "max_jerk_ratio"] {
        assert!(timing[ratio].as_f64().unwrap() <= 1.0 + 1e-9, "{ratio}: {timing}");
    }
    // Some limit binds (the slow-down is no larger than it must be) and the report says what the jerk costs.
    assert!(timing["max_jerk_ratio"].as_f64().unwrap() > 0.95, "{timing}");
    let (duration, reference) =
        (limited["duration_s"].as_f64().unwrap(), timing["time_optimal_duration_s"].as_f64().unwrap());
    assert_eq!(reference, optimal["duration_s"].as_f64().unwrap());
    assert!(duration > reference && duration < 1.3 * reference, "{duration} s against {reference} s");
    assert!(timing["jerk_window_s"].as_f64().unwrap() > 0.0);
    // The waypoints are the jerk-limited motion's: the last one at its end.
    let times = limited["times"].as_array().unwrap();
    assert_eq!(times.last().unwrap().as_f64().unwrap(), duration);
}

#[test]
fn jerk_limits_that_cannot_act_are_refused_in_one_line() {
    let (ur5, scene) = (repo("robots/ur5.urdf"), repo("robots/ur5_paper_scene.json"));
    let out = std::env::temp_dir().join("rmplan-jerk-refused.json").display().to_string();
    let task = |extra: &[&'static str]| -> Vec<String> {
        paper_plan(&ur5, &scene, &out, "10", extra).into_iter().map(String::from).collect()
    };
    for (extra, needle) in [
        (&["--max-jerk", "-5"][..], "--max-jerk must be positive"),
        (&["--max-jerk", "1,2"][..], "--max-jerk takes one value or one per joint (6)"),
        (&["--max-jerk", "100", "--timing", "trapezoid"][..], "leave out --timing trapezoid"),
        (&["--max-jerk", "100", "--region", "hands"][..], "--max-jerk and --region"),
    ] {
        let args = task(extra);
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        assert_error(&args, needle);
    }
}
