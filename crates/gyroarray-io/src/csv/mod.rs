//! CSV recordings in: the header's columns and units, rows read fast and checked, the time
//! stamps' steps and gaps.

mod header;
mod lines;
mod number;
mod options;
mod rows;

pub use header::{names_rad_per_s, time_unit_from_name};
pub use lines::MAX_LINE;
pub use options::{Columns, CsvOptions, Delimiter, Duplicates, Missing, PLAUSIBLE_RATE_DPS};
pub use rows::{CsvRows, CsvStream, Parsed};

pub(crate) use options::pick_columns;

use crate::steps::StepStats;
use crate::{Hint, IoError, Recording, TimeSteps};
use header::header_text;
use lines::{Lines, lines_next};
use std::io::Read;
use std::path::Path;

pub(crate) fn parse_err(path: &Path, line: u64, column: u64, why: String) -> IoError {
    IoError::parse(path, line, column, why)
}

/// What a streamed CSV turned out to hold.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct CsvInfo {
    /// Names of the columns read.
    pub names: Vec<String>,
    /// Sample rate, Hz: the rate of the time steps that are not gaps (the rows over the span
    /// when there are none), or the rate given.
    pub rate_hz: f64,
    /// Data rows.
    pub rows: usize,
    /// The time stamps' steps, when there is a time column.
    pub steps: Option<TimeSteps>,
    /// The first time stamp as the file wrote it (the times are relative to it).
    pub origin: Option<crate::TimeOrigin>,
    /// What was assumed about the file's shape (trailing separators, rows short of the
    /// header's columns, rows written twice), a sentence each, for the user to see.
    pub notes: Vec<String>,
}

/// Reads a CSV recording with a header line. With a time column the rate is the sample count
/// over the time span, and time must increase; otherwise `rate_hz` is required. `size_hint`
/// (the input's length in bytes, when known) sizes the channels once, from the length of the
/// first rows.
pub fn read_csv<R: Read>(input: R, path: &Path, opts: &CsvOptions) -> Result<Recording, IoError> {
    read_csv_sized(input, path, opts, None)
}

/// [`read_csv`] of the file at `path`.
pub fn read_csv_file(path: &Path, opts: &CsvOptions) -> Result<Recording, IoError> {
    let f = std::fs::File::open(path).map_err(|e| IoError::io(path, e))?;
    let size = f.metadata().ok().filter(|m| m.is_file()).map(|m| m.len());
    read_csv_sized(f, path, opts, size)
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
        origin: info.origin,
        steps: info.steps,
        gaps: Vec::new(),
        notes: info.notes,
    })
}

/// The fewest lines worth reading ahead on every core.
const BATCH_MIN: usize = 4096;

/// Lines of [`for_each_csv_row`] in a buffer of their own: their ranges, and the fast path's
/// reading of them ahead (`pre`, for a batch worth it).
#[derive(Default)]
struct Batch {
    buf: Vec<u8>,
    ranges: Vec<(usize, usize)>,
    pre: rows::Prepared,
}

