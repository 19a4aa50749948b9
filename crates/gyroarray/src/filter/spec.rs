//! Every filter as one value ([`FilterSpec`]: the method and its parameters), the data it is
//! tuned to ([`Tuning`]: the array's noise model, its rate, a bandwidth), and what building
//! one gives ([`Filter`]: a causal [`Denoiser`] or an offline [`Smoother`]).
//!
//! A spec reads and prints as the CLI writes it: a method's name, then its parameters that
//! differ from that name's defaults, `NAME[:key=value[:key=value...]]` (colons, so that a
//! comma-separated list of specs stays one):
//!
//! ```
//! use gyroarray::filter::FilterSpec;
//! let s: FilterSpec = "sage-husa:r-update=paper:forgetting=0.97".parse()?;
//! assert_eq!(s.to_string(), "sage-husa:forgetting=0.97:r-update=paper");
//! let w: FilterSpec = "wavelet:wavelet=sym8:transform=swt".parse()?;
//! assert_eq!(w.to_string(), "wavelet-swt");
//! assert!(!w.causal());
//! # Ok::<(), gyroarray::ConfigError>(())
//! ```
//!
//! The names: `raw` (the plain mean of the array), `average` (its optimal weighted average),
//! `kalman` (the array Kalman filter; `kalman:smooth` its RTS smoother, offline),
//! `sage-husa`, `moving-average` (causal; `:centered` offline), `wavelet` (offline; with
//! `causal-window=W` in real time) and `wavelet-swt` (the stationary transform with sym8).

use super::dense::KinematicKalman;
use super::moving_average::{CenteredMean, window_for_bandwidth};
use super::screen::{Screen, Screened, ScreenedSmoother};
use super::wavelet::WaveletSmoother;
use super::{
    Adapt, AdaptiveKalman, ArrayKalman, Average, Calibration, CausalWavelet, DEFAULT_BANDWIDTH_HZ, DEFAULT_FORGETTING,
    DEFAULT_REST_BANDWIDTH_HZ, Denoiser, KalmanModel, Motion, MovingAverage, RUpdate, RtsSmoother, SageHusa,
    SampleError, Smoother, check_bandwidth,
};
use crate::ConfigError;
use crate::fusion::Weights;
use crate::wavelet::{DenoiseConfig, Mode, NoiseLevel, Rule, Thresholding, Transform, Wavelet};
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};
use std::fmt;
use std::str::FromStr;

/// Which weights fuse an array into one rate (for `average`, and before the single-signal
/// smoothers: moving average, wavelets).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum WeightsSpec {
    /// The optimal weights R^-1 1 / (1' R^-1 1) from the tuning's noise covariance (equal for
    /// one gyro).
    #[default]
    Optimal,
    /// 1/N each.
    Equal,
}

crate::named::named_enum!(WeightsSpec, "weights", "weights", { Optimal => "optimal", Equal => "equal" });

/// Whether the sensor's own low-pass is a state of the Kalman-type filters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Sensor {
    /// When the calibration knows the sensor's bandwidth.
    #[default]
    Auto,
    /// Always (the bandwidth must be known).
    On,
    /// Never (the paper's form).
    Off,
}

crate::named::named_enum!(Sensor, "sensor", "sensor state", { Auto => "auto", On => "on", Off => "off" });

fn default_forgetting() -> f64 {
    DEFAULT_FORGETTING
}

fn default_wavelet() -> String {
    "db4".into()
}

fn one() -> usize {
    1
}

