//! Fusion weights: one rate out of N gyros, y = sum_i w_i z_i with sum_i w_i = 1.
//!
//! - equal weights 1/N;
//! - inverse-variance weights w_i = (1/s_i^2) / sum_j (1/s_j^2), best for uncorrelated noise;
//! - the optimal (best linear unbiased) weights with correlated noise, w = R^-1 1 / (1^T R^-1 1),
//!   whose output variance is 1 / (1^T R^-1 1). For equal variances s^2 and equal correlation
//!   rho it is s^2 (1 + (N - 1) rho) / N (MODEL.md section 2). When R is singular (a perfectly
//!   correlated pair, a gyro with zero noise) the Moore-Penrose pseudo-inverse takes the place of
//!   R^-1 (eigenvalues below 1e-12 of the largest count as zero).

use crate::error::ConfigError;
use nalgebra::{DMatrix, DVector};

/// Fusion weights of an array, summing to one.
#[derive(Debug, Clone, PartialEq)]
pub struct Weights {
    w: Vec<f64>,
}

impl Weights {
    /// 1/N each.
    pub fn equal(n: usize) -> Result<Self, ConfigError> {
        if n == 0 {
            return Err(ConfigError::invalid("gyros", "an array needs at least one gyro"));
        }
        Ok(Self { w: vec![1.0 / n as f64; n] })
    }

    /// Inverse-variance weights from each gyro's noise variance (any consistent unit).
    pub fn inverse_variance(variances: &[f64]) -> Result<Self, ConfigError> {
        if variances.is_empty() {
            return Err(ConfigError::invalid("variances", "an array needs at least one gyro"));
        }
        if let Some((i, v)) = variances.iter().enumerate().find(|(_, v)| !(v.is_finite() && **v > 0.0)) {
            return Err(ConfigError::invalid(format!("variances[{i}]"), format!("must be finite and > 0, got {v}")));
        }
        let inv: Vec<f64> = variances.iter().map(|v| 1.0 / v).collect();
        let s: f64 = inv.iter().sum();
        Ok(Self { w: inv.iter().map(|v| v / s).collect() })
    }

    /// The optimal weights R^+ 1 / (1^T R^+ 1) for the noise covariance `r` (row-major n x n,
    /// symmetric positive semi-definite).
    pub fn optimal(r: &[f64], n: usize) -> Result<Self, ConfigError> {
        let m = check_covariance(r, n, "r")?;
        let ones = DVector::from_element(n, 1.0);
        let pinv = pseudo_inverse(&m);
        let a = &pinv * &ones;
        let s = ones.dot(&a);
        if !(s.is_finite() && s > 0.0) {
            return Err(ConfigError::invalid("r", "the covariance gives no unbiased combination (1' R+ 1 <= 0)"));
        }
        Ok(Self { w: a.iter().map(|v| v / s).collect() })
    }

    /// The weights.
    pub fn as_slice(&self) -> &[f64] {
        &self.w
    }

    /// Number of gyros.
    pub fn len(&self) -> usize {
        self.w.len()
    }

    /// Never true (an array has at least one gyro); for clippy's len/is_empty pairing.
    pub fn is_empty(&self) -> bool {
        self.w.is_empty()
    }

    /// The fused rate of one array sample; gyros given as NaN (missing) are left out and the
    /// others' weights renormalised. NaN when every gyro is missing.
    pub fn fuse(&self, z: &[f64]) -> f64 {
        let (mut s, mut ws) = (0.0, 0.0);
        let mut all = true;
        for (w, v) in self.w.iter().zip(z) {
            if v.is_nan() {
                all = false;
            } else {
                s += w * v;
                ws += w;
            }
        }
        if all {
            s
        } else if ws != 0.0 {
            s / ws
        } else {
            f64::NAN
        }
    }

    /// The variance of the fused output for noise covariance `r` (row-major): w^T R w.
    pub fn output_variance(&self, r: &[f64]) -> f64 {
        let n = self.w.len();
        let mut s = 0.0;
        for i in 0..n {
            for j in 0..n {
                s += self.w[i] * r.get(i * n + j).copied().unwrap_or(0.0) * self.w[j];
            }
        }
        s
    }
}