impl Batch {
    /// Whether the fast path reads the batch ahead, on every core.
    fn prepared(&self) -> bool {
        self.ranges.len() >= BATCH_MIN
    }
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
                if let Some(text) = header_text(&lines.buf[s..e])
                    .map_err(|why| parse_err(path, ln, 1, why).with_hint(Some(Hint::Binary)))?
                {
                    break text;
                }
            }
        }
    };
    let mut parser = CsvRows::new(&header, path, ln, opts)?;
    let picked_names = parser.columns().to_vec();
    let width = picked_names.len() + 1;
    let mut steps = StepStats::default();
    // The first rows are kept until their mean length sizes the caller's storage.
    const FIRST: usize = 64;
    let mut first: Vec<f64> = Vec::with_capacity(FIRST * width);
    let mut first_bytes = 0usize;
    let mut emitted = 0usize;
    // A row out: to the caller, or kept with the first rows until they size its storage (a
    // macro, not a closure: this is the per-row path).
    macro_rules! emit {
        ($t:expr, $row:expr) => {{
            emitted += 1;
            if emitted > FIRST {
                on_row($t, $row);
            } else {
                first.push($t);
                first.extend_from_slice($row);
                if emitted == FIRST {
                    flush_first(&mut on_header, &mut on_row, &picked_names, &first, first_bytes);
                }
            }
        }};
    }
    // With --duplicates last a row is held until the next shows whether it replaces it.
    let hold = opts.duplicates == Duplicates::Last;
    let mut pending: Vec<f64> = Vec::with_capacity(if hold { width } else { 0 });
    // A headerless file's first line is its first row.
    let mut replay = if parser.headerless { Some(header.into_bytes()) } else { None };
    if replay.is_some() {
        ln -= 1;
    }
    // One data line through the parser (`pre`: its fast reading done ahead, with its index).
    macro_rules! line {
        ($text:expr, $pre:expr) => {{
            let text: &[u8] = $text;
            ln += 1;
            if !text.iter().all(|b| b.is_ascii_whitespace()) {
                if parser.rows < FIRST {
                    first_bytes += text.len() + 1;
                }
                let (prev, done) = (parser.t_last, parser.rows + 1);
                let parsed = match parser.parse_prepared(text, path, ln, $pre)? {
                    Parsed::Dropped => None,
                    Parsed::Row(t, row) => Some((t, row, false)),
                    Parsed::Replaces(t, row) => Some((t, row, true)),
                };
                if let Some((t, row, replaces)) = parsed {
                    if let Some(t) = t.filter(|_| done > 1 && !replaces) {
                        steps.push(t - prev, ln, done - 1);
                    }
                    let t = t.unwrap_or(f64::NAN);
                    if hold {
                        if !replaces && !pending.is_empty() {
                            emit!(pending[0], &pending[1..]);
                        }
                        pending.clear();
                        pending.push(t);
                        pending.extend_from_slice(row);
                    } else {
                        emit!(t, row);
                    }
                }
            }
        }};
    }
    if let Some(first) = replay.take() {
        line!(&first, None);
    }
    // The lines go in batches, what the buffer holds after a read: while one batch passes
    // through the parser in order, one line at a time (every check and error as before), the
    // fast path reads the next on every core (CsvRows::prepare, with the parser as it was:
    // parse_prepared takes a line's reading only where the parser would still read it so),
    // the batch in a buffer of its own (Lines::hand_over).
    let (mut cur, mut next) = (Batch::default(), Batch::default());
    loop {
        // The next batch: the line that may need a read, then the lines already in the buffer.
        next.ranges.clear();
        let read = lines.next();
        if let Ok(Some(r)) = read {
            next.ranges.push(r);
            while let Some(r) = lines.next_buffered() {
                next.ranges.push(r);
            }
        }
        lines.hand_over(&mut next.buf);
        let spec = next.prepared().then(|| parser.clone());
        let passed: Result<(), IoError> = rayon::in_place_scope(|scope| {
            if let Some(spec) = &spec {
                let (buf, ranges, pre) = (&next.buf, &next.ranges, &mut next.pre);
                scope.spawn(move |_| spec.prepare(buf, ranges, pre));
            }
            for (j, &(s, e)) in cur.ranges.iter().enumerate() {
                line!(&cur.buf[s..e], cur.prepared().then_some((&cur.pre, j)));
            }
            Ok(())
        });
        passed?;
        // A read that failed fails after the lines before it, as it is met.
        match read {
            Ok(Some(_)) => std::mem::swap(&mut cur, &mut next),
            Ok(None) => break,
            Err(Some(e)) => return Err(IoError::io(path, e)),
            Err(None) => {
                return Err(parse_err(
                    path,
                    ln + 1,
                    1,
                    format!("line longer than {MAX_LINE} bytes: not a text recording"),
                ));
            }
        }
    }
    if !pending.is_empty() {
        emit!(pending[0], &pending[1..]);
    }
    let (rows, time_idx, t_first, t_last) = (parser.rows, parser.time_idx, parser.t_first, parser.t_last);
    let origin = parser.origin();
    if rows == 0 {
        return Err(parse_err(path, ln, 1, "no data rows after the header".into()));
    }
    if emitted < FIRST {
        flush_first(&mut on_header, &mut on_row, &picked_names, &first, first_bytes);
    }
    let notes = parser.notes();
    let steps = time_idx.and_then(|_| steps.finish());
    let rate_hz = match (opts.rate_hz, &steps) {
        (Some(r), _) => r,
        // With gaps, the rate of the steps that are not gaps (TimeSteps::sample_period_s).
        (None, Some(s)) if s.gaps > 0 => 1.0 / s.sample_period_s(),
        (None, _) if time_idx.is_some() && rows >= 2 => (rows - 1) as f64 / (t_last - t_first),
        (None, _) => return Err(parse_err(path, ln, 1, "one sample: a rate needs at least two time stamps".into())),
    };
    Ok(CsvInfo { names: picked_names, rate_hz, rows, steps, origin, notes })
}

