//! Whether a recording is a gyro at rest, and where it moves: the Allan analysis and a
//! calibration measure noise, and motion read as noise gives terms hundreds of times too
//! large (an "ARW" of 1479 deg/sqrt(h) on a board being turned).
//!
//! Two kinds of evidence: the Allan deviation of a resting gyro falls or stays flat between a
//! few samples and 10 s, where motion makes it rise ([`curve_rises`]), and starts below any
//! gyro's noise ([`curve_too_loud`]); and, to name where,
//! one-second windows whose mean leaves the recording's level by far more than the windows at
//! rest differ from one another, whose samples jump far beyond the noise, or that sit at the
//! sensor's full scale ([`find_motion`]).

use crate::allan::{Curve, Point};
use rayon::prelude::*;
use std::ops::Range;

/// The averaging factors [`curve_rises`] takes as the noise's own level, samples.
pub const AT_REST_SHORT_M: usize = 8;
/// How far above the noise's own level a deviation must rise to be motion: a vibration line
/// of a still rig adds an Allan bump of at most 0.725 times its amplitude (a sine's deviation
/// A sin^2(pi f tau) / (pi f tau)), a few per cent over white noise of the same size; a
/// motion puts its own amplitude there, many times the noise (a 20 deg/s sine at 0.1 Hz:
/// 10 deg/s at tau = 2 s over 0.5 deg/s at 0.05 s).
pub const RISE_FACTOR: f64 = 1.5;
/// The longest averaging time at which [`curve_rises`] looks, s.
pub const AT_REST_TAU_MAX_S: f64 = 10.0;

/// Where an Allan deviation rises as a resting gyro's does not.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct Rise {
    /// The highest point of the shortest taus (up to [`AT_REST_SHORT_M`] samples).
    pub from: Point,
    /// The first later point (up to [`AT_REST_TAU_MAX_S`]) above it.
    pub to: Point,
}

/// Whether `curve` rises as a gyro at rest cannot: noise averages down, so past the shortest
/// few taus (up to [`AT_REST_SHORT_M`] samples, where a sensor's low-pass or repeated samples
/// can make the deviation rise) and up to [`AT_REST_TAU_MAX_S`] a resting gyro's Allan
/// deviation stays below [`RISE_FACTOR`] times its highest value there (white noise falls as 1/sqrt(tau), flicker
/// flattens far below it, a rate random walk rises only over minutes; a still rig's vibration adds
/// a few per cent: see [`RISE_FACTOR`]). Motion does the
/// opposite: a 20 deg/s sine at 0.1 Hz puts 10 deg/s at tau = 2 s over 0.5 deg/s at 0.05 s.
pub fn curve_rises(curve: &Curve) -> Option<Rise> {
    curve_rises_after(curve, AT_REST_SHORT_M)
}

/// [`curve_rises`] with the noise's own level taken up to `short_m` samples (a sensor whose
/// low-pass is known to shape the deviation that far).
pub fn curve_rises_after(curve: &Curve, short_m: usize) -> Option<Rise> {
    let short = curve.points.iter().filter(|p| p.m <= short_m);
    let top = short.max_by(|a, b| a.dev.total_cmp(&b.dev))?;
    let to = curve
        .points
        .iter()
        .filter(|p| p.m > short_m && p.tau_s <= AT_REST_TAU_MAX_S)
        .find(|p| p.dev > RISE_FACTOR * top.dev)?;
    if walks(curve, top, to) {
        return None;
    }
    Some(Rise { from: *top, to: *to })
}

/// The slope a rise must keep below over a factor of [`WALK_SPAN`] in tau, beyond the points'
/// intervals, to be a rate random walk's (whose slope is 1/2).
pub const WALK_SLOPE: f64 = 0.75;
/// The factor in tau over which [`WALK_SLOPE`] is measured: over 4, a slope of 1/2 doubles
/// the deviation and 3/4 takes it 2.83 times; the 1.41 between is beyond the intervals of
/// any point up to [`AT_REST_TAU_MAX_S`] of a run long enough to look at.
pub const WALK_SPAN: f64 = 4.0;

