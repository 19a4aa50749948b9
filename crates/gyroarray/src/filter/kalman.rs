//! The array Kalman filter (MODEL.md section 2, the paper's (2)-(15)).
//!
//! State X = [b_1 .. b_N, w] (the gyros' biases and the true rate, deg/s), A = I,
//! H = [I_N | 1_N], so gyro i reads z_i = b_i + w + v_i. Each step: predict (X- = X,
//! P- = P + Q), then update with the array sample: S = H P- H^T + R factored by Cholesky (never
//! inverted), K = P- H^T S^-1, X = X- + K e, and the Joseph form
//! P = (I - K H) P- (I - K H)^T + K R K^T, symmetrised. This is exactly filterpy's
//! `kf.predict(); kf.update(z)` with F = I (the golden tests compare to 1e-9). The output is
//! the w component of the posterior.
//!
//! The common part of the biases and w are not separable with A = I (adding c to every b_i and
//! subtracting it from w changes no measurement): the filter keeps the split its prior gives
//! it. Our choice, documented and used by every tuning here: the biases start at 0 with a small
//! variance (the gyros are taken as calibrated at rest, or their common offset is accepted as
//! part of the rate), the rate starts at the first fused sample with a large one. What the
//! filter learns are the differences between the gyros' biases, which are observable.
//!
//! Two compiled forms of the one step: with every gyro present and no adaptation, a fast form
//! ([`Core::plain`]: P held as column blocks of N lanes, S factored as L D L', the Joseph
//! product multiplied out so it is symmetric to the bit); otherwise the general form (Cholesky
//! L L', missing gyros, the Sage-Husa hooks). They are the same filter to round-off (tested).
//!
//! Sizes: N = 1..=16 gyros, each compiled with fixed-size matrices (no allocation per step).
//! A NaN in an array sample means that gyro is missing: its row is left out of the update
//! (exactly: its innovation and gain are zero and its noise is decoupled); when every gyro is
//! missing only the prediction is made.

use super::sage_husa::{Adaptive, SageHusaParams, jacobi_eigen, rebuild};
use super::{Denoiser, FilterError, check_sample};
use crate::allan::{AllanPlan, Deviation, TauMax, Taus};
use crate::error::ConfigError;
use crate::fusion::{Weights, check_covariance};
use crate::units::SQRT_S_PER_H;
use nalgebra::{SMatrix, SVector};

/// The plain filter tests P's definiteness every this many steps (the Joseph form keeps it
/// to round-off); Sage-Husa, whose adaptive steps can cost it more, tests every step.
const PD_CHECK_EVERY: u64 = 256;

/// Largest array the Kalman filters are compiled for.
pub const MAX_GYROS: usize = 16;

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
        let k: Vec<f64> = t.rrw_deg_h_sqrt_h.iter().map(|v| v / 3600.0 / SQRT_S_PER_H * dt.sqrt()).collect();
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
        let n = channels.len();
        if n == 0 || n > MAX_GYROS {
            return Err(ConfigError::invalid("columns", format!("needs 1..={MAX_GYROS} gyros, got {n}")));
        }
        let len = channels[0].len();
        if channels.iter().any(|c| c.len() != len) {
            return Err(ConfigError::invalid("columns", "the channels differ in length"));
        }
        let plan = AllanPlan::new(len, rate_hz, &Taus::Octave, Deviation::Oadev, TauMax::Usable)?;
        let cov = plan
            .covariance(channels)
            .map_err(|(c, e)| ConfigError::invalid(format!("column {}", c + 1), e.to_string()))?;
        let fit = cov.fit().map_err(|e| ConfigError::invalid("data", format!("the Allan fit failed: {e}")))?;
        let dt = 1.0 / rate_hz;
        let arw = psd_projection(&fit.arw, n, 1e-6);
        let r: Vec<f64> = arw.iter().map(|v| v / dt).collect();
        if r.iter().step_by(n + 1).any(|v| v.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater)) {
            return Err(ConfigError::invalid("data", "no white noise (angle random walk) found to set R from"));
        }
        let q_b: Vec<f64> = psd_projection(&fit.rrw, n, 0.0).iter().map(|v| v * dt).collect();
        let first: Vec<f64> = channels.iter().map(|c| c.first().copied().unwrap_or(0.0)).collect();
        Self::tuned(dt, r, &q_b, q_omega, |w| w.fuse(&first))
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

