//! Filters that turn array samples (N rates, deg/s) into one fused, filtered rate. Causal
//! filters stream behind one trait, [`Denoiser`]: `step` one array sample at a time, `reset`, a
//! stated `delay`, and batch helpers on top that allocate nothing per sample. Offline filters
//! (each output may use the samples after it) take a whole series behind [`Smoother`].
//! [`FilterSpec`] names every method with its parameters, and builds it for a [`Tuning`] (the
//! array's noise model and rate).
//!
//! - [`Average`]: a weighted average ([`crate::fusion::Weights`]), no memory, delay 0;
//! - [`ArrayKalman`]: the array Kalman filter (the paper's (2)-(15); N = 1 is the single-gyro
//!   filter), and [`RtsSmoother`], its Rauch-Tung-Striebel smoother (offline);
//! - [`SageHusa`]: the improved Sage-Husa adaptive filter (the paper's (16)-(29));
//! - [`MovingAverage`]: a running mean of the average, delay (M-1)/2 ([`RunningMean`] for
//!   one signal), and [`CenteredMean`], the centred form (offline);
//! - [`WaveletSmoother`]: wavelet threshold denoising of the average (offline), and
//!   [`CausalWavelet`], the same over a sliding window, in real time with a chosen delay.
//!
//! A NaN in a slot of an array sample means that gyro is missing at that step: the average
//! leaves it out, the Kalman filters skip its update.
//!
//! A series is given as columns, `&[&[f64]]`, one slice per gyro (as a recording holds it);
//! interleaved frames only where a stream delivers them ([`Denoiser::process_frames_into`]).

mod calibration;
mod dense;
mod kalman;
mod ladder;
mod linalg;
mod motion;
mod moving_average;
pub mod params;
mod rescaled;
mod rts;
mod sage_husa;
mod sage_husa_adaptation;
pub mod screen;
mod spec;
mod wavelet;

pub use calibration::{Calibration, ChannelNoise, LEAK_RATIO, Method, Report, allan_contradicts};
pub use dense::KinematicKalman;
pub use kalman::{ArrayKalman, DEFAULT_BANDWIDTH_HZ, KalmanModel, NoiseTuning, StepInfo};

/// Largest array the filters take (the Kalman filters run fixed-size matrices up to 16 gyros
/// and run-time-size ones above).
pub const MAX_GYROS: usize = 64;
pub use ladder::{
    AdaptiveKalman, DEFAULT_REST_BANDWIDTH_HZ, FIRST_RUNG_RATIO, GUARD_VARIANCE_RATIO, Ladder, RUNG_RATIO, Rung,
    rung_bandwidths,
};
pub use motion::{MAX_BANDWIDTH_FRACTION, Motion, check_bandwidth, q_w_for_bandwidth, sensor_alpha};
pub use moving_average::{
    CUTOFF_PER_WINDOW, CenteredMean, MovingAverage, RunningMean, cutoff_hz, window_for_bandwidth,
};
pub use rescaled::{Rescaled, RescaledSmoother};
pub use rts::RtsSmoother;
pub use sage_husa::{Adapt, DEFAULT_FORGETTING, RUpdate, SageHusa, SageHusaBuilder};
pub use screen::{FaultEvent, FaultKind, Screen, Screened, ScreenedSmoother, screened_average};
pub use spec::{Filter, FilterSpec, METHODS, Sensor, Tuning, WeightsSpec};
pub use wavelet::{CausalWavelet, WaveletSmoother};

use crate::fusion::Weights;

/// A failure while filtering (the parameters were fine; the data was not).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum FilterError {
    /// An array sample had the wrong number of rates.
    #[error("an array sample has {got} rates, the filter was built for {expected}")]
    Width {
        /// Gyros the filter was built for.
        expected: usize,
        /// Rates given.
        got: usize,
    },
    /// A rate is infinite (NaN means missing and is allowed).
    #[error("gyro {gyro} has the infinite rate {value}")]
    Infinite {
        /// 0-based gyro index.
        gyro: usize,
        /// The value.
        value: f64,
    },
    /// The smoother could not allocate the filter states it keeps for the whole record.
    #[error("the smoother keeps {bytes} bytes of filter states for this record and could not allocate them")]
    Memory {
        /// Bytes asked for.
        bytes: usize,
    },
    /// A batch's output buffer does not fit its input, or its columns differ in length.
    #[error("the output holds {got} samples, the input has {expected}")]
    Output {
        /// Samples in the input.
        expected: usize,
        /// Room in the output.
        got: usize,
    },
    /// Every sample of the series is missing (NaN): an offline smoother has nothing to work on.
    #[error("every sample is missing (NaN)")]
    AllMissing,
    /// The series does not suit the smoother's parameters (too short for its window or
    /// transform depth, say): the planning error for this length.
    #[error("{0}")]
    Unfit(crate::ConfigError),
}