/// Whether the rise from `top` to `to` is a rate random walk's, not motion: the bias of a
/// gyro at rest that walks (K deg/s/sqrt(s)) has the Allan deviation K sqrt(tau / 3), which
/// rises at slope 1/2 (white noise, flicker and a sensor's low-pass add slopes of -1/2 to
/// +1/2) and without end. A motion differs in both: below its own period it rises as tau (a
/// sine's A pi f tau, a ramp's), and once it ends it has turned the gyro through a bounded
/// angle theta, whose rate's deviation is of the order theta / tau and falls.
///
/// A walk, then, when no two points from `top` to four times `to`'s tau ([`WALK_SPAN`] or
/// more apart) rise at a slope over [`WALK_SLOPE`] (from the first's interval's upper end to
/// the second's lower end), and there are longer taus than `to`'s and at each of them the
/// deviation (its interval's upper end) is at least half of `to`'s carried on at slope 1/2:
/// a motion's, falling as 1/tau, is below that from twice `to`'s tau.
fn walks(curve: &Curve, top: &Point, to: &Point) -> bool {
    let span: Vec<&Point> =
        curve.points.iter().filter(|p| p.tau_s >= top.tau_s && p.tau_s <= WALK_SPAN * to.tau_s).collect();
    let steep = span.iter().enumerate().any(|(i, a)| {
        span[i + 1..].iter().any(|b| {
            b.tau_s >= WALK_SPAN * a.tau_s
                && a.ci_high > 0.0
                && (b.ci_low / a.ci_high).ln() > WALK_SLOPE * (b.tau_s / a.tau_s).ln()
        })
    });
    let mut later = curve.points.iter().filter(|p| p.tau_s > to.tau_s).peekable();
    !steep && later.peek().is_some() && later.all(|p| p.ci_high >= 0.5 * to.dev * (p.tau_s / to.tau_s).sqrt())
}

/// The largest white noise per sample a gyro at rest shows, deg/s: the noisiest MEMS parts
/// sampled at 8 kHz stay near 1 deg/s; an Allan deviation above this at its shortest tau is
/// motion or vibration.
pub const PLAUSIBLE_NOISE_DPS: f64 = 10.0;

/// The largest white noise per sample an accelerometer at rest shows, m/s^2: MEMS parts have
/// noise densities of 50-400 ug/sqrt(Hz), 0.12 m/s^2 per sample at 1 kHz for the noisiest;
/// a deviation above this at the shortest tau is vibration or motion (a quadrotor in flight
/// shows 4 m/s^2).
pub const PLAUSIBLE_ACCEL_NOISE_M_S2: f64 = 1.0;

/// The shortest-tau point of `curve` when its deviation is beyond [`PLAUSIBLE_NOISE_DPS`].
pub fn curve_too_loud(curve: &Curve) -> Option<Point> {
    curve_louder_than(curve, PLAUSIBLE_NOISE_DPS)
}

/// The shortest-tau point of `curve` when its deviation is beyond `limit` (in the curve's
/// unit: [`PLAUSIBLE_NOISE_DPS`] for a gyro, [`PLAUSIBLE_ACCEL_NOISE_M_S2`] for an
/// accelerometer).
pub fn curve_louder_than(curve: &Curve, limit: f64) -> Option<Point> {
    curve.points.first().filter(|p| p.dev > limit).copied()
}

/// Window means this many times the spread of resting windows from the level are motion.
pub const MOTION_MEAN_FACTOR: f64 = 12.0;
/// Windows whose step-to-step change is this many times the noise's are motion.
pub const MOTION_STEP_FACTOR: f64 = 4.0;
/// A value held at the extreme this many times the noise from the level is saturation.
pub const SATURATION_FACTOR: f64 = 50.0;