/// A filter and its parameters, by value: what `--method` and its flags say, what
/// `compare --methods` lists, what a config file can hold (serde, tagged by `method`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "method", rename_all = "kebab-case", deny_unknown_fields)]
#[non_exhaustive]
pub enum FilterSpec {
    /// The array's weighted average, sample by sample (no memory, delay 0).
    #[non_exhaustive]
    Average {
        /// Which weights.
        #[serde(default)]
        weights: WeightsSpec,
    },
    /// The array Kalman filter: by default adaptive (see [`AdaptiveKalman`]); with `motion`
    /// rw, ca or cj the textbook filter of that motion model (rw without the sensor state is
    /// the paper's); with `smooth`, the Rauch-Tung-Striebel smoother of the paper's model
    /// (offline).
    #[non_exhaustive]
    Kalman {
        /// The RTS smoother instead of the filter.
        #[serde(default)]
        smooth: bool,
        /// The true rate's motion model.
        #[serde(default)]
        motion: Motion,
        /// The sensor's low-pass as a state.
        #[serde(default)]
        sensor: Sensor,
    },
    /// The improved Sage-Husa adaptive filter: by default the adaptive filter with R's scale
    /// estimated from the differences between the gyros; with `motion` rw, the paper's.
    #[non_exhaustive]
    SageHusa {
        /// Forgetting factor b, in (0, 1).
        #[serde(default = "default_forgetting")]
        forgetting: f64,
        /// What adapts.
        #[serde(default)]
        adapt: Adapt,
        /// The form of the R estimate.
        #[serde(default)]
        r_update: RUpdate,
        /// The true rate's motion model (adaptive or rw).
        #[serde(default)]
        motion: Motion,
        /// The sensor's low-pass as a state (the adaptive form).
        #[serde(default)]
        sensor: Sensor,
    },
    /// A moving average of the fused array.
    #[non_exhaustive]
    MovingAverage {
        /// Window, samples; None: the window whose -3 dB point is the tuning's bandwidth.
        #[serde(default)]
        window: Option<usize>,
        /// Centred (offline, no delay) instead of causal (delay (M - 1) / 2).
        #[serde(default)]
        centered: bool,
        /// How the array is fused first.
        #[serde(default)]
        weights: WeightsSpec,
    },
    /// Wavelet threshold denoising of the fused array: offline, or causal over a sliding
    /// window.
    #[non_exhaustive]
    Wavelet {
        /// The wavelet's name (haar, db1..db20, sym2..sym20, coif1..coif17).
        #[serde(default = "default_wavelet")]
        wavelet: String,
        /// Extension mode.
        #[serde(default)]
        mode: Mode,
        /// Decomposition level; None: the deepest.
        #[serde(default)]
        level: Option<usize>,
        /// Threshold rule.
        #[serde(default)]
        threshold: Rule,
        /// How coefficients are shrunk.
        #[serde(default)]
        thresholding: Thresholding,
        /// Where the noise level comes from.
        #[serde(default)]
        noise: NoiseLevel,
        /// Decimated or stationary transform.
        #[serde(default)]
        transform: Transform,
        /// Cycle spinning: circular shifts averaged.
        #[serde(default = "one")]
        shifts: usize,
        /// Real time: denoise a sliding window of this many samples (None: offline).
        #[serde(default)]
        causal_window: Option<usize>,
        /// With `causal_window`: the output delay, samples.
        #[serde(default)]
        causal_delay: usize,
        /// How the array is fused first.
        #[serde(default)]
        weights: WeightsSpec,
    },
}

/// The methods a user picks to denoise a recording (`gyroarray denoise --method`, the Python
/// `denoise(method=)`), each a name of [`FilterSpec::named`]; `raw` and `wavelet-swt` are
/// the report's names for an average and a wavelet form.
pub const METHODS: [&str; 7] =
    ["average", "kalman", "sage-husa", "moving-average", "wavelet", "kalman-paper", "sage-husa-paper"];

/// The named methods, in report order, each with its defaults.
const NAMES: [&str; 9] = [
    "raw",
    "average",
    "kalman",
    "moving-average",
    "wavelet",
    "wavelet-swt",
    "sage-husa",
    "kalman-paper",
    "sage-husa-paper",
];

impl FilterSpec {
    /// Every named method with its defaults, in report order: raw, average, kalman,
    /// moving-average, wavelet, wavelet-swt, sage-husa.
    pub fn all() -> Vec<FilterSpec> {
        NAMES.iter().filter_map(|n| Self::named(n)).collect()
    }

    /// The method of this name with its defaults (see the module docs), None for another name.
    pub fn named(name: &str) -> Option<FilterSpec> {
        let wavelet = |name: &str, transform| FilterSpec::Wavelet {
            wavelet: name.into(),
            mode: Mode::Symmetric,
            level: None,
            threshold: Rule::Universal,
            thresholding: Thresholding::Soft,
            noise: NoiseLevel::Finest,
            transform,
            shifts: 1,
            causal_window: None,
            causal_delay: 0,
            weights: WeightsSpec::Optimal,
        };
        Some(match name {
            "raw" => FilterSpec::Average { weights: WeightsSpec::Equal },
            "average" => FilterSpec::Average { weights: WeightsSpec::Optimal },
            "kalman" => FilterSpec::Kalman { smooth: false, motion: Motion::Adaptive, sensor: Sensor::Auto },
            "kalman-paper" => FilterSpec::Kalman { smooth: false, motion: Motion::Rw, sensor: Sensor::Off },
            "sage-husa" => FilterSpec::SageHusa {
                forgetting: DEFAULT_FORGETTING,
                adapt: Adapt::R,
                r_update: RUpdate::DifferentialScale,
                motion: Motion::Adaptive,
                sensor: Sensor::Auto,
            },
            "sage-husa-paper" => FilterSpec::SageHusa {
                forgetting: DEFAULT_FORGETTING,
                adapt: Adapt::R,
                r_update: RUpdate::Paper,
                motion: Motion::Rw,
                sensor: Sensor::Off,
            },
            "moving-average" => {
                FilterSpec::MovingAverage { window: None, centered: false, weights: WeightsSpec::Optimal }
            }
            "wavelet" => wavelet("db4", Transform::Dwt),
            "wavelet-swt" => wavelet("sym8", Transform::Swt),
            _ => return None,
        })
    }

