//! Wavelet threshold denoising, offline: decimated (DWT), translation invariant (SWT), or
//! cycle-spun DWT.

use super::dwt::Scratch;
use super::threshold::noise_sigma;
use super::{Coeffs, Mode, Plan, Rule, Thresholding, Wavelet, WaveletError, iswt, max_level, swt};
use crate::ConfigError;

/// Which transform the thresholds act on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Transform {
    /// The decimated transform (`wavedec` / `waverec`).
    #[default]
    Dwt,
    /// The stationary transform (`swt` / `iswt`): translation invariant, periodic at the
    /// ends. A length that is not a multiple of 2^level is first extended at the end
    /// (symmetric), and the output cut back.
    Swt,
}

crate::named::named_enum!(Transform, "transform", "transform", { Dwt => "dwt", Swt => "swt" });

/// Where the noise level of each band comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum NoiseLevel {
    /// One sigma from the finest details `cD_1`, for every band (white noise; the default).
    #[default]
    Finest,
    /// A sigma per band from its own details (coloured noise).
    PerLevel,
}

crate::named::named_enum!(NoiseLevel, "noise", "noise level", { Finest => "finest", PerLevel => "per-level" });

/// Everything that defines an offline wavelet denoiser.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct DenoiseConfig {
    /// The wavelet.
    pub wavelet: Wavelet,
    /// The extension mode (DWT only; the SWT is periodic).
    pub mode: Mode,
    /// Decomposition level; None: the deepest useful one ([`max_level`]).
    pub level: Option<usize>,
    /// The threshold rule.
    pub rule: Rule,
    /// How coefficients are shrunk.
    pub thresholding: Thresholding,
    /// Where sigma comes from.
    pub noise: NoiseLevel,
    /// DWT or SWT.
    pub transform: Transform,
    /// Cycle spinning (DWT): the average over this many circular shifts 0..S of the signal
    /// (1 = none).
    pub shifts: usize,
}

impl DenoiseConfig {
    /// PyWavelets' usual recipe: `wavelet`, symmetric, the deepest level, universal soft
    /// thresholds from the finest details' noise, approximation untouched.
    pub fn new(wavelet: Wavelet) -> Self {
        Self {
            wavelet,
            mode: Mode::Symmetric,
            level: None,
            rule: Rule::Universal,
            thresholding: Thresholding::Soft,
            noise: NoiseLevel::Finest,
            transform: Transform::Dwt,
            shifts: 1,
        }
    }
}

/// An offline denoiser planned for one signal length; run it on many signals of that length
/// without allocating.
#[derive(Debug, Clone)]
pub struct WaveletDenoiser {
    config: DenoiseConfig,
    n: usize,
    level: usize,
    plan: Option<Plan>,
    coeffs: Option<Coeffs>,
    scratch: Scratch,
    sort: Vec<f64>,
    shifted: Vec<f64>,
    part: Vec<f64>,
    thresholds: Vec<f64>,
}

