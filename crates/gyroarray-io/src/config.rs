use crate::{IoError, read_profile_csv};
use gyroarray::sim::{ProfileSpec, SimConfig};
use std::path::Path;

/// 1-based (line, column) of byte `offset` in `text`.
pub(crate) fn line_col(text: &str, offset: usize) -> (u64, u64) {
    let before = &text[..offset.min(text.len())];
    let line = before.bytes().filter(|&b| b == b'\n').count() as u64 + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) as u64 + 1;
    (line, col)
}

/// The dotted key assigned on the line holding byte `offset` (e.g. `sensor.bandwidth_hz`),
/// read from the text: the table header above it and the name before `=`.
fn key_at(text: &str, offset: usize) -> Option<String> {
    let start = text[..offset.min(text.len())].rfind('\n').map_or(0, |i| i + 1);
    let line = text[start..].lines().next().unwrap_or("");
    let key = line.split_once('=')?.0.trim();
    if key.is_empty() || key.starts_with('#') {
        return None;
    }
    let table = text[..start]
        .lines()
        .rev()
        .map(str::trim)
        .find(|l| l.starts_with('['))
        .map(|l| l.trim_matches(|c| c == '[' || c == ']').trim().to_string());
    Some(match table {
        Some(t) if !t.is_empty() => format!("{t}.{key}"),
        _ => key.to_string(),
    })
}

/// Parses a simulation config from TOML text; `path` names it in errors and anchors a CSV
/// profile's relative path. Unknown keys, wrong types and malformed TOML are errors with line
/// and column. Values are checked later, by `gyroarray::sim::ArraySim::new`.
pub fn parse_sim_config(text: &str, path: &Path) -> Result<SimConfig, IoError> {
    let mut cfg: SimConfig = toml::from_str(text).map_err(|e| {
        let (line, column) = e.span().map_or((1, 1), |s| line_col(text, s.start));
        let message = e.message().trim_end();
        let why = match e.span().and_then(|s| key_at(text, s.start)) {
            Some(key) if !message.contains(&format!("`{key}`")) && !message.starts_with("unknown field") => {
                format!("{key}: {message}")
            }
            _ => message.to_string(),
        };
        IoError::parse(path, line, column, why)
    })?;
    if let Some(ProfileSpec::Csv { path: p }) = &cfg.profile {
        let base = path.parent().unwrap_or(Path::new("."));
        let points = read_profile_csv(&base.join(p))?;
        cfg.profile = Some(ProfileSpec::Table { points });
    }
    Ok(cfg)
}

/// Reads and parses a simulation config file (see [`parse_sim_config`]).
pub fn load_sim_config(path: &Path) -> Result<SimConfig, IoError> {
    let text = std::fs::read_to_string(path).map_err(|e| IoError::io(path, e))?;
    parse_sim_config(&text, path)
}

/// The config as TOML text (e.g. to print a preset as a starting point for a file).
pub fn config_to_toml(cfg: &SimConfig) -> Result<String, toml::ser::Error> {
    toml::to_string_pretty(cfg)
}

#[cfg(test)]
mod tests {
    use super::*;
    use gyroarray::sim::{ArraySim, Correlation};

    #[test]
    fn parses_a_full_config() {
        let text = r#"
preset = "paper"
rate_hz = 200.0
duration_s = 10
gyros = 2
[noise]
arw_deg_sqrt_h = 0.3
[correlation]
arw = [[1.0, 0.2], [0.2, 1.0]]
rrw = 0.1
[profile]
type = "sine"
amplitude_dps = 20
frequency_hz = 0.1
[[gyro]]
noise = { rrw_deg_h_sqrt_h = 10 }
[[gyro]]
sensor = { turn_on_bias_dps = 0.5 }
"#;
        let cfg = parse_sim_config(text, Path::new("x.toml")).unwrap();
        assert_eq!(cfg.correlation.rrw, Some(Correlation::Uniform(0.1)));
        assert_eq!(cfg.per_gyro.len(), 2);
        let sim = ArraySim::new(&cfg).unwrap();
        assert_eq!(sim.gyro_count(), 2);
        assert_eq!(sim.samples(), 2000);
        // The preset's bias instability survives, the file's ARW replaces the preset's.
        let g = &sim.gyros()[0];
        assert!((g.noise.arw.deg_per_sqrt_h() - 0.3).abs() < 1e-15);
        assert!((g.noise.bias_instability.deg_per_h() - 222.79).abs() < 1e-9);
        assert!((sim.gyros()[0].noise.rrw.deg_per_h_per_sqrt_h() - 10.0).abs() < 1e-12);
        assert!((sim.gyros()[1].noise.rrw.deg_per_h_per_sqrt_h() - 200.0).abs() < 1e-12);
        assert_eq!(sim.gyros()[1].turn_on_bias_dps, 0.5);
    }

    #[test]
    fn unknown_key_names_line_and_key() {
        let text = "rate_hz = 100\n[noise]\narw_deg_sqrt_h = 0.3\nbias_instabilty_deg_h = 4\n";
        let e = parse_sim_config(text, Path::new("bad.toml")).unwrap_err().to_string();
        assert!(e.starts_with("bad.toml:4:1:"), "{e}");
        assert!(e.contains("bias_instabilty_deg_h"), "{e}");
        let e = parse_sim_config("rate_hz = \"fast\"\n", Path::new("t.toml")).unwrap_err().to_string();
        assert!(e.starts_with("t.toml:1:11: rate_hz: invalid type"), "{e}");
        let e = parse_sim_config("[sensor]\nbandwidth_hz = \"x\"\n", Path::new("t.toml")).unwrap_err().to_string();
        assert!(e.starts_with("t.toml:2:16: sensor.bandwidth_hz: invalid type"), "{e}");
        let e = parse_sim_config("[profile]\ntype = \"spiral\"\n", Path::new("p.toml")).unwrap_err().to_string();
        assert!(e.contains("spiral"), "{e}");
        let e = parse_sim_config("[correlation]\narw = \"high\"\n", Path::new("c.toml")).unwrap_err().to_string();
        assert!(e.contains("correlation coefficient"), "{e}");
    }

    #[test]
    fn line_col_counts() {
        assert_eq!(line_col("ab\ncd", 0), (1, 1));
        assert_eq!(line_col("ab\ncd", 4), (2, 2));
    }
}
