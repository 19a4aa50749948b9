//! Typed physical quantities for gyro work.
//!
//! Every quantity is stored in one canonical degree-based unit (the unit the product's data
//! is in: deg/s for rates) and converted on access. The constructors and accessors name
//! their unit, so a value cannot silently change meaning on its way through the code:
//!
//! ```
//! use gyroarray::units::{AngleRandomWalk, RateRandomWalk};
//! let arw = AngleRandomWalk::from_deg_per_sqrt_h(0.3);
//! assert!((arw.deg_per_s_per_sqrt_hz() - 0.005).abs() < 1e-15); // MPU-6050 noise density
//! let kalibr = arw.rad_per_s_per_sqrt_hz();                      // Kalibr's gyroscope_noise_density
//! assert!((kalibr - 8.726646259971648e-5).abs() < 1e-18);
//! let rrw = RateRandomWalk::from_deg_per_h_per_sqrt_h(200.0);
//! let _kalibr_walk = rrw.rad_per_s2_per_sqrt_hz();                // Kalibr's gyroscope_random_walk
//! ```
//!
//! Identities used (IEEE Std 952-1997 conventions):
//! - 1 deg/sqrt(h) = 1/60 deg/sqrt(s); deg/sqrt(s) = deg/s/sqrt(Hz) (a one-sided noise density).
//! - 1 deg/h/sqrt(h) = 1/(3600 * 60) deg/s/sqrt(s); deg/s/sqrt(s) = deg/s^2/sqrt(Hz).
//! - 1 deg/h^2 = 1/3600^2 deg/s^2.

/// Degrees per radian.
pub const DEG_PER_RAD: f64 = 180.0 / core::f64::consts::PI;
/// Radians per degree.
pub const RAD_PER_DEG: f64 = core::f64::consts::PI / 180.0;
/// Seconds per hour.
pub const S_PER_H: f64 = 3600.0;
/// sqrt(seconds per hour).
pub const SQRT_S_PER_H: f64 = 60.0;
/// Arc-seconds per degree.
pub const ARCSEC_PER_DEG: f64 = 3600.0;

macro_rules! quantity {
    (
        $(#[$meta:meta])*
        $name:ident, canonical = $canon:ident,
        $( $from:ident / $to:ident : $doc:literal = $factor:expr ),* $(,)?
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, PartialEq, PartialOrd, Default)]
        pub struct $name(f64);

        impl $name {
            /// Zero.
            pub const ZERO: Self = Self(0.0);

            $(
                #[doc = concat!("From a value in ", $doc, ".")]
                #[inline]
                pub fn $from(v: f64) -> Self {
                    Self(v * ($factor))
                }
                #[doc = concat!("The value in ", $doc, ".")]
                #[inline]
                pub fn $to(self) -> f64 {
                    self.0 / ($factor)
                }
            )*

            /// The value in the canonical unit (see the field list of the type).
            #[inline]
            pub fn $canon(self) -> f64 {
                self.0
            }
        }
    };
}

quantity!(
    /// An angular rate. Canonical unit: deg/s. Bias instability is an angular rate too.
    AngularRate, canonical = deg_per_s_value,
    from_deg_per_s / deg_per_s: "deg/s" = 1.0,
    from_rad_per_s / rad_per_s: "rad/s" = DEG_PER_RAD,
    from_deg_per_h / deg_per_h: "deg/h" = 1.0 / S_PER_H,
    from_rad_per_h / rad_per_h: "rad/h" = DEG_PER_RAD / S_PER_H,
);

quantity!(
    /// Angle random walk (white rate noise): N of IEEE 952. Canonical unit: deg/sqrt(s),
    /// which equals the one-sided noise density in deg/s/sqrt(Hz).
    AngleRandomWalk, canonical = deg_per_sqrt_s_value,
    from_deg_per_sqrt_s / deg_per_sqrt_s: "deg/sqrt(s)" = 1.0,
    from_deg_per_s_per_sqrt_hz / deg_per_s_per_sqrt_hz: "deg/s/sqrt(Hz) (noise density)" = 1.0,
    from_deg_per_sqrt_h / deg_per_sqrt_h: "deg/sqrt(h)" = 1.0 / SQRT_S_PER_H,
    from_rad_per_s_per_sqrt_hz / rad_per_s_per_sqrt_hz: "rad/s/sqrt(Hz) (Kalibr's gyroscope_noise_density)" = DEG_PER_RAD,
    from_rad_per_sqrt_s / rad_per_sqrt_s: "rad/sqrt(s)" = DEG_PER_RAD,
);

