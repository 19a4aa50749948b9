//! The adaptive filter of `kalman` and `sage-husa`: low noise at rest, open in motion.
//!
//! Two stages. The first is the array Kalman filter of the paper's form with a rate random
//! walk so wide that its rate follows every sample: it fuses the gyros with the optimal
//! weights, learns the differences between their biases (which motion never reaches: Yuan et
//! al. 2015's observation, here inside the filter), leaves a gyro that is missing out, and
//! hands on one fused measurement of the sensor's low-passed rate with its variance. For one
//! gyro it is the gyro.
//!
//! The second runs a ladder of steady-state Kalman filters on that fused channel, each with
//! the sensor's low-pass as a state: at the bottom a random walk at the rest bandwidth (0.5
//! Hz by default), then constant-jerk models from 6 times that (3 Hz) up, half a decade apart, as
//! far as 0.45 fs ([`rung_bandwidths`]: 3, 9.5 and 30 Hz at 150 Hz, up to 300 Hz at 1 kHz), and
//! at the top the sensor's inverse (a random walk with no
//! smoothing: the rate the low-passed samples imply). Each neighbouring pair is tested for
//! agreement: D = EWMA over 0.13 s of (x_i - x_(i+1))^2 / sigma_i^2, where sigma_i is the
//! standard deviation of their difference at rest, computed from the calibrated noise
//! spectrum (white, flicker, rate random walk, quantization, through the sensor) and the two
//! filters' responses. A pair opens from D = 1.5 (fully at 4; the rest filter's pair from 3,
//! fully at 8): the output moves to the wider filter; a wider pair open forces the narrower
//! ones open. The narrow filters run on their
//! own throughout (not re-synchronised), so a filter is trusted again only once it has
//! converged back to its wider neighbour.
//!
//! Why this and not the alternatives the literature offers (measured on the paper preset's
//! sine and on broadband motions; docs/filters.md has the figures): one fixed
//! kinematic filter cannot be narrow at rest and wide in motion; an IMM of a narrow and a wide
//! model (Blom & Bar-Shalom) mixes the wide model's jerk uncertainty into the narrow one and
//! stays 0.72x-0.86x raw at rest; innovation-based adaptive Q reacts only after the error has
//! grown; re-synchronising a narrow filter to the wide one lets it be trusted before it has
//! shown it can follow (a 2 Hz vibration came out 1.25x raw). The ladder keeps every filter
//! honest, and its top is never worse than the raw samples: it undoes the sensor's lag,
//! which is most of a raw gyro's error in motion.
//!
//! The ladder's gains and rest statistics are precomputed for the fused noise variance on a
//! grid of half octaves (1/8x to 64x the calibrated one); each step interpolates them (linearly
//! in log scale) at the variance the first stage reports (gyros missing, or Sage-Husa's R
//! estimate), so a step allocates nothing and costs a few dozen operations per rung.

use super::calibration::{Calibration, ChannelNoise};
use super::kalman::{KalmanModel, NoiseScale, Running, wide_stage};
use super::motion::{Channel, M4, Motion, V4};
use super::{Denoiser, FilterError, RUpdate, SageHusa, check_sample};
use crate::ConfigError;
use nalgebra::Complex;

/// The first constant-jerk rung's bandwidth over the rest bandwidth (3 Hz at the default
/// 0.5 Hz). Measured on a paper board at rest (std over the raw mean's), the rungs half a
/// decade apart: 0.46x from sqrt(10) x the rest bandwidth, 0.45x from 5.6x, 0.43x from 10x;
/// `compare` gives 0.43x from 6x, with its motion figures as with the rungs 3, 12, 40 Hz.
pub const FIRST_RUNG_RATIO: f64 = 6.0;
/// The ratio between neighbouring rungs: half a decade. Motion between two rungs is followed
/// by the wider, at most sqrt(10) = 3.2 times the bandwidth it needs, so with at most
/// 10^(1/4) = 1.8 times the noise; an octave apart (rungs from 1 Hz: more pairs to open
/// falsely at rest) gave 0.49x raw at rest on a paper board where 3, 12 and 40 Hz gave 0.44x,
/// for no gain in motion.
pub const RUNG_RATIO: f64 = 3.162_277_660_168_379_5;

/// The constant-jerk rungs of a ladder resting at `rest_hz` and sampled at `dt`, Hz: from
/// [`FIRST_RUNG_RATIO`] times the rest bandwidth, [`RUNG_RATIO`] apart, up to
/// [`super::MAX_BANDWIDTH_FRACTION`] (0.45) of the sample rate: 3, 9.5 and 30 Hz at 150 Hz;
/// 3, 9.5, 30, 95 and 300 Hz at 1 kHz; 3 and 9.5 Hz at 50 Hz.
pub fn rung_bandwidths(rest_hz: f64, dt: f64) -> Vec<f64> {
    let top = super::motion::MAX_BANDWIDTH_FRACTION / dt;
    (0..64).map(|k| rest_hz * FIRST_RUNG_RATIO * RUNG_RATIO.powi(k)).take_while(|&b| b <= top).collect()
}
/// The default rest bandwidth of the adaptive filters, Hz.
pub const DEFAULT_REST_BANDWIDTH_HZ: f64 = 0.5;
/// The agreement test's averaging time, s.
pub const TEST_TIME_S: f64 = 20.0 / 150.0;
/// D at which a pair starts to open, and at which it is fully open.
pub const OPEN: (f64, f64) = (1.5, 4.0);
/// The same for the rest filter and the one above it: stricter, so that at rest the filter
/// stays at its rest bandwidth (false alarms 1% of the time on the paper preset instead of 9%;
/// motion opens it within a few samples all the same).
pub const REST_OPEN: (f64, f64) = (3.0, 8.0);

