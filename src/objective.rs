//! The reflected-mass motion cost (paper Eq. 10) in an additive form that RRT* can rewire with, and the
//! per-state cache that keeps it cheap.
//!
//! # Cost of a motion `a → b`
//! `c(a, b) = d(a, b) · (β + (1 − β) · ½ (r(a) + r(b)))` with
//! * `d = |x_b − x_a| + w_q |q_b − q_a|`: the distance travelled by the point (chord of the tip path) plus a small
//!   joint-space term (`w_q`, m/rad, default 0.05) so that pure nullspace reconfigurations are not free;
//!   `w_q = 0` is the paper's pure Cartesian distance.
//! * `r(q) = max(0, x(q) − x₀) / s`, with `x = m_u` (kg) when minimising and `x = 1/m_u = uᵀΛ_v⁻¹u` (the
//!   directional mobility, 1/kg) when maximising: lowering the mobility raises the RM, and it stays finite at
//!   singularities, where it tends to 0.
//!
//! This is `β · distance + (1 − β) · ∫ r dℓ` by the trapezoidal rule: the paper's "average RM so far" times the
//! distance so far, which is additive (a sum over edges) where the average itself is not. The state cost
//! `β + (1 − β) r(q)` is therefore a cost *per metre* of (weighted) travel.
//!
//! # Along the motion
//! A motion longer than the objective's motion resolution (joint travel, default 0.2 rad) is cut into equal
//! pieces of the straight joint motion (at most 8), and the rule above is summed over the pieces, RM evaluated at
//! every cut: a long edge whose two ends have low RM is no longer cheap when it sweeps through high RM (OMPL's
//! `StateCostIntegralObjective` with motion-cost interpolation does the same). The ends come from the per-state
//! cache, the cuts are evaluated afresh. 0.2 rad because RM is smooth: over 800 random UR5 motions of 0.5–4 rad,
//! the trapezoid on 0.2 rad pieces was within 3% of an 800-piece integral for 95% of them (ends only: 28–246%;
//! `python/bench/rm_integral_accuracy.py`); the motion-check resolution (0.02 rad) is set by thin obstacles, not by
//! RM, and would cost 10× the evaluations.
//!
//! # Normalisation `x₀`, `s`
//! With the paper's plain `r = m_u / 1 kg` the RM term hardly moves the cost: the UR5's RM along x spans about
//! 0.42–1.2 kg on typical tasks, so at β = 0.5 the cost per metre varies by ±20% at most. The default
//! ([`RmNormalization::estimate`]) measures the robot itself: `x₀` is the 1st percentile of `x` over
//! configurations drawn uniformly within the joint limits (about the lowest RM — or mobility — the robot can
//! have along `u`) and `s` the median minus `x₀`, so `r ≈ 0` at the best the robot can do and `r ≈ 1` at a
//! typical configuration: the cost per metre then spans `β` to about `1`. `x₀ = 0`, `s = 1` is the paper's
//! normalisation ([`RmNormalization::PAPER`]).

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use nalgebra::Vector3;

use crate::error::{Error, Result};
use crate::kinematics::point_position;
use crate::reflected_mass::{reflected_mass, RmOptions};
use crate::robot::{BodyPoint, RobotModel};
use crate::workspace::Workspace;

/// Minimise or maximise RM.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RmSense {
    Minimize,
    Maximize,
}

/// Settings of the RM objective.
#[derive(Clone, Debug)]
pub struct ObjectiveSettings {
    /// Unit collision direction in base axes.
    pub direction: Vector3<f64>,
    /// Weight of the distance term (default 0.2, paper 0.5); 1 is pure path length.
    pub beta: f64,
    pub sense: RmSense,
    /// Where RM is evaluated (default: the tip).
    pub point: BodyPoint,
    /// Joint-space weight `w_q` of the travelled distance (m/rad).
    pub joint_weight: f64,
    /// How RM becomes the dimensionless term `r`; `None`: [`RmNormalization::estimate`] when the objective is
    /// made.
    pub normalization: Option<RmNormalization>,
    pub rm_options: RmOptions,
    /// Joint travel (rad) between RM evaluations along a motion (module notes); infinity: the two ends only.
    pub motion_resolution: f64,
}

/// `r = max(0, x − offset) / scale`, `x` = RM (kg) when minimising, mobility 1/RM (1/kg) when maximising.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RmNormalization {
    pub offset: f64,
    pub scale: f64,
}

