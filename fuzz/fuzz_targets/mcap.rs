//! The MCAP reader on any bytes (seed the corpus with the test fixture).
#![no_main]
use gyroarray_io::{ImuOptions, read_mcap};
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let _ = read_mcap(data, Path::new("fuzz.mcap"), &ImuOptions::default());
});
