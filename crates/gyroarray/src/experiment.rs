//! The paper's experiment, end to end and honest: every method on the single gyro and on the
//! array, at rest (std, bias, Allan terms), in motion (error against a known truth, lag, on
//! every moving test given: the paper's sine, a broadband motion, a recording), and what each
//! filter costs (its measured -3 dB bandwidth and delay, at rest and in motion), side by side.
//!
//! The filters are tuned once, from the static data (as a user calibrates at rest) or from a
//! calibration given, and run unchanged on the moving data and on the bandwidth probes. A probe
//! is a multi-tone signal (tones from about 10 cycles per record to 0.45 fs, Schroeder phases)
//! added to the static data's own noise, through the same `step` path as the data: a small one
//! (well inside the noise, so adaptive filters stay at rest) measures the bandwidth at rest, as
//! the difference between the outputs with and without it (the noise cancels, exactly for a
//! linear filter); a large one (5 times the single gyro's std per tone) the bandwidth in motion.

use crate::ConfigError;
use crate::allan::{AllanPlan, Curve, Deviation, NoiseFit, TauMax, Taus, Term};
use crate::filter::{
    Calibration, DEFAULT_REST_BANDWIDTH_HZ, FilterSpec, SampleError, Tuning, hold_first, window_for_bandwidth,
};
use crate::metrics::{self, Probe, Response};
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

/// One method's error on one moving test.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Moving {
    /// The test's name.
    pub test: String,
    /// RMSE against the truth, deg/s.
    pub rmse_dps: f64,
    /// Std of the error against the truth, deg/s.
    pub error_std_dps: f64,
    /// Delay of the output behind the truth, s.
    pub lag_s: f64,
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
    /// The error on each moving test, in the order given.
    pub moving: Vec<Moving>,
    /// Measured -3 dB bandwidth at rest (the small probe), Hz (None: above the highest tone).
    pub bandwidth_hz: Option<f64>,
    /// Measured delay at rest (the small probe's phase slope well inside the pass band), s.
    pub delay_s: f64,
    /// Measured -3 dB bandwidth in motion (the large probe), Hz.
    pub bandwidth_motion_hz: Option<f64>,
    /// Measured delay in motion, s.
    pub delay_motion_s: f64,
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
    /// The bandwidth every filter without one of its own is given, Hz (None: each method's
    /// default: the paper's Kalman filter 2 Hz, the adaptive filters rest at 0.5 Hz, the
    /// moving average's window at 0.5 Hz).
    pub bandwidth_hz: Option<f64>,
    /// The filters' calibration (None: calibrated from the static data).
    pub calibration: Option<Calibration>,
}

impl Default for Setup {
    fn default() -> Self {
        Self { methods: FilterSpec::all(), single: 0, burn_in_s: 2.0, bandwidth_hz: None, calibration: None }
    }
}

/// A moving test: channels (one slice per gyro, the static data's rate) and their true rate.
#[derive(Debug, Clone, Copy)]
#[non_exhaustive]
pub struct MovingData<'a> {
    /// Its name in reports.
    pub name: &'a str,
    /// The gyros' outputs, deg/s.
    pub channels: &'a [&'a [f64]],
    /// The true rate, deg/s.
    pub truth: &'a [f64],
}

impl<'a> MovingData<'a> {
    /// A moving test named `name`.
    pub fn new(name: &'a str, channels: &'a [&'a [f64]], truth: &'a [f64]) -> Self {
        Self { name, channels, truth }
    }
}

/// The data: static channels and the moving tests (same rate, same gyros).
#[derive(Debug, Clone)]
#[non_exhaustive]
pub struct Data<'a> {
    /// Sample rate, Hz.
    pub rate_hz: f64,
    /// Static recording, one slice per gyro, deg/s.
    pub static_channels: &'a [&'a [f64]],
    /// The moving tests.
    pub moving: Vec<MovingData<'a>>,
    /// Each gyro's first-order low-pass between the true rate and its samples, -3 dB Hz (0 or
    /// empty: none): the bandwidth probes pass through it, so a bandwidth is the virtual gyro's
    /// against the true rate, the sensor's own roll-off included.
    pub sensor_hz: Vec<f64>,
}

