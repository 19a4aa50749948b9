//! The ULog reader on any bytes (seed the corpus with the test fixtures).
#![no_main]
use gyroarray_io::{ImuOptions, read_ulog};
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let _ = read_ulog(data, Path::new("fuzz.ulg"), &ImuOptions::default());
});