/// The smallest block of windows whose median is the level where the bias wanders
/// ([`find_motion`]): a motion shorter than half of it (128 s at one-second windows) still
/// leaves the block's median at rest. The price is the wander over a block that a window may
/// leave the level by before it is called motion: for a walk of K = 1e-3 deg/s/sqrt(s),
/// 12 K sqrt(256 s / 2) = 0.14 deg/s.
pub const MIN_LEVEL_BLOCK: usize = 256;

/// Where one channel moves (see [`find_motion`]).
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Motion {
    /// Samples per window.
    pub window: usize,
    /// The white noise per sample, from the changes between successive samples (the median
    /// over the windows of their rms over sqrt 2).
    pub noise: f64,
    /// The level at rest: the median of the window means.
    pub level: f64,
    /// Windows per block of the level that the window means are held to: all of them where
    /// they stay within their noise of one another over the run, fewer where the bias wanders
    /// (a rate random walk, flicker; see [`find_motion`]).
    pub block: usize,
    /// The stretches in motion, sample ranges, in order, merged.
    pub moving: Vec<Range<usize>>,
    /// The largest distance of a sample from the level.
    pub peak: f64,
    /// Samples at an extreme far from the level that was held three samples in a row or more
    /// (a sensor at its full scale), as [`super::RunningStats::held_at_max`] counts them.
    pub saturated: usize,
    /// The longest stretch outside [`Motion::moving`].
    pub longest_still: Range<usize>,
}

impl Motion {
    /// Samples in motion.
    pub fn moving_samples(&self) -> usize {
        self.moving.iter().map(|r| r.len()).sum()
    }
}

/// The longest stretch of `0..len` outside every range of `moving` (sorted by their
/// starts; they may overlap, as the stretches of several columns do).
pub fn longest_still(moving: &[Range<usize>], len: usize) -> Range<usize> {
    let (mut best, mut from) = (0..0, 0usize);
    for r in moving.iter().cloned().chain(std::iter::once(len..len)) {
        if r.start > from && r.start - from > best.len() {
            best = from..r.start;
        }
        from = from.max(r.end);
    }
    best
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let k = v.len() / 2;
    *v.select_nth_unstable_by(k, f64::total_cmp).1
}

/// Where `x` (deg/s at `rate_hz`; NaN for a missing sample) moves, by one-second windows (16
/// samples at least): a window moves when its mean is farther from the level than
/// [`MOTION_MEAN_FACTOR`] times the resting spread of window means (the larger of the median
/// change between neighbouring windows, as a standard deviation, and the noise over
/// sqrt(window)), or when its samples change [`MOTION_STEP_FACTOR`] times faster than the
/// noise; runs at the extreme [`SATURATION_FACTOR`] times the noise away are saturation. None
/// for fewer than four windows.
pub fn find_motion(x: &[f64], rate_hz: f64) -> Option<Motion> {
    MotionScan::of(x, rate_hz)?.finish()
}

/// The part of [`find_motion`] that reads the samples: each window's statistics, the noise,
/// the level and the saturation. [`MotionScan::finish`] needs only this, so a caller may hand
/// the samples on (to be overwritten, as the Allan engine integrates in place) and finish the
/// scan meanwhile.
#[derive(Debug, Clone)]
pub struct MotionScan {
    /// Samples per window, and in all.
    window: usize,
    len: usize,
    means: Vec<f64>,
    steps: Vec<f64>,
    noise: f64,
    level: f64,
    /// The extremes over every sample (+inf, -inf without a finite one).
    lo: f64,
    hi: f64,
    saturated: usize,
}

