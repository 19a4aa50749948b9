//! Correlation between the gyros of an array: one coefficient or a full matrix, checked
//! positive semi-definite and factored for sampling.

use serde::de::{self, Deserializer, SeqAccess, Visitor};
use serde::{Deserialize, Serialize, Serializer};

/// Correlation of one error source across the gyros of an array.
#[derive(Debug, Clone, PartialEq)]
pub enum Correlation {
    /// The same coefficient rho between every pair of gyros.
    Uniform(f64),
    /// A full N x N correlation matrix (rows).
    Matrix(Vec<Vec<f64>>),
}

impl Default for Correlation {
    fn default() -> Self {
        Self::Uniform(0.0)
    }
}

/// Absolute tolerance on pivots and symmetry for unit-diagonal matrices.
const TOL: f64 = 1e-10;

impl Correlation {
    /// The N x N matrix, row-major, checked: unit diagonal, symmetric, entries in [-1, 1],
    /// positive semi-definite. The error text says what is wrong (the caller adds the key).
    pub fn matrix(&self, n: usize) -> Result<Vec<f64>, String> {
        let m = match self {
            Self::Uniform(rho) => {
                if !rho.is_finite() || rho.abs() > 1.0 {
                    return Err(format!("a correlation coefficient must lie in [-1, 1], got {rho}"));
                }
                if n > 1 && *rho < -1.0 / (n as f64 - 1.0) - TOL {
                    return Err(format!(
                        "with {n} gyros a common coefficient must be >= -1/(N-1) = {:.6} to be positive \
                         semi-definite, got {rho}",
                        -1.0 / (n as f64 - 1.0)
                    ));
                }
                let mut m = vec![*rho; n * n];
                for i in 0..n {
                    m[i * n + i] = 1.0;
                }
                m
            }
            Self::Matrix(rows) => {
                if rows.len() != n || rows.iter().any(|r| r.len() != n) {
                    let shape: Vec<usize> = rows.iter().map(Vec::len).collect();
                    return Err(format!(
                        "expected a {n} x {n} matrix (one row per gyro), got {} rows of lengths {shape:?}",
                        rows.len()
                    ));
                }
                let m: Vec<f64> = rows.iter().flatten().copied().collect();
                for i in 0..n {
                    for j in 0..n {
                        let v = m[i * n + j];
                        if !v.is_finite() || v.abs() > 1.0 + TOL {
                            return Err(format!("entry [{i}][{j}] = {v} is not in [-1, 1]"));
                        }
                        if i == j && (v - 1.0).abs() > TOL {
                            return Err(format!("diagonal entry [{i}][{i}] must be 1, got {v}"));
                        }
                        if (v - m[j * n + i]).abs() > TOL {
                            return Err(format!("not symmetric: [{i}][{j}] = {v} but [{j}][{i}] = {}", m[j * n + i]));
                        }
                    }
                }
                m
            }
        };
        psd_cholesky(&m, n).map(|_| m).map_err(|e| e.to_string())
    }

    /// True when this is the identity (no correlation).
    pub fn is_zero(&self) -> bool {
        match self {
            Self::Uniform(r) => *r == 0.0,
            Self::Matrix(rows) => rows
                .iter()
                .enumerate()
                .all(|(i, r)| r.iter().enumerate().all(|(j, v)| *v == if i == j { 1.0 } else { 0.0 })),
        }
    }
}

/// The matrix is not positive semi-definite.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct NotPsd {
    /// Its smallest eigenvalue.
    pub min_eigenvalue: f64,
}

impl std::fmt::Display for NotPsd {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "not positive semi-definite (smallest eigenvalue {:.6}); a correlation matrix needs all \
             eigenvalues >= 0",
            self.min_eigenvalue
        )
    }
}