/// The half-octave grid of noise scales the tables cover: 2^(i/2) for i in
/// -GRID_BELOW..=GRID_ABOVE.
const GRID_BELOW: i32 = 6;
const GRID_ABOVE: i32 = 12;

/// One entry of the table: every rung's gain and every pair's 1 / sigma^2 at one noise scale.
#[derive(Debug, Clone)]
struct Entry {
    gains: Vec<V4>,
    inv_sigma2: Vec<f64>,
    /// The rest rung's innovation variance for this noise, (deg/s)^2 (for the R estimate).
    rest_innovation: f64,
    /// The variance of the top rung's fourth difference at rest for this noise, (deg/s)^2
    /// (for the guard).
    top_hf: f64,
}

/// The guard's bound: the top rung's high-frequency variance (its fourth difference, where
/// noise lives) may reach this many times what the model predicts for it at rest. A low-pass
/// the samples do not have multiplies it by 1 / alpha^2: 1e4 for 0.16 Hz read on a 42 Hz
/// MPU-6050 at 100 Hz (measured 1.3e5 on a shaft at 250 +- 200 deg/s). Real motion puts its
/// own high frequencies there with a right model: the KTH board's hand-held motion reaches 49
/// on the paper preset, a 20 deg/s sine at 0.1 Hz 2.3. 1000 sits a factor of 20 or more from each.
pub const GUARD_VARIANCE_RATIO: f64 = 1000.0;
/// The guard's averaging time, s (at least [`GUARD_MIN_SAMPLES`] samples).
pub const GUARD_TIME_S: f64 = 1.0;
/// The fewest samples the guard averages.
pub const GUARD_MIN_SAMPLES: f64 = 64.0;
/// E[ln X] for X chi-square of one degree of freedom: the guard averages ln(d^2 / v), which a
/// burst of motion moves far less than it moves the mean of d^2.
const E_LN_CHI2_1: f64 = -1.270_362_845_461_478;

/// The run-time guard of a ladder with the sensor's inverse (see [`Ladder::step`]).
#[derive(Debug, Clone)]
struct Guard {
    /// The last four top-rung outputs.
    hist: [f64; 4],
    filled: usize,
    /// EWMA of ln(d4^2 / predicted) - E ln chi2_1.
    level: f64,
    weight: f64,
    a: f64,
    /// The ladder without a sensor state to fall back on.
    fallback: Box<Ladder>,
    /// Where it tripped (the sample) and by how much (the variance ratio).
    tripped: Option<(u64, f64)>,
    /// Steps since the start.
    steps: u64,
    /// Fourth differences averaged so far.
    count: u64,
    /// The largest mean so far (log).
    peak: f64,
    /// Whether the test has accepted the sensor model (until then the output is the
    /// fallback's, which runs alongside).
    confirmed: bool,
}

/// The fewest fourth differences the guard judges on.
const GUARD_FIRST: u64 = 4;

/// A rung's description, for reports.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct Rung {
    /// The motion model.
    pub motion: Motion,
    /// Its -3 dB bandwidth, Hz (None for the sensor's inverse at the top: no smoothing).
    pub bandwidth_hz: Option<f64>,
}

/// What a ladder's construction computes from its noise, sample step, sensor and rest
/// bandwidth alone: the rungs' models and the table of gains and rest statistics (the costly
/// part: tens of thousands of frequency responses). Kept in a [`crate::memo::Memo`], so the
/// ladders `compare` builds for every method and signal (and each guard's fallback) compute
/// it once per distinct input.
#[derive(Debug)]
struct Plan {
    f: Vec<M4>,
    h: V4,
    rungs: Vec<Rung>,
    table: Vec<Entry>,
}

impl Plan {
    fn of(
        noise: &ChannelNoise,
        r: f64,
        dt: f64,
        alpha: Option<f64>,
        rest_hz: f64,
    ) -> Result<std::sync::Arc<Self>, ConfigError> {
        type Key = [u64; 10];
        static MEMO: crate::memo::Memo<Key, Result<std::sync::Arc<Plan>, ConfigError>> = crate::memo::Memo::new(16);
        let key = crate::memo::bits([
            noise.arw,
            noise.bias_instability,
            noise.rrw,
            noise.quantization,
            noise.white_var,
            r,
            dt,
            alpha.map_or(0.0, |_| 1.0),
            alpha.unwrap_or(0.0),
            rest_hz,
        ]);
        MEMO.get_or(key, || Self::compute(noise, r, dt, alpha, rest_hz).map(std::sync::Arc::new))
    }