impl WaveletDenoiser {
    /// A denoiser for signals of `n` samples.
    pub fn new(config: &DenoiseConfig, n: usize) -> Result<Self, ConfigError> {
        if n < 2 {
            return Err(ConfigError::too_short(n, format!("{n} samples: wavelet denoising needs at least 2")));
        }
        if config.shifts == 0 || config.shifts > n {
            return Err(ConfigError::invalid("shifts", format!("{} shifts: 1..={n} expected", config.shifts)));
        }
        let f = config.wavelet.len();
        let max = max_level(n, f);
        let level = config.level.unwrap_or(max);
        if config.level == Some(0) {
            return Err(ConfigError::invalid("level", "level 0 leaves nothing to threshold; 1 or more expected"));
        }
        if level == 0 {
            return Err(ConfigError::too_short(
                n,
                format!("{n} samples are too few for {} ({f} taps): at least {} needed", config.wavelet.name(), f - 1),
            ));
        }
        let (plan, coeffs) = match config.transform {
            Transform::Dwt => {
                let plan = Plan::new(config.wavelet.clone(), config.mode, n, Some(level))?;
                let coeffs = plan.coeffs();
                (Some(plan), Some(coeffs))
            }
            Transform::Swt => {
                if level > max {
                    return Err(ConfigError::invalid(
                        "level",
                        format!(
                            "level {level} is above the maximum {max} for {n} samples with {}",
                            config.wavelet.name()
                        ),
                    ));
                }
                if config.shifts != 1 {
                    return Err(ConfigError::invalid("shifts", "the stationary transform is already shift invariant"));
                }
                (None, None)
            }
        };
        // The plan's two intermediate buffers are made only if a run needs them (see
        // `dwt_denoise`).
        let scratch = Scratch::default();
        // The longest band sorted (the finest details, about n / 2, or for the stationary
        // transform a whole band), also holding every other intermediate approximation of
        // the transform; faulted in now, on every core.
        let longest = match (&plan, &coeffs) {
            (Some(p), Some(c)) => (0..c.len()).map(|k| c.get(k).len()).max().unwrap_or(0).max(p.buffer_lens()[1]),
            _ => n,
        };
        let mut sort = crate::memory::zeroed_long_vec(longest);
        sort.clear();
        Ok(Self {
            config: config.clone(),
            n,
            level,
            plan,
            coeffs,
            scratch,
            sort,
            shifted: vec![0.0; if config.shifts > 1 { n } else { 0 }],
            part: vec![0.0; if config.shifts > 1 { n } else { 0 }],
            thresholds: vec![0.0; level],
        })
    }

    /// The configuration.
    pub fn config(&self) -> &DenoiseConfig {
        &self.config
    }

    /// The decomposition level used.
    pub fn level(&self) -> usize {
        self.level
    }

    /// Signal length.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Never true.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// The thresholds of the last run, finest level first (for cycle spinning, the last
    /// shift's).
    pub fn thresholds(&self) -> &[f64] {
        &self.thresholds
    }

    /// Denoises `x` into `out` (both `len()` samples).
    pub fn denoise_into(&mut self, x: &[f64], out: &mut [f64]) -> Result<(), WaveletError> {
        if x.len() != self.n {
            return Err(WaveletError::Length { expected: self.n, got: x.len() });
        }
        if out.len() != self.n {
            return Err(WaveletError::Output { expected: self.n, got: out.len() });
        }
        // A vectorised pass; the first bad value looked for only when there is one.
        if !crate::memory::all_parts(x, |x| x.iter().fold(true, |ok, v| ok & v.is_finite()))
            && let Some((index, &value)) = x.iter().enumerate().find(|(_, v)| !v.is_finite())
        {
            return Err(WaveletError::NotFinite { index, value });
        }
        match self.config.transform {
            Transform::Swt => self.swt_denoise(x, out),
            Transform::Dwt if self.config.shifts == 1 => self.dwt_denoise(x, out),
            Transform::Dwt => {
                // Cycle spinning: shift, denoise, shift back, average.
                let (n, s) = (self.n, self.config.shifts);
                let mut shifted = std::mem::take(&mut self.shifted);
                let mut part = std::mem::take(&mut self.part);
                out.fill(0.0);
                for k in 0..s {
                    shifted[..n - k].copy_from_slice(&x[k..]);
                    shifted[n - k..].copy_from_slice(&x[..k]);
                    self.dwt_denoise(&shifted, &mut part)?;
                    for (i, &v) in part.iter().enumerate() {
                        out[(i + k) % n] += v;
                    }
                }
                for v in out.iter_mut() {
                    *v /= s as f64;
                }
                self.shifted = shifted;
                self.part = part;
                Ok(())
            }
        }
    }

    /// [`WaveletDenoiser::denoise_into`] into a new vector.
    pub fn denoise(&mut self, x: &[f64]) -> Result<Vec<f64>, WaveletError> {
        let mut out = vec![0.0; self.n];
        self.denoise_into(x, &mut out)?;
        Ok(out)
    }

