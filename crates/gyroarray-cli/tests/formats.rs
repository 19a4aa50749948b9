//! Recordings in the formats robots write (ROS 2 MCAP, ROS 1 bag, PX4 ULog), built by each
//! format's own tooling (`tools/oracles/format_fixtures.py`): `gyroarray allan` on each gives
//! the very numbers it gives on the equivalent CSV, and broken files are refused cleanly.

mod common;
use common::{gyroarray, stderr};
use std::path::PathBuf;

fn fixture(name: &str) -> String {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/formats").join(name).display().to_string()
}

fn allan(args: &[&str]) -> String {
    let mut all = vec!["allan"];
    all.extend_from_slice(args);
    all.extend_from_slice(&["--format", "csv"]);
    let o = gyroarray(&all, None);
    assert!(o.status.success(), "{args:?}: {}", stderr(&o));
    String::from_utf8(o.stdout).expect("utf-8")
}

#[test]
fn each_format_gives_the_numbers_of_its_csv() {
    let csv = allan(&[&fixture("imu3.csv"), "--units", "rads"]);
    assert!(csv.lines().count() > 9 * 5, "9 channels of points:\n{csv}");
    assert!(csv.contains("\n/imu2:z,"), "{csv}");
    // Three topics aligned on /imu0's stamps (the others are 37 us late and 21 us early).
    assert_eq!(allan(&[&fixture("imu3.mcap")]), csv, "MCAP");
    // The bag three times, as `rosbag record` writes it with --lz4, --bz2 and uncompressed.
    for bag in ["imu3.bag", "imu3_bz2.bag", "imu3_plain.bag"] {
        assert_eq!(allan(&[&fixture(bag)]), csv, "{bag}");
    }
    let ulg_csv = allan(&[&fixture("imu3_ulg.csv"), "--units", "rads"]);
    assert_eq!(allan(&[&fixture("imu3.ulg")]), ulg_csv, "ULog sensor_gyro");
    let comb_csv = allan(&[&fixture("combined_ulg.csv"), "--units", "rads"]);
    assert_eq!(allan(&[&fixture("combined.ulg")]), comb_csv, "ULog sensor_combined");
}

#[test]
fn topics_and_columns_pick_the_array_and_stdin_is_detected() {
    let one = allan(&[&fixture("imu3.mcap"), "--topic", "/imu1", "--columns", "/imu1:z"]);
    let rows: Vec<&str> = one.lines().skip(1).collect();
    assert!(!rows.is_empty() && rows.iter().all(|r| r.starts_with("/imu1:z,")), "{one}");
    // The same channel out of the full array.
    let all = allan(&[&fixture("imu3.mcap")]);
    let from_all: Vec<&str> = all.lines().filter(|l| l.starts_with("/imu1:z,")).collect();
    assert_eq!(rows, from_all);
    // An MCAP on stdin is known by its magic bytes.
    let bytes = std::fs::read(fixture("imu3.mcap")).expect("fixture");
    let o = gyroarray(&["allan", "-", "--format", "csv"], Some(&bytes));
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(String::from_utf8_lossy(&o.stdout), all);
    // So is a bag, read front to back like a file.
    let bytes = std::fs::read(fixture("imu3_bz2.bag")).expect("fixture");
    let o = gyroarray(&["allan", "-", "--format", "csv"], Some(&bytes));
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(String::from_utf8_lossy(&o.stdout), allan(&[&fixture("imu3.bag")]));
    // Unknown topic: exit 2, naming what the file has.
    let o = gyroarray(&["allan", &fixture("imu3.bag"), "--topic", "/imu9"], None);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("no IMU topic `/imu9`; the file has [\"/imu0\", \"/imu1\", \"/imu2\"]"),
        "{}",
        stderr(&o)
    );
    // info lists the channels of the array.
    let o = gyroarray(&["info", &fixture("imu3.ulg")], None);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("600 samples of 9 columns at 200.000000 Hz"), "{text}");
    assert!(text.contains("sensor_gyro.2:z"), "{text}");
}

