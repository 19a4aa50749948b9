//! The array Kalman filter for arrays larger than the fixed-size builds (17..=[`MAX_GYROS`]
//! gyros): the same filter as [`super::Core`]'s general step, on buffers of run-time size
//! allocated once, with a steady-state form that makes a large array cheap.
//!
//! The step costs O(N^3) (S = H P- H' + R factored, K = P- H' S^-1, the Joseph form): about
//! 1e5 multiply-adds at N = 32. With A = I and a fixed Q and R the gain converges: H P H'
//! settles, while P itself keeps growing along the one direction no measurement sees,
//! d = [1 .. 1, -1] (a common offset of every bias taken out of the rate), by the same amount
//! c d d' every step (and along each missing gyro's bias, which no measurement sees either).
//! So once the gain has stopped changing (over [`SETTLED_WINDOWS`] windows of
//! [`WINDOW`] steps in a row with the same gyros present and nothing adapting, its change over
//! the window within its round-off, see [`SETTLED`]) the filter freezes it: each step is then X += K e, O(N^2),
//! and P is P_f + k G after k frozen steps (G: P's change over the step before the freeze,
//! projected on those unseen directions; the rest of the change is round-off). A gyro that goes missing or comes
//! back, or a reset, ends the frozen stretch: P is made up from P_f and the count and the full
//! step runs again until the gain settles for the new set of gyros. The frozen steps equal the
//! full ones to the gain's round-off (tested over 1e5 steps).
//!
//! Adaptation: the differential R scale of the default Sage-Husa filter (R = s R0, s from the
//! gyros' differences changed over one step, see [`super::super::RUpdate::DifferentialScale`]);
//! its R changes every step, so it runs the full step throughout. The paper's other forms
//! (full-matrix R estimates, Q adaptation, the noise means, the innovation test) are
//! compiled for up to 16 gyros only.

use super::super::MAX_GYROS;
use super::super::linalg::{cholesky_in_place, cholesky_in_place_above, psd_projection, quadratic_form, solve_rows};
use super::super::sage_husa_adaptation::{Adapt, RUpdate, SageHusaParams};
use super::core::{Engine, StepInfo};
use super::model::KalmanModel;

/// The relative change of the gain over a window under which it counts as settled (or twice
/// its largest step-to-step change in the window, when round-off makes that larger: with the
/// adaptive filters' wide first stage S's condition number is about 1e6 N and the gain
/// jitters by 1e-9 of itself from one step to the next without going anywhere).
pub(crate) const SETTLED: f64 = 1e-12;
/// Full steps in a window.
pub(crate) const WINDOW: u32 = 256;
/// Settled windows in a row before the gain is frozen.
pub(crate) const SETTLED_WINDOWS: u32 = 2;
/// P's definiteness is tested every this many full steps (as [`super::Core`] does).
const PD_CHECK_EVERY: u64 = 256;

/// Whether the dynamic engine runs these adaptation parameters (None: the plain filter).
pub(crate) fn supports(adapt: Option<&SageHusaParams>) -> bool {
    adapt.is_none_or(|a| {
        a.r_update == RUpdate::DifferentialScale && a.adapt == Adapt::R && a.gamma.is_none() && !a.estimate_means
    })
}

/// The differential R scale (the default Sage-Husa form) for run-time N.
#[derive(Clone)]
pub(crate) struct Scale {
    b: f64,
    bpow: f64,
    pub(super) d: f64,
    d_floor: f64,
    start_offset: u64,
    bounds: (f64, f64),
    pub(super) scale: f64,
    r0: Vec<f64>,
    /// tr(P R0 P), P = I - 1 1'/N.
    r0_diff: f64,
    /// The last sample with its mean removed, and whether it is there.
    prev: Vec<f64>,
    pub(super) have_prev: bool,
}

impl Scale {
    pub(crate) fn new(p: &SageHusaParams, r0: &[f64], n: usize) -> Self {
        let r0_diff = (0..n).map(|i| r0[i * n + i]).sum::<f64>() - r0.iter().sum::<f64>() / n as f64;
        let mut s = Self {
            b: p.b,
            bpow: 1.0,
            d: 1.0,
            d_floor: p.d_floor,
            start_offset: p.start_offset,
            bounds: p.r_bounds,
            scale: 1.0,
            r0: r0.to_vec(),
            r0_diff,
            prev: vec![0.0; n],
            have_prev: false,
        };
        s.reset();
        s
    }

