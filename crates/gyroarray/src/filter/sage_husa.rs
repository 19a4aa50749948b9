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
//! - [`RUpdate::DifferentialScale`] (the default): R = s R0, the scale s from the residual's
//!   components orthogonal to 1 only.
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
//! (P- += (f - 1) Q, f at most [`MAX_INFLATION`]; scaling P- itself, the usual strong-tracking
//! form, blows up the unobservable common-bias direction; off by default); adapting R only (the default) or R and Q (eq. (29), Q^ kept
//! positive semi-definite); the noise means r^ and q^ (eqs. (26), (28)), off by default since
//! they duplicate the bias states. Missing gyros (NaN) make a step a plain Kalman step.
//!
//! The default forgetting factor is 0.99, by measurement (see the tests and BENCHMARKS.md: on
//! a 4-gyro array b = 0.97 costs a few per cent of RMSE against the oracle filter, 0.99 about 1%).

use super::kalman::{KalmanModel, Running, StepInfo, cholesky, engine};
use super::{Denoiser, FilterError};
use crate::error::ConfigError;
use nalgebra::{SMatrix, SVector};

/// The largest factor the innovation test fades Q up by in one step.
pub const MAX_INFLATION: f64 = 100.0;

/// The default forgetting factor b.
pub const DEFAULT_FORGETTING: f64 = 0.99;

/// Which form of the R estimate.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RUpdate {
    /// Eq. (27): lambda R + d (e e' - H P- H'), before the gain.
    Paper,
    /// lambda R + d e e', before the gain.
    Biased,
    /// lambda R + d (e+ e+' + H P+ H'), after the update.
    Residual,
    /// R = s R0 with the scale s estimated, after the update, from the residual's
    /// differential part only (the components orthogonal to 1, which the rate's tracking
    /// error never reaches): s = lambda s + d (|P e+|^2 + tr(P P_bb P)) / tr(P R0 P), with
    /// P = I - 1 1'/N. The default for N >= 2 (for one gyro it is the residual form).
    DifferentialScale,
}

/// What the filter adapts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Adapt {
    /// R only (default).
    R,
    /// R and Q (eq. (29)).
    RQ,
}

/// Checked parameters of the adaptation.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct SageHusaParams {
    b: f64,
    r_update: RUpdate,
    adapt: Adapt,
    r_bounds: (f64, f64),
    d_floor: f64,
    start_offset: u64,
    gamma: Option<f64>,
    estimate_means: bool,
}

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
        Ok(SageHusa(Running::new(engine(&self.model, Some(self.p.clone())))))
    }
}

/// The improved Sage-Husa adaptive filter as a [`Denoiser`].
pub struct SageHusa(Running);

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

/// The running state of the adaptation.
pub(crate) struct Adaptive<const N: usize, const S: usize> {
    p: SageHusaParams,
    bpow: f64,
    pub(crate) d: f64,
    r_hat: SMatrix<f64, N, N>,
    r0: SMatrix<f64, N, N>,
    scale: f64,
    /// tr(P R0 P), P = I - 1 1'/N.
    r0_diff: f64,
    r_lo: f64,
    r_hi: f64,
    /// The largest eigenvalue Q^ may have: the R bound's upper ratio times Q0's mean variance.
    q_hi: f64,
    pub(crate) q_hat: Option<SMatrix<f64, S, S>>,
    pub(crate) q_mean: Option<SVector<f64, S>>,
    pub(crate) r_mean: Option<SVector<f64, N>>,
}

impl<const N: usize, const S: usize> Adaptive<N, S> {
    pub(crate) fn new(p: SageHusaParams, r0: &SMatrix<f64, N, N>, q0: &SMatrix<f64, S, S>) -> Self {
        let mean_var = r0.trace() / N as f64;
        let q_hi = p.r_bounds.1 * (q0.trace() / S as f64).max(f64::MIN_POSITIVE);
        let r0_diff = r0.trace() - r0.sum() / N as f64;
        let mut a = Self {
            bpow: 1.0,
            d: 1.0,
            r_hat: *r0,
            r0: *r0,
            scale: 1.0,
            r0_diff,
            r_lo: p.r_bounds.0 * mean_var,
            r_hi: p.r_bounds.1 * mean_var,
            q_hi,
            q_hat: None,
            q_mean: None,
            r_mean: None,
            p,
        };
        a.reset(r0, q0);
        a
    }

    pub(crate) fn reset(&mut self, r0: &SMatrix<f64, N, N>, q0: &SMatrix<f64, S, S>) {
        self.bpow = self.p.b.powf(self.p.start_offset as f64);
        self.d = 1.0;
        self.r_hat = *r0;
        self.scale = 1.0;
        self.q_hat = (self.p.adapt == Adapt::RQ).then_some(*q0);
        self.q_mean = self.p.estimate_means.then(SVector::zeros);
        self.r_mean = self.p.estimate_means.then(SVector::zeros);
    }

