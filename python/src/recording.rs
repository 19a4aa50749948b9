//! `gyroarray.read`: a recording of any format the CLI reads, as a `Recording` object that
//! `allan`, `calibrate` and `denoise` take directly.

use gyroarray_io::{Axis, AxisMap, Columns, Delimiter, Duplicates, GapMode, Missing, ReadOptions, Recording, Units};
use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use std::path::Path;

/// A recording read from a file: its rate columns in deg/s, their names, roles and axes, the
/// sample rate, the time stamps and the gaps it was split at.
#[pyclass(module = "gyroarray", name = "Recording", frozen)]
pub struct PyRecording {
    pub(crate) inner: Recording,
    /// The rotated sensors' map it was read with (`map=`): its columns' values are already
    /// turned; their axes are the mapped ones.
    pub(crate) map: Vec<AxisMap>,
}

#[pymethods]
impl PyRecording {
    /// The file it was read from.
    #[getter]
    fn source(&self) -> String {
        self.inner.source.display().to_string()
    }

    /// The rate columns' names.
    #[getter]
    fn names(&self) -> Vec<String> {
        self.inner.names.clone()
    }

    /// What each column's name says it holds (`gyro`, or `unknown` for a name that says
    /// nothing, such as `ch1`).
    #[getter]
    fn roles(&self) -> Vec<String> {
        self.inner.column_kinds_mapped(&self.map).iter().map(|k| k.role.to_string()).collect()
    }

    /// Each column's axis (`x`, `y`, `z`; a mapped column's board axis), None where its name
    /// gives none.
    #[getter]
    fn axes(&self) -> Vec<Option<String>> {
        self.inner.column_kinds_mapped(&self.map).iter().map(|k| k.axis.map(|a| a.to_string())).collect()
    }

    /// The rotated sensors' map it was read with, `COLUMN=AXIS` entries (`-x` negated).
    #[getter]
    fn map(&self) -> Vec<String> {
        self.map.iter().map(ToString::to_string).collect()
    }

    /// The sample rate, Hz.
    #[getter]
    fn rate_hz(&self) -> f64 {
        self.inner.rate_hz
    }

    /// The rates, samples x columns, deg/s (NaN: a missing sample).
    #[getter]
    fn rates<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let (len, n) = (self.inner.len(), self.inner.channels.len());
        let flat: Vec<f64> = (0..len).flat_map(|k| self.inner.channels.iter().map(move |c| c[k])).collect();
        PyArray1::from_vec(py, flat).reshape([len, n])
    }

    /// The time of each sample, s: the file's stamps where it has them, else k / rate.
    #[getter]
    fn time_s<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let rec = &self.inner;
        let t: Vec<f64> = match (&rec.times, rec.origin_s()) {
            (Some(t), Some(o)) if t.len() == rec.len() => t.iter().map(|v| o + v).collect(),
            _ => (0..rec.len()).map(|k| k as f64 / rec.rate_hz).collect(),
        };
        PyArray1::from_vec(py, t)
    }

    /// What the reader assumed about the file's shape (a trailing separator, rows short of
    /// the header's columns, rows written twice and dropped), a sentence each.
    #[getter]
    fn notes(&self) -> Vec<String> {
        self.inner.notes.clone()
    }

    /// Where the recording splits at gaps (read with `gaps="split"`): (first sample after the
    /// gap, samples missing in it).
    #[getter]
    fn gaps(&self) -> Vec<(usize, usize)> {
        self.inner.gaps.iter().map(|g| (g.sample, g.missing)).collect()
    }

    /// The columns picked by `columns` (names or 1-based indices) or `axis` (`x`, `y`, `z`:
    /// that axis of every IMU), as a new recording.
    #[pyo3(signature = (columns=None, axis=None))]
    fn select(&self, columns: Option<Vec<String>>, axis: Option<&str>) -> PyResult<PyRecording> {
        let columns = pick(columns, axis)?;
        // The map stays whole: a model keeps the map its recording was read with, as the CLI's.
        let inner = self.inner.select_mapped(&columns, &self.map).map_err(crate::engine::io_error)?;
        Ok(PyRecording { inner, map: self.map.clone() })
    }

    fn __len__(&self) -> usize {
        self.inner.len()
    }

    fn __repr__(&self) -> String {
        format!(
            "Recording({:?}, {} samples x {} columns {:?}, {} Hz)",
            self.source(),
            self.inner.len(),
            self.inner.names.len(),
            self.inner.names,
            self.inner.rate_hz
        )
    }
}

