//! Every example in every subcommand's `--help` and every command in the README runs
//! (issue 17, item 6), in a folder holding stand-ins for the files they name (`log.csv`, a
//! gyro.bin, EuRoC's `imu0/data.csv`, the ADIS and KTH recordings, robot logs): each exits 0,
//! or 2 where the README shows the error it gives, and writes what it says it writes.

use std::path::{Path, PathBuf};
use std::process::Command;

fn bin() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_gyroarray"))
}

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Runs `cmd` in `dir` with the binary first on PATH: (exit code, stdout, stderr).
fn sh(dir: &Path, cmd: &str) -> (Option<i32>, Vec<u8>, String) {
    let path = format!("{}:{}", bin().parent().expect("bin dir").display(), std::env::var("PATH").unwrap_or_default());
    let o = Command::new("sh").arg("-c").arg(cmd).current_dir(dir).env("PATH", path).output().expect("sh runs");
    (o.status.code(), o.stdout, String::from_utf8_lossy(&o.stderr).into_owned())
}

fn gyroarray(dir: &Path, args: &str) {
    let (code, _, err) = sh(dir, &format!("gyroarray {args}"));
    assert_eq!(code, Some(0), "fixture `gyroarray {args}`: {err}");
}

/// The header of a simulated CSV (`time_s,gyro_1,...,truth`) replaced by `names`.
fn renamed(dir: &Path, file: &str, names: &[String]) -> String {
    let text = std::fs::read_to_string(dir.join(file)).expect("read");
    let (_, rows) = text.split_once('\n').expect("header");
    format!("time_s,{},truth\n{rows}", names.join(","))
}

/// Stand-ins for the files the examples name, in `dir`.
fn fixtures(dir: &Path) {
    let root = repo();
    for d in ["examples", "tests"] {
        std::os::unix::fs::symlink(root.join(d), dir.join(d)).expect("symlink");
    }
    let formats = root.join("crates/gyroarray-cli/tests/data/formats");
    for (from, to) in [("imu3.ulg", "flight.ulg"), ("imu3.mcap", "rig.mcap"), ("imu3.bag", "run.bag")] {
        std::fs::copy(formats.join(from), dir.join(to)).expect("copy");
    }
    std::fs::write(dir.join("table.csv"), "time_s,rate_dps\n0,0\n10,20\n20,0\n").expect("write");
    gyroarray(dir, "simulate -q -o paper.csv");
    gyroarray(dir, "simulate -q --duration 60 -o imu.csv");
    // An IMU's log, its accelerometer and temperature beside the three gyro axes.
    gyroarray(dir, "simulate -q --gyros 3 --rate 100 --duration 60 --seed 3 -o three.csv");
    let text = std::fs::read_to_string(dir.join("three.csv")).expect("read");
    let mut log = String::from("time_s,gx,gy,gz,ax,ay,az,temp_c\n");
    for row in text.lines().skip(1) {
        let f: Vec<&str> = row.split(',').collect();
        log += &format!("{},{},{},{},0.01,-0.02,0.998,24.5\n", f[0], f[1], f[2], f[3]);
    }
    std::fs::write(dir.join("log.csv"), &log).expect("write");
    std::fs::write(dir.join("typical.csv"), log.replacen("time_s", "time", 1)).expect("write");
    // Raw little-endian f64, 3 channels interleaved.
    let raw: Vec<u8> = text
        .lines()
        .skip(1)
        .flat_map(|r| r.split(',').skip(1).take(3).map(|v| v.parse::<f64>().expect("number")).collect::<Vec<_>>())
        .flat_map(f64::to_le_bytes)
        .collect();
    std::fs::write(dir.join("gyro.bin"), &raw).expect("write");
    std::fs::write(dir.join("imu.bin"), &raw).expect("write");
    // EuRoC's imu0/data.csv: ns stamps, rad/s gyros, m/s^2 accelerometers.
    std::fs::create_dir(dir.join("imu0")).expect("mkdir");
    let mut euroc = String::from(
        "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],a_RS_S_x [m s^-2],\
         a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]\n",
    );
    for (k, row) in text.lines().skip(1).enumerate() {
        let f: Vec<f64> =
            row.split(',').skip(1).take(3).map(|v| v.parse::<f64>().expect("number").to_radians()).collect();
        euroc += &format!(
            "{},{},{},{},9.81,0.0,0.0\n",
            1_403_636_579_758_555_392i64 + k as i64 * 5_000_000,
            f[0],
            f[1],
            f[2]
        );
    }
    std::fs::write(dir.join("imu0/data.csv"), euroc).expect("write");
    // One IMU's log: gyros in deg/s and accelerometers in m/s^2 (their noise the gyros' scaled).
    let mut imu = String::from("time_s,gx,gy,gz,ax,ay,az (g)\n");
    for row in text.lines().skip(1) {
        let f: Vec<f64> = row.split(',').take(4).map(|v| v.parse::<f64>().expect("number")).collect();
        imu += &format!("{},{},{},{},{},{},{}\n", f[0], f[1], f[2], f[3], 0.01 * f[2], 0.01 * f[3], 1.0 + 0.001 * f[1]);
    }
    std::fs::write(dir.join("phone.csv"), imu).expect("write");
    // The ADIS16405 run (gzip; x, y, z at 100 Hz) and the KTH board (8 IMUs at 62.5 Hz).
    gyroarray(dir, "simulate -q --gyros 3 --rate 100 --duration 600 --seed 4 -o adis.csv");
    let adis = renamed(dir, "adis.csv", &["gx_dps", "gy_dps", "gz_dps"].map(String::from));
    let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
    std::io::Write::write_all(&mut gz, adis.as_bytes()).expect("gzip");
    std::fs::write(dir.join("run1_gyro_100Hz.csv.gz"), gz.finish().expect("gzip")).expect("write");
    gyroarray(dir, "simulate -q --preset mpu6050 --gyros 24 --rate 62.5 --duration 40 --seed 5 -o kth.csv");
    let names: Vec<String> = (1..=8).flat_map(|i| ["x", "y", "z"].map(|a| format!("imu{i}_g{a}_dps"))).collect();
    std::fs::write(dir.join("exp_1_gyro.csv"), renamed(dir, "kth.csv", &names)).expect("write");
    // A board of two IMUs, the second turned about z (for --map).
    gyroarray(dir, "simulate -q --gyros 4 --rate 100 --duration 60 --seed 6 -o two.csv");
    let names = ["imu1_gx", "imu1_gy", "imu2_gx", "imu2_gy"].map(String::from);
    std::fs::write(dir.join("board.csv"), renamed(dir, "two.csv", &names)).expect("write");
}

