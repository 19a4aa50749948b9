//! Figures of merit: 1-sigma std, bias, error against truth, lag, a filter's measured
//! frequency response (-3 dB bandwidth and delay) from a multi-tone probe, and whether a
//! recording is at rest ([`find_motion`], [`curve_rises`]).

use std::f64::consts::PI;

mod rest;
pub use rest::{
    AT_REST_SHORT_M, AT_REST_TAU_MAX_S, MIN_LEVEL_BLOCK, MOTION_MEAN_FACTOR, MOTION_STEP_FACTOR, Motion, MotionScan,
    PLAUSIBLE_ACCEL_NOISE_M_S2, PLAUSIBLE_NOISE_DPS, RISE_FACTOR, Rise, SATURATION_FACTOR, WALK_SLOPE, WALK_SPAN,
    curve_louder_than, curve_rises, curve_rises_after, curve_too_loud, find_motion, longest_still,
};

/// Mean.
pub fn mean(x: &[f64]) -> f64 {
    if x.is_empty() {
        return f64::NAN;
    }
    x.iter().sum::<f64>() / x.len() as f64
}

/// 1-sigma standard deviation (divided by n - 1).
pub fn std(x: &[f64]) -> f64 {
    if x.len() < 2 {
        return f64::NAN;
    }
    let m = mean(x);
    (x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (x.len() - 1) as f64).sqrt()
}

/// Running statistics of one signal in one pass: count, mean and variance (Welford's
/// update), range, and how long the signal is held at its extremes (a sensor at its full
/// scale repeats the extreme value in runs). A NaN sample is a missing one: counted apart and
/// left out of the rest.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RunningStats {
    n: u64,
    missing: u64,
    mean: f64,
    m2: f64,
    min: f64,
    max: f64,
    /// Samples at the current max / min, the current run at it, the longest run.
    at_max: (u64, u64, u64),
    at_min: (u64, u64, u64),
}

impl RunningStats {
    /// One more sample (NaN: a missing one).
    pub fn push(&mut self, v: f64) {
        if v.is_nan() {
            self.missing += 1;
            return;
        }
        self.n += 1;
        if self.n == 1 {
            (self.min, self.max) = (v, v);
        }
        let d = v - self.mean;
        self.mean += d / self.n as f64;
        self.m2 += d * (v - self.mean);
        let (above, below) = (v > self.max, v < self.min);
        Self::extreme(&mut self.max, &mut self.at_max, v, above);
        Self::extreme(&mut self.min, &mut self.at_min, v, below);
    }

    fn extreme(x: &mut f64, at: &mut (u64, u64, u64), v: f64, beyond: bool) {
        if beyond {
            *x = v;
            *at = (1, 1, 1);
        } else if v == *x {
            at.0 += 1;
            at.1 += 1;
            at.2 = at.2.max(at.1);
        } else {
            at.1 = 0;
        }
    }

    /// Samples seen, the missing ones aside.
    pub fn count(&self) -> u64 {
        self.n
    }

    /// Missing samples (NaN) seen.
    pub fn missing(&self) -> u64 {
        self.missing
    }

    /// Mean (NaN before any sample).
    pub fn mean(&self) -> f64 {
        if self.n > 0 { self.mean } else { f64::NAN }
    }

    /// 1-sigma standard deviation (divided by n - 1; 0 for one sample, NaN for none).
    pub fn std(&self) -> f64 {
        match self.n {
            0 => f64::NAN,
            1 => 0.0,
            n => (self.m2 / (n - 1) as f64).sqrt(),
        }
    }

    /// Smallest sample (NaN before any).
    pub fn min(&self) -> f64 {
        if self.n > 0 { self.min } else { f64::NAN }
    }

    /// Largest sample (NaN before any).
    pub fn max(&self) -> f64 {
        if self.n > 0 { self.max } else { f64::NAN }
    }

    /// Samples at the maximum when it was held for `run` samples or more in a row at least
    /// once (saturation), else 0.
    pub fn held_at_max(&self, run: u64) -> u64 {
        if self.at_max.2 >= run { self.at_max.0 } else { 0 }
    }

