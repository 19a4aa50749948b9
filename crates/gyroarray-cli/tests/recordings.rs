//! Recordings as people have them (issue 17): compressed CSV read directly, binary data and
//! absurd values refused as bad input naming where, and error messages that say each thing
//! once and name what the user gave.

mod common;

use common::{gyroarray, stderr};
use std::io::Write;

/// A static recording of two gyros, 2,000 rows at 100 Hz, with one value replaced by `odd`
/// at data row `at` (when given).
fn recording(odd: Option<(usize, &str)>) -> String {
    let mut s = String::from("time_s,g1,g2\n");
    let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
    for k in 0..2000 {
        let mut v = [0.0; 2];
        for v in &mut v {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            *v = (x >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
        }
        match odd {
            Some((at, text)) if at == k => s += &format!("{},{text},{}\n", k as f64 / 100.0, v[1]),
            _ => s += &format!("{},{},{}\n", k as f64 / 100.0, v[0], v[1]),
        }
    }
    s
}

fn ok(args: &[&str], stdin: Option<&[u8]>) -> Vec<u8> {
    let o = gyroarray(args, stdin);
    assert!(o.status.success(), "{args:?}: {}", stderr(&o));
    o.stdout
}

fn bad(args: &[&str], stdin: Option<&[u8]>) -> String {
    let o = gyroarray(args, stdin);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
    assert!(o.stdout.is_empty(), "{args:?} wrote data");
    stderr(&o)
}

#[test]
fn gzip_and_zstd_csv_read_as_the_plain_csv() {
    let dir = tempfile::tempdir().expect("tempdir");
    let text = recording(None);
    let plain = dir.path().join("r.csv");
    std::fs::write(&plain, &text).expect("write");
    let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
    gz.write_all(text.as_bytes()).expect("gzip");
    let gz = gz.finish().expect("gzip");
    let gz_path = dir.path().join("r.csv.gz");
    std::fs::write(&gz_path, &gz).expect("write");
    let zst_path = dir.path().join("r.csv.zst");
    std::fs::write(&zst_path, zstd::stream::encode_all(text.as_bytes(), 3).expect("zstd")).expect("write");
    let want = ok(&["allan", plain.to_str().expect("utf-8"), "--format", "csv"], None);
    for p in [&gz_path, &zst_path] {
        assert_eq!(ok(&["allan", p.to_str().expect("utf-8"), "--format", "csv"], None), want, "{}", p.display());
    }
    // From stdin too, and through another command.
    assert_eq!(ok(&["allan", "-", "--format", "csv"], Some(&gz)), want);
    let a = ok(&["denoise", plain.to_str().expect("utf-8"), "--method", "average", "--weights", "equal"], None);
    let b = ok(&["denoise", "-", "--method", "average", "--weights", "equal"], Some(&gz));
    assert_eq!(a, b);
}

#[test]
fn binary_data_is_named_as_such_not_printed_as_a_header() {
    let mut bin: Vec<u8> = (0..4000u32).flat_map(|k| ((k as f64).sin()).to_le_bytes()).collect();
    bin.extend_from_slice(b"\n");
    let e = bad(&["allan", "-"], Some(&bin));
    assert!(e.contains("<stdin>:1:1: not text"), "{e}");
    assert!(e.contains("--input-format f64|f32|i16"), "{e}");
    assert!(e.len() < 300, "the message is short, not the bytes: {e}");
    // A header with a few Latin-1 bytes (a logger's `°/s`) still reads.
    let mut latin = b"time_s,Gyroscope X (\xb0/s)\n".to_vec();
    for k in 0..100 {
        latin.extend_from_slice(format!("{},{}\n", k as f64 / 100.0, (k % 7) as f64).as_bytes());
    }
    ok(&["info", "-"], Some(&latin));
}

#[test]
fn an_absurd_value_is_bad_input_naming_file_and_line() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("absurd.csv");
    std::fs::write(&path, recording(Some((1234, "1e200")))).expect("write");
    let p = path.to_str().expect("utf-8");
    // Line 1236: the header is line 1, data row 1234 (from 0) is line 1236.
    for args in [vec!["allan", p], vec!["allan", p, "--plot", "x.svg"], vec!["info", p], vec!["calibrate", p]] {
        let e = bad(&args, None);
        assert!(e.contains(&format!("{p}:1236:")), "{args:?}: {e}");
        assert!(e.contains("1e200") && e.contains("plausible"), "{args:?}: {e}");
        assert!(e.contains("--max-rate"), "{args:?}: {e}");
    }
    // inf and a huge value in raw binary: named by byte offset.
    for (odd, what) in [(f64::INFINITY, "value inf"), (-3e150, "value -3e150")] {
        let raw: Vec<u8> = [0.1, -0.2, 0.3, odd, 0.1, 0.2].iter().flat_map(|v: &f64| v.to_le_bytes()).collect();
        let e = bad(&["allan", "-", "--input-format", "f64", "--channels", "2", "--rate", "10"], Some(&raw));
        assert!(e.contains(&format!("{what} at byte offset 24 (sample 1, channel 2)")), "{e}");
    }
    // The limit moves with the flag; a value inside it is a rate.
    std::fs::write(&path, recording(Some((1234, "2500")))).expect("write");
    bad(&["allan", p, "--max-rate", "2000"], None);
    ok(&["allan", p], None);
}

