//! `gyroarray allan` end to end.

mod common;

use common::{gyroarray, stderr};
use std::process::Output;

#[test]
fn json_schema_from_stdin_and_files_agree() {
    let sim = gyroarray(&["simulate", "--preset", "paper", "--duration", "120", "-q"], None);
    assert!(sim.status.success());
    let o = gyroarray(&["allan", "-", "--format", "json", "--columns", "gyro_1,gyro_2"], Some(&sim.stdout));
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("JSON");
    assert_eq!(v["schema"], "gyroarray.allan/1");
    assert_eq!(v["rate_hz"], 150.0);
    assert_eq!(v["units"], "deg/s");
    assert_eq!(v["deviation"], "oadev");
    assert!((v["ci_level"].as_f64().unwrap() - 0.6827).abs() < 1e-4);
    let chans = v["channels"].as_array().unwrap();
    assert_eq!(chans.len(), 2);
    assert_eq!(chans[0]["name"], "gyro_1");
    assert_eq!(chans[0]["samples"], 18000);
    for p in chans[0]["points"].as_array().unwrap() {
        for k in ["tau_s", "m", "dev", "ci_low", "ci_high", "edf", "alpha"] {
            assert!(p[k].is_number(), "{k} in {p}");
        }
        assert!(p["ci_low"].as_f64() <= p["dev"].as_f64() && p["dev"].as_f64() <= p["ci_high"].as_f64());
    }
    for t in ["quantization_deg", "arw_deg_sqrt_h", "bias_instability_deg_h", "rrw_deg_h_sqrt_h", "rate_ramp_deg_h2"] {
        let term = &chans[0]["noise"][t];
        for k in ["value", "ci_low", "ci_high"] {
            assert!(term[k].as_f64().is_some_and(f64::is_finite), "{t}.{k}: {term}");
        }
        assert!(term["upper_bound_only"].is_boolean());
    }
    // The same numbers from a file, in CSV form.
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("p.csv");
    std::fs::write(&f, &sim.stdout).unwrap();
    let c = gyroarray(&["allan", f.to_str().unwrap(), "--format", "csv", "--columns", "gyro_1"], None);
    assert!(c.status.success(), "{}", stderr(&c));
    let text = String::from_utf8(c.stdout).unwrap();
    let first = text.lines().nth(1).unwrap();
    let dev: f64 = first.split(',').nth(3).unwrap().parse().unwrap();
    assert_eq!(dev, chans[0]["points"][0]["dev"].as_f64().unwrap());
    // The table names the terms in the units users want.
    let t = gyroarray(&["allan", f.to_str().unwrap()], None);
    let table = String::from_utf8(t.stdout).unwrap();
    for needle in ["deg/sqrt(h)", "deg/h/sqrt(h)", "rad/s/sqrt(Hz)", "gyroscope_random_walk", "gyro_4"] {
        assert!(table.contains(needle), "{needle} missing from\n{table}");
    }
    assert!(!table.contains("truth\n"), "the truth column is not a gyro");
    assert!(!table.contains("NaN"));
    // Kalibr's imu.yaml: the largest noise density over the columns, in rad/s/sqrt(Hz).
    let y = dir.path().join("imu.yaml");
    let k = gyroarray(&["allan", f.to_str().unwrap(), "--kalibr", y.to_str().unwrap(), "--format", "json"], None);
    assert!(k.status.success(), "{}", stderr(&k));
    let yaml = std::fs::read_to_string(&y).unwrap();
    let v: serde_json::Value = serde_json::from_slice(&k.stdout).unwrap();
    let max_nd = v["channels"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["kalibr"]["gyroscope_noise_density"].as_f64().unwrap())
        .fold(0.0, f64::max);
    let line = yaml.lines().find(|l| l.starts_with("gyroscope_noise_density:")).expect("key");
    let got: f64 = line.split(':').nth(1).unwrap().trim().parse().unwrap();
    assert_eq!(got, max_nd);
    assert!(yaml.contains("update_rate: 150"));
    assert!(yaml.lines().any(|l| l.starts_with("gyroscope_random_walk:")));
    // --stream gives the same curve without loading the file.
    let st = gyroarray(&["allan", "-", "--stream", "--format", "csv", "--columns", "gyro_1"], Some(&sim.stdout));
    assert!(st.status.success(), "{}", stderr(&st));
    let st_text = String::from_utf8(st.stdout).unwrap();
    for (a, b) in st_text.lines().zip(text.lines()).skip(1) {
        let (x, y): (f64, f64) =
            (a.split(',').nth(3).unwrap().parse().unwrap(), b.split(',').nth(3).unwrap().parse().unwrap());
        assert!((x / y - 1.0).abs() < 1e-9, "{a} vs {b}");
    }
    // The plot: an SVG with the channels, the models and the slope lines labelled.
    let svg_path = dir.path().join("a.svg");
    let p = gyroarray(
        &["allan", f.to_str().unwrap(), "--columns", "gyro_1,gyro_2", "--plot", svg_path.to_str().unwrap()],
        None,
    );
    assert!(p.status.success(), "{}", stderr(&p));
    let svg = std::fs::read_to_string(&svg_path).unwrap();
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    for label in [
        "gyro_1",
        "gyro_2",
        "line: the fitted noise model",
        "slope -1/2: N",
        "slope 0: 0.664 B",
        "averaging time tau, s",
    ] {
        assert!(svg.contains(label), "{label} not in the SVG");
    }
    // ARW near the preset's 0.70 deg/sqrt(h) = 2.04e-4 rad/s/sqrt(Hz) (a 40 Hz filter pulls it low).
    assert!(got > 1.0e-4 && got < 3.0e-4, "{got}");
}