impl MotionScan {
    /// The scan of `x` (as [`find_motion`] reads it); None for fewer than four windows.
    pub fn of(x: &[f64], rate_hz: f64) -> Option<Self> {
        let w = ((rate_hz.round() as usize).max(16)).min(x.len() / 4).max(1);
        if x.len() < 4 * w || w < 16 {
            return None;
        }
        let windows = x.len() / w;
        // One pass over the samples, windows in parallel: each window's mean, its step noise
        // and its extremes (the samples after the last whole window count for the extremes
        // only).
        let stats: Vec<WindowStats> = x[..windows * w].par_chunks(w).map(WindowStats::of).collect();
        let tail = WindowStats::of(&x[windows * w..]);
        let means: Vec<f64> = stats.iter().map(|s| s.mean).collect();
        let steps: Vec<f64> = stats.iter().map(|s| s.step).collect();
        let (lo, hi) = stats
            .iter()
            .chain([&tail])
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), s| (lo.min(s.lo), hi.max(s.hi)));
        let mut scratch = Vec::with_capacity(windows);
        let noise = median_finite(&steps, &mut scratch);
        let level = median_finite(&means, &mut scratch);
        let held = |e: f64| {
            if !(noise > 0.0 && (e - level).abs() > SATURATION_FACTOR * noise) {
                return 0;
            }
            // As RunningStats::held_at_max counts: every sample at the extreme, once it was
            // held three samples in a row.
            let (mut total, mut run, mut longest) = (0, 0, 0);
            for v in x {
                if *v == e {
                    total += 1;
                    run += 1;
                    longest = longest.max(run);
                } else {
                    run = 0;
                }
            }
            if longest >= 3 { total } else { 0 }
        };
        let saturated = if noise.is_finite() && level.is_finite() { held(hi) + held(lo) } else { 0 };
        Some(Self { window: w, len: x.len(), means, steps, noise, level, lo, hi, saturated })
    }

    /// Where the channel moves, from the windows' statistics; None where the noise, the
    /// level or the spread of the window means cannot be told.
    pub fn finish(self) -> Option<Motion> {
        let Self { window: w, len, means, steps, noise, level, lo, hi, saturated } = self;
        let windows = means.len();
        let mut changes: Vec<f64> = means.windows(2).map(|p| (p[1] - p[0]).abs()).filter(|v| v.is_finite()).collect();
        let spread = (1.4826 * median(&mut changes) / std::f64::consts::SQRT_2).max(noise / (w as f64).sqrt());
        if !(noise.is_finite() && level.is_finite() && spread.is_finite()) {
            return None;
        }
        // Windows whose samples jump (fast motion) tell nothing of the level.
        let jumps: Vec<bool> = steps.iter().map(|&s| noise > 0.0 && s > MOTION_STEP_FACTOR * noise).collect();
        let (allowed, levels) = wandering_level(&means, &jumps, spread, level);
        let moves =
            |k: usize| allowed > 0.0 && (means[k] - levels.at(k)).abs() > MOTION_MEAN_FACTOR * allowed || jumps[k];
        let mut moving: Vec<Range<usize>> = Vec::new();
        for k in (0..windows).filter(|&k| moves(k)) {
            let r = k * w..if k + 1 == windows { len } else { (k + 1) * w };
            match moving.last_mut() {
                // Still stretches shorter than two windows join the motion around them.
                Some(last) if r.start <= last.end + 2 * w => last.end = r.end,
                _ => moving.push(r),
            }
        }
        // The largest |v - level| is at an extreme (v - level rounds monotonically in v).
        let peak = if lo <= hi { (hi - level).abs().max((lo - level).abs()) } else { 0.0 };
        let longest_still = longest_still(&moving, len);
        Some(Motion { window: w, noise, level, block: levels.block, moving, peak, saturated, longest_still })
    }
}

/// The median of the finite values of `v`, `scratch` holding their copy.
fn median_finite(v: &[f64], scratch: &mut Vec<f64>) -> f64 {
    scratch.clear();
    scratch.extend(v.iter().copied().filter(|v| v.is_finite()));
    median(scratch)
}

/// One window's statistics for [`find_motion`], over its finite samples.
struct WindowStats {
    /// The mean (NaN without a finite sample).
    mean: f64,
    /// sqrt(mean squared change / 2) between neighbours both finite (NaN without a pair).
    step: f64,
    /// The extremes (+inf, -inf without a finite sample).
    lo: f64,
    hi: f64,
}