#[test]
fn messages_say_each_thing_once_and_name_what_the_user_gave() {
    let dir = tempfile::tempdir().expect("tempdir");
    let missing = dir.path().join("nofile.csv");
    let m = missing.to_str().expect("utf-8");
    let profile = format!("csv:{m}");
    for args in [
        vec!["simulate", "--profile", &profile, "--duration", "1"],
        vec!["simulate", "--config", m],
        vec!["denoise", "-", "--method", "kalman", "--model", m],
    ] {
        let e = bad(&args, Some(recording(None).as_bytes()));
        assert_eq!(e.matches("No such file").count(), 1, "{args:?}: {e}");
    }
    // An output in a folder that does not exist: the folder named, no temporary file.
    let out = dir.path().join("no/such/dir/x.csv");
    let o = gyroarray(&["simulate", "--duration", "1", "-q", "-o", out.to_str().expect("utf-8")], None);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains("no such folder") && !e.contains(".gyroarray-"), "{e}");
    // A negative number is a value (its check speaks), not an unknown flag.
    let e = bad(&["allan", "-", "--rate", "-100"], Some(recording(None).as_bytes()));
    assert!(!e.contains("unexpected argument"), "{e}");
    let e = bad(&["simulate", "--rate", "-5"], None);
    assert!(e.contains("--rate"), "{e}");
    // An index past the header's columns says how many there are.
    let e = bad(&["allan", "-", "--columns", "7"], Some(recording(None).as_bytes()));
    assert!(e.contains("no column 7: the header has 3 columns"), "{e}");
    // The output's extension picks allan's format, as it does compare's.
    let json = dir.path().join("a.json");
    ok(&["allan", "-", "-o", json.to_str().expect("utf-8")], Some(recording(None).as_bytes()));
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).expect("read")).expect("JSON");
    assert_eq!(v["schema"], "gyroarray.allan/1");
}

/// The causal wavelet's start (its first W - 1 rows are the input, delayed) is said where a
/// user reads the flag, and is what the filter does.
#[test]
fn the_causal_wavelets_start_is_documented_and_as_documented() {
    let help = String::from_utf8(ok(&["denoise", "--help"], None)).expect("utf-8");
    assert!(help.contains("The first W - 1") && help.contains("rows are not denoised"), "{help}");
    let text = recording(None);
    let out = ok(
        &["denoise", "-", "--columns", "g1", "--method", "wavelet", "--causal-window", "64", "--causal-delay", "5"],
        Some(text.as_bytes()),
    );
    let col = |t: &str, i: usize| -> Vec<f64> {
        t.lines().skip(1).map(|l| l.split(',').nth(i).expect("field").parse().expect("number")).collect()
    };
    let (x, y) = (col(&text, 1), col(std::str::from_utf8(&out).expect("utf-8"), 1));
    for k in 0..63 {
        assert_eq!(y[k], x[k.saturating_sub(5)], "row {k}");
    }
    assert_ne!(y[63], x[58], "row 63 is denoised");
}

/// A run stopped by SIGTERM or SIGINT while writing its output leaves nothing behind (no
/// hidden temporary file, no half-written output) and exits 143 or 130.
#[cfg(unix)]
#[test]
fn an_interrupted_run_removes_its_temporary_file() {
    use std::process::{Command, Stdio};
    for (signal, code) in [("TERM", 143), ("INT", 130)] {
        let dir = tempfile::tempdir().expect("tempdir");
        let out = dir.path().join("big.csv");
        let mut child = Command::new(env!("CARGO_BIN_EXE_gyroarray"))
            .args(["simulate", "--duration", "360000", "-q", "-o", out.to_str().expect("utf-8")])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("runs");
        // Wait for the temporary file to appear (the run is writing).
        let start = std::time::Instant::now();
        while std::fs::read_dir(dir.path()).expect("read dir").next().is_none() {
            assert!(start.elapsed().as_secs() < 20, "no temporary file appeared");
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        let kill = Command::new("kill").args([&format!("-{signal}"), &child.id().to_string()]).status();
        assert!(kill.expect("kill runs").success());
        let status = child.wait().expect("ends");
        assert_eq!(status.code(), Some(code), "SIG{signal}");
        let left: Vec<_> =
            std::fs::read_dir(dir.path()).expect("read dir").map(|e| e.expect("entry").file_name()).collect();
        assert!(left.is_empty(), "SIG{signal} left {left:?}");
    }
}