/// Lower-triangular L (row-major n x n) with L L^T = m, for a positive semi-definite m.
///
/// A zero pivot (a singular but valid matrix, e.g. rho = -1/(N-1)) gives a zero column. Only
/// +, *, / and sqrt are used, so the factor is the same on every platform.
pub fn psd_cholesky(m: &[f64], n: usize) -> Result<Vec<f64>, NotPsd> {
    let mut l = vec![0.0; n * n];
    for j in 0..n {
        let d = m[j * n + j] - (0..j).map(|k| l[j * n + k] * l[j * n + k]).sum::<f64>();
        if d < -TOL {
            return Err(not_psd(m, n));
        }
        if d <= TOL {
            for i in j + 1..n {
                let v = m[i * n + j] - (0..j).map(|k| l[i * n + k] * l[j * n + k]).sum::<f64>();
                if v.abs() > 1e-7 {
                    return Err(not_psd(m, n));
                }
            }
            continue;
        }
        let ljj = d.sqrt();
        l[j * n + j] = ljj;
        for i in j + 1..n {
            let v = m[i * n + j] - (0..j).map(|k| l[i * n + k] * l[j * n + k]).sum::<f64>();
            l[i * n + j] = v / ljj;
        }
    }
    Ok(l)
}

fn not_psd(m: &[f64], n: usize) -> NotPsd {
    let mat = nalgebra::DMatrix::from_row_slice(n, n, m);
    let min_eigenvalue = mat.symmetric_eigenvalues().iter().copied().fold(f64::INFINITY, f64::min);
    NotPsd { min_eigenvalue }
}

impl Serialize for Correlation {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Self::Uniform(r) => s.serialize_f64(*r),
            Self::Matrix(m) => m.serialize(s),
        }
    }
}

impl<'de> Deserialize<'de> for Correlation {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Correlation;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a correlation coefficient in [-1, 1] or an N x N matrix of them")
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<Correlation, E> {
                Ok(Correlation::Uniform(v))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<Correlation, E> {
                Ok(Correlation::Uniform(v as f64))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<Correlation, E> {
                Ok(Correlation::Uniform(v as f64))
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Correlation, A::Error> {
                let mut rows = Vec::new();
                while let Some(row) = seq.next_element::<Vec<f64>>()? {
                    rows.push(row);
                }
                Ok(Correlation::Matrix(rows))
            }
        }
        d.deserialize_any(V)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn reconstruct(l: &[f64], n: usize) -> Vec<f64> {
        let mut m = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                m[i * n + j] = (0..n).map(|k| l[i * n + k] * l[j * n + k]).sum();
            }
        }
        m
    }

    #[test]
    fn uniform_factors() {
        for (n, rho) in [(1, 0.0), (4, 0.3), (4, -0.2), (4, -1.0 / 3.0), (3, 1.0), (8, 0.9)] {
            let m = Correlation::Uniform(rho).matrix(n).unwrap();
            let l = psd_cholesky(&m, n).unwrap();
            for (a, b) in reconstruct(&l, n).iter().zip(&m) {
                assert!((a - b).abs() < 1e-12, "n={n} rho={rho}");
            }
        }
    }

    #[test]
    fn rejects() {
        assert!(Correlation::Uniform(-0.5).matrix(4).unwrap_err().contains(">= -1/(N-1)"));
        assert!(Correlation::Uniform(1.5).matrix(2).is_err());
        let bad = Correlation::Matrix(vec![vec![1.0, 0.9, -0.9], vec![0.9, 1.0, 0.9], vec![-0.9, 0.9, 1.0]]);
        let e = bad.matrix(3).unwrap_err();
        assert!(e.contains("not positive semi-definite"), "{e}");
        assert!(e.contains("-0.8"), "{e}");
        let asym = Correlation::Matrix(vec![vec![1.0, 0.1], vec![0.2, 1.0]]);
        assert!(asym.matrix(2).unwrap_err().contains("not symmetric"));
        let shape = Correlation::Matrix(vec![vec![1.0, 0.1], vec![0.1, 1.0]]);
        assert!(shape.matrix(3).unwrap_err().contains("3 x 3"));
        let diag = Correlation::Matrix(vec![vec![0.9, 0.1], vec![0.1, 1.0]]);
        assert!(diag.matrix(2).unwrap_err().contains("diagonal"));
    }
}
