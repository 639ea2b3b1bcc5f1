//! Time-optimal timing: the fastest rest-to-rest time law `s(t)` along a joint-space curve (the output of
//! [`smooth`](super::timing::smooth)) under per-joint speed and acceleration limits, by reachability analysis on
//! a grid, as TOPP-RA does (Pham & Pham 2018), with every limit then checked on the continuous trajectory.
//!
//! The curve's parameter `s` (chord length) is cut into about [`GRID`] pieces; on each piece `s̈ = u` is constant,
//! so `x = ṡ²` is linear in `s`, and the joints move at `θ' ṡ` and accelerate at `θ' u + θ'' x`.
//! - **Speed** is kept exactly: with `P` the largest `|θ_j'|` on a piece (the slope of a cubic is a quadratic),
//!   `P² x ≤ v_max²` at both ends of the piece bounds `|θ_j' ṡ|` on all of it, since `x` is linear there.
//! - **Acceleration** is imposed at both ends of every piece (the piece's own one-sided derivatives, so polyline
//!   corners are handled), which makes every step a two-variable linear programme in `(x_g, u_g)`. The backward
//!   pass computes the largest `x_g` from which the end can still be reached at rest (TOPP-RA's controllable
//!   sets: each is an interval `[0, K_g]`, and `K_g` is the LP's optimum, found in closed form over the pairs of
//!   lower and upper bounds on `u`); the forward pass then takes the largest `u` at every step.
//! - Between the ends of a piece the acceleration `θ' u + θ'' x` is a quadratic in `s`: its exact maximum is
//!   computed, and where it exceeds a limit the `x` caps at that piece are lowered by the excess and the passes
//!   repeated; a piece that still exceeds after three rounds (lowering one point steepens its neighbour) gets
//!   bounds that hold everywhere on it (`C max(x0, x1) + P |u| ≤ A`), so the result always settles and keeps the
//!   limits everywhere, not only at the grid points.
//!
//! [`check`] then samples the trajectory every millisecond and at the output waypoints (analytic joint speeds and
//! accelerations, not differences) and reports the largest ratios to the limits and the share of the motion at a
//! limit.

use serde::Serialize;

use crate::error::{Error, Result};
use crate::planning::post::motion::Motion;
use crate::planning::post::timing::{Curve, Shape, TimedTrajectory, TimingLimits};

/// Pieces of the grid (about; each segment of the curve gets at least two).
pub const GRID: usize = 1000;
/// The dense check's time step (s).
pub const CHECK_STEP: f64 = 1e-3;
/// The longest motion any timing gives (s): the dense check samples every [`CHECK_STEP`], so limits or scalings
/// given in the wrong unit (`--velocity-scaling 1e-9`: a motion of years) would check for hours; no arm motion
/// that a cell runs lasts an hour.
pub const MAX_DURATION_S: f64 = 3600.0;
/// A joint counts as at its limit from this fraction of it on.
pub const AT_LIMIT: f64 = 0.99;
/// Relative excess tolerated from rounding before a piece's caps are lowered.
const TOLERANCE: f64 = 1e-9;
/// The passes use this much less than the acceleration limits (relative).
const ACCELERATION_MARGIN: f64 = 1e-4;
/// After this many rounds in which a piece's interior exceeded a limit, the piece gets the cautious bounds.
const CAUTIOUS_AFTER: usize = 3;
/// Rounds of lowering caps where a piece's interior exceeds an acceleration limit.
const MAX_ROUNDS: usize = 30;

/// The grid along a curve: pieces of segments, with the joints' slope and curvature at both ends of each piece and
/// the largest slope on it. Arrays of `pieces × n`, piece-major.
pub struct Grid {
    n: usize,
    segment: Vec<usize>,
    t0: Vec<f64>,
    t1: Vec<f64>,
    slope0: Vec<f64>,
    curvature0: Vec<f64>,
    slope1: Vec<f64>,
    curvature1: Vec<f64>,
    max_slope: Vec<f64>,
    max_curvature: Vec<f64>,
}

impl Grid {
    /// Every segment of `curve` cut into pieces of about `length / pieces`, at least two per segment (a piece
    /// between two rests could not be traversed).
    pub fn new(curve: &Curve, n: usize, pieces: usize) -> Grid {
        let step = curve.length() / pieces.max(1) as f64;
        let mut grid = Grid {
            n,
            segment: Vec::new(),
            t0: Vec::new(),
            t1: Vec::new(),
            slope0: Vec::new(),
            curvature0: Vec::new(),
            slope1: Vec::new(),
            curvature1: Vec::new(),
            max_slope: Vec::new(),
            max_curvature: Vec::new(),
        };
        let (mut slope, mut curvature) = (vec![0.0; n], vec![0.0; n]);
        for i in 0..curve.segments() {
            let h = curve.segment_length(i);
            let count = ((h / step).ceil() as usize).max(2);
            for k in 0..count {
                let t0 = h * k as f64 / count as f64;
                let t1 = if k + 1 == count { h } else { h * (k + 1) as f64 / count as f64 };
                grid.segment.push(i);
                grid.t0.push(t0);
                grid.t1.push(t1);
                curve.derivatives(i, t0, &mut slope, &mut curvature);
                grid.slope0.extend_from_slice(&slope);
                grid.curvature0.extend_from_slice(&curvature);
                curve.derivatives(i, t1, &mut slope, &mut curvature);
                grid.slope1.extend_from_slice(&slope);
                grid.curvature1.extend_from_slice(&curvature);
                curve.derivative_bounds(i, t0, t1, &mut slope, &mut curvature);
                grid.max_slope.extend_from_slice(&slope);
                grid.max_curvature.extend_from_slice(&curvature);
            }
        }
        grid
    }

