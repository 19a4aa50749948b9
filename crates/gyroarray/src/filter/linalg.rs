//! Small dense linear algebra for the fixed-size filters: products, Cholesky factors and
//! solves, a symmetric eigen decomposition (cyclic Jacobi), and the projections that keep a
//! covariance symmetric and positive (semi-)definite. Nothing here allocates except the
//! row-major helpers for matrices of run-time size.

use nalgebra::{SMatrix, SVector};

/// A B' for small fixed sizes (plain loops the compiler unrolls; faster than the generic
/// product at these sizes).
#[inline(always)]
pub(crate) fn mul_abt<const R: usize, const C: usize, const M: usize>(
    a: &SMatrix<f64, R, M>,
    b: &SMatrix<f64, C, M>,
) -> SMatrix<f64, R, C> {
    let mut out = SMatrix::<f64, R, C>::zeros();
    for l in 0..M {
        for j in 0..C {
            let bj = b[(j, l)];
            for i in 0..R {
                out[(i, j)] += a[(i, l)] * bj;
            }
        }
    }
    out
}

/// A B for small fixed sizes.
#[inline(always)]
pub(crate) fn mul_ab<const R: usize, const C: usize, const M: usize>(
    a: &SMatrix<f64, R, M>,
    b: &SMatrix<f64, M, C>,
) -> SMatrix<f64, R, C> {
    let mut out = SMatrix::<f64, R, C>::zeros();
    for j in 0..C {
        for l in 0..M {
            let blj = b[(l, j)];
            for i in 0..R {
                out[(i, j)] += a[(i, l)] * blj;
            }
        }
    }
    out
}

/// Lower Cholesky factor of a symmetric positive definite matrix (None if it is not).
#[inline(always)]
pub(crate) fn cholesky<const M: usize>(a: &SMatrix<f64, M, M>) -> Option<SMatrix<f64, M, M>> {
    factor(a, 0.0)
}

/// The Cholesky factor, None unless every pivot exceeds `floor`.
#[inline(always)]
pub(crate) fn factor<const M: usize>(a: &SMatrix<f64, M, M>, floor: f64) -> Option<SMatrix<f64, M, M>> {
    let mut l = SMatrix::<f64, M, M>::zeros();
    for j in 0..M {
        let mut d = a[(j, j)];
        for k in 0..j {
            d -= l[(j, k)] * l[(j, k)];
        }
        if !(d > floor && d.is_finite()) {
            return None;
        }
        let d = d.sqrt();
        l[(j, j)] = d;
        for i in j + 1..M {
            let mut s = a[(i, j)];
            for k in 0..j {
                s -= l[(i, k)] * l[(j, k)];
            }
            l[(i, j)] = s / d;
        }
    }
    Some(l)
}

/// Whether a symmetric matrix factors with every Cholesky pivot above 1e-11 of the largest
/// diagonal element (positive definite with a condition number well inside f64's reach).
pub(crate) fn well_conditioned<const M: usize>(a: &SMatrix<f64, M, M>) -> bool {
    let top = (0..M).fold(0.0f64, |m, i| m.max(a[(i, i)]));
    factor(a, 1e-11 * top).is_some()
}

