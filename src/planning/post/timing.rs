//! Smoothing of a planned joint path, and the trapezoid timing (`--timing trapezoid`; the default timing is
//! [`super::time_optimal`]'s, on the same curve).
//!
//! The planner (OMPL RRT*) returns a piecewise-linear joint-space path whose corners a robot cannot follow at
//! speed. [`smooth`] turns it into a curve, and [`smooth_and_time`] into a timed trajectory of `N` waypoints:
//!
//! 1. **Smoothing.** Consecutive duplicate nodes are dropped and a *natural cubic spline* (C2, zero second
//!    derivative at both ends) is fitted through all nodes, one spline per joint, all sharing the parameter `s`,
//!    the cumulative chord length (Euclidean joint-space distance between nodes), `s ∈ [0, L]`. A 2-node path
//!    gives a straight line.
//! 2. **Checking.** The spline interpolates the nodes but bulges between them, so it is checked against the
//!    position limits and the caller's collision check at samples no more than `check_resolution` apart in joint
//!    space. If any sample fails, the piecewise-linear path is used instead — it is checked the same way, and if
//!    even that fails the path is rejected with [`Error::Invalid`]. [`Shape`] reports which curve was used.
//! 3. **Timing.** A trapezoidal velocity profile along `s`: accelerate at `a_s`, cruise at `v_s`, decelerate, or a
//!    triangle when the path is too short to reach `v_s`. Joint `j` moves at `θ_j' ṡ` and accelerates at
//!    `θ_j'' ṡ² + θ_j' s̈`; on every spline segment `|θ_j'|` (a quadratic) and `|θ_j''|` (linear) are bounded
//!    *exactly* by their segment maxima `P` and `C`, so `P v_s ≤ v_max` and `C v_s² + P a_s ≤ a_max` on every segment
//!    and joint keep every joint's speed and acceleration within its limits at every instant, the spline's curvature
//!    included. Among the `(v_s, a_s)` pairs that satisfy them, the one with the shortest duration is chosen (a 1-D
//!    search over `v_s`: `a_s` follows from it).
//! 4. **Resampling.** `N` waypoints uniformly in time, `positions[k] = curve(s(t_k))`; the first and last waypoints
//!    are the first and last path nodes bit for bit.
//!
//! The linear fallback has corners, where a joint velocity that is not zero would have to change direction in no
//! time. It is therefore timed segment by segment, each rest to rest with its own trapezoid (straight segments have
//! no curvature): slower, but within the limits everywhere. The spline, when it passes, has no corners.

use crate::planning::post::time_optimal::{check, refuse_overlong, time_law, TimingReport};
use crate::Error;

/// Per-joint speed and acceleration limits (rad/s, rad/s², or m/s, m/s² for prismatic joints); all `> 0`.
#[derive(Clone, Debug, PartialEq)]
pub struct TimingLimits {
    pub max_velocity: Vec<f64>,
    pub max_acceleration: Vec<f64>,
}

/// `N` waypoints with their times: `times[0] = 0`, strictly increasing.
#[derive(Clone, Debug, PartialEq)]
pub struct TimedTrajectory {
    pub positions: Vec<Vec<f64>>,
    pub times: Vec<f64>,
}

/// Which curve the trajectory follows in the end.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Shape {
    /// The natural cubic spline through the path nodes passed every check.
    CubicSpline,
    /// The spline failed a check; the planner's piecewise-linear path is used.
    Linear,
}

/// Nodes closer than this (joint-space distance) count as duplicates: a near-zero chord would make the spline's
/// derivatives blow up.
const DUPLICATE_TOL: f64 = 1e-9;

/// Slack on the position-limit check, for rounding only: a polyline between two nodes that sit exactly on a limit
/// may land an ulp outside. Output positions are clamped back into the limits.
const LIMIT_TOL: f64 = 1e-12;

/// Smooth a planned joint path with a natural cubic spline (falling back to the path itself where the spline fails
/// a check), time it with a trapezoidal profile and resample it at `waypoints` instants uniform in time.
///
/// `path`: at least 2 nodes of `n` finite values each; `lower`/`upper`: joint position limits (may be ±inf);
/// `check_resolution`: the largest joint-space distance between two consecutive validity checks; `is_valid`: the
/// collision check of one configuration (position limits are checked here, not by it).
pub fn smooth_and_time(
    path: &[Vec<f64>],
    lower: &[f64],
    upper: &[f64],
    limits: &TimingLimits,
    waypoints: usize,
    check_resolution: f64,
    is_valid: &mut dyn FnMut(&[f64]) -> bool,
) -> Result<(TimedTrajectory, Shape), Error> {
    check_inputs(path, lower, upper, limits, waypoints, check_resolution)?;
    let (curve, shape) = smooth(path, lower, upper, check_resolution, is_valid)?;
    let (trajectory, _) = trapezoid(&curve, shape, limits, waypoints, lower, upper)?;
    Ok((trajectory, shape))
}

/// Time `curve` (from [`smooth`]) with the trapezoid (one per run between polyline corners), resample it at
/// `waypoints` instants uniform in time, and check it on the continuous trajectory as the time-optimal timing is.
pub fn trapezoid(
    curve: &Curve,
    shape: Shape,
    limits: &TimingLimits,
    waypoints: usize,
    lower: &[f64],
    upper: &[f64],
) -> Result<(TimedTrajectory, TimingReport), Error> {
    let started = std::time::Instant::now();
    let timing = match shape {
        Shape::CubicSpline => {
            Timing::single(Profile::new(curve.length(), path_limits(curve, 0..curve.segments(), limits)))
        }
        Shape::Linear => Timing::rest_at_corners(curve, limits),
    };
    refuse_overlong(timing.duration)?;
    let trajectory = resample(curve, &timing, waypoints, lower, upper);
    let mut report = check(curve, limits, timing.duration, waypoints, &mut |t| {
        let (s, s_dot, s_ddot) = timing.state(t);
        let (segment, offset) = curve.locate(s);
        (segment, offset, s_dot, s_ddot)
    });
    report.method = "trapezoid";
    report.time_s = started.elapsed().as_secs_f64();
    // What the same path takes at the fastest timing, for comparison (NaN where that timing fails).
    report.time_optimal_duration_s = time_law(curve, shape, limits).map_or(f64::NAN, |(_, law)| law.duration);
    Ok((trajectory, report))
}

