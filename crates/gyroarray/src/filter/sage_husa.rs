//! The improved Sage-Husa adaptive filter (MODEL.md section 3, the paper's (16)-(29)) on the
//! array Kalman filter of [`super::kalman`].
//!
//! With the fading weight d_k = (1 - b) / (1 - b^(k+1)) (b the forgetting factor) and
//! lambda = 1 - d_k, the filter re-estimates the measurement noise R as it runs:
//!
//! - [`RUpdate::Paper`], eq. (27): R^ = lambda R^ + d (e e' - H P- H') before the gain; it can
//!   lose positive definiteness (then clipping repairs it);
//! - [`RUpdate::Biased`]: R^ = lambda R^ + d e e' (drops - H P- H'; overestimates R by H P- H');
//! - [`RUpdate::Residual`]: R^ = lambda R^ + d (e+ e+' + H P+ H') after the update, with
//!   e+ = z - H X+: positive definite by construction and unbiased at steady state (it is used
//!   from the next step on);
//! - [`RUpdate::DifferentialScale`] (the default): R = s R0, the scale s from the samples'
//!   components orthogonal to 1 only, differenced over one step.
//!
//! Why the default is not one of the paper's forms: every error of the rate estimate reaches
//! all gyros alike (H's last column is 1), so on a moving input the common mode of the
//! residual carries the filter's tracking lag, which the full-matrix forms take for noise. R^
//! then grows along 1, the gain drops, the lag grows: on the sine 20 sin(0.628 t) deg/s with
//! the true R from the start, the residual form ran away to 5x the oracle's RMSE (R^ 10x the
//! truth after 100 s). The differential components see the noise and the bias errors but
//! never the rate, so the scale they give is immune to motion: within 1% of the oracle static
//! and moving, from R0 100x too large or too small alike (tests/sage_husa.rs). The price: the
//! correlation structure of R is taken from R0 (from the data's own Allan covariance by
//! default), only its scale adapts.
//!
//! Safeguards, each selectable: eigenvalue clipping of R^ to [R_min, R_max] (default 1e-4..1e4
//! times the starting R's mean variance; a cheap Cholesky test first, a Jacobi eigen
//! decomposition only when it fails); a floor on d_k; a start offset k0 (d_k computed at
//! k + k0, so the first sample does not throw the prior away); the innovation test
//! e'e > gamma tr(H P- H' + R^), which fades the process noise up by the ratio f
//! (P- += (f - 1) Q, f at most 100; scaling P- itself, the usual strong-tracking
//! form, blows up the unobservable common-bias direction; off by default); adapting R only (the default) or R and Q (eq. (29), Q^ kept
//! positive semi-definite); the noise means r^ and q^ (eqs. (26), (28)), off by default since
//! they duplicate the bias states. Missing gyros (NaN) make a step a plain Kalman step.
//!
//! The default forgetting factor is 0.99, by measurement (see the tests and BENCHMARKS.md: on
//! a 4-gyro array b = 0.97 costs a few per cent of RMSE against the oracle filter, 0.99 about 1%).

use super::kalman::{KalmanModel, MAX_FIXED, Running, StepInfo, dynamic_supports, engine};
use super::sage_husa_adaptation::SageHusaParams;
pub use super::sage_husa_adaptation::{Adapt, DEFAULT_FORGETTING, RUpdate};
use super::{Denoiser, FilterError};
use crate::error::ConfigError;

/// A parameter builder for [`SageHusa`] (linfa style: set, then `check`).
#[derive(Debug, Clone)]
pub struct SageHusaBuilder {
    model: KalmanModel,
    p: SageHusaParams,
}

impl SageHusaBuilder {
    /// Forgetting factor b, in (0, 1); 0.95..0.99 is the usual range.
    pub fn forgetting(mut self, b: f64) -> Self {
        self.p.b = b;
        self
    }
    /// The form of the R estimate.
    pub fn r_update(mut self, u: RUpdate) -> Self {
        self.p.r_update = u;
        self
    }
    /// Adapt R only, or R and Q.
    pub fn adapt(mut self, a: Adapt) -> Self {
        self.p.adapt = a;
        self
    }
    /// Eigenvalue bounds of R^ as multiples of the starting R's mean variance (tr R0 / N).
    pub fn r_bounds(mut self, lo: f64, hi: f64) -> Self {
        self.p.r_bounds = (lo, hi);
        self
    }
    /// Floor on the fading weight d_k.
    pub fn d_floor(mut self, d: f64) -> Self {
        self.p.d_floor = d;
        self
    }
    /// Start offset k0 of the fading weight.
    pub fn start_offset(mut self, k0: u64) -> Self {
        self.p.start_offset = k0;
        self
    }
    /// The innovation test with threshold gamma (None: off).
    pub fn innovation_test(mut self, gamma: Option<f64>) -> Self {
        self.p.gamma = gamma;
        self
    }
    /// Estimate the noise means r^ and q^ too.
    pub fn estimate_means(mut self, on: bool) -> Self {
        self.p.estimate_means = on;
        self
    }

