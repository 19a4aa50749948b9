//! The array Kalman filter (MODEL.md section 2, the paper's (2)-(15)).
//!
//! State X = [b_1 .. b_N, w] (the gyros' biases and the true rate, deg/s), A = I,
//! H = [I_N | 1_N], so gyro i reads z_i = b_i + w + v_i. Each step: predict (X- = X,
//! P- = P + Q), then update with the array sample: S = H P- H^T + R factored by Cholesky (never
//! inverted), K = P- H^T S^-1, X = X- + K e, and the Joseph form
//! P = (I - K H) P- (I - K H)^T + K R K^T, symmetrised. This is exactly filterpy's
//! `kf.predict(); kf.update(z)` with F = I (the golden tests compare to 1e-9). The output is
//! the w component of the posterior.
//!
//! The common part of the biases and w are not separable with A = I (adding c to every b_i and
//! subtracting it from w changes no measurement): the filter keeps the split its prior gives
//! it. Our choice, documented and used by every tuning here: the biases start at 0 with a small
//! variance (the gyros are taken as calibrated at rest, or their common offset is accepted as
//! part of the rate), the rate starts at the first fused sample with a large one. What the
//! filter learns are the differences between the gyros' biases, which are observable.
//!
//! Two compiled forms of the one step: with every gyro present and no adaptation, a fast form
//! ([`Core::plain`]: P held as column blocks of N lanes, S factored as L D L', the Joseph
//! product multiplied out so it is symmetric to the bit); otherwise the general form (Cholesky
//! L L', missing gyros, the Sage-Husa hooks). They are the same filter to round-off (tested).
//!
//! Sizes: N = 1..=16 gyros, each compiled with fixed-size matrices (no allocation per step);
//! N = 17..=64 on buffers of run-time size allocated once, with the gain frozen once it has
//! settled (`dynamic.rs`: the same filter to round-off, O(N^2) a step instead of O(N^3)).
//! A NaN in an array sample means that gyro is missing: its row is left out of the update
//! (exactly: its innovation and gain are zero and its noise is decoupled); when every gyro is
//! missing only the prediction is made.

mod core;
mod diffuse;
mod dynamic;
mod fast;
mod model;

pub use core::StepInfo;
pub(crate) use core::{Core, Engine};
pub(crate) use dynamic::{Scale as NoiseScale, supports as dynamic_supports};
pub use model::{DEFAULT_BANDWIDTH_HZ, KalmanModel, NoiseTuning};

use super::sage_husa_adaptation::SageHusaParams;
use super::{Denoiser, FilterError, check_sample};

/// The largest array the fixed-size engine is compiled for; larger arrays (up to
/// [`super::MAX_GYROS`]) run the run-time-size engine of `dynamic.rs`.
pub(crate) const MAX_FIXED: usize = 16;

/// `$f::<N, N + 1>(args)` for N = `$n` in 1..=[`MAX_FIXED`] (the sizes every fixed-size
/// filter is compiled for).
macro_rules! by_size {
    ($n:expr, $f:ident($($a:expr),*)) => {
        match $n {
            1 => $f::<1, 2>($($a),*), 2 => $f::<2, 3>($($a),*), 3 => $f::<3, 4>($($a),*),
            4 => $f::<4, 5>($($a),*), 5 => $f::<5, 6>($($a),*), 6 => $f::<6, 7>($($a),*),
            7 => $f::<7, 8>($($a),*), 8 => $f::<8, 9>($($a),*), 9 => $f::<9, 10>($($a),*),
            10 => $f::<10, 11>($($a),*), 11 => $f::<11, 12>($($a),*), 12 => $f::<12, 13>($($a),*),
            13 => $f::<13, 14>($($a),*), 14 => $f::<14, 15>($($a),*), 15 => $f::<15, 16>($($a),*),
            16 => $f::<16, 17>($($a),*),
            _ => unreachable!("callers pass 1..=MAX_FIXED gyros"),
        }
    };
}
pub(crate) use by_size;