    fn compute(noise: &ChannelNoise, r: f64, dt: f64, alpha: Option<f64>, rest_hz: f64) -> Result<Self, ConfigError> {
        let bands: Vec<(Motion, f64)> = std::iter::once((Motion::Rw, rest_hz))
            .chain(rung_bandwidths(rest_hz, dt).into_iter().map(|b| (Motion::Cj, b)))
            .collect();
        // Each rung's process noise, found by bisection on its bandwidth (each step a
        // frequency sweep): independent, so on every core (see `memo::outside_tasks`); the first
        // rung out of reach is the error.
        let mut chans =
            crate::memo::outside_tasks(&bands, |&(motion, b)| Channel::for_bandwidth(motion, b, r, dt, alpha))
                .into_iter()
                .collect::<Result<Vec<_>, _>>()?;
        let mut rungs: Vec<Rung> = bands.iter().map(|&(motion, b)| Rung { motion, bandwidth_hz: Some(b) }).collect();
        // The top: the sensor's inverse (a random walk with no smoothing), or the samples
        // themselves without a sensor state.
        chans.push(Channel::new(1, 1e8 * r / dt, dt, alpha));
        rungs.push(Rung { motion: Motion::Rw, bandwidth_hz: None });
        // The integrals' frequencies and the sensor's response at each, the same for every
        // entry; each entry's noise spectrum and each rung's response at every frequency
        // computed once (the integrals of neighbouring pairs share a rung), every term the
        // same number in the same order as one integral at a time gives it. The entries are
        // independent: on every core.
        let grid = SpectralGrid::new(alpha, dt);
        let grid_scales: Vec<i32> = (-GRID_BELOW..=GRID_ABOVE).collect();
        let table = crate::memo::outside_tasks(&grid_scales, |&i| {
            let scale = 2f64.powf(i as f64 / 2.0);
            let rs = r * scale;
            let gains: Vec<V4> = chans.iter().map(|c| c.steady_gain(rs)).collect();
            let noise_here =
                ChannelNoise::new(noise.arw * scale.sqrt(), noise.bias_instability, noise.rrw, noise.quantization, rs);
            let psd = grid.psd(&noise_here, dt);
            let resp: Vec<Vec<Complex<f64>>> = chans
                .iter()
                .zip(&gains)
                .map(|(c, k)| {
                    let t = c.transfer(k);
                    grid.f.iter().map(|&f| t.noise(f)).collect()
                })
                .collect();
            let inv_sigma2 = (0..chans.len() - 1)
                .map(|k| {
                    let s2 = grid.integral(&psd, |j| (resp[k][j] - resp[k + 1][j]).norm_sqr());
                    if s2 > 0.0 { 1.0 / s2 } else { 0.0 }
                })
                .collect();
            let rest = chans[0].transfer(&gains[0]);
            let rest_innovation = grid.integral(&psd, |j| rest.innovation(grid.f[j]).norm_sqr());
            let top = chans.len() - 1;
            let top_hf = grid.integral(&psd, |j| {
                resp[top][j].norm_sqr() * (2.0 * (std::f64::consts::PI * grid.f[j] * dt).sin()).powi(8)
            });
            Entry { gains, inv_sigma2, rest_innovation, top_hf }
        });
        Ok(Self { f: chans.iter().map(|c| c.f).collect(), h: chans[0].h, rungs, table })
    }
}

/// The ladder of steady-state filters on one fused channel (see the module docs).
#[derive(Debug, Clone)]
pub struct Ladder {
    /// The rungs' models and the table (shared by every ladder of the same inputs).
    plan: std::sync::Arc<Plan>,
    /// The entry for the last step's noise scale `cur_scale`.
    cur: Entry,
    cur_scale: f64,
    r_full: f64,
    /// What the first stage's variance over `r_full` is for the calibrated noise (1 for a
    /// fixed R; for an R estimated from the samples, their variance ratio).
    scale_unit: f64,
    x: Vec<V4>,
    d: Vec<f64>,
    beta: Vec<f64>,
    a: f64,
    started: bool,
    /// Measurements since the start.
    seen: u64,
    /// Steps in a row without a measurement, and how many end the coast (a restart).
    coasting: usize,
    max_coast: usize,
    /// The last output, held through the rest of a stretch without measurements once the
    /// coast has ended (NaN before the first measurement).
    last: f64,
    /// The single-gyro Sage-Husa R estimate: its scale and forgetting factor (None: off).
    r_scale: Option<(f64, f64)>,
    /// The guard on the sensor's inverse (None without a sensor state).
    guard: Option<Guard>,
    /// The sensor's bandwidth, Hz (for the guard's notice).
    sensor_hz: Option<f64>,
}

