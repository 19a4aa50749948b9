//! Opening an input file (`-` for stdin) and the CSV flags every reading subcommand shares.

use crate::Failure;
use anyhow::anyhow;
use gyroarray_io::{Columns, CsvOptions, Delimiter, Format, GapMode, Missing, ReadOptions, Recording, Source, Units};
use std::path::{Path, PathBuf};

/// How to read a CSV recording (flattened into each subcommand's flags).
#[derive(clap::Args)]
pub struct CsvArgs {
    /// Columns, by header name or 1-based index, comma-separated, or `all`: every gyro
    /// column, known by its name or unit (`gx`, `GyrZ`, `Gyroscope X (deg/s)`, `imu3_gz_dps`,
    /// `w_RS_S_x [rad s^-1]`), never a time, `truth`, accelerometer, magnetometer or
    /// temperature column (when no column says gyro: every column whose name says nothing,
    /// such as `a` or `ch1`). `accel`: every accelerometer column, read in m/s^2 (for
    /// `allan`); `imu`: the gyro columns, then the accelerometer columns. `gyroarray info FILE`
    /// shows each column's role and axis.
    #[arg(long, default_value = "all")]
    pub columns: String,
    /// Only the gyro columns about this axis, of every IMU (x, y or z, from the names:
    /// `gz`, `imu2_gz_dps`, `Gyroscope Z`, `TOPIC:z`).
    #[arg(long, value_name = "AXIS", conflicts_with = "columns", value_parser = clap::value_parser!(gyroarray_io::Axis))]
    pub axis: Option<gyroarray_io::Axis>,
    /// Rotated sensors: COLUMN=AXIS pairs, comma-separated, saying which board axis a column
    /// reads and with which sign (`imu2_gy=-x,imu2_gx=y`: IMU 2 mounted turned 90 degrees
    /// about z). A mapped column is a gyro about its board axis, its values negated for `-`;
    /// `--axis x` then picks it with the columns named about x.
    #[arg(long, value_name = "COLUMN=AXIS,...", value_delimiter = ',', value_parser = clap::value_parser!(gyroarray_io::AxisMap))]
    pub map: Vec<gyroarray_io::AxisMap>,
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
    /// A time stamp that repeats with other values: error (naming the line), or keep the first
    /// or the last row of each (a row written twice, stamp and values equal, is always
    /// dropped, with a count on stderr).
    #[arg(long, default_value = "error", value_parser = ["error", "first", "last"])]
    pub duplicates: String,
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
    /// The --map entries (none without the flag).
    pub fn map(&self) -> &[gyroarray_io::AxisMap] {
        &self.map
    }

    /// The factor that takes input rates to deg/s (with --units auto, the columns whose
    /// header names rad/s are converted besides).
    pub fn scale(&self) -> f64 {
        self.read_options().total_scale()
    }

    /// The library's reading options for these flags (the format and the raw and log flags
    /// at their defaults: see [`read_options`]).
    pub fn read_options(&self) -> ReadOptions {
        let mut o = ReadOptions::default();
        o.columns = if let Some(axis) = self.axis { Columns::Axis(axis) } else { Columns::from_spec(&self.columns) };
        o.delimiter = match self.delimiter.as_str() {
            "comma" => Some(Delimiter::Byte(b',')),
            "semicolon" => Some(Delimiter::Byte(b';')),
            "tab" => Some(Delimiter::Byte(b'\t')),
            "space" => Some(Delimiter::Whitespace),
            _ => None,
        };
        o.time_unit_s = match self.time_unit.as_str() {
            "s" => Some(1.0),
            "ms" => Some(1e-3),
            "us" => Some(1e-6),
            "ns" => Some(1e-9),
            _ => None,
        };
        o.time_column = Some(self.time_column.clone());
        o.rate_hz = self.rate;
        o.units = match self.units.as_str() {
            "dps" => Units::Dps,
            "rads" => Units::Rads,
            _ => Units::Auto,
        };
        o.scale = self.scale;
        o.map = self.map().to_vec();
        o.missing = if self.missing == "skip" { Missing::Skip } else { Missing::Error };
        o.duplicates = match self.duplicates.as_str() {
            "first" => gyroarray_io::Duplicates::First,
            "last" => gyroarray_io::Duplicates::Last,
            _ => gyroarray_io::Duplicates::Error,
        };
        o.max_rate_dps = self.max_rate;
        o.gaps = Some(match self.gaps.as_str() {
            "split" => GapMode::Split,
            "interpolate" => GapMode::Interpolate,
            _ => GapMode::Error,
        });
        o
    }

    /// The CSV reader's options for these flags.
    pub fn options(&self) -> CsvOptions {
        self.read_options().csv()
    }
}