/// q_w per step that gives a random-walk Kalman filter on white noise of variance `r_eq` a
/// -3 dB bandwidth of about `f_hz`: steady-state gain k = 1 - exp(-2 pi f dt), and
/// k^2 / (1 - k) = q / r for the scalar filter.
pub fn q_w_for_bandwidth(r_eq: f64, f_hz: f64, dt: f64) -> f64 {
    let k = 1.0 - (-2.0 * std::f64::consts::PI * f_hz * dt).exp();
    r_eq * k * k / (1.0 - k).max(1e-12)
}

fn symmetrise(m: &[f64], n: usize) -> Vec<f64> {
    let mut out = m.to_vec();
    for i in 0..n {
        for j in 0..n {
            out[i * n + j] = 0.5 * (m[i * n + j] + m[j * n + i]);
        }
    }
    out
}

/// The nearest symmetric matrix with eigenvalues >= floor * the largest (row-major).
fn psd_projection(m: &[f64], n: usize, floor: f64) -> Vec<f64> {
    let d = nalgebra::DMatrix::from_row_slice(n, n, &symmetrise(m, n));
    let e = d.symmetric_eigen();
    let top = e.eigenvalues.iter().fold(0.0f64, |a, v| a.max(*v));
    let l = e.eigenvalues.map(|v| v.max(floor * top).max(0.0));
    let p = &e.eigenvectors * nalgebra::DMatrix::from_diagonal(&l) * e.eigenvectors.transpose();
    let mut out = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..n {
            out[i * n + j] = 0.5 * (p[(i, j)] + p[(j, i)]);
        }
    }
    out
}

/// What happened in the last step (for callers that watch the filter).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct StepInfo {
    /// The innovation e = z - H X- (0 for missing gyros), deg/s.
    pub innovation: Vec<f64>,
    /// Normalised innovation squared e' S^-1 e (chi-squared with N - missing degrees of freedom
    /// when the filter is consistent).
    pub nis: f64,
    /// Gyros missing (NaN) in this sample.
    pub missing: usize,
    /// The update was skipped (every gyro missing, or S not positive definite).
    pub update_skipped: bool,
    /// The state came out non-finite and the step was undone.
    pub rolled_back: bool,
    /// P lost its positive definiteness (round-off, or an adaptive step) and was repaired.
    pub p_repaired: bool,
    /// Sage-Husa: the fading weight d_k used.
    pub d: f64,
    /// Sage-Husa: R^ was clipped to [R_min, R_max] (or made positive definite).
    pub r_clipped: bool,
    /// Sage-Husa: Q^ was made positive semi-definite.
    pub q_clipped: bool,
    /// Sage-Husa: the innovation test fired and Q was faded up by this factor (1: not fired).
    pub p_inflation: f64,
}

impl StepInfo {
    /// A new step with `missing` gyros missing: the flags cleared.
    #[inline(always)]
    fn start(&mut self, missing: usize) {
        self.missing = missing;
        self.update_skipped = false;
        self.rolled_back = false;
        self.p_repaired = false;
        self.r_clipped = false;
        self.q_clipped = false;
        self.p_inflation = 1.0;
    }
}

/// The fixed-size engine behind [`ArrayKalman`] and [`super::SageHusa`].
pub(crate) trait Engine: Send {
    fn width(&self) -> usize;
    fn step(&mut self, z: &[f64]) -> f64;
    fn reset(&mut self);
    fn info(&self) -> &StepInfo;
    fn state(&self) -> (Vec<f64>, Vec<f64>);
    fn r_now(&self) -> Vec<f64>;
}

/// A B' for small fixed sizes (plain loops the compiler unrolls; faster than the generic
/// product at these sizes).
#[inline(always)]
fn mul_abt<const R: usize, const C: usize, const M: usize>(
    a: &SMatrix<f64, R, M>,
    b: &SMatrix<f64, C, M>,
) -> SMatrix<f64, R, C> {
    let mut out = SMatrix::<f64, R, C>::zeros();
    for l in 0..M {
        for j in 0..C {
            let bj = b[(j, l)];
            for i in 0..R {
                out[(i, j)] += a[(i, l)] * bj;
            }
        }
    }
    out
}

/// A B for small fixed sizes.
#[inline(always)]
fn mul_ab<const R: usize, const C: usize, const M: usize>(
    a: &SMatrix<f64, R, M>,
    b: &SMatrix<f64, M, C>,
) -> SMatrix<f64, R, C> {
    let mut out = SMatrix::<f64, R, C>::zeros();
    for j in 0..C {
        for l in 0..M {
            let blj = b[(l, j)];
            for i in 0..R {
                out[(i, j)] += a[(i, l)] * blj;
            }
        }
    }
    out
}

