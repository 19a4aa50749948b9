//! A streaming OADEV accumulator: octave averaging factors up to a bound, memory O(m_max),
//! samples pushed one at a time, for inputs of any length (stdin, huge files).
//!
//! The sums are those of the mergeable [`OadevAccumulator`] (double-double prefix sums of the
//! rates less their first value, so the second differences keep their last bits however far
//! the integral wanders; compensated sums of squares), kept leaner since nothing is merged:
//! no first or last samples, only a ring of the last 2 m_max + one fold of prefix sums (the
//! oldest a window ending among the newest samples reads), and the windows counted one fold
//! at a time, term for term as that accumulator counts them, so the sums are its bits.
//!
//! The noise typing reads the same prefix sums: the integral at the starts of the first
//! [`MAX_ID_POINTS`] blocks of each factor, whose differences are the block averages the
//! batch path types the noise with, so the curve, its degrees of freedom and its intervals
//! are the batch path's numbers (to rounding).
//!
//! Memory, per channel: 16 bytes per ring slot (2 m_max + a fold of m_max / 2: 10.5 MB at
//! the CLI's default m_max = 2^18), and the block starts, about half of 8 bytes x 2^17 per
//! factor: the start of block i of factor 2^j is also the start of block i / 2 of factor
//! 2^(j + 1) when i is even, so each factor keeps only its odd blocks (the largest keeps
//! all).
//!
//! [`OadevAccumulator`]: super::OadevAccumulator

use super::confidence::{MAX_ID_POINTS, NoiseId, noise_id};
use super::merge::{add, add_lanes, fold_len, octave_factors, term, two_sum};
use super::{AllanPlan, Curve, Deviation, Point, TauMax, Taus};
use crate::error::ConfigError;

/// Samples pushed before they are integrated.
const PUSH: usize = 4096;

/// Streaming overlapping Allan deviation of one channel.
#[derive(Debug, Clone)]
pub struct StreamingOadev {
    /// Octave factors 1, 2, 4, ... <= m_max.
    ms: Vec<usize>,
    /// Samples integrated (so prefix sums P[0..=k] exist).
    k: usize,
    /// Samples whose windows are counted (a multiple of `fold`, until the curve is asked).
    done: usize,
    /// Samples whose windows are counted at a time: the mergeable accumulator's fold, in
    /// whole pushes of [`PUSH`].
    fold: usize,
    /// The first sample, which every prefix sum is taken less of.
    offset: Option<f64>,
    /// Ring of the double-double prefix sums: `P[g]` at slot `g % ring` (grown up to `ring`).
    hi: Vec<f64>,
    lo: Vec<f64>,
    ring: usize,
    /// Per factor: the compensated sum of the squared second differences and their count.
    sums: Vec<(f64, f64)>,
    counts: Vec<u64>,
    /// Per factor but the largest: the integral at its odd block starts 1, 3, 5, ... (the
    /// even ones are a larger factor's), for the first MAX_ID_POINTS blocks.
    odd: Vec<Vec<f64>>,
    /// The largest factor: the integral at each of its block starts 0, 1, 2, ...
    last: Vec<f64>,
    ci_level: f64,
    /// Samples pushed but not yet folded in.
    pending: Vec<f64>,
}

