//! Jerk-limited timing (`--max-jerk`): the time-optimal law with its path speed averaged over a moving window of
//! τ seconds, then slowed down uniformly.
//!
//! The time-optimal law switches its path acceleration `s̈` abruptly, so its joint jerk is unbounded. Averaging the
//! path speed over a window (an FIR filter, as in Biagiotti & Melchiorri, "FIR filters for online trajectory
//! planning with time- and frequency-domain specifications", 2012) turns each jump of `s̈` into a ramp over τ:
//! `ṡ_τ(t) = (s(t) − s(t − τ)) / τ`, so `s⃛_τ = (s̈(t) − s̈(t − τ)) / τ` is bounded, the motion keeps its path and
//! ends, and lasts `T + τ`. The averaged law can exceed a limit where the limits vary along the path; a uniform
//! slow-down by `k` divides joint speeds, accelerations and jerks by exactly `k`, `k²`, `k³`, so the smallest `k ≥ 1`
//! that brings all three within their limits at every checked instant follows from the averaged law's ratios. The
//! window is searched (a log-spaced scan, then a golden-section search around the best) for the shortest
//! `k (T + τ)`: a short window leaves high jerk (a large `k`), a long one adds its own length.
//!
//! Where the path itself bends sharply, `θ''' ṡ³` alone can exceed the limit at the time-optimal speed, and a
//! uniform slow-down would slow the whole motion for it. So the base law is also re-timed with speed caps from
//! that term (`|θ'''_j| ṡ³ ≤ c J_j` at every grid point, for a few fractions c), and the shortest result is kept.
//!
//! Joint jerk along the path: `q⃛ = θ' s⃛ + 3 θ'' ṡ s̈ + θ''' ṡ³`, with `θ'''` the spline's piecewise-constant third
//! derivative. A polyline (where the spline failed a check) stops at its corners, where its direction turns: each
//! stretch between two stops is averaged and slowed down on its own (an average across a corner would pass it
//! moving), so the plan still stops there, at rest, with finite jerk.

use std::sync::Arc;

use crate::error::{Error, Result};
use crate::planning::post::time_optimal::{
    fit, refuse_overlong, speed_caps, uniform_times, Grid, TimeLaw, TimingReport, AT_LIMIT, CHECK_STEP,
};
use crate::planning::post::timing::{Curve, Shape, TimingLimits};

/// The shortest window searched (s): the check samples every [`CHECK_STEP`], and a ramp much shorter than that
/// could fall between two samples.
pub const MIN_WINDOW: f64 = 5e-3;
/// Windows of the log-spaced scan.
const SCAN: usize = 16;
/// Golden-section steps after the scan.
const REFINE_STEPS: usize = 16;
/// The search samples the averaged law at most this far apart (a fraction of the window) and at most
/// [`CHECK_STEP`] / 2.
const SAMPLES_PER_WINDOW: f64 = 8.0;
/// Tries at raising the slow-down where the final 1 ms check still finds a ratio above 1 (its instants are not
/// the search's).
const MAX_BUMPS: usize = 8;
/// Relative extra slow-down of each such raise.
const BUMP_MARGIN: f64 = 1e-6;
/// The fractions c of the jerk limit that the path's own term `θ''' ṡ³` may take at the base law's speed (none:
/// the time-optimal law itself).
const CAP_FRACTIONS: [Option<f64>; 5] = [None, Some(0.9), Some(0.7), Some(0.5), Some(0.3)];
/// A result this close to the time-optimal duration (relative) ends the search over the fractions.
const GOOD_ENOUGH: f64 = 0.01;

/// The averaged and slowed-down law over a time-optimal law: path position and its first three time derivatives
/// at any instant. One section per stretch of the base law between two stops (one for a spline).
#[derive(Clone, Debug)]
pub struct JerkSmoothing {
    sections: Vec<Section>,
    /// `s` at each grid point, and `∫₀^{t_g} s dt`.
    start_s: Arc<Vec<f64>>,
    integral: Arc<Vec<f64>>,
}

/// A rest-to-rest stretch of the base law, averaged over `window` and slowed down by `scale`.
#[derive(Clone, Copy, Debug)]
struct Section {
    /// The base law's times and path positions at both ends, and `∫₀^{t0} s dt`.
    t0: f64,
    t1: f64,
    s0: f64,
    s1: f64,
    area0: f64,
    area1: f64,
    /// τ (s) and k ≥ 1.
    window: f64,
    scale: f64,
    /// Where it begins on the output's clock.
    begins: f64,
}