    pub(crate) fn reset(&mut self) {
        self.bpow = self.b.powf(self.start_offset as f64);
        self.d = 1.0;
        self.scale = 1.0;
        self.have_prev = false;
    }

    /// d_k for the next step (as the fixed-size adaptation's `advance`).
    pub(super) fn advance(&mut self) {
        self.bpow *= self.b;
        self.d = ((1.0 - self.b) / (1.0 - self.bpow)).clamp(self.d_floor, 1.0);
    }

    /// The scale from this sample's differential change; R set to s R0. Whether s was clipped.
    pub(super) fn update(&mut self, z: &[f64], r: &mut [f64]) -> bool {
        let clipped = self.observe(z);
        for (o, v) in r.iter_mut().zip(&self.r0) {
            *o = v * self.scale;
        }
        clipped
    }

    /// The scale from this sample's differential change (every gyro present). Whether it was
    /// clipped.
    fn observe(&mut self, z: &[f64]) -> bool {
        let n = z.len();
        if n < 2 || self.r0_diff <= 0.0 {
            return false;
        }
        let mean = z.iter().sum::<f64>() / n as f64;
        let mut clipped = false;
        if self.have_prev {
            let ss: f64 = z.iter().zip(&self.prev).map(|(v, p)| (v - mean - p).powi(2)).sum();
            let sample = ss / (2.0 * self.r0_diff);
            let raw = self.scale * (1.0 - self.d) + sample * self.d;
            let s = raw.clamp(self.bounds.0, self.bounds.1);
            clipped = s != raw;
            self.scale = s;
        }
        for (p, v) in self.prev.iter_mut().zip(z) {
            *p = v - mean;
        }
        self.have_prev = true;
        clipped
    }

    /// One array sample: the scale updated when every gyro is present (the fading weight
    /// advanced), the chain of differences broken when one is missing. The scale.
    pub(crate) fn step(&mut self, z: &[f64]) -> f64 {
        if z.iter().any(|v| v.is_nan()) {
            self.have_prev = false;
        } else {
            self.advance();
            self.observe(z);
        }
        self.scale
    }
}

/// A frozen stretch: P at its start, its growth per step (along the unseen directions), the
/// steps since.
#[derive(Clone)]
struct Frozen {
    p: Vec<f64>,
    g: Vec<f64>,
    steps: u64,
}

/// The engine for N gyros and S = N + 1 states of run-time size (row-major buffers).
#[derive(Clone)]
pub(crate) struct Dyn {
    n: usize,
    s: usize,
    x: Vec<f64>,
    p: Vec<f64>,
    q: Vec<f64>,
    r: Vec<f64>,
    init: (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>),
    adapt: Option<Scale>,
    info: StepInfo,
    steps: u64,
    /// Which gyros were present in the last full step (bit i: gyro i), and how many steps in
    /// a row the gain has been settled with them.
    pattern: u64,
    calm: u32,
    /// Steps into the current window, the largest step-to-step change of the gain in it, and
    /// the gain at its start.
    window: u32,
    jitter: f64,
    ksnap: Vec<f64>,
    frozen: Option<Frozen>,
    // Scratch, sized once. `pht` is P H' (S x N), `htp` its transpose, `kt` the gain
    // transposed (N x S), `sm` S's Cholesky factor (kept: the frozen steps use it for the
    // NIS), `kprev` the last gain, `a` (I - K H) P-, `m` A H' - K R, `pprev` the last posterior.
    pht: Vec<f64>,
    htp: Vec<f64>,
    kt: Vec<f64>,
    kprev: Vec<f64>,
    sm: Vec<f64>,
    reff: Vec<f64>,
    e: Vec<f64>,
    tmp: Vec<f64>,
    tmp_s: Vec<f64>,
    a: Vec<f64>,
    m: Vec<f64>,
    pprev: Vec<f64>,
    backup: (Vec<f64>, Vec<f64>),
    present: Vec<bool>,
}

