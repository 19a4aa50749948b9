//! Motion models for the true rate, on one fused channel: the paper's random walk, constant
//! angular acceleration and constant jerk (kinematic models: white noise drives the highest
//! derivative; Kalata 1984), and the sensor's own first-order low-pass as a state, so that a
//! filter undoes the sensor's lag instead of adding its own.
//!
//! The channel's state is always `[w, a, j, s]` (rate, its first and second derivatives, the
//! sensor's low-passed rate; deg/s and its derivatives): a model of lower order holds the
//! derivatives it lacks at zero, a model without the sensor measures `w` instead of `s`. The
//! discrete forms are exact for the continuous white-noise models (Van Loan, in closed form).
//!
//! From a model and the measurement noise come the steady-state Kalman gain (the discrete
//! algebraic Riccati equation, solved by the structured doubling algorithm), the filter's
//! frequency response from the true rate to its estimate (sensor included), its -3 dB
//! bandwidth, and the inverse: the process noise that gives a bandwidth
//! ([`Channel::for_bandwidth`]), which is how every filter here is tuned to a bandwidth.

use crate::ConfigError;
use nalgebra::{Complex, SMatrix, SVector};

/// A 4 x 4 matrix of the channel state.
pub(crate) type M4 = SMatrix<f64, 4, 4>;
/// A channel state vector.
pub(crate) type V4 = SVector<f64, 4>;

/// The true rate's motion model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Motion {
    /// The rate as a random walk (white angular acceleration): the paper's model (its A = I).
    Rw,
    /// Constant angular acceleration: white jerk drives it.
    Ca,
    /// Constant jerk: white snap drives it.
    Cj,
    /// The adaptive bank of the default filters: a random walk at rest, constant-jerk models
    /// of growing bandwidth in motion, the sensor's inverse at the top (see
    /// [`super::AdaptiveKalman`]).
    #[default]
    Adaptive,
}

crate::named::named_enum!(Motion, "motion", "motion model", {
    Rw => "rw", Ca => "ca", Cj => "cj", Adaptive => "adaptive",
});

impl Motion {
    /// Derivatives in the state (1 for the random walk, 2 for CA, 3 for CJ); None for the
    /// adaptive bank.
    pub fn order(self) -> Option<usize> {
        match self {
            Motion::Rw => Some(1),
            Motion::Ca => Some(2),
            Motion::Cj => Some(3),
            Motion::Adaptive => None,
        }
    }
}

/// The derivatives of a kinematic motion model; the adaptive bank is none.
pub(crate) fn kinematic_order(motion: Motion) -> Result<usize, ConfigError> {
    motion.order().ok_or_else(|| ConfigError::invalid("motion", "the kinematic filter takes rw, ca or cj"))
}

/// Index of the sensor state in the channel state.
pub(crate) const S: usize = 3;

/// The first-order sensor low-pass's coefficient at `dt` for a -3 dB bandwidth `fc`, as the
/// simulator applies it: s_k = s_(k-1) + alpha (w_k - s_(k-1)), alpha = 1 - e^(-2 pi fc dt).
pub fn sensor_alpha(fc_hz: f64, dt: f64) -> f64 {
    1.0 - (-2.0 * std::f64::consts::PI * fc_hz * dt).exp()
}

/// A fused channel's model: `x_k = F x_(k-1) + w`, `z_k = h' x_k + v`, cov(w) = Q, var(v) = r.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Channel {
    pub(crate) f: M4,
    pub(crate) q: M4,
    pub(crate) h: V4,
    /// The sensor's alpha (None: the rate is measured directly).
    pub(crate) alpha: Option<f64>,
    pub(crate) dt: f64,
}

