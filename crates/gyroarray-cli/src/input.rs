//! Opening an input file (`-` for stdin) and the CSV flags every reading subcommand shares.

use crate::Failure;
use anyhow::anyhow;
use gyroarray_io::{
    Break, Columns, CsvOptions, Delimiter, GapMode, ImuOptions, Missing, RawFormat, Recording, read_csv_sized, read_raw,
};
use std::io::Read;
use std::path::{Path, PathBuf};

/// How to read a CSV recording (flattened into each subcommand's flags).
#[derive(clap::Args)]
pub struct CsvArgs {
    /// Columns, by header name or 1-based index, comma-separated, or `all`: every gyro
    /// column, known by its name or unit (`gx`, `GyrZ`, `Gyroscope X (deg/s)`, `imu3_gz_dps`,
    /// `w_RS_S_x [rad s^-1]`), never a time, `truth`, accelerometer, magnetometer or
    /// temperature column (when no column says gyro: every column whose name says nothing,
    /// such as `a` or `ch1`). `gyroarray info FILE` shows each column's role and axis.
    #[arg(long, default_value = "all")]
    pub columns: String,
    /// Only the gyro columns about this axis, of every IMU (x, y or z, from the names:
    /// `gz`, `imu2_gz_dps`, `Gyroscope Z`, `TOPIC:z`).
    #[arg(long, value_name = "AXIS", conflicts_with = "columns", value_parser = clap::value_parser!(gyroarray_io::Axis))]
    pub axis: Option<gyroarray_io::Axis>,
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
    /// The largest plausible rate, deg/s (after --units and --scale): a value beyond it is
    /// bad input (a corrupt cell or sample), named with its line or sample.
    #[arg(long, default_value_t = gyroarray_io::PLAUSIBLE_RATE_DPS, value_name = "DPS")]
    pub max_rate: f64,
}

impl CsvArgs {
    /// The factor that takes input rates to deg/s (with --units auto, the columns whose
    /// header names rad/s are converted besides).
    pub fn scale(&self) -> f64 {
        self.scale * if self.units == "rads" { gyroarray::units::DEG_PER_RAD } else { 1.0 }
    }

