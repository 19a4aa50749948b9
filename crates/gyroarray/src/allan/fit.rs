//! The IEEE Std 952 noise terms from an Allan deviation curve.
//!
//! Two methods:
//!
//! - [`NoiseFit::weighted`]: a weighted non-negative least-squares fit of the whole model
//!   sigma^2(tau) = 3 Q^2/tau^2 + N^2/tau + (2 ln 2/pi) B^2 + K^2 tau/3 + R^2 tau^2/2
//!   to the measured Allan variances. An Allan variance estimate with edf degrees of freedom
//!   has variance 2 sigma^4 / edf, so each point is weighted by edf / (2 sigma_model^4),
//!   iterated with the model's own prediction (iteratively reweighted least squares; weighting
//!   by the data instead would favour points that came out low). Overlapping estimates at
//!   nearby taus are correlated, so a point's weight is also divided by the number of curve
//!   points around it (a triangular kernel two octaves wide): a dense grid (100 taus per
//!   decade) then carries no more information than an octave grid, and the intervals stay
//!   honest. The non-negativity constraint is solved exactly (every subset of the five terms,
//!   32 small least-squares problems). Confidence intervals come from the fit's covariance at
//!   the curve's confidence level, scaled up by the reduced chi-square when the model does not
//!   describe the data. A term the data do not support (fitted as zero, or with an interval
//!   reaching zero) is reported as an upper bound, never as NaN.
//!
//!   Measured on simulated data (ARW 0.3 deg/sqrt(h), B 50 deg/h, RRW 200 deg/h/sqrt(h), 6 h
//!   at 100 Hz, octave taus, 50 seeds): ARW within 0.2% in 90% of seeds, B within 1%, RRW
//!   within 25%; the 68% intervals covered the truth in 32 of 50 seeds for each term.
//! - [`read_off`]: the classic slope read-off: N where the curve is closest to slope -1/2
//!   (the -1/2 line's value at tau = 1 s), K where it is closest to +1/2 (the +1/2 line at
//!   tau = 3 s), B = the minimum / 0.6643. Fragile (it reads one point and ignores the other
//!   terms there), kept because datasheets and papers quote it.

use super::{Curve, Deviation};
use crate::noise::{FLICKER_FLOOR, FLICKER_FLOOR_VAR, NoiseParams};
use crate::units::{Angle, AngleRandomWalk, AngularRate, RateRamp, RateRandomWalk};
use statrs::distribution::{ContinuousCDF, Normal};

/// One fitted term, in the canonical unit of its kind (deg, deg/sqrt(s), deg/s, deg/s/sqrt(s),
/// deg/s^2).
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct Term {
    /// The estimate; when `upper_bound_only`, the upper bound.
    pub value: f64,
    /// Lower end of the confidence interval (0 for an upper bound).
    pub ci_low: f64,
    /// Upper end of the confidence interval.
    pub ci_high: f64,
    /// The data do not show this term: `value` is an upper bound at the confidence level.
    pub upper_bound_only: bool,
}

/// The five terms with confidence intervals.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct NoiseFit {
    /// Q, deg.
    pub quantization: Term,
    /// N, deg/sqrt(s).
    pub arw: Term,
    /// B, deg/s.
    pub bias_instability: Term,
    /// K, deg/s/sqrt(s).
    pub rrw: Term,
    /// R, deg/s^2.
    pub rate_ramp: Term,
    /// Confidence level of the intervals.
    pub ci_level: f64,
    /// Points of the curve the fit used.
    pub points: usize,
    /// The shortest averaging factor the fit used.
    pub from_m: usize,
    /// Reduced chi-square of the fit (about 1 when the model describes the data within the
    /// points' own uncertainty; the intervals are widened by its square root when above 1).
    pub reduced_chi2: f64,
}

/// Why a fit could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum FitError {
    /// The IEEE 952 model describes the Allan variance only.
    #[error("the noise-term model is for the Allan deviation (oadev or adev), not {0}")]
    Deviation(&'static str),
    /// Too few usable points.
    #[error("{0} usable curve points; a fit needs at least 2")]
    TooFewPoints(usize),
}

const TERMS: usize = 5;

