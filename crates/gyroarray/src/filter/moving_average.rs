//! The moving average: causal (a running mean, delay (M-1)/2) or centred (offline).
//!
//! The running sum does not drift: samples are summed in blocks of M, and each output adds
//! the current block's prefix sum to the previous block's suffix sum, both summed afresh for
//! every block. So every output carries the rounding of at most 2M additions however long
//! the run, at O(1) work per sample (two additions, one division, and a backward pass over
//! each finished block).

use super::{Denoiser, FilterError, Fuser, SampleError, Smoother, check_columns};
use crate::ConfigError;
use crate::fusion::Weights;

/// A moving average of M samples at rate fs has its -3 dB point at about this times fs / M
/// (0.4429..., where |sin(pi f M / fs) / (M sin(pi f / fs))| = 1/sqrt(2), for M of a few and
/// more).
pub const CUTOFF_PER_WINDOW: f64 = 0.443;

/// The -3 dB frequency, Hz, of a moving average of `window` samples at `rate_hz`.
pub fn cutoff_hz(rate_hz: f64, window: usize) -> f64 {
    CUTOFF_PER_WINDOW * rate_hz / window as f64
}

/// The window (samples, at least 1) whose moving average has its -3 dB point at
/// `bandwidth_hz`.
pub fn window_for_bandwidth(rate_hz: f64, bandwidth_hz: f64) -> usize {
    ((CUTOFF_PER_WINDOW * rate_hz / bandwidth_hz).round() as usize).max(1)
}

/// The running mean of the last `M` samples of one signal (fewer at the start).
#[derive(Debug, Clone)]
pub struct RunningMean {
    m: usize,
    /// Suffix sums of the previous block: `suffix[q]` = its samples q..M; `suffix[M]` = 0.
    suffix: Vec<f64>,
    /// The block being filled (streaming), and the next suffix sums (batch).
    block: Vec<f64>,
    next: Vec<f64>,
    pos: usize,
    prefix: f64,
    seen: usize,
}

impl RunningMean {
    /// A mean over `window` samples (>= 1).
    pub fn new(window: usize) -> Result<Self, ConfigError> {
        if window == 0 {
            return Err(ConfigError::invalid("window", "the window must hold at least 1 sample"));
        }
        Ok(Self {
            m: window,
            suffix: vec![0.0; window + 1],
            block: vec![0.0; window],
            next: vec![0.0; window + 1],
            pos: 0,
            prefix: 0.0,
            seen: 0,
        })
    }

    /// The window, in samples.
    pub fn window(&self) -> usize {
        self.m
    }

    /// One sample in; the mean of the last `min(M, samples so far)` out.
    #[inline]
    pub fn push(&mut self, x: f64) -> f64 {
        self.block[self.pos] = x;
        self.prefix += x;
        let sum = self.suffix[self.pos + 1] + self.prefix;
        self.seen = (self.seen + 1).min(self.m);
        self.pos += 1;
        if self.pos == self.m {
            let mut acc = 0.0;
            for (s, &v) in self.suffix[..self.m].iter_mut().zip(&self.block).rev() {
                acc += v;
                *s = acc;
            }
            self.pos = 0;
            self.prefix = 0.0;
        }
        sum / self.seen as f64
    }

    /// [`RunningMean::push`] over a slice, the same numbers, faster: whole blocks are
    /// summed forwards and backwards in one pass and divided as vectors.
    pub fn process_into(&mut self, x: &[f64], out: &mut [f64]) -> Result<(), FilterError> {
        if out.len() != x.len() {
            return Err(FilterError::Output { expected: x.len(), got: out.len() });
        }
        let m = self.m;
        let mut k = 0;
        // Finish the current block (and the start, where the count still grows) one by one.
        while k < x.len() && (self.pos != 0 || self.seen < m) {
            out[k] = self.push(x[k]);
            k += 1;
        }
        let mf = m as f64;
        while x.len() - k >= m {
            let (xs, os) = (&x[k..k + m], &mut out[k..k + m]);
            let (mut p, mut s) = (0.0, 0.0);
            for q in 0..m {
                p += xs[q];
                os[q] = p;
                s += xs[m - 1 - q];
                self.next[m - 1 - q] = s;
            }
            for (o, &suf) in os.iter_mut().zip(&self.suffix[1..]) {
                *o = (suf + *o) / mf;
            }
            std::mem::swap(&mut self.suffix, &mut self.next);
            k += m;
        }
        for (o, &v) in out[k..].iter_mut().zip(&x[k..]) {
            *o = self.push(v);
        }
        Ok(())
    }