    pub fn pieces(&self) -> usize {
        self.segment.len()
    }

    /// The length of piece `g` in `s`.
    pub fn length(&self, g: usize) -> f64 {
        self.t1[g] - self.t0[g]
    }

    /// The curve segment of piece `g` and the piece's offsets into it.
    pub fn span(&self, g: usize) -> (usize, f64, f64) {
        (self.segment[g], self.t0[g], self.t1[g])
    }

    /// The curve segment and the offset into it of grid point `g` (`0..=pieces`).
    pub fn point(&self, g: usize) -> (usize, f64) {
        if g < self.pieces() {
            (self.segment[g], self.t0[g])
        } else {
            (self.segment[g - 1], self.t1[g - 1])
        }
    }
}

/// Caps on `x = ṡ²` at the grid points from the joint speeds (exact over both neighbouring pieces), zero at both
/// ends and, for a polyline, at its corners.
pub fn speed_caps(curve: &Curve, shape: Shape, grid: &Grid, limits: &TimingLimits) -> Vec<f64> {
    let (pieces, n) = (grid.pieces(), grid.n);
    let mut cap = vec![f64::INFINITY; pieces + 1];
    for g in 0..pieces {
        for j in 0..n {
            let p = grid.max_slope[g * n + j];
            if p > 0.0 {
                let bound = (limits.max_velocity[j] / p).powi(2);
                cap[g] = cap[g].min(bound);
                cap[g + 1] = cap[g + 1].min(bound);
            }
        }
    }
    cap[0] = 0.0;
    cap[pieces] = 0.0;
    if shape == Shape::Linear {
        for g in 1..pieces {
            if grid.t0[g] == 0.0 && curve.is_corner(grid.segment[g]) {
                cap[g] = 0.0;
            }
        }
    }
    cap
}

/// A bound of [`PieceConstraints`] on a piece's `u`: (p, q) of `p x0 + q`.
type Line = (f64, f64);

/// The acceleration limits of every piece as bounds on its `u` given its start `x0`: lines `u ≥ p x0 + q`
/// (lower) and `u ≤ p x0 + q` (upper). At the start `|θ'₀ u + θ''₀ x0| ≤ A`; at the end, with
/// `x1 = x0 + 2Δu`, `|θ'₁ u + θ''₁ x1| = |(θ'₁ + 2Δ θ''₁) u + θ''₁ x0| ≤ A`. Made once per timing: they depend
/// on the curve and the limits, not on the caps.
pub struct PieceConstraints {
    /// Lines of piece `g`: `lower[g * stride..][..lower_count[g]]`, the same for `upper`.
    lower: Vec<(f64, f64)>,
    upper: Vec<(f64, f64)>,
    lower_count: Vec<usize>,
    upper_count: Vec<usize>,
    stride: usize,
    /// A bound on `x0` alone, from a constraint with no `u` term.
    start_cap: Vec<f64>,
}

impl PieceConstraints {
    pub fn new(grid: &Grid, limits: &TimingLimits) -> PieceConstraints {
        let (n, pieces) = (grid.n, grid.pieces());
        let stride = 4 * n;
        let mut out = PieceConstraints {
            lower: vec![(0.0, 0.0); pieces * stride],
            upper: vec![(0.0, 0.0); pieces * stride],
            lower_count: vec![0; pieces],
            upper_count: vec![0; pieces],
            stride,
            start_cap: vec![f64::INFINITY; pieces],
        };
        for g in 0..pieces {
            let delta = grid.length(g);
            for j in 0..n {
                let a = limits.max_acceleration[j];
                let k = g * n + j;
                let (c0, c1) = (grid.curvature0[k], grid.curvature1[k]);
                for (alpha, beta) in [(grid.slope0[k], c0), (grid.slope1[k] + 2.0 * delta * c1, c1)] {
                    out.push_one_sided(g, alpha, beta, a);
                    out.push_one_sided(g, -alpha, -beta, a);
                }
            }
        }
        out
    }

    /// `α u + β x0 ≤ A` for piece `g`: an upper (`α > 0`) or lower (`α < 0`) bound on `u`, or a cap on `x0`.
    fn push_one_sided(&mut self, g: usize, alpha: f64, beta: f64, a: f64) {
        if alpha.abs() > 1e-12 {
            let line = (-beta / alpha, a / alpha);
            if alpha > 0.0 {
                self.upper[g * self.stride + self.upper_count[g]] = line;
                self.upper_count[g] += 1;
            } else {
                self.lower[g * self.stride + self.lower_count[g]] = line;
                self.lower_count[g] += 1;
            }
        } else if beta > 0.0 {
            self.start_cap[g] = self.start_cap[g].min(a / beta);
        }
    }

