//! One level of the DWT and its inverse in PyWavelets' summation order, and the multilevel
//! [`Plan`] (`wavedec` / `waverec`).
//!
//! The sums: an output is `sum_j f[j] * x[i - j]` over the filter taps, `x` extended past
//! its ends by the mode. PyWavelets' C code adds the terms in tap order, except that for the
//! mirrored and periodic modes it first adds the terms that fall past the right end, in
//! increasing position; this code adds them in that same order (and computes the
//! antireflect extension by the same recurrence), so every value is the same double. Away
//! from the ends (all but about F outputs) the sums run over blocks of outputs, tap by tap,
//! which keeps each output's order and lets the compiler vectorise across outputs.

use super::{Mode, Wavelet, WaveletError, dwt_len, idwt_len, max_level};
use crate::ConfigError;

/// Outputs per block in the interior kernels (their accumulators stay in L1).
const BLOCK: usize = 256;

/// Whether PyWavelets adds the terms past the right end first (positions ascending).
fn right_first(mode: Mode) -> bool {
    !matches!(mode, Mode::Zero | Mode::Constant | Mode::Smooth)
}

/// The mode PyWavelets actually applies to a signal of `n` samples.
fn effective(mode: Mode, n: usize) -> Mode {
    match mode {
        // PyWavelets falls back to constant for smooth; for the mirrored modes one sample
        // has no mirror (PyWavelets would not terminate): constant is their limit.
        Mode::Smooth | Mode::Reflect | Mode::Antireflect if n < 2 => Mode::Constant,
        m => m,
    }
}

/// The extension of `x` (n >= 1): `left[m]` is the value at position -1-m, `right[m]` at
/// n+m, for m < len.
pub(crate) fn extend(x: &[f64], mode: Mode, len: usize, left: &mut Vec<f64>, right: &mut Vec<f64>) {
    let n = x.len();
    left.clear();
    right.clear();
    let (first, last) = (x[0], x[n - 1]);
    match effective(mode, n) {
        Mode::Zero => {
            left.resize(len, 0.0);
            right.resize(len, 0.0);
        }
        Mode::Constant => {
            left.resize(len, first);
            right.resize(len, last);
        }
        Mode::Symmetric => {
            left.extend((0..len).map(|m| m % (2 * n)).map(|r| if r < n { x[r] } else { x[2 * n - 1 - r] }));
            right.extend((0..len).map(|m| m % (2 * n)).map(|r| if r < n { x[n - 1 - r] } else { x[r - n] }));
        }
        Mode::Antisymmetric => {
            left.extend((0..len).map(|m| m % (2 * n)).map(|r| if r < n { -x[r] } else { x[2 * n - 1 - r] }));
            right.extend((0..len).map(|m| m % (2 * n)).map(|r| if r < n { -x[n - 1 - r] } else { x[r - n] }));
        }
        Mode::Reflect => {
            let p = 2 * n - 2;
            left.extend((0..len).map(|m| m % p).map(|r| if r < n - 1 { x[r + 1] } else { x[2 * n - 3 - r] }));
            right.extend((0..len).map(|m| m % p).map(|r| if r < n - 1 { x[n - 2 - r] } else { x[r + 2 - n] }));
        }
        Mode::Antireflect => {
            // PyWavelets' recurrence: each reflection starts from the last value of the one
            // before, so far values carry its rounding.
            let mut edge = first;
            while left.len() < len {
                let mut v = edge;
                for &xk in &x[1..] {
                    v = edge - (xk - first);
                    left.push(v);
                }
                edge = v;
                for k in 1..n {
                    v = edge + (x[n - 1 - k] - last);
                    left.push(v);
                }
                edge = v;
            }
            left.truncate(len);
            let mut edge = last;
            while right.len() < len {
                let mut v = edge;
                for k in 1..n {
                    v = edge - (x[n - 1 - k] - last);
                    right.push(v);
                }
                edge = v;
                for &xk in &x[1..] {
                    v = edge + (xk - first);
                    right.push(v);
                }
                edge = v;
            }
            right.truncate(len);
        }
        Mode::Smooth => {
            let (dl, dr) = (first - x[1], last - x[n - 2]);
            left.extend((0..len).map(|m| first + (m + 1) as f64 * dl));
            right.extend((0..len).map(|m| last + (m + 1) as f64 * dr));
        }
        Mode::Periodic => {
            left.extend((0..len).map(|m| x[n - 1 - m % n]));
            right.extend((0..len).map(|m| x[m % n]));
        }
        Mode::Periodization => {
            // Periodic over x with its last sample repeated when n is odd.
            let np = n + n % 2;
            let padded = |k: usize| if k < n { x[k] } else { last };
            left.extend((0..len).map(|m| padded(np - 1 - m % np)));
            right.extend((0..len).map(|m| padded((n + m) % np)));
        }
    }
}

