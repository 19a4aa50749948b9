//! An array's noise model, calibrated from a recording at rest (or, for an array in motion,
//! from the differences between its gyros: the `differences` module): what every filter here
//! is tuned from, and what `gyroarray calibrate` writes (`gyroarray.model/1`).
//!
//! - R and the bias random walk Q_b from the array's Allan covariance (Vaccaro & Zaki 2017):
//!   the white-noise covariance N_ij (R = N / dt) and the rate-random-walk covariance K_ij
//!   (Q_b = K dt), each projected to be positive (semi-)definite; each gyro's own IEEE 952 fit
//!   and the correlations come with them.
//! - The fused signal's noise: the optimal weights w = R^-1 1 / (1' R^-1 1) and the fused
//!   channel's terms N_f^2 = w' N w, B_f^2 = w' B w, K_f^2 = w' K w, Q_f^2 = sum w_i^2 Q_i^2.
//!   The adaptive filter's rest statistics are computed from them (the spectrum of the fused
//!   noise: white, flicker and random walk), so a model carries everything a filter needs.
//! - The sensor's bandwidth, as a first-order low-pass equivalent: from the noise spectrum
//!   (see [`crate::spectrum::lowpass`]: taken only where the spectrum shows a clear roll-off,
//!   and checked against the Allan curve, [`allan_contradicts`]), or given.

mod differences;

pub use differences::{LEAK_RATIO, Report};

use super::MAX_GYROS;
use super::linalg::psd_projection;
use crate::ConfigError;
use crate::allan::{AllanPlan, Deviation, NoiseFit, TauMax, Taus};
use crate::fusion::Weights;
use crate::spectrum::{LowPassFit, NotSeen, estimate_lowpass};

/// One channel's noise terms (a gyro's, or the fused signal's), in the canonical units
/// (deg/sqrt(s), deg/s, deg/s/sqrt(s), deg), and its per-sample white-noise variance.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct ChannelNoise {
    /// Angle random walk N, deg/sqrt(s).
    pub arw: f64,
    /// Bias instability B, deg/s.
    pub bias_instability: f64,
    /// Rate random walk K, deg/s/sqrt(s).
    pub rrw: f64,
    /// Quantization Q, deg.
    pub quantization: f64,
    /// Variance of the fused white noise per sample, 1 / (1' R^-1 1), (deg/s)^2.
    pub white_var: f64,
}

impl ChannelNoise {
    /// Terms given directly (deg/sqrt(s), deg/s, deg/s/sqrt(s), deg; per-sample variance).
    pub fn new(arw: f64, bias_instability: f64, rrw: f64, quantization: f64, white_var: f64) -> Self {
        Self { arw, bias_instability, rrw, quantization, white_var }
    }

    /// The terms of an Allan fit (an upper bound counts as 0), the white variance per sample
    /// N^2 / dt.
    pub fn of_fit(f: &NoiseFit, dt: f64) -> Self {
        let t = |t: &crate::allan::Term| if t.upper_bound_only { 0.0 } else { t.value };
        let n = t(&f.arw);
        Self::new(n, t(&f.bias_instability), t(&f.rrw), t(&f.quantization), n * n / dt)
    }

    /// The one-sided power spectral density of the fused noise at `f_hz` before the sensor
    /// low-pass, (deg/s)^2/Hz, at sample interval `dt`: white 2 N^2, flicker B^2 / (pi f),
    /// random walk (K / 2 pi)^2 2 / f^2, quantization 2 (2 pi f)^2 Q^2 dt (IEEE 952).
    pub fn psd(&self, f_hz: f64, dt: f64) -> f64 {
        let tau = 2.0 * std::f64::consts::PI;
        2.0 * self.arw * self.arw
            + self.bias_instability * self.bias_instability / (std::f64::consts::PI * f_hz)
            + 2.0 * (self.rrw / tau).powi(2) / (f_hz * f_hz)
            + 2.0 * (tau * f_hz).powi(2) * self.quantization * self.quantization * dt
    }
}

/// How far an Allan fit's white noise may lie under the spectrum's before the spectrum's is
/// taken ([`allan_white_too_low`]): the statistic at which the adaptive filter's agreement
/// tests start to open, the ladder's `OPEN.0` (a ladder test holds the two equal).
pub(crate) const WHITE_MARGIN: f64 = 1.5;

/// Whether an Allan fit's white variance per sample `allan` (the upper end of its interval
/// `allan_hi`) is too low for the spectrum's `spectrum`, the white noise of the spectrum's joint
/// fit with the sensor's low-pass: the spectrum lies above the Allan fit's interval, and by more
/// than the adaptive filter's agreement tests allow. Their statistic has mean R_true / R_model
/// at rest and opens from [`WHITE_MARGIN`] (the ladder's first opening threshold), so an R low by more than
/// that opens the filter at rest on its own (the paper preset's noise behind a sensor at 0.1
/// fs: 1.07-1.64x the raw mean's noise at rest), while one too high only delays its opening in
/// motion. Where flicker dominates up to the corner both estimates err, either way (the Allan
/// fit 0.15-2.5x the injected white noise on single gyros, the spectrum 0.4-1.3x); the larger
/// is the safe one. Within the margin, the Allan fit (what `calibrate` prints) stands: on the
/// paper board (40 Hz at 150 Hz) its white noise is 0.8-0.95x the spectrum's.
fn allan_white_too_low(allan: f64, allan_hi: f64, spectrum: f64) -> bool {
    spectrum > allan_hi && spectrum > WHITE_MARGIN * allan
}

