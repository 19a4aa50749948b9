//! Power spectra of rate records, and what a sensor's low-pass looks like in them.
//!
//! [`welch`] is Welch's averaged periodogram as `scipy.signal.welch` computes it by default
//! (periodic Hann window, 50% overlap, each segment's mean removed, one-sided density in
//! unit^2/Hz), with the degrees of freedom of each bin (Welch 1967: the K overlapping segments'
//! periodograms are correlated by rho^2 = 1/36 between neighbours, the window's overlap
//! sum_(n < L/2) w_n w_(n+L/2) being 1/6 of sum w_n^2, so nu = 2K / (1 + 2/36 (K-1)/K)).
//! [`lowpass`] fits a first-order low-pass to a spectrum at rest and says whether one is seen.

pub mod lowpass;

pub use lowpass::{LowPassEstimate, LowPassFit, NotSeen, estimate_lowpass};

use realfft::RealFftPlanner;

/// A one-sided power spectral density.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Spectrum {
    /// Sample rate of the record, Hz.
    pub rate_hz: f64,
    /// Frequencies of the bins, Hz (0 to the Nyquist frequency, `seg / 2 + 1` of them).
    pub freqs_hz: Vec<f64>,
    /// The density at each bin, unit^2/Hz.
    pub psd: Vec<f64>,
    /// Segments averaged.
    pub segments: usize,
    /// Equivalent degrees of freedom of each bin's estimate (chi-square), between the DC and
    /// Nyquist bins.
    pub dof: f64,
}

/// The segment length [`welch`] uses for a record of `len` samples at `rate_hz` when it looks
/// for a sensor's low-pass: a power of two giving bins of 0.1 Hz or finer (so that even a 1 Hz
/// corner has a decade of bins below it), but 16 segments from the record where it allows, and
/// at least 256 samples. None when the record holds fewer than 8 overlapping segments of 256
/// (1,152 samples).
pub fn segment_length(len: usize, rate_hz: f64) -> Option<usize> {
    if len < 1152 || !(rate_hz.is_finite() && rate_hz > 0.0) {
        return None;
    }
    let want = (rate_hz / 0.1).ceil().max(256.0) as usize;
    let fine = want.next_power_of_two();
    // 16 segments at 50% overlap need 8.5 segment lengths.
    let most = prev_power_of_two(len * 2 / 17).max(256);
    Some(fine.min(most))
}

fn prev_power_of_two(n: usize) -> usize {
    if n == 0 { 0 } else { 1 << (usize::BITS - 1 - n.leading_zeros()) }
}

/// Welch's averaged periodogram of `x` at `rate_hz` with segments of `seg` samples (see the
/// module docs). None when `x` holds less than one segment, `seg` is below 4 or `x` has a
/// value that is not finite.
pub fn welch(x: &[f64], rate_hz: f64, seg: usize) -> Option<Spectrum> {
    if seg < 4 || x.len() < seg || x.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let step = seg / 2;
    let segments = (x.len() - seg) / step + 1;
    let window: Vec<f64> =
        (0..seg).map(|n| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * n as f64 / seg as f64).cos()).collect();
    let wss: f64 = window.iter().map(|w| w * w).sum();
    let mut planner = RealFftPlanner::<f64>::new();
    let fft = planner.plan_fft_forward(seg);
    let mut buf = fft.make_input_vec();
    let mut out = fft.make_output_vec();
    let mut scratch = fft.make_scratch_vec();
    let bins = seg / 2 + 1;
    let mut acc = vec![0.0; bins];
    for s in 0..segments {
        let part = &x[s * step..s * step + seg];
        let mean = part.iter().sum::<f64>() / seg as f64;
        for ((b, v), w) in buf.iter_mut().zip(part).zip(&window) {
            *b = (v - mean) * w;
        }
        fft.process_with_scratch(&mut buf, &mut out, &mut scratch).ok()?;
        for (a, c) in acc.iter_mut().zip(&out) {
            *a += c.norm_sqr();
        }
    }
    let scale = 1.0 / (rate_hz * wss * segments as f64);
    let psd: Vec<f64> = acc
        .iter()
        .enumerate()
        .map(|(k, a)| a * scale * if k == 0 || (seg.is_multiple_of(2) && k == bins - 1) { 1.0 } else { 2.0 })
        .collect();
    let k = segments as f64;
    let dof = 2.0 * k / (1.0 + 2.0 / 36.0 * (k - 1.0) / k);
    Some(Spectrum {
        rate_hz,
        freqs_hz: (0..bins).map(|i| i as f64 * rate_hz / seg as f64).collect(),
        psd,
        segments,
        dof,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// White noise of variance s^2 has the one-sided density 2 s^2 / fs; the Welch estimate's
    /// scatter matches its degrees of freedom.
    #[test]
    fn white_noise_level_and_scatter() {
        for seed in 1..4 {
            let mut s = crate::rng::Stream::new(seed, 7, 0);
            let sigma = 0.3;
            let x: Vec<f64> = (0..200_000).map(|_| sigma * s.normal()).collect();
            let sp = welch(&x, 100.0, 1024).expect("a spectrum");
            let inner = &sp.psd[2..sp.psd.len() - 2];
            let mean = inner.iter().sum::<f64>() / inner.len() as f64;
            let want = 2.0 * sigma * sigma / 100.0;
            assert!((mean / want - 1.0).abs() < 0.01, "seed {seed}: {mean} vs {want}");
            // The bins' relative variance is 2 / nu.
            let var = inner.iter().map(|p| (p / mean - 1.0).powi(2)).sum::<f64>() / inner.len() as f64;
            assert!((var * sp.dof / 2.0 - 1.0).abs() < 0.15, "seed {seed}: {var} vs {}", 2.0 / sp.dof);
        }
    }

    #[test]
    fn segment_lengths() {
        assert_eq!(segment_length(150_000, 100.0), Some(1024));
        assert_eq!(segment_length(3_600_000, 1000.0), Some(16384));
        assert_eq!(segment_length(10_000, 1000.0), Some(1024));
        assert_eq!(segment_length(1000, 100.0), None);
        assert!(welch(&[1.0, f64::NAN, 2.0, 3.0], 1.0, 4).is_none());
    }
}