impl Ladder {
    /// The ladder for a fused channel of white-noise variance `r` per sample and noise terms
    /// `noise`, sampled at `dt`, through a sensor of coefficient `alpha` (None: no sensor
    /// state), resting at `rest_hz`. `r_ref` is the variance the first stage reports for
    /// that noise (with every gyro present): a step's noise scale is its reported variance
    /// over `r_ref`.
    pub(crate) fn new(
        noise: &ChannelNoise,
        r: f64,
        r_ref: f64,
        dt: f64,
        alpha: Option<f64>,
        rest_hz: f64,
    ) -> Result<Self, ConfigError> {
        if !(r_ref.is_finite() && r_ref > 0.0) {
            return Err(ConfigError::invalid(
                "r",
                format!("the reference variance must be finite and > 0, got {r_ref}"),
            ));
        }
        if !(r.is_finite() && r > 0.0) {
            return Err(ConfigError::invalid("r", format!("the fused noise variance must be finite and > 0, got {r}")));
        }
        super::motion::check_bandwidth(rest_hz, dt)?;
        let plan = Plan::of(noise, r, dt, alpha, rest_hz)?;
        let k = plan.f.len();
        let cur = plan.table[GRID_BELOW as usize].clone();
        // With the sensor's inverse at the top, a guard and the same ladder without it.
        let guard = match alpha {
            Some(_) => Some(Guard {
                hist: [0.0; 4],
                filled: 0,
                level: 0.0,
                weight: 0.0,
                a: 1.0 / (GUARD_TIME_S / dt).max(GUARD_MIN_SAMPLES),
                fallback: Box::new(Self::new(noise, r, r_ref, dt, None, rest_hz)?),
                tripped: None,
                steps: 0,
                count: 0,
                peak: f64::NEG_INFINITY,
                confirmed: false,
            }),
            None => None,
        };
        let sensor_hz = alpha.map(|a| -(1.0 - a).ln() / (2.0 * std::f64::consts::PI * dt));
        Ok(Self {
            plan,
            cur,
            cur_scale: 1.0,
            r_full: r_ref,
            scale_unit: 1.0,
            x: vec![V4::zeros(); k],
            d: vec![0.0; k - 1],
            beta: vec![0.0; k - 1],
            a: (dt / TEST_TIME_S).min(1.0),
            started: false,
            seen: 0,
            coasting: 0,
            max_coast: (super::dense::MAX_COAST_S / dt).ceil() as usize,
            last: f64::NAN,
            r_scale: None,
            guard,
            sensor_hz,
        })
    }

    /// The same ladder estimating the noise's scale itself while it rests, within [1/2, 2]
    /// of the calibrated one (the improved Sage-Husa R estimate for one gyro, which has no
    /// second gyro to tell noise from motion: it learns only while the rest filter agrees
    /// well with the one above it, and in motion the adaptation moves the bandwidth, not R):
    /// s = s (b + (1 - b) e^2 / S) with e the rest filter's innovation and S its variance.
    pub(crate) fn with_r_estimate(mut self, forgetting: f64) -> Self {
        self.set_r_estimate(forgetting);
        self
    }

    /// [`Ladder::with_r_estimate`] in place, the guard's fallback ladder included.
    fn set_r_estimate(&mut self, forgetting: f64) {
        self.r_scale = Some((1.0, forgetting));
        if let Some(g) = self.guard.as_mut() {
            g.fallback.set_r_estimate(forgetting);
        }
    }

    /// Where the guard found the samples contradicting the sensor model and fell back to the
    /// ladder without the sensor's inverse: the sample, and the ratio of the top rung's
    /// high-frequency variance to the model's.
    pub fn fell_back(&self) -> Option<(u64, f64)> {
        self.guard.as_ref().and_then(|g| g.tripped)
    }

    /// The guard's running estimate of the top rung's high-frequency variance over the
    /// model's (None before it has one, or without a sensor state), and the largest so far.
    pub fn guard_ratio(&self) -> Option<(f64, f64)> {
        self.guard.as_ref().filter(|g| g.weight > 0.0).map(|g| ((g.level / g.weight).exp(), g.peak.exp()))
    }

    /// The sensor bandwidth the ladder inverts, Hz (None: no sensor state).
    pub fn sensor_hz(&self) -> Option<f64> {
        self.sensor_hz
    }

    /// The same ladder for a first stage whose reported variance over `r_ref` is `unit`, not 1,
    /// for the calibrated noise (the array's Sage-Husa, whose R scale comes from the samples'
    /// differences: see [`differential_unit`]).
    pub(crate) fn with_scale_unit(mut self, unit: f64) -> Self {
        self.scale_unit = unit;
        if let Some(g) = self.guard.as_mut() {
            g.fallback.scale_unit = unit;
        }
        self
    }