/// Builds the engine for the model's N: fixed-size up to [`MAX_FIXED`] gyros, run-time size
/// above (where `adapt` must be one [`dynamic_supports`] accepts: [`super::SageHusaBuilder`]
/// checks).
pub(crate) fn engine(m: &KalmanModel, adapt: Option<SageHusaParams>) -> Box<dyn Engine> {
    fn boxed<const N: usize, const S: usize>(m: &KalmanModel, adapt: Option<SageHusaParams>) -> Box<dyn Engine> {
        Box::new(Core::<N, S>::new(m, adapt))
    }
    if m.gyros() > MAX_FIXED {
        return Box::new(dynamic::Dyn::new(m, adapt.as_ref()));
    }
    by_size!(m.gyros(), boxed(m, adapt))
}

/// The adaptive filters' first stage for the widened model `m`: the fixed-size filter up to
/// [`MAX_FIXED`] gyros, above it the same filter in the limit of its rate random walk,
/// O(N^2) a step (`diffuse.rs`). `adapt`: the differential R scale's parameters, or None.
pub(crate) fn wide_stage(m: &KalmanModel, adapt: Option<SageHusaParams>) -> Running {
    if m.gyros() > MAX_FIXED {
        return Running::new(Box::new(diffuse::Diffuse::new(m, adapt.as_ref())));
    }
    Running::new(engine(m, adapt))
}

/// A fixed-size engine behind the [`Denoiser`] interface: checks each sample, and outputs
/// NaN until the first sample with a gyro present. Shared by [`ArrayKalman`] and
/// [`super::SageHusa`].
pub(crate) struct Running {
    pub(crate) engine: Box<dyn Engine>,
    /// `engine.width()`, asked once (not a second virtual call per step).
    width: usize,
    started: bool,
}

impl Running {
    pub(crate) fn new(engine: Box<dyn Engine>) -> Self {
        Self { width: engine.width(), engine, started: false }
    }
}

impl Denoiser for Running {
    fn width(&self) -> usize {
        self.width
    }

    fn step(&mut self, z: &[f64]) -> Result<f64, FilterError> {
        check_sample(z, self.width)?;
        self.started |= z.iter().any(|v| !v.is_nan());
        let y = self.engine.step(z);
        Ok(if self.started { y } else { f64::NAN })
    }

    fn reset(&mut self) {
        self.engine.reset();
        self.started = false;
    }
}

/// The array Kalman filter as a [`Denoiser`].
pub struct ArrayKalman(pub(crate) Running);

impl ArrayKalman {
    /// A filter with these matrices.
    pub fn new(model: &KalmanModel) -> Self {
        Self(Running::new(engine(model, None)))
    }

    /// What happened in the last step.
    pub fn info(&self) -> &StepInfo {
        self.0.engine.info()
    }

    /// The posterior state and covariance (row-major).
    pub fn state(&self) -> (Vec<f64>, Vec<f64>) {
        self.0.engine.state()
    }
}

impl Denoiser for ArrayKalman {
    fn width(&self) -> usize {
        self.0.width()
    }
    fn step(&mut self, z: &[f64]) -> Result<f64, FilterError> {
        self.0.step(z)
    }
    fn reset(&mut self) {
        self.0.reset()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use model::tests::model;

    #[test]
    fn a_constant_input_is_followed_and_missing_gyros_are_skipped() {
        let mut f = ArrayKalman::new(&model(4));
        let mut y = 0.0;
        for k in 0..2000 {
            let z = if k % 7 == 0 { [1.0, f64::NAN, 1.0, 1.0] } else { [1.0; 4] };
            y = f.step(&z).expect("ok");
        }
        // Within the share the bias random walks take of a common offset (unobservable, see
        // the module docs): here q_b / (q_b + q_w) is about 1%.
        assert!((y - 1.0).abs() < 1e-2, "{y}");
        let y2 = f.step(&[f64::NAN; 4]).expect("ok");
        assert!(f.info().update_skipped && y2.is_finite());
        f.reset();
        assert!(f.step(&[f64::NAN; 4]).expect("ok").is_nan());
    }
}