/// A curve that is not a gyro's at rest: the column (0-based) and what shows it, in words.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Moves {
    column: usize,
    why: String,
}

impl Moves {
    fn into_error(self) -> ConfigError {
        ConfigError::invalid(
            format!("column {}", self.column + 1),
            format!("{}; a calibration of one gyro needs a recording at rest", self.why),
        )
    }
}

/// Whether each curve is a gyro's at rest ([`crate::metrics::curve_too_loud`],
/// [`crate::metrics::curve_rises`]): calibrating on motion would take the motion for noise.
///
/// A low-pass at `sensor_hz` makes a resting gyro's deviation rise up to about twice its time
/// constant T = 1 / (2 pi fc) (the Allan variance of low-passed white noise is N^2 tau / (3 T^2)
/// for tau << T, peaks near 2 T, and falls as N^2 / tau beyond): the rise is looked for past
/// 3 T, and at least [`crate::metrics::AT_REST_SHORT_M`] samples.
fn check_at_rest(curves: &[crate::allan::Curve], rate_hz: f64, sensor_hz: Option<f64>) -> Result<(), Moves> {
    let short = sensor_hz.map_or(crate::metrics::AT_REST_SHORT_M, |fc| {
        ((3.0 * rate_hz / (2.0 * std::f64::consts::PI * fc)).ceil() as usize).max(crate::metrics::AT_REST_SHORT_M)
    });
    for (i, c) in curves.iter().enumerate() {
        if let Some(p) = crate::metrics::curve_too_loud(c) {
            return Err(Moves {
                column: i,
                why: format!(
                    "the recording moves: its Allan deviation at tau = {:.4} s is {:.1} deg/s, beyond any gyro's \
                     noise ({} deg/s)",
                    p.tau_s,
                    p.dev,
                    crate::metrics::PLAUSIBLE_NOISE_DPS
                ),
            });
        }
        if let Some(r) = crate::metrics::curve_rises_after(c, short) {
            return Err(Moves {
                column: i,
                why: format!(
                    "the recording moves: its Allan deviation rises from {:.4} deg/s at tau = {:.4} s to {:.4} deg/s \
                     at tau = {:.3} s, where a gyro at rest averages its noise down",
                    r.from.dev, r.from.tau_s, r.to.dev, r.to.tau_s
                ),
            });
        }
    }
    Ok(())
}

/// The covariance fit when some gyro's Allan curve resolves nothing (every fit failed or
/// some did): each gyro's own fit where it has one; for the others, whose readings sit on a
/// lattice coarser than their noise (a wide range read with few bits, or a logger that
/// rounds), white noise of the lattice's quantization, step^2 / 12 per sample: what the
/// readings carry once the rate moves (at rest they flip between neighbouring values, or
/// hold one). No correlations are fitted. A gyro that reads one value throughout is refused:
/// nothing in it says how noisy it is.
#[allow(clippy::type_complexity)]
fn under_resolution(
    cov: &crate::allan::AllanCovariance,
    channels: &[&[f64]],
    dt: f64,
    why: &crate::allan::FitError,
) -> Result<(crate::allan::NoiseCovariance, Vec<(usize, f64)>), ConfigError> {
    let n = channels.len();
    let sq = |t: &crate::allan::Term| if t.upper_bound_only { 0.0 } else { t.value * t.value };
    let (mut arw, mut bi, mut rrw) = (vec![0.0; n * n], vec![0.0; n * n], vec![0.0; n * n]);
    let mut fits = Vec::with_capacity(n);
    let mut coarse = Vec::new();
    for (i, (curve, c)) in cov.curves.iter().zip(channels).enumerate() {
        let d = i * n + i;
        if let Ok(f) = NoiseFit::weighted(curve) {
            (arw[d], bi[d], rrw[d]) = (sq(&f.arw), sq(&f.bias_instability), sq(&f.rrw));
            fits.push(f);
            continue;
        }
        let (lo, hi) = c.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(*v), b.max(*v)));
        if lo == hi {
            return Err(ConfigError::invalid(
                format!("column {}", i + 1),
                format!(
                    "reads {lo} in every sample: whatever noise the gyro has lies under the recording's \
                     resolution, so nothing says how noisy it is (the Allan fit: {why}); record it with more \
                     digits or bits (a finer range)"
                ),
            ));
        }
        let step = crate::spectrum::lowpass::lattice_step(c).unwrap_or_else(|| smallest_gap(c));
        let white = step * step / 12.0;
        arw[d] = white * dt;
        let bound =
            crate::allan::Term { value: arw[d].sqrt(), ci_low: 0.0, ci_high: arw[d].sqrt(), upper_bound_only: true };
        let none = crate::allan::Term { value: 0.0, ci_low: 0.0, ci_high: 0.0, upper_bound_only: true };
        fits.push(NoiseFit {
            quantization: none,
            arw: bound,
            bias_instability: none,
            rrw: none,
            rate_ramp: none,
            ci_level: curve.ci_level,
            points: 0,
            from_m: 1,
            reduced_chi2: f64::NAN,
        });
        coarse.push((i, step));
    }
    let identity: Vec<f64> = (0..n * n).map(|k| if k / n == k % n { 1.0 } else { 0.0 }).collect();
    let cov = crate::allan::NoiseCovariance {
        channels: n,
        arw,
        bias_instability: bi,
        rrw,
        arw_correlation: identity.clone(),
        rrw_correlation: identity,
        fits,
    };
    Ok((cov, coarse))
}

