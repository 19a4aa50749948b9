//! A CSV's columns from its header line, and its rows read one at a time.

use super::header::{header_text, looks_like_time, names_rad_per_s, time_unit_from_name};
use super::lines::{fields, trim};
use super::number::{number, parse_f64_hinted, parse_i64, parse_i64_prefix};
use super::options::{Columns, CsvOptions, Delimiter, Duplicates, Missing, pick_columns};
use super::parse_err;
use crate::classify;
use crate::{Hint, IoError};
use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};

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

/// How [`fast_row`] reads a row: the delimiter, each column's role and scale, whether the
/// time is an integer and whether it holds dates.
#[derive(Clone, Copy)]
struct Shape<'a> {
    delim: u8,
    roles: &'a [Role],
    scales: &'a [f64],
    int_time: bool,
    dated: bool,
}

/// One pass over a well-formed row: every cell read is a finite number (the time an integer
/// when `int_time`), padded by spaces at most, and there are exactly `roles.len()` fields.
/// `row` gets the scaled values; `long` is each column's hint (see `parse_f64_hinted`),
/// carried from row to row. None for anything else: the caller looks again.
#[inline]
fn fast_row(text: &[u8], shape: Shape<'_>, row: &mut [f64], long: &mut [bool]) -> Option<Stamp> {
    let Shape { delim, roles, scales, int_time, dated } = shape;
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
                // An integer stamp; a file whose first stamp was a whole number (`0`, then
                // `0.01`) has fractional ones after it, read as the careful way reads them
                // (not in a date-time column: there the careful way words the error).
                // (parse_i64_prefix refuses an integer that a `.`, `e` or `E` continues.)
                match parse_i64_prefix(&text[pos..]) {
                    Some((v, n)) => {
                        stamp = Stamp::Int(v);
                        pos = skip_spaces(pos + n);
                    }
                    None if dated => return None,
                    None => {
                        let (v, n) = parse_f64_hinted(&text[pos..], &mut long[i])?;
                        stamp = Stamp::Float(v);
                        pos = skip_spaces(pos + n);
                    }
                }
            }
            Role::Time | Role::Value(_) => {
                pos = skip_spaces(pos);
                let (v, n) = parse_f64_hinted(&text[pos..], &mut long[i])?;
                match *role {
                    Role::Value(c) => row[c] = v * scales[c],
                    _ => stamp = Stamp::Float(v),
                }
                pos = skip_spaces(pos + n);
            }
        }
        if i + 1 < roles.len() {
            // A row may end before columns it does not read (a logger that leaves trailing
            // columns out).
            if pos >= text.len() && roles[i + 1..].iter().all(|r| *r == Role::Skip) {
                return Some(stamp);
            }
            if pos >= text.len() || text[pos] != delim {
                return None;
            }
            pos += 1;
        }
    }
    // Trailing separators (blank fields past the header's) are no data.
    text[pos..].iter().all(|&b| b == delim || b == b' ').then_some(stamp)
}

/// A CSV's columns, read from its header line, and the reading of its rows one at a time:
/// the parser behind [`super::for_each_csv_row`], for input that arrives a line at a time
/// (`gyroarray stream`).
#[derive(Debug, Clone)]
pub struct CsvRows {
    names: Vec<String>,
    picked: Vec<usize>,
    picked_names: Vec<String>,
    scales: Vec<f64>,
    roles: Vec<Role>,
    delim: Delimiter,
    pub(crate) time_idx: Option<usize>,
    time_unit: f64,
    /// The time column holds dates and times (read as whole microseconds since 1970).
    dated: bool,
    missing: Missing,
    fast_ok: bool,
    width: usize,
    pub(crate) headerless: bool,
    ranges: Vec<(usize, usize)>,
    row: Vec<f64>,
    t_base: Option<i64>,
    f_base: Option<f64>,
    pub(crate) rows: usize,
    pub(crate) t_first: f64,
    pub(crate) t_last: f64,
    /// The plausible limit of each value read, deg/s ([`CsvOptions::max_abs`]; none for a
    /// column that is not a rate).
    limits: Vec<f64>,
    /// A quoted line's fields, unquoted ([`fields`]).
    unquoted: Vec<u8>,
    /// The last row's values, to tell a row written twice from a repeated stamp.
    prev: Vec<f64>,
    duplicates: Duplicates,
    /// Rows written twice (stamp and values equal), dropped.
    repeated: usize,
    /// Rows with a repeated stamp and other values, resolved by [`CsvOptions::duplicates`].
    resolved: usize,
    /// What was assumed about the file's shape, once each, in words.
    notes: Vec<String>,
    noted: [bool; 2],
    /// Whether each column's last number was long (see `parse_f64_hinted`).
    long: Vec<bool>,
}

