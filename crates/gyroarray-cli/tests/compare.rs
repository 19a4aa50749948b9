//! `gyroarray compare` end to end: the paper preset (the README's first command), a real
//! recording, the HTML report in headless Chromium, and bad input.

use serde_json::Value;
#[path = "common/browser.rs"]
mod browser;
mod common;

use common::{gyroarray, stderr};

fn rows<'a>(v: &'a Value, part: &str) -> &'a Vec<Value> {
    v[part].as_array().expect("rows")
}

/// The rows of the moving test `test`.
fn moving<'a>(v: &'a Value, test: &str) -> &'a Vec<Value> {
    let tests = v["moving"].as_array().expect("moving tests");
    tests.iter().find(|t| t["test"] == test).expect("the test")["rows"].as_array().expect("rows")
}

fn find<'a>(rows: &'a [Value], signal: &str, method: &str) -> &'a Value {
    rows.iter().find(|r| r["signal"] == signal && r["method"] == method).expect("row")
}

fn num(r: &Value, key: &str) -> f64 {
    r[key].as_f64().unwrap_or_else(|| panic!("{key} in {r}"))
}

/// The acceptance on the paper preset, defaults only: at rest the array filters at
/// most 0.55x the raw std, on the paper's sine at most 0.7x (array) and 0.8x (single) the raw
/// RMSE, on the shipped broadband motion at most 0.6x and 0.8x; every filter lowers the noise
/// at rest; the paper's exact forms are there too (and worse than raw in motion, as the paper's
/// filter is).
#[test]
fn the_paper_preset_every_filter_helps_at_rest_and_the_defaults_help_in_motion() {
    let o = gyroarray(&["compare", "--format", "json", "-q"], None);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_slice(&o.stdout).expect("JSON");
    assert_eq!(v["schema"], "gyroarray.compare/2");
    let st = rows(&v, "static");
    assert_eq!(st.len(), 17, "8 single rows (no average) and 9 array rows");
    let (sine, broad) = (moving(&v, "sine"), moving(&v, "broadband"));
    assert_eq!((sine.len(), broad.len()), (17, 17));
    let std = |s, m| num(find(st, s, m), "std_dps");
    assert!(std("array", "raw") < std("single", "raw"));
    for r in st {
        let (s, m) = (r["signal"].as_str().expect("signal"), r["method"].as_str().expect("method"));
        assert!(num(r, "delay_s").is_finite(), "{s} {m}");
        if m != "raw" && m != "average" {
            assert!(std(s, m) < std(s, "raw"), "{s} {m}: {} vs raw {}", std(s, m), std(s, "raw"));
        }
    }
    for m in ["kalman", "sage-husa"] {
        let rest = num(find(st, "array", m), "std_ratio_to_raw");
        assert!(rest <= 0.55, "array {m} at rest: {rest}");
        for (test, rows, array_max, single_max) in [("sine", sine, 0.7, 0.8), ("broadband", broad, 0.6, 0.8)] {
            let a = num(find(rows, "array", m), "rmse_ratio_to_raw");
            let s = num(find(rows, "single", m), "rmse_ratio_to_raw");
            assert!(a <= array_max && s <= single_max, "{m} on the {test}: array {a}, single {s}");
        }
        // Narrow at rest (0.5 Hz by default), open in motion.
        let r = find(st, "array", m);
        let bw = num(r, "bandwidth_hz");
        assert!((bw - 0.5).abs() < 0.05, "{m}: {bw}");
        assert!(r["bandwidth_motion_hz"].is_null() || num(r, "bandwidth_motion_hz") > 20.0, "{m}: {r}");
    }
    let paper = num(find(sine, "array", "kalman-paper"), "rmse_ratio_to_raw");
    assert!(paper > 1.0, "the paper's form lags the sine: {paper}");
    let md = gyroarray(&["compare", "-q", "--methods", "raw,sage-husa,sage-husa-paper"], None);
    let text = String::from_utf8_lossy(&md.stdout);
    let verdict = text.find("## Verdict").expect("the verdict");
    assert!(verdict < text.find("## Table 1").expect("Table 1"), "the verdict leads");
    // The paper's Sage-Husa figure (0.0066 deg/s on the array) stands beside its own filter,
    // the adaptive default has none.
    let table1 = &text[text.find("## Table 1").unwrap()..text.find("## At rest").unwrap()];
    let array = table1.lines().find(|l| l.starts_with("| array |")).expect("the array row");
    let cells: Vec<&str> = array.split('|').map(str::trim).collect();
    assert!(!cells[3].contains('(') && cells[4].ends_with("(0.0066)"), "{table1}");
    assert!(text.contains("| array | sage-husa |"), "{text}");
}