/// `x` at position `p`, extended.
#[inline(always)]
fn at(x: &[f64], left: &[f64], right: &[f64], p: isize) -> f64 {
    if p < 0 {
        left[(-1 - p) as usize]
    } else if (p as usize) < x.len() {
        x[p as usize]
    } else {
        right[p as usize - x.len()]
    }
}

/// `sum_t f[t] * x[i - t * fstep]` in PyWavelets' order (a boundary output).
pub(crate) fn edge_sum(x: &[f64], left: &[f64], right: &[f64], f: &[f64], fstep: usize, mode: Mode, i: usize) -> f64 {
    let n = x.len();
    let mut sum = 0.0;
    let mut t0 = 0;
    if right_first(mode) && i >= n {
        let tmax = ((i - n) / fstep).min(f.len() - 1);
        for t in (0..=tmax).rev() {
            sum += f[t] * right[i - t * fstep - n];
        }
        t0 = tmax + 1;
    }
    for (t, &c) in f.iter().enumerate().skip(t0) {
        let p = i as isize - (t * fstep) as isize;
        if mode == Mode::Zero && (p < 0 || p >= n as isize) {
            continue;
        }
        sum += c * at(x, left, right, p);
    }
    sum
}

/// Buffers for one transform; made by [`Plan::scratch`], reused across runs.
#[derive(Debug, Clone, Default)]
pub struct Scratch {
    ping: Vec<f64>,
    pong: Vec<f64>,
    even: Vec<f64>,
    odd: Vec<f64>,
    left: Vec<f64>,
    right: Vec<f64>,
}

/// First full-convolution index of a level's outputs (PyWavelets: `step - 1`, or `F/2` in
/// periodization).
fn first_index(f: usize, mode: Mode) -> usize {
    if mode == Mode::Periodization { f / 2 } else { 1 }
}

/// One decomposition level: `ca`, `cd` (each `dwt_len(x.len())`) from `x`.
pub(crate) fn dwt_level(x: &[f64], w: &Wavelet, mode: Mode, ca: &mut [f64], cd: &mut [f64], s: &mut Scratch) {
    let (n, f) = (x.len(), w.len());
    let count = dwt_len(n, f, mode);
    debug_assert!(ca.len() == count && cd.len() == count);
    let mode = effective(mode, n);
    let i0 = first_index(f, mode);
    // Outputs o with every tap inside the signal: f - 1 <= i0 + 2o <= n - 1.
    let lo = if i0 >= f - 1 { 0 } else { (f - 1 - i0).div_ceil(2) }.min(count);
    let hi = if n > i0 { ((n - 1 - i0) / 2 + 1).min(count) } else { 0 }.max(lo);
    extend(x, mode, f, &mut s.left, &mut s.right);
    for o in (0..lo).chain(hi..count) {
        let i = i0 + 2 * o;
        ca[o] = edge_sum(x, &s.left, &s.right, w.dec_lo(), 1, mode, i);
        cd[o] = edge_sum(x, &s.left, &s.right, w.dec_hi(), 1, mode, i);
    }
    if hi - lo >= PARALLEL_OUTPUTS {
        // Long levels on every core: chunks of whole blocks, so each output is summed by the
        // same loop over the same block as in one pass (the same bits).
        use rayon::prelude::*;
        let q = i0 + 2 * lo;
        ca[lo..hi].par_chunks_mut(CHUNK).zip(cd[lo..hi].par_chunks_mut(CHUNK)).enumerate().for_each(|(i, (ca, cd))| {
            let (mut ev, mut od) = (vec![0.0; BLOCK + f], vec![0.0; BLOCK + f]);
            decimate(x, w.dec_lo(), w.dec_hi(), q + 2 * i * CHUNK, ca, cd, &mut ev, &mut od);
        });
    } else if hi > lo {
        s.even.resize(BLOCK + f, 0.0);
        s.odd.resize(BLOCK + f, 0.0);
        decimate(x, w.dec_lo(), w.dec_hi(), i0 + 2 * lo, &mut ca[lo..hi], &mut cd[lo..hi], &mut s.even, &mut s.odd);
    }
}

/// Levels with at least this many interior outputs are transformed on every core.
const PARALLEL_OUTPUTS: usize = 1 << 16;
/// Outputs per parallel task: whole blocks.
const CHUNK: usize = 128 * BLOCK;

