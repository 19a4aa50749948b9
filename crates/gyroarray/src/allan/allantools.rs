//! allantools 2024.6's deviations to the letter, on the engine's kernels: `oadev`, `adev`,
//! `mdev` and `ohdev` of phase or frequency data with allantools' conventions (frequency
//! data trimmed of leading and trailing NaNs, less its mean, integrated to phase after a
//! zero), its tau generator (`octave`, `decade`, `all`, `log10` or seconds, rounded to whole
//! samples, deduplicated, below the data length), its estimators and their `n`, and its
//! removal of points with n <= 1; errs = dev / sqrt(n). What the Python package's
//! `gyroarray.oadev` and its siblings return, for users of allantools.
//!
//! ```
//! use gyroarray::allan::Deviation;
//! use gyroarray::allan::allantools::{DataType, TauSpec, deviation};
//! let y: Vec<f64> = (0..10_000).map(|k| ((k * 7919) % 1000) as f64 / 1000.0 - 0.5).collect();
//! let p = deviation(Deviation::Oadev, &y, 100.0, DataType::Freq, &TauSpec::Named("octave".into()))?;
//! assert_eq!(p.taus[..3], [0.01, 0.02, 0.04]);
//! assert_eq!(p.ns[0], 9999.0);
//! # Ok::<(), gyroarray::allan::allantools::AllantoolsError>(())
//! ```

use super::{Deviation, kernel};
use rayon::prelude::*;
use std::borrow::Cow;

/// What the data are.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DataType {
    /// Phase (time error), s.
    Phase,
    /// Frequency (here: rate) samples.
    Freq,
}

impl std::str::FromStr for DataType {
    type Err = AllantoolsError;
    fn from_str(s: &str) -> Result<Self, AllantoolsError> {
        match s {
            "phase" => Ok(DataType::Phase),
            "freq" => Ok(DataType::Freq),
            other => Err(AllantoolsError::DataType(other.to_string())),
        }
    }
}

/// The taus asked for: a grid name (`octave`, `decade`, `all`, `log10`), or seconds.
#[derive(Debug, Clone, PartialEq)]
pub enum TauSpec {
    /// A grid by name.
    Named(String),
    /// Averaging times, s.
    Seconds(Vec<f64>),
}

/// Why allantools' conventions give no result.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum AllantoolsError {
    /// Neither phase nor freq.
    #[error("unknown data_type: {0}")]
    DataType(String),
    /// No such tau grid.
    #[error("taus: expected an array of seconds or octave, decade, all, log10; got `{0}`")]
    Taus(String),
    /// A rate of zero.
    #[error("Warning! rate==0")]
    Rate,
    /// Every tau has at most one term.
    #[error("no tau has more than one term (remove_small_ns: nothing remains)")]
    NothingRemains,
}

/// A deviation's points, as allantools returns them.
#[derive(Debug, Clone, PartialEq, Default)]
#[non_exhaustive]
pub struct Points {
    /// Averaging times, s.
    pub taus: Vec<f64>,
    /// Deviations.
    pub devs: Vec<f64>,
    /// dev / sqrt(n).
    pub errs: Vec<f64>,
    /// Terms.
    pub ns: Vec<f64>,
}

/// allantools' `input_to_phase`: phase as it is; frequency trimmed of its leading and
/// trailing NaNs, less its mean (NaNs left out of it), summed times 1/rate after a zero.
pub fn to_phase(data: &[f64], rate: f64, data_type: DataType) -> Cow<'_, [f64]> {
    match data_type {
        DataType::Phase => Cow::Borrowed(data),
        DataType::Freq => {
            let first = data.iter().position(|v| !v.is_nan()).unwrap_or(data.len());
            let last = data.iter().rposition(|v| !v.is_nan()).map_or(first, |i| i + 1);
            let y = &data[first..last.max(first)];
            Cow::Owned(phase(y, mean_finite(y), 1.0 / rate))
        }
    }
}

/// Samples per piece a thread takes in the mean and the phase.
const PIECE: usize = 1 << 18;

