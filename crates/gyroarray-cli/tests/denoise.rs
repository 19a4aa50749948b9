//! `gyroarray denoise` end to end.

use serde_json::Value;
mod common;

use common::{gyroarray, stderr};

fn column(csv: &[u8], name: &str) -> Vec<f64> {
    let text = String::from_utf8_lossy(csv);
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let i = header.iter().position(|h| *h == name).expect("column");
    lines.map(|l| l.split(',').nth(i).expect("field").parse().expect("number")).collect()
}

/// `--model` with the filterpy golden cases: the CLI's output (through CSV both ways) equals
/// filterpy's to 1e-9 deg/s.
#[test]
fn kalman_with_a_model_file_equals_filterpy() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/golden/kalman_filterpy.json");
    let g: Value = serde_json::from_str(&std::fs::read_to_string(path).expect("golden")).expect("JSON");
    let dir = tempfile::tempdir().expect("tempdir");
    for c in g["cases"].as_array().expect("cases") {
        let n = c["n"].as_u64().expect("n") as usize;
        let model = dir.path().join(format!("model{n}.json"));
        std::fs::write(&model, c["model"].to_string()).expect("write model");
        let mut csv = String::from("time_s");
        for i in 1..=n {
            csv += &format!(",g{i}");
        }
        csv.push('\n');
        let dt = c["model"]["dt"].as_f64().expect("dt");
        for (k, row) in c["z"].as_array().expect("z").iter().enumerate() {
            csv += &format!("{}", k as f64 * dt);
            for v in row.as_array().expect("row") {
                csv += &format!(",{}", v.as_f64().expect("number"));
            }
            csv.push('\n');
        }
        let m = model.to_str().expect("utf-8 path");
        let o = gyroarray(&["denoise", "-", "--method", "kalman", "--model", m], Some(csv.as_bytes()));
        assert!(o.status.success(), "{}", stderr(&o));
        // `kalman` on explicit matrices is the paper's filter of them, and says so.
        assert!(
            stderr(&o)
                .contains("kalman on explicit matrices: the paper's array Kalman filter with exactly those matrices"),
            "{}",
            stderr(&o)
        );
        let got = column(&o.stdout, "rate");
        let want: Vec<f64> = c["w"].as_array().expect("w").iter().map(|v| v.as_f64().expect("number")).collect();
        assert_eq!(got.len(), want.len());
        let worst = got.iter().zip(&want).map(|(a, b)| (a - b).abs()).fold(0.0f64, f64::max);
        assert!(worst < 1e-9, "N = {n}: {worst:e}");
        // --smooth: filterpy's rts_smoother over the same posteriors.
        let o =
            gyroarray(&["denoise", "-", "-q", "--method", "kalman", "--smooth", "--model", m], Some(csv.as_bytes()));
        assert!(o.status.success(), "{}", stderr(&o));
        let got = column(&o.stdout, "rate");
        let want: Vec<f64> = c["w_smooth"].as_array().expect("w").iter().map(|v| v.as_f64().expect("number")).collect();
        let worst = got.iter().zip(&want).map(|(a, b)| (a - b).abs()).fold(0.0f64, f64::max);
        assert!(worst < 1e-9, "N = {n}, smoothed: {worst:e}");
    }
}