/// Steps 1–2 alone: the natural cubic spline through the nodes of `path` (duplicates dropped), or the polyline
/// where the spline fails the position-limit or validity checks at `check_resolution`; for a timing of one's own.
pub fn smooth(
    path: &[Vec<f64>],
    lower: &[f64],
    upper: &[f64],
    check_resolution: f64,
    is_valid: &mut dyn FnMut(&[f64]) -> bool,
) -> Result<(Curve, Shape), Error> {
    if path.len() < 2 || path.iter().any(|q| q.len() != lower.len() || q.iter().any(|v| !v.is_finite())) {
        return Err(Error::Invalid("the path needs at least 2 nodes of finite joint values".into()));
    }
    let nodes = dedup_nodes(path);
    if nodes.len() < 2 {
        return Err(Error::Invalid("the path has zero length: all its nodes coincide".into()));
    }
    let spline = Curve::natural_spline(nodes.clone());
    if curve_is_valid(&spline, lower, upper, check_resolution, is_valid) {
        return Ok((spline, Shape::CubicSpline));
    }
    let linear = Curve::polyline(nodes);
    if !curve_is_valid(&linear, lower, upper, check_resolution, is_valid) {
        return Err(Error::Invalid(
            "neither the smoothed nor the piecewise-linear path is valid (collision or joint limit)".into(),
        ));
    }
    Ok((linear, Shape::Linear))
}

fn check_inputs(
    path: &[Vec<f64>],
    lower: &[f64],
    upper: &[f64],
    limits: &TimingLimits,
    waypoints: usize,
    check_resolution: f64,
) -> Result<(), Error> {
    let invalid = |m: String| Err(Error::Invalid(m));
    if path.len() < 2 {
        return invalid(format!("the path needs at least 2 nodes, got {}", path.len()));
    }
    let n = path[0].len();
    if n == 0 {
        return invalid("the path nodes have no joint values".into());
    }
    for (i, node) in path.iter().enumerate() {
        if node.len() != n {
            return invalid(format!("path node {i} has {} values, expected {n}", node.len()));
        }
        if node.iter().any(|v| !v.is_finite()) {
            return invalid(format!("path node {i} has a non-finite value"));
        }
    }
    for (name, v) in [
        ("lower limits", lower),
        ("upper limits", upper),
        ("max_velocity", &limits.max_velocity[..]),
        ("max_acceleration", &limits.max_acceleration[..]),
    ] {
        if v.len() != n {
            return invalid(format!("{name} have {} values, expected {n}", v.len()));
        }
    }
    for j in 0..n {
        if lower[j].is_nan() || upper[j].is_nan() || lower[j] > upper[j] {
            return invalid(format!("joint {j} has bad position limits [{}, {}]", lower[j], upper[j]));
        }
        let (v, a) = (limits.max_velocity[j], limits.max_acceleration[j]);
        if !(v.is_finite() && v > 0.0 && a.is_finite() && a > 0.0) {
            return invalid(format!("joint {j} needs finite, positive speed and acceleration limits, got {v} and {a}"));
        }
    }
    if waypoints < 2 {
        return invalid(format!("at least 2 waypoints are needed, got {waypoints}"));
    }
    if !(check_resolution.is_finite() && check_resolution > 0.0) {
        return invalid(format!("the check resolution must be finite and positive, got {check_resolution}"));
    }
    Ok(())
}

/// Drop nodes within [`DUPLICATE_TOL`] of the previous kept one; the last node of `path` is kept exactly so that
/// the trajectory ends on it.
fn dedup_nodes(path: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let mut kept: Vec<Vec<f64>> = vec![path[0].clone()];
    for node in &path[1..] {
        if distance(kept.last().unwrap(), node) > DUPLICATE_TOL {
            kept.push(node.clone());
        }
    }
    let last = path.last().unwrap();
    if kept.len() > 1 && kept.last().unwrap() != last {
        // The true last node was dropped as a near-duplicate of the previous kept node: end on the true one.
        *kept.last_mut().unwrap() = last.clone();
    }
    kept
}

fn distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f64>().sqrt()
}

/// A joint-space curve through `nodes`, piecewise cubic in the chord-length parameter `s`. With all second
/// derivatives zero it is exactly the polyline, so the spline and the fallback share one evaluator.
#[derive(Clone)]
pub struct Curve {
    /// `knots[i]` = cumulative chord length at node `i`; `knots[0] = 0`.
    knots: Vec<f64>,
    nodes: Vec<Vec<f64>>,
    /// `d²θ/ds²` at each node, per joint.
    second: Vec<Vec<f64>>,
}

/// The cubic of one joint on one segment, in `t = s − s_i ∈ [0, h]`: `y0 + b t + c t² + d t³`.
struct Cubic {
    y0: f64,
    b: f64,
    c: f64,
    d: f64,
}

impl Cubic {
    fn value(&self, t: f64) -> f64 {
        self.y0 + t * (self.b + t * (self.c + t * self.d))
    }
    fn slope(&self, t: f64) -> f64 {
        self.b + t * (2.0 * self.c + t * 3.0 * self.d)
    }
    fn curvature(&self, t: f64) -> f64 {
        2.0 * self.c + 6.0 * self.d * t
    }
    /// `max |slope|` on `[0, h]`.
    fn max_abs_slope(&self, h: f64) -> f64 {
        self.max_abs_slope_on(0.0, h)
    }
    /// `max |slope|` on `[t0, t1]`: the slope is a quadratic, so its extremes are at the ends or at its vertex.
    fn max_abs_slope_on(&self, t0: f64, t1: f64) -> f64 {
        let mut m = self.slope(t0).abs().max(self.slope(t1).abs());
        if self.d != 0.0 {
            let vertex = -self.c / (3.0 * self.d);
            if vertex > t0 && vertex < t1 {
                m = m.max(self.slope(vertex).abs());
            }
        }
        m
    }
    /// `max |curvature|` on `[t0, t1]`: the curvature is linear, so its extremes are at the ends.
    fn max_abs_curvature_on(&self, t0: f64, t1: f64) -> f64 {
        self.curvature(t0).abs().max(self.curvature(t1).abs())
    }
}

