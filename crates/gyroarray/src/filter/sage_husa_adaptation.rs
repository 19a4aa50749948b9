//! The Sage-Husa adaptation (the paper's (16)-(29)): its checked parameters, the running
//! estimates of R (and optionally Q and the noise means) and the safeguards that keep them
//! positive definite and bounded. [`super::SageHusa`] runs it inside the array Kalman filter's
//! general step; see that type for the forms and why the default is what it is.

use super::linalg::{cholesky, jacobi_eigen, rebuild};
use nalgebra::{SMatrix, SVector};

/// The largest factor the innovation test fades Q up by in one step.
pub(crate) const MAX_INFLATION: f64 = 100.0;

/// The default forgetting factor b.
pub const DEFAULT_FORGETTING: f64 = 0.99;

/// Which form of the R estimate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum RUpdate {
    /// Eq. (27): lambda R + d (e e' - H P- H'), before the gain.
    Paper,
    /// lambda R + d e e', before the gain.
    Biased,
    /// lambda R + d (e+ e+' + H P+ H'), after the update.
    Residual,
    /// R = s R0 with the scale s estimated from the samples' differential part only (the
    /// components orthogonal to 1, which the rate never reaches) and from their change over
    /// one step (which the biases and their slow flicker barely reach):
    /// s = lambda s + d |P (z_k - z_(k-1))|^2 / (2 tr(P R0 P)), with P = I - 1 1'/N; no
    /// update on a step after a missing gyro. The default for N >= 2 (for one gyro it is the
    /// residual form).
    #[default]
    DifferentialScale,
}

crate::named::named_enum!(RUpdate, "r_update", "R update", {
    Paper => "paper", Biased => "biased", Residual => "residual", DifferentialScale => "differential",
});

/// What the filter adapts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Adapt {
    /// R only (default).
    #[default]
    R,
    /// R and Q (eq. (29)).
    RQ,
}

crate::named::named_enum!(Adapt, "adapt", "adaptation", { R => "r", RQ => "rq" });

/// Checked parameters of the adaptation.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct SageHusaParams {
    pub(crate) b: f64,
    pub(crate) r_update: RUpdate,
    pub(crate) adapt: Adapt,
    pub(crate) r_bounds: (f64, f64),
    pub(crate) d_floor: f64,
    pub(crate) start_offset: u64,
    pub(crate) gamma: Option<f64>,
    pub(crate) estimate_means: bool,
}

/// The running state of the adaptation.
pub(crate) struct Adaptive<const N: usize, const S: usize> {
    p: SageHusaParams,
    bpow: f64,
    pub(crate) d: f64,
    r_hat: SMatrix<f64, N, N>,
    r0: SMatrix<f64, N, N>,
    scale: f64,
    /// The last sample with its mean across gyros removed (None: none, or a gyro was missing).
    pub(crate) prev_pz: Option<SVector<f64, N>>,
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
            prev_pz: None,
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
        self.prev_pz = None;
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
            // The gyros' sample-to-sample changes orthogonal to 1: no motion (common to all),
            // no bias (constant over a step), no flicker to speak of (it is slow): white noise.
            let mean = z.sum() / N as f64;
            let pz = z.map(|v| v - mean);
            if let Some(prev) = self.prev_pz {
                let sample = (pz - prev).norm_squared() / (2.0 * self.r0_diff);
                let raw = self.scale * lam + sample * d;
                let s = raw.clamp(self.p.r_bounds.0, self.p.r_bounds.1);
                rc = s != raw;
                self.scale = s;
            }
            self.prev_pz = Some(pz);
            self.r_hat = self.r0 * self.scale;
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
    use super::super::linalg::jacobi_eigen;
    use super::*;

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
}
