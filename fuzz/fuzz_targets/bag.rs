//! The ROS 1 bag reader on any bytes (it maps a file, so each input is written to one).
#![no_main]
use gyroarray_io::{ImuOptions, read_bag};
use libfuzzer_sys::fuzz_target;
use std::io::Write;

fuzz_target!(|data: &[u8]| {
    let mut f = tempfile::NamedTempFile::new().expect("temp file");
    f.write_all(data).expect("write");
    let _ = read_bag(f.path(), &ImuOptions::default());
});
