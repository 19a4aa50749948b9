//! The gyro-array simulator: N gyros on one axis with realistic, correlated errors.
//!
//! Each gyro i outputs, at sample k (t = k / rate):
//!
//! ```text
//! x_i = (1 + s_i) w(t) + b0_i + R_i t + b_rrw,i(k) + B_i f_i(k) + n_i(k) + (a_i(k) - a_i(k-1)) / dt
//! y_i = quantize(saturate(lowpass(x_i)))
//! ```
//!
//! - w: the motion profile; s_i scale-factor error; b0_i turn-on bias; R_i rate ramp.
//! - n_i: white noise of std N_i / sqrt(dt) (angle random walk N_i).
//! - b_rrw,i: a random walk with increments of std K_i sqrt(dt) (rate random walk K_i).
//! - f_i: unit bias instability (flicker noise), approximated by a bank of first-order
//!   Gauss-Markov processes with correlation times one decade apart, each with stationary
//!   variance sigma_j^2 = c ln(10) / pi and exact discretisation. A log-uniform density of
//!   correlation times gives a 1/f spectrum, so the bank's Allan deviation is flat at
//!   0.664 B (within 2.5%) over the band [tau_min, tau_max] when the correlation times run
//!   from tau_min / 15 to tau_max / 0.3; c (about 1.003) is fixed by making the log-mean of
//!   the bank's exact Allan variance over the band equal (2 ln 2 / pi) B^2.
//! - a_i: white angle noise of std Q_i (quantization noise Q_i: Allan variance 3 Q^2 / tau^2).
//! - lowpass: optional first-order sensor bandwidth, y += (1 - e^(-2 pi fc dt)) (x - y), y_0 = x_0.
//! - saturate: clamp to +-range; quantize: round to the nearest 1/sensitivity deg/s.
//!
//! The white noises, the random-walk drivers and the flicker drivers are each correlated
//! across the gyros by a correlation matrix (a Cholesky factor mixes independent normals).
//!
//! Reproducibility: every gyro has its own random streams, one per error source (see
//! [`crate::rng`]), generation is sequential, and only IEEE-exact operations and the pure-Rust
//! `libm` are used, so a seed gives the same bytes on every run, thread count and platform.

mod config;
mod correlation;
pub mod presets;
mod profile;

pub use config::{BiasInstabilityModelSpec, CorrelationSpec, GyroSpec, NoiseSpec, ProfileSpec, SensorSpec, SimConfig};
pub use correlation::{Correlation, NotPsd, psd_cholesky};
pub use profile::Profile;

use crate::error::ConfigError;
use crate::noise::{AvarTerms, FLICKER_FLOOR_VAR, NoiseParams};
use crate::rng::Stream;
use crate::units::{Angle, AngleRandomWalk, AngularRate, RateRamp, RateRandomWalk};

/// Random-stream lanes (see [`crate::rng`]): one per error source, one stream per gyro in
/// each; Gauss-Markov term j of the bias-instability bank draws from lane `L_BI + j`.
const L_ARW: u32 = 0;
const L_RRW: u32 = 1;
const L_Q: u32 = 2;
const L_INIT: u32 = 3;
const L_BI: u32 = 4;
/// Samples generated per internal block (any value gives the same output).
const BLOCK: usize = 256;
/// Slow Gauss-Markov terms are advanced on a grid of tc / KNOT_DIVISOR (at least one sample)
/// and linearly interpolated between knots.
const KNOT_DIVISOR: f64 = 64.0;

/// Default seed when the configuration gives none.
pub const DEFAULT_SEED: u64 = 1;
/// Default output rate, Hz.
pub const DEFAULT_RATE_HZ: f64 = 100.0;
/// Default duration, s.
pub const DEFAULT_DURATION_S: f64 = 60.0;

