//! Opening a recording of any format: [`open`] a path, or [`read`] opened [`Source`]s, with one
//! set of [`ReadOptions`] for every reader (CSV dialects, EuRoC, ROS 2 MCAP, ROS 1 bags, PX4
//! ULog, raw binary); the format detected from the extension or the first bytes; several files
//! aligned by time on the first; values checked against the plausible rate; gaps handled.
//!
//! ```
//! # let dir = tempfile::tempdir()?;
//! # let path = dir.path().join("log.csv");
//! # std::fs::write(&path, "time_s,imu1_gx,imu1_gz,imu2_gx,imu2_gz\n0,0.1,0.3,0.1,0.31\n0.01,0.1,0.3,0.1,0.29\n0.02,0.1,0.3,0.1,0.3\n")?;
//! let mut opts = gyroarray_io::ReadOptions::default();
//! opts.columns = gyroarray_io::Columns::Axis(gyroarray_io::Axis::Z);
//! let rec = gyroarray_io::open(&path, &opts)?;
//! assert_eq!(rec.names, ["imu1_gz", "imu2_gz"]);
//! assert_eq!(rec.rate_hz, 100.0);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use crate::{
    Columns, CsvOptions, Delimiter, GapMode, ImuOptions, IoError, Missing, PLAUSIBLE_RATE_DPS, RawFormat, Recording,
};
use std::io::Read;
use std::path::{Path, PathBuf};
use std::str::FromStr;

/// A file format: its name, how a file of it is recognised, how one is read. Every format is
/// one row of [`READERS`]; adding a reader is its module (implementing this trait) and that
/// row.
pub trait Reader: Sync {
    /// Its name (`--input-format`, the Python `input_format`).
    fn name(&self) -> &'static str;

    /// The lowercase file extensions that say a file is of this format.
    fn extensions(&self) -> &'static [&'static str] {
        &[]
    }

    /// The first bytes of every file of this format (None: not recognised by content).
    fn magic(&self) -> Option<&'static [u8]> {
        None
    }

    /// Reads the whole recording in `source`, in deg/s, as `opts` ask (its time stamps kept
    /// when `opts.keep_time`).
    fn read(&self, source: Source, opts: &ReadOptions) -> Result<Recording, IoError>;

    /// Whether the reader checks every value against `opts.max_rate_dps` itself (else
    /// [`read`] does, after it).
    fn checks_values(&self) -> bool {
        false
    }

    /// Where sample `k` of channel `c` is, for a message naming a bad value.
    fn locate(&self, rec: &Recording, c: usize, k: usize) -> String {
        format!("at sample {k} of {}", rec.names.get(c).map_or("?", String::as_str))
    }

    /// A message log (a stream per topic, assembled whole by time stamp), which no
    /// single-pass analysis can stream.
    fn is_message_log(&self) -> bool {
        false
    }

    /// The sample type of raw binary samples (None for every other format).
    fn raw(&self) -> Option<RawFormat> {
        None
    }

    /// Text whose header names the columns (their roles are read from their names).
    fn is_text(&self) -> bool {
        false
    }
}

/// Every reader. The first, CSV, also reads whatever no other recognises.
pub static READERS: &[&dyn Reader] = &[
    &crate::csv::CsvReader,
    #[cfg(feature = "mcap")]
    &crate::mcap_in::McapReader,
    #[cfg(feature = "rosbag")]
    &crate::bag_in::BagReader,
    #[cfg(feature = "ulog")]
    &crate::ulog_in::UlogReader,
    &crate::raw::RawReader(RawFormat::F64),
    &crate::raw::RawReader(RawFormat::F32),
    &crate::raw::RawReader(RawFormat::I16),
];

/// What a file holds: one of [`READERS`], or [`Format::AUTO`] (from the extension, else the
/// first bytes, else CSV; raw binary is never detected).
#[derive(Clone, Copy, Default)]
pub struct Format(Option<&'static dyn Reader>);

impl Format {
    /// Detected from the file.
    pub const AUTO: Format = Format(None);

    /// The reader (None for [`Format::AUTO`]).
    pub fn reader(self) -> Option<&'static dyn Reader> {
        self.0
    }

    /// Its name (`auto` for [`Format::AUTO`]).
    pub fn name(self) -> &'static str {
        self.0.map_or("auto", |r| r.name())
    }

    /// The sample type of raw binary samples.
    pub fn raw(self) -> Option<RawFormat> {
        self.0.and_then(|r| r.raw())
    }

    /// A message log (MCAP, bag, ULog): read whole.
    pub fn is_message_log(self) -> bool {
        self.0.is_some_and(|r| r.is_message_log())
    }

    /// Text with a header (CSV).
    pub fn is_text(self) -> bool {
        self.0.is_some_and(|r| r.is_text())
    }
}

