//! A running simulation: the samples generated block by block, in order, from the gyros'
//! own random streams.

use super::{ArraySim, BLOCK, C_ARW, C_BI, C_RRW, GyroModel, L_ARW, L_BI, L_INIT, L_Q, L_RRW, Profile};
use crate::rng::Stream;

/// A running simulation: generates samples block by block, in order.
#[derive(Debug, Clone)]
pub struct SimRun<'a> {
    sim: &'a ArraySim,
    k: u64,
    arw: Vec<Stream>,
    rrw: Vec<Stream>,
    q: Vec<Stream>,
    /// One family of N streams per Gauss-Markov term.
    bi: Vec<Vec<Stream>>,
    bias0: Vec<f64>,
    gain: Vec<f64>,
    rrw_state: Vec<f64>,
    /// Gauss-Markov state at the current knot, [term * N + gyro], unit B.
    gm_a: Vec<f64>,
    /// Gauss-Markov state at the next knot (slow terms only).
    gm_b: Vec<f64>,
    /// Samples since the current knot, per term.
    phase: Vec<u64>,
    q_prev: Vec<f64>,
    lpf: Vec<f64>,
    alpha: Vec<f64>,
    /// Block buffers, [gyro * BLOCK + k].
    e: Vec<f64>,
    m: Vec<f64>,
    noise: Vec<f64>,
    bi_acc: Vec<f64>,
    /// Per-gyro scratch for knots.
    ke: Vec<f64>,
    km: Vec<f64>,
}

/// `x.round()` (half away from zero) without a libm call on baseline x86-64.
#[inline]
fn round_half_away(x: f64) -> f64 {
    let a = x.abs();
    if a >= 4_503_599_627_370_496.0 || a.is_nan() {
        return x; // already an integer (or NaN)
    }
    let t = a as i64 as f64;
    let r = if a - t >= 0.5 { t + 1.0 } else { t };
    r.copysign(x)
}

/// m = L e for every sample of a block, L lower triangular (row-major n x n).
fn mix_block(l: &[f64], n: usize, len: usize, e: &[f64], m: &mut [f64]) {
    for i in 0..n {
        let (mi, _) = m[i * BLOCK..].split_at_mut(len);
        mi.fill(0.0);
        for j in 0..=i {
            let c = l[i * n + j];
            if c != 0.0 {
                for (o, v) in mi.iter_mut().zip(&e[j * BLOCK..j * BLOCK + len]) {
                    *o += c * v;
                }
            }
        }
    }
}

/// Draws `len` normals per gyro from `streams` into `e` and returns them correlated by `l`
/// (in `m`, or `e` itself without correlation).
fn draw_block<'b>(
    streams: &mut [Stream],
    l: Option<&[f64]>,
    len: usize,
    e: &'b mut [f64],
    m: &'b mut [f64],
) -> &'b [f64] {
    // Two streams at a time: their generators run in parallel in the CPU.
    for (p, pair) in streams.chunks_mut(2).enumerate() {
        let (lo, hi) = e[2 * p * BLOCK..].split_at_mut(BLOCK);
        match pair {
            [a, b] => {
                for (x, y) in lo[..len].iter_mut().zip(&mut hi[..len]) {
                    *x = a.normal();
                    *y = b.normal();
                }
            }
            [a] => lo[..len].iter_mut().for_each(|x| *x = a.normal()),
            _ => unreachable!("chunks of one or two"),
        }
    }
    match l {
        Some(l) => {
            mix_block(l, streams.len(), len, e, m);
            m
        }
        None => e,
    }
}

/// One correlated normal per gyro (a knot of a slow term, or an initial state).
fn draw_one(streams: &mut [Stream], l: Option<&[f64]>, e: &mut [f64], m: &mut [f64]) {
    for (v, s) in e.iter_mut().zip(streams.iter_mut()) {
        *v = s.normal();
    }
    match l {
        Some(l) => {
            let n = e.len();
            for i in 0..n {
                m[i] = (0..=i).map(|j| l[i * n + j] * e[j]).sum();
            }
        }
        None => m.copy_from_slice(e),
    }
}

