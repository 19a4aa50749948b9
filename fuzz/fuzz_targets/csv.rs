//! The CSV reader on any bytes: an error or a recording, never a panic. The first byte picks
//! the options (time column or rate, missing values, delimiter).
#![no_main]
use gyroarray_io::{Columns, CsvOptions, Delimiter, Missing, read_csv};
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let Some((&pick, text)) = data.split_first() else { return };
    let mut opts = CsvOptions::default();
    opts.columns = if pick & 1 == 0 { Columns::All } else { Columns::Named(vec!["2".into(), "a".into()]) };
    opts.time_column = if pick & 2 == 0 { Some("time_s".into()) } else { None };
    opts.rate_hz = if pick & 2 == 0 { None } else { Some(100.0) };
    opts.missing = if pick & 4 == 0 { Missing::Error } else { Missing::Skip };
    opts.delimiter = match pick >> 6 {
        0 => None,
        1 => Some(Delimiter::Byte(b';')),
        2 => Some(Delimiter::Whitespace),
        _ => Some(Delimiter::Byte(b'\t')),
    };
    opts.auto_units = pick & 8 != 0;
    if let Ok(r) = read_csv(text, Path::new("fuzz.csv"), &opts) {
        assert!(r.channels.iter().all(|c| c.len() == r.channels[0].len()));
        assert!(opts.missing == Missing::Skip || r.channels.iter().flatten().all(|v| v.is_finite()));
    }
});
