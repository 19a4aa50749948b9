//! The raw reader on any bytes, for each sample type and 1 to 4 channels.
#![no_main]
use gyroarray_io::{RawFormat, read_raw};
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let Some((&pick, bytes)) = data.split_first() else { return };
    let format = [RawFormat::F64, RawFormat::F32, RawFormat::I16][usize::from(pick % 3)];
    let channels = usize::from(pick >> 6) + 1;
    if let Ok(r) = read_raw(bytes, Path::new("fuzz.bin"), channels, format, 100.0, None) {
        assert_eq!(r.channels.len(), channels);
        assert!(r.channels.iter().flatten().all(|v| v.is_finite()));
    }
});