pub(crate) fn basis(tau: f64) -> [f64; TERMS] {
    [3.0 / (tau * tau), 1.0 / tau, FLICKER_FLOOR_VAR, tau / 3.0, tau * tau / 2.0]
}

/// The weighted normal equations of all five columns, scaled for conditioning: each column
/// by its weighted norm. A subset's equations are the rows and columns of its members (every
/// entry is its own sum over the points, in the points' order, whatever the subset), so the
/// 31 subset fits of [`nnls`] share one pass over the points instead of one each.
struct Gram {
    /// The weighted norm of each column.
    scale: [f64; TERMS],
    /// sum w x_p x_q over the points, x = the columns divided by their scale.
    a: [[f64; TERMS]; TERMS],
    /// sum w x_p y.
    b: [f64; TERMS],
}

impl Gram {
    fn of(rows: &[[f64; TERMS]], y: &[f64], w: &[f64]) -> Self {
        let scale: [f64; TERMS] =
            std::array::from_fn(|j| rows.iter().zip(w).map(|(r, wi)| wi * r[j] * r[j]).sum::<f64>().sqrt());
        let mut a = [[0.0; TERMS]; TERMS];
        let mut b = [0.0; TERMS];
        for ((r, yi), wi) in rows.iter().zip(y).zip(w) {
            for p in 0..TERMS {
                let xp = r[p] / scale[p];
                b[p] += wi * xp * yi;
                for q in 0..TERMS {
                    a[p][q] += wi * xp * r[q] / scale[q];
                }
            }
        }
        Self { scale, a, b }
    }

    /// Solves the weighted least-squares problem on the columns in `set` (ascending); None
    /// when singular. Returns the coefficients (zeros outside the set) and the inverse normal
    /// matrix (in the original scaling) for the set's columns.
    fn solve(&self, set: &[usize]) -> Option<([f64; TERMS], Vec<f64>)> {
        let k = set.len();
        let scale: Vec<f64> = set.iter().map(|&j| self.scale[j]).collect();
        if scale.iter().any(|s| !(*s > 0.0 && s.is_finite())) {
            return None;
        }
        let a = |p: usize, q: usize| self.a[set[p]][set[q]];
        // Cholesky of the scaled normal matrix, then its inverse.
        let mut l = vec![0.0; k * k];
        for j in 0..k {
            let d = a(j, j) - (0..j).map(|p| l[j * k + p] * l[j * k + p]).sum::<f64>();
            if d <= 1e-12 {
                return None;
            }
            l[j * k + j] = d.sqrt();
            for i in j + 1..k {
                l[i * k + j] = (a(i, j) - (0..j).map(|p| l[i * k + p] * l[j * k + p]).sum::<f64>()) / l[j * k + j];
            }
        }
        let solve = |rhs: &[f64]| -> Vec<f64> {
            let mut z = rhs.to_vec();
            for i in 0..k {
                z[i] = (z[i] - (0..i).map(|p| l[i * k + p] * z[p]).sum::<f64>()) / l[i * k + i];
            }
            for i in (0..k).rev() {
                z[i] = (z[i] - (i + 1..k).map(|p| l[p * k + i] * z[p]).sum::<f64>()) / l[i * k + i];
            }
            z
        };
        let b: Vec<f64> = set.iter().map(|&j| self.b[j]).collect();
        let cs = solve(&b);
        let mut c = [0.0; TERMS];
        for (p, &j) in set.iter().enumerate() {
            c[j] = cs[p] / scale[p];
        }
        let mut inv = vec![0.0; k * k];
        for q in 0..k {
            let mut e = vec![0.0; k];
            e[q] = 1.0;
            let col = solve(&e);
            for p in 0..k {
                inv[p * k + q] = col[p] / (scale[p] * scale[q]);
            }
        }
        Some((c, inv))
    }
}

fn cost(rows: &[[f64; TERMS]], y: &[f64], w: &[f64], c: &[f64; TERMS]) -> f64 {
    rows.iter()
        .zip(y)
        .zip(w)
        .map(|((r, yi), wi)| {
            let p: f64 = r.iter().zip(c).map(|(a, b)| a * b).sum();
            wi * (yi - p) * (yi - p)
        })
        .sum()
}

