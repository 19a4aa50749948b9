//! Averaging-time grids.

use super::Deviation;
use crate::error::ConfigError;

/// Which averaging times to evaluate.
#[derive(Debug, Clone, PartialEq)]
pub enum Taus {
    /// m = 1, 2, 4, 8, ...
    Octave,
    /// m = 1, 2, 4, 10, 20, 40, 100, ... (Stable32's spacing).
    Decade,
    /// `n` log-spaced averaging factors per decade, m = round(10^(k/n)), duplicates removed.
    PerDecade(u32),
    /// Every m = 1, 2, 3, ...
    All,
    /// Explicit averaging times in seconds, each rounded to the nearest whole number of samples.
    Seconds(Vec<f64>),
    /// Explicit averaging factors m.
    Factors(Vec<usize>),
}

/// How far the grid reaches.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TauMax {
    /// Stable32's stop ratios (Riley, "Handbook of Frequency Stability Analysis", NIST SP 1065
    /// and the Stable32 manual): m <= (N + 1) / r with r = 5 for ADEV, 4 for OADEV, MDEV and
    /// OHDEV, N the number of rate samples. Beyond that a point rests on a handful of
    /// differences and its error bar is wider than the curve's features; this is why the tail
    /// of an allantools plot looks noisy.
    Usable,
    /// Every m the estimator is defined for with at least two terms (allantools' limit).
    Full,
    /// Up to this averaging time, s (and never past [`TauMax::Full`]).
    Seconds(f64),
}

impl std::str::FromStr for Taus {
    type Err = ConfigError;

    /// `octave`, `decade`, `all`, `per-decade:N` or seconds `T1,T2,...` (the CLI's `--taus`).
    fn from_str(s: &str) -> Result<Self, ConfigError> {
        let bad = || {
            ConfigError::invalid(
                "taus",
                format!("expected octave, decade, all, per-decade:N or T1,T2,... in seconds, got `{s}`"),
            )
        };
        Ok(match s {
            "octave" => Taus::Octave,
            "decade" => Taus::Decade,
            "all" => Taus::All,
            _ => match s.strip_prefix("per-decade:") {
                Some(n) => Taus::PerDecade(n.parse().map_err(|_| bad())?),
                None => {
                    let v: Result<Vec<f64>, _> = s.split(',').map(|t| t.trim().parse::<f64>()).collect();
                    Taus::Seconds(v.map_err(|_| bad())?)
                }
            },
        })
    }
}

impl std::str::FromStr for TauMax {
    type Err = ConfigError;

    /// `usable`, `full` or seconds (the CLI's `--tau-max`).
    fn from_str(s: &str) -> Result<Self, ConfigError> {
        match s {
            "usable" => Ok(TauMax::Usable),
            "full" => Ok(TauMax::Full),
            t => t.parse::<f64>().map(TauMax::Seconds).map_err(|_| {
                ConfigError::invalid("tau_max", format!("expected usable, full or a time in seconds, got `{t}`"))
            }),
        }
    }
}

impl Deviation {
    /// Largest m with at least two terms in the sum, for `len` rate samples (len + 1 phase
    /// points), or 0 when there is none.
    pub fn max_m(self, len: usize) -> usize {
        let np = len + 1;
        let ok = |m: usize| self.terms(len, m) >= 2;
        // terms() is non-increasing in m: binary search the last m that works.
        let (mut lo, mut hi) = (0usize, np);
        while lo < hi {
            let mid = lo + (hi - lo).div_ceil(2);
            if mid > 0 && ok(mid) { lo = mid } else { hi = mid - 1 }
        }
        lo
    }

    /// The record length whose estimator has `n` terms at factor `m` (the inverse of
    /// [`Deviation::terms`]), for the degrees of freedom of pooled pieces.
    pub fn equivalent_len(self, n: usize, m: usize) -> usize {
        match self {
            Self::Oadev => n + 2 * m - 1,
            Self::Adev => n * m + 2 * m - 1,
            Self::Mdev => n + 3 * m - 2,
            Self::Ohdev => n + 3 * m - 1,
        }
    }

