//! The header line, and what its column names say: the time column and its unit, rad/s
//! columns (the other roles: [`crate::classify`]).

/// The text of a candidate header line: None when it is blank (the header is the first line
/// that is not); a byte-order mark and the spaces around are dropped. Binary data is an error
/// saying so, with a byte offset in the line, instead of a header of mojibake: a NUL or
/// another control byte (tab and CR aside), or bytes that are not UTF-8 making up more than a
/// tenth of the line (a few, as a logger writing `°/s` in Latin-1 does, are read lossily).
pub(crate) fn header_text(line: &[u8]) -> Result<Option<String>, String> {
    if let Some(at) = line.iter().position(|&b| b < 0x20 && b != b'\t' && b != b'\r') {
        return Err(format!("not text: a control byte 0x{:02x} at byte {at} of the first line", line[at]));
    }
    let text = String::from_utf8_lossy(line);
    let bad = text.chars().filter(|&c| c == char::REPLACEMENT_CHARACTER).count();
    if bad > 0 && bad * 10 > text.chars().count() {
        let at = std::str::from_utf8(line).err().map_or(0, |e| e.valid_up_to());
        return Err(format!("not text: bytes that are not UTF-8 from byte {at} of the first line"));
    }
    let text = text.trim_start_matches('\u{feff}').trim();
    Ok((!text.is_empty()).then(|| text.to_string()))
}

/// Seconds per unit of a time column, from its name: `[ns]`, `_ns`, `(ns)` and the like for
/// ns, us (or µs) and ms, Xsens DOT's `SampleTimeFine` in us; otherwise seconds.
pub fn time_unit_from_name(name: &str) -> f64 {
    let n = name.to_ascii_lowercase().replace('µ', "u");
    if n == "sampletimefine" {
        return 1e-6;
    }
    // `TimeUS` (ArduPilot), `timestampNs`: a time word glued to its unit.
    let glued = |u: &str| ["time", "timestamp"].iter().any(|w| n.strip_prefix(w) == Some(u));
    let has = |u: &str| {
        n.contains(&format!("[{u}]"))
            || n.contains(&format!("({u})"))
            || n.ends_with(&format!("_{u}"))
            || n == u
            || glued(u)
    };
    if has("ns") {
        1e-9
    } else if has("us") {
        1e-6
    } else if has("ms") {
        1e-3
    } else {
        1.0
    }
}

/// Whether a column's header names rad/s.
pub fn names_rad_per_s(name: &str) -> bool {
    let n = name.to_ascii_lowercase();
    ["rad s^-1", "rad/s", "rad s-1", "_rads", "_rad_s", "(rads)", "[rads]"].iter().any(|u| n.contains(u))
}

pub(crate) fn looks_like_time(name: &str) -> bool {
    let n = name.to_ascii_lowercase();
    n == "t"
        || n.starts_with("time")
        || n.starts_with("timestamp")
        || n == "sampletimefine"
        || n == "datetime"
        || n == "date_time"
        || n.starts_with("loggingtime")
}