/// The Ledoit-Wolf shrinkage intensity (Ledoit & Wolf 2004, "A well-conditioned estimator
/// for large-dimensional covariance matrices") of the correlation matrix of the channels'
/// step-to-step changes toward the identity: the share of the sample correlations that is
/// sampling error, in [0, 1]. 0 for one channel. Read on at most 2e7 / N^2 rows (evenly
/// spaced).
fn ledoit_wolf_intensity(channels: &[&[f64]]) -> f64 {
    let n = channels.len();
    let len = channels.first().map_or(0, |c| c.len());
    if n < 2 || len < 3 {
        return 0.0;
    }
    let stride = (((len - 1) * n * n) as f64 / 2e7).ceil().max(1.0) as usize;
    let rows: Vec<usize> = (1..len).step_by(stride).collect();
    let m = rows.len() as f64;
    // Standardised changes.
    let mut x = vec![0.0; rows.len() * n];
    for (c, ch) in channels.iter().enumerate() {
        let d: Vec<f64> = rows.iter().map(|&k| ch[k] - ch[k - 1]).collect();
        let mean = d.iter().sum::<f64>() / m;
        let sd = (d.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / m).sqrt();
        for (r, v) in d.iter().enumerate() {
            x[r * n + c] = if sd > 0.0 { (v - mean) / sd } else { 0.0 };
        }
    }
    let mut s = vec![0.0; n * n];
    for row in x.chunks_exact(n) {
        for i in 0..n {
            for j in 0..n {
                s[i * n + j] += row[i] * row[j];
            }
        }
    }
    s.iter_mut().for_each(|v| *v /= m);
    // d^2 = ||S - I||^2 off the diagonal (the target is I); b^2 = the mean of ||x x' - S||^2 / m.
    let d2: f64 = (0..n * n).filter(|k| k / n != k % n).map(|k| s[k] * s[k]).sum();
    let mut b2 = 0.0;
    for row in x.chunks_exact(n) {
        for i in 0..n {
            for j in 0..n {
                if i != j {
                    let e = row[i] * row[j] - s[i * n + j];
                    b2 += e * e;
                }
            }
        }
    }
    b2 /= m * m;
    if d2 > 0.0 { (b2.min(d2) / d2).clamp(0.0, 1.0) } else { 1.0 }
}

/// The smallest gap between distinct values of `x` (0 when it has one value).
fn smallest_gap(x: &[f64]) -> f64 {
    let mut v: Vec<f64> = x.iter().copied().filter(|v| v.is_finite()).collect();
    v.sort_by(f64::total_cmp);
    v.dedup();
    v.windows(2).map(|w| w[1] - w[0]).fold(f64::INFINITY, f64::min).min(f64::MAX)
}

/// An array's noise model from a recording at rest, or in motion (see the module docs).
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Calibration {
    /// Sample rate, Hz.
    pub rate_hz: f64,
    /// Gyros.
    pub gyros: usize,
    /// Samples the calibration used.
    pub samples: usize,
    /// White-noise covariance per sample R, row-major N x N, (deg/s)^2.
    pub r: Vec<f64>,
    /// Bias random-walk covariance per step Q_b, row-major N x N, (deg/s)^2.
    pub q_bias: Vec<f64>,
    /// Correlation of the white noises, row-major.
    pub arw_correlation: Vec<f64>,
    /// Correlation of the rate-random-walk drivers, row-major.
    pub rrw_correlation: Vec<f64>,
    /// Each gyro's IEEE 952 fit (None where it was given, not fitted).
    pub fits: Vec<Option<NoiseFit>>,
    /// The optimal fusion weights.
    pub weights: Vec<f64>,
    /// The fused signal's noise.
    pub fused: ChannelNoise,
    /// The sensor's first-order equivalent bandwidth, Hz (None: none seen below Nyquist).
    pub sensor_bandwidth_hz: Option<f64>,
    /// Whether `sensor_bandwidth_hz` was given rather than estimated.
    pub sensor_bandwidth_given: bool,
    /// The estimate's one-sigma interval, Hz (None where given, or none was seen).
    pub sensor_interval_hz: Option<(f64, f64)>,
    /// Why no low-pass was taken from the record (None where one was, or it was given).
    pub sensor_not_seen: Option<NotSeen>,
    /// The noise spectrum and its fitted model (None where the bandwidth was given or the
    /// calibration was made from its parts).
    pub spectrum: Option<Box<LowPassFit>>,
    /// Gyros (0-based) whose noise lies under the recording's resolution, with the step their
    /// values lie on, deg/s: their Allan curve resolves nothing, and their R is the
    /// quantization noise a moving rate gets from that step, step^2 / 12.
    pub under_resolution: Vec<(usize, f64)>,
    /// Where the noise model came from: a recording at rest, or the differences between the
    /// gyros of one in motion.
    pub method: Method,
    /// Each gyro's scale factor relative to the array's mean (the reading over the mean's,
    /// for the same rate): estimated from a recording in motion, 1 otherwise. A filter tuned
    /// from this calibration is meant for readings divided by it.
    pub scale: Vec<f64>,
    /// What the differences showed (None at rest, or given).
    pub differences: Option<Box<differences::Report>>,
}

/// Where a calibration's noise model came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Method {
    /// A recording at rest, or given: each gyro's own noise.
    Rest,
    /// A recording of an array in motion: the differences between the gyros, in which the
    /// motion cancels (see [`Calibration::from_differences`]).
    Differences,
}

