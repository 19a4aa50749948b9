//! CSV recordings in.

use crate::{IoError, Recording};
use std::io::Read;
use std::path::Path;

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
    /// What a missing value is.
    pub missing: Missing,
    /// Keep the time stamps ([`Recording::times`]).
    pub keep_time: bool,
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
            missing: Missing::Error,
            keep_time: false,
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
}

/// The columns `columns` picks from `names`: for [`Columns::All`] those `all` keeps; names
/// or 1-based indices otherwise. The error says what is there.
pub(crate) fn pick_columns(
    names: &[String],
    columns: &Columns,
    all: impl Fn(usize) -> bool,
) -> Result<Vec<usize>, String> {
    match columns {
        Columns::All => Ok((0..names.len()).filter(|&i| all(i)).collect()),
        Columns::Named(list) => list
            .iter()
            .map(|c| match names.iter().position(|n| n == c) {
                Some(i) => Ok(i),
                None => match c.parse::<usize>() {
                    Ok(k) if k >= 1 && k <= names.len() => Ok(k - 1),
                    _ => Err(format!("no column `{c}`: the header has {names:?} (or give a 1-based index)")),
                },
            })
            .collect(),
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

pub(crate) fn parse_err(path: &Path, line: u64, column: u64, why: String) -> IoError {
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
    /// The first time stamp, s (the times are relative to it).
    pub origin_s: Option<f64>,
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
    /// The gaps, in order (the first [`MAX_GAPS`]; `gaps` counts them all).
    pub gap_list: Vec<Gap>,
    /// What [`Gap::line`] counts: `line` (CSV) or `sample` (message logs).
    pub position: &'static str,
}

/// A step between time stamps over 1.5 times the mean step: samples are missing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gap {
    /// Line (or message) of the sample after the gap, 1-based.
    pub line: u64,
    /// Index of the sample after the gap, 0-based.
    pub sample: usize,
    /// The step, s.
    pub step_s: f64,
}

impl Gap {
    /// Samples missing in the gap at a mean step of `mean_s`: the step in mean steps, less one.
    pub fn missing(&self, mean_s: f64) -> usize {
        ((self.step_s / mean_s).round() as usize).saturating_sub(1).max(1)
    }
}

/// Reads a CSV recording with a header line. With a time column the rate is the sample count
/// over the time span, and time must increase; otherwise `rate_hz` is required. `size_hint`
/// (the input's length in bytes, when known) sizes the channels once, from the length of the
/// first rows.
pub fn read_csv<R: Read>(input: R, path: &Path, opts: &CsvOptions) -> Result<Recording, IoError> {
    read_csv_sized(input, path, opts, None)
}

/// [`read_csv`] with the input's length in bytes, to size the channels once.
pub fn read_csv_sized<R: Read>(
    input: R,
    path: &Path,
    opts: &CsvOptions,
    size_hint: Option<u64>,
) -> Result<Recording, IoError> {
    let channels: std::cell::RefCell<Vec<Vec<f64>>> = Default::default();
    let mut times: Vec<f64> = Vec::new();
    let info = for_each_csv_row(
        input,
        path,
        opts,
        |names, bytes_per_row| {
            let rows = match (size_hint, bytes_per_row) {
                (Some(size), Some(b)) if b > 0.0 => (size as f64 / b * 1.02) as usize + 16,
                _ => 0,
            };
            *channels.borrow_mut() = names.iter().map(|_| crate::long_vec(rows)).collect();
        },
        |t, row| {
            for (c, v) in channels.borrow_mut().iter_mut().zip(row) {
                c.push(*v);
            }
            if opts.keep_time {
                times.push(t);
            }
        },
    )?;
    Ok(Recording {
        source: path.to_path_buf(),
        names: info.names,
        channels: channels.into_inner(),
        rate_hz: info.rate_hz,
        times: (opts.keep_time && info.steps.is_some()).then_some(times),
        origin_s: info.origin_s,
        steps: info.steps,
    })
}

/// What to do with a missing value (an empty cell, `NaN`, `NA`, `null`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Missing {
    /// An error naming the line and column.
    #[default]
    Error,
    /// A missing sample: the value is NaN (filters skip their update for it, Allan analysis
    /// treats it as a gap).
    Skip,
}

/// The most gaps kept in [`TimeSteps::gap_list`].
pub const MAX_GAPS: usize = 100_000;

