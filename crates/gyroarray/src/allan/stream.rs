//! A streaming OADEV accumulator: octave averaging factors up to a bound, memory O(m_max),
//! samples pushed one at a time, for inputs of any length (stdin, huge files).
//!
//! It keeps the integrated rate of the last 2 m_max samples in a ring, as a double-double
//! (hi + lo, Knuth's two-sum), so the second differences stay exact to the last bits however
//! far the integral wanders (the batch path removes the mean first instead; the stream cannot
//! know it, and the mean cancels in second differences anyway). Noise typing uses the first
//! [`MAX_ID_POINTS`] block averages of each factor, as the batch path does, so the curve, its
//! degrees of freedom and its intervals are the batch path's numbers (to rounding).

use super::confidence::{MAX_ID_POINTS, NoiseId, noise_id};
use super::{AllanPlan, Curve, Deviation, Point, TauMax, Taus};
use crate::error::ConfigError;

/// Streaming overlapping Allan deviation of one channel.
#[derive(Debug, Clone)]
pub struct StreamingOadev {
    ms: Vec<usize>,
    cap: usize,
    ring_hi: Vec<f64>,
    ring_lo: Vec<f64>,
    /// Samples pushed.
    k: usize,
    hi: f64,
    lo: f64,
    offset: Option<f64>,
    sums: Vec<f64>,
    /// Per factor: the running block sum and the integrated values at block starts (for
    /// the first MAX_ID_POINTS blocks), from which block averages come.
    block_start: Vec<Vec<f64>>,
    ci_level: f64,
    /// Samples pushed but not yet integrated.
    pending: Vec<f64>,
}

/// Samples buffered before a flush.
const PUSH_BLOCK: usize = 4096;

#[inline]
fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let bb = s - a;
    (s, (a - (s - bb)) + (b - bb))
}

impl StreamingOadev {
    /// Octave factors 1, 2, 4, ... up to `m_max` (memory: 4 m_max pairs of f64, and
    /// up to 2^17 block values per factor for the noise typing). The sample rate is given to
    /// [`StreamingOadev::curve`], so a stream whose rate is known only at its end works too.
    pub fn new(m_max: usize) -> Result<Self, ConfigError> {
        if m_max == 0 || m_max > 1 << 30 {
            return Err(ConfigError::invalid(
                "tau_max",
                format!("the largest averaging factor must be 1..=2^30, got {m_max}"),
            ));
        }
        let ms: Vec<usize> = (0..31).map(|j| 1usize << j).take_while(|&m| m <= m_max).collect();
        // A power of two >= 2 m_max + 1 + one block, so that ring positions are masks, not
        // divisions, and a block never overwrites a value its own differences still read.
        let cap = (2 * ms[ms.len() - 1] + 1 + PUSH_BLOCK).next_power_of_two();
        Ok(Self {
            cap,
            ring_hi: vec![0.0; cap],
            ring_lo: vec![0.0; cap],
            k: 0,
            hi: 0.0,
            lo: 0.0,
            offset: None,
            sums: vec![0.0; ms.len()],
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

    /// Integrates the pending samples into the ring, then runs each factor's second
    /// differences over the whole block (one sequential sweep per factor instead of 19
    /// scattered ring reads per sample). Sums accumulate in sample order, as one at a time.
    fn flush(&mut self) {
        let k0 = self.k;
        let mask = self.cap - 1;
        for i in 0..self.pending.len() {
            let y = self.pending[i];
            let off = *self.offset.get_or_insert(y);
            let (s, e) = two_sum(self.hi, y - off);
            let (hi, lo) = two_sum(s, self.lo + e);
            self.hi = hi;
            self.lo = lo;
            self.k += 1;
            let k = self.k; // index of the newest integrated value u_k
            self.ring_hi[k & mask] = hi;
            self.ring_lo[k & mask] = lo;
            // Block boundaries: the factors dividing k (powers of two: stop at the first that does not).
            for (j, &m) in self.ms.iter().enumerate() {
                if k & (m - 1) != 0 {
                    break;
                }
                if self.block_start[j].len() <= MAX_ID_POINTS {
                    self.block_start[j].push(hi + lo);
                }
            }
        }
        self.pending.clear();
        for (j, &m) in self.ms.iter().enumerate() {
            let first = (k0 + 1).max(2 * m);
            let mut sum = self.sums[j];
            for k in first..=self.k {
                let (c, a, b) = (k & mask, (k - m) & mask, (k - 2 * m) & mask);
                // Differences of neighbours first: they are exact while the integral is large.
                let (h, ha, hb) = (self.ring_hi[c], self.ring_hi[a], self.ring_hi[b]);
                let (l, la, lb) = (self.ring_lo[c], self.ring_lo[a], self.ring_lo[b]);
                let d = ((h - ha) - (ha - hb)) + ((l - la) - (la - lb));
                sum += d * d;
            }
            self.sums[j] = sum;
        }
    }

    /// The curve so far, with the batch path's noise typing, degrees of freedom and intervals
    /// (points with fewer than two terms are left out).
    pub fn curve(&mut self, rate_hz: f64) -> Result<Curve, ConfigError> {
        self.flush();
        let plan = AllanPlan::new(self.k, rate_hz, &Taus::Factors(vec![1]), Deviation::Oadev, TauMax::Full)
            .and_then(|p| p.with_ci_level(self.ci_level))?;
        let mut points = Vec::new();
        for (j, &m) in self.ms.iter().enumerate() {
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
                dev: (self.sums[j] / (2.0 * mf * mf * n as f64)).sqrt(),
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
