//! Discrete wavelet transforms that equal PyWavelets, and wavelet threshold denoising
//! (MODEL.md section 4).
//!
//! - [`Wavelet`]: the orthogonal filter banks of PyWavelets (haar, db1-db20, sym2-sym20,
//!   coif1-coif17), taken from its tables by `tools/oracles/wavelet_banks.py`;
//! - [`Mode`]: its nine signal extension modes;
//! - [`Plan`]: `wavedec` / `waverec` for one signal length, planned once (coefficient lengths,
//!   buffers) and run many times without allocating, coefficients in PyWavelets' order
//!   `[cA_n, cD_n, .., cD_1]`;
//! - [`swt`] / [`iswt`]: the stationary (undecimated) transform, `pywt.swt` / `pywt.iswt`;
//! - [`threshold`]: soft, hard and garrote thresholding, and the threshold rules (universal,
//!   SURE, heuristic SURE, minimax, BayesShrink);
//! - [`WaveletDenoiser`]: the whole offline denoiser, decimated or translation invariant.
//!
//! Every sum is taken in the order PyWavelets' C code takes it (filter taps in its order,
//! the extension values computed by its recurrences), without fused multiply-adds, so the
//! coefficients and the reconstruction equal PyWavelets 1.7 bit for bit; the golden tests
//! (`tests/wavelet_golden.rs`) check that for every wavelet, mode, odd and even lengths and
//! every level.

mod banks;
mod denoise;
mod dwt;
mod swt;
pub mod threshold;

pub use denoise::{DenoiseConfig, NoiseLevel, Transform, WaveletDenoiser};
pub use dwt::{Coeffs, Plan};
pub use swt::{SwtCoeffs, iswt, swt, swt_max_level};
pub use threshold::{Rule, Thresholding};

use crate::ConfigError;
use std::fmt;
use std::str::FromStr;

/// A failure while transforming (the parameters were fine; the data was not).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum WaveletError {
    /// The signal's length is not the one the plan was made for.
    #[error("the signal has {got} samples, the plan was made for {expected}")]
    Length {
        /// Samples the plan expects.
        expected: usize,
        /// Samples given.
        got: usize,
    },
    /// An output buffer does not fit.
    #[error("the output holds {got} values, {expected} are needed")]
    Output {
        /// Values needed.
        expected: usize,
        /// Room given.
        got: usize,
    },
    /// Coefficients that do not come from a decomposition of this shape.
    #[error("coefficient array {index} has {got} values, {expected} expected")]
    Coefficients {
        /// 0-based index in `[cA_n, cD_n, .., cD_1]`.
        index: usize,
        /// Its expected length.
        expected: usize,
        /// Its length.
        got: usize,
    },
    /// A sample is NaN or infinite.
    #[error("sample {index} is {value}, a finite number is needed")]
    NotFinite {
        /// 0-based sample index.
        index: usize,
        /// The value.
        value: f64,
    },
}

/// How a signal is extended past its ends (PyWavelets' `Modes`; `x` is the signal, `n` its
/// length).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Mode {
    /// Zeros: `0 0 | x | 0 0`.
    Zero,
    /// The edge values repeated: `x0 x0 | x | xn xn`.
    Constant,
    /// Mirrored with the edge sample repeated (half-sample symmetric): `x1 x0 | x | xn xn-1`.
    /// PyWavelets' default.
    #[default]
    Symmetric,
    /// Mirrored about the edge sample (whole-sample symmetric): `x2 x1 | x | xn-1 xn-2`.
    Reflect,
    /// Periodic: `xn-1 xn | x | x0 x1`.
    Periodic,
    /// Extrapolated with the first derivative at the edge.
    Smooth,
    /// Half-sample antisymmetric: `-x1 -x0 | x | -xn -xn-1`.
    Antisymmetric,
    /// Whole-sample antisymmetric: `2x0-x2 2x0-x1 | x | 2xn-xn-1 2xn-xn-2`.
    Antireflect,
    /// Periodic with the minimal number of coefficients (`ceil(n/2)` per level); an odd
    /// signal first gets its last sample repeated.
    Periodization,
}

impl Mode {
    /// Every mode, in PyWavelets' order.
    pub const ALL: [Mode; 9] = [
        Mode::Zero,
        Mode::Constant,
        Mode::Symmetric,
        Mode::Periodic,
        Mode::Smooth,
        Mode::Periodization,
        Mode::Reflect,
        Mode::Antisymmetric,
        Mode::Antireflect,
    ];

    /// PyWavelets' name of the mode.
    pub fn name(self) -> &'static str {
        match self {
            Mode::Zero => "zero",
            Mode::Constant => "constant",
            Mode::Symmetric => "symmetric",
            Mode::Reflect => "reflect",
            Mode::Periodic => "periodic",
            Mode::Smooth => "smooth",
            Mode::Antisymmetric => "antisymmetric",
            Mode::Antireflect => "antireflect",
            Mode::Periodization => "periodization",
        }
    }
}

