//! The simulation configuration: the schema of `gyroarray simulate --config FILE.toml`.
//!
//! Every key names its unit. Every field is optional so that a file (or the command line)
//! can override a preset key by key; [`SimConfig::merge`] layers one config over another and
//! [`crate::sim::ArraySim::new`] resolves defaults and checks every value. See
//! `examples/sim/paper-array.toml` in the repository for a commented example.

use super::correlation::Correlation;
use serde::{Deserialize, Serialize};

/// A whole simulation: array, sensor errors, correlations, motion.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[non_exhaustive]
pub struct SimConfig {
    /// Start from a named preset (`paper`, `mpu6050`) and override it with the rest.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub preset: Option<String>,
    /// Output data rate, Hz (default 100).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rate_hz: Option<f64>,
    /// Length of the run, s (default 60). Give this or `samples`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub duration_s: Option<f64>,
    /// Length of the run in samples. Give this or `duration_s`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub samples: Option<u64>,
    /// Number of gyros on the axis (default: the number of `[[gyro]]` tables, else 1).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gyros: Option<u64>,
    /// Random seed (default 1).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    /// The noise terms of every gyro (a `[[gyro]]` table overrides them for one gyro).
    #[serde(default, skip_serializing_if = "is_default")]
    pub noise: NoiseSpec,
    /// Sensor imperfections of every gyro (a `[[gyro]]` table overrides them for one gyro).
    #[serde(default, skip_serializing_if = "is_default")]
    pub sensor: SensorSpec,
    /// Correlation between the gyros' error sources.
    #[serde(default, skip_serializing_if = "is_default")]
    pub correlation: CorrelationSpec,
    /// How bias instability (flicker noise) is approximated.
    #[serde(default, skip_serializing_if = "is_default")]
    pub bias_instability_model: BiasInstabilityModelSpec,
    /// The true motion (default static, 0 deg/s).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub profile: Option<ProfileSpec>,
    /// Per-gyro overrides; either none or exactly one table per gyro.
    #[serde(default, rename = "gyro", skip_serializing_if = "Vec::is_empty")]
    pub per_gyro: Vec<GyroSpec>,
}

/// The five IEEE 952 terms, in the units their names give. Absent means 0.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[non_exhaustive]
pub struct NoiseSpec {
    /// Q, deg (white angle noise: Allan variance 3 Q^2 / tau^2).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub quantization_deg: Option<f64>,
    /// N, deg/sqrt(h).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub arw_deg_sqrt_h: Option<f64>,
    /// B, deg/h (the Allan floor is 0.664 B).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bias_instability_deg_h: Option<f64>,
    /// K, deg/h/sqrt(h).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rrw_deg_h_sqrt_h: Option<f64>,
    /// R, deg/h^2.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rate_ramp_deg_h2: Option<f64>,
}

/// Deterministic and per-run sensor errors. Absent means none.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[non_exhaustive]
pub struct SensorSpec {
    /// Constant bias, deg/s.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub turn_on_bias_dps: Option<f64>,
    /// Std of a random turn-on bias drawn once per run and gyro, deg/s.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub turn_on_bias_std_dps: Option<f64>,
    /// Scale-factor error, ppm (output = (1 + s) * true rate + errors).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub scale_factor_ppm: Option<f64>,
    /// Std of a random scale-factor error drawn once per run and gyro, ppm.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub scale_factor_std_ppm: Option<f64>,
    /// Full-scale range, deg/s: the output saturates at +-range (0 = no saturation).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub range_dps: Option<f64>,
    /// ADC sensitivity, LSB per deg/s: the output is quantized to 1/sensitivity (0 = none).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sensitivity_lsb_per_dps: Option<f64>,
    /// -3 dB bandwidth of a first-order sensor low-pass, Hz (0 = none).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bandwidth_hz: Option<f64>,
}

/// One gyro's overrides of `[noise]` and `[sensor]`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[non_exhaustive]
pub struct GyroSpec {
    /// Overrides of `[noise]`.
    #[serde(default, skip_serializing_if = "is_default")]
    pub noise: NoiseSpec,
    /// Overrides of `[sensor]`.
    #[serde(default, skip_serializing_if = "is_default")]
    pub sensor: SensorSpec,
}