/// Exact non-negative least squares for five columns: the best of the feasible subset fits.
fn nnls(rows: &[[f64; TERMS]], y: &[f64], w: &[f64]) -> (Vec<usize>, [f64; TERMS]) {
    let mut best: (f64, Vec<usize>, [f64; TERMS]) = (cost(rows, y, w, &[0.0; TERMS]), Vec::new(), [0.0; TERMS]);
    let gram = Gram::of(rows, y, w);
    for mask in 1u32..(1 << TERMS) {
        let set: Vec<usize> = (0..TERMS).filter(|j| mask & (1 << j) != 0).collect();
        if set.len() > rows.len() {
            continue;
        }
        if let Some((c, _)) = gram.solve(&set)
            && set.iter().all(|&j| c[j] >= 0.0)
        {
            let e = cost(rows, y, w, &c);
            if e < best.0 {
                best = (e, set, c);
            }
        }
    }
    (best.1, best.2)
}

/// [`NoiseFit::weighted`]'s shortest averaging factor: every point. A sensor low-pass distorts the
/// shortest taus (they describe the filter, not the gyro) and, with their huge degrees of
/// freedom, pulls the fit: on the `paper` preset (40 Hz at 150 Hz) fitting from one sample
/// gives ARW 0.50 instead of 0.70 deg/sqrt(h), from 0.1 s 0.65-0.74 on its four gyros, with
/// intervals that mostly cover 0.70. Start such fits above the
/// filter's time constant with [`NoiseFit::weighted_from`] (`--fit-tau-min` on the command
/// line). On unfiltered data the short taus are what pins ARW and quantization down: from 10
/// samples up, ARW and RRW miss the acceptance bounds of tests/allan_fit.rs.
pub const FIT_MIN_M: usize = 1;

/// [`NoiseFit::auto`] accepts the first start whose reduced chi-square is below this.
pub const AUTO_CHI2: f64 = 3.0;
/// [`NoiseFit::auto`] tries at most this many points skipped.
pub const AUTO_MAX_SKIP: usize = 8;

impl NoiseFit {
    /// Fits the five terms to an Allan deviation curve from averaging factor [`FIT_MIN_M`] up
    /// (see the module docs).
    pub fn weighted(curve: &Curve) -> Result<Self, FitError> {
        Self::weighted_from(curve, FIT_MIN_M)
    }

    /// The fit from the first tau where the model describes the data: starting from each of
    /// the first few points in turn, the first start whose reduced chi-square is below
    /// [`AUTO_CHI2`] (or, when none is, the start with the smallest). A sensor low-pass, sample
    /// doubling or other sampling-chain effects make the shortest taus disagree with every
    /// IEEE 952 curve; this skips them, and leaves a clean curve's fit untouched.
    ///
    /// The skipped points still bound the quantization term the fit extrapolates into them
    /// (see [`Self::within_skipped`]).
    pub fn auto(curve: &Curve) -> Result<Self, FitError> {
        let ms: Vec<usize> = curve.points.iter().map(|p| p.m).take(AUTO_MAX_SKIP + 1).collect();
        let mut best: Option<Self> = None;
        for &m in &ms {
            let Ok(f) = Self::weighted_from(curve, m) else { break };
            if f.points < 4 {
                break;
            }
            if f.reduced_chi2 < AUTO_CHI2 {
                return Ok(f.within_skipped(curve));
            }
            if best.as_ref().is_none_or(|b| f.reduced_chi2 < b.reduced_chi2) {
                best = Some(f);
            }
        }
        best.map_or_else(|| Self::weighted(curve), |f| Ok(f.within_skipped(curve)))
    }

