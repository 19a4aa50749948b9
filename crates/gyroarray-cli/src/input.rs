//! Opening an input file (`-` for stdin) and the CSV flags every reading subcommand shares.

use crate::Failure;
use anyhow::anyhow;
use gyroarray_io::{
    Columns, CsvOptions, Delimiter, ImuOptions, Missing, RawFormat, Recording, read_csv_sized, read_raw,
};
use std::io::Read;
use std::path::{Path, PathBuf};

/// How to read a CSV recording (flattened into each subcommand's flags).
#[derive(clap::Args)]
pub struct CsvArgs {
    /// Columns, by header name or 1-based index, comma-separated, or `all` (every column but
    /// the time and `truth`).
    #[arg(long, default_value = "all")]
    pub columns: String,
    /// Sample rate, Hz (needed when there is no time column).
    #[arg(long, value_name = "HZ")]
    pub rate: Option<f64>,
    /// Name of the time column, seconds.
    #[arg(long, default_value = "time_s", value_name = "NAME")]
    pub time_column: String,
    /// Units of the input rates: auto (deg/s, unless a column's header names rad/s, as
    /// EuRoC's `w_RS_S_x [rad s^-1]` does), dps (deg/s) or rads (rad/s). Results are in deg/s.
    #[arg(long, default_value = "auto", value_parser = ["auto", "dps", "rads"])]
    pub units: String,
    /// Multiply every rate by K after the units (raw LSB to deg/s: 1/131 for an MPU-6050 at
    /// +-250 deg/s).
    #[arg(long, default_value_t = 1.0, value_name = "K")]
    pub scale: f64,
    /// Field separator: auto (`,` `;` or tab, whichever the first line uses, else
    /// whitespace), comma, semicolon, tab, space.
    #[arg(long, default_value = "auto", value_parser = ["auto", "comma", "semicolon", "tab", "space"])]
    pub delimiter: String,
    /// Unit of the time column: auto (from its name: `[ns]`, `_ms`, `(us)`, ..; else s), s,
    /// ms, us, ns.
    #[arg(long, default_value = "auto", value_parser = ["auto", "s", "ms", "us", "ns"])]
    pub time_unit: String,
    /// A missing value (an empty cell, NaN, NA, null): error (naming the line), or skip (a
    /// missing sample: filters skip their update, Allan analysis treats it as a gap).
    #[arg(long, default_value = "error", value_parser = ["error", "skip"])]
    pub missing: String,
    /// Gaps in the time stamps (a step over 1.5 times the mean): error (naming where), split
    /// (the stretches between gaps are analysed apart: Allan analysis pools them, filters
    /// start again after each), or interpolate (the missing samples filled linearly).
    #[arg(long, default_value = "error", value_parser = ["error", "split", "interpolate"])]
    pub gaps: String,
}

impl CsvArgs {
    /// The factor that takes input rates to deg/s (with --units auto, the columns whose
    /// header names rad/s are converted besides).
    pub fn scale(&self) -> f64 {
        self.scale * if self.units == "rads" { gyroarray::units::DEG_PER_RAD } else { 1.0 }
    }

    /// The reader's options for these flags.
    pub fn options(&self) -> CsvOptions {
        let columns = if self.columns == "all" {
            Columns::All
        } else {
            Columns::Named(self.columns.split(',').map(|c| c.trim().to_string()).collect())
        };
        let delimiter = match self.delimiter.as_str() {
            "comma" => Some(Delimiter::Byte(b',')),
            "semicolon" => Some(Delimiter::Byte(b';')),
            "tab" => Some(Delimiter::Byte(b'\t')),
            "space" => Some(Delimiter::Whitespace),
            _ => None,
        };
        let time_unit_s = match self.time_unit.as_str() {
            "s" => Some(1.0),
            "ms" => Some(1e-3),
            "us" => Some(1e-6),
            "ns" => Some(1e-9),
            _ => None,
        };
        CsvOptions {
            columns,
            time_column: Some(self.time_column.clone()),
            rate_hz: self.rate,
            scale: self.scale(),
            auto_units: self.units == "auto",
            delimiter,
            time_unit_s,
            missing: if self.missing == "skip" { Missing::Skip } else { Missing::Error },
            keep_time: false,
        }
    }
}

