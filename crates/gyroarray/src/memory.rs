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
