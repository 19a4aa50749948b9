//! From a configuration to a checked simulation: the preset expanded, every value checked
//! (errors name the configuration key), correlations factored, the flicker bank built.

use super::flicker::build_bank;
use super::presets::expanded;
use super::{
    ArraySim, C_ARW, C_BI, C_RRW, Correlation, DEFAULT_DURATION_S, DEFAULT_RATE_HZ, DEFAULT_SEED, GyroModel, NoiseSpec,
    Profile, ProfileSpec, SensorSpec, SimConfig, psd_cholesky,
};
use crate::error::ConfigError;
use crate::noise::NoiseParams;
use crate::units::{Angle, AngleRandomWalk, AngularRate, RateRamp, RateRandomWalk};

fn check_nonneg(field: String, v: Option<f64>) -> Result<f64, ConfigError> {
    let v = v.unwrap_or(0.0);
    if !v.is_finite() || v < 0.0 {
        return Err(ConfigError::invalid(field, format!("must be a finite number >= 0, got {v}")));
    }
    Ok(v)
}

fn check_finite(field: String, v: Option<f64>) -> Result<f64, ConfigError> {
    let v = v.unwrap_or(0.0);
    if !v.is_finite() {
        return Err(ConfigError::invalid(field, format!("must be a finite number, got {v}")));
    }
    Ok(v)
}

fn resolve_gyro(
    noise: &NoiseSpec,
    sensor: &SensorSpec,
    key: &dyn Fn(&str) -> String,
) -> Result<GyroModel, ConfigError> {
    let q = check_nonneg(key("noise.quantization_deg"), noise.quantization_deg)?;
    let n = check_nonneg(key("noise.arw_deg_sqrt_h"), noise.arw_deg_sqrt_h)?;
    let b = check_nonneg(key("noise.bias_instability_deg_h"), noise.bias_instability_deg_h)?;
    let k = check_nonneg(key("noise.rrw_deg_h_sqrt_h"), noise.rrw_deg_h_sqrt_h)?;
    let r = check_nonneg(key("noise.rate_ramp_deg_h2"), noise.rate_ramp_deg_h2)?;
    let sf = check_finite(key("sensor.scale_factor_ppm"), sensor.scale_factor_ppm)?;
    if sf <= -1e6 {
        return Err(ConfigError::invalid(
            key("sensor.scale_factor_ppm"),
            format!("must be > -1e6 ppm (a gain above zero), got {sf}"),
        ));
    }
    let range = check_nonneg(key("sensor.range_dps"), sensor.range_dps)?;
    Ok(GyroModel {
        noise: NoiseParams {
            quantization: Angle::from_deg(q),
            arw: AngleRandomWalk::from_deg_per_sqrt_h(n),
            bias_instability: AngularRate::from_deg_per_h(b),
            rrw: RateRandomWalk::from_deg_per_h_per_sqrt_h(k),
            rate_ramp: RateRamp::from_deg_per_h2(r),
        },
        turn_on_bias_dps: check_finite(key("sensor.turn_on_bias_dps"), sensor.turn_on_bias_dps)?,
        turn_on_bias_std_dps: check_nonneg(key("sensor.turn_on_bias_std_dps"), sensor.turn_on_bias_std_dps)?,
        scale_factor: sf * 1e-6,
        scale_factor_std: check_nonneg(key("sensor.scale_factor_std_ppm"), sensor.scale_factor_std_ppm)? * 1e-6,
        range_dps: if range > 0.0 { range } else { f64::INFINITY },
        sensitivity_lsb_per_dps: check_nonneg(key("sensor.sensitivity_lsb_per_dps"), sensor.sensitivity_lsb_per_dps)?,
        bandwidth_hz: check_nonneg(key("sensor.bandwidth_hz"), sensor.bandwidth_hz)?,
    })
}