    fn dwt_denoise(&mut self, x: &[f64], out: &mut [f64]) -> Result<(), WaveletError> {
        let (Some(plan), Some(c)) = (self.plan.as_ref(), self.coeffs.as_mut()) else {
            unreachable!("a DWT denoiser has its plan");
        };
        // The intermediate approximations in `out` (free until the last level writes it)
        // and in the sorting buffer (free outside the thresholds): no two more buffers of
        // half the record each. Where they are too short (a short or odd-length signal), the
        // plan's own buffers.
        let [n0, n1] = plan.buffer_lens();
        let within = out.len() >= n0 && plan.ends_at_length() && self.sort.capacity() >= n1;
        if within {
            self.sort.resize(n1, 0.0);
            plan.wavedec_with(x, c, &mut self.scratch, [out, &mut self.sort]);
        } else {
            plan.wavedec_into(x, c, &mut self.scratch)?;
        }
        let finest = noise_sigma(c.detail(1), &mut self.sort);
        for l in 1..=self.level {
            self.thresholds[l - 1] = shrink_band(&self.config, c.detail_mut(l), finest, self.n, &mut self.sort);
        }
        if within {
            self.sort.resize(n1, 0.0);
            plan.waverec_with(c, None, [out, &mut self.sort]);
            Ok(())
        } else {
            plan.waverec_into(c, out, &mut self.scratch)
        }
    }

    fn swt_denoise(&mut self, x: &[f64], out: &mut [f64]) -> Result<(), WaveletError> {
        let block = 1usize << self.level;
        let padded = self.n.div_ceil(block) * block;
        let mut ext = x.to_vec();
        // Symmetric extension at the end up to a multiple of 2^level.
        for k in 0..padded - self.n {
            ext.push(x[self.n - 1 - k % self.n]);
        }
        let Ok(mut c) = swt(&ext, &self.config.wavelet, self.level) else {
            unreachable!("the length is a multiple of 2^level");
        };
        let finest = noise_sigma(&c[self.level - 1].1, &mut self.sort);
        for (k, (_, d)) in c.iter_mut().enumerate() {
            self.thresholds[self.level - k - 1] = shrink_band(&self.config, d, finest, self.n, &mut self.sort);
        }
        let y = iswt(&c, &self.config.wavelet)?;
        out.copy_from_slice(&y[..self.n]);
        Ok(())
    }
}

