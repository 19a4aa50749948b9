//! A streaming OADEV accumulator: octave averaging factors up to a bound, memory O(m_max),
//! samples pushed one at a time, for inputs of any length (stdin, huge files).
//!
//! The sums are the mergeable [`OadevAccumulator`]'s (double-double prefix sums of the rates
//! less their first value, so the second differences keep their last bits however far the
//! integral wanders; compensated sums of squares). On top of it, the noise typing: the
//! integral at the starts of the first [`MAX_ID_POINTS`] blocks of each factor, whose
//! differences are the block averages the batch path types the noise with, so the curve, its
//! degrees of freedom and its intervals are the batch path's numbers (to rounding).

use super::confidence::{MAX_ID_POINTS, NoiseId, noise_id};
use super::merge::{MAX_MERGE_M, two_sum};
use super::{AllanPlan, Curve, Deviation, OadevAccumulator, Point, TauMax, Taus};
use crate::error::ConfigError;

/// Streaming overlapping Allan deviation of one channel.
#[derive(Debug, Clone)]
pub struct StreamingOadev {
    ms: Vec<usize>,
    acc: OadevAccumulator,
    /// Samples integrated.
    k: usize,
    hi: f64,
    lo: f64,
    offset: Option<f64>,
    /// Per factor: the integrated values at block starts (for the first MAX_ID_POINTS
    /// blocks), from which block averages come.
    block_start: Vec<Vec<f64>>,
    ci_level: f64,
    /// Samples pushed but not yet integrated.
    pending: Vec<f64>,
}

/// Samples buffered before a flush.
const PUSH_BLOCK: usize = 4096;

impl StreamingOadev {
    /// Octave factors 1, 2, 4, ... up to `m_max` (memory: 4 m_max f64 for the accumulator's
    /// edges, and up to 2^17 block values per factor for the noise typing). The sample rate
    /// is given to [`StreamingOadev::curve`], so a stream whose rate is known only at its end
    /// works too.
    pub fn new(m_max: usize) -> Result<Self, ConfigError> {
        if m_max == 0 || m_max > MAX_MERGE_M {
            return Err(ConfigError::invalid(
                "tau_max",
                format!("the largest averaging factor must be 1..={MAX_MERGE_M}, got {m_max}"),
            ));
        }
        let acc = OadevAccumulator::new(m_max)?;
        let ms: Vec<usize> = (0..31).map(|j| 1usize << j).take_while(|&m| m <= m_max).collect();
        Ok(Self {
            acc,
            k: 0,
            hi: 0.0,
            lo: 0.0,
            offset: None,
            block_start: ms.iter().map(|_| vec![0.0]).collect(),
            ms,
            ci_level: super::ONE_SIGMA,
            pending: Vec::with_capacity(PUSH_BLOCK),
        })
    }

    /// Sets the confidence level of the intervals.
    pub fn with_ci_level(mut self, level: f64) -> Result<Self, ConfigError> {
        self.ci_level = super::confidence::check_level(level)?;
        Ok(self)
    }

    /// Samples pushed so far.
    pub fn samples(&self) -> usize {
        self.k + self.pending.len()
    }

    /// Adds one rate sample (deg/s). Non-finite samples are the caller's to reject.
    #[inline]
    pub fn push(&mut self, y: f64) {
        self.pending.push(y);
        if self.pending.len() == PUSH_BLOCK {
            self.flush();
        }
    }

    /// Hands the pending samples to the accumulator and integrates them for the noise
    /// typing's block starts.
    fn flush(&mut self) {
        self.acc.push(&self.pending);
        for &y in &self.pending {
            let off = *self.offset.get_or_insert(y);
            let (s, e) = two_sum(self.hi, y - off);
            (self.hi, self.lo) = two_sum(s, self.lo + e);
            self.k += 1;
            let k = self.k;
            // Block boundaries: the factors dividing k (powers of two: stop at the first that does not).
            for (j, &m) in self.ms.iter().enumerate() {
                if k & (m - 1) != 0 {
                    break;
                }
                if self.block_start[j].len() <= MAX_ID_POINTS {
                    self.block_start[j].push(self.hi + self.lo);
                }
            }
        }
        self.pending.clear();
    }

