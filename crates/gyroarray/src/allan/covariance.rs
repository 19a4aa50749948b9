//! Allan covariance of an array (Vaccaro & Zaki, "Statistical modeling of rate gyros",
//! Sensors 17(2):352, 2017, and the array paper of the same authors).
//!
//! For channels i, j the overlapping Allan covariance at averaging factor m is
//! AVAR_ij(tau) = sum_k D_i(k) D_j(k) / (2 m^2 n) with D(k) = u(k+2m) - 2 u(k+m) + u(k) on each
//! channel's integrated rate (the diagonal is the ordinary OADEV squared). For errors that
//! are correlated across the gyros, every element follows the IEEE 952 model with matrix
//! coefficients: AVAR_ij = N_ij / tau + (2 ln 2 / pi) B_ij + K_ij tau / 3 (+ Q and R terms),
//! where N = the covariance of the white noises (the discrete R = N / dt of the array Kalman
//! filter) and K = the covariance of the rate-random-walk drivers (Q_b = K dt). The diagonal
//! comes from each channel's own weighted fit; each off-diagonal element is a weighted
//! least-squares fit on the terms active in its two channels, weighted by
//! edf / (AVAR_ii AVAR_jj + AVAR_ij^2), the variance of a cross-product estimate. The
//! correlations are N_ij / sqrt(N_ii N_jj) and K_ij / sqrt(K_ii K_jj), clipped to [-1, 1].

use super::fit::basis;
use super::{AllanError, AllanPlan, Curve, Deviation, NoiseFit};
use rayon::prelude::*;

/// Allan covariance matrices at each tau of a plan.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct AllanCovariance {
    /// Number of channels.
    pub channels: usize,
    /// Averaging times, s.
    pub taus: Vec<f64>,
    /// The matrices, one per tau, row-major channels x channels, (deg/s)^2.
    pub matrices: Vec<Vec<f64>>,
    /// Each channel's own curve (the diagonal as deviations, with intervals and noise types).
    pub curves: Vec<Curve>,
}

/// The array's noise covariances fitted from an [`AllanCovariance`].
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct NoiseCovariance {
    /// Number of channels.
    pub channels: usize,
    /// White-noise (ARW) covariance N_ij, (deg/sqrt(s))^2, row-major.
    pub arw: Vec<f64>,
    /// Bias-instability coefficient matrix B_ij, (deg/s)^2.
    pub bias_instability: Vec<f64>,
    /// Rate-random-walk driver covariance K_ij, (deg/s/sqrt(s))^2.
    pub rrw: Vec<f64>,
    /// Correlation of the white noises.
    pub arw_correlation: Vec<f64>,
    /// Correlation of the rate-random-walk drivers.
    pub rrw_correlation: Vec<f64>,
    /// Each channel's own fit.
    pub fits: Vec<NoiseFit>,
}

impl AllanPlan {
    /// The overlapping Allan covariance of several channels of the planned length.
    pub fn covariance(&self, channels: &[&[f64]]) -> Result<AllanCovariance, (usize, AllanError)> {
        let n = channels.len();
        let us = self.integrate_all(channels)?;
        let curves = self.curves_of(&us);
        let matrices = self
            .factors()
            .par_iter()
            .map(|&m| {
                let terms = self.len + 1 - 2 * m;
                let d: Vec<Vec<f64>> =
                    us.iter().map(|u| (0..terms).map(|k| u[k + 2 * m] - 2.0 * u[k + m] + u[k]).collect()).collect();
                let norm = 2.0 * (m * m) as f64 * terms as f64;
                let mut mat = vec![0.0; n * n];
                for i in 0..n {
                    for j in i..n {
                        let s: f64 = d[i].iter().zip(&d[j]).map(|(a, b)| a * b).sum();
                        mat[i * n + j] = s / norm;
                        mat[j * n + i] = s / norm;
                    }
                }
                mat
            })
            .collect();
        Ok(AllanCovariance { channels: n, taus: self.taus(), matrices, curves })
    }
}