/// Lower Cholesky factor of a symmetric positive definite matrix (None if it is not).
#[inline(always)]
pub(crate) fn cholesky<const M: usize>(a: &SMatrix<f64, M, M>) -> Option<SMatrix<f64, M, M>> {
    factor(a, 0.0)
}

/// The Cholesky factor, None unless every pivot exceeds `floor`.
#[inline(always)]
fn factor<const M: usize>(a: &SMatrix<f64, M, M>, floor: f64) -> Option<SMatrix<f64, M, M>> {
    let mut l = SMatrix::<f64, M, M>::zeros();
    for j in 0..M {
        let mut d = a[(j, j)];
        for k in 0..j {
            d -= l[(j, k)] * l[(j, k)];
        }
        if !(d > floor && d.is_finite()) {
            return None;
        }
        let d = d.sqrt();
        l[(j, j)] = d;
        for i in j + 1..M {
            let mut s = a[(i, j)];
            for k in 0..j {
                s -= l[(i, k)] * l[(j, k)];
            }
            l[(i, j)] = s / d;
        }
    }
    Some(l)
}

/// Whether a symmetric matrix factors with every Cholesky pivot above 1e-11 of the largest
/// diagonal element (positive definite with a condition number well inside f64's reach).
fn well_conditioned<const M: usize>(a: &SMatrix<f64, M, M>) -> bool {
    let top = (0..M).fold(0.0f64, |m, i| m.max(a[(i, i)]));
    factor(a, 1e-11 * top).is_some()
}

/// Solves L L' X = B in place (B: M x C).
#[inline(always)]
pub(crate) fn cholesky_solve<const M: usize, const C: usize>(l: &SMatrix<f64, M, M>, b: &mut SMatrix<f64, M, C>) {
    // One division per row, not per element (divisions are the slow part at these sizes).
    let mut inv = [0.0; M];
    for (i, v) in inv.iter_mut().enumerate() {
        *v = 1.0 / l[(i, i)];
    }
    // Rows outer, right-hand sides inner: the C substitutions run side by side instead of
    // one after another (each alone is a chain of dependent multiply-adds).
    for i in 0..M {
        for k in 0..i {
            let lik = l[(i, k)];
            for c in 0..C {
                b[(i, c)] -= lik * b[(k, c)];
            }
        }
        for c in 0..C {
            b[(i, c)] *= inv[i];
        }
    }
    for i in (0..M).rev() {
        for k in i + 1..M {
            let lki = l[(k, i)];
            for c in 0..C {
                b[(i, c)] -= lki * b[(k, c)];
            }
        }
        for c in 0..C {
            b[(i, c)] *= inv[i];
        }
    }
}

/// The filter for N gyros and S = N + 1 states.
pub(crate) struct Core<const N: usize, const S: usize> {
    pub(crate) x: SVector<f64, S>,
    pub(crate) p: SMatrix<f64, S, S>,
    pub(crate) q: SMatrix<f64, S, S>,
    pub(crate) r: SMatrix<f64, N, N>,
    init: (SVector<f64, S>, SMatrix<f64, S, S>, SMatrix<f64, S, S>, SMatrix<f64, N, N>),
    pub(crate) adapt: Option<Adaptive<N, S>>,
    info: StepInfo,
    steps: u64,
    /// The build of the step this CPU runs.
    isa: crate::simd::Isa,
}

impl<const N: usize, const S: usize> Core<N, S> {
    pub(crate) fn new(m: &KalmanModel, adapt: Option<SageHusaParams>) -> Self {
        let x = SVector::<f64, S>::from_column_slice(&m.x0);
        let p = SMatrix::<f64, S, S>::from_row_slice(&m.p0);
        let q = SMatrix::<f64, S, S>::from_row_slice(&m.q);
        let r = SMatrix::<f64, N, N>::from_row_slice(&m.r);
        let adapt = adapt.map(|a| Adaptive::new(a, &r, &q));
        let info = StepInfo { innovation: vec![0.0; N], p_inflation: 1.0, ..Default::default() };
        let isa = match crate::simd::isa() {
            // Measured: the AVX-512F build of this step is 25-40% slower than the AVX2 one
            // (`cargo bench --bench filters`, A/B in one window); AVX-512 CPUs run AVX2.
            #[cfg(target_arch = "x86_64")]
            crate::simd::Isa::Avx512 => crate::simd::Isa::Avx2,
            isa => isa,
        };
        Self { x, p, q, r, init: (x, p, q, r), adapt, info, steps: 0, isa }
    }

    /// H P H' for H = [I | 1] from P H' (S x N).
    #[inline]
    fn hph(pht: &SMatrix<f64, S, N>) -> SMatrix<f64, N, N> {
        let mut out = SMatrix::<f64, N, N>::zeros();
        for j in 0..N {
            for i in 0..N {
                out[(i, j)] = pht[(i, j)] + pht[(N, j)];
            }
        }
        out
    }