    /// Replace piece `g`'s constraints by bounds that hold everywhere on it, not only at its ends:
    /// `C max(x0, x1) + P |u| ≤ A` with `P`, `C` the largest `|θ'|`, `|θ''|` on the piece (exact but cautious),
    /// for a piece whose interior exceeded a limit.
    fn make_cautious(&mut self, grid: &Grid, g: usize, limits: &TimingLimits) {
        let (n, delta) = (grid.n, grid.length(g));
        self.lower_count[g] = 0;
        self.upper_count[g] = 0;
        self.start_cap[g] = f64::INFINITY;
        for j in 0..n {
            let (p, c, a) = (grid.max_slope[g * n + j], grid.max_curvature[g * n + j], limits.max_acceleration[j]);
            for sign in [1.0, -1.0] {
                self.push_one_sided(g, sign * p, c, a); // at x0
                self.push_one_sided(g, sign * p + 2.0 * delta * c, c, a); // at x1 = x0 + 2Δu
            }
        }
    }

    fn lines(&self, g: usize) -> (&[Line], &[Line]) {
        let start = g * self.stride;
        (&self.lower[start..start + self.lower_count[g]], &self.upper[start..start + self.upper_count[g]])
    }

    /// The largest `x0 ≤ cap` of piece `g` (length `delta`) from which some `u` within its bounds reaches
    /// `0 ≤ x1 ≤ reach_cap`: the largest root of the convex, piecewise-linear `f(x0) = L(x0) − H(x0)` (`L` the
    /// highest lower bound, `H` the lowest upper bound), which is ≤ 0 at 0. Newton's method from the right of
    /// the root goes down monotonically onto it, landing exactly after a few linear pieces.
    fn largest_start(&self, g: usize, delta: f64, cap: f64, reach_cap: f64) -> f64 {
        let (lower, upper) = self.lines(g);
        let rest = (-1.0 / (2.0 * delta), 0.0); // x1 ≥ 0
        let reach = (-1.0 / (2.0 * delta), reach_cap / (2.0 * delta)); // x1 ≤ reach_cap
        let f = |x: f64| -> (f64, f64) {
            let (mut lo, mut lo_slope) = (rest.0 * x + rest.1, rest.0);
            for &(p, q) in lower {
                let v = p * x + q;
                if v > lo {
                    (lo, lo_slope) = (v, p);
                }
            }
            let (mut hi, mut hi_slope) = (reach.0 * x + reach.1, reach.0);
            for &(p, q) in upper {
                let v = p * x + q;
                if v < hi {
                    (hi, hi_slope) = (v, p);
                }
            }
            (lo - hi, lo_slope - hi_slope)
        };
        let mut x = cap.min(self.start_cap[g]).min(1e12);
        for _ in 0..4 * self.stride + 8 {
            let (value, slope) = f(x);
            if value <= 0.0 {
                return x.max(0.0);
            }
            // f is convex and ≤ 0 at 0, so where it is positive to the right of its root it rises: slope > 0.
            let next = x - value / slope;
            if !(slope > 0.0) || !(next < x) {
                break;
            }
            x = next.max(0.0);
        }
        // Rounding: fall back to the last point known feasible from below.
        while x > 0.0 && f(x).0 > 1e-12 * (1.0 + x) {
            x *= 1.0 - 1e-9;
            if x < 1e-300 {
                return 0.0;
            }
        }
        x.max(0.0)
    }

    /// The largest `u` of piece `g` from `x0`, with `x1 ≤ reach_cap`.
    fn largest_step(&self, g: usize, x0: f64, delta: f64, reach_cap: f64) -> f64 {
        let (_, upper) = self.lines(g);
        let mut u = (reach_cap - x0) / (2.0 * delta);
        for &(p, q) in upper {
            u = u.min(p * x0 + q);
        }
        u
    }
}

/// The forward–backward passes: the largest `x` at every grid point under `cap` and the pieces' acceleration
/// limits at their ends, rest to rest.
pub fn passes(grid: &Grid, constraints: &PieceConstraints, cap: &[f64]) -> Vec<f64> {
    let points = cap.len();
    let mut controllable = vec![0.0; points];
    controllable[points - 1] = cap[points - 1].max(0.0);
    for g in (0..points - 1).rev() {
        controllable[g] = constraints.largest_start(g, grid.length(g), cap[g], controllable[g + 1]);
    }
    let mut x = vec![0.0; points];
    x[0] = controllable[0];
    for g in 0..points - 1 {
        let delta = grid.length(g);
        let u = constraints.largest_step(g, x[g], delta, controllable[g + 1]);
        x[g + 1] = (x[g] + 2.0 * delta * u).clamp(0.0, controllable[g + 1]);
    }
    x
}