/// The input-format flags of the reading subcommands.
#[derive(clap::Args)]
pub struct RawArgs {
    /// Input format: auto (from the extension .mcap .bag .ulg, else the first bytes, else
    /// CSV), csv, mcap (ROS 2, sensor_msgs/msg/Imu), bag (ROS 1, sensor_msgs/Imu), ulog (PX4
    /// sensor_gyro or sensor_combined), or raw little-endian f64, f32 or i16 (channels
    /// interleaved; needs --rate; i16 is raw LSB: give --scale).
    #[arg(long, default_value = "auto", value_parser = clap::builder::PossibleValuesParser::new(gyroarray_io::format_names()))]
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

impl RawArgs {
    /// The format the flag names (auto when it names none).
    pub fn format(&self) -> Format {
        self.input_format.parse().unwrap_or_default()
    }

    /// The rate a raw file needs.
    pub fn rate(&self, csv: &CsvArgs) -> Result<f64, Failure> {
        csv.rate.ok_or_else(|| Failure::input(anyhow!("--input-format {} needs --rate", self.input_format)))
    }

    /// What `input` holds, by flag, extension or first bytes; the input comes back whole.
    pub fn kind(&self, input: Source) -> Result<(Format, Source), Failure> {
        if self.format().raw().is_some() && self.channels == 0 {
            return Err(Failure::input(anyhow!("{}:1:1: --channels must be >= 1", input.name.display())));
        }
        input.detect(self.format()).map_err(|e| Failure::input(anyhow!("{e}")))
    }
}

/// The library's reading options for the flags of a reading subcommand.
pub fn read_options(csv: &CsvArgs, raw: &RawArgs, keep_time: bool) -> ReadOptions {
    let mut o = csv.read_options();
    o.format = raw.format();
    o.channels = raw.channels;
    o.topics = raw.topic.clone();
    o.keep_time = keep_time;
    o
}

/// --start/--end: the stretch of a recording a command reads, by seconds since its first
/// sample.
#[derive(clap::Args, Debug, Clone, Copy, Default)]
pub struct StretchArgs {
    /// Read the recording from this time on, s since its first sample (by its time stamps,
    /// else its rate): to leave out a stretch in motion, say. Output keeps the input's stamps.
    #[arg(long, value_name = "S")]
    pub start: Option<f64>,
    /// Read the recording up to this time, s since its first sample.
    #[arg(long, value_name = "S")]
    pub end: Option<f64>,
}

impl StretchArgs {
    /// Whether either is given.
    pub fn given(&self) -> bool {
        self.start.is_some() || self.end.is_some()
    }

    /// The samples of `rec` they pick ([`Recording::stretch`]), the error the input's.
    pub fn of(&self, rec: &Recording) -> Result<(usize, usize), Failure> {
        stretch(rec, self.start, self.end)
    }

