//! Kalibr's `imu.yaml` noise model (gyroscope and accelerometer), from fitted Allan terms.
//!
//! Kalibr (and VINS, OpenVINS, ORB-SLAM3 after it) models each sensor axis as white noise of
//! density sigma_n plus a bias driven by white noise of density sigma_b: for a gyro
//! rad/s/sqrt(Hz) and rad/s^2/sqrt(Hz), for an accelerometer m/s^2/sqrt(Hz) and
//! m/s^3/sqrt(Hz). On the Allan deviation these are the -1/2 line's value at tau = 1 s (the
//! angle or velocity random walk N) and the +1/2 line's at tau = 3 s (the rate or acceleration
//! random walk K): the IEEE 952 fit's N and K, in SI units. allan_variance_ros and imu_utils
//! read the same two lines off the curve.

use gyroarray::allan::NoiseFit;
use gyroarray::units::{AngleRandomWalk, RateRandomWalk};
use std::fmt::Write as _;

/// Kalibr's white noise density of a gyro fit, rad/s/sqrt(Hz).
pub fn kalibr_noise_density(f: &NoiseFit) -> f64 {
    AngleRandomWalk::from_deg_per_sqrt_s(f.arw.value).rad_per_s_per_sqrt_hz()
}

/// Kalibr's random walk of a gyro fit, rad/s^2/sqrt(Hz).
pub fn kalibr_random_walk(f: &NoiseFit) -> f64 {
    RateRandomWalk::from_deg_per_s_per_sqrt_s(f.rrw.value).rad_per_s2_per_sqrt_hz()
}

/// Kalibr's white noise density of an accelerometer fit (of m/s^2 samples), m/s^2/sqrt(Hz):
/// the velocity random walk, m/s/sqrt(s), is the same number.
pub fn kalibr_accel_noise_density(f: &NoiseFit) -> f64 {
    f.arw.value
}

/// Kalibr's random walk of an accelerometer fit (of m/s^2 samples), m/s^3/sqrt(Hz): the
/// acceleration random walk, m/s^2/sqrt(s).
pub fn kalibr_accel_random_walk(f: &NoiseFit) -> f64 {
    f.rrw.value
}

/// Kalibr's (noise density, random walk) of a fit of samples of quantity `q`: a gyro's in
/// rad/s/sqrt(Hz) and rad/s^2/sqrt(Hz), an accelerometer's in m/s^2/sqrt(Hz) and
/// m/s^3/sqrt(Hz).
pub fn kalibr_entries(q: crate::Quantity, f: &NoiseFit) -> (f64, f64) {
    match q {
        crate::Quantity::AngularRate => (kalibr_noise_density(f), kalibr_random_walk(f)),
        crate::Quantity::Acceleration => (kalibr_accel_noise_density(f), kalibr_accel_random_walk(f)),
    }
}

/// What goes into an `imu.yaml`: the fits of one IMU's gyro and accelerometer columns, by
/// name, its rate, and the ROS topic when the recording came from one.
#[derive(Debug, Clone, Copy)]
pub struct KalibrImu<'a> {
    /// What produced it (a header comment).
    pub made_by: &'a str,
    /// The sample rate, Hz.
    pub rate_hz: f64,
    /// The gyro columns' fits (of deg/s samples).
    pub gyros: &'a [(&'a str, &'a NoiseFit)],
    /// The accelerometer columns' fits (of m/s^2 samples).
    pub accelerometers: &'a [(&'a str, &'a NoiseFit)],
    /// The IMU's ROS topic, when known.
    pub topic: Option<&'a str>,
}

/// A Kalibr `imu.yaml` for one IMU: each noise density and random walk is the largest over
/// its columns (the usual conservative choice for one IMU: Kalibr takes one value for the
/// three axes), each column's listed in a comment, an upper bound marked. Without
/// accelerometer columns the file says that its accelerometer entries are missing.
pub fn kalibr_imu_yaml(imu: &KalibrImu<'_>) -> String {
    let parts = match (imu.gyros.is_empty(), imu.accelerometers.is_empty()) {
        (false, false) => "gyroscope and accelerometer",
        (false, true) => "gyroscope part",
        (true, false) => "accelerometer part",
        (true, true) => "no sensor",
    };
    let mut s = format!(
        "# Kalibr IMU noise model ({parts}), from `{}`.\n\
         # White noise densities and random walks: the largest over the columns below (fitted Allan\n\
         # terms: N read at tau = 1 s, K at tau = 3 s; an upper bound is marked). Gyroscope in\n\
         # rad/s/sqrt(Hz) and rad/s^2/sqrt(Hz), accelerometer in m/s^2/sqrt(Hz) and m/s^3/sqrt(Hz).\n\
         # Many users inflate these values (x2..x10) to cover unmodelled effects.\n",
        imu.made_by
    );
    let missing = |what: &str| format!("# No {what} columns were analysed: add the {what}_* entries before use.\n");
    if imu.accelerometers.is_empty() {
        s.push_str(&missing("accelerometer"));
    }
    if imu.gyros.is_empty() {
        s.push_str(&missing("gyroscope"));
    }
    use crate::Quantity::{Acceleration, AngularRate};
    let sensors = [(Acceleration, imu.accelerometers, "accelerometer"), (AngularRate, imu.gyros, "gyroscope")];
    for (q, fits, _) in sensors {
        for (name, f) in fits {
            let (density, walk) = kalibr_entries(q, f);
            let _ = writeln!(
                s,
                "#   {name}: noise density {density:.6e}{}, random walk {walk:.6e}{}",
                if f.arw.upper_bound_only { " (upper bound)" } else { "" },
                if f.rrw.upper_bound_only { " (upper bound)" } else { "" }
            );
        }
    }
    match imu.topic {
        Some(t) => {
            let _ = writeln!(s, "rostopic: {t}");
        }
        None => s.push_str("# rostopic: the IMU topic of the bag Kalibr calibrates from (this recording named none)\n"),
    }
    let _ = writeln!(s, "update_rate: {}", imu.rate_hz);
    for (q, fits, what) in sensors.into_iter().filter(|(_, fits, _)| !fits.is_empty()) {
        let entries = fits.iter().map(|(_, f)| kalibr_entries(q, f));
        let (density, walk) = entries.fold((0.0, 0.0), |(d, w), (a, b)| (f64::max(d, a), f64::max(w, b)));
        let _ = writeln!(s, "{what}_noise_density: {density}");
        let _ = writeln!(s, "{what}_random_walk: {walk}");
    }
    s
}
