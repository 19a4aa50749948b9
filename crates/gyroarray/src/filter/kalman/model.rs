//! The array Kalman filter's model: its discrete matrices ([`KalmanModel`], checked once),
//! and the ways to tune them: from noise terms ([`NoiseTuning`]), from a recording's own Allan
//! covariance ([`KalmanModel::from_data`]), and the rate's random walk for a bandwidth
//! ([`q_w_for_bandwidth`]).

use super::super::MAX_GYROS;
use super::super::calibration::Calibration;
use super::super::linalg::symmetrise;
pub use super::super::motion::q_w_for_bandwidth;
use crate::error::ConfigError;
use crate::fusion::{Weights, check_covariance};
use crate::units::{S_PER_H, SQRT_S_PER_H};

/// The bandwidth the default tuning gives the rate estimate when no q_omega is given, Hz.
pub const DEFAULT_BANDWIDTH_HZ: f64 = 2.0;

/// Discrete matrices of the array Kalman filter for N gyros, state order [b_1 .. b_N, w],
/// rates in deg/s. Checked once on construction.
#[derive(Debug, Clone, PartialEq)]
pub struct KalmanModel {
    n: usize,
    dt: f64,
    q: Vec<f64>,
    r: Vec<f64>,
    x0: Vec<f64>,
    p0: Vec<f64>,
}