/// Lines read by the fast path ahead of [`CsvRows::parse_prepared`], on every core: each
/// line's stamp (None: the careful way) and its values.
#[derive(Default)]
pub(crate) struct Prepared {
    stamps: Vec<Option<Stamp>>,
    values: Vec<f64>,
    width: usize,
    int_time: bool,
    dated: bool,
}

/// Lines a task of [`CsvRows::prepare`] reads: enough to outweigh its set-up.
const PREPARE_TASK: usize = 2048;

impl CsvRows {
    /// The fast path's reading of the lines `ranges` of `buf`, in parallel (each line on its
    /// own: the same numbers as one at a time). Nothing for a dialect without a fast path.
    pub(crate) fn prepare(&self, buf: &[u8], ranges: &[(usize, usize)], out: &mut Prepared) {
        use rayon::prelude::*;
        let width = self.row.len();
        out.width = width;
        out.int_time = self.t_base.is_some();
        out.dated = self.dated;
        out.stamps.clear();
        out.stamps.resize(ranges.len(), None);
        out.values.clear();
        out.values.resize(ranges.len() * width, 0.0);
        let Delimiter::Byte(d) = self.delim else { return };
        if !self.fast_ok || width == 0 {
            return;
        }
        let shape =
            Shape { delim: d, roles: &self.roles, scales: &self.scales, int_time: out.int_time, dated: out.dated };
        out.stamps
            .par_chunks_mut(PREPARE_TASK)
            .zip(out.values.par_chunks_mut(PREPARE_TASK * width))
            .zip(ranges.par_chunks(PREPARE_TASK))
            .for_each(|((stamps, values), ranges)| {
                // Whether each column's numbers are long (parse_f64_hinted), from row to row.
                let mut long = vec![false; shape.roles.len()];
                for ((stamp, row), &(s, e)) in stamps.iter_mut().zip(values.chunks_exact_mut(width)).zip(ranges) {
                    *stamp = fast_row(&buf[s..e], shape, row, &mut long);
                }
            });
    }
}

