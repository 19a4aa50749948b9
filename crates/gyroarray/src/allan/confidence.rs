//! Confidence intervals of Allan-family deviations.
//!
//! 1. Noise type per averaging factor by the lag-1 autocorrelation method (Riley & Greenhall,
//!    "Power law noise identification using the lag 1 autocorrelation", EFTF 2004): the rate
//!    data averaged in blocks of m, linear drift removed, differenced until the lag-1
//!    autocorrelation r1 gives delta = r1 / (1 + r1) < 0.25; then alpha = -round(2 delta) - 2d
//!    (alpha: 2 white PM, 1 flicker PM, 0 white FM = angle random walk, -1 flicker FM = bias
//!    instability, -2 random-walk FM = rate random walk). It needs 30 block averages (and uses at
//!    most the first 131,072); at longer taus the last identified alpha is carried on (and the
//!    point says so).
//! 2. Equivalent degrees of freedom by Greenhall & Riley's algorithm ("Uncertainty of stability
//!    variances based on finite differences", PTTI 2003), for the d-th difference variances
//!    with filter factor F and stride S (ADEV d=2 F=m S=1; OADEV d=2 F=m S=m; MDEV d=2 F=1 S=m;
//!    OHDEV d=3 F=m S=m).
//! 3. Chi-squared bounds: sigma^2 edf / chi2(1 - p/2, edf) .. sigma^2 edf / chi2(p/2, edf)
//!    (NIST SP 1065 eq. 45) at the requested confidence level.
//!
//! These follow allantools' `autocorr_noise_id`, `edf_greenhall` and `confidence_interval`,
//! which implement the same papers (the golden tests compare them).

use super::Deviation;
use super::kernel::{lanes_sums, reduce8};
use statrs::distribution::{ChiSquared, ContinuousCDF};

/// The one-sigma confidence level, erf(1/sqrt(2)) = 0.6827.
pub const ONE_SIGMA: f64 = 0.682_689_492_137_085_9;

/// Block averages shorter than this cannot be typed by the lag-1 method.
pub const MIN_ID_POINTS: usize = 30;

/// At most this many block averages (the first ones) are used to type the noise: r1 is then
/// known to +-0.003, far finer than the 0.25 steps between noise types, and the short taus
/// of a long record cost no more than the long ones.
pub const MAX_ID_POINTS: usize = 1 << 17;

/// The outcome of a lag-1 noise identification.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct NoiseId {
    /// The power-law exponent alpha, rounded.
    pub alpha: i32,
    /// The unrounded estimate -2 (delta + d).
    pub alpha_estimate: f64,
    /// Differencing order used.
    pub d: u32,
    /// delta = r1 / (1 + r1) of the differenced series.
    pub delta: f64,
}

/// numpy's `round` (half to even).
fn round_half_even(x: f64) -> f64 {
    let r = x.round();
    if (x - x.trunc()).abs() == 0.5 { 2.0 * (x / 2.0).round() } else { r }
}

/// r1 of a series of mean `mu`: sum (x_n - mu)(x_(n+1) - mu) / sum (x_n - mu)^2, both sums
/// in one pass.
#[inline(always)]
fn lag1_acf(x: &[f64], mu: f64) -> f64 {
    let n = x.len();
    let [a, b] = lanes_sums(n - 1, |k| {
        let c = x[k] - mu;
        [c * (x[k + 1] - mu), c * c]
    });
    let last = x[n - 1] - mu;
    let b = b + last * last;
    if b > 0.0 { a / b } else { 0.0 }
}

/// Removes the least-squares line over index 0..n; returns the mean of what is left (zero
/// up to rounding), which the autocorrelation then removes.
#[inline(always)]
fn detrend_linear(x: &mut [f64]) -> f64 {
    let n = x.len();
    let tm = (n as f64 - 1.0) / 2.0;
    // sum x and sum (t - tm) x in one pass; sum (t - tm) = 0 exactly (half-integers), so the
    // second is sum (t - tm)(x - mean).
    let [sx, sxy] = lanes_sums(n, |k| [x[k], (k as f64 - tm) * x[k]]);
    let nf = n as f64;
    let xm = sx / nf;
    // sum (t - tm)^2 over t = 0..n-1, exactly: n (n^2 - 1) / 12.
    let sxx = nf * (nf * nf - 1.0) / 12.0;
    let slope = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    let mut acc = [0.0f64; 8];
    let (eights, rest) = x.as_chunks_mut::<8>();
    for (c, e) in eights.iter_mut().enumerate() {
        for l in 0..8 {
            e[l] -= xm + slope * ((8 * c + l) as f64 - tm);
            acc[l] += e[l];
        }
    }
    let full = n / 8 * 8;
    for (l, v) in rest.iter_mut().enumerate() {
        *v -= xm + slope * ((full + l) as f64 - tm);
        acc[l] += *v;
    }
    reduce8(&acc) / nf
}