crate::named::serde_by_name!(Mode);

impl fmt::Display for Mode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Mode {
    type Err = ConfigError;

    /// PyWavelets' names, and its short aliases (`zpd`, `cpd`, `sym`, `ppd`, `sp1`, `per`).
    fn from_str(s: &str) -> Result<Self, ConfigError> {
        let lower = s.to_ascii_lowercase();
        let mode = match lower.as_str() {
            "zpd" => Mode::Zero,
            "cpd" => Mode::Constant,
            "sym" => Mode::Symmetric,
            "ppd" => Mode::Periodic,
            "sp1" => Mode::Smooth,
            "per" => Mode::Periodization,
            name => match Mode::ALL.iter().find(|m| m.name() == name) {
                Some(&m) => m,
                None => {
                    let names: Vec<_> = Mode::ALL.iter().map(|m| m.name()).collect();
                    return Err(ConfigError::invalid(
                        "mode",
                        format!("unknown mode {s:?}; one of {}", names.join(", ")),
                    ));
                }
            },
        };
        Ok(mode)
    }
}

/// An orthogonal wavelet's four filters, exactly as PyWavelets holds them.
#[derive(Debug, Clone, PartialEq)]
pub struct Wavelet {
    name: &'static str,
    dec_lo: Vec<f64>,
    dec_hi: Vec<f64>,
    rec_lo: Vec<f64>,
    rec_hi: Vec<f64>,
}

impl Wavelet {
    /// The wavelet of this name (`haar`, `db1`..`db20`, `sym2`..`sym20`, `coif1`..`coif17`;
    /// any letter case).
    pub fn new(name: &str) -> Result<Self, ConfigError> {
        let lower = name.to_ascii_lowercase();
        let Some(&(name, dec_lo)) = banks::BANKS.iter().find(|(n, _)| *n == lower) else {
            return Err(ConfigError::invalid(
                "wavelet",
                format!("unknown wavelet {name:?}; one of haar, db1..db20, sym2..sym20, coif1..coif17"),
            ));
        };
        let f = dec_lo.len();
        let rec_lo: Vec<f64> = dec_lo.iter().rev().copied().collect();
        let rec_hi: Vec<f64> = (0..f).map(|i| if i % 2 == 0 { dec_lo[i] } else { -dec_lo[i] }).collect();
        let dec_hi: Vec<f64> = rec_hi.iter().rev().copied().collect();
        Ok(Self { name, dec_lo: dec_lo.to_vec(), dec_hi, rec_lo, rec_hi })
    }

    /// The names of every wavelet offered, in PyWavelets' order.
    pub fn names() -> impl Iterator<Item = &'static str> {
        banks::BANKS.iter().map(|(n, _)| *n)
    }

    /// Its name (lower case).
    pub fn name(&self) -> &'static str {
        self.name
    }

    /// Filter length (`dec_len` in PyWavelets).
    pub fn len(&self) -> usize {
        self.dec_lo.len()
    }

    /// Never true: every wavelet has at least two taps.
    pub fn is_empty(&self) -> bool {
        self.dec_lo.is_empty()
    }

    /// Decomposition low-pass filter.
    pub fn dec_lo(&self) -> &[f64] {
        &self.dec_lo
    }

    /// Decomposition high-pass filter.
    pub fn dec_hi(&self) -> &[f64] {
        &self.dec_hi
    }

    /// Reconstruction low-pass filter.
    pub fn rec_lo(&self) -> &[f64] {
        &self.rec_lo
    }

    /// Reconstruction high-pass filter.
    pub fn rec_hi(&self) -> &[f64] {
        &self.rec_hi
    }
}

/// One decomposition level of any signal (`pywt.dwt(x, wavelet, mode)`): `(cA, cD)`, each
/// [`dwt_len`] long. Signals shorter than the filter are extended as often as needed, as
/// PyWavelets does; reflect and antireflect need two samples.
pub fn dwt(x: &[f64], wavelet: &Wavelet, mode: Mode) -> Result<(Vec<f64>, Vec<f64>), WaveletError> {
    let need = if matches!(mode, Mode::Reflect | Mode::Antireflect) { 2 } else { 1 };
    if x.len() < need {
        return Err(WaveletError::Length { expected: need, got: x.len() });
    }
    let m = dwt_len(x.len(), wavelet.len(), mode);
    let (mut ca, mut cd) = (vec![0.0; m], vec![0.0; m]);
    dwt::dwt_level(x, wavelet, mode, &mut ca, &mut cd, &mut dwt::Scratch::default());
    Ok((ca, cd))
}