    /// The method's tag: average, kalman, sage-husa, moving-average or wavelet.
    pub fn method(&self) -> &'static str {
        match self {
            FilterSpec::Average { .. } => "average",
            FilterSpec::Kalman { .. } => "kalman",
            FilterSpec::SageHusa { .. } => "sage-husa",
            FilterSpec::MovingAverage { .. } => "moving-average",
            FilterSpec::Wavelet { .. } => "wavelet",
        }
    }

    /// Whether each output depends only on the samples up to it (a [`Denoiser`]; else a
    /// [`Smoother`]).
    pub fn causal(&self) -> bool {
        match self {
            FilterSpec::Kalman { smooth, .. } => !smooth,
            FilterSpec::MovingAverage { centered, .. } => !centered,
            FilterSpec::Wavelet { causal_window, .. } => causal_window.is_some(),
            FilterSpec::Average { .. } | FilterSpec::SageHusa { .. } => true,
        }
    }

    /// Whether the method needs the tuning's noise model (the Kalman-type filters, and the
    /// optimal weights of an array).
    pub fn needs_model(&self, gyros: usize) -> bool {
        match self {
            FilterSpec::Kalman { .. } | FilterSpec::SageHusa { .. } => true,
            FilterSpec::Average { weights }
            | FilterSpec::MovingAverage { weights, .. }
            | FilterSpec::Wavelet { weights, .. } => *weights == WeightsSpec::Optimal && gyros > 1,
        }
    }

    /// How the method fuses the array (None for the Kalman-type filters, which fuse through
    /// their model).
    pub fn weights(&self) -> Option<WeightsSpec> {
        match self {
            FilterSpec::Average { weights }
            | FilterSpec::MovingAverage { weights, .. }
            | FilterSpec::Wavelet { weights, .. } => Some(*weights),
            FilterSpec::Kalman { .. } | FilterSpec::SageHusa { .. } => None,
        }
    }

    /// The wavelet denoiser's configuration (None for another method).
    pub fn wavelet_config(&self) -> Option<Result<DenoiseConfig, ConfigError>> {
        let FilterSpec::Wavelet { wavelet, mode, level, threshold, thresholding, noise, transform, shifts, .. } = self
        else {
            return None;
        };
        Some(Wavelet::new(wavelet).map(|w| DenoiseConfig {
            mode: *mode,
            level: *level,
            rule: *threshold,
            thresholding: *thresholding,
            noise: *noise,
            transform: *transform,
            shifts: *shifts,
            ..DenoiseConfig::new(w)
        }))
    }

    /// The filter for `tuning`'s array. Errors name the parameter (by its key here, which is
    /// also its CLI flag).
    pub fn build(&self, tuning: &Tuning) -> Result<Filter, ConfigError> {
        let screened = match (self.build_bare(tuning)?, tuning.screen()?) {
            (Filter::Causal(f), Some(s)) => Filter::Causal(Box::new(Screened::new(s, f)?)),
            (Filter::Offline(f), Some(s)) => Filter::Offline(Box::new(ScreenedSmoother::new(s, f)?)),
            (f, None) => f,
        };
        // A calibration from motion gives each gyro's scale relative to the array: the readings
        // are divided by it before the screen and the filter see them.
        let gain = tuning.calibration().map(|c| c.scale.clone()).filter(|g| g.iter().any(|&s| s != 1.0));
        Ok(match (screened, gain) {
            (Filter::Causal(f), Some(g)) => Filter::Causal(Box::new(super::Rescaled::new(g, f)?)),
            (Filter::Offline(f), Some(g)) => Filter::Offline(Box::new(super::RescaledSmoother::new(g, f)?)),
            (f, None) => f,
        })
    }

    /// [`FilterSpec::build`] without the fault screen.
    fn build_bare(&self, tuning: &Tuning) -> Result<Filter, ConfigError> {
        Ok(match self {
            FilterSpec::Average { weights } => Filter::Causal(Box::new(Average::new(tuning.weights(*weights)?))),
            FilterSpec::Kalman { smooth: true, motion, .. } => {
                if !matches!(motion, Motion::Rw | Motion::Adaptive) {
                    return Err(ConfigError::invalid("smooth", "the RTS smoother is of the paper's model (motion rw)"));
                }
                super::rts::check_size(tuning.gyros())?;
                Filter::Offline(Box::new(RtsSmoother::new(&paper_model(tuning)?)))
            }
            FilterSpec::Kalman { smooth: false, motion, sensor } => {
                match (motion, tuning.calibration()) {
                    // Explicit matrices are exactly that model: the adaptive default takes them as
                    // they are.
                    (Motion::Adaptive, None) if tuning.model().is_some() => {
                        Filter::Causal(Box::new(ArrayKalman::new(tuning.require_model()?)))
                    }
                    (Motion::Adaptive, _) => {
                        let cal = tuning.require_calibration("the adaptive Kalman filter")?;
                        let rest = tuning.bandwidth_hz().unwrap_or(DEFAULT_REST_BANDWIDTH_HZ);
                        Filter::Causal(Box::new(AdaptiveKalman::new(cal, rest, tuning.sensor(*sensor)?)?))
                    }
                    (Motion::Rw, _) if !tuning.sensor(*sensor)? => {
                        Filter::Causal(Box::new(ArrayKalman::new(&paper_model(tuning)?)))
                    }
                    (_, _) => {
                        let cal = tuning.require_calibration("a kinematic motion model")?;
                        let alpha = if tuning.sensor(*sensor)? { cal.sensor_alpha() } else { None };
                        let bw = tuning.bandwidth_hz().unwrap_or(DEFAULT_BANDWIDTH_HZ);
                        let model = KalmanModel::from_calibration(cal, None, &[])?;
                        Filter::Causal(Box::new(KinematicKalman::new(&model, *motion, bw, alpha)?))
                    }
                }
            }
            FilterSpec::SageHusa { forgetting, adapt, r_update, motion, sensor } => {
                match (motion, tuning.calibration()) {
                    (Motion::Adaptive, Some(cal)) => {
                        if *r_update != RUpdate::DifferentialScale || *adapt != Adapt::R {
                            return Err(ConfigError::invalid(
                                "r_update",
                                "the adaptive Sage-Husa filter estimates R from the differences between the gyros (r-update differential, adapt r); the other forms take the tracking error for noise: use them with motion rw",
                            ));
                        }
                        let rest = tuning.bandwidth_hz().unwrap_or(DEFAULT_REST_BANDWIDTH_HZ);
                        Filter::Causal(Box::new(AdaptiveKalman::sage_husa(
                            cal,
                            rest,
                            tuning.sensor(*sensor)?,
                            *forgetting,
                        )?))
                    }
                    (Motion::Adaptive | Motion::Rw, _) => Filter::Causal(Box::new(
                        SageHusa::builder(paper_model(tuning)?)
                            .forgetting(*forgetting)
                            .r_update(*r_update)
                            .adapt(*adapt)
                            .check()?,
                    )),
                    _ => {
                        return Err(ConfigError::invalid(
                            "motion",
                            "the Sage-Husa filter runs with the adaptive model or the paper's random walk (motion rw)",
                        ));
                    }
                }
            }
            FilterSpec::MovingAverage { window, centered, weights } => {
                let m = match (window, tuning.rate_hz) {
                    (Some(m), _) => *m,
                    (None, Some(rate)) => {
                        window_for_bandwidth(rate, tuning.bandwidth_hz.unwrap_or(DEFAULT_REST_BANDWIDTH_HZ))
                    }
                    (None, None) => {
                        return Err(ConfigError::invalid(
                            "window",
                            "give a window, or a sample rate for the window of the tuning's bandwidth",
                        ));
                    }
                };
                let w = tuning.weights(*weights)?;
                if *centered {
                    Filter::Offline(Box::new(CenteredMean::new(w, m)?))
                } else {
                    Filter::Causal(Box::new(MovingAverage::new(w, m)?))
                }
            }
            FilterSpec::Wavelet { causal_window, causal_delay, weights, .. } => {
                let cfg = self.wavelet_config().unwrap_or_else(|| unreachable!("a wavelet spec"))?;
                let w = tuning.weights(*weights)?;
                match causal_window {
                    Some(win) => Filter::Causal(Box::new(CausalWavelet::new(w, &cfg, *win, *causal_delay)?)),
                    None => Filter::Offline(Box::new(WaveletSmoother::new(w, &cfg))),
                }
            }
        })
    }

    /// Sets parameter `key` (`-` and `_` alike) to `value`, written as in `NAME:key=value`.
    pub fn set(&mut self, key: &str, value: &str) -> Result<(), ConfigError> {
        let mut json = self.to_json();
        set_json(&mut json, self, key, value)?;
        *self = serde_json::from_value(Value::Object(json))
            .map_err(|e| ConfigError::invalid(key.replace('-', "_"), format!("`{value}`: {e}")))?;
        Ok(())
    }

    /// Whether `key` (`-` and `_` alike) is one of this method's parameters.
    pub fn has_parameter(&self, key: &str) -> bool {
        let key = key.replace('-', "_");
        key != "method" && self.to_json().contains_key(&key)
    }

    /// This method's parameters' keys (`snake_case`), as [`super::params::PARAMETERS`] lists
    /// them.
    pub fn parameter_keys(&self) -> Vec<String> {
        self.to_json().keys().filter(|k| *k != "method").cloned().collect()
    }

    fn to_json(&self) -> Map<String, Value> {
        match serde_json::to_value(self) {
            Ok(Value::Object(m)) => m,
            _ => unreachable!("a spec serialises to an object"),
        }
    }
}

