//! Time stamps: the statistics of their steps, the gaps where samples are missing and what
//! to do about them (an error, stretches analysed apart, or the samples filled in), the
//! stretches of a record, and several recordings aligned on one's stamps.

use crate::{Hint, IoError, Missing, Recording};

/// Statistics of the steps between time stamps, s.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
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
    /// Steps counted (samples less one).
    pub count: u64,
}

impl TimeSteps {
    /// The sample period, s: the mean of the steps that are not gaps (the mean step when
    /// there are none). Its inverse is a recording's sample rate, in every reader and
    /// command (a gap lowers the span's rate, not the sensor's).
    pub fn sample_period_s(&self) -> f64 {
        let n = self.count as usize;
        if self.gaps == 0 || n <= self.gaps {
            return self.mean_s;
        }
        let gap_sum: f64 = self.gap_list.iter().map(|g| g.step_s).sum();
        (self.mean_s * n as f64 - gap_sum) / (n - self.gaps) as f64
    }

    /// The time the stamps span, s.
    pub fn span_s(&self) -> f64 {
        self.mean_s * self.count as f64
    }
}

/// A step between time stamps over 1.5 times the mean step: samples are missing.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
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

/// The most gaps kept in [`TimeSteps::gap_list`].
pub const MAX_GAPS: usize = 100_000;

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
            count: self.n,
        })
    }
}

/// What to do with gaps in the time stamps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum GapMode {
    /// A gap is an error naming where it is.
    #[default]
    Error,
    /// The stretches between gaps are analysed apart.
    Split,
    /// The missing samples are filled in linearly between their neighbours.
    Interpolate,
}

/// Where a record splits at a gap: the first sample after it, and how many are missing in it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub struct Break {
    /// Index of the first sample after the gap.
    pub sample: usize,
    /// Samples missing in the gap (at the sample period of the steps that are not gaps).
    pub missing: usize,
}

/// Applies `mode` to the gaps of `rec`'s time stamps: an error at the first gap; for
/// [`GapMode::Split`] the breaks after the gaps; for [`GapMode::Interpolate`] the missing
/// samples filled in by linear interpolation between their neighbours (no breaks then), each
/// at its own time, evenly between the two stamps around the gap: every stamp read stays as
/// it was, none is moved to a grid. Either way the rate becomes that of the steps that are
/// not gaps.
pub fn apply_gaps(rec: &mut Recording, mode: GapMode) -> Result<Vec<Break>, IoError> {
    let Some(steps) = rec.steps.as_ref().filter(|s| s.gaps > 0) else { return Ok(Vec::new()) };
    let first = steps.gap_list[0];
    let period = steps.sample_period_s();
    if mode == GapMode::Error {
        return Err(IoError::data(
            &rec.source,
            format!(
                "{} gap(s) in the time stamps, the first of {:.6} s (about {} samples missing at the {:.6} s sample period) before {} {}",
                steps.gaps,
                first.step_s,
                first.missing(period),
                period,
                steps.position,
                first.line
            ),
        )
        .with_hint(Some(Hint::Gaps)));
    }
    if steps.gaps > steps.gap_list.len() {
        return Err(IoError::data(
            &rec.source,
            format!("{} gaps, more than the {} this handles", steps.gaps, steps.gap_list.len()),
        ));
    }
    let breaks: Vec<Break> =
        steps.gap_list.iter().map(|g| Break { sample: g.sample, missing: g.missing(period) }).collect();
    if mode == GapMode::Split {
        return Ok(breaks);
    }
    let filled: usize = breaks.iter().map(|b| b.missing).sum();
    if let Some(t) = rec.times.as_mut() {
        *t = fill(t, &breaks, filled);
    }
    for c in &mut rec.channels {
        *c = fill(c, &breaks, filled);
    }
    Ok(Vec::new())
}

/// `c` with `missing` values put before each break's sample, linearly between its neighbours.
fn fill(c: &[f64], breaks: &[Break], filled: usize) -> Vec<f64> {
    let mut out = crate::long_vec(c.len() + filled + 1);
    let mut from = 0;
    for b in breaks {
        let (s, q) = (b.sample, b.missing);
        out.extend_from_slice(&c[from..s]);
        let (a, b) = (c[s - 1], c[s]);
        out.extend((1..=q).map(|j| a + (b - a) * j as f64 / (q + 1) as f64));
        from = s;
    }
    out.extend_from_slice(&c[from..]);
    out
}