    /// P H' with missing gyros' columns zeroed.
    #[inline]
    fn pht(p: &SMatrix<f64, S, S>, present: &[bool; N]) -> SMatrix<f64, S, N> {
        let mut out = SMatrix::<f64, S, N>::zeros();
        for j in 0..N {
            if present[j] {
                for a in 0..S {
                    out[(a, j)] = p[(a, j)] + p[(a, N)];
                }
            }
        }
        out
    }

    /// Counts the step and, every [`PD_CHECK_EVERY`] steps (every step when adapting), floors
    /// P's eigenvalues at 1e-10 of the largest if round-off (or an adaptive step) cost it its
    /// definiteness or brought it to the edge of it. Whether it did.
    #[inline(always)]
    fn repair_p(&mut self) -> bool {
        self.steps = self.steps.wrapping_add(1);
        if (self.adapt.is_some() || self.steps.is_multiple_of(PD_CHECK_EVERY)) && !well_conditioned(&self.p) {
            let (l, v) = jacobi_eigen(&self.p);
            let top = l.iter().fold(0.0f64, |a, x| a.max(*x));
            self.p = rebuild(&l.map(|x| x.max(1e-10 * top)), &v);
            return true;
        }
        false
    }

    /// The plain filter's step with every gyro present: the same filter as the general step
    /// below, organised for speed. P is held split as its bias block (N columns of N), the
    /// bias-rate column and the rate's variance, so that every operation is on whole columns
    /// of N lanes; S = L D L' is factored square-root free (LDL', Cholesky without the square
    /// roots: one division per pivot on the step's critical path instead of a square root and
    /// a division); and the Joseph form is taken as P - (K V' + V K') with V = U - K S / 2,
    /// U = P- H' (the Joseph expression multiplied out: (I - K H) P- (I - K H)' + K R K'
    /// = P- - K U' - U K' + K S K'), which is symmetric to the bit by construction.
    #[inline(always)]
    #[allow(clippy::needless_range_loop)] // lane loops over fixed N, written alike
    fn plain(&mut self, z: &SVector<f64, N>) -> f64 {
        // Predict (A = I): P- = P + Q, split.
        let mut c = [[0.0; N]; N];
        let mut v = [0.0; N];
        for j in 0..N {
            for i in 0..N {
                c[j][i] = self.p[(i, j)] + self.q[(i, j)];
            }
            v[j] = self.p[(j, N)] + self.q[(j, N)];
        }
        let pww = self.p[(N, N)] + self.q[(N, N)];
        let xw = self.x[N];
        // U = P- H' (bias rows ub, column j = [C + v 1']_j; rate row t = v + pww) and the
        // lower triangle of S = H U + R (column j, lanes i >= j).
        let mut ub = [[0.0; N]; N];
        let mut t = [0.0; N];
        let mut s = [[0.0; N]; N];
        for j in 0..N {
            t[j] = v[j] + pww;
            for i in 0..N {
                ub[j][i] = c[j][i] + v[i];
                s[j][i] = ub[j][i] + t[j] + self.r[(i, j)];
            }
        }
        let mut e = [0.0; N];
        for i in 0..N {
            e[i] = z[i] - self.x[i] - xw;
        }
        let info = &mut self.info;
        info.start(0);
        // S = L D L': w[j] = column j of L D, l[j] = column j of L, inv[j] = 1 / D_jj (lanes
        // above the diagonal are not used).
        let mut w = [[0.0; N]; N];
        let mut l = [[0.0; N]; N];
        let mut inv = [0.0; N];
        for j in 0..N {
            let mut wj = s[j];
            for k in 0..j {
                let ljk = l[k][j];
                for i in 0..N {
                    wj[i] -= w[k][i] * ljk;
                }
            }
            let d = wj[j];
            if !(d > 0.0 && d.is_finite()) {
                info.update_skipped = true;
                self.store_p(&c, &v, pww);
                return xw;
            }
            inv[j] = 1.0 / d;
            for i in 0..N {
                l[j][i] = wj[i] * inv[j];
            }
            w[j] = wj;
        }
        // K = U S^-1: B L' = U forward, A = B D^-1, K L = A backward; the rate row alongside.
        let mut kb = ub;
        let mut kw = t;
        for j in 0..N {
            for k in 0..j {
                let ljk = l[k][j];
                for i in 0..N {
                    kb[j][i] -= kb[k][i] * ljk;
                }
                kw[j] -= kw[k] * ljk;
            }
        }
        for j in 0..N {
            for i in 0..N {
                kb[j][i] *= inv[j];
            }
            kw[j] *= inv[j];
        }
        for j in (0..N).rev() {
            for k in (j + 1..N).rev() {
                let lkj = l[j][k];
                for i in 0..N {
                    kb[j][i] -= kb[k][i] * lkj;
                }
                kw[j] -= kw[k] * lkj;
            }
        }
        // NIS = e' S^-1 e = sum f_j^2 / D_jj with L f = e.
        let mut f = e;
        let mut nis = 0.0;
        for j in 0..N {
            for k in 0..j {
                f[j] -= l[k][j] * f[k];
            }
            nis += f[j] * f[j] * inv[j];
        }
        // X+ = X- + K e.
        let mut dxb = [0.0; N];
        let mut dxw = 0.0;
        for j in 0..N {
            for i in 0..N {
                dxb[i] += kb[j][i] * e[j];
            }
            dxw += kw[j] * e[j];
        }
        // V = U - K S / 2 (S symmetric: its lower triangle read both ways).
        let sym = |a: usize, b: usize| if a >= b { s[b][a] } else { s[a][b] };
        let mut vb = ub;
        let mut vw = t;
        for j in 0..N {
            let mut col = [0.0; N];
            let mut rw = 0.0;
            for m in 0..N {
                let smj = sym(m, j);
                for i in 0..N {
                    col[i] += kb[m][i] * smj;
                }
                rw += kw[m] * smj;
            }
            for i in 0..N {
                vb[j][i] -= 0.5 * col[i];
            }
            vw[j] -= 0.5 * rw;
        }
        // P+ = P- - (K V' + V K'): entry (i, j) of K V' and entry (j, i) of V K' are the same
        // products summed in the same order, so P+ comes out exactly symmetric.
        let mut cn = c;
        for j in 0..N {
            let mut kv = [0.0; N];
            let mut vk = [0.0; N];
            for m in 0..N {
                let (vjm, kjm) = (vb[m][j], kb[m][j]);
                for i in 0..N {
                    kv[i] += kb[m][i] * vjm;
                    vk[i] += vb[m][i] * kjm;
                }
            }
            for i in 0..N {
                cn[j][i] -= kv[i] + vk[i];
            }
        }
        let mut kv = [0.0; N];
        let mut vk = [0.0; N];
        let mut kvw = 0.0;
        for m in 0..N {
            for i in 0..N {
                kv[i] += kb[m][i] * vw[m];
                vk[i] += vb[m][i] * kw[m];
            }
            kvw += kw[m] * vw[m];
        }
        let mut vn = v;
        for i in 0..N {
            vn[i] -= kv[i] + vk[i];
        }
        let pwwn = pww - (kvw + kvw);
        // A NaN or an infinity anywhere makes the sum non-finite.
        let mut total = pwwn + dxw;
        for j in 0..N {
            for i in 0..N {
                total += cn[j][i];
            }
            total += vn[j] + dxb[j];
        }
        info.innovation.copy_from_slice(&e);
        info.nis = nis;
        if !total.is_finite() {
            info.rolled_back = true;
            self.store_p(&c, &v, pww);
            return xw;
        }
        for i in 0..N {
            self.x[i] += dxb[i];
        }
        self.x[N] += dxw;
        self.store_p(&cn, &vn, pwwn);
        self.info.p_repaired = self.repair_p();
        self.x[N]
    }

