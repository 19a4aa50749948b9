//! Memory for long records: vectors whose pages the kernel may back with huge pages.

/// A vector for a long record, with room for `capacity` values, whose pages the kernel may
/// back with transparent huge pages (Linux, `madvise`): filling 80 MB then costs a few dozen
/// page faults instead of 20,000 (measured on this project's machine: 32 ms instead of 53 ms
/// to read 80 MB). Elsewhere, or for short records, a plain vector.
pub fn long_vec(capacity: usize) -> Vec<f64> {
    let v: Vec<f64> = Vec::with_capacity(capacity);
    advise_huge(v.as_ptr(), capacity, LONG);
    v
}

/// A long record of `len` zeros ([`long_vec`]'s huge pages), its pages faulted in on every
/// core at once rather than by the one thread that first writes them.
///
/// Fresh memory costs more than its copy: the kernel clears each page on its first write, and
/// in a virtual machine the host backs it then as well. Reading an 80 MB raw file into a vector
/// grown as it filled spent 36% of a whole `allan --taus octave` run clearing pages, on one
/// thread, in a memset (the growth's zeros) that the read then overwrote. Here the zeros come
/// from the allocator already cleared (`alloc_zeroed`: fresh pages, no memset), and one write
/// per 4 KiB page on each core's share faults them in parallel.
pub fn zeroed_long_vec(len: usize) -> Vec<f64> {
    zeroed_huge(len, LONG)
}

/// [`zeroed_long_vec`] for a record about to be read into it whole, in huge pages from one
/// whole huge page on: reading 1e6 samples (8 MB, short of [`long_vec`]'s four huge pages)
/// into 4 KiB pages took 5-9 ms of page faults, in huge pages 2 ms. Only here: with the
/// lower limit for every long vector, `denoise` (many vectors of a few MB) ran 6-9% slower
/// (`bench/compare_commits.sh`, 11 alternating runs).
pub fn zeroed_record(len: usize) -> Vec<f64> {
    zeroed_huge(len, 1)
}

/// A record of `len` values filled in order by `fill`, which is handed its consecutive pieces
/// (of [`PIECE`] values, the last one shorter) and says whether to go on (`Ok(false)` stops:
/// the values after stay zero). The pages are [`zeroed_record`]'s, but a second thread faults
/// them in just ahead of `fill` instead of all of them before it starts: a read of the
/// record, one core copying from the kernel's cache, then no longer waits for the kernel to
/// clear the pages first. Where rayon has one thread (`RAYON_NUM_THREADS=1`, which keeps a
/// run on one core) or the record is short, the pages are faulted in first, as
/// [`zeroed_record`] does.
pub fn filled_record<E>(len: usize, mut fill: impl FnMut(&mut [f64]) -> Result<bool, E>) -> Result<Vec<f64>, E> {
    if len < 4 * PIECE || rayon::current_num_threads() < 2 {
        let mut v = zeroed_record(len);
        for piece in v.chunks_mut(PIECE) {
            if !fill(piece)? {
                break;
            }
        }
        return Ok(v);
    }
    let mut v = vec![0.0f64; len];
    advise_huge(v.as_ptr(), len, 1);
    std::thread::scope(|s| {
        // Room for every piece: the helper never waits on the reader. Once the reader is done
        // (or failed) the receiver is gone, and the helper stops at its next piece.
        let (tx, rx) = std::sync::mpsc::sync_channel::<&mut [f64]>(len.div_ceil(PIECE));
        let pieces = v.chunks_mut(PIECE);
        s.spawn(move || {
            for piece in pieces {
                fault_in(piece);
                if tx.send(piece).is_err() {
                    break;
                }
            }
        });
        for piece in rx {
            if !fill(piece)? {
                break;
            }
        }
        Ok(())
    })?;
    Ok(v)
}

/// The values of a piece of [`filled_record`]: a huge page.
pub const PIECE: usize = (1 << 21) / 8;

/// One write per 4 KiB page of `x`, which faults its pages in (their zeros written again).
fn fault_in(x: &mut [f64]) {
    const PAGE: usize = 4096 / 8;
    for v in x.iter_mut().step_by(PAGE) {
        // Volatile: a plain store of zero into memory known to be zero may be dropped by the
        // compiler, and the page would then fault later, where it is first written.
        // SAFETY: `v` is a valid, aligned, exclusive reference.
        unsafe { std::ptr::write_volatile(v, 0.0) };
    }
}

/// Huge pages a [`long_vec`] must span, at least, to be advised into them.
const LONG: usize = 4;

/// `len` zeros, advised into huge pages where they span `min_huge` of them, faulted in on
/// every core.
fn zeroed_huge(len: usize, min_huge: usize) -> Vec<f64> {
    use rayon::prelude::*;
    let mut v = vec![0.0f64; len];
    advise_huge(v.as_ptr(), len, min_huge);
    // A huge page of values per task.
    if len >= 4 * PIECE {
        v.par_chunks_mut(PIECE).for_each(fault_in);
    }
    v
}

