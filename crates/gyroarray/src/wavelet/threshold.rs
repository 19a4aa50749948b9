//! Thresholding and threshold rules for wavelet denoising.
//!
//! Thresholding follows `pywt.threshold`: soft `x * max(1 - t/|x|, 0)`, hard (`|x| < t` to
//! zero), non-negative garrote `x * max(1 - t^2/x^2, 0)`; the one difference is a zero
//! coefficient under a zero threshold, which stays 0 here (PyWavelets gives NaN).
//!
//! The rules (each gives the threshold for one band of detail coefficients, `sigma` the
//! noise standard deviation there):
//! - universal (VisuShrink, Donoho and Johnstone 1994): `sigma sqrt(2 ln n)`, `n` the signal
//!   length;
//! - SURE (`rigrsure` in MATLAB): the threshold minimising Stein's unbiased risk estimate on
//!   the band scaled by `1/sigma`;
//! - heuristic SURE (`heursure`): universal when the band looks like noise
//!   (`(|x|^2 - n)/n < log2(n)^1.5 / sqrt(n)`), otherwise the smaller of SURE and universal;
//! - minimax (`minimaxi`): `sigma (0.3936 + 0.1829 log2 n)` for n > 32, 0 below;
//! - BayesShrink (Chang, Yu and Vetterli 2000, as scikit-image computes it):
//!   `sigma^2 / sqrt(max(mean(x^2) - sigma^2, eps))`.
//!
//! The noise is estimated robustly as `median(|cD|) / 0.6745`.

use crate::ConfigError;
use std::str::FromStr;

/// How a coefficient is shrunk by a threshold.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Thresholding {
    /// `x * max(1 - t/|x|, 0)`: everything shrinks by t.
    #[default]
    Soft,
    /// Zero below t, unchanged above.
    Hard,
    /// Non-negative garrote, `x * max(1 - t^2/x^2, 0)`: between the two.
    Garrote,
}

crate::named::serde_by_name!(Thresholding);
crate::named::serde_by_name!(Rule);

impl Thresholding {
    /// Its name: `soft`, `hard` or `garrote`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Soft => "soft",
            Self::Hard => "hard",
            Self::Garrote => "garrote",
        }
    }

    /// One coefficient, thresholded by `t`.
    #[inline]
    pub fn value(self, x: f64, t: f64) -> f64 {
        let m = x.abs();
        match self {
            Thresholding::Hard => {
                if m < t {
                    0.0
                } else {
                    x
                }
            }
            Thresholding::Soft => x * shrink(1.0 - t / m, m),
            Thresholding::Garrote => x * shrink(1.0 - (t * t) / (m * m), m),
        }
    }

    /// A band, thresholded by `t` in place.
    pub fn apply(self, band: &mut [f64], t: f64) {
        match self {
            Thresholding::Hard => apply_hard(band, t),
            Thresholding::Soft => apply_soft(band, t),
            Thresholding::Garrote => apply_garrote(band, t),
        }
    }
}

crate::simd::multiversion! {
    fn apply_hard(band: &mut [f64], t: f64) {
        for v in band {
            *v = Thresholding::Hard.value(*v, t);
        }
    }
}

crate::simd::multiversion! {
    fn apply_soft(band: &mut [f64], t: f64) {
        for v in band {
            *v = Thresholding::Soft.value(*v, t);
        }
    }
}

crate::simd::multiversion! {
    fn apply_garrote(band: &mut [f64], t: f64) {
        for v in band {
            *v = Thresholding::Garrote.value(*v, t);
        }
    }
}

/// `numpy.clip(r, 0, None)` of the factor `r` of a coefficient of magnitude `m`; a zero
/// coefficient keeps its value (PyWavelets: NaN when t = 0 too).
#[inline(always)]
fn shrink(r: f64, m: f64) -> f64 {
    if r >= 0.0 {
        r
    } else if m == 0.0 {
        1.0
    } else {
        0.0
    }
}

impl FromStr for Thresholding {
    type Err = ConfigError;

    fn from_str(s: &str) -> Result<Self, ConfigError> {
        match s.to_ascii_lowercase().as_str() {
            "soft" => Ok(Self::Soft),
            "hard" => Ok(Self::Hard),
            "garrote" | "garotte" => Ok(Self::Garrote),
            _ => Err(ConfigError::invalid(
                "thresholding",
                format!("unknown thresholding {s:?}; one of soft, hard, garrote"),
            )),
        }
    }
}

/// How the threshold of a band is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Rule {
    /// `sigma sqrt(2 ln n)` (VisuShrink).
    #[default]
    Universal,
    /// Stein's unbiased risk estimate, minimised per band.
    Sure,
    /// SURE unless the band looks like pure noise, then universal.
    HeurSure,
    /// The minimax threshold of Donoho and Johnstone.
    Minimax,
    /// BayesShrink: `sigma^2 / sigma_x` per band.
    Bayes,
}

