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
pub(crate) mod flicker;
pub mod presets;
mod profile;
mod resolve;
mod run;

pub use config::{BiasInstabilityModelSpec, CorrelationSpec, GyroSpec, NoiseSpec, ProfileSpec, SensorSpec, SimConfig};
pub use correlation::{Correlation, NotPsd, psd_cholesky};
pub use flicker::{ar1_avar, gauss_markov_avar};
pub use profile::Profile;
pub use run::SimRun;

use crate::noise::{AvarTerms, NoiseParams};
use flicker::{GmTerm, bank_avar_dt};

/// Random-stream lanes (see [`crate::rng`]): one per error source, one stream per gyro in
/// each; Gauss-Markov term j of the bias-instability bank draws from lane `L_BI + j`.
const L_ARW: u32 = 0;
const L_RRW: u32 = 1;
const L_Q: u32 = 2;
const L_INIT: u32 = 3;
const L_BI: u32 = 4;
/// Samples generated per internal block (any value gives the same output).
const BLOCK: usize = 256;

/// Default seed when the configuration gives none.
pub const DEFAULT_SEED: u64 = 1;
/// Default output rate, Hz.
pub const DEFAULT_RATE_HZ: f64 = 100.0;
/// Default duration, s.
pub const DEFAULT_DURATION_S: f64 = 60.0;

/// One gyro's resolved parameters.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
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
impl ArraySim {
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
#[non_exhaustive]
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

    /// Every gyro's samples, one vector per gyro (the layout of recordings and of the
    /// filters' batch calls).
    pub fn columns(&self) -> Vec<Vec<f64>> {
        (0..self.gyros).map(|i| self.column(i)).collect()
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

#[cfg(test)]
mod tests {
    use super::*;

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
