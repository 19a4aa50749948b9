//! The inner loops of the overlapping deviations: sums of squared second and third
//! differences, and the cache-aware passes that compute them for many averaging factors at
//! once.
//!
//! What makes these loops fast:
//!
//! 1. Thirty-two independent accumulators. With four, the loop waits on the latency of the
//!    floating-point add (1.1 G terms/s on this project's machine, one core); with many it is
//!    bound by loads (4+ G terms/s from L1). The code is written once on plain slices; on
//!    x86-64 the same body is also compiled for AVX2 and AVX-512 and picked once at run time.
//!    The association is fixed (lane l sums the terms l, l + 32, ...; the lanes are added in
//!    a fixed tree), so every path gives the same bits. The one fused multiply-add, x - 2 y
//!    as fnmadd(2, y, x), rounds exactly as the separate operations do (2 y is exact), so it
//!    does not change them either.
//! 2. Averaging factors share memory traffic. For each block of B output terms every factor m
//!    reads u at offsets k0, k0 + m, k0 + 2m (and k0 + 3m for Hadamard). Factors whose regions
//!    overlap (all the short ones; long ones on a dense grid; the octave grid, where 2m is the
//!    next factor's m) are put in one group whose regions fit in the core's L2 cache, and the
//!    group walks u once, block by block: memory is read once per connected segment of the
//!    group (offsets closer than [`JOIN`] form one segment: a later reader finds in cache what
//!    an earlier one loaded) instead of three times per factor. On AVX-512 four factors of a
//!    group run in one loop that loads the shared stream u[k] once for all four.
//! 3. The longest factors (m >= [`COLUMN_MIN`]), whose regions no group can share, walk u as
//!    a matrix of rows of m values: for a tile of residues r the terms k = j m + r, row after
//!    row. Term row j reads rows j, j + 1, j + 2 of u: two of them the previous rows read, still
//!    in L1, so each value comes from memory once per factor instead of three times, and the
//!    next row is prefetched while this one is summed. Long factors that are multiples of the
//!    shortest one (the octave grid's 2^17, 2^18, ..) walk its rows together: factor q m0
//!    reads rows j, j + q, j + 2q of the m0-matrix, all within the last 2 q_max + 1 rows of a
//!    tile, which stay in L2; u then comes from memory once for all of them, not once each.
//!    Each tile's sum is formed exactly as the factor's own walk forms it (the same blocks in
//!    the same order) and the tiles are added in the same jobs, so the bits do not change.
//!
//! Sums are formed per block (or row tile), added in a fixed order inside fixed jobs, and the
//! job sums in job order: the result does not depend on the number of threads.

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

/// Output terms per parallel job of a group: long against a segment, so that reuse pays,
/// and short enough that a job of a large group stays near [`JOB_TERMS`] terms in all
/// (a group of all the short factors of a dense grid has hundreds of members; jobs of 10^8
/// terms or more left one core idle at the end).
const CHUNK: usize = 1 << 20;

/// Shortest chunk of a large group's job.
const CHUNK_MIN: usize = 1 << 16;

/// Terms per job of a group, all members together, where its chunk allows.
const JOB_TERMS: usize = 1 << 24;

/// The chunk length of a group of `members` factors: a multiple of [`BLOCK`].
fn chunk_len(members: usize) -> usize {
    (JOB_TERMS / members.max(1)).clamp(CHUNK_MIN, CHUNK) / BLOCK * BLOCK
}

/// Factors from this one on take the row walk (measured against the groups on 1e7 samples:
/// from about 1e5 on the rows win).
const COLUMN_MIN: usize = 1 << 17;

/// Residues per row tile: the rows a tile keeps in L1 (two for the Allan, three for the
/// Hadamard difference) take 16-24 KiB.
const TILE: usize = 1 << 10;

/// Row tiles per parallel job of a long factor.
const TILES_PER_JOB: usize = 64;

/// The most u values a shared row walk keeps in cache for a tile: its rows j..j + span q_max
/// (512 KiB, half of this machine's L2).
const WALK_BUDGET: usize = 1 << 16;

/// Tiles of the shortest factor per parallel job of a shared row walk (its 2^17 residues
/// make 16 jobs).
const WALK_TILES_PER_JOB: usize = 8;