fn choice<T: Copy>(key: &str, value: &str, options: &[(&str, T)]) -> PyResult<T> {
    options.iter().find(|(n, _)| *n == value).map(|(_, v)| *v).ok_or_else(|| {
        let names: Vec<&str> = options.iter().map(|(n, _)| *n).collect();
        PyValueError::new_err(format!("{key}: one of {}; got `{value}`", names.join(", ")))
    })
}

/// The columns `columns` (names or 1-based indices) or `axis` pick; all without either.
pub(crate) fn pick(columns: Option<Vec<String>>, axis: Option<&str>) -> PyResult<Columns> {
    Ok(match (axis, columns) {
        (Some(_), Some(_)) => return Err(PyValueError::new_err("axis: give columns or axis, not both")),
        (Some(a), None) => Columns::Axis(a.parse::<Axis>().map_err(|e| PyValueError::new_err(format!("axis: {e}")))?),
        (None, Some(c)) => Columns::Named(c),
        (None, None) => Columns::All,
    })
}

/// Reads a recording as the CLI's reading subcommands do (their flags as keywords).
#[pyfunction]
#[pyo3(signature = (path, columns, axis, rate, time_column, units, scale, delimiter, time_unit, missing, gaps, max_rate, input_format, channels, topic, map, duplicates))]
#[allow(clippy::too_many_arguments)]
pub fn read(
    py: Python<'_>,
    path: &str,
    columns: Option<Vec<String>>,
    axis: Option<&str>,
    rate: Option<f64>,
    time_column: &str,
    units: &str,
    scale: f64,
    delimiter: &str,
    time_unit: &str,
    missing: &str,
    gaps: &str,
    max_rate: f64,
    input_format: &str,
    channels: usize,
    topic: Vec<String>,
    map: Option<&str>,
    duplicates: &str,
) -> PyResult<PyRecording> {
    let mut o = ReadOptions::default();
    o.columns = pick(columns, axis)?;
    o.rate_hz = rate;
    o.time_column = Some(time_column.to_string());
    o.units = choice("units", units, &[("auto", Units::Auto), ("dps", Units::Dps), ("rads", Units::Rads)])?;
    o.scale = scale;
    o.delimiter = choice(
        "delimiter",
        delimiter,
        &[
            ("auto", None),
            ("comma", Some(Delimiter::Byte(b','))),
            ("semicolon", Some(Delimiter::Byte(b';'))),
            ("tab", Some(Delimiter::Byte(b'\t'))),
            ("space", Some(Delimiter::Whitespace)),
        ],
    )?;
    o.time_unit_s = choice(
        "time_unit",
        time_unit,
        &[("auto", None), ("s", Some(1.0)), ("ms", Some(1e-3)), ("us", Some(1e-6)), ("ns", Some(1e-9))],
    )?;
    o.missing = choice("missing", missing, &[("error", Missing::Error), ("skip", Missing::Skip)])?;
    o.duplicates = choice(
        "duplicates",
        duplicates,
        &[("error", Duplicates::Error), ("first", Duplicates::First), ("last", Duplicates::Last)],
    )?;
    o.gaps = Some(choice(
        "gaps",
        gaps,
        &[("error", GapMode::Error), ("split", GapMode::Split), ("interpolate", GapMode::Interpolate)],
    )?);
    o.max_rate_dps = max_rate;
    o.format = input_format.parse().map_err(|e: String| PyValueError::new_err(format!("input_format: {e}")))?;
    o.channels = channels;
    o.topics = topic;
    o.keep_time = true;
    o.map = map
        .map(AxisMap::parse_list)
        .transpose()
        .map_err(|e| PyValueError::new_err(format!("map: {e}")))?
        .unwrap_or_default();
    let rec = py.detach(|| gyroarray_io::open(Path::new(path), &o)).map_err(crate::engine::io_error)?;
    Ok(PyRecording { inner: rec, map: o.map })
}
