//! Whether a record at rest shows a sensor's low-pass, and where: a first-order roll-off fitted
//! to the noise spectrum, accepted only where the spectrum shows it clearly.
//!
//! The model of each gyro's Welch spectrum, one-sided, unit^2/Hz:
//!
//! ```text
//! S(f) = (A + B / f + K / f^2) |L_a(f)|^2 + C,    |L_a|^2 = a^2 / (1 - 2 (1 - a) cos w + (1 - a)^2)
//! ```
//!
//! with w = 2 pi f dt and a = 1 - e^(-2 pi fc dt) the simulator's first-order low-pass: A the
//! white noise (angle random walk) seen through the sensor, C a white floor after it
//! (quantization, printing with few decimals), B / f and K / f^2 flicker and drift (bias
//! instability, rate random walk, slow vibration), which the sensor's filter passes as it
//! passes the white noise (on the paper preset, whose flicker dominates up to 9 Hz, leaving
//! them unfiltered read its 40 Hz as 35.5 Hz). The corner fc is common to the gyros of a
//! board; A, C, B, K are each gyro's. The fit maximises the Whittle likelihood of the Welch
//! bins (each a chi-square of nu degrees of freedom around S): for each fc on a grid of 40 per
//! decade the four levels by Fisher scoring (iteratively reweighted least squares, no level
//! below 0), so the likelihood's profile over fc gives the estimate and its interval (where
//! -log L rises by 1/2: one sigma). Narrow lines (vibration, mains) are taken out first: bins
//! beyond the chi-square's 1 - 1e-3 / bins quantile over their neighbourhood's median, and their
//! window's neighbours; after a first fit, bands far above it (a resonance's hump a few bins
//! wide, [`HUMP_RATIO`]) are left out and the fit made again.
//!
//! A low-pass is accepted only when all of these hold (otherwise [`NotSeen`] says which failed,
//! and the filters model no low-pass):
//! - a clear roll-off: twice the log-likelihood ratio over the model without one (a = 1) is at
//!   least [`LR_MIN`] (a five-sigma test);
//! - the knee inside the band: fc at most 0.45 fs, where a filter can still follow it;
//! - the corner resolved: its one-sigma interval within [`CORNER_TOLERANCE`] (25%) either
//!   side. The sensor's inverse then leaves at most about a quarter of the sensor's lag, which
//!   for a rate well under the corner is proportional to 1 / fc. (An earlier rule asked the
//!   white part to dominate flicker over 8 bins below fc / 2; on a flicker-heavy board at
//!   50-200 Hz, the paper preset's noise, it refused corners the fit had within 2-18%, and it
//!   kept no wrong corner out that another rule here does not: the 5 Hz DLPF at 1 kHz read as
//!   54 Hz is quantized);
//! - the knee above the floor: the white part at fc is at least the floor C;
//! - the noise dithers the quantizer: the white noise through the sensor has a standard
//!   deviation of at least half the record's step (the lattice of its values, where it has one:
//!   an ADC's LSB, printing with few decimals). Below that the quantizer sticks and toggles
//!   (Widrow's condition fails), its error follows the slow signal, and the spectrum is no
//!   longer white noise through a low-pass (an MPU-6050 at +-2000 deg/s, 0.061 deg/s steps,
//!   behind a 5 Hz filter at 1 kHz read as 9.6 Hz);
//! - the two halves of the record agree: their own estimates within three combined sigmas, or
//!   [`HALVES_TOLERANCE`] for what the model does not describe, whichever is wider.

use super::{Spectrum, segment_length, welch};
use rayon::prelude::*;
use statrs::distribution::{ChiSquared, ContinuousCDF};

/// Twice the log-likelihood ratio a roll-off needs over none (5 sigma).
pub const LR_MIN: f64 = 25.0;
/// How far the corner may be uncertain: its one-sigma interval within this factor either side
/// (hi / lo at most its square).
pub const CORNER_TOLERANCE: f64 = 1.25;
/// How far the halves' corners may differ, as a ratio, beyond their statistical scatter: a
/// real sensor's filter is not exactly first order, and the two halves' misfits differ.
pub const HALVES_TOLERANCE: f64 = 1.3;
/// How far above the fitted model a band must lie (besides its chi-square's quantile) to be
/// a hump of vibration left out of the refit: a first-order model's misfit to a real sensor's
/// filter stays within a few tens of per cent.
pub const HUMP_RATIO: f64 = 1.5;
/// The highest corner the filters can follow, as a fraction of the sample rate.
const TOP_FRACTION: f64 = crate::metrics::PROBE_TOP;

/// The levels of the spectral model: A (white through the sensor), C (floor), B (1/f), K (1/f^2).
pub type Levels = [f64; 4];

