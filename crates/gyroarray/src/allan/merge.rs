//! A mergeable overlapping Allan deviation accumulator: the data of one series in chunks,
//! each chunk's accumulator built anywhere (another thread, process or machine), merged in
//! order into the accumulator of the whole, exactly.
//!
//! For rate samples y and factor m, OADEV^2(m) = sum_i d_i^2 / (2 m^2 n_m), where d_i is the
//! sum of the m samples from i + m less the sum of the m from i, over every window of 2 m
//! samples (n_m = N - 2m + 1 of them). An accumulator keeps, per octave factor up to m_max,
//! the sum of d_i^2 over the windows inside its data and their count, and the first and the
//! last 2 m_max - 1 samples. Merging A with the data after it, B, adds B's sums and the
//! windows that straddle the boundary, computed from A's last samples and B's first: the
//! merged sums are the whole series' (to rounding), the counts exactly. Memory is O(m_max),
//! whatever the length.
//!
//! Window sums come from double-double prefix sums (Knuth's two-sum) of the samples less an
//! offset, so a large mean costs no digits; the sums of squares are compensated (Neumaier).

use super::Deviation;
use crate::error::ConfigError;
use serde::{Deserialize, Serialize};

/// Samples gathered before they are folded in (small pushes cost no re-scan of the edge).
const FOLD_BLOCK: usize = 1 << 14;

/// Samples an accumulator of largest factor `m_max` folds in at a time: a quarter of an edge
/// (so that the tail is moved once per fold), at least [`FOLD_BLOCK`].
pub(super) fn fold_len(m_max: usize) -> usize {
    FOLD_BLOCK.max((2 * m_max - 1) / 4)
}

/// The largest averaging factor an accumulator accepts.
pub const MAX_MERGE_M: usize = 1 << 26;

/// The octave factors 1, 2, 4, ... up to `m_max`, which must be 1..=[`MAX_MERGE_M`] (else
/// an error about the parameter `field`).
pub(super) fn octave_factors(m_max: usize, field: &'static str) -> Result<Vec<usize>, ConfigError> {
    if m_max == 0 || m_max > MAX_MERGE_M {
        return Err(ConfigError::invalid(
            field,
            format!("the largest averaging factor must be 1..={MAX_MERGE_M}, got {m_max}"),
        ));
    }
    Ok((0..usize::BITS).map(|j| 1usize << j).take_while(|&m| m <= m_max).collect())
}

/// Overlapping Allan deviation of one series at octave factors, mergeable (see the module
/// docs). Serializable (serde), so that a chunk's accumulator can travel.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OadevAccumulator {
    /// Octave factors 1, 2, 4, ... <= m_max.
    ms: Vec<usize>,
    /// Samples folded in.
    n: u64,
    /// The first min(n, edge) samples.
    head: Vec<f64>,
    /// The last min(n, edge) samples.
    tail: Vec<f64>,
    /// Per factor: the compensated sum of d_i^2 (value, correction) and the window count.
    sums: Vec<(f64, f64)>,
    counts: Vec<u64>,
    /// Samples pushed, not folded in yet.
    pending: Vec<f64>,
    /// The prefix sums of `tail`, kept from fold to fold (derived: not serialized).
    #[serde(skip)]
    cache: TailPrefix,
}

/// The double-double prefix sums of an accumulator's tail less `base` (tail.len() + 1 values
/// when valid), continued over the pending samples at each fold instead of recomputed over
/// the tail. Derived state: empty after deserializing or merging, rebuilt at the next fold;
/// equal to any other, so that it never makes two accumulators of the same data differ.
#[derive(Debug, Clone, Default)]
struct TailPrefix {
    base: f64,
    hi: Vec<f64>,
    lo: Vec<f64>,
}

impl PartialEq for TailPrefix {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

/// Knuth's two-sum: a + b as (the rounded sum, its rounding error).
#[inline]
pub(super) fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let bb = s - a;
    (s, (a - (s - bb)) + (b - bb))
}