    /// The table's entry for noise scale `scale`, interpolated linearly in log scale between
    /// the two grid points around it (into `cur`, allocating nothing).
    fn interpolate(&mut self, scale: f64) {
        let u = (2.0 * scale.max(f64::MIN_POSITIVE).log2()).clamp(-GRID_BELOW as f64, GRID_ABOVE as f64);
        let i0 = (u.floor() as i32 + GRID_BELOW) as usize;
        let i1 = (i0 + 1).min(self.plan.table.len() - 1);
        let t = u - u.floor();
        let (a, b) = (&self.plan.table[i0], &self.plan.table[i1]);
        for (g, (ga, gb)) in self.cur.gains.iter_mut().zip(a.gains.iter().zip(&b.gains)) {
            *g = ga + (gb - ga) * t;
        }
        for (v, (va, vb)) in self.cur.inv_sigma2.iter_mut().zip(a.inv_sigma2.iter().zip(&b.inv_sigma2)) {
            *v = va + (vb - va) * t;
        }
        self.cur.rest_innovation = a.rest_innovation + (b.rest_innovation - a.rest_innovation) * t;
        self.cur_scale = scale;
    }

    /// The rungs, narrowest first.
    pub fn rungs(&self) -> &[Rung] {
        &self.plan.rungs
    }

    /// How far each pair is open (0: the narrower filter is trusted; 1: the wider one).
    pub fn openness(&self) -> &[f64] {
        &self.beta
    }

    /// Back to no sample seen.
    pub fn reset(&mut self) {
        self.started = false;
        self.seen = 0;
        self.coasting = 0;
        self.last = f64::NAN;
        self.d.fill(0.0);
        self.beta.fill(0.0);
        if let Some((s, _)) = self.r_scale.as_mut() {
            *s = 1.0;
        }
        if let Some(g) = self.guard.as_mut() {
            g.filled = 0;
            g.level = 0.0;
            g.weight = 0.0;
            g.tripped = None;
            g.steps = 0;
            g.count = 0;
            g.confirmed = false;
            g.fallback.reset();
        }
    }

    /// One fused measurement `z` (deg/s; NaN: none this step) of variance `r`, the rate out.
    ///
    /// With the sensor's inverse at the top, a guard watches that rung: the fourth difference
    /// of its output (where noise lives and smooth motion hardly reaches), averaged over
    /// [`GUARD_TIME_S`] in log scale, against the variance the model predicts for it at rest.
    /// A sensor bandwidth the samples do not have (drift read as a low-pass, a register
    /// misread) makes that rung multiply the noise by up to 1 / alpha^2; past
    /// [`GUARD_VARIANCE_RATIO`] the ladder falls back, for the rest of the run, to the same
    /// ladder without the sensor state (whose top rung is the fused rate itself), and
    /// [`Ladder::fell_back`] says where.
    #[inline]
    pub fn step(&mut self, z: f64, r: f64) -> f64 {
        if let Some(g) = self.guard.as_mut() {
            g.steps += 1;
            if g.tripped.is_some() {
                self.seen += u64::from(!z.is_nan());
                return g.fallback.step(z, r);
            }
        }
        let k = self.x.len();
        // A long stretch without measurements ends the coast: the next one starts afresh
        // (the narrow filters would otherwise take their own time to find the rate again,
        // and the constant-jerk ones extrapolate the last jerk meanwhile).
        self.coasting = if z.is_nan() { self.coasting + 1 } else { 0 };
        if self.coasting >= self.max_coast {
            self.started = false;
            self.d.fill(0.0);
            self.beta.fill(0.0);
        }
        if !self.started {
            if z.is_nan() {
                return self.last;
            }
            for x in &mut self.x {
                *x = V4::new(z, 0.0, 0.0, z);
            }
            self.started = true;
        }
        let scale = (r / self.r_full / self.scale_unit) * self.r_scale.map_or(1.0, |(s, _)| s);
        if scale != self.cur_scale {
            self.interpolate(scale);
        }
        let entry = &self.cur;
        let mut rest_innov = 0.0;
        for (n, (x, f)) in self.x.iter_mut().zip(&self.plan.f).enumerate() {
            let xp = f * *x;
            if z.is_nan() {
                *x = xp;
                continue;
            }
            let e = z - self.plan.h.dot(&xp);
            if n == 0 {
                rest_innov = e;
            }
            *x = xp + entry.gains[n] * e;
        }
        for p in 0..k - 1 {
            let dd = self.x[p][0] - self.x[p + 1][0];
            self.d[p] += self.a * (dd * dd * entry.inv_sigma2[p] - self.d[p]);
            let (lo, hi) = if p == 0 { REST_OPEN } else { OPEN };
            self.beta[p] = ((self.d[p] - lo) / (hi - lo)).clamp(0.0, 1.0);
        }
        for p in (0..k.saturating_sub(2)).rev() {
            self.beta[p] = self.beta[p].max(self.beta[p + 1]);
        }
        let mut y = self.x[k - 1][0];
        for p in (0..k - 1).rev() {
            y += (1.0 - self.beta[p]) * (self.x[p][0] - y);
        }
        self.seen += u64::from(!z.is_nan());
        if let Some(g) = self.guard.as_mut()
            && !z.is_nan()
        {
            let top = self.x[k - 1][0];
            if g.filled == 4 {
                let d4 = top - 4.0 * g.hist[3] + 6.0 * g.hist[2] - 4.0 * g.hist[1] + g.hist[0];
                let v = entry.top_hf.max(f64::MIN_POSITIVE);
                let l = (d4 * d4 / v).max(1e-300).ln() - E_LN_CHI2_1;
                g.level += g.a * (l - g.level);
                g.weight += g.a * (1.0 - g.weight);
                g.count += 1;
                // A sequential test: the mean of n terms (n up to the window's 1 / a) beyond the
                // bound by four of its standard errors (ln chi2_1 has sd pi / sqrt 2), so a
                // sensor model off by 1e4 trips within a few samples and one that fits never.
                let n = (g.count as f64).min(1.0 / g.a);
                if g.count >= GUARD_FIRST {
                    g.peak = g.peak.max(g.level / g.weight);
                }
                let excess = g.level / g.weight - GUARD_VARIANCE_RATIO.ln();
                let bar = 4.0 * std::f64::consts::PI / std::f64::consts::SQRT_2 / n.sqrt();
                if g.count >= GUARD_FIRST && excess > bar {
                    g.tripped = Some((g.steps - 1, (g.level / g.weight).exp()));
                    if g.confirmed {
                        g.fallback.reset();
                    }
                    let y = g.fallback.step(z, r);
                    self.last = y;
                    return y;
                }
                if g.count >= GUARD_FIRST && -excess > bar {
                    g.confirmed = true;
                }
            } else {
                g.filled += 1;
            }
            g.hist.rotate_left(1);
            g.hist[3] = top;
            if !g.confirmed {
                // Until the model is confirmed the output is the fallback's (R learnt after).
                let y0 = g.fallback.step(z, r);
                self.last = y0;
                return y0;
            }
        } else if let Some(g) = self.guard.as_mut()
            && !g.confirmed
        {
            return g.fallback.step(z, r);
        }
        // R is learnt at rest only: the rest filter inside its agreement with the one above
        // (D below 2, short of opening at 3; below 1 the samples kept are the quiet ones, and
        // at a 20 Hz rest bandwidth the estimate came out 30% low), after two test times.
        if let Some((s, b)) = self.r_scale.as_mut()
            && !z.is_nan()
            && self.d[0] < 2.0
            && self.seen as f64 * self.a > 2.0
        {
            let expected = entry.rest_innovation;
            *s = (*s * (*b + (1.0 - *b) * rest_innov * rest_innov / expected)).clamp(0.5, 2.0);
        }
        self.last = y;
        y
    }
}