impl Channel {
    /// The kinematic model of `order` derivatives ([`Motion::order`]: 1 the random walk, 2
    /// CA, 3 CJ) with white-noise PSD `q` on its highest derivative ((deg/s)^2/s for the
    /// random walk, (deg/s^2)^2/s for CA, (deg/s^3)^2/s for CJ), sampled at `dt`, seen through
    /// a sensor of coefficient `alpha` (None: no sensor state).
    pub(crate) fn new(order: usize, q: f64, dt: f64, alpha: Option<f64>) -> Self {
        debug_assert!((1..=3).contains(&order), "a kinematic model of order {order}");
        let (mut f, mut qm) = (M4::zeros(), M4::zeros());
        let (d2, d3, d4, d5) = (dt * dt, dt * dt * dt, dt.powi(4), dt.powi(5));
        match order {
            1 => {
                f[(0, 0)] = 1.0;
                qm[(0, 0)] = q * dt;
            }
            2 => {
                f.fixed_view_mut::<2, 2>(0, 0).copy_from(&SMatrix::<f64, 2, 2>::new(1.0, dt, 0.0, 1.0));
                qm.fixed_view_mut::<2, 2>(0, 0)
                    .copy_from(&(SMatrix::<f64, 2, 2>::new(d3 / 3.0, d2 / 2.0, d2 / 2.0, dt) * q));
            }
            _ => {
                f.fixed_view_mut::<3, 3>(0, 0).copy_from(&SMatrix::<f64, 3, 3>::new(
                    1.0,
                    dt,
                    d2 / 2.0,
                    0.0,
                    1.0,
                    dt,
                    0.0,
                    0.0,
                    1.0,
                ));
                qm.fixed_view_mut::<3, 3>(0, 0).copy_from(
                    &(SMatrix::<f64, 3, 3>::new(
                        d5 / 20.0,
                        d4 / 8.0,
                        d3 / 6.0,
                        d4 / 8.0,
                        d3 / 3.0,
                        d2 / 2.0,
                        d3 / 6.0,
                        d2 / 2.0,
                        dt,
                    ) * q),
                );
            }
        }
        let mut h = V4::zeros();
        if let Some(a) = alpha {
            // s_k = (1 - a) s_(k-1) + a w_k, w_k = (row 0 of F) x_(k-1) + its noise.
            for c in 0..3 {
                f[(S, c)] = a * f[(0, c)];
            }
            f[(S, S)] = 1.0 - a;
            for c in 0..3 {
                qm[(S, c)] = a * qm[(0, c)];
                qm[(c, S)] = a * qm[(0, c)];
            }
            qm[(S, S)] = a * a * qm[(0, 0)];
            h[S] = 1.0;
        } else {
            h[0] = 1.0;
        }
        Self { f, q: qm, h, alpha, dt }
    }

    /// The model of `motion` whose filter (measurement noise `r`) has the -3 dB bandwidth
    /// `bandwidth_hz`, from the true rate to the estimate (the sensor included): its process
    /// noise found by bisection on its logarithm. Errors when no process noise reaches it
    /// (above what the sampling allows).
    pub(crate) fn for_bandwidth(
        motion: Motion,
        bandwidth_hz: f64,
        r: f64,
        dt: f64,
        alpha: Option<f64>,
    ) -> Result<Self, ConfigError> {
        check_bandwidth(bandwidth_hz, dt)?;
        let order = kinematic_order(motion)?;
        let bw = |lq: f64| Self::new(order, 10f64.powf(lq), dt, alpha).bandwidth(r);
        let (mut lo, mut hi) = (-14.0, 16.0);
        if bw(hi).is_some_and(|b| b < bandwidth_hz) || bw(lo).is_none_or(|b| b > bandwidth_hz) {
            return Err(ConfigError::invalid("bandwidth", format!("{bandwidth_hz} Hz is out of this model's reach")));
        }
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            // Once the midpoint is an end the interval cannot shrink: the steps left would
            // change nothing.
            if mid <= lo || mid >= hi {
                break;
            }
            match bw(mid) {
                Some(b) if b < bandwidth_hz => lo = mid,
                _ => hi = mid,
            }
        }
        Ok(Self::new(order, 10f64.powf(0.5 * (lo + hi)), dt, alpha))
    }

    /// The steady-state prior covariance P- of the filter (the DARE's solution), by the
    /// structured doubling algorithm (quadratic convergence).
    pub(crate) fn steady_prior(&self, r: f64) -> M4 {
        // Filtering DARE  P = F P F' - F P h (h' P h + r)^-1 h' P F' + Q, as the control
        // DARE of (A, B) = (F', h) with G = h h' / r.
        let mut a = self.f.transpose();
        let mut g = self.h * self.h.transpose() / r;
        let mut hq = self.q;
        let id = M4::identity();
        for _ in 0..200 {
            let w = id + g * hq;
            let Some(wi) = w.try_inverse() else { break };
            let a1 = a * wi * a;
            let g1 = g + a * wi * g * a.transpose();
            let h1 = hq + a.transpose() * hq * wi * a;
            let done = (h1 - hq).abs().max() <= 1e-14 * h1.abs().max();
            (a, g, hq) = (a1, (g1 + g1.transpose()) * 0.5, (h1 + h1.transpose()) * 0.5);
            if done {
                break;
            }
        }
        hq
    }

    /// The steady-state Kalman gain for measurement noise `r`.
    pub(crate) fn steady_gain(&self, r: f64) -> V4 {
        let p = self.steady_prior(r);
        let ph = p * self.h;
        ph / (self.h.dot(&ph) + r)
    }

    /// The steady-state filter of gain `k` at any frequency: A = (I - k h') F, formed once for
    /// all the frequencies asked (a plan's tables ask 1201 for each gain).
    pub(crate) fn transfer(&self, k: &V4) -> Transfer {
        let c = |v: f64| Complex::new(v, 0.0);
        Transfer {
            a: ((M4::identity() - k * self.h.transpose()) * self.f).map(c),
            k: k.map(c),
            hf: (self.f.transpose() * self.h).map(c),
            dt: self.dt,
        }
    }

    /// The sensor's own low-pass at `f_hz` (1 without one).
    fn sensor(&self, f_hz: f64) -> Complex<f64> {
        let zinv = Complex::from_polar(1.0, -2.0 * std::f64::consts::PI * f_hz * self.dt);
        match self.alpha {
            Some(al) => Complex::new(al, 0.0) / (Complex::new(1.0, 0.0) - zinv * (1.0 - al)),
            None => Complex::new(1.0, 0.0),
        }
    }

    /// The -3 dB bandwidth of the steady-state filter for measurement noise `r`, Hz (the first
    /// frequency where the gain falls below 1/sqrt(2)); None when it never does below 0.49 fs.
    pub(crate) fn bandwidth(&self, r: f64) -> Option<f64> {
        let k = self.steady_gain(r);
        if !k.iter().all(|v| v.is_finite()) {
            return None;
        }
        let cut = std::f64::consts::FRAC_1_SQRT_2;
        let top = 0.49 / self.dt;
        let n = 400;
        let f = |i: usize| 1e-3 * (top / 1e-3f64).powf(i as f64 / n as f64);
        let t = self.transfer(&k);
        let gain = |fr: f64| (t.noise(fr) * self.sensor(fr)).norm();
        let i = (0..=n).find(|&i| gain(f(i)) < cut)?;
        if i == 0 {
            return Some(f(0));
        }
        let (mut lo, mut hi) = (f(i - 1), f(i));
        for _ in 0..50 {
            let mid = (lo * hi).sqrt();
            if mid <= lo || mid >= hi {
                break;
            }
            if gain(mid) < cut { hi = mid } else { lo = mid }
        }
        Some((lo * hi).sqrt())
    }
}