/// One gyro's resolved parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct GyroModel {
    /// The five IEEE 952 terms.
    pub noise: NoiseParams,
    /// Constant turn-on bias, deg/s.
    pub turn_on_bias_dps: f64,
    /// Std of the random turn-on bias, deg/s.
    pub turn_on_bias_std_dps: f64,
    /// Scale-factor error, fraction.
    pub scale_factor: f64,
    /// Std of the random scale-factor error, fraction.
    pub scale_factor_std: f64,
    /// Saturation, deg/s (infinite when none).
    pub range_dps: f64,
    /// LSB per deg/s (0 when not quantized).
    pub sensitivity_lsb_per_dps: f64,
    /// First-order bandwidth, Hz (0 when none).
    pub bandwidth_hz: f64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct GmTerm {
    /// Correlation time, s.
    tc: f64,
    /// Samples between knots (1: every sample).
    step: u64,
    /// exp(-step dt / tc)
    phi: f64,
    /// Stationary std per unit B.
    sigma: f64,
    /// sigma * sqrt(1 - phi^2)
    drive: f64,
    /// Fast terms (tc < AVERAGE_BELOW samples) are sampled as their average over each sample
    /// interval, as an integrating sensor sees them, instead of at points: point samples of a
    /// process faster than the sampling alias its whole variance into white noise. The
    /// averages form an ARMA(1,1) sequence, generated exactly from one normal per sample by
    /// its innovations form A_k = phi A_(k-1) + c0 e_k + c1 e_(k-1).
    avg: Option<Averaged>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Averaged {
    c0: f64,
    c1: f64,
    /// Stationary variance of the averages.
    var: f64,
}

/// Terms with a correlation time below this many samples are averaged over each sample.
const AVERAGE_BELOW: f64 = 4.0;

impl Averaged {
    /// The averages over intervals h of a Gauss-Markov process of variance s2 and correlation
    /// time tc have autocovariance g0 = 2 s2 tc (h - tc (1 - phi)) / h^2 and
    /// g_k = s2 (tc/h)^2 (1 - phi)^2 phi^(k-1) for k >= 1 (phi = e^(-h/tc)). Then
    /// u_k = A_k - phi A_(k-1) is MA(1) with variance (1 + phi^2) g0 - 2 phi g1 and lag-1
    /// covariance (1 + phi^2) g1 - phi (g0 + g2), factored into c0 e_k + c1 e_(k-1) with the
    /// invertible root.
    fn new(s2: f64, tc: f64, h: f64) -> Self {
        let phi = libm::exp(-h / tc);
        let g0 = 2.0 * s2 * tc * (h - tc * (1.0 - phi)) / (h * h);
        let g1 = s2 * (tc / h) * (tc / h) * (1.0 - phi) * (1.0 - phi);
        let g2 = g1 * phi;
        let u0 = (1.0 + phi * phi) * g0 - 2.0 * phi * g1;
        let u1 = (1.0 + phi * phi) * g1 - phi * (g0 + g2);
        let disc = (u0 * u0 - 4.0 * u1 * u1).max(0.0).sqrt();
        let c0 = ((u0 + disc) / 2.0).sqrt();
        let c1 = if c0 > 0.0 { u1 / c0 } else { 0.0 };
        Self { c0, c1, var: g0 }
    }
}

/// A checked, ready-to-run simulation.
#[derive(Debug, Clone)]
pub struct ArraySim {
    rate_hz: f64,
    samples: u64,
    seed: u64,
    gyros: Vec<GyroModel>,
    profile: Profile,
    rho: [Vec<f64>; 3],
    chol: [Option<Vec<f64>>; 3],
    bank: Vec<GmTerm>,
    band: (f64, f64),
}

const C_ARW: usize = 0;
const C_RRW: usize = 1;
const C_BI: usize = 2;

fn check_nonneg(field: String, v: Option<f64>) -> Result<f64, ConfigError> {
    let v = v.unwrap_or(0.0);
    if !v.is_finite() || v < 0.0 {
        return Err(ConfigError::invalid(field, format!("must be a finite number >= 0, got {v}")));
    }
    Ok(v)
}

fn check_finite(field: String, v: Option<f64>) -> Result<f64, ConfigError> {
    let v = v.unwrap_or(0.0);
    if !v.is_finite() {
        return Err(ConfigError::invalid(field, format!("must be a finite number, got {v}")));
    }
    Ok(v)
}

fn resolve_gyro(
    noise: &NoiseSpec,
    sensor: &SensorSpec,
    key: &dyn Fn(&str) -> String,
) -> Result<GyroModel, ConfigError> {
    let q = check_nonneg(key("noise.quantization_deg"), noise.quantization_deg)?;
    let n = check_nonneg(key("noise.arw_deg_sqrt_h"), noise.arw_deg_sqrt_h)?;
    let b = check_nonneg(key("noise.bias_instability_deg_h"), noise.bias_instability_deg_h)?;
    let k = check_nonneg(key("noise.rrw_deg_h_sqrt_h"), noise.rrw_deg_h_sqrt_h)?;
    let r = check_nonneg(key("noise.rate_ramp_deg_h2"), noise.rate_ramp_deg_h2)?;
    let sf = check_finite(key("sensor.scale_factor_ppm"), sensor.scale_factor_ppm)?;
    if sf <= -1e6 {
        return Err(ConfigError::invalid(
            key("sensor.scale_factor_ppm"),
            format!("must be > -1e6 ppm (a gain above zero), got {sf}"),
        ));
    }
    let range = check_nonneg(key("sensor.range_dps"), sensor.range_dps)?;
    Ok(GyroModel {
        noise: NoiseParams {
            quantization: Angle::from_deg(q),
            arw: AngleRandomWalk::from_deg_per_sqrt_h(n),
            bias_instability: AngularRate::from_deg_per_h(b),
            rrw: RateRandomWalk::from_deg_per_h_per_sqrt_h(k),
            rate_ramp: RateRamp::from_deg_per_h2(r),
        },
        turn_on_bias_dps: check_finite(key("sensor.turn_on_bias_dps"), sensor.turn_on_bias_dps)?,
        turn_on_bias_std_dps: check_nonneg(key("sensor.turn_on_bias_std_dps"), sensor.turn_on_bias_std_dps)?,
        scale_factor: sf * 1e-6,
        scale_factor_std: check_nonneg(key("sensor.scale_factor_std_ppm"), sensor.scale_factor_std_ppm)? * 1e-6,
        range_dps: if range > 0.0 { range } else { f64::INFINITY },
        sensitivity_lsb_per_dps: check_nonneg(key("sensor.sensitivity_lsb_per_dps"), sensor.sensitivity_lsb_per_dps)?,
        bandwidth_hz: check_nonneg(key("sensor.bandwidth_hz"), sensor.bandwidth_hz)?,
    })
}

/// Allan variance of a first-order Gauss-Markov process of variance `s2` and correlation time
/// `tc` at averaging time `tau` (continuous time):
/// (2 s2 tc / tau) [1 - (tc / 2 tau) (3 - 4 e^(-tau/tc) + e^(-2 tau/tc))].
pub fn gauss_markov_avar(tau: f64, s2: f64, tc: f64) -> f64 {
    let x = tau / tc;
    let g = if x < 1e-2 {
        // Series of the bracket: x^2/3 - x^3/4 + 7 x^4/60 - x^5/24 + ...
        x * x * (1.0 / 3.0 - x * (0.25 - x * (7.0 / 60.0 - x / 24.0)))
    } else {
        1.0 - (3.0 - 4.0 * libm::exp(-x) + libm::exp(-2.0 * x)) / (2.0 * x)
    };
    2.0 * s2 * tc / tau * g
}

/// Allan variance of a discrete first-order autoregression x_k = phi x_(k-1) + w_k of stationary
/// variance `s2`, at averaging factor `m` (real m interpolates between the integers):
/// (s2 / m^2) [m + 2 phi (m (1 - phi) - (1 - phi^m)) / (1 - phi)^2 - phi (1 - phi^m)^2 / (1 - phi)^2].
pub fn ar1_avar(m: f64, s2: f64, phi: f64) -> f64 {
    let c = 1.0 - phi;
    let pm = 1.0 - libm::pow(phi, m);
    s2 / (m * m) * (m + (2.0 * phi * (m * c - pm) - phi * pm * pm) / (c * c))
}

/// The bank's Allan variance per unit B^2 at `tau`: terms advanced every sample by the exact
/// discrete formula, slow (interpolated) terms by the continuous one (all continuous when
/// `dt` is 0).
fn bank_avar_dt(bank: &[GmTerm], tau: f64, dt: f64) -> f64 {
    bank.iter()
        .map(|t| {
            if t.step == 1 && t.avg.is_none() && dt > 0.0 {
                ar1_avar(tau / dt, t.sigma * t.sigma, t.phi)
            } else {
                gauss_markov_avar(tau, t.sigma * t.sigma, t.tc)
            }
        })
        .sum()
}

fn build_bank(tau_min: f64, tau_max: f64, dt: f64) -> Vec<GmTerm> {
    let lo = tau_min / 15.0;
    let hi = tau_max / 0.3;
    let count = (libm::log10(hi / lo) - 1e-9).ceil().max(0.0) as usize + 1;
    let s2 = core::f64::consts::LN_10 / core::f64::consts::PI;
    let mut bank: Vec<GmTerm> = (0..count)
        .map(|j| {
            let tc = lo * libm::pow(10.0, j as f64);
            GmTerm {
                tc,
                step: ((tc / (KNOT_DIVISOR * dt)).floor() as u64).max(1),
                phi: 0.0,
                sigma: s2.sqrt(),
                drive: 0.0,
                avg: None,
            }
        })
        .collect();
    // Averaged sampling for the fast terms (set before the level is fixed: it changes the
    // Allan variance the level is computed from).
    for t in &mut bank {
        if t.tc < AVERAGE_BELOW * dt {
            t.avg = Some(Averaged::new(1.0, t.tc, dt));
        }
    }
    for t in &mut bank {
        t.phi = libm::exp(-(t.step as f64) * dt / t.tc);
    }
    // Fix the level: the log-mean of the bank's Allan variance over the band is the flicker floor.
    let points = 64;
    let mean_log = (0..points)
        .map(|p| {
            let tau = tau_min * libm::pow(tau_max / tau_min, (p as f64 + 0.5) / points as f64);
            libm::log(bank_avar_dt(&bank, tau, dt) / FLICKER_FLOOR_VAR)
        })
        .sum::<f64>()
        / points as f64;
    let scale = libm::exp(-0.5 * mean_log);
    for t in &mut bank {
        t.sigma *= scale;
        t.drive = t.sigma * libm::sqrt(1.0 - t.phi * t.phi);
        if t.avg.is_some() {
            t.avg = Some(Averaged::new(t.sigma * t.sigma, t.tc, dt));
        }
    }
    bank
}

impl ArraySim {
    /// Resolves `config` (preset, defaults) and checks every value.
    pub fn new(config: &SimConfig) -> Result<Self, ConfigError> {
        let config = config.expanded()?;
        let rate_hz = config.rate_hz.unwrap_or(DEFAULT_RATE_HZ);
        if !rate_hz.is_finite() || rate_hz <= 0.0 {
            return Err(ConfigError::invalid("rate_hz", format!("must be a finite number > 0, got {rate_hz}")));
        }
        let samples = match (config.duration_s, config.samples) {
            (Some(_), Some(_)) => {
                return Err(ConfigError::invalid("duration_s", "give duration_s or samples, not both"));
            }
            (_, Some(s)) => s,
            (d, None) => {
                let d = d.unwrap_or(DEFAULT_DURATION_S);
                if !d.is_finite() || d <= 0.0 {
                    return Err(ConfigError::invalid("duration_s", format!("must be a finite number > 0, got {d}")));
                }
                let s = (d * rate_hz).round();
                if s > 1e13 {
                    return Err(ConfigError::invalid(
                        "duration_s",
                        format!("{d} s at {rate_hz} Hz is too many samples"),
                    ));
                }
                s as u64
            }
        };
        if samples == 0 {
            return Err(ConfigError::invalid("samples", "the run must hold at least one sample"));
        }
        let n = match config.gyros {
            Some(0) => return Err(ConfigError::invalid("gyros", "must be >= 1, got 0")),
            Some(g) if g > 4096 => return Err(ConfigError::invalid("gyros", format!("must be <= 4096, got {g}"))),
            Some(g) => g as usize,
            None if !config.per_gyro.is_empty() => config.per_gyro.len(),
            None => 1,
        };
        if !config.per_gyro.is_empty() && config.per_gyro.len() != n {
            return Err(ConfigError::invalid(
                "gyro",
                format!("{} [[gyro]] tables for {n} gyros; give none or one per gyro", config.per_gyro.len()),
            ));
        }
        let mut gyros = Vec::with_capacity(n);
        for i in 0..n {
            let (noise, sensor, prefix) = match config.per_gyro.get(i) {
                Some(g) => (config.noise.merge(&g.noise), config.sensor.merge(&g.sensor), format!("gyro[{}].", i + 1)),
                None => (config.noise, config.sensor, String::new()),
            };
            gyros.push(resolve_gyro(&noise, &sensor, &|k| format!("{prefix}{k}"))?);
        }
        let corr = |c: &Option<Correlation>, key: &str| -> Result<Vec<f64>, ConfigError> {
            c.clone()
                .unwrap_or_default()
                .matrix(n)
                .map_err(|why| ConfigError::invalid(format!("correlation.{key}"), why))
        };
        let rho = [
            corr(&config.correlation.arw, "arw")?,
            corr(&config.correlation.rrw, "rrw")?,
            corr(&config.correlation.bias_instability, "bias_instability")?,
        ];
        let chol = [C_ARW, C_RRW, C_BI].map(|c| {
            let identity = (0..n * n).all(|k| rho[c][k] == if k % (n + 1) == 0 { 1.0 } else { 0.0 });
            // The matrices were checked positive semi-definite above, so the factor exists.
            (!identity).then(|| psd_cholesky(&rho[c], n).unwrap_or_default())
        });
        let profile = match config.profile.clone().unwrap_or(ProfileSpec::Static { rate_dps: 0.0 }) {
            ProfileSpec::Static { rate_dps } => Profile::Static { rate_dps },
            ProfileSpec::Sine { amplitude_dps, frequency_hz, phase_deg, offset_dps } => {
                Profile::Sine { amplitude_dps, frequency_hz, phase_rad: phase_deg.to_radians(), offset_dps }
            }
            ProfileSpec::Steps { steps } => Profile::Steps {
                times: steps.iter().map(|p| p[0]).collect(),
                rates: steps.iter().map(|p| p[1]).collect(),
            },
            ProfileSpec::Table { points } => Profile::Table {
                times: points.iter().map(|p| p[0]).collect(),
                rates: points.iter().map(|p| p[1]).collect(),
            },
            ProfileSpec::Csv { path } => {
                return Err(ConfigError::invalid(
                    "profile.path",
                    format!("the CSV profile `{path}` must be loaded by the caller (gyroarray_io::load_sim_config)"),
                ));
            }
        };
        profile.check("profile")?;
        let dt = 1.0 / rate_hz;
        let duration = samples as f64 * dt;
        let bm = config.bias_instability_model;
        let tau_min = bm.tau_min_s.unwrap_or(10.0 * dt);
        let tau_max = bm.tau_max_s.unwrap_or(duration.max(100.0 * dt)).max(tau_min * 10.0);
        if !tau_min.is_finite() || tau_min <= 0.0 {
            return Err(ConfigError::invalid(
                "bias_instability_model.tau_min_s",
                format!("must be a finite number > 0, got {tau_min}"),
            ));
        }
        if !tau_max.is_finite() || bm.tau_max_s.is_some_and(|t| t <= tau_min) {
            return Err(ConfigError::invalid(
                "bias_instability_model.tau_max_s",
                format!("must be finite and > tau_min_s = {tau_min}, got {}", bm.tau_max_s.unwrap_or(f64::NAN)),
            ));
        }
        if tau_max / tau_min > 1e12 {
            return Err(ConfigError::invalid(
                "bias_instability_model.tau_max_s",
                "the band may span at most 12 decades",
            ));
        }
        let any_bi = gyros.iter().any(|g| g.noise.bias_instability.deg_per_s_value() > 0.0);
        let bank = if any_bi { build_bank(tau_min, tau_max, dt) } else { Vec::new() };
        Ok(Self {
            rate_hz,
            samples,
            seed: config.seed.unwrap_or(DEFAULT_SEED),
            gyros,
            profile,
            rho,
            chol,
            bank,
            band: (tau_min, tau_max),
        })
    }

    /// Number of gyros.
    pub fn gyro_count(&self) -> usize {
        self.gyros.len()
    }

    /// Output rate, Hz.
    pub fn rate_hz(&self) -> f64 {
        self.rate_hz
    }

    /// Run length in samples.
    pub fn samples(&self) -> u64 {
        self.samples
    }

    /// The configured seed.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// The resolved per-gyro parameters.
    pub fn gyros(&self) -> &[GyroModel] {
        &self.gyros
    }

    /// The motion profile.
    pub fn profile(&self) -> &Profile {
        &self.profile
    }

    /// The band of averaging times (s) over which bias instability is flat at 0.664 B.
    pub fn bias_instability_band(&self) -> (f64, f64) {
        self.band
    }

    /// Correlation times (s) of the Gauss-Markov bank approximating flicker noise.
    pub fn bias_instability_time_constants(&self) -> Vec<f64> {
        self.bank.iter().map(|t| t.tc).collect()
    }

    /// A run from the configured seed.
    pub fn run(&self) -> SimRun<'_> {
        self.run_with_seed(self.seed)
    }

    /// A run from `seed`.
    pub fn run_with_seed(&self, seed: u64) -> SimRun<'_> {
        SimRun::new(self, seed)
    }

    /// Generates the whole run from `seed` in memory.
    pub fn generate(&self, seed: u64) -> SimData {
        let n = self.gyro_count();
        let len = self.samples as usize;
        let mut data = SimData { rate_hz: self.rate_hz, gyros: n, rates: vec![0.0; len * n], truth: vec![0.0; len] };
        let mut run = self.run_with_seed(seed);
        run.fill(&mut data.rates, &mut data.truth);
        data
    }

    /// Theoretical Allan variance, (deg/s)^2, at `tau_s` of the weighted combination
    /// sum_i w_i y_i of the gyros (a unit vector e_i gives gyro i alone). Exact for the
    /// simulated white, random-walk, quantization and ramp terms and for the Gauss-Markov bank
    /// (continuous-time formula); the ADC rounding adds (1/sensitivity)^2 / 12 of white noise
    /// per sample, a fair model when the noise spans several LSB. The sensor low-pass and
    /// saturation are not modelled (the low-pass keeps the Allan variance for tau well above
    /// 1 / (2 pi bandwidth)).
    pub fn theoretical_avar(&self, weights: &[f64], tau_s: f64) -> f64 {
        self.theoretical_avar_terms(weights, tau_s).total()
    }

    /// [`ArraySim::theoretical_avar`] term by term. The ADC rounding is white rate noise and is
    /// counted in `arw`; `bias_instability` is the Gauss-Markov bank's exact contribution.
    pub fn theoretical_avar_terms(&self, weights: &[f64], tau_s: f64) -> AvarTerms {
        let n = self.gyro_count();
        assert_eq!(weights.len(), n, "one weight per gyro");
        let quad = |c: usize, coef: &dyn Fn(&GyroModel) -> f64| -> f64 {
            let mut s = 0.0;
            for i in 0..n {
                for j in 0..n {
                    s += weights[i] * weights[j] * self.rho[c][i * n + j] * coef(&self.gyros[i]) * coef(&self.gyros[j]);
                }
            }
            s
        };
        let dt = 1.0 / self.rate_hz;
        let mut q = 0.0;
        let mut ramp = 0.0;
        let mut lsb = 0.0;
        for (w, g) in weights.iter().zip(&self.gyros) {
            let qd = g.noise.quantization.deg_value();
            q += w * w * 3.0 * qd * qd / (tau_s * tau_s);
            ramp += w * g.noise.rate_ramp.deg_per_s2_value();
            if g.sensitivity_lsb_per_dps > 0.0 {
                lsb += w * w / (12.0 * g.sensitivity_lsb_per_dps * g.sensitivity_lsb_per_dps) * dt / tau_s;
            }
        }
        AvarTerms {
            quantization: q,
            arw: quad(C_ARW, &|g| g.noise.arw.deg_per_sqrt_s_value()) / tau_s + lsb,
            bias_instability: quad(C_BI, &|g| g.noise.bias_instability.deg_per_s_value())
                * bank_avar_dt(&self.bank, tau_s, dt),
            rrw: quad(C_RRW, &|g| g.noise.rrw.deg_per_s_per_sqrt_s_value()) * tau_s / 3.0,
            rate_ramp: ramp * ramp * tau_s * tau_s / 2.0,
        }
    }
}

