//! Memory for long records: vectors whose pages the kernel may back with huge pages.

/// A vector for a long record, with room for `capacity` values, whose pages the kernel may
/// back with transparent huge pages (Linux, `madvise`): filling 80 MB then costs a few dozen
/// page faults instead of 20,000 (measured on this project's machine: 32 ms instead of 53 ms
/// to read 80 MB). Elsewhere, or for short records, a plain vector.
pub fn long_vec(capacity: usize) -> Vec<f64> {
    let v: Vec<f64> = Vec::with_capacity(capacity);
    #[cfg(target_os = "linux")]
    {
        const HUGE: usize = 1 << 21;
        let p = v.as_ptr() as usize;
        let (start, end) = (p.div_ceil(HUGE) * HUGE, (p + capacity * 8) / HUGE * HUGE);
        if capacity >= 4 * HUGE / 8 && end > start {
            // SAFETY: [start, end) lies inside the vector's own allocation; MADV_HUGEPAGE
            // only advises the kernel and never changes the memory's contents or validity.
            // Failure (e.g. no THP support) is harmless and ignored.
            unsafe {
                libc::madvise(start as *mut libc::c_void, end - start, libc::MADV_HUGEPAGE);
            }
        }
    }
    v
}

/// [`long_vec`] of `len` zeros (room for `capacity`, at least `len`), the zeros written by
/// every core at once: the kernel clears a fresh page when it is first written, and for a long
/// record that clearing was half of a whole `allan` run on one core (80 MB of f64: the page
/// faults and the zeros split across the cores instead). The values are the same zeros
/// whatever the number of threads.
pub fn zeroed_long_vec(len: usize, capacity: usize) -> Vec<f64> {
    use rayon::prelude::*;
    let mut v = long_vec(capacity.max(len));
    // 2 MiB a task: one huge page each.
    const CHUNK: usize = (1 << 21) / 8;
    if len < 4 * CHUNK {
        v.resize(len, 0.0);
        return v;
    }
    v.spare_capacity_mut()[..len].par_chunks_mut(CHUNK).for_each(|c| {
        c.fill(std::mem::MaybeUninit::new(0.0));
    });
    // SAFETY: the first `len` values were just written (each chunk filled whole), and `len`
    // is within the capacity.
    unsafe { v.set_len(len) };
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zeroed_vectors_are_zeros_of_the_length_asked() {
        for (len, cap) in [(0, 0), (5, 9), (1 << 20, (1 << 20) + 1), (3_000_001, 3_000_002), (10, 3)] {
            let v = zeroed_long_vec(len, cap);
            assert_eq!(v.len(), len);
            assert!(v.capacity() >= cap.max(len));
            assert!(v.iter().all(|x| x.to_bits() == 0));
        }
    }
}