/// An accepted low-pass: its -3 dB corner and one-sigma interval, Hz.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct LowPassEstimate {
    /// The corner, Hz.
    pub hz: f64,
    /// The lower end of its one-sigma interval, Hz.
    pub lo_hz: f64,
    /// The upper end, Hz.
    pub hi_hz: f64,
}

/// Why no low-pass is taken from a record.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum NotSeen {
    /// The record is too short for a spectrum (fewer than 1,152 samples).
    TooShort,
    /// The spectrum is as flat as without a low-pass (twice the log-likelihood ratio `lr`).
    NoRollOff {
        /// Twice the log-likelihood ratio of the best roll-off over none.
        lr: f64,
    },
    /// The best corner is above 0.45 fs.
    AboveBand {
        /// The corner, Hz.
        hz: f64,
    },
    /// The corner is too uncertain: its one-sigma interval reaches beyond
    /// [`CORNER_TOLERANCE`] either side of it (a short record, or flicker and drift that
    /// dominate the noise around it).
    Unresolved {
        /// The corner, Hz.
        hz: f64,
        /// The lower end of its one-sigma interval, Hz.
        lo_hz: f64,
        /// The upper end, Hz.
        hi_hz: f64,
    },
    /// The noise through the sensor is smaller than half the record's quantization step.
    Quantized {
        /// The corner the spectrum suggested, Hz.
        hz: f64,
        /// The record's step, unit.
        step: f64,
        /// The standard deviation of the white noise through the low-pass, unit.
        noise: f64,
    },
    /// The white part at the corner is below the floor (quantization, rounding).
    BelowFloor {
        /// The corner, Hz.
        hz: f64,
    },
    /// The two halves of the record give different corners.
    HalvesDisagree {
        /// The first half's corner, Hz (None: it shows none).
        first_hz: Option<f64>,
        /// The second half's, Hz.
        second_hz: Option<f64>,
    },
    /// The Allan curve is white by its fit at an averaging time where this low-pass would
    /// lower it visibly (said by the calibration, which has the fit).
    AllanWhite {
        /// The corner the spectrum suggested, Hz.
        hz: f64,
        /// The shortest averaging time the fit describes as white, s.
        tau_s: f64,
    },
}

impl std::fmt::Display for NotSeen {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            NotSeen::TooShort => write!(f, "the record is too short for a spectrum (1,152 samples at least)"),
            NotSeen::NoRollOff { lr } => {
                write!(f, "the noise spectrum shows no roll-off (likelihood ratio {lr:.1}, {LR_MIN} needed)")
            }
            NotSeen::AboveBand { hz } => write!(f, "the best corner, {hz:.3} Hz, is above 0.45 fs"),
            NotSeen::Unresolved { hz, lo_hz, hi_hz } => write!(
                f,
                "a roll-off near {hz:.3} Hz, but only known to {lo_hz:.3}-{hi_hz:.3} Hz (one sigma; +-{:.0}% \
                 needed): a longer record at rest resolves it",
                (CORNER_TOLERANCE - 1.0) * 100.0
            ),
            NotSeen::Quantized { hz, step, noise } => write!(
                f,
                "a roll-off near {hz:.3} Hz, but the noise through it ({noise:.4} per sample) is under half the \
                 record's step of {step:.4}: quantization, not the sensor, shapes that spectrum"
            ),
            NotSeen::BelowFloor { hz } => {
                write!(f, "a roll-off near {hz:.3} Hz lies under the record's white floor (quantization, rounding)")
            }
            NotSeen::HalvesDisagree { first_hz, second_hz } => {
                let s = |v: &Option<f64>| v.map_or("none".to_string(), |v| format!("{v:.3} Hz"));
                write!(f, "the record's two halves disagree (first half {}, second {})", s(first_hz), s(second_hz))
            }
            NotSeen::AllanWhite { hz, tau_s } => write!(
                f,
                "a corner of {hz:.3} Hz would bend the Allan curve at tau = {tau_s:.4} s, where it is white by its fit"
            ),
        }
    }
}

/// What [`estimate_lowpass`] found: the verdict, and the spectra and fitted model to show it.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct LowPassFit {
    /// The low-pass, or why none is taken.
    pub result: Result<LowPassEstimate, NotSeen>,
    /// The likelihood's best corner, Hz, accepted or not (None: no roll-off fits better than none).
    pub best_hz: Option<f64>,
    /// Twice the log-likelihood ratio of the best corner over no low-pass.
    pub lr: f64,
    /// Each gyro's spectrum, averaged into bands of 1/24 decade (lines taken out).
    pub spectra: Vec<Banded>,
    /// Each gyro's fitted levels at the best corner (or without a low-pass when none fits).
    pub levels: Vec<Levels>,
    /// The sample rate, Hz.
    pub rate_hz: f64,
}