impl Section {
    fn duration(&self) -> f64 {
        self.scale * (self.t1 - self.t0 + self.window)
    }
}

/// Where the smoothed law is at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathState {
    /// Grid piece and the distance into it.
    pub piece: usize,
    pub into_piece: f64,
    pub s_dot: f64,
    pub s_ddot: f64,
    pub s_dddot: f64,
}

impl PathState {
    /// The curve segment and the offset into it.
    pub fn on_curve(&self, grid: &Grid) -> (usize, f64) {
        let (segment, t0, t1) = grid.span(self.piece);
        (segment, (t0 + self.into_piece).min(t1))
    }
}

/// `∫ s dt` over the first `tau` of a piece that starts at `s0` with speed `v0` and acceleration `a`.
fn piece_area(s0: f64, v0: f64, a: f64, tau: f64) -> f64 {
    s0 * tau + v0 * tau * tau / 2.0 + a * tau * tau * tau / 6.0
}

impl JerkSmoothing {
    /// The tables of `law` on `grid`, cut into sections at every interior stop, each averaged over `window` and
    /// slowed down by `scale`.
    pub fn new(grid: &Grid, law: &TimeLaw, window: f64, scale: f64) -> JerkSmoothing {
        let pieces = grid.pieces();
        let mut start_s = Vec::with_capacity(pieces + 1);
        let mut integral = Vec::with_capacity(pieces + 1);
        let (mut s, mut area) = (0.0, 0.0);
        for g in 0..pieces {
            start_s.push(s);
            integral.push(area);
            area += piece_area(s, law.speed_at(g), law.acceleration(g), law.time(g + 1) - law.time(g));
            s += grid.length(g);
        }
        start_s.push(s);
        integral.push(area);
        // Sections end where the base law stops (ṡ = 0 at an interior grid point: a polyline's corners).
        let mut stops = vec![0];
        stops.extend((1..pieces).filter(|&g| law.speed_at(g) == 0.0));
        stops.push(pieces);
        let mut sections = Vec::with_capacity(stops.len() - 1);
        for pair in stops.windows(2) {
            let (a, b) = (pair[0], pair[1]);
            sections.push(Section {
                t0: law.time(a),
                t1: law.time(b),
                s0: start_s[a],
                s1: start_s[b],
                area0: integral[a],
                area1: integral[b],
                window,
                scale,
                begins: 0.0,
            });
        }
        let mut smoothing = JerkSmoothing { sections, start_s: Arc::new(start_s), integral: Arc::new(integral) };
        smoothing.lay_out();
        smoothing
    }

    /// The sections' starts on the output's clock, one after the other.
    fn lay_out(&mut self) {
        let mut begins = 0.0;
        for section in &mut self.sections {
            section.begins = begins;
            begins += section.duration();
        }
    }

    pub fn duration(&self) -> f64 {
        self.sections.last().map_or(0.0, |s| s.begins + s.duration())
    }

    /// Section `k` alone, with another window and slow-down, starting at 0: for the window search.
    fn section_alone(&self, k: usize, window: f64, scale: f64) -> JerkSmoothing {
        let section = Section { window, scale, begins: 0.0, ..self.sections[k] };
        JerkSmoothing { sections: vec![section], ..self.clone() }
    }

    /// The base law within `section` at time `u` of its own clock, at rest before and after the section:
    /// (s, ṡ, s̈, ∫ s dt from the section's start).
    fn base(&self, law: &TimeLaw, section: &Section, u: f64) -> (f64, f64, f64, f64) {
        if u <= section.t0 {
            return (section.s0, 0.0, 0.0, section.s0 * (u - section.t0));
        }
        if u >= section.t1 {
            return (section.s1, 0.0, 0.0, section.area1 - section.area0 + section.s1 * (u - section.t1));
        }
        let (g, tau) = law.locate(u);
        let (a, v) = law.state(g, tau);
        let s = self.start_s[g] + law.distance(g, tau);
        let area = self.integral[g] + piece_area(self.start_s[g], law.speed_at(g), a, tau);
        (s, v, a, area - section.area0)
    }