/// Every format's name, `auto` first (what `--input-format` takes).
pub fn format_names() -> Vec<&'static str> {
    std::iter::once("auto").chain(READERS.iter().map(|r| r.name())).collect()
}

impl PartialEq for Format {
    fn eq(&self, other: &Self) -> bool {
        self.name() == other.name()
    }
}

impl Eq for Format {}

impl std::fmt::Debug for Format {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Format({})", self.name())
    }
}

impl FromStr for Format {
    type Err = String;

    /// `auto`, or a reader's name.
    fn from_str(s: &str) -> Result<Self, String> {
        if s == "auto" {
            return Ok(Format::AUTO);
        }
        READERS
            .iter()
            .find(|r| r.name() == s)
            .map(|r| Format(Some(*r)))
            .ok_or_else(|| format!("unknown input format `{s}`; one of {}", format_names().join(", ")))
    }
}

/// The units of the input rates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Units {
    /// deg/s, unless a column's header names rad/s (EuRoC's `w_RS_S_x [rad s^-1]`).
    #[default]
    Auto,
    /// deg/s.
    Dps,
    /// rad/s.
    Rads,
}

/// How to read a recording, for every format (a field a format has no use for is ignored).
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct ReadOptions {
    /// The format.
    pub format: Format,
    /// The rate columns (CSV headers; `TOPIC:x` channels of MCAP, bag and ULog).
    pub columns: Columns,
    /// The time column of a CSV; None with `rate_hz`: no time column.
    pub time_column: Option<String>,
    /// The sample rate, Hz, where the file has no time stamps (needed for raw files).
    pub rate_hz: Option<f64>,
    /// The units of the rates; results are in deg/s.
    pub units: Units,
    /// Multiply every rate by this after the units (raw LSB to deg/s: 1/131 for an MPU-6050
    /// at +-250 deg/s).
    pub scale: f64,
    /// A CSV's field separator; None: detected.
    pub delimiter: Option<Delimiter>,
    /// Seconds per unit of a CSV's time column; None: from its name, else seconds.
    pub time_unit_s: Option<f64>,
    /// What a missing value is.
    pub missing: Missing,
    /// Which row to keep where a CSV's time stamp repeats with other values.
    pub duplicates: crate::Duplicates,
    /// The largest plausible rate, deg/s: beyond it a value is a corrupt cell or sample.
    pub max_rate_dps: f64,
    /// Channels of a raw file.
    pub channels: usize,
    /// IMU topics of an MCAP, bag or ULog, in this order (empty: every IMU topic).
    pub topics: Vec<String>,
    /// Gaps in the time stamps: an error, stretches apart ([`Recording::gaps`]), or filled;
    /// None: left as read (in [`Recording::steps`]).
    pub gaps: Option<GapMode>,
    /// Keep the time stamps ([`Recording::times`]).
    pub keep_time: bool,
    /// Rotated sensors' columns and the board axes they read (CSV; see [`crate::AxisMap`]).
    pub map: Vec<crate::AxisMap>,
}

impl Default for ReadOptions {
    fn default() -> Self {
        Self {
            format: Format::AUTO,
            columns: Columns::All,
            time_column: Some("time_s".into()),
            rate_hz: None,
            units: Units::Auto,
            scale: 1.0,
            delimiter: None,
            time_unit_s: None,
            missing: Missing::Error,
            duplicates: crate::Duplicates::Error,
            max_rate_dps: PLAUSIBLE_RATE_DPS,
            channels: 1,
            topics: Vec::new(),
            gaps: Some(GapMode::Error),
            keep_time: false,
            map: Vec::new(),
        }
    }
}

impl ReadOptions {
    /// The same options picking `columns`.
    pub fn with_columns(mut self, columns: Columns) -> Self {
        self.columns = columns;
        self
    }