    /// P from its split form.
    #[inline(always)]
    fn store_p(&mut self, c: &[[f64; N]; N], v: &[f64; N], pww: f64) {
        for j in 0..N {
            for (i, cji) in c[j].iter().enumerate() {
                self.p[(i, j)] = *cji;
            }
            self.p[(j, N)] = v[j];
            self.p[(N, j)] = v[j];
        }
        self.p[(N, N)] = pww;
    }

    /// [`Core::run`] compiled for AVX2 (the same operations in the same order, no FMA: the
    /// same bits as the portable build, with more registers and wider moves).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn run_avx2(&mut self, z: &[f64]) -> f64 {
        self.run(z)
    }

    #[inline(always)]
    fn run(&mut self, z: &[f64]) -> f64 {
        let mut present = [true; N];
        let mut zv = SVector::<f64, N>::zeros();
        let mut missing = 0;
        for i in 0..N {
            if z[i].is_nan() {
                present[i] = false;
                missing += 1;
            } else {
                zv[i] = z[i];
            }
        }
        if missing == 0 && self.adapt.is_none() { self.plain(&zv) } else { self.general(&zv, &present, missing) }
    }

    /// The step in general: gyros missing, or adapting (Sage-Husa).
    #[inline(always)]
    fn general(&mut self, zv: &SVector<f64, N>, present: &[bool; N], missing: usize) -> f64 {
        let info = &mut self.info;
        info.start(missing);
        let (x_prev, p_prev) = (self.x, self.p);
        // Predict (A = I).
        let adaptive = self.adapt.is_some() && missing == 0;
        if let Some(a) = self.adapt.as_mut()
            && adaptive
        {
            a.advance();
            info.d = a.d;
            self.q = a.q_hat.unwrap_or(self.q);
            if let Some(qm) = a.q_mean {
                self.x += qm;
            }
        }
        self.p += self.q;
        if missing == N {
            info.update_skipped = true;
            info.innovation.iter_mut().for_each(|v| *v = 0.0);
            info.nis = 0.0;
            return self.x[N];
        }
        // Innovation.
        let mut e = SVector::<f64, N>::zeros();
        for i in 0..N {
            if present[i] {
                e[i] = zv[i] - self.x[i] - self.x[N];
            }
        }
        let e_raw = e;
        if let Some(a) = self.adapt.as_ref()
            && adaptive
            && let Some(rm) = a.r_mean
        {
            e -= rm;
        }
        let mut pht = Self::pht(&self.p, present);
        let mut hph = Self::hph(&pht);
        // Sage-Husa: the R estimate before the gain, and the innovation test.
        if adaptive && let Some(a) = self.adapt.as_mut() {
            if let Some((clipped, r)) = a.update_r_before(&e, &hph) {
                self.r = r;
                info.r_clipped = clipped;
            }
            let f = a.inflation(&e, &hph, &self.r);
            if f > 1.0 {
                // P- += (f - 1) Q: the process noise faded up (growth stays linear even
                // along the unobservable common-bias direction, which P * f would blow up).
                self.p += self.q * (f - 1.0);
                info.p_inflation = f;
                pht = Self::pht(&self.p, present);
                hph = Self::hph(&pht);
            }
        }
        let mut r_eff = self.r;
        if missing > 0 {
            for i in 0..N {
                if !present[i] {
                    for j in 0..N {
                        r_eff[(i, j)] = 0.0;
                        r_eff[(j, i)] = 0.0;
                    }
                    r_eff[(i, i)] = 1.0;
                }
            }
        }
        let s_mat = hph + r_eff;
        let Some(l) = cholesky(&s_mat) else {
            info.update_skipped = true;
            return self.x[N];
        };
        let mut kt = pht.transpose();
        cholesky_solve(&l, &mut kt);
        let k = kt.transpose();
        let mut se = SMatrix::<f64, N, 1>::from_column_slice(e.as_slice());
        cholesky_solve(&l, &mut se);
        info.nis = e.dot(&se.column(0));
        for i in 0..S {
            let mut acc = 0.0;
            for j in 0..N {
                acc += k[(i, j)] * e[j];
            }
            self.x[i] += acc;
        }
        // Joseph form P = (I - K H) P- (I - K H)' + K R K', with H = [I | 1] used for
        // structure: A = (I - K H) P- = P- - K (H P-), and A (I - K H)' + K R K'
        // = A - (A H' - K R) K', one product; P is symmetric, so only its upper triangle is
        // formed and mirrored.
        let a = self.p - mul_abt(&k, &pht);
        let kr = mul_ab(&k, &r_eff);
        let mut m = SMatrix::<f64, S, N>::zeros();
        for j in 0..N {
            for i in 0..S {
                m[(i, j)] = a[(i, j)] + a[(i, N)] - kr[(i, j)];
            }
        }
        let mut p = SMatrix::<f64, S, S>::zeros();
        for i in 0..S {
            for j in i..S {
                let mut acc = 0.0;
                for l in 0..N {
                    acc += m[(i, l)] * k[(j, l)];
                }
                let v = 0.5 * (a[(i, j)] + a[(j, i)]) - acc;
                p[(i, j)] = v;
                p[(j, i)] = v;
            }
        }
        self.p = p;
        let repaired = self.repair_p();
        let info = &mut self.info;
        info.p_repaired = repaired;
        for (d, v) in info.innovation.iter_mut().zip(e.iter()) {
            *d = *v;
        }
        if adaptive && let Some(a) = self.adapt.as_mut() {
            let (rc, qc) = a.update_after(zv, &e_raw, &self.x, &x_prev, &self.p, &p_prev, &k, &e, &mut self.r);
            info.r_clipped |= rc;
            info.q_clipped = qc;
        }
        // A NaN or an infinity anywhere makes the sum non-finite (one vectorised pass).
        if !(self.x.sum() + self.p.sum()).is_finite() {
            self.x = x_prev;
            self.p = p_prev + self.q;
            info.rolled_back = true;
        }
        self.x[N]
    }
}