/// Neumaier's compensated addition of `x` to (sum, correction).
#[inline]
pub(super) fn add(acc: &mut (f64, f64), x: f64) {
    let t = acc.0 + x;
    if acc.0.abs() >= x.abs() {
        acc.1 += (acc.0 - t) + x;
    } else {
        acc.1 += (x - t) + acc.0;
    }
    acc.0 = t;
}

/// Appends to (hi, lo) the double-double prefix sums of `y` less `base`, continuing from
/// their last values (from zero when they are empty, which it pushes first).
fn extend_prefix(y: &[f64], base: f64, hi: &mut Vec<f64>, lo: &mut Vec<f64>) {
    if hi.is_empty() {
        hi.push(0.0);
        lo.push(0.0);
    }
    let (mut h, mut l) = (hi[hi.len() - 1], lo[lo.len() - 1]);
    hi.reserve(y.len());
    lo.reserve(y.len());
    for &v in y {
        let (s, e) = two_sum(h, v - base);
        (h, l) = two_sum(s, l + e);
        hi.push(h);
        lo.push(l);
    }
}

/// Double-double prefix sums of `y` less its first value: p[k] = sum of y[..k] - k y[0].
fn prefix(y: &[f64], hi: &mut Vec<f64>, lo: &mut Vec<f64>) {
    hi.clear();
    lo.clear();
    extend_prefix(y, y.first().copied().unwrap_or(0.0), hi, lo);
}

/// The squared second difference of one window from the double-double prefix sums at its
/// start, middle and end: d = (window from i + m) - (window from i), each window sum rounded
/// once, from (hi, lo).
#[inline(always)]
pub(super) fn term(h0: f64, h1: f64, h2: f64, l0: f64, l1: f64, l2: f64) -> f64 {
    let d = ((h2 - h1) + (l2 - l1)) - ((h1 - h0) + (l1 - l0));
    d * d
}

/// Adds the terms of the windows whose prefix sums are `h` and `l` (at start, middle, end;
/// equal lengths) to eight lanes, eight at a time: term k to lane k % 8 for every k below
/// the returned count, a multiple of eight (the rest is the caller's, in order).
#[inline]
pub(super) fn add_lanes<'a>(h: [&'a [f64]; 3], l: [&'a [f64]; 3], lanes: &mut [f64; 8]) -> usize {
    let chunks = |v: &'a [f64]| v.chunks_exact(8);
    let (c0, c1, c2, d0, d1, d2) = (chunks(h[0]), chunks(h[1]), chunks(h[2]), chunks(l[0]), chunks(l[1]), chunks(l[2]));
    let done = h[0].len() / 8 * 8;
    for (((((a0, a1), a2), b0), b1), b2) in c0.zip(c1).zip(c2).zip(d0).zip(d1).zip(d2) {
        for k in 0..8 {
            lanes[k] += term(a0[k], a1[k], a2[k], b0[k], b1[k], b2[k]);
        }
    }
    done
}

impl OadevAccumulator {
    /// An empty accumulator of octave factors 1, 2, 4, ... up to `m_max` samples.
    pub fn new(m_max: usize) -> Result<Self, ConfigError> {
        let ms = octave_factors(m_max, "m_max")?;
        let k = ms.len();
        Ok(Self {
            ms,
            n: 0,
            head: Vec::new(),
            tail: Vec::new(),
            sums: vec![(0.0, 0.0); k],
            counts: vec![0; k],
            pending: Vec::new(),
            cache: TailPrefix::default(),
        })
    }

    /// The largest factor.
    pub fn m_max(&self) -> usize {
        self.ms[self.ms.len() - 1]
    }

    /// Samples an edge keeps: 2 m_max - 1, the most a straddling window reads on one side.
    fn edge(&self) -> usize {
        2 * self.m_max() - 1
    }

    /// Samples pushed so far.
    pub fn samples(&self) -> u64 {
        self.n + self.pending.len() as u64
    }

