//! The `gyroarray` Python module (`gyroarray._native`).
//!
//! `oadev`, `adev`, `mdev`, `ohdev` follow allantools 2024.6 to the letter: the signature
//! `(data, rate=1.0, data_type="phase", taus=None)`, frequency data integrated to phase as
//! allantools does (NaNs trimmed from the ends, the mean removed, a leading zero), its tau
//! generator (`octave`, `decade`, `all`, `log10` or an array of seconds, rounded to whole
//! samples, deduplicated, below the data length), its estimators and their `n`, and its
//! removal of points with n <= 1; they return `(taus, devs, errs, ns)` with errs = dev /
//! sqrt(n). The sums run in Rust, in parallel, with the GIL released: oadev's every tau in
//! one blocked pass (`kernel`), the others one tau per task.

mod engine;
mod kernel;
mod recording;

use numpy::{AllowTypeChange, PyArray1, PyArrayLike1};
use pyo3::exceptions::{PyTypeError, PyUserWarning, PyValueError};
use pyo3::prelude::*;
use rayon::prelude::*;
use std::borrow::Cow;

/// allantools' `input_to_phase`: phase as it is; frequency trimmed of its leading and
/// trailing NaNs, less its mean (NaNs left out of it), summed times 1/rate after a zero.
fn to_phase<'a>(data: &'a [f64], rate: f64, data_type: &str) -> PyResult<Cow<'a, [f64]>> {
    match data_type {
        "phase" => Ok(Cow::Borrowed(data)),
        "freq" => {
            let first = data.iter().position(|v| !v.is_nan()).unwrap_or(data.len());
            let last = data.iter().rposition(|v| !v.is_nan()).map_or(first, |i| i + 1);
            let y = &data[first..last.max(first)];
            Ok(Cow::Owned(kernel::phase(y, kernel::mean_finite(y), 1.0 / rate)))
        }
        other => Err(PyValueError::new_err(format!("unknown data_type: {other}"))),
    }
}

/// The taus asked for: a grid name, or seconds.
enum TauSpec {
    Named(String),
    Seconds(Vec<f64>),
}

/// numpy's linspace(start, stop, num) (endpoint included).
fn linspace(start: f64, stop: f64, num: usize) -> Vec<f64> {
    if num == 0 {
        return Vec::new();
    }
    if num == 1 {
        return vec![start];
    }
    let step = (stop - start) / (num - 1) as f64;
    let mut v: Vec<f64> = (0..num).map(|k| k as f64 * step + start).collect();
    v[num - 1] = stop;
    v
}

/// allantools' `tau_generator`: the averaging factors and their taus for `n` points.
fn tau_generator(n: usize, rate: f64, taus: &TauSpec) -> PyResult<(Vec<usize>, Vec<f64>)> {
    if rate == 0.0 {
        return Err(PyValueError::new_err("Warning! rate==0"));
    }
    let t0 = 1.0 / rate;
    let len = n as f64;
    let grid: Vec<f64> = match taus {
        TauSpec::Seconds(v) => v.clone(),
        TauSpec::Named(name) => match name.as_str() {
            "all" => linspace(1.0, len, n).into_iter().map(|v| t0 * v).collect(),
            "octave" => {
                let maxn = len.log2().floor() as i32;
                (0..=maxn).map(|k| t0 * 2f64.powi(k)).collect()
            }
            "log10" => {
                let maxn = len.log10();
                linspace(0.0, maxn, (10.0 * maxn) as usize).into_iter().map(|e| t0 * 10f64.powf(e)).collect()
            }
            "decade" => {
                let maxn = len.log10().floor() as i32;
                (0..=maxn).flat_map(|k| [1.0, 2.0, 4.0].map(|d| d * t0 * 10f64.powi(k))).collect()
            }
            other => {
                return Err(PyValueError::new_err(format!(
                    "taus: expected an array of seconds or octave, decade, all, log10; got `{other}`"
                )));
            }
        },
    };
    let mut ms: Vec<usize> =
        grid.iter().map(|t| (t * rate).round_ties_even()).filter(|&m| m > 0.0 && m < len).map(|m| m as usize).collect();
    ms.sort_unstable();
    ms.dedup();
    let taus2 = ms.iter().map(|&m| m as f64 / rate).collect();
    Ok((ms, taus2))
}