impl Method {
    /// `rest` or `differences`, as a model file has it.
    pub fn name(self) -> &'static str {
        match self {
            Method::Rest => "rest",
            Method::Differences => "differences",
        }
    }
}

/// The checks every recording passes: 1..=MAX_GYROS gyros of one length, every sample a
/// finite number, a given bandwidth finite and positive.
fn check_input(channels: &[&[f64]], sensor_bandwidth_hz: Option<f64>) -> Result<(), ConfigError> {
    let n = channels.len();
    if n == 0 || n > MAX_GYROS {
        return Err(ConfigError::invalid("columns", format!("needs 1..={MAX_GYROS} gyros, got {n}")));
    }
    let len = channels[0].len();
    if channels.iter().any(|c| c.len() != len) {
        return Err(ConfigError::invalid("columns", "the channels differ in length"));
    }
    if let Some((i, _)) = channels.iter().enumerate().find(|(_, c)| c.iter().any(|v| !v.is_finite())) {
        return Err(ConfigError::invalid(format!("column {}", i + 1), "a sample that is not a finite number"));
    }
    if let Some(f) = sensor_bandwidth_hz
        && !(f.is_finite() && f > 0.0)
    {
        return Err(ConfigError::invalid("sensor_bandwidth", format!("must be finite and > 0 Hz, got {f}")));
    }
    Ok(())
}

impl Calibration {
    /// Calibrates from a recording, one slice per gyro (all of one length, a few hundred
    /// samples at least), at `rate_hz`; `sensor_bandwidth_hz` given, or estimated from the
    /// record when None. A recording at rest gives the model from the gyros' own noise; a
    /// recording of an array (2 gyros or more) that moves gives it from the differences
    /// between the gyros ([`Calibration::from_differences`], `method` says which). One gyro
    /// in motion is refused: nothing in it tells the motion from the noise.
    pub fn from_data(channels: &[&[f64]], rate_hz: f64, sensor_bandwidth_hz: Option<f64>) -> Result<Self, ConfigError> {
        check_input(channels, sensor_bandwidth_hz)?;
        match Self::at_rest(channels, rate_hz, sensor_bandwidth_hz)? {
            Ok(cal) => Ok(cal),
            Err(moves) if channels.len() >= 2 => differences::calibrate(channels, rate_hz, sensor_bandwidth_hz, moves),
            Err(moves) => Err(moves.into_error()),
        }
    }

    /// The noise model of an array's recording (2 gyros or more) from the differences between
    /// its gyros, whether or not it moves: each gyro's scale factor relative to the array
    /// (`scale`), then each gyro's noise unmixed from the differences' Allan curves and
    /// spectrum, then the fit of a recording at rest. Noise common to every gyro is not in it.
    /// The steps and their derivations: docs/filters.md, "Calibrating from motion".
    pub fn from_differences(
        channels: &[&[f64]],
        rate_hz: f64,
        sensor_bandwidth_hz: Option<f64>,
    ) -> Result<Self, ConfigError> {
        check_input(channels, sensor_bandwidth_hz)?;
        if channels.len() < 2 {
            return Err(ConfigError::invalid(
                "columns",
                "differences between gyros need 2 gyros or more, got 1: one gyro is calibrated at rest",
            ));
        }
        differences::calibrate(channels, rate_hz, sensor_bandwidth_hz, Moves { column: 0, why: String::new() })
    }

