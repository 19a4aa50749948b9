//! The paper's experiment, end to end and honest: every method on the single gyro and on the
//! array, static (std, bias, Allan terms), dynamic (error against a known truth, lag), and
//! what each filter costs (its measured -3 dB bandwidth and delay), side by side.
//!
//! The filters are tuned once, from the static data (as a user calibrates at rest), and run
//! unchanged on the dynamic data and on the bandwidth probe. The probe is a multi-tone signal
//! (tones from about 10 cycles per record to 0.45 fs, Schroeder phases) added to the static
//! data's own noise, through the same `step` path as the data, so adaptive and thresholding
//! filters are measured at the noise they see.

use crate::ConfigError;
use crate::allan::{AllanPlan, Curve, Deviation, NoiseFit, TauMax, Taus, Term};
use crate::filter::{DEFAULT_BANDWIDTH_HZ, FilterSpec, SampleError, Tuning, hold_first, window_for_bandwidth};
use crate::metrics::{self, Probe};
use crate::units::{S_PER_H, SQRT_S_PER_H};

/// Single gyro or the whole array.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Signal {
    /// One gyro (a width-1 filter).
    Single,
    /// Every gyro.
    Array,
}

impl Signal {
    /// `single` or `array`.
    pub fn name(self) -> &'static str {
        match self {
            Signal::Single => "single",
            Signal::Array => "array",
        }
    }
}

/// One method on one signal.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Row {
    /// Single or array.
    pub signal: Signal,
    /// The method.
    pub method: FilterSpec,
    /// 1-sigma std of the static output, deg/s.
    pub std_dps: f64,
    /// Mean of the static output, deg/s.
    pub bias_dps: f64,
    /// Angle random walk fitted to the static output's Allan deviation, deg/sqrt(h).
    pub arw_deg_sqrt_h: Option<Term>,
    /// Bias instability fitted likewise, deg/h.
    pub bias_instability_deg_h: Option<Term>,
    /// The fit used averaging times below the filter's time constant 1/(2 pi bandwidth): its
    /// ARW describes the filter, not the sensor.
    pub allan_below_filter: bool,
    /// RMSE against the truth on the dynamic data, deg/s.
    pub rmse_dps: f64,
    /// Std of the error against the truth, deg/s.
    pub error_std_dps: f64,
    /// Delay of the output behind the truth on the dynamic data, s.
    pub lag_s: f64,
    /// Measured -3 dB bandwidth, Hz (None: above the highest probe tone).
    pub bandwidth_hz: Option<f64>,
    /// Measured delay (the probe's phase slope well inside the pass band), s.
    pub delay_s: f64,
    /// Whether the method is causal.
    pub causal: bool,
}

/// What to compare.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Setup {
    /// Methods (the optimal average is skipped for the single gyro, where it is the raw gyro).
    pub methods: Vec<FilterSpec>,
    /// Which gyro is "the single gyro" (0-based).
    pub single: usize,
    /// Seconds at the start of every output left out of the figures (filters settling).
    pub burn_in_s: f64,
    /// The Kalman-type filters' bandwidth when tuned from data (sets q_w), Hz.
    pub bandwidth_hz: f64,
}

impl Default for Setup {
    fn default() -> Self {
        Self { methods: FilterSpec::all(), single: 0, burn_in_s: 2.0, bandwidth_hz: DEFAULT_BANDWIDTH_HZ }
    }
}

/// The data: static channels and, optionally, dynamic channels with their truth (same rate).
#[derive(Debug, Clone, Copy)]
#[non_exhaustive]
pub struct Data<'a> {
    /// Sample rate, Hz.
    pub rate_hz: f64,
    /// Static recording, one slice per gyro, deg/s.
    pub static_channels: &'a [&'a [f64]],
    /// A moving recording, one slice per gyro, deg/s.
    pub dynamic_channels: &'a [&'a [f64]],
    /// The true rate of the moving recording, deg/s.
    pub truth: &'a [f64],
}

impl<'a> Data<'a> {
    /// Static channels and a moving recording with its truth, all at `rate_hz`.
    pub fn new(
        rate_hz: f64,
        static_channels: &'a [&'a [f64]],
        dynamic_channels: &'a [&'a [f64]],
        truth: &'a [f64],
    ) -> Self {
        Self { rate_hz, static_channels, dynamic_channels, truth }
    }
}

/// Outputs of every method, for plots.
#[derive(Debug, Clone, Default)]
#[non_exhaustive]
pub struct Traces {
    /// (signal, method, static output).
    pub static_out: Vec<(Signal, FilterSpec, Vec<f64>)>,
    /// (signal, method, dynamic output).
    pub dynamic_out: Vec<(Signal, FilterSpec, Vec<f64>)>,
    /// (signal, method, the static output's Allan deviation after the burn-in, its fit).
    pub allan: Vec<(Signal, FilterSpec, Curve, Option<NoiseFit>)>,
}

/// A failure to run the comparison on these data.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CompareError {
    /// A parameter or the data's shape is wrong.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// A filter could not be built for the data, or refused them.
    #[error("{method} on the {signal} signal")]
    Filter {
        /// The method.
        method: String,
        /// single or array.
        signal: &'static str,
        /// What it said.
        source: FilterFailure,
    },
}