impl FromStr for Rule {
    type Err = ConfigError;

    fn from_str(s: &str) -> Result<Self, ConfigError> {
        match s.to_ascii_lowercase().as_str() {
            "universal" | "visushrink" | "sqtwolog" => Ok(Self::Universal),
            "sure" | "rigrsure" => Ok(Self::Sure),
            "heursure" => Ok(Self::HeurSure),
            "minimax" | "minimaxi" => Ok(Self::Minimax),
            "bayes" | "bayesshrink" => Ok(Self::Bayes),
            _ => Err(ConfigError::invalid(
                "threshold",
                format!("unknown threshold rule {s:?}; one of universal, sure, heursure, minimax, bayes"),
            )),
        }
    }
}

impl Rule {
    /// Its name: `universal`, `sure`, `heursure`, `minimax` or `bayes`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Universal => "universal",
            Self::Sure => "sure",
            Self::HeurSure => "heursure",
            Self::Minimax => "minimax",
            Self::Bayes => "bayes",
        }
    }

    /// The threshold for `band`, noise `sigma` in it, the signal `n` samples long.
    /// `scratch` is reused for sorting.
    pub fn threshold(self, band: &[f64], sigma: f64, n: usize, scratch: &mut Vec<f64>) -> f64 {
        match self {
            Rule::Universal => universal(sigma, n),
            Rule::Minimax => minimax(sigma, n),
            Rule::Sure => sure(band, sigma, scratch),
            Rule::HeurSure => heursure(band, sigma, scratch),
            Rule::Bayes => bayes(band, sigma),
        }
    }
}

/// `numpy.median(|band|)`, sorting a copy in `scratch` (0 for an empty band). A long band
/// has its middle found on every core first ([`bracketed_median_abs`]): the same order
/// statistics, so the same bits.
pub fn median_abs(band: &[f64], scratch: &mut Vec<f64>) -> f64 {
    if band.len() >= BRACKETED
        && let Some(m) = bracketed_median_abs(band)
    {
        return m;
    }
    selected_median_abs(band, scratch)
}

/// Bands at least this long look for their median by [`bracketed_median_abs`].
const BRACKETED: usize = 1 << 18;

/// [`median_abs`] by selection in a copy of the whole band, on one core.
fn selected_median_abs(band: &[f64], scratch: &mut Vec<f64>) -> f64 {
    scratch.clear();
    scratch.extend(band.iter().map(|v| v.abs()));
    let n = scratch.len();
    if n == 0 {
        return 0.0;
    }
    let k = n / 2;
    let (low, &mut mid, _) = scratch.select_nth_unstable_by(k, f64::total_cmp);
    if n % 2 == 1 {
        return mid;
    }
    let below = low.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    (below + mid) / 2.0
}

/// The median of |band| from a bracket: a strided sample of 2^14 values, sorted, gives two
/// bounds about its middle (four standard deviations of the sample median's rank either
/// side); one pass over the band on every core counts the values below the lower bound and
/// gathers those between the bounds (a few per cent of the band); the middle ranks are then
/// selected among those. Every |v| below the bracket orders before every one in it, and
/// those before every one above it (NaN last, as `total_cmp` orders it), so the ranks are
/// the whole band's and the values its order statistics: exactly what selection in the whole
/// band gives. None (select in the whole band) when the middle falls outside the bracket
/// (a band whose sample misleads) or the sample holds a NaN.
fn bracketed_median_abs(band: &[f64]) -> Option<f64> {
    use crate::memory::PART;
    use rayon::prelude::*;
    const SAMPLE: usize = 1 << 14;
    let n = band.len();
    let k = n / 2;
    // The ranks the median needs: k, and k - 1 for an even length.
    let first = if n.is_multiple_of(2) { k - 1 } else { k };
    let mut sample: Vec<f64> = band.iter().step_by((n / SAMPLE).max(1)).map(|v| v.abs()).collect();
    if sample.iter().any(|v| v.is_nan()) {
        return None;
    }
    sample.sort_unstable_by(f64::total_cmp);
    let m = sample.len();
    // The sample median's rank has a standard deviation of sqrt(m) / 2.
    let spread = 2 * (m as f64).sqrt() as usize + 8;
    let (lo, hi) = (sample[(m / 2).saturating_sub(spread)], sample[(m / 2 + spread).min(m - 1)]);
    // Without a branch per value (half of them fall below, at random): each |v| is written
    // at the end of the gathered ones and kept by advancing past it when it is inside.
    let (below, mut inside) = band
        .par_chunks(PART)
        .fold(
            || (0usize, Vec::new()),
            |(mut below, mut kept): (usize, Vec<f64>), c| {
                let mut j = kept.len();
                kept.resize(j + c.len(), 0.0);
                for v in c {
                    let a = v.abs();
                    below += usize::from(a < lo);
                    kept[j] = a;
                    j += usize::from((a >= lo) & (a <= hi));
                }
                kept.truncate(j);
                (below, kept)
            },
        )
        .reduce(
            || (0, Vec::new()),
            |(b1, mut v1), (b2, v2)| {
                v1.extend_from_slice(&v2);
                (b1 + b2, v1)
            },
        );
    if first < below || k >= below + inside.len() {
        return None;
    }
    let (low, &mut mid, _) = inside.select_nth_unstable_by(k - below, f64::total_cmp);
    if n % 2 == 1 {
        return Some(mid);
    }
    // Rank k - 1 is the largest of those before rank k: in the bracket, as `first >= below`.
    let prev = low.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    Some((prev + mid) / 2.0)
}