impl<'a> SimRun<'a> {
    pub(crate) fn new(sim: &'a ArraySim, seed: u64) -> Self {
        let n = sim.gyro_count();
        let dt = 1.0 / sim.rate_hz;
        let any = |f: &dyn Fn(&GyroModel) -> f64| sim.gyros.iter().any(|g| f(g) > 0.0);
        let family = |lane: u32, on: bool| if on { Stream::family(seed, lane, n) } else { Vec::new() };
        let mut init = Stream::family(seed, L_INIT, n);
        let mut bias0 = Vec::with_capacity(n);
        let mut gain = Vec::with_capacity(n);
        for (g, s) in sim.gyros.iter().zip(&mut init) {
            bias0.push(g.turn_on_bias_dps + g.turn_on_bias_std_dps * s.normal());
            gain.push(1.0 + g.scale_factor + g.scale_factor_std * s.normal());
        }
        let alpha = sim
            .gyros
            .iter()
            .map(|g| {
                if g.bandwidth_hz > 0.0 {
                    -libm::expm1(-2.0 * core::f64::consts::PI * g.bandwidth_hz * dt)
                } else {
                    1.0
                }
            })
            .collect();
        let terms = sim.bank.len();
        let mut run = Self {
            sim,
            k: 0,
            arw: family(L_ARW, any(&|g| g.noise.arw.deg_per_sqrt_s_value())),
            rrw: family(L_RRW, any(&|g| g.noise.rrw.deg_per_s_per_sqrt_s_value())),
            q: family(L_Q, any(&|g| g.noise.quantization.deg_value())),
            bi: (0..terms).map(|j| Stream::family(seed, L_BI + j as u32, n)).collect(),
            bias0,
            gain,
            rrw_state: vec![0.0; n],
            gm_a: vec![0.0; terms * n],
            gm_b: vec![0.0; terms * n],
            phase: vec![0; terms],
            q_prev: vec![0.0; n],
            lpf: vec![0.0; n],
            alpha,
            e: vec![0.0; n * BLOCK],
            m: vec![0.0; n * BLOCK],
            noise: vec![0.0; n * BLOCK],
            bi_acc: vec![0.0; n * BLOCK],
            ke: vec![0.0; n],
            km: vec![0.0; n],
        };
        // Stationary start of the Gauss-Markov bank; slow terms also draw their next knot. The
        // bank runs on independent drivers and its sum is correlated once per block (the
        // recursions are linear and alike across gyros, so L commutes with them).
        for (j, term) in sim.bank.iter().enumerate() {
            draw_one(&mut run.bi[j], None, &mut run.ke, &mut run.km);
            match term.avg {
                // A stationary pair (A_(-1), e_(-1)): Cov(A, e) = c0.
                Some(av) => {
                    let e_prev = run.km.clone();
                    draw_one(&mut run.bi[j], None, &mut run.ke, &mut run.km);
                    let rest = (av.var - av.c0 * av.c0).max(0.0).sqrt();
                    for (i, e) in e_prev.iter().enumerate() {
                        run.gm_b[j * n + i] = *e;
                        run.gm_a[j * n + i] = av.c0 * e + rest * run.km[i];
                    }
                }
                None => {
                    for i in 0..n {
                        run.gm_a[j * n + i] = term.sigma * run.km[i];
                    }
                }
            }
            if term.step > 1 {
                run.advance_knot(j);
            }
        }
        for (i, s) in run.q.iter_mut().enumerate() {
            run.q_prev[i] = sim.gyros[i].noise.quantization.deg_value() * s.normal();
        }
        run
    }

    /// gm_b of slow term j = its state one knot after gm_a.
    fn advance_knot(&mut self, j: usize) {
        let n = self.sim.gyro_count();
        let term = self.sim.bank[j];
        draw_one(&mut self.bi[j], None, &mut self.ke, &mut self.km);
        for i in 0..n {
            self.gm_b[j * n + i] = term.phi * self.gm_a[j * n + i] + term.drive * self.km[i];
        }
    }

    /// Adds the slow Gauss-Markov terms (linear between their knots) to `bi_acc`, one segment
    /// between knot events at a time: within a segment every term is one line per gyro.
    fn slow_terms(&mut self, len: usize) {
        let sim = self.sim;
        let n = sim.gyro_count();
        if sim.bank.iter().all(|t| t.step == 1) {
            return;
        }
        let mut kk = 0;
        while kk < len {
            let mut seg = len - kk;
            for (j, term) in sim.bank.iter().enumerate() {
                if term.step > 1 {
                    if self.phase[j] == term.step {
                        self.phase[j] = 0;
                        let (a, b) = (j * n, (j + 1) * n);
                        self.gm_a[a..b].copy_from_slice(&self.gm_b[a..b]);
                        self.advance_knot(j);
                    }
                    seg = seg.min((term.step - self.phase[j]) as usize);
                }
            }
            for i in 0..n {
                let (mut v, mut slope) = (0.0, 0.0);
                for (j, term) in sim.bank.iter().enumerate() {
                    if term.step > 1 {
                        let a = self.gm_a[j * n + i];
                        let sl = (self.gm_b[j * n + i] - a) / term.step as f64;
                        v += a + sl * self.phase[j] as f64;
                        slope += sl;
                    }
                }
                for (r, o) in self.bi_acc[i * BLOCK + kk..i * BLOCK + kk + seg].iter_mut().enumerate() {
                    *o += v + slope * r as f64;
                }
            }
            for (j, term) in sim.bank.iter().enumerate() {
                if term.step > 1 {
                    self.phase[j] += seg as u64;
                }
            }
            kk += seg;
        }
    }