    /// The smoothed law at time `t` of the output's clock.
    pub fn at(&self, law: &TimeLaw, t: f64) -> PathState {
        let k = self.sections.partition_point(|s| s.begins <= t).clamp(1, self.sections.len()) - 1;
        let section = &self.sections[k];
        let (scale, w) = (section.scale, section.window);
        let u = section.t0 + (t - section.begins).max(0.0) / scale;
        let (s1, v1, a1, i1) = self.base(law, section, u);
        let (s0, v0, a0, i0) = self.base(law, section, u - w);
        let s = ((i1 - i0) / w).clamp(section.s0, section.s1);
        let g = self.start_s.partition_point(|&x| x <= s).clamp(1, self.start_s.len() - 1) - 1;
        PathState {
            piece: g,
            into_piece: s - self.start_s[g],
            s_dot: (s1 - s0) / w / scale,
            s_ddot: (v1 - v0) / w / (scale * scale),
            s_dddot: (a1 - a0) / w / (scale * scale * scale),
        }
    }
}

/// The largest joint speed, acceleration and jerk over their limits of `curve` under `smoothing`, at `times`; and
/// how many of those instants have some joint at ≥ [`AT_LIMIT`] of a limit.
pub fn ratios(
    curve: &Curve,
    grid: &Grid,
    law: &TimeLaw,
    smoothing: &JerkSmoothing,
    limits: &TimingLimits,
    max_jerk: &[f64],
    times: impl Iterator<Item = f64>,
) -> ([f64; 3], usize) {
    let n = max_jerk.len();
    let (mut slope, mut curvature, mut third) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let mut worst = [0.0_f64; 3];
    let mut at_limit = 0;
    for t in times {
        let state = smoothing.at(law, t);
        let (segment, offset) = state.on_curve(grid);
        curve.derivatives(segment, offset, &mut slope, &mut curvature);
        curve.third_derivatives(segment, &mut third);
        let (sd, sdd, sddd) = (state.s_dot, state.s_ddot, state.s_dddot);
        let mut tightest = 0.0_f64;
        for j in 0..n {
            let v = (slope[j] * sd).abs() / limits.max_velocity[j];
            let a = (slope[j] * sdd + curvature[j] * sd * sd).abs() / limits.max_acceleration[j];
            let jerk = (slope[j] * sddd + 3.0 * curvature[j] * sd * sdd + third[j] * sd * sd * sd).abs() / max_jerk[j];
            worst[0] = worst[0].max(v);
            worst[1] = worst[1].max(a);
            worst[2] = worst[2].max(jerk);
            tightest = tightest.max(v).max(a).max(jerk);
        }
        if tightest >= AT_LIMIT {
            at_limit += 1;
        }
    }
    (worst, at_limit)
}

/// The slow-down that brings ratios `r` (speed, acceleration, jerk) within 1.
fn slow_down(r: [f64; 3]) -> f64 {
    1.0_f64.max(r[0]).max(r[1].sqrt()).max(r[2].cbrt())
}