    /// Number of terms of the estimator at averaging factor m (0 when undefined).
    pub fn terms(self, len: usize, m: usize) -> usize {
        let np = len + 1;
        if m == 0 {
            return 0;
        }
        match self {
            Self::Oadev => np.saturating_sub(2 * m),
            Self::Adev => {
                let avail = np.saturating_sub(2 * m);
                avail.div_ceil(m)
            }
            Self::Mdev => (np + 1).saturating_sub(3 * m),
            Self::Ohdev => np.saturating_sub(3 * m),
        }
    }

    /// Stable32's stop ratio for this deviation.
    fn stop_ratio(self) -> usize {
        match self {
            Self::Adev => 5,
            Self::Oadev | Self::Mdev | Self::Ohdev => 4,
        }
    }
}

impl Taus {
    /// The averaging factors for `len` rate samples at `rate_hz`, sorted and distinct, limited
    /// by `tau_max`. Explicit times or factors outside the estimator's range are an error.
    pub fn factors(
        &self,
        len: usize,
        rate_hz: f64,
        deviation: Deviation,
        tau_max: TauMax,
    ) -> Result<Vec<usize>, ConfigError> {
        let full = deviation.max_m(len);
        let limit = match tau_max {
            TauMax::Full => full,
            TauMax::Usable => ((len + 1) / deviation.stop_ratio()).min(full),
            TauMax::Seconds(t) => {
                if !(t.is_finite() && t > 0.0) {
                    return Err(ConfigError::invalid("tau_max", format!("must be a finite time > 0 s, got {t}")));
                }
                ((t * rate_hz + 1e-9).floor() as usize).min(full)
            }
        };
        let grid = |next: &mut dyn FnMut(usize) -> Option<usize>| -> Vec<usize> {
            let mut v = Vec::new();
            for k in 0.. {
                match next(k) {
                    Some(m) if m <= limit => v.push(m),
                    _ => break,
                }
            }
            v
        };
        let mut ms = match self {
            Self::Octave => grid(&mut |k| (k < 63).then(|| 1usize << k)),
            Self::Decade => grid(&mut |k| {
                let p = 10usize.checked_pow((k / 3) as u32)?;
                p.checked_mul([1, 2, 4][k % 3])
            }),
            Self::PerDecade(n) => {
                if *n == 0 {
                    return Err(ConfigError::invalid("taus", "per-decade:N needs N >= 1"));
                }
                grid(&mut |k| {
                    let v = libm::pow(10.0, k as f64 / *n as f64).round();
                    (v < 1e18).then_some(v as usize)
                })
            }
            Self::All => (1..=limit).collect(),
            Self::Seconds(ts) => {
                let mut v = Vec::with_capacity(ts.len());
                for &t in ts {
                    let m = (t * rate_hz).round();
                    if !(t.is_finite() && m >= 1.0) {
                        return Err(ConfigError::invalid(
                            "taus",
                            format!(
                                "tau {t} s is below one sample at {rate_hz} Hz (the shortest is {} s)",
                                1.0 / rate_hz
                            ),
                        ));
                    }
                    if m as usize > full {
                        return Err(ConfigError::invalid(
                            "taus",
                            format!(
                                "tau {t} s needs more data: {} rate samples allow {} up to {} s",
                                len,
                                deviation.name(),
                                full as f64 / rate_hz
                            ),
                        ));
                    }
                    v.push(m as usize);
                }
                v
            }
            Self::Factors(f) => {
                for &m in f {
                    if m == 0 || m > full {
                        return Err(ConfigError::invalid(
                            "taus",
                            format!("averaging factor {m} is outside 1..={full} for {} rate samples", len),
                        ));
                    }
                }
                f.clone()
            }
        };
        ms.sort_unstable();
        ms.dedup();
        Ok(ms)
    }
}