impl RmNormalization {
    /// The paper's: `r = m_u / 1 kg` (maximising: `r = 1 kg / m_u`).
    pub const PAPER: RmNormalization = RmNormalization { offset: 0.0, scale: 1.0 };

    /// From the robot: `offset` = 1st percentile and `scale` = median − 1st percentile of `x` over 2000
    /// configurations drawn uniformly within the joint limits (continuous joints within ±π) with a fixed seed.
    /// Deterministic; about 2 ms.
    pub fn estimate(
        model: &RobotModel,
        direction: &Vector3<f64>,
        point: &BodyPoint,
        sense: RmSense,
        options: &RmOptions,
    ) -> Result<RmNormalization> {
        const SAMPLES: usize = 2000;
        let mut ws = Workspace::new(model);
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut uniform = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut q = vec![0.0; model.dof()];
        let mut values = Vec::with_capacity(SAMPLES);
        for _ in 0..SAMPLES {
            for (v, j) in q.iter_mut().zip(model.joints()) {
                let (lo, hi) = (j.lower.max(-std::f64::consts::PI), j.upper.min(std::f64::consts::PI));
                *v = lo + (hi - lo) * uniform();
            }
            if let Ok(rm) = reflected_mass(model, &mut ws, &q, direction, point, options) {
                values.push(term_quantity(rm.value, sense));
            }
        }
        values.sort_by(f64::total_cmp);
        let at = |p: f64| values[((values.len() - 1) as f64 * p).round() as usize];
        if values.len() < SAMPLES / 2 {
            return Err(Error::Invalid("cannot estimate the RM range: the model fails at most configurations".into()));
        }
        let (offset, median) = (at(0.01), at(0.5));
        let scale = median - offset;
        if !(offset.is_finite() && scale.is_finite() && scale > 0.0) {
            return Err(Error::Invalid(format!(
                "cannot estimate the RM range: RM along the direction hardly varies (median {median})"
            )));
        }
        Ok(RmNormalization { offset, scale })
    }

    /// `r` for an RM value.
    pub fn term(&self, rm: f64, sense: RmSense) -> f64 {
        (term_quantity(rm, sense) - self.offset).max(0.0) / self.scale
    }

    fn validate(&self) -> Result<()> {
        if self.offset.is_finite() && self.offset >= 0.0 && self.scale.is_finite() && self.scale > 0.0 {
            Ok(())
        } else {
            Err(Error::Invalid(format!(
                "RM normalisation needs offset >= 0 and scale > 0, got {} and {}",
                self.offset, self.scale
            )))
        }
    }
}

/// The quantity the cost lowers: RM when minimising, mobility 1/RM when maximising.
fn term_quantity(rm: f64, sense: RmSense) -> f64 {
    match sense {
        RmSense::Minimize => rm,
        RmSense::Maximize => 1.0 / rm,
    }
}

impl ObjectiveSettings {
    /// 0.2: with the normalised RM term, the RM objective alone lowered (raised, when maximising) cumulative RM
    /// more at 0.2 than at the paper's 0.5 on the held-out tasks, and so did RRT*-RM (BENCHMARKS.md, issue 6).
    /// The paper's setting is beta 0.5 with [`RmNormalization::PAPER`].
    pub const DEFAULT_BETA: f64 = 0.2;
    pub const DEFAULT_JOINT_WEIGHT: f64 = 0.05;
    pub const DEFAULT_MOTION_RESOLUTION: f64 = 0.2;

    pub fn new(model: &RobotModel, direction: Vector3<f64>) -> ObjectiveSettings {
        ObjectiveSettings {
            direction,
            beta: Self::DEFAULT_BETA,
            sense: RmSense::Minimize,
            point: model.tip_point(),
            joint_weight: Self::DEFAULT_JOINT_WEIGHT,
            normalization: None,
            rm_options: RmOptions::default(),
            motion_resolution: Self::DEFAULT_MOTION_RESOLUTION,
        }
    }