/// Why a filter of the comparison failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum FilterFailure {
    /// It could not be built for the data.
    #[error(transparent)]
    Build(#[from] ConfigError),
    /// It refused a sample.
    #[error(transparent)]
    Run(#[from] SampleError),
}

/// The tuned filters' models.
struct Tunings {
    single: Tuning,
    array: Tuning,
}

fn tune(setup: &Setup, data: &Data<'_>) -> Result<Tunings, CompareError> {
    let rate = data.rate_hz;
    let single_ch = [data.static_channels[setup.single]];
    // Another bandwidth changes only the rate's random walk: no second Allan fit.
    let single = Tuning::from_data(&single_ch, rate)?.with_bandwidth(setup.bandwidth_hz)?;
    let array = Tuning::from_data(data.static_channels, rate)?.with_bandwidth(setup.bandwidth_hz)?;
    Ok(Tunings { single, array })
}

/// Runs `method` over `cols` (one slice per gyro) and returns one fused output per sample,
/// leading NaN (every gyro missing at the start) held at the first output.
fn run(method: &FilterSpec, cols: &[&[f64]], tuning: &Tuning) -> Result<Vec<f64>, FilterFailure> {
    let mut out = method.build(tuning)?.process_columns(cols)?;
    hold_first(&mut out);
    Ok(out)
}

/// The moving average's window: the one with the Kalman filters' bandwidth
/// (-3 dB at 0.443 fs / M).
pub fn ma_window(setup: &Setup, rate_hz: f64) -> usize {
    window_for_bandwidth(rate_hz, setup.bandwidth_hz)
}

/// Runs the comparison. `progress` is called after each unit of work with (done, total).
pub fn compare(
    setup: &Setup,
    data: &Data<'_>,
    mut progress: impl FnMut(usize, usize),
) -> Result<(Vec<Row>, Traces), CompareError> {
    let n = data.static_channels.len();
    if n == 0 || setup.single >= n {
        return Err(ConfigError::invalid("single", format!("gyro {} of {n}", setup.single + 1)).into());
    }
    let len = data.static_channels[0].len();
    let rate = data.rate_hz;
    let burn = (setup.burn_in_s * rate) as usize;
    if len < burn + 64 || data.dynamic_channels.len() != n || data.truth.len() < burn + 64 {
        return Err(ConfigError::invalid(
            "data",
            format!("{len} static samples: too few for a {} s burn-in", setup.burn_in_s),
        )
        .into());
    }
    let tuning = tune(setup, data)?;
    let plan = AllanPlan::new(len - burn, rate, &Taus::Octave, Deviation::Oadev, TauMax::Usable)?;
    // The probe: tones over the static data's own noise.
    let single_std = metrics::std(&data.static_channels[setup.single][burn..]);
    let window = len - burn;
    let probe = Probe::new(
        rate,
        window,
        24,
        10.0 * rate / window as f64,
        metrics::PROBE_TOP * rate,
        5.0 * single_std.max(1e-6),
    );
    let tones = probe.signal(len);
    let optimal = FilterSpec::named("average");
    let jobs: Vec<(Signal, &FilterSpec)> = [Signal::Single, Signal::Array]
        .into_iter()
        .flat_map(|s| setup.methods.iter().map(move |m| (s, m)))
        .filter(|&(s, m)| !(s == Signal::Single && Some(m) == optimal.as_ref()))
        .collect();
    let mut rows = Vec::new();
    let mut traces = Traces::default();
    for (done, &(signal, method)) in jobs.iter().enumerate() {
        let (model, pick): (&Tuning, Vec<usize>) = match signal {
            Signal::Single => (&tuning.single, vec![setup.single]),
            Signal::Array => (&tuning.array, (0..n).collect()),
        };
        let err = |source| CompareError::Filter { method: method.to_string(), signal: signal.name(), source };
        let st: Vec<&[f64]> = pick.iter().map(|&i| data.static_channels[i]).collect();
        let dy: Vec<&[f64]> = pick.iter().map(|&i| data.dynamic_channels[i]).collect();
        let y = run(method, &st, model).map_err(err)?;
        let yd = run(method, &dy, model).map_err(err)?;
        // The probe over each gyro's own noise (its mean removed).
        let noisy: Vec<Vec<f64>> = st
            .iter()
            .map(|c| {
                let m = metrics::mean(c);
                c.iter().zip(&tones).map(|(v, p)| v - m + p).collect()
            })
            .collect();
        let noisy_refs: Vec<&[f64]> = noisy.iter().map(Vec::as_slice).collect();
        let yp = run(method, &noisy_refs, model).map_err(err)?;
        let response = probe.response(&yp);
        let ys = &y[burn..];
        let curve = plan.compute(ys).ok();
        let fit = curve.as_ref().and_then(|c| NoiseFit::auto(c).ok());
        let scale = |t: Term, k: f64| Term { value: t.value * k, ci_low: t.ci_low * k, ci_high: t.ci_high * k, ..t };
        let allan_below_filter = match (&fit, response.bandwidth_hz) {
            (Some(f), Some(bw)) => (f.from_m as f64 / rate) < 1.0 / (2.0 * std::f64::consts::PI * bw),
            _ => false,
        };
        let yds = &yd[burn..];
        let truth = &data.truth[burn..yd.len()];
        rows.push(Row {
            signal,
            std_dps: metrics::std(ys),
            bias_dps: metrics::mean(ys),
            arw_deg_sqrt_h: fit.as_ref().map(|f| scale(f.arw, SQRT_S_PER_H)),
            bias_instability_deg_h: fit.as_ref().map(|f| scale(f.bias_instability, S_PER_H)),
            allan_below_filter,
            rmse_dps: metrics::rmse(yds, truth),
            error_std_dps: metrics::error_std(yds, truth),
            lag_s: metrics::lag(yds, truth, rate, (2.0 * rate) as usize),
            bandwidth_hz: response.bandwidth_hz,
            delay_s: response.delay_s,
            causal: method.causal(),
            method: method.clone(),
        });
        if let Some(c) = curve {
            traces.allan.push((signal, method.clone(), c, fit));
        }
        traces.static_out.push((signal, method.clone(), y));
        traces.dynamic_out.push((signal, method.clone(), yd));
        progress(done + 1, jobs.len());
    }
    Ok((rows, traces))
}

/// The paper's Table 1 and Allan figures (MODEL.md section 6), for the paper preset.
pub mod paper {
    use super::{FilterSpec, Signal};

    /// Which of the paper's methods a spec is (by its name, defaults only).
    fn name(method: &FilterSpec) -> String {
        method.to_string()
    }

    /// The paper's 1-sigma std, deg/s, of a method on a signal (None: not reported).
    pub fn std_dps(signal: Signal, method: &FilterSpec) -> Option<f64> {
        let (single, array) = match name(method).as_str() {
            "raw" => (0.4784, 0.1723),
            "kalman" => (0.1255, 0.0735),
            "moving-average" => (0.1185, 0.0482),
            "wavelet" => (0.0877, 0.0375),
            "sage-husa" => (0.0275, 0.0066),
            _ => return None,
        };
        Some(if signal == Signal::Single { single } else { array })
    }

    /// The paper's ARW (deg/sqrt(h)) and bias instability (deg/h) before (raw) and after
    /// Sage-Husa.
    pub fn allan(signal: Signal, method: &FilterSpec) -> Option<(f64, f64)> {
        match (signal, name(method).as_str()) {
            (Signal::Single, "raw") => Some((0.70, 222.79)),
            (Signal::Single, "sage-husa") => Some((0.17, 31.61)),
            (Signal::Array, "raw") => Some((0.40, 71.11)),
            (Signal::Array, "sage-husa") => Some((0.03, 5.83)),
            _ => None,
        }
    }

    /// The paper's dynamic test: std of the error before and after Sage-Husa, deg/s.
    pub fn dynamic_error_std(method: &FilterSpec) -> Option<f64> {
        match name(method).as_str() {
            "raw" => Some(0.0385),
            "sage-husa" => Some(0.0168),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::{ArraySim, ProfileSpec, presets};

    #[test]
    fn on_the_paper_preset_every_row_is_finite_and_every_filter_helps() {
        let mut cfg = presets::paper();
        cfg.duration_s = Some(120.0);
        cfg.samples = None;
        let st = ArraySim::new(&cfg).expect("valid").generate(1);
        cfg.profile =
            Some(ProfileSpec::Sine { amplitude_dps: 20.0, frequency_hz: 0.1, phase_deg: 0.0, offset_dps: 0.0 });
        let dy = ArraySim::new(&cfg).expect("valid").generate(2);
        let (sc, dc): (Vec<Vec<f64>>, Vec<Vec<f64>>) = (0..4).map(|i| (st.column(i), dy.column(i))).unzip();
        let s: Vec<&[f64]> = sc.iter().map(Vec::as_slice).collect();
        let d: Vec<&[f64]> = dc.iter().map(Vec::as_slice).collect();
        let data = Data { rate_hz: st.rate_hz, static_channels: &s, dynamic_channels: &d, truth: &dy.truth };
        let (rows, _) = compare(&Setup::default(), &data, |_, _| {}).expect("runs");
        assert_eq!(rows.len(), 6 + 7);
        let raw = |sig| rows.iter().find(|r| r.signal == sig && r.method.to_string() == "raw").expect("raw").std_dps;
        assert!(raw(Signal::Array) < raw(Signal::Single));
        for r in &rows {
            assert!(r.std_dps.is_finite() && r.rmse_dps.is_finite() && r.delay_s.is_finite(), "{r:?}");
            if r.method.method() != "average" {
                assert!(r.std_dps < raw(r.signal), "{r:?}");
            }
        }
        // The moving average was given the Kalman filter's bandwidth: it measures so.
        let ma = rows.iter().find(|r| r.signal == Signal::Array && r.method.method() == "moving-average").expect("ma");
        let bw = ma.bandwidth_hz.expect("low-pass");
        assert!((bw - 2.0).abs() < 0.3, "{bw}");
    }
}
