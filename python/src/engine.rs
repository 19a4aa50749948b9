//! The engine in the CLI's vocabulary: `allan`, `simulate`, `calibrate`, `denoise`, each the
//! same code path as its subcommand (the Allan report and the model file are built by
//! gyroarray-io, as the CLI builds them), so that the results are the CLI's.

use crate::recording::PyRecording;
use gyroarray::ConfigError;
use gyroarray::allan::{Deviation, TauMax, Taus};
use gyroarray::filter::{FilterError, FilterSpec, METHODS};
use gyroarray::sim::{ArraySim, ProfileSpec, SimConfig};
use gyroarray_io::compare::CompareJobError;
use gyroarray_io::pipeline::{self, AllanJob, AllanJobError, CalibrateError, Denoise, JobError};
use gyroarray_io::{ChannelAnalysis, IoError, Recording};
use numpy::{PyArray1, PyArray2, PyArrayDyn, PyArrayMethods};
use pyo3::exceptions::{PyOSError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use std::borrow::Cow;
use std::path::{Path, PathBuf};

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

pub(crate) fn io_error(e: IoError) -> PyErr {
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

/// The Allan report's channels as JSON text (a list), one per column: of `data`, an array at
/// `rate` with columns named `names`, or a `Recording` (its stretches between gaps and
/// missing samples pooled, as `gyroarray allan` does).
#[pyfunction]
#[pyo3(signature = (data, rate, taus, deviation, ci, tau_max, fit_tau_min, names))]
#[allow(clippy::too_many_arguments)]
pub fn allan_json(
    py: Python<'_>,
    data: &Bound<'_, PyAny>,
    rate: Option<f64>,
    taus: &Bound<'_, PyAny>,
    deviation: &str,
    ci: f64,
    tau_max: &Bound<'_, PyAny>,
    fit_tau_min: Option<f64>,
    names: Option<Vec<String>>,
) -> PyResult<String> {
    let dev = Deviation::from_name(deviation).ok_or_else(|| {
        PyValueError::new_err(format!("deviation: one of oadev, adev, mdev, ohdev; got `{deviation}`"))
    })?;
    let mut job = AllanJob::new(taus_of(taus)?, dev);
    job.tau_max = tau_max_of(tau_max)?;
    job.ci_level = ci;
    // The kernel integrates the channels in place: they are the job's own copy.
    let mut rec = recording(data, rate, names)?.into_owned();
    let (channels, breaks, rate) = (std::mem::take(&mut rec.channels), rec.breaks(), rec.rate_hz);
    let curves = py.detach(|| job.run(channels, &breaks, rate, true)).map_err(|e| match e {
        AllanJobError::Plan(e) => config_error(&e),
        AllanJobError::Column { column, source } => {
            PyValueError::new_err(format!("channel {column} (`{}`): {source}", rec.names[column]))
        }
        e => value_error(e),
    })?;
    let an: Vec<ChannelAnalysis> =
        rec.names.into_iter().zip(curves).map(|(n, c)| ChannelAnalysis::new(n, c, fit_tau_min, rate)).collect();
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

/// The recording `data` stands for: a `Recording` from `gyroarray.read` as it is (borrowed,
/// not copied), or an array (1-D: one channel; 2-D: samples x channels) at `rate` Hz, its
/// columns named `names`.
fn recording<'a>(
    data: &'a Bound<'_, PyAny>,
    rate: Option<f64>,
    names: Option<Vec<String>>,
) -> PyResult<Cow<'a, Recording>> {
    Ok(mapped_recording(data, rate, names)?.0)
}

/// [`recording`] and the rotated sensors' map it was read with (none for an array).
fn mapped_recording<'a>(
    data: &'a Bound<'_, PyAny>,
    rate: Option<f64>,
    names: Option<Vec<String>>,
) -> PyResult<(Cow<'a, Recording>, &'a [gyroarray_io::AxisMap])> {
    if let Ok(r) = data.cast::<PyRecording>() {
        let r = r.get();
        return Ok((Cow::Borrowed(&r.inner), &r.map));
    }
    let rate = rate.ok_or_else(|| PyValueError::new_err("rate: an array needs its sample rate, Hz"))?;
    check_rate(rate)?;
    let channels = columns(data)?;
    let names = names.unwrap_or_else(|| (1..=channels.len()).map(|i| format!("gyro_{i}")).collect());
    if names.len() != channels.len() {
        return Err(PyValueError::new_err(format!("names: {} names for {} gyros", names.len(), channels.len())));
    }
    Ok((Cow::Owned(Recording::new(PathBuf::from("<array>"), names, channels, rate)), &[]))
}

/// Refuses to fuse columns about different axes into one rate (a `Recording` of `gx`, `gy`,
/// `gz`): they are three rotations, not three gyros of one.
fn one_axis(rec: &Recording, map: &[gyroarray_io::AxisMap]) -> PyResult<()> {
    let Some(mixed) = gyroarray_io::mixed_axes_mapped(&rec.names, map) else { return Ok(()) };
    Err(PyValueError::new_err(format!(
        "the columns are about different axes ({mixed}), and each axis is a different rotation: pick one axis of \
         every IMU with axis=\"{}\", or filter each column on its own",
        mixed.pick
    )))
}