/// Advises the kernel to back the huge-page-aligned part of `capacity` values at `ptr` with
/// transparent huge pages (Linux; a no-op elsewhere) where they span `min_huge` huge pages.
fn advise_huge(ptr: *const f64, capacity: usize, min_huge: usize) {
    #[cfg(target_os = "linux")]
    {
        const HUGE: usize = 1 << 21;
        let p = ptr as usize;
        let (start, end) = (p.div_ceil(HUGE) * HUGE, (p + capacity * 8) / HUGE * HUGE);
        if capacity >= min_huge * HUGE / 8 && end > start {
            // SAFETY: [start, end) lies inside the allocation the caller owns; MADV_HUGEPAGE
            // only advises the kernel and never changes the memory's contents or validity.
            // Failure (e.g. no THP support) is harmless and ignored.
            unsafe {
                libc::madvise(start as *mut libc::c_void, end - start, libc::MADV_HUGEPAGE);
            }
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = (ptr, capacity, min_huge);
}

/// Whether `check` holds for every part of `x`, the parts checked on every core for a long
/// record: parts of [`PART`] values, each overlapping the next by one value (so that a check
/// of neighbours sees every pair), the whole record at once when it is short. For a check
/// that holds for a slice exactly when it holds for every such part, the answer of
/// `check(x)`; a pass over memory that one core cannot stream at its full speed.
pub fn all_parts(x: &[f64], check: impl Fn(&[f64]) -> bool + Sync) -> bool {
    use rayon::prelude::*;
    if x.len() <= 4 * PART {
        return check(x);
    }
    (0..x.len().div_ceil(PART)).into_par_iter().all(|i| check(&x[i * PART..((i + 1) * PART + 1).min(x.len())]))
}

/// The values per part of [`all_parts`].
pub const PART: usize = 1 << 16;

#[cfg(test)]
mod tests {
    use super::*;

    /// A check of neighbours by parts sees every pair, a check of values every value: the
    /// answer of the check on the whole record, with the one bad pair or value anywhere,
    /// part borders included (a record of 9.5 parts).
    #[test]
    fn parts_see_every_value_and_pair() {
        let len = 19 * PART / 2;
        let x: Vec<f64> = (0..len).map(|k| k as f64).collect();
        let unequal = |c: &[f64]| c.windows(2).fold(true, |ok, p| ok & (p[0] != p[1]));
        let finite = |c: &[f64]| c.iter().all(|v| v.is_finite());
        assert!(all_parts(&x, unequal) && all_parts(&x, finite));
        let mut s = crate::rng::Stream::new(3, 0, 0);
        let spots = [0, 1, PART - 1, PART, PART + 1, 5 * PART, len - 2, len - 1];
        for at in spots.into_iter().chain((0..8).map(|_| (s.uniform() * (len - 1) as f64) as usize)) {
            let mut y = x.clone();
            let p = at.min(len - 2);
            y[p + 1] = y[p];
            assert!(!unequal(&y) && !all_parts(&y, unequal), "pair at {p}");
            let mut z = x.clone();
            z[at] = f64::NAN;
            assert!(!all_parts(&z, finite), "value at {at}");
        }
        // A short record is checked whole.
        assert!(!all_parts(&[1.0, 1.0], unequal));
        for zeros in [zeroed_long_vec(3 * PART), zeroed_record(3 * PART), zeroed_record(20 * PART)] {
            assert!(zeros.len() % PART == 0 && zeros.iter().all(|&v| v.to_bits() == 0));
        }
    }

    /// `fill` gets the record's pieces in order, each whole and of zeros, on the helper's path
    /// (a long record) and on the short one; what it writes stays, a stop leaves the rest zero,
    /// and its error comes back (the helper stops, nothing waits).
    #[test]
    fn a_filled_record_hands_out_its_pieces_in_order() {
        for len in [PIECE + 7, 5 * PIECE + 7] {
            let mut next = 0usize;
            let v = filled_record(len, |p: &mut [f64]| -> Result<bool, ()> {
                assert!(p.iter().all(|&x| x.to_bits() == 0));
                assert_eq!(p.len(), PIECE.min(len - next));
                for x in p.iter_mut() {
                    *x = next as f64;
                    next += 1;
                }
                Ok(next < 2 * PIECE + 3)
            })
            .unwrap();
            let filled = len.min(3 * PIECE);
            assert_eq!(v.len(), len);
            assert!(v[..filled].iter().enumerate().all(|(k, &x)| x == k as f64), "{len}");
            assert!(v[filled..].iter().all(|&x| x.to_bits() == 0), "{len}");
            let mut calls = 0;
            let e = filled_record(len, |_| {
                calls += 1;
                if calls == 2 { Err(calls) } else { Ok(true) }
            });
            assert_eq!(e, Err(2));
        }
    }
}