/// A filter refused sample `index` (0-based) of a series; `source` says why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("sample {}", .index + 1)]
#[non_exhaustive]
pub struct SampleError {
    /// The sample, 0-based (its array sample, for an array).
    pub index: usize,
    /// What was wrong with it.
    pub source: FilterError,
}

impl SampleError {
    /// Sample `index` (0-based) was refused with `source`.
    pub fn new(index: usize, source: FilterError) -> Self {
        Self { index, source }
    }

    /// The whole series was refused before any sample (its shape).
    pub fn shape(source: FilterError) -> Self {
        Self { index: 0, source }
    }
}

/// Checks a batch: `cols` one slice per gyro, `width` of them, all of one length, and `out`
/// of that length. The length.
pub(crate) fn check_columns(cols: &[&[f64]], width: usize, out: usize) -> Result<usize, SampleError> {
    if cols.len() != width {
        return Err(SampleError::shape(FilterError::Width { expected: width, got: cols.len() }));
    }
    let len = cols.first().map_or(0, |c| c.len());
    if let Some(c) = cols.iter().find(|c| c.len() != len) {
        return Err(SampleError::new(len.min(c.len()), FilterError::Output { expected: len, got: c.len() }));
    }
    if out != len {
        return Err(SampleError::shape(FilterError::Output { expected: len, got: out }));
    }
    Ok(len)
}

/// A streaming filter of array samples: causal, one fused and filtered rate out per array
/// sample in.
///
/// A series is given as columns (`&[&[f64]]`, one slice of samples per gyro), as a
/// recording holds it: [`Denoiser::process_into`], [`Denoiser::process_columns`]. Interleaved
/// frames (`width()` rates per array sample, sample after sample, as a stream or a raw file
/// delivers them) go through [`Denoiser::process_frames_into`].
/// Something a filter noticed at run time (see [`Denoiser::notices`]).
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Notice {
    /// The sample (counted from the start or the last reset) where it happened.
    pub sample: u64,
    /// What happened and what the filter did, in words.
    pub text: String,
}

pub trait Denoiser: Send {
    /// Gyros per array sample.
    fn width(&self) -> usize;

    /// One array sample in (`width()` rates, deg/s; NaN = that gyro missing), one fused,
    /// filtered rate out (deg/s). The output is always finite once a finite sample has been
    /// seen (before that, NaN).
    fn step(&mut self, z: &[f64]) -> Result<f64, FilterError>;

    /// Samples between an input and the output that describes it: 0 for the Kalman
    /// filters; for a filter that smooths over a window, its (group) delay, rounded down.
    fn delay(&self) -> usize {
        0
    }

    /// The group delay in samples, fractional where it is (a moving average of an even
    /// number of samples).
    fn group_delay(&self) -> f64 {
        self.delay() as f64
    }

    /// Back to the state right after construction.
    fn reset(&mut self);

    /// What the filter noticed about its input and changed because of it (a sensor model the
    /// samples contradict, and the fallback taken), in the order it happened. Empty for most.
    fn notices(&self) -> Vec<Notice> {
        Vec::new()
    }

    /// The gyros found faulty and set aside (or, where nothing could replace them, only
    /// reported), in the order found (see [`Screen`]). Empty for a filter without a screen.
    fn faults(&self) -> &[FaultEvent] {
        &[]
    }

    /// Filters a series given as columns (one slice per gyro, all of one length) into `out`
    /// (one per sample), without allocating. Calls on consecutive pieces of a series give
    /// what one call on the whole gives. A sample the filter refuses stops the run.
    fn process_into(&mut self, cols: &[&[f64]], out: &mut [f64]) -> Result<(), SampleError> {
        let len = check_columns(cols, self.width(), out.len())?;
        step_each(self, cols, len, out)
    }

    /// [`Denoiser::process_into`] into a new vector.
    fn process_columns(&mut self, cols: &[&[f64]]) -> Result<Vec<f64>, SampleError> {
        let mut out = vec![0.0; cols.first().map_or(0, |c| c.len())];
        self.process_into(cols, &mut out)?;
        Ok(out)
    }