/// Identifies the noise type at averaging factor `m` from the integrated rate `u` (u_0 = 0,
/// u_(k+1) = u_k + y_k - mean: block sums are differences of u, and r1 does not depend on
/// their scale, so they are not divided by m), differencing at most `dmax` times. None
/// when fewer than [`MIN_ID_POINTS`] block averages exist.
pub fn noise_id(u: &[f64], m: usize, dmax: u32) -> Option<NoiseId> {
    let blocks = (u.len() - 1) / m;
    if blocks < MIN_ID_POINTS {
        return None;
    }
    let blocks = blocks.min(MAX_ID_POINTS);
    thread_local! {
        /// Each thread's block sums, kept from one factor to the next.
        static BUF: std::cell::RefCell<Vec<f64>> = const { std::cell::RefCell::new(Vec::new()) };
    }
    BUF.with_borrow_mut(|x| {
        x.clear();
        // u_((j+1) m) - u_(j m), each u loaded once (the block ends in one strided walk).
        let mut prev = u[0];
        x.extend(u[m..=blocks * m].iter().step_by(m).map(|&v| {
            let d = v - prev;
            prev = v;
            d
        }));
        let mut id = None;
        identify(x, dmax, &mut id);
        id
    })
}

crate::simd::multiversion! {
    /// The lag-1 identification of the block sums `x` (overwritten: detrended, differenced).
    fn identify(x: &mut Vec<f64>, dmax: u32, out: &mut Option<NoiseId>) {
        let mut mu = detrend_linear(x);
        let mut d = 0u32;
        loop {
            let r1 = lag1_acf(x, mu);
            let delta = r1 / (1.0 + r1);
            if delta < 0.25 || d >= dmax {
                let alpha = -(round_half_even(2.0 * delta) as i32) - 2 * d as i32;
                *out = Some(NoiseId { alpha, alpha_estimate: -2.0 * (delta + d as f64), d, delta });
                return;
            }
            // x_k = x_(k+1) - x_k, summed in eight lanes (term k to lane k % 8).
            let n = x.len() - 1;
            let mut acc = [0.0f64; 8];
            let full = n / 8 * 8;
            for k0 in (0..full).step_by(8) {
                let w = &mut x[k0..k0 + 9];
                for l in 0..8 {
                    w[l] = w[l + 1] - w[l];
                    acc[l] += w[l];
                }
            }
            for k in full..n {
                x[k] = x[k + 1] - x[k];
                acc[k - full] += x[k];
            }
            x.pop();
            mu = reduce8(&acc) / n as f64;
            d += 1;
        }
    }
}

impl Deviation {
    /// (d, overlapping, modified) of the estimator in Greenhall & Riley's terms.
    fn greenhall_shape(self) -> (u32, bool, bool) {
        match self {
            Self::Adev => (2, false, false),
            Self::Oadev => (2, true, false),
            Self::Mdev => (2, true, true),
            Self::Ohdev => (3, true, false),
        }
    }

    /// The alpha range the estimator converges for (alpha + 2d > 1) and the lag-1 method's
    /// differencing limit.
    pub(crate) fn alpha_range(self) -> (i32, i32) {
        match self {
            Self::Ohdev => (-4, 2),
            _ => (-2, 2),
        }
    }

    /// Largest differencing order for the noise identification.
    pub(crate) fn id_dmax(self) -> u32 {
        match self {
            Self::Ohdev => 3,
            _ => 2,
        }
    }

    /// Equivalent degrees of freedom at averaging factor `m` for `samples` rate samples with
    /// noise exponent `alpha` (clamped into the estimator's range).
    pub fn edf(self, alpha: i32, m: usize, samples: usize) -> f64 {
        let (d, overlapping, modified) = self.greenhall_shape();
        let (lo, hi) = self.alpha_range();
        edf_greenhall(alpha.clamp(lo, hi), d, m as f64, samples + 1, overlapping, modified)
    }
}