/// The `gyroarray.model/1` text of a recording at rest (`data` an array at `rate`, or a
/// `Recording`), as `gyroarray calibrate`.
#[pyfunction]
#[pyo3(signature = (data, rate, names, sensor_bandwidth, bandwidth, source))]
pub fn calibrate_json(
    py: Python<'_>,
    data: &Bound<'_, PyAny>,
    rate: Option<f64>,
    names: Option<Vec<String>>,
    sensor_bandwidth: Option<f64>,
    bandwidth: f64,
    source: Option<&str>,
) -> PyResult<String> {
    let (rec, map) = mapped_recording(data, rate, names)?;
    one_axis(&rec, map)?;
    let source = source.map_or_else(|| rec.source.display().to_string(), str::to_string);
    let done =
        py.detach(|| pipeline::calibrate(&rec, (0, rec.len()), sensor_bandwidth, bandwidth)).map_err(|e| match e {
            CalibrateError::Bandwidth(e) | CalibrateError::Tune(e) => {
                PyValueError::new_err(format!("bandwidth: {}", e.why()))
            }
            e => PyValueError::new_err(e.to_string()),
        })?;
    let (a, b, r) = (done.from, done.to, rec.rate_hz);
    let note = format!("{source}: samples {a}..{b} ({:.3} s to {:.3} s)", a as f64 / r, b as f64 / r);
    done.to_json_mapped(&rec.names, &note, map).map_err(io_error)
}

/// Refuses a model calibrated with a rotated sensors' map other than the one the recording
/// was read with (its columns would be turned otherwise than the model's were).
fn check_model_map(model: &str, map: &[gyroarray_io::AxisMap]) -> PyResult<()> {
    let from_model = gyroarray_io::parse_model_map(model, Path::new("model")).map_err(io_error)?;
    let key = gyroarray_io::AxisMap::sorted_entries;
    if key(&from_model) == key(map) {
        return Ok(());
    }
    Err(PyValueError::new_err(format!(
        "model: calibrated with the map [{}], the recording was read with [{}]: read it with map=\"{}\"",
        key(&from_model).join(","),
        key(map).join(","),
        key(&from_model).join(",")
    )))
}

/// A job's error in the keywords of the Python functions.
fn job_error(e: JobError) -> PyErr {
    match e {
        JobError::Config(c) | JobError::Columns(c) | JobError::Tuning(c) => config_error(&c),
        JobError::QOmega(c) | JobError::Bandwidth(c) => config_error(&c),
        JobError::Sample { source: FilterError::Unfit(c), .. } => config_error(&c),
        JobError::ModelGyros { model, data } => {
            PyValueError::new_err(format!("model: for {model} gyros, the data has {data} columns"))
        }
        JobError::ModelRate { model_hz, data_hz } => {
            PyValueError::new_err(format!("model: calibrated at {model_hz} Hz, the data is at {data_hz} Hz"))
        }
        JobError::Untunable(e) => PyValueError::new_err(format!(
            "cannot tune the filter from the data: {e}; calibrate on a recording at rest and pass its model"
        )),
        e => value_error(e),
    }
}

/// The fused rate (or with `each` every column filtered on its own, samples x N) of
/// `method` with `options` (the CLI's flags by name, values as text), as `gyroarray denoise`:
/// `data` an array at `rate`, or a `Recording` (filtered over the stretches between its gaps).
#[pyfunction]
#[pyo3(signature = (data, rate, method, model, options, bandwidth, q_omega, each, screen))]
#[allow(clippy::too_many_arguments)]
pub fn denoise<'py>(
    py: Python<'py>,
    data: &Bound<'py, PyAny>,
    rate: Option<f64>,
    method: &str,
    model: Option<&str>,
    options: Vec<(String, String)>,
    bandwidth: Option<f64>,
    q_omega: Option<f64>,
    each: bool,
    screen: bool,
) -> PyResult<(Bound<'py, PyAny>, String)> {
    let mut spec = FilterSpec::named(method)
        .filter(|_| METHODS.contains(&method))
        .ok_or_else(|| PyValueError::new_err(format!("method: one of {}; got `{method}`", METHODS.join(", "))))?;
    for (k, v) in &options {
        if !spec.has_parameter(k) {
            return Err(PyValueError::new_err(format!("{}: not a parameter of {method}", k.replace('-', "_"))));
        }
        spec.set(k, v).map_err(|e| config_error(&e))?;
    }
    pipeline::check_each(&spec, each).map_err(job_error)?;
    let (rec, map) = mapped_recording(data, rate, None)?;
    if rec.is_empty() {
        return Err(PyValueError::new_err("the data: no samples"));
    }
    if !each {
        one_axis(&rec, map)?;
    }
    if let Some(text) = model {
        check_model_map(text, map)?;
    }
    let mut job = Denoise::new(spec);
    job.each = each;
    job.bandwidth_hz = bandwidth;
    job.q_omega = q_omega;
    job.model = model.map(|text| gyroarray_io::parse_model(text, Path::new("model"))).transpose().map_err(io_error)?;
    job.screen = screen;
    let mut faults = Vec::new();
    let out = py
        .detach(|| {
            job.run(&rec, &mut |e| {
                if let pipeline::Event::Fault(f) = e {
                    faults.push(*f)
                }
            })
        })
        .map_err(job_error)?;
    let faults = pipeline::faults_json(&faults, &rec).to_string();
    if each {
        let (len, n) = (rec.len(), out.outputs.len());
        let flat: Vec<f64> = (0..len).flat_map(|k| out.outputs.iter().map(move |o| o[k])).collect();
        return Ok((PyArray1::from_vec(py, flat).reshape([len, n])?.into_any(), faults));
    }
    let Some(y) = out.outputs.into_iter().next() else { unreachable!("a fused job gives one output") };
    Ok((PyArray1::from_vec(py, y).into_any(), faults))
}