    /// Filters interleaved frames `zs` (`width()` rates per array sample) into `out` (one
    /// per sample), without allocating.
    fn process_frames_into(&mut self, zs: &[f64], out: &mut [f64]) -> Result<(), SampleError> {
        let w = self.width();
        if w == 0 || !zs.len().is_multiple_of(w) {
            return Err(SampleError::new(
                zs.len() / w.max(1),
                FilterError::Width { expected: w, got: zs.len() % w.max(1) },
            ));
        }
        if out.len() != zs.len() / w {
            return Err(SampleError::shape(FilterError::Output { expected: zs.len() / w, got: out.len() }));
        }
        for (k, (z, o)) in zs.chunks_exact(w).zip(out.iter_mut()).enumerate() {
            *o = self.step(z).map_err(|e| SampleError::new(k, e))?;
        }
        Ok(())
    }

    /// [`Denoiser::process_frames_into`] into a new vector.
    fn process_frames(&mut self, zs: &[f64]) -> Result<Vec<f64>, SampleError> {
        let mut out = vec![0.0; zs.len() / self.width().max(1)];
        self.process_frames_into(zs, &mut out)?;
        Ok(out)
    }
}

/// An offline filter: a whole series in, a whole series out, each output free to use the
/// samples after it (so it has no delay, and cannot stream). Like a [`Denoiser`] it fuses an
/// array into one rate; the series is given as columns, one slice per gyro.
pub trait Smoother: Send {
    /// Gyros per array sample.
    fn width(&self) -> usize;

    /// Smooths the series `cols` (one slice per gyro, all of one length) into `out` (one per
    /// sample). Buffers sized for a length are kept, so calls on series of one length
    /// allocate nothing after the first.
    fn process_into(&mut self, cols: &[&[f64]], out: &mut [f64]) -> Result<(), SampleError>;

    /// [`Smoother::process_into`], calling `progress(samples done)` as it goes (for a long
    /// run's progress bar); by default once, at the end.
    fn process_observed(
        &mut self,
        cols: &[&[f64]],
        out: &mut [f64],
        progress: &mut dyn FnMut(usize),
    ) -> Result<(), SampleError> {
        self.process_into(cols, out)?;
        progress(out.len());
        Ok(())
    }

    /// [`Smoother::process_into`] into a new vector.
    fn process_columns(&mut self, cols: &[&[f64]]) -> Result<Vec<f64>, SampleError> {
        let mut out = vec![0.0; cols.first().map_or(0, |c| c.len())];
        self.process_into(cols, &mut out)?;
        Ok(out)
    }

    /// Samples between an input and the output that describes it: 0 (the whole series is
    /// seen at once).
    fn delay(&self) -> usize {
        0
    }

    /// The gyros its screen set aside over the last series (see [`Denoiser::faults`]).
    fn faults(&self) -> &[FaultEvent] {
        &[]
    }

    /// The smoother as [`std::any::Any`], to reach what a concrete type reports (the
    /// thresholds a wavelet smoother used, say) behind a `Box<dyn Smoother>`.
    fn as_any(&self) -> &dyn std::any::Any;
}

/// The most gyros a frame gathered on the stack holds (more go to the heap, once per call).
pub(crate) const MAX_FRAME: usize = 32;

/// A buffer for one array sample of `width` rates: on the stack when it fits, else on the heap.
pub(crate) fn frame<'a>(stack: &'a mut [f64; MAX_FRAME], heap: &'a mut Vec<f64>, width: usize) -> &'a mut [f64] {
    if width <= MAX_FRAME {
        &mut stack[..width]
    } else {
        heap.resize(width, 0.0);
        heap
    }
}

/// Array sample `k` of `cols` (one slice per gyro) into `z` (one value per column).
#[inline]
pub(crate) fn gather(z: &mut [f64], cols: &[&[f64]], k: usize) {
    for (zi, c) in z.iter_mut().zip(cols) {
        *zi = c[k];
    }
}

/// `each(k, z)` on every array sample `k` of `cols` (one slice per gyro, `len` samples each),
/// gathered into `z` (one value per column). The first error stops the walk, named by its
/// sample.
pub(crate) fn for_each_sample(
    cols: &[&[f64]],
    len: usize,
    z: &mut [f64],
    mut each: impl FnMut(usize, &[f64]) -> Result<(), FilterError>,
) -> Result<(), SampleError> {
    for k in 0..len {
        gather(z, cols, k);
        each(k, z).map_err(|e| SampleError::new(k, e))?;
    }
    Ok(())
}

