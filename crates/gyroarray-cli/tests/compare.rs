//! `gyroarray compare` end to end: the paper preset (the README's first command), a real
//! recording, the HTML report in headless Chromium, and bad input.

use serde_json::Value;
mod common;

use common::{gyroarray, stderr};

fn rows<'a>(v: &'a Value, part: &str) -> &'a Vec<Value> {
    v[part].as_array().expect("rows")
}

fn find<'a>(rows: &'a [Value], signal: &str, method: &str) -> &'a Value {
    rows.iter().find(|r| r["signal"] == signal && r["method"] == method).expect("row")
}

#[test]
fn the_paper_preset_gives_every_row_and_every_filter_helps() {
    let o = gyroarray(&["compare", "--format", "json", "-q"], None);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_slice(&o.stdout).expect("JSON");
    assert_eq!(v["schema"], "gyroarray.compare/1");
    let st = rows(&v, "static");
    let dy = rows(&v, "dynamic");
    assert_eq!(st.len(), 13, "6 single rows (no average) and 7 array rows");
    assert_eq!(dy.len(), 13);
    let std = |s, m| find(st, s, m)["std_dps"].as_f64().expect("finite std");
    assert!(std("array", "raw") < std("single", "raw"));
    for r in st {
        let (s, m) = (r["signal"].as_str().expect("signal"), r["method"].as_str().expect("method"));
        assert!(r["delay_s"].as_f64().expect("delay").is_finite(), "{s} {m}");
        if m != "raw" && m != "average" {
            assert!(std(s, m) < std(s, "raw"), "{s} {m}: {} vs raw {}", std(s, m), std(s, "raw"));
        }
    }
    for r in dy {
        assert!(r["rmse_dps"].as_f64().expect("rmse").is_finite(), "{r}");
    }
    // The moving average is given the Kalman filters' bandwidth: the probe measures both there.
    for m in ["kalman", "moving-average"] {
        let bw = find(st, "array", m)["bandwidth_hz"].as_f64().expect("low-pass");
        assert!((bw - 2.0).abs() < 0.2, "{m}: {bw}");
    }
    let md = gyroarray(&["compare", "-q", "--methods", "raw,sage-husa"], None);
    let text = String::from_utf8_lossy(&md.stdout);
    assert!(text.contains("| array | sage-husa |") && text.contains("0.0066"), "{text}");
    assert!(text.contains("Against the paper"), "{text}");
}

#[test]
fn on_the_kth_array_the_array_methods_beat_the_best_single_imu() {
    let file = concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/data/kth_mimu4444_exp1_static_gz.csv");
    let o = gyroarray(&["compare", file, "--single", "imu6_gz_dps", "--format", "json", "-q"], None);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_slice(&o.stdout).expect("JSON");
    let st = rows(&v, "static");
    let best_single = find(st, "single", "raw")["std_dps"].as_f64().expect("std");
    for m in ["raw", "average", "kalman", "moving-average", "wavelet", "wavelet-swt", "sage-husa"] {
        let a = find(st, "array", m)["std_dps"].as_f64().expect("std");
        assert!(a < best_single, "{m}: {a} vs the best single IMU {best_single}");
    }
}

#[test]
fn the_html_report_is_self_contained_and_renders_in_chromium() {
    let dir = tempfile::tempdir().expect("tempdir");
    let html = dir.path().join("report.html");
    let o = gyroarray(&["compare", "-q", "--format", "html", "-o", html.to_str().expect("utf-8")], None);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&html).expect("report");
    assert!(text.starts_with("<!DOCTYPE html>"));
    assert_eq!(text.matches("<svg").count(), 4, "two Allan plots, the moving test, the trade-off");
    for external in ["<script", "<link", "src=", "url("] {
        assert!(!text.contains(external), "the report must need no network: found {external}");
    }
    let Some(chromium) =
        ["/usr/bin/chromium", "/usr/bin/chromium-browser"].into_iter().find(|p| std::path::Path::new(p).exists())
    else {
        println!("SKIPPED the Chromium screenshot: no chromium on this machine (.ci/run installs Debian's)");
        return;
    };
    let shot = dir.path().join("shot.png");
    let run = std::process::Command::new(chromium)
        .args(["--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars", "--window-size=1200,2400"])
        .arg(format!("--screenshot={}", shot.display()))
        .arg(format!("file://{}", html.display()))
        .output()
        .expect("chromium runs");
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&shot).expect("screenshot")));
    let mut reader = decoder.read_info().expect("a PNG");
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).expect("a frame");
    let px = &buf[..info.buffer_size()];
    let channels = info.color_type.samples();
    let dark = px.chunks(channels).filter(|p| p.iter().take(3).any(|&c| c < 200)).count();
    let total = px.len() / channels;
    assert!(dark * 100 > total, "the screenshot is blank: {dark} of {total} pixels drawn");
}

/// --moving takes the moving test from a recording with a truth column: the lag of a filter
/// is measured on it (the moving average of 33 samples at 150 Hz lags 16 samples, 0.107 s).
#[test]
fn a_moving_recording_with_truth_gives_the_moving_rows() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mv = dir.path().join("moving.csv");
    let m = mv.to_str().expect("utf-8");
    let sim = gyroarray(
        &["simulate", "--preset", "paper", "--duration", "60", "--profile", "sine:20:0.5", "-q", "-o", m],
        None,
    );
    assert!(sim.status.success(), "{}", stderr(&sim));
    let o = gyroarray(&["compare", "--moving", m, "--methods", "raw,moving-average", "--format", "json", "-q"], None);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_slice(&o.stdout).expect("JSON");
    let lag = find(rows(&v, "dynamic"), "array", "moving-average")["lag_s"].as_f64().expect("lag");
    assert!((lag - 16.0 / 150.0).abs() < 0.01, "{lag}");
    // The same from stdin (read once).
    let bytes = std::fs::read(&mv).expect("read back");
    let o2 = gyroarray(
        &["compare", "--moving", "-", "--methods", "raw,moving-average", "--format", "json", "-q"],
        Some(&bytes),
    );
    assert!(o2.status.success(), "{}", stderr(&o2));
    assert_eq!(o2.stdout, o.stdout);
    let bad = gyroarray(&["compare", "--moving", m, "--columns", "gyro_1"], None);
    assert_eq!(bad.status.code(), Some(2), "{}", stderr(&bad));
}

#[test]
fn bad_input_exits_2_naming_the_problem() {
    let cases: [(&[&str], &str); 4] = [
        (&["compare", "--methods", "raw,kalmann"], "--methods: unknown method `kalmann`"),
        (&["compare", "--single", "gyro_9"], "--single: no column `gyro_9`"),
        (&["compare", "--simulate", "nonesuch"], "--simulate"),
        (&["compare", "--sine", "fast"], "--sine"),
    ];
    for (args, want) in cases {
        let o = gyroarray(args, None);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(want), "{args:?}: {}", stderr(&o));
    }
}
