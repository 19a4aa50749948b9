//! Column roles and axes from the header (issue 17, items 1, 2, 4 and 6): only gyro columns
//! are rates, columns about different axes are not fused, a recording that moves is said to,
//! and `info` and `allan` agree on the rate.

mod common;

use common::{gyroarray, stderr};
use std::path::Path;

/// A small xorshift source of noise in [-0.5, 0.5).
struct Noise(u64);

impl Noise {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    }
}

/// `rows` rows of `header` at 100 Hz: the first column the time, each other `value(k, col)`
/// plus noise.
fn table(header: &str, rows: usize, value: impl Fn(usize, usize) -> f64) -> String {
    let cols = header.split(',').count();
    let mut n = Noise(0x2545_f491_4f6c_dd1d);
    let mut s = format!("{header}\n");
    for k in 0..rows {
        s += &format!("{}", k as f64 / 100.0);
        for c in 1..cols {
            s += &format!(",{:.6}", value(k, c) + 0.2 * n.next());
        }
        s.push('\n');
    }
    s
}

fn write(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).expect("write");
    p.to_str().expect("utf-8").to_string()
}

fn run(args: &[&str]) -> (Option<i32>, String, String) {
    let o = gyroarray(args, None);
    (o.status.code(), String::from_utf8_lossy(&o.stdout).into_owned(), stderr(&o))
}

fn json(args: &[&str]) -> serde_json::Value {
    let (code, out, err) = run(args);
    assert_eq!(code, Some(0), "{args:?}: {err}");
    serde_json::from_str(&out).expect("json")
}

fn channel_names(v: &serde_json::Value) -> Vec<String> {
    v["channels"].as_array().expect("channels").iter().map(|c| c["name"].as_str().expect("name").to_string()).collect()
}

/// `time,gx,gy,gz,ax,ay,az,temp_c`: an IMU with its accelerometer (1 g on z) and temperature.
fn typical(dir: &Path) -> String {
    let t = table("time,gx,gy,gz,ax,ay,az,temp_c", 3000, |_, c| match c {
        6 => 1.0,
        7 => 25.0,
        _ => 0.0,
    });
    write(dir, "typical.csv", &t)
}

#[test]
fn only_gyro_columns_are_rates() {
    let dir = tempfile::tempdir().expect("tempdir");
    let f = typical(dir.path());
    let v = json(&["allan", &f, "--format", "json"]);
    assert_eq!(channel_names(&v), ["gx", "gy", "gz"]);
    // x-io's logger: the accelerometer (g) and the magnetometer (uT) are not analysed.
    let xio = "Time (s),Gyroscope X (deg/s),Gyroscope Y (deg/s),Gyroscope Z (deg/s),Accelerometer X (g),\
               Accelerometer Y (g),Accelerometer Z (g),Magnetometer X (uT),Magnetometer Y (uT),Magnetometer Z (uT)";
    let x = write(dir.path(), "xio.csv", &table(xio, 3000, |_, c| if c >= 7 { 30.0 } else { 0.0 }));
    let v = json(&["allan", &x, "--format", "json"]);
    assert_eq!(channel_names(&v), ["Gyroscope X (deg/s)", "Gyroscope Y (deg/s)", "Gyroscope Z (deg/s)"]);
    // info shows every column with its role and axis, and which are read as rates.
    let v = json(&["info", &x, "--format", "json"]);
    let cols = v["columns"].as_array().expect("columns");
    assert_eq!(cols.len(), 9);
    let roles: Vec<(&str, &str, bool)> = cols
        .iter()
        .map(|c| (c["role"].as_str().unwrap(), c["axis"].as_str().unwrap_or("-"), c["read_as_rate"].as_bool().unwrap()))
        .collect();
    assert_eq!(roles[0], ("gyro", "x", true));
    assert_eq!(roles[5], ("accelerometer", "z", false));
    assert_eq!(roles[7], ("magnetometer", "y", false));
    assert_eq!(cols[7]["unit"], "as in the file");
    let (code, text, _) = run(&["info", &f]);
    assert_eq!(code, Some(0));
    assert!(text.contains("temp_c") && text.contains("temperature"), "{text}");
    // A column that is not a rate is neither scaled nor held to the plausible rate: a
    // pressure in Pa beside a gyro.
    let p = write(
        dir.path(),
        "baro.csv",
        &table("time_s,gz_dps,pressure_pa", 500, |_, c| if c == 2 { 101_325.0 } else { 0.0 }),
    );
    let v = json(&["info", &p, "--format", "json", "--scale", "2"]);
    assert!((v["columns"][1]["mean"].as_f64().unwrap() - 101_325.0).abs() < 1.0, "{v}");
    // Columns a name says nothing about are still read when no column says gyro.
    let plain = write(dir.path(), "plain.csv", &table("time_s,a,b", 500, |_, _| 0.0));
    assert_eq!(channel_names(&json(&["allan", &plain, "--format", "json"])), ["a", "b"]);
}