/// A whole simulated run in memory.
#[derive(Debug, Clone, PartialEq)]
pub struct SimData {
    /// Hz
    pub rate_hz: f64,
    /// Number of gyros N.
    pub gyros: usize,
    /// Gyro outputs, deg/s, interleaved: sample k of gyro i at `k * N + i`.
    pub rates: Vec<f64>,
    /// True rate, deg/s.
    pub truth: Vec<f64>,
}

impl SimData {
    /// The samples of gyro `i` (0-based).
    pub fn column(&self, i: usize) -> Vec<f64> {
        self.rates.iter().skip(i).step_by(self.gyros).copied().collect()
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.truth.len()
    }

    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.truth.is_empty()
    }
}

/// A running simulation: generates samples block by block, in order.
#[derive(Debug, Clone)]
pub struct SimRun<'a> {
    sim: &'a ArraySim,
    k: u64,
    arw: Vec<Stream>,
    rrw: Vec<Stream>,
    q: Vec<Stream>,
    /// One family of N streams per Gauss-Markov term.
    bi: Vec<Vec<Stream>>,
    bias0: Vec<f64>,
    gain: Vec<f64>,
    rrw_state: Vec<f64>,
    /// Gauss-Markov state at the current knot, [term * N + gyro], unit B.
    gm_a: Vec<f64>,
    /// Gauss-Markov state at the next knot (slow terms only).
    gm_b: Vec<f64>,
    /// Samples since the current knot, per term.
    phase: Vec<u64>,
    q_prev: Vec<f64>,
    lpf: Vec<f64>,
    alpha: Vec<f64>,
    /// Block buffers, [gyro * BLOCK + k].
    e: Vec<f64>,
    m: Vec<f64>,
    noise: Vec<f64>,
    bi_acc: Vec<f64>,
    /// Per-gyro scratch for knots.
    ke: Vec<f64>,
    km: Vec<f64>,
}