impl WindowStats {
    fn of(s: &[f64]) -> Self {
        let (mut sum, mut n, mut lo, mut hi) = (0.0, 0usize, f64::INFINITY, f64::NEG_INFINITY);
        let (mut d2, mut nd) = (0.0, 0usize);
        // Every sample finite (the common case): one pass, no test per sample. A sample that
        // is not finite makes the sum not finite, so only then are the samples looked at.
        let mut quick = [0.0f64; 4];
        finite_window(s, &mut quick);
        if quick[0].is_finite() || s.iter().fold(true, |ok, v| ok & v.is_finite()) {
            [sum, lo, hi, d2] = quick;
            (n, nd) = (s.len(), s.len().saturating_sub(1));
        } else {
            for v in s.iter().filter(|v| v.is_finite()) {
                sum += v;
                n += 1;
                lo = lo.min(*v);
                hi = hi.max(*v);
            }
            for p in s.windows(2).filter(|p| p[0].is_finite() && p[1].is_finite()) {
                d2 += (p[1] - p[0]) * (p[1] - p[0]);
                nd += 1;
            }
        }
        Self {
            mean: if n > 0 { sum / n as f64 } else { f64::NAN },
            step: if nd > 0 { (d2 / nd as f64 / 2.0).sqrt() } else { f64::NAN },
            lo,
            hi,
        }
    }
}

crate::simd::multiversion! {
    /// [sum, min, max, sum of squared steps] of a window of finite samples, in one pass:
    /// four running sums of each (so the core can vectorise them; the order differs from one
    /// running sum in the last bits only, and these statistics only judge motion). Lane l
    /// takes the samples 4 i + l and the steps from them, the samples and steps after the
    /// last whole four go to lane 0 in order, and the lanes add as (0 + 1) + (2 + 3).
    fn finite_window(s: &[f64], out: &mut [f64; 4]) {
        let (mut acc, mut lo4, mut hi4, mut dacc) =
            ([0.0f64; 4], [f64::INFINITY; 4], [f64::NEG_INFINITY; 4], [0.0f64; 4]);
        let (quads, rest) = s.as_chunks::<4>();
        // The steps s[k + 1] - s[k], k < n - 1, in fours: step quad i ends one sample past
        // sample quad i (there is one step quad fewer when n is a multiple of four).
        let steps = s.len().saturating_sub(1);
        let ((from, from_rest), (to, to_rest)) = (s[..steps].as_chunks::<4>(), s[s.len() - steps..].as_chunks::<4>());
        let mut take = |q: &[f64; 4]| {
            for l in 0..4 {
                acc[l] += q[l];
                lo4[l] = if q[l] < lo4[l] { q[l] } else { lo4[l] };
                hi4[l] = if q[l] > hi4[l] { q[l] } else { hi4[l] };
            }
        };
        for ((q, x), y) in quads.iter().zip(from).zip(to) {
            take(q);
            for l in 0..4 {
                let d = y[l] - x[l];
                dacc[l] += d * d;
            }
        }
        quads[from.len()..].iter().for_each(&mut take);
        for v in rest {
            acc[0] += v;
            lo4[0] = lo4[0].min(*v);
            hi4[0] = hi4[0].max(*v);
        }
        for (x, y) in from_rest.iter().zip(to_rest) {
            dacc[0] += (y - x) * (y - x);
        }
        out[0] = (acc[0] + acc[1]) + (acc[2] + acc[3]);
        out[1] = lo4.iter().fold(f64::INFINITY, |a, b| a.min(*b));
        out[2] = hi4.iter().fold(f64::NEG_INFINITY, |a, b| a.max(*b));
        out[3] = (dacc[0] + dacc[1]) + (dacc[2] + dacc[3]);
    }
}

