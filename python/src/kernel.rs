//! The hot loops of the allantools-shaped oadev: the mean and the phase of frequency data,
//! and every tau's sum of squared second differences in one blocked pass. Each splits its
//! work between rayon's threads; the sums run with AVX-512 or AVX2 where the CPU has them
//! (one Rust body compiled per instruction set, chosen at run time; no FMA contraction, so
//! all give the same bits).

use rayon::prelude::*;

/// Samples per piece a thread takes in the mean and the phase.
const PIECE: usize = 1 << 18;

/// (sum, count) of the samples of `y` that are not NaN, in eight lanes.
fn finite_sum(y: &[f64]) -> (f64, usize) {
    let (mut sums, mut counts) = ([0.0f64; 8], [0usize; 8]);
    let chunks = y.chunks_exact(8);
    let rest = chunks.remainder();
    for c in chunks {
        for l in 0..8 {
            let finite = !c[l].is_nan();
            sums[l] += if finite { c[l] } else { 0.0 };
            counts[l] += usize::from(finite);
        }
    }
    let finite = rest.iter().filter(|v| !v.is_nan());
    (sums.iter().sum::<f64>() + finite.clone().sum::<f64>(), counts.iter().sum::<usize>() + finite.count())
}

/// The mean of the samples of `y` that are not NaN (NaN when there is none).
pub fn mean_finite(y: &[f64]) -> f64 {
    let (s, n) = y.par_chunks(PIECE).map(finite_sum).reduce(|| (0.0, 0), |a, b| (a.0 + b.0, a.1 + b.1));
    s / n as f64
}

/// allantools' phase of frequency data: 0, then the running sum of y - mean times dt. The
/// pieces are summed in parallel, each from zero, then shifted by the sum of those before it.
pub fn phase(y: &[f64], mean: f64, dt: f64) -> Vec<f64> {
    let n = y.len();
    // Huge pages: 80 MB of fresh phase costs a few page faults instead of 20,000.
    let mut x = gyroarray_io::long_vec(n + 1);
    let spare = &mut x.spare_capacity_mut()[..n + 1];
    spare[0].write(0.0);
    let totals: Vec<f64> = spare[1..]
        .par_chunks_mut(PIECE)
        .zip(y.par_chunks(PIECE))
        .map(|(out, y)| {
            let mut s = 0.0;
            for (o, v) in out.iter_mut().zip(y) {
                s += v - mean;
                o.write(s);
            }
            s
        })
        .collect();
    let mut offsets = Vec::with_capacity(totals.len());
    let mut acc = 0.0;
    for t in &totals {
        offsets.push(acc);
        acc += t;
    }
    spare[1..].par_chunks_mut(PIECE).zip(offsets.par_iter()).for_each(|(out, &off)| {
        for o in out {
            // SAFETY: the pass above wrote every element of every piece.
            let v = unsafe { o.assume_init_read() };
            o.write((v + off) * dt);
        }
    });
    // SAFETY: the first n + 1 elements are written (x[0] and the pieces, which cover y).
    unsafe { x.set_len(n + 1) };
    x
}

/// Sum of (c - 2 b + a)^2 over equal-length slices, in eight lanes.
#[inline(always)]
fn block_body(a: &[f64], b: &[f64], c: &[f64]) -> f64 {
    let mut lanes = [0.0f64; 8];
    let (ca, cb, cc) = (a.chunks_exact(8), b.chunks_exact(8), c.chunks_exact(8));
    let (ra, rb, rc) = (ca.remainder(), cb.remainder(), cc.remainder());
    for ((a, b), c) in ca.zip(cb).zip(cc) {
        for l in 0..8 {
            let d = c[l] - 2.0 * b[l] + a[l];
            lanes[l] += d * d;
        }
    }
    let mut s: f64 = lanes.iter().sum();
    for ((a, b), c) in ra.iter().zip(rb).zip(rc) {
        let d = c - 2.0 * b + a;
        s += d * d;
    }
    s
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn block_avx512(a: &[f64], b: &[f64], c: &[f64]) -> f64 {
    block_body(a, b, c)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn block_avx2(a: &[f64], b: &[f64], c: &[f64]) -> f64 {
    block_body(a, b, c)
}

/// [`block_body`] with the widest instructions the CPU has.
pub fn block(a: &[f64], b: &[f64], c: &[f64]) -> f64 {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU has AVX-512F, checked just above.
            return unsafe { block_avx512(a, b, c) };
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2, checked just above.
            return unsafe { block_avx2(a, b, c) };
        }
    }
    block_body(a, b, c)
}

/// Samples per block of [`overlapping_sums`]: the block and the windows it needs stay in L2.
const BLOCK: usize = 4096;

/// The sum of squares of x[i + 2m] - 2 x[i + m] + x[i] over i = 0 .. len - 2m, and that
/// count, for every factor of `ms`, in one pass over `x`: block by block, each factor's two
/// windows read while the block is in cache (for octave factors the far window of m is the
/// near one of 2m: each window comes from memory once), the blocks split between the threads.
pub fn overlapping_sums(x: &[f64], ms: &[usize]) -> Vec<(f64, usize)> {
    let len = x.len();
    let counts: Vec<usize> = ms.iter().map(|&m| len.saturating_sub(2 * m)).collect();
    let blocks = counts.iter().copied().max().unwrap_or(0).div_ceil(BLOCK);
    let sums = (0..blocks)
        .into_par_iter()
        .fold(
            || vec![0.0f64; ms.len()],
            |mut acc, blk| {
                let from = blk * BLOCK;
                for (k, (&m, &n)) in ms.iter().zip(&counts).enumerate() {
                    if from < n {
                        let to = (from + BLOCK).min(n);
                        acc[k] += block(&x[from..to], &x[from + m..to + m], &x[from + 2 * m..to + 2 * m]);
                    }
                }
                acc
            },
        )
        .reduce(|| vec![0.0f64; ms.len()], |a, b| a.iter().zip(&b).map(|(x, y)| x + y).collect());
    sums.into_iter().zip(counts).collect()
}