/// Sum of squares of x[i + 2m] - 2 x[i + m] + x[i] for i = 0, s, 2s, .. while i + 2m < len:
/// (sum, count).
fn second_differences(x: &[f64], m: usize, stride: usize) -> (f64, usize) {
    if x.len() <= 2 * m {
        return (0.0, 0);
    }
    let n = (x.len() - 2 * m).div_ceil(stride);
    if stride == 1 {
        return (kernel::block(&x[..n], &x[m..m + n], &x[2 * m..2 * m + n]), n);
    }
    let s = (0..n)
        .map(|i| {
            let j = i * stride;
            let d = x[j + 2 * m] - 2.0 * x[j + m] + x[j];
            d * d
        })
        .sum();
    (s, n)
}

/// One point: (dev, err, n).
type Point = (f64, f64, f64);

/// The Allan point of `n` squared second differences summing to `s` at factor m.
fn allan_point((s, n): (f64, usize), m: usize, rate: f64) -> Point {
    if n == 0 {
        return (0.0, 0.0, 0.0);
    }
    let dev = (s / (2.0 * n as f64)).sqrt() / m as f64 * rate;
    (dev, dev / (n as f64).sqrt(), n as f64)
}

/// allantools' loop-unrolled mdev (adev_lib.c).
fn mdev_point(x: &[f64], m: usize, tau: f64) -> Point {
    let len = x.len();
    let part = |from: usize, count: usize| len.saturating_sub(from).min(count);
    let e = part(0, m).min(part(m, m)).min(part(2 * m, m));
    let mut v: f64 = (0..e).map(|j| x[2 * m + j] - 2.0 * x[m + j] + x[j]).sum();
    let mut s = v * v;
    let e = len.saturating_sub(3 * m);
    let n = e + 1;
    for j in 0..e {
        v += x[3 * m + j] - 3.0 * x[2 * m + j] + 3.0 * x[m + j] - x[j];
        s += v * v;
    }
    let s = (s / (2.0 * (m * m) as f64 * tau * tau * n as f64)).sqrt();
    (s, s / (n as f64).sqrt(), n as f64)
}

/// allantools' calc_hdev_phase with stride 1 (ohdev).
fn ohdev_point(x: &[f64], rate: f64, m: usize) -> Point {
    let n = x.len().saturating_sub(3 * m);
    let s: f64 = (0..n)
        .map(|i| {
            let d = x[i + 3 * m] - 3.0 * x[i + 2 * m] + 3.0 * x[i + m] - x[i];
            d * d
        })
        .sum();
    let n = n.max(1);
    let h = (s / 6.0 / n as f64).sqrt() / (m as f64 / rate);
    (h, h / (n as f64).sqrt(), n as f64)
}

#[derive(Clone, Copy)]
enum Kind {
    Oadev,
    Adev,
    Mdev,
    Ohdev,
}

/// (taus, devs, ns) of an accumulator.
type Triple<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>);

type Arrays<'py> =
    (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>);

/// The samples of `a`: in place when it is contiguous, else copied into `owned`.
fn contiguous<'a>(a: &'a PyArrayLike1<'_, f64, AllowTypeChange>, owned: &'a mut Vec<f64>) -> &'a [f64] {
    match a.as_slice() {
        Ok(s) => s,
        Err(_) => {
            *owned = a.as_array().to_vec();
            owned
        }
    }
}

fn parse_taus(taus: Option<&Bound<'_, PyAny>>) -> PyResult<TauSpec> {
    let Some(t) = taus.filter(|t| !t.is_none()) else { return Ok(TauSpec::Named("octave".into())) };
    if let Ok(name) = t.extract::<String>() {
        return Ok(TauSpec::Named(name));
    }
    let arr: PyArrayLike1<'_, f64, AllowTypeChange> =
        t.extract().map_err(|_| PyTypeError::new_err("taus: expected None, a grid name or an array of seconds"))?;
    let v = arr.as_array().to_vec();
    Ok(if v.is_empty() { TauSpec::Named("octave".into()) } else { TauSpec::Seconds(v) })
}

