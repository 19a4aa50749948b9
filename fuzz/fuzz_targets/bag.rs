//! The ROS 1 bag reader on any bytes.
#![no_main]
use gyroarray_io::{ImuOptions, read_bag};
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let _ = read_bag(data, Path::new("fuzz.bag"), &ImuOptions::default());
});