/// The largest `|acceleration| / limit` of any joint inside piece `g` under `x` (exact: a quadratic in `s`).
fn piece_acceleration_ratio(curve: &Curve, grid: &Grid, x: &[f64], g: usize, limits: &TimingLimits) -> f64 {
    let (segment, t0, t1) = grid.span(g);
    let u = (x[g + 1] - x[g]) / (2.0 * (t1 - t0));
    let mut worst = 0.0_f64;
    for j in 0..grid.n {
        let [_, b, c, d] = curve.coefficients(segment, j);
        let at = |sigma: f64| {
            let t = t0 + sigma * (t1 - t0);
            (b + t * (2.0 * c + 3.0 * d * t)) * u + (2.0 * c + 6.0 * d * t) * (x[g] + sigma * (x[g + 1] - x[g]))
        };
        let (a0, am, a1) = (at(0.0), at(0.5), at(1.0));
        let mut peak = a0.abs().max(a1.abs());
        let curv = 2.0 * (a0 - 2.0 * am + a1);
        if curv != 0.0 {
            let vertex = -(a1 - a0 - curv) / (2.0 * curv);
            if vertex > 0.0 && vertex < 1.0 {
                peak = peak.max(at(vertex).abs());
            }
        }
        worst = worst.max(peak / limits.max_acceleration[j]);
    }
    worst
}

/// The passes under `cap`, with caps lowered where a piece's interior exceeds an acceleration limit until none
/// does; `cap` comes back lowered. Returns `x` and the rounds taken.
pub fn fit(curve: &Curve, grid: &Grid, cap: &mut [f64], limits: &TimingLimits) -> Result<(Vec<f64>, usize)> {
    // The passes keep the limits at the pieces' ends; a sliver of margin keeps the quadratic's bulge between
    // them below the true limit on nearly every piece, so few need their caps lowered.
    let inner = TimingLimits {
        max_velocity: limits.max_velocity.clone(),
        max_acceleration: limits.max_acceleration.iter().map(|a| a * (1.0 - ACCELERATION_MARGIN)).collect(),
    };
    let mut constraints = PieceConstraints::new(grid, &inner);
    let mut violations = vec![0usize; grid.pieces()];
    for round in 1..=MAX_ROUNDS {
        let x = passes(grid, &constraints, cap);
        let mut clean = true;
        for g in 0..grid.pieces() {
            let ratio = piece_acceleration_ratio(curve, grid, &x, g, limits);
            if ratio > 1.0 + TOLERANCE {
                clean = false;
                violations[g] += 1;
                if violations[g] == CAUTIOUS_AFTER {
                    // Lowering its caps has not settled the piece (a neighbour steepens in turn): bound it
                    // everywhere instead.
                    constraints.make_cautious(grid, g, &inner);
                } else {
                    // The accelerations are linear in (x_g, x_{g+1}) jointly: scaling both scales them.
                    let factor = (1.0 - 1e-4 * round as f64) / ratio;
                    cap[g] = cap[g].min(x[g] * factor);
                    cap[g + 1] = cap[g + 1].min(x[g + 1] * factor);
                }
            }
        }
        if clean {
            return Ok((x, round));
        }
    }
    Err(Error::Invalid("the time-optimal timing did not settle within the acceleration limits".into()))
}

/// `s(t)` from the grid: constant `s̈` per piece.
#[derive(Clone, Debug)]
pub struct TimeLaw {
    /// Time at each grid point.
    times: Vec<f64>,
    x: Vec<f64>,
    lengths: Vec<f64>,
    pub duration: f64,
}

impl TimeLaw {
    pub fn new(grid: &Grid, x: &[f64]) -> Result<TimeLaw> {
        let mut times = vec![0.0; x.len()];
        let lengths: Vec<f64> = (0..grid.pieces()).map(|g| grid.length(g)).collect();
        for g in 0..grid.pieces() {
            let speeds = x[g].sqrt() + x[g + 1].sqrt();
            if !(speeds > 0.0) {
                return Err(Error::Invalid(
                    "the limits stop the motion: a piece of the path cannot be traversed".into(),
                ));
            }
            times[g + 1] = times[g] + 2.0 * lengths[g] / speeds;
        }
        let duration = *times.last().unwrap();
        if !duration.is_finite() {
            return Err(Error::Invalid("the timing has no finite duration".into()));
        }
        refuse_overlong(duration)?;
        Ok(TimeLaw { times, x: x.to_vec(), lengths, duration })
    }

    /// The piece holding time `t`, and the time into it.
    pub fn locate(&self, t: f64) -> (usize, f64) {
        let g = self.times.partition_point(|&k| k <= t).clamp(1, self.times.len() - 1) - 1;
        (g, (t - self.times[g]).max(0.0))
    }

    /// The time at grid point `g`.
    pub fn time(&self, g: usize) -> f64 {
        self.times[g]
    }

    /// `ṡ` at grid point `g`.
    pub fn speed_at(&self, g: usize) -> f64 {
        self.x[g].sqrt()
    }

    /// `s̈` on piece `g`.
    pub fn acceleration(&self, g: usize) -> f64 {
        (self.x[g + 1] - self.x[g]) / (2.0 * self.lengths[g])
    }

    /// (s̈, ṡ) at `tau` into piece `g`.
    pub fn state(&self, g: usize, tau: f64) -> (f64, f64) {
        let a = self.acceleration(g);
        (a, (self.x[g].sqrt() + a * tau).max(0.0))
    }

    /// Distance along `s` travelled `tau` into piece `g`.
    pub fn distance(&self, g: usize, tau: f64) -> f64 {
        (self.x[g].sqrt() * tau + 0.5 * self.acceleration(g) * tau * tau).clamp(0.0, self.lengths[g])
    }

