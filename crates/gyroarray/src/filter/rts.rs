//! The Rauch-Tung-Striebel smoother of the array Kalman filter: offline and non-causal.
//!
//! The array Kalman filter ([`super::ArrayKalman`], the same matrices) runs forward over the
//! whole record and keeps every posterior state and covariance; a backward pass then gives
//! each sample the estimate that uses all samples, before and after it. With A = I:
//! P-_(k+1) = P_k + Q, C_k = P_k (P-_(k+1))^-1 (by a Cholesky solve, never an inverse),
//! X^s_k = X_k + C_k (X^s_(k+1) - X_k), P^s_k = P_k + C_k (P^s_(k+1) - P-_(k+1)) C_k'. This is
//! filterpy's `KalmanFilter.rts_smoother(Xs, Ps)` with F = I (golden test, 1e-9 deg/s).
//!
//! A [`Smoother`], not a [`super::Denoiser`]: an output depends on samples after it, so it
//! cannot stream.
//! Memory: (N + 1)(N + 4) / 2 values per sample for the stored states (160 bytes for 4
//! gyros: 1.6 GB for 1e7 samples); an allocation that fails is an error, not an abort.

use super::kalman::{Core, Engine, KalmanModel, MAX_FIXED, by_size};
use super::linalg::{cholesky, cholesky_solve};
use super::{FilterError, SampleError, Smoother, check_columns, check_sample, for_each_sample};
use nalgebra::{SMatrix, SVector};

/// The RTS smoother of the array Kalman filter with these matrices, as a [`Smoother`].
/// Missing samples (NaN) are skipped by the filter and smoothed over; samples before the
/// first present one get the estimate the later data give them; when no gyro is ever
/// present, every output is NaN. The stored states are kept between calls (allocated once for
/// the longest series).
#[derive(Debug, Clone)]
pub struct RtsSmoother {
    model: KalmanModel,
    xs: Vec<f64>,
    ps: Vec<f64>,
}

impl RtsSmoother {
    /// The smoother of the array Kalman filter of `model`.
    pub fn new(model: &KalmanModel) -> Self {
        Self { model: model.clone(), xs: Vec::new(), ps: Vec::new() }
    }
}

impl Smoother for RtsSmoother {
    fn width(&self) -> usize {
        self.model.gyros()
    }

    fn process_into(&mut self, cols: &[&[f64]], out: &mut [f64]) -> Result<(), SampleError> {
        self.process_observed(cols, out, &mut |_| {})
    }

    /// `progress` is called every 65,536 samples of the forward pass.
    fn process_observed(
        &mut self,
        cols: &[&[f64]],
        out: &mut [f64],
        progress: &mut dyn FnMut(usize),
    ) -> Result<(), SampleError> {
        let len = check_columns(cols, self.model.gyros(), out.len())?;
        if let Err(e) = check_size(self.model.gyros()) {
            return Err(SampleError::shape(FilterError::Unfit(e)));
        }
        let (model, xs, ps) = (&self.model, &mut self.xs, &mut self.ps);
        by_size!(model.gyros(), smooth(model, cols, len, xs, ps, out, progress))
    }

    fn as_any(&self) -> &dyn std::any::Any {
        self
    }
}

