//! The engine in the CLI's vocabulary: `allan`, `simulate`, `calibrate`, `denoise`, each the
//! same code path as its subcommand (the Allan report and the model file are built by
//! gyroarray-io, as the CLI builds them), so that the results are the CLI's.

use gyroarray::ConfigError;
use gyroarray::allan::{AllanPlan, Deviation, TauMax, Taus};
use gyroarray::filter::{
    AdaptiveKalman, Average, Calibration, DEFAULT_BANDWIDTH_HZ, Filter, FilterSpec, KalmanModel, SampleError, Tuning,
    hold_first,
};
use gyroarray::fusion::Weights;
use gyroarray::sim::{ArraySim, ProfileSpec, SimConfig};
use gyroarray_io::{ChannelAnalysis, IoError, Model};
use numpy::{PyArray1, PyArray2, PyArrayDyn, PyArrayMethods};
use pyo3::exceptions::{PyOSError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use std::path::Path;

fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// A construction error, the parameter named as the Python keyword (`r_update`).
fn config_error(e: &ConfigError) -> PyErr {
    match e {
        ConfigError::TooShort { .. } => PyValueError::new_err(format!("the data: {}", e.why())),
        _ => PyValueError::new_err(format!("{}: {}", e.field().replace('-', "_"), e.why())),
    }
}

fn io_error(e: IoError) -> PyErr {
    match e {
        IoError::Io { .. } => PyOSError::new_err(e.to_string()),
        _ => PyValueError::new_err(e.to_string()),
    }
}

/// The columns of a 1-D array (one channel) or a 2-D array (samples x channels), as float64.
fn columns(data: &Bound<'_, PyAny>) -> PyResult<Vec<Vec<f64>>> {
    let np = data.py().import("numpy")?;
    let arr = np.call_method1("asarray", (data, "float64"))?;
    let arr = arr.cast_into::<PyArrayDyn<f64>>().map_err(|_| PyTypeError::new_err("expected an array of numbers"))?;
    let view = arr.readonly();
    let a = view.as_array();
    match a.ndim() {
        1 => Ok(vec![a.iter().copied().collect()]),
        2 => {
            Ok((0..a.shape()[1]).map(|c| a.index_axis(numpy::ndarray::Axis(1), c).iter().copied().collect()).collect())
        }
        n => Err(PyValueError::new_err(format!(
            "expected a 1-D array (one channel) or a 2-D array (samples x channels), got {n} dimensions"
        ))),
    }
}

fn check_rate(rate: f64) -> PyResult<()> {
    if rate.is_finite() && rate > 0.0 {
        Ok(())
    } else {
        Err(PyValueError::new_err(format!("rate: a sample rate > 0 Hz expected, got {rate}")))
    }
}

/// `taus`: a grid name as the CLI's `--taus` (`octave`, `decade`, `all`, `per-decade:N`) or
/// seconds.
fn taus_of(taus: &Bound<'_, PyAny>) -> PyResult<Taus> {
    if let Ok(s) = taus.extract::<String>() {
        return s.parse().map_err(|e: ConfigError| config_error(&e));
    }
    let v: Vec<f64> = taus.extract().map_err(|_| {
        PyTypeError::new_err("taus: expected octave, decade, all, per-decade:N or a sequence of seconds")
    })?;
    Ok(Taus::Seconds(v))
}

fn tau_max_of(tau_max: &Bound<'_, PyAny>) -> PyResult<TauMax> {
    if let Ok(s) = tau_max.extract::<String>() {
        return s.parse().map_err(|e: ConfigError| config_error(&e));
    }
    let t: f64 = tau_max.extract().map_err(|_| PyTypeError::new_err("tau_max: expected usable, full or seconds"))?;
    Ok(TauMax::Seconds(t))
}

/// The Allan report's channels as JSON text (a list), one per column, named `names`.
#[pyfunction]
#[pyo3(signature = (data, rate, taus, deviation, ci, tau_max, fit_tau_min, names))]
#[allow(clippy::too_many_arguments)]
pub fn allan_json(
    py: Python<'_>,
    data: &Bound<'_, PyAny>,
    rate: f64,
    taus: &Bound<'_, PyAny>,
    deviation: &str,
    ci: f64,
    tau_max: &Bound<'_, PyAny>,
    fit_tau_min: Option<f64>,
    names: Vec<String>,
) -> PyResult<String> {
    check_rate(rate)?;
    let dev = Deviation::from_name(deviation).ok_or_else(|| {
        PyValueError::new_err(format!("deviation: one of oadev, adev, mdev, ohdev; got `{deviation}`"))
    })?;
    let (taus, tau_max) = (taus_of(taus)?, tau_max_of(tau_max)?);
    let channels = columns(data)?;
    if names.len() != channels.len() {
        return Err(PyValueError::new_err(format!("names: {} names for {} channels", names.len(), channels.len())));
    }
    let len = channels[0].len();
    let plan = AllanPlan::new(len, rate, &taus, dev, tau_max)
        .and_then(|p| p.with_ci_level(ci))
        .map_err(|e| config_error(&e))?;
    let curves = py
        .detach(|| plan.compute_many_owned(channels))
        .map_err(|(c, e)| PyValueError::new_err(format!("channel {} (`{}`): {e}", c, names[c])))?;
    let an: Vec<ChannelAnalysis> =
        names.into_iter().zip(curves).map(|(n, c)| ChannelAnalysis::new(n, c, fit_tau_min, rate)).collect();
    let json: Vec<_> = an.iter().map(ChannelAnalysis::to_json).collect();
    serde_json::to_string(&json).map_err(value_error)
}

/// A simulation config from a TOML file's path or from a dict's JSON text.
fn sim_config(path: Option<&str>, json: Option<&str>) -> PyResult<SimConfig> {
    if let Some(p) = path {
        return gyroarray_io::load_sim_config(Path::new(p)).map_err(io_error);
    }
    let Some(text) = json else { return Ok(SimConfig::default()) };
    let mut cfg: SimConfig = serde_json::from_str(text).map_err(|e| PyValueError::new_err(format!("config: {e}")))?;
    if let Some(ProfileSpec::Csv { path }) = &cfg.profile {
        cfg.profile =
            Some(ProfileSpec::Table { points: gyroarray_io::read_profile_csv(Path::new(path)).map_err(io_error)? });
    }
    Ok(cfg)
}

/// (time_s, gyros (samples x N), truth, rate_hz) of the simulation the arguments describe: the config
/// (a TOML path or a dict), its preset, the keywords over both, as `gyroarray simulate`.
#[pyfunction]
#[pyo3(signature = (preset, seed, duration, samples, profile, config_path, config_json, rate, gyros))]
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
pub fn simulate<'py>(
    py: Python<'py>,
    preset: Option<String>,
    seed: Option<u64>,
    duration: Option<f64>,
    samples: Option<u64>,
    profile: Option<&str>,
    config_path: Option<&str>,
    config_json: Option<&str>,
    rate: Option<f64>,
    gyros: Option<u64>,
) -> PyResult<(Bound<'py, PyArray1<f64>>, Bound<'py, PyArray2<f64>>, Bound<'py, PyArray1<f64>>, f64)> {
    let mut cfg = sim_config(config_path, config_json)?;
    if config_path.is_none() && config_json.is_none() && preset.is_none() {
        cfg.preset = Some("paper".into());
    }
    let mut flags = SimConfig::default();
    flags.preset = preset;
    flags.rate_hz = rate;
    flags.duration_s = duration;
    flags.samples = samples;
    flags.gyros = gyros;
    flags.seed = seed;
    flags.profile = profile.map(gyroarray_io::parse_profile_spec).transpose().map_err(|e| match e {
        gyroarray_io::ProfileSpecError::File(e) => io_error(e),
        e => PyValueError::new_err(format!("profile: {e}")),
    })?;
    let cfg = cfg.merge(&flags);
    let sim = ArraySim::new(&cfg).map_err(|e| config_error(&e))?;
    let (n, count) = (sim.gyro_count(), usize::try_from(sim.samples()).map_err(value_error)?);
    let (rates, truth) = py.detach(|| {
        let mut rates = vec![0.0; count * n];
        let mut truth = vec![0.0; count];
        let mut run = sim.run();
        let mut done = 0;
        while done < count {
            let k = run.fill(&mut rates[done * n..], &mut truth[done..]);
            if k == 0 {
                break;
            }
            done += k;
        }
        (rates, truth)
    });
    let hz = sim.rate_hz();
    let time: Vec<f64> = (0..count as u64).map(|k| k as f64 / hz).collect();
    let gyros = PyArray1::from_vec(py, rates).reshape([count, n])?;
    Ok((PyArray1::from_vec(py, time), gyros, PyArray1::from_vec(py, truth), hz))
}