    /// Adds rate samples (any unit; the deviations come out in it). Non-finite samples are
    /// the caller's to reject: they make every deviation whose windows hold them NaN.
    pub fn push(&mut self, chunk: &[f64]) {
        self.pending.extend_from_slice(chunk);
        // A quarter of an edge at a time: the tail is moved once per fold, and the kept
        // prefix needs no recomputing, so small folds cost little and keep memory down.
        if self.pending.len() >= fold_len(self.m_max()) {
            self.fold();
        }
    }

    /// Folds the pending samples in: the windows that end among them, computed over the
    /// kept tail and them.
    fn fold(&mut self) {
        if self.pending.is_empty() {
            return;
        }
        let pending = std::mem::take(&mut self.pending);
        let edge = self.edge();
        let old = self.tail.len();
        let c = &mut self.cache;
        if c.hi.len() != old + 1 {
            c.base = self.tail.first().or(pending.first()).copied().unwrap_or(0.0);
            c.hi.clear();
            c.lo.clear();
            extend_prefix(&self.tail, c.base, &mut c.hi, &mut c.lo);
        }
        extend_prefix(&pending, c.base, &mut c.hi, &mut c.lo);
        Self::windows(&self.ms, &c.hi, &c.lo, old, usize::MAX, &mut self.sums, &mut self.counts);
        if self.head.len() < edge {
            let want = edge - self.head.len();
            self.head.extend_from_slice(&pending[..want.min(pending.len())]);
        }
        self.n += pending.len() as u64;
        self.tail.extend_from_slice(&pending);
        let cut = self.tail.len() - self.tail.len().min(edge);
        self.tail.drain(..cut);
        c.hi.drain(..cut);
        c.lo.drain(..cut);
        self.pending = pending;
        self.pending.clear();
    }

