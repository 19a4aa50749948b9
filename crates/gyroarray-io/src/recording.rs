//! Rate recordings in: CSV with a header, and raw little-endian f64.

use crate::IoError;
use std::io::{BufRead, Read};
use std::path::{Path, PathBuf};

/// Channels of rate data sampled together.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    /// Where it came from (for messages).
    pub source: PathBuf,
    /// Channel names.
    pub names: Vec<String>,
    /// One vector of samples per channel.
    pub channels: Vec<Vec<f64>>,
    /// Sample rate, Hz.
    pub rate_hz: f64,
}

/// Which columns of a CSV to read.
#[derive(Debug, Clone, PartialEq)]
pub enum Columns {
    /// Every column except the time column and a column named `truth` (the true rate of a
    /// simulation).
    All,
    /// Columns by header name or 1-based index.
    Named(Vec<String>),
}

/// How to read a CSV recording.
#[derive(Debug, Clone, PartialEq)]
pub struct CsvOptions {
    /// Columns to read.
    pub columns: Columns,
    /// Name of the time column; None with a `rate_hz` means no time column. When the default
    /// `time_s` is absent, a column named like a time (`time...`, `timestamp...`, `t`) is
    /// taken.
    pub time_column: Option<String>,
    /// Sample rate, Hz, when there is no time column.
    pub rate_hz: Option<f64>,
    /// Multiply every value by this (e.g. rad/s to deg/s, or LSB to deg/s).
    pub scale: f64,
    /// Columns whose header names rad/s (`[rad s^-1]`, `rad/s`, `_rads`, ...) are converted
    /// to deg/s (before `scale`).
    pub auto_units: bool,
    /// Field separator; None: detected from the first line (`,` `;` tab, else whitespace).
    pub delimiter: Option<Delimiter>,
    /// Seconds per unit of the time column; None: from its name (`[ns]`, `_ms`, `(us)`, ..),
    /// else seconds.
    pub time_unit_s: Option<f64>,
}

impl Default for CsvOptions {
    fn default() -> Self {
        Self {
            columns: Columns::All,
            time_column: Some("time_s".into()),
            rate_hz: None,
            scale: 1.0,
            auto_units: false,
            delimiter: None,
            time_unit_s: None,
        }
    }
}

/// How the fields of a line are separated.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Delimiter {
    /// One byte (`,`, `;`, tab, ...).
    Byte(u8),
    /// Runs of spaces or tabs.
    Whitespace,
}

impl Delimiter {
    /// The delimiter a line uses: the most frequent of `,` `;` tab, else whitespace.
    pub fn detect(line: &str) -> Self {
        let count = |c: char| line.matches(c).count();
        let best = [',', ';', '\t'].into_iter().map(|c| (count(c), c)).max_by_key(|&(n, _)| n);
        match best {
            Some((n, c)) if n > 0 => Delimiter::Byte(c as u8),
            _ => Delimiter::Whitespace,
        }
    }

    fn split<'a>(self, line: &'a str, out: &mut Vec<&'a str>) {
        out.clear();
        match self {
            Delimiter::Byte(b) => out.extend(line.split(b as char)),
            Delimiter::Whitespace => out.extend(line.split_whitespace()),
        }
    }
}