/// The window of section `k` (alone) with the shortest duration, and the slow-down it needs: a log-spaced scan from
/// [`MIN_WINDOW`] to the section's length, then a golden-section search between the best's neighbours.
fn search_window(
    curve: &Curve,
    grid: &Grid,
    law: &TimeLaw,
    smoothing: &JerkSmoothing,
    k: usize,
    limits: &TimingLimits,
    max_jerk: &[f64],
) -> (f64, f64) {
    let section = smoothing.sections[k];
    let length = section.t1 - section.t0;
    // The duration with window τ, at the slow-down that its densely sampled ratios need.
    let duration_with = |window: f64| -> (f64, f64) {
        let alone = smoothing.section_alone(k, window, 1.0);
        let span = length + window;
        let step = (window / SAMPLES_PER_WINDOW).min(CHECK_STEP / 2.0);
        let count = (span / step).ceil() as usize;
        let times = (0..=count).map(|i| (i as f64 * step).min(span));
        let (r, _) = ratios(curve, grid, law, &alone, limits, max_jerk, times);
        let scale = slow_down(r);
        (scale * span, scale)
    };
    let (ln_lo, ln_hi) = (MIN_WINDOW.ln(), length.max(2.0 * MIN_WINDOW).ln());
    let window_at = |i: usize| (ln_lo + (ln_hi - ln_lo) * i as f64 / (SCAN - 1) as f64).exp();
    let scan: Vec<f64> = (0..SCAN).map(|i| duration_with(window_at(i)).0).collect();
    let best = (0..SCAN).min_by(|&a, &b| scan[a].total_cmp(&scan[b])).expect("a scan");
    let (mut a, mut b) = (window_at(best.saturating_sub(1)).ln(), window_at((best + 1).min(SCAN - 1)).ln());
    let ratio = (5f64.sqrt() - 1.0) / 2.0;
    let (mut c, mut d) = (b - ratio * (b - a), a + ratio * (b - a));
    let (mut fc, mut fd) = (duration_with(c.exp()).0, duration_with(d.exp()).0);
    for _ in 0..REFINE_STEPS {
        if fc < fd {
            (b, d, fd) = (d, c, fc);
            c = b - ratio * (b - a);
            fc = duration_with(c.exp()).0;
        } else {
            (a, c, fc) = (c, d, fd);
            d = a + ratio * (b - a);
            fd = duration_with(d.exp()).0;
        }
    }
    let candidates = [(window_at(best), scan[best]), (c.exp(), fc), (d.exp(), fd)];
    let (window, _) = candidates.into_iter().min_by(|x, y| x.1.total_cmp(&y.1)).expect("candidates");
    (window, duration_with(window).1)
}

/// The jerk-limited timing of `curve` (`shape`, on `grid`) whose time-optimal law within `limits` is `law`:
/// the base law (the time-optimal one, or one re-timed within jerk speed caps) and its smoothing of the shortest
/// duration found, checked every [`CHECK_STEP`] and at `waypoints` instants uniform in time (the report's ratios;
/// jerk in `max_jerk_ratio`; `time_optimal_duration_s` is `law`'s).
pub fn jerk_limited(
    curve: &Curve,
    shape: Shape,
    grid: &Grid,
    law: &TimeLaw,
    limits: &TimingLimits,
    max_jerk: &[f64],
    waypoints: usize,
) -> Result<(TimeLaw, JerkSmoothing, TimingReport)> {
    if max_jerk.len() != limits.max_velocity.len() || max_jerk.iter().any(|j| !(j.is_finite() && *j > 0.0)) {
        return Err(Error::Invalid("the jerk limits must be positive and finite, one per joint".into()));
    }
    let started = std::time::Instant::now();
    let mut best: Option<(TimeLaw, JerkSmoothing, TimingReport)> = None;
    let mut first_error = None;
    for fraction in CAP_FRACTIONS {
        // Within 1% of time-optimal already: re-timing with caps cannot gain enough to be worth its cost.
        if best.as_ref().is_some_and(|b| b.2.duration_s <= (1.0 + GOOD_ENOUGH) * law.duration) {
            break;
        }
        let base = match fraction {
            None => Ok(law.clone()),
            Some(c) => capped_law(curve, shape, grid, limits, max_jerk, c),
        };
        match base.and_then(|base| smooth_law(curve, grid, &base, limits, max_jerk, waypoints).map(|r| (base, r))) {
            Ok((base, (smoothing, report))) => {
                if best.as_ref().is_none_or(|b| report.duration_s < b.2.duration_s) {
                    best = Some((base, smoothing, report));
                }
            }
            Err(e) => {
                first_error.get_or_insert(e);
            }
        }
    }
    let (base, smoothing, mut report) = match best {
        Some(best) => best,
        None => return Err(first_error.expect("a candidate was tried")),
    };
    report.time_optimal_duration_s = law.duration;
    report.time_s = started.elapsed().as_secs_f64();
    Ok((base, smoothing, report))
}