#[test]
fn different_axes_are_not_fused() {
    let dir = tempfile::tempdir().expect("tempdir");
    let f = typical(dir.path());
    let (code, out, err) = run(&["denoise", &f, "--method", "average"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(out.is_empty());
    assert!(err.contains("different axes") && err.contains("x: gx; y: gy; z: gz"), "{err}");
    assert!(err.contains("--axis z (the same as --columns gz)"), "{err}");
    // --axis z is --columns gz.
    let (code, by_axis, err) = run(&["denoise", &f, "--method", "average", "--axis", "z"]);
    assert_eq!(code, Some(0), "{err}");
    let (_, by_name, _) = run(&["denoise", &f, "--method", "average", "--columns", "gz"]);
    assert_eq!(by_axis, by_name);
    // Each column on its own is no fusion.
    assert_eq!(run(&["denoise", &f, "--method", "moving-average", "--window", "5", "--each"]).0, Some(0));
    // Three IMUs, three axes each: every fusing command refuses and names the columns of one axis.
    let header =
        (1..=3).flat_map(|i| ["x", "y", "z"].map(|a| format!("imu{i}_g{a}_dps"))).collect::<Vec<_>>().join(",");
    let three = write(dir.path(), "three.csv", &table(&format!("time_s,{header}"), 3000, |_, _| 0.0));
    for cmd in [&["compare", &three][..], &["calibrate", &three], &["denoise", &three, "--method", "kalman"]] {
        let (code, _, err) = run(cmd);
        assert_eq!(code, Some(2), "{cmd:?}: {err}");
        assert!(err.contains("--axis z (the same as --columns imu1_gz_dps,imu2_gz_dps,imu3_gz_dps)"), "{cmd:?}: {err}");
    }
    let o = gyroarray(&["stream", "-", "--method", "average"], Some(std::fs::read(&three).unwrap().as_slice()));
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("different axes"));
    // One axis of every IMU calibrates; an axis no column has is named.
    let (code, _, err) = run(&["calibrate", &three, "--axis", "z", "-q"]);
    assert_eq!(code, Some(0), "{err}");
    let (code, _, err) = run(&["denoise", &f, "--method", "average", "--axis", "y", "--columns", "gx"]);
    assert_eq!(code, Some(2), "{err}");
    let plain = write(dir.path(), "plain.csv", &table("time_s,a,b", 500, |_, _| 0.0));
    let (code, _, err) = run(&["denoise", &plain, "--method", "average", "--axis", "z"]);
    assert_eq!(code, Some(2));
    assert!(err.contains("no gyro column about axis z: the rate columns are a (no axis), b (no axis)"), "{err}");
    // A column not named like a rate, picked by name, is read with a warning.
    let (code, _, err) = run(&["denoise", &f, "--method", "average", "--columns", "gz,temp_c"]);
    assert_eq!(code, Some(0), "{err}");
    assert!(err.contains("`temp_c` is named like a temperature column"), "{err}");
}

/// Real logger headers not among those the issue names, read through the CLI.
#[test]
fn held_out_logger_headers() {
    let dir = tempfile::tempdir().expect("tempdir");
    // ArduPilot's IMU message: time in microseconds (TimeUS), gyro axes GyrX..GyrZ.
    let mut t = String::from("TimeUS,I,GyrX,GyrY,GyrZ,AccX,AccY,AccZ,T\n");
    let mut n = Noise(7);
    for k in 0..2000u64 {
        t += &format!("{},0,{:.5},{:.5},{:.5},0.1,0.2,-9.8,41.5\n", 1_000_000 + k * 2500, n.next(), n.next(), n.next());
    }
    let f = write(dir.path(), "ardupilot.csv", &t);
    let v = json(&["allan", &f, "--format", "json"]);
    assert_eq!(channel_names(&v), ["GyrX", "GyrY", "GyrZ"]);
    assert!((v["rate_hz"].as_f64().unwrap() - 400.0).abs() < 1e-6, "{}", v["rate_hz"]);
    // WitMotion's export: the angles (deg) and the field (uT) are not rates.
    let wit =
        "Time,AccX(g),AccY(g),AccZ(g),AsX(°/s),AsY(°/s),AsZ(°/s),AngleX(°),AngleY(°),AngleZ(°),HX(uT),HY(uT),HZ(uT)";
    let f = write(dir.path(), "wit.csv", &table(wit, 1000, |k, c| if (7..=9).contains(&c) { k as f64 } else { 0.0 }));
    let v = json(&["allan", &f, "--format", "json"]);
    assert_eq!(channel_names(&v), ["AsX(°/s)", "AsY(°/s)", "AsZ(°/s)"]);
    let (code, _, err) = run(&["denoise", &f, "--method", "average"]);
    assert_eq!(code, Some(2));
    assert!(err.contains("--axis z (the same as --columns AsZ(°/s))"), "{err}");
}

/// Two gyros at 100 Hz for 120 s, at rest but for a 90 degree turn from 30 s to 32 s and a
/// spin held at a 250 deg/s full scale from 80 s to 85 s.
fn moving(dir: &Path) -> String {
    let t = table("time_s,g1,g2", 12_000, |k, _| {
        let t = k as f64 / 100.0;
        if (30.0..32.0).contains(&t) {
            70.0 * (std::f64::consts::PI * (t - 30.0) / 2.0).sin()
        } else if (80.0..85.0).contains(&t) {
            250.0
        } else {
            0.0
        }
    });
    // The full scale is a fixed value, not noisy.
    let t: String = t
        .lines()
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            match f[0].parse::<f64>() {
                Ok(t) if (80.0..85.0).contains(&t) => format!("{},250,250\n", f[0]),
                _ => format!("{l}\n"),
            }
        })
        .collect();
    write(dir, "moving.csv", &t)
}

