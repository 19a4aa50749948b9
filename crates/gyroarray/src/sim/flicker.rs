//! Bias instability (flicker, 1/f noise) as a bank of first-order Gauss-Markov processes
//! with correlation times one decade apart, scaled from its exact Allan variance so the floor
//! sits at 0.664 B over a band of averaging times; and the Allan variances of the processes.

use crate::noise::FLICKER_FLOOR_VAR;

/// Slow Gauss-Markov terms are advanced on a grid of tc / KNOT_DIVISOR (at least one sample)
/// and linearly interpolated between knots.
const KNOT_DIVISOR: f64 = 64.0;

#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct GmTerm {
    /// Correlation time, s.
    pub(crate) tc: f64,
    /// Samples between knots (1: every sample).
    pub(crate) step: u64,
    /// exp(-step dt / tc)
    pub(crate) phi: f64,
    /// Stationary std per unit B.
    pub(crate) sigma: f64,
    /// sigma * sqrt(1 - phi^2)
    pub(crate) drive: f64,
    /// Fast terms (tc < AVERAGE_BELOW samples) are sampled as their average over each sample
    /// interval, as an integrating sensor sees them, instead of at points: point samples of a
    /// process faster than the sampling alias its whole variance into white noise. The
    /// averages form an ARMA(1,1) sequence, generated exactly from one normal per sample by
    /// its innovations form A_k = phi A_(k-1) + c0 e_k + c1 e_(k-1).
    pub(crate) avg: Option<Averaged>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Averaged {
    pub(crate) c0: f64,
    pub(crate) c1: f64,
    /// Stationary variance of the averages.
    pub(crate) var: f64,
}

/// Terms with a correlation time below this many samples are averaged over each sample.
const AVERAGE_BELOW: f64 = 4.0;

impl Averaged {
    /// The averages over intervals h of a Gauss-Markov process of variance s2 and correlation
    /// time tc have autocovariance g0 = 2 s2 tc (h - tc (1 - phi)) / h^2 and
    /// g_k = s2 (tc/h)^2 (1 - phi)^2 phi^(k-1) for k >= 1 (phi = e^(-h/tc)). Then
    /// u_k = A_k - phi A_(k-1) is MA(1) with variance (1 + phi^2) g0 - 2 phi g1 and lag-1
    /// covariance (1 + phi^2) g1 - phi (g0 + g2), factored into c0 e_k + c1 e_(k-1) with the
    /// invertible root.
    pub(crate) fn new(s2: f64, tc: f64, h: f64) -> Self {
        let phi = libm::exp(-h / tc);
        let g0 = 2.0 * s2 * tc * (h - tc * (1.0 - phi)) / (h * h);
        let g1 = s2 * (tc / h) * (tc / h) * (1.0 - phi) * (1.0 - phi);
        let g2 = g1 * phi;
        let u0 = (1.0 + phi * phi) * g0 - 2.0 * phi * g1;
        let u1 = (1.0 + phi * phi) * g1 - phi * (g0 + g2);
        let disc = (u0 * u0 - 4.0 * u1 * u1).max(0.0).sqrt();
        let c0 = ((u0 + disc) / 2.0).sqrt();
        let c1 = if c0 > 0.0 { u1 / c0 } else { 0.0 };
        Self { c0, c1, var: g0 }
    }
}

/// Allan variance of a first-order Gauss-Markov process of variance `s2` and correlation time
/// `tc` at averaging time `tau` (continuous time):
/// (2 s2 tc / tau) [1 - (tc / 2 tau) (3 - 4 e^(-tau/tc) + e^(-2 tau/tc))].
pub fn gauss_markov_avar(tau: f64, s2: f64, tc: f64) -> f64 {
    let x = tau / tc;
    let g = if x < 1e-2 {
        // Series of the bracket: x^2/3 - x^3/4 + 7 x^4/60 - x^5/24 + ...
        x * x * (1.0 / 3.0 - x * (0.25 - x * (7.0 / 60.0 - x / 24.0)))
    } else {
        1.0 - (3.0 - 4.0 * libm::exp(-x) + libm::exp(-2.0 * x)) / (2.0 * x)
    };
    2.0 * s2 * tc / tau * g
}

/// Allan variance of a discrete first-order autoregression x_k = phi x_(k-1) + w_k of stationary
/// variance `s2`, at averaging factor `m` (real m interpolates between the integers):
/// (s2 / m^2) [m + 2 phi (m (1 - phi) - (1 - phi^m)) / (1 - phi)^2 - phi (1 - phi^m)^2 / (1 - phi)^2].
pub fn ar1_avar(m: f64, s2: f64, phi: f64) -> f64 {
    let c = 1.0 - phi;
    let pm = 1.0 - libm::pow(phi, m);
    s2 / (m * m) * (m + (2.0 * phi * (m * c - pm) - phi * pm * pm) / (c * c))
}