impl Curve {
    fn chord_knots(nodes: &[Vec<f64>]) -> Vec<f64> {
        let mut knots = Vec::with_capacity(nodes.len());
        knots.push(0.0);
        for w in nodes.windows(2) {
            knots.push(knots.last().unwrap() + distance(&w[0], &w[1]));
        }
        knots
    }

    fn polyline(nodes: Vec<Vec<f64>>) -> Curve {
        let knots = Curve::chord_knots(&nodes);
        let second = vec![vec![0.0; nodes[0].len()]; nodes.len()];
        Curve { knots, nodes, second }
    }

    /// Natural cubic spline: C2 at interior nodes, `θ'' = 0` at both ends. The second derivatives `M_i` solve
    /// `h_{i-1} M_{i-1} + 2(h_{i-1} + h_i) M_i + h_i M_{i+1} = 6 (Δ_i − Δ_{i-1})` (`Δ_i` the slope of chord `i`), a
    /// strictly diagonally dominant tridiagonal system, so the Thomas algorithm is stable. The matrix depends only
    /// on the knots: it is eliminated once and the right-hand sides of all joints are solved with it.
    fn natural_spline(nodes: Vec<Vec<f64>>) -> Curve {
        let mut curve = Curve::polyline(nodes);
        let m = curve.nodes.len() - 1; // segments
        if m < 2 {
            return curve; // two nodes: the natural spline is the line
        }
        let n = curve.nodes[0].len();
        let h: Vec<f64> = curve.knots.windows(2).map(|w| w[1] - w[0]).collect();
        // Unknowns M_1..M_{m-1}; row r (0-based) is node r+1. Forward elimination of the shared matrix.
        let rows = m - 1;
        let mut diag = vec![0.0; rows]; // eliminated diagonal
        let mut factor = vec![0.0; rows]; // multiplier that eliminated the sub-diagonal of row r
        for r in 0..rows {
            let i = r + 1;
            diag[r] = 2.0 * (h[i - 1] + h[i]);
            if r > 0 {
                factor[r] = h[i - 1] / diag[r - 1];
                diag[r] -= factor[r] * h[i - 1];
            }
        }
        let mut rhs = vec![0.0; rows];
        for j in 0..n {
            let y = |i: usize| curve.nodes[i][j];
            for r in 0..rows {
                let i = r + 1;
                rhs[r] = 6.0 * ((y(i + 1) - y(i)) / h[i] - (y(i) - y(i - 1)) / h[i - 1]);
                if r > 0 {
                    rhs[r] -= factor[r] * rhs[r - 1];
                }
            }
            for r in (0..rows).rev() {
                let above = if r + 1 < rows { h[r + 1] * curve.second[r + 2][j] } else { 0.0 };
                curve.second[r + 1][j] = (rhs[r] - above) / diag[r];
            }
        }
        curve
    }

    /// Total length `L` in `s` (joint-space chord length).
    pub fn length(&self) -> f64 {
        *self.knots.last().unwrap()
    }

    pub fn segments(&self) -> usize {
        self.knots.len() - 1
    }

    /// `s` at node `i`.
    pub fn knot(&self, i: usize) -> f64 {
        self.knots[i]
    }

    pub fn segment_length(&self, i: usize) -> f64 {
        self.knots[i + 1] - self.knots[i]
    }

    /// `max |θ_j'|` and `max |θ_j''|` over `[t0, t1]` into segment `i` (exact: the first is a quadratic, the second
    /// linear there).
    pub fn derivative_bounds(&self, i: usize, t0: f64, t1: f64, slope: &mut [f64], curvature: &mut [f64]) {
        for j in 0..slope.len() {
            let c = self.cubic(i, j);
            slope[j] = c.max_abs_slope_on(t0, t1);
            curvature[j] = c.max_abs_curvature_on(t0, t1);
        }
    }

    /// `θ(s)`, `θ'(s)` at `t` into segment `i`.
    pub fn point_and_slope(&self, i: usize, t: f64, q: &mut [f64], slope: &mut [f64]) {
        self.eval_in_segment(i, t, q);
        for j in 0..slope.len() {
            slope[j] = self.cubic(i, j).slope(t);
        }
    }

    /// The segment holding `s` and the offset into it.
    pub fn locate(&self, s: f64) -> (usize, f64) {
        let i = self.knots.partition_point(|&k| k <= s).clamp(1, self.segments()) - 1;
        (i, s - self.knots[i])
    }

    /// `θ'(s)` and `θ''(s)` at `t` into segment `i`.
    pub fn derivatives(&self, i: usize, t: f64, slope: &mut [f64], curvature: &mut [f64]) {
        for j in 0..slope.len() {
            let c = self.cubic(i, j);
            slope[j] = c.slope(t);
            curvature[j] = c.curvature(t);
        }
    }

    /// `θ'''` on segment `i` (constant there: the segments are cubics).
    pub fn third_derivatives(&self, i: usize, third: &mut [f64]) {
        for (j, out) in third.iter_mut().enumerate() {
            *out = 6.0 * self.cubic(i, j).d;
        }
    }

    /// Joint `j`'s cubic on segment `i` as `[y0, b, c, d]`: `θ_j = y0 + b t + c t² + d t³`, `t = s − s_i`.
    pub fn coefficients(&self, i: usize, j: usize) -> [f64; 4] {
        let c = self.cubic(i, j);
        [c.y0, c.b, c.c, c.d]
    }

    /// The first and last nodes.
    pub fn ends(&self) -> (&[f64], &[f64]) {
        (&self.nodes[0], self.nodes.last().unwrap())
    }

