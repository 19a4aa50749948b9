//! The inner loops of the overlapping deviations: sums of squared second and third
//! differences, and the cache-blocked pass that computes them for many averaging factors at
//! once.
//!
//! Two things make these loops fast:
//!
//! 1. Thirty-two independent accumulators. With four, the loop waits on the latency of the
//!    floating-point add (1.1 G terms/s on this project's machine, one core); with many it is
//!    bound by loads (4+ G terms/s from L1). The code is written once on plain slices; on
//!    x86-64 the same body is also compiled for AVX2 and AVX-512 and picked once at run time.
//!    No fused multiply-add is used and the association is fixed (lane l sums the terms l,
//!    l + 32, ...; the lanes are added in a fixed tree), so every path gives the same bits.
//! 2. Averaging factors share memory traffic. For each block of B output terms every factor m
//!    reads u at offsets k0, k0 + m, k0 + 2m (and k0 + 3m for Hadamard). Factors whose regions
//!    overlap (all the short ones; long ones on a dense grid; the octave grid, where 2m is the
//!    next factor's m) are put in one group whose regions fit in the core's L2 cache, and the
//!    group walks u once, block by block: memory is read once per connected segment of the
//!    group (offsets closer than [`JOIN`] form one segment: a later reader finds in cache what
//!    an earlier one loaded) instead of three times per factor. Once u no longer fits in cache, a single
//!    factor's pass is bound by memory bandwidth (0.9 G terms/s here).
//!
//! Sums are formed per block, added in block order inside fixed chunks, and the chunk sums
//! in chunk order: the result does not depend on the number of threads.

use rayon::prelude::*;

/// Accumulators per kernel (four AVX-512 or eight AVX2 registers; 16 lanes ran 1.6-1.9x
/// slower on 100 taus per decade, 64 no faster).
const LANES: usize = 32;

/// Output terms per block (each region of a block is 8 KiB of u; 2^9..2^12 measured, this
/// was fastest).
const BLOCK: usize = 1 << 10;

/// The most u values (f64) a group's block may touch: 1 MiB, half of this machine's L2.
const GROUP_BUDGET: usize = 1 << 17;

/// Offsets closer than this share one cached segment.
const JOIN: usize = 1 << 16;

/// Output terms per parallel job (long against a segment, so that reuse pays).
const CHUNK: usize = 1 << 20;

/// The fixed reduction of the lanes.
#[inline(always)]
fn reduce(acc: &[f64; LANES]) -> f64 {
    let mut s = [0.0; 8];
    for l in 0..8 {
        s[l] = (acc[l] + acc[l + 16]) + (acc[l + 8] + acc[l + 24]);
    }
    ((s[0] + s[4]) + (s[2] + s[6])) + ((s[1] + s[5]) + (s[3] + s[7]))
}

#[inline(always)]
fn d2_body(a: &[f64], b: &[f64], c: &[f64]) -> f64 {
    let n = a.len().min(b.len()).min(c.len());
    let (a, b, c) = (&a[..n], &b[..n], &c[..n]);
    let mut acc = [0.0f64; LANES];
    let (ac, bc, cc) = (a.chunks_exact(LANES), b.chunks_exact(LANES), c.chunks_exact(LANES));
    let (ar, br, cr) = (ac.remainder(), bc.remainder(), cc.remainder());
    for ((x, y), z) in ac.zip(bc).zip(cc) {
        for l in 0..LANES {
            let d = x[l] - 2.0 * y[l] + z[l];
            acc[l] += d * d;
        }
    }
    for (l, ((x, y), z)) in ar.iter().zip(br).zip(cr).enumerate() {
        let d = x - 2.0 * y + z;
        acc[l] += d * d;
    }
    reduce(&acc)
}

#[inline(always)]
fn d3_body(a: &[f64], b: &[f64], c: &[f64], e: &[f64]) -> f64 {
    let n = a.len().min(b.len()).min(c.len()).min(e.len());
    let (a, b, c, e) = (&a[..n], &b[..n], &c[..n], &e[..n]);
    let mut acc = [0.0f64; LANES];
    let (ac, bc, cc, ec) = (a.chunks_exact(LANES), b.chunks_exact(LANES), c.chunks_exact(LANES), e.chunks_exact(LANES));
    let (ar, br, cr, er) = (ac.remainder(), bc.remainder(), cc.remainder(), ec.remainder());
    for (((x, y), z), w) in ac.zip(bc).zip(cc).zip(ec) {
        for l in 0..LANES {
            let d = x[l] - 3.0 * y[l] + 3.0 * z[l] - w[l];
            acc[l] += d * d;
        }
    }
    for (l, (((x, y), z), w)) in ar.iter().zip(br).zip(cr).zip(er).enumerate() {
        let d = x - 3.0 * y + 3.0 * z - w;
        acc[l] += d * d;
    }
    reduce(&acc)
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    #[target_feature(enable = "avx2")]
    pub fn d2_avx2(a: &[f64], b: &[f64], c: &[f64]) -> f64 {
        super::d2_body(a, b, c)
    }
    #[target_feature(enable = "avx512f")]
    pub fn d2_avx512(a: &[f64], b: &[f64], c: &[f64]) -> f64 {
        super::d2_body(a, b, c)
    }
    #[target_feature(enable = "avx2")]
    pub fn d3_avx2(a: &[f64], b: &[f64], c: &[f64], e: &[f64]) -> f64 {
        super::d3_body(a, b, c, e)
    }
    #[target_feature(enable = "avx512f")]
    pub fn d3_avx512(a: &[f64], b: &[f64], c: &[f64], e: &[f64]) -> f64 {
        super::d3_body(a, b, c, e)
    }
}