/// One reconstruction level (`pywt.idwt(cA, cD, wavelet, mode)`): [`idwt_len`] samples.
/// `cA` and `cD` must have the same length, and outside periodization at least half the
/// filter's.
pub fn idwt(ca: &[f64], cd: &[f64], wavelet: &Wavelet, mode: Mode) -> Result<Vec<f64>, WaveletError> {
    if cd.len() != ca.len() {
        return Err(WaveletError::Coefficients { index: 1, expected: ca.len(), got: cd.len() });
    }
    let need = if mode == Mode::Periodization { 1 } else { wavelet.len() / 2 };
    if ca.len() < need {
        return Err(WaveletError::Coefficients { index: 0, expected: need, got: ca.len() });
    }
    let mut out = vec![0.0; idwt_len(ca.len(), wavelet.len(), mode)];
    dwt::idwt_level(ca, cd, wavelet, mode, &mut out);
    Ok(out)
}

/// Coefficients per band after one level on `n` samples (`pywt.dwt_coeff_len`).
pub fn dwt_len(n: usize, filter_len: usize, mode: Mode) -> usize {
    match mode {
        Mode::Periodization => n.div_ceil(2),
        _ => (n + filter_len - 1) / 2,
    }
}

/// Samples one inverse level makes from `n` coefficients per band.
pub fn idwt_len(n: usize, filter_len: usize, mode: Mode) -> usize {
    match mode {
        Mode::Periodization => 2 * n,
        _ => (2 * n + 2).saturating_sub(filter_len),
    }
}

/// The deepest useful level for `n` samples (`pywt.dwt_max_level`): the last level at which
/// a filter still fits inside the approximation, `floor(log2(n / (F - 1)))`, 0 for `n < F - 1`.
pub fn max_level(n: usize, filter_len: usize) -> usize {
    if filter_len < 2 || n < filter_len - 1 {
        return 0;
    }
    (n / (filter_len - 1)).ilog2() as usize
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_bank_is_orthonormal_and_names_parse() {
        let names: Vec<_> = Wavelet::names().collect();
        assert_eq!(names.len(), 57);
        for name in names {
            let w = Wavelet::new(&name.to_uppercase()).expect("known");
            let energy: f64 = w.dec_lo().iter().map(|v| v * v).sum();
            assert!((energy - 1.0).abs() < 1e-9, "{name}: {energy}");
            let dc: f64 = w.dec_lo().iter().sum();
            assert!((dc - std::f64::consts::SQRT_2).abs() < 1e-9, "{name}: {dc}");
            // The high-pass filter is orthogonal to the low-pass one at every even shift.
            let f = w.len();
            for shift in (0..f).step_by(2) {
                let dot: f64 = (0..f - shift).map(|i| w.dec_lo()[i + shift] * w.dec_hi()[i]).sum();
                assert!(dot.abs() < 1e-9, "{name} shift {shift}: {dot}");
            }
        }
        assert_eq!(Wavelet::new("db4").expect("db4").len(), 8);
        assert_eq!(Wavelet::new("coif17").expect("coif17").len(), 102);
        let e = Wavelet::new("db42").expect_err("unknown");
        assert_eq!(e.field(), "wavelet");
        assert!(e.why().contains("db42"), "{e}");
    }

    #[test]
    fn modes_parse_by_name_and_alias() {
        for m in Mode::ALL {
            assert_eq!(m.name().parse::<Mode>().expect("name"), m);
        }
        assert_eq!("per".parse::<Mode>().expect("alias"), Mode::Periodization);
        assert_eq!("Symmetric".parse::<Mode>().expect("case"), Mode::Symmetric);
        assert!("mirror".parse::<Mode>().expect_err("unknown").why().contains("symmetric"));
    }

    #[test]
    fn lengths_follow_pywavelets() {
        // pywt.dwt_max_level(1000, 8) == 7, (7, 8) == 0, (14, 8) == 1, (13, 8) == 0, (1, 2) == 0;
        // dwt_coeff_len(1000, 8, 'symmetric') == 503, 'periodization' 500; (1001, 8, 'per') == 501.
        assert_eq!(max_level(1000, 8), 7);
        assert_eq!(max_level(7, 8), 0);
        assert_eq!(max_level(14, 8), 1);
        assert_eq!(max_level(13, 8), 0);
        assert_eq!(max_level(1, 2), 0);
        assert_eq!(dwt_len(1000, 8, Mode::Symmetric), 503);
        assert_eq!(dwt_len(1000, 8, Mode::Periodization), 500);
        assert_eq!(dwt_len(1001, 8, Mode::Periodization), 501);
        assert_eq!(idwt_len(503, 8, Mode::Symmetric), 1000);
        assert_eq!(idwt_len(500, 8, Mode::Periodization), 1000);
    }
}