/// The bank's Allan variance per unit B^2 at `tau`: terms advanced every sample by the exact
/// discrete formula, slow (interpolated) terms by the continuous one (all continuous when
/// `dt` is 0).
pub(crate) fn bank_avar_dt(bank: &[GmTerm], tau: f64, dt: f64) -> f64 {
    bank.iter()
        .map(|t| {
            if t.step == 1 && t.avg.is_none() && dt > 0.0 {
                ar1_avar(tau / dt, t.sigma * t.sigma, t.phi)
            } else {
                gauss_markov_avar(tau, t.sigma * t.sigma, t.tc)
            }
        })
        .sum()
}

pub(crate) fn build_bank(tau_min: f64, tau_max: f64, dt: f64) -> Vec<GmTerm> {
    let lo = tau_min / 15.0;
    let hi = tau_max / 0.3;
    let count = (libm::log10(hi / lo) - 1e-9).ceil().max(0.0) as usize + 1;
    let s2 = core::f64::consts::LN_10 / core::f64::consts::PI;
    let mut bank: Vec<GmTerm> = (0..count)
        .map(|j| {
            let tc = lo * libm::pow(10.0, j as f64);
            GmTerm {
                tc,
                step: ((tc / (KNOT_DIVISOR * dt)).floor() as u64).max(1),
                phi: 0.0,
                sigma: s2.sqrt(),
                drive: 0.0,
                avg: None,
            }
        })
        .collect();
    // Averaged sampling for the fast terms (set before the level is fixed: it changes the
    // Allan variance the level is computed from).
    for t in &mut bank {
        if t.tc < AVERAGE_BELOW * dt {
            t.avg = Some(Averaged::new(1.0, t.tc, dt));
        }
    }
    for t in &mut bank {
        t.phi = libm::exp(-(t.step as f64) * dt / t.tc);
    }
    // Fix the level: the log-mean of the bank's Allan variance over the band is the flicker floor.
    let points = 64;
    let mean_log = (0..points)
        .map(|p| {
            let tau = tau_min * libm::pow(tau_max / tau_min, (p as f64 + 0.5) / points as f64);
            libm::log(bank_avar_dt(&bank, tau, dt) / FLICKER_FLOOR_VAR)
        })
        .sum::<f64>()
        / points as f64;
    let scale = libm::exp(-0.5 * mean_log);
    for t in &mut bank {
        t.sigma *= scale;
        t.drive = t.sigma * libm::sqrt(1.0 - t.phi * t.phi);
        if t.avg.is_some() {
            t.avg = Some(Averaged::new(t.sigma * t.sigma, t.tc, dt));
        }
    }
    bank
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gm_avar_limits() {
        let (s2, tc) = (2.0, 10.0);
        // tau >> tc: white noise 2 s2 tc / tau; tau << tc: random walk 2 s2 tau / (3 tc).
        let big = 1e6;
        assert!((gauss_markov_avar(big, s2, tc) / (2.0 * s2 * tc / big) - 1.0).abs() < 1e-4);
        let small = 1e-4;
        assert!((gauss_markov_avar(small, s2, tc) / (2.0 * s2 * small / (3.0 * tc)) - 1.0).abs() < 1e-4);
        // The series and the closed form agree where they meet.
        let a = gauss_markov_avar(0.0999999, s2, tc);
        let b = gauss_markov_avar(0.1000001, s2, tc);
        assert!((a / b - 1.0).abs() < 1e-5);
    }

    #[test]
    fn ar1_avar_against_brute_force() {
        for (phi, m) in [(0.2, 1usize), (0.2, 7), (0.9, 3), (0.99, 40), (0.5, 100)] {
            // (Var(S1) - Cov(S1, S2)) / m^2 from the autocovariance phi^|h|.
            let mut var = 0.0;
            let mut cov = 0.0;
            for i in 0..m {
                for j in 0..m {
                    var += libm::pow(phi, (i as f64 - j as f64).abs());
                    cov += libm::pow(phi, (m + j - i) as f64);
                }
            }
            let brute = (var - cov) / (m * m) as f64;
            let f = ar1_avar(m as f64, 1.0, phi);
            assert!((f / brute - 1.0).abs() < 1e-10, "phi {phi} m {m}: {f} vs {brute}");
        }
        // Slow processes sampled finely follow the continuous formula.
        let (dt, tc) = (1e-3, 1.0);
        for tau in [0.3, 2.0, 50.0] {
            let d = ar1_avar(tau / dt, 1.0, (-dt / tc).exp());
            let c = gauss_markov_avar(tau, 1.0, tc);
            assert!((d / c - 1.0).abs() < 2e-3, "tau {tau}: {d} vs {c}");
        }
    }

    #[test]
    fn bank_is_flat_over_its_band() {
        for (lo, hi) in [(0.1, 21600.0), (0.05, 480.0), (1.0, 10.0)] {
            let dt = lo / 10.0;
            let bank = build_bank(lo, hi, dt);
            for p in 0..=50 {
                let tau = lo * (hi / lo).powf(p as f64 / 50.0);
                let r = (bank_avar_dt(&bank, tau, dt) / FLICKER_FLOOR_VAR).sqrt();
                assert!((r - 1.0).abs() < 0.025, "band [{lo}, {hi}] tau {tau}: {r}");
            }
        }
    }
}