crate::simd::multiversion! {
    /// Interior decomposition outputs: `ca[o] = sum_j lo[j] x[q + 2o - j]` (and `cd` with
    /// `hi`), taps in order; per block of outputs, the inputs split into even and odd samples
    /// (in L1) so that each tap is one unit-stride vector loop over the block.
    fn decimate(x: &[f64], lo: &[f64], hi: &[f64], q: usize, ca: &mut [f64], cd: &mut [f64], ev: &mut [f64], od: &mut [f64]) {
        let f = lo.len();
        for (b, (ca, cd)) in ca.chunks_mut(BLOCK).zip(cd.chunks_mut(BLOCK)).enumerate() {
            let len = ca.len();
            let base = q + 2 * b * BLOCK;
            let start = base + 1 - f;
            let src = &x[start..base + 2 * (len - 1) + 1];
            let pairs = src.chunks_exact(2);
            if let [last] = pairs.remainder() {
                ev[src.len() / 2] = *last;
            }
            for ((e, o), pair) in ev.iter_mut().zip(od.iter_mut()).zip(pairs) {
                *e = pair[0];
                *o = pair[1];
            }
            for (j, (&c, &h)) in lo.iter().zip(hi).enumerate() {
                let r = f - 1 - j;
                let from = if r.is_multiple_of(2) { &ev[r / 2..r / 2 + len] } else { &od[r / 2..r / 2 + len] };
                if j == 0 {
                    // 0 + the first term, as PyWavelets' sum starts.
                    for ((a, d), &v) in ca.iter_mut().zip(cd.iter_mut()).zip(from) {
                        *a = 0.0 + c * v;
                        *d = 0.0 + h * v;
                    }
                    continue;
                }
                for ((a, d), &v) in ca.iter_mut().zip(cd.iter_mut()).zip(from) {
                    *a += c * v;
                    *d += h * v;
                }
            }
        }
    }
}

crate::simd::multiversion! {
    /// Interior reconstruction outputs outside periodization: pairs m of `out`, each the sum of
    /// a's terms plus the sum of d's terms, taps in order.
    fn upsample(a: &[f64], d: &[f64], lo: &[f64], hi: &[f64], out: &mut [f64]) {
        let h = lo.len() / 2;
        let count = out.len() / 2;
        let mut acc = [[0.0; BLOCK]; 4];
        for start in (0..count).step_by(BLOCK) {
            let len = BLOCK.min(count - start);
            let [ae, ao, de, dd] = &mut acc;
            let (ae, ao, de, dd) = (&mut ae[..len], &mut ao[..len], &mut de[..len], &mut dd[..len]);
            for t in 0..h {
                let base = h - 1 + start - t;
                let (sa, sd) = (&a[base..base + len], &d[base..base + len]);
                let (le, lo_, he, ho) = (lo[2 * t], lo[2 * t + 1], hi[2 * t], hi[2 * t + 1]);
                if t == 0 {
                    // 0 + the first term, as PyWavelets' sums start.
                    for ((((e, o), &v), (f, g)), &u) in
                        ae.iter_mut().zip(ao.iter_mut()).zip(sa).zip(de.iter_mut().zip(dd.iter_mut())).zip(sd)
                    {
                        *e = 0.0 + le * v;
                        *o = 0.0 + lo_ * v;
                        *f = 0.0 + he * u;
                        *g = 0.0 + ho * u;
                    }
                    continue;
                }
                for ((e, o), &v) in ae.iter_mut().zip(ao.iter_mut()).zip(sa) {
                    *e += le * v;
                    *o += lo_ * v;
                }
                for ((e, o), &v) in de.iter_mut().zip(dd.iter_mut()).zip(sd) {
                    *e += he * v;
                    *o += ho * v;
                }
            }
            let dst = &mut out[2 * start..2 * (start + len)];
            for ((pair, (&e, &f)), (&o, &g)) in dst.chunks_exact_mut(2).zip(ae.iter().zip(de.iter())).zip(ao.iter().zip(dd.iter())) {
                pair[0] = 0.0 + e + f;
                pair[1] = 0.0 + o + g;
            }
        }
    }
}

crate::simd::multiversion! {
    /// Interior periodization outputs for i in `first..first + count`: one running sum per
    /// output of a's terms then d's, taps in order, written at `out[k + 2m]`, `out[k + 2m + 1]`.
    fn upsample_periodic(a: &[f64], d: &[f64], lo: &[f64], hi: &[f64], first: usize, count: usize, k: usize, out: &mut [f64]) {
        let h = lo.len() / 2;
        let mut acc = [[0.0; BLOCK]; 2];
        for block in (0..count).step_by(BLOCK) {
            let len = BLOCK.min(count - block);
            let i0 = first + block;
            let [ev, od] = &mut acc;
            let (ev, od) = (&mut ev[..len], &mut od[..len]);
            ev.fill(0.0);
            od.fill(0.0);
            for (c, fl) in [(a, lo), (d, hi)] {
                for t in 0..h {
                    let src = &c[i0 - t..i0 - t + len];
                    let (fe, fo) = (fl[2 * t], fl[2 * t + 1]);
                    for ((e, o), &v) in ev.iter_mut().zip(od.iter_mut()).zip(src) {
                        *e += fe * v;
                        *o += fo * v;
                    }
                }
            }
            let dst = &mut out[k + 2 * block..k + 2 * (block + len)];
            for ((pair, &e), &o) in dst.chunks_exact_mut(2).zip(ev.iter()).zip(od.iter()) {
                pair[0] = e;
                pair[1] = o;
            }
        }
    }
}