    fn cubic(&self, i: usize, j: usize) -> Cubic {
        let h = self.segment_length(i);
        let (y0, y1) = (self.nodes[i][j], self.nodes[i + 1][j]);
        let (m0, m1) = (self.second[i][j], self.second[i + 1][j]);
        Cubic { y0, b: (y1 - y0) / h - h * (2.0 * m0 + m1) / 6.0, c: m0 / 2.0, d: (m1 - m0) / (6.0 * h) }
    }

    /// The configuration at `t ∈ [0, h_i]` into segment `i`, written into `out`. The segment's ends return the
    /// nodes exactly, so the curve interpolates them without rounding.
    pub fn eval_in_segment(&self, i: usize, t: f64, out: &mut [f64]) {
        if t <= 0.0 {
            out.copy_from_slice(&self.nodes[i]);
        } else if t >= self.segment_length(i) {
            out.copy_from_slice(&self.nodes[i + 1]);
        } else {
            for (j, o) in out.iter_mut().enumerate() {
                *o = self.cubic(i, j).value(t);
            }
        }
    }

    /// The configuration at arc parameter `s`, clamped to `[0, L]`.
    pub fn eval(&self, s: f64, out: &mut [f64]) {
        // The segment whose start is the last knot ≤ s.
        let i = self.knots.partition_point(|&k| k <= s).clamp(1, self.segments()) - 1;
        self.eval_in_segment(i, s - self.knots[i], out);
    }

    /// Whether the tangent turns at interior node `i` (only a polyline has corners; the spline is C2).
    pub fn is_corner(&self, i: usize) -> bool {
        let (h0, h1) = (self.segment_length(i - 1), self.segment_length(i));
        (0..self.nodes[i].len()).any(|j| (self.cubic(i - 1, j).slope(h0) - self.cubic(i, j).slope(0.0)).abs() > 1e-9)
            && h0 > 0.0
            && h1 > 0.0
    }

    /// `max_s |dθ_j/ds|` over segment `i`, for every joint `j`, into `out`.
    fn max_abs_slopes(&self, i: usize, out: &mut [f64]) {
        let h = self.segment_length(i);
        for (j, o) in out.iter_mut().enumerate() {
            *o = self.cubic(i, j).max_abs_slope(h);
        }
    }
}

/// Check `curve` at samples at most `resolution` apart in joint space: position limits first (cheap), then
/// `is_valid`. The step in `s` on each segment is `resolution / B`, where `B ≥ |dθ/ds|` on the whole segment
/// (the norm of the per-joint slope maxima), so two consecutive samples are never farther apart than
/// `resolution`. Both ends of every segment are checked, so the nodes are too.
fn curve_is_valid(
    curve: &Curve,
    lower: &[f64],
    upper: &[f64],
    resolution: f64,
    is_valid: &mut dyn FnMut(&[f64]) -> bool,
) -> bool {
    let n = lower.len();
    let mut q = vec![0.0; n];
    let mut slopes = vec![0.0; n];
    for i in 0..curve.segments() {
        let h = curve.segment_length(i);
        curve.max_abs_slopes(i, &mut slopes);
        let bound = slopes.iter().map(|v| v * v).sum::<f64>().sqrt();
        let steps = ((h * bound / resolution).ceil() as usize).max(1);
        // The start of segment i is the end of segment i-1, already checked.
        let first = if i == 0 { 0 } else { 1 };
        for k in first..=steps {
            let t = if k == steps { h } else { h * k as f64 / steps as f64 };
            curve.eval_in_segment(i, t, &mut q);
            let within = (0..n).all(|j| q[j] >= lower[j] - LIMIT_TOL && q[j] <= upper[j] + LIMIT_TOL);
            if !within || !is_valid(&q) {
                return false;
            }
        }
    }
    true
}

/// Path-speed and path-acceleration limits `(v_s, a_s)` of the fastest trapezoid over `segments` of `curve` whose
/// joint speeds and accelerations stay within `limits` everywhere (see the module docs): per segment and joint,
/// `P v ≤ V` and `C v² + P a ≤ A` with `P = max|θ'|` and `C = max|θ''|` on the segment.
/// (P, C, V, A) for every piece of the segments and moving joint, and the segments' length. The bound is exact per
/// piece but pairs the largest slope with the largest curvature: pieces shorter than the segments keep it close to
/// the truth.
fn piece_bounds(curve: &Curve, segments: std::ops::Range<usize>, limits: &TimingLimits) -> (Vec<[f64; 4]>, f64) {
    let n = limits.max_velocity.len();
    let mut bounds: Vec<[f64; 4]> = Vec::with_capacity(segments.len() * n * BOUND_PIECES);
    let mut length = 0.0;
    for i in segments {
        let h = curve.segment_length(i);
        length += h;
        for j in 0..n {
            let cubic = curve.cubic(i, j);
            for k in 0..BOUND_PIECES {
                let (t0, t1) = (h * k as f64 / BOUND_PIECES as f64, h * (k + 1) as f64 / BOUND_PIECES as f64);
                let (p, c) = (cubic.max_abs_slope_on(t0, t1), cubic.max_abs_curvature_on(t0, t1));
                if p > 0.0 || c > 0.0 {
                    bounds.push([p, c, limits.max_velocity[j], limits.max_acceleration[j]]);
                }
            }
        }
    }
    (bounds, length)
}

