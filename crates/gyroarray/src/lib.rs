//! # gyroarray
//!
//! The engine of gyroarray: simulate MEMS gyro arrays with realistic, correlated errors, fuse
//! and filter them into one better "virtual gyro", and measure the result. Pure computation:
//! no files, no printing (file formats live in `gyroarray-io`, the tool in `gyroarray-cli`).
//!
//! Rates are in deg/s throughout; [`units`] converts to and from every unit a gyro user meets.
//!
//! ```
//! use gyroarray::sim::{presets, ArraySim};
//! let sim = ArraySim::new(&presets::paper())?;   // the source paper's 4-gyro MPU-6050 array
//! let data = sim.generate(7);                    // 72,000 samples at 150 Hz
//! assert_eq!(data.gyros, 4);
//! assert_eq!(data.len(), 72_000);
//! # Ok::<(), gyroarray::ConfigError>(())
//! ```

pub mod allan;
pub mod error;
pub mod experiment;
pub mod filter;
pub mod fusion;
pub mod metrics;
mod named;
pub mod noise;
pub mod rng;
pub mod sim;
mod simd;
pub mod units;
pub mod wavelet;

pub use error::ConfigError;
pub use noise::NoiseParams;