/// The robust noise estimate of a band of detail coefficients, `median(|d|) / 0.6745`.
pub fn noise_sigma(band: &[f64], scratch: &mut Vec<f64>) -> f64 {
    median_abs(band, scratch) / 0.6745
}

/// `sigma sqrt(2 ln n)`.
pub fn universal(sigma: f64, n: usize) -> f64 {
    sigma * (2.0 * (n as f64).ln()).sqrt()
}

/// `sigma (0.3936 + 0.1829 log2 n)`, 0 for n <= 32.
pub fn minimax(sigma: f64, n: usize) -> f64 {
    if n <= 32 { 0.0 } else { sigma * (0.3936 + 0.1829 * (n as f64).log2()) }
}

/// The SURE threshold of `band` (noise `sigma`): for the band scaled to unit noise, the
/// |x| that minimises `n - 2 #{|x_i| <= t} + sum min(x_i^2, t^2)`; 0 for an empty band or
/// no noise.
pub fn sure(band: &[f64], sigma: f64, scratch: &mut Vec<f64>) -> f64 {
    let n = band.len();
    if n == 0 || sigma <= 0.0 {
        return 0.0;
    }
    scratch.clear();
    scratch.extend(band.iter().map(|v| (v / sigma) * (v / sigma)));
    scratch.sort_unstable_by(f64::total_cmp);
    let nf = n as f64;
    let (mut cum, mut best, mut best_risk) = (0.0, 0.0, f64::INFINITY);
    for (k, &s) in scratch.iter().enumerate() {
        cum += s;
        let risk = (nf - 2.0 * (k + 1) as f64 + cum + (n - 1 - k) as f64 * s) / nf;
        if risk < best_risk {
            best_risk = risk;
            best = s;
        }
    }
    best.sqrt() * sigma
}

/// Heuristic SURE: universal when the band's energy is within noise of `n sigma^2`, else the
/// smaller of SURE and universal (with `n` the band's length, as MATLAB's `heursure`).
pub fn heursure(band: &[f64], sigma: f64, scratch: &mut Vec<f64>) -> f64 {
    let n = band.len();
    if n == 0 || sigma <= 0.0 {
        return 0.0;
    }
    let nf = n as f64;
    let energy: f64 = band.iter().map(|v| (v / sigma) * (v / sigma)).sum();
    let eta = (energy - nf) / nf;
    let crit = nf.log2().powf(1.5) / nf.sqrt();
    let uni = universal(sigma, n);
    if eta < crit { uni } else { uni.min(sure(band, sigma, scratch)) }
}