/// The longest line read, bytes: a longer one is an error (a binary file, no newlines).
pub const MAX_LINE: usize = 1 << 20;

/// The lines of a byte stream, read in 1 MiB blocks: no string per line.
struct Lines<R> {
    input: R,
    buf: Vec<u8>,
    pos: usize,
    end: usize,
    eof: bool,
}

impl<R: Read> Lines<R> {
    /// Starts with 64 KiB (a short input costs little) and doubles each time a read fills
    /// the buffer, up to 2 MiB (long inputs are read in MiB blocks).
    fn new(input: R) -> Self {
        Self { input, buf: vec![0; 1 << 16], pos: 0, end: 0, eof: false }
    }

    /// The next line, without its `\n` or `\r\n`, as a range of `self.buf`; `Err(None)` for a
    /// line longer than [`MAX_LINE`].
    fn next(&mut self) -> Result<Option<(usize, usize)>, Option<std::io::Error>> {
        loop {
            if let Some(i) = memchr::memchr(b'\n', &self.buf[self.pos..self.end]) {
                let (s, e) = (self.pos, self.pos + i);
                if i > MAX_LINE {
                    return Err(None);
                }
                self.pos = e + 1;
                return Ok(Some((s, if e > s && self.buf[e - 1] == b'\r' { e - 1 } else { e })));
            }
            if self.end - self.pos > MAX_LINE {
                return Err(None);
            }
            if self.eof {
                if self.pos == self.end {
                    return Ok(None);
                }
                let (s, e) = (self.pos, self.end);
                self.pos = e;
                return Ok(Some((s, if self.buf[e - 1] == b'\r' { e - 1 } else { e })));
            }
            if self.pos > 0 {
                self.buf.copy_within(self.pos..self.end, 0);
                self.end -= self.pos;
                self.pos = 0;
            }
            if self.end == self.buf.len() && self.buf.len() < 2 * MAX_LINE + 2 {
                self.buf.resize((self.buf.len() * 2).min(2 * MAX_LINE + 2), 0);
            }
            match self.input.read(&mut self.buf[self.end..]) {
                Ok(0) => self.eof = true,
                Ok(n) => {
                    self.end += n;
                    if self.end == self.buf.len() && self.buf.len() < 2 * MAX_LINE {
                        self.buf.resize(self.buf.len() * 2, 0);
                    }
                }
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(Some(e)),
            }
        }
    }
}

/// Splits `line` into field ranges.
#[inline]
fn split_fields(line: &[u8], delim: Delimiter, out: &mut Vec<(usize, usize)>) {
    out.clear();
    match delim {
        Delimiter::Byte(b) => {
            // Lines are short: a plain scan beats memchr's set-up per call.
            let mut start = 0;
            for (i, &c) in line.iter().enumerate() {
                if c == b {
                    out.push((start, i));
                    start = i + 1;
                }
            }
            out.push((start, line.len()));
        }
        Delimiter::Whitespace => {
            let mut i = 0;
            while i < line.len() {
                while i < line.len() && (line[i] == b' ' || line[i] == b'\t') {
                    i += 1;
                }
                let start = i;
                while i < line.len() && line[i] != b' ' && line[i] != b'\t' {
                    i += 1;
                }
                if i > start {
                    out.push((start, i));
                }
            }
        }
    }
}

#[inline]
fn trim(f: &[u8]) -> &[u8] {
    let s = f.iter().position(|b| !b.is_ascii_whitespace()).unwrap_or(f.len());
    let e = f.iter().rposition(|b| !b.is_ascii_whitespace()).map_or(s, |i| i + 1);
    &f[s..e]
}

/// A cell that stands for a missing value.
fn is_missing(f: &[u8]) -> bool {
    f.is_empty() || f.eq_ignore_ascii_case(b"nan") || f.eq_ignore_ascii_case(b"na") || f.eq_ignore_ascii_case(b"null")
}

/// An integer, when `f` is one (digits with an optional sign) that i64 holds.
#[inline]
fn parse_i64(f: &[u8]) -> Option<i64> {
    let (neg, digits) = match f.first() {
        Some(b'-') => (true, &f[1..]),
        Some(b'+') => (false, &f[1..]),
        _ => (false, f),
    };
    if digits.is_empty() || digits.len() > 19 {
        return None;
    }
    let mut v: i64 = 0;
    for &d in digits {
        if !d.is_ascii_digit() {
            return None;
        }
        v = v.checked_mul(10)?.checked_add(i64::from(d - b'0'))?;
    }
    Some(if neg { -v } else { v })
}

