//! Allan-family deviations of rate data (what allantools calls frequency data).
//!
//! The rate samples y_k (deg/s, step tau0) are integrated once, mean removed first:
//! u_0 = 0, u_(k+1) = u_k + (y_k - mean(y)) (the angle in units of tau0), and every averaging
//! factor m is one O(M) pass over u:
//!
//! - OADEV: sigma^2 = sum_k (u_(k+2m) - 2 u_(k+m) + u_k)^2 / (2 m^2 n), n = M + 1 - 2m terms;
//! - ADEV: the same sum with stride m (non-overlapping);
//! - MDEV: sigma^2 = sum_j (sum_(i=j)^(j+m-1) u_(i+2m) - 2 u_(i+m) + u_i)^2 / (2 m^4 n),
//!   n = M + 2 - 3m, the inner sum updated in O(1) per j;
//! - OHDEV: sigma^2 = sum_k (u_(k+3m) - 3 u_(k+2m) + 3 u_(k+m) - u_k)^2 / (6 m^2 n), n = M + 1 - 3m.
//!
//! These are NIST SP 1065 eqs. (11), (6), (14) and (20) and agree with allantools 2024.06
//! (`data_type="freq"`) to 1e-12 relative (see the golden tests). Points need n >= 2 terms.
//! Averaging factors run in parallel (rayon); results do not depend on the thread count.
//!
//! ```
//! use gyroarray::allan::{AllanPlan, Deviation, Taus, TauMax};
//! let y: Vec<f64> = (0..10_000).map(|k| ((k * 7919) % 1000) as f64 / 1000.0 - 0.5).collect();
//! let plan = AllanPlan::new(y.len(), 100.0, &Taus::Octave, Deviation::Oadev, TauMax::Usable)?;
//! let curve = plan.compute(&y)?;
//! assert_eq!(curve.points[0].m, 1);
//! assert!((curve.points[0].tau_s - 0.01).abs() < 1e-15);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod allantools;
mod confidence;
mod covariance;
mod fit;
mod kernel;
mod merge;
mod stream;
mod taus;

pub use confidence::{MIN_ID_POINTS, NoiseId, ONE_SIGMA, chi2_interval, edf_greenhall, noise_id};
pub use covariance::{AllanCovariance, NoiseCovariance};
pub use fit::{AUTO_CHI2, AUTO_MAX_SKIP, FIT_MIN_M, FitError, NoiseFit, ReadOff, Term, read_off};
pub use merge::{MAX_MERGE_M, OadevAccumulator};
pub use stream::StreamingOadev;
pub use taus::{TauMax, Taus};

use crate::error::ConfigError;
use rayon::prelude::*;

/// Which deviation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Deviation {
    /// Overlapping Allan deviation (the default).
    Oadev,
    /// Non-overlapping Allan deviation.
    Adev,
    /// Modified Allan deviation.
    Mdev,
    /// Overlapping Hadamard deviation.
    Ohdev,
}

impl Deviation {
    /// The name used on the command line and in files.
    pub fn name(self) -> &'static str {
        match self {
            Self::Oadev => "oadev",
            Self::Adev => "adev",
            Self::Mdev => "mdev",
            Self::Ohdev => "ohdev",
        }
    }

    /// Parses a name (`oadev`, `adev`, `mdev`, `ohdev`).
    pub fn from_name(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|d| d.name() == s)
    }

    /// Every deviation.
    pub const ALL: [Deviation; 4] = [Self::Oadev, Self::Adev, Self::Mdev, Self::Ohdev];

    /// Their names, in the order of [`Deviation::ALL`] (what `--deviation` takes).
    pub const NAMES: [&'static str; 4] = ["oadev", "adev", "mdev", "ohdev"];
}