/// The input-format flags of the reading subcommands.
#[derive(clap::Args)]
pub struct RawArgs {
    /// Input format: auto (from the extension .mcap .bag .ulg, else the first bytes, else
    /// CSV), csv, mcap (ROS 2, sensor_msgs/msg/Imu), bag (ROS 1, sensor_msgs/Imu), ulog (PX4
    /// sensor_gyro or sensor_combined), or raw little-endian f64, f32 or i16 (channels
    /// interleaved; needs --rate; i16 is raw LSB: give --scale).
    #[arg(long, default_value = "auto", value_parser = ["auto", "csv", "mcap", "bag", "ulog", "f64", "f32", "i16"])]
    pub input_format: String,
    /// Channels in a raw file.
    #[arg(long, default_value_t = 1, value_name = "N")]
    pub channels: usize,
    /// IMU topics of an MCAP, bag or ULog to read, in this order (comma-separated or
    /// repeated; ULog instances as sensor_gyro.0, sensor_gyro.1). Default: every IMU topic.
    /// Each topic is one IMU; its channels are TOPIC:x, TOPIC:y, TOPIC:z (--columns picks).
    #[arg(long, value_name = "TOPIC", value_delimiter = ',')]
    pub topic: Vec<String>,
}

/// What an input holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    Csv,
    Mcap,
    Bag,
    Ulog,
    Raw(RawFormat),
}

impl RawArgs {
    /// Whether the input is raw binary (by flag: raw files are never detected).
    pub fn is_raw(&self) -> bool {
        matches!(self.input_format.as_str(), "f64" | "f32" | "i16")
    }

    /// The raw sample type.
    pub fn format(&self) -> RawFormat {
        match self.input_format.as_str() {
            "f32" => RawFormat::F32,
            "i16" => RawFormat::I16,
            _ => RawFormat::F64,
        }
    }

    /// The rate a raw file needs.
    pub fn rate(&self, csv: &CsvArgs) -> Result<f64, Failure> {
        csv.rate.ok_or_else(|| Failure::input(anyhow!("--input-format {} needs --rate", self.input_format)))
    }

    /// What `input` holds, by flag, extension or first bytes; the input comes back whole.
    pub fn kind(&self, input: Input) -> Result<(Kind, Input), Failure> {
        let kind = match self.input_format.as_str() {
            "csv" => Some(Kind::Csv),
            "mcap" => Some(Kind::Mcap),
            "bag" => Some(Kind::Bag),
            "ulog" => Some(Kind::Ulog),
            "auto" => None,
            _ => Some(Kind::Raw(self.format())),
        };
        if let Some(k) = kind {
            return Ok((k, input));
        }
        let ext = input.0.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("mcap") => return Ok((Kind::Mcap, input)),
            Some("bag") => return Ok((Kind::Bag, input)),
            Some("ulg" | "ulog") => return Ok((Kind::Ulog, input)),
            _ => {}
        }
        let (name, mut reader, size) = input;
        let mut head = Vec::with_capacity(16);
        (&mut reader)
            .take(16)
            .read_to_end(&mut head)
            .map_err(|e| Failure::input(anyhow!("{}: {e}", name.display())))?;
        let kind = if head.starts_with(b"\x89MCAP") {
            Kind::Mcap
        } else if head.starts_with(b"#ROSBAG") {
            Kind::Bag
        } else if head.starts_with(b"ULog\x01\x12\x35") {
            Kind::Ulog
        } else {
            Kind::Csv
        };
        Ok((kind, (name, Box::new(std::io::Cursor::new(head).chain(reader)), size)))
    }

    /// The IMU-log options of these flags.
    pub fn imu_options(&self, csv: &CsvArgs) -> ImuOptions {
        let o = csv.options();
        ImuOptions { topics: self.topic.clone(), columns: o.columns, scale: csv.scale, missing: o.missing }
    }
}

/// Reads a whole recording, of any format, in deg/s, and checks its sample rate.
pub fn read_recording(input: Input, csv: &CsvArgs, raw: &RawArgs) -> Result<Recording, Failure> {
    read_recording_with(input, csv, raw, false)
}

/// [`read_recording`], keeping a CSV's time stamps when `keep_time`.
pub fn read_recording_with(input: Input, csv: &CsvArgs, raw: &RawArgs, keep_time: bool) -> Result<Recording, Failure> {
    let (kind, input) = raw.kind(input)?;
    let (name, reader, size) = input;
    let rec = match kind {
        Kind::Csv => return read_csv_with((name, reader, size), &CsvOptions { keep_time, ..csv.options() }),
        Kind::Raw(format) => {
            let rate = raw.rate(csv)?;
            let mut rec = read_raw(reader, &name, raw.channels, format, rate, size)?;
            let scale = csv.scale();
            if scale != 1.0 {
                rec.channels.iter_mut().flatten().for_each(|v| *v *= scale);
            }
            rec
        }
        Kind::Mcap => gyroarray_io::read_mcap(reader, &name, &raw.imu_options(csv))?,
        Kind::Ulog => gyroarray_io::read_ulog(reader, &name, &raw.imu_options(csv))?,
        Kind::Bag => {
            if size.is_none() {
                return Err(Failure::input(anyhow!(
                    "{}: a ROS 1 bag is read from a file (the reader maps it), not from a pipe",
                    name.display()
                )));
            }
            drop(reader);
            gyroarray_io::read_bag(&name, &raw.imu_options(csv))?
        }
    };
    usable(rec, name)
}