/// Checks that `r` is an n x n symmetric matrix of finite numbers with non-negative
/// eigenvalues (to rounding) and returns it.
pub(crate) fn check_covariance(r: &[f64], n: usize, field: &str) -> Result<DMatrix<f64>, ConfigError> {
    if n == 0 {
        return Err(ConfigError::invalid(field, "needs at least one row"));
    }
    if r.len() != n * n {
        return Err(ConfigError::invalid(
            field,
            format!("must be {n} x {n} ({} values), got {} values", n * n, r.len()),
        ));
    }
    if let Some(i) = r.iter().position(|v| !v.is_finite()) {
        return Err(ConfigError::invalid(field, format!("element [{}][{}] is not finite", i / n, i % n)));
    }
    let m = DMatrix::from_row_slice(n, n, r);
    let scale = m.iter().fold(0.0f64, |a, v| a.max(v.abs())).max(f64::MIN_POSITIVE);
    for i in 0..n {
        for j in i + 1..n {
            if (m[(i, j)] - m[(j, i)]).abs() > 1e-9 * scale {
                return Err(ConfigError::invalid(
                    field,
                    format!("must be symmetric: [{i}][{j}] = {} but [{j}][{i}] = {}", m[(i, j)], m[(j, i)]),
                ));
            }
        }
    }
    let m = (&m + m.transpose()) * 0.5;
    let min = m.clone().symmetric_eigenvalues().min();
    if min < -1e-9 * scale {
        return Err(ConfigError::invalid(field, format!("must be positive semi-definite, has eigenvalue {min:e}")));
    }
    Ok(m)
}

/// Moore-Penrose pseudo-inverse of a symmetric PSD matrix (eigenvalues below 1e-12 of the
/// largest are treated as zero).
fn pseudo_inverse(m: &DMatrix<f64>) -> DMatrix<f64> {
    let e = m.clone().symmetric_eigen();
    let top = e.eigenvalues.iter().fold(0.0f64, |a, v| a.max(*v));
    let inv = e.eigenvalues.map(|l| if l > 1e-12 * top { 1.0 / l } else { 0.0 });
    &e.eigenvectors * DMatrix::from_diagonal(&inv) * e.eigenvectors.transpose()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn uniform(n: usize, s2: f64, rho: f64) -> Vec<f64> {
        (0..n * n).map(|k| if k / n == k % n { s2 } else { rho * s2 }).collect()
    }

    #[test]
    fn optimal_weights_with_equal_correlation_are_equal_and_reach_the_closed_form() {
        for (n, rho) in [(4, 0.102), (4, -0.2), (8, 0.5), (1, 0.0)] {
            let r = uniform(n, 2.0, rho);
            let w = Weights::optimal(&r, n).expect("valid");
            for v in w.as_slice() {
                assert!((v - 1.0 / n as f64).abs() < 1e-12);
            }
            let want = 2.0 * (1.0 + (n as f64 - 1.0) * rho) / n as f64;
            assert!((w.output_variance(&r) - want).abs() < 1e-12 * want);
        }
    }

    #[test]
    fn optimal_weights_beat_any_other_combination() {
        // Unequal, correlated noise: the optimum's variance is 1 / (1' R^-1 1), below the
        // equal and inverse-variance weights'.
        let r = vec![1.0, 0.3, 0.1, 0.3, 4.0, -0.5, 0.1, -0.5, 2.0];
        let opt = Weights::optimal(&r, 3).expect("valid");
        let m = DMatrix::from_row_slice(3, 3, &r);
        let inv = m.try_inverse().expect("invertible");
        let best = 1.0 / inv.sum();
        assert!((opt.output_variance(&r) - best).abs() < 1e-12);
        let eq = Weights::equal(3).expect("n > 0").output_variance(&r);
        let iv = Weights::inverse_variance(&[1.0, 4.0, 2.0]).expect("valid").output_variance(&r);
        assert!(best < eq && best < iv, "{best} {eq} {iv}");
        assert!((opt.as_slice().iter().sum::<f64>() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn singular_covariance_uses_the_pseudo_inverse() {
        // Gyros 1 and 2 perfectly correlated, gyro 3 independent.
        let r = vec![1.0, 1.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 1.0];
        let w = Weights::optimal(&r, 3).expect("PSD is fine");
        assert!(w.as_slice().iter().all(|v| v.is_finite()));
        assert!((w.as_slice().iter().sum::<f64>() - 1.0).abs() < 1e-12);
        assert!((w.output_variance(&r) - 0.5).abs() < 1e-12);
    }

    #[test]
    fn bad_covariances_are_rejected_with_the_reason() {
        assert!(Weights::optimal(&[1.0, 2.0, 3.0], 2).unwrap_err().why().contains("4 values"));
        assert!(Weights::optimal(&[1.0, 0.5, 0.4, 1.0], 2).unwrap_err().why().contains("symmetric"));
        assert!(Weights::optimal(&[1.0, 2.0, 2.0, 1.0], 2).unwrap_err().why().contains("semi-definite"));
        assert!(Weights::optimal(&[f64::NAN, 0.0, 0.0, 1.0], 2).unwrap_err().why().contains("finite"));
        assert!(Weights::inverse_variance(&[1.0, 0.0]).is_err());
        assert!(Weights::equal(0).is_err());
    }

    #[test]
    fn missing_gyros_are_left_out() {
        let w = Weights::equal(4).expect("n > 0");
        assert_eq!(w.fuse(&[1.0, 2.0, 3.0, 4.0]), 2.5);
        assert_eq!(w.fuse(&[1.0, f64::NAN, 3.0, f64::NAN]), 2.0);
        assert!(w.fuse(&[f64::NAN; 4]).is_nan());
    }
}