/// A command as written, made to end: `tail -f` of a file that does not grow is `cat`, the
/// README's first command is the binary's.
fn runnable(cmd: &str) -> String {
    cmd.replace("tail -f ", "cat ").replace("cargo run --release -- ", "gyroarray ")
}

/// Runs `cmds` in order in one folder of fixtures; each `(command, expected exit code)`.
fn run_all(cmds: &[(String, i32)]) {
    let dir = tempfile::tempdir().expect("tempdir");
    fixtures(dir.path());
    assert!(!cmds.is_empty());
    for (cmd, want) in cmds {
        let (code, out, err) = sh(dir.path(), &runnable(cmd));
        assert_eq!(code, Some(*want), "`{cmd}`: {err}");
        if *want != 0 {
            assert!(err.contains("gyroarray: error:"), "`{cmd}`: {err}");
            continue;
        }
        assert!(!err.contains("error"), "`{cmd}`: {err}");
        // What it says it writes is there: -o FILE, > FILE, or else stdout.
        let words: Vec<&str> = cmd.split_whitespace().collect();
        let target = words.windows(2).find(|w| matches!(w[0], "-o" | "--output" | ">")).map(|w| w[1]);
        match target {
            Some(f) => {
                let len = std::fs::metadata(dir.path().join(f)).map(|m| m.len()).unwrap_or(0);
                assert!(len > 0, "`{cmd}` wrote no {f}");
            }
            None => assert!(!out.is_empty(), "`{cmd}` wrote nothing"),
        }
    }
}

/// The examples after "Examples:" in `gyroarray SUB --help`.
fn help_examples(sub: &str) -> Vec<(String, i32)> {
    let o = Command::new(bin()).args([sub, "--help"]).output().expect("runs");
    let text = String::from_utf8_lossy(&o.stdout).into_owned();
    let (_, examples) = text.split_once("Examples:").unwrap_or_else(|| panic!("`{sub} --help` has no examples"));
    examples
        .lines()
        .skip(1)
        .map(str::trim)
        .take_while(|l| !l.is_empty())
        .filter(|l| l.contains("gyroarray "))
        .map(|l| (l.to_string(), 0))
        .collect()
}

macro_rules! help_test {
    ($name:ident, $sub:literal) => {
        #[test]
        fn $name() {
            run_all(&help_examples($sub));
        }
    };
}

help_test!(simulate_help_examples_run, "simulate");
help_test!(allan_help_examples_run, "allan");
help_test!(info_help_examples_run, "info");
help_test!(denoise_help_examples_run, "denoise");
help_test!(calibrate_help_examples_run, "calibrate");
help_test!(compare_help_examples_run, "compare");
help_test!(stream_help_examples_run, "stream");

/// The README's commands: the indented lines that run `gyroarray` (a `$ ` prompt and a
/// trailing `# comment` dropped), not the synopses (`[--flag]`, FILE) nor output lines; a
/// command followed by a `gyroarray: error:` line is expected to fail with exit 2.
fn readme_commands() -> Vec<(String, i32)> {
    let text = std::fs::read_to_string(repo().join("README.md")).expect("README");
    let lines: Vec<&str> = text.lines().collect();
    let mut cmds = Vec::new();
    for (i, line) in lines.iter().enumerate() {
        let Some(code) = line.strip_prefix("    ") else { continue };
        let code = code.strip_prefix("$ ").unwrap_or(code);
        let code = code.split("  #").next().unwrap_or(code).trim();
        let runs = code.starts_with("gyroarray ") || code.contains("| gyroarray ") || code.starts_with("cargo run ");
        let synopsis = code.contains('[') || code.split_whitespace().any(|w| w.starts_with("FILE") || w == "STATIC");
        if !runs || synopsis {
            continue;
        }
        let fails = lines.get(i + 1).is_some_and(|n| n.trim_start().starts_with("gyroarray: error:"));
        cmds.push((code.to_string(), if fails { 2 } else { 0 }));
    }
    cmds
}

#[test]
fn readme_commands_run() {
    let cmds = readme_commands();
    assert!(cmds.len() >= 20, "{cmds:?}");
    assert!(cmds.iter().any(|(c, code)| c.starts_with("gyroarray denoise typical.csv") && *code == 2));
    run_all(&cmds);
}