#[test]
fn broken_files_exit_2_with_the_offset_and_write_nothing() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut rng = gyroarray::rng::Stream::new(5, 0, 0);
    for (name, ext) in [("imu3.mcap", "mcap"), ("imu3.bag", "bag"), ("imu3.ulg", "ulg")] {
        let bytes = std::fs::read(fixture(name)).expect("fixture");
        let random: Vec<u8> = (0..4096).map(|_| rng.next_u64() as u8).collect();
        let cases: [(&str, &[u8], &str); 4] = [
            ("truncated", &bytes[..bytes.len() / 2], "byte offset"),
            ("empty", &[], ""),
            ("header-only", &bytes[..24.min(bytes.len())], ""),
            ("random", &random, ""),
        ];
        for (what, data, must) in cases {
            let input = dir.path().join(format!("{what}.{ext}"));
            std::fs::write(&input, data).expect("write");
            let out = dir.path().join(format!("{what}-{ext}.txt"));
            let o = gyroarray(&["allan", input.to_str().expect("utf-8"), "-o", out.to_str().expect("utf-8")], None);
            let err = stderr(&o);
            assert_eq!(o.status.code(), Some(2), "{what} {ext}: {err}");
            assert!(err.starts_with(&format!("gyroarray: error: {}: ", input.display())), "{what} {ext}: {err}");
            assert!(err.contains(must), "{what} {ext}: {err}");
            assert!(!err.contains("panicked"), "{what} {ext}: {err}");
            assert!(!out.exists(), "{what} {ext}: no output file");
        }
    }
}

/// Inputs the fuzzers found (fuzz/): each is refused with exit 2, no panic.
#[test]
fn fuzz_finds_stay_fixed() {
    let finds: &[(&str, &str)] = &[
        ("fuzz/mcap-record-length.mcap", "record at byte offset 70: a chunk whose CRC does not match"),
        ("fuzz/mcap-attachment.mcap", "record at byte offset 51: a length of 11595946726129664 bytes"),
        ("fuzz/ulog-short-message.ulg", "truncated: the message at byte offset 30699"),
        (
            "fuzz/bag-index-inside-header.bag",
            "the index position 53 lies inside the bag header record, which ends at byte offset 4109",
        ),
    ];
    for (name, want) in finds {
        let o = gyroarray(&["allan", &fixture(name)], None);
        assert_eq!(o.status.code(), Some(2), "{name}: {}", stderr(&o));
        assert!(stderr(&o).contains(want), "{name}: {}", stderr(&o));
    }
}

