//! The one start choice of every planner: candidate configurations for a start position, and the candidate a
//! plan starts from. The C++ session plans from the configuration chosen here.

use nalgebra::Vector3;

use crate::clik::{self, ClikSettings, ClikWorkspace};
use crate::error::{Error, Result};
use crate::planning::context::Context;
use crate::planning::task::Start;
use crate::robot::RobotModel;

/// IK solutions tried as the start of a plan from a tip position.
pub const START_CANDIDATES: usize = 16;
/// CLIK runs (from the neutral configuration, then from pseudo-random ones) before a start position is given up.
pub const START_ATTEMPTS: usize = 400;

fn lcg(state: &mut u64) -> f64 {
    *state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    (*state >> 11) as f64 / (1u64 << 53) as f64
}

/// The configurations a plan may start from: the given one (checked), or valid IK solutions of a start position
/// (within the limits and collision-free in `ctx`). A start position is "unreachable" only when CLIK reaches it
/// from none of [`START_ATTEMPTS`] configurations; when it reaches it but every solution collides or leaves the
/// limits, the error says so.
pub fn candidates(ctx: &Context, start: &Start) -> Result<Vec<Vec<f64>>> {
    let model = &*ctx.model;
    match start {
        Start::Configuration(q) => {
            model.check_configuration(q)?;
            if !model.within_limits(q) {
                return Err(Error::Invalid("start configuration is outside the joint limits".into()));
            }
            Ok(vec![q.clone()])
        }
        Start::TipPosition(p) => {
            let mut last_refusal = None;
            let mut failure = None;
            let search = start_candidates(model, p, START_CANDIDATES, START_ATTEMPTS, &mut |q| match refusal(ctx, q) {
                Ok(None) => true,
                Ok(Some(why)) => {
                    last_refusal = Some(why);
                    false
                }
                Err(e) => {
                    failure.get_or_insert(e);
                    false
                }
            });
            if let Some(e) = failure {
                return Err(e);
            }
            let where_ = format!("({:.4}, {:.4}, {:.4})", p.x, p.y, p.z);
            match (search.found.is_empty(), last_refusal) {
                (false, _) => Ok(search.found),
                (true, Some(why)) => Err(Error::Invalid(format!(
                    "no collision-free IK solution for the start position {where_} found in {} attempts ({} \
                     solutions, the last one {why})",
                    search.attempts, search.solutions
                ))),
                (true, None) => Err(Error::Invalid(format!(
                    "start position {where_} is unreachable: out of the arm's reach (CLIK converged from none of \
                     {} configurations across the joint limits)",
                    search.attempts
                ))),
            }
        }
    }
}

/// What [`start_candidates`] found: the accepted solutions, and how many CLIK runs and solutions it took.
pub struct CandidateSearch {
    pub found: Vec<Vec<f64>>,
    pub attempts: usize,
    pub solutions: usize,
}

/// Candidate start configurations for a tip position, in a fixed order that does not depend on the plan's seed:
/// plain CLIK from the neutral configuration, then from deterministic pseudo-random ones within the limits, each
/// with whole turns of its revolute joints folded towards zero; up to `count` distinct solutions that `accept`
/// takes, in at most `attempts` CLIK runs.
pub fn start_candidates(
    model: &RobotModel,
    target: &Vector3<f64>,
    count: usize,
    attempts: usize,
    accept: &mut dyn FnMut(&[f64]) -> bool,
) -> CandidateSearch {
    let settings = ClikSettings::new(model);
    let mut buffers = ClikWorkspace::new(model);
    let mut q = vec![0.0; model.dof()];
    let mut state = 0x9e37_79b9_7f4a_7c15;
    let mut start = model.neutral_configuration();
    let mut search = CandidateSearch { found: Vec::new(), attempts: 0, solutions: 0 };
    while search.attempts < attempts && search.found.len() < count {
        search.attempts += 1;
        if clik::solve(model, &mut buffers, &start, target, &settings, &mut q).is_some() {
            model.fold_turns(&mut q);
            search.solutions += 1;
            let distinct = search.found.iter().all(|f| f.iter().zip(&q).any(|(a, b)| (a - b).abs() > 1e-3));
            if distinct && accept(&q) {
                search.found.push(q.clone());
            }
        }
        for (v, j) in start.iter_mut().zip(model.joints()) {
            let (lo, hi) = (j.lower.max(-std::f64::consts::PI), j.upper.min(std::f64::consts::PI));
            *v = lo + (hi - lo) * lcg(&mut state);
        }
    }
    search
}

/// Why a configuration cannot be a start (or a joint goal), `None` where it can.
pub(crate) fn refusal(ctx: &Context, q: &[f64]) -> Result<Option<String>> {
    if !ctx.model.within_limits(q) {
        return Ok(Some("is outside the joint limits".into()));
    }
    // The world names self-contacts "itself (...)".
    Ok(ctx.world.contact(q)?.map(|name| match name.starts_with("itself") {
        true => format!("collides with {name}"),
        false => format!("collides with '{name}'"),
    }))
}

/// The start among `candidates`: valid (within the limits, collision-free) and, among several, the IK branch that
/// reaches the goal by the shortest collision-free joint motion (plain CLIK from it), so the planner does not
/// begin on a branch that the obstacles cut off from the goal; candidates that are not `preferred` come last.
/// Deterministic: the same for every seed.
pub fn choose_start<'a>(
    ctx: &Context,
    candidates: &'a [Vec<f64>],
    goal: &Vector3<f64>,
    preferred: &dyn Fn(&[f64]) -> bool,
) -> Result<&'a [f64]> {
    Ok(rank_starts(ctx, candidates, goal, preferred)?[0])
}