    /// The calibration of a recording at rest, or what shows that it moves (the outer error:
    /// the record does not calibrate either way).
    fn at_rest(
        channels: &[&[f64]],
        rate_hz: f64,
        sensor_bandwidth_hz: Option<f64>,
    ) -> Result<Result<Self, Moves>, ConfigError> {
        let len = channels[0].len();
        // The spectrum first: a low-pass shapes the shortest taus, and the test for motion
        // has to know how far.
        let spectral = sensor_bandwidth_hz.is_none().then(|| estimate_lowpass(channels, rate_hz));
        let roll_off = match (sensor_bandwidth_hz, &spectral) {
            (Some(f), _) => Some(f),
            (None, Some(s)) if s.lr >= crate::spectrum::lowpass::LR_MIN => s.best_hz,
            _ => None,
        };
        let plan = AllanPlan::new(len, rate_hz, &Taus::Octave, Deviation::Oadev, TauMax::Usable)?;
        let cov = plan
            .covariance(channels)
            .map_err(|(c, e)| ConfigError::invalid(format!("column {}", c + 1), e.to_string()))?;
        if let Err(moves) = check_at_rest(&cov.curves, rate_hz, roll_off) {
            return Ok(Err(moves));
        }
        if channels.len() >= 2
            && let Some(moves) = differences::array_moves(channels, &plan, &cov)?
        {
            return Ok(Err(moves));
        }
        let mut cal = Self::from_noise(channels, rate_hz, sensor_bandwidth_hz, spectral, &cov)?;
        // The fused signal's own terms, from its own Allan curve (the optimal weights and their
        // white variance 1 / (1' R^-1 1) are from_noise's).
        let dt = 1.0 / rate_hz;
        let fused_signal: Vec<f64> =
            (0..len).map(|k| cal.weights.iter().zip(channels).map(|(wi, c)| wi * c[k]).sum()).collect();
        let fused_fit = plan
            .compute(&fused_signal)
            .ok()
            .and_then(|c| NoiseFit::auto(&c).ok())
            .ok_or_else(|| ConfigError::invalid("data", "the fused signal's Allan fit failed"))?;
        let mut fused = ChannelNoise::of_fit(&fused_fit, dt);
        // Where the fused curve resolves no white noise of its own, it has R's: 1 / (1' R^-1 1);
        // and where the sensor's corner is from the spectrum and the fused curve's white noise
        // is too low for R's ([`allan_white_too_low`]), as from_noise takes each gyro's.
        let corner_from_spectrum = cal.sensor_bandwidth_hz.is_some() && !cal.sensor_bandwidth_given;
        let hi = fused_fit.arw.ci_high.powi(2) / dt;
        let contradicted = corner_from_spectrum && allan_white_too_low(fused.white_var, hi, cal.fused.white_var);
        if contradicted || fused.white_var.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            fused.white_var = cal.fused.white_var;
            fused.arw = (fused.white_var * dt).sqrt();
        }
        cal.fused = fused;
        Ok(Ok(cal))
    }

    /// The model from the noise's Allan covariance `cov` (each gyro's curve, and the
    /// matrices) and its spectrum `spectral` (None where the sensor's bandwidth is given);
    /// `channels` the readings (their lattice, their correlations of change). The fused
    /// channel's terms are those of the optimal weights on the gyros' terms ([`Self::fuse`]);
    /// a recording at rest replaces them with the fused signal's own.
    fn from_noise(
        channels: &[&[f64]],
        rate_hz: f64,
        sensor_given: Option<f64>,
        spectral: Option<LowPassFit>,
        cov: &crate::allan::AllanCovariance,
    ) -> Result<Self, ConfigError> {
        let dt = 1.0 / rate_hz;
        let (fit, under_resolution) = match cov.fit() {
            Ok(f) => (f, Vec::new()),
            Err(e) => under_resolution(cov, channels, dt, &e)?,
        };
        let n = channels.len();
        // Each gyro's own terms, from the taus its noise model describes (NoiseFit::auto skips
        // those the sensor's low-pass shapes).
        let fits: Vec<NoiseFit> =
            cov.curves.iter().zip(&fit.fits).map(|(c, f)| NoiseFit::auto(c).unwrap_or(f.clone())).collect();
        let per_gyro: Vec<ChannelNoise> = fits.iter().map(|f| ChannelNoise::of_fit(f, dt)).collect();
        let (sensor, interval, not_seen) = match (sensor_given, &spectral) {
            (Some(f), _) => (Some(f), None, None),
            (None, Some(s)) => match s.result {
                Ok(est) => match allan_contradicts(&fits, est.hz, rate_hz) {
                    Some(tau_s) => (None, None, Some(NotSeen::AllanWhite { hz: est.hz, tau_s })),
                    None => (Some(est.hz), Some((est.lo_hz, est.hi_hz)), None),
                },
                Err(why) => (None, None, Some(why)),
            },
            (None, None) => (None, None, None),
        };
        // R: each gyro's white variance per sample, from its own Allan fit (the covariance fit
        // spans every tau, and at the shortest the sensor's low-pass lowers the Allan variance:
        // a 40 Hz sensor at 150 Hz gives R half the white noise's). Where the spectrum shows the
        // sensor's low-pass and the corner is taken from it, the spectrum's joint fit of white
        // noise through that low-pass, flicker, drift and a floor gives it too, (A + C) / 2 =
        // N^2 (white noise before or after the sensor both count at long taus); where the
        // Allan fit is too low for it ([`allan_white_too_low`]), the spectrum's is taken: the
        // Allan curve sees the white noise only between the taus the low-pass shapes and those
        // flicker dominates, and where flicker dominates up to the corner (the paper preset's
        // noise behind a sensor at 0.1 fs, 100-200 Hz) its fit gave 0.2-0.6x the injected
        // white noise, the spectrum 0.85-1.4x. Where the Allan
        // fit resolves no white noise (a record whose short taus are all shaped by the sensor,
        // quantization or rounding), the spectrum's levels all the same. The correlations are
        // the covariance fit's (0 where it resolves none).
        let spectral_white =
            |i: usize| spectral.as_ref().and_then(|s| s.levels.get(i)).map_or(0.0, |lv| 0.5 * (lv[0] + lv[1]) / dt);
        let corner_from_spectrum = sensor.is_some() && sensor_given.is_none();
        let white: Vec<f64> = (0..n)
            .map(|i| {
                let spec = spectral_white(i);
                let own = per_gyro[i].white_var;
                if own > 0.0 && !fits[i].arw.upper_bound_only {
                    let hi = fits[i].arw.ci_high.powi(2) / dt;
                    return Ok(if corner_from_spectrum && allan_white_too_low(own, hi, spec) { spec } else { own });
                }
                if fit.arw[i * n + i] > 0.0 {
                    return Ok(fit.arw[i * n + i] / dt);
                }
                if spec > 0.0 {
                    return Ok(spec);
                }
                Err(ConfigError::invalid(
                    format!("column {}", i + 1),
                    "shows no white noise at all (every sample the same, or only steps far apart); a gyro at \
                     rest needs its noise recorded, with enough digits",
                ))
            })
            .collect::<Result<_, _>>()?;
        // A record on a lattice coarser than its noise shows the Allan fit only the rare flips
        // between values at rest (0.04 deg/sqrt(h) fitted for 0.3 injected, at a 0.5 deg/s
        // step), while a moving rate gets the full quantization noise, step^2 / 12: R is at
        // least that.
        let mut under_resolution = under_resolution;
        let white: Vec<f64> = white
            .into_iter()
            .enumerate()
            .map(|(i, w)| match crate::spectrum::lowpass::lattice_step(channels[i]) {
                Some(step) if step * step / 12.0 > w => {
                    if !under_resolution.iter().any(|(g, _)| *g == i) {
                        under_resolution.push((i, step));
                    }
                    step * step / 12.0
                }
                _ => w,
            })
            .collect();
        under_resolution.sort_by_key(|(g, _)| *g);
        // The correlations shrunk toward none by the Ledoit-Wolf intensity of the record's
        // step-to-step changes (white noise's view): a large array on a short record otherwise
        // gets correlations whose sampling error the optimal weights exploit (64 gyros on 1500
        // samples: the fused variance came out 1/1300 of one gyro's where 1/64 is the most an
        // average can give, and the output 8x the plain mean's noise).
        let keep = 1.0 - ledoit_wolf_intensity(channels);
        let arw_correlation: Vec<f64> =
            fit.arw_correlation.iter().enumerate().map(|(k, v)| if k / n == k % n { *v } else { keep * v }).collect();
        let mut r = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                let rho = if i == j { 1.0 } else { keep * fit.arw_correlation[i * n + j] };
                r[i * n + j] = rho * (white[i] * white[j]).sqrt();
            }
        }
        let r = psd_projection(&r, n, 1e-6);
        let q_bias: Vec<f64> = psd_projection(&fit.rrw, n, 0.0).iter().map(|v| v * dt).collect();
        let arw_terms: Vec<f64> = r.iter().map(|v| v * dt).collect();
        let q_terms: Vec<f64> = per_gyro.iter().map(|g| g.quantization).collect();
        let mut bi_terms = vec![0.0; n * n];
        for (i, g) in per_gyro.iter().enumerate() {
            bi_terms[i * n + i] = g.bias_instability * g.bias_instability;
        }
        let rrw_terms: Vec<f64> = q_bias.iter().map(|v| v / dt).collect();
        let mut cal = Self {
            rate_hz,
            gyros: n,
            samples: channels[0].len(),
            r,
            q_bias,
            arw_correlation,
            rrw_correlation: fit.rrw_correlation,
            fits: fits.into_iter().map(Some).collect(),
            weights: Vec::new(),
            fused: ChannelNoise::new(0.0, 0.0, 0.0, 0.0, 0.0),
            sensor_bandwidth_hz: sensor,
            sensor_bandwidth_given: sensor_given.is_some(),
            sensor_interval_hz: interval,
            sensor_not_seen: not_seen,
            spectrum: spectral.map(Box::new),
            under_resolution,
            method: Method::Rest,
            scale: vec![1.0; n],
            differences: None,
        };
        cal.fuse(&arw_terms, &bi_terms, &rrw_terms, &q_terms)?;
        Ok(cal)
    }

    /// A calibration from its parts (as a model file holds them): R and Q_b per sample
    /// (row-major N x N), the fused channel's noise, the sensor's bandwidth (and whether it was
    /// given), the samples it came from. The weights are the optimal ones for R.
    #[allow(clippy::too_many_arguments)]
    pub fn from_parts(
        rate_hz: f64,
        r: Vec<f64>,
        q_bias: Vec<f64>,
        fused: ChannelNoise,
        sensor_bandwidth_hz: Option<f64>,
        sensor_bandwidth_given: bool,
        samples: usize,
    ) -> Result<Self, ConfigError> {
        let mut cal = Self::from_matrices(rate_hz, r, q_bias, sensor_bandwidth_hz)?;
        for (name, v) in [
            ("fused.arw", fused.arw),
            ("fused.bias_instability", fused.bias_instability),
            ("fused.rrw", fused.rrw),
            ("fused.quantization", fused.quantization),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(ConfigError::invalid(name, format!("must be finite and >= 0, got {v}")));
            }
        }
        if !(fused.white_var.is_finite() && fused.white_var > 0.0) {
            return Err(ConfigError::invalid(
                "fused.white_var",
                format!("must be finite and > 0, got {}", fused.white_var),
            ));
        }
        if let Some(f) = sensor_bandwidth_hz
            && !(f.is_finite() && f > 0.0)
        {
            return Err(ConfigError::invalid("sensor.bandwidth_hz", format!("must be finite and > 0 Hz, got {f}")));
        }
        cal.fused = fused;
        cal.sensor_bandwidth_given = sensor_bandwidth_given;
        cal.samples = samples;
        Ok(cal)
    }

    /// A calibration given as matrices: R and Q_b per sample (row-major N x N), the fused
    /// channel's terms recomputed from them (no bias instability known: 0), the sensor's
    /// bandwidth when known.
    pub fn from_matrices(
        rate_hz: f64,
        r: Vec<f64>,
        q_bias: Vec<f64>,
        sensor_bandwidth_hz: Option<f64>,
    ) -> Result<Self, ConfigError> {
        if !(rate_hz.is_finite() && rate_hz > 0.0) {
            return Err(ConfigError::invalid("rate_hz", format!("must be a finite number > 0, got {rate_hz}")));
        }
        let n = (r.len() as f64).sqrt() as usize;
        if n == 0 || n > MAX_GYROS || n * n != r.len() || q_bias.len() != r.len() {
            return Err(ConfigError::invalid(
                "r",
                format!("needs N x N values for N = 1..={MAX_GYROS}, and Q_b alike"),
            ));
        }
        crate::fusion::check_covariance(&r, n, "r")?;
        crate::fusion::check_covariance(&q_bias, n, "q_bias")?;
        let dt = 1.0 / rate_hz;
        let corr = |m: &[f64]| -> Vec<f64> {
            (0..n * n)
                .map(|k| {
                    let (i, j) = (k / n, k % n);
                    let d = (m[i * n + i] * m[j * n + j]).sqrt();
                    if i == j {
                        1.0
                    } else if d > 0.0 {
                        (m[k] / d).clamp(-1.0, 1.0)
                    } else {
                        0.0
                    }
                })
                .collect()
        };
        let arw: Vec<f64> = r.iter().map(|v| v * dt).collect();
        let rrw: Vec<f64> = q_bias.iter().map(|v| v / dt).collect();
        let mut cal = Self {
            rate_hz,
            gyros: n,
            samples: 0,
            arw_correlation: corr(&r),
            rrw_correlation: corr(&q_bias),
            r,
            q_bias,
            fits: vec![None; n],
            weights: Vec::new(),
            fused: ChannelNoise::new(0.0, 0.0, 0.0, 0.0, 0.0),
            sensor_bandwidth_hz,
            sensor_bandwidth_given: sensor_bandwidth_hz.is_some(),
            sensor_interval_hz: None,
            sensor_not_seen: None,
            spectrum: None,
            under_resolution: Vec::new(),
            method: Method::Rest,
            scale: vec![1.0; n],
            differences: None,
        };
        cal.fuse(&arw, &vec![0.0; n * n], &rrw, &vec![0.0; n])?;
        Ok(cal)
    }

    /// The fused channel's weights and terms from the term matrices (deg-based, row-major).
    fn fuse(&mut self, arw: &[f64], bi: &[f64], rrw: &[f64], q: &[f64]) -> Result<(), ConfigError> {
        let n = self.gyros;
        let w = Weights::optimal(&self.r, n)?;
        let quad = |m: &[f64]| -> f64 {
            let ws = w.as_slice();
            let mut s = 0.0;
            for i in 0..n {
                for j in 0..n {
                    s += ws[i] * ws[j] * m[i * n + j];
                }
            }
            s.max(0.0)
        };
        let qf: f64 = w.as_slice().iter().zip(q).map(|(wi, qi)| wi * wi * qi * qi).sum();
        self.fused = ChannelNoise::new(
            quad(arw).sqrt(),
            quad(bi).sqrt(),
            quad(rrw).sqrt(),
            qf.sqrt(),
            w.output_variance(&self.r),
        );
        self.weights = w.as_slice().to_vec();
        Ok(())
    }

    /// The calibration of gyro `i` alone: its R and bias random walk, its own fitted terms as
    /// the "fused" channel's (from R when it has no fit), the same sensor.
    pub fn gyro(&self, i: usize) -> Result<Self, ConfigError> {
        let n = self.gyros;
        if i >= n {
            return Err(ConfigError::invalid("single", format!("gyro {} of {n}", i + 1)));
        }
        let dt = self.dt();
        let r = self.r[i * n + i];
        let fused = match self.fits.get(i).and_then(Option::as_ref) {
            Some(f) => ChannelNoise::of_fit(f, dt),
            None => ChannelNoise::new((r * dt).sqrt(), 0.0, (self.q_bias[i * n + i] / dt).sqrt(), 0.0, r),
        };
        Ok(Self {
            rate_hz: self.rate_hz,
            gyros: 1,
            samples: self.samples,
            r: vec![r],
            q_bias: vec![self.q_bias[i * n + i]],
            arw_correlation: vec![1.0],
            rrw_correlation: vec![1.0],
            fits: vec![self.fits.get(i).cloned().flatten()],
            weights: vec![1.0],
            fused,
            sensor_bandwidth_hz: self.sensor_bandwidth_hz,
            sensor_bandwidth_given: self.sensor_bandwidth_given,
            sensor_interval_hz: self.sensor_interval_hz,
            sensor_not_seen: self.sensor_not_seen,
            spectrum: None,
            under_resolution: Vec::new(),
            method: self.method,
            scale: vec![self.scale.get(i).copied().unwrap_or(1.0)],
            differences: None,
        })
    }

    /// Sample interval, s.
    pub fn dt(&self) -> f64 {
        1.0 / self.rate_hz
    }

    /// The sensor low-pass's coefficient at this rate (None without a sensor bandwidth).
    pub fn sensor_alpha(&self) -> Option<f64> {
        self.sensor_bandwidth_hz.map(|f| super::motion::sensor_alpha(f, self.dt()))
    }
}

