//! How far can the refinement's search go? The search of `--refine`'s last stage (`post/cma_search.rs`: CMA-ES over
//! bump amplitudes and a goal ramp, the time-optimally timed cumulative RM as its cost, a duration allowance) run
//! from a plan's waypoints with a budget far beyond the shipped one, for BENCHMARKS.md (issue 17): what a
//! refinement within the allowance could reach at best in that search space.
//!
//! `cargo run --release --example refine_search_bound -- PLAN.json [BUMPS] [GENERATIONS] [ALLOWANCE] [SIGMA]`
//! (defaults 8, 1500, 0.25, 0.01), PLAN.json an unrefined `rmplan plan --out` of the UR5 in the paper scene with
//! RM along x; prints the input's and the best cumulative RM and duration at the full timing.

use nalgebra::Vector3;
use rmplan::planning::context::{Context, ContextSpec};
use rmplan::planning::post::bump_descent::{index_parameters, Costs};
use rmplan::planning::post::cma_search::{search, CmaSearch};
use rmplan::planning::post::goal_projection::GoalProjector;
use rmplan::planning::post::time_optimal;
use rmplan::planning::post::timing::{self, Shape, TimedTrajectory};
use rmplan::{reflected_mass, RmOptions, Workspace};

struct Metric<'c> {
    ctx: &'c Context,
    ws: Workspace,
    limit: f64,
    best: (f64, f64),
}

impl Metric<'_> {
    /// Cumulative RM and duration of `q` timed on the estimate's grid (`full`: the output's), and the waypoints
    /// that collide.
    fn timed(&mut self, q: &[Vec<f64>], full: bool) -> Option<(f64, f64, usize)> {
        let ctx = self.ctx;
        let (curve, shape) = timing::smooth(q, &ctx.lower, &ctx.upper, 0.05, &mut |_| true).ok()?;
        if shape != Shape::CubicSpline {
            return None;
        }
        let n = q.len();
        let timed: TimedTrajectory = if full {
            time_optimal::time_optimal_motion(&curve, shape, &ctx.timing, n, &ctx.lower, &ctx.upper).ok()?.0
        } else {
            time_optimal::time_optimal_estimate(&curve, shape, &ctx.timing, n, &ctx.lower, &ctx.upper).ok()?
        };
        let tip = ctx.model.tip_point();
        let (mut rm, mut invalid) = (0.0, 0);
        for qk in &timed.positions {
            rm += reflected_mass(&ctx.model, &mut self.ws, qk, &Vector3::x(), &tip, &RmOptions::default()).ok()?.value;
            invalid += usize::from(!ctx.is_valid(qk));
        }
        Some((rm, timed.times[n - 1], invalid))
    }
}

impl Costs for Metric<'_> {
    fn estimate(&mut self, q: &[Vec<f64>]) -> Option<f64> {
        let (rm, duration, invalid) = self.timed(q, false)?;
        Some(rm + 1000.0 * (duration / (0.995 * self.limit) - 1.0).max(0.0) + 10.0 * invalid as f64)
    }
    fn accept(&mut self, q: &[Vec<f64>]) -> bool {
        match self.timed(q, true) {
            Some((rm, duration, 0)) if rm < self.best.0 && duration <= self.limit => {
                self.best = (rm, duration);
                true
            }
            _ => false,
        }
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let Some(input) = args.get(1) else {
        eprintln!("usage: refine_search_bound PLAN.json [BUMPS] [GENERATIONS] [ALLOWANCE] [SIGMA]");
        std::process::exit(2);
    };
    let number = |i: usize, default: f64| args.get(i).map_or(default, |s| s.parse().expect("a number"));
    let (bumps, generations) = (number(2, 8.0) as usize, number(3, 1500.0) as usize);
    let (allowance, sigma) = (number(4, 0.25), number(5, 0.01));
    let plan: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(input).expect("a readable plan")).expect("a plan JSON");
    let positions: Vec<Vec<f64>> = serde_json::from_value(plan["positions"].clone()).expect("positions");
    let spec = ContextSpec {
        urdf: "robots/ur5.urdf".into(),
        scene: Some("robots/ur5_paper_scene.json".into()),
        ..Default::default()
    };
    let ctx = Context::load(&spec).expect("the UR5 and the paper scene");
    let mut metric = Metric { ctx: &ctx, ws: Workspace::new(&ctx.model), limit: f64::INFINITY, best: (0.0, 0.0) };
    let (rm, duration, _) = metric.timed(&positions, true).expect("the input times");
    (metric.limit, metric.best) = (duration * (1.0 + allowance), (rm, duration));
    println!("input: {rm:.4} kg, {duration:.4} s");
    // The goal: where the plan's tip ends.
    let goal = {
        let mut ws = Workspace::new(&ctx.model);
        rmplan::kinematics::forward_kinematics(&ctx.model, &mut ws, &positions[positions.len() - 1]);
        rmplan::kinematics::point_position(&ws, &ctx.model.tip_point())
    };
    let mut projector = GoalProjector::new(&ctx.model, goal, 1e-4);
    let mut project = |q: &mut [f64]| projector.project(q);
    let settings = CmaSearch { bumps, generations, sigma, check_every: 25, seed: 1 };
    let started = std::time::Instant::now();
    let kept = search(&positions, &index_parameters(positions.len()), &settings, &mut metric, Some(&mut project));
    let (best_rm, best_duration) = metric.best;
    println!(
        "best: {best_rm:.4} kg ({:+.2}%), {best_duration:.4} s ({:+.1}%), {kept} kept, {:.1} s",
        100.0 * (best_rm / rm - 1.0),
        100.0 * (best_duration / duration - 1.0),
        started.elapsed().as_secs_f64()
    );
}