    /// The same at the minimum.
    pub fn held_at_min(&self, run: u64) -> u64 {
        if self.at_min.2 >= run { self.at_min.0 } else { 0 }
    }
}

/// Root mean square of `y - truth`.
pub fn rmse(y: &[f64], truth: &[f64]) -> f64 {
    let n = y.len().min(truth.len());
    if n == 0 {
        return f64::NAN;
    }
    (y.iter().zip(truth).map(|(a, b)| (a - b) * (a - b)).sum::<f64>() / n as f64).sqrt()
}

/// Std of the error `y - truth` (its bias removed).
pub fn error_std(y: &[f64], truth: &[f64]) -> f64 {
    let e: Vec<f64> = y.iter().zip(truth).map(|(a, b)| a - b).collect();
    std(&e)
}

/// The delay of `y` behind `truth`, seconds (positive: `y` late): the shift that best aligns
/// them (least squares), the nearest such shift to zero (a periodic truth aligns every
/// period), within `±max_lag` samples, refined between samples by a parabola.
pub fn lag(y: &[f64], truth: &[f64], rate_hz: f64, max_lag: usize) -> f64 {
    let n = y.len().min(truth.len());
    if n <= 2 * max_lag + 2 {
        return f64::NAN;
    }
    let m = max_lag as isize;
    // sum of (y[t] - truth[t - d])^2 over the part every shift shares
    let cost = |d: isize| ((m..n as isize - m).map(|t| (y[t as usize] - truth[(t - d) as usize]).powi(2))).sum::<f64>();
    let mut d = 0isize;
    let mut c = cost(0);
    let step = if cost(1) < cost(-1) { 1 } else { -1 };
    while (d + step).abs() <= m {
        let next = cost(d + step);
        if next >= c {
            break;
        }
        d += step;
        c = next;
    }
    let mut shift = d as f64;
    if d.abs() < m {
        let (a, b, e) = (cost(d - 1), c, cost(d + 1));
        let den = a - 2.0 * b + e;
        if den > 0.0 {
            shift += 0.5 * (a - e) / den;
        }
    }
    shift / rate_hz
}

/// The highest tone of the bandwidth probe `compare` runs, as a fraction of the sample rate
/// (below Nyquist, 0.5, with room for the tone to be resolved): a filter whose gain stays
/// above -3 dB up to it has a bandwidth above `PROBE_TOP` fs.
pub const PROBE_TOP: f64 = 0.45;

/// A multi-tone probe: tones on exact DFT bins of a window, Schroeder phases (a low crest
/// factor), each of amplitude `amplitude`.
#[derive(Debug, Clone)]
#[non_exhaustive]
pub struct Probe {
    /// Tone frequencies, Hz, ascending.
    pub freqs_hz: Vec<f64>,
    /// Tone phases, rad.
    pub phases: Vec<f64>,
    /// Amplitude of each tone.
    pub amplitude: f64,
    rate_hz: f64,
    /// The analysis window: the last `window` samples.
    window: usize,
    /// For the length of the first output measured: the probe's own projections on its tones,
    /// and the tones' cosines and sines over the window when they fit in
    /// [`PROBE_TABLE_BYTES`] (the same for every filter measured with it: computed once).
    own: std::sync::OnceLock<Own>,
    /// The signal of the first length asked for (the experiment makes it, then measures
    /// outputs of the same length).
    signal: std::sync::OnceLock<(usize, Vec<f64>)>,
}

/// The most memory a probe keeps its tones' cosines and sines in (else they are computed
/// for each output measured).
pub const PROBE_TABLE_BYTES: usize = 64 << 20;

/// What a probe computes once for outputs of one length.
#[derive(Debug, Clone)]
struct Own {
    len: usize,
    projections: Vec<(f64, f64)>,
    /// Per tone, per sample of the window: (cos, sin) of its phase.
    trig: Option<Vec<(f64, f64)>>,
}