/// The RTS smoother on the sine: no lag, so far below the causal filter of the same model
/// (the paper's form); it is refused where it cannot work (other methods, stream).
#[test]
fn the_smoother_follows_the_sine_and_is_refused_where_it_cannot_look_ahead() {
    let dir = tempfile::tempdir().expect("tempdir");
    let model = dir.path().join("model.json");
    let m = model.to_str().expect("utf-8");
    let st = gyroarray(&["simulate", "--preset", "paper", "--duration", "120", "--seed", "3", "-q"], None);
    let cal = gyroarray(&["calibrate", "-", "-q", "-o", m], Some(&st.stdout));
    assert!(cal.status.success(), "{}", stderr(&cal));
    let sim = gyroarray(
        &["simulate", "--preset", "paper", "--duration", "60", "--seed", "4", "--profile", "sine:20:0.1", "-q"],
        None,
    );
    assert!(sim.status.success());
    let truth = column(&sim.stdout, "truth");
    let rmse = |y: &[f64]| (y.iter().zip(&truth).map(|(a, b)| (a - b) * (a - b)).sum::<f64>() / y.len() as f64).sqrt();
    let filtered = gyroarray(&["denoise", "-", "-q", "--method", "kalman-paper", "--model", m], Some(&sim.stdout));
    let smoothed =
        gyroarray(&["denoise", "-", "-q", "--method", "kalman-paper", "--smooth", "--model", m], Some(&sim.stdout));
    assert!(filtered.status.success() && smoothed.status.success(), "{}", stderr(&smoothed));
    let (ef, es) = (rmse(&column(&filtered.stdout, "rate")), rmse(&column(&smoothed.stdout, "rate")));
    assert_eq!(column(&smoothed.stdout, "time_s"), column(&sim.stdout, "time_s"));
    assert!(es < 0.25 * ef, "smoother {es} deg/s against filter {ef} deg/s");
    for args in [
        &["denoise", "-", "--method", "sage-husa", "--smooth", "--model", m][..],
        &["stream", "--method", "kalman", "--smooth", "--model", m],
    ] {
        let o = gyroarray(args, Some(&sim.stdout));
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        assert!(stderr(&o).contains("--smooth"), "{}", stderr(&o));
    }
    // Without a model, one gyro's moving recording cannot tune the filter: it says what to do.
    let o = gyroarray(&["denoise", "-", "--method", "kalman", "--columns", "gyro_1"], Some(&sim.stdout));
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("the recording moves") && stderr(&o).contains("gyroarray calibrate"), "{}", stderr(&o));
    // The array's is calibrated from the differences between its gyros, and the filter beats
    // the raw mean.
    let o = gyroarray(&["denoise", "-", "-q", "--method", "kalman"], Some(&sim.stdout));
    assert!(o.status.success(), "{}", stderr(&o));
    let cols: Vec<Vec<f64>> = (1..=4).map(|i| column(&sim.stdout, &format!("gyro_{i}"))).collect();
    let mean: Vec<f64> = (0..truth.len()).map(|k| cols.iter().map(|c| c[k]).sum::<f64>() / 4.0).collect();
    let (ek, em) = (rmse(&column(&o.stdout, "rate")), rmse(&mean));
    assert!(ek < 0.8 * em, "kalman {ek} deg/s against the raw mean's {em} deg/s");
}

/// Every method runs on the paper preset, lowers the noise of the raw average, and writes
/// shortest round-trip floats; a file output appears whole.
#[test]
fn every_method_lowers_the_noise_of_the_paper_array() {
    let sim = gyroarray(&["simulate", "--preset", "paper", "--duration", "120", "-q"], None);
    assert!(sim.status.success());
    let raw: Vec<Vec<f64>> = (1..=4).map(|i| column(&sim.stdout, &format!("gyro_{i}"))).collect();
    let std = |y: &[f64]| {
        let m = y.iter().sum::<f64>() / y.len() as f64;
        (y.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / y.len() as f64).sqrt()
    };
    let single = std(&raw[0]);
    let dir = tempfile::tempdir().expect("tempdir");
    let methods: [&[&str]; 8] = [
        &["average"],
        &["kalman"],
        &["sage-husa"],
        &["moving-average", "--window", "15"],
        &["moving-average", "--window", "15", "--centered"],
        &["wavelet"],
        &["wavelet", "--transform", "swt", "--threshold", "sure", "--wavelet", "sym8"],
        &["wavelet", "--causal-window", "128", "--causal-delay", "16"],
    ];
    for spec in methods {
        let method = spec.join(" ");
        let out = dir.path().join("out.csv");
        let mut args = vec!["denoise", "-", "-q", "-o", out.to_str().expect("utf-8"), "--method"];
        args.extend_from_slice(spec);
        let o = gyroarray(&args, Some(&sim.stdout));
        assert!(o.status.success(), "{method}: {}", stderr(&o));
        let text = std::fs::read(&out).expect("output");
        assert!(text.starts_with(b"time_s,rate\n"));
        let y = column(&text, "rate");
        assert_eq!(y.len(), raw[0].len());
        assert!(y.iter().all(|v| v.is_finite()));
        let s = std(&y[150..]);
        assert!(s < 0.6 * single, "{method}: std {s} vs single gyro {single}");
        // Full precision, shortest form: each value has exactly the significant digits of
        // the shortest string that reads back to the same f64 (Rust's `{:e}` gives those).
        let digits = |s: &str| {
            let m = s.split(['e', 'E']).next().unwrap_or("");
            m.chars()
                .filter(char::is_ascii_digit)
                .collect::<String>()
                .trim_start_matches('0')
                .trim_end_matches('0')
                .len()
        };
        for line in String::from_utf8_lossy(&text).lines().skip(1).take(200) {
            let v = line.split(',').nth(1).expect("rate");
            let x: f64 = v.parse().expect("number");
            assert_eq!(digits(v), digits(&format!("{x:e}")), "{v}");
        }
    }
}