/// The adaptive default of `kalman` and `sage-husa` (see the module docs): the wide first
/// stage, then the ladder.
pub struct AdaptiveKalman {
    stage1: Running,
    ladder: Ladder,
    width: usize,
    /// `kalman` on an array: the noise scale the ladder judges by, estimated from the gyros'
    /// differences (the first stage keeps the calibrated R).
    noise: Option<NoiseScale>,
}

impl AdaptiveKalman {
    /// The adaptive Kalman filter of a calibrated array, resting at `rest_hz`, with the sensor's
    /// low-pass as a state when `sensor` (and the calibration knows its bandwidth).
    pub fn new(cal: &Calibration, rest_hz: f64, sensor: bool) -> Result<Self, ConfigError> {
        let wide = KalmanModel::from_calibration(cal, None, &[])?.widened()?;
        let mut f = Self::with_stage1(cal, wide_stage(&wide, None), rest_hz, sensor)?;
        if cal.gyros >= 2 {
            let (wide, params) = SageHusa::builder(wide).checked()?;
            f.noise = Some(NoiseScale::new(&params, wide.r(), cal.gyros));
            let alpha = if sensor { cal.sensor_alpha() } else { None };
            f.ladder = f.ladder.with_scale_unit(differential_unit(cal, alpha)?);
        }
        Ok(f)
    }

    /// The improved Sage-Husa form: for an array the first stage estimates R's scale from the
    /// differences between the gyros (motion never reaches them) with forgetting factor `b`;
    /// for one gyro the ladder estimates it while it rests, within [1/2, 2] of the calibrated R.
    pub fn sage_husa(cal: &Calibration, rest_hz: f64, sensor: bool, b: f64) -> Result<Self, ConfigError> {
        let wide = KalmanModel::from_calibration(cal, None, &[])?.widened()?;
        if cal.gyros == 1 {
            if !(b > 0.0 && b < 1.0) {
                return Err(ConfigError::invalid("forgetting", format!("must be in (0, 1), got {b}")));
            }
            let mut f = Self::with_stage1(cal, wide_stage(&wide, None), rest_hz, sensor)?;
            f.ladder = f.ladder.with_r_estimate(b);
            return Ok(f);
        }
        let (wide, params) = SageHusa::builder(wide).forgetting(b).r_update(RUpdate::DifferentialScale).checked()?;
        let mut f = Self::with_stage1(cal, wide_stage(&wide, Some(params)), rest_hz, sensor)?;
        let alpha = if sensor { cal.sensor_alpha() } else { None };
        f.ladder = f.ladder.with_scale_unit(differential_unit(cal, alpha)?);
        Ok(f)
    }