    /// Where the law is at time `t`: (curve segment, offset into it, ṡ, s̈).
    pub fn at(&self, grid: &Grid, t: f64) -> (usize, f64, f64, f64) {
        let (g, tau) = self.locate(t);
        let (s_ddot, s_dot) = self.state(g, tau);
        let (segment, t0, t1) = grid.span(g);
        (segment, (t0 + self.distance(g, tau)).min(t1), s_dot, s_ddot)
    }
}

/// `waypoints` instants uniform in time over `duration`, the last exactly `duration`.
pub fn uniform_times(duration: f64, waypoints: usize) -> impl Iterator<Item = f64> {
    let last = waypoints - 1;
    (0..waypoints).map(move |k| if k == last { duration } else { duration * k as f64 / last as f64 })
}

/// The curve at `waypoints` instants uniform in time under `state` (time → segment, offset); the first and last
/// waypoints are the curve's ends bit for bit, the others clamped into the position limits (only rounding can
/// put a checked curve outside them).
pub fn resample(
    curve: &Curve,
    duration: f64,
    waypoints: usize,
    lower: &[f64],
    upper: &[f64],
    state: &mut dyn FnMut(f64) -> (usize, f64),
) -> TimedTrajectory {
    let (first, last) = curve.ends();
    let mut positions = Vec::with_capacity(waypoints);
    let mut times = Vec::with_capacity(waypoints);
    for (k, t) in uniform_times(duration, waypoints).enumerate() {
        let q = if k == 0 {
            first.to_vec()
        } else if k + 1 == waypoints {
            last.to_vec()
        } else {
            let (segment, offset) = state(t);
            let mut q = vec![0.0; lower.len()];
            curve.eval_in_segment(segment, offset, &mut q);
            for j in 0..q.len() {
                q[j] = q[j].clamp(lower[j], upper[j]);
            }
            q
        };
        positions.push(q);
        times.push(t);
    }
    TimedTrajectory { positions, times }
}

/// How a trajectory was timed, and its limits checked on the continuous motion.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct TimingReport {
    /// "time-optimal", "jerk-limited" or "trapezoid".
    pub method: &'static str,
    pub duration_s: f64,
    /// The share of the duration at which some joint is at ≥ 99% of its speed or acceleration limit.
    pub at_limit_share: f64,
    /// The largest joint speed and acceleration over the limits on the continuous trajectory, sampled every
    /// millisecond and at the waypoints (analytic derivatives).
    pub max_velocity_ratio: f64,
    pub max_acceleration_ratio: f64,
    /// With `--max-jerk`: the largest joint jerk over its limit at the same instants, and the window of the
    /// path-speed average that bounds it (`jerk_limit`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_jerk_ratio: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub jerk_window_s: Option<f64>,
    pub checked_samples: usize,
    /// The time-optimal duration of the same path within the same joint limits (s): `duration_s` itself when
    /// the timing is time-optimal.
    pub time_optimal_duration_s: f64,
    /// Wall time of the timing, the check included (s).
    pub time_s: f64,
}

/// An error where a timing lasts more than [`MAX_DURATION_S`].
pub fn refuse_overlong(duration: f64) -> Result<()> {
    if duration > MAX_DURATION_S {
        return Err(Error::Invalid(format!(
            "the timed motion would last {duration:.0} s, more than {MAX_DURATION_S:.0} s: the joint speed, \
             acceleration or jerk limits (or their scalings) are too small for this path"
        )));
    }
    Ok(())
}

/// Joint speed and acceleration along a timed curve: `state(t)` = (segment, offset, ṡ, s̈).
pub fn check(
    curve: &Curve,
    limits: &TimingLimits,
    duration: f64,
    waypoints: usize,
    state: &mut dyn FnMut(f64) -> (usize, f64, f64, f64),
) -> TimingReport {
    let n = limits.max_velocity.len();
    let (mut slope, mut curvature) = (vec![0.0; n], vec![0.0; n]);
    let steps = (duration / CHECK_STEP).ceil() as usize;
    let (mut velocity_ratio, mut acceleration_ratio, mut at_limit, mut samples) = (0.0_f64, 0.0_f64, 0usize, 0usize);
    let dense = (0..=steps).map(|k| (k as f64 * CHECK_STEP).min(duration));
    for (is_dense, t) in dense.map(|t| (true, t)).chain(uniform_times(duration, waypoints).map(|t| (false, t))) {
        let (segment, offset, s_dot, s_ddot) = state(t);
        curve.derivatives(segment, offset, &mut slope, &mut curvature);
        let mut tightest = 0.0_f64;
        for j in 0..n {
            let v = (slope[j] * s_dot).abs() / limits.max_velocity[j];
            let a = (slope[j] * s_ddot + curvature[j] * s_dot * s_dot).abs() / limits.max_acceleration[j];
            velocity_ratio = velocity_ratio.max(v);
            acceleration_ratio = acceleration_ratio.max(a);
            tightest = tightest.max(v).max(a);
        }
        samples += 1;
        // The share at a limit is of the duration: the evenly spaced samples only.
        if is_dense && tightest >= AT_LIMIT {
            at_limit += 1;
        }
    }
    TimingReport {
        method: "",
        duration_s: duration,
        at_limit_share: at_limit as f64 / (steps + 1) as f64,
        max_velocity_ratio: velocity_ratio,
        max_acceleration_ratio: acceleration_ratio,
        max_jerk_ratio: None,
        jerk_window_s: None,
        checked_samples: samples,
        time_optimal_duration_s: duration,
        time_s: 0.0,
    }
}

