use crate::IoError;
use gyroarray::sim::ProfileSpec;
use std::path::Path;

/// A `--profile` spec that does not parse.
#[derive(Debug, thiserror::Error)]
pub enum ProfileSpecError {
    /// Not one of the forms.
    #[error("expected static, static:RATE_DPS, sine:AMPLITUDE_DPS:FREQ_HZ[:PHASE_DEG] or csv:FILE, got `{0}`")]
    Syntax(String),
    /// The table file of `csv:FILE`.
    #[error(transparent)]
    File(#[from] IoError),
}

/// A true-rate profile as the CLI's `--profile` writes it: `static`, `static:RATE_DPS`,
/// `sine:AMPLITUDE_DPS:FREQ_HZ[:PHASE_DEG]`, or `csv:FILE` (columns time_s,rate_dps, read
/// here).
pub fn parse_profile_spec(spec: &str) -> Result<ProfileSpec, ProfileSpecError> {
    let bad = || ProfileSpecError::Syntax(spec.to_string());
    let num = |s: &str| s.trim().parse::<f64>().map_err(|_| bad());
    let parts: Vec<&str> = spec.splitn(2, ':').collect();
    match parts.as_slice() {
        ["static"] => Ok(ProfileSpec::Static { rate_dps: 0.0 }),
        ["static", r] => Ok(ProfileSpec::Static { rate_dps: num(r)? }),
        ["sine", rest] => {
            let v: Vec<&str> = rest.split(':').collect();
            match v.as_slice() {
                [a, f] | [a, f, _] => Ok(ProfileSpec::Sine {
                    amplitude_dps: num(a)?,
                    frequency_hz: num(f)?,
                    phase_deg: if v.len() == 3 { num(v[2])? } else { 0.0 },
                    offset_dps: 0.0,
                }),
                _ => Err(bad()),
            }
        }
        ["csv", path] => Ok(ProfileSpec::Table { points: read_profile_csv(path.as_ref())? }),
        _ => Err(bad()),
    }
}

/// Parses a rate profile: CSV with two columns, time in s and true rate in deg/s, an optional
/// header line (e.g. `time_s,rate_dps`), times strictly increasing.
pub fn parse_profile_csv(text: &str, path: &Path) -> Result<Vec<[f64; 2]>, IoError> {
    let err = |line: usize, column: u64, why: String| IoError::Parse {
        hint: None,
        path: path.to_path_buf(),
        line: line as u64 + 1,
        column,
        why,
    };
    let mut points: Vec<[f64; 2]> = Vec::new();
    for (ln, raw) in text.lines().enumerate() {
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if fields.len() != 2 {
            return Err(err(ln, 1, format!("expected 2 columns (time_s,rate_dps), found {}", fields.len())));
        }
        let parsed: Vec<Result<f64, _>> = fields.iter().map(|f| f.parse::<f64>()).collect();
        if points.is_empty() && parsed.iter().all(Result::is_err) && ln == raw_first_data(text) {
            continue; // header
        }
        let mut p = [0.0; 2];
        let mut column = 1u64;
        for (k, (f, v)) in fields.iter().zip(parsed).enumerate() {
            match v {
                Ok(x) if x.is_finite() => p[k] = x,
                _ => {
                    let what = if k == 0 { "a time in seconds" } else { "a rate in deg/s" };
                    return Err(err(ln, column, format!("expected {what}, found `{f}`")));
                }
            }
            column += f.len() as u64 + 1;
        }
        if let Some(last) = points.last()
            && p[0] <= last[0]
        {
            return Err(err(ln, 1, format!("time {} s does not increase after {} s", p[0], last[0])));
        }
        points.push(p);
    }
    if points.is_empty() {
        return Err(IoError::Parse {
            hint: None,
            path: path.to_path_buf(),
            line: 1,
            column: 1,
            why: "no data rows: expected lines of time_s,rate_dps".into(),
        });
    }
    Ok(points)
}

/// Index of the first line that is neither blank nor a comment.
fn raw_first_data(text: &str) -> usize {
    text.lines()
        .position(|l| {
            let l = l.trim();
            !l.is_empty() && !l.starts_with('#')
        })
        .unwrap_or(0)
}

/// Reads a rate profile file (see [`parse_profile_csv`]).
pub fn read_profile_csv(path: &Path) -> Result<Vec<[f64; 2]>, IoError> {
    let text = std::fs::read_to_string(path).map_err(|e| IoError::io(path, e))?;
    parse_profile_csv(&text, path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_and_rejects() {
        let p = Path::new("prof.csv");
        let pts = parse_profile_csv("time_s,rate_dps\n0,0\n1, 10\n\n2,5\n", p).unwrap();
        assert_eq!(pts, vec![[0.0, 0.0], [1.0, 10.0], [2.0, 5.0]]);
        let e = parse_profile_csv("time_s,rate_dps\n0,0\n1,fast\n", p).unwrap_err().to_string();
        assert_eq!(e, "prof.csv:3:3: expected a rate in deg/s, found `fast`");
        let e = parse_profile_csv("0,0\n0,1\n", p).unwrap_err().to_string();
        assert!(e.starts_with("prof.csv:2:1: time 0 s does not increase"), "{e}");
        let e = parse_profile_csv("0,0,1\n", p).unwrap_err().to_string();
        assert!(e.contains("expected 2 columns"), "{e}");
        assert!(parse_profile_csv("time_s,rate_dps\n", p).is_err());
        assert!(parse_profile_csv("0,NaN\n", p).is_err());
    }
}