/// A failure to compute a curve from data.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum AllanError {
    /// The data length differs from the plan's.
    #[error("the plan is for {expected} samples, got {got}")]
    Length {
        /// Planned length.
        expected: usize,
        /// Given length.
        got: usize,
    },
    /// The samples are finite but their sum overflows (values near 1e308).
    #[error("the samples' sum overflows (values near the largest f64)")]
    Overflow,
    /// No piece of a gapped record is long enough for any tau of the plan.
    #[error("no stretch between gaps is long enough for the shortest averaging time")]
    Gapped,
    /// A sample is NaN or infinite.
    #[error("sample {index} is not a finite number ({value})")]
    NotFinite {
        /// 0-based sample index.
        index: usize,
        /// The value.
        value: f64,
    },
}

/// One point of a curve.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct Point {
    /// Averaging factor.
    pub m: usize,
    /// Averaging time, s.
    pub tau_s: f64,
    /// The deviation, in the unit of the data (deg/s).
    pub dev: f64,
    /// Number of terms in the estimator's sum.
    pub n: usize,
    /// Power-law noise exponent alpha used for the confidence interval (2 white PM .. -2
    /// random-walk FM; for rate gyros 0 is angle random walk, -1 bias instability, -2 rate
    /// random walk).
    pub alpha: i32,
    /// True when alpha was identified at this tau by the lag-1 method; false when it was
    /// carried on from the nearest shorter tau (too few block averages here).
    pub alpha_identified: bool,
    /// Equivalent degrees of freedom (Greenhall & Riley).
    pub edf: f64,
    /// Lower end of the confidence interval of `dev`.
    pub ci_low: f64,
    /// Upper end of the confidence interval of `dev`.
    pub ci_high: f64,
}

/// A deviation curve.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Curve {
    /// Which deviation.
    pub deviation: Deviation,
    /// Confidence level of the intervals.
    pub ci_level: f64,
    /// Sample rate, Hz.
    pub rate_hz: f64,
    /// Number of rate samples.
    pub samples: usize,
    /// The points, by increasing tau.
    pub points: Vec<Point>,
}

/// A checked set of averaging factors for data of one length and rate: plan once, run on any
/// number of channels of that shape.
#[derive(Debug, Clone, PartialEq)]
pub struct AllanPlan {
    len: usize,
    rate_hz: f64,
    deviation: Deviation,
    ms: Vec<usize>,
    ci_level: f64,
}

impl AllanPlan {
    /// Plans `deviation` of `len` rate samples at `rate_hz` over the grid `taus` up to `tau_max`.
    pub fn new(
        len: usize,
        rate_hz: f64,
        taus: &Taus,
        deviation: Deviation,
        tau_max: TauMax,
    ) -> Result<Self, ConfigError> {
        if !(rate_hz.is_finite() && rate_hz > 0.0) {
            return Err(ConfigError::invalid("rate_hz", format!("must be a finite number > 0, got {rate_hz}")));
        }
        let ms = taus.factors(len, rate_hz, deviation, tau_max)?;
        if ms.is_empty() {
            let need = match deviation {
                Deviation::Oadev | Deviation::Adev => 3,
                Deviation::Mdev | Deviation::Ohdev => 4,
            };
            return Err(ConfigError::invalid(
                "samples",
                format!(
                    "{len} samples give no {} point on this tau grid (the shortest tau needs at least {need})",
                    deviation.name()
                ),
            ));
        }
        Ok(Self { len, rate_hz, deviation, ms, ci_level: ONE_SIGMA })
    }

    /// Sets the confidence level of the intervals (default [`ONE_SIGMA`], 68.3%).
    pub fn with_ci_level(mut self, level: f64) -> Result<Self, ConfigError> {
        self.ci_level = confidence::check_level(level)?;
        Ok(self)
    }

    /// The confidence level.
    pub fn ci_level(&self) -> f64 {
        self.ci_level
    }

    /// The averaging factors.
    pub fn factors(&self) -> &[usize] {
        &self.ms
    }

    /// The averaging times, s.
    pub fn taus(&self) -> Vec<f64> {
        self.ms.iter().map(|&m| m as f64 / self.rate_hz).collect()
    }

    /// Which deviation.
    pub fn deviation(&self) -> Deviation {
        self.deviation
    }