/// Eight lanes added in a fixed tree.
#[inline]
fn reduce8(a: &[f64; 8]) -> f64 {
    ((a[0] + a[4]) + (a[2] + a[6])) + ((a[1] + a[5]) + (a[3] + a[7]))
}

/// sum f(k) for k < n, eight accumulators (these loops would otherwise wait on the latency of
/// each add).
#[inline]
pub(super) fn lanes_sum(n: usize, f: impl Fn(usize) -> f64) -> f64 {
    let mut acc = [0.0f64; 8];
    let full = n / 8 * 8;
    let mut k = 0;
    while k < full {
        for (l, a) in acc.iter_mut().enumerate() {
            *a += f(k + l);
        }
        k += 8;
    }
    for (l, j) in (full..n).enumerate() {
        acc[l] += f(j);
    }
    reduce8(&acc)
}

/// sum_k (a_k - 2 b_k + c_k)^2 over the common length.
pub(super) fn d2_sq(a: &[f64], b: &[f64], c: &[f64]) -> f64 {
    match crate::simd::isa() {
        // SAFETY: `isa` picked these only on CPUs that have the features.
        #[cfg(target_arch = "x86_64")]
        crate::simd::Isa::Avx512 => unsafe { x86::d2_avx512(a, b, c) },
        #[cfg(target_arch = "x86_64")]
        crate::simd::Isa::Avx2 => unsafe { x86::d2_avx2(a, b, c) },
        crate::simd::Isa::Portable => d2_body(a, b, c),
    }
}

/// sum_k (a_k - 3 b_k + 3 c_k - e_k)^2 over the common length.
pub(super) fn d3_sq(a: &[f64], b: &[f64], c: &[f64], e: &[f64]) -> f64 {
    match crate::simd::isa() {
        // SAFETY: `isa` picked these only on CPUs that have the features.
        #[cfg(target_arch = "x86_64")]
        crate::simd::Isa::Avx512 => unsafe { x86::d3_avx512(a, b, c, e) },
        #[cfg(target_arch = "x86_64")]
        crate::simd::Isa::Avx2 => unsafe { x86::d3_avx2(a, b, c, e) },
        crate::simd::Isa::Portable => d3_body(a, b, c, e),
    }
}

/// Which difference: the overlapping Allan (second) or Hadamard (third) difference.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Order {
    Second,
    Third,
}

impl Order {
    fn span(self) -> usize {
        match self {
            Self::Second => 2,
            Self::Third => 3,
        }
    }

    /// The sum over output terms k0..k1 of averaging factor m.
    #[inline]
    fn block_sum(self, u: &[f64], m: usize, k0: usize, k1: usize) -> f64 {
        match self {
            Self::Second => d2_sq(&u[k0 + 2 * m..k1 + 2 * m], &u[k0 + m..k1 + m], &u[k0..k1]),
            Self::Third => {
                d3_sq(&u[k0 + 3 * m..k1 + 3 * m], &u[k0 + 2 * m..k1 + 2 * m], &u[k0 + m..k1 + m], &u[k0..k1])
            }
        }
    }
}

/// How many u values a group with these offsets keeps in cache while it walks u block by
/// block: offsets closer than [`JOIN`] form one segment (a later reader finds the data an
/// earlier one loaded, if the whole segment stays in cache), the others a block each.
fn footprint(offsets: &mut [usize]) -> usize {
    offsets.sort_unstable();
    let mut total = 0;
    let mut seg: Option<(usize, usize)> = None;
    for &o in offsets.iter() {
        seg = match seg {
            Some((s, e)) if o <= e + JOIN => Some((s, e.max(o + BLOCK))),
            Some((s, e)) => {
                total += e - s;
                Some((o, o + BLOCK))
            }
            None => Some((o, o + BLOCK)),
        };
    }
    total + seg.map_or(0, |(s, e)| e - s)
}