#[test]
fn raw_f64_and_units() {
    let dir = tempfile::tempdir().unwrap();
    let mut bytes = Vec::new();
    let mut csv = String::from("time_s,x\n");
    for k in 0..4000u64 {
        let v = (((k * 7919) % 1009) as f64 / 1009.0 - 0.5) * 0.01; // rad/s
        bytes.extend_from_slice(&v.to_le_bytes());
        csv.push_str(&format!("{},{}\n", k as f64 / 100.0, v));
    }
    let bin = dir.path().join("x.bin");
    let txt = dir.path().join("x.csv");
    std::fs::write(&bin, &bytes).unwrap();
    std::fs::write(&txt, &csv).unwrap();
    let a = gyroarray(
        &[
            "allan",
            bin.to_str().unwrap(),
            "--input-format",
            "f64",
            "--rate",
            "100",
            "--units",
            "rads",
            "--format",
            "csv",
        ],
        None,
    );
    let b = gyroarray(&["allan", txt.to_str().unwrap(), "--units", "rads", "--format", "csv"], None);
    assert!(a.status.success() && b.status.success(), "{} {}", stderr(&a), stderr(&b));
    let devs = |o: &Output| -> Vec<f64> {
        String::from_utf8_lossy(&o.stdout)
            .lines()
            .skip(1)
            .map(|l| l.split(',').nth(3).unwrap().parse().unwrap())
            .collect()
    };
    let (da, db) = (devs(&a), devs(&b));
    assert_eq!(da.len(), db.len());
    for (x, y) in da.iter().zip(&db) {
        // The CSV's rate comes from its time stamps: equal to 1e-12.
        assert!((x / y - 1.0).abs() < 1e-9, "{x} vs {y}");
    }
    // rad/s became deg/s: the first point is about 57.3 x the raw one.
    let raw =
        gyroarray(&["allan", bin.to_str().unwrap(), "--input-format", "f64", "--rate", "100", "--format", "csv"], None);
    assert!((devs(&a)[0] / devs(&raw)[0] - 57.29577951308232).abs() < 1e-9);
}

