//! Filters that turn array samples (N rates, deg/s) into one fused, filtered rate, all behind
//! one streaming trait, [`Denoiser`]: `step` one array sample at a time, `reset`, a stated
//! `delay`, and batch helpers on top that allocate nothing per sample.
//!
//! - [`Average`]: a weighted average ([`crate::fusion::Weights`]), no memory, delay 0;
//! - [`ArrayKalman`]: the array Kalman filter of MODEL.md section 2 (N = 1 is the single-gyro
//!   filter);
//! - [`SageHusa`]: the improved Sage-Husa adaptive filter of MODEL.md section 3;
//! - [`rts_smooth`]: the Rauch-Tung-Striebel smoother of the array Kalman filter (offline and
//!   non-causal, so a function over the whole record, not a [`Denoiser`]);
//! - [`MovingAverage`]: a running mean of the average, delay (M-1)/2 ([`RunningMean`] for
//!   one signal, and the centred offline form);
//! - [`CausalWavelet`]: wavelet threshold denoising of a sliding window of the average, in
//!   real time with a chosen delay.
//!
//! A NaN in a slot of an array sample means that gyro is missing at that step: the average
//! leaves it out, the Kalman filters skip its update.

mod adaptive;
mod kalman;
mod linalg;
mod moving_average;
mod rts;
mod sage_husa;
mod wavelet;

pub use kalman::{ArrayKalman, DEFAULT_BANDWIDTH_HZ, KalmanModel, MAX_GYROS, NoiseTuning, StepInfo, q_w_for_bandwidth};
pub use moving_average::{MovingAverage, RunningMean};
pub use rts::rts_smooth;
pub use sage_husa::{Adapt, DEFAULT_FORGETTING, RUpdate, SageHusa, SageHusaBuilder};
pub use wavelet::CausalWavelet;

use crate::fusion::Weights;

/// A failure while filtering (the parameters were fine; the data was not).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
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
    /// A batch's output buffer does not fit its input.
    #[error("the output holds {got} samples, the input has {expected}")]
    Output {
        /// Samples in the input.
        expected: usize,
        /// Room in the output.
        got: usize,
    },
}

/// A streaming filter of array samples.
pub trait Denoiser {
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

    /// Whether the output at a step depends only on samples up to that step.
    fn causal(&self) -> bool {
        true
    }

    /// Back to the state right after construction.
    fn reset(&mut self);

    /// Filters `zs` (interleaved, `width()` rates per sample) into `out` (one per sample),
    /// without allocating.
    fn process_into(&mut self, zs: &[f64], out: &mut [f64]) -> Result<(), FilterError> {
        let w = self.width();
        if w == 0 || !zs.len().is_multiple_of(w) {
            return Err(FilterError::Width { expected: w, got: zs.len() % w.max(1) });
        }
        if out.len() != zs.len() / w {
            return Err(FilterError::Output { expected: zs.len() / w, got: out.len() });
        }
        for (z, o) in zs.chunks_exact(w).zip(out.iter_mut()) {
            *o = self.step(z)?;
        }
        Ok(())
    }

    /// [`Denoiser::process_into`] into a new vector.
    fn process(&mut self, zs: &[f64]) -> Result<Vec<f64>, FilterError> {
        let mut out = vec![0.0; zs.len() / self.width().max(1)];
        self.process_into(zs, &mut out)?;
        Ok(out)
    }
}

/// Runs `f` over array samples given as one slice per gyro (all of one length): one output
/// per sample. `progress(k)` is called every 65,536 samples with the samples done. A sample
/// the filter refuses stops the run: `Err((index, error))`, 0-based.
pub fn run_columns(
    f: &mut dyn Denoiser,
    cols: &[&[f64]],
    progress: impl FnMut(usize),
) -> Result<Vec<f64>, (usize, FilterError)> {
    let mut out = Vec::with_capacity(cols.first().map_or(0, |c| c.len()));
    let mut z = vec![0.0; cols.len()];
    for_each_sample(cols, &mut z, progress, |z| {
        out.push(f.step(z)?);
        Ok(())
    })?;
    Ok(out)
}

/// `each(z)` on every array sample of `cols` (one slice per gyro, all of the first one's
/// length), gathered into `z` (one value per column); `progress(k)` every 65,536 samples
/// with the samples done. The first error stops the walk: `Err((index, error))`, 0-based.
pub(crate) fn for_each_sample(
    cols: &[&[f64]],
    z: &mut [f64],
    mut progress: impl FnMut(usize),
    mut each: impl FnMut(&[f64]) -> Result<(), FilterError>,
) -> Result<(), (usize, FilterError)> {
    let len = cols.first().map_or(0, |c| c.len());
    for k in 0..len {
        for (zi, c) in z.iter_mut().zip(cols) {
            *zi = c[k];
        }
        each(z).map_err(|e| (k, e))?;
        if (k + 1) % (1 << 16) == 0 {
            progress(k + 1);
        }
    }
    Ok(())
}

/// Fills the NaN outputs before the first number (a filter's output before any gyro was
/// present) with that first number; None when there is no number at all.
pub fn hold_first(y: &mut [f64]) -> Option<()> {
    let first = y.iter().position(|v| !v.is_nan())?;
    let v = y[first];
    y[..first].fill(v);
    Some(())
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

    #[test]
    fn average_steps_and_batches_alike_and_checks_widths() {
        let mut a = Average::new(Weights::equal(2).expect("n > 0"));
        let zs = [1.0, 3.0, 2.0, f64::NAN, f64::NAN, f64::NAN];
        assert_eq!(a.process(&zs).expect("ok"), vec![2.0, 2.0, 2.0]);
        assert_eq!(a.step(&[1.0]), Err(FilterError::Width { expected: 2, got: 1 }));
        assert!(matches!(a.step(&[1.0, f64::INFINITY]), Err(FilterError::Infinite { gyro: 1, .. })));
        let mut out = [0.0; 2];
        assert!(matches!(a.process_into(&zs, &mut out), Err(FilterError::Output { .. })));
        a.reset();
        assert!(a.step(&[f64::NAN, f64::NAN]).expect("ok").is_nan());
    }
}