/// One reconstruction level: `out` (`idwt_len(a.len())`) from `a` and `d` of equal length.
pub(crate) fn idwt_level(a: &[f64], d: &[f64], w: &Wavelet, mode: Mode, out: &mut [f64]) {
    let (n, f) = (a.len(), w.len());
    debug_assert!(d.len() == n && out.len() == idwt_len(n, f, mode));
    let h = f / 2;
    let (lo, hi) = (w.rec_lo(), w.rec_hi());
    if mode != Mode::Periodization {
        // Only the outputs where every tap meets a coefficient: i = h - 1 + m, m <= n - h.
        // PyWavelets sums a's and d's terms apart and adds them to the (zero) output.
        if out.len() / 2 >= PARALLEL_OUTPUTS {
            // Pairs in chunks of whole blocks on every core, each chunk's coefficients from
            // its first pair on (the same sums: the same bits).
            use rayon::prelude::*;
            out.par_chunks_mut(2 * CHUNK)
                .enumerate()
                .for_each(|(i, o)| upsample(&a[i * CHUNK..], &d[i * CHUNK..], lo, hi, o));
        } else {
            upsample(a, d, lo, hi, out);
        }
        return;
    }
    // Periodization: i runs over start..start + n, its two outputs at 2(i - start) + shift
    // (mod 2n); each output is one running sum of a's terms and then d's.
    let start = f / 4;
    let shift = usize::from(h % 2 == 0);
    let place = |i: usize| (2 * (i - start) + shift) % (2 * n);
    // Every tap meets a coefficient for h - 1 <= i <= n - 1 (start <= h - 1 always).
    let first = (h - 1).min(start + n);
    let interior = first..n.max(first);
    for i in (start..interior.start).chain(interior.end..start + n) {
        let (e, o) = periodic_pair(a, d, lo, hi, i);
        let k = place(i);
        out[k] = e;
        out[(k + 1) % (2 * n)] = o;
    }
    if !interior.is_empty() {
        upsample_periodic(a, d, lo, hi, interior.start, interior.len(), place(interior.start), out);
    }
}

/// A boundary pair of periodization outputs (even taps, odd taps) at index `i`.
fn periodic_pair(a: &[f64], d: &[f64], lo: &[f64], hi: &[f64], i: usize) -> (f64, f64) {
    let n = a.len();
    let h = lo.len() / 2;
    let (mut e, mut o) = (0.0, 0.0);
    for (c, fl) in [(a, lo), (d, hi)] {
        let mut t0 = 0;
        if i >= n {
            let tmax = (i - n).min(h - 1);
            for t in (0..=tmax).rev() {
                let v = c[(i - t) % n];
                e += fl[2 * t] * v;
                o += fl[2 * t + 1] * v;
            }
            t0 = tmax + 1;
        }
        for t in t0..h {
            let v = c[(i as isize - t as isize).rem_euclid(n as isize) as usize];
            e += fl[2 * t] * v;
            o += fl[2 * t + 1] * v;
        }
    }
    (e, o)
}

/// The coefficients of a multilevel decomposition in PyWavelets' order
/// `[cA_n, cD_n, cD_n-1, .., cD_1]`, in one buffer.
#[derive(Debug, Clone, PartialEq)]
pub struct Coeffs {
    data: Vec<f64>,
    /// Start of array k; `bounds[k + 1]` its end.
    bounds: Vec<usize>,
}

impl Coeffs {
    /// Number of arrays (level + 1).
    pub fn len(&self) -> usize {
        self.bounds.len() - 1
    }

    /// Never true: there is always the approximation.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Decomposition level.
    pub fn level(&self) -> usize {
        self.len() - 1
    }

    /// Array `k` of `[cA_n, cD_n, .., cD_1]`.
    pub fn get(&self, k: usize) -> &[f64] {
        &self.data[self.bounds[k]..self.bounds[k + 1]]
    }

    /// Array `k`, to change (e.g. threshold) in place.
    pub fn get_mut(&mut self, k: usize) -> &mut [f64] {
        &mut self.data[self.bounds[k]..self.bounds[k + 1]]
    }

    /// The approximation `cA_n`.
    pub fn approx(&self) -> &[f64] {
        self.get(0)
    }

    /// The details at `level` (1 = the finest, `cD_1`; `self.level()` = the coarsest).
    pub fn detail(&self, level: usize) -> &[f64] {
        self.get(self.len() - level)
    }

    /// The details at `level`, to change in place.
    pub fn detail_mut(&mut self, level: usize) -> &mut [f64] {
        let k = self.len() - level;
        self.get_mut(k)
    }