/// The time-optimal law of `curve` within `limits`, with its grid.
pub fn time_law(curve: &Curve, shape: Shape, limits: &TimingLimits) -> Result<(Grid, TimeLaw)> {
    time_law_on(curve, shape, limits, GRID)
}

/// [`time_law`] on a grid of `pieces` pieces.
fn time_law_on(curve: &Curve, shape: Shape, limits: &TimingLimits, pieces: usize) -> Result<(Grid, TimeLaw)> {
    let n = limits.max_velocity.len();
    let grid = Grid::new(curve, n, pieces);
    let mut cap = speed_caps(curve, shape, &grid, limits);
    let (x, _) = fit(curve, &grid, &mut cap, limits)?;
    let law = TimeLaw::new(&grid, &x)?;
    Ok((grid, law))
}

/// The grid of [`time_optimal_estimate`], a quarter of [`GRID`]'s pieces: on the 96 reference curves of
/// `tests/fixtures/toppra_timing.json` its durations are 0.03–3.7% longer (median 1%) than [`GRID`]'s, and a
/// search's probes need only their differences. The refinement's polish took 271 ms with it against 470 ms on
/// [`GRID`] for the same plan (BENCHMARKS.md, issue 17's second round).
pub const ESTIMATE_GRID: usize = 250;

/// `curve` timed time-optimally within `limits` on a coarser grid ([`ESTIMATE_GRID`]) and resampled at
/// `waypoints` instants uniform in time, unchecked: for a search's many probes, whose result is timed and checked
/// with [`time_optimal`] before it is used.
pub fn time_optimal_estimate(
    curve: &Curve,
    shape: Shape,
    limits: &TimingLimits,
    waypoints: usize,
    lower: &[f64],
    upper: &[f64],
) -> Result<TimedTrajectory> {
    resampled_law(curve, shape, limits, waypoints, lower, upper, ESTIMATE_GRID).map(|(trajectory, _, _)| trajectory)
}

/// The time-optimal law on a grid of `pieces` and its `waypoints` samples uniform in time.
fn resampled_law(
    curve: &Curve,
    shape: Shape,
    limits: &TimingLimits,
    waypoints: usize,
    lower: &[f64],
    upper: &[f64],
    pieces: usize,
) -> Result<(TimedTrajectory, Grid, TimeLaw)> {
    if waypoints < 2 {
        return Err(Error::Invalid(format!("at least 2 waypoints are needed, got {waypoints}")));
    }
    let (grid, law) = time_law_on(curve, shape, limits, pieces)?;
    let trajectory = resample(curve, law.duration, waypoints, lower, upper, &mut |t| {
        let (segment, offset, _, _) = law.at(&grid, t);
        (segment, offset)
    });
    Ok((trajectory, grid, law))
}

/// Time `curve` time-optimally within `limits`, resample it at `waypoints` instants uniform in time, and check it.
pub fn time_optimal(
    curve: &Curve,
    shape: Shape,
    limits: &TimingLimits,
    waypoints: usize,
    lower: &[f64],
    upper: &[f64],
) -> Result<(TimedTrajectory, TimingReport)> {
    time_optimal_motion(curve, shape, limits, waypoints, lower, upper)
        .map(|(trajectory, report, _)| (trajectory, report))
}