    fn with_stage1(cal: &Calibration, stage1: Running, rest_hz: f64, sensor: bool) -> Result<Self, ConfigError> {
        let alpha = if sensor { cal.sensor_alpha() } else { None };
        // The first stage's rate variance with every gyro present: 1 / (1' R^-1 1).
        let r_ref = crate::fusion::Weights::optimal(&cal.r, cal.gyros)?.output_variance(&cal.r);
        let ladder = Ladder::new(&cal.fused, cal.fused.white_var, r_ref, cal.dt(), alpha, rest_hz)?;
        Ok(Self { width: stage1.width(), stage1, ladder, noise: None })
    }

    /// The ladder (its rungs, how far it is open).
    pub fn ladder(&self) -> &Ladder {
        &self.ladder
    }

    /// The first stage's posterior state [b_1 .. b_N, w] and covariance (row-major).
    pub fn first_stage_state(&self) -> (Vec<f64>, Vec<f64>) {
        self.stage1.engine.state()
    }
}

impl Denoiser for AdaptiveKalman {
    fn width(&self) -> usize {
        self.width
    }

    fn step(&mut self, z: &[f64]) -> Result<f64, FilterError> {
        check_sample(z, self.width)?;
        let fused = self.stage1.step(z)?;
        let present = z.iter().any(|v| !v.is_nan());
        let r = self.stage1.engine.rate_variance() * self.noise.as_mut().map_or(1.0, |n| n.step(z));
        Ok(self.ladder.step(if present { fused } else { f64::NAN }, r))
    }

    fn reset(&mut self) {
        self.stage1.reset();
        self.ladder.reset();
        if let Some(n) = self.noise.as_mut() {
            n.reset();
        }
    }

    fn notices(&self) -> Vec<super::Notice> {
        self.ladder.fell_back().map_or_else(Vec::new, |(sample, ratio)| {
            vec![super::Notice {
                sample,
                text: format!(
                    "the output's high-frequency noise reached {ratio:.0} times what the model predicts for \
                     a sensor low-pass of {:.3} Hz: the samples do not have that low-pass. From here on the \
                     filter models none (the fused rate, smoothed only at rest); recalibrate, or give the \
                     sensor's bandwidth (--sensor-bandwidth) if it is known",
                    self.ladder.sensor_hz().unwrap_or(f64::NAN)
                ),
            }]
        })
    }
}

/// What the array Sage-Husa's R scale is for the calibrated noise: the scale is the variance
/// of the gyros' differences (P z, P = I - 1 1'/N) changed over one step, over what R alone
/// gives them, 2 tr(P R P); the samples carry a little more and a little less than R: the
/// sensor's low-pass takes some white noise out of the change, each gyro's flicker and
/// quantization (independent across gyros) add theirs. So tr(P S P) / (2 tr(P R P)) with
/// S = w R + diag(v_i), w the share of white noise's change the sensor passes, v_i the
/// variance of gyro i's other noise's change (spectra through |1 - e^(-2 pi i f dt)|^2).
fn differential_unit(cal: &Calibration, alpha: Option<f64>) -> Result<f64, ConfigError> {
    let (n, dt) = (cal.gyros, cal.dt());
    // One grid for every integral; the step's power response at each of its frequencies.
    let grid = SpectralGrid::new(alpha, dt);
    let step: Vec<f64> = grid.f.iter().map(|&f| 4.0 * (std::f64::consts::PI * f * dt).sin().powi(2)).collect();
    let spectral = |noise: &ChannelNoise| grid.integral(&grid.psd(noise, dt), |j| step[j]);
    let white = spectral(&ChannelNoise::new(dt.sqrt(), 0.0, 0.0, 0.0, 1.0));
    let mut s = vec![0.0; n * n];
    for i in 0..n {
        let g = cal.gyro(i)?.fused;
        let rest = spectral(&ChannelNoise::new(0.0, g.bias_instability, 0.0, g.quantization, 0.0));
        for j in 0..n {
            s[i * n + j] = white * cal.r[i * n + j] + if i == j { rest } else { 0.0 };
        }
    }
    let diff = |m: &[f64]| (0..n).map(|i| m[i * n + i]).sum::<f64>() - m.iter().sum::<f64>() / n as f64;
    let (num, den) = (diff(&s), 2.0 * diff(&cal.r));
    Ok(if num > 0.0 && den > 0.0 { num / den } else { 1.0 })
}

/// The grid of the spectral integrals (1201 frequencies, log-spaced from 1e-4 Hz to Nyquist)
/// and the sensor's power response at each. [`SpectralGrid::integral`] of g times a noise's
/// one-sided spectrum as the samples carry it (through the sensor when `alpha`): with
/// g = |G_a - G_b|^2 the variance at rest of the difference between two filters' estimates,
/// with g = 1 the samples' own variance.
struct SpectralGrid {
    f: Vec<f64>,
    sensor: Vec<f64>,
    step: f64,
}