#[test]
fn bad_input_exits_2_naming_the_problem_and_writes_nothing() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("out.csv");
    let o_arg = out.to_str().expect("utf-8").to_string();
    let model = dir.path().join("m.json");
    std::fs::write(&model, r#"{"dt":0.01,"q":[[1e-6,0],[0,1e-3]],"r":[[0.01]],"x0":[0,0],"p0":[[1,0],[0,1]]}"#)
        .expect("write");
    let m = model.to_str().expect("utf-8").to_string();
    let bad_json = dir.path().join("bad.json");
    std::fs::write(&bad_json, "{\"dt\": 0.01,\n \"q\": [[1]").expect("write");
    let bj = bad_json.to_str().expect("utf-8").to_string();
    let two = b"time_s,a,b\n0,1,2\n0.01,1,2\n0.02,1,2\n".as_slice();
    let cases: Vec<(Vec<&str>, &[u8], &str)> = vec![
        (
            vec!["denoise", "-", "--method", "kalman", "--model", &m, "-o", &o_arg],
            two,
            "is for 1 gyro, <stdin> has 2 gyro columns",
        ),
        (vec!["denoise", "-", "--method", "kalman", "--model", &bj, "-o", &o_arg], two, "bad.json:"),
        (
            vec![
                "denoise",
                "-",
                "--method",
                "sage-husa",
                "--forgetting",
                "1.5",
                "--model",
                &m,
                "--columns",
                "a",
                "-o",
                &o_arg,
            ],
            two,
            "--forgetting",
        ),
        (vec!["denoise", "-", "-o", &o_arg], b"time_s,a\n0,1\n0.01,x\n", "<stdin>:3:6"),
        (vec!["denoise", "-", "-o", &o_arg], b"time_s,a\n", "no data rows"),
        (vec!["denoise", "-", "--method", "kalman", "-o", &o_arg], two, "tune"),
        (vec!["denoise", "-", "--method", "wavelet", "--wavelet", "db42", "-o", &o_arg], two, "--wavelet: unknown"),
        (vec!["denoise", "-", "--method", "wavelet", "--weights", "equal", "-o", &o_arg], two, "too few for db4"),
        (
            vec![
                "denoise",
                "-",
                "--method",
                "wavelet",
                "--level",
                "9",
                "--wavelet",
                "haar",
                "--weights",
                "equal",
                "-o",
                &o_arg,
            ],
            two,
            "--level",
        ),
        (
            vec!["denoise", "-", "--method", "moving-average", "--window", "0", "--weights", "equal", "-o", &o_arg],
            two,
            "--window",
        ),
        (
            vec!["denoise", "-", "--method", "moving-average", "--window", "4", "--weights", "equal", "-o", &o_arg],
            two,
            "longer than the data",
        ),
        (vec!["denoise", "-", "--method", "kalman", "--each", "-o", &o_arg], two, "--each"),
    ];
    for (args, input, want) in cases {
        let o = gyroarray(&args, Some(input));
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(want), "{args:?}: {}", stderr(&o));
        assert!(!out.exists(), "{args:?} left an output file");
    }
}