    /// Checks the parameters and builds the filter.
    pub fn check(self) -> Result<SageHusa, ConfigError> {
        let (model, p) = self.checked()?;
        Ok(SageHusa(Running::new(engine(&model, Some(p)))))
    }

    /// The checked model and parameters.
    pub(crate) fn checked(self) -> Result<(KalmanModel, SageHusaParams), ConfigError> {
        let p = &self.p;
        if !(p.b > 0.0 && p.b < 1.0) {
            return Err(ConfigError::invalid("forgetting", format!("must be in (0, 1), got {}", p.b)));
        }
        let (lo, hi) = p.r_bounds;
        if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && hi > lo) {
            return Err(ConfigError::invalid("r_bounds", format!("need 0 < lo < hi, both finite, got {lo}, {hi}")));
        }
        if !(0.0..=1.0).contains(&p.d_floor) {
            return Err(ConfigError::invalid("d_floor", format!("must be in [0, 1], got {}", p.d_floor)));
        }
        if let Some(g) = p.gamma
            && !(g.is_finite() && g > 0.0)
        {
            return Err(ConfigError::invalid("innovation_test", format!("gamma must be finite and > 0, got {g}")));
        }
        if self.model.gyros() > MAX_FIXED && !dynamic_supports(Some(p)) {
            return Err(ConfigError::invalid(
                "r_update",
                format!(
                    "for more than {MAX_FIXED} gyros ({} here) the Sage-Husa filter adapts R's scale only \
                     (r_update=differential, adapt=r, no innovation test, no noise means)",
                    self.model.gyros()
                ),
            ));
        }
        Ok((self.model, self.p))
    }
}

/// The improved Sage-Husa adaptive filter as a [`Denoiser`].
pub struct SageHusa(pub(crate) Running);

impl SageHusa {
    /// A builder starting from `model`'s matrices, with the defaults: b = 0.99, the
    /// differential-scale R update, adapt R only, R bounds 1e-4..1e4, no d floor, no start
    /// offset, no innovation test, no noise means.
    pub fn builder(model: KalmanModel) -> SageHusaBuilder {
        SageHusaBuilder {
            model,
            p: SageHusaParams {
                b: DEFAULT_FORGETTING,
                r_update: RUpdate::DifferentialScale,
                adapt: Adapt::R,
                r_bounds: (1e-4, 1e4),
                d_floor: 0.0,
                start_offset: 0,
                gamma: None,
                estimate_means: false,
            },
        }
    }

    /// What happened in the last step.
    pub fn info(&self) -> &StepInfo {
        self.0.engine.info()
    }

    /// The current R estimate, row-major NxN.
    pub fn r_estimate(&self) -> Vec<f64> {
        self.0.engine.r_now()
    }

    /// The posterior state and covariance (row-major).
    pub fn state(&self) -> (Vec<f64>, Vec<f64>) {
        self.0.engine.state()
    }
}

impl Denoiser for SageHusa {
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

    #[test]
    fn bad_parameters_name_the_field() {
        let t = super::super::NoiseTuning {
            rate_hz: 100.0,
            arw_deg_sqrt_h: vec![0.7; 2],
            rrw_deg_h_sqrt_h: vec![10.0; 2],
            q_omega: Some(1e-3),
            ..Default::default()
        };
        let m = KalmanModel::from_noise(&t).expect("valid");
        let e = |b: SageHusaBuilder| b.check().err().map(|e| e.field().to_string());
        assert_eq!(e(SageHusa::builder(m.clone()).forgetting(1.0)).as_deref(), Some("forgetting"));
        assert_eq!(e(SageHusa::builder(m.clone()).r_bounds(1.0, 0.5)).as_deref(), Some("r_bounds"));
        assert_eq!(e(SageHusa::builder(m.clone()).d_floor(2.0)).as_deref(), Some("d_floor"));
        assert_eq!(e(SageHusa::builder(m.clone()).innovation_test(Some(-1.0))).as_deref(), Some("innovation_test"));
        assert!(SageHusa::builder(m).check().is_ok());
    }
}