impl KalmanModel {
    /// From explicit discrete matrices (row-major): `q` (N+1)x(N+1), `r` NxN, `x0` N+1,
    /// `p0` (N+1)x(N+1). Q and P0 must be symmetric positive semi-definite, R positive definite.
    pub fn new(dt: f64, q: Vec<f64>, r: Vec<f64>, x0: Vec<f64>, p0: Vec<f64>) -> Result<Self, ConfigError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(ConfigError::invalid("dt", format!("must be a finite number > 0, got {dt}")));
        }
        if x0.len() < 2 || x0.len() > MAX_GYROS + 1 {
            return Err(ConfigError::invalid(
                "x0",
                format!("must hold N + 1 values for N = 1..={MAX_GYROS} gyros, got {} values", x0.len()),
            ));
        }
        if let Some(i) = x0.iter().position(|v| !v.is_finite()) {
            return Err(ConfigError::invalid("x0", format!("element [{i}] is not finite")));
        }
        let n = x0.len() - 1;
        let s = n + 1;
        check_covariance(&q, s, "q")?;
        check_covariance(&p0, s, "p0")?;
        let rm = check_covariance(&r, n, "r")?;
        if rm.cholesky().is_none() {
            return Err(ConfigError::invalid("r", "must be positive definite (every gyro has some white noise)"));
        }
        Ok(Self { n, dt, q: symmetrise(&q, s), r: symmetrise(&r, n), x0, p0: symmetrise(&p0, s) })
    }

    /// From noise terms (see [`NoiseTuning`]).
    pub fn from_noise(t: &NoiseTuning) -> Result<Self, ConfigError> {
        let n = t.arw_deg_sqrt_h.len();
        if n == 0 || n > MAX_GYROS {
            return Err(ConfigError::invalid("arw_deg_sqrt_h", format!("needs 1..={MAX_GYROS} gyros, got {n}")));
        }
        if !(t.rate_hz.is_finite() && t.rate_hz > 0.0) {
            return Err(ConfigError::invalid("rate_hz", format!("must be a finite number > 0, got {}", t.rate_hz)));
        }
        let dt = 1.0 / t.rate_hz;
        let corr = |c: &[f64], field: &str| -> Result<Vec<f64>, ConfigError> {
            if c.is_empty() {
                return Ok((0..n * n).map(|k| if k / n == k % n { 1.0 } else { 0.0 }).collect());
            }
            check_covariance(c, n, field)?;
            Ok(c.to_vec())
        };
        let (ca, cr) = (corr(&t.arw_correlation, "arw_correlation")?, corr(&t.rrw_correlation, "rrw_correlation")?);
        if t.rrw_deg_h_sqrt_h.len() != n {
            return Err(ConfigError::invalid("rrw_deg_h_sqrt_h", format!("needs {n} values, one per gyro")));
        }
        // White sample std N / sqrt(dt); RRW increment std K sqrt(dt) (MODEL.md section 1).
        let s: Vec<f64> = t.arw_deg_sqrt_h.iter().map(|a| a / SQRT_S_PER_H / dt.sqrt()).collect();
        let k: Vec<f64> = t.rrw_deg_h_sqrt_h.iter().map(|v| v / S_PER_H / SQRT_S_PER_H * dt.sqrt()).collect();
        let mut r = vec![0.0; n * n];
        let mut q_b = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                r[i * n + j] = ca[i * n + j] * s[i] * s[j];
                q_b[i * n + j] = cr[i * n + j] * k[i] * k[j];
            }
        }
        Self::tuned(dt, r, &q_b, t.q_omega, |_| t.initial_rate_dps)
    }

    /// The model for discrete R and Q_b (both n x n): q_w from `q_omega` ((deg/s)^2/s) or the
    /// default bandwidth, the biases starting at 0 with 1% of each gyro's R, the rate at
    /// `initial(optimal weights)` with the largest R (see the module docs).
    fn tuned(
        dt: f64,
        r: Vec<f64>,
        q_b: &[f64],
        q_omega: Option<f64>,
        initial: impl FnOnce(&Weights) -> f64,
    ) -> Result<Self, ConfigError> {
        let n = (r.len() as f64).sqrt() as usize;
        let s = n + 1;
        let w = Weights::optimal(&r, n)?;
        let q_w = match q_omega {
            Some(v) if v.is_finite() && v >= 0.0 => v * dt,
            Some(v) => return Err(ConfigError::invalid("q_omega", format!("must be finite and >= 0, got {v}"))),
            None => q_w_for_bandwidth(w.output_variance(&r), DEFAULT_BANDWIDTH_HZ, dt),
        };
        let mut q = vec![0.0; s * s];
        let mut p0 = vec![0.0; s * s];
        for i in 0..n {
            for j in 0..n {
                q[i * s + j] = q_b[i * n + j];
            }
            p0[i * s + i] = 1e-2 * r[i * n + i];
        }
        q[n * s + n] = q_w;
        p0[n * s + n] = r.iter().step_by(n + 1).fold(0.0f64, |a, v| a.max(*v));
        let mut x0 = vec![0.0; s];
        x0[n] = initial(&w);
        Self::new(dt, q, r, x0, p0)
    }

    /// Tuned from the data's own Allan covariance (OADEV, octave taus, Vaccaro & Zaki): R from
    /// the white-noise covariance, Q_b from the rate-random-walk covariance, both projected to
    /// be positive (semi-)definite; q_w as given (deg/s)^2/s, or the default bandwidth; the rate
    /// starts at the first fused sample. Needs at least a few hundred samples.
    pub fn from_data(channels: &[&[f64]], rate_hz: f64, q_omega: Option<f64>) -> Result<Self, ConfigError> {
        let cal = Calibration::from_data(channels, rate_hz, None)?;
        let first: Vec<f64> = channels.iter().map(|c| c.first().copied().unwrap_or(0.0)).collect();
        Self::from_calibration(&cal, q_omega, &first)
    }

    /// The paper's model for a calibrated array: its R and Q_b; q_w as given (deg/s)^2/s, or the
    /// default bandwidth; the rate starting at the fused `first` sample (0 when empty).
    pub fn from_calibration(cal: &Calibration, q_omega: Option<f64>, first: &[f64]) -> Result<Self, ConfigError> {
        Self::tuned(
            cal.dt(),
            cal.r.clone(),
            &cal.q_bias,
            q_omega,
            |w| if first.is_empty() { 0.0 } else { w.fuse(first) },
        )
    }

    /// The same model tuned to a -3 dB bandwidth `hz` of its rate estimate: the rate's random
    /// walk per step from [`q_w_for_bandwidth`] through the fused noise 1 / (1' R^-1 1).
    pub fn with_bandwidth(&self, hz: f64) -> Result<Self, ConfigError> {
        super::super::motion::check_bandwidth(hz, self.dt)?;
        let w = Weights::optimal(&self.r, self.n)?;
        let q = q_w_for_bandwidth(w.output_variance(&self.r), hz, self.dt);
        let mut m = self.clone();
        let s = self.n + 1;
        m.q[self.n * s + self.n] = q;
        Ok(m)
    }

    /// The same model with the rate's random walk per step set so wide (1e6 times the fused
    /// noise variance) that its rate estimate follows every sample: the array fused with the
    /// optimal weights, the biases' differences learnt (the first stage of the adaptive
    /// filters).
    pub(crate) fn widened(&self) -> Result<Self, ConfigError> {
        let w = Weights::optimal(&self.r, self.n)?;
        let q = 1e6 * w.output_variance(&self.r);
        let mut m = self.clone();
        let s = self.n + 1;
        m.q[self.n * s + self.n] = q;
        m.p0[self.n * s + self.n] = m.p0[self.n * s + self.n].max(q);
        Ok(m)
    }

    /// Gyros.
    pub fn gyros(&self) -> usize {
        self.n
    }
    /// The same model with the true rate's random walk set to `q_omega`, (deg/s)^2/s (Q's
    /// last diagonal element q_omega dt): what [`KalmanModel::from_data`] gives with
    /// `Some(q_omega)` on the same data, without fitting the Allan covariance again.
    pub fn with_q_omega(&self, q_omega: f64) -> Result<Self, ConfigError> {
        if !(q_omega.is_finite() && q_omega >= 0.0) {
            return Err(ConfigError::invalid("q_omega", format!("must be finite and >= 0, got {q_omega}")));
        }
        let mut m = self.clone();
        let s = self.n + 1;
        m.q[self.n * s + self.n] = q_omega * self.dt;
        Ok(m)
    }

    /// Sample interval, s.
    pub fn dt(&self) -> f64 {
        self.dt
    }
    /// Q, row-major (N+1)x(N+1).
    pub fn q(&self) -> &[f64] {
        &self.q
    }
    /// R, row-major NxN.
    pub fn r(&self) -> &[f64] {
        &self.r
    }
    /// x0.
    pub fn x0(&self) -> &[f64] {
        &self.x0
    }
    /// P0, row-major.
    pub fn p0(&self) -> &[f64] {
        &self.p0
    }
    /// The same model with R multiplied by `f` (e.g. to start an adaptive filter off).
    pub fn with_r_scaled(mut self, f: f64) -> Result<Self, ConfigError> {
        if !(f.is_finite() && f > 0.0) {
            return Err(ConfigError::invalid("r_scale", format!("must be finite and > 0, got {f}")));
        }
        self.r.iter_mut().for_each(|v| *v *= f);
        Ok(self)
    }
    /// The same model with x0's rate set.
    pub fn with_initial_rate(mut self, w: f64) -> Self {
        if w.is_finite() {
            self.x0[self.n] = w;
        }
        self
    }
}