/// BayesShrink's `sigma^2 / sqrt(max(mean(band^2) - sigma^2, eps))` (a band with no signal
/// above the noise gets a threshold that removes it).
pub fn bayes(band: &[f64], sigma: f64) -> f64 {
    if band.is_empty() {
        return 0.0;
    }
    let var = sigma * sigma;
    let mean_sq = band.iter().map(|v| v * v).sum::<f64>() / band.len() as f64;
    var / (mean_sq - var).max(f64::EPSILON).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Stream;

    /// The median found from a bracket on every core is the whole band's selection, bit for
    /// bit: fresh random bands, odd and even, heavy ties (quantised values, zeros), a band
    /// whose strided sample misleads (the bracket misses: the whole band's selection), NaN
    /// in and out of the sample.
    #[test]
    fn the_bracketed_median_is_the_selected_one() {
        let mut s = Stream::new(19, 0, 0);
        let mut scratch = Vec::new();
        let same = |band: &[f64], scratch: &mut Vec<f64>| {
            let want = selected_median_abs(band, scratch);
            let got = median_abs(band, scratch);
            assert_eq!(got.to_bits(), want.to_bits(), "{} values: {got} against {want}", band.len());
            bracketed_median_abs(band).is_some()
        };
        let mut bracketed = 0;
        for case in 0..12 {
            let n = BRACKETED + (s.uniform() * 200_000.0) as usize + case % 2;
            let band: Vec<f64> = match case % 4 {
                0 => (0..n).map(|_| s.normal()).collect(),
                1 => (0..n).map(|_| (s.normal() * 3.0).round() / 4.0).collect(),
                2 => (0..n).map(|_| if s.uniform() < 0.6 { 0.0 } else { -s.normal() }).collect(),
                _ => (0..n).map(|_| s.normal() * 1e-3 + if s.uniform() < 0.5 { 5.0 } else { -5.0 }).collect(),
            };
            bracketed += usize::from(same(&band, &mut scratch));
        }
        assert!(bracketed >= 10, "the bracket held in {bracketed} of 12 plain bands");
        // Every value the sample sees is 0, the others large: the bracket misses.
        let n = 1 << 19;
        let step = n / (1 << 14);
        let misled: Vec<f64> = (0..n).map(|k| if k % step == 0 { 0.0 } else { 1.0 + k as f64 }).collect();
        assert!(!same(&misled, &mut scratch));
        // NaN outside the sample (ordered last), then in it.
        let mut band: Vec<f64> = (0..n + 1).map(|_| s.normal()).collect();
        band[step + 1] = f64::NAN;
        same(&band, &mut scratch);
        band[0] = f64::NAN;
        assert!(!same(&band, &mut scratch));
    }

    /// SURE's risk at threshold t, straight from its definition.
    fn risk(x: &[f64], t: f64) -> f64 {
        let n = x.len() as f64;
        let kept = x.iter().filter(|v| v.abs() <= t).count() as f64;
        n - 2.0 * kept + x.iter().map(|v| (v * v).min(t * t)).sum::<f64>()
    }

    #[test]
    fn sure_picks_the_threshold_of_least_risk() {
        let mut s = Stream::new(11, 0, 0);
        let mut scratch = Vec::new();
        for case in 0..20 {
            // Sparse signal in unit noise: a few large coefficients.
            let x: Vec<f64> = (0..200).map(|i| s.normal() + if i % (7 + case) == 0 { 6.0 } else { 0.0 }).collect();
            let t = sure(&x, 1.0, &mut scratch);
            let best = x.iter().map(|v| v.abs()).fold(f64::INFINITY, |m, c| m.min(risk(&x, c)));
            assert!((risk(&x, t) - best).abs() < 1e-9, "case {case}: {} vs {best}", risk(&x, t));
            // Scaling the noise scales the threshold.
            let x3: Vec<f64> = x.iter().map(|v| 3.0 * v).collect();
            assert!((sure(&x3, 3.0, &mut scratch) - 3.0 * t).abs() < 1e-12);
        }
    }

    #[test]
    fn rules_and_thresholding_follow_their_formulas() {
        assert!((universal(2.0, 1000) - 2.0 * (2.0 * 1000f64.ln()).sqrt()).abs() < 1e-15);
        assert_eq!(minimax(1.0, 32), 0.0);
        assert!((minimax(1.0, 1024) - (0.3936 + 0.1829 * 10.0)).abs() < 1e-15);
        // Pure noise: heursure falls back to universal.
        let mut s = Stream::new(5, 0, 0);
        let noise: Vec<f64> = (0..4096).map(|_| s.normal()).collect();
        let mut scratch = Vec::new();
        assert_eq!(heursure(&noise, 1.0, &mut scratch), universal(1.0, 4096));
        // Pure noise: BayesShrink removes (almost) everything.
        assert!(bayes(&noise, 1.0) > 3.0, "{}", bayes(&noise, 1.0));
        let sigma = noise_sigma(&noise, &mut scratch);
        assert!((sigma - 1.0).abs() < 0.05, "{sigma}");
        assert_eq!(median_abs(&[3.0, -1.0, 2.0, -4.0], &mut scratch), 2.5);
        assert_eq!(median_abs(&[3.0, -1.0, 2.0], &mut scratch), 2.0);
        assert_eq!(Thresholding::Soft.value(-3.0, 1.0), -2.0);
        assert_eq!(Thresholding::Soft.value(0.5, 1.0), 0.0);
        assert_eq!(Thresholding::Hard.value(0.5, 1.0), 0.0);
        assert_eq!(Thresholding::Hard.value(-1.5, 1.0), -1.5);
        assert_eq!(Thresholding::Garrote.value(2.0, 1.0), 1.5);
        assert_eq!(Thresholding::Soft.value(0.0, 0.0), 0.0);
        assert_eq!("garotte".parse::<Thresholding>().expect("alias"), Thresholding::Garrote);
        assert_eq!("rigrsure".parse::<Rule>().expect("alias"), Rule::Sure);
        assert_eq!("wiener".parse::<Rule>().expect_err("unknown").field(), "threshold");
    }
}