/// `--bandwidth B` gives the filters that bandwidth at rest, within 10%, from 0.5 to 20 Hz
/// (measured by the probe, against the true rate: the sensor's own low-pass included).
#[test]
fn the_bandwidth_asked_is_the_bandwidth_measured() {
    for b in [0.5, 2.0, 5.0, 20.0] {
        let arg = b.to_string();
        let args = [
            "compare",
            "-q",
            "--format",
            "json",
            "--methods",
            "raw,kalman,sage-husa,kalman-paper",
            "--bandwidth",
            &arg,
        ];
        let o = gyroarray(&args, None);
        assert!(o.status.success(), "{}", stderr(&o));
        let v: Value = serde_json::from_slice(&o.stdout).expect("JSON");
        for signal in ["single", "array"] {
            for m in ["kalman", "sage-husa"] {
                let got = num(find(rows(&v, "static"), signal, m), "bandwidth_hz");
                assert!((got / b - 1.0).abs() <= 0.1, "{signal} {m} at {b} Hz: {got} Hz");
            }
        }
    }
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
    assert_eq!(
        text.matches("<svg").count(),
        10,
        "six Allan plots (single and array; the defaults, the paper's filters, the smoothers), the three moving \
         tests (sine, broadband, one bad gyro), the trade-off"
    );
    // The paper's figures stand beside the paper's filters, not the adaptive defaults.
    assert!(text.contains("<th>kalman-paper</th>") && text.contains("<th>sage-husa-paper</th>"), "Table 1's columns");
    // Each Allan panel shows a few series, the fitted model line only for the unfiltered signals.
    let filtered =
        ["kalman", "sage-husa", "kalman-paper", "sage-husa-paper", "moving-average", "wavelet", "wavelet-swt"];
    for panel in text.split("<svg").skip(1).take(6) {
        let shown = filtered
            .iter()
            .filter(|m| panel.lines().any(|l| l.trim() == **m || l.trim().starts_with(&format!("{m} (on "))))
            .count();
        assert!((2..=3).contains(&shown), "{shown} filtered series in one Allan panel");
        assert_eq!(panel.matches("line: the fitted noise model").count(), 1, "one legend entry for the model lines");
    }
    for external in ["<script", "<link", "src=", "url("] {
        assert!(!text.contains(external), "the report must need no network: found {external}");
    }
    let Some(chromium) = browser::chromium() else { return };
    let shot = browser::screenshot(chromium, &html, 1200, 2400);
    let (dark, total) = (shot.drawn(0..shot.width, 0..shot.height), shot.width * shot.height);
    assert!(dark * 100 > total, "the screenshot is blank: {dark} of {total} pixels drawn");
    // It opens with its verdict, and every figure has a caption.
    let first_table = text.find("<table").expect("a table");
    assert!(text[..first_table].contains("<h2>Verdict</h2>"), "the report opens with its verdict");
    assert_eq!(text.matches("<figcaption>").count(), 10);
}

/// --moving takes the moving test from a recording with a truth column: the lag of a filter
/// is measured on it (the moving average of 133 samples at 150 Hz lags 66 samples, 0.44 s).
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
    let lag = num(find(moving(&v, "moving"), "array", "moving-average"), "lag_s");
    assert!((lag - 66.0 / 150.0).abs() < 0.01, "{lag}");
    // The same from stdin (read once).
    let bytes = std::fs::read(&mv).expect("read back");
    let o2 = gyroarray(
        &["compare", "--moving", "-", "--methods", "raw,moving-average", "--format", "json", "-q"],
        Some(&bytes),
    );
    assert!(o2.status.success(), "{}", stderr(&o2));
    let v2: Value = serde_json::from_slice(&o2.stdout).expect("JSON");
    assert_eq!(moving(&v2, "stdin"), moving(&v, "moving"));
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