#[test]
fn allan_says_a_moving_recording_is_not_at_rest() {
    let dir = tempfile::tempdir().expect("tempdir");
    let f = moving(dir.path());
    let (code, _, err) = run(&["allan", &f]);
    assert_eq!(code, Some(0), "{err}");
    assert!(err.contains("not at rest"), "{err}");
    assert!(err.contains("`g1`: moves from 30.0 s to 85.0 s (2 stretches"), "{err}");
    assert!(err.contains("samples held at the sensor's full scale"), "{err}");
    assert!(err.contains("the longest still stretch: --start 32.0 --end 80.0"), "{err}");
    // --stream keeps no data: it says so from the curve and the extremes.
    let (code, _, err) = run(&["allan", &f, "--stream"]);
    assert_eq!(code, Some(0), "{err}");
    assert!(err.contains("not at rest") && err.contains("run without --stream"), "{err}");
    // The still stretch it suggests is at rest; --quiet says nothing.
    let (code, _, err) = run(&["allan", &f, "--start", "33", "--end", "79"]);
    assert_eq!(code, Some(0), "{err}");
    assert!(!err.contains("not at rest"), "{err}");
    let (_, _, err) = run(&["allan", &f, "-q"]);
    assert!(err.is_empty(), "{err}");
    // A gyro at rest draws no warning.
    let rest = write(dir.path(), "rest.csv", &table("time_s,g1,g2", 12_000, |_, _| 0.0));
    let (_, _, err) = run(&["allan", &rest]);
    assert!(!err.contains("not at rest"), "{err}");
    // --start/--end pick the samples: the stretch's count.
    let v = json(&["allan", &rest, "--start", "10", "--end", "20", "--format", "json"]);
    assert_eq!(v["channels"][0]["samples"], 1000);
    assert_eq!(run(&["allan", &rest, "--stream", "--start", "1"]).0, Some(2));
}