impl StreamingOadev {
    /// Octave factors 1, 2, 4, ... up to `m_max` (memory: see the module docs). The sample
    /// rate is given to [`StreamingOadev::curve`], so a stream whose rate is known only at
    /// its end works too.
    pub fn new(m_max: usize) -> Result<Self, ConfigError> {
        let ms = octave_factors(m_max, "tau_max")?;
        let top = ms[ms.len() - 1];
        let fold = fold_len(top).div_ceil(PUSH) * PUSH;
        Ok(Self {
            k: 0,
            done: 0,
            fold,
            offset: None,
            hi: vec![0.0],
            lo: vec![0.0],
            ring: 2 * top + fold,
            sums: vec![(0.0, 0.0); ms.len()],
            counts: vec![0; ms.len()],
            odd: vec![Vec::new(); ms.len() - 1],
            last: vec![0.0],
            ms,
            ci_level: super::ONE_SIGMA,
            pending: Vec::with_capacity(PUSH),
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
        if self.pending.len() == PUSH {
            self.flush();
        }
    }

    /// Folds the pending samples in: their prefix sums into the ring, the noise typing's
    /// block starts, and the windows that end among them.
    fn flush(&mut self) {
        if self.pending.is_empty() {
            return;
        }
        let from = self.k;
        let top = self.ms.len() - 1;
        let (mut h, mut l) = (self.hi[from % self.ring], self.lo[from % self.ring]);
        let off = *self.offset.get_or_insert(self.pending[0]);
        for &y in &self.pending {
            let (s, e) = two_sum(h, y - off);
            (h, l) = two_sum(s, l + e);
            self.k += 1;
            let g = self.k;
            let slot = g % self.ring;
            if slot == self.hi.len() {
                if slot == self.hi.capacity() {
                    // Doubling, but never past the ring.
                    let more = slot.max(PUSH).min(self.ring - slot);
                    self.hi.reserve_exact(more);
                    self.lo.reserve_exact(more);
                }
                self.hi.push(h);
                self.lo.push(l);
            } else {
                self.hi[slot] = h;
                self.lo[slot] = l;
            }
            // Block starts: g starts block g >> j of every factor 2^j dividing it; it is kept
            // by the factor where that index is odd, or by the largest.
            let v = (g.trailing_zeros() as usize).min(top);
            if g >> v <= MAX_ID_POINTS {
                if v < top {
                    self.odd[v].push(h + l);
                } else {
                    self.last.push(h + l);
                }
            }
        }
        self.pending.clear();
        if self.k - self.done >= self.fold {
            self.windows(self.done);
            self.done = self.k;
        }
    }

    /// Integrates the pending samples and counts every window.
    fn finish(&mut self) {
        self.flush();
        if self.k > self.done {
            self.windows(self.done);
            self.done = self.k;
        }
    }

    /// Adds, per factor, the windows that end after prefix sum `from` (the ones before were
    /// counted already): window i reads `P[i]`, `P[i + m]` and `P[i + 2m]`, each in the ring.
    /// The terms are added as [`super::OadevAccumulator`] adds those of a fold, so that the sums are
    /// its bits: term t to lane t % 8 for the whole eights, the lanes summed, then the rest.
    fn windows(&mut self, from: usize) {
        let len = self.k;
        let ring = self.ring;
        let (hs, ls) = (&self.hi, &self.lo);
        let slot = |i: usize| i % ring;
        for (j, &m) in self.ms.iter().enumerate() {
            if len < 2 * m {
                break;
            }
            let first = (from + 1).saturating_sub(2 * m);
            let count = len - 2 * m + 1 - first;
            let one = |t: usize| {
                let i = first + t;
                let (a, b, c) = (slot(i), slot(i + m), slot(i + 2 * m));
                term(hs[a], hs[b], hs[c], ls[a], ls[b], ls[c])
            };
            let whole = count / 8 * 8;
            let mut lanes = [0.0f64; 8];
            let mut t = 0;
            // In pieces along which none of the three reads wraps around the ring.
            while t < whole {
                let i = first + t;
                let s = [slot(i), slot(i + m), slot(i + 2 * m)];
                let n = (whole - t).min(ring - s[0]).min(ring - s[1]).min(ring - s[2]);
                let mut q = 0;
                while q < n && (t + q) % 8 != 0 {
                    lanes[(t + q) % 8] += one(t + q);
                    q += 1;
                }
                let body = (n - q) / 8 * 8;
                let h = [&hs[s[0] + q..][..body], &hs[s[1] + q..][..body], &hs[s[2] + q..][..body]];
                let l = [&ls[s[0] + q..][..body], &ls[s[1] + q..][..body], &ls[s[2] + q..][..body]];
                q += add_lanes(h, l, &mut lanes);
                while q < n {
                    lanes[(t + q) % 8] += one(t + q);
                    q += 1;
                }
                t += n;
            }
            let mut total: f64 = lanes.iter().sum();
            for t in whole..count {
                total += one(t);
            }
            add(&mut self.sums[j], total);
            self.counts[j] += count as u64;
        }
    }

    /// The integral at the starts of the first blocks of factor 2^j, 0 first (at most
    /// MAX_ID_POINTS + 1 of them), from where each is kept.
    fn block_starts(&self, j: usize) -> Vec<f64> {
        let top = self.ms.len() - 1;
        let count = (self.k >> j).min(MAX_ID_POINTS) + 1;
        (0..count)
            .map(|i| {
                if i == 0 {
                    return 0.0;
                }
                let v = (i.trailing_zeros() as usize).min(top - j);
                if j + v < top { self.odd[j + v][((i >> v) - 1) / 2] } else { self.last[i >> v] }
            })
            .collect()
    }

    /// The curve so far, with the batch path's noise typing, degrees of freedom and intervals
    /// (points with fewer than two terms are left out).
    pub fn curve(&mut self, rate_hz: f64) -> Result<Curve, ConfigError> {
        self.finish();
        let plan = AllanPlan::new(self.k, rate_hz, &Taus::Factors(vec![1]), Deviation::Oadev, TauMax::Full)
            .and_then(|p| p.with_ci_level(self.ci_level))?;
        let mut points = Vec::new();
        for (j, &m) in self.ms.iter().enumerate() {
            let n = Deviation::Oadev.terms(self.k, m);
            if n < 2 {
                break;
            }
            let (s, c) = (self.sums[j], self.counts[j] as f64);
            let mf = m as f64;
            let dev = ((s.0 + s.1) / (2.0 * mf * mf * c)).sqrt();
            let id: Option<NoiseId> = noise_id(&self.block_starts(j), 1, Deviation::Oadev.id_dmax());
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
    use crate::allan::OadevAccumulator;
    use crate::rng::Stream;

    /// White noise far from zero mean, with a random walk.
    fn series(n: usize, seed: u64) -> Vec<f64> {
        let mut rng = Stream::new(seed, 0, 0);
        let mut walk = 0.0;
        (0..n)
            .map(|_| {
                walk += 1e-3 * rng.normal();
                120.0 + walk + 0.2 * rng.normal()
            })
            .collect()
    }

    #[test]
    fn its_sums_are_the_mergeable_accumulators_bits_and_the_batch_engines_numbers() {
        let rate = 100.0;
        // Small bounds wrap the ring many times; lengths off the fold size end mid-fold.
        for (seed, (n, m_max)) in
            [(50_000, 1 << 10), (30_001, 1 << 4), (9_000, 1 << 12), (70_123, 1)].into_iter().enumerate()
        {
            let y = series(n, 41 + seed as u64);
            let mut st = StreamingOadev::new(m_max).expect("valid");
            let mut acc = OadevAccumulator::new(m_max).expect("valid");
            // A curve asked midway (which counts the windows so far) changes nothing after it.
            let half = n / 2;
            for &v in &y[..half] {
                st.push(v);
            }
            st.curve(rate).expect("points");
            for &v in &y[half..] {
                st.push(v);
            }
            // In pushes of PUSH, as a stream of them reaches it: its folds are then the stream's.
            for c in y[..half].chunks(PUSH) {
                acc.push(c);
            }
            acc.result(rate);
            for c in y[half..].chunks(PUSH) {
                acc.push(c);
            }
            assert_eq!(st.samples(), n);
            let curve = st.curve(rate).expect("points");
            let devs = acc.result(rate);
            assert!(st.hi.len() <= st.ring && st.hi.capacity() <= st.ring, "the ring grows no further");
            for (p, d) in curve.points.iter().zip(&devs) {
                assert_eq!(p.n as u64, d.2, "m {}", p.m);
                assert_eq!(p.dev.to_bits(), d.1.to_bits(), "m {}: {} vs {}", p.m, p.dev, d.1);
            }
            let plan = AllanPlan::new(n, rate, &Taus::Octave, Deviation::Oadev, TauMax::Full).expect("plan");
            let batch = plan.compute(&y).expect("curve");
            for p in &curve.points {
                let b = batch.points.iter().find(|b| b.m == p.m).expect("same factors");
                assert_eq!((p.n, p.alpha, p.alpha_identified), (b.n, b.alpha, b.alpha_identified), "m {}", p.m);
                assert!((p.dev - b.dev).abs() <= 1e-9 * b.dev, "m {}", p.m);
                assert!((p.ci_high - b.ci_high).abs() <= 1e-9 * b.ci_high, "m {}", p.m);
            }
        }
    }

    /// Random bounds, lengths and moments to ask for the curve: the mergeable accumulator's
    /// bits every time.
    #[test]
    fn random_streams_and_midway_curves_keep_the_accumulators_bits() {
        let mut rng = Stream::new(2026, 12, 24);
        for case in 0..16 {
            let m_max = 1usize << (rng.next_u64() % 13);
            let n = 3 + (rng.next_u64() % 60_000) as usize;
            let y = series(n, 100 + case);
            let asks: Vec<usize> = (0..(rng.next_u64() % 3)).map(|_| (rng.next_u64() % n as u64) as usize).collect();
            let mut st = StreamingOadev::new(m_max).expect("valid");
            let mut acc = OadevAccumulator::new(m_max).expect("valid");
            let mut from = 0;
            let mut bounds = asks.clone();
            bounds.sort_unstable();
            bounds.push(n);
            for &to in &bounds {
                for &v in &y[from..to] {
                    st.push(v);
                }
                for c in y[from..to].chunks(PUSH) {
                    acc.push(c);
                }
                from = to;
                let devs = acc.result(1.0);
                match st.curve(1.0) {
                    Ok(curve) => {
                        for (p, d) in curve.points.iter().zip(&devs) {
                            assert_eq!(p.dev.to_bits(), d.1.to_bits(), "case {case}: m_max {m_max}, n {to}, m {}", p.m);
                        }
                    }
                    Err(_) => assert!(to < 3, "case {case}: {to} samples give a point"),
                }
            }
        }
    }

    #[test]
    fn block_starts_are_the_integral_at_every_block_start() {
        let y = series(300_000, 7);
        for m_max in [1, 1 << 3, 1 << 9] {
            let mut st = StreamingOadev::new(m_max).expect("valid");
            for &v in &y {
                st.push(v);
            }
            st.flush();
            // The integral the same way: double-double, less the first sample.
            let (mut h, mut l) = (0.0, 0.0);
            let mut u = vec![0.0];
            for &v in &y {
                let (s, e) = two_sum(h, v - y[0]);
                (h, l) = two_sum(s, l + e);
                u.push(h + l);
            }
            for (j, &m) in st.ms.iter().enumerate() {
                let want: Vec<f64> = u.iter().step_by(m).take(MAX_ID_POINTS + 1).copied().collect();
                assert_eq!(st.block_starts(j), want, "m_max {m_max}, m {m}");
            }
        }
    }
}