/// The `gyroarray.model/1` text of a recording at rest, as `gyroarray calibrate`.
#[pyfunction]
#[pyo3(signature = (data, rate, names, sensor_bandwidth, bandwidth, source))]
pub fn calibrate_json(
    py: Python<'_>,
    data: &Bound<'_, PyAny>,
    rate: f64,
    names: Vec<String>,
    sensor_bandwidth: Option<f64>,
    bandwidth: f64,
    source: &str,
) -> PyResult<String> {
    check_rate(rate)?;
    let channels = columns(data)?;
    if names.len() != channels.len() {
        return Err(PyValueError::new_err(format!("names: {} names for {} gyros", names.len(), channels.len())));
    }
    let (a, b) = gyroarray_io::longest_complete(&channels, &[]);
    let refs: Vec<&[f64]> = channels.iter().map(|c| &c[a..b]).collect();
    let cal = py
        .detach(|| Calibration::from_data(&refs, rate, sensor_bandwidth))
        .map_err(|e| PyValueError::new_err(format!("cannot calibrate: {}", e)))?;
    let ladder = AdaptiveKalman::new(&cal, bandwidth, true)
        .map_err(|e| PyValueError::new_err(format!("bandwidth: {}", e.why())))?
        .ladder()
        .clone();
    let paper = KalmanModel::from_calibration(&cal, None, &[]).map_err(|e| config_error(&e))?;
    let note = format!("{source}: samples {a}..{b} ({:.3} s to {:.3} s)", a as f64 / rate, b as f64 / rate);
    gyroarray_io::calibration_to_json(&cal, &names, &note, &ladder, bandwidth, (DEFAULT_BANDWIDTH_HZ, &paper))
        .map_err(io_error)
}