    /// Back to no samples seen.
    pub fn reset(&mut self) {
        self.suffix.fill(0.0);
        self.pos = 0;
        self.prefix = 0.0;
        self.seen = 0;
    }
}

/// The centred mean of `x` into `out` (both of one length, at least the window): `out[k]` is
/// the mean of `x[k - d ..= k + M - 1 - d]` with d = (M - 1) / 2, the window cut at the ends
/// of the data (so the ends are means of fewer samples). `causal` is scratch of that length.
fn centered(mean: &mut RunningMean, x: &[f64], out: &mut [f64], causal: &mut [f64]) {
    let window = mean.window();
    let n = x.len();
    let d = (window - 1) / 2;
    let r = window - 1 - d;
    // The causal mean at j covers x[j - M + 1 ..= j]: the centred window of k = j - r.
    mean.reset();
    if mean.process_into(x, causal).is_err() {
        unreachable!("the buffers are of one length");
    }
    out[..n - r].copy_from_slice(&causal[r..]);
    // The last r outputs: windows x[k - d ..= n - 1], summed from the end (in `causal`, whose
    // first n - r values are no longer needed).
    let mut acc = 0.0;
    let first = (n - r).saturating_sub(d);
    let sums = &mut causal[..n - first];
    for t in (first..n).rev() {
        acc += x[t];
        sums[t - first] = acc;
    }
    for (k, o) in out.iter_mut().enumerate().skip(n - r) {
        let lo = k.saturating_sub(d);
        *o = sums[lo - first] / (n - lo) as f64;
    }
}

/// The centred moving average of the array's weighted average, offline (no delay): each
/// output is the mean of the M samples around it, the windows cut at the ends of the data.
/// The window must fit the series.
#[derive(Debug, Clone)]
pub struct CenteredMean {
    weights: Weights,
    mean: RunningMean,
    fused: Vec<f64>,
    scratch: Vec<f64>,
}

impl CenteredMean {
    /// A centred mean of `window` samples (>= 1) of the array fused with `weights`.
    pub fn new(weights: Weights, window: usize) -> Result<Self, ConfigError> {
        Ok(Self { weights, mean: RunningMean::new(window)?, fused: Vec::new(), scratch: Vec::new() })
    }

    /// The window, in samples.
    pub fn window(&self) -> usize {
        self.mean.window()
    }
}

impl Smoother for CenteredMean {
    fn width(&self) -> usize {
        self.weights.len()
    }

    fn process_into(&mut self, cols: &[&[f64]], out: &mut [f64]) -> Result<(), SampleError> {
        let len = check_columns(cols, self.weights.len(), out.len())?;
        let window = self.mean.window();
        if window > len {
            return Err(SampleError::shape(FilterError::Unfit(ConfigError::invalid(
                "window",
                format!("a window of {window} samples is longer than the data ({len} samples)"),
            ))));
        }
        let fused = super::fuse_series(&self.weights, cols, &mut self.fused)?;
        self.scratch.resize(len, 0.0);
        centered(&mut self.mean, fused, out, &mut self.scratch);
        Ok(())
    }

    fn as_any(&self) -> &dyn std::any::Any {
        self
    }
}

/// The moving average of the array's weighted average: a causal running mean of M samples,
/// group delay (M - 1)/2 samples, -3 dB at about 0.443 fs / M.
#[derive(Debug, Clone)]
pub struct MovingAverage {
    fuser: Fuser,
    mean: RunningMean,
}

impl MovingAverage {
    /// A moving average of `window` samples of the array fused with `weights`.
    pub fn new(weights: Weights, window: usize) -> Result<Self, ConfigError> {
        Ok(Self { fuser: Fuser::new(weights), mean: RunningMean::new(window)? })
    }

    /// The window, in samples.
    pub fn window(&self) -> usize {
        self.mean.window()
    }
}

impl Denoiser for MovingAverage {
    fn width(&self) -> usize {
        self.fuser.width()
    }

    fn step(&mut self, z: &[f64]) -> Result<f64, FilterError> {
        Ok(match self.fuser.fuse(z)? {
            Some(v) => self.mean.push(v),
            None => f64::NAN,
        })
    }