    /// The arrays in order.
    pub fn iter(&self) -> impl Iterator<Item = &[f64]> {
        (0..self.len()).map(move |k| self.get(k))
    }

    /// Every coefficient, the arrays one after another.
    pub fn as_flat(&self) -> &[f64] {
        &self.data
    }

    /// Coefficients with these array lengths, all zero.
    pub fn zeros(lengths: &[usize]) -> Self {
        let mut bounds = vec![0];
        for &l in lengths {
            bounds.push(bounds[bounds.len() - 1] + l);
        }
        // A long record's coefficients: huge pages faulted in on every core (fresh pages
        // cost more than the transform here).
        Self { data: crate::memory::zeroed_long_vec(bounds[bounds.len() - 1]), bounds }
    }
}

/// `wavedec` / `waverec` planned for one wavelet, mode, signal length and level.
#[derive(Debug, Clone)]
pub struct Plan {
    wavelet: Wavelet,
    mode: Mode,
    level: usize,
    /// Approximation lengths: `lens[0]` = n, `lens[l]` after level l.
    lens: Vec<usize>,
}

impl Plan {
    /// A plan for `n` samples; `level` None means the deepest useful one
    /// ([`max_level`]); a level above it is refused (PyWavelets only warns).
    pub fn new(wavelet: Wavelet, mode: Mode, n: usize, level: Option<usize>) -> Result<Self, ConfigError> {
        if n == 0 {
            return Err(ConfigError::too_short(0, "the signal is empty"));
        }
        let max = max_level(n, wavelet.len());
        let level = level.unwrap_or(max);
        if level > max {
            return Err(ConfigError::invalid(
                "level",
                format!(
                    "level {level} is above the maximum {max} for {n} samples with {} ({} taps): \
                     at most floor(log2(n / (taps - 1)))",
                    wavelet.name(),
                    wavelet.len()
                ),
            ));
        }
        let mut lens = vec![n];
        for l in 0..level {
            lens.push(dwt_len(lens[l], wavelet.len(), mode));
        }
        Ok(Self { wavelet, mode, level, lens })
    }

    /// The wavelet.
    pub fn wavelet(&self) -> &Wavelet {
        &self.wavelet
    }

    /// The mode.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// The decomposition level.
    pub fn level(&self) -> usize {
        self.level
    }

    /// The signal length.
    pub fn len(&self) -> usize {
        self.lens[0]
    }

    /// Never true (a plan needs one sample at least).
    pub fn is_empty(&self) -> bool {
        self.lens[0] == 0
    }

    /// Lengths of `[cA_n, cD_n, .., cD_1]`.
    pub fn coeff_lens(&self) -> Vec<usize> {
        let mut v = vec![self.lens[self.level]];
        v.extend((1..=self.level).rev().map(|l| self.lens[l]));
        v
    }

    /// Zeroed coefficients of this plan's shape.
    pub fn coeffs(&self) -> Coeffs {
        Coeffs::zeros(&self.coeff_lens())
    }

    /// Buffers for [`Plan::wavedec_into`] and [`Plan::waverec_into`].
    pub fn scratch(&self) -> Scratch {
        let big = self.scratch_len();
        Scratch {
            ping: crate::memory::zeroed_long_vec(big),
            pong: crate::memory::zeroed_long_vec(big),
            even: Vec::with_capacity(big / 2 + 1),
            odd: Vec::with_capacity(big / 2 + 1),
            left: Vec::with_capacity(self.wavelet.len()),
            right: Vec::with_capacity(self.wavelet.len()),
        }
    }

    /// The length of each of the plan's own two intermediate buffers: the longer of the two
    /// [`Plan::buffer_lens`], or the last reconstruction's when it is one longer than the
    /// signal (it is then rebuilt in buffer 0). About n / 2: the record is never held twice
    /// more.
    fn scratch_len(&self) -> usize {
        let [b0, b1] = self.buffer_lens();
        let last = if self.ends_at_length() { 0 } else { idwt_len(self.lens[1], self.wavelet.len(), self.mode) };
        b0.max(b1).max(last)
    }

    /// `pywt.wavedec(x, wavelet, mode, level)` into `c` (of this plan's shape), allocating
    /// nothing.
    pub fn wavedec_into(&self, x: &[f64], c: &mut Coeffs, s: &mut Scratch) -> Result<(), WaveletError> {
        self.check_len(x.len())?;
        self.check_shape(c)?;
        let mut ping = std::mem::take(&mut s.ping);
        let mut pong = std::mem::take(&mut s.pong);
        ping.resize(self.scratch_len(), 0.0);
        pong.resize(self.scratch_len(), 0.0);
        self.wavedec_with(x, c, s, [&mut ping, &mut pong]);
        s.ping = ping;
        s.pong = pong;
        Ok(())
    }

