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
    let mut out: SwtCoeffs = Vec::with_capacity(level);
    let (mut left, mut right) = (Vec::new(), Vec::new());
    for l in 1..=level {
        let fstep = 1usize << (l - 1);
        let src: &[f64] = if l == 1 { x } else { &out[l - 2].0 };
        let ca = swt_band(src, wavelet.dec_lo(), fstep, &mut left, &mut right);
        let cd = swt_band(src, wavelet.dec_hi(), fstep, &mut left, &mut right);
        out.push((ca, cd));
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
    if hi > lo {
        interior(x, f, fstep, lo + half, &mut y[lo..hi]);
    }
    y
}

/// Outputs per block of the interior kernel.
const BLOCK: usize = 256;

crate::simd::multiversion! {
    /// `y[o] = sum_t f[t] x[i0 + o - t fstep]`, every term inside `x`, taps in order; tap by
    /// tap over blocks of outputs.
    fn interior(x: &[f64], f: &[f64], fstep: usize, i0: usize, y: &mut [f64]) {
        for (b, yb) in y.chunks_mut(BLOCK).enumerate() {
            let base = i0 + b * BLOCK;
            for (t, &c) in f.iter().enumerate() {
                let p = base - t * fstep;
                let src = &x[p..p + yb.len()];
                if t == 0 {
                    for (o, &v) in yb.iter_mut().zip(src) {
                        *o = 0.0 + c * v;
                    }
                } else {
                    for (o, &v) in yb.iter_mut().zip(src) {
                        *o += c * v;
                    }
                }
            }
        }
    }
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
    // PyWavelets' loop, reorganised (the same operations on every value): at level j, for
    // each of the 2^(j-1) interleaved subsequences, the periodization inverse of its even-
    // and of its odd-indexed halves, the second rolled by one, averaged. The subsequences are
    // gathered in one pass (not one pass each), inverted, and scattered back in one pass.
    let mut out = first.clone();
    let half = n / 2;
    let (mut ea, mut ed, mut oa, mut od) = (vec![0.0; half], vec![0.0; half], vec![0.0; half], vec![0.0; half]);
    let (mut x1, mut x2) = (vec![0.0; n], vec![0.0; n]);
    for j in (1..=levels).rev() {
        let (shift, step) = (j - 1, 1usize << (j - 1));
        let m = n / step / 2;
        let d = &coeffs[levels - j].1;
        for (idx, (&v, &dv)) in out.iter().zip(d).enumerate() {
            let (s, k) = (idx & (step - 1), idx >> shift);
            let at = s * m + k / 2;
            if k % 2 == 0 {
                ea[at] = v;
                ed[at] = dv;
            } else {
                oa[at] = v;
                od[at] = dv;
            }
        }
        for s in 0..step {
            let (c, r) = (s * m..(s + 1) * m, 2 * s * m..2 * (s + 1) * m);
            idwt_level(&ea[c.clone()], &ed[c.clone()], wavelet, Mode::Periodization, &mut x1[r.clone()]);
            idwt_level(&oa[c.clone()], &od[c], wavelet, Mode::Periodization, &mut x2[r]);
        }
        for (idx, o) in out.iter_mut().enumerate() {
            let (s, k) = (idx & (step - 1), idx >> shift);
            let back = if k == 0 { 2 * m - 1 } else { k - 1 };
            // x / 2 and x * 0.5 are the same double.
            *o = (x1[2 * s * m + k] + x2[2 * s * m + back]) * 0.5;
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
