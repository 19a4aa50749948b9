//! Rate recordings: the channels a reader produced, and the vectors that hold long ones.

use std::path::PathBuf;

/// Channels of rate data sampled together.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Recording {
    /// Where it came from (for messages).
    pub source: PathBuf,
    /// Channel names.
    pub names: Vec<String>,
    /// One vector of samples per channel.
    pub channels: Vec<Vec<f64>>,
    /// Sample rate, Hz.
    pub rate_hz: f64,
    /// The time stamps, s since the first, when the reader was asked to keep them.
    pub times: Option<Vec<f64>>,
    /// The first time stamp as the input wrote it (integer ticks kept whole), when there are
    /// stamps: `times` and the steps are relative to it, and output written at them keeps the
    /// input's digits ([`TimeOrigin::write`]).
    pub origin: Option<TimeOrigin>,
    /// The time stamps' steps and gaps, when the recording has time stamps.
    pub steps: Option<crate::TimeSteps>,
    /// Where the recording splits at gaps in its time stamps (read with
    /// [`crate::GapMode::Split`]): the stretches between them are analysed apart.
    pub gaps: Vec<crate::Break>,
    /// What the reader assumed about the file's shape (a trailing separator, rows short of
    /// the header's columns, rows written twice and dropped), a sentence each: front ends show
    /// them as diagnostics.
    pub notes: Vec<String>,
}

impl Recording {
    /// Channels `channels` named `names`, sampled at `rate_hz`, from `source`; no time stamps.
    pub fn new(source: PathBuf, names: Vec<String>, channels: Vec<Vec<f64>>, rate_hz: f64) -> Self {
        Self {
            source,
            names,
            channels,
            rate_hz,
            times: None,
            origin: None,
            steps: None,
            gaps: Vec::new(),
            notes: Vec::new(),
        }
    }

    /// The first time stamp, s, when there are stamps.
    pub fn origin_s(&self) -> Option<f64> {
        self.origin.map(TimeOrigin::seconds)
    }

    /// The channels as slices, one per channel: the layout every batch filter and analysis
    /// of the engine takes.
    pub fn columns(&self) -> Vec<&[f64]> {
        self.channels.iter().map(Vec::as_slice).collect()
    }

    /// The first value beyond `max` in magnitude, channel by channel: (channel, sample,
    /// value). Searched on every core, in blocks; the first in order wins.
    pub(crate) fn first_beyond(&self, max: f64) -> Option<(usize, usize, f64)> {
        use rayon::prelude::*;
        let first = |ch: &[f64]| ch.par_chunks(1 << 16).position_first(|b| b.iter().any(|v| v.abs() > max));
        self.channels.iter().enumerate().find_map(|(c, ch)| {
            let b = first(ch)? << 16;
            let k = b + ch[b..].iter().position(|v| v.abs() > max)?;
            Some((c, k, ch[k]))
        })
    }

    /// Samples per channel.
    pub fn len(&self) -> usize {
        self.channels.first().map_or(0, Vec::len)
    }

    /// The samples after each gap ([`Recording::gaps`]), where the filters start again.
    pub fn breaks(&self) -> Vec<usize> {
        self.gaps.iter().map(|g| g.sample).collect()
    }

    /// The samples between `start` and `end` seconds since the first sample (either open):
    /// by the time stamps when the recording has them, else by its rate. The range of
    /// samples, or an error naming the flags (`--start`, `--end`) and what the recording has.
    pub fn stretch(&self, start: Option<f64>, end: Option<f64>) -> Result<(usize, usize), String> {
        let window = Window::new(start, end)?;
        let len = self.len();
        let at = |t: f64| match &self.times {
            Some(ts) => ts.partition_point(|&x| x < t),
            None => ((t * self.rate_hz).ceil().max(0.0) as usize).min(len),
        };
        let (from, to) = (start.map_or(0, at), end.map_or(len, at));
        if to <= from {
            return Err(format!(
                "{} ({len} samples, {:.3} s)",
                window.empty(&self.source.display().to_string()),
                len as f64 / self.rate_hz
            ));
        }
        Ok((from, to))
    }

    /// Keeps the samples `from..to` (a [`Self::stretch`]): the channels, the time stamps
    /// (still relative to the same first stamp, so output written at them keeps the input's
    /// times) and the gaps inside the stretch.
    pub fn crop(&mut self, from: usize, to: usize) {
        for c in &mut self.channels {
            c.truncate(to);
            c.drain(..from.min(c.len()));
        }
        if let Some(t) = &mut self.times {
            t.truncate(to);
            t.drain(..from.min(t.len()));
        }
        self.gaps.retain(|g| g.sample > from && g.sample < to);
        for g in &mut self.gaps {
            g.sample -= from;
        }
    }

    /// What each column holds, by its name ([`crate::classify`]); a channel `TOPIC:x` of an
    /// IMU log is a gyro about that axis.
    pub fn column_kinds(&self) -> Vec<crate::ColumnKind> {
        column_kinds(&self.names)
    }