/// The smoother runs up to [`MAX_FIXED`] gyros: it keeps (N + 1)(N + 4) / 2 values a sample,
/// 4.7 kB at 32 gyros (4.7 GB for a record of 1e6 samples).
pub(crate) fn check_size(gyros: usize) -> Result<(), crate::ConfigError> {
    if gyros > MAX_FIXED {
        return Err(crate::ConfigError::invalid(
            "smooth",
            format!(
                "the RTS smoother takes up to {MAX_FIXED} gyros ({gyros} here): it keeps every covariance, \
                 (N + 1)(N + 4) / 2 values a sample; use the causal kalman"
            ),
        ));
    }
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn smooth<const N: usize, const S: usize>(
    model: &KalmanModel,
    cols: &[&[f64]],
    len: usize,
    xs: &mut Vec<f64>,
    ps: &mut Vec<f64>,
    out: &mut [f64],
    progress: &mut dyn FnMut(usize),
) -> Result<(), SampleError> {
    let packed = S * (S + 1) / 2;
    let memory = FilterError::Memory { bytes: len.saturating_mul(S + packed).saturating_mul(8) };
    xs.clear();
    ps.clear();
    xs.try_reserve_exact(len.saturating_mul(S)).map_err(|_| SampleError::shape(memory.clone()))?;
    ps.try_reserve_exact(len.saturating_mul(packed)).map_err(|_| SampleError::shape(memory))?;
    // Forward: the filter, keeping each posterior (P by its upper triangle).
    let mut core = Core::<N, S>::new(model, None);
    let mut started = false;
    for_each_sample(cols, len, &mut [0.0; N], |k, z| {
        check_sample(z, N)?;
        started |= z.iter().any(|v| !v.is_nan());
        core.step(z);
        xs.extend(core.x.iter());
        for i in 0..S {
            for j in i..S {
                ps.push(core.p[(i, j)]);
            }
        }
        if (k + 1) % (1 << 16) == 0 {
            progress(k + 1);
        }
        Ok(())
    })?;
    if !started || len == 0 {
        out.fill(f64::NAN);
        return Ok(());
    }
    let unpack = |k: usize| {
        let mut p = SMatrix::<f64, S, S>::zeros();
        let mut it = ps[k * packed..(k + 1) * packed].iter();
        for i in 0..S {
            for j in i..S {
                let v = *it.next().unwrap_or(&0.0);
                p[(i, j)] = v;
                p[(j, i)] = v;
            }
        }
        p
    };
    let state = |k: usize| SVector::<f64, S>::from_column_slice(&xs[k * S..(k + 1) * S]);
    // Backward: (xn, pn) is the smoothed state and covariance at k + 1.
    let mut xn = state(len - 1);
    let mut pn = unpack(len - 1);
    out[len - 1] = xn[N];
    for k in (0..len - 1).rev() {
        let (x, p) = (state(k), unpack(k));
        let pp = p + core.q;
        // C' = (P-)^-1 P (both symmetric); P- = P + Q is positive definite whenever P is. If
        // round-off says otherwise, that step keeps the filter's estimate.
        if let Some(l) = cholesky(&pp) {
            let mut ct = p;
            cholesky_solve(&l, &mut ct);
            let c = ct.transpose();
            xn = x + c * (xn - x);
            let ps_k = p + c * (pn - pp) * ct;
            pn = (ps_k + ps_k.transpose()) * 0.5;
        } else {
            xn = x;
            pn = p;
        }
        out[k] = xn[N];
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::filter::{ArrayKalman, Denoiser, NoiseTuning};

    fn rts_smooth(m: &KalmanModel, cols: &[&[f64]]) -> Result<Vec<f64>, SampleError> {
        RtsSmoother::new(m).process_columns(cols)
    }

    fn model(n: usize) -> KalmanModel {
        let mut t = NoiseTuning::uniform(n, 100.0, 0.7, 200.0, 0.1);
        t.q_omega = Some(1e-3);
        KalmanModel::from_noise(&t).expect("valid")
    }

    /// Array samples of a slow sine with white noise, one vector per gyro.
    fn data(n: usize, len: usize, seed: u64) -> (Vec<f64>, Vec<Vec<f64>>) {
        let mut s = crate::rng::Stream::new(seed, 0, 0);
        let truth: Vec<f64> = (0..len).map(|k| 2.0 * (0.628 * k as f64 / 100.0).sin()).collect();
        let cols = (0..n).map(|_| truth.iter().map(|w| w + 0.2 * s.normal()).collect()).collect();
        (truth, cols)
    }

    fn rmse(a: &[f64], b: &[f64]) -> f64 {
        (a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f64>() / a.len() as f64).sqrt()
    }

    #[test]
    fn the_smoother_beats_the_filter_and_keeps_its_length() {
        for seed in 0..3 {
            let (truth, cols) = data(4, 20_000, seed);
            let refs: Vec<&[f64]> = cols.iter().map(Vec::as_slice).collect();
            let m = model(4);
            let smoothed = rts_smooth(&m, &refs).expect("runs");
            let filtered = ArrayKalman::new(&m).process_columns(&refs).expect("runs");
            assert_eq!(smoothed.len(), truth.len());
            let (es, ef) = (rmse(&smoothed, &truth), rmse(&filtered, &truth));
            // Two-sided use of the data: the error of a random-walk smoother is about 1/sqrt(2)
            // of the filter's at steady state, and it has no lag on the sine.
            assert!(es < 0.8 * ef, "seed {seed}: smoother {es} vs filter {ef}");
        }
    }

    #[test]
    fn missing_samples_are_smoothed_over_and_bad_ones_are_named() {
        let (truth, mut cols) = data(3, 5000, 9);
        for k in (0..5000).step_by(7) {
            cols[k % 3][k] = f64::NAN;
        }
        for c in &mut cols {
            c[2000..2100].fill(f64::NAN);
        }
        let refs: Vec<&[f64]> = cols.iter().map(Vec::as_slice).collect();
        let y = rts_smooth(&model(3), &refs).expect("runs");
        assert!(y.iter().all(|v| v.is_finite()));
        assert!(rmse(&y, &truth) < 0.1, "{}", rmse(&y, &truth));
        cols[1][321] = f64::INFINITY;
        let refs: Vec<&[f64]> = cols.iter().map(Vec::as_slice).collect();
        let e = rts_smooth(&model(3), &refs).unwrap_err();
        assert_eq!(e, SampleError::new(321, FilterError::Infinite { gyro: 1, value: f64::INFINITY }));
        let nan = vec![f64::NAN; 10];
        assert!(rts_smooth(&model(1), &[&nan]).expect("runs").iter().all(|v| v.is_nan()));
        assert!(rts_smooth(&model(1), &[&[]]).expect("runs").is_empty());
        assert!(matches!(
            rts_smooth(&model(2), &[&nan]),
            Err(SampleError { index: 0, source: FilterError::Width { .. } })
        ));
    }

    /// The last smoothed sample is the filter's last estimate (nothing comes after it).
    #[test]
    fn the_last_sample_is_the_filters() {
        let (_, cols) = data(2, 3000, 4);
        let refs: Vec<&[f64]> = cols.iter().map(Vec::as_slice).collect();
        let m = model(2);
        let y = rts_smooth(&m, &refs).expect("runs");
        let mut f = ArrayKalman::new(&m);
        let mut last = 0.0;
        for (a, b) in cols[0].iter().zip(&cols[1]) {
            last = f.step(&[*a, *b]).expect("ok");
        }
        assert_eq!(y[2999], last);
    }
}
