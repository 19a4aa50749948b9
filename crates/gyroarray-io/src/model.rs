//! The `--model` files of the filters, in two kinds:
//!
//! - a calibration, `"schema": "gyroarray.model/1"`, as `gyroarray calibrate` writes it: the
//!   array's noise model from a recording at rest (R, the bias random walk, each gyro's and
//!   the fused signal's IEEE 952 terms, correlations, the sensor's bandwidth) and the filter
//!   tuning it implies; every filter is tuned from it ([`Model::Calibration`]);
//! - explicit discrete matrices of the paper's array Kalman filter for N gyros, state order
//!   [b_1 .. b_N, w], rates in deg/s, meaning exactly that model ([`Model::Matrices`]):
//!
//! ```json
//! {"dt": 0.01, "q": [[..]] (N+1)x(N+1), "r": [[..]] NxN, "x0": [..] (N+1), "p0": [[..]] (N+1)x(N+1)}
//! ```

use crate::error::IoError;
use gyroarray::allan::{NoiseFit, Term};
use gyroarray::filter::{Calibration, ChannelNoise, KalmanModel, Ladder, Method};
use gyroarray::units::{S_PER_H, SQRT_S_PER_H};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The schema name of a calibration file.
pub const MODEL_SCHEMA: &str = "gyroarray.model/1";

/// A model file's content.
#[derive(Debug, Clone, PartialEq)]
#[allow(clippy::large_enum_variant)] // one per run, read once: its size costs nothing
pub enum Model {
    /// A calibration (`gyroarray.model/1`), with the gyros' names.
    Calibration(Calibration, Vec<String>),
    /// Explicit matrices of the paper's filter.
    Matrices(KalmanModel),
}

