//! `gyroarray info` end to end.

use serde_json::Value;
mod common;

use common::{gyroarray, stderr};

fn info(args: &[&str], stdin: Option<&[u8]>) -> Value {
    let mut all = vec!["info"];
    all.extend_from_slice(args);
    all.extend_from_slice(&["--format", "json"]);
    let o = gyroarray(&all, stdin);
    assert!(o.status.success(), "{}", stderr(&o));
    serde_json::from_slice(&o.stdout).expect("JSON")
}

#[test]
fn rate_jitter_gaps_ranges_and_saturation_are_reported() {
    let file = concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/data/kth_mimu4444_exp1_static_gz.csv");
    let v = info(&[file], None);
    assert_eq!(v["schema"], "gyroarray.info/1");
    assert_eq!(v["samples"], 1442);
    assert!((v["rate_hz"].as_f64().expect("rate") - 62.5).abs() < 1e-9);
    assert_eq!(v["columns"].as_array().expect("columns").len(), 8);
    assert_eq!(v["time_steps"]["gaps"], 0);
    // Two samples missing after t = 0.02 s (line 4): one gap of 0.03 s, before line 5.
    let gap = b"time_s,g\n0,1\n0.01,2\n0.02,3\n0.05,4\n0.06,5\n0.07,6\n".as_slice();
    let v = info(&["-"], Some(gap));
    assert_eq!(v["time_steps"]["gaps"], 1);
    assert_eq!(v["time_steps"]["first_gap_line"], 5);
    assert_eq!(v["columns"][0]["min"], 1.0);
    assert_eq!(v["columns"][0]["max"], 6.0);
    // An MPU-6050 at +-250 deg/s on a 400 deg/s sine saturates.
    let sim = gyroarray(&["simulate", "--preset", "mpu6050", "--duration", "5", "--profile", "sine:400:1", "-q"], None);
    let v = info(&["-"], Some(&sim.stdout));
    let c = &v["columns"][0];
    assert_eq!(c["max"], 250.0);
    assert!(c["saturated_high"].as_u64().expect("count") > 100, "{c}");
    assert!(c["saturated_low"].as_u64().expect("count") > 100, "{c}");
    // Raw f64.
    let dir = tempfile::tempdir().expect("tempdir");
    let raw = dir.path().join("g.f64");
    let bytes: Vec<u8> = [1.0f64, 10.0, 2.0, 20.0, 3.0, 30.0].iter().flat_map(|x| x.to_le_bytes()).collect();
    std::fs::write(&raw, bytes).expect("write");
    let r = raw.to_str().expect("utf-8");
    let v = info(&[r, "--input-format", "f64", "--channels", "2", "--rate", "10"], None);
    assert_eq!(v["samples"], 3);
    assert_eq!(v["columns"][1]["mean"], 20.0);
    // Raw i16 LSB with a scale (131 LSB per deg/s), and f32.
    let lsb = dir.path().join("g.i16");
    let bytes: Vec<u8> = [131i16, -262, 393].iter().flat_map(|x| x.to_le_bytes()).collect();
    std::fs::write(&lsb, bytes).expect("write");
    let l = lsb.to_str().expect("utf-8");
    let scale = (1.0f64 / 131.0).to_string();
    let v = info(&[l, "--input-format", "i16", "--rate", "10", "--scale", &scale], None);
    assert!((v["columns"][0]["max"].as_f64().expect("max") - 3.0).abs() < 1e-12, "{v}");
    assert!((v["columns"][0]["min"].as_f64().expect("min") + 2.0).abs() < 1e-12, "{v}");
    let f32s = dir.path().join("g.f32");
    std::fs::write(&f32s, [0.5f32, 1.5].iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>()).expect("write");
    let v = info(&[f32s.to_str().expect("utf-8"), "--input-format", "f32", "--rate", "10"], None);
    assert_eq!(v["columns"][0]["mean"], 1.0);
    // A torn frame is named by its byte offset.
    let torn = dir.path().join("torn.i16");
    std::fs::write(&torn, [1u8, 0, 2]).expect("write");
    let o = gyroarray(&["info", torn.to_str().expect("utf-8"), "--input-format", "i16", "--rate", "10"], None);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("byte offset 2"), "{}", stderr(&o));
}