impl LowPassFit {
    /// The fitted model's density at `f_hz` for gyro `i`.
    pub fn model(&self, i: usize, f_hz: f64) -> f64 {
        let a = self.best_hz.map_or(1.0, |fc| alpha(fc, 1.0 / self.rate_hz));
        let lv = self.levels[i];
        let b = basis(f_hz, &cosw(f_hz, 1.0 / self.rate_hz), a);
        lv.iter().zip(&b).map(|(l, g)| l * g).sum()
    }
}

/// A spectrum in bands: each band's mean frequency, mean density and degrees of freedom.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Banded {
    /// Hz.
    pub freqs_hz: Vec<f64>,
    /// unit^2/Hz.
    pub psd: Vec<f64>,
    /// Degrees of freedom.
    pub dof: Vec<f64>,
}

fn alpha(fc: f64, dt: f64) -> f64 {
    -(-2.0 * std::f64::consts::PI * fc * dt).exp_m1()
}

fn cosw(f: f64, dt: f64) -> f64 {
    (2.0 * std::f64::consts::PI * f * dt).cos()
}

/// The model's four basis functions at `f` (cos w given) for a low-pass `a` (1: none).
fn basis(f: f64, cw: &f64, a: f64) -> Levels {
    let l2 = if a >= 1.0 { 1.0 } else { a * a / (1.0 - 2.0 * (1.0 - a) * cw + (1.0 - a) * (1.0 - a)) };
    [l2, 1.0, l2 / f, l2 / (f * f)]
}

/// One gyro's spectrum prepared for fitting: the kept bins and their bands.
struct Prepared {
    /// Kept bins: frequency, cos w.
    f: Vec<f64>,
    cw: Vec<f64>,
    /// Bands: the range of kept bins, mean density, dof.
    bands: Vec<(std::ops::Range<usize>, f64, f64)>,
    /// Raw bin spacing, Hz.
    df: f64,
}

fn prepare(sp: &Spectrum) -> Prepared {
    let dt = 1.0 / sp.rate_hz;
    let n = sp.psd.len();
    // The fitted band: from the third bin (the first two carry the segments' mean removal and
    // the window's leakage of drift) to the last below Nyquist.
    let (k0, k1) = (3usize, n.saturating_sub(1));
    let nu = sp.dof;
    let q = ChiSquared::new(nu).map(|c| c.inverse_cdf(1.0 - 1e-3 / n as f64) / nu).unwrap_or(f64::INFINITY);
    let median_ratio = 1.0 - 2.0 / (3.0 * nu);
    let mut line = vec![false; n];
    // Each bin's neighbourhood: an eighth of its frequency either side, 8 to 64 bins (past
    // 512 bins, +-64 is +-12% or less in frequency, over which a noise spectrum is smooth).
    let mut w: Vec<f64> = Vec::with_capacity(129);
    for k in k0..k1 {
        let h = (k / 8).clamp(8, 64);
        let (lo, hi) = (k.saturating_sub(h).max(k0), (k + h + 1).min(k1));
        w.clear();
        w.extend_from_slice(&sp.psd[lo..hi]);
        let mid = w.len() / 2;
        let med = *w.select_nth_unstable_by(mid, f64::total_cmp).1 / median_ratio;
        if sp.psd[k] > q * med {
            line[k.saturating_sub(2)..=(k + 2).min(n - 1)].fill(true);
        }
    }
    let (mut f, mut cw, mut p) = (Vec::new(), Vec::new(), Vec::new());
    for (k, _) in line.iter().enumerate().take(k1).skip(k0).filter(|(_, l)| !**l) {
        f.push(sp.freqs_hz[k]);
        cw.push(cosw(sp.freqs_hz[k], dt));
        p.push(sp.psd[k]);
    }
    let mut bands = Vec::new();
    let mut i = 0;
    while i < f.len() {
        let id = (24.0 * (f[i] / f[0]).log10()).floor();
        let mut j = i + 1;
        while j < f.len() && (24.0 * (f[j] / f[0]).log10()).floor() == id {
            j += 1;
        }
        let m = (j - i) as f64;
        let mean = p[i..j].iter().sum::<f64>() / m;
        // Neighbouring Hann bins are correlated (|rho|^2 = 1/4, none two bins apart): the mean
        // of m bins has (1.5 m - 0.5) / m^2 of one bin's variance.
        let dof = nu * m * m / (1.5 * m - 0.5);
        bands.push((i..j, mean, dof));
        i = j;
    }
    Prepared { f, cw, bands, df: sp.freqs_hz.get(1).copied().unwrap_or(1.0) }
}