#[test]
fn bad_input_exits_2_with_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.txt");
    let cases: &[(&str, &[u8], &[&str])] = &[
        ("empty.csv", b"", &["empty.csv:1:1", "empty file"]),
        ("header.csv", b"time_s,g\n", &["header.csv", "no data rows"]),
        ("one.csv", b"time_s,g\n0,1\n", &["one.csv", "one sample"]),
        ("nan.csv", b"time_s,g\n0,1\n0.1,NaN\n0.2,1\n", &["nan.csv:3:5", "not a finite number"]),
        ("text.csv", b"time_s,g\n0,1\n0.1,abc\n", &["text.csv:3:5", "expected a number, found `abc`"]),
        ("ragged.csv", b"time_s,g\n0,1\n0.1\n", &["ragged.csv:3:1", "expected 2 fields", "`g` left out"]),
        ("long.csv", b"time_s,g\n0,1\n0.1,2,3\n", &["long.csv:3:1", "expected 2 fields"]),
        ("back.csv", b"time_s,g\n0,1\n0.1,2\n0.05,3\n", &["back.csv:4:1", "does not increase"]),
        ("short.csv", b"time_s,g\n0,1\n0.1,2\n", &["short.csv", "no oadev point"]),
        ("inf.csv", b"time_s,g\n0,1\n0.1,-inf\n0.2,1\n", &["inf.csv:3:5", "-inf is not a finite number"]),
        ("dup.csv", b"time_s,g\n0,1\n0.1,2\n0.1,3\n", &["dup.csv:4:1", "time 0.1 s repeats"]),
        ("binary.csv", b"\x89\x00\x17\xfe,\xff\x10\n\x01\x02,\x03\n", &["binary.csv:1:1", "not text"]),
    ];
    for (name, content, needles) in cases {
        let f = dir.path().join(name);
        std::fs::write(&f, content).unwrap();
        let o = gyroarray(&["allan", f.to_str().unwrap(), "-o", out.to_str().unwrap()], None);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{name}: {err}");
        for n in *needles {
            assert!(err.contains(n), "{name}: `{n}` not in {err}");
        }
        assert!(!err.contains("panicked"));
        assert!(!out.exists(), "{name}: output written");
    }
    let bin = dir.path().join("odd.bin");
    std::fs::write(&bin, [0u8; 20]).unwrap();
    let o = gyroarray(&["allan", bin.to_str().unwrap(), "--input-format", "f64", "--rate", "10"], None);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("20 bytes is not a whole number"), "{}", stderr(&o));
    let o = gyroarray(&["allan", "/nonexistent/x.csv"], None);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("/nonexistent/x.csv"));
    let o = gyroarray(&["allan", bin.to_str().unwrap(), "--taus", "sometimes"], None);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--taus"));
}