/// Thresholds one band of details in place, its noise from the finest band's `finest` or
/// its own; returns the threshold.
fn shrink_band(config: &DenoiseConfig, band: &mut [f64], finest: f64, n: usize, sort: &mut Vec<f64>) -> f64 {
    let sigma = match config.noise {
        NoiseLevel::Finest => finest,
        NoiseLevel::PerLevel => noise_sigma(band, sort),
    };
    let t = config.rule.threshold(band, sigma, n, sort);
    config.thresholding.apply(band, t);
    t
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Stream;

    fn noisy_sine(seed: u64, n: usize, sigma: f64) -> (Vec<f64>, Vec<f64>) {
        let mut s = Stream::new(seed, 0, 0);
        let truth: Vec<f64> = (0..n).map(|k| (k as f64 * 0.02).sin() * 3.0).collect();
        let x = truth.iter().map(|t| t + sigma * s.normal()).collect();
        (truth, x)
    }

    fn rmse(a: &[f64], b: &[f64]) -> f64 {
        (a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f64>() / a.len() as f64).sqrt()
    }

    /// The denoiser keeps its intermediate approximations in the output and the sorting
    /// buffer, or (short, odd lengths) in the plan's own: either way the bits of the plain
    /// recipe (`wavedec`, thresholds, `waverec` with the plan's buffers), for fresh random
    /// lengths, wavelets, modes, levels and rules, each denoiser run twice.
    #[test]
    fn the_buffers_it_borrows_change_no_bit() {
        let mut s = Stream::new(77, 0, 0);
        let names = ["haar", "db2", "db4", "sym5", "coif3", "db9"];
        for case in 0..40 {
            let n = 2 + (s.uniform() * 3000.0) as usize + if case % 3 == 0 { 20_000 } else { 0 };
            let w = Wavelet::new(names[case % names.len()]).expect("known");
            let mode = Mode::ALL[case % Mode::ALL.len()];
            let max = max_level(n, w.len());
            if max == 0 {
                continue;
            }
            let level = 1 + (s.uniform() * max as f64) as usize % max;
            let rule = [Rule::Universal, Rule::Sure, Rule::Bayes][case % 3];
            let noise = if case % 2 == 0 { NoiseLevel::Finest } else { NoiseLevel::PerLevel };
            let cfg = DenoiseConfig { mode, level: Some(level), rule, noise, ..DenoiseConfig::new(w.clone()) };
            let x: Vec<f64> = (0..n).map(|k| (k as f64 * 0.01).sin() + 0.3 * s.normal()).collect();
            let plan = Plan::new(w, mode, n, Some(level)).expect("plan");
            let mut c = plan.wavedec(&x).expect("dec");
            let mut sort = Vec::new();
            let finest = noise_sigma(c.detail(1), &mut sort);
            for l in 1..=level {
                shrink_band(&cfg, c.detail_mut(l), finest, n, &mut sort);
            }
            let want = plan.waverec(&c).expect("rec");
            let mut d = WaveletDenoiser::new(&cfg, n).expect("config");
            for run in 0..2 {
                let got = d.denoise(&x).expect("finite");
                let same = got.iter().zip(&want).all(|(a, b)| a.to_bits() == b.to_bits());
                assert!(same, "case {case} run {run}: {} n={n} {mode} level {level}", cfg.wavelet.name());
            }
        }
    }

    #[test]
    fn every_variant_removes_most_of_the_noise() {
        let (truth, x) = noisy_sine(1, 4000, 1.0);
        let raw = rmse(&truth, &x);
        let base = DenoiseConfig::new(Wavelet::new("sym8").expect("sym8"));
        for rule in [Rule::Universal, Rule::Sure, Rule::HeurSure, Rule::Minimax, Rule::Bayes] {
            for thresholding in [Thresholding::Soft, Thresholding::Hard, Thresholding::Garrote] {
                for (transform, shifts) in [(Transform::Dwt, 1), (Transform::Dwt, 4), (Transform::Swt, 1)] {
                    let cfg = DenoiseConfig { rule, thresholding, transform, shifts, ..base.clone() };
                    let mut d = WaveletDenoiser::new(&cfg, x.len()).expect("config");
                    let y = d.denoise(&x).expect("finite");
                    let e = rmse(&truth, &y);
                    assert!(e < 0.5 * raw, "{rule:?} {thresholding:?} {transform:?}x{shifts}: {e} vs raw {raw}");
                }
            }
        }
    }

    #[test]
    fn translation_invariance_helps_and_bad_parameters_are_refused() {
        let (truth, x) = noisy_sine(2, 2048, 1.0);
        let base = DenoiseConfig::new(Wavelet::new("db4").expect("db4"));
        let run = |cfg: &DenoiseConfig| WaveletDenoiser::new(cfg, x.len()).expect("ok").denoise(&x).expect("ok");
        let dwt = rmse(&truth, &run(&base));
        let swt = rmse(&truth, &run(&DenoiseConfig { transform: Transform::Swt, ..base.clone() }));
        let spun = rmse(&truth, &run(&DenoiseConfig { shifts: 8, ..base.clone() }));
        assert!(swt < dwt && spun < dwt, "dwt {dwt}, swt {swt}, spun {spun}");
        assert_eq!(
            WaveletDenoiser::new(&DenoiseConfig { level: Some(12), ..base.clone() }, 2048).expect_err("deep").field(),
            "level"
        );
        assert_eq!(WaveletDenoiser::new(&base, 5).expect_err("short").field(), "length");
        let mut d = WaveletDenoiser::new(&base, 100).expect("ok");
        let mut bad = vec![0.0; 100];
        bad[7] = f64::NAN;
        assert!(matches!(d.denoise(&bad), Err(WaveletError::NotFinite { index: 7, .. })));
    }
}
