//! The `--model` file of the Kalman filters: explicit discrete matrices for N gyros, state
//! order [b_1 .. b_N, w], rates in deg/s:
//!
//! ```json
//! {"dt": 0.01, "q": [[..]] (N+1)x(N+1), "r": [[..]] NxN, "x0": [..] (N+1), "p0": [[..]] (N+1)x(N+1)}
//! ```

use crate::error::IoError;
use gyroarray::filter::KalmanModel;
use serde::Deserialize;
use std::path::Path;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ModelFile {
    dt: f64,
    q: Vec<Vec<f64>>,
    r: Vec<Vec<f64>>,
    x0: Vec<f64>,
    p0: Vec<Vec<f64>>,
}

/// Parses a model file's text; errors name the line and column, or the matrix and why.
pub fn parse_kalman_model(text: &str, path: &Path) -> Result<KalmanModel, IoError> {
    let m: ModelFile = serde_json::from_str(text).map_err(|e| IoError::Parse {
        hint: None,
        path: path.to_path_buf(),
        line: e.line() as u64,
        column: e.column() as u64,
        why: e.to_string(),
    })?;
    let rows = |name: &str, v: &[Vec<f64>]| -> Result<Vec<f64>, IoError> {
        if let Some((i, r)) = v.iter().enumerate().find(|(_, r)| r.len() != v.len()) {
            return Err(IoError::Data {
                hint: None,
                path: path.to_path_buf(),
                why: format!("`{name}` must be square: row {i} has {} values, there are {} rows", r.len(), v.len()),
            });
        }
        Ok(v.iter().flatten().copied().collect())
    };
    let (q, r, p0) = (rows("q", &m.q)?, rows("r", &m.r)?, rows("p0", &m.p0)?);
    KalmanModel::new(m.dt, q, r, m.x0, p0).map_err(|e| IoError::Config { path: path.to_path_buf(), source: e })
}

/// Reads and parses a model file.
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
    }
}