/// The share of white noise's Allan variance a low-pass must take away at an averaging time for
/// a good white fit there to contradict it (what the continuous form takes at tau = 1 / (2 fc)).
pub const ALLAN_WHITE_DROP: f64 = 0.45;

/// The share of white noise's Allan variance at `m` samples that the sampled first-order
/// low-pass at `fc_hz` takes away: 1 - m avar(m) for the autoregression x_k = (1 - a) x_(k-1) +
/// a w_k of unit white w (stationary variance a / (2 - a)).
fn lowpass_drop(fc_hz: f64, rate_hz: f64, m: f64) -> f64 {
    let a = super::motion::sensor_alpha(fc_hz, 1.0 / rate_hz);
    1.0 - m * crate::sim::flicker::ar1_avar(m, a / (2.0 - a), 1.0 - a)
}

/// Whether the Allan fits contradict a low-pass at `fc_hz`: the shortest averaging time tau
/// (s) at which some gyro's fit describes the curve as white (a good fit, reduced chi-square
/// below [`crate::allan::AUTO_CHI2`], whose white term is at least half the model there) while
/// the low-pass would take [`ALLAN_WHITE_DROP`] (45%) or more of the white noise's Allan
/// variance away there. (In continuous time low-passed white noise has sigma^2 = N^2 / tau
/// (1 - T / (2 tau) (3 - 4 e^(-tau/T) + e^(-2 tau/T))), T = 1 / (2 pi fc), and at tau = 1 / (2 fc)
/// the low-pass takes 45% away, which no good fit of a white curve hides. Sampled, the low-passed
/// noise is a first-order autoregression, whose Allan variance at m samples is exact (the
/// simulator's `ar1_avar`): near Nyquist it takes less away than the continuous form says, 22%
/// at one sample for a corner at 0.4 fs, and a fit may call that white.) None when no fit says so.
pub fn allan_contradicts(fits: &[NoiseFit], fc_hz: f64, rate_hz: f64) -> Option<f64> {
    fits.iter()
        .filter(|f| f.reduced_chi2 < crate::allan::AUTO_CHI2 && !f.arw.upper_bound_only && f.arw.value > 0.0)
        .filter_map(|f| {
            let tau = f.from_m as f64 / rate_hz;
            let white = f.arw.value * f.arw.value / tau;
            let q = if f.quantization.upper_bound_only { 0.0 } else { 3.0 * (f.quantization.value / tau).powi(2) };
            let b = if f.bias_instability.upper_bound_only { 0.0 } else { 0.4412 * f.bias_instability.value.powi(2) };
            let k = if f.rrw.upper_bound_only { 0.0 } else { f.rrw.value.powi(2) * tau / 3.0 };
            (white >= 0.5 * (white + q + b + k) && lowpass_drop(fc_hz, rate_hz, f.from_m as f64) >= ALLAN_WHITE_DROP)
                .then_some(tau)
        })
        .min_by(f64::total_cmp)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::{ArraySim, presets};
    use std::f64::consts::PI;

    /// The sampled low-pass's Allan drop: the continuous form's 45% at tau = 1 / (2 fc) far
    /// below Nyquist, 22% at one sample for a corner at 0.4 fs.
    #[test]
    fn the_low_pass_drop_is_the_autoregression_s() {
        let cont = 1.0 - (1.0 - (3.0 - 4.0 * (-PI).exp() + (-2.0 * PI).exp()) / (2.0 * PI));
        assert!((lowpass_drop(1.0, 1000.0, 500.0) - cont).abs() < 2e-3, "{}", lowpass_drop(1.0, 1000.0, 500.0));
        assert!((cont - 0.450).abs() < 1e-3, "{cont}");
        let a = 1.0 - (-2.0 * PI * 0.4).exp();
        assert!((lowpass_drop(20.0, 50.0, 1.0) - (1.0 - a * a / (2.0 - a))).abs() < 1e-12);
        assert!((lowpass_drop(20.0, 50.0, 1.0) - 0.219).abs() < 1e-3);
    }

    /// On the paper preset (40 Hz sensor at 150 Hz) the bandwidth comes back within a few
    /// per cent, and a sensor with none is said to have none.
    #[test]
    fn the_sensor_bandwidth_is_estimated() {
        for seed in 1..4 {
            let d = ArraySim::new(&presets::paper()).expect("valid").generate(seed);
            let cols = d.columns();
            let refs: Vec<&[f64]> = cols.iter().map(Vec::as_slice).collect();
            let cal = Calibration::from_data(&refs, d.rate_hz, None).expect("calibrates");
            let f = cal.sensor_bandwidth_hz.expect("a low-pass");
            assert!((f / 40.0 - 1.0).abs() < 0.05, "seed {seed}: {f}");
        }
        let mut s = crate::rng::Stream::new(3, 0, 0);
        let white: Vec<f64> = (0..20_000).map(|_| s.normal()).collect();
        let cal = Calibration::from_data(&[&white], 100.0, None).expect("calibrates");
        assert_eq!(cal.sensor_bandwidth_hz, None);
        assert!(cal.sensor_not_seen.is_some());
    }

    /// The fused terms of a calibration are those of the weighted average.
    #[test]
    fn the_fused_channel_carries_the_array_terms() {
        let mut cfg = presets::paper();
        cfg.samples = Some(150 * 600);
        let d = ArraySim::new(&cfg).expect("valid").generate(5);
        let cols = d.columns();
        let refs: Vec<&[f64]> = cols.iter().map(Vec::as_slice).collect();
        let cal = Calibration::from_data(&refs, d.rate_hz, None).expect("calibrates");
        // The paper preset's array: ARW 0.40 deg/sqrt(h), bias instability 71.11 deg/h.
        let arw = cal.fused.arw * 60.0;
        let bi = cal.fused.bias_instability * 3600.0;
        assert!((arw / 0.40 - 1.0).abs() < 0.1, "{arw}");
        assert!((bi / 71.11 - 1.0).abs() < 0.3, "{bi}");
        assert_eq!(cal.weights.len(), 4);
        assert!((cal.weights.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        assert!(cal.sensor_bandwidth_hz.is_some_and(|f| (f / 40.0 - 1.0).abs() < 0.1), "{:?}", cal.sensor_bandwidth_hz);
    }
}