    /// Adds, per factor, the windows over the samples whose prefix sums are (hi, lo) that end
    /// at or after sample `from` (the ones before were counted already) and start before
    /// `until` (the ones after are counted elsewhere).
    fn windows<'a>(
        ms: &[usize],
        hi: &'a [f64],
        lo: &'a [f64],
        from: usize,
        until: usize,
        sums: &mut [(f64, f64)],
        counts: &mut [u64],
    ) {
        let len = hi.len() - 1;
        for (j, &m) in ms.iter().enumerate() {
            if len < 2 * m {
                break;
            }
            // Window i covers samples i .. i + 2m - 1; it is new when i + 2m - 1 >= from.
            let first = (from + 1).saturating_sub(2 * m);
            let last = (len - 2 * m).min(until.saturating_sub(1));
            if until == 0 || first > last {
                continue;
            }
            let count = last + 1 - first;
            let at = |v: &'a [f64], shift: usize| &v[first + shift..first + shift + count];
            let (h, l) = ([at(hi, 0), at(hi, m), at(hi, 2 * m)], [at(lo, 0), at(lo, m), at(lo, 2 * m)]);
            let mut lanes = [0.0f64; 8];
            let rest = add_lanes(h, l, &mut lanes);
            let mut total: f64 = lanes.iter().sum();
            for k in rest..count {
                total += term(h[0][k], h[1][k], h[2][k], l[0][k], l[1][k], l[2][k]);
            }
            add(&mut sums[j], total);
            counts[j] += count as u64;
        }
    }

    /// Appends the accumulator of the data that follows this one's: afterwards this one is
    /// the accumulator of both, as if every sample had been pushed into it. The two must have
    /// the same factors.
    pub fn merge(&mut self, mut later: OadevAccumulator) -> Result<(), ConfigError> {
        if later.ms != self.ms {
            return Err(ConfigError::invalid(
                "merge",
                format!("the accumulators differ in their factors (m_max {} and {})", self.m_max(), later.m_max()),
            ));
        }
        self.fold();
        later.fold();
        let edge = self.edge();
        // The windows that start in this data and end in the later one's.
        let mut joint = self.tail.clone();
        let from = joint.len();
        joint.extend_from_slice(&later.head);
        let (mut hi, mut lo) = (Vec::new(), Vec::new());
        prefix(&joint, &mut hi, &mut lo);
        let mut straddle_sums = vec![(0.0, 0.0); self.ms.len()];
        let mut straddle_counts = vec![0u64; self.ms.len()];
        // Windows that start in the later data are its own, counted in its sums.
        Self::windows(&self.ms, &hi, &lo, from, from, &mut straddle_sums, &mut straddle_counts);
        for j in 0..self.ms.len() {
            add(&mut self.sums[j], straddle_sums[j].0 + straddle_sums[j].1);
            add(&mut self.sums[j], later.sums[j].0 + later.sums[j].1);
            self.counts[j] += straddle_counts[j] + later.counts[j];
        }
        if self.head.len() < edge {
            let want = edge - self.head.len();
            self.head.extend_from_slice(&later.head[..want.min(later.head.len())]);
        }
        let mut tail = std::mem::take(&mut self.tail);
        tail.extend_from_slice(&later.tail);
        let keep = tail.len().min(edge);
        tail.drain(..tail.len() - keep);
        self.tail = tail;
        self.cache = TailPrefix::default();
        self.n += later.n;
        Ok(())
    }

    /// The deviations at sample rate `rate_hz`: for each factor with at least one window,
    /// (tau s, oadev, number of windows).
    pub fn result(&mut self, rate_hz: f64) -> Vec<(f64, f64, u64)> {
        self.fold();
        self.ms
            .iter()
            .zip(self.sums.iter().zip(&self.counts))
            .filter(|(_, (_, c))| **c > 0)
            .map(|(&m, (s, &c))| {
                let m2 = (m * m) as f64;
                (m as f64 / rate_hz, ((s.0 + s.1) / (2.0 * m2 * c as f64)).sqrt(), c)
            })
            .collect()
    }

    /// The deviation this accumulator computes.
    pub fn deviation(&self) -> Deviation {
        Deviation::Oadev
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::allan::{AllanPlan, TauMax, Taus};
    use crate::rng::Stream;

    /// White noise with a large mean and a random walk, `n` samples.
    fn series(n: usize, seed: u64) -> Vec<f64> {
        let mut rng = Stream::new(seed, 0, 0);
        let mut walk = 0.0;
        (0..n)
            .map(|_| {
                walk += 0.001 * rng.normal();
                250.0 + walk + 0.3 * rng.normal()
            })
            .collect()
    }

    /// Cut points splitting `n` samples into `k` random chunks (some shorter than an edge).
    fn cuts(n: usize, k: usize, seed: u64) -> Vec<usize> {
        let mut rng = Stream::new(seed, 1, 0);
        let mut c: Vec<usize> = (0..k - 1).map(|_| (rng.next_u64() % n as u64) as usize).collect();
        c.push(0);
        c.push(n);
        c.sort_unstable();
        c
    }

    #[test]
    fn many_folds_and_pushes_after_a_merge_equal_the_whole_series() {
        // Many folds with the kept prefix continued, then pushes into a merged accumulator
        // (whose prefix is rebuilt from its tail).
        let y = series(120_000, 31);
        for m_max in [64, 1 << 12, 1 << 15] {
            let mut whole = OadevAccumulator::new(m_max).unwrap();
            whole.push(&y);
            let mut acc = OadevAccumulator::new(m_max).unwrap();
            for piece in y[..70_000].chunks(1_000) {
                acc.push(piece);
            }
            let mut later = OadevAccumulator::new(m_max).unwrap();
            later.push(&y[70_000..90_000]);
            acc.merge(later).unwrap();
            for piece in y[90_000..].chunks(3_333) {
                acc.push(piece);
            }
            let (got, want) = (acc.result(100.0), whole.result(100.0));
            assert_eq!(got.len(), want.len());
            for (g, w) in got.iter().zip(&want) {
                assert_eq!((g.0, g.2), (w.0, w.2), "m_max {m_max}: tau and count");
                assert!((g.1 / w.1 - 1.0).abs() < 1e-12, "m_max {m_max}: {} vs {}", g.1, w.1);
            }
        }
    }

    #[test]
    fn chunks_merged_in_order_equal_the_whole_series_and_the_batch_engine() {
        for seed in 0..6u64 {
            let n = 20_000 + 3_000 * seed as usize;
            let y = series(n, seed);
            let m_max = 1 << 10;
            let mut whole = OadevAccumulator::new(m_max).unwrap();
            whole.push(&y);
            let want = whole.result(100.0);
            // Chunks of random sizes, merged left to right and as a tree.
            let c = cuts(n, 2 + seed as usize * 3, seed);
            let parts: Vec<OadevAccumulator> = c
                .windows(2)
                .map(|w| {
                    let mut a = OadevAccumulator::new(m_max).unwrap();
                    // Pushed in pieces, as a stream would.
                    for piece in y[w[0]..w[1]].chunks(777) {
                        a.push(piece);
                    }
                    a
                })
                .collect();
            let mut left = OadevAccumulator::new(m_max).unwrap();
            for p in parts.clone() {
                left.merge(p).unwrap();
            }
            let mut level = parts;
            while level.len() > 1 {
                level = level
                    .chunks(2)
                    .map(|pair| {
                        let mut a = pair[0].clone();
                        if let Some(b) = pair.get(1) {
                            a.merge(b.clone()).unwrap();
                        }
                        a
                    })
                    .collect();
            }
            for got in [left.result(100.0), level[0].result(100.0)] {
                assert_eq!(got.len(), want.len());
                for (g, w) in got.iter().zip(&want) {
                    assert_eq!((g.0, g.2), (w.0, w.2), "seed {seed}: tau and count");
                    assert!((g.1 / w.1 - 1.0).abs() < 1e-12, "seed {seed}: {} vs {}", g.1, w.1);
                }
            }
            // The batch engine's OADEV at the same factors.
            let plan = AllanPlan::new(n, 100.0, &Taus::Octave, Deviation::Oadev, TauMax::Full).unwrap();
            let curve = plan.compute(&y).unwrap();
            for p in &curve.points {
                if let Some(w) = want.iter().find(|w| (w.0 - p.tau_s).abs() < 1e-12) {
                    assert_eq!(w.2 as usize, p.n, "seed {seed}: m {}", p.m);
                    assert!((w.1 / p.dev - 1.0).abs() < 1e-9, "seed {seed} m {}: {} vs {}", p.m, w.1, p.dev);
                }
            }
            assert_eq!(want.len(), 11);
        }
    }

    #[test]
    fn short_and_empty_pieces_and_bad_merges() {
        let y = series(50, 9);
        let mut whole = OadevAccumulator::new(64).unwrap();
        whole.push(&y);
        let mut acc = OadevAccumulator::new(64).unwrap();
        for v in &y {
            let mut one = OadevAccumulator::new(64).unwrap();
            one.push(&[*v]);
            acc.merge(one).unwrap();
            acc.merge(OadevAccumulator::new(64).unwrap()).unwrap();
        }
        assert_eq!(acc.samples(), 50);
        let (a, b) = (acc.result(1.0), whole.result(1.0));
        assert_eq!(a.len(), b.len());
        assert!(a.iter().zip(&b).all(|(x, y)| x.2 == y.2 && (x.1 / y.1 - 1.0).abs() < 1e-12));
        // m = 32 needs 64 samples: the 50 give factors 1..16.
        assert_eq!(b.last().map(|p| p.0), Some(16.0));
        assert!(OadevAccumulator::new(64).unwrap().merge(OadevAccumulator::new(32).unwrap()).is_err());
        assert!(OadevAccumulator::new(0).is_err());
        assert!(OadevAccumulator::new(16).unwrap().result(1.0).is_empty());
        // It travels: serialized and back, it merges the same.
        let text = serde_json::to_string(&acc).unwrap();
        let back: OadevAccumulator = serde_json::from_str(&text).unwrap();
        assert_eq!(back, acc);
    }
}
