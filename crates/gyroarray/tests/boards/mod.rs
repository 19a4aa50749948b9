//! Helpers the simulated-board tests share: a broadband motion and the error measure.
#![allow(dead_code)] // each test crate uses some of them

use gyroarray::rng::Stream;
use gyroarray::sim::{ArraySim, ProfileSpec, SimConfig};

/// `samples` of `cfg` (at rest without a profile), seeded: each gyro's column and the truth.
pub fn run(cfg: &SimConfig, profile: Option<ProfileSpec>, samples: u64, seed: u64) -> (Vec<Vec<f64>>, Vec<f64>) {
    let mut c = cfg.clone();
    c.samples = Some(samples);
    c.duration_s = None;
    c.profile = profile.or(Some(ProfileSpec::Static { rate_dps: 0.0 }));
    let d = ArraySim::new(&c).expect("valid board").generate(seed);
    (d.columns(), d.truth)
}

/// The plain mean of the columns, sample by sample.
pub fn mean_of(cols: &[Vec<f64>]) -> Vec<f64> {
    (0..cols[0].len()).map(|k| cols.iter().map(|c| c[k]).sum::<f64>() / cols.len() as f64).collect()
}

/// A hand-held-like motion: twelve sines, log-uniform in 0.05-4 Hz, random phases, 40 deg/s
/// rms together, as a table at the sample rate.
pub fn motion(rate_hz: f64, samples: usize, seed: u64) -> ProfileSpec {
    let mut s = Stream::new(seed, 7, 0);
    let parts: Vec<(f64, f64, f64)> = (0..12)
        .map(|_| {
            let f = 0.05 * (80f64.ln() * s.uniform()).exp();
            (f, 2.0 * std::f64::consts::PI * s.uniform(), 40.0 * (2.0f64 / 12.0).sqrt() * (0.5 + s.uniform()))
        })
        .collect();
    let points = (0..samples)
        .map(|k| {
            let t = k as f64 / rate_hz;
            [t, parts.iter().map(|(f, p, a)| a * (2.0 * std::f64::consts::PI * f * t + p).sin()).sum()]
        })
        .collect();
    ProfileSpec::Table { points }
}

/// RMS of y - truth with its constant part removed (the common bias no filter can see).
pub fn error(y: &[f64], truth: &[f64], skip: usize) -> f64 {
    let e: Vec<f64> = y[skip..].iter().zip(&truth[skip..]).map(|(a, b)| a - b).collect();
    let m = e.iter().sum::<f64>() / e.len() as f64;
    (e.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / e.len() as f64).sqrt()
}