    /// The deviation curve of `rates` (deg/s).
    pub fn compute(&self, rates: &[f64]) -> Result<Curve, AllanError> {
        let u = self.integrate(rates)?;
        let sums = self.blocked_sums(&u);
        let points = self.ms.par_iter().with_max_len(1).enumerate().map(|(i, &m)| self.point(&u, m, sums[i])).collect();
        Ok(self.curve(points))
    }

    /// The deviation of a record with gaps: `pieces` are its stretches of contiguous samples
    /// (split at missing samples and at gaps in time), all at the plan's rate. Each piece is
    /// analysed on its own and the sums of squares are pooled, so a term that would straddle
    /// a gap is left out, which is how Stable32 treats gaps: var = sum over pieces of
    /// (var_i n_i) / sum of n_i, n_i the terms in piece i. A tau is kept while the pieces
    /// give it at least one term; its noise type comes from the longest piece that
    /// identifies one, and its degrees of freedom from the pooled terms (as if one record of
    /// n + (terms' span) samples). The plan's length is the total of the pieces.
    pub fn compute_pieces(&self, pieces: &[&[f64]]) -> Result<Curve, AllanError> {
        let total: usize = pieces.iter().map(|p| p.len()).sum();
        if total != self.len {
            return Err(AllanError::Length { expected: self.len, got: total });
        }
        if let [one] = pieces {
            return self.compute(one);
        }
        // (sum of squares, terms, alpha of the longest identifying piece, its length) per tau.
        type Pooled = (f64, usize, Option<(i32, usize)>);
        let mut pooled: Vec<Pooled> = vec![(0.0, 0, None); self.ms.len()];
        let mut offset = 0;
        for piece in pieces {
            let ms: Vec<(usize, usize)> = self
                .ms
                .iter()
                .enumerate()
                .filter(|&(_, &m)| self.deviation.terms(piece.len(), m) >= 1)
                .map(|(i, &m)| (i, m))
                .collect();
            if !ms.is_empty() {
                let sub = AllanPlan { len: piece.len(), ms: ms.iter().map(|p| p.1).collect(), ..self.clone() };
                let u = sub.integrate(piece).map_err(|e| match e {
                    AllanError::NotFinite { index, value } => AllanError::NotFinite { index: index + offset, value },
                    other => other,
                })?;
                let sums = sub.blocked_sums(&u);
                let points: Vec<Point> =
                    sub.ms.par_iter().enumerate().map(|(k, &m)| sub.point(&u, m, sums[k])).collect();
                for ((i, _), p) in ms.iter().zip(points) {
                    let e = &mut pooled[*i];
                    e.0 += p.dev * p.dev * p.n as f64;
                    e.1 += p.n;
                    if p.alpha_identified && e.2.is_none_or(|(_, len)| piece.len() > len) {
                        e.2 = Some((p.alpha, piece.len()));
                    }
                }
            }
            offset += piece.len();
        }
        let points: Vec<Point> = self
            .ms
            .iter()
            .zip(&pooled)
            .filter(|(_, e)| e.1 > 0)
            .map(|(&m, &(sq, n, id))| Point {
                m,
                tau_s: m as f64 / self.rate_hz,
                dev: (sq / n as f64).sqrt(),
                n,
                alpha: id.map_or(0, |a| a.0),
                alpha_identified: id.is_some(),
                edf: f64::NAN,
                ci_low: f64::NAN,
                ci_high: f64::NAN,
            })
            .collect();
        if points.is_empty() {
            return Err(AllanError::Gapped);
        }
        let mut curve = self.curve(points.clone());
        // Degrees of freedom from the pooled terms: the length of one record with as many.
        for (p, raw) in curve.points.iter_mut().zip(&points) {
            let equivalent = self.deviation.equivalent_len(raw.n, p.m);
            p.edf = self.deviation.edf(p.alpha, p.m, equivalent);
            let (lo, hi) = chi2_interval(p.dev, p.edf, self.ci_level);
            p.ci_low = lo;
            p.ci_high = hi;
        }
        Ok(curve)
    }

