//! The Allan analysis of one channel (its curve, the IEEE 952 fit, the slope read-off) and
//! its JSON form, `gyroarray.allan/1`: what `gyroarray allan --format json` writes and the
//! Python module's `allan` returns, from one code path.

use crate::kalibr::kalibr_entries;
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

/// Accelerometer terms, from the engine's terms of m/s^2 data to the reported units:
/// velocity quantization, m/s (as it is).
pub const ACC_Q_M_S: f64 = 1.0;
/// Velocity random walk, m/s/sqrt(s) to m/s/sqrt(h).
pub const ACC_N_M_S_SQRT_H: f64 = SQRT_S_PER_H;
/// Bias instability, m/s^2 (as it is).
pub const ACC_B_M_S2: f64 = 1.0;
/// Acceleration random walk, m/s^2/sqrt(s) to m/s^2/sqrt(h).
pub const ACC_K_M_S2_SQRT_H: f64 = SQRT_S_PER_H;
/// Acceleration ramp, m/s^2/s to m/s^2/h.
pub const ACC_R_M_S2_H: f64 = S_PER_H;

/// What a channel measures: the unit its samples are in and its noise terms are named in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// A gyro's angular rate, deg/s: angle random walk, bias instability, rate random walk.
    AngularRate,
    /// An accelerometer's specific force, m/s^2: velocity random walk, bias instability,
    /// acceleration random walk.
    Acceleration,
}

impl Quantity {
    /// The quantity of a channel named `name` ([`crate::column_kinds`]: an accelerometer
    /// column by its name, everything else a rate).
    pub fn of(name: &str) -> Self {
        match crate::column_kinds(&[name.to_string()]).first().map(|k| k.role) {
            Some(crate::Role::Accelerometer) => Quantity::Acceleration,
            _ => Quantity::AngularRate,
        }
    }

    /// The samples' unit.
    pub fn unit(self) -> &'static str {
        match self {
            Quantity::AngularRate => "deg/s",
            Quantity::Acceleration => "m/s^2",
        }
    }

    /// The unit in a column name (`oadev_dps`, `oadev_mps2`).
    pub fn unit_tag(self) -> &'static str {
        match self {
            Quantity::AngularRate => "dps",
            Quantity::Acceleration => "mps2",
        }
    }
}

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
    /// What the channel measures (by its name).
    pub quantity: Quantity,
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
        let name = name.into();
        let quantity = Quantity::of(&name);
        Self { name, curve, fit, read, quantity }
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
            units: self.quantity.unit(),
            noise: self.fit.as_ref().map(|f| match self.quantity {
                Quantity::AngularRate => NoiseJson::Rate {
                    quantization_deg: TermJson::of(&f.quantization, Q_DEG),
                    arw_deg_sqrt_h: TermJson::of(&f.arw, N_DEG_SQRT_H),
                    bias_instability_deg_h: TermJson::of(&f.bias_instability, B_DEG_H),
                    rrw_deg_h_sqrt_h: TermJson::of(&f.rrw, K_DEG_H_SQRT_H),
                    rate_ramp_deg_h2: TermJson::of(&f.rate_ramp, R_DEG_H2),
                },
                Quantity::Acceleration => NoiseJson::Acceleration {
                    velocity_quantization_m_s: TermJson::of(&f.quantization, ACC_Q_M_S),
                    vrw_m_s_sqrt_h: TermJson::of(&f.arw, ACC_N_M_S_SQRT_H),
                    bias_instability_m_s2: TermJson::of(&f.bias_instability, ACC_B_M_S2),
                    acceleration_rw_m_s2_sqrt_h: TermJson::of(&f.rrw, ACC_K_M_S2_SQRT_H),
                    acceleration_ramp_m_s2_h: TermJson::of(&f.rate_ramp, ACC_R_M_S2_H),
                },
            }),
            read_off: self.read.map(|r| match self.quantity {
                Quantity::AngularRate => ReadOffJson::Rate {
                    arw_deg_sqrt_h: r.arw.map(|v| v * N_DEG_SQRT_H),
                    bias_instability_deg_h: r.bias_instability.map(|v| v * B_DEG_H),
                    rrw_deg_h_sqrt_h: r.rrw.map(|v| v * K_DEG_H_SQRT_H),
                },
                Quantity::Acceleration => ReadOffJson::Acceleration {
                    vrw_m_s_sqrt_h: r.arw.map(|v| v * ACC_N_M_S_SQRT_H),
                    bias_instability_m_s2: r.bias_instability.map(|v| v * ACC_B_M_S2),
                    acceleration_rw_m_s2_sqrt_h: r.rrw.map(|v| v * ACC_K_M_S2_SQRT_H),
                },
            }),
            kalibr: self.fit.as_ref().map(|f| {
                let (density, walk) = kalibr_entries(self.quantity, f);
                match self.quantity {
                    Quantity::AngularRate => {
                        KalibrJson::Gyroscope { gyroscope_noise_density: density, gyroscope_random_walk: walk }
                    }
                    Quantity::Acceleration => KalibrJson::Accelerometer {
                        accelerometer_noise_density: density,
                        accelerometer_random_walk: walk,
                    },
                }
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
/// The fitted terms, in the units of the channel's quantity.
#[derive(Debug, Clone, Serialize)]
#[serde(untagged)]
pub enum NoiseJson {
    /// A gyro's.
    Rate {
        quantization_deg: TermJson,
        arw_deg_sqrt_h: TermJson,
        bias_instability_deg_h: TermJson,
        rrw_deg_h_sqrt_h: TermJson,
        rate_ramp_deg_h2: TermJson,
    },
    /// An accelerometer's.
    Acceleration {
        velocity_quantization_m_s: TermJson,
        vrw_m_s_sqrt_h: TermJson,
        bias_instability_m_s2: TermJson,
        acceleration_rw_m_s2_sqrt_h: TermJson,
        acceleration_ramp_m_s2_h: TermJson,
    },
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
/// The slope read-off, in the units of the channel's quantity.
#[derive(Debug, Clone, Serialize)]
#[serde(untagged)]
pub enum ReadOffJson {
    /// A gyro's.
    Rate { arw_deg_sqrt_h: Option<f64>, bias_instability_deg_h: Option<f64>, rrw_deg_h_sqrt_h: Option<f64> },
    /// An accelerometer's.
    Acceleration {
        vrw_m_s_sqrt_h: Option<f64>,
        bias_instability_m_s2: Option<f64>,
        acceleration_rw_m_s2_sqrt_h: Option<f64>,
    },
}

/// Kalibr's two gyroscope numbers.
/// Kalibr's entries for the channel.
#[derive(Debug, Clone, Serialize)]
#[serde(untagged)]
pub enum KalibrJson {
    /// rad/s/sqrt(Hz) and rad/s^2/sqrt(Hz).
    Gyroscope { gyroscope_noise_density: f64, gyroscope_random_walk: f64 },
    /// m/s^2/sqrt(Hz) and m/s^3/sqrt(Hz).
    Accelerometer { accelerometer_noise_density: f64, accelerometer_random_walk: f64 },
}

/// One channel of the report.
#[derive(Debug, Clone, Serialize)]
pub struct ChannelJson {
    name: String,
    /// The samples' unit (`deg/s`, `m/s^2`).
    units: &'static str,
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