impl ArraySim {
    /// Resolves `config` (preset, defaults) and checks every value.
    pub fn new(config: &SimConfig) -> Result<Self, ConfigError> {
        let config = expanded(config)?;
        let rate_hz = config.rate_hz.unwrap_or(DEFAULT_RATE_HZ);
        if !rate_hz.is_finite() || rate_hz <= 0.0 {
            return Err(ConfigError::invalid("rate_hz", format!("must be a finite number > 0, got {rate_hz}")));
        }
        let samples = match (config.duration_s, config.samples) {
            (Some(_), Some(_)) => {
                return Err(ConfigError::invalid("duration_s", "give duration_s or samples, not both"));
            }
            (_, Some(s)) => s,
            (d, None) => {
                let d = d.unwrap_or(DEFAULT_DURATION_S);
                if !d.is_finite() || d <= 0.0 {
                    return Err(ConfigError::invalid("duration_s", format!("must be a finite number > 0, got {d}")));
                }
                let s = (d * rate_hz).round();
                if s > 1e13 {
                    return Err(ConfigError::invalid(
                        "duration_s",
                        format!("{d} s at {rate_hz} Hz is too many samples"),
                    ));
                }
                s as u64
            }
        };
        if samples == 0 {
            return Err(ConfigError::invalid("samples", "the run must hold at least one sample"));
        }
        let n = match config.gyros {
            Some(0) => return Err(ConfigError::invalid("gyros", "must be >= 1, got 0")),
            Some(g) if g > 4096 => return Err(ConfigError::invalid("gyros", format!("must be <= 4096, got {g}"))),
            Some(g) => g as usize,
            None if !config.per_gyro.is_empty() => config.per_gyro.len(),
            None => 1,
        };
        if !config.per_gyro.is_empty() && config.per_gyro.len() != n {
            return Err(ConfigError::invalid(
                "gyro",
                format!("{} [[gyro]] tables for {n} gyros; give none or one per gyro", config.per_gyro.len()),
            ));
        }
        let mut gyros = Vec::with_capacity(n);
        for i in 0..n {
            let (noise, sensor, prefix) = match config.per_gyro.get(i) {
                Some(g) => (config.noise.merge(&g.noise), config.sensor.merge(&g.sensor), format!("gyro[{}].", i + 1)),
                None => (config.noise, config.sensor, String::new()),
            };
            gyros.push(resolve_gyro(&noise, &sensor, &|k| format!("{prefix}{k}"))?);
        }
        let corr = |c: &Option<Correlation>, key: &str| -> Result<Vec<f64>, ConfigError> {
            c.clone()
                .unwrap_or_default()
                .matrix(n)
                .map_err(|why| ConfigError::invalid(format!("correlation.{key}"), why))
        };
        let rho = [
            corr(&config.correlation.arw, "arw")?,
            corr(&config.correlation.rrw, "rrw")?,
            corr(&config.correlation.bias_instability, "bias_instability")?,
        ];
        let chol = [C_ARW, C_RRW, C_BI].map(|c| {
            let identity = (0..n * n).all(|k| rho[c][k] == if k % (n + 1) == 0 { 1.0 } else { 0.0 });
            // The matrices were checked positive semi-definite above, so the factor exists.
            (!identity).then(|| psd_cholesky(&rho[c], n).unwrap_or_default())
        });
        let profile = match config.profile.clone().unwrap_or(ProfileSpec::Static { rate_dps: 0.0 }) {
            ProfileSpec::Static { rate_dps } => Profile::Static { rate_dps },
            ProfileSpec::Sine { amplitude_dps, frequency_hz, phase_deg, offset_dps } => {
                Profile::Sine { amplitude_dps, frequency_hz, phase_rad: phase_deg.to_radians(), offset_dps }
            }
            ProfileSpec::Steps { steps } => Profile::Steps {
                times: steps.iter().map(|p| p[0]).collect(),
                rates: steps.iter().map(|p| p[1]).collect(),
            },
            ProfileSpec::Table { points } => Profile::Table {
                times: points.iter().map(|p| p[0]).collect(),
                rates: points.iter().map(|p| p[1]).collect(),
            },
            ProfileSpec::Csv { path } => {
                return Err(ConfigError::invalid(
                    "profile.path",
                    format!("the CSV profile `{path}` must be loaded by the caller (gyroarray_io::load_sim_config)"),
                ));
            }
        };
        profile.check("profile")?;
        let dt = 1.0 / rate_hz;
        let duration = samples as f64 * dt;
        let bm = config.bias_instability_model;
        let tau_min = bm.tau_min_s.unwrap_or(10.0 * dt);
        let tau_max = bm.tau_max_s.unwrap_or(duration.max(100.0 * dt)).max(tau_min * 10.0);
        if !tau_min.is_finite() || tau_min <= 0.0 {
            return Err(ConfigError::invalid(
                "bias_instability_model.tau_min_s",
                format!("must be a finite number > 0, got {tau_min}"),
            ));
        }
        if !tau_max.is_finite() || bm.tau_max_s.is_some_and(|t| t <= tau_min) {
            return Err(ConfigError::invalid(
                "bias_instability_model.tau_max_s",
                format!("must be finite and > tau_min_s = {tau_min}, got {}", bm.tau_max_s.unwrap_or(f64::NAN)),
            ));
        }
        if tau_max / tau_min > 1e12 {
            return Err(ConfigError::invalid(
                "bias_instability_model.tau_max_s",
                "the band may span at most 12 decades",
            ));
        }
        let any_bi = gyros.iter().any(|g| g.noise.bias_instability.deg_per_s_value() > 0.0);
        let bank = if any_bi { build_bank(tau_min, tau_max, dt) } else { Vec::new() };
        Ok(Self {
            rate_hz,
            samples,
            seed: config.seed.unwrap_or(DEFAULT_SEED),
            gyros,
            profile,
            rho,
            chol,
            bank,
            band: (tau_min, tau_max),
        })
    }
}