/// The paper's model of a tuning (its q_w for the tuning's bandwidth, or the default's).
fn paper_model(tuning: &Tuning) -> Result<KalmanModel, ConfigError> {
    Ok(tuning.require_model()?.clone())
}

/// A parameter's value as the CLI writes it: a number, true/false, none, or a name.
fn parse_value(v: &str) -> Value {
    if let Ok(n) = v.parse::<u64>() {
        return Value::from(n);
    }
    if let Ok(x) = v.parse::<f64>()
        && let Some(n) = serde_json::Number::from_f64(x)
    {
        return Value::Number(n);
    }
    match v {
        "true" => Value::Bool(true),
        "false" => Value::Bool(false),
        "none" => Value::Null,
        _ => Value::String(v.to_string()),
    }
}

/// Sets `key` of `spec`'s JSON to `value`; an unknown key is an error that lists the keys.
fn set_json(json: &mut Map<String, Value>, spec: &FilterSpec, key: &str, value: &str) -> Result<(), ConfigError> {
    let k = key.replace('-', "_");
    if k == "method" || !json.contains_key(&k) {
        let mut keys: Vec<String> = json.keys().filter(|k| *k != "method").map(|k| k.replace('_', "-")).collect();
        keys.sort();
        return Err(ConfigError::invalid(
            "method",
            format!("`{spec}` has no parameter `{key}`; it has {}", keys.join(", ")),
        ));
    }
    json.insert(k, parse_value(value));
    Ok(())
}