impl Dyn {
    /// The engine of `m` (N up to [`MAX_GYROS`]); `adapt` must be one [`supports`] accepts.
    pub(crate) fn new(m: &KalmanModel, adapt: Option<&SageHusaParams>) -> Self {
        let (n, s) = (m.gyros(), m.gyros() + 1);
        debug_assert!(n <= MAX_GYROS && supports(adapt));
        let (x, p, q, r) = (m.x0().to_vec(), m.p0().to_vec(), m.q().to_vec(), m.r().to_vec());
        let adapt = adapt.map(|a| Scale::new(a, &r, n));
        Self {
            n,
            s,
            init: (x.clone(), p.clone(), q.clone(), r.clone()),
            x,
            p,
            q,
            r,
            adapt,
            info: StepInfo { innovation: vec![0.0; n], p_inflation: 1.0, ..Default::default() },
            steps: 0,
            pattern: 0,
            calm: 0,
            window: 0,
            jitter: 0.0,
            ksnap: vec![0.0; n * s],
            frozen: None,
            pht: vec![0.0; s * n],
            htp: vec![0.0; n * s],
            kt: vec![0.0; n * s],
            kprev: vec![0.0; n * s],
            sm: vec![0.0; n * n],
            reff: vec![0.0; n * n],
            e: vec![0.0; n],
            tmp: vec![0.0; n],
            tmp_s: vec![0.0; s],
            a: vec![0.0; s * s],
            m: vec![0.0; s * n],
            pprev: vec![0.0; s * s],
            backup: (vec![0.0; s], vec![0.0; s * s]),
            present: vec![false; n],
        }
    }

    /// P after a frozen stretch: P_f + k G.
    fn thawed(f: &Frozen, out: &mut [f64]) {
        let k = f.steps as f64;
        for ((o, p), g) in out.iter_mut().zip(&f.p).zip(&f.g) {
            *o = p + k * g;
        }
    }

    /// Ends a frozen stretch: P made up.
    fn thaw(&mut self) {
        if let Some(f) = self.frozen.take() {
            let mut p = std::mem::take(&mut self.p);
            Self::thawed(&f, &mut p);
            self.p = p;
            self.calm = 0;
        }
    }

    /// e = z - b - w for the present gyros (0 for the missing ones).
    fn innovation(&mut self, z: &[f64]) {
        let xw = self.x[self.n];
        for (((e, z), x), p) in self.e.iter_mut().zip(z).zip(&self.x).zip(&self.present) {
            *e = if *p { z - x - xw } else { 0.0 };
        }
    }

    /// The frozen step: X += K e with the gain and factor of the last full step.
    fn frozen_step(&mut self, z: &[f64]) -> f64 {
        let (n, s) = (self.n, self.s);
        self.innovation(z);
        self.backup.0.copy_from_slice(&self.x);
        for j in 0..n {
            let ej = self.e[j];
            for (x, k) in self.x.iter_mut().zip(&self.kt[j * s..(j + 1) * s]) {
                *x += k * ej;
            }
        }
        if !self.x.iter().sum::<f64>().is_finite() {
            self.x.copy_from_slice(&self.backup.0);
            self.info.rolled_back = true;
            return self.x[n];
        }
        let info = &mut self.info;
        info.nis = quadratic_form(&self.sm, n, &self.e, &mut self.tmp);
        info.innovation.copy_from_slice(&self.e);
        if let Some(f) = self.frozen.as_mut() {
            f.steps += 1;
        }
        self.x[n]
    }

    /// Whether P factors with every pivot above 1e-11 of its largest diagonal element (as
    /// the fixed-size `well_conditioned`), using `a` as scratch.
    fn well_conditioned(&mut self) -> bool {
        let s = self.s;
        let top = (0..s).fold(0.0f64, |m, i| m.max(self.p[i * s + i]));
        self.a.copy_from_slice(&self.p);
        cholesky_in_place_above(&mut self.a, s, 1e-11 * top)
    }

