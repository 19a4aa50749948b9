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
    /// The first time stamp, s, when there are stamps (`times` and the steps are relative to it).
    pub origin_s: Option<f64>,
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
            origin_s: None,
            steps: None,
            gaps: Vec::new(),
            notes: Vec::new(),
        }
    }

    /// The channels as slices, one per channel: the layout every batch filter and analysis
    /// of the engine takes.
    pub fn columns(&self) -> Vec<&[f64]> {
        self.channels.iter().map(Vec::as_slice).collect()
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
        for (name, v) in [("start", start), ("end", end)] {
            if let Some(v) = v
                && !(v.is_finite() && v >= 0.0)
            {
                return Err(format!("--{name}: a time >= 0 s expected, got {v}"));
            }
        }
        let len = self.len();
        let at = |t: f64| match &self.times {
            Some(ts) => ts.partition_point(|&x| x < t),
            None => ((t * self.rate_hz).ceil().max(0.0) as usize).min(len),
        };
        let (from, to) = (start.map_or(0, at), end.map_or(len, at));
        if to <= from {
            return Err(format!(
                "--start/--end: no samples between {} s and {} of {} ({len} samples, {:.3} s)",
                start.unwrap_or(0.0),
                end.map_or("the end".to_string(), |e| format!("{e} s")),
                self.source.display(),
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