/// sw(t) of Greenhall & Riley: the generalized autocovariance kernel of power-law noise.
fn sw(t: f64, alpha: i32) -> f64 {
    let at = t.abs();
    let lg = |p: i32| if t == 0.0 { 0.0 } else { t.powi(p) * libm::log(at) };
    match alpha {
        2 => -at,
        1 => lg(2),
        0 => at.powi(3),
        -1 => lg(4),
        -2 => at.powi(5),
        -3 => lg(6),
        -4 => at.powi(7),
        // Not reached: alpha is clamped to -4..=2 and F = infinity only for alpha <= 0.
        _ => f64::NAN,
    }
}

/// sx(t) for filter factor F (F = infinity: sw with alpha + 2).
fn sx(t: f64, f: f64, alpha: i32) -> f64 {
    if f.is_infinite() {
        return sw(t, alpha + 2);
    }
    f * f * (2.0 * sw(t, alpha) - sw(t - 1.0 / f, alpha) - sw(t + 1.0 / f, alpha))
}

/// sz(t): the d-th difference of sx (binomial weights).
fn sz(t: f64, f: f64, alpha: i32, d: u32) -> f64 {
    let w: &[f64] = match d {
        1 => &[2.0, -1.0],
        2 => &[6.0, -4.0, 1.0],
        _ => &[20.0, -15.0, 6.0, -1.0],
    };
    let mut s = w[0] * sx(t, f, alpha);
    for (k, c) in w.iter().enumerate().skip(1) {
        let k = k as f64;
        s += c * (sx(t - k, f, alpha) + sx(t + k, f, alpha));
    }
    s
}

fn basic_sum(j: f64, m_terms: f64, s: f64, f: f64, alpha: i32, d: u32) -> f64 {
    let mut sum = sz(0.0, f, alpha, d).powi(2) + (1.0 - j / m_terms) * sz(j / s, f, alpha, d).powi(2);
    let mut k = 1.0;
    while k < j {
        sum += 2.0 * (1.0 - k / m_terms) * sz(k / s, f, alpha, d).powi(2);
        k += 1.0;
    }
    sum
}

/// Greenhall & Riley's Table 1 (modified variances), (a0, a1) by alpha (2..=-4) and d (1..=3).
fn table1(alpha: i32, d: u32) -> (f64, f64) {
    const T: [[(f64, f64); 3]; 7] = [
        [(2.0 / 3.0, 1.0 / 3.0), (7.0 / 9.0, 1.0 / 2.0), (22.0 / 25.0, 2.0 / 3.0)],
        [(0.840, 0.345), (0.997, 0.616), (1.141, 0.843)],
        [(1.079, 0.368), (1.033, 0.607), (1.184, 0.848)],
        [(f64::NAN, f64::NAN), (1.048, 0.534), (1.180, 0.816)],
        [(f64::NAN, f64::NAN), (1.302, 0.535), (1.175, 0.777)],
        [(f64::NAN, f64::NAN), (f64::NAN, f64::NAN), (1.194, 0.703)],
        [(f64::NAN, f64::NAN), (f64::NAN, f64::NAN), (1.489, 0.702)],
    ];
    T[(2 - alpha) as usize][(d - 1) as usize]
}

/// Table 2 (unmodified variances, alpha <= 0, and the alpha = 1 numerator).
fn table2(alpha: i32, d: u32) -> (f64, f64) {
    const T: [[(f64, f64); 3]; 7] = [
        [(3.0 / 2.0, 1.0 / 2.0), (35.0 / 18.0, 1.0), (231.0 / 100.0, 3.0 / 2.0)],
        [(78.6, 25.2), (790.0, 410.0), (9950.0, 6520.0)],
        [(2.0 / 3.0, 1.0 / 6.0), (2.0 / 3.0, 1.0 / 3.0), (7.0 / 9.0, 1.0 / 2.0)],
        [(f64::NAN, f64::NAN), (0.852, 0.375), (0.997, 0.617)],
        [(f64::NAN, f64::NAN), (1.079, 0.368), (1.033, 0.607)],
        [(f64::NAN, f64::NAN), (f64::NAN, f64::NAN), (1.053, 0.553)],
        [(f64::NAN, f64::NAN), (f64::NAN, f64::NAN), (1.302, 0.535)],
    ];
    T[(2 - alpha) as usize][(d - 1) as usize]
}