/// What a data line was to [`CsvRows::parse`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Parsed<'a> {
    /// A new sample: its time in seconds since the first row's stamp (None without a time
    /// column) and its values, scaled.
    Row(Option<f64>, &'a [f64]),
    /// A row not kept: written twice (stamp and values equal to the row before), or a repeated
    /// stamp with other values under [`Duplicates::First`].
    Dropped,
    /// A repeated stamp with other values under [`Duplicates::Last`]: this row replaces the
    /// row before.
    Replaces(Option<f64>, &'a [f64]),
}

impl CsvRows {
    /// The columns of `header` (line `ln` of `path`) as `opts` picks them. A header of
    /// numbers is a first data row (see [`CsvRows::headerless`]).
    pub fn new(header: &str, path: &Path, ln: u64, opts: &CsvOptions) -> Result<Self, IoError> {
        let delim = opts.delimiter.unwrap_or_else(|| Delimiter::detect(header));
        let mut ranges: Vec<(usize, usize)> = Vec::new();
        let mut unquoted = Vec::new();
        let text = fields(header.as_bytes(), delim, &mut ranges, &mut unquoted);
        let mut names: Vec<String> = ranges
            .iter()
            .map(|&(s, e)| String::from_utf8_lossy(&text[s..e]).trim().trim_start_matches('#').trim().to_string())
            .collect();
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
                return Err(parse_err(path, ln, 1, "no header line".into()).with_hint(Some(Hint::NoHeader)));
            }
            (Some(t), None) => Some(names.iter().position(|n| n == t).ok_or_else(|| {
                parse_err(path, ln, 1, format!("no time column `{t}` in the header {names:?}"))
                    .with_hint(Some(Hint::NoTimeColumn))
            })?),
            (Some(t), Some(_)) => names.iter().position(|n| n == t),
            (None, _) => None,
        };
        if time_idx.is_none() && opts.rate_hz.is_none() {
            return Err(parse_err(path, ln, 1, "no time column".into()).with_hint(Some(Hint::NoRate)));
        }
        let mut kinds: Vec<crate::ColumnKind> = names
            .iter()
            .enumerate()
            .map(
                |(i, n)| {
                    if Some(i) == time_idx { crate::ColumnKind::new(crate::Role::Time, None) } else { classify(n) }
                },
            )
            .collect();
        crate::roles::apply_map(&names, &mut kinds, &opts.map).map_err(|why| parse_err(path, ln, 1, why))?;
        let picked = pick_columns(&names, &kinds, &opts.columns, |i| Some(i) != time_idx)
            .map_err(|why| parse_err(path, ln, 1, why))?;
        if picked.is_empty() {
            let read_as: Vec<String> = names
                .iter()
                .zip(&kinds)
                .map(|(n, k)| {
                    let axis = k.axis.map_or(String::new(), |a| format!(" {a}"));
                    format!("`{n}`: {}{axis}", k.role)
                })
                .collect();
            let what = if time_idx.is_some() { "besides the time column" } else { "to read as gyro rates" };
            return Err(parse_err(
                path,
                ln,
                1,
                format!(
                    "no gyro columns {what}: the columns were read as {}; name the ones to read with --columns",
                    read_as.join(", ")
                ),
            ));
        }
        let picked_names: Vec<String> = picked.iter().map(|&i| names[i].clone()).collect();
        // With every column read, only those that may be rates are scaled and checked.
        let rate = |i: usize| opts.columns != Columns::Every || kinds[i].role.may_be_rate();
        let scales: Vec<f64> = picked
            .iter()
            .map(|&i| {
                // An accelerometer is read in m/s^2; the rate flags (--units, --scale) are not its.
                if kinds[i].role == crate::Role::Accelerometer && opts.columns != Columns::Every {
                    return crate::roles::accel_to_m_s2(&names[i]);
                }
                let unit =
                    if opts.auto_units && names_rad_per_s(&names[i]) { gyroarray::units::DEG_PER_RAD } else { 1.0 };
                let sign = opts.map.iter().find(|m| m.column == names[i]).map_or(1.0, crate::AxisMap::sign);
                if rate(i) { sign * unit * opts.scale } else { 1.0 }
            })
            .collect();
        let limits: Vec<f64> = picked.iter().map(|&i| if rate(i) { opts.max_abs } else { f64::INFINITY }).collect();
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
            prev: vec![0.0; picked.len()],
            picked_names,
            picked,
            scales,
            roles,
            delim,
            time_idx,
            time_unit,
            dated: false,
            missing: opts.missing,
            limits,
            fast_ok,
            width,
            headerless,
            ranges,
            t_base: None,
            f_base: None,
            rows: 0,
            t_first: f64::NAN,
            t_last: f64::NAN,
            unquoted: Vec::new(),
            duplicates: opts.duplicates,
            repeated: 0,
            resolved: 0,
            notes: Vec::new(),
            noted: [false; 2],
            long: vec![false; width],
        })
    }

    /// What was assumed about the file's shape so far, a sentence each: trailing separators
    /// and rows short of the header's columns (with the first line each applied to), rows
    /// written twice and dropped, repeated stamps resolved by [`CsvOptions::duplicates`].
    pub fn notes(&self) -> Vec<String> {
        let rows_of = |n: usize| if n == 1 { "1 row".to_string() } else { format!("{n} rows") };
        let mut notes = self.notes.clone();
        if self.repeated > 0 {
            notes
                .push(format!("{} written twice (stamp and values as the row before) dropped", rows_of(self.repeated)));
        }
        if self.resolved > 0 {
            let kept = if self.duplicates == Duplicates::Last { "last" } else { "first" };
            notes.push(format!(
                "{} repeating a time stamp with other values: the {kept} row of each stamp kept",
                rows_of(self.resolved)
            ));
        }
        notes
    }

    /// Splits `text` into `self.ranges`: the text they index (the line, or its fields
    /// unquoted) and the fields the line has. Rows longer than the header by blank fields
    /// only (a trailing separator) and rows short of it (trailing columns left out, padded
    /// with empty cells) are taken, each noted once.
    fn split<'t>(&mut self, text: &'t [u8], buf: &'t mut Vec<u8>, ln: u64) -> Result<(&'t [u8], usize), String> {
        let text = fields(text, self.delim, &mut self.ranges, buf);
        let n = self.ranges.len();
        if n > self.width && self.ranges[self.width..].iter().all(|&(s, e)| trim(&text[s..e]).is_empty()) {
            self.ranges.truncate(self.width);
            if !std::mem::replace(&mut self.noted[0], true) {
                self.notes.push(format!(
                    "line {ln}: {n} fields where the header has {}: the blank ones past it (a trailing \
                     separator) read as no data",
                    self.width
                ));
            }
        } else if n < self.width {
            let end = text.len();
            self.ranges.resize(self.width, (end, end));
            if !std::mem::replace(&mut self.noted[1], true) {
                let absent: Vec<&str> = self.names[n..].iter().map(String::as_str).collect();
                self.notes.push(format!(
                    "line {ln}: {n} fields where the header has {}: the columns left out ({}) read as empty \
                     cells",
                    self.width,
                    absent.join(", ")
                ));
            }
        } else if n != self.width {
            return Err(format!("expected {} fields as in the header, found {n}", self.width));
        }
        Ok((text, n))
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

    /// The first row's time stamp as the file wrote it (None before it, or without a time
    /// column): whole ticks of the time column's unit, or seconds. The times
    /// [`CsvRows::parse`] gives are relative to it.
    pub fn origin(&self) -> Option<crate::TimeOrigin> {
        match (self.t_base, self.f_base) {
            (Some(ticks), _) => Some(crate::TimeOrigin::Ticks { ticks, unit_s: self.time_unit }),
            (None, Some(b)) => Some(crate::TimeOrigin::Seconds(b * self.time_unit)),
            (None, None) => None,
        }
    }

    /// Reads one data line (line `ln`, for errors): a new row (its time in seconds since the
    /// first row's stamp, None without a time column, and its values, scaled), or a row
    /// dropped or replacing the one before where a stamp repeats ([`Parsed`]). Time must
    /// increase; a line in error is not counted and leaves the state as it was.
    pub fn parse(&mut self, text: &[u8], path: &Path, ln: u64) -> Result<Parsed<'_>, IoError> {
        self.parse_prepared(text, path, ln, None)
    }

    /// [`Self::parse`] with the fast path's reading of the line done already
    /// ([`Self::prepare`]): the same result.
    pub(crate) fn parse_prepared(
        &mut self,
        text: &[u8],
        path: &Path,
        ln: u64,
        pre: Option<(&Prepared, usize)>,
    ) -> Result<Parsed<'_>, IoError> {
        // The row before stays in `prev` (the buffers swap: no copy per row); a row not kept
        // swaps them back.
        std::mem::swap(&mut self.row, &mut self.prev);
        // The fast path reads a well-formed row in one pass; anything else (the first row,
        // a missing value, a malformed cell, quoted fields, whitespace-separated fields) goes
        // the careful way, which also words the errors.
        let fast = match self.delim {
            Delimiter::Byte(d) if self.rows > 0 && self.fast_ok => match pre {
                // Read as this row would be now (the time's kind is fixed by the first row).
                Some((p, j)) if p.int_time == self.t_base.is_some() && p.dated == self.dated => {
                    let stamp = p.stamps[j];
                    if stamp.is_some() {
                        self.row.copy_from_slice(&p.values[j * p.width..(j + 1) * p.width]);
                    }
                    stamp
                }
                _ => {
                    let shape = Shape {
                        delim: d,
                        roles: &self.roles,
                        scales: &self.scales,
                        int_time: self.t_base.is_some(),
                        dated: self.dated,
                    };
                    fast_row(text, shape, &mut self.row, &mut self.long)
                }
            },
            _ => None,
        };
        // The careful way may unquote into the kept buffer; a row the fast path read needs
        // none (an error about it splits into a fresh one).
        let result = if fast.is_some() {
            self.parse_with(text, fast, &mut Vec::new(), path, ln)
        } else {
            let mut buf = std::mem::take(&mut self.unquoted);
            let result = self.parse_with(text, fast, &mut buf, path, ln);
            self.unquoted = buf;
            result
        };
        if !matches!(result, Ok(Some(_))) {
            std::mem::swap(&mut self.row, &mut self.prev);
        }
        match result? {
            None => Ok(Parsed::Dropped),
            Some((t, false)) => Ok(Parsed::Row(t, &self.row)),
            Some((t, true)) => Ok(Parsed::Replaces(t, &self.row)),
        }
    }

    /// [`Self::parse`] with the fast path's stamp (None: read the careful way), quoted
    /// fields unquoted into `buf`: the row's time and whether it replaces the row before, or
    /// None for a row dropped.
    #[inline(always)]
    fn parse_with(
        &mut self,
        line: &[u8],
        fast: Option<Stamp>,
        buf: &mut Vec<u8>,
        path: &Path,
        ln: u64,
    ) -> Result<Option<(Option<f64>, bool)>, IoError> {
        let mut split: Option<&[u8]> = None;
        let stamp = match fast {
            Some(stamp) => stamp,
            None => {
                let (text, found) = self.split(line, buf, ln).map_err(|why| parse_err(path, ln, 1, why))?;
                split = Some(text);
                for (c, &i) in self.picked.iter().enumerate() {
                    // A column read that the row leaves out: a missing sample with --missing
                    // skip, else the row's shape is the error.
                    if i >= found && self.missing == Missing::Error {
                        let why = format!(
                            "expected {} fields as in the header, found {found}: column `{}` left out",
                            self.width, self.names[i]
                        );
                        return Err(parse_err(path, ln, 1, why).with_hint(Some(Hint::MissingValue)));
                    }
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
                        // A date and time (`2026-12-24 10:40:00.123456`): whole microseconds.
                        let date =
                            (self.rows == 0 || self.dated).then(|| super::number::parse_datetime_us(f)).flatten();
                        if self.rows == 0 && date.is_some() {
                            self.dated = true;
                            self.time_unit = 1e-6;
                        }
                        match date.or_else(|| parse_i64(f).filter(|_| self.rows == 0 || self.t_base.is_some())) {
                            Some(v) => Stamp::Int(v),
                            None if self.dated => {
                                let why = format!(
                                    "column `{}`: `{}` is not a date and time as the first row's (YYYY-MM-DD HH:MM:SS)",
                                    self.names[ti],
                                    String::from_utf8_lossy(f)
                                );
                                return Err(parse_err(path, ln, s as u64 + 1, why));
                            }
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
        if let Some(c) = self.row.iter().zip(&self.limits).position(|(v, l)| v.abs() > *l) {
            // Where the cell is (the fast path did not split the line).
            if split.is_none() {
                let _ = self.split(line, buf, ln);
            }
            let i = self.picked[c];
            let at = self.ranges.get(i).map_or(1, |&(s, _)| s as u64 + 1);
            let why = format!(
                "column `{}`: {:e} is beyond the plausible rate of {} deg/s (a corrupt value?)",
                self.names[i], self.row[c], self.limits[c]
            );
            return Err(parse_err(path, ln, at, why).with_hint(Some(Hint::Implausible)));
        }
        let t = match stamp {
            Stamp::None => None,
            Stamp::Int(v) => Some(v.wrapping_sub(*self.t_base.get_or_insert(v)) as f64 * self.time_unit),
            Stamp::Float(v) if self.t_base.is_some() => {
                Some((v - self.t_base.map_or(0.0, |b| b as f64)) * self.time_unit)
            }
            Stamp::Float(v) => Some((v - *self.f_base.get_or_insert(v)) * self.time_unit),
        };
        let mut replaces = false;
        if let Some(t) = t {
            if self.rows > 0 && t <= self.t_last {
                let same = |a: &f64, b: &f64| a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan());
                if t == self.t_last {
                    // A row written twice: dropped. A repeated stamp with other values: the
                    // row the options say.
                    if self.row.iter().zip(&self.prev).all(|(a, b)| same(a, b)) {
                        self.repeated += 1;
                        return Ok(None);
                    }
                    match self.duplicates {
                        Duplicates::First => {
                            self.resolved += 1;
                            return Ok(None);
                        }
                        Duplicates::Last => {
                            self.resolved += 1;
                            replaces = true;
                        }
                        Duplicates::Error => {}
                    }
                }
                if !replaces {
                    let text = self.split(line, buf, ln).map_or(line, |(t, _)| t);
                    let r = &self.ranges;
                    let s = self.time_idx.map_or(0, |ti| r[ti].0);
                    let f = self.time_idx.map_or(&text[..0], |ti| trim(&text[r[ti].0..r[ti].1]));
                    let base = self.t_base.map_or(self.f_base.unwrap_or(0.0), |b| b as f64);
                    let prev = self.t_last / self.time_unit + base;
                    let (now, unit) = (String::from_utf8_lossy(f), if self.time_unit == 1.0 { " s" } else { "" });
                    let what = if t == self.t_last {
                        format!(
                            "time {now}{unit} repeats with other values than the row before (--duplicates \
                             first or last says which row to keep)"
                        )
                    } else {
                        format!("time {now}{unit} does not increase after {prev}{unit}")
                    };
                    return Err(parse_err(path, ln, s as u64 + 1, what));
                }
            }
            if self.rows == 0 {
                self.t_first = t;
            }
            self.t_last = t;
        }
        if !replaces {
            self.rows += 1;
        }
        Ok(Some((t, replaces)))
    }
}

/// A CSV read a line at a time, each row as soon as its line is complete (a pipe, a log being
/// written, a serial port): the header first, then [`CsvStream::next_row`].
#[derive(Debug)]
pub struct CsvStream<R> {
    input: BufReader<R>,
    path: PathBuf,
    rows: CsvRows,
    line: Vec<u8>,
    ln: u64,
    /// A headerless file's first line, read again as its first row.
    replay: Option<Vec<u8>>,
}

impl<R: Read> CsvStream<R> {
    /// Reads `input` up to its header line (the first that is not blank) and makes its columns
    /// as `opts` picks them.
    pub fn new(input: R, path: &Path, opts: &CsvOptions) -> Result<Self, IoError> {
        if opts.duplicates == Duplicates::Last {
            return Err(IoError::data(
                path,
                "--duplicates last needs the row after a row to output it; a live stream can keep the first \
                 (--duplicates first)",
            ));
        }
        let mut input = BufReader::with_capacity(1 << 16, input);
        let mut line = Vec::new();
        let mut ln = 0;
        let header = loop {
            if !read_line(&mut input, &mut line).map_err(|e| IoError::io(path, e))? {
                return Err(IoError::data(path, "empty input: expected a header line"));
            }
            ln += 1;
            if let Some(text) =
                header_text(&line).map_err(|why| IoError::parse(path, ln, 1, why).with_hint(Some(Hint::Binary)))?
            {
                break text;
            }
        };
        let rows = CsvRows::new(&header, path, ln, opts)?;
        let replay = rows.headerless().then(|| header.into_bytes());
        if replay.is_some() {
            ln -= 1;
        }
        Ok(Self { input, path: path.to_path_buf(), rows, line, ln, replay })
    }

    /// The names of the columns read.
    pub fn columns(&self) -> &[String] {
        self.rows.columns()
    }

    /// The line last read, 1-based.
    pub fn line(&self) -> u64 {
        self.ln
    }

    /// The next row: its time (s since the first row's stamp; None without a time column) and
    /// its values; `Ok(None)` at the end of the input. A malformed line is `Ok(Some(Err(..)))`
    /// naming it, and reading goes on after it; a failure to read is `Err`, and final. Blank
    /// lines are passed over.
    #[allow(clippy::type_complexity)]
    pub fn next_row(&mut self) -> Result<Option<Result<(Option<f64>, &[f64]), IoError>>, IoError> {
        loop {
            match self.replay.take() {
                Some(first) => self.line = first,
                None if !read_line(&mut self.input, &mut self.line).map_err(|e| IoError::io(&self.path, e))? => {
                    return Ok(None);
                }
                None => {}
            }
            self.ln += 1;
            if self.line.iter().all(|b| b.is_ascii_whitespace()) {
                continue;
            }
            // A row written twice, or a repeated stamp under --duplicates first: the next line.
            let t = match self.rows.parse(&self.line, &self.path, self.ln) {
                Ok(Parsed::Dropped) => continue,
                Ok(Parsed::Row(t, _) | Parsed::Replaces(t, _)) => t,
                Err(e) => return Ok(Some(Err(e))),
            };
            return Ok(Some(Ok((t, &self.rows.row))));
        }
    }

    /// The first row's time stamp as the file wrote it (None before the first row, or
    /// without a time column): the times of [`CsvStream::next_row`] are relative to it.
    pub fn origin(&self) -> Option<crate::TimeOrigin> {
        self.rows.origin()
    }

    /// What the parser assumed about the input's shape so far ([`CsvRows::notes`]).
    pub fn notes(&self) -> Vec<String> {
        self.rows.notes()
    }
}

/// The next line of `input` into `line`, without its end (`\n`, `\r\n`); false at the end.
fn read_line<R: BufRead>(input: &mut R, line: &mut Vec<u8>) -> std::io::Result<bool> {
    line.clear();
    let n = input.read_until(b'\n', line)?;
    while matches!(line.last(), Some(b'\n' | b'\r')) {
        line.pop();
    }
    Ok(n > 0)
}