/// The bands' basis functions (averaged over each band's bins) for the low-pass `a`.
fn band_basis(pr: &Prepared, a: f64) -> Vec<Levels> {
    pr.bands
        .iter()
        .map(|(r, _, _)| {
            let mut s = [0.0; 4];
            for k in r.clone() {
                let b = basis(pr.f[k], &pr.cw[k], a);
                for (si, bi) in s.iter_mut().zip(&b) {
                    *si += bi;
                }
            }
            let m = r.len() as f64;
            s.map(|v| v / m)
        })
        .collect()
}

/// The levels (each >= 0) maximising the Whittle likelihood, and -log L (up to a constant):
/// sum nu/2 (ln S + P / S). `use_floor` false drops C (without a low-pass A and C coincide).
fn fit_levels(g: &[Levels], pr: &Prepared, use_floor: bool) -> (Levels, f64) {
    let p: Vec<f64> = pr.bands.iter().map(|b| b.1).collect();
    let nu: Vec<f64> = pr.bands.iter().map(|b| b.2).collect();
    let mean = p.iter().sum::<f64>() / p.len() as f64;
    let mut s = vec![mean; p.len()];
    let nll = |lv: &Levels| -> f64 {
        g.iter()
            .zip(&p)
            .zip(&nu)
            .map(|((gi, pi), ni)| {
                let m: f64 = gi.iter().zip(lv).map(|(a, b)| a * b).sum::<f64>().max(f64::MIN_POSITIVE);
                0.5 * ni * (m.ln() + pi / m)
            })
            .sum()
    };
    let mut best = ([mean, 0.0, 0.0, 0.0], f64::INFINITY);
    for _ in 0..30 {
        // One Fisher-scoring step: the weighted least squares with weights nu / S^2, the levels
        // kept >= 0 by trying every subset of them (the quadratic's minimum over the feasible
        // ones), all from one pass's normal equations.
        let (ata, atb, btb) = normal_equations(g, &p, &nu, &s);
        let mut round: Option<(Levels, f64)> = None;
        for mask in 1u32..16 {
            if !use_floor && mask & 2 != 0 {
                continue;
            }
            let (mut all, mut m) = ([0usize; 4], 0);
            for i in (0..4).filter(|i| mask & (1 << i) != 0) {
                all[m] = i;
                m += 1;
            }
            let idx = &all[..m];
            let Some(sol) = solve_subset(&ata, &atb, idx) else { continue };
            let sol = &sol[..m];
            if sol.iter().any(|v| *v < 0.0) {
                continue;
            }
            let mut lv = [0.0; 4];
            for (i, v) in idx.iter().zip(sol) {
                lv[*i] = *v;
            }
            // The weighted sum of squares: b'b - 2 x'A'b + x'A'A x.
            let mut q = btb;
            for i in 0..4 {
                q -= 2.0 * lv[i] * atb[i];
                for j in 0..4 {
                    q += lv[i] * ata[i][j] * lv[j];
                }
            }
            if round.as_ref().is_none_or(|r| q < r.1) {
                round = Some((lv, q));
            }
        }
        let Some((lv, _)) = round else { break };
        let v = nll(&lv);
        // The profile needs -log L to well under its 1/2 of one sigma.
        let converged = (best.1 - v).abs() < 1e-4;
        if v < best.1 {
            best = (lv, v);
        }
        for (si, gi) in s.iter_mut().zip(g) {
            *si = gi.iter().zip(&lv).map(|(a, b)| a * b).sum::<f64>().max(mean * 1e-12);
        }
        if converged {
            break;
        }
    }
    best
}

/// The normal equations of the weighted least squares of `p` on the basis `g` with weights
/// nu / s^2: A'A (4 x 4), A'b and b'b.
fn normal_equations(g: &[Levels], p: &[f64], nu: &[f64], s: &[f64]) -> ([[f64; 4]; 4], [f64; 4], f64) {
    let (mut ata, mut atb, mut btb) = ([[0.0; 4]; 4], [0.0; 4], 0.0);
    for (((gi, pi), ni), si) in g.iter().zip(p).zip(nu).zip(s) {
        let w = ni / (si * si);
        for r in 0..4 {
            let wr = w * gi[r];
            for c in 0..4 {
                ata[r][c] += wr * gi[c];
            }
            atb[r] += wr * pi;
        }
        btb += w * pi * pi;
    }
    (ata, atb, btb)
}