/// Seconds per unit of a time column, from its name: `[ns]`, `_ns`, `(ns)` and the like for
/// ns, us (or µs) and ms; otherwise seconds.
pub fn time_unit_from_name(name: &str) -> f64 {
    let n = name.to_ascii_lowercase().replace('µ', "u");
    let has = |u: &str| {
        n.contains(&format!("[{u}]")) || n.contains(&format!("({u})")) || n.ends_with(&format!("_{u}")) || n == u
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

/// Whether a column's header names an accelerometer (left out of `Columns::All`).
fn names_acceleration(name: &str) -> bool {
    let n = name.to_ascii_lowercase();
    ["m s^-2", "m/s^2", "m/s2", "m s-2"].iter().any(|u| n.contains(u))
        || n.starts_with("a_rs_s")
        || n.starts_with("acc")
}

fn looks_like_time(name: &str) -> bool {
    let n = name.to_ascii_lowercase();
    n == "t" || n.starts_with("time") || n.starts_with("timestamp")
}

fn parse_err(path: &Path, line: u64, column: u64, why: String) -> IoError {
    IoError::Parse { path: path.to_path_buf(), line, column, why }
}

/// What a streamed CSV turned out to hold.
#[derive(Debug, Clone, PartialEq)]
pub struct CsvInfo {
    /// Names of the columns read.
    pub names: Vec<String>,
    /// Sample rate, Hz.
    pub rate_hz: f64,
    /// Data rows.
    pub rows: usize,
    /// The time stamps' steps, when there is a time column.
    pub steps: Option<TimeSteps>,
}

/// Statistics of the steps between time stamps, s.
#[derive(Debug, Clone, PartialEq)]
pub struct TimeSteps {
    /// Smallest step.
    pub min_s: f64,
    /// Largest step.
    pub max_s: f64,
    /// Mean step.
    pub mean_s: f64,
    /// Standard deviation of the steps (the jitter).
    pub std_s: f64,
    /// Steps longer than 1.5 times the mean: samples missing.
    pub gaps: usize,
    /// Line of the first such step (the sample after the gap).
    pub first_gap_line: Option<u64>,
    /// Time span covered by those gaps, s.
    pub gap_time_s: f64,
}

/// Reads a CSV recording with a header line. With a time column the rate is the sample count
/// over the time span, and time must increase; otherwise `rate_hz` is required.
pub fn read_csv<R: BufRead>(input: R, path: &Path, opts: &CsvOptions) -> Result<Recording, IoError> {
    let mut channels: Vec<Vec<f64>> = Vec::new();
    let info = for_each_csv_row(
        input,
        path,
        opts,
        |_| (),
        |row| {
            if channels.is_empty() {
                channels = vec![Vec::new(); row.len()];
            }
            for (c, v) in channels.iter_mut().zip(row) {
                c.push(*v);
            }
        },
    )?;
    Ok(Recording { source: path.to_path_buf(), names: info.names, channels, rate_hz: info.rate_hz })
}

/// Streams a CSV recording row by row without keeping it: `on_header` gets the names of the
/// columns read, `on_row` each row's values of those columns (scaled). Same checks and
/// errors as [`read_csv`]; memory does not grow with the file.
pub fn for_each_csv_row<R: BufRead>(
    mut input: R,
    path: &Path,
    opts: &CsvOptions,
    mut on_header: impl FnMut(&[String]),
    mut on_row: impl FnMut(&[f64]),
) -> Result<CsvInfo, IoError> {
    let mut line = String::new();
    let mut ln: u64 = 0;
    let io = |e: std::io::Error| IoError::io(path, e);
    // Header: the first non-empty line.
    let header = loop {
        line.clear();
        if input.read_line(&mut line).map_err(io)? == 0 {
            return Err(parse_err(path, ln.max(1), 1, "empty file: expected a header line and data".into()));
        }
        ln += 1;
        if !line.trim().is_empty() {
            break line.trim().to_string();
        }
    };
    let delim = opts.delimiter.unwrap_or_else(|| Delimiter::detect(&header));
    let mut head: Vec<&str> = Vec::new();
    delim.split(&header, &mut head);
    let mut names: Vec<String> = head.iter().map(|s| s.trim().trim_start_matches('#').trim().to_string()).collect();
    // No header: the first line is data; the columns are named by their 1-based index.
    let headerless = names.iter().all(|n| n.parse::<f64>().is_ok());
    let first_data = if headerless {
        names = (1..=names.len()).map(|i| i.to_string()).collect();
        Some(header.clone())
    } else {
        None
    };
    // The default time column may go by another name (`timestamp [ns]` in EuRoC).
    let time_name = match &opts.time_column {
        Some(t) if t == "time_s" && !names.iter().any(|n| n == t) => {
            names.iter().find(|n| looks_like_time(n)).cloned().or(Some(t.clone()))
        }
        other => other.clone(),
    };
    let time_idx = match (&time_name, opts.rate_hz) {
        (Some(_), None) if headerless => {
            return Err(parse_err(path, ln, 1, "no header line: give --rate (and --columns by 1-based index)".into()));
        }
        (Some(t), None) => Some(names.iter().position(|n| n == t).ok_or_else(|| {
            parse_err(
                path,
                ln,
                1,
                format!("no time column `{t}` in the header {names:?}; name it with --time-column or give --rate"),
            )
        })?),
        (Some(t), Some(_)) => names.iter().position(|n| n == t),
        (None, _) => None,
    };
    if time_idx.is_none() && opts.rate_hz.is_none() {
        return Err(parse_err(path, ln, 1, "no time column: give --rate".into()));
    }
    let picked: Vec<usize> = match &opts.columns {
        Columns::All => (0..names.len())
            .filter(|&i| Some(i) != time_idx && names[i] != "truth" && !names_acceleration(&names[i]))
            .collect(),
        Columns::Named(list) => {
            let mut v = Vec::new();
            for c in list {
                let idx = match names.iter().position(|n| n == c) {
                    Some(i) => i,
                    None => match c.parse::<usize>() {
                        Ok(k) if k >= 1 && k <= names.len() => k - 1,
                        _ => {
                            return Err(parse_err(
                                path,
                                ln,
                                1,
                                format!("no column `{c}`: the header has {names:?} (or give a 1-based index)"),
                            ));
                        }
                    },
                };
                v.push(idx);
            }
            v
        }
    };
    if picked.is_empty() {
        return Err(parse_err(path, ln, 1, "no data columns besides the time column".into()));
    }
    let picked_names: Vec<String> = picked.iter().map(|&i| names[i].clone()).collect();
    let scales: Vec<f64> = picked
        .iter()
        .map(|&i| {
            let unit = if opts.auto_units && names_rad_per_s(&names[i]) { gyroarray::units::DEG_PER_RAD } else { 1.0 };
            unit * opts.scale
        })
        .collect();
    let time_unit = match (opts.time_unit_s, time_idx) {
        (Some(u), _) => u,
        (None, Some(ti)) => time_unit_from_name(&names[ti]),
        (None, None) => 1.0,
    };
    on_header(&picked_names);
    let mut row: Vec<f64> = vec![0.0; picked.len()];
    let (mut rows, mut t_first, mut t_last) = (0usize, f64::NAN, f64::NAN);
    let mut t_base: Option<i64> = None;
    let mut steps = StepStats::default();
    let mut pending = first_data;
    if pending.is_some() {
        ln -= 1;
    }
    loop {
        line.clear();
        if let Some(first) = pending.take() {
            line.push_str(&first);
        } else if input.read_line(&mut line).map_err(io)? == 0 {
            break;
        }
        ln += 1;
        let text = line.trim_end_matches(['\n', '\r']);
        if text.trim().is_empty() {
            continue;
        }
        let mut fields: Vec<&str> = Vec::with_capacity(names.len());
        delim.split(text, &mut fields);
        if fields.len() != names.len() {
            return Err(parse_err(
                path,
                ln,
                1,
                format!("expected {} fields as in the header, found {}", names.len(), fields.len()),
            ));
        }
        let col_of = |i: usize| -> u64 {
            // The byte offset of field i in the line (1-based).
            (fields[i].as_ptr() as usize - text.as_ptr() as usize) as u64 + 1
        };
        let num = |i: usize| -> Result<f64, IoError> {
            let f = fields[i].trim();
            match f.parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(v),
                Ok(v) => {
                    Err(parse_err(path, ln, col_of(i), format!("column `{}`: {v} is not a finite number", names[i])))
                }
                Err(_) => Err(parse_err(
                    path,
                    ln,
                    col_of(i),
                    format!("column `{}`: expected a number, found `{f}`", names[i]),
                )),
            }
        };
        if let Some(ti) = time_idx {
            // Integer stamps (EuRoC's ns since 1970, about 1.4e18) are taken relative to the
            // first one exactly, before they become doubles.
            let t = match fields[ti].trim().parse::<i64>().ok().filter(|_| rows == 0 || t_base.is_some()).ok_or(()) {
                Ok(v) => {
                    let base = *t_base.get_or_insert(v);
                    v.wrapping_sub(base) as f64 * time_unit
                }
                Err(_) => (num(ti)? - t_base.map_or(0.0, |b| b as f64)) * time_unit,
            };
            if rows > 0 && t <= t_last {
                let prev = t_last / time_unit + t_base.map_or(0.0, |b| b as f64);
                let (now, unit) = (fields[ti].trim(), if time_unit == 1.0 { " s" } else { "" });
                return Err(parse_err(
                    path,
                    ln,
                    col_of(ti),
                    format!("time {now}{unit} does not increase after {prev}{unit}"),
                ));
            }
            if rows == 0 {
                t_first = t;
            } else {
                let dt = t - t_last;
                steps.push(dt, ln);
            }
            t_last = t;
        }
        for (c, &i) in picked.iter().enumerate() {
            row[c] = num(i)? * scales[c];
        }
        on_row(&row);
        rows += 1;
    }
    if rows == 0 {
        return Err(parse_err(path, ln, 1, "no data rows after the header".into()));
    }
    let rate_hz = match opts.rate_hz {
        Some(r) => r,
        None if time_idx.is_some() && rows >= 2 => (rows - 1) as f64 / (t_last - t_first),
        None => return Err(parse_err(path, ln, 1, "one sample: a rate needs at least two time stamps".into())),
    };
    let steps = time_idx.and_then(|_| steps.finish());
    Ok(CsvInfo { names: picked_names, rate_hz, rows, steps })
}

/// Running step statistics (Welford), and the steps over 1.5 mean, found in a second look
/// at the long steps kept (at most a few thousand are kept; more are counted as gaps
/// against the mean of the first 1,000 steps).
#[derive(Debug, Default)]
struct StepStats {
    n: u64,
    mean: f64,
    m2: f64,
    min: f64,
    max: f64,
    /// (step, line) of steps over 1.5 times the running mean.
    long: Vec<(f64, u64)>,
}

impl StepStats {
    fn push(&mut self, dt: f64, line: u64) {
        self.n += 1;
        if self.n == 1 {
            (self.min, self.max) = (dt, dt);
        }
        self.min = self.min.min(dt);
        self.max = self.max.max(dt);
        let d = dt - self.mean;
        self.mean += d / self.n as f64;
        self.m2 += d * (dt - self.mean);
        if self.n > 1 && dt > 1.5 * self.mean && self.long.len() < 100_000 {
            self.long.push((dt, line));
        }
    }

    fn finish(self) -> Option<TimeSteps> {
        if self.n == 0 {
            return None;
        }
        let gaps: Vec<&(f64, u64)> = self.long.iter().filter(|(dt, _)| *dt > 1.5 * self.mean).collect();
        Some(TimeSteps {
            min_s: self.min,
            max_s: self.max,
            mean_s: self.mean,
            std_s: if self.n > 1 { (self.m2 / (self.n - 1) as f64).sqrt() } else { 0.0 },
            gaps: gaps.len(),
            first_gap_line: gaps.first().map(|g| g.1),
            gap_time_s: gaps.iter().map(|(dt, _)| dt - self.mean).sum(),
        })
    }
}

/// A vector for a long record, with room for `capacity` values, whose pages the kernel may
/// back with transparent huge pages (Linux, `madvise`): filling 80 MB then costs a few dozen
/// page faults instead of 20,000 (measured on this project's machine: 32 ms instead of 53 ms
/// to read 80 MB). Elsewhere, or for short records, a plain vector.
pub fn long_vec(capacity: usize) -> Vec<f64> {
    let v: Vec<f64> = Vec::with_capacity(capacity);
    #[cfg(target_os = "linux")]
    {
        const HUGE: usize = 1 << 21;
        let p = v.as_ptr() as usize;
        let (start, end) = (p.div_ceil(HUGE) * HUGE, (p + capacity * 8) / HUGE * HUGE);
        if capacity >= 4 * HUGE / 8 && end > start {
            // SAFETY: [start, end) lies inside the vector's own allocation; MADV_HUGEPAGE
            // only advises the kernel and never changes the memory's contents or validity.
            // Failure (e.g. no THP support) is harmless and ignored.
            unsafe {
                libc::madvise(start as *mut libc::c_void, end - start, libc::MADV_HUGEPAGE);
            }
        }
    }
    v
}

/// Reads raw little-endian f64 samples, `channels` interleaved. `size_hint` (the file's
/// length in bytes, when known) sizes the channels once ([`long_vec`]), with room for one
/// more value each (the Allan engine integrates in place and needs it).
pub fn read_raw_f64<R: Read>(
    input: R,
    path: &Path,
    channels: usize,
    rate_hz: f64,
    size_hint: Option<u64>,
) -> Result<Recording, IoError> {
    read_raw(input, path, channels, RawFormat::F64, rate_hz, size_hint)
}

/// [`read_raw_f64`] for any [`RawFormat`].
pub fn read_raw<R: Read>(
    input: R,
    path: &Path,
    channels: usize,
    format: RawFormat,
    rate_hz: f64,
    size_hint: Option<u64>,
) -> Result<Recording, IoError> {
    let channels = read_raw_interleaved(input, path, channels, format, size_hint)?;
    Ok(Recording {
        source: path.to_path_buf(),
        names: (1..=channels.len()).map(|i| format!("ch{i}")).collect(),
        channels,
        rate_hz,
    })
}

/// Frames decoded in chunks and dealt to the channels.
fn read_raw_interleaved<R: Read>(
    input: R,
    path: &Path,
    channels: usize,
    format: RawFormat,
    size_hint: Option<u64>,
) -> Result<Vec<Vec<f64>>, IoError> {
    let per_channel = size_hint.map_or(0, |b| (b / format.bytes() as u64 / channels.max(1) as u64) as usize + 1);
    let mut out: Vec<Vec<f64>> = (0..channels).map(|_| long_vec(per_channel)).collect();
    for_each_raw_frames(input, path, channels, format, |frames| {
        if let [one] = out.as_mut_slice() {
            one.extend_from_slice(frames);
        } else {
            for f in frames.chunks_exact(channels) {
                for (o, &v) in out.iter_mut().zip(f) {
                    o.push(v);
                }
            }
        }
    })?;
    Ok(out)
}

/// The error for a non-finite value at `value_index` (interleaved order).
fn not_finite(path: &Path, v: f64, value_index: usize, channels: usize, size: usize) -> IoError {
    IoError::Data {
        path: path.to_path_buf(),
        why: format!(
            "value {v} at byte offset {} (sample {}, channel {}) is not finite",
            value_index * size,
            value_index / channels,
            value_index % channels + 1
        ),
    }
}

/// Streams raw little-endian f64 samples, `channels` interleaved: `on_value(channel, value)`
/// for each. See [`for_each_raw_f64_frames`].
pub fn for_each_raw_f64<R: Read>(
    input: R,
    path: &Path,
    channels: usize,
    on_value: impl FnMut(usize, f64),
) -> Result<u64, IoError> {
    for_each_raw(input, path, channels, RawFormat::F64, on_value)
}

/// [`for_each_raw_f64`] for any [`RawFormat`].
pub fn for_each_raw<R: Read>(
    input: R,
    path: &Path,
    channels: usize,
    format: RawFormat,
    mut on_value: impl FnMut(usize, f64),
) -> Result<u64, IoError> {
    for_each_raw_frames(input, path, channels, format, |frames| {
        for f in frames.chunks_exact(channels) {
            for (c, &v) in f.iter().enumerate() {
                on_value(c, v);
            }
        }
    })
}

/// The sample type of a raw file (little-endian).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RawFormat {
    /// 8-byte floats.
    F64,
    /// 4-byte floats.
    F32,
    /// 2-byte signed integers (raw LSB; scale them with `--scale`).
    I16,
}