/// The fixed reduction of the lanes.
#[inline(always)]
fn reduce(acc: &[f64; LANES]) -> f64 {
    let mut s = [0.0; 8];
    for l in 0..8 {
        s[l] = (acc[l] + acc[l + 16]) + (acc[l + 8] + acc[l + 24]);
    }
    ((s[0] + s[4]) + (s[2] + s[6])) + ((s[1] + s[5]) + (s[3] + s[7]))
}

/// Asks for the cache lines of `pf[off..off + LANES]` (no effect off x86-64). A prefetch
/// never faults, and the address is only formed, never dereferenced.
#[inline(always)]
fn prefetch(pf: &[f64], off: usize) {
    #[cfg(target_arch = "x86_64")]
    if off < pf.len() {
        for q in 0..LANES / 8 {
            // SAFETY: a prefetch has no architectural effect and cannot fault.
            unsafe {
                core::arch::x86_64::_mm_prefetch(
                    pf.as_ptr().wrapping_add(off + 8 * q).cast::<i8>(),
                    core::arch::x86_64::_MM_HINT_T0,
                )
            };
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (pf, off);
}

/// a - 2 b + c, as fnmadd(2, b, a) + c where FUSED (the same rounding: 2 b is exact).
#[inline(always)]
fn second<const FUSED: bool>(a: f64, b: f64, c: f64) -> f64 {
    if FUSED { (-2.0f64).mul_add(b, a) + c } else { a - 2.0 * b + c }
}

/// sum (a - 2 b + c)^2 over the common length, prefetching `pf` alongside.
#[inline(always)]
fn d2_body<const FUSED: bool>(a: &[f64], b: &[f64], c: &[f64], pf: &[f64]) -> f64 {
    let n = a.len().min(b.len()).min(c.len());
    let (a, b, c) = (&a[..n], &b[..n], &c[..n]);
    let mut acc = [0.0f64; LANES];
    let (ac, bc, cc) = (a.chunks_exact(LANES), b.chunks_exact(LANES), c.chunks_exact(LANES));
    let (ar, br, cr) = (ac.remainder(), bc.remainder(), cc.remainder());
    for (i, ((x, y), z)) in ac.zip(bc).zip(cc).enumerate() {
        prefetch(pf, i * LANES);
        for l in 0..LANES {
            let d = second::<FUSED>(x[l], y[l], z[l]);
            acc[l] += d * d;
        }
    }
    for (l, ((x, y), z)) in ar.iter().zip(br).zip(cr).enumerate() {
        let d = second::<FUSED>(*x, *y, *z);
        acc[l] += d * d;
    }
    reduce(&acc)
}

/// sum (a - 3 b + 3 c - e)^2 over the common length, prefetching `pf` alongside.
#[inline(always)]
fn d3_body(a: &[f64], b: &[f64], c: &[f64], e: &[f64], pf: &[f64]) -> f64 {
    let n = a.len().min(b.len()).min(c.len()).min(e.len());
    let (a, b, c, e) = (&a[..n], &b[..n], &c[..n], &e[..n]);
    let mut acc = [0.0f64; LANES];
    let (ac, bc, cc, ec) = (a.chunks_exact(LANES), b.chunks_exact(LANES), c.chunks_exact(LANES), e.chunks_exact(LANES));
    let (ar, br, cr, er) = (ac.remainder(), bc.remainder(), cc.remainder(), ec.remainder());
    for (i, (((x, y), z), w)) in ac.zip(bc).zip(cc).zip(ec).enumerate() {
        prefetch(pf, i * LANES);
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

/// Factors per call of the AVX-512 group kernel.
const MULTI: usize = 4;

#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::{LANES, MULTI};
    use core::arch::x86_64::*;

    #[target_feature(enable = "avx2,fma")]
    pub fn d2_avx2(a: &[f64], b: &[f64], c: &[f64], pf: &[f64]) -> f64 {
        super::d2_body::<true>(a, b, c, pf)
    }
    #[target_feature(enable = "avx512f,fma")]
    pub fn d2_avx512(a: &[f64], b: &[f64], c: &[f64], pf: &[f64]) -> f64 {
        super::d2_body::<true>(a, b, c, pf)
    }
    #[target_feature(enable = "avx2")]
    pub fn d3_avx2(a: &[f64], b: &[f64], c: &[f64], e: &[f64], pf: &[f64]) -> f64 {
        super::d3_body(a, b, c, e, pf)
    }
    #[target_feature(enable = "avx512f")]
    pub fn d3_avx512(a: &[f64], b: &[f64], c: &[f64], e: &[f64], pf: &[f64]) -> f64 {
        super::d3_body(a, b, c, e, pf)
    }

    /// [`super::d2_body`] of MULTI factors over the same terms, each with its own 32 lanes
    /// in registers (the same association, so the same bits as one call per factor), the
    /// stream `z` loaded once for all of them.
    #[target_feature(enable = "avx512f,fma")]
    pub fn d2_multi_avx512(z: &[f64], ys: [&[f64]; MULTI], xs: [&[f64]; MULTI]) -> [f64; MULTI] {
        let n = z.len();
        let ys: [&[f64]; MULTI] = std::array::from_fn(|t| &ys[t][..n]);
        let xs: [&[f64]; MULTI] = std::array::from_fn(|t| &xs[t][..n]);
        let full = n / LANES * LANES;
        let two = _mm512_set1_pd(2.0);
        let mut acc = [[_mm512_setzero_pd(); LANES / 8]; MULTI];
        let mut k = 0;
        while k < full {
            // SAFETY: k + LANES <= full <= n, the length of z and of every ys[t], xs[t].
            unsafe {
                let zp = z.as_ptr().add(k);
                let zv: [__m512d; LANES / 8] = std::array::from_fn(|q| _mm512_loadu_pd(zp.add(8 * q)));
                for t in 0..MULTI {
                    let (yp, xp) = (ys[t].as_ptr().add(k), xs[t].as_ptr().add(k));
                    for q in 0..LANES / 8 {
                        let y = _mm512_loadu_pd(yp.add(8 * q));
                        let x = _mm512_loadu_pd(xp.add(8 * q));
                        let d = _mm512_add_pd(_mm512_fnmadd_pd(two, y, x), zv[q]);
                        acc[t][q] = _mm512_add_pd(acc[t][q], _mm512_mul_pd(d, d));
                    }
                }
            }
            k += LANES;
        }
        std::array::from_fn(|t| {
            let mut a = [0.0f64; LANES];
            for (q, v) in acc[t].iter().enumerate() {
                // SAFETY: a holds LANES = 4 x 8 values.
                unsafe { _mm512_storeu_pd(a.as_mut_ptr().add(8 * q), *v) };
            }
            for (l, j) in (full..n).enumerate() {
                let d = super::second::<true>(xs[t][j], ys[t][j], z[j]);
                a[l] += d * d;
            }
            super::reduce(&a)
        })
    }
}

/// Eight lanes added in a fixed tree.
#[inline(always)]
pub(super) fn reduce8(a: &[f64; 8]) -> f64 {
    ((a[0] + a[4]) + (a[2] + a[6])) + ((a[1] + a[5]) + (a[3] + a[7]))
}

/// sum f(k) for k < n, eight accumulators (these loops would otherwise wait on the latency of
/// each add).
#[inline(always)]
pub(super) fn lanes_sum(n: usize, f: impl Fn(usize) -> f64) -> f64 {
    lanes_sums(n, |k| [f(k)])[0]
}

/// The K sums of f(k) = [p_0, .., p_(K-1)] for k < n in one pass, eight accumulators each:
/// lane l takes the terms l, l + 8, ..., the lanes added by [`reduce8`].
#[inline(always)]
pub(super) fn lanes_sums<const K: usize>(n: usize, f: impl Fn(usize) -> [f64; K]) -> [f64; K] {
    let mut acc = [[0.0f64; 8]; K];
    let full = n / 8 * 8;
    let mut k = 0;
    while k < full {
        for l in 0..8 {
            for (a, v) in acc.iter_mut().zip(f(k + l)) {
                a[l] += v;
            }
        }
        k += 8;
    }
    for (l, j) in (full..n).enumerate() {
        for (a, v) in acc.iter_mut().zip(f(j)) {
            a[l] += v;
        }
    }
    acc.map(|a| reduce8(&a))
}

/// sum_k (a_k - 2 b_k + c_k)^2 over the common length.
pub(super) fn d2_sq(a: &[f64], b: &[f64], c: &[f64]) -> f64 {
    d2_sq_prefetch(a, b, c, &[])
}

/// [`d2_sq`], asking for `pf` to be brought into cache meanwhile.
fn d2_sq_prefetch(a: &[f64], b: &[f64], c: &[f64], pf: &[f64]) -> f64 {
    match crate::simd::chosen() {
        // SAFETY: `chosen` picks these only on CPUs that have the features.
        #[cfg(target_arch = "x86_64")]
        crate::simd::Isa::Avx512 => unsafe { x86::d2_avx512(a, b, c, pf) },
        #[cfg(target_arch = "x86_64")]
        crate::simd::Isa::Avx2 => unsafe { x86::d2_avx2(a, b, c, pf) },
        crate::simd::Isa::Portable => d2_body::<false>(a, b, c, pf),
    }
}

/// sum_k (a_k - 3 b_k + 3 c_k - e_k)^2 over the common length.
pub(super) fn d3_sq(a: &[f64], b: &[f64], c: &[f64], e: &[f64]) -> f64 {
    d3_sq_prefetch(a, b, c, e, &[])
}

/// [`d3_sq`], asking for `pf` to be brought into cache meanwhile.
fn d3_sq_prefetch(a: &[f64], b: &[f64], c: &[f64], e: &[f64], pf: &[f64]) -> f64 {
    match crate::simd::chosen() {
        // SAFETY: `chosen` picks these only on CPUs that have the features.
        #[cfg(target_arch = "x86_64")]
        crate::simd::Isa::Avx512 => unsafe { x86::d3_avx512(a, b, c, e, pf) },
        #[cfg(target_arch = "x86_64")]
        crate::simd::Isa::Avx2 => unsafe { x86::d3_avx2(a, b, c, e, pf) },
        crate::simd::Isa::Portable => d3_body(a, b, c, e, pf),
    }
}

/// The second-difference sums of MULTI factors over the same terms k0..k1 (each with at
/// least k1 terms): one loop on AVX-512, one call per factor elsewhere (the same bits).
fn d2_multi(u: &[f64], ms: [usize; MULTI], k0: usize, k1: usize) -> [f64; MULTI] {
    #[cfg(target_arch = "x86_64")]
    if crate::simd::chosen() == crate::simd::Isa::Avx512 {
        let ys = ms.map(|m| &u[k0 + m..k1 + m]);
        let xs = ms.map(|m| &u[k0 + 2 * m..k1 + 2 * m]);
        // SAFETY: `chosen` picks AVX-512 only on CPUs that have AVX-512F (and so FMA).
        return unsafe { x86::d2_multi_avx512(&u[k0..k1], ys, xs) };
    }
    ms.map(|m| Order::Second.block_sum(u, m, k0, k1, &[]))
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

    /// The sum over output terms k0..k1 of averaging factor m, prefetching `pf`.
    #[inline]
    fn block_sum(self, u: &[f64], m: usize, k0: usize, k1: usize, pf: &[f64]) -> f64 {
        match self {
            Self::Second => d2_sq_prefetch(&u[k0 + 2 * m..k1 + 2 * m], &u[k0 + m..k1 + m], &u[k0..k1], pf),
            Self::Third => d3_sq_prefetch(
                &u[k0 + 3 * m..k1 + 3 * m],
                &u[k0 + 2 * m..k1 + 2 * m],
                &u[k0 + m..k1 + m],
                &u[k0..k1],
                pf,
            ),
        }
    }

    /// The row walk of factor m over the residues r0..r1 (r1 <= m) of its n terms, tile by
    /// tile of [`TILE`] residues: the terms k = j m + r row by row, each row's sum with the
    /// row after next prefetched.
    fn rows_sum(self, u: &[f64], m: usize, n: usize, r0: usize, r1: usize) -> f64 {
        let ahead = (self.span() + 1) * m;
        let mut acc = 0.0;
        for t0 in (r0..r1).step_by(TILE) {
            let width = TILE.min(r1 - t0);
            let mut tile = 0.0;
            for k0 in (t0..n).step_by(m) {
                let k1 = (k0 + width).min(n);
                let pf = u.get(k0 + ahead..(k1 + ahead).min(u.len())).unwrap_or(&[]);
                tile += self.block_sum(u, m, k0, k1, pf);
            }
            acc += tile;
        }
        acc
    }

    /// The shared row walk of `members` (indices into `ms`: the base m0 first, then
    /// multiples q m0) over the base's residues r0..r1: for each tile of [`TILE`] residues r
    /// and row j, member q m0 adds the block of terms k = j m0 + r to the sum of its tile
    /// (j mod q) m0 + r, as its own walk adds the rows of that tile. The sums per member, per
    /// tile, per phase j mod q.
    fn walk_tiles(
        self,
        u: &[f64],
        ms: &[usize],
        members: &[usize],
        terms: impl Fn(usize) -> usize,
        r0: usize,
        r1: usize,
    ) -> Vec<f64> {
        let base = ms[members[0]];
        let qs: Vec<usize> = members.iter().map(|&i| ms[i] / base).collect();
        let ns: Vec<usize> = members.iter().map(|&i| terms(ms[i])).collect();
        let q_max = qs.iter().copied().max().unwrap_or(1);
        let ahead = (self.span() * q_max + 1) * base;
        let tiles = (r1 - r0).div_ceil(TILE);
        // [member][tile][phase]
        let offsets: Vec<usize> = qs.iter().scan(0, |o, &q| Some(std::mem::replace(o, *o + q * tiles))).collect();
        let mut out = vec![0.0; qs.iter().sum::<usize>() * tiles];
        for (t, r) in (r0..r1).step_by(TILE).enumerate() {
            for (j, k0) in (r..ns[0]).step_by(base).enumerate() {
                let end = (k0 + TILE + ahead).min(u.len());
                let mut pf = u.get(k0 + ahead..end).unwrap_or(&[]);
                for (f, &i) in members.iter().enumerate() {
                    if k0 < ns[f] {
                        let k1 = (k0 + TILE).min(ns[f]);
                        out[offsets[f] + t * qs[f] + j % qs[f]] += self.block_sum(u, ms[i], k0, k1, pf);
                        pf = &[];
                    }
                }
            }
        }
        out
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

/// Splits the long factors (indices into `ms`) into row walks: each walk's first member is
/// its base m0, a multiple of [`TILE`], and the others are multiples q m0 whose rows fit
/// [`WALK_BUDGET`]; a factor that fits no walk starts one.
fn walks(ms: &[usize], long: &[usize], order: Order) -> Vec<Vec<usize>> {
    let mut idx = long.to_vec();
    idx.sort_by_key(|&i| ms[i]);
    let mut out: Vec<Vec<usize>> = Vec::new();
    for i in idx {
        let joins = |w: &Vec<usize>| {
            let base = ms[w[0]];
            base.is_multiple_of(TILE)
                && ms[i].is_multiple_of(base)
                && (order.span() * (ms[i] / base) + 1) * TILE <= WALK_BUDGET
        };
        match out.iter_mut().find(|w| joins(w)) {
            Some(w) => w.push(i),
            None => out.push(vec![i]),
        }
    }
    out
}

/// One parallel job: a chunk start..end of a group's terms, the residues r0..r1 (row
/// tiles) of a long factor, or the base's residues r0..r1 of a shared row walk.
enum Job {
    Group { group: usize, start: usize, end: usize },
    Rows { factor: usize, r0: usize, r1: usize },
    Walk { walk: usize, r0: usize, r1: usize },
}

/// The sums of squared differences of every averaging factor in `ms` over its `terms(m)`
/// output terms, in the order of `ms`.
pub(super) fn sums(u: &[f64], ms: &[usize], order: Order, terms: impl Fn(usize) -> usize + Sync) -> Vec<f64> {
    let (long, short): (Vec<usize>, Vec<usize>) = (0..ms.len()).partition(|&i| ms[i] >= COLUMN_MIN);
    let groups: Vec<Vec<usize>> = groups(&short.iter().map(|&i| ms[i]).collect::<Vec<_>>(), order)
        .into_iter()
        .map(|g| g.into_iter().map(|j| short[j]).collect())
        .collect();
    // Every group's chunks in order, then every long factor's row tiles in order.
    let mut jobs: Vec<Job> = Vec::new();
    for (g, members) in groups.iter().enumerate() {
        let n_max = members.iter().map(|&i| terms(ms[i])).max().unwrap_or(0);
        let chunk = chunk_len(members.len());
        jobs.extend((0..n_max).step_by(chunk).map(|start| Job::Group {
            group: g,
            start,
            end: (start + chunk).min(n_max),
        }));
    }
    let step = TILE * TILES_PER_JOB;
    let walks = walks(ms, &long, order);
    for (w, members) in walks.iter().enumerate() {
        let m = ms[members[0]];
        if members.len() == 1 {
            jobs.extend((0..m).step_by(step).map(|r0| Job::Rows { factor: members[0], r0, r1: (r0 + step).min(m) }));
        } else {
            let per = TILE * WALK_TILES_PER_JOB;
            jobs.extend((0..m).step_by(per).map(|r0| Job::Walk { walk: w, r0, r1: (r0 + per).min(m) }));
        }
    }
    let partial: Vec<Vec<f64>> = jobs
        .par_iter()
        .with_max_len(1)
        .map(|job| match *job {
            Job::Group { group, start, end } => group_chunk(u, ms, &groups[group], order, &terms, start, end),
            Job::Rows { factor, r0, r1 } => vec![order.rows_sum(u, ms[factor], terms(ms[factor]), r0, r1)],
            Job::Walk { walk, r0, r1 } => order.walk_tiles(u, ms, &walks[walk], &terms, r0, r1),
        })
        .collect();
    let mut out = vec![0.0; ms.len()];
    // A shared walk's tile sums, per member in the order of its own tiles.
    let mut tiles: Vec<Vec<f64>> = vec![Vec::new(); ms.len()];
    for (job, p) in jobs.iter().zip(&partial) {
        match *job {
            Job::Group { group, .. } => {
                for (&i, v) in groups[group].iter().zip(p) {
                    out[i] += v;
                }
            }
            Job::Rows { factor, .. } => out[factor] += p[0],
            Job::Walk { walk, r0, r1 } => {
                let members = &walks[walk];
                let base = ms[members[0]];
                let mut p = p.iter();
                for &i in members {
                    let t = &mut tiles[i];
                    t.resize(ms[i] / TILE, 0.0);
                    for r in (r0..r1).step_by(TILE) {
                        for phase in 0..ms[i] / base {
                            t[(phase * base + r) / TILE] = *p.next().expect("one sum per member, tile and phase");
                        }
                    }
                }
            }
        }
    }
    // The tiles added as the member's own row walk adds them: in its jobs of TILES_PER_JOB
    // tiles, each job's tiles in order from zero, the jobs in order.
    for (i, t) in tiles.iter().enumerate().filter(|(_, t)| !t.is_empty()) {
        for job in t.chunks(TILES_PER_JOB) {
            out[i] += job.iter().fold(0.0, |acc, v| acc + v);
        }
    }
    out
}

/// The sums of one group's members over the chunk of terms start..end, block by block.
fn group_chunk(
    u: &[f64],
    ms: &[usize],
    members: &[usize],
    order: Order,
    terms: impl Fn(usize) -> usize,
    start: usize,
    end: usize,
) -> Vec<f64> {
    let mut acc = vec![0.0; members.len()];
    let ns: Vec<usize> = members.iter().map(|&i| terms(ms[i])).collect();
    let mut k0 = start;
    while k0 < end {
        let k1 = k0 + BLOCK;
        let mut j = 0;
        // Four members at a time where all have the whole block.
        if order == Order::Second {
            while j + MULTI <= members.len() && ns[j..j + MULTI].iter().all(|&n| n >= k1) {
                let r = d2_multi(u, std::array::from_fn(|t| ms[members[j + t]]), k0, k1);
                for (a, v) in acc[j..j + MULTI].iter_mut().zip(r) {
                    *a += v;
                }
                j += MULTI;
            }
        }
        for (a, (&i, &n)) in acc.iter_mut().zip(members.iter().zip(&ns)).skip(j) {
            let k1 = k1.min(n);
            if k1 > k0 {
                *a += order.block_sum(u, ms[i], k0, k1, &[]);
            }
        }
        k0 += BLOCK;
    }
    acc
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

    /// `sums` on a pool whose threads run the instruction set `isa`.
    fn sums_with(isa: crate::simd::Isa, u: &[f64], ms: &[usize], order: Order) -> Vec<f64> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .start_handler(move |_| crate::simd::FORCE.with(|f| f.set(Some(isa))))
            .build()
            .expect("pool");
        let span = order.span();
        pool.install(|| sums(u, ms, order, |m| u.len() - span * m))
    }

    #[test]
    fn every_instruction_set_gives_the_same_bits() {
        // Short factors (groups, four at a time on AVX-512, with members that run out of
        // terms inside a block), long ones (row walk), odd lengths.
        for seed in 0..3 {
            let u = data(400_001 + seed as usize * 37, seed);
            let ms: Vec<usize> = vec![1, 2, 3, 4, 5, 7, 17, 1000, 1001, 1002, 1003, 1004, 40_000, 131_072, 133_333];
            for order in [Order::Second, Order::Third] {
                let want = sums_with(crate::simd::Isa::Portable, &u, &ms, order);
                for isa in crate::simd::available() {
                    let got = sums_with(isa, &u, &ms, order);
                    for ((g, w), m) in got.iter().zip(&want).zip(&ms) {
                        assert_eq!(g.to_bits(), w.to_bits(), "{isa:?} {order:?} m {m}: {g} vs {w}");
                    }
                }
            }
        }
    }

    /// Long factors that share a row walk (multiples of the shortest) get the bits of their
    /// own walks, one per factor, on every instruction set; those that fit no walk (not a
    /// multiple, or too far a multiple) walk alone.
    #[test]
    fn a_shared_row_walk_gives_each_factor_its_own_walks_bits() {
        let base = COLUMN_MIN;
        let ms = vec![base, 2 * base, 3 * base, 5 * base + TILE, 4 * base, 6 * base];
        for (seed, order) in [(11, Order::Second), (12, Order::Third)] {
            let span = order.span();
            let u = data(span * 6 * base + 5_003 + seed as usize, seed);
            let terms = |m: usize| u.len() - span * m;
            let long: Vec<usize> = (0..ms.len()).collect();
            let w = walks(&ms, &long, order);
            assert_eq!(w[0], vec![0, 1, 2, 4, 5], "{order:?}: the multiples of the base share its walk");
            assert_eq!(w[1], vec![3]);
            let own = |m: usize| {
                let step = TILE * TILES_PER_JOB;
                (0..m).step_by(step).fold(0.0, |acc, r0| acc + order.rows_sum(&u, m, terms(m), r0, (r0 + step).min(m)))
            };
            for isa in crate::simd::available() {
                let got = sums_with(isa, &u, &ms, order);
                for (g, &m) in got.iter().zip(&ms) {
                    let want = crate::simd::FORCE.with(|f| {
                        f.set(Some(isa));
                        let w = own(m);
                        f.set(None);
                        w
                    });
                    assert_eq!(g.to_bits(), want.to_bits(), "{isa:?} {order:?} m {m}: {g} vs {want}");
                }
            }
        }
        // The budget: a multiple whose rows would not fit in it starts a walk of its own.
        let far = Order::Second;
        let q = (WALK_BUDGET / TILE - 1) / far.span();
        let w = walks(&[base, q * base, (q + 1) * base], &[0, 1, 2], far);
        assert_eq!(w, vec![vec![0, 1], vec![2]]);
    }

    #[test]
    fn blocked_sums_match_a_plain_loop() {
        let u = data(600_001, 7);
        let ms: Vec<usize> =
            vec![1, 2, 3, 5, 8, 100, 4096, 4097, 9000, 20_000, 50_000, 99_000, 131_072, 150_001, 199_999];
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
