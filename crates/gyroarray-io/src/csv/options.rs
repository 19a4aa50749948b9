//! How to read a CSV recording: which columns, which delimiter, what a missing value is.

use crate::{ColumnKind, rate_columns};

/// Which columns of a CSV to read.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum Columns {
    /// Every gyro column (by name or unit: `gx`, `Gyroscope X (deg/s)`, `imu3_gz_dps`; see
    /// [`crate::classify`]); when no column says gyro, every column whose name says nothing
    /// (`a`, `ch1`). Never the time, a `truth`, an accelerometer, magnetometer, temperature or
    /// other column.
    All,
    /// The columns of [`Columns::All`] about one axis (`gz`, `imu2_gz_dps`, `TOPIC:z`).
    Axis(crate::Axis),
    /// Every column but the time column, whatever it holds (`gyroarray info`); only the
    /// columns that may be rates are scaled and checked against the plausible rate.
    Every,
    /// Columns by header name or 1-based index.
    Named(Vec<String>),
    /// Every accelerometer column (`ax`, `Accelerometer X (g)`, `a_RS_S_x [m s^-2]`), read
    /// in m/s^2 (a column in g or mg converted).
    Accel,
    /// The columns of [`Columns::All`], then those of [`Columns::Accel`]: one IMU's gyros and
    /// accelerometers.
    Imu,
}

impl Columns {
    /// The columns a front end's spec names: `all` ([`Columns::All`]), `accel`
    /// ([`Columns::Accel`]), `imu` ([`Columns::Imu`]), else names or 1-based indices,
    /// comma-separated.
    pub fn from_spec(spec: &str) -> Self {
        match spec.trim() {
            "all" => Columns::All,
            "accel" => Columns::Accel,
            "imu" => Columns::Imu,
            s => Columns::Named(s.split(',').map(|c| c.trim().to_string()).collect()),
        }
    }
}

/// How to read a CSV recording.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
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
    /// Which row to keep where a time stamp repeats with other values (a row written twice,
    /// stamp and values equal, is always dropped).
    pub duplicates: Duplicates,
    /// Keep the time stamps ([`crate::Recording::times`]).
    pub keep_time: bool,
    /// The largest magnitude a value may have after `scale`, deg/s: beyond it a value is bad
    /// input (a corrupt cell), not a rate ([`PLAUSIBLE_RATE_DPS`] by default).
    pub max_abs: f64,
    /// Rotated sensors: each mapped column read as a gyro about its board axis, its sign
    /// applied (see [`crate::AxisMap`]).
    pub map: Vec<crate::AxisMap>,
}

/// The default limit of a plausible rate, deg/s: fifty times the widest MEMS gyro range
/// (+-2000 deg/s) and far below what would overflow the Allan sums.
pub const PLAUSIBLE_RATE_DPS: f64 = 1e5;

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
            duplicates: Duplicates::Error,
            keep_time: false,
            max_abs: PLAUSIBLE_RATE_DPS,
            map: Vec::new(),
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

/// The columns `columns` picks from `names` (of `kinds`; `keep` says which may be read at
/// all: not the time column): names or 1-based indices, or by role and axis. The error says
/// what is there.
pub(crate) fn pick_columns(
    names: &[String],
    kinds: &[ColumnKind],
    columns: &Columns,
    keep: impl Fn(usize) -> bool,
) -> Result<Vec<usize>, String> {
    match columns {
        Columns::All => Ok(rate_columns(kinds, keep)),
        Columns::Accel | Columns::Imu => {
            let acc = crate::roles::accel_columns(kinds, &keep);
            if acc.is_empty() && *columns == Columns::Accel {
                let have: Vec<String> = names.iter().zip(kinds).map(|(n, k)| format!("`{n}`: {}", k.role)).collect();
                return Err(format!("no accelerometer columns: the columns were read as {}", have.join(", ")));
            }
            let mut picked = if *columns == Columns::Imu { rate_columns(kinds, &keep) } else { Vec::new() };
            picked.extend(acc);
            Ok(picked)
        }
        Columns::Every => Ok((0..names.len()).filter(|&i| keep(i)).collect()),
        Columns::Axis(axis) => {
            let all = rate_columns(kinds, keep);
            let picked: Vec<usize> = all.iter().copied().filter(|&i| kinds[i].axis == Some(*axis)).collect();
            if picked.is_empty() {
                let have: Vec<String> = all
                    .iter()
                    .map(|&i| format!("{} ({})", names[i], kinds[i].axis.map_or("no axis", |a| a.as_str())))
                    .collect();
                return Err(format!("no gyro column about axis {axis}: the rate columns are {}", have.join(", ")));
            }
            Ok(picked)
        }
        Columns::Named(list) => list
            .iter()
            .map(|c| match names.iter().position(|n| n == c) {
                Some(i) => Ok(i),
                None => match c.parse::<usize>() {
                    Ok(k) if k >= 1 && k <= names.len() => Ok(k - 1),
                    Ok(k) => Err(format!(
                        "no column {k}: the header has {} columns {names:?} (1-based indices 1..={})",
                        names.len(),
                        names.len()
                    )),
                    _ => Err(format!("no column `{c}`: the header has {names:?} (or give a 1-based index)")),
                },
            })
            .collect(),
    }
}

/// Which row to keep where a time stamp repeats with other values.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Duplicates {
    /// An error naming the line: the file does not say which row is right.
    #[default]
    Error,
    /// The first row with the stamp.
    First,
    /// The last row with the stamp.
    Last,
}

/// What to do with a missing value (an empty cell, `NaN`, `NA`, `null`, an infinity).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Missing {
    /// An error naming the line and column.
    #[default]
    Error,
    /// A missing sample: the value is NaN (filters skip their update for it, Allan analysis
    /// treats it as a gap).
    Skip,
}