impl AllanCovariance {
    /// Fits the noise covariances (see the module docs). Needs an OADEV plan.
    pub fn fit(&self) -> Result<NoiseCovariance, super::FitError> {
        let n = self.channels;
        let fits: Vec<NoiseFit> = self.curves.iter().map(NoiseFit::weighted).collect::<Result<_, _>>()?;
        if self.curves.first().is_some_and(|c| c.deviation != Deviation::Oadev) {
            return Err(super::FitError::Deviation(self.curves[0].deviation.name()));
        }
        let sq = |t: &super::Term| if t.upper_bound_only { 0.0 } else { t.value * t.value };
        let coef =
            |f: &NoiseFit| [sq(&f.quantization), sq(&f.arw), sq(&f.bias_instability), sq(&f.rrw), sq(&f.rate_ramp)];
        let diag: Vec<[f64; 5]> = fits.iter().map(coef).collect();
        let mut c = vec![[0.0f64; 5]; n * n];
        for i in 0..n {
            c[i * n + i] = diag[i];
        }
        for i in 0..n {
            for j in i + 1..n {
                let active: Vec<usize> = (0..5).filter(|&t| diag[i][t] > 0.0 && diag[j][t] > 0.0).collect();
                let est = self.fit_element(i, j, &active);
                c[i * n + j] = est;
                c[j * n + i] = est;
            }
        }
        let pick = |t: usize| -> Vec<f64> { c.iter().map(|v| v[t]).collect() };
        let corr = |m: &[f64]| -> Vec<f64> {
            let mut r = vec![0.0; n * n];
            for i in 0..n {
                for j in 0..n {
                    let d = (m[i * n + i] * m[j * n + j]).sqrt();
                    r[i * n + j] = if i == j {
                        1.0
                    } else if d > 0.0 {
                        (m[i * n + j] / d).clamp(-1.0, 1.0)
                    } else {
                        0.0
                    };
                }
            }
            r
        };
        let (arw, rrw) = (pick(1), pick(3));
        Ok(NoiseCovariance {
            channels: n,
            arw_correlation: corr(&arw),
            rrw_correlation: corr(&rrw),
            arw,
            bias_instability: pick(2),
            rrw,
            fits,
        })
    }

    /// Weighted least squares for one off-diagonal element on the `active` terms.
    fn fit_element(&self, i: usize, j: usize, active: &[usize]) -> [f64; 5] {
        let n = self.channels;
        let mut out = [0.0; 5];
        let k = active.len();
        if k == 0 {
            return out;
        }
        let mut a = vec![0.0; k * k];
        let mut b = vec![0.0; k];
        for (t, mat) in self.matrices.iter().enumerate() {
            // Each curve's point at this tau (a curve may lack some: see the differences'
            // calibration, which drops the taus it cannot unmix).
            let tau = self.taus[t];
            let at = |c: &'_ Curve| -> Option<super::Point> {
                c.points.iter().find(|p| (p.tau_s - tau).abs() <= 1e-9 * tau).copied()
            };
            let (Some(pi), Some(pj)) = (at(&self.curves[i]), at(&self.curves[j])) else { continue };
            if !(pi.edf > 0.0 && pj.edf > 0.0) {
                continue;
            }
            let (vii, vjj, vij) = (mat[i * n + i], mat[j * n + j], mat[i * n + j]);
            let w = pi.edf.min(pj.edf) / (vii * vjj + vij * vij).max(f64::MIN_POSITIVE);
            let row = basis(self.taus[t]);
            for p in 0..k {
                b[p] += w * row[active[p]] * vij;
                for q in 0..k {
                    a[p * k + q] += w * row[active[p]] * row[active[q]];
                }
            }
        }
        // Gaussian elimination with partial pivoting on the small normal system, scaled.
        let scale: Vec<f64> = (0..k).map(|p| a[p * k + p].sqrt().max(f64::MIN_POSITIVE)).collect();
        for p in 0..k {
            b[p] /= scale[p];
            for q in 0..k {
                a[p * k + q] /= scale[p] * scale[q];
            }
        }
        for col in 0..k {
            let piv = (col..k).max_by(|&x, &y| a[x * k + col].abs().total_cmp(&a[y * k + col].abs())).unwrap_or(col);
            if a[piv * k + col].abs() < 1e-12 {
                return out;
            }
            for q in 0..k {
                a.swap(col * k + q, piv * k + q);
            }
            b.swap(col, piv);
            for r in col + 1..k {
                let f = a[r * k + col] / a[col * k + col];
                for q in col..k {
                    a[r * k + q] -= f * a[col * k + q];
                }
                b[r] -= f * b[col];
            }
        }
        let mut x = vec![0.0; k];
        for r in (0..k).rev() {
            x[r] = (b[r] - (r + 1..k).map(|q| a[r * k + q] * x[q]).sum::<f64>()) / a[r * k + r];
        }
        for (p, &t) in active.iter().enumerate() {
            out[t] = x[p] / scale[p];
        }
        out
    }
}
