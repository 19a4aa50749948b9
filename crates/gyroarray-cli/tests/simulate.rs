//! `gyroarray simulate` end to end: reproducibility, errors, exit codes.

mod common;

use common::stderr;
use std::path::Path;
use std::process::Output;

fn gyroarray(args: &[&str]) -> Output {
    common::gyroarray(args, None)
}

/// FNV-1a, 64 bit: a fingerprint of a file's bytes.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, b| (h ^ *b as u64).wrapping_mul(0x0100_0000_01b3))
}

#[test]
fn same_seed_same_bytes_other_seed_other_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let p = |name: &str| dir.path().join(name).to_string_lossy().into_owned();
    for (name, seed) in [("a.csv", "7"), ("b.csv", "7"), ("c.csv", "8")] {
        let o = gyroarray(&["simulate", "--preset", "paper", "--seed", seed, "--duration", "20", "-q", "-o", &p(name)]);
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(o.stderr.is_empty(), "--quiet printed: {}", stderr(&o));
    }
    let a = std::fs::read(p("a.csv")).unwrap();
    let b = std::fs::read(p("b.csv")).unwrap();
    let c = std::fs::read(p("c.csv")).unwrap();
    assert_eq!(a, b);
    assert_ne!(a, c);
    assert!(a.starts_with(b"time_s,gyro_1,gyro_2,gyro_3,gyro_4,truth\n"));
    assert_eq!(a.iter().filter(|&&x| x == b'\n').count(), 1 + 3000);
    // Stdout gives the same bytes as a file.
    let o = gyroarray(&["simulate", "--preset", "paper", "--seed", "7", "--duration", "20", "-q"]);
    assert_eq!(o.stdout, a);
}