fn path_limits(curve: &Curve, segments: std::ops::Range<usize>, limits: &TimingLimits) -> (f64, f64) {
    let (bounds, length) = piece_bounds(curve, segments, limits);
    // The highest cruise speed: speed limits, and curvature alone must leave some acceleration (C v² < A).
    let mut v_top = f64::INFINITY;
    for &[p, c, v, a] in &bounds {
        if p > 0.0 {
            v_top = v_top.min(v / p);
        }
        if c > 0.0 {
            v_top = v_top.min((a / c).sqrt());
        }
    }
    // The acceleration left at cruise speed v.
    let accel_at = |speed: f64| -> f64 {
        bounds
            .iter()
            .filter(|b| b[0] > 0.0)
            .map(|&[p, c, _, a]| (a - c * speed * speed) / p)
            .fold(f64::INFINITY, f64::min)
    };
    // Duration of the profile that cruises at `speed`, or infinity where that speed cannot be reached on the
    // path (then the triangle through a lower speed is the same profile, found at that lower speed).
    let duration = |speed: f64| -> f64 {
        let a = accel_at(speed);
        if !(a > 0.0) || speed * speed > a * length {
            return f64::INFINITY;
        }
        length / speed + speed / a
    };
    // The reachable speeds form an interval (0, v_reach]: speed² / a(speed) grows with speed. Find its end.
    let (mut lo, mut hi) = (0.0, v_top);
    if duration(hi).is_finite() {
        lo = hi;
    } else {
        for _ in 0..100 {
            let mid = 0.5 * (lo + hi);
            if duration(mid).is_finite() {
                lo = mid;
            } else {
                hi = mid;
            }
        }
    }
    let v_reach = lo;
    // Minimise the duration over (0, v_reach]: a scan, then golden-section refinement around the best sample.
    const SCAN: usize = 64;
    let mut best = v_reach;
    for k in 1..=SCAN {
        let v = v_reach * k as f64 / SCAN as f64;
        if duration(v) < duration(best) {
            best = v;
        }
    }
    let (mut a, mut b) = ((best - v_reach / SCAN as f64).max(0.0), (best + v_reach / SCAN as f64).min(v_reach));
    let ratio = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..60 {
        let (x1, x2) = (b - ratio * (b - a), a + ratio * (b - a));
        if duration(x1) <= duration(x2) {
            b = x2;
        } else {
            a = x1;
        }
    }
    let refined = 0.5 * (a + b);
    let speed = if duration(refined) < duration(best) { refined } else { best };
    // The curve has positive length, so some joint moves and both limits are finite and positive.
    let accel = accel_at(speed);
    debug_assert!(speed > 0.0 && speed.is_finite() && accel > 0.0 && accel.is_finite());
    (speed, accel)
}

/// Pieces per spline segment over which slope and curvature are bounded for the timing.
const BOUND_PIECES: usize = 16;

/// The time law `s(t)`: one profile per piece of the curve, each rest to rest.
struct Timing {
    /// `(s at the piece's start, t at the piece's start, profile)`.
    pieces: Vec<(f64, f64, Profile)>,
    duration: f64,
}

impl Timing {
    fn single(profile: Profile) -> Timing {
        Timing { duration: profile.duration, pieces: vec![(0.0, 0.0, profile)] }
    }

    /// Rest at every corner of a polyline: each run of collinear segments gets its own trapezoid.
    fn rest_at_corners(curve: &Curve, limits: &TimingLimits) -> Timing {
        let mut pieces = Vec::new();
        let (mut first, mut t) = (0, 0.0);
        for i in 0..curve.segments() {
            let last = i + 1 == curve.segments();
            if last || curve.is_corner(i + 1) {
                let length = curve.knots[i + 1] - curve.knots[first];
                let profile = Profile::new(length, path_limits(curve, first..i + 1, limits));
                pieces.push((curve.knots[first], t, profile));
                t += profile.duration;
                first = i + 1;
            }
        }
        Timing { pieces, duration: t }
    }

    fn s_at(&self, t: f64) -> f64 {
        self.state(t).0
    }

    /// (s, ṡ, s̈) at time `t`.
    fn state(&self, t: f64) -> (f64, f64, f64) {
        // The piece whose start time is the last one ≤ t.
        let k = self.pieces.partition_point(|p| p.1 <= t).max(1) - 1;
        let (s0, t0, profile) = &self.pieces[k];
        let (speed, accel) = profile.speed_at(t - t0);
        (s0 + profile.s_at(t - t0), speed, accel)
    }
}

/// A trapezoidal (or, for short paths, triangular) rest-to-rest profile along `s ∈ [0, length]`.
#[derive(Clone, Copy, Debug)]
struct Profile {
    length: f64,
    accel: f64,
    /// Cruise speed, or the peak speed of a triangular profile (then below the path-speed limit).
    peak_speed: f64,
    /// Duration of the acceleration phase (= of the deceleration phase).
    t_accel: f64,
    duration: f64,
}

impl Profile {
    fn new(length: f64, (v_max, accel): (f64, f64)) -> Profile {
        let (peak_speed, t_cruise) = if v_max * v_max / accel >= length {
            // Accelerating to v_max and back would take more than the whole path: a triangle.
            ((accel * length).sqrt(), 0.0)
        } else {
            (v_max, (length - v_max * v_max / accel) / v_max)
        };
        let t_accel = peak_speed / accel;
        Profile { length, accel, peak_speed, t_accel, duration: 2.0 * t_accel + t_cruise }
    }

    /// (ṡ, s̈) at `t`.
    fn speed_at(&self, t: f64) -> (f64, f64) {
        if t < self.t_accel {
            (self.accel * t, self.accel)
        } else if t < self.duration - self.t_accel {
            (self.peak_speed, 0.0)
        } else {
            (self.accel * (self.duration - t).max(0.0), -self.accel)
        }
    }

    fn s_at(&self, t: f64) -> f64 {
        let s = if t <= self.t_accel {
            0.5 * self.accel * t * t
        } else if t < self.duration - self.t_accel {
            0.5 * self.peak_speed * self.t_accel + self.peak_speed * (t - self.t_accel)
        } else {
            let left = (self.duration - t).max(0.0);
            self.length - 0.5 * self.accel * left * left
        };
        s.clamp(0.0, self.length)
    }
}