    /// (M - 1) / 2, rounded down (see [`Denoiser::group_delay`]).
    fn delay(&self) -> usize {
        (self.mean.window() - 1) / 2
    }

    fn group_delay(&self) -> f64 {
        (self.mean.window() - 1) as f64 / 2.0
    }

    fn reset(&mut self) {
        self.fuser.reset();
        self.mean.reset();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Stream;

    fn naive(x: &[f64], m: usize, k: usize) -> f64 {
        let lo = (k + 1).saturating_sub(m);
        x[lo..=k].iter().sum::<f64>() / (k + 1 - lo) as f64
    }

    #[test]
    fn the_running_mean_is_the_mean_and_batch_equals_streaming() {
        let mut s = Stream::new(4, 0, 0);
        for m in [1usize, 2, 3, 7, 64, 1000] {
            let x: Vec<f64> = (0..5000).map(|_| 100.0 + s.normal()).collect();
            let mut f = RunningMean::new(m).expect("m > 0");
            let streamed: Vec<f64> = x.iter().map(|&v| f.push(v)).collect();
            for (k, y) in streamed.iter().enumerate() {
                assert!((y - naive(&x, m, k)).abs() < 1e-12, "m={m} k={k}");
            }
            // Batch in uneven pieces gives the very same numbers.
            let mut g = RunningMean::new(m).expect("m > 0");
            let mut batched = vec![0.0; x.len()];
            let mut k = 0;
            for len in [1usize, 5, 999, 3000, 995] {
                g.process_into(&x[k..k + len], &mut batched[k..k + len]).expect("sizes");
                k += len;
            }
            assert_eq!(batched, streamed, "m={m}");
        }
    }

    #[test]
    fn the_sum_does_not_drift() {
        // 1e7 samples of 1e6 + noise: a plain running sum would lose about 1e-6 here.
        let m = 100;
        let mut f = RunningMean::new(m).expect("m > 0");
        let mut s = Stream::new(8, 0, 0);
        let x: Vec<f64> = (0..10_000_000).map(|_| 1e6 + s.normal()).collect();
        let mut out = vec![0.0; x.len()];
        f.process_into(&x, &mut out).expect("sizes");
        for k in (x.len() - 1000..x.len()).step_by(37) {
            assert!((out[k] - naive(&x, m, k)).abs() < 1e-9, "k={k}: {}", out[k] - naive(&x, m, k));
        }
    }

    #[test]
    fn centred_means_cut_their_windows_at_the_ends() {
        let x: Vec<f64> = (0..10).map(|k| (k * k) as f64).collect();
        for m in [1usize, 2, 3, 4, 5, 10] {
            let mut out = vec![0.0; 10];
            let mut f = CenteredMean::new(Weights::equal(1).expect("1"), m).expect("m > 0");
            f.process_into(&[&x], &mut out).expect("fits");
            let d = (m - 1) / 2;
            for (k, y) in out.iter().enumerate() {
                let lo = k.saturating_sub(d);
                let hi = (k + m - 1 - d).min(9);
                let want = x[lo..=hi].iter().sum::<f64>() / (hi - lo + 1) as f64;
                assert!((y - want).abs() < 1e-12, "m={m} k={k}: {y} vs {want}");
            }
        }
        let mut out = vec![0.0; 10];
        let mut long = CenteredMean::new(Weights::equal(1).expect("1"), 11).expect("m > 0");
        let e = long.process_into(&[&x], &mut out).expect_err("too long");
        assert!(matches!(e.source, FilterError::Unfit(ref c) if c.field() == "window"), "{e:?}");
        assert_eq!(RunningMean::new(0).expect_err("empty").field(), "window");
    }

    #[test]
    fn the_array_moving_average_fuses_then_smooths() {
        let w = Weights::equal(2).expect("n > 0");
        let mut f = MovingAverage::new(w, 3).expect("ok");
        assert_eq!(f.delay(), 1);
        assert_eq!(f.group_delay(), 1.0);
        let out = f.process_frames(&[1.0, 3.0, f64::NAN, f64::NAN, 4.0, 4.0, 6.0, 6.0]).expect("ok");
        // Fused: 2, (missing: held) 2, 4, 6.
        assert_eq!(out, vec![2.0, 2.0, 8.0 / 3.0, 4.0]);
    }
}
