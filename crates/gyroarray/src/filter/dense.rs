//! The textbook array Kalman filter with a kinematic motion model (random walk, constant
//! acceleration or constant jerk) and optionally the sensor's low-pass as a state: state
//! [b_1 .. b_N, w, (a), (j), (s)], F = blockdiag(I_N, F_motion), Q = blockdiag(Q_b, Q_motion),
//! each gyro reading its bias plus the sensor's low-passed rate s (or the rate w without the
//! sensor state): H = [I_N | e_s]. Fixed Q: this is filterpy's `KalmanFilter` with that F, H,
//! Q, R (`predict(); update(z)`, Joseph form; golden test). Sizes are known only at run time
//! (N + 1 .. N + 4 states), so the step works on buffers allocated once at construction.

use super::kalman::KalmanModel;
use super::linalg::{cholesky_in_place, solve_column};
use super::motion::{Channel, Motion, kinematic_order};
use super::{Denoiser, FilterError, check_sample};
use crate::ConfigError;
use crate::fusion::Weights;

/// How long the kinematic filters coast on their motion model through a stretch with every
/// gyro missing before they stop extrapolating, s.
pub const MAX_COAST_S: f64 = 1.0;

/// The kinematic array Kalman filter as a [`Denoiser`] (see the module docs).
#[derive(Debug, Clone)]
pub struct KinematicKalman {
    n: usize,
    s: usize,
    /// Index of the motion state the gyros read (s, or w without the sensor).
    meas: usize,
    f: Vec<f64>,
    q: Vec<f64>,
    r: Vec<f64>,
    init: (Vec<f64>, Vec<f64>),
    x: Vec<f64>,
    p: Vec<f64>,
    started: bool,
    /// Steps in a row with every gyro missing, and how many the filter coasts on its motion
    /// model before it stops extrapolating (see [`MAX_COAST_S`]).
    coasting: usize,
    max_coast: usize,
    // Scratch, sized once.
    xp: Vec<f64>,
    fp: Vec<f64>,
    pht: Vec<f64>,
    sm: Vec<f64>,
    kt: Vec<f64>,
    e: Vec<f64>,
    a: Vec<f64>,
    kr: Vec<f64>,
    backup: (Vec<f64>, Vec<f64>),
    present: Vec<bool>,
}

impl KinematicKalman {
    /// The filter of `model`'s R and bias random walk (and its biases' starting variance),
    /// with the rate moving as `motion` (random walk, CA or CJ) tuned to the -3 dB bandwidth
    /// `bandwidth_hz` through the fused noise, seen through a sensor of coefficient `alpha`
    /// (None: no sensor state).
    pub fn new(
        model: &KalmanModel,
        motion: Motion,
        bandwidth_hz: f64,
        alpha: Option<f64>,
    ) -> Result<Self, ConfigError> {
        let order = kinematic_order(motion)?;
        let n = model.gyros();
        let r_eq = Weights::optimal(model.r(), n)?.output_variance(model.r());
        let chan = Channel::for_bandwidth(motion, bandwidth_hz, r_eq, model.dt(), alpha)?;
        Self::with_channel(model, &chan, order)
    }

    /// The filter of `model`'s R and bias random walk with the rate moving as `motion`, driven
    /// by white noise of PSD `q` at its highest derivative ((deg/s)^2/s for the random walk,
    /// per s^2 more for each order above), through a sensor of coefficient `alpha`.
    pub fn with_process_noise(
        model: &KalmanModel,
        motion: Motion,
        q: f64,
        alpha: Option<f64>,
    ) -> Result<Self, ConfigError> {
        let order = kinematic_order(motion)?;
        if !(q.is_finite() && q > 0.0) {
            return Err(ConfigError::invalid("q", format!("must be finite and > 0, got {q}")));
        }
        if let Some(a) = alpha
            && !(a > 0.0 && a <= 1.0)
        {
            return Err(ConfigError::invalid("alpha", format!("must be in (0, 1], got {a}")));
        }
        Self::with_channel(model, &Channel::new(order, q, model.dt(), alpha), order)
    }