    /// The simulation this run draws from.
    pub fn sim(&self) -> &'a ArraySim {
        self.sim
    }

    /// Number of gyros.
    pub fn gyro_count(&self) -> usize {
        self.sim.gyro_count()
    }

    /// Output rate, Hz.
    pub fn rate_hz(&self) -> f64 {
        self.sim.rate_hz
    }

    /// Samples still to come.
    pub fn remaining(&self) -> u64 {
        self.sim.samples - self.k
    }

    /// Index of the next sample.
    pub fn position(&self) -> u64 {
        self.k
    }

    /// Generates the next samples: gyro outputs interleaved into `rates` (N per sample) and
    /// the true rate into `truth`. Returns how many samples were written: the smaller of
    /// `truth.len()`, `rates.len() / N` and [`SimRun::remaining`].
    pub fn fill(&mut self, rates: &mut [f64], truth: &mut [f64]) -> usize {
        let n = self.sim.gyro_count();
        let count = (truth.len().min(rates.len() / n) as u64).min(self.remaining()) as usize;
        let mut done = 0;
        while done < count {
            let len = (count - done).min(BLOCK);
            self.block(&mut rates[done * n..(done + len) * n], &mut truth[done..done + len]);
            done += len;
        }
        count
    }

    /// One block of `truth.len() <= BLOCK` samples.
    fn block(&mut self, rates: &mut [f64], truth: &mut [f64]) {
        let sim = self.sim;
        let n = sim.gyro_count();
        let len = truth.len();
        let dt = 1.0 / sim.rate_hz;
        let sqrt_dt = dt.sqrt();
        self.noise.fill(0.0);
        // White rate noise (ARW).
        if !self.arw.is_empty() {
            let m = draw_block(&mut self.arw, sim.chol[C_ARW].as_deref(), len, &mut self.e, &mut self.m);
            for (i, g) in sim.gyros.iter().enumerate() {
                let sd = g.noise.arw.deg_per_sqrt_s_value() / sqrt_dt;
                for (o, v) in self.noise[i * BLOCK..i * BLOCK + len].iter_mut().zip(&m[i * BLOCK..]) {
                    *o += sd * v;
                }
            }
        }
        // Rate random walk: the bias seen at a sample, then its increment.
        if !self.rrw.is_empty() {
            let m = draw_block(&mut self.rrw, sim.chol[C_RRW].as_deref(), len, &mut self.e, &mut self.m);
            for (i, g) in sim.gyros.iter().enumerate() {
                let sd = g.noise.rrw.deg_per_s_per_sqrt_s_value() * sqrt_dt;
                let mut b = self.rrw_state[i];
                for (o, v) in self.noise[i * BLOCK..i * BLOCK + len].iter_mut().zip(&m[i * BLOCK..]) {
                    *o += b;
                    b += sd * v;
                }
                self.rrw_state[i] = b;
            }
        }
        // Bias instability: the Gauss-Markov bank, unit B, then scaled per gyro.
        if !sim.bank.is_empty() {
            self.bi_acc.fill(0.0);
            for (j, term) in sim.bank.iter().enumerate() {
                if term.step == 1 {
                    let m = draw_block(&mut self.bi[j], None, len, &mut self.e, &mut self.m);
                    // Gyros in the inner loop: their recursions are independent chains.
                    let x = &mut self.gm_a[j * n..(j + 1) * n];
                    match term.avg {
                        None => {
                            for kk in 0..len {
                                for (i, xi) in x.iter_mut().enumerate() {
                                    self.bi_acc[i * BLOCK + kk] += *xi;
                                    *xi = term.phi * *xi + term.drive * m[i * BLOCK + kk];
                                }
                            }
                        }
                        Some(av) => {
                            // x holds A_(k-1), gm_b the innovation e_(k-1).
                            let ep = &mut self.gm_b[j * n..(j + 1) * n];
                            for kk in 0..len {
                                for (i, (xi, ei)) in x.iter_mut().zip(ep.iter_mut()).enumerate() {
                                    let e = m[i * BLOCK + kk];
                                    *xi = term.phi * *xi + av.c0 * e + av.c1 * *ei;
                                    *ei = e;
                                    self.bi_acc[i * BLOCK + kk] += *xi;
                                }
                            }
                        }
                    }
                }
            }
            self.slow_terms(len);
            let bank: &[f64] = match sim.chol[C_BI].as_deref() {
                Some(l) => {
                    mix_block(l, n, len, &self.bi_acc, &mut self.m);
                    &self.m
                }
                None => &self.bi_acc,
            };
            for (i, g) in sim.gyros.iter().enumerate() {
                let b = g.noise.bias_instability.deg_per_s_value();
                for (o, v) in self.noise[i * BLOCK..i * BLOCK + len].iter_mut().zip(&bank[i * BLOCK..]) {
                    *o += b * v;
                }
            }
        }
        // Quantization noise: white angle noise, differenced.
        for (i, s) in self.q.iter_mut().enumerate() {
            let qd = sim.gyros[i].noise.quantization.deg_value();
            let mut prev = self.q_prev[i];
            for o in &mut self.noise[i * BLOCK..i * BLOCK + len] {
                let a = qd * s.normal();
                *o += (a - prev) * sim.rate_hz;
                prev = a;
            }
            self.q_prev[i] = prev;
        }
        // Motion, deterministic errors, sensor low-pass, saturation, ADC rounding: one gyro
        // (one column of the block) at a time.
        let k0 = self.k;
        let time = |kk: usize| (k0 + kk as u64) as f64 / sim.rate_hz;
        match sim.profile {
            Profile::Static { rate_dps } => truth.fill(rate_dps),
            ref p => truth.iter_mut().enumerate().for_each(|(kk, w)| *w = p.rate(time(kk))),
        }
        for (i, g) in sim.gyros.iter().enumerate() {
            let col = &mut self.noise[i * BLOCK..i * BLOCK + len];
            let (gain, bias0) = (self.gain[i], self.bias0[i]);
            let ramp = g.noise.rate_ramp.deg_per_s2_value();
            if ramp != 0.0 {
                for (kk, (v, w)) in col.iter_mut().zip(truth.iter()).enumerate() {
                    *v += gain * w + bias0 + ramp * time(kk);
                }
            } else {
                for (v, w) in col.iter_mut().zip(truth.iter()) {
                    *v += gain * w + bias0 + 0.0;
                }
            }
        }
        // The sensor low-pass, gyros in the inner loop (independent recursions run in parallel).
        if self.alpha.iter().any(|&a| a < 1.0) {
            if k0 == 0 {
                for i in 0..n {
                    self.lpf[i] = self.noise[i * BLOCK];
                }
            }
            for kk in 0..len {
                for (i, (y, &a)) in self.lpf.iter_mut().zip(&self.alpha).enumerate() {
                    let v = &mut self.noise[i * BLOCK + kk];
                    *y += a * (*v - *y);
                    *v = *y;
                }
            }
        }
        for (i, g) in sim.gyros.iter().enumerate() {
            let col = &mut self.noise[i * BLOCK..i * BLOCK + len];
            if g.range_dps.is_finite() {
                col.iter_mut().for_each(|v| *v = v.clamp(-g.range_dps, g.range_dps));
            }
            if g.sensitivity_lsb_per_dps > 0.0 {
                let s = g.sensitivity_lsb_per_dps;
                col.iter_mut().for_each(|v| *v = round_half_away(*v * s) / s);
            }
            for (row, v) in rates.chunks_exact_mut(n).zip(col.iter()) {
                row[i] = *v;
            }
        }
        self.k += len as u64;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rounding_matches_std() {
        let mut s = crate::rng::Stream::new(3, 0, 0);
        for _ in 0..100_000 {
            let x = s.normal() * libm::pow(10.0, (s.uniform() * 20.0).floor() - 4.0);
            assert_eq!(round_half_away(x).to_bits(), x.round().to_bits(), "{x}");
        }
        for x in [0.5, -0.5, 1.5, 2.5, -2.5, 0.49999999999999994, 4503599627370495.5, 1e300, -0.0, 0.0] {
            assert_eq!(round_half_away(x).to_bits(), x.round().to_bits(), "{x}");
        }
    }
}