/// The levels `idx` from the normal equations' sub-block (each column scaled by its size, so
/// that 1/f^2 at 0.01 Hz and 1 at 500 Hz stay conditioned; Gauss-Jordan with pivoting), in
/// the first `idx.len()` places. On the stack: a fit solves 15 of these in each of up to 30
/// rounds, for every corner and gyro, and their vectors were a fifth of a short run's time
/// in the allocator (its lock shared by the cores).
fn solve_subset(ata: &[[f64; 4]; 4], atb: &[f64; 4], idx: &[usize]) -> Option<[f64; 4]> {
    let m = idx.len();
    let mut sc = [1.0; 4];
    for (s, &i) in sc.iter_mut().zip(idx) {
        *s = if ata[i][i] > 0.0 { ata[i][i].sqrt() } else { 1.0 };
    }
    // The augmented rows [A | b], m + 1 columns of 5.
    let mut a = [[0.0f64; 5]; 4];
    for r in 0..m {
        for c in 0..m {
            a[r][c] = ata[idx[r]][idx[c]] / (sc[r] * sc[c]);
        }
        a[r][m] = atb[idx[r]] / sc[r];
    }
    let a = &mut a[..m];
    for c in 0..m {
        let piv = (c..m).max_by(|&i, &j| a[i][c].abs().total_cmp(&a[j][c].abs()))?;
        a.swap(c, piv);
        if a[c][c].abs() < 1e-12 {
            return None;
        }
        let pivot = a[c];
        for (r, row) in a.iter_mut().enumerate() {
            if r != c {
                let k = row[c] / pivot[c];
                for (v, pv) in row[..=m].iter_mut().zip(&pivot[..=m]).skip(c) {
                    *v -= k * pv;
                }
            }
        }
    }
    let mut x = [0.0; 4];
    for (r, xr) in x.iter_mut().enumerate().take(m) {
        *xr = a[r][m] / a[r][r] / sc[r];
    }
    Some(x)
}

/// The profile of -log L over the corner grid, summed over the gyros, and each gyro's levels.
struct Profile {
    grid: Vec<f64>,
    nll: Vec<f64>,
    none: f64,
    none_levels: Vec<Levels>,
}

fn profile(prs: &[Prepared], dt: f64, grid: &[f64]) -> Profile {
    let nll = grid.par_iter().map(|&fc| nll_at(prs, fc, dt)).collect();
    let none_fits: Vec<(Levels, f64)> = prs.iter().map(|pr| fit_levels(&band_basis(pr, 1.0), pr, false)).collect();
    Profile {
        grid: grid.to_vec(),
        nll,
        none: none_fits.iter().map(|f| f.1).sum(),
        none_levels: none_fits.iter().map(|f| f.0).collect(),
    }
}

/// -log L at the corner `fc`, summed over the gyros (each its own levels).
fn nll_at(prs: &[Prepared], fc: f64, dt: f64) -> f64 {
    let a = alpha(fc, dt);
    prs.par_iter().map(|pr| fit_levels(&band_basis(pr, a), pr, true).1).sum()
}

/// The corner grid: 40 per decade from four bins up to 2 fs (a corner far above Nyquist is
/// the model without a low-pass, which the grid so reaches continuously).
fn corner_grid(df: f64, rate_hz: f64) -> Vec<f64> {
    let (lo, hi) = (4.0 * df, 2.0 * rate_hz);
    let n = (40.0 * (hi / lo).log10()).ceil() as usize;
    (0..=n).map(|i| lo * (hi / lo).powf(i as f64 / n as f64)).collect()
}

/// The best corner of a profile (golden-section refined between its grid neighbours) with its
/// -log L, and its one-sigma interval.
fn best_corner(prs: &[Prepared], dt: f64, pf: &Profile) -> (f64, f64, f64, f64) {
    let (ib, _) = pf.nll.iter().enumerate().min_by(|a, b| a.1.total_cmp(b.1)).unwrap_or((0, &0.0));
    let at = |fc: f64| -> f64 { nll_at(prs, fc, dt) };
    let (mut lo, mut hi) = (pf.grid[ib.saturating_sub(1)].ln(), pf.grid[(ib + 1).min(pf.grid.len() - 1)].ln());
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let (mut x1, mut x2) = (hi - g * (hi - lo), lo + g * (hi - lo));
    let (mut f1, mut f2) = (at(x1.exp()), at(x2.exp()));
    for _ in 0..25 {
        if f1 < f2 {
            hi = x2;
            x2 = x1;
            f2 = f1;
            x1 = hi - g * (hi - lo);
            f1 = at(x1.exp());
        } else {
            lo = x1;
            x1 = x2;
            f1 = f2;
            x2 = lo + g * (hi - lo);
            f2 = at(x2.exp());
        }
    }
    let (xb, fb) = if f1 < f2 { (x1, f1) } else { (x2, f2) };
    let (fb, xb) = if pf.nll[ib] < fb { (pf.nll[ib], pf.grid[ib].ln()) } else { (fb, xb) };
    // Where the profile rises by 1/2 on either side: stepped out by the grid's spacing, then
    // bisected.
    let ratio = (pf.grid[1] / pf.grid[0]).ln();
    let (top, bottom) = (pf.grid[pf.grid.len() - 1].ln(), pf.grid[0].ln());
    let cross = |dir: f64| -> f64 {
        let (mut inside, mut out) = (xb, xb);
        loop {
            out += dir * ratio;
            if out > top || out < bottom {
                return inside.exp();
            }
            if at(out.exp()) - fb >= 0.5 {
                break;
            }
            inside = out;
        }
        for _ in 0..12 {
            let mid = 0.5 * (inside + out);
            if at(mid.exp()) - fb >= 0.5 { out = mid } else { inside = mid }
        }
        (0.5 * (inside + out)).exp()
    };
    (xb.exp(), fb, cross(-1.0).min(xb.exp()), cross(1.0).max(xb.exp()))
}