    /// d_k for the next step.
    pub(crate) fn advance(&mut self) {
        self.bpow *= self.p.b;
        self.d = ((1.0 - self.p.b) / (1.0 - self.bpow)).clamp(self.p.d_floor, 1.0);
    }

    /// The R estimate of the pre-gain forms (None for the residual form).
    pub(crate) fn update_r_before(
        &mut self,
        e: &SVector<f64, N>,
        hph: &SMatrix<f64, N, N>,
    ) -> Option<(bool, SMatrix<f64, N, N>)> {
        let lam = 1.0 - self.d;
        let eet = e * e.transpose();
        let r = match self.p.r_update {
            RUpdate::Paper => self.r_hat * lam + (eet - hph) * self.d,
            RUpdate::Biased => self.r_hat * lam + eet * self.d,
            RUpdate::Residual | RUpdate::DifferentialScale => return None,
        };
        let (clipped, r) = clip(&r, self.r_lo, self.r_hi);
        self.r_hat = r;
        Some((clipped, r))
    }

    /// The fading factor of the innovation test (1: not fired).
    pub(crate) fn inflation(&self, e: &SVector<f64, N>, hph: &SMatrix<f64, N, N>, r: &SMatrix<f64, N, N>) -> f64 {
        match self.p.gamma {
            Some(g) => {
                let tr = (hph + r).trace();
                let ete = e.dot(e);
                if ete > g * tr && tr > 0.0 { (ete / (g * tr)).min(MAX_INFLATION) } else { 1.0 }
            }
            None => 1.0,
        }
    }

    /// The estimates that follow the update: the residual R form, Q (29), r^ (26), q^ (28).
    /// Returns (R clipped, Q clipped).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn update_after(
        &mut self,
        z: &SVector<f64, N>,
        e_raw: &SVector<f64, N>,
        x_post: &SVector<f64, S>,
        x_prev: &SVector<f64, S>,
        p_post: &SMatrix<f64, S, S>,
        p_prev: &SMatrix<f64, S, S>,
        k: &SMatrix<f64, S, N>,
        e: &SVector<f64, N>,
        r_out: &mut SMatrix<f64, N, N>,
    ) -> (bool, bool) {
        let (d, lam) = (self.d, 1.0 - self.d);
        let mut rc = false;
        let differential = self.p.r_update == RUpdate::DifferentialScale && N >= 2 && self.r0_diff > 0.0;
        if differential {
            let mut ep = SVector::<f64, N>::zeros();
            for i in 0..N {
                ep[i] = z[i] - x_post[i] - x_post[N];
            }
            let mean = ep.sum() / N as f64;
            let ep2: f64 = ep.iter().map(|v| (v - mean) * (v - mean)).sum();
            let (mut tr, mut all) = (0.0, 0.0);
            for i in 0..N {
                tr += p_post[(i, i)];
                for j in 0..N {
                    all += p_post[(i, j)];
                }
            }
            let sample = (ep2 + tr - all / N as f64) / self.r0_diff;
            let raw = self.scale * lam + sample * d;
            let s = raw.clamp(self.p.r_bounds.0, self.p.r_bounds.1);
            rc = s != raw;
            self.scale = s;
            self.r_hat = self.r0 * s;
            *r_out = self.r_hat;
        } else if matches!(self.p.r_update, RUpdate::Residual | RUpdate::DifferentialScale) {
            let mut ep = SVector::<f64, N>::zeros();
            let mut hph = SMatrix::<f64, N, N>::zeros();
            for i in 0..N {
                ep[i] = z[i] - x_post[i] - x_post[N];
                for j in 0..N {
                    hph[(i, j)] = p_post[(i, j)] + p_post[(i, N)] + p_post[(N, j)] + p_post[(N, N)];
                }
            }
            let r = self.r_hat * lam + (ep * ep.transpose() + hph) * d;
            let (c, r) = clip(&r, self.r_lo, self.r_hi);
            self.r_hat = r;
            *r_out = r;
            rc = c;
        }
        if let Some(rm) = self.r_mean.as_mut() {
            *rm = *rm * lam + e_raw * d;
        }
        let mut qc = false;
        if self.p.adapt == Adapt::RQ {
            let ke = k * e;
            let q_prev = self.q_hat.unwrap_or_else(SMatrix::zeros);
            let q = q_prev * lam + (ke * ke.transpose() + p_post - p_prev) * d;
            let (c, q) = clip_psd(&q, self.q_hi);
            self.q_hat = Some(q);
            qc = c;
        }
        if let Some(qm) = self.q_mean.as_mut() {
            *qm = *qm * lam + (x_post - x_prev) * d;
        }
        (rc, qc)
    }
}