/// Splits the factors (indices into `ms`, taken by increasing m) into groups whose block
/// footprint fits [`GROUP_BUDGET`].
fn groups(ms: &[usize], order: Order) -> Vec<Vec<usize>> {
    let mut idx: Vec<usize> = (0..ms.len()).collect();
    idx.sort_by_key(|&i| ms[i]);
    let mut out: Vec<Vec<usize>> = Vec::new();
    let mut cur: Vec<usize> = Vec::new();
    let mut offsets: Vec<usize> = vec![0];
    for i in idx {
        let mut trial = offsets.clone();
        trial.extend((1..=order.span()).map(|s| s * ms[i]));
        if !cur.is_empty() && footprint(&mut trial) > GROUP_BUDGET {
            out.push(std::mem::take(&mut cur));
            trial = vec![0];
            trial.extend((1..=order.span()).map(|s| s * ms[i]));
        }
        cur.push(i);
        offsets = trial;
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

/// The sums of squared differences of every averaging factor in `ms` over its `terms(m)`
/// output terms, in the order of `ms`.
pub(super) fn sums(u: &[f64], ms: &[usize], order: Order, terms: impl Fn(usize) -> usize + Sync) -> Vec<f64> {
    let groups = groups(ms, order);
    // (group, chunk start) jobs, every group's chunks in order.
    let jobs: Vec<(usize, usize)> = groups
        .iter()
        .enumerate()
        .flat_map(|(g, members)| {
            let n_max = members.iter().map(|&i| terms(ms[i])).max().unwrap_or(0);
            (0..n_max.div_ceil(CHUNK)).map(move |c| (g, c * CHUNK))
        })
        .collect();
    let partial: Vec<Vec<f64>> = jobs
        .par_iter()
        .map(|&(g, c0)| {
            let members = &groups[g];
            let mut acc = vec![0.0; members.len()];
            let ns: Vec<usize> = members.iter().map(|&i| terms(ms[i])).collect();
            let c1 = (c0 + CHUNK).min(ns.iter().copied().max().unwrap_or(0));
            let mut k0 = c0;
            while k0 < c1 {
                for (j, &i) in members.iter().enumerate() {
                    let k1 = (k0 + BLOCK).min(ns[j]);
                    if k1 > k0 {
                        acc[j] += order.block_sum(u, ms[i], k0, k1);
                    }
                }
                k0 += BLOCK;
            }
            acc
        })
        .collect();
    let mut out = vec![0.0; ms.len()];
    for (&(g, _), p) in jobs.iter().zip(&partial) {
        for (&i, v) in groups[g].iter().zip(p) {
            out[i] += v;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn data(n: usize, seed: u64) -> Vec<f64> {
        let mut s = crate::rng::Stream::new(seed, 0, 0);
        let mut acc = 0.0;
        (0..n)
            .map(|_| {
                acc += s.normal();
                acc
            })
            .collect()
    }

    #[test]
    fn every_instruction_set_gives_the_same_bits() {
        for seed in 0..4 {
            let u = data(10_001 + seed as usize * 37, seed);
            for m in [1, 3, 17, 1000] {
                let n = u.len() - 3 * m;
                let a = d2_body(&u[2 * m..2 * m + n], &u[m..m + n], &u[..n]);
                let b = d2_sq(&u[2 * m..2 * m + n], &u[m..m + n], &u[..n]);
                assert_eq!(a.to_bits(), b.to_bits());
                let a = d3_body(&u[3 * m..3 * m + n], &u[2 * m..2 * m + n], &u[m..m + n], &u[..n]);
                let b = d3_sq(&u[3 * m..3 * m + n], &u[2 * m..2 * m + n], &u[m..m + n], &u[..n]);
                assert_eq!(a.to_bits(), b.to_bits());
            }
        }
    }

    #[test]
    fn blocked_sums_match_a_plain_loop() {
        let u = data(300_001, 7);
        let ms: Vec<usize> = vec![1, 2, 3, 5, 8, 100, 4096, 4097, 9000, 20_000, 50_000, 99_000];
        for order in [Order::Second, Order::Third] {
            let span = order.span();
            let terms = |m: usize| u.len() - span * m;
            let got = sums(&u, &ms, order, terms);
            for (i, &m) in ms.iter().enumerate() {
                let n = terms(m);
                let naive: f64 = (0..n)
                    .map(|k| match order {
                        Order::Second => u[k + 2 * m] - 2.0 * u[k + m] + u[k],
                        Order::Third => u[k + 3 * m] - 3.0 * u[k + 2 * m] + 3.0 * u[k + m] - u[k],
                    })
                    .map(|d| d * d)
                    .sum();
                assert!((got[i] - naive).abs() <= 1e-11 * naive, "m {m}: {} vs {naive}", got[i]);
            }
        }
    }

    #[test]
    fn groups_fit_the_budget_and_cover_every_factor() {
        let ms: Vec<usize> = (0..23).map(|j| 1usize << j).collect();
        let g = groups(&ms, Order::Second);
        let mut seen: Vec<usize> = g.iter().flatten().copied().collect();
        seen.sort_unstable();
        assert_eq!(seen, (0..ms.len()).collect::<Vec<_>>());
        for members in &g {
            let mut off = vec![0];
            off.extend(members.iter().flat_map(|&i| [ms[i], 2 * ms[i]]));
            assert!(members.len() == 1 || footprint(&mut off) <= GROUP_BUDGET);
        }
    }
}