    /// The factor that takes input rates to deg/s (with [`Units::Auto`], the columns whose
    /// header names rad/s are converted besides).
    pub fn total_scale(&self) -> f64 {
        self.scale * if self.units == Units::Rads { gyroarray::units::DEG_PER_RAD } else { 1.0 }
    }

    /// The CSV reader's options.
    pub fn csv(&self) -> CsvOptions {
        CsvOptions {
            columns: self.columns.clone(),
            time_column: self.time_column.clone(),
            rate_hz: self.rate_hz,
            scale: self.total_scale(),
            auto_units: self.units == Units::Auto,
            delimiter: self.delimiter,
            time_unit_s: self.time_unit_s,
            missing: self.missing,
            duplicates: self.duplicates,
            keep_time: self.keep_time,
            max_abs: self.max_rate_dps,
            map: self.map.clone(),
        }
    }

    /// The IMU-log readers' options (their rates are rad/s: `scale` applies after deg/s).
    pub fn imu(&self) -> ImuOptions {
        ImuOptions {
            topics: self.topics.clone(),
            columns: self.columns.clone(),
            scale: self.scale,
            missing: self.missing,
        }
    }
}

/// An input opened for reading: its name for messages, a reader, its length in bytes when it
/// is a regular file read as it is (not decompressed).
pub struct Source {
    /// The name errors give.
    pub name: PathBuf,
    /// The bytes, decompressed.
    pub reader: Box<dyn Read>,
    /// The length of a regular, uncompressed file.
    pub size: Option<u64>,
}

impl Source {
    /// Opens `path` (`-`: stdin), decompressed when it is gzip or zstd (by its first bytes).
    pub fn open(path: &Path) -> Result<Self, IoError> {
        Self::open_with(path, |r, _| r)
    }

    /// [`Source::open`], the raw bytes passed through `wrap` (given the file's length when
    /// known) before decompression: a progress meter of the bytes read, say.
    pub fn open_with(
        path: &Path,
        wrap: impl FnOnce(Box<dyn Read>, Option<u64>) -> Box<dyn Read>,
    ) -> Result<Self, IoError> {
        let (name, reader, size): (PathBuf, Box<dyn Read>, Option<u64>) = if path == Path::new("-") {
            (PathBuf::from("<stdin>"), wrap(Box::new(std::io::stdin().lock()), None), None)
        } else {
            let f = std::fs::File::open(path).map_err(|e| IoError::io(path, e))?;
            let size = f.metadata().ok().filter(|m| m.is_file()).map(|m| m.len());
            (path.to_path_buf(), wrap(Box::new(f), size), size)
        };
        let (reader, kind) = crate::decompressed(reader).map_err(|e| IoError::io(&name, e))?;
        Ok(Self { name, reader, size: if kind.is_some() { None } else { size } })
    }

    /// A source of bytes already in hand (a pipe, memory), named `name`.
    pub fn from_reader(name: impl Into<PathBuf>, reader: Box<dyn Read>, size: Option<u64>) -> Self {
        Self { name: name.into(), reader, size }
    }

    /// What the source holds, by `format`, its extension or its first bytes (the source comes
    /// back whole: the bytes looked at are read again).
    pub fn detect(self, format: Format) -> Result<(Format, Source), IoError> {
        if format != Format::AUTO {
            return Ok((format, self));
        }
        let ext = self.name.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
        if let Some(r) = READERS.iter().find(|r| ext.as_deref().is_some_and(|e| r.extensions().contains(&e))) {
            return Ok((Format(Some(*r)), self));
        }
        let Source { name, mut reader, size } = self;
        let mut head = Vec::with_capacity(16);
        (&mut reader).take(16).read_to_end(&mut head).map_err(|e| IoError::io(&name, e))?;
        let found = READERS.iter().find(|r| r.magic().is_some_and(|m| head.starts_with(m))).unwrap_or(&READERS[0]);
        Ok((Format(Some(*found)), Source { name, reader: Box::new(std::io::Cursor::new(head).chain(reader)), size }))
    }
}

/// Reads the recording at `path` (`-`: stdin) with `opts`: see [`read`].
pub fn open(path: &Path, opts: &ReadOptions) -> Result<Recording, IoError> {
    read(vec![Source::open(path)?], opts)
}