/// What a row's time cell held.
#[derive(Clone, Copy)]
enum Stamp {
    None,
    Int(i64),
    Float(f64),
}

/// What a column is to the reader.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Role {
    Skip,
    Time,
    Value(usize),
}

/// One pass over a well-formed row: every cell read is a finite number (the time an integer
/// when `int_time`), padded by spaces at most, and there are exactly `roles.len()` fields.
/// `row` gets the scaled values. None for anything else: the caller looks again.
#[inline]
fn fast_row(text: &[u8], delim: u8, roles: &[Role], int_time: bool, row: &mut [f64], scales: &[f64]) -> Option<Stamp> {
    let mut pos = 0;
    let mut stamp = Stamp::None;
    let skip_spaces = |mut p: usize| {
        while p < text.len() && text[p] == b' ' {
            p += 1;
        }
        p
    };
    for (i, role) in roles.iter().enumerate() {
        match *role {
            Role::Skip => {
                while pos < text.len() && text[pos] != delim {
                    pos += 1;
                }
            }
            Role::Time if int_time => {
                pos = skip_spaces(pos);
                let (v, n) = parse_i64_prefix(&text[pos..])?;
                stamp = Stamp::Int(v);
                pos = skip_spaces(pos + n);
            }
            Role::Time | Role::Value(_) => {
                pos = skip_spaces(pos);
                let (v, n) = parse_f64_prefix(&text[pos..])?;
                match *role {
                    Role::Value(c) => row[c] = v * scales[c],
                    _ => stamp = Stamp::Float(v),
                }
                pos = skip_spaces(pos + n);
            }
        }
        if i + 1 < roles.len() {
            if pos >= text.len() || text[pos] != delim {
                return None;
            }
            pos += 1;
        }
    }
    (pos == text.len()).then_some(stamp)
}

/// Powers of ten that doubles hold exactly.
const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18, 1e19, 1e20,
    1e21, 1e22,
];

/// The finite number at the start of `f` and its length. Plain decimals (`-123.456789`, at
/// most 2^53 in their digits) are one exact integer divided by an exact power of ten, which
/// IEEE division rounds correctly: the same double as `str::parse` (Clinger's fast path); any
/// other form goes to `fast_float2`, also correctly rounded.
#[inline]
fn parse_f64_prefix(f: &[u8]) -> Option<(f64, usize)> {
    let neg = f.first() == Some(&b'-');
    let mut i = usize::from(matches!(f.first(), Some(b'-' | b'+')));
    let mut w: u64 = 0;
    let mut digits = 0usize;
    let mut frac = 0usize;
    while i < f.len() && f[i].is_ascii_digit() && digits < 17 {
        w = w * 10 + u64::from(f[i] - b'0');
        digits += 1;
        i += 1;
    }
    if i < f.len() && f[i] == b'.' {
        i += 1;
        while i < f.len() && f[i].is_ascii_digit() && digits < 17 {
            w = w * 10 + u64::from(f[i] - b'0');
            digits += 1;
            frac += 1;
            i += 1;
        }
    }
    let plain = digits > 0 && w <= 1 << 53 && frac < POW10.len();
    if plain && (i == f.len() || !(f[i].is_ascii_digit() || matches!(f[i], b'e' | b'E' | b'.'))) {
        let v = w as f64 / POW10[frac];
        return Some((if neg { -v } else { v }, i));
    }
    match fast_float2::parse_partial::<f64, _>(f) {
        Ok((v, n)) if n > 0 && v.is_finite() => Some((v, n)),
        _ => None,
    }
}

/// The integer at the start of `f` (optional sign) and its length, if i64 holds it.
#[inline]
fn parse_i64_prefix(f: &[u8]) -> Option<(i64, usize)> {
    let start = usize::from(matches!(f.first(), Some(b'-' | b'+')));
    let digits = f[start..].iter().take_while(|b| b.is_ascii_digit()).count();
    let end = start + digits;
    if end < f.len() && matches!(f[end], b'.' | b'e' | b'E') {
        return None;
    }
    parse_i64(&f[..end]).map(|v| (v, end))
}