/// The time-optimal law of `curve` within `limits` and, at every grid point, the speed at which the path's own
/// jerk term `|θ'''_j| ṡ³` is `fraction × max_jerk_j` (θ''' of both neighbouring pieces).
fn capped_law(
    curve: &Curve,
    shape: Shape,
    grid: &Grid,
    limits: &TimingLimits,
    max_jerk: &[f64],
    fraction: f64,
) -> Result<TimeLaw> {
    let mut cap = speed_caps(curve, shape, grid, limits);
    let n = max_jerk.len();
    let mut third = vec![0.0; n];
    for g in 0..grid.pieces() {
        let (segment, _, _) = grid.span(g);
        curve.third_derivatives(segment, &mut third);
        for j in 0..n {
            if third[j] != 0.0 {
                let bound = (fraction * max_jerk[j] / third[j].abs()).powf(2.0 / 3.0);
                cap[g] = cap[g].min(bound);
                cap[g + 1] = cap[g + 1].min(bound);
            }
        }
    }
    let (x, _) = fit(curve, grid, &mut cap, limits)?;
    TimeLaw::new(grid, &x)
}

/// [`jerk_limited`] on one base law: the averaging window of each section searched, the slow-down, the check.
fn smooth_law(
    curve: &Curve,
    grid: &Grid,
    law: &TimeLaw,
    limits: &TimingLimits,
    max_jerk: &[f64],
    waypoints: usize,
) -> Result<(JerkSmoothing, TimingReport)> {
    let started = std::time::Instant::now();
    let mut smoothing = JerkSmoothing::new(grid, law, MIN_WINDOW, 1.0);
    for k in 0..smoothing.sections.len() {
        let (window, scale) = search_window(curve, grid, law, &smoothing, k, limits, max_jerk);
        if !scale.is_finite() {
            return Err(Error::Invalid("the jerk-limited timing found no finite slow-down".into()));
        }
        (smoothing.sections[k].window, smoothing.sections[k].scale) = (window, scale);
    }
    smoothing.lay_out();
    // The final check at the output's instants: every millisecond and the waypoints.
    for _ in 0..=MAX_BUMPS {
        let duration = smoothing.duration();
        refuse_overlong(duration)?;
        let steps = (duration / CHECK_STEP).ceil() as usize;
        let dense = (0..=steps).map(|i| (i as f64 * CHECK_STEP).min(duration));
        let (dense_ratios, at_limit) = ratios(curve, grid, law, &smoothing, limits, max_jerk, dense);
        let (waypoint_ratios, _) =
            ratios(curve, grid, law, &smoothing, limits, max_jerk, uniform_times(duration, waypoints));
        let r: [f64; 3] = std::array::from_fn(|i| dense_ratios[i].max(waypoint_ratios[i]));
        let bump = slow_down(r);
        if bump <= 1.0 + 1e-12 {
            let report = TimingReport {
                method: "jerk-limited",
                duration_s: duration,
                at_limit_share: at_limit as f64 / (steps + 1) as f64,
                max_velocity_ratio: r[0],
                max_acceleration_ratio: r[1],
                max_jerk_ratio: Some(r[2]),
                jerk_window_s: Some(smoothing.sections.iter().map(|s| s.window).fold(0.0, f64::max)),
                checked_samples: steps + 1 + waypoints,
                time_optimal_duration_s: law.duration,
                time_s: started.elapsed().as_secs_f64(),
            };
            return Ok((smoothing, report));
        }
        // The checked instants move with the scale, so the ratios do not fall exactly as k, k², k³: a margin.
        smoothing.sections.iter_mut().for_each(|s| s.scale *= bump * (1.0 + BUMP_MARGIN));
        smoothing.lay_out();
    }
    Err(Error::Invalid("the jerk-limited timing did not settle within the limits".into()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planning::post::time_optimal::time_law;
    use crate::planning::post::timing::{smooth, Shape};

    fn curve() -> (Curve, Shape) {
        let nodes = vec![vec![0.0, 0.0, 0.0], vec![0.6, -0.3, 0.4], vec![0.9, 0.5, -0.2], vec![1.5, 0.2, 0.3]];
        let inf = vec![f64::INFINITY; 3];
        let neg = vec![f64::NEG_INFINITY; 3];
        smooth(&nodes, &neg, &inf, 0.01, &mut |_| true).unwrap()
    }

    fn limits() -> TimingLimits {
        TimingLimits { max_velocity: vec![1.0, 1.5, 2.0], max_acceleration: vec![2.0, 3.0, 4.0] }
    }

    /// Central differences of the smoothed law's position, speed and acceleration give its speed, acceleration
    /// and jerk.
    #[test]
    fn the_smoothed_laws_derivatives_are_those_of_its_position() {
        let (curve, shape) = curve();
        let (grid, law) = time_law(&curve, shape, &limits()).unwrap();
        let smoothing = JerkSmoothing::new(&grid, &law, 0.08, 1.3);
        let s_of = |t: f64| {
            let p = smoothing.at(&law, t);
            smoothing.start_s[p.piece] + p.into_piece
        };
        let h = 1e-5;
        let duration = smoothing.duration();
        for i in 1..40 {
            let t = duration * i as f64 / 40.0 + 1.234e-4;
            let p = smoothing.at(&law, t);
            let speed = (s_of(t + h) - s_of(t - h)) / (2.0 * h);
            assert!((speed - p.s_dot).abs() < 1e-6 * (1.0 + p.s_dot.abs()), "ṡ at {t}: {speed} vs {}", p.s_dot);
            let acceleration = (smoothing.at(&law, t + h).s_dot - smoothing.at(&law, t - h).s_dot) / (2.0 * h);
            assert!((acceleration - p.s_ddot).abs() < 1e-4 * (1.0 + p.s_ddot.abs()), "s̈ at {t}");
        }
        // It starts and ends at rest, at the curve's ends.
        let (start, end) = (smoothing.at(&law, 0.0), smoothing.at(&law, duration));
        assert_eq!((start.s_dot, start.s_ddot), (0.0, 0.0));
        assert!(end.s_dot.abs() < 1e-12 && (s_of(duration) - curve.length()).abs() < 1e-9);
    }

    #[test]
    fn the_jerk_limited_timing_keeps_every_limit_and_is_longer_the_lower_the_jerk() {
        let (curve, shape) = curve();
        let limits = limits();
        let (grid, law) = time_law(&curve, shape, &limits).unwrap();
        let mut last = law.duration;
        for jerk in [200.0, 20.0, 2.0] {
            let max_jerk = vec![jerk; 3];
            let (base, smoothing, report) = jerk_limited(&curve, shape, &grid, &law, &limits, &max_jerk, 48).unwrap();
            assert_eq!(report.method, "jerk-limited");
            assert!(report.max_velocity_ratio <= 1.0 + 1e-9, "{report:?}");
            assert!(report.max_acceleration_ratio <= 1.0 + 1e-9, "{report:?}");
            assert!(report.max_jerk_ratio.unwrap() <= 1.0 + 1e-9, "{report:?}");
            assert!(report.duration_s > last, "jerk {jerk}: {} s after {last} s", report.duration_s);
            assert_eq!(report.time_optimal_duration_s, law.duration);
            // Some limit is reached: the search does not slow down more than it must.
            assert!(report.max_jerk_ratio.unwrap().max(report.max_acceleration_ratio) > 0.95, "{report:?}");
            // Independently: finite differences of the joint positions at 0.1 ms stay within the limits.
            let n = 3;
            let step = 1e-4;
            let count = (report.duration_s / step) as usize;
            let mut q = vec![vec![0.0; n]; count + 1];
            for (i, qi) in q.iter_mut().enumerate() {
                let p = smoothing.at(&base, i as f64 * step);
                let (segment, offset) = p.on_curve(&grid);
                curve.eval_in_segment(segment, offset, qi);
            }
            for i in 2..count - 1 {
                for j in 0..n {
                    let v = (q[i + 1][j] - q[i - 1][j]) / (2.0 * step);
                    let a = (q[i + 1][j] - 2.0 * q[i][j] + q[i - 1][j]) / (step * step);
                    let third = (q[i + 2][j] - 3.0 * q[i + 1][j] + 3.0 * q[i][j] - q[i - 1][j]) / step.powi(3);
                    assert!(v.abs() <= limits.max_velocity[j] * 1.001, "speed {v} at {i}");
                    assert!(a.abs() <= limits.max_acceleration[j] * 1.01, "acceleration {a} at {i}");
                    assert!(third.abs() <= jerk * 1.05, "jerk {third} at {i} (limit {jerk})");
                }
            }
            last = report.duration_s;
        }
    }

    #[test]
    fn a_polyline_is_jerk_limited_leg_by_leg_and_stops_at_its_corner() {
        // The L path of `time_optimal`'s polyline test: two rest-to-rest legs of 1 rad, 1 rad/s and 1 rad/s².
        let path = vec![vec![0.0, 0.0], vec![1.0, 0.0], vec![1.0, 1.0]];
        let inf = [f64::INFINITY; 2];
        let neg = [f64::NEG_INFINITY; 2];
        let (curve, shape) = smooth(&path, &neg, &inf, 0.01, &mut |q: &[f64]| q[0] <= 1.05).unwrap();
        assert_eq!(shape, Shape::Linear);
        let limits = TimingLimits { max_velocity: vec![1.0; 2], max_acceleration: vec![1.0; 2] };
        let (grid, law) = time_law(&curve, shape, &limits).unwrap();
        let max_jerk = [5.0; 2];
        let (base, smoothing, report) = jerk_limited(&curve, shape, &grid, &law, &limits, &max_jerk, 48).unwrap();
        assert_eq!(smoothing.sections.len(), 2, "one section per leg");
        assert!(report.max_jerk_ratio.unwrap() <= 1.0 + 1e-9 && report.max_acceleration_ratio <= 1.0 + 1e-9);
        assert!(report.duration_s > law.duration);
        assert!(base.duration >= law.duration);
        // At rest where the first leg ends, exactly at the corner.
        let end_of_first = smoothing.sections[1].begins;
        let p = smoothing.at(&base, end_of_first);
        let (segment, offset) = p.on_curve(&grid);
        let mut q = [0.0; 2];
        curve.eval_in_segment(segment, offset, &mut q);
        assert!((q[0] - 1.0).abs() < 1e-9 && q[1].abs() < 1e-9, "{q:?}");
        assert!(p.s_dot.abs() < 1e-12 && p.s_ddot.abs() < 1e-9, "{p:?}");
        // Finite differences of the positions keep the limits across the corner.
        let step = 1e-4;
        let count = (report.duration_s / step) as usize;
        let positions: Vec<[f64; 2]> = (0..=count)
            .map(|i| {
                let p = smoothing.at(&base, i as f64 * step);
                let (segment, offset) = p.on_curve(&grid);
                let mut q = [0.0; 2];
                curve.eval_in_segment(segment, offset, &mut q);
                q
            })
            .collect();
        for i in 2..count - 1 {
            for j in 0..2 {
                let a = (positions[i + 1][j] - 2.0 * positions[i][j] + positions[i - 1][j]) / (step * step);
                assert!(a.abs() <= 1.01, "acceleration {a} at {i}");
            }
        }
    }

    #[test]
    fn speed_caps_from_the_paths_own_jerk_beat_a_uniform_slow_down_where_that_term_binds() {
        // A long gentle path with one tight wiggle: only there does the path's own jerk term bind.
        let mut nodes: Vec<Vec<f64>> = (0..12).map(|i| vec![0.3 * i as f64, 0.05 * i as f64, 0.0]).collect();
        nodes[6][1] += 0.08;
        nodes[6][2] -= 0.06;
        let (inf, neg) = (vec![f64::INFINITY; 3], vec![f64::NEG_INFINITY; 3]);
        let (curve, shape) = smooth(&nodes, &neg, &inf, 0.01, &mut |_| true).unwrap();
        let limits = limits();
        let (grid, law) = time_law(&curve, shape, &limits).unwrap();
        let max_jerk = vec![20.0; 3];
        let (_, uniform) = smooth_law(&curve, &grid, &law, &limits, &max_jerk, 48).unwrap();
        let (base, _, chosen) = jerk_limited(&curve, shape, &grid, &law, &limits, &max_jerk, 48).unwrap();
        assert!(
            chosen.duration_s < 0.95 * uniform.duration_s,
            "{} s against {} s",
            chosen.duration_s,
            uniform.duration_s
        );
        assert!(base.duration > law.duration, "the chosen base law is a capped one");
        assert_eq!(chosen.time_optimal_duration_s, law.duration);
    }

    #[test]
    fn bad_jerk_limits_are_refused() {
        let (curve, shape) = curve();
        let limits = limits();
        let (grid, law) = time_law(&curve, shape, &limits).unwrap();
        for bad in [vec![1.0, 1.0], vec![1.0, 0.0, 1.0], vec![1.0, f64::NAN, 1.0]] {
            let e = jerk_limited(&curve, shape, &grid, &law, &limits, &bad, 48).unwrap_err().to_string();
            assert!(e.contains("jerk limits"), "{e}");
        }
    }
}