    /// The lengths the two buffers of [`Plan::wavedec_with`] and [`Plan::waverec_with`]
    /// need: the intermediate approximation a_k of level k (1 <= k < level) lives in buffer
    /// `k % 2`, at its length `lens[k]` in `wavedec` and at the reconstruction's
    /// `idwt_len(lens[k + 1])` (at most one more) in `waverec`.
    pub(crate) fn buffer_lens(&self) -> [usize; 2] {
        let f = self.wavelet.len();
        let mut need = [0usize; 2];
        for k in 1..self.level {
            need[k % 2] = need[k % 2].max(self.lens[k]).max(idwt_len(self.lens[k + 1], f, self.mode));
        }
        need
    }

    /// Whether the last reconstruction has the signal's length (else it is one longer, for
    /// an odd length, and [`Plan::waverec_with`] needs buffer 0 to hold it).
    pub(crate) fn ends_at_length(&self) -> bool {
        self.level == 0 || idwt_len(self.lens[1], self.wavelet.len(), self.mode) == self.lens[0]
    }

    /// [`Plan::wavedec_into`] with the intermediate approximations in `bufs` (of at least
    /// [`Plan::buffer_lens`]; `x` and `c` checked by the caller): the same arithmetic in
    /// the same order, so the same bits, wherever the buffers are.
    pub(crate) fn wavedec_with(&self, x: &[f64], c: &mut Coeffs, s: &mut Scratch, bufs: [&mut [f64]; 2]) {
        if self.level == 0 {
            c.get_mut(0).copy_from_slice(x);
            return;
        }
        let [b0, b1] = bufs;
        for l in 1..=self.level {
            let m = self.lens[l];
            let k = c.len() - l;
            // a_(l-1) is in buffer (l - 1) % 2, a_l goes to buffer l % 2.
            let (dst, src_buf) = if l % 2 == 0 { (&mut *b0, &*b1) } else { (&mut *b1, &*b0) };
            let src: &[f64] = if l == 1 { x } else { &src_buf[..self.lens[l - 1]] };
            if l == self.level {
                let (a, rest) = c.data.split_at_mut(c.bounds[1]);
                let d = &mut rest[c.bounds[k] - c.bounds[1]..c.bounds[k + 1] - c.bounds[1]];
                dwt_level(src, &self.wavelet, self.mode, a, d, s);
            } else {
                let d = &mut c.data[c.bounds[k]..c.bounds[k + 1]];
                dwt_level(src, &self.wavelet, self.mode, &mut dst[..m], d, s);
            }
        }
    }

    /// [`Plan::wavedec_into`] into new coefficients.
    pub fn wavedec(&self, x: &[f64]) -> Result<Coeffs, WaveletError> {
        let mut c = self.coeffs();
        self.wavedec_into(x, &mut c, &mut self.scratch())?;
        Ok(c)
    }

    /// `pywt.waverec(c, wavelet, mode)[:n]` into `out` (n samples), allocating nothing.
    pub fn waverec_into(&self, c: &Coeffs, out: &mut [f64], s: &mut Scratch) -> Result<(), WaveletError> {
        self.check_shape(c)?;
        if out.len() != self.lens[0] {
            return Err(WaveletError::Output { expected: self.lens[0], got: out.len() });
        }
        let mut ping = std::mem::take(&mut s.ping);
        let mut pong = std::mem::take(&mut s.pong);
        ping.resize(self.scratch_len(), 0.0);
        pong.resize(self.scratch_len(), 0.0);
        self.waverec_with(c, Some(out), [&mut ping, &mut pong]);
        s.ping = ping;
        s.pong = pong;
        Ok(())
    }

    /// [`Plan::waverec_into`] with the intermediate reconstructions in `bufs` (of at least
    /// [`Plan::buffer_lens`]; buffer 0 also of the last reconstruction's length unless
    /// [`Plan::ends_at_length`]; `c` checked by the caller), into `out`, or into the first n
    /// values of buffer 0 for None (the signal's own buffer: level 1 reads buffer 1 only).
    pub(crate) fn waverec_with(&self, c: &Coeffs, out: Option<&mut [f64]>, bufs: [&mut [f64]; 2]) {
        let [b0, b1] = bufs;
        let n = self.lens[0];
        if self.level == 0 {
            out.unwrap_or_else(|| &mut b0[..n]).copy_from_slice(c.get(0));
            return;
        }
        let f = self.wavelet.len();
        for l in (2..=self.level).rev() {
            let m = self.lens[l];
            let r = idwt_len(m, f, self.mode);
            // a_l is in buffer l % 2 (or the coefficients), a_(l-1) goes to (l - 1) % 2.
            let (dst, src_buf) = if l % 2 == 0 { (&mut *b1, &*b0) } else { (&mut *b0, &*b1) };
            let a: &[f64] = if l == self.level { c.approx() } else { &src_buf[..m] };
            idwt_level(a, c.detail(l), &self.wavelet, self.mode, &mut dst[..r]);
        }
        let m = self.lens[1];
        let a: &[f64] = if self.level == 1 { c.approx() } else { &b1[..m] };
        let r = idwt_len(m, f, self.mode);
        if r == n {
            idwt_level(a, c.detail(1), &self.wavelet, self.mode, out.unwrap_or_else(|| &mut b0[..n]));
        } else {
            // One longer (an odd length): rebuilt in buffer 0, its first n kept.
            idwt_level(a, c.detail(1), &self.wavelet, self.mode, &mut b0[..r]);
            if let Some(out) = out {
                out.copy_from_slice(&b0[..n]);
            }
        }
    }