    /// The filter of `model` with the motion part `chan` of `order` derivatives.
    pub(crate) fn with_channel(model: &KalmanModel, chan: &Channel, order: usize) -> Result<Self, ConfigError> {
        let n = model.gyros();
        let mut idx: Vec<usize> = (0..order).collect();
        if chan.alpha.is_some() {
            idx.push(super::motion::S);
        }
        let m = idx.len();
        let s = n + m;
        let (mut f, mut q) = (vec![0.0; s * s], vec![0.0; s * s]);
        let (mq, mp0) = (model.q(), model.p0());
        let ms = n + 1;
        for i in 0..n {
            f[i * s + i] = 1.0;
            for j in 0..n {
                q[i * s + j] = mq[i * ms + j];
            }
        }
        for (a, &ca) in idx.iter().enumerate() {
            for (b, &cb) in idx.iter().enumerate() {
                f[(n + a) * s + n + b] = chan.f[(ca, cb)];
                q[(n + a) * s + n + b] = chan.q[(ca, cb)];
            }
        }
        // The biases start as the paper's model starts them; the motion states at their
        // steady-state covariance, the rate and the sensor state with the model's rate
        // variance at least (the data may start moving).
        let r_eq = Weights::optimal(model.r(), n)?.output_variance(model.r());
        let steady = chan.steady_prior(r_eq);
        let mut p0 = vec![0.0; s * s];
        for i in 0..n {
            for j in 0..n {
                p0[i * s + j] = mp0[i * ms + j];
            }
        }
        for (a, &ca) in idx.iter().enumerate() {
            for (b, &cb) in idx.iter().enumerate() {
                p0[(n + a) * s + n + b] = steady[(ca, cb)];
            }
        }
        let rate_var = mp0[n * ms + n];
        let meas = if chan.alpha.is_some() { s - 1 } else { n };
        for i in [n, meas] {
            p0[i * s + i] = p0[i * s + i].max(rate_var);
        }
        let mut x0 = vec![0.0; s];
        x0[..n].copy_from_slice(&model.x0()[..n]);
        x0[n] = model.x0()[n];
        x0[meas] = model.x0()[n];
        let mut k = Self::from_matrices(n, f, q, model.r().to_vec(), x0, p0, meas)?;
        k.max_coast = (MAX_COAST_S / model.dt()).ceil() as usize;
        Ok(k)
    }

    /// After `steps` steps in a row with every gyro missing, stop extrapolating (see
    /// [`MAX_COAST_S`]; the textbook filter of [`KinematicKalman::from_matrices`] never stops).
    pub fn with_max_coast(mut self, steps: usize) -> Self {
        self.max_coast = steps.max(1);
        self
    }

    /// The end of a coast: the rate's derivatives to zero (the rate and the sensor state
    /// hold), the motion states' covariance back to its starting value, uncorrelated with the
    /// biases. Without it, a kinematic model's covariance grows as t^5 and loses positive
    /// definiteness to rounding within minutes, and its estimate runs away along the last
    /// jerk.
    fn stop_coasting(&mut self) {
        let (n, s) = (self.n, self.s);
        let rate_states = [n, self.meas];
        for i in n..s {
            if !rate_states.contains(&i) {
                self.x[i] = 0.0;
            }
        }
        let p0 = &self.init.1;
        for i in 0..s {
            for j in n..s {
                let v = if i >= n { p0[i * s + j] } else { 0.0 };
                self.p[i * s + j] = v;
                self.p[j * s + i] = v;
            }
        }
    }

    /// From explicit matrices (row-major): state of `s = f.len().sqrt()` elements whose first
    /// `n` are the gyros' biases, gyro i reading `x[i] + x[meas]`.
    pub fn from_matrices(
        n: usize,
        f: Vec<f64>,
        q: Vec<f64>,
        r: Vec<f64>,
        x0: Vec<f64>,
        p0: Vec<f64>,
        meas: usize,
    ) -> Result<Self, ConfigError> {
        let s = x0.len();
        if n == 0 || s <= n || meas < n || meas >= s {
            return Err(ConfigError::invalid("x0", format!("{s} states cannot hold {n} biases and a measured rate")));
        }
        if f.len() != s * s || q.len() != s * s || p0.len() != s * s || r.len() != n * n {
            return Err(ConfigError::invalid("f", "F, Q and P0 need s x s values, R n x n"));
        }
        crate::fusion::check_covariance(&q, s, "q")?;
        crate::fusion::check_covariance(&p0, s, "p0")?;
        let rm = crate::fusion::check_covariance(&r, n, "r")?;
        if rm.cholesky().is_none() {
            return Err(ConfigError::invalid("r", "must be positive definite (every gyro has some white noise)"));
        }
        Ok(Self {
            n,
            s,
            meas,
            f,
            q,
            r,
            init: (x0.clone(), p0.clone()),
            x: x0,
            p: p0,
            started: false,
            coasting: 0,
            max_coast: usize::MAX,
            xp: vec![0.0; s],
            fp: vec![0.0; s * s],
            pht: vec![0.0; s * n],
            sm: vec![0.0; n * n],
            kt: vec![0.0; n * s],
            e: vec![0.0; n],
            a: vec![0.0; s * s],
            kr: vec![0.0; s * n],
            backup: (vec![0.0; s], vec![0.0; s * s]),
            present: vec![false; n],
        })
    }

    /// The posterior state and covariance (row-major).
    pub fn state(&self) -> (&[f64], &[f64]) {
        (&self.x, &self.p)
    }

    /// The transition matrix F and the process noise Q (row-major, states x states).
    pub fn matrices(&self) -> (&[f64], &[f64]) {
        (&self.f, &self.q)
    }

