//! The first stage of the adaptive filters for large arrays (more than
//! [`super::MAX_FIXED`] gyros): the array Kalman filter in the limit its wide rate random walk
//! approaches, computed in O(N^2) a step instead of O(N^3).
//!
//! The adaptive filters' first stage gives the rate a random walk 1e6 times the fused noise
//! ([`KalmanModel::widened`]): the rate follows every sample. In the limit the rate carries no
//! prior from one step to the next, and the filter splits in two exactly:
//!
//! - the rate is the generalised least-squares fit of the sample given the biases,
//!   w = a'(z - b), a = R^-1 1 / (1' R^-1 1) (the optimal weights), with variance
//!   s / (1' R^-1 1) + a' P_b a (the noise's part and the bias estimate's part are
//!   uncorrelated: a' R M = 0);
//! - the biases are a Kalman filter of their own (random walk Q_b) that sees the sample
//!   through its differential information only, M = R^-1 - R^-1 1 1' R^-1 / (1' R^-1 1) (the
//!   rate eliminated; M 1 = 0), information M / s and information vector M z / s per step.
//!
//! In the basis b = T beta with T' M T = Lambda and T^-1 Q_b T^-T = I (T = Q_b^(1/2) U, U the
//! eigenvectors of Q_b^(1/2) M Q_b^(1/2)), predict and update are both diagonal: each
//! coordinate is a scalar filter, p <- p + 1, then p <- 1 / (1/p + lambda / s),
//! beta <- beta + p lambda / s (zeta - beta) with zeta = T^-1 z. The one O(N^2) operation per
//! step is zeta = T^-1 z. The prior of the biases is taken diagonal in that basis (the model's
//! P0_b, 1% of each gyro's R, by its diagonal there): the one approximation, and it is gone
//! once the biases have been learnt. A gyro with no rate random walk gets 1e-9 of the mean
//! Q_b (1e-12 of the mean R when no gyro has any) so that T exists.
//!
//! The differential R scale s of the default Sage-Husa filter scales Lambda by 1/s (its
//! estimate is [`super::dynamic`]'s, the same as the fixed-size filter's). With gyros missing
//! the rate is the fit of the present ones (their weights and variance computed once per set of
//! gyros missing) and the biases are predicted without an update: a valid filter that leaves
//! out what the present gyros would tell about the biases for that stretch, so that its
//! covariance stays diagonal; the estimate of the biases goes on from where it was.

use super::super::linalg::{cholesky_in_place, solve_column};
use super::super::sage_husa_adaptation::SageHusaParams;
use super::core::{Engine, StepInfo};
use super::dynamic::Scale;
use super::model::KalmanModel;
use nalgebra::DMatrix;

/// The weights and variances of one set of present gyros.
#[derive(Clone)]
struct Subset {
    /// Bit i: gyro i present.
    pattern: u64,
    /// The optimal weights of the present gyros (0 for the missing ones).
    a: Vec<f64>,
    /// T' a: the biases' part of the rate's variance is sum_i u_i^2 p_i.
    u: Vec<f64>,
    /// 1 / (1' R_PP^-1 1): the noise's part of the rate's variance at s = 1.
    var: f64,
}

/// The engine (see the module docs).
#[derive(Clone)]
pub(crate) struct Diffuse {
    n: usize,
    r0: Vec<f64>,
    r: Vec<f64>,
    /// T (row-major) and T^-1 by columns (column j at j n: zeta = T^-1 z is a sum of columns,
    /// whose lanes run side by side).
    t: Vec<f64>,
    tinv_cols: Vec<f64>,
    lambda: Vec<f64>,
    /// The prior, and the state: beta and its diagonal covariance p.
    init: (Vec<f64>, Vec<f64>),
    beta: Vec<f64>,
    p: Vec<f64>,
    all: Subset,
    cur: Subset,
    adapt: Option<Scale>,
    info: StepInfo,
    w: f64,
    var: f64,
    zeta: Vec<f64>,
    scratch: Vec<f64>,
}