impl<const N: usize, const S: usize> Engine for Core<N, S> {
    fn width(&self) -> usize {
        N
    }

    fn step(&mut self, z: &[f64]) -> f64 {
        match self.isa {
            // SAFETY: `isa` names only instruction sets this CPU has (detected at construction).
            #[cfg(target_arch = "x86_64")]
            crate::simd::Isa::Avx2 | crate::simd::Isa::Avx512 => unsafe { self.run_avx2(z) },
            crate::simd::Isa::Portable => self.run(z),
        }
    }

    fn reset(&mut self) {
        (self.x, self.p, self.q, self.r) = self.init;
        if let Some(a) = self.adapt.as_mut() {
            a.reset(&self.r, &self.q);
        }
        self.info = StepInfo { innovation: vec![0.0; N], p_inflation: 1.0, ..Default::default() };
    }

    fn info(&self) -> &StepInfo {
        &self.info
    }

    fn state(&self) -> (Vec<f64>, Vec<f64>) {
        let mut p = Vec::with_capacity(S * S);
        for i in 0..S {
            for j in 0..S {
                p.push(self.p[(i, j)]);
            }
        }
        (self.x.iter().copied().collect(), p)
    }

    fn r_now(&self) -> Vec<f64> {
        let mut r = Vec::with_capacity(N * N);
        for i in 0..N {
            for j in 0..N {
                r.push(self.r[(i, j)]);
            }
        }
        r
    }
}