fn deviation<'py>(
    py: Python<'py>,
    kind: Kind,
    data: PyArrayLike1<'py, f64, AllowTypeChange>,
    rate: f64,
    data_type: &str,
    taus: Option<&Bound<'py, PyAny>>,
) -> PyResult<Arrays<'py>> {
    let spec = parse_taus(taus)?;
    let mut owned = Vec::new();
    let slice = contiguous(&data, &mut owned);
    let data_type = data_type.to_string();
    let computed: PyResult<(Vec<f64>, Vec<Point>)> = py.detach(|| {
        let x = to_phase(slice, rate, &data_type)?;
        let (ms, taus2) = tau_generator(x.len(), rate, &spec)?;
        let points: Vec<Point> = match kind {
            // Every tau in one blocked pass.
            Kind::Oadev => {
                kernel::overlapping_sums(&x, &ms).into_iter().zip(&ms).map(|(s, &m)| allan_point(s, m, rate)).collect()
            }
            _ => ms
                .par_iter()
                .zip(taus2.par_iter())
                .map(|(&m, &tau)| match kind {
                    Kind::Mdev => mdev_point(&x, m, tau),
                    Kind::Ohdev => ohdev_point(&x, rate, m),
                    _ => allan_point(second_differences(&x, m, m), m, rate),
                })
                .collect(),
        };
        Ok((taus2, points))
    });
    let (taus2, points) = computed?;
    // allantools' remove_small_ns: a point of one term or none is dropped.
    let keep: Vec<(f64, Point)> = taus2.into_iter().zip(points).filter(|(_, p)| p.2 > 1.0).collect();
    if keep.is_empty() {
        return Err(PyUserWarning::new_err("no tau has more than one term (remove_small_ns: nothing remains)"));
    }
    let col = |f: fn(&(f64, Point)) -> f64| PyArray1::from_vec(py, keep.iter().map(f).collect());
    Ok((col(|k| k.0), col(|k| k.1.0), col(|k| k.1.1), col(|k| k.1.2)))
}

/// The four allantools-shaped functions: `$name(data, rate=1.0, data_type="phase",
/// taus=None)` returning (taus, devs, errs, ns).
macro_rules! allantools_fn {
    ($name:ident, $kind:expr, $doc:literal) => {
        #[doc = $doc]
        #[pyfunction]
        #[pyo3(signature = (data, rate=1.0, data_type="phase", taus=None))]
        fn $name<'py>(
            py: Python<'py>,
            data: PyArrayLike1<'py, f64, AllowTypeChange>,
            rate: f64,
            data_type: &str,
            taus: Option<&Bound<'py, PyAny>>,
        ) -> PyResult<Arrays<'py>> {
            deviation(py, $kind, data, rate, data_type, taus)
        }
    };
}

allantools_fn!(oadev, Kind::Oadev, "Overlapping Allan deviation, as allantools.oadev: (taus, devs, errs, ns).");
allantools_fn!(adev, Kind::Adev, "Allan deviation (non-overlapping), as allantools.adev: (taus, devs, errs, ns).");
allantools_fn!(mdev, Kind::Mdev, "Modified Allan deviation, as allantools.mdev: (taus, devs, errs, ns).");
allantools_fn!(ohdev, Kind::Ohdev, "Overlapping Hadamard deviation, as allantools.ohdev: (taus, devs, errs, ns).");

/// An overlapping Allan deviation of rate samples (frequency data) at octave factors up
/// to `m_max`, pushed in chunks; `merge(later)` appends the accumulator of the data that
/// follows, exactly (the windows across the boundary come from the edges each keeps).
/// `result()` gives (taus, devs, ns) as allantools.oadev(data, rate, "freq", "octave") does
/// on the whole series, for m <= m_max. Picklable.
#[pyclass(module = "gyroarray")]
#[derive(Clone)]
struct OadevAccumulator {
    inner: gyroarray::allan::OadevAccumulator,
    rate: f64,
}

