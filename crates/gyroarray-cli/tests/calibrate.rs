//! `gyroarray calibrate` end to end: a model from one static run carried to other runs that
//! move (the acceptance through `calibrate` + `denoise --model`), the model file's
//! content, and a recording that moves refused.

use serde_json::Value;
mod common;

use common::{gyroarray, stderr};

fn column(csv: &[u8], name: &str) -> Vec<f64> {
    let text = String::from_utf8_lossy(csv);
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let i = header.iter().position(|h| *h == name).unwrap_or_else(|| panic!("no column {name}"));
    lines.map(|l| l.split(',').nth(i).expect("field").parse().expect("number")).collect()
}

const BROADBAND: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../gyroarray-io/data/kth_random_motion.csv");

fn simulate(args: &[&str]) -> Vec<u8> {
    let mut all = vec!["simulate", "--preset", "paper", "-q"];
    all.extend_from_slice(args);
    let o = gyroarray(&all, None);
    assert!(o.status.success(), "{}", stderr(&o));
    o.stdout
}

/// RMSE against the truth after the first 2 s (the filters' start).
fn rmse(y: &[f64], truth: &[f64]) -> f64 {
    let k0 = 300;
    let n = (y.len() - k0) as f64;
    (y[k0..].iter().zip(&truth[k0..]).map(|(a, b)| (a - b) * (a - b)).sum::<f64>() / n).sqrt()
}

/// Calibrate on one static run (seed 11), filter other runs (other seeds) that move: the
/// paper's sine, the shipped hand-held motion, and a turntable and a 2 Hz vibration the
/// filters were not designed on;
/// the array and a single gyro (its own calibration), kalman and sage-husa, against the raw
/// array mean and the raw gyro.
#[test]
fn a_calibration_at_rest_carries_to_recordings_that_move() {
    let dir = tempfile::tempdir().expect("tempdir");
    let st = simulate(&["--duration", "240", "--seed", "11"]);
    let models: Vec<(String, Option<&str>)> = vec![("array".into(), None), ("single".into(), Some("gyro_1"))];
    for (name, cols) in &models {
        let path = dir.path().join(format!("{name}.json"));
        let mut args = vec!["calibrate", "-", "-q", "-o", path.to_str().expect("utf-8")];
        if let Some(c) = cols {
            args.extend_from_slice(&["--columns", c]);
        }
        let o = gyroarray(&args, Some(&st));
        assert!(o.status.success(), "{}", stderr(&o));
    }
    let profile = format!("csv:{BROADBAND}");
    // A turntable: holds and half-second ramps between them, to 180 deg/s.
    let knots = [(0.0, 0.0), (5.0, 0.0), (5.5, 90.0), (15.0, 90.0), (15.5, -45.0), (25.0, -45.0), (25.3, 0.0)];
    let knots = [&knots[..], &[(35.0, 0.0), (35.5, 180.0), (42.0, 180.0), (43.0, 0.0), (60.0, 0.0)]].concat();
    let table = dir.path().join("turntable.csv");
    let text: String = knots.iter().map(|(t, r)| format!("{t},{r}\n")).collect();
    std::fs::write(&table, format!("time_s,rate_dps\n{text}")).expect("write the profile");
    let turntable = format!("csv:{}", table.display());
    let motions: [(&str, Vec<&str>, f64, f64); 4] = [
        ("sine", vec!["--profile", "sine:20:0.1", "--duration", "60"], 0.7, 0.8),
        ("hand-held", vec!["--profile", &profile, "--duration", "60"], 0.6, 0.8),
        ("turntable", vec!["--profile", &turntable, "--duration", "60"], 0.6, 0.8),
        ("vibration", vec!["--profile", "sine:30:2", "--duration", "60"], 0.6, 0.8),
    ];
    // At rest, another run: the array's std at most 0.6x the raw mean's.
    let rest = simulate(&["--duration", "120", "--seed", "12"]);
    for (seed, (what, args, array_max, single_max)) in motions.iter().enumerate() {
        let seed = (20 + seed).to_string();
        let mut a = args.clone();
        a.extend_from_slice(&["--seed", &seed]);
        let mv = simulate(&a);
        let truth = column(&mv, "truth");
        let gyros: Vec<Vec<f64>> = (1..=4).map(|i| column(&mv, &format!("gyro_{i}"))).collect();
        let mean: Vec<f64> = (0..truth.len()).map(|k| gyros.iter().map(|g| g[k]).sum::<f64>() / 4.0).collect();
        for method in ["kalman", "sage-husa"] {
            for (name, cols) in &models {
                let model = dir.path().join(format!("{name}.json"));
                let mut args =
                    vec!["denoise", "-", "-q", "--method", method, "--model", model.to_str().expect("utf-8")];
                if let Some(c) = cols {
                    args.extend_from_slice(&["--columns", c]);
                }
                let o = gyroarray(&args, Some(&mv));
                assert!(o.status.success(), "{}", stderr(&o));
                let y = column(&o.stdout, "rate");
                let (raw, max) = if cols.is_some() { (&gyros[0], single_max) } else { (&mean, array_max) };
                let ratio = rmse(&y, &truth) / rmse(raw, &truth);
                eprintln!("{what:<10} {name:<6} {method:<9} RMSE {ratio:.3} x raw");
                assert!(ratio <= *max, "{method} on the {name} in the {what} motion: {ratio:.3} of raw");
                if cols.is_none() && *what == "sine" {
                    let o = gyroarray(&args, Some(&rest));
                    let y = column(&o.stdout, "rate");
                    let g: Vec<Vec<f64>> = (1..=4).map(|i| column(&rest, &format!("gyro_{i}"))).collect();
                    let m: Vec<f64> = (0..y.len()).map(|k| g.iter().map(|c| c[k]).sum::<f64>() / 4.0).collect();
                    let std = |v: &[f64]| gyroarray::metrics::std(&v[300..]);
                    eprintln!("at rest    {name:<6} {method:<9} std  {:.3} x raw", std(&y) / std(&m));
                    assert!(std(&y) <= 0.6 * std(&m), "{method} at rest: {} vs raw {}", std(&y), std(&m));
                }
            }
        }
    }
}