/// A filter's measured response at the probe's tones.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Response {
    /// Tone frequencies, Hz.
    pub freqs_hz: Vec<f64>,
    /// |H| at each tone.
    pub gain: Vec<f64>,
    /// arg H at each tone, rad (unwrapped from the lowest tone up).
    pub phase: Vec<f64>,
    /// The first frequency where the gain falls below 1/sqrt(2) (log-interpolated between
    /// tones); None when it never does up to the highest tone.
    pub bandwidth_hz: Option<f64>,
    /// Delay, s: the slope of the phase over the tones below a quarter of the bandwidth (the
    /// low-frequency group delay of a low-pass filter).
    pub delay_s: f64,
}

impl Probe {
    /// `tones` tones log-spaced from `f_lo` to `f_hi` Hz, analysed over the last `window`
    /// samples of `len` at `rate_hz` (bins that coincide are merged).
    pub fn new(rate_hz: f64, window: usize, tones: usize, f_lo: f64, f_hi: f64, amplitude: f64) -> Self {
        let bin = rate_hz / window as f64;
        let mut bins: Vec<usize> = (0..tones)
            .map(|k| {
                let f = f_lo * (f_hi / f_lo).powf(k as f64 / (tones.max(2) - 1) as f64);
                ((f / bin).round() as usize).max(1)
            })
            .collect();
        bins.dedup();
        let k = bins.len() as f64;
        let phases = (0..bins.len()).map(|i| -PI * (i as f64) * (i as f64 + 1.0) / k).collect();
        let freqs_hz = bins.iter().map(|&b| b as f64 * bin).collect();
        Self {
            freqs_hz,
            phases,
            amplitude,
            rate_hz,
            window,
            own: std::sync::OnceLock::new(),
            signal: std::sync::OnceLock::new(),
        }
    }

    /// The probe signal, `len` samples.
    pub fn signal(&self, len: usize) -> Vec<f64> {
        self.signal_ref(len, |x| x.to_vec())
    }

    /// `f` of the probe signal of `len` samples: the one kept for the first length asked for,
    /// or a new one.
    fn signal_ref<R>(&self, len: usize, f: impl FnOnce(&[f64]) -> R) -> R {
        let (kept, x) = self.signal.get_or_init(|| (len, self.make_signal(len)));
        if *kept == len { f(x) } else { f(&self.make_signal(len)) }
    }

    /// The sum of the tones at each sample (in tone order), stretches of samples on every
    /// core outside a rayon task (see `memo::outside_tasks`: this runs in a once-cell).
    fn make_signal(&self, len: usize) -> Vec<f64> {
        const STRETCH: usize = 1 << 12;
        let starts: Vec<usize> = (0..len).step_by(STRETCH).collect();
        let at = |t: usize| {
            let ts = t as f64 / self.rate_hz;
            self.freqs_hz.iter().zip(&self.phases).map(|(f, p)| (2.0 * PI * f * ts + p).sin()).sum::<f64>()
                * self.amplitude
        };
        crate::memo::outside_tasks(&starts, |&t0| (t0..(t0 + STRETCH).min(len)).map(at).collect::<Vec<f64>>()).concat()
    }

    /// Computes, on every core, what [`Probe::response`] measures outputs of `len` samples
    /// against (the probe's own projections, its tones' table); the first call, or the
    /// first response, decides the length kept. Call it outside parallel tasks that will
    /// measure with the probe: inside one it runs on one core.
    pub fn prepare(&self, len: usize) {
        self.own.get_or_init(|| self.own_for(len, true));
    }

    /// The analysed window of an output of `len` samples: its first sample and its length.
    fn span(&self, len: usize) -> (usize, usize) {
        let start = len.saturating_sub(self.window);
        (start, len - start)
    }

    /// The phase of tone `f` at sample `t`, rad.
    fn angle(&self, f: f64, t: usize) -> f64 {
        2.0 * PI * f * t as f64 / self.rate_hz
    }

