//! Built-in simulation presets.
//!
//! ## `paper`: the source paper's 4-gyro MPU-6050 array
//!
//! 150 Hz, 72,000 samples (480 s), static, 40 Hz sensor bandwidth, 131 LSB/(deg/s), +-250 deg/s.
//! The paper reports, from Allan analysis of its recording, ARW 0.70 deg/sqrt(h) and bias
//! instability 222.79 deg/h for one gyro, and 0.40 deg/sqrt(h) and 71.11 deg/h for the
//! weighted average of the four. How the preset reproduces that:
//!
//! - Each gyro gets the single-gyro terms: N = 0.70 deg/sqrt(h), B = 222.79 deg/h.
//! - For N identical gyros with a common correlation rho, the equal-weight average (which is
//!   then also the optimal weighting) has variance sigma^2 (1 + (N - 1) rho) / N per term, so a
//!   reduction ratio r of a deviation needs rho = (N r^2 - 1) / (N - 1):
//!   - ARW 0.70 -> 0.40: rho_arw = (4 (0.40/0.70)^2 - 1) / 3 = +0.1020;
//!   - bias instability 222.79 -> 71.11: rho_bi = (4 (71.11/222.79)^2 - 1) / 3 = -0.1975.
//!     The array's bias instability falls by 3.13x, more than sqrt(4) = 2, which independent
//!     errors cannot do; the paper's numbers need anti-correlated flicker drivers.
//! - The paper gives no rate random walk. The preset uses K = 200 deg/h/sqrt(h) with the same
//!   correlation as the ARW (the paper's eqs. (8)-(10) use one rho for both): at tau = 100 s,
//!   about the longest averaging time a 480 s record supports, it adds under 2% to the Allan
//!   variance, so it does not move the bias-instability floor.
//! - The paper's raw 1-sigma std (0.4784 deg/s) is not consistent with ARW 0.70 deg/sqrt(h) at
//!   150 Hz (white noise alone gives 0.143 deg/s before the 40 Hz filter). The preset follows the
//!   Allan terms, which is what the issue asks; `compare` reports the difference.
//!
//! ## `mpu6050`: one datasheet-like MPU-6050 gyro axis
//!
//! Noise density 0.005 deg/s/sqrt(Hz) (ARW 0.3 deg/sqrt(h)), 131 LSB/(deg/s), +-250 deg/s,
//! DLPF 42 Hz (DLPF_CFG = 3), 200 Hz, 600 s. The datasheet gives no bias instability or rate
//! random walk; the preset uses typical published MPU-6050 Allan figures (B = 20 deg/h,
//! K = 50 deg/h/sqrt(h)). Initial zero-rate offset tolerance +-20 deg/s and sensitivity
//! tolerance +-3% become a random turn-on bias of std 5 deg/s and scale-factor error of std
//! 1% (10,000 ppm).

use super::config::{NoiseSpec, ProfileSpec, SensorSpec, SimConfig};
use super::correlation::Correlation;
use crate::error::ConfigError;

/// Names of the built-in presets.
pub const PRESETS: &[&str] = &["paper", "mpu6050"];

/// The common correlation that reduces a deviation by `ratio` when `n` equally correlated,
/// identical gyros are averaged: rho = (n ratio^2 - 1) / (n - 1).
pub fn rho_for_reduction(ratio: f64, n: usize) -> f64 {
    (n as f64 * ratio * ratio - 1.0) / (n as f64 - 1.0)
}

/// The paper preset (see the module docs).
pub fn paper() -> SimConfig {
    let rho_arw = rho_for_reduction(0.40 / 0.70, 4);
    let rho_bi = rho_for_reduction(71.11 / 222.79, 4);
    SimConfig {
        rate_hz: Some(150.0),
        samples: Some(72_000),
        gyros: Some(4),
        seed: Some(1),
        noise: NoiseSpec {
            arw_deg_sqrt_h: Some(0.70),
            bias_instability_deg_h: Some(222.79),
            rrw_deg_h_sqrt_h: Some(200.0),
            ..Default::default()
        },
        sensor: SensorSpec {
            range_dps: Some(250.0),
            sensitivity_lsb_per_dps: Some(131.0),
            bandwidth_hz: Some(40.0),
            ..Default::default()
        },
        correlation: super::config::CorrelationSpec {
            arw: Some(Correlation::Uniform(rho_arw)),
            rrw: Some(Correlation::Uniform(rho_arw)),
            bias_instability: Some(Correlation::Uniform(rho_bi)),
        },
        profile: Some(ProfileSpec::Static { rate_dps: 0.0 }),
        ..Default::default()
    }
}

/// The MPU-6050 preset (see the module docs).
pub fn mpu6050() -> SimConfig {
    SimConfig {
        rate_hz: Some(200.0),
        duration_s: Some(600.0),
        gyros: Some(1),
        seed: Some(1),
        noise: NoiseSpec {
            arw_deg_sqrt_h: Some(0.3),
            bias_instability_deg_h: Some(20.0),
            rrw_deg_h_sqrt_h: Some(50.0),
            ..Default::default()
        },
        sensor: SensorSpec {
            turn_on_bias_std_dps: Some(5.0),
            scale_factor_std_ppm: Some(10_000.0),
            range_dps: Some(250.0),
            sensitivity_lsb_per_dps: Some(131.0),
            bandwidth_hz: Some(42.0),
            ..Default::default()
        },
        profile: Some(ProfileSpec::Static { rate_dps: 0.0 }),
        ..Default::default()
    }
}

/// `config` with its preset (if any) expanded: the preset's keys, overridden by the
/// config's own.
pub fn expanded(config: &SimConfig) -> Result<SimConfig, ConfigError> {
    match &config.preset {
        Some(name) => Ok(preset(name)?.merge(&SimConfig { preset: None, ..config.clone() })),
        None => Ok(config.clone()),
    }
}

/// A preset by name.
pub fn preset(name: &str) -> Result<SimConfig, ConfigError> {
    match name {
        "paper" => Ok(paper()),
        "mpu6050" => Ok(mpu6050()),
        _ => Err(ConfigError::invalid(
            "preset",
            format!("unknown preset `{name}`; expected one of: {}", PRESETS.join(", ")),
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rho_reproduces_the_ratio() {
        for (r, n) in [(0.4 / 0.7, 4usize), (71.11 / 222.79, 4), (0.5, 8)] {
            let rho = rho_for_reduction(r, n);
            let var_ratio = (1.0 + (n as f64 - 1.0) * rho) / n as f64;
            assert!((var_ratio.sqrt() - r).abs() < 1e-15);
        }
        assert!(preset("nope").unwrap_err().to_string().contains("paper, mpu6050"));
    }
}
