//! Portable, seeded random streams.
//!
//! A seed must give the same bytes on every run and every platform. Two things stand in the
//! way with off-the-shelf samplers: the generator (solved by xoshiro256++, defined by integer
//! operations) and the normal sampler, whose tail and wedge tests call `exp` and `ln`, which
//! `std` takes from the platform's libm. This module's Ziggurat sampler (Marsaglia & Tsang
//! 2000, 256 layers, Doornik's independent-bits variant) uses the pure-Rust `libm` crate for
//! those, so every result is a function of the seed alone.
//!
//! Streams: a run draws from many independent streams (one per gyro and error source). Stream
//! `(lane, k)` of a seed is xoshiro256++ seeded from the seed by SplitMix64 and advanced by
//! `lane` long jumps of 2^192 steps and `k` jumps of 2^128 steps, so streams never overlap and a
//! stream does not depend on how many others exist. The simulator uses one lane per error
//! source and one index per gyro.

use rand_core::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use std::sync::LazyLock;

const LAYERS: usize = 256;
/// Start of the tail of the 256-layer Ziggurat for the standard normal.
const R: f64 = 3.654_152_885_361_009;

struct Tables {
    x: [f64; LAYERS + 1],
    f: [f64; LAYERS + 1],
}

fn pdf(x: f64) -> f64 {
    libm::exp(-0.5 * x * x)
}

static TABLES: LazyLock<Tables> = LazyLock::new(|| {
    // Area of each layer: the base layer holds the rectangle under f(R) plus the tail.
    let v = R * pdf(R) + libm::sqrt(core::f64::consts::PI / 2.0) * libm::erfc(R / core::f64::consts::SQRT_2);
    let mut x = [0.0; LAYERS + 1];
    x[0] = v / pdf(R);
    x[1] = R;
    for i in 2..LAYERS {
        x[i] = libm::sqrt(-2.0 * libm::log(v / x[i - 1] + pdf(x[i - 1])));
    }
    x[LAYERS] = 0.0;
    let mut f = [0.0; LAYERS + 1];
    for i in 0..=LAYERS {
        f[i] = pdf(x[i]);
    }
    Tables { x, f }
});

/// A seed for a test's fresh random inputs: the clock's nanoseconds (`fallback` if the clock
/// is before 1970). Tests print it with any failure, so a failing draw can be replayed.
#[cfg(test)]
pub(crate) fn clock_seed(fallback: u64) -> u64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(fallback, |d| d.as_nanos() as u64)
}

/// One random stream: uniform and standard normal variates.
#[derive(Clone)]
pub struct Stream {
    rng: Xoshiro256PlusPlus,
    tables: &'static Tables,
}

impl std::fmt::Debug for Stream {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Stream").finish_non_exhaustive()
    }
}

/// 2^-52
const EPS52: f64 = 1.0 / 4_503_599_627_370_496.0;

/// A uniform variate in [-1, 1) on a grid of 2^-51 from the top 52 bits of `bits` (the low
/// bits pick the Ziggurat layer): the bits become the mantissa of a number in [2, 4).
#[inline]
fn symmetric(bits: u64) -> f64 {
    f64::from_bits(0x4000_0000_0000_0000 | (bits >> 12)) - 3.0
}

impl Stream {
    /// Stream `index` of lane `lane` of `seed`.
    pub fn new(seed: u64, lane: u32, index: u64) -> Self {
        let mut rng = Self::lane_start(seed, lane);
        for _ in 0..index {
            rng.jump();
        }
        Self { rng, tables: &TABLES }
    }

    fn lane_start(seed: u64, lane: u32) -> Xoshiro256PlusPlus {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        for _ in 0..lane {
            rng.long_jump();
        }
        rng
    }

    /// Streams `0..count` of lane `lane` of `seed`, in order (cheaper than `count` calls of
    /// [`Stream::new`]).
    pub fn family(seed: u64, lane: u32, count: usize) -> Vec<Stream> {
        let mut rng = Self::lane_start(seed, lane);
        let mut out = Vec::with_capacity(count);
        for _ in 0..count {
            out.push(Self { rng: rng.clone(), tables: &TABLES });
            rng.jump();
        }
        out
    }

