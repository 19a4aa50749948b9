//! # gyroarray
//!
//! The engine of gyroarray: simulate MEMS gyro arrays with realistic, correlated errors, fuse
//! and filter them into one better "virtual gyro", and measure the result. Pure computation:
//! no files, no printing (file formats live in `gyroarray-io`, the tool in `gyroarray-cli`).
//!
//! Rates are in deg/s throughout; [`units`] converts to and from every unit a gyro user meets.
//!
//! ```
//! use gyroarray::filter::{FilterSpec, Tuning};
//! use gyroarray::sim::{presets, ArraySim};
//! let sim = ArraySim::new(&presets::paper())?;   // the source paper's 4-gyro MPU-6050 array
//! let data = sim.generate(7);                    // 72,000 samples at 150 Hz
//! assert_eq!((data.gyros, data.len()), (4, 72_000));
//! let cols = data.columns();
//! let gyros: Vec<&[f64]> = cols.iter().map(Vec::as_slice).collect();
//! let tuning = Tuning::from_data(&gyros, data.rate_hz)?;     // R, Q from the Allan covariance
//! let kalman: FilterSpec = "kalman".parse()?;                 // or "sage-husa", "wavelet", ...
//! let fused = kalman.build(&tuning)?.process_columns(&gyros)?;
//! assert_eq!(fused.len(), 72_000);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! The modules, each owning one concept (imports run one way: `tools/module_cycles.py`):
//!
//! - [`units`]: typed units of rates and the IEEE 952 coefficients; [`noise`]: the five terms
//!   and their Allan variance; [`rng`]: reproducible random streams.
//! - [`sim`]: the array simulator (config, presets, flicker bank, correlated runs).
//! - [`allan`]: Allan-family deviations, tau grids, confidence intervals, the noise-term fit,
//!   the Allan covariance, streaming.
//! - [`fusion`]: fusion weights. [`filter`]: every filter behind [`filter::Denoiser`] (causal)
//!   or [`filter::Smoother`] (offline), named by [`filter::FilterSpec`] and tuned by
//!   [`filter::Tuning`]. [`wavelet`]: the transforms, equal to PyWavelets.
//! - [`metrics`]: std, error against truth, lag, bandwidth and delay, running statistics;
//!   [`experiment`]: the paper's comparison.

pub mod allan;
pub mod error;
pub mod experiment;
pub mod filter;
pub mod fusion;
mod memo;
pub mod memory;
pub mod metrics;
mod named;
pub mod noise;
pub mod rng;
pub mod sim;
mod simd;
pub mod spectrum;
pub mod units;
pub mod wavelet;

pub use error::ConfigError;
pub use memory::long_vec;
pub use noise::NoiseParams;
