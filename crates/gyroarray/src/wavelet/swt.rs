//! The stationary wavelet transform: `pywt.swt` and `pywt.iswt` (1-D, `norm=False`).
//!
//! Level l filters the level l-1 approximation, without decimation, with the wavelet's filters
//! upsampled by 2^(l-1) (the "a trous" algorithm), periodic at the ends; the sums are taken in
//! PyWavelets' order, so the coefficients are the same doubles. The inverse is PyWavelets'
//! own: at each level, the average of the two periodization inverses of the even- and
//! odd-indexed halves.

use super::dwt::{edge_sum, extend, idwt_level};
use super::{Mode, Wavelet, WaveletError};
use crate::ConfigError;

/// The deepest SWT level for `n` samples (`pywt.swt_max_level`): how often 2 divides `n`.
pub fn swt_max_level(n: usize) -> usize {
    if n < 2 { 0 } else { n.trailing_zeros() as usize }
}

/// Stationary-transform coefficients, `[(cA_n, cD_n), .., (cA_1, cD_1)]`.
pub type SwtCoeffs = Vec<(Vec<f64>, Vec<f64>)>;

/// `pywt.swt(x, wavelet, level)`: `[(cA_n, cD_n), .., (cA_1, cD_1)]`, each of `x.len()`
/// values. `x.len()` must be a multiple of `2^level`.
pub fn swt(x: &[f64], wavelet: &Wavelet, level: usize) -> Result<SwtCoeffs, ConfigError> {
    let n = x.len();
    let max = swt_max_level(n);
    if level == 0 || level > max {
        return Err(ConfigError::invalid(
            "level",
            format!("the stationary transform of {n} samples takes levels 1..={max} (n must be a multiple of 2^level)"),
        ));
    }
    let mut out = Vec::with_capacity(level);
    let mut a = x.to_vec();
    let (mut left, mut right) = (Vec::new(), Vec::new());
    for l in 1..=level {
        let fstep = 1usize << (l - 1);
        let ca = swt_band(&a, wavelet.dec_lo(), fstep, &mut left, &mut right);
        let cd = swt_band(&a, wavelet.dec_hi(), fstep, &mut left, &mut right);
        out.push((ca.clone(), cd));
        a = ca;
    }
    out.reverse();
    Ok(out)
}

/// One band: `y[o] = sum_t f[t] x[o + F fstep / 2 - t fstep]`, periodic.
fn swt_band(x: &[f64], f: &[f64], fstep: usize, left: &mut Vec<f64>, right: &mut Vec<f64>) -> Vec<f64> {
    let n = x.len();
    let fe = f.len() * fstep;
    let half = fe / 2;
    extend(x, Mode::Periodization, fe, left, right);
    // Every tap inside the signal for (F - 1) fstep <= i <= n - 1.
    let last_tap = (f.len() - 1) * fstep;
    let lo = last_tap.saturating_sub(half).min(n);
    let hi = (n + 1).saturating_sub(half + 1).min(n).max(lo);
    let mut y = vec![0.0; n];
    for o in (0..lo).chain(hi..n) {
        y[o] = edge_sum(x, left, right, f, fstep, Mode::Periodization, o + half);
    }
    for (o, out) in y.iter_mut().enumerate().take(hi).skip(lo) {
        let i = o + half;
        let mut sum = 0.0;
        for (t, &c) in f.iter().enumerate() {
            sum += c * x[i - t * fstep];
        }
        *out = sum;
    }
    y
}

/// `pywt.iswt(coeffs, wavelet)` for coefficients in [`swt`]'s order.
pub fn iswt(coeffs: &[(Vec<f64>, Vec<f64>)], wavelet: &Wavelet) -> Result<Vec<f64>, WaveletError> {
    let Some((first, _)) = coeffs.first() else {
        return Err(WaveletError::Coefficients { index: 0, expected: 1, got: 0 });
    };
    let n = first.len();
    for (index, (a, d)) in coeffs.iter().enumerate() {
        for got in [a.len(), d.len()] {
            if got != n {
                return Err(WaveletError::Coefficients { index, expected: n, got });
            }
        }
    }
    let levels = coeffs.len();
    if levels > swt_max_level(n) {
        return Err(WaveletError::Coefficients { index: 0, expected: n << (levels - swt_max_level(n)), got: n });
    }
    let mut out = first.clone();
    let (mut ea, mut ed, mut oa, mut od) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let (mut x1, mut x2) = (Vec::new(), Vec::new());
    for j in (1..=levels).rev() {
        let step = 1usize << (j - 1);
        let d = &coeffs[levels - j].1;
        for first in 0..step {
            ea.clear();
            ed.clear();
            oa.clear();
            od.clear();
            for (k, idx) in (first..n).step_by(step).enumerate() {
                let (va, vd) = if k % 2 == 0 { (&mut ea, &mut ed) } else { (&mut oa, &mut od) };
                va.push(out[idx]);
                vd.push(d[idx]);
            }
            let m = ea.len();
            x1.resize(2 * m, 0.0);
            x2.resize(2 * m, 0.0);
            idwt_level(&ea, &ed, wavelet, Mode::Periodization, &mut x1);
            idwt_level(&oa, &od, wavelet, Mode::Periodization, &mut x2);
            for (k, idx) in (first..n).step_by(step).enumerate() {
                let rolled = x2[(k + 2 * m - 1) % (2 * m)];
                out[idx] = (x1[k] + rolled) / 2.0;
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Stream;

    #[test]
    fn swt_reconstructs_and_refuses_lengths_it_cannot_take() {
        let mut s = Stream::new(3, 0, 0);
        let x: Vec<f64> = (0..96).map(|_| s.normal()).collect();
        for name in ["haar", "db4", "sym8", "coif1"] {
            let w = Wavelet::new(name).expect("known");
            for level in 1..=5 {
                let c = swt(&x, &w, level).expect("swt");
                assert_eq!(c.len(), level);
                let y = iswt(&c, &w).expect("iswt");
                let err = x.iter().zip(&y).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
                let tol = 1e-12 + 160.0 * crate::wavelet::dwt::tests::orthonormality_defect(&w);
                assert!(err < tol, "{name} level {level}: {err}");
            }
        }
        assert_eq!(swt_max_level(96), 5);
        let w = Wavelet::new("db2").expect("db2");
        assert_eq!(swt(&x, &w, 6).expect_err("too deep").field(), "level");
        assert!(swt(&x[..95], &w, 1).is_err());
    }
}