/// (sum, count) of the samples of `y` that are not NaN, in eight lanes.
fn finite_sum(y: &[f64]) -> (f64, usize) {
    let (mut sums, mut counts) = ([0.0f64; 8], [0usize; 8]);
    let chunks = y.chunks_exact(8);
    let rest = chunks.remainder();
    for c in chunks {
        for l in 0..8 {
            let finite = !c[l].is_nan();
            sums[l] += if finite { c[l] } else { 0.0 };
            counts[l] += usize::from(finite);
        }
    }
    let finite = rest.iter().filter(|v| !v.is_nan());
    (sums.iter().sum::<f64>() + finite.clone().sum::<f64>(), counts.iter().sum::<usize>() + finite.count())
}

/// The mean of the samples of `y` that are not NaN (NaN when there is none).
pub fn mean_finite(y: &[f64]) -> f64 {
    let (s, n) = y.par_chunks(PIECE).map(finite_sum).reduce(|| (0.0, 0), |a, b| (a.0 + b.0, a.1 + b.1));
    s / n as f64
}

/// allantools' phase of frequency data: 0, then the running sum of y - mean times dt. The
/// pieces are summed in parallel, each from zero, then shifted by the sum of those before it.
pub fn phase(y: &[f64], mean: f64, dt: f64) -> Vec<f64> {
    let n = y.len();
    // Huge pages: 80 MB of fresh phase costs a few page faults instead of 20,000.
    let mut x = crate::long_vec(n + 1);
    let spare = &mut x.spare_capacity_mut()[..n + 1];
    spare[0].write(0.0);
    let totals: Vec<f64> = spare[1..]
        .par_chunks_mut(PIECE)
        .zip(y.par_chunks(PIECE))
        .map(|(out, y)| {
            let mut s = 0.0;
            for (o, v) in out.iter_mut().zip(y) {
                s += v - mean;
                o.write(s);
            }
            s
        })
        .collect();
    let mut offsets = Vec::with_capacity(totals.len());
    let mut acc = 0.0;
    for t in &totals {
        offsets.push(acc);
        acc += t;
    }
    spare[1..].par_chunks_mut(PIECE).zip(offsets.par_iter()).for_each(|(out, &off)| {
        for o in out {
            // SAFETY: the pass above wrote every element of every piece.
            let v = unsafe { o.assume_init_read() };
            o.write((v + off) * dt);
        }
    });
    // SAFETY: the first n + 1 elements are written (x[0] and the pieces, which cover y).
    unsafe { x.set_len(n + 1) };
    x
}

/// numpy's linspace(start, stop, num) (endpoint included).
fn linspace(start: f64, stop: f64, num: usize) -> Vec<f64> {
    if num == 0 {
        return Vec::new();
    }
    if num == 1 {
        return vec![start];
    }
    let step = (stop - start) / (num - 1) as f64;
    let mut v: Vec<f64> = (0..num).map(|k| k as f64 * step + start).collect();
    v[num - 1] = stop;
    v
}

/// allantools' `tau_generator`: the averaging factors and their taus for `n` points.
pub fn tau_generator(n: usize, rate: f64, taus: &TauSpec) -> Result<(Vec<usize>, Vec<f64>), AllantoolsError> {
    if rate == 0.0 {
        return Err(AllantoolsError::Rate);
    }
    let t0 = 1.0 / rate;
    let len = n as f64;
    let grid: Vec<f64> = match taus {
        TauSpec::Seconds(v) => v.clone(),
        TauSpec::Named(name) => match name.as_str() {
            "all" => linspace(1.0, len, n).into_iter().map(|v| t0 * v).collect(),
            "octave" => {
                let maxn = len.log2().floor() as i32;
                (0..=maxn).map(|k| t0 * 2f64.powi(k)).collect()
            }
            "log10" => {
                let maxn = len.log10();
                linspace(0.0, maxn, (10.0 * maxn) as usize).into_iter().map(|e| t0 * 10f64.powf(e)).collect()
            }
            "decade" => {
                let maxn = len.log10().floor() as i32;
                (0..=maxn).flat_map(|k| [1.0, 2.0, 4.0].map(|d| d * t0 * 10f64.powi(k))).collect()
            }
            other => {
                return Err(AllantoolsError::Taus(other.to_string()));
            }
        },
    };
    let mut ms: Vec<usize> =
        grid.iter().map(|t| (t * rate).round_ties_even()).filter(|&m| m > 0.0 && m < len).map(|m| m as usize).collect();
    ms.sort_unstable();
    ms.dedup();
    let taus2 = ms.iter().map(|&m| m as f64 / rate).collect();
    Ok((ms, taus2))
}