/// Reads a whole CSV recording from `reader` and checks its sample rate.
fn read_csv_with(input: Input, opts: &CsvOptions) -> Result<Recording, Failure> {
    let (name, reader, size) = input;
    let rec = read_csv_sized(reader, &name, opts, size)?;
    usable(rec, name)
}

/// `rec` named `name`, if its sample rate is usable.
pub fn usable(mut rec: Recording, name: PathBuf) -> Result<Recording, Failure> {
    if !(rec.rate_hz.is_finite() && rec.rate_hz > 0.0) {
        return Err(Failure::input(anyhow!("{}: the sample rate {} Hz is not usable", name.display(), rec.rate_hz)));
    }
    rec.source = name;
    Ok(rec)
}

/// An opened input: its name for messages, a reader, and its length in bytes when it is a
/// regular file.
pub type Input = (PathBuf, Box<dyn Read>, Option<u64>);

/// Opens `path`, or stdin for `-`, with a progress bar of the bytes read (on a terminal).
pub fn open(path: &Path) -> Result<Input, Failure> {
    use crate::output::ProgressReader;
    if path == Path::new("-") {
        return Ok((PathBuf::from("<stdin>"), Box::new(ProgressReader::new(std::io::stdin().lock(), None)), None));
    }
    let f = std::fs::File::open(path).map_err(|e| Failure::input(anyhow!("{}: {e}", path.display())))?;
    let size = f.metadata().ok().filter(|m| m.is_file()).map(|m| m.len());
    Ok((path.to_path_buf(), Box::new(ProgressReader::new(f, size)), size))
}

/// Applies `--gaps` to a recording: an error at the first gap; for split the stretches after
/// the gaps, as (index of the first sample after the gap, samples missing in it); or the
/// missing samples filled in by linear interpolation between their neighbours (interpolate;
/// no stretches then). Either way the rate becomes that of the steps that are not gaps.
pub fn apply_gaps(rec: &mut Recording, args: &CsvArgs) -> Result<Vec<(usize, usize)>, Failure> {
    let Some(steps) = rec.steps.as_ref().filter(|s| s.gaps > 0) else { return Ok(Vec::new()) };
    let first = steps.gap_list[0];
    // The sample period, from the steps that are not gaps.
    let n_steps = rec.channels.first().map_or(0, Vec::len).saturating_sub(1);
    let gap_sum: f64 = steps.gap_list.iter().map(|g| g.step_s).sum();
    let period = if n_steps > steps.gaps {
        (steps.mean_s * n_steps as f64 - gap_sum) / (n_steps - steps.gaps) as f64
    } else {
        steps.mean_s
    };
    if args.gaps == "error" {
        return Err(Failure::input(anyhow!(
            "{}: {} gap(s) in the time stamps, the first of {:.6} s (about {} samples missing at the {:.6} s sample period) before {} {}; \
             --gaps split analyses the stretches apart, --gaps interpolate fills them",
            rec.source.display(),
            steps.gaps,
            first.step_s,
            first.missing(period),
            period,
            steps.position,
            first.line
        )));
    }
    if steps.gaps > steps.gap_list.len() {
        return Err(Failure::input(anyhow!(
            "{}: {} gaps, more than the {} this handles",
            rec.source.display(),
            steps.gaps,
            steps.gap_list.len()
        )));
    }
    let at: Vec<usize> = steps.gap_list.iter().map(|g| g.sample).collect();
    let fill: Vec<usize> = steps.gap_list.iter().map(|g| g.missing(period)).collect();
    rec.rate_hz = 1.0 / period;
    if args.gaps == "split" {
        return Ok(at.into_iter().zip(fill).collect());
    }
    rec.times = None; // the filled samples have none
    for c in &mut rec.channels {
        let mut out = gyroarray_io::long_vec(c.len() + fill.iter().sum::<usize>() + 1);
        let mut from = 0;
        for (&s, &q) in at.iter().zip(&fill) {
            out.extend_from_slice(&c[from..s]);
            let (a, b) = (c[s - 1], c[s]);
            out.extend((1..=q).map(|j| a + (b - a) * j as f64 / (q + 1) as f64));
            from = s;
        }
        out.extend_from_slice(&c[from..]);
        *c = out;
    }
    Ok(Vec::new())
}