    /// The fit with its quantization term held to what the points it skipped allow. Each
    /// term adds its own Allan variance, so none may exceed the measured curve at any tau; a
    /// fit started above the shortest taus is not held to them and can put there a
    /// quantization term (3 Q^2 / tau^2) that the shortest taus contradict by orders of
    /// magnitude: a sensor's low-pass bends the curve down at short taus, flicker flattens
    /// it above, and the steep stretch between reads as quantization (on a simulated 200 Hz
    /// gyro behind a 20 Hz low-pass, Q = 0.024 deg, 3 Q^2 / dt^2 = 68 (deg/s)^2 where the
    /// samples' Allan variance is 0.03). Quantization comes after the sensor's filter (it is
    /// the output's rounding), so a skipped point bounds it exactly: Q^2 <= ci_high^2 tau^2 /
    /// 3. A Q above that bound is not resolved: the bound is kept as an upper bound only.
    /// White noise is not held so: the low-pass lowers the shortest taus below it.
    pub fn within_skipped(mut self, curve: &Curve) -> Self {
        let bound = curve
            .points
            .iter()
            .filter(|p| p.m < self.from_m && p.ci_high > 0.0 && p.ci_high.is_finite())
            .map(|p| p.ci_high * p.ci_high / basis(p.tau_s)[0])
            .fold(f64::INFINITY, f64::min);
        if bound.is_finite() && self.quantization.value * self.quantization.value > bound {
            let b = bound.sqrt();
            self.quantization = Term { value: b, ci_low: 0.0, ci_high: b, upper_bound_only: true };
        }
        self
    }

    /// [`NoiseFit::weighted`] on the points with averaging factor >= `min_m`.
    pub fn weighted_from(curve: &Curve, min_m: usize) -> Result<Self, FitError> {
        if !matches!(curve.deviation, Deviation::Oadev | Deviation::Adev) {
            return Err(FitError::Deviation(curve.deviation.name()));
        }
        let pts: Vec<_> = curve
            .points
            .iter()
            .filter(|p| p.m >= min_m && p.dev > 0.0 && p.dev.is_finite() && p.edf > 0.0 && p.edf.is_finite())
            .collect();
        if pts.len() < 2 {
            return Err(FitError::TooFewPoints(pts.len()));
        }
        let rows: Vec<[f64; TERMS]> = pts.iter().map(|p| basis(p.tau_s)).collect();
        let y: Vec<f64> = pts.iter().map(|p| p.dev * p.dev).collect();
        // The correlation discount: points around each one, counted with a triangular kernel two
        // octaves wide (a neighbour one octave away counts half). Overlapping estimates an
        // octave apart share much of their data; on an octave grid this halves each point's
        // information, and a denser grid is discounted in proportion. The kernel's width was
        // set by measurement: the intervals' coverage on simulated data (tests/allan_fit.rs).
        // Points two octaves away or more add +0.0 to a positive sum (the point itself adds 1):
        // they are skipped, without their logarithm.
        let density: Vec<f64> = pts
            .iter()
            .map(|p| {
                pts.iter()
                    .map(|q| q.tau_s / p.tau_s)
                    .filter(|r| *r > 0.25 && *r < 4.0)
                    .map(|r| (1.0 - r.log2().abs() / 2.0).max(0.0))
                    .sum::<f64>()
            })
            .collect();
        let mut pred = y.clone();
        let mut w = vec![0.0; y.len()];
        let (mut set, mut c) = (Vec::new(), [0.0; TERMS]);
        for _ in 0..50 {
            for i in 0..y.len() {
                let p = pred[i].max(y[i] * 1e-6).max(f64::MIN_POSITIVE);
                w[i] = pts[i].edf / (2.0 * p * p * density[i]);
            }
            (set, c) = nnls(&rows, &y, &w);
            let next: Vec<f64> = rows.iter().map(|r| r.iter().zip(&c).map(|(a, b)| a * b).sum()).collect();
            let change =
                next.iter().zip(&pred).map(|(a, b)| ((a - b) / b.max(f64::MIN_POSITIVE)).abs()).fold(0.0, f64::max);
            pred = next;
            if change < 1e-10 {
                break;
            }
        }
        // The weights make each residual's expected square about 1 per point of information; a
        // model that does not describe the data (a filter's roll-off, a term outside the five)
        // leaves larger residuals, and the covariance is scaled up by the reduced chi-square
        // (the Birge ratio) so the intervals include that model error.
        let dof = (pts.len() as f64 / density.iter().sum::<f64>() * pts.len() as f64 - set.len() as f64).max(1.0);
        let chi2 = cost(&rows, &y, &w, &c) / dof;
        let birge = chi2.max(1.0);
        let z = Normal::standard().inverse_cdf(0.5 + curve.ci_level / 2.0) * birge.sqrt();
        let gram = Gram::of(&rows, &y, &w);
        let term = |j: usize| -> Term {
            // Standard error of c_j with j in the active set (added to it when fitted as zero).
            let mut s = set.clone();
            if !s.contains(&j) {
                s.push(j);
                s.sort_unstable();
            }
            let se = gram.solve(&s).map(|(_, inv)| {
                let p = s.iter().position(|&x| x == j).unwrap_or(0);
                inv[p * s.len() + p].max(0.0).sqrt()
            });
            match (set.contains(&j), se) {
                (true, Some(se)) if c[j] - z * se > 0.0 => Term {
                    value: c[j].sqrt(),
                    ci_low: (c[j] - z * se).sqrt(),
                    ci_high: (c[j] + z * se).sqrt(),
                    upper_bound_only: false,
                },
                (true, Some(se)) => {
                    // Fitted, but not distinguishable from zero at this level.
                    let b = (c[j] + z * se).sqrt();
                    Term { value: b, ci_low: 0.0, ci_high: b, upper_bound_only: true }
                }
                (true, None) => {
                    Term { value: c[j].sqrt(), ci_low: 0.0, ci_high: f64::INFINITY, upper_bound_only: false }
                }
                (false, se) => {
                    // Not supported by the data: the largest value the fit's uncertainty
                    // allows, or, when even that is undefined, what the measured curve's
                    // upper confidence limits allow on their own.
                    let curve_bound =
                        pts.iter().zip(&rows).map(|(p, r)| p.ci_high * p.ci_high / r[j]).fold(f64::INFINITY, f64::min);
                    let bound = se.map_or(curve_bound, |se| (z * se).min(curve_bound));
                    Term { value: bound.sqrt(), ci_low: 0.0, ci_high: bound.sqrt(), upper_bound_only: true }
                }
            }
        };
        Ok(Self {
            quantization: term(0),
            arw: term(1),
            bias_instability: term(2),
            rrw: term(3),
            rate_ramp: term(4),
            ci_level: curve.ci_level,
            points: pts.len(),
            from_m: pts[0].m,
            reduced_chi2: chi2,
        })
    }