    /// The full step (any gyros missing; the R scale adapting).
    fn full_step(&mut self, z: &[f64], missing: usize) -> f64 {
        let (n, s) = (self.n, self.s);
        self.info.start(missing);
        self.backup.0.copy_from_slice(&self.x);
        self.backup.1.copy_from_slice(&self.p);
        let adaptive = self.adapt.is_some() && missing == 0;
        if let Some(a) = self.adapt.as_mut() {
            if missing > 0 {
                a.have_prev = false;
            } else {
                a.advance();
                self.info.d = a.d;
            }
        }
        for (p, q) in self.p.iter_mut().zip(&self.q) {
            *p += q;
        }
        if missing == n {
            self.info.update_skipped = true;
            self.info.innovation.iter_mut().for_each(|v| *v = 0.0);
            self.info.nis = 0.0;
            return self.x[n];
        }
        self.innovation(z);
        // P H' (missing gyros' columns zero), its transpose, and S = H P H' + R_eff (missing
        // gyros decoupled with a unit pivot).
        for a in 0..s {
            for j in 0..n {
                let v = if self.present[j] { self.p[a * s + j] + self.p[a * s + n] } else { 0.0 };
                self.pht[a * n + j] = v;
                self.htp[j * s + a] = v;
            }
        }
        for i in 0..n {
            for j in 0..n {
                let both = self.present[i] && self.present[j];
                self.reff[i * n + j] = if both {
                    self.r[i * n + j]
                } else if i == j {
                    1.0
                } else {
                    0.0
                };
                let hph = if self.present[i] { self.pht[i * n + j] + self.pht[n * n + j] } else { 0.0 };
                self.sm[i * n + j] = hph + self.reff[i * n + j];
            }
        }
        if !cholesky_in_place(&mut self.sm, n) {
            self.info.update_skipped = true;
            return self.x[n];
        }
        // K' = S^-1 (P H')'.
        self.kt.copy_from_slice(&self.htp);
        solve_rows(&self.sm, n, &mut self.kt, s);
        self.info.nis = quadratic_form(&self.sm, n, &self.e, &mut self.tmp);
        for j in 0..n {
            let ej = self.e[j];
            for (x, k) in self.x.iter_mut().zip(&self.kt[j * s..(j + 1) * s]) {
                *x += k * ej;
            }
        }
        // Joseph form, as the fixed-size step: A = P- - K (H P-), M = A H' - K R_eff,
        // P = sym(A) - M K' (upper triangle, mirrored). Each loop runs along whole rows.
        self.a.copy_from_slice(&self.p);
        for i in 0..s {
            let row = &mut self.a[i * s..(i + 1) * s];
            for (j, h) in self.htp.chunks_exact(s).enumerate() {
                let kij = self.kt[j * s + i];
                for (v, h) in row.iter_mut().zip(h) {
                    *v -= kij * h;
                }
            }
        }
        for i in 0..s {
            let (ai, ain) = (&self.a[i * s..i * s + n], self.a[i * s + n]);
            let mi = &mut self.m[i * n..(i + 1) * n];
            for (v, a) in mi.iter_mut().zip(ai) {
                *v = a + ain;
            }
            for (l, rl) in self.reff.chunks_exact(n).enumerate() {
                let kil = self.kt[l * s + i];
                for (v, r) in mi.iter_mut().zip(rl) {
                    *v -= kil * r;
                }
            }
        }
        self.pprev.copy_from_slice(&self.backup.1);
        for i in 0..s {
            let acc = &mut self.tmp_s[i..];
            acc.iter_mut().for_each(|v| *v = 0.0);
            for (l, kl) in self.kt.chunks_exact(s).enumerate() {
                let mil = self.m[i * n + l];
                for (v, k) in acc.iter_mut().zip(&kl[i..]) {
                    *v += mil * k;
                }
            }
            for (j, acc) in (i..s).zip(acc.iter()) {
                let v = 0.5 * (self.a[i * s + j] + self.a[j * s + i]) - acc;
                self.p[i * s + j] = v;
                self.p[j * s + i] = v;
            }
        }
        self.steps = self.steps.wrapping_add(1);
        if (adaptive || self.steps.is_multiple_of(PD_CHECK_EVERY)) && !self.well_conditioned() {
            self.p = psd_projection(&self.p, s, 1e-10);
            self.info.p_repaired = true;
        }
        self.info.innovation.copy_from_slice(&self.e);
        if adaptive && let Some(a) = self.adapt.as_mut() {
            self.info.r_clipped = a.update(z, &mut self.r);
        }
        if !(self.x.iter().sum::<f64>() + self.p.iter().sum::<f64>()).is_finite() {
            self.x.copy_from_slice(&self.backup.0);
            for ((p, b), q) in self.p.iter_mut().zip(&self.backup.1).zip(&self.q) {
                *p = b + q;
            }
            self.info.rolled_back = true;
        }
        self.x[n]
    }

