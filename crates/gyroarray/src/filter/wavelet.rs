//! Wavelet threshold denoising of an array: offline over the whole series
//! ([`WaveletSmoother`]), or in real time over a sliding window ([`CausalWavelet`]).

use super::{Denoiser, FilterError, Fuser, SampleError, Smoother, check_columns, fuse_series};
use crate::ConfigError;
use crate::fusion::Weights;
use crate::wavelet::{DenoiseConfig, WaveletDenoiser};

/// Wavelet threshold denoising of the array's weighted average, offline: the whole series is
/// denoised at once (the transform planned for its length, once per length). A gyro missing
/// (NaN) is left out of the average; a sample with every gyro missing takes the last average.
#[derive(Debug, Clone)]
pub struct WaveletSmoother {
    weights: Weights,
    config: DenoiseConfig,
    denoiser: Option<WaveletDenoiser>,
    fused: Vec<f64>,
}

impl WaveletSmoother {
    /// A smoother of the array fused with `weights`, denoised as `config` says. The
    /// configuration is checked against each series' length when it is planned for it
    /// ([`FilterError::Unfit`] when it does not suit).
    pub fn new(weights: Weights, config: &DenoiseConfig) -> Self {
        Self { weights, config: config.clone(), denoiser: None, fused: Vec::new() }
    }

    /// The denoiser of the last series (its level and thresholds), None before the first.
    pub fn last(&self) -> Option<&WaveletDenoiser> {
        self.denoiser.as_ref()
    }
}

impl Smoother for WaveletSmoother {
    fn width(&self) -> usize {
        self.weights.len()
    }

    fn process_into(&mut self, cols: &[&[f64]], out: &mut [f64]) -> Result<(), SampleError> {
        let len = check_columns(cols, self.weights.len(), out.len())?;
        let x = fuse_series(&self.weights, cols, &mut self.fused)?;
        if self.denoiser.as_ref().is_none_or(|d| d.len() != len) {
            let d = WaveletDenoiser::new(&self.config, len).map_err(|e| SampleError::shape(FilterError::Unfit(e)))?;
            self.denoiser = Some(d);
        }
        let Some(d) = self.denoiser.as_mut() else { unreachable!("planned above") };
        if d.denoise_into(x, out).is_err() {
            unreachable!("the plan fits the series, and the fused series is finite");
        }
        Ok(())
    }

    fn as_any(&self) -> &dyn std::any::Any {
        self
    }
}

/// Wavelet threshold denoising of the array's weighted average, causal: at each step the last
/// W samples are denoised (the plan is made once) and the output is the denoised sample D
/// steps back (0 <= D < W). A larger D puts the output away from the window's edge, where
/// wavelet denoising is worst, at the price of D samples of delay.
///
/// Once W samples have come, the output at step k is exactly
/// `WaveletDenoiser::denoise(x[k-W+1 ..= k])[W-1-D]`; before that it is the (fused) sample
/// D steps back (the first sample while there is none).
#[derive(Debug, Clone)]
pub struct CausalWavelet {
    fuser: Fuser,
    denoiser: WaveletDenoiser,
    delay: usize,
    ring: Vec<f64>,
    head: usize,
    seen: usize,
    window: Vec<f64>,
    out: Vec<f64>,
}

impl CausalWavelet {
    /// A real-time denoiser over windows of `window` samples with output delay `delay`.
    pub fn new(weights: Weights, config: &DenoiseConfig, window: usize, delay: usize) -> Result<Self, ConfigError> {
        if delay >= window {
            return Err(ConfigError::invalid(
                "causal_delay",
                format!("a delay of {delay} needs a window longer than {delay}"),
            ));
        }
        // The window is the length of the signals the denoiser sees: too short a window is a
        // bad window.
        let denoiser = WaveletDenoiser::new(config, window).map_err(|e| match e {
            ConfigError::TooShort { .. } => e.renamed("causal_window"),
            e => e,
        })?;
        Ok(Self {
            fuser: Fuser::new(weights),
            denoiser,
            delay,
            ring: vec![0.0; window],
            head: 0,
            seen: 0,
            window: vec![0.0; window],
            out: vec![0.0; window],
        })
    }

    /// The window W, in samples.
    pub fn window(&self) -> usize {
        self.ring.len()
    }
}

impl Denoiser for CausalWavelet {
    fn width(&self) -> usize {
        self.fuser.width()
    }

    fn step(&mut self, z: &[f64]) -> Result<f64, FilterError> {
        let Some(v) = self.fuser.fuse(z)? else {
            return Ok(f64::NAN);
        };
        let w = self.ring.len();
        self.ring[self.head] = v;
        self.head = (self.head + 1) % w;
        self.seen += 1;
        if self.seen < w {
            // Not a full window yet: the raw sample D back (or the first).
            let back = self.delay.min(self.seen - 1);
            return Ok(self.ring[(self.head + w - 1 - back) % w]);
        }
        let (older, newer) = self.ring.split_at(self.head);
        self.window[..newer.len()].copy_from_slice(newer);
        self.window[newer.len()..].copy_from_slice(older);
        if self.denoiser.denoise_into(&self.window, &mut self.out).is_err() {
            unreachable!("the window is full and its samples finite");
        }
        Ok(self.out[w - 1 - self.delay])
    }

    fn delay(&self) -> usize {
        self.delay
    }

    fn reset(&mut self) {
        self.fuser.reset();
        self.head = 0;
        self.seen = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Stream;
    use crate::wavelet::{Transform, Wavelet};

    #[test]
    fn each_output_is_the_offline_denoiser_on_its_window() {
        let mut s = Stream::new(21, 0, 0);
        let x: Vec<f64> = (0..600).map(|k| (k as f64 * 0.05).sin() + 0.3 * s.normal()).collect();
        let base = DenoiseConfig::new(Wavelet::new("db4").expect("db4"));
        for (cfg, w, d) in [
            (base.clone(), 64, 0),
            (base.clone(), 64, 20),
            (DenoiseConfig { transform: Transform::Swt, level: Some(3), ..base.clone() }, 128, 5),
        ] {
            let mut f = CausalWavelet::new(Weights::equal(1).expect("1"), &cfg, w, d).expect("ok");
            let mut offline = WaveletDenoiser::new(&cfg, w).expect("ok");
            assert_eq!(f.delay(), d);
            for (k, &v) in x.iter().enumerate() {
                let y = f.step(&[v]).expect("finite");
                let want = if k + 1 >= w {
                    offline.denoise(&x[k + 1 - w..=k]).expect("ok")[w - 1 - d]
                } else {
                    x[k.saturating_sub(d)]
                };
                assert_eq!(y, want, "W={w} D={d} k={k}");
            }
        }
        let e = CausalWavelet::new(Weights::equal(1).expect("1"), &base, 64, 64).expect_err("delay");
        assert_eq!(e.field(), "causal_delay");
        let e = CausalWavelet::new(Weights::equal(1).expect("1"), &base, 4, 0).expect_err("short");
        assert_eq!(e.field(), "causal_window");
    }
}