impl FromStr for FilterSpec {
    type Err = ConfigError;

    /// `NAME[:key=value[:key=value...]]` (a key alone means `key=true`; `-` and `_` alike in
    /// keys).
    fn from_str(s: &str) -> Result<Self, ConfigError> {
        let (name, params) = s.split_once(':').unwrap_or((s, ""));
        let base = Self::named(name.trim()).ok_or_else(|| {
            ConfigError::invalid("method", format!("unknown method `{name}`; one of {}", NAMES.join(", ")))
        })?;
        if params.trim().is_empty() {
            return Ok(base);
        }
        let mut json = base.to_json();
        for p in params.split(':') {
            let (k, v) = p.split_once('=').unwrap_or((p, "true"));
            set_json(&mut json, &base, k.trim(), v.trim())?;
        }
        serde_json::from_value(Value::Object(json)).map_err(|e| ConfigError::invalid("method", format!("`{s}`: {e}")))
    }
}

impl fmt::Display for FilterSpec {
    /// The named method nearest to this spec, then the parameters that differ from its
    /// defaults, in alphabetical order; `FromStr` reads it back to the same spec.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let json = self.to_json();
        let diffs = |base: &FilterSpec| -> Vec<(String, Value)> {
            let b = base.to_json();
            json.iter().filter(|(k, v)| b.get(*k) != Some(v)).map(|(k, v)| (k.clone(), v.clone())).collect()
        };
        let (name, params) = NAMES
            .iter()
            .filter_map(|n| Self::named(n).map(|b| (*n, b)))
            .filter(|(_, b)| b.method() == self.method())
            .map(|(n, b)| (n, diffs(&b)))
            .min_by_key(|(_, d)| d.len())
            .unwrap_or_else(|| unreachable!("every method has a name"));
        f.write_str(name)?;
        for (k, v) in &params {
            f.write_str(":")?;
            let key = k.replace('_', "-");
            match v {
                Value::Bool(true) => write!(f, "{key}")?,
                Value::Null => write!(f, "{key}=none")?,
                Value::String(s) => write!(f, "{key}={s}")?,
                v => write!(f, "{key}={v}")?,
            }
        }
        Ok(())
    }
}

