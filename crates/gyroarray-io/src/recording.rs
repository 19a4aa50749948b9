//! Rate recordings: the channels a reader produced, and the vectors that hold long ones.

use std::path::PathBuf;

/// Channels of rate data sampled together.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Recording {
    /// Where it came from (for messages).
    pub source: PathBuf,
    /// Channel names.
    pub names: Vec<String>,
    /// One vector of samples per channel.
    pub channels: Vec<Vec<f64>>,
    /// Sample rate, Hz.
    pub rate_hz: f64,
    /// The time stamps, s since the first, when the reader was asked to keep them.
    pub times: Option<Vec<f64>>,
    /// The first time stamp, s, when there are stamps (`times` and the steps are relative to it).
    pub origin_s: Option<f64>,
    /// The time stamps' steps and gaps, when the recording has time stamps.
    pub steps: Option<crate::TimeSteps>,
}

impl Recording {
    /// Channels `channels` named `names`, sampled at `rate_hz`, from `source`; no time stamps.
    pub fn new(source: PathBuf, names: Vec<String>, channels: Vec<Vec<f64>>, rate_hz: f64) -> Self {
        Self { source, names, channels, rate_hz, times: None, origin_s: None, steps: None }
    }

    /// The channels as slices, one per channel: the layout every batch filter and analysis
    /// of the engine takes.
    pub fn columns(&self) -> Vec<&[f64]> {
        self.channels.iter().map(Vec::as_slice).collect()
    }

    /// Samples per channel.
    pub fn len(&self) -> usize {
        self.channels.first().map_or(0, Vec::len)
    }

    /// True when there are no samples.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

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
