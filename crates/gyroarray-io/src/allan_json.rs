//! The Allan analysis of one channel (its curve, the IEEE 952 fit, the slope read-off) and
//! its JSON form, `gyroarray.allan/1`: what `gyroarray allan --format json` writes and the
//! Python module's `allan` returns, from one code path.

use crate::kalibr::{kalibr_noise_density, kalibr_random_walk};
use crate::model::TermJson;
use gyroarray::allan::{Curve, Deviation, NoiseFit, ReadOff, read_off};
use gyroarray::units::{S_PER_H, SQRT_S_PER_H};
use serde::Serialize;

/// The schema name of the report.
pub const ALLAN_SCHEMA: &str = "gyroarray.allan/1";

/// Unit factors from the engine's deg-based terms to the reported units: quantization, deg.
pub const Q_DEG: f64 = 1.0;
/// Angle random walk, deg/sqrt(s) to deg/sqrt(h).
pub const N_DEG_SQRT_H: f64 = SQRT_S_PER_H;
/// Bias instability, deg/s to deg/h.
pub const B_DEG_H: f64 = S_PER_H;
/// Rate random walk, deg/s/sqrt(s) to deg/h/sqrt(h).
pub const K_DEG_H_SQRT_H: f64 = S_PER_H * SQRT_S_PER_H;
/// Rate ramp, deg/s^2 to deg/h^2.
pub const R_DEG_H2: f64 = S_PER_H * S_PER_H;

/// One channel's Allan analysis.
#[derive(Debug, Clone)]
pub struct ChannelAnalysis {
    /// The channel's name (its column).
    pub name: String,
    /// The deviations with their intervals.
    pub curve: Curve,
    /// The IEEE 952 fit (oadev and adev only), None when it fails.
    pub fit: Option<NoiseFit>,
    /// The slope read-off (oadev and adev only).
    pub read: Option<ReadOff>,
}

impl ChannelAnalysis {
    /// The fit and read-off of `curve`: the fit from `fit_tau_min` seconds up when given (at
    /// `rate_hz`), else from the first tau the model describes ([`NoiseFit::auto`]).
    pub fn new(name: impl Into<String>, curve: Curve, fit_tau_min: Option<f64>, rate_hz: f64) -> Self {
        let fit = match fit_tau_min {
            Some(t) => NoiseFit::weighted_from(&curve, (t * rate_hz).ceil().max(1.0) as usize).ok(),
            None => NoiseFit::auto(&curve).ok(),
        };
        let read = matches!(curve.deviation, Deviation::Oadev | Deviation::Adev).then(|| read_off(&curve));
        Self { name: name.into(), curve, fit, read }
    }

    /// The channel's part of the JSON report.
    pub fn to_json(&self) -> ChannelJson {
        ChannelJson {
            name: self.name.clone(),
            samples: self.curve.samples,
            points: self
                .curve
                .points
                .iter()
                .map(|p| PointJson {
                    tau_s: p.tau_s,
                    m: p.m,
                    dev: p.dev,
                    ci_low: p.ci_low,
                    ci_high: p.ci_high,
                    edf: p.edf,
                    alpha: p.alpha,
                    alpha_identified: p.alpha_identified,
                })
                .collect(),
            noise: self.fit.as_ref().map(|f| NoiseJson {
                quantization_deg: TermJson::of(&f.quantization, Q_DEG),
                arw_deg_sqrt_h: TermJson::of(&f.arw, N_DEG_SQRT_H),
                bias_instability_deg_h: TermJson::of(&f.bias_instability, B_DEG_H),
                rrw_deg_h_sqrt_h: TermJson::of(&f.rrw, K_DEG_H_SQRT_H),
                rate_ramp_deg_h2: TermJson::of(&f.rate_ramp, R_DEG_H2),
            }),
            read_off: self.read.map(|r| ReadOffJson {
                arw_deg_sqrt_h: r.arw.map(|v| v * N_DEG_SQRT_H),
                bias_instability_deg_h: r.bias_instability.map(|v| v * B_DEG_H),
                rrw_deg_h_sqrt_h: r.rrw.map(|v| v * K_DEG_H_SQRT_H),
            }),
            kalibr: self.fit.as_ref().map(|f| KalibrJson {
                gyroscope_noise_density: kalibr_noise_density(f),
                gyroscope_random_walk: kalibr_random_walk(f),
            }),
        }
    }
}

/// The whole report: the rate, the deviation, the confidence level and every channel.
pub fn allan_json(rate_hz: f64, deviation: Deviation, ci_level: f64, channels: &[ChannelAnalysis]) -> AllanJson {
    AllanJson {
        schema: ALLAN_SCHEMA,
        rate_hz,
        units: "deg/s",
        deviation: deviation.name(),
        ci_level,
        channels: channels.iter().map(ChannelAnalysis::to_json).collect(),
    }
}

/// The fitted IEEE 952 terms.
#[derive(Debug, Clone, Serialize)]
pub struct NoiseJson {
    quantization_deg: TermJson,
    arw_deg_sqrt_h: TermJson,
    bias_instability_deg_h: TermJson,
    rrw_deg_h_sqrt_h: TermJson,
    rate_ramp_deg_h2: TermJson,
}

/// One averaging time.
#[derive(Debug, Clone, Serialize)]
pub struct PointJson {
    tau_s: f64,
    m: usize,
    dev: f64,
    ci_low: f64,
    ci_high: f64,
    edf: f64,
    alpha: i32,
    alpha_identified: bool,
}

/// The terms read off the slopes.
#[derive(Debug, Clone, Serialize)]
pub struct ReadOffJson {
    arw_deg_sqrt_h: Option<f64>,
    bias_instability_deg_h: Option<f64>,
    rrw_deg_h_sqrt_h: Option<f64>,
}

/// Kalibr's two gyroscope numbers.
#[derive(Debug, Clone, Serialize)]
pub struct KalibrJson {
    gyroscope_noise_density: f64,
    gyroscope_random_walk: f64,
}

/// One channel of the report.
#[derive(Debug, Clone, Serialize)]
pub struct ChannelJson {
    name: String,
    samples: usize,
    points: Vec<PointJson>,
    noise: Option<NoiseJson>,
    read_off: Option<ReadOffJson>,
    kalibr: Option<KalibrJson>,
}

/// The report, `gyroarray.allan/1`.
#[derive(Debug, Clone, Serialize)]
pub struct AllanJson {
    schema: &'static str,
    rate_hz: f64,
    units: &'static str,
    deviation: &'static str,
    ci_level: f64,
    channels: Vec<ChannelJson>,
}