/// Reports the header with the first rows' mean length, then those rows.
fn flush_first(
    on_header: &mut impl FnMut(&[String], Option<f64>),
    on_row: &mut impl FnMut(f64, &[f64]),
    names: &[String],
    first: &[f64],
    bytes: usize,
) {
    // Each row is kept as its time, then its values.
    let rows = first.len() / (names.len() + 1);
    on_header(names, Some(bytes as f64 / rows.max(1) as f64));
    first.chunks_exact(names.len() + 1).for_each(|r| on_row(r[0], &r[1..]));
}

/// The next line's range, with the errors named.
fn lines_next<R: Read>(lines: &mut Lines<R>, path: &Path, ln: u64) -> Result<Option<(usize, usize)>, IoError> {
    lines.next().map_err(|e| match e {
        Some(e) => IoError::io(path, e),
        None => parse_err(path, ln, 1, format!("line longer than {MAX_LINE} bytes: not a text recording")),
    })
}

/// A cell's number; a missing value is NaN with [`Missing::Skip`].
#[inline(always)]
fn number(f: &[u8], path: &Path, ln: u64, at: usize, name: &str, missing: Missing) -> Result<f64, IoError> {
    match fast_float2::parse::<f64, _>(f) {
        Ok(v) if v.is_finite() => Ok(v),
        _ => not_a_number(f, path, ln, at, name, missing),
    }
}

/// [`number`] for a cell that is not a finite number: NaN for a missing value with
/// [`Missing::Skip`], else the error.
#[cold]
#[inline(never)]
fn not_a_number(f: &[u8], path: &Path, ln: u64, at: usize, name: &str, missing: Missing) -> Result<f64, IoError> {
    let col = at as u64 + 1;
    match fast_float2::parse::<f64, _>(f) {
        _ if missing == Missing::Skip && is_missing(f) => Ok(f64::NAN),
        Ok(v) => {
            Err(parse_err(path, ln, col, format!("column `{name}`: {v} is not a finite number{}", hint(missing, f))))
        }
        Err(_) if f.is_empty() => {
            Err(parse_err(path, ln, col, format!("column `{name}`: empty cell, expected a number{}", hint(missing, f))))
        }
        Err(_) => Err(parse_err(
            path,
            ln,
            col,
            format!("column `{name}`: expected a number, found `{}`{}", String::from_utf8_lossy(f), hint(missing, f)),
        )),
    }
}

/// How to read past a missing value, when the cell is one.
fn hint(missing: Missing, f: &[u8]) -> &'static str {
    if missing == Missing::Error && is_missing(f) { " (--missing skip reads it as a missing sample)" } else { "" }
}

/// A CSV's columns, read from its header line, and the reading of its rows one at a time:
/// the parser behind [`for_each_csv_row`], for input that arrives a line at a time
/// (`gyroarray stream`).
#[derive(Debug, Clone)]
pub struct CsvRows {
    names: Vec<String>,
    picked: Vec<usize>,
    picked_names: Vec<String>,
    scales: Vec<f64>,
    roles: Vec<Role>,
    delim: Delimiter,
    time_idx: Option<usize>,
    time_unit: f64,
    missing: Missing,
    fast_ok: bool,
    width: usize,
    headerless: bool,
    ranges: Vec<(usize, usize)>,
    row: Vec<f64>,
    t_base: Option<i64>,
    f_base: Option<f64>,
    rows: usize,
    t_first: f64,
    t_last: f64,
}