/// Solves L L' X = B in place (B: M x C).
#[inline(always)]
pub(crate) fn cholesky_solve<const M: usize, const C: usize>(l: &SMatrix<f64, M, M>, b: &mut SMatrix<f64, M, C>) {
    // One division per row, not per element (divisions are the slow part at these sizes).
    let mut inv = [0.0; M];
    for (i, v) in inv.iter_mut().enumerate() {
        *v = 1.0 / l[(i, i)];
    }
    // Rows outer, right-hand sides inner: the C substitutions run side by side instead of
    // one after another (each alone is a chain of dependent multiply-adds).
    for i in 0..M {
        for k in 0..i {
            let lik = l[(i, k)];
            for c in 0..C {
                b[(i, c)] -= lik * b[(k, c)];
            }
        }
        for c in 0..C {
            b[(i, c)] *= inv[i];
        }
    }
    for i in (0..M).rev() {
        for k in i + 1..M {
            let lki = l[(k, i)];
            for c in 0..C {
                b[(i, c)] -= lki * b[(k, c)];
            }
        }
        for c in 0..C {
            b[(i, c)] *= inv[i];
        }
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

/// Lower Cholesky factor of the n x n matrix `m`, in place (the upper triangle left as it
/// is); false unless positive definite.
pub(crate) fn cholesky_in_place(m: &mut [f64], n: usize) -> bool {
    cholesky_in_place_above(m, n, 0.0)
}

/// [`cholesky_in_place`], false unless every pivot exceeds `floor`.
pub(crate) fn cholesky_in_place_above(m: &mut [f64], n: usize, floor: f64) -> bool {
    for j in 0..n {
        let mut d = m[j * n + j];
        for k in 0..j {
            d -= m[j * n + k] * m[j * n + k];
        }
        if !(d > floor && d.is_finite()) {
            return false;
        }
        let d = d.sqrt();
        m[j * n + j] = d;
        for i in j + 1..n {
            let mut v = m[i * n + j];
            for k in 0..j {
                v -= m[i * n + k] * m[j * n + k];
            }
            m[i * n + j] = v / d;
        }
    }
    true
}

/// Solves L L' y = b in place for column `c` of `b` (n rows of `cols` values).
pub(crate) fn solve_column(l: &[f64], n: usize, b: &mut [f64], cols: usize, c: usize) {
    for i in 0..n {
        let mut v = b[i * cols + c];
        for k in 0..i {
            v -= l[i * n + k] * b[k * cols + c];
        }
        b[i * cols + c] = v / l[i * n + i];
    }
    for i in (0..n).rev() {
        let mut v = b[i * cols + c];
        for k in i + 1..n {
            v -= l[k * n + i] * b[k * cols + c];
        }
        b[i * cols + c] = v / l[i * n + i];
    }
}

/// Solves L L' X = B in place for every column of B at once (B: n rows of `cols` values,
/// row-major; L from [`cholesky_in_place`]): the rows are combined whole, so the `cols`
/// substitutions run side by side in vector lanes.
pub(crate) fn solve_rows(l: &[f64], n: usize, b: &mut [f64], cols: usize) {
    for i in 0..n {
        let (done, rest) = b.split_at_mut(i * cols);
        let row = &mut rest[..cols];
        for k in 0..i {
            let lik = l[i * n + k];
            for (v, w) in row.iter_mut().zip(&done[k * cols..(k + 1) * cols]) {
                *v -= lik * w;
            }
        }
        let inv = 1.0 / l[i * n + i];
        row.iter_mut().for_each(|v| *v *= inv);
    }
    for i in (0..n).rev() {
        let (head, tail) = b.split_at_mut((i + 1) * cols);
        let row = &mut head[i * cols..];
        for k in i + 1..n {
            let lki = l[k * n + i];
            for (v, w) in row.iter_mut().zip(&tail[(k - i - 1) * cols..(k - i) * cols]) {
                *v -= lki * w;
            }
        }
        let inv = 1.0 / l[i * n + i];
        row.iter_mut().for_each(|v| *v *= inv);
    }
}

/// |L^-1 e|^2 = e' (L L')^-1 e (L from [`cholesky_in_place`]), `tmp` n values of scratch.
pub(crate) fn quadratic_form(l: &[f64], n: usize, e: &[f64], tmp: &mut [f64]) -> f64 {
    let mut q = 0.0;
    for i in 0..n {
        let mut v = e[i];
        for k in 0..i {
            v -= l[i * n + k] * tmp[k];
        }
        v /= l[i * n + i];
        tmp[i] = v;
        q += v * v;
    }
    q
}

/// `m` (row-major n x n) made symmetric: (M + M') / 2.
pub(crate) fn symmetrise(m: &[f64], n: usize) -> Vec<f64> {
    let mut out = m.to_vec();
    for i in 0..n {
        for j in 0..n {
            out[i * n + j] = 0.5 * (m[i * n + j] + m[j * n + i]);
        }
    }
    out
}

/// The nearest symmetric matrix with eigenvalues >= floor * the largest (row-major).
pub(crate) fn psd_projection(m: &[f64], n: usize, floor: f64) -> Vec<f64> {
    let d = nalgebra::DMatrix::from_row_slice(n, n, &symmetrise(m, n));
    let e = d.symmetric_eigen();
    let top = e.eigenvalues.iter().fold(0.0f64, |a, v| a.max(*v));
    let l = e.eigenvalues.map(|v| v.max(floor * top).max(0.0));
    let p = &e.eigenvectors * nalgebra::DMatrix::from_diagonal(&l) * e.eigenvectors.transpose();
    let mut out = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..n {
            out[i * n + j] = 0.5 * (p[(i, j)] + p[(j, i)]);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cholesky_solves() {
        let a = SMatrix::<f64, 3, 3>::from_row_slice(&[4.0, 2.0, 0.4, 2.0, 3.0, 0.5, 0.4, 0.5, 2.0]);
        let l = cholesky(&a).expect("SPD");
        let mut b = SMatrix::<f64, 3, 2>::from_row_slice(&[1.0, 0.0, 2.0, 1.0, 3.0, -1.0]);
        let b0 = b;
        cholesky_solve(&l, &mut b);
        assert!((a * b - b0).abs().max() < 1e-14);
        assert!(cholesky(&SMatrix::<f64, 2, 2>::from_row_slice(&[1.0, 2.0, 2.0, 1.0])).is_none());
    }

    #[test]
    fn jacobi_finds_eigenvalues() {
        let a = SMatrix::<f64, 3, 3>::from_row_slice(&[2.0, 1.0, 0.0, 1.0, 2.0, 0.0, 0.0, 0.0, 5.0]);
        let (l, v) = jacobi_eigen(&a);
        let mut ls: Vec<f64> = l.iter().copied().collect();
        ls.sort_by(f64::total_cmp);
        assert!((ls[0] - 1.0).abs() < 1e-12 && (ls[1] - 3.0).abs() < 1e-12 && (ls[2] - 5.0).abs() < 1e-12);
        assert!((rebuild(&l, &v) - a).abs().max() < 1e-12);
    }
}