    /// [`Plan::waverec_into`] into a new vector.
    pub fn waverec(&self, c: &Coeffs) -> Result<Vec<f64>, WaveletError> {
        let mut out = vec![0.0; self.lens[0]];
        self.waverec_into(c, &mut out, &mut self.scratch())?;
        Ok(out)
    }

    fn check_len(&self, n: usize) -> Result<(), WaveletError> {
        if n != self.lens[0] {
            return Err(WaveletError::Length { expected: self.lens[0], got: n });
        }
        Ok(())
    }

    fn check_shape(&self, c: &Coeffs) -> Result<(), WaveletError> {
        let want = self.coeff_lens();
        if c.len() != want.len() {
            return Err(WaveletError::Coefficients {
                index: c.len().min(want.len()),
                expected: want.len(),
                got: c.len(),
            });
        }
        for (index, (got, &expected)) in c.iter().map(<[f64]>::len).zip(&want).enumerate() {
            if got != expected {
                return Err(WaveletError::Coefficients { index, expected, got });
            }
        }
        Ok(())
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::rng::Stream;

    /// The definition, term by term in PyWavelets' order, for every output (no fast path).
    fn naive_dwt(x: &[f64], w: &Wavelet, mode: Mode) -> (Vec<f64>, Vec<f64>) {
        let f = w.len();
        let mode = effective(mode, x.len());
        let (mut left, mut right) = (Vec::new(), Vec::new());
        extend(x, mode, f, &mut left, &mut right);
        let i0 = first_index(f, mode);
        let count = dwt_len(x.len(), f, mode);
        let a = (0..count).map(|o| edge_sum(x, &left, &right, w.dec_lo(), 1, mode, i0 + 2 * o)).collect();
        let d = (0..count).map(|o| edge_sum(x, &left, &right, w.dec_hi(), 1, mode, i0 + 2 * o)).collect();
        (a, d)
    }

    fn signal(seed: u64, n: usize) -> Vec<f64> {
        let mut s = Stream::new(seed, 0, 0);
        (0..n).map(|_| s.normal()).collect()
    }

    #[test]
    fn the_fast_interior_gives_the_same_bits_as_the_definition() {
        for name in ["haar", "db4", "sym7", "coif3"] {
            let w = Wavelet::new(name).expect("known");
            for n in [1, 2, 3, 7, 8, 33, 600, 1001] {
                let x = signal(n as u64, n);
                for mode in Mode::ALL {
                    let (a, d) = naive_dwt(&x, &w, mode);
                    let m = dwt_len(n, w.len(), mode);
                    let (mut ca, mut cd) = (vec![0.0; m], vec![0.0; m]);
                    dwt_level(&x, &w, mode, &mut ca, &mut cd, &mut Scratch::default());
                    assert_eq!(ca, a, "{name} {mode} n={n}");
                    assert_eq!(cd, d, "{name} {mode} n={n}");
                }
            }
        }
    }

    #[test]
    fn every_instruction_set_gives_the_same_bits() {
        use crate::simd::{FORCE, available};
        use crate::wavelet::{DenoiseConfig, Thresholding, Transform, WaveletDenoiser, iswt, swt};
        let x = signal(5, 5003);
        let run = || {
            let mut all = Vec::new();
            for (name, mode) in [("db4", Mode::Symmetric), ("sym9", Mode::Periodization), ("coif3", Mode::Antireflect)]
            {
                let w = Wavelet::new(name).expect("known");
                let plan = Plan::new(w.clone(), mode, x.len(), None).expect("plan");
                let c = plan.wavedec(&x).expect("dec");
                all.extend_from_slice(c.as_flat());
                all.extend(plan.waverec(&c).expect("rec"));
                let s = swt(&x[..4096], &w, 4).expect("swt");
                all.extend(iswt(&s, &w).expect("iswt"));
                for thresholding in [Thresholding::Soft, Thresholding::Hard, Thresholding::Garrote] {
                    let cfg = DenoiseConfig { mode, thresholding, ..DenoiseConfig::new(w.clone()) };
                    all.extend(WaveletDenoiser::new(&cfg, x.len()).expect("ok").denoise(&x).expect("ok"));
                }
                let cfg = DenoiseConfig { transform: Transform::Swt, ..DenoiseConfig::new(w) };
                all.extend(WaveletDenoiser::new(&cfg, x.len()).expect("ok").denoise(&x).expect("ok"));
            }
            all
        };
        let isas = available();
        FORCE.with(|f| f.set(Some(isas[0])));
        let portable = run();
        for &isa in &isas[1..] {
            FORCE.with(|f| f.set(Some(isa)));
            assert!(run().iter().zip(&portable).all(|(a, b)| a.to_bits() == b.to_bits()), "{isa:?}");
        }
        FORCE.with(|f| f.set(None));
    }

    #[test]
    fn extensions_follow_their_definitions() {
        let x = [1.0, 2.0, 4.0, 8.0];
        let (mut l, mut r) = (Vec::new(), Vec::new());
        let case = |mode, l: &mut Vec<f64>, r: &mut Vec<f64>| {
            extend(&x, mode, 5, l, r);
            (l.clone(), r.clone())
        };
        assert_eq!(case(Mode::Symmetric, &mut l, &mut r), (vec![1., 2., 4., 8., 8.], vec![8., 4., 2., 1., 1.]));
        assert_eq!(case(Mode::Reflect, &mut l, &mut r), (vec![2., 4., 8., 4., 2.], vec![4., 2., 1., 2., 4.]));
        assert_eq!(case(Mode::Periodic, &mut l, &mut r), (vec![8., 4., 2., 1., 8.], vec![1., 2., 4., 8., 1.]));
        assert_eq!(
            case(Mode::Antisymmetric, &mut l, &mut r),
            (vec![-1., -2., -4., -8., 8.], vec![-8., -4., -2., -1., 1.])
        );
        // 2 x0 - x1, 2 x0 - x2, ..: 0, -2, -6, then reflected again about -6: -10, -12.
        assert_eq!(
            case(Mode::Antireflect, &mut l, &mut r),
            (vec![0., -2., -6., -10., -12.], vec![12., 14., 15., 16., 18.])
        );
        assert_eq!(case(Mode::Smooth, &mut l, &mut r), (vec![0., -1., -2., -3., -4.], vec![12., 16., 20., 24., 28.]));
        let odd = [1.0, 2.0, 3.0];
        extend(&odd, Mode::Periodization, 5, &mut l, &mut r);
        assert_eq!((l.clone(), r.clone()), (vec![3., 3., 2., 1., 3.], vec![3., 1., 2., 3., 3.]));
    }

    /// How far a bank is from orthonormal: max |sum_k h[k] h[k + 2m] - delta_m|. PyWavelets'
    /// tables of sym2-sym8 and sym14-sym20 miss by 2e-13 to 1.4e-11, and its own
    /// reconstruction errs by about 8 times that; the others are exact to 1e-15.
    pub(crate) fn orthonormality_defect(w: &Wavelet) -> f64 {
        let h = w.dec_lo();
        (0..h.len() / 2)
            .map(|m| {
                let dot: f64 = (0..h.len() - 2 * m).map(|k| h[k] * h[k + 2 * m]).sum();
                (dot - if m == 0 { 1.0 } else { 0.0 }).abs()
            })
            .fold(0.0, f64::max)
    }

    #[test]
    fn every_wavelet_and_mode_reconstructs_perfectly() {
        for name in Wavelet::names() {
            let w = Wavelet::new(name).expect("known");
            let tol = 1e-12 + 40.0 * orthonormality_defect(&w) * 4.0;
            for n in [211usize, 1000] {
                let x = signal(9, n);
                let peak = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                for mode in Mode::ALL {
                    let plan = Plan::new(w.clone(), mode, n, None).expect("plan");
                    let c = plan.wavedec(&x).expect("dec");
                    let y = plan.waverec(&c).expect("rec");
                    let err = x.iter().zip(&y).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max) / peak;
                    assert!(err < tol, "{name} {mode} n={n} level {}: {err} (tolerance {tol})", plan.level());
                }
            }
        }
    }

    #[test]
    fn plans_refuse_levels_above_the_maximum_and_wrong_shapes() {
        let w = Wavelet::new("db4").expect("db4");
        let e = Plan::new(w.clone(), Mode::Symmetric, 100, Some(4)).expect_err("above max");
        assert_eq!(e.field(), "level");
        assert!(e.why().contains("maximum 3"), "{e}");
        let plan = Plan::new(w, Mode::Symmetric, 100, Some(2)).expect("ok");
        assert_eq!(plan.coeff_lens(), vec![30, 30, 53]);
        assert!(matches!(plan.wavedec(&[0.0; 99]), Err(WaveletError::Length { expected: 100, got: 99 })));
        let wrong = Coeffs::zeros(&[30, 29, 53]);
        assert!(matches!(plan.waverec(&wrong), Err(WaveletError::Coefficients { index: 1, expected: 30, got: 29 })));
    }
}