/// `x.round()` (half away from zero) without a libm call on baseline x86-64.
#[inline]
fn round_half_away(x: f64) -> f64 {
    let a = x.abs();
    if a >= 4_503_599_627_370_496.0 || a.is_nan() {
        return x; // already an integer (or NaN)
    }
    let t = a as i64 as f64;
    let r = if a - t >= 0.5 { t + 1.0 } else { t };
    r.copysign(x)
}

/// m = L e for every sample of a block, L lower triangular (row-major n x n).
fn mix_block(l: &[f64], n: usize, len: usize, e: &[f64], m: &mut [f64]) {
    for i in 0..n {
        let (mi, _) = m[i * BLOCK..].split_at_mut(len);
        mi.fill(0.0);
        for j in 0..=i {
            let c = l[i * n + j];
            if c != 0.0 {
                for (o, v) in mi.iter_mut().zip(&e[j * BLOCK..j * BLOCK + len]) {
                    *o += c * v;
                }
            }
        }
    }
}

/// Draws `len` normals per gyro from `streams` into `e` and returns them correlated by `l`
/// (in `m`, or `e` itself without correlation).
fn draw_block<'b>(
    streams: &mut [Stream],
    l: Option<&[f64]>,
    len: usize,
    e: &'b mut [f64],
    m: &'b mut [f64],
) -> &'b [f64] {
    // Two streams at a time: their generators run in parallel in the CPU.
    for (p, pair) in streams.chunks_mut(2).enumerate() {
        let (lo, hi) = e[2 * p * BLOCK..].split_at_mut(BLOCK);
        match pair {
            [a, b] => {
                for (x, y) in lo[..len].iter_mut().zip(&mut hi[..len]) {
                    *x = a.normal();
                    *y = b.normal();
                }
            }
            [a] => lo[..len].iter_mut().for_each(|x| *x = a.normal()),
            _ => unreachable!("chunks of one or two"),
        }
    }
    match l {
        Some(l) => {
            mix_block(l, streams.len(), len, e, m);
            m
        }
        None => e,
    }
}