    /// After a full step with nothing adapting: whether the gain has settled, and the freeze.
    fn watch_gain(&mut self, pattern: u64) {
        let top = self.kt.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let change = self.kt.iter().zip(&self.kprev).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        self.kprev.copy_from_slice(&self.kt);
        let eligible = self.adapt.is_none()
            && !(self.info.update_skipped || self.info.rolled_back || self.info.p_repaired)
            && pattern == self.pattern;
        self.pattern = pattern;
        if !eligible {
            self.calm = 0;
            self.window = 0;
            self.jitter = 0.0;
            self.ksnap.copy_from_slice(&self.kt);
            return;
        }
        self.jitter = self.jitter.max(change);
        self.window += 1;
        if self.window < WINDOW {
            return;
        }
        // The gain's change over the window against its step-to-step round-off: a gain still
        // converging moves WINDOW times its step over a window, round-off does not add up.
        let drift = self.kt.iter().zip(&self.ksnap).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        let settled = drift <= (SETTLED * top).max(2.0 * self.jitter);
        self.calm = if settled { self.calm + 1 } else { 0 };
        self.window = 0;
        self.jitter = 0.0;
        self.ksnap.copy_from_slice(&self.kt);
        if self.calm >= SETTLED_WINDOWS {
            let g = self.growth();
            self.frozen = Some(Frozen { p: self.p.clone(), g, steps: 0 });
        }
    }

    /// P's change over the last step projected on the directions no present gyro sees
    /// (G = Π ΔP Π): the common offset d (with the missing gyros' entries taken out) and each
    /// missing gyro's bias. What remains of ΔP is round-off.
    fn growth(&self) -> Vec<f64> {
        let (n, s) = (self.n, self.s);
        // u: d without the missing gyros' entries, normalised; Π = u u' + Σ e_i e_i'.
        let mut u = vec![0.0; s];
        for (i, v) in u.iter_mut().enumerate() {
            *v = if i == n {
                -1.0
            } else if self.present[i] {
                1.0
            } else {
                0.0
            };
        }
        let norm = u.iter().map(|v| v * v).sum::<f64>().sqrt();
        u.iter_mut().for_each(|v| *v /= norm);
        let project = |m: &[f64], out: &mut [f64]| {
            // out = Π m (m symmetric, row-major).
            for j in 0..s {
                let ud: f64 = (0..s).map(|k| u[k] * m[k * s + j]).sum();
                for i in 0..s {
                    let missing = i < n && !self.present[i];
                    out[i * s + j] = u[i] * ud + if missing { m[i * s + j] } else { 0.0 };
                }
            }
        };
        let dp: Vec<f64> = self.p.iter().zip(&self.pprev).map(|(a, b)| a - b).collect();
        let mut half = vec![0.0; s * s];
        project(&dp, &mut half);
        // (Π ΔP) Π = (Π (Π ΔP)')'.
        let t: Vec<f64> = (0..s * s).map(|k| half[(k % s) * s + k / s]).collect();
        let mut g = vec![0.0; s * s];
        project(&t, &mut g);
        (0..s * s).map(|k| 0.5 * (g[k] + g[(k % s) * s + k / s])).collect()
    }

    fn run(&mut self, z: &[f64]) -> f64 {
        let mut missing = 0;
        let mut pattern = 0u64;
        for (i, (p, v)) in self.present.iter_mut().zip(z).enumerate() {
            *p = !v.is_nan();
            if *p {
                pattern |= 1 << i;
            } else {
                missing += 1;
            }
        }
        if self.frozen.is_some() {
            if pattern == self.pattern {
                self.info.start(missing);
                return self.frozen_step(z);
            }
            self.thaw();
        }
        let y = self.full_step(z, missing);
        if missing < self.n {
            self.watch_gain(pattern);
        }
        y
    }
}

impl Engine for Dyn {
    fn width(&self) -> usize {
        self.n
    }

    fn step(&mut self, z: &[f64]) -> f64 {
        self.run(z)
    }