quantity!(
    /// Rate random walk: K of IEEE 952. Canonical unit: deg/s/sqrt(s) = deg/s^2/sqrt(Hz).
    RateRandomWalk, canonical = deg_per_s_per_sqrt_s_value,
    from_deg_per_s_per_sqrt_s / deg_per_s_per_sqrt_s: "deg/s/sqrt(s)" = 1.0,
    from_deg_per_s2_per_sqrt_hz / deg_per_s2_per_sqrt_hz: "deg/s^2/sqrt(Hz)" = 1.0,
    from_deg_per_h_per_sqrt_h / deg_per_h_per_sqrt_h: "deg/h/sqrt(h)" = 1.0 / (S_PER_H * SQRT_S_PER_H),
    from_rad_per_s2_per_sqrt_hz / rad_per_s2_per_sqrt_hz: "rad/s^2/sqrt(Hz) (Kalibr's gyroscope_random_walk)" = DEG_PER_RAD,
);

quantity!(
    /// Rate ramp: R of IEEE 952. Canonical unit: deg/s^2.
    RateRamp, canonical = deg_per_s2_value,
    from_deg_per_s2 / deg_per_s2: "deg/s^2" = 1.0,
    from_deg_per_h2 / deg_per_h2: "deg/h^2" = 1.0 / (S_PER_H * S_PER_H),
    from_rad_per_s2 / rad_per_s2: "rad/s^2" = DEG_PER_RAD,
);

quantity!(
    /// An angle; the quantization noise coefficient Q of IEEE 952 is one. Canonical unit: deg.
    Angle, canonical = deg_value,
    from_deg / deg: "deg" = 1.0,
    from_rad / rad: "rad" = DEG_PER_RAD,
    from_arcsec / arcsec: "arcsec" = 1.0 / ARCSEC_PER_DEG,
);

/// Converts a rate sample from rad/s to deg/s.
#[inline]
pub fn rad_to_deg(v: f64) -> f64 {
    v * DEG_PER_RAD
}

/// Converts a rate sample from deg/s to rad/s.
#[inline]
pub fn deg_to_rad(v: f64) -> f64 {
    v * RAD_PER_DEG
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-14 * a.abs().max(b.abs())
    }

    #[test]
    fn rate_conversions() {
        let r = AngularRate::from_deg_per_s(1.0);
        assert!(close(r.rad_per_s(), core::f64::consts::PI / 180.0));
        assert!(close(r.deg_per_h(), 3600.0));
        assert!(close(AngularRate::from_deg_per_h(36.0).deg_per_s(), 0.01));
        assert!(close(AngularRate::from_rad_per_s(1.0).deg_per_s(), 57.29577951308232));
    }

    #[test]
    fn arw_conversions() {
        // MPU-6050 datasheet: 0.005 deg/s/sqrt(Hz) is 0.3 deg/sqrt(h).
        let a = AngleRandomWalk::from_deg_per_s_per_sqrt_hz(0.005);
        assert!(close(a.deg_per_sqrt_h(), 0.3));
        assert!(close(a.deg_per_sqrt_s(), 0.005));
        assert!(close(a.rad_per_s_per_sqrt_hz(), 0.005 * core::f64::consts::PI / 180.0));
        let back = AngleRandomWalk::from_rad_per_s_per_sqrt_hz(a.rad_per_s_per_sqrt_hz());
        assert!(close(back.deg_per_sqrt_h(), 0.3));
    }

    #[test]
    fn rrw_conversions() {
        let k = RateRandomWalk::from_deg_per_h_per_sqrt_h(216000.0);
        assert!(close(k.deg_per_s_per_sqrt_s(), 1.0));
        assert!(close(k.rad_per_s2_per_sqrt_hz(), core::f64::consts::PI / 180.0));
        let k2 = RateRandomWalk::from_rad_per_s2_per_sqrt_hz(1e-4);
        assert!(close(k2.deg_per_h_per_sqrt_h(), 1e-4 * DEG_PER_RAD * 216000.0));
    }

    #[test]
    fn ramp_and_angle() {
        assert!(close(RateRamp::from_deg_per_h2(3600.0 * 3600.0).deg_per_s2(), 1.0));
        assert!(close(Angle::from_arcsec(3600.0).deg(), 1.0));
        assert!(close(Angle::from_rad(core::f64::consts::PI).deg(), 180.0));
        assert!(close(rad_to_deg(deg_to_rad(12.5)), 12.5));
    }
}