impl Diffuse {
    /// The engine for `m`'s R, Q_b and bias prior (the rate's random walk is taken as
    /// unbounded; see the module docs), adapting R's scale when `adapt` (the differential form).
    pub(crate) fn new(m: &KalmanModel, adapt: Option<&SageHusaParams>) -> Self {
        let n = m.gyros();
        let s = n + 1;
        let r = DMatrix::from_row_slice(n, n, m.r());
        let mut qb = DMatrix::from_fn(n, n, |i, j| m.q()[i * s + j]);
        let mean_q = qb.trace() / n as f64;
        let floor = if mean_q > 0.0 { 1e-9 * mean_q } else { 1e-12 * r.trace() / n as f64 };
        for i in 0..n {
            qb[(i, i)] = qb[(i, i)].max(floor);
        }
        let rinv = r.clone().cholesky().map_or_else(|| DMatrix::identity(n, n), |c| c.inverse());
        let ones = nalgebra::DVector::from_element(n, 1.0);
        let ri1 = &rinv * &ones;
        let c = ones.dot(&ri1);
        let info = &rinv - &ri1 * ri1.transpose() / c;
        // Q_b^(1/2) (symmetric), then U.
        let qe = qb.symmetric_eigen();
        let sq = &qe.eigenvectors
            * DMatrix::from_diagonal(&qe.eigenvalues.map(|v| v.max(floor).sqrt()))
            * qe.eigenvectors.transpose();
        let sq_inv = &qe.eigenvectors
            * DMatrix::from_diagonal(&qe.eigenvalues.map(|v| 1.0 / v.max(floor).sqrt()))
            * qe.eigenvectors.transpose();
        let b = &sq * &info * &sq;
        let be = ((&b + b.transpose()) * 0.5).symmetric_eigen();
        let t = &sq * &be.eigenvectors;
        let tinv = be.eigenvectors.transpose() * &sq_inv;
        let lambda: Vec<f64> = be.eigenvalues.iter().map(|v| v.max(0.0)).collect();
        let row_major = |x: &DMatrix<f64>| (0..n * n).map(|k| x[(k / n, k % n)]).collect::<Vec<f64>>();
        let (t, tinv) = (row_major(&t), row_major(&tinv));
        // The prior: beta0 = T^-1 b0, p0 = diag(T^-1 P0_b T^-T).
        let (x0, p0) = (m.x0(), m.p0());
        let beta0: Vec<f64> = (0..n).map(|i| (0..n).map(|j| tinv[i * n + j] * x0[j]).sum()).collect();
        let pdiag: Vec<f64> = (0..n)
            .map(|i| {
                let mut acc = 0.0;
                for j in 0..n {
                    for k in 0..n {
                        acc += tinv[i * n + j] * p0[j * s + k] * tinv[i * n + k];
                    }
                }
                acc
            })
            .collect();
        let mut f = Self {
            n,
            r0: m.r().to_vec(),
            r: m.r().to_vec(),
            t,
            tinv_cols: (0..n * n).map(|k| tinv[(k % n) * n + k / n]).collect(),
            lambda,
            init: (beta0.clone(), pdiag.clone()),
            beta: beta0,
            p: pdiag,
            all: Subset { pattern: 0, a: Vec::new(), u: Vec::new(), var: 0.0 },
            cur: Subset { pattern: 0, a: Vec::new(), u: Vec::new(), var: 0.0 },
            adapt: adapt.map(|a| Scale::new(a, m.r(), n)),
            info: StepInfo { innovation: vec![0.0; n], p_inflation: 1.0, ..Default::default() },
            w: x0[n],
            var: p0[s * s - 1],
            zeta: vec![0.0; n],
            scratch: vec![0.0; n * n],
        };
        let full = if n >= 64 { u64::MAX } else { (1u64 << n) - 1 };
        f.all = f.subset(full).unwrap_or_else(|| f.uniform(full));
        f.cur = f.all.clone();
        f
    }

    /// Equal weights (when R_PP does not factor: it always does for a checked model).
    fn uniform(&self, pattern: u64) -> Subset {
        let n = self.n;
        let k = pattern.count_ones().max(1) as f64;
        let a: Vec<f64> = (0..n).map(|i| if pattern >> i & 1 == 1 { 1.0 / k } else { 0.0 }).collect();
        let var = (0..n * n).map(|q| a[q / n] * self.r0[q] * a[q % n]).sum();
        let u = self.t_transpose_times(&a);
        Subset { pattern, a, u, var }
    }