/// Correlations across gyros: a number (every pair) or an N x N matrix. Absent means 0.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[non_exhaustive]
pub struct CorrelationSpec {
    /// Between the white (ARW) noises.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub arw: Option<Correlation>,
    /// Between the rate-random-walk drivers.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rrw: Option<Correlation>,
    /// Between the bias-instability (flicker) drivers.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bias_instability: Option<Correlation>,
}

/// The band of averaging times over which the simulated bias instability shows its flat
/// Allan floor 0.664 B (within 2.5%). Defaults: 10 samples to the run's length.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[non_exhaustive]
pub struct BiasInstabilityModelSpec {
    /// Lower end of the flat band, s.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tau_min_s: Option<f64>,
    /// Upper end of the flat band, s.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tau_max_s: Option<f64>,
}

/// The true motion, tagged by `type`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "kebab-case", deny_unknown_fields)]
pub enum ProfileSpec {
    /// A constant rate.
    Static {
        /// deg/s
        #[serde(default)]
        rate_dps: f64,
    },
    /// offset + amplitude * sin(2 pi f t + phase).
    Sine {
        /// deg/s
        amplitude_dps: f64,
        /// Hz
        frequency_hz: f64,
        /// deg
        #[serde(default)]
        phase_deg: f64,
        /// deg/s
        #[serde(default)]
        offset_dps: f64,
    },
    /// Piecewise constant `[time_s, rate_dps]` steps (0 before the first).
    Steps {
        /// `[[time_s, rate_dps], ...]`
        steps: Vec<[f64; 2]>,
    },
    /// Linear interpolation between `[time_s, rate_dps]` points.
    Table {
        /// `[[time_s, rate_dps], ...]`
        points: Vec<[f64; 2]>,
    },
    /// A CSV file with columns `time_s,rate_dps` (linear interpolation); the file is read by
    /// the caller (`gyroarray-io`), which turns this into [`ProfileSpec::Table`].
    Csv {
        /// Path, relative to the config file.
        path: String,
    },
}

fn is_default<T: Default + PartialEq>(v: &T) -> bool {
    *v == T::default()
}

macro_rules! merge_fields {
    ($base:expr, $over:expr, $($f:ident),*) => {
        $( if $over.$f.is_some() { $base.$f = $over.$f.clone(); } )*
    };
}

impl NoiseSpec {
    /// `over`'s keys replace these.
    pub fn merge(mut self, over: &Self) -> Self {
        merge_fields!(
            self,
            over,
            quantization_deg,
            arw_deg_sqrt_h,
            bias_instability_deg_h,
            rrw_deg_h_sqrt_h,
            rate_ramp_deg_h2
        );
        self
    }
}

impl SensorSpec {
    /// `over`'s keys replace these.
    pub fn merge(mut self, over: &Self) -> Self {
        merge_fields!(
            self,
            over,
            turn_on_bias_dps,
            turn_on_bias_std_dps,
            scale_factor_ppm,
            scale_factor_std_ppm,
            range_dps,
            sensitivity_lsb_per_dps,
            bandwidth_hz
        );
        self
    }
}

impl SimConfig {
    /// Layers `over` on top of `self`: every key `over` sets wins; `[[gyro]]` tables replace
    /// the base's as a whole; `duration_s` and `samples` replace each other.
    pub fn merge(mut self, over: &SimConfig) -> SimConfig {
        if over.duration_s.is_some() || over.samples.is_some() {
            self.duration_s = None;
            self.samples = None;
        }
        merge_fields!(self, over, preset, rate_hz, duration_s, samples, gyros, seed, profile);
        self.noise = self.noise.merge(&over.noise);
        self.sensor = self.sensor.merge(&over.sensor);
        merge_fields!(self.correlation, over.correlation, arw, rrw, bias_instability);
        merge_fields!(self.bias_instability_model, over.bias_instability_model, tau_min_s, tau_max_s);
        if !over.per_gyro.is_empty() {
            self.per_gyro = over.per_gyro.clone();
        }
        self
    }
}
