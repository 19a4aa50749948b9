//! The `gyroarray` Python module (`gyroarray._native`).
//!
//! `oadev`, `adev`, `mdev`, `ohdev` follow allantools 2024.6 to the letter: the signature
//! `(data, rate=1.0, data_type="phase", taus=None)`, frequency data integrated to phase as
//! allantools does (NaNs trimmed from the ends, the mean removed, a leading zero), its tau
//! generator (`octave`, `decade`, `all`, `log10` or an array of seconds, rounded to whole
//! samples, deduplicated, below the data length), its estimators and their `n`, and its
//! removal of points with n <= 1; they return `(taus, devs, errs, ns)` with errs = dev /
//! sqrt(n). The engine computes them (`gyroarray::allan::allantools`, on the kernels of the
//! CLI's Allan analysis), in parallel, with the GIL released.

mod engine;
mod recording;

use gyroarray::allan::Deviation;
use gyroarray::allan::allantools::{self, AllantoolsError, DataType, TauSpec};
use numpy::{AllowTypeChange, PyArray1, PyArrayLike1};
use pyo3::exceptions::{PyTypeError, PyUserWarning, PyValueError};
use pyo3::prelude::*;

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
    kind: Deviation,
    data: PyArrayLike1<'py, f64, AllowTypeChange>,
    rate: f64,
    data_type: &str,
    taus: Option<&Bound<'py, PyAny>>,
) -> PyResult<Arrays<'py>> {
    let spec = parse_taus(taus)?;
    let data_type: DataType = data_type.parse().map_err(|e: AllantoolsError| PyValueError::new_err(e.to_string()))?;
    let mut owned = Vec::new();
    let slice = contiguous(&data, &mut owned);
    let p = py.detach(|| allantools::deviation(kind, slice, rate, data_type, &spec)).map_err(|e| match e {
        AllantoolsError::NothingRemains => PyUserWarning::new_err(e.to_string()),
        e => PyValueError::new_err(e.to_string()),
    })?;
    let col = |v: Vec<f64>| PyArray1::from_vec(py, v);
    Ok((col(p.taus), col(p.devs), col(p.errs), col(p.ns)))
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

allantools_fn!(oadev, Deviation::Oadev, "Overlapping Allan deviation, as allantools.oadev: (taus, devs, errs, ns).");
allantools_fn!(adev, Deviation::Adev, "Allan deviation (non-overlapping), as allantools.adev: (taus, devs, errs, ns).");
allantools_fn!(mdev, Deviation::Mdev, "Modified Allan deviation, as allantools.mdev: (taus, devs, errs, ns).");
allantools_fn!(ohdev, Deviation::Ohdev, "Overlapping Hadamard deviation, as allantools.ohdev: (taus, devs, errs, ns).");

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