impl SpectralGrid {
    fn new(alpha: Option<f64>, dt: f64) -> Self {
        let (lo, hi) = (1e-4f64, 0.5 / dt);
        let n = 1200;
        let step = (hi / lo).ln() / n as f64;
        let f: Vec<f64> = (0..=n).map(|i| lo * (step * i as f64).exp()).collect();
        let sensor = f
            .iter()
            .map(|&f| match alpha {
                Some(al) => {
                    let zinv = Complex::from_polar(1.0, -2.0 * std::f64::consts::PI * f * dt);
                    (Complex::new(al, 0.0) / (Complex::new(1.0, 0.0) - zinv * (1.0 - al))).norm_sqr()
                }
                None => 1.0,
            })
            .collect();
        Self { f, sensor, step }
    }

    /// `noise`'s one-sided spectrum at each frequency.
    fn psd(&self, noise: &ChannelNoise, dt: f64) -> Vec<f64> {
        self.f.iter().map(|&f| noise.psd(f, dt)).collect()
    }

    /// The trapezoid sum of `g(j)` (at the j-th frequency) times the spectrum `psd` through
    /// the sensor, d f = f d(ln f).
    fn integral(&self, psd: &[f64], g: impl Fn(usize) -> f64) -> f64 {
        let n = self.f.len() - 1;
        let mut sum = 0.0;
        for (j, ((&f, &p), &sensor)) in self.f.iter().zip(psd).zip(&self.sensor).enumerate() {
            let w = if j == 0 || j == n { 0.5 } else { 1.0 };
            sum += w * g(j) * p * sensor * f * self.step;
        }
        sum
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::filter::motion::sensor_alpha;

    fn ladder() -> (Ladder, f64) {
        let dt = 1.0 / 150.0;
        let r = 0.0038;
        // The paper preset's array: ARW 0.40 deg/sqrt(h), B 71.11 deg/h, K 114 deg/h/sqrt(h).
        let noise = ChannelNoise::new(0.40 / 60.0, 71.11 / 3600.0, 114.0 / 216_000.0, 0.0, r);
        (Ladder::new(&noise, r, r, dt, Some(sensor_alpha(40.0, dt)), 0.5).expect("valid"), r)
    }

    /// The calibration's white-noise margin is the statistic at which the tests open.
    #[test]
    fn the_calibration_margin_is_the_opening_threshold() {
        assert_eq!(super::super::calibration::WHITE_MARGIN, OPEN.0);
    }

    #[test]
    fn rungs_run_from_rest_to_the_sensor_inverse() {
        let (l, _) = ladder();
        let b: Vec<Option<f64>> = l.rungs().iter().map(|r| r.bandwidth_hz).collect();
        let want = [Some(0.5), Some(3.0), Some(9.486_832_980_505_138), Some(30.0), None];
        assert_eq!(b.len(), want.len());
        for (got, want) in b.iter().zip(want) {
            assert_eq!(got.is_some(), want.is_some());
            assert!((got.unwrap_or(0.0) - want.unwrap_or(0.0)).abs() < 1e-9, "{b:?}");
        }
        // At 1 kHz two more, up to 300 Hz.
        let r = rung_bandwidths(0.5, 1e-3);
        assert_eq!(r.len(), 5);
        assert!((r[4] - 300.0).abs() < 1e-9, "{r:?}");
        // At 62.5 Hz the 40 Hz rung is above 0.45 fs.
        let noise = ChannelNoise::new(0.01, 0.0, 0.0, 0.0, 0.01);
        let l = Ladder::new(&noise, 0.01, 0.01, 1.0 / 62.5, None, 0.5).expect("valid");
        assert_eq!(l.rungs().len(), 4);
        assert!(Ladder::new(&noise, 0.01, 0.01, 1.0 / 62.5, None, 40.0).is_err());
    }

    /// A constant rate is followed by every rung, so the output is the rest filter's; a step
    /// in the rate opens the ladder at once and the output follows it within a few samples.
    #[test]
    fn rest_and_a_step() {
        let (mut l, r) = ladder();
        let mut s = crate::rng::Stream::new(2, 0, 0);
        let alpha = sensor_alpha(40.0, 1.0 / 150.0);
        let mut lp = 5.0;
        let mut y = 0.0;
        for k in 0..3000 {
            let w = if k < 1500 { 5.0 } else { 65.0 };
            lp += alpha * (w - lp);
            y = l.step(lp + r.sqrt() * s.normal(), r);
            if (1500..1499 + 4).contains(&k) {
                assert!(l.openness().iter().all(|&b| b == 1.0), "{k}: {:?}", l.openness());
            }
            if k == 1510 {
                assert!((y - 65.0).abs() < 0.5, "{y}");
            }
        }
        assert!((y - 65.0).abs() < 0.05, "{y}");
        assert!(l.openness().iter().all(|&b| b == 0.0), "{:?}", l.openness());
    }
}