/// What the filters are tuned to: the array (its gyros and sample rate), its noise model
/// when there is one, and the bandwidth a filter is given when its own parameters do not set
/// it.
///
/// The noise model is a [`Calibration`] (from a recording at rest: R, the bias random walk,
/// the fused noise spectrum, the sensor's bandwidth: what every filter here can use), or the
/// explicit matrices of the paper's filter (a [`KalmanModel`]: then exactly that model, no
/// motion model or adaptation beyond what the method itself does).
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Tuning {
    rate_hz: Option<f64>,
    gyros: usize,
    model: Option<KalmanModel>,
    calibration: Option<Calibration>,
    explicit: bool,
    bandwidth_hz: Option<f64>,
    screen: bool,
}

impl Tuning {
    /// `gyros` gyros with no noise model and no sample rate: equal weights and the model-free
    /// filters only.
    pub fn new(gyros: usize) -> Result<Self, ConfigError> {
        if gyros == 0 {
            return Err(ConfigError::invalid("gyros", "an array needs at least one gyro"));
        }
        Ok(Self {
            rate_hz: None,
            gyros,
            model: None,
            calibration: None,
            explicit: false,
            bandwidth_hz: None,
            screen: true,
        })
    }

    /// The explicit matrices of the paper's filter (its sample rate unknown until
    /// [`Tuning::with_rate`]): exactly that model.
    pub fn from_model(model: KalmanModel) -> Self {
        Self {
            rate_hz: None,
            gyros: model.gyros(),
            model: Some(model),
            calibration: None,
            explicit: true,
            bandwidth_hz: None,
            screen: true,
        }
    }

    /// A calibrated array: the paper's model at its default bandwidth, the calibration for
    /// every other filter.
    pub fn from_calibration(cal: Calibration) -> Result<Self, ConfigError> {
        Self::calibrated(cal, &[])
    }

    fn calibrated(cal: Calibration, first: &[f64]) -> Result<Self, ConfigError> {
        let model = KalmanModel::from_calibration(&cal, None, first)?;
        Ok(Self {
            rate_hz: Some(cal.rate_hz),
            gyros: cal.gyros,
            model: Some(model),
            calibration: Some(cal),
            explicit: false,
            bandwidth_hz: None,
            screen: true,
        })
    }

    /// Calibrated from the data itself, one slice per gyro, at `rate_hz` (see
    /// [`Calibration::from_data`]; the sensor's bandwidth estimated); the paper's model starts
    /// its rate at the first fused sample.
    pub fn from_data(channels: &[&[f64]], rate_hz: f64) -> Result<Self, ConfigError> {
        let first: Vec<f64> = channels.iter().map(|c| c.first().copied().unwrap_or(0.0)).collect();
        Self::calibrated(Calibration::from_data(channels, rate_hz, None)?, &first)
    }

    /// The same tuning for data sampled at `rate_hz`.
    pub fn with_rate(mut self, rate_hz: f64) -> Result<Self, ConfigError> {
        if !(rate_hz.is_finite() && rate_hz > 0.0) {
            return Err(ConfigError::invalid("rate_hz", format!("must be a finite number > 0, got {rate_hz}")));
        }
        self.rate_hz = Some(rate_hz);
        Ok(self)
    }

    /// The same tuning with the paper model's rate random walk set to `q_omega`,
    /// (deg/s)^2/s (what [`KalmanModel::from_data`] gives with it).
    pub fn with_q_omega(mut self, q_omega: f64) -> Result<Self, ConfigError> {
        if let Some(m) = &self.model {
            self.model = Some(m.with_q_omega(q_omega)?);
        }
        Ok(self)
    }

    /// The same tuning for another bandwidth, Hz: every filter without a bandwidth of its own
    /// gets it (the paper's model re-tuned to it exactly, unless its matrices were given; the
    /// adaptive filters rest at it; the moving average's window has its -3 dB point there).
    pub fn with_bandwidth(mut self, bandwidth_hz: f64) -> Result<Self, ConfigError> {
        let dt = self.model.as_ref().map(KalmanModel::dt).or(self.rate_hz.map(|r| 1.0 / r));
        match dt {
            Some(dt) => check_bandwidth(bandwidth_hz, dt)?,
            None if !(bandwidth_hz.is_finite() && bandwidth_hz > 0.0) => {
                return Err(ConfigError::invalid(
                    "bandwidth",
                    format!("must be a finite number > 0, got {bandwidth_hz}"),
                ));
            }
            None => {}
        }
        if let Some(m) = &self.model
            && !self.explicit
        {
            self.model = Some(m.with_bandwidth(bandwidth_hz)?);
        }
        self.bandwidth_hz = Some(bandwidth_hz);
        Ok(self)
    }