/// The stretches of `y` between the `breaks` (indices where a stretch starts) and its missing
/// (NaN) samples, which belong to none.
pub fn stretches<'a>(y: &'a [f64], breaks: &[usize]) -> Vec<&'a [f64]> {
    spans(y.len(), breaks)
        .into_iter()
        .flat_map(|(from, to)| y[from..to].split(|v| v.is_nan()))
        .filter(|run| !run.is_empty())
        .collect()
}

/// The sample ranges of a record of `len` samples between `breaks` (where stretches start).
pub fn spans(len: usize, breaks: &[usize]) -> Vec<(usize, usize)> {
    let mut cuts: Vec<usize> = breaks.iter().copied().filter(|&b| b > 0 && b < len).collect();
    cuts.push(len);
    let mut from = 0;
    cuts.into_iter().map(|to| (std::mem::replace(&mut from, to), to)).collect()
}

/// The longest sample range with no gap (`breaks`) and no missing value in any channel.
pub fn longest_complete(channels: &[Vec<f64>], breaks: &[usize]) -> (usize, usize) {
    let len = channels.first().map_or(0, Vec::len);
    let (mut best, mut start) = ((0, 0), 0);
    let mut b = breaks.iter().peekable();
    for k in 0..=len {
        let cut = k == len || b.peek() == Some(&&k) || channels.iter().any(|c| c[k].is_nan());
        if b.peek() == Some(&&k) {
            b.next();
        }
        if cut {
            if k - start > best.1 - best.0 {
                best = (start, k);
            }
            // A break starts a stretch at k; a missing value starts one after it.
            start = if k < len && channels.iter().any(|c| c[k].is_nan()) { k + 1 } else { k };
        }
    }
    best
}

/// Reads one recording from `files`: one file as [`read_recording_with`]; several, each
/// read with its time stamps and aligned on the first file's: every other file gives, at
/// each of its stamps, its sample nearest in time within half a sample period (else the
/// sample is missing: an error, or NaN with --missing skip). Column names that repeat across
/// files are prefixed with the file's stem.
pub fn read_inputs(files: &[PathBuf], csv: &CsvArgs, raw: &RawArgs, keep_time: bool) -> Result<Recording, Failure> {
    let [first, rest @ ..] = files else {
        return Err(Failure::input(anyhow!("no input file")));
    };
    if rest.is_empty() {
        return read_recording_with(open(first)?, csv, raw, keep_time);
    }
    let mut recs = Vec::with_capacity(files.len());
    for f in files {
        let rec = read_recording_with(open(f)?, csv, raw, true)?;
        if rec.times.is_none() || rec.origin_s.is_none() {
            return Err(Failure::input(anyhow!(
                "{}: aligning several files needs time stamps, and this one has none",
                rec.source.display()
            )));
        }
        recs.push(rec);
    }
    let mut seen = std::collections::HashMap::<String, usize>::new();
    for r in &recs {
        for n in &r.names {
            *seen.entry(n.clone()).or_default() += 1;
        }
    }
    let mut out = recs.remove(0);
    let origin = out.origin_s.unwrap_or(0.0);
    let times: Vec<f64> = out.times.clone().unwrap_or_default();
    let half = 0.5 / out.rate_hz;
    let stem = |r: &Recording| r.source.file_stem().map_or(String::new(), |s| s.to_string_lossy().into_owned());
    let prefix = |r: &Recording, n: &str| if seen[n] > 1 { format!("{}:{n}", stem(r)) } else { n.to_string() };
    out.names = out.names.iter().map(|n| prefix(&out, n)).collect();
    for r in recs {
        let their: Vec<f64> =
            r.times.as_deref().unwrap_or_default().iter().map(|t| t + r.origin_s.unwrap_or(0.0)).collect();
        let mut j = 0usize;
        let mut picks: Vec<Option<usize>> = Vec::with_capacity(times.len());
        for (k, t) in times.iter().enumerate() {
            let at = origin + t;
            gyroarray_io::step_to_nearest(&mut j, their.len(), |i| (their[i] - at).abs());
            if (their[j] - at).abs() <= half {
                picks.push(Some(j));
            } else if csv.missing == "skip" {
                picks.push(None);
            } else {
                return Err(Failure::input(anyhow!(
                    "{}: no sample within half a period ({:.6} s) of {}'s sample {} at {:.6} s (--missing skip makes it a missing sample)",
                    r.source.display(),
                    half,
                    out.source.display(),
                    k + 1,
                    at
                )));
            }
        }
        for (n, c) in r.names.iter().zip(&r.channels) {
            out.names.push(prefix(&r, n));
            out.channels.push(picks.iter().map(|p| p.map_or(f64::NAN, |i| c[i])).collect());
        }
    }
    if !keep_time {
        out.times = None;
    }
    Ok(out)
}