impl CsvRows {
    /// The columns of `header` (line `ln` of `path`) as `opts` picks them. A header of
    /// numbers is a first data row (see [`CsvRows::headerless`]).
    pub fn new(header: &str, path: &Path, ln: u64, opts: &CsvOptions) -> Result<Self, IoError> {
        let delim = opts.delimiter.unwrap_or_else(|| Delimiter::detect(header));
        let mut ranges: Vec<(usize, usize)> = Vec::new();
        split_fields(header.as_bytes(), delim, &mut ranges);
        let mut names: Vec<String> =
            ranges.iter().map(|&(s, e)| header[s..e].trim().trim_start_matches('#').trim().to_string()).collect();
        // No header: the first line is data; the columns are named by their 1-based index.
        let headerless = names.iter().all(|n| n.parse::<f64>().is_ok());
        if headerless {
            names = (1..=names.len()).map(|i| i.to_string()).collect();
        }
        // The default time column may go by another name (`timestamp [ns]` in EuRoC).
        let time_name = match &opts.time_column {
            Some(t) if t == "time_s" && !names.iter().any(|n| n == t) => {
                names.iter().find(|n| looks_like_time(n)).cloned().or(Some(t.clone()))
            }
            other => other.clone(),
        };
        let time_idx = match (&time_name, opts.rate_hz) {
            (Some(_), None) if headerless => {
                return Err(parse_err(
                    path,
                    ln,
                    1,
                    "no header line: give --rate (and --columns by 1-based index)".into(),
                ));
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
        let picked = pick_columns(&names, &opts.columns, |i| {
            Some(i) != time_idx && names[i] != "truth" && !names_acceleration(&names[i])
        })
        .map_err(|why| parse_err(path, ln, 1, why))?;
        if picked.is_empty() {
            return Err(parse_err(path, ln, 1, "no data columns besides the time column".into()));
        }
        let picked_names: Vec<String> = picked.iter().map(|&i| names[i].clone()).collect();
        let scales: Vec<f64> = picked
            .iter()
            .map(|&i| {
                let unit =
                    if opts.auto_units && names_rad_per_s(&names[i]) { gyroarray::units::DEG_PER_RAD } else { 1.0 };
                unit * opts.scale
            })
            .collect();
        let time_unit = match (opts.time_unit_s, time_idx) {
            (Some(u), _) => u,
            (None, Some(ti)) => time_unit_from_name(&names[ti]),
            (None, None) => 1.0,
        };
        let width = names.len();
        let roles: Vec<Role> = (0..width)
            .map(|i| match picked.iter().position(|&p| p == i) {
                Some(c) => Role::Value(c),
                None if Some(i) == time_idx => Role::Time,
                None => Role::Skip,
            })
            .collect();
        // A time column also read as a value goes the careful way (the fast path reads it once).
        let fast_ok = time_idx.is_none_or(|ti| !picked.contains(&ti));
        Ok(Self {
            names,
            row: vec![0.0; picked.len()],
            picked_names,
            picked,
            scales,
            roles,
            delim,
            time_idx,
            time_unit,
            missing: opts.missing,
            fast_ok,
            width,
            headerless,
            ranges,
            t_base: None,
            f_base: None,
            rows: 0,
            t_first: f64::NAN,
            t_last: f64::NAN,
        })
    }

    /// The names of the columns read.
    pub fn columns(&self) -> &[String] {
        &self.picked_names
    }

    /// Whether the "header" was a row of numbers (then it is the first row, and the columns
    /// are named by 1-based index).
    pub fn headerless(&self) -> bool {
        self.headerless
    }

    /// Whether there is a time column.
    pub fn has_time(&self) -> bool {
        self.time_idx.is_some()
    }

    /// Rows accepted so far.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// The first row's time stamp, s (None before it, or without a time column): the times
    /// [`CsvRows::parse`] gives are relative to it.
    pub fn origin_s(&self) -> Option<f64> {
        self.t_base.map(|b| b as f64 * self.time_unit).or(self.f_base.map(|b| b * self.time_unit))
    }

    /// Reads one data line (line `ln`, for errors): its time in seconds since the first
    /// row's stamp (None without a time column) and its values, scaled. Time must increase;
    /// a line in error is not counted and leaves the state as it was.
    pub fn parse(&mut self, text: &[u8], path: &Path, ln: u64) -> Result<(Option<f64>, &[f64]), IoError> {
        // The fast path reads a well-formed row in one pass; anything else (the first row,
        // a missing value, a malformed cell, whitespace-separated fields) goes the careful
        // way, which also words the errors.
        let fast = match self.delim {
            Delimiter::Byte(d) if self.rows > 0 && self.fast_ok => {
                fast_row(text, d, &self.roles, self.t_base.is_some(), &mut self.row, &self.scales)
            }
            _ => None,
        };
        let stamp = match fast {
            Some(stamp) => stamp,
            None => {
                split_fields(text, self.delim, &mut self.ranges);
                if self.ranges.len() != self.width {
                    return Err(parse_err(
                        path,
                        ln,
                        1,
                        format!("expected {} fields as in the header, found {}", self.width, self.ranges.len()),
                    ));
                }
                for (c, &i) in self.picked.iter().enumerate() {
                    let (s, e) = self.ranges[i];
                    self.row[c] =
                        number(trim(&text[s..e]), path, ln, s, &self.names[i], self.missing)? * self.scales[c];
                }
                match self.time_idx {
                    None => Stamp::None,
                    Some(ti) => {
                        let (s, e) = self.ranges[ti];
                        let f = trim(&text[s..e]);
                        // Integer stamps (EuRoC's ns since 1970, about 1.4e18) are taken
                        // relative to the first one exactly, before they become doubles.
                        match parse_i64(f).filter(|_| self.rows == 0 || self.t_base.is_some()) {
                            Some(v) => Stamp::Int(v),
                            None => match number(f, path, ln, s, &self.names[ti], Missing::Skip)? {
                                v if v.is_nan() => {
                                    let why = format!("column `{}`: no time stamp", self.names[ti]);
                                    return Err(parse_err(path, ln, s as u64 + 1, why));
                                }
                                v => Stamp::Float(v),
                            },
                        }
                    }
                }
            }
        };
        let t = match stamp {
            Stamp::None => None,
            Stamp::Int(v) => Some(v.wrapping_sub(*self.t_base.get_or_insert(v)) as f64 * self.time_unit),
            Stamp::Float(v) if self.t_base.is_some() => {
                Some((v - self.t_base.map_or(0.0, |b| b as f64)) * self.time_unit)
            }
            Stamp::Float(v) => Some((v - *self.f_base.get_or_insert(v)) * self.time_unit),
        };
        if let Some(t) = t {
            if self.rows > 0 && t <= self.t_last {
                split_fields(text, self.delim, &mut self.ranges);
                let r = &self.ranges;
                let s = self.time_idx.map_or(0, |ti| r[ti].0);
                let f = self.time_idx.map_or(&text[..0], |ti| trim(&text[r[ti].0..r[ti].1]));
                let base = self.t_base.map_or(self.f_base.unwrap_or(0.0), |b| b as f64);
                let prev = self.t_last / self.time_unit + base;
                let (now, unit) = (String::from_utf8_lossy(f), if self.time_unit == 1.0 { " s" } else { "" });
                let what = if t == self.t_last {
                    format!("time {now}{unit} repeats")
                } else {
                    format!("time {now}{unit} does not increase after {prev}{unit}")
                };
                return Err(parse_err(path, ln, s as u64 + 1, what));
            }
            if self.rows == 0 {
                self.t_first = t;
            }
            self.t_last = t;
        }
        self.rows += 1;
        Ok((t, &self.row))
    }
}

/// Streams a CSV recording row by row without keeping it: `on_header(names, bytes_per_row)`
/// gets the names of the columns read and the mean length of the first rows (to size
/// storage), `on_row(t, values)` each row's time (s since the first stamp; NaN without a time
/// column) and its values of those columns (scaled; NaN for a missing value with
/// [`Missing::Skip`]). Same checks and errors as [`read_csv`]; memory does not grow with
/// the file.
pub fn for_each_csv_row<R: Read>(
    input: R,
    path: &Path,
    opts: &CsvOptions,
    mut on_header: impl FnMut(&[String], Option<f64>),
    mut on_row: impl FnMut(f64, &[f64]),
) -> Result<CsvInfo, IoError> {
    let mut lines = Lines::new(input);
    let mut ln: u64 = 0;
    // Header: the first non-empty line.
    let header = loop {
        match lines_next(&mut lines, path, ln + 1)? {
            None => return Err(parse_err(path, ln.max(1), 1, "empty file: expected a header line and data".into())),
            Some((s, e)) => {
                ln += 1;
                let text = String::from_utf8_lossy(&lines.buf[s..e]);
                let text = text.trim_start_matches('\u{feff}').trim();
                if !text.is_empty() {
                    break text.to_string();
                }
            }
        }
    };
    let mut parser = CsvRows::new(&header, path, ln, opts)?;
    let picked_names = parser.columns().to_vec();
    let mut steps = StepStats::default();
    // The first rows are kept until their mean length sizes the caller's storage.
    const FIRST: usize = 64;
    let mut first: Vec<f64> = Vec::with_capacity(FIRST * (picked_names.len() + 1));
    let mut first_bytes = 0usize;
    // A headerless file's first line is its first row.
    let mut replay = if parser.headerless { Some(header.into_bytes()) } else { None };
    if replay.is_some() {
        ln -= 1;
    }
    loop {
        let replayed = replay.take();
        let text: &[u8] = if let Some(first) = &replayed {
            first
        } else {
            match lines_next(&mut lines, path, ln + 1)? {
                None => break,
                Some((s, e)) => &lines.buf[s..e],
            }
        };
        ln += 1;
        if text.iter().all(|b| b.is_ascii_whitespace()) {
            continue;
        }
        if parser.rows < FIRST {
            first_bytes += text.len() + 1;
        }
        let (prev, done) = (parser.t_last, parser.rows + 1);
        let (t, row) = parser.parse(text, path, ln)?;
        if let Some(t) = t.filter(|_| done > 1) {
            steps.push(t - prev, ln, done - 1);
        }
        let t = t.unwrap_or(f64::NAN);
        if done > FIRST {
            on_row(t, row);
        } else {
            first.push(t);
            first.extend_from_slice(row);
            if done == FIRST {
                flush_first(&mut on_header, &mut on_row, &picked_names, &first, first_bytes);
            }
        }
    }
    let (rows, time_idx, t_first, t_last) = (parser.rows, parser.time_idx, parser.t_first, parser.t_last);
    let origin_s = parser.origin_s();
    if rows == 0 {
        return Err(parse_err(path, ln, 1, "no data rows after the header".into()));
    }
    if rows < FIRST {
        flush_first(&mut on_header, &mut on_row, &picked_names, &first, first_bytes);
    }
    let rate_hz = match opts.rate_hz {
        Some(r) => r,
        None if time_idx.is_some() && rows >= 2 => (rows - 1) as f64 / (t_last - t_first),
        None => return Err(parse_err(path, ln, 1, "one sample: a rate needs at least two time stamps".into())),
    };
    let steps = time_idx.and_then(|_| steps.finish());
    Ok(CsvInfo { names: picked_names, rate_hz, rows, steps, origin_s })
}

/// Running step statistics: sums of the steps less the first one (shifted, so the sum of
/// squares keeps its digits), and the steps over 1.5 times the running mean, kept (at most
/// 100,000) and looked at again against the final mean.
#[derive(Debug, Default)]
pub(crate) struct StepStats {
    n: u64,
    first: f64,
    sum: f64,
    sum2: f64,
    mean: f64,
    min: f64,
    max: f64,
    /// Steps over 1.5 times the running mean.
    long: Vec<Gap>,
    /// Such steps past the first 100,000 (counted, not kept).
    dropped: usize,
}

impl StepStats {
    #[inline]
    pub(crate) fn push(&mut self, dt: f64, line: u64, sample: usize) {
        if self.n == 0 {
            (self.first, self.min, self.max) = (dt, dt, dt);
        }
        self.n += 1;
        self.min = self.min.min(dt);
        self.max = self.max.max(dt);
        let d = dt - self.first;
        self.sum += d;
        self.sum2 += d * d;
        // dt > 1.5 mean, without a division per step.
        if dt * self.n as f64 > 1.5 * (self.first * self.n as f64 + self.sum) && self.n > 1 {
            self.note_long(Gap { line, sample, step_s: dt });
        }
    }

    #[cold]
    fn note_long(&mut self, gap: Gap) {
        if self.long.len() < MAX_GAPS {
            self.long.push(gap);
        } else {
            self.dropped += 1;
        }
    }

    pub(crate) fn finish(mut self) -> Option<TimeSteps> {
        if self.n == 0 {
            return None;
        }
        let n = self.n as f64;
        self.mean = self.first + self.sum / n;
        let var = if self.n > 1 { (self.sum2 - self.sum * self.sum / n) / (n - 1.0) } else { 0.0 };
        let gaps: Vec<Gap> = self.long.into_iter().filter(|g| g.step_s > 1.5 * self.mean).collect();
        Some(TimeSteps {
            min_s: self.min,
            max_s: self.max,
            mean_s: self.mean,
            std_s: var.max(0.0).sqrt(),
            gaps: gaps.len() + self.dropped,
            first_gap_line: gaps.first().map(|g| g.line),
            gap_time_s: gaps.iter().map(|g| g.step_s - self.mean).sum(),
            gap_list: gaps,
            position: "line",
        })
    }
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
        assert_eq!(
            csv("time_s,a\n0,1\n1,NaN\n", &d).unwrap_err(),
            "d.csv:3:3: column `a`: NaN is not a finite number (--missing skip reads it as a missing sample)"
        );
        assert_eq!(
            csv("time_s,a\n0,1\n1,\n", &d).unwrap_err(),
            "d.csv:3:3: column `a`: empty cell, expected a number (--missing skip reads it as a missing sample)"
        );
        assert_eq!(csv("time_s,a\n0,1\n1,inf\n", &d).unwrap_err(), "d.csv:3:3: column `a`: inf is not a finite number");
        assert_eq!(
            csv("time_s,a\n0,1\n1,1.5x\n", &d).unwrap_err(),
            "d.csv:3:3: column `a`: expected a number, found `1.5x`"
        );
        assert_eq!(csv("time_s,a\n0,1\n0,2\n", &d).unwrap_err(), "d.csv:3:1: time 0 s repeats");
        assert_eq!(csv("time_s,a\n0,1\n,2\n", &d).unwrap_err(), "d.csv:3:1: column `time_s`: no time stamp");
        let long = format!("time_s,a\n0,{}\n", "1".repeat(MAX_LINE + 10));
        assert_eq!(
            csv(&long, &d).unwrap_err(),
            format!("d.csv:2:1: line longer than {MAX_LINE} bytes: not a text recording")
        );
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
    fn missing_values_gaps_bom_and_crlf() {
        let skip = CsvOptions { missing: Missing::Skip, ..Default::default() };
        let r = csv("\u{feff}time_s,a,b\r\n0,1,\r\n1,NaN,2\r\n2,NA,null\r\n3,4,5", &skip).unwrap();
        assert_eq!(r.names, vec!["a", "b"]);
        let bits = |v: &[f64]| v.iter().map(|x| if x.is_nan() { None } else { Some(*x) }).collect::<Vec<_>>();
        assert_eq!(bits(&r.channels[0]), vec![Some(1.0), None, None, Some(4.0)]);
        assert_eq!(bits(&r.channels[1]), vec![None, Some(2.0), None, Some(5.0)]);
        // A gap of 3 missing samples at line 5, found by the step statistics.
        let text = "time_s,a\n0,0\n0.1,0\n0.2,0\n0.6,0\n0.7,0\n";
        let info = for_each_csv_row(text.as_bytes(), Path::new("d.csv"), &CsvOptions::default(), |_, _| (), |_, _| ());
        let steps = info.unwrap().steps.unwrap();
        assert_eq!(steps.gaps, 1);
        assert_eq!(steps.first_gap_line, Some(5));
        let g = steps.gap_list[0];
        assert_eq!((g.line, g.sample), (5, 3));
        assert_eq!(g.missing(0.1), 3);
    }

    /// The scanner reads what `str::parse` reads, to the bit, across block boundaries.
    #[test]
    fn numbers_match_std_across_blocks() {
        let mut rng = gyroarray::rng::Stream::new(11, 0, 0);
        let mut text = String::from("time_s,a,b\n");
        let mut want = (Vec::new(), Vec::new());
        let rows = 150_000;
        for k in 0..rows {
            let a = f64::from_bits(rng.next_u64() >> 2) * if k % 2 == 0 { 1.0 } else { -1e-300 };
            let b = (rng.next_u64() % 2_000_000) as f64 / 1000.0 - 1000.0;
            let a = if a.is_finite() { a } else { 1.0 };
            let bs = if k % 3 == 0 { format!("{b:.3}") } else { format!("{b:e}") };
            text.push_str(&format!("{k},{a:?},{bs}\n"));
            want.0.push(a);
            want.1.push(bs.parse::<f64>().unwrap());
        }
        assert!(text.len() > 2 * MAX_LINE);
        let r = csv(&text, &CsvOptions::default()).unwrap();
        assert!(r.channels[0].iter().zip(&want.0).all(|(x, y)| x.to_bits() == y.to_bits()));
        assert!(r.channels[1].iter().zip(&want.1).all(|(x, y)| x.to_bits() == y.to_bits()));
        assert_eq!(r.rate_hz, 1.0);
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
        // 19-digit stamps are exact integers (their difference is taken before rounding).
        assert_eq!(r.rate_hz, 2.0 / ((1403636579768555520i64 - 1403636579758555392) as f64 * 1e-9));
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
        // Integers that i64 holds, and no more.
        assert_eq!(parse_i64(b"9223372036854775807"), Some(i64::MAX));
        assert_eq!(parse_i64(b"9223372036854775808"), None);
        assert_eq!(parse_i64_prefix(b"-1403636579758555392,"), Some((-1403636579758555392, 20)));
        assert_eq!(parse_i64_prefix(b"12.5"), None);
        assert_eq!(time_unit_from_name("timestamp [ns]"), 1e-9);
        assert_eq!(time_unit_from_name("t_us"), 1e-6);
        assert_eq!(time_unit_from_name("time (ms)"), 1e-3);
        assert_eq!(time_unit_from_name("time_s"), 1.0);
    }
}