/// The wavelet method on one column is the engine's offline denoiser (the one equal to
/// PyWavelets) on that column, through CSV both ways; --each names its columns; raw output
/// carries the same doubles.
#[test]
fn wavelet_output_is_the_engine_denoiser_and_each_keeps_the_columns() {
    use gyroarray::wavelet::{DenoiseConfig, Wavelet, WaveletDenoiser};
    let sim = gyroarray(&["simulate", "--preset", "mpu6050", "--duration", "20", "-q"], None);
    assert!(sim.status.success());
    let x = column(&sim.stdout, "gyro_1");
    let o = gyroarray(
        &["denoise", "-", "-q", "--method", "wavelet", "--columns", "gyro_1", "--wavelet", "sym6"],
        Some(&sim.stdout),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let cfg = DenoiseConfig::new(Wavelet::new("sym6").expect("sym6"));
    let want = WaveletDenoiser::new(&cfg, x.len()).expect("config").denoise(&x).expect("finite");
    assert_eq!(column(&o.stdout, "rate"), want);
    let raw = gyroarray(
        &[
            "denoise",
            "-",
            "-q",
            "--method",
            "wavelet",
            "--columns",
            "gyro_1",
            "--wavelet",
            "sym6",
            "--output-format",
            "f64",
        ],
        Some(&sim.stdout),
    );
    let doubles: Vec<f64> =
        raw.stdout.chunks_exact(8).map(|b| f64::from_le_bytes(b.try_into().expect("8 bytes"))).collect();
    assert_eq!(doubles, want);
    let paper = gyroarray(&["simulate", "--preset", "paper", "--duration", "5", "-q"], None);
    let each = gyroarray(
        &["denoise", "-", "-q", "--method", "moving-average", "--window", "5", "--each"],
        Some(&paper.stdout),
    );
    assert!(each.status.success(), "{}", stderr(&each));
    let text = String::from_utf8_lossy(&each.stdout);
    let header = text.lines().next().expect("header");
    assert!(header.starts_with("time_s,gyro_1,gyro_2"), "{header}");
}

/// A recording stamped in epoch seconds (a ROS or phone logger's): the output keeps the
/// input's stamps, each equal to the input's to the last bit, and --start/--end pick a
/// stretch by seconds since the first sample, written at its own stamps (issue 26, items 3
/// and 4); `stream` refuses them (a live stream has no stretch to pick).
#[test]
fn epoch_stamps_are_kept_and_start_end_pick_a_stretch() {
    let mut rng = gyroarray::rng::Stream::new(263, 0, 0);
    let mut csv = String::from("time_s,gyro_1,gyro_2\n");
    let stamps: Vec<String> = (0..3000).map(|k| format!("{:.3}", 1_734_567_890.0 + k as f64 * 0.005)).collect();
    for s in &stamps {
        csv.push_str(&format!("{s},{:.6},{:.6}\n", 0.1 * rng.normal(), 0.1 * rng.normal()));
    }
    let run = |extra: &[&str]| {
        let mut args = vec!["denoise", "-", "--method", "average", "--weights", "equal", "-q"];
        args.extend_from_slice(extra);
        let o = gyroarray(&args, Some(csv.as_bytes()));
        assert!(o.status.success(), "{extra:?}: {}", stderr(&o));
        column(&o.stdout, "time_s")
    };
    let input: Vec<f64> = stamps.iter().map(|s| s.parse().expect("a stamp")).collect();
    let whole = run(&[]);
    assert_eq!(whole.len(), input.len());
    assert!(whole.iter().zip(&input).all(|(a, b)| a.to_bits() == b.to_bits()), "{} vs {}", whole[1], input[1]);
    let part = run(&["--start", "2", "--end", "3"]);
    assert_eq!(part.len(), 200);
    assert_eq!((part[0].to_bits(), part[199].to_bits()), (input[400].to_bits(), input[599].to_bits()));
    let o = gyroarray(&["denoise", "-", "--method", "average", "--start", "20"], Some(csv.as_bytes()));
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--start/--end: no samples between 20 s and the end of"), "{}", stderr(&o));
    let o = gyroarray(&["stream", "--method", "average", "--start", "2"], Some(csv.as_bytes()));
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("filter it with gyroarray denoise"), "{}", stderr(&o));
}

/// EuRoC's and ROS's stamps are whole nanoseconds, 19 digits no f64 holds
/// (1403636579758555392 ns is 1403636579.7585554 s in the nearest f64): `denoise` and
/// `stream` write them back in seconds with every digit the input had; a float epoch stamp
/// streamed comes back as it was, not rebased.
#[test]
fn nanosecond_stamps_keep_their_digits() {
    let mut csv = String::from("#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1]\n");
    let mut rng = gyroarray::rng::Stream::new(264, 0, 0);
    let first = 1_403_636_579_758_555_392i64;
    for k in 0..2000 {
        csv.push_str(&format!("{},{:.6},{:.6}\n", first + k * 5_000_000, 0.01 * rng.normal(), 0.01 * rng.normal()));
    }
    let stamps = |out: &[u8]| -> Vec<String> {
        String::from_utf8(out.to_vec())
            .unwrap()
            .lines()
            .skip(1)
            .map(|l| l.split(',').next().unwrap().to_string())
            .collect()
    };
    let d = gyroarray(
        &["denoise", "-", "--axis", "x", "--method", "average", "--weights", "equal", "-q"],
        Some(csv.as_bytes()),
    );
    assert!(d.status.success(), "{}", stderr(&d));
    let s = stamps(&d.stdout);
    assert_eq!(s.len(), 2000);
    assert_eq!(s[0], "1403636579.758555392");
    assert_eq!(s[1999], "1403636589.753555392");
    let st =
        gyroarray(&["stream", "--axis", "x", "--method", "average", "--weights", "equal", "-q"], Some(csv.as_bytes()));
    assert!(st.status.success(), "{}", stderr(&st));
    assert_eq!(stamps(&st.stdout), s);
    // Float epoch seconds through stream: the input's numbers, not 0 and not rebased.
    let epoch: String = std::iter::once("time_s,gyro_1\n".to_string())
        .chain((0..500).map(|k| format!("{:.3},{:.4}\n", 1_734_567_890.0 + k as f64 * 0.01, 0.001 * k as f64)))
        .collect();
    let st = gyroarray(&["stream", "--method", "moving-average", "--window", "3", "-q"], Some(epoch.as_bytes()));
    assert!(st.status.success(), "{}", stderr(&st));
    let got: Vec<f64> = stamps(&st.stdout).iter().map(|v| v.parse().unwrap()).collect();
    let want: Vec<f64> = epoch.lines().skip(1).map(|l| l.split(',').next().unwrap().parse().unwrap()).collect();
    assert!(got.iter().zip(&want).all(|(a, b)| a.to_bits() == b.to_bits()), "{} vs {}", got[1], want[1]);
}