    /// Finishes raw points: noise types carried into taus too long to identify, degrees of
    /// freedom, confidence intervals.
    fn curve(&self, mut points: Vec<Point>) -> Curve {
        // Carry the last identified alpha on; before the first identification use the first one
        // found (or white FM, the angle random walk, when the record is too short for any).
        let first = points.iter().find(|p| p.alpha_identified).map_or(0, |p| p.alpha);
        let mut carry = first;
        for p in &mut points {
            if p.alpha_identified {
                carry = p.alpha;
            } else {
                p.alpha = carry;
            }
        }
        // The chi-squared quantiles are iterative: in parallel.
        points.par_iter_mut().with_max_len(1).for_each(|p| {
            p.edf = self.deviation.edf(p.alpha, p.m, self.len);
            let (lo, hi) = chi2_interval(p.dev, p.edf, self.ci_level);
            p.ci_low = lo;
            p.ci_high = hi;
        });
        Curve { deviation: self.deviation, ci_level: self.ci_level, rate_hz: self.rate_hz, samples: self.len, points }
    }

    /// Curves of several channels of the planned length, channels and taus in parallel.
    pub fn compute_many(&self, channels: &[&[f64]]) -> Result<Vec<Curve>, (usize, AllanError)> {
        Ok(self.curves_of(&self.integrate_all(channels)?))
    }

    /// [`AllanPlan::compute_many`] on channels it may overwrite: each is integrated in place
    /// (no second copy of a long record; a capacity of one more than the length spares a
    /// reallocation).
    pub fn compute_many_owned(&self, channels: Vec<Vec<f64>>) -> Result<Vec<Curve>, (usize, AllanError)> {
        let us: Vec<Vec<f64>> = channels
            .into_par_iter()
            .enumerate()
            .map(|(c, y)| self.integrate_owned(y).map_err(|e| (c, e)))
            .collect::<Result<_, _>>()?;
        Ok(self.curves_of(&us))
    }

    /// Every channel integrated (in parallel); the error names the channel.
    fn integrate_all(&self, channels: &[&[f64]]) -> Result<Vec<Vec<f64>>, (usize, AllanError)> {
        channels.par_iter().enumerate().map(|(c, y)| self.integrate(y).map_err(|e| (c, e))).collect()
    }

    /// The curves of integrated channels, channels and taus in parallel.
    fn curves_of(&self, us: &[Vec<f64>]) -> Vec<Curve> {
        let jobs: Vec<(usize, usize)> = (0..us.len()).flat_map(|c| (0..self.ms.len()).map(move |i| (c, i))).collect();
        let sums: Vec<Vec<Option<f64>>> = us.iter().map(|u| self.blocked_sums(u)).collect();
        let pts: Vec<Point> =
            jobs.par_iter().with_max_len(1).map(|&(c, i)| self.point(&us[c], self.ms[i], sums[c][i])).collect();
        pts.chunks(self.ms.len()).map(|p| self.curve(p.to_vec())).collect()
    }

    /// u_0 = 0, u_(k+1) = u_k + (y_k - mean): the phase in units of tau0.
    fn integrate(&self, y: &[f64]) -> Result<Vec<f64>, AllanError> {
        let mut v = Vec::with_capacity(y.len() + 1);
        v.extend_from_slice(y);
        self.integrate_owned(v)
    }