/// The engine's table of filter parameters ([`gyroarray::filter::params::PARAMETERS`]):
/// (key, methods, scope `spec` or `tuning`, default or None, help, an example value).
#[pyfunction]
#[allow(clippy::type_complexity)]
pub fn filter_parameters()
-> Vec<(&'static str, Vec<&'static str>, &'static str, Option<&'static str>, &'static str, &'static str)> {
    use gyroarray::filter::params::{PARAMETERS, Scope};
    PARAMETERS
        .iter()
        .map(|p| {
            let scope = if p.scope == Scope::Spec { "spec" } else { "tuning" };
            (p.key, p.methods.to_vec(), scope, p.default, p.help, p.example)
        })
        .collect()
}

/// The `gyroarray.compare/2` report (JSON text) of the paper's experiment, as `gyroarray
/// compare --format json`: on `data` (an array at `rate`, or a `Recording`) at rest, else on
/// the simulation `simulate` (a preset or a config file) with `seed`.
#[pyfunction]
#[pyo3(signature = (data, rate, simulate, seed, methods, single, sine, broadband, moving, model, bandwidth))]
#[allow(clippy::too_many_arguments)]
pub fn compare_json(
    py: Python<'_>,
    data: Option<&Bound<'_, PyAny>>,
    rate: Option<f64>,
    simulate: Option<&str>,
    seed: u64,
    methods: Option<Vec<String>>,
    single: Option<String>,
    sine: (f64, f64),
    broadband: &str,
    moving: Option<&str>,
    model: Option<&str>,
    bandwidth: Option<f64>,
) -> PyResult<String> {
    use gyroarray_io::compare::{Broadband, CompareJob, MovingRecording, Static};
    let failed = |e: CompareJobError| match e {
        CompareJobError::Io(e) => io_error(e),
        e => value_error(e),
    };
    let statics = match (data, simulate) {
        (Some(_), Some(_)) => return Err(PyValueError::new_err("simulate: give data or simulate, not both")),
        (Some(d), None) => {
            let (rec, map) = mapped_recording(d, rate, None)?;
            one_axis(&rec, map)?;
            Static::Recording(Box::new(rec.into_owned()))
        }
        (None, s) => Static::simulation(s.unwrap_or("paper"), seed).map_err(failed)?,
    };
    let mut job = CompareJob::new(statics);
    if !(sine.0.is_finite() && sine.1.is_finite() && sine.1 > 0.0) {
        return Err(PyValueError::new_err(format!("sine: (amplitude deg/s, frequency Hz > 0) expected, got {sine:?}")));
    }
    job.sine = sine;
    job.broadband = Broadband::parse(broadband).map_err(io_error)?;
    job.model = model.map(|text| gyroarray_io::parse_model(text, Path::new("model"))).transpose().map_err(io_error)?;
    job.moving = moving
        .map(|p| {
            gyroarray_io::Source::open(Path::new(p))
                .and_then(|s| MovingRecording::read(s, &gyroarray_io::ReadOptions::default()))
        })
        .transpose()
        .map_err(io_error)?;
    job.single = single;
    if bandwidth.is_some_and(|b| !(b.is_finite() && b > 0.0)) {
        return Err(PyValueError::new_err("bandwidth: a frequency > 0 Hz expected"));
    }
    job.setup.bandwidth_hz = bandwidth;
    if let Some(list) = methods {
        job.setup.methods = list
            .iter()
            .map(|m| m.parse::<FilterSpec>().map_err(|e| PyValueError::new_err(format!("methods: {}", e.why()))))
            .collect::<PyResult<_>>()?;
    }
    let done = py.detach(|| job.run(|_, _| ())).map_err(failed)?;
    done.to_json_text().map_err(value_error)
}