/// One correlated normal per gyro (a knot of a slow term, or an initial state).
fn draw_one(streams: &mut [Stream], l: Option<&[f64]>, e: &mut [f64], m: &mut [f64]) {
    for (v, s) in e.iter_mut().zip(streams.iter_mut()) {
        *v = s.normal();
    }
    match l {
        Some(l) => {
            let n = e.len();
            for i in 0..n {
                m[i] = (0..=i).map(|j| l[i * n + j] * e[j]).sum();
            }
        }
        None => m.copy_from_slice(e),
    }
}

impl<'a> SimRun<'a> {
    fn new(sim: &'a ArraySim, seed: u64) -> Self {
        let n = sim.gyro_count();
        let dt = 1.0 / sim.rate_hz;
        let any = |f: &dyn Fn(&GyroModel) -> f64| sim.gyros.iter().any(|g| f(g) > 0.0);
        let family = |lane: u32, on: bool| if on { Stream::family(seed, lane, n) } else { Vec::new() };
        let mut init = Stream::family(seed, L_INIT, n);
        let mut bias0 = Vec::with_capacity(n);
        let mut gain = Vec::with_capacity(n);
        for (g, s) in sim.gyros.iter().zip(&mut init) {
            bias0.push(g.turn_on_bias_dps + g.turn_on_bias_std_dps * s.normal());
            gain.push(1.0 + g.scale_factor + g.scale_factor_std * s.normal());
        }
        let alpha = sim
            .gyros
            .iter()
            .map(|g| {
                if g.bandwidth_hz > 0.0 {
                    -libm::expm1(-2.0 * core::f64::consts::PI * g.bandwidth_hz * dt)
                } else {
                    1.0
                }
            })
            .collect();
        let terms = sim.bank.len();
        let mut run = Self {
            sim,
            k: 0,
            arw: family(L_ARW, any(&|g| g.noise.arw.deg_per_sqrt_s_value())),
            rrw: family(L_RRW, any(&|g| g.noise.rrw.deg_per_s_per_sqrt_s_value())),
            q: family(L_Q, any(&|g| g.noise.quantization.deg_value())),
            bi: (0..terms).map(|j| Stream::family(seed, L_BI + j as u32, n)).collect(),
            bias0,
            gain,
            rrw_state: vec![0.0; n],
            gm_a: vec![0.0; terms * n],
            gm_b: vec![0.0; terms * n],
            phase: vec![0; terms],
            q_prev: vec![0.0; n],
            lpf: vec![0.0; n],
            alpha,
            e: vec![0.0; n * BLOCK],
            m: vec![0.0; n * BLOCK],
            noise: vec![0.0; n * BLOCK],
            bi_acc: vec![0.0; n * BLOCK],
            ke: vec![0.0; n],
            km: vec![0.0; n],
        };
        // Stationary start of the Gauss-Markov bank; slow terms also draw their next knot. The
        // bank runs on independent drivers and its sum is correlated once per block (the
        // recursions are linear and alike across gyros, so L commutes with them).
        for (j, term) in sim.bank.iter().enumerate() {
            draw_one(&mut run.bi[j], None, &mut run.ke, &mut run.km);
            match term.avg {
                // A stationary pair (A_(-1), e_(-1)): Cov(A, e) = c0.
                Some(av) => {
                    let e_prev = run.km.clone();
                    draw_one(&mut run.bi[j], None, &mut run.ke, &mut run.km);
                    let rest = (av.var - av.c0 * av.c0).max(0.0).sqrt();
                    for (i, e) in e_prev.iter().enumerate() {
                        run.gm_b[j * n + i] = *e;
                        run.gm_a[j * n + i] = av.c0 * e + rest * run.km[i];
                    }
                }
                None => {
                    for i in 0..n {
                        run.gm_a[j * n + i] = term.sigma * run.km[i];
                    }
                }
            }
            if term.step > 1 {
                run.advance_knot(j);
            }
        }
        for (i, s) in run.q.iter_mut().enumerate() {
            run.q_prev[i] = sim.gyros[i].noise.quantization.deg_value() * s.normal();
        }
        run
    }