/// Issue 26, item 6: a gyro at rest whose bias walks (a rate random walk far above its white
/// noise, 1 h at 100 Hz: the window means drift 0.06 deg/s, hundreds of times their noise) is
/// not called moving, at any tau grid; the KTH board turned between three poses still is, at
/// the turns, and the still stretch it names is one of the poses.
#[test]
fn a_walking_bias_is_at_rest_and_the_kth_poses_are_not() {
    let dir = tempfile::tempdir().expect("tempdir");
    let cfg = write(
        dir.path(),
        "walk.toml",
        "rate_hz = 100.0\nduration_s = 3600.0\ngyros = 1\nseed = 5\n[noise]\narw_deg_sqrt_h = 0.003\n\
         bias_instability_deg_h = 0.0\nrrw_deg_h_sqrt_h = 216.0\n[sensor]\nrange_dps = 0.0\n\
         sensitivity_lsb_per_dps = 0.0\nbandwidth_hz = 0.0\n",
    );
    let walk = dir.path().join("walk.csv").display().to_string();
    assert_eq!(run(&["simulate", "-q", "--config", &cfg, "-o", &walk]).0, Some(0));
    for taus in ["octave", "per-decade:10"] {
        let (code, _, err) = run(&["allan", &walk, "--taus", taus]);
        assert_eq!(code, Some(0), "{err}");
        assert!(!err.contains("not at rest"), "{taus}: {err}");
    }
    let kth = concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/data/kth_mimu4444_exp1_poses_gz.csv");
    let (code, _, err) = run(&["allan", kth]);
    assert_eq!(code, Some(0), "{err}");
    assert!(err.contains("not at rest"), "{err}");
    assert!(err.contains("`imu1_gz_dps`: moves from 24.2 s to 73.6 s (3 stretches"), "{err}");
    assert!(err.contains("the longest still stretch: --start 0.0 --end 24.2"), "{err}");
    let (_, _, err) = run(&["allan", kth, "--start", "26.5", "--end", "47"]);
    assert!(!err.contains("not at rest"), "{err}");
}

#[test]
fn info_and_allan_agree_on_the_rate() {
    let dir = tempfile::tempdir().expect("tempdir");
    // A 0.5 s gap in 50 s at 100 Hz: the rate is the samples' (100 Hz), not the span's.
    let mut t = String::from("time_s,g1\n");
    let mut n = Noise(3);
    let mut time = 0.0;
    for k in 0..5000 {
        if k == 2500 {
            time += 0.5;
        }
        t += &format!("{time:.4},{:.5}\n", n.next());
        time += 0.01;
    }
    let f = write(dir.path(), "gap.csv", &t);
    let info = json(&["info", &f, "--format", "json"]);
    let allan = json(&["allan", &f, "--gaps", "split", "--format", "json"]);
    assert_eq!(info["rate_hz"], allan["rate_hz"]);
    assert!((info["rate_hz"].as_f64().unwrap() - 100.0).abs() < 1e-9, "{}", info["rate_hz"]);
    assert!((info["duration_s"].as_f64().unwrap() - 50.49).abs() < 1e-9, "{}", info["duration_s"]);
}