    /// The reader's options for these flags.
    pub fn options(&self) -> CsvOptions {
        let columns = if let Some(axis) = self.axis {
            Columns::Axis(axis)
        } else if self.columns == "all" {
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
        let mut o = CsvOptions::default();
        o.columns = columns;
        o.time_column = Some(self.time_column.clone());
        o.rate_hz = self.rate;
        o.scale = self.scale();
        o.auto_units = self.units == "auto";
        o.delimiter = delimiter;
        o.time_unit_s = time_unit_s;
        o.missing = if self.missing == "skip" { Missing::Skip } else { Missing::Error };
        o.max_abs = self.max_rate;
        o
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
            if matches!(k, Kind::Raw(_)) && self.channels == 0 {
                return Err(Failure::input(anyhow!("{}:1:1: --channels must be >= 1", input.0.display())));
            }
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
        let mut imu = ImuOptions::default();
        imu.topics = self.topic.clone();
        imu.columns = o.columns;
        imu.scale = csv.scale;
        imu.missing = o.missing;
        imu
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
        Kind::Csv => {
            let mut opts = csv.options();
            opts.keep_time = keep_time;
            return read_csv_with((name, reader, size), &opts);
        }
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
    // A value beyond the plausible rate, named where the user can find it: by byte offset in
    // a raw file, by sample and column in a log.
    if let Some((c, k, v)) = implausible(&rec, csv.max_rate) {
        let at = match kind {
            Kind::Raw(format) => {
                format!(
                    "at byte offset {} (sample {k}, channel {})",
                    (k * rec.channels.len() + c) * format.bytes(),
                    c + 1
                )
            }
            _ => format!("at sample {k} of {}", rec.names.get(c).map_or("?", String::as_str)),
        };
        return Err(Failure::input(anyhow!(
            "{}: value {v:e} {at} is beyond the plausible rate of {} deg/s (a corrupt value?) (--max-rate raises the \
             limit)",
            name.display(),
            csv.max_rate
        )));
    }
    usable(rec, name)
}

/// The first value of `rec` beyond `max` in magnitude: (channel, sample, value).
fn implausible(rec: &Recording, max: f64) -> Option<(usize, usize, f64)> {
    rec.channels.iter().enumerate().find_map(|(c, ch)| ch.iter().position(|v| v.abs() > max).map(|k| (c, k, ch[k])))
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

/// Opens `path`, or stdin for `-`, with a progress bar of the bytes read (on a terminal),
/// decompressed when it is gzip or zstd (by its first bytes; the progress is then of the
/// compressed bytes, and the length is unknown).
pub fn open(path: &Path) -> Result<Input, Failure> {
    use crate::output::ProgressReader;
    let (name, reader, size): Input = if path == Path::new("-") {
        (PathBuf::from("<stdin>"), Box::new(ProgressReader::new(std::io::stdin().lock(), None)), None)
    } else {
        let f = std::fs::File::open(path).map_err(|e| Failure::input(anyhow!("{}: {e}", path.display())))?;
        let size = f.metadata().ok().filter(|m| m.is_file()).map(|m| m.len());
        (path.to_path_buf(), Box::new(ProgressReader::new(f, size)), size)
    };
    let (reader, kind) =
        gyroarray_io::decompressed(reader).map_err(|e| Failure::input(anyhow!("{}: {e}", name.display())))?;
    Ok((name, reader, if kind.is_some() { None } else { size }))
}

/// Applies `--gaps` to a recording (see [`gyroarray_io::apply_gaps`]): the breaks after the
/// gaps with --gaps split, none otherwise.
pub fn apply_gaps(rec: &mut Recording, args: &CsvArgs) -> Result<Vec<Break>, Failure> {
    let mode = match args.gaps.as_str() {
        "split" => GapMode::Split,
        "interpolate" => GapMode::Interpolate,
        _ => GapMode::Error,
    };
    Ok(gyroarray_io::apply_gaps(rec, mode)?)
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
        recs.push(read_recording_with(open(f)?, csv, raw, true)?);
    }
    let missing = if csv.missing == "skip" { Missing::Skip } else { Missing::Error };
    let mut out = gyroarray_io::align(recs, missing)?;
    if !keep_time {
        out.times = None;
    }
    Ok(out)
}

/// Refuses to fuse columns about different axes (`gx`, `gy`, `gz` of one IMU are three
/// rotations, not three gyros of one): exit 2, naming the axes and the flags that pick one
/// axis of every IMU. Columns without an axis in their names are taken as one axis.
pub fn one_axis(names: &[String], src: &str, what: &str) -> Result<(), Failure> {
    use std::collections::BTreeMap;
    let mut by_axis: BTreeMap<gyroarray_io::Axis, Vec<&str>> = BTreeMap::new();
    for n in names {
        if let Some(a) = gyroarray_io::classify(n).axis {
            by_axis.entry(a).or_default().push(n);
        }
    }
    for n in names {
        let role = gyroarray_io::classify(n).role;
        if !role.may_be_rate() {
            crate::output::warn(&format!(
                "{src}: `{n}` is named like a {role} column; read as a rate, as --columns asks"
            ));
        }
    }
    if by_axis.len() < 2 {
        return Ok(());
    }
    let listing: Vec<String> = by_axis.iter().map(|(a, ns)| format!("{a}: {}", ns.join(", "))).collect();
    let Some((axis, cols)) = by_axis.iter().max_by_key(|(a, ns)| (ns.len(), **a)).map(|(a, ns)| (*a, ns.join(",")))
    else {
        return Ok(());
    };
    let others: Vec<String> = by_axis.keys().filter(|a| **a != axis).map(|a| format!("--axis {a}")).collect();
    Err(Failure::input(anyhow!(
        "{src}: {what} would fuse columns about different axes into one rate ({}), and each axis is a different \
         rotation. Pick one axis of every IMU: --axis {axis} (the same as --columns {cols}), or {}; or analyse \
         each column on its own (gyroarray allan)",
        listing.join("; "),
        others.join(" or ")
    )))
}