    /// (sum s_t cos, sum s_t sin) of tone `f`'s phase over the window from `start`, in order.
    fn project(&self, s: &[f64], start: usize, f: f64) -> (f64, f64) {
        let (mut c, mut q) = (0.0, 0.0);
        for (t, v) in s.iter().enumerate().skip(start) {
            let a = self.angle(f, t);
            c += v * a.cos();
            q += v * a.sin();
        }
        (c, q)
    }

    /// [`Probe::project`] from one tone's (cos, sin) table over the window: the same sums.
    fn project_table(s: &[f64], start: usize, trig: &[(f64, f64)]) -> (f64, f64) {
        let (mut c, mut q) = (0.0, 0.0);
        for (v, (co, si)) in s[start..].iter().zip(trig) {
            c += v * co;
            q += v * si;
        }
        (c, q)
    }

    /// What is the same for every output of `len` samples (the table only when asked and
    /// small enough): tones on every core outside a rayon task (see `memo::outside_tasks`:
    /// this runs in a once-cell), each tone's samples in order.
    fn own_for(&self, len: usize, table: bool) -> Own {
        let (start, n) = self.span(len);
        let trig: Option<Vec<(f64, f64)>> = (table && n * self.freqs_hz.len() * 16 <= PROBE_TABLE_BYTES).then(|| {
            crate::memo::outside_tasks(&self.freqs_hz, |&f| {
                (start..len)
                    .map(|t| {
                        let a = self.angle(f, t);
                        (a.cos(), a.sin())
                    })
                    .collect::<Vec<_>>()
            })
            .concat()
        });
        // The probe's own projections, from the table when there is one.
        let tones: Vec<usize> = (0..self.freqs_hz.len()).collect();
        let projections = self.signal_ref(len, |x| match &trig {
            Some(trig) => {
                crate::memo::outside_tasks(&tones, |&k| Self::project_table(x, start, &trig[k * n..(k + 1) * n]))
            }
            None => crate::memo::outside_tasks(&self.freqs_hz, |&f| self.project(x, start, f)),
        });
        Own { len, projections, trig }
    }