/// The bytes of a fixed run are pinned: a platform, compiler or dependency that changed a
/// single bit of the output would fail here.
#[test]
fn output_is_pinned() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("all.toml");
    std::fs::write(
        &cfg,
        r#"
rate_hz = 200.0
samples = 4000
gyros = 3
seed = 42
[noise]
quantization_deg = 0.001
arw_deg_sqrt_h = 0.5
bias_instability_deg_h = 30.0
rrw_deg_h_sqrt_h = 100.0
rate_ramp_deg_h2 = 50.0
[sensor]
turn_on_bias_std_dps = 0.2
scale_factor_std_ppm = 500.0
range_dps = 25.0
sensitivity_lsb_per_dps = 131.0
bandwidth_hz = 40.0
[correlation]
arw = 0.2
rrw = [[1.0, 0.1, 0.0], [0.1, 1.0, 0.1], [0.0, 0.1, 1.0]]
bias_instability = -0.3
[profile]
type = "sine"
amplitude_dps = 30.0
frequency_hz = 0.5
"#,
    )
    .unwrap();
    let o = gyroarray(&["simulate", "--config", cfg.to_str().unwrap(), "-q"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8(o.stdout.clone()).unwrap();
    // Saturation at 25 deg/s shows on the 30 deg/s sine.
    assert!(text.contains(",25.0,") || text.contains(",-25.0,"));
    assert_eq!(fnv1a(&o.stdout), PINNED[0], "output changed: fnv1a {:#x}", fnv1a(&o.stdout));
    // Without the ADC rounding every bit of every noise source shows.
    let raw = std::fs::read_to_string(&cfg).unwrap().replace("sensitivity_lsb_per_dps = 131.0", "");
    std::fs::write(&cfg, raw).unwrap();
    let o = gyroarray(&["simulate", "--config", cfg.to_str().unwrap(), "-q"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(fnv1a(&o.stdout), PINNED[1], "output changed: fnv1a {:#x}", fnv1a(&o.stdout));
}

const PINNED: [u64; 2] = [0x456c_0600_8990_9429, 0x4226_7cc3_2cd5_de52];

fn expect_input_error(args: &[&str], out: &Path, needles: &[&str]) {
    let o = gyroarray(args);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "args {args:?}: {err}");
    for n in needles {
        assert!(err.contains(n), "args {args:?}: `{n}` not in: {err}");
    }
    assert!(!out.exists(), "an output file was created for {args:?}");
}

#[test]
fn bad_configs_exit_2_name_the_key_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.csv");
    let o = out.to_str().unwrap();
    let cases: &[(&str, &[&str])] = &[
        ("[noise]\narw_deg_sqrt_h = -0.3\n", &["noise.arw_deg_sqrt_h", ">= 0", "-0.3"]),
        (
            "gyros = 3\n[correlation]\narw = [[1, 0.9, -0.9], [0.9, 1, 0.9], [-0.9, 0.9, 1]]\n",
            &["correlation.arw", "positive semi-definite"],
        ),
        ("gyros = 4\n[correlation]\nrrw = -0.5\n", &["correlation.rrw", "-1/(N-1)"]),
        ("gyros = 0\n", &["gyros", ">= 1"]),
        ("rate_hz = 0\n", &["rate_hz", "> 0"]),
        ("rate_hz = -100\n", &["rate_hz", "> 0"]),
        ("[noise]\narw = 0.3\n", &[":2:1:", "unknown field `arw`", "arw_deg_sqrt_h"]),
        ("colour = \"red\"\n", &[":1:1:", "unknown field `colour`"]),
        ("[sensor]\nbandwidth_hz = \"forty\"\n", &[":2:", "bandwidth_hz"]),
        ("[profile]\ntype = \"sine\"\namplitude_dps = 20\n", &["frequency_hz"]),
        ("duration_s = 10\nsamples = 100\n", &["duration_s", "not both"]),
        ("gyros = 2\n[[gyro]]\n[[gyro]]\n[[gyro]]\n", &["gyro", "3 [[gyro]] tables for 2 gyros"]),
        ("preset = \"mpu9250\"\n", &["preset", "unknown preset", "paper, mpu6050"]),
    ];
    for (i, (toml, needles)) in cases.iter().enumerate() {
        let cfg = dir.path().join(format!("bad{i}.toml"));
        std::fs::write(&cfg, toml).unwrap();
        let mut n: Vec<&str> = needles.to_vec();
        let name = format!("bad{i}.toml");
        n.push(&name);
        expect_input_error(&["simulate", "--config", cfg.to_str().unwrap(), "-o", o], &out, &n);
    }
    // Flags are named as flags.
    expect_input_error(&["simulate", "--gyros", "0", "-o", o], &out, &["--gyros", ">= 1"]);
    expect_input_error(&["simulate", "--rate", "0", "-o", o], &out, &["--rate", "> 0"]);
    expect_input_error(&["simulate", "--profile", "spiral", "-o", o], &out, &["--profile", "expected"]);
    expect_input_error(&["simulate", "--preset", "nope", "-o", o], &out, &["--preset", "unknown preset"]);
    expect_input_error(&["simulate", "--config", "/nonexistent/x.toml", "-o", o], &out, &["/nonexistent/x.toml"]);
    // A CSV profile with a bad line names file and line.
    let prof = dir.path().join("prof.csv");
    std::fs::write(&prof, "time_s,rate_dps\n0,0\n1,oops\n").unwrap();
    let spec = format!("csv:{}", prof.display());
    expect_input_error(&["simulate", "--profile", &spec, "-o", o], &out, &["prof.csv:3:3", "rate in deg/s"]);
    // Usage errors exit 2 too (clap).
    expect_input_error(&["simulate", "--gyros", "four", "-o", o], &out, &["--gyros"]);
}

#[test]
fn csv_profile_and_print_config() {
    let dir = tempfile::tempdir().unwrap();
    let prof = dir.path().join("prof.csv");
    std::fs::write(&prof, "time_s,rate_dps\n0,0\n1,100\n2,100\n").unwrap();
    let cfg = dir.path().join("c.toml");
    std::fs::write(&cfg, "rate_hz = 10\nduration_s = 3\n[profile]\ntype = \"csv\"\npath = \"prof.csv\"\n").unwrap();
    let o = gyroarray(&["simulate", "--config", cfg.to_str().unwrap(), "-q"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8(o.stdout).unwrap();
    let truth: Vec<f64> = text.lines().skip(1).map(|l| l.rsplit(',').next().unwrap().parse().unwrap()).collect();
    assert_eq!(truth.len(), 30);
    assert_eq!(truth[5], 50.0);
    assert_eq!(truth[15], 100.0);
    assert_eq!(truth[29], 100.0);
    let o = gyroarray(&["simulate", "--preset", "mpu6050", "--print-config"]);
    let text = String::from_utf8(o.stdout).unwrap();
    assert!(text.contains("arw_deg_sqrt_h = 0.3"), "{text}");
    assert!(text.contains("sensitivity_lsb_per_dps = 131.0"), "{text}");
}