/// The level of the window means where the bias wanders: the medians of blocks of windows,
/// joined by straight lines between the blocks' middles.
struct Levels {
    /// (middle window, median) of each block.
    knots: Vec<(f64, f64)>,
    /// Windows per block.
    block: usize,
}

impl Levels {
    fn at(&self, k: usize) -> f64 {
        let k = k as f64;
        let i = self.knots.partition_point(|&(c, _)| c <= k);
        match (i.checked_sub(1).and_then(|j| self.knots.get(j)), self.knots.get(i)) {
            (Some(&(c0, v0)), Some(&(c1, v1))) => v0 + (v1 - v0) * (k - c0) / (c1 - c0),
            (Some(&(_, v)), None) | (None, Some(&(_, v))) => v,
            (None, None) => f64::NAN,
        }
    }
}

/// The level the window means `means` are held to, and how far a window may be from it in
/// one standard deviation.
///
/// A bias that walks (a rate random walk, K deg/s/sqrt(s)) moves the mean of a window by
/// K^2 T L in variance over L windows of T s, without bound over a long run: 28 h of
/// K = 1e-3 deg/s/sqrt(s) walk 0.3 deg/s, 60 times a 1 s window's noise; flicker wanders too,
/// less. The means' structure `D(L) = (1.4826 median |m(k+L) - m(k)|)^2` says how far apart
/// windows L apart are at rest, whatever the noise: `2 s^2` at every lag for white noise of
/// `s` per window, `2 s^2 + K^2 T L` for a walk. Motion leaves and comes back, so while it
/// fills less than half of the pairs the medians do not see it; windows in fast motion
/// (`jumps`) are left out.
///
/// Where `D(L)` stays within twice `D(1)` at every lag L = 2, 4, 8, ... up to an eighth of the
/// run, the level is the median of all windows, `level`, and the spread is `spread` (the
/// departure [`MOTION_MEAN_FACTOR`] times it would reach is three spreads at most, well inside
/// twelve). Elsewhere it is the median of blocks of B windows, B the last lag before `D(L)`
/// passes `2 D(1)` (at least [`MIN_LEVEL_BLOCK`], at most the run), joined by straight lines,
/// and a window is held to `sqrt(D(B) / 2)`: the difference of two windows B apart, in one
/// standard deviation of each (a window is never farther than B from a block's middle; `D`
/// at half the run where one block is the whole run). A block mostly in fast motion has no
/// level of its own: the line joins its neighbours. A slow motion that fills more than half
/// of a block (a steady turn of over two minutes) moves that block's level: it is found at
/// its start and end, and the rest of its block is called moving with it.
fn wandering_level(means: &[f64], jumps: &[bool], spread: f64, level: f64) -> (f64, Levels) {
    let windows = means.len();
    let whole = Levels { knots: vec![(0.0, level)], block: windows };
    let means: Vec<f64> = means.iter().zip(jumps).map(|(&m, &j)| if j { f64::NAN } else { m }).collect();
    let structure = |lag: usize| {
        let mut d: Vec<f64> =
            means.iter().zip(&means[lag..]).map(|(a, b)| (b - a).abs()).filter(|v| v.is_finite()).collect();
        let m = 1.4826 * median(&mut d);
        m * m
    };
    let d1 = 2.0 * spread * spread;
    // The lags 2, 4, 8, .. up to an eighth of the windows, all at once (each is a pass and a
    // median over the windows); the first whose D(L) passes 2 D(1) sets the block.
    let lags: Vec<usize> =
        std::iter::successors(Some(2usize), |l| l.checked_mul(2)).take_while(|&l| l <= windows / 8).collect();
    let rises: Vec<bool> = lags.par_iter().map(|&lag| structure(lag) > 2.0 * d1).collect();
    let block = lags.iter().zip(&rises).find(|(_, r)| **r).map(|(&lag, _)| (lag / 2).max(MIN_LEVEL_BLOCK).min(windows));
    let Some(block) = block else { return (spread, whole) };
    let allowed = (structure(block.min(windows / 2)) / 2.0).sqrt().max(spread);
    let blocks = (windows / block).max(1);
    let mut knots = Vec::with_capacity(blocks);
    let mut buf = Vec::new();
    for j in 0..blocks {
        let (a, b) = (j * windows / blocks, (j + 1) * windows / blocks);
        buf.clear();
        buf.extend(means[a..b].iter().copied().filter(|v| v.is_finite()));
        let m = median(&mut buf);
        if m.is_finite() && 2 * buf.len() >= b - a {
            knots.push(((a + b - 1) as f64 / 2.0, m));
        }
    }
    if knots.is_empty() {
        return (allowed, whole);
    }
    (allowed, Levels { knots, block: windows / blocks })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Stream;

    /// A window's statistics as they were computed before the one pass (a test of finiteness,
    /// then the sums and extremes, then the steps): [mean, step, lo, hi].
    fn window_reference(s: &[f64]) -> [f64; 4] {
        let (mut sum, mut n, mut lo, mut hi) = (0.0, 0usize, f64::INFINITY, f64::NEG_INFINITY);
        let (mut d2, mut nd) = (0.0, 0usize);
        if s.iter().fold(true, |ok, v| ok & v.is_finite()) {
            // Every sample finite (the common case): no test per sample, four running sums
            // (so the core can vectorise them; the order differs from one running sum in the
            // last bits only, and these statistics only judge motion).
            let (mut acc, mut lo4, mut hi4) = ([0.0f64; 4], [f64::INFINITY; 4], [f64::NEG_INFINITY; 4]);
            let (quads, rest) = s.as_chunks::<4>();
            for q in quads {
                for l in 0..4 {
                    acc[l] += q[l];
                    lo4[l] = if q[l] < lo4[l] { q[l] } else { lo4[l] };
                    hi4[l] = if q[l] > hi4[l] { q[l] } else { hi4[l] };
                }
            }
            for v in rest {
                acc[0] += v;
                lo4[0] = lo4[0].min(*v);
                hi4[0] = hi4[0].max(*v);
            }
            sum = (acc[0] + acc[1]) + (acc[2] + acc[3]);
            lo = lo4.iter().fold(lo, |a, b| a.min(*b));
            hi = hi4.iter().fold(hi, |a, b| a.max(*b));
            if s.len() > 1 {
                let mut dacc = [0.0f64; 4];
                let (a, b) = (&s[..s.len() - 1], &s[1..]);
                let (qa, ra) = a.as_chunks::<4>();
                let (qb, rb) = b.as_chunks::<4>();
                for (x, y) in qa.iter().zip(qb) {
                    for l in 0..4 {
                        let d = y[l] - x[l];
                        dacc[l] += d * d;
                    }
                }
                for (x, y) in ra.iter().zip(rb) {
                    dacc[0] += (y - x) * (y - x);
                }
                d2 = (dacc[0] + dacc[1]) + (dacc[2] + dacc[3]);
            }
            (n, nd) = (s.len(), s.len().saturating_sub(1));
        } else {
            for v in s.iter().filter(|v| v.is_finite()) {
                sum += v;
                n += 1;
                lo = lo.min(*v);
                hi = hi.max(*v);
            }
            for p in s.windows(2).filter(|p| p[0].is_finite() && p[1].is_finite()) {
                d2 += (p[1] - p[0]) * (p[1] - p[0]);
                nd += 1;
            }
        }
        [
            if n > 0 { sum / n as f64 } else { f64::NAN },
            if nd > 0 { (d2 / nd as f64 / 2.0).sqrt() } else { f64::NAN },
            lo,
            hi,
        ]
    }

    /// The one-pass window statistics, on every instruction set, are the three-pass ones bit
    /// for bit: windows of every length up to 40 and longer ones, with missing samples,
    /// infinities, signed zeros and sums that overflow.
    #[test]
    fn the_one_pass_window_is_the_three_pass_one() {
        let mut rng = Stream::new(21, 0, 0);
        for case in 0..3000 {
            let len = if case < 2000 { case % 41 } else { 41 + (rng.uniform() * 2000.0) as usize };
            let mut s: Vec<f64> = (0..len).map(|_| rng.normal()).collect();
            for v in s.iter_mut() {
                let r = rng.uniform();
                *v = match case % 6 {
                    1 if r < 0.05 => f64::NAN,
                    2 if r < 0.05 => {
                        if r < 0.025 {
                            f64::INFINITY
                        } else {
                            f64::NEG_INFINITY
                        }
                    }
                    3 if r < 0.3 => {
                        if r < 0.15 {
                            0.0
                        } else {
                            -0.0
                        }
                    }
                    4 => *v * 1e308,
                    _ => *v,
                };
            }
            let want = window_reference(&s);
            for isa in crate::simd::available() {
                crate::simd::FORCE.with(|f| f.set(Some(isa)));
                let w = WindowStats::of(&s);
                crate::simd::FORCE.with(|f| f.set(None));
                let got = [w.mean, w.step, w.lo, w.hi];
                assert_eq!(got.map(f64::to_bits), want.map(f64::to_bits), "{isa:?} case {case}: {got:?} {want:?}");
            }
        }
    }

    fn noise(n: usize, sigma: f64, seed: u64) -> Vec<f64> {
        let mut rng = Stream::new(seed, 0, 0);
        (0..n).map(|_| sigma * rng.normal()).collect()
    }

    #[test]
    fn white_noise_with_a_drift_is_at_rest() {
        for seed in 0..5 {
            let mut x = noise(100 * 3600, 0.3, seed);
            // A slow bias drift of 0.05 deg/s over the hour.
            x.iter_mut().enumerate().for_each(|(i, v)| *v += 0.05 * i as f64 / 360_000.0);
            let m = find_motion(&x, 100.0).expect("long enough");
            assert!(m.moving.is_empty(), "seed {seed}: {:?}", m.moving);
            assert_eq!(m.saturated, 0);
            assert!((m.noise - 0.3).abs() < 0.01, "{}", m.noise);
            assert_eq!(m.longest_still, 0..x.len());
        }
    }

    #[test]
    fn a_turn_and_a_saturated_spin_are_found_where_they_are() {
        let rate = 100.0;
        let mut x = noise(100 * 120, 0.2, 7);
        // A 90 deg turn between 30 s and 32 s (a half sine of 70 deg/s), a spin held at a
        // 250 deg/s full scale from 80 s to 85 s.
        for (i, v) in x.iter_mut().enumerate() {
            let t = i as f64 / rate;
            if (30.0..32.0).contains(&t) {
                *v += 70.0 * (std::f64::consts::PI * (t - 30.0) / 2.0).sin();
            }
            if (80.0..85.0).contains(&t) {
                *v = 250.0;
            }
        }
        let m = find_motion(&x, rate).unwrap();
        assert_eq!(m.moving.len(), 2, "{:?}", m.moving);
        assert!(m.moving[0].start <= 3000 && m.moving[0].end >= 3200, "{:?}", m.moving);
        assert!(m.moving[0].start >= 2800 && m.moving[0].end <= 3400, "{:?}", m.moving);
        assert!(m.moving[1].start <= 8000 && m.moving[1].end >= 8500, "{:?}", m.moving);
        assert_eq!(m.saturated, 500);
        assert!(m.peak >= 250.0 - 1.0);
        assert!(m.longest_still.len() >= 4700, "{:?}", m.longest_still);
    }

    #[test]
    fn short_or_constant_input_is_handled() {
        assert!(find_motion(&[0.0; 20], 100.0).is_none());
        let m = find_motion(&vec![1.0; 1000], 100.0).unwrap();
        assert!(m.moving.is_empty() && m.saturated == 0);
        let mut x = noise(2000, 0.1, 3);
        x[500] = f64::NAN;
        assert!(find_motion(&x, 100.0).unwrap().moving.is_empty());
    }
}