impl<'a> Data<'a> {
    /// Static channels and the moving tests, all at `rate_hz`, with no sensor low-pass.
    pub fn new(rate_hz: f64, static_channels: &'a [&'a [f64]], moving: Vec<MovingData<'a>>) -> Self {
        Self { rate_hz, static_channels, moving, sensor_hz: Vec::new() }
    }

    /// The same with each gyro's sensor low-pass, -3 dB Hz (one value: every gyro's).
    pub fn with_sensor(mut self, sensor_hz: Vec<f64>) -> Self {
        self.sensor_hz = sensor_hz;
        self
    }

    fn sensor(&self, gyro: usize) -> f64 {
        match self.sensor_hz.as_slice() {
            [] => 0.0,
            [one] => *one,
            all => all.get(gyro).copied().unwrap_or(0.0),
        }
    }
}

/// The true rate `w` as a first-order sensor low-pass of -3 dB bandwidth `bandwidth_hz` (0:
/// none) sampled at `rate_hz` sees it, y_k = y_(k-1) + a (w_k - y_(k-1)), a = 1 - e^(-2 pi B /
/// fs), starting at w_0 (the simulator's sensor).
pub fn through_sensor(w: &[f64], bandwidth_hz: f64, rate_hz: f64) -> Vec<f64> {
    if bandwidth_hz.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
        return w.to_vec();
    }
    let a = -(-2.0 * std::f64::consts::PI * bandwidth_hz / rate_hz).exp_m1();
    let mut y = w.first().copied().unwrap_or(0.0);
    w.iter()
        .map(|&v| {
            y += a * (v - y);
            y
        })
        .collect()
}

/// Outputs of every method, for plots.
#[derive(Debug, Clone, Default)]
#[non_exhaustive]
pub struct Traces {
    /// (signal, method, static output).
    pub static_out: Vec<(Signal, FilterSpec, Vec<f64>)>,
    /// (signal, method, moving test index, its output).
    pub moving_out: Vec<(Signal, FilterSpec, usize, Vec<f64>)>,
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
    let tuned = |t: Tuning| match setup.bandwidth_hz {
        Some(b) => t.with_bandwidth(b),
        None => Ok(t),
    };
    let (single, array) = match &setup.calibration {
        Some(cal) => (Tuning::from_calibration(cal.gyro(setup.single)?)?, Tuning::from_calibration(cal.clone())?),
        None => (
            Tuning::from_data(&[data.static_channels[setup.single]], rate)?,
            Tuning::from_data(data.static_channels, rate)?,
        ),
    };
    Ok(Tunings { single: tuned(single)?, array: tuned(array)? })
}

/// Runs `method` over `cols` (one slice per gyro) and returns one fused output per sample,
/// leading NaN (every gyro missing at the start) held at the first output.
fn run(method: &FilterSpec, cols: &[&[f64]], tuning: &Tuning) -> Result<Vec<f64>, FilterFailure> {
    let mut out = method.build(tuning)?.process_columns(cols)?;
    hold_first(&mut out);
    Ok(out)
}

/// The output on the static data with each gyro's mean removed (the probes' baseline).
fn measure_quiet(method: &FilterSpec, st: &[&[f64]], tuning: &Tuning) -> Result<Vec<f64>, FilterFailure> {
    let centred: Vec<Vec<f64>> = st
        .iter()
        .map(|c| {
            let m = metrics::mean(c);
            c.iter().map(|v| v - m).collect()
        })
        .collect();
    let refs: Vec<&[f64]> = centred.iter().map(Vec::as_slice).collect();
    run(method, &refs, tuning)
}

/// The moving average's window: the one with the setup's bandwidth, or the adaptive filters'
/// rest bandwidth (-3 dB at 0.443 fs / M).
pub fn ma_window(setup: &Setup, rate_hz: f64) -> usize {
    window_for_bandwidth(rate_hz, setup.bandwidth_hz.unwrap_or(DEFAULT_REST_BANDWIDTH_HZ))
}