/// One file per IMU, each with its own stamps: aligned on the first, they give the numbers
/// of the one-file array; a sample missing from one is named.
#[test]
fn several_files_align_by_time_stamp() {
    let text = std::fs::read_to_string(fixture("imu3.csv")).expect("fixture");
    let dir = tempfile::tempdir().expect("tempdir");
    let mut lines: Vec<Vec<String>> = text.lines().map(|l| l.split(',').map(String::from).collect()).collect();
    let header = lines.remove(0);
    let mut files = Vec::new();
    for (i, offset_ns) in [(0usize, 0i64), (1, 37_000), (2, -21_000)] {
        let mut f = format!("time_ns,{}\n", header[1 + 3 * i..4 + 3 * i].join(","));
        for (k, row) in lines.iter().enumerate() {
            // The third IMU drops its sample 100.
            if i == 2 && k == 100 {
                continue;
            }
            let t: i64 = row[0].parse::<i64>().expect("ns") + offset_ns;
            f += &format!("{t},{}\n", row[1 + 3 * i..4 + 3 * i].join(","));
        }
        let p = dir.path().join(format!("imu{i}.csv"));
        std::fs::write(&p, f).expect("write");
        files.push(p.display().to_string());
    }
    let run = |extra: &[&str]| {
        let mut args: Vec<&str> = vec!["allan"];
        args.extend(files.iter().map(String::as_str));
        args.extend_from_slice(&["--units", "rads", "--format", "csv"]);
        args.extend_from_slice(extra);
        gyroarray(&args, None)
    };
    let o = run(&[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("imu2.csv: no sample within half a period (0.002500 s) of"), "{}", stderr(&o));
    assert!(stderr(&o).contains("sample 101 at"), "{}", stderr(&o));
    let o = run(&["--missing", "skip"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout).into_owned();
    // The first two IMUs are the one-file array's; the third lost one sample.
    let whole = allan(&[&fixture("imu3.csv"), "--units", "rads"]);
    let pick = |s: &str, p: &str| s.lines().filter(|l| l.starts_with(p)).map(String::from).collect::<Vec<_>>();
    for p in ["/imu0:", "/imu1:"] {
        assert_eq!(pick(&out, p), pick(&whole, p), "{p}");
    }
    assert_eq!(pick(&out, "/imu2:").len(), pick(&whole, "/imu2:").len());
}

/// CSV files as loggers write them, in the shapes their documentation gives: phyphox quotes
/// its header (RFC 4180) and writes rad/s; an Xsens DOT export names magnetometer columns no
/// row fills, ends every row in `, `, starts with a row of zeros and writes a dropped sample
/// as `NaN, NaN, NaN, Infinity, -Infinity, Infinity`, its time in `SampleTimeFine` (us); an
/// MPU-6050 logger rewrites a bad row as a copy of the one before. Each reads with at most
/// `--missing skip`, the gyro columns picked by name, and what was assumed is said once on
/// stderr.
#[test]
fn logger_files_as_they_come() {
    let dir = tempfile::tempdir().expect("a temp dir");
    let mut phyphox =
        String::from("\"Time (s)\",\"Gyroscope x (rad/s)\",\"Gyroscope y (rad/s)\",\"Gyroscope z (rad/s)\"\r\n");
    let mut dot = String::from("PacketCounter,SampleTimeFine,Euler_X,Euler_Y,Euler_Z,w_x,w_y,w_z,Mag_X,Mag_Y,Mag_Z\n");
    dot.push_str("0,0,0,0,0,0,0,0, \n");
    let mut rng = gyroarray::rng::Stream::new(26, 0, 0);
    for k in 1..4000u64 {
        let w: Vec<f64> = (0..3).map(|_| 0.05 * rng.normal()).collect();
        phyphox.push_str(&format!("{:.9E},{:.9E},{:.9E},{:.9E}\r\n", k as f64 / 100.0, w[0], w[1], w[2]));
        if k % 997 == 0 {
            dot.push_str(&format!("{k},{},NaN, NaN, NaN, Infinity, -Infinity, Infinity, \n", k * 16667));
        } else {
            dot.push_str(&format!("{k},{},1,2,3,{:.6},{:.6},{:.6}, \n", k * 16667, w[0], w[1], w[2]));
        }
    }
    let path = |name: &str, text: &str| {
        let p = dir.path().join(name);
        std::fs::write(&p, text).expect("written");
        p.display().to_string()
    };
    let (phyphox, dot) = (path("phyphox.csv", &phyphox), path("dot.csv", &dot));
    let o = gyroarray(&["info", &phyphox, "--format", "json"], None);
    assert!(o.status.success(), "{}", stderr(&o));
    let info: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
    let gyros: Vec<&str> = info["columns"]
        .as_array()
        .expect("columns")
        .iter()
        .filter(|c| c["read_as_rate"] == true)
        .map(|c| c["name"].as_str().unwrap_or(""))
        .collect();
    assert_eq!(gyros, ["Gyroscope x (rad/s)", "Gyroscope y (rad/s)", "Gyroscope z (rad/s)"]);
    // 0.05 rad/s of noise, read as 2.86 deg/s.
    let std = info["columns"][0]["std"].as_f64().expect("a std");
    assert!((std / 0.05f64.to_degrees() - 1.0).abs() < 0.05, "{std}");
    // The DOT export: without --missing skip the error says how to read past a dropout.
    let o = gyroarray(&["allan", &dot, "--axis", "x", "-o", "-"], None);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--missing skip reads it as a missing sample"), "{}", stderr(&o));
    let o = gyroarray(&["info", &dot, "--missing", "skip", "--format", "json"], None);
    assert!(o.status.success(), "{}", stderr(&o));
    let info: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
    assert!((info["rate_hz"].as_f64().expect("a rate") - 1e6 / 16667.0).abs() < 1e-6, "{}", info["rate_hz"]);
    let col = |n: &str| info["columns"].as_array().and_then(|c| c.iter().find(|c| c["name"] == n)).expect("a column");
    assert_eq!((col("w_x")["role"].as_str(), col("w_x")["missing"].as_u64()), (Some("gyro"), Some(4)));
    assert!(col("w_x")["mean"].as_f64().is_some_and(f64::is_finite));
    let notes = stderr(&o);
    assert_eq!(notes.lines().count(), 1, "{notes}");
    assert!(notes.contains("dot.csv: line 2: 9 fields where the header has 11"), "{notes}");
    let o = gyroarray(&["allan", &dot, "--missing", "skip", "--axis", "x", "-o", "-"], None);
    assert!(o.status.success(), "{}", stderr(&o));
    // A row written twice is dropped and counted; another value under the same stamp is
    // refused unless --duplicates says which row to keep.
    let twice = path("mpu.csv", "time_s,gyro_z\n0,1\n0.5,2\n0.5,2\n1.0,3\n1.5,2\n");
    let o = gyroarray(&["info", &twice], None);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("1 row written twice (stamp and values as the row before) dropped"), "{}", stderr(&o));
    let other = path("mpu2.csv", "time_s,gyro_z\n0,1\n0.5,2\n0.5,7\n1.0,3\n1.5,2\n");
    let o = gyroarray(&["info", &other], None);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("mpu2.csv:4:1: time 0.5 s repeats with other values"), "{}", stderr(&o));
    let o = gyroarray(&["info", &other, "--duplicates", "last", "--format", "json"], None);
    assert!(o.status.success(), "{}", stderr(&o));
    let info: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
    assert_eq!(info["columns"][0]["max"].as_f64(), Some(7.0));
}

