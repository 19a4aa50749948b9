//! The raw reader on any bytes, for each sample type, 1 to 4 channels and a size hint that
//! is right, short, long or missing (a file that grew or shrank since its size was taken).
#![no_main]
use gyroarray_io::{RawFormat, read_raw};
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let Some((&pick, bytes)) = data.split_first() else { return };
    let format = [RawFormat::F64, RawFormat::F32, RawFormat::I16][usize::from(pick % 3)];
    let channels = usize::from(pick >> 6) + 1;
    let len = bytes.len() as u64;
    let hint = [None, Some(len), Some(len / 3), Some(2 * len + 5)][usize::from((pick >> 3) & 3)];
    if let Ok(r) = read_raw(bytes, Path::new("fuzz.bin"), channels, format, 100.0, hint) {
        assert_eq!(r.channels.len(), channels);
        assert!(r.channels.iter().flatten().all(|v| v.is_finite()));
        let frame = (format.bytes() * channels) as u64;
        assert!(r.channels.iter().all(|c| c.len() as u64 == len / frame), "every frame, once");
    }
});