#[pymethods]
impl OadevAccumulator {
    #[new]
    #[pyo3(signature = (rate, m_max))]
    fn new(rate: f64, m_max: usize) -> PyResult<Self> {
        if !(rate.is_finite() && rate > 0.0) {
            return Err(PyValueError::new_err(format!("rate: a sample rate > 0 Hz expected, got {rate}")));
        }
        let inner = gyroarray::allan::OadevAccumulator::new(m_max).map_err(|e| PyValueError::new_err(e.to_string()))?;
        Ok(Self { inner, rate })
    }

    /// Adds rate samples.
    fn push(&mut self, py: Python<'_>, chunk: PyArrayLike1<'_, f64, AllowTypeChange>) {
        let mut owned = Vec::new();
        let slice = contiguous(&chunk, &mut owned);
        let inner = &mut self.inner;
        py.detach(|| inner.push(slice));
    }

    /// Appends `later`, the accumulator of the data after this one's.
    fn merge(&mut self, later: &OadevAccumulator) -> PyResult<()> {
        if later.rate != self.rate {
            return Err(PyValueError::new_err(format!("merge: rates differ ({} and {} Hz)", self.rate, later.rate)));
        }
        self.inner.merge(later.inner.clone()).map_err(|e| PyValueError::new_err(e.to_string()))
    }

    /// Samples pushed into this accumulator and those merged into it.
    #[getter]
    fn samples(&self) -> u64 {
        self.inner.samples()
    }

    /// (taus, devs, ns) of the points with more than one term.
    fn result<'py>(&self, py: Python<'py>) -> Triple<'py> {
        let mut acc = self.inner.clone();
        let points: Vec<(f64, f64, u64)> = acc.result(self.rate).into_iter().filter(|p| p.2 > 1).collect();
        let col = |f: fn(&(f64, f64, u64)) -> f64| PyArray1::from_vec(py, points.iter().map(f).collect());
        (col(|p| p.0), col(|p| p.1), col(|p| p.2 as f64))
    }

    /// The state as JSON (what pickling carries).
    fn to_json(&self) -> PyResult<String> {
        serde_json::to_string(&(self.rate, &self.inner)).map_err(|e| PyValueError::new_err(e.to_string()))
    }

    /// An accumulator from [`OadevAccumulator::to_json`]'s text.
    #[staticmethod]
    fn from_json(text: &str) -> PyResult<Self> {
        let (rate, inner): (f64, gyroarray::allan::OadevAccumulator) =
            serde_json::from_str(text).map_err(|e| PyValueError::new_err(e.to_string()))?;
        Ok(Self { inner, rate })
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, (String,))> {
        let ctor = slf.get_type().getattr("from_json")?;
        Ok((ctor, (slf.borrow().to_json()?,)))
    }

    fn __repr__(&self) -> String {
        format!("OadevAccumulator(rate={}, m_max={}, samples={})", self.rate, self.inner.m_max(), self.inner.samples())
    }
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_function(wrap_pyfunction!(oadev, m)?)?;
    m.add_function(wrap_pyfunction!(adev, m)?)?;
    m.add_function(wrap_pyfunction!(mdev, m)?)?;
    m.add_function(wrap_pyfunction!(ohdev, m)?)?;
    m.add_class::<OadevAccumulator>()?;
    m.add("ONE_SIGMA", gyroarray::allan::ONE_SIGMA)?;
    m.add_function(wrap_pyfunction!(engine::allan_json, m)?)?;
    m.add_function(wrap_pyfunction!(engine::simulate, m)?)?;
    m.add_function(wrap_pyfunction!(engine::calibrate_json, m)?)?;
    m.add_function(wrap_pyfunction!(engine::denoise, m)?)?;
    m.add_function(wrap_pyfunction!(recording::read, m)?)?;
    m.add_function(wrap_pyfunction!(engine::filter_parameters, m)?)?;
    m.add_function(wrap_pyfunction!(engine::compare_json, m)?)?;
    m.add_class::<recording::PyRecording>()?;
    Ok(())
}