/// The model file: its schema, the gyros by name, R positive on the diagonal, each gyro's
/// terms with intervals, the sensor's bandwidth (estimated near the preset's 40 Hz, or as
/// given), the tuning it implies; --start/--end pick a stretch.
#[test]
fn the_model_file_holds_the_noise_model() {
    let st = simulate(&["--duration", "120", "--seed", "5"]);
    let o = gyroarray(&["calibrate", "-", "-q", "--end", "100"], Some(&st));
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_slice(&o.stdout).expect("JSON");
    assert_eq!(v["schema"], "gyroarray.model/1");
    assert_eq!(v["gyros"], serde_json::json!(["gyro_1", "gyro_2", "gyro_3", "gyro_4"]));
    assert_eq!(v["samples"], 15000);
    let r = v["r_dps2"].as_array().expect("R");
    for (i, row) in r.iter().enumerate() {
        let d = row[i].as_f64().expect("number");
        assert!(d > 0.0 && d.is_finite(), "{d}");
    }
    for g in v["gyro_terms"].as_array().expect("terms") {
        let arw = &g["arw_deg_sqrt_h"];
        let value = arw["value"].as_f64().expect("ARW");
        assert!(arw["ci_low"].as_f64().expect("low") <= value && value <= arw["ci_high"].as_f64().expect("high"));
    }
    let bw = v["sensor"]["bandwidth_hz"].as_f64().expect("bandwidth");
    assert!((bw / 40.0 - 1.0).abs() < 0.15, "{bw}");
    assert_eq!(v["sensor"]["source"], "estimated");
    assert!(v["tuning"].is_object(), "{}", v["tuning"]);
    let given = gyroarray(&["calibrate", "-", "-q", "--sensor-bandwidth", "35"], Some(&st));
    let g: Value = serde_json::from_slice(&given.stdout).expect("JSON");
    assert_eq!((g["sensor"]["bandwidth_hz"].as_f64(), &g["sensor"]["source"]), (Some(35.0), &Value::from("given")));
}

/// One gyro's recording that moves is not a calibration: exit 2, the column and why. An
/// array's is calibrated from the differences between its gyros, and says so.
#[test]
fn a_recording_that_moves_is_refused_for_one_gyro_and_differenced_for_an_array() {
    let mv = simulate(&["--duration", "60", "--profile", "sine:20:0.1"]);
    let o = gyroarray(&["calibrate", "-", "-q", "--columns", "gyro_2"], Some(&mv));
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("the recording moves"), "{}", stderr(&o));
    assert!(o.stdout.is_empty());
    let o = gyroarray(&["calibrate", "-"], Some(&mv));
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("from the differences between the gyros"), "{}", stderr(&o));
    let v: Value = serde_json::from_slice(&o.stdout).expect("JSON");
    assert_eq!(v["method"], "differences");
    let scale: Vec<f64> = v["scale"].as_array().expect("scales").iter().map(|s| s.as_f64().expect("number")).collect();
    assert_eq!(scale.len(), 4);
    assert!(scale.iter().all(|s| (s - 1.0).abs() < 0.05), "{scale:?}");
    assert!(v["differences"]["leak"].as_f64().is_some_and(|l| l < 1.5), "{}", v["differences"]);
}
