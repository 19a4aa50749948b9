//! Motion profiles: the true angular rate w(t) the array measures, in deg/s.

use crate::error::ConfigError;

/// A true-rate profile.
#[derive(Debug, Clone, PartialEq)]
pub enum Profile {
    /// A constant rate (0 for a static test).
    Static {
        /// deg/s
        rate_dps: f64,
    },
    /// offset + amplitude * sin(2 pi f t + phase).
    Sine {
        /// deg/s
        amplitude_dps: f64,
        /// Hz
        frequency_hz: f64,
        /// rad
        phase_rad: f64,
        /// deg/s
        offset_dps: f64,
    },
    /// Piecewise constant: `rates[j]` from `times[j]` until `times[j + 1]`; 0 before `times[0]`.
    Steps {
        /// s, strictly increasing
        times: Vec<f64>,
        /// deg/s
        rates: Vec<f64>,
    },
    /// Linear interpolation between points, held constant outside them (a recorded profile).
    Table {
        /// s, strictly increasing
        times: Vec<f64>,
        /// deg/s
        rates: Vec<f64>,
    },
}

impl Default for Profile {
    fn default() -> Self {
        Self::Static { rate_dps: 0.0 }
    }
}

impl Profile {
    /// The paper's dynamic test: 20 sin(0.628 t) deg/s.
    pub fn paper_sine() -> Self {
        Self::Sine {
            amplitude_dps: 20.0,
            frequency_hz: 0.628 / (2.0 * core::f64::consts::PI),
            phase_rad: 0.0,
            offset_dps: 0.0,
        }
    }

    /// Checks the parameters; `field` is the configuration key used in messages.
    pub fn check(&self, field: &str) -> Result<(), ConfigError> {
        let finite = |name: &str, v: f64| {
            if v.is_finite() {
                Ok(())
            } else {
                Err(ConfigError::invalid(format!("{field}.{name}"), format!("must be a finite number, got {v}")))
            }
        };
        match self {
            Self::Static { rate_dps } => finite("rate_dps", *rate_dps),
            Self::Sine { amplitude_dps, frequency_hz, phase_rad, offset_dps } => {
                finite("amplitude_dps", *amplitude_dps)?;
                finite("frequency_hz", *frequency_hz)?;
                finite("phase_deg", *phase_rad)?;
                finite("offset_dps", *offset_dps)?;
                if *frequency_hz < 0.0 {
                    return Err(ConfigError::invalid(
                        format!("{field}.frequency_hz"),
                        format!("must be >= 0, got {frequency_hz}"),
                    ));
                }
                Ok(())
            }
            Self::Steps { times, rates } | Self::Table { times, rates } => {
                let key = if matches!(self, Self::Steps { .. }) { "steps" } else { "points" };
                if times.is_empty() || times.len() != rates.len() {
                    return Err(ConfigError::invalid(
                        format!("{field}.{key}"),
                        "expected at least one [time_s, rate_dps] pair",
                    ));
                }
                for (j, (t, r)) in times.iter().zip(rates).enumerate() {
                    if !t.is_finite() || !r.is_finite() {
                        return Err(ConfigError::invalid(
                            format!("{field}.{key}[{j}]"),
                            format!("expected finite numbers, got [{t}, {r}]"),
                        ));
                    }
                    if j > 0 && *t <= times[j - 1] {
                        return Err(ConfigError::invalid(
                            format!("{field}.{key}[{j}]"),
                            format!("times must increase strictly: {t} s follows {} s", times[j - 1]),
                        ));
                    }
                }
                Ok(())
            }
        }
    }

    /// The true rate at time `t` seconds, deg/s.
    #[inline]
    pub fn rate(&self, t: f64) -> f64 {
        match self {
            Self::Static { rate_dps } => *rate_dps,
            Self::Sine { amplitude_dps, frequency_hz, phase_rad, offset_dps } => {
                offset_dps + amplitude_dps * libm::sin(2.0 * core::f64::consts::PI * frequency_hz * t + phase_rad)
            }
            Self::Steps { times, rates } => {
                let j = times.partition_point(|&x| x <= t);
                if j == 0 { 0.0 } else { rates[j - 1] }
            }
            Self::Table { times, rates } => {
                let j = times.partition_point(|&x| x <= t);
                if j == 0 {
                    rates[0]
                } else if j == times.len() {
                    rates[j - 1]
                } else {
                    let (t0, t1) = (times[j - 1], times[j]);
                    let (r0, r1) = (rates[j - 1], rates[j]);
                    r0 + (r1 - r0) * ((t - t0) / (t1 - t0))
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn evaluates() {
        let s = Profile::Steps { times: vec![1.0, 2.0], rates: vec![10.0, -5.0] };
        assert_eq!(s.rate(0.5), 0.0);
        assert_eq!(s.rate(1.0), 10.0);
        assert_eq!(s.rate(1.99), 10.0);
        assert_eq!(s.rate(7.0), -5.0);
        let t = Profile::Table { times: vec![0.0, 2.0], rates: vec![0.0, 10.0] };
        assert_eq!(t.rate(-1.0), 0.0);
        assert_eq!(t.rate(0.5), 2.5);
        assert_eq!(t.rate(3.0), 10.0);
        let p = Profile::paper_sine();
        let period = 2.0 * core::f64::consts::PI / 0.628;
        assert!((p.rate(period / 4.0) - 20.0).abs() < 1e-12);
        assert!(p.rate(0.0).abs() < 1e-15);
    }

    #[test]
    fn checks() {
        let bad = Profile::Table { times: vec![0.0, 0.0], rates: vec![1.0, 2.0] };
        let e = bad.check("profile").unwrap_err();
        assert_eq!(e.field(), "profile.points[1]");
        assert!(Profile::Static { rate_dps: f64::NAN }.check("profile").is_err());
    }
}
