//! # gyroarray-io
//!
//! File formats for gyroarray: simulation configs (TOML), motion profiles and simulated data
//! as CSV, and output files that appear whole or not at all ([`AtomicFile`]).
//!
//! Every error names the file and, where there is one, the line (and column) and what was
//! expected.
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

mod atomic;
#[cfg(feature = "rosbag")]
mod bag_in;
mod config;
mod csv_in;
mod csv_out;
mod error;
mod imu;
#[cfg(feature = "mcap")]
mod mcap_in;
mod model;
mod profile;
mod raw;
mod recording;
#[cfg(feature = "ulog")]
mod ulog_in;

pub use atomic::AtomicFile;
#[cfg(feature = "rosbag")]
pub use bag_in::read_bag;
pub use config::{config_to_toml, load_sim_config, parse_sim_config};
pub use csv_in::{
    Columns, CsvInfo, CsvOptions, CsvRows, Delimiter, Gap, MAX_LINE, Missing, TimeSteps, for_each_csv_row,
    names_rad_per_s, read_csv, read_csv_sized, time_unit_from_name,
};
pub use csv_out::{SimCsvWriter, write_f64};
pub use error::IoError;
pub use imu::{ImuOptions, ImuStream, assemble, decode_imu_cdr, decode_imu_ros1, step_to_nearest};
#[cfg(feature = "mcap")]
pub use mcap_in::read_mcap;
pub use model::{load_kalman_model, parse_kalman_model};
pub use profile::{parse_profile_csv, read_profile_csv};
pub use raw::{
    RawFormat, for_each_raw, for_each_raw_f64, for_each_raw_f64_frames, for_each_raw_frames, read_raw, read_raw_f64,
};
pub use recording::{Recording, long_vec};
#[cfg(feature = "ulog")]
pub use ulog_in::read_ulog;