    /// [`AllanPlan::integrate`] in place. The running sum is formed in fixed chunks of
    /// [`INTEGRATE_CHUNK`] samples in parallel, each chunk starting from the sum of the
    /// chunks before it: the same numbers for any number of threads.
    fn integrate_owned(&self, mut y: Vec<f64>) -> Result<Vec<f64>, AllanError> {
        let len = y.len();
        if len != self.len {
            return Err(AllanError::Length { expected: self.len, got: len });
        }
        let total = pairwise_sum(&y);
        if !total.is_finite() {
            return Err(match y.iter().enumerate().find(|(_, v)| !v.is_finite()) {
                Some((index, &value)) => AllanError::NotFinite { index, value },
                None => AllanError::Overflow,
            });
        }
        let mean = total / len as f64;
        // Chunk c reads y_k for k in [c C, (c + 1) C) and writes u_(k+1) one position on, so
        // its first input (which chunk c - 1 overwrites) is saved first.
        let firsts: Vec<f64> = y.iter().step_by(INTEGRATE_CHUNK).copied().collect();
        let sums: Vec<f64> = y.par_chunks(INTEGRATE_CHUNK).map(|c| sum_minus(c, mean)).collect();
        let mut offsets = Vec::with_capacity(sums.len());
        let mut acc = 0.0;
        for s in &sums {
            offsets.push(acc);
            acc += s;
        }
        y.push(0.0);
        y[1..].par_chunks_mut(INTEGRATE_CHUNK).zip(firsts.par_iter().zip(&offsets)).for_each(|(out, (&first, &o))| {
            let mut acc = o;
            let mut prev = first;
            for v in out.iter_mut() {
                let next = *v;
                acc += prev - mean;
                *v = acc;
                prev = next;
            }
        });
        y[0] = 0.0;
        Ok(y)
    }

    /// The sums of squares of the overlapping deviations (OADEV, OHDEV) for every factor, in
    /// the cache-blocked pass of [`kernel::sums`]; None for the others, which sum in `point`.
    fn blocked_sums(&self, u: &[f64]) -> Vec<Option<f64>> {
        let order = match self.deviation {
            Deviation::Oadev => kernel::Order::Second,
            Deviation::Ohdev => kernel::Order::Third,
            Deviation::Adev | Deviation::Mdev => return vec![None; self.ms.len()],
        };
        kernel::sums(u, &self.ms, order, |m| self.deviation.terms(self.len, m)).into_iter().map(Some).collect()
    }

    /// The deviations of `rates` without their intervals (no noise typing, no degrees of
    /// freedom): (m, deviation, terms) per planned factor. What a caller that wants only the
    /// curve (allantools' shape) pays for.
    pub fn deviations(&self, rates: &[f64]) -> Result<Vec<(usize, f64, usize)>, AllanError> {
        let u = self.integrate(rates)?;
        let sums = self.blocked_sums(&u);
        Ok(self
            .ms
            .par_iter()
            .enumerate()
            .map(|(i, &m)| {
                let (var, n) = self.variance(&u, m, sums[i]);
                (m, var.sqrt(), n)
            })
            .collect())
    }

    /// The variance at factor `m` of the integrated record `u` (from the blocked sums when
    /// they hold it), and its number of terms.
    fn variance(&self, u: &[f64], m: usize, blocked: Option<f64>) -> (f64, usize) {
        let n = self.deviation.terms(self.len, m);
        let mf = m as f64;
        let var = match self.deviation {
            Deviation::Oadev => {
                blocked.unwrap_or_else(|| kernel::d2_sq(&u[2 * m..2 * m + n], &u[m..m + n], &u[..n]))
                    / (2.0 * mf * mf * n as f64)
            }
            Deviation::Adev => {
                sum_sq(n, |j| {
                    let k = j * m;
                    u[k + 2 * m] - 2.0 * u[k + m] + u[k]
                }) / (2.0 * mf * mf * n as f64)
            }
            Deviation::Ohdev => {
                blocked
                    .unwrap_or_else(|| kernel::d3_sq(&u[3 * m..3 * m + n], &u[2 * m..2 * m + n], &u[m..m + n], &u[..n]))
                    / (6.0 * mf * mf * n as f64)
            }
            Deviation::Mdev => {
                let mut v: f64 = (0..m).map(|i| u[i + 2 * m] - 2.0 * u[i + m] + u[i]).sum();
                let mut s = v * v;
                for j in 0..n - 1 {
                    v += u[j + 3 * m] - 3.0 * u[j + 2 * m] + 3.0 * u[j + m] - u[j];
                    s += v * v;
                }
                s / (2.0 * mf * mf * mf * mf * n as f64)
            }
        };
        (var, n)
    }