impl RawFormat {
    /// Bytes per value.
    pub fn bytes(self) -> usize {
        match self {
            RawFormat::F64 => 8,
            RawFormat::F32 => 4,
            RawFormat::I16 => 2,
        }
    }

    /// Its name (`f64`, `f32`, `i16`).
    pub fn name(self) -> &'static str {
        match self {
            RawFormat::F64 => "f64",
            RawFormat::F32 => "f32",
            RawFormat::I16 => "i16",
        }
    }

    #[inline]
    fn decode(self, b: &[u8]) -> f64 {
        match self {
            RawFormat::F64 => f64::from_le_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]]),
            RawFormat::F32 => f64::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
            RawFormat::I16 => f64::from(i16::from_le_bytes([b[0], b[1]])),
        }
    }
}

#[inline(always)]
fn decode_into(vals: &mut [f64], bytes: &[u8], format: RawFormat) {
    for (v, b) in vals.iter_mut().zip(bytes.chunks_exact(format.bytes())) {
        *v = format.decode(b);
    }
}

/// Streams raw little-endian f64 samples, `channels` interleaved, in 1 MiB chunks:
/// `on_frames(values)` with a whole number of frames each time. Returns the number of frames.
/// Non-finite values, an empty input and a length that is not a whole number of frames are
/// errors naming the byte offset.
pub fn for_each_raw_f64_frames<R: Read>(
    input: R,
    path: &Path,
    channels: usize,
    on_frames: impl FnMut(&[f64]),
) -> Result<u64, IoError> {
    for_each_raw_frames(input, path, channels, RawFormat::F64, on_frames)
}