    /// The mergeable accumulator of the samples so far.
    pub fn accumulator(&mut self) -> &OadevAccumulator {
        self.flush();
        &self.acc
    }

    /// The curve so far, with the batch path's noise typing, degrees of freedom and intervals
    /// (points with fewer than two terms are left out).
    pub fn curve(&mut self, rate_hz: f64) -> Result<Curve, ConfigError> {
        self.flush();
        let plan = AllanPlan::new(self.k, rate_hz, &Taus::Factors(vec![1]), Deviation::Oadev, TauMax::Full)
            .and_then(|p| p.with_ci_level(self.ci_level))?;
        let devs = self.acc.result(rate_hz);
        let mut points = Vec::new();
        for (j, (&m, &(_, dev, _))) in self.ms.iter().zip(&devs).enumerate() {
            let n = Deviation::Oadev.terms(self.k, m);
            if n < 2 {
                break;
            }
            let mf = m as f64;
            let id: Option<NoiseId> = noise_id(&self.block_start[j], 1, Deviation::Oadev.id_dmax());
            let (lo, hi) = Deviation::Oadev.alpha_range();
            points.push(Point {
                m,
                tau_s: mf / rate_hz,
                dev,
                n,
                alpha: id.map_or(0, |i| i.alpha.clamp(lo, hi)),
                alpha_identified: id.is_some(),
                edf: f64::NAN,
                ci_low: f64::NAN,
                ci_high: f64::NAN,
            });
        }
        if points.is_empty() {
            return Err(ConfigError::invalid(
                "samples",
                format!("{} samples give no oadev point (at least 3 needed)", self.k),
            ));
        }
        Ok(plan.curve(points))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Stream;

    #[test]
    fn its_sums_are_the_mergeable_accumulators() {
        let mut rng = Stream::new(41, 0, 0);
        let y: Vec<f64> = (0..50_000).map(|_| 120.0 + 0.2 * rng.normal()).collect();
        let rate = 100.0;
        let mut whole = StreamingOadev::new(1 << 10).expect("valid");
        let (mut first, mut second) =
            (StreamingOadev::new(1 << 10).expect("valid"), StreamingOadev::new(1 << 10).expect("valid"));
        for (k, &v) in y.iter().enumerate() {
            whole.push(v);
            if k < 17_777 { first.push(v) } else { second.push(v) }
        }
        let curve = whole.curve(rate).expect("points");
        // The two halves' accumulators, merged, give the whole stream's deviations.
        let mut merged = first.accumulator().clone();
        merged.merge(second.accumulator().clone()).expect("same factors");
        let devs = merged.result(rate);
        assert_eq!(curve.points.len(), devs.len());
        for (p, d) in curve.points.iter().zip(&devs) {
            assert_eq!(p.n as u64, d.2, "m {}", p.m);
            assert!((p.dev - d.1).abs() <= 1e-12 * p.dev, "m {}: {} vs {}", p.m, p.dev, d.1);
        }
        // And the batch engine's curve, intervals included.
        let plan = AllanPlan::new(y.len(), rate, &Taus::Octave, Deviation::Oadev, TauMax::Full).expect("plan");
        let batch = plan.compute(&y).expect("curve");
        for p in &curve.points {
            let b = batch.points.iter().find(|b| b.m == p.m).expect("same factors");
            assert!((p.dev - b.dev).abs() <= 1e-9 * b.dev, "m {}", p.m);
            assert!((p.ci_high - b.ci_high).abs() <= 1e-9 * b.ci_high, "m {}", p.m);
        }
    }
}