/// A steady-state filter of one gain ([`Channel::transfer`]): x_k = A x_(k-1) + k z_k, so
/// X(z) = (I - A z^-1)^-1 k Z(z).
pub(crate) struct Transfer {
    a: SMatrix<Complex<f64>, 4, 4>,
    k: SVector<Complex<f64>, 4>,
    /// F' h: the predicted measurement's row.
    hf: SVector<Complex<f64>, 4>,
    dt: f64,
}

impl Transfer {
    /// z^-1 at `f_hz`, and (I - A z^-1)^-1 k there (None where I - A z^-1 is singular).
    fn solve(&self, f_hz: f64) -> (Complex<f64>, Option<SVector<Complex<f64>, 4>>) {
        let zinv = Complex::from_polar(1.0, -2.0 * std::f64::consts::PI * f_hz * self.dt);
        let m: SMatrix<Complex<f64>, 4, 4> = SMatrix::identity() - self.a * zinv;
        (zinv, m.lu().solve(&self.k))
    }

    /// From the measurement to the rate estimate at `f_hz`.
    pub(crate) fn noise(&self, f_hz: f64) -> Complex<f64> {
        self.solve(f_hz).1.map_or(Complex::new(0.0, 0.0), |x| x[0])
    }

    /// From the measurement to the innovation e_k = z_k - h' F x_(k-1) at `f_hz`:
    /// 1 - h' F z^-1 (I - A z^-1)^-1 k.
    pub(crate) fn innovation(&self, f_hz: f64) -> Complex<f64> {
        let (zinv, x) = self.solve(f_hz);
        let x = x.unwrap_or_else(SVector::zeros);
        Complex::new(1.0, 0.0) - self.hf.dot(&x) * zinv
    }
}

/// The highest bandwidth a filter is tuned to, as a fraction of the sample rate (the
/// bandwidth probe's top tone).
pub const MAX_BANDWIDTH_FRACTION: f64 = crate::metrics::PROBE_TOP;

/// Checks a bandwidth asked of a filter sampled at `dt`: finite, above 0, at most
/// [`MAX_BANDWIDTH_FRACTION`] of the sample rate.
pub fn check_bandwidth(bandwidth_hz: f64, dt: f64) -> Result<(), ConfigError> {
    let top = MAX_BANDWIDTH_FRACTION / dt;
    if !(bandwidth_hz.is_finite() && bandwidth_hz > 0.0 && bandwidth_hz <= top) {
        return Err(ConfigError::invalid(
            "bandwidth",
            format!(
                "{bandwidth_hz} Hz: a bandwidth above 0 and at most {top} Hz ({MAX_BANDWIDTH_FRACTION} x the {} Hz sample rate) is needed",
                1.0 / dt
            ),
        ));
    }
    Ok(())
}