/// Symmetric eigen decomposition by cyclic Jacobi rotations: (eigenvalues, eigenvectors as
/// columns). Small matrices only; no allocation.
pub(crate) fn jacobi_eigen<const M: usize>(a: &SMatrix<f64, M, M>) -> (SVector<f64, M>, SMatrix<f64, M, M>) {
    let mut a = (a + a.transpose()) * 0.5;
    let mut v = SMatrix::<f64, M, M>::identity();
    for _sweep in 0..60 {
        let mut off = 0.0;
        for i in 0..M {
            for j in i + 1..M {
                off += a[(i, j)] * a[(i, j)];
            }
        }
        if off <= 1e-30 * a.iter().map(|x| x * x).sum::<f64>().max(f64::MIN_POSITIVE) {
            break;
        }
        for p in 0..M {
            for q in p + 1..M {
                let apq = a[(p, q)];
                if apq == 0.0 {
                    continue;
                }
                let theta = (a[(q, q)] - a[(p, p)]) / (2.0 * apq);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..M {
                    let (akp, akq) = (a[(k, p)], a[(k, q)]);
                    a[(k, p)] = c * akp - s * akq;
                    a[(k, q)] = s * akp + c * akq;
                }
                for k in 0..M {
                    let (apk, aqk) = (a[(p, k)], a[(q, k)]);
                    a[(p, k)] = c * apk - s * aqk;
                    a[(q, k)] = s * apk + c * aqk;
                }
                for k in 0..M {
                    let (vkp, vkq) = (v[(k, p)], v[(k, q)]);
                    v[(k, p)] = c * vkp - s * vkq;
                    v[(k, q)] = s * vkp + c * vkq;
                }
            }
        }
    }
    (SVector::<f64, M>::from_fn(|i, _| a[(i, i)]), v)
}

/// V diag(f(lambda)) V'.
pub(crate) fn rebuild<const M: usize>(l: &SVector<f64, M>, v: &SMatrix<f64, M, M>) -> SMatrix<f64, M, M> {
    let mut out = SMatrix::<f64, M, M>::zeros();
    for k in 0..M {
        let col = v.column(k);
        out += col * col.transpose() * l[k];
    }
    (out + out.transpose()) * 0.5
}

/// R with its eigenvalues clipped to [lo, hi] (a Cholesky test first; the decomposition only
/// when a bound is crossed). Returns (clipped, R).
fn clip<const M: usize>(r: &SMatrix<f64, M, M>, lo: f64, hi: f64) -> (bool, SMatrix<f64, M, M>) {
    let id = SMatrix::<f64, M, M>::identity();
    let finite = r.iter().all(|v| v.is_finite());
    if finite && cholesky(&(r - id * lo)).is_some() && cholesky(&(id * hi - r)).is_some() {
        return (false, *r);
    }
    if !finite {
        return (true, id * lo);
    }
    let (l, v) = jacobi_eigen(r);
    (true, rebuild(&l.map(|x| x.clamp(lo, hi)), &v))
}

/// Q made positive semi-definite with eigenvalues at most `hi` (a runaway Q^ otherwise
/// inflates P without bound). Returns (clipped, Q).
fn clip_psd<const M: usize>(q: &SMatrix<f64, M, M>, hi: f64) -> (bool, SMatrix<f64, M, M>) {
    if !q.iter().all(|v| v.is_finite()) {
        return (true, SMatrix::zeros());
    }
    let scale = q.trace().abs() / M as f64;
    let id = SMatrix::<f64, M, M>::identity();
    if cholesky(&(q + id * (1e-12 * scale + f64::MIN_POSITIVE))).is_some() && cholesky(&(id * hi - q)).is_some() {
        return (false, *q);
    }
    let (l, v) = jacobi_eigen(q);
    (true, rebuild(&l.map(|x| x.clamp(0.0, hi)), &v))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jacobi_finds_eigenvalues() {
        let a = SMatrix::<f64, 3, 3>::from_row_slice(&[2.0, 1.0, 0.0, 1.0, 2.0, 0.0, 0.0, 0.0, 5.0]);
        let (l, v) = jacobi_eigen(&a);
        let mut ls: Vec<f64> = l.iter().copied().collect();
        ls.sort_by(f64::total_cmp);
        assert!((ls[0] - 1.0).abs() < 1e-12 && (ls[1] - 3.0).abs() < 1e-12 && (ls[2] - 5.0).abs() < 1e-12);
        assert!((rebuild(&l, &v) - a).abs().max() < 1e-12);
    }

    #[test]
    fn clipping_bounds_the_eigenvalues() {
        let a = SMatrix::<f64, 2, 2>::from_row_slice(&[1.0, 2.0, 2.0, 1.0]); // eigenvalues -1, 3
        let (c, r) = clip(&a, 0.1, 2.0);
        assert!(c);
        let (l, _) = jacobi_eigen(&r);
        assert!(l.iter().all(|&x| (0.1 - 1e-12..=2.0 + 1e-12).contains(&x)), "{l}");
        let ok = SMatrix::<f64, 2, 2>::from_row_slice(&[1.0, 0.2, 0.2, 1.0]);
        assert_eq!(clip(&ok, 0.1, 2.0), (false, ok));
    }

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