fn sample_error(e: SampleError) -> PyErr {
    match e.source {
        gyroarray::filter::FilterError::Unfit(c) => config_error(&c),
        other => PyValueError::new_err(format!("sample {}: {other}", e.index + 1)),
    }
}

/// The array's weighted average, a missing gyro (NaN) left out, a sample with none held.
fn fused(w: Weights, cols: &[&[f64]]) -> PyResult<Vec<f64>> {
    let mut y = vec![0.0; cols[0].len()];
    gyroarray::filter::Denoiser::process_into(&mut Average::new(w), cols, &mut y).map_err(sample_error)?;
    hold_first(&mut y).ok_or_else(|| PyValueError::new_err("every sample is missing (NaN)"))?;
    Ok(y)
}

/// Runs what `spec` builds for `tuning` over `cols`.
fn run(spec: &FilterSpec, tuning: &Tuning, cols: &[&[f64]]) -> PyResult<Vec<f64>> {
    let mut f = spec.build(tuning).map_err(|e| config_error(&e))?;
    let mut out = vec![0.0; cols[0].len()];
    if let Filter::Causal(c) = &mut f {
        c.reset();
    }
    f.process_into(cols, &mut out).map_err(sample_error)?;
    Ok(out)
}

/// The one-signal smoother of `spec` over `x` (the fused array, or a column).
fn offline_one(spec: &FilterSpec, x: &[f64], rate: f64, bandwidth: Option<f64>) -> PyResult<Vec<f64>> {
    run(spec, &one_gyro(rate, bandwidth)?, &[x])
}

/// The tuning of one signal at `rate`, its bandwidth when given (the moving average's window
/// when none is).
fn one_gyro(rate: f64, bandwidth: Option<f64>) -> PyResult<Tuning> {
    let mut t = Tuning::new(1).and_then(|t| t.with_rate(rate)).map_err(|e| config_error(&e))?;
    if let Some(b) = bandwidth {
        t = t.with_bandwidth(b).map_err(|e| config_error(&e))?;
    }
    Ok(t)
}