    /// The columns `columns` picks (by name or 1-based index, by axis, or all), as a new
    /// recording with the same stamps and gaps.
    pub fn select(&self, columns: &crate::Columns) -> Result<Recording, crate::IoError> {
        self.select_mapped(columns, &[])
    }

    /// Each column's role and axis, the mapped columns gyros about their mapped axes (entries
    /// for columns it does not hold are left out).
    pub fn column_kinds_mapped(&self, map: &[crate::AxisMap]) -> Vec<crate::ColumnKind> {
        let mut kinds = self.column_kinds();
        crate::map_kinds(&self.names, &mut kinds, map);
        kinds
    }

    /// [`Recording::select`] with the mapped columns about their mapped axes (an axis picks
    /// the columns mapped to it).
    pub fn select_mapped(&self, columns: &crate::Columns, map: &[crate::AxisMap]) -> Result<Recording, crate::IoError> {
        let kinds = self.column_kinds_mapped(map);
        let picked = crate::csv::pick_columns(&self.names, &kinds, columns, |_| true)
            .map_err(|why| crate::IoError::data(&self.source, why))?;
        let mut out = self.clone();
        out.names = picked.iter().map(|&i| self.names[i].clone()).collect();
        out.channels = picked.iter().map(|&i| self.channels[i].clone()).collect();
        Ok(out)
    }

    /// See [`mixed_axes`].
    pub fn mixed_axes(&self) -> Option<MixedAxes> {
        mixed_axes(&self.names)
    }

    /// True when there are no samples.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// The first time stamp of a recording, as its file has it: a number of seconds, or a whole
/// number of ticks of a time column in ns, us, ms or s (EuRoC's and ROS's `[ns]` stamps, whose
/// 19 digits no f64 holds: 1403636579758555392 ns is 1403636579.7585554 s in the nearest f64).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TimeOrigin {
    /// Seconds (a stamp with a fraction, or in another unit).
    Seconds(f64),
    /// `ticks` of `unit_s` seconds each.
    Ticks {
        /// The first stamp, in ticks.
        ticks: i64,
        /// Seconds per tick.
        unit_s: f64,
    },
}

impl TimeOrigin {
    /// The first stamp, s.
    pub fn seconds(self) -> f64 {
        match self {
            TimeOrigin::Seconds(s) => s,
            TimeOrigin::Ticks { ticks, unit_s } => ticks as f64 * unit_s,
        }
    }

    /// Writes, in seconds, the stamp `t_s` seconds after this one: for ticks of ms, us or ns
    /// and a whole number of them, the tick count the input wrote, as an exact decimal
    /// (`1403636579.758555392`); else the shortest f64 that reads back to
    /// `origin + t_s` (a stamp the input wrote in seconds comes back as it was: the difference
    /// of two close floats is exact).
    pub fn write(self, t_s: f64, buf: &mut Vec<u8>) {
        if let TimeOrigin::Ticks { ticks, unit_s } = self
            && let Some(digits) = [1e-3, 1e-6, 1e-9].iter().position(|&u| u == unit_s).map(|k| 3 * (k + 1))
            && let x = t_s / unit_s
            // A whole number of ticks (to the rounding of t_s), as integer stamps are; a row
            // that wrote a fraction of a tick is written as the f64 it was read as.
            && (x - x.round()).abs() <= (4.0 * f64::EPSILON * x.abs()).max(1e-6)
            && let Some(total) = ticks.checked_add(x.round() as i64)
        {
            // From the magnitude, so that -1.5 s is written `-1.500`, not whole -2 and 0.5.
            let (m, scale) = (total.unsigned_abs(), 10u64.pow(digits as u32));
            let sign = if total < 0 { "-" } else { "" };
            buf.extend_from_slice(format!("{sign}{}.{:0w$}", m / scale, m % scale, w = digits).as_bytes());
            return;
        }
        crate::csv_out::write_f64(buf, self.seconds() + t_s);
    }
}

/// The times `--start`/`--end` keep, s since a recording's first sample, either open:
/// `start <= t < end`, as [`Recording::stretch`] picks them (for a recording read as it
/// streams).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Window {
    start: Option<f64>,
    end: Option<f64>,
}

impl Window {
    /// The window, when both are times >= 0; the error names the flag.
    pub fn new(start: Option<f64>, end: Option<f64>) -> Result<Self, String> {
        for (name, v) in [("start", start), ("end", end)] {
            if let Some(v) = v
                && !(v.is_finite() && v >= 0.0)
            {
                return Err(format!("--{name}: a time >= 0 s expected, got {v}"));
            }
        }
        Ok(Self { start, end })
    }

    /// Whether the sample at `t` s since the first is kept (one of unknown time, NaN, only
    /// when the window is the whole recording).
    pub fn keeps(&self, t: f64) -> bool {
        if t.is_nan() {
            return self.start.is_none_or(|s| s == 0.0) && self.end.is_none();
        }
        t >= self.start.unwrap_or(0.0) && self.end.is_none_or(|e| t < e)
    }

    /// The error of a window with no sample of `source` in it.
    pub fn empty(&self, source: &str) -> String {
        format!(
            "--start/--end: no samples between {} s and {} of {source}",
            self.start.unwrap_or(0.0),
            self.end.map_or("the end".to_string(), |e| format!("{e} s"))
        )
    }
}