    fn point(&self, u: &[f64], m: usize, blocked: Option<f64>) -> Point {
        let (var, n) = self.variance(u, m, blocked);
        let mf = m as f64;
        let (lo, hi) = self.deviation.alpha_range();
        let id = noise_id(u, m, self.deviation.id_dmax());
        Point {
            m,
            tau_s: mf / self.rate_hz,
            dev: var.sqrt(),
            n,
            alpha: id.map_or(0, |i| i.alpha.clamp(lo, hi)),
            alpha_identified: id.is_some(),
            edf: f64::NAN,
            ci_low: f64::NAN,
            ci_high: f64::NAN,
        }
    }
}

/// Sum of f(k)^2 for k < n, four accumulators (vectorisable, and more accurate than one).
#[inline]
fn sum_sq(n: usize, f: impl Fn(usize) -> f64) -> f64 {
    let mut acc = [0.0f64; 4];
    let full = n / 4 * 4;
    let mut k = 0;
    while k < full {
        for (l, a) in acc.iter_mut().enumerate() {
            let d = f(k + l);
            *a += d * d;
        }
        k += 4;
    }
    for j in full..n {
        let d = f(j);
        acc[0] += d * d;
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3])
}

/// Samples per chunk of the parallel running sum.
const INTEGRATE_CHUNK: usize = 1 << 18;

/// sum (x_k - mean), eight accumulators.
fn sum_minus(x: &[f64], mean: f64) -> f64 {
    kernel::lanes_sum(x.len(), |k| x[k] - mean)
}