/// Two more shapes from loggers' own documentation: the Raspberry Pi Foundation's Sense HAT
/// data logger (`temp,pres,hum,yaw,pitch,roll,mag_x,...,acc_x,...,gyro_x,...,datetime`, the
/// time a `datetime.now()` text in the last column, the gyros in rad/s by the API, not the
/// names) and a rocketry payload's SD card (`Time since startup (ms)`, sensor headers with
/// units in brackets, `Gyroscope X ` with a trailing space). Each gives the gyro columns a
/// person would pick, the date-times read as time stamps (10 Hz), and keeps them on output.
#[test]
fn sense_hat_and_sd_card_logs_read_as_they_come() {
    let dir = tempfile::tempdir().unwrap();
    let mut hat = String::from(
        "temp,pres,hum,yaw,pitch,roll,mag_x,mag_y,mag_z,acc_x,acc_y,acc_z,gyro_x,gyro_y,gyro_z,datetime\n",
    );
    let mut sd = String::from(
        "Time since startup (ms),Ambient Light (0-1023),Pressure (pA),Pressure sensor temp (0.01C),\
         Accelerometer X (g),Accelerometer Y (g),Accelerometer Z (g),Gyroscope X ,Gyroscope Y,Gyroscope Z\n",
    );
    let mut rng = gyroarray::rng::Stream::new(265, 0, 0);
    for k in 0..2000 {
        let (m, s) = (k / 600, (k % 600) as f64 / 10.0);
        hat += &format!(
            "31.2,1013.2,40.1,120.5,2.1,359.0,-20.1,5.2,30.3,0.01,-0.02,0.99,{:.6},{:.6},{:.6},2026-12-24 10:{:02}:{s:09.6}\n",
            0.001 * rng.normal(),
            0.001 * rng.normal(),
            0.001 * rng.normal(),
            40 + m
        );
        sd += &format!(
            "{},512,101325,2150,0.001,0.002,1.003,{:.4},{:.4},{:.4}\n",
            10 * k,
            0.05 * rng.normal(),
            0.05 * rng.normal(),
            0.05 * rng.normal()
        );
    }
    let (hat_f, sd_f) = (dir.path().join("data.csv"), dir.path().join("LOG00001.CSV"));
    std::fs::write(&hat_f, hat).unwrap();
    std::fs::write(&sd_f, sd).unwrap();
    let json = |args: &[&str]| -> serde_json::Value {
        let o = gyroarray(args, None);
        assert!(o.status.success(), "{args:?}: {}", stderr(&o));
        serde_json::from_slice(&o.stdout).expect("JSON")
    };
    let names = |v: &serde_json::Value| -> Vec<String> {
        v["channels"].as_array().unwrap().iter().map(|c| c["name"].as_str().unwrap().to_string()).collect()
    };
    let h = hat_f.to_str().unwrap();
    let v = json(&["allan", h, "--units", "rads", "--format", "json", "-q"]);
    assert_eq!(names(&v), ["gyro_x", "gyro_y", "gyro_z"]);
    assert!((v["rate_hz"].as_f64().unwrap() - 10.0).abs() < 1e-6, "{}", v["rate_hz"]);
    let v = json(&["allan", h, "--columns", "accel", "--format", "json", "-q"]);
    assert_eq!(names(&v), ["acc_x", "acc_y", "acc_z"]);
    let d = gyroarray(&["denoise", h, "--axis", "z", "--method", "average", "--units", "rads", "-q"], None);
    assert!(d.status.success(), "{}", stderr(&d));
    let out = String::from_utf8(d.stdout).unwrap();
    // 2026-12-24 10:40:00 UTC is 1798108800 s since 1970, kept to the microsecond.
    assert_eq!(out.lines().nth(1).unwrap().split(',').next().unwrap(), "1798108800.000000");
    assert_eq!(out.lines().nth(2).unwrap().split(',').next().unwrap(), "1798108800.100000");
    let v = json(&["allan", sd_f.to_str().unwrap(), "--format", "json", "-q"]);
    assert_eq!(names(&v), ["Gyroscope X", "Gyroscope Y", "Gyroscope Z"], "names trimmed");
    assert!((v["rate_hz"].as_f64().unwrap() - 100.0).abs() < 1e-6);
    let v = json(&["allan", sd_f.to_str().unwrap(), "--columns", "accel", "--format", "json", "-q"]);
    assert_eq!(v["channels"][2]["units"], "m/s^2");
    // A date-time column whose later row is not one says where.
    std::fs::write(&hat_f, "gyro_x,datetime\n0.1,2026-12-24 10:40:00.0\n0.2,12.5\n").unwrap();
    let o = gyroarray(&["allan", h], None);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains(":3:") && stderr(&o).contains("is not a date and time"), "{}", stderr(&o));
}