    /// The times they keep, checked, for a recording read as it streams.
    pub fn window(&self) -> Result<gyroarray_io::Window, Failure> {
        gyroarray_io::Window::new(self.start, self.end).map_err(|e| Failure::input(anyhow!(e)))
    }
}

/// [`Recording::stretch`] (--start/--end), its error the input's.
pub(crate) fn stretch(rec: &Recording, start: Option<f64>, end: Option<f64>) -> Result<(usize, usize), Failure> {
    rec.stretch(start, end).map_err(|e| Failure::input(anyhow!(e)))
}

/// Reads a whole recording, of any format, in deg/s, its sample rate checked, its gaps left
/// as read.
pub fn read_recording(input: Source, csv: &CsvArgs, raw: &RawArgs) -> Result<Recording, Failure> {
    let mut o = read_options(csv, raw, false);
    o.gaps = None;
    read(vec![input], &o, raw, csv)
}

/// [`gyroarray_io::read`], the flags checked that the library's messages would not name.
fn read(sources: Vec<Source>, o: &ReadOptions, raw: &RawArgs, csv: &CsvArgs) -> Result<Recording, Failure> {
    if o.format.raw().is_some() {
        if let Some(s) = sources.first().filter(|_| raw.channels == 0) {
            return Err(Failure::input(anyhow!("{}:1:1: --channels must be >= 1", s.name.display())));
        }
        raw.rate(csv)?;
    }
    let rec = gyroarray_io::read(sources, o)?;
    for note in &rec.notes {
        crate::output::note(note);
    }
    Ok(rec)
}

/// Opens `path`, or stdin for `-`, with a progress bar of the bytes read (on a terminal),
/// decompressed when it is gzip or zstd (by its first bytes; the progress is then of the
/// compressed bytes, and the length is unknown).
pub fn open(path: &Path) -> Result<Source, Failure> {
    use crate::output::ProgressReader;
    Source::open_with(path, |r, size| Box::new(ProgressReader::new(r, size))).map_err(|e| match e {
        // Any failure to open an input is the input's fault here (exit 2).
        gyroarray_io::IoError::Io { .. } => Failure::input(anyhow!("{e}")),
        e => Failure::from(e),
    })
}

/// Reads one recording from `files` (see [`gyroarray_io::read`]: several are aligned by time
/// on the first), `--gaps` applied (the breaks it leaves in [`Recording::gaps`]).
pub fn read_inputs(files: &[PathBuf], csv: &CsvArgs, raw: &RawArgs, keep_time: bool) -> Result<Recording, Failure> {
    read_inputs_mapped(files, csv, raw, keep_time, None)
}

/// [`read_inputs`] that may read accelerometer columns too (`allan`: their Allan analysis);
/// the filtering subcommands fuse rates and refuse them.
pub fn read_inputs_with_accel(
    files: &[PathBuf],
    csv: &CsvArgs,
    raw: &RawArgs,
    keep_time: bool,
) -> Result<Recording, Failure> {
    read_files(files, csv, raw, keep_time, None)
}

/// [`read_inputs`] with the rotated sensors' map `map` in place of `--map`'s (Some: a model
/// file's).
pub fn read_inputs_mapped(
    files: &[PathBuf],
    csv: &CsvArgs,
    raw: &RawArgs,
    keep_time: bool,
    map: Option<&[gyroarray_io::AxisMap]>,
) -> Result<Recording, Failure> {
    let rec = read_files(files, csv, raw, keep_time, map)?;
    let kinds = rec.column_kinds();
    if let Some(i) = kinds.iter().position(|k| k.role == gyroarray_io::Role::Accelerometer) {
        return Err(Failure::input(anyhow!(
            "{}: column `{}` is an accelerometer: the filters fuse gyro rates (`allan` analyses accelerometers)",
            rec.source.display(),
            rec.names[i]
        )));
    }
    Ok(rec)
}

/// Opens `files` and reads them as one recording, the map `map` in place of `--map`'s when
/// given, whatever columns they pick.
fn read_files(
    files: &[PathBuf],
    csv: &CsvArgs,
    raw: &RawArgs,
    keep_time: bool,
    map: Option<&[gyroarray_io::AxisMap]>,
) -> Result<Recording, Failure> {
    let mut sources = Vec::with_capacity(files.len());
    for f in files {
        sources.push(open(f)?);
    }
    let mut o = read_options(csv, raw, keep_time);
    if let Some(m) = map {
        o.map = m.to_vec();
    }
    read(sources, &o, raw, csv)
}

/// The map to read a recording with when a model file is given: the model's when `--map` is
/// absent; `--map`'s when the model has none; an error naming both when they differ.
pub fn map_with_model(csv: &CsvArgs, model: Option<&Path>) -> Result<Vec<gyroarray_io::AxisMap>, Failure> {
    let given = csv.map();
    let Some(path) = model else { return Ok(given.to_vec()) };
    let from_model = gyroarray_io::model_map(path)?;
    let key = gyroarray_io::AxisMap::sorted_entries;
    match (given.is_empty(), from_model.is_empty()) {
        (true, _) => Ok(from_model),
        (false, true) => Ok(given.to_vec()),
        (false, false) if key(given) == key(&from_model) => Ok(given.to_vec()),
        _ => Err(Failure::input(anyhow!(
            "--map {} differs from the map {} was calibrated with ({}): give the model's map, or none to use it",
            key(given).join(","),
            path.display(),
            key(&from_model).join(",")
        ))),
    }
}

/// Refuses to fuse columns about different axes (`gx`, `gy`, `gz` of one IMU are three
/// rotations, not three gyros of one): exit 2, naming the axes and the flags that pick one
/// axis of every IMU. Columns without an axis in their names are taken as one axis.
pub fn one_axis(names: &[String], map: &[gyroarray_io::AxisMap], src: &str, what: &str) -> Result<(), Failure> {
    for n in names {
        let role = gyroarray_io::classify(n).role;
        if !role.may_be_rate() && !map.iter().any(|m| m.column == *n) {
            crate::output::warn(&format!(
                "{src}: `{n}` is named like a {role} column; read as a rate, as --columns asks"
            ));
        }
    }
    let Some(mixed) = gyroarray_io::mixed_axes_mapped(names, map) else { return Ok(()) };
    let others: Vec<String> = mixed.others().map(|a| format!("--axis {a}")).collect();
    Err(Failure::input(anyhow!(
        "{src}: {what} would fuse columns about different axes into one rate ({mixed}), and each axis is a different \
         rotation. Pick one axis of every IMU: --axis {} (the same as --columns {}), or {}; or analyse \
         each column on its own (gyroarray allan)",
        mixed.pick,
        mixed.pick_columns().join(","),
        others.join(" or ")
    )))
}