/// Reads one recording from `sources`, in deg/s: one source as it is; several (one per IMU,
/// say), each read with its time stamps and aligned on the first's: every other source gives,
/// at each of its stamps, its sample nearest in time within half a sample period (else the
/// sample is missing: an error, or NaN with [`Missing::Skip`]); column names that repeat
/// across files are prefixed with the file's stem. Then `opts.gaps` applied: the breaks it
/// leaves are in [`Recording::gaps`].
pub fn read(sources: Vec<Source>, opts: &ReadOptions) -> Result<Recording, IoError> {
    let mut rec = match <[Source; 1]>::try_from(sources) {
        Ok([one]) => read_one(one, opts, opts.keep_time)?,
        Err(sources) if sources.is_empty() => return Err(IoError::data(Path::new("<none>"), "no input file")),
        Err(sources) => {
            let mut recs = Vec::with_capacity(sources.len());
            for s in sources {
                recs.push(read_one(s, opts, true)?);
            }
            let notes: Vec<String> = recs.iter().flat_map(|r| r.notes.iter().cloned()).collect();
            let mut out = crate::align(recs, opts.missing)?;
            out.notes = notes;
            if !opts.keep_time {
                out.times = None;
            }
            out
        }
    };
    if let Some(mode) = opts.gaps {
        rec.gaps = crate::apply_gaps(&mut rec, mode)?;
    }
    Ok(rec)
}

/// Reads one source, its stamps kept when `keep_time`; the rates checked against the
/// plausible limit and the sample rate checked usable.
fn read_one(source: Source, opts: &ReadOptions, keep_time: bool) -> Result<Recording, IoError> {
    let (format, source) = source.detect(opts.format)?;
    let reader = format.reader().unwrap_or(READERS[0]);
    let name = source.name.clone();
    if !opts.map.is_empty() && reader.name() != "csv" {
        return Err(IoError::data(
            &name,
            format!(
                "--map applies to CSV columns; this is a {} file (its channels are about the axes the log \
                 names)",
                reader.name()
            ),
        ));
    }
    let mut o = opts.clone();
    o.keep_time = keep_time;
    let mut rec = reader.read(source, &o)?;
    for note in &mut rec.notes {
        *note = format!("{}: {note}", name.display());
    }
    // A value beyond the plausible rate, named where the user can find it: by byte offset in
    // a raw file, by sample and column in a log.
    if !reader.checks_values()
        && let Some((c, k, v)) = rec.first_beyond(opts.max_rate_dps)
    {
        return Err(IoError::implausible(&name, v, &reader.locate(&rec, c, k), opts.max_rate_dps));
    }
    usable(rec, name)
}

/// `rec` named `name`, if its sample rate is usable.
pub fn usable(mut rec: Recording, name: PathBuf) -> Result<Recording, IoError> {
    if !(rec.rate_hz.is_finite() && rec.rate_hz > 0.0) {
        return Err(IoError::data(&name, format!("the sample rate {} Hz is not usable", rec.rate_hz)));
    }
    rec.source = name;
    Ok(rec)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The first implausible value, searched in blocks on every core, is the one a plain scan
    /// finds: the first channel that has one, its first sample.
    #[test]
    fn the_first_implausible_value_is_the_first() {
        let mut rng = gyroarray::rng::Stream::new(5, 0, 0);
        for _ in 0..20 {
            let n = 1 + (rng.next_u64() % 300_000) as usize;
            let mut channels: Vec<Vec<f64>> = vec![vec![0.5; n], vec![-0.5; n]];
            for _ in 0..(rng.next_u64() % 4) {
                let (c, k) = ((rng.next_u64() % 2) as usize, (rng.next_u64() % n as u64) as usize);
                channels[c][k] = if k % 2 == 0 { 5e3 } else { -7e3 };
            }
            let plain = channels
                .iter()
                .enumerate()
                .find_map(|(c, ch)| ch.iter().position(|v| v.abs() > 2e3).map(|k| (c, k, ch[k])));
            let rec = Recording::new("r.bin".into(), vec!["a".into(), "b".into()], channels, 100.0);
            assert_eq!(rec.first_beyond(2e3), plain);
        }
    }

    #[test]
    fn every_format_name_reads() {
        for n in format_names() {
            assert_eq!(n.parse::<Format>().map(Format::name), Ok(n));
        }
        assert!("hdf5".parse::<Format>().unwrap_err().contains("one of auto, csv"));
        assert_eq!(format_names()[..2], ["auto", "csv"]);
    }
}