/// Table 3 (alpha = 1, unmodified): (b0, b1) by d.
fn table3(d: u32) -> (f64, f64) {
    [(6.0, 4.0), (15.23, 12.0), (47.8, 40.0)][(d - 1) as usize]
}

fn binom(n: u32, k: u32) -> f64 {
    (0..k).fold(1.0, |acc, i| acc * (n - i) as f64 / (i + 1) as f64)
}

/// Greenhall & Riley's equivalent degrees of freedom of a d-th difference variance with
/// noise exponent `alpha` (alpha + 2d > 1), averaging factor `m`, `n` phase points.
pub fn edf_greenhall(alpha: i32, d: u32, m: f64, n: usize, overlapping: bool, modified: bool) -> f64 {
    const J_MAX: f64 = 100.0;
    let f = if modified { 1.0 } else { m };
    let s = if overlapping { m } else { 1.0 };
    let l = m / f + m * d as f64;
    let m_terms = 1.0 + (s * (n as f64 - l) / m).floor();
    let j = m_terms.min((d + 1) as f64 * s);
    let r = m_terms / s;
    let dd = d as f64;
    let inv = if modified {
        if j <= J_MAX {
            basic_sum(j, m_terms, s, 1.0, alpha, d) / (sz(0.0, 1.0, alpha, d).powi(2) * m_terms)
        } else if r > dd + 1.0 {
            let (a0, a1) = table1(alpha, d);
            (a0 - a1 / r) / r
        } else {
            let mp = J_MAX / r;
            basic_sum(J_MAX, J_MAX, mp, 1.0, alpha, d) / (sz(0.0, 1.0, alpha, d).powi(2) * J_MAX)
        }
    } else if alpha <= 0 {
        if j <= J_MAX {
            let mp = if m * (dd + 1.0) <= J_MAX { m } else { f64::INFINITY };
            basic_sum(j, m_terms, s, mp, alpha, d) / (sz(0.0, mp, alpha, d).powi(2) * m_terms)
        } else if r > dd + 1.0 {
            let (a0, a1) = table2(alpha, d);
            (a0 - a1 / r) / r
        } else {
            let mp = J_MAX / r;
            basic_sum(J_MAX, J_MAX, mp, f64::INFINITY, alpha, d) / (sz(0.0, f64::INFINITY, alpha, d).powi(2) * J_MAX)
        }
    } else if alpha == 1 {
        if j <= J_MAX {
            basic_sum(j, m_terms, s, m, 1, d) / (sz(0.0, m, 1, d).powi(2) * m_terms)
        } else if r > dd + 1.0 {
            let (a0, a1) = table2(1, d);
            let (b0, b1) = table3(d);
            (a0 - a1 / r) / ((b0 + b1 * libm::log(m)).powi(2) * r)
        } else {
            let mp = J_MAX / r;
            let (b0, b1) = table3(d);
            basic_sum(J_MAX, J_MAX, mp, mp, 1, d) / ((b0 + b1 * libm::log(m)).powi(2) * J_MAX)
        }
    } else {
        // alpha = 2, unmodified.
        if r.ceil() > dd {
            let a0 = binom(4 * d, 2 * d) / binom(2 * d, d).powi(2);
            let a1 = dd / 2.0;
            (a0 - a1 / r) / m_terms
        } else {
            // Fewer strides than d: the exact sum (J = M here, a handful of terms).
            basic_sum(j, m_terms, s, m, 2, d) / (sz(0.0, m, 2, d).powi(2) * m_terms)
        }
    };
    1.0 / inv
}

/// A confidence level, checked to lie in (0, 1).
pub(crate) fn check_level(level: f64) -> Result<f64, crate::error::ConfigError> {
    if level > 0.0 && level < 1.0 {
        Ok(level)
    } else {
        Err(crate::error::ConfigError::invalid("ci", format!("a confidence level must lie in (0, 1), got {level}")))
    }
}

