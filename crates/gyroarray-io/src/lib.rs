//! # gyroarray-io
//!
//! File formats for gyroarray: simulation configs (TOML), motion profiles and simulated data
//! as CSV, and output files that appear whole or not at all ([`AtomicFile`]).
//!
//! Every error names the file and, where there is one, the line (and column) and what was
//! expected.

mod atomic;
mod config;
mod csv_out;
mod error;
mod profile;

pub use atomic::AtomicFile;
pub use config::{config_to_toml, load_sim_config, parse_sim_config};
pub use csv_out::{SimCsvWriter, write_f64};
pub use error::IoError;
pub use profile::{parse_profile_csv, read_profile_csv};