    /// The response of a filter whose output to (this probe + noise) is `y`, `len` samples
    /// (the last `window` are analysed).
    pub fn response(&self, y: &[f64]) -> Response {
        let len = y.len();
        let (start, n) = self.span(len);
        let own = self.own.get_or_init(|| self.own_for(len, true));
        let computed;
        let own = if own.len == len {
            own
        } else {
            computed = self.own_for(len, false);
            &computed
        };
        // The same sums as `project`, from the table.
        let project_y = |k: usize, f: f64| match &own.trig {
            Some(trig) => Self::project_table(y, start, &trig[k * n..(k + 1) * n]),
            None => self.project(y, start, f),
        };
        let (mut gain, mut phase) = (Vec::new(), Vec::new());
        let mut last = 0.0;
        for (k, (&f, &(xc, xs))) in self.freqs_hz.iter().zip(&own.projections).enumerate() {
            let (yc, ys) = project_y(k, f);
            // H = Y / X with Y = ys + i yc (the sine's phasor convention).
            let (yr, yi) = (ys, yc);
            let (xr, xi) = (xs, xc);
            let den = xr * xr + xi * xi;
            let (hr, hi) = ((yr * xr + yi * xi) / den, (yi * xr - yr * xi) / den);
            gain.push((hr * hr + hi * hi).sqrt());
            let mut p = hi.atan2(hr);
            while p - last > PI {
                p -= 2.0 * PI;
            }
            while p - last < -PI {
                p += 2.0 * PI;
            }
            last = p;
            phase.push(p);
        }
        let cut = std::f64::consts::FRAC_1_SQRT_2;
        let bandwidth_hz = gain.iter().position(|&g| g < cut).map(|k| {
            if k == 0 {
                return self.freqs_hz[0];
            }
            let (f0, f1, g0, g1) = (self.freqs_hz[k - 1], self.freqs_hz[k], gain[k - 1], gain[k]);
            let w = ((g0 / cut).ln() / (g0 / g1).ln()).clamp(0.0, 1.0);
            f0 * (f1 / f0).powf(w)
        });
        // Delay: the least-squares slope of -phase against omega over the tones well inside
        // the pass band (below a quarter of the bandwidth; at least the lowest tone).
        let top = bandwidth_hz.map_or(0.1 * self.rate_hz, |b| b / 4.0);
        let (mut num, mut den) = (0.0, 0.0);
        for (k, (&f, &p)) in self.freqs_hz.iter().zip(&phase).enumerate() {
            if k == 0 || f <= top {
                let w = 2.0 * PI * f;
                num -= w * p;
                den += w * w;
            }
        }
        let delay_s = num / den;
        Response { freqs_hz: self.freqs_hz.clone(), gain, phase, bandwidth_hz, delay_s }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::filter::RunningMean;

    #[test]
    fn a_moving_average_measures_as_its_theory() {
        // M = 15 at 150 Hz: -3 dB at 0.443 * 150 / 15 = 4.43 Hz, delay 7 samples.
        let (rate, n) = (150.0, 30_000);
        let probe = Probe::new(rate, n - 300, 40, 0.05, 60.0, 1.0);
        let x = probe.signal(n);
        let mut f = RunningMean::new(15).expect("m > 0");
        let y: Vec<f64> = x.iter().map(|&v| f.push(v)).collect();
        let r = probe.response(&y);
        let bw = r.bandwidth_hz.expect("a low-pass");
        assert!((bw - 4.43).abs() < 0.15, "{bw}");
        assert!((r.delay_s - 7.0 / rate).abs() < 1e-3, "{}", r.delay_s);
        assert!((r.gain[0] - 1.0).abs() < 1e-3, "{}", r.gain[0]);
    }

    /// A response is the same bits whichever way the probe got what it measures against:
    /// prepared on every core, made by the first response (inside a rayon task: one core), or
    /// computed afresh without the table for an output of another length.
    #[test]
    fn a_probe_measures_the_same_prepared_lazily_or_without_its_table() {
        let (rate, n) = (150.0, 20_000);
        let make = || Probe::new(rate, n - 500, 24, 0.1, 60.0, 0.7);
        let mut s = crate::rng::Stream::new(9, 0, 0);
        let outputs: Vec<Vec<f64>> = [n, n - 123]
            .iter()
            .map(|&len| {
                let x = make().signal(len);
                let mut f = RunningMean::new(7).expect("m > 0");
                x.iter().map(|&v| f.push(v + 0.1 * s.normal())).collect()
            })
            .collect();
        let bits =
            |r: Response| (r.gain.iter().chain(&r.phase).map(|v| v.to_bits()).collect::<Vec<_>>(), r.delay_s.to_bits());
        for y in &outputs {
            let prepared = make();
            prepared.prepare(y.len());
            let lazy_in_a_task = rayon::join(|| make().response(y), || ()).0;
            // A probe kept for the other length measures this one without a table.
            let other = make();
            other.prepare(if y.len() == n { n - 123 } else { n });
            let want = bits(prepared.response(y));
            assert_eq!(bits(lazy_in_a_task), want);
            assert_eq!(bits(other.response(y)), want);
            assert_eq!(bits(make().response(y)), want);
        }
    }

    #[test]
    fn lag_finds_a_known_shift_and_errors_are_measured() {
        let rate = 100.0;
        let truth: Vec<f64> = (0..5000).map(|k| (k as f64 * 0.01 * 2.0 * PI * 0.5).sin()).collect();
        let late: Vec<f64> = (0..5000).map(|k| ((k as f64 - 7.3) * 0.01 * 2.0 * PI * 0.5).sin()).collect();
        let l = lag(&late, &truth, rate, 50);
        assert!((l - 0.073).abs() < 0.002, "{l}");
        assert!((std(&[1.0, 2.0, 3.0, 4.0]) - 1.2909944487358056).abs() < 1e-15);
        assert_eq!(rmse(&[1.0, 3.0], &[0.0, 3.0]), (0.5f64).sqrt());
        assert!((error_std(&[1.0, 2.0, 3.0], &[0.0, 1.0, 2.0])).abs() < 1e-15);
    }
}