    pub fn validate(&self, model: &RobotModel) -> Result<()> {
        if !(0.0..=1.0).contains(&self.beta) {
            return Err(Error::Invalid(format!("beta must be in [0, 1], got {}", self.beta)));
        }
        if !(self.joint_weight.is_finite() && self.joint_weight >= 0.0) {
            return Err(Error::Invalid(format!("joint weight must be >= 0, got {}", self.joint_weight)));
        }
        if let Some(n) = &self.normalization {
            n.validate()?;
        }
        if !(self.motion_resolution > 0.0) {
            return Err(Error::Invalid(format!(
                "motion resolution must be > 0 rad (infinity: the ends only), got {}",
                self.motion_resolution
            )));
        }
        if (self.direction.norm() - 1.0).abs() > 1e-9 {
            return Err(Error::BadDirection);
        }
        if self.point.body >= model.dof() {
            return Err(Error::Invalid("evaluation point is not on the chain".into()));
        }
        Ok(())
    }
}

/// What the objective needs of one state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StateTerms {
    /// World position of the evaluation point.
    pub position: Vector3<f64>,
    /// RM (kg) at the state along the direction.
    pub rm: f64,
    /// The dimensionless RM term `r(q)`.
    pub rm_term: f64,
}

/// The cache keys are already hashes: pass them through instead of hashing them again with SipHash.
#[derive(Default)]
struct KeyHasher(u64);

impl std::hash::Hasher for KeyHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0 << 8) | b as u64;
        }
    }
    fn write_u64(&mut self, v: u64) {
        self.0 = v;
    }
}

/// States already evaluated, keyed by the exact bits of their joint values, with what an objective keeps of each
/// (`T`). RRT* asks for the same states over and over (each new node is compared with most of its
/// neighbourhood); a lookup allocates nothing.
pub(crate) struct StateCache<T> {
    entries: HashMap<u64, (Vec<f64>, T), std::hash::BuildHasherDefault<KeyHasher>>,
    capacity: usize,
}

impl<T: Copy> StateCache<T> {
    pub(crate) fn new(capacity: usize) -> StateCache<T> {
        StateCache { entries: HashMap::default(), capacity }
    }

    pub(crate) fn key(q: &[f64]) -> u64 {
        // FNV-1a over the bit patterns: cheap and good enough for distinct floating-point vectors.
        q.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, v| (h ^ v.to_bits()).wrapping_mul(0x0100_0000_01b3))
    }

    pub(crate) fn get(&self, key: u64, q: &[f64]) -> Option<T> {
        self.entries.get(&key).filter(|(stored, _)| stored.as_slice() == q).map(|(_, t)| *t)
    }

    pub(crate) fn insert(&mut self, key: u64, q: &[f64], terms: T) {
        if self.entries.len() >= self.capacity {
            // Planning trees rarely exceed the capacity; starting over is simpler than LRU and stays correct.
            self.entries.clear();
        }
        self.entries.insert(key, (q.to_vec(), terms));
    }
}

/// RRT* in OMPL costs each new state against most of the tree (k-nearest with OMPL's k is hundreds of
/// neighbours), many of them far: a long motion gets at most this many pieces, so a 4 rad neighbour costs 7
/// evaluations, not 19 (the RM integral within 13% for 95% of random UR5 motions, ends only: 246%).
const MAX_MOTION_PIECES: f64 = 8.0;

/// The equal pieces a straight motion of `joint_distance` is cut into at `resolution` (1 to
/// [`MAX_MOTION_PIECES`]).
pub(crate) fn motion_pieces(joint_distance: f64, resolution: f64) -> usize {
    (joint_distance / resolution).ceil().clamp(1.0, MAX_MOTION_PIECES) as usize
}

/// The sum of `piece(from, to)` over `pieces` equal pieces of the straight joint motion `a → b`: the ends' terms
/// given (`first`, `last`, from a cache), those at the cuts from `evaluate`; `cut` holds the configuration at a
/// cut (no allocation per cut).
#[allow(clippy::too_many_arguments)]
pub(crate) fn along_motion<T: Copy>(
    model: &RobotModel,
    a: &[f64],
    b: &[f64],
    pieces: usize,
    (first, last): (T, T),
    cut: &mut Vec<f64>,
    evaluate: &mut dyn FnMut(&[f64]) -> Result<T>,
    piece: &dyn Fn(&T, &T) -> f64,
) -> Result<f64> {
    cut.resize(a.len(), 0.0);
    let (mut total, mut previous) = (0.0, first);
    for i in 1..pieces {
        let t = i as f64 / pieces as f64;
        for (k, c) in cut.iter_mut().enumerate() {
            *c = a[k] + t * model.joint_difference(k, a[k], b[k]);
        }
        let terms = evaluate(cut)?;
        total += piece(&previous, &terms);
        previous = terms;
    }
    Ok(total + piece(&previous, &last))
}