/// The estimate on one record (the gyros' slices), without the halves' check.
struct Single {
    fit: Result<LowPassEstimate, NotSeen>,
    best_hz: Option<f64>,
    lr: f64,
    levels: Vec<Levels>,
    prs: Vec<Prepared>,
    seg: usize,
}

fn single(channels: &[&[f64]], rate_hz: f64, seg: usize) -> Option<Single> {
    let channels = channels.to_vec();
    let dt = 1.0 / rate_hz;
    let mut prs: Vec<Prepared> =
        channels.iter().map(|c| welch(c, rate_hz, seg).map(|s| prepare(&s))).collect::<Option<Vec<_>>>()?;
    if prs.iter().any(|p| p.bands.len() < 8) {
        return None;
    }
    let grid = corner_grid(prs[0].df, rate_hz);
    let mut pf = profile(&prs, dt, &grid);
    let (mut fc, mut nll, mut lo, mut hi) = best_corner(&prs, dt, &pf);
    // Humps the narrow-line test leaves (a resonance a few bins wide) pull every level up
    // and the corner down: bands beyond the fit by their chi-square's 1 - 1e-3 / bands
    // quantile and by 50% at least are left out, and the fit made again.
    let a0 = alpha(fc, dt);
    let mut dropped = false;
    for pr in prs.iter_mut() {
        let g = band_basis(pr, a0);
        let lv = fit_levels(&g, pr, true).0;
        let nb = pr.bands.len() as f64;
        let keep: Vec<bool> = pr
            .bands
            .iter()
            .zip(&g)
            .map(|((_, p, nu), gi)| {
                let m: f64 = gi.iter().zip(&lv).map(|(a, b)| a * b).sum();
                let q = ChiSquared::new(*nu).map(|c| c.inverse_cdf(1.0 - 1e-3 / nb) / nu).unwrap_or(f64::INFINITY);
                !(m > 0.0 && *p > m * q.max(HUMP_RATIO))
            })
            .collect();
        if keep.iter().any(|k| !k) && keep.iter().filter(|k| **k).count() >= 8 {
            let mut it = keep.iter();
            pr.bands.retain(|_| *it.next().unwrap_or(&true));
            dropped = true;
        }
    }
    if dropped {
        pf = profile(&prs, dt, &grid);
        (fc, nll, lo, hi) = best_corner(&prs, dt, &pf);
    }
    let lr = (2.0 * (pf.none - nll)).max(0.0);
    let a = alpha(fc, dt);
    let levels: Vec<Levels> = prs.iter().map(|pr| fit_levels(&band_basis(pr, a), pr, true).0).collect();
    let seen = lr > 0.0 && fc < rate_hz;
    let mut out = Single {
        fit: Err(NotSeen::NoRollOff { lr }),
        best_hz: seen.then_some(fc),
        lr,
        levels: if seen { levels.clone() } else { pf.none_levels.clone() },
        prs,
        seg,
    };
    if lr < LR_MIN {
        return Some(out);
    }
    if fc > TOP_FRACTION * rate_hz {
        out.fit = Err(NotSeen::AboveBand { hz: fc });
        return Some(out);
    }
    // The corner resolved: its one-sigma interval within a factor CORNER_TOLERANCE either
    // side of it (the sensor's inverse then leaves at most about a quarter of the sensor's
    // lag: the lag of a rate well under the corner is proportional to 1 / fc).
    if (hi / lo).sqrt() > CORNER_TOLERANCE {
        out.fit = Err(NotSeen::Unresolved { hz: fc, lo_hz: lo, hi_hz: hi });
        return Some(out);
    }
    // The white part must stand above the floor at the corner, in every gyro.
    for lv in &levels {
        if lv[0] * 0.5 < lv[1] {
            out.fit = Err(NotSeen::BelowFloor { hz: fc });
            return Some(out);
        }
    }
    for (c, lv) in channels.iter().zip(&levels) {
        if let Some(step) = lattice_step(c) {
            // White noise of one-sided density A through the low-pass a: variance
            // (A fs / 2) a / (2 - a).
            let noise = (lv[0] * rate_hz / 2.0 * a / (2.0 - a)).sqrt();
            if noise < 0.5 * step {
                out.fit = Err(NotSeen::Quantized { hz: fc, step, noise });
                return Some(out);
            }
        }
    }
    out.fit = Ok(LowPassEstimate { hz: fc, lo_hz: lo, hi_hz: hi });
    Some(out)
}