/// [`Denoiser::process_into`] one [`Denoiser::step`] after the other, on columns of `len`
/// samples already checked (the frame on the stack up to [`MAX_FRAME`] gyros).
pub(crate) fn step_each<D: Denoiser + ?Sized>(
    d: &mut D,
    cols: &[&[f64]],
    len: usize,
    out: &mut [f64],
) -> Result<(), SampleError> {
    let (mut stack, mut heap) = ([0.0; MAX_FRAME], Vec::new());
    let z = frame(&mut stack, &mut heap, cols.len());
    for_each_sample(cols, len, z, |k, z| {
        out[k] = d.step(z)?;
        Ok(())
    })
}

/// Fills the NaN outputs before the first number (a filter's output before any gyro was
/// present) with that first number; None when there is no number at all.
pub fn hold_first(y: &mut [f64]) -> Option<()> {
    let first = y.iter().position(|v| !v.is_nan())?;
    let v = y[first];
    y[..first].fill(v);
    Some(())
}

/// The array's weighted average of each sample of `cols`, a gyro missing (NaN) left out; a
/// sample with every gyro missing takes the last average (the first, at the start). Every
/// sample missing is an error. The series is written into `out` (resized to it), except for
/// a lone gyro of weight 1 whose samples are all finite: it is its own average, and the
/// column itself is returned (no copy; a column holding -0.0 is copied, as the sum 0 + 1 x
/// makes it +0.0).
pub(crate) fn fuse_series<'a>(
    weights: &Weights,
    cols: &[&'a [f64]],
    out: &'a mut Vec<f64>,
) -> Result<&'a [f64], SampleError> {
    let len = cols.first().map_or(0, |c| c.len());
    // Every gyro present at every sample (the common case): the weighted sum a column at a
    // time, each sample's terms added in the same order as `Weights::fuse` adds them (so the
    // same bits), without a pass sample by sample.
    let w = weights.as_slice();
    // A lone gyro of weight 1 with every value finite and none -0 (which the sum from +0
    // would give as +0) is its own average: seen in one pass.
    if let ([c], [wi]) = (cols, w)
        && *wi == 1.0
        && len > 0
        && plain_series::<false, true>(c)
    {
        return Ok(c);
    }
    if len > 0 && cols.len() == w.len() && cols.iter().all(|c| c.len() == len && plain_series::<false, false>(c)) {
        out.clear();
        out.resize(len, 0.0);
        for (c, &wi) in cols.iter().zip(w) {
            for (o, v) in out.iter_mut().zip(c.iter()) {
                *o += wi * v;
            }
        }
        return Ok(out);
    }
    out.resize(len, 0.0);
    let mut avg = Average::new(weights.clone());
    avg.process_into(cols, out)?;
    hold_first(out).ok_or(SampleError::shape(FilterError::AllMissing))?;
    Ok(out)
}

/// Whether every value of `series` is finite, none (with `UNLIKE`) equal to the next and
/// none (with `NO_NEG_ZERO`) -0: the lone-gyro tests of the screen and the column-wise
/// average, each one vectorised pass on every core ([`crate::memory::all_parts`]).
pub(crate) fn plain_series<const UNLIKE: bool, const NO_NEG_ZERO: bool>(series: &[f64]) -> bool {
    let ok = |v: f64| v.is_finite() & (!NO_NEG_ZERO | (v.to_bits() != (-0.0f64).to_bits()));
    crate::memory::all_parts(series, |c| {
        if UNLIKE {
            c.last().is_none_or(|&v| ok(v)) && c.windows(2).fold(true, |all, p| all & ok(p[0]) & (p[0] != p[1]))
        } else {
            c.iter().fold(true, |all, &v| all & ok(v))
        }
    })
}

/// Checks one array sample's width and values.
pub(crate) fn check_sample(z: &[f64], width: usize) -> Result<(), FilterError> {
    if z.len() != width {
        return Err(FilterError::Width { expected: width, got: z.len() });
    }
    if let Some((gyro, &value)) = z.iter().enumerate().find(|(_, v)| v.is_infinite()) {
        return Err(FilterError::Infinite { gyro, value });
    }
    Ok(())
}