struct Evaluator {
    workspace: Workspace,
    cache: StateCache<StateTerms>,
    /// The two most recently requested states with their terms, and which of them was used last.
    recent: [Option<(Vec<f64>, StateTerms)>; 2],
    most_recent: usize,
    /// A configuration along a motion (no allocation per cut).
    cut: Vec<f64>,
    hits: u64,
    misses: u64,
    /// RM evaluations at cuts inside motions.
    cuts: u64,
}

/// The RM objective: per-state terms (cached) and additive motion costs. Safe to share between threads.
pub struct RmObjective {
    model: Arc<RobotModel>,
    settings: ObjectiveSettings,
    /// `settings.normalization`, resolved.
    normalization: RmNormalization,
    evaluator: Mutex<Evaluator>,
}

impl RmObjective {
    pub const DEFAULT_CACHE_CAPACITY: usize = 1 << 18;

    pub fn new(model: Arc<RobotModel>, mut settings: ObjectiveSettings) -> Result<RmObjective> {
        settings.validate(&model)?;
        if settings.normalization.is_none() {
            let s = &settings;
            settings.normalization =
                Some(RmNormalization::estimate(&model, &s.direction, &s.point, s.sense, &s.rm_options)?);
        }
        let workspace = Workspace::new(&model);
        let cache = StateCache::new(Self::DEFAULT_CACHE_CAPACITY);
        Ok(RmObjective {
            model,
            normalization: settings.normalization.unwrap_or(RmNormalization::PAPER),
            settings,
            evaluator: Mutex::new(Evaluator {
                workspace,
                cache,
                recent: [None, None],
                most_recent: 0,
                cut: Vec::new(),
                hits: 0,
                misses: 0,
                cuts: 0,
            }),
        })
    }

    /// The settings, with the normalisation resolved.
    pub fn settings(&self) -> &ObjectiveSettings {
        &self.settings
    }

    pub fn normalization(&self) -> RmNormalization {
        self.normalization
    }