/// Every valid candidate, best first by [`choose_start`]'s order (ties keep the candidates' order); an error
/// where none is valid.
pub fn rank_starts<'a>(
    ctx: &Context,
    candidates: &'a [Vec<f64>],
    goal: &Vector3<f64>,
    preferred: &dyn Fn(&[f64]) -> bool,
) -> Result<Vec<&'a [f64]>> {
    let model = &*ctx.model;
    let clik_settings = ClikSettings::new(model);
    let mut buffers = ClikWorkspace::new(model);
    let mut reached = vec![0.0; model.dof()];
    let mut motion = Vec::new();
    let mut ranked: Vec<(f64, &Vec<f64>)> = Vec::new();
    let mut problem = String::new();
    for q in candidates {
        if let Some(why) = refusal(ctx, q)? {
            problem = why;
            continue;
        }
        let mut score = if preferred(q) { 0.0 } else { 1e9 };
        if candidates.len() > 1 {
            score += match clik::solve(model, &mut buffers, q, goal, &clik_settings, &mut reached) {
                Some(_) => {
                    let blocked = ctx.world.motion_contact(q, &reached, &mut motion)?.is_some();
                    model.joint_distance(q, &reached) + if blocked { 1e3 } else { 0.0 }
                }
                None => 1e6,
            };
        }
        ranked.push((score, q));
    }
    // Stable: the first of equal scores stays first.
    ranked.sort_by(|a, b| a.0.total_cmp(&b.0));
    match (ranked.is_empty(), candidates.len()) {
        (false, _) => Ok(ranked.into_iter().map(|(_, q)| q.as_slice()).collect()),
        (true, 1) => Err(Error::Invalid(format!("start configuration {problem}"))),
        (true, count) => Err(Error::Invalid(format!(
            "none of the {count} IK solutions for the start position is valid (the last {problem})"
        ))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planning::context::ContextSpec;
    use crate::planning::task::{iso_cube_point, PAPER_GOAL, PAPER_START};

    fn paper_context() -> Context {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let spec = ContextSpec {
            urdf: root.join("robots/ur5.urdf"),
            scene: Some(root.join("robots/ur5_paper_scene.json")),
            ..ContextSpec::default()
        };
        Context::load(&spec).unwrap()
    }

    #[test]
    fn a_given_start_is_checked_and_kept() {
        let ctx = paper_context();
        let goal = Vector3::from(PAPER_GOAL);
        let given = candidates(&ctx, &Start::Configuration(PAPER_START.to_vec())).unwrap();
        assert_eq!(choose_start(&ctx, &given, &goal, &|_| true).unwrap(), PAPER_START.as_slice());
        let outside = candidates(&ctx, &Start::Configuration(vec![0.0, -1.0, 4.0, 0.0, 0.0, 0.0]));
        assert!(outside.unwrap_err().to_string().contains("outside the joint limits"));
        let in_table = [vec![0.0, 0.6, 0.0, 0.0, 0.0, 0.0]];
        let refused = choose_start(&ctx, &in_table, &goal, &|_| true).unwrap_err().to_string();
        assert_eq!(refused, "start configuration collides with 'table'");
    }

    #[test]
    fn among_ik_solutions_the_start_is_valid_preferred_and_the_same_every_time() {
        let ctx = paper_context();
        let (from, goal) = (iso_cube_point("C1").unwrap(), iso_cube_point("C7").unwrap());
        let found = candidates(&ctx, &Start::TipPosition(from)).unwrap();
        assert!(found.len() > 1 && found.iter().all(|q| ctx.model.within_limits(q)));
        let chosen = choose_start(&ctx, &found, &goal, &|_| true).unwrap();
        assert!(ctx.is_valid(chosen));
        assert_eq!(choose_start(&ctx, &found, &goal, &|_| true).unwrap(), chosen);
        // A preference wins over the reach: only the last candidate is preferred.
        let last = found.last().unwrap().clone();
        if ctx.is_valid(&last) {
            assert_eq!(choose_start(&ctx, &found, &goal, &|q| q == last.as_slice()).unwrap(), last.as_slice());
        }
        // The ranking: every valid candidate once, the chosen first, preferred ones before the others.
        let ranked = rank_starts(&ctx, &found, &goal, &|_| true).unwrap();
        assert_eq!(ranked[0], chosen);
        assert_eq!(ranked.len(), found.iter().filter(|q| ctx.is_valid(q)).count());
        let preferred = |q: &[f64]| q != chosen;
        let reordered = rank_starts(&ctx, &found, &goal, &preferred).unwrap();
        assert_eq!(*reordered.last().unwrap(), chosen, "the one candidate not preferred comes last");
        let unreachable = candidates(&ctx, &Start::TipPosition(Vector3::new(3.0, 0.0, 0.2)));
        assert!(unreachable.unwrap_err().to_string().contains("unreachable: out of the arm's reach"));
        // Inside the table: reachable, but every solution collides.
        let in_table = candidates(&ctx, &Start::TipPosition(Vector3::new(0.4, 0.0, -0.05))).unwrap_err().to_string();
        assert!(in_table.starts_with("no collision-free IK solution for the start position"), "{in_table}");
        assert!(in_table.contains("collides with 'table'"), "{in_table}");
    }
}
