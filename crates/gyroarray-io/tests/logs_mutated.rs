//! The robot-log readers (ROS 1 bag, ROS 2 MCAP, PX4 ULog) on the fixtures each format's own
//! tooling wrote, and on those bytes mutated: read a few bytes at a time they give what they
//! give read whole, and a corrupt file is an error that names it, never a panic.

use gyroarray_io::{ImuOptions, IoError, Recording, read_bag, read_mcap, read_ulog};
use std::io::Read;
use std::path::Path;
mod common;
use common::{Trickle, next};

type ReadLog = fn(&mut dyn Read, &Path) -> Result<Recording, IoError>;

fn logs() -> Vec<(&'static str, ReadLog)> {
    vec![
        ("imu3.bag", |r, p| read_bag(r, p, &ImuOptions::default())),
        ("imu3_bz2.bag", |r, p| read_bag(r, p, &ImuOptions::default())),
        ("imu3_plain.bag", |r, p| read_bag(r, p, &ImuOptions::default())),
        ("imu3.mcap", |r, p| read_mcap(r, p, &ImuOptions::default())),
        ("imu3.ulg", |r, p| read_ulog(r, p, &ImuOptions::default())),
        ("combined.ulg", |r, p| read_ulog(r, p, &ImuOptions::default())),
    ]
}

fn fixture(name: &str) -> Vec<u8> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../gyroarray-cli/tests/data/formats");
    std::fs::read(dir.join(name)).expect("fixture")
}

#[test]
fn read_a_few_bytes_at_a_time_the_logs_are_the_same() {
    for (name, read) in logs() {
        let bytes = fixture(name);
        let whole = read(&mut bytes.as_slice(), Path::new(name)).expect(name);
        assert!(whole.len() >= 600 && whole.channels.len() >= 3, "{name}: {} samples", whole.len());
        let trickled = read(&mut Trickle(&bytes), Path::new(name)).expect(name);
        assert_eq!(trickled, whole, "{name}");
    }
}

#[test]
fn mutated_logs_are_errors_that_name_the_file_never_panics() {
    let mut seed = 0x5eed_1065;
    for (name, read) in logs() {
        let bytes = fixture(name);
        let path = Path::new("mutated.log");
        let mut refused = 0;
        for case in 0..120 {
            let mut b = bytes.clone();
            match case % 4 {
                // A few bytes anywhere set to random values.
                0 | 1 => {
                    for _ in 0..1 + next(&mut seed) % 4 {
                        let i = (next(&mut seed) as usize) % b.len();
                        b[i] = next(&mut seed) as u8;
                    }
                }
                // A 32-bit length (or any word) made huge or zero.
                2 => {
                    let i = (next(&mut seed) as usize) % (b.len() - 4);
                    let v: u32 =
                        if next(&mut seed).is_multiple_of(2) { u32::MAX - (next(&mut seed) as u32 % 16) } else { 0 };
                    b[i..i + 4].copy_from_slice(&v.to_le_bytes());
                }
                // Cut anywhere.
                _ => b.truncate((next(&mut seed) as usize) % b.len()),
            }
            if let Err(e) = read(&mut b.as_slice(), path) {
                let text = e.to_string();
                assert!(text.starts_with("mutated.log: "), "{name} case {case}: {text}");
                refused += 1;
            }
        }
        // Most cuts and many changed bytes break the file (a change inside a value, a
        // padding or a record the reader passes over need not).
        assert!(refused >= 30, "{name}: only {refused} of 120 mutations refused");
    }
}