    fn predict(&mut self) {
        let s = self.s;
        for i in 0..s {
            self.xp[i] = (0..s).map(|k| self.f[i * s + k] * self.x[k]).sum();
        }
        self.x.copy_from_slice(&self.xp);
        // fp = F P, then P = fp F' + Q.
        for i in 0..s {
            for j in 0..s {
                self.fp[i * s + j] = (0..s).map(|k| self.f[i * s + k] * self.p[k * s + j]).sum();
            }
        }
        // Upper triangle, mirrored: P stays exactly symmetric.
        for i in 0..s {
            for j in i..s {
                let v = (0..s).map(|k| self.fp[i * s + k] * self.f[j * s + k]).sum::<f64>() + self.q[i * s + j];
                self.p[i * s + j] = v;
                self.p[j * s + i] = v;
            }
        }
    }

    /// The update with the present gyros; false when S is not positive definite (skipped).
    fn update(&mut self, z: &[f64]) -> bool {
        let (n, s, meas) = (self.n, self.s, self.meas);
        for (i, (e, &zi)) in self.e.iter_mut().zip(z).enumerate().take(n) {
            *e = if self.present[i] { zi - self.x[i] - self.x[meas] } else { 0.0 };
        }
        // P H' (columns of missing gyros zero), S = H P H' + R (missing: decoupled, 1 on the
        // diagonal), K' = S^-1 (P H')'.
        for a in 0..s {
            for j in 0..n {
                self.pht[a * n + j] = if self.present[j] { self.p[a * s + j] + self.p[a * s + meas] } else { 0.0 };
            }
        }
        for i in 0..n {
            for j in 0..n {
                self.sm[i * n + j] = if self.present[i] && self.present[j] {
                    self.pht[i * n + j] + self.pht[meas * n + j] + self.r[i * n + j]
                } else if i == j {
                    1.0
                } else {
                    0.0
                };
            }
        }
        if !cholesky_in_place(&mut self.sm, n) {
            return false;
        }
        for a in 0..s {
            for j in 0..n {
                self.kt[j * s + a] = self.pht[a * n + j];
            }
        }
        for a in 0..s {
            solve_column(&self.sm, n, &mut self.kt, s, a);
        }
        for a in 0..s {
            self.x[a] += (0..n).map(|j| self.kt[j * s + a] * self.e[j]).sum::<f64>();
        }
        // Joseph form: A = (I - K H) P = P - K (H P); P = A (I - K H)' + K R K'
        // = A - (A H' - K R) K'.
        for a in 0..s {
            for b in 0..s {
                self.a[a * s + b] =
                    self.p[a * s + b] - (0..n).map(|j| self.kt[j * s + a] * self.pht[b * n + j]).sum::<f64>();
            }
        }
        for a in 0..s {
            for j in 0..n {
                self.kr[a * n + j] = if self.present[j] {
                    (0..n).filter(|&l| self.present[l]).map(|l| self.kt[l * s + a] * self.r[l * n + j]).sum()
                } else {
                    0.0
                };
            }
        }
        for a in 0..s {
            for b in a..s {
                let mut acc = 0.0;
                for j in 0..n {
                    let ah = if self.present[j] { self.a[a * s + j] + self.a[a * s + meas] } else { 0.0 };
                    acc += (ah - self.kr[a * n + j]) * self.kt[j * s + b];
                }
                let v = 0.5 * (self.a[a * s + b] + self.a[b * s + a]) - acc;
                self.p[a * s + b] = v;
                self.p[b * s + a] = v;
            }
        }
        true
    }
}

impl Denoiser for KinematicKalman {
    fn width(&self) -> usize {
        self.n
    }

    fn step(&mut self, z: &[f64]) -> Result<f64, FilterError> {
        check_sample(z, self.n)?;
        let mut any = false;
        for (p, v) in self.present.iter_mut().zip(z) {
            *p = !v.is_nan();
            any |= *p;
        }
        self.started |= any;
        self.coasting = if any { 0 } else { self.coasting + 1 };
        if self.coasting >= self.max_coast {
            self.stop_coasting();
            self.coasting = 0;
        }
        self.backup.0.copy_from_slice(&self.x);
        self.backup.1.copy_from_slice(&self.p);
        self.predict();
        // When S is not positive definite the update is skipped: the prediction stands.
        let _updated = any && self.update(z);
        if !(self.x.iter().sum::<f64>() + self.p.iter().sum::<f64>()).is_finite() {
            // A non-finite step is undone (the state before it, no update).
            self.x.copy_from_slice(&self.backup.0);
            self.p.copy_from_slice(&self.backup.1);
        }
        Ok(if self.started { self.x[self.n] } else { f64::NAN })
    }

    fn reset(&mut self) {
        self.x.copy_from_slice(&self.init.0);
        self.p.copy_from_slice(&self.init.1);
        self.started = false;
        self.coasting = 0;
    }
}