fn resample(curve: &Curve, timing: &Timing, waypoints: usize, lower: &[f64], upper: &[f64]) -> TimedTrajectory {
    let last = waypoints - 1;
    let mut positions = Vec::with_capacity(waypoints);
    let mut times = Vec::with_capacity(waypoints);
    for k in 0..waypoints {
        let t = if k == last { timing.duration } else { timing.duration * k as f64 / last as f64 };
        let q = if k == 0 {
            curve.nodes[0].clone()
        } else if k == last {
            curve.nodes.last().unwrap().clone()
        } else {
            let mut q = vec![0.0; lower.len()];
            curve.eval(timing.s_at(t), &mut q);
            // Only rounding can put a checked curve outside the limits (see LIMIT_TOL).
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

#[cfg(test)]
mod tests {
    use super::*;

    const INF: f64 = f64::INFINITY;

    fn limits(n: usize, v: f64, a: f64) -> TimingLimits {
        TimingLimits { max_velocity: vec![v; n], max_acceleration: vec![a; n] }
    }

    fn free(_: &[f64]) -> bool {
        true
    }

    /// A 3-joint path with corners and uneven segments, well inside ±inf limits.
    fn zigzag() -> Vec<Vec<f64>> {
        vec![vec![0.0, 0.0, 0.0], vec![0.8, 0.3, -0.2], vec![0.9, 1.2, 0.1], vec![1.7, 1.0, 0.6], vec![2.0, 0.2, 0.4]]
    }

    /// The L-shaped 2-D path (0,0) → (1,0) → (1,1): its natural spline overshoots to x ≈ 1.094 on the second leg
    /// and dips to y ≈ −0.094 on the first, while the polyline stays in the unit square.
    fn corner() -> Vec<Vec<f64>> {
        vec![vec![0.0, 0.0], vec![1.0, 0.0], vec![1.0, 1.0]]
    }

    #[test]
    fn endpoints_are_exact() {
        let path = zigzag();
        let lim = limits(3, 1.3, 2.1);
        let (traj, shape) = smooth_and_time(&path, &[-INF; 3], &[INF; 3], &lim, 48, 0.01, &mut free).unwrap();
        assert_eq!(shape, Shape::CubicSpline);
        assert_eq!(traj.positions.len(), 48);
        assert_eq!(traj.times.len(), 48);
        assert_eq!(traj.positions[0], path[0]);
        assert_eq!(traj.positions[47], path[4]);
        assert_eq!(traj.times[0], 0.0);
    }

    #[test]
    fn times_increase_and_joint_speeds_respect_limits() {
        let path = zigzag();
        let lim = TimingLimits { max_velocity: vec![1.0, 0.5, 2.0], max_acceleration: vec![3.0, 1.0, 2.0] };
        // Joint 1 peaks at node 2 (1.2): the polyline touches that limit, the spline overshoots it.
        for (upper, expected) in [(INF, Shape::CubicSpline), (1.2, Shape::Linear)] {
            let hi = [INF, upper, INF];
            let (traj, shape) = smooth_and_time(&path, &[-INF; 3], &hi, &lim, 4000, 0.01, &mut free).unwrap();
            assert_eq!(shape, expected);
            assert!(traj.times.windows(2).all(|w| w[1] > w[0]));
            let mut fastest = [0.0_f64; 3];
            for k in 1..traj.times.len() {
                let dt = traj.times[k] - traj.times[k - 1];
                for j in 0..3 {
                    let v = (traj.positions[k][j] - traj.positions[k - 1][j]).abs() / dt;
                    assert!(v <= lim.max_velocity[j] * (1.0 + 1e-6), "{shape:?} joint {j} at {k}: {v}");
                    fastest[j] = fastest[j].max(v / lim.max_velocity[j]);
                }
            }
            // The profile is not needlessly slow: some joint gets close to its speed or acceleration limit.
            let (_, accel) = fd_peaks(&traj, &lim);
            let tightest = fastest.iter().chain(&accel).cloned().fold(0.0, f64::max);
            assert!(tightest > 0.97, "{shape:?}: fastest joint only reaches {tightest} of its limit");
        }
    }

    /// The largest `|Δq/Δt|` and `|Δ²q/Δt²|` of each joint over the waypoints, relative to its limits (the first
    /// and last waypoints at rest).
    fn fd_peaks(traj: &TimedTrajectory, lim: &TimingLimits) -> (Vec<f64>, Vec<f64>) {
        let (p, t) = (&traj.positions, &traj.times);
        let n = p[0].len();
        let (mut v, mut a) = (vec![0.0_f64; n], vec![0.0_f64; n]);
        for k in 1..p.len() {
            let dt = t[k] - t[k - 1];
            for j in 0..n {
                v[j] = v[j].max((p[k][j] - p[k - 1][j]).abs() / dt / lim.max_velocity[j]);
                if k + 1 < p.len() {
                    let dt2 = t[k + 1] - t[k];
                    let acc = ((p[k + 1][j] - p[k][j]) / dt2 - (p[k][j] - p[k - 1][j]) / dt) / (0.5 * (dt + dt2));
                    a[j] = a[j].max(acc.abs() / lim.max_acceleration[j]);
                }
            }
        }
        (v, a)
    }

    #[test]
    fn joint_accelerations_respect_limits_on_curved_splines() {
        // Fast joints with low acceleration limits: the curvature term θ'' ṡ² dominates.
        let lim = TimingLimits { max_velocity: vec![3.0, 3.0, 3.0], max_acceleration: vec![1.0, 0.5, 2.0] };
        for path in [zigzag(), corner()] {
            let n = path[0].len();
            let lim = TimingLimits {
                max_velocity: lim.max_velocity[..n].to_vec(),
                max_acceleration: lim.max_acceleration[..n].to_vec(),
            };
            let (traj, shape) =
                smooth_and_time(&path, &[-INF; 3][..n], &[INF; 3][..n], &lim, 20_001, 0.01, &mut free).unwrap();
            assert_eq!(shape, Shape::CubicSpline);
            let (speed, accel) = fd_peaks(&traj, &lim);
            for j in 0..n {
                assert!(speed[j] <= 1.0 + 1e-6, "joint {j} speed at {} of its limit", speed[j]);
                assert!(accel[j] <= 1.0 + 1e-3, "joint {j} acceleration at {} of its limit", accel[j]);
            }
            // And not needlessly slow: a single trapezoid cannot use the limit everywhere (the curvature
            // term needs its share at cruise speed), but some joint uses most of it.
            assert!(accel.iter().cloned().fold(0.0, f64::max) > 0.6, "{accel:?}");
        }
    }

    #[test]
    fn linear_fallback_stops_at_corners_and_respects_limits() {
        let path = corner();
        let mut wall = |q: &[f64]| q[0] <= 1.05;
        let lim = limits(2, 1.0, 1.0);
        let (traj, shape) = smooth_and_time(&path, &[-INF; 2], &[INF; 2], &lim, 4001, 0.01, &mut wall).unwrap();
        assert_eq!(shape, Shape::Linear);
        let (speed, accel) = fd_peaks(&traj, &lim);
        assert!(speed.iter().chain(&accel).all(|&r| r <= 1.0 + 1e-3), "{speed:?} {accel:?}");
        // Two rest-to-rest legs of 1 rad at 1 rad/s, 1 rad/s²: triangles of 2 s each.
        assert!((traj.times[4000] - 4.0).abs() < 1e-9, "{}", traj.times[4000]);
        let corner_index = traj.positions.iter().position(|q| q[0] == 1.0 && q[1] == 0.0).unwrap();
        assert!((traj.times[corner_index] - 2.0).abs() < 1e-3);
    }

    #[test]
    fn path_acceleration_respects_limit_on_linear_segments() {
        // A straight line: no curvature, so the joint accelerations are exactly θ' s̈, bounded by the limits.
        let path = vec![vec![0.0, 0.0], vec![2.0, -1.0]];
        let lim = TimingLimits { max_velocity: vec![1.0, 1.0], max_acceleration: vec![1.0, 2.0] };
        let (traj, _) = smooth_and_time(&path, &[-INF; 2], &[INF; 2], &lim, 3001, 0.01, &mut free).unwrap();
        let p = &traj.positions;
        let dt = traj.times[1] - traj.times[0];
        for k in 1..p.len() - 1 {
            for j in 0..2 {
                let acc = (p[k + 1][j] - 2.0 * p[k][j] + p[k - 1][j]).abs() / (dt * dt);
                // Second differences straddling a phase switch see an average, never more than the limit.
                assert!(acc <= lim.max_acceleration[j] * (1.0 + 1e-4), "joint {j} at {k}: {acc}");
            }
        }
    }

    #[test]
    fn spline_passes_through_nodes_and_is_c2_and_natural() {
        let curve = Curve::natural_spline(zigzag());
        let mut q = vec![0.0; 3];
        for (i, node) in curve.nodes.iter().enumerate() {
            curve.eval(curve.knots[i], &mut q);
            assert_eq!(&q, node);
        }
        // Inside the segments the cubics themselves meet at the nodes, with matching slope and curvature.
        for i in 1..curve.segments() {
            let h = curve.segment_length(i - 1);
            for j in 0..3 {
                let (left, right) = (curve.cubic(i - 1, j), curve.cubic(i, j));
                assert!((left.value(h) - curve.nodes[i][j]).abs() < 1e-12);
                assert!((right.value(0.0) - curve.nodes[i][j]).abs() < 1e-12);
                assert!((left.slope(h) - right.slope(0.0)).abs() < 1e-10);
                let curv_l = 2.0 * left.c + 6.0 * left.d * h;
                assert!((curv_l - 2.0 * right.c).abs() < 1e-10);
            }
        }
        let last = curve.segments() - 1;
        for j in 0..3 {
            assert_eq!(curve.cubic(0, j).c, 0.0); // θ''(0) = 2c
            let end = curve.cubic(last, j);
            assert!((2.0 * end.c + 6.0 * end.d * curve.segment_length(last)).abs() < 1e-10);
        }
    }

    #[test]
    fn two_node_path_is_a_straight_line() {
        let path = vec![vec![0.0, 1.0, -1.0], vec![0.5, 0.0, 1.0]];
        let (traj, shape) =
            smooth_and_time(&path, &[-INF; 3], &[INF; 3], &limits(3, 1.0, 1.0), 20, 0.01, &mut free).unwrap();
        assert_eq!(shape, Shape::CubicSpline);
        let dir: Vec<f64> = (0..3).map(|j| path[1][j] - path[0][j]).collect();
        for q in &traj.positions {
            let w = (q[0] - path[0][0]) / dir[0];
            for j in 0..3 {
                assert!((q[j] - (path[0][j] + w * dir[j])).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn duplicate_nodes_are_dropped() {
        let path = vec![vec![0.0, 0.0], vec![0.0, 0.0], vec![1.0, 0.0], vec![1.0, 0.0], vec![1.0, 1.0 + 1e-12]];
        let nodes = dedup_nodes(&path);
        assert_eq!(nodes.len(), 3);
        let (traj, _) =
            smooth_and_time(&path, &[-INF; 2], &[INF; 2], &limits(2, 1.0, 1.0), 10, 0.01, &mut free).unwrap();
        assert_eq!(traj.positions.last().unwrap(), path.last().unwrap());
        assert!(traj.positions.iter().flatten().all(|v| v.is_finite()));

        let still = vec![vec![0.3, 0.3], vec![0.3, 0.3]];
        let err = smooth_and_time(&still, &[-INF; 2], &[INF; 2], &limits(2, 1.0, 1.0), 10, 0.01, &mut free);
        assert!(matches!(err, Err(Error::Invalid(_))));
    }

    #[test]
    fn falls_back_to_linear_when_only_the_spline_hits_an_obstacle() {
        let path = corner();
        // A wall at x > 1.05: the polyline never goes past x = 1, the spline's overshoot does.
        let mut wall = |q: &[f64]| q[0] <= 1.05;
        let lim = limits(2, 1.0, 1.0);
        let (traj, shape) = smooth_and_time(&path, &[-INF; 2], &[INF; 2], &lim, 200, 0.01, &mut wall).unwrap();
        assert_eq!(shape, Shape::Linear);
        // Every waypoint lies on one of the two legs.
        for q in &traj.positions {
            let on_first = q[1].abs() < 1e-12 && (0.0..=1.0).contains(&q[0]);
            let on_second = (q[0] - 1.0).abs() < 1e-12 && (0.0..=1.0).contains(&q[1]);
            assert!(on_first || on_second, "{q:?} is off the polyline");
        }
        // Without the wall the spline is kept.
        let (_, shape) = smooth_and_time(&path, &[-INF; 2], &[INF; 2], &lim, 200, 0.01, &mut free).unwrap();
        assert_eq!(shape, Shape::CubicSpline);
    }

    #[test]
    fn joint_limit_violation_falls_back_to_linear() {
        // Upper limit x ≤ 1 and lower y ≥ 0: the polyline touches both, the spline crosses both.
        let (traj, shape) =
            smooth_and_time(&corner(), &[-INF, 0.0], &[1.0, INF], &limits(2, 1.0, 1.0), 100, 0.01, &mut free).unwrap();
        assert_eq!(shape, Shape::Linear);
        assert!(traj.positions.iter().all(|q| q[0] <= 1.0 && q[1] >= 0.0));
    }

    #[test]
    fn invalid_polyline_is_an_error() {
        // An obstacle on the first leg: the spline dips below it but the polyline runs straight through it.
        let mut disc = |q: &[f64]| (q[0] - 0.5).powi(2) + (q[1] - 0.0).powi(2) > 0.2 * 0.2;
        let lim = limits(2, 1.0, 1.0);
        let err = smooth_and_time(&corner(), &[-INF; 2], &[INF; 2], &lim, 48, 0.01, &mut disc).unwrap_err();
        let msg = err.to_string();
        assert!(matches!(err, Error::Invalid(_)));
        assert!(msg.contains("piecewise-linear") && !msg.contains('\n'), "{msg}");

        // A node outside the position limits fails both curves too.
        let err = smooth_and_time(&corner(), &[-INF; 2], &[0.9, INF], &lim, 48, 0.01, &mut free).unwrap_err();
        assert!(matches!(err, Error::Invalid(_)));
    }

    #[test]
    fn checks_are_no_farther_apart_than_the_resolution() {
        let mut checked: Vec<Vec<f64>> = Vec::new();
        // Reject nothing but record every configuration; the spline pass alone is recorded.
        let mut record = |q: &[f64]| {
            checked.push(q.to_vec());
            true
        };
        let path = zigzag();
        let res = 0.02;
        smooth_and_time(&path, &[-INF; 3], &[INF; 3], &limits(3, 1.0, 1.0), 48, res, &mut record).unwrap();
        assert_eq!(&checked[0], &path[0]);
        assert_eq!(checked.last().unwrap(), path.last().unwrap());
        for w in checked.windows(2) {
            assert!(distance(&w[0], &w[1]) <= res * (1.0 + 1e-9));
        }
        // Every node is checked.
        for node in &path {
            assert!(checked.contains(node));
        }
    }

    #[test]
    fn short_path_gets_a_triangular_profile() {
        // Reaching 1 rad/s at 1 rad/s² takes 0.5 rad; the path is 0.1 rad long.
        let path = vec![vec![0.0], vec![0.1]];
        let lim = limits(1, 1.0, 1.0);
        let (traj, _) = smooth_and_time(&path, &[-INF], &[INF], &lim, 101, 0.01, &mut free).unwrap();
        let expected = 2.0 * (0.1_f64 / 1.0).sqrt();
        assert!((traj.times[100] - expected).abs() < 1e-12);
        // Peak at the middle, sqrt(a L) ≈ 0.316 rad/s, well below the 1 rad/s limit; the central difference
        // around a triangle's apex averages v_peak − a|t − t_mid| over ±dt, i.e. v_peak − a dt / 2.
        let dt = traj.times[51] - traj.times[50];
        let mid = (traj.positions[51][0] - traj.positions[49][0]) / (2.0 * dt);
        assert!((mid - (0.1_f64.sqrt() - 0.5 * dt)).abs() < 1e-9, "{mid}");
        assert!((traj.positions[50][0] - 0.05).abs() < 1e-12);

        let p = Profile::new(0.1, (1.0, 1.0));
        assert!(p.peak_speed < 1.0);
        assert_eq!(p.duration, 2.0 * p.t_accel);
    }

    #[test]
    fn long_path_gets_a_trapezoidal_profile() {
        // 4 rad at 1 rad/s, 2 rad/s²: 0.5 s up, 3.5 s cruise, 0.5 s down.
        let p = Profile::new(4.0, (1.0, 2.0));
        assert!((p.duration - 4.5).abs() < 1e-12);
        assert!((p.s_at(0.5) - 0.25).abs() < 1e-12);
        assert!((p.s_at(2.0) - 1.75).abs() < 1e-12);
        assert!((p.s_at(4.0) - 3.75).abs() < 1e-12);
        assert_eq!(p.s_at(4.5), 4.0);
        let path = vec![vec![0.0, 0.0], vec![4.0, 0.0]];
        let lim = TimingLimits { max_velocity: vec![1.0, 0.1], max_acceleration: vec![2.0, 0.1] };
        let (traj, _) = smooth_and_time(&path, &[-INF; 2], &[INF; 2], &lim, 10, 0.01, &mut free).unwrap();
        assert!((traj.times[9] - 4.5).abs() < 1e-12);
    }

    #[test]
    fn bad_inputs_are_rejected() {
        let lim = limits(2, 1.0, 1.0);
        let ok = corner();
        let run = |path: &[Vec<f64>], lo: &[f64], lim: &TimingLimits, n: usize, res: f64| {
            smooth_and_time(path, lo, &[INF; 2], lim, n, res, &mut free)
        };
        assert!(run(&ok[..1], &[-INF; 2], &lim, 48, 0.01).is_err());
        assert!(run(&[vec![0.0, 0.0], vec![1.0]], &[-INF; 2], &lim, 48, 0.01).is_err());
        assert!(run(&[vec![0.0, f64::NAN], vec![1.0, 0.0]], &[-INF; 2], &lim, 48, 0.01).is_err());
        assert!(run(&ok, &[-INF; 3], &lim, 48, 0.01).is_err());
        assert!(run(&ok, &[-INF; 2], &limits(2, 0.0, 1.0), 48, 0.01).is_err());
        assert!(run(&ok, &[-INF; 2], &lim, 1, 0.01).is_err());
        assert!(run(&ok, &[-INF; 2], &lim, 48, 0.0).is_err());
        assert!(run(&ok, &[-INF; 2], &lim, 48, 0.01).is_ok());
    }
}