    /// T' a.
    fn t_transpose_times(&self, a: &[f64]) -> Vec<f64> {
        let n = self.n;
        (0..n).map(|i| (0..n).map(|j| self.t[j * n + i] * a[j]).sum()).collect()
    }

    /// The optimal weights and variances of the gyros in `pattern` (None if R_PP does not
    /// factor).
    fn subset(&mut self, pattern: u64) -> Option<Subset> {
        let n = self.n;
        let idx: Vec<usize> = (0..n).filter(|i| pattern >> i & 1 == 1).collect();
        let k = idx.len();
        let l = &mut self.scratch[..k * k];
        for (a, &i) in idx.iter().enumerate() {
            for (b, &j) in idx.iter().enumerate() {
                l[a * k + b] = self.r0[i * n + j];
            }
        }
        if !cholesky_in_place(l, k) {
            return None;
        }
        // R_PP^-1 1.
        let mut y = vec![1.0; k];
        solve_column(l, k, &mut y, 1, 0);
        let c: f64 = y.iter().sum();
        let mut a = vec![0.0; n];
        for (&i, v) in idx.iter().zip(&y) {
            a[i] = v / c;
        }
        let u = self.t_transpose_times(&a);
        Some(Subset { pattern, a, u, var: 1.0 / c })
    }

    fn run(&mut self, z: &[f64]) -> f64 {
        let n = self.n;
        let mut pattern = 0u64;
        for (i, v) in z.iter().enumerate() {
            if !v.is_nan() {
                pattern |= 1 << i;
            }
        }
        let missing = n - pattern.count_ones() as usize;
        self.info.start(missing);
        // Predict: p + 1 in the basis where Q_b is I.
        self.p.iter_mut().for_each(|p| *p += 1.0);
        if missing == n {
            self.info.update_skipped = true;
            self.info.innovation.iter_mut().for_each(|v| *v = 0.0);
            self.info.nis = 0.0;
            if let Some(a) = self.adapt.as_mut() {
                a.have_prev = false;
            }
            return self.w;
        }
        let scale = self.adapt.as_ref().map_or(1.0, |a| a.scale);
        if missing == 0 {
            if let Some(a) = self.adapt.as_mut() {
                a.advance();
                self.info.d = a.d;
            }
            // zeta = T^-1 z; the scalar updates; the differential NIS.
            self.zeta.iter_mut().for_each(|v| *v = 0.0);
            for (col, zj) in self.tinv_cols.chunks_exact(n).zip(z) {
                for (v, t) in self.zeta.iter_mut().zip(col) {
                    *v += t * zj;
                }
            }
            let mut nis = 0.0;
            for i in 0..n {
                let lam = self.lambda[i] / scale;
                if lam > 0.0 {
                    let e = self.zeta[i] - self.beta[i];
                    nis += e * e / (self.p[i] + 1.0 / lam);
                    let p = 1.0 / (1.0 / self.p[i] + lam);
                    self.p[i] = p;
                    self.beta[i] += p * lam * e;
                }
            }
            self.info.nis = nis;
            if self.cur.pattern != self.all.pattern {
                self.cur = self.all.clone();
            }
        } else {
            if let Some(a) = self.adapt.as_mut() {
                a.have_prev = false;
            }
            if self.cur.pattern != pattern {
                self.cur = self.subset(pattern).unwrap_or_else(|| self.uniform(pattern));
            }
        }
        // The rate: a'(z - T beta) = a'z - u'beta; its variance s var + sum u_i^2 p_i.
        let sub = &self.cur;
        let az: f64 = sub.a.iter().zip(z).filter(|(a, _)| **a != 0.0).map(|(a, v)| a * v).sum();
        let ub: f64 = sub.u.iter().zip(&self.beta).map(|(u, b)| u * b).sum();
        let bias_var: f64 = sub.u.iter().zip(&self.p).map(|(u, p)| u * u * p).sum();
        let w = az - ub;
        if !(w.is_finite() && bias_var.is_finite()) {
            self.info.rolled_back = true;
            return self.w;
        }
        self.w = w;
        self.var = scale * sub.var + bias_var;
        if missing == 0
            && let Some(a) = self.adapt.as_mut()
        {
            self.info.r_clipped = a.update(z, &mut self.r);
        }
        w
    }
}