    fn reset(&mut self) {
        self.x.clone_from(&self.init.0);
        self.p.clone_from(&self.init.1);
        self.q.clone_from(&self.init.2);
        self.r.clone_from(&self.init.3);
        if let Some(a) = self.adapt.as_mut() {
            a.reset();
        }
        self.frozen = None;
        self.calm = 0;
        self.window = 0;
        self.pattern = 0;
        self.steps = 0;
        self.info = StepInfo { innovation: vec![0.0; self.n], p_inflation: 1.0, ..Default::default() };
    }

    fn info(&self) -> &StepInfo {
        &self.info
    }

    fn state(&self) -> (Vec<f64>, Vec<f64>) {
        let mut p = self.p.clone();
        if let Some(f) = &self.frozen {
            Self::thawed(f, &mut p);
        }
        (self.x.clone(), p)
    }

    fn rate_variance(&self) -> f64 {
        let s = self.s;
        match &self.frozen {
            Some(f) => f.p[s * s - 1] + f.g[s * s - 1] * f.steps as f64,
            None => self.p[s * s - 1],
        }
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

    fn sample(s: &mut crate::rng::Stream, n: usize, k: usize, gaps: bool) -> Vec<f64> {
        let w = 30.0 * (0.01 * k as f64).sin();
        (0..n)
            .map(|i| {
                if gaps && (k + 3 * i).is_multiple_of(211) { f64::NAN } else { w + 0.02 * i as f64 + 0.1 * s.normal() }
            })
            .collect()
    }

    /// At N = 16 the run-time engine is the fixed-size one to round-off, gaps and all, plain
    /// and adapting.
    #[test]
    fn equals_the_fixed_size_engine() {
        let m = model(16);
        let (_, params) = crate::filter::SageHusa::builder(m.clone()).checked().expect("valid");
        for adapt in [None, Some(params)] {
            let mut fixed = Core::<16, 17>::new(&m, adapt.clone());
            let mut dynamic = Dyn::new(&m, adapt.as_ref());
            let mut s = crate::rng::Stream::new(7, 0, 0);
            for k in 0..4000 {
                let z = sample(&mut s, 16, k, true);
                let (a, b) = (fixed.step(&z), dynamic.step(&z));
                assert!((a - b).abs() <= 1e-9 * (1.0 + a.abs()), "step {k}: {a} vs {b}");
            }
            let (pf, pd) = (fixed.state().1, dynamic.state().1);
            let worst = pf.iter().zip(&pd).fold(0.0f64, |m, (a, b)| m.max((a - b).abs() / (a.abs() + 1e-12)));
            assert!(worst < 1e-6, "{worst}");
        }
    }

    /// The frozen gain gives the full filter's output to round-off, P included, across a
    /// gyro that goes missing for a while and comes back: the paper's model and the adaptive
    /// filters' wide first stage (whose gain jitters by 1e-9 of itself).
    #[test]
    fn the_frozen_gain_is_the_full_filter() {
        for (m, tol) in [(model(24), 1e-9), (model(32).widened().expect("valid"), 1e-7)] {
            let n = m.gyros();
            let mut fast = Dyn::new(&m, None);
            let mut full = Dyn::new(&m, None);
            let mut s = crate::rng::Stream::new(9, 0, 0);
            let (mut frozen_steps, mut first) = (0, None);
            for k in 0..100_000 {
                let mut z = sample(&mut s, n, k, false);
                if (60_000..70_000).contains(&k) {
                    z[5] = f64::NAN;
                }
                let a = fast.step(&z);
                full.calm = 0;
                let b = full.step(&z);
                if fast.frozen.is_some() {
                    frozen_steps += 1;
                    first.get_or_insert(k);
                }
                assert!(full.frozen.is_none());
                assert!((a - b).abs() <= tol * (1.0 + b.abs()), "N = {n}, step {k}: {a} vs {b}");
                let (va, vb) = (fast.rate_variance(), full.rate_variance());
                assert!((va - vb).abs() <= tol * vb, "N = {n}, step {k}: {va} vs {vb}");
            }
            assert!(frozen_steps > 50_000, "N = {n}: {frozen_steps} frozen, first at {first:?}");
            let (pf, pd) = (fast.state().1, full.state().1);
            let worst = pf.iter().zip(&pd).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
            let top = pd.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            assert!(worst <= tol * top, "N = {n}: {worst} of {top}");
        }
    }
}
