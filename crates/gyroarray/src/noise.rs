//! The five IEEE Std 952-1997 noise terms of a gyro and their theoretical Allan variance.
//!
//! sigma^2(tau) = 3 Q^2 / tau^2 + N^2 / tau + (2 ln 2 / pi) B^2 + K^2 tau / 3 + R^2 tau^2 / 2
//!
//! with Q the quantization noise (an angle), N the angle random walk, B the bias instability
//! (flicker noise of one-sided rate PSD B^2 / (2 pi f)), K the rate random walk and R the rate
//! ramp. In canonical units (deg, deg/sqrt(s), deg/s, deg/s/sqrt(s), deg/s^2) sigma is in deg/s.

use crate::units::{Angle, AngleRandomWalk, AngularRate, RateRamp, RateRandomWalk};

/// sqrt(2 ln 2 / pi): the flat Allan deviation floor of flicker noise per unit of B (0.6643).
pub const FLICKER_FLOOR: f64 = 0.664_282_470_267_960_1;

/// 2 ln 2 / pi: the flicker Allan variance floor per unit of B^2.
pub const FLICKER_FLOOR_VAR: f64 = 0.441_271_200_305_303_2;

/// The five IEEE 952 terms. All default to zero (a perfect gyro).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[non_exhaustive]
pub struct NoiseParams {
    /// Q: quantization noise, an angle.
    pub quantization: Angle,
    /// N: angle random walk.
    pub arw: AngleRandomWalk,
    /// B: bias instability (the flicker-noise coefficient, not the Allan floor 0.664 B).
    pub bias_instability: AngularRate,
    /// K: rate random walk.
    pub rrw: RateRandomWalk,
    /// R: rate ramp.
    pub rate_ramp: RateRamp,
}

/// The contribution of each term to the Allan variance at one tau, (deg/s)^2.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[non_exhaustive]
pub struct AvarTerms {
    /// 3 Q^2 / tau^2
    pub quantization: f64,
    /// N^2 / tau
    pub arw: f64,
    /// (2 ln 2 / pi) B^2
    pub bias_instability: f64,
    /// K^2 tau / 3
    pub rrw: f64,
    /// R^2 tau^2 / 2
    pub rate_ramp: f64,
}

impl AvarTerms {
    /// The sum of the terms.
    pub fn total(&self) -> f64 {
        self.quantization + self.arw + self.bias_instability + self.rrw + self.rate_ramp
    }
}

impl NoiseParams {
    /// Per-term Allan variance at averaging time `tau_s` (seconds), in (deg/s)^2.
    pub fn avar_terms(&self, tau_s: f64) -> AvarTerms {
        let q = self.quantization.deg_value();
        let n = self.arw.deg_per_sqrt_s_value();
        let b = self.bias_instability.deg_per_s_value();
        let k = self.rrw.deg_per_s_per_sqrt_s_value();
        let r = self.rate_ramp.deg_per_s2_value();
        AvarTerms {
            quantization: 3.0 * q * q / (tau_s * tau_s),
            arw: n * n / tau_s,
            bias_instability: FLICKER_FLOOR_VAR * b * b,
            rrw: k * k * tau_s / 3.0,
            rate_ramp: r * r * tau_s * tau_s / 2.0,
        }
    }

    /// Theoretical Allan variance at `tau_s` seconds, (deg/s)^2.
    pub fn avar(&self, tau_s: f64) -> f64 {
        self.avar_terms(tau_s).total()
    }

    /// Theoretical Allan deviation at `tau_s` seconds, deg/s.
    pub fn adev(&self, tau_s: f64) -> f64 {
        self.avar(tau_s).sqrt()
    }

    /// True when every term is finite and non-negative.
    pub fn is_valid(&self) -> bool {
        [
            self.quantization.deg_value(),
            self.arw.deg_per_sqrt_s_value(),
            self.bias_instability.deg_per_s_value(),
            self.rrw.deg_per_s_per_sqrt_s_value(),
            self.rate_ramp.deg_per_s2_value(),
        ]
        .iter()
        .all(|v| v.is_finite() && *v >= 0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flicker_constants() {
        let v = 2.0 * core::f64::consts::LN_2 / core::f64::consts::PI;
        assert!((FLICKER_FLOOR_VAR - v).abs() < 1e-16);
        assert!((FLICKER_FLOOR - v.sqrt()).abs() < 1e-16);
    }

    #[test]
    fn slopes() {
        let p = NoiseParams { arw: AngleRandomWalk::from_deg_per_sqrt_h(0.3), ..Default::default() };
        // ARW is read at tau = 1 s on the -1/2 line.
        assert!((p.adev(1.0) - 0.005).abs() < 1e-15);
        assert!((p.adev(4.0) - 0.0025).abs() < 1e-15);
        let k = NoiseParams { rrw: RateRandomWalk::from_deg_per_s_per_sqrt_s(2.0), ..Default::default() };
        // K is read at tau = 3 s on the +1/2 line.
        assert!((k.adev(3.0) - 2.0).abs() < 1e-15);
        let b = NoiseParams { bias_instability: AngularRate::from_deg_per_h(100.0), ..Default::default() };
        assert!((b.adev(123.0) - FLICKER_FLOOR * 100.0 / 3600.0).abs() < 1e-15);
        let q = NoiseParams {
            quantization: Angle::from_deg(1.0),
            rate_ramp: RateRamp::from_deg_per_s2(0.0),
            ..Default::default()
        };
        assert!((q.avar(1.0) - 3.0).abs() < 1e-15);
        let r = NoiseParams { rate_ramp: RateRamp::from_deg_per_s2(2.0), ..Default::default() };
        assert!((r.avar(1.0) - 2.0).abs() < 1e-15);
    }
}