/// CSV of every common dialect: the first of [`crate::READERS`], which also reads whatever no
/// other reader recognises.
pub(crate) struct CsvReader;

impl crate::Reader for CsvReader {
    fn name(&self) -> &'static str {
        "csv"
    }

    fn read(&self, source: crate::Source, opts: &crate::ReadOptions) -> Result<Recording, IoError> {
        read_csv_sized(source.reader, &source.name, &opts.csv(), source.size)
    }

    fn checks_values(&self) -> bool {
        true
    }

    fn is_text(&self) -> bool {
        true
    }
}

#[cfg(test)]
mod tests {
    use super::number::{parse_i64, parse_i64_prefix};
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
            read_csv("time_s,a\n0,1\n1,NaN\n".as_bytes(), Path::new("d.csv"), &d).unwrap_err().hint(),
            Some(crate::Hint::MissingValue)
        );
        assert_eq!(csv("time_s,a\n0,1\n1,\n", &d).unwrap_err(), "d.csv:3:3: column `a`: empty cell, expected a number");
        assert_eq!(csv("time_s,a\n0,1\n1,inf\n", &d).unwrap_err(), "d.csv:3:3: column `a`: inf is not a finite number");
        assert_eq!(
            csv("time_s,a\n0,1\n1,1.5x\n", &d).unwrap_err(),
            "d.csv:3:3: column `a`: expected a number, found `1.5x`"
        );
        assert_eq!(
            csv("time_s,a\n0,1\n0,2\n", &d).unwrap_err(),
            "d.csv:3:1: time 0 s repeats with other values than the row before (--duplicates first or last says \
             which row to keep)"
        );
        assert_eq!(csv("time_s,a\n0,1\n,2\n", &d).unwrap_err(), "d.csv:3:1: column `time_s`: no time stamp");
        let long = format!("time_s,a\n0,{}\n", "1".repeat(MAX_LINE + 10));
        assert_eq!(
            csv(&long, &d).unwrap_err(),
            format!("d.csv:2:1: line longer than {MAX_LINE} bytes: not a text recording")
        );
        // A row short of the header: a column read that it leaves out is an error (a missing
        // sample with --missing skip).
        assert_eq!(
            csv("time_s,a\n0,1\n1\n", &d).unwrap_err(),
            "d.csv:3:1: expected 2 fields as in the header, found 1: column `a` left out"
        );
        assert_eq!(
            csv("time_s,a\n0,1\n1,2,3\n", &d).unwrap_err(),
            "d.csv:3:1: expected 2 fields as in the header, found 3"
        );
        assert!(csv("time_s,a\n1,1\n0.5,2\n", &d).unwrap_err().starts_with("d.csv:3:1: time 0.5 s does not increase"));
        assert!(csv("time_s,a\n0,1\n", &d).unwrap_err().contains("one sample"));
        assert!(csv("x,a\n0,1\n", &d).unwrap_err().contains("no time column `time_s`"));
        let e = read_csv("1,2\n3,4\n".as_bytes(), Path::new("d.csv"), &d).unwrap_err();
        assert_eq!((e.to_string(), e.hint()), ("d.csv:1:1: no header line".into(), Some(crate::Hint::NoHeader)));
        // Loggers write NaN and infinities for a dropped sample: the hint says how to read past it.
        assert_eq!(
            read_csv("time_s,a\n0,1\n1,-Infinity\n".as_bytes(), Path::new("d.csv"), &d).unwrap_err().hint(),
            Some(crate::Hint::MissingValue)
        );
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

    /// Shapes real loggers write: RFC 4180 quoting (phyphox quotes its header; a quoted field
    /// may hold the delimiter and `""`), an Xsens DOT export (header columns no row fills,
    /// every row ending in `, `, dropouts written `NaN` and `Infinity`), and rows written twice.
    #[test]
    fn logger_shapes() {
        let skip = CsvOptions { missing: Missing::Skip, auto_units: true, ..Default::default() };
        let phyphox = "\"Time (s)\",\"Gyroscope x (rad/s)\",\"Gyroscope y (rad/s)\",\"Gyroscope z (rad/s)\"\r\n\
                       0.0,1.0,2.0,3.0\r\n\
                       \"0.01\",\"1.0\",2.0,3.0\r\n\
                       0.02,1.0,2.0,3.0\r\n";
        let r = csv(phyphox, &skip).unwrap();
        assert_eq!(r.names, vec!["Gyroscope x (rad/s)", "Gyroscope y (rad/s)", "Gyroscope z (rad/s)"]);
        assert_eq!(r.channels[0], vec![1f64.to_degrees(); 3]);
        assert!((r.rate_hz - 100.0).abs() < 1e-9);
        assert!(r.notes.is_empty());
        // A quoted name holding the delimiter and a doubled quote.
        let r = csv("time_s,\"gyro \"\"x\"\", deg/s\"\n0,1\n1,2\n", &CsvOptions::default()).unwrap();
        assert_eq!(r.names, vec!["gyro \"x\", deg/s"]);
        // The DOT export's shape.
        let dot = "PacketCounter,time_s,Acc_X,Acc_Y,Acc_Z,w_x,w_y,w_z,Mag_X,Mag_Y,Mag_Z\n\
                   0,0,0,0,0,0,0,0, \n\
                   1,0.01,0.1,0.2,9.8,1.5,-2.5,0.25, \n\
                   2,0.02,NaN, NaN, NaN, Infinity, -Infinity, Infinity, \n\
                   3,0.03,0.1,0.2,9.8,1.5,-2.5,0.25, \n";
        let r = csv(
            dot,
            &CsvOptions { columns: Columns::Named(vec!["w_x".into(), "w_y".into(), "w_z".into()]), ..skip.clone() },
        )
        .unwrap();
        assert_eq!(r.channels[0].len(), 4);
        assert!(r.channels.iter().all(|c| c[2].is_nan() && !c[3].is_nan()));
        assert_eq!(r.channels[1][1], -2.5);
        assert_eq!(r.notes.len(), 1, "{:?}", r.notes);
        assert!(r.notes[0].contains("the columns left out (Mag_Y, Mag_Z) read as empty cells"), "{:?}", r.notes);
        // By default the DOT's gyro columns are the ones read, and the trailing separator of a
        // full row is no data.
        let r = csv("time_s,w_x,w_y\n0,1,2,\n1,1,2,\n", &CsvOptions::default()).unwrap();
        assert_eq!(r.names, vec!["w_x", "w_y"]);
        assert!(r.notes[0].contains("a trailing separator"), "{:?}", r.notes);
        // A row written twice (a logger's copy of the row before, stamp included) is dropped
        // and counted; a repeated stamp with other values takes --duplicates.
        let twice = "time_s,a\n0,1\n0.5,2\n0.5,2\n1.0,3\n";
        let r = csv(twice, &CsvOptions::default()).unwrap();
        assert_eq!(r.channels[0], vec![1.0, 2.0, 3.0]);
        assert_eq!(r.rate_hz, 2.0);
        assert_eq!(r.notes, vec!["1 row written twice (stamp and values as the row before) dropped".to_string()]);
        let other = "time_s,a\n0,1\n0.5,2\n0.5,7\n1.0,3\n";
        assert!(csv(other, &CsvOptions::default()).unwrap_err().starts_with("d.csv:4:1: time 0.5 s repeats"));
        let keep = |d: Duplicates| csv(other, &CsvOptions { duplicates: d, ..Default::default() }).unwrap();
        assert_eq!(keep(Duplicates::First).channels[0], vec![1.0, 2.0, 3.0]);
        let last = keep(Duplicates::Last);
        assert_eq!(last.channels[0], vec![1.0, 7.0, 3.0]);
        assert_eq!(last.rate_hz, 2.0);
        assert!(last.notes[0].contains("the last row of each stamp kept"), "{:?}", last.notes);
        // Long files: the rows after the first 64 go the same way.
        let mut long = String::from("time_s,a\n");
        for k in 0..200 {
            long.push_str(&format!("{k},{k}\n"));
            if k % 50 == 7 {
                long.push_str(&format!("{k},{k}\n"));
            }
        }
        let r = csv(&long, &CsvOptions { duplicates: Duplicates::Last, ..Default::default() }).unwrap();
        assert_eq!(r.channels[0], (0..200).map(f64::from).collect::<Vec<_>>());
        assert_eq!(r.notes, vec!["4 rows written twice (stamp and values as the row before) dropped".to_string()]);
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
        assert_eq!(time_unit_from_name("TimeUS"), 1e-6);
        assert_eq!(time_unit_from_name("timestampNs"), 1e-9);
        assert_eq!(time_unit_from_name("times"), 1.0);
    }
}