/// The weighted average of an array sample; when every gyro is missing, the last one again
/// (None before the first).
#[derive(Debug, Clone)]
pub(crate) struct Fuser {
    weights: Weights,
    last: f64,
}

impl Fuser {
    pub(crate) fn new(weights: Weights) -> Self {
        Self { weights, last: f64::NAN }
    }

    pub(crate) fn width(&self) -> usize {
        self.weights.len()
    }

    pub(crate) fn fuse(&mut self, z: &[f64]) -> Result<Option<f64>, FilterError> {
        check_sample(z, self.weights.len())?;
        let y = self.weights.fuse(z);
        if !y.is_nan() {
            self.last = y;
        }
        Ok(if self.last.is_nan() { None } else { Some(self.last) })
    }

    pub(crate) fn reset(&mut self) {
        self.last = f64::NAN;
    }
}

/// The weighted average of the array, sample by sample (delay 0). When every gyro is missing
/// it repeats the last output.
#[derive(Debug, Clone)]
pub struct Average {
    fuser: Fuser,
}

impl Average {
    /// An average with these weights.
    pub fn new(weights: Weights) -> Self {
        Self { fuser: Fuser::new(weights) }
    }
}

impl Denoiser for Average {
    fn width(&self) -> usize {
        self.fuser.width()
    }

    fn step(&mut self, z: &[f64]) -> Result<f64, FilterError> {
        Ok(self.fuser.fuse(z)?.unwrap_or(f64::NAN))
    }

    fn reset(&mut self) {
        self.fuser.reset();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The fused series a column at a time is, bit for bit, the average sample by sample.
    #[test]
    fn fused_series_equal_the_average_step_by_step() {
        let seed = crate::rng::clock_seed(5);
        for n in [1usize, 2, 4, 7] {
            let mut s = crate::rng::Stream::new(seed, n as u32, 0);
            let cols: Vec<Vec<f64>> = (0..n).map(|_| (0..5_000).map(|_| 3.0 * s.normal() + 0.7).collect()).collect();
            let variances: Vec<f64> = (0..n).map(|_| s.normal().abs() + 0.1).collect();
            let w = Weights::inverse_variance(&variances).expect("valid");
            let view: Vec<&[f64]> = cols.iter().map(Vec::as_slice).collect();
            let mut buf = Vec::new();
            let fast = fuse_series(&w, &view, &mut buf).expect("runs");
            let slow = Average::new(w.clone()).process_columns(&view).expect("runs");
            assert_eq!(fast.len(), slow.len());
            assert!(fast.iter().zip(&slow).all(|(a, b)| a.to_bits() == b.to_bits()), "seed {seed}, {n} gyros");
        }
    }

    #[test]
    fn average_steps_and_batches_alike_and_checks_widths() {
        let mut a = Average::new(Weights::equal(2).expect("n > 0"));
        let zs = [1.0, 3.0, 2.0, f64::NAN, f64::NAN, f64::NAN];
        assert_eq!(a.process_frames(&zs).expect("ok"), vec![2.0, 2.0, 2.0]);
        a.reset();
        let (c0, c1) = ([1.0, 2.0, f64::NAN], [3.0, f64::NAN, f64::NAN]);
        assert_eq!(a.process_columns(&[&c0, &c1]).expect("ok"), vec![2.0, 2.0, 2.0]);
        assert_eq!(a.step(&[1.0]), Err(FilterError::Width { expected: 2, got: 1 }));
        assert!(matches!(a.step(&[1.0, f64::INFINITY]), Err(FilterError::Infinite { gyro: 1, .. })));
        let mut out = [0.0; 2];
        assert!(matches!(
            a.process_frames_into(&zs, &mut out),
            Err(SampleError { source: FilterError::Output { .. }, .. })
        ));
        assert!(matches!(
            a.process_into(&[&c0, &c1], &mut out),
            Err(SampleError { source: FilterError::Output { .. }, .. })
        ));
        assert!(matches!(a.process_into(&[&c0], &mut out), Err(SampleError { source: FilterError::Width { .. }, .. })));
        let inf = [0.0, f64::INFINITY, 0.0];
        let e = a.process_columns(&[&c0, &inf]).expect_err("infinite");
        assert_eq!((e.index, e.to_string()), (1, "sample 2".to_string()));
        a.reset();
        assert!(a.step(&[f64::NAN, f64::NAN]).expect("ok").is_nan());
    }
}