    /// The next raw 64 bits.
    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        self.rng.next_u64()
    }

    /// A uniform variate in the open interval (0, 1), on a grid of 2^-52.
    #[inline]
    pub fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 12) as f64 + 0.5) * EPS52
    }

    /// A standard normal variate.
    #[inline]
    pub fn normal(&mut self) -> f64 {
        let t = self.tables;
        let bits = self.next_u64();
        let i = (bits & 0xff) as usize;
        let x = symmetric(bits) * t.x[i];
        if x.abs() < t.x[i + 1] {
            return x;
        }
        // The generator goes to the cold path by value, so that the hot loop keeps it in
        // registers instead of memory.
        let (v, rng) = Self::normal_slow(self.rng.clone(), t, i, x);
        self.rng = rng;
        v
    }

    /// The wedge and tail cases of the Ziggurat (1.2% of draws), then further tries.
    #[cold]
    #[inline(never)]
    fn normal_slow(rng: Xoshiro256PlusPlus, t: &'static Tables, mut i: usize, mut x: f64) -> (f64, Xoshiro256PlusPlus) {
        let mut s = Self { rng, tables: t };
        loop {
            if i == 0 {
                let v = s.tail(x < 0.0);
                return (v, s.rng);
            }
            if t.f[i + 1] + (t.f[i] - t.f[i + 1]) * s.uniform() < pdf(x) {
                return (x, s.rng);
            }
            let bits = s.next_u64();
            i = (bits & 0xff) as usize;
            x = symmetric(bits) * t.x[i];
            if x.abs() < t.x[i + 1] {
                return (x, s.rng);
            }
        }
    }

    fn tail(&mut self, negative: bool) -> f64 {
        loop {
            let x = -libm::log(self.uniform()) / R;
            let y = -libm::log(self.uniform());
            if 2.0 * y >= x * x {
                return if negative { -(R + x) } else { R + x };
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn normal_cdf(x: f64) -> f64 {
        0.5 * libm::erfc(-x / core::f64::consts::SQRT_2)
    }

    #[test]
    fn tables_close_at_the_top() {
        // The top layer's lower edge must come out near zero when the area is right.
        let t = &*TABLES;
        assert!(t.x[LAYERS - 1] > 0.0 && t.x[LAYERS - 1] < 0.3, "{}", t.x[LAYERS - 1]);
        for i in 1..LAYERS {
            assert!(t.x[i] > t.x[i + 1]);
        }
    }

    #[test]
    fn moments_and_ks() {
        for seed in [1u64, 99, 0xdead_beef] {
            let mut s = Stream::new(seed, 1, 3);
            let n = 1_000_000;
            let mut v: Vec<f64> = (0..n).map(|_| s.normal()).collect();
            let mean = v.iter().sum::<f64>() / n as f64;
            let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
            let kurt = v.iter().map(|x| (x - mean).powi(4)).sum::<f64>() / n as f64 / (var * var);
            // Standard errors: mean 1e-3, var 1.4e-3, kurtosis 4.9e-3; bounds at 5 sigma.
            assert!(mean.abs() < 5e-3, "mean {mean}");
            assert!((var - 1.0).abs() < 7e-3, "var {var}");
            assert!((kurt - 3.0).abs() < 0.025, "kurtosis {kurt}");
            v.sort_by(|a, b| a.total_cmp(b));
            let d = v
                .iter()
                .enumerate()
                .map(|(k, &x)| {
                    let c = normal_cdf(x);
                    (c - k as f64 / n as f64).abs().max(((k + 1) as f64 / n as f64 - c).abs())
                })
                .fold(0.0, f64::max);
            // Kolmogorov-Smirnov critical value at alpha = 0.001 is 1.95 / sqrt(n).
            assert!(d < 1.95 / (n as f64).sqrt(), "KS D = {d}");
            // The tail beyond R holds 2 * (1 - Phi(R)) = 2.58e-4 of the mass.
            let tail = v.iter().filter(|x| x.abs() > R).count() as f64 / n as f64;
            let p = libm::erfc(R / core::f64::consts::SQRT_2);
            assert!((tail - p).abs() < 5.0 * (p / n as f64).sqrt(), "tail {tail} vs {p}");
        }
    }

    #[test]
    fn uniform_is_open_and_centred() {
        let mut s = Stream::new(5, 0, 0);
        let n = 200_000;
        let mut sum = 0.0;
        for _ in 0..n {
            let u = s.uniform();
            assert!(u > 0.0 && u < 1.0);
            sum += u;
        }
        assert!((sum / n as f64 - 0.5).abs() < 5.0 * (1.0f64 / 12.0 / n as f64).sqrt());
    }

    #[test]
    fn streams_are_reproducible_and_distinct() {
        let fam = Stream::family(42, 2, 4);
        for (k, f) in fam.iter().enumerate() {
            let mut a = f.clone();
            let mut b = Stream::new(42, 2, k as u64);
            for _ in 0..100 {
                assert_eq!(a.normal().to_bits(), b.normal().to_bits());
            }
        }
        let mut a = Stream::new(42, 0, 0);
        let mut b = Stream::new(42, 0, 1);
        let mut c = Stream::new(43, 0, 0);
        let mut d = Stream::new(42, 1, 0);
        let xd: Vec<u64> = (0..8).map(|_| d.next_u64()).collect();
        let xa: Vec<u64> = (0..8).map(|_| a.next_u64()).collect();
        let xb: Vec<u64> = (0..8).map(|_| b.next_u64()).collect();
        let xc: Vec<u64> = (0..8).map(|_| c.next_u64()).collect();
        assert_ne!(xa, xb);
        assert_ne!(xa, xc);
        assert_ne!(xa, xd);
    }

    #[test]
    fn golden_values() {
        // Pins the sampler: a change here changes every simulated file for a given seed.
        let mut s = Stream::new(2024, 0, 0);
        let v: Vec<f64> = (0..4).map(|_| s.normal()).collect();
        let expected = GOLDEN;
        for (a, b) in v.iter().zip(expected) {
            assert_eq!(a.to_bits(), b.to_bits(), "{v:?}");
        }
    }

    const GOLDEN: [f64; 4] = [0.04700942000495719, -0.19017762201408575, -1.1589622210619706, -0.2622859402358527];
}