/// Sum of squares of x[i + 2m] - 2 x[i + m] + x[i] for i = 0, s, 2s, .. while i + 2m < len:
/// (sum, count).
fn second_differences(x: &[f64], m: usize, stride: usize) -> (f64, usize) {
    if x.len() <= 2 * m {
        return (0.0, 0);
    }
    let n = (x.len() - 2 * m).div_ceil(stride);
    if stride == 1 {
        return (kernel::d2_sq(&x[2 * m..2 * m + n], &x[m..m + n], &x[..n]), n);
    }
    let s = (0..n)
        .map(|i| {
            let j = i * stride;
            let d = x[j + 2 * m] - 2.0 * x[j + m] + x[j];
            d * d
        })
        .sum();
    (s, n)
}

/// One point: (dev, err, n).
type Point = (f64, f64, f64);

/// The Allan point of `n` squared second differences summing to `s` at factor m.
fn allan_point((s, n): (f64, usize), m: usize, rate: f64) -> Point {
    if n == 0 {
        return (0.0, 0.0, 0.0);
    }
    let dev = (s / (2.0 * n as f64)).sqrt() / m as f64 * rate;
    (dev, dev / (n as f64).sqrt(), n as f64)
}

/// allantools' loop-unrolled mdev (adev_lib.c).
fn mdev_point(x: &[f64], m: usize, tau: f64) -> Point {
    let len = x.len();
    let part = |from: usize, count: usize| len.saturating_sub(from).min(count);
    let e = part(0, m).min(part(m, m)).min(part(2 * m, m));
    let mut v: f64 = (0..e).map(|j| x[2 * m + j] - 2.0 * x[m + j] + x[j]).sum();
    let mut s = v * v;
    let e = len.saturating_sub(3 * m);
    let n = e + 1;
    for j in 0..e {
        v += x[3 * m + j] - 3.0 * x[2 * m + j] + 3.0 * x[m + j] - x[j];
        s += v * v;
    }
    let s = (s / (2.0 * (m * m) as f64 * tau * tau * n as f64)).sqrt();
    (s, s / (n as f64).sqrt(), n as f64)
}

/// allantools' calc_hdev_phase with stride 1 (ohdev).
fn ohdev_point(x: &[f64], rate: f64, m: usize) -> Point {
    let n = x.len().saturating_sub(3 * m);
    let s: f64 = (0..n)
        .map(|i| {
            let d = x[i + 3 * m] - 3.0 * x[i + 2 * m] + 3.0 * x[i + m] - x[i];
            d * d
        })
        .sum();
    let n = n.max(1);
    let h = (s / 6.0 / n as f64).sqrt() / (m as f64 / rate);
    (h, h / (n as f64).sqrt(), n as f64)
}

/// `dev` of `data` at `rate` as allantools computes it (see the module docs).
pub fn deviation(
    dev: Deviation,
    data: &[f64],
    rate: f64,
    data_type: DataType,
    taus: &TauSpec,
) -> Result<Points, AllantoolsError> {
    if rate == 0.0 {
        return Err(AllantoolsError::Rate);
    }
    let x = to_phase(data, rate, data_type);
    let (ms, taus2) = tau_generator(x.len(), rate, taus)?;
    let points: Vec<Point> = match dev {
        // Every tau in one cache-blocked pass.
        Deviation::Oadev => {
            let len = x.len();
            kernel::sums(&x, &ms, kernel::Order::Second, |m| len.saturating_sub(2 * m))
                .into_iter()
                .zip(&ms)
                .map(|(s, &m)| allan_point((s, len.saturating_sub(2 * m)), m, rate))
                .collect()
        }
        _ => ms
            .par_iter()
            .zip(taus2.par_iter())
            .map(|(&m, &tau)| match dev {
                Deviation::Mdev => mdev_point(&x, m, tau),
                Deviation::Ohdev => ohdev_point(&x, rate, m),
                _ => allan_point(second_differences(&x, m, m), m, rate),
            })
            .collect(),
    };
    // allantools' remove_small_ns: a point of one term or none is dropped.
    let mut out = Points::default();
    for (tau, (d, e, n)) in taus2.into_iter().zip(points) {
        if n > 1.0 {
            out.taus.push(tau);
            out.devs.push(d);
            out.errs.push(e);
            out.ns.push(n);
        }
    }
    if out.taus.is_empty() {
        return Err(AllantoolsError::NothingRemains);
    }
    Ok(out)
}