/// Rotated sensors (issue 25, item 7): IMU 2 mounted turned 90 degrees about z reads the
/// board's x rate on its -y axis and y on its x. With `--map imu2_gy=-x,imu2_gx=y`, `--axis x`
/// fuses imu1_gx with -imu2_gy: the same bytes as the board with both IMUs aligned. Without the
/// map the columns are taken by their names; a map naming a column the file lacks, or the same
/// column twice, or a bad axis: exit 2, naming it, nothing written.
#[test]
fn a_map_fuses_rotated_imus() {
    let dir = tempfile::tempdir().expect("tmp");
    let header = "time_s,imu1_gx,imu1_gy,imu2_gx,imu2_gy";
    let wx = |k: usize| 30.0 * (0.02 * k as f64).sin();
    let wy = |k: usize| 10.0 * (0.05 * k as f64).cos();
    // The noise of the aligned board, then the rotated board made of the same numbers.
    let aligned = table(header, 3000, |k, c| match c {
        1 | 3 => wx(k),
        _ => wy(k),
    });
    let mut rotated = format!("{header}\n");
    for line in aligned.lines().skip(1) {
        let v: Vec<&str> = line.split(',').collect();
        let neg = |s: &str| if let Some(rest) = s.strip_prefix('-') { rest.to_string() } else { format!("-{s}") };
        // imu2_gx reads the board's y, imu2_gy the board's -x.
        rotated += &format!("{},{},{},{},{}\n", v[0], v[1], v[2], v[4], neg(v[3]));
    }
    let a = write(dir.path(), "aligned.csv", &aligned);
    let r = write(dir.path(), "rotated.csv", &rotated);
    let out = |name: &str| dir.path().join(name).to_str().expect("utf-8").to_string();
    let (code, _, err) =
        run(&["denoise", &a, "--axis", "x", "--method", "average", "--weights", "equal", "-o", &out("a.csv"), "-q"]);
    assert_eq!(code, Some(0), "{err}");
    for axis in ["x", "y"] {
        let (oa, or) = (out(&format!("a_{axis}.csv")), out(&format!("r_{axis}.csv")));
        let base = ["denoise", "--axis", axis, "--method", "average", "--weights", "equal", "-q"];
        let (code, _, err) = run(&[&base[..], &[&a, "-o", &oa]].concat());
        assert_eq!(code, Some(0), "{err}");
        let (code, _, err) = run(&[&base[..], &[&r, "--map", "imu2_gy=-x,imu2_gx=y", "-o", &or]].concat());
        assert_eq!(code, Some(0), "{err}");
        assert_eq!(std::fs::read(&oa).expect("a"), std::fs::read(&or).expect("r"), "axis {axis}");
    }
    // Without the map the rotated board's x is imu1_gx with imu2_gx (the board's y): not equal.
    let (code, _, err) =
        run(&["denoise", &r, "--axis", "x", "--method", "average", "--weights", "equal", "-o", &out("u.csv"), "-q"]);
    assert_eq!(code, Some(0), "{err}");
    assert_ne!(std::fs::read(out("u.csv")).expect("u"), std::fs::read(out("a_x.csv")).expect("a"));
    // The model file keeps the map: a run with the model and no --map reads the columns as the
    // calibration did; another map is refused, naming both.
    let still = write(dir.path(), "still.csv", &table(header, 6000, |_, _| 0.0));
    let model = out("m.json");
    let (code, _, err) =
        run(&["calibrate", &still, "--axis", "x", "--map", "imu2_gy=-x,imu2_gx=y", "-o", &model, "-q"]);
    assert_eq!(code, Some(0), "{err}");
    let text = std::fs::read_to_string(&model).expect("model");
    assert!(text.contains("\"imu2_gy=-x\""), "{text}");
    // denoise and stream alike.
    for cmd in ["denoise", "stream"] {
        let (with, without) = (out(&format!("{cmd}_with.csv")), out(&format!("{cmd}_without.csv")));
        let (code, _, err) =
            run(&[cmd, &r, "--axis", "x", "--map", "imu2_gy=-x,imu2_gx=y", "--model", &model, "-o", &with, "-q"]);
        assert_eq!(code, Some(0), "{cmd}: {err}");
        let (code, _, err) = run(&[cmd, &r, "--axis", "x", "--model", &model, "-o", &without, "-q"]);
        assert_eq!(code, Some(0), "{cmd}: {err}");
        assert_eq!(std::fs::read(&with).expect("with"), std::fs::read(&without).expect("without"), "{cmd}");
        let refused = out(&format!("{cmd}_refused.csv"));
        let (code, _, err) = run(&[cmd, &r, "--axis", "x", "--map", "imu2_gy=x", "--model", &model, "-o", &refused]);
        assert_eq!(code, Some(2), "{cmd}: {err}");
        assert!(err.contains("differs from the map") && err.contains("imu2_gy=-x"), "{cmd}: {err}");
        assert!(!std::path::Path::new(&refused).exists(), "{cmd}");
    }
    // `info` shows the mapped axes (and the figures turned).
    let v = json(&["info", &r, "--map", "imu2_gy=-x,imu2_gx=y", "--format", "json"]);
    let col = |name: &str| v["columns"].as_array().expect("columns").iter().find(|c| c["name"] == name).cloned();
    let gy = col("imu2_gy").expect("imu2_gy");
    assert_eq!((&gy["axis"], &gy["mapped"]), (&serde_json::Value::from("x"), &serde_json::Value::from("-x")), "{gy}");
    assert_eq!(col("imu2_gx").expect("imu2_gx")["axis"], "y");
    assert!(col("imu1_gx").expect("imu1_gx").get("mapped").is_none());
    let (code, text, err) = run(&["info", &r, "--map", "imu2_gy=-x"]);
    assert_eq!(code, Some(0), "{err}");
    assert!(text.lines().any(|l| l.contains("imu2_gy") && l.contains(" -x ")), "{text}");
    for (map, says) in [
        ("imu9_gy=-x", "`imu9_gy`, which is not a column"),
        ("imu2_gy=-x,imu2_gy=y", "maps `imu2_gy` twice"),
        ("imu2_gy=w", "is not an axis"),
    ] {
        let o = out("bad.csv");
        let (code, _, err) = run(&["denoise", &r, "--axis", "x", "--map", map, "-o", &o, "-q"]);
        assert_eq!(code, Some(2), "{map}: {err}");
        assert!(err.contains(says), "{map}: {err}");
        assert!(!Path::new(&o).exists(), "{map}: wrote {o}");
    }
}

