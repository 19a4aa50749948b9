//! The general step of the array Kalman filter (any gyros missing, the Sage-Husa hooks), the
//! engine trait every fixed-size filter is used through, and what a step reports.

use super::super::linalg::{cholesky, cholesky_solve, jacobi_eigen, mul_ab, mul_abt, rebuild, well_conditioned};
use super::super::sage_husa_adaptation::{Adaptive, SageHusaParams};
use super::model::KalmanModel;
use nalgebra::{SMatrix, SVector};

/// The plain filter tests P's definiteness every this many steps (the Joseph form keeps it
/// to round-off); Sage-Husa, whose adaptive steps can cost it more, tests every step.
const PD_CHECK_EVERY: u64 = 256;

/// What happened in the last step (for callers that watch the filter).
#[derive(Debug, Clone, PartialEq, Default)]
#[non_exhaustive]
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
    pub(crate) fn start(&mut self, missing: usize) {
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
    /// The posterior variance of the rate estimate, (deg/s)^2.
    fn rate_variance(&self) -> f64;
}

/// The filter for N gyros and S = N + 1 states.
pub(crate) struct Core<const N: usize, const S: usize> {
    pub(crate) x: SVector<f64, S>,
    pub(crate) p: SMatrix<f64, S, S>,
    pub(crate) q: SMatrix<f64, S, S>,
    pub(crate) r: SMatrix<f64, N, N>,
    pub(crate) init: (SVector<f64, S>, SMatrix<f64, S, S>, SMatrix<f64, S, S>, SMatrix<f64, N, N>),
    pub(crate) adapt: Option<Adaptive<N, S>>,
    pub(crate) info: StepInfo,
    steps: u64,
    /// The build of the step this CPU runs.
    pub(crate) isa: crate::simd::Isa,
}

impl<const N: usize, const S: usize> Core<N, S> {
    pub(crate) fn new(m: &KalmanModel, adapt: Option<SageHusaParams>) -> Self {
        let x = SVector::<f64, S>::from_column_slice(m.x0());
        let p = SMatrix::<f64, S, S>::from_row_slice(m.p0());
        let q = SMatrix::<f64, S, S>::from_row_slice(m.q());
        let r = SMatrix::<f64, N, N>::from_row_slice(m.r());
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

    /// H P H' for H = [I | 1] from P H' (S x N), the rows of missing gyros zeroed as
    /// their columns are in P H' (their measurement is not there: S is symmetric, and their
    /// pivot is the unit put in R's place).
    #[inline]
    pub(crate) fn hph(pht: &SMatrix<f64, S, N>, present: &[bool; N]) -> SMatrix<f64, N, N> {
        let mut out = SMatrix::<f64, N, N>::zeros();
        for j in 0..N {
            for i in 0..N {
                if present[i] {
                    out[(i, j)] = pht[(i, j)] + pht[(N, j)];
                }
            }
        }
        out
    }

    /// P H' with missing gyros' columns zeroed.
    #[inline]
    pub(crate) fn pht(p: &SMatrix<f64, S, S>, present: &[bool; N]) -> SMatrix<f64, S, N> {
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
    pub(crate) fn repair_p(&mut self) -> bool {
        self.steps = self.steps.wrapping_add(1);
        if (self.adapt.is_some() || self.steps.is_multiple_of(PD_CHECK_EVERY)) && !well_conditioned(&self.p) {
            let (l, v) = jacobi_eigen(&self.p);
            let top = l.iter().fold(0.0f64, |a, x| a.max(*x));
            self.p = rebuild(&l.map(|x| x.max(1e-10 * top)), &v);
            return true;
        }
        false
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
    pub(crate) fn general(&mut self, zv: &SVector<f64, N>, present: &[bool; N], missing: usize) -> f64 {
        let info = &mut self.info;
        info.start(missing);
        let (x_prev, p_prev) = (self.x, self.p);
        // Predict (A = I).
        let adaptive = self.adapt.is_some() && missing == 0;
        if let Some(a) = self.adapt.as_mut()
            && missing > 0
        {
            a.prev_pz = None;
        }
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
        let mut hph = Self::hph(&pht, present);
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
                hph = Self::hph(&pht, present);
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

    fn rate_variance(&self) -> f64 {
        self.p[(N, N)]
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

#[cfg(test)]
mod tests {
    use super::super::model::tests::model;
    use super::*;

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
}