    /// gm_b of slow term j = its state one knot after gm_a.
    fn advance_knot(&mut self, j: usize) {
        let n = self.sim.gyro_count();
        let term = self.sim.bank[j];
        draw_one(&mut self.bi[j], None, &mut self.ke, &mut self.km);
        for i in 0..n {
            self.gm_b[j * n + i] = term.phi * self.gm_a[j * n + i] + term.drive * self.km[i];
        }
    }

    /// Adds the slow Gauss-Markov terms (linear between their knots) to `bi_acc`, one segment
    /// between knot events at a time: within a segment every term is one line per gyro.
    fn slow_terms(&mut self, len: usize) {
        let sim = self.sim;
        let n = sim.gyro_count();
        if sim.bank.iter().all(|t| t.step == 1) {
            return;
        }
        let mut kk = 0;
        while kk < len {
            let mut seg = len - kk;
            for (j, term) in sim.bank.iter().enumerate() {
                if term.step > 1 {
                    if self.phase[j] == term.step {
                        self.phase[j] = 0;
                        let (a, b) = (j * n, (j + 1) * n);
                        self.gm_a[a..b].copy_from_slice(&self.gm_b[a..b]);
                        self.advance_knot(j);
                    }
                    seg = seg.min((term.step - self.phase[j]) as usize);
                }
            }
            for i in 0..n {
                let (mut v, mut slope) = (0.0, 0.0);
                for (j, term) in sim.bank.iter().enumerate() {
                    if term.step > 1 {
                        let a = self.gm_a[j * n + i];
                        let sl = (self.gm_b[j * n + i] - a) / term.step as f64;
                        v += a + sl * self.phase[j] as f64;
                        slope += sl;
                    }
                }
                for (r, o) in self.bi_acc[i * BLOCK + kk..i * BLOCK + kk + seg].iter_mut().enumerate() {
                    *o += v + slope * r as f64;
                }
            }
            for (j, term) in sim.bank.iter().enumerate() {
                if term.step > 1 {
                    self.phase[j] += seg as u64;
                }
            }
            kk += seg;
        }
    }