/// The tuning of `spec` for the array `cols`: a model's (JSON text, either kind), or one
/// calibrated on the longest complete stretch of the data; bandwidth and q_omega over it.
fn tuning(
    spec: &FilterSpec,
    cols: &[Vec<f64>],
    rate: f64,
    model: Option<&str>,
    bandwidth: Option<f64>,
    q_omega: Option<f64>,
) -> PyResult<Tuning> {
    let n = cols.len();
    let mut t = if !spec.needs_model(n) {
        Tuning::new(n).map_err(|e| config_error(&e))?
    } else if let Some(text) = model {
        let m = gyroarray_io::parse_model(text, Path::new("model")).map_err(io_error)?;
        if m.gyros() != n {
            return Err(PyValueError::new_err(format!("model: for {} gyros, the data has {n} columns", m.gyros())));
        }
        match m {
            Model::Matrices(m) => Tuning::from_model(m),
            Model::Calibration(cal, _) => {
                if (cal.rate_hz / rate - 1.0).abs() > 0.01 {
                    return Err(PyValueError::new_err(format!(
                        "model: calibrated at {} Hz, the data is at {rate} Hz",
                        cal.rate_hz
                    )));
                }
                Tuning::from_calibration(cal).map_err(|e| config_error(&e))?
            }
        }
    } else {
        let (a, b) = gyroarray_io::longest_complete(cols, &[]);
        let refs: Vec<&[f64]> = cols.iter().map(|c| &c[a..b]).collect();
        Tuning::from_data(&refs, rate).map_err(|e| {
            PyValueError::new_err(format!(
                "cannot tune the filter from the data: {e}; calibrate on a recording at rest and pass its model"
            ))
        })?
    };
    t = t.with_rate(rate).map_err(|e| config_error(&e))?;
    if let Some(q) = q_omega {
        t = t.with_q_omega(q).map_err(|e| config_error(&e))?;
    }
    if let Some(b) = bandwidth {
        t = t.with_bandwidth(b).map_err(|e| config_error(&e))?;
    }
    Ok(t)
}

/// The fused rate (or with `each` every column filtered on its own, samples x N) of
/// `method` with `options` (the CLI's flags by name, values as text), as `gyroarray denoise`.
#[pyfunction]
#[pyo3(signature = (data, rate, method, model, options, bandwidth, q_omega, each))]
#[allow(clippy::too_many_arguments)]
pub fn denoise<'py>(
    py: Python<'py>,
    data: &Bound<'py, PyAny>,
    rate: f64,
    method: &str,
    model: Option<&str>,
    options: Vec<(String, String)>,
    bandwidth: Option<f64>,
    q_omega: Option<f64>,
    each: bool,
) -> PyResult<Bound<'py, PyAny>> {
    check_rate(rate)?;
    let mut spec = FilterSpec::named(method).filter(|_| method != "raw").ok_or_else(|| {
        PyValueError::new_err(format!(
            "method: one of average, kalman, sage-husa, moving-average, wavelet, kalman-paper, sage-husa-paper; got `{method}`"
        ))
    })?;
    for (k, v) in &options {
        if !spec.has_parameter(k) {
            return Err(PyValueError::new_err(format!("{}: not a parameter of {method}", k.replace('-', "_"))));
        }
        spec.set(k, v).map_err(|e| config_error(&e))?;
    }
    if each && !matches!(spec.method(), "moving-average" | "wavelet") {
        return Err(PyValueError::new_err("each: filters each column with moving-average or wavelet only"));
    }
    let cols = columns(data)?;
    if cols[0].is_empty() {
        return Err(PyValueError::new_err("the data: no samples"));
    }
    if each {
        let outs = py.detach(|| -> PyResult<Vec<Vec<f64>>> {
            cols.iter()
                .map(|c| {
                    if spec.causal() {
                        run(&spec, &one_gyro(rate, bandwidth)?, &[c])
                    } else {
                        offline_one(&spec, &fused(Weights::equal(1).map_err(value_error)?, &[c])?, rate, bandwidth)
                    }
                })
                .collect()
        })?;
        let len = outs[0].len();
        let flat: Vec<f64> = (0..len).flat_map(|k| outs.iter().map(move |o| o[k])).collect();
        return Ok(PyArray1::from_vec(py, flat).reshape([len, outs.len()])?.into_any());
    }
    let tuning = tuning(&spec, &cols, rate, model, bandwidth, q_omega)?;
    let y = py.detach(|| {
        let refs: Vec<&[f64]> = cols.iter().map(Vec::as_slice).collect();
        match spec.weights() {
            // The smoothers of one signal: the array fused first, then smoothed.
            Some(w) if !spec.causal() => {
                let w = tuning.weights(w).map_err(|e| config_error(&e))?;
                offline_one(&spec, &fused(w, &refs)?, rate, bandwidth)
            }
            _ => run(&spec, &tuning, &refs),
        }
    })?;
    Ok(PyArray1::from_vec(py, y).into_any())
}