/// The (low, high) deviation bounds at confidence `level` for a deviation `dev` with `edf`
/// degrees of freedom.
pub fn chi2_interval(dev: f64, edf: f64, level: f64) -> (f64, f64) {
    let p = level.min(1.0 - level).abs() / 2.0;
    match ChiSquared::new(edf) {
        Ok(c) => {
            let lo = c.inverse_cdf(p);
            let hi = c.inverse_cdf(1.0 - p);
            ((edf / hi).sqrt() * dev, (edf / lo).sqrt() * dev)
        }
        Err(_) => (0.0, f64::INFINITY),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::simd::{FORCE, available};

    /// The identification as it was written before its loops were vectorised (one running
    /// lane index per term): the reference for the bits.
    fn noise_id_reference(u: &[f64], m: usize, dmax: u32) -> Option<NoiseId> {
        let blocks = (u.len() - 1) / m;
        if blocks < MIN_ID_POINTS {
            return None;
        }
        let mut x: Vec<f64> = (0..blocks.min(MAX_ID_POINTS)).map(|j| u[(j + 1) * m] - u[j * m]).collect();
        let n = x.len();
        let tm = (n as f64 - 1.0) / 2.0;
        let [sx, sxy] = lanes_sums(n, |k| [x[k], (k as f64 - tm) * x[k]]);
        let nf = n as f64;
        let xm = sx / nf;
        let sxx = nf * (nf * nf - 1.0) / 12.0;
        let slope = if sxx > 0.0 { sxy / sxx } else { 0.0 };
        let mut acc = [0.0f64; 8];
        for (t, v) in x.iter_mut().enumerate() {
            *v -= xm + slope * (t as f64 - tm);
            acc[t % 8] += *v;
        }
        let mut mu = reduce8(&acc) / nf;
        let mut d = 0u32;
        loop {
            // lag1_acf itself was left as it was written.
            let r1 = lag1_acf(&x, mu);
            let delta = r1 / (1.0 + r1);
            if delta < 0.25 || d >= dmax {
                let alpha = -(round_half_even(2.0 * delta) as i32) - 2 * d as i32;
                return Some(NoiseId { alpha, alpha_estimate: -2.0 * (delta + d as f64), d, delta });
            }
            let n = x.len() - 1;
            let mut acc = [0.0f64; 8];
            for k in 0..n {
                x[k] = x[k + 1] - x[k];
                acc[k % 8] += x[k];
            }
            x.pop();
            mu = reduce8(&acc) / n as f64;
            d += 1;
        }
    }

    /// Every build of the identification gives the reference's bits (alpha, d, delta and the
    /// unrounded estimate) on white, walking and twice-integrated noise, at factors that leave
    /// every remainder of the lanes, capped lengths included.
    #[test]
    fn the_identification_is_the_reference_one_on_every_isa() {
        let mut s = crate::rng::Stream::new(11, 0, 0);
        let mut orders = std::collections::BTreeSet::new();
        for (kind, len) in (0..3).flat_map(|k| [4_000usize, 40_123, 300_007].map(|n| (k, n))) {
            let (mut walk, mut walk2) = (0.0, 0.0);
            let y: Vec<f64> = (0..len)
                .map(|_| {
                    walk += s.normal();
                    walk2 += walk * 1e-3;
                    match kind {
                        0 => s.normal(),
                        1 => s.normal() + 0.05 * walk,
                        _ => walk2,
                    }
                })
                .collect();
            let mut u = vec![0.0];
            let mut acc = 0.0;
            for v in &y {
                acc += v;
                u.push(acc);
            }
            for m in [1usize, 2, 3, 5, 7, 8, 9, 13, 64, 100, 1001] {
                let want = noise_id_reference(&u, m, 2);
                for isa in available() {
                    FORCE.with(|f| f.set(Some(isa)));
                    let got = noise_id(&u, m, 2);
                    FORCE.with(|f| f.set(None));
                    let bits =
                        |i: Option<NoiseId>| i.map(|i| (i.alpha, i.d, i.delta.to_bits(), i.alpha_estimate.to_bits()));
                    assert_eq!(bits(got), bits(want), "{isa:?} kind {kind} len {len} m {m}");
                }
                orders.extend(want.map(|i| i.d));
            }
        }
        // Every differencing order was taken.
        assert_eq!(orders.into_iter().collect::<Vec<_>>(), [0, 1, 2]);
    }
}