/// `$f::<N, N + 1>(args)` for N = `$n` in 1..=[`MAX_GYROS`] (the sizes every fixed-size
/// filter is compiled for).
macro_rules! by_size {
    ($n:expr, $f:ident($($a:expr),*)) => {
        match $n {
            1 => $f::<1, 2>($($a),*), 2 => $f::<2, 3>($($a),*), 3 => $f::<3, 4>($($a),*),
            4 => $f::<4, 5>($($a),*), 5 => $f::<5, 6>($($a),*), 6 => $f::<6, 7>($($a),*),
            7 => $f::<7, 8>($($a),*), 8 => $f::<8, 9>($($a),*), 9 => $f::<9, 10>($($a),*),
            10 => $f::<10, 11>($($a),*), 11 => $f::<11, 12>($($a),*), 12 => $f::<12, 13>($($a),*),
            13 => $f::<13, 14>($($a),*), 14 => $f::<14, 15>($($a),*), 15 => $f::<15, 16>($($a),*),
            16 => $f::<16, 17>($($a),*),
            _ => unreachable!("KalmanModel::new allows 1..=MAX_GYROS gyros"),
        }
    };
}
pub(crate) use by_size;

/// Builds the fixed-size engine for the model's N.
pub(crate) fn engine(m: &KalmanModel, adapt: Option<SageHusaParams>) -> Box<dyn Engine> {
    fn boxed<const N: usize, const S: usize>(m: &KalmanModel, adapt: Option<SageHusaParams>) -> Box<dyn Engine> {
        Box::new(Core::<N, S>::new(m, adapt))
    }
    by_size!(m.n, boxed(m, adapt))
}

/// A fixed-size engine behind the [`Denoiser`] interface: checks each sample, and outputs
/// NaN until the first sample with a gyro present. Shared by [`ArrayKalman`] and
/// [`super::SageHusa`].
pub(crate) struct Running {
    pub(crate) engine: Box<dyn Engine>,
    /// `engine.width()`, asked once (not a second virtual call per step).
    width: usize,
    started: bool,
}

impl Running {
    pub(crate) fn new(engine: Box<dyn Engine>) -> Self {
        Self { width: engine.width(), engine, started: false }
    }
}

impl Denoiser for Running {
    fn width(&self) -> usize {
        self.width
    }

    fn step(&mut self, z: &[f64]) -> Result<f64, FilterError> {
        check_sample(z, self.width)?;
        self.started |= z.iter().any(|v| !v.is_nan());
        let y = self.engine.step(z);
        Ok(if self.started { y } else { f64::NAN })
    }

    fn reset(&mut self) {
        self.engine.reset();
        self.started = false;
    }
}

/// The array Kalman filter as a [`Denoiser`].
pub struct ArrayKalman(Running);

impl ArrayKalman {
    /// A filter with these matrices.
    pub fn new(model: &KalmanModel) -> Self {
        Self(Running::new(engine(model, None)))
    }