    /// The fitted terms as [`NoiseParams`] (upper bounds count as zero).
    pub fn params(&self) -> NoiseParams {
        let v = |t: &Term| if t.upper_bound_only { 0.0 } else { t.value };
        NoiseParams {
            quantization: Angle::from_deg(v(&self.quantization)),
            arw: AngleRandomWalk::from_deg_per_sqrt_s(v(&self.arw)),
            bias_instability: AngularRate::from_deg_per_s(v(&self.bias_instability)),
            rrw: RateRandomWalk::from_deg_per_s_per_sqrt_s(v(&self.rrw)),
            rate_ramp: RateRamp::from_deg_per_s2(v(&self.rate_ramp)),
        }
    }
}

/// The slope read-off (see the module docs), on the points with at least 5 degrees of
/// freedom. N and K are None when the curve never comes within 0.15 of their slope on their
/// side of the minimum.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[non_exhaustive]
pub struct ReadOff {
    /// N, deg/sqrt(s): the -1/2 line at tau = 1 s.
    pub arw: Option<f64>,
    /// B, deg/s: the curve's minimum / 0.6643 (None only for curves under three points).
    pub bias_instability: Option<f64>,
    /// K, deg/s/sqrt(s): the +1/2 line at tau = 3 s.
    pub rrw: Option<f64>,
}