/// The sample ranges of a record of `len` samples between `breaks` (indices where stretches
/// start).
pub fn spans(len: usize, breaks: &[usize]) -> Vec<(usize, usize)> {
    let mut cuts: Vec<usize> = breaks.iter().copied().filter(|&b| b > 0 && b < len).collect();
    cuts.push(len);
    let mut from = 0;
    cuts.into_iter().map(|to| (std::mem::replace(&mut from, to), to)).collect()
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

/// The longest sample range with no break and no missing value in any channel.
pub fn longest_complete<C: AsRef<[f64]>>(channels: &[C], breaks: &[usize]) -> (usize, usize) {
    let channels: Vec<&[f64]> = channels.iter().map(AsRef::as_ref).collect();
    let len = channels.first().map_or(0, |c| c.len());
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

/// Moves `j` (a cursor into `len` time-ordered samples, kept across calls for times that
/// increase) to the sample nearest in time: forward while the next one is at least as near,
/// `distance(i)` being sample i's distance from the time sought.
pub fn step_to_nearest<D: PartialOrd>(j: &mut usize, len: usize, distance: impl Fn(usize) -> D) {
    while *j + 1 < len && distance(*j + 1) <= distance(*j) {
        *j += 1;
    }
}

/// Several recordings (one logger per IMU, say), each with its time stamps, as one, aligned
/// on the first one's stamps: every other recording gives, at each of those stamps, its sample
/// nearest in time within half a sample period (else the sample is missing: an error, or NaN
/// with [`Missing::Skip`]). Column names that repeat across recordings are prefixed with the
/// file's stem. The result keeps the first one's stamps.
pub fn align(mut recs: Vec<Recording>, missing: Missing) -> Result<Recording, IoError> {
    if let Some(r) = recs.iter().find(|r| r.times.is_none() || r.origin.is_none()) {
        return Err(IoError::data(&r.source, "aligning several files needs time stamps, and this one has none"));
    }
    if recs.is_empty() {
        return Err(IoError::data(std::path::Path::new(""), "no recording to align"));
    }
    let mut seen = std::collections::HashMap::<String, usize>::new();
    for r in &recs {
        for n in &r.names {
            *seen.entry(n.clone()).or_default() += 1;
        }
    }
    let mut out = recs.remove(0);
    let origin = out.origin_s().unwrap_or(0.0);
    let times: Vec<f64> = out.times.clone().unwrap_or_default();
    let half = 0.5 / out.rate_hz;
    let stem = |r: &Recording| r.source.file_stem().map_or(String::new(), |s| s.to_string_lossy().into_owned());
    let prefix = |r: &Recording, n: &str| if seen[n] > 1 { format!("{}:{n}", stem(r)) } else { n.to_string() };
    out.names = out.names.iter().map(|n| prefix(&out, n)).collect();
    for r in recs {
        let their: Vec<f64> =
            r.times.as_deref().unwrap_or_default().iter().map(|t| t + r.origin_s().unwrap_or(0.0)).collect();
        let mut j = 0usize;
        let mut picks: Vec<Option<usize>> = Vec::with_capacity(times.len());
        for (k, t) in times.iter().enumerate() {
            let at = origin + t;
            step_to_nearest(&mut j, their.len(), |i| (their[i] - at).abs());
            if (their[j] - at).abs() <= half {
                picks.push(Some(j));
            } else if missing == Missing::Skip {
                picks.push(None);
            } else {
                return Err(IoError::data(
                    &r.source,
                    format!(
                        "no sample within half a period ({:.6} s) of {}'s sample {} at {:.6} s",
                        half,
                        out.source.display(),
                        k + 1,
                        at
                    ),
                )
                .with_hint(Some(Hint::MissingSample)));
            }
        }
        for (n, c) in r.names.iter().zip(&r.channels) {
            out.names.push(prefix(&r, n));
            out.channels.push(picks.iter().map(|p| p.map_or(f64::NAN, |i| c[i])).collect());
        }
    }
    Ok(out)
}