    /// The same tuning with the fault screen on (the default) or off: on, every filter built
    /// from it sees the array through a [`Screen`], which sets a faulty gyro aside.
    pub fn with_screen(mut self, on: bool) -> Self {
        self.screen = on;
        self
    }

    /// The fault screen the filters are built behind (None: off).
    pub fn screen(&self) -> Result<Option<Screen>, ConfigError> {
        if !self.screen {
            return Ok(None);
        }
        Screen::new(self.gyros, self.rate_hz.or(self.model.as_ref().map(|m| 1.0 / m.dt()))).map(Some)
    }

    /// Sample rate, Hz, when known.
    pub fn rate_hz(&self) -> Option<f64> {
        self.rate_hz
    }

    /// Gyros.
    pub fn gyros(&self) -> usize {
        self.gyros
    }

    /// The bandwidth set with [`Tuning::with_bandwidth`], Hz (None: each method's default).
    pub fn bandwidth_hz(&self) -> Option<f64> {
        self.bandwidth_hz
    }

    /// The paper's model, when there is one.
    pub fn model(&self) -> Option<&KalmanModel> {
        self.model.as_ref()
    }

    /// The calibration, when there is one.
    pub fn calibration(&self) -> Option<&Calibration> {
        self.calibration.as_ref()
    }

    /// The paper's model, or an error naming `model` when there is none.
    pub fn require_model(&self) -> Result<&KalmanModel, ConfigError> {
        self.model.as_ref().ok_or_else(|| {
            ConfigError::invalid("model", "this filter needs a noise model: tune from the data or give one")
        })
    }

    /// The calibration, or an error saying where one comes from.
    pub fn require_calibration(&self, what: &str) -> Result<&Calibration, ConfigError> {
        self.calibration.as_ref().ok_or_else(|| {
            ConfigError::invalid(
                "model",
                format!(
                    "{what} needs a calibration (gyroarray calibrate on a recording at rest), not explicit matrices"
                ),
            )
        })
    }

    /// The fusion weights `spec` asks for (one gyro: 1).
    pub fn weights(&self, spec: WeightsSpec) -> Result<Weights, ConfigError> {
        match (spec, &self.model) {
            (WeightsSpec::Equal, _) => Weights::equal(self.gyros),
            _ if self.gyros == 1 => Weights::equal(1),
            (WeightsSpec::Optimal, Some(m)) => Weights::optimal(m.r(), self.gyros),
            (WeightsSpec::Optimal, None) => Err(ConfigError::invalid(
                "weights",
                "optimal weights come from a noise model: give one, or equal weights",
            )),
        }
    }

    /// Whether the sensor's low-pass is a state, as `sensor` asks: on when asked (the
    /// bandwidth must be known), off when asked, and by default when the calibration knows it.
    fn sensor(&self, sensor: Sensor) -> Result<bool, ConfigError> {
        let known = self.calibration.as_ref().is_some_and(|c| c.sensor_bandwidth_hz.is_some());
        match sensor {
            Sensor::Off => Ok(false),
            Sensor::Auto => Ok(known),
            Sensor::On if known => Ok(true),
            Sensor::On => Err(ConfigError::invalid(
                "sensor",
                "the sensor's bandwidth is not known: calibrate with --sensor-bandwidth, or from a static recording that shows it",
            )),
        }
    }
}

/// A built filter: causal (streams) or offline (whole series).
pub enum Filter {
    /// A streaming filter.
    Causal(Box<dyn Denoiser>),
    /// An offline smoother.
    Offline(Box<dyn Smoother>),
}

impl Filter {
    /// Gyros per array sample.
    pub fn width(&self) -> usize {
        match self {
            Filter::Causal(f) => f.width(),
            Filter::Offline(f) => f.width(),
        }
    }

    /// Whether it streams.
    pub fn causal(&self) -> bool {
        matches!(self, Filter::Causal(_))
    }

    /// Its group delay, samples (0 offline).
    pub fn group_delay(&self) -> f64 {
        match self {
            Filter::Causal(f) => f.group_delay(),
            Filter::Offline(f) => f.delay() as f64,
        }
    }

