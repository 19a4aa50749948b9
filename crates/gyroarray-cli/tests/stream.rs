//! `gyroarray stream`: the output of `denoise` on the same data, line for line as the input
//! arrives, and malformed lines reported, counted and skipped.

mod common;
use common::{gyroarray, stderr};
use std::io::{BufRead, BufReader, Write};
use std::process::{Command, Stdio};

fn sim() -> Vec<u8> {
    let o = gyroarray(&["simulate", "--preset", "paper", "--duration", "10", "-q"], None);
    assert!(o.status.success());
    o.stdout
}

const MODEL: &str = r#"{"dt":0.006666666666666667,"q":[[1e-6,0,0,0,0],[0,1e-6,0,0,0],[0,0,1e-6,0,0],[0,0,0,1e-6,0],[0,0,0,0,1e-3]],"r":[[0.36,0.01,0,0],[0.01,0.36,0,0],[0,0,0.3,0],[0,0,0,0.4]],"x0":[0,0,0,0,0],"p0":[[1,0,0,0,0],[0,1,0,0,0],[0,0,1,0,0],[0,0,0,1,0],[0,0,0,0,1]]}"#;

#[test]
fn stream_equals_denoise_on_the_same_data() {
    let data = sim();
    let dir = tempfile::tempdir().expect("tempdir");
    let model = dir.path().join("m.json");
    std::fs::write(&model, MODEL).expect("model");
    let m = model.to_str().expect("utf-8");
    for flags in [
        vec!["--method", "kalman", "--model", m],
        vec!["--method", "sage-husa", "--model", m],
        vec!["--method", "average", "--model", m],
        vec!["--method", "moving-average", "--window", "15", "--weights", "equal"],
        vec!["--method", "wavelet", "--causal-window", "64", "--causal-delay", "8", "--each"],
    ] {
        let run = |cmd: &str| {
            let mut args = vec![cmd, "-", "-q"];
            args.extend_from_slice(&flags);
            let o = gyroarray(&args, Some(&data));
            assert!(o.status.success(), "{cmd} {flags:?}: {}", stderr(&o));
            o.stdout
        };
        let (s, d) = (run("stream"), run("denoise"));
        assert_eq!(s.iter().filter(|&&b| b == b'\n').count(), 1501, "{flags:?}");
        assert!(s == d, "{flags:?}: stream and denoise differ");
    }
    // What cannot stream is refused, naming the flag.
    for (flags, want) in [
        (vec!["--method", "kalman"], "--model"),
        (vec!["--method", "moving-average", "--window", "5", "--centered"], "--centered"),
        (vec!["--method", "wavelet"], "--causal-window"),
    ] {
        let mut args = vec!["stream", "-"];
        args.extend_from_slice(&flags);
        let o = gyroarray(&args, Some(&data));
        assert_eq!(o.status.code(), Some(2), "{flags:?}");
        assert!(stderr(&o).contains(want), "{flags:?}: {}", stderr(&o));
    }
}

#[test]
fn malformed_lines_are_reported_counted_and_skipped() {
    let text = "time_s,a,b\n0,1,2\n0.1,1,x\n0.2,3\n0.3,NaN,4\n0.3,5,6\nnot a row at all\n0.4,7,8\n0.35,1,1\n";
    let o = gyroarray(
        &["stream", "-", "--method", "moving-average", "--window", "2", "--weights", "equal"],
        Some(text.as_bytes()),
    );
    assert_eq!(o.status.code(), Some(2));
    let err = stderr(&o);
    for want in [
        "skipped <stdin>:3:7: column `b`: expected a number, found `x`",
        "skipped <stdin>:4:1: expected 3 fields as in the header, found 2",
        "skipped <stdin>:5:5: column `a`: NaN is not a finite number",
        "skipped <stdin>:7:1: expected 3 fields as in the header, found 1",
        "skipped <stdin>:9:1: time 0.35 s does not increase after 0.4 s",
        "<stdin>: 5 malformed line(s) skipped, 3 filtered",
    ] {
        assert!(err.contains(want), "missing `{want}` in:\n{err}");
    }
    // A rejected line leaves the filter as it was: 0.3 s follows 0 s.
    assert_eq!(String::from_utf8_lossy(&o.stdout), "time_s,rate\n0.0,1.5\n0.3,3.5\n0.4,6.5\n");
}

/// Each output line comes out before the next input line goes in.
#[test]
fn each_line_is_written_as_soon_as_it_is_read() {
    let mut child = Command::new(env!("CARGO_BIN_EXE_gyroarray"))
        .args(["stream", "-", "-q", "--method", "moving-average", "--window", "3", "--weights", "equal"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("runs");
    let pid = child.id();
    // A watchdog: a run that holds its output back would hang the test.
    let guard = std::thread::spawn(move || {
        std::thread::sleep(std::time::Duration::from_secs(30));
        let _ = Command::new("kill").arg(pid.to_string()).status();
    });
    let mut input = child.stdin.take().expect("stdin");
    let mut output = BufReader::new(child.stdout.take().expect("stdout"));
    let mut line = String::new();
    input.write_all(b"time_s,g1,g2\n").expect("write");
    output.read_line(&mut line).expect("header");
    assert_eq!(line, "time_s,rate\n");
    for k in 0..5usize {
        input.write_all(format!("{},{},{}\n", k as f64 * 0.01, k, k + 2).as_bytes()).expect("write");
        input.flush().expect("flush");
        line.clear();
        output.read_line(&mut line).expect("a line back");
        let v: f64 = line.trim().split(',').nth(1).expect("rate").parse().expect("number");
        let mean = |j: usize| (j + 1) as f64;
        let want = (k.saturating_sub(2)..=k).map(mean).sum::<f64>() / (k.min(2) + 1) as f64;
        assert!((v - want).abs() < 1e-12, "line {k}: {line}");
    }
    drop(input);
    assert!(child.wait().expect("exits").success());
    drop(guard);
}

/// A row written twice is dropped in a stream as in a file, and said on stderr at the end;
/// `--duplicates last` needs the row after, which a stream cannot wait for.
#[test]
fn rows_written_twice_are_dropped_and_said() {
    let text = "time_s,a\n0,1\n0.1,2\n0.1,2\n0.2,3\n";
    let o = gyroarray(&["stream", "-", "--method", "average"], Some(text.as_bytes()));
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(String::from_utf8_lossy(&o.stdout), "time_s,rate\n0.0,1.0\n0.1,2.0\n0.2,3.0\n");
    assert!(stderr(&o).contains("1 row written twice (stamp and values as the row before) dropped"), "{}", stderr(&o));
    let o = gyroarray(&["stream", "-", "--method", "average", "--duplicates", "last"], Some(text.as_bytes()));
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--duplicates last needs the row after"), "{}", stderr(&o));
}
