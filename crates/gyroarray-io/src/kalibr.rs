//! Kalibr's `imu.yaml` noise model, gyroscope part, from fitted Allan terms.

use gyroarray::allan::NoiseFit;
use gyroarray::units::{AngleRandomWalk, RateRandomWalk};
use std::fmt::Write as _;

/// Kalibr's white noise density of a fit, rad/s/sqrt(Hz).
pub fn kalibr_noise_density(f: &NoiseFit) -> f64 {
    AngleRandomWalk::from_deg_per_sqrt_s(f.arw.value).rad_per_s_per_sqrt_hz()
}

/// Kalibr's random walk of a fit, rad/s^2/sqrt(Hz).
pub fn kalibr_random_walk(f: &NoiseFit) -> f64 {
    RateRandomWalk::from_deg_per_s_per_sqrt_s(f.rrw.value).rad_per_s2_per_sqrt_hz()
}

/// The gyroscope part of a Kalibr `imu.yaml` for one IMU whose gyro columns were fitted as
/// `fits` (name, fit): the white noise density and random walk are the largest over the
/// columns (the usual conservative choice for one IMU), each column's listed in a comment, an
/// upper bound marked. `made_by` names what produced it (a header comment).
pub fn kalibr_imu_yaml(made_by: &str, rate_hz: f64, fits: &[(&str, &NoiseFit)]) -> String {
    let mut s = format!(
        "# Kalibr IMU noise model, gyroscope part, from `{made_by}`.\n\
         # White noise density in rad/s/sqrt(Hz) and random walk in rad/s^2/sqrt(Hz): the largest over\n\
         # the columns below (fitted Allan terms; an upper bound is marked). Kalibr also needs the\n\
         # accelerometer_* entries of the same IMU; add them before use. Many users inflate these\n\
         # values (x2..x10) to cover unmodelled effects.\n"
    );
    for (name, f) in fits {
        let _ = writeln!(
            s,
            "#   {name}: noise density {:.6e}{}, random walk {:.6e}{}",
            kalibr_noise_density(f),
            if f.arw.upper_bound_only { " (upper bound)" } else { "" },
            kalibr_random_walk(f),
            if f.rrw.upper_bound_only { " (upper bound)" } else { "" }
        );
    }
    let max = |g: &dyn Fn(&NoiseFit) -> f64| fits.iter().map(|(_, f)| g(f)).fold(0.0, f64::max);
    let _ = writeln!(s, "update_rate: {rate_hz}");
    let _ = writeln!(s, "gyroscope_noise_density: {}", max(&kalibr_noise_density));
    let _ = writeln!(s, "gyroscope_random_walk: {}", max(&kalibr_random_walk));
    s
}