/// Pairwise summation (error growing as log n), halves in parallel above 2^20 values (the
/// same association either way).
fn pairwise_sum(x: &[f64]) -> f64 {
    if x.len() <= 256 {
        return sum_minus(x, 0.0);
    }
    let (a, b) = x.split_at(x.len() / 2);
    if x.len() > 1 << 20 {
        let (sa, sb) = rayon::join(|| pairwise_sum(a), || pairwise_sum(b));
        sa + sb
    } else {
        pairwise_sum(a) + pairwise_sum(b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_deviation_has_its_name() {
        let names: Vec<&str> = Deviation::ALL.iter().map(|d| d.name()).collect();
        assert_eq!(names, Deviation::NAMES);
        assert!(Deviation::NAMES.iter().all(|n| Deviation::from_name(n).is_some()));
    }

    /// The curve without intervals is the curve's deviations and counts, bit for bit, for
    /// every deviation.
    #[test]
    fn deviations_are_the_curves_points() {
        let mut s = crate::rng::Stream::new(5, 0, 0);
        let y: Vec<f64> = (0..20_000).map(|_| 2.0 + s.normal()).collect();
        for dev in [Deviation::Oadev, Deviation::Adev, Deviation::Mdev, Deviation::Ohdev] {
            let plan = AllanPlan::new(y.len(), 50.0, &Taus::Octave, dev, TauMax::Usable).unwrap();
            let curve = plan.compute(&y).unwrap();
            let d = plan.deviations(&y).unwrap();
            assert_eq!(d.len(), curve.points.len());
            for (p, (m, v, n)) in curve.points.iter().zip(d) {
                assert_eq!((p.m, p.dev.to_bits(), p.n), (m, v.to_bits(), n), "{dev:?}");
            }
        }
    }

    /// Pieces pool to the record's own sums with the terms that straddle a boundary left
    /// out (checked against a direct sum), one piece is the plain curve, and the inverse of
    /// `terms` is exact.
    #[test]
    fn pieces_pool_the_terms_that_do_not_straddle_a_gap() {
        let mut s = crate::rng::Stream::new(21, 0, 0);
        let sizes = [500usize, 1, 300, 2, 700];
        let total: usize = sizes.iter().sum();
        let y: Vec<f64> = (0..total).map(|k| 0.3 + s.normal() + 1e-4 * k as f64).collect();
        let mut pieces = Vec::new();
        let mut at = 0;
        for n in sizes {
            pieces.push(&y[at..at + n]);
            at += n;
        }
        let plan = AllanPlan::new(total, 10.0, &Taus::Octave, Deviation::Oadev, TauMax::Usable).unwrap();
        let curve = plan.compute_pieces(&pieces).unwrap();
        for p in &curve.points {
            let m = p.m;
            let (mut sq, mut n, mut start) = (0.0, 0usize, 0);
            for piece in &pieces {
                for k in 0..(piece.len() + 1).saturating_sub(2 * m) {
                    let a: f64 = piece[k..k + m].iter().sum();
                    let b: f64 = piece[k + m..k + 2 * m].iter().sum();
                    sq += (b - a) * (b - a);
                    n += 1;
                }
                start += piece.len();
            }
            assert_eq!(start, total);
            let want = (sq / (2.0 * (m * m) as f64 * n as f64)).sqrt();
            assert_eq!(p.n, n, "m = {m}");
            assert!((p.dev - want).abs() <= 1e-12 * want, "m = {m}: {} vs {want}", p.dev);
            assert!(p.ci_low < p.dev && p.dev < p.ci_high);
        }
        assert_eq!(plan.compute_pieces(&[&y]).unwrap(), plan.compute(&y).unwrap());
        for d in [Deviation::Oadev, Deviation::Adev, Deviation::Mdev, Deviation::Ohdev] {
            for m in [1, 2, 7, 64] {
                for n in [1, 5, 100] {
                    assert_eq!(d.terms(d.equivalent_len(n, m), m), n, "{d:?} m {m} n {n}");
                }
            }
        }
        assert!(plan.compute_pieces(&[&y[..2], &y[2..]]).is_ok());
        let tiny: Vec<&[f64]> = y.chunks(1).collect();
        assert!(matches!(plan.compute_pieces(&tiny), Err(AllanError::Gapped)));
    }

    /// The chunked, parallel, in-place running sum equals a plain sequential one (to
    /// rounding), across chunk boundaries, and the owned path gives the borrowed path's curve.
    #[test]
    fn integration_in_chunks_matches_a_plain_running_sum() {
        for (seed, len) in [(1u64, 2 * INTEGRATE_CHUNK + 123), (2, INTEGRATE_CHUNK), (3, 1000)] {
            let mut s = crate::rng::Stream::new(seed, 0, 0);
            let y: Vec<f64> = (0..len).map(|k| 3.0 + s.normal() + 1e-6 * k as f64).collect();
            let plan = AllanPlan::new(len, 10.0, &Taus::Octave, Deviation::Oadev, TauMax::Usable).expect("plan");
            let u = plan.integrate(&y).expect("finite");
            let mean = y.iter().sum::<f64>() / len as f64;
            let mut acc = 0.0;
            let scale = y.iter().map(|v| (v - mean).abs()).sum::<f64>();
            assert_eq!(u.len(), len + 1);
            assert_eq!(u[0], 0.0);
            for (k, v) in y.iter().enumerate() {
                acc += v - mean;
                assert!((u[k + 1] - acc).abs() <= 1e-12 * scale, "k {k}: {} vs {acc}", u[k + 1]);
            }
            let a = plan.compute(&y).expect("finite");
            let b = plan.compute_many_owned(vec![y.clone()]).expect("finite");
            assert_eq!(a, b[0]);
        }
    }

    #[test]
    fn non_finite_and_overflowing_samples_are_errors() {
        let plan = AllanPlan::new(10, 1.0, &Taus::Octave, Deviation::Oadev, TauMax::Usable).expect("plan");
        let mut y = vec![1.0; 10];
        y[7] = f64::NAN;
        assert!(matches!(plan.compute(&y), Err(AllanError::NotFinite { index: 7, value }) if value.is_nan()));
        y[7] = 1.0;
        y[3] = f64::NEG_INFINITY;
        assert_eq!(plan.compute(&y), Err(AllanError::NotFinite { index: 3, value: f64::NEG_INFINITY }));
        let y = vec![1.5e308; 10];
        assert_eq!(plan.compute(&y), Err(AllanError::Overflow));
    }
}