/// A EuRoC `imu0/data.csv` (ns timestamps, rad/s gyros, accelerometer columns) is recognised:
/// `gyroarray allan` on it gives the numbers of the same rates as a deg/s CSV.
#[test]
fn euroc_csv_reads_as_the_equivalent_deg_per_s_csv() {
    let sim = gyroarray(&["simulate", "--preset", "paper", "--duration", "60", "-q"], None);
    assert!(sim.status.success());
    let text = String::from_utf8_lossy(&sim.stdout);
    let mut euroc = String::from(
        "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]\n",
    );
    let mut plain = String::from("time_s,gx,gy,gz\n");
    let t0: u64 = 1_403_636_579_758_555_392;
    for (k, line) in text.lines().skip(1).enumerate() {
        let f: Vec<f64> = line.split(',').map(|v| v.parse().expect("number")).collect();
        // Integer nanoseconds, as EuRoC writes them: 150 Hz is 6666666.67 ns per sample.
        let ns = t0 + (k as f64 * 1e9 / 150.0).round() as u64;
        let rad: Vec<f64> = f[1..4].iter().map(|d| d.to_radians()).collect();
        euroc += &format!("{ns},{},{},{},9.81,0.01,-0.02\n", rad[0], rad[1], rad[2]);
        let back: Vec<f64> = rad.iter().map(|r| r * gyroarray::units::DEG_PER_RAD).collect();
        plain += &format!("{},{},{},{}\n", (ns - t0) as f64 * 1e-9, back[0], back[1], back[2]);
    }
    let a = gyroarray(&["allan", "-", "--format", "csv"], Some(euroc.as_bytes()));
    assert!(a.status.success(), "{}", stderr(&a));
    let b = gyroarray(&["allan", "-", "--format", "csv"], Some(plain.as_bytes()));
    assert!(b.status.success(), "{}", stderr(&b));
    let rows = |o: &Output| -> Vec<Vec<String>> {
        String::from_utf8_lossy(&o.stdout).lines().skip(1).map(|l| l.split(',').map(String::from).collect()).collect()
    };
    let (ra, rb) = (rows(&a), rows(&b));
    assert_eq!(ra.len(), rb.len());
    assert!(ra.len() > 30, "three channels of points");
    for (x, y) in ra.iter().zip(&rb) {
        assert!(x[0].starts_with("w_RS_S_"), "{x:?}");
        for c in [1, 3] {
            let (u, v): (f64, f64) = (x[c].parse().expect("number"), y[c].parse().expect("number"));
            assert!((u - v).abs() <= 1e-12 * v.abs(), "{x:?} vs {y:?}");
        }
    }
}