/// The small probe's amplitude per tone, as a fraction of the single gyro's std: well inside
/// the noise, so that an adaptive filter stays at rest.
pub const REST_PROBE: f64 = 0.05;
/// The large probe's amplitude per tone, in the single gyro's stds: motion.
pub const MOTION_PROBE: f64 = 5.0;

/// One job's row and traces.
type JobOut = (Row, Traces);

/// Runs the comparison. `progress` is called after each unit of work with (done, total).
pub fn compare(
    setup: &Setup,
    data: &Data<'_>,
    mut progress: impl FnMut(usize, usize) + Send,
) -> Result<(Vec<Row>, Traces), CompareError> {
    let n = data.static_channels.len();
    if n == 0 || setup.single >= n {
        return Err(ConfigError::invalid("single", format!("gyro {} of {n}", setup.single + 1)).into());
    }
    let len = data.static_channels[0].len();
    let rate = data.rate_hz;
    let burn = (setup.burn_in_s * rate) as usize;
    if len < burn + 64 {
        return Err(ConfigError::invalid(
            "data",
            format!("{len} static samples: too few for a {} s burn-in", setup.burn_in_s),
        )
        .into());
    }
    for m in &data.moving {
        if m.channels.len() != n || m.channels.iter().any(|c| c.len() != m.truth.len()) || m.truth.len() < burn + 64 {
            return Err(ConfigError::invalid(
                "data",
                format!("the moving test `{}` needs {n} channels of its truth's length, more than the burn-in", m.name),
            )
            .into());
        }
    }
    let tuning = tune(setup, data)?;
    let plan = AllanPlan::new(len - burn, rate, &Taus::Octave, Deviation::Oadev, TauMax::Usable)?;
    // The probes: tones over the static data's own noise.
    let single_std = metrics::std(&data.static_channels[setup.single][burn..]).max(1e-6);
    let window = len - burn;
    let probe = |amplitude: f64| {
        Probe::new(rate, window, 24, 10.0 * rate / window as f64, metrics::PROBE_TOP * rate, amplitude * single_std)
    };
    let (rest_probe, motion_probe) = (probe(REST_PROBE), probe(MOTION_PROBE));
    let (rest_tones, motion_tones) = (rest_probe.signal(len), motion_probe.signal(len));
    // What each output is measured against, on every core, before the jobs share the probes.
    rest_probe.prepare(len);
    motion_probe.prepare(len);
    // Each gyro sees the tones through its sensor.
    let seen =
        |tones: &[f64]| -> Vec<Vec<f64>> { (0..n).map(|i| through_sensor(tones, data.sensor(i), rate)).collect() };
    let (rest_seen, motion_seen) = (seen(&rest_tones), seen(&motion_tones));
    let optimal = FilterSpec::named("average");
    let jobs: Vec<(Signal, &FilterSpec)> = [Signal::Single, Signal::Array]
        .into_iter()
        .flat_map(|s| setup.methods.iter().map(move |m| (s, m)))
        .filter(|&(s, m)| !(s == Signal::Single && Some(m) == optimal.as_ref()))
        .collect();
    // The jobs run in parallel, each on its own (the filters are deterministic), and their
    // results are put together in the jobs' order: the same rows as one after the other.
    let done = std::sync::atomic::AtomicUsize::new(0);
    let progress = std::sync::Mutex::new(&mut progress);
    let one = |&(signal, method): &(Signal, &FilterSpec)| -> Result<JobOut, CompareError> {
        let mut traces = Traces::default();
        let (model, pick): (&Tuning, Vec<usize>) = match signal {
            Signal::Single => (&tuning.single, vec![setup.single]),
            Signal::Array => (&tuning.array, (0..n).collect()),
        };
        let err = |source| CompareError::Filter { method: method.to_string(), signal: signal.name(), source };
        let st: Vec<&[f64]> = pick.iter().map(|&i| data.static_channels[i]).collect();
        let y = run(method, &st, model).map_err(err)?;
        // A probe over each gyro's own noise (its mean removed); at rest, the output without the
        // probe subtracted.
        let measure = |probe: &Probe, tones: &[Vec<f64>], quiet: Option<&[f64]>| -> Result<Response, CompareError> {
            let with = |probe_on: bool| -> Result<Vec<f64>, CompareError> {
                let noisy: Vec<Vec<f64>> = st
                    .iter()
                    .zip(&pick)
                    .map(|(c, &i)| {
                        let m = metrics::mean(c);
                        c.iter().zip(&tones[i]).map(|(v, p)| v - m + if probe_on { *p } else { 0.0 }).collect()
                    })
                    .collect();
                let refs: Vec<&[f64]> = noisy.iter().map(Vec::as_slice).collect();
                run(method, &refs, model).map_err(err)
            };
            let mut y = with(true)?;
            if let Some(q) = quiet {
                y.iter_mut().zip(q).for_each(|(a, b)| *a -= b);
            }
            Ok(probe.response(&y))
        };
        let quiet = measure_quiet(method, &st, model).map_err(err)?;
        let at_rest = measure(&rest_probe, &rest_seen, Some(&quiet))?;
        let in_motion = measure(&motion_probe, &motion_seen, None)?;
        let mut moving = Vec::with_capacity(data.moving.len());
        for (t, m) in data.moving.iter().enumerate() {
            let cols: Vec<&[f64]> = pick.iter().map(|&i| m.channels[i]).collect();
            let yd = run(method, &cols, model).map_err(err)?;
            let (yds, truth) = (&yd[burn..], &m.truth[burn..]);
            moving.push(Moving {
                test: m.name.to_string(),
                rmse_dps: metrics::rmse(yds, truth),
                error_std_dps: metrics::error_std(yds, truth),
                lag_s: metrics::lag(yds, truth, rate, (2.0 * rate) as usize),
            });
            traces.moving_out.push((signal, method.clone(), t, yd));
        }
        let ys = &y[burn..];
        let curve = plan.compute(ys).ok();
        let fit = curve.as_ref().and_then(|c| NoiseFit::auto(c).ok());
        let scale = |t: Term, k: f64| Term { value: t.value * k, ci_low: t.ci_low * k, ci_high: t.ci_high * k, ..t };
        let allan_below_filter = match (&fit, at_rest.bandwidth_hz) {
            (Some(f), Some(bw)) => (f.from_m as f64 / rate) < 1.0 / (2.0 * std::f64::consts::PI * bw),
            _ => false,
        };
        let row = Row {
            signal,
            std_dps: metrics::std(ys),
            bias_dps: metrics::mean(ys),
            arw_deg_sqrt_h: fit.as_ref().map(|f| scale(f.arw, SQRT_S_PER_H)),
            bias_instability_deg_h: fit.as_ref().map(|f| scale(f.bias_instability, S_PER_H)),
            allan_below_filter,
            moving,
            bandwidth_hz: at_rest.bandwidth_hz,
            delay_s: at_rest.delay_s,
            bandwidth_motion_hz: in_motion.bandwidth_hz,
            delay_motion_s: in_motion.delay_s,
            causal: method.causal(),
            method: method.clone(),
        };
        if let Some(c) = curve {
            traces.allan.push((signal, method.clone(), c, fit));
        }
        traces.static_out.push((signal, method.clone(), y));
        let finished = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
        if let Ok(mut p) = progress.lock() {
            (*p)(finished, jobs.len());
        }
        Ok((row, traces))
    };
    use rayon::prelude::*;
    let outs: Vec<Result<JobOut, CompareError>> = jobs.par_iter().map(one).collect();
    let mut rows = Vec::with_capacity(outs.len());
    let mut traces = Traces::default();
    for out in outs {
        let (row, t) = out?;
        rows.push(row);
        traces.allan.extend(t.allan);
        traces.moving_out.extend(t.moving_out);
        traces.static_out.extend(t.static_out);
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

    /// The paper's 1-sigma std, deg/s, of a method on a signal (None: not reported). The
    /// paper's Kalman and Sage-Husa figures are those of its own filters, `kalman-paper` and
    /// `sage-husa-paper` (the rate a random walk, no sensor model), not of the adaptive
    /// defaults `kalman` and `sage-husa`.
    pub fn std_dps(signal: Signal, method: &FilterSpec) -> Option<f64> {
        let (single, array) = match name(method).as_str() {
            "raw" => (0.4784, 0.1723),
            "kalman-paper" => (0.1255, 0.0735),
            "moving-average" => (0.1185, 0.0482),
            "wavelet" => (0.0877, 0.0375),
            "sage-husa-paper" => (0.0275, 0.0066),
            _ => return None,
        };
        Some(if signal == Signal::Single { single } else { array })
    }

    /// The paper's ARW (deg/sqrt(h)) and bias instability (deg/h) before (raw) and after
    /// Sage-Husa.
    pub fn allan(signal: Signal, method: &FilterSpec) -> Option<(f64, f64)> {
        match (signal, name(method).as_str()) {
            (Signal::Single, "raw") => Some((0.70, 222.79)),
            (Signal::Single, "sage-husa-paper") => Some((0.17, 31.61)),
            (Signal::Array, "raw") => Some((0.40, 71.11)),
            (Signal::Array, "sage-husa-paper") => Some((0.03, 5.83)),
            _ => None,
        }
    }

    /// The paper's dynamic test: std of the error before and after Sage-Husa, deg/s.
    pub fn dynamic_error_std(method: &FilterSpec) -> Option<f64> {
        match name(method).as_str() {
            "raw" => Some(0.0385),
            "sage-husa-paper" => Some(0.0168),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::{ArraySim, ProfileSpec, presets};

    #[test]
    fn on_the_paper_preset_every_row_is_finite_and_the_filters_help_at_rest_and_in_motion() {
        let mut cfg = presets::paper();
        cfg.duration_s = Some(120.0);
        cfg.samples = None;
        let st = ArraySim::new(&cfg).expect("valid").generate(1);
        cfg.profile =
            Some(ProfileSpec::Sine { amplitude_dps: 20.0, frequency_hz: 0.1, phase_deg: 0.0, offset_dps: 0.0 });
        let dy = ArraySim::new(&cfg).expect("valid").generate(2);
        let (sc, dc): (Vec<Vec<f64>>, Vec<Vec<f64>>) = (st.columns(), dy.columns());
        let s: Vec<&[f64]> = sc.iter().map(Vec::as_slice).collect();
        let d: Vec<&[f64]> = dc.iter().map(Vec::as_slice).collect();
        let data = Data::new(st.rate_hz, &s, vec![MovingData::new("sine", &d, &dy.truth)]);
        let (rows, _) = compare(&Setup::default(), &data, |_, _| {}).expect("runs");
        assert_eq!(rows.len(), 8 + 9);
        let find = |sig, name: &str| rows.iter().find(|r| r.signal == sig && r.method.to_string() == name).expect(name);
        let raw = |sig| find(sig, "raw");
        assert!(raw(Signal::Array).std_dps < raw(Signal::Single).std_dps);
        for r in &rows {
            assert!(r.std_dps.is_finite() && r.moving[0].rmse_dps.is_finite() && r.delay_s.is_finite(), "{r:?}");
            if r.method.method() != "average" {
                assert!(r.std_dps < raw(r.signal).std_dps, "{r:?}");
            }
        }
        // The adaptive filters: below raw at rest and on the sine; narrow at rest, open in motion.
        for sig in [Signal::Single, Signal::Array] {
            for name in ["kalman", "sage-husa"] {
                let r = find(sig, name);
                assert!(r.moving[0].rmse_dps < raw(sig).moving[0].rmse_dps, "{r:?}");
                let (rest, motion) = (r.bandwidth_hz.expect("a low-pass at rest"), r.bandwidth_motion_hz);
                assert!(rest < 1.0 && motion.is_none_or(|m| m > 10.0 * rest), "{name}: {rest} {motion:?}");
            }
        }
        // The moving average was given the adaptive filters' rest bandwidth: it measures so.
        let ma = find(Signal::Array, "moving-average");
        let bw = ma.bandwidth_hz.expect("low-pass");
        assert!((bw - 0.5).abs() < 0.1, "{bw}");
    }
}