    /// What happened in the last step.
    pub fn info(&self) -> &StepInfo {
        self.0.engine.info()
    }

    /// The posterior state and covariance (row-major).
    pub fn state(&self) -> (Vec<f64>, Vec<f64>) {
        self.0.engine.state()
    }
}

impl Denoiser for ArrayKalman {
    fn width(&self) -> usize {
        self.0.width()
    }
    fn step(&mut self, z: &[f64]) -> Result<f64, FilterError> {
        self.0.step(z)
    }
    fn reset(&mut self) {
        self.0.reset()
    }
}

#[cfg(test)]
mod tests {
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

    fn model(n: usize) -> KalmanModel {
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
    fn every_build_gives_the_portable_bits() {
        let m = model(4);
        let mut portable = Core::<4, 5>::new(&m, None);
        portable.isa = crate::simd::Isa::Portable;
        for isa in crate::simd::available() {
            let mut a = Core::<4, 5>::new(&m, None);
            a.isa = isa;
            portable.reset();
            let mut s = crate::rng::Stream::new(5, 0, 0);
            for k in 0..5000 {
                let z: Vec<f64> = (0..4).map(|i| if (k + i) % 97 == 0 { f64::NAN } else { 0.1 * s.normal() }).collect();
                assert_eq!(a.step(&z).to_bits(), portable.step(&z).to_bits(), "{isa:?} step {k}");
            }
            assert_eq!(a.p, portable.p);
        }
    }

    /// The fast step (every gyro present, not adapting) is the general step's filter: the
    /// same output to round-off, over long runs and for every size.
    #[test]
    fn the_fast_step_is_the_general_one() {
        fn check<const N: usize, const S: usize>(seed: u64) {
            let m = model(N);
            let (mut fast, mut general) = (Core::<N, S>::new(&m, None), Core::<N, S>::new(&m, None));
            let mut s = crate::rng::Stream::new(seed, N as u32, 0);
            let present = [true; N];
            let mut worst = 0.0f64;
            for k in 0..20_000 {
                let w = 3.0 * (k as f64 * 0.01).sin();
                let z = SVector::<f64, N>::from_fn(|_, _| w + 0.05 * s.normal());
                let (a, b) = (fast.plain(&z), general.general(&z, &present, 0));
                worst = worst.max((a - b).abs());
                assert_eq!(fast.p, fast.p.transpose(), "N = {N}: P not symmetric at step {k}");
            }
            assert!(worst < 1e-12, "N = {N}: worst difference {worst:e} deg/s");
            let scale = general.p.abs().max();
            assert!((fast.p - general.p).abs().max() < 1e-9 * scale, "N = {N}: P differs");
            assert!((fast.info.nis - general.info.nis).abs() < 1e-9 * general.info.nis.max(1.0));
            assert_eq!(fast.info.innovation.len(), N);
        }
        check::<1, 2>(1);
        check::<2, 3>(2);
        check::<3, 4>(3);
        check::<4, 5>(4);
        check::<8, 9>(5);
        check::<16, 17>(6);
    }

    #[test]
    fn cholesky_solves() {
        let a = SMatrix::<f64, 3, 3>::from_row_slice(&[4.0, 2.0, 0.4, 2.0, 3.0, 0.5, 0.4, 0.5, 2.0]);
        let l = cholesky(&a).expect("SPD");
        let mut b = SMatrix::<f64, 3, 2>::from_row_slice(&[1.0, 0.0, 2.0, 1.0, 3.0, -1.0]);
        let b0 = b;
        cholesky_solve(&l, &mut b);
        assert!((a * b - b0).abs().max() < 1e-14);
        assert!(cholesky(&SMatrix::<f64, 2, 2>::from_row_slice(&[1.0, 2.0, 2.0, 1.0])).is_none());
    }

    #[test]
    fn a_constant_input_is_followed_and_missing_gyros_are_skipped() {
        let mut f = ArrayKalman::new(&model(4));
        let mut y = 0.0;
        for k in 0..2000 {
            let z = if k % 7 == 0 { [1.0, f64::NAN, 1.0, 1.0] } else { [1.0; 4] };
            y = f.step(&z).expect("ok");
        }
        // Within the share the bias random walks take of a common offset (unobservable, see
        // the module docs): here q_b / (q_b + q_w) is about 1%.
        assert!((y - 1.0).abs() < 1e-2, "{y}");
        let y2 = f.step(&[f64::NAN; 4]).expect("ok");
        assert!(f.info().update_skipped && y2.is_finite());
        f.reset();
        assert!(f.step(&[f64::NAN; 4]).expect("ok").is_nan());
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