/// Reads N, B and K off an Allan deviation curve.
pub fn read_off(curve: &Curve) -> ReadOff {
    // The noisiest tail (fewer than 5 degrees of freedom) would offer spurious slopes and minima.
    let p: Vec<_> = curve.points.iter().filter(|p| p.dev > 0.0 && p.dev.is_finite() && p.edf >= 5.0).collect();
    if p.len() < 3 {
        return ReadOff::default();
    }
    // Local log-log slopes at interior points (central differences).
    let slope = |i: usize| (p[i + 1].dev / p[i - 1].dev).ln() / (p[i + 1].tau_s / p[i - 1].tau_s).ln();
    let (imin, min) =
        p.iter().enumerate().map(|(i, q)| (i, q.dev)).fold((0, f64::INFINITY), |a, b| if b.1 < a.1 { b } else { a });
    // The -1/2 line is sought left of the minimum, the +1/2 line right of it.
    let closest = |target: f64, range: std::ops::Range<usize>| -> Option<usize> {
        range
            .map(|i| (i, (slope(i) - target).abs()))
            .filter(|(_, d)| *d < 0.15)
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(i, _)| i)
    };
    let arw = closest(-0.5, 1..imin.clamp(1, p.len() - 1)).map(|i| p[i].dev * p[i].tau_s.sqrt());
    let rrw = closest(0.5, (imin + 1).min(p.len() - 1)..p.len() - 1).map(|i| p[i].dev * (3.0 / p[i].tau_s).sqrt());
    let bias_instability = Some(min / FLICKER_FLOOR);
    ReadOff { arw, bias_instability, rrw }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One subset's weighted least squares formed from the points directly (the fit's solver
    /// before [`Gram`] shared the normal equations between subsets).
    fn wls_reference(rows: &[[f64; TERMS]], y: &[f64], w: &[f64], set: &[usize]) -> Option<([f64; TERMS], Vec<f64>)> {
        let k = set.len();
        let scale: Vec<f64> =
            set.iter().map(|&j| rows.iter().zip(w).map(|(r, wi)| wi * r[j] * r[j]).sum::<f64>().sqrt()).collect();
        if scale.iter().any(|s| !(*s > 0.0 && s.is_finite())) {
            return None;
        }
        let mut a = vec![0.0; k * k];
        let mut b = vec![0.0; k];
        for ((r, yi), wi) in rows.iter().zip(y).zip(w) {
            for p in 0..k {
                let xp = r[set[p]] / scale[p];
                b[p] += wi * xp * yi;
                for q in 0..k {
                    a[p * k + q] += wi * xp * r[set[q]] / scale[q];
                }
            }
        }
        // The same Cholesky and solves as Gram::solve, on the subset's own sums.
        let mut full = Gram { scale: [1.0; TERMS], a: [[0.0; TERMS]; TERMS], b: [0.0; TERMS] };
        for p in 0..k {
            full.scale[p] = scale[p];
            full.b[p] = b[p];
            for q in 0..k {
                full.a[p][q] = a[p * k + q];
            }
        }
        let (c, inv) = full.solve(&(0..k).collect::<Vec<_>>())?;
        let mut out = [0.0; TERMS];
        for (p, &j) in set.iter().enumerate() {
            out[j] = c[p];
        }
        Some((out, inv))
    }

    /// Every subset's fit from the shared normal equations is, bit for bit, the fit formed
    /// from the points for that subset alone: fresh seeded curves (octave and dense grids,
    /// random weights), and a column of zeros that only the subsets holding it refuse.
    #[test]
    fn shared_normal_equations_give_each_subsets_own_fit() {
        let seed = crate::rng::clock_seed(7);
        let mut s = crate::rng::Stream::new(seed, 0, 0);
        for (case, n) in [2usize, 5, 22, 540].into_iter().enumerate() {
            let taus: Vec<f64> = (0..n).map(|i| 0.01 * 10f64.powf(5.0 * i as f64 / n as f64)).collect();
            let mut rows: Vec<[f64; TERMS]> = taus.iter().map(|&t| basis(t)).collect();
            if case == 2 {
                rows.iter_mut().for_each(|r| r[4] = 0.0);
            }
            let y: Vec<f64> = rows.iter().map(|r| r.iter().sum::<f64>() * (1.0 + 0.1 * s.normal()).abs()).collect();
            let w: Vec<f64> = y.iter().map(|v| (1.0 + s.uniform().abs() * 1e3) / (v * v)).collect();
            let gram = Gram::of(&rows, &y, &w);
            for mask in 1u32..(1 << TERMS) {
                let set: Vec<usize> = (0..TERMS).filter(|j| mask & (1 << j) != 0).collect();
                let (got, want) = (gram.solve(&set), wls_reference(&rows, &y, &w, &set));
                let bits = |f: Option<([f64; TERMS], Vec<f64>)>| {
                    f.map(|(c, inv)| (c.map(f64::to_bits), inv.iter().map(|v| v.to_bits()).collect::<Vec<_>>()))
                };
                assert_eq!(bits(got), bits(want), "seed {seed}, {n} points, subset {set:?}");
            }
        }
    }
}
