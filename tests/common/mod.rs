//! Helpers shared by the command-line tests.
#![allow(dead_code)] // each test crate uses its own subset

use std::process::{Command, Output};

/// The paper task's start configuration.
pub const PAPER_START: &str = "1.383,-0.933,-1.989,-1.790,1.571,-0.188";

/// A path in the repository.
pub fn repo(path: &str) -> String {
    format!("{}/{path}", env!("CARGO_MANIFEST_DIR"))
}

/// Run the built `rmplan` binary.
pub fn rmplan(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_rmplan")).args(args).output().expect("run rmplan")
}

/// A one-line error on stderr containing `needle`, exit code 2, no panic.
pub fn assert_error(args: &[&str], needle: &str) -> Output {
    let o = rmplan(args);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "rmplan {args:?}: {stderr}");
    assert_eq!(stderr.trim_end().lines().count(), 1, "one line expected: {stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(stderr.contains(needle), "expected '{needle}' in: {stderr}");
    o
}

/// `rmplan plan` on the paper task (start, goal tip (0.55, 0, 0.234), RM along x) in `scene`, writing to `out`, with
/// the planner's default budget; `extra` is appended. The start sits at 4, the goal at 6.
pub fn paper_task<'a>(ur5: &'a str, scene: &'a str, out: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut args = vec![
        "plan",
        "--robot",
        ur5,
        "--start",
        PAPER_START,
        "--goal-position",
        "0.55,0.0,0.234",
        "--direction",
        "1,0,0",
        "--scene",
        scene,
        "--out",
        out,
    ];
    args.extend_from_slice(extra);
    args
}

/// [`paper_task`] with an iteration budget (and 30 s at most). Values sit at fixed positions: the start at 4, the
/// goal at 6, the iterations at 12, the time at 14.
pub fn paper_plan<'a>(
    ur5: &'a str,
    scene: &'a str,
    out: &'a str,
    iterations: &'a str,
    extra: &[&'a str],
) -> Vec<&'a str> {
    let mut args = paper_task(ur5, scene, out, &[]);
    args.splice(11..11, ["--iterations", iterations, "--time", "30"]);
    args.extend_from_slice(extra);
    args
}