impl Engine for Diffuse {
    fn width(&self) -> usize {
        self.n
    }

    fn step(&mut self, z: &[f64]) -> f64 {
        self.run(z)
    }

    fn reset(&mut self) {
        self.beta.clone_from(&self.init.0);
        self.p.clone_from(&self.init.1);
        self.r.clone_from(&self.r0);
        if let Some(a) = self.adapt.as_mut() {
            a.reset();
        }
        self.cur = self.all.clone();
        self.w = 0.0;
        self.var = 0.0;
        self.info = StepInfo { innovation: vec![0.0; self.n], p_inflation: 1.0, ..Default::default() };
    }

    /// The step's flags, the NIS of the differential part (chi-squared with N - 1 degrees of
    /// freedom) and the fading weight. The innovation vector is left at zero: forming it would
    /// double the step's cost, and this engine runs only inside the adaptive filters, whose
    /// first stage's report nobody reads (`ArrayKalman` and `SageHusa` run the other engines).
    fn info(&self) -> &StepInfo {
        &self.info
    }

    /// [b, w] and their covariance: P_b = T diag(p) T', cov(b, w) = -P_b a, and the rate's
    /// variance (the last step's set of gyros).
    fn state(&self) -> (Vec<f64>, Vec<f64>) {
        let (n, s) = (self.n, self.n + 1);
        let mut x: Vec<f64> =
            (0..n).map(|i| self.t[i * n..(i + 1) * n].iter().zip(&self.beta).map(|(t, b)| t * b).sum()).collect();
        x.push(self.w);
        let mut p = vec![0.0; s * s];
        for i in 0..n {
            for j in 0..n {
                p[i * s + j] = (0..n).map(|k| self.t[i * n + k] * self.p[k] * self.t[j * n + k]).sum();
            }
        }
        for i in 0..n {
            let c: f64 = -(0..n).map(|j| p[i * s + j] * self.cur.a[j]).sum::<f64>();
            p[i * s + n] = c;
            p[n * s + i] = c;
        }
        p[s * s - 1] = self.var;
        (x, p)
    }

    fn rate_variance(&self) -> f64 {
        self.var
    }

    fn r_now(&self) -> Vec<f64> {
        self.r.clone()
    }
}

#[cfg(test)]
mod tests {
    use super::super::core::Core;
    use super::super::model::tests::model;
    use super::*;

    /// At N = 16 the diffuse engine gives the fixed-size wide first stage's rate: the same
    /// filter in the limit of its rate random walk, with the biases' prior taken diagonal.
    /// Once the biases are learnt the two agree to far under the noise.
    #[test]
    fn is_the_wide_first_stage_in_its_limit() {
        let wide = model(16).widened().expect("valid");
        let mut fixed = Core::<16, 17>::new(&wide, None);
        let mut diffuse = Diffuse::new(&wide, None);
        let mut s = crate::rng::Stream::new(3, 0, 0);
        let (mut worst, mut noise) = (0.0f64, 0.0f64);
        for k in 0..40_000 {
            let w = 30.0 * (0.01 * k as f64).sin();
            let z: Vec<f64> = (0..16).map(|i| w + 0.05 * i as f64 + 0.1 * s.normal()).collect();
            let (a, b) = (fixed.step(&z), diffuse.step(&z));
            if k > 20_000 {
                worst = worst.max((a - b).abs());
                noise = noise.max((a - w).abs());
                let (va, vb) = (fixed.rate_variance(), diffuse.rate_variance());
                assert!((va - vb).abs() < 1e-3 * va, "step {k}: {va} vs {vb}");
            }
        }
        assert!(worst < 1e-3 * noise, "{worst} vs noise {noise}");
    }
}