    pub fn model(&self) -> &RobotModel {
        &self.model
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Evaluator> {
        self.evaluator.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
    }

    /// Point position and RM at `q`, from the cache when possible.
    pub fn state_terms(&self, q: &[f64]) -> Result<StateTerms> {
        self.terms(&mut self.lock(), q)
    }

    fn terms(&self, ev: &mut Evaluator, q: &[f64]) -> Result<StateTerms> {
        // RRT* costs one new state against its whole neighbourhood in a row: check the two most recent states
        // before the hash table.
        if let Some(i) = (0..2).find(|&i| ev.recent[i].as_ref().is_some_and(|(r, _)| r.as_slice() == q)) {
            ev.hits += 1;
            ev.most_recent = i;
            return Ok(ev.recent[i].as_ref().unwrap().1);
        }
        let key = StateCache::<StateTerms>::key(q);
        let terms = match ev.cache.get(key, q) {
            Some(terms) => {
                ev.hits += 1;
                terms
            }
            None => {
                ev.misses += 1;
                let terms = self.evaluate(&mut ev.workspace, q)?;
                ev.cache.insert(key, q, terms);
                terms
            }
        };
        let older = 1 - ev.most_recent;
        match &mut ev.recent[older] {
            Some((r, t)) if r.len() == q.len() => {
                r.copy_from_slice(q);
                *t = terms;
            }
            slot => *slot = Some((q.to_vec(), terms)),
        }
        ev.most_recent = older;
        Ok(terms)
    }

    /// The terms of `q`, computed (no cache).
    fn evaluate(&self, workspace: &mut Workspace, q: &[f64]) -> Result<StateTerms> {
        let s = &self.settings;
        let rm = reflected_mass(&self.model, workspace, q, &s.direction, &s.point, &s.rm_options)?.value;
        let position = point_position(workspace, &s.point);
        Ok(StateTerms { position, rm, rm_term: self.normalization.term(rm, s.sense) })
    }

    /// Cost density at a state: `β + (1 − β) r(q)`.
    pub fn state_cost(&self, q: &[f64]) -> Result<f64> {
        let t = self.state_terms(q)?;
        Ok(self.settings.beta + (1.0 - self.settings.beta) * t.rm_term)
    }

    /// Additive cost of the straight joint-space motion `a → b`, integrated along it (see the module notes).
    pub fn motion_cost(&self, a: &[f64], b: &[f64]) -> Result<f64> {
        let mut ev = self.lock();
        let ta = self.terms(&mut ev, a)?;
        let tb = self.terms(&mut ev, b)?;
        let s = &self.settings;
        let joint_distance = self.model.joint_distance(a, b);
        let pieces = motion_pieces(joint_distance, s.motion_resolution);
        let piece_cost = |from: &StateTerms, to: &StateTerms| {
            let distance = (to.position - from.position).norm() + s.joint_weight * joint_distance / pieces as f64;
            distance * (s.beta + (1.0 - s.beta) * 0.5 * (from.rm_term + to.rm_term))
        };
        let Evaluator { workspace, cut, cuts, .. } = &mut *ev;
        let mut evaluate = |q: &[f64]| {
            *cuts += 1;
            self.evaluate(workspace, q)
        };
        along_motion(&self.model, a, b, pieces, (ta, tb), cut, &mut evaluate, &piece_cost)
    }

    /// An admissible lower bound on the cost of any path `a → b`: `β · (|x_b − x_a| + w_q |q_b − q_a|)`. Every
    /// edge costs `d · (β + (1 − β) r̄)` with `r̄ ≥ 0`, and the edges' `d` add up to at least the straight `d`
    /// (triangle inequality in both terms).
    pub fn motion_cost_heuristic(&self, a: &[f64], b: &[f64]) -> Result<f64> {
        let mut ev = self.lock();
        let ta = self.terms(&mut ev, a)?;
        let tb = self.terms(&mut ev, b)?;
        drop(ev);
        let s = &self.settings;
        Ok(s.beta * ((tb.position - ta.position).norm() + s.joint_weight * self.model.joint_distance(a, b)))
    }

    /// An admissible lower bound on the cost from `q` to "evaluation point within `tolerance` of `goal`":
    /// `β · max(0, |x − goal| − tolerance)`, the least the point must still travel.
    pub fn tip_cost_to_go(&self, q: &[f64], goal: &Vector3<f64>, tolerance: f64) -> Result<f64> {
        let gap = (self.state_terms(q)?.position - goal).norm() - tolerance;
        Ok(self.settings.beta * gap.max(0.0))
    }

    /// `(hits, misses)` of the state cache.
    pub fn cache_statistics(&self) -> (u64, u64) {
        let ev = self.lock();
        (ev.hits, ev.misses)
    }

    /// RM evaluations at cuts inside motions so far.
    pub fn motion_cuts(&self) -> u64 {
        self.lock().cuts
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::urdf::ChainSpec;

    fn objective(sense: RmSense, beta: f64) -> RmObjective {
        objective_at(sense, beta, ObjectiveSettings::DEFAULT_MOTION_RESOLUTION)
    }

    fn objective_at(sense: RmSense, beta: f64, motion_resolution: f64) -> RmObjective {
        let model = Arc::new(
            RobotModel::from_urdf_file(concat!(env!("CARGO_MANIFEST_DIR"), "/robots/ur5.urdf"), &ChainSpec::default())
                .unwrap(),
        );
        let mut s = ObjectiveSettings::new(&model, Vector3::x());
        s.sense = sense;
        s.beta = beta;
        s.motion_resolution = motion_resolution;
        RmObjective::new(model, s).unwrap()
    }

    const A: [f64; 6] = [1.383, -0.933, -1.989, -1.790, 1.571, -0.188];
    const B: [f64; 6] = [0.9, -1.1, -1.7, -1.6, 1.5, 0.0];
    const C: [f64; 6] = [0.5, -1.3, -1.4, -1.5, 1.4, 0.1];

    #[test]
    fn motion_cost_is_additive_symmetric_and_non_negative() {
        for sense in [RmSense::Minimize, RmSense::Maximize] {
            let o = objective(sense, 0.5);
            let ab = o.motion_cost(&A, &B).unwrap();
            assert!(ab > 0.0);
            // The same pieces both ways (summed in the other order).
            assert!((ab - o.motion_cost(&B, &A).unwrap()).abs() < 1e-12 * ab);
            assert_eq!(o.motion_cost(&A, &A).unwrap(), 0.0);
            // The triangle inequality need not hold, but the path cost is the plain sum of edges.
            let path = o.motion_cost(&A, &B).unwrap() + o.motion_cost(&B, &C).unwrap();
            assert!(path.is_finite());
        }
    }

    #[test]
    fn beta_one_is_path_length_and_sense_flips_preference() {
        let length = objective_at(RmSense::Minimize, 1.0, f64::INFINITY);
        let ta = length.state_terms(&A).unwrap();
        let tb = length.state_terms(&B).unwrap();
        let joint = A.iter().zip(&B).map(|(x, y)| (x - y) * (x - y)).sum::<f64>().sqrt();
        let expected = (tb.position - ta.position).norm() + ObjectiveSettings::DEFAULT_JOINT_WEIGHT * joint;
        assert!((length.motion_cost(&A, &B).unwrap() - expected).abs() < 1e-15);

        let min = objective(RmSense::Minimize, 0.0);
        let max = objective(RmSense::Maximize, 0.0);
        let (ra, rb) = (min.state_terms(&A).unwrap().rm, min.state_terms(&B).unwrap().rm);
        // The state with the larger RM costs more when minimising and less when maximising.
        let (hi, lo) = if ra > rb { (A, B) } else { (B, A) };
        assert!(min.state_cost(&hi).unwrap() > min.state_cost(&lo).unwrap());
        assert!(max.state_cost(&hi).unwrap() < max.state_cost(&lo).unwrap());
    }

    /// `A + t (B − A)`.
    fn along(a: &[f64], b: &[f64], t: f64) -> Vec<f64> {
        a.iter().zip(b).map(|(x, y)| x + t * (y - x)).collect()
    }

    #[test]
    fn long_motions_are_integrated_along_the_way() {
        // A 2.5 rad swing about the base whose two ends have low RM along x (0.50, 0.45 kg) and whose middle is
        // high (2.4 kg).
        let a = [-2.9, -0.5, -0.1, 0.3, -2.4, -1.7];
        let b = [-5.4, -0.5, -0.1, 0.3, -2.4, -1.7];
        let ends = objective_at(RmSense::Minimize, 0.2, f64::INFINITY);
        let cut = objective(RmSense::Minimize, 0.2);
        // The integral on 2000 pieces, from the cached state terms.
        let exact = |from: &[f64], to: &[f64]| {
            let pieces = 2000;
            let terms: Vec<_> =
                (0..=pieces).map(|i| cut.state_terms(&along(from, to, i as f64 / pieces as f64)).unwrap()).collect();
            let joint = cut.model().joint_distance(from, to) / pieces as f64;
            terms
                .windows(2)
                .map(|w| {
                    let d = (w[1].position - w[0].position).norm() + ObjectiveSettings::DEFAULT_JOINT_WEIGHT * joint;
                    d * (0.2 + 0.8 * 0.5 * (w[0].rm_term + w[1].rm_term))
                })
                .sum::<f64>()
        };
        let whole = exact(&a, &b);
        let (ends_only, integrated) = (ends.motion_cost(&a, &b).unwrap(), cut.motion_cost(&a, &b).unwrap());
        let middle = cut.state_terms(&along(&a, &b, 0.5)).unwrap().rm_term;
        let end_terms = [cut.state_terms(&a).unwrap().rm_term, cut.state_terms(&b).unwrap().rm_term];
        assert!(middle > 2.0 * end_terms[0].max(end_terms[1]), "{middle} {end_terms:?}");
        assert!(ends_only < 0.8 * whole, "ends {ends_only} against {whole}");
        // 2.5 rad: the most pieces (8), 7 cuts evaluated afresh (not cached).
        assert!((integrated - whole).abs() < 0.05 * whole, "8 pieces {integrated} against {whole}");
        let before = cut.motion_cuts();
        cut.motion_cost(&b, &a).unwrap();
        assert_eq!(cut.motion_cuts() - before, 7);
        assert_eq!(ends.motion_cuts(), 0);
        // 1.2 rad: 6 pieces of 0.2 rad.
        let part = along(&a, &b, 1.2 / 2.5);
        let (piecewise, reference) = (cut.motion_cost(&a, &part).unwrap(), exact(&a, &part));
        assert!((piecewise - reference).abs() < 0.03 * reference, "0.2 rad pieces {piecewise} against {reference}");
        assert_eq!(cut.motion_cuts() - before, 7 + 5);
        // Cut where the pieces fall, the sum of the pieces is the motion's cost: the integral is additive.
        let quarters = objective_at(RmSense::Minimize, 0.2, 2.5 / 4.0 * (1.0 + 1e-9));
        let mid = along(&a, &b, 0.5);
        let halves = quarters.motion_cost(&a, &mid).unwrap() + quarters.motion_cost(&mid, &b).unwrap();
        let four = quarters.motion_cost(&a, &b).unwrap();
        assert!((halves - four).abs() < 1e-12 * four, "{halves} {four}");
        // Admissible still: β × the straight distances is below the integrated cost.
        assert!(cut.motion_cost_heuristic(&a, &b).unwrap() <= integrated);
        // A short motion is unchanged: its two ends.
        let short = along(&a, &b, 0.05);
        assert_eq!(cut.motion_cost(&a, &short).unwrap(), ends.motion_cost(&a, &short).unwrap());
        let model = cut.model();
        let mut settings = ObjectiveSettings::new(model, Vector3::x());
        for bad in [0.0, -1.0, f64::NAN] {
            settings.motion_resolution = bad;
            assert!(settings.validate(model).unwrap_err().to_string().contains("motion resolution"));
        }
    }

    #[test]
    fn normalisation_spans_the_robot_and_paper_is_plain_kg() {
        let o = objective(RmSense::Minimize, 0.5);
        let n = o.normalization();
        // UR5 along x over its joint space: 1st percentile ≈ 0.44 kg, median ≈ 1.0 kg.
        assert!((0.40..0.47).contains(&n.offset) && (0.5..0.65).contains(&n.scale), "{n:?}");
        let rm = o.state_terms(&A).unwrap().rm;
        assert!((o.state_terms(&A).unwrap().rm_term - (rm - n.offset).max(0.0) / n.scale).abs() < 1e-15);
        assert_eq!(RmNormalization::PAPER.term(0.8, RmSense::Minimize), 0.8);
        assert_eq!(RmNormalization::PAPER.term(0.8, RmSense::Maximize), 1.25);
        // Below the offset the term is 0, never negative; maximising ranks states the other way round.
        assert_eq!(n.term(0.1, RmSense::Minimize), 0.0);
        let max = objective(RmSense::Maximize, 0.5);
        let m = max.normalization();
        assert!(m.term(2.0, RmSense::Maximize) < m.term(0.5, RmSense::Maximize));
        // Deterministic.
        assert_eq!(objective(RmSense::Minimize, 0.5).normalization(), n);
        let model = o.model();
        let bad = RmNormalization { offset: 0.0, scale: 0.0 };
        let mut settings = ObjectiveSettings::new(model, Vector3::x());
        settings.normalization = Some(bad);
        assert!(settings.validate(model).is_err());
    }

    #[test]
    fn heuristics_bound_the_cost_from_below() {
        let o = objective(RmSense::Minimize, 0.5);
        let path = o.motion_cost(&A, &B).unwrap() + o.motion_cost(&B, &C).unwrap();
        assert!(o.motion_cost_heuristic(&A, &C).unwrap() <= path);
        assert!(o.motion_cost_heuristic(&A, &B).unwrap() <= o.motion_cost(&A, &B).unwrap());
        let goal = o.state_terms(&C).unwrap().position;
        assert!(o.tip_cost_to_go(&A, &goal, 0.005).unwrap() <= path);
        assert_eq!(o.tip_cost_to_go(&C, &goal, 0.005).unwrap(), 0.0);
    }

    #[test]
    fn repeated_states_hit_the_cache() {
        let o = objective(RmSense::Minimize, 0.5);
        for _ in 0..10 {
            o.motion_cost(&A, &B).unwrap();
        }
        assert_eq!(o.cache_statistics(), (18, 2));
        // Alternating neighbours against one new state, as RRT* does, then states seen long ago.
        let first = o.motion_cost(&A, &C).unwrap();
        for _ in 0..5 {
            o.motion_cost(&B, &C).unwrap();
            assert_eq!(o.motion_cost(&A, &C).unwrap(), first);
        }
        assert_eq!(o.cache_statistics(), (18 + 1 + 20, 3));
        assert!(o.motion_cost(&A, &[0.0; 5]).is_err());
    }
}