/// A phone-style IMU log, gyros in rad/s and accelerometers in g (issue 26, item 5):
/// `--columns accel` analyses the accelerometers in m/s^2 with their own terms, `--kalibr`
/// writes all four noise entries from the one log, the filters refuse accelerometers.
#[test]
fn accelerometers_are_analysed_in_m_s2_and_kalibr_gets_all_four_entries() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("imu.csv");
    // 200 Hz for 120 s: white noise of 0.01 rad/s and 0.002 g per sample (an xorshift
    // generator's uniforms, variance 1/3 of the square of their half-width), gravity on z.
    let mut s: u64 = 0x2545_F491_4F6C_DD1D;
    let mut u = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    let half = 3f64.sqrt();
    let mut t = String::from("time_s,gyr_x (rad/s),gyr_y (rad/s),gyr_z (rad/s),acc_x (g),acc_y (g),acc_z (g)\n");
    for k in 0..24_000 {
        let g: Vec<f64> = (0..3).map(|_| 0.01 * half * u()).collect();
        let a: Vec<f64> = (0..3).map(|i| 0.002 * half * u() + if i == 2 { 1.0 } else { 0.0 }).collect();
        t += &format!(
            "{:.3},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6}\n",
            k as f64 / 200.0,
            g[0],
            g[1],
            g[2],
            a[0],
            a[1],
            a[2]
        );
    }
    std::fs::write(&f, t).unwrap();
    let file = f.to_str().unwrap();
    let o = gyroarray(&["allan", file, "--columns", "accel", "--format", "json"], None);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let chans = v["channels"].as_array().unwrap();
    assert_eq!(chans.len(), 3);
    for c in chans {
        assert_eq!(c["units"], "m/s^2", "{c}");
        // White noise of 0.002 g = 0.0196 m/s^2 per sample at 200 Hz: a velocity random walk
        // of 0.0196 / sqrt(200) m/s^2/sqrt(Hz), Kalibr's accelerometer_noise_density.
        let nd = c["kalibr"]["accelerometer_noise_density"].as_f64().unwrap();
        let want = 0.002 * 9.80665 / 200f64.sqrt();
        assert!((nd / want - 1.0).abs() < 0.05, "{nd} against {want}");
        let vrw = c["noise"]["vrw_m_s_sqrt_h"]["value"].as_f64().unwrap();
        assert!((vrw / (nd * 60.0) - 1.0).abs() < 1e-12, "{vrw}");
        for k in ["bias_instability_m_s2", "acceleration_rw_m_s2_sqrt_h"] {
            assert!(c["noise"][k]["value"].is_number(), "{k}: {c}");
        }
    }
    let table = String::from_utf8(gyroarray(&["allan", file, "--columns", "accel"], None).stdout).unwrap();
    for needle in ["oadev_mps2", "velocity random walk N", "m/s/sqrt(h)", "accelerometer_noise_density", "mg"] {
        assert!(table.contains(needle), "{needle} missing from\n{table}");
    }
    // Kalibr: one run, the gyros in rad/s/sqrt(Hz) and the accelerometers in m/s^2/sqrt(Hz).
    let y = dir.path().join("imu.yaml");
    let k = gyroarray(&["allan", file, "--kalibr", y.to_str().unwrap(), "-q"], None);
    assert!(k.status.success(), "{}", stderr(&k));
    let yaml = std::fs::read_to_string(&y).unwrap();
    let entry = |key: &str| -> f64 {
        let l = yaml.lines().find(|l| l.starts_with(&format!("{key}: "))).unwrap_or_else(|| panic!("{key}:\n{yaml}"));
        l[key.len() + 2..].parse().unwrap()
    };
    let gyro_nd = entry("gyroscope_noise_density");
    assert!((gyro_nd / (0.01 / 200f64.sqrt()) - 1.0).abs() < 0.1, "{gyro_nd}");
    assert!((entry("accelerometer_noise_density") / (0.002 * 9.80665 / 200f64.sqrt()) - 1.0).abs() < 0.1);
    for key in ["gyroscope_random_walk", "accelerometer_random_walk"] {
        assert!(entry(key) >= 0.0, "{key}");
    }
    assert_eq!(entry("update_rate"), 200.0);
    assert!(!yaml.contains("add the accelerometer"), "{yaml}");
    // The table of that run shows both sensors.
    let both = String::from_utf8(k.stdout).unwrap();
    assert!(both.contains("acc_z (g)") && both.contains("gyr_x (rad/s)"), "{both}");
    // A gyro-only run's file says what is missing; the filters refuse accelerometers.
    let sim = gyroarray(&["simulate", "--preset", "paper", "--duration", "60", "-q"], None);
    let g = gyroarray(&["allan", "-", "--kalibr", y.to_str().unwrap(), "-q"], Some(&sim.stdout));
    assert!(g.status.success(), "{}", stderr(&g));
    let yaml = std::fs::read_to_string(&y).unwrap();
    assert!(yaml.contains("No accelerometer columns were analysed"), "{yaml}");
    assert!(!yaml.contains("accelerometer_noise_density:"), "{yaml}");
    let d = gyroarray(&["denoise", file, "--columns", "accel", "--method", "average"], None);
    assert_eq!(d.status.code(), Some(2));
    assert!(stderr(&d).contains("is an accelerometer"), "{}", stderr(&d));
    // Accelerometers that vibrate (0.5 g per sample, as on a flying drone) are not at rest.
    let shaken = dir.path().join("shaken.csv");
    let mut t = String::from("time_s,acc_x (g)\n");
    for k in 0..24_000 {
        t += &format!("{:.3},{:.6}\n", k as f64 / 200.0, 0.5 * half * u());
    }
    std::fs::write(&shaken, t).unwrap();
    let o = gyroarray(&["allan", shaken.to_str().unwrap(), "--columns", "accel"], None);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("not at rest, so the noise terms describe the motion, not the sensor"),
        "{}",
        stderr(&o)
    );
    assert!(stderr(&o).contains("beyond any sensor's noise (1 m/s^2)"), "{}", stderr(&o));
    let none = dir.path().join("gyro.csv");
    std::fs::write(&none, "time_s,gx\n0,1\n0.01,2\n0.02,3\n").unwrap();
    let e = gyroarray(&["allan", none.to_str().unwrap(), "--columns", "accel"], None);
    assert_eq!(e.status.code(), Some(2));
    assert!(stderr(&e).contains("no accelerometer columns"), "{}", stderr(&e));
}