/// [`time_optimal`], and the continuous motion its waypoints are samples of.
pub fn time_optimal_motion(
    curve: &Curve,
    shape: Shape,
    limits: &TimingLimits,
    waypoints: usize,
    lower: &[f64],
    upper: &[f64],
) -> Result<(TimedTrajectory, TimingReport, Motion)> {
    let started = std::time::Instant::now();
    let (trajectory, grid, law) = resampled_law(curve, shape, limits, waypoints, lower, upper, GRID)?;
    let mut report = check(curve, limits, law.duration, waypoints, &mut |t| law.at(&grid, t));
    report.method = "time-optimal";
    report.time_s = started.elapsed().as_secs_f64();
    Ok((trajectory, report, Motion::new(curve.clone(), grid, law, limits, lower, upper)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planning::post::timing::smooth;

    const INF: f64 = f64::INFINITY;

    fn free(_: &[f64]) -> bool {
        true
    }

    fn limits(v: &[f64], a: &[f64]) -> TimingLimits {
        TimingLimits { max_velocity: v.to_vec(), max_acceleration: a.to_vec() }
    }

    fn timed(path: &[Vec<f64>], lim: &TimingLimits, waypoints: usize) -> (TimedTrajectory, TimingReport) {
        let n = path[0].len();
        let (curve, shape) = smooth(path, &vec![-INF; n], &vec![INF; n], 0.01, &mut free).unwrap();
        time_optimal(&curve, shape, lim, waypoints, &vec![-INF; n], &vec![INF; n]).unwrap()
    }

    #[test]
    fn a_straight_line_gets_the_bang_bang_profile() {
        // 4 rad at 1 rad/s and 2 rad/s²: 0.5 s up, 3.5 s cruise, 0.5 s down, the trapezoid's 4.5 s, which is
        // optimal on a line.
        let (traj, report) = timed(&[vec![0.0], vec![4.0]], &limits(&[1.0], &[2.0]), 10);
        assert!((report.duration_s - 4.5).abs() < 1e-3, "{}", report.duration_s);
        assert!(report.max_velocity_ratio <= 1.0 + 1e-9 && report.max_acceleration_ratio <= 1.0 + 1e-9);
        assert!(report.at_limit_share > 0.99, "{}", report.at_limit_share);
        assert_eq!(traj.positions[0], vec![0.0]);
        assert_eq!(traj.positions[9], vec![4.0]);
        // Short: a triangle of 2 sqrt(L / a).
        let (_, report) = timed(&[vec![0.0], vec![0.1]], &limits(&[1.0], &[1.0]), 10);
        assert!((report.duration_s - 2.0 * 0.1_f64.sqrt()).abs() < 1e-3, "{}", report.duration_s);
    }

    #[test]
    fn limits_too_small_for_the_path_are_an_error_not_a_check_of_years() {
        // 1 rad at 1e-6 rad/s²: a triangle of 2000 s is timed; at 1e-7, 6325 s is refused, by both timings.
        let n = 1;
        let (curve, shape) = smooth(&[vec![0.0], vec![1.0]], &[-INF], &[INF], 0.01, &mut free).unwrap();
        let (_, report) = timed(&[vec![0.0], vec![1.0]], &limits(&[1.0], &[1e-6]), 10);
        assert!((report.duration_s - 2000.0).abs() < 1.0, "{}", report.duration_s);
        let slow = limits(&[1.0], &[1e-7]);
        let refused = time_optimal(&curve, shape, &slow, 10, &vec![-INF; n], &vec![INF; n]).unwrap_err();
        assert!(refused.to_string().contains("more than 3600 s"), "{refused}");
        let refused = crate::planning::post::timing::trapezoid(&curve, shape, &slow, 10, &[-INF], &[INF]).unwrap_err();
        assert!(refused.to_string().contains("too small for this path"), "{refused}");
    }

    #[test]
    fn a_reversing_joint_does_not_slow_the_whole_path() {
        // Joint 1 goes out and back while joint 0 travels: the trapezoid takes the worst piece for the whole path;
        // the time-optimal law slows only near the reversal.
        let path: Vec<Vec<f64>> =
            (0..=8).map(|k| vec![k as f64 * 0.25, (k as f64 * std::f64::consts::PI / 8.0).sin() * 0.6]).collect();
        let lim = limits(&[1.0, 1.0], &[2.0, 2.0]);
        let (_, report) = timed(&path, &lim, 48);
        let (curve, shape) = smooth(&path, &[-INF; 2], &[INF; 2], 0.01, &mut free).unwrap();
        let (trapezoid, _) =
            crate::planning::post::timing::smooth_and_time(&path, &[-INF; 2], &[INF; 2], &lim, 48, 0.01, &mut free)
                .unwrap();
        let slow = *trapezoid.times.last().unwrap();
        assert!(report.duration_s < 0.9 * slow, "{} vs {slow}", report.duration_s);
        assert!(report.max_velocity_ratio <= 1.0 + 1e-9, "{}", report.max_velocity_ratio);
        assert!(report.max_acceleration_ratio <= 1.0 + 1e-9, "{}", report.max_acceleration_ratio);
        assert!(report.at_limit_share > 0.9, "{}", report.at_limit_share);
        assert_eq!(shape, Shape::CubicSpline);
        // No faster law exists on this grid: scaling the limits down by 1% lengthens it.
        let slower = limits(&[0.99, 0.99], &[1.98, 1.98]);
        let (_, law) = time_law(&curve, shape, &slower).unwrap();
        assert!(law.duration > report.duration_s);
    }

    #[test]
    fn the_written_waypoints_keep_the_limits_by_differences_too() {
        let path = vec![vec![0.0, 0.0, 0.0], vec![0.8, 0.3, -0.2], vec![0.9, 1.2, 0.1], vec![1.7, 1.0, 0.6]];
        let lim = limits(&[1.0, 0.5, 2.0], &[3.0, 1.0, 2.0]);
        for waypoints in [48, 500] {
            let (traj, report) = timed(&path, &lim, waypoints);
            let (v, a) =
                crate::metrics::limit_ratios(&traj.times, &traj.positions, &lim.max_velocity, &lim.max_acceleration);
            assert!(v <= 1.0 + 1e-9 && a <= 1.0 + 1e-6, "{waypoints}: {v} {a}");
            assert!(report.max_velocity_ratio <= 1.0 + 1e-9 && report.max_acceleration_ratio <= 1.0 + 1e-9);
            assert!(traj.times.windows(2).all(|w| w[1] > w[0]));
            assert_eq!(report.checked_samples, (report.duration_s / CHECK_STEP).ceil() as usize + 1 + waypoints);
        }
    }

    #[test]
    fn a_polyline_stops_at_its_corners() {
        // The L path with a wall that refuses the spline's overshoot: two rest-to-rest legs of 1 rad at 1 rad/s,
        // 1 rad/s², triangles of 2 s each.
        let path = vec![vec![0.0, 0.0], vec![1.0, 0.0], vec![1.0, 1.0]];
        let (curve, shape) = smooth(&path, &[-INF; 2], &[INF; 2], 0.01, &mut |q: &[f64]| q[0] <= 1.05).unwrap();
        assert_eq!(shape, Shape::Linear);
        let (traj, report) =
            time_optimal(&curve, shape, &limits(&[1.0, 1.0], &[1.0, 1.0]), 401, &[-INF; 2], &[INF; 2]).unwrap();
        assert!((report.duration_s - 4.0).abs() < 2e-3, "{}", report.duration_s);
        assert!(report.max_acceleration_ratio <= 1.0 + 1e-9);
        let corner = traj.positions.iter().position(|q| (q[0] - 1.0).abs() < 1e-12 && q[1] > 1e-9).unwrap();
        assert!((traj.times[corner] - 2.0).abs() < 0.02, "{}", traj.times[corner]);
    }

    #[test]
    fn curvature_limits_the_speed_through_a_bend() {
        // A tight bend with generous speed limits: the acceleration θ'' ṡ² bounds the speed there; checked on the
        // continuous trajectory.
        let path = vec![vec![0.0, 0.0], vec![1.0, 0.05], vec![1.05, 1.0]];
        let (_, report) = timed(&path, &limits(&[10.0, 10.0], &[1.0, 1.0]), 48);
        assert!(report.max_acceleration_ratio <= 1.0 + 1e-9, "{}", report.max_acceleration_ratio);
        assert!(report.max_acceleration_ratio > 0.999);
        assert!(report.max_velocity_ratio < 0.5);
    }

    /// Every case of the TOPP-RA fixture (tests/reference/toppra_reference.py): the same curve under the same
    /// limits within 2% of TOPP-RA's duration, and within the limits on the continuous trajectory.
    #[test]
    fn durations_match_toppra() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/toppra_timing.json");
        let fixture: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
        let numbers =
            |v: &serde_json::Value| -> Vec<f64> { v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect() };
        let cases = fixture["cases"].as_array().unwrap();
        assert!(cases.len() >= 30);
        let (mut worst, mut wall) = (0.0_f64, Vec::new());
        for case in cases {
            let nodes: Vec<Vec<f64>> = case["nodes"].as_array().unwrap().iter().map(numbers).collect();
            let lim = limits(&numbers(&case["max_velocity"]), &numbers(&case["max_acceleration"]));
            let (_, report) = timed(&nodes, &lim, 48);
            let reference = case["toppra_duration_s"].as_f64().unwrap();
            let ratio = report.duration_s / reference;
            let name = case["name"].as_str().unwrap();
            assert!((ratio - 1.0).abs() <= 0.02, "{name}: {} s against TOPP-RA's {reference} s", report.duration_s);
            assert!(report.max_velocity_ratio <= 1.0 + 1e-9 && report.max_acceleration_ratio <= 1.0 + 1e-9, "{name}");
            worst = worst.max((ratio - 1.0).abs());
            wall.push(report.time_s);
        }
        let (mean, max) = (wall.iter().sum::<f64>() / wall.len() as f64, wall.iter().cloned().fold(0.0, f64::max));
        eprintln!(
            "largest deviation from TOPP-RA: {:.3}%; timing {:.2} ms mean, {:.2} ms max",
            100.0 * worst,
            1e3 * mean,
            1e3 * max
        );
    }

    #[test]
    fn the_estimate_is_close_to_the_law_on_the_reference_curves() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/toppra_timing.json");
        let fixture: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
        let numbers =
            |v: &serde_json::Value| -> Vec<f64> { v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect() };
        let mut worst = 0.0_f64;
        for case in fixture["cases"].as_array().unwrap() {
            let nodes: Vec<Vec<f64>> = case["nodes"].as_array().unwrap().iter().map(numbers).collect();
            let lim = limits(&numbers(&case["max_velocity"]), &numbers(&case["max_acceleration"]));
            let n = nodes[0].len();
            let (lower, upper) = (vec![-INF; n], vec![INF; n]);
            let (curve, shape) = smooth(&nodes, &lower, &upper, 0.01, &mut free).unwrap();
            let (exact, _) = time_optimal(&curve, shape, &lim, 48, &lower, &upper).unwrap();
            let estimate = time_optimal_estimate(&curve, shape, &lim, 48, &lower, &upper).unwrap();
            let (t_exact, t_estimate) = (exact.times[47], estimate.times[47]);
            // A coarser grid only takes the limits more cautiously: never faster.
            assert!(t_estimate >= t_exact * (1.0 - 1e-9), "{t_estimate} < {t_exact}");
            worst = worst.max(t_estimate / t_exact - 1.0);
            // The same path: the ends bit for bit, the waypoints between close.
            assert_eq!(estimate.positions[0], exact.positions[0]);
            assert_eq!(estimate.positions[47], exact.positions[47]);
        }
        eprintln!("the estimate's duration at most {:.2}% longer", 100.0 * worst);
        assert!(worst <= 0.05, "{worst}");
    }
}
