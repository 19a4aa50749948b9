//! Long CSVs are read in batches whose fast path runs on every core: the result (values,
//! stamps, notes, rate) and every error (its line and column) must be what reading the same
//! bytes a few at a time gives, where no batch ever forms.

use gyroarray_io::{CsvOptions, Duplicates, Missing, read_csv};
use std::path::Path;
mod common;
use common::{Trickle, next};

/// A CSV of `rows` rows with the quirks loggers write, some rows made odd by `odd`.
fn file(seed: u64, rows: usize, int_time: bool, crlf: bool, odd: impl Fn(usize, u64) -> Option<String>) -> Vec<u8> {
    let mut s = seed;
    let nl = if crlf { "\r\n" } else { "\n" };
    let mut out = format!("{},gx,gy,temp{nl}", if int_time { "time_ns" } else { "time_s" });
    for k in 0..rows {
        let r = next(&mut s);
        if let Some(line) = odd(k, r) {
            out.push_str(&line);
            out.push_str(nl);
            continue;
        }
        let t = if int_time {
            format!("{}", 1_403_636_579_758_555_392u64 + k as u64 * 5_000_000)
        } else {
            format!("{}", k as f64 * 0.005)
        };
        let a = (r % 100_000) as f64 / 1000.0 - 50.0;
        let b = ((r >> 20) % 100_000) as f64 / 7000.0 - 7.0;
        let pad = if r.is_multiple_of(53) { " " } else { "" };
        out.push_str(&format!("{t},{pad}{a}{pad},{b:e},{}{nl}", (r >> 40) % 40));
    }
    out.into_bytes()
}

fn both(bytes: &[u8], opts: &CsvOptions) -> (String, String) {
    let whole = read_csv(bytes, Path::new("b.csv"), opts).map(|r| format!("{r:?}")).unwrap_or_else(|e| e.to_string());
    let trickle =
        read_csv(Trickle(bytes), Path::new("b.csv"), opts).map(|r| format!("{r:?}")).unwrap_or_else(|e| e.to_string());
    (whole, trickle)
}

#[test]
fn batched_reading_gives_what_reading_line_by_line_gives() {
    let seed = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(7, |d| d.as_nanos() as u64);
    eprintln!("seed {seed}");
    let mut opts = CsvOptions::default();
    opts.keep_time = true;
    let mut skip = opts.clone();
    (skip.missing, skip.duplicates) = (Missing::Skip, Duplicates::Last);
    for case in 0..6u64 {
        let s = seed.wrapping_add(case);
        let (int_time, crlf) = (case % 2 == 1, case % 3 == 2);
        // Clean rows, then rows with blanks, quotes, a missing cell, a row written twice.
        let clean = file(s, 60_000, int_time, crlf, |_, _| None);
        let (a, b) = both(&clean, &opts);
        assert!(!a.contains("b.csv:"), "{a}");
        assert_eq!(a, b, "seed {s}: clean");
        // Every data cell quoted: each row goes the careful way, which the fast path must
        // equal (a file whose first stamp is a whole number, `0`, then `0.005`, included).
        let text = String::from_utf8(clean.clone()).expect("ascii");
        let mut lines = text.split_inclusive('\n');
        let mut quoted = lines.next().expect("header").to_string();
        for l in lines {
            let (body, end) = l.split_at(l.trim_end_matches(['\r', '\n']).len());
            let cells: Vec<String> = body.split(',').map(|c| format!("\"{c}\"")).collect();
            quoted.push_str(&cells.join(","));
            quoted.push_str(end);
        }
        let q = read_csv(quoted.as_bytes(), Path::new("b.csv"), &opts)
            .map(|r| format!("{r:?}"))
            .unwrap_or_else(|e| e.to_string());
        assert_eq!(a, q, "seed {s}: fast and careful paths");
        let quirky = file(s, 30_000, int_time, crlf, |k, r| match r % 997 {
            0 if k > 0 => Some(String::new()),
            1 => Some(format!(
                "{},\"{}\",2,3",
                if int_time { "1403636579758555392".into() } else { format!("{}", k as f64 * 0.005) },
                k % 9
            )),
            2 => Some(format!(
                "{},,2,3",
                if int_time {
                    format!("{}", 1_403_636_579_758_555_392u64 + k as u64 * 5_000_000)
                } else {
                    format!("{}", k as f64 * 0.005)
                }
            )),
            _ => None,
        });
        let (a, b) = both(&quirky, &skip);
        assert_eq!(a, b, "seed {s}: quirky");
        let (a, b) = both(&quirky, &opts);
        assert_eq!(a, b, "seed {s}: quirky, errors");
        // A bad cell deep in the file: the same line and column.
        let at = 20_000 + (s % 9_000) as usize;
        let bad = file(s, 40_000, int_time, crlf, |k, _| (k == at).then(|| "0.1,1.5x,2,3".to_string()));
        let (a, b) = both(&bad, &opts);
        assert!(a.starts_with("b.csv:"), "{a}");
        assert_eq!(a, b, "seed {s}: bad cell");
    }
}