pub use gyroarray::memory::long_vec;

/// Columns about different axes where one rate was asked for (see [`Recording::mixed_axes`]).
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub struct MixedAxes {
    /// The columns about each axis, by axis.
    pub by_axis: Vec<(crate::Axis, Vec<String>)>,
    /// The axis most columns are about (the last of a tie): the one to pick.
    pub pick: crate::Axis,
}

impl MixedAxes {
    /// The columns about the axis to pick.
    pub fn pick_columns(&self) -> &[String] {
        self.by_axis.iter().find(|(a, _)| *a == self.pick).map_or(&[], |(_, c)| c.as_slice())
    }

    /// The other axes.
    pub fn others(&self) -> impl Iterator<Item = crate::Axis> + '_ {
        self.by_axis.iter().map(|(a, _)| *a).filter(|a| *a != self.pick)
    }
}

impl std::fmt::Display for MixedAxes {
    /// `x: gx; y: gy; z: gz`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let listing: Vec<String> = self.by_axis.iter().map(|(a, ns)| format!("{a}: {}", ns.join(", "))).collect();
        f.write_str(&listing.join("; "))
    }
}

/// What each column holds, by its name ([`crate::classify`]); a channel `TOPIC:x` of an IMU
/// log is a gyro about that axis.
pub fn column_kinds(names: &[String]) -> Vec<crate::ColumnKind> {
    names
        .iter()
        .map(|n| match n.rsplit_once(':').map(|(_, a)| a.parse::<crate::Axis>()) {
            Some(Ok(a)) => crate::ColumnKind::new(crate::Role::Gyro, Some(a)),
            _ => crate::classify(n),
        })
        .collect()
}

/// The columns `names` would be fused into one rate though they are about different axes
/// (`gx`, `gy`, `gz` of one IMU are three rotations, not three gyros of one): what there is,
/// and the axis to pick. Columns whose names give no axis are taken as one axis.
pub fn mixed_axes(names: &[String]) -> Option<MixedAxes> {
    mixed_axes_mapped(names, &[])
}

/// [`mixed_axes`] with the mapped columns about their mapped axes.
pub fn mixed_axes_mapped(names: &[String], map: &[crate::AxisMap]) -> Option<MixedAxes> {
    use std::collections::BTreeMap;
    let mut kinds = column_kinds(names);
    // (A mapped column the file does not hold was refused when it was read; one not picked
    // is not here.)
    crate::map_kinds(names, &mut kinds, map);
    let mut by_axis: BTreeMap<crate::Axis, Vec<String>> = BTreeMap::new();
    for (n, k) in names.iter().zip(kinds) {
        if let Some(a) = k.axis {
            by_axis.entry(a).or_default().push(n.clone());
        }
    }
    if by_axis.len() < 2 {
        return None;
    }
    let (axis, _) = by_axis.iter().max_by_key(|(a, ns)| (ns.len(), **a))?;
    Some(MixedAxes { pick: *axis, by_axis: by_axis.into_iter().collect() })
}

#[cfg(test)]
mod tests {
    use super::TimeOrigin;

    fn text(o: TimeOrigin, t: f64) -> String {
        let mut b = Vec::new();
        o.write(t, &mut b);
        String::from_utf8(b).unwrap()
    }

    #[test]
    fn stamps_are_written_with_the_inputs_digits() {
        let ns = TimeOrigin::Ticks { ticks: 1_403_636_579_758_555_392, unit_s: 1e-9 };
        assert_eq!(text(ns, 0.0), "1403636579.758555392");
        assert_eq!(text(ns, 0.005), "1403636579.763555392");
        assert_eq!(text(ns, 3600.0), "1403640179.758555392");
        assert_eq!(text(TimeOrigin::Ticks { ticks: 1_700_000_000_123_456, unit_s: 1e-6 }, 0.0), "1700000000.123456");
        assert_eq!(text(TimeOrigin::Ticks { ticks: 1500, unit_s: 1e-3 }, 0.25), "1.750");
        assert_eq!(text(TimeOrigin::Ticks { ticks: -1500, unit_s: 1e-3 }, 0.0), "-1.500");
        assert_eq!(text(TimeOrigin::Ticks { ticks: -500, unit_s: 1e-3 }, 0.0), "-0.500");
        assert_eq!(text(TimeOrigin::Ticks { ticks: 12, unit_s: 1.0 }, 3.0), "15.0");
        // A fraction of a tick (a row that wrote one after integer stamps): the f64.
        assert_eq!(text(TimeOrigin::Ticks { ticks: 1000, unit_s: 1e-3 }, 0.0005), "1.0005");
        // A unit that is not a power of ten, and seconds: the f64.
        assert_eq!(text(TimeOrigin::Ticks { ticks: 10, unit_s: 0.5 }, 1.0), "6.0");
        assert_eq!(text(TimeOrigin::Seconds(1_734_567_890.0), 0.0), "1734567890.0");
        assert_eq!(ns.seconds(), 1_403_636_579.758_555_4);
    }
}