impl Model {
    /// Gyros the model is for.
    pub fn gyros(&self) -> usize {
        match self {
            Model::Calibration(c, _) => c.gyros,
            Model::Matrices(m) => m.gyros(),
        }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ModelFile {
    dt: f64,
    q: Vec<Vec<f64>>,
    r: Vec<Vec<f64>>,
    x0: Vec<f64>,
    p0: Vec<Vec<f64>>,
}

/// A fitted term in the file's units, with its interval.
#[derive(Serialize, Deserialize, Debug, Clone, Copy, PartialEq)]
#[serde(deny_unknown_fields)]
pub(crate) struct TermJson {
    value: f64,
    ci_low: f64,
    ci_high: f64,
    upper_bound_only: bool,
}

impl TermJson {
    pub(crate) fn of(t: &Term, factor: f64) -> Self {
        Self {
            value: t.value * factor,
            ci_low: t.ci_low * factor,
            ci_high: t.ci_high * factor,
            upper_bound_only: t.upper_bound_only,
        }
    }
}

#[derive(Serialize, Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
struct GyroJson {
    name: String,
    arw_deg_sqrt_h: Option<TermJson>,
    bias_instability_deg_h: Option<TermJson>,
    rrw_deg_h_sqrt_h: Option<TermJson>,
    quantization_deg: Option<TermJson>,
}

#[derive(Serialize, Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
struct FusedJson {
    weights: Vec<f64>,
    arw_deg_sqrt_h: f64,
    bias_instability_deg_h: f64,
    rrw_deg_h_sqrt_h: f64,
    quantization_deg: f64,
    /// Per-sample variance of the fused white noise, (deg/s)^2.
    white_variance_dps2: f64,
}

#[derive(Serialize, Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
struct SensorJson {
    /// The sensor's first-order equivalent bandwidth, Hz; null: no low-pass seen (or given).
    bandwidth_hz: Option<f64>,
    /// estimated, given.
    source: String,
    /// The estimate's one-sigma interval, Hz.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    interval_hz: Option<[f64; 2]>,
    /// Why the record's spectrum gave no low-pass, in words.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    not_seen: Option<String>,
}

#[derive(Serialize, Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
struct RungJson {
    motion: String,
    /// null: the sensor's inverse (no smoothing).
    bandwidth_hz: Option<f64>,
}

#[derive(Serialize, Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
struct TuningJson {
    /// The adaptive filters' bandwidth at rest, Hz (the default; --bandwidth sets another).
    rest_bandwidth_hz: f64,
    /// The adaptive filters' ladder, narrowest first.
    rungs: Vec<RungJson>,
    /// The paper's Kalman filter (kalman-paper): its default bandwidth, Hz, and the rate's
    /// random walk per step that gives it, (deg/s)^2.
    paper_bandwidth_hz: f64,
    paper_q_w_dps2: f64,
}

#[derive(Serialize, Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
struct CorrelationJson {
    arw: Vec<Vec<f64>>,
    rrw: Vec<Vec<f64>>,
}

#[derive(Serialize, Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
struct CalibrationJson {
    schema: String,
    rate_hz: f64,
    samples: usize,
    gyros: Vec<String>,
    /// Per-sample white-noise covariance R, (deg/s)^2.
    r_dps2: Vec<Vec<f64>>,
    /// Per-step bias random-walk covariance Q_b, (deg/s)^2.
    q_bias_dps2: Vec<Vec<f64>>,
    correlation: CorrelationJson,
    gyro_terms: Vec<GyroJson>,
    fused: FusedJson,
    sensor: SensorJson,
    tuning: TuningJson,
    /// Where the calibration came from (free text for people).
    #[serde(default)]
    source: String,
    /// The rotated sensors' map the calibration was read with (`COLUMN=AXIS` entries; absent:
    /// none), which a run filtered with this model must read its columns with too.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    map: Vec<String>,
    /// Where the noise model came from: `rest` (a recording at rest; the default) or
    /// `differences` (the differences between the gyros of a recording in motion).
    #[serde(default = "rest", skip_serializing_if = "is_rest")]
    method: String,
    /// Each gyro's scale factor relative to the array (absent: all 1); the filters divide
    /// the readings by it.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    scale: Vec<f64>,
    /// What the differences showed (a calibration from motion only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    differences: Option<DifferencesJson>,
}

fn rest() -> String {
    "rest".into()
}

fn is_rest(m: &str) -> bool {
    m == "rest"
}

#[derive(Serialize, Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
struct DifferencesJson {
    /// Each scale factor's one-sigma error.
    scale_sigma: Vec<f64>,
    /// The differences' mean squared change where the motion is largest over where it is
    /// smallest: 1 for noise; above `leak_limit` they hold some of the motion.
    leak: f64,
    leak_limit: f64,
    /// The array mean's standard deviation, deg/s.
    motion_std_dps: f64,
    /// What showed that the recording moves.
    moves: String,
}

fn rows(m: &[f64], n: usize) -> Vec<Vec<f64>> {
    m.chunks(n).map(<[f64]>::to_vec).collect()
}

/// A calibration as the text of a `gyroarray.model/1` file (pretty JSON, a newline at the
/// end): `names` the gyros', `source` a note of where it came from, `rest_hz` the adaptive
/// filters' rest bandwidth and `ladder` their ladder, the paper filter's default tuning
/// `paper`.
pub fn calibration_to_json(
    cal: &Calibration,
    names: &[String],
    source: &str,
    ladder: &Ladder,
    rest_hz: f64,
    paper: (f64, &KalmanModel),
) -> Result<String, IoError> {
    calibration_to_json_mapped(cal, names, source, ladder, rest_hz, paper, &[])
}

/// [`calibration_to_json`] of a calibration read with the rotated sensors' `map`, which the
/// file keeps (see [`model_map`]).
#[allow(clippy::too_many_arguments)]
pub fn calibration_to_json_mapped(
    cal: &Calibration,
    names: &[String],
    source: &str,
    ladder: &Ladder,
    rest_hz: f64,
    paper: (f64, &KalmanModel),
    map: &[crate::AxisMap],
) -> Result<String, IoError> {
    let n = cal.gyros;
    let term =
        |f: &Option<NoiseFit>, pick: fn(&NoiseFit) -> &Term, k: f64| f.as_ref().map(|f| TermJson::of(pick(f), k));
    let (q, s) = (paper.1.q(), n + 1);
    let j = CalibrationJson {
        schema: MODEL_SCHEMA.into(),
        rate_hz: cal.rate_hz,
        samples: cal.samples,
        gyros: names.to_vec(),
        r_dps2: rows(&cal.r, n),
        q_bias_dps2: rows(&cal.q_bias, n),
        correlation: CorrelationJson { arw: rows(&cal.arw_correlation, n), rrw: rows(&cal.rrw_correlation, n) },
        gyro_terms: names
            .iter()
            .zip(&cal.fits)
            .map(|(name, f)| GyroJson {
                name: name.clone(),
                arw_deg_sqrt_h: term(f, |f| &f.arw, SQRT_S_PER_H),
                bias_instability_deg_h: term(f, |f| &f.bias_instability, S_PER_H),
                rrw_deg_h_sqrt_h: term(f, |f| &f.rrw, S_PER_H * SQRT_S_PER_H),
                quantization_deg: term(f, |f| &f.quantization, 1.0),
            })
            .collect(),
        fused: FusedJson {
            weights: cal.weights.clone(),
            arw_deg_sqrt_h: cal.fused.arw * SQRT_S_PER_H,
            bias_instability_deg_h: cal.fused.bias_instability * S_PER_H,
            rrw_deg_h_sqrt_h: cal.fused.rrw * S_PER_H * SQRT_S_PER_H,
            quantization_deg: cal.fused.quantization,
            white_variance_dps2: cal.fused.white_var,
        },
        sensor: SensorJson {
            bandwidth_hz: cal.sensor_bandwidth_hz,
            source: if cal.sensor_bandwidth_given { "given" } else { "estimated" }.into(),
            interval_hz: cal.sensor_interval_hz.map(|(a, b)| [a, b]),
            not_seen: cal.sensor_not_seen.map(|w| w.to_string()),
        },
        tuning: TuningJson {
            rest_bandwidth_hz: rest_hz,
            rungs: ladder
                .rungs()
                .iter()
                .map(|r| RungJson { motion: r.motion.name().into(), bandwidth_hz: r.bandwidth_hz })
                .collect(),
            paper_bandwidth_hz: paper.0,
            paper_q_w_dps2: q[n * s + n],
        },
        source: source.into(),
        map: map.iter().map(ToString::to_string).collect(),
        method: cal.method.name().into(),
        scale: if cal.scale.iter().all(|&v| v == 1.0) { Vec::new() } else { cal.scale.clone() },
        differences: cal.differences.as_deref().map(|d| DifferencesJson {
            scale_sigma: d.scale_sigma.clone(),
            leak: d.leak,
            leak_limit: gyroarray::filter::LEAK_RATIO,
            motion_std_dps: d.motion_std_dps,
            moves: d.moves.clone(),
        }),
    };
    serde_json::to_string_pretty(&j)
        .map(|t| t + "\n")
        .map_err(|e| IoError::data(Path::new(""), format!("the model does not serialise: {e}")))
}

fn parse_err(path: &Path, e: &serde_json::Error) -> IoError {
    IoError::Parse {
        path: path.to_path_buf(),
        line: e.line() as u64,
        column: e.column() as u64,
        why: e.to_string(),
        hint: None,
    }
}

/// A square matrix's values, row-major, or an error naming it.
fn square(path: &Path, name: &str, v: &[Vec<f64>]) -> Result<Vec<f64>, IoError> {
    if let Some((i, r)) = v.iter().enumerate().find(|(_, r)| r.len() != v.len()) {
        return Err(IoError::Data {
            hint: None,
            path: path.to_path_buf(),
            why: format!("`{name}` must be square: row {i} has {} values, there are {} rows", r.len(), v.len()),
        });
    }
    Ok(v.iter().flatten().copied().collect())
}

/// Parses a model file's text, of either kind (a calibration is known by its `schema`);
/// errors name the line and column, or the matrix and why.
pub fn parse_model(text: &str, path: &Path) -> Result<Model, IoError> {
    let value: serde_json::Value = serde_json::from_str(text).map_err(|e| parse_err(path, &e))?;
    match value.get("schema").and_then(|s| s.as_str()) {
        Some(MODEL_SCHEMA) => {
            let j: CalibrationJson = serde_json::from_str(text).map_err(|e| parse_err(path, &e))?;
            let n = j.gyros.len();
            let (r, qb) = (square(path, "r_dps2", &j.r_dps2)?, square(path, "q_bias_dps2", &j.q_bias_dps2)?);
            if r.len() != n * n || qb.len() != n * n {
                return Err(IoError::data(
                    path,
                    format!("`r_dps2` and `q_bias_dps2` must be {n} x {n}, one row per gyro"),
                ));
            }
            let f = &j.fused;
            let fused = ChannelNoise::new(
                f.arw_deg_sqrt_h / SQRT_S_PER_H,
                f.bias_instability_deg_h / S_PER_H,
                f.rrw_deg_h_sqrt_h / (S_PER_H * SQRT_S_PER_H),
                f.quantization_deg,
                f.white_variance_dps2,
            );
            let given = match j.sensor.source.as_str() {
                "given" => true,
                "estimated" => false,
                other => {
                    return Err(IoError::data(path, format!("sensor.source: `{other}`; one of estimated, given")));
                }
            };
            let mut cal = Calibration::from_parts(j.rate_hz, r, qb, fused, j.sensor.bandwidth_hz, given, j.samples)
                .map_err(|e| IoError::Config { path: path.to_path_buf(), source: e })?;
            cal.sensor_interval_hz = j.sensor.interval_hz.map(|[a, b]| (a, b));
            cal.method = match j.method.as_str() {
                "rest" => Method::Rest,
                "differences" => Method::Differences,
                other => {
                    return Err(IoError::data(path, format!("method: `{other}`; one of rest, differences")));
                }
            };
            if !j.scale.is_empty() {
                if j.scale.len() != n {
                    return Err(IoError::data(path, format!("`scale` has {} values for {n} gyros", j.scale.len())));
                }
                if let Some(v) = j.scale.iter().find(|v| !(v.is_finite() && **v > 0.0)) {
                    return Err(IoError::data(path, format!("`scale`: each factor finite and > 0, got {v}")));
                }
                cal.scale = j.scale;
            }
            Ok(Model::Calibration(cal, j.gyros))
        }
        Some(other) => Err(IoError::data(
            path,
            format!("schema `{other}` is not one this version reads (it reads {MODEL_SCHEMA})"),
        )),
        None => {
            let m: ModelFile = serde_json::from_str(text).map_err(|e| parse_err(path, &e))?;
            let (q, r, p0) = (square(path, "q", &m.q)?, square(path, "r", &m.r)?, square(path, "p0", &m.p0)?);
            KalmanModel::new(m.dt, q, r, m.x0, p0)
                .map(Model::Matrices)
                .map_err(|e| IoError::Config { path: path.to_path_buf(), source: e })
        }
    }
}

/// Reads and parses a model file of either kind.
pub fn load_model(path: &Path) -> Result<Model, IoError> {
    let text = std::fs::read_to_string(path).map_err(|e| IoError::io(path, e))?;
    parse_model(&text, path)
}

/// The rotated sensors' map a model file was calibrated with (empty: none, or a file of
/// explicit matrices); an entry that does not read is an error naming the file.
pub fn model_map(path: &Path) -> Result<Vec<crate::AxisMap>, IoError> {
    let text = std::fs::read_to_string(path).map_err(|e| IoError::io(path, e))?;
    parse_model_map(&text, path)
}

/// [`model_map`] of a model file's text (`path` names it in errors).
pub fn parse_model_map(text: &str, path: &Path) -> Result<Vec<crate::AxisMap>, IoError> {
    let v: serde_json::Value = serde_json::from_str(text).map_err(|e| IoError::data(path, format!("not JSON: {e}")))?;
    let Some(list) = v.get("map") else { return Ok(Vec::new()) };
    let entries =
        list.as_array().ok_or_else(|| IoError::data(path, "`map`: a list of COLUMN=AXIS strings expected"))?;
    entries
        .iter()
        .map(|e| {
            e.as_str()
                .ok_or_else(|| "a string expected".to_string())
                .and_then(str::parse::<crate::AxisMap>)
                .map_err(|why| IoError::data(path, format!("`map`: {why}")))
        })
        .collect()
}

/// Parses an explicit-matrices model file's text; errors name the line and column, or the
/// matrix and why.
pub fn parse_kalman_model(text: &str, path: &Path) -> Result<KalmanModel, IoError> {
    match parse_model(text, path)? {
        Model::Matrices(m) => Ok(m),
        Model::Calibration(..) => {
            Err(IoError::data(path, "a calibration, not explicit matrices: it tunes the filters (load_model)"))
        }
    }
}

/// Reads and parses an explicit-matrices model file.
pub fn load_kalman_model(path: &Path) -> Result<KalmanModel, IoError> {
    let text = std::fs::read_to_string(path).map_err(|e| IoError::io(path, e))?;
    parse_kalman_model(&text, path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_a_model_and_names_what_is_wrong() {
        let ok = r#"{"dt":0.01,"q":[[1e-6,0],[0,1e-3]],"r":[[0.01]],"x0":[0,0],"p0":[[1,0],[0,1]]}"#;
        let m = parse_kalman_model(ok, Path::new("m.json")).expect("valid");
        assert_eq!(m.gyros(), 1);
        let e = |t: &str| parse_kalman_model(t, Path::new("m.json")).unwrap_err().to_string();
        assert!(e("{\"dt\":0.01,\n\"q\": [[1]").contains("m.json:2:"));
        assert!(e(&ok.replace("[[0.01]]", "[[0.01, 0]]")).contains("`r` must be square"));
        assert!(e(&ok.replace("[[0.01]]", "[[-1]]")).contains("r:"));
        assert!(e(&ok.replace("\"dt\":0.01", "\"dt\":0.01,\"extra\":1")).contains("unknown field"));
        assert!(e(r#"{"schema":"gyroarray.model/9"}"#).contains("is not one this version reads"));
    }

    /// A calibration written and read back is the same calibration (but for each gyro's fit,
    /// which the file keeps for people and the filters do not use).
    #[test]
    fn a_calibration_round_trips() {
        let mut cfg = gyroarray::sim::presets::paper();
        cfg.samples = Some(150 * 120);
        let d = gyroarray::sim::ArraySim::new(&cfg).expect("valid").generate(2);
        let cols = d.columns();
        let refs: Vec<&[f64]> = cols.iter().map(Vec::as_slice).collect();
        let cal = Calibration::from_data(&refs, d.rate_hz, None).expect("calibrates");
        let names: Vec<String> = (1..=4).map(|i| format!("gyro_{i}")).collect();
        let ladder = gyroarray::filter::AdaptiveKalman::new(&cal, 0.5, true).expect("valid").ladder().clone();
        let paper = KalmanModel::from_calibration(&cal, None, &[]).expect("valid");
        let text = calibration_to_json(&cal, &names, "test", &ladder, 0.5, (2.0, &paper)).expect("writes");
        assert!(text.contains("\"schema\": \"gyroarray.model/1\""));
        let Model::Calibration(back, back_names) = parse_model(&text, Path::new("m.json")).expect("reads") else {
            panic!("a calibration")
        };
        assert_eq!(back_names, names);
        assert_eq!(
            (back.r.clone(), back.q_bias.clone(), back.weights.clone()),
            (cal.r.clone(), cal.q_bias.clone(), cal.weights.clone())
        );
        assert_eq!(back.sensor_bandwidth_hz, cal.sensor_bandwidth_hz);
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs().max(1e-300);
        assert!(close(back.fused.arw, cal.fused.arw) && close(back.fused.bias_instability, cal.fused.bias_instability));
        assert_eq!(back.fused.white_var, cal.fused.white_var);
        let bad = text.replace("\"source\": \"estimated\"", "\"source\": \"guessed\"");
        assert!(parse_model(&bad, Path::new("m.json")).unwrap_err().to_string().contains("sensor.source"));
    }
}