    /// Filters (or smooths) a series of columns into `out`.
    pub fn process_into(&mut self, cols: &[&[f64]], out: &mut [f64]) -> Result<(), SampleError> {
        match self {
            Filter::Causal(f) => f.process_into(cols, out),
            Filter::Offline(f) => f.process_into(cols, out),
        }
    }

    /// [`Filter::process_into`] into a new vector.
    pub fn process_columns(&mut self, cols: &[&[f64]]) -> Result<Vec<f64>, SampleError> {
        match self {
            Filter::Causal(f) => f.process_columns(cols),
            Filter::Offline(f) => f.process_columns(cols),
        }
    }

    /// The streaming filter, None for an offline one.
    pub fn into_causal(self) -> Option<Box<dyn Denoiser>> {
        match self {
            Filter::Causal(f) => Some(f),
            Filter::Offline(_) => None,
        }
    }
}

impl fmt::Debug for Filter {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Filter({}, width {})", if self.causal() { "causal" } else { "offline" }, self.width())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_name_reads_and_prints_back() {
        for spec in FilterSpec::all() {
            let text = spec.to_string();
            assert!(NAMES.contains(&text.as_str()), "{text}");
            assert_eq!(text.parse::<FilterSpec>().expect("parses"), spec);
        }
        for text in [
            "kalman:smooth",
            "moving-average:window=15:centered:weights=equal",
            "sage-husa:forgetting=0.97:r-update=paper:adapt=rq",
            "wavelet:causal-window=128:causal-delay=16:level=4:mode=periodization",
            "wavelet-swt:threshold=sure",
        ] {
            let spec: FilterSpec = text.parse().expect("parses");
            assert_eq!(spec.to_string().parse::<FilterSpec>().expect("round trip"), spec, "{text}");
        }
        let s: FilterSpec = "moving-average:centered=true:window=9".parse().expect("parses");
        assert_eq!(s.to_string(), "moving-average:centered:window=9");
        assert!(!s.causal());
    }

    #[test]
    fn bad_specs_say_what_is_there() {
        let e = |s: &str| s.parse::<FilterSpec>().expect_err(s).to_string();
        assert!(e("magic").contains("unknown method `magic`; one of raw, average"), "{}", e("magic"));
        assert!(
            e("kalman:window=3").contains("`kalman` has no parameter `window`; it has motion, sensor, smooth"),
            "{}",
            e("kalman:window=3")
        );
        assert!(
            e("sage-husa:adapt=all").contains("unknown adaptation `all`; one of r, rq"),
            "{}",
            e("sage-husa:adapt=all")
        );
        assert!(e("moving-average:window=-1").contains("moving-average:window=-1"));
    }

    #[test]
    fn specs_build_what_they_name() {
        let t = Tuning::new(3).expect("valid");
        let f = "raw".parse::<FilterSpec>().expect("raw").build(&t).expect("builds");
        assert!(f.causal() && f.width() == 3);
        let ma = "moving-average:weights=equal".parse::<FilterSpec>().expect("ma");
        assert_eq!(ma.build(&t).expect_err("no rate").field(), "window");
        let f = ma.build(&t.clone().with_rate(100.0).and_then(|t| t.with_bandwidth(2.0)).expect("bw"));
        // 0.443 * 100 / 2 = 22.15: 22 samples, delay 10.5.
        assert_eq!(f.expect("builds").group_delay(), 10.5);
        assert_eq!("average".parse::<FilterSpec>().expect("avg").build(&t).expect_err("no model").field(), "weights");
        assert_eq!("kalman".parse::<FilterSpec>().expect("kf").build(&t).expect_err("no model").field(), "model");
        let wav = "wavelet:causal-window=64:causal-delay=64:weights=equal".parse::<FilterSpec>().expect("wavelet");
        assert_eq!(wav.build(&t).expect_err("delay").field(), "causal_delay");
        let mut s = crate::rng::Stream::new(3, 0, 0);
        let cols: Vec<Vec<f64>> = (0..3).map(|_| (0..3000).map(|_| 0.1 * s.normal()).collect()).collect();
        let refs: Vec<&[f64]> = cols.iter().map(Vec::as_slice).collect();
        let tuned = Tuning::from_data(&refs, 100.0).expect("tunes");
        for spec in FilterSpec::all() {
            let mut f = spec.build(&tuned).expect("builds");
            assert_eq!(f.causal(), spec.causal());
            let y = f.process_columns(&refs).expect("runs");
            assert!(y.len() == 3000 && y.iter().all(|v| v.is_finite()), "{spec}");
        }
    }
}