/// Noise terms to tune the array Kalman filter from (per gyro, the IEEE 952 units).
#[derive(Debug, Clone, PartialEq, Default)]
#[non_exhaustive]
pub struct NoiseTuning {
    /// Sample rate, Hz.
    pub rate_hz: f64,
    /// Angle random walk per gyro, deg/sqrt(h).
    pub arw_deg_sqrt_h: Vec<f64>,
    /// Rate random walk per gyro, deg/h/sqrt(h).
    pub rrw_deg_h_sqrt_h: Vec<f64>,
    /// Correlation of the white noises, row-major NxN (empty: uncorrelated).
    pub arw_correlation: Vec<f64>,
    /// Correlation of the rate-random-walk drivers (empty: uncorrelated).
    pub rrw_correlation: Vec<f64>,
    /// PSD of the true rate's random walk, (deg/s)^2/s (None: [`DEFAULT_BANDWIDTH_HZ`]).
    pub q_omega: Option<f64>,
    /// The rate's starting value, deg/s.
    pub initial_rate_dps: f64,
}

impl NoiseTuning {
    /// `n` alike gyros at `rate_hz` with ARW `arw_deg_sqrt_h`, RRW `rrw_deg_h_sqrt_h`, and
    /// one correlation `rho` between every pair (white noises and RRW drivers alike); the
    /// default q_omega, starting at 0 deg/s.
    pub fn uniform(n: usize, rate_hz: f64, arw_deg_sqrt_h: f64, rrw_deg_h_sqrt_h: f64, rho: f64) -> Self {
        let corr: Vec<f64> = (0..n * n).map(|k| if k / n == k % n { 1.0 } else { rho }).collect();
        Self {
            rate_hz,
            arw_deg_sqrt_h: vec![arw_deg_sqrt_h; n],
            rrw_deg_h_sqrt_h: vec![rrw_deg_h_sqrt_h; n],
            arw_correlation: corr.clone(),
            rrw_correlation: corr,
            q_omega: None,
            initial_rate_dps: 0.0,
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// Re-tuning q_omega is the model from_data builds with it, to the bit.
    #[test]
    fn with_q_omega_is_from_data_with_it() {
        let mut s = crate::rng::Stream::new(8, 0, 0);
        let cols: Vec<Vec<f64>> = (0..3).map(|_| (0..4000).map(|_| 0.2 * s.normal()).collect()).collect();
        let refs: Vec<&[f64]> = cols.iter().map(Vec::as_slice).collect();
        let base = KalmanModel::from_data(&refs, 100.0, None).unwrap();
        for q in [0.0, 1e-4, 3.5] {
            assert_eq!(base.with_q_omega(q).unwrap(), KalmanModel::from_data(&refs, 100.0, Some(q)).unwrap());
        }
        assert!(base.with_q_omega(f64::NAN).is_err() && base.with_q_omega(-1.0).is_err());
    }

    pub(crate) fn model(n: usize) -> KalmanModel {
        let t = NoiseTuning {
            rate_hz: 100.0,
            arw_deg_sqrt_h: vec![0.7; n],
            rrw_deg_h_sqrt_h: vec![200.0; n],
            arw_correlation: (0..n * n).map(|k| if k / n == k % n { 1.0 } else { 0.1 }).collect(),
            q_omega: Some(1e-4),
            ..Default::default()
        };
        KalmanModel::from_noise(&t).expect("valid")
    }

    #[test]
    fn bad_models_are_rejected() {
        let ok = model(2);
        let bad_r = KalmanModel::new(0.01, ok.q.clone(), vec![1.0, 0.0, 0.0, 0.0], ok.x0.clone(), ok.p0.clone());
        assert!(bad_r.unwrap_err().why().contains("positive definite"));
        let bad_dt = KalmanModel::new(0.0, ok.q.clone(), ok.r.clone(), ok.x0.clone(), ok.p0.clone());
        assert_eq!(bad_dt.unwrap_err().field(), "dt");
        let bad_q = KalmanModel::new(0.01, vec![1.0; 4], ok.r.clone(), ok.x0.clone(), ok.p0.clone());
        assert!(bad_q.unwrap_err().why().contains("9 values"));
        assert!(KalmanModel::new(0.01, vec![], vec![], vec![0.0; 18], vec![]).is_err());
    }
}