/// The step of the lattice a record's values lie on, when they lie on one: fewer distinct
/// values than a tenth of the samples (a continuous record has about as many as samples), the
/// step the median gap between neighbouring distinct values (robust to the odd value a
/// rounding to decimals of a binary step puts off the lattice). Read on at most 100,000 samples.
pub fn lattice_step(x: &[f64]) -> Option<f64> {
    let stride = x.len().div_ceil(100_000).max(1);
    let mut v: Vec<f64> = x.iter().step_by(stride).copied().filter(|v| v.is_finite()).collect();
    if v.len() < 100 {
        return None;
    }
    v.sort_by(f64::total_cmp);
    v.dedup();
    let n = x.len().div_ceil(stride);
    if v.len() < 2 || v.len() * 10 > n {
        return None;
    }
    let mut gaps: Vec<f64> = v.windows(2).map(|w| w[1] - w[0]).collect();
    gaps.sort_by(f64::total_cmp);
    Some(gaps[gaps.len() / 2])
}

/// The sensor's low-pass from a record at rest, one slice per gyro (of one length), at
/// `rate_hz` (see the module docs). The halves are checked when the whole shows a low-pass.
pub fn estimate_lowpass(channels: &[&[f64]], rate_hz: f64) -> LowPassFit {
    let len = channels.iter().map(|c| c.len()).min().unwrap_or(0);
    let empty =
        |why| LowPassFit { result: Err(why), best_hz: None, lr: 0.0, spectra: Vec::new(), levels: Vec::new(), rate_hz };
    let Some(seg) = segment_length(len, rate_hz) else { return empty(NotSeen::TooShort) };
    let Some(whole) = single(channels, rate_hz, seg) else { return empty(NotSeen::TooShort) };
    let spectra = whole
        .prs
        .iter()
        .map(|pr| Banded {
            freqs_hz: pr.bands.iter().map(|(r, _, _)| pr.f[r.clone()].iter().sum::<f64>() / r.len() as f64).collect(),
            psd: pr.bands.iter().map(|b| b.1).collect(),
            dof: pr.bands.iter().map(|b| b.2).collect(),
        })
        .collect();
    let mut result = whole.fit;
    if let Ok(est) = result {
        let half = len / 2;
        let halves: Vec<Option<Single>> = [0..half, half..2 * half]
            .into_iter()
            .map(|r| {
                let parts: Vec<&[f64]> = channels.iter().map(|c| &c[r.clone()]).collect();
                segment_length(half, rate_hz).and_then(|s| single(&parts, rate_hz, s.min(whole.seg)))
            })
            .collect();
        let corner = |h: &Option<Single>| -> Option<(f64, f64)> {
            let s = h.as_ref()?;
            let fc = s.best_hz.filter(|_| s.lr >= LR_MIN / 2.0)?;
            // One sigma in ln fc from the whole's interval, scaled for half the data.
            Some((fc, ((est.hi_hz / est.lo_hz).ln() / 2.0) * 2f64.sqrt()))
        };
        match (corner(&halves[0]), corner(&halves[1])) {
            (Some((a, sa)), Some((b, sb))) => {
                let tol = (3.0 * (sa * sa + sb * sb).sqrt()).max(HALVES_TOLERANCE.ln());
                if (a / b).ln().abs() > tol {
                    result = Err(NotSeen::HalvesDisagree { first_hz: Some(a), second_hz: Some(b) });
                }
            }
            (a, b) => {
                result = Err(NotSeen::HalvesDisagree { first_hz: a.map(|v| v.0), second_hz: b.map(|v| v.0) });
            }
        }
    }
    LowPassFit { result, best_hz: whole.best_hz, lr: whole.lr, spectra, levels: whole.levels, rate_hz }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The subset solve as it was written with vectors (rows grown, the pivot row cloned):
    /// the stack version must give its very bits.
    fn solve_subset_vec(ata: &[[f64; 4]; 4], atb: &[f64; 4], idx: &[usize]) -> Option<Vec<f64>> {
        let m = idx.len();
        let sc: Vec<f64> = idx.iter().map(|&i| if ata[i][i] > 0.0 { ata[i][i].sqrt() } else { 1.0 }).collect();
        let mut a: Vec<Vec<f64>> = (0..m)
            .map(|r| {
                let mut row: Vec<f64> = (0..m).map(|c| ata[idx[r]][idx[c]] / (sc[r] * sc[c])).collect();
                row.push(atb[idx[r]] / sc[r]);
                row
            })
            .collect();
        for c in 0..m {
            let piv = (c..m).max_by(|&i, &j| a[i][c].abs().total_cmp(&a[j][c].abs()))?;
            a.swap(c, piv);
            if a[c][c].abs() < 1e-12 {
                return None;
            }
            let pivot = a[c].clone();
            for (r, row) in a.iter_mut().enumerate() {
                if r != c {
                    let k = row[c] / pivot[c];
                    for (v, pv) in row.iter_mut().zip(&pivot).skip(c) {
                        *v -= k * pv;
                    }
                }
            }
        }
        Some((0..m).map(|r| a[r][m] / a[r][r] / sc[r]).collect())
    }

    #[test]
    fn the_subset_solve_on_the_stack_is_the_vector_one() {
        let mut s = crate::rng::Stream::new(41, 0, 0);
        for case in 0..500 {
            // Normal equations of random bases (scaled apart as 1/f^2 and 1 are), some singular.
            let mut ata = [[0.0; 4]; 4];
            let mut atb = [0.0; 4];
            let scale = [1e4, 1.0, 1e-2, 1e2].map(|k: f64| k * (1.0 + s.normal().abs()));
            for _ in 0..if case % 7 == 0 { 2 } else { 12 } {
                let g: [f64; 4] = std::array::from_fn(|i| scale[i] * s.normal());
                let b = s.normal();
                for r in 0..4 {
                    for c in 0..4 {
                        ata[r][c] += g[r] * g[c];
                    }
                    atb[r] += g[r] * b;
                }
            }
            for mask in 1u32..16 {
                let idx: Vec<usize> = (0..4).filter(|i| mask & (1 << i) != 0).collect();
                let want =
                    solve_subset_vec(&ata, &atb, &idx).map(|v| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>());
                let got = solve_subset(&ata, &atb, &idx).map(|v| v[..idx.len()].iter().map(|x| x.to_bits()).collect());
                assert_eq!(got, want, "case {case}, mask {mask}");
            }
        }
    }

    fn lowpassed(seed: u64, n: usize, rate: f64, fc: Option<f64>, sigma: f64, floor: f64) -> Vec<f64> {
        let mut s = crate::rng::Stream::new(seed, 11, 0);
        let a = fc.map_or(1.0, |f| alpha(f, 1.0 / rate));
        let mut y = 0.0;
        (0..n)
            .map(|_| {
                y += a * (sigma * s.normal() - y);
                y + floor * s.normal()
            })
            .collect()
    }

    #[test]
    fn a_first_order_corner_comes_back_with_its_interval() {
        for (seed, rate, fc) in [(1, 100.0, 10.0), (2, 1000.0, 42.0), (3, 150.0, 40.0), (4, 1000.0, 5.0)] {
            let x = lowpassed(seed, 300_000, rate, Some(fc), 1.0, 0.01);
            let fit = estimate_lowpass(&[&x], rate);
            let est = fit.result.unwrap_or_else(|e| panic!("{rate} Hz, {fc} Hz: {e}"));
            assert!((est.hz / fc - 1.0).abs() < 0.1, "{rate} Hz, {fc} Hz: {est:?}");
            assert!(est.lo_hz < est.hz && est.hi_hz > est.hz, "{est:?}");
            // The interval is about right: the truth within 4 sigma.
            let s = (est.hi_hz / est.lo_hz).ln() / 2.0;
            assert!((est.hz / fc).ln().abs() < 4.0 * s, "{rate} Hz, {fc} Hz: {est:?}");
        }
    }

    #[test]
    fn white_noise_shows_none() {
        for seed in 1..4 {
            let x = lowpassed(seed, 100_000, 100.0, None, 1.0, 0.0);
            let fit = estimate_lowpass(&[&x], 100.0);
            assert!(fit.result.is_err(), "seed {seed}: {:?}", fit.result);
        }
        assert_eq!(estimate_lowpass(&[&[0.0; 100]], 100.0).result, Err(NotSeen::TooShort));
    }

    /// Drift under white noise (a random walk's 1/f^2) is no low-pass, however strong.
    #[test]
    fn drift_is_not_a_low_pass() {
        let mut s = crate::rng::Stream::new(5, 3, 0);
        let mut b = 0.0;
        let x: Vec<f64> = (0..200_000)
            .map(|_| {
                b += 0.02 * s.normal();
                b + 0.05 * s.normal()
            })
            .collect();
        let fit = estimate_lowpass(&[&x], 100.0);
        assert!(fit.result.is_err(), "{:?}", fit.result);
    }
}
