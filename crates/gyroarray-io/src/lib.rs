//! # gyroarray-io
//!
//! File formats for gyroarray: recordings in (CSV of every common dialect, raw binary, ROS 2
//! MCAP, ROS 1 bags, PX4 ULog; several files aligned by time; gaps and missing values),
//! simulation configs (TOML), motion profiles, Kalman model files, simulated data as CSV, and
//! output files that appear whole or not at all ([`AtomicFile`]).
//!
//! Every error names the file and, where there is one, the line (and column) and what was
//! expected; what a caller could do about it is a [`Hint`], for a tool to word in its own
//! options.
//!
//! A recording of any format is [`open`]ed with one set of [`ReadOptions`]; the jobs the
//! CLI and the Python package run on it are in [`pipeline`]. The z gyros of the KTH
//! MIMU4444 board (a shipped recording at rest): open, calibrate, fuse with the Kalman filter.
//!
//! ```
//! use gyroarray_io::{Axis, Columns, ReadOptions, pipeline::{Denoise, calibrate}};
//! # let path = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/data/kth_mimu4444_exp1_static_gz.csv"));
//! let rec = gyroarray_io::open(path, &ReadOptions::default().with_columns(Columns::Axis(Axis::Z)))?;
//! let model = calibrate(&rec, (0, rec.len()), None, 0.5)?.into_model(&rec.names);
//! let fused = Denoise::new("kalman".parse()?).with_model(model).run(&rec, &mut |_| ())?;
//! # assert_eq!((rec.names.len(), fused.outputs[0].len()), (8, rec.len()));
//! # let (raw, out) = (gyroarray::metrics::std(&rec.channels[0]), gyroarray::metrics::std(&fused.outputs[0]));
//! # assert!(out < 0.5 * raw, "{out} vs {raw}");
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! A simulation config, and what an error in one says:
//!
//! ```
//! use std::path::Path;
//! let cfg = gyroarray_io::parse_sim_config("preset = \"paper\"\ngyros = 2\n", Path::new("a.toml"))?;
//! let sim = gyroarray::sim::ArraySim::new(&cfg).expect("valid");
//! let mut csv = Vec::new();
//! gyroarray_io::SimCsvWriter::default().write(&mut sim.run(), &mut csv, |_| ())?;
//! assert!(csv.starts_with(b"time_s,gyro_1,gyro_2,truth\n"));
//!
//! let bad = gyroarray_io::parse_sim_config("[noise]\narw = 0.3\n", Path::new("b.toml"));
//! assert!(bad.unwrap_err().to_string().starts_with("b.toml:2:1: unknown field `arw`"));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod allan_json;
mod atomic;
#[cfg(feature = "rosbag")]
mod bag_in;
pub mod compare;
mod compressed;
mod config;
mod csv;
mod csv_out;
mod error;
mod imu;
mod kalibr;
#[cfg(feature = "mcap")]
mod mcap_in;
mod model;
mod open;
pub mod pipeline;
mod profile;
mod raw;
mod recording;
mod roles;
mod steps;
#[cfg(feature = "ulog")]
mod ulog_in;

pub use allan_json::{
    ACC_B_M_S2, ACC_K_M_S2_SQRT_H, ACC_N_M_S_SQRT_H, ACC_Q_M_S, ACC_R_M_S2_H, ALLAN_SCHEMA, AllanJson, B_DEG_H,
    ChannelAnalysis, ChannelJson, K_DEG_H_SQRT_H, N_DEG_SQRT_H, Q_DEG, Quantity, R_DEG_H2, allan_json,
};
pub use atomic::{AtomicFile, remove_pending};
#[cfg(feature = "rosbag")]
pub use bag_in::read_bag;
pub use compressed::{Compression, decompressed};
pub use config::{config_to_toml, load_sim_config, parse_sim_config};
pub use csv::{
    Columns, CsvInfo, CsvOptions, CsvRows, CsvStream, Delimiter, Duplicates, MAX_LINE, Missing, PLAUSIBLE_RATE_DPS,
    Parsed, for_each_csv_row, names_rad_per_s, read_csv, read_csv_file, read_csv_sized, time_unit_from_name,
};
pub use csv_out::{RateTable, SimCsvWriter, write_f64};
pub use error::{Hint, IoError};
pub use imu::{ImuOptions, ImuStream, assemble, decode_imu_cdr, decode_imu_ros1};
pub use kalibr::{
    KalibrImu, kalibr_accel_noise_density, kalibr_accel_random_walk, kalibr_entries, kalibr_imu_yaml,
    kalibr_noise_density, kalibr_random_walk,
};
#[cfg(feature = "mcap")]
pub use mcap_in::read_mcap;
pub use model::{
    MODEL_SCHEMA, Model, calibration_to_json, calibration_to_json_mapped, load_kalman_model, load_model, model_map,
    parse_kalman_model, parse_model, parse_model_map,
};
pub use open::{Format, READERS, ReadOptions, Reader, Source, Units, format_names, open, read, usable};
pub use profile::{ProfileSpecError, parse_profile_csv, parse_profile_spec, read_profile_csv};
pub use raw::{
    RawFormat, for_each_raw, for_each_raw_f64, for_each_raw_f64_frames, for_each_raw_frames, read_raw, read_raw_f64,
};
pub use recording::{MixedAxes, Recording, TimeOrigin, Window, column_kinds, long_vec, mixed_axes, mixed_axes_mapped};
pub use roles::{
    Axis, AxisMap, ColumnKind, Role, STANDARD_GRAVITY, accel_columns, accel_to_m_s2, apply_map, classify, map_kinds,
    rate_columns,
};
pub use steps::{
    Break, Gap, GapMode, MAX_GAPS, TimeSteps, align, apply_gaps, longest_complete, spans, step_to_nearest, stretches,
};
#[cfg(feature = "ulog")]
pub use ulog_in::read_ulog;

/// A seed for a test's fresh random inputs: the clock's nanoseconds (`fallback` if the clock
/// is before 1970). Tests name it with any failure, so a failing draw can be replayed.
#[cfg(test)]
pub(crate) fn clock_seed(fallback: u64) -> u64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(fallback, |d| d.as_nanos() as u64)
}