/// [`for_each_raw_f64_frames`] for any [`RawFormat`] (values as f64).
pub fn for_each_raw_frames<R: Read>(
    mut input: R,
    path: &Path,
    channels: usize,
    format: RawFormat,
    mut on_frames: impl FnMut(&[f64]),
) -> Result<u64, IoError> {
    if channels == 0 {
        return Err(parse_err(path, 1, 1, "--channels must be >= 1".into()));
    }
    let size = format.bytes();
    let frame = size * channels;
    let chunk = (1 << 20) / frame * frame;
    let mut buf = vec![0u8; chunk];
    let mut values = vec![0.0f64; chunk / size];
    let mut have = 0usize; // bytes in buf not yet converted
    let mut done = 0u64; // bytes converted
    loop {
        let got = input.read(&mut buf[have..]).map_err(|e| IoError::io(path, e))?;
        have += got;
        let whole = have / frame * frame;
        if whole > 0 && (have == buf.len() || got == 0) {
            let vals = &mut values[..whole / size];
            // One loop per type (the match outside), so each decodes at memory speed.
            match format {
                RawFormat::F64 => decode_into(vals, &buf[..whole], RawFormat::F64),
                RawFormat::F32 => decode_into(vals, &buf[..whole], RawFormat::F32),
                RawFormat::I16 => decode_into(vals, &buf[..whole], RawFormat::I16),
            }
            if !vals.iter().fold(true, |ok, v| ok & v.is_finite()) {
                let i = vals.iter().position(|v| !v.is_finite()).unwrap_or(0);
                return Err(not_finite(path, vals[i], done as usize / size + i, channels, size));
            }
            on_frames(vals);
            buf.copy_within(whole..have, 0);
            done += whole as u64;
            have -= whole;
        }
        if got == 0 {
            break;
        }
    }
    let frame = frame as u64;
    let total = done + have as u64;
    if total == 0 {
        return Err(IoError::Data { path: path.to_path_buf(), why: "empty file".into() });
    }
    if total % frame != 0 {
        return Err(IoError::Data {
            path: path.to_path_buf(),
            why: format!(
                "{total} bytes is not a whole number of {channels}-channel {} frames ({frame} bytes); the last frame starts at byte offset {}",
                format.name(),
                total / frame * frame
            ),
        });
    }
    Ok(total / frame)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn csv(text: &str, opts: &CsvOptions) -> Result<Recording, String> {
        read_csv(text.as_bytes(), Path::new("d.csv"), opts).map_err(|e| e.to_string())
    }

    #[test]
    fn reads_columns_and_rate() {
        let r = csv("time_s,a,b\n0,1,2\n0.5,3,4\n1.0,5,6\n", &CsvOptions::default()).unwrap();
        assert_eq!(r.names, vec!["a", "b"]);
        assert_eq!(r.channels, vec![vec![1.0, 3.0, 5.0], vec![2.0, 4.0, 6.0]]);
        assert_eq!(r.rate_hz, 2.0);
        let o = CsvOptions { columns: Columns::Named(vec!["b".into(), "2".into()]), ..Default::default() };
        let r = csv("time_s,a,b\n0,1,2\n1,3,4\n", &o).unwrap();
        assert_eq!(r.channels, vec![vec![2.0, 4.0], vec![1.0, 3.0]]);
        let o = CsvOptions { time_column: None, rate_hz: Some(100.0), scale: 2.0, ..Default::default() };
        let r = csv("x\n1\n2\n", &o).unwrap();
        assert_eq!(r.channels, vec![vec![2.0, 4.0]]);
    }

    #[test]
    fn errors_name_line_and_column() {
        let d = CsvOptions::default();
        assert_eq!(csv("", &d).unwrap_err(), "d.csv:1:1: empty file: expected a header line and data");
        assert_eq!(csv("time_s,a\n", &d).unwrap_err(), "d.csv:1:1: no data rows after the header");
        assert_eq!(csv("time_s,a\n0,1\n1,x\n", &d).unwrap_err(), "d.csv:3:3: column `a`: expected a number, found `x`");
        assert_eq!(csv("time_s,a\n0,1\n1,NaN\n", &d).unwrap_err(), "d.csv:3:3: column `a`: NaN is not a finite number");
        assert_eq!(
            csv("time_s,a\n0,1\n1\n", &d).unwrap_err(),
            "d.csv:3:1: expected 2 fields as in the header, found 1"
        );
        assert!(csv("time_s,a\n1,1\n0.5,2\n", &d).unwrap_err().starts_with("d.csv:3:1: time 0.5 s does not increase"));
        assert!(csv("time_s,a\n0,1\n", &d).unwrap_err().contains("one sample"));
        assert!(csv("x,a\n0,1\n", &d).unwrap_err().contains("no time column `time_s`"));
        assert!(csv("1,2\n3,4\n", &d).unwrap_err().contains("no header line: give --rate"));
        let o = CsvOptions { columns: Columns::Named(vec!["z".into()]), ..Default::default() };
        assert!(csv("time_s,a\n0,1\n", &o).unwrap_err().contains("no column `z`"));
    }

    #[test]
    fn dialects_euroc_and_headerless_files_are_read() {
        let read = |text: &str, o: &CsvOptions| read_csv(text.as_bytes(), Path::new("d.csv"), o).expect("reads");
        let auto = CsvOptions { auto_units: true, ..Default::default() };
        // EuRoC's imu0/data.csv: ns timestamps, rad/s gyros, accelerometers left out.
        let euroc = "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],\
                     a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]\n\
                     1403636579758555392,-0.099134701513277898,0.14032447186034408,0.02722713633111154,8.1476917083333333,-0.37592158333333331,-2.4026292499999999\n\
                     1403636579763555584,-0.099134701513277898,0.13543755477235478,0.033335781729339832,8.033280791666666,-0.40861041666666664,-2.4026292499999999\n\
                     1403636579768555520,-0.098436569043522262,0.12775810124598366,0.029147326451072312,7.8208484999999994,-0.37592158333333331,-2.4026292499999999\n";
        let r = read(euroc, &auto);
        assert_eq!(r.names, vec!["w_RS_S_x [rad s^-1]", "w_RS_S_y [rad s^-1]", "w_RS_S_z [rad s^-1]"]);
        assert!((r.rate_hz - 200.0).abs() < 0.01, "{}", r.rate_hz);
        assert!((r.channels[0][0] - (-0.0991347015132779f64).to_degrees()).abs() < 1e-12);
        // Semicolons, a time in ms, spaces around fields.
        let r = read("time_ms; gx ; gy\n0; 1.5; 2\n10; 1.5; 2\n20; 1.5; 2\n", &auto);
        assert_eq!(r.names, vec!["gx", "gy"]);
        assert!((r.rate_hz - 100.0).abs() < 1e-9);
        // Tabs; whitespace-separated; a headerless file with a rate.
        assert_eq!(read("time_s\tg\n0\t1\n0.5\t2\n", &auto).channels, vec![vec![1.0, 2.0]]);
        assert_eq!(read("time_s  g\n0  1\n0.5   2\n", &auto).channels, vec![vec![1.0, 2.0]]);
        let o = CsvOptions { time_column: None, rate_hz: Some(10.0), ..auto.clone() };
        let r = read("1,2\n3,4\n", &o);
        assert_eq!(
            (r.names.clone(), r.channels.clone()),
            (vec!["1".to_string(), "2".to_string()], vec![vec![1.0, 3.0], vec![2.0, 4.0]])
        );
        // Raw LSB with a scale (MPU-6050 at +-250 deg/s: 131 LSB per deg/s).
        let o = CsvOptions { scale: 1.0 / 131.0, ..Default::default() };
        assert_eq!(read("time_s,gz\n0,131\n1,262\n", &o).channels, vec![vec![1.0, 2.0]]);
        assert_eq!(time_unit_from_name("timestamp [ns]"), 1e-9);
        assert_eq!(time_unit_from_name("t_us"), 1e-6);
        assert_eq!(time_unit_from_name("time (ms)"), 1e-3);
        assert_eq!(time_unit_from_name("time_s"), 1.0);
    }

    #[test]
    fn raw_f64() {
        let bytes: Vec<u8> = [1.0f64, 2.0, 3.0, 4.0].iter().flat_map(|v| v.to_le_bytes()).collect();
        let r = read_raw_f64(&bytes[..], Path::new("r.bin"), 2, 10.0, None).unwrap();
        assert_eq!(r.channels, vec![vec![1.0, 3.0], vec![2.0, 4.0]]);
        let e = read_raw_f64(&bytes[..20], Path::new("r.bin"), 1, 10.0, Some(20)).unwrap_err().to_string();
        assert!(e.contains("20 bytes is not a whole number"), "{e}");
        let nan: Vec<u8> = [1.0f64, f64::NAN].iter().flat_map(|v| v.to_le_bytes()).collect();
        assert!(
            read_raw_f64(&nan[..], Path::new("r.bin"), 1, 10.0, None)
                .unwrap_err()
                .to_string()
                .contains("byte offset 8")
        );
    }
}