    /// The simulation this run draws from.
    pub fn sim(&self) -> &'a ArraySim {
        self.sim
    }

    /// Number of gyros.
    pub fn gyro_count(&self) -> usize {
        self.sim.gyro_count()
    }

    /// Output rate, Hz.
    pub fn rate_hz(&self) -> f64 {
        self.sim.rate_hz
    }

    /// Samples still to come.
    pub fn remaining(&self) -> u64 {
        self.sim.samples - self.k
    }

    /// Index of the next sample.
    pub fn position(&self) -> u64 {
        self.k
    }

    /// Generates the next samples: gyro outputs interleaved into `rates` (N per sample) and
    /// the true rate into `truth`. Returns how many samples were written: the smaller of
    /// `truth.len()`, `rates.len() / N` and [`SimRun::remaining`].
    pub fn fill(&mut self, rates: &mut [f64], truth: &mut [f64]) -> usize {
        let n = self.sim.gyro_count();
        let count = (truth.len().min(rates.len() / n) as u64).min(self.remaining()) as usize;
        let mut done = 0;
        while done < count {
            let len = (count - done).min(BLOCK);
            self.block(&mut rates[done * n..(done + len) * n], &mut truth[done..done + len]);
            done += len;
        }
        count
    }

    /// One block of `truth.len() <= BLOCK` samples.
    fn block(&mut self, rates: &mut [f64], truth: &mut [f64]) {
        let sim = self.sim;
        let n = sim.gyro_count();
        let len = truth.len();
        let dt = 1.0 / sim.rate_hz;
        let sqrt_dt = dt.sqrt();
        self.noise.fill(0.0);
        // White rate noise (ARW).
        if !self.arw.is_empty() {
            let m = draw_block(&mut self.arw, sim.chol[C_ARW].as_deref(), len, &mut self.e, &mut self.m);
            for (i, g) in sim.gyros.iter().enumerate() {
                let sd = g.noise.arw.deg_per_sqrt_s_value() / sqrt_dt;
                for (o, v) in self.noise[i * BLOCK..i * BLOCK + len].iter_mut().zip(&m[i * BLOCK..]) {
                    *o += sd * v;
                }
            }
        }
        // Rate random walk: the bias seen at a sample, then its increment.
        if !self.rrw.is_empty() {
            let m = draw_block(&mut self.rrw, sim.chol[C_RRW].as_deref(), len, &mut self.e, &mut self.m);
            for (i, g) in sim.gyros.iter().enumerate() {
                let sd = g.noise.rrw.deg_per_s_per_sqrt_s_value() * sqrt_dt;
                let mut b = self.rrw_state[i];
                for (o, v) in self.noise[i * BLOCK..i * BLOCK + len].iter_mut().zip(&m[i * BLOCK..]) {
                    *o += b;
                    b += sd * v;
                }
                self.rrw_state[i] = b;
            }
        }
        // Bias instability: the Gauss-Markov bank, unit B, then scaled per gyro.
        if !sim.bank.is_empty() {
            self.bi_acc.fill(0.0);
            for (j, term) in sim.bank.iter().enumerate() {
                if term.step == 1 {
                    let m = draw_block(&mut self.bi[j], None, len, &mut self.e, &mut self.m);
                    // Gyros in the inner loop: their recursions are independent chains.
                    let x = &mut self.gm_a[j * n..(j + 1) * n];
                    match term.avg {
                        None => {
                            for kk in 0..len {
                                for (i, xi) in x.iter_mut().enumerate() {
                                    self.bi_acc[i * BLOCK + kk] += *xi;
                                    *xi = term.phi * *xi + term.drive * m[i * BLOCK + kk];
                                }
                            }
                        }
                        Some(av) => {
                            // x holds A_(k-1), gm_b the innovation e_(k-1).
                            let ep = &mut self.gm_b[j * n..(j + 1) * n];
                            for kk in 0..len {
                                for (i, (xi, ei)) in x.iter_mut().zip(ep.iter_mut()).enumerate() {
                                    let e = m[i * BLOCK + kk];
                                    *xi = term.phi * *xi + av.c0 * e + av.c1 * *ei;
                                    *ei = e;
                                    self.bi_acc[i * BLOCK + kk] += *xi;
                                }
                            }
                        }
                    }
                }
            }
            self.slow_terms(len);
            let bank: &[f64] = match sim.chol[C_BI].as_deref() {
                Some(l) => {
                    mix_block(l, n, len, &self.bi_acc, &mut self.m);
                    &self.m
                }
                None => &self.bi_acc,
            };
            for (i, g) in sim.gyros.iter().enumerate() {
                let b = g.noise.bias_instability.deg_per_s_value();
                for (o, v) in self.noise[i * BLOCK..i * BLOCK + len].iter_mut().zip(&bank[i * BLOCK..]) {
                    *o += b * v;
                }
            }
        }
        // Quantization noise: white angle noise, differenced.
        for (i, s) in self.q.iter_mut().enumerate() {
            let qd = sim.gyros[i].noise.quantization.deg_value();
            let mut prev = self.q_prev[i];
            for o in &mut self.noise[i * BLOCK..i * BLOCK + len] {
                let a = qd * s.normal();
                *o += (a - prev) * sim.rate_hz;
                prev = a;
            }
            self.q_prev[i] = prev;
        }
        // Motion, deterministic errors, sensor low-pass, saturation, ADC rounding: one gyro
        // (one column of the block) at a time.
        let k0 = self.k;
        let time = |kk: usize| (k0 + kk as u64) as f64 / sim.rate_hz;
        match sim.profile {
            Profile::Static { rate_dps } => truth.fill(rate_dps),
            ref p => truth.iter_mut().enumerate().for_each(|(kk, w)| *w = p.rate(time(kk))),
        }
        for (i, g) in sim.gyros.iter().enumerate() {
            let col = &mut self.noise[i * BLOCK..i * BLOCK + len];
            let (gain, bias0) = (self.gain[i], self.bias0[i]);
            let ramp = g.noise.rate_ramp.deg_per_s2_value();
            if ramp != 0.0 {
                for (kk, (v, w)) in col.iter_mut().zip(truth.iter()).enumerate() {
                    *v += gain * w + bias0 + ramp * time(kk);
                }
            } else {
                for (v, w) in col.iter_mut().zip(truth.iter()) {
                    *v += gain * w + bias0 + 0.0;
                }
            }
        }
        // The sensor low-pass, gyros in the inner loop (independent recursions run in parallel).
        if self.alpha.iter().any(|&a| a < 1.0) {
            if k0 == 0 {
                for i in 0..n {
                    self.lpf[i] = self.noise[i * BLOCK];
                }
            }
            for kk in 0..len {
                for (i, (y, &a)) in self.lpf.iter_mut().zip(&self.alpha).enumerate() {
                    let v = &mut self.noise[i * BLOCK + kk];
                    *y += a * (*v - *y);
                    *v = *y;
                }
            }
        }
        for (i, g) in sim.gyros.iter().enumerate() {
            let col = &mut self.noise[i * BLOCK..i * BLOCK + len];
            if g.range_dps.is_finite() {
                col.iter_mut().for_each(|v| *v = v.clamp(-g.range_dps, g.range_dps));
            }
            if g.sensitivity_lsb_per_dps > 0.0 {
                let s = g.sensitivity_lsb_per_dps;
                col.iter_mut().for_each(|v| *v = round_half_away(*v * s) / s);
            }
            for (row, v) in rates.chunks_exact_mut(n).zip(col.iter()) {
                row[i] = *v;
            }
        }
        self.k += len as u64;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rounding_matches_std() {
        let mut s = crate::rng::Stream::new(3, 0, 0);
        for _ in 0..100_000 {
            let x = s.normal() * libm::pow(10.0, (s.uniform() * 20.0).floor() - 4.0);
            assert_eq!(round_half_away(x).to_bits(), x.round().to_bits(), "{x}");
        }
        for x in [0.5, -0.5, 1.5, 2.5, -2.5, 0.49999999999999994, 4503599627370495.5, 1e300, -0.0, 0.0] {
            assert_eq!(round_half_away(x).to_bits(), x.round().to_bits(), "{x}");
        }
    }

    #[test]
    fn gm_avar_limits() {
        let (s2, tc) = (2.0, 10.0);
        // tau >> tc: white noise 2 s2 tc / tau; tau << tc: random walk 2 s2 tau / (3 tc).
        let big = 1e6;
        assert!((gauss_markov_avar(big, s2, tc) / (2.0 * s2 * tc / big) - 1.0).abs() < 1e-4);
        let small = 1e-4;
        assert!((gauss_markov_avar(small, s2, tc) / (2.0 * s2 * small / (3.0 * tc)) - 1.0).abs() < 1e-4);
        // The series and the closed form agree where they meet.
        let a = gauss_markov_avar(0.0999999, s2, tc);
        let b = gauss_markov_avar(0.1000001, s2, tc);
        assert!((a / b - 1.0).abs() < 1e-5);
    }

    #[test]
    fn ar1_avar_against_brute_force() {
        for (phi, m) in [(0.2, 1usize), (0.2, 7), (0.9, 3), (0.99, 40), (0.5, 100)] {
            // (Var(S1) - Cov(S1, S2)) / m^2 from the autocovariance phi^|h|.
            let mut var = 0.0;
            let mut cov = 0.0;
            for i in 0..m {
                for j in 0..m {
                    var += libm::pow(phi, (i as f64 - j as f64).abs());
                    cov += libm::pow(phi, (m + j - i) as f64);
                }
            }
            let brute = (var - cov) / (m * m) as f64;
            let f = ar1_avar(m as f64, 1.0, phi);
            assert!((f / brute - 1.0).abs() < 1e-10, "phi {phi} m {m}: {f} vs {brute}");
        }
        // Slow processes sampled finely follow the continuous formula.
        let (dt, tc) = (1e-3, 1.0);
        for tau in [0.3, 2.0, 50.0] {
            let d = ar1_avar(tau / dt, 1.0, (-dt / tc).exp());
            let c = gauss_markov_avar(tau, 1.0, tc);
            assert!((d / c - 1.0).abs() < 2e-3, "tau {tau}: {d} vs {c}");
        }
    }

    #[test]
    fn bank_is_flat_over_its_band() {
        for (lo, hi) in [(0.1, 21600.0), (0.05, 480.0), (1.0, 10.0)] {
            let dt = lo / 10.0;
            let bank = build_bank(lo, hi, dt);
            for p in 0..=50 {
                let tau = lo * (hi / lo).powf(p as f64 / 50.0);
                let r = (bank_avar_dt(&bank, tau, dt) / FLICKER_FLOOR_VAR).sqrt();
                assert!((r - 1.0).abs() < 0.025, "band [{lo}, {hi}] tau {tau}: {r}");
            }
        }
    }

    fn cfg(toml_like: impl FnOnce(&mut SimConfig)) -> SimConfig {
        let mut c = SimConfig::default();
        toml_like(&mut c);
        c
    }

    #[test]
    fn validation_names_the_key() {
        let e = ArraySim::new(&cfg(|c| c.noise.arw_deg_sqrt_h = Some(-1.0))).unwrap_err();
        assert_eq!(e.field(), "noise.arw_deg_sqrt_h");
        let e = ArraySim::new(&cfg(|c| c.gyros = Some(0))).unwrap_err();
        assert_eq!(e.field(), "gyros");
        let e = ArraySim::new(&cfg(|c| c.rate_hz = Some(0.0))).unwrap_err();
        assert_eq!(e.field(), "rate_hz");
        let e = ArraySim::new(&cfg(|c| {
            c.gyros = Some(3);
            c.correlation.arw =
                Some(Correlation::Matrix(vec![vec![1.0, 0.9, -0.9], vec![0.9, 1.0, 0.9], vec![-0.9, 0.9, 1.0]]));
        }))
        .unwrap_err();
        assert_eq!(e.field(), "correlation.arw");
        let e = ArraySim::new(&cfg(|c| {
            c.gyros = Some(2);
            c.per_gyro = vec![GyroSpec::default(), GyroSpec::default(), GyroSpec::default()];
        }))
        .unwrap_err();
        assert_eq!(e.field(), "gyro");
        let e = ArraySim::new(&cfg(|c| {
            c.per_gyro = vec![
                GyroSpec::default(),
                GyroSpec {
                    sensor: SensorSpec { bandwidth_hz: Some(f64::NAN), ..Default::default() },
                    ..Default::default()
                },
            ];
        }))
        .unwrap_err();
        assert_eq!(e.field(), "gyro[2].sensor.bandwidth_hz");
        let e = ArraySim::new(&cfg(|c| c.preset = Some("foo".into()))).unwrap_err();
        assert_eq!(e.field(), "preset");
    }

    #[test]
    fn deterministic_parts() {
        let sim = ArraySim::new(&cfg(|c| {
            c.gyros = Some(2);
            c.rate_hz = Some(10.0);
            c.samples = Some(50);
            c.sensor.turn_on_bias_dps = Some(0.5);
            c.sensor.scale_factor_ppm = Some(1000.0);
            c.sensor.range_dps = Some(8.0);
            c.noise.rate_ramp_deg_h2 = Some(3600.0 * 3600.0 * 0.01);
            c.profile = Some(ProfileSpec::Steps { steps: vec![[0.0, 1.0], [2.0, 100.0]] });
        }))
        .unwrap();
        let d = sim.generate(3);
        for k in 0..50 {
            let t = k as f64 / 10.0;
            let w = if t < 2.0 { 1.0 } else { 100.0 };
            assert_eq!(d.truth[k], w);
            let expect = (1.001 * w + 0.5 + 0.01 * t).clamp(-8.0, 8.0);
            for i in 0..2 {
                assert!((d.rates[k * 2 + i] - expect).abs() < 1e-12, "k {k}");
            }
        }
    }

    #[test]
    fn quantization_and_lowpass() {
        let sim = ArraySim::new(&cfg(|c| {
            c.samples = Some(2000);
            c.noise.arw_deg_sqrt_h = Some(3.0);
            c.sensor.sensitivity_lsb_per_dps = Some(131.0);
            c.sensor.bandwidth_hz = Some(5.0);
        }))
        .unwrap();
        let d = sim.generate(9);
        for v in &d.rates {
            let lsb = v * 131.0;
            assert!((lsb - lsb.round()).abs() < 1e-9, "{v} is not a multiple of 1/131");
        }
        // A 5 Hz first-order filter at 100 Hz leaves strongly correlated neighbours.
        let x = &d.rates;
        let mean = x.iter().sum::<f64>() / x.len() as f64;
        let c0: f64 = x.iter().map(|v| (v - mean).powi(2)).sum();
        let c1: f64 = x.windows(2).map(|w| (w[0] - mean) * (w[1] - mean)).sum();
        let phi = (-2.0 * core::f64::consts::PI * 5.0 / 100.0f64).exp();
        assert!((c1 / c0 - phi).abs() < 0.05, "lag-1 {} vs {phi}", c1 / c0);
    }

    #[test]
    fn fill_in_blocks_equals_whole() {
        let sim = ArraySim::new(&presets::paper()).unwrap();
        let whole = sim.generate(5);
        let mut run = sim.run_with_seed(5);
        let n = sim.gyro_count();
        let mut rates = vec![0.0; 1000 * n];
        let mut truth = vec![0.0; 1000];
        let mut got = Vec::new();
        loop {
            let c = run.fill(&mut rates[..(337 * n)], &mut truth);
            if c == 0 {
                break;
            }
            got.extend_from_slice(&rates[..c * n]);
        }
        assert_eq!(got.len(), whole.rates.len());
        assert!(got.iter().zip(&whole.rates).all(|(a, b)| a.to_bits() == b.to_bits()));
    }
}