/// `--start/--end` in every subcommand that reads a recording (issue 26, item 4): `info`'s
/// figures and `compare`'s static tests over the stretch only; the KTH board still between
/// its first two turns (26.5-47 s) has a std of 0.1 deg/s there, against 9 deg/s over the
/// whole file with its turns.
#[test]
fn info_and_compare_take_a_stretch() {
    let kth = concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/data/kth_mimu4444_exp1_poses_gz.csv");
    let v = json(&["info", kth, "--start", "26.5", "--end", "47", "--format", "json"]);
    assert_eq!(v["samples"], 1281);
    let std = v["columns"][0]["std"].as_f64().unwrap();
    assert!(std < 0.2, "{std}");
    let whole = json(&["info", kth, "--format", "json"]);
    assert_eq!(whole["samples"], 4700);
    assert!(whole["columns"][0]["std"].as_f64().unwrap() > 5.0);
    // A stretch with no samples is an error naming the file.
    let (code, _, err) = run(&["info", kth, "--start", "80"]);
    assert_eq!(code, Some(2));
    assert!(err.contains("no samples between 80 s and the end"), "{err}");
    let v =
        json(&["compare", kth, "--start", "26.5", "--end", "47", "--methods", "raw,average", "--format", "json", "-q"]);
    let raw = v["static"].as_array().unwrap().iter().find(|r| r["signal"] == "single").expect("single raw row");
    assert!(raw["std_dps"].as_f64().unwrap() < 0.2, "{raw}");
    let (code, _, err) = run(&["compare", "--start", "3"]);
    assert_eq!(code, Some(2));
    assert!(err.contains("--start/--end pick a stretch of FILE"), "{err}");
    let (code, _, err) = run(&["info", kth, "--end", "-1"]);
    assert_eq!(code, Some(2));
    assert!(err.contains("--end: a time >= 0 s expected"), "{err}");
}