/// The per-step variance of the true rate's random walk that gives the paper's filter (a
/// random walk seen through white noise of variance `r_eq`, no sensor state) a -3 dB bandwidth
/// of exactly `f_hz` at step `dt`. Its steady state is the recursion x += k (z - x), whose
/// gain |k / (1 - (1 - k) e^(-jw))| is 1/sqrt(2) at w = 2 pi f dt when, with u = 1 - k and
/// c = cos w, 2 (1 - u)^2 = 1 - 2 c u + u^2, i.e. u^2 - (4 - 2c) u + 1 = 0 (the root in (0, 1]);
/// and its steady state has k^2 / (1 - k) = q / r.
pub fn q_w_for_bandwidth(r_eq: f64, f_hz: f64, dt: f64) -> f64 {
    let c = (2.0 * std::f64::consts::PI * f_hz * dt).cos();
    let b = 4.0 - 2.0 * c;
    let u = 0.5 * (b - (b * b - 4.0).max(0.0).sqrt());
    let k = (1.0 - u).clamp(1e-300, 1.0);
    r_eq * k * k / (1.0 - k).max(1e-300)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The closed-form discrete models are the matrix exponential of the continuous ones
    /// (Van Loan), checked by a fine Euler integration of dP/dt = A P + P A' + Qc.
    #[test]
    fn discrete_models_are_exact() {
        let dt = 0.01;
        for motion in [Motion::Rw, Motion::Ca, Motion::Cj] {
            let n = kinematic_order(motion).expect("kinematic");
            let c = Channel::new(n, 2.5, dt, None);
            let mut a = M4::zeros();
            for i in 0..n - 1 {
                a[(i, i + 1)] = 1.0;
            }
            let mut qc = M4::zeros();
            qc[(n - 1, n - 1)] = 2.5;
            let steps = 20_000;
            let h = dt / steps as f64;
            let (mut phi, mut p) = (M4::identity(), M4::zeros());
            for _ in 0..steps {
                p += (a * p + p * a.transpose() + qc) * h;
                phi += a * phi * h;
            }
            for i in 0..n {
                for j in 0..n {
                    assert!((c.f[(i, j)] - phi[(i, j)]).abs() < 1e-6, "{motion}: F[{i}][{j}]");
                    assert!((c.q[(i, j)] - p[(i, j)]).abs() < 1e-4 * p.abs().max(), "{motion}: Q[{i}][{j}]");
                }
            }
        }
    }

    /// The paper form's bandwidth mapping is exact: its steady-state filter measures at the
    /// bandwidth asked, and so does every model tuned by `for_bandwidth`.
    #[test]
    fn bandwidths_come_out_as_asked() {
        let (dt, r) = (1.0 / 150.0, 0.004);
        for f in [0.5, 2.0, 5.0, 20.0] {
            let q = q_w_for_bandwidth(r, f, dt);
            let rw = Channel::new(1, q / dt, dt, None);
            let b = rw.bandwidth(r).expect("a low-pass");
            assert!((b / f - 1.0).abs() < 1e-6, "rw {f}: {b}");
            for m in [Motion::Ca, Motion::Cj] {
                for alpha in [None, Some(sensor_alpha(40.0, dt))] {
                    let c = Channel::for_bandwidth(m, f, r, dt, alpha).expect("reachable");
                    let b = c.bandwidth(r).expect("a low-pass");
                    assert!((b / f - 1.0).abs() < 1e-6, "{m} {f} {alpha:?}: {b}");
                }
            }
        }
        assert!(Channel::for_bandwidth(Motion::Cj, 100.0, r, dt, None).is_err());
    }

    /// The doubling algorithm's P solves the Riccati equation.
    #[test]
    fn the_steady_state_solves_the_riccati_equation() {
        let dt = 1.0 / 150.0;
        let c = Channel::new(3, 30.0, dt, Some(sensor_alpha(40.0, dt)));
        let r = 0.004;
        let p = c.steady_prior(r);
        let ph = p * c.h;
        let s = c.h.dot(&ph) + r;
        let post = p - ph * ph.transpose() / s;
        let next = c.f * post * c.f.transpose() + c.q;
        assert!((next - p).abs().max() < 1e-10 * p.abs().max(), "{}", (next - p).abs().max());
    }
}
